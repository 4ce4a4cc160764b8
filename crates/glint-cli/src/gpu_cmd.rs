//! The GPU front ends: `glint render --device gpu`, `glint info --devices` and `glint bench
//! gpu`. The renderer is glint-gpu's (docs/gpu.md); this module parses, reports and writes.

use crate::render_cmd::{load, RenderArgs};
use clap::{Args, ValueEnum};
use glint_core::film::Film;
use glint_core::render::{render, RenderSettings, RenderStats};
use glint_io::render_settings::{render_checkpointed, Checkpoints, Hooks, Outcome};
use glint_io::scene_file::SceneFile;
use serde_json::json;
use std::path::PathBuf;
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

/// `--gpu-kernel`: which driver of the GPU path tracer (glint_gpu::GpuKernel).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum KernelArg {
    /// One invocation per pixel follows its whole path (the default).
    #[default]
    Megakernel,
    /// Stages (generate, extend, shade, connect) over queues of live paths.
    Wavefront,
}

impl KernelArg {
    fn kernel(self) -> glint_gpu::GpuKernel {
        match self {
            KernelArg::Megakernel => glint_gpu::GpuKernel::Megakernel,
            KernelArg::Wavefront => glint_gpu::GpuKernel::Wavefront,
        }
    }
}

/// `glint bench gpu --gpu-kernel`: one driver, or both timed in the same run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum BenchKernels {
    /// The megakernel alone (the default kernel of glint render --device gpu).
    #[default]
    Megakernel,
    /// The wavefront alone.
    Wavefront,
    /// The megakernel, then the wavefront, on the same device, scene and settings.
    Both,
}

impl BenchKernels {
    fn kernels(self) -> Vec<glint_gpu::GpuKernel> {
        use glint_gpu::GpuKernel;
        match self {
            BenchKernels::Megakernel => vec![GpuKernel::Megakernel],
            BenchKernels::Wavefront => vec![GpuKernel::Wavefront],
            BenchKernels::Both => GpuKernel::ALL.to_vec(),
        }
    }
}

