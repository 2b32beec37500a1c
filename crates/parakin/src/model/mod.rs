//! The robot model: legs, platform, dynamics parameters, the robot file and the built-in robots.
//!
//! Naming: [`Robot`] is the validated, immutable model; [`RobotFile`] is its serde form (docs/formats.md#robot-file).
//! Entry points: [`Robot::builtin`], [`Robot::from_toml_str`], [`Robot::from_file`],
//! [`Robot::to_toml`]; [`samples`] holds the robots shared by tests, examples and benches.

#[cfg(feature = "std")]
mod file;
pub(crate) mod robot;
pub mod samples;

#[cfg(feature = "std")]
pub use file::{LegEntry, PlatformEntry, RobotFile};
pub(crate) use robot::Robot;
pub use robot::{Elbow, Leg, LegDynamics, PlatformDynamics};
