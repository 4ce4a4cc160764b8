//! `glint bench rays SCENE.scn RAYS.ray`: glint's ray queries on the rays of the shared
//! ray-casting benchmark (`shared/bench`), timed exactly like its Embree reference
//! (`embree_ref --apis 1`), with the hits written in the benchmark's `.hit` format so that
//! `compare.py` can check them ray by ray against Embree or the float64 reference.

use crate::bench_files::{self, encode_hits, read_rays, read_scene, HitRecord, RayData, SceneData, SceneGeometry};
use crate::bench_timing::{self, count_work, measure, trace_pass, BenchRay, Kernel, Measurement, Work};
use clap::Args;
use glam::Vec3;
use glint_core::material::Material;
use glint_core::ray::Ray;
use glint_core::scene::{Accel, Scene};
use glint_core::shape::{Shape, Sphere};
use glint_core::texture::Texture;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

/// The producer name written into hit files.
pub const PRODUCER: &str = concat!(
    "glint-",
    env!("CARGO_PKG_VERSION_MAJOR"),
    ".",
    env!("CARGO_PKG_VERSION_MINOR")
);

#[derive(Args, Debug)]
pub struct RaysArgs {
    /// Scene file (.scn, shared/bench/FORMAT.md).
    pub scene: PathBuf,
    /// Ray file (.ray) made for that scene.
    pub rays: PathBuf,
    /// Write the t and primitive id of every ray here (.hit format), atomically.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// One JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Thread counts to time, e.g. "1,all" or "1,2" ("all" = every core).
    #[arg(long, default_value = "1,all")]
    pub threads: String,
    /// Timed repetitions per thread count; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub reps: usize,
    /// Each repetition traces the whole set as often as it takes to last this long (s).
    #[arg(long, default_value_t = 0.25)]
    pub min_rep_time: f64,
    /// Acceleration structure: bvh, or none (the naive loop over objects).
    #[arg(long, default_value = "bvh", value_parser = parse_accel)]
    pub accel: Accel,
    /// Builds timed per thread count; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub build_reps: usize,
    /// Count nodes and primitive tests on at most this many rays (every k-th ray, as
    /// bvh_stats --max-rays does); 0 = skip.
    #[arg(long, default_value_t = 100_000)]
    pub stats_max_rays: usize,
}

fn parse_accel(s: &str) -> Result<Accel, String> {
    Accel::from_name(s).ok_or_else(|| format!("unknown accel '{s}'; expected one of {}", Accel::NAMES.join(", ")))
}

/// The scene as glint objects, and how to rebuild it for timing.
enum Built {
    Spheres,
    Mesh(crate::bench_mesh::MeshInfo),
}

fn sphere_scene(spheres: &[[f32; 4]]) -> Scene {
    let mut scene = Scene::new();
    let m = scene.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.8)),
        },
    );
    scene.objects.reserve(spheres.len());
    for s in spheres {
        // Empty names: no allocation per object.
        scene.add_object(
            String::new(),
            Shape::Sphere(Sphere::new(Vec3::new(s[0], s[1], s[2]), s[3])),
            m,
        );
    }
    scene
}

/// One median build time: (threads, median, min, max) in seconds.
type BuildTime = (usize, f64, f64, f64);

/// The scene and rays as read, and how long reading took.
struct Input {
    data: SceneData,
    rayset: RayData,
    load_scene_s: f64,
    load_rays_s: f64,
}

/// The scene built for tracing, and what building it took.
struct BuildPhase {
    scene: Scene,
    built: Built,
    builds: Vec<BuildTime>,
    what_built: &'static str,
}

/// The trace measurements per thread count, with the records differing from the first
/// count's, and the hits of the first.
struct TracePhase {
    kernel: Kernel,
    rays: Vec<BenchRay>,
    measurements: Vec<(Measurement, usize)>,
    hits: Vec<HitRecord>,
    hit_count: usize,
    hit_fraction: f64,
}

/// Work per ray: the stride, the counts, and the part inside the mesh's own BVH.
type WorkPhase = Option<(usize, Work, Option<Work>)>;

