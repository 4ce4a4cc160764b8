//! The scene file format: the example scenes load, defaults and overrides are read, and
//! every kind of mistake is reported at the right line, column and field.

use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_core::Vec3;
use glint_io::image_out::ToneMap;
use glint_io::scene_file::{load_scene, parse_scene, showcase, SHOWCASE_TOML};
use std::path::{Path, PathBuf};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn example_scenes() -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("scenes/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    paths
}

mod common;
use common::toml::{err, parse};

/// [`common::toml::assert_err_at`] with the line and column apart.
#[track_caller]
fn assert_err(src: &str, line: usize, column: usize, field: &str, message: &str) {
    common::toml::assert_err_at(src, (line, column), field, message);
}

const CAMERA: &str = "[camera]\neye = [0, 1, 5]\nlook_at = [0, 0, 0]\n";

// ---- The example scenes ----

#[test]
fn every_example_scene_loads() {
    let paths = example_scenes();
    let names: Vec<String> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for expected in [
        "showcase.toml",
        "worked-example.toml",
        "acne.toml",
        "cornell.toml",
        "instancing.toml",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "scenes/{expected} is missing: {names:?}"
        );
    }
    for path in &paths {
        let s = load_scene(path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!s.scene.objects.is_empty(), "{}: no objects", path.display());
        assert!(
            !s.scene.lights.is_empty() || !s.scene.sky.is_black(),
            "{}: no lights",
            path.display()
        );
        // The camera looks at something: the centre ray hits an object.
        let ray = s.camera.ray(s.camera.width as f32 / 2.0, s.camera.height as f32 / 2.0);
        assert!(
            s.scene.intersect(&ray, 0.0, f32::INFINITY).is_some(),
            "{}: the centre ray hits nothing",
            path.display()
        );
    }
}

#[test]
fn showcase_has_the_expected_content() {
    let s = showcase();
    assert_eq!(parse_scene(SHOWCASE_TOML, "x").unwrap(), s);
    // 4 user materials + the lamp's emitter material.
    assert_eq!(s.scene.materials.len(), 5);
    // ground, 3 spheres, and the lamp's visible sphere.
    assert_eq!(s.scene.objects.len(), 5);
    assert_eq!(s.scene.lights.len(), 2);
    assert_eq!((s.camera.width, s.camera.height), (800, 450));
    assert_eq!(s.tonemap, ToneMap::Aces);
    assert!(s.render.trace.light_samples >= 4);
    assert!((16..=32).contains(&s.render.spp));
    assert!(matches!(s.scene.sky, Sky::Gradient { .. }));
    let kinds: Vec<&str> = s.scene.materials.iter().map(|m| m.kind()).collect();
    for k in ["diffuse", "mirror", "glass", "emissive"] {
        assert!(kinds.contains(&k), "{k} missing from {kinds:?}");
    }
    assert!(s.scene.materials.iter().any(|m| matches!(
        m,
        Material::Diffuse {
            albedo: Texture::Checker { .. }
        }
    )));
    assert!(matches!(s.scene.lights[0].light, Light::Sphere { .. }));
    assert!(s.scene.lights[0].object.is_some());
    assert_eq!(s.scene.objects[0].name, "ground");
    assert_eq!(s.render.threads, 0);
}

#[test]
fn worked_example_centre_pixel_is_the_textbook_ray() {
    let s = load_scene(&scenes_dir().join("worked-example.toml")).unwrap();
    assert_eq!(s.render.spp, 1);
    let ray = s.camera.ray(320.5, 180.5);
    assert!((ray.dir - Vec3::X).length() < 1e-6, "{:?}", ray.dir);
    let hit = s.scene.intersect(&ray, 0.0, f32::INFINITY).unwrap();
    assert!((hit.surface.t - 2.0).abs() < 1e-5);
    assert!(matches!(s.scene.lights[0].light, Light::Point { .. }));
}

