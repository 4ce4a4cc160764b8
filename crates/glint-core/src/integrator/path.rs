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

use crate::bsdf::{Bsdf, ConductorFresnel, Frame};
use crate::geometry::ray::{secondary_t_min, spawn_origin, Ray};
use crate::integrator::{Observer, SegmentKind, ShadowRay, TraceSettings};
use crate::light::Light;
use crate::material::Material;
use crate::sampling::distribution::AliasTable;
use crate::sampling::Sampler;
use crate::scene::{LightId, Scene};
use glam::{Vec2, Vec3};

/// Segments after which Russian roulette may end a path (Mitsuba's rr_depth).
pub const RR_DEPTH: u32 = 5;

/// What a light pick refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pick {
    Light(LightId),
    Sky,
}

/// Lights picked by power: a discrete distribution over the scene's lights and the sky.
#[derive(Clone, Debug)]
pub struct LightTable {
    table: Option<AliasTable>,
    picks: Vec<Pick>,
    /// Probability of picking each of `scene.lights`, and the sky.
    light_pmf: Vec<f32>,
    sky_pmf: f32,
}

impl LightTable {
    /// Weights each light by its power (luminance). Lights at infinity (directional, the
    /// sky) get their power through the disc of the scene's bounding sphere.
    pub fn new(scene: &Scene) -> LightTable {
        let radius = scene
            .bounds()
            .map_or(1.0, |(lo, hi)| (0.5 * (hi - lo).length()).max(1e-3));
        let cross_section = std::f32::consts::PI * radius * radius;
        let lum = |c: Vec3| (0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z).max(0.0);
        let mut weights = Vec::new();
        let mut picks = Vec::new();
        for (i, l) in scene.lights.iter().enumerate() {
            let p = match l.light {
                Light::Directional { irradiance, .. } => lum(irradiance) * cross_section,
                ref other => lum(other.power()),
            };
            if p.is_finite() && p > 0.0 {
                weights.push(p);
                picks.push(Pick::Light(i as LightId));
            }
        }
        let sky = scene.sky.mean_radiance();
        let sky_power = lum(sky) * std::f32::consts::PI * cross_section * 4.0;
        if sky_power.is_finite() && sky_power > 0.0 {
            weights.push(sky_power);
            picks.push(Pick::Sky);
        }
        let mut light_pmf = vec![0.0; scene.lights.len()];
        let mut sky_pmf = 0.0;
        let table = if weights.is_empty() {
            None
        } else {
            let t = AliasTable::new(&weights);
            for (k, pick) in picks.iter().enumerate() {
                match *pick {
                    Pick::Light(i) => light_pmf[i as usize] = t.pmf(k),
                    Pick::Sky => sky_pmf = t.pmf(k),
                }
            }
            Some(t)
        };
        LightTable {
            table,
            picks,
            light_pmf,
            sky_pmf,
        }
    }

    fn sample(&self, u: f32) -> Option<(Pick, f32)> {
        let t = self.table.as_ref()?;
        let (k, pmf) = t.sample(u);
        Some((self.picks[k], pmf))
    }

    /// Probability of picking light `id`.
    pub fn light_pmf(&self, id: LightId) -> f32 {
        self.light_pmf.get(id as usize).copied().unwrap_or(0.0)
    }

    /// Probability of picking the sky.
    pub fn sky_pmf(&self) -> f32 {
        self.sky_pmf
    }
}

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

