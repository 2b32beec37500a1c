//! The validated robot.

use crate::error::{Error, Result};
use crate::error::{KinematicsError, ModelError};
use crate::math::{Pose, Real, Vector2, perp, rotate};
#[allow(unused_imports)]
use crate::prelude::*;

/// Dynamics parameters of one leg (docs/formats.md#robot-file). Defaults are the `paper` robot's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegDynamics {
    /// Mass of the driven (proximal) arm \[kg\].
    pub proximal_mass: Real,
    /// Distance of the proximal arm's centre of mass from A_i \[m\].
    pub proximal_com: Real,
    /// Inertia of the proximal arm about its centre of mass \[kg m^2\].
    pub proximal_inertia: Real,
    /// Mass of the distal arm \[kg\].
    pub distal_mass: Real,
    /// Distance of the distal arm's centre of mass from B_i \[m\].
    pub distal_com: Real,
    /// Inertia of the distal arm about its centre of mass \[kg m^2\].
    pub distal_inertia: Real,
    /// Drive rotor inertia reflected to the drive axis \[kg m^2\].
    pub rotor_inertia: Real,
    /// Viscous friction at the drive \[N m s/rad\].
    pub friction: Real,
    /// Torque limit of the drive \[N m\].
    pub torque_limit: Real,
    /// Backlash between the motor and the arm \[rad\]: a dead zone the motor crosses before its
    /// torque reaches the arm again, where the torque changes sign (in the simulated plant; the
    /// model's kinematics and dynamics ignore it). 0 = none.
    pub backlash: Real,
}

impl Default for LegDynamics {
    fn default() -> Self {
        Self {
            proximal_mass: 1.0,
            proximal_com: 0.225,
            proximal_inertia: 0.016875,
            distal_mass: 0.6,
            distal_com: 0.225,
            distal_inertia: 0.010125,
            rotor_inertia: 0.002,
            friction: 0.02,
            torque_limit: 15.0,
            backlash: 0.0,
        }
    }
}

/// Dynamics parameters of the platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformDynamics {
    /// Platform mass \[kg\].
    pub mass: Real,
    /// Platform inertia about its centre of mass \[kg m^2\].
    pub inertia: Real,
    /// Centre of mass in platform coordinates \[m\].
    pub com: Vector2<Real>,
}

impl Default for PlatformDynamics {
    fn default() -> Self {
        Self { mass: 2.0, inertia: 0.02, com: Vector2::zeros() }
    }
}

/// A leg's working mode e_i (the branch of its inverse kinematics, eq. 22): on which side of the
/// directed line A_i -> C_i the elbow B_i lies. In the robot file: `elbow = 1` or `elbow = -1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Elbow {
    /// e_i = +1: B_i left of A_i -> C_i.
    Left,
    /// e_i = -1: B_i right of A_i -> C_i.
    Right,
}

impl Elbow {
    /// e_i as the number of eq. (22): +1 or -1.
    #[must_use]
    pub const fn sign(self) -> Real {
        match self {
            Elbow::Left => 1.0,
            Elbow::Right => -1.0,
        }
    }

    /// The robot file's integer: +1 or -1.
    #[must_use]
    pub const fn to_int(self) -> i64 {
        match self {
            Elbow::Left => 1,
            Elbow::Right => -1,
        }
    }

    /// From the robot file's integer; `None` unless it is +1 or -1.
    #[must_use]
    pub const fn from_int(value: i64) -> Option<Self> {
        match value {
            1 => Some(Elbow::Left),
            -1 => Some(Elbow::Right),
            _ => None,
        }
    }
}

/// One RRR leg (docs/formats.md#conventions): base joint A_i, proximal arm l1, elbow B_i, distal arm l2, platform joint C_i.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// Base joint A_i in the base frame \[m\]; the drive axis.
    pub base: Vector2<Real>,
    /// Platform joint b_i in platform coordinates \[m\]: C_i = E + Rot(psi) b_i.
    pub platform: Vector2<Real>,
    /// Proximal (driven) arm length l1 \[m\].
    pub proximal: Real,
    /// Distal arm length l2 \[m\].
    pub distal: Real,
    /// Working mode e_i: [`Elbow::Left`] (+1) puts B_i left of the directed line A_i -> C_i,
    /// [`Elbow::Right`] (-1) right.
    pub elbow: Elbow,
    /// The drive's encoder zero offset \[rad\]: the encoder reads q_i + offset. Zero unless the
    /// robot file says `encoder_offset` (a calibration identifies it). The kinematics work in true
    /// angles; [`Robot::to_readings`] and [`Robot::from_readings`] convert at the file boundary.
    pub encoder_offset: Real,
    /// Dynamics parameters.
    pub dynamics: LegDynamics,
}

