//! The one registry of direct-kinematics methods (issue 13): names round-trip, every method
//! builds from it, a run's first sample means the same in every caller, and estimators own their
//! robot (so they can be stored, moved to a thread and outlive the caller's robot).

use std::sync::Arc;

use parakin::direct::{DirectKinematics, Estimator, Method, MethodOptions, Sample, Status};
use parakin::kinematics::inverse_kinematics;
use parakin::simulation::{Record, ScenarioFile, Sink, simulate};
use parakin::trajectory::{Plan, demo_path};
use parakin::{Pose, Robot};

#[test]
fn every_name_round_trips() {
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    assert_eq!(names, ["newton", "newton-x", "newton-fdi", "feedforward", "feedback"]);
    for m in Method::ALL {
        assert_eq!(m.to_string().parse::<Method>().unwrap(), m);
        // the file form (serde) is the same name
        #[derive(serde::Serialize, serde::Deserialize)]
        struct Entry {
            method: Method,
        }
        let text = toml::to_string(&Entry { method: m }).unwrap();
        assert_eq!(text.trim(), format!("method = \"{}\"", m.name()));
        assert_eq!(toml::from_str::<Entry>(&text).unwrap().method, m);
    }
    let err = "newtonx".parse::<Method>().unwrap_err().to_string();
    assert!(
        err.contains("estimator method `newtonx`: newton, newton-x, newton-fdi, feedforward or feedback"),
        "{err}"
    );
}

#[test]
fn every_method_builds_and_recovers_a_pose() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let x = Pose::new(0.52, 0.47, 0.1);
    let q = inverse_kinematics(&robot, &x).unwrap().q1();
    for m in Method::ALL {
        let mut e = m.build(robot.clone(), &MethodOptions::default()).unwrap();
        assert_eq!(e.method(), m);
        assert_eq!(e.name(), m.name());
        let sample = Sample { q: &q, dq: None, ddq: None, desired: Some(x), missed: 0 };
        let status = e.start(x, &sample);
        assert!(!status.flagged(), "{m}: {status:?}");
        // a second, identical sample: every method stays at the pose
        let status = e.step(&sample);
        assert!(!status.flagged(), "{m}: {status:?}");
        assert!((e.pose() - x).norm() < 1e-9, "{m}: {}", (e.pose() - x).norm());
    }
    // what a method cannot do is refused when it is built, not when it is stepped
    let three = Robot::builtin("paper3").unwrap();
    assert!(Method::NewtonFdi.build(three, &MethodOptions::default()).is_err());
    let bad_gain = MethodOptions { gain: parakin::direct::Gain::Uniform(2000.0), ..MethodOptions::default() };
    assert!(Method::Feedback.build(robot.clone(), &bad_gain).is_err());
    assert!(Method::Newton.build(robot, &bad_gain).is_ok(), "Newton does not use the gain");
}

