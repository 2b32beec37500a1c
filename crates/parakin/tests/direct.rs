//! Direct kinematics: Newton's method (eqs. 17–21), the feedforward (eq. 26) and feedback (eq. 35)
//! estimators, checked by round trips, against independent solvers, finite differences and the
//! predicted discrete error dynamics (issue 3).

mod common;

use common::{Rng, circle, random_pose};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned, Vector3};
use parakin::direct::*;
use parakin::kinematics::{inverse_kinematics, jacobian, loop_closure, phi_z};
use parakin::wrap_angle;
use parakin::{DirectError, InputError};
use parakin::{Error, Pose, Robot};

fn robots() -> [Robot; 2] {
    [Robot::builtin("paper").unwrap(), Robot::builtin("paper3").unwrap()]
}

#[test]
fn newton_recovers_ik_poses_from_home() {
    for robot in robots() {
        let mut rng = Rng(3);
        let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
        let mut reduced = NewtonReduced::new(robot.clone(), NewtonOptions::default());
        let mut worst: f64 = 0.0;
        let mut max_iter = 0;
        for _ in 0..3000 {
            let x = random_pose(&robot, &mut rng, 0.12, 1e3);
            let ik = inverse_kinematics(&robot, &x).unwrap();
            let q = ik.q1();
            let r = newton.solve(&q, &robot.home());
            assert!(matches!(r.status, Status::Converged { .. }), "{:?} at {x:?}", r);
            let err = (newton.pose() - x).norm();
            worst = worst.max(err);
            max_iter = max_iter.max(r.iterations);
            assert!(err < 1e-12, "{}: error {err} at {x:?}", robot.name());
            for (a, b) in newton.q2().iter().zip(ik.q2()) {
                assert!(wrap_angle(a - b).abs() < 1e-11);
            }
            let r = reduced.solve(&q, &robot.home());
            assert!(r.status.is_ok(), "{r:?}");
            assert!((reduced.pose() - x).norm() < 1e-12);
        }
        eprintln!("{}: worst error {worst:e}, most iterations {max_iter}", robot.name());
    }
}

#[test]
fn one_newton_step_is_the_dense_least_squares_step() {
    // eq. (18) solved by the arrow-structure elimination equals a dense SVD least-squares solve.
    let robot = Robot::builtin("paper").unwrap();
    let mut rng = Rng(5);
    for _ in 0..50 {
        let x = random_pose(&robot, &mut rng, 0.1, 1e3);
        let mut q = inverse_kinematics(&robot, &x).unwrap().q1();
        for v in &mut q {
            *v += 1e-3 * rng.normal();
        }
        let ik0 = inverse_kinematics(&robot, &robot.home()).unwrap();
        let mut z0 = vec![0.5, 0.5, 0.0];
        z0.extend(ik0.q2());
        let f = loop_closure(&robot, &z0, &q).unwrap();
        let dz = phi_z(&robot, &z0).unwrap().svd(true, true).solve(&(-f), 1e-14).unwrap();
        let mut newton = Newton::new(robot.clone(), NewtonOptions { epsilon: 1e9, max_iterations: 1 });
        let r = newton.solve_z(&q, &z0);
        assert_eq!(r.iterations, 1);
        let z1: Vec<f64> = [newton.pose().as_slice(), newton.q2()].concat();
        for k in 0..7 {
            // (the passive angles are stored unwrapped: compare modulo 2 pi)
            assert!(wrap_angle(z1[k] - z0[k] - dz[k]).abs() < 1e-12, "component {k}");
        }
    }
}

/// The paper's least-squares problem, min over Z of |f(Z, q1)|^2, for an independent solver.
struct Closure<'a> {
    robot: &'a Robot,
    q: Vec<f64>,
    z: DVector<f64>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Closure<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;
    fn set_params(&mut self, z: &DVector<f64>) {
        self.z.copy_from(z);
    }
    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        loop_closure(self.robot, self.z.as_slice(), &self.q).ok()
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        phi_z(self.robot, self.z.as_slice()).ok()
    }
}