/// Relative tolerance within which a distance at the edge of the reach is taken as on it \[-\].
pub(crate) const REACH_TOL: Real = 1e-12;

impl Leg {
    /// The elbow B_i and platform joint C_i of leg `index` (0-based) at the pose with position `e` and
    /// orientation cosine/sine `(cos_psi, sin_psi)`, without any trigonometric call: B_i is the
    /// intersection of the circles |B - A_i| = l1 and |B - C_i| = l2 chosen by the elbow sign (docs/formats.md#conventions).
    ///
    /// Returns `(w_i, C_i, B_i)`.
    #[inline]
    pub fn elbow_point(
        &self,
        index: usize,
        e: &Vector2<Real>,
        cos_psi: Real,
        sin_psi: Real,
    ) -> Result<(Vector2<Real>, Vector2<Real>, Vector2<Real>)> {
        let w = rotate(cos_psi, sin_psi, &self.platform);
        let c = e + w;
        let d = c - self.base;
        let r2 = d.norm_squared();
        let r = r2.sqrt();
        let (l1, l2) = (self.proximal, self.distal);
        let max_reach = l1 + l2;
        let min_reach = (l1 - l2).abs();
        let tol = REACH_TOL * max_reach;
        if !(r <= max_reach + tol && r >= min_reach - tol && r > tol) {
            let (side, shortfall) = if r > max_reach || r.is_nan() {
                ("beyond", r - max_reach)
            } else {
                ("short of", min_reach - r)
            };
            return Err(Error::Kinematics(KinematicsError::Unreachable {
                leg: index + 1,
                distance: r,
                shortfall,
                side,
                min_reach,
                max_reach,
            }));
        }
        // Law of cosines: B = A + (a d + e h perp(d)) / r, with a the projection of A->B on A->C.
        let a = (r2 + l1 * l1 - l2 * l2) / (2.0 * r);
        let h = (l1 * l1 - a * a).max(0.0).sqrt();
        let b = self.base + (d * a + perp(&d) * (self.elbow.sign() * h)) / r;
        Ok((w, c, b))
    }
}

/// A validated, immutable planar n-RRR parallel robot (n >= 3).
///
/// Built with [`Robot::new`] (which validates), [`Robot::builtin`] or from a robot file. Every
/// algorithm takes it by shared reference; scratch space lives in the algorithms' own workspaces.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    name: String,
    gravity: Vector2<Real>,
    legs: Vec<Leg>,
    platform: PlatformDynamics,
    home: Pose,
    characteristic_length: Real,
}

fn check_positive(leg: usize, name: &'static str, value: Real) -> Result<()> {
    let leg = (leg > 0).then_some(leg);
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Model(ModelError::NonPositive { leg, name, value }))
    }
}

fn check_non_negative(leg: usize, name: &'static str, value: Real) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::Model(ModelError::NotFinite {
            what: where_(leg, name),
            extra: ", and non-negative",
            value,
        }))
    }
}

fn check_finite(leg: usize, name: &'static str, value: Real) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::Model(ModelError::NotFinite { what: where_(leg, name), extra: "", value }))
    }
}

fn where_(leg: usize, name: &str) -> String {
    if leg == 0 { name.to_string() } else { format!("leg {leg}: {name}") }
}

/// Two of a robot file's points closer than this are one point \[m\] (a micrometre is far below
/// any robot's dimensions and far above rounding): coincident bases, a platform of zero radius.
const SAME_POINT: Real = 1e-9;

