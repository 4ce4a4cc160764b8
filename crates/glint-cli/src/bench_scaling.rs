//! `glint bench scaling`: how the time per primary ray grows with the number of spheres,
//! for the naive every-object loop and for the BVH, on one generated view
//! ([`crate::bench::sphere_field_with`]).
//!
//! The naive loop costs O(N) per ray, so above `--naive-max` spheres it traces only every
//! k-th image row (k = ceil(N / naive-max), so the work stays about that of N = naive-max
//! on the full image); its rays per second are still per ray traced. The BVH always traces
//! the whole image. Both use the timing protocol of [`crate::bench_timing`].

use crate::bench::sphere_field_with;
use crate::bench_files::HitRecord;
use crate::bench_plot::{Marker, Plot, Series};
use crate::bench_timing::{self, count_work, measure, trace_pass, BenchRay, Kernel, Measurement};
use clap::Args;
use glint_core::camera::Camera;
use glint_core::scene::Accel;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct ScalingArgs {
    /// Sphere counts, comma-separated.
    #[arg(long, default_value = "10,100,1000,10000,100000,1000000")]
    pub counts: String,
    /// Above this many spheres the naive loop traces sampled rows only.
    #[arg(long, default_value_t = 10_000)]
    pub naive_max: usize,
    #[arg(long, default_value_t = 320)]
    pub width: u32,
    #[arg(long, default_value_t = 180)]
    pub height: u32,
    /// Threads (blocks of 4096 rays, dynamic).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Timed repetitions per measurement; the median is reported.
    #[arg(long, default_value_t = 3)]
    pub reps: usize,
    /// Each repetition lasts at least this long (s).
    #[arg(long, default_value_t = 0.25)]
    pub min_rep_time: f64,
    /// Write a PNG plot of the time per ray (log-log) here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// One JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

struct Row {
    n: usize,
    naive: Measurement,
    naive_rays: usize,
    row_stride: usize,
    bvh: Measurement,
    build_s: f64,
    nodes_per_ray: f64,
    prims_per_ray: f64,
    hit_fraction: f64,
    /// Rays (of the naive loop's) whose BVH record differs from the naive loop's, bitwise.
    mismatches: usize,
}

fn parse_counts(s: &str) -> Result<Vec<usize>, String> {
    let mut v = Vec::new();
    for item in s.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let n: usize = item
            .replace('_', "")
            .parse()
            .map_err(|_| format!("--counts: '{item}' is not a sphere count"))?;
        if n == 0 || n > 50_000_000 {
            return Err(format!("--counts: {n} spheres: use 1 to 50,000,000"));
        }
        v.push(n);
    }
    if v.is_empty() {
        return Err("--counts: empty list".into());
    }
    Ok(v)
}

fn camera_rays(cam: &Camera, width: u32, rows: impl Iterator<Item = u32>) -> Vec<BenchRay> {
    rows.flat_map(|y| {
        (0..width).map(move |x| BenchRay {
            ray: cam.ray(x as f32 + 0.5, y as f32 + 0.5),
            tmin: 0.0,
            tmax: f32::INFINITY,
        })
    })
    .collect()
}

pub fn run(a: ScalingArgs) -> Result<(), String> {
    let counts = parse_counts(&a.counts)?;
    if a.threads == 0 || a.threads > 4096 {
        return Err(format!("--threads {}: use 1 to 4096", a.threads));
    }
    if a.width == 0 || a.height == 0 || a.width > 16384 || a.height > 16384 {
        return Err(format!("image size {}x{}: use 1 to 16384 per side", a.width, a.height));
    }
    if !(a.min_rep_time >= 0.0 && a.min_rep_time.is_finite()) {
        return Err(format!(
            "--min-rep-time {} must be a number of seconds >= 0",
            a.min_rep_time
        ));
    }
    let naive_max = a.naive_max.max(1);
    let pool = bench_timing::pool(a.threads)?;
    let mut rows = Vec::new();
    if !a.json {
        println!(
            "glint bench scaling: {}x{} primary rays, {} thread(s), {} reps of >= {} s; naive loop on every {}",
            a.width,
            a.height,
            a.threads,
            a.reps.max(1),
            a.min_rep_time,
            if counts.iter().any(|&n| n > naive_max) {
                format!("row up to N = {naive_max}, then on every k-th row (k = ceil(N / {naive_max}))")
            } else {
                "row".into()
            }
        );
    }
    for &n in &counts {
        rows.push(measure_field(&a, n, naive_max, &pool)?);
    }

    let reference = rows
        .iter()
        .find(|r| r.n == 1000)
        .or(rows.first())
        .map(|r| (r.n, r.bvh.ns_per_ray()))
        .unwrap_or((1, 1.0));
    print_rows(&a, &rows, naive_max, reference);
    if let Some(path) = &a.plot {
        write_plot(&a, &rows, naive_max, path)?;
    }
    Ok(())
}

