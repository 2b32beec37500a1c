//! `parakin bench`: times the real-time operations on the `paper` robot, and how the step cost grows
//! with the number of legs, beside a generic peer — the same Newton problem through the
//! `levenberg-marquardt` crate — run in the same process (the JSON shape is fixed: `{"benchmarks": [{"name", "median_ns", "worst_ns", "iterations"}]}`).
//!
//! How it measures: each operation runs over a precomputed trajectory (the shared circle motion at
//! Ts = 2 ms). The median is over batches of [`BATCH`] calls (per-call mean of each batch); the
//! worst case is the slowest *single* call, timed one by one, and so includes the timer's own cost
//! (reported as `timer_overhead_ns`), or where a batch's mean was slower still (a batch preempted
//! on a busy machine, its calls not timed one by one), that mean: the worst is never below the
//! median.

use std::hint::black_box;
use std::time::Instant;

use anyhow::Result;
use nalgebra::Vector3;
use parakin::direct::batch::Log;
use parakin::direct::{
    DirectKinematics, Estimator, Feedback, FeedbackOptions, Feedforward, FeedforwardOptions, Newton,
    NewtonOptions, NewtonReduced, Sample, Status,
};
use parakin::kinematics::{inverse_kinematics, inverse_kinematics_into, jacobian_into};
use parakin::model::samples::circle_motion;
use parakin::{Pose, Robot};

use crate::cli::BenchArgs;

/// Calls per timed batch for the median.
pub const BATCH: usize = 16;

/// One benchmark's figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Figure {
    /// Name (peers end in `_peer`).
    pub name: String,
    /// Median time per call \[ns\].
    pub median_ns: f64,
    /// Slowest single call \[ns\] (includes the timer overhead, and any preemption by the OS).
    pub worst_ns: f64,
    /// 99.9th percentile of single calls \[ns\] (includes the timer overhead).
    pub p999_ns: f64,
    /// Number of timed calls.
    pub iterations: usize,
}

/// A trajectory fixture: poses and drive angles at Ts.
#[derive(Debug, Clone)]
pub struct Fixture {
    /// Sampling period \[s\].
    pub ts: f64,
    /// True poses.
    pub poses: Vec<Pose>,
    /// Drive angles q1 = f1(x) of each pose.
    pub q: Vec<Vec<f64>>,
}

impl Fixture {
    /// `samples` samples of the shared circle motion (0.08 m radius, 2 rad/s) at Ts = 2 ms.
    #[must_use]
    pub fn new(robot: &Robot, samples: usize) -> Self {
        let ts = 0.002;
        let poses: Vec<Pose> =
            (0..samples).map(|k| circle_motion(robot, 0.08, 2.0, k as f64 * ts).0).collect();
        let q = poses
            .iter()
            .map(|x| inverse_kinematics(robot, x).expect("the fixture is reachable").q1())
            .collect();
        Self { ts, poses, q }
    }
}

/// Times `f(i)` for `calls` calls (rounded up to whole batches) and for the worst single call.
pub fn measure(name: &str, calls: usize, mut f: impl FnMut(usize)) -> Figure {
    let batches = calls.div_ceil(BATCH).max(1);
    for i in 0..BATCH * 8 {
        f(i);
    }
    let mut per_call = Vec::with_capacity(batches);
    let mut i = 0;
    for _ in 0..batches {
        let t0 = Instant::now();
        for _ in 0..BATCH {
            f(i);
            i += 1;
        }
        per_call.push(t0.elapsed().as_nanos() as f64 / BATCH as f64);
    }
    let mut single = Vec::with_capacity(batches * BATCH);
    for _ in 0..batches * BATCH {
        let t0 = Instant::now();
        f(i);
        single.push(t0.elapsed().as_nanos() as f64);
        i += 1;
    }
    per_call.sort_by(f64::total_cmp);
    single.sort_by(f64::total_cmp);
    // a batch's mean is a lower bound of its slowest call: with few batches on a busy machine it
    // can exceed every single call timed apart (a worst below the median)
    let worst = single[single.len() - 1].max(per_call[per_call.len() - 1]);
    Figure {
        name: name.to_string(),
        median_ns: per_call[per_call.len() / 2],
        worst_ns: worst,
        p999_ns: single[(single.len() * 999) / 1000],
        iterations: 2 * batches * BATCH,
    }
}

