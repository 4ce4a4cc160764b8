//! glint's denoiser: Intel Open Image Denoise (OIDN), the standard production denoiser for
//! path-traced images, run on a finished (or partial) render with its albedo and normal
//! images as guides.
//!
//! OIDN is not linked: its CPU library (`libOpenImageDenoise.so.1`, OIDN 1.x) is found and
//! loaded at run time, the first time a denoise is asked for, so glint builds and runs
//! without it and only `--denoise` needs it. Where it is looked for (see [`find`]):
//!
//! 1. `GLINT_OIDN_LIB`, the path of the library file or of the folder that holds it (such
//!    as the `oidn/lib.linux.x64` folder of the PyPI package `oidn`);
//! 2. else the system loader's names, `libOpenImageDenoise.so.1` then `libOpenImageDenoise.so`.
//!
//! The core renderer knows nothing of this crate: the command line and Python call
//! [`denoise_render`] on what a render returns (Python's `glint.denoise` calls [`denoise`]
//! on arrays).

mod ffi;
pub mod find;
mod render;

pub use render::{denoise_render, guided};

use std::fmt;

/// The images one denoise takes: `width` x `height` linear RGB pixels, row by row from the
/// top, as glint's films hold them.
#[derive(Clone, Copy, Debug)]
pub struct Inputs<'a> {
    pub width: u32,
    pub height: u32,
    /// The noisy image (HDR radiance: any value >= 0).
    pub color: &'a [[f32; 3]],
    /// The first non-specular surface's albedo, each channel in [0, 1] (glint's `--aux`
    /// albedo image).
    pub albedo: Option<&'a [[f32; 3]]>,
    /// That surface's shading normal, components in [-1, 1]; OIDN uses it only beside an
    /// albedo.
    pub normal: Option<&'a [[f32; 3]]>,
}

/// Why an image could not be denoised.
#[derive(Clone, Debug, PartialEq)]
pub enum DenoiseError {
    /// No usable OIDN library: what was tried, and how to get one.
    Missing(String),
    /// OIDN refused or failed: its own message.
    Oidn(String),
    /// The images given do not fit together (sizes, non-finite values).
    BadInput(String),
}

impl fmt::Display for DenoiseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DenoiseError::Missing(m) => f.write_str(m),
            DenoiseError::Oidn(m) => write!(f, "Open Image Denoise failed: {m}"),
            DenoiseError::BadInput(m) => write!(f, "cannot denoise: {m}"),
        }
    }
}

impl std::error::Error for DenoiseError {}

/// Checks that OIDN can be loaded, without denoising anything: front ends call it before a
/// long render, so that a missing library is reported before the time is spent.
pub fn available() -> Result<(), DenoiseError> {
    ffi::library().map(|_| ())
}

/// Denoises `inputs.color` with OIDN's ray-tracing filter ("RT", HDR), guided by the albedo
/// and normal images when given. Returns the denoised image, the same size. OIDN runs on
/// one thread, so that the result is the same bit for bit on every run.
pub fn denoise(inputs: &Inputs) -> Result<Vec<[f32; 3]>, DenoiseError> {
    check(inputs)?;
    let api = ffi::library()?;
    let (color, albedo, normal) = (
        clamped(inputs.color, 0.0, f32::MAX),
        inputs.albedo.map(|a| clamped(a, 0.0, 1.0)),
        inputs.normal.map(|n| clamped(n, -1.0, 1.0)),
    );
    let ranged = Inputs {
        color: &color,
        albedo: albedo.as_deref(),
        normal: normal.as_deref(),
        ..*inputs
    };
    let out = api.run_rt_filter(&ranged)?;
    if let Some(i) = out.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        return Err(DenoiseError::Oidn(format!(
            "the denoised image has a NaN or infinite value at pixel {}",
            pixel_name(i, inputs.width)
        )));
    }
    Ok(out)
}

