//! `parakin fk`: the direct kinematics of logged drive angles, method by method, with the
//! status column's flags (faults, gaps, near-singular, out of reach) and the method registry.

use parakin::Robot;
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

use crate::common::{fails, ok, parakin, read_csv, tmp, write_trajectory};

fn fk_round_trip(method: &str, extra: &[&str], tol: f64) {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 1000);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let mut args =
        vec!["fk", "--robot", "paper", "--input", "joints.csv", "--output", "poses.csv", "--method", method];
    args.extend_from_slice(extra);
    ok(&parakin(&args, p));
    let (h, rows) = read_csv(&p.join("poses.csv"));
    assert_eq!(h[..4].join(","), "t,x,y,psi");
    assert_eq!(h[h.len() - 2], "status");
    assert_eq!(h.last().unwrap(), "condition");
    let (_, traj) = read_csv(&p.join("traj.csv"));
    assert_eq!(rows.len(), traj.len());
    let mut worst: f64 = 0.0;
    for (r, t) in rows.iter().zip(&traj) {
        assert_eq!(r[r.len() - 2], "ok");
        let c: f64 = r.last().unwrap().parse().unwrap();
        assert!((1.0..10.0).contains(&c), "condition {c}");
        for c in 0..4 {
            worst = worst.max((r[c].parse::<f64>().unwrap() - t[c].parse::<f64>().unwrap()).abs());
        }
    }
    assert!(worst < tol, "{method}: worst {worst}");
    if method.starts_with("newton") {
        // With dq and ddq in the input, Newton writes velocities and accelerations (eqs. 20, 21).
        assert_eq!(h.join(","), "t,x,y,psi,vx,vy,omega,ax,ay,alpha,status,condition");
        for (r, t) in rows.iter().zip(&traj) {
            for c in 4..10 {
                let (a, b) = (r[c].parse::<f64>().unwrap(), t[c].parse::<f64>().unwrap());
                assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "column {c}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn fk_newton_recovers_the_trajectory() {
    fk_round_trip("newton", &[], 1e-12);
    fk_round_trip("newton-x", &[], 1e-12);
}

#[test]
fn fk_estimators_track_the_trajectory() {
    // The paper's real-time setting: Ts = 0.002 s from the file, K = 10; the measured dq columns
    // are used. Feedback's one-sample lead is x' Ts = 0.32 mm here.
    fk_round_trip("feedback", &["--gain", "10"], 6e-4);
    // Compensated, what is left is the O(Ts^2) term over k Ts: about Ts |x''| / (2 k) = 3e-5 m.
    fk_round_trip("feedback", &["--gain", "10,10,10,10", "--compensate-lead"], 1e-4);
    fk_round_trip("feedforward", &["--desired", "traj.csv"], 2e-3);
}

#[test]
fn fk_flags_faults_and_carries_on() {
    let d = tmp();
    let p = d.path();
    let robot = Robot::builtin("paper").unwrap();
    let mut s = String::from("t,q1,q2,q3,q4\n");
    for k in 0..50 {
        let x = circle_motion(&robot, 0.08, 2.0, k as f64 * 0.02).0;
        let mut q = inverse_kinematics(&robot, &x).unwrap().q1();
        if k == 10 {
            q[1] = f64::NAN;
        }
        if k == 20 {
            q[3] += 2.5;
        }
        s += &format!(
            "{},{}\n",
            k as f64 * 0.02,
            q.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
        );
    }
    std::fs::write(p.join("j.csv"), s).unwrap();
    for method in ["feedback", "newton"] {
        ok(&parakin(
            &[
                "fk",
                "--robot",
                "paper",
                "--input",
                "j.csv",
                "--output",
                "o.csv",
                "--method",
                method,
                "--start",
                "0.5,0.5,0",
            ],
            p,
        ));
        let (_, rows) = read_csv(&p.join("o.csv"));
        let status = |r: &Vec<String>| r[r.len() - 2].clone();
        assert_eq!(status(&rows[10]), "nonfinite:q2", "{method}");
        if method == "feedback" {
            assert_eq!(status(&rows[20]), "jump:q4");
        }
        assert_eq!(status(&rows[49]), "ok");
        assert!(rows.iter().all(|r| r[1..4].iter().all(|v| v.parse::<f64>().unwrap().is_finite())));
    }
}

/// A dead encoder (q2 reads NaN from sample 10 to 59): `newton-fdi` isolates it and goes on with
/// the other three drives, the status column saying `isolated:q2`, and takes it back after its
/// readings return; `newton` holds its estimate there (`nonfinite:q2`).
#[test]
fn fk_newton_fdi_goes_on_without_a_dead_encoder() {
    let d = tmp();
    let p = d.path();
    let robot = Robot::builtin("paper").unwrap();
    let mut s = String::from("t,q1,q2,q3,q4\n");
    let mut truth = Vec::new();
    for k in 0..200 {
        let x = circle_motion(&robot, 0.08, 2.0, k as f64 * 0.002).0;
        let mut q = inverse_kinematics(&robot, &x).unwrap().q1();
        if (10..60).contains(&k) {
            q[1] = f64::NAN;
        }
        truth.push(x);
        s += &format!(
            "{},{}\n",
            k as f64 * 0.002,
            q.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
        );
    }
    std::fs::write(p.join("j.csv"), s).unwrap();
    let start = format!("{},{},{}", truth[0].x, truth[0].y, truth[0].z);
    for method in ["newton-fdi", "newton"] {
        let args = ["fk", "--robot", "paper", "--input", "j.csv", "--output", "o.csv", "--method", method];
        let out = parakin(&[&args[..], &["--start", &start]].concat(), p);
        ok(&out);
        let err = String::from_utf8_lossy(&out.stderr);
        // newton-fdi: the 50 dead samples and the 49 before q2's readmission (50 clean samples)
        let flagged = if method == "newton" { "50 flagged" } else { "99 flagged" };
        assert!(err.contains(flagged), "{method}: {err}");
        let (_, rows) = read_csv(&p.join("o.csv"));
        let status = |k: usize| rows[k][rows[k].len() - 2].clone();
        let error = |k: usize| {
            let (x, y) = (rows[k][1].parse::<f64>().unwrap(), rows[k][2].parse::<f64>().unwrap());
            (x - truth[k].x).hypot(y - truth[k].y)
        };
        if method == "newton-fdi" {
            assert!(
                (10..60).all(|k| status(k) == "isolated:q2"),
                "{:?}",
                (10..60).map(status).collect::<Vec<_>>()
            );
            assert!((10..60).all(|k| error(k) < 1e-9), "the three other drives give the pose");
            assert!((60..109).all(|k| status(k) == "isolated:q2") && (109..200).all(|k| status(k) == "ok"));
        } else {
            assert!((10..60).all(|k| status(k) == "nonfinite:q2"));
            assert!(error(59) > 1e-3, "held 50 samples behind the motion");
        }
        assert!((0..10).all(|k| status(k) == "ok"));
    }
}

#[test]
fn fk_reports_and_bridges_missing_samples() {
    // Drop samples 30 and 31 of a joints file: the estimators integrate over the gap and the
    // status column says `gap:2`; the result matches the complete file's within a few counts.
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 400);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "full.csv"], p));
    let text = std::fs::read_to_string(p.join("full.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut: Vec<&str> =
        lines.iter().enumerate().filter(|(i, _)| *i != 31 && *i != 32).map(|(_, l)| *l).collect();
    // without the dq columns, so the velocities are differenced across the gap
    let strip = |ls: &[&str]| {
        ls.iter().map(|l| l.split(',').take(5).collect::<Vec<_>>().join(",")).collect::<Vec<_>>().join("\n")
    };
    std::fs::write(p.join("gap.csv"), strip(&cut)).unwrap();
    std::fs::write(p.join("nogap.csv"), strip(&lines)).unwrap();
    for method in ["feedback", "newton-fdi"] {
        ok(&parakin(
            &["fk", "--robot", "paper", "--input", "gap.csv", "--output", "g.csv", "--method", method],
            p,
        ));
        ok(&parakin(
            &["fk", "--robot", "paper", "--input", "nogap.csv", "--output", "n.csv", "--method", method],
            p,
        ));
        let (_, g) = read_csv(&p.join("g.csv"));
        let (_, n) = read_csv(&p.join("n.csv"));
        assert_eq!(g[30][g[30].len() - 2], "gap:2", "{method}");
        assert_eq!(g.len() + 2, n.len());
        let (a, b) = (g.last().unwrap(), n.last().unwrap());
        for c in 1..4 {
            let (x, y) = (a[c].parse::<f64>().unwrap(), b[c].parse::<f64>().unwrap());
            assert!((x - y).abs() < 1e-5, "{method} column {c}: {x} vs {y}");
        }
    }
}

#[test]
fn fk_near_a_singularity_degrades_gracefully() {
    // Towards the edge of the workspace (leg 1 stretching): the condition number in the output
    // grows, the status says near-singular, and nothing is NaN.
    let d = tmp();
    let p = d.path();
    let robot = Robot::builtin("paper").unwrap();
    let mut s = String::from("t,q1,q2,q3,q4\n");
    for k in 0..60 {
        let r = 0.9 - 0.1 * 10f64.powf(-(k as f64) / 10.0);
        let x = parakin::Pose::new(0.1 + r / 2f64.sqrt(), 0.1 + r / 2f64.sqrt(), 0.0);
        let q = inverse_kinematics(&robot, &x).unwrap().q1();
        s += &format!(
            "{},{}\n",
            k as f64 * 0.01,
            q.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
        );
    }
    std::fs::write(p.join("edge.csv"), s).unwrap();
    ok(&parakin(
        &[
            "fk",
            "--robot",
            "paper",
            "--input",
            "edge.csv",
            "--output",
            "e.csv",
            "--method",
            "newton",
            "--start",
            "0.66,0.66,0",
            "--max-condition",
            "50",
        ],
        p,
    ));
    let (_, rows) = read_csv(&p.join("e.csv"));
    let cond: Vec<f64> =
        rows.iter().map(|r| r.last().unwrap().parse::<f64>().unwrap_or(f64::INFINITY)).collect();
    assert!(cond[59] > 10.0 * cond[0], "{} vs {}", cond[59], cond[0]);
    assert!(rows.iter().any(|r| r[r.len() - 2] == "near-singular"));
    assert!(rows.iter().all(|r| r[1..4].iter().all(|v| v.parse::<f64>().unwrap().is_finite())));
}

#[test]
fn fk_bad_inputs() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("j.csv"), "t,q1,q2,q3\n0,1,2,3\n0.1,1,2,3\n").unwrap();
    let fk = |extra: &[&str]| {
        let mut a = vec!["fk", "--robot", "paper", "--input", "j.csv", "--output", "o.csv"];
        a.extend_from_slice(extra);
        parakin(&a, p)
    };
    fails(&fk(&[]), &["j.csv: missing column 'q4' (robot 'paper' has 4 drives)"]);
    std::fs::write(p.join("j.csv"), "t,q1,q2,q3,q4\n0,1,2,3,4\n0.1,1,2,3,4\n0.25,1,2,3,4\n").unwrap();
    fails(
        &fk(&["--method", "feedback"]),
        &["j.csv line 4: the step", "is not a whole number of sampling periods of 0.1 s", "--ts"],
    );
    std::fs::write(p.join("j.csv"), "t,q1,q2,q3,q4\n0,1,2,3,4\n0.1,1,2,3,4\n0.3,1,2,3,4\n").unwrap();
    fails(
        &fk(&["--method", "feedback", "--ts", "0.02", "--gain", "150"]),
        &["feedback gain k1 = 150 is outside the stability bound 0 <= k < 2/Ts = 100"],
    );
    fails(&fk(&["--method", "feedback", "--ts", "0.02", "--gain", "1,2"]), &["--gain has 2 values"]);
    fails(&fk(&["--method", "feedforward", "--ts", "0.02"]), &["needs --desired"]);
    fails(&fk(&["--start", "0.5,0.5"]), &["--start '0.5,0.5' is not three finite numbers"]);
    // an option the method does not use is refused, not ignored (a stranger's glitched reading
    // came out of newton as an `ok` pose 26 cm off with --max-drive-step given)
    for (extra, why) in [
        (
            &["--max-drive-step", "0.5"][..],
            "--max-drive-step is the feedback and feedforward estimators' (method newton solves",
        ),
        (
            &["--method", "newton-fdi", "--max-drive-step", "0.5"],
            "method newton-fdi solves each sample on its own; newton-fdi isolates",
        ),
        (&["--gain", "5"], "--gain is the feedback estimator's (eq. 35); method newton takes none"),
        (&["--compensate-lead"], "--compensate-lead is the feedback estimator's; method newton has no lead"),
        (
            &["--method", "feedback", "--ts", "0.1", "--epsilon", "1e-9"],
            "--epsilon and --max-iterations are Newton's",
        ),
        (
            &["--method", "newton-x", "--counts", "4096"],
            "--counts and --calibration-tolerance set newton-fdi's threshold; method newton-x",
        ),
        (
            &["--method", "feedback", "--max-drive-step=-1"],
            "--max-drive-step must be a positive angle [rad], got -1",
        ),
        (
            &["--method", "newton-fdi", "--calibration-tolerance", "nan"],
            "--calibration-tolerance must be a non-negative length [m], got NaN",
        ),
        (&["--max-iterations", "0"], "--max-iterations must be at least 1"),
        // a number's parser names the option and the value
        (&["--method", "newton-fdi", "--counts=-5"], "--counts '-5': invalid digit"),
        (&["--epsilon", "abc"], "--epsilon 'abc': invalid float literal"),
        (&["--max-condition", "nan"], "--max-condition must be above 1 (a condition number), got NaN"),
    ] {
        fails(&fk(extra), &[why]);
    }
    assert!(!p.join("o.csv").exists());
}

