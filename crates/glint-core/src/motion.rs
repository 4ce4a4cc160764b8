//! Motion blur: a scene over a shutter interval. A loader evaluates its animated scene at
//! a few key times across the shutter; [`combine`] compares the keys object by object and
//! light by light, keeps what does not move exactly as it is (its tree, its data), and turns
//! what moves into [`Moving`] shapes and keyed lights. The camera may move too. Every camera
//! ray then draws its time uniformly over the shutter from its own sampler dimension
//! ([`SceneMotion::time`]), and every query of its path sees the scene at that time.
//!
//! Within a segment between two keys, transforms are interpolated decomposed (slerp for
//! rotations), vertices and light parameters linearly. More keys follow a curved motion
//! more closely; the loader chooses how many.

use crate::camera::Camera;
use crate::geometry::motion::{interpolate, KeyTimes, Moving, Xform};
use crate::geometry::shape::{Shape, Sphere};
use crate::light::Light;
use crate::scene::{LightId, Scene};
use glam::{Affine3A, Vec3};
use std::sync::Arc;

/// The moving parts of a scene over its shutter interval (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneMotion {
    /// When the shutter opens and closes, in seconds of scene time.
    pub open: f32,
    pub close: f32,
    times: KeyTimes,
    /// The camera at each key; empty when it does not move.
    cameras: Vec<Camera>,
    /// Each light's motion; `None` for a light that does not move.
    lights: Vec<Option<LightMotion>>,
    /// How many objects move.
    pub moving_objects: usize,
}

impl SceneMotion {
    /// The time of a camera ray from a uniform number `u` in [0, 1).
    #[inline]
    pub fn time(&self, u: f32) -> f32 {
        self.open + (self.close - self.open) * u
    }

    pub fn key_times(&self) -> &[f32] {
        self.times.times()
    }

    pub fn camera_moves(&self) -> bool {
        !self.cameras.is_empty()
    }

    pub fn moving_lights(&self) -> usize {
        self.lights.iter().filter(|l| l.is_some()).count()
    }

    /// The camera at time `t`, at the image size of `base` (the camera the render was given,
    /// whose size the user may have overridden); `base` itself when the camera is still.
    #[inline]
    pub fn camera_at(&self, t: f32, base: &Camera) -> Camera {
        if self.cameras.is_empty() {
            return *base;
        }
        let (s, f) = self.times.locate(t);
        let (a, b) = (&self.cameras[s], &self.cameras[s + 1]);
        let lerp = |x: f32, y: f32| x + (y - x) * f;
        Camera::new(
            a.eye.lerp(b.eye, f),
            a.look_at.lerp(b.look_at, f),
            a.up.lerp(b.up, f),
            lerp(a.vfov_degrees, b.vfov_degrees),
            base.width,
            base.height,
        )
        .and_then(|c| {
            c.with_lens(
                lerp(a.aperture_radius, b.aperture_radius),
                lerp(a.focus_distance, b.focus_distance),
            )
        })
        // A key pair that passes through a degenerate camera (eye on the look-at point)
        // takes the nearer key there.
        .or_else(|_| (if f < 0.5 { a } else { b }).with_size(base.width, base.height))
        .unwrap_or(*base)
    }

    /// Light `id` (`light`, as the scene holds it) at time `t`.
    #[inline]
    pub fn light_at<'a>(&self, id: LightId, light: &'a Light, t: f32) -> LightAt<'a> {
        let Some(Some(motion)) = self.lights.get(id as usize) else {
            return LightAt::Still(light);
        };
        let (s, f) = self.times.locate(t);
        match motion {
            LightMotion::Keys(keys) => LightAt::Moved(lerp_light(&keys[s], &keys[s + 1], f)),
            LightMotion::Carried { keys, first_inverse } => {
                let from_first = interpolate(&keys[s], &keys[s + 1], f) * *first_inverse;
                let scale = from_first.matrix3.x_axis.length();
                LightAt::Carried {
                    light,
                    from_world: from_first.inverse(),
                    to_world: from_first,
                    scale,
                }
            }
        }
    }
}