#[test]
fn cornell_box_light_faces_down() {
    let s = load_scene(&scenes_dir().join("cornell.toml")).unwrap();
    let Light::Quad { quad, .. } = s.scene.lights[0].light else {
        panic!("expected a quad light")
    };
    assert!(quad.normal().y < -0.99);
    assert_eq!(
        s.scene
            .objects
            .iter()
            .filter(|o| matches!(o.shape, Shape::Quad(_)))
            .count(),
        6,
        "5 walls + the light"
    );
}

// ---- Defaults and overrides ----

#[test]
fn defaults_are_applied() {
    let s = parse(CAMERA);
    assert_eq!((s.camera.width, s.camera.height), (640, 360));
    assert_eq!(s.camera.vfov_degrees, 40.0);
    assert_eq!(s.camera.up, Vec3::Y);
    assert_eq!(s.render.spp, 16);
    assert_eq!(s.render.seed, 0);
    assert_eq!(s.render.threads, 0);
    assert_eq!(s.render.integrator, Integrator::Whitted);
    assert_eq!(s.render.trace.max_depth, 8);
    assert_eq!(s.render.trace.ray_epsilon, 1e-6);
    assert_eq!(s.render.trace.light_samples, 1);
    assert_eq!(s.tonemap, ToneMap::Clamp);
    assert_eq!(s.exposure, 0.0);
    assert_eq!(s.scene.sky, Sky::Constant(Vec3::ZERO));
    assert_eq!(s.scene.ambient, Vec3::ZERO);
    assert!(s.scene.objects.is_empty() && s.scene.lights.is_empty() && s.scene.materials.is_empty());
}

#[test]
fn every_render_field_is_read() {
    let s = parse(&format!(
        "ambient = 0.25\n{CAMERA}up = [0, 0, 1]\nfov = 55\n[render]\nwidth = 33\nheight = 17\nspp = 3\nmax_depth = 2\nseed = 99\n\
         integrator = \"normals\"\nray_epsilon = 0\nlight_samples = 7\ntonemap = \"reinhard\"\nexposure = -1.5\n"
    ));
    assert_eq!((s.camera.width, s.camera.height), (33, 17));
    assert_eq!(s.camera.vfov_degrees, 55.0);
    assert_eq!(s.camera.up, Vec3::Z);
    assert_eq!(s.render.spp, 3);
    assert_eq!(s.render.trace.max_depth, 2);
    assert_eq!(s.render.seed, 99);
    assert_eq!(s.render.integrator, Integrator::Normals);
    assert_eq!(s.render.trace.ray_epsilon, 0.0);
    assert_eq!(s.render.trace.light_samples, 7);
    assert_eq!(s.tonemap, ToneMap::Reinhard);
    assert_eq!(s.exposure, -1.5);
    assert_eq!(s.scene.ambient, Vec3::splat(0.25));
    let depth = parse(&format!(
        "{CAMERA}[render]\nintegrator = \"depth\"\ntonemap = \"aces\"\n"
    ));
    assert_eq!(
        (depth.render.integrator, depth.tonemap),
        (Integrator::Depth, ToneMap::Aces)
    );
}