/// The timer's own cost: the median of timing nothing \[ns\].
#[must_use]
pub fn timer_overhead() -> f64 {
    let mut v: Vec<f64> = (0..10_000)
        .map(|_| {
            let t0 = Instant::now();
            t0.elapsed().as_nanos() as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The peers, run beside parakin's own figures when the binary is built with `--features peers`
/// (they stay out of the shipped binary): a generic Levenberg–Marquardt solver
/// (`levenberg-marquardt`) on the same Newton problem, and the feedback step through the C
/// interface (`parakin-ffi`).
#[cfg(feature = "peers")]
pub mod peers {
    use std::hint::black_box;

    use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
    use nalgebra::{DMatrix, DVector, Dyn, Owned};
    use parakin::kinematics::{inverse_kinematics, loop_closure, phi_z};
    use parakin::{Pose, Robot};

    use super::{Figure, Fixture, measure};

    /// The paper's Newton problem (eqs. 16–19: min |f(Z, q1)|^2 over Z) for the generic peer solver.
    #[derive(Debug)]
    pub struct LmProblem<'a> {
        /// The robot.
        pub robot: &'a Robot,
        /// Measured drive angles.
        pub q: Vec<f64>,
        /// The unknowns Z = [x; q2].
        pub z: DVector<f64>,
    }

    impl LeastSquaresProblem<f64, Dyn, Dyn> for LmProblem<'_> {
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

    /// Z^(0) = [x; q2(x)] for the peer's start.
    fn z_start(robot: &Robot, x: &Pose) -> DVector<f64> {
        let ik = inverse_kinematics(robot, x).expect("reachable start");
        let mut z = vec![x.x, x.y, x.z];
        z.extend(ik.q2());
        DVector::from_vec(z)
    }

    /// The peers' figures, in the order the table lists them.
    pub fn figures(
        robot: &Robot,
        fx: &Fixture,
        lm_warm_calls: usize,
        lm_home_calls: usize,
        ffi_calls: usize,
    ) -> Vec<Figure> {
        let m = fx.poses.len();
        let home = robot.home();
        let mut out = Vec::new();
        // The peer: Levenberg–Marquardt (levenberg-marquardt crate, dynamic nalgebra matrices) on the
        // same least-squares problem with Phi_Z, to comparable tolerances.
        let lm = || LevenbergMarquardt::new().with_ftol(1e-14).with_xtol(1e-14).with_gtol(1e-14);
        let starts_warm: Vec<DVector<f64>> =
            (0..m).map(|k| z_start(robot, &fx.poses[k.saturating_sub(1)])).collect();
        let start_home = z_start(robot, &home);
        out.push(measure("newton_warm_lm_peer", lm_warm_calls, |i| {
            let k = 1 + i % (m - 1);
            let p = LmProblem { robot, q: fx.q[k].clone(), z: starts_warm[k].clone() };
            black_box(lm().minimize(p));
        }));
        out.push(measure("newton_home_lm_peer", lm_home_calls, |i| {
            let p = LmProblem { robot, q: fx.q[i % m].clone(), z: start_home.clone() };
            black_box(lm().minimize(p));
        }));
        out.push(ffi_step_figure(fx, ffi_calls));
        out
    }

    /// The feedback step through the C interface (`parakin_estimator_step` of parakin-ffi, called
    /// through its `extern "C"` symbol as a C controller would: argument checks, the panic guard and
    /// the status mapping included).
    #[allow(unsafe_code)]
    fn ffi_step_figure(fx: &Fixture, calls: usize) -> Figure {
        use parakin_ffi::*;
        let mut robot: *mut ParakinRobot = std::ptr::null_mut();
        let mut est: *mut ParakinEstimator = std::ptr::null_mut();
        let gain = 10.0;
        let mut pose = [0.0; 3];
        // SAFETY: valid NUL-terminated name and out-pointers; the handles are freed below.
        unsafe {
            parakin_robot_builtin(c"paper".as_ptr(), &mut robot);
            parakin_feedback_create(robot, fx.ts, &gain, 1, &mut est);
            parakin_estimator_reset(est, fx.poses[0].as_ptr(), fx.q[0].as_ptr());
        }
        let m = fx.poses.len();
        let fig = measure("feedback_step_ffi", calls, |i| {
            let k = i % m;
            // SAFETY: valid handles and arrays of the robot's length.
            unsafe {
                if k == 0 {
                    parakin_estimator_reset(est, fx.poses[0].as_ptr(), fx.q[0].as_ptr());
                } else {
                    black_box(parakin_estimator_step(
                        est,
                        fx.q[k].as_ptr(),
                        std::ptr::null(),
                        std::ptr::null(),
                        pose.as_mut_ptr(),
                    ));
                }
            }
        });
        // SAFETY: the handles came from the constructors above.
        unsafe {
            parakin_estimator_free(est);
            parakin_robot_free(robot);
        }
        fig
    }
}

/// Runs every benchmark; `scale` multiplies the number of calls.
#[must_use]
pub fn run_all(scale: f64) -> Vec<Figure> {
    let calls = |base: f64| ((base * scale) as usize).max(BATCH);
    let robot = Robot::builtin("paper").expect("built in");
    let fx = Fixture::new(&robot, 1000);
    let m = fx.poses.len();
    let mut out = Vec::new();
    let mut q = vec![0.0; robot.n_legs()];
    out.push(measure("ik", calls(4e5), |i| {
        let _ = black_box(inverse_kinematics_into(&robot, black_box(&fx.poses[i % m]), &mut q));
    }));
    let mut rows = vec![Vector3::zeros(); robot.n_legs()];
    out.push(measure("jacobian", calls(4e5), |i| {
        let _ = black_box(jacobian_into(&robot, black_box(&fx.poses[i % m]), &mut rows));
    }));
    out.push(step_figure("feedback_step", &robot, &fx, calls(4e5), |r| {
        Box::new(Feedback::new(r.clone(), FeedbackOptions::default()).expect("valid"))
    }));
    out.push(step_figure("feedforward_step", &robot, &fx, calls(4e5), |r| {
        Box::new(Feedforward::new(r.clone(), FeedforwardOptions::default()).expect("valid"))
    }));
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let home = robot.home();
    out.push(measure("newton_warm", calls(1e5), |i| {
        let k = 1 + i % (m - 1);
        black_box(newton.solve(&fx.q[k], &fx.poses[k - 1]));
    }));
    out.push(measure("newton_home", calls(5e4), |i| {
        black_box(newton.solve(&fx.q[i % m], &home));
    }));
    let mut reduced = NewtonReduced::new(robot.clone(), NewtonOptions::default());
    out.push(measure("newton_x_warm", calls(1e5), |i| {
        let k = 1 + i % (m - 1);
        black_box(reduced.solve(&fx.q[k], &fx.poses[k - 1]));
    }));
    out.push(measure("newton_x_home", calls(5e4), |i| {
        black_box(reduced.solve(&fx.q[i % m], &home));
    }));
    out.extend(log_figures(&robot, scale));
    #[cfg(feature = "peers")]
    out.extend(peers::figures(&robot, &fx, calls(1e4), calls(5e3), calls(4e5)));
    for n in 3..=8 {
        let ring = Robot::builtin(&format!("ring{n}")).expect("built in");
        let rf = Fixture::new(&ring, 500);
        out.push(step_figure(&format!("feedback_step_n{n}"), &ring, &rf, calls(1e5), |r| {
            Box::new(Feedback::new(r.clone(), FeedbackOptions::default()).expect("valid"))
        }));
        let mut newton = Newton::new(ring.clone(), NewtonOptions::default());
        let len = rf.poses.len();
        out.push(measure(&format!("newton_warm_n{n}"), calls(5e4), |i| {
            let k = 1 + i % (len - 1);
            black_box(newton.solve(&rf.q[k], &rf.poses[k - 1]));
        }));
    }
    out
}

/// The worst single feedback step over `steps` consecutive steps (a real-time claim needs the
/// worst case, not the median): timed one by one along the fixture.
#[must_use]
pub fn worst_of(steps: u64) -> Figure {
    let robot = Robot::builtin("paper").expect("built in");
    let fx = Fixture::new(&robot, 1000);
    let m = fx.poses.len();
    let mut fb = Feedback::new(robot.clone(), FeedbackOptions::default()).expect("valid");
    fb.reset(fx.poses[0], &fx.q[0]);
    let mut worst: f64 = 0.0;
    let mut sum = 0.0;
    let mut hist = [0u64; 8];
    let mut all: Vec<u32> = Vec::with_capacity(steps as usize);
    for i in 0..steps {
        let k = (i as usize) % m;
        if k == 0 {
            fb.reset(fx.poses[0], &fx.q[0]);
            continue;
        }
        let s = Sample { q: &fx.q[k], dq: None, ddq: None, desired: None, missed: 0 };
        let t0 = Instant::now();
        black_box(fb.step(black_box(&s)));
        let dt = t0.elapsed().as_nanos() as f64;
        sum += dt;
        worst = worst.max(dt);
        all.push(dt.min(f64::from(u32::MAX)) as u32);
        let b = [250.0, 500.0, 1e3, 1e4, 1e5, 1e6, 1e7].iter().position(|e| dt < *e).unwrap_or(7);
        hist[b] += 1;
    }
    eprintln!(
        "feedback_step over {steps} steps: mean {:.1} ns (with the timer), worst {worst:.0} ns; histogram <250ns {} <500ns {} <1us {} <10us {} <100us {} <1ms {} <10ms {} more {}",
        sum / steps as f64,
        hist[0],
        hist[1],
        hist[2],
        hist[3],
        hist[4],
        hist[5],
        hist[6],
        hist[7]
    );
    all.sort_unstable();
    let at = |q: f64| f64::from(all.get(((all.len().max(1) - 1) as f64 * q) as usize).copied().unwrap_or(0));
    Figure {
        name: format!("feedback_step_worst_of_{steps}"),
        median_ns: at(0.5),
        worst_ns: worst,
        p999_ns: at(0.999),
        iterations: all.len(),
    }
}

/// Times one estimator step along the fixture, restarting at its end.
fn step_figure<'r>(
    name: &str,
    robot: &'r Robot,
    fx: &Fixture,
    calls: usize,
    make: impl Fn(&'r Robot) -> Box<dyn DirectKinematics + 'r>,
) -> Figure {
    let mut est = make(robot);
    let m = fx.poses.len();
    est.reset(fx.poses[0], &fx.q[0]);
    measure(name, calls, |i| {
        let k = i % m;
        if k == 0 {
            est.reset(fx.poses[0], &fx.q[0]);
            return;
        }
        let s = Sample { q: &fx.q[k], dq: None, ddq: None, desired: Some(fx.poses[k]), missed: 0 };
        black_box(est.step(black_box(&s)));
    })
}

/// The feedback estimator over a whole log of 2·10^5 samples, per sample: `fk_log_sequential`
/// a plain loop of steps (the peer), `fk_log_one_core` `direct::batch::run` on one core (two parts of
/// the log stepped at once, interleaved), `fk_log` `direct::batch::run` on every core (what `fk` in
/// Python runs). The three alternate, run after run, so that the machine's noise falls on each.
fn log_figures(robot: &Robot, scale: f64) -> Vec<Figure> {
    let rows = 200_000;
    let runs = ((7.0 * scale) as usize).max(3);
    let fx = Fixture::new(robot, rows);
    let q: Vec<f64> = fx.q.concat();
    let log = Log { n: robot.n_legs(), q: &q, dq: None, ddq: None, desired: None };
    let robot = std::sync::Arc::new(robot.clone());
    let feedback =
        Estimator::Feedback(Feedback::new(robot.clone(), FeedbackOptions::default()).expect("valid"));
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let mut out = vec![(Pose::zeros(), 0u32); rows];
    let record = |o: &mut &mut [(Pose, u32)], i: usize, e: &Estimator, s: Status| {
        if let Some(row) = o.get_mut(i) {
            *row = (e.pose(), s.code());
        }
    };
    let names = ["fk_log_sequential", "fk_log_one_core", "fk_log"];
    let mut times: [Vec<f64>; 3] = Default::default();
    for _ in 0..runs {
        for (mode, t) in times.iter_mut().enumerate() {
            let mut e = feedback.clone();
            let t0 = Instant::now();
            if mode == 0 {
                for (k, row) in out.iter_mut().enumerate() {
                    let sample = log.sample(k);
                    let s = if k == 0 { e.start(fx.poses[0], &sample) } else { e.step(&sample) };
                    *row = (e.pose(), s.code());
                }
            } else {
                let threads = if mode == 1 { 1 } else { cores };
                let _ = parakin::direct::batch::run(
                    &mut e,
                    fx.poses[0],
                    &log,
                    out.as_mut_slice(),
                    record,
                    threads,
                    &mut || false,
                );
            }
            t.push(t0.elapsed().as_nanos() as f64 / rows as f64);
            black_box(&out);
        }
    }
    names
        .iter()
        .zip(times)
        .map(|(name, mut t)| {
            t.sort_by(f64::total_cmp);
            let (median, worst) = (t[t.len() / 2], t[t.len() - 1]);
            Figure {
                name: (*name).to_string(),
                median_ns: median,
                worst_ns: worst,
                p999_ns: worst,
                iterations: t.len(),
            }
        })
        .collect()
}

fn find<'a>(figs: &'a [Figure], name: &str) -> Option<&'a Figure> {
    figs.iter().find(|f| f.name == name)
}

