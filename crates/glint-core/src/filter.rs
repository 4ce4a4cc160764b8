//! Pixel reconstruction filters, applied by filter importance sampling.
//!
//! Instead of splatting every sample onto its neighbours with the filter's weight, each camera
//! sample's position inside the filter's footprint is drawn from (the absolute value of) the
//! filter, and the sample's radiance is multiplied by a weight: the film divides the sum of
//! weighted radiance by the sum of weights. Box and Gaussian are sampled exactly (weight 1);
//! Mitchell has negative lobes, so |f| is sampled exactly and the weight is
//! sign(f) * ∫|f| / ∫f, which makes the estimator unbiased.
//!
//! All filters are separable, `f(x, y) = f1(x) f1(y)`, and sampling is done per axis by
//! inverting the exact 1D cumulative distribution (precomputed table for the starting bracket,
//! then safeguarded Newton iterations on the closed-form CDF), so there is no tabulation bias.

use std::f64::consts::{FRAC_2_SQRT_PI, PI, SQRT_2};

/// A separable pixel reconstruction filter. Offsets and radii are in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Constant over the square `[-radius, radius]^2`; radius 0.5 is the plain pixel square.
    Box { radius: f32 },
    /// Gaussian with standard deviation `sigma`, minus its value at `radius` so that it falls
    /// continuously to zero there (as in pbrt-v4), truncated at `radius`.
    Gaussian { radius: f32, sigma: f32 },
    /// Mitchell–Netravali cubic with parameters (B, C) = (`b`, `c`); its natural support
    /// [-2, 2] is scaled to `[-radius, radius]`.
    Mitchell { radius: f32, b: f32, c: f32 },
    /// The tent: 1 - |x| / radius per axis (Mitsuba's `tent`, pbrt's `triangle`).
    Triangle { radius: f32 },
}

impl Default for Filter {
    /// The plain pixel square (box of radius 0.5).
    fn default() -> Filter {
        Filter::Box { radius: 0.5 }
    }
}

impl Filter {
    /// The names accepted by [`Filter::from_name`], in the order of the enum.
    pub const NAMES: &'static [&'static str] = &["box", "gaussian", "mitchell", "triangle"];

    pub fn name(&self) -> &'static str {
        match self {
            Filter::Box { .. } => "box",
            Filter::Gaussian { .. } => "gaussian",
            Filter::Mitchell { .. } => "mitchell",
            Filter::Triangle { .. } => "triangle",
        }
    }

    /// The filter with the given name (case-insensitive) and its default parameters: box of
    /// radius 0.5; Gaussian of radius 1.5 and sigma 0.5 (pbrt-v4's defaults); Mitchell of
    /// radius 2 with B = C = 1/3.
    pub fn from_name(name: &str) -> Option<Filter> {
        match name.trim().to_ascii_lowercase().as_str() {
            "box" => Some(Filter::Box { radius: 0.5 }),
            "gaussian" => Some(Filter::Gaussian {
                radius: 1.5,
                sigma: 0.5,
            }),
            "mitchell" => Some(Filter::Mitchell {
                radius: 2.0,
                b: 1.0 / 3.0,
                c: 1.0 / 3.0,
            }),
            "triangle" | "tent" => Some(Filter::Triangle { radius: 1.0 }),
            _ => None,
        }
    }

    /// Half-width of the filter's square support, in pixels.
    pub fn radius(&self) -> f32 {
        match *self {
            Filter::Box { radius }
            | Filter::Gaussian { radius, .. }
            | Filter::Mitchell { radius, .. }
            | Filter::Triangle { radius } => radius,
        }
    }

    /// Checks the parameters: radius finite and > 0; Gaussian sigma finite and > 0; Mitchell
    /// B and C finite.
    pub fn validate(&self) -> Result<(), String> {
        let radius = self.radius();
        if !(radius.is_finite() && radius > 0.0) {
            return Err(format!(
                "{} filter: radius must be finite and > 0, got {radius}",
                self.name()
            ));
        }
        match *self {
            Filter::Box { .. } | Filter::Triangle { .. } => Ok(()),
            Filter::Gaussian { sigma, .. } => {
                if sigma.is_finite() && sigma > 0.0 {
                    Ok(())
                } else {
                    Err(format!("gaussian filter: sigma must be finite and > 0, got {sigma}"))
                }
            }
            Filter::Mitchell { b, c, .. } => {
                if b.is_finite() && c.is_finite() {
                    Ok(())
                } else {
                    Err(format!("mitchell filter: b and c must be finite, got b = {b}, c = {c}"))
                }
            }
        }
    }

    /// The filter's value at offset (x, y) from the pixel centre: `f1(x) f1(y)`, zero outside
    /// the radius. Unnormalised: box is 1 inside; Gaussian is the product of
    /// `exp(-x²/2σ²) - exp(-r²/2σ²)` (peak below 1); Mitchell is the product of the
    /// Mitchell–Netravali cubic (peak (6 - 2B)/6 per axis, integral `radius / 2` per axis).
    pub fn eval(&self, x: f32, y: f32) -> f32 {
        (self.eval_1d(x as f64) * self.eval_1d(y as f64)) as f32
    }

    fn eval_1d(&self, x: f64) -> f64 {
        let r = self.radius() as f64;
        let x = x.abs();
        if x > r {
            return 0.0;
        }
        match *self {
            Filter::Box { .. } => 1.0,
            Filter::Triangle { .. } => 1.0 - x / r,
            Filter::Gaussian { sigma, .. } => gaussian_minus_tail(x, r, sigma as f64),
            Filter::Mitchell { b, c, .. } => mitchell_1d(2.0 * x / r, b as f64, c as f64),
        }
    }
}

