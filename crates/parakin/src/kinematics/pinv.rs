//! J1^+ without allocation (eqs. 24–25), and the small dense least-squares helpers behind it and
//! behind Newton's method: 3x3 normal equations accumulated row by row and solved by Cholesky, on
//! the stack.
//!
//! Why normal equations and Cholesky rather than QR: every least-squares problem here reduces
//! exactly to three unknowns (the passive coordinates are eliminated in closed form, see
//! `newton.rs`), so the normal matrix is 3x3 and can be accumulated leg by leg without storing the
//! tall matrix; squaring the condition number costs at most ~2 log10(cond) digits, which is 4–6 of
//! 16 in the workspace (cond < 1e3), and it does not limit the attainable accuracy of Newton's
//! method, whose fixed point is set by the residual, not by the step's linear solve.

use crate::math::{Matrix3, Real, Vector3};
#[allow(unused_imports)]
use crate::prelude::*;

/// A symmetric 3x3 system S x = r, accumulated as S = sum a a^T, r = sum a b.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Normal3 {
    pub s: Matrix3<Real>,
    pub r: Vector3<Real>,
}

/// Relative pivot below which S is taken as singular: cond(S) > 1e13, cond(J) > ~3e6.
const PIVOT_EPS: Real = 1e-13;

impl Normal3 {
    #[inline]
    pub fn new() -> Self {
        Self { s: Matrix3::zeros(), r: Vector3::zeros() }
    }

    /// Adds the row `a` with right-hand side `b`, weighted `1`.
    #[inline]
    pub fn add(&mut self, a: &Vector3<Real>, b: Real) {
        // Upper triangle only; `factor` reads nothing else.
        let s = &mut self.s;
        s[(0, 0)] += a.x * a.x;
        s[(0, 1)] += a.x * a.y;
        s[(0, 2)] += a.x * a.z;
        s[(1, 1)] += a.y * a.y;
        s[(1, 2)] += a.y * a.z;
        s[(2, 2)] += a.z * a.z;
        self.r += a * b;
    }

    /// Adds the row `a` with right-hand side `b`, weighted `w` (which may be negative: a
    /// second-order term of a Newton model).
    #[inline]
    pub fn add_weighted(&mut self, a: &Vector3<Real>, b: Real, w: Real) {
        let s = &mut self.s;
        s[(0, 0)] += w * a.x * a.x;
        s[(0, 1)] += w * a.x * a.y;
        s[(0, 2)] += w * a.x * a.z;
        s[(1, 1)] += w * a.y * a.y;
        s[(1, 2)] += w * a.y * a.z;
        s[(2, 2)] += w * a.z * a.z;
        self.r += a * (w * b);
    }

    /// The Cholesky factor of S, or `None` when S is (numerically) singular.
    #[inline]
    pub fn factor(&self) -> Option<Chol3> {
        let s = &self.s;
        let scale = s[(0, 0)] + s[(1, 1)] + s[(2, 2)];
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        let tol = PIVOT_EPS * scale;
        let d0 = s[(0, 0)];
        if d0 <= tol {
            return None;
        }
        let l00 = d0.sqrt();
        let l10 = s[(0, 1)] / l00;
        let l20 = s[(0, 2)] / l00;
        let d1 = s[(1, 1)] - l10 * l10;
        if d1 <= tol {
            return None;
        }
        let l11 = d1.sqrt();
        let l21 = (s[(1, 2)] - l20 * l10) / l11;
        let d2 = s[(2, 2)] - l20 * l20 - l21 * l21;
        if d2 <= tol {
            return None;
        }
        let l22 = d2.sqrt();
        Some(Chol3 { l: [l00, l10, l11, l20, l21, l22] })
    }
}

/// A 3x3 lower Cholesky factor, packed row by row.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chol3 {
    l: [Real; 6],
}

