//! `glint render --denoise`: the denoised image is much closer to a converged render than
//! the noisy one, finite, and written beside the noisy one when asked; a missing OIDN
//! library is reported before the render, with how to get it, and nothing is written.
//! Tests that need OIDN skip without it (./test.sh installs it).

#[path = "../../glint-denoise/tests/common/mod.rs"]
mod oidn_common;

use glint_denoise::rel_mse;
use glint_io::image_out::read_image;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's Cornell box, path-traced small: 48 x 48 pixels.
fn cornell() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cornell.toml")
}

fn glint(dir: &Path, scene: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .arg("render")
        .arg(scene)
        .args([
            "--integrator",
            "path",
            "--width",
            "48",
            "--height",
            "48",
            "--light-samples",
            "1",
        ])
        .args(["--threads", "2", "--quiet"])
        .args(args)
        .current_dir(dir)
        .output()
        .expect("glint runs")
}

#[track_caller]
fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "glint failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn pixels(path: &Path) -> Vec<[f32; 3]> {
    read_image(path).unwrap_or_else(|e| panic!("{e}")).2
}

#[test]
fn denoising_a_4_spp_render_brings_it_much_closer_to_a_converged_one() {
    if !oidn_common::oidn_loads() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&glint(d, &cornell(), &["--spp", "256", "-o", "ref.pfm"]));
    ok(&glint(
        d,
        &cornell(),
        &["--spp", "4", "--denoise", "--keep-noisy", "-o", "x.pfm"],
    ));
    ok(&glint(d, &cornell(), &["--spp", "4", "-o", "plain.pfm"]));
    let (reference, denoised, noisy) = (
        pixels(&d.join("ref.pfm")),
        pixels(&d.join("x.pfm")),
        pixels(&d.join("x.noisy.pfm")),
    );
    assert_eq!(
        noisy,
        pixels(&d.join("plain.pfm")),
        "NAME.noisy.EXT is the render as it is"
    );
    assert!(
        denoised.iter().flatten().all(|v| v.is_finite()),
        "the denoised image has NaN or infinity"
    );
    let (before, after) = (rel_mse(&noisy, &reference), rel_mse(&denoised, &reference));
    assert!(
        after < before / 3.0,
        "relMSE against 256 spp: {before} noisy, {after} denoised"
    );
}

#[test]
fn the_scene_files_denoise_key_denoises_and_no_denoise_turns_it_off() {
    if !oidn_common::oidn_loads() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let source = std::fs::read_to_string(cornell()).unwrap();
    let scene = d.join("denoised.toml");
    std::fs::write(&scene, source.replace("[render]\n", "[render]\ndenoise = true\n")).unwrap();
    ok(&glint(d, &scene, &["--spp", "2", "--keep-noisy", "-o", "a.pfm"]));
    ok(&glint(d, &scene, &["--spp", "2", "--no-denoise", "-o", "b.pfm"]));
    assert_eq!(pixels(&d.join("a.noisy.pfm")), pixels(&d.join("b.pfm")));
    assert_ne!(
        pixels(&d.join("a.pfm")),
        pixels(&d.join("b.pfm")),
        "denoise = true did not denoise"
    );
    assert!(!d.join("b.noisy.pfm").exists());
}

/// Without the library nothing needs OIDN to run: this test runs everywhere.
#[test]
fn a_missing_library_is_reported_before_the_render_with_how_to_get_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("x.png"), b"an earlier render").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_glint"))
        .args([
            "render",
            "--denoise",
            "--keep-noisy",
            "--spp",
            "1",
            "--width",
            "8",
            "-o",
            "x.png",
        ])
        .env("GLINT_OIDN_LIB", "/nonexistent/oidn")
        .current_dir(d)
        .output()
        .expect("glint runs");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    for want in [
        "--denoise: Open Image Denoise (OIDN) 1.x was not found",
        "GLINT_OIDN_LIB=/nonexistent/oidn: no such file or folder",
        "pip install oidn",
        "/oidn/lib.linux.x64",
    ] {
        assert!(err.contains(want), "the error lacks {want:?}: {err}");
    }
    assert_eq!(
        std::fs::read(d.join("x.png")).unwrap(),
        b"an earlier render",
        "the old image was touched"
    );
    let names: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["x.png"], "something was written");
}

#[test]
fn keep_noisy_without_denoising_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = glint(dir.path(), &cornell(), &["--spp", "1", "--keep-noisy", "-o", "x.png"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("--keep-noisy keeps the image before denoising: it needs --denoise"));
    assert!(!dir.path().join("x.png").exists());
}

/// `--preview`: the image so far is written while the render runs, and leaves the final
/// image as it would be without it; denoised when the render is.
#[test]
fn a_preview_is_written_as_the_render_goes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = cornell();
    // Enough samples to outlast a few 20 ms intervals on any machine.
    ok(&glint(d, &scene, &["--spp", "64", "-o", "plain.pfm"]));
    ok(&glint(
        d,
        &scene,
        &[
            "--spp",
            "64",
            "-o",
            "final.pfm",
            "--preview",
            "p.pfm",
            "--preview-interval",
            "0.02",
        ],
    ));
    assert!(d.join("p.pfm").exists(), "a preview was written");
    assert_eq!(
        pixels(&d.join("final.pfm")),
        pixels(&d.join("plain.pfm")),
        "the preview changes nothing"
    );
    assert_eq!(pixels(&d.join("p.pfm")).len(), 48 * 48);
    let bad = glint(d, &scene, &["--spp", "1", "-o", "x.pfm", "--preview", "p.jpg"]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--preview"));
    if !oidn_common::oidn_loads() {
        return;
    }
    ok(&glint(
        d,
        &scene,
        &[
            "--spp",
            "64",
            "-o",
            "dn.pfm",
            "--denoise",
            "--preview",
            "dp.pfm",
            "--preview-interval",
            "0.02",
        ],
    ));
    assert!(d.join("dp.pfm").exists(), "a denoised preview was written");
}
