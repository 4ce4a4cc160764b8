//! Plastic (Mitsuba 3 `plastic` / `roughplastic`): a diffuse base under a smooth or GGX
//! dielectric coat, with Mitsuba's precomputed rough-coat transmittance table. Upper
//! hemisphere only: the dispatcher mirrors wo's hemisphere up.

use super::fresnel::{fresnel_dielectric, fresnel_diffuse_reflectance};
use super::microfacet::{gauss_legendre, Ggx};
use super::{mean, refract, sample_cosine_hemisphere, BsdfSample, COS_EPS, SMOOTH_ALPHA};
use crate::math::reflect;
use glam::Vec3;
use std::cell::RefCell;
use std::collections::HashMap;
use std::f32::consts::FRAC_1_PI;
use std::sync::{Arc, Mutex, OnceLock};

/// A sample of the plastic seen from `wo` (upper hemisphere): u1 picks the coat's lobe or
/// the diffuse base, u2 the direction.
pub(super) fn sample(diffuse: Vec3, eta: f32, alpha: f32, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<BsdfSample> {
    if wo.z <= COS_EPS {
        return None;
    }
    let sw = plastic_sampling_weight(diffuse);
    let wi = if alpha < SMOOTH_ALPHA {
        let fi = fresnel_dielectric(wo.z, eta).0;
        let p_spec = plastic_spec_prob(fi, sw);
        if u1 < p_spec {
            return Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                weight: Vec3::splat(fi / p_spec),
                pdf: p_spec,
                delta: true,
                eta: 1.0,
            });
        }
        sample_cosine_hemisphere(u2)
    } else {
        let t_i = plastic_table(eta, alpha).transmittance(wo.z);
        if u1 < plastic_spec_prob(1.0 - t_i, sw) {
            reflect(-wo, Ggx::new(alpha).sample_visible(wo, u2))
        } else {
            sample_cosine_hemisphere(u2)
        }
    };
    let (f, pdf) = plastic_eval_pdf(diffuse, eta, alpha, wo, wi);
    if pdf <= 0.0 {
        return None;
    }
    Some(BsdfSample {
        wi,
        weight: f / pdf,
        pdf,
        delta: false,
        eta: 1.0,
    })
}

/// Mitsuba's roughplastic precomputation for one (eta, alpha): the rough coat's transmittance
/// from outside as a function of cos θ (64 entries, linear in cos) and the internal diffuse reflectance.
#[derive(Debug)]
pub(super) struct PlasticTable {
    pub(super) ext_t: [f32; 64],
    pub(super) int_r: f32,
}

impl PlasticTable {
    /// Linear interpolation in cos θ exactly as Mitsuba's `lerp_gather`.
    #[inline]
    pub(super) fn transmittance(&self, cos: f32) -> f32 {
        let x = cos.clamp(0.0, 1.0) * 63.0;
        let i = (x as usize).min(62);
        let w = x - i as f32;
        self.ext_t[i] * (1.0 - w) + self.ext_t[i + 1] * w
    }
}

/// Mitsuba's smith_g1 with its orientation test.
#[inline]
fn g1_oriented(g: Ggx, v: Vec3, m: Vec3) -> f32 {
    if v.dot(m) * v.z <= 0.0 {
        0.0
    } else {
        g.g1(v)
    }
}

/// Gauss-Legendre quadrature over the visible-normal sampler's unit square (Mitsuba's scheme).
fn vndf_quadrature(g: Ggx, wi: Vec3, eta: f32, f: impl Fn(Vec3, Vec3, f32) -> f32) -> f32 {
    let res = if eta > 1.0 { 32 } else { 128 };
    let (x, w) = gauss_legendre(res);
    let mut acc = 0.0f64;
    for (xa, wa) in x.iter().zip(&w) {
        for (xb, wb) in x.iter().zip(&w) {
            let u = [(xa * 0.5 + 0.5) as f32, (xb * 0.5 + 0.5) as f32];
            let m = g.sample_visible(wi, u);
            acc += f(wi, m, eta) as f64 * wa * wb;
        }
    }
    (acc * 0.25) as f32
}

