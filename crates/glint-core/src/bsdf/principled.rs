//! glTF 2.0's metallic-roughness model (spec Appendix B) with KHR_materials_transmission: a
//! mixture of the GGX metal, the glTF dielectric (Schlick-weighted specular over Lambert)
//! and the rough dielectric, weighted by metallic and transmission.

use super::conductor::conductor_eval_pdf;
use super::dielectric::{rough_dielectric_eval_pdf, rough_dielectric_sample};
use super::fresnel::fresnel_schlick_f32;
use super::microfacet::Ggx;
use super::{mean, mirror_z, sample_cosine_hemisphere, to_upper, Bsdf, BsdfSample, ConductorFresnel};
use super::{COS_EPS, PRINCIPLED_MIN_ALPHA};
use crate::math::reflect;
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// The glTF dielectric: fresnel_mix(ior, base = Lambert(base_color), layer = GGX specular), Schlick
/// Fresnel at |V.H| with f0 = ((eta - 1) / (eta + 1))^2. The layer is the spec's specular_brdf,
/// the same as the metal's (`conductor_eval_pdf`): GGX with the separable Smith
/// masking-shadowing G1(V) G1(L) (glTF 2.0 Appendix B.3.2).
fn gltf_dielectric_eval_pdf(base: Vec3, eta: f32, g: Ggx, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
    if wo.z <= COS_EPS || wi.z <= COS_EPS {
        return (Vec3::ZERO, 0.0);
    }
    let h = (wo + wi).normalize_or_zero();
    if h == Vec3::ZERO {
        return (Vec3::ZERO, 0.0);
    }
    let voh = wo.dot(h);
    let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
    let fr = fresnel_schlick_f32(f0, voh);
    let spec = fr * g.d(h) * g.g_separable(wo, wi) / (4.0 * wo.z);
    let diff = base * ((1.0 - fr) * wi.z * FRAC_1_PI);
    let p_spec = gltf_spec_prob(base, f0, wo);
    let pdf = p_spec * g.pdf_visible(wo, h) / (4.0 * voh) + (1.0 - p_spec) * wi.z * FRAC_1_PI;
    (diff + Vec3::splat(spec), pdf)
}

#[inline]
fn gltf_spec_prob(base: Vec3, f0: f32, wo: Vec3) -> f32 {
    let fs = fresnel_schlick_f32(f0, wo.z);
    let d = (1.0 - fs) * mean(base).max(0.0);
    (fs / (fs + d).max(1e-6)).clamp(0.1, 0.9)
}

impl Bsdf {
    /// (metal, opaque dielectric, transmissive dielectric) weights, the Ggx and the parameters of a Principled.
    fn principled_parts(&self) -> ([f32; 3], Ggx, Vec3, f32) {
        if let Bsdf::Principled {
            base_color,
            metallic,
            alpha,
            transmission,
            eta,
        } = *self
        {
            let m = metallic.clamp(0.0, 1.0);
            let tr = transmission.clamp(0.0, 1.0);
            let w = [m, (1.0 - m) * (1.0 - tr), (1.0 - m) * tr];
            (w, Ggx::new(alpha.max(PRINCIPLED_MIN_ALPHA)), base_color, eta)
        } else {
            unreachable!()
        }
    }

    pub(super) fn principled_eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        let (w, g, base, eta) = self.principled_parts();
        let mut f = Vec3::ZERO;
        let mut pdf = 0.0;
        let (o, i) = to_upper(wo, wi);
        if w[0] > 0.0 {
            let (fm, pm) = conductor_eval_pdf(&ConductorFresnel::Schlick { f0: base }, g, o, i);
            f += fm * w[0];
            pdf += pm * w[0];
        }
        if w[1] > 0.0 {
            let (fd, pd) = gltf_dielectric_eval_pdf(base, eta, g, o, i);
            f += fd * w[1];
            pdf += pd * w[1];
        }
        if w[2] > 0.0 {
            let (ft, pt) = rough_dielectric_eval_pdf(eta, g, wo, wi);
            let tint = if wo.z * wi.z < 0.0 { base } else { Vec3::ONE };
            f += tint * (ft * w[2]);
            pdf += pt * w[2];
        }
        (f, pdf)
    }

    pub(super) fn principled_sample(&self, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<BsdfSample> {
        let (w, g, base, eta) = self.principled_parts();
        let flip = wo.z < 0.0;
        let up = if flip { mirror_z(wo) } else { wo };
        let unflip = |v: Vec3| if flip { mirror_z(v) } else { v };
        if up.z <= COS_EPS {
            return None;
        }
        // Pick the component with u1, then reuse the remapped u1 inside it. A component whose own sample is
        // invalid (reflected below the horizon) yields None: its pdf has no mass there, so returning the
        // direction anyway would break the mixture density.
        let reflect_upper = |u2: [f32; 2]| {
            let wi = reflect(-up, g.sample_visible(up, u2));
            (wi.z > COS_EPS).then(|| unflip(wi))
        };
        let wi = if u1 < w[0] {
            reflect_upper(u2)?
        } else if u1 < w[0] + w[1] {
            let u = ((u1 - w[0]) / w[1]).min(1.0 - f32::EPSILON);
            let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            if u < gltf_spec_prob(base, f0, up) {
                reflect_upper(u2)?
            } else {
                unflip(sample_cosine_hemisphere(u2))
            }
        } else {
            if w[2] <= 0.0 {
                return None;
            }
            let u = ((u1 - w[0] - w[1]) / w[2]).clamp(0.0, 1.0 - f32::EPSILON);
            rough_dielectric_sample(eta, g, wo, u, u2)?.0
        };
        let (f, pdf) = self.eval_pdf(wo, wi);
        if pdf <= 0.0 {
            return None;
        }
        let transmitted = wo.z * wi.z < 0.0;
        let etap = if !transmitted {
            1.0
        } else if wo.z > 0.0 {
            eta
        } else {
            1.0 / eta
        };
        Some(BsdfSample {
            wi,
            weight: f / pdf,
            pdf,
            delta: false,
            eta: etap,
        })
    }
}
