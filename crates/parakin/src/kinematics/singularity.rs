//! Singularity measures at a pose.
//!
//! What they mean for a user:
//! - [`Conditioning::condition_number`]: sigma_max / sigma_min of J1 with its rotation column divided
//!   by the platform radius L = max |b_i| (so that a rotation rate omega counts as the speed L omega
//!   of the platform joints). 1 is ideal; it grows without bound towards a parallel (type II)
//!   singularity, where the platform gains a motion that the drives no longer see or resist, and it
//!   is infinite at a serial singularity. It is the worst-case amplification of a relative drive
//!   error into a relative pose error. Values above a few hundred mean poorly determined poses.
//! - [`Conditioning::sigma_min`]: the smallest singular value of the scaled J1 \[rad/m\]: a platform
//!   motion of 1 mm (or L x 1 mrad) moves the drives by at least sigma_min mrad. Its inverse bounds
//!   how far the platform can move for one radian of drive error.
//! - [`Conditioning::leg_sine`]: per leg |sin(phi_i - q_i)|, the sine of the angle between its two
//!   arms: 0 when they are aligned (stretched or folded, the serial singularity of that leg: the
//!   drive then loses control of the elbow's motion along the arm), 1 at right angles.

#[allow(unused_imports)]
use crate::prelude::*;
use nalgebra::Matrix3;

use super::jacobian::row_parts_at;
use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vector2};
use crate::model::Robot;

/// Singularity measures at one pose (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Conditioning {
    /// Condition number of J1 with the rotation column scaled by the platform radius \[-\];
    /// `f64::INFINITY` at a singularity.
    pub condition_number: Real,
    /// Smallest singular value of the scaled J1 \[rad/m\].
    pub sigma_min: Real,
    /// Largest singular value of the scaled J1 \[rad/m\] (infinite at a serial singularity).
    pub sigma_max: Real,
    /// Per leg, |sin| of the angle between the proximal and distal arms \[-\].
    pub leg_sine: Vec<Real>,
}

/// The singularity measures at `pose`. An unreachable pose is an error.
pub fn conditioning(robot: &Robot, pose: &Pose) -> Result<Conditioning> {
    let mut leg_sine = Vec::with_capacity(robot.n_legs());
    let (condition_number, sigma_min, sigma_max) = measures(robot, pose, |s| leg_sine.push(s))?;
    Ok(Conditioning { condition_number, sigma_min, sigma_max, leg_sine })
}

/// [`Conditioning::condition_number`] alone, allocating nothing (a per-sample column of a log).
pub fn condition_number(robot: &Robot, pose: &Pose) -> Result<Real> {
    Ok(measures(robot, pose, |_| {})?.0)
}

/// Whether the condition number at `pose` is at most `max` (a workspace map's test, 72 times a
/// grid point), deciding from bounds on the eigenvalues of A = J^T J where they settle it and
/// from the eigenvalues otherwise, so the answer is [`condition_number`]'s. With tr = trace(A)
/// and det = det(A): lambda_max <= tr and lambda_min >= det / (lambda_1 lambda_2) >= 4 det / tr^2
/// give cond^2 <= tr^3 / (4 det); lambda_max >= tr / 3 and lambda_min <= det^(1/3) give
/// cond^2 >= tr / (3 det^(1/3)). A relative margin of 1e-9 keeps the rounding of tr and det (and
/// of the eigenvalues) off the decision.
pub fn condition_at_most(robot: &Robot, pose: &Pose, max: Real) -> Result<bool> {
    Ok(normal_at_most(normal_matrix(robot, pose, |_| {})?, max))
}

/// [`condition_at_most`] at the position `e` and the orientation of cosine `c` and sine `s`
/// (a caller that tries many positions at the same orientations computes each sine once).
pub(crate) fn condition_at_most_at(
    robot: &Robot,
    e: &Vector2<Real>,
    c: Real,
    s: Real,
    max: Real,
) -> Result<bool> {
    Ok(normal_at_most(normal_matrix_at(robot, e, c, s, |_| {})?, max))
}

/// [`condition_at_most`]'s decision from A = J^T J (`None` at a leg's serial singularity).
fn normal_at_most(a: Option<Matrix3<Real>>, max: Real) -> bool {
    let Some(a) = a else { return Real::INFINITY <= max };
    let (tr, det) = (a.trace(), a.determinant());
    let max2 = max * max;
    if det > 0.0 && tr > 0.0 {
        if tr * tr * tr / (4.0 * det) <= max2 * (1.0 - 1e-9) {
            return true;
        }
        if tr / (3.0 * det.cbrt()) >= max2 * (1.0 + 1e-9) {
            return false;
        }
    }
    from_eigenvalues(&a).0 <= max
}