/// Energy through a rough dielectric interface from outside at wi (Mitsuba `eval_transmittance`).
fn rough_transmittance(g: Ggx, wi: Vec3, eta: f32) -> f32 {
    vndf_quadrature(g, wi, eta, |wi, m, eta| {
        let r = fresnel_dielectric(wi.dot(m), eta).0;
        match refract(wi, m, eta) {
            Some((wt, _)) if wt.z * wi.z < 0.0 => g1_oriented(g, wt, m) * (1.0 - r),
            _ => 0.0,
        }
    })
}

/// Energy reflected by a rough dielectric interface at wi (Mitsuba `eval_reflectance`).
fn rough_reflectance(g: Ggx, wi: Vec3, eta: f32) -> f32 {
    vndf_quadrature(g, wi, eta, |wi, m, eta| {
        let wr = reflect(-wi, m);
        if wr.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        g1_oriented(g, wr, m) * fresnel_dielectric(wi.dot(m), eta).0
    })
}

impl PlasticTable {
    pub(super) fn compute(eta: f32, alpha: f32) -> PlasticTable {
        let g = Ggx::new(alpha);
        let mut ext_t = [0.0f32; 64];
        let mut int_r = 0.0f64;
        for (i, t) in ext_t.iter_mut().enumerate() {
            let mu = (i as f32 / 63.0).max(1e-6);
            let wi = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
            *t = rough_transmittance(g, wi, eta);
            int_r += (rough_reflectance(g, wi, 1.0 / eta) * mu) as f64;
        }
        PlasticTable {
            ext_t,
            int_r: (int_r / 64.0 * 2.0) as f32,
        }
    }
}

type TableKey = (u32, u32);

/// The table for (eta, alpha), computed once (~0.1 s in release: 64 x (32^2 + 128^2) quadrature points, as Mitsuba)
/// and cached process-wide. The table's alpha is rounded to a multiple of 1/1024 (the coat's own lobe keeps the exact
/// alpha; the transmittance changes by ~1e-5 over such a step), so textured roughness needs at most ~1000 tables per
/// eta. The cache is bounded (cleared past 4096 entries).
pub(super) fn plastic_table(eta: f32, alpha: f32) -> Arc<PlasticTable> {
    let alpha = ((alpha * 1024.0).round() / 1024.0).max(SMOOTH_ALPHA);
    thread_local! {
        static RECENT: RefCell<Vec<(TableKey, Arc<PlasticTable>)>> = const { RefCell::new(Vec::new()) };
    }
    static CACHE: OnceLock<Mutex<HashMap<TableKey, Arc<PlasticTable>>>> = OnceLock::new();
    let key = (eta.to_bits(), alpha.to_bits());
    if let Some(t) = RECENT.with(|r| r.borrow().iter().find(|(k, _)| *k == key).map(|(_, t)| t.clone())) {
        return t;
    }
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let found = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&key).cloned();
    let table = found.unwrap_or_else(|| {
        let t = Arc::new(PlasticTable::compute(eta, alpha));
        let mut map = cache.lock().unwrap_or_else(|e| e.into_inner());
        if map.len() >= 4096 {
            map.clear();
        }
        map.entry(key).or_insert(t).clone()
    });
    RECENT.with(|r| {
        let mut r = r.borrow_mut();
        if r.len() >= 8 {
            r.remove(0);
        }
        r.push((key, table.clone()));
    });
    table
}

/// The rough coat's table for (eta, alpha), as [`plastic_eval_pdf`] reads it: the
/// transmittance from outside at cos θ = i / 63 (64 entries, interpolated linearly) and the
/// internal diffuse reflectance. Public so that the GPU kernel reads the very same table
/// (computed once here, not re-derived there).
pub fn rough_plastic_table(eta: f32, alpha: f32) -> ([f32; 64], f32) {
    let t = plastic_table(eta, alpha);
    (t.ext_t, t.int_r)
}

