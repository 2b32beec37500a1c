//! The fit: each sample's pose solved for the current geometry and eliminated from the normal
//! equations (a Schur complement, over the samples in parallel), and Levenberg-Marquardt steps
//! on the geometry.

use crate::error::KinematicsError;
#[allow(unused_imports)]
use crate::prelude::*;

use super::parameters::{reading_at, set_geometry};
use super::*;
use crate::error::SampleFault;

/// Per-sample sums: the reduced normal equations.
#[derive(Debug, Clone)]
pub(super) struct Normal {
    pub(super) h: Vec<Real>,
    pub(super) g: Vec<Real>,
    pub(super) ssr: Real,
    /// Samples whose pose did not settle.
    pub(super) unsettled: usize,
}

impl Normal {
    fn zeros(p: usize) -> Self {
        Self { h: vec![0.0; p * p], g: vec![0.0; p], ssr: 0.0, unsettled: 0 }
    }

    /// H (p x p) and g as matrices.
    pub(super) fn matrices(&self) -> (DMatrix<Real>, DVector<Real>) {
        let p = self.g.len();
        (DMatrix::from_row_slice(p, p, &self.h), DVector::from_column_slice(&self.g))
    }

    fn add(mut self, other: &Normal) -> Self {
        self.h.iter_mut().zip(&other.h).for_each(|(a, b)| *a += b);
        self.g.iter_mut().zip(&other.g).for_each(|(a, b)| *a += b);
        self.ssr += other.ssr;
        self.unsettled += other.unsettled;
        self
    }
}

/// Per-thread scratch of the per-sample work.
pub(super) struct Scratch {
    /// The last pose solved did not settle within [`POSE_STEPS`].
    unsettled: bool,
    r: Vec<Real>,
    jx: Vec<[Real; 3]>,
    jg: Vec<[Real; PER_LEG]>,
    a: Vec<Real>,
}

impl Scratch {
    fn new(n: usize, p: usize) -> Self {
        Self {
            unsettled: false,
            r: vec![0.0; n],
            jx: vec![[0.0; 3]; n],
            jg: vec![[0.0; PER_LEG]; n],
            a: vec![0.0; n * p],
        }
    }
}

/// The residuals r_j = wrap(m_j - predicted) and derivatives at `pose`, into `s`.
pub(super) fn evaluate(legs: &[Leg], m: &[Real], pose: &Pose, s: &mut Scratch) -> Result<Real> {
    let (sn, cs) = pose.z.sin_cos();
    let e = pose.xy();
    let mut ssr = 0.0;
    for (j, leg) in legs.iter().enumerate() {
        let lr = reading_at(leg, j, &e, cs, sn)?;
        let r = wrap_angle(m[j] - lr.reading);
        s.r[j] = r;
        s.jx[j] = lr.d_pose;
        s.jg[j] = lr.d_geometry;
        ssr += r * r;
    }
    Ok(ssr)
}

pub(super) fn normal3(s: &Scratch) -> (Matrix3<Real>, Vector3<Real>) {
    let mut n3 = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (row, r) in s.jx.iter().zip(&s.r) {
        let v = Vector3::from(*row);
        n3 += v * v.transpose();
        b += v * *r;
    }
    (n3, b)
}

/// The longest position step of the pose's Gauss–Newton iteration, in platform radii (max |b_j|):
/// 0.2 of it is 28 mm for `paper`.
pub(super) const MAX_STEP_XY: Real = 0.2;

/// The longest orientation step \[rad\].
pub(super) const MAX_STEP_PSI: Real = 0.1;

/// Gauss–Newton steps of one pose at most (with the trust region, 12 platform radii from the start).
pub(super) const POSE_STEPS: usize = 60;