/// `exp(-x²/2σ²) - exp(-r²/2σ²)` for `0 <= x <= r`, without cancellation when x is near r.
fn gaussian_minus_tail(x: f64, r: f64, sigma: f64) -> f64 {
    let s2 = 2.0 * sigma * sigma;
    let (a, b) = (x * x / s2, r * r / s2);
    (-(-a).exp() * (a - b).exp_m1()).max(0.0)
}

/// Polynomial coefficients (of t^3, t^2, t, 1) of the Mitchell–Netravali cubic on [0, 1] and
/// on [1, 2].
fn mitchell_pieces(b: f64, c: f64) -> [[f64; 4]; 2] {
    [
        [
            (12.0 - 9.0 * b - 6.0 * c) / 6.0,
            (-18.0 + 12.0 * b + 6.0 * c) / 6.0,
            0.0,
            (6.0 - 2.0 * b) / 6.0,
        ],
        [
            (-b - 6.0 * c) / 6.0,
            (6.0 * b + 30.0 * c) / 6.0,
            (-12.0 * b - 48.0 * c) / 6.0,
            (8.0 * b + 24.0 * c) / 6.0,
        ],
    ]
}

#[inline]
fn cubic(p: &[f64; 4], t: f64) -> f64 {
    ((p[0] * t + p[1]) * t + p[2]) * t + p[3]
}

/// The Mitchell–Netravali cubic at |t| (support [-2, 2]).
fn mitchell_1d(t: f64, b: f64, c: f64) -> f64 {
    let t = t.abs();
    let pieces = mitchell_pieces(b, c);
    if t < 1.0 {
        cubic(&pieces[0], t)
    } else if t < 2.0 {
        cubic(&pieces[1], t)
    } else {
        0.0
    }
}

/// The error function, to about 1e-15: `erf(x) = 2/√π e^{-x²} Σ 2^n x^{2n+1} / (2n+1)!!`, a
/// series of positive terms (no cancellation), and ±1 beyond |x| = 6 (erfc(6) ≈ 2e-17).
pub fn erf(x: f64) -> f64 {
    let a = x.abs();
    if a.is_nan() {
        return f64::NAN;
    }
    if a >= 6.0 {
        return 1.0f64.copysign(x);
    }
    let y = 2.0 * a * a;
    let (mut term, mut sum) = (a, a);
    // Below 6, at most about 140 terms are needed; the table has room to spare.
    for inv in &INV_ODD[1..] {
        term *= y * inv;
        sum += term;
        if term <= sum * 1e-17 {
            break;
        }
    }
    (FRAC_2_SQRT_PI * (-0.5 * y).exp() * sum).copysign(x)
}

/// `1 / (2n + 1)`, so that the erf series multiplies instead of divides.
const INV_ODD: [f64; 200] = {
    let mut t = [0.0; 200];
    let mut n = 0;
    while n < 200 {
        t[n] = 1.0 / (2 * n + 1) as f64;
        n += 1;
    }
    t
};

/// Cells of the table that brackets the inverse CDF before the Newton iterations.
const CELLS: usize = 256;
/// Most segments of constant sign of a 1D kernel on its half domain.
const MAX_SEGMENTS: usize = 8;

/// Draws sample offsets from a [`Filter`]: build once (one small allocation, about 2.5 KB),
/// then call [`FilterSampler::sample`] per camera sample (no allocation).
#[derive(Clone, Debug)]
pub struct FilterSampler {
    filter: Filter,
    shape: Shape,
}

#[derive(Clone, Debug)]
enum Shape {
    Box { radius: f64 },
    Triangle { radius: f64 },
    Tabulated(Box<HalfCdf>),
}

#[derive(Clone, Copy, Debug)]
enum Kernel {
    /// `exp(-t²/2σ²) - exp(-r²/2σ²)` on [0, r].
    Gaussian { r: f64, sigma: f64, tail: f64 },
    /// Mitchell cubic pieces on [0, 1] and [1, 2].
    Mitchell { pieces: [[f64; 4]; 2] },
}

/// The exact CDF of |k| on the half domain [0, extent] of a 1D kernel k, in kernel
/// coordinates, split into segments on which k has one sign and one closed form.
#[derive(Clone, Debug)]
struct HalfCdf {
    kernel: Kernel,
    extent: f64,
    /// Pixels per kernel unit.
    scale: f64,
    breaks: [f64; MAX_SEGMENTS + 1],
    segments: usize,
    /// ∫|k| from 0 to the start of each segment.
    segment_cdf: [f64; MAX_SEGMENTS + 1],
    segment_sign: [f64; MAX_SEGMENTS],
    /// ∫|k| from 0 to `i * extent / CELLS`.
    cells: [f64; CELLS + 1],
    /// ∫|k| over the half domain.
    total: f64,
    /// (∫|k| / ∫k)² (both axes), the magnitude of every weight.
    weight: f64,
}

