//! Motion blur through glint TOML: what moves during the shutter is blurred exactly as the
//! average over its instants, a shutter of zero length is the instant itself, rotation keeps
//! the energy, and renders stay deterministic.
//!
//! Tolerances: the scenes are an emissive shape (radiance 1) on a black sky, rendered by
//! the Whitted integrator, so a pixel's value is the fraction of its samples (over the pixel
//! and over time) that see the shape. A fraction of N samples has a standard deviation of at
//! most 0.5 / sqrt(N) (Bernoulli): with N = 1024 per pixel for each of the two images
//! compared, the RMS difference of two unbiased estimates of the same image is at most
//! 0.022 for independent samples. The Sobol sampler stratifies them: measured, the moving
//! ball's blur is 0.0019 RMS from the average of its 32 instants. The tests allow 0.01, five
//! times that. A ray time ignored (the still image at the shutter's opening: 0.118) or
//! drawn over half the shutter (0.065) differs by far more (checked, at 0.08 and 0.04).

use glint_core::film::Film;
use glint_core::render::{render, RenderSettings};
use glint_core::scene::Accel;
use glint_core::shape::Shape;
use glint_io::scene_file::{parse_scene, SceneFile};

mod common;

const MOVING_BALL: &str = r#"
[camera]
eye = [0, 0, 10]
look_at = [0, 0, 0]
fov = 30

[render]
width = 32
height = 16
integrator = "whitted"

[materials.glow]
type = "emissive"
radiance = 1

[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 0.6
material = "glow"
[shapes.animate]
times = [0, 1]
translate = [[-2, 0, 0], [2, 0, 0]]
"#;

const SPINNING_BAR: &str = r#"
[camera]
eye = [0, 0, 10]
look_at = [0, 0, 0]
fov = 30

[render]
width = 24
height = 24
integrator = "whitted"

[materials.glow]
type = "emissive"
radiance = 1

[[shapes]]
type = "quad"
corner = [-1.5, -0.25, 0]
u = [3, 0, 0]
v = [0, 0.5, 0]
material = "glow"
[shapes.animate]
times = [0, 1]
rotate = [{ axis = [0, 0, 1], angle = 0 }, { axis = [0, 0, 1], angle = 170 }]
"#;

fn load(src: &str) -> SceneFile {
    parse_scene(src, "motion.toml").expect("valid scene")
}

fn render_at(sf: &SceneFile, time: f32, shutter: Option<(f32, f32)>, spp: u32, threads: usize) -> Film {
    let mut sf = sf.for_render(time, shutter).expect("the scene at that time");
    sf.scene.build_accel(Accel::Bvh);
    let settings = RenderSettings {
        spp,
        threads,
        ..sf.render
    };
    render(&sf.scene, &sf.camera, &settings, &|_| {}).expect("render").0
}

fn rms(a: &Film, b: &Film) -> f64 {
    let sum: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as f64 - q[c] as f64).powi(2)))
        .sum();
    (sum / (a.pixels.len() * 3) as f64).sqrt()
}

fn mean(f: &Film) -> f64 {
    f.pixels.iter().map(|p| p[0] as f64).sum::<f64>() / f.pixels.len() as f64
}

/// The mean of static renders at `n` evenly spaced instants (midpoints) of [open, close].
fn average_of_instants(sf: &SceneFile, open: f32, close: f32, n: u32, spp: u32) -> Film {
    let mut sum: Option<Film> = None;
    for i in 0..n {
        let t = open + (close - open) * (i as f32 + 0.5) / n as f32;
        let f = render_at(sf, t, None, spp, 0);
        sum = Some(match sum {
            None => f,
            Some(mut s) => {
                for (a, b) in s.pixels.iter_mut().zip(&f.pixels) {
                    for c in 0..3 {
                        a[c] += b[c];
                    }
                }
                s
            }
        });
    }
    let mut s = sum.expect("n > 0");
    for p in &mut s.pixels {
        for c in p.iter_mut() {
            *c /= n as f32;
        }
    }
    s
}

#[test]
fn a_moving_ball_is_the_average_of_its_instants() {
    let sf = load(MOVING_BALL);
    let blurred = render_at(&sf, 0.0, Some((0.25, 0.75)), 1024, 0);
    let average = average_of_instants(&sf, 0.25, 0.75, 32, 32);
    let d = rms(&blurred, &average);
    assert!(d < 0.01, "blurred vs average of 32 instants: RMS {d}");
    // The checks can fail: the still image at the opening, and a shutter half as long, are
    // far from it.
    let still = render_at(&sf, 0.25, None, 64, 0);
    assert!(rms(&blurred, &still) > 0.08, "the blur is not the still image");
    let half = render_at(&sf, 0.0, Some((0.25, 0.5)), 1024, 0);
    assert!(rms(&blurred, &half) > 0.04, "half the shutter is another streak");
    // Energy: the ball is in the frame all the time, so the mean is its still mean.
    let (mb, ms) = (mean(&blurred), mean(&still));
    assert!((mb - ms).abs() < 0.01 * ms.max(1e-3) + 0.002, "mean {mb} vs still {ms}");
}

