//! A scenario that cannot be run, or a plant driven out of the reach: [`SimulationError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::{Error, ErrorKind, SyntaxError};

/// Why a scenario that cannot be run, or a plant driven out of the reach, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimulationError {
    /// A closed-loop simulation without a desired path.
    #[error("a closed-loop controller needs a path")]
    NoPath,
    /// The plant's state became NaN or infinite in a simulation.
    #[error("the plant's state is no longer finite (unstable control?)")]
    UnstablePlant,
    /// A scenario file whose text is not a scenario file: where, and what is wrong.
    #[error("{0}")]
    Syntax(Box<SyntaxError>),
    /// A scenario whose plant would start out of its reach.
    #[error("start: {whose} ({}, {}, {}) is out of the plant's reach: {source}", .pose[0], .pose[1], .pose[2])]
    StartOutOfReach {
        /// "the start pose", "the path's first pose" or "the robot's home".
        whose: &'static str,
        /// The pose (x, y, psi).
        pose: [f64; 3],
        /// What the plant's inverse kinematics said.
        source: Box<Error>,
    },
    /// A scenario file's value that cannot be used (with its numbers).
    #[error("{0}")]
    ScenarioValue(ScenarioError),
    /// A simulated plant driven where the robot cannot be: out of a leg's reach, or onto a
    /// leg's serial singularity, where neither its encoders nor its dynamics exist (its
    /// controller's gains, its torques or their limits took it there).
    #[error(
        "t = {} s (period {period}): the plant left the robot's reach, driven there by its torques (look at the controller's gains, the torque file or the torque limits): {source}",
        super::Readable(*.t)
    )]
    Plant {
        /// Time of the period \[s\].
        t: f64,
        /// The control period k (t = k Ts).
        period: u64,
        /// What the plant's kinematics or dynamics said.
        source: Box<Error>,
    },
    /// The plant left the robot's reach while the controller held its torques because a drive's
    /// reading was not finite (a dead encoder): the cause is the sensor, not the gains.
    #[error(
        "t = {} s (period {period}): the plant left the robot's reach while the controller held its torques: drive {drive}'s reading has not been finite since t = {} s (a controller holds its torques while it cannot see a drive): {source}",
        super::Readable(*.t), super::Readable(*.since)
    )]
    PlantUnobserved {
        /// Time of the period \[s\].
        t: f64,
        /// The control period k (t = k Ts).
        period: u64,
        /// The drive whose reading is not finite (1-based, the first).
        drive: usize,
        /// Since when its readings have not been finite \[s\].
        since: f64,
        /// What the plant's kinematics or dynamics said.
        source: Box<Error>,
    },
}

impl SimulationError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        ErrorKind::Simulation
    }
}

/// Why a scenario's values cannot be used (docs/scenario.md).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ScenarioError {
    /// `ts` not positive \[s\].
    Ts(f64),
    /// `duration` negative or not finite \[s\].
    Duration(f64),
    /// More control periods (duration / ts) than a run may take.
    TooManyPeriods {
        /// duration / ts, rounded up.
        periods: f64,
        /// The most a run may take.
        max: u64,
    },
    /// The plant's and the model's leg counts differ.
    Legs {
        /// The plant's legs.
        plant: usize,
        /// The model's legs.
        model: usize,
    },
    /// `estimation_ts` not a whole multiple of `ts` \[s\].
    EstimationTs {
        /// `estimation_ts`.
        estimation_ts: f64,
        /// `ts`.
        ts: f64,
    },
    /// Negative or non-finite controller gains.
    Gains {
        /// Kp.
        kp: f64,
        /// Kd.
        kd: f64,
    },
    /// `controller.estimator` out of the `[[estimator]]` list (1-based).
    EstimatorIndex {
        /// The index given.
        index: usize,
        /// The number of `[[estimator]]` tables.
        count: usize,
    },
    /// An open-loop controller without `torques`.
    NoTorques,
    /// A key given where it has no effect (`controller.preload` without the preloaded
    /// distribution).
    Inapplicable {
        /// The key.
        key: &'static str,
        /// Where it applies.
        applies: &'static str,
    },
    /// A `controller.torque_min` that is not a torque of zero or more \[N m\].
    TorqueMin(f64),
    /// A closed-loop scenario without `path`.
    NoPath,
    /// `newton-fdi` on a model without a redundant drive.
    NotRedundant {
        /// The method.
        method: &'static str,
        /// The model's legs.
        legs: usize,
    },
    /// The feedforward estimator without a `path`.
    NoDesired {
        /// The method.
        method: &'static str,
    },
    /// An estimator's options refused when it was built.
    Estimator {
        /// The method.
        method: &'static str,
        /// Why.
        source: Box<Error>,
    },
    /// A per-leg or per-drive list of the wrong length (`calibration.base`, ...).
    Count {
        /// The key.
        key: String,
        /// Its entries.
        got: usize,
        /// The robot's legs or drives.
        legs: usize,
        /// "entries" and "legs", or "values" and "drives".
        drives: bool,
    },
    /// `sensor.noise` negative or not finite \[rad\].
    Noise(f64),
    /// `substeps = 0`.
    Substeps,
    /// `fault.drive` out of 1..=n.
    FaultDrive {
        /// The drive given.
        drive: usize,
        /// The robot's drives.
        drives: usize,
    },
    /// A fault's time or size not finite.
    FaultValues,
    /// A fault that starts after the run's end: it would never happen.
    FaultAfterEnd {
        /// The fault's time \[s\].
        time: f64,
        /// The run's duration \[s\].
        duration: f64,
    },
}

