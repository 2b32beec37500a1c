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
