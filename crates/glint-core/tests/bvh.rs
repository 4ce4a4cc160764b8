//! The BVH against the naive loop: random scenes and rays (proptest), degenerate scenes,
//! invalidation, whole renders, and a count-based (not timed) scaling check.

use glam::Vec3;
use glint_core::bvh::{Accel, MAX_LEAF_PRIMS};
use glint_core::camera::Camera;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::ray::Ray;
use glint_core::render::{render, RenderSettings};
use glint_core::sampling::Rng;
use glint_core::scene::{Scene, TraversalStats};
use glint_core::shape::{Plane, Quad, Shape, Sphere};
use glint_core::texture::Texture;
use proptest::prelude::*;

fn white(s: &mut Scene) -> u32 {
    s.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.7)),
        },
    )
}

/// The same scene twice: without and with the BVH.
fn pair(scene: Scene) -> (Scene, Scene) {
    let mut bvh = scene.clone();
    bvh.build_accel(Accel::Bvh);
    assert_eq!(bvh.accel(), Accel::Bvh);
    assert_eq!(scene.accel(), Accel::None);
    (scene, bvh)
}

/// The closest hit and the occlusion answer must agree. The closest hit must be the same
/// object at the same t bit for bit (ties go to the highest id on both paths); occlusion
/// must agree on blocked or not, and a reported blocker must really block.
fn check_ray(naive: &Scene, bvh: &Scene, ray: &Ray, t_min: f32, t_max: f32, ignore: Option<u32>) -> Result<(), String> {
    let a = naive.intersect(ray, t_min, t_max);
    let b = bvh.intersect(ray, t_min, t_max);
    let key = |h: Option<glint_core::scene::Hit>| h.map(|h| (h.object, h.surface.t.to_bits()));
    if key(a) != key(b) {
        return Err(format!(
            "closest hit differs for {ray:?} in [{t_min}, {t_max}]: naive {:?}, bvh {:?}",
            a.map(|h| (h.object, h.surface.t)),
            b.map(|h| (h.object, h.surface.t))
        ));
    }
    // The lean queries find the same hit: the cast (object, primitive, t) and the shading
    // hit (uv left out where unread), on both paths.
    for (scene, full) in [(naive, a), (bvh, b)] {
        let cast = scene.cast(ray, t_min, t_max);
        let shading = scene.intersect_shading(ray, t_min, t_max);
        let from_full = full.map(|h| (h.object, h.surface.prim, h.surface.t.to_bits()));
        if cast.map(|c| (c.object, c.prim, c.t.to_bits())) != from_full
            || shading.map(|h| (h.object, h.surface.prim, h.surface.t.to_bits())) != from_full
        {
            return Err(format!(
                "cast {cast:?} or shading hit {shading:?} differ from {full:?} for {ray:?}"
            ));
        }
    }
    let a = naive.occluded(ray, t_min, t_max, ignore);
    let b = bvh.occluded(ray, t_min, t_max, ignore);
    if a.is_some() != b.is_some() {
        return Err(format!(
            "occluded differs for {ray:?} in [{t_min}, {t_max}] ignoring {ignore:?}: naive {a:?}, bvh {b:?}"
        ));
    }
    if let Some(id) = b {
        let blocks = naive.objects[id as usize].shape.intersect(ray, t_min, t_max).is_some();
        if Some(id) == ignore || !blocks {
            return Err(format!("bvh reports {id} as a blocker of {ray:?}, ignoring {ignore:?}"));
        }
    }
    Ok(())
}

#[derive(Clone, Debug)]
enum ShapeSpec {
    Sphere([f32; 3], f32),
    Quad([f32; 3], [f32; 3], [f32; 3]),
    /// Axis-aligned quad with integer corner and edges (shares planes with grid rays).
    GridQuad([i32; 3], usize, i32, i32),
}

