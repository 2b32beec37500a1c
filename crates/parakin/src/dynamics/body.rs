//! Eq. (2) assembled body by body.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::error::{Error, Result};
use crate::kinematics::{jacobian_row, leg_ik, leg_rate};
use crate::math::{Pose, Real, Vector2, perp, rotate};
use crate::model::Robot;
use std::sync::Arc;

/// The state X = [y; y'] of eq. (3): platform pose and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// y = (x, y, psi).
    pub pose: Pose,
    /// y' = (vx, vy, omega).
    pub velocity: Pose,
}

/// The motion of every body's centre of mass for a state: what R y' and R' y' (eq. 2) give.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyMotion {
    /// s, the physical coordinates (3 + 6n).
    pub s: DVector<Real>,
    /// R = ds/dy, (3 + 6n) x 3.
    pub r: DMatrix<Real>,
    /// R' y', the acceleration of s at y'' = 0.
    pub bias: DVector<Real>,
}

/// How the redundant drives share the torque that the motion needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// u = J1 (J1^T J1)^-1 tau: the least sum of squared torques.
    MinimumNorm,
    /// The minimum-norm torques plus an internal preload along the null space of J1^T (n > 3):
    /// u = u_min + p z / max|z_i|, so that the drives work against each other with up to `p` \[N m\]
    /// and do not cross zero torque (backlash) while |u_min,i| < p |z_i| / max|z|. It produces no
    /// platform motion (J1^T z = 0). For n = 3 it equals `MinimumNorm`.
    Preloaded(Real),
}

/// Per-leg kinematic quantities of one evaluation.
#[derive(Debug, Clone, Copy)]
struct LegState {
    q: Real,
    qd: Real,
    eq: Vector2<Real>,
    phi: Real,
    phid: Real,
    n: Vector2<Real>,
    /// J1 row (dq / dy)
    row: Vector3<Real>,
    /// d phi / dy
    phi_row: Vector3<Real>,
    /// q'' at y'' = 0
    qdd_bias: Real,
    /// phi'' at y'' = 0
    phidd_bias: Real,
}

/// The dynamics of a robot (immutable, built from the robot's parameters).
#[derive(Debug, Clone)]
pub struct Dynamics {
    robot: Arc<Robot>,
}

impl Dynamics {
    /// The dynamics of `robot` (docs/formats.md#robot-file parameters).
    #[must_use]
    pub fn new(robot: impl Into<Arc<Robot>>) -> Self {
        Self { robot: robot.into() }
    }

    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    fn legs(&self, x: &State) -> Result<Vec<LegState>> {
        let (y, yd) = (&x.pose, &x.velocity);
        let (sn, cs) = y.z.sin_cos();
        let mut out = Vec::with_capacity(self.robot.n_legs());
        for (i, leg) in self.robot.legs().iter().enumerate() {
            let ik = leg_ik(&self.robot, i, y)?;
            let row = jacobian_row(leg, i, &ik)?;
            let (qd, row_dot) = leg_rate(leg, i, &ik, yd)?;
            let qdd_bias = row_dot.dot(yd);
            let eq = Vector2::new(ik.q.cos(), ik.q.sin());
            let n = (ik.c - ik.b) / leg.distal;
            let w = rotate(cs, sn, &leg.platform);
            // C' = E' + omega perp(w); B' = q' l1 perp(e_q); phi' = perp(n) . (C' - B') / l2
            let pn = perp(&n);
            let pe = perp(&eq) * leg.proximal;
            let c_row = |k: usize| -> Vector2<Real> {
                match k {
                    0 => Vector2::new(1.0, 0.0),
                    1 => Vector2::new(0.0, 1.0),
                    _ => perp(&w),
                }
            };
            let phi_row = Vector3::from_fn(|k, _| pn.dot(&(c_row(k) - pe * row[k])) / leg.distal);
            let phid = phi_row.dot(yd);
            // accelerations at y'' = 0: C'' = -omega^2 w, B'' = l1 (q''_b perp(e_q) - q'^2 e_q),
            // phi'' = perp(n) . (C'' - B'') / l2
            let c_acc = -w * (yd.z * yd.z);
            let b_acc = (perp(&eq) * qdd_bias - eq * (qd * qd)) * leg.proximal;
            let phidd_bias = pn.dot(&(c_acc - b_acc)) / leg.distal;
            out.push(LegState { q: ik.q, qd, eq, phi: ik.phi, phid, n, row, phi_row, qdd_bias, phidd_bias });
        }
        Ok(out)
    }

