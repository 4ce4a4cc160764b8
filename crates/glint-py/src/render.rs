//! `Scene._render`: Python's arguments become glint-io's shared `Overrides`, and the render
//! runs through the same `render_with` as `glint render`, so that the floats are the
//! CLI's. The render runs on a worker thread; the calling thread wakes every few
//! milliseconds to report progress and to check for Ctrl-C (KeyboardInterrupt), which
//! stops the render at the next row and returns what it has.

use glint_core::camera::Camera;
use glint_core::film::Film;
use glint_core::render::{RenderSettings, StopReason, Window};
use glint_core::scene::Scene;
use glint_io::render_settings::{
    render_window_with, Checkpoints, Hooks, Outcome, Overrides, SceneSource, SettingError, SettingValue,
};
use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyString};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Duration;

/// The render settings as Python passes them, `{name: value}` (None keeps the scene's):
/// each goes to glint-io's `Overrides::set` by its name, so the settings and their
/// checks live in one place for both front ends.
pub fn overrides(settings: &Bound<'_, PyDict>) -> PyResult<Overrides> {
    let mut o = Overrides::default();
    for (key, value) in settings.iter() {
        if value.is_none() {
            continue;
        }
        let name: String = key.extract()?;
        o.set(&name, &setting_value(&name, &value)?).map_err(setting_error)?;
    }
    Ok(o)
}

/// A Python value as a setting: text, a whole number (numpy's too), or a real number.
fn setting_value(name: &str, v: &Bound<'_, PyAny>) -> PyResult<SettingValue> {
    if let Ok(s) = v.downcast::<PyString>() {
        return Ok(SettingValue::Text(s.to_cow()?.into_owned()));
    }
    // A float is tried last: `extract::<i64>` would refuse 1.5, but a whole number must
    // stay whole so that `spp=1.5` is an error rather than 1.
    if !v.is_instance_of::<PyFloat>() {
        if let Ok(n) = v.extract::<i64>() {
            return Ok(SettingValue::Int(n));
        }
    }
    v.extract::<f64>()
        .map(SettingValue::Float)
        .map_err(|_| PyTypeError::new_err(format!("{name} must be a number or a name, got {}", type_name(v))))
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

fn setting_error(e: SettingError) -> PyErr {
    PyValueError::new_err(format!("{}: {}", e.setting, e.message))
}

/// The camera and settings of the render: the scene's, overridden.
pub fn apply(o: &Overrides, camera: Camera, settings: RenderSettings) -> PyResult<(Camera, RenderSettings)> {
    let (mut camera, mut settings) = (camera, settings);
    o.apply(&mut camera, &mut settings).map_err(setting_error)?;
    Ok((camera, settings))
}

/// What the scene is, for checkpoints: its file while unchanged, else its contents.
pub fn source<'a>(scene: &'a Scene, file: Option<&'a PathBuf>) -> SceneSource<'a> {
    match file {
        Some(p) => SceneSource::File(p),
        None => SceneSource::Built(scene),
    }
}

/// Renders on a worker thread while this thread reports progress and checks for signals;
/// `fp` is the checkpoints' fingerprint of the scene.
/// Returns the outcome, the checkpoint warnings and the exception a signal handler raised.
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    fp: u64,
    ckpt: &Checkpoints,
    progress: Option<PyObject>,
    window: Option<Window>,
) -> PyResult<(Outcome, Vec<String>, Option<PyErr>)> {
    let (tw, th) = window.map_or((camera.width, camera.height), |w| (w.width(), w.height()));
    let total = settings.spp as u64 * tw as u64 * th as u64;
    run_with(py, total, progress, |hooks| {
        render_window_with(scene, camera, settings, window, fp, ckpt, hooks).map_err(PyRuntimeError::new_err)
    })
}

/// Runs `work` (a render of `total` samples under the hooks it is given: progress, Ctrl-C,
/// checkpoint warnings) on a worker thread while this thread reports progress and checks
/// for signals ([`supervise`]): the CPU's renders ([`run`]) and the GPU's (`gpu::render`).
/// Returns the outcome, the warnings and the exception a signal handler raised.
pub fn run_with(
    py: Python<'_>,
    total: u64,
    progress: Option<PyObject>,
    work: impl FnOnce(&Hooks) -> PyResult<Outcome> + Send,
) -> PyResult<(Outcome, Vec<String>, Option<PyErr>)> {
    let done = AtomicU64::new(0);
    let cancel = AtomicBool::new(false);
    let warnings = Mutex::new(Vec::new());
    let hooks = Hooks {
        progress: &|p| {
            done.fetch_max(p.samples_done, Ordering::Relaxed);
        },
        cancel: Some(&cancel),
        warn: &|w| warnings.lock().map(|mut v| v.push(w)).unwrap_or(()),
        preview: None,
    };
    let (result, callback_error, interrupt) = supervise(py, progress.as_ref(), total, &done, &cancel, || work(&hooks));
    let outcome = result.map_err(|_| PyRuntimeError::new_err("the render thread panicked"))??;
    if let Some(e) = callback_error {
        return Err(e);
    }
    let warnings = warnings.into_inner().unwrap_or_default();
    Ok((outcome, warnings, interrupt))
}

