//! Per-sample random numbers for the renderer: a padded, Owen-scrambled Sobol (0,2)-sequence
//! (the default) or independent PCG32 numbers.
//!
//! A [`PixelSampler`] hands out the numbers of one camera path (one sample of one pixel).
//! Every value is a pure function of (kind, seed, pixel index, sample index, dimension), so a
//! render is the same whatever the thread count, the pass boundaries or the resume point.
//!
//! # The Sobol construction
//!
//! Each call to [`PixelSampler::next_2d`] (or [`PixelSampler::next_1d`]) takes the next
//! *dimension index* `d` (0, 1, 2, ... without bound; one per call, whether 1D or 2D). From
//! (seed, pixel, d) a hash gives three 32-bit seeds:
//!
//! 1. the sample index `i` is shuffled, `i' = owen(i, seed_shuffle)`, where `owen` is a
//!    hash-based nested uniform (Owen) scramble of the bits of `i` read as the digits of a
//!    base-2 fraction from the *least* significant end. Such a scramble maps every aligned block
//!    `[j 2^k, (j+1) 2^k)` of indices onto another aligned block of the same size, in particular
//!    the first `2^k` samples onto one aligned block;
//! 2. the point `i'` of the first two Sobol dimensions is taken: dimension 0 is the van der
//!    Corput radical inverse (bit reversal), dimension 1 uses the generator matrix of the
//!    primitive polynomial `x + 1` (the Pascal matrix mod 2). Together they form a
//!    (0,2)-sequence, so every aligned block of `2^k` points is a (0,k,2)-net;
//! 3. each coordinate is Owen-scrambled with its own seed, which keeps the net property.
//!
//! So the first `2^k` samples of each pixel and dimension pair are a (0,k,2)-net for every `k`
//! (the renderer is progressive and need not know the sample count), while the shuffle (per
//! pixel and per dimension) decorrelates dimension pairs from each other and pixels from their
//! neighbours. This is the "padded" layout of Burley, *Practical Hash-based Owen Scrambling*
//! (JCGT 2020) and pbrt-v4's `PaddedSobolSampler`. The scrambling hash is the Laine–Karras style
//! construction (Laine & Karras 2011) with the improved constants of N. Vegdahl, as in pbrt-v4.

use crate::sampling::{mix64, Rng};

/// Which sequence a [`PixelSampler`] draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SamplerKind {
    /// Padded Owen-scrambled Sobol (0,2)-sequence (see the module documentation).
    #[default]
    Sobol,
    /// Independent uniform numbers (PCG32 seeded from seed, pixel and sample index).
    Independent,
}

impl SamplerKind {
    /// The names accepted by [`SamplerKind::from_name`], in the order of the enum.
    pub const NAMES: &'static [&'static str] = &["sobol", "independent"];

    pub fn name(&self) -> &'static str {
        match self {
            SamplerKind::Sobol => "sobol",
            SamplerKind::Independent => "independent",
        }
    }

    /// The kind with the given name (case-insensitive; "random" is accepted for independent).
    pub fn from_name(s: &str) -> Option<SamplerKind> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sobol" => Some(SamplerKind::Sobol),
            "independent" | "random" => Some(SamplerKind::Independent),
            _ => None,
        }
    }
}

/// The random numbers of ONE sample (one camera path) of one pixel. Constructed fresh per
/// sample; cheap (no allocation). The value of every dimension is a pure function of
/// (kind, seed, pixel_index, sample_index, dimension).
#[derive(Clone, Debug)]
pub struct PixelSampler {
    inner: Inner,
    /// Hash of (seed, pixel).
    pixel_hash: u64,
    /// Sobol only: the pixel's scramble seeds.
    seeds: SeedCache,
}

#[derive(Clone, Debug)]
enum Inner {
    Sobol {
        /// The sample index with its bits reversed: every dimension's index shuffle starts
        /// from it, so it is reversed once per sample, not once per dimension.
        reversed_index: u32,
        /// The next dimension index.
        dimension: u64,
        /// The values of dimensions `batch_start .. batch_start + BATCH`, computed together.
        batch: Batch,
    },
    Independent(Rng),
}