/// An independent least-squares solve: Levenberg–Marquardt (the `levenberg-marquardt` crate) on
/// the full Z, started at the inverse kinematics of `x`. Returns Z and the solver's report.
fn lm_from(
    robot: &Robot,
    q: &[f64],
    x: &Pose,
) -> (DVector<f64>, levenberg_marquardt::MinimizationReport<f64>) {
    let ik = inverse_kinematics(robot, x).unwrap();
    let mut z0 = vec![x.x, x.y, x.z];
    z0.extend(ik.q2());
    let problem = Closure { robot, q: q.to_vec(), z: DVector::from_vec(z0) };
    let (solved, report) =
        LevenbergMarquardt::new().with_ftol(1e-15).with_xtol(1e-15).with_gtol(1e-15).minimize(problem);
    (solved.z, report)
}

#[test]
fn noisy_measurements_give_the_least_squares_pose() {
    let robot = Robot::builtin("paper").unwrap();
    let mut rng = Rng(9);
    let mut newton = Newton::new(robot.clone(), NewtonOptions { epsilon: 1e-13, max_iterations: 200 });
    let mut reduced =
        NewtonReduced::new(robot.clone(), NewtonOptions { epsilon: 1e-13, max_iterations: 200 });
    for _ in 0..200 {
        let x = random_pose(&robot, &mut rng, 0.12, 1e3);
        let mut q = inverse_kinematics(&robot, &x).unwrap().q1();
        for v in &mut q {
            *v += 2e-3 * rng.normal();
        }
        let r = newton.solve(&q, &robot.home());
        assert!(r.status.is_ok(), "{r:?}");
        assert!(r.residual > 1e-6, "inconsistent drives leave a residual");
        // Independent: Levenberg–Marquardt on the full Z from the true pose.
        let (z, report) = lm_from(&robot, &q, &x);
        assert!(report.termination.was_successful(), "{:?}", report.termination);
        let lm = Pose::new(z[0], z[1], z[2]);
        // LM stops on its own tolerances: the poses agree to 1e-8, and Newton's objective is no
        // worse than LM's (to rounding).
        assert!((newton.pose() - lm).norm() < 1e-8, "{:?} vs {lm:?}", newton.pose());
        let lm_residual = loop_closure(&robot, z.as_slice(), &q).unwrap().norm();
        assert!(r.residual <= lm_residual * (1.0 + 1e-9), "{} vs {lm_residual}", r.residual);
        // The reduced formulation minimises the same metric: same pose.
        assert!(reduced.solve(&q, &robot.home()).status.is_ok());
        assert!((reduced.pose() - newton.pose()).norm() < 1e-10);
    }
}

#[test]
fn large_inconsistencies_converge_to_the_least_squares_pose() {
    // Issue 17: with +0.25..0.3 rad of inconsistency on one drive, the undamped Gauss-Newton step
    // cycled and `fk --method newton` reported not-converged whatever the iterations. The
    // Levenberg–Marquardt damping and, after ten Gauss–Newton steps, the second-order terms make
    // it converge; the pose is the least-squares one (an independent LM solve from the same start
    // agrees, and Newton's residual is no worse).
    let robot = Robot::builtin("paper").unwrap();
    let mut rng = Rng(17);
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let mut converged = 0;
    for k in 0..120 {
        let x = random_pose(&robot, &mut rng, 0.1, 1e3);
        let mut q = inverse_kinematics(&robot, &x).unwrap().q1();
        let drive = k % 4;
        q[drive] += [0.25, 0.27, 0.3, -0.3][k % 4];
        let r = newton.solve(&q, &x);
        assert!(r.status.is_ok(), "drive {} +0.25..0.3 rad: {r:?}", drive + 1);
        // the steps of a solve that fell back to the damped one count once, alike in the report
        // and its status, within the plain steps' ten and the damped solve's budget
        let Status::Converged { iterations, .. } = r.status else { unreachable!() };
        assert!(iterations == r.iterations && r.iterations <= 10 + 50, "{r:?}");
        converged += 1;
        let (z, _) = lm_from(&robot, &q, &x);
        let lm_residual = loop_closure(&robot, z.as_slice(), &q).unwrap().norm();
        assert!(r.residual <= lm_residual * (1.0 + 1e-6), "{} vs LM {lm_residual}", r.residual);
        let lm = Pose::new(z[0], z[1], z[2]);
        assert!((newton.pose() - lm).norm() < 1e-5, "{:?} vs {lm:?}", newton.pose());
    }
    assert_eq!(converged, 120);
}

