//! The loop-closure equations f(Z, q1) = 0 (eq. 16) with Z = [x; q2] = [x, y, psi, phi_1..phi_n],
//! and their Jacobians Phi_Z = df/dZ (eq. 18), Phi_q1 = df/dq1 (eq. 20) and time derivatives (eq. 21).
//!
//! For leg i the two equations are
//! `f_i = E + Rot(psi) b_i - A_i - l1_i (cos q_i, sin q_i) - l2_i (cos phi_i, sin phi_i) = 0`,
//! rows 2i (x) and 2i+1 (y). So Phi_Z has, in rows 2i..2i+1, the identity in columns x, y,
//! perp(w_i) in column psi, and `l2 (sin phi_i, -cos phi_i)` in column 3+i; Phi_q1 has
//! `l1 (sin q_i, -cos q_i)` in column i.

use crate::error::InputError;
#[allow(unused_imports)]
use crate::prelude::*;
use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::math::{Real, Vector2, perp, rotate};
use crate::model::Robot;

fn check(robot: &Robot, z: &[Real], what: &'static str, len: usize) -> Result<()> {
    if z.len() != len {
        return Err(Error::Input(InputError::Dimension { what, got: z.len(), legs: robot.n_legs() }));
    }
    if !z.iter().all(|v| v.is_finite()) {
        return Err(Error::Input(InputError::NonFiniteInput { what }));
    }
    Ok(())
}

fn unit(a: Real) -> Vector2<Real> {
    let (s, c) = a.sin_cos();
    Vector2::new(c, s)
}

/// The residual f(Z, q1) of eq. (16), 2n values \[m\].
pub fn loop_closure(robot: &Robot, z: &[Real], q1: &[Real]) -> Result<DVector<Real>> {
    let n = robot.n_legs();
    check(robot, z, "Z", 3 + n)?;
    check(robot, q1, "q1", n)?;
    let (s, c) = z[2].sin_cos();
    let e = Vector2::new(z[0], z[1]);
    let mut f = DVector::zeros(2 * n);
    for (i, leg) in robot.legs().iter().enumerate() {
        let r = e + rotate(c, s, &leg.platform)
            - leg.base
            - unit(q1[i]) * leg.proximal
            - unit(z[3 + i]) * leg.distal;
        f[2 * i] = r.x;
        f[2 * i + 1] = r.y;
    }
    Ok(f)
}

/// Phi_Z = df/dZ (2n x (3+n)), the matrix of eqs. (17), (18), (20) and (21).
pub fn phi_z(robot: &Robot, z: &[Real]) -> Result<DMatrix<Real>> {
    let n = robot.n_legs();
    check(robot, z, "Z", 3 + n)?;
    let (s, c) = z[2].sin_cos();
    let mut m = DMatrix::zeros(2 * n, 3 + n);
    for (i, leg) in robot.legs().iter().enumerate() {
        let pw = perp(&rotate(c, s, &leg.platform));
        let (sp, cp) = z[3 + i].sin_cos();
        m[(2 * i, 0)] = 1.0;
        m[(2 * i + 1, 1)] = 1.0;
        m[(2 * i, 2)] = pw.x;
        m[(2 * i + 1, 2)] = pw.y;
        m[(2 * i, 3 + i)] = leg.distal * sp;
        m[(2 * i + 1, 3 + i)] = -leg.distal * cp;
    }
    Ok(m)
}

/// Phi_q1 = df/dq1 (2n x n) of eqs. (20) and (21).
pub fn phi_q1(robot: &Robot, q1: &[Real]) -> Result<DMatrix<Real>> {
    let n = robot.n_legs();
    check(robot, q1, "q1", n)?;
    let mut m = DMatrix::zeros(2 * n, n);
    for (i, leg) in robot.legs().iter().enumerate() {
        let (s, c) = q1[i].sin_cos();
        m[(2 * i, i)] = leg.proximal * s;
        m[(2 * i + 1, i)] = -leg.proximal * c;
    }
    Ok(m)
}

/// The time derivative of Phi_Z along Z' (eq. 21): column psi becomes -omega w_i, column 3+i
/// becomes l2 (cos phi_i, sin phi_i) phi_i'.
pub fn phi_z_dot(robot: &Robot, z: &[Real], z_dot: &[Real]) -> Result<DMatrix<Real>> {
    let n = robot.n_legs();
    check(robot, z, "Z", 3 + n)?;
    check(robot, z_dot, "Z'", 3 + n)?;
    let (s, c) = z[2].sin_cos();
    let mut m = DMatrix::zeros(2 * n, 3 + n);
    for (i, leg) in robot.legs().iter().enumerate() {
        let w = rotate(c, s, &leg.platform);
        let (sp, cp) = z[3 + i].sin_cos();
        m[(2 * i, 2)] = -z_dot[2] * w.x;
        m[(2 * i + 1, 2)] = -z_dot[2] * w.y;
        m[(2 * i, 3 + i)] = leg.distal * cp * z_dot[3 + i];
        m[(2 * i + 1, 3 + i)] = leg.distal * sp * z_dot[3 + i];
    }
    Ok(m)
}

/// The time derivative of Phi_q1 along q1' (eq. 21): column i becomes l1 (cos q_i, sin q_i) q_i'.
pub fn phi_q1_dot(robot: &Robot, q1: &[Real], q1_dot: &[Real]) -> Result<DMatrix<Real>> {
    let n = robot.n_legs();
    check(robot, q1, "q1", n)?;
    check(robot, q1_dot, "q1'", n)?;
    let mut m = DMatrix::zeros(2 * n, n);
    for (i, leg) in robot.legs().iter().enumerate() {
        let (s, c) = q1[i].sin_cos();
        m[(2 * i, i)] = leg.proximal * c * q1_dot[i];
        m[(2 * i + 1, i)] = leg.proximal * s * q1_dot[i];
    }
    Ok(m)
}