/// The registry of methods (issue 13): `fk --method`, the scenario's `[[estimator]]` and the C
/// interface's `parakin_estimator_create` accept exactly the library's `Method::ALL` names.
#[test]
#[allow(unsafe_code)]
fn every_interface_takes_exactly_the_registrys_methods() {
    use parakin::direct::Method;
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    let d = tmp();
    let p = d.path();
    // The command line: the help lists the registry, every name runs, another name is refused.
    let help = ok(&parakin(&["fk", "--help"], p));
    // (after the options: "Methods (--method):", a name and its description a line)
    let listed: Vec<&str> = help
        .split("Methods (--method):\n")
        .nth(1)
        .unwrap_or("")
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(listed, names, "{help}");
    assert!(help.contains(&format!("[possible values: {}]", names.join(", "))), "{help}");
    write_trajectory(&p.join("traj.csv"), 0.002, 20);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    for m in &names {
        let out = format!("poses-{m}.csv");
        let mut args =
            vec!["fk", "--robot", "paper", "--input", "joints.csv", "--output", &out, "--method", m];
        if Method::ALL.iter().any(|x| x.name() == *m && x.needs_desired()) {
            args.extend(["--desired", "traj.csv"]);
        }
        ok(&parakin(&args, p));
    }
    let out = parakin(
        &["fk", "--robot", "paper", "--input", "joints.csv", "--output", "x.csv", "--method", "lm"],
        p,
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("[possible values: {}]", names.join(", "))), "{err}");
    // The scenario file: all of them in one run; another name is refused with the list.
    let mut sc = String::from(
        "robot = \"paper\"\nduration = 0.1\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n",
    );
    for m in &names {
        sc += &format!("[[estimator]]\nmethod = \"{m}\"\n");
    }
    std::fs::write(p.join("all.toml"), &sc).unwrap();
    let text = ok(&parakin(&["simulate", "all.toml", "--output", "all"], p));
    for m in &names {
        assert!(text.contains(m), "{m} not in {text}");
    }
    std::fs::write(p.join("lm.toml"), sc.replace("method = \"feedback\"", "method = \"lm\"")).unwrap();
    fails(
        &parakin(&["simulate", "lm.toml", "--output", "lm"], p),
        &["estimator method `lm`: newton, newton-x, newton-fdi, feedforward or feedback"],
    );
    // The C interface.
    use parakin_ffi::*;
    let mut robot: *mut ParakinRobot = std::ptr::null_mut();
    // SAFETY: valid NUL-terminated strings and out-pointers; every handle is freed.
    unsafe {
        assert_eq!(parakin_robot_builtin(c"paper".as_ptr(), &mut robot), ParakinStatus::Ok);
        for m in Method::ALL.iter().map(|m| std::ffi::CString::new(m.name()).unwrap()).chain([c"lm".into()]) {
            let mut est: *mut ParakinEstimator = std::ptr::null_mut();
            let code = parakin_estimator_create(robot, m.as_ptr(), 0.002, &mut est);
            if m.as_bytes() == b"lm" {
                assert_eq!(code, ParakinStatus::InvalidArgument);
                let msg = std::ffi::CStr::from_ptr(parakin_last_error()).to_string_lossy().into_owned();
                assert!(msg.contains("estimator method `lm`"), "{msg}");
                assert!(est.is_null());
            } else {
                assert_eq!(code, ParakinStatus::Ok, "{m:?}");
                parakin_estimator_free(est);
            }
        }
        parakin_robot_free(robot);
    }
}