/// One row of the table: N spheres, traced by the naive loop and by the BVH.
fn measure_field(a: &ScalingArgs, n: usize, naive_max: usize, pool: &rayon::ThreadPool) -> Result<Row, String> {
    let kernel = Kernel::ClosestObject;
    let (mut scene, cam) = sphere_field_with(n, a.width, a.height, false)?;
    let all_rays = camera_rays(&cam, a.width, 0..a.height);
    let row_stride = if n <= naive_max {
        1
    } else {
        n.div_ceil(naive_max).min(a.height as usize)
    };
    let naive_rays = camera_rays(&cam, a.width, (0..a.height).step_by(row_stride));

    // Naive loop.
    scene.build_accel(Accel::None);
    let mut naive_out = vec![HitRecord::MISS; naive_rays.len()];
    let naive = measure(naive_rays.len(), a.threads, a.reps, a.min_rep_time, || {
        trace_pass(&scene, kernel, &naive_rays, &mut naive_out, a.threads)
    });

    // BVH: build (median of 3), then trace the whole image.
    let mut builds = Vec::new();
    for _ in 0..3 {
        scene.build_accel(Accel::None);
        let t0 = Instant::now();
        pool.install(|| scene.build_accel(Accel::Bvh));
        builds.push(t0.elapsed().as_secs_f64());
    }
    let build_s = bench_timing::median(&builds);
    let mut out = vec![HitRecord::MISS; all_rays.len()];
    let bvh = measure(all_rays.len(), a.threads, a.reps, a.min_rep_time, || {
        trace_pass(&scene, kernel, &all_rays, &mut out, a.threads)
    });
    let hit_fraction = out.iter().filter(|h| h.is_hit()).count() as f64 / out.len().max(1) as f64;
    // Same answers? The core promises bit-identical closest hits on both paths.
    let mut check = vec![HitRecord::MISS; naive_rays.len()];
    trace_pass(&scene, kernel, &naive_rays, &mut check, a.threads);
    let mismatches = check
        .iter()
        .zip(&naive_out)
        .filter(|(x, y)| x.t.to_bits() != y.t.to_bits() || x.prim != y.prim)
        .count();
    let stride = all_rays.len().div_ceil(100_000).max(1);
    let w = count_work(&scene, kernel, &all_rays, stride);
    let row = Row {
        n,
        naive_rays: naive_rays.len(),
        row_stride,
        naive,
        bvh,
        build_s,
        nodes_per_ray: w.nodes as f64 / w.rays.max(1) as f64,
        prims_per_ray: w.prims as f64 / w.rays.max(1) as f64,
        hit_fraction,
        mismatches,
    };
    if !a.json {
        eprintln!(
            "  N = {n}: naive {} Mrays/s on {} rays, BVH {:.3} Mrays/s (cpu-util {} / {})",
            significant(row.naive.median_mrays, 4),
            row.naive_rays,
            row.bvh.median_mrays,
            util(&row.naive),
            util(&row.bvh)
        );
    }
    Ok(row)
}

