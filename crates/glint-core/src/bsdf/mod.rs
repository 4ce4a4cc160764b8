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

pub mod microfacet;

use crate::bsdf::microfacet::{gauss_legendre, Ggx};
use glam::Vec3;
use std::cell::RefCell;
use std::collections::HashMap;
use std::f32::consts::{FRAC_1_PI, PI};
use std::sync::{Arc, Mutex, OnceLock};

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
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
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
// Fresnel
// ---------------------------------------------------------------------------------------------

/// Unpolarised Fresnel reflectance of a dielectric interface with relative IOR `eta` =
/// n_inside / n_outside, where outside is the +Z side.
///
/// `cos_i` is signed: cos_i >= 0 means incidence from outside; cos_i < 0 means incidence from the
/// inside, handled as incidence at |cos_i| with relative IOR 1/eta (as pbrt-v4's `FrDielectric`).
/// Returns (R, cos_t) where cos_t = |cos θt| >= 0 is the magnitude of the transmitted cosine
/// (0 with R = 1 under total internal reflection).
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> (f32, f32) {
    if cos_i < 0.0 {
        crate::material::fresnel_dielectric(-cos_i, 1.0 / eta)
    } else {
        crate::material::fresnel_dielectric(cos_i, eta)
    }
}

/// Exact unpolarised Fresnel reflectance of a conductor with complex relative IOR eta + i k per
/// channel, at incidence cosine `cos_i` (clamped to [0, 1]). Computed in f64 complex arithmetic:
/// R = (|r_s|^2 + |r_p|^2) / 2 with cos θt from Snell's law in the complex plane.
pub fn fresnel_conductor(cos_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    Vec3::new(
        fr_complex(cos_i, eta.x, k.x),
        fr_complex(cos_i, eta.y, k.y),
        fr_complex(cos_i, eta.z, k.z),
    )
}

/// Schlick's approximation F = f0 + (1 - f0) (1 - cos)^5, cos clamped to [0, 1].
#[inline]
pub fn fresnel_schlick(f0: Vec3, cos_i: f32) -> Vec3 {
    let m = 1.0 - cos_i.clamp(0.0, 1.0);
    let m2 = m * m;
    f0 + (Vec3::ONE - f0) * (m2 * m2 * m)
}

/// Scalar Schlick.
#[inline]
pub fn fresnel_schlick_f32(f0: f32, cos_i: f32) -> f32 {
    let m = 1.0 - cos_i.clamp(0.0, 1.0);
    let m2 = m * m;
    f0 + (1.0 - f0) * (m2 * m2 * m)
}

/// Hemispherical average of the dielectric Fresnel reflectance (cosine-weighted, "diffuse Fresnel
/// reflectance") seen from the side where the relative IOR is `eta`. The polynomial fits Mitsuba 3
/// uses: Egan & Hilgeman 1973 for eta < 1, d'Eon & Irving 2011 otherwise.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636 * inv + (eta * (eta * -1.4399 + 0.7099) + 0.6681)
    } else {
        // Horner in 1/eta: c0 + x (c1 + x (c2 + ...)).
        let c = [0.919317f32, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        let mut r = c[5];
        for &ci in c[..5].iter().rev() {
            r = r * inv + ci;
        }
        r
    }
}

#[derive(Clone, Copy)]
struct C64 {
    re: f64,
    im: f64,
}

impl C64 {
    fn new(re: f64, im: f64) -> C64 {
        C64 { re, im }
    }
    fn add(self, o: C64) -> C64 {
        C64::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: C64) -> C64 {
        C64::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: C64) -> C64 {
        C64::new(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)
    }
    fn scale(self, s: f64) -> C64 {
        C64::new(self.re * s, self.im * s)
    }
    fn norm(self) -> f64 {
        self.re * self.re + self.im * self.im
    }
    fn div(self, o: C64) -> C64 {
        let d = o.norm();
        C64::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    /// Principal square root.
    fn sqrt(self) -> C64 {
        let r = self.norm().sqrt();
        let re = (0.5 * (r + self.re)).max(0.0).sqrt();
        let im = (0.5 * (r - self.re)).max(0.0).sqrt();
        C64::new(re, if self.im < 0.0 { -im } else { im })
    }
}

fn fr_complex(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = cos_i.clamp(0.0, 1.0) as f64;
    let e = C64::new(eta as f64, k as f64);
    if e.norm() == 0.0 {
        return 1.0;
    }
    let sin2_i = 1.0 - c * c;
    let sin2_t = C64::new(sin2_i, 0.0).div(e.mul(e));
    let cos_t = C64::new(1.0, 0.0).sub(sin2_t).sqrt();
    let ec = e.scale(c);
    let r_parl = ec.sub(cos_t).div(ec.add(cos_t));
    let ect = e.mul(cos_t);
    let ci = C64::new(c, 0.0);
    let r_perp = ci.sub(ect).div(ci.add(ect));
    let r = 0.5 * (r_parl.norm() + r_perp.norm());
    if r.is_finite() {
        r.clamp(0.0, 1.0) as f32
    } else {
        1.0
    }
}

/// Fresnel model of a conductor-like lobe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConductorFresnel {
    /// Exact unpolarised Fresnel of a conductor with complex IOR eta + i k (per RGB channel), relative to the outside medium.
    Complex { eta: Vec3, k: Vec3 },
    /// Schlick's approximation with normal-incidence reflectance f0 (glTF metals).
    Schlick { f0: Vec3 },
    /// Reflectance 1 at every angle (an ideal mirror).
    One,
}

impl ConductorFresnel {
    /// Reflectance at incidence cosine `cos_i` (>= 0).
    #[inline]
    pub fn eval(&self, cos_i: f32) -> Vec3 {
        match *self {
            ConductorFresnel::Complex { eta, k } => fresnel_conductor(cos_i, eta, k),
            ConductorFresnel::Schlick { f0 } => fresnel_schlick(f0, cos_i),
            ConductorFresnel::One => Vec3::ONE,
        }
    }
}

/// Names accepted by [`conductor_preset`] (case-insensitive).
pub const CONDUCTOR_PRESETS: &[&str] = &[
    "gold",
    "Au",
    "copper",
    "Cu",
    "silver",
    "Ag",
    "aluminium",
    "aluminum",
    "Al",
];

/// RGB (eta, k) of a named conductor. The values are the measured spectral complex IORs shipped
/// with Mitsuba / pbrt, integrated against the linear sRGB primaries (the RGB table also used by
/// yocto-gl and Tungsten).
pub fn conductor_preset(name: &str) -> Option<(Vec3, Vec3)> {
    match name.to_ascii_lowercase().as_str() {
        "gold" | "au" => Some((
            Vec3::new(0.143_118_96, 0.374_957_04, 1.442_478_6),
            Vec3::new(3.983_160_4, 2.385_720_7, 1.603_215_3),
        )),
        "copper" | "cu" => Some((
            Vec3::new(0.200_437_7, 0.924_033_4, 1.102_212),
            Vec3::new(3.912_948_5, 2.452_847_7, 2.142_188),
        )),
        "silver" | "ag" => Some((
            Vec3::new(0.155_264_65, 0.116_723_3, 0.138_380_7),
            Vec3::new(4.828_343_3, 3.122_246, 2.146_950_4),
        )),
        "aluminium" | "aluminum" | "al" => Some((
            Vec3::new(1.657_46, 0.880_369, 0.521_228_7),
            Vec3::new(9.223_869, 6.269_523, 4.837_001),
        )),
        _ => None,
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
fn mirror_z(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, -v.z)
}

/// Specular reflection of `w` about the normal `m`.
#[inline]
fn reflect(w: Vec3, m: Vec3) -> Vec3 {
    -w + m * (2.0 * w.dot(m))
}

/// Refraction of `w` (pointing away from the surface) through the microfacet normal `m` of an
/// interface with relative IOR `eta` (n on the side m points to is 1, the other side eta).
/// Returns (wt, etap) with etap = n(wt's side) / n(w's side), or None under total internal reflection.
#[inline]
fn refract(w: Vec3, m: Vec3, eta: f32) -> Option<(Vec3, f32)> {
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
    let wt = -w / eta + n * (cos_i / eta - cos_t);
    Some((wt.normalize_or_zero(), eta))
}

/// Cosine-weighted hemisphere (concentric disk mapping, Shirley & Chiu); pdf = z / pi.
#[inline]
fn sample_cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let a = 2.0 * u[0] - 1.0;
    let b = 2.0 * u[1] - 1.0;
    let (r, phi) = if a == 0.0 && b == 0.0 {
        (0.0, 0.0)
    } else if a.abs() > b.abs() {
        (a, PI / 4.0 * (b / a))
    } else {
        (b, PI / 2.0 - PI / 4.0 * (a / b))
    };
    let x = r * phi.cos();
    let y = r * phi.sin();
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    Vec3::new(x, y, z)
}

#[inline]
fn mean(v: Vec3) -> f32 {
    (v.x + v.y + v.z) / 3.0
}

#[inline]
fn finite_or_zero(v: Vec3) -> Vec3 {
    if v.is_finite() {
        v
    } else {
        Vec3::ZERO
    }
}

#[inline]
fn finite_or_zero_f32(v: f32) -> f32 {
    if v.is_finite() {
        v.max(0.0)
    } else {
        0.0
    }
}

