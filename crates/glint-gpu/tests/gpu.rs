//! The GPU path tracer against what it must equal: analytic answers (a white furnace, a closed
//! emitting box), itself (determinism) and the CPU path tracer (a statistical test on a
//! Cornell-like scene). Every test needs an adapter: where wgpu finds none, it is skipped
//! with a printed reason (and a line in `GLINT_SKIP_LOG`), never failed. On a machine
//! without a GPU, Mesa's lavapipe (`apt-get install mesa-vulkan-drivers`) is one; it is
//! slow, so the images are small and the sample counts low.
#![cfg(feature = "device")]

#[path = "../../glint-io/tests/common/skip.rs"]
mod skip;

use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::film::Film;
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::render::RenderSettings;
use glint_core::scene::Scene;
use glint_core::shape::{Quad, Shape, Sphere};
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_gpu::{Gpu, GpuError};
use std::sync::OnceLock;

/// The device, opened once for the whole test binary (opening compiles the kernel); `None`
/// when there is no adapter (the test calling it then returns, recorded as skipped).
fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Result<Gpu, String>> = OnceLock::new();
    let g = GPU.get_or_init(|| match Gpu::new() {
        Ok(g) => {
            eprintln!("GPU tests run on {:?}", g.adapter());
            Ok(g)
        }
        Err(GpuError::NoAdapter(e)) => Err(format!("{}: {e}", glint_gpu::NO_ADAPTER_HINT)),
        Err(e) => panic!("an adapter exists but the GPU could not be set up: {e}"),
    });
    match g {
        Ok(g) => Some(g),
        Err(why) => {
            skip::skip(why);
            None
        }
    }
}

fn diffuse(scene: &mut Scene, name: &str, albedo: Vec3) -> u32 {
    scene.add_material(
        name,
        Material::Diffuse {
            albedo: Texture::Constant(albedo),
        },
    )
}

fn checker(scene: &mut Scene, name: &str, a: Vec3, b: Vec3, scale: f32) -> u32 {
    scene.add_material(
        name,
        Material::Diffuse {
            albedo: Texture::Checker { a, b, scale },
        },
    )
}

fn path(spp: u32, seed: u64) -> RenderSettings {
    RenderSettings {
        spp,
        seed,
        integrator: Integrator::Path,
        ..RenderSettings::default()
    }
}

fn camera(eye: Vec3, look_at: Vec3, size: u32) -> Camera {
    Camera::new(eye, look_at, Vec3::Y, 45.0, size, size).expect("a valid camera")
}

fn render(scene: &Scene, cam: &Camera, s: &RenderSettings) -> Film {
    let gpu = gpu().expect("checked by the caller");
    let (film, stats) = gpu.render(scene, cam, s, &|_| {}).expect("the GPU renders the scene");
    assert_eq!(stats.non_finite_samples, 0, "non-finite samples");
    film
}

#[test]
fn white_furnace_gives_radiance_one_everywhere() {
    if gpu().is_none() {
        return;
    }
    // A diffuse sphere of albedo 1 inside a uniform white sky reflects exactly what it
    // receives: every pixel, on the sphere or not, has expectation 1.
    let mut scene = Scene::new();
    let white = diffuse(&mut scene, "white", Vec3::ONE);
    scene.add_sphere("ball", Vec3::ZERO, 1.0, white);
    scene.sky = Sky::Constant(Vec3::ONE);
    let cam = camera(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 24);
    let film = render(&scene, &cam, &path(16, 1));
    let mean = film.mean();
    assert!((mean - Vec3::ONE).abs().max_element() < 0.01, "image mean {mean}");
    // The central 8x8 pixels, all on the sphere: 1024 samples of an estimator whose standard
    // deviation is below 0.7 (a light sample weighs up to 4 cos(theta) / MIS), so the mean's
    // is about 0.02: 0.1 is 5 of them.
    let mut centre = Vec3::ZERO;
    for y in 8..16 {
        for x in 8..16 {
            centre += film.get(x, y) / 64.0;
        }
    }
    assert!((centre - Vec3::ONE).abs().max_element() < 0.1, "centre {centre}");
    // The corner sees the sky: exactly 1.
    assert_eq!(film.get(0, 0), Vec3::ONE);
}

