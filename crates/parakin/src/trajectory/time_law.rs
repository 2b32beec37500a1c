//! The paper's time law (eqs. 5–14) and its quintic completion (docs/planning.md#the-path-file).
//!
//! Along one segment (or one phase of one) the path parameter s(t) follows the acceleration
//! polynomial a = a0 + a1 t + a2 t^2 (eq. 7), so v (eq. 8) and s (eq. 9, a quartic) with the
//! boundary conditions of eq. (10): v(0) = v_i, s(0) = 0, a(0) = 0, v(T) = v_f, s(T) = s_f,
//! a(T) = 0. The same holds for psi with alpha, omega (eqs. 11–14).
//!
//! a(0) = 0 forces a0 = 0, and the three remaining conditions at T then fix a1 and a2 *only* when
//! T = 2 s_f / (v_i + v_f), eq. (6). With T rounded up to a multiple of Ts (or set by the other
//! coordinate), the quartic cannot meet them all; the profile is then the unique quintic
//! a = a1 t + a2 t^2 + a3 t^3. Writing A1 = a1 T^2, A2 = a2 T^3, A3 = a3 T^4 \[m/s\], the conditions
//! a(T) = 0, v(T) = v_f, s(T) = s_f give
//! A3 = 120 (s_f / T - (v_i + v_f) / 2),  A2 = -6 (v_f - v_i) - 1.5 A3,  A1 = 6 (v_f - v_i) + 0.5 A3,
//! so A3 = 0 — the quartic of eq. (9), a2 = 6 (v_i - v_f) / T^3, a1 = -a2 T — exactly when T is
//! the time of eq. (6).

use crate::error::PlanError;
use crate::error::{Error, Result};
use crate::math::DIVISION_GUARD;
use crate::math::Real;
#[allow(unused_imports)]
use crate::prelude::*;

/// A time within this of a whole multiple of Ts is that multiple \[s\] (docs/planning.md#the-path-file).
pub const ROUNDING_TOLERANCE: Real = 1e-9;

/// The number of samples k with k Ts >= t (t rounded up to a whole multiple of Ts, eq. 15).
#[must_use]
pub fn samples_for(t: Real, ts: Real) -> u64 {
    let k = (t / ts).round();
    if (k * ts - t).abs() <= ROUNDING_TOLERANCE { k.max(0.0) as u64 } else { (t / ts).ceil().max(0.0) as u64 }
}

/// One polynomial profile s(t) = v_i t + a1 t^3/6 + a2 t^4/12 + a3 t^5/20 on [0, T].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Duration T \[s\].
    pub duration: Real,
    /// Distance s_f (or angle) covered \[m or rad\].
    pub distance: Real,
    /// Start speed v_i.
    pub v_start: Real,
    /// End speed v_f.
    pub v_end: Real,
    /// Coefficients a1 \[/s^3\], a2 \[/s^4\], a3 \[/s^5\] of a = a1 t + a2 t^2 + a3 t^3 (a0 = 0).
    pub a: [Real; 3],
}

impl Profile {
    /// The profile that covers `distance` in `duration` from speed `v_start` to `v_end` with zero
    /// acceleration at both ends: eq. (9) when `duration` is the time of eq. (6), the quintic
    /// otherwise (module docs). A zero duration is only allowed for a zero distance.
    #[must_use]
    pub fn with_duration(distance: Real, v_start: Real, v_end: Real, duration: Real) -> Self {
        if duration <= 0.0 {
            return Self { duration: 0.0, distance, v_start, v_end, a: [0.0; 3] };
        }
        let t = duration;
        let dv = v_end - v_start;
        let a3 = 120.0 * (distance / t - 0.5 * (v_start + v_end));
        let a2 = -6.0 * dv - 1.5 * a3;
        let a1 = 6.0 * dv + 0.5 * a3;
        Self { duration, distance, v_start, v_end, a: [a1 / (t * t), a2 / (t * t * t), a3 / (t * t * t * t)] }
    }

    /// The paper's profile with explicit end speeds: T from eq. (6), rounded up to a whole multiple
    /// of `ts` (eq. 15). Errors where eq. (6) has no answer (a zero speed sum with a distance to go).
    pub fn paper(distance: Real, v_start: Real, v_end: Real, ts: Real) -> Result<Self> {
        let t = paper_time(distance, v_start, v_end)?;
        Ok(Self::with_duration(distance, v_start, v_end, samples_for(t, ts) as Real * ts))
    }

    /// (s, v, a) at time `t` in [0, T].
    #[must_use]
    pub fn eval(&self, t: Real) -> (Real, Real, Real) {
        let [a1, a2, a3] = self.a;
        let t = t.clamp(0.0, self.duration);
        let t2 = t * t;
        // eqs. (7)–(9), with the quintic term
        let s = self.v_start * t + t2 * t * (a1 / 6.0 + t * (a2 / 12.0 + t * a3 / 20.0));
        let v = self.v_start + t2 * (a1 / 2.0 + t * (a2 / 3.0 + t * a3 / 4.0));
        let a = t * (a1 + t * (a2 + t * a3));
        (s, v, a)
    }

    /// Times in (0, T) where the polynomial `c0 + c1 t + c2 t^2` vanishes.
    fn roots(&self, c0: Real, c1: Real, c2: Real) -> impl Iterator<Item = Real> {
        let mut out = [f64::NAN; 2];
        if c2.abs() > DIVISION_GUARD {
            let d = c1 * c1 - 4.0 * c2 * c0;
            if d >= 0.0 {
                let sq = d.sqrt();
                out = [(-c1 - sq) / (2.0 * c2), (-c1 + sq) / (2.0 * c2)];
            }
        } else if c1.abs() > DIVISION_GUARD {
            out[0] = -c0 / c1;
        }
        let t_end = self.duration;
        out.into_iter().filter(move |t| *t > 0.0 && *t < t_end)
    }

    /// The smallest and largest speed over the profile (exact: at the ends or where a = 0).
    #[must_use]
    pub fn speed_range(&self) -> (Real, Real) {
        let [a1, a2, a3] = self.a;
        let mut lo = self.v_start.min(self.v_end);
        let mut hi = self.v_start.max(self.v_end);
        for t in self.roots(a1, a2, a3) {
            let v = self.eval(t).1;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    }

    /// The largest |acceleration| over the profile (exact: where the jerk vanishes).
    #[must_use]
    pub fn max_abs_accel(&self) -> Real {
        let [a1, a2, a3] = self.a;
        self.roots(a1, 2.0 * a2, 3.0 * a3).map(|t| self.eval(t).2.abs()).fold(0.0, Real::max)
    }
}

/// The segment time of eq. (6) for one coordinate: 2 s / (v_i + v_f), 0 for no motion.
pub fn paper_time(distance: Real, v_start: Real, v_end: Real) -> Result<Real> {
    let sum = v_start + v_end;
    if distance == 0.0 {
        return Ok(0.0);
    }
    let t = 2.0 * distance / sum;
    if sum == 0.0 || !t.is_finite() || t <= 0.0 {
        return Err(Error::Plan(PlanError::NoTime { distance, v_start, v_end }));
    }
    Ok(t)
}
