//! The Mitsuba 3 XML loader: the real Mitsuba scenes in ../shared/scenes (skipped with a
//! message when that folder is absent), one small document per construct, error positions,
//! and a fuzz test over mutated real files.

use glam::Vec3;
use glint_core::image_texture::Wrap;
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_io::formats::load;
use glint_io::mitsuba::{load_mitsuba, parse_mitsuba, vfov_from, FovAxis, INFINITE_DEPTH};
use glint_io::scene_file::{SceneError, SceneFile};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

mod common;
use common::fuzz::Edit;
use common::images::{brightest_direction, srgb_to_linear, write_hdr};
use common::shared_scene as shared;

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).abs().max_element() <= tol * b.abs().max_element().max(1.0)
}

#[track_caller]
fn assert_close(a: Vec3, b: Vec3, tol: f32) {
    assert!(close(a, b, tol), "{a} is not within {tol} (relative) of {b}");
}

fn triangles(s: &SceneFile) -> usize {
    s.scene.objects.iter().map(|o| o.shape.triangle_count()).sum()
}

fn parse(xml: &str) -> SceneFile {
    match parse_mitsuba(xml, "inline.xml", Path::new(".")) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

fn parse_err(xml: &str) -> SceneError {
    match parse_mitsuba(xml, "inline.xml", Path::new(".")) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

/// A scene with a square 100 x 100 film, a path integrator of depth 5 and `body`, which
/// starts on line 8 (every line-number test counts from there).
fn scene(body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="5"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <film type="hdrfilm"><integer name="width" value="100"/><integer name="height" value="100"/><rfilter type="box"/></film>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    </sensor>
{body}
</scene>"#
    )
}

fn material_of(s: &SceneFile, object: usize) -> Material {
    s.scene.materials[s.scene.objects[object].material as usize].clone()
}

// ---------------------------------------------------------------------------------------
// The real scenes.

/// Mitsuba 3 itself (scalar_rgb, 3.9.1) turns the measured spectra of this scene into these
/// colours (printed with `mi.traverse`): ours must agree to 0.1 %.
#[test]
fn measured_cornell_box_loads_with_mitsubas_colours() {
    let Some(path) = shared("cornell-box-mitsuba3-measured/cbox.xml") else {
        return;
    };
    let s = load_mitsuba(&path).unwrap();
    // 8 OBJ files: back 2, ceiling 4, floor 2, green 2, red 2, luminaire 2, boxes 12 + 12.
    assert_eq!(s.scene.objects.len(), 8);
    assert_eq!(triangles(&s), 38);
    assert_eq!(s.scene.lights.len(), 1);
    let (lo, hi) = s.scene.bounds().unwrap();
    assert_close(lo, Vec3::ZERO, 1e-6);
    assert_close(hi, Vec3::new(556.0, 548.8, 559.2), 1e-6);
    assert_eq!(s.camera.eye, Vec3::new(278.0, 273.0, -800.0));
    assert_eq!(s.camera.look_at, Vec3::new(278.0, 273.0, -799.0));
    assert!(
        (s.camera.vfov_degrees - 39.3077).abs() < 1e-4,
        "fov_axis smaller of a square film"
    );
    assert_eq!((s.camera.width, s.camera.height), (256, 256));
    assert_eq!(s.render.spp, 128);
    assert_eq!(s.render.trace.max_depth, 6);
    assert_eq!(s.render.integrator, Integrator::Path);
    let albedo = |name: &str| match s.scene.materials[s.scene.material_id(name).unwrap() as usize].clone() {
        Material::Diffuse {
            albedo: Texture::Constant(c),
        } => c,
        m => panic!("{m:?}"),
    };
    assert_close(albedo("white"), Vec3::new(0.735013, 0.735625, 0.736264), 1e-3);
    assert_close(albedo("red"), Vec3::new(0.49132, 0.0492281, 0.0509219), 1e-3);
    assert_close(albedo("green"), Vec3::new(0.0682825, 0.39776, 0.0862909), 1e-3);
    assert_close(albedo("light"), Vec3::new(0.776367, 0.77981, 0.776029), 1e-3);
    let Light::Mesh(m) = &s.scene.lights[0].light else {
        panic!()
    };
    assert_close(m.radiance, Vec3::new(20.7108, 10.8546, 2.77115), 1e-3);
    assert!(!m.two_sided, "Mitsuba's area lights are one-sided");
    // The luminaire moved down by 0.5.
    let lum = &s.scene.objects[s.scene.lights[0].object.unwrap() as usize];
    assert!((lum.shape.bounds().unwrap().1.y - 548.3).abs() < 1e-3);
    assert!(lum.shape.bounds().unwrap().1.y < 548.8);
    // Every object is one-sided: a bare diffuse is black from the back in Mitsuba.
    assert!(s.scene.objects.iter().all(|o| !o.two_sided));
    // Its Gaussian reconstruction filter (stddev 0.5, out to 4 stddev) is read, not warned about.
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(
        s.render.filter,
        glint_core::filter::Filter::Gaussian {
            radius: 2.0,
            sigma: 0.5
        }
    );
}

#[test]
fn measured_cornell_box_fragments_load_through_includes() {
    for (file, radiance) in [
        ("cbox-rgb.xml", Vec3::new(18.387, 10.9873, 2.75357)),
        ("cbox-spectral.xml", Vec3::new(20.7108, 10.8546, 2.77115)),
    ] {
        let Some(path) = shared(&format!("cornell-box-mitsuba3-measured/{file}")) else {
            return;
        };
        let s = load(&path).unwrap();
        assert_eq!(s.scene.objects.len(), 8, "{file}");
        assert_eq!(triangles(&s), 38, "{file}");
        assert_eq!(s.scene.lights.len(), 1, "{file}");
        let (lo, hi) = s.scene.bounds().unwrap();
        assert_close(lo, Vec3::ZERO, 1e-6);
        assert_close(hi, Vec3::new(556.0, 548.8, 559.2), 1e-6);
        // base.xml's defaults.
        assert_eq!(s.render.spp, 256);
        assert_eq!(s.render.trace.max_depth, 6);
        assert_eq!(s.camera.eye, Vec3::new(278.0, 273.0, -800.0));
        let Light::Mesh(m) = &s.scene.lights[0].light else {
            panic!()
        };
        assert_close(m.radiance, radiance, 1e-3);
        // box filter, rgb pixel format: nothing to warn about.
        assert!(s.warnings.is_empty(), "{file}: {:?}", s.warnings);
        let white = s.scene.material_id("white").unwrap();
        if file == "cbox-rgb.xml" {
            assert_eq!(
                s.scene.materials[white as usize],
                Material::Diffuse {
                    albedo: Texture::Constant(Vec3::new(0.885809, 0.698859, 0.666422))
                }
            );
        }
    }
}

#[test]
fn cbox_with_spheres_loads() {
    let Some(path) = shared("mitsuba3-cbox-spheres/cbox.xml") else {
        return;
    };
    let s = load_mitsuba(&path).unwrap();
    assert_eq!(s.scene.objects.len(), 8);
    assert_eq!(triangles(&s), 12);
    assert_eq!(s.scene.lights.len(), 1);
    let (lo, hi) = s.scene.bounds().unwrap();
    assert_close(lo, Vec3::splat(-1.0), 1e-5);
    assert_close(hi, Vec3::splat(1.0), 1e-5);
    assert_eq!(s.camera.eye, Vec3::new(0.0, 0.0, 4.0));
    assert_eq!(s.camera.look_at, Vec3::new(0.0, 0.0, 3.0));
    assert_eq!(s.camera.up, Vec3::Y);
    assert!((s.camera.vfov_degrees - 39.3077).abs() < 1e-4);
    // <scale 0.5/> then <translate/>: the centre is the translation, not scaled.
    let spheres: Vec<_> = s
        .scene
        .objects
        .iter()
        .filter_map(|o| match o.shape {
            Shape::Sphere(sp) => Some((o.name.clone(), sp.center, sp.radius, o.material)),
            _ => None,
        })
        .collect();
    assert_eq!(spheres.len(), 2);
    assert_eq!(spheres[0].0, "mirrorsphere");
    assert_close(spheres[0].1, Vec3::new(-0.3, -0.5, 0.2), 1e-6);
    assert!((spheres[0].2 - 0.5).abs() < 1e-6);
    assert_close(spheres[1].1, Vec3::new(0.5, -0.75, -0.2), 1e-6);
    assert!((spheres[1].2 - 0.25).abs() < 1e-6);
    assert_eq!(
        s.scene.materials[spheres[0].3 as usize],
        Material::Mirror { tint: Vec3::ONE }
    );
    let Material::Glass { ior, tint } = s.scene.materials[spheres[1].3 as usize] else {
        panic!()
    };
    assert!((ior - 1.5046 / 1.000277).abs() < 1e-6, "bk7 in air: {ior}");
    assert_eq!(tint, Vec3::ONE);
    let Light::Mesh(m) = &s.scene.lights[0].light else {
        panic!()
    };
    assert_eq!(m.radiance, Vec3::new(18.387, 13.9873, 6.75357));
    assert_eq!(s.render.spp, 128);
    assert_eq!(s.render.trace.max_depth, 6);
    // The tent filter is glint's triangle filter (radius 1).
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.render.filter, glint_core::filter::Filter::Triangle { radius: 1.0 });
}

