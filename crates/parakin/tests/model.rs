//! Robot files: the built-in robots, round trips, and every validation error with its message
//! (issue 2).

use parakin::Robot;

fn paper_text() -> String {
    Robot::builtin("paper").unwrap().to_toml()
}

fn err(text: &str) -> String {
    Robot::from_toml_str(text).unwrap_err().to_string()
}

#[test]
fn paper_robot_is_spec_section_3() {
    let r = Robot::builtin("paper").unwrap();
    assert_eq!(r.n_legs(), 4);
    assert!(r.is_redundant());
    let bases = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    let plats = [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)];
    for (i, leg) in r.legs().iter().enumerate() {
        assert_eq!((leg.base.x, leg.base.y), bases[i]);
        assert_eq!((leg.platform.x, leg.platform.y), plats[i]);
        assert_eq!((leg.proximal, leg.distal, leg.elbow), (0.45, 0.45, parakin::model::Elbow::Left));
        let d = leg.dynamics;
        assert_eq!((d.proximal_mass, d.proximal_com, d.proximal_inertia), (1.0, 0.225, 0.016875));
        assert_eq!((d.distal_mass, d.distal_com, d.distal_inertia), (0.6, 0.225, 0.010125));
        assert_eq!((d.rotor_inertia, d.friction, d.torque_limit), (0.002, 0.02, 15.0));
    }
    assert_eq!((r.platform().mass, r.platform().inertia), (2.0, 0.02));
    assert_eq!(r.home(), parakin::Pose::new(0.5, 0.5, 0.0));
    assert_eq!(r.gravity(), nalgebra::Vector2::zeros());
    assert!((r.characteristic_length() - 0.1 * 2f64.sqrt()).abs() < 1e-15);
}

#[test]
fn builtins_and_round_trip() {
    for name in Robot::BUILTIN_NAMES {
        let r = Robot::builtin(name).unwrap();
        assert_eq!(Robot::from_toml_str(&r.to_toml()).unwrap(), r, "{name}");
    }
    assert!(Robot::builtin("ring9").is_none());
    assert!(Robot::builtin("nope").is_none());
}

#[test]
fn spec_example_file_parses_with_defaults() {
    // The docs/formats.md#robot-file example, with only the required keys of a leg.
    let text = r#"
name = "minimal"
[[leg]]
base = [0.0, 0.0]
platform = [-0.1, -0.1]
proximal = 0.45
distal = 0.45
elbow = 1
[[leg]]
base = [1.0, 0.0]
platform = [0.1, -0.1]
proximal = 0.45
distal = 0.45
elbow = 1
[[leg]]
base = [1.0, 1.0]
platform = [0.1, 0.1]
proximal = 0.45
distal = 0.45
elbow = 1
[platform]
home = [0.5, 0.5, 0.0]
"#;
    let r = Robot::from_toml_str(text).unwrap();
    assert_eq!(r.n_legs(), 3);
    assert_eq!(r.legs()[0].dynamics, Robot::builtin("paper").unwrap().legs()[0].dynamics);
}

#[test]
fn syntax_error_has_line_and_column() {
    let text = paper_text().replacen("proximal = 0.45", "proximal = = 0.45", 1);
    let line = text.lines().position(|l| l.contains("= =")).unwrap() + 1;
    let msg = err(&text);
    assert!(msg.starts_with(&format!("line {line}, column ")), "{msg}");
    assert!(!msg.contains('\n'), "one line: {msg}");
}

#[test]
fn arrays_of_the_wrong_length_are_refused_at_their_line() {
    // toml alone hands [f64; N] its first N elements: gravity = [0, 0, -9.81] read as (0, 0)
    for (from, to, says) in [
        ("gravity = [0.0, 0.0]", "gravity = [0.0, 0.0, -9.81]", "3 numbers where 2 belong ([x, y])"),
        ("home = [0.5, 0.5, 0.0]", "home = [0.5, 0.5, 0.0, 7.0]", "4 numbers where 3 belong ([x, y, psi])"),
        ("base = [0.0, 0.0]", "base = [0.0, 0.0, 5.0]", "3 numbers where 2 belong"),
        ("base = [0.0, 0.0]", "base = [0.0]", "1 number where 2 belong"),
        ("platform = [-0.1, -0.1]", "platform = []", "0 numbers where 2 belong"),
        ("com = [0.0, 0.0]", "com = [0.0, 0.0, 1.0]", "3 numbers where 2 belong"),
    ] {
        let text = paper_text();
        assert!(text.contains(from), "{from}");
        let text = text.replacen(from, to, 1);
        let line = text.lines().position(|l| l.contains(to)).unwrap() + 1;
        let msg = err(&text);
        assert!(
            msg.starts_with(&format!("line {line}, column ")) && msg.contains(says),
            "{to} (line {line}): {msg}"
        );
    }
}

