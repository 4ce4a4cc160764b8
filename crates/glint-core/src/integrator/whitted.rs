//! The classic recursive ray tracer (Whitted 1980): direct light with shadow rays at diffuse
//! surfaces, recursion for perfect mirrors and for glass (reflection and refraction weighted
//! by the exact Fresnel term).

use super::{Observer, SegmentKind, ShadowRay, TraceSettings};
use crate::bsdf::fresnel::fresnel_dielectric_outside as fresnel_dielectric;
use crate::geometry::ray::{secondary_t_min, spawn_origin, Ray};
use crate::material::SmoothMaterial;
use crate::math::{reflect, refract};
use crate::sampling::Sampler;
use crate::scene::{LightId, ObjectId, Scene};
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// Branches whose weight falls below this contribute too little to trace (mainly the
/// ever-dimmer internal reflections inside glass).
const MIN_WEIGHT: f32 = 1e-4;

/// The radiance arriving at the camera along the primary ray `ray`.
pub(super) fn whitted<S: Sampler, O: Observer>(
    scene: &Scene,
    ray: &Ray,
    settings: &TraceSettings,
    rng: &mut S,
    obs: &mut O,
) -> Vec3 {
    let mut tracer = Tracer {
        scene,
        settings,
        rng,
        obs,
    };
    tracer.trace(ray, None, SegmentKind::Primary, 1, Vec3::ONE)
}

/// What every segment of one Whitted tree of rays shares.
struct Tracer<'a, S, O> {
    scene: &'a Scene,
    settings: &'a TraceSettings,
    rng: &'a mut S,
    obs: &'a mut O,
}

/// A hit as the shading of one segment sees it.
struct Vertex {
    seg: u32,
    depth: u32,
    /// How much of this segment's radiance reaches the pixel.
    weight: Vec3,
    /// The unit direction of the ray that arrived.
    dir: Vec3,
    front_face: bool,
    /// The geometric normal on the side the ray arrived from.
    n: Vec3,
    /// The shading normal (smooth meshes, normal maps) on the same side. Offsets and the side
    /// tests use the geometric normal `n`, shading uses `ns`: so interpolated normals never
    /// send a ray into the surface.
    ns: Vec3,
    /// The unrefined hit point O + tD.
    raw: Vec3,
    shading_point: Vec3,
    extent: f32,
    /// The instant the path samples (motion blur): every ray it spawns keeps it.
    time: f32,
}

impl Vertex {
    /// Where a ray leaving towards the side of `side` (n or -n) starts.
    #[inline]
    fn origin(&self, side: Vec3, eps: f32) -> Vec3 {
        spawn_origin(self.raw, self.shading_point, side, eps, self.extent)
    }
}

