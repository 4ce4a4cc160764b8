//! Triangle meshes and instancing: BVH traversal against brute force, transforms against
//! f64 references, shared memory, and smooth shading without terminator artefacts.

use glam::{Affine3A, DVec3, Quat, Vec3};
use glint_core::camera::Camera;
use glint_core::integrator::{Integrator, TraceSettings};
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::ray::Ray;
use glint_core::render::{render, RenderSettings};
use glint_core::scene::{Accel, Scene};
use glint_core::shape::{Instance, Shape, Sphere};
use glint_core::texture::Texture;
use glint_core::triangle::{intersect_triangle, reference_intersect, ShearedRay};
use proptest::prelude::*;
use std::sync::Arc;

/// A UV sphere: `rings` x `segments` quads split into triangles, with exact vertex normals.
fn uv_sphere(radius: f32, rings: u32, segments: u32) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<Vec3>) {
    let mut p = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            p.push(Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()) * radius);
        }
    }
    let mut t = Vec::new();
    let w = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (r * w + s, r * w + s + 1, (r + 1) * w + s, (r + 1) * w + s + 1);
            t.push([a, c, b]);
            t.push([b, c, d]);
        }
    }
    let n = p.iter().map(|v| v.normalize()).collect();
    (p, t, n)
}

fn tri_strategy() -> impl Strategy<Value = Vec<[[f32; 3]; 3]>> {
    prop::collection::vec(prop::array::uniform3(prop::array::uniform3(-10.0f32..10.0)), 1..120)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// The mesh BVH finds exactly the nearest triangle that testing every triangle finds.
    #[test]
    fn mesh_bvh_matches_brute_force(
        tris in tri_strategy(),
        rays in prop::collection::vec((prop::array::uniform3(-15.0f32..15.0), prop::array::uniform3(-1.0f32..1.0)), 16),
    ) {
        let positions: Vec<Vec3> = tris.iter().flat_map(|t| t.iter().map(|v| Vec3::from(*v))).collect();
        let indices: Vec<[u32; 3]> = (0..tris.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        let (mesh, report) = Mesh::new(positions.clone(), indices.clone(), None, None).unwrap();
        for (o, d) in rays {
            let ray = Ray::new(Vec3::from(o), Vec3::from(d));
            prop_assume!(ray.dir.length() > 1e-3);
            let sheared = ShearedRay::new(&ray);
            let mut brute: Option<(f32, u32)> = None;
            for (i, t) in indices.iter().enumerate() {
                let v = t.map(|k| positions[k as usize]);
                if (v[1] - v[0]).cross(v[2] - v[0]).length_squared() == 0.0 { continue; }
                if let Some(h) = intersect_triangle(&sheared, v[0], v[1], v[2], 0.0, f32::INFINITY) {
                    if brute.is_none_or(|(bt, _)| h.t < bt) { brute = Some((h.t, i as u32)); }
                }
            }
            let got = mesh.intersect_t(&ray, 0.0, f32::INFINITY).map(|h| (h.t, mesh.surface(&h).prim));
            match (got, brute) {
                (None, None) => {}
                (Some((t, p)), Some((bt, bp))) => {
                    prop_assert_eq!(t, bt);
                    if p != bp {
                        // Only an exact tie may pick another triangle.
                        let v = indices[p as usize].map(|k| positions[k as usize]);
                        let h = intersect_triangle(&sheared, v[0], v[1], v[2], 0.0, f32::INFINITY);
                        prop_assert_eq!(h.map(|h| h.t), Some(bt));
                    }
                }
                (g, b) => prop_assert!(false, "bvh {:?} vs brute force {:?} ({} kept)", g, b, report.triangles_kept),
            }
            prop_assert_eq!(mesh.occluded(&ray, 0.0, 1e6, &mut glint_core::bvh::NoCount), brute.is_some_and(|(t, _)| t <= 1e6));
        }
    }

    /// A transformed mesh is hit where the transformed triangles are, by an f64 reference.
    #[test]
    fn instance_matches_transformed_triangles(
        tris in prop::collection::vec(prop::array::uniform3(prop::array::uniform3(-2.0f32..2.0)), 1..40),
        axis in prop::array::uniform3(-1.0f32..1.0),
        angle in -3.0f32..3.0,
        scale in prop::array::uniform3(0.2f32..3.0),
        shift in prop::array::uniform3(-5.0f32..5.0),
        rays in prop::collection::vec((prop::array::uniform3(-12.0f32..12.0), prop::array::uniform3(-1.0f32..1.0)), 16),
    ) {
        let axis = Vec3::from(axis);
        prop_assume!(axis.length() > 0.1);
        let m = Affine3A::from_scale_rotation_translation(Vec3::from(scale), Quat::from_axis_angle(axis.normalize(), angle), Vec3::from(shift));
        let positions: Vec<Vec3> = tris.iter().flat_map(|t| t.iter().map(|v| Vec3::from(*v))).collect();
        let indices: Vec<[u32; 3]> = (0..tris.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        let (mesh, _) = Mesh::new(positions.clone(), indices.clone(), None, None).unwrap();
        let shape = Shape::Instance(Arc::new(Instance::new(Shape::Mesh(Arc::new(mesh)), m).unwrap()));
        let world: Vec<DVec3> = positions.iter().map(|&p| m.transform_point3(p).as_dvec3()).collect();
        for (o, d) in rays {
            let (o, d) = (Vec3::from(o), Vec3::from(d));
            prop_assume!(d.length() > 1e-2);
            let mut reference: Option<f64> = None;
            let mut near_edge = false;
            for t in &indices {
                let v = t.map(|k| world[k as usize]);
                if let Some(tr) = reference_intersect(o.as_dvec3(), d.as_dvec3(), v[0], v[1], v[2]) {
                    if reference.is_none_or(|r| tr < r) { reference = Some(tr); }
                }
                // Rays within rounding of a world-space edge may legitimately go either way.
                for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
                    let e = b - a;
                    let n = e.cross(d.as_dvec3());
                    if n.length() > 0.0 && ((o.as_dvec3() - a).dot(n) / n.length()).abs() < 1e-4 * (1.0 + a.length()) { near_edge = true; }
                }
            }
            let got = shape.intersect(&Ray::new(o, d), 0.0, f32::INFINITY);
            // The cheap record names the same input triangle as the full surface.
            let prim = shape.intersect_t(&Ray::new(o, d), 0.0, f32::INFINITY).map(|h| shape.prim_index(&h));
            prop_assert_eq!(prim, got.map(|h| h.prim));
            match (got, reference) {
                (Some(h), Some(t)) => {
                    if !near_edge {
                        prop_assert!(((h.t as f64) - t).abs() < 1e-3 * t.max(1.0), "t {} vs {}", h.t, t);
                        let p = o.as_dvec3() + t * d.as_dvec3();
                        prop_assert!((h.point.as_dvec3() - p).length() < 1e-3 * (1.0 + p.length()));
                    }
                }
                (None, None) => {}
                (g, r) => prop_assert!(near_edge, "instance {:?} vs reference {:?}", g.map(|h| h.t), r),
            }
        }
    }
}

#[test]
fn scaled_sphere_is_an_ellipsoid() {
    // x^2/4 + y^2 + z^2 = 1: a ray down the x axis hits at x = -2, normal (-1, 0, 0);
    // a ray along y at x = 1 hits at y = -sqrt(1 - 1/4), normal along the gradient.
    let inst = Instance::new(
        Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)),
        Affine3A::from_scale(Vec3::new(2.0, 1.0, 1.0)),
    )
    .unwrap();
    let shape = Shape::Instance(Arc::new(inst));
    let h = shape
        .intersect(&Ray::new(Vec3::new(-5.0, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY)
        .unwrap();
    assert!((h.t - 3.0).abs() < 1e-5);
    assert!((h.normal - -Vec3::X).length() < 1e-5);
    let h = shape
        .intersect(&Ray::new(Vec3::new(1.0, -5.0, 0.0), Vec3::Y), 0.0, f32::INFINITY)
        .unwrap();
    let y = -(0.75f32).sqrt();
    assert!((h.point - Vec3::new(1.0, y, 0.0)).length() < 1e-5, "{}", h.point);
    let gradient = Vec3::new(1.0 / 4.0, y, 0.0).normalize(); // (2x/a^2, 2y, 2z)
    assert!((h.normal - gradient).length() < 1e-5, "{} vs {}", h.normal, gradient);
    let (lo, hi) = shape.bounds().unwrap();
    assert!((lo - Vec3::new(-2.0, -1.0, -1.0)).length() < 1e-5 && (hi - Vec3::new(2.0, 1.0, 1.0)).length() < 1e-5);
    assert!(Instance::new(
        Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)),
        Affine3A::from_scale(Vec3::new(0.0, 1.0, 1.0))
    )
    .is_none());
}

