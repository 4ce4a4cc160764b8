//! Image files written for the loaders' tests, and what the tests measure on what loads.

use glint_core::sky::Sky;
use glint_core::Vec3;
use std::path::Path;

/// The sRGB curve, written out here so that the loaders' decoding is checked against an
/// independent copy.
pub fn srgb_to_linear(v: u8) -> f32 {
    let x = f32::from(v) / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// A W x H Radiance HDR file, `base` everywhere but for one texel (column, row from the top).
pub fn write_hdr(path: &Path, w: usize, h: usize, base: f32, bright: Option<(usize, usize, f32)>) {
    let mut px = vec![image::Rgb([base; 3]); w * h];
    if let Some((c, r, v)) = bright {
        px[r * w + c] = image::Rgb([v; 3]);
    }
    let mut bytes = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut bytes)
        .encode(&px, w, h)
        .unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// The direction, among many spread over the sphere, in which the sky is brightest.
pub fn brightest_direction(sky: &Sky) -> Vec3 {
    let n = 200_000;
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut best = (0.0f32, Vec3::ZERO);
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = golden * i as f32;
        let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        let l = sky.radiance(d).max_element();
        if l > best.0 {
            best = (l, d);
        }
    }
    best.1
}
