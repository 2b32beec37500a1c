//! Self-calibration from the redundant drive: the geometry identified from drive angles alone.
//!
//! A robot with n > 3 drives and 3 degrees of freedom measures, at every sample, n - 3 more
//! angles than its pose needs: the readings of a miscalibrated robot are inconsistent with any
//! pose of the nominal model. Logged over a motion, those inconsistencies identify the geometry
//! without an external pose sensor.
//!
//! ## The model
//!
//! Per leg j the unknowns are θ_j = (A_j, b_j, l1_j, l2_j, o_j): the base joint, the platform
//! joint (platform coordinates), the arm lengths and the encoder offset (the encoder reads
//! q_j + o_j). At sample i with pose x_i = (x, y, psi) the reading is predicted by the inverse
//! kinematics of eq. (22), which is the loop closure of eq. (16),
//! `E + Rot(psi) b_j - A_j - l1_j u(q_j) - l2_j u(phi_j) = 0`, solved for q_j with the passive
//! angle phi_j eliminated. The residual of reading m_ij is
//!
//! ```text
//! r_ij = wrap(m_ij - o_j - q_j(x_i; θ_j))                      [rad]
//! ```
//!
//! and the identification minimises Σ r_ij^2 over θ and every pose x_i (the poses are nuisance
//! unknowns). Differentiating the closure along u(phi_j) (which removes δphi_j) gives the
//! derivatives that the Gauss–Newton steps use ([`leg_reading`]):
//!
//! ```text
//! δq_j = [u(phi_j)·(δE + perp(w_j) δpsi + Rot(psi) δb_j - δA_j) - u(phi_j)·u(q_j) δl1_j - δl2_j]
//!        / (l1_j sin(phi_j - q_j)),            w_j = Rot(psi) b_j,
//! ```
//!
//! singular where the leg's arms align (sin(phi_j - q_j) = 0, its serial singularity).
//!
//! ## The solver: poses eliminated (variable projection)
//!
//! For fixed θ each pose is the least-squares direct kinematics of its sample (a 3-unknown
//! Gauss–Newton, warm-started from the previous sample). The θ step is Levenberg–Marquardt on
//! the reduced problem: with J_x (n x 3) and J_θ the derivatives of sample i's residuals, the
//! projector P_i = I - J_x (J_xᵀ J_x)⁻¹ J_xᵀ onto what no pose change can explain gives the
//! Schur complement `H = Σ_i J_θᵀ P_i J_θ` of the joint normal equations. Each sample
//! costs O(n p²) for p parameters and the samples are independent, so they run on every core:
//! 10^5 samples take about two seconds on two cores. H⁻¹ σ² is the parameters' covariance with the
//! poses marginalised out.
//!
//! Where plain least squares from the nominal geometry stops without explaining the readings, the
//! fit is run again on Cauchy's robust cost (iteratively reweighted): with the nominal geometry a
//! sample's pose is off by the readings' inconsistency times J1's condition number, and those far
//! off pull the first steps into another minimum. Along the suggested motion this converges from
//! several millimetres and milliradians off (tested); farther, [`CalibrationError::PoorFit`] says so.
//!
//! ## The gauge: what drive angles cannot see
//!
//! Seven motions of the parameters leave every reading unchanged, whatever the motion:
//! - a rigid motion of the base frame (3): every A_j and every pose moved together; its rotation
//!   turns every q_j by the same angle, which the encoder offsets take back;
//! - the choice of the platform frame (3): b_j -> Rot(β) b_j + t for all j, with every pose
//!   compensating;
//! - a uniform scale (1): every length and every position scaled, every angle unchanged.
//!
//! So the identification Jacobian of the 7n geometric parameters and the 3N poses has a null
//! space of dimension 7 (checked numerically in the tests at the nominal robot). [`Gauge`] fixes
//! it by keeping at their nominal values leg 1's base point (2: the translation), the direction
//! from leg 1's base to leg 2's (1: the rotation), leg 1's platform point (2), the direction from
//! leg 1's platform point to leg 2's (1) and leg 1's proximal length (1: the scale). Leg 2's base
//! and platform points keep one free coordinate each, their distance along the fixed direction,
//! reported as the component that direction runs along most (`leg2.base.x` for `paper`). That
//! leaves 7n - 7 parameters (21 for four legs), and the null space after the gauge has dimension
//! 0 (also tested).
//!
//! ## Identifiability
//!
//! The report ([`Report`]) gives the residual RMS before and after, each parameter with its
//! standard deviation (σ² from the residuals over the degrees of freedom N(n - 3) - p), and the
//! weakest combinations of parameters (the covariance's largest principal axes). A motion that
//! does not determine a combination is refused ([`CalibrationError::NotIdentifiable`] when the
//! column-scaled condition number exceeds [`Options::max_condition`],
//! [`CalibrationError::Imprecise`] when a combination's standard deviation exceeds
//! [`Options::max_std`], [`CalibrationError::WeaklyExcited`] when the motion would leave it
//! undetermined by any but noise-free readings, see [`Options::max_amplification`]), naming the
//! combination.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::error::{CalibrationError, Error, Result};
use crate::math::{Pose, Real, Vector2, cross, perp, rotate, wrap_angle};
use crate::model::{Leg, Robot};

/// Geometric parameters per leg: base x, y; platform x, y; proximal; distal; encoder offset.
pub const PER_LEG: usize = 7;

/// The parameters' keys in a leg's block of θ, with their components.
const KEYS: [(&str, Option<&str>); PER_LEG] = [
    ("base", Some("x")),
    ("base", Some("y")),
    ("platform", Some("x")),
    ("platform", Some("y")),
    ("proximal", None),
    ("distal", None),
    ("encoder_offset", None),
];

/// The robot-file name of entry `index` of θ: `leg3.base.x`, `leg1.proximal`.
#[must_use]
pub fn parameter_name(index: usize) -> String {
    let (key, component) = KEYS[index % PER_LEG];
    let leg = index / PER_LEG + 1;
    match component {
        Some(c) => format!("leg{leg}.{key}.{c}"),
        None => format!("leg{leg}.{key}"),
    }
}

