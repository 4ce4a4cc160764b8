//! Tabulated distributions for importance sampling: piecewise-constant densities in one and
//! two dimensions (environment maps, textures) and an alias table for O(1) discrete choices
//! (picking a light by power).
//!
//! Robustness rules shared by all three:
//! - a weight that is NaN, infinite or negative counts as 0;
//! - when every weight is 0 the distribution falls back to uniform and says so
//!   (`all_zero()`), so sampling still returns a valid point and a finite density;
//! - otherwise a bin of weight 0 is never returned, for any `u` in `[0, 1)`;
//! - running sums are accumulated in `f64`, so a million small weights next to one huge one
//!   do not lose the small ones;
//! - no routine returns NaN; `u` outside `[0, 1)` (including NaN) is clamped into it, so
//!   `u = 1 - 2^-24` (the largest `f32` below 1) is fine and `u = 1` behaves like it.

/// The largest `f32` below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Clamps a sample into `[0, 1)`; NaN becomes 0.
#[inline]
fn clamp_unit(u: f32) -> f32 {
    if u.is_nan() || u < 0.0 {
        0.0
    } else {
        u.min(ONE_MINUS_EPSILON)
    }
}

/// A weight as counted: finite and positive, or 0.
#[inline]
fn sanitize(w: f32) -> f32 {
    if w.is_finite() && w > 0.0 {
        w
    } else {
        0.0
    }
}

/// Piecewise-constant 1D distribution over `[0, 1)` from non-negative weights, one per
/// equal-width bin. NaN, infinite and negative weights are treated as 0; if all are 0 the
/// distribution is uniform and [`Distribution1D::all_zero`] is true.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    /// Sanitized weights.
    func: Vec<f32>,
    /// Normalized CDF, `len + 1` entries, `cdf[0] = 0`, `cdf[len] = 1`.
    cdf: Vec<f64>,
    /// Sum of the sanitized weights (0 when all are zero).
    total: f64,
    all_zero: bool,
}

