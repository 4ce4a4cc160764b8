//! Lights of the Whitted model: point and directional lights (hard shadows) and
//! spherical and quad area lights (soft shadows, by sampling).

use crate::sampling::{sample_cone, sample_sphere};
use crate::shape::{Quad, Sphere};
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// Radiant intensity `intensity` (W/sr) from a point: irradiance falls as 1/d^2.
    Point { position: Vec3, intensity: Vec3 },
    /// Light arriving from infinitely far along `direction` (the way the light travels,
    /// unit length), with `irradiance` on a surface facing it.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// A sphere that emits `radiance` from every point of its surface.
    Sphere { sphere: Sphere, radiance: Vec3 },
    /// A parallelogram that emits `radiance` from its front side (the side u x v points to).
    Quad { quad: Quad, radiance: Vec3 },
}

/// One sample of the light arriving at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the shading point towards the light.
    pub wi: Vec3,
    /// Distance to the sampled point on the light (the shadow ray's t_max); infinite for
    /// directional lights.
    pub distance: f32,
    /// Incident radiance divided by the sampling density (solid-angle measure), so that
    /// irradiance = incident * cos(theta_i). For point and directional lights it is the
    /// irradiance on a surface facing the light.
    pub incident: Vec3,
}

impl Light {
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Directional { .. } => "directional",
            Light::Sphere { .. } => "sphere",
            Light::Quad { .. } => "quad",
        }
    }

    /// True for lights that need several samples to estimate (they cast soft shadows).
    pub fn is_area(&self) -> bool {
        matches!(self, Light::Sphere { .. } | Light::Quad { .. })
    }

    /// Samples the light as seen from point `p`. `None` when the light cannot reach `p`
    /// at all (behind a one-sided quad, or `p` inside a light sphere).
    #[inline]
    pub fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        match *self {
            Light::Point { position, intensity } => {
                let d = position - p;
                let d2 = d.length_squared();
                if d2.is_nan() || d2 <= 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                Some(LightSample {
                    wi: d / distance,
                    distance,
                    incident: intensity / d2,
                })
            }
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -direction,
                distance: f32::INFINITY,
                incident: irradiance,
            }),
            Light::Sphere { sphere, radiance } => {
                let to_c = sphere.center - p;
                let dc2 = to_c.length_squared();
                let r2 = sphere.radius * sphere.radius;
                if dc2 <= r2 {
                    return None;
                }
                let dc = dc2.sqrt();
                let axis = to_c / dc;
                // Sample the cone the sphere subtends: uniform in solid angle.
                let sin2_max = r2 / dc2;
                let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                let one_minus_cos_max = sin2_max / (1.0 + cos_max);
                let (wi, _) = sample_cone(axis, one_minus_cos_max, u);
                let pdf = 1.0 / (2.0 * std::f32::consts::PI * one_minus_cos_max);
                let ray = crate::ray::Ray::new(p, wi);
                // The sampled direction may graze the rim and miss by rounding: use the
                // tangent distance then.
                let distance = sphere
                    .intersect_t(&ray, 0.0, f32::INFINITY)
                    .unwrap_or((dc2 - r2).sqrt());
                Some(LightSample {
                    wi,
                    distance,
                    incident: radiance / pdf,
                })
            }
            Light::Quad { quad, radiance } => {
                let q = quad.corner + u[0] * quad.u + u[1] * quad.v;
                let d = q - p;
                let d2 = d.length_squared();
                if d2.is_nan() || d2 <= 0.0 {
                    return None;
                }
                let distance = d2.sqrt();
                let wi = d / distance;
                let cos_light = -quad.normal().dot(wi);
                if cos_light <= 0.0 {
                    return None;
                }
                // Area sampling converted to solid angle: pdf = d^2 / (A cos_light).
                let incident = radiance * (quad.area() * cos_light / d2);
                Some(LightSample { wi, distance, incident })
            }
        }
    }

    /// Total emitted power (W), used to report and, later, to pick lights.
    pub fn power(&self) -> Vec3 {
        use std::f32::consts::PI;
        match *self {
            Light::Point { intensity, .. } => 4.0 * PI * intensity,
            Light::Directional { irradiance, .. } => irradiance, // per unit area; no finite power
            Light::Sphere { sphere, radiance } => radiance * (4.0 * PI * PI * sphere.radius * sphere.radius),
            Light::Quad { quad, radiance } => radiance * (PI * quad.area()),
        }
    }

    /// A uniformly random point on the light's surface (for tests and visualisation).
    pub fn sample_point(&self, u: [f32; 2]) -> Vec3 {
        match *self {
            Light::Point { position, .. } => position,
            Light::Directional { direction, .. } => -direction * f32::INFINITY,
            Light::Sphere { sphere, .. } => sphere.center + sphere.radius * sample_sphere(u),
            Light::Quad { quad, .. } => quad.corner + u[0] * quad.u + u[1] * quad.v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use std::f32::consts::PI;

    /// Irradiance at p on a surface with normal n, by Monte Carlo over the light's samples.
    fn estimate_irradiance(light: &Light, p: Vec3, n: Vec3, samples: usize) -> f32 {
        let mut rng = Rng::new(11, 0);
        let mut e = 0.0;
        for _ in 0..samples {
            if let Some(s) = light.sample(p, rng.next_2d()) {
                e += s.incident.x * s.wi.dot(n).max(0.0);
            }
        }
        e / samples as f32
    }

    #[test]
    fn point_light_inverse_square() {
        let l = Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::splat(8.0),
        };
        let s = l.sample(Vec3::ZERO, [0.5, 0.5]).unwrap();
        assert_eq!(s.wi, Vec3::Y);
        assert_eq!(s.distance, 2.0);
        assert_eq!(s.incident, Vec3::splat(2.0));
    }

    #[test]
    fn sphere_light_matches_analytic_irradiance() {
        // A sphere of radiance L seen face-on subtends sin^2(theta_max); its irradiance is
        // pi L sin^2(theta_max) (Nusselt analogue), exactly, when wholly above the horizon.
        let l = Light::Sphere {
            sphere: Sphere::new(Vec3::new(0.0, 4.0, 0.0), 1.0),
            radiance: Vec3::ONE,
        };
        let e = estimate_irradiance(&l, Vec3::ZERO, Vec3::Y, 200_000);
        let exact = PI * (1.0 / 16.0);
        assert!((e - exact).abs() < 0.01 * exact, "E = {e}, exact {exact}");
    }

    #[test]
    fn small_distant_sphere_behaves_like_a_point() {
        let r = 1e-3f32;
        let radiance = 1.0 / (PI * r * r); // intensity 1 W/sr towards the receiver
        let l = Light::Sphere {
            sphere: Sphere::new(Vec3::new(0.0, 100.0, 0.0), r),
            radiance: Vec3::splat(radiance),
        };
        let e = estimate_irradiance(&l, Vec3::ZERO, Vec3::Y, 1000);
        assert!((e - 1e-4).abs() < 1e-6, "E = {e}");
    }

    #[test]
    fn quad_light_matches_analytic_irradiance() {
        // Irradiance under the centre of a square light of side 2a at height h (radiance L):
        // E = 4 L * [a / sqrt(a^2 + h^2)] * atan(a / sqrt(a^2 + h^2)) (standard form factor).
        let (a, h) = (1.0f32, 2.0f32);
        let quad = Quad::new(
            Vec3::new(-a, h, -a),
            Vec3::new(2.0 * a, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0 * a),
        )
        .unwrap();
        assert!(quad.normal().y < 0.0, "emits downwards");
        let l = Light::Quad {
            quad,
            radiance: Vec3::ONE,
        };
        let e = estimate_irradiance(&l, Vec3::ZERO, Vec3::Y, 400_000);
        let s = (a * a + h * h).sqrt();
        let exact = 4.0 * (a / s) * (a / s).atan();
        assert!((e - exact).abs() < 0.01 * exact, "E = {e}, exact {exact}");
        // Behind the light: nothing.
        assert!(l.sample(Vec3::new(0.0, 5.0, 0.0), [0.5, 0.5]).is_none());
    }

    #[test]
    fn inside_light_sphere_gets_nothing() {
        let l = Light::Sphere {
            sphere: Sphere::new(Vec3::ZERO, 1.0),
            radiance: Vec3::ONE,
        };
        assert!(l.sample(Vec3::new(0.1, 0.0, 0.0), [0.2, 0.3]).is_none());
    }
}
