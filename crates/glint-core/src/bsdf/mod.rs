//! BSDFs: the scattering models of glint's materials, evaluated at one surface point.
//!
//! Everything here works in the local shading frame ([`Frame`]): the shading normal is +Z and both
//! directions point away from the surface, `wo` towards the viewer (the direction the path came
//! from), `wi` towards the light (the direction being sampled). [`Bsdf::eval`] returns
//! f(wo, wi) |cos θi|; [`Bsdf::sample`] returns the throughput weight f |cos θi| / pdf directly.
//!
//! Sidedness: `Diffuse`, `Conductor`, `Plastic` and the opaque lobes of `Principled` are two-sided:
//! when `wo` is below the surface both directions are mirrored (z -> -z) into the upper hemisphere,
//! so they reflect on whichever side the viewer is (the integrator decides one-sidedness itself).
//! They reflect only: `wi` must be on the side of `wo`. `Dielectric` (and the transmission lobe of
//! `Principled`) uses the true sides: below the surface is the inside, where the relative IOR is
//! 1/eta.
//!
//! Delta lobes: alpha below [`SMOOTH_ALPHA`] means a perfectly smooth, delta lobe. Delta lobes are
//! never returned by `eval`/`pdf`; `sample` returns them with `delta = true`, `pdf` = the discrete
//! probability of having picked that lobe, and `weight` = (lobe's reflectance or transmittance) /
//! that probability.
//!
//! References (formulas re-derived, not copied): pbrt-v4 (`ConductorBxDF`, `DielectricBxDF`,
//! `TrowbridgeReitzDistribution`, `FrComplex`), Walter et al. 2007, Mitsuba 3 `plastic.cpp` /
//! `roughplastic.cpp` / `microfacet.h` (`eval_transmittance`, `eval_reflectance`) and `fresnel.h`
//! (`fresnel_diffuse_reflectance`), the glTF 2.0 specification Appendix B and
//! KHR_materials_transmission.

mod conductor;
mod dielectric;
mod diffuse;
pub mod fresnel;
pub mod microfacet;
#[cfg(test)]
mod mitsuba_reference;
mod plastic;
mod principled;
#[cfg(test)]
mod tests;

pub(crate) use crate::sampling::warps::sample_cosine_hemisphere;
pub use fresnel::{
    conductor_preset, fresnel_conductor, fresnel_dielectric, fresnel_diffuse_reflectance, fresnel_schlick,
    fresnel_schlick_f32, ConductorFresnel, CONDUCTOR_PRESETS,
};
use glam::Vec3;
pub use plastic::rough_plastic_table;

/// alpha below this is treated as perfectly smooth (a delta lobe). GGX with smaller alpha is too
/// peaked for f32 (D ~ 1 / (pi alpha^2)).
pub const SMOOTH_ALPHA: f32 = 1e-4;
/// `Principled` clamps alpha to at least this (it is never a delta BSDF).
pub const PRINCIPLED_MIN_ALPHA: f32 = 1e-3;
/// Cosines closer to 0 than this count as grazing: no scattering there (guards 1/cos).
const COS_EPS: f32 = 1e-6;

/// Orthonormal shading frame; local coordinates have the normal on +Z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// A frame around unit `n` (s, t arbitrary but continuous except at n.z = 0's sign flip):
    /// the branchless construction of Duff et al. 2017, "Building an Orthonormal Basis, Revisited".
    #[inline]
    pub fn from_normal(n: Vec3) -> Frame {
        let (s, t) = crate::math::orthonormal_basis(n);
        Frame { s, t, n }
    }

    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

// ---------------------------------------------------------------------------------------------
// The BSDF
// ---------------------------------------------------------------------------------------------

