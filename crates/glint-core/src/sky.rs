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