#[test]
fn a_shutter_of_zero_length_is_the_instant_exactly() {
    let sf = load(MOVING_BALL);
    let instant = render_at(&sf, 0.5, None, 16, 0);
    assert_eq!(render_at(&sf, 0.0, Some((0.5, 0.5)), 16, 0), instant);
    assert_eq!(render_at(&sf, 0.3, Some((0.2, 0.2)), 16, 0), instant);
    // With an open shutter the scene holds a moving shape; at an instant it does not.
    let moving = sf.for_render(0.0, Some((0.0, 0.5))).unwrap();
    assert!(matches!(moving.scene.objects[0].shape, Shape::Moving(_)));
    assert!(moving.scene.motion.is_some());
    assert!(sf.for_render(0.0, Some((0.5, 0.5))).unwrap().scene.motion.is_none());
}

#[test]
fn a_spinning_bar_keeps_its_energy() {
    let sf = load(SPINNING_BAR);
    let still = render_at(&sf, 0.0, None, 256, 0);
    let blurred = render_at(&sf, 0.0, Some((0.0, 1.0)), 1024, 0);
    let (mb, ms) = (mean(&blurred), mean(&still));
    // The bar (3 x 0.5 at the centre) stays in the frame while it turns about the view axis:
    // every instant has the same mean.
    assert!((mb - ms).abs() < 0.02 * ms, "mean {mb} vs still {ms}");
    // Spread into a fan: the pixel at the centre is nearly always covered (its far corner,
    // 0.31 from the axis, not quite: the bar is 0.25 wide either side), the image's corners,
    // beyond the bar's reach of 1.52, never; the still bar's ends are lit, the blurred
    // bar's ends dimmer.
    let centre = blurred.get(12, 12)[0];
    assert!(centre > 0.95, "centre {centre}");
    assert_eq!(blurred.get(0, 0)[0], 0.0);
    assert!(
        still.get(6, 12)[0] > 0.9 && blurred.get(6, 12)[0] < 0.5,
        "{:?}",
        blurred.get(6, 12)
    );
    let average = average_of_instants(&sf, 0.0, 1.0, 32, 32);
    let d = rms(&blurred, &average);
    assert!(d < 0.01, "blurred vs average of 32 instants: RMS {d}");
}

#[test]
fn motion_blur_is_deterministic_whatever_the_thread_count() {
    let sf = load(MOVING_BALL);
    let a = render_at(&sf, 0.0, Some((0.0, 1.0)), 8, 1);
    let b = render_at(&sf, 0.0, Some((0.0, 1.0)), 8, 2);
    assert_eq!(a, b);
}

#[test]
fn a_still_scene_with_a_shutter_is_the_still_scene() {
    let still = MOVING_BALL.replace(
        "[shapes.animate]\ntimes = [0, 1]\ntranslate = [[-2, 0, 0], [2, 0, 0]]\n",
        "",
    );
    let sf = load(&still);
    assert!(sf.animation.is_none());
    assert_eq!(
        render_at(&sf, 0.0, Some((0.0, 1.0)), 8, 0),
        render_at(&sf, 0.0, None, 8, 0)
    );
}

#[test]
fn the_file_gives_the_shutter() {
    let src = MOVING_BALL.replace("fov = 30\n", "fov = 30\nshutter = [0.25, 0.75]\n");
    let sf = load(&src);
    assert_eq!(sf.animation.as_ref().unwrap().shutter, Some((0.25, 0.75)));
    let from_file = render_at(&sf, 0.0, None, 8, 0);
    assert_eq!(from_file, render_at(&load(MOVING_BALL), 0.0, Some((0.25, 0.75)), 8, 0));
    // An explicit instant overrides it.
    assert_eq!(
        render_at(&sf, 0.0, Some((0.5, 0.5)), 8, 0),
        render_at(&load(MOVING_BALL), 0.5, None, 8, 0)
    );
}

#[test]
fn bad_shutters_are_errors_naming_the_field() {
    for (shutter, wanted) in [
        ("[1, 0]", "after it closes"),
        ("[0]", "camera.shutter"),
        ("[0, \"a\"]", "camera.shutter[1]"),
        ("0.5", "camera.shutter"),
    ] {
        let src = MOVING_BALL.replace("fov = 30\n", &format!("fov = 30\nshutter = {shutter}\n"));
        let e = parse_scene(&src, "motion.toml").unwrap_err().to_string();
        assert!(e.contains(wanted) && e.contains("motion.toml:6:"), "{shutter}: {e}");
    }
}

/// A floor lit only by two moving lamps: an emitting quad turning about the vertical (a mesh
/// emitter under a transform) and an emitting sphere flying across.
const MOVING_LAMPS: &str = r#"
[camera]
eye = [0, 6, 0.01]
look_at = [0, 0, 0]
fov = 60