#[test]
fn velocities_and_accelerations_match_finite_differences() {
    let robot = Robot::builtin("paper").unwrap();
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let pose_at = |newton: &mut Newton, t: f64| {
        let q = inverse_kinematics(&robot, &circle(&robot, 0.08, 2.0, t).0).unwrap().q1();
        assert!(newton.solve(&q, &robot.home()).status.is_ok());
        newton.pose()
    };
    for k in 0..20 {
        let t = 0.17 * k as f64;
        let (x, v, a) = circle(&robot, 0.08, 2.0, t);
        let j = jacobian(&robot, &x).unwrap();
        let jd = parakin::kinematics::jacobian_dot(&robot, &x, &v).unwrap();
        let dq: Vec<f64> = (&j * Vector3::from(v)).iter().copied().collect();
        let ddq: Vec<f64> = (&j * Vector3::from(a) + &jd * Vector3::from(v)).iter().copied().collect();
        let h = 1e-4;
        let (xp, xm) = (pose_at(&mut newton, t + h), pose_at(&mut newton, t - h));
        let x0 = pose_at(&mut newton, t);
        let (vel, acc) = newton.velocities_accelerations(&dq, &ddq).unwrap();
        let vel_fd = (xp - xm) / (2.0 * h);
        let acc_fd = (xp - 2.0 * x0 + xm) / (h * h);
        assert!((vel - vel_fd).norm() < 1e-7, "t = {t}: {vel:?} vs {vel_fd:?}");
        assert!((acc - acc_fd).norm() < 1e-4 * (1.0 + acc.norm()), "t = {t}: {acc:?} vs {acc_fd:?}");
        assert!((vel - v).norm() < 1e-12 && (acc - a).norm() < 1e-10);
        // The passive velocities satisfy eq. (20) with Phi_Z, Phi_q1 as a whole.
        let z: Vec<f64> = [newton.pose().as_slice(), newton.q2()].concat();
        let zd: Vec<f64> = [vel.as_slice(), newton.q2_dot()].concat();
        let res = phi_z(&robot, &z).unwrap() * DVector::from_vec(zd)
            + parakin::kinematics::phi_q1(&robot, &inverse_kinematics(&robot, &x).unwrap().q1()).unwrap()
                * DVector::from_vec(dq);
        assert!(res.norm() < 1e-12);
    }
}

/// Drive samples q1M(t_k) along the circle, and the true poses.
fn samples(robot: &Robot, ts: f64, duration: f64) -> Vec<(Pose, Vec<f64>)> {
    let steps = (duration / ts).round() as usize;
    (0..=steps)
        .map(|k| {
            let x = circle(robot, 0.08, 2.0, k as f64 * ts).0;
            (x, inverse_kinematics(robot, &x).unwrap().q1())
        })
        .collect()
}

/// Runs an estimator along `data` with backward-differenced drive velocities; returns the max error.
fn run(est: &mut dyn DirectKinematics, data: &[(Pose, Vec<f64>)], desired_offset: Pose) -> f64 {
    est.reset(data[0].0, &data[0].1);
    let mut worst: f64 = 0.0;
    for (x, q) in &data[1..] {
        let s = Sample { q, dq: None, ddq: None, desired: Some(x + desired_offset), missed: 0 };
        assert!(est.step(&s).is_ok());
        worst = worst.max((est.pose() - x).norm());
    }
    worst
}

