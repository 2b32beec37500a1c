//! Self-calibration that cannot be done, or whose answer would be noise: [`CalibrationError`].

#[allow(unused_imports)]
use crate::prelude::*;

/// Why a self-calibration ([`crate::calibration`]) cannot be done or was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Drive angles alone say nothing about a robot without a redundant drive.
    #[error(
        "self-calibration needs a redundant robot (more drives than the 3 degrees of freedom): this one has {legs} legs, so its drive angles carry no redundant equation"
    )]
    NotRedundant {
        /// The robot's legs.
        legs: usize,
    },
    /// The readings are not n values a sample.
    #[error("the readings have {len} values, not a whole number of samples of {legs} drives")]
    Shape {
        /// Values given.
        len: usize,
        /// Drives of the robot.
        legs: usize,
    },
    /// Fewer redundant equations than unknown parameters.
    #[error(
        "{samples} samples give {equations} redundant equations for {parameters} unknown parameters: log at least {needed} samples"
    )]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Redundant equations they give (n - 3 a sample).
        equations: usize,
        /// Parameters to identify.
        parameters: usize,
        /// Samples needed (the rule: ten equations per parameter).
        needed: usize,
    },
    /// A sample that cannot be used: a reading that is not finite, or readings the robot cannot
    /// explain by any pose. `sample` counts from 0, as every sample and row in the library's
    /// messages does (the index into the caller's readings; the command line names file lines).
    #[error("sample {sample}: {why}")]
    Sample {
        /// The sample (0-based).
        sample: usize,
        /// Why.
        why: SampleFault,
    },
    /// The motion does not determine a combination of parameters (numerically).
    #[error(
        "the motion does not identify {combination} (condition number {condition:.3e}, above {limit:.0e}): {advice}"
    )]
    NotIdentifiable {
        /// The combination, as `0.71 leg3.base.x - 0.71 leg3.platform.x`.
        combination: String,
        /// The identification's condition number.
        condition: f64,
        /// The largest accepted.
        limit: f64,
        /// What motion would help.
        advice: String,
    },
    /// The motion determines a combination only to within more than the accepted uncertainty.
    #[error(
        "the motion identifies {combination} only to {std:.3e} (one standard deviation, above {limit:.0e} m or rad): {advice}"
    )]
    Imprecise {
        /// The combination.
        combination: String,
        /// Its standard deviation.
        std: f64,
        /// The largest accepted.
        limit: f64,
        /// What motion would help.
        advice: String,
    },
    /// The motion excites a combination so weakly that only noise-free readings would determine
    /// it: its standard deviation per unit of reading noise, times sqrt(samples), is above the
    /// limit.
    #[error(
        "the motion hardly excites {combination}: its standard deviation would be {amplification:.3e} times the readings' noise over the square root of the samples (above {limit:.0e}): {advice}"
    )]
    WeaklyExcited {
        /// The combination.
        combination: String,
        /// sqrt(samples) times its standard deviation per unit of reading noise.
        amplification: f64,
        /// The largest accepted.
        limit: f64,
        /// What motion would help.
        advice: String,
    },
    /// The fit stopped without explaining the readings.
    #[error(
        "the fit leaves a residual RMS of {rms:.3e} rad after {iterations} iterations (above {limit:.0e} rad; encoders are good to a few 1e-5): the real robot may be too far from the nominal one for the fit to find it (along the suggested motion it converges from about 3 mm and 5 mrad off per parameter, farther for some), or the readings are not this robot's"
    )]
    PoorFit {
        /// The residual RMS after the fit \[rad\].
        rms: f64,
        /// The largest accepted.
        limit: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// The identified geometry is not a valid robot (the fit ran away): why not.
    #[error("the identified geometry is not a valid robot: {0}")]
    Invalid(Box<super::Error>),
    /// Legs 1 and 2 share a base or platform point, so the gauge (the direction from leg 1's to
    /// leg 2's) is not defined.
    #[error(
        "the identified geometry is not a valid robot: legs 1 and 2 have the same {point} point, so the gauge (the direction from leg 1's to leg 2's) is not defined"
    )]
    SameGaugePoint {
        /// "base" or "platform".
        point: &'static str,
    },
    /// The reduced normal matrix at the answer is not positive definite.
    #[error(
        "the identified geometry is not a valid robot: the reduced normal matrix is not positive definite"
    )]
    NotPositiveDefinite,
}

/// Why a sample cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SampleFault {
    /// A drive's reading that is not finite.
    #[error("drive {drive}'s reading is not finite ({value})")]
    NonFiniteReading {
        /// The drive, 1-based.
        drive: usize,
        /// The reading.
        value: f64,
    },
    /// No pose explains the readings: what the pose's solve said.
    #[error("{0}")]
    Unexplained(Box<super::Error>),
}

impl CalibrationError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> super::ErrorKind {
        super::ErrorKind::Calibration
    }
}
