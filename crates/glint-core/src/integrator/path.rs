//! The path tracer: unidirectional path tracing with next-event estimation and multiple
//! importance sampling (Veach 1997, the power heuristic), Russian roulette and a maximum
//! depth counted in path segments (as Mitsuba 3 counts it: 1 = emitters seen directly,
//! 2 = direct light only).
//!
//! At every non-specular vertex the estimator takes two samples of the light arriving
//! there: one from a light picked by power ([`LightTable`]) and one from the BSDF. Each is
//! weighted by the power heuristic over both densities, so a small bright lamp (found by
//! light sampling) and a glossy reflection of a large one (found by BSDF sampling) both
//! converge fast, and the sum stays unbiased. The sky is one more light in the table.

pub use crate::light::LightTable;

use crate::bsdf::{Bsdf, BsdfSample, Frame};
use crate::geometry::hit::SurfaceHit;
use crate::geometry::ray::{secondary_t_min, spawn_origin, Ray};
use crate::integrator::{Observer, SegmentKind, ShadowRay, TraceSettings};
use crate::light::LightDraw;
use crate::material::Material;
use crate::sampling::Sampler;
use crate::scene::{LightId, Object, Scene};
use glam::Vec3;

/// Segments after which Russian roulette may end a path (Mitsuba's rr_depth).
pub const RR_DEPTH: u32 = 5;

/// The power heuristic with beta = 2: the weight of a sample drawn with density `a` when
/// `b` is the other technique's density for the same direction.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    if a.is_infinite() {
        return 1.0;
    }
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 && (a2 + b2).is_finite() {
        a2 / (a2 + b2)
    } else if a > 0.0 {
        1.0
    } else {
        0.0
    }
}

/// What a camera ray sees, for the auxiliary images denoisers take. As Open Image Denoise
/// expects, albedo and normal are those of the first non-specular surface: a path is
/// followed through mirrors and smooth glass, and the albedo there is weighted by what
/// they pass on (the mean over samples is the Fresnel blend of what glass reflects and
/// transmits); the sky seen through them counts as a white surface. `depth` is the
/// distance to the first surface itself. All zero when the camera ray itself escapes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FirstHit {
    pub albedo: Vec3,
    pub normal: Vec3,
    pub depth: f32,
}

/// The radiance arriving at the camera along `ray`, by path tracing. `first` receives the
/// auxiliary albedo, normal and distance ([`FirstHit`]).
pub fn radiance<S: Sampler, O: Observer>(
    scene: &Scene,
    lights: &LightTable,
    ray: &Ray,
    settings: &TraceSettings,
    sampler: &mut S,
    obs: &mut O,
    first: &mut FirstHit,
) -> Vec3 {
    radiance_mis::<S, O, { mis_bug::NONE }>(scene, lights, ray, settings, sampler, obs, first)
}

/// Deliberate bugs for [`radiance_mis`]: the missing-MIS-weight renders that the Mitsuba
/// guard test (`glint-io/tests/peers_guard.rs`) must reject. Nothing else uses them.
#[doc(hidden)]
pub mod mis_bug {
    /// No bug: [`super::radiance`].
    pub const NONE: u8 = 0;
    /// The light sample of next-event estimation counts with weight 1 instead of its MIS
    /// weight, while emission found by BSDF sampling keeps its weight: the light that both
    /// techniques find is counted up to twice.
    pub const NO_LIGHT_SAMPLE_WEIGHT: u8 = 1;
    /// Emission found by BSDF sampling (a lamp hit, the sky on a miss) counts with weight 1,
    /// while light samples keep their MIS weight: the same double counting from the other
    /// side.
    pub const NO_BSDF_SAMPLE_WEIGHT: u8 = 2;
}