#[test]
fn materials_shapes_lights_and_their_defaults() {
    let s = parse(&format!(
        "{CAMERA}[sky]\ntype = \"gradient\"\nhorizon = 1\nzenith = [0, 0, 1]\n\
         [materials.d]\ntype = \"diffuse\"\n[materials.c]\ntype = \"diffuse\"\nchecker = {{ a = 1, b = 0 }}\n\
         [materials.m]\ntype = \"mirror\"\n[materials.g]\ntype = \"glass\"\n[materials.e]\ntype = \"emissive\"\nradiance = [1, 2, 3]\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 2\nmaterial = \"g\"\n\
         [[shapes]]\ntype = \"quad\"\ncorner = [0, 0, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\nmaterial = \"c\"\nname = \"card\"\n\
         [[shapes]]\ntype = \"plane\"\npoint = [0, -1, 0]\nnormal = [0, 5, 0]\nmaterial = \"d\"\n\
         [[lights]]\ntype = \"point\"\nposition = [1, 2, 3]\nintensity = 4\n\
         [[lights]]\ntype = \"directional\"\ndirection = [0, -2, 0]\nirradiance = 1\n\
         [[lights]]\ntype = \"sphere\"\ncenter = [0, 9, 0]\nradius = 0.5\nradiance = 3\nname = \"sun\"\n\
         [[lights]]\ntype = \"quad\"\ncorner = [0, 5, 0]\nu = [1, 0, 0]\nv = [0, 0, 1]\nradiance = 2\n"
    ));
    assert_eq!(
        s.scene.sky,
        Sky::Gradient {
            horizon: Vec3::ONE,
            zenith: Vec3::Z,
            ground: Vec3::splat(0.5)
        }
    );
    let m = &s.scene.materials;
    assert_eq!(
        m[0],
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.8))
        }
    );
    assert_eq!(
        m[1],
        Material::Diffuse {
            albedo: Texture::Checker {
                a: Vec3::ONE,
                b: Vec3::ZERO,
                scale: 1.0
            }
        }
    );
    assert_eq!(m[2], Material::Mirror { tint: Vec3::ONE });
    assert_eq!(
        m[3],
        Material::Glass {
            ior: 1.5,
            tint: Vec3::ONE
        }
    );
    assert_eq!(
        m[4],
        Material::Emissive {
            radiance: Vec3::new(1.0, 2.0, 3.0)
        }
    );
    assert_eq!(&s.scene.material_names[..5], ["d", "c", "m", "g", "e"]);
    let o = &s.scene.objects;
    assert_eq!((o[0].name.as_str(), o[0].material), ("sphere #0", 3));
    assert_eq!((o[1].name.as_str(), o[1].material), ("card", 1));
    let Shape::Plane(p) = o[2].shape else { panic!() };
    assert_eq!(p.normal, Vec3::Y);
    let l = &s.scene.lights;
    assert_eq!(l.len(), 4);
    assert_eq!(l[0].name, "point light #0");
    assert_eq!(
        l[1].light,
        Light::Directional {
            direction: -Vec3::Y,
            irradiance: Vec3::ONE
        }
    );
    assert_eq!(l[2].name, "sun");
    // Area lights add their visible emitters after the shapes.
    assert_eq!(o.len(), 5);
    assert_eq!(o[3].light, Some(2));
}

#[test]
fn inline_arrays_of_tables_are_accepted() {
    let s = parse(&format!(
        "shapes = [{{ type = \"sphere\", center = [0, 0, 0], radius = 1, material = \"w\" }}]\n\
         [materials]\nw = {{ type = \"diffuse\", albedo = 0.5 }}\n{CAMERA}"
    ));
    assert_eq!(s.scene.objects.len(), 1);
}

#[test]
fn load_scene_reports_io_errors() {
    let e = load_scene(Path::new("/definitely/not/here.toml")).unwrap_err();
    assert_eq!((e.line, e.column, e.field.as_str()), (0, 0, ""));
    assert!(e.message.contains("cannot read"), "{e}");
    assert_eq!(e.to_string(), format!("/definitely/not/here.toml: {}", e.message));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.toml");
    std::fs::write(&path, CAMERA).unwrap();
    assert!(load_scene(&path).is_ok());
}

// ---- Errors ----

#[test]
fn display_format() {
    let e = err(&format!("{CAMERA}[render]\nspp = \"many\"\n"));
    assert_eq!(
        e.to_string(),
        "test.toml:5:7: render.spp: expected an integer from 1 to 1000000, found a string \"many\""
    );
}

#[test]
fn syntax_error() {
    let e = err("[camera]\neye = [0, 1, 5\nlook_at = [0, 0, 0]\n");
    assert_eq!(e.field, "");
    assert!(e.message.contains("TOML syntax error"), "{e}");
    assert_eq!(e.line, 3, "{e}");
    let e = err("[camera\n");
    assert_eq!((e.line, e.column), (1, 8), "{e}");
    let e = err("a = 1\na = 2\n");
    assert_eq!((e.line, e.column), (2, 1), "{e}");
    assert!(e.message.contains("duplicate key"), "{e}");
}

