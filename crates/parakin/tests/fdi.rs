//! Fault detection and isolation with the redundant drive (issue 8): a seeded sweep over drives,
//! fault sizes, fault kinds and poses, with the detection, isolation and false-alarm rates stated.

mod common;

use common::Rng;
use std::sync::Arc;

use parakin::direct::{DirectKinematics, FaultTolerant, FdiOptions, Sample, Status};
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;
use parakin::{Pose, Robot};

const TS: f64 = 0.002;
const COUNTS: u64 = 65536;

fn quantize(q: f64) -> f64 {
    let d = std::f64::consts::TAU / COUNTS as f64;
    (q / d).round() * d
}

/// `newton-fdi` with 16-bit encoders and a 0.5 mm calibration tolerance, started at `x` (its
/// quantised readings).
fn detector_at(robot: &Arc<Robot>, x: &Pose) -> FaultTolerant {
    let mut fdi = FaultTolerant::new(
        robot.clone(),
        FdiOptions { counts: COUNTS, calibration_tolerance: 5e-4, ts: TS, ..Default::default() },
    )
    .unwrap();
    let q0: Vec<f64> = inverse_kinematics(robot, x).unwrap().q1().into_iter().map(quantize).collect();
    fdi.reset(*x, &q0);
    fdi
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Jump(f64),
    Stuck,
}

/// One trial: the robot on a circle about a random centre offset, a fault on `drive` from sample
/// 200 on; returns (false alarms before the fault, detection delay in samples, isolated drive,
/// worst pose error after isolation [m], samples to the first flag of any kind).
fn trial(
    robot: &Arc<Robot>,
    rng: &mut Rng,
    drive: usize,
    kind: Kind,
) -> (u32, Option<u32>, Option<usize>, f64, Option<u32>) {
    let offset = Pose::new(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06), rng.uniform(-0.3, 0.3));
    let (radius, rate) = (rng.uniform(0.02, 0.06), rng.uniform(1.0, 3.0));
    let pose = |k: usize| circle_motion(robot, radius, rate, k as f64 * TS).0 + offset;
    let mut fdi = detector_at(robot, &pose(0));
    let (mut false_alarms, mut detected, mut isolated, mut worst) = (0u32, None, None, 0.0f64);
    let mut first_flag = None;
    let fault_at = 200;
    let mut stuck_value = 0.0;
    for k in 1..600 {
        let x = pose(k);
        let mut q: Vec<f64> = inverse_kinematics(robot, &x).unwrap().q1().into_iter().map(quantize).collect();
        if k == fault_at {
            stuck_value = q[drive];
        }
        if k >= fault_at {
            match kind {
                Kind::Jump(f) => q[drive] += f,
                Kind::Stuck => q[drive] = stuck_value,
            }
        }
        let st = fdi.step(&Sample { q: &q, ..Default::default() });
        assert!(st.updated(), "{st:?} at k = {k}, drive {drive}, {kind:?}, state {:?}", fdi.state());
        let flagged = matches!(st, Status::Isolated { .. });
        // a false alarm is any flag before the fault (`inconsistent` too)
        if k < fault_at && st.flagged() {
            false_alarms += 1;
        }
        if k >= fault_at && st.flagged() && first_flag.is_none() {
            first_flag = Some((k - fault_at) as u32);
        }
        if k >= fault_at && flagged && detected.is_none() {
            detected = Some((k - fault_at) as u32);
            isolated = fdi.state().isolated;
        }
        if detected.is_some() {
            worst = worst.max((fdi.pose().xy() - x.xy()).norm());
        }
    }
    (false_alarms, detected, isolated, worst, first_flag)
}

