//! The library's one error type.

#[allow(unused_imports)]
use crate::prelude::*;
use thiserror::Error;

/// Everything that can go wrong in `parakin`, with the numbers that explain it.
///
/// Solver outcomes (Newton not converging, an estimator rejecting a sample) are not errors: they are
/// reported as a [`Status`](crate::direct::Status). Errors are for inputs that cannot be used at all.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The robot file is not valid TOML or does not have the expected shape.
    #[error("{message}")]
    RobotFile {
        /// What the parser said, with line and column where it knows them.
        message: String,
    },
    /// A robot has fewer than three legs.
    #[error("a planar parallel robot needs at least 3 legs, this one has {legs}")]
    TooFewLegs {
        /// Number of legs found.
        legs: usize,
    },
    /// A length, mass or inertia that must be positive is not.
    #[error("{}{name} must be positive and finite, got {}", leg_prefix(*leg), short(*value))]
    NonPositive {
        /// Leg number, 1-based (`None` for the platform and the robot as a whole).
        leg: Option<usize>,
        /// The key that is wrong.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value that must be finite (or non-negative) is not.
    #[error("{what} must be finite{extra}, got {}", short(*value))]
    NotFinite {
        /// Which value.
        what: String,
        /// ", and non-negative" or "".
        extra: &'static str,
        /// Its value.
        value: f64,
    },
    /// The elbow (working mode) is neither +1 nor -1.
    #[error("leg {leg}: elbow must be +1 or -1, got {value}")]
    Elbow {
        /// Leg number, 1-based.
        leg: usize,
        /// The value found.
        value: i64,
    },
    /// Two legs share a base joint.
    #[error("legs {first} and {second} have coincident base joints at ({x}, {y})")]
    CoincidentBases {
        /// First leg, 1-based.
        first: usize,
        /// Second leg, 1-based.
        second: usize,
        /// Base x \[m\].
        x: f64,
        /// Base y \[m\].
        y: f64,
    },
    /// The home pose does not assemble.
    #[error("home pose ({x}, {y}, {psi}) does not assemble: {source}")]
    HomeDoesNotAssemble {
        /// Home x \[m\].
        x: f64,
        /// Home y \[m\].
        y: f64,
        /// Home psi \[rad\].
        psi: f64,
        /// Why.
        source: Box<Error>,
    },
    /// A pose is out of reach of a leg (inverse kinematics has no solution).
    #[error(
        "leg {leg} cannot reach the pose: base-to-platform-joint distance {distance:.6} m is {shortfall:.6} m {side} the arm range [{min_reach:.6}, {max_reach:.6}] m"
    )]
    Unreachable {
        /// Leg number, 1-based.
        leg: usize,
        /// |C_i - A_i| \[m\].
        distance: f64,
        /// By how much the distance lies outside the reachable range \[m\].
        shortfall: f64,
        /// "beyond" (too far) or "short of" (too close to the base).
        side: &'static str,
        /// |l1 - l2| \[m\].
        min_reach: f64,
        /// l1 + l2 \[m\].
        max_reach: f64,
    },
    /// A leg is exactly at its serial singularity, where J1 is undefined.
    #[error("leg {leg} is at its serial singularity (arms aligned): the Jacobian J1 is undefined")]
    SerialSingular {
        /// Leg number, 1-based.
        leg: usize,
    },
    /// A pose or other input contains NaN or infinity.
    #[error("{what} is not finite")]
    NonFiniteInput {
        /// Which input.
        what: &'static str,
    },
    /// A slice has the wrong length for this robot.
    #[error("{what} has {got} entries, the robot has {legs} legs")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// Number of legs.
        legs: usize,
    },
    /// An estimator gain is outside its stability bound.
    #[error(
        "feedback gain k{drive} = {} is outside the stability bound 0 <= k < 2/Ts = {} (Ts = {} s)",
        crate::error::short(*.gain),
        crate::error::short(*.bound),
        crate::error::short(*.ts)
    )]
    GainOutOfBounds {
        /// Drive number, 1-based.
        drive: usize,
        /// The gain \[1/s\].
        gain: f64,
        /// 2/Ts \[1/s\].
        bound: f64,
        /// Sampling period \[s\].
        ts: f64,
    },
    /// A sampling period Ts that is not a positive number of seconds.
    #[error("the sampling period Ts must be positive{}, got {ts}", if *.finite { " and finite" } else { "" })]
    SamplingPeriod {
        /// The period given \[s\].
        ts: f64,
        /// Whether the message says "and finite" (the estimators' wording; the planner's omits it).
        finite: bool,
    },
    /// An estimator's plausible drive step that is not positive.
    #[error("max_drive_step must be positive, got {}", short(*value))]
    MaxDriveStep {
        /// The value given \[rad\].
        value: f64,
    },
    /// Fault isolation on a robot without a redundant drive.
    #[error("fault isolation needs a redundant robot (n > 3), this one has {legs} legs")]
    NotRedundant {
        /// The robot's legs.
        legs: usize,
    },
    /// Fault-detection options out of range.
    #[error("FDI options: margin and ts must be positive, the tolerance non-negative")]
    FdiOptions {
        /// The margin on the bound.
        margin: f64,
        /// The sampling period \[s\].
        ts: f64,
        /// The calibration tolerance \[m\].
        tolerance: f64,
    },
    /// A linear system without a unique solution: the reduced mass matrix of eq. (2), J1^T J1 of
    /// the torque distribution, a spline's system.
    #[error("{what} is singular{consequence}")]
    SingularSystem {
        /// Which matrix.
        what: &'static str,
        /// What cannot be done therefore ("" or ": ...").
        consequence: &'static str,
    },
    /// A name (of a method, a kind) that is not one of the known ones.
    #[error("{what} `{name}`{expected}")]
    UnknownName {
        /// What was named: "estimator method", "controller.kind", ...
        what: &'static str,
        /// The name given.
        name: String,
        /// The known names, with their separator (": a, b or c" or " (a, b, c)").
        expected: &'static str,
    },
    /// A closed-loop simulation without a desired path.
    #[error("a closed-loop controller needs a path")]
    NoPath,
    /// The plant's state became NaN or infinite in a simulation.
    #[error("the plant's state is no longer finite (unstable control?)")]
    UnstablePlant,
    /// A scenario file that cannot be read: where, and why.
    #[error("{place}: {message}")]
    Scenario {
        /// "line 7" or "scenario".
        place: String,
        /// Why.
        message: String,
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
    /// A G-code placement (origin, start pose) that is not finite.
    #[error("the origin and the start pose must be finite")]
    NonFinitePlacement,
    /// A G-code placement that is not usable.
    #[error("scale must be positive, got {scale}")]
    Scale {
        /// The scale given.
        scale: f64,
    },
    /// A platform whose joints all coincide with its reference point E.
    #[error("all platform joints coincide with E: the platform's orientation psi is not determined")]
    DegeneratePlatform,
    /// A scenario file's value that cannot be used (with its numbers).
    #[error("{0}")]
    ScenarioValue(ScenarioError),
    /// A self-calibration that cannot be done, or whose answer would be noise.
    #[error("{0}")]
    Calibration(CalibrationError),
    /// A path (file or G-code program) that cannot be planned: where, and why.
    #[error("{place}: {message}")]
    Path {
        /// Where: "segment 3 (arc, line 12)", "line 17", or "path".
        place: String,
        /// Why.
        message: String,
    },
    /// A G-code program with lines that cannot be followed: each as "line N: why", one per line
    /// (the first 20; `count` is the number of them all).
    #[error("{message}")]
    Program {
        /// How many lines were refused.
        count: usize,
        /// "line 3: ...\nline 9: ...".
        message: String,
    },
    /// A placed G-code program whose toolpath leaves the robot's reach (the first such point).
    #[error("{}", .0.describe("`origin`", "`scale`"))]
    OutOfReach(Box<OutOfReach>),
    /// A trajectory sample fails a check against the robot.
    #[error("t = {t} s (sample {sample}, segment {segment}): {source}")]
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
    /// A simulated plant driven where the robot cannot be: out of a leg's reach, or onto a
    /// leg's serial singularity, where neither its encoders nor its dynamics exist (its
    /// controller's gains, its torques or their limits took it there).
    #[error(
        "t = {t} s (period {period}): the plant left the robot's reach, driven there by its torques (look at the controller's gains, the torque file or the torque limits): {source}"
    )]
    Plant {
        /// Time of the period \[s\].
        t: f64,
        /// The control period k (t = k Ts).
        period: u64,
        /// What the plant's kinematics or dynamics said.
        source: Box<Error>,
    },
    /// The plant left the robot's reach while the controller held its torques because a drive's
    /// reading was not finite (a dead encoder): the cause is the sensor, not the gains.
    #[error(
        "t = {t} s (period {period}): the plant left the robot's reach while the controller held its torques: drive {drive}'s reading has not been finite since t = {since} s (a controller holds its torques while it cannot see a drive): {source}"
    )]
    PlantUnobserved {
        /// Time of the period \[s\].
        t: f64,
        /// The control period k (t = k Ts).
        period: u64,
        /// The drive whose reading is not finite (1-based, the first).
        drive: usize,
        /// Since when its readings have not been finite \[s\].
        since: f64,
        /// What the plant's kinematics or dynamics said.
        source: Box<Error>,
    },
    /// An estimator's options refused (a method given options it does not take, a value out of
    /// range).
    #[error("{0}")]
    Option(OptionError),
    /// A pose is closer to a singularity than allowed.
    #[error("condition number {condition:.1} exceeds the limit {limit} (too close to a singularity)")]
    IllConditioned {
        /// The condition number of the scaled J1.
        condition: f64,
        /// The configured limit.
        limit: f64,
    },
}

