//! `glint.render(..., device="gpu")`: the render goes through glint-gpu's
//! `render_checked_with` (cancellable, so that Ctrl-C stops it between passes, and
//! checkpointed as on the CPU), the function `glint render --device gpu` calls, with the camera and settings from the same
//! shared settings layer as on the CPU. What the GPU path does not take is refused by name,
//! with the wording the command line uses (`glint_gpu::option_refusal`, and glint-gpu's own
//! refusals of scene features).

use glint_core::camera::Camera;
use glint_core::render::RenderSettings;
use glint_core::scene::Scene;
use glint_gpu::GpuError;
use glint_io::render_settings::{render_checkpointed, Checkpoints};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;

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

/// The GPU kernel of `glint.render`'s `gpu_kernel` argument (None: the default, the
/// megakernel), for `device`: only the GPU has kernels, so naming one for the CPU is refused,
/// as `glint render --gpu-kernel` without `--device gpu` is.
pub fn options(device: Device, kernel: Option<&str>) -> PyResult<glint_gpu::GpuOptions> {
    let Some(name) = kernel else {
        return Ok(glint_gpu::GpuOptions::default());
    };
    if device != Device::Gpu {
        return Err(PyValueError::new_err(
            "gpu_kernel chooses the GPU's kernel: add device=\"gpu\" (or drop gpu_kernel)",
        ));
    }
    let kernel = name
        .parse::<glint_gpu::GpuKernel>()
        .map_err(|e| PyValueError::new_err(format!("gpu_kernel: {e}")))?;
    Ok(glint_gpu::GpuOptions {
        kernel,
        ..Default::default()
    })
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

/// Renders on the GPU on a worker thread, the GIL released, while this thread reports
/// progress after each pass and checks for Ctrl-C (`render::supervise`, as on the CPU): a
/// signal stops the render after the pass it came in, and is returned with the partial render
/// (reason "cancelled"), which `glint.render` raises as `RenderInterrupted`. Checkpoints as
/// on the CPU (glint-io's `render_checkpointed`; `fp` is the GPU's fingerprint,
/// `glint_gpu::checkpoint_fingerprint`). The result is the CPU's (`render::result`: the image,
/// denoised when `denoise`, the auxiliary images with `aux`, reason, spp, spp_mean, rays,
/// non_finite_samples, seconds), plus the device, the kernel and the adapter's name; and the
/// checkpoint warnings.
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    options: &glint_gpu::GpuOptions,
    progress: Option<PyObject>,
    aux: bool,
    denoise: bool,
    fp: u64,
    ckpt: &Checkpoints,
) -> PyResult<(Bound<'py, PyDict>, Vec<String>, Option<PyErr>)> {
    let total = settings.spp as u64 * camera.width as u64 * camera.height as u64;
    let adapter = Mutex::new(None);
    let (out, warnings, interrupt) = crate::render::run_with(py, total, progress, |hooks| {
        // glint-gpu's errors keep their own exceptions (a refusal, no adapter).
        let failed = Mutex::new(None);
        let out = render_checkpointed(camera.width, camera.height, fp, ckpt, hooks, |acc, control| {
            match glint_gpu::render_checked_with(scene, camera, settings, options, acc, control) {
                Ok((stats, reason, a)) => {
                    *adapter.lock().unwrap_or_else(|e| e.into_inner()) = Some(a);
                    Ok((stats, reason))
                }
                Err(e) => {
                    let message = e.to_string();
                    *failed.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                    Err(message)
                }
            }
        });
        match (out, failed.into_inner().unwrap_or_else(|e| e.into_inner())) {
            (Ok(out), _) => Ok(out),
            (Err(_), Some(e)) => Err(error(e)),
            (Err(message), None) => Err(PyRuntimeError::new_err(message)),
        }
    })?;
    let denoised = if denoise {
        Some(crate::denoise::render(py, &out.acc, settings.integrator)?)
    } else {
        None
    };
    let d = crate::render::result(py, out, aux, settings.spp, denoised)?;
    d.set_item("device", "gpu")?;
    d.set_item("gpu_kernel", options.kernel.name())?;
    if let Some(a) = adapter.into_inner().unwrap_or_else(|e| e.into_inner()) {
        d.set_item("adapter", format!("{} ({})", a.name, a.backend))?;
    }
    Ok((d, warnings, interrupt))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GpuUnsupportedError", m.py().get_type_bound::<GpuUnsupportedError>())?;
    m.add("GpuUnavailableError", m.py().get_type_bound::<GpuUnavailableError>())?;
    Ok(())
}
