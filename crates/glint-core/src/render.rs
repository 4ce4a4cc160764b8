//! Rendering a whole image, progressively: every pixel takes its samples in rounds (1, 2, 4,
//! 8, 16, then 16 at a time), all pixels one round per pass, rows in parallel. The film can
//! be read between passes, a render can stop at `spp`, at a time limit, when every pixel's
//! noise is below a threshold (adaptive sampling), or when cancelled, and it can be saved
//! and resumed.
//!
//! Determinism: sample `i` of pixel `p` draws its random numbers from a sampler seeded by
//! (seed, p, i) alone, each pixel adds its samples in order, and each pixel's adaptive
//! decisions look only at its own samples at fixed counts. So the image is identical
//! whatever the number of threads, and a resumed render equals an uninterrupted one.

use crate::camera::Camera;
use crate::film::{Accumulator, Film, PixelState};
use crate::filter::{Filter, FilterSampler};
use crate::integrator::path::{FirstHit, LightTable};
use crate::integrator::{Integrator, NoObserver, Observer, TraceSettings};
use crate::sampling::sampler::{PixelSampler, SamplerKind};
use crate::sampling::{mix64, Sampler};
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel. With the box filter, 1 traces through the pixel centre; more
    /// spread over the filter's footprint (anti-aliasing, soft shadows).
    pub spp: u32,
    pub seed: u64,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    pub integrator: Integrator,
    pub trace: TraceSettings,
    pub sampler: SamplerKind,
    pub filter: Filter,
    /// Stop after this many seconds of rendering (the passes done so far make the image).
    pub time_limit: Option<f32>,
    /// Adaptive sampling: a pixel stops once the relative standard error of its mean
    /// luminance falls below this (e.g. 0.01), after at least `min_spp` samples.
    pub noise_threshold: Option<f32>,
    pub min_spp: u32,
    /// Clamp each sample's radiance to at most this per channel (fights fireflies at the
    /// price of bias); off by default.
    pub clamp: Option<f32>,
}

impl Default for RenderSettings {
    fn default() -> RenderSettings {
        RenderSettings {
            spp: 16,
            seed: 0,
            threads: 0,
            integrator: Integrator::Whitted,
            trace: TraceSettings::default(),
            sampler: SamplerKind::default(),
            filter: Filter::Box { radius: 0.5 },
            time_limit: None,
            noise_threshold: None,
            min_spp: 16,
            clamp: None,
        }
    }
}

impl RenderSettings {
    /// A hash of everything that decides the samples' values (not spp, threads or when to
    /// stop): a checkpoint resumes only into a render with the same fingerprint.
    pub fn fingerprint(&self) -> u64 {
        let mut h = mix64(self.seed);
        let mut add = |v: u64| h = mix64(h ^ v);
        add(self.integrator.name().len() as u64 ^ (self.integrator as u64) << 8);
        add(self.trace.max_depth as u64);
        add(self.trace.ray_epsilon.to_bits() as u64);
        add(self.trace.light_samples as u64);
        add(self.sampler as u64);
        add(format!("{:?}", self.filter)
            .bytes()
            .fold(0u64, |a, b| mix64(a ^ b as u64)));
        add(self.noise_threshold.map_or(u64::MAX, |t| t.to_bits() as u64));
        add(self.min_spp as u64);
        add(self.clamp.map_or(u64::MAX, |c| c.to_bits() as u64));
        h
    }
}

/// Progress, reported after each finished row of each pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Samples taken so far and the most the render will take (spp x pixels).
    pub samples_done: u64,
    pub samples_total: u64,
    /// Rays traced so far (camera, secondary and shadow rays).
    pub rays: u64,
    /// The pass in progress (0-based).
    pub pass: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RenderStats {
    pub rays: u64,
    /// Samples that came out NaN or infinite and were dropped (should be zero).
    pub non_finite_samples: u64,
    /// Samples taken in this call.
    pub samples: u64,
    /// Passes run in this call.
    pub passes: u32,
}

