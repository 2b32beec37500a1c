//! Corner blends: a curvature-continuous (G2) curve that replaces a corner between two segments
//! and stays within a tolerance of the programmed path.
//!
//! The blend is the quintic Hermite curve P(u), u in [0, 1], that meets position, tangent and
//! curvature of both neighbours where it joins them: P(0) = A, P'(0) = m T_A,
//! P''(0) = kappa_A m^2 N_A, and the same at B (T the unit tangent, N = perp(T) the left normal,
//! kappa the signed curvature). With P' parallel to T and the tangential part of P'' zero at both
//! ends, the blend's curvature cross(P', P'') / |P'|^3 equals kappa_A at A and kappa_B at B, so the
//! path stays curvature-continuous (a line's kappa = 0 included) and the normal acceleration
//! v^2 kappa does not jump where the blend joins. (A circular-arc blend would be tangent-continuous
//! only: its curvature jumps at both ends.)
//!
//! **Where the blend starts and ends.** A and B lie at the same arc length d before and after the
//! corner (symmetric trims). The blend leaves the programmed path by at most `tolerance`: its
//! deviation — the largest distance of its points from the removed part of the path, and its
//! closest approach to the corner point — is measured on 65 points of the blend. For two lines it
//! grows exactly linearly with d (the blend of trim d is the blend of trim 1 scaled by d), so d is
//! found in one step; for curved neighbours a few secant steps on d. Each blend takes at most
//! half of each neighbouring segment (a quarter where that segment turns the platform, so that
//! the turn keeps half of its segment), so the blends of neighbouring corners never overlap; on
//! short segments (CAM output) a blend is therefore shorter than the tolerance alone would allow,
//! and sharper: its corner speed is lower.
//!
//! **Shape.** The magnitude m of P' at both ends is a multiple of the chord |B - A|; of a few
//! multiples the one with the smallest peak curvature is taken (for a line–line corner of angle
//! theta that peak is about 1.5 theta / d).

use super::cubic::{BlendCurve, Piece, Quintic};
use super::frame::Frame;
use super::geometry::Geometry;
use crate::math::DIVISION_GUARD;
use crate::math::{Real, Vector2, cross, perp};

/// Points of the blend on which its deviation and peak curvature are measured.
const PROBES: usize = 64;

/// Multiples of the chord tried for the end-derivative magnitude m.
const SHAPES: [Real; 4] = [0.7, 0.85, 1.0, 1.2];

/// A corner blend and what it costs.
#[derive(Debug, Clone, PartialEq)]
pub struct Blend {
    /// The curve, from the trim point on the segment before to the trim point on the one after.
    pub curve: BlendCurve,
    /// The arc length trimmed from the end of the segment before and from the start of the one
    /// after \[m\].
    pub trim: Real,
    /// Its deviation from the programmed path \[m\] (<= the tolerance).
    pub deviation: Real,
    /// Its largest |curvature| \[1/m\].
    pub max_curvature: Real,
}

fn quintic_between(a: &Frame, b: &Frame, shape: Real) -> Quintic {
    let m = (b.point - a.point).norm() * shape;
    Quintic::hermite(
        a.point,
        a.tangent * m,
        perp(&a.tangent) * (a.curvature * m * m),
        b.point,
        b.tangent * m,
        perp(&b.tangent) * (b.curvature * m * m),
    )
}

fn peak_curvature(q: &Quintic) -> Real {
    (0..=PROBES)
        .map(|j| {
            let u = j as Real / PROBES as Real;
            let (d1, d2) = (q.d1(u), q.d2(u));
            let sp = d1.norm();
            if sp > DIVISION_GUARD { (cross(&d1, &d2) / sp.powi(3)).abs() } else { Real::INFINITY }
        })
        .fold(0.0, Real::max)
}