#[test]
fn isolation_picks_the_faulty_drive() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let mut rng = Rng(2026);
    let kinds = [Kind::Jump(0.03), Kind::Jump(0.1), Kind::Jump(-0.3), Kind::Stuck];
    let (mut trials, mut detections, mut correct, mut false_alarm_samples) = (0u32, 0u32, 0u32, 0u32);
    let (mut delays_stuck, mut flags_stuck) = (Vec::new(), Vec::new());
    let mut missed_jumps = 0u32;
    let mut worst_error: f64 = 0.0;
    for drive in 0..4 {
        for kind in kinds {
            for _ in 0..10 {
                let (fa, det, iso, err, flag) = trial(&robot, &mut rng, drive, kind);
                trials += 1;
                if matches!(kind, Kind::Stuck) {
                    flags_stuck.push(flag.unwrap_or(u32::MAX));
                }
                false_alarm_samples += fa;
                if det.is_none() && matches!(kind, Kind::Jump(_)) {
                    missed_jumps += 1;
                }
                if let Some(d) = det {
                    detections += 1;
                    if iso == Some(drive) {
                        correct += 1;
                        worst_error = worst_error.max(err);
                    }
                    if matches!(kind, Kind::Stuck) {
                        delays_stuck.push(d);
                    }
                }
            }
        }
    }
    let fault_free_samples = trials * 199;
    let detection_rate = f64::from(detections) / f64::from(trials);
    let isolation_rate = f64::from(correct) / f64::from(detections.max(1));
    let false_alarm_rate = f64::from(false_alarm_samples) / f64::from(fault_free_samples);
    delays_stuck.sort_unstable();
    flags_stuck.sort_unstable();
    eprintln!(
        "FDI sweep: {trials} trials (4 drives x 4 fault kinds x 10 poses): detection rate {detection_rate:.3}, correct isolation {isolation_rate:.3}, \
         false alarms {false_alarm_samples} in {fault_free_samples} fault-free samples ({false_alarm_rate:.2e}); stuck-encoder delays {:?} samples \
         (to the first flag: {:?}); worst pose error after isolation {worst_error:.2e} m",
        delays_stuck, flags_stuck
    );
    // Stated rates: every jump of 0.03 rad and more detected at once, 95 % of all faults
    // isolated; at least 95 % isolated to the right drive; no false alarm in the fault-free
    // samples.
    assert_eq!(missed_jumps, 0);
    // A stuck encoder as soon as its residual has grown beyond rounding and calibration while
    // the drive moves (the early stuck test; it waited for the threshold τ, 15-362 samples with
    // a median of 43): 85 % of all isolated within 20 samples (40 ms), every one flagged within
    // 250 (0.5 s). A drive frozen at its turning point moves away from its reading too slowly to
    // be told apart near the freeze: it is flagged `inconsistent`, and no longer isolated at τ by
    // the rule that took any frozen drive the pose asked to move (it blamed a drive merely held
    // still while another failed: a_drive_held_still_is_not_taken_for_stuck).
    let within = |v: &[u32], n: u32| v.iter().filter(|&&d| d <= n).count();
    assert!(within(&delays_stuck, 20) * 100 >= 85 * flags_stuck.len(), "{delays_stuck:?}");
    assert_eq!(within(&flags_stuck, 250), flags_stuck.len(), "{flags_stuck:?}");
    assert!(detection_rate >= 0.95, "{detection_rate}");
    assert!(isolation_rate >= 0.95, "{isolation_rate}");
    assert_eq!(false_alarm_samples, 0);
    // The three remaining drives keep the pose within 0.3 mm (three drives can be much worse
    // conditioned than four: the singular poses the redundant drive is there to remove; 1.04 mm
    // when a stuck encoder was isolated only at τ, 6.5e-5 m measured since).
    assert!(worst_error < 3e-4, "{worst_error}");
}