/// The least-squares pose of one sample for fixed geometry (Gauss–Newton from `pose`, halving a
/// step that leaves the reach). Leaves the residuals and derivatives at the solution in `s`.
pub(super) fn solve_pose(legs: &[Leg], m: &[Real], pose: &mut Pose, s: &mut Scratch) -> Result<Real> {
    s.unsettled = false;
    let mut ssr = evaluate(legs, m, pose, s)?;
    let max_xy = MAX_STEP_XY * legs.iter().map(|l| l.platform.norm()).fold(0.0, Real::max);
    let mut last = Real::INFINITY;
    let mut gain = Real::INFINITY;
    for _ in 0..POSE_STEPS {
        let (n3, b) = normal3(s);
        let Some(inv) = n3.try_inverse() else {
            return Err(Error::Kinematics(KinematicsError::SingularSystem {
                what: "the pose's least-squares matrix",
                consequence: ": the pose is at a parallel singularity",
            }));
        };
        let delta = inv * b;
        let step = Pose::new(delta.x, delta.y, delta.z);
        // a trust region: a sample's pose is near its start (the previous sample's), and a long
        // Gauss–Newton step near a singularity would jump to another assembly of the robot
        let mut scale = (max_xy / delta.xy().norm()).min(MAX_STEP_PSI / delta.z.abs()).min(1.0);
        let start = *pose;
        let f0 = ssr;
        let mut accepted = None;
        for _ in 0..30 {
            match evaluate(legs, m, &(start + step * scale), s) {
                Ok(v) if v <= f0 * (1.0 + 1e-12) + 1e-30 => {
                    accepted = Some(v);
                    break;
                }
                _ => scale *= 0.5,
            }
        }
        let Some(f1) = accepted else {
            // no step lowers the residual: back at the last pose (a minimum to rounding)
            return evaluate(legs, m, pose, s);
        };
        // a line search along the step: where the residuals are large against the curvature (a
        // miscalibrated model near a singularity) Gauss–Newton overshoots and converges slowly,
        // so take the best of the step, its half and the parabola through f(0), f(h/2), f(h)
        let (mut best, mut best_f) = (scale, f1);
        if let Ok(fh) = evaluate(legs, m, &(start + step * (0.5 * scale)), s) {
            if fh < best_f {
                (best, best_f) = (0.5 * scale, fh);
            }
            let c = 2.0 * (f1 - 2.0 * fh + f0);
            let bq = f1 - f0 - c;
            if c > 0.0 {
                let a = (-bq / (2.0 * c)).clamp(0.05, 1.0) * scale;
                if let Ok(fa) = evaluate(legs, m, &(start + step * a), s)
                    && fa < best_f
                {
                    best = a;
                }
            }
        }
        *pose = start + step * best;
        ssr = evaluate(legs, m, pose, s)?;
        last = step.amax() * best;
        gain = f0 - ssr;
        if last <= 1e-14 {
            return Ok(ssr);
        }
    }
    // steps at the rounding level of the pose (well under a nanometre), or a residual that no
    // longer falls (a flat valley, where the pose is poorly determined), have settled it too
    // otherwise the best pose found stands, marked: far from the solution (the nominal
    // geometry, a large residual) Gauss–Newton crawls, and the next geometry's pass goes on
    // from here; at the identified geometry it settles (a pose still unsettled there is warned of)
    s.unsettled = !(last <= 1e-9 || gain <= 1e-12 * ssr);
    Ok(ssr)
}