#[test]
fn simple_teapot_with_point_lights_direct_integrator_and_z_up_camera() {
    let Some(path) = shared("mitsuba3-cbox-spheres/simple.xml") else {
        return;
    };
    let s = load(&path).unwrap();
    assert_eq!(s.scene.objects.len(), 1);
    assert_eq!(triangles(&s), 2256);
    let Shape::Mesh(teapot) = &s.scene.objects[0].shape else {
        panic!()
    };
    assert!(
        teapot.has_normals(),
        "a PLY without normals is smoothed, as Mitsuba does"
    );
    assert_eq!(s.scene.lights.len(), 2);
    let (lo, hi) = s.scene.bounds().unwrap();
    // Mitsuba's own bbox of the scene.
    assert_close(lo, Vec3::new(-3.0, -2.0, 0.0), 1e-5);
    assert_close(hi, Vec3::new(3.42963, 2.0, 3.15), 1e-5);
    let positions: Vec<Vec3> = s
        .scene
        .lights
        .iter()
        .map(|l| match l.light {
            Light::Point { position, intensity } => {
                assert_eq!(intensity, Vec3::splat(100.0));
                position
            }
            _ => panic!("{:?}", l.light),
        })
        .collect();
    assert_eq!(positions, [Vec3::new(3.0, -10.0, 6.0), Vec3::new(-3.0, -10.0, -2.0)]);
    assert_eq!(s.render.trace.max_depth, 2, "direct = emitters + one bounce");
    assert_eq!(s.render.spp, 256);
    assert_eq!(s.camera.eye, Vec3::new(0.0, -12.0, 5.0));
    // Z up: the camera's up is the part of +z square to the view.
    assert!(s.camera.up.z > 0.95 && s.camera.up.x.abs() < 1e-6, "{}", s.camera.up);
    let forward = (s.camera.look_at - s.camera.eye).normalize();
    assert_close(forward, Vec3::new(0.0, 12.0, -3.75).normalize(), 1e-5);
    // No fov: Mitsuba's 50 mm lens on 36 x 24 mm film, a diagonal field of view; Mitsuba
    // reports x_fov = 34.0221 for this square film.
    assert!(
        (s.camera.vfov_degrees - 34.0221).abs() < 1e-3,
        "{}",
        s.camera.vfov_degrees
    );
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].contains("simple.xml:5:5: <integrator type=\"direct\">: direct illumination only"));
    assert_eq!(
        material_of(&s, 0),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::new(0.9, 0.9, 0.0))
        }
    );
}

// ---------------------------------------------------------------------------------------
// One construct at a time.

#[test]
fn defaults_and_parameters_are_substituted() {
    let s = parse(
        r#"<scene version="3.0.0">
    <default name="spp" value="7"/>
    <default name="res" value="32"/>
    <default name="spp" value="999"/>
    <default name="kind" value="diffuse"/>
    <sensor type="perspective">
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/></film>
    </sensor>
</scene>"#,
    );
    assert_eq!(s.render.spp, 7, "the first <default> wins");
    assert_eq!((s.camera.width, s.camera.height), (32, 32));
    let e = parse_err("<scene version=\"3.0.0\">\n  <integrator type=\"path\">\n    <integer name=\"max_depth\" value=\"$depth\"/>\n  </integrator>\n</scene>");
    assert_eq!((e.line, e.column), (3, 31), "{e}");
    assert!(e.message.contains("undefined parameter $depth"), "{e}");
}

#[test]
fn includes_are_relative_to_the_including_file_and_cycles_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("frag/meshes")).unwrap();
    std::fs::write(d.join("frag/meshes/tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        d.join("frag/shapes.xml"),
        r#"<scene version="3.0.0">
    <default name="r" value="2"/>
    <shape type="obj"><string name="filename" value="meshes/tri.obj"/></shape>
    <include filename="more.xml"/>
</scene>"#,
    )
    .unwrap();
    std::fs::write(
        d.join("frag/more.xml"),
        r#"<scene version="3.0.0"><shape type="sphere"><float name="radius" value="$r"/></shape></scene>"#,
    )
    .unwrap();
    let main = d.join("main.xml");
    std::fs::write(&main, scene(r#"    <include filename="frag/shapes.xml"/>"#)).unwrap();
    let s = load_mitsuba(&main).unwrap();
    assert_eq!(s.scene.objects.len(), 2);
    assert_eq!(triangles(&s), 1);
    let Shape::Sphere(sp) = s.scene.objects[1].shape else {
        panic!()
    };
    assert_eq!(sp.radius, 2.0, "a default from an included file applies after it");

    // a.xml includes b.xml includes a.xml.
    std::fs::write(
        d.join("a.xml"),
        "<scene version=\"3.0.0\">\n  <include filename=\"b.xml\"/>\n</scene>",
    )
    .unwrap();
    std::fs::write(
        d.join("b.xml"),
        "<scene version=\"3.0.0\">\n\n    <include filename=\"a.xml\"/>\n</scene>",
    )
    .unwrap();
    let e = load_mitsuba(&d.join("a.xml")).unwrap_err();
    assert!(e.file.ends_with("b.xml"), "{e}");
    assert_eq!((e.line, e.column), (3, 14), "{e}");
    assert!(e.message.contains("include cycle"), "{e}");

    // A missing include names the including element.
    let e = parse_mitsuba(
        "<scene version=\"3.0.0\">\n <include filename=\"nope.xml\"/>\n</scene>",
        "x.xml",
        d,
    )
    .unwrap_err();
    assert_eq!((e.file.as_str(), e.line, e.column), ("x.xml", 2, 11), "{e}");
    assert!(e.message.contains("cannot read"), "{e}");
}

#[test]
fn references_and_named_bsdfs() {
    let s = parse(&scene(
        r#"    <bsdf type="diffuse" id="red"><rgb name="reflectance" value="0.8, 0.1, 0.1"/></bsdf>
    <bsdf type="twosided" id="red2"><ref id="red"/></bsdf>
    <texture type="checkerboard" id="check"><rgb name="color0" value="1"/><rgb name="color1" value="0"/></texture>
    <shape type="sphere"><ref id="red"/></shape>
    <shape type="sphere"><ref id="red2"/></shape>
    <shape type="sphere"><bsdf type="diffuse"><ref name="reflectance" id="check"/></bsdf></shape>
    <shape type="sphere"><ref id="red"/></shape>"#,
    ));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(
        s.scene.objects[0].material, s.scene.objects[3].material,
        "one material per BSDF"
    );
    assert_eq!(
        material_of(&s, 0),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::new(0.8, 0.1, 0.1))
        }
    );
    assert_eq!(material_of(&s, 1), material_of(&s, 0));
    assert!(!s.scene.objects[0].two_sided);
    assert!(s.scene.objects[1].two_sided);
    assert_eq!(
        material_of(&s, 2),
        Material::Diffuse {
            albedo: Texture::Checker {
                a: Vec3::ONE,
                b: Vec3::ZERO,
                scale: 0.5
            }
        }
    );
    let e = parse_err(&scene(r#"    <shape type="sphere"><ref id="gren"/></shape>"#));
    assert_eq!((e.line, e.column), (8, 31), "{e}");
    assert!(e.message.contains("unknown reference id \"gren\""), "{e}");
    let e = parse_err(&scene(
        "    <bsdf type=\"diffuse\" id=\"green\"/>\n    <shape type=\"sphere\"><ref id=\"gren\"/></shape>",
    ));
    assert!(e.message.contains("did you mean \"green\""), "{e}");
    let e = parse_err(&scene(
        "    <bsdf type=\"diffuse\" id=\"a\"/>\n    <bsdf type=\"conductor\" id=\"a\"/>",
    ));
    assert_eq!((e.line, e.column), (9, 28), "{e}");
    assert!(
        e.message.contains("duplicate id \"a\": already used at inline.xml:8:5"),
        "{e}"
    );
}

#[test]
fn twosided_and_the_one_sided_default() {
    let s = parse(&scene(
        r#"    <shape type="rectangle"><bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape>
    <shape type="rectangle"><bsdf type="diffuse"/></shape>
    <shape type="rectangle"/>
    <shape type="rectangle"><bsdf type="twosided"><bsdf type="conductor"/><bsdf type="diffuse"/></bsdf></shape>"#,
    ));
    let sides: Vec<bool> = s.scene.objects.iter().map(|o| o.two_sided).collect();
    assert_eq!(sides, [true, false, false, true]);
    assert_eq!(
        material_of(&s, 2),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.5))
        },
        "Mitsuba's default BSDF"
    );
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(
        s.warnings[0].starts_with("inline.xml:11:75: <bsdf type=\"diffuse\">: a different BSDF for the back side"),
        "{}",
        s.warnings[0]
    );
}