/// The BSDF of `material` at surface coordinates `uv`, textures looked up; `color` (a
/// mesh's vertex colour, white elsewhere) multiplies the base colour.
pub fn bsdf_at(material: &Material, uv: Vec2, color: Vec3) -> Bsdf {
    match material {
        Material::Diffuse { albedo } => Bsdf::Diffuse {
            albedo: (albedo.eval(uv) * color).clamp(Vec3::ZERO, Vec3::ONE),
        },
        Material::Mirror { tint } => Bsdf::Conductor {
            fresnel: ConductorFresnel::One,
            tint: *tint,
            alpha: 0.0,
        },
        Material::Glass { ior, tint } => Bsdf::Dielectric {
            eta: *ior,
            tint: *tint,
            alpha: 0.0,
        },
        Material::RoughGlass { ior, tint, roughness } => Bsdf::Dielectric {
            eta: *ior,
            tint: *tint,
            alpha: *roughness,
        },
        Material::Conductor {
            eta,
            k,
            tint,
            roughness,
        } => Bsdf::Conductor {
            fresnel: ConductorFresnel::Complex { eta: *eta, k: *k },
            tint: *tint,
            alpha: roughness.eval(uv).x.max(0.0),
        },
        Material::Plastic {
            diffuse,
            ior,
            roughness,
        } => Bsdf::Plastic {
            diffuse: diffuse.eval(uv).clamp(Vec3::ZERO, Vec3::ONE),
            eta: *ior,
            alpha: *roughness,
        },
        Material::MetalRough {
            base_color,
            metallic,
            roughness,
            transmission,
            ior,
            ..
        } => {
            let r = roughness.eval(uv).x.clamp(0.0, 1.0);
            Bsdf::Principled {
                base_color: (base_color.eval(uv) * color).clamp(Vec3::ZERO, Vec3::ONE),
                metallic: metallic.eval(uv).x.clamp(0.0, 1.0),
                alpha: r * r,
                transmission: transmission.clamp(0.0, 1.0),
                eta: *ior,
            }
        }
        Material::Emissive { .. } => Bsdf::Black,
    }
}

/// What the first surface a camera ray meets looks like: the auxiliary images denoisers
/// take (albedo, shading normal, distance).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FirstHit {
    pub albedo: Vec3,
    pub normal: Vec3,
    pub depth: f32,
}

