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
use glint_core::shape::{Quad, Shape};
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_gpu::{Gpu, GpuError};
use std::sync::OnceLock;

// The wavefront driver against the megakernel (bit for bit) and the analytic scenes.
#[path = "gpu/wavefront.rs"]
mod wavefront;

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
fn normal_maps_on_spheres_quads_and_planes_equal_the_cpus() {
    if gpu().is_none() {
        return;
    }
    // The analytic shapes' uv gradient (Sphere::surface_at, Quad, Plane) frames a normal map
    // as on the CPU: a map of bumps (its normals tilted towards +u and -v in turn) on a
    // sphere, a quad and a plane, Whitted's integrator (deterministic but for the camera
    // samples), the same seed on both devices. Without the map the image is far apart.
    let bumps: Vec<[f32; 4]> = (0..64)
        .map(|i| {
            let (x, y) = (i % 8, i / 8);
            if (x + y) % 2 == 0 {
                [0.85, 0.5, 0.8, 1.0]
            } else {
                [0.5, 0.15, 0.8, 1.0]
            }
        })
        .collect();
    let image = glint_core::image_texture::ImageTexture::new(8, 8, bumps, glint_core::image_texture::Wrap::Repeat)
        .expect("an image");
    let scene_with = |mapped: bool| {
        let mut scene = Scene::new();
        let m = scene.add_material(
            "bumpy",
            Material::MetalRough {
                base_color: Texture::Constant(Vec3::new(0.8, 0.7, 0.6)),
                metallic: Texture::Constant(Vec3::ZERO),
                roughness: Texture::Constant(Vec3::splat(0.5)),
                transmission: 0.0,
                ior: 1.5,
                normal_map: mapped.then(|| glint_core::material::NormalMap {
                    image: std::sync::Arc::new(image.clone()),
                    scale: 1.0,
                }),
            },
        );
        scene.add_sphere("ball", Vec3::new(-0.6, 0.5, 0.0), 0.5, m);
        let quad = Quad::new(
            Vec3::new(0.2, 0.1, -0.3),
            Vec3::new(0.8, 0.0, 0.2),
            Vec3::new(0.0, 0.8, 0.0),
        )
        .expect("a quad");
        scene.add_object("panel", Shape::Quad(quad), m);
        let floor = glint_core::shape::Plane::new(Vec3::ZERO, Vec3::Y).expect("a plane");
        scene.add_object("floor", Shape::Plane(floor), m);
        scene.add_light(
            "sun",
            Light::Point {
                position: Vec3::new(1.5, 3.0, 2.0),
                intensity: Vec3::splat(20.0),
            },
        );
        scene.sky = Sky::Constant(Vec3::splat(0.1));
        scene
    };
    let cam = camera(Vec3::new(0.0, 1.2, 3.0), Vec3::new(0.0, 0.4, 0.0), 40);
    let s = RenderSettings {
        integrator: glint_core::integrator::Integrator::Whitted,
        ..path(2, 6)
    };
    let mapped = scene_with(true);
    let (mean, _, far, gpu_rays, cpu_rays) = same_seed_difference(&mapped, &cam, &s);
    eprintln!("normal maps: GPU vs CPU mean |difference| {mean:.2e}, {far:.4} of pixels beyond 1e-3");
    assert_eq!(gpu_rays, cpu_rays);
    assert!(mean <= 1e-5 && far <= 0.01, "mean {mean}, {far} beyond 1e-3");
    let flat = render(&scene_with(false), &cam, &s);
    let bumped = render(&mapped, &cam, &s);
    let apart = mean_abs_red(&flat, &bumped);
    eprintln!("normal maps: with against without, mean |difference| {apart:.2e}");
    assert!(apart > 1e-2, "the map changed nothing: {apart}");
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

/// The GPU and the CPU render `scene` at `spp` (different seeds), the GPU with deliberate bug
/// `bug` (0: none); the block statistic of the two, printed with `label` and the time each
/// took.
fn gpu_vs_cpu(label: &str, scene: &Scene, cam: &Camera, spp: u32, bug: u32) -> (f64, [f64; 3]) {
    gpu_vs_cpu_with(label, scene, cam, &path(spp, 0), bug)
}

/// [`gpu_vs_cpu`] with the settings `s` (its seed replaced: 51 on the GPU, 52 on the CPU).
fn gpu_vs_cpu_with(label: &str, scene: &Scene, cam: &Camera, s: &RenderSettings, bug: u32) -> (f64, [f64; 3]) {
    let (gpu_film, cpu_film) = gpu_and_cpu(label, scene, cam, s, bug);
    block_statistic(&gpu_film, &cpu_film)
}

/// The GPU's and the CPU's images of [`gpu_vs_cpu_with`], the statistic and times printed.
fn gpu_and_cpu(label: &str, scene: &Scene, cam: &Camera, s: &RenderSettings, bug: u32) -> (Film, Film) {
    let gpu = gpu().expect("checked by the caller");
    let start = std::time::Instant::now();
    let (gpu_film, stats) = gpu
        .render_with_bug(scene, cam, &RenderSettings { seed: 51, ..*s }, &|_| {}, bug)
        .expect("the GPU renders the scene");
    let gpu_s = start.elapsed().as_secs_f64();
    assert_eq!(stats.non_finite_samples, 0, "non-finite samples");
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let start = std::time::Instant::now();
    let (cpu_film, _) = glint_core::render::render(&cpu_scene, cam, &RenderSettings { seed: 52, ..*s }, &|_| {})
        .expect("the CPU renders");
    let cpu_s = start.elapsed().as_secs_f64();
    let (q, z) = block_statistic(&gpu_film, &cpu_film);
    eprintln!(
        "{label} (bug {bug}), GPU vs CPU: q = {q:.3}, z = {z:.2?}; means {} vs {}; GPU {gpu_s:.2} s, CPU {cpu_s:.2} s",
        gpu_film.mean(),
        cpu_film.mean()
    );
    (gpu_film, cpu_film)
}

fn agrees(q: f64, z: [f64; 3]) -> bool {
    q <= 1.5 && z.iter().all(|z| z.abs() <= 4.5)
}

/// A 32x16 environment map: a sky gradient over a dark ground, a black band (cells the
/// sampler must never pick) and a small bright patch that dominates the lighting, so that
/// importance sampling and its density decide the noise and, if wrong, the mean.
fn patchy_map() -> std::sync::Arc<glint_core::envmap::EnvMap> {
    let (w, h) = (32u32, 16u32);
    let texels = (0..w * h)
        .map(|i| {
            let (c, r) = (i % w, i / w);
            if (3..=4).contains(&r) && (20..=21).contains(&c) {
                Vec3::new(60.0, 50.0, 35.0)
            } else if r == 7 {
                Vec3::ZERO
            } else if r < 8 {
                Vec3::new(0.3, 0.5, 0.9) * (1.0 - r as f32 / 10.0) + Vec3::splat(0.02 * c as f32)
            } else {
                Vec3::new(0.15, 0.1, 0.05)
            }
        })
        .collect();
    std::sync::Arc::new(glint_core::envmap::EnvMap::new(w, h, texels, 0.8).expect("a valid map"))
}

#[test]
fn an_environment_map_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // A diffuse ball, a rough copper one and a checkered ground lit only by the patchy map,
    // turned about +Y (world_from_map): the map's lookup, its importance sampling (the core's
    // own tables), its density in MIS with BSDF sampling, and the rotation.
    let mut scene = Scene::new();
    let grey = diffuse(&mut scene, "grey", Vec3::splat(0.6));
    let tiles = checker(&mut scene, "tiles", Vec3::splat(0.7), Vec3::new(0.5, 0.3, 0.2), 0.5);
    let (eta, k) = glint_core::bsdf::conductor_preset("copper").expect("copper");
    let copper = scene.add_material(
        "copper",
        Material::Conductor {
            eta,
            k,
            tint: Vec3::ONE,
            roughness: Texture::Constant(Vec3::splat(0.3)),
        },
    );
    let plane = glint_core::shape::Plane::new(Vec3::ZERO, Vec3::Y).expect("a plane");
    scene.add_object("ground", Shape::Plane(plane), tiles);
    scene.add_sphere("ball", Vec3::new(-0.45, 0.45, 0.0), 0.45, grey);
    scene.add_sphere("copper ball", Vec3::new(0.5, 0.4, 0.2), 0.4, copper);
    let turn = glam::Mat3::from_rotation_y(0.9);
    scene.sky = Sky::Map(glint_core::sky::Environment::new(patchy_map(), turn));
    let cam = camera(Vec3::new(0.0, 1.1, 2.8), Vec3::new(0.0, 0.5, 0.0), 64);
    let (q, z) = gpu_vs_cpu("environment map", &scene, &cam, 32, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    // Negative control: light samples that claim 1.3 times their density fail it.
    let (q, z) = gpu_vs_cpu("environment map", &scene, &cam, 32, glint_gpu::bug::ENV_PDF);
    assert!(!agrees(q, z), "a wrong density passed: q = {q}, z = {z:?}");
}

#[test]
fn rough_plastic_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // materials.toml's kind of rough plastic (alpha 0.1 and 0.35, a checkered base) under a
    // gradient sky and a quad lamp: the coat's GGX lobe, the core's transmittance table and
    // the lobe-picking probability.
    let mut scene = Scene::new();
    let tiles = checker(&mut scene, "tiles", Vec3::splat(0.7), Vec3::splat(0.25), 0.4);
    let plane = glint_core::shape::Plane::new(Vec3::ZERO, Vec3::Y).expect("a plane");
    scene.add_object("ground", Shape::Plane(plane), tiles);
    let red = scene.add_material(
        "red plastic",
        Material::Plastic {
            diffuse: Texture::Constant(Vec3::new(0.75, 0.1, 0.08)),
            ior: 1.5,
            roughness: 0.1,
        },
    );
    let waxed = scene.add_material(
        "waxed checker",
        Material::Plastic {
            diffuse: Texture::Checker {
                a: Vec3::new(0.1, 0.5, 0.2),
                b: Vec3::splat(0.8),
                scale: 0.3,
            },
            ior: 1.4,
            roughness: 0.35,
        },
    );
    scene.add_sphere("red ball", Vec3::new(-0.45, 0.45, 0.0), 0.45, red);
    scene.add_sphere("waxed ball", Vec3::new(0.5, 0.4, 0.2), 0.4, waxed);
    let white = diffuse(&mut scene, "lamp", Vec3::ZERO);
    let lamp = scene.add_object(
        "lamp",
        Shape::Quad(Quad::new(Vec3::new(-0.5, 2.0, -0.5), Vec3::X, Vec3::Z).expect("a quad")),
        white,
    );
    scene
        .add_emitter(lamp, Vec3::splat(3.0), false)
        .expect("the lamp emits");
    scene.sky = Sky::Gradient {
        horizon: Vec3::new(0.6, 0.7, 0.8),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ground: Vec3::splat(0.1),
    };
    let cam = camera(Vec3::new(0.0, 1.1, 2.6), Vec3::new(0.0, 0.45, 0.0), 64);
    let (q, z) = gpu_vs_cpu("rough plastic", &scene, &cam, 32, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    // Negative control: a coat that transmits everything (no table) fails it.
    let (q, z) = gpu_vs_cpu("rough plastic", &scene, &cam, 32, glint_gpu::bug::PLASTIC_TABLE);
    assert!(!agrees(q, z), "a coat without its table passed: q = {q}, z = {z:?}");
}

/// An 8x8 image of distinct colours (no symmetry: a flipped or shifted lookup shows).
fn patterned_image(wrap: glint_core::image_texture::Wrap) -> std::sync::Arc<glint_core::image_texture::ImageTexture> {
    let texels = (0..64)
        .map(|i| {
            let (c, r) = ((i % 8) as f32, (i / 8) as f32);
            [
                0.1 + 0.1 * c,
                0.9 - 0.1 * r,
                if (i * 7) % 3 == 0 { 0.8 } else { 0.15 },
                0.5,
            ]
        })
        .collect();
    let image = glint_core::image_texture::ImageTexture::new(8, 8, texels, wrap).expect("an image");
    std::sync::Arc::new(image)
}

/// A quad mesh of two triangles: corner `c`, edges `u` and `v`, uvs from (0, 0) to `uv_max`,
/// optional vertex colours (one per corner: c, c + u, c + u + v, c + v).
fn quad_mesh(c: Vec3, u: Vec3, v: Vec3, uv_max: glam::Vec2, colors: Option<Vec<Vec3>>) -> glint_core::mesh::Mesh {
    let p = vec![c, c + u, c + u + v, c + v];
    let uvs = vec![
        glam::Vec2::ZERO,
        glam::Vec2::new(uv_max.x, 0.0),
        uv_max,
        glam::Vec2::new(0.0, uv_max.y),
    ];
    let (mesh, _) = glint_core::mesh::Mesh::with_colors(p, vec![[0, 1, 2], [0, 2, 3]], None, Some(uvs), colors)
        .expect("a quad mesh");
    mesh
}

/// Image textures, glTF materials, vertex colours and culling: a ground mesh with a
/// repeating, v-mirrored image albedo tiled 3 x 2; a glTF metal-rough panel with vertex
/// colours, its roughness and metallic from image channels and a normal map; a rough-plastic
/// ball with an image base; a textured emitting panel; a back-face culled triangle in front
/// of the camera (seen from its back, so it must not be there), under a gradient sky. The
/// camera at `size` x `size`.
fn textures_scene(size: u32) -> (Scene, Camera) {
    use glint_core::image_texture::Wrap;
    use std::sync::Arc;
    let mut scene = Scene::new();
    let image = patterned_image(Wrap::Repeat);
    let mirrored = Arc::new((*patterned_image(Wrap::Repeat)).clone().with_wrap_v(Wrap::Mirror));
    let tex = |image: &Arc<glint_core::image_texture::ImageTexture>, channel| Texture::Image {
        image: image.clone(),
        factor: Vec3::ONE,
        channel,
    };
    let ground = scene.add_material(
        "ground",
        Material::Diffuse {
            albedo: tex(&mirrored, None),
        },
    );
    let floor = quad_mesh(
        Vec3::new(-2.0, 0.0, 2.0),
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -4.0),
        glam::Vec2::new(3.0, 2.0),
        None,
    );
    scene.add_object("floor", Shape::Mesh(Arc::new(floor)), ground);
    let normal_map = {
        // Tilted normals, alternating by column: a map the panel's shading must follow.
        let texels = (0..16)
            .map(|i| {
                if i % 2 == 0 {
                    [0.8, 0.5, 0.9, 1.0]
                } else {
                    [0.5, 0.25, 0.9, 1.0]
                }
            })
            .collect();
        glint_core::image_texture::ImageTexture::new(4, 4, texels, Wrap::Repeat).expect("an image")
    };
    let gltf = scene.add_material(
        "gltf panel",
        Material::MetalRough {
            base_color: tex(&image, None),
            metallic: tex(&image, Some(2)),
            roughness: tex(&image, Some(1)),
            transmission: 0.0,
            ior: 1.5,
            normal_map: Some(glint_core::material::NormalMap {
                image: Arc::new(normal_map),
                scale: 0.8,
            }),
        },
    );
    let colours = vec![
        Vec3::new(1.0, 0.6, 0.6),
        Vec3::ONE,
        Vec3::new(0.6, 1.0, 0.6),
        Vec3::new(0.6, 0.6, 1.0),
    ];
    let panel = quad_mesh(
        Vec3::new(-1.4, 0.0, -0.6),
        Vec3::new(1.3, 0.0, 0.3),
        Vec3::new(0.0, 1.2, 0.0),
        glam::Vec2::ONE,
        Some(colours),
    );
    scene.add_object("panel", Shape::Mesh(Arc::new(panel)), gltf);
    let waxed = scene.add_material(
        "waxed",
        Material::Plastic {
            diffuse: tex(&image, None),
            ior: 1.5,
            roughness: 0.2,
        },
    );
    scene.add_sphere("waxed ball", Vec3::new(0.6, 0.4, 0.1), 0.4, waxed);
    let black = diffuse(&mut scene, "black", Vec3::ZERO);
    let lamp = quad_mesh(
        Vec3::new(-0.8, 2.2, -1.0),
        Vec3::new(1.6, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 1.2),
        glam::Vec2::ONE,
        None,
    );
    let lamp = scene.add_object("lamp", Shape::Mesh(Arc::new(lamp)), black);
    scene
        .add_textured_emitter(lamp, Vec3::splat(6.0), image.clone(), true)
        .expect("the lamp emits");
    let grey = diffuse(&mut scene, "grey", Vec3::splat(0.5));
    // Its front faces away from the camera (+z): culled, the camera sees through it.
    let (mut veil, _) = glint_core::mesh::Mesh::new(
        vec![
            Vec3::new(-0.3, 0.3, 1.2),
            Vec3::new(0.0, 0.9, 1.2),
            Vec3::new(0.3, 0.3, 1.2),
        ],
        vec![[0, 1, 2]],
        None,
        None,
    )
    .expect("a triangle");
    veil.set_cull_back_faces(true);
    scene.add_object("veil", Shape::Mesh(Arc::new(veil)), grey);
    scene.sky = Sky::Gradient {
        horizon: Vec3::new(0.6, 0.7, 0.8),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ground: Vec3::splat(0.1),
    };
    let cam = camera(Vec3::new(0.0, 1.2, 2.8), Vec3::new(0.0, 0.4, 0.0), size);
    (scene, cam)
}

