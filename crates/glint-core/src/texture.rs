//! Textures: a colour that may vary over a surface.

use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Texture {
    Constant(Vec3),
    /// Squares of side `scale` (world units, in the surface's uv coordinates) alternating
    /// between `a` and `b`.
    Checker {
        a: Vec3,
        b: Vec3,
        scale: f32,
    },
}

impl Texture {
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        match *self {
            Texture::Constant(c) => c,
            Texture::Checker { a, b, scale } => {
                let i = (uv.x / scale).floor() as i64 + (uv.y / scale).floor() as i64;
                if i.rem_euclid(2) == 0 {
                    a
                } else {
                    b
                }
            }
        }
    }

    /// The brightest value the texture can return, per channel.
    pub fn max_value(&self) -> Vec3 {
        match *self {
            Texture::Constant(c) => c,
            Texture::Checker { a, b, .. } => a.max(b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checker_alternates() {
        let t = Texture::Checker {
            a: Vec3::ONE,
            b: Vec3::ZERO,
            scale: 2.0,
        };
        assert_eq!(t.eval(Vec2::new(0.5, 0.5)), Vec3::ONE);
        assert_eq!(t.eval(Vec2::new(2.5, 0.5)), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(2.5, 2.5)), Vec3::ONE);
        assert_eq!(t.eval(Vec2::new(-0.5, 0.5)), Vec3::ZERO);
        assert_eq!(Texture::Constant(Vec3::X).eval(Vec2::ZERO), Vec3::X);
    }
}
