//! Equirectangular (latitude-longitude) environment maps with luminance importance sampling.
//!
//! # Direction convention (Mitsuba 3 `envmap`, local frame, +Y up)
//!
//! Mitsuba 3, `src/emitters/envmap.cpp` (mitsuba-renderer/mitsuba3, commit 0179ad9f),
//! `direction_to_uv`:
//! `Point2f(dr::atan2(d.x(), -d.z()) * dr::InvTwoPi<Float>, dr::safe_acos(d.y()) * dr::InvPi<Float>)`,
//! and `uv_to_direction`: `Vector3f(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta)` with
//! `theta = uv.y() * Pi`, `phi = uv.x() * TwoPi`. Its `eval_spectrum` then does
//! `uv.x() -= half_texel(); uv -= dr::floor(uv); uv *= Vector2f(res - 1u);` where `res` is the
//! image size plus one padded column (a copy of column 0) and `half_texel() = .5f / (res.x - 1)`,
//! followed by bilinear interpolation between the four texels around `floor(uv)`.
//!
//! So, for a `W x H` image, with column `c` and row `r` (row 0 at the top of the file):
//! - texel `(c, r)` sits exactly at `phi = 2 pi (c + 0.5) / W`, `theta = pi r / (H - 1)`;
//!   rows are samples from the zenith (row 0, `theta = 0`) to the nadir (row `H - 1`,
//!   `theta = pi`) inclusive, not cell centres;
//! - the direction is `(sin phi sin theta, cos theta, -cos phi sin theta)`: `-Z` is the
//!   horizontal seam (between the last and the first column), `+X` a quarter of the way
//!   across, `+Z` the middle of the image, `-X` three quarters;
//! - horizontally the image wraps (the last column blends into the first), vertically it is
//!   clamped at the poles.
//!
//! Older Mitsuba 3 versions lacked the half-texel shift (texel `c` at `phi = 2 pi c / W`);
//! the shift is [`EnvMap::HALF_TEXEL_SHIFT`].
//!
//! # Sampling
//!
//! The bilinear radiance is importance sampled by a piecewise-constant density over the
//! `W x (H - 1)` cells between texel centres, each cell's probability being the exact
//! integral of the bilinear luminance times `sin(theta)` over it (so a cell has zero
//! probability only where the radiance is zero throughout). Within a cell, `phi` and
//! `cos(theta)` are uniform, so the solid-angle density is constant over each cell: it is
//! finite everywhere, poles included (no `1 / sin(theta)`), and exactly `1 / (4 pi)` for a
//! constant map.

use crate::sampling::distribution::Distribution2D;
use glam::Vec3;
use std::f64::consts::PI;

pub use crate::math::luminance;

/// An equirectangular (latitude-longitude) environment, radiance in linear RGB, with
/// importance sampling proportional to luminance * sin(theta).
#[derive(Clone, Debug)]
pub struct EnvMap {
    pub width: u32,
    pub height: u32,
    /// Sanitized texels (unscaled), row-major, row 0 = zenith.
    texels: Vec<Vec3>,
    scale: f32,
    bad_texels: usize,
    /// Over the `width x (height - 1)` cells between texel centres.
    dist: Distribution2D,
    /// `cos(pi j / (height - 1))` for `j` in `0..height`.
    row_cos: Vec<f64>,
    /// Per cell row: `1 / ((height - 1) * 2 pi * (cos theta_j - cos theta_{j+1}))`, turning a
    /// density over the unit square into one over solid angle.
    inv_row_solid_angle: Vec<f32>,
    /// Integral of the scaled radiance over the sphere / 4 pi.
    mean: Vec3,
}

impl EnvMap {
    /// Whether texel centres are shifted by half a texel in `phi` (Mitsuba 3's current
    /// convention). See the module documentation.
    pub const HALF_TEXEL_SHIFT: bool = true;