#[test]
fn feedback_error_decays_at_the_predicted_rate() {
    for robot in robots() {
        let x_true = Pose::new(0.53, 0.47, 0.1);
        let q = inverse_kinematics(&robot, &x_true).unwrap().q1();
        let dq = vec![0.0; robot.n_legs()];
        for (k, ts) in [(10.0, 0.02), (10.0, 0.002), (60.0, 0.02), (95.0, 0.02)] {
            let mut fb = Feedback::new(
                robot.clone(),
                FeedbackOptions { ts, gain: Gain::Uniform(k), ..Default::default() },
            )
            .unwrap();
            fb.reset(x_true + Pose::new(2e-5, -1e-5, 3e-5), &q);
            let predicted = error_contraction(k, ts);
            let mut last = fb.pose() - x_true;
            for _ in 0..10 {
                assert!(fb.step(&Sample { q: &q, dq: Some(&dq), ..Default::default() }).is_ok());
                let err = fb.pose() - x_true;
                // The error vector itself is scaled by 1 - k Ts (also its sign for k Ts > 1).
                let ratio = err.dot(&last) / last.norm_squared();
                assert!(
                    (ratio - predicted).abs() < 2e-3,
                    "{} k={k} Ts={ts}: {ratio} vs {predicted}",
                    robot.name()
                );
                assert!((err - last * predicted).norm() < 2e-3 * last.norm());
                last = err;
            }
        }
    }
}

#[test]
fn gain_bound_is_enforced() {
    let robot = Robot::builtin("paper").unwrap();
    assert_eq!(stability_bound(0.02), 100.0);
    let bad = |gain: Gain| {
        Feedback::new(robot.clone(), FeedbackOptions { ts: 0.02, gain, ..Default::default() }).unwrap_err()
    };
    let e = bad(Gain::Uniform(100.0));
    assert!(matches!(e, Error::Direct(DirectError::GainOutOfBounds { drive: 1, .. })));
    assert_eq!(
        e.to_string(),
        "feedback gain k1 = 100 is outside the stability bound 0 <= k < 2/Ts = 100 (Ts = 0.02 s)"
    );
    assert!(matches!(bad(Gain::Uniform(-1.0)), Error::Direct(DirectError::GainOutOfBounds { .. })));
    assert!(matches!(bad(Gain::Uniform(f64::NAN)), Error::Direct(DirectError::GainOutOfBounds { .. })));
    // a huge or tiny gain reads in exponent form, not as 300 digits
    assert!(bad(Gain::Uniform(1e300)).to_string().starts_with("feedback gain k1 = 1e300 is outside"));
    assert!(bad(Gain::Uniform(-1e-300)).to_string().starts_with("feedback gain k1 = -1e-300 is outside"));
    assert!(bad(Gain::Uniform(f64::NAN)).to_string().starts_with("feedback gain k1 = NaN is outside"));
    assert!(matches!(
        bad(Gain::PerDrive(vec![10.0, 10.0, 150.0, 10.0])),
        Error::Direct(DirectError::GainOutOfBounds { drive: 3, .. })
    ));
    assert!(matches!(bad(Gain::PerDrive(vec![10.0; 3])), Error::Input(InputError::Dimension { .. })));
    assert!(Feedback::new(robot.clone(), FeedbackOptions { ts: 0.0, ..Default::default() }).is_err());
    assert!(
        Feedback::new(
            robot.clone(),
            FeedbackOptions {
                ts: 0.02,
                gain: Gain::PerDrive(vec![5.0, 10.0, 20.0, 99.0]),
                ..Default::default()
            }
        )
        .is_ok()
    );
    // Just inside the bound it still converges (alternating); beyond it, it would diverge, which is
    // why it is rejected: check the linear prediction |1 - k Ts| > 1 there.
    assert!(error_contraction(101.0, 0.02).abs() > 1.0);
}