/// [`radiance`] with `BUG` = [`mis_bug::NONE`]; the other values of [`mis_bug`] drop one of
/// the two MIS weights. Hidden: only the Mitsuba guard test calls it with a bug, as a negative
/// control its statistic must reject. `BUG` is a constant, so `radiance` pays nothing for it.
#[doc(hidden)]
pub fn radiance_mis<S: Sampler, O: Observer, const BUG: u8>(
    scene: &Scene,
    lights: &LightTable,
    ray: &Ray,
    settings: &TraceSettings,
    sampler: &mut S,
    obs: &mut O,
    first: &mut FirstHit,
) -> Vec3 {
    let eps = settings.ray_epsilon;
    let mut ray = ray.spawn(ray.origin, ray.dir.normalize());
    let mut beta = Vec3::ONE;
    let mut l = Vec3::ZERO;
    // The previous vertex and its BSDF density for the direction taken; `None` after the
    // camera or a delta lobe: emission found then was not light-sampled, weight 1.
    let mut prev: Option<(Vec3, f32)> = None;
    // Product of the eta^2 crossed: Russian roulette looks past the 1/eta^2 radiance
    // scaling of refraction (pbrt's etaScale).
    let mut eta_scale = 1.0f32;
    let mut depth = 1u32;
    let mut parent = None;
    let mut kind = SegmentKind::Primary;
    let mut history = History::default();
    let mut aux = AuxGuide { first, pending: true };
    loop {
        let seg = obs.begin_segment(parent, kind, depth, &ray, beta);
        obs.count_rays(1);
        let t_min = if depth == 1 { 0.0 } else { secondary_t_min(eps) };
        // A recording observer (glint trace) reports every hit's uv; rendering skips what
        // shading does not read.
        let found = if O::RECORDS {
            scene.intersect(&ray, t_min, f32::INFINITY)
        } else {
            scene.intersect_shading(&ray, t_min, f32::INFINITY)
        };
        let Some(hit) = found else {
            let (le, w) = sky_emission::<BUG>(scene, lights, ray.dir, prev);
            obs.miss(seg, le);
            l += beta * le * w;
            history.note::<O>(seg, beta, l);
            aux.miss(depth, beta);
            break;
        };
        obs.hit(seg, &hit);
        let object = &scene.objects[hit.object as usize];
        let s = hit.surface;
        let wo_world = -ray.dir;
        let material = &scene.materials[object.material as usize];
        aux.hit(depth, &s);
        if let Some((le, w)) = object
            .light
            .and_then(|id| emission::<BUG>(scene, lights, id, &s, &ray, prev))
        {
            obs.emitted(seg, le * w);
            l += beta * le * w;
        }
        if depth >= settings.max_depth {
            history.note::<O>(seg, beta, l);
            break;
        }
        let bsdf = surface_bsdf(object, material, &s, wo_world);
        aux.surface(beta, &bsdf, &s);
        if bsdf == Bsdf::Black {
            history.note::<O>(seg, beta, l);
            break;
        }
        let v = Vertex::new(
            &s,
            material.shading_normal(&s, s.normal),
            &ray,
            object.shape.extent(),
            eps,
        );
        if bsdf.has_non_delta() {
            if let Some(c) = next_event::<S, O, BUG>(scene, lights, &bsdf, &v, sampler, obs, seg) {
                l += beta * c;
            }
        }
        // Continue the path by sampling the BSDF.
        history.note::<O>(seg, beta, l);
        let Some(b) = bounce(&bsdf, &v, s.point, (beta, eta_scale), depth, sampler) else {
            break;
        };
        (beta, eta_scale, prev) = (b.beta, b.eta_scale, b.prev);
        ray = ray.spawn(v.origin_towards(b.wi), b.wi);
        parent = Some(seg);
        kind = if b.transmitted {
            SegmentKind::Refraction
        } else {
            SegmentKind::Reflection
        };
        depth += 1;
    }
    history.finish(obs);
    l
}

/// The shading context of one path vertex: where rays leave from, and the local frame.
struct Vertex {
    point: Vec3,
    shading_point: Vec3,
    /// The unrefined hit point O + tD.
    raw: Vec3,
    /// The geometric normal.
    ng: Vec3,
    extent: f32,
    eps: f32,
    /// The shading frame, +Z the shading normal on the side of the geometric normal (so
    /// that a dielectric's +Z is its outside).
    frame: Frame,
    /// The direction towards the previous vertex, in the local frame.
    wo: Vec3,
    /// The instant the path samples (motion blur): every ray it spawns keeps it.
    time: f32,
}

impl Vertex {
    #[inline]
    fn new(s: &SurfaceHit, ns: Vec3, ray: &Ray, extent: f32, eps: f32) -> Vertex {
        let raw = ray.at(s.t);
        let wo_world = -ray.dir;
        let frame = Frame::from_normal(ns);
        Vertex {
            point: s.point,
            shading_point: s.shading_point,
            raw,
            ng: s.normal,
            extent,
            eps,
            frame,
            wo: frame.to_local(wo_world),
            time: ray.time,
        }
    }

