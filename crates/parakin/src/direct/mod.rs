//! Direct kinematics: drive coordinates q1 -> platform pose x (the paper's §4).
//!
//! Three methods behind one [`DirectKinematics`] trait, each a cyclic state machine stepped once
//! per sample, with all state allocated at construction (the steps allocate nothing):
//! - [`Newton`]: Newton's method on Z = [x; q2] (eqs. 17–19), with velocities (eq. 20) and
//!   accelerations (eq. 21); [`NewtonReduced`] is the same least-squares problem on x alone.
//! - [`Feedforward`]: eq. (26), integrating J1^+(x_d) q1' with the desired pose x_d.
//! - [`Feedback`]: eq. (35), integrating J1^+(x) (q1M' + K e) with the residual e of eq. (28);
//!   with K = 0 it is the uncorrected eq. (27).
//!
//! [`batch::run`] steps an estimator over a whole log, on several cores where the feedback
//! estimator's contraction allows it, with the bits of one core.
//!
//! Naming: `*Options` are plain option structs with `Default`; every step returns a [`Status`]
//! (an outcome, never a panic). Inputs with NaN or infinity are rejected by status and the
//! estimate is held, so it stays finite.
//!
//! # Measurement faults: the policy
//! | fault | detected by | status | handling |
//! |---|---|---|---|
//! | NaN or infinite angle or velocity | every method | `nonfinite:qI` | sample not used; estimate held; the next good sample integrates over the gap |
//! | missing samples (a gap in time) | the caller says so in [`Sample::missed`] (`fk`: from the `t` column) | `gap:N` in `fk` | the estimators integrate over the whole gap; the feedback correction is applied once (the bound 2/Ts keeps holding) |
//! | encoder jump (spike) | feedback, feedforward: a step above `max_drive_step`; `newton-fdi`: the parity residual | `jump:qI`; `isolated:qI` | sample not used (feedback/feedforward) or the drive excluded (`newton-fdi`) |
//! | stuck encoder | `newton-fdi`: a frozen reading the pose says should move, once the parity residual exceeds its threshold | `isolated:qI` | the drive is excluded until it agrees with the others again |
//! | slow fault (a drift) | `newton-fdi`: the parity residual, when no drive's leave-one-out pose stands out | `inconsistent` | the least-squares pose of all drives, flagged: one parity relation cannot say which drive drifts |
//! | out of reach / singular | every method | `unreachable:legI`, `singular`; `fk` adds `near-singular` and the condition number | estimate held |
//!
//! A single estimator without redundancy (feedback, feedforward, Newton on n = 3) cannot tell a
//! stuck encoder from a drive at rest; `newton-fdi` needs n > 3.
//!
//! No panic paths: this module denies clippy's `indexing_slicing`, `unwrap_used`, `expect_used`
//! and `panic` lints (slices are walked with iterators or `get`, lengths are checked on entry and
//! reported as [`Status::Dimension`]), and `tests/no_alloc.rs` proves that the steps allocate
//! nothing.
#![deny(clippy::indexing_slicing, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[allow(unused_imports)]
use crate::prelude::*;
#[cfg(feature = "std")]
pub mod batch;
mod fdi;
mod feedback;
mod feedforward;
mod lsq;
mod method;
mod newton;
mod options;

pub use fdi::{FaultTolerant, FdiOptions, FdiState};
pub use feedback::{Feedback, FeedbackOptions, Gain, error_contraction, stability_bound};
pub use feedforward::{Feedforward, FeedforwardOptions};
pub use method::{Estimator, Method, MethodOptions};
pub use newton::{Newton, NewtonOptions, NewtonReduced, NewtonReport};
pub use options::{Opt, OptionError, OptionRequest, max_condition};

use core::fmt;

use crate::math::{Pose, Real};

/// What a sample's status column says (`parakin fk`'s `status`, the Python `fk`'s labels): the
/// estimator's status, or, for a good sample, what was found beside it: out of the robot's reach
/// (`unreachable:legI`, the status of the pose's inverse kinematics), J1's condition number above
/// the limit (`near-singular`), or samples missing before it (`gap:N`). The one rule of both front
/// ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SampleLabel {
    /// The status as it is (or a good sample's `unreachable:legI`).
    Status(Status),
    /// A good sample whose condition number is not at most the limit.
    NearSingular,
    /// A good sample after this many missing ones.
    Gap(u32),
}

impl SampleLabel {
    /// The label of a sample with `status`: `out_of_reach` the leg (1-based) whose reach the
    /// estimated pose leaves, else J1's `condition` there against `max_condition` (a NaN counts
    /// as above it), then the `missed` samples before it.
    #[must_use]
    pub fn of(
        status: Status,
        out_of_reach: Option<usize>,
        condition: Real,
        max_condition: Real,
        missed: u32,
    ) -> Self {
        if !status.is_ok() {
            Self::Status(status)
        } else if let Some(leg) = out_of_reach {
            Self::Status(Status::Unreachable { leg })
        } else if !(condition <= max_condition) {
            Self::NearSingular
        } else if missed > 0 {
            Self::Gap(missed)
        } else {
            Self::Status(status)
        }
    }

