//! The GPU front ends: `glint render --device gpu`, `glint info --devices` and `glint bench
//! gpu`. The renderer is glint-gpu's (docs/gpu.md); this module parses, reports and writes.

use crate::render_cmd::{load, RenderArgs};
use clap::{Args, ValueEnum};
use glint_core::film::Film;
use glint_core::render::{render, RenderSettings, RenderStats};
use glint_io::image_out::{write_image, ToneMap};
use glint_io::scene_file::SceneFile;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where `glint render` runs the path tracer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum Device {
    /// glint-core's renderer on the CPU's threads: every feature.
    #[default]
    Cpu,
    /// glint-gpu's WGSL kernel through wgpu: the path integrator and the features listed in docs/gpu.md.
    Gpu,
}

/// The flags of `glint render` the GPU path does not take, refused by name rather than ignored.
fn refuse_cpu_only_flags(args: &RenderArgs, sf: &SceneFile) -> Result<(), String> {
    let flags = [
        ("--aux", args.aux),
        (
            "--denoise (or denoise = true in the scene)",
            (args.denoise || sf.denoise) && !args.no_denoise,
        ),
        ("--checkpoint", args.checkpoint.is_some()),
        ("--resume", args.resume.is_some()),
        ("--frames", args.frames.is_some()),
    ];
    match flags.iter().find(|(_, on)| *on) {
        Some((flag, _)) => Err(glint_gpu::option_refusal("--device gpu", flag, "--device cpu")),
        None => Ok(()),
    }
}

