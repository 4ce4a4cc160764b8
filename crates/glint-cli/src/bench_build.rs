//! `glint bench build [MESH.scn ...] [--torus N]`: how fast meshes get their BVH.
//!
//! Times [`Mesh::new`] as a loader calls it (validation, the binned SAH build, the 8-wide
//! collapse and the packing of triangles into blocks of four), the median of `--runs`
//! builds per thread count, and reports triangles per second, per thread, and per
//! CPU-second of the building thread (on Linux, from `/proc/thread-self/schedstat`: the
//! machines this runs on are shared, and CPU time is what other jobs disturb least), with
//! the tree's SAH cost and node and leaf counts so that a faster builder can be checked for
//! building as good a tree.

use crate::bench_files::{read_scene, SceneGeometry};
use crate::bench_timing::{self, median};
use clap::Args;
use glam::Vec3;
use glint_core::mesh::Mesh;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct BuildArgs {
    /// Triangle scene files (.scn, shared/bench/FORMAT.md), e.g. bunny.scn and
    /// mesh-displaced.scn from shared/bench/gen.py.
    pub meshes: Vec<PathBuf>,
    /// Also build a generated displaced torus of about this many triangles.
    #[arg(long)]
    pub torus: Option<usize>,
    /// Thread counts to time, e.g. "1,all" ("all" = every core).
    #[arg(long, default_value = "1")]
    pub threads: String,
    /// Timed builds per thread count; the median is reported.
    #[arg(long, default_value_t = 7)]
    pub runs: usize,
    /// One JSON object per mesh and thread count instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// A mesh to build: its name, vertices and triangles.
struct Input {
    name: String,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

/// The medians of one mesh at one thread count.
struct Timing {
    threads: usize,
    wall_s: f64,
    min_wall_s: f64,
    /// CPU seconds of the thread that ran the build, where the OS reports it.
    cpu_s: Option<f64>,
}

pub fn run(a: BuildArgs) -> Result<(), String> {
    let threads = bench_timing::parse_threads(&a.threads)?;
    let mut inputs = Vec::new();
    for path in &a.meshes {
        inputs.push(read_mesh(path)?);
    }
    if let Some(n) = a.torus {
        inputs.push(torus(n)?);
    }
    if inputs.is_empty() {
        return Err("glint bench build: give at least one .scn triangle file or --torus N".into());
    }
    for input in &inputs {
        bench_one(&a, input, &threads)?;
    }
    Ok(())
}

fn read_mesh(path: &std::path::Path) -> Result<Input, String> {
    let data = read_scene(path)?;
    match data.geometry {
        SceneGeometry::Triangles { positions, triangles } => Ok(Input {
            name: path.display().to_string(),
            positions,
            triangles,
        }),
        SceneGeometry::Spheres(_) => Err(format!("{}: a sphere scene, not a mesh", path.display())),
    }
}

/// A torus (major radius 1, minor 0.3) whose surface is displaced by a few sines, as a grid
/// of about `n` triangles: no poles, so no degenerate triangles, and every triangle a
/// different size and orientation, like a scanned or displaced mesh.
fn torus(n: usize) -> Result<Input, String> {
    if !(2..=200_000_000).contains(&n) {
        return Err(format!("--torus {n}: give a triangle count from 2 to 200000000"));
    }
    // Quads around the tube (v) and around the ring (u), u about 3x v for squarish quads.
    let v_steps = ((n as f64 / 6.0).sqrt().round() as usize).max(3);
    let u_steps = (n / (2 * v_steps)).max(3);
    let mut positions = Vec::with_capacity(u_steps * v_steps);
    for i in 0..u_steps {
        let u = i as f32 / u_steps as f32 * std::f32::consts::TAU;
        for j in 0..v_steps {
            let v = j as f32 / v_steps as f32 * std::f32::consts::TAU;
            let r = 0.3 * (1.0 + 0.08 * (13.0 * u).sin() * (7.0 * v).sin() + 0.03 * (41.0 * u + 29.0 * v).sin());
            let ring = 1.0 + r * v.cos();
            positions.push(Vec3::new(ring * u.cos(), r * v.sin(), ring * u.sin()));
        }
    }
    let at = |i: usize, j: usize| ((i % u_steps) * v_steps + j % v_steps) as u32;
    let mut triangles = Vec::with_capacity(2 * u_steps * v_steps);
    for i in 0..u_steps {
        for j in 0..v_steps {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    Ok(Input {
        name: format!("torus-{}", triangles.len()),
        positions,
        triangles,
    })
}

/// CPU time of the calling thread in seconds (Linux), or `None`.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// Builds one mesh `runs` times on each thread count and prints the medians.
fn bench_one(a: &BuildArgs, input: &Input, threads: &[usize]) -> Result<(), String> {
    let mut last = None;
    for &t in threads {
        let pool = bench_timing::pool(t)?;
        let (mut walls, mut cpus) = (Vec::new(), Vec::new());
        for _ in 0..a.runs.max(1) {
            // The copies and the previous mesh's release stay outside the timed region.
            let (p, tr) = (input.positions.clone(), input.triangles.clone());
            drop(last.take());
            let (mesh, wall, cpu) = pool.install(|| {
                let c0 = thread_cpu_seconds();
                let t0 = Instant::now();
                let built = Mesh::new(p, tr, None, None);
                let wall = t0.elapsed().as_secs_f64();
                let cpu = c0.zip(thread_cpu_seconds()).map(|(a, b)| b - a);
                (built, wall, cpu)
            });
            let (mesh, _) = mesh.map_err(|e| format!("{}: cannot build the mesh: {e}", input.name))?;
            walls.push(wall);
            if let Some(c) = cpu {
                cpus.push(c);
            }
            last = Some(mesh);
        }
        let timing = Timing {
            threads: t,
            wall_s: median(&walls),
            min_wall_s: walls.iter().copied().fold(f64::INFINITY, f64::min),
            // With several threads, one thread's CPU time is not the build's.
            cpu_s: (t == 1 && cpus.len() == walls.len()).then(|| median(&cpus)),
        };
        let mesh = last.as_ref().ok_or("no build ran")?;
        report(a, input, mesh, &timing);
    }
    Ok(())
}

fn report(a: &BuildArgs, input: &Input, mesh: &Mesh, t: &Timing) {
    let s = mesh.bvh().stats();
    let tris = mesh.triangle_count() as f64;
    let rate = tris / t.wall_s;
    let per_cpu = t.cpu_s.map(|c| tris / c);
    if a.json {
        println!(
            "{}",
            json!({
                "mesh": input.name, "triangles": mesh.triangle_count(), "threads": t.threads,
                "runs": a.runs.max(1), "median_seconds": t.wall_s, "min_seconds": t.min_wall_s,
                "median_cpu_seconds": t.cpu_s, "triangles_per_second": rate,
                "triangles_per_second_per_thread": rate / t.threads as f64,
                "triangles_per_cpu_second": per_cpu,
                "nodes": s.nodes, "leaves": s.leaves, "max_depth": s.max_depth,
                "max_leaf_size": s.max_leaf_size, "sah_cost": s.sah_cost,
                "block_sah_cost": s.block_sah_cost, "leaf_block": s.leaf_block,
                "wide_nodes": mesh.bvh().wide().nodes().len(),
            })
        );
        return;
    }
    let cpu = match (t.cpu_s, per_cpu) {
        (Some(c), Some(r)) => format!(", cpu {c:.4} s -> {:.2} M tris per CPU-second", r / 1e6),
        _ => String::new(),
    };
    println!(
        "{}: {} triangles, {} thread(s), median of {}: {:.4} s [min {:.4}] -> {:.2} M tris/s ({:.2} M/s per thread){cpu}",
        input.name,
        mesh.triangle_count(),
        t.threads,
        a.runs.max(1),
        t.wall_s,
        t.min_wall_s,
        rate / 1e6,
        rate / 1e6 / t.threads as f64,
    );
    println!(
        "  tree: {} binary nodes, {} leaves, {} 8-wide nodes, max depth {}, max leaf {}, {}",
        s.nodes,
        s.leaves,
        mesh.bvh().wide().nodes().len(),
        s.max_depth,
        s.max_leaf_size,
        s.sah_summary(4)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torus_has_about_the_triangles_asked_for_and_none_degenerate() {
        let t = torus(20_000).unwrap();
        let n = t.triangles.len();
        assert!((18_000..=22_000).contains(&n), "{n}");
        let (mesh, report) = Mesh::new(t.positions, t.triangles, None, None).unwrap();
        assert_eq!(report.skipped(), 0);
        assert_eq!(mesh.triangle_count(), n);
        assert!(torus(1).is_err());
    }
}
