//! End-to-end tests of the `glint` program: what a user types and what they get.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The words of a command line whose arguments have no spaces.
fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// `glint render` of scenes/`name` with the words of `rest`.
fn glint_render(name: &str, rest: &str, dir: &Path) -> Output {
    let path = scene(name);
    let mut args = vec!["render", path.as_str()];
    args.extend(words(rest));
    glint(&args, dir)
}

fn glint(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("glint runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scene(name: &str) -> String {
    repo().join("scenes").join(name).display().to_string()
}

fn trace(direction: &str, json: bool) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "trace",
        "--origin",
        "0,0,0",
        "--direction",
        direction,
        "--sphere",
        "3,0,0,1",
    ];
    if json {
        args.push("--json");
    }
    let o = glint(&args, dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
}

/// README.md's example, word for word: the numbers a student computes by hand.
#[test]
fn trace_worked_example_in_words() {
    assert_eq!(
        trace("1,0,0", false),
        "\
The ray     P(t) = O + tD  with  O = (0, 0, 0)  and  D = (1, 0, 0)
The sphere  |P - C| = r    with  C = (3, 0, 0)  and  r = 1

Substituting the ray into the sphere gives a quadratic in t:  a t^2 + b t + c = 0,  with m = O - C = (-3, 0, 0)
  a = D.D           = 1
  b = 2 D.m         = -6
  c = m.m - r^2     = 8
  discriminant b^2 - 4ac = 4

Verdict: the discriminant is not negative, so the line meets the sphere.
  roots t = (-b -+ sqrt(discriminant)) / 2a:  t1 = 2  and  t2 = 4

Nearest hit:  t = 2  (the smallest root with t >= 0)
  hit point   P = O + tD          = (2, 0, 0)
  normal      N = (P - C) / r     = (-1, 0, 0)
  reflected   R = D - 2(D.N)N     = (-1, 0, 0)
"
    );
}

/// The miss: b^2 - 4ac of the printed a = 5, b = -6, c = 8 is exactly -124; the robust
/// form that decides rounds to -124.00001 in f32, and a note says so.
#[test]
fn trace_miss_in_words_shows_the_textbook_discriminant() {
    let s = trace("1,2,0", false);
    let want = "  a = D.D           = 5
  b = 2 D.m         = -6
  c = m.m - r^2     = 8
  discriminant b^2 - 4ac = -124
  (note: the verdict and the roots use its robust form 4a(r^2 - |l|^2), l = m - (D.m / a) D,
   which avoids cancellation for small or distant spheres; in single precision it is -124.00001)

Verdict: the discriminant is negative, so the quadratic has no real roots:
the ray misses the sphere.
";
    assert!(s.ends_with(want), "{s}");
    assert!(
        !trace("1,0,0", false).contains("note"),
        "no note where both forms agree"
    );
}

