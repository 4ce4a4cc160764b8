//! The film: a grid of linear RGB pixels, row-major, top row first.

use glam::Vec3;

#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        Vec3::from(self.pixels[(y * self.width + x) as usize])
    }

    /// Mean of all pixels, per channel.
    pub fn mean(&self) -> Vec3 {
        let sum = self.pixels.iter().fold(glam::DVec3::ZERO, |a, p| {
            a + glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
        });
        (sum / self.pixels.len().max(1) as f64).as_vec3()
    }

    /// The film scaled so that its largest value is 1 (for viewing depth images).
    pub fn normalized(&self) -> Film {
        let max = self
            .pixels
            .iter()
            .flat_map(|p| p.iter().copied())
            .filter(|v| v.is_finite())
            .fold(0.0f32, f32::max);
        let scale = if max > 0.0 { 1.0 / max } else { 1.0 };
        Film {
            width: self.width,
            height: self.height,
            pixels: self.pixels.iter().map(|p| p.map(|v| v * scale)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_normalize() {
        let mut f = Film::new(2, 1);
        f.pixels[0] = [1.0, 2.0, 4.0];
        assert_eq!(f.mean(), Vec3::new(0.5, 1.0, 2.0));
        let n = f.normalized();
        assert_eq!(n.pixels[0], [0.25, 0.5, 1.0]);
        assert_eq!(n.get(1, 0), Vec3::ZERO);
    }
}
