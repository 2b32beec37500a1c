//! A G-code program that cannot be followed or placed: [`GcodeError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::{ErrorKind, OutOfReach};

/// Why a G-code program that cannot be followed or placed, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum GcodeError {
    /// A G-code program with lines that cannot be followed: each as "line N: why", one per line
    /// (the first 20, then "... and N more").
    #[error("{}", program_lines(.refused, *.more))]
    Program {
        /// The refused lines listed (the first 20).
        refused: Vec<RefusedLine>,
        /// How many more were refused.
        more: usize,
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

/// One refusal of a G-code program: the line, and what and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RefusedLine {
    /// Source line, 1-based.
    pub line: usize,
    /// "G81: canned cycles cannot be followed (...)".
    pub message: String,
}

fn program_lines(refused: &[RefusedLine], more: usize) -> String {
    let mut lines: Vec<String> = refused.iter().map(|e| format!("line {}: {}", e.line, e.message)).collect();
    if more > 0 {
        lines.push(format!("... and {more} more"));
    }
    lines.join("\n")
}

impl GcodeError {
    /// How many lines a [`GcodeError::Program`] refused (0 for the other variants).
    #[must_use]
    pub fn refused_count(&self) -> usize {
        match self {
            GcodeError::Program { refused, more } => refused.len() + more,
            _ => 0,
        }
    }

    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Gcode
    }
}