[render]
width = 16
height = 16
integrator = "path"

[materials.white]
type = "diffuse"
albedo = 0.8

[[shapes]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "white"

[[shapes]]
type = "quad"
corner = [-0.2, 1, -1]
u = [0, 0, 2]
v = [0.4, 0, 0]
material = "white"
emission = 4
emission_two_sided = true
[shapes.animate]
times = [0, 1]
rotate = [{ axis = [0, 1, 0], angle = 0 }, { axis = [0, 1, 0], angle = 120 }]
translate = [[1, 0, 0], [1, 0.5, 0]]

[[shapes]]
type = "sphere"
center = [0, 0.8, 0]
radius = 0.2
material = "white"
emission = 6
[shapes.animate]
times = [0, 1]
translate = [[-2, 0, -1], [0, 0, 1]]
"#;

/// `f` averaged over 4x4 pixel blocks (the noise of single pixels averages out).
fn blocks(f: &Film) -> Vec<f64> {
    let mut out = vec![0.0; 16];
    for y in 0..16 {
        for x in 0..16 {
            out[(y / 4) * 4 + x / 4] += f.get(x as u32, y as u32).x as f64 / 16.0;
        }
    }
    out
}

#[test]
fn moving_lamps_light_as_the_average_of_their_instants() {
    let sf = load(MOVING_LAMPS);
    let blurred = render_at(&sf, 0.0, Some((0.0, 1.0)), 4096, 0);
    let average = average_of_instants(&sf, 0.0, 1.0, 32, 256);
    let (a, b) = (blocks(&blurred), blocks(&average));
    let mean = b.iter().sum::<f64>() / 16.0;
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    // Each block is a mean of 65536 path samples on either side: measured 3.1 % of the mean
    // apart at worst (0.0142 at 512 spp and 16 instants, so noise); a lamp left where it was
    // at the opening (a light not carried with its object) is 42 % off, the still image 180 %.
    assert!(
        worst < 0.06 * mean,
        "worst block {worst} against the mean {mean}: {a:?} {b:?}"
    );
    let still = blocks(&render_at(&sf, 0.0, None, 128, 0));
    let off = still.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(off > 0.3 * mean, "the still image is another light: {off}");
}

/// A skinned glTF figure under motion blur: its meshes deform (vertices on lines between
/// the keys), and at every key time a ray sees exactly what the still scene of that instant
/// shows (the keys' vertices are the still meshes' own).
#[test]
fn a_walking_skin_deforms_and_is_exact_at_its_keys() {
    let Some(path) = common::shared("scenes/gltf-CesiumMan/glTF-Binary/CesiumMan.glb") else {
        return;
    };
    let sf = glint_io::formats::load(&path).expect("CesiumMan loads");
    let (open, close) = (0.5, 0.75);
    let mut blurred = sf.for_render(0.0, Some((open, close))).expect("blurred");
    blurred.scene.build_accel(Accel::Bvh);
    let deforming = blurred
        .scene
        .objects
        .iter()
        .filter(|o| matches!(&o.shape, Shape::Moving(m) if m.rigid_transforms().is_none()))
        .count();
    assert!(deforming > 0, "the skinned mesh deforms");
    let motion = blurred.scene.motion.clone().expect("moving");
    let (lo, hi) = blurred.scene.bounds().expect("bounded");
    let centre = (lo + hi) * 0.5;
    for &t in motion.key_times() {
        let mut still = sf.for_render(t, None).expect("still");
        still.scene.build_accel(Accel::Bvh);
        let mut hits = 0;
        for i in 0..400 {
            // Rays from the camera's side through a grid over the figure's bounds.
            let (u, v) = ((i % 20) as f32 / 19.0, (i / 20) as f32 / 19.0);
            let target = glam::Vec3::new(lo.x + u * (hi.x - lo.x), lo.y + v * (hi.y - lo.y), centre.z);
            let origin = centre + glam::Vec3::new(0.0, 0.0, 10.0 * (hi - lo).max_element());
            let ray = glint_core::ray::Ray::at_time(origin, target - origin, t);
            let a = blurred
                .scene
                .intersect(&ray, 0.0, f32::INFINITY)
                .map(|h| (h.object, h.surface.prim));
            let b = still
                .scene
                .intersect(&ray, 0.0, f32::INFINITY)
                .map(|h| (h.object, h.surface.prim));
            let ta = blurred.scene.intersect(&ray, 0.0, f32::INFINITY).map(|h| h.surface.t);
            let tb = still.scene.intersect(&ray, 0.0, f32::INFINITY).map(|h| h.surface.t);
            assert_eq!(a, b, "time {t}, ray {i}");
            if let (Some(x), Some(y)) = (ta, tb) {
                assert!((x - y).abs() <= 1e-4 * y, "time {t}, ray {i}: t {x} against {y}");
                hits += 1;
            }
        }
        assert!(hits > 40, "time {t}: {hits} rays hit the figure");
    }
}