fn shape_spec() -> impl Strategy<Value = ShapeSpec> {
    prop_oneof![
        (prop::array::uniform3(-20.0f32..20.0), 0.05f32..3.0).prop_map(|(c, r)| ShapeSpec::Sphere(c, r)),
        // Integer centres and radii: boxes with faces on the grid, touching spheres (ties).
        (prop::array::uniform3(-5i32..5), 0usize..3)
            .prop_map(|(c, r)| ShapeSpec::Sphere(c.map(|x| x as f32), [0.5, 1.0, 2.0][r])),
        (
            prop::array::uniform3(-20.0f32..20.0),
            prop::array::uniform3(-4.0f32..4.0),
            prop::array::uniform3(-4.0f32..4.0)
        )
            .prop_map(|(c, u, v)| ShapeSpec::Quad(c, u, v)),
        (prop::array::uniform3(-5i32..5), 0usize..3, 1i32..4, -3i32..4)
            .prop_map(|(c, axis, a, b)| ShapeSpec::GridQuad(c, axis, a, b)),
    ]
}

fn to_shape(s: &ShapeSpec) -> Option<Shape> {
    match *s {
        ShapeSpec::Sphere(c, r) => Some(Shape::Sphere(Sphere::new(Vec3::from(c), r))),
        ShapeSpec::Quad(c, u, v) => Quad::new(Vec3::from(c), Vec3::from(u), Vec3::from(v)).map(Shape::Quad),
        ShapeSpec::GridQuad(c, axis, a, b) => {
            let mut u = Vec3::ZERO;
            let mut v = Vec3::ZERO;
            u[(axis + 1) % 3] = a as f32;
            v[(axis + 2) % 3] = b as f32;
            Quad::new(Vec3::from(c.map(|x| x as f32)), u, v).map(Shape::Quad)
        }
    }
}

#[derive(Clone, Debug)]
struct RaySpec {
    origin: u8,
    o: [f32; 3],
    grid_o: [i32; 3],
    target: usize,
    dir: u8,
    d: [f32; 3],
    axis: usize,
    signs: [bool; 3],
    t_min: u8,
    t_max: Option<f32>,
    ignore: Option<usize>,
}

fn ray_spec() -> impl Strategy<Value = RaySpec> {
    (
        (
            0u8..3,
            prop::array::uniform3(-25.0f32..25.0),
            prop::array::uniform3(-6i32..6),
            any::<usize>(),
        ),
        (
            0u8..3,
            prop::array::uniform3(-3.0f32..3.0),
            0usize..3,
            prop::array::uniform3(any::<bool>()),
        ),
        (0u8..3, prop::option::of(0.0f32..40.0), prop::option::of(any::<usize>())),
    )
        .prop_map(
            |((origin, o, grid_o, target), (dir, d, axis, signs), (t_min, t_max, ignore))| RaySpec {
                origin,
                o,
                grid_o,
                target,
                dir,
                d,
                axis,
                signs,
                t_min,
                t_max,
                ignore,
            },
        )
}

fn make_ray(spec: &RaySpec, shapes: &[Shape]) -> Option<(Ray, f32, f32, Option<u32>)> {
    let origin = match spec.origin {
        0 => Vec3::from(spec.o),
        1 => Vec3::from(spec.grid_o.map(|x| x as f32)),
        // Inside (or on) an object.
        _ => match &shapes[spec.target % shapes.len()] {
            Shape::Sphere(s) => s.center + Vec3::from(spec.o) / 25.0 * (0.5 * s.radius),
            Shape::Quad(q) => q.corner + 0.5 * (q.u + q.v),
            Shape::Plane(p) => p.point,
            other => other.bounds().map(|(lo, hi)| 0.5 * (lo + hi)).unwrap_or(Vec3::ZERO),
        },
    };
    let sign = |b: bool| if b { -1.0f32 } else { 1.0 };
    let dir = match spec.dir {
        0 => Vec3::from(spec.d),
        // Axis-parallel, the zero components with either sign of zero.
        _ => {
            let mut d = Vec3::from(spec.signs.map(|b| 0.0 * sign(b)));
            d[spec.axis] = sign(spec.signs[spec.axis]) * (0.5 + spec.d[0].abs());
            d
        }
    };
    if dir.length() < 1e-3 {
        return None;
    }
    let t_min = match spec.t_min {
        0 => 0.0,
        1 => f32::MIN_POSITIVE,
        _ => spec.d[1].abs(),
    };
    let t_max = spec.t_max.map_or(f32::INFINITY, |t| t_min + t);
    let ignore = spec.ignore.map(|i| (i % shapes.len()) as u32);
    Some((Ray::new(origin, dir), t_min, t_max, ignore))
}