/// A NaN names its column: a reading `nonfinite:qI`, a measured velocity `nonfinite:dqI`, an
/// acceleration `nonfinite:ddqI` (not `q`, which sent a user to the wrong column), for every
/// method; Newton keeps the pose it solved and drops the rates it could not compute.
#[test]
fn a_non_finite_rate_names_its_column() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let x = Pose::new(0.52, 0.47, 0.1);
    let q = inverse_kinematics(&robot, &x).unwrap().q1();
    let (zero, mut bad) = ([0.0; 4], [0.0; 4]);
    bad[1] = f64::NAN;
    let mut bad_q = q.clone();
    bad_q[2] = f64::INFINITY;
    let options = MethodOptions { ts: 0.002, ..MethodOptions::default() };
    for m in Method::ALL {
        let mut e = m.build(robot.clone(), &options).unwrap();
        let good = Sample { q: &q, dq: Some(&zero), ddq: Some(&zero), desired: Some(x), missed: 0 };
        assert!(e.start(x, &good).is_ok(), "{m}");
        let status = e.step(&Sample { q: &bad_q, dq: Some(&bad), ..good });
        if m == Method::NewtonFdi {
            // a dead encoder is isolated: the pose comes from the other drives
            assert_eq!(status.to_string(), "isolated:q3", "{m}");
            assert!((e.pose() - x).norm() < 1e-9, "{m}");
            // fault isolation uses the readings alone (q3 is still to be readmitted)
            let status = e.step(&Sample { dq: Some(&bad), ..good });
            assert!(status.updated(), "{m}: {status}");
            continue;
        }
        assert_eq!(status.to_string(), "nonfinite:q3", "{m}: the reading comes first");
        let status = e.step(&Sample { dq: Some(&bad), ..good });
        assert_eq!(status, Status::NonFiniteVelocity { drive: 2 }, "{m}");
        assert_eq!(status.to_string(), "nonfinite:dq2", "{m}");
        assert!(status.flagged() && (e.pose() - x).norm() < 1e-9, "{m}");
        if m.has_rates() {
            assert!(e.velocity().is_none(), "{m}");
            let status = e.step(&Sample { ddq: Some(&bad), ..good });
            assert_eq!(status.to_string(), "nonfinite:ddq2", "{m}");
            assert!(e.velocity().is_some() && e.acceleration().is_none(), "{m}");
        }
        assert!(e.step(&good).is_ok(), "{m}: the next good sample is used");
    }
}

/// The estimators own their robot: a controller stores both, moves to another thread and keeps
/// working after the caller's handle is gone.
#[test]
fn an_estimator_outlives_the_callers_robot_and_moves_to_a_thread() {
    struct Controller {
        robot: Arc<Robot>,
        estimator: Estimator,
    }
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let controller = Controller {
        estimator: Method::Feedback.build(robot.clone(), &MethodOptions::default()).unwrap(),
        robot,
    };
    let handle = std::thread::spawn(move || {
        let mut c = controller;
        let home = c.robot.home();
        let q = inverse_kinematics(&c.robot, &home).unwrap().q1();
        c.estimator.reset(home, &q);
        let status = c.estimator.step(&Sample { q: &q, dq: None, ddq: None, desired: None, missed: 0 });
        (status, (c.estimator.pose() - home).norm())
    });
    let (status, err) = handle.join().unwrap();
    assert!(status.is_ok() && err < 1e-12, "{status:?} {err}");
}

/// The simulation's first sample is what `fk` writes (one definition, `Estimator::start`): the
/// Newton family solves it (`newton-fdi` included), the estimators report their start pose. An
/// encoder offset makes the two differ.
#[test]
fn the_simulation_starts_each_method_as_fk_does() {
    struct First(Vec<(Pose, Status)>, Pose);
    impl Sink for First {
        fn record(&mut self, r: &Record<'_>) {
            if r.k == 0 {
                self.0 = r.estimates.to_vec();
                self.1 = r.plant.pose;
            }
        }
    }
    let mut text = String::from(
        "robot = \"paper\"\nduration = 0.01\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\n\
         [calibration]\nencoder_offset = [0.002, -0.001, 0.0, 0.001]\n",
    );
    for m in Method::ALL {
        text.push_str(&format!("[[estimator]]\nmethod = \"{m}\"\n"));
    }
    let file = ScenarioFile::from_toml_str(&text).unwrap();
    let robot = Robot::builtin("paper").unwrap();
    let plan = Plan::new(&demo_path(), file.ts).unwrap();
    let sc = file.resolve(robot.clone(), robot, Some(plan), None).unwrap();
    let mut first = First(Vec::new(), Pose::zeros());
    simulate(sc, &mut first).unwrap();
    assert_eq!(first.0.len(), Method::ALL.len());
    for (m, (pose, status)) in Method::ALL.iter().zip(&first.0) {
        let moved = (pose - first.1).norm();
        if m.solves_each_sample() {
            assert!(moved > 1e-5, "{m} did not solve the first sample: {moved} {status:?}");
        } else {
            assert_eq!(*status, Status::Updated, "{m}");
            assert_eq!(moved, 0.0, "{m}");
        }
    }
}
