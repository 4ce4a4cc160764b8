//! `glint bench`: speed measurements (never run as tests: machines are shared and noisy).
//!
//! `glint bench primary` times camera rays only (closest hit, no shading) on a scene or on a
//! generated field of N spheres, and reports the median over several runs.
//! `glint bench rays` traces the ray sets of the shared ray-casting benchmark
//! (`shared/bench`, side by side with Embree; [`crate::bench_rays`]), and `glint bench
//! scaling` measures how the time per ray grows with the sphere count, naive loop vs BVH
//! ([`crate::bench_scaling`]). `glint bench build` times mesh BVH builds
//! ([`crate::bench_build`]).

use crate::render_cmd::load;
use clap::{Args, Subcommand};
use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::integrator::{Integrator, TraceSettings};
use glint_core::material::Material;
use glint_core::render::{render, RenderSettings};
use glint_core::sampling::Rng;
use glint_core::scene::Scene;
use glint_core::texture::Texture;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

#[derive(Subcommand, Debug)]
pub enum BenchWhat {
    /// Primary (camera) rays per second: closest hit only, one ray per pixel centre.
    Primary(PrimaryArgs),
    /// Rays per second on a benchmark scene and ray file (shared/bench/FORMAT.md), timed like
    /// Embree's reference (embree_ref --apis 1); optionally writes the hits (.hit).
    Rays(crate::bench_rays::RaysArgs),
    /// Time per primary ray against the sphere count, naive loop vs BVH (table, JSON, PNG plot).
    Scaling(crate::bench_scaling::ScalingArgs),
    /// Mesh BVH build speed (`Mesh::new`): triangles per second and per CPU-second, SAH cost.
    Build(crate::bench_build::BuildArgs),
    /// Samples and rays per second of the GPU path tracer and, in the same run, the CPU's
    /// (on lavapipe, a CPU Vulkan driver, a correctness tool rather than a benchmark).
    Gpu(crate::gpu_cmd::GpuBenchArgs),
}

#[derive(Args, Debug)]
pub struct PrimaryArgs {
    #[arg(help = crate::render_cmd::scene_help("the file to time", "(and without --spheres) the built-in showcase"))]
    pub scene: Option<PathBuf>,
    /// Instead of a scene, a generated field of this many random spheres.
    #[arg(long, conflicts_with = "scene")]
    pub spheres: Option<usize>,
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 360)]
    pub height: u32,
    /// Timed runs; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Threads (rays per second per core is reported too).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// One JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: BenchArgs) -> Result<(), String> {
    match args.what {
        BenchWhat::Primary(a) => primary(a),
        BenchWhat::Rays(a) => crate::bench_rays::run(a),
        BenchWhat::Scaling(a) => crate::bench_scaling::run(a),
        BenchWhat::Build(a) => crate::bench_build::run(a),
        BenchWhat::Gpu(a) => crate::gpu_cmd::bench(a),
    }
}

/// N random spheres filling a cube, all visible from the camera, with total projected area
/// kept about constant as N grows (so every N covers a similar share of the image).
pub fn sphere_field(n: usize, width: u32, height: u32) -> Result<(Scene, Camera), String> {
    sphere_field_with(n, width, height, true)
}

/// [`sphere_field`], with object names ("sphere 7") or without (empty names, no
/// allocation per sphere: for millions of spheres). The spheres are the same either way.
pub fn sphere_field_with(n: usize, width: u32, height: u32, named: bool) -> Result<(Scene, Camera), String> {
    let mut scene = Scene::new();
    let m = scene.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.8)),
        },
    );
    let mut rng = Rng::new(1, 1);
    let radius = 0.6 / (n.max(1) as f32).cbrt();
    for i in 0..n {
        let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - Vec3::ONE;
        let name = if named { format!("sphere {i}") } else { String::new() };
        scene.add_sphere(name, c * 4.0, radius * 4.0 * 0.5, m);
    }
    let cam =
        Camera::new(Vec3::new(0.0, 0.0, 16.0), Vec3::ZERO, Vec3::Y, 35.0, width, height).map_err(|e| e.to_string())?;
    Ok((scene, cam))
}

fn primary(a: PrimaryArgs) -> Result<(), String> {
    let (scene, camera, label) = match a.spheres {
        Some(n) => {
            let (s, c) = sphere_field(n, a.width, a.height)?;
            (s, c, format!("{n} random spheres"))
        }
        None => {
            let sf = load(a.scene.as_deref())?;
            let cam = sf.camera.with_size(a.width, a.height).map_err(|e| e.to_string())?;
            let label = a
                .scene
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_else(|| "showcase".into());
            (sf.scene, cam, label)
        }
    };
    let settings = RenderSettings {
        spp: 1,
        seed: 0,
        threads: a.threads,
        integrator: Integrator::Depth,
        trace: TraceSettings::default(),
        ..RenderSettings::default()
    };
    let rays = a.width as f64 * a.height as f64;
    let mut times = Vec::with_capacity(a.runs.max(1));
    for _ in 0..a.runs.max(1) {
        let start = Instant::now();
        render(&scene, &camera, &settings, &|_| {}).map_err(|e| e.to_string())?;
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let rays_per_second = rays / median;
    let threads = if a.threads == 0 {
        rayon::current_num_threads()
    } else {
        a.threads
    };
    if a.json {
        println!(
            "{}",
            json!({
                "scene": label, "objects": scene.objects.len(), "width": a.width, "height": a.height,
                "threads": threads, "runs": times.len(), "median_seconds": median,
                "primary_rays_per_second": rays_per_second,
                "primary_rays_per_second_per_core": rays_per_second / threads as f64,
                "accel": "none",
            })
        );
    } else {
        println!(
            "scene: {label} ({} objects), {}x{} primary rays, {threads} thread(s), naive loop",
            scene.objects.len(),
            a.width,
            a.height
        );
        println!(
            "median of {} runs: {:.4} s  ->  {:.3} Mrays/s  ({:.3} Mrays/s per core)",
            times.len(),
            median,
            rays_per_second / 1e6,
            rays_per_second / 1e6 / threads as f64
        );
    }
    Ok(())
}
