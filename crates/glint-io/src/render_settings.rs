//! From render settings to the core's render, shared by every front end: the command
//! line (`glint render`) and Python (`glint.render`) both turn their arguments into
//! [`Overrides`], apply them to a scene's camera and [`RenderSettings`], and run
//! [`render_with`]. One code path, so that the same scene and settings give the same
//! floats from either.
//!
//! Checkpoints live here too (they are files): [`render_with`] resumes from one and saves
//! them while it renders.

use glint_core::camera::Camera;
use glint_core::film::Accumulator;
use glint_core::filter::Filter;
use glint_core::integrator::Integrator;
use glint_core::render::{
    render_window_progressive, Progress, RenderControl, RenderSettings, RenderStats, StopReason, Window,
};
use glint_core::sampler::SamplerKind;
use glint_core::scene::{Accel, Scene};
use glint_core::shape::Shape;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// The largest image side the overrides accept, in pixels.
pub const MAX_SIDE: u32 = 65536;

/// A setting that cannot be applied: `setting` is its snake_case name (`max_depth`), which
/// each front end spells its own way (`--max-depth`, `max_depth=`).
#[derive(Debug, Clone, PartialEq)]
pub struct SettingError {
    pub setting: &'static str,
    pub message: String,
}

impl fmt::Display for SettingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.setting, self.message)
    }
}

impl std::error::Error for SettingError {}

fn bad(setting: &'static str, message: impl Into<String>) -> SettingError {
    SettingError {
        setting,
        message: message.into(),
    }
}

/// `name` as one of `names`, or an error listing them.
fn by_name<T>(what: &str, s: &str, names: &[&str], parse: impl Fn(&str) -> Option<T>) -> Result<T, String> {
    parse(s).ok_or_else(|| format!("unknown {what} '{s}'; expected one of {}", names.join(", ")))
}

pub fn parse_integrator(s: &str) -> Result<Integrator, String> {
    by_name("integrator", s, &Integrator::NAMES, Integrator::from_name)
}

pub fn parse_sampler(s: &str) -> Result<SamplerKind, String> {
    by_name("sampler", s, SamplerKind::NAMES, SamplerKind::from_name)
}

pub fn parse_filter(s: &str) -> Result<Filter, String> {
    by_name("filter", s, Filter::NAMES, Filter::from_name)
}

pub fn parse_accel(s: &str) -> Result<Accel, String> {
    by_name("acceleration structure", s, &Accel::NAMES, Accel::from_name)
}

/// Settings that override what the scene says; `None` keeps the scene's.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Overrides {
    /// Image size; one side alone keeps the camera's aspect ratio.
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub integrator: Option<Integrator>,
    pub max_depth: Option<u32>,
    pub ray_epsilon: Option<f32>,
    pub light_samples: Option<u32>,
    pub sampler: Option<SamplerKind>,
    pub filter: Option<Filter>,
    pub aperture: Option<f32>,
    pub focus_distance: Option<f32>,
    pub time_limit: Option<f32>,
    pub noise_threshold: Option<f32>,
    pub min_spp: Option<u32>,
    pub clamp: Option<f32>,
    /// Worker threads; 0 = all cores. The image does not depend on it.
    pub threads: Option<usize>,
}

/// `Some(v)` if `ok(v)`, else the error; `None` stays `None`.
fn checked<T: Copy + fmt::Display>(
    v: Option<T>,
    setting: &'static str,
    ok: impl Fn(T) -> bool,
    expected: &str,
) -> Result<Option<T>, SettingError> {
    match v {
        Some(x) if !ok(x) => Err(bad(setting, format!("{x}: expected {expected}"))),
        other => Ok(other),
    }
}

impl Overrides {
    /// Applies the overrides to a scene's camera and settings, checking each value.
    pub fn apply(&self, camera: &mut Camera, render: &mut RenderSettings) -> Result<(), SettingError> {
        *camera = self.sized(camera)?;
        self.apply_lens(camera)?;
        self.apply_sampling(render)?;
        self.apply_trace(render)
    }