    /// Whether the label is not the status itself.
    #[must_use]
    pub fn relabels(&self, status: Status) -> bool {
        // (by the statuses' codes: a status holds numbers, and a NaN residual is not equal to itself)
        !matches!(self, Self::Status(s) if s.code() == status.code())
    }
}

impl core::fmt::Display for SampleLabel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Status(s) => write!(f, "{s}"),
            Self::NearSingular => f.write_str("near-singular"),
            Self::Gap(n) => write!(f, "gap:{n}"),
        }
    }
}

/// The outcome of one solve or estimator step.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Status {
    /// Newton's method met |dZ| <= epsilon.
    Converged {
        /// Newton steps taken.
        iterations: u32,
        /// |f(Z, q1)| at the solution \[m\] (not zero for inconsistent measurements).
        residual: Real,
    },
    /// An estimator applied its equation once.
    Updated,
    /// Newton's method used all its iterations; the last good estimate is kept.
    OutOfIterations {
        /// Steps taken.
        iterations: u32,
        /// |f(Z, q1)| at the last iterate \[m\].
        residual: Real,
    },
    /// The linear system of the step was singular (a parallel singularity, or a leg's serial one).
    Singular,
    /// A drive measurement (1-based `drive`) was NaN or infinite; the sample was not used.
    NonFinite {
        /// Drive number, 1-based.
        drive: usize,
    },
    /// A pose given to the method (a start pose, a desired pose) was NaN or infinite.
    NonFinitePose,
    /// A measured drive velocity (1-based `drive`, the `dq` of the sample) was NaN or infinite:
    /// the estimators do not use the sample; Newton keeps the pose it solved and has no rates.
    NonFiniteVelocity {
        /// Drive number, 1-based.
        drive: usize,
    },
    /// A drive acceleration (`ddq`) was NaN or infinite: Newton keeps the pose and velocity it
    /// solved and has no acceleration.
    NonFiniteAcceleration {
        /// Drive number, 1-based.
        drive: usize,
    },
    /// A drive measurement jumped by more than the configured plausible step; the sample was not used.
    Jump {
        /// Drive number, 1-based.
        drive: usize,
    },
    /// The pose at which the Jacobian is needed is out of reach of a leg; the estimate is kept.
    Unreachable {
        /// Leg number, 1-based.
        leg: usize,
    },
    /// The feedforward estimator was stepped without a desired pose.
    NoDesired,
    /// A slice had the wrong length for the robot.
    Dimension,
    /// A drive (1-based) was found inconsistent with the others and is excluded; the estimate
    /// comes from the remaining drives (fault isolation, `FaultTolerant`).
    Isolated {
        /// Drive number, 1-based.
        drive: usize,
    },
    /// The drives disagree by more than the fault threshold, but the disagreement does not say
    /// which drive is at fault (a slow fault such as a drift: no drive's leave-one-out pose stands
    /// out; `FaultTolerant`). The estimate is the least-squares pose of all drives (the nearest
    /// leave-one-out pose where that cannot be solved), flagged.
    Inconsistent,
}

impl Status {
    /// Whether the sample was used as it came: the status column reads `ok` (converged, or
    /// updated). An estimate made without an isolated drive is not `ok` (it is [`Status::updated`]).
    #[must_use]
    pub fn is_ok(&self) -> bool {
        matches!(self, Status::Converged { .. } | Status::Updated)
    }

    /// Whether the pose estimate was updated from this sample: [`Status::is_ok`], an estimate
    /// from the other drives while one is isolated, or `newton-fdi`'s pose of drives that
    /// disagree ([`Status::Inconsistent`]).
    #[must_use]
    pub fn updated(&self) -> bool {
        self.is_ok() || matches!(self, Status::Isolated { .. } | Status::Inconsistent)
    }

    /// Whether the sample is *flagged*: its status column reads anything but `ok` (a rejected
    /// sample, and also an estimate made without an isolated drive). The one definition of a
    /// flagged sample for every command: `!is_ok()`.
    #[must_use]
    pub fn flagged(&self) -> bool {
        !self.is_ok()
    }