fn sphere_at(s: &SceneFile, i: usize) -> (Vec3, f32) {
    match &s.scene.objects[i].shape {
        Shape::Sphere(sp) => (sp.center, sp.radius),
        other => panic!("{other:?}"),
    }
}

#[test]
fn transforms_compose_in_document_order() {
    let s = parse(&scene(
        r#"    <shape type="sphere"><transform name="to_world"><scale value="2"/><translate x="1"/></transform></shape>
    <shape type="sphere"><transform name="to_world"><translate x="1"/><scale value="2"/></transform></shape>
    <shape type="sphere"><transform name="to_world"><translate value="1 0 0"/><rotate z="1" angle="90"/></transform></shape>
    <shape type="sphere"><transform name="to_world"><matrix value="1 0 0 5  0 1 0 6  0 0 1 7  0 0 0 1"/></transform></shape>
    <shape type="sphere"><point name="center" x="1" y="2" z="3"/><float name="radius" value="0.5"/></shape>
    <shape type="sphere"><transform name="to_world"><scale x="1" y="2" z="1"/></transform></shape>"#,
    ));
    assert_eq!(
        sphere_at(&s, 0),
        (Vec3::new(1.0, 0.0, 0.0), 2.0),
        "scale, then translate"
    );
    assert_eq!(
        sphere_at(&s, 1),
        (Vec3::new(2.0, 0.0, 0.0), 2.0),
        "translate, then scale"
    );
    let (c, r) = sphere_at(&s, 2);
    assert_close(c, Vec3::new(0.0, 1.0, 0.0), 1e-6);
    assert!(
        (r - 1.0).abs() < 1e-6,
        "translate, then rotate 90 degrees about z: (1,0,0) -> (0,1,0)"
    );
    assert_eq!(
        sphere_at(&s, 3),
        (Vec3::new(5.0, 6.0, 7.0), 1.0),
        "matrices are row by row"
    );
    assert_eq!(sphere_at(&s, 4), (Vec3::new(1.0, 2.0, 3.0), 0.5));
    assert!(
        matches!(s.scene.objects[5].shape, Shape::Instance(_)),
        "an ellipsoid is an instance"
    );
    let (lo, hi) = s.scene.objects[5].shape.bounds().unwrap();
    assert_close(lo, Vec3::new(-1.0, -2.0, -1.0), 1e-6);
    assert_close(hi, Vec3::new(1.0, 2.0, 1.0), 1e-6);

    // A rectangle: [-1, 1]^2 facing +z; lookat turns +z to the target.
    let s = parse(&scene(
        r#"    <shape type="rectangle"><transform name="to_world"><lookat origin="0 0 0" target="0 -1 0" up="0 0 1"/></transform></shape>
    <shape type="rectangle"><boolean name="flip_normals" value="true"/></shape>
    <shape type="rectangle"><transform name="to_world"><scale x="-1"/></transform></shape>"#,
    ));
    let normal = |i: usize| match s.scene.objects[i].shape {
        Shape::Quad(q) => q.normal(),
        ref o => panic!("{o:?}"),
    };
    assert_close(normal(0), Vec3::new(0.0, -1.0, 0.0), 1e-6);
    assert_close(normal(1), Vec3::new(0.0, 0.0, -1.0), 1e-6);
    assert_close(normal(2), Vec3::Z, 1e-6); // a mirror keeps Mitsuba's transformed normal
}

#[test]
fn fov_axis_conversions() {
    // Worked example: a 200 x 100 film (aspect 2) and fov 90 degrees. tan(45) = 1, so
    // x: the horizontal half-width is 1, the vertical half-height 1/2, vfov = 2 atan(1/2) = 53.130;
    // y: vfov = 90; diagonal: the half-diagonal is 1, half-height 1/sqrt(5), vfov = 48.190;
    // smaller is y (the film is wider than tall), larger is x.
    let x = 2.0 * 0.5f64.atan().to_degrees();
    let d = 2.0 * (1.0 / 5f64.sqrt()).atan().to_degrees();
    assert!((x - 53.130_102).abs() < 1e-5 && (d - 48.189_685).abs() < 1e-5);
    assert!((vfov_from(FovAxis::X, 90.0, 2.0) - x).abs() < 1e-9);
    assert!((vfov_from(FovAxis::Diagonal, 90.0, 2.0) - d).abs() < 1e-9);
    for (axis, want) in [
        (None, x),
        (Some("x"), x),
        (Some("y"), 90.0),
        (Some("diagonal"), d),
        (Some("smaller"), 90.0),
        (Some("larger"), x),
    ] {
        let axis_xml = axis.map_or(String::new(), |a| format!("<string name=\"fov_axis\" value=\"{a}\"/>"));
        let s = parse(&format!(
            r#"<scene version="3.0.0"><integrator type="path"><integer name="max_depth" value="3"/></integrator>
            <sensor type="perspective"><float name="fov" value="90"/>{axis_xml}
            <film type="hdrfilm"><integer name="width" value="200"/><integer name="height" value="100"/><rfilter type="box"/></film></sensor></scene>"#
        ));
        assert!(
            (s.camera.vfov_degrees as f64 - want).abs() < 1e-4,
            "{axis:?}: {} != {want}",
            s.camera.vfov_degrees
        );
    }
    // A tall film: smaller is x.
    let s = parse(
        r#"<scene version="3.0.0"><integrator type="path"/><sensor type="perspective"><float name="fov" value="90"/>
        <string name="fov_axis" value="smaller"/><film type="hdrfilm"><integer name="width" value="100"/>
        <integer name="height" value="200"/><rfilter type="box"/></film></sensor></scene>"#,
    );
    let want = 2.0 * 2.0f64.atan().to_degrees();
    assert!(
        (s.camera.vfov_degrees as f64 - want).abs() < 1e-4,
        "{}",
        s.camera.vfov_degrees
    );
    let e = parse_err(&scene("").replace(
        "<float name=\"fov\" value=\"40\"/>",
        "<string name=\"fov_axis\" value=\"z\"/>",
    ));
    assert_eq!((e.line, e.column), (4, 33), "{e}");
    assert!(e.message.contains("unknown fov_axis \"z\""), "{e}");
}

