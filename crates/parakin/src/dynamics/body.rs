//! Eq. (2) assembled body by body.

use crate::error::{InputError, KinematicsError};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

use crate::error::{Error, Result};
use crate::kinematics::{jacobian_row, leg_ik, leg_rate};
use crate::math::{Pose, Real, Vector2, perp, rotate};
use crate::model::{Leg, Robot};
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
    /// The least-norm torques within every drive's `torque_limit`: u = u_min + lambda z along the
    /// null space of J1^T (n > 3), lambda the one nearest 0 that keeps every |u_i| <= limit_i
    /// (the minimum-norm split where that is within the limits; u_min is orthogonal to z, so the
    /// norm grows with |lambda|), and where no lambda does, the one with the least largest
    /// |u_i| / limit_i. A weaker drive gets the smaller share. For n = 3 it equals
    /// `MinimumNorm`; for n > 4, the line is the one `Preloaded` uses, one direction of the null
    /// space.
    Optimal,
    /// Backlash-free: every drive keeps |u_i| >= `torque_min` \[N m\] with a sign that never
    /// changes, sign(z_i) of the null-space direction z of J1^T oriented so that drive 1's is
    /// positive (at rest, where J1^T u = 0, only u = lambda z can do that; on the `paper` robot
    /// z ~ (1, -1, 1, -1)): u = u_min + lambda z with lambda the one nearest 0 that keeps every
    /// sign(z_i) u_i >= torque_min and every |u_i| <= limit_i. Where no lambda keeps both, the
    /// largest lambda within the limits (the limits are the drives' own; a preload short of
    /// `torque_min` is what remains). Drives with z_i = 0 cannot be preloaded and are left out of
    /// the preload's bound. For n = 3 it equals `MinimumNorm`.
    BacklashFree(Real),
}

/// One row of s, R, R' y', M and g (eqs. 1–2).
#[derive(Debug, Clone, Copy)]
struct BodyRow {
    s: Real,
    r: Vector3<Real>,
    bias: Real,
    mass: Real,
    g: Real,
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

    /// Leg `i`'s kinematic quantities at a state (no allocation).
    fn leg_state(&self, i: usize, leg: &Leg, x: &State) -> Result<LegState> {
        let (y, yd) = (&x.pose, &x.velocity);
        let (sn, cs) = y.z.sin_cos();
        {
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
            Ok(LegState { q: ik.q, qd, eq, phi: ik.phi, phid, n, row, phi_row, qdd_bias, phidd_bias })
        }
    }