    /// `texels` is row-major with row 0 the top of the image (the zenith), linear RGB.
    /// Non-finite or negative channels are set to 0 and counted in [`EnvMap::bad_texels`].
    /// `scale` multiplies all radiance and must be finite and non-negative. The map must be at
    /// least 1x2 texels (one row at each pole).
    pub fn new(width: u32, height: u32, texels: Vec<Vec3>, scale: f32) -> Result<EnvMap, String> {
        if width < 1 || height < 2 {
            return Err(format!(
                "environment map must be at least 1x2 texels (one row per pole), got {width}x{height}"
            ));
        }
        let (w, h) = (width as usize, height as usize);
        let n = w
            .checked_mul(h)
            .ok_or_else(|| format!("environment map {width}x{height} is too large"))?;
        if texels.len() != n {
            return Err(format!(
                "environment map {width}x{height} needs {n} texels, got {}",
                texels.len()
            ));
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(format!("environment map scale must be finite and >= 0, got {scale}"));
        }
        let mut bad_texels = 0usize;
        let texels: Vec<Vec3> = texels
            .into_iter()
            .map(|t| {
                let ok = |c: f32| c.is_finite() && c >= 0.0;
                if !(ok(t.x) && ok(t.y) && ok(t.z)) {
                    bad_texels += 1;
                }
                let fix = |c: f32| if c.is_finite() && c > 0.0 { c } else { 0.0 };
                Vec3::new(fix(t.x), fix(t.y), fix(t.z))
            })
            .collect();

        let cells_v = h - 1;
        let d_theta = PI / cells_v as f64;
        let row_cos: Vec<f64> = (0..h)
            .map(|j| if j == cells_v { -1.0 } else { (j as f64 * d_theta).cos() })
            .collect();
        let mut weights = vec![0.0f32; w * cells_v];
        let mut inv_row_solid_angle = Vec::with_capacity(cells_v);
        let mut sum = [0.0f64; 3];
        for j in 0..cells_v {
            // Integral over the cell row of a quantity varying linearly in theta from `top` at
            // theta0 to `bottom` at theta1, times sin(theta):  a * top + b * bottom.
            let (t0, t1) = (j as f64 * d_theta, (j + 1) as f64 * d_theta);
            let (c0, c1) = (row_cos[j], row_cos[j + 1]);
            let int_s = c0 - c1; // integral of sin over [t0, t1]
            let int_ts = -c1 + (t1.sin() - t0.sin()) / d_theta; // integral of ((t - t0) / dt) sin
            let (a, b) = ((int_s - int_ts).max(0.0), int_ts.max(0.0));
            inv_row_solid_angle.push((1.0 / (cells_v as f64 * 2.0 * PI * int_s)) as f32);
            for i in 0..w {
                let i1 = (i + 1) % w;
                let top = (texels[j * w + i] + texels[j * w + i1]).as_dvec3() * 0.5;
                let bottom = (texels[(j + 1) * w + i] + texels[(j + 1) * w + i1]).as_dvec3() * 0.5;
                let cell = top * a + bottom * b;
                sum[0] += cell.x;
                sum[1] += cell.y;
                sum[2] += cell.z;
                // math::luminance in f64, the precision of the cell integral.
                let lum = 0.2126 * cell.x + 0.7152 * cell.y + 0.0722 * cell.z;
                // Keep every non-black cell sampleable after rounding to f32.
                weights[j * w + i] = if lum > 0.0 {
                    (lum as f32).max(f32::MIN_POSITIVE)
                } else {
                    0.0
                };
            }
        }
        // Integral over the sphere = sum * (2 pi / W); mean = that / (4 pi).
        let norm = f64::from(scale) / (2.0 * w as f64);
        let mean = Vec3::new((sum[0] * norm) as f32, (sum[1] * norm) as f32, (sum[2] * norm) as f32);
        Ok(EnvMap {
            width,
            height,
            texels,
            scale,
            bad_texels,
            dist: Distribution2D::new(&weights, w, cells_v),
            row_cos,
            inv_row_solid_angle,
            mean,
        })
    }

    /// How many input texels had a non-finite or negative channel (set to 0).
    pub fn bad_texels(&self) -> usize {
        self.bad_texels
    }

    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The sanitized, unscaled texels, row-major, row 0 = zenith.
    pub fn texels(&self) -> &[Vec3] {
        &self.texels
    }

