//! Turning Python arguments (numpy arrays, sequences, numbers) into what the core needs,
//! with errors that name the argument and the expected shape.

use glam::Vec3;
use numpy::{PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// An array with its dtype kind (`f`, `i`, ...) and shape.
type Described<'py> = (Bound<'py, PyAny>, String, Vec<usize>);

/// numpy.asarray(obj), its dtype kind and shape.
fn as_array<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Described<'py>> {
    let np = py.import_bound("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| PyValueError::new_err(format!("{name}: cannot make an array of it: {e}")))?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    Ok((arr, kind, shape))
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}

fn dtype_name(arr: &Bound<'_, PyAny>) -> String {
    arr.getattr("dtype")
        .and_then(|d| d.str())
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A C-contiguous float32 copy (or view) of `arr`.
fn to_f32<'py>(py: Python<'py>, arr: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import_bound("numpy")?;
    let kw = PyDict::new_bound(py);
    kw.set_item("dtype", np.getattr("float32")?)?;
    np.call_method("ascontiguousarray", (arr,), Some(&kw))
}

fn require_real(arr: &Bound<'_, PyAny>, kind: &str, name: &str, expected: &str) -> PyResult<()> {
    if matches!(kind, "f" | "i" | "u") {
        Ok(())
    } else {
        Err(PyTypeError::new_err(format!(
            "{name} must be a real-valued array of shape {expected}, got dtype {}",
            dtype_name(arr)
        )))
    }
}

/// An (N, cols) array of real numbers as a contiguous float32 array.
pub fn float_rows<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let expected = format!("(N, {cols})");
    let (arr, kind, shape) = as_array(py, obj, name)?;
    require_real(&arr, &kind, name, &expected)?;
    if shape.len() != 2 || shape[1] != cols {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {expected}, got shape {}",
            shape_str(&shape)
        )));
    }
    Ok(to_f32(py, &arr)?.downcast_into::<PyArray2<f32>>()?)
}

/// An (H, W, 3) image as a contiguous float32 array.
pub fn float_image<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let expected = "(H, W, 3)";
    let (arr, kind, shape) = as_array(py, obj, name)?;
    require_real(&arr, &kind, name, expected)?;
    if shape.len() != 3 || shape[2] != 3 || shape[0] == 0 || shape[1] == 0 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {expected} with H, W >= 1, got shape {}",
            shape_str(&shape)
        )));
    }
    Ok(to_f32(py, &arr)?.downcast_into::<PyArray3<f32>>()?)
}

/// An (M, 3) array of integer vertex indices, each in [0, vertex_count).
pub fn index_rows<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    name: &str,
    vertex_count: usize,
) -> PyResult<Vec<[u32; 3]>> {
    let (arr, kind, shape) = as_array(py, obj, name)?;
    if !matches!(kind.as_str(), "i" | "u") {
        return Err(PyTypeError::new_err(format!(
            "{name} must be an integer array of shape (M, 3), got dtype {}",
            dtype_name(&arr)
        )));
    }
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (M, 3), got shape {}",
            shape_str(&shape)
        )));
    }
    let np = py.import_bound("numpy")?;
    let kw = PyDict::new_bound(py);
    kw.set_item("dtype", np.getattr("int64")?)?;
    let arr = np
        .call_method("ascontiguousarray", (arr,), Some(&kw))?
        .downcast_into::<PyArray2<i64>>()?;
    let ro = arr.readonly();
    let flat = ro.as_slice()?;
    if let Some(pos) = flat.iter().position(|&k| k < 0 || k as u64 >= vertex_count as u64) {
        return Err(PyValueError::new_err(format!(
            "{name}[{}, {}] = {} is out of range for {vertex_count} vertices",
            pos / 3,
            pos % 3,
            flat[pos]
        )));
    }
    Ok(flat
        .chunks_exact(3)
        .map(|c| [c[0] as u32, c[1] as u32, c[2] as u32])
        .collect())
}

/// Three finite numbers (a tuple, list or array of shape (3,)).
pub fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    let py = obj.py();
    let (arr, kind, shape) = as_array(py, obj, name)?;
    require_real(&arr, &kind, name, "(3,)")?;
    if shape != [3] {
        return Err(PyValueError::new_err(format!(
            "{name} must be 3 numbers (shape (3,)), got shape {}",
            shape_str(&shape)
        )));
    }
    let v: Vec<f64> = arr.call_method0("tolist")?.extract()?;
    let v = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
    if !v.is_finite() {
        return Err(PyValueError::new_err(format!("{name} must be finite, got {v}")));
    }
    Ok(v)
}

/// An RGB colour: three finite non-negative numbers, or one (a grey).
pub fn color(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    let c = if let Ok(x) = obj.extract::<f32>() {
        Vec3::splat(x)
    } else {
        vec3(obj, name)?
    };
    if !(c.is_finite() && c.min_element() >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "{name} must be finite and non-negative, got {c}"
        )));
    }
    Ok(c)
}

