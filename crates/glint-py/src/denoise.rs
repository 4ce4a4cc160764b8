//! `glint.denoise(color, albedo, normal)` and `glint.render(..., denoise=True)`: Open Image
//! Denoise through glint-denoise, the very functions `glint render --denoise` calls, so
//! that Python and the command line give the same floats for the same inputs.

use glint_core::film::{Accumulator, Film};
use glint_core::integrator::Integrator;
use glint_denoise::{DenoiseError, Inputs};
use numpy::PyArray3;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// A denoiser error as Python's exception: bad arrays are a ValueError, a missing library
/// or an OIDN failure a RuntimeError (with OIDN's message, or how to get the library).
fn error(e: DenoiseError) -> PyErr {
    match e {
        DenoiseError::BadInput(_) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// Whether a render denoises: `asked` (None: the scene file's `denoise`). A tile of the
/// image (a window) is never denoised on its own, which would leave seams between tiles:
/// asking for it is an error, and the scene file's setting does not apply.
pub fn choice(asked: Option<bool>, scene: bool, window: bool) -> PyResult<bool> {
    match (asked, window) {
        (Some(true), true) => Err(PyValueError::new_err(
            "denoise=True with a window: denoise the assembled image instead (glint.denoise), \
             since tiles denoised one by one would show seams",
        )),
        (None, true) => Ok(false),
        (asked, _) => Ok(asked.unwrap_or(scene)),
    }
}

/// Fails, before a render, if the OIDN library cannot be loaded.
pub fn check_available() -> PyResult<()> {
    glint_denoise::available().map_err(error)
}

/// The render in `acc`, denoised (see `glint_denoise::denoise_render`), without the GIL.
pub fn render(py: Python<'_>, acc: &Accumulator, integrator: Integrator) -> PyResult<Film> {
    py.allow_threads(|| glint_denoise::denoise_render(acc, integrator))
        .map_err(error)
}

/// An image as (W, H, pixels), as `crate::image_rows` reads it.
type Rows = (u32, u32, Vec<[f32; 3]>);

/// An optional guide image (albedo or normal).
fn guide<'py>(py: Python<'py>, image: Option<&Bound<'py, PyAny>>) -> PyResult<Option<Rows>> {
    image.map(|a| crate::image_rows(py, a)).transpose()
}

/// Denoises an (H, W, 3) linear RGB image with OIDN, guided by albedo and normal images of
/// the same size when given (`glint.denoise`).
#[pyfunction]
#[pyo3(signature = (color, albedo = None, normal = None))]
pub fn _denoise<'py>(
    py: Python<'py>,
    color: &Bound<'py, PyAny>,
    albedo: Option<&Bound<'py, PyAny>>,
    normal: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let (width, height, color) = crate::image_rows(py, color)?;
    let (albedo, normal) = (guide(py, albedo)?, guide(py, normal)?);
    for (name, g) in [("albedo", &albedo), ("normal", &normal)] {
        if let Some((w, h, _)) = g {
            if (*w, *h) != (width, height) {
                return Err(PyValueError::new_err(format!(
                    "the {name} image is {h}x{w} but the color image is {height}x{width} (H x W): they must match"
                )));
            }
        }
    }
    let inputs = Inputs {
        width,
        height,
        color: &color,
        albedo: albedo.as_ref().map(|g| &g.2[..]),
        normal: normal.as_ref().map(|g| &g.2[..]),
    };
    let pixels = py.allow_threads(|| glint_denoise::denoise(&inputs)).map_err(error)?;
    crate::render::image(py, Film { width, height, pixels })
}