#[test]
fn unknown_key() {
    let text = paper_text().replacen("distal = 0.45", "distal = 0.45\ncolour = \"red\"", 1);
    let msg = err(&text);
    assert!(msg.contains("unknown field `colour`"), "{msg}");
    assert!(msg.starts_with("line "), "{msg}");
    let msg = err(&format!("{}\nwheels = 4\n", "wheels = 4\n".to_string() + &paper_text()));
    assert!(msg.contains("wheels"), "{msg}");
}

#[test]
fn missing_key() {
    let text: String =
        paper_text().lines().filter(|l| !l.starts_with("distal = ")).collect::<Vec<_>>().join("\n");
    let msg = err(&text);
    assert!(msg.contains("missing field `distal`"), "{msg}");
    let msg = err("name = \"x\"\n");
    assert!(msg.contains("missing field"), "{msg}");
}

#[test]
fn non_positive_lengths_and_masses() {
    let msg = err(&paper_text().replacen("proximal = 0.45", "proximal = -0.45", 1));
    assert_eq!(msg, "leg 1: proximal must be positive and finite, got -0.45");
    // a huge or tiny value in exponent form, not its 300 digits
    let huge = paper_text().replacen("proximal = 0.45", "proximal = -1e300", 1);
    assert_eq!(err(&huge), "leg 1: proximal must be positive and finite, got -1e300");
    let text = paper_text();
    // The third leg's distal arm.
    let mut n = 0;
    let text: String = text
        .lines()
        .map(|l| {
            if l.starts_with("distal = ") {
                n += 1;
                if n == 3 {
                    return "distal = 0.0".to_string();
                }
            }
            l.to_string()
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(err(&text), "leg 3: distal must be positive and finite, got 0");
    let msg = err(&paper_text().replacen("distal_mass = 0.6", "distal_mass = 0.0", 1));
    assert_eq!(msg, "leg 1: distal_mass must be positive and finite, got 0");
    let msg = err(&paper_text().replacen("mass = 2.0", "mass = -1.0", 1));
    assert_eq!(msg, "platform mass must be positive and finite, got -1", "{msg}");
}

#[test]
fn elbow_must_be_plus_or_minus_one() {
    assert_eq!(
        err(&paper_text().replacen("elbow = 1", "elbow = 0", 1)),
        "leg 1: elbow must be +1 or -1, got 0"
    );
    assert_eq!(
        err(&paper_text().replacen("elbow = 1", "elbow = 2", 2).replacen("elbow = 2", "elbow = 1", 1)),
        "leg 2: elbow must be +1 or -1, got 2"
    );
}

#[test]
fn fewer_than_three_legs() {
    let text = paper_text();
    let legs: Vec<&str> = text.split("[[leg]]").collect();
    // header, leg1, leg2, leg3, leg4 (+ platform table at the end of leg4)
    let platform = &legs[4][legs[4].find("[platform]").unwrap()..];
    let two = format!("{}[[leg]]{}[[leg]]{}{}", legs[0], legs[1], legs[2], platform);
    assert_eq!(err(&two), "a planar parallel robot needs at least 3 legs, this one has 2");
}

#[test]
fn coincident_bases() {
    let msg = err(&paper_text().replacen("base = [1.0, 0.0]", "base = [0.0, 0.0]", 1));
    assert_eq!(msg, "legs 1 and 2 have coincident base joints at (0, 0)");
}

#[test]
fn home_that_does_not_assemble() {
    let msg = err(&paper_text().replacen("home = [0.5, 0.5, 0.0]", "home = [1.2, 0.5, 0.0]", 1));
    assert!(
        msg.starts_with("home pose (1.2, 0.5, 0) does not assemble: leg 1 cannot reach the pose"),
        "{msg}"
    );
    assert!(msg.contains("is 0.270470 m beyond the arm range [0.000000, 0.900000] m"), "{msg}");
}

#[test]
fn non_finite_values() {
    let msg = err(&paper_text().replacen("friction = 0.02", "friction = nan", 1));
    assert_eq!(msg, "leg 1: friction must be finite, and non-negative, got NaN");
    let msg = err(&paper_text().replacen("home = [0.5, 0.5, 0.0]", "home = [0.5, inf, 0.0]", 1));
    assert_eq!(msg, "home y must be finite, got inf");
}

/// A pose a hair out of reach says by how much (issue 33: `0.000000 m beyond the arm range`).
#[test]
fn a_shortfall_below_a_micrometre_is_shown() {
    let robot = Robot::builtin("paper").unwrap();
    // leg 1 at its full reach plus 3 nm
    let reach = robot.legs()[0].proximal + robot.legs()[0].distal;
    let b = robot.legs()[0].platform;
    let dir = nalgebra::Vector2::new(1.0, 1.0).normalize();
    let c = robot.legs()[0].base + dir * (reach + 3e-9);
    let pose = parakin::Pose::new(c.x - b.x, c.y - b.y, 0.0);
    let msg = parakin::kinematics::inverse_kinematics(&robot, &pose).unwrap_err().to_string();
    assert!(
        msg.contains("m is 3e-9 m beyond the arm range") || msg.contains("e-9 m beyond the arm range"),
        "{msg}"
    );
    assert!(!msg.contains("0.000000 m beyond"), "{msg}");
}