/// JSON numbers are the shortest decimals that read back as the same f32.
#[test]
fn trace_worked_example_json() {
    assert_eq!(
        trace("1,0,0", true),
        r#"{"a":1,"b":-6,"c":8,"center":[3,0,0],"direction":[1,0,0],"discriminant":4,"hit":true,"normal":[-1,0,0],"origin":[0,0,0],"point":[2,0,0],"radius":1,"reflected":[-1,0,0],"robust_discriminant":4,"roots":[2,4],"t":2}"#
            .to_string()
            + "\n"
    );
    assert_eq!(
        trace("1,2,0", true),
        r#"{"a":5,"b":-6,"c":8,"center":[3,0,0],"direction":[1,2,0],"discriminant":-124,"hit":false,"normal":null,"origin":[0,0,0],"point":null,"radius":1,"reflected":null,"robust_discriminant":-124.00001,"roots":[],"t":null}"#
            .to_string()
            + "\n"
    );
    // An f32 that is not a short decimal in f64 (0.1) prints as its own shortest form.
    let v = trace("0.1,0,0", true);
    assert!(
        v.contains(r#""direction":[0.1,0,0]"#) && v.contains(r#""a":0.010000001,"#),
        "{v}"
    );
}

#[test]
fn trace_bad_arguments_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let o = glint(
        &words("trace --origin 0,0 --direction 1,0,0 --sphere 3,0,0,1"),
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("expected 3 comma-separated numbers"),
        "{}",
        stderr(&o)
    );
    let o = glint(
        &words("trace --origin 0,0,0 --direction 0,0,0 --sphere 3,0,0,1"),
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--direction must not be zero"), "{}", stderr(&o));
    let o = glint(&["trace"], dir.path());
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--pixel"));
}

#[test]
fn trace_pixel_follows_bounces_and_shadow_rays() {
    let dir = tempfile::tempdir().unwrap();
    // The showcase's centre column passes through its spheres; a mirror or glass hit spawns more segments.
    let o = glint(
        &["trace", "--pixel", "32,20", "--width", "64", "--height", "36", "--json"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let segs = v["segments"].as_array().unwrap();
    assert!(!segs.is_empty());
    assert_eq!(segs[0]["kind"], "primary");
    assert_eq!(v["color"].as_array().unwrap().len(), 3);
    // Every segment either hit something or saw the sky.
    for s in segs {
        assert!(s["hit"].is_object() || s["sky"].is_array(), "{s}");
    }
    let o = glint(
        &["trace", "--pixel", "32,20", "--width", "64", "--height", "36"],
        dir.path(),
    );
    assert!(stdout(&o).contains("primary ray, depth 1"), "{}", stdout(&o));
    let o = glint(
        &["trace", "--pixel", "64,0", "--width", "64", "--height", "36"],
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("outside the 64x36 image"), "{}", stderr(&o));
}

#[test]
fn trace_pixel_reports_blocked_shadow_ray() {
    let dir = tempfile::tempdir().unwrap();
    // Find a floor pixel in the acne scene's shadow: scan the bottom half for a blocked shadow ray.
    let mut found = false;
    for y in (30..60).step_by(3) {
        for x in (0..80).step_by(4) {
            let px = format!("{x},{y}");
            let o = glint(
                &[
                    "trace",
                    &scene("acne.toml"),
                    "--pixel",
                    &px,
                    "--width",
                    "80",
                    "--height",
                    "60",
                    "--json",
                ],
                dir.path(),
            );
            assert!(o.status.success(), "{}", stderr(&o));
            let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
            let seg = &v["segments"][0];
            if seg["shadow_rays"]
                .as_array()
                .is_some_and(|a| a.iter().any(|s| s["blocked"] == true))
            {
                let s = seg["shadow_rays"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|s| s["blocked"] == true)
                    .unwrap();
                assert!(s["blocked_by"].is_string());
                assert_eq!(s["contribution"], serde_json::json!([0, 0, 0]));
                found = true;
                break;
            }
        }
        if found {
            break;
        }
    }
    assert!(found, "no pixel of the acne scene's floor is in the sphere's shadow");
}

fn read_pfm(path: &Path) -> Vec<u8> {
    std::fs::read(path).expect("image written")
}

#[test]
fn render_is_identical_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "render", "--width", "48", "--height", "27", "--spp", "3", "--seed", "5", "--quiet",
    ];
    let mut a = base.to_vec();
    a.extend(["--threads", "1", "-o", "one.pfm"]);
    let mut b = base.to_vec();
    b.extend(["--threads", "2", "-o", "two.pfm"]);
    assert!(glint(&a, dir.path()).status.success());
    assert!(glint(&b, dir.path()).status.success());
    let (x, y) = (
        read_pfm(&dir.path().join("one.pfm")),
        read_pfm(&dir.path().join("two.pfm")),
    );
    assert_eq!(x.len(), "PF\n48 27\n-1.0\n".len() + 48 * 27 * 12);
    assert!(x == y, "thread count changed the image");
}

#[test]
fn render_showcase_by_default_writes_png() {
    let dir = tempfile::tempdir().unwrap();
    let o = glint(&["render", "--width", "40", "--height", "24", "--spp", "1"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(dir.path().join("showcase.png")).expect("showcase.png written");
    assert_eq!(&png[1..4], b"PNG");
    assert!(stderr(&o).contains("wrote showcase.png"), "{}", stderr(&o));
    // No temporary files are left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn bad_output_leaves_existing_file_alone() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("keep.jpg"), b"precious").unwrap();
    let o = glint(
        &["render", "--width", "8", "--height", "8", "-o", "keep.jpg"],
        dir.path(),
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains(".jpg"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.path().join("keep.jpg")).unwrap(), b"precious");
}

#[test]
fn bad_scene_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "[camera]\neye = [0, 1, 5]\nlook_at = [0, 0, 0]\n\n[materials.white]\ntype = \"diffuse\"\n\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradiu = 1\nmaterial = \"white\"\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("bad.png"), b"old image").unwrap();
    let o = glint(&["render", "bad.toml", "-o", "bad.png"], dir.path());
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bad.toml:11:"), "{e}");
    assert!(e.contains("radiu"), "{e}");
    assert_eq!(std::fs::read(dir.path().join("bad.png")).unwrap(), b"old image");
    let o = glint(&["render", "missing.toml"], dir.path());
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing.toml"), "{}", stderr(&o));
}

#[test]
fn every_command_has_help() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        vec!["--help"],
        vec!["render", "--help"],
        vec!["trace", "--help"],
        vec!["bench", "--help"],
        vec!["bench", "primary", "--help"],
    ] {
        let o = glint(&args, dir.path());
        assert!(o.status.success(), "{args:?}");
        assert!(stdout(&o).contains("Usage"), "{args:?}");
    }
    let o = glint(&["render", "--help"], dir.path());
    for flag in [
        "--spp",
        "--width",
        "--height",
        "--threads",
        "--seed",
        "--ray-epsilon",
        "--tonemap",
        "--integrator",
        "--output",
    ] {
        assert!(stdout(&o).contains(flag), "render --help lacks {flag}");
    }
}

