//! The native part of the Python package `parakin` (module `parakin._parakin`; the package's
//! `__init__.py` re-exports it and adds the pandas conversion of `plan`).
//!
//! Every array call converts its input once (any array-like of numbers), runs the library over
//! the whole array in Rust with the GIL released (inverse kinematics and the workspace map on
//! every core, the estimators' recursions in order) and hands the result to NumPy without a copy.
//! Errors are Python exceptions, all subclasses of `ParakinError(ValueError)`, carrying the
//! library's messages; nothing here panics on a user's input.
//!
//! The files, one job each: `robot.rs` the `Robot` class; `estimator/` direct kinematics (the
//! options, the `Estimator` class, and `fk.rs` the run of `Robot.fk` over a log); `labels.rs`
//! the status strings; `plan.rs` and `simulate.rs` the native parts of `parakin.plan` and
//! `parakin.simulate`; `errors.rs` the exception classes and the map from the library's error
//! kinds; `arrays.rs` the array arguments and results; `interrupt.rs` Ctrl-C in a long call.

mod arrays;
mod errors;
mod estimator;
mod interrupt;
mod labels;
mod plan;
mod robot;
mod simulate;

use numpy::PyArray1;
use pyo3::prelude::*;

use parakin::direct::Method;

use crate::errors::{
    CalibrationError, EstimatorError, FileError, ParakinError, PathError, RobotError, ScenarioError,
    UnreachableError,
};
use crate::estimator::Estimator;
use crate::estimator::fk::_time_rust_fk;
use crate::plan::_plan;
use crate::robot::Robot;
use crate::simulate::_simulate;

/// The native module `parakin._parakin`.
#[pymodule]
fn _parakin(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // NumPy's C API is fetched here, at import, not inside the first call that returns an array
    // (where a Ctrl-C arriving meanwhile would turn into a panic)
    let _ = PyArray1::<f64>::zeros(py, 0, false);
    m.add_class::<Robot>()?;
    m.add_class::<Estimator>()?;
    m.add_function(wrap_pyfunction!(_plan, m)?)?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(_time_rust_fk, m)?)?;
    m.add("ParakinError", py.get_type::<ParakinError>())?;
    m.add("RobotError", py.get_type::<RobotError>())?;
    m.add("UnreachableError", py.get_type::<UnreachableError>())?;
    m.add("EstimatorError", py.get_type::<EstimatorError>())?;
    m.add("PathError", py.get_type::<PathError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("CalibrationError", py.get_type::<CalibrationError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    m.add("METHODS", Method::ALL.iter().map(|m| m.name()).collect::<Vec<_>>())?;
    // plan's max_samples and simulate's max_periods default to the library's one budget
    m.add("SAMPLE_BUDGET", parakin::trajectory::SAMPLE_BUDGET)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