impl Kernel {
    /// k(t), signed, for t in [0, extent].
    fn eval(&self, t: f64) -> f64 {
        match *self {
            Kernel::Gaussian { r, sigma, .. } => gaussian_minus_tail(t.min(r), r, sigma),
            Kernel::Mitchell { pieces } => {
                if t < 1.0 {
                    cubic(&pieces[0], t)
                } else {
                    cubic(&pieces[1], t.min(2.0))
                }
            }
        }
    }

    /// ∫ k from `lo` to `hi`, both in one segment (one closed form).
    fn integral(&self, lo: f64, hi: f64) -> f64 {
        match *self {
            Kernel::Gaussian { sigma, tail, .. } => {
                let s = sigma * SQRT_2;
                sigma * (PI / 2.0).sqrt() * (erf(hi / s) - erf(lo / s)) - tail * (hi - lo)
            }
            Kernel::Mitchell { .. } => {
                // Two-point Gauss–Legendre: exact for cubics.
                let (m, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                let d = h / 3f64.sqrt();
                h * (self.eval(m - d) + self.eval(m + d))
            }
        }
    }
}

/// The roots of the cubic `p` strictly inside (lo, hi) where it changes sign, ascending.
fn sign_changes(p: &[f64; 4], lo: f64, hi: f64, out: &mut Vec<f64>) {
    // Split at the critical points, where p' = 3a t² + 2b t + c vanishes: p is monotone between.
    let mut knots = vec![lo];
    let (a, b, c) = (3.0 * p[0], 2.0 * p[1], p[2]);
    let mut crit = Vec::new();
    if a.abs() > 1e-300 {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let q = -0.5 * (b + disc.sqrt().copysign(b));
            crit.push(q / a);
            if q != 0.0 {
                crit.push(c / q);
            }
        }
    } else if b.abs() > 1e-300 {
        crit.push(-c / b);
    }
    crit.sort_by(f64::total_cmp);
    knots.extend(crit.into_iter().filter(|&t| t > lo && t < hi));
    knots.push(hi);
    for w in knots.windows(2) {
        let (mut u, mut v) = (w[0], w[1]);
        let (fu, fv) = (cubic(p, u), cubic(p, v));
        if fu == 0.0 || fv == 0.0 || (fu > 0.0) == (fv > 0.0) {
            continue;
        }
        for _ in 0..200 {
            let m = 0.5 * (u + v);
            if m <= u || m >= v {
                break;
            }
            if (cubic(p, m) > 0.0) == (fu > 0.0) {
                u = m;
            } else {
                v = m;
            }
        }
        out.push(0.5 * (u + v));
    }
}

impl HalfCdf {
    fn new(kernel: Kernel, extent: f64, scale: f64) -> HalfCdf {
        let mut breaks = vec![0.0];
        if let Kernel::Mitchell { pieces } = kernel {
            sign_changes(&pieces[0], 0.0, 1.0, &mut breaks);
            breaks.push(1.0);
            sign_changes(&pieces[1], 1.0, 2.0, &mut breaks);
        }
        breaks.push(extent);
        breaks.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * extent);
        if breaks.len() < 2 {
            breaks.push(extent);
        }
        let segments = breaks.len() - 1;
        assert!(segments <= MAX_SEGMENTS);
        let mut cdf = HalfCdf {
            kernel,
            extent,
            scale,
            breaks: [extent; MAX_SEGMENTS + 1],
            segments,
            segment_cdf: [0.0; MAX_SEGMENTS + 1],
            segment_sign: [1.0; MAX_SEGMENTS],
            cells: [0.0; CELLS + 1],
            total: 0.0,
            weight: 1.0,
        };
        cdf.breaks[..breaks.len()].copy_from_slice(&breaks);
        let mut signed = 0.0;
        for j in 0..segments {
            let (lo, hi) = (breaks[j], breaks[j + 1]);
            let integral = kernel.integral(lo, hi);
            let mid = kernel.eval(0.5 * (lo + hi));
            let sign = if mid < 0.0 || (mid == 0.0 && integral < 0.0) {
                -1.0
            } else {
                1.0
            };
            cdf.segment_sign[j] = sign;
            cdf.segment_cdf[j + 1] = cdf.segment_cdf[j] + sign * integral;
            signed += integral;
        }
        cdf.total = cdf.segment_cdf[segments];
        for i in 0..=CELLS {
            cdf.cells[i] = cdf.cdf(extent * i as f64 / CELLS as f64);
        }
        cdf.cells[CELLS] = cdf.total;
        if matches!(kernel, Kernel::Mitchell { .. }) {
            cdf.weight = (cdf.total / signed).powi(2);
        }
        cdf
    }

    fn segment(&self, t: f64) -> usize {
        let mut j = 0;
        while j + 1 < self.segments && t >= self.breaks[j + 1] {
            j += 1;
        }
        j
    }

    /// ∫|k| from 0 to t.
    fn cdf(&self, t: f64) -> f64 {
        let j = self.segment(t);
        self.segment_cdf[j] + self.segment_sign[j] * self.kernel.integral(self.breaks[j], t)
    }

    /// The t in [0, extent] with `cdf(t) = p * total`, and the sign of k there.
    fn invert(&self, p: f64) -> (f64, f64) {
        let target = p.clamp(0.0, 1.0) * self.total;
        let i = self.cells.partition_point(|&c| c <= target).clamp(1, CELLS) - 1;
        let h = self.extent / CELLS as f64;
        let (mut lo, mut hi) = (
            i as f64 * h,
            if i + 1 == CELLS {
                self.extent
            } else {
                (i + 1) as f64 * h
            },
        );
        let width = self.cells[i + 1] - self.cells[i];
        let mut t = if width > 0.0 {
            lo + (hi - lo) * ((target - self.cells[i]) / width).clamp(0.0, 1.0)
        } else {
            lo
        };
        let tolerance = 1e-10 * self.extent;
        for _ in 0..100 {
            let excess = self.cdf(t) - target;
            if excess == 0.0 {
                break;
            }
            if excess > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let slope = self.kernel.eval(t).abs();
            let mut next = t - excess / slope;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - t).abs() <= tolerance || hi - lo <= tolerance;
            t = next;
            if done {
                break;
            }
        }
        let t = t.clamp(0.0, self.extent);
        (t, self.segment_sign[self.segment(t)])
    }

    /// Offset in pixels and sign for one axis from a uniform number in [0, 1): the axis is
    /// folded at 0.5 (monotone overall, so stratification of `u` carries over).
    fn sample_axis(&self, u: f32) -> (f64, f64) {
        let v = 2.0 * u as f64 - 1.0;
        let (t, sign) = self.invert(v.abs());
        ((t * self.scale).copysign(v), sign)
    }
}

