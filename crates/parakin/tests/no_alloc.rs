//! The real-time paths allocate nothing: a counting global allocator watches the estimator steps
//! and Newton solves (issue 3). Only the allocations of the thread that runs the test are
//! counted (the test harness's own threads may allocate at any time).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use parakin::direct::*;
use parakin::kinematics::{inverse_kinematics, inverse_kinematics_into};
use parakin::{Pose, Robot};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted.
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTING.with(std::cell::Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

// SAFETY: forwards to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_and_solves_allocate_nothing() {
    for name in ["paper", "paper3", "ring8"] {
        let robot = Robot::builtin(name).unwrap();
        let n = robot.n_legs();
        // Everything allocated up front.
        let poses: Vec<Pose> = (0..500)
            .map(|k| {
                let t = k as f64 * 0.002;
                robot.home() + Pose::new(0.05 * (3.0 * t).sin(), 0.04 * (2.0 * t).cos() - 0.04, 0.2 * t.sin())
            })
            .collect();
        let qs: Vec<Vec<f64>> = poses.iter().map(|x| inverse_kinematics(&robot, x).unwrap().q1()).collect();
        let mut qbuf = vec![0.0; n];
        let dq = vec![0.01; n];
        let ddq = vec![0.0; n];
        let mut nan = qs[0].clone();
        nan[0] = f64::NAN;
        let mut fb = Feedback::new(robot.clone(), FeedbackOptions::default()).unwrap();
        let mut fbc =
            Feedback::new(robot.clone(), FeedbackOptions { compensate_lead: true, ..Default::default() })
                .unwrap();
        let mut ff = Feedforward::new(robot.clone(), FeedforwardOptions::default()).unwrap();
        let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
        let mut reduced = NewtonReduced::new(robot.clone(), NewtonOptions::default());
        for e in [&mut fb as &mut dyn DirectKinematics, &mut fbc, &mut ff, &mut newton, &mut reduced] {
            e.reset(poses[0], &qs[0]);
        }
        let mut fdi = (n > 3).then(|| FaultTolerant::new(robot.clone(), FdiOptions::default()).unwrap());
        if let Some(f) = fdi.as_mut() {
            f.reset(poses[0], &qs[0]);
        }
        let mut faulty = qs[0].clone();

        COUNTING.with(|c| c.set(true));
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let mut ok = 0usize;
        for (x, q) in poses.iter().zip(&qs).skip(1) {
            let s = Sample { q, dq: None, ddq: None, desired: Some(*x), missed: 0 };
            let sv = Sample { q, dq: Some(&dq), ddq: Some(&ddq), desired: Some(*x), missed: 0 };
            for e in [&mut fb as &mut dyn DirectKinematics, &mut fbc, &mut ff, &mut reduced] {
                ok += usize::from(e.step(&s).is_ok());
            }
            ok += usize::from(newton.step(&sv).is_ok());
            ok += usize::from(newton.solve(q, &robot.home()).status.is_ok());
            ok += usize::from(reduced.solve(q, &robot.home()).status.is_ok());
            ok += usize::from(inverse_kinematics_into(&robot, x, &mut qbuf).is_ok());
            // the per-sample conditioning column of `fk`
            ok += usize::from(parakin::kinematics::condition_number(&robot, x).is_ok_and(f64::is_finite));
            ok += usize::from(parakin::kinematics::condition_at_most(&robot, x, 1e9).is_ok_and(|b| b));
            // The fault path too.
            let bad = Sample { q: &nan, ..s };
            ok += usize::from(!fb.step(&bad).is_ok());
            // Fault detection and isolation, with a jump on drive 1 half way.
            if let Some(f) = fdi.as_mut() {
                faulty.copy_from_slice(q);
                if x.x != poses[0].x && ok > 2000 {
                    faulty[0] += 0.1;
                }
                ok += usize::from(f.step(&Sample { q: &faulty, ..s }).updated());
                // and a dead encoder on the isolated drive (its NaN isolated, not held)
                if ok > 2000 {
                    faulty[0] = f64::NAN;
                    let dead = f.step(&Sample { q: &faulty, ..s });
                    assert!(dead.updated(), "{name}: {dead:?}");
                }
            }
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        COUNTING.with(|c| c.set(false));
        assert_eq!(after - before, 0, "{name}: {} allocations in the real-time loop", after - before);
        assert_eq!(ok, 499 * if n > 3 { 12 } else { 11 }, "{name}: every step succeeded");
        if let Some(f) = &fdi {
            assert_eq!(f.state().isolated, Some(0), "{name}: the jump was isolated");
        }
    }
}

/// The controllers' steps (PD, computed torque with both distributions), the saturation, the
/// inverse dynamics behind them and the plant's RK4 step allocate nothing either (issue 13).
#[test]
fn controllers_and_dynamics_allocate_nothing() {
    use parakin::control::{ComputedTorque, Control, ControlInput, Desired, Pd, Saturation};
    use parakin::dynamics::{Distribution, Dynamics, State, rk4_step};
    use std::sync::Arc;
    for name in ["paper", "paper3", "ring8"] {
        let robot = Arc::new(Robot::builtin(name).unwrap());
        let n = robot.n_legs();
        let poses: Vec<Pose> = (0..200)
            .map(|k| {
                let t = k as f64 * 0.002;
                robot.home() + Pose::new(0.03 * (3.0 * t).sin(), 0.02 * (2.0 * t).cos() - 0.02, 0.1 * t.sin())
            })
            .collect();
        let qs: Vec<Vec<f64>> = poses.iter().map(|x| inverse_kinematics(&robot, x).unwrap().q1()).collect();
        let dq = vec![0.01; n];
        let mut u = vec![0.0; n];
        let mut q_dead = vec![0.0; n];
        let mut pd = Pd::new(robot.clone(), 150.0, 6.0);
        let mut ct = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::MinimumNorm);
        let mut ctp = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::Preloaded(0.5));
        let mut cto = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::Optimal);
        let mut ctb = ComputedTorque::new(robot.clone(), 400.0, 40.0, Distribution::BacklashFree(0.5));
        let mut limits = Saturation::new(&robot);
        let dynamics = Dynamics::new(robot.clone());
        let mut state = State { pose: poses[0], velocity: Pose::zeros() };
        for c in [&mut pd as &mut dyn Control, &mut ct, &mut ctp, &mut cto, &mut ctb] {
            c.reset();
        }

        COUNTING.with(|c| c.set(true));
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let mut ok = 0usize;
        for (k, (x, q)) in poses.iter().zip(&qs).enumerate().skip(1) {
            let desired =
                Desired { pose: *x, velocity: Pose::new(0.01, 0.0, 0.0), acceleration: Pose::zeros() };
            let input = ControlInput { desired, q, dq: &dq, estimate: poses[k - 1] };
            for c in [&mut pd as &mut dyn Control, &mut ct, &mut ctp, &mut cto, &mut ctb] {
                ok += usize::from(c.step(&input, &mut u).is_ok());
                limits.apply(&mut u);
            }
            // a dead encoder on drive 1: computed torque goes on from the other drives' rows
            // (`pose_velocity_seen`), or holds on the three-drive robot
            q_dead.copy_from_slice(q);
            q_dead[0] = f64::NAN;
            let dead = ControlInput { q: &q_dead, ..input };
            ok += usize::from(ct.step(&dead, &mut u).is_ok() && ct.held() == (n == 3));
            if let Ok(next) = rk4_step(&dynamics, &state, &u, 0.0002) {
                state = next;
                ok += 1;
            }
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        COUNTING.with(|c| c.set(false));
        assert_eq!(after - before, 0, "{name}: {} allocations in the control loop", after - before);
        assert_eq!(ok, 199 * 7, "{name}: every step succeeded");
    }
}
