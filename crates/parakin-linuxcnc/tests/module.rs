//! The module's Rust half without LinuxCNC: its inverse and forward kinematics against
//! parakin's, its fault isolation of a step on one joint, LinuxCNC's units, and no allocation
//! in a servo period.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use parakin::direct::{Newton, NewtonOptions};
use parakin::kinematics::inverse_kinematics;
use parakin::{Pose, Robot};
use parakin_linuxcnc::{DEG, Fault, Kins, MM};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local!(static COUNT: std::cell::Cell<bool> = const { std::cell::Cell::new(false) });

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNT.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        // SAFETY: the caller's contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn circle(k: usize) -> [f64; 3] {
    let t = k as f64 * 0.001;
    [500.0 + 40.0 * (2.0 * t).cos(), 500.0 + 40.0 * (2.0 * t).sin(), 10.0 * t.sin()]
}

/// The joints of a pose are parakin's inverse kinematics in degrees, each within 180 degrees of
/// its home angle; the forward kinematics of them, warm-started, gives the pose back (1e-9 mm);
/// an unreachable pose and a singular set of joints are errors, the caller's pose left as it was.
#[test]
fn inverse_and_forward_are_parakins_in_linuxcncs_units() {
    let robot = Robot::builtin("paper").unwrap();
    let mut kins = Kins::new(robot.clone(), 0.001, 65536).unwrap();
    let home = inverse_kinematics(&robot, &robot.home()).unwrap().q1();
    let mut q = [0.0; 4];
    let mut w = kins.home();
    for k in 0..2000 {
        let p = circle(k);
        kins.inverse(&p, &mut q).unwrap();
        let ours = inverse_kinematics(&robot, &Pose::new(p[0] / MM, p[1] / MM, p[2] / DEG)).unwrap().q1();
        for i in 0..4 {
            let d = (q[i] / DEG - ours[i]).rem_euclid(std::f64::consts::TAU);
            assert!(d.min(std::f64::consts::TAU - d) < 1e-12, "{k}: {q:?} against {ours:?}");
            assert!((q[i] - home[i] * DEG).abs() <= 180.0);
        }
        kins.forward(&q, &mut w).unwrap();
        for c in 0..3 {
            assert!((w[c] - p[c]).abs() < 1e-9, "{k}: {w:?} against {p:?}");
        }
    }
    assert_eq!(kins.inverse(&[2000.0, 500.0, 0.0], &mut q), Err(Fault::Unreachable));
    // joints that disagree (one off by 0.3 rad): no made-up pose
    let mut w = kins.home();
    kins.inverse(&w.clone(), &mut q).unwrap();
    q[1] += 0.3 * DEG;
    let before = w;
    assert_eq!(kins.forward(&q, &mut w), Err(Fault::Inconsistent));
    assert_eq!(w, before);
    assert_eq!(kins.forward(&[f64::NAN, 0.0, 0.0, 0.0], &mut w), Err(Fault::NonFinite));
}

/// A step of 0.05 rad on one joint's feedback: isolated at its first period, the estimate from
/// the other three within 1e-9 of the pose; with consistent joints the estimate is the
/// least-squares pose that Newton's method gives.
#[test]
fn a_step_on_one_joint_is_isolated_at_once() {
    let robot = Robot::builtin("paper").unwrap();
    for joint in 0..4 {
        let mut kins = Kins::new(robot.clone(), 0.001, 65536).unwrap();
        let mut newton = Newton::new(std::sync::Arc::new(robot.clone()), NewtonOptions::default());
        let mut q = [0.0; 4];
        for k in 0..600 {
            let p = circle(k);
            kins.inverse(&p, &mut q).unwrap();
            let mut fb = q;
            if k >= 300 {
                fb[joint] += 0.05 * DEG;
            }
            let r = kins.fdi(&fb).unwrap();
            if k < 300 {
                assert_eq!(r.status, 0, "{k}");
                let rad: Vec<f64> = fb.iter().map(|v| v / DEG).collect();
                newton.solve(&rad, &Pose::new(p[0] / MM, p[1] / MM, p[2] / DEG));
                let x = newton.pose();
                assert!((r.pose[0] - x.x * MM).abs() < 1e-9 && (r.pose[2] - x.z * DEG).abs() < 1e-9);
            } else {
                assert_eq!(r.isolated, joint as i32 + 1, "{k}: {r:?}");
                for c in 0..3 {
                    assert!((r.pose[c] - p[c]).abs() < 1e-9, "{k}: {:?} against {p:?}", r.pose);
                }
            }
        }
    }
}

/// A servo period (the inverse kinematics, the forward kinematics and the fault detector) allocates
/// nothing.
#[test]
fn a_servo_period_allocates_nothing() {
    let robot = Robot::builtin("paper").unwrap();
    let mut kins = Kins::new(robot, 0.001, 65536).unwrap();
    let mut q = [0.0; 4];
    let mut w = kins.home();
    kins.inverse(&circle(0), &mut q).unwrap();
    kins.fdi(&q).unwrap();
    COUNT.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 1..1000 {
        kins.inverse(&circle(k), &mut q).unwrap();
        kins.forward(&q, &mut w).unwrap();
        let mut fb = q;
        if k > 500 {
            fb[1] += 3.0;
        }
        kins.fdi(&fb).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNT.with(|c| c.set(false));
    assert_eq!(after - before, 0);
}