fn build_scene(specs: &[ShapeSpec], plane: Option<([f32; 3], [f32; 3])>) -> Scene {
    let mut s = Scene::new();
    let m = white(&mut s);
    for (i, spec) in specs.iter().enumerate() {
        if let Some(shape) = to_shape(spec) {
            s.add_object(format!("o{i}"), shape, m);
        }
    }
    if let Some((p, n)) = plane {
        if let Some(plane) = Plane::new(Vec3::from(p), Vec3::from(n)) {
            s.add_object("plane", Shape::Plane(plane), m);
        }
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn bvh_agrees_with_naive_loop(
        specs in prop::collection::vec(shape_spec(), 1..300),
        plane in prop::option::weighted(0.3, (prop::array::uniform3(-10.0f32..10.0), prop::array::uniform3(-1.0f32..1.0))),
        rays in prop::collection::vec(ray_spec(), 64),
    ) {
        let scene = build_scene(&specs, plane);
        prop_assume!(!scene.objects.is_empty());
        let shapes: Vec<Shape> = scene.objects.iter().map(|o| o.shape.clone()).collect();
        let (naive, bvh) = pair(scene);
        for spec in &rays {
            if let Some((ray, t_min, t_max, ignore)) = make_ray(spec, &shapes) {
                if let Err(e) = check_ray(&naive, &bvh, &ray, t_min, t_max, ignore) {
                    prop_assert!(false, "{}", e);
                }
            }
        }
    }
}

/// Rays from a few origins towards the objects and in random and axis directions.
fn check_many(naive: &Scene, bvh: &Scene, seed: u64, scale: f32) {
    let mut rng = Rng::new(seed, 7);
    let mut r3 = || Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - Vec3::ONE;
    let targets: Vec<Vec3> = naive
        .objects
        .iter()
        .filter_map(|o| o.shape.bounds())
        .map(|(lo, hi)| lo * 0.5 + hi * 0.5)
        .collect();
    for i in 0..2000 {
        let o = r3() * scale;
        let d = if !targets.is_empty() && i % 2 == 0 {
            targets[i % targets.len()] - o
        } else if i % 3 == 0 {
            let mut d = Vec3::ZERO;
            d[i % 3] = if i % 4 == 0 { 1.0 } else { -1.0 };
            d
        } else {
            r3()
        };
        // Unit directions: the shapes' own quadratics overflow for |D| ~ 1e19.
        let Some(d) = d.try_normalize() else {
            continue;
        };
        let ray = Ray::new(o, d);
        for (t_min, t_max) in [(0.0, f32::INFINITY), (0.0, 0.5), (1e-3, 1.0)] {
            check_ray(naive, bvh, &ray, t_min, t_max, None).unwrap();
        }
    }
}

#[test]
fn scene_stays_shareable_and_accel_names_round_trip() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Scene>();
    for name in Accel::NAMES {
        assert_eq!(Accel::from_name(name).unwrap().name(), name);
    }
    assert_eq!(Accel::from_name("BVH"), Some(Accel::Bvh));
    assert_eq!(Accel::from_name("kd-tree"), None);
    assert_eq!(Accel::default(), Accel::Bvh);
}