/// Why a render stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// Every pixel reached spp or converged.
    Finished,
    TimeLimit,
    Cancelled,
}

#[derive(Debug)]
pub enum RenderError {
    ThreadPool(String),
    ZeroSpp,
    BadFilter(String),
    /// A tile outside the image (or empty).
    BadWindow(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::ThreadPool(e) => write!(f, "could not start the render threads: {e}"),
            RenderError::ZeroSpp => write!(f, "samples per pixel must be at least 1"),
            RenderError::BadFilter(e) => write!(f, "pixel filter: {e}"),
            RenderError::BadWindow(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for RenderError {}

/// Receives the render's state between passes (to save a checkpoint).
pub type CheckpointFn<'a> = dyn Fn(&Accumulator) + Sync + 'a;

/// What one render call may be told while it runs.
pub struct RenderControl<'a> {
    /// Called (from worker threads) after every row of every pass.
    pub progress: &'a (dyn Fn(Progress) + Sync),
    /// Set it (from a signal handler, another thread) to stop at the next row.
    pub cancel: Option<&'a AtomicBool>,
    /// Called between passes at most every `interval`, with the state so far.
    pub checkpoint: Option<(Duration, &'a CheckpointFn<'a>)>,
}

impl<'a> RenderControl<'a> {
    pub fn new(progress: &'a (dyn Fn(Progress) + Sync)) -> RenderControl<'a> {
        RenderControl {
            progress,
            cancel: None,
            checkpoint: None,
        }
    }
}

/// One camera sample's result.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    pub radiance: Vec3,
    /// The filter weight (1 for box and Gaussian; signed for Mitchell's negative lobes).
    pub weight: f32,
    pub first: FirstHit,
}

/// What every sample of a render shares: the scene, the camera, the settings, the light
/// table and the filter's sampling table.
pub struct RenderContext<'a> {
    pub scene: &'a Scene,
    pub camera: &'a Camera,
    pub settings: &'a RenderSettings,
    pub lights: LightTable,
    filter: FilterSampler,
}

impl<'a> RenderContext<'a> {
    pub fn new(
        scene: &'a Scene,
        camera: &'a Camera,
        settings: &'a RenderSettings,
    ) -> Result<RenderContext<'a>, RenderError> {
        settings.filter.validate().map_err(RenderError::BadFilter)?;
        Ok(RenderContext {
            scene,
            camera,
            settings,
            lights: LightTable::new(scene),
            filter: FilterSampler::new(settings.filter),
        })
    }

    /// Sample `index` of pixel (x, y): a pure function of its arguments and the settings.
    #[inline]
    pub fn sample<O: Observer>(&self, x: u32, y: u32, index: u32, obs: &mut O) -> Sample {
        let pixel = y as u64 * self.camera.width as u64 + x as u64;
        let mut sampler = PixelSampler::new(self.settings.sampler, self.settings.seed, pixel, index);
        self.sample_with(x, y, &mut sampler, obs)
    }

