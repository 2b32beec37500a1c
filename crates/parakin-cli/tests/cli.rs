//! End-to-end: the built binary on files in temporary folders (issues 2 and 3), including bad
//! files, which must give one clear line, a non-zero exit and no output file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use parakin::Robot;
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

fn parakin(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_parakin")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// A failing run: exit code 1, exactly one line on stderr, which contains each of `needles`.
fn fails(out: &Output, needles: &[&str]) {
    assert_eq!(out.status.code(), Some(1), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("parakin: error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "'{n}' not in: {err}");
    }
    assert!(!err.contains("panicked"));
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect();
    (h, rows)
}

/// Writes the test motion as a trajectory CSV.
fn write_trajectory(path: &Path, ts: f64, steps: usize) {
    let robot = Robot::builtin("paper").unwrap();
    let mut s = String::from("t,x,y,psi,vx,vy,omega,ax,ay,alpha\n");
    for k in 0..=steps {
        let t = k as f64 * ts;
        let (x, v, a) = circle_motion(&robot, 0.08, 2.0, t);
        let f: Vec<String> = x.iter().chain(v.iter()).chain(a.iter()).map(|c| c.to_string()).collect();
        s += &format!("{t},{}\n", f.join(","));
    }
    std::fs::write(path, s).unwrap();
}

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

#[test]
fn ik_writes_joints_with_velocities_and_accelerations() {
    let d = tmp();
    write_trajectory(&d.path().join("traj.csv"), 0.01, 300);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], d.path()));
    let (h, rows) = read_csv(&d.path().join("joints.csv"));
    assert_eq!(h.join(","), "t,q1,q2,q3,q4,dq1,dq2,dq3,dq4,ddq1,ddq2,ddq3,ddq4");
    assert_eq!(rows.len(), 301);
    let robot = Robot::builtin("paper").unwrap();
    let num = |s: &str| s.parse::<f64>().unwrap();
    for (k, row) in rows.iter().enumerate() {
        let x = circle_motion(&robot, 0.08, 2.0, k as f64 * 0.01).0;
        let q = inverse_kinematics(&robot, &x).unwrap().q1();
        for i in 0..4 {
            // Unwrapped, so equal modulo 2 pi; continuous along the file.
            assert!(parakin::wrap_angle(num(&row[1 + i]) - q[i]).abs() < 1e-13);
            if k > 0 {
                assert!((num(&row[1 + i]) - num(&rows[k - 1][1 + i])).abs() < 0.5);
            }
        }
        // dq against central differences of q.
        if k > 0 && k < 300 {
            for i in 0..4 {
                let fd = (num(&rows[k + 1][1 + i]) - num(&rows[k - 1][1 + i])) / 0.02;
                assert!((num(&row[5 + i]) - fd).abs() < 1e-3 * (1.0 + fd.abs()), "row {k}");
                let fdd = (num(&rows[k + 1][5 + i]) - num(&rows[k - 1][5 + i])) / 0.02;
                assert!((num(&row[9 + i]) - fdd).abs() < 1e-2 * (1.0 + fdd.abs()), "row {k}");
            }
        }
    }
    // Poses only: q columns only.
    std::fs::write(d.path().join("p.csv"), "t,x,y,psi\n0,0.5,0.5,0\n0.1,0.52,0.5,0.1\n").unwrap();
    ok(&parakin(&["ik", "--robot", "paper3", "--input", "p.csv", "--output", "q.csv"], d.path()));
    assert_eq!(read_csv(&d.path().join("q.csv")).0.join(","), "t,q1,q2,q3");
}

#[test]
fn ik_bad_inputs_leave_no_output() {
    let d = tmp();
    let p = d.path();
    let cases: Vec<(&str, &str, Vec<&str>)> = vec![
        (
            "unreach.csv",
            "t,x,y,psi\n0,0.5,0.5,0\n0.1,1.2,0.5,0\n",
            vec!["unreach.csv line 3 (t = 0.1)", "leg 1 cannot reach", "0.270470 m beyond"],
        ),
        ("text.csv", "t,x,y,psi\n0,0.5,abc,0\n", vec!["text.csv line 2, column 'y': 'abc' is not a number"]),
        ("nan.csv", "t,x,y,psi\n0,0.5,NaN,0\n", vec!["nan.csv line 2, column 'y'", "not a finite number"]),
        ("cols.csv", "t,x,y\n0,0.5,0.5\n", vec!["cols.csv: missing column 'psi'"]),
        ("ragged.csv", "t,x,y,psi\n0,0.5,0.5\n", vec!["ragged.csv: line 2: 3 fields where the header has 4"]),
        (
            "time.csv",
            "t,x,y,psi\n0,0.5,0.5,0\n0,0.5,0.5,0\n",
            vec!["time.csv line 3: t = 0 does not increase"],
        ),
        (
            "partial.csv",
            "t,x,y,psi,vx,vy\n0,0.5,0.5,0,0,0\n",
            vec!["has some of the columns vx,vy,omega but not 'omega'"],
        ),
        ("empty.csv", "t,x,y,psi\n", vec!["empty.csv: no data rows"]),
        ("nothing.csv", "", vec!["nothing.csv: empty: no header row"]),
        ("blank.csv", "\n\r\n\n", vec!["blank.csv: empty: no header row"]),
        // the line in the file, whatever the line ends and blank lines before it
        ("crlf.csv", "t,x,y,psi\r\n\r\n0,0.5,0.5,0\r\n0.1,0.5,q,0\r\n", vec!["crlf.csv line 4, column 'y'"]),
        ("cr.csv", "t,x,y,psi\r0,0.5,0.5,0\r\r0.1,0.5,q,0\r", vec!["cr.csv line 4, column 'y'"]),
        ("quoted.csv", "t,x,y,psi\n\"0\",0.5,0.5,0\n\n0.1,0.5,q,0\n", vec!["quoted.csv line 4, column 'y'"]),
    ];
    for (name, text, needles) in cases {
        std::fs::write(p.join(name), text).unwrap();
        fails(&parakin(&["ik", "--robot", "paper", "--input", name, "--output", "out.csv"], p), &needles);
        assert!(!p.join("out.csv").exists(), "{name}: no output file");
    }
    fails(
        &parakin(&["ik", "--robot", "paper", "--input", "none.csv", "--output", "out.csv"], p),
        &["cannot read none.csv"],
    );
    // An existing output survives a failing run; no temporary file is left behind.
    std::fs::write(p.join("out.csv"), "precious").unwrap();
    fails(
        &parakin(&["ik", "--robot", "paper", "--input", "unreach.csv", "--output", "out.csv"], p),
        &["leg 1"],
    );
    assert_eq!(std::fs::read_to_string(p.join("out.csv")).unwrap(), "precious");
    let leftovers: Vec<PathBuf> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|f| f.to_string_lossy().contains("parakin-tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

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

#[test]
fn bench_json_has_the_spec_shape() {
    let d = tmp();
    let out = ok(&parakin(&["bench", "--json", "--scale", "0.001"], d.path()));
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let list = v["benchmarks"].as_array().unwrap();
    for name in ["ik", "jacobian", "feedback_step", "feedforward_step", "newton_warm", "newton_home"]
        .into_iter()
        .chain(cfg!(feature = "peers").then_some("newton_warm_lm_peer"))
    {
        let b = list.iter().find(|b| b["name"] == name).unwrap_or_else(|| panic!("{name}"));
        assert!(b["median_ns"].as_f64().unwrap() > 0.0);
        assert!(b["worst_ns"].as_f64().unwrap() >= b["median_ns"].as_f64().unwrap(), "{b}");
        assert!(b["iterations"].as_u64().unwrap() > 0);
    }
    // the peers only where the binary was built with them (`--features peers`)
    let has_peer = list.iter().any(|b| b["name"].as_str().is_some_and(|n| n.ends_with("_peer")));
    assert_eq!(has_peer, cfg!(feature = "peers"));
}

#[test]
fn run_writes_the_papers_scenario_from_a_clean_folder() {
    let d = tmp();
    let out = ok(&parakin(&["run"], d.path()));
    assert!(
        out.contains("feedback")
            && out.contains("Ts = 0.002 s")
            && out.contains("tracking (true vs desired)"),
        "{out}"
    );
    // the real-time case once more with the model self-calibrated from logged drive angles
    assert!(out.contains("the rt run's own log cannot be used: the motion "), "{out}");
    assert!(
        out.contains("nominal -> calibrated model")
            && out.contains("Against the true poses expressed in that frame"),
        "{out}"
    );
    let cal = d.path().join("parakin-out/calibration");
    for f in ["excite.toml", "calibrated.toml", "report.json", "run/joints.csv"] {
        assert!(cal.join(f).exists(), "calibration/{f}");
    }
    let calibrated =
        Robot::from_toml_str(&std::fs::read_to_string(cal.join("calibrated.toml")).unwrap()).unwrap();
    assert!(calibrated.has_encoder_offsets());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("parakin-out/summary.json")).unwrap())
            .unwrap();
    let (before, after) = (&summary["rt"]["estimators"][0], &summary["rt-calibrated"]["estimators"][0]);
    assert_eq!(before["name"], "newton");
    // Newton's orientation error: the paper's miscalibration costs ~6 mrad, the calibration
    // takes most of it away (what remains is the turn of the frame, 0.3 mrad, and noise)
    let psi = |e: &serde_json::Value| e["rms_error_true"][2].as_f64().unwrap();
    assert!(psi(after) * 5.0 < psi(before), "{before} {after}");
    for case in ["sim", "rt", "rt-calibrated"] {
        let dir = d.path().join("parakin-out").join(case);
        for f in [
            "trajectory.csv",
            "true.csv",
            "joints.csv",
            "torques.csv",
            "summary.json",
            "poses-newton.csv",
            "poses-feedforward.csv",
            "poses-feedback.csv",
        ] {
            assert!(dir.join(f).exists(), "{case}/{f}");
        }
        let (h, rows) = read_csv(&dir.join("poses-feedback.csv"));
        assert_eq!(h.join(","), "t,x,y,psi,status");
        let (_, truth) = read_csv(&dir.join("true.csv"));
        assert_eq!(rows.len(), truth.len());
        assert_eq!(rows.len(), if case == "sim" { 501 } else { 5001 });
        let summary_of_case = dir.join("summary.json");
        assert!(summary_of_case.exists());
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        let est = summary["estimators"].as_array().unwrap();
        assert_eq!(est.len(), 3);
        for e in est {
            let m = e["max_error_true"].as_array().unwrap();
            assert!(m.iter().all(|v| v.as_f64().unwrap().is_finite()));
            // every estimator within a centimetre of the truth on the paper's scenario
            assert!(m[0].as_f64().unwrap() < 0.01 && m[1].as_f64().unwrap() < 0.01, "{case}: {e}");
        }
        // the recorded errors agree with the CSVs
        let fb = est.iter().find(|e| e["name"] == "feedback").unwrap();
        let max_x = rows
            .iter()
            .zip(&truth)
            .map(|(r, t)| (r[1].parse::<f64>().unwrap() - t[1].parse::<f64>().unwrap()).abs())
            .fold(0.0, f64::max);
        assert!((max_x - fb["max_error_true"][0].as_f64().unwrap()).abs() < 1e-12, "{case}: {max_x}");
    }
}

