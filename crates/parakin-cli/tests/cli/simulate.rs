//! `parakin simulate` and `parakin run` (the main job): scenario files, faults, the output folder,
//! and the main job's golden outputs.

use std::path::Path;

use parakin::Robot;

use crate::common::{fails, main_job, ok, parakin, read_csv, tmp};
use crate::golden::{differences, fingerprint, plot_summary};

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
    // the report says how long each estimator took to notice (issue 33)
    let report = std::fs::read_to_string(p.join("out/report.html")).unwrap();
    assert!(
        report.contains("Fault: newton-fdi detected it ")
            && report.contains("ms after it began, drive q2 isolated"),
        "the report"
    );
    assert!(
        report.contains("Fault: newton did not detect it") || report.contains("Fault: newton detected it"),
        "the report"
    );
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
    // a path the robot cannot follow: exit 6
    assert_eq!(out.status.code(), Some(6), "{}", String::from_utf8_lossy(&out.stderr));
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

/// The main job's outputs stay what they were when the golden files were taken (issue 13's
/// refactoring held them; a change must be deliberate: rerun with PARAKIN_BLESS=1 and say why in
/// the commit): the CSV files byte for byte (their fingerprints, run-fingerprints.txt), the SVG
/// plots by what they show (run-plots.txt: the texts, each series with its points and extent, the
/// axes, grids and legends in runs; see `golden::plot_summary`), so that a curve, a label or an
/// axis that moves fails it and a byte the SVG writer chose alone (attribute order, the spelling of
/// a number) does not. Timings (summary.json, report.html, stdout) vary from run to run and are
/// not compared.
#[test]
fn the_main_jobs_outputs_are_byte_for_byte_the_golden_ones() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let (fingerprints, plots) = (golden.join("run-fingerprints.txt"), golden.join("run-plots.txt"));
    let d = tmp();
    // the main job's outputs (shared), and computed torque on a newton-fdi estimate with a fault (the main job has neither)
    let ct = "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"computed-torque\"\nestimator = 1\ndistribution = \"preloaded\"\n[[estimator]]\nmethod = \"newton-fdi\"\n[[estimator]]\nmethod = \"feedback\"\n[sensor]\ncounts = 65536\nnoise = 1e-5\n[[fault]]\ndrive = 2\ntime = 0.5\nkind = \"jump\"\nsize = 0.05\n";
    std::fs::write(d.path().join("ct.toml"), ct).unwrap();
    ok(&parakin(&["simulate", "ct.toml", "--output", "out/ct"], d.path()));
    let mut files = String::new();
    let mut shown = String::from(
        "# What the SVG plots of `parakin run` (and of a computed-torque simulation, ct/) show, as\n\
         # tests/cli/golden.rs's plot_summary reads them: written by PARAKIN_BLESS=1 cargo test -p\n\
         # parakin-cli --test cli the_main_jobs_outputs (coordinates in px).\n",
    );
    for case in ["sim", "rt", "ct"] {
        let folder = if case == "ct" { d.path().join("out/ct") } else { main_job().join("out").join(case) };
        let mut names: Vec<String> = std::fs::read_dir(&folder)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".csv") || n.ends_with(".svg"))
            .collect();
        names.sort();
        for n in names {
            let bytes = std::fs::read(folder.join(&n)).unwrap();
            if n.ends_with(".svg") {
                shown += &format!("\n== {case}/{n}\n");
                for line in plot_summary(std::str::from_utf8(&bytes).unwrap()) {
                    shown += &(line + "\n");
                }
            } else {
                files += &format!("{case}/{n} {} {:016x}\n", bytes.len(), fingerprint(&bytes));
            }
        }
    }
    if std::env::var_os("PARAKIN_BLESS").is_some() {
        std::fs::write(&fingerprints, &files).unwrap();
        std::fs::write(&plots, &shown).unwrap();
        return;
    }
    let changed: Vec<String> =
        [differences(&fingerprints, &files), differences(&plots, &shown)].into_iter().flatten().collect();
    assert!(changed.is_empty(), "parakin run's outputs changed:\n{}", changed.join("\n"));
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

