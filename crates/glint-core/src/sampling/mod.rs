//! Random numbers and sampling: the generator ([`rng`]), warps of the unit square
//! ([`warps`]), the per-pixel samplers (independent or Owen-scrambled Sobol, [`sampler`]) and
//! tabulated distributions ([`distribution`]).

pub mod distribution;
pub mod rng;
pub mod sampler;
pub mod warps;

pub use rng::{mix64, Rng};
pub use warps::{concentric_disk, sample_cone, sample_cosine_hemisphere, sample_sphere};

/// A source of the random numbers one sample (one camera path) consumes, dimension by
/// dimension: a plain generator ([`Rng`]) or a low-discrepancy sequence
/// ([`crate::sampling::sampler::PixelSampler`]).
pub trait Sampler {
    fn next_1d(&mut self) -> f32;
    fn next_2d(&mut self) -> [f32; 2];
}

impl Sampler for Rng {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        self.next_f32()
    }
    #[inline]
    fn next_2d(&mut self) -> [f32; 2] {
        Rng::next_2d(self)
    }
}

impl Sampler for crate::sampling::sampler::PixelSampler {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        crate::sampling::sampler::PixelSampler::next_1d(self)
    }
    #[inline]
    fn next_2d(&mut self) -> [f32; 2] {
        crate::sampling::sampler::PixelSampler::next_2d(self)
    }
}
