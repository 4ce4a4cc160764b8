//! Fresnel reflectance: dielectric (exact, unpolarised), conductor (exact, complex IOR in
//! f64), Schlick's approximation, the diffuse (hemispherical) reflectance fits, the
//! [`ConductorFresnel`] a conductor lobe carries, and named conductor presets.

use glam::Vec3;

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
        fresnel_dielectric_outside(-cos_i, 1.0 / eta)
    } else {
        fresnel_dielectric_outside(cos_i, eta)
    }
}

/// Unpolarised Fresnel reflectance of a smooth dielectric interface, from the side the
/// light comes from (the core of [`fresnel_dielectric`], which takes signed cosines).
/// `cos_i` is the cosine between the incident direction (reversed) and the normal on the
/// side the light comes from; `eta` is n_transmitted / n_incident.
/// Returns (reflectance, cos_t), with reflectance 1 under total internal reflection.
#[inline]
pub fn fresnel_dielectric_outside(cos_i: f32, eta: f32) -> (f32, f32) {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (0.5 * (r_parl * r_parl + r_perp * r_perp), cos_t)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::microfacet::gauss_legendre;
    use crate::math::refract;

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
    fn fresnel_normal_incidence() {
        // ((n1 - n2) / (n1 + n2))^2 = (0.5 / 2.5)^2 = 0.04 for glass.
        let (f, cos_t) = fresnel_dielectric_outside(1.0, 1.5);
        assert!((f - 0.04).abs() < 1e-6, "{f}");
        assert!((cos_t - 1.0).abs() < 1e-6);
        // The same from inside.
        assert!((fresnel_dielectric_outside(1.0, 1.0 / 1.5).0 - 0.04).abs() < 1e-6);
    }

    #[test]
    fn fresnel_grazing_and_matched() {
        assert!(fresnel_dielectric_outside(1e-4, 1.5).0 > 0.99);
        assert!(
            fresnel_dielectric_outside(0.7, 1.0).0 < 1e-12,
            "no interface, no reflection"
        );
    }

    #[test]
    fn brewster_angle_kills_parallel_polarisation() {
        // At Brewster's angle, tan(theta) = eta, only the perpendicular term remains.
        let eta: f32 = 1.5;
        let theta = eta.atan();
        let (f, cos_t) = fresnel_dielectric_outside(theta.cos(), eta);
        let cos_i = theta.cos();
        let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
        assert!((f - 0.5 * r_perp * r_perp).abs() < 1e-6);
    }

    #[test]
    fn total_internal_reflection_past_critical_angle() {
        let eta = 1.0 / 1.5;
        let critical = (1.0f32 / 1.5).asin();
        assert_eq!(fresnel_dielectric_outside((critical + 0.01).cos(), eta).0, 1.0);
        assert!(fresnel_dielectric_outside((critical - 0.01).cos(), eta).0 < 1.0);
    }

    #[test]
    fn snell_law_holds() {
        let eta: f32 = 1.5;
        let theta_i: f32 = 0.6;
        let d = Vec3::new(theta_i.sin(), -theta_i.cos(), 0.0);
        let (_, cos_t) = fresnel_dielectric_outside(theta_i.cos(), eta);
        let t = refract(d, Vec3::Y, eta, cos_t);
        let sin_t = t.x;
        assert!((theta_i.sin() - eta * sin_t).abs() < 1e-6, "n1 sin i = n2 sin t");
        assert!(t.y < 0.0 && (t.length() - 1.0).abs() < 1e-6);
    }
}