/// A slow fault: drive `drive` drifts at `rate` rad/s from sample 200 on (the robot on a circle
/// as in [`trial`]). One parity relation (n = 4) says that the readings disagree once the drift
/// is large enough, but the detection comes late, when no drive's leave-one-out pose stands out:
/// `newton-fdi` then says `inconsistent` (the least-squares pose, flagged) instead of blaming a
/// drive. It used to isolate the drive nearest a prediction that already carried part of the
/// drift, a wrong one in most trials (q4 for a drift of q1, q2 or q3 on the paper's demo),
/// under a status that said the fault was handled. Returns the samples flagged `inconsistent`,
/// the drives isolated, and the worst pose error after the first flag \[m\].
fn drift_trial(robot: &Arc<Robot>, rng: &mut Rng, drive: usize, rate: f64) -> (u32, Vec<usize>, f64) {
    let offset = Pose::new(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06), rng.uniform(-0.3, 0.3));
    let (radius, speed) = (rng.uniform(0.02, 0.06), rng.uniform(1.0, 3.0));
    let pose = |k: usize| circle_motion(robot, radius, speed, k as f64 * TS).0 + offset;
    let mut fdi = detector_at(robot, &pose(0));
    let (mut inconsistent, mut isolated, mut worst, mut flagged) = (0u32, Vec::new(), 0.0f64, false);
    for k in 1..1200 {
        let x = pose(k);
        let mut q: Vec<f64> = inverse_kinematics(robot, &x).unwrap().q1().into_iter().map(quantize).collect();
        if k >= 200 {
            q[drive] = quantize(q[drive] + rate * (k - 200) as f64 * TS);
        }
        let st = fdi.step(&Sample { q: &q, ..Default::default() });
        assert!(st.updated(), "{st:?} at k = {k}");
        match st {
            Status::Inconsistent => inconsistent += 1,
            Status::Isolated { drive: d } if !isolated.contains(&(d - 1)) => isolated.push(d - 1),
            _ => {}
        }
        flagged |= st.flagged();
        if flagged {
            worst = worst.max((fdi.pose().xy() - x.xy()).norm());
        }
    }
    (inconsistent, isolated, worst)
}

#[test]
fn a_slow_drift_is_flagged_but_no_drive_is_blamed_wrongly() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let mut rng = Rng(2027);
    let (mut trials, mut flagged_trials, mut right, mut worst_error) = (0u32, 0u32, 0u32, 0.0f64);
    for drive in 0..4 {
        for rate in [0.01, 0.02, 0.05] {
            for _ in 0..5 {
                let (inconsistent, isolated, err) = drift_trial(&robot, &mut rng, drive, rate);
                trials += 1;
                // never a drive other than the drifting one
                assert!(
                    isolated.iter().all(|&d| d == drive),
                    "drive {drive} at {rate} rad/s: isolated {isolated:?}"
                );
                if inconsistent > 0 || !isolated.is_empty() {
                    flagged_trials += 1;
                    worst_error = worst_error.max(err);
                }
                right += u32::from(isolated == [drive]);
            }
        }
    }
    eprintln!(
        "drift sweep: {trials} trials (4 drives x 3 rates x 5 circles): {flagged_trials} flagged, {right} isolated to the drifting drive, none to another; worst pose error after the flag {worst_error:.2e} m"
    );
    // every drift of 0.01 rad/s and more reaches the threshold within the 2.4 s after it began,
    // and the flagged least-squares pose stays within 5 cm (2.8 cm measured)
    assert_eq!(flagged_trials, trials);
    assert!(worst_error < 5e-2, "{worst_error}");
    // At rest (the end of a path, a dwell) every reading is frozen, and a drift on one drive
    // makes the estimate ask the resting ones to move: no drive may be taken for stuck then.
    for drive in 0..4 {
        for k0 in [0usize, 7, 19] {
            let x = circle_motion(&robot, 0.04, 2.0, k0 as f64 * 0.1).0;
            let mut fdi = detector_at(&robot, &x);
            let q0: Vec<f64> =
                inverse_kinematics(&robot, &x).unwrap().q1().into_iter().map(quantize).collect();
            let mut flagged = 0;
            for k in 1..2000 {
                let mut q = q0.clone();
                if k >= 100 {
                    q[drive] = quantize(q[drive] + 0.01 * (k - 100) as f64 * TS);
                }
                let st = fdi.step(&Sample { q: &q, ..Default::default() });
                assert!(
                    !matches!(st, Status::Isolated { drive: d } if d != drive + 1),
                    "at rest, a drift of q{} blamed on {st} at k = {k}",
                    drive + 1
                );
                flagged += u32::from(st.flagged());
            }
            assert!(flagged > 0, "drive {drive}: the drift was never flagged");
        }
    }
}

#[test]
fn fdi_needs_a_redundant_robot() {
    let r3 = Robot::builtin("paper3").unwrap();
    let err = FaultTolerant::new(r3, FdiOptions::default()).unwrap_err().to_string();
    assert!(err.contains("needs a redundant robot (n > 3), this one has 3 legs"), "{err}");
}