#[test]
fn unknown_top_level_table() {
    // Points at the header of the unknown table.
    assert_err(
        &format!("{CAMERA}[rendr]\nspp = 4\n"),
        4,
        1,
        "rendr",
        "did you mean `render`?",
    );
    assert_err(&format!("{CAMERA}[extras]\n"), 4, 1, "extras", "`camera`, `render`");
    assert_err(
        &format!("{CAMERA}[[shape]]\ntype = \"sphere\"\n"),
        4,
        1,
        "shape",
        "did you mean `shapes`?",
    );
    // A key at the top level: the key itself.
    assert_err(
        &format!("ambeint = 1\n{CAMERA}"),
        1,
        1,
        "ambeint",
        "did you mean `ambient`?",
    );
    // A sub-table where none belongs.
    let src = format!("{CAMERA}[materials.g]\ntype = \"glass\"\n[materials.g.checker]\na = 1\n");
    assert_err(&src, 6, 1, "materials.g.checker", "unknown field `checker`");
}

#[test]
fn unknown_field_with_suggestion() {
    let src = format!("{CAMERA}[materials.w]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradiu = 1\nmaterial = \"w\"\n");
    assert_err(
        &src,
        9,
        1,
        "shapes[0].radiu",
        "unknown field `radiu` in a sphere (shapes[0]); did you mean `radius`?",
    );
    // Without a close match, the valid fields are listed.
    let src = format!("{CAMERA}[materials.glass]\ntype = \"glass\"\nbanana = 1\n");
    assert_err(
        &src,
        6,
        1,
        "materials.glass.banana",
        "the valid fields are `type`, `ior`, `tint`",
    );
    assert_err(
        &format!("{CAMERA}fob = 30\n"),
        4,
        1,
        "camera.fob",
        "did you mean `fov`?",
    );
}

#[test]
fn wrong_type() {
    let src = format!("{CAMERA}[materials.w]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = \"big\"\nmaterial = \"w\"\n");
    assert_err(
        &src,
        9,
        10,
        "shapes[0].radius",
        "expected a positive number, found a string \"big\"",
    );
    assert_err(
        "[camera]\neye = [0, 1]\nlook_at = [0, 0, 0]\n",
        2,
        7,
        "camera.eye",
        "expected an array of 3 numbers [x, y, z], found an array of 2 elements",
    );
    assert_err(
        "[camera]\neye = [0, true, 1]\nlook_at = [0, 0, 0]\n",
        2,
        11,
        "camera.eye[1]",
        "found a boolean true",
    );
    assert_err(
        &format!("{CAMERA}[render]\nwidth = 640.5\n"),
        5,
        9,
        "render.width",
        "expected an integer from 1 to 65536, found 640.5",
    );
    assert_err(
        &format!("{CAMERA}[[render]]\n"),
        4,
        1,
        "render",
        "expected a table, found an array of tables",
    );
}

#[test]
fn missing_required_field() {
    // Points at the [[shapes]] header of the element missing the field.
    let src = format!("{CAMERA}[materials.w]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = \"w\"\n");
    assert_err(&src, 6, 1, "shapes[0].radius", "missing required field `radius`");
    assert_err(
        "[camera]\neye = [0, 0, 0]\n",
        1,
        1,
        "camera.look_at",
        "missing required field `look_at`",
    );
    assert_err("ambient = 1\n", 1, 1, "camera", "missing required field `camera`");
    assert_err(
        &format!("{CAMERA}[materials.e]\ntype = \"emissive\"\n"),
        4,
        1,
        "materials.e.radiance",
        "missing required field `radiance`",
    );
}