/// Runs `parakin bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    if !(args.scale.is_finite() && args.scale > 0.0) {
        anyhow::bail!("--scale must be positive, got {}", args.scale);
    }
    let overhead = timer_overhead();
    let mut figs = run_all(args.scale);
    if args.worst_of > 0 {
        figs.push(worst_of(args.worst_of));
    }
    if args.json {
        let json = serde_json::json!({ "benchmarks": figs, "timer_overhead_ns": overhead, "batch": BATCH });
        println!("{json}");
        return Ok(());
    }
    println!(
        "{:<24} {:>12} {:>12} {:>12} {:>10}",
        "benchmark", "median [ns]", "p99.9 [ns]", "worst [ns]", "calls"
    );
    for f in &figs {
        println!(
            "{:<24} {:>12.1} {:>12.0} {:>12.0} {:>10}",
            f.name, f.median_ns, f.p999_ns, f.worst_ns, f.iterations
        );
    }
    println!("timer overhead (in every worst case): {overhead:.0} ns; medians over batches of {BATCH} calls");
    if !cfg!(feature = "peers") {
        println!(
            "peers (a generic Levenberg-Marquardt solver, the C interface): not in this build; \
             cargo run --release --features peers -- bench"
        );
    }
    for (ours, peer) in [("newton_warm", "newton_warm_lm_peer"), ("newton_home", "newton_home_lm_peer")] {
        if let (Some(a), Some(b)) = (find(&figs, ours), find(&figs, peer)) {
            println!("{peer} / {ours}: {:.1}x (medians)", b.median_ns / a.median_ns);
        }
    }
    for (a, b) in [
        ("newton_x_warm", "newton_warm"),
        ("newton_x_home", "newton_home"),
        ("feedback_step_ffi", "feedback_step"),
        ("fk_log_one_core", "fk_log_sequential"),
        ("fk_log", "fk_log_sequential"),
    ] {
        if let (Some(x), Some(y)) = (find(&figs, a), find(&figs, b)) {
            println!("{a} / {b}: {:.2} (medians)", x.median_ns / y.median_ns);
        }
    }
    Ok(())
}