/// An estimate made without an isolated drive is updated but not `ok`: the status column says
/// `isolated:qI`, and every command counts it as flagged (issue 17).
#[test]
fn an_isolated_drive_is_updated_but_not_ok() {
    let s = Status::Isolated { drive: 2 };
    assert!(!s.is_ok() && s.updated() && s.flagged());
    assert_eq!(s.to_string(), "isolated:q2");
    for ok in [Status::Updated, Status::Converged { iterations: 3, residual: 0.0 }] {
        assert!(ok.is_ok() && ok.updated() && !ok.flagged(), "{ok:?}");
    }
    for bad in [Status::Singular, Status::Jump { drive: 1 }, Status::NonFinitePose, Status::NoDesired] {
        assert!(!bad.is_ok() && !bad.updated() && bad.flagged(), "{bad:?}");
    }
}

/// A dead encoder (its reading NaN or infinite from a sample on, e.g. a cut cable) is isolated at
/// once: the estimate follows the other three drives instead of being held where the reading
/// died. When the reading comes back it is readmitted after `recover_samples` clean samples. Two
/// dead drives, or a dead drive beside one already isolated, hold the estimate (`nonfinite`).
#[test]
fn a_dead_encoder_is_isolated_and_readmitted() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let pose = |k: usize| circle_motion(&robot, 0.04, 2.0, k as f64 * TS).0;
    let q_at = |k: usize| -> Vec<f64> {
        inverse_kinematics(&robot, &pose(k)).unwrap().q1().into_iter().map(quantize).collect()
    };
    let options = FdiOptions { counts: COUNTS, ts: TS, recover_samples: 20, ..Default::default() };
    for drive in 0..4 {
        for dead in [f64::NAN, f64::INFINITY] {
            let mut fdi = FaultTolerant::new(robot.clone(), options).unwrap();
            fdi.reset(pose(0), &q_at(0));
            let mut worst: f64 = 0.0;
            for k in 1..400 {
                let mut q = q_at(k);
                let is_dead = (100..250).contains(&k);
                if is_dead {
                    q[drive] = dead;
                }
                let st = fdi.step(&Sample { q: &q, ..Default::default() });
                if is_dead {
                    assert_eq!(st, Status::Isolated { drive: drive + 1 }, "k = {k}, drive {drive}");
                    assert_eq!(fdi.state().isolated, Some(drive));
                    assert!(fdi.state().threshold.is_finite() && fdi.state().residual == f64::INFINITY);
                    worst = worst.max((fdi.pose().xy() - pose(k).xy()).norm());
                } else if !(100..250 + 20).contains(&k) {
                    // before the fault, and from recover_samples after the reading's return
                    assert!(st.is_ok(), "{st:?} at k = {k}, drive {drive}");
                }
            }
            // The estimate moved with the robot: the circle's radius is 40 mm, the error stays
            // at the encoder resolution of three drives.
            assert!(worst < 1e-4, "drive {drive}: {worst}");
            assert!((fdi.pose().xy() - pose(399).xy()).norm() < 1e-4);
        }
    }
    // Two dead drives: held.
    let mut fdi = FaultTolerant::new(robot.clone(), options).unwrap();
    fdi.reset(pose(0), &q_at(0));
    let mut q = q_at(1);
    q[1] = f64::NAN;
    q[3] = f64::NAN;
    let held = fdi.pose();
    assert_eq!(fdi.step(&Sample { q: &q, ..Default::default() }), Status::NonFinite { drive: 2 });
    assert_eq!(fdi.pose(), held);
    // A dead drive beside an isolated one (a jump on q1, then q3 dies): held too.
    let mut fdi = FaultTolerant::new(robot.clone(), options).unwrap();
    fdi.reset(pose(0), &q_at(0));
    for k in 1..10 {
        let mut q = q_at(k);
        q[0] += 0.1;
        assert_eq!(fdi.step(&Sample { q: &q, ..Default::default() }), Status::Isolated { drive: 1 });
    }
    let mut q = q_at(10);
    q[0] += 0.1;
    q[2] = f64::NAN;
    let held = fdi.pose();
    assert_eq!(fdi.step(&Sample { q: &q, ..Default::default() }), Status::NonFinite { drive: 3 });
    assert_eq!(fdi.pose(), held);
}

