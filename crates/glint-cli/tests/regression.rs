//! Regression images: small renders of the example scenes compared with stored references
//! by an error metric, never by exact bytes.
//!
//! Metric: values are first mapped by v / (1 + v), so a bright light's noisy edge pixels do not
//! swamp the rest. Tolerance: RMSE of the mapped values below a per-scene bound and the mean of
//! each mapped channel within a per-scene fraction. Renders are deterministic for a seed, so
//! with unchanged code the error is exactly 0; the tolerances are set from the error another
//! seed gives (pure Monte Carlo noise), with margin.
//!
//! Whitted images (showcase, cornell, instancing): RMSE below 0.035 and means within 1 %.
//! Measured when the tolerance was set: another seed gives RMSE 0.021-0.023 and mean
//! differences under 0.1 %; a real change (max_depth 2, which loses the glass) gives RMSE
//! 0.055-0.069 and mean differences of 6-9 %.
//!
//! Path-traced images (the scenes say `integrator = "path"`): `materials.toml` (conductors,
//! rough and smooth glass, plastic, metal-rough under a sun and sky) and `envmap-mesh.toml`
//! (triangle meshes lit only by an importance-sampled environment map), 32 spp, Sobol. Measured
//! when the tolerances were set, against the seed-1 references:
//!
//! | scene (size) | seeds 2-4: RMSE; worst channel mean | `--sampler independent` | `--max-depth 3` | `--max-depth 2` | tolerance: RMSE; mean |
//! |---|---|---|---|---|---|
//! | materials (160x80) | 0.035-0.040; 0.19 % | 0.048; 0.08 % | 0.048; 4.9 % | 0.070; 9.8 % | 0.055; 0.75 % |
//! | envmap-mesh (160x120) | 0.031; 0.13 % | 0.040; 0.54 % | 0.012; 3.3 % | 0.034; 7.9 % | 0.045; 0.75 % |
//!
//! The RMSE bound is about 1.4 times another seed's noise; the mean bound is four times the
//! seeds' largest mean difference and above the independent sampler's (noisier) one, and it
//! is what catches a lost bounce (`--max-depth` with the same seed shares its first random
//! numbers, so its RMSE can even fall below another seed's).
//!
//! To accept an intended change, run with GLINT_BLESS=1 and look at the new images. To
//! measure the noise a tolerance must allow, render with another seed:
//! `GLINT_REGRESSION_SEED=2 cargo test -p glint-cli --test regression -- --nocapture` prints
//! every scene's error against its reference (seed 1).

use glint_io::image_out::read_image;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Largest RMSE of the mapped values, and largest relative difference of a mapped channel's mean.
#[derive(Clone, Copy)]
struct Tolerance {
    rmse: f64,
    mean: f64,
}

const WHITTED: Tolerance = Tolerance {
    rmse: 0.035,
    mean: 0.01,
};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn map(v: f64) -> f64 {
    let v = v.max(0.0);
    v / (1.0 + v)
}

fn check(scene: &str, size: (u32, u32), spp: u32, tol: Tolerance) {
    let seed = std::env::var("GLINT_REGRESSION_SEED").unwrap_or_else(|_| "1".into());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.pfm");
    let scene_path = repo().join("scenes").join(scene);
    // The render at this size and spp, with `seed`, to `to`.
    let render = |seed: &str, to: &Path| {
        Command::new(env!("CARGO_BIN_EXE_glint"))
            .args(["render", scene_path.to_str().unwrap(), "--quiet", "--seed", seed])
            .args(["--width", &size.0.to_string(), "--height", &size.1.to_string()])
            .args(["--spp", &spp.to_string(), "-o"])
            .arg(to)
            .status()
    };
    assert!(render(&seed, &out).unwrap().success());
    let reference = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(scene.replace(".toml", ".pfm"));
    if std::env::var_os("GLINT_BLESS").is_some() {
        std::fs::copy(&out, &reference).unwrap();
        let png = reference.with_extension("png");
        let _ = render("1", &png);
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
    let rel = [0, 1, 2].map(|c| (mean_got[c] - mean_want[c]).abs() / mean_want[c].max(1e-6));
    eprintln!(
        "{scene} (seed {seed}): RMSE {rmse:.5} (tolerance {}), mean differences {:.3} % {:.3} % {:.3} % ({} %)",
        tol.rmse,
        100.0 * rel[0],
        100.0 * rel[1],
        100.0 * rel[2],
        100.0 * tol.mean
    );
    assert!(
        rmse < tol.rmse,
        "{scene}: RMSE {rmse:.5} against the reference exceeds {}",
        tol.rmse
    );
    for c in 0..3 {
        assert!(
            rel[c] < tol.mean,
            "{scene}: channel {c} mean {} vs reference {}",
            mean_got[c],
            mean_want[c]
        );
    }
}

#[test]
fn showcase_matches_reference() {
    check("showcase.toml", (96, 54), 16, WHITTED);
}

#[test]
fn cornell_matches_reference() {
    check("cornell.toml", (64, 64), 16, WHITTED);
}

#[test]
fn instancing_matches_reference() {
    check("instancing.toml", (80, 45), 4, WHITTED);
}

/// Path-traced, measured as in the module docs.
const MATERIALS: Tolerance = Tolerance {
    rmse: 0.055,
    mean: 0.0075,
};
const ENVMAP_MESH: Tolerance = Tolerance {
    rmse: 0.045,
    mean: 0.0075,
};

#[test]
fn materials_path_traced_matches_reference() {
    check("materials.toml", (160, 80), 32, MATERIALS);
}

#[test]
fn envmap_mesh_path_traced_matches_reference() {
    check("envmap-mesh.toml", (160, 120), 32, ENVMAP_MESH);
}
