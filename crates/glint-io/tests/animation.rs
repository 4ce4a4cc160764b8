//! Keyframe animation in glint's TOML: the scene at a time, its range and frame rate, and
//! an error for each bad animation.

mod common;

use glam::Vec3;
use glint_core::light::Light;
use glint_core::shape::Shape;
use glint_io::scene_file::{parse_scene, parse_scene_at, SceneFile};

const BASE: &str = r#"
[camera]
eye = [0, 1, 5]
look_at = [0, 0, 0]
animate = { times = [0, 2], eye = [[0, 1, 5], [4, 1, 5]], fov = [40, 60] }

[animation]
fps = 12

[materials.red]
type = "diffuse"

[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "red"
transform = { translate = [0, 1, 0] }
[shapes.animate]
times = [1, 3]
translate = [[0, 0, 0], [10, 0, 0]]
rotate = [{ axis = [0, 0, 1], angle = 0 }, { axis = [0, 0, 1], angle = 90 }]

[[lights]]
type = "point"
position = [0, 5, 0]
intensity = 1
animate = { times = [0, 1], interpolation = "step", position = [[0, 5, 0], [0, 9, 0]], intensity = [1, [2, 3, 4]] }
"#;

/// The centre of the first object, a sphere maybe placed by an instance.
fn sphere_centre(sf: &SceneFile) -> Vec3 {
    match &sf.scene.objects[0].shape {
        Shape::Instance(i) => i.world_from_local().transform_point3(Vec3::ZERO),
        Shape::Sphere(s) => s.center,
        other => panic!("unexpected shape {other:?}"),
    }
}

fn point_light(sf: &SceneFile) -> (Vec3, Vec3) {
    match sf.scene.lights[0].light {
        Light::Point { position, intensity } => (position, intensity),
        ref other => panic!("unexpected light {other:?}"),
    }
}

#[test]
fn the_scene_is_read_at_the_time_asked_for() {
    let sf = parse_scene(BASE, "anim.toml").unwrap();
    let a = sf.animation.as_ref().expect("the file is animated");
    assert_eq!(
        (a.start, a.end, a.fps, a.animated, a.time),
        (0.0, 3.0, Some(12.0), 3, 0.0)
    );
    // Before the shape's first key (1 s): its first key, over the static transform.
    assert!(sphere_centre(&sf).abs_diff_eq(Vec3::new(0.0, 1.0, 0.0), 1e-5));
    assert_eq!(sf.camera.eye, Vec3::new(0.0, 1.0, 5.0));

    let sf = sf.at_time(2.0).unwrap();
    // Halfway between the keys: moved by 5 and turned 45 degrees about Z, applied after the
    // static translate: (0, 1, 0) turned by 45 degrees is (-0.707, 0.707, 0).
    let h = 0.5f32.sqrt();
    assert!(
        sphere_centre(&sf).abs_diff_eq(Vec3::new(5.0 - h, h, 0.0), 1e-5),
        "{}",
        sphere_centre(&sf)
    );
    // The camera at its last key, the light holding its second key.
    assert_eq!(sf.camera.eye, Vec3::new(4.0, 1.0, 5.0));
    assert_eq!(sf.camera.vfov_degrees, 60.0);
    assert_eq!(point_light(&sf), (Vec3::new(0.0, 9.0, 0.0), Vec3::new(2.0, 3.0, 4.0)));

    let sf = parse_scene_at(BASE, "anim.toml", 0.5).unwrap();
    // Step holds the first key until 1 s; the camera is a quarter of the way.
    assert_eq!(point_light(&sf).0, Vec3::new(0.0, 5.0, 0.0));
    assert_eq!(sf.camera.eye, Vec3::new(1.0, 1.0, 5.0));
    assert_eq!(sf.animation.as_ref().map(|a| a.time), Some(0.5));
}

#[test]
fn a_still_scene_has_no_animation_and_is_the_same_at_every_time() {
    let still = BASE.split("animate").next().unwrap().to_string() + "\n";
    let src = format!("{still}[materials.red]\ntype = \"diffuse\"\n");
    let sf = parse_scene(&src, "still.toml").unwrap();
    assert!(sf.animation.is_none());
    assert_eq!(sf.at_time(5.0).unwrap(), sf);
}

/// The error of `BASE` with `from` replaced by `to`.
fn error(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from}");
    let src = BASE.replacen(from, to, 1);
    parse_scene(&src, "anim.toml").expect_err("an error").to_string()
}

