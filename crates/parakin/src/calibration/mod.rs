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

mod fit;
mod gauge;
mod identify;
mod motion;
mod parameters;
mod refusals;

pub use gauge::{FreeParameter, Gauge, GaugeFrame};
pub use identify::identify;
pub use motion::{excitation, identification_jacobian, suggest};
pub use parameters::{LegReading, geometry, leg_reading, parameter_name, with_geometry};

/// Geometric parameters per leg: base x, y; platform x, y; proximal; distal; encoder offset.
pub const PER_LEG: usize = 7;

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