pub fn run(a: RaysArgs) -> Result<(), String> {
    let threads = bench_timing::parse_threads(&a.threads)?;
    if !(a.min_rep_time >= 0.0 && a.min_rep_time.is_finite()) {
        return Err(format!(
            "--min-rep-time {} must be a number of seconds >= 0",
            a.min_rep_time
        ));
    }
    let say = |s: String| {
        if !a.json {
            println!("{s}");
        }
    };
    let input = load(&a, &say)?;
    let build = build_scene(&a, &input.data, &threads)?;
    report_build(&build, a.build_reps, &say);
    let trace = trace_rays(&a, &input, &build, &threads, &say);
    let n = input.rayset.rays.len();
    let work = (a.stats_max_rays > 0 && n > 0).then(|| {
        let stride = n.div_ceil(a.stats_max_rays).max(1);
        let mesh = crate::bench_mesh::count_mesh_work(&build.scene, trace.kernel, &trace.rays, stride);
        (
            stride,
            count_work(&build.scene, trace.kernel, &trace.rays, stride),
            mesh,
        )
    });
    if let Some((stride, w, mesh)) = &work {
        say(format!(
            "work per ray ({} rays, stride {stride}): {}",
            w.rays,
            w.describe()
        ));
        if let Some(m) = mesh {
            say(format!("  of which inside the mesh's own BVH: {}", m.describe()));
        }
    }
    if let Some(path) = &a.out {
        let bytes = encode_hits(trace.kernel.query(), input.rayset.content_id, PRODUCER, &trace.hits);
        bench_files::write_atomically(path, &bytes)?;
        say(format!("wrote {} ({n} records)", path.display()));
    }
    if a.json {
        println!("{}", json_report(&a, &threads, &input, &build, &trace, &work));
    }
    Ok(())
}

/// Reads the scene and the rays (not timed as part of the benchmark).
fn load(a: &RaysArgs, say: &dyn Fn(String)) -> Result<Input, String> {
    let t0 = Instant::now();
    let data = read_scene(&a.scene)?;
    let load_scene_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let rayset = read_rays(&a.rays)?;
    let load_rays_s = t0.elapsed().as_secs_f64();
    if rayset.scene_content_id != data.content_id {
        eprintln!(
            "warning: {} was made for another scene (its scene content id {:016x} is not {}'s {:016x})",
            a.rays.display(),
            rayset.scene_content_id,
            a.scene.display(),
            data.content_id
        );
    }
    say(format!(
        "glint bench rays: scene {} ({} {}), rays {} ({}, {} query), accel {}",
        data.name,
        data.prims(),
        data.kind_name(),
        rayset.name,
        rayset.rays.len(),
        rayset.query.name(),
        a.accel.name()
    ));
    say(format!(
        "load: scene {load_scene_s:.3} s, rays {load_rays_s:.3} s (not timed below)"
    ));
    Ok(Input {
        data,
        rayset,
        load_scene_s,
        load_rays_s,
    })
}

/// Builds the scene `build_reps` times per thread count (the median is reported); the
/// last build is kept.
fn build_scene(a: &RaysArgs, data: &SceneData, threads: &[usize]) -> Result<BuildPhase, String> {
    let mut builds: Vec<BuildTime> = Vec::new();
    let mut scene = match &data.geometry {
        SceneGeometry::Spheres(s) => sphere_scene(s),
        SceneGeometry::Triangles { .. } => Scene::new(),
    };
    let mut built = Built::Spheres;
    for &t in threads {
        let pool = bench_timing::pool(t)?;
        let mut times = Vec::new();
        for _ in 0..a.build_reps.max(1) {
            let secs = match &data.geometry {
                SceneGeometry::Spheres(_) => {
                    // Drop the previous tree outside the timed region.
                    scene.build_accel(Accel::None);
                    let t0 = Instant::now();
                    pool.install(|| scene.build_accel(a.accel));
                    t0.elapsed().as_secs_f64()
                }
                SceneGeometry::Triangles { positions, triangles } => {
                    let (p, tr) = (positions.clone(), triangles.clone());
                    drop(std::mem::take(&mut scene));
                    let t0 = Instant::now();
                    let (s, info) = pool.install(|| -> Result<_, String> {
                        let (mut s, info) = crate::bench_mesh::mesh_scene(p, tr)?;
                        s.build_accel(a.accel);
                        Ok((s, info))
                    })?;
                    let secs = t0.elapsed().as_secs_f64();
                    scene = s;
                    built = Built::Mesh(info);
                    secs
                }
            };
            times.push(secs);
        }
        let min = times.iter().copied().fold(f64::INFINITY, f64::min);
        let max = times.iter().copied().fold(0.0, f64::max);
        builds.push((t, bench_timing::median(&times), min, max));
    }
    let what_built = match (&built, a.accel == Accel::Bvh) {
        (Built::Spheres, true) => "Scene::build_accel(Bvh)",
        (Built::Spheres, false) => "nothing (naive loop)",
        (Built::Mesh(_), true) => "Mesh::new (mesh + its BVH) + Scene::build_accel(Bvh)",
        (Built::Mesh(_), false) => "Mesh::new (mesh + its BVH), no scene BVH",
    };
    Ok(BuildPhase {
        scene,
        built,
        builds,
        what_built,
    })
}

