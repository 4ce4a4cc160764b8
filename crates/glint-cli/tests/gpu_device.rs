//! `glint render --device gpu`, `glint info --devices` and `glint bench gpu` end to end. The
//! refusals need no adapter (they come before the device is opened); the renders do, and
//! are skipped (saying so) where wgpu finds none.

#[path = "../../glint-io/tests/common/skip.rs"]
mod skip;

use std::path::Path;
use std::process::{Command, Output};

fn glint(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("glint runs")
}

fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
        .display()
        .to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn the_gpu_refuses_what_it_does_not_implement_by_name() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    // The wavefront's stages are the path tracer's: the showcase's Whitted integrator runs in
    // the megakernel only.
    let o = glint(
        &[
            "render",
            &scene("showcase.toml"),
            "--device",
            "gpu",
            "--gpu-kernel",
            "wavefront",
        ],
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("whitted integrator in the wavefront kernel"),
        "{}",
        stderr(&o)
    );
    // Motion blur is the CPU's: a shutter over a moving scene is refused by name.
    let o = glint(
        &[
            "render",
            &scene("animated.toml"),
            "--device",
            "gpu",
            "--integrator",
            "path",
            "--shutter",
            "0,0.1",
        ],
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("motion blur"), "{}", stderr(&o));
}