#[test]
fn simulate_a_scenario_file_with_relative_files() {
    let d = tmp();
    let p = d.path();
    std::fs::create_dir(p.join("cfg")).unwrap();
    std::fs::write(p.join("cfg/robot.toml"), Robot::builtin("paper").unwrap().to_toml()).unwrap();
    std::fs::write(
        p.join("cfg/path.toml"),
        "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [0.55, 0.5]\nspeed = 0.05\n",
    )
    .unwrap();
    std::fs::write(p.join("cfg/u.csv"), "t,u1,u2,u3,u4\n0,0,0,0,0\n").unwrap();
    let sc = "robot = \"robot.toml\"\nduration = 2.0\nts = 0.002\npath = \"path.toml\"\n[controller]\nkind = \"computed-torque\"\n[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"feedback\"\ngain = [10, 10, 10, 10]\n[sensor]\ncounts = 131072\nnoise = 1e-5\nseed = 7\n";
    std::fs::write(p.join("cfg/s.toml"), sc).unwrap();
    let out = ok(&parakin(&["simulate", "cfg/s.toml", "--output", "o"], p));
    assert!(out.contains("newton") && out.contains("wrote o"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 1000);
    let track = summary["max_tracking_error"].as_array().unwrap();
    assert!(track[0].as_f64().unwrap() < 1e-3, "{summary}");
    // Open loop with zero torques: the robot stays at rest.
    std::fs::write(p.join("cfg/ol.toml"), "robot = \"paper\"\nduration = 0.5\nts = 0.002\n[controller]\nkind = \"open-loop\"\ntorques = \"u.csv\"\n").unwrap();
    ok(&parakin(&["simulate", "cfg/ol.toml", "--output", "ol"], p));
    let (_, truth) = read_csv(&p.join("ol/true.csv"));
    assert!(truth.iter().all(|r| r[1] == "0.5" && r[2] == "0.5"));
    assert!(!p.join("ol/trajectory.csv").exists(), "no desired trajectory in open loop");
    // Errors: one line, nothing written.
    std::fs::write(p.join("cfg/bad.toml"), sc.replace("ts = 0.002", "ts = -1")).unwrap();
    fails(
        &parakin(&["simulate", "cfg/bad.toml", "--output", "bad"], p),
        &["cfg/bad.toml: ts must be positive, got -1"],
    );
    std::fs::write(p.join("cfg/bad2.toml"), sc.replace("kind = \"computed-torque\"", "kind = \"telepathy\""))
        .unwrap();
    fails(
        &parakin(&["simulate", "cfg/bad2.toml", "--output", "bad"], p),
        &["cfg/bad2.toml: line 6: controller.kind `telepathy`: pd, computed-torque, open-loop or ideal"],
    );
    // Torques that push the plant out of reach: the plant, its period and the leg, said once.
    std::fs::write(p.join("cfg/push.csv"), "t,u1,u2,u3,u4\n0,50,-50,50,0\n10,50,-50,50,0\n").unwrap();
    std::fs::write(p.join("cfg/push.toml"), "robot = \"paper\"\nduration = 2.0\nts = 0.002\n[controller]\nkind = \"open-loop\"\ntorques = \"push.csv\"\n").unwrap();
    let out = parakin(&["simulate", "cfg/push.toml", "--output", "bad"], p);
    fails(&out, &["cfg/push.toml: t = ", "the plant left the robot's reach, driven there by its torques"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("cannot reach the pose").count(), 1, "{err}");
    assert!(!p.join("bad").exists());
}

#[test]
fn plan_demo_and_files() {
    let d = tmp();
    let p = d.path();
    let out =
        parakin(&["plan", "--robot", "paper", "--path", "demo", "--ts", "0.02", "--output", "t.csv"], p);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("plan: 2 segments, length 0.7896") && err.contains("worst condition number"),
        "{err}"
    );
    let (h, rows) = read_csv(&p.join("t.csv"));
    assert_eq!(h.join(","), "t,x,y,psi,vx,vy,omega,ax,ay,alpha,segment,line,motion");
    assert!(rows.len() > 400);
    assert!(rows.iter().all(|r| r[12] == "feed") && rows[0][11] == "8" && rows.last().unwrap()[11] == "16");
    // The trajectory feeds `ik` directly.
    ok(&parakin(&["ik", "--robot", "paper", "--input", "t.csv", "--output", "j.csv"], p));
    // G-code with a warning.
    std::fs::write(p.join("part.ngc"), "G21 G90\nM3 S100\nG1 X10 Y0 F600\nG2 X20 Y0 R5\nM30\n").unwrap();
    let out =
        parakin(&["plan", "--robot", "paper", "--path", "part.ngc", "--ts", "0.002", "--output", "g.csv"], p);
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("warning: part.ngc: M3 (spindle on) in 1 block, first at line 2: ignored")
    );
    // Bad programs and paths: one line, no output.
    std::fs::write(p.join("bad.ngc"), "G21\nG1 X10 F600\nG7 X1\n").unwrap();
    fails(
        &parakin(&["plan", "--path", "bad.ngc", "--ts", "0.002", "--output", "b.csv"], p),
        &["bad.ngc:3: `G7`: is not a code of the planar dialect"],
    );
    std::fs::write(
        p.join("far.toml"),
        "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [1.3, 0.5]\nspeed = 0.1\n",
    )
    .unwrap();
    fails(
        &parakin(&["plan", "--robot", "paper", "--path", "far.toml", "--ts", "0.02", "--output", "b.csv"], p),
        &["far.toml on robot 'paper': t = ", "segment 1)"],
    );
    assert!(!p.join("b.csv").exists());
    // the limits given on the command line override a path file's, as Python's plan(speed=...)
    // does (they were read for G-code alone, and ignored without a word for a path file)
    let square = "start = [0.48, 0.48, 0.0]\n[limits]\nspeed = 0.1\naccel = 1.0\n[[segment]]\nkind = \"line\"\nto = [0.52, 0.48]\nspeed = 0.05\n[[segment]]\nkind = \"line\"\nto = [0.52, 0.52]\nspeed = 0.05\n";
    std::fs::write(p.join("sq.toml"), square).unwrap();
    std::fs::write(
        p.join("sq-slow.toml"),
        square.replace("speed = 0.1\naccel = 1.0", "speed = 0.02\naccel = 0.5"),
    )
    .unwrap();
    let plan = |file: &str, extra: &[&str], out: &str| {
        let mut args = vec!["plan", "--path", file, "--ts", "0.002", "--output", out];
        args.extend_from_slice(extra);
        ok(&parakin(&args, p));
        std::fs::read(p.join(out)).unwrap()
    };
    let (given, written, plain) = (
        plan("sq.toml", &["--speed", "0.02", "--accel", "0.5"], "given.csv"),
        plan("sq-slow.toml", &[], "written.csv"),
        plan("sq.toml", &[], "plain.csv"),
    );
    assert!(
        given == written && given.len() > 2 * plain.len(),
        "{} {} {}",
        given.len(),
        written.len(),
        plain.len()
    );
}

