//! A robot (file or values) that is not a valid robot: [`ModelError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::{Error, ErrorKind, SyntaxError, leg_prefix, short};

/// Why a robot (file or values) that is not a valid robot, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// The robot file is not valid TOML or does not have the expected shape: where (line and
    /// column where the parser knows them), and what.
    #[error("{0}")]
    RobotFile(Box<SyntaxError>),
    /// A robot has fewer than three legs.
    #[error("a planar parallel robot needs at least 3 legs, this one has {legs}")]
    TooFewLegs {
        /// Number of legs found.
        legs: usize,
    },
    /// A length, mass or inertia that must be positive is not.
    #[error("{}{name} must be positive and finite, got {}", leg_prefix(*leg), short(*value))]
    NonPositive {
        /// Leg number, 1-based (`None` for the platform and the robot as a whole).
        leg: Option<usize>,
        /// The key that is wrong.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value that must be finite (or non-negative) is not.
    #[error("{what} must be finite{extra}, got {}", short(*value))]
    NotFinite {
        /// Which value.
        what: String,
        /// ", and non-negative" or "".
        extra: &'static str,
        /// Its value.
        value: f64,
    },
    /// The elbow (working mode) is neither +1 nor -1.
    #[error("leg {leg}: elbow must be +1 or -1, got {value}")]
    Elbow {
        /// Leg number, 1-based.
        leg: usize,
        /// The value found.
        value: i64,
    },
    /// Two legs share a base joint.
    #[error("legs {first} and {second} have coincident base joints at ({x}, {y})")]
    CoincidentBases {
        /// First leg, 1-based.
        first: usize,
        /// Second leg, 1-based.
        second: usize,
        /// Base x \[m\].
        x: f64,
        /// Base y \[m\].
        y: f64,
    },
    /// The home pose does not assemble.
    #[error("home pose ({x}, {y}, {psi}) does not assemble: {source}")]
    HomeDoesNotAssemble {
        /// Home x \[m\].
        x: f64,
        /// Home y \[m\].
        y: f64,
        /// Home psi \[rad\].
        psi: f64,
        /// Why.
        source: Box<Error>,
    },
    /// A platform whose joints all coincide with its reference point E.
    #[error("all platform joints coincide with E: the platform's orientation psi is not determined")]
    DegeneratePlatform,
}

impl ModelError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Robot
    }
}
