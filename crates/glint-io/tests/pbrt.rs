//! The pbrt-v4 loader: the shipped scenes, each directive on small snippets, errors with
//! their positions, and robustness against mangled input.

use glam::Vec3;
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_io::pbrt::{load_pbrt, parse_pbrt, vertical_fov};
use glint_io::scene_file::{SceneError, SceneFile};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

mod common;
use common::fuzz::{apply_text, Edit};
use common::images::{brightest_direction, srgb_to_linear, write_hdr};
use common::shared_scene as shared;

/// A camera whose transform flips handedness (as Bitterli's exports do), so that glint
/// needs no world reflection and the geometry stays where the snippets put it.
const HEAD: &str = "Scale -1 1 1 Camera \"perspective\" \"float fov\" 45\nWorldBegin\n";

fn parse(src: &str) -> Result<SceneFile, SceneError> {
    parse_pbrt(src, "t.pbrt", Path::new("."))
}

fn ok(src: &str) -> SceneFile {
    parse(src).unwrap_or_else(|e| panic!("{e}"))
}

fn world(body: &str) -> SceneFile {
    ok(&format!("{HEAD}{body}"))
}

fn err(src: &str) -> SceneError {
    match parse(src) {
        Ok(_) => panic!("expected an error for {src:?}"),
        Err(e) => e,
    }
}

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

/// The centres of the scene's objects, every one a sphere.
fn sphere_centres(sf: &SceneFile) -> Vec<Vec3> {
    let centre = |o: &glint_core::scene::Object| match &o.shape {
        Shape::Sphere(s) => s.center,
        other => panic!("expected a sphere, found {other:?}"),
    };
    sf.scene.objects.iter().map(centre).collect()
}

fn triangles(sf: &SceneFile) -> usize {
    sf.scene.objects.iter().map(|o| o.shape.triangle_count()).sum()
}

/// The scene `rel` of ../shared, loaded and checked to hold (objects, triangles, lights);
/// None (the test skips, as `shared` records) without ../shared.
fn shared_scene(rel: &str, counts: (usize, usize, usize)) -> Option<SceneFile> {
    let sf = load_pbrt(&shared(rel)?).unwrap_or_else(|e| panic!("{e}"));
    let got = (sf.scene.objects.len(), triangles(&sf), sf.scene.lights.len());
    assert_eq!(got, counts, "{rel}: objects, triangles, lights");
    Some(sf)
}

#[test]
fn pbrt_cornell_box_loads() {
    // 8 trianglemesh shapes, 36 triangles, one area light (the quad at y = 1.98).
    let Some(sf) = shared_scene("pbrt-v4-cornell-box/scene-v4.pbrt", (8, 36, 1)) else {
        return;
    };
    let light = &sf.scene.lights[0];
    let Light::Mesh(m) = &light.light else {
        panic!("{:?}", light.light)
    };
    assert_eq!(m.radiance, Vec3::new(17.0, 12.0, 4.0));
    assert!(!m.two_sided);
    assert!((m.area() - 0.47 * 0.38).abs() < 1e-4, "{}", m.area());
    let (lo, hi) = sf.scene.bounds().unwrap();
    assert!(
        close(lo, Vec3::new(-1.0, 0.0, -1.0), 1e-5) && close(hi, Vec3::new(1.0, 2.0, 1.0), 1e-5),
        "{lo} {hi}"
    );
    // Camera at (0, 1, 6.8) looking down -z; the transform already flips handedness.
    assert!(
        close(sf.camera.eye, Vec3::new(0.0, 1.0, 6.8), 1e-5),
        "{}",
        sf.camera.eye
    );
    assert!(close(sf.camera.forward(), Vec3::new(0.0, 0.0, -1.0), 1e-5));
    assert!((sf.camera.vfov_degrees - 19.5).abs() < 1e-5);
    assert_eq!((sf.camera.width, sf.camera.height), (1024, 1024));
    assert_eq!(sf.render.spp, 64);
    assert_eq!(sf.render.integrator, Integrator::Path);
    assert_eq!(sf.render.trace.max_depth, 66);
    // Red wall on the left (x = -1), green on the right.
    let red = sf.scene.material_id("LeftWall").unwrap();
    assert_eq!(
        sf.scene.materials[red as usize],
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::new(0.63, 0.065, 0.05))
        }
    );
    // Everything is supported, its triangle pixel filter of radius 1 too.
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    assert_eq!(sf.render.filter, glint_core::filter::Filter::Triangle { radius: 1.0 });
}

