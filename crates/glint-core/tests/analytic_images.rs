//! Image tests against analytic answers: whole renders whose correct value at every pixel
//! is known in closed form, computed here independently in f64.

use glam::{DVec3, Vec3};
use glint_core::camera::Camera;
use glint_core::integrator::{Integrator, TraceSettings};
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::render::{render, RenderSettings};
use glint_core::scene::Scene;
use glint_core::shape::{Plane, Shape};
use glint_core::texture::Texture;

fn settings(ray_epsilon: f32) -> RenderSettings {
    RenderSettings {
        spp: 1,
        seed: 0,
        threads: 0,
        integrator: Integrator::Whitted,
        trace: TraceSettings {
            max_depth: 4,
            ray_epsilon,
            light_samples: 1,
        },
        ..RenderSettings::default()
    }
}

/// f64 ray-sphere nearest positive t.
fn sphere_t(o: DVec3, d: DVec3, c: DVec3, r: f64) -> Option<f64> {
    let m = o - c;
    let a = d.dot(d);
    let b = 2.0 * d.dot(m);
    let cc = m.dot(m) - r * r;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let t0 = (-b - disc.sqrt()) / (2.0 * a);
    let t1 = (-b + disc.sqrt()) / (2.0 * a);
    [t0, t1].into_iter().find(|&t| t > 0.0)
}

/// A diffuse sphere under a directional light shows Lambert's cosine law: L = rho/pi E cos.
#[test]
fn lit_sphere_follows_cosine_falloff() {
    let rho = 0.7f32;
    let e = 2.0f32;
    let l_dir = DVec3::new(1.0, 1.0, 1.0).normalize(); // towards the light
    let mut scene = Scene::new();
    let m = scene.add_material(
        "grey",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(rho)),
        },
    );
    scene.add_sphere("ball", Vec3::ZERO, 1.0, m);
    scene.add_light(
        "sun",
        Light::Directional {
            direction: -l_dir.as_vec3(),
            irradiance: Vec3::splat(e),
        },
    );
    let cam = Camera::new(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 30.0, 64, 64).unwrap();
    let (film, _) = render(&scene, &cam, &settings(1e-4), &|_| {}).unwrap();
    let mut checked = 0;
    let mut lit = 0;
    for y in 0..64 {
        for x in 0..64 {
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
            let got = film.get(x, y).x as f64;
            let Some(t) = sphere_t(o, d, DVec3::ZERO, 1.0) else {
                assert_eq!(got, 0.0, "pixel {x},{y} misses: black sky");
                continue;
            };
            let n = (o + t * d).normalize();
            // Skip the silhouette, where a pixel centre may legitimately round either way.
            if n.dot(-d.normalize()) < 0.05 {
                continue;
            }
            let expected = rho as f64 / std::f64::consts::PI * e as f64 * n.dot(l_dir).max(0.0);
            assert!(
                (got - expected).abs() < 2e-4,
                "pixel {x},{y}: got {got}, expected {expected}"
            );
            checked += 1;
            if expected > 0.01 {
                lit += 1;
            }
        }
    }
    assert!(checked > 1500 && lit > 500, "checked {checked}, lit {lit}");
}

/// A diffuse sphere on a floor, lit by a point light, at a given scale.
fn acne_scene(scale: f32) -> (Scene, Camera, DVec3, f64, DVec3) {
    let mut scene = Scene::new();
    let m = scene.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.8)),
        },
    );
    let centre = Vec3::new(0.0, 1.0, 0.0) * scale;
    let light = Vec3::new(3.0, 6.0, 2.0) * scale;
    scene.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), m);
    scene.add_sphere("ball", centre, scale, m);
    scene.add_light(
        "lamp",
        Light::Point {
            position: light,
            intensity: Vec3::splat(40.0 * scale * scale),
        },
    );
    let cam = Camera::new(
        Vec3::new(0.0, 2.5, 7.0) * scale,
        Vec3::new(0.0, 0.7, 0.0) * scale,
        Vec3::Y,
        40.0,
        80,
        60,
    )
    .unwrap();
    (scene, cam, centre.as_dvec3(), scale as f64, light.as_dvec3())
}

/// Counts, over pixels that an f64 computation says are lit (with a margin around the
/// shadow boundary and the terminator), how many the render shows as black.
fn wrongly_shadowed(scale: f32, ray_epsilon: f32) -> (usize, usize) {
    let (scene, cam, c, r, light) = acne_scene(scale);
    let (film, _) = render(&scene, &cam, &settings(ray_epsilon), &|_| {}).unwrap();
    let (mut lit, mut wrong) = (0, 0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
            let t_floor = if d.y < 0.0 { -o.y / d.y } else { f64::INFINITY };
            let t_ball = sphere_t(o, d, c, r).unwrap_or(f64::INFINITY);
            let (p, n) = if t_ball < t_floor {
                let p = o + t_ball * d;
                (p, (p - c) / r)
            } else if t_floor.is_finite() {
                (o + t_floor * d, DVec3::Y)
            } else {
                continue;
            };
            let to_l = light - p;
            let l = to_l.normalize();
            if n.dot(l) < 0.05 || n.dot(-d.normalize()) < 0.05 {
                continue; // terminator or silhouette
            }
            // Lit unless the shadow ray passes through the ball; keep a margin either side.
            let m = p - c;
            let along = m.dot(l);
            let miss_distance = (m - along * l).length();
            let hits_ball = t_ball >= t_floor && along < 0.0 && miss_distance < r;
            if hits_ball || (miss_distance - r).abs() < 0.02 * r {
                continue;
            }
            lit += 1;
            if film.get(x, y).max_element() == 0.0 {
                wrong += 1;
            }
        }
    }
    (lit, wrong)
}

#[test]
fn no_lit_pixel_is_wrongly_shadowed_at_any_scale() {
    for scale in [1e-3f32, 1.0, 1e4] {
        let (lit, wrong) = wrongly_shadowed(scale, TraceSettings::default().ray_epsilon);
        assert!(lit > 1500, "scale {scale}: only {lit} lit pixels checked");
        assert_eq!(
            wrong, 0,
            "scale {scale}: {wrong} of {lit} lit pixels are black (shadow acne)"
        );
    }
}

#[test]
fn epsilon_zero_shows_shadow_acne() {
    let (lit, wrong) = wrongly_shadowed(1.0, 0.0);
    assert!(
        wrong * 10 > lit,
        "with ray epsilon 0 only {wrong} of {lit} lit pixels show acne"
    );
}

/// A mirror floor under a constant sky reflects the sky times its tint, everywhere.
#[test]
fn mirror_floor_reflects_constant_sky() {
    let mut scene = Scene::new();
    scene.sky = glint_core::sky::Sky::Constant(Vec3::new(0.25, 0.5, 1.0));
    let m = scene.add_material("mirror", Material::Mirror { tint: Vec3::splat(0.8) });
    scene.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), m);
    let cam = Camera::new(
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 0.0, -3.0),
        Vec3::Y,
        60.0,
        32,
        32,
    )
    .unwrap();
    let (film, _) = render(&scene, &cam, &settings(1e-4), &|_| {}).unwrap();
    for y in 0..32 {
        for x in 0..32 {
            let px = film.get(x, y);
            let down = cam.ray(x as f32 + 0.5, y as f32 + 0.5).dir.y < 0.0;
            let expected = if down {
                Vec3::new(0.2, 0.4, 0.8)
            } else {
                Vec3::new(0.25, 0.5, 1.0)
            };
            assert!((px - expected).abs().max_element() < 1e-5, "pixel {x},{y}: {px}");
        }
    }
}
