//! The timing protocol of the ray-casting benchmark, the same as `shared/bench/embree_ref`:
//! rays are traced in blocks of [`BLOCK`] that threads take in turn from an atomic counter
//! (dynamic scheduling; one thread runs on the calling thread, more are spawned per pass);
//! one warm-up pass, then `reps` repetitions, each tracing the whole set `passes` times,
//! with `passes = ceil(min_rep_time / warm-up time)`; the median rays per second is
//! reported, with the process CPU time over wall time x threads ("cpu-util", below 1 when
//! other load took the CPUs).

use crate::bench_files::{HitRecord, Query};
use glam::Vec3;
use glint_core::bvh::{Bvh, TraversalCounter};
use glint_core::ray::Ray;
use glint_core::scene::{CastHit, Scene, TraversalStats};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Rays per scheduling block.
pub const BLOCK: usize = 4096;

/// A ray with its inclusive t range.
#[derive(Clone, Copy, Debug)]
pub struct BenchRay {
    pub ray: Ray,
    pub tmin: f32,
    pub tmax: f32,
}

/// What a trace records per ray.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Closest hit; the primitive id is the object id (one object per primitive).
    ClosestObject,
    /// Closest hit; the primitive id is the hit's surface primitive (a triangle of a mesh).
    ClosestSurface,
    /// Any hit (shadow rays): occluded or not.
    Occlusion,
}

impl Kernel {
    pub fn query(self) -> Query {
        match self {
            Kernel::Occlusion => Query::Occlusion,
            _ => Query::Closest,
        }
    }
}

#[inline(always)]
fn closest_record(hit: Option<CastHit>, prim: impl Fn(&CastHit) -> u32) -> HitRecord {
    match hit {
        Some(h) => HitRecord { t: h.t, prim: prim(&h) },
        None => HitRecord::MISS,
    }
}

/// Traces `rays` into `out` (same length).
#[inline]
pub fn trace_block(scene: &Scene, kernel: Kernel, rays: &[BenchRay], out: &mut [HitRecord]) {
    match kernel {
        Kernel::ClosestObject => {
            for (r, o) in rays.iter().zip(out) {
                // The cast, not the full surface: what rtcIntersect1 is timed doing.
                *o = closest_record(scene.cast(&r.ray, r.tmin, r.tmax), |h| h.object);
            }
        }
        Kernel::ClosestSurface => {
            for (r, o) in rays.iter().zip(out) {
                *o = closest_record(scene.cast(&r.ray, r.tmin, r.tmax), crate::bench_mesh::surface_prim);
            }
        }
        Kernel::Occlusion => {
            for (r, o) in rays.iter().zip(out) {
                *o = if scene.is_occluded(&r.ray, r.tmin, r.tmax, None) {
                    HitRecord::OCCLUDED
                } else {
                    HitRecord::MISS
                };
            }
        }
    }
}

/// One full pass over `rays` with `threads` threads, dynamic blocks of [`BLOCK`] rays.
pub fn trace_pass(scene: &Scene, kernel: Kernel, rays: &[BenchRay], out: &mut [HitRecord], threads: usize) {
    debug_assert_eq!(rays.len(), out.len());
    if threads <= 1 {
        for (r, o) in rays.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            trace_block(scene, kernel, r, o);
        }
        return;
    }
    // One uncontended lock per block of 4096 rays: safe shared access to disjoint chunks.
    let blocks: Vec<Mutex<&mut [HitRecord]>> = out.chunks_mut(BLOCK).map(Mutex::new).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let b = next.fetch_add(1, Ordering::Relaxed);
                let Some(block) = blocks.get(b) else {
                    break;
                };
                let mut chunk = block.lock().unwrap_or_else(|e| e.into_inner());
                let start = b * BLOCK;
                trace_block(scene, kernel, &rays[start..start + chunk.len()], &mut chunk);
            });
        }
    });
}

/// Work summed over the rays counted: nodes entered (inner nodes and leaves), node boxes
/// tested, primitive tests, and how many of the nodes were inner nodes where that is known.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Work {
    pub rays: u64,
    pub nodes: u64,
    pub box_tests: u64,
    pub prims: u64,
    /// Inner nodes entered (the rest of `nodes` are leaves); `None` when unknown.
    pub inner: Option<f64>,
}

impl Work {
    fn per_ray(&self, x: f64) -> f64 {
        x / self.rays.max(1) as f64
    }