#[test]
fn plan_blends_corners_within_the_tolerance() {
    let d = tmp();
    let p = d.path();
    // a square of 20 mm: three corners inside the path
    let mut text = String::from("start = [0.45, 0.45, 0.0]\n[limits]\nspeed = 0.1\naccel = 1.0\n");
    for (x, y) in [(0.47, 0.45), (0.47, 0.47), (0.45, 0.47), (0.45, 0.45)] {
        text += &format!("[[segment]]\nkind = \"line\"\nto = [{x}, {y}]\nspeed = 0.05\n");
    }
    std::fs::write(p.join("square.toml"), &text).unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["plan", "--path", "square.toml", "--ts", "0.002", "--output", "s.csv"];
        args.extend_from_slice(extra);
        let out = parakin(&args, p);
        ok(&out);
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let exact = run(&[]);
    assert!(exact.contains("corners: 0 blended within 0 m") && exact.contains("3 exact"), "{exact}");
    let dur =
        |e: &str| -> f64 { e.split("duration ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap() };
    let blended = run(&["--tolerance", "0.0005"]);
    assert!(
        blended.contains("corners: 3 blended within 0.0005 m") && blended.contains("0 exact"),
        "{blended}"
    );
    assert!(dur(&blended) < dur(&exact), "{blended}\n{exact}");
    let (_, rows) = read_csv(&p.join("s.csv"));
    assert!(rows.iter().any(|r| r[12] == "blend"), "blend samples are marked");
    // the largest deviation stated is within the tolerance
    let dev: f64 =
        blended.split("largest deviation ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(dev > 0.0 && dev <= 0.0005);
    // drive limits need a robot; with one they slow the plan down
    fails(
        &parakin(
            &["plan", "--path", "square.toml", "--ts", "0.002", "--output", "x.csv", "--drive-speed", "0.2"],
            p,
        ),
        &["square.toml: drive limits (--drive-speed, --drive-accel or the path file's) need --robot"],
    );
    assert!(!p.join("x.csv").exists());
    let limited = run(&["--robot", "paper", "--tolerance", "0.0005", "--drive-speed", "0.05"]);
    assert!(dur(&limited) > dur(&blended), "{limited}");
    let peak: f64 = limited
        .split("peak drive speeds [")
        .nth(1)
        .unwrap()
        .split(']')
        .next()
        .unwrap()
        .split(", ")
        .map(|x| x.parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(peak <= 0.05 * 1.01, "{limited}");
    fails(
        &parakin(
            &["plan", "--path", "square.toml", "--ts", "0.002", "--output", "x.csv", "--tolerance", "-1"],
            p,
        ),
        &["square.toml: limits: tolerance must be zero or positive, got -1"],
    );
}

#[test]
fn gcode_errors_warnings_placement() {
    let d = tmp();
    let p = d.path();
    // every refusal of the file, one line each as file:line, and nothing written
    std::fs::write(p.join("many.ngc"), "G21\nG1 X1 F100\nG81 X1 Y1\nO100 sub\n#1=2\nG41 X2\n").unwrap();
    let out = parakin(&["plan", "--path", "many.ngc", "--ts", "0.002", "--output", "m.csv"], p);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<_> = err.lines().collect();
    assert_eq!(
        lines,
        [
            "parakin: error: many.ngc:3: `G81`: canned cycles cannot be followed (a planar robot has no drilling axis)",
            "parakin: error: many.ngc:4: `O100 sub`: O-word subroutines and control flow cannot be followed (expand them into moves)",
            "parakin: error: many.ngc:5: `#1=2`: # parameters and expressions cannot be followed (write the numbers out)",
            "parakin: error: many.ngc:6: `G41`: cutter radius compensation cannot be followed (program the tool's centre path)",
        ],
        "{err}"
    );
    assert!(!p.join("m.csv").exists());
    // a G-code program named .txt: the path file's error says what it looks like
    std::fs::write(p.join("part.txt"), "G21 G90\nG1 X10 F600\n").unwrap();
    fails(
        &parakin(&["plan", "--path", "part.txt", "--ts", "0.002", "--output", "x.csv"], p),
        &["part.txt: ", "(this looks like G-code: name it *.ngc, *.nc, *.gcode or *.tap)"],
    );
    // and placed: named as a program under another name, not as a path file (a Fanuc O number
    // first, as CAM writes *.cnc)
    std::fs::write(p.join("part.cnc"), "%\nO1001 (PART)\nG21 G90\nG1 X10 F600\n").unwrap();
    fails(
        &parakin(
            &["plan", "--path", "part.cnc", "--ts", "0.002", "--origin", "0.5,0.5", "--output", "x.csv"],
            p,
        ),
        &["part.cnc looks like G-code, name it *.ngc, *.nc, *.gcode or *.tap"],
    );
    assert!(!p.join("x.csv").exists());
    // placement: --origin and --scale, the approach said on stderr, summaries once per code
    std::fs::write(
        p.join("part.ngc"),
        "G21 G90\nG0 Z5\nG0 X0 Y0\nG1 Z-1 F100\nG1 X40 F600\nY40\nG0 Z5\nM30\n",
    )
    .unwrap();
    let out = parakin(
        &[
            "plan",
            "--robot",
            "paper",
            "--path",
            "part.ngc",
            "--ts",
            "0.002",
            "--output",
            "g.csv",
            "--origin",
            "0.45,0.45",
            "--scale",
            "0.5",
            "--tolerance",
            "0.0001",
        ],
        p,
    );
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plan: approach: a G0 move from the robot's start (0.500000, 0.500000) to the program's first position (0.450000, 0.450000), 70.711 mm, before line 3"), "{err}");
    assert!(
        err.contains("warning: part.ngc: Z moved in 3 blocks (first at line 2, from -1 to 5 mm)"),
        "{err}"
    );
    assert!(err.contains("corners: 2 blended within 0.0001 m"), "{err}"); // the approach into the first cut, and the cut's corner
    let (h, rows) = read_csv(&p.join("g.csv"));
    assert_eq!(h[11..], ["line", "motion"]);
    let last = rows.last().unwrap();
    // 40 mm at scale 0.5 from (0.45, 0.45): the part ends at (0.47, 0.47)
    let (x, y): (f64, f64) = (last[1].parse().unwrap(), last[2].parse().unwrap());
    assert!((x - 0.47).abs() < 1e-12 && (y - 0.47).abs() < 1e-12, "{x} {y}");
    assert!(
        rows.iter().any(|r| r[12] == "rapid" && r[11] == "3")
            && rows.iter().any(|r| r[12] == "feed" && r[11] == "5")
    );
    // a part that does not fit: the line, the margin and the hint
    std::fs::write(p.join("big.ngc"), "G21 G90\nG0 X0 Y0\nG1 X100 F600\nX450\n").unwrap();
    fails(
        &parakin(&["plan", "--robot", "paper", "--path", "big.ngc", "--ts", "0.002", "--output", "x.csv"], p),
        &[
            "big.ngc:4: the toolpath leaves the robot's workspace at (",
            "place the part with --origin X,Y (now 0.5, 0.5) or shrink it with --scale (now 1)",
        ],
    );
    fails(
        &parakin(&["plan", "--path", "big.ngc", "--ts", "0.002", "--output", "x.csv", "--scale", "0"], p),
        &["--scale must be a positive number, got 0"],
    );
    // the workspace map draws the placed part, here halved so that it fits
    ok(&parakin(
        &[
            "workspace",
            "--robot",
            "paper",
            "--path",
            "big.ngc",
            "--scale",
            "0.5",
            "--origin",
            "0.5,0.5",
            "--resolution",
            "20",
            "--output",
            "w.svg",
        ],
        p,
    ));
    assert!(p.join("w.svg").exists());
}

#[test]
fn rapids_and_feeds_are_drawn_apart() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("part.ngc"), "G21 G90\nG0 X10 Y0\nG1 X10 Y10 F1200\nG0 X0 Y10\nG1 X0 Y0\nM30\n")
        .unwrap();
    std::fs::write(
        p.join("s.toml"),
        "robot = \"paper\"\nduration = 1.5\nts = 0.002\npath = \"part.ngc\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n",
    )
    .unwrap();
    ok(&parakin(&["simulate", "s.toml", "--output", "out"], p));
    let svg = std::fs::read_to_string(p.join("out/path.svg")).unwrap();
    // the rapids: dashed (many short strokes), grey (127, 127, 127); the cuts solid in the first
    // colour (the legend's text is drawn as glyph paths, so it is not read here)
    assert!(svg.matches("stroke=\"#7F7F7F\"").count() > 10, "dashed grey rapids");
    assert!(svg.contains("stroke=\"#1F77B4\""), "solid cuts");
    // each estimator has one colour in every plot: newton the palette's third, feedback its fourth
    std::fs::write(
        p.join("s2.toml"),
        "robot = \"paper\"\nduration = 1.5\nts = 0.002\npath = \"part.ngc\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"feedback\"\n",
    )
    .unwrap();
    ok(&parakin(&["simulate", "s2.toml", "--output", "out2"], p));
    for plot in ["path.svg", "errors.svg", "tracking.svg"] {
        let svg = std::fs::read_to_string(p.join("out2").join(plot)).unwrap();
        for color in ["#2CA02C", "#FF7F0E"] {
            assert!(svg.contains(&format!("stroke=\"{color}\"")), "{plot}: {color}");
        }
    }
    let html = std::fs::read_to_string(p.join("out/report.html")).unwrap();
    // the RMS column has psi too: max x,y | psi | RMS x,y | psi | max vs desired x,y | psi
    let header = html.split("<table><tr>").nth(1).unwrap().split("</tr>").next().unwrap();
    assert_eq!(header.matches("psi [mrad]").count(), 3, "{header}");
    let rapids = html.split("const RAPIDS = ").nth(1).unwrap().split(';').next().unwrap();
    assert!(
        rapids.starts_with("[[[") && rapids.matches("]],[[").count() >= 1,
        "two rapid stretches: {}",
        &rapids[..rapids.len().min(80)]
    );
}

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

/// The README's tour, line by line as written, on the repository's `examples/` (copied into a
/// temporary folder). `bench` and `run` are left out here: `run` is CI's main job, and `bench`
/// times the estimators for seconds.
#[test]
fn the_readme_tour_runs_as_written() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let tour = readme
        .split("## A short tour")
        .nth(1)
        .unwrap()
        .split("```sh\n")
        .nth(1)
        .unwrap()
        .split("```")
        .next()
        .unwrap();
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

#[test]
fn inputs_that_were_accepted_and_should_not_be() {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("poses.csv"), 0.01, 50);
    let before = std::fs::read(p.join("poses.csv")).unwrap();
    // the output may not replace an input
    fails(
        &parakin(&["ik", "--robot", "paper", "--input", "poses.csv", "--output", "poses.csv"], p),
        &["--output poses.csv is also an input (poses.csv): it would be replaced; write to another file"],
    );
    fails(
        &parakin(&["ik", "--robot", "paper", "--input", "poses.csv", "--output", "./poses.csv"], p),
        &["it would be replaced"],
    );
    assert_eq!(std::fs::read(p.join("poses.csv")).unwrap(), before, "the input is untouched");
    ok(&parakin(&["ik", "--robot", "paper", "--input", "poses.csv", "--output", "joints.csv"], p));
    let fk = |extra: &[&str]| {
        let mut a = vec!["fk", "--robot", "paper", "--input", "joints.csv", "--output", "est.csv"];
        a.extend_from_slice(extra);
        parakin(&a, p)
    };
    fails(
        &fk(&["--method", "newton", "--start", "5,5,0"]),
        &["--start 5,5,0 is not a pose of robot 'paper': leg 1 cannot reach the pose"],
    );
    fails(&fk(&["--method", "newton", "--max-iterations", "0"]), &["--max-iterations must be at least 1"]);
    fails(&fk(&["--method", "feedback", "--gain", "-1"]), &["outside the stability bound"]);
    fails(
        &parakin(
            &[
                "fk",
                "--robot",
                "paper3",
                "--input",
                "joints.csv",
                "--output",
                "est.csv",
                "--method",
                "newton",
            ],
            p,
        ),
        &["joints.csv: has a column q4 but robot 'paper3' has 3 drives (q1..q3)"],
    );
    fails(
        &parakin(
            &[
                "fk",
                "--robot",
                "paper",
                "--input",
                "joints.csv",
                "--output",
                "joints.csv",
                "--method",
                "newton",
            ],
            p,
        ),
        &["it would be replaced"],
    );
    assert!(!p.join("est.csv").exists());
    // workspace: the map's format by its name; a finite psi
    fails(
        &parakin(&["workspace", "--robot", "paper", "--output", "m.jpg", "--resolution", "10"], p),
        &["--output m.jpg: the map is written as SVG (*.svg) or PNG (*.png)"],
    );
    fails(
        &parakin(
            &["workspace", "--robot", "paper", "--output", "m.svg", "--psi", "nan", "--resolution", "10"],
            p,
        ),
        &["--psi must be a finite angle [rad], got NaN"],
    );
    fails(
        &parakin(
            &["workspace", "--robot", "paper", "--output", "no/such/dir/m.png", "--resolution", "10"],
            p,
        ),
        &["cannot write no/such/dir/m.png: "],
    );
    // rt: a CPU the machine has, a SCHED_FIFO priority
    std::fs::write(
        p.join("s.toml"),
        "robot = \"paper\"\nduration = 0.1\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n",
    )
    .unwrap();
    let cpus = std::thread::available_parallelism().unwrap().get();
    let too_many = cpus.to_string();
    fails(
        &parakin(&["rt", "s.toml", "--cpu", &too_many], p),
        &[&format!("--cpu {cpus}: this machine has {cpus} CPUs, numbered 0 to {}", cpus - 1)],
    );
    fails(
        &parakin(&["rt", "s.toml", "--priority", "200"], p),
        &["--priority must be a SCHED_FIFO priority from 1 to 99, got 200"],
    );
    // --origin and --scale place G-code: with a path file or the demo they would be ignored
    std::fs::write(
        p.join("line.toml"),
        "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [0.55, 0.5]\n",
    )
    .unwrap();
    for (path, what) in [("line.toml", "a path file"), ("demo", "the built-in demo path")] {
        for flag in [["--origin", "0.4,0.5"], ["--scale", "2"]] {
            fails(
                &parakin(&["plan", "--path", path, "--ts", "0.01", flag[0], flag[1], "--output", "t.csv"], p),
                &[&format!(
                    "--origin and --scale place G-code programs; {path} is {what}, already in the robot's frame"
                )],
            );
        }
    }
    assert!(!p.join("t.csv").exists());
    // a spin of the whole 2 ms period would never sleep
    fails(
        &parakin(&["rt", "s.toml", "--spin", "2000"], p),
        &[
            "--spin 2000 us: it must be at least 0 and shorter than the period, 2000 us (a longer spin never sleeps)",
        ],
    );
    fails(&parakin(&["rt", "s.toml", "--spin=-1"], p), &["--spin -1 us: it must be at least 0"]);
    let out = ok(&parakin(&["rt", "s.toml", "--cpu", "0"], p));
    assert!(
        out.contains("real-time priority: not asked; CPU: pinned to 0")
            || out.contains("CPU: pinning refused by the OS"),
        "{out}"
    );
}

#[test]
fn faults_are_flagged_alike_and_their_detection_is_printed() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("f.toml"),
        "robot = \"paper\"\nduration = 2.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton-fdi\"\n[[estimator]]\nmethod = \"newton\"\n[[fault]]\nkind = \"jump\"\ndrive = 2\ntime = 1.0\nsize = 0.05\n",
    )
    .unwrap();
    let out = ok(&parakin(&["simulate", "f.toml", "--output", "out"], p));
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("newton-fdi") && l.contains("fault detected"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("s after it began, q2 isolated; from then, max error x"), "{line}");
    // an isolated drive is a flagged sample here as in fk's status column: 1 s of isolation
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("out/summary.json")).unwrap()).unwrap();
    let flagged = summary["estimators"][0]["flagged"].as_u64().unwrap();
    assert_eq!(summary["estimators"][0]["isolated_drive"], 2, "the drive newton-fdi isolated");
    assert!(summary["estimators"][1]["isolated_drive"].is_null(), "newton isolates none");
    assert!(flagged > 400, "{flagged} flagged samples of newton-fdi");
    let poses = std::fs::read_to_string(p.join("out/poses-newton-fdi.csv")).unwrap();
    let not_ok = poses.lines().skip(1).filter(|l| !l.ends_with(",ok")).count() as u64;
    assert_eq!(not_ok, flagged, "the summary counts what the status column shows");
}

