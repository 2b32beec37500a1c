//! Piecewise cubic curves — the Ferguson (Hermite) cubic, the cubic Bézier curve and cubic
//! B-splines — with a numerical arc-length parameterisation (eq. 4a has no closed form here).
//!
//! Each piece is P(u) = c0 + c1 u + c2 u^2 + c3 u^3, u in [0, 1]. The arc length is tabulated at
//! [`NODES`] sub-intervals per piece by the 8-point Gauss–Legendre rule (the integrand |P'(u)| is
//! the square root of a quartic: smooth, and integrated to ~1e-15 relative away from cusps), and
//! s -> u is inverted by Newton's method from the nearest node, safeguarded by bisection.

use super::frame::Frame;
use super::quadrature::gauss8;
use crate::math::{DIVISION_GUARD, GEOMETRY_EPS};
use crate::math::{Real, Vector2, cross};

/// Arc-length table nodes per cubic piece.
pub(crate) const NODES: usize = 32;

/// A polynomial piece P(u), u in [0, 1], with its first two derivatives: what [`PolyPath`]
/// needs for its arc-length table and frames.
pub trait Piece {
    /// P(u).
    fn point(&self, u: Real) -> Vector2<Real>;
    /// P'(u).
    fn d1(&self, u: Real) -> Vector2<Real>;
    /// P''(u).
    fn d2(&self, u: Real) -> Vector2<Real>;
}

/// One cubic piece in power form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cubic {
    /// Coefficients c0..c3.
    pub c: [Vector2<Real>; 4],
}

impl Cubic {
    /// The Ferguson cubic from `p0` to `p1` with end tangent vectors `t0`, `t1` (P'(0), P'(1)).
    #[must_use]
    pub fn hermite(p0: Vector2<Real>, t0: Vector2<Real>, p1: Vector2<Real>, t1: Vector2<Real>) -> Self {
        Self { c: [p0, t0, (p1 - p0) * 3.0 - t0 * 2.0 - t1, (p0 - p1) * 2.0 + t0 + t1] }
    }

    /// The cubic Bézier curve with control points `b0..b3`.
    #[must_use]
    pub fn bezier(b0: Vector2<Real>, b1: Vector2<Real>, b2: Vector2<Real>, b3: Vector2<Real>) -> Self {
        Self { c: [b0, (b1 - b0) * 3.0, (b2 - b1 * 2.0 + b0) * 3.0, b3 - b2 * 3.0 + b1 * 3.0 - b0] }
    }
}

impl Piece for Cubic {
    fn point(&self, u: Real) -> Vector2<Real> {
        let c = &self.c;
        c[0] + (c[1] + (c[2] + c[3] * u) * u) * u
    }

    fn d1(&self, u: Real) -> Vector2<Real> {
        let c = &self.c;
        c[1] + (c[2] * 2.0 + c[3] * (3.0 * u)) * u
    }

    fn d2(&self, u: Real) -> Vector2<Real> {
        self.c[2] * 2.0 + self.c[3] * (6.0 * u)
    }
}

fn speed<P: Piece>(p: &P, u: Real) -> Real {
    p.d1(u).norm()
}

/// max |curvature| of `p` over u in [a, b]: 5 samples, the largest refined by a golden-section
/// search between its neighbours (12 steps: the bracket shrinks to 0.3 % and the curvature,
/// flat at its maximum, is found to ~1e-5 relative).
fn max_kappa<P: Piece>(p: &P, a: Real, b: Real) -> Real {
    let kappa = |u: Real| {
        let (d1, d2) = (p.d1(u), p.d2(u));
        let sp = d1.norm();
        if sp > GEOMETRY_EPS { (cross(&d1, &d2) / sp.powi(3)).abs() } else { 0.0 }
    };
    const N: usize = 4;
    let h = (b - a) / N as Real;
    let ks: [Real; N + 1] = core::array::from_fn(|j| kappa(a + h * j as Real));
    let (j, &kj) = ks.iter().enumerate().fold((0, &0.0), |best, x| if x.1 > best.1 { x } else { best });
    let mut m = kj;
    if h > 0.0 {
        let (mut lo, mut hi) = (a + h * (j as Real - 1.0).max(0.0), a + h * ((j + 1).min(N) as Real));
        const G: Real = 0.618_033_988_749_894_8;
        for _ in 0..12 {
            let (c, d) = (hi - G * (hi - lo), lo + G * (hi - lo));
            if kappa(c) > kappa(d) {
                hi = d;
            } else {
                lo = c;
            }
        }
        m = m.max(kappa(0.5 * (lo + hi)));
    }
    m
}

/// A chain of polynomial pieces with its arc-length table.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyPath<P> {
    pieces: Vec<P>,
    /// Cumulative arc length at the nodes: piece i, node j at `table[i * NODES + j]`; one more at the end.
    table: Vec<Real>,
}

/// A chain of cubic pieces (Hermite, Bézier, B-spline).
pub type CubicPath = PolyPath<Cubic>;