impl Distribution1D {
    pub fn new(weights: &[f32]) -> Distribution1D {
        let func: Vec<f32> = weights.iter().map(|&w| sanitize(w)).collect();
        let n = func.len();
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f64);
        let mut sum = 0.0f64;
        for &w in &func {
            sum += f64::from(w);
            cdf.push(sum);
        }
        let all_zero = sum <= 0.0;
        if all_zero {
            for (i, c) in cdf.iter_mut().enumerate() {
                *c = i as f64 / n.max(1) as f64;
            }
        } else {
            // Bins after the last positive one have sum == total exactly, so x / x == 1
            // keeps them at zero width.
            for c in cdf.iter_mut() {
                *c /= sum;
            }
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Distribution1D {
            func,
            cdf,
            total: if all_zero { 0.0 } else { sum },
            all_zero,
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// True when there was no positive weight and sampling fell back to uniform.
    pub fn all_zero(&self) -> bool {
        self.all_zero
    }

    /// The sanitized weights.
    pub fn weights(&self) -> &[f32] {
        &self.func
    }

    /// The normalized CDF: `len + 1` entries from 0 to exactly 1; bin `i` covers
    /// `[cdf[i], cdf[i + 1])` of `u` (what sampling inverts).
    pub fn cdf(&self) -> &[f64] {
        &self.cdf
    }

    /// Integral of the step function over `[0, 1)`, i.e. the mean weight (0 when all-zero
    /// or empty).
    pub fn integral(&self) -> f32 {
        if self.func.is_empty() {
            0.0
        } else {
            (self.total / self.func.len() as f64) as f32
        }
    }

    /// Sum of the sanitized weights, in `f64`.
    pub fn sum(&self) -> f64 {
        self.total
    }

    /// The bin whose CDF interval `[cdf[i], cdf[i+1])` holds `u`: never a zero-width bin
    /// for `u < 1`.
    #[inline]
    fn find_bin(&self, u: f32) -> usize {
        let u = f64::from(u);
        // Number of CDF entries <= u, minus one: the last entry <= u.
        let idx = self.cdf.partition_point(|&c| c <= u);
        idx.saturating_sub(1).min(self.func.len().saturating_sub(1))
    }

    /// Bin that `x` in `[0, 1)` falls into.
    #[inline]
    fn bin_of(&self, x: f32) -> usize {
        let n = self.func.len();
        ((f64::from(x) * n as f64) as usize).min(n.saturating_sub(1))
    }

    /// Density of bin `i` with respect to `x` (0 outside).
    #[inline]
    fn bin_pdf(&self, i: usize) -> f32 {
        if i >= self.func.len() {
            return 0.0;
        }
        if self.all_zero {
            1.0
        } else {
            (f64::from(self.func[i]) * self.func.len() as f64 / self.total) as f32
        }
    }

    /// Inverts the CDF: returns `x` in `[0, 1)`, its density and the bin it lies in. The map
    /// `u -> x` is monotone non-decreasing. An empty distribution returns `(0, 0, 0)`.
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        if n == 0 {
            return (0.0, 0.0, 0);
        }
        let u = clamp_unit(u);
        let i = self.find_bin(u);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let width = c1 - c0;
        let t = if width > 0.0 {
            ((f64::from(u) - c0) / width).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mut x = (((i as f64) + t) / n as f64) as f32;
        x = x.min(ONE_MINUS_EPSILON);
        // Rounding to f32 can land on the next bin's lower edge; step back inside bin i so that
        // `pdf(x)` agrees with the returned density.
        while self.bin_of(x) > i && x > 0.0 {
            x = f32::from_bits(x.to_bits() - 1);
        }
        while self.bin_of(x) < i {
            x = f32::from_bits(x.to_bits() + 1);
        }
        (x, self.bin_pdf(i), i)
    }

    /// Picks a bin with probability proportional to its weight; returns it and its
    /// probability. An empty distribution returns `(0, 0)`.
    pub fn sample_discrete(&self, u: f32) -> (usize, f32) {
        if self.func.is_empty() {
            return (0, 0.0);
        }
        let i = self.find_bin(clamp_unit(u));
        (i, self.pmf(i))
    }

    /// Probability of choosing bin `i` in [`Distribution1D::sample_discrete`] (0 out of range).
    pub fn pmf(&self, i: usize) -> f32 {
        let n = self.func.len();
        if i >= n {
            return 0.0;
        }
        if self.all_zero {
            1.0 / n as f32
        } else {
            (f64::from(self.func[i]) / self.total) as f32
        }
    }

    /// Density at `x` with respect to Lebesgue measure on `[0, 1)`; 0 outside `[0, 1]` or
    /// for NaN (`x = 1` counts as the last bin).
    pub fn pdf(&self, x: f32) -> f32 {
        if self.func.is_empty() || x.is_nan() || !(0.0..=1.0).contains(&x) {
            return 0.0;
        }
        self.bin_pdf(self.bin_of(x))
    }
}

/// Piecewise-constant 2D distribution over `[0, 1)^2` from a `width x height` grid of
/// weights, row-major (`weights[row * width + column]`). A point is `[x, y]`, with
/// column `floor(x * width)` and row `floor(y * height)`. Sampling picks a row from the
/// marginal (`u[1]`), then a position within it from that row's conditional (`u[0]`).
#[derive(Clone, Debug)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
    width: usize,
    height: usize,
}

impl Distribution2D {
    /// A `weights` slice shorter than `width * height` is padded with zeros, a longer one is
    /// truncated. A zero `width` or `height` gives an empty distribution, whose samples have
    /// density 0.
    pub fn new(weights: &[f32], width: usize, height: usize) -> Distribution2D {
        let mut conditional = Vec::with_capacity(height);
        let mut row_means = Vec::with_capacity(height);
        if width > 0 {
            let mut row = vec![0.0f32; width];
            for r in 0..height {
                row.iter_mut().for_each(|w| *w = 0.0);
                let start = r.saturating_mul(width).min(weights.len());
                let end = start.saturating_add(width).min(weights.len());
                row[..end - start].copy_from_slice(&weights[start..end]);
                let d = Distribution1D::new(&row);
                let mean = d.sum() / width as f64;
                // A positive row must stay positive in f32, or its texels could be evaluated
                // but never sampled.
                row_means.push(if mean > 0.0 {
                    (mean as f32).max(f32::MIN_POSITIVE)
                } else {
                    0.0
                });
                conditional.push(d);
            }
        }
        Distribution2D {
            conditional,
            marginal: Distribution1D::new(&row_means),
            width,
            height,
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// True when no weight was positive (sampling is then uniform over the square).
    pub fn all_zero(&self) -> bool {
        self.marginal.all_zero()
    }

    /// The distribution of rows (sampled with `u[1]`).
    pub fn marginal(&self) -> &Distribution1D {
        &self.marginal
    }

    /// Row `row`'s distribution of columns (sampled with `u[0]`); `None` past the last row.
    pub fn conditional(&self, row: usize) -> Option<&Distribution1D> {
        self.conditional.get(row)
    }

    /// Integral of the step function over the unit square: the mean weight.
    pub fn integral(&self) -> f32 {
        self.marginal.integral()
    }

    /// Samples a point in `[0, 1)^2` and returns it with its density. The row comes from
    /// `u[1]` (the marginal), the column from `u[0]` (the row's conditional).
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        if self.conditional.is_empty() || self.width == 0 {
            return ([0.0, 0.0], 0.0);
        }
        let (y, pdf_y, row) = self.marginal.sample_continuous(u[1]);
        let (x, pdf_x, _) = self.conditional[row].sample_continuous(u[0]);
        ([x, y], pdf_x * pdf_y)
    }

    /// Density of [`Distribution2D::sample`] at `p` (0 outside the unit square).
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        if self.conditional.is_empty() || self.width == 0 {
            return 0.0;
        }
        let pdf_y = self.marginal.pdf(p[1]);
        if pdf_y <= 0.0 {
            return 0.0;
        }
        let row = self.marginal.bin_of(p[1]);
        pdf_y * self.conditional[row].pdf(p[0])
    }
}

/// Walker's alias method, built with Vose's stable O(n) algorithm: O(1) sampling of a
/// discrete distribution (light selection by power). Weights are treated as in
/// [`Distribution1D`]; all-zero weights give a uniform table.
#[derive(Clone, Debug)]
pub struct AliasTable {
    /// Probability of keeping bin `i` rather than jumping to `alias[i]`.
    keep: Vec<f32>,
    alias: Vec<u32>,
    /// Normalized probabilities, as reported by `pmf`.
    pmf: Vec<f32>,
    all_zero: bool,
}

impl AliasTable {
    pub fn new(weights: &[f32]) -> AliasTable {
        let func: Vec<f32> = weights.iter().map(|&w| sanitize(w)).collect();
        let n = func.len();
        assert!(n <= u32::MAX as usize, "alias table too large");
        let total: f64 = func.iter().map(|&w| f64::from(w)).sum();
        let all_zero = total <= 0.0;
        let prob: Vec<f64> = if all_zero {
            vec![1.0 / n.max(1) as f64; n]
        } else {
            func.iter().map(|&w| f64::from(w) / total).collect()
        };
        let pmf = prob.iter().map(|&p| p as f32).collect();

        let mut keep = vec![1.0f32; n];
        let mut alias: Vec<u32> = (0..n as u32).collect();
        // Scaled probabilities: average 1.
        let mut scaled: Vec<f64> = prob.iter().map(|&p| p * n as f64).collect();
        let mut small = Vec::new();
        let mut large = Vec::new();
        for (i, &s) in scaled.iter().enumerate() {
            if s < 1.0 {
                small.push(i);
            } else {
                large.push(i);
            }
        }
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            large.pop();
            keep[s] = scaled[s].clamp(0.0, 1.0) as f32;
            alias[s] = l as u32;
            scaled[l] = (scaled[l] + scaled[s]) - 1.0;
            if scaled[l] < 1.0 {
                small.push(l);
            } else {
                large.push(l);
            }
        }
        // What is left is 1 up to rounding: keep it, unless it is a zero-weight bin left over
        // by rounding, which must never be returned.
        let fallback = (0..n).find(|&i| prob[i] > 0.0).unwrap_or(0) as u32;
        for i in small.into_iter().chain(large) {
            if prob[i] > 0.0 {
                keep[i] = 1.0;
                alias[i] = i as u32;
            } else {
                keep[i] = 0.0;
                alias[i] = fallback;
            }
        }
        AliasTable {
            keep,
            alias,
            pmf,
            all_zero,
        }
    }

