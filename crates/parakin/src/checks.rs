//! Checks of a planned trajectory against a robot (robot-aware, so outside `trajectory`, which
//! plans paths without knowing the robot but for its optional drive limits): every sample reachable, none closer to a
//! singularity than a condition-number limit, and the drive speeds q1' = J1 x' and accelerations
//! q1'' = J1 x'' + J1' x' (eq. 23) that it asks for.

use crate::error::{GcodeError, KinematicsError, PlanError};
use std::sync::Arc;

use crate::error::{Error, OutOfReach, Result};
use crate::kinematics::inverse_kinematics;
use crate::kinematics::{conditioning, jacobian_row, leg_ik, leg_rate};
use crate::math::Pose;
use crate::math::Real;
use crate::model::Robot;
use crate::trajectory::gcode::{self, GcodeOptions, GcodeReport};
use crate::trajectory::{SegmentSpec, TrajectorySample};

/// What to check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotCheck {
    /// Largest allowed condition number of the scaled J1 (see `kinematics::singularity`) \[-\].
    pub max_condition: Real,
}

impl Default for RobotCheck {
    /// A condition number of at most 100.
    fn default() -> Self {
        Self { max_condition: 100.0 }
    }
}

/// What the trajectory asks of the robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotReport {
    /// The largest condition number along the trajectory, and the time where it occurs \[s\].
    pub worst_condition: (Real, Real),
    /// Per drive, the largest |q_i'| \[rad/s\].
    pub max_drive_speed: Vec<Real>,
    /// Per drive, the largest |q_i''| \[rad/s^2\].
    pub max_drive_accel: Vec<Real>,
}

/// Checks samples one at a time (a streaming trajectory), gathering the report.
#[derive(Debug, Clone)]
pub struct RobotChecker {
    robot: Arc<Robot>,
    check: RobotCheck,
    ts: Real,
    report: RobotReport,
}

impl RobotChecker {
    /// A checker of `robot`'s samples at period `ts`.
    #[must_use]
    pub fn new(robot: impl Into<Arc<Robot>>, ts: Real, check: RobotCheck) -> Self {
        let robot: Arc<Robot> = robot.into();
        let n = robot.n_legs();
        Self {
            robot,
            check,
            ts,
            report: RobotReport {
                worst_condition: (0.0, 0.0),
                max_drive_speed: vec![0.0; n],
                max_drive_accel: vec![0.0; n],
            },
        }
    }

    /// Checks one sample; an error names its time, sample, segment and leg.
    pub fn check(&mut self, s: &TrajectorySample) -> Result<()> {
        let robot = &*self.robot;
        let at = |e: Error| {
            Error::Plan(PlanError::Sample {
                t: s.t,
                sample: (s.t / self.ts).round() as u64,
                segment: s.segment,
                source: Box::new(e),
            })
        };
        let c = conditioning(robot, &s.pose).map_err(at)?;
        if !(c.condition_number <= self.check.max_condition) {
            return Err(at(Error::Kinematics(KinematicsError::IllConditioned {
                condition: c.condition_number,
                limit: self.check.max_condition,
            })));
        }
        if c.condition_number > self.report.worst_condition.0 {
            self.report.worst_condition = (c.condition_number, s.t);
        }
        for (i, leg) in robot.legs().iter().enumerate() {
            let ik = leg_ik(robot, i, &s.pose).map_err(at)?;
            let row = jacobian_row(leg, i, &ik).map_err(at)?;
            let (qd, row_dot) = leg_rate(leg, i, &ik, &s.velocity).map_err(at)?;
            // eq. (23) and its derivative: q1' = J1 x', q1'' = J1 x'' + J1' x'
            let qdd = row.dot(&s.acceleration) + row_dot.dot(&s.velocity);
            self.report.max_drive_speed[i] = self.report.max_drive_speed[i].max(qd.abs());
            self.report.max_drive_accel[i] = self.report.max_drive_accel[i].max(qdd.abs());
        }
        Ok(())
    }

    /// What the samples so far ask of the robot.
    #[must_use]
    pub fn report(&self) -> &RobotReport {
        &self.report
    }
}

/// Checks every sample; the first failing one is an error with its time, sample, segment and leg.
///
/// Takes the robot as the estimators do (`Robot` or `Arc<Robot>`): a shared robot is not copied.
pub fn check_robot(
    robot: impl Into<Arc<Robot>>,
    samples: &[TrajectorySample],
    ts: Real,
    check: &RobotCheck,
) -> Result<RobotReport> {
    let mut checker = RobotChecker::new(robot, ts, *check);
    for s in samples {
        checker.check(s)?;
    }
    Ok(checker.report)
}

/// [`gcode::check`] with the robot's reach: the first program line whose toolpath leaves the
/// workspace is an [`GcodeError::OutOfReach`] (the line, the point, why, and the placement).
pub fn check_gcode(src: &str, options: &GcodeOptions, robot: &Robot) -> Result<GcodeReport> {
    gcode::check_with(src, options, |seg| reach_error(robot, seg, options))
}

/// The first point of `seg` out of the robot's reach (checked at the ends and 15 points between,
/// at the segment's end orientation).
fn reach_error(robot: &Robot, seg: &SegmentSpec, options: &GcodeOptions) -> Option<Error> {
    let g = &seg.geometry;
    let l = g.length();
    (0..=16).find_map(|j| {
        let p = g.frame(l * j as Real / 16.0).point;
        let cause = inverse_kinematics(robot, &Pose::new(p.x, p.y, seg.psi_end)).err()?;
        Some(Error::Gcode(GcodeError::OutOfReach(Box::new(OutOfReach {
            line: seg.line,
            point: [p.x, p.y],
            cause,
            origin: [options.origin.x, options.origin.y],
            scale: options.scale,
        }))))
    })
}
