//! The denoiser on synthetic images, with the real OIDN library (skipped without it): a
//! noisy picture of a known image comes out much closer to it, finite and the same size.

mod common;

use glint_denoise::{denoise, rel_mse, Inputs};

const W: u32 = 96;
const H: u32 = 64;

/// The clean image: two flat-coloured regions split by a vertical edge, each with a gentle
/// gradient (what a lit diffuse wall beside another looks like).
fn clean() -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let mut color = Vec::new();
    let mut albedo = Vec::new();
    for y in 0..H {
        for x in 0..W {
            let a = if x < W / 2 { [0.7, 0.2, 0.2] } else { [0.2, 0.6, 0.3] };
            let light = 0.5 + 1.5 * y as f32 / H as f32;
            color.push(a.map(|c| c * light));
            albedo.push(a);
        }
    }
    (color, albedo)
}

/// `img` with Monte Carlo-like noise: each pixel the mean of 4 samples that are either 0 or
/// 4 times the value (a deterministic generator), so the noise has the mean of the image.
fn noisy(img: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    img.iter()
        .map(|p| {
            let hits = (0..4).filter(|_| next() < 0.25).count() as f32;
            p.map(|c| c * hits)
        })
        .collect()
}

#[test]
fn denoising_brings_a_noisy_image_much_closer_to_the_clean_one() {
    if !common::oidn_loads() {
        return;
    }
    let (truth, albedo) = clean();
    let noise = noisy(&truth);
    let normal = vec![[0.0, 0.0, 1.0]; truth.len()];
    let guided = Inputs {
        width: W,
        height: H,
        color: &noise,
        albedo: Some(&albedo),
        normal: Some(&normal),
    };
    let before = rel_mse(&noise, &truth);
    for inputs in [
        guided,
        Inputs {
            albedo: None,
            normal: None,
            ..guided
        },
    ] {
        let out = denoise(&inputs).expect("OIDN denoises");
        assert_eq!(out.len(), truth.len());
        assert!(
            out.iter().flatten().all(|v| v.is_finite()),
            "NaN or infinity in the output"
        );
        let after = rel_mse(&out, &truth);
        assert!(after < before / 10.0, "relMSE {before} before, {after} after");
    }
}

#[test]
fn a_clean_image_stays_close_to_itself() {
    if !common::oidn_loads() {
        return;
    }
    let (truth, albedo) = clean();
    let inputs = Inputs {
        width: W,
        height: H,
        color: &truth,
        albedo: Some(&albedo),
        normal: None,
    };
    let out = denoise(&inputs).expect("OIDN denoises");
    let err = rel_mse(&out, &truth);
    assert!(err < 1e-3, "relMSE {err}: the denoiser changed a noise-free image");
}

/// The same input gives the same floats on every run (OIDN on one thread: with two, its
/// output varied in the last bits from run to run).
#[test]
fn denoising_is_deterministic() {
    if !common::oidn_loads() {
        return;
    }
    let (truth, albedo) = clean();
    let noisy: Vec<[f32; 3]> = truth
        .iter()
        .enumerate()
        .map(|(i, p)| p.map(|v| v * (0.5 + ((i * 7919) % 101) as f32 / 100.0)))
        .collect();
    let inputs = Inputs {
        width: W,
        height: H,
        color: &noisy,
        albedo: Some(&albedo),
        normal: None,
    };
    let first = denoise(&inputs).expect("OIDN denoises");
    for _ in 0..4 {
        assert_eq!(denoise(&inputs).expect("OIDN denoises"), first);
    }
}