impl<S: Sampler, O: Observer> Tracer<'_, S, O> {
    /// The radiance arriving along `ray`, a segment of depth `depth` whose radiance reaches
    /// the pixel with `weight`.
    fn trace(&mut self, ray: &Ray, parent: Option<u32>, kind: SegmentKind, depth: u32, weight: Vec3) -> Vec3 {
        let scene = self.scene;
        let seg = self.obs.begin_segment(parent, kind, depth, ray, weight);
        self.obs.count_rays(1);
        let t_min = if parent.is_some() {
            secondary_t_min(self.settings.ray_epsilon)
        } else {
            0.0
        };
        let Some(hit) = scene.intersect(ray, t_min, f32::INFINITY) else {
            let sky = scene.sky.radiance(ray.dir);
            self.obs.miss(seg, sky);
            self.obs.end_segment(seg, sky);
            return sky;
        };
        self.obs.hit(seg, &hit);
        let object = &scene.objects[hit.object as usize];
        let s = hit.surface;
        let dir = ray.dir.normalize();
        let front_face = s.normal.dot(dir) < 0.0;
        let n = if front_face { s.normal } else { -s.normal };
        let surface_material = &scene.materials[object.material as usize];
        let v = Vertex {
            seg,
            depth,
            weight,
            dir,
            front_face,
            n,
            ns: surface_material.shading_normal(&s, n),
            raw: ray.at(s.t),
            shading_point: s.shading_point,
            extent: object.shape.extent(),
            time: ray.time,
        };
        let material = surface_material.smooth(s.uv, s.color);
        let back_of_one_sided = !front_face && !object.two_sided && !matches!(material, SmoothMaterial::Glass { .. });
        // A lamp whose surface also reflects (an object made an emitter by `add_emitter`, as
        // scene loaders do) shows its light on top of its material.
        let lamp = match (material, object.light) {
            (SmoothMaterial::Emissive { .. }, _) | (_, None) => Vec3::ZERO,
            (_, Some(id)) => scene.light_at(id, ray.time).emitted(s.normal, -dir, s.uv),
        };
        if lamp != Vec3::ZERO {
            self.obs.emitted(seg, lamp);
        }
        let result = lamp
            + match material {
                _ if back_of_one_sided => Vec3::ZERO,
                SmoothMaterial::Emissive { radiance } => {
                    let e = if front_face { radiance } else { Vec3::ZERO };
                    self.obs.emitted(seg, e);
                    e
                }
                SmoothMaterial::Diffuse { albedo } => self.diffuse(&v, albedo),
                SmoothMaterial::Mirror { tint } => self.mirror(&v, tint),
                SmoothMaterial::Glass { ior, tint } => self.glass(&v, ior, tint),
            };
        self.obs.end_segment(seg, result);
        result
    }

    /// Direct light at a diffuse point: shadow rays to every light (several to area lights),
    /// plus the scene's ambient term.
    fn diffuse(&mut self, v: &Vertex, albedo: Vec3) -> Vec3 {
        let scene = self.scene;
        let eps = self.settings.ray_epsilon;
        let origin = v.origin(v.n, eps);
        let mut irradiance = Vec3::ZERO;
        for (li, light) in scene.lights.iter().enumerate() {
            let samples = if light.light.is_area() {
                self.settings.light_samples.max(1)
            } else {
                1
            };
            let mut sum = Vec3::ZERO;
            // What one shadow ray adds to this surface's radiance, for the observer.
            let shade = albedo * (FRAC_1_PI / samples as f32);
            for _ in 0..samples {
                sum += direct_light(
                    scene,
                    li as LightId,
                    &scene.light_at(li as LightId, v.time),
                    light.shadow_ignore(),
                    origin,
                    v.ns,
                    v.time,
                    secondary_t_min(eps),
                    shade,
                    self.rng,
                    v.seg,
                    self.obs,
                );
            }
            irradiance += sum / samples as f32;
        }
        albedo * (irradiance * FRAC_1_PI + scene.ambient)
    }

    /// A perfect mirror: one reflected ray, tinted.
    fn mirror(&mut self, v: &Vertex, tint: Vec3) -> Vec3 {
        let w = v.weight * tint;
        if v.depth < self.settings.max_depth && w.max_element() > MIN_WEIGHT {
            let origin = v.origin(v.n, self.settings.ray_epsilon);
            let r = Ray::at_time(origin, reflect_above(v.dir, v.ns, v.n), v.time);
            tint * self.trace(&r, Some(v.seg), SegmentKind::Reflection, v.depth + 1, w)
        } else {
            Vec3::ZERO
        }
    }

    /// Smooth glass: the reflected and the refracted ray, weighted by the exact Fresnel term.
    fn glass(&mut self, v: &Vertex, ior: f32, tint: Vec3) -> Vec3 {
        let eps = self.settings.ray_epsilon;
        let eta = if v.front_face { ior } else { 1.0 / ior };
        let (f, cos_t) = fresnel_dielectric(-v.dir.dot(v.ns), eta);
        let tir = f >= 1.0;
        self.obs.fresnel(v.seg, f, tir);
        let mut l = Vec3::ZERO;
        if v.depth < self.settings.max_depth {
            let wr = v.weight * tint * f;
            if wr.max_element() > MIN_WEIGHT {
                let r = Ray::at_time(v.origin(v.n, eps), reflect_above(v.dir, v.ns, v.n), v.time);
                l += f * self.trace(&r, Some(v.seg), SegmentKind::Reflection, v.depth + 1, wr);
            }
            let wt = v.weight * tint * (1.0 - f);
            if !tir && wt.max_element() > MIN_WEIGHT {
                let t = Ray::at_time(v.origin(-v.n, eps), refract_below(v.dir, v.ns, v.n, eta, cos_t), v.time);
                l += (1.0 - f) * self.trace(&t, Some(v.seg), SegmentKind::Refraction, v.depth + 1, wt);
            }
        }
        tint * l
    }
}