/// Dimensions computed at once. Each value is a chain of about twenty dependent integer
/// operations; computing eight independent chains side by side (SIMD lanes where the
/// processor has AVX2) costs little more than one, and a path's next draws are the next
/// dimensions. The values are the same as one at a time (integer arithmetic is exact).
const BATCH: usize = 8;

#[derive(Clone, Debug)]
struct Batch {
    start: u64,
    /// False until the first draw of a sample fills it.
    filled: bool,
    points: [[f32; 2]; BATCH],
}

impl Batch {
    const EMPTY: Batch = Batch {
        start: 0,
        filled: false,
        points: [[0.0; 2]; BATCH],
    };
}

/// Dimensions whose scramble seeds a sampler keeps (paths of a few bounces use fewer).
const CACHED_DIMENSIONS: usize = 32;

/// The scramble seeds of a pixel's first dimensions, filled as the first sample asks for them
/// and reused by the pixel's later samples ([`PixelSampler::restart`]): they depend on the
/// seed and the pixel, not on the sample, and each costs two 64-bit hashes.
#[derive(Clone, Debug)]
struct SeedCache {
    filled: usize,
    seeds: [(u32, u32, u32); CACHED_DIMENSIONS],
}

impl SeedCache {
    const EMPTY: SeedCache = SeedCache {
        filled: 0,
        seeds: [(0, 0, 0); CACHED_DIMENSIONS],
    };

    /// [`dimension_seeds`], from the cache where it holds them. Dimensions are asked for in
    /// order, so the cache fills from 0 up.
    #[inline]
    fn get(&mut self, pixel_hash: u64, dimension: u64) -> (u32, u32, u32) {
        let d = dimension as usize;
        if d < self.filled {
            return self.seeds[d];
        }
        let s = dimension_seeds(pixel_hash, dimension);
        if d == self.filled && d < CACHED_DIMENSIONS {
            self.seeds[d] = s;
            self.filled += 1;
        }
        s
    }
}

impl PixelSampler {
    pub fn new(kind: SamplerKind, seed: u64, pixel_index: u64, sample_index: u32) -> PixelSampler {
        let pixel_hash = mix64(seed ^ mix64(pixel_index ^ 0x5851_f42d_4c95_7f2d));
        let inner = match kind {
            SamplerKind::Sobol => Inner::Sobol {
                reversed_index: sample_index.reverse_bits(),
                dimension: 0,
                batch: Batch::EMPTY,
            },
            SamplerKind::Independent => Inner::Independent(Rng::new(pixel_hash, sample_index as u64)),
        };
        PixelSampler {
            inner,
            pixel_hash,
            seeds: SeedCache::EMPTY,
        }
    }

    /// Starts sample `sample_index` of the same pixel: the same numbers as a new sampler for
    /// it, reusing the scramble seeds already computed.
    pub fn restart(&mut self, sample_index: u32) {
        match &mut self.inner {
            Inner::Sobol {
                reversed_index,
                dimension,
                batch,
            } => {
                *reversed_index = sample_index.reverse_bits();
                *dimension = 0;
                batch.filled = false;
            }
            Inner::Independent(rng) => *rng = Rng::new(self.pixel_hash, sample_index as u64),
        }
    }

    /// The next dimension, uniform in [0, 1) (never 1.0; 24 bits): for Sobol, the first
    /// coordinate of the dimension's point.
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        match &mut self.inner {
            Inner::Sobol { .. } => self.next_sobol()[0],
            Inner::Independent(rng) => rng.next_f32(),
        }
    }

    /// The next two dimensions as one point in [0, 1)^2; for Sobol a (0,2)-sequence pair.
    #[inline]
    pub fn next_2d(&mut self) -> [f32; 2] {
        match &mut self.inner {
            Inner::Sobol { .. } => self.next_sobol(),
            Inner::Independent(rng) => rng.next_2d(),
        }
    }

    /// The point of the next Sobol dimension, from the batch (refilled when used up).
    #[inline(always)]
    // Lane loops fill several arrays in lockstep: an index reads best (and vectorises).
    #[allow(clippy::needless_range_loop)]
    fn next_sobol(&mut self) -> [f32; 2] {
        let Inner::Sobol {
            reversed_index,
            dimension,
            batch,
        } = &mut self.inner
        else {
            unreachable!("only called for the Sobol sampler")
        };
        let d = *dimension;
        *dimension += 1;
        if !batch.filled || d >= batch.start + BATCH as u64 {
            let mut seeds = [[0u32; BATCH]; 3];
            for k in 0..BATCH {
                let (shuffle, sx, sy) = self.seeds.get(self.pixel_hash, d + k as u64);
                (seeds[0][k], seeds[1][k], seeds[2][k]) = (shuffle, sx, sy);
            }
            batch.points = sobol_points(*reversed_index, &seeds);
            batch.start = d;
            batch.filled = true;
        }
        batch.points[(d - batch.start) as usize]
    }
}

