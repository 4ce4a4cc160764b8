//! What a ray that escapes the scene sees: a constant, a gradient or an environment map
//! (an equirectangular HDR image, importance-sampled by the path tracer).

use crate::envmap::EnvMap;
use glam::{Mat3, Vec3};
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub enum Sky {
    Constant(Vec3),
    /// An environment map, turned by `world_from_map` (a rotation).
    Map(Environment),
    /// A gradient sky (as [`Sky::Gradient`]) with a sun: a disc around `sun.direction`.
    Sun {
        horizon: Vec3,
        zenith: Vec3,
        ground: Vec3,
        sun: SunDisc,
    },
    /// Blends from `horizon` (direction.y = 0) to `zenith` (straight up); below the
    /// horizon it shows `ground`.
    Gradient {
        horizon: Vec3,
        zenith: Vec3,
        ground: Vec3,
    },
}

/// An environment map placed in the world.
#[derive(Clone, Debug)]
pub struct Environment {
    pub map: Arc<EnvMap>,
    world_from_map: Mat3,
    map_from_world: Mat3,
}

impl PartialEq for Environment {
    fn eq(&self, o: &Environment) -> bool {
        Arc::ptr_eq(&self.map, &o.map) && self.world_from_map == o.world_from_map
    }
}

impl Environment {
    /// `rotation` turns the map's frame (+Y up, Mitsuba's convention) into the world's; its
    /// scale and shear are removed (only the orientation of a direction matters).
    pub fn new(map: Arc<EnvMap>, rotation: Mat3) -> Environment {
        // Gram-Schmidt keeps the axes' directions but makes the matrix a rotation.
        let x = rotation.x_axis.try_normalize().unwrap_or(Vec3::X);
        let y = (rotation.y_axis - x * x.dot(rotation.y_axis))
            .try_normalize()
            .unwrap_or(Vec3::Y);
        let z = x.cross(y) * if rotation.determinant() < 0.0 { -1.0 } else { 1.0 };
        let world_from_map = Mat3::from_cols(x, y, z);
        Environment {
            map,
            world_from_map,
            map_from_world: world_from_map.transpose(),
        }
    }

    pub fn world_from_map(&self) -> Mat3 {
        self.world_from_map
    }
}

/// The sun as the sky shows it: a disc of uniform radiance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunDisc {
    /// Unit direction towards the sun.
    pub direction: Vec3,
    pub radiance: Vec3,
    /// 1 - cos(angular radius), kept apart because it is tiny (about 1e-5 for our sun).
    pub one_minus_cos: f32,
}

impl SunDisc {
    /// A sun of angular diameter `diameter_degrees` that gives `irradiance` on a surface
    /// facing it (so radiance = irradiance / solid angle).
    pub fn new(direction: Vec3, irradiance: Vec3, diameter_degrees: f32) -> Option<SunDisc> {
        let direction = direction.try_normalize()?;
        let r = (0.5 * diameter_degrees).to_radians();
        if !(r > 0.0 && r < std::f32::consts::FRAC_PI_2) {
            return None;
        }
        let s = r.sin();
        let one_minus_cos = s * s / (1.0 + r.cos());
        let solid_angle = 2.0 * std::f32::consts::PI * one_minus_cos;
        // The irradiance of a uniform disc on a facing surface is L * pi * sin^2 (projected).
        Some(SunDisc {
            direction,
            radiance: irradiance / (std::f32::consts::PI * s * s).max(solid_angle * 0.5),
            one_minus_cos,
        })
    }

    fn solid_angle(&self) -> f32 {
        2.0 * std::f32::consts::PI * self.one_minus_cos
    }

    fn contains(&self, dir: Vec3) -> bool {
        1.0 - dir.dot(self.direction) <= self.one_minus_cos
    }
}

fn gradient(dir: Vec3, horizon: Vec3, zenith: Vec3, ground: Vec3) -> Vec3 {
    let y = dir.normalize_or_zero().y;
    if y >= 0.0 {
        horizon.lerp(zenith, y.sqrt())
    } else {
        ground
    }
}

fn lum(c: Vec3) -> f32 {
    crate::math::luminance(c).max(0.0)
}

