//! A path or trajectory that cannot be planned or sampled: [`PlanError`].

#[allow(unused_imports)]
use crate::prelude::*;

use super::{Error, ErrorKind, SimulationError, SyntaxError};

/// Why a path or trajectory that cannot be planned or sampled, with the numbers that explain it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanError {
    /// A path file whose text is not a path file: where, and what is wrong.
    #[error("{0}")]
    Syntax(Box<SyntaxError>),
    /// A path file's segment that cannot be built: its place, and why.
    #[error("{place}: {why}")]
    Segment {
        /// "segment 3 (arc, line 12)".
        place: String,
        /// Why.
        why: SegmentFault,
    },
    /// A path file's limit out of its range.
    #[error("limits: {name} must be {}, got {value}", if *.zero_allowed { "zero or positive" } else { "positive" })]
    Limit {
        /// The limit's key.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Whether zero is allowed (zero: no such limit).
        zero_allowed: bool,
    },
    /// A planned sample whose drive torque leaves its box (a segment with `v_end`, which is
    /// timed as written, or a dwell where the robot cannot hold the preload).
    #[error(
        "t = {t:.6} s (segment {segment}): drive {leg} needs {torque:.4} N m, {}",
        if *.torque_min > 0.0 && .torque.abs() <= *.limit { format!("below torque_min {} N m (or of the wrong sign)", .torque_min) } else { format!("beyond its torque_limit {} N m", .limit) }
    )]
    Torque {
        /// The sample's time \[s\].
        t: f64,
        /// Its segment (1-based).
        segment: usize,
        /// The drive (1-based).
        leg: usize,
        /// Its torque \[N m\].
        torque: f64,
        /// Its limit \[N m\].
        limit: f64,
        /// The preload asked for \[N m\] (0: none).
        torque_min: f64,
    },
    /// A path file's start pose that is not finite.
    #[error("start: the start pose must be finite")]
    StartNotFinite,
    /// A path file without segments.
    #[error("path: has no [[segment]]")]
    NoSegments,
    /// A program without motion in the plane.
    #[error("program: has no motion in the plane")]
    NoMotion,
    /// A path the planner refuses: where (the segment's place), and why, typed.
    #[error("{place}: {why}")]
    Refused {
        /// Where: "segment 3 (arc, line 12)", "line 17 (G1)", "path", "start" or "limits".
        place: String,
        /// Why.
        why: Refusal,
    },
    /// A path geometry that cannot be built (with its numbers).
    #[error("{0}")]
    Geometry(GeometryError),
    /// Eq. (6) gives no duration for a distance with these end speeds.
    #[error(
        "eq. (6) gives no time for a distance of {distance} with end speeds {v_start} and {v_end}: \
         the speeds must be non-zero in the direction of motion (a rest-to-rest segment must give a feed `speed`)"
    )]
    NoTime {
        /// The distance \[m\].
        distance: f64,
        /// The start speed \[m/s\].
        v_start: f64,
        /// The end speed \[m/s\].
        v_end: f64,
    },
    /// A trajectory sample fails a check against the robot.
    #[error("t = {} s (sample {sample}, segment {segment}): {source}", super::Readable(*.t))]
    Sample {
        /// Time of the sample \[s\].
        t: f64,
        /// Sample index k (t = k Ts).
        sample: u64,
        /// Segment number, 1-based.
        segment: usize,
        /// What is wrong there.
        source: Box<Error>,
    },
}

