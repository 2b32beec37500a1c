//! Newton's method for the direct kinematics (eqs. 17–21).
//!
//! **The paper's formulation, [`Newton`].** Unknowns Z = [x; q2] = [x, y, psi, phi_1..phi_n],
//! equations f(Z, q1) = 0 of eq. (16), 2n of them. Each step solves eq. (18),
//! Phi_Z dZ = -f, then Z <- Z + dZ (eq. 19), until |dZ| <= epsilon (|dZ| is the Euclidean norm of
//! the mixed vector, metres and radians). For n > 3 there are more equations (2n) than unknowns
//! (3 + n), and eq. (18) is solved in the least-squares sense (Gauss–Newton), so that inconsistent,
//! noisy drive measurements give the least-squares pose instead of a failure.
//!
//! How the least-squares step is solved: through the normal equations, exactly, with the passive
//! unknowns eliminated in closed form. Leg i's two rows of Phi_Z read `G_i dx + h_i dphi_i`, with
//! G_i = [I | perp(w_i)] and h_i = l2_i (sin phi_i, -cos phi_i) (see `kinematics::closure`):
//! each phi_i appears in its own leg's rows only. Minimising sum |f_i + G_i dx + h_i dphi_i|^2
//! over dphi_i gives dphi_i = perp(n_i) . (f_i + G_i dx) / l2_i with n_i = (cos phi_i, sin phi_i),
//! and leaves sum (n_i . (f_i + G_i dx))^2, a 3-unknown problem with rows a_i = G_i^T n_i =
//! [n_x, n_y, w_i x n_i] solved by a 3x3 Cholesky (see `lsq.rs` for why normal equations). This is
//! the Schur complement of the (3+n)x(3+n) normal matrix, not an approximation; a test checks it
//! against a dense SVD least-squares solve of the full system.
//!
//! **The reduced formulation, [`NewtonReduced`]** (`newton-x`): unknowns x alone, residuals
//! g_i(x) = |C_i(x) - B_i(q_i)| - l2_i (the distance constraints, phi eliminated exactly), rows
//! a_i = [n_x, n_y, w_i x n_i] with n_i = (C_i - B_i)/|C_i - B_i|. It needs no sine or cosine of
//! the passive angles. Its least-squares metric, sum (|C_i - B_i| - l2_i)^2, equals the paper
//! formulation's sum |f_i|^2 minimised over q2 (for fixed x, the nearest point of the circle
//! |C - B_i| = l2 is at that distance), so both converge to the same least-squares pose.
//!
//! Velocities (eq. 20) and accelerations (eq. 21) solve the same structured least-squares systems
//! with the same factor.

use super::lsq::{Chol3, Normal3};
use super::{DirectKinematics, Sample, Status, first_non_finite};
use crate::math::{
    Pose, Real, Vector2, Vector3, cross, perp, rotate, sin_cos, sin_cos_drive, sin_cos_small, unwrap_near,
};
use crate::model::Robot;
#[allow(unused_imports)]
use crate::prelude::*;
use alloc::sync::Arc;

/// Options of Newton's method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Stop when |dZ| <= epsilon \[m and rad\].
    pub epsilon: Real,
    /// At most this many steps per solve.
    pub max_iterations: u32,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self { epsilon: 1e-12, max_iterations: 50 }
    }
}

/// The result of one Newton solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonReport {
    /// Converged, out of iterations, singular, or a rejected input.
    pub status: Status,
    /// Steps taken.
    pub iterations: u32,
    /// |f(Z, q1)| at the returned point \[m\] (eq. 16; for `newton-x`, |g(x)|).
    pub residual: Real,
    /// |dZ| of the last step \[m and rad\].
    pub step: Real,
}

/// Per-leg scratch, allocated once.
#[derive(Debug, Clone, Copy, Default)]
struct LegScratch {
    /// (cos q_i, sin q_i)
    eq: Vector2<Real>,
    /// w_i = Rot(psi) b_i
    w: Vector2<Real>,
    /// unit distal direction n_i
    n: Vector2<Real>,
    /// f_i (the leg's residual, eq. 16)
    f: Vector2<Real>,
}

