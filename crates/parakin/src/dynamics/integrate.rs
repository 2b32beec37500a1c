//! Fixed-step integration of eq. (3): the classical fourth-order Runge–Kutta method.
//!
//! Accuracy: the global error is O(h^4). With the step the simulation uses by default (Ts / 10:
//! 0.2 ms at Ts = 2 ms) the kinetic energy of the unforced, frictionless `paper` robot drifts by
//! less than 1e-9 of itself per second of motion (tested), which bounds the pose error far below
//! the encoder resolution. Because eq. (2) is an ODE in the independent coordinates, there is no
//! constraint drift to stabilise: the arms are recomputed from y by inverse kinematics.

use super::body::{Dynamics, State};
use crate::error::Result;
use crate::math::Real;

/// One RK4 step of length `h` \[s\] with the torques `u` held.
pub fn rk4_step(dynamics: &Dynamics, x: &State, u: &[Real], h: Real) -> Result<State> {
    let add = |a: &State, k: &State, f: Real| State {
        pose: a.pose + k.pose * f,
        velocity: a.velocity + k.velocity * f,
    };
    let k1 = dynamics.state_derivative(x, u)?;
    let k2 = dynamics.state_derivative(&add(x, &k1, h / 2.0), u)?;
    let k3 = dynamics.state_derivative(&add(x, &k2, h / 2.0), u)?;
    let k4 = dynamics.state_derivative(&add(x, &k3, h), u)?;
    Ok(State {
        pose: x.pose + (k1.pose + (k2.pose + k3.pose) * 2.0 + k4.pose) * (h / 6.0),
        velocity: x.velocity + (k1.velocity + (k2.velocity + k3.velocity) * 2.0 + k4.velocity) * (h / 6.0),
    })
}