#[test]
fn image_textures_gltf_materials_colours_and_culling_agree_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    let (scene, cam) = textures_scene(64);
    let (q, z) = gpu_vs_cpu("textures", &scene, &cam, 32, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    // Negative control: images looked up upside down (v flipped) fail it.
    let (q, z) = gpu_vs_cpu("textures", &scene, &cam, 32, glint_gpu::bug::TEXTURE_FLIP);
    assert!(!agrees(q, z), "flipped textures passed: q = {q}, z = {z:?}");
}

#[test]
fn palettised_and_f32_images_agree_with_the_cpu() {
    use glint_core::image_texture::{ImageTexture, Wrap};
    use std::sync::Arc;
    if gpu().is_none() {
        return;
    }
    // Two image layouts in one scene (docs/gpu.md, "Buffers"): a 64x32 image of 8-bit sRGB
    // values (at most 256 distinct per channel: stored palettised, one word a texel) as a
    // floor's albedo tiled 2x2 and a glTF panel's roughness and metallic channels, and a
    // 24x24 HDR image (a smooth gradient, 576 distinct reds: RGBA f32) as the panel's base
    // colour, under a quad lamp and a gradient sky.
    let srgb = |b: u32| {
        let s = (b % 256) as f32 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    let eight_bit: Vec<[f32; 4]> = (0..64 * 32)
        .map(|i| {
            let (c, r) = (i % 64, i / 64);
            [
                srgb(40 + 3 * c),
                srgb(230 - 6 * r),
                srgb(if (c / 8 + r / 8) % 2 == 0 { 200 } else { 30 }),
                1.0,
            ]
        })
        .collect();
    let hdr: Vec<[f32; 4]> = (0..24 * 24)
        .map(|i| {
            let (c, r) = ((i % 24) as f32, (i / 24) as f32);
            [0.05 + i as f32 / 600.0, 0.2 + 0.03 * r, 0.9 - 0.035 * c, 1.0]
        })
        .collect();
    let eight_bit = Arc::new(ImageTexture::new(64, 32, eight_bit, Wrap::Repeat).expect("an image"));
    let hdr = Arc::new(ImageTexture::new(24, 24, hdr, Wrap::Clamp).expect("an image"));
    let tex = |image: &Arc<ImageTexture>, channel| Texture::Image {
        image: image.clone(),
        factor: Vec3::ONE,
        channel,
    };
    let mut scene = Scene::new();
    let ground = scene.add_material(
        "ground",
        Material::Diffuse {
            albedo: tex(&eight_bit, None),
        },
    );
    let floor = quad_mesh(
        Vec3::new(-2.0, 0.0, 2.0),
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -4.0),
        glam::Vec2::new(2.0, 2.0),
        None,
    );
    scene.add_object("floor", Shape::Mesh(Arc::new(floor)), ground);
    let gltf = scene.add_material(
        "gltf panel",
        Material::MetalRough {
            base_color: tex(&hdr, None),
            metallic: tex(&eight_bit, Some(2)),
            roughness: tex(&eight_bit, Some(0)),
            transmission: 0.0,
            ior: 1.5,
            normal_map: None,
        },
    );
    let panel = quad_mesh(
        Vec3::new(-1.0, 0.0, -0.5),
        Vec3::new(2.0, 0.0, 0.2),
        Vec3::new(0.0, 1.5, 0.0),
        glam::Vec2::ONE,
        None,
    );
    scene.add_object("panel", Shape::Mesh(Arc::new(panel)), gltf);
    let lamp = Quad::new(Vec3::new(-0.6, 2.4, -0.3), Vec3::X * 1.2, Vec3::Z * 1.0).expect("a quad");
    scene.add_light(
        "lamp",
        Light::Quad {
            quad: lamp,
            radiance: Vec3::splat(5.0),
        },
    );
    scene.sky = Sky::Gradient {
        horizon: Vec3::new(0.6, 0.7, 0.8),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ground: Vec3::splat(0.1),
    };
    let cam = camera(Vec3::new(0.0, 1.3, 2.8), Vec3::new(0.0, 0.5, 0.0), 48);
    // Both layouts are exercised: the kernel's buffers hold one image of each.
    let kernel = glint_gpu::Kernel::new(&scene, &cam, &path(1, 0)).expect("accepted");
    let data = kernel
        .buffers
        .iter()
        .find(|b| b.name == "data")
        .expect("the data buffer");
    let words: Vec<u32> = bytemuck_words(&data.bytes);
    let layouts: Vec<u32> = words
        .windows(5)
        .filter(|w| (w[0], w[1]) == (64, 32) || (w[0], w[1]) == (24, 24))
        .map(|w| w[4])
        .collect();
    assert!(layouts.contains(&1) && layouts.contains(&0), "layouts {layouts:?}");
    let (q, z) = gpu_vs_cpu("palettised and f32 images", &scene, &cam, 32, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    // Negative control: the palette's indices read from the wrong bytes fail it.
    let (q, z) = gpu_vs_cpu("palettised and f32 images", &scene, &cam, 32, glint_gpu::bug::PALETTE);
    assert!(!agrees(q, z), "misread palette indices passed: q = {q}, z = {z:?}");
}

#[test]
fn textures_beyond_one_binding_are_still_refused_with_their_size() {
    use glint_core::image_texture::{ImageTexture, Wrap};
    let Some(gpu) = gpu() else {
        return;
    };
    // A 3000x3000 HDR image (9 million distinct reds: it keeps the f32 layout, 144 MB), more
    // than the 128 MiB lavapipe (and WebGPU by default) binds: refused by name with its size
    // before anything is uploaded. An adapter that binds more renders it.
    let texels = (0..3000 * 3000).map(|i| [i as f32, 0.5, 0.5, 1.0]).collect();
    let image = ImageTexture::new(3000, 3000, texels, Wrap::Repeat).expect("an image");
    let mut scene = Scene::new();
    let m = scene.add_material(
        "huge",
        Material::Diffuse {
            albedo: Texture::Image {
                image: std::sync::Arc::new(image),
                factor: Vec3::splat(1e-7),
                channel: None,
            },
        },
    );
    scene.add_sphere("ball", Vec3::ZERO, 1.0, m);
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 8);
    match gpu.render(&scene, &cam, &path(1, 0), &|_| {}) {
        Err(GpuError::Unsupported(u)) => {
            let e = u.to_string();
            assert!(
                e.contains("a data buffer of 137 MiB (this adapter binds at most "),
                "{e}"
            );
            assert!(e.contains("(used by the scene)"), "{e}");
        }
        Ok(_) => eprintln!("this adapter binds a 137 MiB buffer: rendered"),
        Err(e) => panic!("{e:?}"),
    }
}