/// What kind of thing went wrong, by domain: the one key by which each front end words and codes
/// an error (the command's exit code, Python's exception class, the C interface's status). A
/// front end maps these kinds once; a new error variant gets its kind here, in [`Error::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// An argument of the wrong shape or name: a slice of the wrong length, an unknown name.
    Input,
    /// A NaN or an infinity where a number is needed.
    NonFinite,
    /// The model: a robot (file or values) that is not a valid robot.
    Robot,
    /// The kinematics: a pose out of a leg's reach.
    Unreachable,
    /// The kinematics: a pose at or too near a singularity.
    Singular,
    /// A linear system without a unique solution (a mass matrix, a spline's system).
    Numerical,
    /// The direct kinematics: an estimator's options or gains out of range.
    Estimator,
    /// A feedback gain outside its stability bound 0 <= k < 2/Ts.
    StabilityBound,
    /// Planning: a path or trajectory that cannot be planned or sampled.
    Path,
    /// G-code: a program's lines that cannot be followed, or its placement.
    Gcode,
    /// Simulation: a scenario that cannot be run, or a plant that left the reach.
    Simulation,
    /// Self-calibration that cannot be done, or whose answer would be noise.
    Calibration,
    /// A file that cannot be read or has not the file format's shape.
    File,
}

