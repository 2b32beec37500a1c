//! Self-calibration from the redundant drive (`parakin::calibration`): synthetic truth, honest
//! standard deviations, held-out poses, the gauge, poor excitation and the round trip.

use parakin::calibration::{
    self, Gauge, Identification, Options, PER_LEG, excitation, geometry, identification_jacobian, identify,
    leg_reading, parameter_name, with_geometry,
};
use parakin::direct::{Newton, NewtonOptions};
use parakin::kinematics::inverse_kinematics_into;
use parakin::{CalibrationError, Error, Pose, Real, Robot};

/// 2^16-count encoders: one count.
const COUNT: Real = std::f64::consts::TAU / 65536.0;

/// A small deterministic generator (xorshift), uniform in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> Real {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as Real / (1u64 << 52) as Real - 1.0
    }
}

/// An exciting motion: a Lissajous figure over the paper robot's workspace, the platform turning
/// through ±`turn` rad, `samples` poses; `phase` shifts it.
fn lissajous(samples: usize, size: Real, turn: Real, phase: Real) -> Vec<Pose> {
    (0..samples)
        .map(|i| {
            let s = std::f64::consts::TAU * (i as Real / samples as Real) + phase;
            Pose::new(
                0.5 + size * (3.0 * s).sin(),
                0.5 + size * (2.0 * s + 0.4).sin(),
                turn * (5.0 * s).sin(),
            )
        })
        .collect()
}

/// The quantised encoder readings of `robot` along `poses` (N x n).
fn readings(robot: &Robot, poses: &[Pose], quantise: bool) -> Vec<Real> {
    let n = robot.n_legs();
    let mut out = vec![0.0; poses.len() * n];
    for (x, m) in poses.iter().zip(out.chunks_exact_mut(n)) {
        inverse_kinematics_into(robot, x, m).expect("the motion stays in reach");
        robot.to_readings(m);
        if quantise {
            m.iter_mut().for_each(|v| *v = (*v / COUNT).round() * COUNT);
        }
    }
    out
}

/// The paper robot perturbed in the gauge by about 1 mm per length and 2 mrad per offset.
fn perturbed(seed: u64) -> (Robot, Vec<Real>) {
    let nominal = Robot::builtin("paper").unwrap();
    let gauge = Gauge::of(&nominal).unwrap();
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut theta = geometry(&nominal);
    for f in &gauge.free {
        let size = if f.key == "encoder_offset" { 2e-3 } else { 1e-3 };
        let value = size * rng.next();
        // a free point of leg 2 moves along its fixed direction: both of its components
        if f.leg == 2 && (f.key == "base" || f.key == "platform") {
            let i = PER_LEG + if f.key == "base" { 0 } else { 2 };
            let d = nominal.legs()[1].base - nominal.legs()[0].base;
            let d = if f.key == "base" { d } else { nominal.legs()[1].platform - nominal.legs()[0].platform };
            let d = d / d.norm();
            theta[i] += value * d.x;
            theta[i + 1] += value * d.y;
        } else {
            let i = (f.leg - 1) * PER_LEG
                + ["base", "platform", "proximal", "distal", "encoder_offset"]
                    .iter()
                    .position(|k| *k == f.key)
                    .map(|k| [0, 2, 4, 5, 6][k])
                    .unwrap()
                + usize::from(f.component == Some("y"));
            theta[i] += value;
        }
    }
    (with_geometry(&nominal, "truth", &theta).unwrap(), theta)
}

/// The motion the tests identify from: ±0.2 m about the centre, the platform turning ±0.5 rad
/// (the paper robot's J1 stays well conditioned, at most 5.4).
fn exciting(samples: usize, phase: Real) -> Vec<Pose> {
    lissajous(samples, 0.2, 0.5, phase)
}

fn paper() -> Robot {
    Robot::builtin("paper").unwrap()
}

/// θ's entry that a reported parameter names.
fn theta_index(name: &str) -> usize {
    (0..PER_LEG * 4).find(|&i| parameter_name(i) == name).expect("a parameter's name")
}