fn bytemuck_words(bytes: &[u8]) -> Vec<u32> {
    bytes
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .collect()
}

/// A scene file loaded through glint-io, its camera at `width` x `height`, and its path
/// settings at `spp` (max depth, ray offsets and pixel filter from the file).
fn scene_file(file: &std::path::Path, width: u32, height: u32, spp: u32) -> (Scene, Camera, RenderSettings) {
    let sf = glint_io::formats::load(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let cam = sf.camera.with_size(width, height).expect("a valid camera");
    let s = RenderSettings {
        trace: sf.render.trace,
        filter: sf.render.filter,
        ..path(spp, 0)
    };
    (sf.scene, cam, s)
}

fn repository_scene(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

/// A file under ../shared (beside the repository; `GLINT_SHARED` names another folder), or
/// `None`, the skip recorded, when ../shared is absent (as glint-io's tests/common `shared`).
fn shared(rel: &str) -> Option<std::path::PathBuf> {
    let root = match std::env::var_os("GLINT_SHARED") {
        Some(dir) => std::path::PathBuf::from(dir),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
    };
    if !root.is_dir() {
        skip::skip(&format!("../shared is absent (needs ../shared/{rel})"));
        return None;
    }
    let p = root.join(rel);
    assert!(
        p.exists(),
        "../shared/{rel} is missing: ../shared is here, so the test needs it"
    );
    Some(p)
}

#[test]
fn envmap_mesh_toml_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // The repository's environment-lit scene (a 64x32 HDR map, rough copper, rough plastic
    // and diffuse gems on a plane), at 64x48.
    let (scene, cam, s) = scene_file(&repository_scene("envmap-mesh.toml"), 64, 48, 32);
    let (q, z) = gpu_vs_cpu_with("envmap-mesh.toml", &scene, &cam, &s, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    let (q, z) = gpu_vs_cpu_with("envmap-mesh.toml", &scene, &cam, &s, glint_gpu::bug::ENV_PDF);
    assert!(!agrees(q, z), "a wrong density passed: q = {q}, z = {z:?}");
}

#[test]
fn materials_toml_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // The repository's materials scene (gold, rough copper, frosted and clear glass, rough
    // plastic, a glTF metal-rough ball under a sun and sky), at 64x32. The sun's glints on
    // the smooth metal and glass are so heavy-tailed at 32 spp that a few pixels decide the
    // means (unclamped, q passes but a biased plastic does too): both renders clamp samples
    // at 4 (--clamp, the same estimator on both sides), which gives the test its power.
    let (scene, cam, s) = scene_file(&repository_scene("materials.toml"), 64, 32, 32);
    let s = RenderSettings { clamp: Some(4.0), ..s };
    let (gpu_film, cpu_film) = gpu_and_cpu("materials.toml", &scene, &cam, &s, 0);
    let (q, z) = block_statistic(&gpu_film, &cpu_film);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    // Negative control: 5% less light on the GPU's side fails it. (The rough plastic ball is
    // about 70 of these 2048 pixels: a coat without its table, bug::PLASTIC_TABLE, passes
    // here at q 1.40; rough_plastic_agrees_with_the_cpu is its test.)
    let mut darker = gpu_film.clone();
    darker
        .pixels
        .iter_mut()
        .for_each(|p| p.iter_mut().for_each(|v| *v *= 0.95));
    let (q, z) = block_statistic(&darker, &cpu_film);
    eprintln!("materials.toml: the GPU image x 0.95: q = {q:.3}, z = {z:.2?}");
    assert!(!agrees(q, z), "a 5% bias passed: q = {q}, z = {z:?}");
}

#[test]
fn a_textured_gltf_model_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // ../shared's BoxTextured (Khronos sample: a cube whose base colour is a 256x256 image,
    // glTF metal-rough) under the patchy environment map, at 64x64.
    let Some(file) = shared("scenes/gltf-BoxTextured/glTF/BoxTextured.gltf") else {
        return;
    };
    let (mut scene, cam, s) = scene_file(&file, 64, 64, 32);
    scene.sky = Sky::Map(glint_core::sky::Environment::new(patchy_map(), glam::Mat3::IDENTITY));
    let (q, z) = gpu_vs_cpu_with("BoxTextured.gltf", &scene, &cam, &s, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    let (q, z) = gpu_vs_cpu_with("BoxTextured.gltf", &scene, &cam, &s, glint_gpu::bug::TEXTURE_FLIP);
    assert!(!agrees(q, z), "flipped textures passed: q = {q}, z = {z:?}");
}

#[test]
fn the_damaged_helmet_renders_and_agrees_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // ../shared's DamagedHelmet: four 2048x2048 8-bit images read (base colour,
    // metal-roughness, normal, emissive), 256 MiB as f32 texels, 64 MiB palettised: it binds
    // now. A small render (32x32, 16 spp) under a gradient sky, against the CPU.
    let Some(file) = shared("scenes/gltf-DamagedHelmet/glTF-Binary/DamagedHelmet.glb") else {
        return;
    };
    let (mut scene, cam, s) = scene_file(&file, 32, 32, 16);
    // The file's camera, narrowed so that the helmet fills the frame; samples clamped at 4
    // on both sides (its emissive panels and glints are heavy-tailed at 16 spp).
    let cam = Camera::new(cam.eye, cam.look_at, Vec3::Y, 14.0, 32, 32).expect("a valid camera");
    let s = RenderSettings { clamp: Some(4.0), ..s };
    scene.sky = Sky::Gradient {
        horizon: Vec3::new(0.6, 0.7, 0.8),
        zenith: Vec3::new(0.1, 0.2, 0.5),
        ground: Vec3::splat(0.1),
    };
    let (q, z) = gpu_vs_cpu_with("DamagedHelmet.glb", &scene, &cam, &s, 0);
    assert!(agrees(q, z), "q = {q}, z = {z:?}");
    let (q, z) = gpu_vs_cpu_with("DamagedHelmet.glb", &scene, &cam, &s, glint_gpu::bug::PALETTE);
    assert!(!agrees(q, z), "misread palette indices passed: q = {q}, z = {z:?}");
}