/// Mirror reflection about the shading normal `ns`, or about the geometric normal `n` when
/// that would leave through the surface.
#[inline]
fn reflect_above(dir: Vec3, ns: Vec3, n: Vec3) -> Vec3 {
    let r = reflect(dir, ns);
    if r.dot(n) > 0.0 {
        r
    } else {
        reflect(dir, n)
    }
}

/// Refraction about the shading normal, or the geometric one when that would not enter.
#[inline]
fn refract_below(dir: Vec3, ns: Vec3, n: Vec3, eta: f32, cos_t: f32) -> Vec3 {
    let t = refract(dir, ns, eta, cos_t);
    if t.dot(n) < 0.0 {
        t
    } else {
        let (_, cos_t) = fresnel_dielectric(-dir.dot(n), eta);
        refract(dir, n, eta, cos_t)
    }
}

/// Irradiance at a diffuse point from one sample of one light, after its shadow ray, which
/// skips `ignore`: the light's own object when it cannot shadow itself, by the same rule as
/// the path tracer ([`crate::scene::NamedLight::shadow_ignore`]), so that a mesh lamp with
/// a shade is shaded alike by both integrators.
#[allow(clippy::too_many_arguments)]
#[inline]
fn direct_light<S: Sampler, O: Observer>(
    scene: &Scene,
    id: LightId,
    light: &crate::motion::LightAt,
    ignore: Option<ObjectId>,
    origin: Vec3,
    ns: Vec3,
    time: f32,
    t_min: f32,
    shade: Vec3,
    rng: &mut S,
    seg: u32,
    obs: &mut O,
) -> Vec3 {
    let u = rng.next_2d();
    let Some(sample) = light.sample(origin, u) else {
        return Vec3::ZERO;
    };
    let cos_theta = sample.wi.dot(ns);
    if cos_theta <= 0.0 {
        return Vec3::ZERO;
    }
    let shadow_ray = Ray::at_time(origin, sample.wi, time);
    obs.count_rays(1);
    // A lamp that can shadow itself is tested whole, so the ray stops just short of the
    // sampled point, which would otherwise block itself by rounding (as the path tracer's
    // shadow rays do). Lights without a surface keep the exact distance.
    let t_max = if ignore.is_none() && light.is_area() {
        sample.distance * (1.0 - 1e-4)
    } else {
        sample.distance
    };
    let blocked_by = scene.occluded(&shadow_ray, t_min, t_max, ignore);
    let contribution = if blocked_by.is_some() {
        Vec3::ZERO
    } else {
        sample.incident * cos_theta
    };
    obs.shadow(
        seg,
        &ShadowRay {
            light: id,
            ray: shadow_ray,
            distance: sample.distance,
            cos_theta,
            blocked_by,
            contribution: contribution * shade,
        },
    );
    contribution
}

#[cfg(test)]
mod tests {
    use super::super::tests::{lit_floor, shade};
    use super::*;
    use crate::geometry::shape::{Plane, Shape, Sphere};
    use crate::integrator::{radiance, Integrator, NoObserver, Recorder};
    use crate::light::Light;
    use crate::material::Material;
    use crate::sampling::Rng;
    use crate::texture::Texture;