    /// Every row of s, R and R' y' (eq. 2) at a state, in order (the platform's three, then six per
    /// leg: proximal arm x, y, theta_1i, distal arm x, y, phi_i), each with its mass and its entry
    /// of g (eq. 1: gravity, and the viscous friction -b_i q_i' on theta_1i); `drive` gives each
    /// leg's J1 row. Allocates nothing.
    fn for_each_row(
        &self,
        x: &State,
        mut row: impl FnMut(&BodyRow),
        mut drive: impl FnMut(usize, &Vector3<Real>),
    ) -> Result<()> {
        let (y, yd) = (&x.pose, &x.velocity);
        let (sn, cs) = y.z.sin_cos();
        let p = self.robot.platform();
        let g = self.robot.gravity();
        let wc = rotate(cs, sn, &p.com);
        // platform: com = E + Rot(psi) c
        row(&BodyRow {
            s: y.x + wc.x,
            r: Vector3::new(1.0, 0.0, -wc.y),
            bias: -wc.x * yd.z * yd.z,
            mass: p.mass,
            g: p.mass * g.x,
        });
        row(&BodyRow {
            s: y.y + wc.y,
            r: Vector3::new(0.0, 1.0, wc.x),
            bias: -wc.y * yd.z * yd.z,
            mass: p.mass,
            g: p.mass * g.y,
        });
        row(&BodyRow { s: y.z, r: Vector3::new(0.0, 0.0, 1.0), bias: 0.0, mass: p.inertia, g: 0.0 });
        for (i, leg) in self.robot.legs().iter().enumerate() {
            let ls = self.leg_state(i, leg, x)?;
            let d = &leg.dynamics;
            drive(i, &ls.row);
            // proximal arm: com = A + d1 e(q)
            let c1 = leg.base + ls.eq * d.proximal_com;
            let pe1 = perp(&ls.eq) * d.proximal_com;
            let a1 = pe1 * ls.qdd_bias - ls.eq * (d.proximal_com * ls.qd * ls.qd);
            let m1 = d.proximal_mass;
            row(&BodyRow { s: c1.x, r: ls.row * pe1.x, bias: a1.x, mass: m1, g: m1 * g.x });
            row(&BodyRow { s: c1.y, r: ls.row * pe1.y, bias: a1.y, mass: m1, g: m1 * g.y });
            // q_i' = (row theta_1i of R) . y'
            let qd: Real = (0..3).map(|k| ls.row[k] * yd[k]).sum();
            row(&BodyRow {
                s: ls.q,
                r: ls.row,
                bias: ls.qdd_bias,
                mass: d.proximal_inertia + d.rotor_inertia,
                g: 0.0 - leg.dynamics.friction * qd,
            });
            // distal arm: com = B + d2 n
            let b = leg.base + ls.eq * leg.proximal;
            let c2 = b + ls.n * d.distal_com;
            let pe = perp(&ls.eq) * leg.proximal;
            let pn2 = perp(&ls.n) * d.distal_com;
            let v = |k: usize| pe * ls.row[k] + pn2 * ls.phi_row[k];
            let (v0, v1, v2) = (v(0), v(1), v(2));
            let b_acc = (perp(&ls.eq) * ls.qdd_bias - ls.eq * (ls.qd * ls.qd)) * leg.proximal;
            let a2 = b_acc + pn2 * ls.phidd_bias - ls.n * (d.distal_com * ls.phid * ls.phid);
            let m2 = d.distal_mass;
            row(&BodyRow { s: c2.x, r: Vector3::new(v0.x, v1.x, v2.x), bias: a2.x, mass: m2, g: m2 * g.x });
            row(&BodyRow { s: c2.y, r: Vector3::new(v0.y, v1.y, v2.y), bias: a2.y, mass: m2, g: m2 * g.y });
            row(&BodyRow { s: ls.phi, r: ls.phi_row, bias: ls.phidd_bias, mass: d.distal_inertia, g: 0.0 });
        }
        Ok(())
    }

    /// s, R and R' y' (eq. 2) at a state.
    pub fn body_motion(&self, x: &State) -> Result<BodyMotion> {
        let dim = 3 + 6 * self.robot.n_legs();
        let mut s = DVector::zeros(dim);
        let mut r = DMatrix::zeros(dim, 3);
        let mut bias = DVector::zeros(dim);
        let mut k = 0;
        self.for_each_row(
            x,
            |row| {
                s[k] = row.s;
                r.set_row(k, &row.r.transpose());
                bias[k] = row.bias;
                k += 1;
            },
            |_, _| {},
        )?;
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
        let mut j1 = SMatrixN::zeros(self.robot.n_legs());
        let (my, h) = self.terms_into(x, |i, row| j1.set_row(i, &row.transpose()))?;
        Ok((my, h, j1))
    }

    /// R^T M R and R^T M R' y' - R^T g of eq. (2), accumulated body row by body row; `drive`
    /// receives each leg's J1 row. Allocates nothing.
    pub fn terms_into(
        &self,
        x: &State,
        drive: impl FnMut(usize, &Vector3<Real>),
    ) -> Result<(Matrix3<Real>, Vector3<Real>)> {
        let mut my = Matrix3::zeros();
        let mut h = Vector3::zeros();
        self.for_each_row(
            x,
            |row| {
                my += row.r * row.r.transpose() * row.mass;
                h += row.r * (row.mass * row.bias - row.g);
            },
            drive,
        )?;
        Ok((my, h))
    }

    /// Forward dynamics, eq. (2): y'' = (R^T M R)^-1 (R^T T u + R^T g - R^T M R' y').
    pub fn forward(&self, x: &State, u: &[Real]) -> Result<Pose> {
        if u.len() != self.robot.n_legs() {
            return Err(Error::Input(InputError::Dimension {
                what: "u",
                got: u.len(),
                legs: self.robot.n_legs(),
            }));
        }
        // R^T T u = J1^T u, accumulated leg by leg (no allocation)
        let mut tau = Vector3::zeros();
        let (my, h) = self.terms_into(x, |i, row| tau += row * u.get(i).copied().unwrap_or(0.0))?;
        let rhs = tau - h;
        my.cholesky().map(|c| c.solve(&rhs)).ok_or(Error::Kinematics(KinematicsError::SingularSystem {
            what: "the reduced mass matrix",
            consequence: "",
        }))
    }