#[test]
fn camera_frame_follows_mitsubas_lookat() {
    // Mitsuba's image right is cross(forward, up), like glint's.
    let s = parse(&scene("").replace(
        "<float name=\"fov\" value=\"40\"/>",
        "<float name=\"fov\" value=\"40\"/><transform name=\"to_world\"><lookat origin=\"1, 2, 3\" target=\"1, 2, 0\" up=\"0, 1, 0\"/></transform>",
    ));
    assert_eq!(s.camera.eye, Vec3::new(1.0, 2.0, 3.0));
    assert_close((s.camera.look_at - s.camera.eye).normalize(), -Vec3::Z, 1e-6);
    assert_close(s.camera.up, Vec3::Y, 1e-6);
    // The top-left pixel's ray goes to -x (left) and +y (up) when looking down -z.
    let ray = s.camera.ray(0.0, 0.0);
    assert!(ray.dir.x < 0.0 && ray.dir.y > 0.0, "{:?}", ray.dir);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // A mirroring to_world cannot be rendered: a warning.
    let s = parse(&scene("").replace(
        "<float name=\"fov\" value=\"40\"/>",
        "<float name=\"fov\" value=\"40\"/><transform name=\"to_world\"><scale x=\"-1\"/></transform>",
    ));
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0].contains("mirrors the image"), "{}", s.warnings[0]);
}

#[test]
fn dielectrics_take_iors_by_number_or_name() {
    let s = parse(&scene(
        r#"    <shape type="sphere"><bsdf type="dielectric"><string name="int_ior" value="water"/><string name="ext_ior" value="air"/></bsdf></shape>
    <shape type="sphere"><bsdf type="dielectric"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1.25"/></bsdf></shape>
    <shape type="sphere"><bsdf type="roughdielectric"><string name="int_ior" value="Diamond"/><float name="alpha" value="0.2"/><string name="distribution" value="ggx"/></bsdf></shape>
    <shape type="sphere"><bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.1 0.2 0.3"/></bsdf></shape>
    <shape type="sphere"><bsdf type="roughplastic"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/><float name="int_ior" value="1.6"/></bsdf></shape>"#,
    ));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(
        material_of(&s, 0),
        Material::Glass {
            ior: 1.333 / 1.000277,
            tint: Vec3::ONE
        }
    );
    assert_eq!(
        material_of(&s, 1),
        Material::Glass {
            ior: 1.2,
            tint: Vec3::ONE
        }
    );
    assert_eq!(
        material_of(&s, 2),
        Material::RoughGlass {
            ior: 2.419 / 1.000277,
            tint: Vec3::ONE,
            roughness: 0.2
        }
    );
    assert_eq!(
        material_of(&s, 3),
        Material::Plastic {
            diffuse: Texture::Constant(Vec3::new(0.1, 0.2, 0.3)),
            ior: 1.49 / 1.000277,
            roughness: 0.0
        }
    );
    assert_eq!(
        material_of(&s, 4),
        Material::Plastic {
            diffuse: Texture::Constant(Vec3::splat(0.5)),
            ior: 1.6 / 1.000277,
            roughness: 0.3
        }
    );
    assert!(s.scene.objects[0].two_sided, "glass is two-sided by nature");
    let e = parse_err(&scene(
        r#"    <shape type="sphere"><bsdf type="dielectric"><string name="int_ior" value="glas"/></bsdf></shape>"#,
    ));
    assert_eq!((e.line, e.column), (8, 73), "{e}");
    assert!(e.message.contains("unknown index of refraction \"glas\""), "{e}");
}

#[test]
fn conductors_presets_and_roughness() {
    let s = parse(&scene(
        r#"    <shape type="sphere"><bsdf type="conductor"><string name="material" value="Au"/></bsdf></shape>
    <shape type="sphere"><bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.25"/><rgb name="eta" value="0.2 0.3 0.4"/><rgb name="k" value="3 2 1"/><rgb name="specular_reflectance" value="0.9"/></bsdf></shape>
    <shape type="sphere"><bsdf type="roughconductor"/></shape>
    <shape type="sphere"><bsdf type="conductor"><string name="material" value="Unobtainium"/></bsdf></shape>"#,
    ));
    let Material::Conductor {
        eta,
        k,
        tint,
        roughness,
    } = material_of(&s, 0)
    else {
        panic!()
    };
    // glint's core preset for gold; within 0.1% of what Mitsuba 3.9.1 (scalar_rgb) prints.
    let (core_eta, core_k) = glint_core::bsdf::conductor_preset("Au").unwrap();
    assert_eq!((eta, k), (core_eta, core_k));
    assert_close(eta, Vec3::new(0.143036, 0.375307, 1.44205), 1e-3);
    assert_close(k, Vec3::new(3.983, 2.38556, 1.60336), 1e-3);
    assert_eq!((tint, roughness), (Vec3::ONE, Texture::Constant(Vec3::ZERO)));
    assert_eq!(
        material_of(&s, 1),
        Material::Conductor {
            eta: Vec3::new(0.2, 0.3, 0.4),
            k: Vec3::new(3.0, 2.0, 1.0),
            tint: Vec3::splat(0.9),
            roughness: Texture::Constant(Vec3::splat(0.25))
        }
    );
    // Mitsuba's roughconductor defaults: material none, alpha 0.1, Beckmann (warned).
    assert_eq!(
        material_of(&s, 2),
        Material::Conductor {
            eta: Vec3::ZERO,
            k: Vec3::ONE,
            tint: Vec3::ONE,
            roughness: Texture::Constant(Vec3::splat(0.1))
        }
    );
    assert_eq!(material_of(&s, 3), Material::Mirror { tint: Vec3::ONE });
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    assert!(s.warnings[0].starts_with("inline.xml:10:26: <bsdf type=\"roughconductor\">: the Beckmann distribution (Mitsuba's default) is not supported: glint uses GGX"), "{}", s.warnings[0]);
    assert!(
        s.warnings[1].starts_with("inline.xml:11:73: <string name=\"material\">: conductor material \"Unobtainium\""),
        "{}",
        s.warnings[1]
    );
}