#[test]
fn empty_scene_and_one_object() {
    let (naive, bvh) = pair(Scene::new());
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert!(bvh.intersect(&ray, 0.0, f32::INFINITY).is_none());
    assert!(bvh.occluded(&ray, 0.0, f32::INFINITY, None).is_none());
    let stats = bvh.accel_stats().unwrap();
    assert_eq!((stats.primitives, stats.nodes, stats.unbounded), (0, 0, 0));
    check_many(&naive, &bvh, 1, 5.0);

    let mut s = Scene::new();
    let m = white(&mut s);
    s.add_sphere("one", Vec3::new(3.0, 0.0, 0.0), 1.0, m);
    let (naive, bvh) = pair(s);
    let hit = bvh.intersect(&ray, 0.0, f32::INFINITY).unwrap();
    assert_eq!((hit.object, hit.surface.t), (0, 2.0));
    assert_eq!(bvh.occluded(&ray, 0.0, 10.0, None), Some(0));
    assert_eq!(bvh.occluded(&ray, 0.0, 10.0, Some(0)), None);
    assert_eq!(bvh.accel_stats().unwrap().nodes, 1);
    check_many(&naive, &bvh, 2, 5.0);

    // Only a plane: nothing in the tree, the plane is still hit.
    let mut s = Scene::new();
    let m = white(&mut s);
    s.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), m);
    let (naive, bvh) = pair(s);
    let down = Ray::new(Vec3::Y, -Vec3::Y);
    assert_eq!(bvh.intersect(&down, 0.0, f32::INFINITY).unwrap().surface.t, 1.0);
    let stats = bvh.accel_stats().unwrap();
    assert_eq!((stats.primitives, stats.unbounded), (0, 1));
    check_many(&naive, &bvh, 3, 5.0);
}

#[test]
fn spheres_at_one_centre() {
    let mut s = Scene::new();
    let m = white(&mut s);
    for i in 0..200 {
        s.add_sphere(format!("s{i}"), Vec3::new(1.0, 2.0, 3.0), 0.1 + 0.01 * i as f32, m);
    }
    // And a few identical ones: exact ties everywhere.
    for i in 0..5 {
        s.add_sphere(format!("same{i}"), Vec3::new(-4.0, 0.0, 0.0), 1.0, m);
    }
    let (naive, bvh) = pair(s);
    let hit = bvh
        .intersect(&Ray::new(Vec3::new(-10.0, 0.0, 0.0), Vec3::X), 0.0, f32::INFINITY)
        .unwrap();
    assert_eq!(hit.object, 204, "ties go to the highest id, as in the naive loop");
    let inside = bvh
        .intersect(&Ray::new(Vec3::new(1.0, 2.0, 3.0), Vec3::Y), 0.0, f32::INFINITY)
        .unwrap();
    assert_eq!(inside.object, 0);
    assert!((inside.surface.t - 0.1).abs() < 1e-6);
    check_many(&naive, &bvh, 4, 8.0);
}

#[test]
fn huge_coordinates() {
    let mut s = Scene::new();
    let m = white(&mut s);
    let mut rng = Rng::new(5, 5);
    // Spheres 1e17 to 5e17 across, up to 3e18 away, inside a sphere of radius 1.5e19: the
    // root's area (~1e39) overflows f32, not the f64 SAH. (Much larger spheres could not
    // be hit at all: their own quadratic overflows.)
    for i in 0..300 {
        let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 6e18 - Vec3::splat(3e18);
        s.add_sphere(format!("big{i}"), c, 1e17 + rng.next_f32() * 4e17, m);
    }
    s.add_sphere("giant", Vec3::ZERO, 1.5e19, m);
    // Bounds that overflow to infinity: kept out of the tree, still tested.
    s.add_sphere("overflow", Vec3::new(3e38, 0.0, 0.0), 1e38, m);
    // Ordinary objects next to them.
    for i in 0..50 {
        s.add_sphere(format!("small{i}"), Vec3::new(i as f32, 0.0, 0.0), 0.25, m);
    }
    let (naive, bvh) = pair(s);
    let stats = bvh.accel_stats().unwrap();
    assert_eq!(stats.unbounded, 1, "{stats:?}");
    assert!(stats.sah_cost.is_finite() && stats.leaves > 30, "{stats:?}");
    let hit = bvh
        .intersect(&Ray::new(Vec3::new(10.0, 5.0, 0.0), -Vec3::Y), 0.0, f32::INFINITY)
        .unwrap();
    assert_eq!(bvh.objects[hit.object as usize].name, "small10");
    let from_inside = bvh.intersect(&Ray::new(Vec3::ZERO, Vec3::Z), 0.0, f32::INFINITY);
    assert!(from_inside.is_some());
    check_many(&naive, &bvh, 6, 3e18);
    check_many(&naive, &bvh, 7, 60.0);
}