#[test]
fn instances_share_one_mesh_and_report_their_own_object() {
    let (p, t, n) = uv_sphere(1.0, 16, 32);
    let (mesh, _) = Mesh::new(p, t, Some(n), None).unwrap();
    let mesh = Arc::new(mesh);
    let mut scene = Scene::new();
    let m = scene.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::ONE),
        },
    );
    let mut ids = Vec::new();
    for i in 0..50 {
        let place = Affine3A::from_translation(Vec3::new(3.0 * i as f32, 0.0, 0.0));
        let inst = Instance::new(Shape::Mesh(mesh.clone()), place).unwrap();
        ids.push(scene.add_object(format!("ball {i}"), Shape::Instance(Arc::new(inst)), m));
    }
    assert_eq!(
        Arc::strong_count(&mesh),
        51,
        "every instance points at the same triangles"
    );
    scene.build_accel(Accel::Bvh);
    for (i, id) in ids.iter().enumerate() {
        let ray = Ray::new(Vec3::new(3.0 * i as f32, 0.0, 10.0), -Vec3::Z);
        let hit = scene.intersect(&ray, 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.object, *id);
        assert!((hit.surface.t - 9.0).abs() < 0.01, "{}", hit.surface.t);
    }
}

/// A smooth-shaded mesh sphere under a directional light looks like the analytic sphere:
/// no black bands where the coarse facets turn away from the light (the terminator).
#[test]
fn smooth_mesh_sphere_matches_analytic_sphere() {
    let scene_with = |shape: Shape| {
        let mut s = Scene::new();
        let m = s.add_material(
            "grey",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::splat(0.8)),
            },
        );
        s.add_object("ball", shape, m);
        s.add_light(
            "sun",
            Light::Directional {
                direction: Vec3::new(-1.0, -0.3, -0.4).normalize(),
                irradiance: Vec3::splat(3.0),
            },
        );
        s.build_accel(Accel::Bvh);
        s
    };
    let (p, t, n) = uv_sphere(1.0, 24, 48);
    let (mesh, _) = Mesh::new(p, t, Some(n), None).unwrap();
    let mesh_scene = scene_with(Shape::Mesh(Arc::new(mesh)));
    let exact_scene = scene_with(Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)));
    let cam = Camera::new(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 35.0, 64, 64).unwrap();
    let settings = RenderSettings {
        spp: 1,
        seed: 0,
        threads: 0,
        integrator: Integrator::Whitted,
        trace: TraceSettings::default(),
        ..RenderSettings::default()
    };
    let (a, _) = render(&mesh_scene, &cam, &settings, &|_| {}).unwrap();
    let (b, _) = render(&exact_scene, &cam, &settings, &|_| {}).unwrap();
    let (mut compared, mut black, mut err) = (0, 0, 0.0f64);
    for y in 0..64 {
        for x in 0..64 {
            let (pa, pb) = (a.get(x, y).x, b.get(x, y).x);
            // Pixels the exact sphere lights clearly, away from the silhouette (the facets'
            // outline differs from the circle's there).
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let Some(h) = exact_scene.intersect(&ray, 0.0, f32::INFINITY) else {
                continue;
            };
            if h.surface.normal.dot(-ray.dir) < 0.3 || pb < 0.05 {
                continue;
            }
            compared += 1;
            if pa == 0.0 {
                black += 1;
            }
            err += (pa - pb).abs() as f64;
        }
    }
    assert!(compared > 1000);
    assert!(
        black == 0,
        "{black} of {compared} lit pixels are black on the mesh sphere"
    );
    let mean = err / compared as f64;
    assert!(mean < 0.01, "mean difference {mean}");
}
