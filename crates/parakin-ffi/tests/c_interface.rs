//! The C interface (issue 7): the checked-in header is what cbindgen makes of the source, and the
//! C example, compiled with the system C compiler, gives the Rust results to 1e-12.

use std::path::{Path, PathBuf};
use std::process::Command;

use parakin::Robot;
use parakin::direct::{DirectKinematics, Feedback, FeedbackOptions, Gain, Newton, NewtonOptions, Sample};
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn generated_header() -> String {
    let config = cbindgen::Config::from_file(crate_dir().join("cbindgen.toml")).unwrap();
    let mut out = Vec::new();
    cbindgen::Builder::new().with_crate(crate_dir()).with_config(config).generate().unwrap().write(&mut out);
    String::from_utf8(out).unwrap()
}

#[test]
fn header_is_current() {
    let path = crate_dir().join("include/parakin.h");
    let fresh = generated_header();
    if std::env::var("PARAKIN_BLESS").is_ok() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "include/parakin.h is stale: run `PARAKIN_BLESS=1 cargo test -p parakin-ffi header_is_current`"
    );
}

/// The folder holding this test binary's profile's libparakin_ffi.a (target/<profile>).
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

#[test]
fn c_example_matches_rust() {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    if Command::new(&cc).arg("--version").output().is_err() {
        assert!(std::env::var("CI").is_err(), "no C compiler in CI");
        eprintln!("SKIPPED c_example_matches_rust: no C compiler ({cc})");
        return;
    }
    let dir = lib_dir();
    // Make sure the static library of this profile exists (cargo builds it with the crate, but
    // build it explicitly in case only the test target was built).
    let profile = dir.file_name().unwrap().to_string_lossy().into_owned();
    let mut build = Command::new(env!("CARGO"));
    build.args(["build", "-p", "parakin-ffi", "--lib"]);
    if profile == "release" {
        build.arg("--release");
    }
    assert!(build.status().unwrap().success());
    let lib = dir.join("libparakin_ffi.a");
    assert!(lib.exists(), "{}", lib.display());
    let exe = Path::new(env!("CARGO_TARGET_TMPDIR")).join("estimate");
    let out = Command::new(&cc)
        .arg(crate_dir().join("examples/estimate.c"))
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(out.status.success(), "cc: {}", String::from_utf8_lossy(&out.stderr));
    let run = Command::new(&exe).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8(run.stdout).unwrap();
    // The same in Rust.
    let robot = Robot::builtin("paper").unwrap();
    let mut fb = Feedback::new(
        robot.clone(),
        FeedbackOptions { ts: 0.002, gain: Gain::Uniform(10.0), ..Default::default() },
    )
    .unwrap();
    let x0 = circle_motion(&robot, 0.08, 2.0, 0.0).0;
    fb.reset(x0, &inverse_kinematics(&robot, &x0).unwrap().q1());
    let mut start = x0;
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2001);
    let mut worst: f64 = 0.0;
    for (k, line) in lines.iter().enumerate() {
        let v: Vec<f64> = line.split_whitespace().map(|s| s.parse().unwrap()).collect();
        let t = k as f64 * 0.002;
        let x = circle_motion(&robot, 0.08, 2.0, t).0;
        let q = inverse_kinematics(&robot, &x).unwrap().q1();
        if k > 0 {
            assert!(fb.step(&Sample { q: &q, ..Default::default() }).is_ok());
        }
        let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
        assert!(newton.solve(&q, &start).status.is_ok());
        start = newton.pose();
        for c in 0..3 {
            worst = worst.max((v[1 + c] - fb.pose()[c]).abs()).max((v[4 + c] - newton.pose()[c]).abs());
        }
    }
    eprintln!("C vs Rust: worst difference {worst:e}");
    assert!(worst <= 1e-12, "{worst}");
}
