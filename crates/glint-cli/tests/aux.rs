//! `glint render --aux`: the auxiliary images hold what they say. A camera looks straight
//! at a diffuse wall (the plane z = 0) that fills the view: its albedo image is the wall's
//! colour, its normals are unit vectors facing the camera, and its depth is the analytic
//! distance from the eye to the plane along each pixel's ray.

use glint_io::image_out::read_image;
use std::path::Path;
use std::process::Command;

const EYE_Z: f32 = 5.0;
const FOV: f32 = 40.0;
const ALBEDO: [f32; 3] = [0.2, 0.4, 0.6];
const SCENE: &str = r#"
[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]
fov = 40

[render]
width = 48
height = 32
spp = 1
integrator = "path"

[materials.wall]
type = "diffuse"
albedo = [0.2, 0.4, 0.6]

[[shapes]]
type = "quad"
corner = [-20, -20, 0]
u = [40, 0, 0]
v = [0, 40, 0]
material = "wall"

[[lights]]
type = "point"
position = [0, 0, 4]
intensity = 10
"#;

/// [`SCENE`] with its wall turned into a mirror (tint 0.5), which reflects every ray
/// straight back, past the camera, onto a diffuse wall behind it (z = 10, facing -z): the
/// albedo and normal the denoiser needs are that wall's, seen in the mirror. Without the
/// wall the mirror shows the sky, which counts as white.
fn mirror_scene(wall_behind: bool) -> String {
    let behind = r#"
[materials.mirror]
type = "mirror"
tint = [0.5, 0.5, 0.5]

[[shapes]]
type = "quad"
corner = [-50, -50, 10]
u = [0, 100, 0]
v = [100, 0, 0]
material = "wall"
"#;
    let mirror = SCENE.replacen("material = \"wall\"", "material = \"mirror\"", 1);
    if wall_behind {
        mirror + behind
    } else {
        mirror.replace(
            "[materials.wall]",
            "[materials.mirror]\ntype = \"mirror\"\ntint = 0.5\n\n[materials.wall]",
        )
    }
}

/// Renders the wall scene with --aux into `dir`; returns the (albedo, normal, depth) images.
fn render_aux(dir: &Path) -> [(u32, u32, Vec<[f32; 3]>); 3] {
    render_aux_of(dir, SCENE)
}

/// Renders scene source `scene` with --aux into `dir`; returns the (albedo, normal, depth) images.
fn render_aux_of(dir: &Path, scene: &str) -> [(u32, u32, Vec<[f32; 3]>); 3] {
    std::fs::write(dir.join("wall.toml"), scene).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(["render", "wall.toml", "-o", "out.pfm", "--aux", "--quiet"])
        .current_dir(dir)
        .output()
        .expect("glint runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    ["albedo", "normal", "depth"].map(|name| read_image(&dir.join(format!("out.{name}.pfm"))).unwrap())
}

/// The distance from the eye to the plane z = 0 along the ray through the centre of
/// pixel (x, y): the ray's direction is (sx, sy, -1) in camera space, scaled by EYE_Z.
fn plane_distance(x: u32, y: u32, w: u32, h: u32) -> f32 {
    let half_h = (FOV.to_radians() * 0.5).tan();
    let half_w = half_h * w as f32 / h as f32;
    let sx = (2.0 * (x as f32 + 0.5) / w as f32 - 1.0) * half_w;
    let sy = (1.0 - 2.0 * (y as f32 + 0.5) / h as f32) * half_h;
    EYE_Z * (sx * sx + sy * sy + 1.0).sqrt()
}

#[test]
fn aux_images_hold_albedo_normals_and_depth() {
    let dir = tempfile::tempdir().unwrap();
    let [(w, h, albedo), (_, _, normal), (_, _, depth)] = render_aux(dir.path());
    assert_eq!((w, h), (48, 32));
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            for c in 0..3 {
                assert!(
                    (albedo[i][c] - ALBEDO[c]).abs() < 1e-6,
                    "albedo at {x},{y}: {:?}",
                    albedo[i]
                );
            }
            let n = normal[i];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "normal at {x},{y} is not unit: {n:?}");
            assert!(n[2] > 0.999, "normal at {x},{y} does not face the camera (+z): {n:?}");
            let want = plane_distance(x, y, w, h);
            assert!(
                (depth[i][0] - want).abs() < 1e-4 * want,
                "depth at {x},{y}: {} but the plane is {want} away",
                depth[i][0]
            );
        }
    }
}

#[test]
fn aux_albedo_and_normal_are_the_first_non_specular_surface_seen_in_a_mirror() {
    let dir = tempfile::tempdir().unwrap();
    let [(w, h, albedo), (_, _, normal), (_, _, depth)] = render_aux_of(dir.path(), &mirror_scene(true));
    for i in 0..(w * h) as usize {
        // The wall's albedo times the mirror's tint, as OIDN asks for specular surfaces.
        for (c, want) in [0.1, 0.2, 0.3].into_iter().enumerate() {
            assert!((albedo[i][c] - want).abs() < 1e-6, "albedo at {i}: {:?}", albedo[i]);
        }
        assert!(
            normal[i][2] < -0.999,
            "normal at {i} is not the wall's (-z): {:?}",
            normal[i]
        );
        // The distance stays the first hit's: the mirror, 5 (centre) to 6 (corners) away;
        // the wall is 15 or more.
        assert!((5.0..6.0).contains(&depth[i][0]), "depth at {i}: {}", depth[i][0]);
    }
}

#[test]
fn the_sky_seen_in_a_mirror_counts_as_white_in_the_aux_albedo() {
    let dir = tempfile::tempdir().unwrap();
    let [(w, h, albedo), ..] = render_aux_of(dir.path(), &mirror_scene(false));
    assert_eq!(albedo.len(), (w * h) as usize);
    for (i, a) in albedo.iter().enumerate() {
        assert!(a.iter().all(|&c| (c - 0.5).abs() < 1e-6), "albedo at {i}: {a:?}");
    }
}