    /// The camera at the requested size.
    fn sized(&self, camera: &Camera) -> Result<Camera, SettingError> {
        let (w0, h0) = (camera.width as f64, camera.height as f64);
        let scaled = |n: u32, a: f64, b: f64| ((n as f64 * a / b).round() as u32).max(1);
        let (w, h) = match (self.width, self.height) {
            (None, None) => (camera.width, camera.height),
            (Some(w), Some(h)) => (w, h),
            (Some(w), None) => (w, scaled(w, h0, w0)),
            (None, Some(h)) => (scaled(h, w0, h0), h),
        };
        if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(bad(
                "size",
                format!("image size {w}x{h}: width and height must be between 1 and {MAX_SIDE}"),
            ));
        }
        camera.with_size(w, h).map_err(|e| bad("size", e.to_string()))
    }

    fn apply_lens(&self, camera: &mut Camera) -> Result<(), SettingError> {
        if self.aperture.is_some() || self.focus_distance.is_some() {
            let a = self.aperture.unwrap_or(camera.aperture_radius);
            let d = self.focus_distance.unwrap_or(camera.focus_distance);
            *camera = camera.with_lens(a, d).map_err(|e| bad("aperture", e.to_string()))?;
        }
        Ok(())
    }

    /// How many samples, where, and when to stop.
    fn apply_sampling(&self, r: &mut RenderSettings) -> Result<(), SettingError> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        r.spp = checked(self.spp, "spp", |n| n >= 1, "at least 1")?.unwrap_or(r.spp);
        r.seed = self.seed.unwrap_or(r.seed);
        r.sampler = self.sampler.unwrap_or(r.sampler);
        r.filter = self.filter.unwrap_or(r.filter);
        r.threads = self.threads.unwrap_or(r.threads);
        let t = checked(self.time_limit, "time_limit", positive, "a positive number of seconds")?;
        r.time_limit = t.or(r.time_limit);
        let n = checked(
            self.noise_threshold,
            "noise_threshold",
            positive,
            "a positive relative error such as 0.01",
        )?;
        r.noise_threshold = n.or(r.noise_threshold);
        r.min_spp = checked(self.min_spp, "min_spp", |n| n >= 1, "at least 1")?.unwrap_or(r.min_spp);
        let c = checked(self.clamp, "clamp", |c| c > 0.0, "a positive radiance")?;
        r.clamp = c.or(r.clamp);
        Ok(())
    }

    /// What each path does.
    fn apply_trace(&self, r: &mut RenderSettings) -> Result<(), SettingError> {
        r.integrator = self.integrator.unwrap_or(r.integrator);
        let t = &mut r.trace;
        let depth = checked(
            self.max_depth,
            "max_depth",
            |d| d >= 1,
            "at least 1 (the camera ray itself)",
        )?;
        t.max_depth = depth.unwrap_or(t.max_depth);
        let eps = checked(
            self.ray_epsilon,
            "ray_epsilon",
            |e| e.is_finite() && e >= 0.0,
            "a finite number >= 0",
        )?;
        t.ray_epsilon = eps.unwrap_or(t.ray_epsilon);
        let n = checked(self.light_samples, "light_samples", |n| n >= 1, "at least 1")?;
        t.light_samples = n.unwrap_or(t.light_samples);
        Ok(())
    }
}

/// A setting's value as a front end that passes settings by name gives it (Python's
/// keyword arguments); [`Overrides::set`] checks it against the setting's own type, so
/// that such a front end needs no list of fields of its own.
#[derive(Debug, Clone, PartialEq)]
pub enum SettingValue {
    Int(i64),
    Float(f64),
    Text(String),
}

impl fmt::Display for SettingValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingValue::Int(n) => write!(f, "{n}"),
            SettingValue::Float(x) => write!(f, "{x}"),
            SettingValue::Text(s) => write!(f, "'{s}'"),
        }
    }
}

impl SettingValue {
    fn whole<T: TryFrom<i64>>(&self, setting: &'static str) -> Result<T, SettingError> {
        match self {
            SettingValue::Int(n) => T::try_from(*n).map_err(|_| bad(setting, format!("{n}: out of range"))),
            other => Err(bad(setting, format!("{other}: expected a whole number"))),
        }
    }

