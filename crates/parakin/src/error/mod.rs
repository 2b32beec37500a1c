//! The library's errors, one enum per domain, each with its kind.
//!
//! [`Error`] is what the library's functions return: one variant per domain (the model, the
//! kinematics, an argument, the direct kinematics, planning, G-code, the simulation,
//! self-calibration), each holding that domain's enum with typed fields. [`Error::kind`] gives
//! the [`ErrorKind`] by which every front end words and codes an error, mapped once in each (the
//! command's exit codes, Python's exception classes, the C status codes). The errors sit below
//! every domain (layer 1), so that one domain's error can carry a lower one's as its cause (a
//! sample of a plan that a leg cannot reach).

#[allow(unused_imports)]
use crate::prelude::*;
use thiserror::Error;

mod calibration;
mod direct;
mod gcode;
mod input;
mod kinematics;
mod model;
mod plan;
mod readable;
mod simulation;
mod syntax;

pub use calibration::{CalibrationError, SampleFault};
pub use direct::{DirectError, Opt, OptionError};
pub use gcode::GcodeError;
#[cfg(feature = "std")]
pub use gcode::RefusedLine;
pub use input::InputError;
pub use kinematics::KinematicsError;
pub use model::ModelError;
pub use plan::{GeometryError, PlanError, Refusal, SegmentFault};
pub use readable::Readable;
pub use simulation::{ScenarioError, SimulationError};
pub use syntax::{Place, SyntaxError, SyntaxFault};

/// Everything that can go wrong in `parakin`, by domain, with the numbers that explain it.
///
/// Solver outcomes (Newton not converging, an estimator rejecting a sample) are not errors: they are
/// reported as a [`Status`](crate::direct::Status). Errors are for inputs that cannot be used at all.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A robot that is not valid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A pose the kinematics cannot take.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// An argument of the wrong shape, value or name.
    #[error(transparent)]
    Input(#[from] InputError),
    /// An estimator that cannot be built.
    #[error(transparent)]
    Direct(#[from] DirectError),
    /// A path or trajectory that cannot be planned.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A G-code program that cannot be followed or placed.
    #[error(transparent)]
    Gcode(#[from] GcodeError),
    /// A simulation that cannot run.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// A self-calibration that cannot be done, or whose answer would be noise.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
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
    /// The error's kind (its domain, and within a domain what the front ends tell apart), by
    /// which front ends word and code it.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::Model(e) => e.kind(),
            Error::Kinematics(e) => e.kind(),
            Error::Input(e) => e.kind(),
            Error::Direct(e) => e.kind(),
            Error::Plan(e) => e.kind(),
            Error::Gcode(e) => e.kind(),
            Error::Simulation(e) => e.kind(),
            Error::Calibration(e) => e.kind(),
        }
    }
}

impl From<OptionError> for Error {
    fn from(e: OptionError) -> Self {
        Error::Direct(DirectError::Option(e))
    }
}

/// A number for a message, without float noise: 12 significant digits at most
/// (2/Ts = 200.00000000000426 reads 200).
#[must_use]
pub(crate) fn short(v: f64) -> alloc::string::String {
    let r = format!("{v:.12e}").parse::<f64>().unwrap_or(v);
    // Display writes every digit of 1e300 (or of 1e-300's zeros): such values in exponent form
    if r != 0.0 && !(1e-5..1e16).contains(&r.abs()) { format!("{r:e}") } else { format!("{r}") }
}

pub(crate) fn leg_prefix(leg: Option<usize>) -> String {
    leg.map_or_else(String::new, |leg| format!("leg {leg}: "))
}

/// Shorthand for results of this crate.
pub type Result<T> = core::result::Result<T, Error>;

/// Where a placed G-code program leaves the robot's reach, and the placement that put it there:
/// the numbers of [`GcodeError::OutOfReach`], which each front end words with its own names for the
/// placement ([`OutOfReach::describe`]: the command's `--origin X,Y` and `--scale`, Python's
/// `origin=(x, y)` and `scale=`).
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfReach {
    /// The program line of the move, 1-based.
    pub line: usize,
    /// The first point of the move out of reach, in the robot frame \[m\].
    pub point: [f64; 2],
    /// Why the inverse kinematics refused it there (as a rule [`KinematicsError::Unreachable`]).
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
            Error::Kinematics(KinematicsError::Unreachable { leg, shortfall, side, .. }) => format!(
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
            (Error::Model(ModelError::TooFewLegs { legs: 2 }), ErrorKind::Robot),
            (Error::Model(ModelError::DegeneratePlatform), ErrorKind::Robot),
            (
                Error::Kinematics(KinematicsError::Unreachable {
                    leg: 1,
                    distance: 1.0,
                    shortfall: 0.1,
                    side: "beyond",
                    min_reach: 0.0,
                    max_reach: 0.9,
                }),
                ErrorKind::Unreachable,
            ),
            (Error::Kinematics(KinematicsError::SerialSingular { leg: 2 }), ErrorKind::Singular),
            (
                Error::Kinematics(KinematicsError::IllConditioned { condition: 1e9, limit: 1e6 }),
                ErrorKind::Singular,
            ),
            (
                Error::Kinematics(KinematicsError::SingularSystem { what: "M", consequence: "" }),
                ErrorKind::Numerical,
            ),
            (Error::Input(InputError::NonFiniteInput { what: "pose" }), ErrorKind::NonFinite),
            (Error::Input(InputError::Dimension { what: "q", got: 3, legs: 4 }), ErrorKind::Input),
            (
                Error::Direct(DirectError::GainOutOfBounds { drive: 1, gain: 1e4, bound: 1e3, ts: 0.002 }),
                ErrorKind::StabilityBound,
            ),
            (Error::Direct(DirectError::Option(OptionError::NoIterations)), ErrorKind::Estimator),
            (Error::Plan(PlanError::NoTime { distance: 1.0, v_start: 0.0, v_end: 0.0 }), ErrorKind::Path),
            (Error::Gcode(GcodeError::Scale { scale: -1.0 }), ErrorKind::Gcode),
            (Error::Simulation(SimulationError::UnstablePlant), ErrorKind::Simulation),
            (
                Error::Plan(PlanError::Sample {
                    t: 0.0,
                    sample: 0,
                    segment: 1,
                    source: Box::new(Error::Simulation(SimulationError::UnstablePlant)),
                }),
                ErrorKind::Simulation,
            ),
            (
                Error::Plan(PlanError::Sample {
                    t: 0.0,
                    sample: 0,
                    segment: 1,
                    source: Box::new(Error::Kinematics(KinematicsError::SerialSingular { leg: 1 })),
                }),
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
