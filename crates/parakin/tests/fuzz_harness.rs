//! The fuzz targets' bodies, shared by `fuzz/fuzz_targets/*` (cargo fuzz) and by
//! `tests/fuzz_corpus.rs`, which runs the seed corpus in the regular tests. Each must return
//! normally on any input: an error is fine, a panic or a non-finite estimate is a finding.
#![allow(dead_code)]

use parakin::direct::{
    DirectKinematics, Feedback, FeedbackOptions, Feedforward, FeedforwardOptions, Newton, NewtonOptions,
    Sample,
};
use parakin::trajectory::gcode::{GcodeOptions, parse};
use parakin::trajectory::{Limits, PathSpec, Plan};
use parakin::{Pose, Robot};

/// Plans a parsed path if it is small enough to plan quickly, and samples it.
fn plan_small(spec: &PathSpec) {
    let length: f64 = spec.segments.iter().map(|s| s.geometry.length()).sum();
    if spec.segments.len() > 40 || !(length < 5.0) {
        return;
    }
    if let Ok(plan) = Plan::new(spec, 0.01)
        && plan.total_samples() < 200_000
    {
        for k in (0..=plan.total_samples()).step_by(97) {
            let s = plan.sample(k);
            assert!(s.pose.iter().chain(s.velocity.iter()).all(|v| v.is_finite()), "non-finite sample");
        }
    }
}

/// A robot file: parse and validate.
pub fn robot_file(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Ok(robot) = Robot::from_toml_str(&text) {
        // a valid robot round-trips through its file form
        assert_eq!(Robot::from_toml_str(&robot.to_toml()).as_ref(), Ok(&robot));
    }
}

/// A path file: parse, and plan when small.
pub fn path_file(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Ok(spec) = PathSpec::from_toml_str(&text) {
        plan_small(&spec);
    }
}

/// A G-code program: parse, and plan when small.
pub fn gcode(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let opts =
        GcodeOptions::at(nalgebra::Vector2::new(0.5, 0.5), Pose::new(0.5, 0.5, 0.0), Limits::default());
    if let Ok(program) = parse(&text, &opts) {
        plan_small(&program.path);
    }
}

/// The estimator steps with arbitrary floats: statuses, never a panic, and a finite estimate.
pub fn estimator_step(data: &[u8]) {
    let robot = Robot::builtin("paper").unwrap();
    let floats: Vec<f64> = data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    let mut fb = Feedback::new(robot.clone(), FeedbackOptions { ts: 0.002, ..Default::default() }).unwrap();
    let mut ff =
        Feedforward::new(robot.clone(), FeedforwardOptions { ts: 0.002, ..Default::default() }).unwrap();
    let mut nw = Newton::new(robot.clone(), NewtonOptions::default());
    let home = robot.home();
    let q0 = parakin::kinematics::inverse_kinematics(&robot, &home).unwrap().q1();
    for e in [&mut fb as &mut dyn DirectKinematics, &mut ff, &mut nw] {
        e.reset(home, &q0);
    }
    for chunk in floats.chunks(7) {
        if chunk.len() < 4 {
            break;
        }
        let q = &chunk[..4];
        let desired = (chunk.len() == 7).then(|| Pose::new(chunk[4], chunk[5], chunk[6]));
        for e in [&mut fb as &mut dyn DirectKinematics, &mut ff, &mut nw] {
            let _ = e.step(&Sample { q, dq: None, ddq: None, desired, missed: 0 });
            assert!(e.pose().iter().all(|v| v.is_finite()), "{}: non-finite estimate", e.name());
        }
    }
}