impl ErrorKind {
    /// Every kind.
    pub const ALL: [ErrorKind; 13] = [
        ErrorKind::Input,
        ErrorKind::NonFinite,
        ErrorKind::Robot,
        ErrorKind::Unreachable,
        ErrorKind::Singular,
        ErrorKind::Numerical,
        ErrorKind::Estimator,
        ErrorKind::StabilityBound,
        ErrorKind::Path,
        ErrorKind::Gcode,
        ErrorKind::Simulation,
        ErrorKind::Calibration,
        ErrorKind::File,
    ];

    /// The kind's name, as a front end may show it (`unreachable`, `stability-bound`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            ErrorKind::Input => "input",
            ErrorKind::NonFinite => "non-finite",
            ErrorKind::Robot => "robot",
            ErrorKind::Unreachable => "unreachable",
            ErrorKind::Singular => "singular",
            ErrorKind::Numerical => "numerical",
            ErrorKind::Estimator => "estimator",
            ErrorKind::StabilityBound => "stability-bound",
            ErrorKind::Path => "path",
            ErrorKind::Gcode => "gcode",
            ErrorKind::Simulation => "simulation",
            ErrorKind::Calibration => "calibration",
            ErrorKind::File => "file",
        }
    }
}

impl Error {
    /// The error's kind (its domain), by which front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        use ErrorKind as K;
        match self {
            Error::RobotFile { .. }
            | Error::TooFewLegs { .. }
            | Error::NonPositive { .. }
            | Error::NotFinite { .. }
            | Error::Elbow { .. }
            | Error::CoincidentBases { .. }
            | Error::HomeDoesNotAssemble { .. }
            | Error::DegeneratePlatform => K::Robot,
            Error::Unreachable { .. } => K::Unreachable,
            Error::SerialSingular { .. } | Error::IllConditioned { .. } => K::Singular,
            Error::SingularSystem { .. } => K::Numerical,
            Error::NonFiniteInput { .. } => K::NonFinite,
            Error::Dimension { .. } | Error::UnknownName { .. } => K::Input,
            Error::GainOutOfBounds { .. } => K::StabilityBound,
            Error::SamplingPeriod { .. }
            | Error::MaxDriveStep { .. }
            | Error::NotRedundant { .. }
            | Error::FdiOptions { .. }
            | Error::Option(_) => K::Estimator,
            // a simulated plant that went unstable is the scenario's, not its path's
            Error::Sample { source, .. } if matches!(**source, Error::UnstablePlant) => K::Simulation,
            Error::Path { .. } | Error::Geometry(_) | Error::NoTime { .. } | Error::Sample { .. } => K::Path,
            Error::Program { .. }
            | Error::OutOfReach(_)
            | Error::NonFinitePlacement
            | Error::Scale { .. } => K::Gcode,
            Error::Scenario { .. }
            | Error::ScenarioValue(_)
            | Error::NoPath
            | Error::UnstablePlant
            | Error::Plant { .. }
            | Error::PlantUnobserved { .. } => K::Simulation,
            Error::Calibration(_) => K::Calibration,
        }
    }
}