/// How a light moves.
#[derive(Clone, Debug, PartialEq)]
enum LightMotion {
    /// Its parameters at each key, interpolated (lights of their own: point, spot,
    /// directional, and sphere and quad lights animated by their fields).
    Keys(Vec<Light>),
    /// Carried by the rigid motion of its object (an emitting shape that moves): the light
    /// as it is at the first key, moved by the object's transform at the time after the
    /// first key's inverse. The object's motion is a similarity (rotation, translation,
    /// uniform scale), which keeps solid angles: sampling the first key's light from the
    /// point carried back is sampling the moved light.
    Carried { keys: Vec<Xform>, first_inverse: Affine3A },
}

/// A light at one instant: what the integrators sample and evaluate.
#[derive(Clone, Debug)]
pub enum LightAt<'a> {
    /// It does not move.
    Still(&'a Light),
    /// Its interpolated parameters.
    Moved(Light),
    /// The first key's light moved by a similarity transform (see [`LightMotion`]).
    Carried {
        light: &'a Light,
        to_world: Affine3A,
        from_world: Affine3A,
        scale: f32,
    },
}

impl LightAt<'_> {
    /// The light itself where it is not carried.
    fn plain(&self) -> Option<&Light> {
        match self {
            LightAt::Still(l) => Some(l),
            LightAt::Moved(l) => Some(l),
            LightAt::Carried { .. } => None,
        }
    }

    /// As [`Light::sample`].
    #[inline]
    pub fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<crate::light::LightSample> {
        if let Some(l) = self.plain() {
            return l.sample(p, u);
        }
        let LightAt::Carried {
            light,
            to_world,
            from_world,
            scale,
        } = self
        else {
            return None;
        };
        let s = light.sample(from_world.transform_point3(p), u)?;
        Some(crate::light::LightSample {
            wi: to_world.transform_vector3(s.wi).normalize(),
            distance: s.distance * scale,
            ..s
        })
    }

    /// As [`Light::pdf`].
    #[inline]
    pub fn pdf(&self, p: Vec3, q: Vec3, n: Vec3) -> f32 {
        match self {
            LightAt::Carried { light, from_world, .. } => light.pdf(
                from_world.transform_point3(p),
                from_world.transform_point3(q),
                from_world.transform_vector3(n).normalize(),
            ),
            other => other.plain().map_or(0.0, |l| l.pdf(p, q, n)),
        }
    }

    /// As [`Light::emitted`].
    #[inline]
    pub fn emitted(&self, n: Vec3, w: Vec3, uv: glam::Vec2) -> Vec3 {
        match self {
            LightAt::Carried { light, from_world, .. } => light.emitted(
                from_world.transform_vector3(n).normalize(),
                from_world.transform_vector3(w).normalize(),
                uv,
            ),
            other => other.plain().map_or(Vec3::ZERO, |l| l.emitted(n, w, uv)),
        }
    }

    /// As [`Light::is_area`].
    pub fn is_area(&self) -> bool {
        match self {
            LightAt::Still(l) | LightAt::Carried { light: l, .. } => l.is_area(),
            LightAt::Moved(l) => l.is_area(),
        }
    }
}

