//! Workspace and singularity maps over the plane.

use super::singularity::{condition_at_most_at, condition_number};
use crate::math::{Pose, Real, Vector2};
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

/// The finest workspace map the front ends draw: points a side (a finer one takes memory and
/// time for detail no screen shows).
pub const MAX_MAP_RESOLUTION: usize = 2000;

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

/// [`workspace_map`] with its rows on every core (rayon), calling `row_done` after each row (a
/// progress bar's tick). Each row is [`workspace_row`], so the map is the serial one, value for
/// value: [`workspace_map_blocks`] with blocks of one point.
#[cfg(feature = "std")]
#[must_use]
pub fn workspace_map_parallel(
    robot: &Robot,
    psi: Real,
    resolution: usize,
    psi_samples: usize,
    max_condition: Real,
    row_done: &(dyn Fn() + Sync),
) -> WorkspaceMap {
    workspace_map_blocks(robot, psi, resolution, 1, psi_samples, max_condition, row_done).0
}

/// A workspace map too fine to draw cell by cell, reduced as it is computed: every `block` x
/// `block` grid points of [`workspace_map`] at `resolution` become one drawn cell, the worst of
/// them (the largest condition number among the reachable ones, out of reach only when all are;
/// the smallest orientation range), so that a singular curve thinner than a drawn cell still
/// shows. The rows are computed a band of `block` at a time on every core (rayon) and only the
/// reduced map is kept: memory grows with the drawn cells, not with `resolution` (a 2000-a-side
/// map held 160 MB as a whole). Blocks at the grid's end may be partial. With `block` 1 it is
/// [`workspace_map_parallel`]. `row_done` is called after each grid row.
/// Returns the reduced map (`xs`, `ys`: the blocks' centres at a uniform spacing of `block` grid
/// steps) and how many of the `resolution`² grid points are reachable at `psi`.
#[cfg(feature = "std")]
#[must_use]
pub fn workspace_map_blocks(
    robot: &Robot,
    psi: Real,
    resolution: usize,
    block: usize,
    psi_samples: usize,
    max_condition: Real,
    row_done: &(dyn Fn() + Sync),
) -> (WorkspaceMap, usize) {
    use rayon::prelude::*;
    let block = block.max(1);
    let (xs, ys) = workspace_grid(robot, resolution);
    let centres = |g: &[Real]| {
        if block == 1 {
            return g.to_vec();
        }
        let step = (g[g.len() - 1] - g[0]) / (g.len() - 1) as Real;
        (0..g.len().div_ceil(block))
            .map(|b| g[0] + step * ((b * block) as Real + (block - 1) as Real / 2.0))
            .collect::<Vec<_>>()
    };
    let (bx, by) = (centres(&xs), centres(&ys));
    type Band = (Vec<Option<Real>>, Vec<Real>, usize);
    let bands: Vec<Band> = ys
        .par_chunks(block)
        .map(|band| {
            let mut worst: Vec<Option<Real>> = vec![None; bx.len()];
            let mut least = vec![Real::INFINITY; bx.len()];
            let mut reachable = 0;
            for &y in band {
                let (condition, range) = workspace_row(robot, psi, &xs, y, psi_samples, max_condition);
                for (i, (c, r)) in condition.iter().zip(&range).enumerate() {
                    let b = i / block;
                    if let Some(c) = *c {
                        reachable += 1;
                        worst[b] = Some(worst[b].map_or(c, |w: Real| w.max(c)));
                    }
                    least[b] = least[b].min(*r);
                }
                row_done();
            }
            (worst, least, reachable)
        })
        .collect();
    let reachable = bands.iter().map(|b| b.2).sum();
    let (condition, orientation_range) = bands.into_iter().map(|(c, r, _)| (c, r)).unzip();
    (WorkspaceMap { xs: bx, ys: by, condition, orientation_range }, reachable)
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
    // the orientations' sines, once for the row (the same values a pose at each would give)
    let turns: Vec<(Real, Real)> =
        (0..psi_samples).map(|k| (-core::f64::consts::PI + k as Real * step).sin_cos()).collect();
    for (i, &x) in xs.iter().enumerate() {
        condition[i] = condition_number(robot, &Pose::new(x, y, psi)).ok();
        let e = Vector2::new(x, y);
        if !(x.is_finite() && y.is_finite()) || out_of_reach_at_every_orientation(robot, &e) {
            continue;
        }
        let mut count = 0usize;
        for &(s, c) in &turns {
            // the condition number fails exactly where the inverse kinematics does (the same leg
            // solutions), so one call answers both, allocating nothing (and mostly without the
            // eigenvalues: `condition_at_most`)
            if condition_at_most_at(robot, &e, c, s, max_condition).is_ok_and(|ok| ok) {
                count += 1;
            }
        }
        range[i] = count as Real * step;
    }
    (condition, range)
}

/// Whether some leg cannot reach the platform at position `e` whatever its orientation: its
/// platform joint C_i = E + Rot(psi) b_i stays within |E - A_i| ± |b_i| of the base joint, so the
/// leg fails at every psi when that band misses its reach [|l1 - l2|, l1 + l2]. A margin of 1e-9
/// of the reach (far above the rounding, far below any map's resolution) leaves the borderline
/// points to the full test, so the map is the one the full test gives.
fn out_of_reach_at_every_orientation(robot: &Robot, e: &Vector2<Real>) -> bool {
    robot.legs().iter().any(|leg| {
        let d = (e - leg.base).norm();
        let b = leg.platform.norm();
        let (l1, l2) = (leg.proximal, leg.distal);
        let margin = 1e-9 * (l1 + l2);
        d - b > l1 + l2 + margin || d + b < (l1 - l2).abs() - margin
    })
}