/// The scrambled Sobol points of [`BATCH`] dimensions of one sample, from the reversed
/// sample index and each dimension's (shuffle, x, y) seeds: AVX2 lanes where the processor
/// has them, else whatever the compiler makes of the portable loop (the same integers).
#[inline]
fn sobol_points(reversed_index: u32, seeds: &[[u32; BATCH]; 3]) -> [[f32; 2]; BATCH] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        return unsafe { sobol_points_avx2(reversed_index, seeds) };
    }
    sobol_points_portable(reversed_index, seeds)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sobol_points_avx2(reversed_index: u32, seeds: &[[u32; BATCH]; 3]) -> [[f32; 2]; BATCH] {
    sobol_points_portable(reversed_index, seeds)
}

/// One dimension's point per lane: owen_scramble(v, s) = rev(nested(rev(v), s)), with the
/// reversals that cancel left out (the same values, fewer instructions).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn sobol_points_portable(reversed_index: u32, seeds: &[[u32; BATCH]; 3]) -> [[f32; 2]; BATCH] {
    let mut x = [0u32; BATCH];
    let mut y = [0u32; BATCH];
    for k in 0..BATCH {
        let i = nested(reversed_index, seeds[0][k]).reverse_bits();
        x[k] = nested(i, seeds[1][k]).reverse_bits();
        y[k] = nested(sobol_dim1_reversed(i), seeds[2][k]).reverse_bits();
    }
    let mut out = [[0.0f32; 2]; BATCH];
    for k in 0..BATCH {
        out[k] = [to_unit(x[k]), to_unit(y[k])];
    }
    out
}