    /// One sample of pixel (x, y) drawing its numbers from `sampler`.
    pub fn sample_with<S: Sampler, O: Observer>(&self, x: u32, y: u32, sampler: &mut S, obs: &mut O) -> Sample {
        let centre_only = self.settings.spp == 1 && matches!(self.settings.filter, Filter::Box { .. });
        let u_film = sampler.next_2d();
        let u_lens = sampler.next_2d();
        let (offset, weight) = if centre_only {
            ([0.0, 0.0], 1.0)
        } else {
            self.filter.sample(u_film)
        };
        let (px, py) = (x as f32 + 0.5 + offset[0], y as f32 + 0.5 + offset[1]);
        // Motion blur: the ray's time has its own dimension, drawn only when something moves,
        // so that still scenes keep their samples (and images) exactly.
        let ray = match &self.scene.motion {
            None => self.camera.ray_lens(px, py, u_lens),
            Some(m) => {
                let time = m.time(sampler.next_1d());
                let ray = m.camera_at(time, self.camera).ray_lens(px, py, u_lens);
                crate::geometry::ray::Ray { time, ..ray }
            }
        };
        let mut first = FirstHit::default();
        let radiance = match self.settings.integrator {
            Integrator::Path => crate::integrator::path::radiance(
                self.scene,
                &self.lights,
                &ray,
                &self.settings.trace,
                sampler,
                obs,
                &mut first,
            ),
            other => crate::integrator::radiance(other, self.scene, &ray, &self.settings.trace, sampler, obs),
        };
        let radiance = match self.settings.clamp {
            Some(c) if radiance.max_element() > c => radiance * (c / radiance.max_element()),
            _ => radiance,
        };
        Sample {
            radiance,
            weight,
            first,
        }
    }

    /// Adds samples `[state.samples, until)` of pixel (x, y) to `state`. Non-finite
    /// samples are dropped and counted, so NaN and infinity never reach the film.
    pub fn add_samples<O: Observer>(
        &self,
        x: u32,
        y: u32,
        state: &mut PixelState,
        until: u32,
        obs: &mut O,
        non_finite: &mut u64,
    ) {
        let pixel = y as u64 * self.camera.width as u64 + x as u64;
        let mut sampler = PixelSampler::new(self.settings.sampler, self.settings.seed, pixel, state.samples);
        while state.samples < until {
            // One sampler for the pixel's samples: it keeps the pixel's scramble seeds.
            sampler.restart(state.samples);
            let s = self.sample_with(x, y, &mut sampler, obs);
            state.samples += 1;
            let ok = s.radiance.is_finite()
                && s.weight.is_finite()
                && s.first.normal.is_finite()
                && s.first.depth.is_finite();
            if !ok {
                *non_finite += 1;
                continue;
            }
            let w = s.weight as f64;
            for c in 0..3 {
                state.sum[c] += w * s.radiance[c] as f64;
            }
            state.weight += w;
            let lum = crate::math::luminance(s.radiance) as f64;
            state.lum_sum += lum;
            state.lum_sq += lum * lum;
            for c in 0..3 {
                state.albedo[c] += s.first.albedo[c];
                state.normal[c] += s.first.normal[c];
            }
            state.depth += s.first.depth;
        }
    }
}

/// The sample count at which a pixel with `n` samples ends its current round: 1, 2, 4,
/// 8, 16, 32, 48, ... capped at `spp`.
pub fn round_end(n: u32, spp: u32) -> u32 {
    let next = if n < 16 {
        (n + 1).next_power_of_two()
    } else {
        (n / 16 + 1) * 16
    };
    next.min(spp)
}

/// The colour of one pixel: the filter-weighted mean over its `spp` samples.
pub fn render_pixel<O: Observer>(ctx: &RenderContext, x: u32, y: u32, obs: &mut O, non_finite: &mut u64) -> Vec3 {
    let mut state = PixelState::default();
    ctx.add_samples(x, y, &mut state, ctx.settings.spp.max(1), obs, non_finite);
    Vec3::from(state.mean())
}

/// Follows the ray of sample 0 of pixel (x, y) (the pixel centre at spp 1) with that
/// sample's random numbers, recording every segment and shadow ray: what
/// `glint trace --pixel` and the web page explain.
pub fn trace_pixel(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    x: u32,
    y: u32,
) -> (Vec3, crate::integrator::Recorder) {
    let one = RenderSettings { spp: 1, ..*settings };
    let mut rec = crate::integrator::Recorder::default();
    let colour = match RenderContext::new(scene, camera, &one) {
        Ok(ctx) => ctx.sample(x, y, 0, &mut rec).radiance,
        Err(_) => Vec3::ZERO,
    };
    (colour, rec)
}

