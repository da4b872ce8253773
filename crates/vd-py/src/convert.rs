//! Type conversion between Python objects / numpy arrays and Rust values, and error mapping.
//!
//! Every array argument goes through [`array`]: it must be convertible by `numpy.asarray`, of a
//! real numeric dtype (float, signed or unsigned int; else `TypeError`), of the expected shape and
//! finite everywhere (else `vdrone.InputError`, a `ValueError`). Every message names the argument.
//! The error mapping lives in [`crate::errors`] (re-exported here for the binding files).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use numpy::ndarray::{Array1, Array2, ArrayD, Dimension, Ix1, Ix2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

pub use crate::errors::{core_err, input_err, sim_err, with_context};

/// Any array-like as an owned float64 array (checked: real dtype, finite).
pub fn array(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<ArrayD<f64>> {
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj,)).map_err(|e| {
        if e.is_instance_of::<PyTypeError>(py) {
            PyTypeError::new_err(format!("`{name}` must be array-like: {}", e.value(py)))
        } else {
            input_err(format!(
                "`{name}` is not a rectangular numeric array: {}",
                e.value(py)
            ))
        }
    })?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let dname: String = dtype.getattr("name")?.extract()?;
        return Err(PyTypeError::new_err(format!(
            "`{name}` must have a real numeric dtype (float or int), got {dname}"
        )));
    }
    let arr = arr.call_method1("astype", ("float64",))?;
    let arr = arr.cast_into::<PyArrayDyn<f64>>()?;
    let owned = arr.readonly().as_array().to_owned();
    if let Some((i, x)) = owned.indexed_iter().find(|(_, x)| !x.is_finite()) {
        let idx: Vec<String> = i.slice().iter().map(ToString::to_string).collect();
        return Err(input_err(format!(
            "`{name}[{}]` = {x} (expected a finite number)",
            idx.join(", ")
        )));
    }
    Ok(owned)
}