    /// Picks an index with probability proportional to its weight, in O(1). Returns the index
    /// and its probability. An empty table returns `(0, 0)`.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let n = self.keep.len();
        if n == 0 {
            return (0, 0.0);
        }
        let scaled = f64::from(clamp_unit(u)) * n as f64;
        let i = (scaled as usize).min(n - 1);
        let frac = scaled - i as f64;
        let chosen = if frac < f64::from(self.keep[i]) {
            i
        } else {
            self.alias[i] as usize
        };
        (chosen, self.pmf[chosen])
    }

    /// Probability of index `i` (0 out of range).
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }

    pub fn len(&self) -> usize {
        self.keep.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keep.is_empty()
    }

    /// True when there was no positive weight and the table is uniform.
    pub fn all_zero(&self) -> bool {
        self.all_zero
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use crate::testing::chi2_test;

    /// Asserts that `counts` of `n` samples follow the probabilities `probs` (Pearson's
    /// chi-square test at 1e-4 significance; a sample in a zero-probability bin fails).
    fn assert_follows(counts: &[u64], probs: &[f64], n: u64) {
        let observed: Vec<f64> = counts.iter().map(|&c| c as f64).collect();
        let expected: Vec<f64> = probs.iter().map(|&p| p * n as f64).collect();
        match chi2_test(&observed, &expected) {
            Ok((p, dof)) => assert!(p > 1e-4, "chi-square p = {p} with {dof} dof"),
            Err(e) => panic!("{e}"),
        }
    }

    fn test_weights() -> Vec<f32> {
        vec![
            1.0,
            0.0,
            3.0,
            0.5,
            f32::NAN,
            2.0,
            -1.0,
            0.25,
            f32::INFINITY,
            7.0,
            0.0,
            0.0,
        ]
    }

    #[test]
    fn weights_are_sanitized() {
        let d = Distribution1D::new(&test_weights());
        assert_eq!(d.len(), 12);
        assert!(!d.all_zero());
        let sum = 1.0 + 3.0 + 0.5 + 2.0 + 0.25 + 7.0;
        assert!((d.integral() - sum / 12.0).abs() < 1e-6);
        assert_eq!(d.pmf(4), 0.0);
        assert_eq!(d.pmf(6), 0.0);
        assert_eq!(d.pmf(8), 0.0);
        assert!((d.pmf(9) - 7.0 / sum).abs() < 1e-6);
        let total: f32 = (0..d.len()).map(|i| d.pmf(i)).sum();
        assert!((total - 1.0).abs() < 1e-6);
    }

    #[test]
    fn discrete_sampling_matches_pmf_chi_square() {
        let d = Distribution1D::new(&test_weights());
        let mut rng = Rng::new(1, 2);
        let n = 200_000u64;
        let mut counts = vec![0u64; d.len()];
        for _ in 0..n {
            let (i, p) = d.sample_discrete(rng.next_f32());
            assert_eq!(p, d.pmf(i));
            assert!(p > 0.0, "zero-weight bin {i} sampled");
            counts[i] += 1;
        }
        let probs: Vec<f64> = (0..d.len()).map(|i| d.pmf(i) as f64).collect();
        assert_follows(&counts, &probs, n);
    }

    #[test]
    fn continuous_sampling_matches_pdf_and_is_monotone() {
        let d = Distribution1D::new(&test_weights());
        let n = 100_000;
        let mut prev = -1.0f32;
        let mut counts = vec![0u64; d.len()];
        for k in 0..n {
            // Stratified and increasing, so monotonicity can be checked.
            let u = (k as f32 + 0.5) / n as f32;
            let (x, pdf, bin) = d.sample_continuous(u);
            assert!((0.0..1.0).contains(&x));
            assert!(x >= prev, "not monotone at u = {u}: {x} < {prev}");
            prev = x;
            assert!(pdf > 0.0);
            assert_eq!(pdf, d.pdf(x), "pdf mismatch at x = {x}");
            assert_eq!(bin, ((x as f64) * d.len() as f64) as usize);
            counts[bin] += 1;
        }
        // Stratified samples: each bin gets its share to within a sample or two.
        for (i, &c) in counts.iter().enumerate() {
            let expected = d.pmf(i) as f64 * n as f64;
            assert!((c as f64 - expected).abs() <= 2.0, "bin {i}: {c} vs {expected}");
        }
    }

    #[test]
    fn continuous_pdf_integrates_to_one() {
        let d = Distribution1D::new(&test_weights());
        let m = 12_000;
        let integral: f64 = (0..m).map(|k| d.pdf((k as f32 + 0.5) / m as f32) as f64).sum::<f64>() / m as f64;
        assert!((integral - 1.0).abs() < 1e-5, "{integral}");
    }

    #[test]
    fn edge_cases_single_bin_zeros_and_u_near_one() {
        let top = ONE_MINUS_EPSILON;
        assert!(top < 1.0);

        let one = Distribution1D::new(&[5.0]);
        assert_eq!(one.sample_continuous(0.25), (0.25, 1.0, 0));
        let (x, pdf, bin) = one.sample_continuous(top);
        assert!(x < 1.0 && pdf == 1.0 && bin == 0);
        assert_eq!(one.sample_discrete(top), (0, 1.0));
        assert_eq!(one.integral(), 5.0);

        // Trailing zeros: u just below 1 must land in the last positive bin.
        let d = Distribution1D::new(&[0.0, 1.0, 2.0, 0.0, 0.0]);
        let (x, pdf, bin) = d.sample_continuous(top);
        assert_eq!(bin, 2);
        assert!((0.4..0.6).contains(&x) && pdf > 0.0);
        assert_eq!(d.sample_discrete(top).0, 2);
        assert_eq!(d.sample_discrete(1.0).0, 2);
        assert_eq!(d.sample_discrete(f32::NAN).0, 1);
        // Leading zeros: u = 0 must land in the first positive bin.
        assert_eq!(d.sample_continuous(0.0).2, 1);
        assert_eq!(d.sample_discrete(0.0).0, 1);
        assert_eq!(d.sample_discrete(-3.0).0, 1);

        // All zero (and junk): uniform, flagged, integral 0.
        let z = Distribution1D::new(&[0.0, f32::NAN, -2.0, 0.0]);
        assert!(z.all_zero());
        assert_eq!(z.integral(), 0.0);
        assert_eq!(z.pmf(3), 0.25);
        let (x, pdf, bin) = z.sample_continuous(0.6);
        assert!((x - 0.6).abs() < 1e-6 && pdf == 1.0 && bin == 2);
        assert_eq!(z.pdf(0.1), 1.0);

        // Empty.
        let e = Distribution1D::new(&[]);
        assert!(e.is_empty());
        assert_eq!(e.sample_continuous(0.5), (0.0, 0.0, 0));
        assert_eq!(e.sample_discrete(0.5), (0, 0.0));
        assert_eq!(e.pdf(0.5), 0.0);
        assert_eq!(e.integral(), 0.0);

        // pdf outside the domain.
        assert_eq!(d.pdf(-0.1), 0.0);
        assert_eq!(d.pdf(1.5), 0.0);
        assert_eq!(d.pdf(f32::NAN), 0.0);
    }

    #[test]
    fn tiny_weights_beside_huge_ones_are_kept() {
        // 1e6 bins of 1e-3 next to one of 1e9: in f32 the small ones would vanish from the sum.
        let mut w = vec![1e-3f32; 1_000_000];
        w[0] = 1e9;
        let d = Distribution1D::new(&w);
        assert!(d.pmf(1) > 0.0);
        let (_, pdf, bin) = d.sample_continuous(ONE_MINUS_EPSILON);
        assert!(bin > 0 && pdf > 0.0, "the tail must be reachable");
    }

    #[test]
    fn many_random_u_never_hit_zero_bins_or_nan() {
        let mut w = vec![0.0f32; 1000];
        for i in (0..1000).step_by(7) {
            w[i] = (i % 13) as f32;
        }
        let d = Distribution1D::new(&w);
        let a = AliasTable::new(&w);
        let mut rng = Rng::new(9, 9);
        for _ in 0..100_000 {
            let u = rng.next_f32();
            let (x, pdf, bin) = d.sample_continuous(u);
            assert!(x.is_finite() && pdf.is_finite() && pdf > 0.0 && w[bin] > 0.0);
            let (i, p) = d.sample_discrete(u);
            assert!(w[i] > 0.0 && p > 0.0);
            let (j, q) = a.sample(u);
            assert!(w[j] > 0.0 && q > 0.0);
        }
        for u in [0.0, ONE_MINUS_EPSILON, 1.0, f32::NAN, -1.0, f32::INFINITY] {
            assert!(w[d.sample_continuous(u).2] > 0.0);
            assert!(w[a.sample(u).0] > 0.0);
        }
    }

    #[test]
    fn distribution2d_matches_weights() {
        let (w, h) = (6usize, 4usize);
        let mut weights = vec![0.0f32; w * h];
        for r in 0..h {
            for c in 0..w {
                weights[r * w + c] = if (r + c) % 5 == 0 { 0.0 } else { (1 + r * 3 + c) as f32 };
            }
        }
        weights[2 * w..3 * w].iter_mut().for_each(|x| *x = 0.0); // a whole zero row
        let d = Distribution2D::new(&weights, w, h);
        let total: f64 = weights.iter().map(|&x| x as f64).sum();
        let probs: Vec<f64> = weights.iter().map(|&x| x as f64 / total).collect();
        assert!((d.integral() as f64 - total / (w * h) as f64).abs() < 1e-5);

        let mut rng = Rng::new(3, 4);
        let n = 300_000u64;
        let mut counts = vec![0u64; w * h];
        for _ in 0..n {
            let (p, pdf) = d.sample(rng.next_2d());
            assert!((0.0..1.0).contains(&p[0]) && (0.0..1.0).contains(&p[1]));
            let (c, r) = ((p[0] * w as f32) as usize, (p[1] * h as f32) as usize);
            assert!(weights[r * w + c] > 0.0, "zero cell ({c}, {r}) sampled");
            let expected = probs[r * w + c] * (w * h) as f64;
            assert!((pdf as f64 - expected).abs() < 1e-4 * expected, "{pdf} vs {expected}");
            assert!((d.pdf(p) - pdf).abs() <= 1e-6 * pdf);
            counts[r * w + c] += 1;
        }
        assert_follows(&counts, &probs, n);

        // pdf integrates to 1 over the square (midpoint rule, exact for a step function
        // whose steps align with the grid).
        let m = 60;
        let integral: f64 = (0..m * m)
            .map(|k| {
                let p = [((k % m) as f32 + 0.5) / m as f32, ((k / m) as f32 + 0.5) / m as f32];
                d.pdf(p) as f64
            })
            .sum::<f64>()
            / (m * m) as f64;
        assert!((integral - 1.0).abs() < 1e-5, "{integral}");
        assert_eq!(d.pdf([1.5, 0.5]), 0.0);
        assert_eq!(d.pdf([0.5, -0.5]), 0.0);
    }

    #[test]
    fn distribution2d_edge_cases() {
        let z = Distribution2D::new(&[0.0; 6], 3, 2);
        assert!(z.all_zero());
        let (p, pdf) = z.sample([0.3, 0.7]);
        assert!((p[0] - 0.3).abs() < 1e-6 && (p[1] - 0.7).abs() < 1e-6 && pdf == 1.0);

        let e = Distribution2D::new(&[], 0, 0);
        assert_eq!(e.sample([0.5, 0.5]), ([0.0, 0.0], 0.0));
        assert_eq!(e.pdf([0.5, 0.5]), 0.0);

        // Short input is padded with zeros; u just below 1 stays in the positive cell.
        let s = Distribution2D::new(&[1.0, 2.0], 2, 2);
        let (p, pdf) = s.sample([ONE_MINUS_EPSILON, ONE_MINUS_EPSILON]);
        assert!(p[1] < 0.5 && p[0] >= 0.5 && p[0] < 1.0 && pdf > 0.0, "{p:?}");
        assert_eq!(s.pdf([0.25, 0.75]), 0.0);

        let one = Distribution2D::new(&[4.0], 1, 1);
        assert_eq!(one.sample([0.5, 0.25]), ([0.5, 0.25], 1.0));
    }

    #[test]
    fn alias_table_matches_pmf_chi_square() {
        let weights = test_weights();
        let a = AliasTable::new(&weights);
        assert_eq!(a.len(), weights.len());
        let d = Distribution1D::new(&weights);
        for i in 0..a.len() {
            assert!((a.pmf(i) - d.pmf(i)).abs() < 1e-7);
        }
        let mut rng = Rng::new(5, 6);
        let n = 200_000u64;
        let mut counts = vec![0u64; a.len()];
        for _ in 0..n {
            let (i, p) = a.sample(rng.next_f32());
            assert_eq!(p, a.pmf(i));
            assert!(p > 0.0);
            counts[i] += 1;
        }
        let probs: Vec<f64> = (0..a.len()).map(|i| a.pmf(i) as f64).collect();
        assert_follows(&counts, &probs, n);
    }

    #[test]
    fn alias_table_exact_masses() {
        // With u swept uniformly over [0, 1) the selected fraction of each index is exactly
        // its probability (up to the sweep resolution).
        let weights = [1.0f32, 2.0, 0.0, 5.0, 0.5, 1.5];
        let a = AliasTable::new(&weights);
        let m = 1_000_000;
        let mut counts = [0usize; 6];
        for k in 0..m {
            counts[a.sample((k as f32 + 0.5) / m as f32).0] += 1;
        }
        for (i, &c) in counts.iter().enumerate() {
            let f = c as f64 / m as f64;
            assert!((f - a.pmf(i) as f64).abs() < 1e-4, "{i}: {f} vs {}", a.pmf(i));
        }
        assert_eq!(counts[2], 0);
    }

    #[test]
    fn alias_table_edge_cases() {
        let e = AliasTable::new(&[]);
        assert!(e.is_empty());
        assert_eq!(e.sample(0.3), (0, 0.0));
        assert_eq!(e.pmf(0), 0.0);

        let one = AliasTable::new(&[3.0]);
        assert_eq!(one.sample(ONE_MINUS_EPSILON), (0, 1.0));

        let z = AliasTable::new(&[0.0, 0.0, f32::NAN, -4.0]);
        assert!(z.all_zero());
        assert_eq!(z.pmf(1), 0.25);
        assert_eq!(z.sample(0.6).0, 2);

        let sparse = AliasTable::new(&[0.0, 0.0, 0.0, 1.0, 0.0]);
        for k in 0..1000 {
            assert_eq!(sparse.sample(k as f32 / 1000.0), (3, 1.0));
        }
        assert_eq!(sparse.sample(ONE_MINUS_EPSILON).0, 3);
    }
}