/// Why the planner refuses a path, with its numbers.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum Refusal {
    /// Drive limits without a robot to check them on.
    #[error("drive_speed and drive_accel need a robot (PlanOptions::robot) to be checked against")]
    DriveLimitsNeedRobot,
    /// Torque limits without a robot, or with one whose drives the split cannot share optimally.
    #[error("{}", match .legs {
        None => "torque limits (and torque_min) need a robot (PlanOptions::robot) with its dynamics".to_string(),
        Some(n) => format!("torque limits take a robot of 3 or 4 drives, this one has {n} (the split moves along one null-space direction only)"),
    })]
    TorquesNeedRobot {
        /// The robot's drives, if there is one.
        legs: Option<usize>,
    },
    /// A start pose with NaN or infinity.
    #[error("the start pose must be finite")]
    NonFiniteStart,
    /// A path without segments.
    #[error("has no segments")]
    NoSegments,
    /// A segment that does not start where the previous one ends \[m\].
    #[error("starts at ({}, {}) but the previous segment ends at ({}, {})", .start[0], .start[1], .previous_end[0], .previous_end[1])]
    Discontinuous {
        /// The segment's start.
        start: [f64; 2],
        /// The previous segment's end.
        previous_end: [f64; 2],
    },
    /// A feed segment after an explicit one that ends turning \[rad/s\].
    #[error(
        "a feed segment starts with omega = 0, but the previous segment ends with omega_end = {omega_end}"
    )]
    FeedAfterTurning {
        /// The previous segment's end rate.
        omega_end: f64,
    },
    /// A segment that neither moves nor turns.
    #[error("has neither length nor rotation")]
    NoLengthNorRotation,
    /// An explicit segment that ends moving at a corner.
    #[error(
        "ends at a corner (the tangent turns by {turn_deg:.3} deg) with v_end = {v_end} m/s: the velocity would jump; use v_end = 0"
    )]
    CornerAtSpeed {
        /// The tangent's turn \[deg\].
        turn_deg: f64,
        /// The segment's end speed \[m/s\].
        v_end: f64,
    },
    /// A speed change that the acceleration limit does not allow within the span's length.
    #[error(
        "cannot change speed from {from} to {to} m/s within its length at the acceleration limit {accel} m/s^2 (needs {needs:.6} m)"
    )]
    SpeedChange {
        /// The start speed \[m/s\].
        from: f64,
        /// The end speed \[m/s\].
        to: f64,
        /// The acceleration limit \[m/s^2\].
        accel: f64,
        /// The distance the change needs \[m\].
        needs: f64,
    },
    /// A change of speed fixed at both ends (an explicit segment's, a stop's) that needs more
    /// jerk in the plane than the limit.
    #[error(
        "the jerk limit {limit} m/s^3 cannot be kept here: the speeds fixed at its ends need {needs:.4} m/s^3"
    )]
    Jerk {
        /// The jerk it needs \[m/s^3\].
        needs: f64,
        /// The limit \[m/s^3\].
        limit: f64,
    },
    /// No speed to move at (a limit is zero).
    #[error("the planner found no speed to move at (a limit is zero here)")]
    NoSpeed,
    /// An explicit segment whose rounded-up time would reverse the path speed.
    #[error(
        "with its time rounded up to {t} s the path speed would reverse (min {min:.3e} m/s); choose end speeds whose eq. (6) time is longer"
    )]
    Reversal {
        /// The rounded time \[s\].
        t: f64,
        /// The lowest speed it would reach \[m/s\].
        min: f64,
    },
    /// Eq. (6) gives no time for the path coordinate.
    #[error("{0}")]
    Time(Box<Error>),
    /// Eq. (6) gives no time for the orientation.
    #[error("orientation: {0}")]
    OrientationTime(Box<Error>),
    /// A place where the drives' torques cannot stay within their box even at rest: a preload
    /// (`torque_min`) larger than the robot holds there, or gravity beyond the torque limits.
    #[error(
        "{} at ({:.6}, {:.6}, {:.6}): {}",
        if *.torque_min > 0.0 { format!("torque_min {} N m cannot be kept", .torque_min) } else { "the drives' torque limits cannot hold the robot".to_string() },
        .pose[0], .pose[1], .pose[2],
        if *.torque_min > 0.0 {
            if *.largest_preload > 0.0 { format!("the largest preload there is {:.4} N m (torque_min at most that, or a path away from this place)", .largest_preload) } else { "no preload can be kept there (a robot without a redundant drive, or a drive the null space leaves out)".to_string() }
        } else { "not even at rest".to_string() }
    )]
    Torques {
        /// The pose (x, y, psi).
        pose: [f64; 3],
        /// The preload asked for \[N m\].
        torque_min: f64,
        /// The largest preload that the robot holds at rest there \[N m\].
        largest_preload: f64,
    },
    /// A pose where the drive limits cannot be evaluated (out of reach, singular).
    #[error("the drive limits cannot be evaluated at ({:.6}, {:.6}, {:.6}): {cause}", .pose[0], .pose[1], .pose[2])]
    DriveLimitsUnevaluable {
        /// The pose (x, y, psi).
        pose: [f64; 3],
        /// What the kinematics said.
        cause: Box<Error>,
    },
}