/// The state shared by both formulations: the solution and what eqs. (20)–(21) need.
#[derive(Debug, Clone)]
struct Solution {
    x: Pose,
    phi: Vec<Real>,
    legs: Vec<LegScratch>,
    normal: Normal3,
    velocity: Option<Pose>,
    acceleration: Option<Pose>,
    phi_dot: Vec<Real>,
}

impl Solution {
    fn new(robot: &Robot) -> Self {
        let n = robot.n_legs();
        Self {
            x: robot.home(),
            phi: vec![0.0; n],
            legs: vec![LegScratch::default(); n],
            normal: Normal3::new(),
            velocity: None,
            acceleration: None,
            phi_dot: vec![0.0; n],
        }
    }

    /// Eq. (20): Phi_Z Z' = -Phi_q1 q1', in the least-squares sense, at the current solution
    /// (whose `legs` and `normal` are those of the last evaluation). Leg i's rows:
    /// G_i x' + h_i phi_i' + k_i q_i' = 0 with k_i = l1 (sin q_i, -cos q_i).
    fn velocities(&mut self, robot: &Robot, chol: &Chol3, dq: &[Real]) -> Pose {
        let mut r = Vector3::zeros();
        for ((leg, s), &qd) in robot.legs().iter().zip(&self.legs).zip(dq) {
            let kq = -perp(&s.eq) * (leg.proximal * qd);
            let a = Vector3::new(s.n.x, s.n.y, cross(&s.w, &s.n));
            r -= a * s.n.dot(&kq);
        }
        let xd = chol.solve(&r);
        for (((leg, s), &qd), pd) in robot.legs().iter().zip(&self.legs).zip(dq).zip(self.phi_dot.iter_mut())
        {
            let kq = -perp(&s.eq) * (leg.proximal * qd);
            let g = xd.xy() + perp(&s.w) * xd.z;
            *pd = perp(&s.n).dot(&(g + kq)) / leg.distal;
        }
        xd
    }

    /// Eq. (21): Phi_Z' Z' + Phi_Z Z'' + Phi_q1' q1' + Phi_q1 q1'' = 0 for Z'', least squares.
    /// Leg i: G_i x'' + h_i phi_i'' = omega^2 w_i - l1 q_i'^2 e(q_i) - l2 phi_i'^2 e(phi_i) - k_i q_i''.
    fn accelerations(&self, robot: &Robot, chol: &Chol3, xd: &Pose, dq: &[Real], ddq: &[Real]) -> Pose {
        let mut r = Vector3::zeros();
        for (((leg, s), (&qd, &qdd)), &pd) in
            robot.legs().iter().zip(&self.legs).zip(dq.iter().zip(ddq)).zip(&self.phi_dot)
        {
            let rhs = s.w * (xd.z * xd.z) - s.eq * (leg.proximal * qd * qd) - s.n * (leg.distal * pd * pd)
                + perp(&s.eq) * (leg.proximal * qdd);
            let a = Vector3::new(s.n.x, s.n.y, cross(&s.w, &s.n));
            r += a * s.n.dot(&rhs);
        }
        chol.solve(&r)
    }

    fn derivatives(&mut self, robot: &Robot, dq: Option<&[Real]>, ddq: Option<&[Real]>) -> Status {
        self.velocity = None;
        self.acceleration = None;
        let Some(dq) = dq else { return Status::Updated };
        if let Some(d) = first_non_finite(dq) {
            return Status::NonFiniteVelocity { drive: d };
        }
        let Some(chol) = self.normal.factor() else { return Status::Singular };
        let xd = self.velocities(robot, &chol, dq);
        self.velocity = Some(xd);
        if let Some(ddq) = ddq {
            if let Some(d) = first_non_finite(ddq) {
                return Status::NonFiniteAcceleration { drive: d };
            }
            self.acceleration = Some(self.accelerations(robot, &chol, &xd, dq, ddq));
        }
        Status::Updated
    }
}