/// Prints the build times and the trees' statistics.
fn report_build(b: &BuildPhase, build_reps: usize, say: &dyn Fn(String)) {
    if let Built::Mesh(info) = &b.built {
        say(format!(
            "mesh: {}; its BVH: {} nodes, {} leaves, max depth {}, max leaf {}, {}; {:.2} MB with the mesh",
            info.report,
            info.bvh.nodes,
            info.bvh.leaves,
            info.bvh.max_depth,
            info.bvh.max_leaf_size,
            info.bvh.sah_summary(2),
            info.bytes as f64 / 1e6
        ));
    }
    say(format!(
        "build: {}, median of {}: {}",
        b.what_built,
        build_reps.max(1),
        b.builds
            .iter()
            .map(|(t, med, min, max)| format!("{t} thread(s) {med:.4} s [min {min:.4} max {max:.4}]"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if let Some(s) = &b.scene.accel_stats() {
        // The scene's BVH (nodes, its index array, its copies of the shapes and object ids)
        // plus the meshes with their own BVHs.
        let memory = b.scene.memory();
        say(format!(
            "scene bvh: {} nodes, {} leaves, max depth {}, max leaf {}, {}; acceleration memory {:.2} MB \
             (scene BVH {:.2} MB + meshes {:.2} MB)",
            s.nodes,
            s.leaves,
            s.max_depth,
            s.max_leaf_size,
            s.sah_summary(2),
            (memory.accel + memory.meshes) as f64 / 1e6,
            memory.accel as f64 / 1e6,
            memory.meshes as f64 / 1e6
        ));
    }
}

/// Times the ray queries per thread count and checks every count gives the first's records.
fn trace_rays(a: &RaysArgs, input: &Input, b: &BuildPhase, threads: &[usize], say: &dyn Fn(String)) -> TracePhase {
    let (data, rayset) = (&input.data, &input.rayset);
    let n = rayset.rays.len();
    if a.accel == Accel::None && matches!(data.geometry, SceneGeometry::Spheres(_)) {
        let tests = data.prims() as f64 * n as f64;
        if tests > 1e10 {
            eprintln!(
                "warning: the naive loop tests every sphere for every ray: {tests:.1e} tests per pass, \
                 about {:.0} s per pass at ~2 ns each, times (1 warm-up + reps x passes) per thread count",
                tests * 2e-9
            );
        }
    }
    let kernel = match (rayset.query, &b.built) {
        (bench_files::Query::Occlusion, _) => Kernel::Occlusion,
        (_, Built::Mesh(_)) => Kernel::ClosestSurface,
        (_, Built::Spheres) => Kernel::ClosestObject,
    };
    let rays: Vec<BenchRay> = rayset
        .rays
        .iter()
        .map(|r| BenchRay {
            ray: Ray::new(r.origin, r.dir),
            tmin: r.tmin,
            tmax: r.tmax,
        })
        .collect();
    let mut out = vec![HitRecord::MISS; n];
    let mut first: Option<Vec<HitRecord>> = None;
    let mut measurements: Vec<(Measurement, usize)> = Vec::new();
    for &t in threads {
        let m = measure(n, t, a.reps, a.min_rep_time, || {
            trace_pass(&b.scene, kernel, &rays, &mut out, t)
        });
        let mismatches = match &first {
            None => {
                first = Some(out.clone());
                0
            }
            Some(f) => f
                .iter()
                .zip(&out)
                .filter(|(x, y)| x.t.to_bits() != y.t.to_bits() || x.prim != y.prim)
                .count(),
        };
        say(format!(
            "trace  threads={t}  median {:9.3} Mrays/s  [min {:.3} max {:.3}]  passes/rep={} reps={} cpu-util={}{}",
            m.median_mrays,
            m.min_mrays,
            m.max_mrays,
            m.passes,
            m.reps,
            m.cpu_util.map_or("n/a".into(), |u| format!("{u:.2}")),
            if measurements.is_empty() {
                String::new()
            } else {
                format!("  vs threads={}: {mismatches} records differ", threads[0])
            }
        ));
        measurements.push((m, mismatches));
    }
    let hits = first.unwrap_or(out);
    let hit_count = hits.iter().filter(|h| h.is_hit()).count();
    let hit_fraction = hit_count as f64 / n.max(1) as f64;
    say(format!(
        "{hit_count} of {n} rays {} ({:.2}%)",
        if kernel == Kernel::Occlusion { "occluded" } else { "hit" },
        100.0 * hit_fraction
    ));
    TracePhase {
        kernel,
        rays,
        measurements,
        hits,
        hit_count,
        hit_fraction,
    }
}

/// The whole run as one JSON object (`--json`).
fn json_report(
    a: &RaysArgs,
    threads: &[usize],
    input: &Input,
    b: &BuildPhase,
    t: &TracePhase,
    work: &WorkPhase,
) -> Value {
    let (data, rayset) = (&input.data, &input.rayset);
    let all = bench_timing::all_threads();
    let memory = b.scene.memory();
    let by = |n: usize| {
        t.measurements
            .iter()
            .find(|(m, _)| m.threads == n)
            .map(|(m, _)| m.median_mrays)
    };
    let build_all = b.builds.iter().find(|x| x.0 == all).or(b.builds.last()).map(|x| x.1);
    let mut v = json!({
        "producer": PRODUCER,
        "scene": data.name,
        "scene_file": a.scene.display().to_string(),
        "scene_kind": data.kind_name(),
        "prims": data.prims(),
        "set": rayset.set_name(),
        "ray_file": a.rays.display().to_string(),
        "rays": rayset.rays.len(),
        "query": t.kernel.query().name(),
        "accel": a.accel.name(),
        "threads": threads,
        "all_threads": all,
        "build": b.what_built,
        "build_seconds": build_all,
        "build_seconds_by_threads": b.builds.iter().map(|x| json!({
            "threads": x.0, "median_s": x.1, "min_s": x.2, "max_s": x.3})).collect::<Vec<_>>(),
        "mrays_per_second_1_thread": by(1),
        "mrays_per_second_all_threads": by(all),
        "trace": t.measurements.iter().map(|(m, mm)| json!({
            "threads": m.threads, "median_mrays": m.median_mrays, "min_mrays": m.min_mrays,
            "max_mrays": m.max_mrays, "passes": m.passes, "reps": m.reps, "warmup_s": m.warmup_seconds,
            "cpu_util": m.cpu_util, "records_differing_from_first": mm})).collect::<Vec<_>>(),
        "hit_or_occluded": t.hit_count,
        "hit_fraction": t.hit_fraction,
        "accel_bytes": memory.accel + memory.meshes,
        "load_seconds": {"scene": input.load_scene_s, "rays": input.load_rays_s},
    });
    if let Some(s) = &b.scene.accel_stats() {
        v["bvh"] = json!({"nodes": s.nodes, "leaves": s.leaves, "max_depth": s.max_depth,
            "max_leaf_size": s.max_leaf_size, "sah_cost": s.sah_cost, "block_sah_cost": s.block_sah_cost,
            "leaf_block": s.leaf_block, "unbounded": s.unbounded});
    }
    if let Built::Mesh(info) = &b.built {
        let r = &info.report;
        let bv = &info.bvh;
        v["mesh"] = json!({"bytes": info.bytes, "triangles_in": r.triangles_in,
            "triangles_kept": r.triangles_kept, "degenerate": r.degenerate,
            "non_finite": r.non_finite, "bad_index": r.bad_index,
            "bvh": {"nodes": bv.nodes, "leaves": bv.leaves, "max_depth": bv.max_depth,
                "max_leaf_size": bv.max_leaf_size, "sah_cost": bv.sah_cost,
                "block_sah_cost": bv.block_sah_cost, "leaf_block": bv.leaf_block}});
    }
    if let Some((stride, w, mesh)) = work {
        v["work_per_ray"] = w.json(*stride);
        if let Some(m) = mesh {
            v["mesh_work_per_ray"] = m.json(*stride);
        }
    }
    v["memory"] = json!({"objects": memory.objects, "scene_accel": memory.accel, "meshes": memory.meshes});
    if let Some(p) = &a.out {
        v["out"] = Value::String(p.display().to_string());
    }
    v
}
