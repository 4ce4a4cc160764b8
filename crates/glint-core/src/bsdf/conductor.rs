//! The conductor lobe: a perfect mirror when smooth, GGX microfacets (visible-normal
//! sampling, Heitz 2018) otherwise, with any [`ConductorFresnel`]. Upper hemisphere only:
//! the dispatcher in `bsdf/mod.rs` mirrors two-sided lobes into wo's hemisphere.

use super::microfacet::Ggx;
use super::{BsdfSample, ConductorFresnel, COS_EPS, SMOOTH_ALPHA};
use crate::math::reflect;
use glam::Vec3;

/// (f |cos_i|, pdf) of the conductor, tint applied; zero for the smooth (delta) lobe.
pub(super) fn eval_pdf(fresnel: &ConductorFresnel, tint: Vec3, alpha: f32, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
    if alpha < SMOOTH_ALPHA {
        return (Vec3::ZERO, 0.0);
    }
    let (f, p) = conductor_eval_pdf(fresnel, Ggx::new(alpha), wo, wi);
    (f * tint, p)
}

/// A sample of the conductor seen from `wo` (upper hemisphere).
pub(super) fn sample(fresnel: &ConductorFresnel, tint: Vec3, alpha: f32, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
    if wo.z <= COS_EPS {
        return None;
    }
    if alpha < SMOOTH_ALPHA {
        return Some(BsdfSample {
            wi: Vec3::new(-wo.x, -wo.y, wo.z),
            weight: fresnel.eval(wo.z) * tint,
            pdf: 1.0,
            delta: true,
            eta: 1.0,
        });
    }
    let (wi, weight, pdf) = conductor_sample(fresnel, Ggx::new(alpha), wo, u)?;
    Some(BsdfSample {
        wi,
        weight: weight * tint,
        pdf,
        delta: false,
        eta: 1.0,
    })
}

/// The GGX conductor's (f |cos_i|, pdf) for wo and wi in the upper hemisphere (also the
/// metal lobe of `Principled`).
pub(super) fn conductor_eval_pdf(fresnel: &ConductorFresnel, g: Ggx, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
    if wo.z <= COS_EPS || wi.z <= COS_EPS {
        return (Vec3::ZERO, 0.0);
    }
    let wm = (wo + wi).normalize_or_zero();
    if wm == Vec3::ZERO {
        return (Vec3::ZERO, 0.0);
    }
    let c = wo.dot(wm);
    let f = fresnel.eval(c) * (g.d(wm) * g.g_separable(wo, wi) / (4.0 * wo.z));
    let pdf = g.pdf_visible(wo, wm) / (4.0 * c);
    (f, pdf)
}

/// (wi, weight, pdf) of a visible-normal sample of the GGX conductor (wo upper).
pub(super) fn conductor_sample(fresnel: &ConductorFresnel, g: Ggx, wo: Vec3, u: [f32; 2]) -> Option<(Vec3, Vec3, f32)> {
    if wo.z <= COS_EPS {
        return None;
    }
    let wm = g.sample_visible(wo, u);
    let wi = reflect(-wo, wm);
    if wi.z <= COS_EPS {
        return None;
    }
    let c = wo.dot(wm);
    let pdf = g.pdf_visible(wo, wm) / (4.0 * c);
    // f cos / pdf = F D G / (4 cos_o) / (G1(wo) D / (4 cos_o)) = F G / G1(wo).
    let weight = fresnel.eval(c) * (g.g_separable(wo, wi) / g.g1(wo));
    Some((wi, weight, pdf))
}