#[test]
fn unknown_material_reference() {
    let src = format!(
        "{CAMERA}[materials.glass]\ntype = \"glass\"\n[materials.floor]\ntype = \"diffuse\"\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"glas\"\n"
    );
    assert_err(
        &src,
        12,
        12,
        "shapes[0].material",
        "unknown material \"glas\": did you mean `glass`? the defined materials are `glass`, `floor`",
    );
    let src =
        format!("{CAMERA}[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmaterial = \"x\"\n");
    assert_err(&src, 8, 12, "shapes[0].material", "no materials are defined");
}

#[test]
fn unknown_shape_type() {
    let src = format!("{CAMERA}[[shapes]]\ntype = \"cube\"\n");
    assert_err(
        &src,
        5,
        8,
        "shapes[0].type",
        "unknown shape type \"cube\": expected one of \"sphere\", \"quad\", \"plane\"",
    );
    let src = format!("{CAMERA}[[shapes]]\ntype = \"spere\"\n");
    assert_err(&src, 5, 8, "shapes[0].type", "did you mean \"sphere\"?");
    let src = format!("{CAMERA}[[lights]]\ntype = \"laser\"\n");
    assert_err(&src, 5, 8, "lights[0].type", "unknown light type \"laser\"");
    assert_err(
        &format!("{CAMERA}[[shapes]]\nradius = 1\n"),
        4,
        1,
        "shapes[0].type",
        "missing required field `type`",
    );
}

#[test]
fn negative_radius() {
    let src = format!("{CAMERA}[materials.w]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\nmaterial = \"w\"\n");
    assert_err(&src, 9, 10, "shapes[0].radius", "expected a positive number, found -1");
    let src = format!("{CAMERA}[[lights]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0\nradiance = 1\n");
    assert_err(&src, 7, 10, "lights[0].radius", "expected a positive number, found 0");
}

#[test]
fn degenerate_quad_and_plane() {
    let quad = |u: &str, v: &str| {
        format!("{CAMERA}[materials.w]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"quad\"\ncorner = [0, 0, 0]\nu = {u}\nv = {v}\nmaterial = \"w\"\n")
    };
    assert_err(
        &quad("[1, 0, 0]", "[2, 0, 0]"),
        10,
        5,
        "shapes[0].v",
        "the quad is degenerate",
    );
    assert_err(
        &quad("[0, 0, 0]", "[0, 1, 0]"),
        9,
        5,
        "shapes[0].u",
        "expected a non-zero vector",
    );
    let src = format!(
        "{CAMERA}[[lights]]\ntype = \"quad\"\ncorner = [0, 0, 0]\nu = [0, 1, 0]\nv = [0, -3, 0]\nradiance = 1\n"
    );
    assert_err(&src, 8, 5, "lights[0].v", "the quad is degenerate");
    let src = format!("{CAMERA}[materials.w]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\nmaterial = \"w\"\n");
    assert_err(&src, 9, 10, "shapes[0].normal", "expected a non-zero vector");
    let src = format!("{CAMERA}[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\nirradiance = 1\n");
    assert_err(&src, 6, 13, "lights[0].direction", "expected a non-zero vector");
}

#[test]
fn bad_cameras() {
    assert_err(
        "[camera]\neye = [1, 2, 3]\nlook_at = [1, 2, 3]\n",
        3,
        11,
        "camera.look_at",
        "different from the eye",
    );
    assert_err(
        "[camera]\neye = [0, 5, 0]\nlook_at = [0, 0, 0]\n",
        1,
        1,
        "camera.up",
        "parallel to the viewing direction",
    );
    assert_err(
        "[camera]\neye = [0, 5, 0]\nlook_at = [0, 0, 0]\nup = [0, 2, 0]\n",
        4,
        6,
        "camera.up",
        "parallel",
    );
    assert_err(&format!("{CAMERA}fov = 180\n"), 4, 7, "camera.fov", "less than 180");
    assert_err(&format!("{CAMERA}fov = 0\n"), 4, 7, "camera.fov", "greater than 0");
}

