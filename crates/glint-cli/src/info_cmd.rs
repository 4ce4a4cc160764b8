//! `glint info`: what a scene holds and what its acceleration structure costs, in numbers,
//! so that changes to the BVH builder are judged by measurement.

use crate::render_cmd::{build_accel, load};
use crate::vec_arg::vec;
use clap::Args;
use glint_core::scene::{Accel, BvhStats, Scene, SceneMemory};
use glint_io::scene_file::SceneFile;
use glint_io::trace_json::{num, v3};
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    #[arg(help = crate::render_cmd::scene_help("the file to describe", "describes the built-in showcase"))]
    pub scene: Option<PathBuf>,
    /// One JSON object (keys: objects, triangles, unique_triangles, lights, bounds, bytes, ...).
    #[arg(long)]
    pub json: bool,
    /// Which of the file's cameras the image size is given for, by name or index.
    #[arg(long)]
    pub camera: Option<String>,
    /// List the GPU adapters wgpu finds (name, backend, device type) instead of a scene.
    #[arg(long)]
    pub devices: bool,
}

pub fn run(args: InfoArgs) -> Result<(), String> {
    if args.devices {
        return crate::gpu_cmd::list_devices(args.json);
    }
    let mut sf = load(args.scene.as_deref())?;
    if let Some(c) = &args.camera {
        sf.select_camera(c)?;
    }
    // Median of three builds: the first one also pays for page faults.
    let mut times: Vec<f64> = (0..3).map(|_| build_accel(&mut sf, Accel::Bvh)).collect();
    times.sort_by(f64::total_cmp);
    let build_seconds = times[1];
    let facts = Facts::of(&sf.scene, build_seconds);
    if args.json {
        print_json(&sf, &facts);
    } else {
        let name = args
            .scene
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "built-in showcase".into());
        print_text(&sf, &facts, &name);
    }
    Ok(())
}

/// What `glint info` reports of a scene whose BVH is built.
struct Facts<'a> {
    kinds: Vec<(&'a str, usize)>,
    triangles: usize,
    mem: SceneMemory,
    stats: Option<BvhStats>,
    bounds: Option<(glam::Vec3, glam::Vec3)>,
    per_triangle: Option<f64>,
    build_seconds: f64,
    meshes: Option<MeshBuilds>,
}