#[test]
fn reading_derivatives_match_central_differences() {
    let robot = paper();
    let mut rng = Rng(7);
    let h = 1e-6;
    for _ in 0..50 {
        let x = Pose::new(0.5 + 0.2 * rng.next(), 0.5 + 0.2 * rng.next(), 0.8 * rng.next());
        for (j, leg) in robot.legs().iter().enumerate() {
            let r = leg_reading(leg, j, &x).unwrap();
            for c in 0..3 {
                let mut dx = Pose::zeros();
                dx[c] = h;
                let fd = (leg_reading(leg, j, &(x + dx)).unwrap().reading
                    - leg_reading(leg, j, &(x - dx)).unwrap().reading)
                    / (2.0 * h);
                assert!(
                    (fd - r.d_pose[c]).abs() < 1e-7 * (1.0 + fd.abs()),
                    "leg {j} pose {c}: {fd} vs {}",
                    r.d_pose[c]
                );
            }
            for t in 0..PER_LEG {
                let moved = |d: Real| {
                    let mut l = *leg;
                    match t {
                        0 => l.base.x += d,
                        1 => l.base.y += d,
                        2 => l.platform.x += d,
                        3 => l.platform.y += d,
                        4 => l.proximal += d,
                        5 => l.distal += d,
                        _ => l.encoder_offset += d,
                    }
                    leg_reading(&l, j, &x).unwrap().reading
                };
                let fd = (moved(h) - moved(-h)) / (2.0 * h);
                assert!(
                    (fd - r.d_geometry[t]).abs() < 1e-7 * (1.0 + fd.abs()),
                    "leg {j} parameter {t}: {fd} vs {}",
                    r.d_geometry[t]
                );
            }
        }
    }
}

/// The numerical rank deficiency of `m`: singular values below 1e-9 of the largest.
fn null_dimension(m: &parakin::nalgebra::DMatrix<Real>) -> usize {
    let sv = m.clone().svd(false, false).singular_values;
    let max = sv.max();
    let full = m.ncols().min(m.nrows());
    full - sv.iter().filter(|s| **s > 1e-9 * max).count() + m.ncols().saturating_sub(m.nrows())
}

#[test]
fn the_gauge_removes_exactly_the_seven_invisible_motions() {
    for robot in [paper(), with_geometry(&paper(), "perturbed", &geometry(&perturbed(3).0)).unwrap()] {
        let poses = exciting(60, 0.1);
        let free = identification_jacobian(&robot, &poses, false).unwrap();
        assert_eq!(free.ncols(), 3 * 60 + 28);
        assert_eq!(
            null_dimension(&free),
            7,
            "{}: the base frame (3), the platform frame (3), the scale (1)",
            robot.name()
        );
        let fixed = identification_jacobian(&robot, &poses, true).unwrap();
        assert_eq!(fixed.ncols(), 3 * 60 + 21);
        assert_eq!(null_dimension(&fixed), 0, "{}: nothing invisible is left", robot.name());
    }
    // the seven motions themselves: a translation of everything, for one, leaves every reading
    let robot = paper();
    let poses = exciting(20, 0.0);
    let jac = identification_jacobian(&robot, &poses, false).unwrap();
    let mut v = parakin::nalgebra::DVector::zeros(jac.ncols());
    for i in 0..poses.len() {
        v[3 * i] = 1.0;
    }
    for j in 0..4 {
        v[3 * poses.len() + PER_LEG * j] = 1.0;
    }
    assert!((&jac * &v).amax() < 1e-12);
    // and the gauge's names are those the report lists as fixed
    let gauge = Gauge::of(&robot).unwrap();
    assert_eq!(
        gauge.fixed,
        [
            "leg1.base.x",
            "leg1.base.y",
            "leg1.platform.x",
            "leg1.platform.y",
            "leg1.proximal",
            "leg2.base.y",
            "leg2.platform.y"
        ]
    );
    assert_eq!(gauge.free.len(), 21);
    assert!(
        gauge.free.iter().any(|f| f.name == "leg2.base.x")
            && gauge.free.iter().any(|f| f.name == "leg2.platform.x")
    );
}

fn calibrated(truth: &Robot, samples: usize, phase: Real) -> Identification {
    let m = readings(truth, &exciting(samples, phase), true);
    identify(&paper(), &m, &[], &Options::default()).expect("an exciting motion calibrates")
}

#[test]
fn a_perturbed_robot_is_identified_within_three_standard_deviations() {
    let (truth, theta) = perturbed(1);
    let id = calibrated(&truth, 20_000, 0.0);
    let r = &id.report;
    // the fit explains the readings down to the encoders' quantisation, count / sqrt(12)
    let quantisation = COUNT / 12f64.sqrt();
    assert!(r.residual_rms_before > 20.0 * quantisation, "{r:?}");
    assert!(
        (r.residual_rms_after / quantisation - 1.0).abs() < 0.2,
        "{} vs {quantisation}",
        r.residual_rms_after
    );
    assert_eq!(r.parameters.len(), 21);
    for p in &r.parameters {
        let truth = theta[theta_index(&p.name)];
        assert!(p.std > 0.0 && p.std < 2e-4, "{}: std {}", p.name, p.std);
        assert!(
            (p.value - truth).abs() <= 3.0 * p.std,
            "{}: {} vs truth {truth}, std {}",
            p.name,
            p.value,
            p.std
        );
    }
    // the fixed parameters are where the nominal robot has them
    let nominal = geometry(&paper());
    for name in &r.fixed {
        assert_eq!(geometry(&id.robot)[theta_index(name)], nominal[theta_index(name)], "{name}");
    }
    assert!(r.condition.number > 1.0 && r.condition.number < 1e4, "{}", r.condition.number);
    assert_eq!(r.condition.weak.len(), 3);
}

