//! The planar curves of a path: lines, Archimedean spirals (circular arcs are the special case
//! b = 0) and piecewise cubics (Ferguson/Hermite, Bézier, B-splines, in `cubic.rs`), each
//! parameterised by its arc length s (eq. 4a) with point, unit tangent and signed curvature
//! (positive turning left), so that the acceleration x'' = T s'' + N kappa s'^2 has its
//! centripetal term.

use super::cubic::{BlendCurve, CubicPath};
use super::frame::Frame;
use super::quadrature::composite;
use crate::error::PlanError;
use crate::error::{Error, GeometryError, Result};
use crate::math::GEOMETRY_EPS;
use crate::math::{Real, Vector2, cross, perp};

/// A straight line.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    start: Vector2<Real>,
    dir: Vector2<Real>,
    length: Real,
}

impl Line {
    /// The line from `start` to `end` (a zero length is allowed: a pure rotation).
    #[must_use]
    pub fn new(start: Vector2<Real>, end: Vector2<Real>) -> Self {
        let d = end - start;
        let length = d.norm();
        let dir = if length > 0.0 { d / length } else { Vector2::new(1.0, 0.0) };
        Self { start, dir, length }
    }
}

/// An Archimedean spiral r = r0 + b phi about `center`, swept through phi in [0, sweep] in the
/// direction `sense` (+1 counter-clockwise). A circular arc is the case b = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Spiral {
    center: Vector2<Real>,
    r0: Real,
    b: Real,
    theta0: Real,
    sweep: Real,
    sense: Real,
    length: Real,
}

/// Relative radius change below which the spiral's length is integrated numerically (the closed
/// form's difference of nearly equal terms would lose digits there).
const CLOSED_FORM_MIN_CHANGE: Real = 1e-3;

impl Spiral {
    /// A spiral from `start` about `center`, sweeping `sweep` > 0 radians in the sense `ccw`, its
    /// radius changing linearly from |start - center| to `end_radius`. If `start` is the centre,
    /// the spiral leaves it at the angle `start_angle`.
    pub fn new(
        start: Vector2<Real>,
        center: Vector2<Real>,
        sweep: Real,
        end_radius: Real,
        ccw: bool,
        start_angle: Real,
    ) -> Result<Self> {
        if !(sweep.is_finite() && sweep > 0.0) {
            return Err(Error::Plan(PlanError::Geometry(GeometryError::Sweep(sweep))));
        }
        if !(end_radius.is_finite() && end_radius >= 0.0) {
            return Err(Error::Plan(PlanError::Geometry(GeometryError::EndRadius(end_radius))));
        }
        let d = start - center;
        let r0 = d.norm();
        let theta0 = if r0 > GEOMETRY_EPS { d.y.atan2(d.x) } else { start_angle };
        let b = (end_radius - r0) / sweep;
        if r0 <= GEOMETRY_EPS && end_radius <= GEOMETRY_EPS {
            return Err(Error::Plan(PlanError::Geometry(GeometryError::NoLength)));
        }
        let mut s = Self { center, r0, b, theta0, sweep, sense: if ccw { 1.0 } else { -1.0 }, length: 0.0 };
        s.length = s.length_to(sweep);
        Ok(s)
    }

    /// A circular arc from `start` about `center` to `end` (`ccw` or clockwise); `end == start` is a
    /// full circle. A radius mismatch up to `tolerance` \[m\] is absorbed by a spiral that ends
    /// exactly at `end`; a larger one is an error.
    pub fn arc(
        start: Vector2<Real>,
        center: Vector2<Real>,
        end: Vector2<Real>,
        ccw: bool,
        tolerance: Real,
    ) -> Result<Self> {
        let (r0, r1) = ((start - center).norm(), (end - center).norm());
        if r0 <= GEOMETRY_EPS {
            return Err(Error::Plan(PlanError::Geometry(GeometryError::CentreAtStart)));
        }
        if (r0 - r1).abs() > tolerance {
            return Err(Error::Plan(PlanError::Geometry(GeometryError::NotOnCircle {
                start: r0,
                end: r1,
                tolerance,
            })));
        }
        let (a0, a1) =
            ((start - center).y.atan2((start - center).x), (end - center).y.atan2((end - center).x));
        let mut sweep = if ccw { a1 - a0 } else { a0 - a1 };
        sweep = sweep.rem_euclid(core::f64::consts::TAU);
        if sweep <= GEOMETRY_EPS {
            sweep = core::f64::consts::TAU; // the end is the start: a full circle
        }
        Self::new(start, center, sweep, r1, ccw, 0.0)
    }

    fn radius(&self, phi: Real) -> Real {
        self.r0 + self.b * phi
    }

