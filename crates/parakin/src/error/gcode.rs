//! A G-code program that cannot be followed or placed: [`GcodeError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::{ErrorKind, OutOfReach};

/// Why a G-code program that cannot be followed or placed, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum GcodeError {
    /// A G-code program with lines that cannot be followed: each as "line N: why", one per line
    /// (the first 20; `count` is the number of them all).
    #[error("{message}")]
    Program {
        /// How many lines were refused.
        count: usize,
        /// "line 3: ...\nline 9: ...".
        message: String,
    },
    /// A placed G-code program whose toolpath leaves the robot's reach (the first such point).
    #[error("{}", .0.describe("`origin`", "`scale`"))]
    OutOfReach(Box<OutOfReach>),
    /// A G-code placement (origin, start pose) that is not finite.
    #[error("the origin and the start pose must be finite")]
    NonFinitePlacement,
    /// A G-code placement that is not usable.
    #[error("scale must be positive, got {scale}")]
    Scale {
        /// The scale given.
        scale: f64,
    },
}

impl GcodeError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Gcode
    }
}
