//! NumPy arrays in and out: float64 arrays (or anything `numpy.asarray` turns into one)
//! checked for shape, and nalgebra values written out as new float64 arrays.

use nalgebra::{SMatrix, SVector};
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A vector argument: a float64 array is read in place, anything else is converted.
pub type ArrayIn1<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;
/// A matrix argument (one row per sample).
pub type ArrayIn2<'py> = PyArrayLike2<'py, f64, AllowTypeChange>;

/// The `N` values of `a`; `name` and `layout` (e.g. `"q1..q7"`) go into the error.
pub fn vector<const N: usize>(a: &ArrayIn1<'_>, name: &str, layout: &str) -> PyResult<SVector<f64, N>> {
    let view = a.as_array();
    if view.len() != N {
        return Err(PyValueError::new_err(format!(
            "{name} must have {N} values ({layout}), got {}",
            view.len()
        )));
    }
    Ok(match view.as_slice() {
        Some(s) => SVector::from_column_slice(s),
        None => SVector::from_iterator(view.iter().copied()),
    })
}

/// Rows of an `(n, N)` matrix argument as vectors.
pub fn rows<const N: usize>(a: &ArrayIn2<'_>, name: &str, layout: &str) -> PyResult<Vec<SVector<f64, N>>> {
    let view = a.as_array();
    if view.ncols() != N {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, {N}) ({layout} per row), got ({}, {})",
            view.nrows(),
            view.ncols()
        )));
    }
    Ok(view.rows().into_iter().map(|r| SVector::from_iterator(r.iter().copied())).collect())
}

/// A new 1-D float64 array.
pub fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new row-major float64 array of a nalgebra matrix.
pub fn matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A new `(n, N)` float64 array, one vector per row.
pub fn stack<'py, const N: usize>(py: Python<'py>, rows: &[SVector<f64, N>]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flat_map(|r| r.iter().copied()).collect();
    Array2::from_shape_vec((rows.len(), N), flat).expect("n rows of N values").into_pyarray(py)
}

/// A JSON value as plain Python objects (dict, list, str, float, int, bool, None).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, json_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}