/// The images must have one pixel per image pixel, finite values, and a normal only beside
/// an albedo (OIDN's RT filter takes the normal only with the albedo).
fn check(inputs: &Inputs) -> Result<(), DenoiseError> {
    let (w, h) = (inputs.width, inputs.height);
    if w == 0 || h == 0 {
        return Err(DenoiseError::BadInput(format!(
            "the image is {w}x{h}: both sides must be at least 1"
        )));
    }
    let n = w as usize * h as usize;
    let named = [
        ("color", Some(inputs.color)),
        ("albedo", inputs.albedo),
        ("normal", inputs.normal),
    ];
    for (name, img) in named {
        let Some(img) = img else { continue };
        if img.len() != n {
            return Err(DenoiseError::BadInput(format!(
                "the {name} image has {} pixels, but {w}x{h} needs {n}",
                img.len()
            )));
        }
        if let Some(i) = img.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(DenoiseError::BadInput(format!(
                "the {name} image has a NaN or infinite value at pixel {}: replace it (numpy.nan_to_num) first",
                pixel_name(i, w)
            )));
        }
    }
    if inputs.normal.is_some() && inputs.albedo.is_none() {
        return Err(DenoiseError::BadInput(
            "a normal image needs the albedo image too (OIDN uses normals only beside an albedo)".into(),
        ));
    }
    Ok(())
}

/// `img` with every value in [lo, hi]: OIDN takes radiance >= 0 (a Mitchell filter's
/// negative lobes can make a pixel slightly negative), albedo in [0, 1] and normals in
/// [-1, 1].
fn clamped(img: &[[f32; 3]], lo: f32, hi: f32) -> Vec<[f32; 3]> {
    img.iter().map(|p| p.map(|v| v.clamp(lo, hi))).collect()
}

/// The relative mean squared error of `image` against `reference`, over all pixels and
/// channels: mean((x - y)^2 / (y^2 + 0.01)), the metric of the peers' comparisons
/// (`../shared/peers/compare.py`). NaN when the sizes differ.
pub fn rel_mse(image: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    if image.len() != reference.len() || image.is_empty() {
        return f64::NAN;
    }
    let sum: f64 = image
        .iter()
        .flatten()
        .zip(reference.iter().flatten())
        .map(|(&x, &y)| {
            let (x, y) = (x as f64, y as f64);
            (x - y) * (x - y) / (y * y + 0.01)
        })
        .sum();
    sum / (3 * image.len()) as f64
}

/// "(x, y)" of pixel index `i` in an image `width` wide.
fn pixel_name(i: usize, width: u32) -> String {
    format!("({}, {})", i % width as usize, i / width as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs<'a>(color: &'a [[f32; 3]], albedo: Option<&'a [[f32; 3]]>, normal: Option<&'a [[f32; 3]]>) -> Inputs<'a> {
        Inputs {
            width: 2,
            height: 2,
            color,
            albedo,
            normal,
        }
    }

    #[test]
    fn sizes_must_match_the_image() {
        let three = [[0.5; 3]; 3];
        let e = check(&inputs(&three, None, None)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cannot denoise: the color image has 3 pixels, but 2x2 needs 4"
        );
        let four = [[0.5; 3]; 4];
        let e = check(&inputs(&four, Some(&three), None)).unwrap_err();
        assert!(e.to_string().contains("the albedo image has 3 pixels"), "{e}");
        assert!(check(&inputs(&four, Some(&four), Some(&four))).is_ok());
    }

    #[test]
    fn non_finite_inputs_are_named_with_their_pixel() {
        let mut c = [[0.5; 3]; 4];
        c[3][1] = f32::NAN;
        let e = check(&inputs(&c, None, None)).unwrap_err();
        assert!(
            e.to_string()
                .contains("color image has a NaN or infinite value at pixel (1, 1)"),
            "{e}"
        );
    }

    #[test]
    fn a_normal_needs_an_albedo() {
        let c = [[0.5; 3]; 4];
        let e = check(&inputs(&c, None, Some(&c))).unwrap_err();
        assert!(e.to_string().contains("needs the albedo image too"), "{e}");
    }

    #[test]
    fn values_are_clamped_to_what_oidn_takes() {
        assert_eq!(clamped(&[[-0.5, 0.5, 7.0]], 0.0, 1.0), [[0.0, 0.5, 1.0]]);
    }

    #[test]
    fn rel_mse_is_the_peers_metric() {
        // (1.1 - 1)^2 / (1 + 0.01) in one channel of one pixel, zero elsewhere.
        let e = rel_mse(&[[1.1, 0.0, 0.0], [0.0; 3]], &[[1.0, 0.0, 0.0], [0.0; 3]]);
        assert!((e - 0.01 / 1.01 / 6.0).abs() < 1e-9, "{e}");
        assert!(rel_mse(&[[0.0; 3]], &[]).is_nan());
    }

    #[test]
    fn an_empty_image_is_refused() {
        let e = check(&Inputs {
            width: 0,
            height: 3,
            color: &[],
            albedo: None,
            normal: None,
        })
        .unwrap_err();
        assert!(e.to_string().contains("0x3"), "{e}");
    }
}