    /// Rays leave from the side of the surface they go to: the lifted shading point above
    /// (Hanika's terminator fix), the true surface point below.
    #[inline]
    fn origin_towards(&self, w: Vec3) -> Vec3 {
        if w.dot(self.ng) >= 0.0 {
            spawn_origin(self.raw, self.shading_point, self.ng, self.eps, self.extent)
        } else {
            spawn_origin(self.raw, self.point, -self.ng, self.eps, self.extent)
        }
    }

    /// The shading and geometric normals must agree on which side a direction is on, or
    /// smooth normals would leak light through the surface.
    #[inline]
    fn consistent(&self, w_world: Vec3, w_local: Vec3) -> bool {
        (w_world.dot(self.ng) > 0.0) == (w_local.z > 0.0)
    }
}

/// The MIS weight of emission that BSDF sampling found from the previous vertex `prev`
/// (point, BSDF density), given the density with which light sampling from that point
/// would have found it (`None`: light sampling cannot find it). 1 after the camera or a
/// delta lobe.
#[inline]
fn bsdf_sample_weight<const BUG: u8>(
    prev: Option<(Vec3, f32)>,
    light_density: impl FnOnce(Vec3) -> Option<f32>,
) -> f32 {
    if BUG == mis_bug::NO_BSDF_SAMPLE_WEIGHT {
        return 1.0;
    }
    match prev {
        Some((p, pdf_bsdf)) => light_density(p).map_or(1.0, |pdf_light| power_heuristic(pdf_bsdf, pdf_light)),
        None => 1.0,
    }
}

/// The sky's radiance along the escaping direction `dir` and its MIS weight.
#[inline]
fn sky_emission<const BUG: u8>(
    scene: &Scene,
    lights: &LightTable,
    dir: Vec3,
    prev: Option<(Vec3, f32)>,
) -> (Vec3, f32) {
    let le = scene.sky.radiance(dir);
    let w = bsdf_sample_weight::<BUG>(prev, |_| {
        (lights.sky_pmf() > 0.0).then(|| lights.sky_pmf() * scene.sky.pdf(dir))
    });
    (le, w)
}

/// The BSDF a path scatters with at hit `s`, seen from `wo` (unit, away from the surface):
/// black on the back of a one-sided object that does not transmit (as Mitsuba).
#[inline]
fn surface_bsdf(object: &Object, material: &Material, s: &SurfaceHit, wo: Vec3) -> Bsdf {
    let front = s.normal.dot(wo) > 0.0;
    if !front && !object.two_sided && !material.transmits() {
        Bsdf::Black
    } else {
        material.bsdf(s.uv, s.color)
    }
}

/// The radiance the emitter `id` sends from hit `s` towards `wo` (unit, away from the
/// surface) and its MIS weight; `None` where it sends nothing that way.
#[inline]
fn emission<const BUG: u8>(
    scene: &Scene,
    lights: &LightTable,
    id: LightId,
    s: &SurfaceHit,
    ray: &Ray,
    prev: Option<(Vec3, f32)>,
) -> Option<(Vec3, f32)> {
    let light = scene.light_at(id, ray.time);
    let le = light.emitted(s.normal, -ray.dir, s.uv);
    if le == Vec3::ZERO {
        return None;
    }
    let w = bsdf_sample_weight::<BUG>(prev, |p| Some(lights.light_pmf(id) * light.pdf(p, s.point, s.normal)));
    Some((le, w))
}