/// Adds sample's reduced normal equations: B = P A with A = dr/dp, H += BᵀB, g += Bᵀ r.
pub(super) fn accumulate(
    s: &mut Scratch,
    map: &[Vec<(usize, usize, Real)>],
    p: usize,
    acc: &mut Normal,
    weight: Real,
) {
    let n = s.r.len();
    // A = dr/dp = -dm/dθ G (n x p)
    s.a.iter_mut().for_each(|v| *v = 0.0);
    for (j, (entries, jg)) in map.iter().zip(&s.jg).enumerate() {
        for &(k, t, c) in entries {
            s.a[j * p + k] -= c * jg[t];
        }
    }
    // P A = A - J_x (J_xᵀ J_x)⁻¹ J_xᵀ A
    let (n3, _) = normal3(s);
    let inv = n3.try_inverse().unwrap_or_else(Matrix3::zeros);
    for k in 0..p {
        let mut jta = Vector3::zeros();
        for j in 0..n {
            jta += Vector3::from(s.jx[j]) * s.a[j * p + k];
        }
        let y = inv * jta;
        for j in 0..n {
            s.a[j * p + k] -= Vector3::from(s.jx[j]).dot(&y);
        }
    }
    // r ⟂ J_x at the pose's optimum, so Bᵀ r = Aᵀ P r = Aᵀ r to rounding
    for j in 0..n {
        let row = &s.a[j * p..(j + 1) * p];
        for (k, &bk) in row.iter().enumerate() {
            if bk == 0.0 {
                continue;
            }
            acc.g[k] += weight * bk * s.r[j];
            for (l, &bl) in row.iter().enumerate().skip(k) {
                acc.h[k * p + l] += weight * bk * bl;
            }
        }
    }
}

/// The longest step of a geometric parameter in one LM iteration, in platform radii (and the
/// same number in radians for an offset): 0.02 is 2.8 mm for `paper`.
pub(super) const MAX_GEOMETRY_STEP: Real = 0.02;

/// Rounds of the robust fit at most (each with its scale from the residual it starts at).
pub(super) const ROBUST_ROUNDS: usize = 6;

/// Samples a parallel chunk holds.
pub(super) const CHUNK: usize = 2048;

/// Solves every pose for the geometry θ (warm from `poses`) and sums the reduced normal
/// equations. A sample that no pose explains fails with its number.
pub(super) fn normal_equations(
    nominal: &Robot,
    theta: &[Real],
    readings: &[Real],
    poses: &mut [Pose],
    map: &[Vec<(usize, usize, Real)>],
    p: usize,
    robust: Option<Real>,
) -> Result<Normal> {
    let n = nominal.n_legs();
    let mut legs = nominal.legs().to_vec();
    set_geometry(&mut legs, theta);
    let legs = &legs;
    let parts: Vec<Result<Normal>> = poses
        .par_chunks_mut(CHUNK)
        .zip(readings.par_chunks(CHUNK * n))
        .enumerate()
        .map(|(c, (poses, readings))| {
            let mut s = Scratch::new(n, p);
            let mut acc = Normal::zeros(p);
            // the previous sample's pose and residual at this geometry, in this pass
            let mut previous: Option<(Pose, Real)> = None;
            for (i, (pose, m)) in poses.iter_mut().zip(readings.chunks_exact(n)).enumerate() {
                let own = solve_pose(legs, m, pose, &mut s);
                // a pose far worse than its neighbour's may sit in another basin (carried from
                // a poorer geometry): try again from the neighbour's, keep the better
                let ssr = match (own, previous) {
                    (Ok(v), Some((x, pv))) if v > 4.0 * pv + 1e-20 => {
                        let mut other = x;
                        match solve_pose(legs, m, &mut other, &mut s) {
                            Ok(w) if w < v => {
                                *pose = other;
                                w
                            }
                            // back to the own solution, its derivatives in the scratch
                            _ => solve_pose(legs, m, pose, &mut s)?,
                        }
                    }
                    (Err(_), Some((x, _))) => {
                        *pose = x;
                        solve_pose(legs, m, pose, &mut s).map_err(|e| sample_error(c * CHUNK + i, &e))?
                    }
                    (own, _) => own.map_err(|e| sample_error(c * CHUNK + i, &e))?,
                };
                previous = Some((*pose, ssr));
                acc.unsettled += usize::from(s.unsettled);
                // Cauchy's robust loss c² ln(1 + ssr_i / c²), by iteratively reweighted least
                // squares: weight 1 / (1 + ssr_i / c²)
                let weight = match robust {
                    Some(c2) => {
                        acc.ssr += c2 * (ssr / c2).ln_1p();
                        1.0 / (1.0 + ssr / c2)
                    }
                    None => {
                        acc.ssr += ssr;
                        1.0
                    }
                };
                accumulate(&mut s, map, p, &mut acc, weight);
            }
            Ok(acc)
        })
        .collect();
    let mut total = Normal::zeros(p);
    for part in parts {
        total = total.add(&part?);
    }
    // mirror the upper triangle
    for k in 0..p {
        for l in 0..k {
            total.h[k * p + l] = total.h[l * p + k];
        }
    }
    Ok(total)
}

