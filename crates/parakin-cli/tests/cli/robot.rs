//! `parakin robot`: show a robot file or a built-in robot, export it for MuJoCo.

use parakin::Robot;
use parakin::kinematics::inverse_kinematics;

use crate::common::{fails, ok, parakin, tmp};

#[test]
fn robot_show_round_trips() {
    let d = tmp();
    let text = ok(&parakin(&["robot", "show", "paper"], d.path()));
    assert!(text.contains("[[leg]]") && text.contains("home = [0.5, 0.5, 0.0]"));
    assert_eq!(Robot::from_toml_str(&text).unwrap(), Robot::builtin("paper").unwrap());
    std::fs::write(d.path().join("r.toml"), &text).unwrap();
    assert_eq!(ok(&parakin(&["robot", "show", "r.toml"], d.path())), text);
}

#[test]
fn robot_show_bad_files() {
    let d = tmp();
    let good = Robot::builtin("paper").unwrap().to_toml();
    std::fs::write(d.path().join("bad.toml"), good.replacen("elbow = 1", "elbow = 3", 1)).unwrap();
    fails(
        &parakin(&["robot", "show", "bad.toml"], d.path()),
        &["bad.toml: leg 1: elbow must be +1 or -1, got 3"],
    );
    std::fs::write(d.path().join("syntax.toml"), good.replacen("distal = 0.45", "distal = [", 1)).unwrap();
    fails(&parakin(&["robot", "show", "syntax.toml"], d.path()), &["syntax.toml: line ", "column"]);
    fails(&parakin(&["robot", "show", "nosuch"], d.path()), &["neither a built-in robot", "paper"]);
}

#[test]
fn robot_export_writes_the_mujoco_model() {
    let d = tmp();
    let xml = ok(&parakin(&["robot", "export", "--format", "mjcf", "paper"], d.path()));
    assert!(xml.trim_start().starts_with("<!--") && xml.trim_end().ends_with("</mujoco>"));
    // the names users' scripts rely on, each once
    for name in
        ["<body name=\"platform\"", "<key name=\"home\"", "<motor name=\"drive1\"", "<motor name=\"drive4\""]
    {
        assert_eq!(xml.matches(name).count(), 1, "{name}");
    }
    assert_eq!(xml.matches("<connect ").count(), 4);
    assert_eq!(xml.matches("<body ").count(), 9);
    // every element that opens is closed (a well-formed document, checked by MuJoCo in the
    // Python tests)
    for tag in ["mujoco", "worldbody", "body", "equality", "actuator", "keyframe", "option", "default"] {
        let opened = xml
            .lines()
            .map(str::trim)
            .filter(|l| {
                (l.starts_with(&format!("<{tag} ")) || l.starts_with(&format!("<{tag}>")))
                    && !l.ends_with("/>")
            })
            .count();
        assert_eq!(opened, xml.matches(&format!("</{tag}>")).count(), "{tag}");
    }
    // the keyframe's drive angles are the inverse kinematics at home (joint order: q_i, elbow_i)
    let key = xml.split("qpos=\"").nth(1).unwrap().split('"').next().unwrap();
    let qpos: Vec<f64> = key.split(' ').map(|v| v.parse().unwrap()).collect();
    let robot = Robot::builtin("paper").unwrap();
    let q = inverse_kinematics(&robot, &robot.home()).unwrap().q1();
    assert_eq!(qpos.len(), 2 * 4 + 3);
    for i in 0..4 {
        assert_eq!(qpos[2 * i], q[i]);
    }
    assert_eq!(&qpos[8..], &[0.5, 0.5, 0.0]);
    std::fs::write(d.path().join("r.toml"), robot.to_toml()).unwrap();
    assert_eq!(ok(&parakin(&["robot", "export", "--format", "mjcf", "r.toml"], d.path())), xml);
    fails(
        &parakin(&["robot", "export", "--format", "mjcf", "nosuch"], d.path()),
        &["neither a built-in robot"],
    );
    let bad = parakin(&["robot", "export", "--format", "urdf", "paper"], d.path());
    assert!(!bad.status.success());
}