/// Why a self-calibration ([`crate::calibration`]) cannot be done or was refused.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Drive angles alone say nothing about a robot without a redundant drive.
    #[error(
        "self-calibration needs a redundant robot (more drives than the 3 degrees of freedom): this one has {legs} legs, so its drive angles carry no redundant equation"
    )]
    NotRedundant {
        /// The robot's legs.
        legs: usize,
    },
    /// The readings are not n values a sample.
    #[error("the readings have {len} values, not a whole number of samples of {legs} drives")]
    Shape {
        /// Values given.
        len: usize,
        /// Drives of the robot.
        legs: usize,
    },
    /// Fewer redundant equations than unknown parameters.
    #[error(
        "{samples} samples give {equations} redundant equations for {parameters} unknown parameters: log at least {needed} samples"
    )]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Redundant equations they give (n - 3 a sample).
        equations: usize,
        /// Parameters to identify.
        parameters: usize,
        /// Samples needed (the rule: ten equations per parameter).
        needed: usize,
    },
    /// A sample that the robot cannot explain by any pose (0-based `sample`).
    #[error("sample {}: {message}", sample + 1)]
    Sample {
        /// The sample (0-based).
        sample: usize,
        /// Why.
        message: String,
    },
    /// The motion does not determine a combination of parameters (numerically).
    #[error(
        "the motion does not identify {combination} (condition number {condition:.3e}, above {limit:.0e}): {advice}"
    )]
    NotIdentifiable {
        /// The combination, as `0.71 leg3.base.x - 0.71 leg3.platform.x`.
        combination: String,
        /// The identification's condition number.
        condition: f64,
        /// The largest accepted.
        limit: f64,
        /// What motion would help.
        advice: String,
    },
    /// The motion determines a combination only to within more than the accepted uncertainty.
    #[error(
        "the motion identifies {combination} only to {std:.3e} (one standard deviation, above {limit:.0e} m or rad): {advice}"
    )]
    Imprecise {
        /// The combination.
        combination: String,
        /// Its standard deviation.
        std: f64,
        /// The largest accepted.
        limit: f64,
        /// What motion would help.
        advice: String,
    },
    /// The motion excites a combination so weakly that only noise-free readings would determine
    /// it: its standard deviation per unit of reading noise, times sqrt(samples), is above the
    /// limit.
    #[error(
        "the motion hardly excites {combination}: its standard deviation would be {amplification:.3e} times the readings' noise over the square root of the samples (above {limit:.0e}): {advice}"
    )]
    WeaklyExcited {
        /// The combination.
        combination: String,
        /// sqrt(samples) times its standard deviation per unit of reading noise.
        amplification: f64,
        /// The largest accepted.
        limit: f64,
        /// What motion would help.
        advice: String,
    },
    /// The fit stopped without explaining the readings.
    #[error(
        "the fit leaves a residual RMS of {rms:.3e} rad after {iterations} iterations (above {limit:.0e} rad; encoders are good to a few 1e-5): the real robot may be too far from the nominal one for the fit to find it (along the suggested motion it converges from about 3 mm and 5 mrad off per parameter, farther for some), or the readings are not this robot's"
    )]
    PoorFit {
        /// The residual RMS after the fit \[rad\].
        rms: f64,
        /// The largest accepted.
        limit: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// The identified geometry is not a valid robot (the fit ran away).
    #[error("the identified geometry is not a valid robot: {0}")]
    Invalid(String),
}