#[test]
fn renders_the_cornell_box_on_the_gpu_or_says_how_to_get_an_adapter() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let o = glint(
        &[
            "render",
            &scene("cornell.toml"),
            "--device",
            "gpu",
            "--integrator",
            "path",
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "2",
            "-o",
            "c.png",
        ],
        dir.path(),
    );
    if !o.status.success() && stderr(&o).contains("mesa-vulkan-drivers") {
        skip::skip("no GPU adapter: glint render --device gpu said how to get one");
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("c.png").is_file());
    assert!(stderr(&o).contains("GPU:"), "{}", stderr(&o));
    // The scenes the GPU once refused (rough plastic, glTF materials, an environment map)
    // render on it, with either sampler.
    for (name, sampler) in [("materials.toml", "sobol"), ("envmap-mesh.toml", "independent")] {
        let o = glint(
            &[
                "render",
                &scene(name),
                "--device",
                "gpu",
                "--filter",
                "box",
                "--sampler",
                sampler,
                "--width",
                "32",
                "--height",
                "16",
                "--spp",
                "2",
                "-o",
                "m.png",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{name}: {}", stderr(&o));
    }
    let o = glint(&["info", "--devices", "--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert!(!v["adapters"].as_array().expect("a list").is_empty());
}

#[test]
fn the_wavefront_kernel_renders_and_bench_times_both_kernels() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    // --gpu-kernel without --device gpu is a mistake, said before any adapter is looked for.
    let o = glint(
        &[
            "render",
            &scene("cornell.toml"),
            "--gpu-kernel",
            "wavefront",
            "-o",
            "x.png",
        ],
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--device gpu"), "{}", stderr(&o));
    let o = glint(
        &[
            "render",
            &scene("cornell.toml"),
            "--device",
            "gpu",
            "--gpu-kernel",
            "wavefront",
            "--integrator",
            "path",
            "--filter",
            "box",
            "--width",
            "24",
            "--height",
            "24",
            "--spp",
            "2",
            "-o",
            "w.exr",
        ],
        dir.path(),
    );
    if !o.status.success() && stderr(&o).contains("mesa-vulkan-drivers") {
        skip::skip("no GPU adapter: glint render --device gpu --gpu-kernel wavefront said how to get one");
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wavefront"), "{}", stderr(&o));
    // The megakernel's EXR is the same file: the two kernels give the same floats.
    let o = glint(
        &[
            "render",
            &scene("cornell.toml"),
            "--device",
            "gpu",
            "--gpu-kernel",
            "megakernel",
            "--integrator",
            "path",
            "--filter",
            "box",
            "--width",
            "24",
            "--height",
            "24",
            "--spp",
            "2",
            "-o",
            "m.exr",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |name: &str| std::fs::read(dir.path().join(name)).expect("the EXR");
    assert!(read("w.exr") == read("m.exr"), "the two kernels' EXRs differ");
    // bench gpu with both kernels: one JSON object with a rate for each.
    let o = glint(
        &[
            "bench",
            "gpu",
            &scene("cornell.toml"),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "1",
            "--gpu-kernel",
            "both",
            "--json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let kernels = v["gpu_kernels"].as_array().expect("a list of kernels");
    let names: Vec<&str> = kernels.iter().filter_map(|k| k["kernel"].as_str()).collect();
    assert_eq!(names, ["megakernel", "wavefront"]);
    assert!(kernels
        .iter()
        .all(|k| k["samples_per_second"].as_f64().is_some_and(|r| r > 0.0)));
    assert!(v["wavefront_over_megakernel"].as_f64().is_some());
}

/// The floats of an image `glint render` wrote in `dir`.
fn floats(dir: &Path, name: &str) -> Vec<f32> {
    let (_, _, px) = glint_io::image_out::read_image(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    px.into_iter().flatten().collect()
}

fn mean_abs_difference(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs() as f64).sum::<f64>() / a.len() as f64
}

#[test]
fn aux_images_and_denoising_of_a_gpu_render_are_the_cpus() {
    // The kernel follows the CPU's first non-specular surface (its albedo through mirrors
    // and glass, its shading normal, the first hit's distance) from the CPU's random
    // numbers: with the same seed, the same auxiliary images up to rounding; and the same
    // denoised image, where OIDN is installed (./test.sh installs it).
    let dir = tempfile::tempdir().expect("a temporary folder");
    let d = dir.path();
    let args = |device: &str, out: &str| {
        [
            "render",
            &scene("cornell.toml"),
            "--integrator",
            "path",
            "--width",
            "40",
            "--height",
            "32",
            "--spp",
            "3",
            "--seed",
            "5",
            "--aux",
            "--quiet",
            "--device",
            device,
            "-o",
            out,
        ]
        .map(String::from)
        .to_vec()
    };
    let run = |a: Vec<String>| glint(&a.iter().map(String::as_str).collect::<Vec<_>>(), d);
    let o = run(args("gpu", "g.pfm"));
    if !o.status.success() && stderr(&o).contains("mesa-vulkan-drivers") {
        skip::skip("no GPU adapter: glint render --device gpu said how to get one");
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(args("cpu", "c.pfm"));
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["albedo", "normal", "depth"] {
        let (g, c) = (floats(d, &format!("g.{name}.pfm")), floats(d, &format!("c.{name}.pfm")));
        let diff = mean_abs_difference(&g, &c);
        let size = c.iter().map(|v| v.abs() as f64).sum::<f64>() / c.len() as f64;
        eprintln!("{name}: GPU vs CPU mean |difference| {diff:.2e} (mean |value| {size:.3})");
        assert!(size > 0.05, "{name}: an empty image");
        assert!(
            diff <= 1e-4 * size.max(1.0),
            "{name}: the GPU's is {diff} off the CPU's"
        );
    }
    // The GPU's aux images are not the image itself (a mix-up of the outputs would pass).
    let diff = mean_abs_difference(&floats(d, "g.albedo.pfm"), &floats(d, "g.pfm"));
    assert!(diff > 0.01, "albedo and image within {diff}");
    let denoise = |device: &str, out: &str| {
        let mut a = args(device, out);
        a.retain(|s| s != "--aux");
        a.push("--denoise".into());
        run(a)
    };
    let o = denoise("gpu", "gd.pfm");
    if !o.status.success() && stderr(&o).contains("Open Image Denoise") {
        skip::skip("OIDN is not installed: the GPU's denoised image is not checked");
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    let o = denoise("cpu", "cd.pfm");
    assert!(o.status.success(), "{}", stderr(&o));
    let (g, c) = (floats(d, "gd.pfm"), floats(d, "cd.pfm"));
    let diff = mean_abs_difference(&g, &c);
    let noisy = mean_abs_difference(&floats(d, "g.pfm"), &c);
    eprintln!("denoised: GPU vs CPU mean |difference| {diff:.2e}; noisy GPU vs denoised CPU {noisy:.2e}");
    assert!(diff <= 1e-3 && diff < 0.1 * noisy, "denoised: {diff} (noisy {noisy})");
}

#[test]
fn a_gpu_render_resumes_from_its_checkpoint_bit_for_bit_and_renders_frames() {
    // 2 passes with a checkpoint, then resumed to 5: the same EXR, byte for byte, as 5 passes
    // at once (the sums go back to the GPU as the f32 they were). The CPU refuses the GPU's
    // checkpoint (another device's sums), saying so.
    let dir = tempfile::tempdir().expect("a temporary folder");
    let d = dir.path();
    let run = |spp: &str, extra: &[&str], out: &str| {
        let mut a = vec![
            "render",
            "--integrator",
            "path",
            "--width",
            "40",
            "--height",
            "24",
            "--seed",
            "3",
            "--quiet",
            "--spp",
            spp,
            "-o",
            out,
        ];
        let s = scene("cornell.toml");
        a.insert(1, &s);
        a.extend_from_slice(extra);
        glint(&a, d)
    };
    let o = run("2", &["--device", "gpu", "--checkpoint", "c.ckpt"], "two.exr");
    if !o.status.success() && stderr(&o).contains("mesa-vulkan-drivers") {
        skip::skip("no GPU adapter: glint render --device gpu said how to get one");
        return;
    }
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("c.ckpt").is_file());
    let o = run("5", &["--device", "gpu", "--resume", "c.ckpt"], "resumed.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run("5", &["--device", "gpu"], "straight.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |n: &str| std::fs::read(d.join(n)).expect("written");
    assert_eq!(
        read("resumed.exr"),
        read("straight.exr"),
        "a resumed GPU render differs"
    );
    assert_ne!(read("two.exr"), read("straight.exr"));
    let o = run("5", &["--resume", "c.ckpt"], "cpu.exr");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("device differ"), "{}", stderr(&o));
    // With adaptive sampling: pixels stopped before the checkpoint stay stopped.
    let adaptive = ["--device", "gpu", "--noise-threshold", "0.05", "--min-spp", "4"];
    let o = run("16", &[&adaptive[..], &["--checkpoint", "a.ckpt"]].concat(), "a16.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(
        "48",
        &[&adaptive[..], &["--resume", "a.ckpt"]].concat(),
        "a-resumed.exr",
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run("48", &adaptive, "a-straight.exr");
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        read("a-resumed.exr"),
        read("a-straight.exr"),
        "a resumed adaptive GPU render differs"
    );
    // Frames of an animation, each on the GPU (a frame's checkpoint is how an interrupted
    // sequence resumes): all written.
    let o = glint(
        &[
            "render",
            &scene("animated.toml"),
            "--device",
            "gpu",
            "--frames",
            "0-2",
            "--spp",
            "1",
            "--width",
            "24",
            "--height",
            "16",
            "--quiet",
            "-o",
            "f_##.png",
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["f_00.png", "f_01.png", "f_02.png"] {
        assert!(d.join(f).is_file(), "{f}");
    }
}