#[test]
fn the_reported_standard_deviations_are_honest() {
    // a seeded Monte Carlo: the same truth, the motion sampled from 24 different starting
    // points, so that each run's quantisation errors differ
    let (truth, theta) = perturbed(2);
    let samples = 4000;
    let mut rng = Rng(11);
    let runs: Vec<Identification> = (0..24)
        .map(|_| calibrated(&truth, samples, (rng.next() + 1.0) * std::f64::consts::PI / samples as Real))
        .collect();
    for (k, p) in runs[0].report.parameters.iter().enumerate() {
        let truth = theta[theta_index(&p.name)];
        let errors: Vec<Real> = runs.iter().map(|r| r.report.parameters[k].value - truth).collect();
        let spread = (errors.iter().map(|e| e * e).sum::<Real>() / errors.len() as Real).sqrt();
        let reported = runs.iter().map(|r| r.report.parameters[k].std).sum::<Real>() / runs.len() as Real;
        let ratio = spread / reported;
        assert!((0.5..=2.0).contains(&ratio), "{}: spread {spread:.3e}, reported {reported:.3e}", p.name);
    }
}

/// Newton's direct kinematics of `robot` on readings, warm-started along the motion.
fn newton_poses(robot: &Robot, m: &[Real]) -> Vec<Pose> {
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let mut start = robot.home();
    m.chunks_exact(4)
        .map(|m| {
            let mut q = m.to_vec();
            robot.from_readings(&mut q);
            // (quantised readings are inconsistent at the 1e-8 m level: Newton converges all the
            // same, its rounding-level rises of |f|^2 no longer refused)
            let report = newton.solve(&q, &start);
            assert!(report.status.is_ok(), "{:?}", report.status);
            start = newton.pose();
            start
        })
        .collect()
}

#[test]
fn the_calibrated_robot_recovers_held_out_poses_ten_times_better() {
    let (truth, _) = perturbed(4);
    let id = calibrated(&truth, 20_000, 0.0);
    // a motion the calibration never saw: a circle turning the other way
    let held_out: Vec<Pose> = (0..500)
        .map(|i| {
            let s = std::f64::consts::TAU * i as Real / 500.0;
            Pose::new(0.5 + 0.12 * s.cos(), 0.5 - 0.12 * s.sin(), -0.4 * (2.0 * s).sin())
        })
        .collect();
    let m = readings(&truth, &held_out, true);
    let error = |robot: &Robot| {
        newton_poses(robot, &m)
            .iter()
            .zip(&held_out)
            .map(|(a, b)| (a.xy() - b.xy()).norm().max(0.1 * parakin::wrap_angle(a.z - b.z).abs()))
            .fold(0.0, Real::max)
    };
    let (before, after) = (error(&paper()), error(&id.robot));
    assert!(after * 10.0 < before, "worst error {before:.3e} with the nominal robot, {after:.3e} calibrated");
}

#[test]
fn the_nominal_robot_calibrates_to_itself() {
    let nominal = paper();
    let id = calibrated(&nominal, 20_000, 0.0);
    for p in &id.report.parameters {
        assert!((p.value - p.nominal).abs() <= 3.0 * p.std, "{}: {} vs {}", p.name, p.value, p.nominal);
        assert!((p.value - p.nominal).abs() < 1e-4, "{}", p.name);
    }
    assert!(id.report.residual_rms_before < 1.1 * COUNT / 12f64.sqrt());
    assert!(id.report.warnings.is_empty(), "{:?}", id.report.warnings);
}