#[test]
fn adding_objects_or_lights_invalidates() {
    let mut s = Scene::new();
    let m = white(&mut s);
    s.add_sphere("far", Vec3::new(10.0, 0.0, 0.0), 1.0, m);
    s.build_accel(Accel::Bvh);
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert_eq!(s.intersect(&ray, 0.0, f32::INFINITY).unwrap().object, 0);
    let near = s.add_sphere("near", Vec3::new(3.0, 0.0, 0.0), 1.0, m);
    assert_eq!(s.accel(), Accel::None);
    assert!(s.accel_stats().is_none());
    assert_eq!(s.intersect(&ray, 0.0, f32::INFINITY).unwrap().object, near);
    assert_eq!(s.occluded(&ray, 0.0, 5.0, None), Some(near));

    s.build_accel(Accel::Bvh);
    assert_eq!(s.accel_stats().unwrap().primitives, 2);
    let lamp = s.add_light(
        "lamp",
        Light::Sphere {
            sphere: Sphere::new(Vec3::new(1.5, 0.0, 0.0), 0.25),
            radiance: Vec3::ONE,
        },
    );
    assert_eq!(s.accel(), Accel::None);
    let lamp_object = s.lights[lamp as usize].object.unwrap();
    assert_eq!(s.intersect(&ray, 0.0, f32::INFINITY).unwrap().object, lamp_object);
    s.build_accel(Accel::Bvh);
    assert_eq!(s.intersect(&ray, 0.0, f32::INFINITY).unwrap().object, lamp_object);
    assert_eq!(s.occluded(&ray, 0.0, 5.0, Some(lamp_object)), Some(near));
    assert_eq!(s.occluded(&ray, 0.0, 1.0, Some(lamp_object)), None);

    // Objects pushed through the public field: the stale tree is not used.
    let mut extra = s.objects[0].clone();
    extra.shape = Shape::Sphere(Sphere::new(Vec3::new(0.5, 0.0, 0.0), 0.1));
    s.objects.push(extra);
    assert_eq!(s.accel(), Accel::None);
    assert_eq!(s.intersect(&ray, 0.0, f32::INFINITY).unwrap().object, 3);

    // Accel::None drops it on purpose; scenes compare equal whatever their accel.
    s.build_accel(Accel::Bvh);
    let with = s.clone();
    s.build_accel(Accel::None);
    assert_eq!(s.accel(), Accel::None);
    assert_eq!(s, with);
    assert!(format!("{with:?}").contains("Bvh("));
}

fn random_spheres(n: usize, seed: u64) -> Scene {
    let mut s = Scene::new();
    let m = white(&mut s);
    let mut rng = Rng::new(seed, 3);
    // The same fraction of the unit cube filled whatever n.
    let radius = 0.05 * (1000.0 / n as f32).cbrt();
    for i in 0..n {
        let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - Vec3::ONE;
        s.add_sphere(format!("s{i}"), c, radius * (0.5 + rng.next_f32()), m);
    }
    s
}

/// Mean (nodes entered + primitives tested) per ray for closest-hit and shadow queries.
fn cost_per_ray(scene: &Scene, rays: usize) -> (f64, f64) {
    let mut rng = Rng::new(99, 1);
    let mut closest = TraversalStats::default();
    let mut shadow = TraversalStats::default();
    for _ in 0..rays {
        let from = glint_core::sampling::sample_sphere(rng.next_2d()) * 3.0;
        let to = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0 - Vec3::ONE;
        let ray = Ray::new(from, to - from);
        scene.intersect_counted(&ray, 0.0, f32::INFINITY, &mut closest);
        scene.occluded_counted(&ray, 0.0, 1.0, None, &mut shadow);
    }
    (closest.cost_per_ray(), shadow.cost_per_ray())
}