/// Distance from `p` to the segment `a`-`b`.
fn to_segment(p: &Vector2<Real>, a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    let d = b - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 { ((p - a).dot(&d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a + d * t - p).norm()
}

/// The removed part of the path as a polyline: the last `trim` of `before`, the first `trim`
/// of `after` (two points per line, 17 per curve).
fn removed(before: &Geometry, after: &Geometry, trim: Real) -> Vec<Vector2<Real>> {
    let mut pts = Vec::with_capacity(35);
    let lb = before.length();
    let steps = |g: &Geometry| if matches!(g, Geometry::Line(_)) { 1 } else { 16 };
    let n = steps(before);
    for j in 0..=n {
        pts.push(before.frame(lb - trim + trim * j as Real / n as Real).point);
    }
    let n = steps(after);
    for j in 1..=n {
        pts.push(after.frame(trim * j as Real / n as Real).point);
    }
    pts
}

/// Deviation of the quintic from the removed polyline and from the corner point.
fn deviation(q: &Quintic, removed: &[Vector2<Real>], corner: &Vector2<Real>) -> Real {
    let mut worst: Real = 0.0;
    let mut closest = Real::INFINITY;
    for j in 0..=PROBES {
        let p = q.point(j as Real / PROBES as Real);
        let d = removed.windows(2).map(|w| to_segment(&p, &w[0], &w[1])).fold(Real::INFINITY, Real::min);
        worst = worst.max(d);
        closest = closest.min((p - corner).norm());
    }
    worst.max(closest)
}

fn blend_at(before: &Geometry, after: &Geometry, trim: Real) -> (Quintic, Real, Real) {
    let a = before.frame(before.length() - trim);
    let b = after.frame(trim);
    let corner = after.frame(0.0).point;
    let rem = removed(before, after, trim);
    let mut best: Option<(Quintic, Real)> = None;
    for shape in SHAPES {
        let q = quintic_between(&a, &b, shape);
        let k = peak_curvature(&q);
        if best.as_ref().is_none_or(|(_, kb)| k < *kb) {
            best = Some((q, k));
        }
    }
    let (q, k) = best.expect("SHAPES is not empty");
    let dev = deviation(&q, &rem, &corner);
    (q, k, dev)
}

/// The blend of the corner where `before` ends and `after` starts, within `tolerance` \[m\] of
/// the programmed path, trimming at most `max_trim` \[m\] of either segment. `None` where no
/// blend of positive length fits (a zero `max_trim`).
#[must_use]
pub fn corner_blend(before: &Geometry, after: &Geometry, tolerance: Real, max_trim: Real) -> Option<Blend> {
    if !(max_trim > 0.0 && tolerance > 0.0) {
        return None;
    }
    let mut trim = max_trim;
    let (mut q, mut k, mut dev) = blend_at(before, after, trim);
    // Secant steps on the trim: exact in one step for two lines (the deviation is linear in it).
    for _ in 0..12 {
        if dev <= tolerance {
            break;
        }
        trim *= 0.995 * tolerance / dev;
        (q, k, dev) = blend_at(before, after, trim);
    }
    if dev > tolerance || !k.is_finite() {
        return None;
    }
    Some(Blend { curve: BlendCurve::new(vec![q]), trim, deviation: dev, max_curvature: k })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::geometry::Line;

    fn v(x: Real, y: Real) -> Vector2<Real> {
        Vector2::new(x, y)
    }

    #[test]
    fn hermite_meets_its_end_conditions() {
        let (p0, v0, a0) = (v(0.1, 0.2), v(1.0, -0.5), v(0.3, 2.0));
        let (p1, v1, a1) = (v(1.0, 1.5), v(-0.2, 1.0), v(-1.0, 0.5));
        let q = Quintic::hermite(p0, v0, a0, p1, v1, a1);
        for (x, y) in [
            (q.point(0.0), p0),
            (q.d1(0.0), v0),
            (q.d2(0.0), a0),
            (q.point(1.0), p1),
            (q.d1(1.0), v1),
            (q.d2(1.0), a1),
        ] {
            assert!((x - y).norm() < 1e-13, "{x} {y}");
        }
        // derivatives against finite differences
        let h = 1e-6;
        for u in [0.2, 0.5, 0.9] {
            let fd1 = (q.point(u + h) - q.point(u - h)) / (2.0 * h);
            let fd2 = (q.d1(u + h) - q.d1(u - h)) / (2.0 * h);
            assert!((fd1 - q.d1(u)).norm() < 1e-8 && (fd2 - q.d2(u)).norm() < 1e-7);
        }
    }

    #[test]
    fn line_corner_blend_is_g2_and_within_tolerance() {
        let before = Geometry::Line(Line::new(v(0.0, 0.0), v(0.1, 0.0)));
        let after = Geometry::Line(Line::new(v(0.1, 0.0), v(0.1, 0.1)));
        let b = corner_blend(&before, &after, 1e-4, 0.05).unwrap();
        assert!(b.deviation <= 1e-4 && b.deviation > 0.9e-4, "{}", b.deviation);
        let f0 = b.curve.frame(0.0);
        let f1 = b.curve.frame(b.curve.length());
        assert!((f0.point - v(0.1 - b.trim, 0.0)).norm() < 1e-12 && f0.curvature.abs() < 1e-9);
        assert!((f1.point - v(0.1, b.trim)).norm() < 1e-12 && f1.curvature.abs() < 1e-9);
        assert!((f0.tangent - v(1.0, 0.0)).norm() < 1e-12 && (f1.tangent - v(0.0, 1.0)).norm() < 1e-12);
        // the deviation is linear in the trim: a larger tolerance scales the blend
        let c = corner_blend(&before, &after, 2e-4, 0.05).unwrap();
        assert!((c.trim / b.trim - 2.0).abs() < 1e-9, "{} {}", c.trim, b.trim);
        assert!((b.max_curvature / c.max_curvature - 2.0).abs() < 1e-6);
        // a short segment limits the trim
        let d = corner_blend(&before, &after, 1.0, 0.01).unwrap();
        assert_eq!(d.trim, 0.01);
    }
}
