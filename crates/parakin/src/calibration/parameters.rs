//! The parameter vector θ (per leg: base, platform, lengths, encoder offset) and the drive
//! readings a leg gives at a pose.

use crate::error::{InputError, KinematicsError};
#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

/// The parameters' keys in a leg's block of θ, with their components.
pub(super) const KEYS: [(&str, Option<&str>); PER_LEG] = [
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
pub(super) fn set_geometry(legs: &mut [Leg], theta: &[Real]) {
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
        return Err(Error::Input(InputError::Dimension {
            what: "θ",
            got: theta.len(),
            legs: nominal.n_legs(),
        }));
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
pub(super) fn reading_at(leg: &Leg, index: usize, e: &Vector2<Real>, c: Real, s: Real) -> Result<LegReading> {
    let (w, cj, b) = leg.elbow_point(index, e, c, s)?;
    let p = b - leg.base;
    let u = cj - b;
    let uq = p / leg.proximal;
    let uphi = u / leg.distal;
    // l1 sin(phi - q): zero where the arms align
    let denom = leg.proximal * cross(&uq, &uphi);
    if denom.abs() <= 1e-9 * leg.proximal {
        return Err(Error::Kinematics(KinematicsError::SerialSingular { leg: index + 1 }));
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
