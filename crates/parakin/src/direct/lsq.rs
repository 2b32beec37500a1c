//! The estimators' shared bookkeeping: the explicit integration step and the drive history.

#[allow(unused_imports)]
use crate::prelude::*;

use super::Status;
pub(crate) use crate::kinematics::pinv::{
    Chol3, LegConstants, Normal3, PinvError, pinv_apply, pinv_apply_closed,
};
use crate::math::{Pose, Real, Vector3};

impl From<PinvError> for Status {
    fn from(e: PinvError) -> Self {
        match e {
            PinvError::Unreachable { leg } => Status::Unreachable { leg },
            PinvError::Singular => Status::Singular,
        }
    }
}

/// The explicit integration step of eqs. (26) and (35): x += x' dt with the x' that
/// [`pinv_apply`] gave, or its status when it gave none (the estimate is then held).
#[inline]
pub(crate) fn integrate(
    x: &mut Pose,
    velocity: &mut Option<Pose>,
    xd: Result<Vector3<Real>, PinvError>,
    dt: Real,
) -> Status {
    match xd {
        Ok(xd) => {
            *x += xd * dt;
            *velocity = Some(xd);
            Status::Updated
        }
        Err(e) => e.into(),
    }
}

/// Drive-velocity bookkeeping shared by the estimators: the last accepted sample, the samples since
/// it, and the plausibility check. Preallocated; no allocation per step.
#[derive(Debug, Clone)]
pub(crate) struct DriveHistory {
    pub last_q: Vec<Real>,
    /// Whether `last_q` holds a real sample (false after a reset with a bad one).
    pub valid: bool,
    pub gap: u32,
    pub dq: Vec<Real>,
}

impl DriveHistory {
    pub fn new(n: usize) -> Self {
        Self { last_q: vec![0.0; n], valid: false, gap: 1, dq: vec![0.0; n] }
    }

    #[cfg(feature = "std")]
    /// Bit for bit the same history (see `Feedback::same_state`).
    pub fn same_state(&self, other: &Self) -> bool {
        let all = |a: &[Real], b: &[Real]| {
            a.len() == b.len() && a.iter().zip(b).all(|(a, b)| crate::math::same_bits(*a, *b))
        };
        self.valid == other.valid
            && self.gap == other.gap
            && all(&self.last_q, &other.last_q)
            && all(&self.dq, &other.dq)
    }

    pub fn reset(&mut self, q: &[Real]) {
        self.valid = q.len() == self.last_q.len() && q.iter().all(|v| v.is_finite());
        if self.valid {
            self.last_q.copy_from_slice(q);
        }
        self.gap = 1;
    }

    /// Checks the sample and fills `self.dq` with q1M'(t_k): the measured velocities, or the backward
    /// difference over the time since the last accepted sample. On a bad sample, returns its status
    /// and counts it as a gap. On success returns the time since the last accepted sample \[s\]: the
    /// step over which the estimator integrates (Ts, or a multiple after rejected samples).
    pub fn accept(&mut self, sample: &super::Sample<'_>, ts: Real, max_step: Real) -> Result<Real, Status> {
        let n = self.last_q.len();
        self.gap = self.gap.saturating_add(sample.missed);
        if sample.q.len() != n || sample.dq.is_some_and(|d| d.len() != n) {
            return Err(Status::Dimension);
        }
        let bad = super::first_non_finite(sample.q).map(|drive| Status::NonFinite { drive }).or_else(|| {
            sample.dq.and_then(super::first_non_finite).map(|drive| Status::NonFiniteVelocity { drive })
        });
        if let Some(status) = bad {
            self.gap = self.gap.saturating_add(1);
            return Err(status);
        }
        let dt = ts * self.gap as Real;
        let valid = self.valid;
        if valid {
            // Each drive's wrapped step, once: checked against the plausible step, then divided
            // into the backward difference. (After a jump `dq` holds these steps; it is only read
            // after an accepted sample.)
            let limit = max_step * self.gap as Real;
            for ((d, q), last) in self.dq.iter_mut().zip(sample.q).zip(&self.last_q) {
                *d = crate::math::wrap_angle(q - last);
            }
            // (`!(<=)`: a step that is not a number, q - last overflowing to infinity, is a jump)
            if let Some(i) = self.dq.iter().position(|d| !(d.abs() <= limit)) {
                self.gap = self.gap.saturating_add(1);
                return Err(Status::Jump { drive: i + 1 });
            }
        }
        match sample.dq {
            Some(measured) => self.dq.iter_mut().zip(measured).for_each(|(d, m)| *d = *m),
            // Without a reference sample (the start sample was bad) the first good one is taken
            // as at rest.
            None if !valid => self.dq.fill(0.0),
            None => self.dq.iter_mut().for_each(|d| *d /= dt),
        }
        self.valid = true;
        self.last_q.copy_from_slice(sample.q);
        self.gap = 1;
        Ok(dt)
    }
}
