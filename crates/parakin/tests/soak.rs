//! Soak (issue 8): the feedback estimator stepped for a long time on a looping path; the error
//! stays bounded and memory does not grow (no allocation at all after the start). Short by
//! default; `PARAKIN_SOAK_STEPS=100000000` runs the 10^8 steps (about 55 h of robot time at
//! 2 ms), which takes minutes in release mode.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use parakin::Robot;
use parakin::direct::{DirectKinematics, Feedback, FeedbackOptions, Sample};
use parakin::kinematics::inverse_kinematics_into;
use parakin::model::samples::circle_motion;

struct Counting;
static BYTES: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

// SAFETY: forwards to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(std::cell::Cell::get) {
            BYTES.fetch_add(layout.size(), Ordering::SeqCst);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn feedback_soak_stays_bounded() {
    let steps: u64 = std::env::var("PARAKIN_SOAK_STEPS").ok().and_then(|v| v.parse().ok()).unwrap_or(200_000);
    let robot = Robot::builtin("paper").unwrap();
    let ts = 0.002;
    // A closed loop path: the circle motion repeats every lcm of its periods; use its rate 2 rad/s
    // and the psi trend 0.7 rad/s, and evaluate t modulo 2 pi * 10 (both periods divide it).
    let period = std::f64::consts::TAU * 10.0;
    let mut fb = Feedback::new(robot.clone(), FeedbackOptions { ts, ..Default::default() }).unwrap();
    let mut q = vec![0.0; 4];
    let x0 = circle_motion(&robot, 0.08, 2.0, 0.0).0;
    inverse_kinematics_into(&robot, &x0, &mut q).unwrap();
    fb.reset(x0, &q);
    let mut worst: f64 = 0.0;
    let mut worst_last_half: f64 = 0.0;
    let mut worst_first_half: f64 = 0.0;
    COUNTING.with(|c| c.set(true));
    for k in 1..=steps {
        let t = (k as f64 * ts) % period;
        let x = circle_motion(&robot, 0.08, 2.0, t).0;
        inverse_kinematics_into(&robot, &x, &mut q).unwrap();
        assert!(fb.step(&Sample { q: &q, ..Default::default() }).is_ok(), "step {k}");
        let e = (fb.pose() - x).norm();
        worst = worst.max(e);
        if k > steps / 2 {
            worst_last_half = worst_last_half.max(e);
        } else if k > steps / 10 {
            worst_first_half = worst_first_half.max(e);
        }
    }
    COUNTING.with(|c| c.set(false));
    eprintln!("soak: {steps} steps, worst error {worst:e}, in the second half {worst_last_half:e}");
    assert_eq!(BYTES.load(Ordering::SeqCst), 0, "memory allocated during the soak");
    // Bounded: the one-sample lead of eq. (35) (0.16 m/s x 2 ms = 0.32 mm) plus the orientation
    // and the transient; and no growth: after the start-up tenth, the second half's worst error is
    // within 10 % of the first half's (the path repeats, so a drift would show).
    assert!(worst < 1e-3, "{worst}");
    assert!(worst_last_half <= 1.1 * worst_first_half + 1e-9, "{worst_last_half} vs {worst_first_half}");
    assert!(fb.pose().iter().all(|v| v.is_finite()));
}
