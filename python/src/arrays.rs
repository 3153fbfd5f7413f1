//! NumPy in and out: fixed-size float vectors and matrices of any array-like argument, each
//! refused with a message that names the argument and the shape it needs.

use nalgebra::DMatrix;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// `value` (a NumPy array, list, tuple, ...) as `N` floats; else a ValueError naming `what`.
pub fn floats<const N: usize>(value: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; N]> {
    let wrong = || {
        let shown = value.repr().map(|r| r.to_string()).unwrap_or_default();
        PyValueError::new_err(format!("{what} must be {N} floats, got {shown}"))
    };
    let array: PyArrayLike1<'_, f64, AllowTypeChange> = value.extract().map_err(|_| wrong())?;
    let view = array.as_array();
    if view.len() != N {
        return Err(wrong());
    }
    Ok(std::array::from_fn(|i| view[i]))
}

/// `value` as `N` floats, or `default` when it is None.
pub fn floats_or<const N: usize>(
    value: Option<&Bound<'_, PyAny>>,
    what: &str,
    default: [f64; N],
) -> PyResult<[f64; N]> {
    value.map_or(Ok(default), |v| floats(v, what))
}

/// `value` as a matrix of any shape; else a ValueError naming `what`.
pub fn matrix(value: &Bound<'_, PyAny>, what: &str) -> PyResult<DMatrix<f64>> {
    let array: PyArrayLike2<'_, f64, AllowTypeChange> = value
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{what} must be a 2-D array of floats")))?;
    let view = array.as_array();
    let (rows, cols) = view.dim();
    Ok(DMatrix::from_fn(rows, cols, |i, j| view[(i, j)]))
}

/// A 1-D array of `values`.
pub fn vector<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, values)
}

/// A 2-D array of any nalgebra matrix, row by row.
pub fn rows<'py, R, C, S>(
    py: Python<'py>,
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Bound<'py, PyArray2<f64>>
where
    R: nalgebra::Dim,
    C: nalgebra::Dim,
    S: nalgebra::RawStorage<f64, R, C>,
{
    let (n, k) = m.shape();
    let flat: Vec<f64> = (0..n).flat_map(|i| (0..k).map(move |j| m[(i, j)])).collect();
    PyArray1::from_vec(py, flat).reshape([n, k]).expect("n * k values")
}
