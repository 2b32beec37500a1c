//! `parakin calibrate` from logged drive angles, and the self-calibration a scenario asks for.

use std::path::Path;

use parakin::Robot;

use crate::common::{fails, ok, parakin, read_csv, tmp, write_trajectory};

/// A robot like `paper` with every parameter outside the gauge moved by up to a millimetre (or
/// two milliradians of encoder offset), as a robot file.
fn perturbed_paper(seed: u64) -> Robot {
    let nominal = Robot::builtin("paper").unwrap();
    let gauge = parakin::calibration::Gauge::of(&nominal).unwrap();
    let mut theta = parakin::calibration::geometry(&nominal);
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for (i, v) in theta.iter_mut().enumerate() {
        let name = parakin::calibration::parameter_name(i);
        // leg 2's points move along the fixed direction, the x axis for `paper`
        if gauge.fixed.contains(&name) {
            continue;
        }
        *v += if name.ends_with("encoder_offset") { 2e-3 } else { 1e-3 } * next();
    }
    parakin::calibration::with_geometry(&nominal, "truth", &theta).unwrap()
}

fn poses_of(path: &Path) -> Vec<[f64; 3]> {
    let (h, rows) = read_csv(path);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (x, y, psi) = (col("x"), col("y"), col("psi"));
    rows.iter().map(|r| [r[x].parse().unwrap(), r[y].parse().unwrap(), r[psi].parse().unwrap()]).collect()
}

