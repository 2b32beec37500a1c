//! # parakin
//!
//! Kinematics and direct kinematics for the path control of planar, redundantly actuated parallel
//! robots, after Böhm, Belda and Valášek, "The Direct Kinematics for Path Control of Redundant
//! Parallel Robots". The conventions (units, frames, elbow signs) are those of docs/formats.md#conventions.
//!
//! - [`model`]: the validated, immutable [`Robot`] and its file form.
//! - [`kinematics`]: inverse kinematics (eq. 22), J1 (eq. 23), loop closure (eq. 16) and its
//!   Jacobians, singularity measures.
//! - [`direct`]: direct kinematics — Newton's method (eqs. 17–21), the feedforward (eq. 26) and
//!   feedback (eq. 35) estimators behind one [`direct::DirectKinematics`] trait.
//!
//! ```
//! use parakin::{Robot, Pose, kinematics::inverse_kinematics, direct::{Newton, NewtonOptions}};
//! let robot = Robot::builtin("paper").unwrap();
//! let x = Pose::new(0.55, 0.45, 0.2);
//! let q1 = inverse_kinematics(&robot, &x).unwrap().q1();
//! let mut newton = Newton::new(&robot, NewtonOptions::default());
//! let report = newton.solve(&q1, &robot.home());
//! assert!(report.status.is_ok());
//! assert!((newton.pose() - x).norm() < 1e-12);
//! ```
//!
//! The library does mathematics only; files, plots and the command line live in `parakin-cli`.

#![deny(missing_docs)]
#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

mod prelude;

pub mod direct;
#[cfg(feature = "std")]
pub mod dynamics;
pub mod error;
pub mod kinematics;
pub mod math;
pub mod model;
#[cfg(feature = "std")]
pub mod simulation;
pub mod trajectory;

pub use error::{Error, Result};
pub use math::{Pose, Real};
pub use model::Robot;