/// Renders the image to `spp` (or until stopped), from scratch. `progress` is called from
/// worker threads.
pub fn render(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Film, RenderStats), RenderError> {
    let mut acc = Accumulator::new(camera.width, camera.height);
    let (stats, _) = render_progressive(scene, camera, settings, &mut acc, &RenderControl::new(progress))?;
    Ok((acc.film(), stats))
}

/// Continues the render in `acc` (fresh, or restored from a checkpoint) until every pixel
/// has `spp` samples or has converged, the time limit passes or `control.cancel` is set.
pub fn render_progressive(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    acc: &mut Accumulator,
    control: &RenderControl,
) -> Result<(RenderStats, StopReason), RenderError> {
    let full = Window::full(camera);
    render_window_progressive(scene, camera, settings, full, acc, control)
}

/// The pixels [x0, x1) x [y0, y1) of a camera's image: a tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    /// The whole image.
    pub fn full(camera: &Camera) -> Window {
        Window {
            x0: 0,
            y0: 0,
            x1: camera.width,
            y1: camera.height,
        }
    }

    pub fn width(&self) -> u32 {
        self.x1.saturating_sub(self.x0)
    }

    pub fn height(&self) -> u32 {
        self.y1.saturating_sub(self.y0)
    }

    /// An error unless the window is non-empty and inside a `width` x `height` image.
    pub fn check(&self, width: u32, height: u32) -> Result<(), String> {
        if self.x0 < self.x1 && self.y0 < self.y1 && self.x1 <= width && self.y1 <= height {
            Ok(())
        } else {
            Err(format!(
                "window (x0={}, y0={}, x1={}, y1={}) must be non-empty and inside the {width}x{height} image",
                self.x0, self.y0, self.x1, self.y1
            ))
        }
    }
}

/// [`render_progressive`] for the pixels of `window` only: `acc` is the window's size and
/// its pixel (x, y) is the image's (window.x0 + x, window.y0 + y), with exactly the samples
/// the whole render gives that pixel (adaptive sampling included: each pixel's decisions
/// look at its own samples only). Tiles rendered anywhere assemble into the whole image.
pub fn render_window_progressive(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    window: Window,
    acc: &mut Accumulator,
    control: &RenderControl,
) -> Result<(RenderStats, StopReason), RenderError> {
    if settings.spp == 0 {
        return Err(RenderError::ZeroSpp);
    }
    window
        .check(camera.width, camera.height)
        .map_err(RenderError::BadWindow)?;
    if (acc.width, acc.height) != (window.width(), window.height()) {
        *acc = Accumulator::new(window.width(), window.height());
    }
    let ctx = RenderContext::new(scene, camera, settings)?;
    let mut work = move || passes(&ctx, acc, control, (window.x0, window.y0));
    if settings.threads == 0 {
        Ok(work())
    } else {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(settings.threads)
            .build()
            .map_err(|e| RenderError::ThreadPool(e.to_string()))?;
        Ok(pool.install(work))
    }
}