/// Explicit segments (the paper's v_end/omega_end) keep their time law exactly: the golden file
/// is the output of the binary before the look-ahead planner (commit cb4a2d1) on the same path;
/// the new output has two columns more (line, motion) and is otherwise byte for byte the same.
#[test]
fn explicit_segments_plan_as_before_byte_for_byte() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let d = tmp();
    let p = d.path();
    std::fs::copy(golden.join("explicit.toml"), p.join("explicit.toml")).unwrap();
    ok(&parakin(&["plan", "--path", "explicit.toml", "--ts", "0.05", "--output", "t.csv"], p));
    let new = std::fs::read_to_string(p.join("t.csv")).unwrap();
    let old = std::fs::read_to_string(golden.join("explicit-ts0.05.csv")).unwrap();
    let cut: Vec<String> = new.lines().map(|l| l.split(',').take(11).collect::<Vec<_>>().join(",")).collect();
    let old: Vec<&str> = old.lines().collect();
    assert_eq!(cut.len(), old.len());
    for (k, (a, b)) in cut.iter().zip(&old).enumerate() {
        assert_eq!(a, b, "line {}", k + 1);
    }
}

/// The points of every `<polyline points="...">` of an SVG, as counts.
fn polyline_counts(svg: &str) -> Vec<usize> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|p| p.split("points=\"").nth(1))
        .map(|p| p.split('"').next().unwrap_or("").split_whitespace().count())
        .collect()
}

#[test]
fn plots_are_valid_and_carry_their_data() {
    let d = tmp();
    let p = d.path();
    ok(&parakin(&["run", "--output", "o"], p));
    let dir = p.join("o/sim");
    let samples = read_csv(&dir.join("true.csv")).1.len();
    for f in ["path.svg", "kinematics.svg", "errors.svg", "tracking.svg", "drives.svg"] {
        let svg = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{f}");
        let labels: &[&str] = if f == "path.svg" { &["x [m]", "y [m]"] } else { &["t [s]"] };
        for label in labels {
            assert!(svg.contains(label), "{f}: axis label {label}");
        }
        let counts = polyline_counts(&svg);
        assert!(
            counts.iter().filter(|&&c| c == samples).count() >= 3,
            "{f}: polylines with every sample: {counts:?} (samples {samples})"
        );
    }
    let errors = std::fs::read_to_string(dir.join("errors.svg")).unwrap();
    for name in ["newton", "feedforward", "feedback", "[mm]", "[mrad]"] {
        assert!(errors.contains(name), "legend/unit {name}");
    }
    // The report is self-contained: no external resource.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for bad in ["src=\"http", "href=\"http", "<script src", "<link"] {
        assert!(!html.contains(bad), "report references {bad}");
    }
    assert!(html.contains("id=\"slider\"") && html.contains("id=\"play\""));
    // PNG: the workspace map.
    ok(&parakin(
        &[
            "workspace",
            "--robot",
            "paper",
            "--path",
            "demo",
            "--resolution",
            "30",
            "--psi-samples",
            "12",
            "--output",
            "w.png",
        ],
        p,
    ));
    let png = std::fs::read(p.join("w.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes([png[16], png[17], png[18], png[19]]), 1400, "IHDR width");
    ok(&parakin(
        &["workspace", "--robot", "paper", "--resolution", "20", "--psi-samples", "8", "--output", "w.svg"],
        p,
    ));
    let svg = std::fs::read_to_string(p.join("w.svg")).unwrap();
    assert!(
        svg.contains("orientation range") && svg.matches("<rect").count() >= 2 * 400,
        "a cell per grid point in each map"
    );
    fails(
        &parakin(&["workspace", "--robot", "paper", "--resolution", "1", "--output", "x.svg"], p),
        &["--resolution"],
    );
}

fn chromium() -> Option<std::path::PathBuf> {
    if let Ok(p) = std::env::var("CHROMIUM") {
        return Some(p.into());
    }
    ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome"]
        .iter()
        .map(std::path::PathBuf::from)
        .find(|p| p.exists())
}

#[test]
fn report_works_in_a_browser() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var("PARAKIN_REQUIRE_BROWSER").is_err(),
            "PARAKIN_REQUIRE_BROWSER is set but no Chromium was found"
        );
        eprintln!("SKIPPED report_works_in_a_browser: Chromium is not installed (apt-get install chromium)");
        return;
    };
    let d = tmp();
    let p = d.path();
    ok(&parakin(&["run", "--output", "o"], p));
    let report = p.join("o/rt/report.html");
    let url = format!("file://{}#selftest", report.display());
    let profile = tempfile::tempdir().unwrap();
    let flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--enable-logging=stderr",
        "--v=0",
    ];
    let out = Command::new(&browser)
        .args(flags)
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(["--virtual-time-budget=5000", "--dump-dom", &url])
        .output()
        .expect("chromium runs");
    let dom = String::from_utf8_lossy(&out.stdout);
    let log = String::from_utf8_lossy(&out.stderr);
    // The page moved its slider and the robot moved with it.
    let selftest =
        dom.split("<pre id=\"selftest\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("");
    assert!(selftest.starts_with("ok ") && selftest.contains("moved=true"), "selftest: {selftest:?}\n{log}");
    let errors =
        dom.split("<pre id=\"errors\">").nth(1).and_then(|s| s.split("</pre>").next()).unwrap_or("?");
    assert_eq!(errors, "", "script errors in the page");
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") && (l.contains("Uncaught") || l.contains("Error")))
        .collect();
    assert!(console_errors.is_empty(), "console errors: {console_errors:?}");
    // A screenshot, as a person would see it.
    let shot = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("report.png");
    let status = Command::new(&browser)
        .args(&flags[..8])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args([
            "--window-size=1200,1400",
            &format!("--screenshot={}", shot.display()),
            &format!("file://{}", report.display()),
        ])
        .output()
        .expect("chromium runs");
    assert!(status.status.success());
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    eprintln!("screenshot: {}", shot.display());
}