#[test]
fn a_motion_that_cannot_identify_the_geometry_is_refused_by_name() {
    let (truth, _) = perturbed(5);
    let nominal = paper();
    // no rotation: a leg's base and platform points move together unseen
    let m = readings(&truth, &lissajous(4000, 0.2, 0.0, 0.0), true);
    let e = identify(&nominal, &m, &[], &Options::default()).unwrap_err();
    let text = e.to_string();
    // (numerically it is not quite exact: the poses fitted with the nominal geometry turn by
    // fractions of a milliradian, so the refusal may come from the weak excitation instead)
    assert!(
        matches!(
            e,
            Error::Calibration(
                CalibrationError::NotIdentifiable { .. } | CalibrationError::WeaklyExcited { .. }
            )
        ),
        "{text}"
    );
    assert!(
        text.starts_with("the motion ") && text.contains(".base.") && text.contains(".platform."),
        "{text}"
    );
    assert!(text.contains("turns the platform"), "{text}");
    // a motion of a few millimetres and milliradians
    let m = readings(&truth, &lissajous(4000, 0.003, 0.003, 0.0), true);
    let e = identify(&nominal, &m, &[], &Options::default()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Calibration(
                CalibrationError::NotIdentifiable { .. }
                    | CalibrationError::Imprecise { .. }
                    | CalibrationError::WeaklyExcited { .. }
            )
        ),
        "{e}"
    );
    assert!(e.to_string().contains("leg"), "{e}");
    // noise-free readings along a motion that barely excites the geometry: refused all the same
    let m = readings(&truth, &lissajous(4000, 0.1, 0.05, 0.0), false);
    let e = identify(&nominal, &m, &[], &Options::default()).unwrap_err();
    assert!(matches!(e, Error::Calibration(CalibrationError::WeaklyExcited { .. })), "{e}");
    // too few samples, and a robot without a redundant drive
    let e = identify(&nominal, &m[..4 * 100], &[], &Options::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "100 samples give 100 redundant equations for 21 unknown parameters: log at least 210 samples"
    );
    let three = Robot::builtin("paper3").unwrap();
    let e = identify(&three, &[0.0; 300], &[], &Options::default()).unwrap_err();
    assert!(e.to_string().contains("needs a redundant robot"), "{e}");
    let mut bad = readings(&truth, &exciting(400, 0.0), true);
    bad[4 * 17 + 2] = Real::NAN;
    let e = identify(&nominal, &bad, &[], &Options::default()).unwrap_err();
    // samples count from 0 in messages, as the readings' index (Python's rows and plan's samples
    // alike)
    assert_eq!(e.to_string(), "sample 17: drive 3's reading is not finite (NaN)");
    // typed: the sample, the drive and the value, not a sentence
    assert!(
        matches!(
            &e,
            parakin::Error::Calibration(parakin::CalibrationError::Sample {
                sample: 17,
                why: parakin::SampleFault::NonFiniteReading { drive: 3, value },
            }) if value.is_nan()
        ),
        "{e:?}"
    );
}

#[test]
fn encoder_offsets_survive_the_robot_file() {
    let (truth, _) = perturbed(6);
    let text = truth.to_toml();
    assert!(text.contains("encoder_offset"));
    assert_eq!(Robot::from_toml_str(&text).unwrap(), truth);
    // without offsets the file is as before
    assert!(!paper().to_toml().contains("encoder_offset"));
    let mut q = vec![0.1, 0.2, 0.3, 0.4];
    truth.to_readings(&mut q);
    truth.from_readings(&mut q);
    assert!((q[3] - 0.4).abs() < 1e-15);
    // the excitation's standard deviations fall as 1 / sqrt(samples); its condition stays
    let (a, b) = (
        excitation(&paper(), &exciting(2000, 0.0)).unwrap(),
        excitation(&paper(), &exciting(8000, 0.0)).unwrap(),
    );
    assert!((a.worst_std_per_noise / b.worst_std_per_noise / 2.0 - 1.0).abs() < 0.02, "{a:?} {b:?}");
    assert!((a.condition / b.condition - 1.0).abs() < 0.02);
}

#[test]
fn the_suggested_motion_excites_every_parameter_within_the_limits() {
    let robot = paper();
    let s = calibration::suggest(&robot, 20.0).unwrap().expect("the paper robot has a suggestion");
    assert!(s.max_pose_condition <= 20.0);
    for x in &s.poses {
        assert!(parakin::kinematics::condition_number(&robot, x).unwrap() <= 20.0);
    }
    // better conditioned than the tests' Lissajous figure, and it calibrates a perturbed robot
    let lissajous = excitation(&robot, &exciting(4000, 0.0)).unwrap();
    assert!(
        s.excitation.condition < lissajous.condition,
        "{} vs {}",
        s.excitation.condition,
        lissajous.condition
    );
    let (truth, theta) = perturbed(8);
    let m = readings(&truth, &s.poses, true);
    let id = identify(&robot, &m, &[], &Options::default()).unwrap();
    for p in &id.report.parameters {
        assert!((p.value - theta[theta_index(&p.name)]).abs() <= 3.0 * p.std, "{}", p.name);
    }
    assert!(calibration::suggest(&Robot::builtin("paper3").unwrap(), 20.0).is_err());
}