fn check_q(robot: &Robot, q1: &[Real]) -> Option<Status> {
    if q1.len() != robot.n_legs() {
        return Some(Status::Dimension);
    }
    first_non_finite(q1).map(|drive| Status::NonFinite { drive })
}

fn rejected(status: Status) -> NewtonReport {
    NewtonReport { status, iterations: 0, residual: Real::INFINITY, step: 0.0 }
}

/// Newton's method on Z = [x; q2] (eqs. 17–19), the paper's formulation. See the module docs.
#[derive(Debug, Clone)]
pub struct Newton {
    robot: Arc<Robot>,
    /// Options (may be changed between solves).
    pub options: NewtonOptions,
    sol: Solution,
    trial_phi: Vec<Real>,
    /// A step's base point and direction of the passive coordinates.
    base_phi: Vec<Real>,
    /// The distal directions at the step's base point (cos, sin of `base_phi`).
    base_n: Vec<Vector2<Real>>,
    /// 1 / l2 of each leg (the plain step's dphi_i is a product, not a division).
    inv_distal: Vec<Real>,
    dir_phi: Vec<Real>,
}

/// The damping a refused step starts with, and below which it is dropped (the normal matrix's
/// entries are O(1): sums of unit vectors' products).
const LAMBDA_START: Real = 1e-3;
const LAMBDA_MIN: Real = 1e-9;
/// The rounding of a loop-closure residual's component \[m\]: sums and differences of joint
/// positions of order 1 m carry a few ulps, ~1e-16 m each; ten times that, for robots of a few
/// metres.
const F_ROUNDING: Real = 1e-15;
/// Gauss–Newton steps (eq. 18 as the paper writes it) before the second-order terms join in.
const GAUSS_NEWTON_ITERATIONS: u32 = 10;

impl Newton {
    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// A solver for `robot`, starting from its home pose; allocates its workspace once.
    #[must_use]
    pub fn new(robot: impl Into<Arc<Robot>>, options: NewtonOptions) -> Self {
        let robot: Arc<Robot> = robot.into();
        let n = robot.n_legs();
        Self {
            options,
            sol: Solution::new(&robot),
            trial_phi: vec![0.0; n],
            base_phi: vec![0.0; n],
            base_n: vec![Vector2::zeros(); n],
            inv_distal: robot.legs().iter().map(|leg| 1.0 / leg.distal).collect(),
            dir_phi: vec![0.0; n],
            robot,
        }
    }

    /// Evaluates f (eq. 16) and the reduced normal equations at (x, phi) with the
    /// Levenberg–Marquardt damping `lambda` (0: eq. 18 itself); returns |f|^2.
    ///
    /// Damped, leg i's passive step minimises |g_i - l2 perp(n_i) dphi_i|^2 + lambda dphi_i^2
    /// (g_i = f_i + G_i dx): dphi_i = l2 perp(n_i).g_i / (l2^2 + lambda), which leaves
    /// (n_i.g_i)^2 + mu_i (perp(n_i).g_i)^2 with mu_i = lambda / (l2^2 + lambda): the rows a_i
    /// (weight 1) and b_i = G_i^T perp(n_i) (weight mu_i), plus lambda I for dx.
    ///
    /// The distal directions n_i = (cos phi_i, sin phi_i) are the legs' `n`, kept by the caller
    /// beside phi (`iterate` turns them by each step's dphi_i), so that an evaluation takes one
    /// sine and cosine (of psi) where it took n + 1.
    // (inlined: in the plain steps, lambda = 0 and no second order fold the branches away)
    #[inline(always)]
    fn evaluate(&mut self, x: &Pose, lambda: Real, second_order: bool) -> Real {
        let (s, c) = sin_cos(x.z);
        let e = x.xy();
        let mut normal = Normal3::new();
        let mut f2 = 0.0;
        for (leg, sc) in self.robot.legs().iter().zip(self.sol.legs.iter_mut()) {
            sc.w = rotate(c, s, &leg.platform);
            sc.f = e + sc.w - leg.base - sc.eq * leg.proximal - sc.n * leg.distal;
            f2 += sc.f.norm_squared();
            let a = Vector3::new(sc.n.x, sc.n.y, cross(&sc.w, &sc.n));
            normal.add(&a, -sc.n.dot(&sc.f));
            if second_order || lambda > 0.0 {
                // the passive coordinate's curvature: l2^2 from J^T J, + l2 f.n from the second
                // derivative of -l2 n(phi) (full Newton), + lambda
                let c = leg.distal * leg.distal
                    + if second_order { leg.distal * sc.n.dot(&sc.f) } else { 0.0 }
                    + lambda;
                let mu = 1.0 - leg.distal * leg.distal / c;
                let t = perp(&sc.n);
                let b = Vector3::new(t.x, t.y, cross(&sc.w, &t));
                normal.add_weighted(&b, -t.dot(&sc.f), mu);
            }
            if second_order {
                // d2 f_i / dpsi^2 = -w_i: the Hessian's (psi, psi) entry gains -f_i.w_i
                normal.add_weighted(&Vector3::new(0.0, 0.0, 1.0), 0.0, -sc.f.dot(&sc.w));
            }
        }
        if lambda > 0.0 {
            for e in [Vector3::x(), Vector3::y(), Vector3::z()] {
                normal.add_weighted(&e, 0.0, lambda);
            }
        }
        self.sol.normal = normal;
        f2
    }