    fn number(&self, setting: &'static str) -> Result<f32, SettingError> {
        match self {
            SettingValue::Int(n) => Ok(*n as f32),
            SettingValue::Float(x) => Ok(*x as f32),
            other => Err(bad(setting, format!("{other}: expected a number"))),
        }
    }

    fn named<T>(&self, setting: &'static str, parse: fn(&str) -> Result<T, String>) -> Result<T, SettingError> {
        match self {
            SettingValue::Text(s) => parse(s).map_err(|e| bad(setting, e)),
            other => Err(bad(setting, format!("{other}: expected a name"))),
        }
    }
}

impl Overrides {
    /// The settings [`Overrides::set`] takes, by their snake_case names.
    pub const NAMES: [&'static str; 17] = [
        "width",
        "height",
        "spp",
        "seed",
        "integrator",
        "max_depth",
        "ray_epsilon",
        "light_samples",
        "sampler",
        "filter",
        "aperture",
        "focus_distance",
        "time_limit",
        "noise_threshold",
        "min_spp",
        "clamp",
        "threads",
    ];

    /// Sets one setting by name; the value is checked for type here and for range by
    /// [`Overrides::apply`].
    pub fn set(&mut self, setting: &str, value: &SettingValue) -> Result<(), SettingError> {
        let Some(&name) = Self::NAMES.iter().find(|n| **n == setting) else {
            return Err(bad(
                "settings",
                format!(
                    "unknown setting '{setting}'; expected one of {}",
                    Self::NAMES.join(", ")
                ),
            ));
        };
        let v = value;
        match name {
            "width" => self.width = Some(v.whole(name)?),
            "height" => self.height = Some(v.whole(name)?),
            "spp" => self.spp = Some(v.whole(name)?),
            "seed" => self.seed = Some(v.whole(name)?),
            "integrator" => self.integrator = Some(v.named(name, parse_integrator)?),
            "max_depth" => self.max_depth = Some(v.whole(name)?),
            "ray_epsilon" => self.ray_epsilon = Some(v.number(name)?),
            "light_samples" => self.light_samples = Some(v.whole(name)?),
            "sampler" => self.sampler = Some(v.named(name, parse_sampler)?),
            "filter" => self.filter = Some(v.named(name, parse_filter)?),
            "aperture" => self.aperture = Some(v.number(name)?),
            "focus_distance" => self.focus_distance = Some(v.number(name)?),
            "time_limit" => self.time_limit = Some(v.number(name)?),
            "noise_threshold" => self.noise_threshold = Some(v.number(name)?),
            "min_spp" => self.min_spp = Some(v.whole(name)?),
            "clamp" => self.clamp = Some(v.number(name)?),
            "threads" => self.threads = Some(v.whole(name)?),
            // NAMES and this match list the same settings; the test below checks it.
            _ => unreachable!("setting '{name}' is in NAMES but has no arm in Overrides::set"),
        }
        Ok(())
    }
}

/// Where a scene came from, for the checkpoint's fingerprint: a checkpoint resumes only
/// into the same scene.
#[derive(Clone, Copy, Debug)]
pub enum SceneSource<'a> {
    /// Loaded from this file, unchanged: the file's bytes identify it.
    File(&'a Path),
    /// The built-in showcase.
    Showcase,
    /// Built (or changed) in code: its contents identify it.
    Built(&'a Scene),
}

/// What a checkpoint must match to be resumed: the scene, the settings that decide the
/// samples, and the camera (with the image size).
pub fn fingerprint(source: SceneSource, camera: &Camera, settings: &RenderSettings) -> u64 {
    let mut h = settings.fingerprint();
    let mut add = |bytes: &[u8]| {
        for chunk in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..chunk.len()].copy_from_slice(chunk);
            h = glint_core::sampling::mix64(h ^ u64::from_le_bytes(b));
        }
    };
    match source {
        SceneSource::File(p) => add(&std::fs::read(p).unwrap_or_default()),
        SceneSource::Showcase => add(b"showcase"),
        // The fields one by one: the acceleration structure (a cache) stays out.
        SceneSource::Built(s) => {
            add(format!(
                "{:?}{:?}{:?}{:?}{:?}{:?}",
                s.objects, s.materials, s.material_names, s.lights, s.sky, s.ambient
            )
            .as_bytes());
            // A mesh prints as its counts: its vertices identify it.
            for o in &s.objects {
                add(&mesh_bytes(&o.shape));
            }
        }
    }
    add(format!("{camera:?}").as_bytes());
    h
}