#[test]
fn pbrt_veach_bidir_loads() {
    // 12 plymesh + 2 light quads; 11,540 PLY triangles + 4.
    let Some(sf) = shared_scene("pbrt-v4-veach-bidir/scene-v4.pbrt", (14, 11_544, 2)) else {
        return;
    };
    let radiances: Vec<Vec3> = sf
        .scene
        .lights
        .iter()
        .map(|l| match &l.light {
            Light::Mesh(m) => m.radiance,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(radiances[0], Vec3::splat(523.2578));
    assert_eq!(radiances[1], Vec3::new(12048.179, 8605.842, 6196.206));
    let (lo, hi) = sf.scene.bounds().unwrap();
    assert!(
        close(lo, Vec3::new(-4.0, -0.096551, -4.0), 1e-4) && close(hi, Vec3::new(4.0, 8.0, 4.0), 1e-4),
        "{lo} {hi}"
    );
    assert!(
        close(sf.camera.eye, Vec3::new(16.2155, 4.05167, 0.0114864), 2e-3),
        "{}",
        sf.camera.eye
    );
    assert!(close(
        sf.camera.forward(),
        Vec3::new(-0.999987, -0.00467011, -0.00500703),
        1e-4
    ));
    assert!((sf.camera.vfov_degrees - 35.0).abs() < 1e-5);
    assert_eq!(sf.render.spp, 64);
    assert_eq!(sf.render.trace.max_depth, 8);
    let glass = sf.scene.material_id("Glass").unwrap();
    assert_eq!(
        sf.scene.materials[glass as usize],
        Material::Glass {
            ior: 1.5,
            tint: Vec3::ONE
        }
    );
    let lamp = sf.scene.material_id("Lamp").unwrap();
    let Material::Conductor { eta, k, roughness, .. } = sf.scene.materials[lamp as usize].clone() else {
        panic!()
    };
    assert_eq!(eta, Vec3::new(2.865601, 2.119182, 1.940077));
    assert_eq!(k, Vec3::new(3.032326, 2.056108, 1.616293));
    assert_eq!(
        roughness,
        Texture::Constant(Vec3::splat(0.25)),
        "remaproughness false keeps alpha"
    );
    // bdpt warns (rendered by the path tracer); the triangle filter is read.
    assert!(sf
        .warnings
        .iter()
        .any(|w| w.contains("Directive \"Integrator\"") && w.contains("bdpt")));
    assert_eq!(sf.warnings.len(), 1, "{:?}", sf.warnings);
}

#[test]
fn pbrt_load_dispatches() {
    assert!(glint_io::formats::EXTENSIONS.contains(&"pbrt"));
    let Some(path) = shared("pbrt-v4-cornell-box/scene-v4.pbrt") else {
        return;
    };
    assert_eq!(glint_io::formats::load(&path).unwrap().scene.objects.len(), 8);
}

#[test]
fn pbrt_fov_is_the_shorter_axis() {
    assert_eq!(vertical_fov(40.0, 800, 400), 40.0);
    assert_eq!(vertical_fov(40.0, 400, 400), 40.0);
    // Tall: the fov is horizontal; tan(v/2) = tan(20 deg) * 2.
    let v = vertical_fov(40.0, 400, 800);
    assert!((v - 2.0 * (20f64.to_radians().tan() * 2.0).atan().to_degrees()).abs() < 1e-9);
    assert!((v - 72.10).abs() < 0.01, "{v}");
    let sf = ok("Film \"rgb\" \"integer xresolution\" 100 \"integer yresolution\" 200\nCamera \"perspective\" \"float fov\" 40\nWorldBegin\n");
    assert!((sf.camera.vfov_degrees as f64 - vertical_fov(40.0, 100, 200)).abs() < 1e-4);
    assert_eq!((sf.camera.width, sf.camera.height), (100, 200));
    let sf = ok("Film \"rgb\" \"integer xresolution\" 300 \"integer yresolution\" 200\nCamera \"perspective\" \"float fov\" 40\nWorldBegin\n");
    assert!((sf.camera.vfov_degrees - 40.0).abs() < 1e-5);
}

#[test]
fn pbrt_defaults() {
    let sf = ok("WorldBegin\n");
    assert_eq!((sf.camera.width, sf.camera.height), (1280, 720));
    assert_eq!(sf.camera.vfov_degrees, 90.0);
    assert_eq!(sf.render.spp, 16);
    assert_eq!(sf.render.trace.max_depth, 6, "pbrt's maxdepth 5 is 6 segments");
    assert!(sf.warnings.is_empty());
}

#[test]
fn pbrt_look_at_camera_is_not_mirrored() {
    // pbrt's LookAt from +z to the origin, up +y: pbrt's camera space is left-handed, so its
    // image shows world -x on the right. glint reflects the world to give the same image.
    let sf = ok("LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\nShape \"sphere\" \"float radius\" 0.5\nTranslate 2 0 0\nShape \"sphere\"\n");
    let right = sf.camera.forward().cross(sf.camera.up).normalize();
    // The sphere at pbrt's +x must be on the image's left, and up stays up.
    let Shape::Sphere(s) = &sf.scene.objects[1].shape else {
        panic!()
    };
    assert!((s.center - sf.camera.eye).dot(right) < -1.0, "{} {right}", s.center);
    assert!(close(sf.camera.up, Vec3::Y, 1e-5), "not upside down");
    // Bitterli's "Scale -1 1 1" before the LookAt gives the right-handed view: +x on the right.
    let sf = ok("Scale -1 1 1\nLookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\nTranslate 2 0 0\nShape \"sphere\"\n");
    let right = sf.camera.forward().cross(sf.camera.up).normalize();
    let Shape::Sphere(s) = &sf.scene.objects[0].shape else {
        panic!()
    };
    assert!((s.center - sf.camera.eye).dot(right) > 1.0);
    assert!(
        close(s.center, Vec3::new(2.0, 0.0, 0.0), 1e-5),
        "no reflection needed: {}",
        s.center
    );
    assert!(close(sf.camera.up, Vec3::Y, 1e-5), "not upside down");
}

#[test]
fn pbrt_transforms_apply_in_pbrt_order() {
    // Translate then Scale: the CTM is T * S, so a point is scaled first, then moved.
    // The unit sphere's centre (0,0,0) -> (1,2,3); radius 1 -> 2.
    let sf = world("Translate 1 2 3\nScale 2 2 2\nShape \"sphere\"\n");
    let Shape::Sphere(s) = &sf.scene.objects[0].shape else {
        panic!()
    };
    assert!(close(s.center, Vec3::new(1.0, 2.0, 3.0), 1e-6) && (s.radius - 2.0).abs() < 1e-6);
    // Scale then Translate: the translation is scaled: (2,4,6).
    let sf = world("Scale 2 2 2\nTranslate 1 2 3\nShape \"sphere\"\n");
    let Shape::Sphere(s) = &sf.scene.objects[0].shape else {
        panic!()
    };
    assert!(close(s.center, Vec3::new(2.0, 4.0, 6.0), 1e-6));
    // Rotate 90 about z takes +x to +y.
    let sf = world("Rotate 90 0 0 1\nTranslate 1 0 0\nShape \"sphere\"\n");
    let Shape::Sphere(s) = &sf.scene.objects[0].shape else {
        panic!()
    };
    assert!(close(s.center, Vec3::new(0.0, 1.0, 0.0), 1e-6), "{}", s.center);
    // Transform is column by column; ConcatTransform multiplies; Identity resets.
    let sf = world("Transform [1 0 0 0  0 1 0 0  0 0 1 0  5 6 7 1]\nShape \"sphere\"\nConcatTransform [2 0 0 0 0 2 0 0 0 0 2 0 1 0 0 1]\nShape \"sphere\"\nIdentity\nShape \"sphere\"\n");
    let c = sphere_centres(&sf);
    assert!(close(c[0], Vec3::new(5.0, 6.0, 7.0), 1e-6));
    assert!(close(c[1], Vec3::new(6.0, 6.0, 7.0), 1e-6));
    assert!(close(c[2], Vec3::ZERO, 1e-6));
    // AttributeBegin/End and TransformBegin/End restore; CoordinateSystem names.
    let sf = world("AttributeBegin\nTranslate 1 0 0\nCoordinateSystem \"a\"\nAttributeEnd\nTransformBegin\nTranslate 0 1 0\nTransformEnd\nShape \"sphere\"\nCoordSysTransform \"a\"\nShape \"sphere\"\n");
    let c = sphere_centres(&sf);
    assert!(close(c[0], Vec3::ZERO, 1e-6) && close(c[1], Vec3::X, 1e-6));
    // A non-uniform scale makes an instance.
    let sf = world("Scale 1 2 1\nShape \"sphere\"\n");
    assert!(matches!(sf.scene.objects[0].shape, Shape::Instance(_)));
}

#[test]
fn pbrt_trianglemesh_and_winding() {
    let quad = "\"point3 P\" [0 0 0  1 0 0  1 1 0  0 1 0] \"integer indices\" [0 1 2 0 2 3]";
    let sf = world(&format!(
        "AreaLightSource \"diffuse\" \"rgb L\" [1 2 3] \"float scale\" 2\nShape \"trianglemesh\" {quad}\n"
    ));
    assert_eq!(triangles(&sf), 2);
    let Light::Mesh(m) = &sf.scene.lights[0].light else {
        panic!()
    };
    assert_eq!(m.radiance, Vec3::new(2.0, 4.0, 6.0));
    // The emitter faces +z (counter-clockwise seen from +z), as in pbrt.
    let lit = |sf: &SceneFile, z: f32| {
        sf.scene.lights[0]
            .light
            .sample(Vec3::new(0.5, 0.5, z), [0.3, 0.6])
            .map_or(0.0, |s| s.incident.max_element())
    };
    assert!(lit(&sf, 1.0) > 0.0 && lit(&sf, -1.0) == 0.0);
    // ReverseOrientation flips the emitting side.
    let sf = world(&format!(
        "ReverseOrientation\nAreaLightSource \"diffuse\"\nShape \"trianglemesh\" {quad}\n"
    ));
    assert!(lit(&sf, 1.0) == 0.0 && lit(&sf, -1.0) > 0.0);
    // So does a mirroring transform (pbrt flips the normal when the handedness swaps)...
    let sf = world(&format!(
        "Scale 1 1 -1\nAreaLightSource \"diffuse\"\nShape \"trianglemesh\" {quad}\n"
    ));
    assert!(
        lit(&sf, 1.0) == 0.0 && lit(&sf, -1.0) > 0.0,
        "the normal is transformed as a normal: -z"
    );
    // ...and per-vertex normals decide the side when given.
    let sf = world(&format!(
        "AreaLightSource \"diffuse\"\nShape \"trianglemesh\" {quad} \"normal N\" [0 0 -1 0 0 -1 0 0 -1 0 0 -1]\n"
    ));
    assert!(lit(&sf, 1.0) == 0.0 && lit(&sf, -1.0) > 0.0);
    // twosided emits both ways; power sets the total emitted power: L pi A (x2) = power.
    let sf = world(&format!(
        "AreaLightSource \"diffuse\" \"bool twosided\" true \"float power\" 10\nShape \"trianglemesh\" {quad}\n"
    ));
    assert!(lit(&sf, 1.0) > 0.0 && lit(&sf, -1.0) > 0.0);
    let power = sf.scene.lights[0].light.power();
    assert!((power.x - 10.0).abs() < 1e-3, "{power}");
    // Three vertices need no indices.
    let sf = world("Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\n");
    assert_eq!(triangles(&sf), 1);
    // bilinearmesh: one patch, two triangles.
    let sf = world("Shape \"bilinearmesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]\n");
    assert_eq!(triangles(&sf), 2);
    // loopsubdiv renders its control mesh, with a warning.
    let sf = world(&format!("Shape \"loopsubdiv\" \"integer levels\" 3 {quad}\n"));
    assert_eq!(triangles(&sf), 2);
    assert!(
        sf.warnings[0].contains("t.pbrt:3:1: Directive \"Shape\": loop subdivision"),
        "{:?}",
        sf.warnings
    );
}

#[test]
fn pbrt_materials_and_named_materials() {
    let sf = world(
        r#"MakeNamedMaterial "red" "string type" "diffuse" "rgb reflectance" [0.8 0.1 0.1]
MakeNamedMaterial "gold" "string type" "conductor" "spectrum eta" "metal-Au-eta" "spectrum k" "metal-Au-k" "float roughness" 0.04
MakeNamedMaterial "mirrorish" "string type" "conductor" "rgb reflectance" [0.5 0.5 0.5] "bool remaproughness" false "float uroughness" 0.1 "float vroughness" 0.1
MakeNamedMaterial "frosted" "string type" "dielectric" "float eta" 1.33 "float roughness" 0.01
MakeNamedMaterial "bk7" "string type" "dielectric" "spectrum eta" "glass-BK7"
MakeNamedMaterial "coat" "string type" "coateddiffuse" "rgb reflectance" [0.2 0.3 0.4] "float roughness" 0
MakeNamedMaterial "coat2" "string type" "coateddiffuse"
NamedMaterial "red"
Shape "sphere"
Material "diffuse" "blackbody reflectance" 6500
Shape "sphere"
"#,
    );
    let get = |n: &str| sf.scene.materials[sf.scene.material_id(n).unwrap() as usize].clone();
    assert_eq!(
        get("red"),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::new(0.8, 0.1, 0.1))
        }
    );
    let Material::Conductor { eta, roughness, .. } = get("gold") else {
        panic!()
    };
    assert!(close(eta, Vec3::new(0.143119, 0.374957, 1.442479), 1e-6));
    assert_eq!(roughness, Texture::Constant(Vec3::splat(0.2)), "remapped: sqrt(0.04)");
    let Material::Conductor { eta, k, roughness, .. } = get("mirrorish") else {
        panic!()
    };
    assert_eq!(eta, Vec3::ONE);
    // k = 2 sqrt(r) / sqrt(1 - r) = 2 for r = 0.5: Fresnel at normal incidence = k^2 / (4 + k^2) = 0.5.
    assert!(close(k, Vec3::splat(2.0), 1e-5));
    assert_eq!(roughness, Texture::Constant(Vec3::splat(0.1)));
    assert_eq!(
        get("frosted"),
        Material::RoughGlass {
            ior: 1.33,
            tint: Vec3::ONE,
            roughness: 0.1
        }
    );
    assert_eq!(
        get("bk7"),
        Material::Glass {
            ior: 1.5168,
            tint: Vec3::ONE
        }
    );
    assert!(matches!(get("coat"), Material::Plastic { ior, roughness, .. } if ior == 1.5 && roughness == 0.0));
    assert_eq!(sf.scene.objects[0].material, sf.scene.material_id("red").unwrap());
    assert_eq!(
        sf.warnings.iter().filter(|w| w.contains("coateddiffuse")).count(),
        1,
        "warned once: {:?}",
        sf.warnings
    );
    assert!(
        sf.warnings[0].starts_with("t.pbrt:8:1: Directive \"MakeNamedMaterial\""),
        "{:?}",
        sf.warnings
    );
    // Unknown named material: an error at the name.
    let e = err(&format!("{HEAD}NamedMaterial \"nope\"\n"));
    assert_eq!((e.line, e.column), (3, 1));
    assert!(e.message.contains("unknown named material \"nope\""), "{e}");
    // Interface shapes are left out; mix uses its first material.
    let sf = world("Material \"interface\"\nShape \"sphere\"\nMakeNamedMaterial \"a\" \"string type\" \"diffuse\"\nMakeNamedMaterial \"m\" \"string type\" \"mix\" \"string materials\" [\"a\" \"a\"]\nNamedMaterial \"m\"\nShape \"sphere\"\n");
    assert_eq!(sf.scene.objects.len(), 1);
    assert_eq!(sf.scene.objects[0].material, sf.scene.material_id("a").unwrap());
    assert_eq!(sf.warnings.len(), 2, "{:?}", sf.warnings);
}