    /// One line, per ray.
    pub fn describe(&self) -> String {
        let split = match self.inner {
            Some(i) => format!(
                " ({:.2} inner + {:.2} leaves)",
                self.per_ray(i),
                self.per_ray(self.nodes as f64 - i)
            ),
            None => String::new(),
        };
        format!(
            "{:.2} nodes entered{split}, {:.2} box tests, {:.2} primitive tests",
            self.per_ray(self.nodes as f64),
            self.per_ray(self.box_tests as f64),
            self.per_ray(self.prims as f64)
        )
    }

    pub fn json(&self, stride: usize) -> serde_json::Value {
        serde_json::json!({
            "rays_counted": self.rays, "stride": stride,
            "nodes": self.per_ray(self.nodes as f64),
            "inner_nodes": self.inner.map(|i| self.per_ray(i)),
            "leaves": self.inner.map(|i| self.per_ray(self.nodes as f64 - i)),
            "box_tests": self.per_ray(self.box_tests as f64),
            "prim_tests": self.per_ray(self.prims as f64),
        })
    }
}

/// A [`TraversalCounter`] that also tells inner nodes from leaves, by what follows each
/// `node()`: an inner node goes on to test its children's boxes, a leaf does not. (This
/// needs no knowledge of the tree's width.) Call [`WorkCounter::end_ray`] after each ray.
#[derive(Clone, Copy, Debug, Default)]
pub struct WorkCounter {
    pub rays: u64,
    pub nodes: u64,
    pub box_tests: u64,
    pub prims: u64,
    pub inner: u64,
    /// A node was entered and has not tested a box yet.
    open: bool,
}

impl WorkCounter {
    pub fn end_ray(&mut self) {
        self.open = false;
        self.rays += 1;
    }

    pub fn work(&self) -> Work {
        Work {
            rays: self.rays,
            nodes: self.nodes,
            box_tests: self.box_tests,
            prims: self.prims,
            inner: Some(self.inner as f64),
        }
    }
}

impl TraversalCounter for WorkCounter {
    #[inline(always)]
    fn node(&mut self) {
        self.nodes += 1;
        self.open = true;
    }
    #[inline(always)]
    fn box_test(&mut self) {
        if self.open {
            self.inner += 1;
            self.open = false;
        }
        self.box_tests += 1;
    }
    #[inline(always)]
    fn prim(&mut self) {
        self.prims += 1;
    }
}

/// Boxes the BVH traversal tests per inner node it enters (2 for a binary tree, the width
/// of a wide one), measured on a small probe tree with [`WorkCounter`]; `None` if the probe
/// entered no inner node.
pub fn box_tests_per_inner_node() -> Option<f64> {
    let boxes: Vec<(Vec3, Vec3)> = (0..64)
        .map(|i| {
            let c = Vec3::new((i % 4) as f32, ((i / 4) % 4) as f32, (i / 16) as f32) * 2.0;
            (c, c + Vec3::ONE)
        })
        .collect();
    let bvh = Bvh::build(&boxes);
    let mut w = WorkCounter::default();
    for k in 0..16 {
        let o = Vec3::new(-1.0, 0.5 + 0.4 * k as f32, 0.3 + 0.45 * k as f32);
        let ray = Ray::new(o, Vec3::new(1.0, 0.05, 0.02).normalize());
        // No primitive accepts a hit: every leaf along the ray is visited.
        bvh.closest(&ray, 0.0, f32::INFINITY, &mut w, |_, _| None);
        w.end_ray();
    }
    // The probe tree has inner nodes, so no ray tests its root box on its own (only a tree
    // of a single leaf does): every box test belongs to an inner node.
    (w.inner > 0).then(|| w.box_tests as f64 / w.inner as f64)
}

/// Work per ray in the scene's own traversal ([`Scene::intersect_counted`] /
/// [`Scene::occluded_counted`]), counted on every `stride`-th ray (one thread), as
/// `bvh_stats` samples. The scene's counters do not tell inner nodes from leaves; the
/// split is derived as box tests / [`box_tests_per_inner_node`], less one root test per
/// ray for a tree that is a single leaf (the only kind whose root box is tested alone).
pub fn count_work(scene: &Scene, kernel: Kernel, rays: &[BenchRay], stride: usize) -> Work {
    let mut stats = TraversalStats::default();
    for r in rays.iter().step_by(stride.max(1)) {
        match kernel {
            Kernel::Occlusion => {
                scene.occluded_counted(&r.ray, r.tmin, r.tmax, None, &mut stats);
            }
            _ => {
                scene.intersect_counted(&r.ray, r.tmin, r.tmax, &mut stats);
            }
        }
    }
    let inner = match (scene.accel_stats(), box_tests_per_inner_node()) {
        (Some(s), Some(per)) if s.unbounded == 0 && stats.box_tests > 0 => {
            let root_tests = if s.leaves <= 1 { stats.rays } else { 0 };
            Some(stats.box_tests.saturating_sub(root_tests) as f64 / per)
        }
        _ => None,
    };
    Work {
        rays: stats.rays,
        nodes: stats.nodes,
        box_tests: stats.box_tests,
        prims: stats.prims,
        inner,
    }
}