/// A BSDF with its parameters already evaluated at one surface point (textures looked up). Small and Copy.
/// Directions are in the local frame (normal +Z), both point AWAY from the surface: wo towards the viewer, wi towards the light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Absorbs everything (emitter surfaces, one-sided backs).
    Black,
    /// Lambertian reflection: f = albedo / pi, on the side of wo only (never transmits).
    Diffuse { albedo: Vec3 },
    /// Conductor: alpha = GGX roughness alpha (0 = perfectly smooth, a delta lobe). tint multiplies the Fresnel reflectance.
    Conductor {
        fresnel: ConductorFresnel,
        tint: Vec3,
        alpha: f32,
    },
    /// Dielectric interface (glass). eta = n_inside / n_outside, where "outside" is the +Z side (the side the geometric
    /// normal points to). alpha as above. tint multiplies both reflection and transmission.
    /// Transmission carries radiance, so it is scaled by 1/eta'^2 (eta' = n on wi's side / n on wo's side).
    Dielectric { eta: f32, tint: Vec3, alpha: f32 },
    /// Plastic (Mitsuba 3 `plastic` / `roughplastic`, nonlinear = false, no specular_reflectance): a diffuse base under a
    /// dielectric coat of relative IOR eta; the coat's lobe is a delta if alpha < SMOOTH_ALPHA, GGX otherwise.
    /// As Mitsuba: smooth diffuse = diffuse / (1 - Fdr(1/eta)) (1 - F_i)(1 - F_o) cos / (pi eta^2) with the Fdr fits;
    /// rough: the coat lobe F(wo.h) D G1(wo) G1(wi) / (4 cos_o) (Mitsuba's uncorrelated G, not the height-correlated
    /// one) and diffuse / (1 - R_int) t(cos_o) t(cos_i) cos / (pi eta^2) from Mitsuba's precomputed rough transmittance
    /// table and internal reflectance; lobe selection prob_spec ∝ F_i (or 1 - t_i) * w, prob_diffuse ∝ (1 - F_i) (1 - w)
    /// with w = 1 / (mean(diffuse) + 1). Mitsuba's distribution must be set to "ggx" (its default is beckmann) to compare.
    /// Mitsuba computes w from the texture's mean; glint sees one texel and uses its mean, so sampling (not the
    /// expected image) differs for textured diffuse.
    Plastic { diffuse: Vec3, eta: f32, alpha: f32 },
    /// glTF 2.0 metallic-roughness (spec Appendix B) with KHR_materials_transmission; alpha = perceptual_roughness^2,
    /// clamped to at least PRINCIPLED_MIN_ALPHA (so never a delta). The mixture, weights summing to 1:
    /// - metallic: GGX conductor, Schlick F(|V.H|) with f0 = base_color (two-sided);
    /// - (1 - metallic)(1 - transmission): fresnel_mix(eta) = F D G / (4 cos cos) + (1 - F) base_color / pi, Schlick
    ///   F(|V.H|) with f0 = ((eta - 1) / (eta + 1))^2 (two-sided). As in the spec (and the glTF Sample Viewer) this
    ///   is not energy conserving at grazing view: up to 1.42x for a white base at 86 degrees, alpha 0.05;
    /// - (1 - metallic) transmission: the rough `Dielectric` with this eta (exact dielectric Fresnel, true sides),
    ///   its transmission tinted by base_color (specular_btdf * baseColor), its reflection untinted.
    ///
    /// `sample` picks the component with probability equal to its weight and returns eval/pdf of the whole mixture.
    Principled {
        base_color: Vec3,
        metallic: f32,
        alpha: f32,
        transmission: f32,
        eta: f32,
    },
}

/// What [`Bsdf::sample`] returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Local, unit.
    pub wi: Vec3,
    /// f(wo, wi) * |cos theta_i| / pdf: what the path throughput is multiplied by. For transmission this includes the
    /// radiance scale 1/eta^2 (see `eta`).
    pub weight: Vec3,
    /// Solid-angle pdf of wi; for a delta lobe, the discrete probability of picking that lobe.
    pub pdf: f32,
    /// True if wi came from a delta (perfectly specular) lobe: the integrator must not do MIS with light sampling for it.
    pub delta: bool,
    /// For a transmitted sample, eta = n(wi's side) / n(wo's side) (pbrt-v4's `etap`: the `eta` of the Bsdf when wo is
    /// outside, 1/eta from inside); 1 for reflection. `weight` already contains the 1/eta^2 radiance scale; an
    /// integrator that wants Russian roulette on an unscaled throughput keeps `eta_scale *= eta * eta` (pbrt's etaScale)
    /// and tests `throughput * eta_scale`.
    pub eta: f32,
}

#[inline]
pub(super) fn mirror_z(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

/// Refraction of `w` (pointing away from the surface) through the microfacet normal `m` of an
/// interface with relative IOR `eta` (n on the side m points to is 1, the other side eta).
/// Returns (wt, etap) with etap = n(wt's side) / n(w's side), or None under total internal reflection.
#[inline]
pub(super) fn refract(w: Vec3, m: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let mut cos_i = w.dot(m);
    let (mut eta, mut n) = (eta, m);
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
        n = -m;
    }
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    Some((crate::math::refract(-w, n, eta, cos_t), eta))
}

#[inline]
pub(super) fn mean(v: Vec3) -> f32 {
    (v.x + v.y + v.z) / 3.0
}

#[inline]
pub(super) fn finite_or_zero(v: Vec3) -> Vec3 {
    if v.is_finite() {
        v
    } else {
        Vec3::ZERO
    }
}