impl Default for Sky {
    fn default() -> Sky {
        Sky::Constant(Vec3::ZERO)
    }
}

impl Sky {
    #[inline]
    pub fn radiance(&self, dir: Vec3) -> Vec3 {
        match *self {
            Sky::Constant(c) => c,
            Sky::Map(ref e) => e.map.eval((e.map_from_world * dir).normalize_or_zero()),
            Sky::Sun {
                horizon,
                zenith,
                ground,
                sun,
            } => {
                if sun.contains(dir.normalize_or_zero()) {
                    sun.radiance
                } else {
                    gradient(dir, horizon, zenith, ground)
                }
            }
            Sky::Gradient {
                horizon,
                zenith,
                ground,
            } => {
                let y = dir.normalize_or_zero().y;
                if y >= 0.0 {
                    horizon.lerp(zenith, y.sqrt())
                } else {
                    ground
                }
            }
        }
    }
}

impl Sky {
    /// True when no light comes from the sky.
    pub fn is_black(&self) -> bool {
        self.mean_radiance() == Vec3::ZERO
    }

    /// The radiance averaged over all directions (for picking lights by power).
    pub fn mean_radiance(&self) -> Vec3 {
        match *self {
            Sky::Constant(c) => c,
            Sky::Map(ref e) => e.map.mean_radiance(),
            Sky::Sun {
                horizon,
                zenith,
                ground,
                sun,
            } => {
                let f = sun.solid_angle() / (4.0 * std::f32::consts::PI);
                (0.5 * ground + 0.5 * horizon.lerp(zenith, 2.0 / 3.0)) * (1.0 - f) + sun.radiance * f
            }
            // Half the sphere is ground; the upper half blends as horizon.lerp(zenith,
            // sqrt(y)), whose mean over the hemisphere (y uniform in [0, 1]) is 2/3.
            Sky::Gradient {
                horizon,
                zenith,
                ground,
            } => 0.5 * ground + 0.5 * horizon.lerp(zenith, 2.0 / 3.0),
        }
    }

    /// Samples a direction the sky's light arrives from: (direction, radiance, solid-angle
    /// pdf). An environment map by its luminance, the others uniformly over the sphere.
    pub fn sample(&self, u: [f32; 2]) -> (Vec3, Vec3, f32) {
        if let Sky::Map(e) = self {
            let (d, l, pdf) = e.map.sample(u);
            return (e.world_from_map * d, l, pdf);
        }
        if let Sky::Sun { sun, .. } = self {
            // A mixture: the sun's cone with probability p, the whole sphere otherwise;
            // u[0] picks the branch and is reused inside it.
            let p = self.sun_probability();
            let d = if u[0] < p {
                crate::sampling::sample_cone(sun.direction, sun.one_minus_cos, [(u[0] / p).min(1.0), u[1]]).0
            } else {
                crate::sampling::sample_sphere([((u[0] - p) / (1.0 - p)).min(1.0), u[1]])
            };
            return (d, self.radiance(d), self.pdf(d));
        }
        let d = crate::sampling::sample_sphere(u);
        (d, self.radiance(d), self.pdf(d))
    }

    /// The solid-angle density of [`Sky::sample`] for direction `dir` (unit).
    pub fn pdf(&self, dir: Vec3) -> f32 {
        if let Sky::Map(e) = self {
            return e.map.pdf(e.map_from_world * dir);
        }
        if let Sky::Sun { sun, .. } = self {
            let p = self.sun_probability();
            let cone = if sun.contains(dir) { p / sun.solid_angle() } else { 0.0 };
            return cone + (1.0 - p) / (4.0 * std::f32::consts::PI);
        }
        if self.is_black() {
            0.0
        } else {
            1.0 / (4.0 * std::f32::consts::PI)
        }
    }
}