/// `glint render --device gpu`'s render: [`glint_gpu::render_checked_with`] on the default
/// adapter, under the same checkpoints, previews, progress and Ctrl-C as a CPU render
/// ([`render_checkpointed`]: `fingerprint` is the GPU's, glint_gpu::checkpoint_fingerprint).
/// Returns the outcome and where it ran, for the summary line.
pub(crate) fn render_on_gpu(
    args: &RenderArgs,
    sf: &SceneFile,
    fingerprint: u64,
    ckpt: &Checkpoints,
    hooks: &Hooks,
) -> Result<(Outcome, String), String> {
    let options = glint_gpu::GpuOptions {
        kernel: args.gpu_kernel.unwrap_or_default().kernel(),
        wave_paths: None,
    };
    let mut adapter = None;
    let (w, h) = (sf.camera.width, sf.camera.height);
    let out = render_checkpointed(w, h, fingerprint, ckpt, hooks, |acc, control| {
        let (stats, reason, a) =
            glint_gpu::render_checked_with(&sf.scene, &sf.camera, &sf.render, &options, acc, control)
                .map_err(|e| e.to_string())?;
        adapter = Some(a);
        Ok((stats, reason))
    })?;
    let device = match adapter {
        Some(a) => format!("GPU: {} [{}], {}", a.name, a.backend, options.kernel.name()),
        None => "GPU".to_string(),
    };
    Ok((out, device))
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
    /// Which GPU kernel to time: megakernel, wavefront, or both (side by side, same run).
    #[arg(long, value_enum, default_value_t = BenchKernels::Megakernel, value_name = "KERNEL")]
    pub gpu_kernel: BenchKernels,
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

/// `glint bench gpu`: the same scene, camera and settings (the path integrator, the file's filter)
/// on the GPU and on the CPU path tracer, in one run. The GPU is timed after a warm-up
/// render (the first one also compiles the pipeline's shader for the driver).
pub fn bench(a: GpuBenchArgs) -> Result<(), String> {
    let mut sf = load(a.scene.as_deref())?;
    let camera = sf.camera.with_size(a.width, a.height).map_err(|e| e.to_string())?;
    let settings = RenderSettings {
        spp: a.spp,
        threads: a.threads,
        integrator: glint_core::integrator::Integrator::Path,
        noise_threshold: None,
        time_limit: None,
        ..sf.render
    };
    glint_gpu::check(&sf.scene, &settings).map_err(|e| e.to_string())?;
    let gpu = glint_gpu::Gpu::new().map_err(|e| e.to_string())?;
    let mut gpu_runs = Vec::new();
    for kernel in a.gpu_kernel.kernels() {
        let options = glint_gpu::GpuOptions {
            kernel,
            wave_paths: None,
        };
        // The first render of a kernel also compiles its pipelines for the driver: untimed.
        let warm = RenderSettings { spp: 1, ..settings };
        gpu.render_with(&sf.scene, &camera, &warm, &options, &|_| {}, None)
            .map_err(|e| format!("{}: {e}", kernel.name()))?;
        let start = Instant::now();
        let (acc, stats) = gpu
            .render_with(&sf.scene, &camera, &settings, &options, &|_| {}, None)
            .map_err(|e| format!("{}: {e}", kernel.name()))?;
        let rate = Rate {
            seconds: start.elapsed().as_secs_f64(),
            stats,
        };
        gpu_runs.push((kernel, rate, acc.film()));
    }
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
    report(&a, &label, gpu.adapter(), threads, &gpu_runs, (&c, &cpu_film));
    Ok(())
}

fn report(
    a: &GpuBenchArgs,
    label: &str,
    adapter: &glint_gpu::AdapterSummary,
    threads: usize,
    gpu_runs: &[(glint_gpu::GpuKernel, Rate, Film)],
    (c, cf): (&Rate, &Film),
) {
    let cpu_adapter = adapter.device_type == "CPU";
    // The first kernel timed (the megakernel unless only the wavefront was asked for) is the
    // one compared with the CPU; with both, the wavefront is compared with the megakernel.
    let (_, g, _) = &gpu_runs[0];
    let wave_over_mega = match gpu_runs {
        [(_, m, _), (_, w, _)] => Some(w.samples_per_second() / m.samples_per_second().max(1e-9)),
        _ => None,
    };
    if a.json {
        let kernels: Vec<_> = gpu_runs
            .iter()
            .map(|(k, r, f)| {
                json!({"kernel": k.name(), "seconds": r.seconds, "samples_per_second": r.samples_per_second(),
                       "rays_per_second": r.rays_per_second(), "rays": r.stats.rays, "image_mean": f.mean().to_array()})
            })
            .collect();
        let (k0, _, gf) = &gpu_runs[0];
        println!(
            "{}",
            json!({
                "scene": label, "width": a.width, "height": a.height, "spp": a.spp,
                "gpu": {"adapter": adapter.name, "backend": adapter.backend, "device_type": adapter.device_type,
                        "kernel": k0.name(), "seconds": g.seconds, "samples_per_second": g.samples_per_second(),
                        "rays_per_second": g.rays_per_second(), "rays": g.stats.rays, "image_mean": gf.mean().to_array()},
                "gpu_kernels": kernels,
                "wavefront_over_megakernel": wave_over_mega,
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
            "{who:<52} {:>8.3} s  {:>10.3} Msamples/s  {:>9.3} Mrays/s  (image mean {:.4})",
            r.seconds,
            r.samples_per_second() / 1e6,
            r.rays_per_second() / 1e6,
            f.mean().dot(glam::Vec3::splat(1.0 / 3.0))
        );
    };
    for (k, r, f) in gpu_runs {
        line(
            &format!("GPU {} ({}), {}", adapter.name, adapter.backend, k.name()),
            r,
            f,
        );
    }
    line(&format!("CPU path tracer, {threads} thread(s)"), c, cf);
    println!(
        "GPU ({}) / CPU rays per second: {:.2}x",
        gpu_runs[0].0.name(),
        g.rays_per_second() / c.rays_per_second().max(1e-9)
    );
    if let Some(r) = wave_over_mega {
        println!("wavefront / megakernel samples per second: {r:.2}x");
    }
    if cpu_adapter {
        println!("note: the adapter is a CPU driver (lavapipe?): a correctness tool, not a benchmark");
    }
}