/// A closed cube [-1, 1]^3 of inward-facing quads of albedo `albedo`, each a one-sided area
/// light of radiance `le`.
fn emitting_box(albedo: f32, le: f32) -> Scene {
    let mut scene = Scene::new();
    let wall = diffuse(&mut scene, "wall", Vec3::splat(albedo));
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            let e = |k: usize| Vec3::from_array(std::array::from_fn(|c| if c == k { 1.0 } else { 0.0 }));
            let inward = -sign * e(axis);
            let (mut u, mut v) = (2.0 * e(i), 2.0 * e(j));
            if u.cross(v).dot(inward) < 0.0 {
                std::mem::swap(&mut u, &mut v);
            }
            let corner = sign * e(axis) - e(i) - e(j);
            let quad = Quad::new(corner, u, v).expect("a square");
            let o = scene.add_object(format!("wall {axis}{sign}"), Shape::Quad(quad), wall);
            scene.add_emitter(o, Vec3::splat(le), false).expect("a quad emits");
        }
    }
    scene
}

#[test]
fn closed_emitting_box_sums_the_bounces() {
    if gpu().is_none() {
        return;
    }
    // Inside a closed box whose walls all emit le and reflect albedo a, a path of at most
    // `max_depth` segments collects le (1 + a + ... + a^(max_depth - 1)) everywhere.
    let (a, le) = (0.5f32, 1.0f32);
    let scene = emitting_box(a, le);
    let cam = camera(Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.0, 0.0, -1.0), 16);
    let s = path(16, 3);
    let film = render(&scene, &cam, &s);
    let expected = le * (1.0 - a.powi(s.trace.max_depth as i32)) / (1.0 - a);
    let mean = film.mean();
    assert!(
        (mean - Vec3::splat(expected)).abs().max_element() < 0.01 * expected,
        "image mean {mean}, expected {expected}"
    );
}

#[test]
fn same_seed_same_image_bit_for_bit() {
    if gpu().is_none() {
        return;
    }
    let scene = cornell();
    let cam = cornell_camera(16);
    let a = render(&scene, &cam, &path(4, 7));
    let b = render(&scene, &cam, &path(4, 7));
    let bits = |f: &Film| f.pixels.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b), "two renders with seed 7 differ");
    let c = render(&scene, &cam, &path(4, 8));
    assert_ne!(bits(&a), bits(&c), "seeds 7 and 8 gave the same image");
}

/// A Cornell-like box: red, green and white diffuse walls (the back one a checker), a quad
/// lamp under the ceiling, a checkered diffuse sphere, a mirror, a glass and a smooth plastic
/// sphere.
fn cornell() -> Scene {
    let mut s = Scene::new();
    let white = diffuse(&mut s, "white", Vec3::splat(0.73));
    let squares = checker(&mut s, "squares", Vec3::splat(0.73), Vec3::new(0.2, 0.2, 0.6), 0.25);
    let red = diffuse(&mut s, "red", Vec3::new(0.65, 0.05, 0.05));
    let green = diffuse(&mut s, "green", Vec3::new(0.12, 0.45, 0.15));
    let mirror = s.add_material("mirror", Material::Mirror { tint: Vec3::splat(0.9) });
    let glass = s.add_material(
        "glass",
        Material::Glass {
            ior: 1.5,
            tint: Vec3::ONE,
        },
    );
    let q = |c: Vec3, u: Vec3, v: Vec3| Shape::Quad(Quad::new(c, u, v).expect("a quad"));
    let (x, y, z) = (Vec3::X * 2.0, Vec3::Y * 2.0, Vec3::Z * 2.0);
    let o = Vec3::new(-1.0, 0.0, -1.0);
    s.add_object("floor", q(o, z, x), white);
    s.add_object("ceiling", q(o + y, x, z), white);
    s.add_object("back", q(o, x, y), squares);
    s.add_object("left", q(o, y, z), red);
    s.add_object("right", q(o + x, z, y), green);
    s.add_sphere("ball", Vec3::new(-0.45, 0.35, -0.3), 0.35, squares);
    s.add_sphere("mirror ball", Vec3::new(0.45, 0.3, -0.5), 0.3, mirror);
    s.add_sphere("glass ball", Vec3::new(0.2, 0.25, 0.35), 0.25, glass);
    let plastic = s.add_material(
        "red plastic",
        Material::Plastic {
            diffuse: Texture::Constant(Vec3::new(0.7, 0.1, 0.1)),
            ior: 1.5,
            roughness: 0.0,
        },
    );
    s.add_sphere("plastic ball", Vec3::new(-0.55, 0.2, 0.45), 0.2, plastic);
    let lamp = Quad::new(Vec3::new(-0.3, 1.98, -0.3), Vec3::X * 0.6, Vec3::Z * 0.6).expect("a quad");
    s.add_light(
        "lamp",
        Light::Quad {
            quad: lamp,
            radiance: Vec3::splat(15.0),
        },
    );
    s
}