#[test]
fn emitters_of_every_kind() {
    let s = parse(&scene(
        r#"    <emitter type="constant"><rgb name="radiance" value="0.25"/></emitter>
    <emitter type="directional"><vector name="direction" x="0" y="-2" z="0"/><rgb name="irradiance" value="3"/></emitter>
    <emitter type="spot"><transform name="to_world"><lookat origin="0 5 0" target="0 0 0" up="0 0 1"/></transform><float name="cutoff_angle" value="30"/><rgb name="intensity" value="7"/></emitter>
    <emitter type="point"><transform name="to_world"><translate x="1" y="2" z="3"/></transform></emitter>
    <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>"#,
    ));
    assert_eq!(s.scene.sky, Sky::Constant(Vec3::splat(0.25)));
    assert_eq!(
        s.scene.lights[0].light,
        Light::Directional {
            direction: -Vec3::Y,
            irradiance: Vec3::splat(3.0)
        }
    );
    let Light::Spot {
        position,
        direction,
        intensity,
        cos_falloff_start,
        cos_cutoff,
    } = s.scene.lights[1].light
    else {
        panic!()
    };
    assert_eq!((position, intensity), (Vec3::new(0.0, 5.0, 0.0), Vec3::splat(7.0)));
    assert_close(direction, -Vec3::Y, 1e-6);
    assert!((cos_cutoff - 30f32.to_radians().cos()).abs() < 1e-6);
    assert!(
        (cos_falloff_start - 22.5f32.to_radians().cos()).abs() < 1e-6,
        "beam_width = 3/4 cutoff"
    );
    assert_eq!(
        s.scene.lights[2].light,
        Light::Point {
            position: Vec3::new(1.0, 2.0, 3.0),
            intensity: Vec3::ONE
        }
    );
    let Light::Quad { quad, radiance } = s.scene.lights[3].light else {
        panic!("{:?}", s.scene.lights[3])
    };
    assert_eq!(radiance, Vec3::splat(5.0));
    assert_eq!(quad.normal(), Vec3::Z);
    assert_eq!(s.scene.objects[0].light, Some(3));
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].starts_with("inline.xml:10:5: <emitter type=\"spot\">: the falloff"));

    // A missing environment map is an error at its filename (the loaded maps: see
    // envmap_emitter_places_the_map_by_to_world).
    let e = parse_err(&scene(
        r#"    <emitter type="envmap"><string name="filename" value="sky.exr"/><float name="scale" value="2"/></emitter>"#,
    ));
    assert_eq!((e.file.as_str(), e.line, e.column), ("inline.xml", 8, 52), "{e}");
    assert!(e.message.contains("sky.exr"), "{e}");
}

#[test]
fn spectra_convert_like_mitsuba_scalar_rgb() {
    // Values printed by Mitsuba 3.9.1 (scalar_rgb) with mi.traverse.
    let s = parse(&scene(
        r#"    <shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" value="0.5"/></bsdf><emitter type="area"><spectrum name="radiance" value="0.5"/></emitter></shape>
    <shape type="sphere"><bsdf type="diffuse"><spectrum name="reflectance" value="500:1, 600:1"/></bsdf><emitter type="area"><spectrum name="radiance" value="400:0.78, 500:0.78, 600:0.78, 700:0.78"/></emitter></shape>"#,
    ));
    assert_eq!(
        material_of(&s, 0),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.5))
        }
    );
    let radiance = |i: usize| match s.scene.lights[i].light {
        Light::Sphere { radiance, .. } => radiance,
        ref l => panic!("{l:?}"),
    };
    assert_close(radiance(0), Vec3::new(0.602397, 0.474146, 0.454458), 2e-3);
    assert_close(radiance(1), Vec3::new(0.93576, 0.740626, 0.704686), 1e-3);
    let Material::Diffuse {
        albedo: Texture::Constant(c),
    } = material_of(&s, 1)
    else {
        panic!()
    };
    assert_close(c, Vec3::new(0.209803, 1.0, 0.0), 1e-3);
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].contains("out of the sRGB gamut"), "{}", s.warnings[0]);
}

#[test]
fn integrator_settings() {
    let s = parse(&scene("").replace(
        "<integer name=\"max_depth\" value=\"5\"/>",
        "<integer name=\"max_depth\" value=\"-1\"/><integer name=\"rr_depth\" value=\"5\"/>",
    ));
    assert_eq!(s.render.trace.max_depth, INFINITE_DEPTH);
    assert_eq!(s.warnings.len(), 1, "rr_depth 5 is silent: {:?}", s.warnings);
    assert!(s.warnings[0].starts_with(
        "inline.xml:2:5: <integrator type=\"path\">: max_depth -1 (no limit): glint stops paths after 64"
    ));
    let s = parse(
        &scene("")
            .replace(
                "<integer name=\"sample_count\" value=\"4\"/>",
                "<integer name=\"sample_count\" value=\"9\"/><integer name=\"seed\" value=\"42\"/>",
            )
            .replace("independent", "stratified"),
    );
    assert_eq!((s.render.spp, s.render.seed), (9, 42));
    assert_eq!(s.warnings.len(), 1);
    assert!(s.warnings[0]
        .starts_with("inline.xml:6:9: <sampler type=\"stratified\">: sampler \"stratified\": glint draws independent"));
}

#[test]
fn unsupported_things_warn_once_each_with_their_place() {
    let s = parse(&scene(
        r#"    <shape type="cylinder"/>
    <shape type="sphere"><float name="radius" value="1"/><float name="wobble" value="3"/><bsdf type="principled"/></shape>
    <shape type="sphere"><bsdf type="diffuse"><texture type="mesh_attribute" name="reflectance"><string name="name" value="vertex_color"/></texture></bsdf></shape>
    <shape type="sphere"><bsdf type="mask"><float name="opacity" value="0.5"/><bsdf type="diffuse"/></bsdf></shape>
    <shape type="sphere"><bsdf type="thindielectric"/></shape>
    <medium type="homogeneous"/>
    <shape type="sphere" colour="red"/>"#,
    ));
    let w = &s.warnings;
    assert_eq!(w.len(), 8, "{w:#?}");
    // Attributes are checked as the file is read, before the elements are interpreted.
    assert_eq!(
        w[0],
        "inline.xml:14:26: <shape type=\"sphere\">: attribute `colour` is not supported here: ignored"
    );
    let w = &w[1..];
    assert_eq!(
        w[0],
        "inline.xml:8:5: <shape type=\"cylinder\">: shape type \"cylinder\" is not supported: skipped"
    );
    assert!(w[1].starts_with("inline.xml:9:90: <bsdf type=\"principled\">: BSDF type \"principled\" is not supported: glint uses a grey diffuse"), "{}", w[1]);
    assert!(
        w[2].starts_with(
            "inline.xml:9:58: <float name=\"wobble\">: parameter not supported in <shape type=\"sphere\">: ignored"
        ),
        "{}",
        w[2]
    );
    assert!(w[3].starts_with("inline.xml:10:47: <texture name=\"reflectance\" type=\"mesh_attribute\">: texture type \"mesh_attribute\" is not supported"), "{}", w[3]);
    assert!(
        w[4].starts_with("inline.xml:11:26: <bsdf type=\"mask\">: opacity masks"),
        "{}",
        w[4]
    );
    assert!(
        w[5].starts_with("inline.xml:12:26: <bsdf type=\"thindielectric\">: thin dielectrics"),
        "{}",
        w[5]
    );
    assert_eq!(w[6], "inline.xml:13:5: <medium type=\"homogeneous\">: participating media are not supported: ignored (glint renders without the medium)");
    assert_eq!(s.scene.objects.len(), 5, "the cylinder is skipped");
}