#[test]
fn the_kernels_sampler_values_are_the_cpus() {
    use glint_core::sampling::sampler::{PixelSampler, SamplerKind};
    let Some(gpu) = gpu() else {
        return;
    };
    // Integer arithmetic is exact: every 2D draw of the Sobol and the independent sampler,
    // for 70 pixels, several sample indices and seeds (one with high bits), bit for bit.
    let (pixels, draws) = (70u32, 12u32);
    for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
        for seed in [0u64, 7, 0x1234_5678_9abc_def0] {
            for sample in [0u32, 1, 5, 1000, u32::MAX - 3] {
                let got = gpu
                    .sampler_values(kind, seed, pixels, sample, draws)
                    .expect("the sampler runs");
                for p in 0..pixels {
                    let mut cpu = PixelSampler::new(kind, seed, p as u64, sample);
                    for k in 0..draws {
                        let want = cpu.next_2d();
                        let g = got[(p * draws + k) as usize];
                        assert_eq!(
                            (g[0].to_bits(), g[1].to_bits()),
                            (want[0].to_bits(), want[1].to_bits()),
                            "{kind:?} seed {seed} pixel {p} sample {sample} draw {k}: GPU {g:?}, CPU {want:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn the_shared_cornell_boxes_agree_with_the_cpu() {
    if gpu().is_none() {
        return;
    }
    // ../shared's Mitsuba 3 XML scenes: cbox-spheres (a mirror and a glass sphere in the
    // Cornell box, with its tent filter) and the measured Cornell box (RGB variant: Cornell's
    // coordinates in mm, blocks with per-face normals, the light in a coplanar opening); and
    // pbrt-v4's Cornell box (its filter too); at 64x64 and 32 spp.
    for rel in [
        "scenes/mitsuba3-cbox-spheres/cbox.xml",
        "scenes/cornell-box-mitsuba3-measured/cbox-rgb.xml",
        "scenes/pbrt-v4-cornell-box/scene-v4.pbrt",
    ] {
        let Some(file) = shared(rel) else {
            return;
        };
        let (scene, cam, s) = scene_file(&file, 64, 64, 32);
        let (gpu_film, cpu_film) = gpu_and_cpu(rel, &scene, &cam, &s, 0);
        let (q, z) = block_statistic(&gpu_film, &cpu_film);
        assert!(agrees(q, z), "{rel}: q = {q}, z = {z:?}");
        // Negative control: 5% less light on the GPU's side fails it (3% does not, at this
        // size: the glass sphere's caustic is noisy at 32 spp).
        let mut darker = gpu_film.clone();
        darker
            .pixels
            .iter_mut()
            .for_each(|p| p.iter_mut().for_each(|v| *v *= 0.95));
        let (q, z) = block_statistic(&darker, &cpu_film);
        eprintln!("{rel}: the GPU image x 0.95: q = {q:.3}, z = {z:.2?}");
        assert!(!agrees(q, z), "{rel}: a 5% bias passed: q = {q}, z = {z:?}");
    }
}

#[test]
fn every_pixel_filter_samples_as_the_cpu() {
    if gpu().is_none() {
        return;
    }
    use glint_core::filter::Filter;
    // Black silhouettes against a white sky, emitters seen directly only (max depth 1): a
    // pixel is its filter's weighted coverage, and the one randomness is where the filter
    // puts the samples. With the same seed the GPU draws the CPU's numbers, so the two images
    // must be the same up to f32 rounding (a rare sample on the other side of an edge, and
    // Gaussian and Mitchell offsets from a table within 1e-3 pixels of the CPU's exact
    // inverse); another filter gives a visibly other image.
    let mut scene = Scene::new();
    let black = diffuse(&mut scene, "black", Vec3::ZERO);
    scene.add_sphere("ball", Vec3::new(-0.4, 0.1, 0.0), 0.55, black);
    let bar = Quad::new(
        Vec3::new(0.3, -0.9, 0.2),
        Vec3::new(0.06, 0.0, 0.0),
        Vec3::new(0.25, 1.8, 0.0),
    )
    .expect("a quad");
    scene.add_object("bar", Shape::Quad(bar), black);
    scene.sky = Sky::Constant(Vec3::ONE);
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 40);
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let settings = |filter: Filter, spp: u32| {
        let mut s = RenderSettings { filter, ..path(spp, 7) };
        s.trace.max_depth = 1;
        s
    };
    let cpu = |s: &RenderSettings| {
        glint_core::render::render(&cpu_scene, &cam, s, &|_| {})
            .expect("renders")
            .0
    };
    let mean_abs = mean_abs_red;
    let filters = [
        Filter::Box { radius: 0.5 },
        Filter::Box { radius: 1.25 },
        Filter::Triangle { radius: 1.0 },
        Filter::from_name("gaussian").expect("a filter"),
        Filter::from_name("mitchell").expect("a filter"),
        // Catmull-Rom: deep negative lobes, so signed weights and sums far from the count.
        Filter::Mitchell {
            radius: 1.3,
            b: 0.0,
            c: 0.5,
        },
    ];
    for filter in filters {
        for spp in [1, 8] {
            let s = settings(filter, spp);
            let (g, c) = (render(&scene, &cam, &s), cpu(&s));
            let d = mean_abs(&g, &c);
            eprintln!("{filter:?}, {spp} spp: GPU vs CPU mean |difference| {d:.2e}");
            assert!(
                d <= 5e-4,
                "{filter:?} at {spp} spp: the GPU's image is {d} off the CPU's"
            );
        }
    }
    // Negative control: the GPU's Gaussian against the CPU's box (and the CPU's own Mitchell
    // against its Gaussian) are far apart.
    let g = render(&scene, &cam, &settings(filters[3], 8));
    let d = mean_abs(&g, &cpu(&settings(filters[0], 8)));
    eprintln!("GPU Gaussian vs CPU box: {d:.2e}");
    assert!(d > 5e-3, "Gaussian and box within {d}");
    let d = mean_abs(&cpu(&settings(filters[4], 8)), &cpu(&settings(filters[3], 8)));
    eprintln!("CPU Mitchell vs CPU Gaussian: {d:.2e}");
    assert!(d > 5e-3, "Mitchell and Gaussian within {d}");
}

/// The mean absolute difference of two images' red channels.
fn mean_abs_red(a: &Film, b: &Film) -> f64 {
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (p[0] - q[0]).abs() as f64)
        .sum();
    sum / a.pixels.len() as f64
}

/// The GPU's and the CPU's images with the same settings and seed: the mean and the largest
/// absolute difference over all pixels and channels, the share of pixels that differ by
/// more than 1e-3, and both ray counts.
fn same_seed_difference(scene: &Scene, cam: &Camera, s: &RenderSettings) -> (f64, f32, f64, u64, u64) {
    let gpu = gpu().expect("checked by the caller");
    let (g, gs) = gpu.render(scene, cam, s, &|_| {}).expect("the GPU renders the scene");
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let (c, cs) = glint_core::render::render(&cpu_scene, cam, s, &|_| {}).expect("the CPU renders");
    let d: Vec<f32> = g
        .pixels
        .iter()
        .zip(&c.pixels)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .collect();
    let mean = d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64;
    let max = d.iter().copied().fold(0.0f32, f32::max);
    let far = d.chunks(3).filter(|p| p.iter().any(|&v| v > 1e-3)).count() as f64 / (d.len() / 3) as f64;
    (mean, max, far, gs.rays, cs.rays)
}

#[test]
fn the_classic_integrators_equal_the_cpus_with_the_same_seed() {
    if gpu().is_none() {
        return;
    }
    use glint_core::integrator::Integrator;
    // Whitted's ray tracer and the normals and depth views trace the CPU's rays from the
    // CPU's random numbers (camera samples, area lights' samples in the tree's depth-first
    // order), so with the same seed the images are the same up to f32 rounding: the same ray
    // count, a mean difference at rounding level, a few pixels apart where a ray grazes an
    // edge. The repository's scenes (their own integrators are Whitted's: mirrors, glass,
    // checkers, area and point lights, instances, metals and glTF materials as the classic
    // tracer sees them), and a scene for what they lack: ambient light, several samples per
    // area light, an emissive material without a light, the back of a one-sided quad.
    let mut cases: Vec<(String, Scene, Camera, RenderSettings)> = Vec::new();
    for name in ["showcase.toml", "cornell.toml", "materials.toml", "instancing.toml"] {
        let (scene, cam, s) = scene_file(&repository_scene(name), 48, 32, 2);
        for integrator in [Integrator::Whitted, Integrator::Normals, Integrator::Depth] {
            let s = RenderSettings {
                integrator,
                seed: 9,
                ..s
            };
            cases.push((format!("{name} {}", integrator.name()), scene.clone(), cam, s));
        }
    }
    let mut scene = cornell();
    scene.ambient = Vec3::new(0.05, 0.04, 0.03);
    let glow = scene.add_material(
        "glow",
        Material::Emissive {
            radiance: Vec3::new(2.0, 1.0, 0.5),
        },
    );
    scene.add_sphere("glow ball", Vec3::new(0.6, 1.5, -0.6), 0.15, glow);
    let white = diffuse(&mut scene, "one-sided", Vec3::splat(0.8));
    let panel = Quad::new(
        Vec3::new(-0.9, 0.2, 0.8),
        Vec3::new(0.0, 0.6, 0.0),
        Vec3::new(0.0, 0.0, -0.5),
    )
    .expect("a quad");
    let id = scene.add_object("panel", Shape::Quad(panel), white);
    scene.objects[id as usize].two_sided = false;
    let mut s = RenderSettings {
        integrator: Integrator::Whitted,
        ..path(3, 4)
    };
    s.trace.light_samples = 3;
    cases.push((
        "cornell with ambient, emissive, one-sided".into(),
        scene,
        cornell_camera(40),
        s,
    ));
    for (label, scene, cam, s) in &cases {
        let (mean, max, far, gpu_rays, cpu_rays) = same_seed_difference(scene, cam, s);
        eprintln!("{label}: mean |difference| {mean:.2e}, max {max:.2e}, {far:.4} of pixels beyond 1e-3; rays {gpu_rays} / {cpu_rays}");
        assert_eq!(gpu_rays, cpu_rays, "{label}: the GPU traced other rays");
        assert!(
            mean <= 1e-5 && far <= 0.01,
            "{label}: mean {mean}, {far} of pixels beyond 1e-3"
        );
    }
    // Negative control: ambient light of 0.01 more on the CPU's side is far beyond that.
    let (_, mut scene, cam, s) = cases.pop().expect("a case");
    let gpu_film = render(&scene, &cam, &s);
    scene.ambient += Vec3::splat(0.01);
    scene.build_accel(glint_core::scene::Accel::default());
    let cpu_film = glint_core::render::render(&scene, &cam, &s, &|_| {})
        .expect("renders")
        .0;
    let mean = mean_abs_red(&gpu_film, &cpu_film);
    eprintln!("ambient + 0.01 on the CPU's side: mean |difference| {mean:.2e}");
    assert!(mean > 1e-3, "an ambient bias passed: {mean}");
}

#[test]
fn the_classic_integrators_are_refused_where_the_kernel_lacks_them() {
    use glint_core::integrator::Integrator;
    use glint_gpu::{GpuKernel, GpuOptions};
    let deep = RenderSettings {
        integrator: Integrator::Whitted,
        ..path(1, 0)
    };
    let mut too_deep = deep;
    too_deep.trace.max_depth = glint_gpu::kernel::WHITTED_MAX_DEPTH + 1;
    let e = glint_gpu::check(&cornell(), &too_deep).expect_err("a tree deeper than the stack");
    assert!(e.to_string().contains("deeper than 32 segments"), "{e}");
    let mut deepest = deep;
    deepest.trace.max_depth = glint_gpu::kernel::WHITTED_MAX_DEPTH;
    assert!(glint_gpu::check(&cornell(), &deepest).is_ok());
    let Some(gpu) = gpu() else {
        return;
    };
    let wave = GpuOptions {
        kernel: GpuKernel::Wavefront,
        ..GpuOptions::default()
    };
    let e = gpu
        .render_with(&cornell(), &cornell_camera(8), &deep, &wave, &|_| {}, None)
        .expect_err("the wavefront runs the path tracer only");
    assert!(
        e.to_string().contains("whitted integrator in the wavefront kernel"),
        "{e}"
    );
}

#[test]
fn adaptive_sampling_stops_the_pixels_the_cpu_stops() {
    if gpu().is_none() {
        return;
    }
    use glint_gpu::{GpuKernel, GpuOptions};
    // The kernel tests each pixel's noise where the CPU does (the end of each of its rounds:
    // 1, 2, 4, 8, 16, 32, 48 samples, ...) by the same relative error, from the CPU's random
    // numbers: with the same seed the same pixels stop after the same samples (but where f32
    // sums put a pixel's error on the other side of the threshold), and the image is the
    // CPU's up to rounding. The wavefront stops the same pixels, bit for bit.
    let scene = cornell();
    let cam = cornell_camera(32);
    let mut s = path(64, 3);
    s.noise_threshold = Some(0.05);
    let gpu = gpu().expect("checked");
    let mut acc = glint_core::film::Accumulator::new(cam.width, cam.height);
    let progress = |_| {};
    let control = glint_core::render::RenderControl::new(&progress);
    let (stats, reason) = gpu
        .render_progressive(&scene, &cam, &s, &GpuOptions::default(), &mut acc, &control)
        .expect("renders");
    assert_eq!(reason, glint_core::render::StopReason::Finished);
    let mut cpu_scene = scene.clone();
    cpu_scene.build_accel(glint_core::scene::Accel::default());
    let mut cpu = glint_core::film::Accumulator::new(cam.width, cam.height);
    let (cpu_stats, _) =
        glint_core::render::render_progressive(&cpu_scene, &cam, &s, &mut cpu, &control).expect("renders");
    let converged = acc.converged_pixels();
    let differ = acc
        .pixels
        .iter()
        .zip(&cpu.pixels)
        .filter(|(g, c)| (g.samples, g.converged) != (c.samples, c.converged))
        .count();
    eprintln!(
        "adaptive: {converged} of {} pixels stopped on the GPU, {} on the CPU; {differ} differ; samples {} / {}, rays {} / {}",
        acc.pixels.len(),
        cpu.converged_pixels(),
        acc.total_samples(),
        cpu.total_samples(),
        stats.rays,
        cpu_stats.rays
    );
    assert!(
        converged > acc.pixels.len() / 10 && converged < acc.pixels.len(),
        "{converged}"
    );
    assert!(differ <= acc.pixels.len() / 100, "{differ} pixels stopped elsewhere");
    let (g, c) = (acc.film(), cpu.film());
    let mean = mean_abs_red(&g, &c);
    assert!(mean <= 1e-3, "mean |difference| {mean}");
    let wave = GpuOptions {
        kernel: GpuKernel::Wavefront,
        ..GpuOptions::default()
    };
    let mut w = glint_core::film::Accumulator::new(cam.width, cam.height);
    gpu.render_progressive(&scene, &cam, &s, &wave, &mut w, &control)
        .expect("renders");
    assert_eq!(w, acc, "the wavefront stopped other pixels or summed otherwise");
    // A threshold every pixel passes at once: with min_spp 4 every pixel stops at the end of
    // the round of 4 samples, and so does the render, not after 64 passes.
    s.noise_threshold = Some(1e6);
    s.min_spp = 4;
    let mut all = glint_core::film::Accumulator::new(cam.width, cam.height);
    let (stats, reason) = gpu
        .render_progressive(&scene, &cam, &s, &GpuOptions::default(), &mut all, &control)
        .expect("renders");
    assert_eq!(reason, glint_core::render::StopReason::Finished);
    assert_eq!(all.converged_pixels(), all.pixels.len());
    assert_eq!(stats.passes, 4);
    assert!(all.pixels.iter().all(|p| p.samples == 4));
}