/// Why a scenario's values cannot be used (docs/scenario.md).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ScenarioError {
    /// `ts` not positive \[s\].
    Ts(f64),
    /// `duration` negative or not finite \[s\].
    Duration(f64),
    /// The plant's and the model's leg counts differ.
    Legs {
        /// The plant's legs.
        plant: usize,
        /// The model's legs.
        model: usize,
    },
    /// `estimation_ts` not a whole multiple of `ts` \[s\].
    EstimationTs {
        /// `estimation_ts`.
        estimation_ts: f64,
        /// `ts`.
        ts: f64,
    },
    /// Negative or non-finite controller gains.
    Gains {
        /// Kp.
        kp: f64,
        /// Kd.
        kd: f64,
    },
    /// `controller.estimator` out of the `[[estimator]]` list (1-based).
    EstimatorIndex {
        /// The index given.
        index: usize,
        /// The number of `[[estimator]]` tables.
        count: usize,
    },
    /// An open-loop controller without `torques`.
    NoTorques,
    /// A key given where it has no effect (`controller.preload` without the preloaded
    /// distribution).
    Inapplicable {
        /// The key.
        key: &'static str,
        /// Where it applies.
        applies: &'static str,
    },
    /// A closed-loop scenario without `path`.
    NoPath,
    /// `newton-fdi` on a model without a redundant drive.
    NotRedundant {
        /// The method.
        method: &'static str,
        /// The model's legs.
        legs: usize,
    },
    /// The feedforward estimator without a `path`.
    NoDesired {
        /// The method.
        method: &'static str,
    },
    /// An estimator's options refused when it was built.
    Estimator {
        /// The method.
        method: &'static str,
        /// Why.
        source: Box<Error>,
    },
    /// A per-leg or per-drive list of the wrong length (`calibration.base`, ...).
    Count {
        /// The key.
        key: String,
        /// Its entries.
        got: usize,
        /// The robot's legs or drives.
        legs: usize,
        /// "entries" and "legs", or "values" and "drives".
        drives: bool,
    },
    /// `sensor.noise` negative or not finite \[rad\].
    Noise(f64),
    /// `substeps = 0`.
    Substeps,
    /// `fault.drive` out of 1..=n.
    FaultDrive {
        /// The drive given.
        drive: usize,
        /// The robot's drives.
        drives: usize,
    },
    /// A fault's time or size not finite.
    FaultValues,
    /// A fault that starts after the run's end: it would never happen.
    FaultAfterEnd {
        /// The fault's time \[s\].
        time: f64,
        /// The run's duration \[s\].
        duration: f64,
    },
}