/// A light a fraction `f` of the way from `a` to `b` (the same kind: [`combine`] checks).
fn lerp_light(a: &Light, b: &Light, f: f32) -> Light {
    let v = |x: Vec3, y: Vec3| x.lerp(y, f);
    let s = |x: f32, y: f32| x + (y - x) * f;
    let dir = |x: Vec3, y: Vec3| x.lerp(y, f).try_normalize().unwrap_or(x);
    match (a, b) {
        (
            Light::Point { position, intensity },
            Light::Point {
                position: p2,
                intensity: i2,
            },
        ) => Light::Point {
            position: v(*position, *p2),
            intensity: v(*intensity, *i2),
        },
        (
            Light::Spot {
                position,
                direction,
                intensity,
                cos_falloff_start,
                cos_cutoff,
            },
            Light::Spot {
                position: p2,
                direction: d2,
                intensity: i2,
                cos_falloff_start: f2,
                cos_cutoff: c2,
            },
        ) => Light::Spot {
            position: v(*position, *p2),
            direction: dir(*direction, *d2),
            intensity: v(*intensity, *i2),
            cos_falloff_start: s(*cos_falloff_start, *f2),
            cos_cutoff: s(*cos_cutoff, *c2),
        },
        (
            Light::Directional { direction, irradiance },
            Light::Directional {
                direction: d2,
                irradiance: i2,
            },
        ) => Light::Directional {
            direction: dir(*direction, *d2),
            irradiance: v(*irradiance, *i2),
        },
        (
            Light::Sphere { sphere, radiance },
            Light::Sphere {
                sphere: s2,
                radiance: r2,
            },
        ) => Light::Sphere {
            sphere: Sphere::new(v(sphere.center, s2.center), s(sphere.radius, s2.radius)),
            radiance: v(*radiance, *r2),
        },
        (Light::Quad { quad, radiance }, Light::Quad { quad: q2, radiance: r2 }) => {
            match crate::geometry::shape::Quad::new(v(quad.corner, q2.corner), v(quad.u, q2.u), v(quad.v, q2.v)) {
                Some(q) => Light::Quad {
                    quad: q,
                    radiance: v(*radiance, *r2),
                },
                None => a.clone(),
            }
        }
        _ => a.clone(),
    }
}

/// Why keyed scenes do not make one moving scene; the message names the object or light.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionError(pub String);

impl std::fmt::Display for MotionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MotionError {}

/// One key: a time, the scene then and its camera.
pub struct Key<'a> {
    pub time: f32,
    pub scene: &'a Scene,
    pub camera: Camera,
}

/// The scene moving through `keys` (at least two, their times strictly ascending, the first
/// at shutter open and the last at shutter close), its acceleration structure not built.
/// Everything but the moving objects, lights and camera (materials, sky, names) is the
/// first key's.
pub fn combine(keys: &[Key]) -> Result<Scene, MotionError> {
    let shutter = match (keys.first(), keys.last()) {
        (Some(a), Some(b)) => (a.time, b.time),
        _ => (0.0, 0.0),
    };
    combine_over(keys, shutter)
}

/// [`combine`] with the shutter open over `shutter` = (open, close), which need not be the
/// first and last key times (pbrt-v4's transform times and shutter are set apart): a ray
/// time before the first key sees the first key, after the last key the last.
pub fn combine_over(keys: &[Key], shutter: (f32, f32)) -> Result<Scene, MotionError> {
    let times = KeyTimes::new(keys.iter().map(|k| k.time).collect())
        .ok_or_else(|| MotionError("motion blur needs at least two key times, finite and ascending".into()))?;
    let first = keys[0].scene;
    for k in &keys[1..] {
        for (what, a, b) in [
            ("objects", first.objects.len(), k.scene.objects.len()),
            ("lights", first.lights.len(), k.scene.lights.len()),
        ] {
            if a != b {
                return Err(MotionError(format!(
                    "the scene has {a} {what} at time {} but {b} at time {}: motion blur needs the same {what} \
                     while the shutter is open",
                    keys[0].time, k.time
                )));
            }
        }
    }
    let mut scene = first.clone();
    let mut moving_objects = 0;
    for (i, object) in scene.objects.iter_mut().enumerate() {
        let shapes: Vec<&Shape> = keys.iter().map(|k| &k.scene.objects[i].shape).collect();
        if shapes.iter().all(|s| same(s, shapes[0])) {
            continue;
        }
        let moving = moving_shape(&times, &shapes).map_err(|why| {
            MotionError(format!(
                "object '{}' ({}) moves while the shutter is open in a way glint cannot blur: {why}",
                object.name,
                object.shape.kind()
            ))
        })?;
        object.shape = Shape::Moving(Arc::new(moving));
        moving_objects += 1;
    }
    let lights = keyed_lights(keys, &scene)?;
    let cameras: Vec<Camera> = keys.iter().map(|k| k.camera).collect();
    let camera_moves = cameras.iter().any(|c| *c != cameras[0]);
    scene.invalidate_accel();
    scene.motion = Some(Arc::new(SceneMotion {
        open: shutter.0,
        close: shutter.1,
        times,
        cameras: if camera_moves { cameras } else { Vec::new() },
        lights,
        moving_objects,
    }));
    Ok(scene)
}

