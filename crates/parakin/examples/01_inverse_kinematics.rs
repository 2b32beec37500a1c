//! Inverse kinematics of the paper's robot: drive angles, elbows, the Jacobian J1 and how well the
//! pose is conditioned. Run with `cargo run --example 01_inverse_kinematics`.

use parakin::kinematics::{conditioning, inverse_kinematics, jacobian};
use parakin::{Pose, Robot};

fn main() -> Result<(), parakin::Error> {
    let robot = Robot::builtin("paper").expect("built in");
    let x = Pose::new(0.55, 0.45, 0.1);
    let ik = inverse_kinematics(&robot, &x)?;
    for (i, leg) in ik.legs.iter().enumerate() {
        println!(
            "leg {}: q = {:+.6} rad, phi = {:+.6} rad, elbow at ({:.4}, {:.4}) m",
            i + 1,
            leg.q,
            leg.phi,
            leg.b.x,
            leg.b.y
        );
    }
    println!("J1 (q1' = J1 x', eq. 23):{}", jacobian(&robot, &x)?);
    let c = conditioning(&robot, &x)?;
    println!(
        "condition number {:.2}, sigma_min {:.3} rad/m, leg sines {:?}",
        c.condition_number, c.sigma_min, c.leg_sine
    );
    // Out of reach is an error naming the leg and the shortfall, never a NaN.
    if let Err(e) = inverse_kinematics(&robot, &Pose::new(1.3, 0.5, 0.0)) {
        println!("(1.3, 0.5, 0): {e}");
    }
    Ok(())
}