/// `glint render --device gpu`: renders `sf` (overrides applied) on the default adapter and
/// writes the image to `output`.
pub fn render_scene(
    args: &RenderArgs,
    sf: &SceneFile,
    output: &Path,
    tonemap: ToneMap,
    exposure: f32,
) -> Result<(), String> {
    refuse_cpu_only_flags(args, sf)?;
    // The refusals come before the adapter and the progress bar (glint_gpu::render_checked).
    glint_gpu::check(&sf.scene, &sf.render).map_err(|e| e.to_string())?;
    let (w, h) = (sf.camera.width as u64, sf.camera.height as u64);
    let progress = crate::progress::RenderProgress::with_label(sf.render.spp as u64 * w * h, args.quiet, "");
    let start = Instant::now();
    let (film, stats, adapter) = glint_gpu::render_checked(&sf.scene, &sf.camera, &sf.render, &|p| progress.update(p))
        .map_err(|e| e.to_string())?;
    progress.finish();
    let seconds = start.elapsed().as_secs_f64();
    write_image(output, film.width, film.height, &film.pixels, tonemap, exposure).map_err(|e| e.to_string())?;
    if !args.quiet {
        eprintln!(
            "wrote {} ({}x{}, {} spp, path, GPU: {} [{}]) in {seconds:.2} s: {} rays, {:.2} Mrays/s",
            output.display(),
            film.width,
            film.height,
            stats.passes,
            adapter.name,
            adapter.backend,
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

/// `glint info --devices`: the adapters wgpu finds.
pub fn list_devices(as_json: bool) -> Result<(), String> {
    let adapters = glint_gpu::adapters();
    if as_json {
        let list: Vec<_> = adapters
            .iter()
            .map(|a| json!({"name": a.name, "backend": a.backend, "device_type": a.device_type, "driver": a.driver}))
            .collect();
        println!("{}", json!({ "adapters": list }));
        return Ok(());
    }
    if adapters.is_empty() {
        println!("{}", glint_gpu::NO_ADAPTER_HINT);
        return Ok(());
    }
    println!("GPU adapters (wgpu):");
    for a in &adapters {
        println!("  {} — {}, {} ({})", a.name, a.backend, a.device_type, a.driver);
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct GpuBenchArgs {
    #[arg(help = crate::render_cmd::scene_help("the file to time", "the built-in showcase"))]
    pub scene: Option<PathBuf>,
    #[arg(long, default_value_t = 128)]
    pub width: u32,
    #[arg(long, default_value_t = 128)]
    pub height: u32,
    /// Samples per pixel of each render.
    #[arg(long, default_value_t = 8)]
    pub spp: u32,
    /// CPU threads (0 = every core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// One JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One timed render: samples and rays per second.
struct Rate {
    seconds: f64,
    stats: RenderStats,
}

impl Rate {
    fn samples_per_second(&self) -> f64 {
        self.stats.samples as f64 / self.seconds.max(1e-9)
    }
    fn rays_per_second(&self) -> f64 {
        self.stats.rays as f64 / self.seconds.max(1e-9)
    }
}

/// `glint bench gpu`: the same scene, camera and settings (the path integrator, box filter)
/// on the GPU and on the CPU path tracer, in one run. The GPU is timed after a warm-up
/// render (the first one also compiles the pipeline's shader for the driver).
pub fn bench(a: GpuBenchArgs) -> Result<(), String> {
    let mut sf = load(a.scene.as_deref())?;
    let camera = sf.camera.with_size(a.width, a.height).map_err(|e| e.to_string())?;
    let settings = RenderSettings {
        spp: a.spp,
        threads: a.threads,
        integrator: glint_core::integrator::Integrator::Path,
        filter: glint_core::filter::Filter::Box { radius: 0.5 },
        noise_threshold: None,
        time_limit: None,
        ..sf.render
    };
    glint_gpu::check(&sf.scene, &settings).map_err(|e| e.to_string())?;
    let gpu = glint_gpu::Gpu::new().map_err(|e| e.to_string())?;
    let warm = RenderSettings { spp: 1, ..settings };
    gpu.render(&sf.scene, &camera, &warm, &|_| {})
        .map_err(|e| e.to_string())?;
    let start = Instant::now();
    let (gpu_film, stats) = gpu
        .render(&sf.scene, &camera, &settings, &|_| {})
        .map_err(|e| e.to_string())?;
    let g = Rate {
        seconds: start.elapsed().as_secs_f64(),
        stats,
    };
    sf.scene.build_accel(glint_core::scene::Accel::Bvh);
    let start = Instant::now();
    let (cpu_film, stats) = render(&sf.scene, &camera, &settings, &|_| {}).map_err(|e| e.to_string())?;
    let c = Rate {
        seconds: start.elapsed().as_secs_f64(),
        stats,
    };
    let threads = if a.threads == 0 {
        rayon::current_num_threads()
    } else {
        a.threads
    };
    let label = a
        .scene
        .as_ref()
        .map_or("showcase".to_string(), |p| p.display().to_string());
    report(&a, &label, gpu.adapter(), threads, (&g, &gpu_film), (&c, &cpu_film));
    Ok(())
}

fn report(
    a: &GpuBenchArgs,
    label: &str,
    adapter: &glint_gpu::AdapterSummary,
    threads: usize,
    (g, gf): (&Rate, &Film),
    (c, cf): (&Rate, &Film),
) {
    let cpu_adapter = adapter.device_type == "CPU";
    if a.json {
        println!(
            "{}",
            json!({
                "scene": label, "width": a.width, "height": a.height, "spp": a.spp,
                "gpu": {"adapter": adapter.name, "backend": adapter.backend, "device_type": adapter.device_type,
                        "seconds": g.seconds, "samples_per_second": g.samples_per_second(),
                        "rays_per_second": g.rays_per_second(), "rays": g.stats.rays, "image_mean": gf.mean().to_array()},
                "cpu": {"threads": threads, "seconds": c.seconds, "samples_per_second": c.samples_per_second(),
                        "rays_per_second": c.rays_per_second(), "rays": c.stats.rays, "image_mean": cf.mean().to_array()},
                "gpu_over_cpu": g.rays_per_second() / c.rays_per_second().max(1e-9),
                "not_a_benchmark": cpu_adapter,
            })
        );
        return;
    }
    println!(
        "scene: {label}, {}x{}, {} spp, path integrator",
        a.width, a.height, a.spp
    );
    let line = |who: &str, r: &Rate, f: &Film| {
        println!(
            "{who:<40} {:>8.3} s  {:>10.3} Msamples/s  {:>9.3} Mrays/s  (image mean {:.4})",
            r.seconds,
            r.samples_per_second() / 1e6,
            r.rays_per_second() / 1e6,
            f.mean().dot(glam::Vec3::splat(1.0 / 3.0))
        );
    };
    line(&format!("GPU {} ({})", adapter.name, adapter.backend), g, gf);
    line(&format!("CPU path tracer, {threads} thread(s)"), c, cf);
    println!(
        "GPU / CPU rays per second: {:.2}x",
        g.rays_per_second() / c.rays_per_second().max(1e-9)
    );
    if cpu_adapter {
        println!("note: the adapter is a CPU driver (lavapipe?): a correctness tool, not a benchmark");
    }
}