/// A controller whose torques are at their limits most of the run is warned of loudly (kp = 1e7
/// saturated every period, psi 1.9 rad off, and said nothing); a sound one is not.
#[test]
fn a_controller_saturated_most_of_the_run_is_warned_of() {
    let d = tmp();
    let p = d.path();
    let scenario = |kp: &str| {
        format!(
            "robot = \"paper\"\nduration = 0.3\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\nkp = {kp}\n[[estimator]]\nmethod = \"newton\"\n"
        )
    };
    std::fs::write(p.join("hard.toml"), scenario("1e7")).unwrap();
    std::fs::write(p.join("sound.toml"), scenario("150")).unwrap();
    let hard = parakin(&["simulate", "hard.toml", "--output", "hard"], p);
    ok(&hard);
    let err = String::from_utf8_lossy(&hard.stderr);
    assert!(err.contains("warning: the torques were at their limits most of the run (drive 1 in"), "{err}");
    let sound = parakin(&["simulate", "sound.toml", "--output", "sound"], p);
    ok(&sound);
    assert!(!String::from_utf8_lossy(&sound.stderr).contains("at their limits"));
}

/// A scenario's `[[fault]]`s act on the runs it is about, not on the motion `[calibrate]` logs to
/// calibrate the model: a drive dead from the start left the calibration NaN readings ("NaN is not
/// a finite number") and docs/scenario.md's example left the reach at t = 43.1 s.
#[test]
fn faults_do_not_act_on_the_calibration_motion() {
    let d = tmp();
    let p = d.path();
    std::fs::write(
        p.join("f.toml"),
        "robot = \"paper\"\nduration = 0.4\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"newton\"\n[calibration]\nbase = [[0.0005, 0.0], [0.0, 0.0003], [-0.0004, 0.0002], [0.0, -0.0005]]\n[calibrate]\n[[fault]]\ndrive = 2\ntime = 0.0\nkind = \"dead\"\n",
    )
    .unwrap();
    let out = ok(&parakin(&["simulate", "f.toml", "--output", "out"], p));
    assert!(out.contains("wrote out/nominal, out/calibration"), "{out}");
    // the runs themselves have the fault: the nominal run's readings of drive 2 are NaN
    let (h, rows) = read_csv(&p.join("out/nominal/joints.csv"));
    let q2 = h.iter().position(|c| c == "q2").unwrap();
    assert!(rows.iter().skip(1).all(|r| r[q2] == "NaN"), "{:?}", &rows[1]);
}

/// examples/backlash.toml as shipped (minimum-norm on a plant with drive backlash) and with the
/// backlash-free split that docs/scenario.md shows: the gap crossings in the summary and in
/// summary.json, none with the preload, and its orientation tracking better.
#[test]
fn the_backlash_example_runs_and_the_backlash_free_split_crosses_no_gap() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let d = tmp();
    let p = d.path();
    for dir in ["robots", "paths"] {
        std::fs::create_dir_all(p.join(dir)).unwrap();
        for e in std::fs::read_dir(root.join("examples").join(dir)).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), p.join(dir).join(e.file_name())).unwrap();
        }
    }
    let text = std::fs::read_to_string(root.join("examples/backlash.toml")).unwrap();
    std::fs::write(p.join("loose.toml"), &text).unwrap();
    let held = text
        .replace("distribution = \"minimum-norm\"", "distribution = \"backlash-free\"")
        .replace("# torque_min = 0.5 ", "torque_min = 0.5   ");
    assert_ne!(held, text);
    std::fs::write(p.join("held.toml"), held).unwrap();
    let mut psi = Vec::new();
    for (name, crossing) in [("loose", true), ("held", false)] {
        let out = parakin(&["simulate", &format!("{name}.toml"), "--output", name], p);
        let stdout = ok(&out);
        assert!(stdout.contains("backlash: the motors left their contact and crossed the gap"), "{stdout}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p.join(name).join("summary.json")).unwrap())
                .unwrap();
        let crossings: Vec<u64> =
            summary["backlash_crossings"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).collect();
        assert_eq!(crossings.iter().all(|&c| c > 0), crossing, "{name}: {crossings:?}");
        assert!(crossing || crossings.iter().all(|&c| c == 0), "{name}: {crossings:?}");
        psi.push(summary["max_tracking_error"][2].as_f64().unwrap());
    }
    assert!(psi[0] > 3.0 * psi[1], "{psi:?}");
}
