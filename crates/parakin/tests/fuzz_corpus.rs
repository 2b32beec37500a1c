//! The fuzz targets' seed corpus (`fuzz/corpus/<target>/`) in the regular test run (issue 8).

mod fuzz_harness;

use std::path::PathBuf;

fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus").join(target);
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{target}: empty corpus");
    files
}

#[test]
fn robot_file_corpus() {
    for (name, data) in corpus("robot_file") {
        eprintln!("robot_file/{name}");
        fuzz_harness::robot_file(&data);
    }
}

#[test]
fn path_file_corpus() {
    for (name, data) in corpus("path_file") {
        eprintln!("path_file/{name}");
        fuzz_harness::path_file(&data);
    }
}

#[test]
fn gcode_corpus() {
    for (name, data) in corpus("gcode") {
        eprintln!("gcode/{name}");
        fuzz_harness::gcode(&data);
    }
}

#[test]
fn estimator_step_corpus() {
    for (name, data) in corpus("estimator_step") {
        eprintln!("estimator_step/{name}");
        fuzz_harness::estimator_step(&data);
    }
}