impl core::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ScenarioError::Ts(ts) => write!(f, "ts must be positive, got {ts}"),
            ScenarioError::Duration(d) => write!(f, "duration must be non-negative, got {d}"),
            ScenarioError::Legs { plant, model } => {
                write!(f, "the plant has {plant} legs and the model {model}")
            }
            ScenarioError::EstimationTs { estimation_ts, ts } => {
                write!(f, "estimation_ts = {estimation_ts} must be a whole multiple of ts = {ts}")
            }
            ScenarioError::Gains { kp, kd } => {
                write!(f, "controller gains must be non-negative, got kp = {kp}, kd = {kd}")
            }
            ScenarioError::EstimatorIndex { index, count } => {
                write!(f, "controller.estimator = {index}: there are {count} [[estimator]] tables (1-based)")
            }
            ScenarioError::NoTorques => f.write_str("an open-loop controller needs `torques`"),
            ScenarioError::Inapplicable { key, applies } => write!(f, "`{key}` applies only {applies}"),
            ScenarioError::NoPath => f.write_str("a closed-loop scenario needs a `path`"),
            ScenarioError::NotRedundant { method, legs } => {
                write!(f, "estimator `{method}` needs a redundant robot, the model has {legs} legs")
            }
            ScenarioError::NoDesired { method } => {
                write!(f, "the {method} estimator needs the desired trajectory (a `path`)")
            }
            ScenarioError::Estimator { method, source } => write!(f, "estimator `{method}`: {source}"),
            ScenarioError::Count { key, got, legs, drives } => {
                let (what, of) = if *drives { ("values", "drives") } else { ("entries", "legs") };
                write!(f, "{key} has {got} {what}, the robot has {legs} {of}")
            }
            ScenarioError::Noise(v) => write!(f, "sensor.noise must be non-negative, got {v}"),
            ScenarioError::Substeps => f.write_str("substeps must be at least 1"),
            ScenarioError::FaultDrive { drive, drives } => {
                write!(f, "fault.drive = {drive}: the robot has drives 1 to {drives}")
            }
            ScenarioError::FaultValues => f.write_str("fault time and size must be finite"),
            ScenarioError::FaultAfterEnd { time, duration } => write!(
                f,
                "fault time = {time} s is after the run's end (duration = {duration} s): it would never happen"
            ),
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

/// An estimator option, by what it sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Opt {
    /// The sampling period Ts \[s\].
    Ts,
    /// The feedback gain K of eq. (35).
    Gain,
    /// Newton's step tolerance.
    Epsilon,
    /// Newton's iteration limit.
    MaxIterations,
    /// The feedback estimator's lead compensation.
    CompensateLead,
    /// The feedback and feedforward estimators' plausible drive step.
    MaxDriveStep,
    /// `newton-fdi`'s encoder counts per revolution.
    Counts,
    /// `newton-fdi`'s calibration tolerance.
    CalibrationTolerance,
    /// The largest condition number of J1 a good sample may have.
    MaxCondition,
}

impl Opt {
    /// The option's name in the API and the files: `max_iterations`. The command line's flag is
    /// the same words with hyphens (`--max-iterations`).
    #[must_use]
    pub const fn key(self) -> &'static str {
        match self {
            Opt::Ts => "ts",
            Opt::Gain => "gain",
            Opt::Epsilon => "epsilon",
            Opt::MaxIterations => "max_iterations",
            Opt::CompensateLead => "compensate_lead",
            Opt::MaxDriveStep => "max_drive_step",
            Opt::Counts => "counts",
            Opt::CalibrationTolerance => "calibration_tolerance",
            Opt::MaxCondition => "max_condition",
        }
    }
}

