//! Spectra to RGB, approximately: glint renders in linear sRGB.
//!
//! - Colour matching: the CIE 1931 2-degree observer by Wyman, Sloan and Shirley's
//!   multi-lobe Gaussian fit (JCGT 2013), summed at 1 nm from 360 to 830 nm, then the
//!   XYZ to linear sRGB (D65) matrix.
//! - Illuminants (`L`, `I`): pbrt-v4 divides every light's spectrum by its luminance, so
//!   a blackbody or a sampled spectrum emits luminance 1 (times `scale`); here too: the RGB
//!   is normalised to luminance (Y) 1.
//! - Reflectances: XYZ under an equal-energy light, to sRGB, divided by the sRGB of the
//!   equal-energy white, so that a constant spectrum 1 is RGB (1, 1, 1).
//! - Unbounded spectra (eta, k): sampled at 610, 550 and 465 nm for R, G and B.

use glam::Vec3;

fn lobe(l: f64, mu: f64, s1: f64, s2: f64) -> f64 {
    let s = if l < mu { s1 } else { s2 };
    let t = (l - mu) / s;
    (-0.5 * t * t).exp()
}

/// CIE 1931 colour matching functions (analytic fit).
pub fn cmf(l: f64) -> [f64; 3] {
    let x =
        1.056 * lobe(l, 599.8, 37.9, 31.0) + 0.362 * lobe(l, 442.0, 16.0, 26.7) - 0.065 * lobe(l, 501.1, 20.4, 26.2);
    let y = 0.821 * lobe(l, 568.8, 46.9, 40.5) + 0.286 * lobe(l, 530.9, 16.3, 31.1);
    let z = 1.217 * lobe(l, 437.0, 11.8, 36.0) + 0.681 * lobe(l, 459.0, 26.0, 13.8);
    [x, y, z]
}

fn xyz_to_srgb(c: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = c;
    [
        3.2404542 * x - 1.5371385 * y - 0.4985314 * z,
        -0.9692660 * x + 1.8760108 * y + 0.0415560 * z,
        0.0556434 * x - 0.2040259 * y + 1.0572252 * z,
    ]
}

fn xyz_of(f: impl Fn(f64) -> f64) -> [f64; 3] {
    let mut acc = [0.0; 3];
    for i in 360..=830 {
        let l = i as f64;
        let s = f(l);
        if !s.is_finite() {
            continue;
        }
        let c = cmf(l);
        for k in 0..3 {
            acc[k] += s * c[k];
        }
    }
    acc
}

fn to_vec(c: [f64; 3]) -> Vec3 {
    Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)
}

/// An emission spectrum as linear sRGB of luminance 1 (black if it has none).
pub fn illuminant_rgb(f: impl Fn(f64) -> f64) -> Vec3 {
    let xyz = xyz_of(f);
    if xyz[1].is_nan() || xyz[1] <= 0.0 {
        return Vec3::ZERO;
    }
    let rgb = xyz_to_srgb([xyz[0] / xyz[1], 1.0, xyz[2] / xyz[1]]);
    to_vec(rgb).max(Vec3::ZERO)
}

/// A reflectance spectrum as linear sRGB (see the module notes).
pub fn reflectance_rgb(f: impl Fn(f64) -> f64) -> Vec3 {
    let white = xyz_to_srgb(xyz_of(|_| 1.0));
    let c = xyz_to_srgb(xyz_of(f));
    Vec3::new(
        (c[0] / white[0]) as f32,
        (c[1] / white[1]) as f32,
        (c[2] / white[2]) as f32,
    )
    .max(Vec3::ZERO)
}

/// An unbounded spectrum (eta, k) sampled at one wavelength per channel.
pub fn sampled_rgb(f: impl Fn(f64) -> f64) -> Vec3 {
    Vec3::new(f(610.0) as f32, f(550.0) as f32, f(465.0) as f32)
}

/// Planck's law (any constant factor: the result is normalised).
pub fn planck(lambda_nm: f64, t: f64) -> f64 {
    let l = lambda_nm * 1e-9;
    let c2 = 1.4387769e-2; // hc/k in m K
    1.0 / (l.powi(5) * ((c2 / (l * t)).exp() - 1.0))
}

/// A blackbody of temperature `t` kelvin, luminance 1 (pbrt-v4 normalises it).
pub fn blackbody_rgb(t: f64) -> Vec3 {
    if t.is_nan() || t <= 0.0 {
        return Vec3::ZERO;
    }
    illuminant_rgb(|l| planck(l, t))
}