#[test]
fn rt_loop_reports_latency_and_computation() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("s.toml"), "robot = \"paper\"\nduration = 0.4\nts = 0.002\npath = \"demo\"\nsubsteps = 2\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"feedback\"\ngain = 10.0\n").unwrap();
    let out = ok(&parakin(&["rt", "s.toml", "--json"], p));
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let rt = &v["rt"];
    assert_eq!(rt["periods"], 201);
    assert_eq!(rt["period_s"], 0.002);
    for h in ["wakeup_latency", "computation", "plant"] {
        let counts = rt[h]["counts"].as_array().unwrap();
        assert_eq!(counts.iter().map(|c| c.as_u64().unwrap()).sum::<u64>(), 201, "{h}: every period counted");
        assert_eq!(counts.len(), rt[h]["edges_ns"].as_array().unwrap().len() + 1);
        for k in ["median_ns", "mean_ns", "p999_ns", "worst_ns"] {
            assert!(rt[h][k].as_f64().unwrap() >= 0.0, "{h}.{k}");
        }
    }
    // The computation (measurement, estimator, controller) stays below the period: checked on the
    // median. (Of 201 periods the 99.9th percentile is the largest one, which one preemption of a
    // shared machine moves: under a concurrent build it once took more than a period.)
    assert!(rt["computation"]["median_ns"].as_f64().unwrap() < 2e6, "{rt}");
    assert!(rt["computation_misses"].as_u64().is_some() && rt["overruns"].as_u64().is_some());
    assert!(v["summary"]["estimators"][0]["name"] == "feedback");
    // The human form and a refused option.
    let text = ok(&parakin(&["rt", "s.toml", "--duration", "0.05", "--spin", "50"], p));
    assert!(text.contains("OS wake-up latency") && text.contains("computation misses"));
    // rt and simulate count one run alike: 25 periods of Ts, 26 control steps (k = 0 to 25)
    let said = "25 periods of 0.002 s";
    let steps = "(26 control steps, k = 0 to 25)";
    assert!(text.contains(said) && text.contains(steps), "{text}");
    let short =
        std::fs::read_to_string(p.join("s.toml")).unwrap().replace("duration = 0.4", "duration = 0.05");
    std::fs::write(p.join("short.toml"), short).unwrap();
    let sim = ok(&parakin(&["simulate", "short.toml", "--output", "sim"], p));
    assert!(sim.contains(said) && sim.contains(steps), "{sim}");
    fails(&parakin(&["rt", "s.toml", "--period", "0"], p), &["--period must be at least"]);
}

#[test]
fn a_failing_run_leaves_the_output_folder_as_it_was() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("s.toml"), "robot = \"paper\"\nduration = 0.2\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"feedback\"\n").unwrap();
    ok(&parakin(&["simulate", "s.toml", "--output", "out"], p));
    let snapshot = |dir: &Path| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
            })
            .collect();
        v.sort();
        v
    };
    let before = snapshot(&p.join("out"));
    assert!(before.iter().any(|(n, _)| n == "summary.json"));
    // A scenario that fails mid-run: its path leaves the workspace after a few seconds.
    std::fs::write(
        p.join("far.toml"),
        "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [1.3, 0.5]\nspeed = 0.2\n",
    )
    .unwrap();
    std::fs::write(p.join("bad.toml"), "robot = \"paper\"\nduration = 6.0\nts = 0.01\npath = \"far.toml\"\n[controller]\nkind = \"ideal\"\n[[estimator]]\nmethod = \"feedback\"\n").unwrap();
    let out = parakin(&["simulate", "bad.toml", "--output", "out"], p);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot reach"));
    assert_eq!(snapshot(&p.join("out")), before, "the earlier output is intact");
    let leftovers: Vec<String> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("parakin-tmp") || n.contains("parakin-old"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // A successful run replaces it whole.
    ok(&parakin(&["simulate", "s.toml", "--output", "out"], p));
    // A folder that is not a parakin output is written into, not replaced.
    std::fs::create_dir(p.join("mine")).unwrap();
    std::fs::write(p.join("mine/notes.txt"), "keep me").unwrap();
    ok(&parakin(&["simulate", "s.toml", "--output", "mine"], p));
    assert_eq!(std::fs::read_to_string(p.join("mine/notes.txt")).unwrap(), "keep me");
    assert!(p.join("mine/summary.json").exists());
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
    let listed: Vec<&str> = help
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("- "))
        .filter_map(|l| l.split(':').next())
        .collect();
    assert_eq!(listed, names, "{help}");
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

/// An error with a cause (the library's errors print their source, the command adds the file) is
/// said once, on one line.
#[test]
fn nested_errors_are_said_once() {
    let d = tmp();
    let text = Robot::builtin("paper").unwrap().to_toml();
    let home = text.lines().find(|l| l.starts_with("home = ")).unwrap().to_string();
    std::fs::write(d.path().join("far.toml"), text.replace(&home, "home = [0.95, 0.95, 0.0]")).unwrap();
    let out = parakin(&["robot", "show", "far.toml"], d.path());
    fails(&out, &["far.toml: home pose (0.95, 0.95, 0) does not assemble: leg 1 cannot reach the pose"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("cannot reach").count(), 1, "{err}");
}

/// FNV-1a, 64 bits: a fingerprint of a file's bytes.
fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3))
}

/// The main job's outputs stay byte for byte what they were when the golden fingerprints were
/// taken (issue 13's refactoring held them; a change of the numbers must be deliberate: rerun with
/// PARAKIN_BLESS=1 and say why in the commit). Timings (summary.json, report.html, stdout) vary
/// from run to run and are not compared.
#[test]
fn the_main_jobs_outputs_are_byte_for_byte_the_golden_ones() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/run-fingerprints.txt");
    let d = tmp();
    ok(&parakin(&["run", "--output", "out"], d.path()));
    // and computed torque on a newton-fdi estimate with a fault (the main job has neither)
    let ct = "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"computed-torque\"\nestimator = 1\ndistribution = \"preloaded\"\n[[estimator]]\nmethod = \"newton-fdi\"\n[[estimator]]\nmethod = \"feedback\"\n[sensor]\ncounts = 65536\nnoise = 1e-5\n[[fault]]\ndrive = 2\ntime = 0.5\nkind = \"jump\"\nsize = 0.05\n";
    std::fs::write(d.path().join("ct.toml"), ct).unwrap();
    ok(&parakin(&["simulate", "ct.toml", "--output", "out/ct"], d.path()));
    let mut files: Vec<String> = Vec::new();
    for case in ["sim", "rt", "ct"] {
        let mut names: Vec<String> = std::fs::read_dir(d.path().join("out").join(case))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".csv") || n.ends_with(".svg"))
            .collect();
        names.sort();
        for n in names {
            let bytes = std::fs::read(d.path().join("out").join(case).join(&n)).unwrap();
            files.push(format!("{case}/{n} {} {:016x}", bytes.len(), fingerprint(&bytes)));
        }
    }
    let now = files.join("\n") + "\n";
    if std::env::var_os("PARAKIN_BLESS").is_some() {
        std::fs::write(&golden, &now).unwrap();
        return;
    }
    let then = std::fs::read_to_string(&golden).unwrap();
    assert_eq!(now, then, "parakin run's outputs changed (PARAKIN_BLESS=1 to accept deliberately)");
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

/// Long jobs show progress on a terminal (and only there): one line within 80 columns with the
/// remaining time labelled (issue 17). Run under `script`, which gives the command a terminal.
#[test]
fn progress_fits_80_columns_on_a_terminal() {
    let d = tmp();
    let exe = env!("CARGO_BIN_EXE_parakin");
    let cmd = format!("{exe} workspace --robot paper --resolution 400 --output m.svg");
    let Ok(out) = Command::new("script")
        .args(["-qc", &cmd, "/dev/null"])
        .current_dir(d.path())
        .env("COLUMNS", "80")
        .output()
    else {
        eprintln!("SKIPPED progress_fits_80_columns_on_a_terminal: no `script` (util-linux)");
        return;
    };
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).replace('\r', "\n");
    let strip = |l: &str| {
        // drop ANSI escape sequences
        let mut s = String::new();
        let mut esc = false;
        for c in l.chars() {
            match (esc, c) {
                (false, '\u{1b}') => esc = true,
                (true, c) if c.is_ascii_alphabetic() => esc = false,
                (true, _) => {}
                (false, c) => s.push(c),
            }
        }
        s.trim_end().to_string()
    };
    let bars: Vec<String> = text.lines().map(strip).filter(|l| l.contains(" rows, ETA ")).collect();
    assert!(!bars.is_empty(), "no progress line in: {text}");
    for b in &bars {
        assert!(b.chars().count() <= 80, "{} columns: {b}", b.chars().count());
    }
    // and none where stderr is not a terminal
    let plain =
        parakin(&["workspace", "--robot", "paper", "--resolution", "50", "--output", "n.svg"], d.path());
    assert!(!String::from_utf8_lossy(&plain.stderr).contains("ETA"));
}