/// Next-event estimation: one light, picked by power, and its shadow ray. The light this
/// adds to the vertex's outgoing radiance (before the path throughput); `None` when no
/// light sample could contribute at all.
#[inline]
fn next_event<S: Sampler, O: Observer, const BUG: u8>(
    scene: &Scene,
    lights: &LightTable,
    bsdf: &Bsdf,
    v: &Vertex,
    sampler: &mut S,
    obs: &mut O,
    seg: u32,
) -> Option<Vec3> {
    let u_pick = sampler.next_1d();
    let u_light = sampler.next_2d();
    let d = lights.sample(scene, v.shading_point, v.time, u_pick, u_light)?;
    let wi_local = v.frame.to_local(d.wi);
    // One evaluation for both: the value and the density share their Fresnel and
    // microfacet terms.
    let (f, bsdf_pdf) = bsdf.eval_pdf(v.wo, wi_local);
    if f == Vec3::ZERO || !v.consistent(d.wi, wi_local) || !d.incident.is_finite() {
        return None;
    }
    let (shadow, t_max) = shadow_ray(v.origin_towards(d.wi), v.shading_point, &d, v.time);
    obs.count_rays(1);
    // A recording observer (glint trace) is told which object blocks the ray, found front
    // to back; rendering asks only whether one does, which is cheaper to search.
    let t_min = secondary_t_min(v.eps);
    let (blocked, is_blocked) = if O::RECORDS {
        let by = scene.occluded(&shadow, t_min, t_max, d.ignore);
        (by, by.is_some())
    } else {
        (None, scene.is_occluded(&shadow, t_min, t_max, d.ignore))
    };
    let w = if d.pdf.is_infinite() || BUG == mis_bug::NO_LIGHT_SAMPLE_WEIGHT {
        1.0
    } else {
        power_heuristic(d.pmf * d.pdf, bsdf_pdf)
    };
    let contribution = if !is_blocked {
        f * d.incident * (w / d.pmf)
    } else {
        Vec3::ZERO
    };
    if let Some(id) = d.light {
        obs.shadow(
            seg,
            &ShadowRay {
                light: id,
                ray: shadow,
                distance: d.distance,
                cos_theta: wi_local.z.abs(),
                blocked_by: blocked,
                contribution,
            },
        );
    }
    Some(contribution)
}

/// The shadow ray from `origin` towards the light sample `d` drawn at `p`, and its t_max.
/// It runs from the offset origin to the sampled point itself, and stops just short of it
/// on lights that can shadow themselves (meshes): measured from the unshifted point, the
/// offset could carry it into the lamp, which then blocks itself.
#[inline]
fn shadow_ray(origin: Vec3, p: Vec3, d: &LightDraw, time: f32) -> (Ray, f32) {
    if !d.distance.is_finite() {
        return (Ray::at_time(origin, d.wi, time), d.distance);
    }
    let to = p + d.wi * d.distance - origin;
    let len = to.length();
    let t = if d.ignore.is_none() { len * (1.0 - 1e-4) } else { len };
    match (to / len).try_normalize() {
        Some(dir) if len > 0.0 => (Ray::at_time(origin, dir, time), t),
        _ => (Ray::at_time(origin, d.wi, time), 0.0),
    }
}

/// Samples the BSDF for the next direction: the sample and its world direction, or `None`
/// when the path ends here (absorbed, or a direction the normals disagree on).
#[inline]
fn sample_bsdf<S: Sampler>(bsdf: &Bsdf, v: &Vertex, sampler: &mut S) -> Option<(BsdfSample, Vec3)> {
    let u1 = sampler.next_1d();
    let u2 = sampler.next_2d();
    let bs = bsdf.sample(v.wo, u1, u2)?;
    let wi = v.frame.to_world(bs.wi);
    (v.consistent(wi, bs.wi) && bs.weight.is_finite()).then_some((bs, wi))
}

/// Where a path goes from a vertex: the direction, the throughput and eta^2 product after
/// the bounce (Russian roulette applied), and the previous-vertex record of MIS.
struct Bounce {
    wi: Vec3,
    beta: Vec3,
    eta_scale: f32,
    prev: Option<(Vec3, f32)>,
    transmitted: bool,
}

/// Samples the BSDF at vertex `v` (at point `p`) to continue a path of throughput and eta^2
/// product `(beta, eta_scale)` after `depth` segments; `None` when the path ends here
/// (absorbed, zero throughput, or stopped by Russian roulette).
#[inline]
fn bounce<S: Sampler>(
    bsdf: &Bsdf,
    v: &Vertex,
    p: Vec3,
    (beta, eta_scale): (Vec3, f32),
    depth: u32,
    sampler: &mut S,
) -> Option<Bounce> {
    let (bs, wi) = sample_bsdf(bsdf, v, sampler)?;
    let transmitted = (bs.wi.z > 0.0) != (v.wo.z > 0.0);
    let beta = beta * bs.weight;
    let eta_scale = if transmitted {
        eta_scale * (bs.eta * bs.eta)
    } else {
        eta_scale
    };
    if beta == Vec3::ZERO {
        return None;
    }
    let beta = if depth >= RR_DEPTH {
        roulette(beta, eta_scale, sampler)?
    } else {
        beta
    };
    Some(Bounce {
        wi,
        beta,
        eta_scale,
        prev: if bs.delta { None } else { Some((p, bs.pdf)) },
        transmitted,
    })
}

