//! `glint render --time` and `--frames`: one image per frame, frame n exactly `--time n/fps`,
//! sequences that skip finished frames and resume interrupted ones; `glint info`'s range.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn glint(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("glint runs")
}

fn scene() -> String {
    let p: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/animated.toml");
    p.display().to_string()
}

const SMALL: [&str; 6] = ["--width", "24", "--height", "16", "--threads", "2"];

fn render(dir: &Path, extra: &[&str]) -> Output {
    let s = scene();
    let mut args = vec!["render", s.as_str()];
    args.extend(SMALL);
    if !extra.contains(&"--spp") {
        args.extend(["--spp", "2"]);
    }
    args.extend(extra);
    let out = glint(&args, dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn frames_are_the_scene_at_n_over_fps_and_sequences_resume() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    render(d, &["--frames", "0-2", "--fps", "2", "-o", "f_##.pfm", "--quiet"]);
    render(d, &["--time", "0.5", "-o", "t.pfm", "--quiet"]);
    assert!(
        read(d, "f_01.pfm") == read(d, "t.pfm"),
        "frame 1 at 2 fps is --time 0.5"
    );
    assert!(read(d, "f_00.pfm") != read(d, "f_02.pfm"), "the scene moves");
    assert!(!d.join("f_01.pfm.ckpt").exists(), "finished frames leave no checkpoint");

    // Run again: every frame is there and skipped.
    let out = render(d, &["--frames", "0-2", "--fps", "2", "-o", "f_##.pfm"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("exists, skipped").count(), 3, "{err}");

    // Frame 1 interrupted after 2 samples per pixel (1 would be the pixel centres): its
    // checkpoint is resumed to 4 spp and gives the image of an uninterrupted render.
    std::fs::remove_file(d.join("f_01.pfm")).unwrap();
    render(d, &["--time", "0.5", "--spp", "4", "-o", "t4.pfm", "--quiet"]);
    render(
        d,
        &[
            "--time",
            "0.5",
            "--checkpoint",
            "f_01.pfm.ckpt",
            "-o",
            "part.pfm",
            "--quiet",
        ],
    );
    let out = render(d, &["--frames", "0-2", "--fps", "2", "--spp", "4", "-o", "f_##.pfm"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("exists, skipped").count(), 2, "{err}");
    assert!(
        read(d, "f_01.pfm") == read(d, "t4.pfm"),
        "the resumed frame is the whole render"
    );
    assert!(!d.join("f_01.pfm.ckpt").exists());
}

#[test]
fn the_file_frame_rate_and_bad_sequences() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The file's 24 fps: frame 12 is at 0.5 s.
    render(d, &["--frames", "12", "-o", "one.pfm", "--quiet"]);
    render(d, &["--time", "0.5", "-o", "t.pfm", "--quiet"]);
    assert!(
        read(d, "one.pfm") == read(d, "t.pfm"),
        "frame 12 at the file's 24 fps is 0.5 s"
    );

    let s = scene();
    let out = glint(&["render", &s, "--frames", "0-3", "-o", "still.png"], d);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs a run of # in the file name"));
    let out = glint(&["render", &s, "--frames", "3-1"], d);
    assert!(String::from_utf8_lossy(&out.stderr).contains("A <= B"));
    let out = glint(&["render", &s, "--fps", "3"], d);
    assert!(!out.status.success(), "--fps without --frames");

    let out = glint(&["info", &s], d);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("animation   0 s to 2 s at 24 fps: frames 0 to 48, 4 animated"),
        "{text}"
    );
}

#[test]
fn motion_blurred_frames_open_the_shutter_at_n_over_fps() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    render(
        d,
        &[
            "--frames",
            "1-1",
            "--fps",
            "2",
            "--shutter",
            "0,0.1",
            "-o",
            "f_#.pfm",
            "--quiet",
        ],
    );
    render(d, &["--time", "0.5", "--shutter", "0,0.1", "-o", "t.pfm", "--quiet"]);
    render(d, &["--time", "0.5", "-o", "still.pfm", "--quiet"]);
    render(
        d,
        &["--time", "0.4", "--shutter", "0.1,0.1", "-o", "zero.pfm", "--quiet"],
    );
    assert!(read(d, "f_1.pfm") == read(d, "t.pfm"), "frame 1 at 2 fps opens at 0.5");
    assert!(read(d, "t.pfm") != read(d, "still.pfm"), "the shutter blurs");
    assert!(
        read(d, "zero.pfm") == read(d, "still.pfm"),
        "a closed shutter is the instant"
    );
    // Checkpoints know the shutter: a blurred render does not resume an instant's samples.
    render(
        d,
        &[
            "--time",
            "0.5",
            "--spp",
            "2",
            "--checkpoint",
            "c.ckpt",
            "-o",
            "c.pfm",
            "--quiet",
        ],
    );
    let s = scene();
    let out = glint(
        &[
            "render",
            s.as_str(),
            "--width",
            "24",
            "--height",
            "16",
            "--time",
            "0.5",
            "--shutter",
            "0,0.1",
            "--spp",
            "4",
            "--resume",
            "c.ckpt",
            "-o",
            "r.pfm",
            "--quiet",
        ],
        d,
    );
    assert!(
        !out.status.success(),
        "a checkpoint of the instant resumed under a shutter"
    );
    // Bad shutters name the option.
    let out = glint(&["render", s.as_str(), "--shutter", "1,0", "-o", "x.pfm"], d);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("--shutter") && err.contains("after it closes"),
        "{err}"
    );
}
