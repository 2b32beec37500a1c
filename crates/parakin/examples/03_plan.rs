//! Plans the paper's Fig. 7 demo path at Ts = 0.02 s and checks it against the `paper` robot.
//! Run with `cargo run --example 03_plan`.

use parakin::Robot;
use parakin::checks::{RobotCheck, check_robot};
use parakin::trajectory::{Plan, demo_path};

fn main() -> Result<(), parakin::Error> {
    let path = demo_path();
    let plan = Plan::new(&path, 0.02)?;
    let samples = plan.samples();
    println!("length {:.4} m, duration {:.2} s, {} samples", plan.length(), plan.duration(), samples.len());
    let sum = &plan.summary;
    println!(
        "{} polynomial pieces, largest jerk {:.3} m/s^3, {} jumps of the normal acceleration",
        sum.pieces, sum.max_jerk, sum.jump_count
    );
    let peak = samples.iter().map(|s| s.velocity.xy().norm()).fold(0.0, f64::max);
    println!("peak speed {peak:.4} m/s");
    let robot = Robot::builtin("paper").expect("built in");
    let report = check_robot(robot, &samples, plan.ts, &RobotCheck::default())?;
    println!("worst condition {:.2} at t = {:.2} s", report.worst_condition.0, report.worst_condition.1);
    println!("peak drive speeds {:?} rad/s", report.max_drive_speed);
    Ok(())
}
