//! Direct kinematics three ways on a smooth motion at the paper's real-time period Ts = 2 ms:
//! Newton's method (eqs. 17–21), the feedforward (eq. 26) and feedback (eq. 35, K = 10)
//! estimators. Run with `cargo run --example 02_direct_kinematics`.

use parakin::Robot;
use parakin::direct::{
    DirectKinematics, Feedback, FeedbackOptions, Feedforward, FeedforwardOptions, Newton, NewtonOptions,
    Sample,
};
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

fn main() -> Result<(), parakin::Error> {
    // shared by the three estimators (each holds an `Arc`, no copy)
    let robot = std::sync::Arc::new(Robot::builtin("paper").expect("built in"));
    let ts = 0.002;
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let mut ff = Feedforward::new(robot.clone(), FeedforwardOptions { ts, ..Default::default() })?;
    let mut fb = Feedback::new(robot.clone(), FeedbackOptions { ts, ..Default::default() })?;
    let x0 = circle_motion(&robot, 0.08, 2.0, 0.0).0;
    let q0 = inverse_kinematics(&robot, &x0)?.q1();
    let mut worst = [0.0f64; 3];
    let estimators: [&mut dyn DirectKinematics; 3] = [&mut newton, &mut ff, &mut fb];
    for (e, w) in estimators.into_iter().zip(worst.iter_mut()) {
        e.reset(x0, &q0);
        for k in 1..=3000 {
            let x = circle_motion(&robot, 0.08, 2.0, k as f64 * ts).0;
            let q = inverse_kinematics(&robot, &x)?.q1();
            let status = e.step(&Sample { q: &q, dq: None, ddq: None, desired: Some(x), missed: 0 });
            assert!(status.is_ok(), "{status}");
            *w = w.max((e.pose() - x).norm());
        }
        println!("{:<12} worst |x - x_true| over 6 s: {:.3e}", e.name(), w);
    }
    Ok(())
}