    /// Solves f(Z, q1) = 0 from the start pose `start`, with q2 started at the distal-arm
    /// directions that `start` and `q1` imply (phi_i = angle of C_i(start) - B_i(q_i)).
    pub fn solve(&mut self, q1: &[Real], start: &Pose) -> NewtonReport {
        if let Some(s) = check_q(&self.robot, q1) {
            return rejected(s);
        }
        if !start.iter().all(|v| v.is_finite()) {
            return rejected(Status::NonFinitePose);
        }
        let (s, c) = sin_cos(start.z);
        for (((leg, &q), phi), sc) in
            self.robot.legs().iter().zip(q1).zip(self.trial_phi.iter_mut()).zip(self.sol.legs.iter_mut())
        {
            let (sq, cq) = sin_cos_drive(q);
            sc.eq = Vector2::new(cq, sq);
            let u = start.xy() + rotate(c, s, &leg.platform) - leg.base - sc.eq * leg.proximal;
            *phi = u.y.atan2(u.x);
            // (cos phi, sin phi) of that phi, without taking them: u's direction (a point on
            // the base joint, u = 0, has no direction: phi = atan2(0, 0) = 0 then)
            let r = u.norm();
            sc.n = if r > 0.0 { u / r } else { Vector2::new(1.0, 0.0) };
        }
        self.iterate(*start)
    }

    /// Solves f(Z, q1) = 0 from an explicit Z^(0) = [x^(0); q2^(0)] (3 + n values).
    pub fn solve_z(&mut self, q1: &[Real], z0: &[Real]) -> NewtonReport {
        if let Some(s) = check_q(&self.robot, q1) {
            return rejected(s);
        }
        if z0.len() != 3 + self.robot.n_legs() {
            return rejected(Status::Dimension);
        }
        if first_non_finite(z0).is_some() {
            return rejected(Status::NonFinitePose);
        }
        let (x, phi) = z0.split_at(3);
        self.trial_phi.copy_from_slice(phi);
        for ((sc, &q), &ph) in self.sol.legs.iter_mut().zip(q1).zip(phi) {
            let (s, c) = sin_cos_drive(q);
            sc.eq = Vector2::new(c, s);
            let (s, c) = ph.sin_cos();
            sc.n = Vector2::new(c, s);
        }
        self.iterate(Pose::from_column_slice(x))
    }