#[test]
fn a_robot_in_another_gauge_reads_the_same_and_calibrates_to_its_gauge_image() {
    // a truth perturbed in every parameter, the gauge ones too
    let nominal = paper();
    let mut theta = geometry(&nominal);
    let mut rng = Rng(21);
    for v in theta.iter_mut() {
        *v += 1e-3 * rng.next();
    }
    let truth = with_geometry(&nominal, "truth", &theta).unwrap();
    let frame = calibration::GaugeFrame::of(&nominal, &truth);
    let image = frame.robot(&truth).unwrap();
    // the image has the nominal gauge values and reads exactly as the truth does
    let (g, n) = (geometry(&image), geometry(&nominal));
    for name in Gauge::of(&nominal).unwrap().fixed {
        let i = theta_index(&name);
        assert!((g[i] - n[i]).abs() < 1e-15, "{name}: {} vs {}", g[i], n[i]);
    }
    let poses = exciting(200, 0.0);
    let a = readings(&truth, &poses, false);
    let mapped: Vec<Pose> = poses.iter().map(|x| frame.pose(x)).collect();
    let b = readings(&image, &mapped, false);
    for (u, v) in a.iter().zip(&b) {
        assert!(parakin::wrap_angle(u - v).abs() < 1e-13, "{u} vs {v}");
    }
    // and the calibration from the truth's readings finds the image
    let m = readings(&truth, &exciting(20_000, 0.0), true);
    let id = identify(&nominal, &m, &[], &Options::default()).unwrap();
    for p in &id.report.parameters {
        let want = g[theta_index(&p.name)];
        assert!((p.value - want).abs() <= 3.0 * p.std, "{}: {} vs {want} (std {})", p.name, p.value, p.std);
    }
}

#[test]
fn pooled_recordings_each_start_from_home() {
    // two recordings: the exciting motion, then a circle far from where it ended; each one's
    // first pose is found from home, not predicted on from the other's last steps
    let (truth, theta) = perturbed(9);
    let circle: Vec<Pose> = (0..3000)
        .map(|i| {
            let s = std::f64::consts::TAU * i as Real / 3000.0;
            Pose::new(0.62 + 0.08 * s.cos(), 0.41 + 0.08 * s.sin(), 0.3 * s.sin())
        })
        .collect();
    let mut m = readings(&truth, &exciting(12_000, 0.0), true);
    m.extend(readings(&truth, &circle, true));
    let id = identify(&paper(), &m, &[0, 12_000], &Options::default()).unwrap();
    assert_eq!(id.report.samples, 15_000);
    assert!((id.poses[12_000].xy() - circle[0].xy()).norm() < 1e-4, "{:?}", id.poses[12_000]);
    for p in &id.report.parameters {
        assert!((p.value - theta[theta_index(&p.name)]).abs() <= 3.0 * p.std, "{}", p.name);
    }
    assert!(id.report.warnings.is_empty(), "{:?}", id.report.warnings);
}

#[test]
fn a_nominal_robot_too_far_from_the_real_one_is_said_to_be() {
    // the fit converges from several millimetres off (a robust first stage keeps the samples whose
    // nominal poses are far off from leading it astray); from 2 cm it stops in another minimum,
    // and the message says so rather than blaming the motion
    let nominal = paper();
    let s = calibration::suggest(&nominal, 20.0).unwrap().unwrap();
    let fit = |k: usize, size: Real| {
        let mut theta = geometry(&nominal);
        theta[k] += size;
        let truth = with_geometry(&nominal, "t", &theta).unwrap();
        identify(&nominal, &readings(&truth, &s.poses, false), &[], &Options::default())
    };
    for (k, size) in
        [(2 * PER_LEG, 8e-3), (3 * PER_LEG + 5, 3e-3), (PER_LEG + 6, 5e-3), (3 * PER_LEG + 4, 5e-3)]
    {
        let id = fit(k, size).unwrap_or_else(|e| panic!("{} + {size}: {e}", parameter_name(k)));
        assert!(id.report.residual_rms_after < 1e-12, "{}", parameter_name(k));
    }
    let e = fit(2 * PER_LEG, 2e-2).unwrap_err();
    assert!(matches!(e, Error::Calibration(CalibrationError::PoorFit { .. })), "{e}");
    assert!(e.to_string().contains("too far from the nominal one"), "{e}");
}
