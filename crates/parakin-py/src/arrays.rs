//! Array arguments in and arrays out: any array-like of real numbers as float64 values
//! ([`numbers`]) checked for its shape ([`rows_of`], [`rows_view`]), one pose or one row
//! ([`pose_of`], [`vector_of`]), a count in its range ([`count_arg`]), and the NumPy arrays the
//! calls return ([`to_array`]).

use numpy::ndarray::{Array1, Array2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArrayDescrMethods, PyArrayLikeDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use parakin::Pose;

use crate::errors::ParakinError;

/// An array argument as NumPy float64 values: any array-like of real numbers (an ndarray of
/// bools, integers or floats, nested lists or tuples, a pandas frame), without a copy for a
/// float64 array. A string, None, a complex number, an object or rows of different lengths is
/// refused with an error naming `what` (NumPy would cast complex values and strings of digits
/// silently, and say nothing of which argument was wrong).
pub(crate) fn numbers<'py>(
    what: &str,
    value: &Bound<'py, PyAny>,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    let refuse =
        |got: String| ParakinError::new_err(format!("{what} must be an array of real numbers, got {got}"));
    let type_name = || value.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
    if value.is_none() {
        return Err(refuse("None".into()));
    }
    let given = value.cast::<PyUntypedArray>().ok().cloned();
    let was_array = given.is_some();
    let array = match given {
        Some(a) => a,
        None => {
            let asarray = value.py().import("numpy")?.getattr("asarray")?;
            let converted = asarray.call1((value,)).map_err(|e| {
                // (a Ctrl-C or a MemoryError while NumPy converts is that, not a wrong argument)
                if !(e.is_instance_of::<PyValueError>(value.py())
                    || e.is_instance_of::<pyo3::exceptions::PyTypeError>(value.py()))
                {
                    e
                } else if e.value(value.py()).to_string().contains("inhomogeneous") {
                    refuse("rows of different lengths".into())
                } else {
                    refuse(format!("{} ({e})", type_name()))
                }
            })?;
            converted.cast_into::<PyUntypedArray>().map_err(|_| refuse(type_name()))?
        }
    };
    let dtype = array.dtype();
    // an object array of numbers (a pandas frame with a nullable Int64 column, an integer above
    // 2^63) is cast as NumPy casts it; one holding None or other objects is refused below
    if dtype.kind() == b'O' {
        // (NumPy would read None as NaN: a missing value is refused, not made a silent NaN)
        let mut items = array.call_method0("ravel")?.try_iter()?;
        if !items.any(|v| v.is_ok_and(|v| v.is_none()))
            && let Ok(cast) = array.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>()
        {
            return Ok(cast);
        }
    }
    if !matches!(dtype.kind(), b'b' | b'i' | b'u' | b'f') {
        let held = match dtype.kind() {
            b'U' | b'S' => "strings".to_owned(),
            b'c' => "complex numbers".to_owned(),
            b'O' => "objects (None, or rows of different lengths?)".to_owned(),
            _ => dtype.getattr("name").map_or_else(|_| "?".into(), |n| format!("{n} values")),
        };
        return Err(refuse(if was_array {
            format!("an array of {held}")
        } else if array.ndim() == 0 {
            type_name()
        } else {
            format!("a {} of {held}", type_name())
        }));
    }
    array.extract().map_err(|e| refuse(format!("{} ({e})", type_name())))
}

/// An input array as contiguous f64 values with its shape, checked to be (N, width) — or
/// (width,), one row, when `single` allows it. Returns (values, rows, was a single row).
pub(crate) fn rows_of(
    what: &str,
    value: &Bound<'_, PyAny>,
    width: usize,
    columns: &str,
) -> PyResult<(Vec<f64>, usize, bool)> {
    let (array, rows, single) = rows_view(what, value, width, columns)?;
    Ok((values_of(&array), rows, single))
}