    /// The Mitsuba direction of texel `(column, row)`'s centre (local frame). See the module
    /// documentation.
    pub fn texel_direction(&self, column: u32, row: u32) -> Vec3 {
        let shift = if Self::HALF_TEXEL_SHIFT { 0.5 } else { 0.0 };
        let phi = 2.0 * PI * (f64::from(column) + shift) / f64::from(self.width);
        let theta = PI * f64::from(row) / f64::from(self.height - 1);
        spherical(phi, theta.cos(), theta.sin())
    }

    /// `(u, v)` of Mitsuba's `direction_to_uv` (u in `(-0.5, 0.5]`, v in `[0, 1]`), NaN-free.
    #[inline]
    fn direction_to_uv(dir: Vec3) -> (f32, f32) {
        let u = dir.x.atan2(-dir.z) * (0.5 * std::f32::consts::FRAC_1_PI);
        // Equal to acos(d.y) for a unit vector, but accurate near the poles and tolerant of
        // slightly unnormalized input.
        let theta = (dir.x * dir.x + dir.z * dir.z).sqrt().atan2(dir.y);
        (u, theta * std::f32::consts::FRAC_1_PI)
    }

    /// Horizontal texel coordinate in `[0, 1)` after the half-texel shift and wrapping.
    #[inline]
    fn shifted_u(&self, u: f32) -> f32 {
        let mut x = u;
        if Self::HALF_TEXEL_SHIFT {
            x -= 0.5 / self.width as f32;
        }
        x -= x.floor();
        if x >= 1.0 {
            0.0
        } else {
            x
        }
    }

    /// Radiance arriving from direction `dir` (unit, in the map's local frame, +Y up),
    /// bilinear filtered exactly as Mitsuba 3's `eval_spectrum`. Non-finite input gives 0.
    pub fn eval(&self, dir: Vec3) -> Vec3 {
        if !dir.is_finite() {
            return Vec3::ZERO;
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let (u, v) = Self::direction_to_uv(dir);
        let x = self.shifted_u(u) * w as f32;
        let y = v.clamp(0.0, 1.0) * (h - 1) as f32;
        let px = (x as usize).min(w - 1);
        let py = (y as usize).min(h - 2);
        let (fx, fy) = (x - px as f32, y - py as f32);
        let px1 = (px + 1) % w;
        let t = |r: usize, c: usize| self.texels[r * w + c];
        let top = t(py, px) * (1.0 - fx) + t(py, px1) * fx;
        let bottom = t(py + 1, px) * (1.0 - fx) + t(py + 1, px1) * fx;
        (top * (1.0 - fy) + bottom * fy) * self.scale
    }

    /// The sampling cell `(column, row)` holding `dir`.
    fn cell_of(&self, dir: Vec3) -> (usize, usize) {
        let (w, cells_v) = (self.width as usize, self.height as usize - 1);
        let (u, v) = Self::direction_to_uv(dir);
        let cx = ((self.shifted_u(u) * w as f32) as usize).min(w - 1);
        let cy = ((v.clamp(0.0, 1.0) * cells_v as f32) as usize).min(cells_v - 1);
        (cx, cy)
    }

    /// Samples a direction (local frame) with density in solid angle; returns
    /// `(dir, radiance, pdf)`. A black map returns zero radiance and pdf 0 (callers must skip
    /// samples with pdf 0).
    pub fn sample(&self, u: [f32; 2]) -> (Vec3, Vec3, f32) {
        let (w, cells_v) = (self.width as usize, self.height as usize - 1);
        let ([x, y], pdf2d) = self.dist.sample(u);
        let sy = f64::from(y) * cells_v as f64;
        let j = (sy as usize).min(cells_v - 1);
        let t = (sy - j as f64).clamp(0.0, 1.0);
        let cos_theta = self.row_cos[j] + t * (self.row_cos[j + 1] - self.row_cos[j]);
        let sin_theta = ((1.0 - cos_theta) * (1.0 + cos_theta)).max(0.0).sqrt();
        let shift = if Self::HALF_TEXEL_SHIFT { 0.5 / w as f64 } else { 0.0 };
        let phi = 2.0 * PI * (f64::from(x) + shift);
        let dir = spherical(phi, cos_theta, sin_theta);
        if self.dist.all_zero() || pdf2d <= 0.0 {
            return (dir, Vec3::ZERO, 0.0);
        }
        let pdf = pdf2d * self.inv_row_solid_angle[j];
        (dir, self.eval(dir), pdf)
    }

    /// Density (solid angle) with which [`EnvMap::sample`] returns `dir`; 0 for a black map.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        if self.dist.all_zero() || !dir.is_finite() {
            return 0.0;
        }
        let (cx, cy) = self.cell_of(dir);
        self.cell_pdf(cx, cy)
    }

    /// The solid-angle density of [`EnvMap::sample`] anywhere in cell `(column, row)` of the
    /// `width x (height - 1)` cells between texel centres (`column < width`,
    /// `row < height - 1`); 0 for a black map. [`EnvMap::pdf`] is this at the direction's cell.
    pub fn cell_pdf(&self, column: usize, row: usize) -> f32 {
        if self.dist.all_zero() {
            return 0.0;
        }
        let (w, cells_v) = (self.width as usize, self.height as usize - 1);
        let centre = [(column as f32 + 0.5) / w as f32, (row as f32 + 0.5) / cells_v as f32];
        self.dist.pdf(centre) * self.inv_row_solid_angle[row]
    }

    /// The sampling distribution over the cells (row-major, rows from the zenith): what
    /// [`EnvMap::sample`] inverts. Exposed so that another renderer (the GPU kernel) samples
    /// the very same tables.
    pub fn distribution(&self) -> &Distribution2D {
        &self.dist
    }

    /// `cos(pi j / (height - 1))` for `j` in `0..height` (the last exactly -1): a sample's
    /// `cos(theta)` is interpolated linearly between its cell row's two entries.
    pub fn row_cos(&self) -> &[f64] {
        &self.row_cos
    }

    /// Mean radiance (for power estimates / light selection): the integral of the bilinear,
    /// scaled radiance over the sphere divided by 4 pi (computed exactly, not by sampling).
    pub fn mean_radiance(&self) -> Vec3 {
        self.mean
    }
}

