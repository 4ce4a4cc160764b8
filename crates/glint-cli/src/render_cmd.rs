//! `glint render`: load a scene (or the showcase), apply command-line overrides, render,
//! write the image atomically.

use crate::progress::RenderProgress;
use clap::Args;
use glint_core::integrator::Integrator;
use glint_core::scene::Accel;
use glint_io::image_out::{write_image, ImageFormat, ToneMap};
use glint_io::mesh_file::load_any;
use glint_io::scene_file::{showcase, SceneFile};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings that override what the scene file says.
#[derive(Args, Debug, Clone)]
pub struct SceneOverrides {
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
    /// Integrator: whitted (the ray tracer), normals or depth (debug views).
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
    let progress = RenderProgress::new(sf.camera.height, args.quiet);
    let start = Instant::now();
    let (film, stats) = glint_core::render::render(&sf.scene, &sf.camera, &sf.render, &|p| progress.update(p))
        .map_err(|e| e.to_string())?;
    let seconds = start.elapsed().as_secs_f64();
    progress.finish();

    // A depth image is in scene units; scale it to [0, 1] so a PNG shows something.
    let film = if sf.render.integrator == Integrator::Depth && format == ImageFormat::Png {
        film.normalized()
    } else {
        film
    };
    write_image(&output, film.width, film.height, &film.pixels, tonemap, exposure).map_err(|e| e.to_string())?;
    if !args.quiet {
        eprintln!(
            "wrote {} ({}x{}, {} spp, {}, {} built in {:.3} s) in {:.2} s: {} rays, {:.2} Mrays/s",
            output.display(),
            film.width,
            film.height,
            sf.render.spp,
            sf.render.integrator.name(),
            sf.scene.accel().name(),
            build_seconds,
            seconds,
            stats.rays,
            stats.rays as f64 / seconds.max(1e-9) / 1e6
        );
        if stats.non_finite_samples > 0 {
            eprintln!(
                "warning: {} samples were NaN or infinite and were dropped",
                stats.non_finite_samples
            );
        }
    }
    Ok(())
}
