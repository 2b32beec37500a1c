//! The dynamics model (the paper's §2): the multibody DAE of eq. (1), its reduction to the ODE of
//! eq. (2) in the independent coordinates y = (x, y, psi) of the platform, the state form of
//! eq. (3), its linearisation, inverse dynamics with the redundant drive, and integration.
//!
//! Bodies: the platform and, per leg, the driven (proximal) arm and the distal arm, each a rigid
//! body in the plane. Physical coordinates s = [x_P, y_P, theta_P, (x_1i, y_1i, theta_1i, x_2i,
//! y_2i, theta_2i) for each leg i] are the centre-of-mass positions and angles (3 + 6n values).
//! M = diag(m, m, J) per body, with the drive's rotor inertia added to the proximal arm's angle
//! (both turn with q_i). T maps drive torque u_i onto theta_1i; g holds in-plane gravity on every
//! centre of mass and the viscous drive friction -b_i q_i'. R = ds/dy (s' = R y') and the bias
//! R' y' (s'' at y'' = 0) are computed body by body from the kinematics (`body.rs`); the constraint
//! equations f(s) = 0 and their Jacobian Phi_s (for the DAE of eq. 1) are in `dae.rs`.
//!
//! Entry points: [`Dynamics::new`], [`Dynamics::forward`] (eq. 2), [`Dynamics::inverse`],
//! [`Dynamics::state_derivative`] (eq. 3), [`Dynamics::linearize`], [`Dynamics::kinetic_energy`],
//! [`Dynamics::torque_caps`] (what the drives allow along a path: the zonotope of their wrenches),
//! and [`rk4_step`].

mod body;
mod capacity;
pub mod dae;
mod integrate;

pub use body::{BodyMotion, Distribution, Dynamics, State};
pub use capacity::{CapsFault, TorqueCaps};
pub use integrate::rk4_step;