fn cornell_camera(size: u32) -> Camera {
    camera(Vec3::new(0.0, 1.0, 3.4), Vec3::new(0.0, 1.0, 0.0), size)
}

/// The block statistic of the Mitsuba guard (glint-io/tests/peers_guard.rs), for two noisy
/// images: D = a - b per pixel and channel; per 8x8 block, t = mean(D) / its standard error
/// (from D's own spread, so edges do not inflate it). Returns (q = mean of t^2 over blocks
/// and channels, z per channel = the image mean of D over its standard error).
fn block_statistic(a: &Film, b: &Film) -> (f64, [f64; 3]) {
    const BLOCK: u32 = 8;
    let (w, h) = (a.width, a.height);
    let (mut q, mut terms) = (0.0, 0);
    let mut sum = [0.0f64; 3];
    let mut var = [0.0f64; 3];
    for by in (0..h).step_by(BLOCK as usize) {
        for bx in (0..w).step_by(BLOCK as usize) {
            for c in 0..3 {
                let d: Vec<f64> = (by..(by + BLOCK).min(h))
                    .flat_map(|y| (bx..(bx + BLOCK).min(w)).map(move |x| (x, y)))
                    .map(|(x, y)| (a.get(x, y)[c] - b.get(x, y)[c]) as f64)
                    .collect();
                let n = d.len() as f64;
                let m = d.iter().sum::<f64>() / n;
                let s2 = d.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0) / n;
                q += m * m / (s2 + 1e-12);
                terms += 1;
                sum[c] += m * n;
                var[c] += s2 * n * n;
            }
        }
    }
    let z = [0, 1, 2].map(|c| sum[c] / var[c].sqrt().max(1e-12));
    (q / terms as f64, z)
}

#[test]
fn agrees_with_the_cpu_path_tracer_within_noise() {
    if gpu().is_none() {
        return;
    }
    // 64x64 pixels, 32 spp each: 64 blocks x 3 channels. Under the hypothesis that both are
    // unbiased estimators of the same image, t is about Student-t with 63 degrees of freedom
    // (E t^2 = 1.03, sd of the mean of 192 t^2 about 0.11): q <= 1.5 is 4 sd away, and
    // |z| <= 4.5 as in the Mitsuba guard.
    let scene = cornell();
    let cam = cornell_camera(64);
    let s = path(32, 11);
    let gpu_film = render(&scene, &cam, &s);
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let (cpu_film, _) = glint_core::render::render(&cpu_scene, &cam, &path(32, 12), &|_| {}).expect("the CPU renders");
    let (q, z) = block_statistic(&gpu_film, &cpu_film);
    eprintln!(
        "GPU vs CPU: q = {q:.3}, z = {z:.2?}; means {} vs {}",
        gpu_film.mean(),
        cpu_film.mean()
    );
    assert!(q <= 1.5 && z.iter().all(|z| z.abs() <= 4.5), "q = {q}, z = {z:?}");
    // The test has power: 3% less light on the GPU's side fails it.
    let mut darker = gpu_film.clone();
    darker
        .pixels
        .iter_mut()
        .for_each(|p| p.iter_mut().for_each(|v| *v *= 0.97));
    let (q2, z2) = block_statistic(&darker, &cpu_film);
    assert!(
        q2 > 1.5 || z2.iter().any(|z| z.abs() > 4.5),
        "a 3% bias passed: q = {q2}, z = {z2:?}"
    );
}