/// Mitsuba's `uv_to_direction` in terms of phi and theta.
#[inline]
fn spherical(phi: f64, cos_theta: f64, sin_theta: f64) -> Vec3 {
    let (sin_phi, cos_phi) = phi.sin_cos();
    Vec3::new(
        (sin_phi * sin_theta) as f32,
        cos_theta as f32,
        (-cos_phi * sin_theta) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::{sample_sphere, Rng};
    use std::f32::consts::PI as PI32;

    fn random_map(w: u32, h: u32, seed: u64) -> EnvMap {
        let mut rng = Rng::new(seed, 1);
        let texels = (0..w * h)
            .map(|_| {
                let z = rng.next_f32();
                if z < 0.3 {
                    Vec3::ZERO
                } else {
                    Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * (4.0 * z * z)
                }
            })
            .collect();
        EnvMap::new(w, h, texels, 1.5).unwrap()
    }

    /// Midpoint quadrature of `f` over the sphere in (phi, cos theta), which has dω = dphi dz.
    fn sphere_quadrature(n_phi: usize, n_z: usize, mut f: impl FnMut(Vec3) -> [f64; 3]) -> [f64; 3] {
        let mut acc = [0.0f64; 3];
        let d = (2.0 * PI / n_phi as f64) * (2.0 / n_z as f64);
        for iz in 0..n_z {
            let z = 1.0 - 2.0 * (iz as f64 + 0.5) / n_z as f64;
            let s = (1.0 - z * z).max(0.0).sqrt();
            for ip in 0..n_phi {
                let phi = 2.0 * PI * (ip as f64 + 0.5) / n_phi as f64;
                let v = f(spherical(phi, z, s));
                for k in 0..3 {
                    acc[k] += v[k] * d;
                }
            }
        }
        acc
    }

    #[test]
    fn constructor_validates_and_counts_bad_texels() {
        assert!(EnvMap::new(4, 1, vec![Vec3::ONE; 4], 1.0).is_err());
        assert!(EnvMap::new(0, 2, vec![], 1.0).is_err());
        assert!(EnvMap::new(4, 2, vec![Vec3::ONE; 7], 1.0).is_err());
        assert!(EnvMap::new(4, 2, vec![Vec3::ONE; 8], f32::NAN).is_err());
        assert!(EnvMap::new(4, 2, vec![Vec3::ONE; 8], -1.0).is_err());
        let mut t = vec![Vec3::ONE; 8];
        t[1] = Vec3::new(f32::NAN, 1.0, 1.0);
        t[2] = Vec3::new(1.0, -2.0, 1.0);
        t[3] = Vec3::splat(f32::INFINITY);
        let m = EnvMap::new(4, 2, t, 1.0).unwrap();
        assert_eq!(m.bad_texels(), 3);
        assert_eq!(m.texels()[1], Vec3::new(0.0, 1.0, 1.0));
        assert_eq!(m.texels()[3], Vec3::ZERO);
    }

    #[test]
    fn constant_map_is_uniform() {
        let c = Vec3::new(0.5, 1.0, 2.0);
        let m = EnvMap::new(16, 9, vec![c; 16 * 9], 2.0).unwrap();
        let expected = 1.0 / (4.0 * PI32);
        let mut rng = Rng::new(1, 1);
        for _ in 0..2000 {
            let d = sample_sphere(rng.next_2d());
            assert!((m.pdf(d) - expected).abs() < 1e-5 * expected, "pdf {} at {d}", m.pdf(d));
            assert!((m.eval(d) - 2.0 * c).abs().max_element() < 1e-5);
            let (dir, radiance, pdf) = m.sample(rng.next_2d());
            assert!((dir.length() - 1.0).abs() < 1e-5);
            assert!((pdf - expected).abs() < 1e-5 * expected);
            assert!((radiance - 2.0 * c).abs().max_element() < 1e-5);
        }
        for pole in [Vec3::Y, -Vec3::Y] {
            assert!((m.pdf(pole) - expected).abs() < 1e-5 * expected);
            assert!((m.eval(pole) - 2.0 * c).abs().max_element() < 1e-5);
        }
        assert!((m.mean_radiance() - 2.0 * c).abs().max_element() < 1e-5);
    }

    #[test]
    fn direction_convention_worked_example() {
        // 8x5 map, only texel (column 2, row 1) lit. Mitsuba 3 puts it at
        // phi = 2 pi (2 + 0.5) / 8 = 112.5 deg, theta = pi * 1 / (5 - 1) = 45 deg:
        // d = (sin phi sin theta, cos theta, -cos phi sin theta)
        //   = (0.92388 * 0.70711, 0.70711, 0.38268 * 0.70711) = (0.65328, 0.70711, 0.27060).
        let (w, h) = (8u32, 5u32);
        let mut t = vec![Vec3::ZERO; 40];
        t[8 + 2] = Vec3::new(1.0, 2.0, 3.0);
        let m = EnvMap::new(w, h, t, 1.0).unwrap();
        let d = Vec3::new(0.65328, std::f32::consts::FRAC_1_SQRT_2, 0.27060); // cos 45 deg = 0.70711
        assert!((m.texel_direction(2, 1) - d).abs().max_element() < 1e-4);
        assert!(
            (m.eval(d) - Vec3::new(1.0, 2.0, 3.0)).abs().max_element() < 1e-3,
            "{}",
            m.eval(d)
        );
        // Half-way to column 3 (phi = 135 deg) the bilinear weight is 1/2.
        let half = spherical(135f64.to_radians(), 45f64.to_radians().cos(), 45f64.to_radians().sin());
        assert!((m.eval(half) - Vec3::new(0.5, 1.0, 1.5)).abs().max_element() < 1e-4);
        // Half-way to row 2 (theta = 67.5 deg) likewise.
        let down = spherical(
            112.5f64.to_radians(),
            67.5f64.to_radians().cos(),
            67.5f64.to_radians().sin(),
        );
        assert!((m.eval(down) - Vec3::new(0.5, 1.0, 1.5)).abs().max_element() < 1e-4);
        // The neighbouring texel centres are dark.
        assert!(m.eval(m.texel_direction(3, 1)).max_element() < 1e-5);
        assert!(m.eval(m.texel_direction(2, 2)).max_element() < 1e-5);

        // Axes: -Z is the seam, +X a quarter across, +Z the middle, row 0 the zenith.
        let mut t = vec![Vec3::ZERO; 40];
        for r in 0..5 {
            t[r * 8] = Vec3::X; // column 0 red
            t[r * 8 + 7] = Vec3::Z; // column 7 blue
            t[r * 8 + 3] = Vec3::Y; // columns 3 and 4 green: +Z falls between them
            t[r * 8 + 4] = Vec3::Y;
        }
        let m = EnvMap::new(8, 5, t, 1.0).unwrap();
        assert!((m.eval(-Vec3::Z) - Vec3::new(0.5, 0.0, 0.5)).abs().max_element() < 1e-5);
        assert!((m.eval(Vec3::Z) - Vec3::Y).abs().max_element() < 1e-5);
        // +X: u = 0.25, shifted column coordinate 0.25 * 8 - 0.5 = 1.5: between columns 1 and 2.
        assert!(m.eval(Vec3::X).max_element() < 1e-5);
        let mut t = vec![Vec3::ZERO; 40];
        t[..8].iter_mut().for_each(|x| *x = Vec3::ONE); // row 0
        let m = EnvMap::new(8, 5, t, 1.0).unwrap();
        assert!((m.eval(Vec3::Y) - Vec3::ONE).abs().max_element() < 1e-6);
        assert_eq!(m.eval(-Vec3::Y), Vec3::ZERO);
    }

    #[test]
    fn one_bright_texel_attracts_all_samples() {
        let (w, h) = (32u32, 16u32);
        let mut t = vec![Vec3::splat(1e-3); (w * h) as usize];
        let (c, r) = (20u32, 5u32);
        t[(r * w + c) as usize] = Vec3::splat(1e5);
        let m = EnvMap::new(w, h, t, 1.0).unwrap();
        let target = m.texel_direction(c, r);
        // Cells touching the texel span one texel in each direction.
        let max_angle = (2.0 * PI32 / w as f32).max(PI32 / (h - 1) as f32) * 1.5;
        let mut rng = Rng::new(7, 7);
        let n = 20_000;
        let mut near = 0;
        for _ in 0..n {
            let (dir, radiance, pdf) = m.sample(rng.next_2d());
            assert!(pdf > 0.0 && pdf.is_finite());
            assert_eq!(radiance, m.eval(dir));
            if dir.dot(target).clamp(-1.0, 1.0).acos() < max_angle {
                near += 1;
            }
        }
        assert!(
            near as f64 > 0.999 * n as f64,
            "only {near} of {n} near the bright texel"
        );
    }

    #[test]
    fn pdf_integrates_to_one_and_matches_samples() {
        let m = random_map(24, 13, 3);
        let [i, _, _] = sphere_quadrature(1200, 1200, |d| [m.pdf(d) as f64; 3]);
        assert!((i - 1.0).abs() < 2e-3, "integral of pdf = {i}");

        let mut rng = Rng::new(11, 2);
        let n = 100_000;
        let mut mismatched = 0;
        for _ in 0..n {
            let (dir, radiance, pdf) = m.sample(rng.next_2d());
            assert!(pdf > 0.0 && pdf.is_finite() && radiance.is_finite());
            assert!(radiance.max_element() > 0.0, "sampled a black direction {dir}");
            if (m.pdf(dir) - pdf).abs() > 1e-4 * pdf {
                mismatched += 1; // only on cell boundaries, by rounding
            }
        }
        assert!(mismatched < n / 1000, "{mismatched} pdf mismatches");
    }

    #[test]
    fn sampling_frequencies_match_cells_chi_square() {
        let m = random_map(12, 7, 5);
        let (w, cv) = (12usize, 6usize);
        let mut rng = Rng::new(13, 3);
        let n = 300_000u64;
        let mut counts = vec![0u64; w * cv];
        for _ in 0..n {
            let (dir, _, _) = m.sample(rng.next_2d());
            let (cx, cy) = m.cell_of(dir);
            counts[cy * w + cx] += 1;
        }
        let mut chi2 = 0.0;
        let mut dof = 0;
        for cy in 0..cv {
            for cx in 0..w {
                let p = m
                    .dist
                    .pdf([(cx as f32 + 0.5) / w as f32, (cy as f32 + 0.5) / cv as f32]) as f64
                    / (w * cv) as f64;
                let e = p * n as f64;
                let o = counts[cy * w + cx] as f64;
                if e == 0.0 {
                    assert!(o <= 3.0, "cell ({cx}, {cy}) has zero probability but {o} samples");
                } else if e >= 5.0 {
                    chi2 += (o - e).powi(2) / e;
                    dof += 1;
                }
            }
        }
        let k = (dof - 1) as f64;
        let critical = k * (1.0 - 2.0 / (9.0 * k) + 3.719 * (2.0 / (9.0 * k)).sqrt()).powi(3);
        assert!(chi2 < critical, "chi2 {chi2}, dof {k}, critical {critical}");
    }

    #[test]
    fn importance_sampled_irradiance_matches_quadrature() {
        let m = random_map(24, 13, 8);
        let cosine = |d: Vec3| d.y.max(0.0) as f64;
        let quad = sphere_quadrature(1500, 1500, |d| {
            let l = m.eval(d);
            let c = cosine(d);
            [l.x as f64 * c, l.y as f64 * c, l.z as f64 * c]
        });
        let mut rng = Rng::new(17, 4);
        let n = 200_000;
        let mut acc = [0.0f64; 3];
        for _ in 0..n {
            let (d, l, pdf) = m.sample(rng.next_2d());
            let wgt = cosine(d) / pdf as f64;
            acc[0] += l.x as f64 * wgt;
            acc[1] += l.y as f64 * wgt;
            acc[2] += l.z as f64 * wgt;
        }
        for k in 0..3 {
            let mc = acc[k] / n as f64;
            assert!(
                (mc - quad[k]).abs() < 0.01 * quad[k],
                "channel {k}: MC {mc} vs quadrature {}",
                quad[k]
            );
        }
        // And the exact mean radiance against quadrature of the whole sphere.
        let all = sphere_quadrature(1500, 1500, |d| {
            let l = m.eval(d);
            [l.x as f64, l.y as f64, l.z as f64]
        });
        let mean = m.mean_radiance();
        for (k, &q) in all.iter().enumerate() {
            let q = q / (4.0 * PI);
            assert!((mean[k] as f64 - q).abs() < 1e-3 * q, "mean {k}: {} vs {q}", mean[k]);
        }
    }

    #[test]
    fn pdf_positive_wherever_radiance_is() {
        // Unbiased MIS needs pdf > 0 wherever eval > 0; and a black region is never sampled.
        let mut t = vec![Vec3::ZERO; 10 * 6];
        t[2 * 10 + 9] = Vec3::new(0.0, 0.0, 1e-30); // tiny, on the seam
        t[4 * 10 + 3] = Vec3::splat(5.0);
        let sparse = EnvMap::new(10, 6, t, 1.0).unwrap();
        for (m, must_have_dark) in [(random_map(16, 9, 21), false), (sparse, true)] {
            let mut rng = Rng::new(23, 5);
            let (mut lit, mut dark) = (0, 0);
            for _ in 0..100_000 {
                let d = sample_sphere(rng.next_2d());
                if m.eval(d).max_element() > 0.0 {
                    assert!(m.pdf(d) > 0.0, "radiance {} but pdf 0 at {d}", m.eval(d));
                    lit += 1;
                } else {
                    dark += 1;
                }
            }
            assert!(lit > 0 && (dark > 0 || !must_have_dark));
        }
    }

    #[test]
    fn black_map_and_poles_are_safe() {
        let m = EnvMap::new(4, 3, vec![Vec3::ZERO; 12], 1.0).unwrap();
        let (d, l, pdf) = m.sample([0.3, 0.7]);
        assert!(d.is_finite() && l == Vec3::ZERO && pdf == 0.0);
        assert_eq!(m.pdf(Vec3::Y), 0.0);
        assert_eq!(m.mean_radiance(), Vec3::ZERO);

        let m = random_map(8, 4, 2);
        for u in [[0.0, 0.0], [0.999_999_9, 0.999_999_9], [0.5, 0.0], [0.5, 0.999_999_9]] {
            let (d, l, pdf) = m.sample(u);
            assert!(d.is_finite() && l.is_finite() && pdf.is_finite() && pdf >= 0.0);
        }
        for d in [Vec3::Y, -Vec3::Y, Vec3::new(0.0, 1.0, 1e-30), Vec3::splat(f32::NAN)] {
            assert!(m.pdf(d).is_finite() && m.eval(d).is_finite());
        }
    }
}
