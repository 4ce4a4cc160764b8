//! PCG32, the crate's pseudo-random generator, and the 64-bit mixer that seeds it.
//!
//! Determinism: every pixel gets its own generator, seeded from (seed, pixel index) by a
//! hash, so the image does not depend on how pixels are spread over threads.

/// PCG32 (O'Neill 2014): small state, good statistical quality, cheap to seed per pixel.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: spreads nearby seeds (neighbouring pixels) into unrelated states.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    pub fn new(seed: u64, stream: u64) -> Rng {
        let mut rng = Rng {
            state: 0,
            inc: (mix64(stream) << 1) | 1,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(mix64(seed));
        rng.next_u32();
        rng
    }

    /// The generator for one pixel of a render with the given seed.
    pub fn for_pixel(seed: u64, pixel_index: u64) -> Rng {
        Rng::new(mix64(seed ^ mix64(pixel_index)), pixel_index)
    }

    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1): 24 random bits, so 1.0 is never returned.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    pub fn next_2d(&mut self) -> [f32; 2] {
        [self.next_f32(), self.next_f32()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_in_range() {
        let mut a = Rng::for_pixel(7, 12);
        let mut b = Rng::for_pixel(7, 12);
        let mut c = Rng::for_pixel(7, 13);
        let xs: Vec<f32> = (0..100).map(|_| a.next_f32()).collect();
        let ys: Vec<f32> = (0..100).map(|_| b.next_f32()).collect();
        let zs: Vec<f32> = (0..100).map(|_| c.next_f32()).collect();
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
    }

    #[test]
    fn rng_mean_and_variance_are_uniform() {
        let mut r = Rng::new(1, 2);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.next_f32() as f64).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "variance {var}");
    }
}
