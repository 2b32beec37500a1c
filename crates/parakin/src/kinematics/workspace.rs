//! Workspace and singularity maps over the plane.

use super::singularity::{condition_at_most, condition_number};
use crate::math::{Pose, Real};
use crate::model::Robot;
#[allow(unused_imports)]
use crate::prelude::*;

/// A grid over the plane with, per point, the conditioning at one orientation and the range of
/// orientations at which the robot can stand there.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceMap {
    /// Grid x coordinates \[m\].
    pub xs: Vec<Real>,
    /// Grid y coordinates \[m\].
    pub ys: Vec<Real>,
    /// `condition[j]\[i\]` at `(xs[i], ys[j])` and the map's psi: the condition number of the scaled
    /// J1, `None` where the pose is out of reach.
    pub condition: Vec<Vec<Option<Real>>>,
    /// `orientation_range[j]\[i\]`: the measure \[rad\] of the orientations psi in [-pi, pi) at which
    /// the pose is reachable with a condition number at most the map's limit.
    pub orientation_range: Vec<Vec<Real>>,
}

/// The bounding box of the base joints, widened by `margin` \[m\].
#[must_use]
pub fn base_box(robot: &Robot, margin: Real) -> (Real, Real, Real, Real) {
    let xs = robot.legs().iter().map(|l| l.base.x);
    let ys = robot.legs().iter().map(|l| l.base.y);
    let (x0, x1) = xs.fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (y0, y1) = ys.fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    (x0 - margin, x1 + margin, y0 - margin, y1 + margin)
}

/// Maps `resolution` x `resolution` points over the base joints' box at orientation `psi`, and the
/// orientation range with `psi_samples` orientations and the condition limit `max_condition`.
#[must_use]
pub fn workspace_map(
    robot: &Robot,
    psi: Real,
    resolution: usize,
    psi_samples: usize,
    max_condition: Real,
) -> WorkspaceMap {
    let (xs, ys) = workspace_grid(robot, resolution);
    let (condition, orientation_range) =
        ys.iter().map(|&y| workspace_row(robot, psi, &xs, y, psi_samples, max_condition)).unzip();
    WorkspaceMap { xs, ys, condition, orientation_range }
}

/// The grid of [`workspace_map`]: `resolution` (at least 2) coordinates in x and in y over the
/// base joints' box.
#[must_use]
pub fn workspace_grid(robot: &Robot, resolution: usize) -> (Vec<Real>, Vec<Real>) {
    let (x0, x1, y0, y1) = base_box(robot, 0.0);
    let n = resolution.max(2);
    let grid =
        |a: Real, b: Real| (0..n).map(|i| a + (b - a) * i as Real / (n - 1) as Real).collect::<Vec<_>>();
    (grid(x0, x1), grid(y0, y1))
}

/// One row (at `y`) of [`workspace_map`]: per x the condition number at `psi` and the orientation
/// range. Rows are independent, so a caller may compute them on several threads; the map is the
/// same whichever order they are computed in.
#[must_use]
pub fn workspace_row(
    robot: &Robot,
    psi: Real,
    xs: &[Real],
    y: Real,
    psi_samples: usize,
    max_condition: Real,
) -> (Vec<Option<Real>>, Vec<Real>) {
    let step = core::f64::consts::TAU / psi_samples.max(1) as Real;
    let mut condition = vec![None; xs.len()];
    let mut range = vec![0.0; xs.len()];
    for (i, &x) in xs.iter().enumerate() {
        condition[i] = condition_number(robot, &Pose::new(x, y, psi)).ok();
        let mut count = 0usize;
        for k in 0..psi_samples {
            let p = Pose::new(x, y, -core::f64::consts::PI + k as Real * step);
            // the condition number fails exactly where the inverse kinematics does (the same leg
            // solutions), so one call answers both, allocating nothing (and mostly without the
            // eigenvalues: `condition_at_most`)
            if condition_at_most(robot, &p, max_condition).is_ok_and(|ok| ok) {
                count += 1;
            }
        }
        range[i] = count as Real * step;
    }
    (condition, range)
}