#[test]
fn bad_animations_name_the_place_and_the_fix() {
    let e = error("times = [1, 3]", "times = [1, 1]");
    assert!(e.starts_with("anim.toml:20:13:"), "{e}");
    assert!(e.contains("shapes[0].animate.times[1]: key times must increase"), "{e}");

    let e = error("translate = [[0, 0, 0], [10, 0, 0]]", "translate = [[0, 0, 0]]");
    assert!(
        e.contains("shapes[0].animate.translate: 1 key values for 2 key times"),
        "{e}"
    );

    let e = error("[10, 0, 0]]", "[10, 0]]");
    assert!(
        e.contains("shapes[0].animate.translate[1]: expected an array of 3 numbers"),
        "{e}"
    );

    let e = error("\"step\"", "\"stpe\"");
    assert!(
        e.contains("lights[0].animate.interpolation: unknown interpolation \"stpe\": did you mean \"step\"?"),
        "{e}"
    );

    let e = error("intensity = [1, [2, 3, 4]]", "intensty = [1, 2]");
    assert!(
        e.contains("lights[0].animate.intensty: unknown field `intensty`"),
        "{e}"
    );
    assert!(e.contains("did you mean `intensity`?"), "{e}");

    let e = error("fov = [40, 60]", "fov = [40, 200]");
    assert!(
        e.contains("camera.animate.fov[1]: expected a vertical field of view"),
        "{e}"
    );

    let e = error("times = [0, 2], ", "");
    assert!(
        e.contains("camera.animate.times: missing required field `times`"),
        "{e}"
    );

    let e = error("[animation]\nfps = 12", "[animation]\nfps = 0");
    assert!(e.contains("animation.fps: expected frames per second"), "{e}");

    let e = error("times = [1, 3]\ntranslate = [[0, 0, 0], [10, 0, 0]]\nrotate = [{ axis = [0, 0, 1], angle = 0 }, { axis = [0, 0, 1], angle = 90 }]", "times = [1, 3]");
    assert!(e.contains("the animation animates nothing"), "{e}");

    let e = error("angle = 90 }", "angle = 90, axes = 1 }");
    assert!(e.contains("unknown field `axes`"), "{e}");
}

#[test]
fn the_documented_example_loads() {
    let doc = include_str!("../../../docs/scene-format.md");
    let section = &doc[doc.find("## Animation").expect("the section")..];
    let start = section.find("```toml\n").expect("an example") + 8;
    let example = &section[start..start + section[start..].find("```").expect("its end")];
    // The example names a mesh and a material defined elsewhere.
    let src = format!(
        "{example}\n[materials.red]\ntype = \"diffuse\"\n[meshes.gem]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\n"
    );
    let sf = parse_scene(&src, "doc.toml").unwrap();
    let a = sf.animation.as_ref().unwrap();
    assert_eq!((a.start, a.end, a.fps, a.animated), (0.0, 4.0, Some(24.0), 3));
    let later = sf.at_time(1.0).unwrap();
    assert_ne!(later.scene.objects, sf.scene.objects);
}