pub(super) fn sample_error(sample: usize, e: &Error) -> Error {
    let why = match e {
        Error::Calibration(CalibrationError::Sample { why, .. }) => why.clone(),
        other => SampleFault::Unexplained(Box::new(other.clone())),
    };
    Error::Calibration(CalibrationError::Sample { sample, why })
}

/// The first poses: each sample's least-squares pose for the nominal geometry, from the previous
/// sample's (from the home pose at the first sample and at every index in `starts`, and again
/// from home when the previous pose does not lead to one).
pub(super) fn initial_poses(robot: &Robot, readings: &[Real], starts: &[usize]) -> Result<Vec<Pose>> {
    let n = robot.n_legs();
    let mut s = Scratch::new(n, 0);
    let mut poses = Vec::with_capacity(readings.len() / n);
    let mut pose = robot.home();
    let mut rate = Pose::zeros();
    for (i, m) in readings.chunks_exact(n).enumerate() {
        let fresh = i == 0 || starts.contains(&i);
        if fresh {
            pose = robot.home();
            rate = Pose::zeros();
        }
        // from the previous pose moved on by the previous step (a linear prediction)
        let mut candidate = pose + rate;
        let ok = solve_pose(robot.legs(), m, &mut candidate, &mut s);
        let ok = match ok {
            Ok(_) => Ok(candidate),
            Err(_) => {
                let mut from_home = robot.home();
                solve_pose(robot.legs(), m, &mut from_home, &mut s).map(|_| from_home)
            }
        };
        let next = ok.map_err(|e| sample_error(i, &e))?;
        // the first pose of a recording was found from home: no step to go on from
        rate = if fresh { Pose::zeros() } else { next - pose };
        pose = next;
        poses.push(pose);
    }
    Ok(poses)
}

/// Cholesky solve of (H + λ diag H) δ = -g.
pub(super) fn lm_step(h: &DMatrix<Real>, g: &DVector<Real>, lambda: Real) -> Option<DVector<Real>> {
    let mut m = h.clone();
    for k in 0..m.nrows() {
        m[(k, k)] += lambda * h[(k, k)].max(Real::MIN_POSITIVE);
    }
    m.cholesky().map(|c| -c.solve(g))
}

/// The least-squares problem of one identification: the nominal robot and its gauge, the kept
/// readings (N x n) and the map from a leg's parameters to the free ones.
pub(super) struct Problem<'a> {
    /// The nominal robot (θ0, the starting geometry).
    pub(super) nominal: &'a Robot,
    /// Which parameters are free.
    pub(super) gauge: &'a Gauge,
    /// The readings the fit explains.
    pub(super) readings: &'a [Real],
    /// A leg's parameters in the free vector ([`Gauge::per_leg`]).
    pub(super) map: &'a [Vec<(usize, usize, Real)>],
    /// The iteration limit and the tolerances.
    pub(super) options: &'a Options,
    /// The nominal geometry θ0.
    pub(super) theta0: Vec<Real>,
}

