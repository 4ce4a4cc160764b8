//! Rendering a whole image: one or more camera rays per pixel, in parallel over rows.
//!
//! Determinism: pixel (x, y) draws its random numbers from its own generator seeded by
//! (seed, y * width + x), so the image is identical whatever the number of threads.

use crate::camera::Camera;
use crate::film::Film;
use crate::integrator::{radiance, Integrator, NoObserver, Observer, TraceSettings};
use crate::sampling::Rng;
use crate::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel. 1 traces through the pixel centre; more jitter uniformly inside
    /// the pixel (anti-aliasing, soft shadows).
    pub spp: u32,
    pub seed: u64,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    pub integrator: Integrator,
    pub trace: TraceSettings,
}

impl Default for RenderSettings {
    fn default() -> RenderSettings {
        RenderSettings {
            spp: 16,
            seed: 0,
            threads: 0,
            integrator: Integrator::Whitted,
            trace: TraceSettings::default(),
        }
    }
}

/// Progress reported after each finished row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    pub rows_done: u32,
    pub rows_total: u32,
    /// Rays traced so far (camera, secondary and shadow rays).
    pub rays: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RenderStats {
    pub rays: u64,
    /// Samples that came out NaN or infinite and were dropped (should be zero).
    pub non_finite_samples: u64,
}

#[derive(Debug)]
pub enum RenderError {
    ThreadPool(String),
    ZeroSpp,
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::ThreadPool(e) => write!(f, "could not start the render threads: {e}"),
            RenderError::ZeroSpp => write!(f, "samples per pixel must be at least 1"),
        }
    }
}

impl std::error::Error for RenderError {}

/// The colour of one pixel: the mean over its samples. Non-finite samples are dropped and
/// counted, so NaN and infinity never reach the film.
#[inline]
pub fn render_pixel<O: Observer>(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    x: u32,
    y: u32,
    obs: &mut O,
    non_finite: &mut u64,
) -> Vec3 {
    let mut rng = Rng::for_pixel(settings.seed, y as u64 * camera.width as u64 + x as u64);
    let spp = settings.spp.max(1);
    let mut sum = Vec3::ZERO;
    for _ in 0..spp {
        let (jx, jy) = if spp == 1 {
            (0.5, 0.5)
        } else {
            (rng.next_f32(), rng.next_f32())
        };
        let ray = camera.ray(x as f32 + jx, y as f32 + jy);
        let l = radiance(settings.integrator, scene, &ray, &settings.trace, &mut rng, obs);
        if l.is_finite() {
            sum += l;
        } else {
            *non_finite += 1;
        }
    }
    sum / spp as f32
}

/// Follows the ray through the centre of pixel (x, y), with that pixel's random numbers
/// (the same generator as [`render_pixel`]), recording every segment and shadow ray: what
/// `glint trace --pixel` and the web page explain.
pub fn trace_pixel(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    x: u32,
    y: u32,
) -> (Vec3, crate::integrator::Recorder) {
    let ray = camera.ray(x as f32 + 0.5, y as f32 + 0.5);
    let mut rng = Rng::for_pixel(settings.seed, y as u64 * camera.width as u64 + x as u64);
    let mut rec = crate::integrator::Recorder::default();
    let colour = radiance(settings.integrator, scene, &ray, &settings.trace, &mut rng, &mut rec);
    (colour, rec)
}

/// Renders the image. `progress` is called (from worker threads) after every row.
pub fn render(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Film, RenderStats), RenderError> {
    if settings.spp == 0 {
        return Err(RenderError::ZeroSpp);
    }
    let work = || render_rows(scene, camera, settings, progress);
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

fn render_rows(
    scene: &Scene,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(Progress) + Sync),
) -> (Film, RenderStats) {
    let mut film = Film::new(camera.width, camera.height);
    let rays = AtomicU64::new(0);
    let non_finite = AtomicU64::new(0);
    let rows_done = AtomicU64::new(0);
    film.pixels
        .par_chunks_mut(camera.width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            let mut obs = NoObserver::default();
            let mut bad = 0u64;
            for (x, px) in row.iter_mut().enumerate() {
                *px = render_pixel(scene, camera, settings, x as u32, y as u32, &mut obs, &mut bad).to_array();
            }
            let total_rays = rays.fetch_add(obs.rays, Ordering::Relaxed) + obs.rays;
            non_finite.fetch_add(bad, Ordering::Relaxed);
            let done = rows_done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(Progress {
                rows_done: done as u32,
                rows_total: camera.height,
                rays: total_rays,
            });
        });
    let stats = RenderStats {
        rays: rays.into_inner(),
        non_finite_samples: non_finite.into_inner(),
    };
    (film, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::Light;
    use crate::material::Material;
    use crate::shape::{Plane, Shape, Sphere};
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
    fn progress_reaches_every_row_and_counts_rays() {
        let (scene, cam) = small_scene();
        let max_row = AtomicU64::new(0);
        let (_, stats) = render(
            &scene,
            &cam,
            &RenderSettings {
                spp: 1,
                ..RenderSettings::default()
            },
            &|p| {
                max_row.fetch_max(p.rows_done as u64, Ordering::Relaxed);
            },
        )
        .unwrap();
        assert_eq!(max_row.into_inner(), 16);
        assert!(stats.rays >= 24 * 16);
        assert_eq!(stats.non_finite_samples, 0);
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
