//! `glint render`: load a scene (or the showcase), apply command-line overrides, render,
//! write the image atomically.

use crate::progress::RenderProgress;
use clap::Args;
use glint_core::film::{Accumulator, Film};
use glint_core::filter::Filter;
use glint_core::integrator::Integrator;
use glint_core::render::{RenderControl, StopReason};
use glint_core::sampler::SamplerKind;
use glint_core::scene::Accel;
use glint_io::image_out::{write_image, ImageFormat, ToneMap};
use glint_io::mesh_file::load_any;
use glint_io::scene_file::{showcase, SceneFile};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use std::time::Instant;

/// Settings that override what the scene file says.
#[derive(Args, Debug, Clone)]
pub struct SceneOverrides {
    /// Which of the file's cameras to use, by name or index (0 = the first; `glint info` lists them).
    #[arg(long)]
    pub camera: Option<String>,
    /// Image width in pixels (keeps the scene's aspect ratio when --height is not given).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (keeps the scene's aspect ratio when --width is not given).
    #[arg(long)]
    pub height: Option<u32>,
    /// Samples per pixel (1 = one ray through each pixel centre; more = anti-aliasing, soft shadows).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Random seed: the same seed gives the same image, whatever the thread count.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Integrator: path (physically based path tracing), whitted (the classic ray tracer), normals or depth (debug views).
    #[arg(long, value_parser = parse_integrator)]
    pub integrator: Option<Integrator>,
    /// Maximum path segments, counting the camera ray (1 = no reflections or refraction).
    #[arg(long)]
    pub max_depth: Option<u32>,
    /// Relative offset of secondary rays off the surface; 0 turns the cure for shadow acne off.
    #[arg(long)]
    pub ray_epsilon: Option<f32>,
    /// Shadow rays per area light at each diffuse hit.
    #[arg(long)]
    pub light_samples: Option<u32>,
    /// Sampler: sobol (Owen-scrambled, low discrepancy; the default) or independent.
    #[arg(long, value_parser = parse_sampler)]
    pub sampler: Option<SamplerKind>,
    /// Pixel filter: box (the pixel square), gaussian or mitchell.
    #[arg(long, value_parser = parse_filter)]
    pub filter: Option<Filter>,
    /// Thin-lens aperture radius in scene units (0 = pinhole: no depth of field).
    #[arg(long)]
    pub aperture: Option<f32>,
    /// Distance to the plane in focus (default: the distance to the camera's look-at point).
    #[arg(long)]
    pub focus_distance: Option<f32>,
    /// Stop after this many seconds of rendering and write what is done.
    #[arg(long)]
    pub time_limit: Option<f32>,
    /// Adaptive sampling: pixels stop once the relative error of their mean falls below this (e.g. 0.01).
    #[arg(long)]
    pub noise_threshold: Option<f32>,
    /// Clamp each sample's radiance to this value per channel (removes fireflies, adds bias). Off by default.
    #[arg(long)]
    pub clamp: Option<f32>,
    /// Acceleration structure: bvh (default), or none (test every object: for comparison).
    #[arg(long, value_parser = parse_accel, default_value = "bvh")]
    pub accel: Accel,
}

fn parse_accel(s: &str) -> Result<Accel, String> {
    Accel::from_name(s).ok_or_else(|| {
        format!(
            "unknown acceleration structure '{s}'; expected one of {}",
            Accel::NAMES.join(", ")
        )
    })
}

/// Builds the scene's acceleration structure; returns the seconds it took.
pub fn build_accel(sf: &mut SceneFile, accel: Accel) -> f64 {
    let start = Instant::now();
    sf.scene.build_accel(accel);
    start.elapsed().as_secs_f64()
}

fn parse_sampler(s: &str) -> Result<SamplerKind, String> {
    SamplerKind::from_name(s).ok_or_else(|| {
        format!(
            "unknown sampler '{s}'; expected one of {}",
            SamplerKind::NAMES.join(", ")
        )
    })
}