    /// Iterates from x and the passive angles in `trial_phi`, the legs' `eq` = (cos q_i, sin q_i)
    /// and `n` = (cos phi_i, sin phi_i) set by the caller.
    ///
    /// First the plain Gauss–Newton steps of eqs. (18)–(19) ([`Self::plain`]); only where they do
    /// not converge (a step that raises |f|^2, a singular normal matrix, no convergence within
    /// `GAUSS_NEWTON_ITERATIONS`), the damped, globally convergent solve from the same start
    /// ([`Self::damped`]), whose report and status count the plain steps too. Where every plain
    /// step is accepted the damped solve would take the same steps (lambda stays 0, no
    /// second-order terms for the first `GAUSS_NEWTON_ITERATIONS`): the same iterates up to
    /// rounding (the plain step divides by l2 once and solves by L D L^T), without its
    /// bookkeeping (the trial's base point, the refusal's slack), which cost 40 % of a warm solve.
    fn iterate(&mut self, x: Pose) -> NewtonReport {
        let mut phi = core::mem::take(&mut self.trial_phi);
        // the start, for the damped solve
        self.base_phi.copy_from_slice(&phi);
        for (n, sc) in self.base_n.iter_mut().zip(&self.sol.legs) {
            *n = sc.n;
        }
        let mut end = x;
        let report = match self.plain(&mut end, &mut phi) {
            Ok(report) => report,
            Err(tried) => {
                phi.copy_from_slice(&self.base_phi);
                for (sc, n) in self.sol.legs.iter_mut().zip(&self.base_n) {
                    sc.n = *n;
                }
                end = x;
                let mut report = self.damped(&mut end, &mut phi);
                // every step taken counts, in the report and in its status alike (so a solve that
                // falls back takes at most GAUSS_NEWTON_ITERATIONS + max_iterations steps)
                report.iterations += tried;
                match &mut report.status {
                    Status::Converged { iterations, .. } | Status::OutOfIterations { iterations, .. } => {
                        *iterations += tried;
                    }
                    _ => {}
                }
                report
            }
        };
        if report.status.is_ok() {
            self.sol.x = end;
            for (p, &new) in self.sol.phi.iter_mut().zip(&phi) {
                *p = unwrap_near(new, *p);
            }
        }
        self.trial_phi = phi;
        report
    }

    /// Plain Gauss–Newton, eqs. (18)–(19): the converged report, or the number of steps taken
    /// before a step raised |f|^2 (beyond its rounding), the normal matrix was singular, |f| was
    /// not finite, or `GAUSS_NEWTON_ITERATIONS` (at most `max_iterations`) passed.
    fn plain(&mut self, x: &mut Pose, phi: &mut [Real]) -> Result<NewtonReport, u32> {
        let limit = GAUSS_NEWTON_ITERATIONS.min(self.options.max_iterations);
        let rounding = 2.0 * F_ROUNDING * ((2 * self.robot.n_legs()) as Real).sqrt();
        let mut f2 = self.evaluate(x, 0.0, false);
        for iterations in 1..=limit {
            // (S = L D L^T: no roots, three divisions; the same singularity test as the Cholesky
            // factor's, which eqs. (20)-(21) take at the solution)
            let dx = self.sol.normal.solve_ldl().ok_or(iterations - 1)?;
            let mut d2 = dx.norm_squared();
            // eq. (19): Z^(k+1) = Z^(k) + dZ^(k), each n_i turned by dphi_i with phi_i
            *x += dx;
            for ((&inv_l2, sc), p) in self.inv_distal.iter().zip(self.sol.legs.iter_mut()).zip(phi.iter_mut())
            {
                let g = sc.f + dx.xy() + perp(&sc.w) * dx.z;
                // the damped step's dphi_i with lambda = 0 and no second-order term:
                // l2 perp(n).g / l2^2 = perp(n).g / l2
                let dir = perp(&sc.n).dot(&g) * inv_l2;
                d2 += dir * dir;
                *p += dir;
                let (sd, cd) = sin_cos_small(dir);
                sc.n = rotate(cd, sd, &sc.n);
            }
            let trial = self.evaluate(x, 0.0, false);
            // the damped solve's acceptance (its slack needs a root: only where the first test fails)
            let accepted =
                trial <= f2 + f2 * 1e-9 || trial <= f2 + (f2 * 1e-9 + f2.sqrt() * rounding) + 1e-30;
            if !(accepted && trial.is_finite()) {
                return Err(iterations);
            }
            f2 = trial;
            let step = d2.sqrt();
            if step <= self.options.epsilon {
                let residual = f2.sqrt();
                return Ok(NewtonReport {
                    status: Status::Converged { iterations, residual },
                    iterations,
                    residual,
                    step,
                });
            }
        }
        Err(limit)
    }