    /// Arc length from phi = 0 to `phi`: the closed form of the integral of sqrt(r^2 + b^2) dphi.
    fn length_to(&self, phi: Real) -> Real {
        let b = self.b;
        let r = self.radius(phi);
        let change = (r - self.r0).abs() / r.max(self.r0);
        if b == 0.0 {
            self.r0 * phi
        } else if change >= CLOSED_FORM_MIN_CHANGE {
            // integral of sqrt(r^2 + b^2) dr = (r sqrt(r^2+b^2) + b^2 asinh(r/|b|)) / 2, dr = b dphi
            let f = |r: Real| 0.5 * (r * (r * r + b * b).sqrt() + b * b * (r / b.abs()).asinh());
            (f(r) - f(self.r0)) / b
        } else {
            let panels = 1 + (phi / (0.25 * core::f64::consts::PI)).ceil() as usize;
            composite(0.0, phi, panels, |p| (self.radius(p).powi(2) + b * b).sqrt())
        }
    }

    /// The sweep angle at arc length `s` (Newton on the length function).
    fn phi_at(&self, s: Real) -> Real {
        if self.b == 0.0 {
            return s / self.r0;
        }
        let mut phi = self.sweep * (s / self.length).clamp(0.0, 1.0);
        for _ in 0..50 {
            let speed = (self.radius(phi).powi(2) + self.b * self.b).sqrt();
            let step = (self.length_to(phi) - s) / speed;
            phi = (phi - step).clamp(0.0, self.sweep);
            if step.abs() <= 1e-15 * (1.0 + self.sweep) {
                break;
            }
        }
        phi
    }

    fn frame(&self, s: Real) -> Frame {
        let phi = self.phi_at(s.clamp(0.0, self.length));
        let theta = self.theta0 + self.sense * phi;
        let (sn, cs) = theta.sin_cos();
        let er = Vector2::new(cs, sn);
        let r = self.radius(phi);
        let b = self.b;
        // dP/dphi = b e_r + sense r e_theta; |dP/dphi| = sqrt(r^2 + b^2)
        let d = er * b + perp(&er) * (self.sense * r);
        let speed2 = r * r + b * b;
        // polar curvature (r^2 + 2 r'^2 - r r'') / (r^2 + r'^2)^(3/2) with r' = b, r'' = 0
        let curvature = self.sense * (r * r + 2.0 * b * b) / speed2.powf(1.5);
        Frame { point: self.center + er * r, tangent: d / speed2.sqrt(), curvature }
    }

    /// Whether it is a circular arc (constant curvature).
    #[must_use]
    pub fn is_arc(&self) -> bool {
        self.b == 0.0
    }

    /// The largest |curvature| along the spiral (at its smallest radius).
    fn max_curvature(&self) -> Real {
        let r = self.r0.min(self.radius(self.sweep));
        let b = self.b;
        (r * r + 2.0 * b * b) / (r * r + b * b).powf(1.5)
    }
}

/// One segment's curve.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// A straight line.
    Line(Line),
    /// A circular arc or an Archimedean spiral.
    Spiral(Spiral),
    /// A piecewise cubic: Hermite, Bézier or B-spline.
    Cubic(CubicPath),
    /// A corner blend of the planner (a curvature-continuous quintic, `blend.rs`).
    Blend(BlendCurve),
}

impl Geometry {
    /// Arc length s of the whole curve (eq. 4a) \[m\].
    #[must_use]
    pub fn length(&self) -> Real {
        match self {
            Geometry::Line(l) => l.length,
            Geometry::Spiral(s) => s.length,
            Geometry::Cubic(c) => c.length(),
            Geometry::Blend(b) => b.length(),
        }
    }

    /// Point, unit tangent and curvature at arc length `s` (clamped to the curve).
    #[must_use]
    pub fn frame(&self, s: Real) -> Frame {
        match self {
            Geometry::Line(l) => {
                Frame { point: l.start + l.dir * s.clamp(0.0, l.length), tangent: l.dir, curvature: 0.0 }
            }
            Geometry::Spiral(sp) => sp.frame(s),
            Geometry::Cubic(c) => c.frame(s),
            Geometry::Blend(b) => b.frame(s),
        }
    }

    /// An upper bound of |curvature| over the curve \[1/m\] (exact for lines and spirals, sampled
    /// densely for cubics).
    #[must_use]
    pub fn max_curvature(&self) -> Real {
        match self {
            Geometry::Line(_) => 0.0,
            Geometry::Spiral(s) => s.max_curvature(),
            Geometry::Cubic(c) => c.max_curvature(),
            Geometry::Blend(b) => b.max_curvature(),
        }
    }

    /// The end point.
    #[must_use]
    pub fn end(&self) -> Vector2<Real> {
        self.frame(self.length()).point
    }
}

/// The angle \[rad\] between two unit tangents.
#[must_use]
pub(crate) fn turn_angle(a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    cross(a, b).atan2(a.dot(b)).abs()
}
