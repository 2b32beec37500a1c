//! An argument of the wrong shape, value or name: [`InputError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::ErrorKind;

/// Why an argument of the wrong shape, value or name, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum InputError {
    /// A pose or other input contains NaN or infinity.
    #[error("{what} is not finite")]
    NonFiniteInput {
        /// Which input.
        what: &'static str,
    },
    /// A slice has the wrong length for this robot.
    #[error("{what} has {got} entries, the robot has {legs} legs")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// Number of legs.
        legs: usize,
    },
    /// A name (of a method, a kind) that is not one of the known ones.
    #[error("{what} `{name}`{expected}")]
    UnknownName {
        /// What was named: "estimator method", "controller.kind", ...
        what: &'static str,
        /// The name given.
        name: String,
        /// The known names, with their separator (": a, b or c" or " (a, b, c)").
        expected: &'static str,
    },
}

impl InputError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::NonFiniteInput { .. } => ErrorKind::NonFinite,
            Self::Dimension { .. } | Self::UnknownName { .. } => ErrorKind::Input,
        }
    }
}
