//! Axis limits that keep every drive within its limits, for a controller that bounds each axis by
//! itself (LinuxCNC's planner: `parakin linuxcnc config`).
//!
//! LinuxCNC's trajectory planner bounds each axis by itself, |x'| <= V_x, |y'| <= V_y,
//! |c'| <= V_c (and the accelerations alike), and in world mode never looks at the joints. A
//! drive's speed is q_i' = J1_i . y' (eq. 23), so over that box of velocities
//! |q_i'| <= |J_i,x| V_x + |J_i,y| V_y + |J_i,c| V_c, and its acceleration q_i'' = J1_i . y'' +
//! y'^T H_i y' (H_i the Hessian of q_i in the pose) is at most sum_k |J_i,k| A_k +
//! sum_jk |H_i,jk| V_j V_k. With V_x = V_y = v, V_c = v / rho and A_x = A_y = a, A_c = a / rho
//! (rho the robot's characteristic length: a rotation of 1 rad moves the platform's joints by
//! about rho), the largest of these over a grid of the workspace box, per drive and pose, gives v
//! and a: the velocity from the drive speed, capped so that the velocity terms take at most half
//! of the drive acceleration, the acceleration from what is left.

#[allow(unused_imports)]
use crate::prelude::*;

use super::{condition_number, jacobian};
use crate::math::{Pose, Real};
use crate::model::Robot;

/// A box of poses: x, y \[m\] and psi \[rad\] ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseBox {
    /// x range \[m\].
    pub x: (Real, Real),
    /// y range \[m\].
    pub y: (Real, Real),
    /// psi range \[rad\].
    pub psi: (Real, Real),
}

impl PoseBox {
    /// A grid of `n` x `n` x `m` poses over the box (its edges included).
    pub fn grid(&self, n: usize, m: usize) -> impl Iterator<Item = Pose> + '_ {
        let at = |r: (Real, Real), k: usize, of: usize| {
            if of <= 1 { 0.5 * (r.0 + r.1) } else { r.0 + (r.1 - r.0) * k as Real / (of - 1) as Real }
        };
        (0..n).flat_map(move |i| {
            (0..n).flat_map(move |j| {
                (0..m).map(move |k| Pose::new(at(self.x, i, n), at(self.y, j, n), at(self.psi, k, m)))
            })
        })
    }
}

/// The axis limits and how they were found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisLimits {
    /// V_x = V_y \[m/s\] and V_c \[rad/s\].
    pub velocity: [Real; 2],
    /// A_x = A_y \[m/s^2\] and A_c \[rad/s^2\].
    pub acceleration: [Real; 2],
    /// rho \[m\]: V_c = V_x / rho.
    pub rho: Real,
    /// The largest |J_i,x| + |J_i,y| + |J_i,c| / rho over the grid \[rad/m\], and where.
    pub speed_gain: (Real, Pose, usize),
    /// The largest sum_jk |H_i,jk| s_j s_k (s = (1, 1, 1/rho)) \[rad/m^2\], and where.
    pub curvature_gain: (Real, Pose, usize),
    /// Poses of the grid.
    pub poses: usize,
}

/// The largest square box around the home pose (x, y within +-h, psi within +-`psi`) whose
/// grid of poses all assemble with a condition number at most `max_condition`: h by bisection
/// to 0.1 mm.
#[must_use]
pub fn conditioned_box(robot: &Robot, psi: Real, max_condition: Real) -> PoseBox {
    let home = robot.home();
    let make = |h: Real| PoseBox {
        x: (home.x - h, home.x + h),
        y: (home.y - h, home.y + h),
        psi: (home.z - psi, home.z + psi),
    };
    let fits =
        |h: Real| make(h).grid(11, 5).all(|p| condition_number(robot, &p).is_ok_and(|c| c <= max_condition));
    let (mut lo, mut hi) = (0.0, 2.0 * robot.characteristic_length().max(1e-3) * 10.0);
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    make(lo)
}

/// The axis limits for drive limits `drive_speed` \[rad/s\] and `drive_accel` \[rad/s^2\] over
/// `ws` (a grid of 21 x 21 x 5 poses): see the module's text. Poses of the grid out of reach
/// are an error naming the pose.
pub fn axis_limits(
    robot: &Robot,
    ws: &PoseBox,
    drive_speed: Real,
    drive_accel: Real,
) -> Result<AxisLimits, String> {
    let rho = robot.characteristic_length();
    let s = [1.0, 1.0, 1.0 / rho];
    let mut speed_gain = (0.0, Pose::zeros(), 0);
    let mut curvature_gain = (0.0, Pose::zeros(), 0);
    let mut poses = 0;
    let h = 1e-6;
    for p in ws.grid(21, 5) {
        poses += 1;
        let j = jacobian(robot, &p).map_err(|e| format!("({:.4}, {:.4}, {:.4}): {e}", p.x, p.y, p.z))?;
        // the Hessian of each q_i: central differences of J1's rows
        let mut dj = Vec::with_capacity(3);
        for k in 0..3 {
            let mut d = Pose::zeros();
            d[k] = h;
            let plus = jacobian(robot, &(p + d))
                .map_err(|e| format!("({:.4}, {:.4}, {:.4}): {e}", p.x, p.y, p.z))?;
            let minus = jacobian(robot, &(p - d))
                .map_err(|e| format!("({:.4}, {:.4}, {:.4}): {e}", p.x, p.y, p.z))?;
            dj.push((plus - minus) / (2.0 * h));
        }
        for i in 0..robot.n_legs() {
            let g: Real = (0..3).map(|k| j[(i, k)].abs() * s[k]).sum();
            if g > speed_gain.0 {
                speed_gain = (g, p, i + 1);
            }
            let c: Real = (0..3)
                .flat_map(|a| (0..3).map(move |b| (a, b)))
                .map(|(a, b)| dj[a][(i, b)].abs() * s[a] * s[b])
                .sum();
            if c > curvature_gain.0 {
                curvature_gain = (c, p, i + 1);
            }
        }
    }
    let v = (drive_speed / speed_gain.0).min((0.5 * drive_accel / curvature_gain.0).sqrt());
    let a = (drive_accel - v * v * curvature_gain.0) / speed_gain.0;
    Ok(AxisLimits {
        velocity: [v, v / rho],
        acceleration: [a, a / rho],
        rho,
        speed_gain,
        curvature_gain,
        poses,
    })
}