/// Mitsuba's lobe-selection probability for the specular part, given the coat reflectance estimate
/// `spec` (F for smooth, 1 - T for rough) and the sampling weight s_mean / (d_mean + s_mean).
#[inline]
pub(super) fn plastic_spec_prob(spec: f32, weight: f32) -> f32 {
    let ps = spec * weight;
    let pd = (1.0 - spec) * (1.0 - weight);
    if ps + pd > 0.0 {
        ps / (ps + pd)
    } else {
        0.0
    }
}

/// Mitsuba's specular_sampling_weight with no specular_reflectance (s_mean = 1). Mitsuba uses the
/// mean of the diffuse *texture*; glint only sees the value at the point, so it uses its mean.
#[inline]
pub(super) fn plastic_sampling_weight(diffuse: Vec3) -> f32 {
    1.0 / (mean(diffuse) + 1.0)
}

/// Non-delta part of the plastic: (f |cos_i|, pdf), wo and wi upper.
pub(super) fn plastic_eval_pdf(diffuse: Vec3, eta: f32, alpha: f32, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
    if wo.z <= COS_EPS || wi.z <= COS_EPS {
        return (Vec3::ZERO, 0.0);
    }
    let sw = plastic_sampling_weight(diffuse);
    let inv_eta2 = 1.0 / (eta * eta);
    if alpha < SMOOTH_ALPHA {
        let fi = fresnel_dielectric(wo.z, eta).0;
        let fo = fresnel_dielectric(wi.z, eta).0;
        let fdr_int = fresnel_diffuse_reflectance(1.0 / eta);
        let f = diffuse / (1.0 - fdr_int) * (wi.z * FRAC_1_PI * inv_eta2 * (1.0 - fi) * (1.0 - fo));
        let pdf = (1.0 - plastic_spec_prob(fi, sw)) * wi.z * FRAC_1_PI;
        (f, pdf)
    } else {
        let table = plastic_table(eta, alpha);
        let g = Ggx::new(alpha);
        let t_i = table.transmittance(wo.z);
        let t_o = table.transmittance(wi.z);
        let p_spec = plastic_spec_prob(1.0 - t_i, sw);
        let h = (wo + wi).normalize_or_zero();
        if h == Vec3::ZERO {
            return (Vec3::ZERO, 0.0);
        }
        let d = g.d(h);
        let fr = fresnel_dielectric(wo.dot(h), eta).0;
        let g1o = g1_oriented(g, wo, h);
        let spec = fr * d * g1o * g1_oriented(g, wi, h) / (4.0 * wo.z);
        let diff = diffuse / (1.0 - table.int_r) * (FRAC_1_PI * inv_eta2 * wi.z * t_i * t_o);
        let pdf = p_spec * d * g1o / (4.0 * wo.z) + (1.0 - p_spec) * wi.z * FRAC_1_PI;
        (diff + Vec3::splat(spec), pdf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plastic_table_is_sane() {
        // Smooth-ish coat: the table's transmittance approaches 1 - F, internal reflectance approaches Fdr(1/eta).
        let t = PlasticTable::compute(1.5, 0.01);
        for mu in [0.2f32, 0.5, 1.0] {
            let expect = 1.0 - fresnel_dielectric(mu, 1.5).0;
            assert!(
                (t.transmittance(mu) - expect).abs() < 0.01,
                "{mu}: {} vs {expect}",
                t.transmittance(mu)
            );
        }
        assert!(
            (t.int_r - fresnel_diffuse_reflectance(1.0 / 1.5)).abs() < 0.02,
            "{}",
            t.int_r
        );
        // A rough coat: values in (0, 1), and the cache returns the same table.
        let r = plastic_table(1.5, 0.5);
        assert!(r.ext_t.iter().all(|&t| t > 0.0 && t < 1.0), "{:?}", r.ext_t);
        assert!(r.int_r > 0.0 && r.int_r < 1.0);
        assert!(Arc::ptr_eq(&r, &plastic_table(1.5, 0.5)));
    }
}