    /// Gauss–Newton with Levenberg–Marquardt damping and, after `GAUSS_NEWTON_ITERATIONS`, the
    /// second-order terms: converges from where the plain steps do not.
    ///
    /// Long on purpose: one loop whose state (the damping, the switch to second order, the best
    /// step so far) every part reads and writes, allocation-free on the real-time path.
    fn damped(&mut self, x_out: &mut Pose, phi: &mut [Real]) -> NewtonReport {
        let mut x = *x_out;
        let mut step = Real::INFINITY;
        let mut iterations = 0;
        let mut lambda: Real = 0.0;
        let mut second = false;
        let mut f2 = self.evaluate(&x, lambda, second);
        // Gauss–Newton on the least-squares problem (eq. 18), made globally convergent by
        // Levenberg–Marquardt damping: with inconsistent drive readings (a large residual) the
        // undamped step can overshoot and cycle. A step that does not lower |f|^2 is refused and
        // the damping lambda raised tenfold; an accepted one lowers it tenfold (to 0 below
        // LAMBDA_MIN). Near a consistent solution every full step is accepted with lambda = 0:
        // eqs. (18)-(19) unchanged. Convergence is tested on the step, which vanishes at the
        // least-squares pose whatever its residual.
        let report = loop {
            if iterations >= self.options.max_iterations || !f2.is_finite() {
                let residual = f2.sqrt();
                break NewtonReport {
                    status: Status::OutOfIterations { iterations, residual },
                    iterations,
                    residual,
                    step,
                };
            }
            let Some(chol) = self.sol.normal.factor() else {
                if second && lambda < 1e6 && iterations < self.options.max_iterations {
                    // the Newton model is not convex here: damp it
                    lambda = (lambda * 10.0).max(LAMBDA_START);
                    iterations += 1;
                    f2 = self.evaluate(&x, lambda, second);
                    continue;
                }
                break NewtonReport { status: Status::Singular, iterations, residual: f2.sqrt(), step };
            };
            let dx = chol.solve(&self.sol.normal.r);
            let mut d2 = dx.norm_squared();
            let x0 = x;
            // eq. (19): Z^(k+1) = Z^(k) + dZ^(k); each n_i turned by dphi_i with it, from the
            // step's base direction (kept in `base_n` for a refused step)
            x = x0 + dx;
            for (((leg, sc), (dir, base_n)), (base, p)) in self
                .robot
                .legs()
                .iter()
                .zip(self.sol.legs.iter_mut())
                .zip(self.dir_phi.iter_mut().zip(self.base_n.iter_mut()))
                .zip(self.base_phi.iter_mut().zip(phi.iter_mut()))
            {
                let g = sc.f + dx.xy() + perp(&sc.w) * dx.z;
                let s2 = if second { leg.distal * sc.n.dot(&sc.f) } else { 0.0 };
                *dir = leg.distal * perp(&sc.n).dot(&g) / (leg.distal * leg.distal + s2 + lambda);
                d2 += *dir * *dir;
                *base = *p;
                *p += *dir;
                *base_n = sc.n;
                let (sd, cd) = sin_cos_small(*dir);
                sc.n = rotate(cd, sd, base_n);
            }
            let lower = if lambda * 0.1 < LAMBDA_MIN { 0.0 } else { lambda * 0.1 };
            // after GAUSS_NEWTON_ITERATIONS without convergence the residual is large (the drives
            // disagree): full Newton, with the second-order terms, converges quadratically there
            if iterations + 1 >= GAUSS_NEWTON_ITERATIONS {
                second = true;
            }
            let trial = self.evaluate(&x, lower, second);
            iterations += 1;
            // (a rise at the rounding level of |f|^2 is no rise: 1e-9 of it, or what rounding f's
            // components by F_ROUNDING each changes it by, 2 |f| F_ROUNDING sqrt(2n) — at a small
            // residual of inconsistent readings, e.g. 1e-8 m, the relative term alone is too
            // strict, and near-converged steps were refused until the iterations ran out)
            let slack = f2 * 1e-9 + 2.0 * f2.sqrt() * F_ROUNDING * ((2 * self.robot.n_legs()) as Real).sqrt();
            if trial <= f2 + slack + 1e-30 || !trial.is_finite() {
                f2 = trial;
                let damped = lambda > 0.0;
                lambda = lower;
                step = d2.sqrt();
                // a damped step is short for the damping's sake: not a sign of convergence
                if step <= self.options.epsilon && !damped {
                    break NewtonReport {
                        status: Status::Converged { iterations, residual: f2.sqrt() },
                        iterations,
                        residual: f2.sqrt(),
                        step,
                    };
                }
            } else {
                // refused: back to Z^(k), more damping
                x = x0;
                phi.copy_from_slice(&self.base_phi);
                for (sc, n) in self.sol.legs.iter_mut().zip(&self.base_n) {
                    sc.n = *n;
                }
                lambda = (lambda * 10.0).max(LAMBDA_START);
                second = true;
                f2 = self.evaluate(&x, lambda, second);
            }
        };
        if report.status.is_ok() && (second || lambda > 0.0) {
            // eqs. (20)-(21) reuse the normal equations at the solution: the plain J^T J
            self.evaluate(&x, 0.0, false);
        }
        *x_out = x;
        report
    }

