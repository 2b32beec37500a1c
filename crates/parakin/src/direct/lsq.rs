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

    /// [`Self::accept`]'s common case in one pass, four drives (the paper's robot) after a good
    /// sample, with backward differences: where every reading is finite and every step inside
    /// (-pi, pi] (so its wrap is itself) and within the plausible step, the same `dq`, history
    /// and `dt` as the general path, bit for bit; `None` sends every other case to it.
    #[inline]
    fn accept_four(&mut self, sample: &super::Sample<'_>, ts: Real, max_step: Real) -> Option<Real> {
        use core::f64::consts::PI;
        let (Ok(q), Ok(last), Ok(dq)) = (
            <&[Real; 4]>::try_from(sample.q),
            <&[Real; 4]>::try_from(self.last_q.as_slice()),
            <&mut [Real; 4]>::try_from(self.dq.as_mut_slice()),
        ) else {
            return None;
        };
        if !self.valid || sample.dq.is_some() {
            return None;
        }
        let limit = max_step * self.gap as Real;
        let mut d = [0.0; 4];
        for ((d, q), last) in d.iter_mut().zip(q).zip(last) {
            *d = q - last;
        }
        // (& not &&: four lanes checked without a branch each)
        let fine = q
            .iter()
            .zip(&d)
            .fold(true, |all, (q, d)| all & q.is_finite() & (*d > -PI) & (*d <= PI) & (d.abs() <= limit));
        if !fine {
            return None;
        }
        let dt = ts * self.gap as Real;
        *dq = d.map(|d| d / dt);
        self.last_q.iter_mut().zip(q).for_each(|(l, q)| *l = *q);
        self.gap = 1;
        Some(dt)
    }

    #[cfg(feature = "std")]
    /// Bit for bit the same history (see `Feedback::same_state`).
    pub fn same_state(&self, other: &Self) -> bool {
        use crate::math::same_bits_all;
        self.valid == other.valid
            && self.gap == other.gap
            && same_bits_all(&self.last_q, &other.last_q)
            && same_bits_all(&self.dq, &other.dq)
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
    #[inline]
    pub fn accept(&mut self, sample: &super::Sample<'_>, ts: Real, max_step: Real) -> Result<Real, Status> {
        self.gap = self.gap.saturating_add(sample.missed);
        if let Some(dt) = self.accept_four(sample, ts, max_step) {
            return Ok(dt);
        }
        self.accept_general(sample, ts, max_step)
    }

    /// [`Self::accept`] for every case, after the gap is counted (out of line, so that the
    /// common case inlines small).
    #[inline(never)]
    fn accept_general(
        &mut self,
        sample: &super::Sample<'_>,
        ts: Real,
        max_step: Real,
    ) -> Result<Real, Status> {
        let n = self.last_q.len();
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

#[cfg(all(test, feature = "std"))]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    use crate::math::lcg;

    /// The one-pass case of four drives gives the general path's result and state, bit for bit,
    /// over random histories and samples: steps near the plausible bound, across +-pi (the
    /// wrap), NaN and infinite readings, gaps, measured rates, a history without a reference.
    #[test]
    fn the_four_drive_pass_is_the_general_accept() {
        let mut state = 7;
        let (mut fast, mut general) = (0, 0);
        let mut h = DriveHistory::new(4);
        h.reset(&[0.1, -3.1, 3.1, 1.0]);
        for k in 0..200_000 {
            let mut r = || lcg(&mut state);
            let mut q: Vec<Real> = h.last_q.iter().map(|l| l + (r() - 0.5) * 2.4).collect();
            match k % 17 {
                0 => q[k % 4] = Real::NAN,
                1 => q[k % 4] = Real::INFINITY,
                2 => q[k % 4] = -1e308,
                3 => q[k % 4] += 2.0 * core::f64::consts::PI,
                _ => {}
            }
            let measured: Vec<Real> = (0..4).map(|_| r() - 0.5).collect();
            let sample = super::super::Sample {
                q: &q,
                dq: (k % 13 == 0).then_some(measured.as_slice()),
                ddq: None,
                desired: None,
                missed: u32::from(k % 11 == 0),
            };
            if k % 997 == 0 {
                h.reset(&[Real::NAN; 4]);
            }
            // (a plausible step above pi now and then: then the wrap, not the bound, decides)
            let max_step = if k % 5 == 0 { 7.0 } else { 1.0 };
            let mut other = h.clone();
            let a = h.accept(&sample, 0.002, max_step);
            other.gap = other.gap.saturating_add(sample.missed);
            let b = other.accept_general(&sample, 0.002, max_step);
            assert_eq!(a.map(Real::to_bits), b.map(Real::to_bits), "sample {k}: {q:?}");
            assert!(h.same_state(&other), "sample {k}: {q:?}");
            if a.is_ok() {
                if sample.dq.is_none() && q.iter().all(|v| v.is_finite()) { fast += 1 } else { general += 1 }
            }
        }
        assert!(fast > 50_000 && general > 1_000, "{fast} one-pass, {general} general");
    }
}
