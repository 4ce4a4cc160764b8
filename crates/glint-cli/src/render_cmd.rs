//! `glint render`: load a scene (or the showcase), apply command-line overrides, render,
//! write the image atomically.

use crate::progress::RenderProgress;
use clap::Args;
use glint_core::film::{Accumulator, Film};
use glint_core::filter::Filter;
use glint_core::integrator::Integrator;
use glint_core::render::StopReason;
use glint_core::sampler::SamplerKind;
use glint_core::scene::Accel;
use glint_io::image_out::{write_image, ImageFormat, ToneMap};
use glint_io::render_settings::{
    aux_path, fingerprint, parse_accel, parse_filter, parse_integrator, parse_sampler, render_with, Checkpoints, Hooks,
    Outcome, Overrides, SceneSource,
};
use glint_io::scene_file::{showcase, SceneFile};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Settings that override what the scene file says (as glint_io's [`Overrides`], which
/// applies them for every front end).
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
    /// Adaptive sampling: samples every pixel takes before it may stop.
    #[arg(long)]
    pub min_spp: Option<u32>,
    /// Clamp each sample's radiance to this value per channel (removes fireflies, adds bias). Off by default.
    #[arg(long)]
    pub clamp: Option<f32>,
    /// Acceleration structure: bvh (default), or none (test every object: for comparison).
    #[arg(long, value_parser = parse_accel, default_value = "bvh")]
    pub accel: Accel,
}

/// Builds the scene's acceleration structure; returns the seconds it took.
pub fn build_accel(sf: &mut SceneFile, accel: Accel) -> f64 {
    let start = Instant::now();
    sf.scene.build_accel(accel);
    start.elapsed().as_secs_f64()
}

impl SceneOverrides {
    /// The overrides as the shared settings layer takes them.
    pub fn shared(&self, threads: Option<usize>) -> Overrides {
        Overrides {
            width: self.width,
            height: self.height,
            spp: self.spp,
            seed: self.seed,
            integrator: self.integrator,
            max_depth: self.max_depth,
            ray_epsilon: self.ray_epsilon,
            light_samples: self.light_samples,
            sampler: self.sampler,
            filter: self.filter,
            aperture: self.aperture,
            focus_distance: self.focus_distance,
            time_limit: self.time_limit,
            noise_threshold: self.noise_threshold,
            min_spp: self.min_spp,
            clamp: self.clamp,
            threads,
        }
    }

    /// Applies the overrides to a loaded scene; errors name the flag (`--max-depth`).
    pub fn apply(&self, sf: &mut SceneFile) -> Result<(), String> {
        apply_shared(self.camera.as_deref(), &self.shared(None), sf)
    }
}