#[test]
fn pbrt_textures() {
    let sf = world(
        r#"Texture "c" "spectrum" "checkerboard" "float uscale" 4 "float vscale" 4 "rgb tex1" [1 0 0] "rgb tex2" [0 0 1]
Texture "s" "spectrum" "scale" "texture tex" "c" "float scale" 0.5
Texture "k" "spectrum" "constant" "rgb value" [0.1 0.2 0.3]
Texture "img" "spectrum" "marble"
Texture "odd" "spectrum" "checkerboard" "float uscale" 4 "float vscale" 2
Texture "r" "float" "constant" "float value" 0.09
Material "diffuse" "texture reflectance" "c"
Shape "sphere"
Material "diffuse" "texture reflectance" "s"
Shape "sphere"
Material "diffuse" "texture reflectance" "k"
Shape "sphere"
Material "diffuse" "texture reflectance" "img"
Shape "sphere"
Material "conductor" "texture roughness" "r"
Shape "sphere"
"#,
    );
    let m = |i: usize| sf.scene.materials[sf.scene.objects[i].material as usize].clone();
    assert_eq!(
        m(0),
        Material::Diffuse {
            albedo: Texture::Checker {
                a: Vec3::X,
                b: Vec3::Z,
                scale: 0.25
            }
        }
    );
    assert_eq!(
        m(1),
        Material::Diffuse {
            albedo: Texture::Checker {
                a: Vec3::X * 0.5,
                b: Vec3::Z * 0.5,
                scale: 0.25
            }
        }
    );
    assert_eq!(
        m(2),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::new(0.1, 0.2, 0.3))
        }
    );
    assert_eq!(
        m(3),
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.5))
        }
    );
    let Material::Conductor { roughness, .. } = m(4) else {
        panic!()
    };
    assert!(close(roughness.max_value(), Vec3::splat(0.3), 1e-6));
    assert!(
        sf.warnings
            .iter()
            .any(|w| w.contains("t.pbrt:6:1: Directive \"Texture\": texture \"marble\" is not supported")),
        "{:?}",
        sf.warnings
    );
    assert!(sf
        .warnings
        .iter()
        .any(|w| w.contains("t.pbrt:7:1: Directive \"Texture\": this checkerboard")));
    let e = err(&format!(
        "{HEAD}Material \"diffuse\" \"texture reflectance\" \"none\"\n"
    ));
    assert_eq!((e.line, e.column), (3, 20));
}