impl<'a> Facts<'a> {
    fn of(scene: &'a Scene, build_seconds: f64) -> Facts<'a> {
        let mem = scene.memory();
        let per_triangle =
            (mem.unique_triangles > 0).then(|| (mem.meshes + mem.accel) as f64 / mem.unique_triangles as f64);
        let mut kinds: Vec<(&str, usize)> = Vec::new();
        for o in &scene.objects {
            match kinds.iter_mut().find(|(k, _)| *k == o.shape.kind()) {
                Some((_, n)) => *n += 1,
                None => kinds.push((o.shape.kind(), 1)),
            }
        }
        Facts {
            kinds,
            triangles: scene.objects.iter().map(|o| o.shape.triangle_count()).sum(),
            mem,
            stats: scene.accel_stats(),
            bounds: scene.bounds(),
            per_triangle,
            build_seconds,
            meshes: mesh_builds(scene),
        }
    }
}

/// `--json`: one object.
fn print_json(sf: &SceneFile, f: &Facts) {
    let (scene, mem, meshes) = (&sf.scene, &f.mem, f.meshes);
    let out = json!({
        "objects": scene.objects.len(),
        "object_kinds": f.kinds.iter().map(|(k, n)| (k.to_string(), json!(n))).collect::<serde_json::Map<_, _>>(),
        "triangles": f.triangles,
        "unique_triangles": mem.unique_triangles,
        "lights": scene.lights.len(),
        "materials": scene.materials.len(),
        "bounds": f.bounds.map(|(lo, hi)| json!({"min": [lo.x, lo.y, lo.z], "max": [hi.x, hi.y, hi.z]})),
        "bytes": mem.total(),
        "bytes_objects": mem.objects,
        "bytes_meshes": mem.meshes,
        "bytes_accel": mem.accel,
        "bytes_per_triangle": f.per_triangle,
        "build_seconds": f.build_seconds,
        "mesh_build_seconds": meshes.map(|m| m.seconds),
        "mesh_build_triangles": meshes.map(|m| m.triangles),
        "mesh_build_triangles_per_second": meshes.map(|m| m.rate()),
        "mesh_bvh_sah_cost": meshes.map(|m| m.largest_sah_cost),
        "bvh": f.stats.map(|s| json!({
            "primitives": s.primitives, "unbounded": s.unbounded, "nodes": s.nodes, "leaves": s.leaves,
            "max_depth": s.max_depth, "max_leaf_size": s.max_leaf_size, "sah_cost": s.sah_cost,
            "block_sah_cost": s.block_sah_cost, "leaf_block": s.leaf_block,
        })),
        "image": [sf.camera.width, sf.camera.height],
        "cameras": sf.cameras.iter().map(|c| json!({
            "name": c.name, "eye": v3(c.camera.eye), "look_at": v3(c.camera.look_at),
            "vfov": num(c.camera.vfov_degrees), "image": [c.camera.width, c.camera.height],
            "selected": c.camera == sf.camera,
        })).collect::<Vec<_>>(),
        "spp": sf.render.spp,
        "animation": sf.animation.as_ref().map(|a| json!({
            "start": a.start, "end": a.end, "fps": a.fps_or_default(), "fps_from_file": a.fps.is_some(),
            "animated": a.animated,
            "shutter": a.shutter.map(|(o, c)| [o, c]),
        })),
        "warnings": sf.warnings,
    });
    println!("{out}");
}

/// The table for people.
fn print_text(sf: &SceneFile, f: &Facts, name: &str) {
    let Facts {
        kinds,
        triangles,
        mem,
        stats,
        bounds,
        per_triangle,
        build_seconds,
        meshes,
    } = f;
    let scene = &sf.scene;
    println!("scene       {name}");
    let kinds_text: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("objects     {} ({})", scene.objects.len(), kinds_text.join(", "));
    println!("triangles   {triangles} placed, {} stored", mem.unique_triangles);
    println!("lights      {}", scene.lights.len());
    println!("materials   {}", scene.materials.len());
    if let Some(a) = &sf.animation {
        let fps = a.fps_or_default();
        let whence = if a.fps.is_some() { "" } else { " (default)" };
        println!(
            "animation   {} s to {} s at {fps} fps{whence}: frames {} to {}, {} animated",
            a.start,
            a.end,
            (a.start * fps).floor(),
            (a.end * fps).ceil(),
            a.animated
        );
        if let Some((open, close)) = a.shutter {
            println!("shutter     {open} s to {close} s after each frame's time (motion blur: --shutter overrides it)");
        }
    }
    match bounds {
        Some((lo, hi)) => println!("bounds      {} to {}", vec(*lo), vec(*hi)),
        None => println!("bounds      none (only unbounded shapes)"),
    }
    println!(
        "memory      {} bytes: objects {}, meshes with their BVHs {}, top-level BVH {}",
        mem.total(),
        mem.objects,
        mem.meshes,
        mem.accel
    );
    if let Some(b) = per_triangle {
        println!("            {b:.1} bytes per stored triangle (mesh + BVHs)");
    }
    if let Some(s) = stats {
        println!(
            "top BVH     {} primitives (+{} unbounded), {} nodes, {} leaves, depth {}, largest leaf {}, {}",
            s.primitives,
            s.unbounded,
            s.nodes,
            s.leaves,
            s.max_depth,
            s.max_leaf_size,
            s.sah_summary(2)
        );
    }
    println!("build       {build_seconds:.4} s (top-level BVH, median of 3)");
    if let Some(m) = meshes {
        // Small meshes build in microseconds: milliseconds with three decimals then.
        let time = if m.seconds >= 0.1 {
            format!("{:.3} s", m.seconds)
        } else {
            format!("{:.3} ms", m.seconds * 1e3)
        };
        println!(
            "mesh BVHs   {} for {} triangles in {} meshes, {:.2} M triangles/s on {} thread(s) \
             (Mesh::new: validation, binned SAH build, 8-wide collapse, triangle blocks; median of 3); \
             SAH cost of the largest {:.2}",
            time,
            m.triangles,
            m.meshes,
            m.rate() / 1e6,
            rayon::current_num_threads(),
            m.largest_sah_cost
        );
    }
    println!(
        "image       {}x{}, {} spp, {}",
        sf.camera.width,
        sf.camera.height,
        sf.render.spp,
        sf.render.integrator.name()
    );
    for (i, c) in sf.cameras.iter().enumerate() {
        let mark = if c.camera == sf.camera { " (used)" } else { "" };
        let head = if i == 0 { "cameras" } else { "" };
        println!(
            "{head:<11} {i} '{}': eye {}, looking at {}, {} degrees vertical, {}x{}{mark}",
            c.name,
            vec(c.camera.eye),
            vec(c.camera.look_at),
            crate::vec_arg::num(c.camera.vfov_degrees),
            c.camera.width,
            c.camera.height
        );
    }
}

/// How long the scene's meshes take to build (each shared mesh once).
#[derive(Clone, Copy)]
struct MeshBuilds {
    meshes: usize,
    triangles: usize,
    seconds: f64,
    largest_sah_cost: f64,
}

impl MeshBuilds {
    fn rate(&self) -> f64 {
        self.triangles as f64 / self.seconds.max(1e-12)
    }
}

/// Rebuilds every unique mesh of the scene from its triangles (`Mesh::new`, as a loader
/// does), three times, and takes the median of the total; `None` without meshes. The core
/// cannot time its own builds (it runs in WebAssembly, where there is no clock), so the
/// loaders' builds are repeated here.
fn mesh_builds(scene: &glint_core::scene::Scene) -> Option<MeshBuilds> {
    let unique = scene.unique_meshes();
    if unique.is_empty() {
        return None;
    }
    let inputs: Vec<(Vec<glam::Vec3>, Vec<[u32; 3]>)> = unique
        .iter()
        .map(|m| {
            let (positions, _, _) = m.corners();
            let tris = (0..positions.len() as u32 / 3)
                .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
                .collect();
            (positions, tris)
        })
        .collect();
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            // Copies made and meshes dropped outside the timed part.
            let copies = inputs.clone();
            let t0 = std::time::Instant::now();
            let built: Vec<_> = copies
                .into_iter()
                .map(|(p, t)| glint_core::mesh::Mesh::new(p, t, None, None))
                .collect();
            let seconds = t0.elapsed().as_secs_f64();
            drop(std::hint::black_box(built));
            seconds
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let largest = unique.iter().max_by_key(|m| m.triangle_count())?;
    Some(MeshBuilds {
        meshes: unique.len(),
        triangles: unique.iter().map(|m| m.triangle_count()).sum(),
        seconds: times[1],
        largest_sah_cost: largest.bvh().stats().sah_cost,
    })
}
