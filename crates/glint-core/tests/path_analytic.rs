//! The path tracer against answers known in closed form.
//!
//! * Inside a closed box whose walls all emit `Le` and reflect diffusely with albedo `a`,
//!   the radiance everywhere is the geometric series `Le (1 + a + a^2 + ...)`: with a
//!   maximum of D path segments, `Le (1 - a^D) / (1 - a)`; unlimited, `Le / (1 - a)`. It
//!   holds for every point and direction, so every pixel must show it. Rendered with every
//!   sampler, with quad and with mesh emitters, it checks light sampling, BSDF sampling,
//!   MIS weights (which must sum to one), Russian roulette and the depth count.
//! * A white furnace: lossless objects (white diffuse, smooth glass, a perfect mirror)
//!   under a uniform sky of radiance 1 are invisible: every pixel is 1.

use glam::{Affine3A, Vec3};
use glint_core::camera::Camera;
use glint_core::integrator::{Integrator, TraceSettings};
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::render::{render, RenderSettings};
use glint_core::sampler::SamplerKind;
use glint_core::scene::{Accel, Scene};
use glint_core::shape::{Quad, Shape};
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use std::sync::Arc;

/// The six inward-facing walls of the cube [-1, 1]^3 as (corner, u, v), u x v pointing in.
fn walls() -> Vec<(Vec3, Vec3, Vec3)> {
    let mut out = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let n = Vec3::AXES[axis] * -sign; // inward normal
            let (a, b) = (Vec3::AXES[(axis + 1) % 3], Vec3::AXES[(axis + 2) % 3]);
            let (u, v) = if a.cross(b).dot(n) > 0.0 { (a, b) } else { (b, a) };
            let corner = Vec3::AXES[axis] * sign - u - v;
            out.push((corner, 2.0 * u, 2.0 * v));
        }
    }
    out
}

fn emitting_box(albedo: f32, le: f32, as_mesh: bool) -> Scene {
    let mut s = Scene::new();
    let m = s.add_material(
        "wall",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(albedo)),
        },
    );
    for (i, (c, u, v)) in walls().into_iter().enumerate() {
        let shape = if as_mesh {
            let p = vec![c, c + u, c + u + v, c + v];
            let (mesh, _) = Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]], None, None).unwrap();
            Shape::Mesh(Arc::new(mesh))
        } else {
            Shape::Quad(Quad::new(c, u, v).unwrap())
        };
        let o = s.add_object(format!("wall {i}"), shape, m);
        s.objects[o as usize].two_sided = false;
        s.add_emitter(o, Vec3::splat(le), false).unwrap();
    }
    s.build_accel(Accel::Bvh);
    s
}

fn camera_inside() -> Camera {
    Camera::new(
        Vec3::new(0.2, -0.3, 0.5),
        Vec3::new(-0.4, 0.1, -1.0),
        Vec3::Y,
        100.0,
        24,
        16,
    )
    .unwrap()
}

fn settings(spp: u32, max_depth: u32, sampler: SamplerKind) -> RenderSettings {
    RenderSettings {
        spp,
        seed: 5,
        integrator: Integrator::Path,
        sampler,
        trace: TraceSettings {
            max_depth,
            ..TraceSettings::default()
        },
        ..RenderSettings::default()
    }
}

/// Mean over the image, and the largest deviation of a pixel from `expected`.
fn check(scene: &Scene, cam: &Camera, s: &RenderSettings, expected: f32, mean_tol: f32, pixel_tol: f32) {
    let (film, stats) = render(scene, cam, s, &|_| {}).unwrap();
    assert_eq!(stats.non_finite_samples, 0);
    let mean = film.mean();
    let worst = film
        .pixels
        .iter()
        .flat_map(|p| p.iter())
        .map(|v| (v - expected).abs())
        .fold(0.0f32, f32::max);
    assert!(
        (mean - Vec3::splat(expected)).abs().max_element() < mean_tol * expected,
        "mean {mean} vs {expected} ({s:?})"
    );
    assert!(
        worst < pixel_tol * expected,
        "a pixel is off by {worst} from {expected}"
    );
}