/// Runs `work` on a worker thread while this thread wakes every 50 ms to report progress
/// (`done` of `total` samples) to the `progress` callback and to check for signals (Ctrl-C);
/// a signal's exception (also when it is raised inside the callback) or a failing callback
/// sets `cancel`, which `work` must heed (the
/// CPU's render at the next row, the GPU's after the pass). Returns what `work` returned
/// (an error if it panicked), the callback's error and the signal's exception. Both
/// devices' renders from Python go through it.
pub fn supervise<T: Send>(
    py: Python<'_>,
    progress: Option<&PyObject>,
    total: u64,
    done: &AtomicU64,
    cancel: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> (std::thread::Result<T>, Option<PyErr>, Option<PyErr>) {
    let finished = AtomicBool::new(false);
    let mut interrupt = None;
    let mut callback_error = None;
    let mut callback_stopped = false;
    let result = std::thread::scope(|s| {
        let handle = s.spawn(|| {
            let r = work();
            finished.store(true, Ordering::Release);
            r
        });
        loop {
            py.allow_threads(|| wait(&finished, Duration::from_millis(50)));
            let over = finished.load(Ordering::Acquire);
            if let (Some(cb), None, false) = (progress, &callback_error, callback_stopped) {
                if let Err(e) = cb.call1(py, (done.load(Ordering::Relaxed).min(total), total)) {
                    // Ctrl-C while the callback runs (a progress bar) raises in it: that is
                    // the signal, not the callback's failure.
                    if e.is_instance_of::<PyKeyboardInterrupt>(py) && interrupt.is_none() {
                        interrupt = Some(e);
                        callback_stopped = true;
                    } else {
                        callback_error = Some(e);
                    }
                    cancel.store(true, Ordering::Relaxed);
                }
            }
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    interrupt = Some(e);
                    cancel.store(true, Ordering::Relaxed);
                }
            }
            if over {
                break;
            }
        }
        py.allow_threads(|| handle.join())
    });
    (result, callback_error, interrupt)
}

/// Sleeps until `flag` is set or `most` has passed.
fn wait(flag: &AtomicBool, most: Duration) {
    let step = Duration::from_millis(2);
    let mut slept = Duration::ZERO;
    while !flag.load(Ordering::Acquire) && slept < most {
        std::thread::sleep(step);
        slept += step;
    }
}

pub fn image<'py>(py: Python<'py>, film: Film) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let (w, h) = (film.width as usize, film.height as usize);
    let flat: Vec<f32> = film.pixels.into_iter().flatten().collect();
    PyArray1::from_vec_bound(py, flat).reshape([h, w, 3])
}

/// The outcome as Python sees it: a dict with the image (the `denoised` one when given,
/// then the render as it is under "noisy"), optionally the auxiliary images, and how the
/// render went.
pub fn result<'py>(
    py: Python<'py>,
    out: Outcome,
    aux: bool,
    spp: u32,
    denoised: Option<Film>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new_bound(py);
    let pixels = out.acc.pixels.len().max(1) as f64;
    if aux {
        let (albedo, normal, depth) = out.acc.aux_films();
        d.set_item("albedo", image(py, albedo)?)?;
        d.set_item("normal", image(py, normal)?)?;
        let depth = image(py, depth)?;
        d.set_item("depth", depth.call_method1("__getitem__", ((py.Ellipsis(), 0),))?)?;
    }
    let reason = match out.reason {
        StopReason::Finished => "finished",
        StopReason::TimeLimit => "time_limit",
        StopReason::Cancelled => "cancelled",
    };
    d.set_item("reason", reason)?;
    d.set_item("spp", spp)?;
    d.set_item("spp_mean", out.acc.total_samples() as f64 / pixels)?;
    d.set_item("converged_pixels", out.acc.converged_pixels())?;
    d.set_item("rays", out.stats.rays)?;
    d.set_item("non_finite_samples", out.stats.non_finite_samples)?;
    d.set_item("seconds", out.seconds)?;
    match denoised {
        Some(film) => {
            d.set_item("image", image(py, film)?)?;
            d.set_item("noisy", image(py, out.acc.film())?)?;
        }
        None => d.set_item("image", image(py, out.acc.film())?)?,
    }
    Ok(d)
}