/// Why an estimator's options were refused.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum OptionError {
    /// Options given to a method that does not take them.
    NotTaken {
        /// The options (one family: Newton's two, `newton-fdi`'s two, ...).
        options: &'static [Opt],
        /// The method named.
        method: &'static str,
    },
    /// A value out of its range.
    OutOfRange {
        /// The option.
        option: Opt,
        /// Its value.
        value: f64,
    },
    /// `max_iterations = 0`.
    NoIterations,
    /// A method that needs the sampling period, without it.
    NeedsTs {
        /// The method.
        method: &'static str,
    },
    /// A per-drive gain with a number of values that is neither one nor the robot's drives.
    GainCount {
        /// Values given.
        got: usize,
        /// The robot's drives.
        drives: usize,
    },
}

impl OptionError {
    /// The message, with each option called by `name` (the API's [`Opt::key`] in `Display`).
    #[must_use]
    pub fn describe(&self, name: impl Fn(Opt) -> String) -> String {
        match self {
            OptionError::NotTaken { options, method } => {
                let names: Vec<String> = options.iter().map(|&o| name(o)).collect();
                let names = names.join(" and ");
                match options.first() {
                    Some(Opt::Epsilon) => {
                        format!("{names} are Newton's (newton, newton-x); method {method} takes neither")
                    }
                    Some(Opt::MaxDriveStep) => format!(
                        "{names} is the feedback and feedforward estimators' (method {method} solves each sample on its own; newton-fdi isolates a drive that jumps)"
                    ),
                    Some(Opt::Counts) => {
                        format!("{names} set newton-fdi's threshold; method {method} has none")
                    }
                    Some(Opt::Gain) => {
                        format!("{names} is the feedback estimator's (eq. 35); method {method} takes none")
                    }
                    Some(Opt::CompensateLead) => {
                        format!("{names} is the feedback estimator's; method {method} has no lead")
                    }
                    _ => format!("method {method} does not take {names}"),
                }
            }
            OptionError::OutOfRange { option, value } => {
                let what = match option {
                    Opt::Ts => "must be a positive number of seconds",
                    Opt::Epsilon => "must be positive",
                    Opt::MaxDriveStep => "must be a positive angle [rad]",
                    Opt::CalibrationTolerance => "must be a non-negative length [m]",
                    Opt::MaxCondition => "must be above 1 (a condition number)",
                    _ => "is out of range",
                };
                format!("{} {what}, got {value}", name(*option))
            }
            OptionError::NoIterations => format!("{} must be at least 1", name(Opt::MaxIterations)),
            OptionError::NeedsTs { method } => {
                format!("method {method} needs {}, the sampling period [s]", name(Opt::Ts))
            }
            OptionError::GainCount { got, drives } => format!(
                "{} has {got} values: give one (K = k I) or one per drive ({drives})",
                name(Opt::Gain)
            ),
        }
    }
}

impl core::fmt::Display for OptionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.describe(|o| o.key().into()))
    }
}

impl core::error::Error for OptionError {}

/// A number for a message, without float noise: 12 significant digits at most
/// (2/Ts = 200.00000000000426 reads 200).
#[must_use]
pub(crate) fn short(v: f64) -> alloc::string::String {
    let r = format!("{v:.12e}").parse::<f64>().unwrap_or(v);
    // Display writes every digit of 1e300 (or of 1e-300's zeros): such values in exponent form
    if r != 0.0 && !(1e-5..1e16).contains(&r.abs()) { format!("{r:e}") } else { format!("{r}") }
}

fn leg_prefix(leg: Option<usize>) -> String {
    leg.map_or_else(String::new, |leg| format!("leg {leg}: "))
}

/// Shorthand for results of this crate.
pub type Result<T> = core::result::Result<T, Error>;

