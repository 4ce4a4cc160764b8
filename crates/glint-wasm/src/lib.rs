//! glint-wasm: glint's core, compiled to WebAssembly for the page in `web/`.
//!
//! Two things live here, both plain Rust that the native tests exercise:
//!
//! * [`explain`]: the 2D ray-sphere explainer. A ray in the z = 0 plane is followed
//!   through mirror bounces between spheres; every number the page shows (a, b, c, the
//!   discriminant, the roots, hit points, normals, reflected directions) comes from
//!   [`Sphere::quadratic`], [`Sphere::intersect`] and [`reflect`].
//! * [`Renderer`]: a progressive renderer for a glint scene file. The core's
//!   `render::render` runs rows in parallel with rayon, which cannot spawn threads in a
//!   browser, so the rows are rendered here one pixel at a time with
//!   [`pass_sample`] (the core's `RenderContext::sample`), sequentially, a few rows per
//!   call so that the Web Worker running it can answer a stop message between calls.
//!
//! **The progressive passes.** Pass 0 (the first) is exactly what the native renderer does
//! with `--spp 1 --seed S`: one ray through each pixel centre. Pass `k >= 1` is sample `k`
//! of a native render with more samples per pixel (the core's samplers make every sample a
//! pure function of seed, pixel and sample index), so later passes anti-alias and soften
//! shadows. The displayed image is the mean of the passes so far.
//!
//! The `extern "C"` exports the page calls are in [`exports`] (wasm32 only): no
//! wasm-bindgen, so building needs nothing but `rustup target add wasm32-unknown-unknown`.

use glam::Vec3;
use glint_core::integrator::{NoObserver, Segment};
use glint_core::math::reflect;
use glint_core::ray::Ray;
use glint_core::render::{RenderContext, RenderSettings};
use glint_core::scene::Accel;
use glint_core::shape::Sphere;
use glint_io::image_out::{linear_to_srgb, tonemap};
use glint_io::scene_file::SceneFile;
use glint_io::trace_json::{num, sphere_quadratic};
use serde_json::{json, Value};

#[cfg(target_arch = "wasm32")]
pub mod exports;

/// The largest image side the page may ask for.
pub const MAX_SIDE: u32 = 4096;

use glint_io::trace_json::v3;

/// The worked example as [`sphere_quadratic`] gives it (the same answer and field names as
/// `glint trace --origin --direction --sphere --json`), with a one-line verdict.
pub fn quadratic_json(origin: Vec3, direction: Vec3, center: Vec3, radius: f32) -> Value {
    let sphere = Sphere::new(center, radius);
    let ray = Ray::new(origin, direction);
    let verdict = match (sphere.quadratic(&ray).roots, sphere.intersect(&ray, 0.0, f32::INFINITY)) {
        (None, _) => "miss: the discriminant is negative, no real roots",
        (Some(_), None) => "miss: both roots are negative, the sphere is behind the ray",
        (Some((t0, _)), Some(_)) if t0 < 0.0 => "hit: the origin is inside, the far root is the hit",
        (Some(_), Some(_)) => "hit: the nearest root with t >= 0",
    };
    let mut out = sphere_quadratic(origin, direction, center, radius);
    out["verdict"] = json!(verdict);
    out
}