/// Issue 17's report: after a one-sample spike on q2 (isolated, recovering), a +0.3 rad step on
/// q1 gave 101 samples of `singular`. Now the spike isolates q2, the step isolates q1 for the rest
/// of the run, nothing reads `singular`, and the pose is the true one throughout.
#[test]
fn a_spike_then_a_step_is_isolated_not_singular() {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 1000);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let (h, rows) = read_csv(&p.join("joints.csv"));
    let (i1, i2) = (h.iter().position(|c| c == "q1").unwrap(), h.iter().position(|c| c == "q2").unwrap());
    let mut text = h[..5].join(",") + "\n";
    for (k, row) in rows.iter().enumerate() {
        let mut v: Vec<f64> = row[..5].iter().map(|x| x.parse().unwrap()).collect();
        if k == 200 {
            v[i2] += 0.5;
        }
        if k >= 400 {
            v[i1] += 0.3;
        }
        text += &(v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",") + "\n");
    }
    std::fs::write(p.join("faulty.csv"), text).unwrap();
    ok(&parakin(
        &[
            "fk",
            "--robot",
            "paper",
            "--input",
            "faulty.csv",
            "--output",
            "poses.csv",
            "--method",
            "newton-fdi",
        ],
        p,
    ));
    let (ph, poses) = read_csv(&p.join("poses.csv"));
    let st = ph.iter().position(|c| c == "status").unwrap();
    let (_, truth) = read_csv(&p.join("traj.csv"));
    assert!(poses.iter().all(|r| r[st] != "singular"), "a sample reads singular");
    assert_eq!(poses[200][st], "isolated:q2");
    assert!(poses[400..].iter().all(|r| r[st] == "isolated:q1"), "q1 isolated from the step on");
    let worst = poses
        .iter()
        .zip(&truth)
        .flat_map(|(a, b)| {
            (1..4).map(move |c| (a[c].parse::<f64>().unwrap() - b[c].parse::<f64>().unwrap()).abs())
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "worst pose error {worst}");
}

