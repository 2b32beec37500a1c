//! The estimator options a caller asks for, their defaults and their checks: one rule for every
//! front end (the command's flags, the Python keywords, the scenario file's keys). Each front end
//! gives what it was told as an [`OptionRequest`]; [`OptionRequest::resolve`] fills in the
//! method's defaults, refuses an option the method does not take and a value out of range, and
//! says so by the option's API name ([`Opt::key`]) or by the front end's own name for it
//! ([`OptionError::describe`]: `--max-iterations` on the command line).

#[allow(unused_imports)]
use crate::prelude::*;

use super::{Gain, Method, MethodOptions, NewtonOptions};
pub use crate::error::{Opt, OptionError};
use crate::math::Real;

/// The options a caller gave, each left out where it was not given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OptionRequest {
    /// Ts \[s\]; needed by the methods that integrate ([`Method::needs_sampling_period`]).
    pub ts: Option<Real>,
    /// K of eq. (35) (feedback).
    pub gain: Option<Gain>,
    /// Newton's tolerance (newton, newton-x).
    pub epsilon: Option<Real>,
    /// Newton's iteration limit (newton, newton-x).
    pub max_iterations: Option<u32>,
    /// Remove eq. (35)'s lead (feedback).
    pub compensate_lead: bool,
    /// A larger step between samples is a jump \[rad\] (feedback, feedforward).
    pub max_drive_step: Option<Real>,
    /// Encoder counts per revolution (newton-fdi).
    pub counts: Option<u64>,
    /// The calibration term of the threshold \[m\] (newton-fdi).
    pub calibration_tolerance: Option<Real>,
}

impl OptionRequest {
    /// The options of `method` on a robot with `drives` drives: what was given, checked, and the
    /// defaults ([`MethodOptions::default`]) for the rest.
    ///
    /// # Errors
    /// [`OptionError`]: an option the method does not take, a value out of range, a missing Ts.
    pub fn resolve(self, method: Method, drives: usize) -> core::result::Result<MethodOptions, OptionError> {
        let not_taken =
            |options: &'static [Opt]| Err(OptionError::NotTaken { options, method: method.name() });
        let newton = matches!(method, Method::Newton | Method::NewtonX);
        if (self.epsilon.is_some() || self.max_iterations.is_some()) && !newton {
            return not_taken(&[Opt::Epsilon, Opt::MaxIterations]);
        }
        if self.max_drive_step.is_some() && !matches!(method, Method::Feedback | Method::Feedforward) {
            return not_taken(&[Opt::MaxDriveStep]);
        }
        if (self.counts.is_some() || self.calibration_tolerance.is_some()) && method != Method::NewtonFdi {
            return not_taken(&[Opt::Counts, Opt::CalibrationTolerance]);
        }
        if self.gain.is_some() && method != Method::Feedback {
            return not_taken(&[Opt::Gain]);
        }
        if self.compensate_lead && method != Method::Feedback {
            return not_taken(&[Opt::CompensateLead]);
        }
        let defaults = MethodOptions::default();
        let positive = |option: Opt, value: Option<Real>, default: Real| match value {
            Some(v) if !(v.is_finite() && v > 0.0) => Err(OptionError::OutOfRange { option, value: v }),
            v => Ok(v.unwrap_or(default)),
        };
        let epsilon = positive(Opt::Epsilon, self.epsilon, defaults.newton.epsilon)?;
        let max_iterations = self.max_iterations.unwrap_or(defaults.newton.max_iterations);
        if max_iterations == 0 {
            return Err(OptionError::NoIterations);
        }
        let max_drive_step = positive(Opt::MaxDriveStep, self.max_drive_step, defaults.max_drive_step)?;
        let calibration_tolerance = match self.calibration_tolerance {
            Some(c) if !(c.is_finite() && c >= 0.0) => {
                return Err(OptionError::OutOfRange { option: Opt::CalibrationTolerance, value: c });
            }
            c => c.unwrap_or(defaults.calibration_tolerance),
        };
        if self.ts.is_none() && method.needs_sampling_period() {
            return Err(OptionError::NeedsTs { method: method.name() });
        }
        let ts = positive(Opt::Ts, self.ts, defaults.ts)?;
        let gain = match self.gain {
            // one value is K = k I
            Some(Gain::PerDrive(k))
                if drives != 1
                    && let &[k] = k.as_slice() =>
            {
                Gain::Uniform(k)
            }
            Some(Gain::PerDrive(k)) if k.len() != drives => {
                return Err(OptionError::GainCount { got: k.len(), drives });
            }
            Some(g) => g,
            None if method == Method::Feedback => defaults.gain,
            None => Gain::Uniform(0.0),
        };
        Ok(MethodOptions {
            ts,
            newton: NewtonOptions { epsilon, max_iterations },
            gain,
            compensate_lead: self.compensate_lead,
            max_drive_step,
            counts: self.counts.unwrap_or(defaults.counts),
            calibration_tolerance,
        })
    }
}

