//! Motions for calibration: how well a set of poses excites the parameters, the identification
//! Jacobian, and a suggested motion through the workspace.

#[allow(unused_imports)]
use crate::prelude::*;

use super::fit::normal_equations;
use super::refusals::{Axes, scaled_condition};
use super::*;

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

/// Poses every `step` metres (and every 10 mrad of turn) along straight lines through `waypoints`.
pub(super) fn along(waypoints: &[Pose], step: Real) -> Vec<Pose> {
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
