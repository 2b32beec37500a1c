//! Bad inputs across the commands: values once accepted that should not be, meaningless values, and
//! an error with a cause said once.

use std::path::Path;

use parakin::Robot;

use crate::common::{fails, ok, parakin, tmp, write_trajectory};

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
    // a pose out of reach: exit 5, as README's table says (it was 1)
    let out = fk(&["--method", "newton", "--start", "5,5,0"]);
    fails(&out, &["--start 5,5,0 is not a pose of robot 'paper': leg 1 cannot reach the pose"]);
    assert_eq!(out.status.code(), Some(5));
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

/// The exit code says the error's kind (README.md, "Exit codes"), one case a kind: the map from
/// the library's kinds to the codes is the command's one table, and a script can tell a file it
/// cannot read from a path it cannot plan.
#[test]
fn exit_codes_say_what_kind_of_thing_went_wrong() {
    let d = tmp();
    let p = d.path();
    write_trajectory(&p.join("poses.csv"), 0.01, 20);
    std::fs::write(p.join("bad.toml"), "name = 'x'\n[[leg]]\nbase = [0.0, 0.0]\n").unwrap();
    std::fs::write(p.join("far.ngc"), "G21 G90\nG1 X500 Y0 F1000\n").unwrap();
    std::fs::write(p.join("unstable.toml"), "robot = \"paper\"\nduration = 0.5\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\nkp = -5.0\n").unwrap();
    ok(&parakin(&["ik", "--robot", "paper", "--input", "poses.csv", "--output", "joints.csv"], p));
    std::fs::write(p.join("far.csv"), "t,x,y,psi\n0,5,5,0\n").unwrap();
    std::fs::write(
        p.join("still.toml"),
        "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\nspeed = 0.1\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\nspeed = 0.1\n",
    )
    .unwrap();
    let code = |args: &[&str]| parakin(args, p).status.code();
    let cases: [(&[&str], i32); 12] = [
        (
            &[
                "fk",
                "--robot",
                "paper",
                "--input",
                "joints.csv",
                "--output",
                "o.csv",
                "--method",
                "newton",
                "--epsilon",
                "0",
            ],
            1,
        ),
        (&["ik", "--robot", "paper", "--input", "missing.csv", "--output", "o.csv"], 3),
        (&["robot", "show", "bad.toml"], 4),
        (&["robot", "show", "paper", "--no-such-flag"], 2),
        (&["plan", "--path", "far.ngc", "--ts", "0.002", "--output", "o.csv", "--robot", "paper"], 6),
        (&["simulate", "unstable.toml", "--output", "out"], 7),
        // a pose out of reach given to the command, a file it cannot write, a G-code file and a
        // scenario it cannot read, a path file the planner refuses, a calibration without enough
        // samples
        (&["ik", "--robot", "paper", "--input", "far.csv", "--output", "o.csv"], 5),
        (&["ik", "--robot", "paper", "--input", "poses.csv", "--output", "no-such-folder/o.csv"], 3),
        (&["plan", "--path", "missing.ngc", "--ts", "0.002", "--output", "o.csv"], 3),
        (&["simulate", "missing.toml", "--output", "out"], 3),
        (&["plan", "--path", "still.toml", "--ts", "0.002", "--output", "o.csv"], 6),
        (&["calibrate", "--robot", "paper", "--input", "joints.csv", "--output", "c.toml"], 8),
    ];
    for (args, expected) in cases {
        assert_eq!(code(args), Some(expected), "parakin {}", args.join(" "));
    }
}

/// Negative numbers are values, refused with their range (clap said "unexpected argument '-0'").
#[test]
fn negative_values_are_refused_by_their_range() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("s.toml"),
        "robot = \"paper\"\nduration = 0.1\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n",
    )
    .unwrap();
    std::fs::write(p.join("j.csv"), "t,q1,q2,q3,q4\n0,0,0,0,0\n").unwrap();
    for (args, needle) in [
        (
            vec!["plan", "--path", "demo", "--ts", "-0.002", "--output", "t.csv"],
            "Ts must be positive, got -0.002",
        ),
        (vec!["rt", "s.toml", "--duration", "-1"], "duration must be non-negative, got -1"),
        (
            vec![
                "calibrate",
                "--robot",
                "paper",
                "--input",
                "j.csv",
                "--max-std",
                "-1",
                "--output",
                "c.toml",
            ],
            "--max-std must be a positive number, got -1",
        ),
        (vec!["fk", "--robot", "paper", "--input", "j.csv", "--output", "e.csv", "--ts", "-1"], "-1"),
    ] {
        let out = parakin(&args, p);
        fails(&out, &[needle]);
        assert!(!String::from_utf8_lossy(&out.stderr).contains("unexpected argument"), "{args:?}");
    }
}

/// `--output -` is refused (a file named `-` was written): the outputs are files, written whole.
#[test]
fn a_dash_is_not_an_output() {
    let d = tmp();
    let p = d.path();
    for args in [
        vec!["plan", "--path", "demo", "--ts", "0.002", "--output", "-"],
        vec!["plan", "--path", "demo", "--ts", "0.002", "--output=-"],
        vec!["ik", "--robot", "paper", "--input", "in.csv", "--output", "-"],
    ] {
        let out = parakin(&args, p);
        fails(&out, &["-: the outputs are files, written whole (no standard output)"]);
        assert!(!p.join("-").exists(), "{args:?}");
    }
}