impl Sky {
    /// How often [`Sky::sample`] aims at the sun: its share of the sky's power, kept within
    /// [0.05, 0.95] so that neither technique starves.
    fn sun_probability(&self) -> f32 {
        let Sky::Sun {
            horizon,
            zenith,
            ground,
            sun,
        } = *self
        else {
            return 0.0;
        };
        let sun_power = lum(sun.radiance) * sun.solid_angle();
        let sky_power = lum(0.5 * ground + 0.5 * horizon.lerp(zenith, 2.0 / 3.0)) * 4.0 * std::f32::consts::PI;
        let p = sun_power / (sun_power + sky_power);
        if p.is_finite() {
            p.clamp(0.05, 0.95)
        } else {
            0.5
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_ends() {
        let s = Sky::Gradient {
            horizon: Vec3::ONE,
            zenith: Vec3::Z,
            ground: Vec3::X,
        };
        assert_eq!(s.radiance(Vec3::Y * 3.0), Vec3::Z);
        assert_eq!(s.radiance(Vec3::X), Vec3::ONE);
        assert_eq!(s.radiance(-Vec3::Y), Vec3::X);
        assert_eq!(Sky::Constant(Vec3::ONE).radiance(Vec3::Z), Vec3::ONE);
    }

    #[test]
    fn sun_gives_its_irradiance_and_samples_match_the_pdf() {
        let sun = SunDisc::new(Vec3::new(0.3, 1.0, 0.2), Vec3::splat(1000.0), 0.53).unwrap();
        let sky = Sky::Sun {
            horizon: Vec3::splat(0.5),
            zenith: Vec3::new(0.2, 0.3, 0.8),
            ground: Vec3::splat(0.2),
            sun,
        };
        // Irradiance from the sun alone on a surface facing it, by sampling the sky: the
        // sun's share of E = integral of L cos over the cone.
        let mut rng = crate::sampling::Rng::new(3, 4);
        let (mut e_sun, n) = (0.0f64, 200_000);
        for _ in 0..n {
            let (d, l, pdf) = sky.sample(rng.next_2d());
            assert!((sky.pdf(d) - pdf).abs() <= 1e-3 * pdf);
            if sun.contains(d) {
                e_sun += (l.x * d.dot(sun.direction) / pdf) as f64;
            }
        }
        let e_sun = e_sun / n as f64;
        assert!((e_sun - 1000.0).abs() < 10.0, "{e_sun}");
        assert_eq!(sky.radiance(sun.direction), sun.radiance);
        assert!(sky.radiance(-sun.direction).x < 1.0);
        // The pdf integrates to one: the cone part exactly, the sphere part by construction.
        let p = sky.sun_probability();
        assert!((0.05..=0.95).contains(&p), "{p}");
        assert!(SunDisc::new(Vec3::ZERO, Vec3::ONE, 0.5).is_none());
        assert!(SunDisc::new(Vec3::Y, Vec3::ONE, 0.0).is_none());
    }

    #[test]
    fn environment_turns_with_its_rotation_and_samples_consistently() {
        // A map that is bright only near its +Y pole, turned so that its up is the world's +Z.
        let (w, h) = (16u32, 8u32);
        let texels: Vec<Vec3> = (0..w * h)
            .map(|i| {
                if i / w <= 1 {
                    Vec3::splat(10.0)
                } else {
                    Vec3::splat(0.1)
                }
            })
            .collect();
        let map = Arc::new(EnvMap::new(w, h, texels, 1.0).unwrap());
        let rot = Mat3::from_rotation_x(std::f32::consts::FRAC_PI_2); // +Y -> +Z
        let sky = Sky::Map(Environment::new(map, rot * 3.0));
        assert!(sky.radiance(Vec3::Z).x > 5.0 && sky.radiance(Vec3::Y).x < 1.0);
        let mut rng = crate::sampling::Rng::new(1, 2);
        let mut up = 0;
        for _ in 0..1000 {
            let (d, l, pdf) = sky.sample(rng.next_2d());
            assert!((d.length() - 1.0).abs() < 1e-4);
            assert!(
                (sky.pdf(d) - pdf).abs() <= 1e-3 * pdf.max(1.0),
                "{} vs {pdf}",
                sky.pdf(d)
            );
            assert!((sky.radiance(d) - l).length() <= 1e-3 * l.length().max(1.0));
            up += (d.z > 0.5) as u32;
        }
        assert!(up > 800, "samples go where the light is: {up} of 1000");
    }
}