/// The robot's geometry θ: per leg (A_x, A_y, b_x, b_y, l1, l2, o), 7n values in leg order.
#[must_use]
pub fn geometry(robot: &Robot) -> Vec<Real> {
    robot
        .legs()
        .iter()
        .flat_map(|l| {
            [l.base.x, l.base.y, l.platform.x, l.platform.y, l.proximal, l.distal, l.encoder_offset]
        })
        .collect()
}

/// `legs` with the geometry θ written into them (dynamics untouched).
fn set_geometry(legs: &mut [Leg], theta: &[Real]) {
    for (l, t) in legs.iter_mut().zip(theta.chunks_exact(PER_LEG)) {
        l.base = Vector2::new(t[0], t[1]);
        l.platform = Vector2::new(t[2], t[3]);
        l.proximal = t[4];
        l.distal = t[5];
        l.encoder_offset = t[6];
    }
}

/// A robot like `nominal` (name, dynamics, home pose) with the geometry θ, validated.
pub fn with_geometry(nominal: &Robot, name: &str, theta: &[Real]) -> Result<Robot> {
    if theta.len() != PER_LEG * nominal.n_legs() {
        return Err(Error::Dimension { what: "θ", got: theta.len(), legs: nominal.n_legs() });
    }
    let mut legs = nominal.legs().to_vec();
    set_geometry(&mut legs, theta);
    Robot::new(name, nominal.gravity(), legs, *nominal.platform(), nominal.home())
}

/// A leg's predicted encoder reading m_j = q_j + o_j at a pose, with its derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegReading {
    /// The reading q_j + o_j \[rad\], q_j in (-pi, pi] before the offset.
    pub reading: Real,
    /// dm_j / d(x, y, psi): the leg's row of J1 (eq. 23).
    pub d_pose: [Real; 3],
    /// dm_j / dθ_j, θ_j = (A_x, A_y, b_x, b_y, l1, l2, o).
    pub d_geometry: [Real; PER_LEG],
}

/// The reading of leg `index` at `pose` and its derivatives (the closure of eq. 16
/// differentiated along u(phi_j); see the module's documentation). Fails where the pose is out of
/// the leg's reach or at its serial singularity.
pub fn leg_reading(leg: &Leg, index: usize, pose: &Pose) -> Result<LegReading> {
    let (s, c) = pose.z.sin_cos();
    reading_at(leg, index, &pose.xy(), c, s)
}

#[inline]
fn reading_at(leg: &Leg, index: usize, e: &Vector2<Real>, c: Real, s: Real) -> Result<LegReading> {
    let (w, cj, b) = leg.elbow_point(index, e, c, s)?;
    let p = b - leg.base;
    let u = cj - b;
    let uq = p / leg.proximal;
    let uphi = u / leg.distal;
    // l1 sin(phi - q): zero where the arms align
    let denom = leg.proximal * cross(&uq, &uphi);
    if denom.abs() <= 1e-9 * leg.proximal {
        return Err(Error::SerialSingular { leg: index + 1 });
    }
    let k = 1.0 / denom;
    let g = uphi * k;
    // Rot(psi)ᵀ u(phi): the derivative along b_j
    let rb = rotate(c, -s, &uphi) * k;
    Ok(LegReading {
        reading: p.y.atan2(p.x) + leg.encoder_offset,
        d_pose: [g.x, g.y, g.dot(&perp(&w))],
        d_geometry: [-g.x, -g.y, rb.x, rb.y, -uphi.dot(&uq) * k, -k, 1.0],
    })
}

/// One free parameter of the gauge-fixed identification.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeParameter {
    /// Its name, `legI.KEY[.x|.y]`.
    pub name: String,
    /// Its leg, from 1.
    pub leg: usize,
    /// Its robot-file key.
    pub key: &'static str,
    /// Its component, for a point.
    pub component: Option<&'static str>,
    /// How it moves θ: (index, coefficient) pairs (two for a point on a fixed direction).
    entries: Vec<(usize, Real)>,
    /// The entry of θ that is reported as its value, and that entry's coefficient.
    reported: (usize, Real),
}

/// The gauge: which parameters are identified and which are kept at their nominal values.
#[derive(Debug, Clone, PartialEq)]
pub struct Gauge {
    /// The identified parameters, in leg order.
    pub free: Vec<FreeParameter>,
    /// The names of the parameters kept at their nominal values.
    pub fixed: Vec<String>,
}

impl Gauge {
    /// The gauge of the module's documentation for `robot`: leg 1's base and platform points,
    /// the directions from them to leg 2's, and leg 1's proximal length kept.
    pub fn of(robot: &Robot) -> Result<Self> {
        let legs = robot.legs();
        let mut free = Vec::new();
        let mut fixed = Vec::new();
        let single = |index: usize| {
            let (key, component) = KEYS[index % PER_LEG];
            FreeParameter {
                name: parameter_name(index),
                leg: index / PER_LEG + 1,
                key,
                component,
                entries: vec![(index, 1.0)],
                reported: (index, 1.0),
            }
        };
        for index in 0..4 {
            fixed.push(parameter_name(index));
        }
        fixed.push(parameter_name(4));
        free.push(single(5));
        free.push(single(6));
        // leg 2's base and platform points, on the lines from leg 1's through them
        for (offset, from, to) in [(0, legs[0].base, legs[1].base), (2, legs[0].platform, legs[1].platform)] {
            let d = to - from;
            let length = d.norm();
            if length <= 1e-9 {
                return Err(Error::Calibration(CalibrationError::Invalid(format!(
                    "legs 1 and 2 have the same {} point, so the gauge (the direction from leg 1's to leg 2's) is not defined",
                    KEYS[offset].0
                ))));
            }
            let d = d / length;
            let (along, across) = if d.x.abs() >= d.y.abs() { (0, 1) } else { (1, 0) };
            let index = PER_LEG + offset;
            let (key, _) = KEYS[offset];
            let component = KEYS[offset + along].1;
            free.push(FreeParameter {
                name: parameter_name(index + along),
                leg: 2,
                key,
                component,
                entries: vec![(index, d.x), (index + 1, d.y)],
                reported: (index + along, d[along]),
            });
            // the other component is fixed where the direction runs along an axis; otherwise it
            // follows the line, and the gauge fixes the direction itself
            fixed.push(if d[across] == 0.0 {
                parameter_name(index + across)
            } else {
                format!("leg2.{key} (on the line from leg1.{key} to its nominal place)")
            });
        }
        for k in 4..PER_LEG {
            free.push(single(PER_LEG + k));
        }
        for index in 2 * PER_LEG..PER_LEG * legs.len() {
            free.push(single(index));
        }
        // leg order in the report: sort the free parameters by their reported index
        free.sort_by_key(|f| f.reported.0);
        Ok(Self { free, fixed })
    }

