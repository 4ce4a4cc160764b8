//! The wavefront driver (`GpuKernel::Wavefront`): the same path tracer as the megakernel, so
//! the same image bit for bit on scenes that cover every kind of feature; waves smaller than
//! the film (the chunking) give the same image as one wave; and on its own, the analytic
//! scenes (a closed emitting box, a white furnace) and determinism. Small films and few
//! samples: lavapipe is slow and CI has 2 cores.

use super::*;
use glint_gpu::{GpuKernel, GpuOptions};

fn options(kernel: GpuKernel, wave_paths: Option<u32>) -> GpuOptions {
    GpuOptions { kernel, wave_paths }
}

fn render_with(
    scene: &Scene,
    cam: &Camera,
    s: &RenderSettings,
    o: GpuOptions,
) -> (Film, glint_core::render::RenderStats) {
    let gpu = gpu().expect("checked by the caller");
    let (acc, stats) = gpu
        .render_with(scene, cam, s, &o, &|_| {}, None)
        .unwrap_or_else(|e| panic!("the GPU ({}) renders the scene: {e}", o.kernel.name()));
    (acc.film(), stats)
}

fn bits(f: &Film) -> Vec<u32> {
    f.pixels.iter().flat_map(|p| p.map(f32::to_bits)).collect()
}

/// Renders with both kernels and asserts the two films are equal bit for bit, and the ray
/// counts too (the same paths traced the same rays). Returns the film.
fn same_image(label: &str, scene: &Scene, cam: &Camera, s: &RenderSettings) -> Film {
    let t = std::time::Instant::now();
    let (mega, ms) = render_with(scene, cam, s, options(GpuKernel::Megakernel, None));
    let t_mega = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let (wave, ws) = render_with(scene, cam, s, options(GpuKernel::Wavefront, None));
    let t_wave = t.elapsed().as_secs_f64();
    let differ = bits(&mega).iter().zip(bits(&wave)).filter(|(a, b)| **a != *b).count();
    eprintln!(
        "{label}: {}x{} at {} spp: megakernel {t_mega:.2} s, wavefront {t_wave:.2} s, {} rays, {differ} values differ",
        cam.width, cam.height, s.spp, ms.rays
    );
    assert_eq!(differ, 0, "{label}: the wavefront's image is not the megakernel's");
    assert_eq!(
        (ms.rays, ms.non_finite_samples),
        (ws.rays, ws.non_finite_samples),
        "{label}: stats"
    );
    assert!(mega.mean().max_element() > 0.0, "{label}: a black image proves nothing");
    mega
}

#[test]
fn the_wavefront_equals_the_megakernel_bit_for_bit() {
    if gpu().is_none() {
        return;
    }
    // Spheres (diffuse with a checker, mirror, glass, smooth plastic), quads, a quad lamp.
    let cornell_image = same_image("cornell", &cornell(), &cornell_camera(24), &path(4, 11));
    // The comparison has teeth, and the deliberate bugs reach the wavefront (so the negative
    // controls could run on it): lamp hits found by BSDF sampling at weight 1 change it.
    let gpu = gpu().expect("checked above");
    let (buggy, _) = gpu
        .render_with_options_and_bug(
            &cornell(),
            &cornell_camera(24),
            &path(4, 11),
            &options(GpuKernel::Wavefront, None),
            glint_gpu::bug::NO_BSDF_SAMPLE_WEIGHT,
        )
        .expect("the GPU renders the scene");
    assert!(
        buggy.mean().max_element() > cornell_image.mean().max_element(),
        "weight 1 for BSDF-sampled lamp hits must brighten the image"
    );
    // Meshes flat and smooth, instances, a rough conductor, point, spot, directional and mesh
    // lights, a gradient sky, a thin lens; with the independent sampler.
    let (scene, cam) = gallery();
    let cam = cam.with_size(24, 24).expect("a valid camera");
    let independent = RenderSettings {
        sampler: glint_core::sampling::sampler::SamplerKind::Independent,
        ..path(3, 5)
    };
    same_image("gallery", &scene, &cam, &independent);
    // Gold, rough copper, frosted and clear glass, rough plastic, glTF metal-rough under a
    // sun and sky, clamped.
    let (scene, cam, s) = scene_file(&repository_scene("materials.toml"), 32, 16, 3);
    same_image(
        "materials.toml",
        &scene,
        &cam,
        &RenderSettings { clamp: Some(4.0), ..s },
    );
    // An environment map (importance-sampled, MIS with BSDF sampling).
    let (scene, cam, s) = scene_file(&repository_scene("envmap-mesh.toml"), 32, 24, 3);
    same_image("envmap-mesh.toml", &scene, &cam, &s);
    // Image textures (palettised), glTF with a normal map, vertex colours, a textured
    // emitter, back-face culling.
    let (scene, cam) = textures_scene(24);
    same_image("textures", &scene, &cam, &path(3, 2));
}

