//! The film: a grid of linear RGB pixels, row-major, top row first; and the
//! [`Accumulator`] a progressive render adds its samples to, which can become a film at any
//! moment and be saved and restored (checkpoints).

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

/// The running sums of one pixel. Sums are f64 so that a million samples still add exactly
/// enough, and so that adding them in the same order always gives the same bits (resume).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelState {
    /// Sum of filter weight x radiance.
    pub sum: [f64; 3],
    /// Sum of filter weights.
    pub weight: f64,
    /// Sum and sum of squares of the samples' luminance (for the noise estimate).
    pub lum_sum: f64,
    pub lum_sq: f64,
    /// Samples taken (all of them, including dropped non-finite ones).
    pub samples: u32,
    /// Adaptive sampling has judged this pixel converged: it takes no more samples.
    pub converged: bool,
    /// Sums of the auxiliary albedo, normal and depth (see `integrator::path::FirstHit`).
    pub albedo: [f32; 3],
    pub normal: [f32; 3],
    pub depth: f32,
}

impl PixelState {
    /// The pixel's estimate: weighted mean radiance.
    pub fn mean(&self) -> [f32; 3] {
        if self.weight == 0.0 {
            return [0.0; 3];
        }
        self.sum.map(|c| (c / self.weight) as f32)
    }

    /// Relative standard error of the pixel's mean luminance (the adaptive sampler's
    /// noise estimate); `floor` keeps near-black pixels from looking infinitely noisy.
    pub fn relative_error(&self, floor: f64) -> f64 {
        let n = self.samples as f64;
        if n < 2.0 {
            return f64::INFINITY;
        }
        let mean = self.lum_sum / n;
        let var = ((self.lum_sq - self.lum_sum * mean) / (n - 1.0)).max(0.0);
        (var / n).sqrt() / mean.abs().max(floor)
    }
}

/// Everything a render has gathered so far, pixel by pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Accumulator {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<PixelState>,
}

/// Why a checkpoint could not be restored.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointError(pub String);

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckpointError {}

const CHECKPOINT_MAGIC: &[u8; 8] = b"GLINTCK1";
const PIXEL_BYTES: usize = 8 * 6 + 4 + 1 + 4 * 7;

impl Accumulator {
    pub fn new(width: u32, height: u32) -> Accumulator {
        Accumulator {
            width,
            height,
            pixels: vec![PixelState::default(); width as usize * height as usize],
        }
    }

    /// The image so far: each pixel's weighted mean.
    pub fn film(&self) -> Film {
        Film {
            width: self.width,
            height: self.height,
            pixels: self.pixels.iter().map(PixelState::mean).collect(),
        }
    }

    /// The auxiliary images so far: (albedo, normal, depth), each the mean over samples.
    pub fn aux_films(&self) -> (Film, Film, Film) {
        let per = |f: &dyn Fn(&PixelState) -> [f32; 3]| Film {
            width: self.width,
            height: self.height,
            pixels: self
                .pixels
                .iter()
                .map(|p| {
                    let n = p.samples.max(1) as f32;
                    f(p).map(|v| v / n)
                })
                .collect(),
        };
        (per(&|p| p.albedo), per(&|p| p.normal), per(&|p| [p.depth; 3]))
    }

    /// Samples taken, over all pixels.
    pub fn total_samples(&self) -> u64 {
        self.pixels.iter().map(|p| p.samples as u64).sum()
    }

    /// Pixels adaptive sampling stopped.
    pub fn converged_pixels(&self) -> usize {
        self.pixels.iter().filter(|p| p.converged).count()
    }