    /// θ = θ0 + G p.
    fn theta(&self, theta0: &[Real], p: &[Real]) -> Vec<Real> {
        let mut theta = theta0.to_vec();
        for (f, v) in self.free.iter().zip(p) {
            for &(i, c) in &f.entries {
                theta[i] += c * v;
            }
        }
        theta
    }

    /// Per leg, the (free parameter, entry within the leg, coefficient) triples of G.
    fn per_leg(&self, legs: usize) -> Vec<Vec<(usize, usize, Real)>> {
        let mut out = vec![Vec::new(); legs];
        for (k, f) in self.free.iter().enumerate() {
            for &(i, c) in &f.entries {
                if c != 0.0 {
                    out[i / PER_LEG].push((k, i % PER_LEG, c));
                }
            }
        }
        out
    }
}

/// Options of [`identify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Levenberg–Marquardt iterations at most.
    pub max_iterations: usize,
    /// The largest column-scaled condition number accepted: above it a combination of the
    /// parameters is numerically undetermined and the motion is refused.
    pub max_condition: Real,
    /// The largest standard deviation accepted for any combination of parameters \[m or rad\].
    pub max_std: Real,
    /// Above this condition number the report warns that the motion is weakly exciting.
    pub warn_condition: Real,
    /// The largest accepted sqrt(samples) x (a combination's standard deviation per unit of
    /// reading noise): how weakly the motion excites its least determined combination, whatever
    /// the noise. Without it, noise-free readings along a motion that barely turns the platform
    /// would be accepted. The suggested motion has about 300, the paper's Fig. 7 path 7e5.
    pub max_amplification: Real,
    /// The largest residual RMS accepted after the fit \[rad\]: above it the fit has not
    /// explained the readings (5e-4 rad is five counts of a 2^16-count encoder).
    pub max_residual_rms: Real,
    /// Samples whose pose has a J1 condition number above this (near a singularity, where the
    /// drive angles determine the pose poorly) are left out of the fit, with a warning.
    pub max_pose_condition: Real,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            max_condition: 1e6,
            max_std: 1e-3,
            warn_condition: 1e4,
            max_amplification: 1e4,
            max_residual_rms: 5e-4,
            max_pose_condition: 50.0,
        }
    }
}

/// One identified parameter in the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParameterReport {
    /// `legI.KEY[.x|.y]`.
    pub name: String,
    /// The leg, from 1.
    pub leg: usize,
    /// The robot-file key.
    pub key: &'static str,
    /// `x` or `y` for a point.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub component: Option<&'static str>,
    /// The nominal robot's value (SI units).
    pub nominal: Real,
    /// The identified value.
    pub value: Real,
    /// Its standard deviation.
    pub std: Real,
}

/// A combination of parameters and its standard deviation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Weak {
    /// Its standard deviation (SI units: metres and radians mixed as they come).
    pub std: Real,
    /// Unit-norm coefficients by parameter name (those of magnitude 0.1 or more).
    pub combination: BTreeMap<String, Real>,
}

/// The identification's conditioning.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Condition {
    /// The condition number of the column-scaled reduced Jacobian (1 is perfect; the larger, the
    /// more nearly some combination of parameters is invisible in the readings).
    pub number: Real,
    /// The three least well determined combinations, weakest first.
    pub weak: Vec<Weak>,
}

/// The calibration report (docs/calibration.md).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Report {
    /// Samples used.
    pub samples: usize,
    /// Samples left out (near a singularity, see [`Options::max_pose_condition`]).
    pub left_out: usize,
    /// RMS of the redundant residual with the nominal geometry \[rad\] (per redundant equation).
    pub residual_rms_before: Real,
    /// RMS of the redundant residual with the identified geometry \[rad\].
    pub residual_rms_after: Real,
    /// The identified parameters.
    pub parameters: Vec<ParameterReport>,
    /// The parameters kept at their nominal values (the gauge).
    pub fixed: Vec<String>,
    /// The conditioning, and what the motion excited least.
    pub condition: Condition,
    /// What deserves a look, in words.
    pub warnings: Vec<String>,
    /// Levenberg–Marquardt iterations taken.
    pub iterations: usize,
    /// The largest residual of one drive at one sample, when it stands far out of the rest: a
    /// glitch in the log (a jump of one reading), which biases the fit (a warning says so).
    pub outlier: Option<Outlier>,
}

/// One sample's drive whose residual stands far out of the rest (see [`Report::outlier`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Outlier {
    /// The sample's number in the caller's readings (0-based).
    pub sample: usize,
    /// The drive (1-based) where the sample's residual is largest (not always the glitched one:
    /// one redundant equation spreads a glitch over every drive).
    pub drive: usize,
    /// Its residual at the identified geometry and the sample's fitted pose \[rad\].
    pub residual: Real,
    /// The residual over the RMS of the redundant residual \[-\].
    pub ratio: Real,
}

/// A residual this many times the RMS (and above [`OUTLIER_FLOOR`]) is reported as an outlier:
/// Gaussian noise puts the largest of 10^5 residuals near 4.5 RMS.
pub const OUTLIER_RATIO: Real = 20.0;
/// Residuals below this are rounding, not glitches \[rad\].
pub const OUTLIER_FLOOR: Real = 1e-7;

/// A calibrated robot with its report.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The robot with the identified geometry (the nominal dynamics and home pose).
    pub robot: Robot,
    /// The report.
    pub report: Report,
    /// The fitted pose of every sample used.
    pub poses: Vec<Pose>,
    /// The samples used (0-based numbers in the caller's readings): all but those left out near
    /// a singularity.
    pub used: Vec<usize>,
}

/// Per-sample sums: the reduced normal equations.
#[derive(Debug, Clone)]
struct Normal {
    h: Vec<Real>,
    g: Vec<Real>,
    ssr: Real,
    /// Samples whose pose did not settle.
    unsettled: usize,
}