#[test]
fn refuses_what_it_does_not_implement_by_name() {
    // No adapter needed: the refusal comes before the device.
    let whitted = RenderSettings {
        integrator: Integrator::Whitted,
        ..path(1, 0)
    };
    let e = glint_gpu::check(&cornell(), &whitted).expect_err("only the path integrator");
    assert!(e.to_string().contains("whitted"), "{e}");
    let mut scene = cornell();
    let waxed = scene.add_material(
        "waxed",
        Material::Plastic {
            diffuse: Texture::Constant(Vec3::ONE),
            ior: 1.5,
            roughness: 0.3,
        },
    );
    scene.add_object("ring", Shape::Sphere(Sphere::new(Vec3::ZERO, 0.1)), waxed);
    let e = glint_gpu::check(&scene, &path(1, 0)).expect_err("rough plastic is not implemented");
    assert!(e.to_string().contains("material 'waxed'"), "{e}");
}

/// A unit cube mesh [-0.5, 0.5]^3 (flat faces, outward counter-clockwise winding, uvs).
fn cube_mesh() -> std::sync::Arc<glint_core::mesh::Mesh> {
    let p: Vec<Vec3> = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) - Vec3::splat(0.5))
        .collect();
    let faces = [
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
    ];
    let tris = faces
        .iter()
        .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
        .collect();
    // uvs (x, z) + 0.5: the checker on a cube reads the mesh's own uvs.
    let uvs = p.iter().map(|v| glam::Vec2::new(v.x, v.z) + 0.5).collect();
    let (mesh, _) = glint_core::mesh::Mesh::new(p, tris, None, Some(uvs)).expect("a cube");
    std::sync::Arc::new(mesh)
}

/// A UV sphere of radius 1 with smooth vertex normals (the terminator fix matters here).
fn smooth_sphere_mesh(rings: u32, segments: u32) -> std::sync::Arc<glint_core::mesh::Mesh> {
    let mut p = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            p.push(Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()));
        }
    }
    let idx = |r: u32, s: u32| r * segments + s % segments;
    let mut tris = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (idx(r, s), idx(r, s + 1), idx(r + 1, s + 1), idx(r + 1, s));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    let normals = p.clone();
    let (mesh, _) = glint_core::mesh::Mesh::new(p, tris, Some(normals), None).expect("a sphere mesh");
    std::sync::Arc::new(mesh)
}

