//! The documentation runs: the README's tour, command by command as written.

use std::path::Path;

use crate::common::{ok, parakin, read_csv, tmp};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// A page of the repository (`README.md`, `docs/gcode.md`, ...) and a temporary folder holding a
/// copy of its `examples/`, where the page's commands run as written from the root.
pub fn page_and_folder(page: &str) -> (String, tempfile::TempDir) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join(page)).unwrap();
    let d = tmp();
    copy_dir(&root.join("examples"), &d.path().join("examples"));
    (doc, d)
}

/// The text of the first code block opened by `fence` after `heading` in `doc`.
fn first_block<'a>(doc: &'a str, heading: &str, fence: &str) -> &'a str {
    doc.split(heading).nth(1).unwrap().split(fence).nth(1).unwrap().split("```").next().unwrap()
}

/// The README's tour, line by line as written, on the repository's `examples/` (copied into a
/// temporary folder). `bench` and `run` are left out here: `run` is CI's main job, and `bench`
/// times the estimators for seconds.
#[test]
fn the_readme_tour_runs_as_written() {
    let (readme, d) = page_and_folder("README.md");
    let tour = first_block(&readme, "## A short tour", "```sh\n");
    let p = d.path();
    let mut ran = 0;
    for line in tour.lines() {
        let command = line.split('#').next().unwrap().trim();
        let Some(rest) = command.strip_prefix("parakin ") else { continue };
        let (args, redirect) = match rest.split_once(" > ") {
            Some((a, file)) => (a, Some(file.trim())),
            None => (rest, None),
        };
        let args: Vec<&str> = args.split_whitespace().collect();
        if matches!(args[0], "bench" | "run") {
            continue;
        }
        let out = parakin(&args, p);
        assert!(out.status.success(), "`{command}` failed: {}", String::from_utf8_lossy(&out.stderr));
        if let Some(file) = redirect {
            std::fs::write(p.join(file), &out.stdout).unwrap();
        }
        ran += 1;
    }
    assert!(ran >= 11, "{ran} commands");
    // the chain: the robot file reads back, Newton gave velocities, the simulation wrote its report
    ok(&parakin(&["robot", "show", "paper.toml"], p));
    let (h, _) = read_csv(&p.join("est.csv"));
    assert!(h.contains(&"status".to_string()));
    assert!(p.join("out/report.html").exists() && p.join("map.png").exists());
}

/// docs/formats.md's robot-file block is a complete robot file: `robot show` reads it as the
/// paper's robot (a block that a user copies must work as it is).
#[test]
fn the_formats_robot_block_is_a_robot_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join("docs/formats.md")).unwrap();
    let block = first_block(&doc, "## Robot file", "```toml\n");
    let d = tmp();
    std::fs::write(d.path().join("r.toml"), block).unwrap();
    let shown = ok(&parakin(&["robot", "show", "r.toml"], d.path()));
    let paper = ok(&parakin(&["robot", "show", "paper"], d.path()));
    assert_eq!(shown, paper, "the block is the paper's robot");
}