/// What a stranger trying today's features met: `fk` says the period it uses and where it came
/// from (a jittered time stamp halves it, which the gap labels alone did not explain), a `--ts`
/// that does not fit is not answered with "give --ts", a `.npy` input and a folder as output are
/// refused with their reasons.
#[test]
fn fk_says_its_period_and_refuses_what_it_cannot_read() {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 100);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let fk = |extra: &[&str]| {
        let mut a = vec!["fk", "--robot", "paper", "--method", "feedback", "--output", "o.csv"];
        a.extend_from_slice(extra);
        parakin(&a, p)
    };
    let out = fk(&["--input", "joints.csv"]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("at Ts = 0.002") && err.contains("(the smallest step of t)"), "{err}");
    let err = String::from_utf8_lossy(&fk(&["--input", "joints.csv", "--ts", "0.002"]).stderr).into_owned();
    assert!(err.contains("at Ts = 0.002 s (--ts)"), "{err}");
    fails(
        &fk(&["--input", "joints.csv", "--ts", "0.0007"]),
        &["not a whole number of --ts 0.0007 s", "is --ts the file's sampling period?"],
    );
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.npy"], p));
    fails(&fk(&["--input", "joints.npy"]), &["joints.npy: a NumPy table: parakin reads CSV"]);
    std::fs::create_dir(p.join("folder")).unwrap();
    let out = parakin(&["fk", "--robot", "paper", "--input", "joints.csv", "--output", "folder/"], p);
    fails(&out, &["cannot write folder/: it is a directory"]);
}