/// A spike on one drive, then a step on another (issue 33: the first drive stayed isolated, the
/// second fault left three drives without redundancy, 270 samples `singular`, 85.6 mm off at the
/// end): over spike sizes, step sizes, the pairs of drives and the delays between them, the
/// spiked drive is readmitted as the drives agree again, the stepped one isolated, and the
/// estimate stays on the true pose; never `singular`.
#[test]
fn after_a_spike_the_drive_returns_and_a_second_fault_is_isolated() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let options = FdiOptions { counts: 0, ts: 0.002, ..FdiOptions::default() };
    let pose = |k: usize| Pose::new(0.5 + 0.05 * (0.01 * k as f64).sin(), 0.5, 0.0);
    let mut cases = 0;
    for spike in [0.02, 0.05, 0.3] {
        for step in [0.05, 0.3] {
            for delay in [5, 30, 80] {
                for a in 0..4 {
                    for b in (0..4).filter(|&b| b != a) {
                        let mut fdi = FaultTolerant::new(robot.clone(), options).unwrap();
                        let q0 = inverse_kinematics(&robot, &pose(0)).unwrap().q1();
                        fdi.reset(pose(0), &q0);
                        let at = 100;
                        let mut last = Status::Updated;
                        for k in 1..400 {
                            let mut q = inverse_kinematics(&robot, &pose(k)).unwrap().q1();
                            if k == at {
                                q[a] += spike;
                            }
                            if k >= at + delay {
                                q[b] += step;
                            }
                            last = fdi.step(&Sample { q: &q, ..Sample::default() });
                            let what = format!(
                                "spike {spike} on q{}, step {step} on q{} {delay} later, k = {k}",
                                a + 1,
                                b + 1
                            );
                            assert_ne!(last, Status::Singular, "{what}");
                            let e = fdi.pose() - pose(k);
                            assert!(
                                e.xy().norm() < 1e-9 && e.z.abs() < 1e-9,
                                "{what}: off by {e:?} ({last:?})"
                            );
                            if k >= at + delay {
                                assert_eq!(last, Status::Isolated { drive: b + 1 }, "{what}");
                            }
                        }
                        assert_eq!(last, Status::Isolated { drive: b + 1 });
                        cases += 1;
                    }
                }
            }
        }
    }
    assert_eq!(cases, 3 * 2 * 3 * 12);
}

/// No false alarm from a miscalibrated robot: the plant is examples/miscalibrated.toml (arms and
/// joints up to 0.4 mm off the drawing, encoder offsets up to 1 mrad), the detector the nominal
/// `paper` robot with its 0.5 mm tolerance, 16-bit encoders. Circles fast and slow about offset
/// centres turn every drive round at some point, where its reading stays the same for many
/// samples while the others move: the early stuck test (a frozen reading whose residual grew
/// beyond rounding and calibration) must not take such a drive for stuck.
#[test]
fn a_miscalibrated_robot_raises_no_alarm() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let plant =
        Robot::from_toml_str(&std::fs::read_to_string(root.join("examples/miscalibrated.toml")).unwrap())
            .unwrap();
    let model = Arc::new(Robot::builtin("paper").unwrap());
    let mut rng = Rng(2028);
    let (mut samples, mut frozen_while_moving) = (0u32, 0u32);
    for _ in 0..24 {
        let offset = Pose::new(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06), rng.uniform(-0.3, 0.3));
        let (radius, rate) = (rng.uniform(0.01, 0.06), rng.uniform(0.2, 3.0));
        let pose = |k: usize| circle_motion(&model, radius, rate, k as f64 * TS).0 + offset;
        let read = |x: &Pose| -> Vec<f64> {
            let q = inverse_kinematics(&plant, x).unwrap().q1();
            q.iter().zip(plant.legs()).map(|(q, l)| quantize(q + l.encoder_offset)).collect()
        };
        let mut fdi = FaultTolerant::new(
            model.clone(),
            FdiOptions { counts: COUNTS, calibration_tolerance: 5e-4, ts: TS, ..Default::default() },
        )
        .unwrap();
        fdi.reset(pose(0), &read(&pose(0)));
        let mut last = read(&pose(0));
        let mut same = [0u32; 4];
        for k in 1..1500 {
            let q = read(&pose(k));
            for i in 0..4 {
                same[i] = if q[i] == last[i] { same[i] + 1 } else { 0 };
            }
            // a drive at rest for 5 samples and more while two others move
            frozen_while_moving +=
                u32::from((0..4).any(|i| same[i] >= 5 && same.iter().filter(|&&s| s == 0).count() >= 2));
            last.clone_from(&q);
            let st = fdi.step(&Sample { q: &q, ..Default::default() });
            assert!(!st.flagged(), "{st} at k = {k}, circle r = {radius}, rate {rate}: {:?}", fdi.state());
            samples += 1;
        }
    }
    eprintln!(
        "miscalibrated plant: {samples} samples, none flagged; {frozen_while_moving} with a drive at rest while others move"
    );
    // the test met what it guards against
    assert!(frozen_while_moving > 500, "{frozen_while_moving}");
}