/// A per-ray limit: one number for all rays, or one per ray.
pub enum PerRay {
    Scalar(f32),
    Array(Vec<f32>),
}

impl PerRay {
    #[inline]
    pub fn get(&self, i: usize) -> f32 {
        match self {
            PerRay::Scalar(t) => *t,
            PerRay::Array(v) => v[i],
        }
    }
}

/// `t_max`: None (infinity), a number, or an (N,) array. NaN is rejected.
pub fn per_ray(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<PerRay> {
    if obj.is_none() {
        return Ok(PerRay::Scalar(f32::INFINITY));
    }
    if let Ok(t) = obj.extract::<f32>() {
        if t.is_nan() {
            return Err(PyValueError::new_err(format!("{name} must not be NaN")));
        }
        return Ok(PerRay::Scalar(t));
    }
    let (arr, kind, shape) = as_array(py, obj, name)?;
    require_real(&arr, &kind, name, "(N,)")?;
    if shape != [n] {
        return Err(PyValueError::new_err(format!(
            "{name} must be a number or have shape ({n},), got shape {}",
            shape_str(&shape)
        )));
    }
    let v: Vec<f32> = to_f32(py, &arr)?.call_method0("tolist")?.extract()?;
    if v.iter().any(|t| t.is_nan()) {
        return Err(PyValueError::new_err(format!("{name} must not contain NaN")));
    }
    Ok(PerRay::Array(v))
}

/// (N, 3) rows read in place: a C-contiguous float32 or float64 array is used through a
/// numpy view, without a copy; anything else is converted to float32 first.
pub enum Rows<'py> {
    F32(numpy::PyReadonlyArray2<'py, f32>),
    F64(numpy::PyReadonlyArray2<'py, f64>),
}

/// The rows' numbers, borrowed (Send: usable with the GIL released).
#[derive(Clone, Copy)]
pub enum RowSlice<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
}

impl RowSlice<'_> {
    pub fn len(&self) -> usize {
        match self {
            RowSlice::F32(s) => s.len() / 3,
            RowSlice::F64(s) => s.len() / 3,
        }
    }

    #[inline]
    pub fn row(&self, i: usize) -> Vec3 {
        match self {
            RowSlice::F32(s) => Vec3::from_slice(&s[3 * i..3 * i + 3]),
            RowSlice::F64(s) => Vec3::new(s[3 * i] as f32, s[3 * i + 1] as f32, s[3 * i + 2] as f32),
        }
    }
}

impl Rows<'_> {
    pub fn rows(&self) -> usize {
        use numpy::PyUntypedArrayMethods;
        match self {
            Rows::F32(a) => a.shape()[0],
            Rows::F64(a) => a.shape()[0],
        }
    }

    pub fn slice(&self) -> PyResult<RowSlice<'_>> {
        Ok(match self {
            Rows::F32(a) => RowSlice::F32(a.as_slice()?),
            Rows::F64(a) => RowSlice::F64(a.as_slice()?),
        })
    }
}

/// An (N, 3) array of ray origins or directions, without a copy where the layout allows.
pub fn ray_rows<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Rows<'py>> {
    use numpy::PyUntypedArrayMethods;
    if let Ok(a) = obj.downcast::<PyArray2<f32>>() {
        if a.is_c_contiguous() && a.shape()[1] == 3 {
            return Ok(Rows::F32(a.readonly()));
        }
    }
    if let Ok(a) = obj.downcast::<PyArray2<f64>>() {
        if a.is_c_contiguous() && a.shape()[1] == 3 {
            return Ok(Rows::F64(a.readonly()));
        }
    }
    Ok(Rows::F32(float_rows(py, obj, name, 3)?.readonly()))
}

/// A 4x4 (last row 0, 0, 0, 1) or 3x4 affine transform, rows first.
pub fn affine(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<glam::Affine3A> {
    let (arr, kind, shape) = as_array(py, obj, name)?;
    require_real(&arr, &kind, name, "(4, 4) or (3, 4)")?;
    if !(shape == [4, 4] || shape == [3, 4]) {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (4, 4) or (3, 4), got shape {}",
            shape_str(&shape)
        )));
    }
    let rows: Vec<Vec<f64>> = arr.call_method0("tolist")?.extract()?;
    if rows.len() == 4 && rows[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(PyValueError::new_err(format!(
            "{name}: the last row must be (0, 0, 0, 1) (an affine transform)"
        )));
    }
    let r = |i: usize, j: usize| rows[i][j] as f32;
    let m = glam::Affine3A::from_cols_array(&[
        r(0, 0),
        r(1, 0),
        r(2, 0),
        r(0, 1),
        r(1, 1),
        r(2, 1),
        r(0, 2),
        r(1, 2),
        r(2, 2),
        r(0, 3),
        r(1, 3),
        r(2, 3),
    ]);
    if !m.is_finite() {
        return Err(PyValueError::new_err(format!("{name} must be finite")));
    }
    Ok(m)
}