/// An estimate that a wild sample took out of the robot's reach is labelled `unreachable:legI`
/// (it read `near-singular`, as a good estimate with a large condition number would), and the
/// feedback estimator recovers with the good samples after it.
#[test]
fn fk_labels_an_estimate_out_of_reach_and_recovers() {
    let d = tmp();
    let p = d.path();
    let robot = Robot::builtin("paper").unwrap();
    let q = inverse_kinematics(&robot, &robot.home()).unwrap().q1();
    let good = q.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",");
    let mut s = String::from("t,q1,q2,q3,q4\n");
    for k in 0..800 {
        let row = match k {
            1 => "0,0,0,0".to_string(),
            2 => "3,3,3,3".to_string(),
            _ => good.clone(),
        };
        s += &format!("{},{row}\n", k as f64 * 0.002);
    }
    std::fs::write(p.join("j.csv"), s).unwrap();
    ok(&parakin(
        &[
            "fk",
            "--robot",
            "paper",
            "--input",
            "j.csv",
            "--output",
            "o.csv",
            "--method",
            "feedback",
            "--max-drive-step",
            "10",
        ],
        p,
    ));
    let (_, rows) = read_csv(&p.join("o.csv"));
    let status = |k: usize| rows[k][rows[k].len() - 2].clone();
    assert!(status(1).starts_with("unreachable:leg"), "{}", status(1));
    assert!(!rows.iter().any(|r| r[r.len() - 2] == "near-singular"));
    assert_eq!(status(799), "ok");
    let home = robot.home();
    let last = &rows[799];
    let x: Vec<f64> = last[1..4].iter().map(|v| v.parse().unwrap()).collect();
    assert!((x[0] - home.x).abs() < 1e-9 && (x[1] - home.y).abs() < 1e-9, "{x:?}");
}

/// The period `fk` infers is said as a person reads it (issue 33: `Ts = 0.00199999999995 s`).
#[test]
fn the_inferred_period_reads_as_a_number() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("poses.csv"),
        "t,x,y,psi\n0,0.5,0.5,0\n0.00199999999995,0.5,0.5,0\n0.004,0.5,0.5,0\n0.006,0.5,0.5,0\n",
    )
    .unwrap();
    ok(&parakin(&["ik", "--robot", "paper", "--input", "poses.csv", "--output", "q.csv"], p));
    let out = parakin(
        &["fk", "--robot", "paper", "--input", "q.csv", "--output", "e.csv", "--method", "newton"],
        p,
    );
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("at Ts = 0.002 s (the smallest step of t)"), "{err}");
}