#[test]
fn errors_name_the_line_and_column() {
    // Malformed XML: roxmltree's position.
    let e = parse_err("<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n</scene>");
    assert_eq!((e.line, e.column), (3, 1), "{e}");
    assert!(e.message.starts_with("malformed XML"), "{e}");
    // A bad number points at its attribute.
    let e = parse_err(&scene("").replace("value=\"40\"", "value=\"forty\""));
    assert_eq!(
        (e.file.as_str(), e.line, e.column, e.field.as_str()),
        ("inline.xml", 4, 27, "<float name=\"fov\">"),
        "{e}"
    );
    assert_eq!(e.message, "expected a number, found \"forty\"");
    let e = parse_err(&scene("").replace("value=\"100\"", "value=\"1e3\""));
    assert_eq!((e.line, e.column), (5, 52), "{e}");
    assert!(e.message.contains("expected an integer"), "{e}");
    // A missing mesh.
    let e = parse_err(&scene(
        r#"    <shape type="ply"><string name="filename" value="missing.ply"/></shape>"#,
    ));
    assert_eq!((e.line, e.column), (8, 23), "{e}");
    assert!(e.message.contains("missing.ply"), "{e}");
    // Not a scene.
    let e = parse_err("<bsdf type=\"diffuse\"/>");
    assert_eq!((e.line, e.column), (1, 1));
    assert!(e.message.contains("expected a <scene> root element"));
    // Wrong property type.
    let e = parse_err(&scene(
        r#"    <shape type="sphere"><string name="radius" value="1"/></shape>"#,
    ));
    assert_eq!((e.line, e.column), (8, 26), "{e}");
    assert!(e.message.contains("expected a <float> for `radius`"), "{e}");
    // Deep BSDF reference cycles stop.
    let e = parse_err(&scene(
        r#"    <bsdf type="twosided" id="a"><ref id="a"/></bsdf>
    <shape type="sphere"><ref id="a"/></shape>"#,
    ));
    assert!(e.message.contains("nested more than"), "{e}");
}

#[test]
fn meshes_with_transforms_flip_and_face_normals() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nf 1//1 2//2 3//3\n",
    )
    .unwrap();
    let main = dir.path().join("m.xml");
    std::fs::write(
        &main,
        scene(
            r#"    <shape type="obj"><string name="filename" value="tri.obj"/><transform name="to_world"><scale value="2"/><translate z="1"/></transform></shape>
    <shape type="obj"><string name="filename" value="tri.obj"/><boolean name="flip_normals" value="true"/><boolean name="face_normals" value="true"/></shape>
    <shape type="cube"><transform name="to_world"><scale value="0.5"/></transform></shape>
    <shape type="disk"/>"#,
        ),
    )
    .unwrap();
    let s = load_mitsuba(&main).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let (lo, hi) = s.scene.objects[0].shape.bounds().unwrap();
    assert_eq!((lo, hi), (Vec3::new(0.0, 0.0, 1.0), Vec3::new(2.0, 2.0, 1.0)));
    let Shape::Mesh(m0) = &s.scene.objects[0].shape else {
        panic!()
    };
    let Shape::Mesh(m1) = &s.scene.objects[1].shape else {
        panic!()
    };
    assert!(m0.has_normals() && !m1.has_normals());
    let t1 = m1.triangles().next().unwrap();
    let n = (t1[1] - t1[0]).cross(t1[2] - t1[0]);
    assert!(n.z < 0.0, "flip_normals reverses the winding");
    assert_eq!(s.scene.objects[2].shape.triangle_count(), 12);
    let (lo, hi) = s.scene.objects[2].shape.bounds().unwrap();
    assert_eq!((lo, hi), (Vec3::splat(-0.5), Vec3::splat(0.5)));
    assert_eq!(s.scene.objects[3].shape.triangle_count(), 128);
}

#[test]
fn peer_adapter_style_xml_loads() {
    // What ../shared/peers/adapters/mitsuba_render.py --dump-xml writes.
    let s = parse(
        r#"<?xml version="1.0" encoding="utf-8"?>
<!-- generated by peers/adapters/mitsuba_render.py -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="8"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="y"/>
        <float name="near_clip" value="0.001"/>
        <float name="far_clip" value="100000"/>
        <transform name="to_world"><matrix value="-1 0 0 0 0 1 0 1 0 0 -1 5 0 0 0 1"/></transform>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="48"/>
            <rfilter type="box">
            </rfilter>
            <string name="pixel_format" value="rgb"/>
            <string name="component_format" value="float32"/>
        </film>
        <sampler type="independent">
            <integer name="sample_count" value="16"/>
        </sampler>
    </sensor>
    <shape type="sphere">
        <point name="center" x="0" y="1" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.8, 0.2, 0.2"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><matrix value="1 0 0 0 0 0 1 2 0 -1 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0, 0, 0"/>
            </bsdf>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="10, 10, 10"/>
        </emitter>
    </shape>
    <emitter type="constant">
        <rgb name="radiance" value="0.1, 0.1, 0.1"/>
    </emitter>
</scene>"#,
    );
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.camera.eye, Vec3::new(0.0, 1.0, 5.0));
    assert_close(s.camera.look_at, Vec3::new(0.0, 1.0, 4.0), 1e-6);
    assert_eq!(s.camera.vfov_degrees, 40.0);
    assert_eq!((s.render.spp, s.render.trace.max_depth), (16, 8));
    assert_eq!(sphere_at(&s, 0), (Vec3::new(0.0, 1.0, 0.0), 0.5));
    assert!(s.scene.objects[0].two_sided);
    let Light::Quad { quad, .. } = s.scene.lights[0].light else {
        panic!()
    };
    // The adapter puts u x v in the third column: here +y.
    assert_close(quad.normal(), Vec3::Y, 1e-6);
    assert_eq!(s.scene.sky, Sky::Constant(Vec3::splat(0.1)));
}

// ---------------------------------------------------------------------------------------
// Robustness: mutated real files never panic (a panic fails the test).

fn real_files() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for dir in [
        "cornell-box-mitsuba3-measured",
        "cornell-box-mitsuba3-measured/fragments",
        "mitsuba3-cbox-spheres",
    ] {
        let Some(d) = shared(dir) else { continue };
        let mut files: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "xml"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            out.push((d.clone(), text));
        }
    }
    out
}

#[derive(Debug, Clone)]
enum Mutation {
    Edit(Edit),
    /// The content of the n-th attribute value replaced.
    Value(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let snippets = prop::sample::select(vec![
        "<",
        ">",
        "\"",
        "/>",
        "$",
        "$spp",
        "<include filename=\"cbox.xml\"/>",
        "<ref id=\"x\"/>",
        "-1",
        "1e309",
        "nan",
        "99999999999",
        "<transform name=\"to_world\"><scale value=\"0\"/></transform>",
        "<shape type=\"cube\"/>",
        "<bsdf type=\"twosided\" id=\"loop\"><ref id=\"loop\"/></bsdf>",
        ":",
        ",",
        "&amp;",
        "&#0;",
        "<!-- ",
        "<default name=\"spp\" value=\"$spp\"/>",
        "<matrix value=\"0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\"/>",
        "<lookat origin=\"0 0 0\" target=\"0 0 0\"/>",
        "<spectrum name=\"radiance\" value=\"900:1, 300:2\"/>",
    ])
    .prop_map(str::to_string);
    let values = prop::sample::select(vec![
        "",
        "0",
        "-0",
        "-1",
        "1e309",
        "nan",
        "inf",
        "1e-45",
        "99999999999",
        "65537",
        "4294967297",
        "abc",
        "1 2",
        "0 0 0",
        "1, 2, 3, 4",
        "400:1, 300:2",
        "500:1",
        "$spp",
        "$",
        "x",
        "y",
        "diagonal",
        "none",
        "Au",
        "bk7",
        "beckmann",
        "twosided",
        "meshes/cbox_floor.obj",
        "../cbox.xml",
        "cbox.xml",
        "fragments/base.xml",
        "area-emitter",
        "white",
        "true",
        "false",
        "-90",
        "1e30",
    ])
    .prop_map(str::to_string);
    prop_oneof![
        3 => (any::<usize>(), values).prop_map(|(i, v)| Mutation::Value(i, v)),
        1 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Edit(Edit::Flip(i, b))),
        1 => any::<usize>().prop_map(|i| Mutation::Edit(Edit::Truncate(i))),
        2 => (any::<usize>(), snippets).prop_map(|(i, s)| Mutation::Edit(Edit::Insert(i, s.into_bytes()))),
        1 => (any::<usize>(), 1usize..64).prop_map(|(i, n)| Mutation::Edit(Edit::Delete(i, n))),
    ]
}