#[test]
fn the_wavefront_in_small_waves_equals_one_wave() {
    if gpu().is_none() {
        return;
    }
    // 26 x 19 = 494 pixels: waves of 100 (the last one 94) and of 37 (13 full waves and a
    // 13-path one), against a single wave.
    let scene = cornell();
    let cam = Camera::new(
        Vec3::new(0.0, 1.0, 3.4),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::Y,
        40.0,
        26,
        19,
    )
    .expect("a valid camera");
    let s = path(2, 4);
    let (one, _) = render_with(&scene, &cam, &s, options(GpuKernel::Wavefront, None));
    for wave in [100, 37] {
        let (chunked, _) = render_with(&scene, &cam, &s, options(GpuKernel::Wavefront, Some(wave)));
        assert_eq!(bits(&one), bits(&chunked), "waves of {wave} paths differ from one wave");
    }
    assert!(one.mean().max_element() > 0.0);
}

#[test]
fn the_wavefront_sums_the_bounces_of_a_closed_emitting_box() {
    if gpu().is_none() {
        return;
    }
    // As closed_emitting_box_sums_the_bounces, on the wavefront: every path collects
    // le (1 + a + ... + a^(max_depth - 1)). Max depth 24 is more bounces than the host encodes
    // in one submission (16), so the live count is read back once between batches; Russian
    // roulette ends most paths before.
    let (a, le) = (0.5f32, 1.0f32);
    let scene = emitting_box(a, le);
    let cam = camera(Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.0, 0.0, -1.0), 16);
    for max_depth in [5, 24] {
        let mut s = path(16, 3);
        s.trace.max_depth = max_depth;
        let (film, stats) = render_with(&scene, &cam, &s, options(GpuKernel::Wavefront, None));
        assert_eq!(stats.non_finite_samples, 0);
        let expected = le * (1.0 - a.powi(max_depth as i32)) / (1.0 - a);
        let mean = film.mean();
        assert!(
            (mean - Vec3::splat(expected)).abs().max_element() < 0.01 * expected,
            "max depth {max_depth}: image mean {mean}, expected {expected}"
        );
        // And it is still the megakernel's image.
        let (mega, _) = render_with(&scene, &cam, &s, options(GpuKernel::Megakernel, None));
        assert_eq!(bits(&film), bits(&mega), "max depth {max_depth}: the kernels differ");
    }
}

#[test]
fn the_wavefront_passes_the_white_furnace_and_is_deterministic() {
    if gpu().is_none() {
        return;
    }
    // A diffuse sphere of albedo 1 in a uniform white sky: expectation 1 everywhere, the sky
    // exactly 1.
    let mut scene = Scene::new();
    let white = diffuse(&mut scene, "white", Vec3::ONE);
    scene.add_sphere("ball", Vec3::ZERO, 1.0, white);
    scene.sky = Sky::Constant(Vec3::ONE);
    let cam = camera(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 24);
    let o = options(GpuKernel::Wavefront, None);
    let (film, _) = render_with(&scene, &cam, &path(16, 1), o);
    let mean = film.mean();
    assert!((mean - Vec3::ONE).abs().max_element() < 0.01, "image mean {mean}");
    assert_eq!(film.get(0, 0), Vec3::ONE);
    // The same seed twice, bit for bit (queue order varies between runs; the image may not);
    // another seed differs.
    let (scene, cam) = (cornell(), cornell_camera(16));
    let (a, _) = render_with(&scene, &cam, &path(4, 7), o);
    let (b, _) = render_with(&scene, &cam, &path(4, 7), o);
    assert_eq!(bits(&a), bits(&b), "two wavefront renders with seed 7 differ");
    let (c, _) = render_with(&scene, &cam, &path(4, 8), o);
    assert_ne!(bits(&a), bits(&c), "seeds 7 and 8 gave the same image");
}