/// [`rows_of`] without the copy: the array (NumPy's own where it is already float64), its rows
/// and whether it was a single row.
pub(crate) fn rows_view<'py>(
    what: &str,
    value: &Bound<'py, PyAny>,
    width: usize,
    columns: &str,
) -> PyResult<(PyArrayLikeDyn<'py, f64, AllowTypeChange>, usize, bool)> {
    let array = numbers(what, value)?;
    let shape = array.shape().to_vec();
    let (rows, single) = match shape.as_slice() {
        [w] if *w == width => (1, true),
        [r, w] if *w == width => (*r, false),
        _ => {
            return Err(ParakinError::new_err(format!(
                "{what} must be an (N, {width}) array ({columns} per row) or one row of {width}, got shape {shape:?}"
            )));
        }
    };
    Ok((array, rows, single))
}

/// The values of an array by rows: a C-ordered array is one copy of memory; any other layout
/// (Fortran order, strides) is walked in its logical order. (`as_slice` alone would also take a
/// Fortran-ordered array, in its memory order: column by column.) One core: rayon's workers,
/// which keep spinning for a while after a job, took a core from the estimator's run that
/// follows (measured: the call 1.5-1.8x the run instead of 1.2-1.3x).
pub(crate) fn values_of(array: &PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> Vec<f64> {
    match c_ordered(array) {
        Some(v) => v.to_vec(),
        None => array.as_array().iter().copied().collect(),
    }
}

/// The array's values in place where it is C-ordered (its memory is its rows).
pub(crate) fn c_ordered<'a>(array: &'a PyArrayLikeDyn<'_, f64, AllowTypeChange>) -> Option<&'a [f64]> {
    array.as_slice().ok().filter(|_| array.is_c_contiguous())
}

/// A count argument in `lo..=hi`, as an i64 (so that a negative or huge value is this error,
/// not Python's OverflowError).
pub(crate) fn count_arg(what: &str, value: i64, lo: i64, hi: i64) -> PyResult<u32> {
    if (lo..=hi).contains(&value) {
        Ok(value as u32)
    } else {
        Err(ParakinError::new_err(format!("{what} must be between {lo} and {hi}, got {value}")))
    }
}

/// The first row whose values are not all finite, and its column.
pub(crate) fn first_non_finite(values: &[f64], width: usize) -> Option<(usize, usize)> {
    values.iter().position(|v| !v.is_finite()).map(|i| (i / width, i % width))
}

pub(crate) fn pose_of(what: &str, p: &Bound<'_, PyAny>) -> PyResult<Pose> {
    let (v, _, single) = rows_of(what, p, 3, "x [m], y [m], psi [rad]")?;
    if !single {
        return Err(ParakinError::new_err(format!(
            "{what} must be one pose (x, y, psi), got an array of poses"
        )));
    }
    if let Some((_, c)) = first_non_finite(&v, 3) {
        return Err(ParakinError::new_err(format!(
            "{what}: {} is not finite ({})",
            ["x", "y", "psi"][c],
            v[c]
        )));
    }
    Ok(Pose::new(v[0], v[1], v[2]))
}

pub(crate) fn vector_of(what: &str, p: &Bound<'_, PyAny>, n: usize, names: &str) -> PyResult<Vec<f64>> {
    let (v, _, single) = rows_of(what, p, n, names)?;
    if !single {
        return Err(ParakinError::new_err(format!(
            "{what} must be one row of {n} values, got an array of rows"
        )));
    }
    if let Some((_, c)) = first_non_finite(&v, n) {
        return Err(ParakinError::new_err(format!("{what}: value {} is not finite ({})", c + 1, v[c])));
    }
    Ok(v)
}

/// An (rows, cols) NumPy array (or a (cols,) one for a single row) owning `values`.
pub(crate) fn to_array<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    rows: usize,
    cols: usize,
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if single {
        return Ok(Array1::from_vec(values).into_pyarray(py).into_any());
    }
    // the length is rows * cols by construction; were it not, this says so instead of guessing
    let len = values.len();
    Array2::from_shape_vec((rows, cols), values)
        .map(|a| a.into_pyarray(py).into_any())
        .map_err(|_| ParakinError::new_err(format!("internal: {len} values for a ({rows}, {cols}) array")))
}