    /// A number that two statuses share exactly when they print the same (their status column):
    /// the kind times 2^24 plus the drive or leg, 0 for `ok`. What an array of statuses keeps;
    /// [`Status::from_code`] gives a status of that column back.
    #[must_use]
    pub fn code(&self) -> u32 {
        let (kind, number) = match *self {
            Status::Converged { .. } | Status::Updated => (0, 0),
            Status::OutOfIterations { .. } => (1, 0),
            Status::Singular => (2, 0),
            Status::NonFinite { drive } => (3, drive),
            Status::NonFinitePose => (4, 0),
            Status::NonFiniteVelocity { drive } => (5, drive),
            Status::NonFiniteAcceleration { drive } => (6, drive),
            Status::Jump { drive } => (7, drive),
            Status::Unreachable { leg } => (8, leg),
            Status::NoDesired => (9, 0),
            Status::Dimension => (10, 0),
            Status::Isolated { drive } => (11, drive),
            Status::Inconsistent => (12, 0),
        };
        // (a robot has far fewer than 2^24 legs; a larger number is clamped, not mixed in)
        (kind << 24) | (number.min(Self::NUMBER) as u32)
    }

    /// The largest drive or leg number a [`Status::code`] holds.
    const NUMBER: usize = (1 << 24) - 1;

    /// A status whose [`Status::code`] is `code` (`Updated` for `ok`; Newton's iterations and
    /// residual are 0), or `None` for a number that is no status's code.
    #[must_use]
    pub fn from_code(code: u32) -> Option<Status> {
        let number = (code as usize) & Self::NUMBER;
        let plain = |s: Status| (number == 0).then_some(s);
        match code >> 24 {
            0 => plain(Status::Updated),
            1 => plain(Status::OutOfIterations { iterations: 0, residual: 0.0 }),
            2 => plain(Status::Singular),
            3 => Some(Status::NonFinite { drive: number }),
            4 => plain(Status::NonFinitePose),
            5 => Some(Status::NonFiniteVelocity { drive: number }),
            6 => Some(Status::NonFiniteAcceleration { drive: number }),
            7 => Some(Status::Jump { drive: number }),
            8 => Some(Status::Unreachable { leg: number }),
            9 => plain(Status::NoDesired),
            10 => plain(Status::Dimension),
            11 => Some(Status::Isolated { drive: number }),
            12 => plain(Status::Inconsistent),
            _ => None,
        }
    }
}

impl fmt::Display for Status {
    /// The `status` column of a poses CSV: `ok`, or a short reason.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Converged { .. } | Status::Updated => f.write_str("ok"),
            Status::OutOfIterations { .. } => f.write_str("not-converged"),
            Status::Singular => f.write_str("singular"),
            Status::NonFinite { drive } => write!(f, "nonfinite:q{drive}"),
            Status::NonFinitePose => f.write_str("nonfinite:pose"),
            Status::NonFiniteVelocity { drive } => write!(f, "nonfinite:dq{drive}"),
            Status::NonFiniteAcceleration { drive } => write!(f, "nonfinite:ddq{drive}"),
            Status::Jump { drive } => write!(f, "jump:q{drive}"),
            Status::Unreachable { leg } => write!(f, "unreachable:leg{leg}"),
            Status::NoDesired => f.write_str("no-desired"),
            Status::Dimension => f.write_str("dimension"),
            Status::Isolated { drive } => write!(f, "isolated:q{drive}"),
            Status::Inconsistent => f.write_str("inconsistent"),
        }
    }
}

/// One sample of measured drive coordinates (and what an estimator may need beside them).
#[derive(Debug, Clone, Copy, Default)]
pub struct Sample<'a> {
    /// Measured drive angles q1M(t_k) \[rad\], n values.
    pub q: &'a [Real],
    /// Measured drive velocities q1M'(t_k) \[rad/s\]; `None`: backward differences of `q`.
    pub dq: Option<&'a [Real]>,
    /// Drive accelerations \[rad/s^2\] (used by Newton for eq. 21).
    pub ddq: Option<&'a [Real]>,
    /// The desired pose x_d(t_k) (needed by the feedforward estimator, eq. 26).
    pub desired: Option<Pose>,
    /// Samples missing since the previous one (a gap of `missed + 1` periods): the estimators
    /// integrate over the whole gap.
    pub missed: u32,
}

/// The common interface of the direct-kinematics methods (the first output row is the
/// start pose; each later sample applies the method's equation once, from the previous estimate).
pub trait DirectKinematics {
    /// A short name: the [`Method`]'s (`newton`, `newton-x`, `newton-fdi`, `feedforward` or
    /// `feedback`).
    fn name(&self) -> &'static str;
    /// Sets the estimate to `pose` and takes `q` as the sample at the start (for differences).
    fn reset(&mut self, pose: Pose, q: &[Real]);
    /// Processes one sample; on a status that is not ok, the estimate is left as it was.
    fn step(&mut self, sample: &Sample<'_>) -> Status;
    /// The current pose estimate.
    fn pose(&self) -> Pose;
    /// The current velocity estimate, where the method has one.
    fn velocity(&self) -> Option<Pose>;
    /// The current acceleration estimate, where the method has one.
    fn acceleration(&self) -> Option<Pose> {
        None
    }
}

/// Finds the first non-finite entry (1-based), if any.
#[inline]
pub(crate) fn first_non_finite(v: &[Real]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite()).map(|i| i + 1)
}