impl Normal {
    fn zeros(p: usize) -> Self {
        Self { h: vec![0.0; p * p], g: vec![0.0; p], ssr: 0.0, unsettled: 0 }
    }

    /// H (p x p) and g as matrices.
    fn matrices(&self) -> (DMatrix<Real>, DVector<Real>) {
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
struct Scratch {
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
fn evaluate(legs: &[Leg], m: &[Real], pose: &Pose, s: &mut Scratch) -> Result<Real> {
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

fn normal3(s: &Scratch) -> (Matrix3<Real>, Vector3<Real>) {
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
const MAX_STEP_XY: Real = 0.2;
/// The longest orientation step \[rad\].
const MAX_STEP_PSI: Real = 0.1;
/// Gauss–Newton steps of one pose at most (with the trust region, 12 platform radii from the start).
const POSE_STEPS: usize = 60;

/// The least-squares pose of one sample for fixed geometry (Gauss–Newton from `pose`, halving a
/// step that leaves the reach). Leaves the residuals and derivatives at the solution in `s`.
fn solve_pose(legs: &[Leg], m: &[Real], pose: &mut Pose, s: &mut Scratch) -> Result<Real> {
    s.unsettled = false;
    let mut ssr = evaluate(legs, m, pose, s)?;
    let max_xy = MAX_STEP_XY * legs.iter().map(|l| l.platform.norm()).fold(0.0, Real::max);
    let mut last = Real::INFINITY;
    let mut gain = Real::INFINITY;
    for _ in 0..POSE_STEPS {
        let (n3, b) = normal3(s);
        let Some(inv) = n3.try_inverse() else {
            return Err(Error::SingularSystem {
                what: "the pose's least-squares matrix",
                consequence: ": the pose is at a parallel singularity",
            });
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
fn accumulate(s: &mut Scratch, map: &[Vec<(usize, usize, Real)>], p: usize, acc: &mut Normal, weight: Real) {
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
const MAX_GEOMETRY_STEP: Real = 0.02;

/// Rounds of the robust fit at most (each with its scale from the residual it starts at).
const ROBUST_ROUNDS: usize = 6;

/// Samples a parallel chunk holds.
const CHUNK: usize = 2048;

/// Solves every pose for the geometry θ (warm from `poses`) and sums the reduced normal
/// equations. A sample that no pose explains fails with its number.
fn normal_equations(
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

fn sample_error(sample: usize, e: &Error) -> Error {
    let message = match e {
        Error::Calibration(CalibrationError::Sample { message, .. }) => message.clone(),
        other => other.to_string(),
    };
    Error::Calibration(CalibrationError::Sample { sample, message })
}

/// The first poses: each sample's least-squares pose for the nominal geometry, from the previous
/// sample's (from the home pose at the first sample and at every index in `starts`, and again
/// from home when the previous pose does not lead to one).
fn initial_poses(robot: &Robot, readings: &[Real], starts: &[usize]) -> Result<Vec<Pose>> {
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
fn lm_step(h: &DMatrix<Real>, g: &DVector<Real>, lambda: Real) -> Option<DVector<Real>> {
    let mut m = h.clone();
    for k in 0..m.nrows() {
        m[(k, k)] += lambda * h[(k, k)].max(Real::MIN_POSITIVE);
    }
    m.cholesky().map(|c| -c.solve(g))
}

/// The combination `v` (by free parameter) as text: `0.71 leg3.base.x - 0.71 leg3.platform.x`.
fn combination_text(gauge: &Gauge, v: &DVector<Real>) -> String {
    let mut terms: Vec<(usize, Real)> =
        v.iter().copied().enumerate().filter(|(_, c)| c.abs() >= 0.1).collect();
    terms.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    terms.truncate(6);
    let mut out = String::new();
    for (i, (k, c)) in terms.iter().enumerate() {
        let sign = if *c < 0.0 { "-" } else { "+" };
        if i == 0 {
            if *c < 0.0 {
                out.push('-');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        out.push_str(&format!("{:.2} {}", c.abs(), gauge.free[*k].name));
    }
    out
}

/// The column scaling D = diag(H)^-1/2, the scaled matrix's eigen decomposition, and its
/// condition number sqrt(λmax / λmin) (that of the scaled reduced Jacobian).
fn scaled_condition(h: &DMatrix<Real>) -> (DVector<Real>, SymmetricEigen<Real, nalgebra::Dyn>, Real) {
    let p = h.nrows();
    let d = DVector::from_iterator(p, (0..p).map(|k| 1.0 / h[(k, k)].max(Real::MIN_POSITIVE).sqrt()));
    let hs = DMatrix::from_fn(p, p, |i, j| h[(i, j)] * d[i] * d[j]);
    let eig = hs.symmetric_eigen();
    let max = eig.eigenvalues.max();
    let min = eig.eigenvalues.min();
    let number = if min > 0.0 { (max / min).sqrt() } else { Real::INFINITY };
    (d, eig, number)
}

const ADVICE: &str =
    "log a motion that covers more of the workspace and turns the platform through a wider range of psi";

/// Refuses an information matrix whose column-scaled condition number exceeds the limit, naming
/// the combination the motion does not see.
fn check_condition(gauge: &Gauge, h: &DMatrix<Real>, options: &Options) -> Result<Real> {
    let (d, eig, number) = scaled_condition(h);
    if !(number <= options.max_condition) {
        let k = eig.eigenvalues.imin();
        let mut v = eig.eigenvectors.column(k).component_mul(&d);
        let norm = v.norm();
        v /= norm;
        return Err(Error::Calibration(CalibrationError::NotIdentifiable {
            combination: combination_text(gauge, &v),
            condition: number,
            limit: options.max_condition,
            advice: ADVICE.to_string(),
        }));
    }
    Ok(number)
}

/// The covariance per unit of reading noise H⁻¹ and its principal axes, the least well
/// determined first.
struct Axes {
    cov: DMatrix<Real>,
    values: Vec<Real>,
    vectors: Vec<DVector<Real>>,
}

impl Axes {
    /// `None` where H is not positive definite.
    fn of(h: &DMatrix<Real>) -> Option<Self> {
        let cov = h.clone().cholesky()?.inverse();
        let eig = cov.clone().symmetric_eigen();
        let mut order: Vec<usize> = (0..h.nrows()).collect();
        order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
        let values = order.iter().map(|&k| eig.eigenvalues[k].max(0.0)).collect();
        let vectors = order.iter().map(|&k| eig.eigenvectors.column(k).into_owned()).collect();
        Some(Self { cov, values, vectors })
    }

    /// The three weakest combinations, their standard deviations for reading noise `sigma`.
    fn weak(&self, gauge: &Gauge, sigma: Real) -> Vec<Weak> {
        self.values
            .iter()
            .zip(&self.vectors)
            .take(3)
            .map(|(value, v)| Weak {
                std: sigma * value.sqrt(),
                combination: v
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.abs() >= 0.1)
                    .map(|(i, c)| (gauge.free[i].name.clone(), *c))
                    .collect(),
            })
            .collect()
    }
}

/// Refuses a motion whose least determined combination has a standard deviation above
/// `max_amplification` / sqrt(samples) per unit of reading noise.
fn check_amplification(gauge: &Gauge, axes: &Axes, samples: usize, options: &Options) -> Result<()> {
    let amplification = axes.values[0].sqrt() * (samples as Real).sqrt();
    if amplification > options.max_amplification {
        return Err(Error::Calibration(CalibrationError::WeaklyExcited {
            combination: combination_text(gauge, &axes.vectors[0]),
            amplification,
            limit: options.max_amplification,
            advice: ADVICE.to_string(),
        }));
    }
    Ok(())
}

/// What a Levenberg–Marquardt run leaves: the free parameters, the poses, the normal equations at
/// them, the iterations and whether it converged.
type Fitted = (DVector<Real>, Vec<Pose>, Normal, usize, bool);

/// Levenberg–Marquardt on the reduced problem from `pvec` (with `poses` and `normal` at it), on
/// the plain or the robust cost.
#[allow(clippy::too_many_arguments)]
fn levenberg_marquardt(
    nominal: &Robot,
    gauge: &Gauge,
    readings: &[Real],
    map: &[Vec<(usize, usize, Real)>],
    options: &Options,
    robust: Option<Real>,
    mut pvec: DVector<Real>,
    mut poses: Vec<Pose>,
    mut normal: Normal,
) -> Fitted {
    let p = gauge.free.len();
    let samples = poses.len();
    let theta0 = geometry(nominal);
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
        let theta = gauge.theta(&theta0, trial.as_slice());
        let mut trial_poses = poses.clone();
        match normal_equations(nominal, &theta, readings, &mut trial_poses, map, p, robust) {
            // the gain ratio: the actual decrease against the linear model's,
            // |r + B δ|^2 = ssr + 2 gᵀδ + δᵀ H δ; a step that does much worse than its model
            // (along a weak valley, where the model's curvature is tiny) is refused
            Ok(next)
                if next.ssr <= normal.ssr
                    && normal.ssr - next.ssr >= 0.25 * -(2.0 * g.dot(&delta) + delta.dot(&(&h * &delta))) =>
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

    (pvec, poses, normal, iterations, converged)
}

/// Identifies the geometry of `nominal` from encoder readings alone.
///
/// `readings` holds N samples of the n drives' readings (row by row, N x n, radians, as the
/// encoders read them: true angle + offset); `starts` lists the samples where a new recording
/// begins (the first sample always does), so that each recording's first pose is found from the
/// home pose. Returns the calibrated robot (the nominal one's name with ` (calibrated)`, its
/// dynamics and home pose), the report and the fitted poses.
pub fn identify(
    nominal: &Robot,
    readings: &[Real],
    starts: &[usize],
    options: &Options,
) -> Result<Identification> {
    let n = nominal.n_legs();
    if n <= 3 {
        return Err(Error::Calibration(CalibrationError::NotRedundant { legs: n }));
    }
    if !readings.len().is_multiple_of(n) {
        return Err(Error::Calibration(CalibrationError::Shape { len: readings.len(), legs: n }));
    }
    if let Some(i) = readings.iter().position(|v| !v.is_finite()) {
        return Err(Error::Calibration(CalibrationError::Sample {
            sample: i / n,
            message: format!("drive {}'s reading is not finite ({})", i % n + 1, readings[i]),
        }));
    }
    let gauge = Gauge::of(nominal)?;
    let p = gauge.free.len();
    let all = readings.len() / n;
    let needed = (10 * p).div_ceil(n - 3);
    let too_few = |samples: usize| {
        Error::Calibration(CalibrationError::TooFewSamples {
            samples,
            equations: samples * (n - 3),
            parameters: p,
            needed,
        })
    };
    if all < needed {
        return Err(too_few(all));
    }
    // the poses of the nominal geometry; samples near a singularity are left out
    let first = initial_poses(nominal, readings, starts)?;
    let mut index = Vec::with_capacity(all);
    let mut kept = Vec::with_capacity(readings.len());
    let mut poses = Vec::with_capacity(all);
    for (i, x) in first.iter().enumerate() {
        if crate::kinematics::condition_number(nominal, x).is_ok_and(|c| c <= options.max_pose_condition) {
            index.push(i);
            kept.extend_from_slice(&readings[i * n..(i + 1) * n]);
            poses.push(*x);
        }
    }
    let left_out = all - index.len();
    let samples = index.len();
    if samples < needed {
        return Err(too_few(samples));
    }
    let readings = &kept[..];
    // a sample's number in an error is its number in the caller's readings
    let renumber = |e: Error| match e {
        Error::Calibration(CalibrationError::Sample { sample, message }) => {
            Error::Calibration(CalibrationError::Sample { sample: index[sample], message })
        }
        other => other,
    };
    let equations = samples * (n - 3);
    let map = gauge.per_leg(n);
    let theta0 = geometry(nominal);
    let normal = normal_equations(nominal, &theta0, readings, &mut poses, &map, p, None).map_err(renumber)?;
    let ssr_before = normal.ssr;
    let (h0, _) = normal.matrices();
    // the motion judged at the nominal geometry, before any step: a poor one is refused as such
    check_condition(&gauge, &h0, options)?;
    if let Some(axes) = Axes::of(&h0) {
        check_amplification(&gauge, &axes, samples, options)?;
    }

    // Plain least squares from the nominal geometry first: it converges from a few millimetres.
    let start = (poses.clone(), normal.clone());
    let plain =
        levenberg_marquardt(nominal, &gauge, readings, &map, options, None, DVector::zeros(p), poses, normal);
    let explained = |nm: &Normal| (nm.ssr / equations as Real).sqrt() <= options.max_residual_rms;
    let (pvec, poses, normal, iterations, converged) = if explained(&plain.2) {
        plain
    } else {
        // Where it stops without explaining the readings, again on Cauchy's robust cost: with the
        // nominal geometry a sample's least-squares pose is off by the readings' inconsistency
        // times J1's condition number, and the samples whose poses are far off pull the first
        // steps into another minimum; the robust cost weighs them down. Rounds of it, the scale
        // re-estimated from where the last one ended while they lower the plain residual
        // markedly, then plain least squares from there (its residuals and covariance are the
        // report's); the better of the two answers stands.
        let (mut poses, mut normal) = start;
        let (mut pvec, mut iterations) = (DVector::zeros(p), plain.3);
        for _ in 0..ROBUST_ROUNDS {
            let c2 = normal.ssr / samples as Real;
            if !(c2 > 0.0) {
                break;
            }
            let theta = gauge.theta(&theta0, pvec.as_slice());
            let Ok(robust) =
                normal_equations(nominal, &theta, readings, &mut poses.clone(), &map, p, Some(c2))
            else {
                break;
            };
            let (p1, poses1, _, it1, _) = levenberg_marquardt(
                nominal,
                &gauge,
                readings,
                &map,
                options,
                Some(c2),
                pvec.clone(),
                poses.clone(),
                robust,
            );
            let mut again = poses1;
            let Ok(plain) = normal_equations(
                nominal,
                &gauge.theta(&theta0, p1.as_slice()),
                readings,
                &mut again,
                &map,
                p,
                None,
            ) else {
                break;
            };
            if !(plain.ssr < 0.5 * normal.ssr) {
                break;
            }
            (pvec, poses, normal) = (p1, again, plain);
            iterations += it1;
        }
        let (pvec, poses, normal, more, converged) =
            levenberg_marquardt(nominal, &gauge, readings, &map, options, None, pvec, poses, normal);
        let robust = (pvec, poses, normal, iterations + more, converged);
        if robust.2.ssr < plain.2.ssr { robust } else { plain }
    };

    let theta = gauge.theta(&theta0, pvec.as_slice());
    let (h, _) = normal.matrices();
    let number = check_condition(&gauge, &h, options)?;
    let axes = Axes::of(&h);
    if let Some(axes) = &axes {
        check_amplification(&gauge, axes, samples, options)?;
    }
    let dof = (equations - p) as Real;
    let sigma2 = normal.ssr / dof;
    let rms_after = (normal.ssr / equations as Real).sqrt();
    if rms_after > options.max_residual_rms {
        return Err(Error::Calibration(CalibrationError::PoorFit {
            rms: rms_after,
            limit: options.max_residual_rms,
            iterations,
        }));
    }
    let axes = axes.ok_or_else(|| {
        Error::Calibration(CalibrationError::Invalid(
            "the reduced normal matrix is not positive definite".into(),
        ))
    })?;
    let cov = &axes.cov * sigma2;
    // the principal axes of the covariance: the least well determined combinations
    let weak = axes.weak(&gauge, sigma2.sqrt());
    if let Some(w) = weak.first()
        && w.std > options.max_std
    {
        return Err(Error::Calibration(CalibrationError::Imprecise {
            combination: combination_text(&gauge, &axes.vectors[0]),
            std: w.std,
            limit: options.max_std,
            advice: ADVICE.to_string(),
        }));
    }
    let parameters: Vec<ParameterReport> = gauge
        .free
        .iter()
        .enumerate()
        .map(|(k, f)| ParameterReport {
            name: f.name.clone(),
            leg: f.leg,
            key: f.key,
            component: f.component,
            nominal: theta0[f.reported.0],
            value: theta[f.reported.0],
            std: f.reported.1.abs() * cov[(k, k)].max(0.0).sqrt(),
        })
        .collect();
    let mut warnings = Vec::new();
    if left_out > 0 {
        warnings.push(format!(
            "{left_out} of {all} samples were left out: near a singularity (J1's condition number above {}), the drive angles determine the pose poorly",
            options.max_pose_condition
        ));
    }
    if number > options.warn_condition {
        warnings.push(format!(
            "the condition number {number:.3e} is above {:.0e}: the motion excites some combinations weakly (see condition.weak)",
            options.warn_condition
        ));
    }
    if normal.unsettled > 0 {
        warnings.push(format!(
            "{} samples' poses did not settle within {POSE_STEPS} Gauss–Newton steps at the identified geometry",
            normal.unsettled
        ));
    }
    if !converged {
        warnings.push(format!("stopped after {iterations} iterations before the residual settled"));
    }
    for q in &parameters {
        if (q.value - q.nominal).abs() > 0.01 {
            warnings.push(format!(
                "{} moved by {:.4} from its nominal value: is the nominal robot the one the readings came from?",
                q.name,
                q.value - q.nominal
            ));
        }
    }
    let robot = with_geometry(nominal, &format!("{} (calibrated)", nominal.name()), &theta)
        .map_err(|e| Error::Calibration(CalibrationError::Invalid(e.to_string())))?;
    let rms = |ssr: Real| (ssr / equations as Real).sqrt();
    // the largest residual of one drive: a glitch stands far out of the rest
    let mut worst: Option<(usize, usize, Real)> = None;
    for (k, x) in poses.iter().enumerate() {
        for (i, leg) in robot.legs().iter().enumerate() {
            // the fit's own model of a reading (eq. 16)
            let Ok(model) = leg_reading(leg, i, x) else { continue };
            let e = wrap_angle(readings[k * n + i] - model.reading).abs();
            if worst.is_none_or(|w| e > w.2) {
                worst = Some((index[k], i + 1, e));
            }
        }
    }
    let rms_after = rms(normal.ssr);
    let outlier = worst
        .filter(|w| w.2 > OUTLIER_FLOOR && w.2 > OUTLIER_RATIO * rms_after)
        .map(|(sample, drive, residual)| Outlier { sample, drive, residual, ratio: residual / rms_after });
    if let Some(o) = &outlier {
        warnings.push(format!(
            "sample {}: its residual {:.3e} rad (largest at q{}) is {:.0} times the RMS: a glitch in the log (a jump of one reading, which the redundant equation sees but cannot pin on a drive) biases the fit; leave that sample out",
            o.sample + 1,
            o.residual,
            o.drive,
            o.ratio
        ));
    }
    Ok(Identification {
        robot,
        report: Report {
            samples,
            left_out,
            residual_rms_before: rms(ssr_before),
            residual_rms_after: rms_after,
            parameters,
            fixed: gauge.fixed.clone(),
            condition: Condition { number, weak },
            warnings,
            iterations,
            outlier,
        },
        poses,
        used: index,
    })
}

/// How well a motion would identify `robot`'s geometry: the condition number of the
/// identification at the nominal geometry over the poses `poses` (what the readings of an
/// ideal robot along them would give), and the standard deviations per unit of reading noise.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Excitation {
    /// The column-scaled condition number (as [`Condition::number`]).
    pub condition: Real,
    /// The largest standard deviation of a parameter combination per radian of reading noise
    /// (multiply by the encoders' noise, e.g. 2.8e-5 rad for 2^16 counts).
    pub worst_std_per_noise: Real,
    /// The weakest combinations, each std per radian of reading noise.
    pub weak: Vec<Weak>,
}

/// The excitation of a motion through `poses` for `robot` (see [`Excitation`]).
pub fn excitation(robot: &Robot, poses: &[Pose]) -> Result<Excitation> {
    let n = robot.n_legs();
    if n <= 3 {
        return Err(Error::Calibration(CalibrationError::NotRedundant { legs: n }));
    }
    let gauge = Gauge::of(robot)?;
    let p = gauge.free.len();
    let map = gauge.per_leg(n);
    let mut readings = vec![0.0; poses.len() * n];
    for (x, m) in poses.iter().zip(readings.chunks_exact_mut(n)) {
        crate::kinematics::inverse_kinematics_into(robot, x, m)?;
        robot.to_readings(m);
    }
    let mut fitted = poses.to_vec();
    let normal = normal_equations(robot, &geometry(robot), &readings, &mut fitted, &map, p, None)?;
    let h = DMatrix::from_row_slice(p, p, &normal.h);
    let (_, _, condition) = scaled_condition(&h);
    let weak = Axes::of(&h).map_or_else(Vec::new, |axes| axes.weak(&gauge, 1.0));
    Ok(Excitation { condition, worst_std_per_noise: weak.first().map_or(Real::INFINITY, |w| w.std), weak })
}

/// The full identification Jacobian d(readings)/d(poses, θ) over `poses`: N n rows; 3N pose
/// columns, then the 7n geometric parameters (`gauge = false`) or the 7n - 7 free ones of
/// [`Gauge::of`] (`gauge = true`). Its null space is what the readings cannot see (dimension 7
/// without the gauge, 0 with it, for an exciting motion).
pub fn identification_jacobian(robot: &Robot, poses: &[Pose], gauge: bool) -> Result<DMatrix<Real>> {
    let n = robot.n_legs();
    let g = Gauge::of(robot)?;
    let cols = if gauge { g.free.len() } else { PER_LEG * n };
    let mut jac = DMatrix::zeros(poses.len() * n, 3 * poses.len() + cols);
    for (i, x) in poses.iter().enumerate() {
        for (j, leg) in robot.legs().iter().enumerate() {
            let lr = leg_reading(leg, j, x)?;
            let row = i * n + j;
            for c in 0..3 {
                jac[(row, 3 * i + c)] = lr.d_pose[c];
            }
            let base = 3 * poses.len();
            if gauge {
                for (k, f) in g.free.iter().enumerate() {
                    for &(t, coeff) in &f.entries {
                        if t / PER_LEG == j {
                            jac[(row, base + k)] += coeff * lr.d_geometry[t % PER_LEG];
                        }
                    }
                }
            } else {
                for t in 0..PER_LEG {
                    jac[(row, base + PER_LEG * j + t)] = lr.d_geometry[t];
                }
            }
        }
    }
    Ok(jac)
}

/// A suggested exciting motion: waypoints to be joined by straight lines (the orientation
/// turning linearly along each), and how well the motion through them identifies the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Suggestion {
    /// The waypoints, the first one the start.
    pub waypoints: Vec<Pose>,
    /// The half-width of the grid of positions \[m\].
    pub reach: Real,
    /// The largest J1 condition number along the lines.
    pub max_pose_condition: Real,
    /// The identification's excitation along the lines, sampled every millimetre or so.
    pub excitation: Excitation,
    /// The poses the excitation was judged on.
    pub poses: Vec<Pose>,
}

/// Poses every `step` metres (and every 10 mrad of turn) along straight lines through `waypoints`.
fn along(waypoints: &[Pose], step: Real) -> Vec<Pose> {
    let mut out = vec![waypoints[0]];
    for w in waypoints.windows(2) {
        let d = w[1] - w[0];
        let k = ((d.xy().norm() / step).max(d.z.abs() / 0.01).ceil() as usize).max(1);
        out.extend((1..=k).map(|i| w[0] + d * (i as Real / k as Real)));
    }
    out
}

/// A motion that excites every identifiable parameter of `robot` within its workspace: a
/// serpentine over a 5 x 5 grid of positions about the home pose, the platform turned at each
/// grid point to 80 % of the orientation range it has there (alternately one way and the other),
/// every pose along the way reachable with J1's condition number at most `max_pose_condition`.
/// Of the grid sizes tried (10 % to 45 % of the mean distance from home to the base joints), the
/// one with the best-conditioned identification is returned. `None` when no grid size keeps the
/// motion within the limit.
pub fn suggest(robot: &Robot, max_pose_condition: Real) -> Result<Option<Suggestion>> {
    let n = robot.n_legs();
    if n <= 3 {
        return Err(Error::Calibration(CalibrationError::NotRedundant { legs: n }));
    }
    let home = robot.home();
    let ok = |x: &Pose| crate::kinematics::condition_number(robot, x).is_ok_and(|c| c <= max_pose_condition);
    let mean = robot.legs().iter().map(|l| (l.base - home.xy()).norm()).sum::<Real>() / n as Real;
    let mut best: Option<Suggestion> = None;
    for fraction in [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45] {
        let reach = fraction * mean;
        let mut waypoints = Vec::new();
        let mut feasible = true;
        'grid: for row in 0..5 {
            for col in 0..5 {
                let col = if row % 2 == 0 { col } else { 4 - col };
                let x = home.x + reach * (col as Real - 2.0) / 2.0;
                let y = home.y + reach * (row as Real - 2.0) / 2.0;
                // the orientation range at this position, from the home orientation outwards
                let mut range = [0.0; 2];
                for (side, sign) in [(0, -1.0), (1, 1.0)] {
                    let mut psi = 0.0;
                    while psi < 1.0 && ok(&Pose::new(x, y, home.z + sign * (psi + 0.02))) {
                        psi += 0.02;
                    }
                    range[side] = sign * psi;
                }
                if !ok(&Pose::new(x, y, home.z)) {
                    feasible = false;
                    break 'grid;
                }
                let k = waypoints.len();
                waypoints.push(Pose::new(x, y, home.z + 0.8 * range[k % 2]));
            }
        }
        if !feasible {
            continue;
        }
        waypoints.insert(0, home);
        waypoints.push(home);
        // the lines between the waypoints must keep the limit too: pull a turn in where not
        for _ in 0..20 {
            let bad: Vec<usize> = waypoints
                .windows(2)
                .enumerate()
                .filter(|(_, w)| !along(w, 0.005).iter().all(ok))
                .map(|(i, _)| i)
                .collect();
            if bad.is_empty() {
                break;
            }
            for i in bad {
                for k in [i, i + 1] {
                    if k > 0 && k + 1 < waypoints.len() {
                        waypoints[k].z = home.z + 0.7 * (waypoints[k].z - home.z);
                    }
                }
            }
        }
        let poses = along(&waypoints, 0.001);
        if !poses.iter().all(ok) {
            continue;
        }
        let Ok(excitation) = excitation(robot, &poses) else { continue };
        let max_pose_condition = poses
            .iter()
            .filter_map(|x| crate::kinematics::condition_number(robot, x).ok())
            .fold(0.0, Real::max);
        if best.as_ref().is_none_or(|b| excitation.condition < b.excitation.condition) {
            best = Some(Suggestion { waypoints, reach, max_pose_condition, excitation, poses });
        }
    }
    Ok(best)
}

/// The similarity that expresses a robot in the gauge of another: where drive angles alone put
/// the frames. A calibration from drive angles identifies the true robot *as seen in the gauge*:
/// the base frame placed by leg 1's base point and the direction to leg 2's, the platform frame
/// by leg 1's platform point and the direction to leg 2's, the scale by leg 1's proximal length,
/// all at the nominal values. [`GaugeFrame::robot`] is the true robot so expressed (what a
/// perfect calibration returns) and [`GaugeFrame::pose`] a true pose so expressed (what the
/// calibrated robot's direct kinematics returns).
///
/// With s = l1_1,nom / l1_1, α the turn from the true direction A_1 -> A_2 to the nominal one and
/// β the same for the platform points: A_j' = s Rot(α) (A_j - A_1) + A_1,nom,
/// b_j' = s Rot(β) (b_j - b_1) + b_1,nom, lengths scaled by s, offsets o_j' = o_j - α, and a
/// pose (E, psi) becomes psi' = psi + α - β, E' = s Rot(α) (E + Rot(psi) b_1 - A_1) + A_1,nom -
/// Rot(psi') b_1,nom. Every reading is unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaugeFrame {
    /// s.
    pub scale: Real,
    /// α \[rad\].
    pub alpha: Real,
    /// β \[rad\].
    pub beta: Real,
    a1: Vector2<Real>,
    b1: Vector2<Real>,
    a1_nominal: Vector2<Real>,
    b1_nominal: Vector2<Real>,
}

fn angle(v: &Vector2<Real>) -> Real {
    v.y.atan2(v.x)
}

impl GaugeFrame {
    /// The frame that puts `truth` in `nominal`'s gauge.
    #[must_use]
    pub fn of(nominal: &Robot, truth: &Robot) -> Self {
        let (n, t) = (nominal.legs(), truth.legs());
        Self {
            scale: n[0].proximal / t[0].proximal,
            alpha: wrap_angle(angle(&(n[1].base - n[0].base)) - angle(&(t[1].base - t[0].base))),
            beta: wrap_angle(
                angle(&(n[1].platform - n[0].platform)) - angle(&(t[1].platform - t[0].platform)),
            ),
            a1: t[0].base,
            b1: t[0].platform,
            a1_nominal: n[0].base,
            b1_nominal: n[0].platform,
        }
    }

    /// A pose of the true robot, expressed in the gauge.
    #[must_use]
    pub fn pose(&self, pose: &Pose) -> Pose {
        let (sa, ca) = self.alpha.sin_cos();
        let (s, c) = pose.z.sin_cos();
        let psi = pose.z + self.alpha - self.beta;
        let (s2, c2) = psi.sin_cos();
        let c1 = pose.xy() + rotate(c, s, &self.b1) - self.a1;
        let e = rotate(ca, sa, &c1) * self.scale + self.a1_nominal - rotate(c2, s2, &self.b1_nominal);
        Pose::new(e.x, e.y, psi)
    }

    /// The true robot expressed in the gauge (its name and dynamics kept).
    pub fn robot(&self, truth: &Robot) -> Result<Robot> {
        let (sa, ca) = self.alpha.sin_cos();
        let (sb, cb) = self.beta.sin_cos();
        let legs = truth
            .legs()
            .iter()
            .map(|l| {
                let mut l = *l;
                l.base = rotate(ca, sa, &(l.base - self.a1)) * self.scale + self.a1_nominal;
                l.platform = rotate(cb, sb, &(l.platform - self.b1)) * self.scale + self.b1_nominal;
                l.proximal *= self.scale;
                l.distal *= self.scale;
                l.encoder_offset -= self.alpha;
                l
            })
            .collect();
        Robot::new(truth.name(), truth.gravity(), legs, *truth.platform(), self.pose(&truth.home()))
    }
}