#[test]
fn infinities_and_nans_are_rejected() {
    assert_err(
        "[camera]\neye = [0, inf, 5]\nlook_at = [0, 0, 0]\n",
        2,
        11,
        "camera.eye[1]",
        "found inf (numbers must be finite)",
    );
    assert_err(
        &format!("{CAMERA}fov = nan\n"),
        4,
        7,
        "camera.fov",
        "found nan (numbers must be finite)",
    );
    assert_err(
        &format!("ambient = -inf\n{CAMERA}"),
        1,
        11,
        "ambient",
        "numbers must be finite",
    );
    assert_err(
        &format!("{CAMERA}[render]\nexposure = +nan\n"),
        5,
        12,
        "render.exposure",
        "numbers must be finite",
    );
    // Finite in f64 but not in f32.
    assert_err(
        "[camera]\neye = [0, 1e39, 5]\nlook_at = [0, 0, 0]\n",
        2,
        11,
        "camera.eye[1]",
        "too large for 32-bit floats",
    );
}

#[test]
fn out_of_range_render_settings() {
    let r = |body: &str| format!("{CAMERA}[render]\n{body}\n");
    assert_err(
        &r("width = 1000000000000"),
        5,
        9,
        "render.width",
        "expected an integer from 1 to 65536, found 1000000000000",
    );
    assert_err(&r("height = 0"), 5, 10, "render.height", "from 1 to 65536");
    assert_err(
        &r("width = 65536\nheight = 65536"),
        6,
        10,
        "render.height",
        "the image is too large",
    );
    assert_err(&r("spp = 0"), 5, 7, "render.spp", "from 1 to 1000000");
    assert_err(&r("spp = 1000001"), 5, 7, "render.spp", "from 1 to 1000000");
    assert_err(&r("max_depth = 0"), 5, 13, "render.max_depth", "from 1 to 1024");
    assert_err(
        &r("light_samples = 5000"),
        5,
        17,
        "render.light_samples",
        "from 1 to 4096",
    );
    assert_err(&r("seed = -1"), 5, 8, "render.seed", "an integer of at least 0");
    assert_err(&r("ray_epsilon = -0.1"), 5, 15, "render.ray_epsilon", "from 0 to 1");
    assert_err(&r("exposure = 100"), 5, 12, "render.exposure", "from -64 to 64");
    assert_err(
        &r("integrator = \"bidir\""),
        5,
        14,
        "render.integrator",
        "expected one of \"whitted\", \"path\", \"normals\", \"depth\"",
    );
    assert_err(
        &r("tonemap = \"filmic\""),
        5,
        11,
        "render.tonemap",
        "expected one of \"clamp\", \"reinhard\", \"aces\"",
    );
    assert_err(
        &r("tonemap = \"acse\""),
        5,
        11,
        "render.tonemap",
        "did you mean \"aces\"?",
    );
}

#[test]
fn bad_materials_and_colours() {
    let m = |body: &str| format!("{CAMERA}[materials.x]\n{body}\n");
    assert_err(
        &m("type = \"glass\"\nior = 0"),
        6,
        7,
        "materials.x.ior",
        "expected a positive index of refraction, found 0",
    );
    assert_err(
        &m("type = \"mirror\"\ntint = [1, -0.5, 1]"),
        6,
        12,
        "materials.x.tint[1]",
        "expected a non-negative number, found -0.5",
    );
    assert_err(
        &m("type = \"mirror\"\ntint = \"red\""),
        6,
        8,
        "materials.x.tint",
        "expected a colour: [r, g, b] or a single number, found a string \"red\"",
    );
    assert_err(
        &m("type = \"diffuse\"\nalbedo = 1\nchecker = { a = 1, b = 0 }"),
        7,
        11,
        "materials.x.checker",
        "either `albedo` or `checker`",
    );
    assert_err(
        &m("type = \"diffuse\"\nchecker = { a = 1, b = 0, scale = 0 }"),
        6,
        35,
        "materials.x.checker.scale",
        "positive",
    );
    assert_err(
        &m("type = \"diffuse\"\nchecker = { a = 1 }"),
        6,
        11,
        "materials.x.checker.b",
        "missing required field `b`",
    );
    assert_err(
        &m("type = \"velvet\""),
        5,
        8,
        "materials.x.type",
        "unknown material type \"velvet\"",
    );
    assert_err(
        &format!("{CAMERA}[materials]\nx = 3\n"),
        5,
        5,
        "materials.x",
        "expected a table, found 3",
    );
    assert_err(
        &format!("{CAMERA}[sky]\ntype = \"constant\"\ncolour = 1\n"),
        6,
        1,
        "sky.colour",
        "did you mean `color`?",
    );
}

