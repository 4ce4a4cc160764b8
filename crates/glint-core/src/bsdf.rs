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

use crate::microfacet::{gauss_legendre, Ggx};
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
    Plastic { diffuse: Vec3, eta: f32, alpha: f32 },
    /// glTF 2.0 metallic-roughness (spec Appendix B) with KHR_materials_transmission; alpha = perceptual_roughness^2,
    /// clamped to at least PRINCIPLED_MIN_ALPHA.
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
    let f = fresnel.eval(c) * (g.d(wm) * g.g(wo, wi) / (4.0 * wo.z));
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
    let weight = fresnel.eval(c) * (g.g(wo, wi) / g.g1(wo));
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
        let f = g.d(wm) * g.g(wo, wi) * r / (4.0 * co.abs());
        let pdf = g.pdf_visible(wo, wm) / (4.0 * dwo.abs()) * r;
        (f, pdf)
    } else {
        let denom = (dwi + dwo / etap) * (dwi + dwo / etap);
        if denom <= 0.0 {
            return (0.0, 0.0);
        }
        let f = g.d(wm) * t * g.g(wo, wi) * (dwi * dwo).abs() / (denom * co.abs()) / (etap * etap);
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
        Some((wi, g.g(wo, wi) / g.g1(wo), pdf, 1.0))
    } else {
        let (wi, etap) = refract(wo, wm, eta)?;
        if wi.z * wo.z >= 0.0 || wi.z.abs() < COS_EPS {
            return None;
        }
        let dwi = wi.dot(wm);
        let denom = (dwi + dwo / etap) * (dwi + dwo / etap);
        let pdf = pvis * dwi.abs() / denom * t;
        Some((wi, g.g(wo, wi) / g.g1(wo) / (etap * etap), pdf, etap))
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

/// The table for (eta, alpha), computed once (tens of ms) and cached process-wide. The cache is
/// bounded (cleared past 1024 entries), so textured roughness stays correct, only slower.
fn plastic_table(eta: f32, alpha: f32) -> Arc<PlasticTable> {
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
        if map.len() >= 1024 {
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
        // Pick the component with u1, then reuse the remapped u1 inside it.
        let wi = if u1 < w[0] {
            unflip(reflect(up, g.sample_visible(up, u2)))
        } else if u1 < w[0] + w[1] {
            let u = ((u1 - w[0]) / w[1]).min(1.0 - f32::EPSILON);
            let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            if u < gltf_spec_prob(base, f0, up) {
                unflip(reflect(up, g.sample_visible(up, u2)))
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