/// Picks the `--camera` (if given), then applies shared overrides to a scene file; errors
/// name the command-line flag.
fn apply_shared(camera: Option<&str>, o: &Overrides, sf: &mut SceneFile) -> Result<(), String> {
    if let Some(c) = camera {
        sf.select_camera(c).map_err(|e| format!("--camera: {e}"))?;
    }
    o.apply(&mut sf.camera, &mut sf.render)
        .map_err(|e| format!("--{}: {}", e.setting.replace('_', "-"), e.message))
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[arg(help = scene_help("the file to render", "renders the built-in showcase"))]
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
    /// NAME.normal.EXT (the first non-specular surface, seen through mirrors and glass),
    /// NAME.depth.EXT (the first hit's distance); linear, best as .exr or .pfm.
    #[arg(long)]
    pub aux: bool,
    /// Denoise the image with Intel Open Image Denoise (guided by the path tracer's albedo and
    /// normals) and write the denoised image to --output. Needs the OIDN library: see
    /// docs/denoise.md. The scene's [render] table can ask for it too (denoise = true).
    #[arg(long)]
    pub denoise: bool,
    /// Do not denoise, even if the scene's [render] table says denoise = true.
    #[arg(long, conflicts_with = "denoise")]
    pub no_denoise: bool,
    /// With denoising: also write the image as rendered, before denoising, as NAME.noisy.EXT.
    #[arg(long)]
    pub keep_noisy: bool,
    /// Save the render's state to this file now and then (and when stopped), to --resume later.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 60.0)]
    pub checkpoint_interval: f32,
    /// While rendering, write the image so far to this file every --preview-interval seconds
    /// (denoised with --denoise), to look at a long render as it converges.
    #[arg(long, value_name = "IMAGE")]
    pub preview: Option<PathBuf>,
    /// Seconds between previews.
    #[arg(long, default_value_t = 5.0, requires = "preview")]
    pub preview_interval: f32,
    /// Continue the render saved in this checkpoint (same scene and settings; --spp may grow).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// No progress bar and no summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Render an animated scene at this time, in seconds (default 0).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "frames")]
    pub time: Option<f32>,
    /// Render the frames A to B of an animated scene (frame n at time n / fps), one image
    /// each: -o names them with a run of # for the zero-padded frame number
    /// (out/frame_####.exr). Frames already written are skipped; an interrupted frame
    /// resumes from its checkpoint (the output's name with .ckpt).
    #[arg(long, value_parser = crate::frames::parse_frames)]
    pub frames: Option<(u32, u32)>,
    /// Frames per second for --frames (default: the scene file's, else 24).
    #[arg(long, requires = "frames")]
    pub fps: Option<f32>,
    /// Motion blur: the shutter is open from OPEN to CLOSE seconds after the frame's time
    /// (--time, or n / fps for frame n), and every camera ray samples its own time in it
    /// (default: the scene file's `[camera] shutter`, else an instant). 0,0 is an instant.
    #[arg(long, value_name = "OPEN,CLOSE", allow_hyphen_values = true, value_parser = crate::frames::parse_shutter)]
    pub shutter: Option<(f32, f32)>,
    /// Where the path tracer runs: cpu, or gpu (a WGSL kernel through wgpu: the path
    /// integrator and the features docs/gpu.md lists; it refuses the others by name).
    #[arg(long, value_enum, default_value_t = crate::gpu_cmd::Device::Cpu)]
    pub device: crate::gpu_cmd::Device,
    /// With --device gpu: which driver of the GPU path tracer runs, megakernel (the default)
    /// or wavefront (stages over queues of live paths, docs/gpu.md); the same image either way.
    #[arg(long, value_enum, value_name = "KERNEL")]
    pub gpu_kernel: Option<crate::gpu_cmd::KernelArg>,
}

/// The help of a command's scene argument: what it is for, the formats glint reads (from
/// the format registry) and what the command does without one.
pub fn scene_help(what: &str, without: &str) -> String {
    let formats = glint_io::formats::describe(|_| true);
    format!(
        "Scene file: {what}; one of {formats} (the TOML format is in docs/scene-format.md). Without one, {without}."
    )
}

/// Loads the scene named on the command line, or the showcase, and prints its warnings
/// (what the file says that glint skipped) to stderr.
pub fn load(scene: Option<&Path>) -> Result<SceneFile, String> {
    let sf = match scene {
        Some(path) => glint_io::formats::load(path).map_err(|e| e.to_string())?,
        None => showcase(),
    };
    for w in &sf.warnings {
        eprintln!("warning: {w}");
    }
    Ok(sf)
}

pub fn run(args: RenderArgs) -> Result<(), String> {
    let loaded = load(args.scene.as_deref())?;
    if args.frames.is_some() {
        return crate::frames::run(&args, &loaded);
    }
    let sf = crate::frames::at_time(&loaded, args.time.unwrap_or(0.0), args.shutter)?;
    render_scene(&args, sf, None)
}

