//! The local frame of a path: what every geometry (lines, spirals, cubics, blends) gives at an
//! arc length.

use crate::math::{Real, Vector2};

/// Point, unit tangent and signed curvature at one arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Point \[m\].
    pub point: Vector2<Real>,
    /// Unit tangent.
    pub tangent: Vector2<Real>,
    /// Signed curvature \[1/m\], positive to the left.
    pub curvature: Real,
}
