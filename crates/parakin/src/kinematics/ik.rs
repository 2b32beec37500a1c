//! Inverse kinematics q1 = f1(x) in closed form (eq. 22).

use crate::error::InputError;
use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vector2};
use crate::model::{Leg, Robot};
#[allow(unused_imports)]
use crate::prelude::*;

/// The inverse kinematics of one leg at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegIk {
    /// Rotated platform vector w_i = Rot(psi) b_i \[m\].
    pub w: Vector2<Real>,
    /// Platform joint C_i = E + w_i \[m\].
    pub c: Vector2<Real>,
    /// Elbow B_i \[m\].
    pub b: Vector2<Real>,
    /// Drive angle q_i, in (-pi, pi] \[rad\].
    pub q: Real,
    /// Passive angle phi_i of the distal arm B_i -> C_i, in (-pi, pi] \[rad\].
    pub phi: Real,
}

impl LegIk {
    /// The proximal arm vector p_i = B_i - A_i \[m\].
    #[inline]
    #[must_use]
    pub fn proximal_vector(&self, leg: &Leg) -> Vector2<Real> {
        self.b - leg.base
    }

    /// The distal arm vector u_i = C_i - B_i \[m\].
    #[inline]
    #[must_use]
    pub fn distal_vector(&self) -> Vector2<Real> {
        self.c - self.b
    }
}

/// Inverse kinematics of one leg (eq. 22, docs/formats.md#conventions):
/// q_i = atan2(C_i - A_i) + e_i acos((|C_i - A_i|^2 + l1^2 - l2^2) / (2 l1 |C_i - A_i|)),
/// evaluated through the elbow point so that it costs two atan2 and no acos.
pub fn leg_ik(robot: &Robot, index: usize, pose: &Pose) -> Result<LegIk> {
    if !pose.iter().all(|v| v.is_finite()) {
        return Err(Error::Input(InputError::NonFiniteInput { what: "pose" }));
    }
    let (s, c) = pose.z.sin_cos();
    let leg = &robot.legs()[index];
    let (w, cj, b) = leg.elbow_point(index, &pose.xy(), c, s)?;
    let p = b - leg.base;
    let u = cj - b;
    Ok(LegIk { w, c: cj, b, q: p.y.atan2(p.x), phi: u.y.atan2(u.x) })
}

/// The inverse kinematics of the whole robot at one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseKinematics {
    /// Per leg: elbow, platform joint, q_i and phi_i.
    pub legs: Vec<LegIk>,
}

impl InverseKinematics {
    /// The drive coordinates q1 = (q_1 .. q_n) \[rad\].
    #[must_use]
    pub fn q1(&self) -> Vec<Real> {
        self.legs.iter().map(|l| l.q).collect()
    }

    /// The passive coordinates q2 = (phi_1 .. phi_n) \[rad\].
    #[must_use]
    pub fn q2(&self) -> Vec<Real> {
        self.legs.iter().map(|l| l.phi).collect()
    }
}

/// Inverse kinematics q1 = f1(x) (eq. 22) with elbows and passive angles. An unreachable pose is an
/// error naming the leg and the shortfall in metres.
///
/// ```
/// # use parakin::{Robot, Pose, kinematics::inverse_kinematics};
/// let robot = Robot::builtin("paper").unwrap();
/// let ik = inverse_kinematics(&robot, &robot.home()).unwrap();
/// // The paper robot is symmetric at home: each drive is a quarter turn on from the previous one.
/// let q = ik.q1();
/// assert!((parakin::wrap_angle(q[1] - q[0]) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
pub fn inverse_kinematics(robot: &Robot, pose: &Pose) -> Result<InverseKinematics> {
    let legs = (0..robot.n_legs()).map(|i| leg_ik(robot, i, pose)).collect::<Result<Vec<_>>>()?;
    Ok(InverseKinematics { legs })
}

/// Drive coordinates q1 = f1(x) (eq. 22) written into `q` (length n); allocates nothing.
pub fn inverse_kinematics_into(robot: &Robot, pose: &Pose, q: &mut [Real]) -> Result<()> {
    if q.len() != robot.n_legs() {
        return Err(Error::Input(InputError::Dimension { what: "q", got: q.len(), legs: robot.n_legs() }));
    }
    if !pose.iter().all(|v| v.is_finite()) {
        return Err(Error::Input(InputError::NonFiniteInput { what: "pose" }));
    }
    let (s, c) = pose.z.sin_cos();
    let e = pose.xy();
    for (i, (leg, qi)) in robot.legs().iter().zip(q.iter_mut()).enumerate() {
        let (_, _, b) = leg.elbow_point(i, &e, c, s)?;
        let p = b - leg.base;
        *qi = p.y.atan2(p.x);
    }
    Ok(())
}