impl FilterSampler {
    /// Precomputes the sampling tables of `filter`.
    ///
    /// # Panics
    /// If the filter's parameters are invalid (see [`Filter::validate`]).
    pub fn new(filter: Filter) -> FilterSampler {
        if let Err(e) = filter.validate() {
            panic!("FilterSampler::new: {e}");
        }
        let shape = match filter {
            Filter::Box { radius } => Shape::Box { radius: radius as f64 },
            Filter::Triangle { radius } => Shape::Triangle { radius: radius as f64 },
            Filter::Gaussian { radius, sigma } => {
                let (r, sigma) = (radius as f64, sigma as f64);
                let tail = (-r * r / (2.0 * sigma * sigma)).exp();
                Shape::Tabulated(Box::new(HalfCdf::new(Kernel::Gaussian { r, sigma, tail }, r, 1.0)))
            }
            Filter::Mitchell { radius, b, c } => {
                let pieces = mitchell_pieces(b as f64, c as f64);
                Shape::Tabulated(Box::new(HalfCdf::new(
                    Kernel::Mitchell { pieces },
                    2.0,
                    radius as f64 / 2.0,
                )))
            }
        };
        FilterSampler { filter, shape }
    }

    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Offset (in pixels, from the pixel centre) and weight for a sample from the uniform
    /// point `u`. The offset lies in `[-radius, radius]^2` and is distributed as |f|
    /// normalised; the weight is 1 for box and Gaussian, and ±(∫|f| / ∫f) for Mitchell (the
    /// sign of f at the offset), so that `Σ weight · L / Σ weight` estimates the filtered pixel.
    /// Each axis is a monotone function of its coordinate of `u`, so stratification carries over.
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        match &self.shape {
            Shape::Box { radius } => {
                let r = *radius as f32;
                let off = |u: f32| ((2.0 * u - 1.0) * r).clamp(-r, r);
                ([off(u[0]), off(u[1])], 1.0)
            }
            Shape::Triangle { radius } => {
                // The exact inverse of the tent's CDF, per axis.
                let r = *radius as f32;
                let off = |u: f32| {
                    let t = if u < 0.5 {
                        (2.0 * u).sqrt() - 1.0
                    } else {
                        1.0 - (2.0 - 2.0 * u).max(0.0).sqrt()
                    };
                    (t * r).clamp(-r, r)
                };
                ([off(u[0]), off(u[1])], 1.0)
            }
            Shape::Tabulated(cdf) => {
                let r = self.filter.radius();
                let (x, sx) = cdf.sample_axis(u[0]);
                let (y, sy) = cdf.sample_axis(u[1]);
                let weight = (sx * sy * cdf.weight) as f32;
                ([(x as f32).clamp(-r, r), (y as f32).clamp(-r, r)], weight)
            }
        }
    }
}