impl Robot {
    /// Validates and builds a robot. Legs are numbered from 1 in error messages.
    ///
    /// Rejects fewer than 3 legs, non-finite or non-positive lengths and masses, negative inertias,
    /// friction or torque limits, elbows other than ±1, coincident base joints, a platform whose
    /// joints all coincide with E (its orientation would not be determined), and a home pose where
    /// the robot does not assemble.
    pub fn new(
        name: impl Into<String>,
        gravity: Vector2<Real>,
        legs: Vec<Leg>,
        platform: PlatformDynamics,
        home: Pose,
    ) -> Result<Self> {
        if legs.len() < 3 {
            return Err(Error::Model(ModelError::TooFewLegs { legs: legs.len() }));
        }
        check_finite(0, "gravity x", gravity.x)?;
        check_finite(0, "gravity y", gravity.y)?;
        for (i, leg) in legs.iter().enumerate() {
            let n = i + 1;
            check_finite(n, "base x", leg.base.x)?;
            check_finite(n, "base y", leg.base.y)?;
            check_finite(n, "platform x", leg.platform.x)?;
            check_finite(n, "platform y", leg.platform.y)?;
            check_finite(n, "encoder_offset", leg.encoder_offset)?;
            check_positive(n, "proximal", leg.proximal)?;
            check_positive(n, "distal", leg.distal)?;
            let d = &leg.dynamics;
            check_positive(n, "proximal_mass", d.proximal_mass)?;
            check_positive(n, "distal_mass", d.distal_mass)?;
            check_finite(n, "proximal_com", d.proximal_com)?;
            check_finite(n, "distal_com", d.distal_com)?;
            check_non_negative(n, "proximal_inertia", d.proximal_inertia)?;
            check_non_negative(n, "distal_inertia", d.distal_inertia)?;
            check_non_negative(n, "rotor_inertia", d.rotor_inertia)?;
            check_non_negative(n, "friction", d.friction)?;
            check_non_negative(n, "backlash", d.backlash)?;
            check_positive(n, "torque_limit", d.torque_limit)?;
        }
        for i in 0..legs.len() {
            for j in i + 1..legs.len() {
                if (legs[i].base - legs[j].base).norm() <= SAME_POINT {
                    return Err(Error::Model(ModelError::CoincidentBases {
                        first: i + 1,
                        second: j + 1,
                        x: legs[i].base.x,
                        y: legs[i].base.y,
                    }));
                }
            }
        }
        check_positive(0, "platform mass", platform.mass)?;
        check_non_negative(0, "platform inertia", platform.inertia)?;
        check_finite(0, "platform com x", platform.com.x)?;
        check_finite(0, "platform com y", platform.com.y)?;
        for (k, v) in home.iter().enumerate() {
            check_finite(0, ["home x", "home y", "home psi"][k], *v)?;
        }
        // The characteristic length that makes J1's rotation column commensurable with its
        // translation columns: the platform radius, max |b_i| (see `kinematics::singularity`).
        let characteristic_length = legs.iter().map(|l| l.platform.norm()).fold(0.0, Real::max);
        if characteristic_length <= SAME_POINT {
            return Err(Error::Model(ModelError::DegeneratePlatform));
        }
        let robot = Self { name: name.into(), gravity, legs, platform, home, characteristic_length };
        let (s, c) = home.z.sin_cos();
        for (i, leg) in robot.legs.iter().enumerate() {
            if let Err(e) = leg.elbow_point(i, &home.xy(), c, s) {
                return Err(Error::Model(ModelError::HomeDoesNotAssemble {
                    x: home.x,
                    y: home.y,
                    psi: home.z,
                    source: Box::new(e),
                }));
            }
        }
        Ok(robot)
    }

    /// The robot's name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// In-plane gravity \[m/s^2\].
    #[must_use]
    pub fn gravity(&self) -> Vector2<Real> {
        self.gravity
    }

    /// The legs, in order.
    #[must_use]
    pub fn legs(&self) -> &[Leg] {
        &self.legs
    }

    /// Number of legs n (= number of drives).
    #[must_use]
    pub fn n_legs(&self) -> usize {
        self.legs.len()
    }

    /// Platform dynamics parameters.
    #[must_use]
    pub fn platform(&self) -> &PlatformDynamics {
        &self.platform
    }

    /// The home pose: a pose where the robot assembles.
    #[must_use]
    pub fn home(&self) -> Pose {
        self.home
    }

    /// The platform radius max |b_i| \[m\], used to scale rotations into lengths.
    #[must_use]
    pub fn characteristic_length(&self) -> Real {
        self.characteristic_length
    }

    /// Whether any drive has a non-zero encoder offset.
    #[must_use]
    pub fn has_encoder_offsets(&self) -> bool {
        self.legs.iter().any(|l| l.encoder_offset != 0.0)
    }

    /// True drive angles q_i into encoder readings q_i + offset_i, in place (`q.len()` = n).
    pub fn to_readings(&self, q: &mut [Real]) {
        for (v, l) in q.iter_mut().zip(&self.legs) {
            *v += l.encoder_offset;
        }
    }

    /// Encoder readings into true drive angles q_i = reading - offset_i, in place.
    pub fn from_readings(&self, q: &mut [Real]) {
        for (v, l) in q.iter_mut().zip(&self.legs) {
            *v -= l.encoder_offset;
        }
    }

    /// Whether the robot is redundantly actuated (n > 3).
    #[must_use]
    pub fn is_redundant(&self) -> bool {
        self.legs.len() > 3
    }
}
