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

/// The text of the first code block opened by `fence` after `heading` in `doc`.
fn first_block<'a>(doc: &'a str, heading: &str, fence: &str) -> &'a str {
    doc.split(heading).nth(1).unwrap().split(fence).nth(1).unwrap().split("```").next().unwrap()
}

/// The README's tour, line by line as written, on the repository's `examples/` (copied into a
/// temporary folder). `bench` and `run` are left out here: `run` is CI's main job, and `bench`
/// times the estimators for seconds.
#[test]
fn the_readme_tour_runs_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let tour = first_block(&readme, "## A short tour", "```sh\n");
    let d = tmp();
    let p = d.path();
    copy_dir(&root.join("examples"), &p.join("examples"));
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join("docs/planning.md")).unwrap();
    let d = tmp();
    let p = d.path();
    copy_dir(&root.join("examples"), &p.join("examples"));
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