#[test]
fn pbrt_lights() {
    let sf = world(
        r#"LightSource "point" "rgb I" [1 2 3] "point3 from" [0 4 0] "float scale" 2
LightSource "point" "blackbody I" 6500 "float power" 100
LightSource "spot" "point3 from" [0 5 0] "point3 to" [0 0 0] "float coneangle" 30 "float conedelta" 10
LightSource "distant" "point3 from" [0 1 0] "point3 to" [0 0 0] "rgb L" [3 3 3]
LightSource "infinite" "rgb L" [0.1 0.2 0.3]
LightSource "goniometric"
"#,
    );
    let l: Vec<&Light> = sf.scene.lights.iter().map(|l| &l.light).collect();
    assert_eq!(l.len(), 4);
    assert_eq!(
        *l[0],
        Light::Point {
            position: Vec3::new(0.0, 4.0, 0.0),
            intensity: Vec3::new(2.0, 4.0, 6.0)
        }
    );
    let Light::Point { intensity, .. } = *l[1] else {
        panic!()
    };
    let lum = 0.2126 * intensity.x + 0.7152 * intensity.y + 0.0722 * intensity.z;
    assert!((lum - 100.0 / (4.0 * std::f32::consts::PI)).abs() < 0.05, "{intensity}");
    let Light::Spot {
        direction,
        cos_falloff_start,
        cos_cutoff,
        ..
    } = *l[2]
    else {
        panic!()
    };
    assert!(close(direction, -Vec3::Y, 1e-6));
    assert!(
        (cos_cutoff - 30f32.to_radians().cos()).abs() < 1e-6
            && (cos_falloff_start - 20f32.to_radians().cos()).abs() < 1e-6
    );
    assert_eq!(
        *l[3],
        Light::Directional {
            direction: -Vec3::Y,
            irradiance: Vec3::splat(3.0)
        }
    );
    assert_eq!(sf.scene.sky, Sky::Constant(Vec3::new(0.1, 0.2, 0.3)));
    assert_eq!(sf.warnings.len(), 1);
    assert!(
        sf.warnings[0].starts_with("t.pbrt:8:1: Directive \"LightSource\": light \"goniometric\""),
        "{:?}",
        sf.warnings
    );
    // A missing environment map is an error at its "filename" (the loaded maps: see
    // pbrt_environment_maps).
    let e = err(&format!(
        "{HEAD}LightSource \"infinite\" \"string filename\" \"sky.exr\"\n"
    ));
    assert_eq!((e.file.as_str(), e.line, e.column), ("t.pbrt", 3, 24), "{e}");
    assert!(e.message.contains("sky.exr"), "{e}");
}

