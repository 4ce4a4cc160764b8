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
        let d = crate::sampling::sample_sphere(u);
        (d, self.radiance(d), self.pdf(d))
    }

    /// The solid-angle density of [`Sky::sample`] for direction `dir` (unit).
    pub fn pdf(&self, dir: Vec3) -> f32 {
        if let Sky::Map(e) = self {
            return e.map.pdf(e.map_from_world * dir);
        }
        if self.is_black() {
            0.0
        } else {
            1.0 / (4.0 * std::f32::consts::PI)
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
