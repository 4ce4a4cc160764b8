//! What a ray that escapes the scene sees.

use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sky {
    Constant(Vec3),
    /// Blends from `horizon` (direction.y = 0) to `zenith` (straight up); below the
    /// horizon it shows `ground`.
    Gradient {
        horizon: Vec3,
        zenith: Vec3,
        ground: Vec3,
    },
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
    /// pdf). Uniform over the sphere.
    pub fn sample(&self, u: [f32; 2]) -> (Vec3, Vec3, f32) {
        let d = crate::sampling::sample_sphere(u);
        (d, self.radiance(d), self.pdf(d))
    }

    /// The solid-angle density of [`Sky::sample`] for direction `dir`.
    pub fn pdf(&self, _dir: Vec3) -> f32 {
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
}