    /// s, R and R' y' (eq. 2) at a state.
    pub fn body_motion(&self, x: &State) -> Result<BodyMotion> {
        let legs = self.legs(x)?;
        let n = self.robot.n_legs();
        let dim = 3 + 6 * n;
        let mut s = DVector::zeros(dim);
        let mut r = DMatrix::zeros(dim, 3);
        let mut bias = DVector::zeros(dim);
        let (y, yd) = (&x.pose, &x.velocity);
        let (sn, cs) = y.z.sin_cos();
        let p = self.robot.platform();
        let wc = rotate(cs, sn, &p.com);
        // platform: com = E + Rot(psi) c
        s[0] = y.x + wc.x;
        s[1] = y.y + wc.y;
        s[2] = y.z;
        r[(0, 0)] = 1.0;
        r[(1, 1)] = 1.0;
        r[(0, 2)] = -wc.y;
        r[(1, 2)] = wc.x;
        r[(2, 2)] = 1.0;
        bias[0] = -wc.x * yd.z * yd.z;
        bias[1] = -wc.y * yd.z * yd.z;
        for (i, (leg, ls)) in self.robot.legs().iter().zip(&legs).enumerate() {
            let o = 3 + 6 * i;
            let d = &leg.dynamics;
            // proximal arm: com = A + d1 e(q)
            let c1 = leg.base + ls.eq * d.proximal_com;
            s[o] = c1.x;
            s[o + 1] = c1.y;
            s[o + 2] = ls.q;
            let pe1 = perp(&ls.eq) * d.proximal_com;
            for k in 0..3 {
                r[(o, k)] = pe1.x * ls.row[k];
                r[(o + 1, k)] = pe1.y * ls.row[k];
                r[(o + 2, k)] = ls.row[k];
            }
            let a1 = pe1 * ls.qdd_bias - ls.eq * (d.proximal_com * ls.qd * ls.qd);
            bias[o] = a1.x;
            bias[o + 1] = a1.y;
            bias[o + 2] = ls.qdd_bias;
            // distal arm: com = B + d2 n
            let b = leg.base + ls.eq * leg.proximal;
            let c2 = b + ls.n * d.distal_com;
            s[o + 3] = c2.x;
            s[o + 4] = c2.y;
            s[o + 5] = ls.phi;
            let pe = perp(&ls.eq) * leg.proximal;
            let pn2 = perp(&ls.n) * d.distal_com;
            for k in 0..3 {
                let v = pe * ls.row[k] + pn2 * ls.phi_row[k];
                r[(o + 3, k)] = v.x;
                r[(o + 4, k)] = v.y;
                r[(o + 5, k)] = ls.phi_row[k];
            }
            let b_acc = (perp(&ls.eq) * ls.qdd_bias - ls.eq * (ls.qd * ls.qd)) * leg.proximal;
            let a2 = b_acc + pn2 * ls.phidd_bias - ls.n * (d.distal_com * ls.phid * ls.phid);
            bias[o + 3] = a2.x;
            bias[o + 4] = a2.y;
            bias[o + 5] = ls.phidd_bias;
        }
        Ok(BodyMotion { s, r, bias })
    }

    /// The diagonal of M (eq. 1): (m, m, J) per body, the rotor inertia on each theta_1i.
    #[must_use]
    pub fn mass_diagonal(&self) -> DVector<Real> {
        let n = self.robot.n_legs();
        let mut m = DVector::zeros(3 + 6 * n);
        let p = self.robot.platform();
        m[0] = p.mass;
        m[1] = p.mass;
        m[2] = p.inertia;
        for (i, leg) in self.robot.legs().iter().enumerate() {
            let o = 3 + 6 * i;
            let d = &leg.dynamics;
            m[o] = d.proximal_mass;
            m[o + 1] = d.proximal_mass;
            m[o + 2] = d.proximal_inertia + d.rotor_inertia;
            m[o + 3] = d.distal_mass;
            m[o + 4] = d.distal_mass;
            m[o + 5] = d.distal_inertia;
        }
        m
    }