fn shape_str(s: &[usize]) -> String {
    let parts: Vec<String> = s.iter().map(ToString::to_string).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// A fixed-length vector argument, shape `(N,)`.
pub fn vector<const N: usize>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<[f64; N]> {
    let a = array(py, obj, name)?;
    if a.shape() != [N] {
        return Err(input_err(format!(
            "`{name}` must have shape ({N},), got {}",
            shape_str(a.shape())
        )));
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a.iter()) {
        *o = *x;
    }
    Ok(out)
}

/// A 3-vector argument.
pub fn vec3(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    Ok(Vector3::from(vector::<3>(py, obj, name)?))
}

/// A one-dimensional argument of any length `(N,)`.
pub fn series(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Array1<f64>> {
    let a = array(py, obj, name)?;
    let shape = a.shape().to_vec();
    a.into_dimensionality::<Ix1>().map_err(|_| {
        input_err(format!(
            "`{name}` must be one-dimensional (N,), got shape {}",
            shape_str(&shape)
        ))
    })
}

/// A two-dimensional argument of shape `(N, C)`.
pub fn rows<const C: usize>(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<Vec<[f64; C]>> {
    let a = array(py, obj, name)?;
    let shape = a.shape().to_vec();
    let bad = || {
        input_err(format!(
            "`{name}` must have shape (N, {C}), got {}",
            shape_str(&shape)
        ))
    };
    if shape.len() != 2 || shape[1] != C {
        return Err(bad());
    }
    let a = a.into_dimensionality::<Ix2>().map_err(|_| bad())?;
    Ok(a.outer_iter()
        .map(|r| {
            let mut out = [0.0; C];
            for (o, x) in out.iter_mut().zip(r.iter()) {
                *o = *x;
            }
            out
        })
        .collect())
}

/// Checks that every per-sample argument has `n` rows.
pub fn same_len(n: usize, name: &str, len: usize, first: &str) -> PyResult<()> {
    if len == n {
        Ok(())
    } else {
        Err(input_err(format!(
            "`{name}` has {len} samples but `{first}` has {n}"
        )))
    }
}

/// A time-step argument of a vectorised run: a float (every sample) or an `(N,)` array.
pub fn time_steps(py: Python<'_>, obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let a = array(py, obj, "dt")?;
    let out: Vec<f64> = match a.ndim() {
        0 => vec![a.iter().copied().next().unwrap_or(f64::NAN); n],
        1 => a.iter().copied().collect(),
        _ => {
            return Err(input_err(format!(
                "`dt` must be a float or have shape (N,), got {}",
                shape_str(a.shape())
            )));
        }
    };
    same_len(n, "dt", out.len(), "the first per-sample input")?;
    for (i, dt) in out.iter().enumerate() {
        check_dt(*dt).map_err(|e| with_context(py, e, &format!("sample {i}")))?;
    }
    Ok(out)
}

/// `dt` (s) must be finite and in `(0, vd_core::MAX_TIME_STEP]`.
pub fn check_dt(dt: f64) -> PyResult<()> {
    if dt.is_finite() && dt > 0.0 && dt <= vd_core::MAX_TIME_STEP {
        Ok(())
    } else {
        Err(input_err(format!(
            "`dt` = {dt} s is invalid (expected 0 < dt <= {} s)",
            vd_core::MAX_TIME_STEP
        )))
    }
}

/// An integer argument `name` in `[lo, hi]`, of any Python size: not an `int` (or a `bool`) is a
/// `TypeError`, out of range is `vdrone.InputError` naming it (never an `OverflowError`).
pub fn int_in(obj: &Bound<'_, PyAny>, name: &str, lo: u64, hi: u64) -> PyResult<u64> {
    if obj.is_instance_of::<pyo3::types::PyBool>() || !obj.is_instance_of::<pyo3::types::PyInt>() {
        return Err(PyTypeError::new_err(format!(
            "`{name}` must be an int, got {}",
            obj.get_type().name()?
        )));
    }
    if obj.lt(lo)? || obj.gt(hi)? {
        return Err(input_err(format!(
            "`{name}` = {obj} (expected {lo} <= {name} <= {hi})"
        )));
    }
    obj.extract()
}

/// A finite scalar argument.
pub fn finite(x: f64, name: &str) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(input_err(format!(
            "`{name}` = {x} (expected a finite number)"
        )))
    }
}

/// A unit quaternion `[w, x, y, z]` (norm within `vd_core::UNIT_NORM_TOLERANCE` of 1).
pub fn quaternion(q: [f64; 4], name: &str) -> PyResult<UnitQuaternion<f64>> {
    let q = Quaternion::new(q[0], q[1], q[2], q[3]);
    let n = q.norm();
    if (n - 1.0).abs() <= vd_core::UNIT_NORM_TOLERANCE {
        Ok(UnitQuaternion::new_unchecked(q))
    } else {
        Err(input_err(format!(
            "`{name}` has norm {n} (expected a unit quaternion [w, x, y, z])"
        )))
    }
}

/// `[w, x, y, z]` of a unit quaternion.
pub fn quat_array(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// A float64 numpy vector.
pub fn py_vec<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A float64 numpy `(N, C)` array from rows.
pub fn py_rows<'py, const C: usize>(py: Python<'py>, v: &[[f64; C]]) -> Bound<'py, PyArray2<f64>> {
    py_rows_owned(py, v.to_vec())
}

/// A float64 numpy `(N, C)` array that takes over the buffer of `v` (no copy).
pub fn py_rows_owned<'py, const C: usize>(
    py: Python<'py>,
    v: Vec<[f64; C]>,
) -> Bound<'py, PyArray2<f64>> {
    let n = v.len();
    Array2::from_shape_vec((n, C), v.into_flattened())
        .map(|a| a.into_pyarray(py))
        .unwrap_or_else(|_| Array2::<f64>::zeros((0, C)).into_pyarray(py))
}

/// A JSON value as a Python object (dicts, lists, floats, ints, strings, bools, None).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items: Vec<Bound<'py, PyAny>> = a
                .iter()
                .map(|x| json_to_py(py, x))
                .collect::<PyResult<_>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Any serialisable value as a Python object (through JSON).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v)
        .map_err(|e| PyValueError::new_err(format!("cannot convert to Python: {e}")))?;
    json_to_py(py, &value)
}

/// A Python dict from `key => value` pairs (each value anything `set_item` takes); `?` on error.
macro_rules! py_dict {
    ($py:expr, { $($key:literal => $value:expr),* $(,)? }) => {{
        let d = pyo3::types::PyDict::new($py);
        $( pyo3::types::PyDictMethods::set_item(&d, $key, $value)?; )*
        d
    }};
}
pub(crate) use py_dict;
