//! NumPy arrays in and out: float64 conversion with shape checks, (rows,
//! cols) arrays from row-major values, ValueError for bad input.

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use piola::dim::Vector;

/// A ValueError with this message.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// `obj` as a C-contiguous float64 array (any sequence NumPy accepts).
pub fn float_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    let np = py.import("numpy")?;
    let array = np
        .call_method1("ascontiguousarray", (obj, "float64"))
        .map_err(|e| value_error(format!("{what}: not an array of numbers ({e})")))?;
    let array = array.cast_into::<PyArrayDyn<f64>>()?;
    Ok(array.readonly())
}

/// A (rows, cols) float64 array from row-major values.
pub fn matrix<'py>(
    py: Python<'py>,
    values: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, values).reshape(vec![rows, cols])
}

pub fn flatten<const D: usize>(vs: &[Vector<D>]) -> Vec<f64> {
    vs.iter().flat_map(|v| v.iter().copied()).collect()
}

/// Reads an (n, D) array into `target` (n = its length).
/// One vector of shape (D,), finite, into `target`.
pub fn assign_vector<const D: usize>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    target: &mut Vector<D>,
    what: &str,
) -> PyResult<()> {
    let array = float_array(py, obj, what)?;
    let shape = array.shape().to_vec();
    if shape != [D] {
        return Err(value_error(format!(
            "{what}: shape {shape:?}, expected ({D},)"
        )));
    }
    let values = array.as_slice()?;
    if let Some(bad) = values.iter().find(|x| !x.is_finite()) {
        return Err(value_error(format!("{what}: value {bad} is not finite")));
    }
    *target = Vector::<D>::from_column_slice(values);
    Ok(())
}

pub fn assign_vectors<const D: usize>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    target: &mut [Vector<D>],
    what: &str,
) -> PyResult<()> {
    let array = float_array(py, obj, what)?;
    let shape = array.shape().to_vec();
    if shape != [target.len(), D] {
        return Err(value_error(format!(
            "{what}: shape {shape:?}, expected ({}, {D})",
            target.len()
        )));
    }
    let values = array.as_slice()?;
    if let Some(bad) = values.iter().position(|x| !x.is_finite()) {
        return Err(value_error(format!(
            "{what}: value {} at node {} is not finite",
            values[bad],
            bad / D
        )));
    }
    for (v, chunk) in target.iter_mut().zip(values.chunks_exact(D)) {
        *v = Vector::<D>::from_column_slice(chunk);
    }
    Ok(())
}
