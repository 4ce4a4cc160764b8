//! The GGX (Trowbridge-Reitz) microfacet distribution, isotropic.
//!
//! Local frame: the macro-surface normal is +Z. Microfacet normals `wm` are unit vectors in the
//! upper hemisphere. Shadowing-masking is Smith's, from the GGX Lambda; the two-direction term
//! [`Ggx::g`] is the height-correlated form (pbrt-v4), [`Ggx::g_separable`] the uncorrelated
//! product G1 G1 (what Mitsuba 3's `MicrofacetDistribution::G` computes; glint's plastic uses it
//! to match Mitsuba's `roughplastic`).
//!
//! Visible-normal sampling is the spherical-cap construction of Dupuy & Benyoub 2023 ("Sampling
//! Visible GGX Normals with Spherical Caps"), which produces exactly the distribution of visible
//! normals of Heitz 2018: D_w(wm) = G1(w) max(0, w.wm) D(wm) / cos(w).

use glam::Vec3;
use std::f32::consts::PI;

/// Smallest alpha the distribution is evaluated with: below this D overflows f32 near the peak.
/// BSDFs treat alpha below [`crate::bsdf::SMOOTH_ALPHA`] as a delta lobe and never get here.
pub const MIN_ALPHA: f32 = 1e-4;

/// Isotropic GGX / Trowbridge-Reitz distribution with roughness `alpha` (= perceptual roughness^2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    pub alpha: f32,
}

impl Ggx {
    /// alpha is clamped to [`MIN_ALPHA`].
    #[inline]
    pub fn new(alpha: f32) -> Ggx {
        Ggx {
            alpha: alpha.max(MIN_ALPHA),
        }
    }

    /// Normal distribution D(wm) (per unit solid angle of wm; ∫ D cos θm dωm = 1). Zero below the horizon.
    #[inline]
    pub fn d(&self, wm: Vec3) -> f32 {
        if wm.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        // cos^4 (alpha^2 + tan^2)^2 / alpha^2 written without 1 - cos^2 cancellation.
        let t = wm.x * wm.x + wm.y * wm.y + a2 * wm.z * wm.z;
        if t <= 0.0 {
            return 0.0;
        }
        a2 / (PI * t * t)
    }

    /// Smith's Lambda(w) for GGX: (sqrt(1 + alpha^2 tan^2 θ) - 1) / 2. Symmetric in the sign of w.z;
    /// infinite at grazing (w.z == 0).
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let z2 = w.z * w.z;
        let s2 = w.x * w.x + w.y * w.y;
        if z2 <= 0.0 {
            return f32::INFINITY;
        }
        let a = self.alpha * self.alpha * s2 / z2;
        if !a.is_finite() {
            return f32::INFINITY;
        }
        // (sqrt(1 + a) - 1) / 2 without cancellation for small a.
        a / (2.0 * (1.0 + (1.0 + a).sqrt()))
    }

    /// Masking of one direction: G1(w) = 1 / (1 + Lambda(w)).
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated Smith masking-shadowing: 1 / (1 + Lambda(wo) + Lambda(wi)).
    #[inline]
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Uncorrelated Smith masking-shadowing G1(wo) G1(wi) (Mitsuba 3's `G`).
    #[inline]
    pub fn g_separable(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.g1(wo) * self.g1(wi)
    }

    /// Density of visible normals seen from `w` (per solid angle of wm):
    /// G1(w) max(0, w.wm) D(wm) / |cos w|. A `w` below the horizon is mirrored to the upper side first
    /// (as [`Ggx::sample_visible`] does), so this is the density that sampler produces.
    #[inline]
    pub fn pdf_visible(&self, w: Vec3, wm: Vec3) -> f32 {
        let w = if w.z < 0.0 { -w } else { w };
        if w.z <= 0.0 {
            return 0.0;
        }
        let c = w.dot(wm);
        if c <= 0.0 {
            return 0.0;
        }
        let p = self.g1(w) * c * self.d(wm) / w.z;
        if p.is_finite() {
            p
        } else {
            0.0
        }
    }

    /// Samples a visible microfacet normal (always in the upper hemisphere) from the direction `w`
    /// (mirrored to the upper side if below), Dupuy & Benyoub 2023. `u` in [0,1)^2.
    #[inline]
    pub fn sample_visible(&self, w: Vec3, u: [f32; 2]) -> Vec3 {
        let w = if w.z < 0.0 { -w } else { w };
        // Stretch to the hemisphere configuration (alpha = 1).
        let wh = Vec3::new(self.alpha * w.x, self.alpha * w.y, w.z).normalize_or(Vec3::Z);
        // Uniform point on the spherical cap z in (-wh.z, 1].
        let phi = 2.0 * PI * u[0];
        let z = (1.0 - u[1]) * (1.0 + wh.z) - wh.z;
        let sin_theta = (1.0 - z * z).clamp(0.0, 1.0).sqrt();
        let c = Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), z);
        let h = c + wh;
        // Unstretch; h.z >= 0 by construction, guard the measure-zero case h.z == 0.
        Vec3::new(self.alpha * h.x, self.alpha * h.y, h.z.max(1e-7)).normalize_or(Vec3::Z)
    }
}