#[test]
fn uncorrected_feedback_drifts_and_correction_bounds_it() {
    let robot = Robot::builtin("paper").unwrap();
    let data = samples(&robot, 0.02, 6.0);
    let drift = run(&mut Feedback::uncorrected(robot.clone(), 0.02).unwrap(), &data, Pose::zeros());
    let corrected = run(
        &mut Feedback::new(
            robot.clone(),
            FeedbackOptions { ts: 0.02, gain: Gain::Uniform(10.0), ..Default::default() },
        )
        .unwrap(),
        &data,
        Pose::zeros(),
    );
    eprintln!("eq. 27 worst error {drift:e}, eq. 35 (K = 10) {corrected:e}");
    assert!(drift > 3.0 * corrected, "{drift} vs {corrected}");
    // And eq. 27's error keeps growing: the second half is worse than the first.
    let half =
        run(&mut Feedback::uncorrected(robot.clone(), 0.02).unwrap(), &data[..data.len() / 2], Pose::zeros());
    assert!(drift > 1.5 * half, "{drift} vs {half}");
    // A static offset is never corrected by eq. 27 and is by eq. 35.
    let x = robot.home();
    let q = inverse_kinematics(&robot, &x).unwrap().q1();
    let mut fb = Feedback::uncorrected(robot.clone(), 0.02).unwrap();
    fb.reset(x + Pose::new(1e-3, 0.0, 0.0), &q);
    for _ in 0..100 {
        fb.step(&Sample { q: &q, ..Default::default() });
    }
    assert!((fb.pose() - x - Pose::new(1e-3, 0.0, 0.0)).norm() < 1e-15);
}

#[test]
fn feedforward_exact_with_true_desired_and_drifts_when_off() {
    let robot = Robot::builtin("paper").unwrap();
    let opts = |ts| FeedforwardOptions { ts, ..Default::default() };
    let e1 = run(
        &mut Feedforward::new(robot.clone(), opts(0.02)).unwrap(),
        &samples(&robot, 0.02, 3.0),
        Pose::zeros(),
    );
    let e2 = run(
        &mut Feedforward::new(robot.clone(), opts(0.01)).unwrap(),
        &samples(&robot, 0.01, 3.0),
        Pose::zeros(),
    );
    let e3 = run(
        &mut Feedforward::new(robot.clone(), opts(0.002)).unwrap(),
        &samples(&robot, 0.002, 3.0),
        Pose::zeros(),
    );
    eprintln!("feedforward x_d = x: worst error {e1:e} (Ts 0.02), {e2:e} (0.01), {e3:e} (0.002)");
    // Only the integration error of the sampled velocities remains: first order in Ts (the
    // module docs derive it), so halving Ts halves it and Ts / 10 divides it by 10.
    assert!((e1 / e2 - 2.0).abs() < 0.1 && (e1 / e3 - 10.0).abs() < 0.5, "{e1} {e2} {e3}");
    assert!(e3 < 1e-3);
    // A robot at rest with x_d = x is tracked exactly.
    let x = Pose::new(0.55, 0.45, 0.1);
    let q = inverse_kinematics(&robot, &x).unwrap().q1();
    let mut ff = Feedforward::new(robot.clone(), opts(0.002)).unwrap();
    ff.reset(x, &q);
    for _ in 0..1000 {
        assert!(ff.step(&Sample { q: &q, desired: Some(x), ..Default::default() }).is_ok());
    }
    assert_eq!(ff.pose(), x);
    // With the desired pose off by 2 cm and 0.1 rad, the Jacobian is taken at the wrong place.
    let off = run(
        &mut Feedforward::new(robot.clone(), opts(0.002)).unwrap(),
        &samples(&robot, 0.002, 3.0),
        Pose::new(0.02, 0.0, 0.1),
    );
    eprintln!("feedforward with x_d off: {off:e}");
    assert!(off > 20.0 * e3, "{off} vs {e3}");
    // No desired pose: a status, not a panic.
    assert_eq!(ff.step(&Sample { q: &q, ..Default::default() }), Status::NoDesired);
}