#[test]
fn pbrt_spectra() {
    // A blackbody area light: normalised to luminance 1, as pbrt-v4 does.
    let sf = world("AreaLightSource \"diffuse\" \"blackbody L\" 3000\nShape \"sphere\"\n");
    let Light::Sphere { radiance, .. } = sf.scene.lights[0].light else {
        panic!()
    };
    let lum = 0.2126 * radiance.x + 0.7152 * radiance.y + 0.0722 * radiance.z;
    assert!((lum - 1.0).abs() < 0.02 && radiance.x > radiance.z, "{radiance}");
    // Inline wavelength-value pairs: a flat reflectance stays grey.
    let sf = world("Material \"diffuse\" \"spectrum reflectance\" [300 0.4 800 0.4]\nShape \"sphere\"\n");
    let Material::Diffuse { albedo } = sf.scene.materials[sf.scene.objects[0].material as usize].clone() else {
        panic!()
    };
    assert!(close(albedo.max_value(), Vec3::splat(0.4), 1e-3), "{:?}", albedo);
    // An unknown named spectrum warns and uses the default.
    let sf = world("Material \"diffuse\" \"spectrum reflectance\" \"my.spd\"\nShape \"sphere\"\n");
    assert!(sf.warnings[0].contains("spectrum \"my.spd\""));
}

#[test]
fn pbrt_object_instancing() {
    let sf = world(
        r#"ObjectBegin "tri"
Shape "trianglemesh" "point3 P" [0 0 0 1 0 0 0 1 0]
ObjectEnd
ObjectInstance "tri"
Translate 5 0 0
ObjectInstance "tri"
"#,
    );
    assert_eq!(sf.scene.objects.len(), 2);
    let (Shape::Mesh(a), Shape::Instance(b)) = (&sf.scene.objects[0].shape, &sf.scene.objects[1].shape) else {
        panic!("{:?}", sf.scene.objects)
    };
    let Shape::Mesh(inner) = &b.shape else { panic!() };
    assert!(std::sync::Arc::ptr_eq(a, inner), "one mesh shared");
    let (lo, hi) = sf.scene.bounds().unwrap();
    assert!(close(lo, Vec3::ZERO, 1e-6) && close(hi, Vec3::new(6.0, 1.0, 0.0), 1e-6));
    let e = err(&format!("{HEAD}ObjectInstance \"missing\"\n"));
    assert_eq!((e.line, e.column), (3, 1));
    assert!(e.message.contains("unknown object"));
}

#[test]
fn pbrt_include_and_import() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("geo.pbrt"), "Shape \"sphere\" \"float radius\" 2\n").unwrap();
    std::fs::write(
        dir.path().join("main.pbrt"),
        format!("{HEAD}Include \"geo.pbrt\"\nTranslate 1 0 0\nImport \"geo.pbrt\"\n"),
    )
    .unwrap();
    let sf = load_pbrt(&dir.path().join("main.pbrt")).unwrap();
    assert_eq!(sf.scene.objects.len(), 2);
    // A cycle is an error, not a hang.
    std::fs::write(dir.path().join("a.pbrt"), "Include \"b.pbrt\"\n").unwrap();
    std::fs::write(dir.path().join("b.pbrt"), "\n  Include \"a.pbrt\"\n").unwrap();
    let e = load_pbrt(&dir.path().join("a.pbrt")).unwrap_err();
    assert!(e.message.contains("include cycle"), "{e}");
    assert!(e.file.ends_with("b.pbrt") && (e.line, e.column) == (2, 3), "{e}");
    // A missing file: the Include's place.
    std::fs::write(dir.path().join("c.pbrt"), "WorldBegin\nInclude \"nope.pbrt\"\n").unwrap();
    let e = load_pbrt(&dir.path().join("c.pbrt")).unwrap_err();
    assert_eq!((e.line, e.column), (2, 1));
    assert!(e.message.contains("nope.pbrt"));
    let e = parse(&format!(
        "{HEAD}Shape \"plymesh\" \"string filename\" \"missing.ply\"\n"
    ))
    .unwrap_err();
    assert_eq!((e.line, e.column), (3, 17), "{e}");
}

#[test]
fn pbrt_errors_have_positions() {
    let cases: [(&str, usize, usize, &str); 10] = [
        (
            "WorldBegin\nShape \"sphere\" \"float radius\" [ 1\n",
            2,
            31,
            "never closed",
        ),
        ("WorldBegin\n  Shape \"sphere\n", 2, 9, "unterminated string"),
        (
            "WorldBegin\nShape \"sphere\" \"float radius\" \"big\"\n",
            2,
            31,
            "expected a value",
        ),
        (
            "WorldBegin\nShape \"sphere\" \"string radius\" \"big\"\n",
            2,
            16,
            "wrong type",
        ),
        (
            "WorldBegin\nShape \"sphere\" \"integer radius\" 1.5\n",
            2,
            16,
            "integers",
        ),
        (
            "WorldBegin\nShape \"sphere\" \"floot radius\" 1\n",
            2,
            16,
            "unknown parameter type",
        ),
        ("WorldBegin\nShpe \"sphere\"\n", 2, 1, "unknown directive"),
        ("Translate 1 2\nWorldBegin\n", 2, 1, "expected 3 numbers"),
        ("Shape \"sphere\"\n", 1, 1, "after WorldBegin"),
        (
            "WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 3]\n",
            2,
            53,
            "out of range",
        ),
    ];
    for (src, line, col, what) in cases {
        let e = err(src);
        assert_eq!((e.line, e.column), (line, col), "{src:?}: {e}");
        assert!(e.message.contains(what), "{src:?}: {e}");
        assert_eq!(e.file, "t.pbrt");
    }
    let e = err("WorldBegin\n@\n");
    assert_eq!(
        e.to_string(),
        "t.pbrt:2:1: unexpected character '@': expected a directive, a string, a number, `[` or `]`"
    );
}