/// Gauss-Legendre nodes and weights on [-1, 1] with `n` points (Newton iteration on P_n, in f64).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp;
        let mut iterations = 0;
        loop {
            // P_n(x) by the three-term recurrence, and its derivative.
            let (mut p1, mut p2) = (1.0f64, 0.0f64);
            for j in 1..=n {
                let p3 = p2;
                p2 = p1;
                p1 = ((2 * j - 1) as f64 * x * p2 - (j - 1) as f64 * p3) / j as f64;
            }
            dp = n as f64 * (x * p1 - p2) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            iterations += 1;
            if dx.abs() < 1e-15 || iterations > 100 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        nodes[i] = -x;
        nodes[n - 1 - i] = x;
        weights[i] = w;
        weights[n - 1 - i] = w;
    }
    (nodes, weights)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    /// ∫ f(θ) over θ in [a, b] by composite Gauss-Legendre (`segs` segments, 8 points each).
    fn integrate_1d(a: f64, b: f64, segs: usize, f: impl Fn(f64) -> f64) -> f64 {
        let (x, w) = gauss_legendre(8);
        let h = (b - a) / segs as f64;
        let mut sum = 0.0;
        for s in 0..segs {
            let lo = a + s as f64 * h;
            for (xi, wi) in x.iter().zip(&w) {
                sum += wi * 0.5 * h * f(lo + (xi + 1.0) * 0.5 * h);
            }
        }
        sum
    }

    fn dir(theta: f64, phi: f64) -> Vec3 {
        Vec3::new(
            (theta.sin() * phi.cos()) as f32,
            (theta.sin() * phi.sin()) as f32,
            theta.cos() as f32,
        )
    }

    #[test]
    fn gauss_legendre_is_exact_for_polynomials() {
        let (x, w) = gauss_legendre(5);
        assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-13);
        // Exact up to degree 9: ∫ x^8 = 2/9.
        let i: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
        assert!((i - 2.0 / 9.0).abs() < 1e-13, "{i}");
        let (x, w) = gauss_legendre(128);
        let i: f64 = x.iter().zip(&w).map(|(x, w)| w * (x * 3.0).cos()).sum();
        assert!((i - 2.0 * 3f64.sin() / 3.0).abs() < 1e-12, "{i}");
    }

    #[test]
    fn ggx_d_projected_area_is_one() {
        // ∫ D(wm) cos θm dωm = 1 (isotropic: 2π ∫ D cos sin dθ).
        for alpha in [0.01f32, 0.05, 0.3, 0.8, 1.0] {
            let g = Ggx::new(alpha);
            let i = 2.0
                * std::f64::consts::PI
                * integrate_1d(0.0, std::f64::consts::FRAC_PI_2, 4000, |t| {
                    g.d(dir(t, 0.0)) as f64 * t.cos() * t.sin()
                });
            assert!((i - 1.0).abs() < 1e-3, "alpha {alpha}: {i}");
        }
    }

    #[test]
    fn g1_matches_projected_area_of_microfacets() {
        // The Smith condition: cos θo = ∫ G1(wo) max(0, wo.wm) D(wm) dωm, i.e. the visible-normal pdf integrates to 1.
        for alpha in [0.05f32, 0.3, 0.8] {
            let g = Ggx::new(alpha);
            for theta_o in [0.0f64, 0.5, 1.0, 1.4, 1.55] {
                let wo = dir(theta_o, 0.3);
                let nphi = 256;
                let mut total = 0.0;
                for k in 0..nphi {
                    let phi = (k as f64 + 0.5) / nphi as f64 * 2.0 * std::f64::consts::PI;
                    total += integrate_1d(0.0, std::f64::consts::FRAC_PI_2, 400, |t| {
                        g.pdf_visible(wo, dir(t, phi)) as f64 * t.sin()
                    }) * 2.0
                        * std::f64::consts::PI
                        / nphi as f64;
                }
                assert!((total - 1.0).abs() < 3e-3, "alpha {alpha} theta {theta_o}: {total}");
                // Same from below the horizon (mirrored).
                let below = Vec3::new(wo.x, wo.y, -wo.z);
                let m = dir(0.2, 1.0);
                assert_eq!(g.pdf_visible(below, m), g.pdf_visible(-below, m));
            }
        }
    }

    #[test]
    fn g_limits() {
        let g = Ggx::new(0.5);
        assert_eq!(g.g1(Vec3::Z), 1.0);
        assert_eq!(g.g1(Vec3::X), 0.0, "grazing is fully masked");
        let a = dir(1.0, 0.0);
        let b = dir(0.7, 2.0);
        // Correlated >= uncorrelated (less double-counted shadowing), both <= min G1.
        assert!(g.g(a, b) >= g.g_separable(a, b));
        assert!(g.g(a, b) <= g.g1(a).min(g.g1(b)));
        assert!(g.g(a, b) > 0.0);
        // Lambda for small alpha tan is ~ alpha^2 tan^2 / 4 (no cancellation to 0).
        let small = Ggx::new(1e-3);
        let l = small.lambda(dir(0.1, 0.0));
        let t = 0.1f64.tan() * 1e-3;
        assert!(((l as f64) / (t * t / 4.0) - 1.0).abs() < 1e-3, "{l}");
    }

    #[test]
    fn visible_normal_samples_are_upper_and_visible() {
        let mut rng = Rng::new(1, 2);
        for alpha in [1e-3f32, 0.05, 0.3, 1.0] {
            let g = Ggx::new(alpha);
            for _ in 0..2000 {
                let w = crate::sampling::sample_sphere(rng.next_2d());
                let m = g.sample_visible(w, rng.next_2d());
                assert!(m.is_finite() && (m.length() - 1.0).abs() < 1e-4);
                assert!(m.z > 0.0);
                let wu = if w.z < 0.0 { -w } else { w };
                assert!(wu.dot(m) >= -1e-4, "alpha {alpha} w {w} m {m}");
            }
        }
    }

    #[test]
    fn visible_normal_sampling_mean_matches_pdf() {
        // E[cos θm] under the sampler vs quadrature of cos θm * D_wo(wm): a cheap first moment check
        // (the full chi-square tests on the BSDFs cover the shape).
        let mut rng = Rng::new(3, 4);
        for alpha in [0.3f32, 0.8] {
            let g = Ggx::new(alpha);
            let wo = dir(1.0, 0.0);
            let n = 200_000;
            let mut mean = 0.0f64;
            for _ in 0..n {
                mean += g.sample_visible(wo, rng.next_2d()).x as f64;
            }
            mean /= n as f64;
            let nphi = 128;
            let mut expect = 0.0;
            for k in 0..nphi {
                let phi = (k as f64 + 0.5) / nphi as f64 * 2.0 * std::f64::consts::PI;
                expect += integrate_1d(0.0, std::f64::consts::FRAC_PI_2, 200, |t| {
                    let m = dir(t, phi);
                    g.pdf_visible(wo, m) as f64 * m.x as f64 * t.sin()
                }) * 2.0
                    * std::f64::consts::PI
                    / nphi as f64;
            }
            assert!((mean - expect).abs() < 3e-3, "alpha {alpha}: {mean} vs {expect}");
        }
    }
}