#[test]
fn feedback_lead_is_one_sample_and_compensation_removes_it() {
    // At steady motion eq. (35) runs x' Ts ahead (module docs of `feedback`); with
    // `compensate_lead` the error is second order.
    let robot = Robot::builtin("paper").unwrap();
    for ts in [0.02, 0.002] {
        let data = samples(&robot, ts, 6.0);
        let mut fb = Feedback::new(
            robot.clone(),
            FeedbackOptions { ts, gain: Gain::Uniform(10.0), ..Default::default() },
        )
        .unwrap();
        let mut fc = Feedback::new(
            robot.clone(),
            FeedbackOptions { ts, gain: Gain::Uniform(10.0), compensate_lead: true, ..Default::default() },
        )
        .unwrap();
        fb.reset(data[0].0, &data[0].1);
        fc.reset(data[0].0, &data[0].1);
        let (mut worst_lead, mut worst_c): (f64, f64) = (0.0, 0.0);
        for (k, (x, q)) in data.iter().enumerate().skip(1) {
            let s = Sample { q, ..Default::default() };
            assert!(fb.step(&s).is_ok() && fc.step(&s).is_ok());
            if k as f64 * ts > 3.0 {
                // After the transient: fb's error is -x' Ts to within 25 %.
                let v = circle(&robot, 0.08, 2.0, k as f64 * ts).1;
                let lead = (x - fb.pose() + v * ts).norm() / (v * ts).norm();
                worst_lead = worst_lead.max(lead);
                worst_c = worst_c.max((fc.pose() - x).norm());
            }
        }
        eprintln!("Ts {ts}: lead mismatch {worst_lead:.3}, compensated error {worst_c:e}");
        assert!(worst_lead < 0.25, "{worst_lead}");
        assert!(worst_c < 0.2 * 0.16 * ts, "{worst_c}");
    }
}

#[test]
fn the_three_agree_on_a_smooth_trajectory() {
    // Stated tolerances (worst error along 6 s of the test circle, 0.08 m radius at 2 rad/s, so
    // 0.16 m/s; backward-differenced drive velocities): Newton 1e-12 of the truth; feedback (K = 10)
    // within 0.3 Ts [m] of Newton (its one-sample lead, 0.16 Ts, plus the transient) and
    // feedforward within 1.0 Ts [m] (its first-order integration drift over 6 s).
    for robot in robots() {
        for ts in [0.02, 0.002] {
            let (tol_fb, tol_ff) = (0.3 * ts, 1.0 * ts);
            let data = samples(&robot, ts, 6.0);
            let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
            let mut fb = Feedback::new(
                robot.clone(),
                FeedbackOptions { ts, gain: Gain::Uniform(10.0), ..Default::default() },
            )
            .unwrap();
            let mut ff =
                Feedforward::new(robot.clone(), FeedforwardOptions { ts, ..Default::default() }).unwrap();
            for e in [&mut newton as &mut dyn DirectKinematics, &mut fb, &mut ff] {
                e.reset(data[0].0, &data[0].1);
            }
            let (mut wn, mut wf, mut wff): (f64, f64, f64) = (0.0, 0.0, 0.0);
            for (x, q) in &data[1..] {
                let s = Sample { q, dq: None, ddq: None, desired: Some(*x), missed: 0 };
                assert!(newton.step(&s).is_ok() && fb.step(&s).is_ok() && ff.step(&s).is_ok());
                wn = wn.max((newton.pose() - x).norm());
                wf = wf.max((fb.pose() - newton.pose()).norm());
                wff = wff.max((ff.pose() - newton.pose()).norm());
            }
            eprintln!(
                "{} Ts {ts}: newton {wn:e}, feedback-newton {wf:e}, feedforward-newton {wff:e}",
                robot.name()
            );
            assert!(wn < 1e-12 && wf < tol_fb && wff < tol_ff, "{wn} {wf} {wff}");
        }
    }
}

