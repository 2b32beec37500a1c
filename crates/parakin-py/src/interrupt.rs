//! Ctrl-C in a long call: the code that runs with the GIL released takes it for a moment now and
//! then ([`interrupted`], every [`CHECK_EVERY`] rows or so) to let Python see a signal.

use pyo3::prelude::*;

/// Takes the GIL for a moment to let Python see a Ctrl-C (a long call checks every few thousand
/// samples, from code that runs with the GIL released).
pub(crate) fn interrupted() -> PyResult<()> {
    Python::attach(|py| py.check_signals())
}

/// Samples (rows) between two looks at Ctrl-C.
pub(crate) const CHECK_EVERY: usize = 1 << 16;