/// Each light's motion, `None` where it does not move. `scene` holds the combined objects.
fn keyed_lights(keys: &[Key], scene: &Scene) -> Result<Vec<Option<LightMotion>>, MotionError> {
    let first = keys[0].scene;
    let mut out = Vec::with_capacity(first.lights.len());
    for (i, nl) in first.lights.iter().enumerate() {
        let ks: Vec<Light> = keys.iter().map(|k| k.scene.lights[i].light.clone()).collect();
        if ks.iter().all(|l| *l == ks[0]) {
            out.push(None);
            continue;
        }
        let object = nl.object.and_then(|o| scene.objects.get(o as usize));
        let carried = object.and_then(|o| match &o.shape {
            Shape::Moving(m) => m.rigid_transforms(),
            _ => None,
        });
        if let Some(transforms) = carried {
            out.push(Some(carried_light(nl, transforms)?));
            continue;
        }
        let kind = std::mem::discriminant(&ks[0]);
        if matches!(ks[0], Light::Mesh(_)) || ks.iter().any(|l| std::mem::discriminant(l) != kind) {
            return Err(MotionError(format!(
                "light '{}' ({}) moves while the shutter is open in a way glint cannot blur: an emitting mesh must \
                 move rigidly with its object (a deforming emitter, such as a skinned one, is not supported)",
                nl.name,
                ks[0].kind()
            )));
        }
        out.push(Some(LightMotion::Keys(ks)));
    }
    Ok(out)
}

/// The light of an object moving by `transforms` (one per key), carried with it.
fn carried_light(nl: &crate::scene::NamedLight, transforms: Vec<Affine3A>) -> Result<LightMotion, MotionError> {
    let similar = |m: &Affine3A| {
        let (x, y, z) = (m.matrix3.x_axis, m.matrix3.y_axis, m.matrix3.z_axis);
        let s = x.length();
        let tol = 1e-4 * s;
        (y.length() - s).abs() <= tol
            && (z.length() - s).abs() <= tol
            && x.dot(y).abs() <= tol * s
            && x.dot(z).abs() <= tol * s
            && y.dot(z).abs() <= tol * s
    };
    if !transforms.iter().all(similar) {
        return Err(MotionError(format!(
            "light '{}' ({}) moves with a transform that stretches it (a scale that differs by axis): glint blurs an \
             emitting shape that moves by rotation, translation and uniform scale",
            nl.name,
            nl.light.kind()
        )));
    }
    Ok(LightMotion::Carried {
        first_inverse: transforms[0].inverse(),
        keys: transforms.into_iter().map(Xform::new).collect(),
    })
}

/// Whether two shapes are the same geometry in the same place.
fn same(a: &Shape, b: &Shape) -> bool {
    match (a, b) {
        (Shape::Mesh(x), Shape::Mesh(y)) => Arc::ptr_eq(x, y) || x.same_geometry(y),
        (Shape::Instance(x), Shape::Instance(y)) => {
            Arc::ptr_eq(x, y) || (x.world_from_local() == y.world_from_local() && same(&x.shape, &y.shape))
        }
        _ => a == b,
    }
}