/// The passes over `acc`, whose pixel (x, y) is the image's (origin.0 + x, origin.1 + y).
fn passes(
    ctx: &RenderContext,
    acc: &mut Accumulator,
    control: &RenderControl,
    origin: (u32, u32),
) -> (RenderStats, StopReason) {
    let settings = ctx.settings;
    let spp = settings.spp;
    let width = acc.width as usize;
    let start = Instant::now();
    let deadline = settings
        .time_limit
        .filter(|t| t.is_finite() && *t >= 0.0)
        .map(|t| start + Duration::from_secs_f32(t));
    let rays = AtomicU64::new(0);
    let non_finite = AtomicU64::new(0);
    let samples_total = spp as u64 * acc.pixels.len() as u64;
    let samples_done = AtomicU64::new(acc.pixels.iter().map(|p| p.samples.min(spp) as u64).sum());
    let stopped = AtomicBool::new(false);
    let mut stats = RenderStats::default();
    let mut last_checkpoint = Instant::now();
    let before = acc.total_samples();
    let reason = loop {
        let active = acc.pixels.iter().any(|p| !p.converged && p.samples < spp);
        if !active {
            break StopReason::Finished;
        }
        let pass = stats.passes;
        acc.pixels.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            let cancelled = control.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
            if cancelled || deadline.is_some_and(|d| Instant::now() >= d) {
                stopped.store(true, Ordering::Relaxed);
                return;
            }
            let mut obs = NoObserver::default();
            let mut bad = 0u64;
            let mut added = 0u64;
            for (x, px) in row.iter_mut().enumerate() {
                if px.converged || px.samples >= spp {
                    continue;
                }
                let n0 = px.samples;
                let until = round_end(n0, spp);
                let (px_x, px_y) = (origin.0 + x as u32, origin.1 + y as u32);
                ctx.add_samples(px_x, px_y, px, until, &mut obs, &mut bad);
                added += (until - n0) as u64;
                if let Some(threshold) = settings.noise_threshold {
                    if px.samples >= settings.min_spp.max(2) && px.relative_error(1e-3) < threshold as f64 {
                        px.converged = true;
                        added += (spp - px.samples) as u64; // counts as done for progress
                    }
                }
            }
            let total_rays = rays.fetch_add(obs.rays, Ordering::Relaxed) + obs.rays;
            non_finite.fetch_add(bad, Ordering::Relaxed);
            let done = samples_done.fetch_add(added, Ordering::Relaxed) + added;
            (control.progress)(Progress {
                samples_done: done,
                samples_total,
                rays: total_rays,
                pass,
            });
        });
        stats.passes += 1;
        if stopped.load(Ordering::Relaxed) {
            break if control.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                StopReason::Cancelled
            } else {
                StopReason::TimeLimit
            };
        }
        if let Some((interval, save)) = control.checkpoint {
            if last_checkpoint.elapsed() >= interval {
                save(acc);
                last_checkpoint = Instant::now();
            }
        }
    };
    stats.rays = rays.into_inner();
    stats.non_finite_samples = non_finite.into_inner();
    stats.samples = acc.total_samples() - before;
    (stats, reason)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shape::{Plane, Shape, Sphere};
    use crate::light::Light;
    use crate::material::Material;
    use crate::texture::Texture;

    fn small_scene() -> (Scene, Camera) {
        let mut s = Scene::new();
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::splat(0.8)),
            },
        );
        let glass = s.add_material(
            "glass",
            Material::Glass {
                ior: 1.5,
                tint: Vec3::ONE,
            },
        );
        s.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), white);
        s.add_sphere("ball", Vec3::new(0.0, 1.0, 0.0), 1.0, glass);
        s.add_light(
            "lamp",
            Light::Sphere {
                sphere: Sphere::new(Vec3::new(2.0, 4.0, 1.0), 0.7),
                radiance: Vec3::splat(10.0),
            },
        );
        s.sky = crate::sky::Sky::Constant(Vec3::new(0.3, 0.5, 0.9));
        let cam = Camera::new(
            Vec3::new(0.0, 2.0, 6.0),
            Vec3::new(0.0, 0.8, 0.0),
            Vec3::Y,
            45.0,
            24,
            16,
        )
        .unwrap();
        (s, cam)
    }

    #[test]
    fn identical_for_one_and_two_threads() {
        let (scene, cam) = small_scene();
        let one = RenderSettings {
            spp: 4,
            seed: 9,
            threads: 1,
            ..RenderSettings::default()
        };
        let two = RenderSettings { threads: 2, ..one };
        let (a, _) = render(&scene, &cam, &one, &|_| {}).unwrap();
        let (b, _) = render(&scene, &cam, &two, &|_| {}).unwrap();
        assert_eq!(a.pixels, b.pixels);
        // And the seed matters: soft shadows come out differently.
        let (c, _) = render(&scene, &cam, &RenderSettings { seed: 10, ..one }, &|_| {}).unwrap();
        assert_ne!(a.pixels, c.pixels);
    }

    #[test]
    fn progress_reaches_every_sample_and_counts_rays() {
        let (scene, cam) = small_scene();
        let max_done = AtomicU64::new(0);
        let max_pass = AtomicU64::new(0);
        let (_, stats) = render(
            &scene,
            &cam,
            &RenderSettings {
                spp: 3,
                ..RenderSettings::default()
            },
            &|p| {
                assert_eq!(p.samples_total, 3 * 24 * 16);
                max_done.fetch_max(p.samples_done, Ordering::Relaxed);
                max_pass.fetch_max(p.pass as u64, Ordering::Relaxed);
            },
        )
        .unwrap();
        assert_eq!(max_done.into_inner(), 3 * 24 * 16);
        // Rounds end at 1, 2 and 3 samples: three passes.
        assert_eq!((max_pass.into_inner(), stats.passes), (2, 3));
        assert_eq!(stats.samples, 3 * 24 * 16);
        assert!(stats.rays >= 3 * 24 * 16);
        assert_eq!(stats.non_finite_samples, 0);
    }

    #[test]
    fn rounds_double_then_step_by_sixteen() {
        let mut n = 0;
        let mut ends = Vec::new();
        while n < 70 {
            n = round_end(n, 70);
            ends.push(n);
        }
        assert_eq!(ends, [1, 2, 4, 8, 16, 32, 48, 64, 70]);
    }

    fn path_settings(spp: u32) -> RenderSettings {
        RenderSettings {
            spp,
            seed: 3,
            threads: 2,
            integrator: Integrator::Path,
            ..RenderSettings::default()
        }
    }

    #[test]
    fn resumed_render_equals_an_uninterrupted_one() {
        let (mut scene, cam) = small_scene();
        scene.build_accel(crate::scene::Accel::Bvh);
        let full = path_settings(20);
        let (whole, _) = render(&scene, &cam, &full, &|_| {}).unwrap();
        // Cancel from the progress callback in the middle of the pass to 8 samples (rows
        // already started finish their round, the rest stay at 4), save, restore, go on.
        let cancel = AtomicBool::new(false);
        let progress = |p: Progress| {
            if p.pass == 3 {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let control = RenderControl {
            progress: &progress,
            cancel: Some(&cancel),
            checkpoint: None,
        };
        let mut acc = Accumulator::new(cam.width, cam.height);
        let (_, reason) = render_progressive(&scene, &cam, &full, &mut acc, &control).unwrap();
        assert_eq!(reason, StopReason::Cancelled);
        let partial = acc.total_samples();
        assert!(partial > 4 * 24 * 16 && partial < 8 * 24 * 16, "{partial}");
        let bytes = acc.to_bytes(full.fingerprint());
        let mut restored = Accumulator::from_bytes(&bytes, full.fingerprint(), cam.width, cam.height).unwrap();
        let one_thread = RenderSettings { threads: 1, ..full };
        assert_eq!(
            one_thread.fingerprint(),
            full.fingerprint(),
            "threads do not change the samples"
        );
        let (_, reason) =
            render_progressive(&scene, &cam, &one_thread, &mut restored, &RenderControl::new(&|_| {})).unwrap();
        assert_eq!(reason, StopReason::Finished);
        assert_eq!(restored.film().pixels, whole.pixels, "bit for bit");
        assert_ne!(
            path_settings(20).fingerprint(),
            RenderSettings { seed: 4, ..full }.fingerprint()
        );
    }

    #[test]
    fn time_limit_stops_early_with_a_usable_image() {
        let (scene, cam) = small_scene();
        let settings = RenderSettings {
            time_limit: Some(0.0),
            ..path_settings(1000)
        };
        let mut acc = Accumulator::new(cam.width, cam.height);
        let (stats, reason) =
            render_progressive(&scene, &cam, &settings, &mut acc, &RenderControl::new(&|_| {})).unwrap();
        assert_eq!(reason, StopReason::TimeLimit);
        assert!(stats.samples < 1000 * 24 * 16);
        assert!(acc.film().pixels.iter().all(|p| p.iter().all(|v| v.is_finite())));
    }

    #[test]
    fn adaptive_sampling_spends_less_on_easy_pixels() {
        let (scene, cam) = small_scene();
        let settings = RenderSettings {
            noise_threshold: Some(0.05),
            min_spp: 8,
            ..path_settings(256)
        };
        let mut acc = Accumulator::new(cam.width, cam.height);
        render_progressive(&scene, &cam, &settings, &mut acc, &RenderControl::new(&|_| {})).unwrap();
        let counts: Vec<u32> = acc.pixels.iter().map(|p| p.samples).collect();
        let (min, max) = (*counts.iter().min().unwrap(), *counts.iter().max().unwrap());
        assert!(min >= 8, "at least min_spp: {min}");
        assert!(max > min, "noisy pixels take more samples ({min}..{max})");
        assert!(acc.converged_pixels() > 0);
        assert!(acc.total_samples() < 256 * 24 * 16);
        for p in acc.pixels.iter().filter(|p| p.converged) {
            assert!(p.relative_error(1e-3) < 0.05);
        }
    }

    /// The pixels of `acc` (the window's) written into the whole image `out`.
    fn paste(out: &mut Accumulator, tile: &Accumulator, w: Window) {
        for y in 0..w.height() {
            for x in 0..w.width() {
                let to = ((w.y0 + y) * out.width + w.x0 + x) as usize;
                out.pixels[to] = tile.pixels[(y * tile.width + x) as usize];
            }
        }
    }

    #[test]
    fn tiles_assemble_into_the_whole_image_bit_for_bit() {
        let (scene, cam) = small_scene();
        let fixed = path_settings(6);
        let adaptive = RenderSettings {
            noise_threshold: Some(0.05),
            min_spp: 4,
            ..path_settings(64)
        };
        for settings in [fixed, adaptive] {
            let mut whole = Accumulator::new(cam.width, cam.height);
            render_progressive(&scene, &cam, &settings, &mut whole, &RenderControl::new(&|_| {})).unwrap();
            let mut assembled = Accumulator::new(cam.width, cam.height);
            // Uneven tiles, clipped at the right and bottom edges.
            for y0 in (0..cam.height).step_by(7) {
                for x0 in (0..cam.width).step_by(10) {
                    let w = Window {
                        x0,
                        y0,
                        x1: (x0 + 10).min(cam.width),
                        y1: (y0 + 7).min(cam.height),
                    };
                    let mut tile = Accumulator::new(0, 0);
                    let one = RenderSettings { threads: 1, ..settings };
                    render_window_progressive(&scene, &cam, &one, w, &mut tile, &RenderControl::new(&|_| {})).unwrap();
                    assert_eq!((tile.width, tile.height), (w.width(), w.height()));
                    paste(&mut assembled, &tile, w);
                }
            }
            assert_eq!(assembled, whole, "every pixel's state, bit for bit");
        }
        assert!(matches!(
            render_window_progressive(
                &scene,
                &cam,
                &fixed,
                Window {
                    x0: 20,
                    y0: 0,
                    x1: 30,
                    y1: 4
                },
                &mut Accumulator::new(0, 0),
                &RenderControl::new(&|_| {})
            ),
            Err(RenderError::BadWindow(_))
        ));
    }

    #[test]
    fn zero_spp_is_an_error() {
        let (scene, cam) = small_scene();
        assert!(render(
            &scene,
            &cam,
            &RenderSettings {
                spp: 0,
                ..RenderSettings::default()
            },
            &|_| {}
        )
        .is_err());
    }
}