/// One frame of a sequence: where it goes, its checkpoint, and how progress names it.
pub struct FrameJob {
    pub label: String,
    pub output: PathBuf,
    pub checkpoint: PathBuf,
}

/// Renders a loaded scene (at its time) and writes it to `-o`, or to `frame`'s output.
/// An interrupted frame of a sequence writes no image (its checkpoint keeps the samples),
/// so that a partial image is never taken for a finished frame.
pub fn render_scene(args: &RenderArgs, mut sf: SceneFile, frame: Option<&FrameJob>) -> Result<(), String> {
    apply_shared(
        args.overrides.camera.as_deref(),
        &args.overrides.shared(args.threads),
        &mut sf,
    )?;
    let tonemap = args.tonemap.unwrap_or(sf.tonemap);
    let exposure = args.exposure.unwrap_or(sf.exposure);
    if !exposure.is_finite() {
        return Err("--exposure must be a finite number of stops".into());
    }
    let output = match frame {
        Some(f) => f.output.clone(),
        None => default_output(args),
    };
    // Fail on a bad output name, or a denoiser that is not there, before spending time on the render.
    let format = ImageFormat::from_path(&output).map_err(|e| e.to_string())?;
    if args.gpu_kernel.is_some() && args.device != crate::gpu_cmd::Device::Gpu {
        return Err("--gpu-kernel chooses the GPU's kernel: add --device gpu (or drop --gpu-kernel)".into());
    }
    let gpu = args.device == crate::gpu_cmd::Device::Gpu;
    if gpu {
        // What the kernel lacks is refused by name before anything else (an adapter too).
        glint_gpu::check(&sf.scene, &sf.render).map_err(|e| e.to_string())?;
    }
    let denoise = denoise_wanted(args, &sf)?;
    // The GPU builds its own trees (glint-gpu flattens the scene).
    let build_seconds = if gpu {
        0.0
    } else {
        build_accel(&mut sf, args.overrides.accel)
    };
    let source = match args.scene.as_deref() {
        Some(p) => SceneSource::File(p),
        None => SceneSource::Showcase,
    };
    let fingerprint = crate::frames::fingerprint_at(fingerprint(source, &sf.camera, &sf.render), &sf);
    let fingerprint = if gpu {
        glint_gpu::checkpoint_fingerprint(fingerprint)
    } else {
        fingerprint
    };
    let mut checkpoints = Checkpoints {
        save: args.checkpoint.clone(),
        interval: Duration::from_secs_f32(args.checkpoint_interval.max(0.0)),
        resume: args.resume.clone(),
    };
    if let Some(f) = frame {
        checkpoints.save = Some(f.checkpoint.clone());
        checkpoints.resume = f.checkpoint.exists().then(|| f.checkpoint.clone());
    }
    let (w, h) = (sf.camera.width, sf.camera.height);
    let samples = sf.render.spp as u64 * w as u64 * h as u64;
    let label = frame.map_or("", |f| f.label.as_str());
    let progress = RenderProgress::with_label(samples, args.quiet, label);
    let preview_format = match &args.preview {
        Some(p) => Some(ImageFormat::from_path(p).map_err(|e| format!("--preview: {e}"))?),
        None => None,
    };
    if !(args.preview_interval.is_finite() && args.preview_interval > 0.0) {
        return Err("--preview-interval must be a positive number of seconds".into());
    }
    let show = |acc: &Accumulator| {
        let (Some(path), Some(format)) = (&args.preview, preview_format) else {
            return;
        };
        let target = Target {
            path,
            format,
            tonemap,
            exposure,
            denoise,
        };
        // A preview that cannot be made is reported, and the render goes on.
        if let Err(e) = preview_image(&sf, acc, &target).and_then(|film| target.write(path, &film)) {
            eprintln!("warning: --preview: {e}");
        }
    };
    let hooks = Hooks {
        progress: &|p| progress.update(p),
        cancel: Some(signal_flag()),
        warn: &|w| eprintln!("warning: {w}"),
        preview: args.preview.as_ref().map(|_| {
            (
                Duration::from_secs_f32(args.preview_interval),
                &show as &(dyn Fn(&Accumulator) + Sync),
            )
        }),
    };
    let (out, device) = if gpu {
        crate::gpu_cmd::render_on_gpu(args, &sf, fingerprint, &checkpoints, &hooks)?
    } else {
        let out = render_with(&sf.scene, &sf.camera, &sf.render, fingerprint, &checkpoints, &hooks)?;
        let built = format!("{} built in {build_seconds:.3} s", sf.scene.accel().name());
        (out, built)
    };
    progress.finish();
    if out.reason == StopReason::Cancelled && frame.is_some() {
        return Err(format!(
            "interrupted: {} keeps the samples of {label}; run the same command again to resume",
            checkpoints.save.as_deref().unwrap_or(&output).display()
        ));
    }
    let target = Target {
        path: &output,
        format,
        tonemap,
        exposure,
        denoise,
    };
    let film = write_outputs(args, &sf, &out.acc, &target)?;
    if !args.quiet {
        summary(&sf, &out, &output, &film, &device);
    }
    if out.reason == StopReason::Cancelled {
        return Err("interrupted: the image holds the samples rendered so far".into());
    }
    Ok(())
}