impl<P: Piece> PolyPath<P> {
    /// Builds the path and its arc-length table. Pieces must join (each ends where the next starts).
    #[must_use]
    pub fn new(pieces: Vec<P>) -> Self {
        let mut table = Vec::with_capacity(pieces.len() * NODES + 1);
        let mut s = 0.0;
        for p in &pieces {
            for j in 0..NODES {
                table.push(s);
                let (a, b) = (j as Real / NODES as Real, (j + 1) as Real / NODES as Real);
                s += gauss8(a, b, |u| speed(p, u));
            }
        }
        table.push(s);
        Self { pieces, table }
    }

    /// The pieces.
    #[must_use]
    pub fn pieces(&self) -> &[P] {
        &self.pieces
    }

    /// Total arc length \[m\].
    #[must_use]
    pub fn length(&self) -> Real {
        *self.table.last().unwrap_or(&0.0)
    }

    /// The piece and parameter u at arc length `s`.
    #[must_use]
    pub fn locate(&self, s: Real) -> (usize, Real) {
        let s = s.clamp(0.0, self.length());
        // the last node whose length is <= s
        let k = self.table.partition_point(|&v| v <= s).saturating_sub(1).min(self.table.len() - 2);
        let (piece, node) = (k / NODES, k % NODES);
        let p = &self.pieces[piece];
        let (mut lo, mut hi) = (node as Real / NODES as Real, (node + 1) as Real / NODES as Real);
        let (s_lo, s_hi) = (self.table[k], self.table[k + 1]);
        let a = lo;
        let mut u = if s_hi > s_lo { lo + (hi - lo) * (s - s_lo) / (s_hi - s_lo) } else { lo };
        for _ in 0..60 {
            let f = s_lo + gauss8(a, u, |v| speed(p, v)) - s;
            if f.abs() <= 1e-16 * (1.0 + s) {
                break;
            }
            if f > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let d = speed(p, u);
            let next = if d > DIVISION_GUARD { u - f / d } else { f64::NAN };
            // Newton inside the bracket, bisection otherwise.
            let next = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
            let done = (next - u).abs() <= 1e-17;
            u = next;
            if done {
                break;
            }
        }
        (piece, u)
    }

    /// Point, unit tangent and curvature at arc length `s`.
    #[must_use]
    pub fn frame(&self, s: Real) -> Frame {
        let (i, u) = self.locate(s);
        let p = &self.pieces[i];
        let d1 = p.d1(u);
        let d2 = p.d2(u);
        let speed = d1.norm();
        if speed <= DIVISION_GUARD {
            // A cusp (degenerate control points): the tangent is the direction of P''.
            let t = d2.try_normalize(0.0).unwrap_or(Vector2::new(1.0, 0.0));
            return Frame { point: p.point(u), tangent: t, curvature: 0.0 };
        }
        Frame { point: p.point(u), tangent: d1 / speed, curvature: cross(&d1, &d2) / speed.powi(3) }
    }

    /// The arc length at parameter `u` of piece `i` (the table and one Gauss–Legendre rule).
    #[must_use]
    pub fn arc_length_at(&self, i: usize, u: Real) -> Real {
        let u = u.clamp(0.0, 1.0);
        let node = ((u * NODES as Real).floor() as usize).min(NODES - 1);
        let a = node as Real / NODES as Real;
        let p = &self.pieces[i];
        self.table[i * NODES + node] + gauss8(a, u, |v| speed(p, v))
    }

    /// The signed curvature and its derivative along the arc length at `s` \[1/m, 1/m^2\]
    /// (one arc-length inversion; the derivative by a central difference in the parameter).
    #[must_use]
    pub fn curvature_slope(&self, s: Real) -> (Real, Real) {
        let (i, u) = self.locate(s);
        let p = &self.pieces[i];
        let k = |u: Real| {
            let (d1, d2) = (p.d1(u), p.d2(u));
            let sp = d1.norm();
            if sp > DIVISION_GUARD { cross(&d1, &d2) / sp.powi(3) } else { 0.0 }
        };
        let h = 1e-5;
        let (lo, hi) = ((u - h).max(0.0), (u + h).min(1.0));
        let sp = speed(p, u);
        let slope = if hi > lo && sp > DIVISION_GUARD { (k(hi) - k(lo)) / ((hi - lo) * sp) } else { 0.0 };
        (k(u), slope)
    }

    /// Cells of equal parameter steps, `per_piece` a piece: (s0, s1, max |curvature| over the
    /// cell), all in the parameter (no arc-length inversion).
    #[must_use]
    pub fn parameter_cells(&self, per_piece: usize) -> Vec<(Real, Real, Real)> {
        let mut out = Vec::with_capacity(self.pieces.len() * per_piece);
        for (i, p) in self.pieces.iter().enumerate() {
            let mut s0 = self.table[i * NODES];
            for j in 0..per_piece {
                let (a, b) = (j as Real / per_piece as Real, (j + 1) as Real / per_piece as Real);
                let s1 =
                    if j + 1 == per_piece { self.table[(i + 1) * NODES] } else { self.arc_length_at(i, b) };
                out.push((s0, s1, max_kappa(p, a, b)));
                s0 = s1;
            }
        }
        out
    }