/// A tabulated filter's per-axis sampling as a table, for devices that sample in f32 without
/// the closed forms and Newton steps of [`FilterSampler`] (the GPU path tracer reads it from
/// a storage buffer). On the folded axis (p = |2u - 1|, as [`FilterSampler::sample`] folds
/// it), `offsets[i]` is the exact offset in pixels at p = i / cells; a sample interpolates
/// linearly between the two entries around p ([`AxisTable::sample`]). The filter's sign is
/// read from p itself (`signs[j]` from `sign_starts[j]` on, which are the exact CDF fractions
/// where it changes), so weights are exactly the exact sampler's. Each cell of p maps onto
/// the exact range of offsets, so the offsets' CDF is the exact one to within one cell
/// (1 / [`AxisTable::CELLS`]) everywhere; within a cell they depart from the exact inverse
/// only where its slope changes fast, near the points where the filter falls to zero (the
/// radius, Mitchell's sign changes): 99.9 % of offsets are within 1e-3 radii of the exact
/// ones (tested: `axis_tables_follow_the_exact_inverse`).
#[derive(Clone, Debug, PartialEq)]
pub struct AxisTable {
    /// `cells + 1` offsets in pixels, from 0 (p = 0) to the radius (p = 1).
    pub offsets: Vec<f32>,
    /// The CDF fractions where each segment of constant sign starts; the first is 0.
    pub sign_starts: Vec<f32>,
    /// The filter's sign on each of those segments (+1 or -1).
    pub signs: Vec<f32>,
    /// The magnitude of every weight (1, or (∫|f| / ∫f)² for Mitchell).
    pub weight: f32,
    /// The filter's radius: offsets are clamped to [-radius, radius].
    pub radius: f32,
}

impl AxisTable {
    /// Cells of the tables [`FilterSampler::axis_table`] is asked for by the GPU.
    pub const CELLS: usize = 4096;

    /// Offset and weight for the uniform point `u`, by the table: the arithmetic the GPU
    /// kernel runs, step for step.
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (x, sx) = self.sample_axis(u[0]);
        let (y, sy) = self.sample_axis(u[1]);
        ([x, y], sx * sy * self.weight)
    }

    fn sample_axis(&self, u: f32) -> (f32, f32) {
        let cells = self.offsets.len() - 1;
        let v = 2.0 * u - 1.0;
        let p = v.abs().min(1.0);
        let x = p * cells as f32;
        let i = (x as usize).min(cells - 1);
        let f = x - i as f32;
        let (a, b) = (self.offsets[i], self.offsets[i + 1]);
        let t = (a + (b - a) * f).clamp(0.0, self.radius);
        let mut sign = 1.0;
        for (&start, &s) in self.sign_starts.iter().zip(&self.signs) {
            if p >= start {
                sign = s;
            }
        }
        (if v < 0.0 { -t } else { t }, sign)
    }
}