/// The explainer: a ray from `origin` along `direction` (2D, in the z = 0 plane) among
/// `spheres` (circles: centre x, y and radius), followed through at most `max_segments`
/// mirror bounces. Each segment lists the quadratic against every sphere and the nearest
/// hit; a segment that hits nothing is the last one ("sails past").
pub fn explain(origin: [f32; 2], direction: [f32; 2], spheres: &[[f32; 3]], max_segments: u32) -> Value {
    let spheres: Vec<Sphere> = spheres
        .iter()
        .map(|s| Sphere::new(Vec3::new(s[0], s[1], 0.0), s[2]))
        .collect();
    let mut ray = Ray::new(
        Vec3::new(origin[0], origin[1], 0.0),
        Vec3::new(direction[0], direction[1], 0.0),
    );
    let mut segments = Vec::new();
    let mut last_hit: Option<usize> = None;
    for _ in 0..max_segments.max(1) {
        if ray.dir == Vec3::ZERO || !ray.dir.is_finite() || !ray.origin.is_finite() {
            break;
        }
        let per_sphere: Vec<Value> = spheres
            .iter()
            .map(|s| quadratic_json(ray.origin, ray.dir, s.center, s.radius))
            .collect();
        // The nearest hit over the spheres. A mirror bounce leaves a convex sphere from
        // outside, so the sphere just hit cannot be hit again and is skipped (this also
        // removes the self-hit at t ~ 0 that rounding would otherwise give).
        let mut nearest: Option<(usize, glint_core::shape::SurfaceHit)> = None;
        for (i, s) in spheres.iter().enumerate() {
            if Some(i) == last_hit || s.radius <= 0.0 {
                continue;
            }
            if let Some(h) = s.intersect(&ray, 0.0, f32::INFINITY) {
                let nearer = match nearest {
                    None => true,
                    Some((_, n)) => h.t < n.t,
                };
                if nearer {
                    nearest = Some((i, h));
                }
            }
        }
        match nearest {
            Some((i, h)) => {
                let reflected = reflect(ray.dir, h.normal);
                segments.push(json!({
                    "origin": v3(ray.origin),
                    "direction": v3(ray.dir),
                    "spheres": per_sphere,
                    "hit": {
                        "sphere": i,
                        "t": num(h.t),
                        "point": v3(h.point),
                        "normal": v3(h.normal),
                        "reflected": v3(reflected),
                        "inside": (ray.origin - spheres[i].center).length() < spheres[i].radius,
                    },
                }));
                // An origin inside a sphere hits it from within: stop there, the explainer
                // is about mirror bounces off the outside.
                if (ray.origin - spheres[i].center).length() < spheres[i].radius {
                    break;
                }
                ray = Ray::new(h.point, reflected);
                last_hit = Some(i);
            }
            None => {
                segments.push(json!({
                    "origin": v3(ray.origin),
                    "direction": v3(ray.dir),
                    "spheres": per_sphere,
                    "hit": Value::Null,
                }));
                break;
            }
        }
    }
    json!({ "segments": segments })
}

/// The render settings of progressive pass `pass`: pass 0 is the native renderer's
/// `--spp 1` image (the pixel centre), pass `k >= 1` is sample `k` of a native render with
/// more samples (spread over the pixel filter).
pub fn pass_settings(sf: &SceneFile, seed: u64, pass: u32) -> RenderSettings {
    RenderSettings {
        spp: if pass == 0 { 1 } else { u32::MAX },
        seed,
        threads: 1,
        ..sf.render
    }
}

/// One sample of pixel (x, y) in progressive pass `pass`, with `ctx` built from
/// [`pass_settings`] (once per batch of pixels: it holds the light table and the filter's
/// tables). Non-finite samples count as black and are added to `non_finite` (native
/// rendering drops them the same way).
pub fn pass_sample(ctx: &RenderContext, pass: u32, x: u32, y: u32, non_finite: &mut u64) -> Vec3 {
    let s = ctx.sample(x, y, pass, &mut NoObserver::default());
    if s.radiance.is_finite() {
        s.radiance
    } else {
        *non_finite += 1;
        Vec3::ZERO
    }
}

/// The image size `glint render --width W --height H` gives: both given, exactly that;
/// one given, the other follows the scene's aspect ratio; none, the scene's size.
pub fn resolve_size(scene_w: u32, scene_h: u32, width: Option<u32>, height: Option<u32>) -> (u32, u32) {
    match (width, height) {
        (None, None) => (scene_w, scene_h),
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, ((w as f64 * scene_h as f64 / scene_w as f64).round() as u32).max(1)),
        (None, Some(h)) => (((h as f64 * scene_w as f64 / scene_h as f64).round() as u32).max(1), h),
    }
}