    /// The last solution's pose x.
    #[must_use]
    pub fn pose(&self) -> Pose {
        self.sol.x
    }

    /// The last solution's passive coordinates q2 = (phi_1..phi_n) \[rad\].
    #[must_use]
    pub fn q2(&self) -> &[Real] {
        &self.sol.phi
    }

    /// The passive velocities phi' of the last [`Newton::velocities`] call \[rad/s\].
    #[must_use]
    pub fn q2_dot(&self) -> &[Real] {
        &self.sol.phi_dot
    }

    /// Eq. (20) at the last solution: x' from q1' (and phi' in [`Newton::q2_dot`]).
    /// `None` if the system is singular or the input is not finite.
    pub fn velocities(&mut self, dq1: &[Real]) -> Option<Pose> {
        self.sol.derivatives(&self.robot, Some(dq1), None);
        self.sol.velocity
    }

    /// Eqs. (20) and (21) at the last solution: (x', x'') from q1', q1''.
    pub fn velocities_accelerations(&mut self, dq1: &[Real], ddq1: &[Real]) -> Option<(Pose, Pose)> {
        self.sol.derivatives(&self.robot, Some(dq1), Some(ddq1));
        Some((self.sol.velocity?, self.sol.acceleration?))
    }
}

/// The `DirectKinematics` face of both formulations: a solve from the previous solution (a warm
/// start), then eqs. (20)–(21) where the sample has drive velocities and accelerations.
macro_rules! newton_kinematics {
    ($ty:ident, $name:literal) => {
        impl DirectKinematics for $ty {
            fn name(&self) -> &'static str {
                $name
            }

            fn reset(&mut self, pose: Pose, _q: &[Real]) {
                self.sol.x = pose;
                self.sol.velocity = None;
                self.sol.acceleration = None;
            }

            fn step(&mut self, sample: &Sample<'_>) -> Status {
                let start = self.sol.x;
                let report = self.solve(sample.q, &start);
                if !report.status.is_ok() {
                    return report.status;
                }
                match self.sol.derivatives(&self.robot, sample.dq, sample.ddq) {
                    Status::Updated => report.status,
                    other => other,
                }
            }

            fn pose(&self) -> Pose {
                self.sol.x
            }

            fn velocity(&self) -> Option<Pose> {
                self.sol.velocity
            }

            fn acceleration(&self) -> Option<Pose> {
                self.sol.acceleration
            }
        }
    };
}