/// Where a placed G-code program leaves the robot's reach, and the placement that put it there:
/// the numbers of [`Error::OutOfReach`], which each front end words with its own names for the
/// placement ([`OutOfReach::describe`]: the command's `--origin X,Y` and `--scale`, Python's
/// `origin=(x, y)` and `scale=`).
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfReach {
    /// The program line of the move, 1-based.
    pub line: usize,
    /// The first point of the move out of reach, in the robot frame \[m\].
    pub point: [f64; 2],
    /// Why the inverse kinematics refused it there (as a rule [`Error::Unreachable`]).
    pub cause: Error,
    /// The robot-frame position of program zero \[m\].
    pub origin: [f64; 2],
    /// The program's scale.
    pub scale: f64,
}

impl OutOfReach {
    /// "line N: the toolpath leaves the robot's workspace at (x, y) m: leg 2 would need 1.234 mm
    /// more than its arm range; place the part with ORIGIN (now ox, oy) or shrink it with SCALE
    /// (now s)", with the front end's names of the two placement settings.
    #[must_use]
    pub fn describe(&self, origin: &str, scale: &str) -> String {
        let margin = match &self.cause {
            Error::Unreachable { leg, shortfall, side, .. } => format!(
                "leg {leg} would need {:.3} mm {} its arm range",
                shortfall * 1e3,
                if *side == "beyond" { "more than" } else { "less than" }
            ),
            other => other.to_string(),
        };
        format!(
            "line {}: the toolpath leaves the robot's workspace at ({:.6}, {:.6}) m: {margin}; place the part with {origin} (now {}, {}) or shrink it with {scale} (now {})",
            self.line, self.point[0], self.point[1], self.origin[0], self.origin[1], self.scale
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kinds the errors of each domain take, as the front ends rely on them: a robot's
    /// values, a pose, an estimator's options, a plan and a simulation each have their own, and a
    /// sample wrapping an unstable plant is the simulation's.
    #[test]
    fn each_domain_has_its_kind() {
        let cases = [
            (Error::TooFewLegs { legs: 2 }, ErrorKind::Robot),
            (Error::DegeneratePlatform, ErrorKind::Robot),
            (
                Error::Unreachable {
                    leg: 1,
                    distance: 1.0,
                    shortfall: 0.1,
                    side: "beyond",
                    min_reach: 0.0,
                    max_reach: 0.9,
                },
                ErrorKind::Unreachable,
            ),
            (Error::SerialSingular { leg: 2 }, ErrorKind::Singular),
            (Error::IllConditioned { condition: 1e9, limit: 1e6 }, ErrorKind::Singular),
            (Error::SingularSystem { what: "M", consequence: "" }, ErrorKind::Numerical),
            (Error::NonFiniteInput { what: "pose" }, ErrorKind::NonFinite),
            (Error::Dimension { what: "q", got: 3, legs: 4 }, ErrorKind::Input),
            (
                Error::GainOutOfBounds { drive: 1, gain: 1e4, bound: 1e3, ts: 0.002 },
                ErrorKind::StabilityBound,
            ),
            (Error::Option(OptionError::NoIterations), ErrorKind::Estimator),
            (Error::NoTime { distance: 1.0, v_start: 0.0, v_end: 0.0 }, ErrorKind::Path),
            (Error::Scale { scale: -1.0 }, ErrorKind::Gcode),
            (Error::UnstablePlant, ErrorKind::Simulation),
            (
                Error::Sample { t: 0.0, sample: 0, segment: 1, source: Box::new(Error::UnstablePlant) },
                ErrorKind::Simulation,
            ),
            (
                Error::Sample {
                    t: 0.0,
                    sample: 0,
                    segment: 1,
                    source: Box::new(Error::SerialSingular { leg: 1 }),
                },
                ErrorKind::Path,
            ),
            (Error::Calibration(CalibrationError::NotRedundant { legs: 3 }), ErrorKind::Calibration),
        ];
        for (e, kind) in cases {
            assert_eq!(e.kind(), kind, "{e}");
        }
        let mut names: Vec<&str> = ErrorKind::ALL.iter().map(|k| k.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ErrorKind::ALL.len(), "kind names are distinct");
    }
}
