//! Closed-loop path control (issue 5): model-based control on a perfect plant, the effect of
//! calibration errors, feedback versus feedforward under a desired/actual mismatch, open loop.

use parakin::dynamics::{Distribution, Dynamics, State};
use parakin::simulation::*;
use parakin::trajectory::{Plan, demo_path};
use parakin::{Error, Pose, Robot};
use parakin::{KinematicsError, PlanError, ScenarioError, SimulationError};

struct Nothing;
impl Sink for Nothing {
    fn record(&mut self, _: &Record<'_>) {}
}

fn scenario(text: &str, torques: Option<Vec<(f64, Vec<f64>)>>) -> Scenario {
    let file = ScenarioFile::from_toml_str(text).unwrap();
    let robot = Robot::builtin(&file.robot).unwrap();
    let plant = match &file.calibration {
        Some(c) => apply_calibration_errors(&robot, c).unwrap(),
        None => robot.clone(),
    };
    let desired = file.path.as_ref().map(|_| Plan::new(&demo_path(), file.ts).unwrap());
    file.resolve(plant, robot, desired, torques).unwrap()
}

const CT: &str = r#"
robot = "paper"
duration = 10.0
ts = 0.002
path = "demo"
[controller]
kind = "computed-torque"
kp = 400.0
kd = 40.0
estimator = 1
[[estimator]]
method = "newton"
[[estimator]]
method = "feedback"
gain = 10.0
[[estimator]]
method = "feedforward"
"#;

const MISCALIBRATED: &str = r#"
[calibration]
base = [[0.0005, 0.0], [0.0, 0.0003], [-0.0004, 0.0002], [0.0, -0.0005]]
proximal = [0.0003, -0.0002, 0.0, 0.0001]
distal = [-0.0002, 0.0003, 0.0002, 0.0]
encoder_offset = [0.001, -0.0005, 0.0, 0.0008]
"#;

fn norm2(v: &[f64; 3]) -> f64 {
    v[0].hypot(v[1])
}

#[test]
fn computed_torque_tracks_the_demo_path_on_a_perfect_plant() {
    let s = simulate(scenario(CT, None), &mut Nothing).unwrap();
    let track = s.max_tracking_error.unwrap();
    eprintln!("computed torque, perfect plant: tracking {track:?}");
    // Stated bound: 0.1 mm and 0.1 mrad along the whole Fig. 7 path at Ts = 2 ms. What is left is
    // the zero-order hold of the torques and the half-period lag of the differenced drive
    // velocities in x^' (about |x''| Ts / 2 = 1 mm/s, through Kd = 40 /s and Kp = 400 /s^2: ~0.1 mm).
    assert!(norm2(&track) < 1e-4 && track[2] < 1e-4, "{track:?}");
    // Newton's estimate is the true pose (perfect model, ideal encoders).
    assert!(norm2(&s.estimators[0].max_error_true) < 1e-9);
    assert!(s.saturations.iter().all(|&c| c == 0));
}

/// `distribution = "optimal"` in a scenario: with one drive limited to 70 % of the largest
/// torque the minimum-norm split asks of it along the demo path, the minimum-norm split saturates
/// it, the optimal one keeps every drive within its limit (the others take its share) and tracks
/// within the bound of the full-strength robot.
#[test]
fn the_optimal_distribution_keeps_a_weak_drive_within_its_limit() {
    struct Peak(Vec<f64>);
    impl Sink for Peak {
        fn record(&mut self, r: &Record<'_>) {
            for (p, u) in self.0.iter_mut().zip(r.torques) {
                *p = p.max(u.abs());
            }
        }
    }
    let text =
        |dist: &str| CT.replace("estimator = 1\n", &format!("estimator = 1\ndistribution = \"{dist}\"\n"));
    let run = |robot: &Robot, dist: &str, sink: &mut dyn Sink| {
        let f = ScenarioFile::from_toml_str(&text(dist)).unwrap();
        let plan = Plan::new(&demo_path(), f.ts).unwrap();
        simulate(f.resolve(robot.clone(), robot.clone(), Some(plan), None).unwrap(), sink).unwrap()
    };
    let base = Robot::builtin("paper").unwrap();
    let mut peak = Peak(vec![0.0; 4]);
    run(&base, "minimum-norm", &mut peak);
    let mut file = base.to_file();
    file.leg[2].torque_limit = Some(0.7 * peak.0[2]);
    let weak = Robot::from_file(&file).unwrap();
    let (minimum, optimal) = (run(&weak, "minimum-norm", &mut Nothing), run(&weak, "optimal", &mut Nothing));
    eprintln!(
        "peaks {:?}; saturated periods: minimum norm {:?}, optimal {:?}",
        peak.0, minimum.saturations, optimal.saturations
    );
    assert!(minimum.saturations[2] > 0, "the weak drive saturates under the minimum-norm split");
    assert!(optimal.saturations.iter().all(|&c| c == 0), "{:?}", optimal.saturations);
    let track = optimal.max_tracking_error.unwrap();
    assert!(norm2(&track) < 1e-4 && track[2] < 1e-4, "{track:?}");
}

#[test]
fn calibration_errors_raise_the_error() {
    let perfect = simulate(scenario(CT, None), &mut Nothing).unwrap();
    let text = format!("{CT}{MISCALIBRATED}");
    let bad = simulate(scenario(&text, None), &mut Nothing).unwrap();
    let (tp, tb) = (perfect.max_tracking_error.unwrap(), bad.max_tracking_error.unwrap());
    eprintln!("tracking perfect {tp:?}, miscalibrated {tb:?}");
    // The model believes Newton's pose; the plant is elsewhere by the calibration errors' effect
    // (errors of 0.2–0.5 mm and encoder offsets up to 1 mrad): the position error grows several
    // times, the orientation error by two orders of magnitude, and both stay of the size of the
    // calibration errors.
    assert!(norm2(&tb) > 3.0 * norm2(&tp) && norm2(&tb) > 1e-4 && norm2(&tb) < 5e-3, "{tb:?}");
    assert!(tb[2] > 30.0 * tp[2] && tb[2] < 2e-2, "{tb:?}");
    assert!(norm2(&bad.estimators[0].max_error_true) > 1e-4, "the estimate is off by the calibration");
}

#[test]
fn feedback_stays_bounded_where_feedforward_drifts_under_mismatch() {
    // A weak PD controller: the plant lags the desired path by centimetres, so x_d is not x.
    let text = r#"
robot = "paper"
duration = 10.0
ts = 0.002
path = "demo"
[controller]
kind = "pd"
kp = 3.0
kd = 0.3
[[estimator]]
method = "feedback"
gain = 10.0
[[estimator]]
method = "feedforward"
"#;
    let s = simulate(scenario(text, None), &mut Nothing).unwrap();
    let track = s.max_tracking_error.unwrap();
    let (fb, ff) = (&s.estimators[0], &s.estimators[1]);
    eprintln!("mismatch {track:?}: feedback {:?}, feedforward {:?}", fb.max_error_true, ff.max_error_true);
    assert!(norm2(&track) > 5e-3, "a real mismatch");
    assert!(norm2(&fb.max_error_true) < 1e-3, "feedback bounded: {:?}", fb.max_error_true);
    assert!(norm2(&ff.max_error_true) > 3.0 * norm2(&fb.max_error_true), "feedforward drifts");
}

#[test]
fn the_ideal_case_records_the_torques_its_motion_needs() {
    // Issue 17: the simulation case wrote all-zero torques. The plant follows the plan exactly;
    // its torques are the inverse dynamics of the desired motion (minimum-norm), and applying
    // them to the plant in forward dynamics gives back the desired acceleration.
    let robot = Robot::builtin("paper").unwrap();
    let text = "robot = \"paper\"\nduration = 2.0\nts = 0.02\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n[[estimator]]\nmethod = \"newton\"\n";
    struct Torques(Vec<(State, Pose, Vec<f64>)>);
    impl Sink for Torques {
        fn record(&mut self, r: &Record<'_>) {
            if let Some(d) = r.desired {
                self.0.push((*r.plant, d.acceleration, r.torques.to_vec()));
            }
        }
    }
    let mut sink = Torques(Vec::new());
    simulate(scenario(text, None), &mut sink).unwrap();
    let dynamics = Dynamics::new(robot.clone());
    let mut peak: f64 = 0.0;
    for (state, acc, u) in &sink.0 {
        peak = peak.max(u.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        let back = dynamics.forward(state, u).unwrap();
        assert!((back - acc).norm() < 1e-9 * (1.0 + acc.norm()), "{back} vs {acc}");
    }
    assert!(peak > 0.01, "the torques are not zero: peak {peak} N m");
}

#[test]
fn open_loop_reproduces_inverse_dynamics() {
    // Torques from the inverse dynamics of the planned path, held over each period: the plant
    // follows the path up to the zero-order hold's error.
    let robot = Robot::builtin("paper").unwrap();
    let plan = Plan::new(&demo_path(), 0.002).unwrap();
    let dynamics = Dynamics::new(robot.clone());
    let table: Vec<(f64, Vec<f64>)> = (0..=500)
        .map(|k| {
            // the torque at the middle of the period approximates the period's average
            let a = plan.sample(k);
            let b = plan.sample(k + 1);
            let x = State { pose: (a.pose + b.pose) / 2.0, velocity: (a.velocity + b.velocity) / 2.0 };
            let acc = (a.acceleration + b.acceleration) / 2.0;
            (a.t, dynamics.inverse(&x, &acc, Distribution::MinimumNorm).unwrap())
        })
        .collect();
    let text = "robot = \"paper\"\nduration = 1.0\nts = 0.002\n[controller]\nkind = \"open-loop\"\ntorques = \"u.csv\"\n[[estimator]]\nmethod = \"newton\"\n";
    struct Track(Vec<Pose>);
    impl Sink for Track {
        fn record(&mut self, r: &Record<'_>) {
            self.0.push(r.plant.pose);
        }
    }
    let mut sink = Track(Vec::new());
    let s = simulate(scenario(text, Some(table)), &mut sink).unwrap();
    assert_eq!(s.steps, 500);
    let mut worst: f64 = 0.0;
    for (k, p) in sink.0.iter().enumerate() {
        worst = worst.max((p - plan.sample(k as u64).pose).norm());
    }
    eprintln!("open loop vs plan over 1 s: {worst:e}");
    // The zero-order hold's error grows with the jerk of the plan: in its first second the demo
    // path follows the curvature limit near the spiral's centre by short ramps (1.05e-4 m
    // measured).
    assert!(worst < 2e-4, "{worst}");
    assert!(norm2(&s.estimators[0].max_error_true) < 1e-9);
}

#[test]
fn a_plant_driven_out_of_reach_says_so() {
    // constant unbalanced torques push the platform until a leg is stretched: the error names
    // the plant, the period and the leg, not a path segment (an open loop has none)
    let table = vec![(0.0, vec![50.0, -50.0, 50.0, 0.0]), (10.0, vec![50.0, -50.0, 50.0, 0.0])];
    let text = "robot = \"paper\"\nduration = 2.0\nts = 0.002\n[controller]\nkind = \"open-loop\"\ntorques = \"u.csv\"\n";
    struct Count(u64);
    impl Sink for Count {
        fn record(&mut self, _: &Record<'_>) {
            self.0 += 1;
        }
    }
    let mut sink = Count(0);
    let e = simulate(scenario(text, Some(table)), &mut sink).unwrap_err();
    let Error::Simulation(SimulationError::Plant { t, period, ref source }) = e else {
        panic!("not Error::Simulation(SimulationError::Plant): {e:?}")
    };
    assert!(matches!(**source, Error::Kinematics(KinematicsError::Unreachable { .. })), "{source:?}");
    assert!(period > 0 && period < 1000 && (t - period as f64 * 0.002).abs() < 1e-12, "{t} {period}");
    // the periods before the one that failed were reported, that one was not
    assert!(sink.0 == period || sink.0 == period + 1, "{} {period}", sink.0);
    let m = e.to_string();
    assert!(m.starts_with(&format!("t = {t} s (period {period}): the plant left the robot's reach")), "{m}");
    assert!(m.contains("cannot reach the pose") && !m.contains("segment"), "{m}");
}

#[test]
fn an_ideal_plant_on_a_path_out_of_reach_blames_the_path() {
    // the ideal controller puts the plant on the path: where the path leaves the reach, the
    // error is the path sample's (its segment), not a plant driven there by torques
    let spec = parakin::trajectory::PathSpec::from_toml_str(
        "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [1.5, 0.5]\nspeed = 0.2\n",
    )
    .unwrap();
    let plan = Plan::new(&spec, 0.002).unwrap();
    let file = ScenarioFile::from_toml_str(
        "robot = \"paper\"\nduration = 6.0\nts = 0.002\npath = \"line.toml\"\n[controller]\nkind = \"ideal\"\n",
    )
    .unwrap();
    let robot = Robot::builtin("paper").unwrap();
    let sc = file.resolve(robot.clone(), robot, Some(plan), None).unwrap();
    struct Nothing;
    impl Sink for Nothing {
        fn record(&mut self, _: &Record<'_>) {}
    }
    let e = simulate(sc, &mut Nothing).unwrap_err();
    assert!(matches!(e, Error::Plan(PlanError::Sample { segment: 1, .. })), "{e:?}");
    assert!(e.to_string().contains("cannot reach the pose") && !e.to_string().contains("torques"), "{e}");
}

/// A scenario's length is checked before it runs: `duration = 1e12` at 2 ms ran without end.
#[test]
fn a_scenario_longer_than_the_budget_is_refused_before_it_runs() {
    let text = CT.replace("duration = 10.0", "duration = 1e12");
    let e = ScenarioFile::from_toml_str(&text).and_then(|f| f.check_timing()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Simulation(SimulationError::ScenarioValue(ScenarioError::TooManyPeriods {
                max: MAX_PERIODS,
                ..
            }))
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("5.000e14 control periods, more than 10000000"), "{e}");
    let ok = CT.replace("duration = 10.0", "duration = 20000.0");
    ScenarioFile::from_toml_str(&ok).unwrap().check_timing().unwrap();
}

#[test]
fn scenario_errors() {
    let e = |t: &str| {
        let f = ScenarioFile::from_toml_str(t).and_then(|f| {
            let r = Robot::builtin("paper").unwrap();
            let d = f.path.as_ref().map(|_| Plan::new(&demo_path(), f.ts).unwrap());
            f.resolve(r.clone(), r, d, None)
        });
        f.unwrap_err().to_string()
    };
    let base = "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n";
    // each kind takes only its own keys (the tagged enum), each mistake at its line
    let ce = |c: &str| e(&format!("{base}[controller]\n{c}"));
    assert_eq!(ce("kind = \"ideal\"\nkp = 3\n"), "line 7: key `kp` does not apply to an ideal controller");
    assert_eq!(
        ce("kind = \"open-loop\"\n"),
        "controller (open-loop, line 5): an open-loop controller needs `torques`"
    );
    assert_eq!(ce("kd = 3\n"), "controller (line 5): missing key `kind`");
    assert!(ce("kind = \"pd\"\nkp = \"x\"\n").starts_with("line "), "{}", ce("kind = \"pd\"\nkp = \"x\"\n"));
    assert!(
        ce("kind = \"pd\"\ncolour = 3\n")
            .ends_with("unknown field `colour`, expected one of `kind`, `kp`, `kd`")
    );
    assert!(e(&format!("{base}[controller]\nkind = \"magic\"\n")).contains("controller.kind `magic`"));
    assert!(
        ce("kind = \"computed-torque\"\npreload = 1\n[[estimator]]\nmethod = \"newton\"\n")
            .ends_with("`controller.preload` applies only with distribution = \"preloaded\"")
    );
    assert!(ce("kind = \"pd\"\nkp = \"x\"\n").starts_with("line 7: invalid type"));
    // the estimators and faults are tagged the same way
    let ideal = format!("{base}[controller]\nkind = \"ideal\"\n");
    assert_eq!(
        e(&format!(
            "{ideal}[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"newton\"\ngain = 3\n"
        )),
        "line 11: key `gain` does not apply to a newton estimator"
    );
    assert_eq!(
        e(&format!("{ideal}[[fault]]\ndrive = 1\ntime = 0.5\nkind = \"stuck\"\nsize = 0.1\n")),
        "line 11: key `size` does not apply to a stuck fault"
    );
    assert_eq!(
        e(&format!("{ideal}[[fault]]\ndrive = 1\ntime = 0.5\nkind = \"jump\"\n")),
        "fault 1 (jump, line 7): a jump fault needs `size`"
    );
    assert!(
        e(&format!("{ideal}[[fault]]\ndrive = 1\ntime = \"x\"\nkind = \"drift\"\nsize = 1\n"))
            .starts_with("line 9: invalid type")
    );
    assert!(
        e(&format!(
            "{base}[controller]\nkind = \"pd\"\n[[estimator]]\nmethod = \"feedback\"\ngain = 2000.0\n"
        ))
        .contains("is outside the stability bound 0 <= k < 2/Ts = 1000")
    );
    let msg = e(&format!("{base}[controller]\nkind = \"pd\"\ncolour = 1\n"));
    assert!(msg.starts_with("line 7: unknown field `colour`"), "{msg}");
    assert!(
        e("robot = \"paper\"\nduration = 1.0\nts = 0.002\n[controller]\nkind = \"pd\"\n")
            .contains("needs a `path`")
    );
    assert!(
        e(&format!("{base}estimation_ts = 0.003\n[controller]\nkind = \"pd\"\n")).contains("whole multiple")
    );
    assert!(e(&format!("{base}[controller]\nkind = \"computed-torque\"\nestimator = 2\n[[estimator]]\nmethod = \"newton\"\n")).contains("there are 1 [[estimator]]"));
    // a start of the wrong length (toml alone would keep its first three numbers)
    assert_eq!(
        e(&format!("{base}start = [0.5, 0.5, 0.0, 4.0]\n[controller]\nkind = \"pd\"\n")),
        "line 5: 4 numbers where 3 belong ([x, y, psi])"
    );
    // a calibration offset of the wrong length
    assert_eq!(
        e(&format!(
            "{base}[controller]\nkind = \"pd\"\n[calibration]\nbase = [[0.0, 0.0], [0.001, 0.0, 0.003], [0.0, 0.0], [0.0, 0.0]]\n"
        )),
        "line 8: 3 numbers where 2 belong ([x, y])"
    );
    // a start out of the plant's reach is refused before the run
    let msg = e(&format!("{base}start = [5.0, 5.0, 0.0]\n[controller]\nkind = \"pd\"\n"));
    assert!(msg.starts_with("start: the start pose (5, 5, 0) is out of the plant's reach: leg "), "{msg}");
    assert!(msg.contains("cannot reach the pose"), "{msg}");
}

#[test]
fn injected_faults_are_detected_and_isolated_in_the_loop() {
    // A jump on drive 2 at t = 1 s and, in a second run, a stuck drive 3: the PD controller runs on
    // the (faulty) measurements; newton-fdi isolates the drive and keeps the true pose.
    for (fault, name) in [
        ("kind = \"jump\"\ndrive = 2\ntime = 1.0\nsize = 0.05\n", "jump"),
        ("kind = \"stuck\"\ndrive = 3\ntime = 1.0\n", "stuck"),
        ("kind = \"nan\"\ndrive = 1\ntime = 1.0\n", "nan"),
    ] {
        let text = format!(
            "robot = \"paper\"\nduration = 3.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"computed-torque\"\nestimator = 1\n[[estimator]]\nmethod = \"newton-fdi\"\n[[estimator]]\nmethod = \"newton\"\n[sensor]\ncounts = 65536\n[[fault]]\n{fault}"
        );
        let s = simulate(scenario(&text, None), &mut Nothing).unwrap();
        let (fdi, plain) = (&s.estimators[0], &s.estimators[1]);
        eprintln!(
            "{name}: fdi detected after {:?} s, error after {:?}; newton {:?}",
            fdi.fault_detected_after, fdi.max_error_after_fault, plain.max_error_after_fault
        );
        let delay = fdi.fault_detected_after.expect("detected");
        // a stuck encoder once its residual has grown beyond the encoders' rounding (24 ms
        // measured; 100 ms when it waited for the threshold)
        assert!(delay < if name == "stuck" { 0.04 } else { 0.5 }, "{name}: {delay}");
        let e = fdi.max_error_after_fault.unwrap();
        // A jump or a lost sample is isolated at once (error at the encoder's resolution); a stuck
        // encoder only once the drive has moved by a few counts: the estimate, and the controller
        // that uses it, follow the frozen reading until then (stated bound 0.5 mm and 2 mrad;
        // 0.17 mm and 0.7 mrad measured, 1.9 mm and 8 mrad when it waited for the threshold).
        // A NaN sample isolates drive 1 at once, and it is readmitted 50 samples later (4.0e-5 m
        // measured; the estimate was held there and off by 2.6e-4 m before newton-fdi isolated
        // a dead reading).
        let (bound_xy, bound_psi) = match name {
            "stuck" => (5e-4, 2e-3),
            _ => (2e-4, 1e-3),
        };
        assert!(norm2(&e) < bound_xy && e[2] < bound_psi, "{name}: {e:?}");
        assert!(norm2(&plain.max_error_after_fault.unwrap()) > 2.0 * norm2(&e) || name == "nan", "{name}");
        if name == "jump" {
            // Plain Newton takes the faulty drive in: its least-squares pose is off.
            assert!(norm2(&plain.max_error_after_fault.unwrap()) > 3.0 * norm2(&e));
        }
        if name == "nan" {
            assert_eq!(delay, 0.0);
        }
        // The plant follows the path on the other drives: computed torque leaves the isolated
        // drive out of its velocity x^' (a stuck encoder's zero velocity kept in pulled the
        // plant 6.3 mm and 25 mrad off the path after the isolation; 0.06 mm without a fault)
        let track = s.max_tracking_error.unwrap();
        assert!(norm2(&track) < 1e-3 && track[2] < 5e-3, "{name}: tracking {track:?}");
    }
}

/// A dead encoder (`kind = "dead"`: q2 reads NaN from t = 1 s to the end). With the ideal
/// controller the plant follows the path whatever the sensors say: `newton-fdi` isolates q2 at
/// once and keeps the pose from the other three drives, while plain Newton holds its last estimate
/// and falls behind the motion. In closed loop, PD control on the readings holds its torques
/// (a controller cannot servo a drive it cannot see) and the plant drifts out of reach: the error
/// names the dead drive as the cause, not the gains.
#[test]
fn a_dead_encoder_is_isolated_for_good() {
    let base = "robot = \"paper\"\nduration = 3.0\nts = 0.002\npath = \"demo\"\n";
    let tail = "[[estimator]]\nmethod = \"newton-fdi\"\n[[estimator]]\nmethod = \"newton\"\n[sensor]\ncounts = 65536\n[[fault]]\nkind = \"dead\"\ndrive = 2\ntime = 1.0\n";
    let text = format!("{base}[controller]\nkind = \"ideal\"\n{tail}");
    struct Statuses(Vec<String>);
    impl Sink for Statuses {
        fn record(&mut self, r: &Record<'_>) {
            if r.t > 1.0 - 1e-9 {
                self.0.push(r.estimates[0].1.to_string());
            }
        }
    }
    let mut seen = Statuses(Vec::new());
    let s = simulate(scenario(&text, None), &mut seen).unwrap();
    let (fdi, plain) = (&s.estimators[0], &s.estimators[1]);
    assert_eq!(fdi.fault_detected_after, Some(0.0));
    assert_eq!(fdi.isolated_drive, Some(2));
    assert!(!seen.0.is_empty() && seen.0.iter().all(|st| st == "isolated:q2"), "{:?}", &seen.0[..5]);
    let e = fdi.max_error_after_fault.unwrap();
    // three 16-bit encoders through the 3-drive J1 (the nan case's bound above)
    assert!(norm2(&e) < 4e-4 && e[2] < 1e-3, "{e:?}");
    // plain Newton is held where the reading died: off by the path travelled since
    let held = plain.max_error_after_fault.unwrap();
    assert!(norm2(&held) > 100.0 * norm2(&e), "{held:?} vs {e:?}");
    // In closed loop with PD on the readings.
    let text = format!("{base}[controller]\nkind = \"pd\"\n{tail}");
    let e = simulate(scenario(&text, None), &mut Nothing).unwrap_err();
    let Error::Simulation(SimulationError::PlantUnobserved { t, drive: 2, since, .. }) = e else {
        panic!("{e:?}")
    };
    assert!(t > 1.0 && (since - 1.0).abs() < 1e-9, "{t} {since}");
    let msg = e.to_string();
    assert!(
        msg.contains(
            "while the controller held its torques: drive 2's reading has not been finite since t = 1"
        ),
        "{msg}"
    );
    assert!(!msg.contains("gains"), "{msg}");
}

/// The differenced drive velocities across a non-finite reading: the other drives go on with
/// their one-period differences (they used to be differenced from the last all-finite sample,
/// which a dead encoder froze for good), and the drive that read NaN is differenced over the
/// gap when it reads again.
#[test]
fn velocities_are_differenced_per_drive_across_a_bad_reading() {
    struct Readings(Vec<(Vec<f64>, Vec<f64>)>);
    impl Sink for Readings {
        fn record(&mut self, r: &Record<'_>) {
            self.0.push((r.q.to_vec(), r.dq.to_vec()));
        }
    }
    for kind in ["nan", "dead"] {
        let text = format!(
            "robot = \"paper\"\nduration = 0.6\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n[[estimator]]\nmethod = \"newton-fdi\"\n[[fault]]\ndrive = 2\ntime = 0.5\nkind = \"{kind}\"\n"
        );
        let mut seen = Readings(Vec::new());
        simulate(scenario(&text, None), &mut seen).unwrap();
        let r = &seen.0;
        let ts = 0.002;
        for k in 240..r.len() {
            for i in [0, 2, 3] {
                let expected = (r[k].0[i] - r[k - 1].0[i]) / ts;
                assert_eq!(r[k].1[i], expected, "{kind}: drive {} at k = {k}", i + 1);
            }
            assert_eq!(r[k].0[1].is_finite(), k < 250 || (kind == "nan" && k != 250), "{kind} k = {k}");
        }
        if kind == "nan" {
            // q2 again at k = 251: its velocity over the two periods since k = 249
            assert_eq!(r[251].1[1], (r[251].0[1] - r[249].0[1]) / (2.0 * ts));
            assert_eq!(r[252].1[1], (r[252].0[1] - r[251].0[1]) / ts);
        }
    }
}

/// Computed torque on newton-fdi's pose goes on with a dead encoder (q2 NaN from t = 1 s to the
/// end of a 3 s run): newton-fdi isolates q2 and gives the pose from the other three drives, and
/// the controller takes x^' from their velocities (three rows of J1 remain on the redundant
/// robot), so the robot follows its path as in the run without the fault, where PD (above) and
/// the three-drive robot (no drive to spare) hold their torques until the plant leaves reach.
#[test]
fn computed_torque_goes_on_with_a_dead_encoder() {
    struct Torques(Vec<(f64, Vec<f64>)>);
    impl Sink for Torques {
        fn record(&mut self, r: &Record<'_>) {
            self.0.push((r.t, r.torques.to_vec()));
        }
    }
    let base = "robot = \"paper\"\nduration = 3.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"computed-torque\"\nestimator = 1\n[[estimator]]\nmethod = \"newton-fdi\"\n[sensor]\ncounts = 65536\n";
    let clean = simulate(scenario(base, None), &mut Nothing).unwrap();
    let faulty = format!("{base}[[fault]]\nkind = \"dead\"\ndrive = 2\ntime = 1.0\n");
    let mut torques = Torques(Vec::new());
    let s = simulate(scenario(&faulty, None), &mut torques).unwrap();
    let (track, track_clean) = (s.max_tracking_error.unwrap(), clean.max_tracking_error.unwrap());
    eprintln!("tracking error: {track:?} with q2 dead from t = 1 s, {track_clean:?} without");
    let fdi = &s.estimators[0];
    assert_eq!(fdi.isolated_drive, Some(2));
    let e = fdi.max_error_after_fault.unwrap();
    assert!(norm2(&e) < 4e-4 && e[2] < 1e-3, "{e:?}");
    // the path is tracked as well as without the fault, to the three encoders' resolution
    assert!(norm2(&track) < 2.0 * norm2(&track_clean) + 2e-4, "{track:?} vs {track_clean:?}");
    assert!(track[2] < 2.0 * track_clean[2] + 1e-3, "{track:?} vs {track_clean:?}");
    // the torques after the fault are computed each period, not held
    let after: Vec<&Vec<f64>> = torques.0.iter().filter(|(t, _)| *t > 1.0).map(|(_, u)| u).collect();
    assert!(after.len() > 900 && after.iter().flat_map(|u| u.iter()).all(|u| u.is_finite()));
    let changed = after.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(changed + 5 > after.len(), "{changed} of {} periods changed the torques", after.len());
    // drive 2's motor still takes its share (minimum-norm over all four drives)
    assert!(after.iter().any(|u| u[1].abs() > 1e-3));
    // An estimator that holds its pose through the dead reading (plain Newton): the pose is
    // stale, so the controller holds as PD does, and the error names the dead drive.
    let held = faulty.replace("newton-fdi", "newton");
    let err = simulate(scenario(&held, None), &mut Nothing).unwrap_err();
    let Error::Simulation(SimulationError::PlantUnobserved { drive: 2, since, .. }) = err else {
        panic!("{err:?}")
    };
    assert!((since - 1.0).abs() < 1e-9, "{since}");
    // Three drives, one dead: nothing left to see the platform with. The controller holds, and
    // the plant leaves reach with the dead drive named as the cause.
    // (newton-fdi needs a drive to spare: plain Newton, which holds its pose)
    let three = faulty.replace("robot = \"paper\"", "robot = \"paper3\"").replace("newton-fdi", "newton");
    let err = simulate(scenario(&three, None), &mut Nothing).unwrap_err();
    let Error::Simulation(SimulationError::PlantUnobserved { drive: 2, since, .. }) = err else {
        panic!("{err:?}")
    };
    assert!((since - 1.0).abs() < 1e-9, "{since}");
}

#[test]
fn repeated_methods_are_numbered_by_their_own_kind() {
    // Regression: `newton-x` listed first used to shift the numbers of the `newton`s after it.
    let text = "robot = \"paper\"\nduration = 0.02\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n[[estimator]]\nmethod = \"newton-x\"\n[[estimator]]\nmethod = \"newton\"\n[[estimator]]\nmethod = \"newton\"\n";
    let s = simulate(scenario(text, None), &mut Nothing).unwrap();
    let names: Vec<&str> = s.estimators.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["newton-x", "newton-1", "newton-2"]);
}

/// A NaN reading in closed loop (a `nan` fault) no longer ends the run with a non-finite plant:
/// PD holds its previous torques for that period; computed torque on newton-fdi's pose goes on
/// with the other three drives' velocities (the next test).
#[test]
fn a_nan_reading_in_closed_loop_holds_the_torques() {
    struct Torques(Vec<Vec<f64>>);
    impl Sink for Torques {
        fn record(&mut self, r: &Record<'_>) {
            self.0.push(r.torques.to_vec());
        }
    }
    for controller in ["kind = \"pd\"", "kind = \"computed-torque\"\nestimator = 1"] {
        let text = format!(
            "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n[controller]\n{controller}\n[[estimator]]\nmethod = \"newton-fdi\"\n[[fault]]\ndrive = 2\ntime = 0.5\nkind = \"nan\"\n"
        );
        let mut sink = Torques(Vec::new());
        let s = simulate(scenario(&text, None), &mut sink).unwrap();
        assert!(sink.0.iter().flatten().all(|u| u.is_finite()), "{controller}: a torque is not finite");
        let k = 250; // t = 0.5 s: the NaN sample, whose torques are the previous period's for PD
        if controller.contains("pd") {
            assert_eq!(sink.0[k], sink.0[k - 1], "{controller}");
        } else {
            assert_ne!(sink.0[k], sink.0[k - 1], "{controller}");
        }
        assert!(s.max_tracking_error.unwrap()[0] < 5e-3, "{controller}: {:?}", s.max_tracking_error);
    }
}

/// The paper robot with `backlash` rad between every motor and its arm.
fn with_backlash(b: f64) -> Robot {
    let text = Robot::builtin("paper")
        .unwrap()
        .to_toml()
        .replace("torque_limit = 15.0", &format!("torque_limit = 15.0\nbacklash = {b}"));
    let robot = Robot::from_toml_str(&text).unwrap();
    assert!(robot.legs().iter().all(|l| l.dynamics.backlash == b));
    robot
}

/// Drive backlash in the plant (issue 31): with the minimum-norm split the torques cross zero
/// and every motor crosses its gap again and again, the tracking suffers; the backlash-free split
/// keeps the signs, crosses no gap after the start and tracks as well as on a plant without
/// backlash. Without backlash nothing is counted.
#[test]
fn backlash_free_split_removes_what_backlash_does_to_tracking() {
    let run = |distribution: &str, plant: Robot| {
        let text = CT
            .replace("duration = 10.0", "duration = 4.0")
            .replace("kind = \"computed-torque\"", &format!("kind = \"computed-torque\"\n{distribution}"));
        let file = ScenarioFile::from_toml_str(&text).unwrap();
        let desired = Some(Plan::new(&demo_path(), file.ts).unwrap());
        let sc = file.resolve(plant, Robot::builtin("paper").unwrap(), desired, None).unwrap();
        simulate(sc, &mut Nothing).unwrap()
    };
    let (mn, bf) = ("distribution = \"minimum-norm\"", "distribution = \"backlash-free\"\ntorque_min = 0.5");
    let loose = run(mn, with_backlash(0.01));
    let held = run(bf, with_backlash(0.01));
    let clean = run(bf, Robot::builtin("paper").unwrap());
    assert!(loose.backlash_crossings.iter().all(|&c| c >= 2), "{:?}", loose.backlash_crossings);
    assert_eq!(held.backlash_crossings, vec![0; 4]);
    assert!(clean.backlash_crossings.is_empty());
    let (l, h, c) = (
        loose.max_tracking_error.unwrap(),
        held.max_tracking_error.unwrap(),
        clean.max_tracking_error.unwrap(),
    );
    eprintln!(
        "max tracking error: minimum-norm with backlash {l:?}, backlash-free {h:?}, backlash-free without backlash {c:?}"
    );
    // no component worse, the orientation (which the drives' antagonism holds) several times better
    assert!((0..3).all(|k| l[k] >= 0.99 * h[k]) && l[2] > 3.0 * h[2], "{l:?} against {h:?}");
    for k in 0..3 {
        assert!(h[k] < 1.2 * c[k], "{h:?} against {c:?} without backlash");
    }
    // the key's place: torque_min only with backlash-free, not negative
    for (bad, needle) in [
        (
            "distribution = \"optimal\"\ntorque_min = 0.5",
            "`controller.torque_min` applies only with distribution = \"backlash-free\"",
        ),
        (
            "distribution = \"backlash-free\"\ntorque_min = -1.0",
            "controller.torque_min must be zero or a positive torque [N m], got -1",
        ),
        ("distribution = \"backlash-free\"\npreload = 1.0", "`controller.preload` applies only"),
    ] {
        let text = CT.replace("kind = \"computed-torque\"", &format!("kind = \"computed-torque\"\n{bad}"));
        let file = ScenarioFile::from_toml_str(&text).unwrap();
        let desired = Some(Plan::new(&demo_path(), file.ts).unwrap());
        let robot = Robot::builtin("paper").unwrap();
        let e = file.resolve(robot.clone(), robot, desired, None).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
}
