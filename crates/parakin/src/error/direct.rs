//! An estimator that cannot be built: its options, gains or robot: [`DirectError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::{ErrorKind, short};

/// Why an estimator that cannot be built: its options, gains or robot, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DirectError {
    /// An estimator gain is outside its stability bound.
    #[error(
        "feedback gain k{drive} = {} is outside the stability bound 0 <= k < 2/Ts = {} (Ts = {} s)",
        short(*.gain),
        short(*.bound),
        short(*.ts)
    )]
    GainOutOfBounds {
        /// Drive number, 1-based.
        drive: usize,
        /// The gain \[1/s\].
        gain: f64,
        /// 2/Ts \[1/s\].
        bound: f64,
        /// Sampling period \[s\].
        ts: f64,
    },
    /// A sampling period Ts that is not a positive number of seconds.
    #[error("the sampling period Ts must be positive{}, got {ts}", if *.finite { " and finite" } else { "" })]
    SamplingPeriod {
        /// The period given \[s\].
        ts: f64,
        /// Whether the message says "and finite" (the estimators' wording; the planner's omits it).
        finite: bool,
    },
    /// An estimator's plausible drive step that is not positive.
    #[error("max_drive_step must be positive, got {}", short(*value))]
    MaxDriveStep {
        /// The value given \[rad\].
        value: f64,
    },
    /// Fault isolation on a robot without a redundant drive.
    #[error("fault isolation needs a redundant robot (n > 3), this one has {legs} legs")]
    NotRedundant {
        /// The robot's legs.
        legs: usize,
    },
    /// Fault-detection options out of range.
    #[error("FDI options: margin and ts must be positive, the tolerance non-negative")]
    FdiOptions {
        /// The margin on the bound.
        margin: f64,
        /// The sampling period \[s\].
        ts: f64,
        /// The calibration tolerance \[m\].
        tolerance: f64,
    },
    /// An estimator's options refused (a method given options it does not take, a value out of
    /// range).
    #[error("{0}")]
    Option(OptionError),
}

impl DirectError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::GainOutOfBounds { .. } => ErrorKind::StabilityBound,
            _ => ErrorKind::Estimator,
        }
    }
}

/// An estimator option, by what it sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Opt {
    /// The sampling period Ts \[s\].
    Ts,
    /// The feedback gain K of eq. (35).
    Gain,
    /// Newton's step tolerance.
    Epsilon,
    /// Newton's iteration limit.
    MaxIterations,
    /// The feedback estimator's lead compensation.
    CompensateLead,
    /// The feedback and feedforward estimators' plausible drive step.
    MaxDriveStep,
    /// `newton-fdi`'s encoder counts per revolution.
    Counts,
    /// `newton-fdi`'s calibration tolerance.
    CalibrationTolerance,
    /// The largest condition number of J1 a good sample may have.
    MaxCondition,
}

impl Opt {
    /// The option's name in the API and the files: `max_iterations`. The command line's flag is
    /// the same words with hyphens (`--max-iterations`).
    #[must_use]
    pub const fn key(self) -> &'static str {
        match self {
            Opt::Ts => "ts",
            Opt::Gain => "gain",
            Opt::Epsilon => "epsilon",
            Opt::MaxIterations => "max_iterations",
            Opt::CompensateLead => "compensate_lead",
            Opt::MaxDriveStep => "max_drive_step",
            Opt::Counts => "counts",
            Opt::CalibrationTolerance => "calibration_tolerance",
            Opt::MaxCondition => "max_condition",
        }
    }
}

/// Why an estimator's options were refused.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum OptionError {
    /// Options given to a method that does not take them.
    NotTaken {
        /// The options (one family: Newton's two, `newton-fdi`'s two, ...).
        options: &'static [Opt],
        /// The method named.
        method: &'static str,
    },
    /// A value out of its range.
    OutOfRange {
        /// The option.
        option: Opt,
        /// Its value.
        value: f64,
    },
    /// `max_iterations = 0`.
    NoIterations,
    /// A method that needs the sampling period, without it.
    NeedsTs {
        /// The method.
        method: &'static str,
    },
    /// A per-drive gain with a number of values that is neither one nor the robot's drives.
    GainCount {
        /// Values given.
        got: usize,
        /// The robot's drives.
        drives: usize,
    },
}

impl OptionError {
    /// The message, with each option called by `name` (the API's [`Opt::key`] in `Display`).
    #[must_use]
    pub fn describe(&self, name: impl Fn(Opt) -> String) -> String {
        match self {
            OptionError::NotTaken { options, method } => {
                let names: Vec<String> = options.iter().map(|&o| name(o)).collect();
                let names = names.join(" and ");
                match options.first() {
                    Some(Opt::Epsilon) => {
                        format!("{names} are Newton's (newton, newton-x); method {method} takes neither")
                    }
                    Some(Opt::MaxDriveStep) => format!(
                        "{names} is the feedback and feedforward estimators' (method {method} solves each sample on its own; newton-fdi isolates a drive that jumps)"
                    ),
                    Some(Opt::Counts) => {
                        format!("{names} set newton-fdi's threshold; method {method} has none")
                    }
                    Some(Opt::Gain) => {
                        format!("{names} is the feedback estimator's (eq. 35); method {method} takes none")
                    }
                    Some(Opt::CompensateLead) => {
                        format!("{names} is the feedback estimator's; method {method} has no lead")
                    }
                    _ => format!("method {method} does not take {names}"),
                }
            }
            OptionError::OutOfRange { option, value } => {
                let what = match option {
                    Opt::Ts => "must be a positive number of seconds",
                    Opt::Epsilon => "must be positive",
                    Opt::MaxDriveStep => "must be a positive angle [rad]",
                    Opt::CalibrationTolerance => "must be a non-negative length [m]",
                    Opt::MaxCondition => "must be above 1 (a condition number)",
                    _ => "is out of range",
                };
                format!("{} {what}, got {value}", name(*option))
            }
            OptionError::NoIterations => format!("{} must be at least 1", name(Opt::MaxIterations)),
            OptionError::NeedsTs { method } => {
                format!("method {method} needs {}, the sampling period [s]", name(Opt::Ts))
            }
            OptionError::GainCount { got, drives } => format!(
                "{} has {got} values: give one (K = k I) or one per drive ({drives})",
                name(Opt::Gain)
            ),
        }
    }
}

impl core::fmt::Display for OptionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.describe(|o| o.key().into()))
    }
}

impl core::error::Error for OptionError {}