/// docs/planning.md's command blocks run as written, on the repository's `examples/`, and say
/// what the page quotes: each `#   ` line after a command lists, separated by `; `, parts of what
/// it prints (a successful run); a `#!  ` line, parts of the one line of a refusal.
#[test]
fn the_planning_pages_commands_say_what_it_quotes() {
    let (doc, d) = page_and_folder("docs/planning.md");
    let p = d.path();
    let mut checked = 0;
    for block in doc.split("```sh\n").skip(1) {
        let block = block.split("```").next().unwrap();
        let mut last: Option<(String, std::process::Output)> = None;
        for line in block.lines() {
            if let Some(rest) = line.strip_prefix("parakin ") {
                let args: Vec<&str> = rest.split_whitespace().collect();
                last = Some((line.to_string(), parakin(&args, p)));
            } else if let Some((quoted, fails)) = line
                .strip_prefix("#   ")
                .map(|q| (q, false))
                .or_else(|| line.strip_prefix("#!  ").map(|q| (q, true)))
            {
                let (command, out) = last.as_ref().expect("a quote follows a command");
                assert_eq!(
                    !out.status.success(),
                    fails,
                    "`{command}`: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
                let said = String::from_utf8_lossy(&out.stderr);
                for part in quoted.split("; ") {
                    assert!(said.contains(part.trim()), "`{command}` does not say `{part}`:\n{said}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 8, "{checked} quotes");
}

/// The `parakin ...` commands of a page's ```sh blocks, in order, as their argument lists: a line
/// ending in `\` goes on on the next, `# ...` is a comment.
pub fn page_commands(doc: &str) -> Vec<Vec<String>> {
    let mut commands = Vec::new();
    for block in doc.split("```sh\n").skip(1) {
        let block = block.split("```").next().unwrap();
        let mut line = String::new();
        for part in block.lines() {
            let part = part.split(" #").next().unwrap();
            if let Some(head) = part.trim_end().strip_suffix('\\') {
                line.push_str(head);
                continue;
            }
            line.push_str(part);
            if let Some(rest) = line.trim().strip_prefix("parakin ") {
                commands.push(rest.split_whitespace().map(String::from).collect());
            }
            line.clear();
        }
    }
    commands
}

/// Runs `args` in `dir`, failing the test with the page's line if it fails.
pub fn runs(page: &str, args: &[String], dir: &Path) -> std::process::Output {
    let words: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = parakin(&words, dir);
    assert!(
        out.status.success(),
        "{page}: `parakin {}` failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// docs/calibration.md's workflow runs as written from the repository's root: the exciting path,
/// its plan, the calibration from a log and Newton on the calibrated robot. The log, which the
/// page leaves to the real robot (a comment line), is the README tour's stand-in: the plan's
/// poses through the inverse kinematics of examples/miscalibrated.toml. The report has every key
/// the page's excerpt shows.
#[test]
fn the_calibration_pages_workflow_runs_as_written() {
    let (doc, d) = page_and_folder("docs/calibration.md");
    let p = d.path();
    let commands = page_commands(&doc);
    assert_eq!(commands.len(), 4, "{commands:?}");
    for args in &commands {
        if args[0] == "calibrate" && args.contains(&"--input".to_string()) {
            // "... run the robot along excite.csv and log its encoders as joints.csv ..."
            let log = "ik --robot examples/miscalibrated.toml --input excite.csv --output joints.csv";
            runs("docs/calibration.md", &log.split(' ').map(String::from).collect::<Vec<_>>(), p);
        }
        runs("docs/calibration.md", args, p);
    }
    let report = std::fs::read_to_string(p.join("report.json")).unwrap();
    let report: serde_json::Value = serde_json::from_str(&report).unwrap();
    let excerpt = first_block(&doc, "## The report", "```json\n");
    // the keys: each `"name":` of the excerpt
    let keys: Vec<&str> = excerpt
        .split("\":")
        .filter_map(|before| before.rsplit('"').next())
        .filter(|k| !k.is_empty() && k.chars().all(|c| c.is_ascii_lowercase() || c == '_'))
        .collect();
    assert!(keys.len() >= 15, "{keys:?}");
    for key in keys {
        let found = report.get(key).is_some()
            || report["parameters"][0].get(key).is_some()
            || report["condition"].get(key).is_some()
            || report["condition"]["weak"][0].get(key).is_some();
        assert!(found, "docs/calibration.md shows `{key}`, the report has none");
    }
    let (h, rows) = read_csv(&p.join("poses.csv"));
    assert!(h.contains(&"status".to_string()) && rows.len() > 1000);
}

/// docs/gcode.md's command runs as written (its line goes on after a `\`), and the refusal the
/// page quotes is what a program with those lines gets: both lines, nothing written.
#[test]
fn the_gcode_pages_command_and_refusal_are_as_written() {
    let (doc, d) = page_and_folder("docs/gcode.md");
    let p = d.path();
    let commands = page_commands(&doc);
    assert!(!commands.is_empty());
    for args in &commands {
        runs("docs/gcode.md", args, p);
    }
    let quoted = first_block(&doc, "listed at once", "```\n").trim_end();
    std::fs::write(p.join("part.ngc"), "G21 G90\nG0 X0 Y0\nG81 X1 Y1 Z-1 R1\nG1 X2 F600\n#1=2\nM2\n")
        .unwrap();
    let out = parakin(&["plan", "--path", "part.ngc", "--ts", "0.002", "--output", "x.csv"], p);
    assert!(!out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr).trim_end(), quoted);
    assert!(!p.join("x.csv").exists());
}

/// docs/scenario.md's block of every key runs as it stands (it was a reference that did not: a
/// controller kind refuses the keys of the others, which it now lists as comments), self-
/// calibration and fault included.
#[test]
fn the_scenario_pages_block_runs_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join("docs/scenario.md")).unwrap();
    let block = first_block(&doc, "# The scenario file", "```toml\n");
    let d = tmp();
    std::fs::write(d.path().join("s.toml"), block).unwrap();
    let out = ok(&parakin(&["simulate", "s.toml", "--output", "out"], d.path()));
    assert!(out.contains("wrote out/nominal, out/calibration"), "{out}");
    assert!(d.path().join("out/calibrated/report.html").exists());
}
