//! The library's shape, checked on its sources: what a reader of ARCHITECTURE.md is promised.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a source file: its lines without `//` comments (doc comments included), which may
/// mention the command line where they explain how a front end uses an item.
fn code_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().filter_map(|(i, line)| {
        let trimmed = line.trim_start();
        (!trimmed.starts_with("//")).then_some((i + 1, line))
    })
}

/// The library's messages use its own names (`scale`, `origin`, "a robot"): the command line's
/// flags are the CLI's to add at its edge, and the Python package has its keywords. So no string
/// in the library's code names a flag (`--` and a letter inside a string literal).
#[test]
fn no_string_in_the_library_names_a_command_line_flag() {
    let mut files = Vec::new();
    sources(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &mut files);
    assert!(files.len() > 20, "the sources were found");
    let mut found = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in code_lines(&text) {
            // the string literals of the line (a quote inside a char literal is not one)
            let literal_text: String = line
                .replace("'\"'", "")
                .split('"')
                .enumerate()
                .filter(|(i, _)| i % 2 == 1)
                .map(|(_, s)| s.to_string())
                .collect::<Vec<_>>()
                .join(" ");
            let bytes = literal_text.as_bytes();
            let names_flag =
                bytes.windows(3).any(|w| w[0] == b'-' && w[1] == b'-' && w[2].is_ascii_lowercase());
            if names_flag {
                found.push(format!("{}:{n}: {}", file.display(), line.trim()));
            }
        }
    }
    assert!(found.is_empty(), "strings naming a flag:\n{}", found.join("\n"));
}

/// The library's layers, lowest first (ARCHITECTURE.md draws them): a module may use the modules
/// of the layers below its own and none of its own layer or above.
const LAYERS: &[&[&str]] = &[
    &["prelude"],
    &["math", "error"],
    &["syntax"],
    &["model"],
    &["kinematics"],
    &["dynamics"],
    &["direct", "trajectory", "calibration"],
    &["checks", "control"],
    &["simulation"],
    &["files"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The identifiers that follow `prefix` in the code (comments left out): `crate::model::Robot`
/// gives `model` for the prefix `crate::`.
fn names_after<'a>(text: &'a str, prefix: &str) -> Vec<(usize, &'a str)> {
    let mut out = Vec::new();
    for (n, line) in code_lines(text) {
        let line = line.split("//").next().unwrap_or_default();
        let mut rest = line;
        while let Some(at) = rest.find(prefix) {
            let after = &rest[at + prefix.len()..];
            let end = after.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(after.len());
            if end > 0 {
                out.push((n, &after[..end]));
            }
            rest = &after[end..];
        }
    }
    out
}

/// No module uses one of its own layer or above it: the layers have no circle and nothing imports
/// upwards (the MuJoCo writer, which needs the inverse kinematics, is in `files`, not in `model`).
#[test]
fn no_module_imports_from_its_own_layer_or_above() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut wrong = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let top = rel.iter().next().unwrap().to_str().unwrap().trim_end_matches(".rs");
        if top == "lib" {
            continue;
        }
        let Some(own) = layer_of(top) else {
            wrong.push(format!("{}: module `{top}` is in no layer of this test", rel.display()));
            continue;
        };
        let text = std::fs::read_to_string(file).unwrap();
        for (n, used) in names_after(&text, "crate::") {
            if used == top {
                continue;
            }
            match layer_of(used) {
                Some(l) if l < own => {}
                Some(_) => {
                    wrong.push(format!("{}:{n}: `{top}` uses `{used}`, of its layer or above", rel.display()))
                }
                // a root item (`crate::Pose`, `crate::Result`): the root re-exports the lowest layer
                None => {}
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// Inside a folder module, the files' uses of each other (`super::x`) have no circle: each file
/// can be read knowing only the files it uses (the quintic blend curve sits in `cubic.rs` beside
/// the other polynomial pieces, so that `geometry.rs` holds one without using `blend.rs`, which
/// builds it from geometries).
#[test]
fn the_files_of_a_folder_module_use_each_other_without_a_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut folders = 0;
    for entry in std::fs::read_dir(&src).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        folders += 1;
        let mut files = Vec::new();
        sources(&dir, &mut files);
        let name = |p: &Path| p.file_stem().unwrap().to_str().unwrap().to_string();
        let siblings: Vec<String> =
            files.iter().filter(|f| f.parent() == Some(&dir)).map(|f| name(f)).collect();
        let mut uses = std::collections::BTreeMap::<String, Vec<String>>::new();
        for f in files.iter().filter(|f| f.parent() == Some(&dir) && name(f) != "mod") {
            let text = std::fs::read_to_string(f).unwrap();
            let mut used: Vec<String> = names_after(&text, "super::")
                .into_iter()
                .map(|(_, s)| s.to_string())
                .filter(|s| *s != name(f) && siblings.contains(s) && s != "mod")
                .collect();
            used.sort();
            used.dedup();
            uses.insert(name(f), used);
        }
        // depth-first search for a back edge
        fn visit(
            at: &str,
            uses: &std::collections::BTreeMap<String, Vec<String>>,
            path: &mut Vec<String>,
            done: &mut Vec<String>,
        ) -> Option<Vec<String>> {
            if let Some(i) = path.iter().position(|p| p == at) {
                return Some(path[i..].iter().cloned().chain([at.to_string()]).collect());
            }
            if done.iter().any(|d| d == at) {
                return None;
            }
            path.push(at.to_string());
            for next in uses.get(at).into_iter().flatten() {
                if let Some(circle) = visit(next, uses, path, done) {
                    return Some(circle);
                }
            }
            path.pop();
            done.push(at.to_string());
            None
        }
        let mut done = Vec::new();
        for start in uses.keys() {
            if let Some(circle) = visit(start, &uses, &mut Vec::new(), &mut done) {
                panic!("{}: {}", dir.display(), circle.join(" -> "));
            }
        }
    }
    assert!(folders >= 8, "the folder modules were found");
}

/// The Python package stands on the library alone: its manifest names neither the command line's
/// crate nor its argument, plotting or terminal crates (it used to depend on `parakin-cli` for
/// the readers, and so compiled clap, plotters and indicatif).
#[test]
fn the_python_package_depends_on_the_library_alone() {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../parakin-py/Cargo.toml");
    let text = std::fs::read_to_string(manifest).unwrap();
    let dependencies = text.split("[dependencies]").nth(1).unwrap().split("\n[").next().unwrap();
    let names: Vec<&str> = dependencies
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .filter_map(|l| l.split([' ', '=']).next())
        .collect();
    assert!(names.contains(&"parakin"), "{names:?}");
    for banned in ["parakin-cli", "clap", "plotters", "indicatif", "anyhow"] {
        assert!(!names.contains(&banned), "parakin-py depends on {banned}: {names:?}");
    }
}