/// Curves are drawn finer than a pixel (issue 17: whole-pixel coordinates made them look
/// stepped): the SVG is shown at its size through a viewBox 8 times larger, and the curves'
/// points fall between the pixels.
#[test]
fn svg_curves_have_sub_pixel_coordinates() {
    let d = tmp();
    ok(&parakin(&["run", "--output", "out"], d.path()));
    let svg = std::fs::read_to_string(d.path().join("out/sim/errors.svg")).unwrap();
    let head = svg.lines().next().unwrap();
    let num = |key: &str| -> Vec<f64> {
        let at = head.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
        head[at..].split('"').next().unwrap().split(' ').map(|v| v.parse().unwrap()).collect()
    };
    let (w, view) = (num("width")[0], num("viewBox"));
    let k = view[2] / w;
    assert!(k >= 4.0, "{head}");
    let mut fractional = 0usize;
    let mut all = 0usize;
    for poly in svg.split("points=\"").skip(1) {
        let pts: Vec<f64> = poly
            .split('"')
            .next()
            .unwrap()
            .split([' ', ','])
            .filter(|s| !s.is_empty())
            .map(|v| v.parse().unwrap())
            .collect();
        if pts.len() > 40 {
            all += pts.len();
            fractional += pts.iter().filter(|v| (*v / k).fract() != 0.0).count();
        }
    }
    assert!(all > 0 && fractional * 2 > all, "{fractional} of {all} coordinates between pixels");
}

/// A fault's time is marked in the error plots, and the kinematics plot has one unit per axis
/// (issue 17).
#[test]
fn fault_markers_and_one_unit_per_axis() {
    let d = tmp();
    let sc = "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton-fdi\"\n[[fault]]\ndrive = 2\ntime = 0.5\nkind = \"jump\"\nsize = 0.05\n";
    std::fs::write(d.path().join("f.toml"), sc).unwrap();
    ok(&parakin(&["simulate", "f.toml", "--output", "out"], d.path()));
    let errors = std::fs::read_to_string(d.path().join("out/errors.svg")).unwrap();
    assert!(errors.contains("fault on q2 at 0.5 s"), "no fault marker in the legend");
    let kin = std::fs::read_to_string(d.path().join("out/kinematics.svg")).unwrap();
    for label in
        ["x, y [m]", "psi [rad]", "vx, vy [m/s]", "omega [rad/s]", "ax, ay [m/s^2]", "alpha [rad/s^2]"]
    {
        assert!(kin.contains(label), "{label} not an axis of kinematics.svg");
    }
    assert!(!kin.contains("; psi"), "mixed units on one axis");
}

/// The workspace maps carry their colour bars and the base joints (issue 17).
#[test]
fn workspace_maps_have_colour_bars_and_base_joints() {
    let d = tmp();
    ok(&parakin(&["workspace", "--robot", "paper", "--resolution", "40", "--output", "m.svg"], d.path()));
    let svg = std::fs::read_to_string(d.path().join("m.svg")).unwrap();
    assert_eq!(svg.matches("base joints (drives)").count(), 2, "the bases' legend on both maps");
    // the bases: four black dots on each map
    assert!(svg.matches("<circle").count() >= 8, "{} circles", svg.matches("<circle").count());
    // each colour bar: 64 steps of the scale, and its value labels
    let rects = svg.matches("<rect").count();
    assert!(rects >= 2 * 40 * 40 + 2 * 64, "{rects} rectangles");
    assert!(
        svg.contains("300.0") && svg.matches("degrees, 0 to 360").count() >= 2,
        "the orientation bar and its labels"
    );
}

/// `--origin` takes two numbers and nothing else (a word among them was once dropped silently).
#[test]
fn origin_refuses_words_among_its_numbers() {
    let d = tmp();
    for bad in ["0.5,0.5,x", "0.5,x", "0.5"] {
        fails(
            &parakin(
                &["workspace", "--robot", "paper", "--path", "demo", "--origin", bad, "--output", "m.svg"],
                d.path(),
            ),
            &[&format!("--origin '{bad}' is not two numbers x,y")],
        );
    }
    assert!(!d.path().join("m.svg").exists());
}

/// Issue 14: `ik` and `fk` stream, and their outputs are byte for byte what the whole-file
/// versions wrote. The golden fingerprints were taken with the last whole-file build (commit
/// aad9edc, through PARAKIN_GOLDEN_BIN) on the main job's files: a trajectory with velocities and
/// accelerations, its joints, the same joints with gaps (for `gap:N`) and a one-row file; every
/// method, feedforward with `--desired`.
/// `ik` and `fk --desired` read a pipe as they read the file: the header and the rows arrive in
/// pieces, a pause between them (the reader must not open a pipe twice: a second open would take
/// the rows that the first read ahead); a file whose lines end in carriage returns alone reads as
/// the same file with LF line ends.
#[test]
fn pipes_and_carriage_returns_read_as_files() {
    use std::io::Write as _;
    let d = tmp();
    ok(&parakin(&["plan", "--path", "demo", "--ts", "0.002", "--output", "traj.csv"], d.path()));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "file.csv"], d.path()));
    let text = std::fs::read(d.path().join("traj.csv")).unwrap();
    let header_end = text.iter().position(|&b| b == b'\n').unwrap() + 1;
    let piped = |args: &[&str]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_parakin"))
            .args(args)
            .current_dir(d.path())
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stdin = child.stdin.take().unwrap();
        stdin.write_all(&text[..header_end]).unwrap();
        stdin.flush().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(300));
        for chunk in text[header_end..].chunks(5000) {
            stdin.write_all(chunk).unwrap();
        }
        drop(stdin);
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    piped(&["ik", "--robot", "paper", "--input", "/dev/stdin", "--output", "pipe.csv"]);
    let file = std::fs::read(d.path().join("file.csv")).unwrap();
    assert_eq!(std::fs::read(d.path().join("pipe.csv")).unwrap(), file);
    let ff = |desired: &'static str, output: &'static str| {
        ["fk", "--robot", "paper", "--input", "file.csv", "--desired", desired]
            .into_iter()
            .chain(["--method", "feedforward", "--ts", "0.002", "--output", output])
            .collect::<Vec<_>>()
    };
    ok(&parakin(&ff("traj.csv", "ff_file.csv"), d.path()));
    piped(&ff("/dev/stdin", "ff_pipe.csv"));
    assert_eq!(
        std::fs::read(d.path().join("ff_pipe.csv")).unwrap(),
        std::fs::read(d.path().join("ff_file.csv")).unwrap()
    );
    // carriage returns alone: no line feed in the whole file
    let cr: Vec<u8> = text.iter().map(|&b| if b == b'\n' { b'\r' } else { b }).collect();
    std::fs::write(d.path().join("cr.csv"), cr).unwrap();
    ok(&parakin(&["ik", "--robot", "paper", "--input", "cr.csv", "--output", "cr_out.csv"], d.path()));
    assert_eq!(std::fs::read(d.path().join("cr_out.csv")).unwrap(), file);
    // ... and such a file is streamed, not gathered whole as one long "line" (by `fk`'s pass
    // over `t`, or by the reader of the run): CR-only files of 40 and 60 MB in a bounded peak
    let to_cr = |name: &str, cr_name: &str| {
        let bytes = std::fs::read(d.path().join(name)).unwrap();
        let cr: Vec<u8> = bytes.iter().map(|&b| if b == b'\n' { b'\r' } else { b }).collect();
        std::fs::write(d.path().join(cr_name), &cr).unwrap();
        cr.len() >> 20
    };
    write_trajectory(&d.path().join("big.csv"), 0.0001, 200_000);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "big.csv", "--output", "big_joints.csv"], d.path()));
    for (command, input, cr_input) in
        [("ik", "big.csv", "big_cr.csv"), ("fk", "big_joints.csv", "big_joints_cr.csv")]
    {
        let mb = to_cr(input, cr_input);
        let mut args = vec![command, "--robot", "paper", "--input", cr_input, "--output", "big_out.csv"];
        if command == "fk" {
            args.extend(["--method", "feedback"]);
        }
        let peak = peak_kib(&args, d.path());
        assert!(mb >= 30 && peak < 24 * 1024, "{command} on a CR-only file of {mb} MB: peak {peak} KiB");
    }
}