impl Chol3 {
    /// Solves S x = r.
    #[inline]
    pub fn solve(&self, r: &Vector3<Real>) -> Vector3<Real> {
        let [l00, l10, l11, l20, l21, l22] = self.l;
        let y0 = r.x / l00;
        let y1 = (r.y - l10 * y0) / l11;
        let y2 = (r.z - l20 * y0 - l21 * y1) / l22;
        let x2 = y2 / l22;
        let x1 = (y1 - l21 * x2) / l11;
        let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
        Vector3::new(x0, x1, x2)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_detects_singular() {
        let rows = [
            Vector3::new(1.0, 2.0, 0.5),
            Vector3::new(-1.0, 0.3, 2.0),
            Vector3::new(0.2, 1.0, -1.0),
            Vector3::new(1.0, 1.0, 1.0),
        ];
        let mut n = Normal3::new();
        for (k, a) in rows.iter().enumerate() {
            n.add(a, k as Real - 1.5);
        }
        let x = n.factor().unwrap().solve(&n.r);
        let full =
            n.s.upper_triangle() + n.s.upper_triangle().transpose() - Matrix3::from_diagonal(&n.s.diagonal());
        assert!((full * x - n.r).norm() < 1e-13);
        let mut sing = Normal3::new();
        sing.add(&Vector3::new(1.0, 2.0, 3.0), 1.0);
        sing.add(&Vector3::new(2.0, 4.0, 6.0), 1.0);
        assert!(sing.factor().is_none());
    }
}

use crate::math::{Pose, Vector2, cross};
use crate::model::Robot;

/// Why J1^+ could not be applied at a pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PinvError {
    /// The pose is out of reach of a leg (1-based).
    Unreachable {
        /// Leg number, 1-based.
        leg: usize,
    },
    /// J1 is singular there (a leg's serial singularity, or a parallel one).
    Singular,
}

/// The platform velocity x' = J1^+(x) q1' of drive velocities `dq` (eq. 24 for n = 3, the
/// left pseudo-inverse of eq. 25 for n > 3): what the estimators integrate and the computed-torque
/// controller uses. Allocates nothing.
pub fn pose_velocity(robot: &Robot, x: &Pose, dq: &[Real]) -> Result<Pose, PinvError> {
    pinv_apply(robot, x, |i, _| dq.get(i).copied().unwrap_or(0.0))
}

/// x' = J1^+(x) v (eq. 24 for n = 3, the left pseudo-inverse of eq. 25 for n > 3), with
/// v_i = `drive(i, p_i)` computed from the proximal arm vector p_i = B_i(x) - A_i, so that the
/// feedback estimator can form its residual without another inverse kinematics. Allocates nothing.
///
/// Row i of J1 is n_i / d_i with n_i = [u_x, u_y, w_i x u_i], d_i = p_i x u_i (eq. 23).
#[inline]
pub(crate) fn pinv_apply<F>(robot: &Robot, x: &Pose, mut drive: F) -> Result<Vector3<Real>, PinvError>
where
    F: FnMut(usize, &Vector2<Real>) -> Real,
{
    let (s, c) = x.z.sin_cos();
    let e = x.xy();
    let n_legs = robot.n_legs();
    let mut normal = Normal3::new();
    let mut square = Matrix3::zeros();
    let mut v3 = Vector3::zeros();
    for (i, leg) in robot.legs().iter().enumerate() {
        let (w, cj, b) = leg.elbow_point(i, &e, c, s).map_err(|_| PinvError::Unreachable { leg: i + 1 })?;
        let p = b - leg.base;
        let u = cj - b;
        let den = cross(&p, &u);
        if den.abs() <= 1e-12 * leg.proximal * leg.distal {
            return Err(PinvError::Singular);
        }
        let row = Vector3::new(u.x, u.y, cross(&w, &u)) / den;
        let v = drive(i, &p);
        if n_legs == 3 {
            square.set_row(i, &row.transpose());
            if let Some(slot) = v3.get_mut(i) {
                *slot = v;
            }
        } else {
            normal.add(&row, v);
        }
    }
    if n_legs == 3 {
        // eq. (24): x' = J1^-1 q1'
        let det = square.determinant();
        let scale = square.row(0).norm() * square.row(1).norm() * square.row(2).norm();
        if !(det.abs() > 1e-12 * scale) {
            return Err(PinvError::Singular);
        }
        square.lu().solve(&v3).ok_or(PinvError::Singular)
    } else {
        // eq. (25): x' = (J1^T J1)^-1 J1^T q1'
        Ok(normal.factor().ok_or(PinvError::Singular)?.solve(&normal.r))
    }
}