/// A shape as its local geometry and its transform (identity for a shape not instanced).
fn split(s: &Shape) -> (&Shape, Affine3A) {
    match s {
        Shape::Instance(i) => (&i.shape, i.world_from_local()),
        other => (other, Affine3A::IDENTITY),
    }
}

/// The moving shape through `shapes` (one per key): rigid when only the transform changes
/// (a sphere's centre and radius count as its transform), deforming when mesh vertices move.
fn moving_shape(times: &KeyTimes, shapes: &[&Shape]) -> Result<Moving, String> {
    let parts: Vec<(&Shape, Affine3A)> = shapes.iter().map(|s| split(s)).collect();
    let local = parts[0].0;
    if parts.iter().all(|(l, _)| same(l, local)) {
        let transforms: Vec<Affine3A> = parts.iter().map(|p| p.1).collect();
        return Moving::rigid(times.clone(), local.clone(), &transforms).ok_or_else(|| "bad key count".into());
    }
    if parts.iter().all(|(l, _)| matches!(l, Shape::Sphere(_))) {
        let unit = Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0));
        let transforms: Vec<Affine3A> = parts
            .iter()
            .map(|(l, m)| match l {
                Shape::Sphere(s) => {
                    *m * Affine3A::from_translation(s.center) * Affine3A::from_scale(Vec3::splat(s.radius))
                }
                _ => *m,
            })
            .collect();
        return Moving::rigid(times.clone(), unit, &transforms).ok_or_else(|| "bad key count".into());
    }
    let meshes: Option<Vec<_>> = parts
        .iter()
        .map(|(l, m)| match l {
            Shape::Mesh(mesh) => Some((mesh.as_ref(), *m)),
            _ => None,
        })
        .collect();
    match meshes {
        Some(meshes) => Moving::deform(times.clone(), &meshes).map_err(|e| e.to_string()),
        None => Err("its shape changes kind, or an analytic shape other than a sphere changes its parameters".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball_at(x: f32) -> Scene {
        let mut s = Scene::new();
        let m = s.add_material(
            "white",
            crate::material::Material::Diffuse {
                albedo: crate::texture::Texture::Constant(Vec3::ONE),
            },
        );
        s.add_sphere("floor", Vec3::new(0.0, -101.0, 0.0), 100.0, m);
        s.add_sphere("ball", Vec3::new(x, 0.0, 0.0), 1.0, m);
        s.add_light(
            "sun",
            Light::Point {
                position: Vec3::new(x, 5.0, 0.0),
                intensity: Vec3::ONE,
            },
        );
        s
    }

    fn camera() -> Camera {
        Camera::new(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, 16, 16).unwrap()
    }

    #[test]
    fn only_what_moves_becomes_moving() {
        let (a, b) = (ball_at(0.0), ball_at(2.0));
        let keys = [
            Key {
                time: 0.0,
                scene: &a,
                camera: camera(),
            },
            Key {
                time: 0.5,
                scene: &b,
                camera: camera(),
            },
        ];
        let s = combine(&keys).unwrap();
        assert!(matches!(s.objects[0].shape, Shape::Sphere(_)), "the floor stays");
        assert!(matches!(s.objects[1].shape, Shape::Moving(_)));
        let m = s.motion.as_ref().unwrap();
        assert_eq!((m.open, m.close, m.moving_objects, m.moving_lights()), (0.0, 0.5, 1, 1));
        assert!(!m.camera_moves());
        assert_eq!(m.time(0.5), 0.25);
        match s.light_at(0, 0.25) {
            LightAt::Moved(Light::Point { position, .. }) => assert!((position.x - 1.0).abs() < 1e-6),
            other => panic!("{other:?}"),
        }
        // The ball is at x = 1 halfway.
        let ray = crate::geometry::ray::Ray::at_time(Vec3::new(1.0, 0.0, 5.0), -Vec3::Z, 0.25);
        let h = s.intersect(&ray, 0.0, f32::INFINITY).unwrap();
        assert_eq!(h.object, 1);
        assert!((h.surface.t - 4.0).abs() < 1e-4);
    }

    #[test]
    fn a_changing_object_count_is_refused_with_the_times() {
        let a = ball_at(0.0);
        let mut b = ball_at(1.0);
        b.add_sphere("extra", Vec3::ONE, 1.0, 0);
        let keys = [
            Key {
                time: 0.0,
                scene: &a,
                camera: camera(),
            },
            Key {
                time: 1.0,
                scene: &b,
                camera: camera(),
            },
        ];
        let e = combine(&keys).unwrap_err().to_string();
        assert!(e.contains("2 objects at time 0 but 3 at time 1"), "{e}");
    }

    #[test]
    fn a_moving_camera_is_interpolated() {
        let a = ball_at(0.0);
        let c1 = Camera::new(Vec3::new(2.0, 0.0, 10.0), Vec3::ZERO, Vec3::Y, 40.0, 16, 16).unwrap();
        let keys = [
            Key {
                time: 0.0,
                scene: &a,
                camera: camera(),
            },
            Key {
                time: 1.0,
                scene: &a,
                camera: c1,
            },
        ];
        let s = combine(&keys).unwrap();
        let m = s.motion.as_ref().unwrap();
        assert!(m.camera_moves() && m.moving_objects == 0);
        let base = camera().with_size(32, 8).unwrap();
        let c = m.camera_at(0.5, &base);
        assert!((c.eye - Vec3::new(1.0, 0.0, 10.0)).length() < 1e-6);
        assert_eq!((c.width, c.height), (32, 8));
    }

    #[test]
    fn a_fast_mover_is_split_in_time_and_the_tree_agrees_with_the_naive_loop() {
        // A ball flying far (20 units in 1 s) beside a still one: its tree entries are
        // one per segment; hits with the tree are those of the naive loop at every time.
        let scenes: Vec<Scene> = (0..=8).map(|k| ball_at(k as f32 * 2.5)).collect();
        let keys: Vec<Key> = scenes
            .iter()
            .enumerate()
            .map(|(k, s)| Key {
                time: k as f32 / 8.0,
                scene: s,
                camera: camera(),
            })
            .collect();
        let mut tree = combine(&keys).unwrap();
        let mut naive = tree.clone();
        tree.build_accel(crate::scene::Accel::Bvh);
        naive.build_accel(crate::scene::Accel::None);
        let Shape::Moving(m) = &tree.objects[1].shape else {
            panic!("the ball moves")
        };
        assert_eq!(m.segment_bounds().unwrap().len(), 8);
        let stats = tree.accel_stats().unwrap();
        assert!(stats.primitives >= 9, "one entry per segment: {stats:?}");
        let mut rng = crate::sampling::rng::Rng::new(7, 0);
        let mut hits = 0;
        for _ in 0..2000 {
            let time = rng.next_f32();
            let o = Vec3::new(rng.next_f32() * 24.0 - 2.0, rng.next_f32() * 4.0 - 2.0, 6.0);
            let d = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, -1.0);
            let ray = crate::geometry::ray::Ray::at_time(o, d, time);
            let a = tree
                .intersect(&ray, 0.0, f32::INFINITY)
                .map(|h| (h.object, h.surface.t));
            let b = naive
                .intersect(&ray, 0.0, f32::INFINITY)
                .map(|h| (h.object, h.surface.t));
            assert_eq!(a, b, "time {time}");
            assert_eq!(
                tree.occluded(&ray, 0.0, f32::INFINITY, None).is_some(),
                naive.occluded(&ray, 0.0, f32::INFINITY, None).is_some()
            );
            hits += usize::from(a.is_some_and(|(o, _)| o == 1));
        }
        assert!(hits > 20, "{hits} rays hit the flying ball");
    }
}