    /// The right side g of eq. (1): gravity on every centre of mass and the viscous drive
    /// friction -b_i q_i' on theta_1i, at drive velocities `qd`.
    #[must_use]
    pub fn right_side(&self, qd: &[Real]) -> DVector<Real> {
        let m = self.mass_diagonal();
        let g = self.robot.gravity();
        let n = self.robot.n_legs();
        let mut out = DVector::zeros(3 + 6 * n);
        for body in 0..(1 + 2 * n) {
            out[3 * body] = m[3 * body] * g.x;
            out[3 * body + 1] = m[3 * body + 1] * g.y;
        }
        for (i, leg) in self.robot.legs().iter().enumerate() {
            out[3 + 6 * i + 2] -= leg.dynamics.friction * qd[i];
        }
        out
    }

    /// T of eq. (1): drive torque u_i acts on theta_1i.
    #[must_use]
    pub fn input_matrix(&self) -> DMatrix<Real> {
        let n = self.robot.n_legs();
        let mut t = DMatrix::zeros(3 + 6 * n, n);
        for i in 0..n {
            t[(3 + 6 * i + 2, i)] = 1.0;
        }
        t
    }

    /// The terms of eq. (2) at a state: (R^T M R, R^T M R' y' - R^T g, J1) where R^T T = J1^T.
    pub fn terms(&self, x: &State) -> Result<(Matrix3<Real>, Vector3<Real>, SMatrixN)> {
        let bm = self.body_motion(x)?;
        let m = self.mass_diagonal();
        let mut my = Matrix3::zeros();
        let mut h = Vector3::zeros();
        // q_i' = (row theta_1i of R) . y'
        let yd = &x.velocity;
        let qd: Vec<Real> = (0..self.robot.n_legs())
            .map(|i| (0..3).map(|k| bm.r[(3 + 6 * i + 2, k)] * yd[k]).sum())
            .collect();
        let g = self.right_side(&qd);
        for row in 0..m.len() {
            let ri = Vector3::new(bm.r[(row, 0)], bm.r[(row, 1)], bm.r[(row, 2)]);
            my += ri * ri.transpose() * m[row];
            h += ri * (m[row] * bm.bias[row] - g[row]);
        }
        let j1 = SMatrixN::from_fn(self.robot.n_legs(), |i, k| bm.r[(3 + 6 * i + 2, k)]);
        Ok((my, h, j1))
    }

    /// Forward dynamics, eq. (2): y'' = (R^T M R)^-1 (R^T T u + R^T g - R^T M R' y').
    pub fn forward(&self, x: &State, u: &[Real]) -> Result<Pose> {
        if u.len() != self.robot.n_legs() {
            return Err(Error::Dimension { what: "u", got: u.len(), legs: self.robot.n_legs() });
        }
        let (my, h, j1) = self.terms(x)?;
        let tau = j1.transpose() * DVector::from_column_slice(u);
        let rhs = Vector3::new(tau[0], tau[1], tau[2]) - h;
        my.cholesky()
            .map(|c| c.solve(&rhs))
            .ok_or_else(|| Error::InvalidOption("the reduced mass matrix is singular".into()))
    }

    /// Inverse dynamics with the redundant drive: the torques u with J1^T u = tau, where
    /// tau = R^T M R y'' + R^T M R' y' - R^T g (R^T T = J1^T), distributed as `dist` says.
    pub fn inverse(&self, x: &State, acceleration: &Pose, dist: Distribution) -> Result<Vec<Real>> {
        let (my, h, j1) = self.terms(x)?;
        let tau = my * acceleration + h;
        // minimum norm: u = J1 (J1^T J1)^-1 tau
        let jtj: Matrix3<Real> = Matrix3::from_fn(|a, b| j1.column(a).dot(&j1.column(b)));
        let k = jtj
            .cholesky()
            .ok_or_else(|| Error::InvalidOption("J1 is singular: no torque distribution".into()))?
            .solve(&tau);
        let mut u: Vec<Real> = (0..j1.nrows())
            .map(|i| j1.row(i).transpose().dot(&DVector::from_column_slice(k.as_slice())))
            .collect();
        if let Distribution::Preloaded(p) = dist
            && j1.nrows() > 3
        {
            // A null-space vector of J1^T: the projection z = (I - J1 (J1^T J1)^-1 J1^T) c of
            // c = (1, .., 1) (or of a unit vector, should that lie in the range of J1).
            let nr = j1.nrows();
            let project = |c: &DVector<Real>| -> DVector<Real> {
                let jtc = Vector3::from_fn(|a, _| j1.column(a).dot(c));
                let k = jtj.cholesky().map(|ch| ch.solve(&jtc)).unwrap_or_else(Vector3::zeros);
                c - &j1 * k
            };
            let candidates = std::iter::once(DVector::from_element(nr, 1.0)).chain((0..nr).map(|i| {
                let mut e = DVector::zeros(nr);
                e[i] = 1.0;
                e
            }));
            if let Some(z) = candidates.map(|c| project(&c)).find(|z| z.amax() > 1e-6) {
                let zmax = z.amax();
                for (ui, zi) in u.iter_mut().zip(z.iter()) {
                    *ui += p * zi / zmax;
                }
            }
        }
        Ok(u)
    }