impl FilterSampler {
    /// The sampling of a tabulated filter (Gaussian, Mitchell) as an [`AxisTable`] of
    /// `cells` cells (at least 1); `None` for box and triangle, whose inverses are closed
    /// forms a device evaluates as [`FilterSampler::sample`] does.
    pub fn axis_table(&self, cells: usize) -> Option<AxisTable> {
        let Shape::Tabulated(cdf) = &self.shape else {
            return None;
        };
        let cells = cells.max(1);
        let offsets = (0..=cells)
            .map(|i| {
                let (t, _) = cdf.invert(i as f64 / cells as f64);
                (t * cdf.scale) as f32
            })
            .collect();
        let mut sign_starts = Vec::new();
        let mut signs = Vec::new();
        for j in 0..cdf.segments {
            let sign = cdf.segment_sign[j] as f32;
            if signs.last() != Some(&sign) {
                sign_starts.push((cdf.segment_cdf[j] / cdf.total) as f32);
                signs.push(sign);
            }
        }
        Some(AxisTable {
            offsets,
            sign_starts,
            signs,
            weight: cdf.weight as f32,
            radius: self.filter.radius(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    fn test_filters() -> Vec<Filter> {
        let mut v: Vec<Filter> = Filter::NAMES.iter().map(|n| Filter::from_name(n).unwrap()).collect();
        v.extend([
            Filter::Box { radius: 1.25 },
            Filter::Gaussian {
                radius: 3.0,
                sigma: 0.7,
            },
            Filter::Gaussian {
                radius: 0.4,
                sigma: 2.0,
            },
            // Catmull–Rom: deeper negative lobes.
            Filter::Mitchell {
                radius: 1.3,
                b: 0.0,
                c: 0.5,
            },
            // Cubic B-spline: no negative lobes.
            Filter::Mitchell {
                radius: 2.0,
                b: 1.0,
                c: 0.0,
            },
        ]);
        v
    }

    /// Composite Simpson rule with `n` (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for j in 1..n {
            s += if j % 2 == 1 { 4.0 } else { 2.0 } * f(a + j as f64 * h);
        }
        s * h / 3.0
    }

    fn draws(sampler: &FilterSampler, n: usize, seed: u64) -> Vec<([f32; 2], f32)> {
        let mut rng = Rng::new(seed, 99);
        (0..n).map(|_| sampler.sample(rng.next_2d())).collect()
    }

    #[test]
    fn names_defaults_and_validation() {
        for name in Filter::NAMES {
            let f = Filter::from_name(name).unwrap();
            assert_eq!(f.name(), *name);
            assert!(f.validate().is_ok());
        }
        assert_eq!(Filter::from_name("Box"), Some(Filter::Box { radius: 0.5 }));
        assert_eq!(Filter::default(), Filter::Box { radius: 0.5 });
        assert_eq!(
            Filter::from_name("gaussian"),
            Some(Filter::Gaussian {
                radius: 1.5,
                sigma: 0.5
            })
        );
        assert_eq!(Filter::from_name("mitchell").unwrap().radius(), 2.0);
        assert_eq!(Filter::from_name("lanczos"), None);
        let bad = [
            Filter::Box { radius: 0.0 },
            Filter::Box { radius: -1.0 },
            Filter::Box { radius: f32::NAN },
            Filter::Box { radius: f32::INFINITY },
            Filter::Gaussian {
                radius: 1.0,
                sigma: 0.0,
            },
            Filter::Gaussian {
                radius: 1.0,
                sigma: f32::NAN,
            },
            Filter::Gaussian {
                radius: f32::NAN,
                sigma: 1.0,
            },
            Filter::Mitchell {
                radius: 2.0,
                b: f32::NAN,
                c: 0.3,
            },
            Filter::Mitchell {
                radius: 2.0,
                b: 0.3,
                c: f32::INFINITY,
            },
        ];
        for f in bad {
            assert!(f.validate().is_err(), "{f:?}");
        }
    }

    #[test]
    #[should_panic(expected = "radius must be finite and > 0")]
    fn sampler_rejects_invalid_filters() {
        FilterSampler::new(Filter::Box { radius: -1.0 });
    }

    #[test]
    fn erf_matches_reference_values() {
        // Reference values (Abramowitz & Stegun table 7.1 / high-precision evaluation).
        let table = [
            (0.0, 0.0),
            (0.1, 0.112_462_916_018_284_9),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (1.5, 0.966_105_146_475_310_7),
            (2.0, 0.995_322_265_018_952_7),
            (3.0, 0.999_977_909_503_001_4),
            (4.0, 0.999_999_984_582_742_1),
        ];
        for (x, e) in table {
            assert!((erf(x) - e).abs() < 1e-14, "erf({x}) = {} not {e}", erf(x));
            assert!((erf(-x) + e).abs() < 1e-14);
        }
        assert_eq!(erf(7.0), 1.0);
        assert_eq!(erf(-30.0), -1.0);
        // Continuous at the cut-off.
        assert!((erf(5.999_999) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn mitchell_kernel_integrates_to_one() {
        for (b, c) in [(1.0 / 3.0, 1.0 / 3.0), (0.0, 0.5), (1.0, 0.0), (0.2, 0.9)] {
            let i = 2.0 * simpson(|t| mitchell_1d(t, b, c), 0.0, 2.0, 4000);
            assert!((i - 1.0).abs() < 1e-9, "B {b} C {c}: {i}");
        }
    }

    #[test]
    fn offsets_lie_within_the_radius() {
        let edges = [0.0, 1e-7, 0.25, 0.5, 0.5 + 1e-7, 0.75, 1.0 - 1.0 / 16_777_216.0];
        for filter in test_filters() {
            let sampler = FilterSampler::new(filter);
            let r = filter.radius();
            let mut us: Vec<[f32; 2]> = edges.iter().flat_map(|&a| edges.iter().map(move |&b| [a, b])).collect();
            let mut rng = Rng::new(4, 4);
            us.extend((0..20_000).map(|_| rng.next_2d()));
            for u in us {
                let ([x, y], w) = sampler.sample(u);
                assert!(x.abs() <= r && y.abs() <= r, "{filter:?} u {u:?} -> ({x}, {y})");
                assert!(w.is_finite() && w != 0.0, "{filter:?} weight {w}");
            }
            // The extremes of u reach (almost) the edge of the support.
            let ([lo, _], _) = sampler.sample([0.0, 0.5]);
            let ([hi, _], _) = sampler.sample([1.0 - 1.0 / 16_777_216.0, 0.5]);
            assert!(
                lo < 0.0 && hi > 0.0 && lo <= -0.3 * r && hi >= 0.3 * r,
                "{filter:?}: {lo} {hi}"
            );
        }
    }

    #[test]
    fn box_reproduces_the_uniform_pixel() {
        let sampler = FilterSampler::new(Filter::from_name("box").unwrap());
        let mut rng = Rng::new(2, 3);
        for _ in 0..10_000 {
            let u = rng.next_2d();
            let (off, w) = sampler.sample(u);
            assert_eq!(off, [u[0] - 0.5, u[1] - 0.5]);
            assert_eq!(w, 1.0);
        }
        assert_eq!(Filter::Box { radius: 0.5 }.eval(0.3, -0.49), 1.0);
        assert_eq!(Filter::Box { radius: 0.5 }.eval(0.3, -0.51), 0.0);
    }

    /// Chi-square of the binned offsets of one axis against the bins' share of ∫|f1|.
    fn marginal_chi_square(filter: Filter, sampled: &FilterSampler, axis: usize) -> f64 {
        let bins = 40;
        let n = 100_000;
        let r = filter.radius() as f64;
        let width = 2.0 * r / bins as f64;
        let density = |x: f64| (filter.eval(x as f32, 0.0) as f64).abs();
        let mass: Vec<f64> = (0..bins)
            .map(|j| simpson(density, -r + j as f64 * width, -r + (j + 1) as f64 * width, 200))
            .collect();
        let total: f64 = mass.iter().sum();
        let mut counts = vec![0u32; bins];
        for (off, _) in draws(sampled, n, 17 + axis as u64) {
            let j = ((off[axis] as f64 + r) / width).floor() as usize;
            counts[j.min(bins - 1)] += 1;
        }
        counts
            .iter()
            .zip(&mass)
            .filter(|(_, &m)| m > 0.0)
            .map(|(&c, &m)| {
                let e = n as f64 * m / total;
                (c as f64 - e).powi(2) / e
            })
            .sum()
    }

    #[test]
    fn marginals_follow_the_filter() {
        // 39 degrees of freedom: the 99.99% quantile is about 78.
        for filter in test_filters() {
            let sampler = FilterSampler::new(filter);
            for axis in 0..2 {
                let chi2 = marginal_chi_square(filter, &sampler, axis);
                assert!(chi2 < 80.0, "{filter:?} axis {axis}: chi2 {chi2}");
            }
        }
        // The test has teeth: samples of a slightly wider Gaussian fail it.
        let wider = FilterSampler::new(Filter::Gaussian {
            radius: 1.5,
            sigma: 0.55,
        });
        let chi2 = marginal_chi_square(Filter::from_name("gaussian").unwrap(), &wider, 0);
        assert!(chi2 > 200.0, "chi2 {chi2}");
    }

    #[test]
    fn inverse_cdf_is_exact() {
        // The sampled offset's CDF (by quadrature of |f1|) is u itself, so weight 1 (box,
        // Gaussian) or a constant magnitude (Mitchell) is exact.
        for filter in test_filters() {
            let sampler = FilterSampler::new(filter);
            let r = filter.radius() as f64;
            let density = |x: f64| (filter.eval(x as f32, 0.0) as f64).abs();
            let total = simpson(density, -r, r, 20_000);
            for k in 0..=200 {
                let u = (k as f32 / 200.0).min(1.0 - 1.0 / 16_777_216.0);
                let ([x, _], _) = sampler.sample([u, 0.5]);
                let cdf = simpson(density, -r, x as f64, 4000) / total;
                assert!((cdf - u as f64).abs() < 2e-5, "{filter:?} u {u}: cdf {cdf}");
            }
        }
    }

    #[test]
    fn weighted_estimates_match_quadrature() {
        let g = |x: f64, y: f64| 1.0 + x * x + 0.5 * y * y + 0.3 * x * y + 0.2 * x - 0.1 * y;
        for filter in test_filters() {
            let r = filter.radius() as f64;
            let f = |x: f64, y: f64| filter.eval(x as f32, y as f32) as f64;
            let m = 400;
            let num = simpson(|x| simpson(|y| f(x, y) * g(x, y), -r, r, m), -r, r, m);
            let den = simpson(|x| simpson(|y| f(x, y), -r, r, m), -r, r, m);
            let truth = num / den;

            let n = 200_000;
            let samples = draws(&FilterSampler::new(filter), n, 5);
            let (mut sw, mut swg, mut saw, mut sawg) = (0.0, 0.0, 0.0, 0.0);
            for &([x, y], w) in &samples {
                let (w, v) = (w as f64, g(x as f64, y as f64));
                sw += w;
                swg += w * v;
                saw += w.abs();
                sawg += w.abs() * v;
            }
            let est = swg / sw;
            // Standard error of the ratio estimator.
            let mean_w = sw / n as f64;
            let var: f64 = samples
                .iter()
                .map(|&([x, y], w)| (w as f64 * (g(x as f64, y as f64) - est)).powi(2))
                .sum::<f64>()
                / (n as f64 - 1.0);
            let se = (var / n as f64).sqrt() / mean_w.abs();
            eprintln!("{filter:?}: estimate {est:.5} quadrature {truth:.5} se {se:.2e}");
            assert!((est - truth).abs() < 4.0 * se, "{filter:?}: {est} vs {truth} (se {se})");
            if let Filter::Mitchell { b, .. } = filter {
                if b < 1.0 {
                    // Ignoring the negative lobes' signs is measurably biased: the check has teeth.
                    let unsigned = sawg / saw;
                    assert!((unsigned - truth).abs() > 8.0 * se, "{filter:?}: unsigned {unsigned}");
                }
            }
        }
    }

    #[test]
    fn weights() {
        for filter in test_filters() {
            let sampler = FilterSampler::new(filter);
            for (off, w) in draws(&sampler, 20_000, 8) {
                match filter {
                    Filter::Box { .. } | Filter::Gaussian { .. } | Filter::Triangle { .. } => assert_eq!(w, 1.0),
                    Filter::Mitchell { .. } => {
                        let f = filter.eval(off[0], off[1]);
                        if f.abs() > 1e-4 {
                            assert_eq!(w > 0.0, f > 0.0, "{filter:?} at {off:?}: f {f} w {w}");
                        }
                        assert!(w.abs() >= 1.0 && w.abs() < 1.5, "{filter:?}: {w}");
                    }
                }
            }
        }
        // B-spline: no negative lobes, so weight exactly 1 in magnitude.
        let spline = FilterSampler::new(Filter::Mitchell {
            radius: 2.0,
            b: 1.0,
            c: 0.0,
        });
        assert!((spline.sample([0.3, 0.9]).1 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn wide_gaussian_has_variance_sigma_squared() {
        let sigma = 0.5f64;
        for radius in [10.0f32, 1.5] {
            let filter = Filter::Gaussian {
                radius,
                sigma: sigma as f32,
            };
            let r = radius as f64;
            let f = |x: f64| filter.eval(x as f32, 0.0) as f64;
            let expected = simpson(|x| x * x * f(x), -r, r, 20_000) / simpson(f, -r, r, 20_000);
            let samples = draws(&FilterSampler::new(filter), 200_000, 12);
            for axis in 0..2 {
                let n = samples.len() as f64;
                let mean = samples.iter().map(|s| s.0[axis] as f64).sum::<f64>() / n;
                let var = samples.iter().map(|s| (s.0[axis] as f64 - mean).powi(2)).sum::<f64>() / n;
                let ratio = var / (sigma * sigma);
                eprintln!(
                    "gaussian radius {radius} axis {axis}: variance / sigma^2 = {ratio:.4} (quadrature {:.4})",
                    expected / (sigma * sigma)
                );
                assert!(mean.abs() < 0.01, "mean {mean}");
                // Relative standard error of a variance from 200k samples: about 0.3%.
                assert!(
                    (var / expected - 1.0).abs() < 0.015,
                    "radius {radius}: {var} vs {expected}"
                );
                if radius > 5.0 {
                    // Effectively untruncated: sigma^2.
                    assert!((ratio - 1.0).abs() < 0.015, "radius {radius}: variance ratio {ratio}");
                } else {
                    // Truncated at 3 sigma and minus the tail value: clearly narrower.
                    assert!(ratio < 0.95, "radius {radius}: variance ratio {ratio}");
                }
            }
        }
    }

    #[test]
    fn stratified_input_gives_stratified_offsets() {
        // Monotone per axis: u in the lower half always lands left of u in the upper half.
        for filter in test_filters() {
            let sampler = FilterSampler::new(filter);
            let mut last = f32::NEG_INFINITY;
            for k in 0..1000 {
                let ([x, _], _) = sampler.sample([k as f32 / 1000.0, 0.5]);
                assert!(x >= last, "{filter:?}: not monotone at {k}");
                last = x;
            }
        }
    }

    #[test]
    fn axis_tables_follow_the_exact_inverse() {
        // The GPU's table sampling against the exact one, on a fine grid of u. Linear
        // interpolation between exact nodes maps each cell of p onto the exact range of
        // offsets, so the table's offsets have the exact CDF to within one cell everywhere;
        // within a cell they depart from the exact inverse only where its slope changes fast
        // (where the filter falls to zero), so almost all offsets are within 1e-3 radii.
        // Weights (the sign) equal the exact sampler's except at a sign change's own u.
        let cdf_error = |exact: &FilterSampler, table: &AxisTable, n: usize| {
            let Shape::Tabulated(cdf) = &exact.shape else {
                unreachable!()
            };
            (0..n)
                .map(|k| {
                    let p = (k as f64 + 0.5) / n as f64;
                    let t = table.sample([(0.5 + 0.5 * p) as f32, 0.5]).0[0] as f64;
                    (cdf.cdf(t / cdf.scale) / cdf.total - p).abs()
                })
                .fold(0.0, f64::max)
        };
        for f in test_filters() {
            let exact = FilterSampler::new(f);
            let Some(table) = exact.axis_table(AxisTable::CELLS) else {
                assert!(matches!(f, Filter::Box { .. } | Filter::Triangle { .. }), "{f:?}");
                continue;
            };
            assert_eq!(table.offsets.len(), AxisTable::CELLS + 1);
            assert_eq!(table.offsets[0], 0.0);
            assert!((table.offsets[AxisTable::CELLS] - f.radius()).abs() <= 1e-5 * f.radius());
            let n = 200_000;
            let (mut far, mut sign_flips, mut worst) = (0, 0, 0.0f32);
            for k in 0..n {
                let u = (k as f32 + 0.5) / n as f32;
                let (a, wa) = exact.sample([u, 0.5]);
                let (b, wb) = table.sample([u, 0.5]);
                let e = (a[0] - b[0]).abs();
                worst = worst.max(e);
                far += (e > 1e-3 * f.radius()) as usize;
                sign_flips += (wa != wb) as usize;
                assert!(b[0].abs() <= f.radius(), "{f:?}: {b:?}");
            }
            let ce = cdf_error(&exact, &table, 100_000);
            eprintln!(
                "{f:?}: CDF error {ce:.2e} (a cell: {:.2e}); offsets: worst {worst:.2e} px, {far} of {n} \
                 beyond 1e-3 radii; {sign_flips} weights differ",
                1.0 / AxisTable::CELLS as f64
            );
            assert!(ce <= 1.0 / AxisTable::CELLS as f64 + 1e-6, "{f:?}: CDF error {ce}");
            assert!(far <= n / 200, "{f:?}: {far} offsets beyond 1e-3 radii");
            assert!(sign_flips <= 8, "{f:?}: {sign_flips} weights differ");
            // A 16-cell table misses by far more than a fine cell: the test can fail.
            let coarse = exact.axis_table(16).unwrap();
            let ce = cdf_error(&exact, &coarse, 10_000);
            assert!(ce > 4.0 / AxisTable::CELLS as f64, "{f:?}: a 16-cell table within {ce}");
        }
    }
}