    /// The state as bytes (little-endian), tagged with `fingerprint`: a hash of whatever
    /// must not change between a checkpoint and its resumption (scene, seed, sampler...).
    pub fn to_bytes(&self, fingerprint: u64) -> Vec<u8> {
        let mut out = Vec::with_capacity(32 + self.pixels.len() * PIXEL_BYTES);
        out.extend_from_slice(CHECKPOINT_MAGIC);
        out.extend_from_slice(&fingerprint.to_le_bytes());
        out.extend_from_slice(&self.width.to_le_bytes());
        out.extend_from_slice(&self.height.to_le_bytes());
        for p in &self.pixels {
            for v in p.sum.iter().chain([&p.weight, &p.lum_sum, &p.lum_sq]) {
                out.extend_from_slice(&v.to_le_bytes());
            }
            out.extend_from_slice(&p.samples.to_le_bytes());
            out.push(p.converged as u8);
            for v in p.albedo.iter().chain(&p.normal).chain([&p.depth]) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    /// Restores [`Accumulator::to_bytes`]' output, checking that it was made for a render
    /// with the same `fingerprint` and image size.
    pub fn from_bytes(bytes: &[u8], fingerprint: u64, width: u32, height: u32) -> Result<Accumulator, CheckpointError> {
        let err = |m: String| Err(CheckpointError(m));
        if bytes.len() < 24 || &bytes[..8] != CHECKPOINT_MAGIC {
            return err("not a glint checkpoint (bad magic bytes)".into());
        }
        let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().unwrap_or([0; 8]));
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap_or([0; 4]));
        if u64_at(8) != fingerprint {
            return err(
                "the checkpoint was made for a different render (scene, seed, sampler, filter, integrator, \
                 depth, size or device differ): resume with the same settings on the same device, or start afresh"
                    .into(),
            );
        }
        let (w, h) = (u32_at(16), u32_at(20));
        if (w, h) != (width, height) {
            return err(format!("the checkpoint is {w}x{h}, the render is {width}x{height}"));
        }
        let n = w as usize * h as usize;
        if bytes.len() != 24 + n * PIXEL_BYTES {
            return err(format!(
                "the checkpoint is truncated or corrupt: {} bytes, expected {}",
                bytes.len(),
                24 + n * PIXEL_BYTES
            ));
        }
        let mut pixels = Vec::with_capacity(n);
        for k in 0..n {
            let b = 24 + k * PIXEL_BYTES;
            let f = |i: usize| f64::from_le_bytes(bytes[b + 8 * i..b + 8 * i + 8].try_into().unwrap_or([0; 8]));
            let g = |i: usize| {
                let o = b + 53 + 4 * i;
                f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]))
            };
            pixels.push(PixelState {
                sum: [f(0), f(1), f(2)],
                weight: f(3),
                lum_sum: f(4),
                lum_sq: f(5),
                samples: u32_at(b + 48),
                converged: bytes[b + 52] != 0,
                albedo: [g(0), g(1), g(2)],
                normal: [g(3), g(4), g(5)],
                depth: g(6),
            });
        }
        Ok(Accumulator {
            width: w,
            height: h,
            pixels,
        })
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

    #[test]
    fn checkpoint_round_trips_and_checks_its_tag() {
        let mut a = Accumulator::new(3, 2);
        a.pixels[4] = PixelState {
            sum: [1.5, -2.0, 1e-300],
            weight: 7.0,
            lum_sum: 3.0,
            lum_sq: 9.5,
            samples: 12,
            converged: true,
            albedo: [0.1, 0.2, 0.3],
            normal: [0.0, 1.0, 0.0],
            depth: 4.5,
        };
        let bytes = a.to_bytes(42);
        assert_eq!(Accumulator::from_bytes(&bytes, 42, 3, 2).unwrap(), a);
        assert!(Accumulator::from_bytes(&bytes, 43, 3, 2)
            .unwrap_err()
            .0
            .contains("different render"));
        assert!(Accumulator::from_bytes(&bytes, 42, 2, 3).unwrap_err().0.contains("3x2"));
        assert!(Accumulator::from_bytes(&bytes[..bytes.len() - 1], 42, 3, 2)
            .unwrap_err()
            .0
            .contains("truncated"));
        assert!(Accumulator::from_bytes(b"hello", 42, 3, 2).is_err());
    }

    #[test]
    fn relative_error_of_a_pixel() {
        let mut p = PixelState::default();
        assert!(p.relative_error(1e-3).is_infinite());
        // Samples 1 and 3: mean 2, sample variance 2, standard error 1, relative 0.5.
        p.samples = 2;
        p.lum_sum = 4.0;
        p.lum_sq = 10.0;
        assert!((p.relative_error(1e-3) - 0.5).abs() < 1e-12);
    }
}