    /// Inverse dynamics with the redundant drive: the torques u with J1^T u = tau, where
    /// tau = R^T M R y'' + R^T M R' y' - R^T g (R^T T = J1^T), distributed as `dist` says.
    pub fn inverse(&self, x: &State, acceleration: &Pose, dist: Distribution) -> Result<Vec<Real>> {
        let n = self.robot.n_legs();
        let mut rows = vec![Vector3::zeros(); n];
        let mut u = vec![0.0; n];
        self.inverse_into(x, acceleration, dist, &mut rows, &mut u)?;
        Ok(u)
    }

    /// [`Dynamics::inverse`] into `u` (n), with `rows` (n) as the scratch for J1: allocates nothing.
    pub fn inverse_into(
        &self,
        x: &State,
        acceleration: &Pose,
        dist: Distribution,
        rows: &mut [Vector3<Real>],
        u: &mut [Real],
    ) -> Result<()> {
        let n = self.robot.n_legs();
        if u.len() != n || rows.len() != n {
            return Err(Error::Input(InputError::Dimension {
                what: "u",
                got: u.len().min(rows.len()),
                legs: n,
            }));
        }
        let (my, h) = self.terms_into(x, |i, row| {
            if let Some(r) = rows.get_mut(i) {
                *r = *row;
            }
        })?;
        let tau = my * acceleration + h;
        self.distribute(rows, tau, dist, u)
    }

    /// The torques u (n) with J1^T u = `tau` for the J1 rows `rows`, distributed as `dist` says.
    /// Allocates nothing.
    pub(crate) fn distribute(
        &self,
        rows: &[Vector3<Real>],
        tau: Vector3<Real>,
        dist: Distribution,
        u: &mut [Real],
    ) -> Result<()> {
        let n = rows.len();
        // minimum norm: u = J1 (J1^T J1)^-1 tau
        let mut jtj = Matrix3::zeros();
        for r in rows.iter() {
            for a in 0..3 {
                for b in 0..3 {
                    jtj[(a, b)] += r[a] * r[b];
                }
            }
        }
        let chol = jtj.cholesky().ok_or(Error::Kinematics(KinematicsError::SingularSystem {
            what: "J1",
            consequence: ": no torque distribution",
        }))?;
        let k = chol.solve(&tau);
        let dot = |r: &Vector3<Real>, k: &Vector3<Real>| r[0] * k[0] + r[1] * k[1] + r[2] * k[2];
        for (ui, r) in u.iter_mut().zip(rows.iter()) {
            *ui = dot(r, &k);
        }
        if matches!(dist, Distribution::Preloaded(_) | Distribution::Optimal | Distribution::BacklashFree(_))
            && n > 3
        {
            // A null-space vector of J1^T: the projection z = (I - J1 (J1^T J1)^-1 J1^T) c of
            // c = (1, .., 1) (or of a unit vector, should that lie in the range of J1); z_i is
            // recomputed where it is needed, so nothing is stored.
            let candidate = |m: usize, i: usize| -> Real {
                match m {
                    0 => 1.0,
                    m if m == i + 1 => 1.0,
                    _ => 0.0,
                }
            };
            let project = |m: usize| -> Vector3<Real> {
                let mut jtc = Vector3::zeros();
                for (i, r) in rows.iter().enumerate() {
                    jtc += r * candidate(m, i);
                }
                chol.solve(&jtc)
            };
            let z = |m: usize, kc: &Vector3<Real>, i: usize, r: &Vector3<Real>| candidate(m, i) - dot(r, kc);
            for m in 0..=n {
                let kc = project(m);
                let zmax = rows.iter().enumerate().map(|(i, r)| z(m, &kc, i, r).abs()).fold(0.0, Real::max);
                if zmax > 1e-6 {
                    // (backlash-free: oriented so that drive 1's share is positive)
                    let first = z(m, &kc, 0, &rows[0]);
                    let orient =
                        if matches!(dist, Distribution::BacklashFree(_)) && first < 0.0 { -1.0 } else { 1.0 };
                    let zi = |i: usize| z(m, &kc, i, &rows[i]) / zmax * orient;
                    let lambda = match dist {
                        Distribution::Preloaded(p) => p,
                        Distribution::BacklashFree(t0) => self.preload_within_limits(u, &zi, t0),
                        _ => self.within_limits(u, &zi),
                    };
                    for (i, ui) in u.iter_mut().enumerate() {
                        *ui += lambda * zi(i);
                    }
                    break;
                }
            }
        }
        Ok(())
    }

