//! Core numeric types and small planar helpers shared by every module.
//!
//! Everything is SI: metres, radians, seconds. A pose is `Vector3` `(x, y, psi)` of the platform's
//! reference point E (docs/formats.md#conventions); planar vectors are `Vector2`.

#[allow(unused_imports)]
use crate::prelude::*;
pub(crate) use nalgebra::{Matrix3, Vector2, Vector3};

/// The scalar type of the whole crate.
pub type Real = f64;

/// A platform pose `(x \[m\], y \[m\], psi \[rad\])`; also used for its velocity and acceleration.
pub type Pose = Vector3<Real>;

// The tolerances that recur across modules, named once. A tolerance used in one place only is
// named (or explained) where it is used.

/// A length below which a geometric quantity (a radius, a chord, a sweep, a curve's speed
/// |r'(u)|) counts as zero: about 10^4 roundings of a coordinate of the unit workspace \[m or rad\].
#[cfg_attr(not(feature = "std"), allow(dead_code))] // its users (paths, G-code) need std
pub(crate) const GEOMETRY_EPS: Real = 1e-12;

/// Two instants closer than this are one \[s\]: sample times are sums of Ts and carry rounding,
/// and 1e-12 s is far below any practical sampling period (a 1 MHz loop has Ts = 1e-6 s).
#[cfg_attr(not(feature = "std"), allow(dead_code))]
pub(crate) const TIME_EPS: Real = 1e-12;

/// Guards a division by a quantity that is zero only in a degenerate case. It is not a tolerance
/// (any positive number far below the data's scale would do) \[-\].
pub(crate) const DIVISION_GUARD: Real = 1e-300;

/// The perpendicular of `v`, rotated by +90 degrees: `(-v_y, v_x)`.
#[inline]
#[must_use]
pub(crate) fn perp(v: &Vector2<Real>) -> Vector2<Real> {
    Vector2::new(-v.y, v.x)
}

/// The planar cross product `a_x b_y - a_y b_x` (the z component of `a x b`).
#[inline]
#[must_use]
pub(crate) fn cross(a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    a.x * b.y - a.y * b.x
}

/// Rotates `v` by the angle whose cosine and sine are `c` and `s`.
#[inline]
#[must_use]
pub(crate) fn rotate(c: Real, s: Real, v: &Vector2<Real>) -> Vector2<Real> {
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Folds an angle difference into `(-pi, pi]`.
///
/// ```
/// # use parakin::wrap_angle;
/// assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
/// assert!((wrap_angle(-0.25) + 0.25).abs() < 1e-15);
/// ```
#[inline]
#[must_use]
pub fn wrap_angle(a: Real) -> Real {
    use core::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    // `%` is exact (fmod), so this stays in range for any magnitude (a found by fuzzing: the
    // round-based form left multiples of 2 pi of 1e175-rad inputs unreduced).
    let r = a % TAU;
    if r > PI {
        r - TAU
    } else if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// Returns the representative of `angle` (mod 2 pi) nearest to `reference`: the unwrapping step that
/// keeps angles continuous along a trajectory (docs/formats.md#conventions).
#[inline]
#[must_use]
pub fn unwrap_near(angle: Real, reference: Real) -> Real {
    reference + wrap_angle(angle - reference)
}