    /// Kinetic energy 1/2 y'^T R^T M R y' \[J\].
    pub fn kinetic_energy(&self, x: &State) -> Result<Real> {
        let (my, _, _) = self.terms(x)?;
        Ok(0.5 * x.velocity.dot(&(my * x.velocity)))
    }

    /// Potential energy of in-plane gravity, -sum m g . r_com \[J\].
    pub fn potential_energy(&self, x: &State) -> Result<Real> {
        let bm = self.body_motion(x)?;
        let m = self.mass_diagonal();
        let g = self.robot.gravity();
        Ok((0..(1 + 2 * self.robot.n_legs()))
            .map(|b| -m[3 * b] * (g.x * bm.s[3 * b] + g.y * bm.s[3 * b + 1]))
            .sum())
    }

    /// The state form of eq. (3): X' = f(X) + g(X) u, with X = [y; y'].
    pub fn state_derivative(&self, x: &State, u: &[Real]) -> Result<State> {
        Ok(State { pose: x.velocity, velocity: self.forward(x, u)? })
    }

    /// The linearisation of eq. (3) at (X, u): A = d(f + g u)/dX (6 x 6) and B = g(X) (6 x n).
    /// B and the rows dy'/dX are exact; d y''/d y' is exact as well (y'' is quadratic in y' plus the
    /// linear friction, so a central difference of step 1 is exact); d y''/d y is a five-point
    /// central difference (error O(h^4), h = 1e-4 m or rad).
    pub fn linearize(&self, x: &State, u: &[Real]) -> Result<(SMatrix<Real, 6, 6>, DMatrix<Real>)> {
        let n = self.robot.n_legs();
        let mut a = SMatrix::<Real, 6, 6>::zeros();
        for k in 0..3 {
            a[(k, 3 + k)] = 1.0;
        }
        let h = 1e-4;
        for k in 0..3 {
            let at = |d: Real| -> Result<Pose> {
                let mut p = x.pose;
                p[k] += d;
                self.forward(&State { pose: p, velocity: x.velocity }, u)
            };
            let col = (at(-2.0 * h)? - at(2.0 * h)? + (at(h)? - at(-h)?) * 8.0) / (12.0 * h);
            for r in 0..3 {
                a[(3 + r, k)] = col[r];
            }
            let atv = |d: Real| -> Result<Pose> {
                let mut v = x.velocity;
                v[k] += d;
                self.forward(&State { pose: x.pose, velocity: v }, u)
            };
            let colv = (atv(1.0)? - atv(-1.0)?) / 2.0;
            for r in 0..3 {
                a[(3 + r, 3 + k)] = colv[r];
            }
        }
        let (my, _, j1) = self.terms(x)?;
        let minv = my
            .try_inverse()
            .ok_or_else(|| Error::InvalidOption("the reduced mass matrix is singular".into()))?;
        let mut b = DMatrix::zeros(6, n);
        for i in 0..n {
            let col = minv * Vector3::new(j1[(i, 0)], j1[(i, 1)], j1[(i, 2)]);
            for r in 0..3 {
                b[(3 + r, i)] = col[r];
            }
        }
        Ok((a, b))
    }
}

/// An n x 3 matrix (J1).
pub type SMatrixN = nalgebra::OMatrix<Real, nalgebra::Dyn, nalgebra::U3>;