#[test]
fn cost_per_ray_grows_far_less_than_linearly() {
    let mut small = random_spheres(1_000, 1);
    let mut large = random_spheres(100_000, 2);
    small.build_accel(Accel::Bvh);
    large.build_accel(Accel::Bvh);
    let (c1, s1) = cost_per_ray(&small, 2000);
    let (c2, s2) = cost_per_ray(&large, 2000);
    println!("closest: {c1:.1} -> {c2:.1} per ray; shadow: {s1:.1} -> {s2:.1} per ray");
    println!(
        "stats 1k: {:?}\nstats 100k: {:?}",
        small.accel_stats(),
        large.accel_stats()
    );
    assert!(c2 < 5.0 * c1, "closest-hit cost {c1} -> {c2} for 100x the objects");
    assert!(s2 < 5.0 * s1, "shadow-ray cost {s1} -> {s2} for 100x the objects");
    assert!(c2 < 1000.0, "and far below the naive loop's 100000: {c2}");
    // The naive loop, counted the same way, is linear.
    small.build_accel(Accel::None);
    let (naive, _) = cost_per_ray(&small, 100);
    assert_eq!(naive, 1000.0);
    // Sanity of the tree itself.
    let st = large.accel_stats().unwrap();
    assert!(st.max_leaf_size <= 4 * MAX_LEAF_PRIMS && st.max_depth < 50, "{st:?}");
}

#[test]
fn renders_are_identical_with_and_without_bvh() {
    let mut s = Scene::new();
    let m = white(&mut s);
    let mirror = s.add_material("mirror", Material::Mirror { tint: Vec3::splat(0.8) });
    let glass = s.add_material(
        "glass",
        Material::Glass {
            ior: 1.5,
            tint: Vec3::ONE,
        },
    );
    s.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), m);
    let mut rng = Rng::new(3, 3);
    for i in 0..150 {
        let c = Vec3::new(
            rng.next_f32() * 8.0 - 4.0,
            rng.next_f32() * 2.0,
            rng.next_f32() * 8.0 - 6.0,
        );
        let mat = [m, mirror, glass][i % 3];
        s.add_sphere(format!("s{i}"), c, 0.1 + 0.3 * rng.next_f32(), mat);
    }
    s.add_object(
        "wall",
        Shape::Quad(Quad::new(Vec3::new(-4.0, 0.0, -6.0), Vec3::X * 8.0, Vec3::Y * 4.0).unwrap()),
        m,
    );
    s.add_light(
        "bulb",
        Light::Sphere {
            sphere: Sphere::new(Vec3::new(1.0, 4.0, 0.0), 0.5),
            radiance: Vec3::splat(8.0),
        },
    );
    s.add_light(
        "panel",
        Light::Quad {
            quad: Quad::new(Vec3::new(-2.0, 3.5, -2.0), Vec3::Z, Vec3::X).unwrap(),
            radiance: Vec3::splat(5.0),
        },
    );
    s.add_light(
        "point",
        Light::Point {
            position: Vec3::new(-3.0, 3.0, 2.0),
            intensity: Vec3::splat(4.0),
        },
    );
    s.sky = glint_core::sky::Sky::Constant(Vec3::new(0.2, 0.3, 0.5));
    let cam = Camera::new(
        Vec3::new(0.0, 2.0, 5.0),
        Vec3::new(0.0, 0.8, -1.0),
        Vec3::Y,
        50.0,
        48,
        32,
    )
    .unwrap();
    let settings = RenderSettings {
        spp: 2,
        seed: 1,
        threads: 2,
        ..RenderSettings::default()
    };
    let (naive, bvh) = pair(s);
    let (a, sa) = render(&naive, &cam, &settings, &|_| {}).unwrap();
    let (b, sb) = render(&bvh, &cam, &settings, &|_| {}).unwrap();
    assert_eq!(sa, sb);
    assert!(a.pixels == b.pixels, "the BVH must not change a single pixel");
}

/// Release-mode build throughput: `cargo test --release -p glint-core --test bvh -- --ignored --nocapture`.
#[test]
#[ignore]
fn build_time_for_a_million_spheres() {
    let scene = random_spheres(1_000_000, 8);
    for _ in 0..3 {
        let mut s = scene.clone();
        let t = std::time::Instant::now();
        s.build_accel(Accel::Bvh);
        let secs = t.elapsed().as_secs_f64();
        println!(
            "1M spheres: {secs:.3} s, {:.2} M primitives/s, {:?}",
            1.0 / secs,
            s.accel_stats().unwrap()
        );
    }
    let mut s = scene;
    s.build_accel(Accel::Bvh);
    let (c, sh) = cost_per_ray(&s, 2000);
    println!("1M: closest {c:.1}, shadow {sh:.1} per ray");
}