#[test]
fn pbrt_warnings_name_the_place() {
    let sf = world("Shape \"sphere\" \"float zmax\" 0.5 \"float foo\" 1\nShape \"disk\"\nAttributeEnd\n");
    assert_eq!(
        sf.warnings,
        [
            "t.pbrt:3:1: Directive \"Shape\": partial spheres (zmin, zmax, phimax) are not supported; glint renders the whole sphere",
            "t.pbrt:3:33: Directive \"Shape\": parameter \"float foo\" is not supported; ignored",
            "t.pbrt:4:1: Directive \"Shape\": shape \"disk\" is not supported; it is left out",
            "t.pbrt:5:1: Directive \"AttributeEnd\": no matching AttributeBegin; ignored",
        ]
    );
    // Repeats are summarised.
    let many: String = (0..30).map(|_| "Shape \"disk\"\n").collect();
    let sf = world(&many);
    assert_eq!(sf.warnings.len(), 11);
    assert!(
        sf.warnings[10].starts_with("(20 more warnings like"),
        "{:?}",
        sf.warnings[10]
    );
}

#[test]
fn pbrt_render_settings() {
    let sf = ok(
        "Sampler \"halton\" \"integer pixelsamples\" 4\nIntegrator \"volpath\" \"integer maxdepth\" 0\nWorldBegin\n",
    );
    assert_eq!(sf.render.spp, 4);
    assert_eq!(sf.render.trace.max_depth, 1);
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    let sf = ok("Sampler \"pmj02bn\"\nIntegrator \"sppm\"\nCamera \"perspective\" \"float lensradius\" 0.1 \"float focaldistance\" 3\nWorldBegin\n");
    assert_eq!(sf.warnings.len(), 3, "{:?}", sf.warnings);
    assert!(
        sf.warnings[2].contains("t.pbrt:3:22: Directive \"Camera\": depth of field"),
        "{:?}",
        sf.warnings
    );
}

fn real_files() -> Vec<(PathBuf, String)> {
    ["pbrt-v4-cornell-box/scene-v4.pbrt", "pbrt-v4-veach-bidir/scene-v4.pbrt"]
        .iter()
        .filter_map(|r| shared(r))
        .map(|p| {
            let s = std::fs::read_to_string(&p).unwrap();
            (p, s)
        })
        .collect()
}

fn mutation() -> impl Strategy<Value = Edit> {
    let tokens = prop::sample::select(vec![
        "[",
        "]",
        "\"",
        "#",
        "\n",
        " AttributeEnd ",
        " ObjectEnd ",
        " Include \"x\" ",
        " -1e38 ",
        " 1e400 ",
        "\"float radius\"",
        "\"integer indices\" [ 99999999 ]",
        " ReverseOrientation ",
        " Scale 0 0 0 ",
        "\"bool twosided\" maybe",
        " nan ",
        "\u{e9}",
        "\"spectrum L\" [ 1 ]",
        " ObjectBegin \"o\" ",
        " ObjectInstance \"o\" ",
    ]);
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), tokens).prop_map(|(i, t)| Edit::Insert(i, t.as_bytes().to_vec())),
        (any::<usize>(), 0usize..64).prop_map(|(i, n)| Edit::Delete(i, n)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn pbrt_mutated_files_never_panic(muts in prop::collection::vec(mutation(), 1..6), which in 0usize..2) {
        let files = real_files();
        if let Some((path, src)) = files.get(which % files.len().max(1)) {
            let mangled = apply_text(src, &muts);
            let _ = parse_pbrt(&mangled, "m.pbrt", path.parent().unwrap());
        }
    }

    #[test]
    fn pbrt_token_soup_never_panics(words in prop::collection::vec(prop::sample::select(vec![
        "WorldBegin", "AttributeBegin", "AttributeEnd", "Shape", "\"sphere\"", "\"trianglemesh\"", "\"point3 P\"", "[", "]",
        "0", "1", "-3.5", "\"float radius\"", "Translate", "Scale", "Rotate", "LookAt", "Camera", "\"perspective\"",
        "Material", "\"conductor\"", "\"rgb L\"", "AreaLightSource", "\"diffuse\"", "ObjectBegin", "ObjectEnd",
        "ObjectInstance", "\"o\"", "NamedMaterial", "MakeNamedMaterial", "\"string type\"", "Texture", "\"float\"",
        "\"checkerboard\"", "LightSource", "\"spot\"", "\"integer indices\"", "true", "ReverseOrientation", "Transform",
        "\"bilinearmesh\"", "Film", "\"integer xresolution\"", "1e30", "Include", "CoordSysTransform", "\"camera\"",
    ]), 0..80)) {
        let src = words.join(" ");
        let _ = parse(&src);
    }
}

// ---------------------------------------------------------------------------------------
// Image textures and environment maps, from files written in a temporary directory.
// ---------------------------------------------------------------------------------------

fn load_in(dir: &Path, src: &str) -> Result<SceneFile, SceneError> {
    let path = dir.join("scene.pbrt");
    std::fs::write(&path, src).unwrap();
    load_pbrt(&path)
}

fn image_parts(
    t: &Texture,
) -> (
    std::sync::Arc<glint_core::image_texture::ImageTexture>,
    Vec3,
    Option<u8>,
) {
    match t {
        Texture::Image { image, factor, channel } => (image.clone(), *factor, *channel),
        t => panic!("{t:?}"),
    }
}

