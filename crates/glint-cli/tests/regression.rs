//! Regression images: small renders of the example scenes compared with stored references
//! by an error metric, never by exact bytes.
//!
//! Metric: values are first mapped by v / (1 + v), so a bright light's noisy edge pixels do not
//! swamp the rest. Tolerance: RMSE of the mapped values below 0.035 and the mean of each
//! mapped channel within 1 %. Renders are deterministic for a seed, so with unchanged code the
//! error is exactly 0. Measured when the tolerance was set: another seed (pure Monte Carlo
//! noise at these settings) gives RMSE 0.021-0.023 and mean differences under 0.1 %; a real
//! change (max_depth 2, which loses the glass) gives RMSE 0.055-0.069 and mean differences of
//! 6-9 %. To accept an intended change, run with GLINT_BLESS=1 and look at the new images.

use glint_io::image_out::read_image;
use std::path::{Path, PathBuf};
use std::process::Command;

const RMSE_TOLERANCE: f64 = 0.035;
const MEAN_TOLERANCE: f64 = 0.01;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn map(v: f64) -> f64 {
    let v = v.max(0.0);
    v / (1.0 + v)
}

fn check(scene: &str, size: (u32, u32), spp: u32) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.pfm");
    let scene_path = repo().join("scenes").join(scene);
    let status = Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(["render", scene_path.to_str().unwrap(), "--quiet", "--seed", "1"])
        .args([
            "--width",
            &size.0.to_string(),
            "--height",
            &size.1.to_string(),
            "--spp",
            &spp.to_string(),
        ])
        .arg("-o")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let reference = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(scene.replace(".toml", ".pfm"));
    if std::env::var_os("GLINT_BLESS").is_some() {
        std::fs::copy(&out, &reference).unwrap();
        let png = reference.with_extension("png");
        let _ = Command::new(env!("CARGO_BIN_EXE_glint"))
            .args(["render", scene_path.to_str().unwrap(), "--quiet", "--seed", "1"])
            .args([
                "--width",
                &size.0.to_string(),
                "--height",
                &size.1.to_string(),
                "--spp",
                &spp.to_string(),
            ])
            .arg("-o")
            .arg(&png)
            .status();
        return;
    }
    let (w, h, got) = read_image(&out).unwrap();
    let (rw, rh, want) = read_image(&reference).unwrap_or_else(|e| panic!("{e}; run with GLINT_BLESS=1 to create it"));
    assert_eq!((w, h), (rw, rh), "size changed");
    let n = (w * h) as f64 * 3.0;
    let mut se = 0.0;
    let mut mean_got = [0.0f64; 3];
    let mut mean_want = [0.0f64; 3];
    for (g, r) in got.iter().zip(&want) {
        for c in 0..3 {
            assert!(g[c].is_finite(), "non-finite pixel");
            let (g, r) = (map(g[c] as f64), map(r[c] as f64));
            se += (g - r) * (g - r);
            mean_got[c] += g * 3.0 / n;
            mean_want[c] += r * 3.0 / n;
        }
    }
    let rmse = (se / n).sqrt();
    assert!(
        rmse < RMSE_TOLERANCE,
        "{scene}: RMSE {rmse:.5} against the reference exceeds {RMSE_TOLERANCE}"
    );
    for c in 0..3 {
        let rel = (mean_got[c] - mean_want[c]).abs() / mean_want[c].max(1e-6);
        assert!(
            rel < MEAN_TOLERANCE,
            "{scene}: channel {c} mean {} vs reference {}",
            mean_got[c],
            mean_want[c]
        );
    }
}

#[test]
fn showcase_matches_reference() {
    check("showcase.toml", (96, 54), 16);
}

#[test]
fn cornell_matches_reference() {
    check("cornell.toml", (64, 64), 16);
}

#[test]
fn instancing_matches_reference() {
    check("instancing.toml", (80, 45), 4);
}