/// The condition number, sigma_min and sigma_max at `pose`; each leg's sine goes to `sine`.
fn measures(robot: &Robot, pose: &Pose, sine_of: impl FnMut(Real)) -> Result<(Real, Real, Real)> {
    Ok(match normal_matrix(robot, pose, sine_of)? {
        Some(a) => from_eigenvalues(&a),
        None => (Real::INFINITY, 0.0, Real::INFINITY),
    })
}

/// A = J^T J of the scaled J1 at `pose`, or `None` at a leg's serial singularity; each leg's sine
/// goes to `sine_of`.
fn normal_matrix(robot: &Robot, pose: &Pose, sine_of: impl FnMut(Real)) -> Result<Option<Matrix3<Real>>> {
    if !pose.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFiniteInput { what: "pose" });
    }
    let (s, c) = pose.z.sin_cos();
    normal_matrix_at(robot, &pose.xy(), c, s, sine_of)
}

/// [`normal_matrix`] at the position `e` and the orientation's cosine `c` and sine `s`.
fn normal_matrix_at(
    robot: &Robot,
    e: &Vector2<Real>,
    c: Real,
    s: Real,
    mut sine_of: impl FnMut(Real),
) -> Result<Option<Matrix3<Real>>> {
    let l = robot.characteristic_length();
    let mut jtj = Matrix3::zeros();
    let mut serial = false;
    // the legs' points as `leg_ik` finds them, without its angles (two atan2 a leg)
    for (i, leg) in robot.legs().iter().enumerate() {
        let (w, cj, b) = leg.elbow_point(i, e, c, s)?;
        let (mut n, den) = row_parts_at(leg, &w, &cj, &b);
        let sine = (den / (leg.proximal * leg.distal)).abs().min(1.0);
        sine_of(sine);
        if sine <= super::jacobian::SERIAL_EPS {
            serial = true;
            continue;
        }
        n.z /= l;
        let row = n / den;
        jtj += row * row.transpose();
    }
    Ok((!serial).then_some(jtj))
}

/// The condition number, sigma_min and sigma_max from A = J^T J: nalgebra's symmetric QR
/// iteration without the eigenvectors (the same eigenvalues, bit for bit, as the full
/// decomposition, at a fraction of its cost: the `condition` column of every estimate pays it).
fn from_eigenvalues(a: &Matrix3<Real>) -> (Real, Real, Real) {
    let eig = a.symmetric_eigenvalues();
    let max = eig.max().max(0.0).sqrt();
    let min = eig.min().max(0.0).sqrt();
    let condition_number = if min > max * 1e-15 { max / min } else { Real::INFINITY };
    (condition_number, min, max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SymmetricEigen;

    /// The eigenvalues without the eigenvectors are the full decomposition's, bit for bit (the
    /// QR iteration does not depend on whether the rotations are accumulated), for random
    /// symmetric matrices of every conditioning up to 1e12, repeated eigenvalues, diagonal and
    /// singular ones: the condition numbers printed before this change are printed still.
    #[test]
    fn the_eigenvalues_alone_are_the_full_decompositions() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut cases: Vec<Matrix3<f64>> = vec![
            Matrix3::identity() * 2.5,
            Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 4.0)),
            Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, 0.0, 1.0)),
            Matrix3::from_diagonal(&nalgebra::Vector3::new(5.0, 5.0, 5.0 + 1e-9)),
        ];
        for k in 0..3000 {
            let decades = (k % 13) as f64;
            let l = nalgebra::Vector3::new(1.0, 10f64.powf(-decades * uniform()), 10f64.powf(-decades));
            let (a, b, c) = (uniform() * 6.3, uniform() * 6.3, uniform() * 6.3);
            let r = nalgebra::Rotation3::from_euler_angles(a, b, c).into_inner();
            cases.push(r * Matrix3::from_diagonal(&l) * r.transpose() * (0.1 + 10.0 * uniform()));
        }
        for m in &cases {
            let m = (m + m.transpose()) * 0.5;
            let full = SymmetricEigen::new(m).eigenvalues;
            let alone = m.symmetric_eigenvalues();
            assert_eq!(full.as_slice(), alone.as_slice(), "{m}");
        }
    }
}