/// The vertex coordinates of a mesh (or an instance of one), as bytes; empty for others.
fn mesh_bytes(shape: &Shape) -> Vec<u8> {
    match shape {
        Shape::Mesh(m) => m
            .triangles()
            .flat_map(|t| t.into_iter().flat_map(|v| v.to_array()))
            .flat_map(f32::to_le_bytes)
            .collect(),
        Shape::Instance(i) => mesh_bytes(&i.shape),
        _ => Vec::new(),
    }
}

/// Saving and resuming a render's state.
#[derive(Debug, Clone, Default)]
pub struct Checkpoints {
    /// Save the state to this file now and then, and when the render stops.
    pub save: Option<PathBuf>,
    /// Time between saves.
    pub interval: Duration,
    /// Start from the state in this file instead of from nothing.
    pub resume: Option<PathBuf>,
}

/// A render's result: the state (the image and the auxiliary images), why it stopped.
pub struct Outcome {
    pub acc: Accumulator,
    pub stats: RenderStats,
    pub reason: StopReason,
    /// Seconds spent rendering (not loading or building the acceleration structure).
    pub seconds: f64,
}

/// What the caller hears while the render runs (from worker threads).
pub struct Hooks<'a> {
    pub progress: &'a (dyn Fn(Progress) + Sync),
    /// Set it to stop at the next row; the outcome then holds what was rendered.
    pub cancel: Option<&'a AtomicBool>,
    /// Problems that do not stop the render (a checkpoint that could not be written).
    pub warn: &'a (dyn Fn(String) + Sync),
    /// Called with the image so far every so often while it renders (a preview written as
    /// the render goes: `glint render --preview`); `None`: no preview.
    pub preview: Option<(Duration, &'a ImageHook<'a>)>,
}

/// What sees the image so far (a preview writer).
pub type ImageHook<'a> = dyn Fn(&Accumulator) + Sync + 'a;

/// Renders `scene` (its acceleration structure built) through `camera` with `settings`:
/// from the checkpoint `ckpt.resume` if given, else from nothing, saving checkpoints to
/// `ckpt.save`. `fingerprint` is [`fingerprint`]'s for this scene.
pub fn render_with(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    fingerprint: u64,
    ckpt: &Checkpoints,
    hooks: &Hooks,
) -> Result<Outcome, String> {
    render_window_with(scene, camera, settings, None, fingerprint, ckpt, hooks)
}

/// [`render_with`] for the pixels of `window` only (`None`: the whole image): the outcome's
/// image is the window's, each pixel exactly as the whole render makes it, so tiles
/// rendered anywhere assemble into the whole image (the render farm's work unit).
/// A checkpoint belongs to its window.
pub fn render_window_with(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    window: Option<Window>,
    fingerprint: u64,
    ckpt: &Checkpoints,
    hooks: &Hooks,
) -> Result<Outcome, String> {
    let window = match window {
        Some(win) => {
            win.check(camera.width, camera.height)?;
            win
        }
        None => Window::full(camera),
    };
    let fingerprint = if window == Window::full(camera) {
        fingerprint
    } else {
        let corners = [window.x0, window.y0, window.x1, window.y1];
        corners
            .iter()
            .fold(fingerprint, |h, &c| glint_core::sampling::mix64(h ^ c as u64))
    };
    let (w, h) = (window.width(), window.height());
    render_checkpointed(w, h, fingerprint, ckpt, hooks, |acc, control| {
        render_window_progressive(scene, camera, settings, window, acc, control).map_err(|e| e.to_string())
    })
}