#[test]
fn non_finite_inputs_are_rejected_and_the_estimate_recovers() {
    let robot = Robot::builtin("paper").unwrap();
    let data = samples(&robot, 0.02, 2.0);
    let mut fb = Feedback::new(
        robot.clone(),
        FeedbackOptions { ts: 0.02, gain: Gain::Uniform(10.0), ..Default::default() },
    )
    .unwrap();
    let mut ff =
        Feedforward::new(robot.clone(), FeedforwardOptions { ts: 0.02, ..Default::default() }).unwrap();
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let mut reduced = NewtonReduced::new(robot.clone(), NewtonOptions::default());
    let mut clean_fb = fb.clone();
    let mut clean_ff = ff.clone();
    for est in [&mut clean_fb as &mut dyn DirectKinematics, &mut clean_ff] {
        run(est, &data, Pose::zeros());
    }
    let ests: [&mut dyn DirectKinematics; 4] = [&mut fb, &mut ff, &mut newton, &mut reduced];
    for est in ests {
        est.reset(data[0].0, &data[0].1);
        for (k, (x, q)) in data[1..].iter().enumerate() {
            let mut q = q.clone();
            if k == 20 {
                q[2] = f64::NAN;
            }
            if k == 30 {
                q[1] = f64::INFINITY;
            }
            if k == 40 {
                q[0] += 3.0; // a glitch
            }
            let before = est.pose();
            let st = est.step(&Sample { q: &q, dq: None, ddq: None, desired: Some(*x), missed: 0 });
            match k {
                20 => assert_eq!(st, Status::NonFinite { drive: 3 }, "{}", est.name()),
                30 => assert_eq!(st, Status::NonFinite { drive: 2 }, "{}", est.name()),
                40 if est.name().starts_with("feed") => assert_eq!(st, Status::Jump { drive: 1 }),
                _ => {}
            }
            if !st.is_ok() {
                assert_eq!(est.pose(), before, "{}: estimate held", est.name());
            }
            assert!(est.pose().iter().all(|v| v.is_finite()));
        }
        // Recovered: the same as a run without faults (feedback: the correction pulls it back;
        // feedforward and Newton: the gap is integrated, or Newton is exact anyway).
        let (x, _) = data.last().unwrap();
        let reference = match est.name() {
            "feedback" => clean_fb.pose(),
            "feedforward" => clean_ff.pose(),
            _ => *x,
        };
        // Feedforward has no correction: each gap leaves its integration error (order (2 Ts)^2
        // times the path's second derivative), so it gets a looser bound.
        let tol = if est.name() == "feedforward" { 1e-3 } else { 2e-4 };
        assert!(
            (est.pose() - reference).norm() < tol,
            "{} recovered: {:?} vs {reference:?}",
            est.name(),
            est.pose()
        );
    }
}

