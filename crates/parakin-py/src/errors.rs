//! The exception classes of the package, all subclasses of `ParakinError(ValueError)`, and the
//! one map from the library's error kinds to them ([`kind_class`]): every error that reaches
//! Python goes through [`lib_err`] (a library error) or [`any_err`] (a reader's error).

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    parakin,
    ParakinError,
    PyValueError,
    "Any error of parakin (a ValueError): the message says what is wrong and where."
);
create_exception!(
    parakin,
    RobotError,
    ParakinError,
    "A robot that cannot be built: a robot file's mistake, an invalid geometry, an unknown name."
);
create_exception!(
    parakin,
    UnreachableError,
    ParakinError,
    "A pose out of a leg's reach, or at a leg's serial singularity."
);
create_exception!(
    parakin,
    EstimatorError,
    ParakinError,
    "An estimator that cannot be built or run: a method name, a gain, Ts, the input's shape."
);
create_exception!(
    parakin,
    PathError,
    ParakinError,
    "A path file or G-code program that cannot be planned (with its line)."
);
create_exception!(parakin, ScenarioError, ParakinError, "A scenario that cannot be read or run.");
create_exception!(
    parakin,
    CalibrationError,
    ParakinError,
    "A self-calibration that cannot be done, or whose answer would be noise."
);
create_exception!(parakin, FileError, ParakinError, "A file that cannot be read.");

/// The exception class of an error's kind: the one map from the library's kinds to Python's
/// classes.
pub(crate) fn kind_class(kind: parakin::ErrorKind) -> fn(String) -> PyErr {
    use parakin::ErrorKind as K;
    match kind {
        K::Robot => RobotError::new_err,
        K::Unreachable | K::Singular => UnreachableError::new_err,
        K::Estimator | K::StabilityBound => EstimatorError::new_err,
        K::Path | K::Gcode => PathError::new_err,
        K::Simulation => ScenarioError::new_err,
        K::Calibration => CalibrationError::new_err,
        K::File => FileError::new_err,
        _ => ParakinError::new_err,
    }
}

/// The exception class of a library error.
fn error_class(e: &parakin::Error) -> fn(String) -> PyErr {
    kind_class(e.kind())
}

/// A library error as its exception, with `context` (where) in front of its message.
pub(crate) fn lib_err(context: &str, e: &parakin::Error) -> PyErr {
    let message = if context.is_empty() { e.to_string() } else { format!("{context}: {e}") };
    error_class(e)(message)
}

/// A reader's error as one message (the command's: each cause after a `: `), its class from the
/// library error inside where there is one, else from the reader's own kind: a file that cannot
/// be read, a robot name that is neither built in nor a file, a placement of a path.
pub(crate) fn any_err(e: &parakin::files::FileError) -> PyErr {
    kind_class(e.kind())(parakin::files::message(e))
}