#[test]
fn calibrate_from_logged_drive_angles_and_recover_held_out_poses() {
    let d = tmp();
    let p = d.path();
    let truth = perturbed_paper(5);
    std::fs::write(p.join("truth.toml"), truth.to_toml()).unwrap();
    // the suggested motion, planned, and the truth's encoders along it (ik writes readings)
    let out =
        ok(&parakin(&["calibrate", "--robot", "paper", "--suggest-path", "--output", "excite.toml"], p));
    assert!(out.contains("identification condition number") && out.contains("wrote excite.toml"), "{out}");
    let planned = parakin(
        &["plan", "--robot", "paper", "--path", "excite.toml", "--ts", "0.004", "--output", "excite.csv"],
        p,
    );
    ok(&planned);
    // the samples it promises are the plan's (it said 13 035 where the plan made 13 025)
    let promised = out.split("Ts = 0.004 s (").nth(1).and_then(|r| r.split(' ').next()).unwrap();
    let made = String::from_utf8_lossy(&planned.stderr);
    assert!(made.contains(&format!(" {promised} samples at Ts = 0.004 s")), "{promised} promised: {made}");
    ok(&parakin(&["ik", "--robot", "truth.toml", "--input", "excite.csv", "--output", "joints.csv"], p));
    let out = ok(&parakin(
        &[
            "calibrate",
            "--robot",
            "paper",
            "--input",
            "joints.csv",
            "--output",
            "cal.toml",
            "--report",
            "report.json",
        ],
        p,
    ));
    assert!(out.contains("residual RMS") && out.contains("leg3.platform.y"), "{out}");
    // the report's layout
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("report.json")).unwrap()).unwrap();
    assert!(r["samples"].as_u64().unwrap() > 10_000);
    let (before, after) =
        (r["residual_rms_before"].as_f64().unwrap(), r["residual_rms_after"].as_f64().unwrap());
    assert!(before > 1e-4 && after < 1e-9, "{before} {after}");
    let params = r["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 21);
    assert_eq!(params[0]["name"], "leg1.distal");
    assert_eq!(params[2]["name"], "leg2.base.x");
    assert_eq!(params[2]["component"], "x");
    assert!(params.iter().all(|q| q["leg"].as_u64().is_some()
        && q["std"].as_f64().is_some()
        && q["nominal"].as_f64().is_some()));
    assert_eq!(r["fixed"].as_array().unwrap().len(), 7);
    assert!(r["condition"]["number"].as_f64().unwrap() > 1.0);
    assert_eq!(r["condition"]["weak"].as_array().unwrap().len(), 3);
    assert!(r["warnings"].as_array().unwrap().is_empty(), "{r}");
    let cal = Robot::from_toml_str(&std::fs::read_to_string(p.join("cal.toml")).unwrap()).unwrap();
    for (a, b) in parakin::calibration::geometry(&cal).iter().zip(parakin::calibration::geometry(&truth)) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    // a held-out motion: fk --method newton with the calibrated robot and with the nominal one
    write_trajectory(&p.join("held.csv"), 0.01, 300);
    ok(&parakin(&["ik", "--robot", "truth.toml", "--input", "held.csv", "--output", "held-joints.csv"], p));
    let want = poses_of(&p.join("held.csv"));
    let error = |robot: &str, out: &str| {
        ok(&parakin(
            &["fk", "--robot", robot, "--input", "held-joints.csv", "--output", out, "--method", "newton"],
            p,
        ));
        poses_of(&p.join(out))
            .iter()
            .zip(&want)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]).max(0.1 * (a[2] - b[2]).abs()))
            .fold(0.0, f64::max)
    };
    let (nominal, calibrated) = (error("paper", "nom.csv"), error("cal.toml", "cal.csv"));
    assert!(calibrated * 10.0 < nominal, "nominal {nominal:.3e}, calibrated {calibrated:.3e}");
    // encoder offsets round trip: ik then fk on the same robot file
    assert!(error("truth.toml", "truth.csv") < 1e-9);
    // an output that cannot be created leaves no report behind
    let out = parakin(
        &[
            "calibrate",
            "--robot",
            "paper",
            "--input",
            "joints.csv",
            "--output",
            "no/such/dir/c.toml",
            "--report",
            "r2.json",
        ],
        p,
    );
    assert!(
        !out.status.success()
            && String::from_utf8_lossy(&out.stderr).contains("cannot create no/such/dir/c.toml")
    );
    assert!(!p.join("r2.json").exists(), "the report of a failed run");
    // one glitched reading (q3 + 0.05 rad on one line) biases the fit: a warning names the line
    let text = std::fs::read_to_string(p.join("joints.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[5000].split(',').map(str::to_string).collect();
    cells[3] = (cells[3].parse::<f64>().unwrap() + 0.05).to_string();
    lines[5000] = cells.join(",");
    std::fs::write(p.join("glitch.csv"), lines.join("\n") + "\n").unwrap();
    let out = ok(&parakin(
        &[
            "calibrate",
            "--robot",
            "paper",
            "--input",
            "glitch.csv",
            "--output",
            "g.toml",
            "--report",
            "g.json",
        ],
        p,
    ));
    assert!(
        out.contains("sample 4999: its residual")
            && out.contains("times the RMS: a glitch in the log")
            && out.contains("that sample is glitch.csv line 5001"),
        "{out}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("g.json")).unwrap()).unwrap();
    assert_eq!(r["outlier"]["sample"], 4999);
    // the clean log has none
    let clean: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("report.json")).unwrap()).unwrap();
    assert!(clean["outlier"].is_null(), "{clean}");
}