newton_kinematics!(Newton, "newton");
newton_kinematics!(NewtonReduced, "newton-x");

/// Gauss–Newton on x alone with the distance constraints |C_i - B_i| = l2_i (`newton-x`).
/// Same least-squares pose as [`Newton`]; see the module docs.
#[derive(Debug, Clone)]
pub struct NewtonReduced {
    robot: Arc<Robot>,
    /// Options (may be changed between solves).
    pub options: NewtonOptions,
    sol: Solution,
}

impl NewtonReduced {
    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// A solver for `robot`, starting from its home pose; allocates its workspace once.
    #[must_use]
    pub fn new(robot: impl Into<Arc<Robot>>, options: NewtonOptions) -> Self {
        let robot: Arc<Robot> = robot.into();
        Self { options, sol: Solution::new(&robot), robot }
    }

    /// Evaluates g(x) and the normal equations; stores n_i, w_i. Returns |g|^2 (NaN if a C_i = B_i).
    fn evaluate(&mut self, x: &Pose) -> Real {
        let (s, c) = x.z.sin_cos();
        let e = x.xy();
        let mut normal = Normal3::new();
        let mut g2 = 0.0;
        for (leg, sc) in self.robot.legs().iter().zip(self.sol.legs.iter_mut()) {
            sc.w = rotate(c, s, &leg.platform);
            let u = e + sc.w - leg.base - sc.eq * leg.proximal;
            let rho = u.norm();
            if rho <= 1e-15 {
                return Real::NAN;
            }
            sc.n = u / rho;
            let g = rho - leg.distal;
            // f_i at the optimal phi_i = atan2(u): (|u| - l2) n_i
            sc.f = sc.n * g;
            g2 += g * g;
            let a = Vector3::new(sc.n.x, sc.n.y, cross(&sc.w, &sc.n));
            normal.add(&a, -g);
        }
        self.sol.normal = normal;
        g2
    }

    /// Solves for x from the start pose `start`.
    pub fn solve(&mut self, q1: &[Real], start: &Pose) -> NewtonReport {
        if let Some(s) = check_q(&self.robot, q1) {
            return rejected(s);
        }
        if !start.iter().all(|v| v.is_finite()) {
            return rejected(Status::NonFinitePose);
        }
        for (sc, &q) in self.sol.legs.iter_mut().zip(q1) {
            let (s, c) = q.sin_cos();
            sc.eq = Vector2::new(c, s);
        }
        let mut x = *start;
        let mut step = Real::INFINITY;
        let mut iterations = 0;
        let report = loop {
            let g2 = self.evaluate(&x);
            if step <= self.options.epsilon && g2.is_finite() {
                break NewtonReport {
                    status: Status::Converged { iterations, residual: g2.sqrt() },
                    iterations,
                    residual: g2.sqrt(),
                    step,
                };
            }
            if iterations >= self.options.max_iterations || !g2.is_finite() {
                let residual = if g2.is_finite() { g2.sqrt() } else { Real::INFINITY };
                break NewtonReport {
                    status: Status::OutOfIterations { iterations, residual },
                    iterations,
                    residual,
                    step,
                };
            }
            let Some(chol) = self.sol.normal.factor() else {
                break NewtonReport { status: Status::Singular, iterations, residual: g2.sqrt(), step };
            };
            let dx = chol.solve(&self.sol.normal.r);
            x += dx;
            step = dx.norm();
            iterations += 1;
        };
        if report.status.is_ok() {
            self.sol.x = x;
            for (p, sc) in self.sol.phi.iter_mut().zip(&self.sol.legs) {
                *p = unwrap_near(sc.n.y.atan2(sc.n.x), *p);
            }
        }
        report
    }

    /// The last solution's pose x.
    #[must_use]
    pub fn pose(&self) -> Pose {
        self.sol.x
    }

    /// The passive angles at the last solution (directions of C_i - B_i) \[rad\].
    #[must_use]
    pub fn q2(&self) -> &[Real] {
        &self.sol.phi
    }
}
