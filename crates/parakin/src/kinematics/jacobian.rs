//! The Jacobian J1 of q1' = J1 x' (eq. 23) and its time derivative.
//!
//! Differentiating |C_i - B_i|^2 = l2_i^2 in time gives, with u_i = C_i - B_i, p_i = B_i - A_i and
//! w_i = Rot(psi) b_i,
//! u_i . (E' + omega perp(w_i)) = q_i' u_i . perp(p_i), so row i of J1 is
//! `[u_x, u_y, w_i x u_i] / (p_i x u_i)`.
//! The denominator p_i x u_i = l1 l2 sin(phi_i - q_i) vanishes at the leg's serial singularity.

use crate::error::{InputError, KinematicsError};
#[allow(unused_imports)]
use crate::prelude::*;
use nalgebra::DMatrix;

use super::ik::{LegIk, leg_ik};
use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vector2, Vector3, cross, perp};
use crate::model::{Leg, Robot};

/// Below this |sin(phi_i - q_i)| a leg is taken as exactly serial-singular (J1 undefined) \[-\].
pub(crate) const SERIAL_EPS: Real = 1e-12;

/// Numerator `n_i = [u_x, u_y, w_i x u_i]` and denominator `p_i x u_i` of row i of J1 (eq. 23).
#[inline]
pub(crate) fn row_parts(leg: &Leg, ik: &LegIk) -> (Vector3<Real>, Real) {
    row_parts_at(leg, &ik.w, &ik.c, &ik.b)
}

/// [`row_parts`] from the leg's points: `w` = R(psi) b_i, `c` the platform joint, `b` the elbow
/// (what [`Leg::elbow_point`] gives: no angle is needed).
pub(crate) fn row_parts_at(
    leg: &Leg,
    w: &Vector2<Real>,
    c: &Vector2<Real>,
    b: &Vector2<Real>,
) -> (Vector3<Real>, Real) {
    let u = c - b;
    let p = b - leg.base;
    (Vector3::new(u.x, u.y, cross(w, &u)), cross(&p, &u))
}

/// Row i of J1 (eq. 23): dq_i = row . (vx, vy, omega).
pub fn jacobian_row(leg: &Leg, index: usize, ik: &LegIk) -> Result<Vector3<Real>> {
    let (n, den) = row_parts(leg, ik);
    if den.abs() <= SERIAL_EPS * leg.proximal * leg.distal {
        return Err(Error::Kinematics(KinematicsError::SerialSingular { leg: index + 1 }));
    }
    Ok(n / den)
}

/// The Jacobian J1 (n x 3) of eq. (23), q1' = J1 x', at `pose`.
///
/// ```
/// # use parakin::{Robot, Pose, kinematics::{jacobian, inverse_kinematics}};
/// let robot = Robot::builtin("paper").unwrap();
/// let x = Pose::new(0.52, 0.47, 0.1);
/// let v = Pose::new(0.03, -0.02, 0.5);
/// let h = 1e-6;
/// let qp = inverse_kinematics(&robot, &(x + v * h)).unwrap().q1();
/// let qm = inverse_kinematics(&robot, &(x - v * h)).unwrap().q1();
/// let dq = jacobian(&robot, &x).unwrap() * nalgebra::Vector3::from(v);
/// for i in 0..4 {
///     assert!((dq[i] - (qp[i] - qm[i]) / (2.0 * h)).abs() < 1e-7);
/// }
/// ```
pub fn jacobian(robot: &Robot, pose: &Pose) -> Result<DMatrix<Real>> {
    let mut j = DMatrix::zeros(robot.n_legs(), 3);
    for (i, leg) in robot.legs().iter().enumerate() {
        let ik = leg_ik(robot, i, pose)?;
        j.row_mut(i).copy_from(&jacobian_row(leg, i, &ik)?.transpose());
    }
    Ok(j)
}

/// The rows of J1 (eq. 23) at `pose` written into `rows` (length n); allocates nothing.
pub fn jacobian_into(robot: &Robot, pose: &Pose, rows: &mut [Vector3<Real>]) -> Result<()> {
    if rows.len() != robot.n_legs() {
        return Err(Error::Input(InputError::Dimension {
            what: "rows",
            got: rows.len(),
            legs: robot.n_legs(),
        }));
    }
    if !pose.iter().all(|v| v.is_finite()) {
        return Err(Error::Input(InputError::NonFiniteInput { what: "pose" }));
    }
    let (s, c) = pose.z.sin_cos();
    let e = pose.xy();
    for (i, (leg, row)) in robot.legs().iter().zip(rows.iter_mut()).enumerate() {
        let (w, cj, b) = leg.elbow_point(i, &e, c, s)?;
        let ik = LegIk { w, c: cj, b, q: 0.0, phi: 0.0 };
        *row = jacobian_row(leg, i, &ik)?;
    }
    Ok(())
}

/// Drive velocity q_i' and row derivative (d/dt row i of J1) of one leg at pose velocity `vel`.
pub fn leg_rate(leg: &Leg, index: usize, ik: &LegIk, vel: &Pose) -> Result<(Real, Vector3<Real>)> {
    let (n, den) = row_parts(leg, ik);
    if den.abs() <= SERIAL_EPS * leg.proximal * leg.distal {
        return Err(Error::Kinematics(KinematicsError::SerialSingular { leg: index + 1 }));
    }
    let row = n / den;
    let qd = row.dot(vel);
    let u = ik.c - ik.b;
    let p = ik.b - leg.base;
    let omega = vel.z;
    let w_dot = perp(&ik.w) * omega;
    let p_dot = perp(&p) * qd;
    // u' = C' - B' = E' + omega perp(w) - q' perp(p)
    let u_dot = vel.xy() + w_dot - p_dot;
    let n_dot = Vector3::new(u_dot.x, u_dot.y, cross(&w_dot, &u) + cross(&ik.w, &u_dot));
    let den_dot = cross(&p_dot, &u) + cross(&p, &u_dot);
    Ok((qd, n_dot / den - n * (den_dot / (den * den))))
}

/// The time derivative J1' (n x 3) at `pose` moving with velocity `vel`, so that
/// q1'' = J1 x'' + J1' x' (from eq. 23).
pub fn jacobian_dot(robot: &Robot, pose: &Pose, vel: &Pose) -> Result<DMatrix<Real>> {
    if !vel.iter().all(|v| v.is_finite()) {
        return Err(Error::Input(InputError::NonFiniteInput { what: "velocity" }));
    }
    let mut j = DMatrix::zeros(robot.n_legs(), 3);
    for (i, leg) in robot.legs().iter().enumerate() {
        let ik = leg_ik(robot, i, pose)?;
        let (_, row_dot) = leg_rate(leg, i, &ik, vel)?;
        j.row_mut(i).copy_from(&row_dot.transpose());
    }
    Ok(j)
}