/// A loaded scene and its progressive accumulation.
pub struct Renderer {
    pub sf: SceneFile,
    pub seed: u64,
    /// Finished passes.
    pub passes: u32,
    sum: Vec<f32>,
    /// The mean of the finished passes, linear RGB, row-major, top row first, 3 floats a pixel.
    pub mean: Vec<f32>,
    /// `mean` tone-mapped with the scene's tone curve and exposure, sRGB, 4 bytes a pixel.
    pub rgba: Vec<u8>,
    pub non_finite: u64,
    /// The scene laid out for the GPU kernel, once [`Renderer::gpu_kernel`] accepted it.
    pub gpu: Option<glint_gpu::Kernel>,
}

impl Renderer {
    /// Parses `source` (a scene in any text format of the registry, picked by `file_name`'s
    /// extension; the name is used in errors), sets the size as
    /// `glint render --width --height` would and the seed (None: the scene's), and builds
    /// the BVH as the native renderer does.
    pub fn new(
        source: &str,
        file_name: &str,
        width: Option<u32>,
        height: Option<u32>,
        seed: Option<u64>,
    ) -> Result<Renderer, String> {
        Renderer::with_integrator(source, file_name, width, height, seed, None)
    }

    /// [`Renderer::new`] with the integrator overridden by name (`--integrator`; None: the
    /// scene's), e.g. "path", which the GPU kernel implements.
    pub fn with_integrator(
        source: &str,
        file_name: &str,
        width: Option<u32>,
        height: Option<u32>,
        seed: Option<u64>,
        integrator: Option<&str>,
    ) -> Result<Renderer, String> {
        let mut sf = glint_io::formats::load_str(source, file_name).map_err(|e| e.to_string())?;
        if sf.animation.is_some() {
            // As `glint render` does: the file at its time, blurred over its own shutter.
            sf = sf.for_render(0.0, None).map_err(|e| e.to_string())?;
        }
        if let Some(name) = integrator {
            sf.render.integrator =
                glint_io::render_settings::parse_integrator(name).map_err(|e| format!("integrator: {e}"))?;
        }
        let (w, h) = resolve_size(sf.camera.width, sf.camera.height, width, height);
        if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(format!(
                "image size {w}x{h}: width and height must be between 1 and {MAX_SIDE}"
            ));
        }
        sf.camera = sf.camera.with_size(w, h).map_err(|e| e.to_string())?;
        if let Some(s) = seed {
            sf.render.seed = s;
        }
        sf.render.spp = 1;
        sf.scene.build_accel(Accel::Bvh);
        let n = w as usize * h as usize;
        Ok(Renderer {
            seed: sf.render.seed,
            sf,
            passes: 0,
            sum: vec![0.0; n * 3],
            mean: vec![0.0; n * 3],
            rgba: vec![0; n * 4],
            non_finite: 0,
            gpu: None,
        })
    }

    pub fn width(&self) -> u32 {
        self.sf.camera.width
    }

    pub fn height(&self) -> u32 {
        self.sf.camera.height
    }

    /// What the page shows about the scene, as JSON.
    pub fn info(&self) -> Value {
        json!({
            "width": self.width(),
            "height": self.height(),
            "seed": self.seed,
            "integrator": self.sf.render.integrator.name(),
            "max_depth": self.sf.render.trace.max_depth,
            "light_samples": self.sf.render.trace.light_samples,
            "tonemap": self.sf.tonemap.to_string(),
            "exposure": self.sf.exposure,
            "objects": self.sf.scene.objects.len(),
            "lights": self.sf.scene.lights.len(),
            "warnings": self.sf.warnings,
        })
    }

    /// Renders rows `y0..y1` (clamped to the image) of the pass in progress (pass number
    /// `self.passes`) into the running sum.
    pub fn render_rows(&mut self, y0: u32, y1: u32) {
        let (w, h) = (self.width(), self.height());
        let settings = pass_settings(&self.sf, self.seed, self.passes);
        let Ok(ctx) = RenderContext::new(&self.sf.scene, &self.sf.camera, &settings) else {
            return;
        };
        for y in y0.min(h)..y1.min(h) {
            for x in 0..w {
                let c = pass_sample(&ctx, self.passes, x, y, &mut self.non_finite);
                let i = 3 * (y as usize * w as usize + x as usize);
                self.sum[i] += c.x;
                self.sum[i + 1] += c.y;
                self.sum[i + 2] += c.z;
            }
        }
    }

    /// Ends the pass in progress: updates `mean` and `rgba`; returns the passes done.
    pub fn finish_pass(&mut self) -> u32 {
        self.passes += 1;
        let inv = 1.0 / self.passes as f32;
        for (m, s) in self.mean.iter_mut().zip(&self.sum) {
            // For pass 1 this is the sample itself, bit for bit (x * 1.0 == x).
            *m = s * inv;
        }
        self.update_rgba();
        self.passes
    }

    /// `rgba` from `mean`: the scene's tone curve and exposure, sRGB (both renderers).
    fn update_rgba(&mut self) {
        for (px, rgb) in self.rgba.chunks_exact_mut(4).zip(self.mean.chunks_exact(3)) {
            let t = tonemap([rgb[0], rgb[1], rgb[2]], self.sf.tonemap, self.sf.exposure);
            for c in 0..3 {
                px[c] = (linear_to_srgb(t[c]) * 255.0).round().clamp(0.0, 255.0) as u8;
            }
            px[3] = 255;
        }
    }

    /// The render settings of the GPU renderer: the scene's, with a sample count that never
    /// runs out (the page stops when asked), so that every pass jitters within the pixel as
    /// passes 1.. of `glint render --device gpu --spp N` do. After N >= 2 passes the image is
    /// that render's, on the same adapter.
    pub fn gpu_settings(&self) -> RenderSettings {
        pass_settings(&self.sf, self.seed, 1)
    }

    /// Lays the scene out for the GPU kernel (kept in `self.gpu`), or says what the kernel
    /// does not implement: "the GPU path tracer does not implement F (used by U)".
    pub fn gpu_kernel(&mut self) -> Result<&glint_gpu::Kernel, String> {
        self.gpu = None;
        let kernel =
            glint_gpu::Kernel::new(&self.sf.scene, &self.sf.camera, &self.gpu_settings()).map_err(|e| match e {
                // The library's own wording ends with a command-line hint; the page says instead
                // which renderer it falls back to.
                glint_gpu::GpuError::Unsupported(u) => {
                    format!(
                        "the GPU path tracer does not implement {} (used by {})",
                        u.feature, u.user
                    )
                }
                other => other.to_string(),
            })?;
        Ok(self.gpu.insert(kernel))
    }

    /// Shows the GPU's accumulation after `passes` passes: `accum` is the kernel's output
    /// `glint_gpu::kernel::ACCUM` as read back (sums and counts per pixel); `mean` becomes its
    /// film (the same arithmetic as natively: glint_gpu::Kernel::film) and `rgba` its picture.
    pub fn show_accumulated(&mut self, accum: &[u8], passes: u32) -> Result<u32, String> {
        let kernel = self.gpu.as_ref().ok_or("the scene is not laid out for the GPU")?;
        let film = kernel.film(accum).map_err(|e| e.to_string())?;
        for (m, p) in self.mean.chunks_exact_mut(3).zip(&film.pixels) {
            m.copy_from_slice(p);
        }
        self.passes = passes;
        self.update_rgba();
        Ok(passes)
    }

    /// Renders one whole pass (for tests and simple callers).
    pub fn render_pass(&mut self) -> u32 {
        self.render_rows(0, self.height());
        self.finish_pass()
    }

    /// Where a world point lands on the image, in pixel units ((0, 0) is the top-left
    /// corner), or None behind the camera. The inverse of `Camera::ray`.
    pub fn project(&self, p: Vec3) -> Option<[f32; 2]> {
        let cam = &self.sf.camera;
        let forward = (cam.look_at - cam.eye).normalize();
        let right = forward.cross(cam.up).normalize();
        let true_up = right.cross(forward);
        let half_height = (cam.vfov_degrees.to_radians() * 0.5).tan();
        let half_width = half_height * cam.width as f32 / cam.height as f32;
        let d = p - cam.eye;
        let z = d.dot(forward);
        if z.is_nan() || z <= 1e-6 {
            return None;
        }
        let sx = d.dot(right) / z / half_width;
        let sy = d.dot(true_up) / z / half_height;
        Some([
            (sx + 1.0) * 0.5 * cam.width as f32,
            (1.0 - sy) * 0.5 * cam.height as f32,
        ])
    }

    /// The path of pixel (x, y)'s centre ray with the pixel's random numbers of pass 0:
    /// the JSON of `glint trace --pixel X,Y --json`, plus image positions for drawing
    /// (`screen_from`, `screen_to` per segment and shadow ray).
    pub fn trace_pixel(&self, x: u32, y: u32) -> Result<Value, String> {
        let (w, h) = (self.width(), self.height());
        if x >= w || y >= h {
            return Err(format!("pixel {x},{y} is outside the {w}x{h} image"));
        }
        let sf = &self.sf;
        let settings = RenderSettings {
            seed: self.seed,
            ..sf.render
        };
        let (colour, rec) = glint_core::render::trace_pixel(&sf.scene, &sf.camera, &settings, x, y);
        Ok(json!({
            "pixel": [x, y],
            "integrator": sf.render.integrator.name(),
            "color": [colour.x, colour.y, colour.z],
            "rays": rec.rays,
            "segments": rec.segments.iter().map(|s| self.segment_json(s)).collect::<Vec<_>>(),
        }))
    }

    /// A far point along a ray, for drawing rays that leave the scene.
    fn far_point(&self, ray: &Ray) -> Vec3 {
        let extent = self
            .sf
            .scene
            .bounds()
            .map(|(lo, hi)| (hi - lo).length())
            .filter(|e| e.is_finite())
            .unwrap_or(100.0)
            .clamp(1.0, 1e4);
        let reach = extent + (ray.origin - self.sf.camera.eye).length();
        ray.origin + ray.dir.normalize_or_zero() * reach
    }

    fn screen(&self, p: Vec3) -> Value {
        self.project(p).map(|[a, b]| json!([a, b])).unwrap_or(Value::Null)
    }

    /// One segment, in the shape `glint trace --pixel --json` prints
    /// ([`glint_io::trace_json::segment`]), plus where it and its shadow rays start and end
    /// on the image, for drawing.
    fn segment_json(&self, s: &Segment) -> Value {
        let mut v = glint_io::trace_json::segment(&self.sf.scene, s);
        if let Some(shadows) = v["shadow_rays"].as_array_mut() {
            for (j, sh) in s.shadows.iter().enumerate() {
                let end = if sh.distance.is_finite() {
                    sh.ray.origin + sh.ray.dir.normalize_or_zero() * sh.distance
                } else {
                    self.far_point(&sh.ray)
                };
                shadows[j]["screen_from"] = self.screen(sh.ray.origin);
                shadows[j]["screen_to"] = self.screen(end);
            }
        }
        let end = match &s.hit {
            Some(h) => h.surface.point,
            None => self.far_point(&s.ray),
        };
        v["screen_from"] = self.screen(s.ray.origin);
        v["screen_to"] = self.screen(end);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_io::scene_file::SHOWCASE_TOML;

    #[test]
    fn worked_example_hit_and_miss() {
        let q = quadratic_json(Vec3::ZERO, Vec3::X, Vec3::new(3.0, 0.0, 0.0), 1.0);
        assert_eq!(
            (q["a"].as_f64(), q["b"].as_f64(), q["c"].as_f64()),
            (Some(1.0), Some(-6.0), Some(8.0))
        );
        assert_eq!(q["discriminant"], json!(4));
        assert_eq!(q["t"], json!(2));
        assert_eq!(q["roots"], json!([2, 4]));
        let miss = quadratic_json(Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0), Vec3::new(3.0, 0.0, 0.0), 1.0);
        assert_eq!(miss["hit"], json!(false));
        assert_eq!(miss["discriminant"], json!(-124));
        assert!(miss["verdict"].as_str().unwrap().starts_with("miss"));
    }

    #[test]
    fn explainer_follows_a_bounce_to_the_second_sphere() {
        // Straight at sphere 1 and back along -x into sphere 2 behind the eye.
        let out = explain([0.0, 0.0], [1.0, 0.0], &[[3.0, 0.0, 1.0], [-3.0, 0.0, 1.0]], 8);
        let segs = out["segments"].as_array().unwrap();
        assert_eq!(segs[0]["hit"]["sphere"], json!(0));
        assert_eq!(segs[0]["hit"]["t"], json!(2));
        assert_eq!(segs[0]["hit"]["reflected"], json!([-1, 0, 0]));
        assert_eq!(segs[1]["hit"]["sphere"], json!(1));
        // Then back and forth until the segment limit.
        assert_eq!(segs.len(), 8);
        // Aimed high: a miss, one segment.
        let out = explain([0.0, 0.0], [1.0, 2.0], &[[3.0, 0.0, 1.0], [-3.0, 0.0, 1.0]], 8);
        let segs = out["segments"].as_array().unwrap();
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0]["hit"], Value::Null);
    }

    #[test]
    fn first_pass_is_native_spp1_and_later_passes_differ() {
        let mut r = Renderer::new(SHOWCASE_TOML, "showcase.toml", Some(32), Some(18), Some(7)).unwrap();
        assert_eq!((r.width(), r.height()), (32, 18));
        r.render_pass();
        // The native renderer's one-sample image, with the same settings.
        let mut sf = glint_io::scene_file::parse_scene(SHOWCASE_TOML, "showcase.toml").unwrap();
        sf.camera = sf.camera.with_size(32, 18).unwrap();
        sf.render.spp = 1;
        sf.render.seed = 7;
        sf.render.threads = 1;
        sf.scene.build_accel(Accel::Bvh);
        let (film, _) = glint_core::render::render(&sf.scene, &sf.camera, &sf.render, &|_| {}).unwrap();
        let native: Vec<f32> = film.pixels.iter().flatten().copied().collect();
        assert_eq!(r.mean, native);
        let first = r.mean.clone();
        r.render_pass();
        assert_eq!(r.passes, 2);
        assert_ne!(r.mean, first);
        assert!(r.rgba.chunks(4).all(|p| p[3] == 255));
    }

    #[test]
    fn trace_pixel_matches_the_first_pass_and_projects_its_hits() {
        let mut r = Renderer::new(SHOWCASE_TOML, "showcase.toml", Some(40), None, Some(3)).unwrap();
        assert_eq!(r.height(), 23, "aspect ratio of 800x450 kept");
        r.render_pass();
        let (x, y) = (20, 12);
        let t = r.trace_pixel(x, y).unwrap();
        let i = 3 * (y as usize * 40 + x as usize);
        let c: Vec<f64> = t["color"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for k in 0..3 {
            assert!((c[k] - r.mean[i + k] as f64).abs() < 1e-6, "{c:?}");
        }
        let seg0 = &t["segments"][0];
        assert_eq!(seg0["kind"], json!("primary"));
        // The primary ray starts at the eye and ends where it hits: its hit projects back
        // onto the pixel centre.
        if let Some(to) = seg0["screen_to"].as_array() {
            assert!((to[0].as_f64().unwrap() - 20.5).abs() < 1e-2, "{to:?}");
            assert!((to[1].as_f64().unwrap() - 12.5).abs() < 1e-2, "{to:?}");
        }
        assert!(r.trace_pixel(40, 0).is_err());
    }

    #[test]
    fn text_formats_other_than_toml_load_by_their_name() {
        let pbrt = "Film \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 4\nWorldBegin\nShape \"sphere\"\n";
        let r = Renderer::new(pbrt, "ball.pbrt", None, None, None).unwrap();
        assert_eq!((r.width(), r.height(), r.sf.scene.objects.len()), (8, 4, 1));
    }

    #[test]
    fn the_gpu_layout_is_glint_gpus_and_refusals_say_what_is_missing() {
        // The showcase's Whitted integrator runs in the kernel's `classic` entry point; a
        // Whitted tree deeper than its stack is refused by name: the page falls back to the
        // WebAssembly renderer and says why.
        let mut whitted = Renderer::new(SHOWCASE_TOML, "showcase.toml", Some(16), Some(9), Some(7)).unwrap();
        assert_eq!(whitted.gpu_kernel().map(|k| k.entry_point()), Ok("classic"));
        let deep_toml = SHOWCASE_TOML.replace("max_depth = 10", "max_depth = 40");
        let mut deep = Renderer::new(&deep_toml, "deep.toml", Some(16), Some(9), Some(7)).unwrap();
        let e = deep.gpu_kernel().err().expect("refused");
        assert!(
            e.contains("whitted integrator deeper than 32 segments") && e.contains("used by the render settings"),
            "{e}"
        );
        assert!(!e.contains("--device"), "no command-line hint on the page: {e}");
        // An animated file with a shutter is blurred, as `glint render` renders it: on the
        // CPU (WebAssembly); the kernel refuses motion blur by name.
        let animated = "[animation]\nfps = 24\n[camera]\neye = [0, 1, 5]\nlook_at = [0, 0.5, 0]\nshutter = [0, 0.25]\n\
                        [materials.red]\ntype = \"diffuse\"\nalbedo = [0.7, 0.1, 0.1]\n\
                        [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0.5, 0]\nradius = 0.5\nmaterial = \"red\"\n\
                        [shapes.animate]\ntimes = [0, 1]\ntranslate = [[-1, 0, 0], [1, 0, 0]]\n\
                        [[lights]]\ntype = \"point\"\nposition = [2, 4, 3]\nintensity = 30\n";
        let mut blurred = Renderer::new(animated, "animated.toml", Some(16), Some(9), Some(7)).unwrap();
        assert!(blurred.sf.scene.motion.is_some(), "the shutter was ignored");
        let e = blurred.gpu_kernel().err().expect("refused");
        assert!(e.contains("motion blur"), "{e}");
        // With the path integrator: the buffers and parameters of glint-gpu's own Kernel for
        // these settings (what `glint render --device gpu` binds), in the list's order.
        let mut r = Renderer::with_integrator(SHOWCASE_TOML, "showcase.toml", Some(16), Some(9), Some(7), Some("path"))
            .unwrap();
        let settings = r.gpu_settings();
        assert!(
            settings.spp > 1,
            "every pass jitters, as passes of a multi-sample render"
        );
        let native = glint_gpu::Kernel::new(&r.sf.scene, &r.sf.camera, &settings).unwrap();
        let k = r.gpu_kernel().unwrap();
        assert_eq!(k.buffers.len(), native.buffers.len());
        for (a, b) in k.buffers.iter().zip(&native.buffers) {
            assert_eq!(
                (a.binding, a.kind, a.name, &a.bytes),
                (b.binding, b.kind, b.name, &b.bytes)
            );
        }
        assert_eq!(k.params(3), native.params(3));
        // An accumulation of 2 samples of (1, 2, 3) in every pixel shows as (0.5, 1, 1.5).
        let px: Vec<u8> = [1.0f32, 2.0, 3.0, 2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let accum: Vec<u8> = px.iter().copied().cycle().take(16 * 9 * 16).collect();
        assert_eq!(r.show_accumulated(&accum, 2), Ok(2));
        assert_eq!(&r.mean[..3], &[0.5, 1.0, 1.5]);
        assert_eq!(r.passes, 2);
        assert!(r.show_accumulated(&accum[..16], 3).is_err(), "too few bytes");
        let bad = Renderer::with_integrator(SHOWCASE_TOML, "s.toml", None, None, None, Some("photon")).err();
        assert!(bad.is_some_and(|e| e.starts_with("integrator:")));
    }

    #[test]
    fn bad_scenes_and_sizes_are_errors() {
        let e = Renderer::new("[camera\n", "bad.toml", None, None, None).err().unwrap();
        assert!(e.starts_with("bad.toml:"), "{e}");
        assert!(Renderer::new(SHOWCASE_TOML, "s.toml", Some(0), Some(5), None).is_err());
        let e = Renderer::new("ply\n", "m.ply", None, None, None).err().unwrap();
        assert!(e.contains(".toml (glint scene)"), "{e}");
        assert!(Renderer::new(SHOWCASE_TOML, "s.toml", Some(MAX_SIDE + 1), Some(5), None).is_err());
    }
}