    /// The lambda of [`Distribution::Optimal`] for the torques `u` and the null-space direction
    /// `z` (|z|_max = 1): the point nearest 0 of the interval where every |u_i + lambda z_i| <=
    /// limit_i, or where that interval is empty the least largest |u_i + lambda z_i| / limit_i,
    /// which is convex and piecewise linear in lambda, so at lambda = 0 or where two of its
    /// lines cross. Allocation-free.
    fn within_limits(&self, u: &[Real], z: &impl Fn(usize) -> Real) -> Real {
        let legs = self.robot.legs();
        let limit = |i: usize| legs[i].dynamics.torque_limit;
        let (mut lo, mut hi) = (Real::NEG_INFINITY, Real::INFINITY);
        for (i, &ui) in u.iter().enumerate() {
            let (zi, l) = (z(i), limit(i));
            if zi.abs() > 1e-12 {
                let (a, b) = ((-l - ui) / zi, (l - ui) / zi);
                lo = lo.max(a.min(b));
                hi = hi.min(a.max(b));
            } else if ui.abs() > l {
                lo = Real::INFINITY;
            }
        }
        if lo <= hi {
            return 0.0_f64.clamp(lo, hi);
        }
        let peak = |lambda: Real| {
            u.iter().enumerate().map(|(i, &ui)| (ui + lambda * z(i)).abs() / limit(i)).fold(0.0, Real::max)
        };
        let (mut best, mut best_peak) = (0.0, peak(0.0));
        for i in 0..u.len() {
            for j in 0..u.len() {
                // (u_i + l z_i) / limit_i = +-(u_j + l z_j) / limit_j
                for sign in [1.0, -1.0] {
                    let den = z(i) / limit(i) - sign * z(j) / limit(j);
                    if den.abs() > 1e-12 {
                        let lambda = (sign * u[j] / limit(j) - u[i] / limit(i)) / den;
                        let p = peak(lambda);
                        if p < best_peak {
                            (best, best_peak) = (lambda, p);
                        }
                    }
                }
            }
        }
        best
    }

    /// The lambda of [`Distribution::BacklashFree`] for the torques `u` and the oriented
    /// null-space direction `z` (|z|_max = 1): every sign(z_i) (u_i + lambda z_i) >= `t0` bounds
    /// lambda from below, every |u_i + lambda z_i| <= limit_i from both sides; the point nearest 0
    /// of that interval, or where it is empty the largest lambda within the limits.
    /// Allocation-free.
    fn preload_within_limits(&self, u: &[Real], z: &impl Fn(usize) -> Real, t0: Real) -> Real {
        let legs = self.robot.legs();
        let (mut lo, mut hi, mut floor) = (Real::NEG_INFINITY, Real::INFINITY, Real::NEG_INFINITY);
        for (i, &ui) in u.iter().enumerate() {
            let (zi, l) = (z(i), legs[i].dynamics.torque_limit);
            if zi.abs() > 1e-12 {
                let (a, b) = ((-l - ui) / zi, (l - ui) / zi);
                floor = floor.max(a.min(b));
                hi = hi.min(a.max(b));
                // sign(z_i) (u_i + lambda z_i) >= t0
                lo = lo.max((t0 - zi.signum() * ui) / zi.abs());
            }
        }
        let lo = lo.max(floor);
        if lo <= hi { 0.0_f64.clamp(lo, hi) } else { hi }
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
        let minv = my.try_inverse().ok_or(Error::Kinematics(KinematicsError::SingularSystem {
            what: "the reduced mass matrix",
            consequence: "",
        }))?;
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