/// A plant within the tolerance: every base and platform joint displaced by up to `delta` (in
/// norm), each arm by up to ±`delta`, encoder offsets up to ±`offset`.
fn plant_within(model: &Robot, rng: &mut Rng, delta: f64, offset: f64) -> Robot {
    let legs = model
        .legs()
        .iter()
        .map(|l| {
            let mut l = *l;
            for p in [&mut l.base, &mut l.platform] {
                let (r, a) = (rng.uniform(0.0, delta), rng.uniform(0.0, std::f64::consts::TAU));
                *p += parakin::nalgebra::Vector2::new(r * a.cos(), r * a.sin());
            }
            l.proximal += rng.uniform(-delta, delta);
            l.distal += rng.uniform(-delta, delta);
            l.encoder_offset = rng.uniform(-offset, offset);
            l
        })
        .collect();
    Robot::new("within tolerance", model.gravity(), legs, *model.platform(), model.home()).unwrap()
}

/// The pose keeping `plant`'s drive `i` at its angle at `start`, with x and psi as given (y
/// solved by Newton on that drive's angle).
fn keep_still(plant: &Robot, i: usize, start: &Pose, x: f64, psi: f64) -> Option<Pose> {
    let qi = |p: &Pose| inverse_kinematics(plant, p).ok().map(|ik| ik.q1()[i]);
    let q0 = qi(start)?;
    let mut p = Pose::new(x, start.y, psi);
    for _ in 0..40 {
        let f = qi(&p)? - q0;
        let mut h = p;
        h.y += 1e-7;
        p.y -= f / ((qi(&h)? - qi(&p)?) / 1e-7);
    }
    (qi(&p)? - q0).abs().lt(&1e-12).then_some(p)
}

