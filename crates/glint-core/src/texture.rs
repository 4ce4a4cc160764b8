//! Textures: a colour (or, through its first channel, a number such as roughness) that may
//! vary over a surface.

use crate::image_texture::ImageTexture;
use glam::{Vec2, Vec3};
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    Constant(Vec3),
    /// Squares of side `scale` (world units, in the surface's uv coordinates) alternating
    /// between `a` and `b`.
    Checker {
        a: Vec3,
        b: Vec3,
        scale: f32,
    },
    /// An image (linear RGBA, bilinear), multiplied by `factor`. With `channel`, that one
    /// channel of the image (0 = R ... 3 = A) in all three: glTF packs roughness in G and
    /// metallic in B of one image.
    Image {
        image: Arc<ImageTexture>,
        factor: Vec3,
        channel: Option<u8>,
    },
}

impl Texture {
    #[inline]
    pub fn eval(&self, uv: Vec2) -> Vec3 {
        match *self {
            Texture::Image {
                ref image,
                factor,
                channel,
            } => {
                let t = image.eval(uv);
                match channel {
                    Some(c) => factor * t[(c as usize).min(3)],
                    None => factor * t.truncate(),
                }
            }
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
            Texture::Image {
                ref image,
                factor,
                channel,
            } => {
                let mut m = glam::Vec4::ZERO;
                for t in &image.texels {
                    m = m.max(glam::Vec4::from(*t));
                }
                match channel {
                    Some(c) => factor * m[(c as usize).min(3)],
                    None => factor * m.truncate(),
                }
            }
            Texture::Constant(c) => c,
            Texture::Checker { a, b, .. } => a.max(b),
        }
    }
}

impl Texture {
    /// Whether the texture's value depends on the surface coordinates (all but constants).
    pub fn reads_uv(&self) -> bool {
        !matches!(self, Texture::Constant(_))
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

    #[test]
    fn image_texture_with_factor_and_channel() {
        use crate::image_texture::Wrap;
        // 2x1: left texel red-ish, right texel with a distinct green channel.
        let img = ImageTexture::new(2, 1, vec![[0.5, 0.1, 0.2, 1.0], [0.0, 0.8, 0.4, 0.5]], Wrap::Clamp).unwrap();
        let t = Texture::Image {
            image: Arc::new(img.clone()),
            factor: Vec3::new(2.0, 1.0, 1.0),
            channel: None,
        };
        let left = t.eval(Vec2::new(0.25, 0.5));
        assert!((left - Vec3::new(1.0, 0.1, 0.2)).length() < 1e-6, "{left}");
        let g = Texture::Image {
            image: Arc::new(img),
            factor: Vec3::ONE,
            channel: Some(1),
        };
        assert!((g.eval(Vec2::new(0.75, 0.5)) - Vec3::splat(0.8)).length() < 1e-6);
        assert_eq!(g.max_value(), Vec3::splat(0.8));
    }
}