fn parse_filter(s: &str) -> Result<Filter, String> {
    Filter::from_name(s).ok_or_else(|| format!("unknown filter '{s}'; expected one of {}", Filter::NAMES.join(", ")))
}

fn parse_integrator(s: &str) -> Result<Integrator, String> {
    Integrator::from_name(s).ok_or_else(|| {
        format!(
            "unknown integrator '{s}'; expected one of {}",
            Integrator::NAMES.join(", ")
        )
    })
}

impl SceneOverrides {
    pub fn apply(&self, sf: &mut SceneFile) -> Result<(), String> {
        if let Some(c) = &self.camera {
            sf.select_camera(c)?;
        }
        let (w0, h0) = (sf.camera.width, sf.camera.height);
        let (w, h) = match (self.width, self.height) {
            (None, None) => (w0, h0),
            (Some(w), Some(h)) => (w, h),
            (Some(w), None) => (w, ((w as f64 * h0 as f64 / w0 as f64).round() as u32).max(1)),
            (None, Some(h)) => (((h as f64 * w0 as f64 / h0 as f64).round() as u32).max(1), h),
        };
        const MAX_SIZE: u32 = 65536;
        if w == 0 || h == 0 || w > MAX_SIZE || h > MAX_SIZE {
            return Err(format!(
                "image size {w}x{h}: width and height must be between 1 and {MAX_SIZE}"
            ));
        }
        sf.camera = sf.camera.with_size(w, h).map_err(|e| e.to_string())?;
        let r = &mut sf.render;
        if let Some(spp) = self.spp {
            if spp == 0 {
                return Err("--spp must be at least 1".into());
            }
            r.spp = spp;
        }
        if let Some(seed) = self.seed {
            r.seed = seed;
        }
        if let Some(i) = self.integrator {
            r.integrator = i;
        }
        if let Some(d) = self.max_depth {
            if d == 0 {
                return Err("--max-depth must be at least 1 (the camera ray itself)".into());
            }
            r.trace.max_depth = d;
        }
        if let Some(e) = self.ray_epsilon {
            if !(e.is_finite() && e >= 0.0) {
                return Err(format!("--ray-epsilon {e}: expected a finite number >= 0"));
            }
            r.trace.ray_epsilon = e;
        }
        if let Some(k) = self.sampler {
            r.sampler = k;
        }
        if let Some(f) = self.filter {
            r.filter = f;
        }
        if let Some(t) = self.time_limit {
            if !(t.is_finite() && t > 0.0) {
                return Err(format!("--time-limit {t}: expected a positive number of seconds"));
            }
            r.time_limit = Some(t);
        }
        if let Some(t) = self.noise_threshold {
            if !(t.is_finite() && t > 0.0) {
                return Err(format!(
                    "--noise-threshold {t}: expected a positive relative error such as 0.01"
                ));
            }
            r.noise_threshold = Some(t);
        }
        if let Some(c) = self.clamp {
            if c.is_nan() || c <= 0.0 {
                return Err(format!("--clamp {c}: expected a positive radiance"));
            }
            r.clamp = Some(c);
        }
        if self.aperture.is_some() || self.focus_distance.is_some() {
            let a = self.aperture.unwrap_or(sf.camera.aperture_radius);
            let d = self.focus_distance.unwrap_or(sf.camera.focus_distance);
            sf.camera = sf
                .camera
                .with_lens(a, d)
                .map_err(|e| format!("--aperture/--focus-distance: {e}"))?;
        }
        let r = &mut sf.render;
        if let Some(n) = self.light_samples {
            if n == 0 {
                return Err("--light-samples must be at least 1".into());
            }
            r.trace.light_samples = n;
        }
        Ok(())
    }
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Scene file (glint TOML, see docs/scene-format.md). Without one, renders the built-in showcase.
    pub scene: Option<PathBuf>,
    /// Output image: .png (tone-mapped, sRGB), .exr or .pfm (linear float).
    /// Default: showcase.png, or the scene file's name with .png, in the current folder.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub overrides: SceneOverrides,
    /// Worker threads (default: all cores). The image does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Tone mapping for PNG output: clamp, reinhard or aces.
    #[arg(long)]
    pub tonemap: Option<ToneMap>,
    /// Exposure in stops (each +1 doubles the brightness) applied before tone mapping.
    #[arg(long, allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Also write auxiliary images for denoisers, beside the output: NAME.albedo.EXT,
    /// NAME.normal.EXT, NAME.depth.EXT (first hit; linear, best as .exr or .pfm).
    #[arg(long)]
    pub aux: bool,
    /// Save the render's state to this file now and then (and when stopped), to --resume later.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 60.0)]
    pub checkpoint_interval: f32,
    /// Continue the render saved in this checkpoint (same scene and settings; --spp may grow).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// No progress bar and no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Loads the scene named on the command line, or the showcase, and prints its warnings
/// (what the file says that glint skipped) to stderr.
pub fn load(scene: Option<&Path>) -> Result<SceneFile, String> {
    let sf = match scene {
        Some(path) => load_any(path).map_err(|e| e.to_string())?,
        None => showcase(),
    };
    for w in &sf.warnings {
        eprintln!("warning: {w}");
    }
    Ok(sf)
}

pub fn run(args: RenderArgs) -> Result<(), String> {
    let mut sf = load(args.scene.as_deref())?;
    args.overrides.apply(&mut sf)?;
    if let Some(t) = args.threads {
        sf.render.threads = t;
    }
    let tonemap = args.tonemap.unwrap_or(sf.tonemap);
    let exposure = args.exposure.unwrap_or(sf.exposure);
    if !exposure.is_finite() {
        return Err("--exposure must be a finite number of stops".into());
    }
    let output = args.output.clone().unwrap_or_else(|| match &args.scene {
        None => PathBuf::from("showcase.png"),
        Some(p) => PathBuf::from(p.file_stem().unwrap_or_default()).with_extension("png"),
    });
    // Fail on a bad output name before spending time on the render.
    let format = ImageFormat::from_path(&output).map_err(|e| e.to_string())?;

    let build_seconds = build_accel(&mut sf, args.overrides.accel);
    let (w, h) = (sf.camera.width, sf.camera.height);
    let fingerprint = scene_fingerprint(args.scene.as_deref(), &sf);
    let mut acc = match &args.resume {
        Some(path) => {
            let bytes =
                std::fs::read(path).map_err(|e| format!("{}: cannot read the checkpoint: {e}", path.display()))?;
            Accumulator::from_bytes(&bytes, fingerprint, w, h).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => Accumulator::new(w, h),
    };
    let progress = RenderProgress::new(sf.render.spp as u64 * w as u64 * h as u64, args.quiet);
    let cancel = signal_flag();
    let save_checkpoint = |acc: &Accumulator| {
        if let Some(path) = &args.checkpoint {
            if let Err(e) = write_atomic(path, &acc.to_bytes(fingerprint)) {
                eprintln!("warning: {}: could not write the checkpoint: {e}", path.display());
            }
        }
    };
    let control = RenderControl {
        progress: &|p| progress.update(p),
        cancel: Some(cancel),
        checkpoint: args.checkpoint.as_ref().map(|_| {
            (
                Duration::from_secs_f32(args.checkpoint_interval.max(0.0)),
                &save_checkpoint as &(dyn Fn(&Accumulator) + Sync),
            )
        }),
    };
    let start = Instant::now();
    let (stats, reason) = glint_core::render::render_progressive(&sf.scene, &sf.camera, &sf.render, &mut acc, &control)
        .map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    progress.finish();
    if args.checkpoint.is_some() {
        save_checkpoint(&acc);
    }
    let film = acc.film();

    // A depth image is in scene units; scale it to [0, 1] so a PNG shows something.
    let for_format = |film: Film, depth: bool| {
        if depth && format == ImageFormat::Png {
            film.normalized()
        } else {
            film
        }
    };
    let film = for_format(film, sf.render.integrator == Integrator::Depth);
    write_image(&output, film.width, film.height, &film.pixels, tonemap, exposure).map_err(|e| e.to_string())?;
    if args.aux {
        let (albedo, normal, depth) = acc.aux_films();
        // Normals in [-1, 1] are shown as (n + 1) / 2 in a PNG; floats keep them as they are.
        let normal = if format == ImageFormat::Png {
            Film {
                pixels: normal.pixels.iter().map(|n| n.map(|v| 0.5 * (v + 1.0))).collect(),
                ..normal
            }
        } else {
            normal
        };
        for (name, img) in [
            ("albedo", albedo),
            ("normal", normal),
            ("depth", for_format(depth, true)),
        ] {
            let path = aux_path(&output, name);
            let tone = if format == ImageFormat::Png {
                ToneMap::Clamp
            } else {
                tonemap
            };
            write_image(&path, img.width, img.height, &img.pixels, tone, 0.0).map_err(|e| e.to_string())?;
        }
    }
    if !args.quiet {
        let how = match reason {
            StopReason::Finished => String::new(),
            StopReason::TimeLimit => " (time limit reached)".into(),
            StopReason::Cancelled => " (interrupted: partial image)".into(),
        };
        let spp_mean = acc.total_samples() as f64 / (w as f64 * h as f64);
        eprintln!(
            "wrote {}{how} ({}x{}, {:.1} spp mean of {}, {}, {} built in {:.3} s) in {:.2} s: {} rays, {:.2} Mrays/s",
            output.display(),
            film.width,
            film.height,
            spp_mean,
            sf.render.spp,
            sf.render.integrator.name(),
            sf.scene.accel().name(),
            build_seconds,
            seconds,
            stats.rays,
            stats.rays as f64 / seconds.max(1e-9) / 1e6
        );
        if sf.render.noise_threshold.is_some() {
            eprintln!(
                "adaptive sampling: {} of {} pixels converged",
                acc.converged_pixels(),
                w as u64 * h as u64
            );
        }
        if stats.non_finite_samples > 0 {
            eprintln!(
                "warning: {} samples were NaN or infinite and were dropped",
                stats.non_finite_samples
            );
        }
    }
    if reason == StopReason::Cancelled {
        return Err("interrupted: the image holds the samples rendered so far".into());
    }
    Ok(())
}

/// `out.png` -> `out.albedo.png`.
fn aux_path(output: &Path, name: &str) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = output
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    output.with_file_name(format!("{stem}.{name}.{ext}"))
}

/// What a checkpoint must match to be resumed: the scene file's bytes, the settings that
/// decide the samples, and the image size (the camera).
fn scene_fingerprint(scene: Option<&Path>, sf: &SceneFile) -> u64 {
    let mut h = sf.render.fingerprint();
    let mut add = |bytes: &[u8]| {
        for chunk in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..chunk.len()].copy_from_slice(chunk);
            h = glint_core::sampling::mix64(h ^ u64::from_le_bytes(b));
        }
    };
    match scene {
        Some(p) => add(&std::fs::read(p).unwrap_or_default()),
        None => add(b"showcase"),
    }
    add(format!("{:?}", sf.camera).as_bytes());
    h
}

fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// A flag that Ctrl-C (SIGINT) or SIGTERM sets, so the render stops at the next row and
/// writes what it has. A second Ctrl-C exits at once.
fn signal_flag() -> &'static AtomicBool {
    static FLAG: AtomicBool = AtomicBool::new(false);
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if FLAG.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    });
    &FLAG
}
