//! `parakin plan` on the demo and on path files: limits, blended corners, explicit segments
//! (`v_end`), endless trajectories and interruptions.

use std::path::Path;
use std::process::Command;

use crate::common::{fails, ok, parakin, read_csv, read_npy, tmp};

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
    // refused before the work by its time at the feed alone (10^5 s)
    fails(
        &parakin(&[&plan[..], &["--max-samples", "1000"]].concat(), p),
        &["slow.toml: at least 50000000 samples at Ts = 0.002 s", "more than --max-samples 1000"],
    );
    // and where the feed time fits but the ramps do not (1.9 s at the feed, 2.2 s planned), while
    // sampling
    std::fs::write(
        p.join("ramps.toml"),
        "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.1\naccel = 0.5\n[[segment]]\nkind = \"line\"\nto = [0.69, 0.5]\nspeed = 0.1\n",
    )
    .unwrap();
    fails(
        &parakin(
            &["plan", "--path", "ramps.toml", "--ts", "0.002", "--output", "t.csv", "--max-samples", "1000"],
            p,
        ),
        &[
            "ramps.toml: more than --max-samples 1000 samples at Ts = 0.002 s (the trajectory lasts longer than 2 s)",
        ],
    );
    for (signal, code, said) in
        [("INT", 130, "interrupted"), ("TERM", 143, "terminated"), ("HUP", 129, "terminated")]
    {
        // (past the default budget: a long run on purpose)
        let child = Command::new(env!("CARGO_BIN_EXE_parakin"))
            .args(plan)
            .args(["--max-samples", "100000000"])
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
        // the shell's code for the signal: 128 + its number
        assert_eq!(out.status.code(), Some(code), "{signal}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(&format!("parakin: {said}: no output written"))
        );
        assert!(!hidden(), "{signal}: a temporary file was left");
        assert!(!p.join("t.csv").exists());
    }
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

/// `--jerk`: the change of acceleration between the CSV's samples stays within it, and the
/// summary states the largest such change, as the samples show it (to its four decimals); a
/// G-code program is limited alike.
#[test]
fn the_jerk_limit_and_the_stated_jerk_are_what_the_samples_show() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("part.ngc"),
        "G21 G90 G64 P0.05\nG0 X0 Y0\nG1 X20 Y0 F1200\nG3 X30 Y10 R10\nG1 X30 Y25\nG1 X5 Y30\nM30\n",
    )
    .unwrap();
    for (path, ts, jerk) in [("demo", "0.002", "10"), ("demo", "0.0005", "40"), ("part.ngc", "0.001", "25")] {
        let out = parakin(&["plan", "--path", path, "--ts", ts, "--jerk", jerk, "--output", "j.csv"], p);
        ok(&out);
        let err = String::from_utf8_lossy(&out.stderr);
        let stated: f64 = err
            .split("largest jerk ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no largest jerk in {err}"));
        assert!(err.contains(&format!("limit {jerk} m/s^3")), "{err}");
        let (h, rows) = read_csv(&p.join("j.csv"));
        let (ax, ay) = (h.iter().position(|c| c == "ax").unwrap(), h.iter().position(|c| c == "ay").unwrap());
        let ts: f64 = ts.parse().unwrap();
        let a: Vec<(f64, f64)> =
            rows.iter().map(|r| (r[ax].parse().unwrap(), r[ay].parse().unwrap())).collect();
        let sampled = a.windows(2).map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1) / ts).fold(0.0, f64::max);
        let limit: f64 = jerk.parse().unwrap();
        assert!(sampled <= limit * 1.02, "{path}: {sampled} m/s^3 between samples, limit {limit}");
        // the CSV's numbers are rounded: the stated figure is theirs within that rounding
        assert!(
            (stated - sampled).abs() <= 1e-3 * sampled.max(1.0),
            "{path}: stated {stated}, samples {sampled}"
        );
    }
}