fn apply(text: &str, ms: &[Mutation]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for m in ms {
        match m {
            Mutation::Edit(e) => bytes = common::fuzz::apply(bytes, std::slice::from_ref(e)),
            Mutation::Value(i, v) => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let starts: Vec<usize> = text.match_indices("=\"").map(|(k, _)| k + 2).collect();
                if !starts.is_empty() {
                    let start = starts[i % starts.len()];
                    let end = text[start..].find('"').map_or(text.len(), |e| start + e);
                    bytes = format!("{}{v}{}", &text[..start], &text[end..]).into_bytes();
                }
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn mutated_real_scenes_never_panic(which in any::<usize>(), ms in prop::collection::vec(mutation(), 1..5)) {
        let files = real_files();
        if files.is_empty() {
            return Ok(());
        }
        let (dir, text) = &files[which % files.len()];
        let mutated = apply(text, &ms);
        // Loads or fails with a message; either way no panic and no hang.
        match parse_mitsuba(&mutated, "mutated.xml", dir) {
            Ok(s) => prop_assert!(s.camera.width >= 1),
            Err(e) => prop_assert!(!e.message.is_empty()),
        }
    }
}

/// Not a check: renders `GLINT_MITSUBA_RENDER=scene.xml` with glint's Whitted renderer to
/// `GLINT_MITSUBA_OUT` (a PNG), for comparing by eye with Mitsuba's own image of the scene.
/// `cargo test -p glint-io --test mitsuba render_for_comparison -- --ignored`
#[test]
#[ignore]
fn render_for_comparison() {
    let (Ok(scene), Ok(out)) = (
        std::env::var("GLINT_MITSUBA_RENDER"),
        std::env::var("GLINT_MITSUBA_OUT"),
    ) else {
        println!("set GLINT_MITSUBA_RENDER and GLINT_MITSUBA_OUT");
        return;
    };
    let mut s = load(Path::new(&scene)).unwrap();
    for w in &s.warnings {
        println!("warning: {w}");
    }
    s.scene.build_accel(glint_core::scene::Accel::default());
    let settings = glint_core::render::RenderSettings {
        integrator: Integrator::Whitted,
        ..s.render
    };
    let (film, _) = glint_core::render::render(&s.scene, &s.camera, &settings, &|_| {}).unwrap();
    glint_io::image_out::write_image(
        Path::new(&out),
        film.width,
        film.height,
        &film.pixels,
        s.tonemap,
        s.exposure,
    )
    .unwrap();
}

#[test]
fn parameter_substitution_cannot_blow_up() {
    // 300 attributes of 1 MiB each would be 300 MiB: refused at 256 MiB, not allocated.
    let big = "x".repeat(1 << 20);
    let uses = "<string name=\"s\" value=\"$big\"/>".repeat(300);
    let xml = format!(
        "<scene version=\"3.0.0\"><default name=\"big\" value=\"{big}\"/><shape type=\"cube\">{uses}</shape></scene>"
    );
    let e = parse_err(&xml);
    assert!(e.message.contains("too long after substitution"), "{e}");
}

// ---------------------------------------------------------------------------------------
// Image textures and environment maps, from files written in a temporary directory.
// ---------------------------------------------------------------------------------------

fn write_textures(dir: &Path) {
    // 2 x 2 sRGB colour: the top-left texel is (128, 64, 255).
    image::RgbImage::from_raw(2, 2, vec![128, 64, 255, 0, 0, 0, 10, 20, 30, 255, 255, 255])
        .unwrap()
        .save(dir.join("colour.png"))
        .unwrap();
    // 2 x 1 grey roughness map (linear data).
    image::GrayImage::from_raw(2, 1, vec![51, 102])
        .unwrap()
        .save(dir.join("rough.png"))
        .unwrap();
}

fn load_in(dir: &Path, body: &str) -> Result<SceneFile, SceneError> {
    let path = dir.join("scene.xml");
    std::fs::write(&path, scene(body)).unwrap();
    load_mitsuba(&path)
}

#[test]
fn bitmap_textures_load_once_with_srgb_wrap_and_channel() {
    let dir = tempfile::tempdir().unwrap();
    write_textures(dir.path());
    let s = load_in(
        dir.path(),
        r#"    <texture type="bitmap" id="wood"><string name="filename" value="colour.png"/><string name="filter_type" value="nearest"/></texture>
    <shape type="sphere"><bsdf type="diffuse"><ref name="reflectance" id="wood"/></bsdf></shape>
    <shape type="sphere"><bsdf type="roughplastic"><string name="distribution" value="ggx"/><texture type="bitmap" name="diffuse_reflectance"><string name="filename" value="colour.png"/><string name="wrap_mode" value="clamp"/></texture></bsdf></shape>
    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="./colour.png"/><boolean name="raw" value="true"/><string name="wrap_mode" value="mirror"/></texture></bsdf></shape>
    <shape type="sphere"><bsdf type="roughconductor"><string name="distribution" value="ggx"/><texture type="bitmap" name="alpha"><string name="filename" value="rough.png"/><boolean name="raw" value="true"/></texture></bsdf></shape>
    <shape type="sphere"><bsdf type="roughdielectric"><string name="distribution" value="ggx"/><texture type="bitmap" name="alpha"><string name="filename" value="rough.png"/><boolean name="raw" value="true"/></texture></bsdf></shape>"#,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let image_of = |m: Material| match m {
        Material::Diffuse { albedo } | Material::Plastic { diffuse: albedo, .. } => albedo,
        Material::Conductor { roughness, .. } => roughness,
        m => panic!("{m:?}"),
    };
    let tex = |i: usize| match image_of(material_of(&s, i)) {
        Texture::Image { image, factor, channel } => (image, factor, channel),
        t => panic!("object {i}: {t:?}"),
    };
    let (diffuse, factor, channel) = tex(0);
    assert_eq!((factor, channel), (Vec3::ONE, None));
    assert_eq!((diffuse.width, diffuse.height, diffuse.wrap), (2, 2, Wrap::Repeat));
    // Decoded from sRGB: texel 0 is the file's top-left pixel.
    let want = [srgb_to_linear(128), srgb_to_linear(64), 1.0, 1.0];
    for k in 0..4 {
        assert!(
            (diffuse.texels[0][k] - want[k]).abs() < 1e-6,
            "{:?} vs {want:?}",
            diffuse.texels[0]
        );
    }
    assert!((srgb_to_linear(128) - 0.215861).abs() < 1e-5);
    // The same file and decoding with another wrap mode: same texels, decoded once.
    let (plastic, _, _) = tex(1);
    assert_eq!(plastic.wrap, Wrap::Clamp);
    assert_eq!(plastic.texels, diffuse.texels);
    // raw: no sRGB decoding; a different decoding of the same file.
    let (raw, _, channel) = tex(2);
    assert_eq!((raw.wrap, channel), (Wrap::Mirror, None));
    assert!((raw.texels[0][0] - 128.0 / 255.0).abs() < 1e-6);
    // The conductor's alpha: a scalar texture, the first channel of the grey image.
    let (alpha, factor, channel) = tex(3);
    assert_eq!((factor, channel), (Vec3::ONE, Some(0)));
    assert!((alpha.texels[1][0] - 102.0 / 255.0).abs() < 1e-6);
    // The rough dielectric's alpha is one number: the mean, with a warning.
    let Material::RoughGlass { roughness, .. } = material_of(&s, 4) else {
        panic!()
    };
    assert!((roughness - 153.0 / 510.0).abs() < 1e-6, "{roughness}");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("a texture for `alpha` is not supported")),
        "{:?}",
        s.warnings
    );
    // filter_type is ignored without a word; nothing else warns.
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);

    // Same (file, sRGB) and same wrap: the very same image.
    let s = load_in(
        dir.path(),
        r#"    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="colour.png"/></texture></bsdf></shape>
    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="colour.png"/></texture></bsdf></shape>"#,
    )
    .unwrap();
    let (
        Material::Diffuse {
            albedo: Texture::Image { image: a, .. },
        },
        Material::Diffuse {
            albedo: Texture::Image { image: b, .. },
        },
    ) = (material_of(&s, 0), material_of(&s, 1))
    else {
        panic!()
    };
    assert!(std::sync::Arc::ptr_eq(&a, &b));
}

