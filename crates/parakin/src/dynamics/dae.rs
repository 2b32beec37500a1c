//! The DAE of eq. (1): M s'' - Phi_s^T lambda = g + T u, f(s) = 0, for checking eq. (2) and for
//! other simulators. Per leg i (rows 6i..6i+5):
//! - the proximal arm is pinned at A_i: (x_1i, y_1i) - A_i - d1_i e(theta_1i) = 0;
//! - the distal arm's B end meets the proximal arm's: (x_2i, y_2i) - d2_i e(theta_2i) - A_i -
//!   l1_i e(theta_1i) = 0;
//! - its C end meets the platform joint: (x_2i, y_2i) + (l2_i - d2_i) e(theta_2i) - (x_P, y_P) -
//!   Rot(theta_P) (b_i - c_P) = 0,
//!
//! with e(theta) = (cos theta, sin theta) and c_P the platform's centre of mass.

use crate::error::KinematicsError;
use nalgebra::{DMatrix, DVector};

use super::body::{Dynamics, State};
use crate::error::{Error, Result};
use crate::math::{Real, Vector2, perp, rotate};

fn e(a: Real) -> Vector2<Real> {
    Vector2::new(a.cos(), a.sin())
}

impl Dynamics {
    /// The constraints f(s) (6n values) of eq. (1).
    #[must_use]
    pub fn constraints(&self, s: &DVector<Real>) -> DVector<Real> {
        let robot = self.robot();
        let mut f = DVector::zeros(6 * robot.n_legs());
        let p = Vector2::new(s[0], s[1]);
        let (sn, cs) = s[2].sin_cos();
        let com = robot.platform().com;
        for (i, leg) in robot.legs().iter().enumerate() {
            let o = 3 + 6 * i;
            let d = &leg.dynamics;
            let c1 = Vector2::new(s[o], s[o + 1]);
            let c2 = Vector2::new(s[o + 3], s[o + 4]);
            let (t1, t2) = (s[o + 2], s[o + 5]);
            let rows = [
                c1 - leg.base - e(t1) * d.proximal_com,
                c2 - e(t2) * d.distal_com - leg.base - e(t1) * leg.proximal,
                c2 + e(t2) * (leg.distal - d.distal_com) - p - rotate(cs, sn, &(leg.platform - com)),
            ];
            for (k, r) in rows.iter().enumerate() {
                f[6 * i + 2 * k] = r.x;
                f[6 * i + 2 * k + 1] = r.y;
            }
        }
        f
    }

    /// The constraint Jacobian Phi_s = df/ds (6n x (3 + 6n)) of eq. (1).
    #[must_use]
    pub fn constraint_jacobian(&self, s: &DVector<Real>) -> DMatrix<Real> {
        let robot = self.robot();
        let n = robot.n_legs();
        let mut j = DMatrix::zeros(6 * n, 3 + 6 * n);
        let (sn, cs) = s[2].sin_cos();
        let com = robot.platform().com;
        let mut put = |row: usize, col: usize, v: Vector2<Real>| {
            j[(row, col)] += v.x;
            j[(row + 1, col)] += v.y;
        };
        for (i, leg) in robot.legs().iter().enumerate() {
            let o = 3 + 6 * i;
            let d = &leg.dynamics;
            let (t1, t2) = (s[o + 2], s[o + 5]);
            let r = 6 * i;
            put(r, o, Vector2::new(1.0, 0.0));
            put(r, o + 1, Vector2::new(0.0, 1.0));
            put(r, o + 2, -perp(&e(t1)) * d.proximal_com);
            put(r + 2, o + 3, Vector2::new(1.0, 0.0));
            put(r + 2, o + 4, Vector2::new(0.0, 1.0));
            put(r + 2, o + 5, -perp(&e(t2)) * d.distal_com);
            put(r + 2, o + 2, -perp(&e(t1)) * leg.proximal);
            put(r + 4, o + 3, Vector2::new(1.0, 0.0));
            put(r + 4, o + 4, Vector2::new(0.0, 1.0));
            put(r + 4, o + 5, perp(&e(t2)) * (leg.distal - d.distal_com));
            put(r + 4, 0, Vector2::new(-1.0, 0.0));
            put(r + 4, 1, Vector2::new(0.0, -1.0));
            put(r + 4, 2, -perp(&rotate(cs, sn, &(leg.platform - com))));
        }
        j
    }

    /// Solves the DAE of eq. (1) for s'' and lambda at a state, with Phi_s s'' = -gamma where
    /// `gamma` = (d/dt Phi_s) s' is supplied (so a test can form it independently):
    /// [M, -Phi_s^T; Phi_s, 0] [s''; lambda] = [g + T u; -gamma], solved by SVD least squares
    /// (the constraints of a redundantly actuated robot are independent, but the solve tolerates
    /// rank loss).
    pub fn dae_accelerations(
        &self,
        x: &State,
        u: &[Real],
        gamma: &DVector<Real>,
    ) -> Result<(DVector<Real>, DVector<Real>)> {
        let bm = self.body_motion(x)?;
        let n = self.robot().n_legs();
        let dim = 3 + 6 * n;
        let m = self.mass_diagonal();
        let phi = self.constraint_jacobian(&bm.s);
        let yd = DVector::from_column_slice(x.velocity.as_slice());
        let sd = &bm.r * &yd;
        let qd: Vec<Real> = (0..n).map(|i| sd[3 + 6 * i + 2]).collect();
        let rhs_top = self.right_side(&qd) + self.input_matrix() * DVector::from_column_slice(u);
        let size = dim + 6 * n;
        let mut a = DMatrix::zeros(size, size);
        let mut b = DVector::zeros(size);
        for k in 0..dim {
            a[(k, k)] = m[k];
            b[k] = rhs_top[k];
        }
        a.view_mut((0, dim), (dim, 6 * n)).copy_from(&(-phi.transpose()));
        a.view_mut((dim, 0), (6 * n, dim)).copy_from(&phi);
        for k in 0..6 * n {
            b[dim + k] = -gamma[k];
        }
        let sol = a.svd(true, true).solve(&b, 1e-13).map_err(|_| {
            Error::Kinematics(KinematicsError::SingularSystem {
                what: "the DAE's system (eq. 1)",
                consequence: "",
            })
        })?;
        Ok((sol.rows(0, dim).into_owned(), sol.rows(dim, 6 * n).into_owned()))
    }
}