/// Budgets checked before the work: a `--ts` whose samples would exceed `--max-samples` by the
/// path's time at its feeds alone is refused before anything is planned or written (it wrote
/// ~15 GB for 110 s first), so is a `--ts` longer than the whole motion (it printed a duration of
/// 300 digits), path file and G-code alike; exit 1 (a value the command refused). A dwell of a
/// day at Ts = 2 ms (`G4 P100000`, 5·10^7 samples) is past the default budget of 10^7 (it
/// wrote 2.9 GB within the old one of 10^8) and plans at a Ts within it.
#[test]
fn budgets_are_checked_before_the_work() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("part.ngc"), "G21 G90\nG0 X0 Y0\nG1 X10 F600\nG4 P100\nM2\n").unwrap();
    std::fs::write(p.join("dwell.ngc"), "G21 G90\nG0 X10 Y0\nG4 P100000\nG1 X20 F600\nM2\n").unwrap();
    for (path, ts, needle) in [
        ("demo", "1e-9", "more than --max-samples 10000000"),
        ("part.ngc", "1e-7", "more than --max-samples 10000000"),
        (
            "dwell.ngc",
            "0.002",
            "at least 50000525 samples at Ts = 0.002 s (the moves at their feeds and the dwells take 100001.05 s), more than --max-samples 10000000",
        ),
        ("demo", "1e300", "--ts 1e300 s is longer than the whole motion"),
        ("part.ngc", "1000", "is longer than the whole motion"),
    ] {
        let out = parakin(&["plan", "--path", path, "--ts", ts, "--output", "t.csv"], p);
        fails(&out, &[needle]);
        assert_eq!(out.status.code(), Some(1), "{path} at {ts}");
        assert!(!p.join("t.csv").exists(), "{path} at {ts}: an output was written");
    }
    // within the budget, the same program plans
    ok(&parakin(&["plan", "--path", "part.ngc", "--ts", "0.002", "--output", "t.csv"], p));
    // the dwell is refused by the budget alone: at a Ts within it, the program plans
    ok(&parakin(&["plan", "--path", "dwell.ngc", "--ts", "1", "--output", "d.csv"], p));
}

/// `--dynamics`: the trajectory gains tau1..tau4 (CSV and `.npy` alike), every one within the
/// robot file's torque_limit and near it somewhere, the plan slower than without (the torques,
/// not the path's limits, set the pace on examples/robots/light-drives.toml); with
/// `--torque-min` every |tau_i| is at least that with the signs of the first sample. Refused in
/// one line: `--dynamics` without `--robot`, a `torque_min` without `--dynamics`, a preload the
/// path cannot hold (with the largest it can).
#[test]
fn dynamics_keeps_the_torques_within_their_limits_and_writes_them() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let d = tmp();
    let p = d.path();
    let (robot, path) =
        (root.join("examples/robots/light-drives.toml"), root.join("examples/paths/fast-circle.toml"));
    let (robot, path) = (robot.to_str().unwrap(), path.to_str().unwrap());
    let duration = |err: &str| -> f64 {
        err.split("duration ").nth(1).and_then(|r| r.split(' ').next()).and_then(|v| v.parse().ok()).unwrap()
    };
    let free = parakin(&["plan", "--robot", robot, "--path", path, "--ts", "0.002", "--output", "f.csv"], p);
    ok(&free);
    let mut durations = vec![duration(&String::from_utf8_lossy(&free.stderr))];
    for (extra, out, least) in [(None, "t.csv", 0.0), (None, "t.npy", 0.0), (Some("0.3"), "m.csv", 0.3)] {
        let mut args =
            vec!["plan", "--robot", robot, "--dynamics", "--path", path, "--ts", "0.002", "--output", out];
        if let Some(t) = extra {
            args.extend(["--torque-min", t]);
        }
        let run = parakin(&args, p);
        ok(&run);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains("plan: drive torques ("), "{err}");
        durations.push(duration(&err));
        let (h, rows) = if out.ends_with(".npy") { read_npy(&p.join(out)) } else { read_csv(&p.join(out)) };
        let cols: Vec<usize> =
            (1..=4).map(|i| h.iter().position(|c| c == &format!("tau{i}")).unwrap()).collect();
        assert_eq!(cols[0], 13, "{h:?}");
        let mut top: f64 = 0.0;
        let first: Vec<f64> = cols.iter().map(|&c| rows[0][c].parse::<f64>().unwrap().signum()).collect();
        for r in &rows {
            for (k, &c) in cols.iter().enumerate() {
                let tau: f64 = r[c].parse().unwrap();
                assert!(tau.abs() <= 1.5 * (1.0 + 1e-9), "{out}: tau{} = {tau}", k + 1);
                top = top.max(tau.abs());
                if least > 0.0 {
                    assert!(
                        tau.abs() >= least * (1.0 - 1e-9) && tau.signum() == first[k],
                        "{out}: tau{} = {tau}",
                        k + 1
                    );
                }
            }
        }
        assert!(top > 1.45, "{out}: the torques never near their limit ({top})");
    }
    assert!(durations[1] > 5.0 * durations[0] && durations[3] > durations[1], "{durations:?}");
    fails(
        &parakin(&["plan", "--dynamics", "--path", path, "--ts", "0.002", "--output", "x.csv"], p),
        &["--dynamics needs --robot"],
    );
    fails(
        &parakin(
            &[
                "plan",
                "--robot",
                robot,
                "--torque-min",
                "0.2",
                "--path",
                path,
                "--ts",
                "0.002",
                "--output",
                "x.csv",
            ],
            p,
        ),
        &["torque_min 0.2 N m", "needs --dynamics"],
    );
    let out = parakin(
        &[
            "plan",
            "--robot",
            robot,
            "--dynamics",
            "--torque-min",
            "1.2",
            "--path",
            path,
            "--ts",
            "0.002",
            "--output",
            "x.csv",
        ],
        p,
    );
    fails(
        &out,
        &[
            "torque_min 1.2 N m cannot be kept at (",
            "the largest preload there is",
            "along the whole path the largest torque_min is 0.",
        ],
    );
    assert_eq!(out.status.code(), Some(6));
    assert!(!p.join("x.csv").exists());
}

