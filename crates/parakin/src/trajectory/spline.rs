//! Cubic B-splines through, or near, a group of points (the paper's "approximation like smoothing
//! problem").
//!
//! One algorithm serves both: the cubic smoothing spline of Reinsch (as in Green & Silverman,
//! *Nonparametric Regression and Generalized Linear Models*, §2.3), fitted per coordinate over the
//! chord-length parameter t_i. It minimises sum_i |P(t_i) - p_i|^2 + lambda * integral |P''|^2;
//! with lambda = 0 it is the natural interpolating cubic spline (a C2 cubic B-spline with the
//! points as knots). The first point (where the segment starts) always has infinite weight, so the
//! path stays continuous.
//!
//! `smoothing` is a tolerance: the RMS distance \[m\] of the curve from the given points; lambda is
//! found by bisection on log(lambda) so that the RMS distance equals it (capped at the straight
//! least-squares line, lambda -> infinity).

use crate::error::{KinematicsError, PlanError};
use crate::math::GEOMETRY_EPS;
use nalgebra::{DMatrix, DVector};

use super::cubic::{Cubic, CubicPath, Piece as _};
use crate::error::{Error, GeometryError, Result};
use crate::math::{Real, Vector2};

/// Values g and second derivatives gamma at the knots.
type Knots = (Vec<Vector2<Real>>, Vec<Vector2<Real>>);

/// Values g and second derivatives gamma at the knots, for one lambda (both coordinates).
fn fit(t: &[Real], y: &[Vector2<Real>], lambda: Real) -> Result<Knots> {
    let n = t.len();
    let h: Vec<Real> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if n == 2 {
        return Ok((y.to_vec(), vec![Vector2::zeros(); 2]));
    }
    let m = n - 2;
    // Q (n x m) and R (m x m), Green & Silverman's band matrices.
    let mut q = DMatrix::<Real>::zeros(n, m);
    let mut r = DMatrix::<Real>::zeros(m, m);
    for j in 0..m {
        q[(j, j)] = 1.0 / h[j];
        q[(j + 1, j)] = -1.0 / h[j] - 1.0 / h[j + 1];
        q[(j + 2, j)] = 1.0 / h[j + 1];
        r[(j, j)] = (h[j] + h[j + 1]) / 3.0;
        if j + 1 < m {
            r[(j, j + 1)] = h[j + 1] / 6.0;
            r[(j + 1, j)] = h[j + 1] / 6.0;
        }
    }
    // W^-1 with weight 1, and 0 (infinite weight) for the pinned first point.
    let mut winv = DMatrix::<Real>::identity(n, n);
    winv[(0, 0)] = 0.0;
    let a = &r + &q.transpose() * &winv * &q * lambda;
    let chol = a.cholesky().ok_or(Error::Kinematics(KinematicsError::SingularSystem {
        what: "the spline system",
        consequence: "",
    }))?;
    let mut g = vec![Vector2::zeros(); n];
    let mut gamma = vec![Vector2::zeros(); n];
    for c in 0..2 {
        let yc = DVector::from_iterator(n, y.iter().map(|p| p[c]));
        // (R + lambda Q^T W^-1 Q) gamma = Q^T y;  g = y - lambda W^-1 Q gamma
        let gm = chol.solve(&(q.transpose() * &yc));
        let gc = &yc - (&winv * &q * &gm) * lambda;
        for i in 0..n {
            g[i][c] = gc[i];
        }
        for j in 0..m {
            gamma[j + 1][c] = gm[j];
        }
    }
    Ok((g, gamma))
}

fn pieces(t: &[Real], g: &[Vector2<Real>], gamma: &[Vector2<Real>]) -> Vec<Cubic> {
    (0..t.len() - 1)
        .map(|i| {
            let h = t[i + 1] - t[i];
            let k = h * h / 6.0;
            // g(u) = g_i (1-u) + g_{i+1} u - (h^2/6) u (1-u) [(1+u) gamma_{i+1} + (2-u) gamma_i]
            Cubic {
                c: [
                    g[i],
                    (g[i + 1] - g[i]) - (gamma[i + 1] + gamma[i] * 2.0) * k,
                    gamma[i] * (3.0 * k),
                    (gamma[i + 1] - gamma[i]) * k,
                ],
            }
        })
        .collect()
}

fn rms(g: &[Vector2<Real>], y: &[Vector2<Real>]) -> Real {
    let n = (y.len() - 1).max(1);
    (g.iter().zip(y).skip(1).map(|(a, b)| (a - b).norm_squared()).sum::<Real>() / n as Real).sqrt()
}

/// A cubic B-spline from `start` through (`smoothing` = 0) or near (`smoothing` > 0, the RMS
/// distance in metres) the points `points`.
pub fn bspline(start: Vector2<Real>, points: &[Vector2<Real>], smoothing: Real) -> Result<CubicPath> {
    if points.is_empty() {
        return Err(Error::Plan(PlanError::Geometry(GeometryError::NoPoints)));
    }
    if !(smoothing.is_finite() && smoothing >= 0.0) {
        return Err(Error::Plan(PlanError::Geometry(GeometryError::Smoothing(smoothing))));
    }
    let mut y = vec![start];
    y.extend_from_slice(points);
    let mut t = vec![0.0];
    for w in y.windows(2) {
        let d = (w[1] - w[0]).norm();
        if d <= GEOMETRY_EPS {
            return Err(Error::Plan(PlanError::Geometry(GeometryError::RepeatedPoint)));
        }
        t.push(t.last().copied().unwrap_or(0.0) + d);
    }
    let (g, gamma) = if smoothing == 0.0 {
        fit(&t, &y, 0.0)?
    } else {
        let scale = (t[t.len() - 1] / (t.len() - 1) as Real).powi(3);
        let (mut lo, mut hi) = ((1e-12 * scale).ln(), (1e12 * scale).ln());
        let at_hi = fit(&t, &y, hi.exp())?;
        if rms(&at_hi.0, &y) <= smoothing {
            at_hi
        } else {
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                let (g, _) = fit(&t, &y, mid.exp())?;
                if rms(&g, &y) > smoothing {
                    hi = mid;
                } else {
                    lo = mid;
                }
                if hi - lo < 1e-10 {
                    break;
                }
            }
            fit(&t, &y, lo.exp())?
        }
    };
    Ok(CubicPath::new(pieces(&t, &g, &gamma)))
}

/// The RMS distance \[m\] of a fitted spline's knots from the given points (for reports and tests).
#[must_use]
pub fn rms_distance(path: &CubicPath, points: &[Vector2<Real>]) -> Real {
    let knots: Vec<Vector2<Real>> = path.pieces().iter().map(|p| p.point(1.0)).collect();
    let n = points.len().max(1);
    (knots.iter().zip(points).map(|(a, b)| (a - b).norm_squared()).sum::<Real>() / n as Real).sqrt()
}
