//! The dielectric interface (glass): smooth (two delta lobes, reflection and refraction,
//! picked by Fresnel) or rough (Walter et al. 2007 with pbrt-v4's generalized half vector).
//! True sides: below the surface is the inside, where the relative IOR is 1/eta.

use super::fresnel::fresnel_dielectric;
use super::microfacet::Ggx;
use super::{refract, BsdfSample, COS_EPS, SMOOTH_ALPHA};
use crate::math::reflect;
use glam::Vec3;

/// (f |cos_i|, pdf) of the dielectric, tint applied; zero for the smooth (delta) lobes.
pub(super) fn eval_pdf(eta: f32, tint: Vec3, alpha: f32, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
    if alpha < SMOOTH_ALPHA {
        return (Vec3::ZERO, 0.0);
    }
    let (f, p) = rough_dielectric_eval_pdf(eta, Ggx::new(alpha), wo, wi);
    (tint * f, p)
}

/// A sample of the dielectric: u1 picks reflection or refraction (by Fresnel), u2 the
/// microfacet normal of a rough interface.
pub(super) fn sample(eta: f32, tint: Vec3, alpha: f32, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<BsdfSample> {
    if wo.z.abs() < COS_EPS {
        return None;
    }
    if alpha < SMOOTH_ALPHA {
        let r = fresnel_dielectric(wo.z, eta).0;
        if u1 < r {
            return Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                weight: tint,
                pdf: r,
                delta: true,
                eta: 1.0,
            });
        }
        let (wi, etap) = refract(wo, Vec3::Z, eta)?;
        if wi.z * wo.z >= 0.0 {
            return None;
        }
        return Some(BsdfSample {
            wi,
            weight: tint / (etap * etap),
            pdf: 1.0 - r,
            delta: true,
            eta: etap,
        });
    }
    let (wi, w, pdf, etap) = rough_dielectric_sample(eta, Ggx::new(alpha), wo, u1, u2)?;
    Some(BsdfSample {
        wi,
        weight: tint * w,
        pdf,
        delta: false,
        eta: etap,
    })
}

/// Rough dielectric (Walter et al. 2007, pbrt-v4's generalized half vector): (f |cos_i|, pdf), radiance transport.
pub(super) fn rough_dielectric_eval_pdf(eta: f32, g: Ggx, wo: Vec3, wi: Vec3) -> (f32, f32) {
    let (co, ci) = (wo.z, wi.z);
    if co.abs() < COS_EPS || ci.abs() < COS_EPS {
        return (0.0, 0.0);
    }
    let reflect = co * ci > 0.0;
    let etap = if reflect {
        1.0
    } else if co > 0.0 {
        eta
    } else {
        1.0 / eta
    };
    let wm = wi * etap + wo;
    if wm.length_squared() == 0.0 {
        return (0.0, 0.0);
    }
    let mut wm = wm.normalize();
    if wm.z < 0.0 {
        wm = -wm;
    }
    let (dwi, dwo) = (wm.dot(wi), wm.dot(wo));
    // Backfacing microfacets (seen from the other side than the direction's hemisphere).
    if dwi * ci <= 0.0 || dwo * co <= 0.0 {
        return (0.0, 0.0);
    }
    let r = fresnel_dielectric(dwo, eta).0;
    let t = 1.0 - r;
    if reflect {
        let f = g.d(wm) * g.g_separable(wo, wi) * r / (4.0 * co.abs());
        let pdf = g.pdf_visible(wo, wm) / (4.0 * dwo.abs()) * r;
        (f, pdf)
    } else {
        let denom = (dwi + dwo / etap) * (dwi + dwo / etap);
        if denom <= 0.0 {
            return (0.0, 0.0);
        }
        let f = g.d(wm) * t * g.g_separable(wo, wi) * (dwi * dwo).abs() / (denom * co.abs()) / (etap * etap);
        let pdf = g.pdf_visible(wo, wm) * dwi.abs() / denom * t;
        (f, pdf)
    }
}

/// (wi, scalar weight, pdf, etap) of the rough dielectric.
pub(super) fn rough_dielectric_sample(
    eta: f32,
    g: Ggx,
    wo: Vec3,
    u1: f32,
    u2: [f32; 2],
) -> Option<(Vec3, f32, f32, f32)> {
    if wo.z.abs() < COS_EPS {
        return None;
    }
    let wm = g.sample_visible(wo, u2);
    let dwo = wo.dot(wm);
    let r = fresnel_dielectric(dwo, eta).0;
    let t = 1.0 - r;
    let pvis = g.pdf_visible(wo, wm);
    if u1 < r {
        let wi = reflect(-wo, wm);
        if wi.z * wo.z <= 0.0 || wi.z.abs() < COS_EPS {
            return None;
        }
        let pdf = pvis / (4.0 * dwo.abs()) * r;
        Some((wi, g.g_separable(wo, wi) / g.g1(wo), pdf, 1.0))
    } else {
        let (wi, etap) = refract(wo, wm, eta)?;
        if wi.z * wo.z >= 0.0 || wi.z.abs() < COS_EPS {
            return None;
        }
        let dwi = wi.dot(wm);
        let denom = (dwi + dwo / etap) * (dwi + dwo / etap);
        let pdf = pvis * dwi.abs() / denom * t;
        Some((wi, g.g_separable(wo, wi) / g.g1(wo) / (etap * etap), pdf, etap))
    }
}