/// Where a fit stands: the free parameters, the samples' poses and the normal equations there.
#[derive(Debug, Clone)]
pub(super) struct Estimate {
    /// The free parameters (the offsets from θ0 along the gauge's free directions).
    pub(super) pvec: DVector<Real>,
    /// Each sample's pose at that geometry.
    pub(super) poses: Vec<Pose>,
    /// The reduced normal equations at them.
    pub(super) normal: Normal,
}

/// What a Levenberg–Marquardt run leaves: where it ended, its iterations and whether it
/// converged.
#[derive(Debug, Clone)]
pub(super) struct Fitted {
    /// The last accepted estimate.
    pub(super) estimate: Estimate,
    /// Iterations taken.
    pub(super) iterations: usize,
    /// Whether the residual settled.
    pub(super) converged: bool,
}

impl Problem<'_> {
    /// The geometry θ of the free parameters `pvec`.
    pub(super) fn theta(&self, pvec: &DVector<Real>) -> Vec<Real> {
        self.gauge.theta(&self.theta0, pvec.as_slice())
    }

    /// The normal equations at the free parameters `pvec`, the poses solved from `poses` (and
    /// left there), on the plain (`robust` None) or Cauchy's robust cost of scale `robust`.
    pub(super) fn normal_at(
        &self,
        pvec: &DVector<Real>,
        poses: &mut [Pose],
        robust: Option<Real>,
    ) -> Result<Normal> {
        normal_equations(
            self.nominal,
            &self.theta(pvec),
            self.readings,
            poses,
            self.map,
            self.gauge.free.len(),
            robust,
        )
    }

    /// Levenberg–Marquardt on the reduced problem from `start`, on the plain or the robust cost.
    pub(super) fn levenberg_marquardt(&self, robust: Option<Real>, start: Estimate) -> Fitted {
        let Estimate { mut pvec, mut poses, mut normal } = start;
        let (nominal, options) = (self.nominal, self.options);
        let samples = poses.len();
        let max_step = MAX_GEOMETRY_STEP * nominal.characteristic_length();
        let mut lambda = 1e-6;
        let mut iterations = 0;
        let mut converged = false;
        while iterations < options.max_iterations {
            iterations += 1;
            let (h, g) = normal.matrices();
            let Some(mut delta) = lm_step(&h, &g, lambda) else {
                lambda *= 10.0;
                continue;
            };
            // a trust region on the geometry: far from the solution the linear model is poor, and a
            // long first step (centimetres for millimetres of error) lands in another minimum, with
            // poses on other branches
            let longest = delta.amax();
            if longest > max_step {
                delta *= max_step / longest;
            }
            let trial = &pvec + &delta;
            let mut trial_poses = poses.clone();
            match self.normal_at(&trial, &mut trial_poses, robust) {
                // the gain ratio: the actual decrease against the linear model's,
                // |r + B δ|^2 = ssr + 2 gᵀδ + δᵀ H δ; a step that does much worse than its model
                // (along a weak valley, where the model's curvature is tiny) is refused
                Ok(next)
                    if next.ssr <= normal.ssr
                        && normal.ssr - next.ssr
                            >= 0.25 * -(2.0 * g.dot(&delta) + delta.dot(&(&h * &delta))) =>
                {
                    // converged when the undamped Gauss–Newton step would lower the residual by a
                    // negligible fraction (a damped step's own gain can be small far from the optimum)
                    let (h1, g1) = next.matrices();
                    let predicted = lm_step(&h1, &g1, 0.0).map_or(0.0, |d| -g1.dot(&d));
                    let done = predicted <= 1e-10 * next.ssr || next.ssr <= 1e-30 * samples as Real;
                    converged |= done;
                    pvec = trial;
                    poses = trial_poses;
                    normal = next;
                    lambda = (lambda / 10.0).max(1e-12);
                    if done {
                        break;
                    }
                }
                _ => {
                    lambda *= 10.0;
                    if lambda > 1e12 {
                        break;
                    }
                }
            }
        }

        Fitted { estimate: Estimate { pvec, poses, normal }, iterations, converged }
    }
}