/// Fills the auxiliary images' [`FirstHit`] as a camera path goes: the distance (and a
/// normal, in case the path ends first) at the first hit; albedo and normal at the first
/// non-specular surface, as Open Image Denoise expects.
struct AuxGuide<'a> {
    first: &'a mut FirstHit,
    /// Still waiting for the first non-specular surface.
    pending: bool,
}

impl AuxGuide<'_> {
    /// The path escaped after `depth` segments with throughput `beta`.
    #[inline]
    fn miss(&mut self, depth: u32, beta: Vec3) {
        if self.pending && depth > 1 {
            // The sky behind a mirror or glass counts as white: a black albedo there
            // would speckle the guide wherever glass shows both sky and surfaces.
            self.first.albedo = beta.clamp(Vec3::ZERO, Vec3::ONE);
        }
    }

    #[inline]
    fn hit(&mut self, depth: u32, s: &SurfaceHit) {
        if depth == 1 {
            // Kept if the path ends before a non-specular surface (max_depth 1).
            self.first.normal = s.shading_normal;
            self.first.depth = s.t;
        }
    }

    /// The path reached a surface of BSDF `bsdf` with throughput `beta`.
    #[inline]
    fn surface(&mut self, beta: Vec3, bsdf: &Bsdf, s: &SurfaceHit) {
        if self.pending && !bsdf.is_delta() {
            // Clamped: refraction's 1/eta^2 can lift a throughput inside glass above 1.
            self.first.albedo = (beta * bsdf.albedo()).clamp(Vec3::ZERO, Vec3::ONE);
            self.first.normal = s.shading_normal;
            self.pending = false;
        }
    }
}

/// Russian roulette: the throughput of a surviving path (divided by the survival
/// probability), or `None` when the path ends.
#[inline]
fn roulette<S: Sampler>(beta: Vec3, eta_scale: f32, sampler: &mut S) -> Option<Vec3> {
    let q = (beta.max_element() * eta_scale).min(0.95);
    if sampler.next_1d() >= q || q.is_nan() {
        return None;
    }
    Some(beta / q)
}

/// For an observer that records: (segment, throughput before it, light added at it), so
/// that each segment's radiance (its own light plus everything after it) can be told once
/// the path has ended. Empty, never allocated, when rendering.
#[derive(Default)]
struct History {
    entries: Vec<(u32, Vec3, Vec3)>,
    l_before: Vec3,
}

impl History {
    #[inline]
    fn note<O: Observer>(&mut self, seg: u32, beta: Vec3, l: Vec3) {
        if O::RECORDS {
            self.entries.push((seg, beta, l - self.l_before));
            self.l_before = l;
        }
    }

    /// Radiance along segment k = (light added at k and after) / throughput before k.
    fn finish<O: Observer>(&self, obs: &mut O) {
        if !O::RECORDS {
            return;
        }
        let mut after = Vec3::ZERO;
        for &(seg, beta, added) in self.entries.iter().rev() {
            after += added;
            let safe = Vec3::select(beta.cmpgt(Vec3::ZERO), beta, Vec3::ONE);
            obs.end_segment(seg, Vec3::select(beta.cmpgt(Vec3::ZERO), after / safe, Vec3::ZERO));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_heuristic_weights_sum_to_one() {
        for (a, b) in [(1.0f32, 1.0f32), (0.3, 2.0), (5.0, 0.01), (0.0, 1.0)] {
            let s = power_heuristic(a, b) + power_heuristic(b, a);
            assert!((s - 1.0).abs() < 1e-6, "{a} {b}: {s}");
        }
        assert_eq!(power_heuristic(f32::INFINITY, 3.0), 1.0);
        assert_eq!(power_heuristic(2.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }
}
