//! Random numbers and sampling routines.
//!
//! Determinism: every pixel gets its own generator, seeded from (seed, pixel index) by a
//! hash, so the image does not depend on how pixels are spread over threads.

pub mod distribution;
pub mod sampler;

use glam::Vec3;
use std::f32::consts::PI;

/// PCG32 (O'Neill 2014): small state, good statistical quality, cheap to seed per pixel.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: spreads nearby seeds (neighbouring pixels) into unrelated states.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    pub fn new(seed: u64, stream: u64) -> Rng {
        let mut rng = Rng {
            state: 0,
            inc: (mix64(stream) << 1) | 1,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(mix64(seed));
        rng.next_u32();
        rng
    }

    /// The generator for one pixel of a render with the given seed.
    pub fn for_pixel(seed: u64, pixel_index: u64) -> Rng {
        Rng::new(mix64(seed ^ mix64(pixel_index)), pixel_index)
    }

    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1): 24 random bits, so 1.0 is never returned.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    pub fn next_2d(&mut self) -> [f32; 2] {
        [self.next_f32(), self.next_f32()]
    }
}

/// Uniform direction in the cone around unit `axis` with the given cos(theta_max).
/// `one_minus_cos_max` is passed separately because 1 - cos loses all precision for
/// small, distant lights; callers compute it as sin^2 / (1 + cos).
/// Returns the direction and cos(theta) to the axis. The pdf is 1 / (2 pi (1 - cos_max)).
#[inline]
pub fn sample_cone(axis: Vec3, one_minus_cos_max: f32, u: [f32; 2]) -> (Vec3, f32) {
    let one_minus_cos = u[0] * one_minus_cos_max;
    let cos_theta = 1.0 - one_minus_cos;
    let sin_theta = (one_minus_cos * (2.0 - one_minus_cos)).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    let (t, b) = crate::math::orthonormal_basis(axis);
    let dir = (t * (sin_theta * phi.cos()) + b * (sin_theta * phi.sin()) + axis * cos_theta).normalize();
    (dir, cos_theta)
}

/// A source of the random numbers one sample (one camera path) consumes, dimension by
/// dimension: a plain generator ([`Rng`]) or a low-discrepancy sequence
/// ([`crate::sampling::sampler::PixelSampler`]).
pub trait Sampler {
    fn next_1d(&mut self) -> f32;
    fn next_2d(&mut self) -> [f32; 2];
}

impl Sampler for Rng {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        self.next_f32()
    }
    #[inline]
    fn next_2d(&mut self) -> [f32; 2] {
        Rng::next_2d(self)
    }
}

impl Sampler for crate::sampling::sampler::PixelSampler {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        crate::sampling::sampler::PixelSampler::next_1d(self)
    }
    #[inline]
    fn next_2d(&mut self) -> [f32; 2] {
        crate::sampling::sampler::PixelSampler::next_2d(self)
    }
}

/// Uniform point on the unit disc by Shirley and Chiu's concentric map (keeps strata
/// compact, unlike the polar map).
#[inline]
pub fn concentric_disk(u: [f32; 2]) -> (f32, f32) {
    let (a, b) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if a.abs() > b.abs() {
        (a, std::f32::consts::FRAC_PI_4 * (b / a))
    } else {
        (b, std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (a / b))
    };
    (r * phi.cos(), r * phi.sin())
}

/// Uniform point on the unit sphere.
#[inline]
pub fn sample_sphere(u: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_in_range() {
        let mut a = Rng::for_pixel(7, 12);
        let mut b = Rng::for_pixel(7, 12);
        let mut c = Rng::for_pixel(7, 13);
        let xs: Vec<f32> = (0..100).map(|_| a.next_f32()).collect();
        let ys: Vec<f32> = (0..100).map(|_| b.next_f32()).collect();
        let zs: Vec<f32> = (0..100).map(|_| c.next_f32()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
    }

    #[test]
    fn rng_mean_and_variance_are_uniform() {
        let mut r = Rng::new(1, 2);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.next_f32() as f64).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "variance {var}");
    }

    #[test]
    fn cone_samples_stay_in_cone_and_cover_it() {
        let axis = Vec3::new(0.2, 0.9, -0.3).normalize();
        let cos_max: f32 = 0.9;
        let mut r = Rng::new(3, 4);
        let mut mean_cos = 0.0;
        let n = 20_000;
        for _ in 0..n {
            let (d, c) = sample_cone(axis, 1.0 - cos_max, r.next_2d());
            assert!((d.length() - 1.0).abs() < 1e-5);
            assert!((d.dot(axis) - c).abs() < 1e-4);
            assert!(c >= cos_max - 1e-5);
            mean_cos += c / n as f32;
        }
        // Uniform in solid angle: cos is uniform on [cos_max, 1].
        assert!((mean_cos - (1.0 + cos_max) / 2.0).abs() < 2e-3, "mean cos {mean_cos}");
    }

    #[test]
    fn sphere_samples_are_unit_and_centred() {
        let mut r = Rng::new(5, 6);
        let mut sum = Vec3::ZERO;
        for _ in 0..20_000 {
            let d = sample_sphere(r.next_2d());
            assert!((d.length() - 1.0).abs() < 1e-5);
            sum += d;
        }
        assert!((sum / 20_000.0).length() < 0.02);
    }
}