/// The largest condition number of J1 a good sample may have (`fk`'s `near-singular`, the
/// planner's and the workspace map's limit): a condition number, so above 1.
///
/// # Errors
/// [`OptionError::OutOfRange`] for a limit not above 1 (or NaN).
pub fn max_condition(limit: Real) -> core::result::Result<Real, OptionError> {
    if limit > 1.0 {
        Ok(limit)
    } else {
        Err(OptionError::OutOfRange { option: Opt::MaxCondition, value: limit })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_what_was_not_given() {
        let o = OptionRequest { ts: Some(0.001), ..OptionRequest::default() }
            .resolve(Method::Feedback, 4)
            .unwrap();
        assert_eq!(o.ts, 0.001);
        assert_eq!(o.gain, MethodOptions::default().gain);
        let o = OptionRequest::default().resolve(Method::Newton, 4).unwrap();
        assert_eq!(o, MethodOptions { gain: Gain::Uniform(0.0), ..MethodOptions::default() });
    }

    #[test]
    fn each_family_belongs_to_its_methods() {
        let r = OptionRequest { epsilon: Some(1e-9), ..OptionRequest::default() };
        let e = r.resolve(Method::Feedback, 4).unwrap_err();
        assert_eq!(
            e.to_string(),
            "epsilon and max_iterations are Newton's (newton, newton-x); method feedback takes neither"
        );
        // a front end's own names (the command's flags)
        assert_eq!(
            e.describe(|o| format!("<{}>", o.key().to_uppercase())),
            "<EPSILON> and <MAX_ITERATIONS> are Newton's (newton, newton-x); method feedback takes neither"
        );
        let r = OptionRequest { gain: Some(Gain::Uniform(1.0)), ts: Some(0.002), ..OptionRequest::default() };
        assert!(matches!(r.resolve(Method::Feedforward, 4), Err(OptionError::NotTaken { .. })));
        let r = OptionRequest { counts: Some(4096), ..OptionRequest::default() };
        assert!(r.clone().resolve(Method::NewtonFdi, 4).is_err(), "newton-fdi integrates: it needs ts");
        assert_eq!(
            r.resolve(Method::Newton, 4).unwrap_err().to_string(),
            "counts and calibration_tolerance set newton-fdi's threshold; method newton has none"
        );
    }

    #[test]
    fn values_out_of_range_are_named() {
        let bad = [
            (
                OptionRequest { epsilon: Some(0.0), ..OptionRequest::default() },
                "epsilon must be positive, got 0",
            ),
            (
                OptionRequest { epsilon: Some(f64::NAN), ..OptionRequest::default() },
                "epsilon must be positive, got NaN",
            ),
            (
                OptionRequest { max_iterations: Some(0), ..OptionRequest::default() },
                "max_iterations must be at least 1",
            ),
        ];
        for (r, message) in bad {
            assert_eq!(r.resolve(Method::Newton, 4).unwrap_err().to_string(), message);
        }
        let r = OptionRequest { ts: Some(-1.0), ..OptionRequest::default() };
        assert_eq!(
            r.resolve(Method::Feedback, 4).unwrap_err().to_string(),
            "ts must be a positive number of seconds, got -1"
        );
        let r = OptionRequest { ts: Some(0.002), max_drive_step: Some(-0.1), ..OptionRequest::default() };
        assert_eq!(
            r.resolve(Method::Feedforward, 4).unwrap_err().to_string(),
            "max_drive_step must be a positive angle [rad], got -0.1"
        );
        let r =
            OptionRequest { ts: Some(0.002), calibration_tolerance: Some(-1e-3), ..OptionRequest::default() };
        assert!(matches!(
            r.resolve(Method::NewtonFdi, 4),
            Err(OptionError::OutOfRange { option: Opt::CalibrationTolerance, .. })
        ));
        let r = OptionRequest {
            ts: Some(0.002),
            gain: Some(Gain::PerDrive(vec![1.0, 2.0])),
            ..OptionRequest::default()
        };
        assert_eq!(
            r.resolve(Method::Feedback, 4).unwrap_err().to_string(),
            "gain has 2 values: give one (K = k I) or one per drive (4)"
        );
        assert_eq!(
            OptionRequest::default().resolve(Method::Feedforward, 4).unwrap_err().to_string(),
            "method feedforward needs ts, the sampling period [s]"
        );
        assert_eq!(
            max_condition(0.5).unwrap_err().to_string(),
            "max_condition must be above 1 (a condition number), got 0.5"
        );
        assert!(max_condition(f64::NAN).is_err());
        assert_eq!(max_condition(1e6), Ok(1e6));
    }
}
