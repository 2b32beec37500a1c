//! The feedforward estimator (eq. 26, Fig. 5).
//!
//! x(t_k) = x(t_{k-1}) + J1^+(x_d(t_k)) q1'(t_k) Ts, with J1^+ the inverse (n = 3, eq. 24) or the
//! left pseudo-inverse (n > 3, eq. 25) of J1 evaluated at the *desired* pose x_d(t_k). It needs the
//! desired trajectory; when the actual pose departs from it, the Jacobian is evaluated at the wrong
//! place and the estimate drifts (the paper's §5 remark).

use super::lsq::{DriveHistory, integrate, pinv_apply};
use super::{DirectKinematics, Sample, Status};
use crate::error::DirectError;
use crate::error::{Error, Result};
use crate::math::{Pose, Real};
use crate::model::Robot;
#[allow(unused_imports)]
use crate::prelude::*;
use alloc::sync::Arc;

/// Options of the feedforward estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedforwardOptions {
    /// Sampling period Ts \[s\].
    pub ts: Real,
    /// A drive whose measurement moves more than this between two samples is a fault \[rad\].
    pub max_drive_step: Real,
}

impl Default for FeedforwardOptions {
    fn default() -> Self {
        Self { ts: 0.002, max_drive_step: 1.0 }
    }
}

pub(crate) fn check_ts(ts: Real, max_drive_step: Real) -> Result<()> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(Error::Direct(DirectError::SamplingPeriod { ts, finite: true }));
    }
    if !(max_drive_step > 0.0) {
        return Err(Error::Direct(DirectError::MaxDriveStep { value: max_drive_step }));
    }
    Ok(())
}

/// The feedforward direct kinematics of eq. (26).
#[derive(Debug, Clone)]
pub struct Feedforward {
    robot: Arc<Robot>,
    options: FeedforwardOptions,
    x: Pose,
    xd: Option<Pose>,
    history: DriveHistory,
}

impl Feedforward {
    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// An estimator for `robot` starting at its home pose.
    pub fn new(robot: impl Into<Arc<Robot>>, options: FeedforwardOptions) -> Result<Self> {
        check_ts(options.ts, options.max_drive_step)?;
        let robot: Arc<Robot> = robot.into();
        Ok(Self { options, x: robot.home(), xd: None, history: DriveHistory::new(robot.n_legs()), robot })
    }
}

impl DirectKinematics for Feedforward {
    fn name(&self) -> &'static str {
        "feedforward"
    }

    fn reset(&mut self, pose: Pose, q: &[Real]) {
        self.x = pose;
        self.xd = None;
        self.history.reset(q);
    }

    fn step(&mut self, sample: &Sample<'_>) -> Status {
        let Some(desired) = sample.desired else { return Status::NoDesired };
        if !desired.iter().all(|v| v.is_finite()) {
            return Status::NonFinitePose;
        }
        let dt = match self.history.accept(sample, self.options.ts, self.options.max_drive_step) {
            Ok(dt) => dt,
            Err(s) => return s,
        };
        let dq = &self.history.dq;
        // eq. (26): x(t_k) = x(t_{k-1}) + J1^+(x_d(t_k)) q1'(t_k) Ts
        let result = pinv_apply(&self.robot, &desired, |i, _| dq.get(i).copied().unwrap_or(0.0));
        integrate(&mut self.x, &mut self.xd, result, dt)
    }

    fn pose(&self) -> Pose {
        self.x
    }

    fn velocity(&self) -> Option<Pose> {
        self.xd
    }
}