/// `-o`, or showcase.png, or the scene file's name with .png, in the current folder.
pub fn default_output(args: &RenderArgs) -> PathBuf {
    args.output.clone().unwrap_or_else(|| match &args.scene {
        None => PathBuf::from("showcase.png"),
        Some(p) => PathBuf::from(p.file_stem().unwrap_or_default()).with_extension("png"),
    })
}

/// A depth image is in scene units; scaled to [0, 1] in a PNG so that it shows something.
fn for_format(film: Film, depth: bool, format: ImageFormat) -> Film {
    if depth && format == ImageFormat::Png {
        film.normalized()
    } else {
        film
    }
}

/// Where and how the image goes: the output, its format, for PNG the tone mapping, and
/// whether it is denoised first.
struct Target<'a> {
    path: &'a Path,
    format: ImageFormat,
    tonemap: ToneMap,
    exposure: f32,
    denoise: bool,
}

impl Target<'_> {
    fn write(&self, path: &Path, film: &Film) -> Result<(), String> {
        write_image(path, film.width, film.height, &film.pixels, self.tonemap, self.exposure).map_err(|e| e.to_string())
    }
}

/// Whether to denoise (--denoise, or the scene's `denoise = true` unless --no-denoise),
/// checking that the OIDN library loads; --keep-noisy alone is an error.
fn denoise_wanted(args: &RenderArgs, sf: &SceneFile) -> Result<bool, String> {
    let denoise = (args.denoise || sf.denoise) && !args.no_denoise;
    if args.keep_noisy && !denoise {
        return Err("--keep-noisy keeps the image before denoising: it needs --denoise \
                    (or denoise = true in the scene's [render] table)"
            .into());
    }
    if denoise {
        glint_denoise::available().map_err(|e| format!("--denoise: {e}"))?;
        if !glint_denoise::guided(sf.render.integrator) {
            eprintln!(
                "warning: --denoise: the {} integrator makes no albedo or normal images; the image is denoised alone \
                 (--integrator path gives the denoiser its guides)",
                sf.render.integrator.name()
            );
        }
    }
    Ok(denoise)
}