/// The checkpoints and previews of a render of `w` x `h` pixels, whatever renders it: starts
/// from `ckpt.resume` (which must carry `fingerprint` and the size) or from nothing, lets
/// `run` continue the render in the state under a control that saves checkpoints to
/// `ckpt.save` and shows previews between passes, and saves the state when it stops. `run`
/// is the CPU's renderer ([`render_window_with`]) or the GPU's (`glint_gpu`, whose
/// checkpoints carry `glint_gpu::checkpoint_fingerprint`).
pub fn render_checkpointed(
    w: u32,
    h: u32,
    fingerprint: u64,
    ckpt: &Checkpoints,
    hooks: &Hooks,
    run: impl FnOnce(&mut Accumulator, &RenderControl) -> Result<(RenderStats, StopReason), String>,
) -> Result<Outcome, String> {
    let mut acc = match &ckpt.resume {
        Some(path) => read_checkpoint(path, fingerprint, w, h)?,
        None => Accumulator::new(w, h),
    };
    let save = |acc: &Accumulator| {
        if let Some(path) = &ckpt.save {
            if let Err(e) = write_atomic(path, &acc.to_bytes(fingerprint)) {
                (hooks.warn)(format!("{}: could not write the checkpoint: {e}", path.display()));
            }
        }
    };
    // One periodic call for both checkpoints and previews, at the shorter interval; each
    // keeps its own clock.
    let since = |m: &std::sync::Mutex<Instant>, every: Duration| {
        let mut last = m.lock().unwrap_or_else(|e| e.into_inner());
        let due = last.elapsed() >= every;
        if due {
            *last = Instant::now();
        }
        due
    };
    let (saved, previewed) = (
        std::sync::Mutex::new(Instant::now()),
        std::sync::Mutex::new(Instant::now()),
    );
    let tick = |acc: &Accumulator| {
        if ckpt.save.is_some() && since(&saved, ckpt.interval) {
            save(acc);
        }
        if let Some((every, show)) = hooks.preview {
            if since(&previewed, every) {
                show(acc);
            }
        }
    };
    let every = [ckpt.save.as_ref().map(|_| ckpt.interval), hooks.preview.map(|p| p.0)]
        .into_iter()
        .flatten()
        .min();
    let control = RenderControl {
        progress: hooks.progress,
        cancel: hooks.cancel,
        checkpoint: every.map(|every| (every, &tick as &(dyn Fn(&Accumulator) + Sync))),
    };
    let start = Instant::now();
    let (stats, reason) = run(&mut acc, &control)?;
    let seconds = start.elapsed().as_secs_f64();
    save(&acc);
    Ok(Outcome {
        acc,
        stats,
        reason,
        seconds,
    })
}

fn read_checkpoint(path: &Path, fingerprint: u64, w: u32, h: u32) -> Result<Accumulator, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read the checkpoint: {e}", path.display()))?;
    Accumulator::from_bytes(&bytes, fingerprint, w, h).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes `bytes` to a temporary file beside `path`, then renames it: a reader never sees