/// Mirrors (wo, wi) into wo's hemisphere: the view of a two-sided reflective lobe.
#[inline]
fn to_upper(wo: Vec3, wi: Vec3) -> (Vec3, Vec3) {
    if wo.z < 0.0 {
        (mirror_z(wo), mirror_z(wi))
    } else {
        (wo, wi)
    }
}

// --- GGX conductor (upper hemisphere) ---------------------------------------------------------

fn conductor_eval_pdf(fresnel: &ConductorFresnel, g: Ggx, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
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
fn conductor_sample(fresnel: &ConductorFresnel, g: Ggx, wo: Vec3, u: [f32; 2]) -> Option<(Vec3, Vec3, f32)> {
    if wo.z <= COS_EPS {
        return None;
    }
    let wm = g.sample_visible(wo, u);
    let wi = reflect(wo, wm);
    if wi.z <= COS_EPS {
        return None;
    }
    let c = wo.dot(wm);
    let pdf = g.pdf_visible(wo, wm) / (4.0 * c);
    // f cos / pdf = F D G / (4 cos_o) / (G1(wo) D / (4 cos_o)) = F G / G1(wo).
    let weight = fresnel.eval(c) * (g.g_separable(wo, wi) / g.g1(wo));
    Some((wi, weight, pdf))
}

// --- Dielectric (true sides) -----------------------------------------------------------------

/// Rough dielectric (Walter et al. 2007, pbrt-v4's generalized half vector): (f |cos_i|, pdf), radiance transport.
fn rough_dielectric_eval_pdf(eta: f32, g: Ggx, wo: Vec3, wi: Vec3) -> (f32, f32) {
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
fn rough_dielectric_sample(eta: f32, g: Ggx, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<(Vec3, f32, f32, f32)> {
    if wo.z.abs() < COS_EPS {
        return None;
    }
    let wm = g.sample_visible(wo, u2);
    let dwo = wo.dot(wm);
    let r = fresnel_dielectric(dwo, eta).0;
    let t = 1.0 - r;
    let pvis = g.pdf_visible(wo, wm);
    if u1 < r {
        let wi = reflect(wo, wm);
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

// --- Plastic (upper hemisphere) ---------------------------------------------------------------

/// Mitsuba's roughplastic precomputation for one (eta, alpha): the rough coat's transmittance
/// from outside as a function of cos θ (64 entries, linear in cos) and the internal diffuse reflectance.
#[derive(Debug)]
struct PlasticTable {
    ext_t: [f32; 64],
    int_r: f32,
}

impl PlasticTable {
    /// Linear interpolation in cos θ exactly as Mitsuba's `lerp_gather`.
    #[inline]
    fn transmittance(&self, cos: f32) -> f32 {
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
        let wr = reflect(wi, m);
        if wr.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        g1_oriented(g, wr, m) * fresnel_dielectric(wi.dot(m), eta).0
    })
}

impl PlasticTable {
    fn compute(eta: f32, alpha: f32) -> PlasticTable {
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
fn plastic_table(eta: f32, alpha: f32) -> Arc<PlasticTable> {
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

/// Mitsuba's lobe-selection probability for the specular part, given the coat reflectance estimate
/// `spec` (F for smooth, 1 - T for rough) and the sampling weight s_mean / (d_mean + s_mean).
#[inline]
fn plastic_spec_prob(spec: f32, weight: f32) -> f32 {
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
fn plastic_sampling_weight(diffuse: Vec3) -> f32 {
    1.0 / (mean(diffuse) + 1.0)
}

/// Non-delta part of the plastic: (f |cos_i|, pdf), wo and wi upper.
fn plastic_eval_pdf(diffuse: Vec3, eta: f32, alpha: f32, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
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

// --- glTF (upper hemisphere for the opaque lobes) ---------------------------------------------

/// The glTF dielectric: fresnel_mix(ior, base = Lambert(base_color), layer = GGX specular), Schlick
/// Fresnel at |V.H| with f0 = ((eta - 1) / (eta + 1))^2.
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
    let spec = fr * g.d(h) * g.g(wo, wi) / (4.0 * wo.z);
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
    /// f(wo, wi) * |cos theta_i| and the pdf with which [`Bsdf::sample`] returns wi (non-delta part,
    /// including lobe-selection probabilities). Delta lobes contribute nothing to either.
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        let (f, pdf) = match *self {
            Bsdf::Black => (Vec3::ZERO, 0.0),
            Bsdf::Diffuse { albedo } => {
                let (o, i) = to_upper(wo, wi);
                if o.z <= COS_EPS || i.z <= COS_EPS {
                    (Vec3::ZERO, 0.0)
                } else {
                    (albedo * (i.z * FRAC_1_PI), i.z * FRAC_1_PI)
                }
            }
            Bsdf::Conductor { fresnel, tint, alpha } => {
                if alpha < SMOOTH_ALPHA {
                    (Vec3::ZERO, 0.0)
                } else {
                    let (o, i) = to_upper(wo, wi);
                    let (f, p) = conductor_eval_pdf(&fresnel, Ggx::new(alpha), o, i);
                    (f * tint, p)
                }
            }
            Bsdf::Dielectric { eta, tint, alpha } => {
                if alpha < SMOOTH_ALPHA {
                    (Vec3::ZERO, 0.0)
                } else {
                    let (f, p) = rough_dielectric_eval_pdf(eta, Ggx::new(alpha), wo, wi);
                    (tint * f, p)
                }
            }
            Bsdf::Plastic { diffuse, eta, alpha } => {
                let (o, i) = to_upper(wo, wi);
                plastic_eval_pdf(diffuse, eta, alpha, o, i)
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
        let flip = wo.z < 0.0;
        let up = if flip { mirror_z(wo) } else { wo };
        let unflip = |v: Vec3| if flip { mirror_z(v) } else { v };
        match *self {
            Bsdf::Black => None,
            Bsdf::Diffuse { albedo } => {
                if up.z <= COS_EPS {
                    return None;
                }
                let wi = sample_cosine_hemisphere(u2);
                if wi.z <= COS_EPS {
                    return None;
                }
                Some(BsdfSample {
                    wi: unflip(wi),
                    weight: albedo,
                    pdf: wi.z * FRAC_1_PI,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Conductor { fresnel, tint, alpha } => {
                if up.z <= COS_EPS {
                    return None;
                }
                if alpha < SMOOTH_ALPHA {
                    return Some(BsdfSample {
                        wi: unflip(Vec3::new(-up.x, -up.y, up.z)),
                        weight: fresnel.eval(up.z) * tint,
                        pdf: 1.0,
                        delta: true,
                        eta: 1.0,
                    });
                }
                let (wi, weight, pdf) = conductor_sample(&fresnel, Ggx::new(alpha), up, u2)?;
                Some(BsdfSample {
                    wi: unflip(wi),
                    weight: weight * tint,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Dielectric { eta, tint, alpha } => {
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
            Bsdf::Plastic { diffuse, eta, alpha } => {
                if up.z <= COS_EPS {
                    return None;
                }
                let sw = plastic_sampling_weight(diffuse);
                let wi = if alpha < SMOOTH_ALPHA {
                    let fi = fresnel_dielectric(up.z, eta).0;
                    let p_spec = plastic_spec_prob(fi, sw);
                    if u1 < p_spec {
                        return Some(BsdfSample {
                            wi: unflip(Vec3::new(-up.x, -up.y, up.z)),
                            weight: Vec3::splat(fi / p_spec),
                            pdf: p_spec,
                            delta: true,
                            eta: 1.0,
                        });
                    }
                    sample_cosine_hemisphere(u2)
                } else {
                    let t_i = plastic_table(eta, alpha).transmittance(up.z);
                    if u1 < plastic_spec_prob(1.0 - t_i, sw) {
                        reflect(up, Ggx::new(alpha).sample_visible(up, u2))
                    } else {
                        sample_cosine_hemisphere(u2)
                    }
                };
                let (f, pdf) = plastic_eval_pdf(diffuse, eta, alpha, up, wi);
                if pdf <= 0.0 {
                    return None;
                }
                Some(BsdfSample {
                    wi: unflip(wi),
                    weight: f / pdf,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Principled { .. } => self.principled_sample(wo, u1, u2),
        }
    }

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

    fn principled_eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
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

    fn principled_sample(&self, wo: Vec3, u1: f32, u2: [f32; 2]) -> Option<BsdfSample> {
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
            let wi = reflect(up, g.sample_visible(up, u2));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::microfacet::gauss_legendre;
    use crate::sampling::{sample_sphere, Rng};

    // ---- Statistics helpers -------------------------------------------------------------------

    fn ln_gamma(x: f64) -> f64 {
        // Lanczos (g = 7, n = 9).
        const C: [f64; 9] = [
            0.999_999_999_999_809_9,
            676.520_368_121_885_1,
            -1_259.139_216_722_402_8,
            771.323_428_777_653_1,
            -176.615_029_162_140_6,
            12.507_343_278_686_905,
            -0.138_571_095_265_720_12,
            9.984_369_578_019_572e-6,
            1.505_632_735_149_311_6e-7,
        ];
        if x < 0.5 {
            return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
        }
        let x = x - 1.0;
        let mut a = C[0];
        let t = x + 7.5;
        for (i, c) in C.iter().enumerate().skip(1) {
            a += c / (x + i as f64);
        }
        0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
    }

    /// Regularised upper incomplete gamma Q(a, x) = Γ(a, x) / Γ(a): series for x < a + 1, continued fraction otherwise.
    fn gamma_q(a: f64, x: f64) -> f64 {
        if x <= 0.0 {
            return 1.0;
        }
        let gln = ln_gamma(a);
        if x < a + 1.0 {
            let (mut ap, mut sum) = (a, 1.0 / a);
            let mut del = sum;
            for _ in 0..10_000 {
                ap += 1.0;
                del *= x / ap;
                sum += del;
                if del.abs() < sum.abs() * 1e-15 {
                    break;
                }
            }
            1.0 - sum * (-x + a * x.ln() - gln).exp()
        } else {
            // Modified Lentz.
            let tiny = 1e-300;
            let mut b = x + 1.0 - a;
            let mut c = 1.0 / tiny;
            let mut d = 1.0 / b;
            let mut h = d;
            for i in 1..10_000 {
                let an = -(i as f64) * (i as f64 - a);
                b += 2.0;
                d = an * d + b;
                if d.abs() < tiny {
                    d = tiny;
                }
                c = b + an / c;
                if c.abs() < tiny {
                    c = tiny;
                }
                d = 1.0 / d;
                let del = d * c;
                h *= del;
                if (del - 1.0).abs() < 1e-15 {
                    break;
                }
            }
            (-x + a * x.ln() - gln).exp() * h
        }
    }

    /// p-value of a chi-square statistic with `dof` degrees of freedom.
    fn chi2_p_value(chi2: f64, dof: f64) -> f64 {
        gamma_q(0.5 * dof, 0.5 * chi2)
    }

    #[test]
    fn chi2_p_value_known_values() {
        // Q(1, x) = exp(-x).
        for x in [0.1, 1.0, 5.0, 20.0] {
            assert!((gamma_q(1.0, x) - (-x).exp()).abs() < 1e-12);
        }
        // Upper 5% / 1% points of the chi-square distribution (tables).
        for (x, dof, p) in [
            (3.841_459, 1.0, 0.05),
            (18.307_038, 10.0, 0.05),
            (124.342_113, 100.0, 0.05),
            (6.634_897, 1.0, 0.01),
            (37.566_235, 20.0, 0.01),
            (9.341_818, 10.0, 0.5),
        ] {
            let got = chi2_p_value(x, dof);
            assert!((got - p).abs() < 1e-6, "chi2 {x} dof {dof}: {got} != {p}");
        }
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }

    // ---- Test material ------------------------------------------------------------------------

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    fn gold() -> ConductorFresnel {
        let (eta, k) = conductor_preset("gold").unwrap();
        ConductorFresnel::Complex { eta, k }
    }

    const ALPHAS: [f32; 4] = [0.0, 0.05, 0.3, 0.8];

    /// Every variant with several parameter sets.
    fn cases() -> Vec<(String, Bsdf)> {
        let mut v = vec![
            ("black".to_string(), Bsdf::Black),
            (
                "diffuse".into(),
                Bsdf::Diffuse {
                    albedo: Vec3::new(0.8, 0.5, 0.2),
                },
            ),
        ];
        for alpha in ALPHAS {
            v.push((
                format!("conductor one a={alpha}"),
                Bsdf::Conductor {
                    fresnel: ConductorFresnel::One,
                    tint: Vec3::ONE,
                    alpha,
                },
            ));
            v.push((
                format!("conductor gold a={alpha}"),
                Bsdf::Conductor {
                    fresnel: gold(),
                    tint: Vec3::new(1.0, 0.9, 0.8),
                    alpha,
                },
            ));
            v.push((
                format!("conductor schlick a={alpha}"),
                Bsdf::Conductor {
                    fresnel: ConductorFresnel::Schlick {
                        f0: Vec3::new(0.9, 0.6, 0.3),
                    },
                    tint: Vec3::ONE,
                    alpha,
                },
            ));
            for eta in [1.5, 1.0 / 1.5] {
                v.push((
                    format!("dielectric eta={eta} a={alpha}"),
                    Bsdf::Dielectric {
                        eta,
                        tint: Vec3::ONE,
                        alpha,
                    },
                ));
            }
            v.push((
                format!("plastic eta=1.5 a={alpha}"),
                Bsdf::Plastic {
                    diffuse: Vec3::new(0.5, 0.3, 0.8),
                    eta: 1.5,
                    alpha,
                },
            ));
        }
        v.push((
            "dielectric tinted eta=1.33 a=0.3".into(),
            Bsdf::Dielectric {
                eta: 1.33,
                tint: Vec3::new(0.9, 0.7, 0.5),
                alpha: 0.3,
            },
        ));
        v.push((
            "plastic eta=1/1.5 a=0.3".into(),
            Bsdf::Plastic {
                diffuse: Vec3::new(0.5, 0.3, 0.8),
                eta: 1.0 / 1.5,
                alpha: 0.3,
            },
        ));
        let base_color = Vec3::new(0.9, 0.5, 0.3);
        for (name, metallic, alpha, transmission) in [
            ("metal", 1.0, 0.3, 0.0),
            ("dielectric", 0.0, 0.05, 0.0),
            ("dielectric", 0.0, 0.3, 0.0),
            ("dielectric", 0.0, 0.8, 0.0),
            ("glass", 0.0, 0.3, 1.0),
            ("mix", 0.3, 0.3, 0.5),
            ("smoothest", 0.5, 0.0, 0.5),
        ] {
            v.push((
                format!("principled {name} m={metallic} a={alpha} tr={transmission}"),
                Bsdf::Principled {
                    base_color,
                    metallic,
                    alpha,
                    transmission,
                    eta: 1.5,
                },
            ));
        }
        v
    }

    /// Relative IOR on the side of `w` for BSDFs with true sides (n = 1 outside).
    fn side_ior(b: &Bsdf, w: Vec3) -> f32 {
        match *b {
            Bsdf::Dielectric { eta, .. } | Bsdf::Principled { eta, .. } if w.z < 0.0 => eta,
            _ => 1.0,
        }
    }

    // ---- 1. Reciprocity -----------------------------------------------------------------------

    #[test]
    fn reciprocity_all_variants() {
        let mut rng = Rng::new(11, 1);
        for (name, b) in cases() {
            let mut nonzero = 0;
            for i in 0..4000 {
                let wo = sample_sphere(rng.next_2d());
                // Half the pairs near the specular directions so that peaked lobes are exercised too.
                let wi = if i % 2 == 0 {
                    sample_sphere(rng.next_2d())
                } else {
                    match b.sample(wo, rng.next_f32(), rng.next_2d()) {
                        Some(s) if !s.delta => s.wi,
                        _ => sample_sphere(rng.next_2d()),
                    }
                };
                if wo.z.abs() < 1e-2 || wi.z.abs() < 1e-2 {
                    continue;
                }
                // f(wo, wi) n(wi)^2 == f(wi, wo) n(wo)^2 (plain reciprocity when both are on the same side).
                let a = b.eval(wo, wi) / wi.z.abs() * side_ior(&b, wi).powi(2);
                let c = b.eval(wi, wo) / wo.z.abs() * side_ior(&b, wo).powi(2);
                let scale = a.max(c).max_element();
                if scale > 1e-6 {
                    nonzero += 1;
                }
                // Transmission near the critical angle is ill-conditioned in f32 (1 - F ~ sqrt(cos - cos_c) there, and
                // the half vector carries rounding): a looser relative and a small absolute tolerance.
                let (rel, abs) = if wo.z * wi.z < 0.0 { (1e-2, 1e-5) } else { (2e-3, 1e-7) };
                assert!(
                    (a - c).abs().max_element() <= rel * scale + abs,
                    "{name}: wo {wo} wi {wi}: {a} vs {c}"
                );
            }
            let expect_nonzero = b.has_non_delta();
            assert_eq!(nonzero > 500, expect_nonzero, "{name}: {nonzero} nonzero pairs");
        }
    }

    // ---- 2. Energy ----------------------------------------------------------------------------

    /// Directional albedo ∫ f |cos| dwi from `n` samples, with transmitted energy counted (weights times eta'^2,
    /// undoing the radiance scale). Returns (mean, standard error of the mean of the max channel).
    fn albedo_of(b: &Bsdf, wo: Vec3, n: usize, seed: u64) -> (Vec3, f64) {
        let mut rng = Rng::new(seed, 7);
        let mut sum = glam::DVec3::ZERO;
        let mut sum2 = 0.0f64;
        for _ in 0..n {
            if let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) {
                let w = (s.weight * s.eta * s.eta).as_dvec3();
                sum += w;
                sum2 += w.max_element() * w.max_element();
            }
        }
        let m = sum / n as f64;
        let var = (sum2 / n as f64 - m.max_element().powi(2)).max(0.0);
        (m.as_vec3(), (var / n as f64).sqrt())
    }

    #[test]
    fn energy_directional_albedo_at_most_one() {
        for (name, b) in cases() {
            for (k, theta) in [0.05f32, 0.5, 1.0, 1.3, 1.5, 2.0, 2.8].into_iter().enumerate() {
                let wo = dir(theta, 0.7);
                let (a, se) = albedo_of(&b, wo, 20_000, 100 + k as u64);
                assert!(a.is_finite());
                // The one exception: glTF's fresnel_mix (spec Appendix B, as the glTF Sample Viewer renders it) weights
                // the Lambertian base by 1 - F(V.H), which gains energy at grazing view (white base: 1.17 at 75
                // degrees, 1.42 at 86 degrees for alpha 0.05; see rough_furnace_loss_measured). glint follows the spec.
                let gltf_opaque = matches!(b, Bsdf::Principled { metallic, transmission, .. } if metallic < 1.0 && transmission < 1.0);
                let limit = if gltf_opaque && wo.z < 0.5 { 1.5 } else { 1.0 };
                assert!(
                    a.max_element() as f64 <= limit + 4.0 * se + 2e-3,
                    "{name} theta {theta}: albedo {a} (se {se})"
                );
            }
        }
    }

    #[test]
    fn white_furnace_lossless_within_one_percent() {
        let mirror = |alpha| Bsdf::Conductor {
            fresnel: ConductorFresnel::One,
            tint: Vec3::ONE,
            alpha,
        };
        let glass = |eta, alpha| Bsdf::Dielectric {
            eta,
            tint: Vec3::ONE,
            alpha,
        };
        // (name, bsdf, largest theta_o tested). Smith microfacet lobes (single scattering) lose energy towards grazing,
        // so the rough ones are held to 1% only up to 57 degrees; see rough_furnace_loss_measured for the rest.
        let cases = [
            ("diffuse 1", Bsdf::Diffuse { albedo: Vec3::ONE }, 1.5),
            ("smooth mirror", mirror(0.0), 1.5),
            ("smooth glass 1.5", glass(1.5, 0.0), 1.5),
            ("smooth glass 1/1.5", glass(1.0 / 1.5, 0.0), 1.5),
            // Mitsuba's plastic is energy conserving up to its diffuse-Fresnel fits (diffuse = 1).
            (
                "smooth plastic white",
                Bsdf::Plastic {
                    diffuse: Vec3::ONE,
                    eta: 1.5,
                    alpha: 0.0,
                },
                1.5,
            ),
            ("rough mirror a=0.05", mirror(0.05), 1.0),
            ("rough glass 1.5 a=0.05", glass(1.5, 0.05), 1.0),
            ("rough glass 1/1.5 a=0.05", glass(1.0 / 1.5, 0.05), 1.0),
        ];
        for (name, b, max_theta) in cases {
            for theta in [0.0f32, 0.5, 1.0, 1.2, 1.5] {
                if theta > max_theta {
                    continue;
                }
                for wo in [dir(theta, 0.3), -dir(theta, 0.3)] {
                    let (a, se) = albedo_of(&b, wo, 100_000, 5);
                    let err = (a - Vec3::ONE).abs().max_element();
                    assert!(err < 0.01, "{name} wo {wo}: albedo {a} (se {se})");
                }
            }
        }
    }

    /// Measured single-scattering energy (directional albedo, energy of transmission counted) of the rough lobes with
    /// tint / base colour 1. Smith microfacets without multiple scattering lose energy, most at high roughness; these
    /// are the measured values, pinned (±0.015) so that a change shows. Run with --nocapture to print the table.
    /// Columns: theta_o = 0, 0.5, 1.0, 1.3, 1.5 rad.
    ///
    /// alpha 0.05: mirror .998 .997 .993 .977 .888 | glass 1.5 .9997 .9995 .998 .990 .916 | glass 1/1.5 .998 .997 .992 .975 .880
    ///             plastic .957 .957 .957 .956 .895 | glTF dielectric .999 .999 1.017 1.173 1.421
    /// alpha 0.3:  mirror .877 .867 .822 .807 .855 | glass 1.5 .989 .983 .952 .900 .838 | glass 1/1.5 .900 .875 .785 .746 .740
    ///             plastic .692 .689 .673 .650 .621 | glTF dielectric .996 .994 1.003 1.040 1.098
    /// alpha 0.8:  mirror .427 .445 .501 .573 .658 | glass 1.5 .926 .899 .776 .625 .475 | glass 1/1.5 .534 .541 .520 .448 .435
    ///             plastic .400 .389 .342 .285 .231 | glTF dielectric .977 .978 .981 .988 1.008
    /// (Conductor and glass use Mitsuba's separable G1 G1; the glTF dielectric the height-correlated G.)
    ///
    /// Plastic's loss is Mitsuba's roughplastic model itself (its rough transmittance and internal reflectance tables
    /// include the Smith masking losses, and its internal reflectance is Mitsuba's 64-point mean); the glTF dielectric's
    /// gain at grazing is the spec's fresnel_mix. The glTF glass (transmission 1) equals the rough glass 1.5 column.
    #[test]
    fn rough_furnace_loss_measured() {
        let thetas = [0.0f32, 0.5, 1.0, 1.3, 1.5];
        #[rustfmt::skip]
        let pinned: [(f32, [[f32; 5]; 5]); 3] = [
            (0.05, [[0.9976, 0.9971, 0.9931, 0.9768, 0.8881], [0.9997, 0.9995, 0.9984, 0.9904, 0.9158],
                    [0.9976, 0.9968, 0.9917, 0.9751, 0.8803], [0.9570, 0.9571, 0.9570, 0.9564, 0.8951],
                    [0.9993, 0.9993, 1.0166, 1.1725, 1.4213]]),
            (0.3, [[0.8774, 0.8667, 0.8219, 0.8065, 0.8549], [0.9894, 0.9830, 0.9523, 0.8999, 0.8378],
                   [0.8996, 0.8745, 0.7845, 0.7458, 0.7398], [0.6916, 0.6885, 0.6731, 0.6497, 0.6213],
                   [0.9955, 0.9944, 1.0030, 1.0398, 1.0983]]),
            (0.8, [[0.4270, 0.4452, 0.5014, 0.5733, 0.6576], [0.9264, 0.8993, 0.7762, 0.6250, 0.4751],
                   [0.5338, 0.5414, 0.5198, 0.4477, 0.4349], [0.4000, 0.3894, 0.3418, 0.2854, 0.2307],
                   [0.9771, 0.9781, 0.9808, 0.9875, 1.0078]]),
        ];
        let mut report = String::new();
        for (alpha, expect) in pinned {
            let lobes = [
                (
                    "mirror",
                    Bsdf::Conductor {
                        fresnel: ConductorFresnel::One,
                        tint: Vec3::ONE,
                        alpha,
                    },
                ),
                (
                    "glass 1.5",
                    Bsdf::Dielectric {
                        eta: 1.5,
                        tint: Vec3::ONE,
                        alpha,
                    },
                ),
                (
                    "glass 1/1.5",
                    Bsdf::Dielectric {
                        eta: 1.0 / 1.5,
                        tint: Vec3::ONE,
                        alpha,
                    },
                ),
                (
                    "plastic white",
                    Bsdf::Plastic {
                        diffuse: Vec3::ONE,
                        eta: 1.5,
                        alpha,
                    },
                ),
                (
                    "gltf dielectric white",
                    Bsdf::Principled {
                        base_color: Vec3::ONE,
                        metallic: 0.0,
                        alpha,
                        transmission: 0.0,
                        eta: 1.5,
                    },
                ),
            ];
            for ((name, b), expect) in lobes.into_iter().zip(expect) {
                report += &format!("alpha {alpha} {name:>22}:");
                for (k, theta) in thetas.into_iter().enumerate() {
                    let (e, _) = albedo_of(&b, dir(theta, 0.0), 100_000, 40 + k as u64);
                    report += &format!(" {:.4}", e.x);
                    assert!(
                        (e.x - expect[k]).abs() < 0.015,
                        "alpha {alpha} {name} theta {theta}: {}",
                        e.x
                    );
                    if name != "gltf dielectric white" {
                        assert!(e.x < 1.003, "{name}: gains energy");
                    }
                }
                report += "\n";
            }
            // glTF glass with white base is the plain rough dielectric.
            let gltf_glass = Bsdf::Principled {
                base_color: Vec3::ONE,
                metallic: 0.0,
                alpha,
                transmission: 1.0,
                eta: 1.5,
            };
            let (e, _) = albedo_of(&gltf_glass, dir(0.5, 0.0), 100_000, 41);
            assert!((e.x - expect[1][1]).abs() < 0.015, "gltf glass alpha {alpha}: {}", e.x);
        }
        println!("furnace (theta_o = {thetas:?} rad):\n{report}");
    }

    /// At low roughness the rough lobes reproduce the smooth Fresnel: checks the Fresnel argument (wo.wm), tints and
    /// the reflect/refract split of the microfacet lobes against the exact smooth values.
    #[test]
    fn rough_lobes_tend_to_smooth_fresnel() {
        let (eta, k) = conductor_preset("gold").unwrap();
        let tint = Vec3::new(1.0, 0.8, 0.6);
        let base = Vec3::new(0.9, 0.6, 0.3);
        for theta in [0.2f32, 0.6, 1.0] {
            let wo = dir(theta, 0.5);
            let gold = Bsdf::Conductor {
                fresnel: ConductorFresnel::Complex { eta, k },
                tint,
                alpha: 0.01,
            };
            let (a, _) = albedo_of(&gold, wo, 20_000, 9);
            let expect = fresnel_conductor(wo.z, eta, k) * tint;
            assert!((a - expect).abs().max_element() < 0.01, "gold {theta}: {a} vs {expect}");
            let metal = Bsdf::Principled {
                base_color: base,
                metallic: 1.0,
                alpha: 0.0001,
                transmission: 0.0,
                eta: 1.5,
            };
            let (a, _) = albedo_of(&metal, wo, 20_000, 9);
            let expect = fresnel_schlick(base, wo.z);
            assert!(
                (a - expect).abs().max_element() < 0.01,
                "gltf metal {theta}: {a} vs {expect}"
            );
            for (eta, wo) in [(1.5f32, wo), (1.5, -wo), (1.0 / 1.33, wo)] {
                let glass = Bsdf::Dielectric { eta, tint, alpha: 0.01 };
                let mut rng = Rng::new(10, 10);
                let (mut refl, n) = (Vec3::ZERO, 20_000);
                for _ in 0..n {
                    if let Some(s) = glass.sample(wo, rng.next_f32(), rng.next_2d()) {
                        if s.wi.z * wo.z > 0.0 {
                            refl += s.weight;
                        }
                    }
                }
                let r = refl / n as f32;
                let expect = tint * fresnel_dielectric(wo.z, eta).0;
                assert!(
                    (r - expect).abs().max_element() < 0.01,
                    "glass {eta} {wo}: R {r} vs {expect}"
                );
            }
        }
    }

    #[test]
    fn smooth_dielectric_r_plus_t_is_one() {
        for eta in [1.5f32, 1.0 / 1.5, 2.4] {
            for theta in [0.0f32, 0.3, 0.7, 1.0, 1.4] {
                for wo in [dir(theta, 1.0), -dir(theta, 1.0)] {
                    let b = Bsdf::Dielectric {
                        eta,
                        tint: Vec3::ONE,
                        alpha: 0.0,
                    };
                    let r = fresnel_dielectric(wo.z, eta).0;
                    let mut rng = Rng::new(3, 3);
                    let n = 20_000;
                    let mut reflected = 0;
                    for _ in 0..n {
                        let s = b.sample(wo, rng.next_f32(), rng.next_2d()).unwrap();
                        assert!(s.delta);
                        let energy = s.weight.x * s.eta * s.eta;
                        assert!((energy - 1.0).abs() < 1e-5, "{energy}");
                        if s.wi.z * wo.z > 0.0 {
                            reflected += 1;
                            assert!((s.pdf - r).abs() < 1e-6);
                            assert_eq!(s.eta, 1.0);
                        } else {
                            assert!((s.pdf - (1.0 - r)).abs() < 1e-6);
                            // Snell: n_o sin_o = n_i sin_i.
                            let sin_o = (1.0 - wo.z * wo.z).sqrt();
                            let sin_i = (1.0 - s.wi.z * s.wi.z).sqrt();
                            assert!((sin_o - s.eta * sin_i).abs() < 1e-4);
                        }
                    }
                    // The delta lobes are picked with the probabilities they report.
                    let f = reflected as f32 / n as f32;
                    let sigma = (r * (1.0 - r) / n as f32).sqrt();
                    assert!((f - r).abs() <= 4.0 * sigma + 1e-6, "eta {eta} wo {wo}: {f} vs R {r}");
                }
            }
        }
    }

    // ---- 3 & 4. pdf integral and chi-square ---------------------------------------------------

    const COS_BINS: usize = 20;
    const PHI_BINS: usize = 40;
    const CHI2_SAMPLES: usize = 1_000_000;

    /// ∫∫ f over the (cos θ, φ) rectangle, adaptive 3x3 Gauss-Legendre cubature.
    fn cubature(f: &dyn Fn(f64, f64) -> f64, c0: f64, c1: f64, p0: f64, p1: f64, tol: f64, depth: u32) -> f64 {
        let gl3 = |c0: f64, c1: f64, p0: f64, p1: f64| {
            let x = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
            let w = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
            let mut s = 0.0;
            for i in 0..3 {
                for j in 0..3 {
                    let c = 0.5 * (c0 + c1) + 0.5 * (c1 - c0) * x[i];
                    let p = 0.5 * (p0 + p1) + 0.5 * (p1 - p0) * x[j];
                    s += w[i] * w[j] * f(c, p);
                }
            }
            s * 0.25 * (c1 - c0) * (p1 - p0)
        };
        let (cm, pm) = (0.5 * (c0 + c1), 0.5 * (p0 + p1));
        let whole = gl3(c0, c1, p0, p1);
        let parts = [(c0, cm, p0, pm), (cm, c1, p0, pm), (c0, cm, pm, p1), (cm, c1, pm, p1)];
        let split: f64 = parts.iter().map(|&(a, b, c, d)| gl3(a, b, c, d)).sum();
        if (whole - split).abs() <= tol || depth == 0 {
            return split;
        }
        parts
            .iter()
            .map(|&(a, b, c, d)| cubature(f, a, b, c, d, tol * 0.5, depth - 1))
            .sum()
    }

    fn sphere_dir(cos: f64, phi: f64) -> Vec3 {
        let s = (1.0 - cos * cos).max(0.0).sqrt();
        Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, cos as f32)
    }

    /// Probability mass of pdf() in each (cos θ, φ) bin.
    fn integrate_pdf_bins(b: &Bsdf, wo: Vec3) -> Vec<f64> {
        let f = |c: f64, p: f64| b.pdf(wo, sphere_dir(c, p)) as f64;
        let mut out = vec![0.0; COS_BINS * PHI_BINS];
        let dc = 2.0 / COS_BINS as f64;
        let dp = 2.0 * std::f64::consts::PI / PHI_BINS as f64;
        for i in 0..COS_BINS {
            for j in 0..PHI_BINS {
                let (c0, p0) = (-1.0 + i as f64 * dc, j as f64 * dp);
                // Start from a 4x4 split so narrow lobes are not missed, then refine adaptively.
                let mut s = 0.0;
                for a in 0..4 {
                    for k in 0..4 {
                        let (ca, pa) = (c0 + a as f64 * dc / 4.0, p0 + k as f64 * dp / 4.0);
                        s += cubature(&f, ca, ca + dc / 4.0, pa, pa + dp / 4.0, 1e-8, 7);
                    }
                }
                out[i * PHI_BINS + j] = s;
            }
        }
        out
    }

    struct Histogram {
        counts: Vec<f64>,
        /// Valid non-delta samples / all samples.
        non_delta: f64,
        delta: f64,
    }

    fn histogram(b: &Bsdf, wo: Vec3, seed: u64) -> Histogram {
        let mut rng = Rng::new(seed, 99);
        let mut counts = vec![0.0; COS_BINS * PHI_BINS];
        let (mut nd, mut d) = (0usize, 0usize);
        for _ in 0..CHI2_SAMPLES {
            let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) else {
                continue;
            };
            if s.delta {
                d += 1;
                continue;
            }
            nd += 1;
            let c = ((s.wi.z as f64 + 1.0) * 0.5 * COS_BINS as f64) as usize;
            let mut phi = (s.wi.y as f64).atan2(s.wi.x as f64);
            if phi < 0.0 {
                phi += 2.0 * std::f64::consts::PI;
            }
            let p = (phi / (2.0 * std::f64::consts::PI) * PHI_BINS as f64) as usize;
            counts[c.min(COS_BINS - 1) * PHI_BINS + p.min(PHI_BINS - 1)] += 1.0;
        }
        Histogram {
            counts,
            non_delta: nd as f64 / CHI2_SAMPLES as f64,
            delta: d as f64 / CHI2_SAMPLES as f64,
        }
    }

    /// Pearson chi-square of observed vs expected counts, cells with expected < 5 pooled (as Mitsuba's chi2).
    /// Returns (p-value, dof) or an error string.
    fn chi2_test(observed: &[f64], expected: &[f64]) -> Result<(f64, usize), String> {
        let mut idx: Vec<usize> = (0..observed.len()).collect();
        idx.sort_by(|&a, &b| expected[a].partial_cmp(&expected[b]).unwrap());
        let (mut pool_o, mut pool_e, mut chi2, mut cells) = (0.0, 0.0, 0.0, 0usize);
        for &i in &idx {
            let (o, e) = (observed[i], expected[i]);
            if e <= 0.0 && o > 0.0 {
                return Err(format!("{o} samples in a cell with expected count 0 (cell {i})"));
            }
            if e < 5.0 {
                pool_o += o;
                pool_e += e;
                if pool_e >= 5.0 {
                    chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
                    cells += 1;
                    pool_o = 0.0;
                    pool_e = 0.0;
                }
            } else {
                chi2 += (o - e) * (o - e) / e;
                cells += 1;
            }
        }
        if pool_e > 0.0 {
            // Fold the remainder into the statistic as one more cell.
            chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e.max(1.0);
            cells += 1;
        }
        if cells < 2 {
            return Err("too few cells".into());
        }
        Ok((chi2_p_value(chi2, (cells - 1) as f64), cells - 1))
    }

    /// (name, bsdf, wo) triples of the chi-square tests; the Bonferroni correction divides by their number.
    fn chi2_cases() -> Vec<(String, Bsdf, Vec3)> {
        let mut v = Vec::new();
        // Directions where neither the reflected nor the refracted lobe sits on a pole of the (cos θ, φ) grid.
        let w_a = dir(0.9, 0.4);
        let w_b = dir(1.35, 2.0);
        for (name, b) in cases() {
            // The conductor's Fresnel and tints scale the weight but not the distribution of directions:
            // one conductor per roughness is enough here.
            let same_distribution = matches!(b, Bsdf::Conductor { fresnel, .. } if fresnel != ConductorFresnel::One);
            if !b.has_non_delta() || same_distribution {
                continue;
            }
            v.push((name.clone(), b, w_a));
            let two_sided_or_glass = matches!(b, Bsdf::Dielectric { .. } | Bsdf::Principled { .. });
            if two_sided_or_glass {
                v.push((format!("{name} from below"), b, -w_a));
            } else {
                v.push((format!("{name} grazing"), b, w_b));
            }
        }
        v
    }

    fn run_chi2(filter: fn(&Bsdf) -> bool) {
        let all = chi2_cases();
        let significance = 0.01 / all.len() as f64;
        let mut ran = 0;
        for (k, (name, b, wo)) in all.iter().enumerate() {
            if !filter(b) {
                continue;
            }
            ran += 1;
            let mass = integrate_pdf_bins(b, *wo);
            let hist = histogram(b, *wo, 1000 + k as u64);
            let total: f64 = mass.iter().sum();
            // 3. The pdf integrates to the probability that sample() returns a valid non-delta sample.
            let sigma = (hist.non_delta * (1.0 - hist.non_delta) / CHI2_SAMPLES as f64).sqrt();
            assert!(
                (total - hist.non_delta).abs() < 5.0 * sigma + 2e-3,
                "{name}: ∫pdf = {total}, non-delta sample fraction {} (delta {})",
                hist.non_delta,
                hist.delta
            );
            let expected: Vec<f64> = mass.iter().map(|m| m * CHI2_SAMPLES as f64).collect();
            match chi2_test(&hist.counts, &expected) {
                Ok((p, dof)) => {
                    println!("chi2 {name} wo {wo}: p = {p:.4} (dof {dof}), ∫pdf = {total:.5}");
                    assert!(
                        p > significance,
                        "{name} wo {wo}: chi-square p = {p} < {significance} (dof {dof})"
                    );
                }
                Err(e) => panic!("{name} wo {wo}: {e}"),
            }
        }
        assert!(ran > 0);
    }

    #[test]
    fn chi2_diffuse_and_conductor() {
        run_chi2(|b| matches!(b, Bsdf::Diffuse { .. } | Bsdf::Conductor { .. }));
    }

    #[test]
    fn chi2_dielectric() {
        run_chi2(|b| matches!(b, Bsdf::Dielectric { .. }));
    }

    #[test]
    fn chi2_plastic() {
        run_chi2(|b| matches!(b, Bsdf::Plastic { .. }));
    }

    #[test]
    fn chi2_principled() {
        run_chi2(|b| matches!(b, Bsdf::Principled { .. }));
    }

    #[test]
    fn pdf_integrates_to_one_where_sampling_never_fails() {
        // Exact targets (not estimated from sample()): Lambert 1; smooth plastic 1 - P(specular).
        let wo = dir(0.9, 0.4);
        let total = |b: &Bsdf| integrate_pdf_bins(b, wo).iter().sum::<f64>();
        let d = total(&Bsdf::Diffuse {
            albedo: Vec3::splat(0.5),
        });
        assert!((d - 1.0).abs() < 1e-4, "{d}");
        let diffuse = Vec3::new(0.5, 0.3, 0.8);
        let p = Bsdf::Plastic {
            diffuse,
            eta: 1.5,
            alpha: 0.0,
        };
        let fi = fresnel_dielectric(wo.z, 1.5).0;
        let p_spec = plastic_spec_prob(fi, plastic_sampling_weight(diffuse));
        let t = total(&p);
        assert!((t - (1.0 - p_spec as f64)).abs() < 1e-4, "{t} vs {}", 1.0 - p_spec);
    }

    // ---- 5. sample() consistent with eval() / pdf() -------------------------------------------

    #[test]
    fn sample_weight_is_eval_over_pdf() {
        let mut rng = Rng::new(21, 5);
        for (name, b) in cases() {
            let mut checked = 0;
            for _ in 0..3000 {
                let wo = sample_sphere(rng.next_2d());
                let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) else {
                    continue;
                };
                assert!((s.wi.length() - 1.0).abs() < 1e-4, "{name}: |wi| = {}", s.wi.length());
                if s.delta {
                    // Delta lobes are invisible to eval / pdf.
                    if b.is_delta() {
                        assert_eq!(b.eval(wo, s.wi), Vec3::ZERO, "{name}");
                        assert_eq!(b.pdf(wo, s.wi), 0.0, "{name}");
                    }
                    continue;
                }
                let (f, pdf) = b.eval_pdf(wo, s.wi);
                assert!(pdf > 0.0, "{name}: sampled wi {} has pdf 0 (wo {wo})", s.wi);
                assert!(((s.pdf - pdf) / pdf).abs() < 2e-3, "{name}: pdf {} vs {pdf}", s.pdf);
                let w = f / pdf;
                let scale = w.max_element().max(1e-4);
                assert!(
                    (s.weight - w).abs().max_element() < 2e-3 * scale,
                    "{name}: weight {} vs eval/pdf {w} (wo {wo}, wi {})",
                    s.weight,
                    s.wi
                );
                // eta: 1 for reflection, eta' for transmission.
                if s.wi.z * wo.z > 0.0 {
                    assert_eq!(s.eta, 1.0);
                } else {
                    assert!((s.eta - side_ior(&b, s.wi) / side_ior(&b, wo)).abs() < 1e-5, "{name}");
                }
                checked += 1;
            }
            assert_eq!(checked > 100, b.has_non_delta(), "{name}: {checked} non-delta samples");
        }
    }

    #[test]
    fn delta_only_bsdfs_have_zero_eval_and_pdf() {
        let mut rng = Rng::new(8, 8);
        for (name, b) in cases() {
            if !b.is_delta() {
                continue;
            }
            assert!(!b.has_non_delta());
            for _ in 0..1000 {
                let wo = sample_sphere(rng.next_2d());
                let wi = sample_sphere(rng.next_2d());
                assert_eq!(b.eval(wo, wi), Vec3::ZERO, "{name}");
                assert_eq!(b.pdf(wo, wi), 0.0, "{name}");
                if let Some(s) = b.sample(wo, rng.next_f32(), rng.next_2d()) {
                    assert!(s.delta, "{name}");
                    assert_eq!(b.eval(wo, s.wi), Vec3::ZERO);
                }
            }
        }
        assert!(Bsdf::Conductor {
            fresnel: ConductorFresnel::One,
            tint: Vec3::ONE,
            alpha: 0.0
        }
        .is_delta());
        assert!(!Bsdf::Plastic {
            diffuse: Vec3::ONE,
            eta: 1.5,
            alpha: 0.0
        }
        .is_delta());
        assert!(Bsdf::Plastic {
            diffuse: Vec3::ONE,
            eta: 1.5,
            alpha: 0.0
        }
        .has_non_delta());
        assert!(!Bsdf::Black.has_non_delta() && !Bsdf::Black.is_delta());
        assert!(Bsdf::Black.sample(Vec3::Z, 0.5, [0.5, 0.5]).is_none());
    }

    #[test]
    fn never_nan_even_at_grazing_and_poles() {
        let special = [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            -Vec3::Y,
            Vec3::new(1.0, 0.0, 1e-8).normalize(),
            Vec3::new(0.0, 1.0, -1e-7).normalize(),
            dir(std::f32::consts::FRAC_PI_2 - 1e-4, 0.3),
            dir(std::f32::consts::FRAC_PI_2 + 1e-4, 0.3),
        ];
        let mut rng = Rng::new(4, 4);
        for (name, b) in cases() {
            for &wo in &special {
                for &wi in special.iter().chain([sample_sphere(rng.next_2d())].iter()) {
                    let (f, p) = b.eval_pdf(wo, wi);
                    assert!(f.is_finite() && p.is_finite() && p >= 0.0, "{name} {wo} {wi}");
                }
                for _ in 0..200 {
                    let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                    for u in [u, [0.0, 0.0, 0.0], [0.999_999_9, 0.999_999_9, 0.999_999_9]] {
                        if let Some(s) = b.sample(wo, u[0], [u[1], u[2]]) {
                            assert!(s.weight.is_finite() && s.wi.is_finite() && s.pdf > 0.0, "{name}");
                            assert!(s.weight.min_element() >= 0.0, "{name}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn two_sided_lobes_mirror_and_reflect_only() {
        let wo = dir(0.6, 0.2);
        let wi = dir(0.9, 2.5);
        for (name, b) in cases() {
            if matches!(
                b,
                Bsdf::Dielectric { .. }
                    | Bsdf::Principled {
                        transmission: 0.01..,
                        ..
                    }
            ) {
                continue;
            }
            let up = b.eval(wo, wi);
            let down = b.eval(mirror_z(wo), mirror_z(wi));
            assert!(
                (up - down).abs().max_element() <= 1e-6 * up.max_element().max(1.0),
                "{name}"
            );
            assert_eq!(b.eval(wo, mirror_z(wi)), Vec3::ZERO, "{name}: transmits");
            assert_eq!(b.pdf(wo, mirror_z(wi)), 0.0, "{name}");
        }
    }

    // ---- 6. Worked values ---------------------------------------------------------------------

    #[test]
    fn fresnel_worked_values() {
        // Conductor at normal incidence: ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2).
        for (eta, k) in [(0.2f32, 3.9f32), (1.5, 0.0), (2.0, 1.0), (0.14, 3.98)] {
            let r = fresnel_conductor(1.0, Vec3::splat(eta), Vec3::splat(k)).x;
            let expect = ((eta - 1.0).powi(2) + k * k) / ((eta + 1.0).powi(2) + k * k);
            assert!((r - expect).abs() < 1e-6, "{eta} {k}: {r} vs {expect}");
        }
        // k = 0: the dielectric formula at any angle; grazing: 1.
        for c in [0.1f32, 0.5, 0.9] {
            let a = fresnel_conductor(c, Vec3::splat(1.5), Vec3::ZERO).x;
            let b = fresnel_dielectric(c, 1.5).0;
            assert!((a - b).abs() < 1e-5, "{a} {b}");
        }
        assert!(fresnel_conductor(0.0, Vec3::splat(0.2), Vec3::splat(3.0)).x > 0.9999);
        // Gold is yellow: red reflects more than blue.
        let (eta, k) = conductor_preset("Au").unwrap();
        let f = fresnel_conductor(1.0, eta, k);
        assert!(f.x > 0.9 && f.z < 0.45, "{f}");
        // Dielectric: 0.04 at normal incidence for 1.5, from both sides; signed cosines invert eta.
        assert!((fresnel_dielectric(1.0, 1.5).0 - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(-1.0, 1.5).0 - 0.04).abs() < 1e-6);
        assert_eq!(fresnel_dielectric(-0.3, 1.5), fresnel_dielectric(0.3, 1.0 / 1.5));
        assert_eq!(
            fresnel_dielectric(-0.3, 1.5).0,
            1.0,
            "total internal reflection from inside"
        );
        // Schlick.
        assert_eq!(fresnel_schlick(Vec3::splat(0.04), 1.0), Vec3::splat(0.04));
        assert!(
            (fresnel_schlick(Vec3::splat(0.04), 0.0) - Vec3::ONE)
                .abs()
                .max_element()
                < 1e-6
        );
        assert!((fresnel_schlick_f32(0.04, 0.5) - (0.04 + 0.96 / 32.0)).abs() < 1e-6);
    }

    #[test]
    fn diffuse_fresnel_reflectance_matches_quadrature() {
        // Fdr(eta) = ∫ F(cos, eta) 2 cos dcos; the fits are good to ~1% for these etas.
        for eta in [1.33f32, 1.5, 1.0 / 1.5, 2.0] {
            let (x, w) = gauss_legendre(256);
            let q: f64 = x
                .iter()
                .zip(&w)
                .map(|(x, w)| {
                    let c = 0.5 * (x + 1.0);
                    0.5 * w * fresnel_dielectric(c as f32, eta).0 as f64 * 2.0 * c
                })
                .sum();
            let fit = fresnel_diffuse_reflectance(eta) as f64;
            assert!(
                (fit - q).abs() < 0.01 * q.max(0.05),
                "eta {eta}: fit {fit} quadrature {q}"
            );
        }
        // The reciprocity identity the plastic model relies on: 1 - Fdr(eta) = eta^2 (1 - Fdr(1/eta)).
        let eta = 1.5f32;
        let lhs = 1.0 - fresnel_diffuse_reflectance(eta);
        let rhs = eta * eta * (1.0 - fresnel_diffuse_reflectance(1.0 / eta));
        assert!((lhs - rhs).abs() < 0.01, "{lhs} {rhs}");
    }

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

    #[test]
    fn conductor_presets_case_insensitive() {
        for name in CONDUCTOR_PRESETS {
            assert!(conductor_preset(name).is_some(), "{name}");
            assert_eq!(conductor_preset(name), conductor_preset(&name.to_uppercase()));
        }
        assert_eq!(conductor_preset("GOLD"), conductor_preset("au"));
        assert_eq!(conductor_preset("aluminum"), conductor_preset("Aluminium"));
        assert!(conductor_preset("unobtainium").is_none());
    }

    #[test]
    fn frame_is_orthonormal_and_round_trips() {
        let mut rng = Rng::new(2, 2);
        for i in 0..1000 {
            let n = if i < 4 {
                [Vec3::Z, -Vec3::Z, Vec3::X, Vec3::new(0.0, 1e-7, -1.0).normalize()][i]
            } else {
                sample_sphere(rng.next_2d())
            };
            let f = Frame::from_normal(n);
            assert!((f.s.length() - 1.0).abs() < 1e-5 && (f.t.length() - 1.0).abs() < 1e-5);
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5 && f.t.dot(n).abs() < 1e-5);
            assert!((f.s.cross(f.t) - n).length() < 1e-4, "right-handed");
            let v = sample_sphere(rng.next_2d());
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
            assert!((f.to_local(n) - Vec3::Z).length() < 1e-5);
        }
    }

    #[test]
    fn albedo_estimates() {
        assert_eq!(
            Bsdf::Diffuse {
                albedo: Vec3::splat(0.3)
            }
            .albedo(),
            Vec3::splat(0.3)
        );
        assert_eq!(Bsdf::Black.albedo(), Vec3::ZERO);
        let c = Bsdf::Conductor {
            fresnel: ConductorFresnel::One,
            tint: Vec3::splat(0.5),
            alpha: 0.2,
        };
        assert_eq!(c.albedo(), Vec3::splat(0.5));
    }
}

/// Values of Mitsuba 3.9.1 (`scalar_rgb`, pip package `mitsuba`) for the same BSDFs and directions, generated by:
///
/// ```text
/// b = mi.load_dict({'type': 'roughplastic', 'distribution': 'ggx', 'alpha': 0.3, 'int_ior': 1.5, 'ext_ior': 1.0,
///                   'diffuse_reflectance': {'type': 'rgb', 'value': [0.5, 0.3, 0.8]}})   # and diffuse, plastic,
/// # roughconductor (eta/k = the gold preset as rgb), roughdielectric (int_ior 1.5), all ggx
/// si = mi.SurfaceInteraction3f(); si.n = [0, 0, 1]; si.sh_frame = mi.Frame3f(si.n); si.wi = wo
/// f, pdf = b.eval(mi.BSDFContext(), si, wi), b.pdf(mi.BSDFContext(), si, wi)
/// bs, w = b.sample(mi.BSDFContext(), si, 0.0, [0.5, 0.5])   # smooth plastic's delta lobe: "_delta" rows (pdf, weight)
/// ```
/// Rows: (bsdf, wo, wi, f cos, pdf). Mitsuba's si.wi is glint's wo; its eval's argument is glint's wi.
#[cfg(test)]
mod mitsuba_reference {
    use super::*;

    /// (bsdf, wo, wi, f cos, pdf).
    type Row = (&'static str, [f32; 3], [f32; 3], [f32; 3], f32);

    // Generated data: printed with 10 digits, more than f32 holds.
    #[rustfmt::skip]
    #[allow(clippy::excessive_precision)]
    const REF: &[Row] = &[
        ("diffuse", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [1.396715939e-01, 8.380296081e-02, 2.234745622e-01], 2.793431878e-01),
        ("diffuse", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [9.893229604e-02, 5.935938284e-02, 1.582916826e-01], 1.978645921e-01),
        ("diffuse", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [1.559824347e-01, 9.358946979e-02, 2.495719045e-01], 3.119648695e-01),
        ("diffuse", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [2.705110982e-02, 1.623066701e-02, 4.328177869e-02], 5.410221964e-02),
        ("diffuse", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [4.257375747e-02, 2.554425597e-02, 6.811801344e-02], 8.514751494e-02),
        ("diffuse", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [1.217284128e-01, 7.303705066e-02, 1.947654784e-01], 2.434568256e-01),
        ("plastic", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [1.416880637e-01, 8.501283824e-02, 2.267009020e-01], 2.590316534e-01),
        ("plastic", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [9.618960321e-02, 5.771376193e-02, 1.539033651e-01], 1.764347553e-01),
        ("plastic", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [1.392937303e-01, 8.357623965e-02, 2.228699774e-01], 2.316267788e-01),
        ("plastic", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [1.731514744e-02, 1.038908865e-02, 2.770423517e-02], 5.018176138e-02),
        ("plastic", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [1.734161749e-02, 1.040497050e-02, 2.774658799e-02], 2.868846431e-02),
        ("plastic", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [1.225553527e-01, 7.353320718e-02, 1.960885674e-01], 2.246180773e-01),
        ("plastic_delta", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [0.0, 0.0, 0.0], [5.520660877e-01, 5.520660877e-01, 5.520660877e-01], 7.271165401e-02),
        ("plastic_delta", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [0.0, 0.0, 0.0], [5.617243052e-01, 5.617243052e-01, 5.617243052e-01], 1.083055362e-01),
        ("plastic_delta", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [0.0, 0.0, 0.0], [6.061826944e-01, 6.061826944e-01, 6.061826944e-01], 2.575229108e-01),
        ("plastic_delta", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [0.0, 0.0, 0.0], [5.519999862e-01, 5.519999862e-01, 5.519999862e-01], 7.246395946e-02),
        ("plastic_delta", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [0.0, 0.0, 0.0], [7.723135948e-01, 7.723135948e-01, 7.723135948e-01], 6.630733609e-01),
        ("plastic_delta", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [0.0, 0.0, 0.0], [5.533138514e-01, 5.533138514e-01, 5.533138514e-01], 7.738026977e-02),
        ("roughplastic005", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [1.551364809e-01, 1.012600213e-01, 2.359511703e-01], 2.958720624e-01),
        ("roughplastic005", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [3.200403214e+00, 3.163911581e+00, 3.255140305e+00], 5.832580566e+00),
        ("roughplastic005", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [1.328499019e-01, 7.981902361e-02, 2.123962343e-01], 2.335129380e-01),
        ("roughplastic005", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [1.735805161e-02, 1.043571252e-02, 2.774155885e-02], 5.026152357e-02),
        ("roughplastic005", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [5.492452905e-02, 4.742289707e-02, 6.617698073e-02], 1.009179428e-01),
        ("roughplastic005", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [1.194166839e-01, 7.285433263e-02, 1.892602295e-01], 2.298626006e-01),
        ("roughplastic03", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [1.221045405e-01, 8.391155303e-02, 1.793940365e-01], 3.129951060e-01),
        ("roughplastic03", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [1.436128467e-01, 1.185100451e-01, 1.812670529e-01], 3.746397793e-01),
        ("roughplastic03", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [1.010385007e-01, 6.300941855e-02, 1.580821276e-01], 2.662989497e-01),
        ("roughplastic03", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [1.580341347e-02, 9.886069223e-03, 2.467943355e-02], 5.232417583e-02),
        ("roughplastic03", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [2.412493527e-01, 2.336916327e-01, 2.525859177e-01], 3.960772157e-01),
        ("roughplastic03", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [9.969757497e-02, 6.711909920e-02, 1.485652924e-01], 2.628710866e-01),
        ("roughplastic08", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [6.389561296e-02, 4.028102756e-02, 9.931748360e-02], 2.529705465e-01),
        ("roughplastic08", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [4.103638604e-02, 2.794663236e-02, 6.067101657e-02], 1.869243979e-01),
        ("roughplastic08", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [5.583895370e-02, 3.618358821e-02, 8.532200009e-02], 2.327073514e-01),
        ("roughplastic08", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [8.018978871e-03, 5.335672759e-03, 1.204393711e-02], 5.851667002e-02),
        ("roughplastic08", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [4.461947456e-02, 4.211968184e-02, 4.836916178e-02], 1.884510815e-01),
        ("roughplastic08", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [5.247982219e-02, 3.355487809e-02, 8.086723089e-02], 2.180844098e-01),
        ("roughconductor_rgb03", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [6.365162730e-01, 5.281733274e-01, 2.137971073e-01], 6.629148722e-01),
        ("roughconductor_rgb03", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [1.281500697e+00, 1.065039039e+00, 4.601605535e-01], 1.374939442e+00),
        ("roughconductor_rgb03", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [1.312117279e-01, 1.088558137e-01, 4.468669370e-02], 1.359485537e-01),
        ("roughconductor_rgb03", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [2.123298123e-02, 1.761605777e-02, 7.283489220e-03], 3.304752707e-02),
        ("roughconductor_rgb03", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [6.514701247e-01, 5.833786130e-01, 3.725086749e-01], 8.380780816e-01),
        ("roughconductor_rgb03", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [4.092815518e-01, 3.395508528e-01, 1.389548481e-01], 4.302715361e-01),
        ("roughdielectric03", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, 8.775825619e-01], [2.662204951e-02, 2.662204951e-02, 2.662204951e-02], 2.679963037e-02),
        ("roughdielectric03", [2.896294776e-01, 5.871080169e-02, 9.553364891e-01], [-4.655021413e-01, 1.147022385e-01, -8.775825619e-01], [1.264374405e-01, 1.264374405e-01, 1.264374405e-01], 2.863818407e-01),
        ("roughdielectric03", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, 6.216099683e-01], [8.085583150e-02, 8.085583150e-02, 8.085583150e-02], 8.364836127e-02),
        ("roughdielectric03", [7.214918620e-01, 3.050418666e-01, 6.216099683e-01], [-7.214918620e-01, -3.050418666e-01, -6.216099683e-01], [3.933314085e-01, 3.933314085e-01, 3.933314085e-01], 9.155608416e-01),
        ("roughdielectric03", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, 9.800665778e-01], [5.965783726e-03, 5.965783726e-03, 5.965783726e-03], 5.971294828e-03),
        ("roughdielectric03", [5.035828673e-01, 7.842838475e-01, 3.623577545e-01], [-1.966811468e-01, 2.803621756e-02, -9.800665778e-01], [0.000000000e+00, 0.000000000e+00, 0.000000000e+00], 0.000000000e+00),
        ("roughdielectric03", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, 1.699671429e-01], [1.010049018e-03, 1.010049018e-03, 1.010049018e-03], 1.518274308e-03),
        ("roughdielectric03", [4.997916927e-02, 0.000000000e+00, 9.987502604e-01], [-1.269697721e-01, 9.772358197e-01, -1.699671429e-01], [0.000000000e+00, 0.000000000e+00, 0.000000000e+00], 0.000000000e+00),
        ("roughdielectric03", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, 2.674988286e-01], [2.223550677e-01, 2.223550677e-01, 2.223550677e-01], 2.748677731e-01),
        ("roughdielectric03", [9.483749436e-01, 2.933667483e-01, 1.205027694e-01], [-9.514942152e-01, -1.519971548e-01, -2.674988286e-01], [4.234863818e-01, 4.234863818e-01, 4.234863818e-01], 1.177873850e+00),
        ("roughdielectric03", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, 7.648421873e-01], [1.825137623e-02, 1.825137623e-02, 1.825137623e-02], 1.853820682e-02),
        ("roughdielectric03", [5.646424734e-01, 0.000000000e+00, 8.253356149e-01], [-5.161108872e-01, 3.855463406e-01, -7.648421873e-01], [4.617950320e-02, 4.617950320e-02, 4.617950320e-02], 1.055367813e-01),
    ];

    fn bsdf(name: &str) -> Bsdf {
        let diffuse = Vec3::new(0.5, 0.3, 0.8);
        let (eta, k) = conductor_preset("gold").unwrap();
        match name {
            "diffuse" => Bsdf::Diffuse { albedo: diffuse },
            "plastic" | "plastic_delta" => Bsdf::Plastic {
                diffuse,
                eta: 1.5,
                alpha: 0.0,
            },
            "roughplastic005" => Bsdf::Plastic {
                diffuse,
                eta: 1.5,
                alpha: 0.05,
            },
            "roughplastic03" => Bsdf::Plastic {
                diffuse,
                eta: 1.5,
                alpha: 0.3,
            },
            "roughplastic08" => Bsdf::Plastic {
                diffuse,
                eta: 1.5,
                alpha: 0.8,
            },
            "roughconductor_rgb03" => Bsdf::Conductor {
                fresnel: ConductorFresnel::Complex { eta, k },
                tint: Vec3::ONE,
                alpha: 0.3,
            },
            "roughdielectric03" => Bsdf::Dielectric {
                eta: 1.5,
                tint: Vec3::ONE,
                alpha: 0.3,
            },
            _ => unreachable!("{name}"),
        }
    }

    fn rel(a: Vec3, b: Vec3) -> f32 {
        ((a - b).abs() / b.abs().max(Vec3::splat(1e-6))).max_element()
    }

    #[test]
    fn matches_mitsuba3() {
        for &(name, wo, wi, f, p) in REF {
            let b = bsdf(name);
            let (wo, wi, f) = (Vec3::from(wo), Vec3::from(wi), Vec3::from(f));
            if name.ends_with("_delta") {
                let s = b.sample(wo, 0.0, [0.5, 0.5]).unwrap();
                assert!(s.delta);
                assert!(
                    rel(s.weight, f) < 1e-5 && (s.pdf / p - 1.0).abs() < 1e-5,
                    "{name}: {s:?} vs {f} {p}"
                );
                continue;
            }
            let (g, q) = b.eval_pdf(wo, wi);
            let pdf_err = if p > 0.0 { (q / p - 1.0).abs() } else { q };
            match b {
                // Exactly Mitsuba's formulas.
                Bsdf::Diffuse { .. } | Bsdf::Plastic { alpha: 0.0, .. } => {
                    assert!(
                        rel(g, f) < 1e-5 && pdf_err < 1e-5,
                        "{name} {wo} {wi}: {g} {q} vs {f} {p}"
                    );
                }
                // Mitsuba's tables, recomputed (alpha rounded to 1/1024, glint's own visible-normal sampler in the
                // quadrature): f within 5e-4, pdf (its lobe probability uses the table) within 0.5%.
                Bsdf::Plastic { .. } => {
                    assert!(
                        rel(g, f) < 5e-4 && pdf_err < 5e-3,
                        "{name} {wo} {wi}: {g} {q} vs {f} {p}"
                    );
                }
                // Rough conductor and glass use Mitsuba's separable Smith G1 G1 (not pbrt-v4's
                // height-correlated form, which differs by up to ~9.5% at cos = 0.12, alpha 0.3),
                // so that glint's renders can be validated against Mitsuba's: same pdf, same f.
                _ => {
                    assert!(pdf_err < 1e-4, "{name} {wo} {wi}: pdf {q} vs {p}");
                    if f.max_element() > 0.0 {
                        assert!(rel(g, f) < 2e-4, "{name} {wo} {wi}: {g} vs {f}");
                    } else {
                        assert_eq!(g, Vec3::ZERO, "{name}");
                    }
                }
            }
        }
    }
}