impl PlanError {
    /// The error's kind, by which the front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match self {
            // a simulated plant that went unstable is the scenario's, not its path's
            Self::Sample { source, .. }
                if matches!(**source, Error::Simulation(SimulationError::UnstablePlant)) =>
            {
                ErrorKind::Simulation
            }
            _ => ErrorKind::Path,
        }
    }
}

/// Why a path geometry cannot be built.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum GeometryError {
    /// A spiral or arc sweeping no positive angle \[rad\].
    Sweep(f64),
    /// A negative end radius \[m\].
    EndRadius(f64),
    /// A spiral from radius 0 to radius 0.
    NoLength,
    /// An arc whose centre is its start point.
    CentreAtStart,
    /// An arc whose end is not on the start's circle: start radius, end radius, tolerance \[m\].
    NotOnCircle {
        /// |start - centre| \[m\].
        start: f64,
        /// |end - centre| \[m\].
        end: f64,
        /// The tolerance \[m\].
        tolerance: f64,
    },
    /// A B-spline without points.
    NoPoints,
    /// A negative or non-finite smoothing distance \[m\].
    Smoothing(f64),
    /// A B-spline with two consecutive equal points.
    RepeatedPoint,
}

impl core::fmt::Display for GeometryError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            GeometryError::Sweep(sweep) => {
                write!(f, "a spiral or arc must sweep a positive angle, got {sweep} rad")
            }
            GeometryError::EndRadius(r) => write!(f, "end radius must be non-negative, got {r} m"),
            GeometryError::NoLength => f.write_str("a spiral with zero start and end radius has no length"),
            GeometryError::CentreAtStart => f.write_str("an arc's centre must not be its start point"),
            GeometryError::NotOnCircle { start, end, tolerance } => write!(
                f,
                "the arc's end is {end:.9} m from the centre but its start is {start:.9} m: not on one circle (tolerance {tolerance} m)"
            ),
            GeometryError::NoPoints => f.write_str("a bspline needs at least one point"),
            GeometryError::Smoothing(s) => {
                write!(f, "smoothing must be a non-negative distance [m], got {s}")
            }
            GeometryError::RepeatedPoint => f.write_str("a bspline has two consecutive equal points"),
        }
    }
}

/// Why a path file's segment cannot be built, with its numbers.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SegmentFault {
    /// A Bezier segment without its 3 control points after the start.
    #[error("`controls` must be the 3 points after the start, got {got}")]
    ControlPoints {
        /// How many it has.
        got: usize,
    },
    /// A key whose numbers must be finite and are not.
    #[error("`{key}` must be finite")]
    NotFinite {
        /// The key.
        key: &'static str,
    },
    /// A geometry whose length or end is not finite.
    #[error("the geometry is not finite (check the numbers)")]
    GeometryNotFinite,
    /// Both timings given.
    #[error("give either a feed `speed` or `v_end`/`omega_end`, not both")]
    FeedAndEndSpeed,
    /// `omega_end` beside a feed (given, or the path's speed limit).
    #[error("`omega_end` goes with `v_end`, not with a feed `speed`")]
    OmegaWithFeed,
    /// A feed that is not a positive speed.
    #[error("`speed` must be positive, got {speed}")]
    Speed {
        /// The feed \[m/s\].
        speed: f64,
    },
    /// End speeds out of range.
    #[error("`v_end` must be a non-negative speed and `omega_end` finite, got {v_end}, {omega_end}")]
    EndSpeeds {
        /// \[m/s\].
        v_end: f64,
        /// \[rad/s\].
        omega_end: f64,
    },
    /// The geometry's own refusal (an arc whose ends are not on one circle, a spline's system).
    #[error("{0}")]
    Geometry(Box<Error>),
}