/// Accessor `i` of a glTF file with one external buffer, as f32s, read straight from the
/// JSON and the .bin (not through glint's reader).
fn accessor_f32(gltf: &serde_json::Value, bin: &[u8], i: usize) -> Vec<f32> {
    let a = &gltf["accessors"][i];
    let view = &gltf["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let start = (view["byteOffset"].as_u64().unwrap_or(0) + a["byteOffset"].as_u64().unwrap_or(0)) as usize;
    let per = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC3" => 3,
        _ => 4,
    };
    let n = per * a["count"].as_u64().unwrap() as usize;
    bin[start..start + 4 * n]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn box_animated_moves_its_inner_box_as_its_accessors_say() {
    let Some(path) = common::shared("scenes/gltf-BoxAnimated/glTF/BoxAnimated.gltf") else {
        return;
    };
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let bin = std::fs::read(path.with_file_name("BoxAnimated0.bin")).unwrap();
    // Channel 1: node 0's translation, sampler 1 (LINEAR), keys in accessors 8 and 9.
    assert_eq!(json["animations"][0]["channels"][1]["target"]["node"], 0);
    let (times, values) = (accessor_f32(&json, &bin, 8), accessor_f32(&json, &bin, 9));
    let expected = |t: f32| -> Vec3 {
        let i = times.iter().rposition(|&k| k <= t).unwrap().min(times.len() - 2);
        let s = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
        let (a, b) = (
            Vec3::from_slice(&values[3 * i..]),
            Vec3::from_slice(&values[3 * i + 3..]),
        );
        a + (b - a) * s
    };
    let sf = glint_io::formats::load(&path).unwrap();
    let a = sf.animation.as_ref().expect("BoxAnimated is animated");
    assert_eq!((a.start, a.end, a.animated), (0.0, times[3], 2));
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    for t in [0.0, 0.625, 1.875, 3.1, 10.0] {
        let at = sf.at_time(t).unwrap();
        let inner = at.scene.objects.iter().find(|o| o.name == "inner_box").unwrap();
        let world = match &inner.shape {
            Shape::Instance(i) => i.world_from_local(),
            _ => glam::Affine3A::IDENTITY,
        };
        let p = world.transform_point3(Vec3::ZERO);
        assert!(p.abs_diff_eq(expected(t), 1e-5), "t = {t}: {p} against {}", expected(t));
        if t == 1.875 {
            // Halfway between node 2's rotation keys, identity and 180 degrees about x:
            // 90 degrees about x, so +y turns onto the z axis and x stays.
            let y = world.transform_vector3(Vec3::Y);
            assert!(
                y.z.abs() > 0.9999 && world.transform_vector3(Vec3::X).abs_diff_eq(Vec3::X, 1e-5),
                "{y}"
            );
        }
    }
    // A camera glint framed the scene with stays put from frame to frame.
    assert_eq!(sf.at_time(1.0).unwrap().camera, sf.camera);
}

#[test]
fn pbrt_start_and_end_transforms_are_read_as_pbrt_v4_reads_them() {
    let parse = |body: &str| {
        let src = format!(
            "Camera \"perspective\" \"float fov\" 45 \"float shutteropen\" 0 \"float shutterclose\" 0.5\nWorldBegin\n{body}"
        );
        glint_io::pbrt::parse_pbrt(&src, "m.pbrt", std::path::Path::new(".")).unwrap()
    };
    // pbrt-v4: transforms under EndTime move the end CTM only; the start time keeps (1, 0, 0).
    let sf = parse(
        "Translate 1 0 0\nActiveTransform EndTime\nTranslate 5 0 0\nActiveTransform All\nShape \"sphere\" \"float radius\" 1\n",
    );
    // (glint's world is pbrt's mirrored in x without a `Scale -1 1 1`: compare |x|.)
    assert!(
        sphere_centre(&sf).abs().abs_diff_eq(Vec3::X, 1e-6),
        "{}",
        sphere_centre(&sf)
    );
    // The file moves: its animation spans the transform times, with the camera's shutter.
    let a = sf.animation.as_ref().expect("start and end differ");
    assert_eq!((a.start, a.end, a.shutter), (0.0, 1.0, Some((0.0, 0.5))));
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    // Over the shutter the sphere moves from x = 1 (time 0) towards x = 6 (time 1): at the
    // shutter's close (0.5) it is at 3.5.
    let blurred = sf.for_render(0.0, None).unwrap();
    let m = blurred.scene.motion.as_ref().expect("moving");
    assert_eq!((m.open, m.close, m.moving_objects), (0.0, 0.5, 1));
    // The sphere's centre |x| at a time: a ray along the x axis from far away on each side.
    let x = |time: f32| {
        [Vec3::X, -Vec3::X].into_iter().find_map(|d| {
            let ray = glint_core::ray::Ray::at_time(-50.0 * d, d, time);
            let h = blurred.scene.intersect(&ray, 0.0, f32::INFINITY)?;
            Some((ray.origin + (h.surface.t + 1.0) * d).x.abs())
        })
    };
    let (x0, x1) = (x(0.0).unwrap(), x(0.5).unwrap());
    assert!((x0 - 1.0).abs() < 1e-4 && (x1 - 3.5).abs() < 1e-4, "{x0} {x1}");
    // StartTime and All transforms do apply; AttributeEnd restores the active transform.
    let sf = parse(
        "AttributeBegin\nActiveTransform EndTime\nAttributeEnd\nActiveTransform StartTime\nTranslate 0 2 0\nShape \"sphere\" \"float radius\" 1\n",
    );
    assert!(sphere_centre(&sf).abs_diff_eq(Vec3::new(0.0, 2.0, 0.0), 1e-6));
    // A file whose transforms are the same at both times is still.
    let sf = parse("TransformTimes 0 1\nShape \"sphere\" \"float radius\" 1\n");
    assert!(sf.animation.is_none() && sf.warnings.is_empty());
    let bad = "Camera \"perspective\" \"float shutteropen\" 1 \"float shutterclose\" 0\nWorldBegin\n";
    let e = glint_io::pbrt::parse_pbrt(bad, "m.pbrt", std::path::Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("m.pbrt:1:") && e.contains("shutteropen <= shutterclose"),
        "{e}"
    );
}
