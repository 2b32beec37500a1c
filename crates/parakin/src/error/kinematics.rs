//! A pose the kinematics cannot take: out of a leg's reach, at or near a singularity, or a linear system without a unique solution: [`KinematicsError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::ErrorKind;

/// Why a pose the kinematics cannot take: out of a leg's reach, at or near a singularity, or a linear system without a unique solution, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum KinematicsError {
    /// A pose is out of reach of a leg (inverse kinematics has no solution).
    #[error(
        "leg {leg} cannot reach the pose: base-to-platform-joint distance {distance:.6} m is {} m {side} the arm range [{min_reach:.6}, {max_reach:.6}] m",
        Shortfall(*.shortfall)
    )]
    Unreachable {
        /// Leg number, 1-based.
        leg: usize,
        /// |C_i - A_i| \[m\].
        distance: f64,
        /// By how much the distance lies outside the reachable range \[m\].
        shortfall: f64,
        /// "beyond" (too far) or "short of" (too close to the base).
        side: &'static str,
        /// |l1 - l2| \[m\].
        min_reach: f64,
        /// l1 + l2 \[m\].
        max_reach: f64,
    },
    /// A leg is exactly at its serial singularity, where J1 is undefined.
    #[error("leg {leg} is at its serial singularity (arms aligned): the Jacobian J1 is undefined")]
    SerialSingular {
        /// Leg number, 1-based.
        leg: usize,
    },
    /// A pose is closer to a singularity than allowed.
    #[error("condition number {condition:.1} exceeds the limit {limit} (too close to a singularity)")]
    IllConditioned {
        /// The condition number of the scaled J1.
        condition: f64,
        /// The configured limit.
        limit: f64,
    },
    /// A linear system without a unique solution: the reduced mass matrix of eq. (2), J1^T J1 of
    /// the torque distribution, a spline's system.
    #[error("{what} is singular{consequence}")]
    SingularSystem {
        /// Which matrix.
        what: &'static str,
        /// What cannot be done therefore ("" or ": ...").
        consequence: &'static str,
    },
}

impl KinematicsError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::Unreachable { .. } => ErrorKind::Unreachable,
            Self::SerialSingular { .. } | Self::IllConditioned { .. } => ErrorKind::Singular,
            Self::SingularSystem { .. } => ErrorKind::Numerical,
        }
    }
}

/// A leg's shortfall in a message: to the micrometre, as the distances beside it, and below a
/// micrometre in exponent form (`3.2e-9 m`, where `0.000000 m` said nothing).
struct Shortfall(f64);

impl core::fmt::Display for Shortfall {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.0.abs() >= 1e-6 {
            write!(f, "{:.6}", self.0)
        } else {
            write!(f, "{}", super::Readable(self.0))
        }
    }
}
