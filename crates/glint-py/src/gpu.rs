//! `glint.render(..., device="gpu")`: the render goes through glint-gpu's `render_checked`,
//! the function `glint render --device gpu` calls, with the camera and settings from the same
//! shared settings layer as on the CPU. What the GPU path does not take is refused by name,
//! with the wording the command line uses (`glint_gpu::option_refusal`, and glint-gpu's own
//! refusals of scene features).

use glint_core::camera::Camera;
use glint_core::render::RenderSettings;
use glint_core::scene::Scene;
use glint_gpu::GpuError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Instant;

pyo3::create_exception!(
    glint,
    GpuUnsupportedError,
    PyValueError,
    "The GPU path tracer does not implement something the render needs (a scene feature, a \
     setting or an option of glint.render): the message names it and what uses it, as \
     `glint render --device gpu` says it. Render with device=\"cpu\" instead."
);

pyo3::create_exception!(
    glint,
    GpuUnavailableError,
    PyRuntimeError,
    "No GPU to render on: wgpu found no adapter (the message says how to get one), or the \
     adapter could not run the kernel."
);

/// Where `glint.render` runs, from its `device` argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Device {
    Cpu,
    Gpu,
}

impl Device {
    pub fn parse(name: &str) -> PyResult<Device> {
        match name {
            "cpu" => Ok(Device::Cpu),
            "gpu" => Ok(Device::Gpu),
            other => Err(PyValueError::new_err(format!(
                "device: expected \"cpu\" or \"gpu\", found {other:?}"
            ))),
        }
    }
}

/// The options of `glint.render` the GPU path does not take, on: the first is refused by
/// name (a `GpuUnsupportedError`).
pub fn refuse_options(options: &[(&str, bool)]) -> PyResult<()> {
    match options.iter().find(|(_, on)| *on) {
        Some((option, _)) => Err(GpuUnsupportedError::new_err(glint_gpu::option_refusal(
            "device=\"gpu\"",
            option,
            "device=\"cpu\"",
        ))),
        None => Ok(()),
    }
}

fn error(e: GpuError) -> PyErr {
    match e {
        GpuError::Unsupported(_) => GpuUnsupportedError::new_err(e.to_string()),
        GpuError::Settings(_) => PyValueError::new_err(e.to_string()),
        GpuError::NoAdapter(_) | GpuError::Device(_) | GpuError::Kernel(_) => {
            GpuUnavailableError::new_err(e.to_string())
        }
    }
}

/// Renders on the GPU, the GIL released meanwhile. The result has the keys of the CPU's
/// (image, reason, spp, spp_mean, rays, non_finite_samples, seconds) and the adapter's name.
pub fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
) -> PyResult<Bound<'py, PyDict>> {
    let start = Instant::now();
    let (film, stats, adapter) = py
        .allow_threads(|| glint_gpu::render_checked(scene, camera, settings, &|_| {}))
        .map_err(error)?;
    let seconds = start.elapsed().as_secs_f64();
    let d = PyDict::new_bound(py);
    let reason = if stats.passes < settings.spp {
        "time_limit"
    } else {
        "finished"
    };
    d.set_item("reason", reason)?;
    d.set_item("spp", settings.spp)?;
    d.set_item("spp_mean", stats.passes as f64)?;
    d.set_item("rays", stats.rays)?;
    d.set_item("non_finite_samples", stats.non_finite_samples)?;
    d.set_item("seconds", seconds)?;
    d.set_item("device", "gpu")?;
    d.set_item("adapter", format!("{} ({})", adapter.name, adapter.backend))?;
    d.set_item("image", crate::render::image(py, film)?)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GpuUnsupportedError", m.py().get_type_bound::<GpuUnsupportedError>())?;
    m.add("GpuUnavailableError", m.py().get_type_bound::<GpuUnavailableError>())?;
    Ok(())
}
