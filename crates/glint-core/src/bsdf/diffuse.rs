//! The Lambertian lobe: f = albedo / pi, cosine-weighted sampling. Upper hemisphere only:
//! the dispatcher mirrors wo's hemisphere up.

use super::{sample_cosine_hemisphere, BsdfSample, COS_EPS};
use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// (f |cos_i|, pdf) for wo and wi in the upper hemisphere.
#[inline]
pub(super) fn eval_pdf(albedo: Vec3, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
    if wo.z <= COS_EPS || wi.z <= COS_EPS {
        (Vec3::ZERO, 0.0)
    } else {
        (albedo * (wi.z * FRAC_1_PI), wi.z * FRAC_1_PI)
    }
}

/// A cosine-weighted sample seen from `wo` (upper hemisphere): the weight is the albedo.
#[inline]
pub(super) fn sample(albedo: Vec3, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
    if wo.z <= COS_EPS {
        return None;
    }
    let wi = sample_cosine_hemisphere(u);
    if wi.z <= COS_EPS {
        return None;
    }
    Some(BsdfSample {
        wi,
        weight: albedo,
        pdf: wi.z * FRAC_1_PI,
        delta: false,
        eta: 1.0,
    })
}