impl core::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ScenarioError::Ts(ts) => write!(f, "ts must be positive, got {ts}"),
            ScenarioError::Duration(d) => write!(f, "duration must be non-negative, got {d}"),
            ScenarioError::TooManyPeriods { periods, max } => write!(
                f,
                "duration / ts = {} control periods, more than {max}: shorten the duration or give a larger ts",
                if *periods < 1e12 { format!("{periods}") } else { format!("{periods:.3e}") }
            ),
            ScenarioError::Legs { plant, model } => {
                write!(f, "the plant has {plant} legs and the model {model}")
            }
            ScenarioError::EstimationTs { estimation_ts, ts } => {
                write!(f, "estimation_ts = {estimation_ts} must be a whole multiple of ts = {ts}")
            }
            ScenarioError::Gains { kp, kd } => {
                write!(f, "controller gains must be non-negative, got kp = {kp}, kd = {kd}")
            }
            ScenarioError::EstimatorIndex { index, count } => {
                write!(f, "controller.estimator = {index}: there are {count} [[estimator]] tables (1-based)")
            }
            ScenarioError::NoTorques => f.write_str("an open-loop controller needs `torques`"),
            ScenarioError::Inapplicable { key, applies } => write!(f, "`{key}` applies only {applies}"),
            ScenarioError::TorqueMin(v) => {
                write!(f, "controller.torque_min must be zero or a positive torque [N m], got {v}")
            }
            ScenarioError::NoPath => f.write_str("a closed-loop scenario needs a `path`"),
            ScenarioError::NotRedundant { method, legs } => {
                write!(f, "estimator `{method}` needs a redundant robot, the model has {legs} legs")
            }
            ScenarioError::NoDesired { method } => {
                write!(f, "the {method} estimator needs the desired trajectory (a `path`)")
            }
            ScenarioError::Estimator { method, source } => write!(f, "estimator `{method}`: {source}"),
            ScenarioError::Count { key, got, legs, drives } => {
                let (what, of) = if *drives { ("values", "drives") } else { ("entries", "legs") };
                write!(f, "{key} has {got} {what}, the robot has {legs} {of}")
            }
            ScenarioError::Noise(v) => write!(f, "sensor.noise must be non-negative, got {v}"),
            ScenarioError::Substeps => f.write_str("substeps must be at least 1"),
            ScenarioError::FaultDrive { drive, drives } => {
                write!(f, "fault.drive = {drive}: the robot has drives 1 to {drives}")
            }
            ScenarioError::FaultValues => f.write_str("fault time and size must be finite"),
            ScenarioError::FaultAfterEnd { time, duration } => write!(
                f,
                "fault time = {time} s is after the run's end (duration = {duration} s): it would never happen"
            ),
        }
    }
}