#[test]
fn pbrt_image_textures() {
    use glint_core::image_texture::Wrap;
    let dir = tempfile::tempdir().unwrap();
    image::RgbImage::from_raw(2, 2, vec![128, 64, 255, 0, 0, 0, 10, 20, 30, 255, 255, 255])
        .unwrap()
        .save(dir.path().join("colour.png"))
        .unwrap();
    image::GrayImage::from_raw(2, 1, vec![51, 102])
        .unwrap()
        .save(dir.path().join("rough.png"))
        .unwrap();
    let sf = load_in(
        dir.path(),
        &format!(
            r#"{HEAD}Texture "c" "spectrum" "imagemap" "string filename" "colour.png" "float scale" 0.5
Texture "c2" "spectrum" "imagemap" "string filename" "colour.png" "string wrap" "clamp"
Texture "lin" "spectrum" "imagemap" "string filename" "colour.png" "string encoding" "linear" "bool invert" true "float uscale" 2
Texture "g" "spectrum" "imagemap" "string filename" "colour.png" "string encoding" "gamma 2.2"
Texture "r" "float" "imagemap" "string filename" "rough.png" "string encoding" "linear" "string filter" "point"
Texture "c3" "spectrum" "imagemap" "string filename" "./colour.png"
Material "diffuse" "texture reflectance" "c"
Shape "sphere"
Material "diffuse" "texture reflectance" "c2"
Shape "sphere"
Material "diffuse" "texture reflectance" "lin"
Shape "sphere"
Material "diffuse" "texture reflectance" "g"
Shape "sphere"
Material "conductor" "texture roughness" "r"
Shape "sphere"
Material "conductor" "texture roughness" "r" "bool remaproughness" false
Shape "sphere"
Material "dielectric" "texture roughness" "r"
Shape "sphere"
Material "diffuse" "texture reflectance" "c3"
Shape "sphere"
"#
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let m = |i: usize| sf.scene.materials[sf.scene.objects[i].material as usize].clone();
    let tex = |i: usize| match m(i) {
        Material::Diffuse { albedo } => image_parts(&albedo),
        Material::Conductor { roughness, .. } => image_parts(&roughness),
        m => panic!("{m:?}"),
    };
    // "scale" is the factor; a PNG is sRGB by default (pbrt-v4's default encoding).
    let (c, factor, channel) = tex(0);
    assert_eq!((factor, channel, c.wrap), (Vec3::splat(0.5), None, Wrap::Repeat));
    assert!((c.texels[0][0] - srgb_to_linear(128)).abs() < 1e-6 && (c.texels[0][1] - srgb_to_linear(64)).abs() < 1e-6);
    // Same file and encoding, other wrap: the same texels (decoded once).
    let (c2, factor, _) = tex(1);
    assert_eq!((c2.wrap, factor), (Wrap::Clamp, Vec3::ONE));
    assert_eq!(c2.texels, c.texels);
    // "./colour.png" is the same file: the very same image.
    let (c3, _, _) = tex(7);
    assert!(std::sync::Arc::ptr_eq(&c, &c3));
    let (lin, _, _) = tex(2);
    assert!((lin.texels[0][0] - 128.0 / 255.0).abs() < 1e-6);
    let (g, _, _) = tex(3);
    assert!((g.texels[0][0] - (128.0f32 / 255.0).powf(2.2)).abs() < 1e-6);
    // A float image for a conductor's roughness: the first channel, remapped alpha = sqrt(r).
    let (r, factor, channel) = tex(4);
    assert_eq!((factor, channel), (Vec3::ONE, Some(0)));
    assert!(
        (r.texels[1][0] - (102.0f32 / 255.0).sqrt()).abs() < 1e-6,
        "{:?}",
        r.texels
    );
    let (raw, _, _) = tex(5);
    assert!((raw.texels[1][0] - 102.0 / 255.0).abs() < 1e-6);
    // A dielectric's roughness is one number: the image's mean (0.3), remapped, with a warning.
    let Material::RoughGlass { roughness, .. } = m(6) else {
        panic!("{:?}", m(6))
    };
    assert!((roughness - 0.3f32.sqrt()).abs() < 1e-5, "{roughness}");
    let w = &sf.warnings;
    assert!(
        w.iter()
            .any(|w| w.contains(":5:95: Directive \"Texture\": \"invert\" is not supported")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains(":5:1: Directive \"Texture\": texture coordinate mappings")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|w| w.contains("an image texture for \"roughness\" is not supported here")),
        "{w:?}"
    );
    assert_eq!(w.len(), 3, "{w:?}");

    // A missing image: the file and the place of its "filename".
    let e = load_in(
        dir.path(),
        &format!("{HEAD}Texture \"x\" \"spectrum\" \"imagemap\" \"string filename\" \"nope.png\"\n"),
    )
    .unwrap_err();
    assert!(e.file.ends_with("scene.pbrt"), "{e}");
    assert_eq!((e.line, e.column), (3, 35), "{e}");
    assert!(e.message.contains("nope.png"), "{e}");
    assert!(e.to_string().contains("scene.pbrt:3:35:"), "{e}");
}

/// Where pbrt shows texel (c, r) of a W x H latitude-longitude map, in light space (+Z up):
/// phi = 2 pi (c + 1/2) / W from +X towards +Y, theta = pi (r + 1/2) / H from +Z.
fn pbrt_latlong_direction(c: usize, r: usize, w: usize, h: usize) -> Vec3 {
    let phi = 2.0 * std::f32::consts::PI * (c as f32 + 0.5) / w as f32;
    let theta = std::f32::consts::PI * (r as f32 + 0.5) / h as f32;
    Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn pbrt_environment_maps() {
    let dir = tempfile::tempdir().unwrap();
    // The worked example of glint_io::pbrt::pbrt_light_from_glint_map: texel (1, 1) of 8 x 4.
    write_hdr(&dir.path().join("small.hdr"), 8, 4, 0.0, Some((1, 1, 50.0)));
    let sf = load_in(
        dir.path(),
        &format!("{HEAD}LightSource \"infinite\" \"string filename\" \"small.hdr\" \"float scale\" 3\n"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let Sky::Map(env) = &sf.scene.sky else {
        panic!("{:?}", sf.scene.sky)
    };
    assert_eq!(env.map.scale(), 3.0);
    assert_eq!(sf.warnings.len(), 1, "{:?}", sf.warnings);
    assert!(
        sf.warnings[0].contains("not square") && sf.warnings[0].contains("+Z up"),
        "{}",
        sf.warnings[0]
    );
    let pbrt = pbrt_latlong_direction(1, 1, 8, 4);
    assert!(close(pbrt, Vec3::new(0.353553, 0.853553, 0.382683), 1e-5), "{pbrt}");
    let glint = env.world_from_map() * env.map.texel_direction(1, 1);
    // Same azimuth (67.5 degrees from +X towards +Y); glint's rows run pole to pole, so the
    // texel sits at theta = 60 degrees (z = 0.5) where pbrt's cell centre is at 67.5.
    assert!((glint.y.atan2(glint.x).to_degrees() - 67.5).abs() < 1e-3, "{glint}");
    assert!((glint.z - 0.5).abs() < 1e-5, "{glint}");
    assert!((sf.scene.sky.radiance(glint) - Vec3::splat(150.0)).abs().max_element() < 1.5);
    assert!(angle_deg(brightest_direction(&sf.scene.sky), pbrt) < 8.0);

    // A finer map, turned by the CTM: Rotate 90 about +Z takes light-space x to world y.
    write_hdr(&dir.path().join("sky.hdr"), 64, 32, 0.0, Some((10, 9, 50.0)));
    let pbrt = pbrt_latlong_direction(10, 9, 64, 32);
    let sf = load_in(
        dir.path(),
        &format!("{HEAD}AttributeBegin\nRotate 90 0 0 1\nLightSource \"infinite\" \"string filename\" \"sky.hdr\"\nAttributeEnd\n"),
    )
    .unwrap();
    let want = Vec3::new(-pbrt.y, pbrt.x, pbrt.z);
    let got = brightest_direction(&sf.scene.sky);
    assert!(angle_deg(got, want) < 3.0, "{got} vs {want}");

    // A camera that keeps pbrt's handedness: glint reflects the world, the map with it. A
    // point light put in the map's brightest direction ends up there too.
    let from = pbrt * 100.0;
    let sf = load_in(
        dir.path(),
        &format!(
            "LookAt 0 0 0  1 0 0  0 0 1\nCamera \"perspective\"\nWorldBegin\nLightSource \"infinite\" \"string filename\" \"sky.hdr\"\nLightSource \"point\" \"point3 from\" [{} {} {}]\n",
            from.x, from.y, from.z
        ),
    )
    .unwrap();
    let Light::Point { position, .. } = sf.scene.lights[0].light else {
        panic!("{:?}", sf.scene.lights)
    };
    assert!(
        angle_deg(position, pbrt) > 10.0,
        "the world should be reflected: {position}"
    );
    let got = brightest_direction(&sf.scene.sky);
    assert!(angle_deg(got, position) < 3.0, "{got} vs {position}");

    // "illuminance": a uniform map of 2 gives 2 pi on an upward patch; asking for pi halves it.
    write_hdr(&dir.path().join("grey.hdr"), 32, 16, 2.0, None);
    let sf = load_in(
        dir.path(),
        &format!("{HEAD}LightSource \"infinite\" \"string filename\" \"grey.hdr\" \"float illuminance\" 3.14159265\n"),
    )
    .unwrap();
    let Sky::Map(env) = &sf.scene.sky else { panic!() };
    assert!((env.map.scale() - 0.5).abs() < 1e-3, "{}", env.map.scale());

    // A square map is pbrt-v4's equal-area octahedral layout: its mean becomes a constant sky.
    image::RgbImage::from_fn(4, 4, |x, _| {
        if x == 0 {
            image::Rgb([255, 255, 255])
        } else {
            image::Rgb([0, 0, 0])
        }
    })
    .save(dir.path().join("octa.png"))
    .unwrap();
    let sf = load_in(
        dir.path(),
        &format!("{HEAD}LightSource \"infinite\" \"string filename\" \"octa.png\" \"float scale\" 2\n"),
    )
    .unwrap();
    assert_eq!(sf.scene.sky, Sky::Constant(Vec3::splat(0.5)));
    assert!(
        sf.warnings
            .iter()
            .any(|w| w.contains("octa.png\" is square") && w.contains("equal-area octahedral")),
        "{:?}",
        sf.warnings
    );
}

#[test]
fn pbrt_shared_hdri_is_z_up() {
    let Some(hdr) = shared("hdri-royal-esplanade-1k/royal_esplanade_1k.hdr") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let sf = load_in(
        dir.path(),
        &format!(
            "{HEAD}LightSource \"infinite\" \"string filename\" \"{}\"\n",
            hdr.display()
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let Sky::Map(env) = &sf.scene.sky else { panic!() };
    assert_eq!((env.map.width, env.map.height), (1024, 512));
    // The sun is near the top rows of the image: pbrt's zenith is +Z.
    assert!(brightest_direction(&sf.scene.sky).z > 0.9);
}

#[test]
fn an_unclosed_attribute_block_is_an_error_at_its_begin() {
    // As pbrt-v4: "Missing end to AttributeBegin" stops the load.
    let e = err("WorldBegin\nAttributeBegin\n  Shape \"sphere\"\nAttributeBegin\nAttributeEnd\n");
    assert_eq!((e.file.as_str(), e.line, e.column), ("t.pbrt", 2, 1), "{e}");
    assert_eq!(e.field, "Directive \"AttributeBegin\"");
    assert_eq!(
        e.message,
        "the AttributeBegin at line 2 is never closed: expected a matching AttributeEnd before the end of the file"
    );
    // The innermost open block is named, in the file that opened it.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("inner.pbrt"),
        "AttributeBegin\nAttributeBegin\nAttributeEnd\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("main.pbrt"),
        "WorldBegin\nAttributeBegin\nInclude \"inner.pbrt\"\n",
    )
    .unwrap();
    let e = glint_io::pbrt::load_pbrt(&dir.path().join("main.pbrt")).unwrap_err();
    assert!(e.file.ends_with("inner.pbrt") && e.line == 1, "{e}");
    assert!(e.message.ends_with("(and 1 block around it)"), "{e}");
    let e = err("WorldBegin\nObjectBegin \"o\"\nShape \"sphere\"\n");
    assert!(
        e.line == 2 && e.message.contains("expected a matching ObjectEnd"),
        "{e}"
    );
    // TransformBegin is deprecated in pbrt-v4, which does not check it.
    assert!(parse("WorldBegin\nTransformBegin\n").is_ok());
}

#[test]
fn a_stray_attribute_end_is_reported_at_its_line_and_ignored() {
    // pbrt-v4: "Unmatched AttributeEnd encountered. Ignoring it.", and the load goes on.
    let sf = ok("WorldBegin\nShape \"sphere\"\nAttributeEnd\nShape \"sphere\"\n");
    assert_eq!(sf.scene.objects.len(), 2);
    assert_eq!(
        sf.warnings,
        ["t.pbrt:3:1: Directive \"AttributeEnd\": no matching AttributeBegin; ignored"]
    );
    // An end of another kind of block names the block that is open.
    let e = err("WorldBegin\nAttributeBegin\nTransformEnd\n");
    assert_eq!(e.line, 2, "{e}");
    let sf = ok("WorldBegin\nAttributeBegin\nTransformEnd\nAttributeEnd\n");
    assert_eq!(
        sf.warnings,
        ["t.pbrt:3:1: Directive \"TransformEnd\": no matching TransformBegin (the innermost open block is the AttributeBegin at t.pbrt:2); ignored"]
    );
}