#[inline]
pub(super) fn finite_or_zero_f32(v: f32) -> f32 {
    if v.is_finite() {
        v.max(0.0)
    } else {
        0.0
    }
}

/// Mirrors (wo, wi) into wo's hemisphere: the view of a two-sided reflective lobe.
#[inline]
pub(super) fn to_upper(wo: Vec3, wi: Vec3) -> (Vec3, Vec3) {
    if wo.z < 0.0 {
        (mirror_z(wo), mirror_z(wi))
    } else {
        (wo, wi)
    }
}

impl Bsdf {
    /// f(wo, wi) * |cos theta_i| and the pdf with which [`Bsdf::sample`] returns wi (non-delta part,
    /// including lobe-selection probabilities). Delta lobes contribute nothing to either.
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        let (f, pdf) = match *self {
            Bsdf::Black => (Vec3::ZERO, 0.0),
            Bsdf::Diffuse { albedo } => {
                let (o, i) = to_upper(wo, wi);
                diffuse::eval_pdf(albedo, o, i)
            }
            Bsdf::Conductor { fresnel, tint, alpha } => {
                let (o, i) = to_upper(wo, wi);
                conductor::eval_pdf(&fresnel, tint, alpha, o, i)
            }
            Bsdf::Dielectric { eta, tint, alpha } => dielectric::eval_pdf(eta, tint, alpha, wo, wi),
            Bsdf::Plastic { diffuse, eta, alpha } => {
                let (o, i) = to_upper(wo, wi);
                plastic::plastic_eval_pdf(diffuse, eta, alpha, o, i)
            }
            Bsdf::Principled { .. } => self.principled_eval_pdf(wo, wi),
        };
        (finite_or_zero(f), finite_or_zero_f32(pdf))
    }

    /// f(wo, wi) * |cos theta_i|. Zero for delta lobes (they can only be sampled).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        self.eval_pdf(wo, wi).0
    }

    /// Solid-angle pdf with which sample() would return wi (non-delta part only, including the lobe-selection probability).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.eval_pdf(wo, wi).1
    }

    /// u1 picks a lobe / Fresnel branch, u2 drives the direction. None if the sample is invalid (absorbed, below the
    /// horizon, grazing).
    pub fn sample(&self, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<BsdfSample> {
        let s = self.sample_inner(wo, u1, u2)?;
        let ok = s.wi.is_finite() && s.weight.is_finite() && s.pdf.is_finite() && s.pdf > 0.0 && s.eta.is_finite();
        ok.then_some(s)
    }

    fn sample_inner(&self, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<BsdfSample> {
        // The two-sided lobes sample in wo's hemisphere; their sample is mirrored back below.
        let flip = wo.z < 0.0;
        let up = if flip { mirror_z(wo) } else { wo };
        let upper = match *self {
            Bsdf::Black => None,
            Bsdf::Diffuse { albedo } => diffuse::sample(albedo, up, u2),
            Bsdf::Conductor { fresnel, tint, alpha } => conductor::sample(&fresnel, tint, alpha, up, u2),
            Bsdf::Plastic { diffuse, eta, alpha } => plastic::sample(diffuse, eta, alpha, up, u1, u2),
            Bsdf::Dielectric { eta, tint, alpha } => return dielectric::sample(eta, tint, alpha, wo, u1, u2),
            Bsdf::Principled { .. } => return self.principled_sample(wo, u1, u2),
        }?;
        let wi = if flip { mirror_z(upper.wi) } else { upper.wi };
        Some(BsdfSample { wi, ..upper })
    }

    /// True when every lobe is a delta (smooth conductor/dielectric): light sampling is pointless.
    /// False for `Black` (it has no lobes; check [`Bsdf::has_non_delta`] too).
    pub fn is_delta(&self) -> bool {
        match *self {
            Bsdf::Conductor { alpha, .. } | Bsdf::Dielectric { alpha, .. } => alpha < SMOOTH_ALPHA,
            _ => false,
        }
    }

    /// True if any lobe is non-delta (light sampling is useful). False for `Black`.
    pub fn has_non_delta(&self) -> bool {
        !matches!(self, Bsdf::Black) && !self.is_delta()
    }

    /// An albedo estimate for auxiliary (denoiser) images: the colour at normal incidence.
    pub fn albedo(&self) -> Vec3 {
        match *self {
            Bsdf::Black => Vec3::ZERO,
            Bsdf::Diffuse { albedo } => albedo,
            Bsdf::Conductor { fresnel, tint, .. } => fresnel.eval(1.0) * tint,
            Bsdf::Dielectric { tint, .. } => tint,
            Bsdf::Plastic { diffuse, .. } => diffuse,
            Bsdf::Principled { base_color, .. } => base_color,
        }
    }
}