/// What a newcomer met (issue 33): a PNG that cannot be written names the file and the reason in
/// one line (it printed the image library's Debug chain); an output folder that cannot be made
/// is named as asked (not its temporary sibling); a scenario's missing path file is named with
/// the scenario and the key; `calibrate` without `--input` points to `--suggest-path`;
/// `simulate` and `rt` take `--scenario` as the other commands take their inputs; `--help`
/// gives the units of `--start` and `--origin`.
#[test]
fn a_newcomers_messages_name_what_and_where() {
    let d = tmp();
    let p = d.path();
    let out = parakin(
        &["workspace", "--robot", "paper", "--resolution", "50", "--output", "no/such/dir/map.png"],
        p,
    );
    fails(&out, &["cannot write no/such/dir/map.png: No such file or directory"]);
    // a file that cannot be written: exit 3, as for an SVG or a CSV (a PNG's was 1)
    assert_eq!(out.status.code(), Some(3));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("ImageError"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scenario = root.join("examples/scenario.toml");
    let scenario = scenario.to_str().unwrap();
    // (/proc refuses a new folder even to root)
    let out = parakin(&["simulate", scenario, "--output", "/proc/parakin-no-folder"], p);
    fails(&out, &["cannot create /proc/parakin-no-folder"]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("parakin-tmp"));
    std::fs::write(
        p.join("s.toml"),
        "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"missing.toml\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n",
    )
    .unwrap();
    fails(
        &parakin(&["simulate", "s.toml", "--output", "out"], p),
        &["s.toml: path = \"missing.toml\": cannot read", "missing.toml"],
    );
    fails(
        &parakin(&["calibrate", "--robot", "paper", "--output", "c.toml"], p),
        &["needs --input", "--suggest-path"],
    );
    let short = std::fs::read_to_string(scenario).unwrap().replace("duration = 4.0", "duration = 0.2");
    std::fs::create_dir_all(p.join("paths")).unwrap();
    std::fs::copy(root.join("examples/paths/square.toml"), p.join("paths/square.toml")).unwrap();
    std::fs::write(p.join("short.toml"), short).unwrap();
    ok(&parakin(&["simulate", "--scenario", "short.toml", "--output", "sim"], p));
    assert!(p.join("sim/summary.json").exists());
    ok(&parakin(&["rt", "--scenario", "short.toml", "--duration", "0.05"], p));
    // both ways at once: a usage error
    let both = parakin(&["simulate", "short.toml", "--scenario", "short.toml"], p);
    assert_eq!(both.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&both.stderr).contains("cannot be used with '--scenario"));
    let help = ok(&parakin(&["fk", "--help"], p));
    assert!(help.contains("x,y,psi [m, m, rad]"), "{help}");
    let help = ok(&parakin(&["plan", "--help"], p));
    assert!(help.contains("as x,y [m, m]"), "{help}");
}

/// A long job in a pipe says that it runs and, at its end, how long it took (it printed
/// nothing for 105 s); a short one says nothing more than before (PARAKIN_PIPED_AFTER_MS sets
/// how long "long" is, 2 s by default).
#[test]
fn a_piped_long_job_says_when_it_started_and_ended() {
    let d = tmp();
    let p = d.path();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_parakin"))
        .args(["plan", "--path", "demo", "--ts", "0.0002", "--output", "t.csv"])
        .env("PARAKIN_PIPED_AFTER_MS", "0")
        .current_dir(p)
        .output()
        .unwrap();
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("parakin: demo: running, started 0.0 s ago"), "{err}");
    assert!(err.contains("parakin: demo: done in "), "{err}");
    let out = parakin(&["plan", "--path", "demo", "--ts", "0.002", "--output", "t.csv"], p);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("running"), "a short job");
}

/// `bench --help` promises its peers only where the build has them (issue 33: it promised a
/// generic solver that the default build lacks).
#[test]
fn bench_says_where_its_peers_come_from() {
    let d = tmp();
    let help = ok(&parakin(&["bench", "--help"], d.path()));
    assert!(help.contains("--features peers"), "{help}");
    let list = ok(&parakin(&["--help"], d.path()));
    assert!(list.contains("--features peers"), "{list}");
}

/// A reader that has gone is no panic (a tester's `2>&1 | head -1` exited 101, std's panic on
/// a closed pipe): standard output ends the command as a pipe's SIGPIPE would (141, nothing left
/// to say), standard error is given up quietly and the command finishes its work.
#[test]
fn a_closed_pipe_is_no_panic() {
    use std::process::{Command, Stdio};
    let d = tmp();
    let run = |args: &[&str], close_stdout: bool| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_parakin"))
            .args(args)
            .current_dir(d.path())
            .stdout(if close_stdout { Stdio::piped() } else { Stdio::null() })
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // the reader goes before the command writes
        if close_stdout {
            drop(child.stdout.take());
        } else {
            drop(child.stderr.take());
        }
        child.wait_with_output().unwrap()
    };
    let out = run(&["robot", "show", "paper"], true);
    assert_eq!(out.status.code(), Some(141), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    let out =
        run(&["plan", "--robot", "paper", "--path", "demo", "--ts", "0.002", "--output", "t.csv"], false);
    assert_eq!(out.status.code(), Some(0));
    assert!(d.path().join("t.csv").exists(), "the work is done");
}