#[test]
fn streaming_ik_and_fk_write_what_the_whole_file_versions_wrote() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/stream-fingerprints.txt");
    let bin = std::env::var_os("PARAKIN_GOLDEN_BIN")
        .map_or_else(|| env!("CARGO_BIN_EXE_parakin").into(), std::path::PathBuf::from);
    let run = |args: &[&str], dir: &Path| Command::new(&bin).args(args).current_dir(dir).output().unwrap();
    let d = tmp();
    let p = d.path();
    // the inputs come from the binary under test's `run` (the main job's test files)
    ok(&parakin(&["run", "--output", "out"], p));
    std::fs::copy(p.join("out/rt/trajectory.csv"), p.join("traj.csv")).unwrap();
    ok(&run(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let (h, rows) = read_csv(&p.join("joints.csv"));
    let gappy: Vec<String> = rows
        .iter()
        .enumerate()
        .filter(|(k, _)| k % 97 != 5 && k % 211 != 7)
        .map(|(_, r)| r.join(","))
        .collect();
    std::fs::write(p.join("gaps.csv"), h.join(",") + "\n" + &gappy.join("\n") + "\n").unwrap();
    std::fs::write(p.join("one.csv"), h.join(",") + "\n" + &rows[0].join(",") + "\n").unwrap();
    let mut files = vec!["joints.csv".to_string()];
    for input in ["joints.csv", "gaps.csv", "one.csv"] {
        for m in ["newton", "newton-x", "newton-fdi", "feedforward", "feedback"] {
            if input == "one.csv" && matches!(m, "newton-fdi" | "feedforward" | "feedback") {
                continue; // they need Ts, which one row does not give
            }
            let out = format!("{m}-{input}");
            let mut args = vec!["fk", "--robot", "paper", "--method", m, "--input", input, "--output", &out];
            if m == "feedforward" {
                args.extend(["--desired", "traj.csv"]);
                if input == "gaps.csv" {
                    continue; // the desired file has no gaps: its times do not match
                }
            }
            ok(&run(&args, p));
            files.push(out);
        }
    }
    let now: String = files
        .iter()
        .map(|f| {
            let bytes = std::fs::read(p.join(f)).unwrap();
            format!("{f} {} {:016x}\n", bytes.len(), fingerprint(&bytes))
        })
        .collect();
    if std::env::var_os("PARAKIN_BLESS").is_some() {
        std::fs::write(&golden, &now).unwrap();
        return;
    }
    assert_eq!(
        now,
        std::fs::read_to_string(&golden).unwrap(),
        "the streamed outputs differ from the whole-file ones"
    );
}

/// The peak memory of one run \[KiB\]: the child's VmHWM, read from /proc while it runs (the
/// rusage of a finished child would also count the test process's memory, which a spawned child
/// inherits until it execs).
#[cfg(target_os = "linux")]
fn peak_kib(args: &[&str], dir: &Path) -> u64 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_parakin"))
        .args(args)
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        let hwm = std::fs::read_to_string(&status).ok().and_then(|s| {
            s.lines().find_map(|l| {
                l.strip_prefix("VmHWM:").and_then(|v| v.trim().trim_end_matches(" kB").parse::<u64>().ok())
            })
        });
        peak = peak.max(hwm.unwrap_or(0));
        if let Some(done) = child.try_wait().unwrap() {
            assert!(done.success(), "{args:?} failed");
            return peak;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// The data rows of a CSV file, counted without holding it.
fn count_rows(path: &Path) -> usize {
    use std::io::BufRead;
    std::io::BufReader::new(std::fs::File::open(path).unwrap()).lines().count() - 1
}

/// Issue 14: `plan`, `ik` and `fk` (every method) run in memory flat in the length: ten times
/// the rows, the same peak within a few MiB, and under 64 MiB. The whole-file versions grew
/// about 1.4 KiB a row (1.3 GB for 0.77 million rows), which this bound fails at 10^5 rows.
#[cfg(target_os = "linux")]
#[test]
fn long_files_run_in_flat_memory() {
    let d = tmp();
    let p = d.path();
    let mut peaks = Vec::new();
    for (name, ts) in [("short", "0.000105"), ("long", "0.0000105")] {
        let traj = format!("{name}-traj.csv");
        let joints = format!("{name}-joints.csv");
        let mut peak = vec![peak_kib(&["plan", "--path", "demo", "--ts", ts, "--output", &traj], p)];
        peak.push(peak_kib(&["ik", "--robot", "paper", "--input", &traj, "--output", &joints], p));
        for m in ["newton", "newton-fdi", "feedback"] {
            let out = format!("{name}-{m}.csv");
            peak.push(peak_kib(
                &["fk", "--robot", "paper", "--method", m, "--input", &joints, "--output", &out],
                p,
            ));
        }
        peak.push(peak_kib(
            &[
                "fk",
                "--robot",
                "paper",
                "--method",
                "feedforward",
                "--input",
                &joints,
                "--desired",
                &traj,
                "--output",
                "ff.csv",
            ],
            p,
        ));
        let rows = count_rows(&p.join(&joints));
        peaks.push((rows, peak));
    }
    eprintln!("rows and peak KiB (plan, ik, fk newton, newton-fdi, feedback, feedforward): {peaks:?}");
    let (short, long) = (&peaks[0], &peaks[1]);
    assert!(long.0 >= 9 * short.0 && long.0 > 700_000, "{} and {} rows", short.0, long.0);
    for (a, b) in short.1.iter().zip(&long.1) {
        assert!(*b < 64 * 1024, "peak {b} KiB over {} rows: {peaks:?}", long.0);
        // (growth within the batches in flight: `fk` keeps up to about 13 MiB of them whatever
        // the length, and how many are in flight depends on the threads' timing on a loaded
        // machine: 4.6 MiB was seen once under the whole test suite; a peak that grew with the
        // rows would be ten times the short file's)
        assert!(
            b.saturating_sub(*a) < 8 * 1024,
            "the peak grew from {a} to {b} KiB with the length: {peaks:?}"
        );
    }
}

/// Reads an `.npy` record array (NumPy's format 1.0) as its column names and per row the fields
/// as text (floats in their shortest round-trip form, as the CSV writes them).
fn read_npy(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00", "magic and version");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "the data starts 64-byte aligned");
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    assert!(header.ends_with('\n') && header.contains("'fortran_order': False"), "{header}");
    let descr = &header[header.find("'descr': [").unwrap() + 10..header.find("], 'fortran_order'").unwrap()];
    let columns: Vec<(String, String)> = descr
        .split("), (")
        .map(|c| {
            let parts: Vec<&str> = c.trim_matches(|ch| ch == '(' || ch == ')').split(", ").collect();
            (parts[0].trim_matches('\'').to_string(), parts[1].trim_matches('\'').to_string())
        })
        .collect();
    let shape = &header[header.find("'shape': (").unwrap() + 10..];
    let rows: usize = shape[..shape.find(',').unwrap()].trim().parse().unwrap();
    let width = |t: &str| t.strip_prefix("|S").map_or(8, |n| n.parse::<usize>().unwrap());
    let record: usize = columns.iter().map(|c| width(&c.1)).sum();
    let data = &bytes[10 + len..];
    assert_eq!(data.len(), rows * record, "{rows} records of {record} bytes");
    let table = data
        .chunks(record)
        .map(|r| {
            let mut at = 0;
            columns
                .iter()
                .map(|(_, t)| {
                    let f = &r[at..at + width(t)];
                    at += width(t);
                    match t.as_str() {
                        "<f8" => {
                            let v = f64::from_le_bytes(f.try_into().unwrap());
                            if v.is_nan() { String::new() } else { format!("{v:?}") }
                        }
                        "<i8" => i64::from_le_bytes(f.try_into().unwrap()).to_string(),
                        _ => String::from_utf8(f.iter().copied().take_while(|b| *b != 0).collect()).unwrap(),
                    }
                })
                .collect()
        })
        .collect();
    (columns.into_iter().map(|c| c.0).collect(), table)
}

/// Issue 14: `--output x.npy` writes the same columns as the CSV, as a NumPy record array
/// (`numpy.load`, then `pandas.DataFrame`): every float bit for bit, blanks as NaN, the status
/// and motion words as bytes, the integers as integers.
#[test]
fn npy_output_holds_what_the_csv_holds() {
    let d = tmp();
    let p = d.path();
    ok(&parakin(&["plan", "--path", "demo", "--ts", "0.01", "--output", "traj.csv"], p));
    ok(&parakin(&["plan", "--path", "demo", "--ts", "0.01", "--output", "traj.npy"], p));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.npy"], p));
    // a fault, so that the status column says more than `ok` and the rates have blanks
    let (h, mut rows) = read_csv(&p.join("joints.csv"));
    rows[40][1] = "NaN".into();
    let text = h.join(",") + "\n" + &rows.iter().map(|r| r.join(",")).collect::<Vec<_>>().join("\n") + "\n";
    std::fs::write(p.join("faulty.csv"), text).unwrap();
    for m in ["newton", "feedback"] {
        for ext in ["csv", "npy"] {
            let out = format!("{m}.{ext}");
            ok(&parakin(
                &["fk", "--robot", "paper", "--method", m, "--input", "faulty.csv", "--output", &out],
                p,
            ));
        }
    }
    for name in ["traj", "joints", "newton", "feedback"] {
        let csv = read_csv(&p.join(format!("{name}.csv")));
        let npy = read_npy(&p.join(format!("{name}.npy")));
        assert_eq!(npy.0, csv.0, "{name}: the columns");
        assert_eq!(npy.1.len(), csv.1.len(), "{name}: the rows");
        for (k, (a, b)) in npy.1.iter().zip(&csv.1).enumerate() {
            assert_eq!(a, b, "{name} row {k}");
        }
    }
    let (_, newton) = read_csv(&p.join("newton.csv"));
    assert!(newton.iter().any(|r| r.iter().any(|f| f == "nonfinite:q1")), "the fault is in the file");
    assert!(
        std::fs::metadata(p.join("joints.npy")).unwrap().len()
            < std::fs::metadata(p.join("joints.csv")).unwrap().len()
    );
}

/// Issue 14: a simulation's memory does not grow with its length: 2.5 s and 10 s of the demo at
/// 0.01 ms (250k and 10^6 periods). Heavy (about a minute): it runs where PARAKIN_LONG_TESTS is
/// set. The whole-run version needed 1.84 GB for 10^6 periods.
#[cfg(target_os = "linux")]
#[test]
fn long_simulations_run_in_flat_memory() {
    if std::env::var_os("PARAKIN_LONG_TESTS").is_none() {
        eprintln!("skipped: set PARAKIN_LONG_TESTS=1 to run the 10^6-period simulation");
        return;
    }
    let d = tmp();
    let p = d.path();
    let mut peaks = Vec::new();
    for duration in ["2.5", "10.0"] {
        let sc = format!(
            "robot = \"paper\"\nduration = {duration}\nts = 0.00001\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"feedback\"\n[sensor]\ncounts = 65536\n"
        );
        std::fs::write(p.join("long.toml"), sc).unwrap();
        peaks.push(peak_kib(&["simulate", "long.toml", "--output", "out"], p));
    }
    eprintln!("simulate peaks at 250k and 10^6 periods: {peaks:?} KiB");
    assert!(peaks[1] < 128 * 1024, "{peaks:?}");
    assert!(peaks[1].saturating_sub(peaks[0]) < 32 * 1024, "{peaks:?}");
}

/// `fk` reads its input's `t` column before the run (for the period): a file with carriage
/// returns alone as line ends reads as the same file, and a pipe is refused with its reason
/// rather than read wrong or waited on (a review of the streaming `fk` found both); with `--ts`
/// no pass comes first, and a pipe reads as the file.
#[test]
fn fk_reads_cr_files_and_refuses_pipes() {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 300);
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], p));
    let text = std::fs::read_to_string(p.join("joints.csv")).unwrap();
    std::fs::write(p.join("cr.csv"), text.replace('\n', "\r")).unwrap();
    for input in ["joints.csv", "cr.csv"] {
        let out = format!("poses-{input}");
        ok(&parakin(
            &["fk", "--robot", "paper", "--method", "feedback", "--input", input, "--output", &out],
            p,
        ));
    }
    assert_eq!(
        std::fs::read(p.join("poses-joints.csv")).unwrap(),
        std::fs::read(p.join("poses-cr.csv")).unwrap()
    );
    if Command::new("mkfifo").arg(p.join("pipe")).status().is_ok_and(|s| s.success()) {
        let out = parakin(
            &["fk", "--robot", "paper", "--method", "feedback", "--input", "pipe", "--output", "x.csv"],
            p,
        );
        fails(&out, &["pipe: not a regular file", "--ts saves that pass", "write it to a file first"]);
        // with --ts, a method that needs the period reads the pipe once, as it reads the file
        let file = p.join("joints.csv");
        let writer = std::thread::spawn({
            let fifo = p.join("pipe");
            move || std::fs::write(fifo, std::fs::read(file).unwrap()).unwrap()
        });
        let args = |input: &'static str, output: &'static str| {
            [
                "fk", "--robot", "paper", "--method", "feedback", "--ts", "0.002", "--input", input,
                "--output", output,
            ]
        };
        ok(&parakin(&args("pipe", "piped.csv"), p));
        writer.join().unwrap();
        ok(&parakin(&args("joints.csv", "filed.csv"), p));
        assert_eq!(std::fs::read(p.join("piped.csv")).unwrap(), std::fs::read(p.join("filed.csv")).unwrap());
    }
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
    ok(&parakin(
        &["plan", "--robot", "paper", "--path", "excite.toml", "--ts", "0.004", "--output", "excite.csv"],
        p,
    ));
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
        out.contains("times the RMS: a glitch in the log")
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