#[test]
fn missing_texture_and_map_files_name_the_file_and_place() {
    let dir = tempfile::tempdir().unwrap();
    let e = load_in(
        dir.path(),
        r#"    <shape type="sphere"><bsdf type="diffuse"><texture type="bitmap" name="reflectance"><string name="filename" value="nope.png"/></texture></bsdf></shape>"#,
    )
    .unwrap_err();
    assert!(e.file.ends_with("scene.xml"), "{e}");
    assert_eq!((e.line, e.column), (8, 113), "{e}");
    assert!(e.message.contains("nope.png"), "{e}");
    let text = e.to_string();
    assert!(text.contains("scene.xml:8:113:"), "{text}");
    let e = load_in(
        dir.path(),
        r#"    <emitter type="envmap"><string name="filename" value="nosky.hdr"/></emitter>"#,
    )
    .unwrap_err();
    assert_eq!((e.line, e.column), (8, 52), "{e}");
    assert!(e.message.contains("nosky.hdr"), "{e}");
}

#[test]
fn envmap_emitter_places_the_map_by_to_world() {
    let dir = tempfile::tempdir().unwrap();
    // 16 x 8: texel (3, 2) is at phi = 2 pi 3.5 / 16 = 78.75 degrees, theta = pi 2 / 7
    // (Mitsuba's rows run pole to pole): (sin phi sin theta, cos theta, -cos phi sin theta).
    write_hdr(&dir.path().join("env.hdr"), 16, 8, 0.0, Some((3, 2, 100.0)));
    let (phi, theta) = (78.75f32.to_radians(), std::f32::consts::PI * 2.0 / 7.0);
    let local = Vec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin());
    for (to_world, world_from_local) in [
        ("", glam::Mat3::IDENTITY),
        (
            r#"<transform name="to_world"><rotate x="1" angle="90"/></transform>"#,
            glam::Mat3::from_rotation_x(90f32.to_radians()),
        ),
    ] {
        let s = load_in(
            dir.path(),
            &format!(r#"    <emitter type="envmap"><string name="filename" value="env.hdr"/><float name="scale" value="2"/>{to_world}</emitter>"#),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        let Sky::Map(env) = &s.scene.sky else {
            panic!("{:?}", s.scene.sky)
        };
        assert_eq!((env.map.width, env.map.height, env.map.scale()), (16, 8, 2.0));
        assert!((env.map.texel_direction(3, 2) - local).length() < 1e-5);
        let want = world_from_local * local;
        let peak = s.scene.sky.radiance(want);
        assert!((peak - Vec3::splat(200.0)).abs().max_element() < 2.0, "{peak}");
        let got = brightest_direction(&s.scene.sky);
        assert!(got.dot(want) > 2f32.to_radians().cos(), "{got} vs {want}");
    }
    // A constant emitter besides the map is dropped, with a warning.
    let s = load_in(
        dir.path(),
        r#"    <emitter type="envmap"><string name="filename" value="env.hdr"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="1 1 1"/></emitter>"#,
    )
    .unwrap();
    assert!(matches!(s.scene.sky, Sky::Map(_)));
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].contains("the map alone"), "{}", s.warnings[0]);
}

#[test]
fn shared_hdri_as_a_mitsuba_envmap() {
    let Some(hdr) = shared("hdri-royal-esplanade-1k/royal_esplanade_1k.hdr") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let body = format!(
        r#"    <emitter type="envmap"><string name="filename" value="{}"/></emitter>"#,
        hdr.display()
    );
    let s = load_in(dir.path(), &body).unwrap_or_else(|e| panic!("{e}"));
    let Sky::Map(env) = &s.scene.sky else { panic!() };
    assert_eq!((env.map.width, env.map.height), (1024, 512));
    // The sun is near the zenith (row < 40 of 512): high above the horizon, +Y up.
    assert!(brightest_direction(&s.scene.sky).y > 0.9);
}

#[test]
fn unknown_plugin_types_are_errors_even_when_nothing_references_them() {
    // A declaration at the top level that no shape uses: Mitsuba 3 instantiates it anyway
    // and stops ("Plugin not found"), and so does glint.
    let e = parse_err(&scene(
        r#"    <bsdf type="difuse" id="unused"><rgb name="reflectance" value="0.5"/></bsdf>
    <shape type="sphere"/>"#,
    ));
    assert_eq!((e.file.as_str(), e.line, e.column), ("inline.xml", 8, 11), "{e}");
    assert_eq!(e.field, "<bsdf type=\"difuse\" id=\"unused\">");
    assert!(e.message.starts_with("unknown bsdf plugin \"difuse\""), "{e}");
    assert!(
        e.message.contains("roughplastic") && e.message.contains("did you mean \"diffuse\"?"),
        "{e}"
    );

    let e = parse_err(&scene(
        r#"    <shape type="sphere"/>
    <emitter type="sunlight"/>"#,
    ));
    assert_eq!((e.line, e.column), (9, 14), "{e}");
    assert!(
        e.message.starts_with("unknown emitter plugin \"sunlight\"") && e.message.contains("envmap"),
        "{e}"
    );

    // Nested, inside a shape.
    let e = parse_err(&scene(r#"    <shape type="sphere"><emitter type="areaa"/></shape>"#));
    assert!(e.message.contains("did you mean \"area\"?"), "{e}");
    let e = parse_err(&scene(r#"    <shape type="teapot"/>"#));
    assert!(
        e.message.starts_with("unknown shape plugin \"teapot\"") && e.message.contains("rectangle"),
        "{e}"
    );
}

#[test]
fn plugins_mitsuba_knows_but_glint_does_not_render_are_warnings() {
    let s = parse(&scene(
        r#"    <shape type="sphere"><bsdf type="hair"/></shape>
    <emitter type="projector"/>"#,
    ));
    assert_eq!(s.scene.objects.len(), 1);
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("BSDF type \"hair\" is not supported")),
        "{:?}",
        s.warnings
    );
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("emitter type \"projector\" is not supported")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn every_sensor_is_a_camera_to_choose() {
    let xml = r#"<scene version="3.0.0"><integrator type="path"/>
    <sensor type="perspective"><float name="fov" value="40"/>
        <film type="hdrfilm"><integer name="width" value="100"/><integer name="height" value="50"/></film>
        <sampler type="independent"><integer name="sample_count" value="8"/></sampler></sensor>
    <sensor type="perspective" id="top"><float name="fov" value="60"/>
        <transform name="to_world"><lookat origin="0, 10, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
        <film type="hdrfilm"><integer name="width" value="30"/><integer name="height" value="30"/></film>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler></sensor>
    <sensor type="orthographic" id="flat"/>
    <shape type="sphere"/></scene>"#;
    let mut s = parse(xml);
    let names: Vec<&str> = s.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["sensor 0", "top"], "the orthographic sensor is left out");
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("orthographic") && w.contains("leaves this sensor out")),
        "{:?}",
        s.warnings
    );
    assert_eq!((s.camera.width, s.camera.height, s.render.spp), (100, 50, 8));
    s.select_camera("top").unwrap();
    assert_eq!(s.camera.eye, Vec3::new(0.0, 10.0, 0.0));
    assert_eq!((s.camera.width, s.camera.height), (30, 30), "the sensor's own film");
    assert_eq!(s.render.spp, 8, "the first sensor's sampler sets the render");
    assert!(s.select_camera("flat").unwrap_err().contains("0 'sensor 0', 1 'top'"));
}
