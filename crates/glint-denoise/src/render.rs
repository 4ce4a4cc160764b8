//! Denoising a render: the one function the command line and Python share, so that
//! `glint render --denoise` and `glint.render(..., denoise=True)` give the same floats.

use crate::{denoise, DenoiseError, Inputs};
use glint_core::film::{Accumulator, Film};
use glint_core::integrator::Integrator;

/// The render in `acc`, denoised. The path tracer's albedo and normal images (the first
/// non-specular surface's) guide the denoiser; the other integrators make none, so their
/// image is denoised alone.
pub fn denoise_render(acc: &Accumulator, integrator: Integrator) -> Result<Film, DenoiseError> {
    let noisy = acc.film();
    let (albedo, normal, _) = acc.aux_films();
    let guided = guided(integrator);
    let inputs = Inputs {
        width: noisy.width,
        height: noisy.height,
        color: &noisy.pixels,
        albedo: guided.then_some(&albedo.pixels[..]),
        normal: guided.then_some(&normal.pixels[..]),
    };
    let pixels = denoise(&inputs)?;
    Ok(Film { pixels, ..noisy })
}

/// Whether `integrator` makes the albedo and normal images (only the path tracer does).
pub fn guided(integrator: Integrator) -> bool {
    integrator == Integrator::Path
}