/// The result of [`measure`] for one thread count.
#[derive(Clone, Debug)]
pub struct Measurement {
    pub threads: usize,
    /// Median, min and max over the reps, in millions of rays per second.
    pub median_mrays: f64,
    pub min_mrays: f64,
    pub max_mrays: f64,
    pub passes: usize,
    pub reps: usize,
    pub warmup_seconds: f64,
    /// Median over the reps of process CPU time / (wall time x threads); `None` where the
    /// process CPU time cannot be read.
    pub cpu_util: Option<f64>,
}

impl Measurement {
    pub fn ns_per_ray(&self) -> f64 {
        1e3 / self.median_mrays
    }
}

/// Median (mean of the middle two for an even count), as `bench_io.h` computes it.
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Times `pass` (which traces `rays_per_pass` rays on `threads` threads) by the protocol
/// in the module documentation.
pub fn measure(
    rays_per_pass: usize,
    threads: usize,
    reps: usize,
    min_rep_time: f64,
    mut pass: impl FnMut(),
) -> Measurement {
    let w0 = Instant::now();
    pass();
    let warmup = w0.elapsed().as_secs_f64();
    let passes = ((min_rep_time / warmup.max(1e-6)).ceil() as usize).max(1);
    let reps = reps.max(1);
    let mut mrays = Vec::with_capacity(reps);
    let mut util = Vec::with_capacity(reps);
    for _ in 0..reps {
        let c0 = process_cpu_seconds();
        let t0 = Instant::now();
        for _ in 0..passes {
            pass();
        }
        let dt = t0.elapsed().as_secs_f64().max(1e-9);
        if let (Some(c0), Some(c1)) = (c0, process_cpu_seconds()) {
            util.push((c1 - c0) / (dt * threads.max(1) as f64));
        }
        mrays.push(rays_per_pass as f64 * passes as f64 / dt / 1e6);
    }
    Measurement {
        threads,
        median_mrays: median(&mrays),
        min_mrays: mrays.iter().copied().fold(f64::INFINITY, f64::min),
        max_mrays: mrays.iter().copied().fold(0.0, f64::max),
        passes,
        reps,
        warmup_seconds: warmup,
        cpu_util: (util.len() == reps).then(|| median(&util)),
    }
}

/// CPU time of the whole process (all threads), in seconds.
#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
pub fn process_cpu_seconds() -> Option<f64> {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    extern "C" {
        fn clock_gettime(clock: i32, tp: *mut Timespec) -> i32;
    }
    const CLOCK_PROCESS_CPUTIME_ID: i32 = 2;
    let mut ts = Timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime (POSIX, in the C library std links) writes one struct timespec,
    // which on 64-bit Linux is two 64-bit integers, exactly `Timespec`, to a valid pointer.
    let rc = unsafe { clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
pub fn process_cpu_seconds() -> Option<f64> {
    None
}

/// Parses a thread list such as "1,all" or "1,2,4" ("all" = the machine's cores);
/// duplicates are dropped, the order is kept.
pub fn parse_threads(list: &str) -> Result<Vec<usize>, String> {
    let all = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let mut out = Vec::new();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let n = if item.eq_ignore_ascii_case("all") {
            all
        } else {
            match item.parse::<usize>() {
                Ok(n) if (1..=4096).contains(&n) => n,
                _ => {
                    return Err(format!(
                        "--threads: '{item}' is not a thread count (a number from 1 to 4096, or 'all')"
                    ))
                }
            }
        };
        if !out.contains(&n) {
            out.push(n);
        }
    }
    if out.is_empty() {
        return Err("--threads: empty list".into());
    }
    Ok(out)
}

/// The number of cores "all" stands for.
pub fn all_threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// A rayon pool of `threads` threads (for timing parallel builds at a given thread count).
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} threads: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_lists() {
        assert_eq!(parse_threads("1,2,2,1").unwrap(), vec![1, 2]);
        assert_eq!(parse_threads("all").unwrap(), vec![all_threads()]);
        assert!(parse_threads("0").is_err());
        assert!(parse_threads("x").is_err());
        assert!(parse_threads(",").is_err());
    }

    #[test]
    fn probe_sees_the_tree_width() {
        let per = box_tests_per_inner_node().expect("the probe tree has inner nodes");
        assert!(per >= 2.0 && per == per.round(), "{per}");
    }

    #[test]
    fn medians() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