#[test]
fn errors_point_into_later_elements() {
    // The second [[shapes]] element is the bad one: index 1, its own line.
    let src = format!(
        "{CAMERA}[materials.w]\ntype = \"diffuse\"\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"w\"\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0]\nradius = 1\nmaterial = \"w\"\n"
    );
    assert_err(&src, 13, 10, "shapes[1].center", "array of 3 numbers");
}

#[test]
fn columns_count_characters_not_bytes() {
    // "é" is two bytes in UTF-8 but one column.
    let src = format!("{CAMERA}[materials.\"é\"]\ntype = \"mirror\"\ntint = \"x\"\n");
    assert_err(&src, 6, 8, "materials.\"é\".tint", "expected a colour");
}

// ---- Robustness ----

mod robustness {
    use super::*;
    use proptest::prelude::*;

    #[derive(Clone, Debug)]
    enum Edit {
        Delete(usize),
        Insert(usize, u8),
        Replace(usize, u8),
        Truncate(usize),
    }

    /// Bytes that TOML cares about, so that mutations often stay parseable and reach the
    /// scene reader rather than stopping at the syntax check.
    const INTERESTING: &[u8] = b"[]{}=\",.#\n -+0123456789eEinfa_xyz\\'\t\xc3\xa9";

    fn edit() -> impl Strategy<Value = Edit> {
        let byte = prop_oneof![prop::sample::select(INTERESTING.to_vec()), any::<u8>()];
        prop_oneof![
            3 => any::<usize>().prop_map(Edit::Delete),
            3 => (any::<usize>(), byte.clone()).prop_map(|(i, b)| Edit::Insert(i, b)),
            3 => (any::<usize>(), byte).prop_map(|(i, b)| Edit::Replace(i, b)),
            1 => any::<usize>().prop_map(Edit::Truncate),
        ]
    }

    fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
        for e in edits {
            let n = bytes.len();
            match *e {
                Edit::Delete(i) if n > 0 => {
                    bytes.remove(i % n);
                }
                Edit::Insert(i, b) => bytes.insert(i % (n + 1), b),
                Edit::Replace(i, b) if n > 0 => bytes[i % n] = b,
                Edit::Truncate(i) => bytes.truncate(i % (n + 1)),
                _ => {}
            }
        }
        bytes
    }

    fn sources() -> Vec<(String, Vec<u8>)> {
        example_scenes()
            .into_iter()
            .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
            .collect()
    }

    proptest! {
        // 500 cases x 5 example scenes = 2500 mutated files.
        #![proptest_config(ProptestConfig { cases: 500, failure_persistence: None, ..ProptestConfig::default() })]
        #[test]
        fn mutated_scenes_never_panic(edits in prop::collection::vec(edit(), 1..8)) {
            for (name, bytes) in sources() {
                let mutated = apply(bytes, &edits);
                // Invalid UTF-8 is the reader's problem (load_scene); parse what is text.
                let text = String::from_utf8_lossy(&mutated);
                match parse_scene(&text, &name) {
                    Ok(s) => prop_assert!(s.camera.width >= 1),
                    Err(e) => {
                        prop_assert!(!e.message.is_empty());
                        prop_assert!(e.line >= 1 && e.column >= 1, "{}", e);
                        prop_assert!(e.line <= text.lines().count() + 1, "{}", e);
                    }
                }
            }
        }
    }
}
