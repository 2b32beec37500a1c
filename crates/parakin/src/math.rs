//! Core numeric types and small planar helpers shared by every module.
//!
//! Everything is SI: metres, radians, seconds. A pose is `Vector3` `(x, y, psi)` of the platform's
//! reference point E (docs/formats.md#conventions); planar vectors are `Vector2`.

#[allow(unused_imports)]
use crate::prelude::*;
pub use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// The scalar type of the whole crate.
pub type Real = f64;

/// A platform pose `(x \[m\], y \[m\], psi \[rad\])`; also used for its velocity and acceleration.
pub type Pose = Vector3<Real>;

/// Tolerance used to call a floating-point quantity zero in geometric tests \[m or rad\].
pub const GEOMETRY_EPS: Real = 1e-12;

/// The perpendicular of `v`, rotated by +90 degrees: `(-v_y, v_x)`.
#[inline]
#[must_use]
pub fn perp(v: &Vector2<Real>) -> Vector2<Real> {
    Vector2::new(-v.y, v.x)
}

/// The planar cross product `a_x b_y - a_y b_x` (the z component of `a x b`).
#[inline]
#[must_use]
pub fn cross(a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    a.x * b.y - a.y * b.x
}

/// Rotates `v` by the angle whose cosine and sine are `c` and `s`.
#[inline]
#[must_use]
pub fn rotate(c: Real, s: Real, v: &Vector2<Real>) -> Vector2<Real> {
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Folds an angle difference into `(-pi, pi]`.
///
/// ```
/// # use parakin::math::wrap_angle;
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