/// An open scene of everything else the kernel implements: a checkered ground plane, instanced and
/// rotated cube meshes (diffuse, rough copper), a smooth sphere mesh of gold (smooth
/// complex-IOR conductor), an emitting
/// mesh panel, point, spot and directional lights, a gradient sky, a thin-lens camera.
fn gallery() -> (Scene, Camera) {
    use glam::{Affine3A, Quat};
    use glint_core::shape::{Instance, Plane};
    let mut s = Scene::new();
    let grey = diffuse(&mut s, "grey", Vec3::splat(0.5));
    let orange = checker(
        &mut s,
        "orange checker",
        Vec3::new(0.8, 0.4, 0.1),
        Vec3::splat(0.9),
        0.25,
    );
    let tiles = checker(&mut s, "tiles", Vec3::splat(0.7), Vec3::splat(0.2), 0.5);
    let (eta, k) = glint_core::bsdf::conductor_preset("gold").expect("gold");
    let gold = s.add_material(
        "gold",
        Material::Conductor {
            eta,
            k,
            tint: Vec3::ONE,
            roughness: Texture::Constant(Vec3::ZERO),
        },
    );
    let (eta, k) = glint_core::bsdf::conductor_preset("copper").expect("copper");
    let copper = s.add_material(
        "brushed copper",
        Material::Conductor {
            eta,
            k,
            tint: Vec3::ONE,
            roughness: Texture::Constant(Vec3::splat(0.25)),
        },
    );
    let plane = Plane::new(Vec3::ZERO, Vec3::Y).expect("a plane");
    s.add_object("ground", Shape::Plane(plane), tiles);
    let cube = Shape::Mesh(cube_mesh());
    for (i, (t, angle, scale)) in [
        (Vec3::new(-0.8, 0.3, 0.0), 0.5f32, 0.6f32),
        (Vec3::new(0.9, 0.4, -0.4), -0.3, 0.8),
    ]
    .into_iter()
    .enumerate()
    {
        let m = Affine3A::from_scale_rotation_translation(Vec3::splat(scale), Quat::from_rotation_y(angle), t);
        let inst = Instance::new(cube.clone(), m).expect("an invertible transform");
        let m = if i == 0 { orange } else { copper };
        s.add_object(format!("cube {i}"), Shape::Instance(std::sync::Arc::new(inst)), m);
    }
    let ball = Instance::new(
        Shape::Mesh(smooth_sphere_mesh(12, 24)),
        Affine3A::from_scale_rotation_translation(Vec3::splat(0.45), Quat::IDENTITY, Vec3::new(0.1, 0.45, 0.5)),
    )
    .expect("an invertible transform");
    s.add_object("gold ball", Shape::Instance(std::sync::Arc::new(ball)), gold);
    let panel = Instance::new(
        Shape::Mesh(cube_mesh()),
        Affine3A::from_scale_rotation_translation(Vec3::new(0.8, 0.05, 0.8), Quat::IDENTITY, Vec3::new(0.0, 2.2, 0.0)),
    )
    .expect("an invertible transform");
    let lamp = s.add_object("panel", Shape::Instance(std::sync::Arc::new(panel)), grey);
    s.add_emitter(lamp, Vec3::splat(4.0), false).expect("the panel emits");
    s.add_light(
        "bulb",
        Light::Point {
            position: Vec3::new(-1.5, 1.5, 1.5),
            intensity: Vec3::new(2.0, 1.5, 1.0),
        },
    );
    s.add_light(
        "spot",
        Light::Spot {
            position: Vec3::new(1.5, 2.0, 1.0),
            direction: Vec3::new(-0.5, -1.0, -0.3).normalize(),
            intensity: Vec3::new(1.0, 2.0, 4.0),
            cos_falloff_start: 0.95,
            cos_cutoff: 0.85,
        },
    );
    s.add_light(
        "sun",
        Light::Directional {
            direction: Vec3::new(0.3, -1.0, -0.4).normalize(),
            irradiance: Vec3::splat(1.5),
        },
    );
    s.sky = Sky::Gradient {
        horizon: Vec3::new(0.6, 0.7, 0.8),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ground: Vec3::splat(0.1),
    };
    let cam = Camera::new(
        Vec3::new(0.0, 1.4, 3.5),
        Vec3::new(0.0, 0.4, 0.0),
        Vec3::Y,
        40.0,
        64,
        64,
    )
    .and_then(|c| c.with_lens(0.05, 3.4))
    .expect("a valid camera");
    (s, cam)
}