#[test]
fn calibrate_refuses_what_it_cannot_use() {
    let d = tmp();
    let p = d.path();
    // the paper's demo path turns the platform 0.25 rad: not enough
    ok(&parakin(&["plan", "--robot", "paper", "--path", "demo", "--ts", "0.004", "--output", "demo.csv"], p));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "demo.csv", "--output", "demo-joints.csv"], p));
    fails(
        &parakin(
            &[
                "calibrate",
                "--robot",
                "paper",
                "--input",
                "demo-joints.csv",
                "--output",
                "c.toml",
                "--report",
                "r.json",
            ],
            p,
        ),
        &["the motion ", "leg", "--suggest-path"],
    );
    assert!(!p.join("c.toml").exists() && !p.join("r.json").exists());
    // a reading that is not a number, placed at its line
    let text = std::fs::read_to_string(p.join("demo-joints.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[4].split(',').map(String::from).collect();
    cells[2] = "NaN".into();
    lines[4] = cells.join(",");
    std::fs::write(p.join("bad.csv"), lines.join("\n") + "\n").unwrap();
    fails(
        &parakin(&["calibrate", "--robot", "paper", "--input", "bad.csv", "--output", "c.toml"], p),
        &["bad.csv line 5, column 'q2': NaN is not a finite number"],
    );
    // a robot without a redundant drive; too few samples
    std::fs::write(p.join("three.csv"), "t,q1,q2,q3\n0,0,1,2\n").unwrap();
    fails(
        &parakin(&["calibrate", "--robot", "paper3", "--input", "three.csv", "--output", "c.toml"], p),
        &["needs a redundant robot"],
    );
    let few: Vec<&str> = text.lines().take(50).collect();
    std::fs::write(p.join("few.csv"), few.join("\n") + "\n").unwrap();
    fails(
        &parakin(&["calibrate", "--robot", "paper", "--input", "few.csv", "--output", "c.toml"], p),
        &["49 samples give 49 redundant equations for 21 unknown parameters: log at least 210 samples"],
    );
    fails(
        &parakin(
            &["calibrate", "--robot", "paper", "--input", "demo-joints.csv", "--output", "demo-joints.csv"],
            p,
        ),
        &["--output demo-joints.csv is also an input"],
    );
    fails(
        &parakin(
            &[
                "calibrate",
                "--robot",
                "paper",
                "--input",
                "demo-joints.csv",
                "--output",
                "c.toml",
                "--report",
                "demo-joints.csv",
            ],
            p,
        ),
        &["--report demo-joints.csv is also an input"],
    );
    fails(
        &parakin(
            &[
                "calibrate",
                "--robot",
                "paper",
                "--input",
                "demo-joints.csv",
                "--input",
                "./demo-joints.csv",
                "--output",
                "c.toml",
            ],
            p,
        ),
        &["--input ./demo-joints.csv is given twice"],
    );
    assert!(!p.join("c.toml").exists());
}

#[test]
fn simulate_self_calibrates_where_the_scenario_asks() {
    let d = tmp();
    let p = d.path();
    let sc = "robot = \"paper\"\nduration = 2.0\nts = 0.004\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n[sensor]\ncounts = 65536\n[calibration]\nbase = [[0.0, 0.0], [0.0, 0.0], [-0.0004, 0.0002], [0.0, -0.0005]]\ndistal = [-0.0002, 0.0003, 0.0002, 0.0]\nencoder_offset = [0.001, -0.0005, 0.0, 0.0008]\n[calibrate]\n";
    // the scenario in a folder of its own, the output relative to where the command runs
    std::fs::create_dir(p.join("cfg")).unwrap();
    std::fs::write(p.join("cfg/s.toml"), sc).unwrap();
    let out = ok(&parakin(&["simulate", "cfg/s.toml", "--output", "o"], p));
    assert!(out.contains("self-calibration from") && out.contains("nominal -> calibrated model"), "{out}");
    for f in [
        "nominal/summary.json",
        "calibrated/summary.json",
        "calibration/calibrated.toml",
        "calibration/report.json",
    ] {
        assert!(p.join("o").join(f).exists(), "{f}");
    }
    // these calibration errors are all outside the gauge: the calibrated model's Newton
    // estimates come ten times closer to the truth
    let rms = |f: &str| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p.join("o").join(f)).unwrap()).unwrap();
        let e = &s["estimators"][0]["rms_error_true"];
        (0..3).map(|k| e[k].as_f64().unwrap()).collect::<Vec<_>>()
    };
    let (before, after) = (rms("nominal/summary.json"), rms("calibrated/summary.json"));
    assert!(
        after[2] * 10.0 < before[2] && after[0].hypot(after[1]) * 3.0 < before[0].hypot(before[1]),
        "{before:?} {after:?}"
    );
    std::fs::write(p.join("bad.toml"), sc.replace("[calibrate]\n", "[calibrate]\nspeed = 3\n")).unwrap();
    fails(&parakin(&["simulate", "bad.toml", "--output", "bad"], p), &["bad.toml", "unknown field `speed`"]);
    std::fs::write(p.join("bad.toml"), sc.replace("[calibrate]\n", "[calibrate]\nmax_std = -1.0\n")).unwrap();
    fails(
        &parakin(&["simulate", "bad.toml", "--output", "bad"], p),
        &["bad.toml: [calibrate]: max_std must be a positive number, got -1"],
    );
    assert!(!p.join("bad").exists());
}