/// The radiance arriving at the camera along `ray`, by path tracing. `first` receives the
/// first hit's albedo, normal and distance (zero on a miss).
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
    let mut ray = Ray::new(ray.origin, ray.dir.normalize());
    let mut beta = Vec3::ONE;
    let mut l = Vec3::ZERO;
    // The previous vertex and its BSDF density for the direction taken; `None` after the
    // camera or a delta lobe: emission found then was not light-sampled, weight 1.
    let mut prev: Option<(glam::Vec3, f32)> = None;
    // Product of the eta^2 crossed: Russian roulette looks past the 1/eta^2 radiance
    // scaling of refraction (pbrt's etaScale).
    let mut eta_scale = 1.0f32;
    let mut depth = 1u32;
    let mut parent = None;
    let mut kind = SegmentKind::Primary;
    // For an observer that records: (segment, throughput before it, light added at it), so
    // that each segment's radiance (its own light plus everything after it) can be told
    // once the path has ended. Empty, never allocated, when rendering.
    let mut history: Vec<(u32, Vec3, Vec3)> = Vec::new();
    let mut l_before = Vec3::ZERO;
    let mut note = |seg: u32, beta: Vec3, l: Vec3, l_before: &mut Vec3| {
        if O::RECORDS {
            history.push((seg, beta, l - *l_before));
            *l_before = l;
        }
    };
    loop {
        let seg = obs.begin_segment(parent, kind, depth, &ray, beta);
        obs.count_rays(1);
        let t_min = if depth == 1 { 0.0 } else { secondary_t_min(eps) };
        let Some(hit) = scene.intersect(&ray, t_min, f32::INFINITY) else {
            let le = scene.sky.radiance(ray.dir);
            let w = match prev {
                _ if BUG == mis_bug::NO_BSDF_SAMPLE_WEIGHT => 1.0,
                Some((_, pdf_bsdf)) if lights.sky_pmf > 0.0 => {
                    power_heuristic(pdf_bsdf, lights.sky_pmf * scene.sky.pdf(ray.dir))
                }
                _ => 1.0,
            };
            obs.miss(seg, le);
            l += beta * le * w;
            note(seg, beta, l, &mut l_before);
            break;
        };
        obs.hit(seg, &hit);
        let object = &scene.objects[hit.object as usize];
        let s = hit.surface;
        let wo_world = -ray.dir;
        let ng = s.normal;
        let front = ng.dot(wo_world) > 0.0;
        let material = &scene.materials[object.material as usize];
        if depth == 1 {
            first.normal = s.shading_normal;
            first.depth = s.t;
        }

        // Light from the surface itself.
        if let Some(id) = object.light {
            let light = &scene.lights[id as usize].light;
            let le = light.emitted(ng, wo_world);
            if le != Vec3::ZERO {
                let w = match prev {
                    _ if BUG == mis_bug::NO_BSDF_SAMPLE_WEIGHT => 1.0,
                    None => 1.0,
                    Some((p, pdf_bsdf)) => power_heuristic(pdf_bsdf, lights.light_pmf(id) * light.pdf(p, s.point, ng)),
                };
                obs.emitted(seg, le * w);
                l += beta * le * w;
            }
        }
        if depth >= settings.max_depth {
            note(seg, beta, l, &mut l_before);
            break;
        }

        let bsdf = if !front && !object.two_sided && !material.transmits() {
            Bsdf::Black
        } else {
            bsdf_at(material, s.uv, s.color)
        };
        if depth == 1 {
            first.albedo = bsdf.albedo();
        }
        if bsdf == Bsdf::Black {
            note(seg, beta, l, &mut l_before);
            break;
        }
        // The shading frame has the shading normal on the side of the geometric normal, so
        // that a dielectric's +Z is its outside.
        let mut ns = if s.shading_normal.dot(ng) < 0.0 {
            -s.shading_normal
        } else {
            s.shading_normal
        };
        if let Material::MetalRough {
            normal_map: Some(map), ..
        } = material
        {
            let mapped = map.perturb(s.uv, ns, s.dpdu, s.dpdv);
            // A mapped normal below the true surface would let light through it.
            if mapped.dot(ng) > 1e-3 {
                ns = mapped;
            }
        }
        let frame = Frame::from_normal(ns);
        let wo = frame.to_local(wo_world);
        let extent = object.shape.extent();
        let raw = ray.at(s.t);
        // Rays leave from the side of the surface they go to: the lifted shading point above
        // (Hanika's terminator fix), the true surface point below.
        let origin_towards = |w: Vec3| {
            if w.dot(ng) >= 0.0 {
                spawn_origin(raw, s.shading_point, ng, eps, extent)
            } else {
                spawn_origin(raw, s.point, -ng, eps, extent)
            }
        };
        // The shading and geometric normals must agree on which side a direction is on, or
        // smooth normals would leak light through the surface.
        let consistent = |w_world: Vec3, w_local: Vec3| (w_world.dot(ng) > 0.0) == (w_local.z > 0.0);

        // Next-event estimation: one light, picked by power.
        if bsdf.has_non_delta() {
            let u_pick = sampler.next_1d();
            let u_light = sampler.next_2d();
            if let Some((pick, pmf)) = lights.sample(u_pick) {
                let sampled = match pick {
                    Pick::Light(id) => {
                        let nl = &scene.lights[id as usize];
                        nl.light.sample(s.shading_point, u_light).map(|ls| {
                            // Convex emitters cannot shadow themselves: skip their object, so
                            // rounding at the sampled point cannot block it.
                            let ignore = match nl.light {
                                Light::Sphere { .. } | Light::Quad { .. } => nl.object,
                                _ => None,
                            };
                            (ls.wi, ls.distance, ls.incident, ls.pdf, ignore, Some(id))
                        })
                    }
                    Pick::Sky => {
                        let (wi, le, pdf) = scene.sky.sample(u_light);
                        (pdf > 0.0).then(|| (wi, f32::INFINITY, le / pdf, pdf, None, None))
                    }
                };
                if let Some((wi, distance, incident, pdf_light, ignore, light_id)) = sampled {
                    let wi_local = frame.to_local(wi);
                    let f = bsdf.eval(wo, wi_local);
                    if f != Vec3::ZERO && consistent(wi, wi_local) && incident.is_finite() {
                        let origin = origin_towards(wi);
                        // The shadow ray runs from the offset origin to the sampled point
                        // itself, and stops just short of it on lights that can shadow
                        // themselves (meshes): measured from the unshifted point, the
                        // offset could carry it into the lamp, which then blocks itself.
                        let (shadow, t_max) = if distance.is_finite() {
                            let to = s.shading_point + wi * distance - origin;
                            let d = to.length();
                            let t = if ignore.is_none() { d * (1.0 - 1e-4) } else { d };
                            match (to / d).try_normalize() {
                                Some(dir) if d > 0.0 => (Ray::new(origin, dir), t),
                                _ => (Ray::new(origin, wi), 0.0),
                            }
                        } else {
                            (Ray::new(origin, wi), distance)
                        };
                        obs.count_rays(1);
                        let blocked = scene.occluded(&shadow, secondary_t_min(eps), t_max, ignore);
                        let w = if pdf_light.is_infinite() || BUG == mis_bug::NO_LIGHT_SAMPLE_WEIGHT {
                            1.0
                        } else {
                            power_heuristic(pmf * pdf_light, bsdf.pdf(wo, wi_local))
                        };
                        let contribution = if blocked.is_none() {
                            f * incident * (w / pmf)
                        } else {
                            Vec3::ZERO
                        };
                        if let Some(id) = light_id {
                            obs.shadow(
                                seg,
                                &ShadowRay {
                                    light: id,
                                    ray: shadow,
                                    distance,
                                    cos_theta: wi_local.z.abs(),
                                    blocked_by: blocked,
                                    contribution,
                                },
                            );
                        }
                        l += beta * contribution;
                    }
                }
            }
        }

        // Continue the path by sampling the BSDF.
        let u1 = sampler.next_1d();
        let u2 = sampler.next_2d();
        let beta_here = beta;
        let Some(bs) = bsdf.sample(wo, u1, u2) else {
            note(seg, beta_here, l, &mut l_before);
            break;
        };
        let wi = frame.to_world(bs.wi);
        if !consistent(wi, bs.wi) || !bs.weight.is_finite() {
            note(seg, beta_here, l, &mut l_before);
            break;
        }
        let transmitted = (bs.wi.z > 0.0) != (wo.z > 0.0);
        beta *= bs.weight;
        if transmitted {
            eta_scale *= bs.eta * bs.eta;
        }
        prev = if bs.delta { None } else { Some((s.point, bs.pdf)) };
        note(seg, beta_here, l, &mut l_before);
        if beta == Vec3::ZERO {
            break;
        }
        if depth >= RR_DEPTH {
            let q = (beta.max_element() * eta_scale).min(0.95);
            if sampler.next_1d() >= q || q.is_nan() {
                break;
            }
            beta /= q;
        }
        ray = Ray::new(origin_towards(wi), wi);
        parent = Some(seg);
        kind = if transmitted {
            SegmentKind::Refraction
        } else {
            SegmentKind::Reflection
        };
        depth += 1;
    }
    if O::RECORDS {
        // Radiance along segment k = (light added at k and after) / throughput before k.
        let mut after = Vec3::ZERO;
        for &(seg, beta, added) in history.iter().rev() {
            after += added;
            let safe = Vec3::select(beta.cmpgt(Vec3::ZERO), beta, Vec3::ONE);
            obs.end_segment(seg, Vec3::select(beta.cmpgt(Vec3::ZERO), after / safe, Vec3::ZERO));
        }
    }
    l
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