#[test]
fn closed_emitting_box_with_truncated_depth() {
    // D = 1: the walls' own light; D = 3: Le (1 + a + a^2) = 1.75 for a = 0.5.
    for (depth, expected) in [(1u32, 1.0f32), (2, 1.5), (3, 1.75)] {
        for sampler in [SamplerKind::Sobol, SamplerKind::Independent] {
            let scene = emitting_box(0.5, 1.0, false);
            check(
                &scene,
                &camera_inside(),
                &settings(64, depth, sampler),
                expected,
                0.01,
                0.08,
            );
        }
    }
}

#[test]
fn closed_emitting_box_converges_to_the_geometric_series() {
    // Unlimited depth (Russian roulette ends paths): Le / (1 - a) = 2.5 for a = 0.6.
    for as_mesh in [false, true] {
        for sampler in [SamplerKind::Sobol, SamplerKind::Independent] {
            let scene = emitting_box(0.6, 1.0, as_mesh);
            check(&scene, &camera_inside(), &settings(128, 1000, sampler), 2.5, 0.01, 0.15);
        }
    }
}

#[test]
fn a_wrong_depth_count_fails_the_box_test() {
    // The same box at D = 3 is clearly not D = 2's answer: the test can tell them apart.
    let scene = emitting_box(0.5, 1.0, false);
    let (film, _) = render(&scene, &camera_inside(), &settings(64, 3, SamplerKind::Sobol), &|_| {}).unwrap();
    assert!((film.mean().x - 1.5).abs() > 0.2);
}

#[test]
fn white_furnace_hides_lossless_objects() {
    let mut s = Scene::new();
    let white = s.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::ONE),
        },
    );
    let glass = s.add_material(
        "glass",
        Material::Glass {
            ior: 1.5,
            tint: Vec3::ONE,
        },
    );
    let mirror = s.add_material("mirror", Material::Mirror { tint: Vec3::ONE });
    s.add_sphere("diffuse", Vec3::new(-1.2, 0.0, 0.0), 0.5, white);
    s.add_sphere("glass", Vec3::new(0.0, 0.0, 0.0), 0.5, glass);
    let inst = glint_core::shape::Instance::new(
        Shape::Sphere(glint_core::shape::Sphere::new(Vec3::ZERO, 1.0)),
        Affine3A::from_scale_rotation_translation(
            Vec3::new(0.5, 0.3, 0.4),
            glam::Quat::from_rotation_z(0.4),
            Vec3::new(1.2, 0.0, 0.0),
        ),
    )
    .unwrap();
    s.add_object("mirror ellipsoid", Shape::Instance(Arc::new(inst)), mirror);
    s.sky = Sky::Constant(Vec3::ONE);
    s.build_accel(Accel::Bvh);
    let cam = Camera::new(Vec3::new(0.0, 0.5, 4.0), Vec3::ZERO, Vec3::Y, 50.0, 32, 16).unwrap();
    check(&s, &cam, &settings(64, 1000, SamplerKind::Sobol), 1.0, 0.01, 0.2);
}

#[test]
fn whitted_in_the_box_gives_the_direct_lighting_answer() {
    // Whitted adds the walls' own light to their direct lighting (no interreflection):
    // Le (1 + a), the path tracer's answer for D = 2. Its light samples are area samples of
    // the quad lights, so the mean must agree within 1%; single pixels near the box's edges are
    // noisy (area sampling of the adjacent wall has a 1/d^2 singularity there).
    let scene = emitting_box(0.5, 1.0, false);
    let s = RenderSettings {
        integrator: Integrator::Whitted,
        trace: TraceSettings {
            light_samples: 4,
            ..TraceSettings::default()
        },
        ..settings(16, 8, SamplerKind::Sobol)
    };
    check(&scene, &camera_inside(), &s, 1.5, 0.01, 0.6);
}