/// The rows as JSON, or as a Markdown table; times relative to N = `reference.0`.
fn print_rows(a: &ScalingArgs, rows: &[Row], naive_max: usize, reference: (usize, f64)) {
    if a.json {
        let v = json!({
            "width": a.width, "height": a.height, "threads": a.threads, "reps": a.reps.max(1),
            "min_rep_time": a.min_rep_time, "naive_max": naive_max, "reference_n": reference.0,
            "rows": rows.iter().map(|r| json!({
                "n": r.n, "naive_rays": r.naive_rays, "naive_row_stride": r.row_stride,
                "naive_mrays": r.naive.median_mrays, "naive_ns_per_ray": r.naive.ns_per_ray(),
                "naive_cpu_util": r.naive.cpu_util,
                "bvh_rays": (a.width * a.height) as usize,
                "bvh_mrays": r.bvh.median_mrays, "bvh_ns_per_ray": r.bvh.ns_per_ray(),
                "bvh_cpu_util": r.bvh.cpu_util,
                "bvh_ns_ratio_to_reference": r.bvh.ns_per_ray() / reference.1,
                "speedup": r.bvh.median_mrays / r.naive.median_mrays,
                "build_seconds": r.build_s, "nodes_per_ray": r.nodes_per_ray,
                "prim_tests_per_ray": r.prims_per_ray, "hit_fraction": r.hit_fraction,
                "naive_vs_bvh_mismatches": r.mismatches,
            })).collect::<Vec<_>>(),
        });
        println!("{v}");
    } else {
        println!(
            "| N | naive rays traced (row stride) | naive Mrays/s | naive ns/ray | BVH build (ms) | BVH Mrays/s | BVH ns/ray | BVH ns/ray / N={} | BVH speed-up | nodes/ray | prim tests/ray | hit % | naive vs BVH differ | cpu-util naive/BVH |",
            reference.0
        );
        println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|");
        for r in rows {
            println!(
                "| {} | {} ({}) | {} | {:.0} | {:.3} | {:.3} | {:.0} | {:.2} | {:.1}x | {:.1} | {:.1} | {:.1} | {} | {}/{} |",
                r.n,
                r.naive_rays,
                r.row_stride,
                significant(r.naive.median_mrays, 4),
                r.naive.ns_per_ray(),
                r.build_s * 1e3,
                r.bvh.median_mrays,
                r.bvh.ns_per_ray(),
                r.bvh.ns_per_ray() / reference.1,
                r.bvh.median_mrays / r.naive.median_mrays,
                r.nodes_per_ray,
                r.prims_per_ray,
                100.0 * r.hit_fraction,
                r.mismatches,
                util(&r.naive),
                util(&r.bvh)
            );
        }
        if rows.iter().any(|r| r.row_stride > 1) {
            println!(
                "(naive loop above N = {naive_max}: every k-th row only, k in the row-stride column; Mrays/s are per ray traced)"
            );
        }
    }
}

/// The plot of ns per ray against N, as a PNG at `path`.
fn write_plot(a: &ScalingArgs, rows: &[Row], naive_max: usize, path: &std::path::Path) -> Result<(), String> {
    let plot = Plot {
        title: format!(
            "glint: time per primary ray, {}x{}, {} thread{}",
            a.width,
            a.height,
            a.threads,
            if a.threads == 1 { "" } else { "s" }
        ),
        x_label: "spheres N (log scale)".into(),
        y_label: "ns per ray (log scale)".into(),
        series: vec![
            Series {
                label: "naive loop".into(),
                color: [205, 45, 40],
                marker: Marker::Circle,
                points: rows
                    .iter()
                    .map(|r| (r.n as f64, r.naive.ns_per_ray(), r.row_stride == 1))
                    .collect(),
            },
            Series {
                label: "BVH".into(),
                color: [30, 90, 200],
                marker: Marker::Square,
                points: rows.iter().map(|r| (r.n as f64, r.bvh.ns_per_ray(), true)).collect(),
            },
        ],
        notes: if rows.iter().any(|r| r.row_stride > 1) {
            vec![format!("hollow markers: naive loop on sampled rows (N > {naive_max})")]
        } else {
            Vec::new()
        },
        width: 900,
        height: 560,
    };
    let png = crate::bench_plot::encode_png(&plot.render())?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
    }
    crate::bench_files::write_atomically(path, &png)?;
    if !a.json {
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn util(m: &Measurement) -> String {
    m.cpu_util.map_or("n/a".into(), |u| format!("{u:.2}"))
}

/// `x` with `digits` significant digits (no exponent), e.g. 0.0001234 for 1.234e-4.
fn significant(x: f64, digits: i32) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}