    #[test]
    fn diffuse_under_sun_is_albedo_times_irradiance_over_pi() {
        let s = lit_floor(Vec3::ZERO);
        let ray = Ray::new(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.3, -1.0, 0.2));
        let l = shade(Integrator::Whitted, &s, &ray, &mut NoObserver::default());
        assert!((l - Vec3::splat(0.5)).abs().max_element() < 1e-5, "{l}");
    }

    #[test]
    fn ambient_adds_albedo_times_ambient() {
        let s = lit_floor(Vec3::splat(0.2));
        let ray = Ray::new(Vec3::new(0.0, 1.0, 0.0), -Vec3::Y);
        let l = shade(Integrator::Whitted, &s, &ray, &mut NoObserver::default());
        assert!((l.x - 0.6).abs() < 1e-5, "{l}");
    }

    #[test]
    fn mirror_sees_sky_and_respects_depth() {
        let mut s = Scene::new();
        s.sky = crate::sky::Sky::Constant(Vec3::new(0.2, 0.4, 0.8));
        let m = s.add_material("mirror", Material::Mirror { tint: Vec3::splat(0.5) });
        s.add_object("m", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), m);
        let ray = Ray::new(Vec3::Y, Vec3::new(1.0, -1.0, 0.0));
        let mut rec = Recorder::default();
        let l = shade(Integrator::Whitted, &s, &ray, &mut rec);
        assert!((l - Vec3::new(0.1, 0.2, 0.4)).abs().max_element() < 1e-6);
        assert_eq!(rec.segments.len(), 2);
        assert_eq!(rec.segments[1].kind, SegmentKind::Reflection);
        assert!(rec.segments[1].ray.dir.y > 0.0);
        let shallow = TraceSettings {
            max_depth: 1,
            ..TraceSettings::default()
        };
        let l1 = radiance(
            Integrator::Whitted,
            &s,
            &ray,
            &shallow,
            &mut Rng::new(0, 0),
            &mut NoObserver::default(),
        );
        assert_eq!(l1, Vec3::ZERO);
    }

    #[test]
    fn glass_sphere_against_uniform_sky_conserves_energy() {
        // A clear, lossless glass sphere under a uniform sky looks exactly like the sky
        // (the white-furnace test): everything that enters leaves again.
        let mut s = Scene::new();
        s.sky = crate::sky::Sky::Constant(Vec3::ONE);
        let g = s.add_material(
            "glass",
            Material::Glass {
                ior: 1.5,
                tint: Vec3::ONE,
            },
        );
        s.add_object("ball", Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), g);
        let settings = TraceSettings {
            max_depth: 64,
            ..TraceSettings::default()
        };
        for y in [0.0f32, 0.3, 0.7, 0.95] {
            let ray = Ray::new(Vec3::new(0.0, y, 5.0), -Vec3::Z);
            let l = radiance(
                Integrator::Whitted,
                &s,
                &ray,
                &settings,
                &mut Rng::new(0, 0),
                &mut NoObserver::default(),
            );
            assert!((l.x - 1.0).abs() < 2e-3, "offset {y}: {l}");
        }
    }

    #[test]
    fn shadow_ray_is_blocked_and_recorded() {
        let mut s = lit_floor(Vec3::ZERO);
        let m = s.material_id("white").unwrap();
        s.add_sphere("blocker", Vec3::new(0.0, 2.0, 0.0), 0.5, m);
        let ray = Ray::new(Vec3::new(0.0, 0.5, 3.0), Vec3::new(0.0, -0.5, -3.0));
        let mut rec = Recorder::default();
        let l = shade(Integrator::Whitted, &s, &ray, &mut rec);
        assert_eq!(l, Vec3::ZERO);
        let shadow = rec.segments[0].shadows[0];
        assert_eq!(shadow.blocked_by, Some(1));
        assert_eq!(shadow.contribution, Vec3::ZERO);
    }

    /// A white floor under a mesh lamp of two stacked horizontal squares, both emitting
    /// downwards: the upper square is hidden from the floor's centre by the lower one.
    /// `upper` false leaves the upper square out.
    fn lamp_with_a_shade(upper: bool) -> (Scene, ObjectId) {
        let mut s = Scene::new();
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        s.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), white);
        let mut p = Vec::new();
        let mut tris = Vec::new();
        for h in if upper { vec![1.0, 2.0] } else { vec![1.0] } {
            let i = p.len() as u32;
            // Wound so that the normal (b - a) x (c - a) points down, towards the floor.
            p.extend([[-0.5, h, -0.5], [0.5, h, -0.5], [0.5, h, 0.5], [-0.5, h, 0.5]].map(Vec3::from));
            tris.extend([[i, i + 1, i + 2], [i, i + 2, i + 3]]);
        }
        let (mesh, _) = crate::geometry::mesh::Mesh::new(p, tris, None, None).unwrap();
        let lamp = s.add_object("lamp", Shape::Mesh(std::sync::Arc::new(mesh)), white);
        s.add_emitter(lamp, Vec3::ONE, false).unwrap();
        (s, lamp)
    }

    #[test]
    fn a_mesh_lamp_shadows_itself_as_in_the_path_tracer() {
        // Whitted skips a light's own object exactly where the path tracer does
        // (NamedLight::shadow_ignore): a convex emitter's, never a mesh's. Here the rules
        // differ: skipping the mesh would let the hidden upper square light the floor.
        let settings = TraceSettings {
            light_samples: 4096,
            ..TraceSettings::default()
        };
        let ray = Ray::new(Vec3::new(2.0, 0.5, 0.0), Vec3::new(-2.0, -0.5, 0.0));
        let floor = |upper: bool, obs: &mut Recorder| {
            let (s, lamp) = lamp_with_a_shade(upper);
            let l = radiance(Integrator::Whitted, &s, &ray, &settings, &mut Rng::new(0, 0), obs);
            (l, lamp)
        };
        let mut rec = Recorder::default();
        let (both, lamp) = floor(true, &mut rec);
        let shadows = &rec.segments[0].shadows;
        let own = shadows.iter().filter(|r| r.blocked_by == Some(lamp)).count();
        // Half the lamp's area is hidden: about half its samples are blocked by itself.
        assert!(
            (own as f32 / shadows.len() as f32 - 0.5).abs() < 0.05,
            "{own} of {}",
            shadows.len()
        );
        let (lower, _) = floor(false, &mut Recorder::default());
        // Only the lower square lights the floor; skipping the lamp would add ~25%.
        assert!((both.x / lower.x - 1.0).abs() < 0.06, "{both} vs {lower}");
    }

    #[test]
    fn one_sided_back_is_black_two_sided_back_is_lit() {
        let mut s = Scene::new();
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        // A wall facing +z (u x v = x cross y), seen and lit from -z: its back.
        let q = crate::geometry::shape::Quad::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::X * 2.0, Vec3::Y * 2.0).unwrap();
        let id = s.add_object("wall", Shape::Quad(q), white);
        s.add_light(
            "sun",
            Light::Directional {
                direction: Vec3::Z,
                irradiance: Vec3::splat(std::f32::consts::PI),
            },
        );
        let ray = Ray::new(Vec3::new(0.0, 0.0, -3.0), Vec3::Z);
        let shade = |s: &Scene| {
            radiance(
                Integrator::Whitted,
                s,
                &ray,
                &TraceSettings::default(),
                &mut Rng::new(0, 0),
                &mut NoObserver::default(),
            )
        };
        assert!((shade(&s).x - 1.0).abs() < 1e-5);
        s.objects[id as usize].two_sided = false;
        assert_eq!(shade(&s), Vec3::ZERO);
    }
}