/// The image to write to --output: the render, denoised when asked. With --keep-noisy,
/// or when the denoiser fails, the render as it is goes to NAME.noisy.EXT first, so that a
/// failed denoise loses no render time and --output never holds an image it does not name.
fn final_image(args: &RenderArgs, sf: &SceneFile, acc: &Accumulator, target: &Target) -> Result<Film, String> {
    let depth = sf.render.integrator == Integrator::Depth;
    if !target.denoise {
        return Ok(for_format(acc.film(), depth, target.format));
    }
    let noisy_path = aux_path(target.path, "noisy");
    if args.keep_noisy {
        target.write(&noisy_path, &for_format(acc.film(), depth, target.format))?;
    }
    match glint_denoise::denoise_render(acc, sf.render.integrator) {
        Ok(film) => Ok(for_format(film, depth, target.format)),
        Err(e) => {
            if !args.keep_noisy {
                target.write(&noisy_path, &for_format(acc.film(), depth, target.format))?;
            }
            Err(format!(
                "--denoise: {e}\nnothing was written to {}; the image before denoising is in {}",
                target.path.display(),
                noisy_path.display()
            ))
        }
    }
}

/// The preview of a render in progress: the image so far, denoised when the render will be.
fn preview_image(sf: &SceneFile, acc: &Accumulator, target: &Target) -> Result<Film, String> {
    let depth = sf.render.integrator == Integrator::Depth;
    let film = if target.denoise {
        glint_denoise::denoise_render(acc, sf.render.integrator).map_err(|e| e.to_string())?
    } else {
        acc.film()
    };
    Ok(for_format(film, depth, target.format))
}

/// Writes the image (denoised when asked; with --aux the auxiliary images too); returns the
/// image's film.
fn write_outputs(args: &RenderArgs, sf: &SceneFile, acc: &Accumulator, target: &Target) -> Result<Film, String> {
    let film = final_image(args, sf, acc, target)?;
    target.write(target.path, &film)?;
    let output = target.path;
    if !args.aux {
        return Ok(film);
    }
    let (format, tonemap) = (target.format, target.tonemap);
    let (albedo, normal, depth) = acc.aux_films();
    let png = format == ImageFormat::Png;
    // Normals in [-1, 1] are shown as (n + 1) / 2 in a PNG; floats keep them as they are.
    let normal = if png {
        Film {
            pixels: normal.pixels.iter().map(|n| n.map(|v| 0.5 * (v + 1.0))).collect(),
            ..normal
        }
    } else {
        normal
    };
    let tone = if png { ToneMap::Clamp } else { tonemap };
    for (name, img) in [
        ("albedo", albedo),
        ("normal", normal),
        ("depth", for_format(depth, true, format)),
    ] {
        let path = aux_path(output, name);
        write_image(&path, img.width, img.height, &img.pixels, tone, 0.0).map_err(|e| e.to_string())?;
    }
    Ok(film)
}

/// What was written, how long it took, and what went wrong along the way.
/// `device`: where it rendered, e.g. "bvh built in 0.012 s" or "GPU: NAME [vulkan], megakernel".
fn summary(sf: &SceneFile, out: &Outcome, output: &Path, film: &Film, device: &str) {
    let how = match out.reason {
        StopReason::Finished => "",
        StopReason::TimeLimit => " (time limit reached)",
        StopReason::Cancelled => " (interrupted: partial image)",
    };
    let pixels = film.width as u64 * film.height as u64;
    let (stats, seconds) = (&out.stats, out.seconds);
    eprintln!(
        "wrote {}{how} ({}x{}, {:.1} spp mean of {}, {}, {device}) in {:.2} s: {} rays, {:.2} Mrays/s",
        output.display(),
        film.width,
        film.height,
        out.acc.total_samples() as f64 / pixels as f64,
        sf.render.spp,
        sf.render.integrator.name(),
        seconds,
        stats.rays,
        stats.rays as f64 / seconds.max(1e-9) / 1e6
    );
    if sf.render.noise_threshold.is_some() {
        eprintln!(
            "adaptive sampling: {} of {pixels} pixels converged",
            out.acc.converged_pixels()
        );
    }
    if stats.non_finite_samples > 0 {
        eprintln!(
            "warning: {} samples were NaN or infinite and were dropped",
            stats.non_finite_samples
        );
    }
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