/// One wild sample (all drives read 0, then 3 rad, with the jump check opened wide) integrates
/// the feedback estimate out of the robot's reach, where J1 does not exist. The estimator goes
/// back to its last estimate that had one and corrects from there: it recovers with the next
/// good samples instead of staying `unreachable` for the rest of the run.
#[test]
fn feedback_recovers_from_a_wild_sample() {
    use parakin::direct::Status;
    let robot = Robot::builtin("paper").unwrap();
    let x = Pose::new(0.52, 0.47, 0.1);
    let q = inverse_kinematics(&robot, &x).unwrap().q1();
    let options = FeedbackOptions { max_drive_step: 10.0, ..FeedbackOptions::default() };
    let mut fb = Feedback::new(robot.clone(), options).unwrap();
    fb.reset(x, &q);
    let step = |fb: &mut Feedback, q: &[f64]| fb.step(&Sample { q, ..Default::default() });
    assert!(step(&mut fb, &q).is_ok());
    assert!(step(&mut fb, &[0.0; 4]).is_ok(), "integrated from a pose with J1");
    assert!(inverse_kinematics(&robot, &fb.pose()).is_err(), "out of reach");
    let st = step(&mut fb, &[3.0; 4]);
    assert!(matches!(st, Status::Unreachable { .. }), "{st:?}");
    assert!(inverse_kinematics(&robot, &fb.pose()).is_ok(), "back at its last pose with J1");
    let mut last = Status::Updated;
    for _ in 0..1500 {
        last = step(&mut fb, &q);
    }
    assert!(last.is_ok(), "{last:?}");
    assert!((fb.pose() - x).norm() < 1e-9, "recovered: {:?}", fb.pose() - x);
}

/// The plain Gauss–Newton steps keep each distal direction n_i by turning it with its dphi_i, beside
/// phi_i itself: along a warm-started motion (the real-time use), and from home, the passive
/// angles stay those of the pose (the inverse kinematics' q2, to 1e-13 rad after hundreds of
/// solves), the pose is the reduced formulation's (which takes n_i from the geometry), and the
/// steps are few (no damped fallback on consistent readings).
#[test]
fn plain_steps_keep_the_passive_angles_of_the_pose() {
    let robot = Robot::builtin("paper").unwrap();
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let mut reduced = NewtonReduced::new(robot.clone(), NewtonOptions::default());
    let mut previous = robot.home();
    for k in 0..600 {
        let (x, _, _) = circle(&robot, 0.08, 2.0, 0.002 * k as f64);
        let ik = inverse_kinematics(&robot, &x).unwrap();
        let start = if k % 100 == 0 { robot.home() } else { previous };
        let r = newton.solve(&ik.q1(), &start);
        assert!(r.status.is_ok() && r.iterations <= 8, "sample {k}: {r:?}");
        assert!((newton.pose() - x).norm() < 1e-13, "sample {k}: {:?} vs {x:?}", newton.pose());
        for (i, (a, b)) in newton.q2().iter().zip(ik.q2()).enumerate() {
            assert!(wrap_angle(a - b).abs() < 1e-13, "sample {k}, leg {}: {a} vs {b}", i + 1);
        }
        assert!(reduced.solve(&ik.q1(), &start).status.is_ok());
        assert!((reduced.pose() - newton.pose()).norm() < 1e-14);
        previous = newton.pose();
    }
}

/// The status column's one rule (`parakin fk` and the Python `fk` both label by it): a status
/// that is not good stays; a good sample is out of reach first, then near-singular (a NaN
/// condition counts as above the limit), then after a gap; otherwise it reads `ok`.
#[test]
fn a_samples_label_follows_one_order() {
    use parakin::direct::SampleLabel as L;
    let ok = Status::Updated;
    let bad = Status::Singular;
    assert_eq!(L::of(bad, Some(2), f64::NAN, 10.0, 3), L::Status(bad));
    assert_eq!(L::of(ok, Some(2), 1.0, 10.0, 3).to_string(), "unreachable:leg2");
    assert_eq!(L::of(ok, None, 11.0, 10.0, 3), L::NearSingular);
    assert_eq!(L::of(ok, None, f64::NAN, 10.0, 0).to_string(), "near-singular");
    assert_eq!(L::of(ok, None, 10.0, 10.0, 3).to_string(), "gap:3");
    assert_eq!(L::of(ok, None, 1.0, 10.0, 0).to_string(), "ok");
    assert!(!L::of(ok, None, 1.0, 10.0, 0).relabels(ok) && L::of(ok, None, 1.0, 10.0, 1).relabels(ok));
}