/// A piecewise-linear spectrum from (wavelength, value) pairs sorted by wavelength: zero
/// outside their range, as in pbrt.
pub fn piecewise(pairs: &[(f64, f64)]) -> impl Fn(f64) -> f64 + '_ {
    move |l| {
        let (Some(first), Some(last)) = (pairs.first(), pairs.last()) else {
            return 0.0;
        };
        if l < first.0 || l > last.0 {
            return 0.0;
        }
        let i = pairs.partition_point(|p| p.0 <= l).clamp(1, pairs.len().max(2) - 1);
        if pairs.len() == 1 {
            return first.1;
        }
        let (a, b) = (pairs[i - 1], pairs[i]);
        if b.0 <= a.0 {
            return a.1;
        }
        a.1 + (b.1 - a.1) * (l - a.0) / (b.0 - a.0)
    }
}

/// What a named pbrt-v4 spectrum becomes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Named {
    /// An RGB value (metal eta or k, an illuminant's colour of luminance 1).
    Rgb(Vec3),
    /// A glass's index of refraction (at the sodium d line).
    Ior(f32),
}

/// eta and k of a metal by its symbol (Cu, Au, Ag, Al): glint's core presets, the measured
/// data pbrt-v4 ships integrated against the sRGB primaries.
pub fn conductor(symbol: &str) -> Option<(Vec3, Vec3)> {
    glint_core::bsdf::conductor_preset(symbol)
}

/// The named spectra glint knows. Metals ("metal-Cu-eta", "metal-Cu-k", ...) come from the
/// core's conductor presets ([`conductor`]) for the metals it has (Cu, Au, Ag, Al).
pub fn named(name: &str) -> Option<Named> {
    if let Some(rest) = name.strip_prefix("metal-") {
        let (symbol, part) = rest.rsplit_once('-')?;
        // Only the element symbols pbrt-v4 uses: the core's long names are not pbrt's.
        if !matches!(symbol, "Cu" | "Au" | "Ag" | "Al") {
            return None;
        }
        let (eta, k) = conductor(symbol)?;
        return match part {
            "eta" => Some(Named::Rgb(eta)),
            "k" => Some(Named::Rgb(k)),
            _ => None,
        };
    }
    let rgb = |r: f32, g: f32, b: f32| Some(Named::Rgb(Vec3::new(r, g, b)));
    match name {
        "glass-BK7" => Some(Named::Ior(1.5168)),
        "glass-BAF10" => Some(Named::Ior(1.6700)),
        "glass-FK51A" => Some(Named::Ior(1.4866)),
        "glass-LASF9" => Some(Named::Ior(1.8503)),
        "glass-F5" | "glass-SF5" => Some(Named::Ior(1.6727)),
        "glass-F10" | "glass-SF10" => Some(Named::Ior(1.7283)),
        "glass-F11" | "glass-SF11" => Some(Named::Ior(1.7847)),
        // The sRGB colour space's own white: (1, 1, 1).
        "stdillum-D65" => rgb(1.0, 1.0, 1.0),
        "stdillum-A" => Some(Named::Rgb(blackbody_rgb(2856.0))),
        "stdillum-D50" => Some(Named::Rgb(blackbody_rgb(5003.0))),
        "illum-acesD60" => Some(Named::Rgb(blackbody_rgb(6000.0))),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blackbody_colours() {
        let d65ish = blackbody_rgb(6504.0);
        assert!((d65ish - Vec3::ONE).abs().max_element() < 0.12, "{d65ish}");
        let warm = blackbody_rgb(2700.0);
        assert!(warm.x > warm.y && warm.y > warm.z, "{warm}");
        let lum = 0.2126 * warm.x + 0.7152 * warm.y + 0.0722 * warm.z;
        assert!((lum - 1.0).abs() < 0.03, "{lum}");
    }

    #[test]
    fn constant_reflectance_is_white() {
        let w = reflectance_rgb(|_| 0.5);
        assert!((w - Vec3::splat(0.5)).abs().max_element() < 1e-4, "{w}");
        let p = [(400.0, 1.0), (500.0, 3.0)];
        let f = piecewise(&p);
        assert_eq!(f(450.0), 2.0);
        assert_eq!(f(399.0), 0.0);
    }
}