/// Seeds for the index shuffle and the two coordinate scrambles of one dimension index.
#[inline]
fn dimension_seeds(pixel_hash: u64, dimension: u64) -> (u32, u32, u32) {
    let h1 = mix64(pixel_hash ^ dimension.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let h2 = mix64(h1 ^ 0xd1b5_4a32_d192_ed03);
    (h1 as u32, (h1 >> 32) as u32, h2 as u32)
}

/// 24 high bits as a float in [0, 1): exact, and never 1.0.
#[inline]
fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Generator matrix of Sobol dimension 1 (primitive polynomial x + 1, all initial direction
/// numbers 1): column j is `v_j`, with `v_0 = 1 << 31` and `v_{j+1} = v_j ^ (v_j >> 1)`.
/// The reference of the tests; the sampler computes the product by [`sobol_dim1_reversed`].
#[cfg(test)]
const SOBOL_DIM1: [u32; 32] = {
    let mut m = [0u32; 32];
    let mut v = 1u32 << 31;
    let mut j = 0;
    while j < 32 {
        m[j] = v;
        v ^= v >> 1;
        j += 1;
    }
    m
};

/// Sobol dimension 1 of `index`, as a 32-bit fraction.
#[inline]
#[cfg(test)]
fn sobol_dim1(mut index: u32) -> u32 {
    let mut x = 0;
    while index != 0 {
        let j = index.trailing_zeros();
        x ^= SOBOL_DIM1[j as usize];
        index &= index - 1;
    }
    x
}

/// Hash-based nested uniform (Owen) scramble of a 32-bit fraction `v` (most significant bit
/// first). In bit-reversed order every step changes bit `b` only as a function of the bits
/// below it (adding a seed, multiplying by an odd number, xor with an even multiple), so each
/// output digit is the input digit flipped by a function of the digits before it: a nested
/// uniform scramble, with the flips chosen by a hash of the seed.
#[inline]
#[cfg(test)]
fn owen_scramble(v: u32, seed: u32) -> u32 {
    nested(v.reverse_bits(), seed).reverse_bits()
}

/// The scramble in bit-reversed order (see [`owen_scramble`]).
#[inline]
fn nested(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// `sobol_dim1(index).reverse_bits()` in five shift-and-xor steps. Bit (31 - i) of column
/// v_j is set exactly when i is a submask of j (Lucas's theorem, checked by a test below),
/// so bit i of the reversed result is the xor of the index bits j that are supermasks of i:
/// the "sum over supersets" of the index's bits, one step per bit of the bit position.
/// No table lookups, so the batch of [`sobol_points_portable`] runs in SIMD lanes.
#[inline(always)]
fn sobol_dim1_reversed(index: u32) -> u32 {
    let mut x = index;
    x ^= (x >> 1) & 0x5555_5555;
    x ^= (x >> 2) & 0x3333_3333;
    x ^= (x >> 4) & 0x0f0f_0f0f;
    x ^= (x >> 8) & 0x00ff_00ff;
    x ^= x >> 16;
    x
}

/// The former byte tables of [`sobol_dim1_reversed`], kept as a second reference.
#[cfg(test)]
const SOBOL_DIM1_REV_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut v = 0;
        while v < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if v & (1 << bit) != 0 {
                    x ^= SOBOL_DIM1[8 * byte + bit].reverse_bits();
                }
                bit += 1;
            }
            t[byte][v] = x;
            v += 1;
        }
        byte += 1;
    }
    t
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::pearson;

    const PIXELS: [u64; 5] = [0, 1, 7, 12_345, 0xdead_beef_cafe];

    /// The first `n` points of dimension pair `pair` (after `pair` earlier 2D calls).
    fn points(kind: SamplerKind, seed: u64, pixel: u64, pair: usize, range: std::ops::Range<u32>) -> Vec<[f32; 2]> {
        range
            .map(|i| {
                let mut s = PixelSampler::new(kind, seed, pixel, i);
                for _ in 0..pair {
                    s.next_2d();
                }
                s.next_2d()
            })
            .collect()
    }

    /// Whether every elementary interval of area 2^-k (all shapes 2^-a x 2^-b, a + b = k)
    /// holds exactly one of the 2^k points.
    fn is_02_net(pts: &[[f32; 2]], k: u32) -> bool {
        assert_eq!(pts.len(), 1 << k);
        for a in 0..=k {
            let b = k - a;
            let mut counts = vec![0u32; 1 << k];
            for p in pts {
                let cx = (p[0] * (1u32 << a) as f32) as usize;
                let cy = (p[1] * (1u32 << b) as f32) as usize;
                counts[cx + (cy << a)] += 1;
            }
            if counts.iter().any(|&c| c != 1) {
                return false;
            }
        }
        true
    }

    fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let ma = a.iter().sum::<f64>() / n;
        let mb = b.iter().sum::<f64>() / n;
        let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    }

    fn chi_square(counts: &[u32], expected: f64) -> f64 {
        pearson(counts.iter().map(|&c| c as f64), std::iter::repeat(expected))
    }

    #[test]
    fn names_round_trip() {
        for (i, name) in SamplerKind::NAMES.iter().enumerate() {
            let kind = SamplerKind::from_name(name).unwrap();
            assert_eq!(kind.name(), *name);
            assert_eq!(SamplerKind::NAMES.iter().position(|n| *n == kind.name()), Some(i));
        }
        assert_eq!(SamplerKind::from_name("Sobol"), Some(SamplerKind::Sobol));
        assert_eq!(SamplerKind::from_name("halton"), None);
        assert_eq!(SamplerKind::default(), SamplerKind::Sobol);
    }

    #[test]
    fn sobol_dim1_matches_the_pascal_matrix() {
        // Column j of the generator is binomial(j, i) mod 2 in row i: bit (31 - i) of v_j is set
        // exactly when i is a submask of j (Lucas's theorem).
        for (j, &v) in SOBOL_DIM1.iter().enumerate() {
            for i in 0..32 {
                let bit = (v >> (31 - i)) & 1;
                assert_eq!(bit == 1, i & j == i, "column {j} row {i}");
            }
        }
        // The first points of the unscrambled sequence (Joe & Kuo's dimension 2).
        let first: Vec<u32> = (0..8).map(|i| sobol_dim1(i) >> 29).collect();
        assert_eq!(first, [0, 4, 6, 2, 5, 1, 3, 7]);
    }

    /// A restarted sampler (with its cached seeds) gives exactly a new sampler's numbers, for
    /// paths longer than the cache too, and for both kinds.
    #[test]
    fn restart_equals_a_new_sampler() {
        for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
            let mut reused = PixelSampler::new(kind, 7, 1234, 0);
            for index in [0u32, 1, 2, 5, 100, 3] {
                reused.restart(index);
                let mut fresh = PixelSampler::new(kind, 7, 1234, index);
                // Uneven lengths: later samples read past what earlier ones cached.
                for d in 0..(20 + 7 * index as usize % 40) {
                    let (a, b) = if d % 3 == 0 {
                        (vec![reused.next_1d()], vec![fresh.next_1d()])
                    } else {
                        (reused.next_2d().to_vec(), fresh.next_2d().to_vec())
                    };
                    assert_eq!(a, b, "{kind:?} sample {index} dimension {d}");
                }
            }
        }
    }

    #[test]
    fn superset_sums_equal_the_bit_loop_and_the_byte_tables() {
        let mut rng = Rng::new(5, 6);
        for i in (0..4096)
            .chain((0..4096).map(|_| rng.next_u32()))
            .chain([u32::MAX, 1 << 31])
        {
            assert_eq!(sobol_dim1_reversed(i), sobol_dim1(i).reverse_bits(), "{i}");
            let b = i.to_le_bytes();
            let tables = (0..4).fold(0, |x, k| x ^ SOBOL_DIM1_REV_BYTES[k][b[k] as usize]);
            assert_eq!(sobol_dim1_reversed(i), tables, "{i}");
        }
    }

    /// The batched points equal the one-dimension-at-a-time construction (the sampler before
    /// batching), on both code paths, for every lane and for dimensions past the seed cache.
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn batches_equal_one_dimension_at_a_time() {
        let one = |pixel_hash: u64, index: u32, d: u64| -> [f32; 2] {
            let (shuffle, sx, sy) = dimension_seeds(pixel_hash, d);
            let i = nested(index.reverse_bits(), shuffle).reverse_bits();
            [
                to_unit(owen_scramble(i.reverse_bits(), sx)),
                to_unit(owen_scramble(sobol_dim1(i), sy)),
            ]
        };
        let mut rng = Rng::new(11, 12);
        for _ in 0..200 {
            let (seed, pixel, index) = (rng.next_u32() as u64, rng.next_u32() as u64 % 4096, rng.next_u32());
            let mut s = PixelSampler::new(SamplerKind::Sobol, seed, pixel, index);
            let pixel_hash = s.pixel_hash;
            for d in 0..45u64 {
                let got = if d % 3 == 1 {
                    [s.next_1d(), one(pixel_hash, index, d)[1]]
                } else {
                    s.next_2d()
                };
                assert_eq!(got, one(pixel_hash, index, d), "dimension {d}");
            }
            let mut seeds = [[0u32; BATCH]; 3];
            for k in 0..BATCH {
                let (a, b, c) = dimension_seeds(pixel_hash, k as u64);
                (seeds[0][k], seeds[1][k], seeds[2][k]) = (a, b, c);
            }
            assert_eq!(
                sobol_points(index.reverse_bits(), &seeds),
                sobol_points_portable(index.reverse_bits(), &seeds)
            );
        }
    }

    #[test]
    fn owen_scramble_is_nested() {
        // Two fractions sharing their first m digits still share them after the scramble, and
        // their digit m+1 (where they differ) still differs.
        let mut rng = Rng::new(1, 1);
        for _ in 0..2000 {
            let seed = rng.next_u32();
            let a = rng.next_u32();
            let m = rng.next_u32() % 32;
            let low = rng.next_u32().checked_shr(m + 1).unwrap_or(0);
            let b = a ^ (1u32 << (31 - m)) ^ low;
            let (sa, sb) = (owen_scramble(a, seed), owen_scramble(b, seed));
            let diff = sa ^ sb;
            assert_eq!(diff.leading_zeros(), m, "a {a:#x} b {b:#x} m {m}");
        }
    }

    #[test]
    fn values_lie_in_unit_interval() {
        for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
            for pixel in PIXELS {
                for i in (0..300).chain([u32::MAX - 1, u32::MAX]) {
                    let mut s = PixelSampler::new(kind, 3, pixel, i);
                    for _ in 0..20 {
                        let x = s.next_1d();
                        let [y, z] = s.next_2d();
                        for v in [x, y, z] {
                            assert!((0.0..1.0).contains(&v), "{kind:?} {v}");
                        }
                    }
                }
            }
        }
        assert!(to_unit(u32::MAX) < 1.0);
    }

    #[test]
    fn deterministic_and_different_across_inputs() {
        let seq = |kind, seed, pixel, i| {
            let mut s = PixelSampler::new(kind, seed, pixel, i);
            let mut v = Vec::new();
            for _ in 0..10 {
                v.push(s.next_1d());
                v.extend(s.next_2d());
            }
            v
        };
        for kind in [SamplerKind::Sobol, SamplerKind::Independent] {
            let base = seq(kind, 5, 100, 17);
            assert_eq!(base, seq(kind, 5, 100, 17));
            for other in [seq(kind, 6, 100, 17), seq(kind, 5, 101, 17), seq(kind, 5, 100, 18)] {
                let same = base.iter().zip(&other).filter(|(a, b)| a == b).count();
                assert!(same <= 1, "{kind:?}: {same} equal values");
            }
            // A clone continues with the same numbers.
            let mut a = PixelSampler::new(kind, 1, 2, 3);
            a.next_2d();
            let mut b = a.clone();
            assert_eq!(a.next_2d(), b.next_2d());
            assert_eq!(a.next_1d(), b.next_1d());
        }
        // The two kinds are different sequences.
        assert_ne!(
            seq(SamplerKind::Sobol, 5, 100, 17),
            seq(SamplerKind::Independent, 5, 100, 17)
        );
    }

    #[test]
    fn sobol_prefixes_are_02_nets() {
        for seed in [0, 42] {
            for pixel in PIXELS {
                for pair in 0..6 {
                    let pts = points(SamplerKind::Sobol, seed, pixel, pair, 0..1024);
                    for k in 2..=10 {
                        let n = 1usize << k;
                        assert!(is_02_net(&pts[..n], k), "seed {seed} pixel {pixel} pair {pair} k {k}");
                        // The next aligned block is a net too (a progressive render's later passes).
                        if 2 * n <= pts.len() {
                            assert!(is_02_net(&pts[n..2 * n], k), "second block, pair {pair} k {k}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn independent_is_not_a_net() {
        // The stratification check has teeth: independent points fail it.
        let pts = points(SamplerKind::Independent, 0, 3, 0, 0..256);
        assert!(!is_02_net(&pts, 8));
        assert!(!is_02_net(&pts[..16], 4));
    }

    #[test]
    fn sobol_1d_prefixes_are_stratified_and_interleave_with_2d() {
        for pixel in PIXELS {
            for k in 1..=10u32 {
                let n = 1u32 << k;
                for slot in 0..4 {
                    // Dimension `slot` drawn as 1D after `slot` 2D draws.
                    let mut seen = vec![false; n as usize];
                    for i in 0..n {
                        let mut s = PixelSampler::new(SamplerKind::Sobol, 9, pixel, i);
                        for _ in 0..slot {
                            s.next_2d();
                        }
                        let x = s.next_1d();
                        let cell = (x * n as f32) as usize;
                        assert!(!seen[cell], "pixel {pixel} k {k} slot {slot}");
                        seen[cell] = true;
                    }
                }
            }
        }
        // A 2D draw after a 1D draw is still a net.
        let pts: Vec<[f32; 2]> = (0..256)
            .map(|i| {
                let mut s = PixelSampler::new(SamplerKind::Sobol, 9, 4, i);
                s.next_1d();
                s.next_2d()
            })
            .collect();
        assert!(is_02_net(&pts, 8));
    }

    /// Chi-square of the 1024 points (a, b) on an 8 x 8 grid.
    fn grid_chi_square(a: &[f64], b: &[f64]) -> f64 {
        let mut counts = [0u32; 64];
        for (x, y) in a.iter().zip(b) {
            counts[(x * 8.0) as usize + 8 * (y * 8.0) as usize] += 1;
        }
        chi_square(&counts, a.len() as f64 / 64.0)
    }

    #[test]
    fn sobol_dimension_pairs_are_uncorrelated() {
        let n = 1024;
        let (mut sum_r2, mut sum_chi2, mut count) = (0.0, 0.0, 0);
        for pixel in (0..60).chain(PIXELS) {
            let pairs: Vec<Vec<[f32; 2]>> = (0..5).map(|p| points(SamplerKind::Sobol, 1, pixel, p, 0..n)).collect();
            let coord = |p: usize, c: usize| -> Vec<f64> { pairs[p].iter().map(|q| q[c] as f64).collect() };
            for p in 0..5 {
                for q in p + 1..5 {
                    for (c, d) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        let (a, b) = (coord(p, c), coord(q, d));
                        let r = correlation(&a, &b);
                        sum_r2 += r * r;
                        count += 1;
                        // Independent points: r has standard deviation 1/32; a few cases here reach
                        // 0.17 (heavier tail, see below), the aggregate is checked after the loop.
                        assert!(r.abs() < 0.25, "pixel {pixel} pairs {p}.{c} {q}.{d}: r = {r}");
                        // Cross-dimension projections fill the square like random points (63
                        // degrees of freedom; an unshuffled sequence gives 7168). The tail is
                        // heavier than for independent points (a few cases near 200): that is the
                        // family of nested index permutations, and a fully random nested scramble
                        // in place of the hash shows the same.
                        let chi2 = grid_chi_square(&a, &b);
                        sum_chi2 += chi2;
                        assert!(chi2 < 300.0, "pixel {pixel} pairs {p}.{c} {q}.{d}: chi2 = {chi2}");
                    }
                }
            }
        }
        // Over all pixels and pairs: close to the 1/32 = 0.031 of independent points (the
        // index shuffle is a restricted family of permutations, so slightly above).
        let rms = (sum_r2 / count as f64).sqrt();
        let mean_chi2 = sum_chi2 / count as f64;
        eprintln!("dimension pairs, {count} cases: rms correlation {rms:.4}, mean grid chi2 {mean_chi2:.1} (iid: 63)");
        assert!(rms < 0.05, "rms correlation {rms}");
        assert!(mean_chi2 < 70.0, "mean chi2 {mean_chi2}");
    }

    #[test]
    fn unshuffled_padding_would_be_caught() {
        // Without the per-dimension index shuffle, two dimensions are Owen scrambles of the same
        // van der Corput points: their leading digits determine each other, and the grid test
        // above sees it (all points in 8 of the 64 cells: chi2 = 7168).
        let i_pts: Vec<u32> = (0..1024).collect();
        let a: Vec<f64> = i_pts
            .iter()
            .map(|&i| to_unit(owen_scramble(i.reverse_bits(), 77)) as f64)
            .collect();
        let b: Vec<f64> = i_pts
            .iter()
            .map(|&i| to_unit(owen_scramble(i.reverse_bits(), 91)) as f64)
            .collect();
        assert!(grid_chi_square(&a, &b) > 1000.0);
    }

    #[test]
    fn sobol_pixels_are_decorrelated() {
        // The same sample and dimension across neighbouring pixels: uniform, uncorrelated.
        for i in [0u32, 1, 5] {
            let vals: Vec<f64> = (0..4096u64)
                .map(|p| PixelSampler::new(SamplerKind::Sobol, 2, p, i).next_2d()[0] as f64)
                .collect();
            let mut counts = [0u32; 32];
            for v in &vals {
                counts[(v * 32.0) as usize] += 1;
            }
            let chi2 = chi_square(&counts, 4096.0 / 32.0);
            assert!(chi2 < 70.0, "sample {i}: chi2 = {chi2}"); // 31 dof, 99.99% quantile ~ 67
            let r = correlation(&vals[..4095], &vals[1..]);
            assert!(r.abs() < 0.06, "sample {i}: neighbour correlation {r}");
        }
    }

    /// RMSE over `pixels` pixels of the `spp`-sample estimate of `f` over dimension pair `pair`.
    fn rmse(kind: SamplerKind, pair: usize, spp: u32, pixels: u64, f: impl Fn(f64, f64) -> f64, exact: f64) -> f64 {
        let mut sq = 0.0;
        for pixel in 0..pixels {
            let est = points(kind, 11, pixel, pair, 0..spp)
                .iter()
                .map(|p| f(p[0] as f64, p[1] as f64))
                .sum::<f64>()
                / spp as f64;
            sq += (est - exact).powi(2);
        }
        (sq / pixels as f64).sqrt()
    }

    #[test]
    fn sobol_converges_faster_than_independent() {
        // Gaussian bump: separable, so its exact integral is the square of a 1D integral,
        // computed here by composite Simpson quadrature.
        let (cx, cy, s) = (0.45, 0.6, 0.15);
        let g = |t: f64, c: f64| (-(t - c) * (t - c) / (2.0 * s * s)).exp();
        let simpson = |c: f64| {
            let m = 10_000;
            let h = 1.0 / m as f64;
            (0..=m)
                .map(|j| {
                    let w = if j == 0 || j == m {
                        1.0
                    } else if j % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * g(j as f64 * h, c)
                })
                .sum::<f64>()
                * h
                / 3.0
        };
        let bump_exact = simpson(cx) * simpson(cy);
        let bump = |x: f64, y: f64| g(x, cx) * g(y, cy);
        let product = |x: f64, y: f64| x * y;
        for pair in [0, 3] {
            for (name, f, exact) in [
                ("bump", &bump as &dyn Fn(f64, f64) -> f64, bump_exact),
                ("x*y", &product, 0.25),
            ] {
                let sobol = rmse(SamplerKind::Sobol, pair, 256, 256, f, exact);
                let indep = rmse(SamplerKind::Independent, pair, 256, 256, f, exact);
                let ratio = sobol / indep;
                // Convergence rate: from 64 to 256 spp independent RMSE halves (N^-1/2), Owen-
                // scrambled Sobol's falls about 8-fold on smooth integrands (N^-3/2).
                let sobol_64 = rmse(SamplerKind::Sobol, pair, 64, 256, f, exact);
                let rate = sobol / sobol_64;
                eprintln!(
                    "{name} pair {pair}: RMSE at 256 spp sobol {sobol:.3e} independent {indep:.3e} ratio {ratio:.4}; \
                     sobol RMSE(256)/RMSE(64) {rate:.3}"
                );
                assert!(ratio < 0.1, "{name} pair {pair}: ratio {ratio}");
                assert!(rate < 0.25, "{name} pair {pair}: RMSE(256)/RMSE(64) = {rate}");
            }
        }
    }

    #[test]
    fn independent_is_uniform() {
        let mut counts = [0u32; 64];
        let mut counts2 = [0u32; 256];
        let n = 200_000u32;
        for i in 0..n {
            let mut s = PixelSampler::new(SamplerKind::Independent, 8, i as u64 / 16, i % 16);
            let x = s.next_1d();
            counts[(x * 64.0) as usize] += 1;
            let [a, b] = s.next_2d();
            counts2[(a * 16.0) as usize + 16 * (b * 16.0) as usize] += 1;
        }
        let chi2 = chi_square(&counts, n as f64 / 64.0);
        assert!(chi2 < 110.0, "1D chi2 {chi2}"); // 63 dof, 99.99% quantile ~ 117
        let chi2 = chi_square(&counts2, n as f64 / 256.0);
        assert!(chi2 < 340.0, "2D chi2 {chi2}"); // 255 dof, 99.99% quantile ~ 347
    }
}