#[test]
fn bench_primary_reports_json() {
    let dir = tempfile::tempdir().unwrap();
    let o = glint(
        &words("bench primary --spheres 50 --width 32 --height 18 --runs 1 --json"),
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["objects"], 50);
    assert!(v["primary_rays_per_second"].as_f64().unwrap() > 0.0);
}

#[test]
fn bvh_and_naive_loop_render_the_same_image() {
    let dir = tempfile::tempdir().unwrap();
    for (accel, out) in [("bvh", "bvh.pfm"), ("none", "none.pfm")] {
        let o = glint(
            &[
                "render",
                &scene("cornell.toml"),
                "--width",
                "40",
                "--height",
                "40",
                "--spp",
                "2",
                "--quiet",
                "--accel",
                accel,
                "-o",
                out,
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(read_pfm(&dir.path().join("bvh.pfm")) == read_pfm(&dir.path().join("none.pfm")));
    let o = glint(&["render", "--accel", "kd-tree"], dir.path());
    assert!(!o.status.success());
    assert!(stderr(&o).contains("expected one of none, bvh"), "{}", stderr(&o));
}

#[test]
fn info_reports_counts_bounds_and_memory() {
    let dir = tempfile::tempdir().unwrap();
    let o = glint(&["info", &scene("cornell.toml"), "--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in ["objects", "triangles", "lights", "bounds", "bytes"] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    assert_eq!(v["lights"], 1);
    assert!(
        v["objects"].as_u64().unwrap() >= 8,
        "five walls, two balls and the light's emitter"
    );
    assert!(v["bytes"].as_u64().unwrap() > 0);
    let o = glint(&["info"], dir.path());
    assert!(stdout(&o).contains("objects"), "{}", stdout(&o));
}

#[test]
fn skipped_triangles_are_reported_not_silent() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("mesh.toml"),
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n\n[materials.m]\ntype = \"diffuse\"\n\n\
         [meshes.m]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]\ntriangles = [[0, 1, 2], [0, 1, 3]]\n\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"m\"\nmaterial = \"m\"\n",
    )
    .unwrap();
    let o = glint(&["info", "mesh.toml", "--json"], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: "), "{}", stderr(&o));
    assert!(stderr(&o).contains("degenerate"), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["triangles"], 1);
    assert_eq!(v["warnings"].as_array().unwrap().len(), 1);
}

/// Mean absolute difference of two PFM images of the same size.
fn pfm_diff(a: &Path, b: &Path) -> f64 {
    let (wa, ha, pa) = glint_io::image_out::read_image(a).unwrap();
    let (wb, hb, pb) = glint_io::image_out::read_image(b).unwrap();
    assert_eq!((wa, ha), (wb, hb));
    let sum: f64 = pa
        .iter()
        .zip(&pb)
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs() as f64))
        .sum();
    sum / (3 * pa.len()) as f64
}

#[test]
fn convert_writes_a_glint_scene_that_renders_the_same() {
    let dir = tempfile::tempdir().unwrap();
    for (input, name) in [(scene("instancing.toml"), "inst"), (scene("showcase.toml"), "show")] {
        let out = format!("{name}.toml");
        let o = glint(&["convert", &input, &out], dir.path());
        assert!(o.status.success(), "{}", stderr(&o));
        let args = ["--spp", "2", "--width", "48", "--quiet", "--integrator", "path"];
        let a = glint(&[&["render", &out, "-o", "a.pfm"][..], &args].concat(), dir.path());
        assert!(a.status.success(), "{}", stderr(&a));
        let b = glint(&[&["render", &input, "-o", "b.pfm"][..], &args].concat(), dir.path());
        assert!(b.status.success(), "{}", stderr(&b));
        let d = pfm_diff(&dir.path().join("a.pfm"), &dir.path().join("b.pfm"));
        assert!(
            d < 1e-5,
            "{name}: converted scene renders differently (mean |diff| {d})"
        );
    }
    // Meshes went to a data folder.
    assert!(dir.path().join("inst_data").read_dir().unwrap().count() >= 1);
    let o = glint(&["convert", &scene("showcase.toml"), "out.png"], dir.path());
    assert!(
        !o.status.success() && stderr(&o).contains("glint writes .toml (glint scene)"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn path_tracer_render_with_time_limit_aux_and_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let o = glint_render(
        "cornell.toml",
        "--integrator path --width 32 --spp 64 --aux --checkpoint ck.bin -o c.pfm",
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["c.pfm", "c.albedo.pfm", "c.normal.pfm", "c.depth.pfm", "ck.bin"] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    // Resuming the finished checkpoint with more samples continues it; other settings are refused.
    let o = glint_render(
        "cornell.toml",
        "--integrator path --width 32 --spp 80 --resume ck.bin -o d.pfm",
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = glint_render(
        "cornell.toml",
        "--integrator path --width 32 --seed 9 --resume ck.bin -o e.pfm",
        dir.path(),
    );
    assert!(
        !o.status.success() && stderr(&o).contains("different render"),
        "{}",
        stderr(&o)
    );
    let o = glint(
        &["render", &scene("cornell.toml"), "--time-limit", "0", "-o", "f.pfm"],
        dir.path(),
    );
    assert!(
        !o.status.success() && stderr(&o).contains("--time-limit"),
        "{}",
        stderr(&o)
    );
}

/// A Mitsuba scene with two sensors: the default one and 'top'.
fn two_sensor_scene(dir: &Path) -> String {
    let xml = r#"<scene version="3.0.0"><integrator type="direct"/>
    <sensor type="perspective"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="8"/></film></sensor>
    <sensor type="perspective" id="top"><float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 5, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
        <film type="hdrfilm"><integer name="width" value="12"/><integer name="height" value="12"/></film></sensor>
    <shape type="sphere"><bsdf type="diffuse"/></shape>
    <emitter type="constant"/></scene>"#;
    let p = dir.join("two.xml");
    std::fs::write(&p, xml).unwrap();
    p.display().to_string()
}

#[test]
fn camera_flag_picks_one_of_the_files_cameras() {
    let dir = tempfile::tempdir().unwrap();
    let scene = two_sensor_scene(dir.path());
    let o = glint(&["info", &scene], dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("cameras     0 'sensor 0': eye (0, 0, 5)"), "{s}");
    assert!(s.contains("16x8 (used)") && s.contains("1 'top': eye (0, 5, 0)"), "{s}");
    let o = glint(&["info", &scene, "--camera", "top", "--json"], dir.path());
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["image"], serde_json::json!([12, 12]));
    assert_eq!(v["cameras"][1]["name"], "top");
    assert_eq!(v["cameras"][1]["selected"], true);
    // Render and trace through the chosen camera: its film size and its view.
    for which in ["top", "1"] {
        let o = glint(
            &["render", &scene, "--camera", which, "-o", "top.png", "-q"],
            dir.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let png = std::fs::read(dir.path().join("top.png")).unwrap();
        assert_eq!(&png[16..24], &[0, 0, 0, 12, 0, 0, 0, 12], "a 12x12 PNG");
    }
    let o = glint(
        &["trace", &scene, "--camera", "top", "--pixel", "6,6", "--json"],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["segments"][0]["origin"], serde_json::json!([0, 5, 0]));
    // Unknown: an error that lists the cameras, from every command.
    for cmd in ["render", "trace", "info"] {
        let mut args = vec![cmd, scene.as_str(), "--camera", "side"];
        if cmd == "trace" {
            args.extend(["--pixel", "0,0"]);
        }
        let o = glint(&args, dir.path());
        assert!(!o.status.success(), "{cmd}");
        assert!(
            stderr(&o).contains("no camera 'side' in the scene; give a name or an index: 0 'sensor 0', 1 'top'"),
            "{cmd}: {}",
            stderr(&o)
        );
    }
}