/// A drive held still while the platform moves and turns (paths along the plant's level set of
/// that drive, after a lead-in on which it comes to rest, the velocity continuous), on robots
/// with every joint up to 0.5 mm off its drawing (in norm), every arm up to ±0.5 mm and encoder
/// offsets up to ±1 mrad, against the detector's 0.5 mm tolerance: no flag below τ. (The stuck
/// test's bound on the residual's growth is first order in the motion since the freeze: a drive
/// held over centimetres of motion and a third of a radian of turn raised `inconsistent` at a
/// residual of a third of τ, found by a second reader; it judges only near the freeze now, and
/// allows the residual's own drift for 40 samples at most: a slow motion's residual bends.) A
/// plant whose healthy residual exceeds τ itself (the threshold does not count encoder offsets)
/// is flagged by the threshold, and left out: 11 of 1218 at 400 trials a robot. And a fault on another
/// drive while one is held still is never blamed on the one held (it was, in 59 of 248 cases,
/// by the stuck rule at τ).
#[test]
fn a_drive_held_still_is_not_taken_for_stuck() {
    let trials: usize = std::env::var("PARAKIN_FDI_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(25);
    let mut rng = Rng(2029);
    let (mut runs, mut faults, mut beyond) = (0u32, 0u32, 0u32);
    for name in ["paper", "ring4", "ring5"] {
        let model = Arc::new(Robot::builtin(name).unwrap());
        let n = model.n_legs();
        for trial in 0..trials * 2 {
            let plant = plant_within(&model, &mut rng, 5e-4, 1e-3);
            let i = (rng.next_u64() % n as u64) as usize;
            let start = Pose::new(
                0.5 + rng.uniform(-0.07, 0.07),
                0.5 + rng.uniform(-0.07, 0.07),
                rng.uniform(-0.4, 0.4),
            );
            let (vx, wpsi) = (rng.uniform(-0.1, 0.1), rng.uniform(-0.5, 0.5));
            // half the trials: a fault on another drive j from a random sample on (a drift or a
            // step below the threshold's size)
            let j = (i + 1 + (rng.next_u64() % (n as u64 - 1)) as usize) % n;
            let (from, size, step) = (
                60 + (rng.next_u64() % 200) as usize,
                rng.uniform(5e-4, 2e-2),
                rng.next_u64().is_multiple_of(2),
            );
            let lead = 60;
            // a motion of continuous velocity, as a robot's is: the level set's, with an offset
            // in y of c t² before t = 0 (3 mm at the start) along which drive i comes to rest
            let c = 3e-3 / (lead as f64 * TS).powi(2);
            let path: Option<Vec<Pose>> = (0..lead + 500)
                .map(|k| {
                    let t = (k as f64 - lead as f64) * TS;
                    let on = keep_still(&plant, i, &start, start.x + vx * t, start.z + wpsi * t)?;
                    Some(if t < 0.0 { on + Pose::new(0.0, c * t * t, 0.0) } else { on })
                })
                .collect();
            let Some(path) = path else { continue };
            // well inside the workspace: J1 well conditioned, no leg near its own singularity
            if path.iter().any(|p| {
                parakin::kinematics::conditioning(&model, p)
                    .map_or(true, |c| c.condition_number > 30.0 || c.leg_sine.iter().any(|s| *s < 0.15))
                    || inverse_kinematics(&plant, p).is_err()
            }) {
                continue;
            }
            let read = |x: &Pose| -> Vec<f64> {
                let q = inverse_kinematics(&plant, x).unwrap().q1();
                q.iter().zip(plant.legs()).map(|(q, l)| quantize(q + l.encoder_offset)).collect()
            };
            // the run, healthy or with the fault on j: every flag (sample, status, residual, τ)
            let run = |fault: bool| {
                let mut fdi = FaultTolerant::new(
                    model.clone(),
                    FdiOptions { counts: COUNTS, calibration_tolerance: 5e-4, ts: TS, ..Default::default() },
                )
                .unwrap();
                fdi.reset(path[0], &read(&path[0]));
                let mut flags = Vec::new();
                for (k, x) in path.iter().enumerate().skip(1) {
                    let mut q = read(x);
                    if fault && k >= from {
                        q[j] += if step { size } else { size * (k - from) as f64 * TS };
                    }
                    let st = fdi.step(&Sample { q: &q, ..Default::default() });
                    if st.flagged() {
                        flags.push((k, st, fdi.state()));
                    }
                }
                flags
            };
            let healthy = run(false);
            // healthy: no flag below τ (the stuck test's); a plant whose residual exceeds τ
            // (ring5 at the tolerance's corners: the threshold's own bound) is no case for it
            if let Some((k, st, s)) = healthy.first() {
                assert!(
                    s.residual > s.threshold,
                    "{name}: a healthy robot flagged below τ at k = {k}: {st}, {s:?}"
                );
                beyond += 1;
                continue;
            }
            if trial % 2 == 1 {
                for (k, st, s) in run(true) {
                    assert!(k >= from, "{name}: flagged before the fault at k = {k}: {st}, {s:?}");
                    assert!(
                        !matches!(st, Status::Isolated { drive } if drive == i + 1),
                        "{name}: drive {} held still taken for faulty at k = {k} ({st}, {s:?}); the fault was on drive {}",
                        i + 1,
                        j + 1
                    );
                }
                faults += 1;
            }
            runs += 1;
        }
    }
    eprintln!(
        "drives held still: {runs} runs on paper, ring4 and ring5 ({faults} with a fault on another drive); {beyond} plants beyond τ left out"
    );
    assert!(runs >= 3 * trials as u32 / 2, "{runs} runs");
}