/// An output path that is a symbolic link is written through (the link stays, its target gets
/// the contents), a dangling link creates its target, a link to an output folder keeps the link,
/// and a FIFO is written into, not replaced by a regular file (as `/dev/stdout` or `/dev/null`
/// would be: a stranger's trial replaced the machine's `/dev/stdout`).
#[cfg(unix)]
#[test]
fn outputs_write_through_links_and_into_fifos() {
    use std::os::unix::fs::symlink;
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("traj.csv"), 0.002, 50);
    std::fs::write(p.join("real.csv"), "original\n").unwrap();
    symlink("real.csv", p.join("link.csv")).unwrap();
    symlink("new.csv", p.join("dangling.csv")).unwrap();
    for out in ["link.csv", "dangling.csv"] {
        ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", out], p));
        assert!(std::fs::symlink_metadata(p.join(out)).unwrap().file_type().is_symlink(), "{out}");
    }
    let direct = std::fs::read_to_string(p.join("real.csv")).unwrap();
    assert!(direct.starts_with("t,q1,q2,q3,q4"), "{direct}");
    assert_eq!(std::fs::read_to_string(p.join("new.csv")).unwrap(), direct);
    // a FIFO, with a reader on the other end
    let fifo = p.join("pipe");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    ok(&parakin(&["ik", "--robot", "paper", "--input", "traj.csv", "--output", "pipe"], p));
    assert_eq!(reader.join().unwrap(), direct);
    assert!(!std::fs::symlink_metadata(&fifo).unwrap().file_type().is_file(), "still a FIFO");
    // a PNG through a link, and the main job's folder through a link
    symlink("map.png", p.join("map-link.png")).unwrap();
    ok(&parakin(&["workspace", "--robot", "paper", "--output", "map-link.png", "--resolution", "20"], p));
    assert!(std::fs::read(p.join("map.png")).unwrap().starts_with(b"\x89PNG"));
    std::fs::create_dir(p.join("folder")).unwrap();
    symlink("folder", p.join("out-link")).unwrap();
    let scenario = "robot = \"paper\"\nduration = 0.02\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n[[estimator]]\nmethod = \"newton\"\n";
    std::fs::write(p.join("s.toml"), scenario).unwrap();
    ok(&parakin(&["simulate", "s.toml", "--output", "out-link"], p));
    assert!(std::fs::symlink_metadata(p.join("out-link")).unwrap().file_type().is_symlink());
    assert!(p.join("folder/summary.json").exists());
    let left: Vec<_> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("parakin-tmp") || n.contains("parakin-old"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// A limit far too small (`speed = 1e-6` m/s: 10^5 s of trajectory) is refused once the
/// trajectory passes `--max-samples`, and an interrupted run (SIGINT, SIGTERM) leaves no hidden
/// temporary file beside its output (a stranger's Ctrl-C left 114 MB of one).
#[cfg(unix)]
#[test]
fn plan_refuses_endless_trajectories_and_cleans_up_when_interrupted() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("slow.toml"),
        "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 1e-6\naccel = 0.5\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\nspeed = 1e-6\n",
    )
    .unwrap();
    let plan = ["plan", "--path", "slow.toml", "--ts", "0.002", "--output", "t.csv"];
    fails(
        &parakin(&[&plan[..], &["--max-samples", "1000"]].concat(), p),
        &[
            "slow.toml: more than --max-samples 1000 samples at Ts = 0.002 s (the trajectory lasts longer than 2 s)",
        ],
    );
    for signal in ["INT", "TERM"] {
        let child = Command::new(env!("CARGO_BIN_EXE_parakin"))
            .args(plan)
            .current_dir(p)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // wait until the temporary file exists, then interrupt
        let hidden = || {
            std::fs::read_dir(p)
                .unwrap()
                .any(|e| e.unwrap().file_name().to_string_lossy().contains("parakin-tmp"))
        };
        let started = std::time::Instant::now();
        while !hidden() && started.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert!(hidden(), "the run made its temporary file");
        assert!(
            Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().unwrap().success()
        );
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(130), "{signal}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("parakin: interrupted: no output written"));
        assert!(!hidden(), "{signal}: a temporary file was left");
        assert!(!p.join("t.csv").exists());
    }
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

/// Segments with `v_end` are planned as written: a path of them that breaks the limits it was
/// given is planned, with a warning naming each limit broken (it passed without a word).
#[test]
fn plan_warns_when_explicit_segments_break_the_limits() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("fast.toml"),
        "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.1\naccel = 0.5\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\nv_end = 2.0\n[[segment]]\nkind = \"line\"\nto = [0.7, 0.5]\nv_end = 0.0\n",
    )
    .unwrap();
    let out = parakin(
        &[
            "plan",
            "--robot",
            "paper",
            "--path",
            "fast.toml",
            "--ts",
            "0.002",
            "--output",
            "t.csv",
            "--drive-speed",
            "0.5",
        ],
        p,
    );
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("parakin: warning: fast.toml: the trajectory exceeds its limits (speed 2.0000 m/s > 0.1, tangential accel 30.0000 m/s^2 > 0.5, drive speed"), "{err}");
    // a feed path within its limits: no warning
    let out = parakin(&["plan", "--path", "demo", "--ts", "0.002", "--output", "d.csv"], p);
    ok(&out);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("exceeds its limits"));
}

/// A scenario without estimators writes no `poses-*.csv`, and says so.
#[test]
fn simulate_without_estimators_lists_what_it_wrote() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("s.toml"),
        "robot = \"paper\"\nduration = 0.02\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n",
    )
    .unwrap();
    let out = ok(&parakin(&["simulate", "s.toml", "--output", "o"], p));
    assert!(out.contains("wrote o: trajectory.csv, true.csv, joints.csv, torques.csv"), "{out}");
    assert!(
        !std::fs::read_dir(p.join("o")).unwrap().any(|e| e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with("poses-"))
    );
}

/// Values that would make a meaningless output are refused: a workspace map scanning no
/// orientation (it drew an all-grey orientation map), a fault after the run's end (it was
/// reported "not detected").
#[test]
fn meaningless_values_are_refused() {
    let d = tmp();
    let p = d.path();
    fails(
        &parakin(&["workspace", "--robot", "paper", "--output", "m.svg", "--psi-samples", "0"], p),
        &["--psi-samples must be between 1 and 3600 (the orientations scanned at each point), got 0"],
    );
    std::fs::write(
        p.join("late.toml"),
        "robot = \"paper\"\nduration = 0.1\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[fault]]\nkind = \"jump\"\ndrive = 2\ntime = 5.0\nsize = 0.1\n",
    )
    .unwrap();
    fails(
        &parakin(&["simulate", "late.toml", "--output", "o"], p),
        &["late.toml: fault time = 5 s is after the run's end (duration = 0.1 s): it would never happen"],
    );
    assert!(!p.join("m.svg").exists() && !p.join("o").exists());
}

/// A program that leaves every corner an exact stop (a bare G64, no tolerance anywhere) plans, with
/// a hint on how to blend them (dense CAM output crawled: 61 s of plan for 0.9 s of moves).
#[test]
fn plan_hints_at_a_tolerance_when_every_corner_stops() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("bare.ngc"),
        "G20 G90 G64\nG0 X0 Y0\nG1 X1 Y0 F60\nG1 X1.0005 Y0.0004\nG1 X1.0010 Y0.0009\nG1 X1.0015 Y0.0013\nG1 X1.0020 Y0.0018\nM2\n",
    )
    .unwrap();
    let plan = ["plan", "--path", "bare.ngc", "--ts", "0.002", "--output", "t.csv", "--origin", "0.48,0.5"];
    let out = parakin(&plan, p);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plan: hint: the robot stops at each of the 5 corners"), "{err}");
    let out = parakin(&[&plan[..], &["--tolerance", "0.00005"]].concat(), p);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("4 blended") && !err.contains("hint"), "{err}");
}
