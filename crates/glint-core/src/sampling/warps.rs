//! Warps: maps from uniform points of the unit square to points and directions with known
//! densities (cone, disc, sphere, cosine-weighted hemisphere).

use glam::Vec3;
use std::f32::consts::PI;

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

/// Uniform point on the unit disc by Shirley and Chiu's concentric map (keeps strata
/// compact, unlike the polar map).
#[inline]
pub fn concentric_disk(u: [f32; 2]) -> (f32, f32) {
    let (a, b) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    // The angle is pi/4 (b/a) in the first case and pi/2 - pi/4 (a/b) in the second; with
    // theta = pi/4 times the smaller over the larger, cos and sin of the second are sin and
    // cos of theta, so only |theta| <= pi/4 is ever evaluated.
    if a.abs() > b.abs() {
        let (s, c) = crate::math::sin_cos_quarter_pi(std::f32::consts::FRAC_PI_4 * (b / a));
        (a * c, a * s)
    } else {
        let (s, c) = crate::math::sin_cos_quarter_pi(std::f32::consts::FRAC_PI_4 * (a / b));
        (b * s, b * c)
    }
}

/// Cosine-weighted direction on the hemisphere around +Z (Malley's method: the concentric
/// disc lifted onto the hemisphere); pdf = z / pi.
#[inline]
pub fn sample_cosine_hemisphere(u: [f32; 2]) -> Vec3 {
    let (x, y) = concentric_disk(u);
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    Vec3::new(x, y, z)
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
    use crate::sampling::Rng;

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