    /// max |curvature| over the arc lengths [s0, s1]: sampled at 9 points of the parameter per
    /// piece the range touches, the largest then refined by a golden-section search between its
    /// neighbours (cheap: in the parameter u, no arc-length inversion inside).
    #[must_use]
    pub fn max_curvature_between(&self, s0: Real, s1: Real) -> Real {
        let (i0, u0) = self.locate(s0);
        let (i1, u1) = self.locate(s1);
        let mut m: Real = 0.0;
        for i in i0..=i1 {
            let a = if i == i0 { u0 } else { 0.0 };
            let b = if i == i1 { u1 } else { 1.0 };
            if b >= a {
                m = m.max(max_kappa(&self.pieces[i], a, b));
            }
        }
        m
    }

    /// max |curvature|: sampled at 8 points per table node, each local maximum then refined by a
    /// golden-section search between its neighbours (so the speed cap sqrt(accel / kappa_max) holds).
    #[must_use]
    pub fn max_curvature(&self) -> Real {
        let kappa = |p: &P, u: Real| {
            let (d1, d2) = (p.d1(u), p.d2(u));
            let sp = d1.norm();
            if sp > GEOMETRY_EPS { (cross(&d1, &d2) / sp.powi(3)).abs() } else { 0.0 }
        };
        let m_samples = NODES * 8;
        let step = 1.0 / m_samples as Real;
        let mut m: Real = 0.0;
        for p in &self.pieces {
            let k: Vec<Real> = (0..=m_samples).map(|j| kappa(p, j as Real * step)).collect();
            for j in 0..=m_samples {
                let left = if j > 0 { k[j - 1] } else { Real::NEG_INFINITY };
                let right = if j < m_samples { k[j + 1] } else { Real::NEG_INFINITY };
                m = m.max(k[j]);
                if k[j] >= left && k[j] >= right {
                    let (mut a, mut b) = (
                        ((j as Real) - 1.0).max(0.0) * step,
                        ((j as Real) + 1.0).min(m_samples as Real) * step,
                    );
                    const G: Real = 0.618_033_988_749_894_8;
                    for _ in 0..60 {
                        let (c, d) = (b - G * (b - a), a + G * (b - a));
                        if kappa(p, c) > kappa(p, d) {
                            b = d;
                        } else {
                            a = c;
                        }
                    }
                    m = m.max(kappa(p, 0.5 * (a + b)));
                }
            }
        }
        m
    }
}

// ---------------------------------------------------------------------------------------------
// The quintic piece of the corner blends (blend.rs), kept beside the cubic ones so that a
// `Geometry` holds a blend curve without the geometry importing the blends' construction.

/// A quintic piece in power form: P(u) = c0 + c1 u + ... + c5 u^5.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    /// Coefficients c0..c5.
    pub c: [Vector2<Real>; 6],
}

impl Quintic {
    /// The quintic Hermite curve with end points `p0`, `p1`, first derivatives `v0`, `v1` and
    /// second derivatives `a0`, `a1` (at u = 0 and u = 1).
    #[must_use]
    pub fn hermite(
        p0: Vector2<Real>,
        v0: Vector2<Real>,
        a0: Vector2<Real>,
        p1: Vector2<Real>,
        v1: Vector2<Real>,
        a1: Vector2<Real>,
    ) -> Self {
        // The quintic Hermite basis written in powers of u.
        let c3 = (p1 - p0) * 10.0 - v0 * 6.0 - v1 * 4.0 - a0 * 1.5 + a1 * 0.5;
        let c4 = (p0 - p1) * 15.0 + v0 * 8.0 + v1 * 7.0 + a0 * 1.5 - a1;
        let c5 = (p1 - p0) * 6.0 - v0 * 3.0 - v1 * 3.0 - a0 * 0.5 + a1 * 0.5;
        Self { c: [p0, v0, a0 * 0.5, c3, c4, c5] }
    }
}

impl Piece for Quintic {
    fn point(&self, u: Real) -> Vector2<Real> {
        let c = &self.c;
        c[0] + (c[1] + (c[2] + (c[3] + (c[4] + c[5] * u) * u) * u) * u) * u
    }

    fn d1(&self, u: Real) -> Vector2<Real> {
        let c = &self.c;
        c[1] + (c[2] * 2.0 + (c[3] * 3.0 + (c[4] * 4.0 + c[5] * (5.0 * u)) * u) * u) * u
    }

    fn d2(&self, u: Real) -> Vector2<Real> {
        let c = &self.c;
        c[2] * 2.0 + (c[3] * 6.0 + (c[4] * 12.0 + c[5] * (20.0 * u)) * u) * u
    }
}

/// A blend curve (one quintic piece with its arc-length table): `corner_blend` makes it.
pub type BlendCurve = PolyPath<Quintic>;