/// half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// `out.png` -> `out.albedo.png`: where the auxiliary image `name` of `output` goes.
pub fn aux_path(output: &Path, name: &str) -> PathBuf {
    let part = |s: Option<&std::ffi::OsStr>| s.map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let (stem, ext) = (part(output.file_stem()), part(output.extension()));
    output.with_file_name(format!("{stem}.{name}.{ext}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use glint_core::render::render;
    use glint_core::shape::Sphere;

    fn camera() -> Camera {
        Camera::new(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 40.0, 40, 20).unwrap()
    }

    fn scene() -> Scene {
        let mut s = Scene::new();
        let m = s.add_material(
            "m",
            glint_core::material::Material::Diffuse {
                albedo: glint_core::texture::Texture::Constant(Vec3::splat(0.5)),
            },
        );
        s.add_object("ball", Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), m);
        s.sky = glint_core::sky::Sky::Constant(Vec3::splat(0.5));
        s.build_accel(Accel::Bvh);
        s
    }

    #[test]
    fn one_side_keeps_the_aspect_ratio() {
        let (mut cam, mut r) = (camera(), RenderSettings::default());
        let o = Overrides {
            width: Some(20),
            ..Overrides::default()
        };
        o.apply(&mut cam, &mut r).unwrap();
        assert_eq!((cam.width, cam.height), (20, 10));
        let o = Overrides {
            height: Some(5),
            ..Overrides::default()
        };
        o.apply(&mut cam, &mut r).unwrap();
        assert_eq!((cam.width, cam.height), (10, 5));
    }

    #[test]
    fn every_named_setting_sets_its_field() {
        for name in Overrides::NAMES {
            let value = match name {
                "integrator" => SettingValue::Text("path".into()),
                "sampler" => SettingValue::Text("independent".into()),
                "filter" => SettingValue::Text("gaussian".into()),
                _ => SettingValue::Int(3),
            };
            let mut o = Overrides::default();
            o.set(name, &value).unwrap();
            assert_ne!(o, Overrides::default(), "{name} set nothing");
        }
        let mut o = Overrides::default();
        o.set("ray_epsilon", &SettingValue::Float(0.25)).unwrap();
        o.set("spp", &SettingValue::Int(7)).unwrap();
        assert_eq!((o.ray_epsilon, o.spp), (Some(0.25), Some(7)));
    }

    #[test]
    fn named_settings_of_the_wrong_type_name_the_setting() {
        let cases = [
            ("spp", SettingValue::Float(1.5), "spp: 1.5: expected a whole number"),
            ("spp", SettingValue::Int(-1), "spp: -1: out of range"),
            ("clamp", SettingValue::Text("x".into()), "clamp: 'x': expected a number"),
            ("integrator", SettingValue::Int(1), "integrator: 1: expected a name"),
            (
                "integrator",
                SettingValue::Text("nope".into()),
                "unknown integrator 'nope'",
            ),
            ("sppp", SettingValue::Int(1), "unknown setting 'sppp'"),
        ];
        for (name, value, message) in cases {
            let e = Overrides::default().set(name, &value).unwrap_err();
            assert!(e.to_string().contains(message), "{name}: {e}");
        }
    }

    #[test]
    fn bad_values_name_the_setting() {
        let cases = [
            (
                Overrides {
                    spp: Some(0),
                    ..Overrides::default()
                },
                "spp",
            ),
            (
                Overrides {
                    max_depth: Some(0),
                    ..Overrides::default()
                },
                "max_depth",
            ),
            (
                Overrides {
                    time_limit: Some(0.0),
                    ..Overrides::default()
                },
                "time_limit",
            ),
            (
                Overrides {
                    noise_threshold: Some(f32::NAN),
                    ..Overrides::default()
                },
                "noise_threshold",
            ),
            (
                Overrides {
                    clamp: Some(-1.0),
                    ..Overrides::default()
                },
                "clamp",
            ),
            (
                Overrides {
                    min_spp: Some(0),
                    ..Overrides::default()
                },
                "min_spp",
            ),
            (
                Overrides {
                    width: Some(0),
                    ..Overrides::default()
                },
                "size",
            ),
            (
                Overrides {
                    aperture: Some(-1.0),
                    ..Overrides::default()
                },
                "aperture",
            ),
        ];
        for (o, name) in cases {
            let e = o.apply(&mut camera(), &mut RenderSettings::default()).unwrap_err();
            assert_eq!(e.setting, name, "{e}");
        }
    }

    #[test]
    fn values_reach_the_settings() {
        let (mut cam, mut r) = (camera(), RenderSettings::default());
        let o = Overrides {
            spp: Some(3),
            integrator: Some(Integrator::Path),
            min_spp: Some(2),
            clamp: Some(4.0),
            threads: Some(1),
            aperture: Some(0.1),
            ..Overrides::default()
        };
        o.apply(&mut cam, &mut r).unwrap();
        assert_eq!(
            (r.spp, r.integrator, r.min_spp, r.clamp, r.threads),
            (3, Integrator::Path, 2, Some(4.0), 1)
        );
        assert_eq!(cam.aperture_radius, 0.1);
        assert_eq!(
            parse_integrator("nope").unwrap_err(),
            "unknown integrator 'nope'; expected one of whitted, path, normals, depth"
        );
    }

    #[test]
    fn render_with_equals_the_core_render_and_resumes() {
        let (s, cam) = (scene(), camera());
        let settings = RenderSettings {
            spp: 4,
            integrator: Integrator::Path,
            ..RenderSettings::default()
        };
        let direct = render(&s, &cam, &settings, &|_| {}).unwrap().0;
        let hooks = Hooks {
            progress: &|_| {},
            cancel: None,
            warn: &|w| panic!("{w}"),
            preview: None,
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.bin");
        let fp = fingerprint(SceneSource::Built(&s), &cam, &settings);
        let half = RenderSettings { spp: 2, ..settings };
        let fp_half = fingerprint(SceneSource::Built(&s), &cam, &half);
        assert_eq!(fp, fp_half, "spp is not part of the fingerprint");
        let save = Checkpoints {
            save: Some(path.clone()),
            ..Checkpoints::default()
        };
        render_with(&s, &cam, &half, fp, &save, &hooks).unwrap();
        let resume = Checkpoints {
            resume: Some(path.clone()),
            ..Checkpoints::default()
        };
        let out = render_with(&s, &cam, &settings, fp, &resume, &hooks).unwrap();
        assert_eq!(out.acc.film(), direct);
        assert_eq!(out.reason, StopReason::Finished);
        let other = RenderSettings { seed: 9, ..settings };
        let fp_other = fingerprint(SceneSource::Built(&s), &cam, &other);
        let e = render_with(&s, &cam, &other, fp_other, &resume, &hooks).err().unwrap();
        assert!(e.contains("ck.bin"), "{e}");
    }

    #[test]
    fn built_scenes_are_told_apart_by_their_meshes() {
        let (cam, settings) = (camera(), RenderSettings::default());
        let with_mesh = |x: f32| {
            let mut s = Scene::new();
            let tri = vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, x, 0.0)];
            let mesh = glint_core::mesh::Mesh::new(tri, vec![[0, 1, 2]], None, None).unwrap().0;
            s.add_object("m", Shape::Mesh(std::sync::Arc::new(mesh)), 0);
            s
        };
        let (a, b) = (with_mesh(1.0), with_mesh(2.0));
        let fp = |s: &Scene| fingerprint(SceneSource::Built(s), &cam, &settings);
        assert_eq!(
            format!("{:?}", a.objects),
            format!("{:?}", b.objects),
            "meshes print as counts"
        );
        assert_ne!(fp(&a), fp(&b));
        assert_eq!(fp(&a), fp(&with_mesh(1.0)));
    }

    #[test]
    fn windows_assemble_into_render_with() {
        let (s, cam) = (scene(), camera());
        let settings = RenderSettings {
            spp: 3,
            integrator: Integrator::Path,
            ..RenderSettings::default()
        };
        let hooks = Hooks {
            progress: &|_| {},
            cancel: None,
            warn: &|w| panic!("{w}"),
            preview: None,
        };
        let fp = fingerprint(SceneSource::Built(&s), &cam, &settings);
        let none = Checkpoints::default();
        let whole = render_with(&s, &cam, &settings, fp, &none, &hooks).unwrap().acc.film();
        let mut assembled = vec![[0.0f32; 3]; whole.pixels.len()];
        for (x0, x1) in [(0, 16), (16, 40)] {
            for (y0, y1) in [(0, 9), (9, 20)] {
                let win = Window { x0, y0, x1, y1 };
                let tile = render_window_with(&s, &cam, &settings, Some(win), fp, &none, &hooks)
                    .unwrap()
                    .acc
                    .film();
                assert_eq!((tile.width, tile.height), (x1 - x0, y1 - y0));
                for y in y0..y1 {
                    for x in x0..x1 {
                        assembled[(y * cam.width + x) as usize] =
                            tile.pixels[((y - y0) * tile.width + x - x0) as usize];
                    }
                }
            }
        }
        assert_eq!(assembled, whole.pixels);
        let outside = Window {
            x0: 0,
            y0: 0,
            x1: 41,
            y1: 1,
        };
        let e = render_window_with(&s, &cam, &settings, Some(outside), fp, &none, &hooks)
            .err()
            .unwrap();
        assert!(e.contains("inside the 40x20 image"), "{e}");
    }

    #[test]
    fn aux_paths() {
        assert_eq!(aux_path(Path::new("a/out.exr"), "depth"), Path::new("a/out.depth.exr"));
    }
}