#[test]
fn the_sun_and_sky_plastic_and_rough_glass_agree_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // A smooth plastic ball and a diffuse one on a checkered ground plane under a sun and sky,
    // no other light: the sky's radiance, its mixture sampling and density, the plastic's
    // lobes (no mirrors: their sun glints would make the noise too heavy-tailed for 32 spp).
    let (_, cam) = gallery();
    let mut scene = Scene::new();
    let grey = diffuse(&mut scene, "grey", Vec3::splat(0.5));
    let tiles = checker(&mut scene, "tiles", Vec3::splat(0.7), Vec3::new(0.6, 0.3, 0.2), 0.5);
    let plane = glint_core::shape::Plane::new(Vec3::ZERO, Vec3::Y).expect("a plane");
    scene.add_object("ground", Shape::Plane(plane), tiles);
    let plastic = scene.add_material(
        "blue plastic",
        Material::Plastic {
            diffuse: Texture::Constant(Vec3::new(0.1, 0.2, 0.7)),
            ior: 1.5,
            roughness: 0.0,
        },
    );
    scene.add_sphere("ball", Vec3::new(-0.3, 0.5, 0.0), 0.5, plastic);
    scene.add_sphere("small ball", Vec3::new(0.6, 0.25, 0.6), 0.25, grey);
    let frosted = scene.add_material(
        "frosted",
        Material::RoughGlass {
            ior: 1.5,
            tint: Vec3::ONE,
            roughness: 0.3,
        },
    );
    scene.add_sphere("frosted ball", Vec3::new(0.7, 0.4, -0.5), 0.4, frosted);
    scene.sky = Sky::Sun {
        horizon: Vec3::new(0.6, 0.7, 0.8),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ground: Vec3::splat(0.1),
        sun: glint_core::sky::SunDisc::new(Vec3::new(-0.4, 0.8, 0.5), Vec3::splat(3.0), 2.0).expect("a sun"),
    };
    let gpu_film = render(&scene, &cam, &path(32, 31));
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let (cpu_film, _) = glint_core::render::render(&cpu_scene, &cam, &path(32, 32), &|_| {}).expect("the CPU renders");
    let (q, z) = block_statistic(&gpu_film, &cpu_film);
    eprintln!(
        "sun, GPU vs CPU: q = {q:.3}, z = {z:.2?}; means {} vs {}",
        gpu_film.mean(),
        cpu_film.mean()
    );
    assert!(q <= 1.5 && z.iter().all(|z| z.abs() <= 4.5), "q = {q}, z = {z:?}");
}

#[test]
fn rough_glass_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // A frosted ball filling most of the image, on a checkered plane under a gradient sky:
    // the rough dielectric's reflection and transmission through its generalized half vector.
    let mut scene = Scene::new();
    let tiles = checker(&mut scene, "tiles", Vec3::splat(0.8), Vec3::new(0.1, 0.3, 0.6), 0.3);
    let plane = glint_core::shape::Plane::new(Vec3::ZERO, Vec3::Y).expect("a plane");
    scene.add_object("ground", Shape::Plane(plane), tiles);
    let frosted = scene.add_material(
        "frosted",
        Material::RoughGlass {
            ior: 1.5,
            tint: Vec3::ONE,
            roughness: 0.2,
        },
    );
    scene.add_sphere("frosted ball", Vec3::new(0.0, 0.7, 0.0), 0.7, frosted);
    scene.sky = Sky::Gradient {
        horizon: Vec3::new(1.0, 0.9, 0.8),
        zenith: Vec3::new(0.2, 0.4, 1.0),
        ground: Vec3::splat(0.1),
    };
    let cam = camera(Vec3::new(0.0, 1.2, 2.6), Vec3::new(0.0, 0.6, 0.0), 64);
    let gpu_film = render(&scene, &cam, &path(32, 41));
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let (cpu_film, _) = glint_core::render::render(&cpu_scene, &cam, &path(32, 42), &|_| {}).expect("the CPU renders");
    let (q, z) = block_statistic(&gpu_film, &cpu_film);
    eprintln!(
        "rough glass, GPU vs CPU: q = {q:.3}, z = {z:.2?}; means {} vs {}",
        gpu_film.mean(),
        cpu_film.mean()
    );
    assert!(q <= 1.5 && z.iter().all(|z| z.abs() <= 4.5), "q = {q}, z = {z:?}");
}

#[test]
fn meshes_instances_and_every_light_agree_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // The same test as for the Cornell box, on the gallery: meshes through the bottom-level
    // trees, instance transforms, smooth normals, the complex Fresnel, every light kind and
    // the gradient sky, the thin lens.
    let (scene, cam) = gallery();
    let gpu_film = render(&scene, &cam, &path(32, 21));
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let (cpu_film, _) = glint_core::render::render(&cpu_scene, &cam, &path(32, 22), &|_| {}).expect("the CPU renders");
    let (q, z) = block_statistic(&gpu_film, &cpu_film);
    eprintln!(
        "gallery, GPU vs CPU: q = {q:.3}, z = {z:.2?}; means {} vs {}",
        gpu_film.mean(),
        cpu_film.mean()
    );
    assert!(q <= 1.5 && z.iter().all(|z| z.abs() <= 4.5), "q = {q}, z = {z:?}");
}
