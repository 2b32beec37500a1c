//! The drive torques of planned samples (`plan --dynamics`).

use nalgebra::Vector3;
use std::sync::Arc;

use super::TrajectorySample;
use crate::dynamics::{Distribution, Dynamics, State};
use crate::error::{Error, PlanError, Result};
use crate::math::Real;
use crate::model::Robot;

/// The drive torques of planned samples as `plan --dynamics` gives them: the dynamics model's
/// wrench (eq. 2) at each sample's pose, velocity and acceleration, split among the drives by
/// [`Distribution::Optimal`] (or [`Distribution::BacklashFree`] with a `torque_min`), and checked
/// against every drive's `torque_limit` (and the preload). Allocates nothing after `new`.
#[derive(Debug, Clone)]
pub struct PlanTorques {
    dynamics: Dynamics,
    torque_min: Real,
    rows: Vec<Vector3<Real>>,
    u: Vec<Real>,
    z: Vec<Real>,
}

impl PlanTorques {
    /// The torques of `robot`'s drives, with the preload `torque_min` \[N m\] (0: none).
    #[must_use]
    pub fn new(robot: Arc<Robot>, torque_min: Real) -> Self {
        let n = robot.n_legs();
        Self {
            dynamics: Dynamics::new(robot),
            torque_min,
            rows: vec![Vector3::zeros(); n],
            u: vec![0.0; n],
            z: vec![0.0; n],
        }
    }

    /// The distribution used.
    #[must_use]
    pub fn distribution(&self) -> Distribution {
        if self.torque_min > 0.0 {
            Distribution::BacklashFree(self.torque_min)
        } else {
            Distribution::Optimal
        }
    }

    /// The torques u_1..u_n \[N m\] of sample `s`, each within its drive's `torque_limit`
    /// (and with a preload, sign(z_i) u_i >= torque_min): else [`PlanError::Torque`] naming the
    /// sample, its segment and the drive.
    pub fn at(&mut self, s: &TrajectorySample) -> Result<&[Real]> {
        let state = State { pose: s.pose, velocity: s.velocity };
        let dist = self.distribution();
        self.dynamics.inverse_into(&state, &s.acceleration, dist, &mut self.rows, &mut self.u)?;
        let fault = |leg: usize, torque: Real, limit: Real| {
            Error::Plan(PlanError::Torque {
                t: s.t,
                segment: s.segment,
                leg: leg + 1,
                torque,
                limit,
                torque_min: self.torque_min,
            })
        };
        for (i, leg) in self.dynamics.robot().legs().iter().enumerate() {
            let (ui, limit) = (self.u[i], leg.dynamics.torque_limit);
            if !(ui.abs() <= limit * (1.0 + 1e-9)) {
                return Err(fault(i, ui, limit));
            }
        }
        if self.torque_min > 0.0 {
            // the signs: those of the null-space direction (drive 1 positive), which the
            // distribution's preload follows
            self.dynamics.null_direction_into(&self.rows, &mut self.z)?;
            let z = &self.z;
            for (i, leg) in self.dynamics.robot().legs().iter().enumerate() {
                if !(z[i].signum() * self.u[i] >= self.torque_min * (1.0 - 1e-9)) {
                    return Err(fault(i, self.u[i], leg.dynamics.torque_limit));
                }
            }
        }
        Ok(&self.u)
    }
}

/// The largest `torque_min` that a path allows: the smallest over its samples (planned at
/// `opts` without torque limits) of the preload that the robot keeps at rest there
/// ([`Dynamics::planned_preload`]; slower motion needs less of the drives' range, so any
/// smaller preload is feasible by slowing down), with the pose where it is smallest.
pub fn largest_preload<I>(segments: I, opts: super::PlanOptions) -> Result<(Real, crate::math::Pose)>
where
    I: Iterator<Item = Result<super::SegmentSpec>>,
{
    let robot = opts.robot.clone().ok_or(Error::Plan(PlanError::NoMotion))?;
    let dynamics = Dynamics::new(robot);
    let mut limits = opts.limits;
    limits.torque_min = 0.0;
    let opts = super::PlanOptions { torques: false, limits, ..opts };
    let mut best = (Real::INFINITY, crate::math::Pose::zeros());
    let mut last: Option<crate::math::Pose> = None;
    for s in super::PlanStream::new(segments, opts)? {
        let s = s?;
        // (poses a tenth of a millimetre apart: the bound changes over centimetres)
        if last.is_some_and(|p| (p - s.pose).norm() < 1e-4) {
            continue;
        }
        last = Some(s.pose);
        let p = dynamics.planned_preload(&s.pose)?;
        if p < best.0 {
            best = (p, s.pose);
        }
    }
    Ok(best)
}