/// Numbers in messages are a person's (issue 33): no run of float noise (more than ten
/// significant digits, `0.000999999999995449 s`, `100000.20000000001 s`,
/// `0.000051918794469221496 m`) and no `-0`, across plan's refusals and summaries and
/// workspace's line, which printed them raw.
#[test]
fn messages_print_no_float_noise() {
    let d = tmp();
    let p = d.path();
    std::fs::write(p.join("m73.ngc"), "G21 G90\nG1 X5 Y0 F600\nM73 P100\nG1 X10\nM2\n").unwrap();
    let mut arcs = String::from("G21 G90 G64 P0.1 Q0.1\nG0 X20 Y0\n");
    for k in 1..200 {
        let a = f64::from(k) * 0.05;
        arcs.push_str(&format!("G1 X{:.4} Y{:.4} F1200\n", 20.0 * a.cos(), 20.0 * a.sin()));
    }
    std::fs::write(p.join("arcs.ngc"), arcs + "M2\n").unwrap();
    std::fs::write(p.join("dwell.ngc"), "G21 G90\nG0 X10 Y0\nG4 P100000.2\nM2\n").unwrap();
    let runs = [
        vec![
            "plan", "--path", "m73.ngc", "--scale", "0.001", "--origin", "0.5,0.5", "--ts", "0.002",
            "--output", "x.csv",
        ],
        vec!["plan", "--path", "arcs.ngc", "--ts", "0.002", "--output", "a.csv"],
        vec!["plan", "--path", "dwell.ngc", "--ts", "0.002", "--output", "d.csv"],
        vec!["plan", "--path", "demo", "--ts", "1e-9", "--output", "t.csv"],
        vec!["workspace", "--robot", "paper", "--psi", "-0.0", "--resolution", "10", "--output", "w.svg"],
    ];
    let mut said = String::new();
    for args in &runs {
        said.push_str(&String::from_utf8_lossy(&parakin(args, p).stderr));
    }
    for word in said.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-')) {
        let digits = word.trim_start_matches(['-', '0', '.']).chars().filter(char::is_ascii_digit).count();
        assert!(digits <= 10, "`{word}` in:\n{said}");
        assert!(word != "-0", "-0 in:\n{said}");
    }
    assert!(said.contains("(0.001 s at its feeds)"), "{said}");
    assert!(said.contains("the dwells take 100000.25 s"), "{said}");
    assert!(said.contains("at psi = 0\n"), "{said}");
}
