//! The glTF 2.0 loader: the real Khronos sample assets in ../shared/scenes (skipped with a
//! message when that folder is absent), small hand-made documents with data: URI buffers
//! for each construct, errors, and a fuzz test over mutated real files.

use glam::{Affine3A, Quat, Vec3};
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::ray::Ray;
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_io::formats;
use glint_io::gltf_scene::{load_gltf, parse_gltf};
use glint_io::mesh_file::frame;
use glint_io::scene_file::{SceneError, SceneFile, DEFAULT_FOV, DEFAULT_HEIGHT, DEFAULT_WIDTH};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

mod common;
use common::shared_scene as shared;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/scenes");

fn load(p: &Path) -> SceneFile {
    match formats::load(p) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

fn triangles(s: &SceneFile) -> usize {
    s.scene.objects.iter().map(|o| o.shape.triangle_count()).sum()
}

#[track_caller]
fn assert_close(a: Vec3, b: Vec3, tol: f32) {
    assert!((a - b).abs().max_element() <= tol, "{a} is not within {tol} of {b}");
}

fn metal_rough(s: &SceneFile, i: usize) -> (&Texture, &Texture, &Texture, bool) {
    match &s.scene.materials[s.scene.objects[i].material as usize] {
        Material::MetalRough {
            base_color,
            metallic,
            roughness,
            normal_map,
            ..
        } => (base_color, metallic, roughness, normal_map.is_some()),
        m => panic!("expected a metal-rough material, found {}", m.kind()),
    }
}

/// A glTF without camera or lights: the viewer's framing camera, sky and key light, and the
/// path tracer.
#[track_caller]
fn assert_viewer_defaults(s: &SceneFile) {
    let (lo, hi) = s.scene.bounds().unwrap();
    assert_eq!(
        s.camera,
        frame(lo, hi, DEFAULT_FOV, DEFAULT_WIDTH, DEFAULT_HEIGHT).unwrap()
    );
    assert!(matches!(s.scene.sky, Sky::Gradient { .. }));
    assert!(s
        .scene
        .lights
        .iter()
        .any(|l| matches!(l.light, Light::Directional { .. })));
    assert_eq!(s.render.integrator, Integrator::Path);
}

#[test]
fn the_registry_knows_gltf_and_glb() {
    assert!(formats::EXTENSIONS.contains(&"gltf") && formats::EXTENSIONS.contains(&"glb"));
}

#[test]
fn every_shared_gltf_asset_loads() {
    let Some(dir) = shared("") else { return };
    let mut found = 0;
    for entry in std::fs::read_dir(&dir).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with("gltf-") {
            continue;
        }
        for sub in std::fs::read_dir(entry.path()).unwrap().flatten() {
            for f in std::fs::read_dir(sub.path()).into_iter().flatten().flatten() {
                let p = f.path();
                if matches!(p.extension().and_then(|e| e.to_str()), Some("gltf" | "glb")) {
                    let s = load(&p);
                    assert!(triangles(&s) > 0, "{}", p.display());
                    for w in &s.warnings {
                        println!("{w}");
                    }
                    found += 1;
                }
            }
        }
    }
    assert!(found >= 7, "found {found} glTF files");
}

#[test]
fn box_gltf_and_glb_are_the_same_scene() {
    let (Some(a), Some(b)) = (shared("gltf-Box/glTF/Box.gltf"), shared("gltf-Box/glTF-Binary/Box.glb")) else {
        return;
    };
    let (a, b) = (load(&a), load(&b));
    for s in [&a, &b] {
        assert_eq!(triangles(s), 12, "SOURCE.md: 12 triangles");
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        let (lo, hi) = s.scene.bounds().unwrap();
        assert_close(lo, Vec3::splat(-0.5), 1e-5);
        assert_close(hi, Vec3::splat(0.5), 1e-5);
        // Material "Red": baseColorFactor (0.8, 0, 0), metallic 0, roughness 1 (default).
        let (base, metallic, roughness, normal) = metal_rough(s, 0);
        assert_eq!(*base, Texture::Constant(Vec3::new(0.8, 0.0, 0.0)));
        assert_eq!(*metallic, Texture::Constant(Vec3::ZERO));
        assert_eq!(*roughness, Texture::Constant(Vec3::ONE));
        assert!(!normal);
        assert_eq!(s.scene.material_names[s.scene.objects[0].material as usize], "Red");
        assert!(!s.scene.objects[0].two_sided, "doubleSided defaults to false");
        assert_viewer_defaults(s);
        // The parent node's matrix turns Z-up into Y-up: the mesh is placed by an instance.
        let Shape::Instance(inst) = &s.scene.objects[0].shape else {
            panic!("expected an instance")
        };
        let m = inst.world_from_local();
        assert_close(m.transform_vector3(Vec3::Z), Vec3::Y, 1e-6);
    }
    assert_eq!(a.camera, b.camera);
    assert_eq!(a.scene.materials, b.scene.materials);
    assert_eq!(a.scene.bounds(), b.scene.bounds());
    assert_eq!(a.scene.lights, b.scene.lights);
    assert_eq!(a.scene.objects.len(), b.scene.objects.len());
}

#[test]
fn box_textured_has_an_image_base_colour() {
    for rel in [
        "gltf-BoxTextured/glTF/BoxTextured.gltf",
        "gltf-BoxTextured/glTF-Binary/BoxTextured.glb",
    ] {
        let Some(p) = shared(rel) else { return };
        let s = load(&p);
        assert_eq!(triangles(&s), 12);
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        let (base, metallic, _, _) = metal_rough(&s, 0);
        let Texture::Image { image, factor, channel } = base else {
            panic!("expected an image base colour, found {base:?}")
        };
        assert_eq!((image.width, image.height), (256, 256), "CesiumLogoFlat.png");
        assert_eq!(*factor, Vec3::ONE);
        assert_eq!(*channel, None);
        assert_eq!(*metallic, Texture::Constant(Vec3::ZERO));
        assert_viewer_defaults(&s);
    }
}

#[test]
fn damaged_helmet_has_textures_a_normal_map_and_an_emitter() {
    let Some(p) = shared("gltf-DamagedHelmet/glTF-Binary/DamagedHelmet.glb") else {
        return;
    };
    let s = load(&p);
    assert_eq!(triangles(&s), 15_452, "SOURCE.md");
    let (base, metallic, roughness, normal) = metal_rough(&s, 0);
    assert!(matches!(base, Texture::Image { channel: None, .. }));
    let (
        Texture::Image {
            image: mi, channel: mc, ..
        },
        Texture::Image {
            image: ri, channel: rc, ..
        },
    ) = (metallic, roughness)
    else {
        panic!("expected metallicRoughness images")
    };
    assert!(std::sync::Arc::ptr_eq(mi, ri), "one image, two channels");
    assert_eq!((*mc, *rc), (Some(2), Some(1)), "metallic in B, roughness in G");
    assert_eq!((mi.width, mi.height), (2048, 2048));
    assert!(normal, "normalTexture becomes the normal map");
    // The emissive texture makes the helmet an area light whose radiance follows it.
    let emitter = s.scene.objects[0].light.expect("the helmet is an emitter");
    let Light::Mesh(m) = &s.scene.lights[emitter as usize].light else {
        panic!("expected a mesh light")
    };
    assert!(m.is_textured());
    let mean = m.mean_radiance();
    assert!(mean.max_element() > 0.0 && mean.max_element() < 1.0, "{mean}");
    assert!(
        !s.warnings.iter().any(|w| w.contains("emissiveTexture")),
        "{:?}",
        s.warnings
    );
    // The node's +90 degree rotation about X: local (x, y, z) -> world (x, -z, y).
    let (lo, hi) = s.scene.bounds().unwrap();
    assert_close(lo, Vec3::new(-0.9475, -0.9010, -1.1872), 2e-3);
    assert_close(hi, Vec3::new(0.9425, 0.9010, 0.8128), 2e-3);
    // An emitter, but no KHR_lights_punctual light: the viewer's lights still.
    assert_viewer_defaults(&s);
}

#[test]
fn water_bottle_loads_its_png_textures() {
    let Some(p) = shared("gltf-WaterBottle/glTF/WaterBottle.gltf") else {
        return;
    };
    let s = load(&p);
    assert_eq!(triangles(&s), 4_510, "SOURCE.md");
    let (base, metallic, roughness, normal) = metal_rough(&s, 0);
    assert!(matches!(base, Texture::Image { .. }));
    assert!(matches!(metallic, Texture::Image { channel: Some(2), .. }));
    assert!(matches!(roughness, Texture::Image { channel: Some(1), .. }));
    assert!(normal);
    let (lo, hi) = s.scene.bounds().unwrap();
    let size = hi - lo;
    // About 0.11 x 0.26 x 0.11 m.
    assert!(
        (0.09..0.13).contains(&size.x) && (0.24..0.28).contains(&size.y) && (0.09..0.13).contains(&size.z),
        "{size}"
    );
    assert!(
        s.scene.objects[0].light.is_some(),
        "emissiveFactor (1,1,1) x the emissive texture"
    );
}

#[test]
fn normal_tangent_test_is_double_sided() {
    let Some(p) = shared("gltf-NormalTangentTest/glTF-Binary/NormalTangentTest.glb") else {
        return;
    };
    let s = load(&p);
    assert_eq!(triangles(&s), 7_774, "SOURCE.md");
    assert!(s.scene.objects.iter().all(|o| o.two_sided));
    assert!(metal_rough(&s, 0).3);
    assert!(s.scene.objects[0].light.is_none(), "emissiveFactor (0,0,0): no emitter");
}

// ---- hand-made documents ----

fn base64(bytes: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n =
            (u32::from(c[0]) << 16) | (u32::from(*c.get(1).unwrap_or(&0)) << 8) | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A buffer of `positions` (f32 VEC3) followed by `indices` (u16), as a data: URI, with
/// accessors 0 (positions) and, with indices, 1.
fn geometry(positions: &[[f32; 3]], indices: Option<&[u16]>) -> String {
    let mut bytes: Vec<u8> = positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    let plen = bytes.len();
    let mut views = format!(r#"{{"buffer": 0, "byteOffset": 0, "byteLength": {plen}}}"#);
    let mut accessors = format!(
        r#"{{"bufferView": 0, "componentType": 5126, "count": {}, "type": "VEC3"}}"#,
        positions.len()
    );
    if let Some(idx) = indices {
        bytes.extend(idx.iter().flat_map(|i| i.to_le_bytes()));
        views += &format!(
            r#", {{"buffer": 0, "byteOffset": {plen}, "byteLength": {}}}"#,
            idx.len() * 2
        );
        accessors += &format!(
            r#", {{"bufferView": 1, "componentType": 5123, "count": {}, "type": "SCALAR"}}"#,
            idx.len()
        );
    }
    format!(
        r#""buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
           "bufferViews": [{views}], "accessors": [{accessors}]"#,
        bytes.len(),
        base64(&bytes)
    )
}

const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// A document with one triangle mesh (mesh 0) and `rest` (nodes, scenes, ...).
fn doc(geometry: &str, primitive: &str, rest: &str) -> String {
    format!(
        r#"{{"asset": {{"version": "2.0"}}, {geometry},
            "meshes": [{{"primitives": [{{{primitive}}}]}}], {rest}}}"#
    )
}

fn parse(json: &str) -> SceneFile {
    match parse_gltf(json.as_bytes(), "inline.gltf", Path::new(".")) {
        Ok(s) => s,
        Err(e) => panic!("{e}\n{json}"),
    }
}

fn parse_err(json: &str) -> SceneError {
    match parse_gltf(json.as_bytes(), "inline.gltf", Path::new(".")) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

const ONE_NODE: &str = r#""scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}]"#;

#[test]
fn node_transforms_compose_parent_to_child() {
    // Parent: translate (10, 0, 0) after scaling by 2. Child: translate (0, 1, 0) after a
    // 90 degree turn about +Z. Vertex (1, 0, 0): the turn gives (0, 1, 0), the child's
    // translation (0, 2, 0), the parent's scale (0, 4, 0) and its translation (10, 4, 0);
    // (0, 1, 0) turns to (-1, 0, 0), then (-1, 1, 0), (-2, 2, 0) and (8, 2, 0).
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let rest = format!(
        r#""scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": [
            {{"translation": [10, 0, 0], "scale": [2, 2, 2], "children": [1]}},
            {{"translation": [0, 1, 0], "rotation": [0, 0, {h}, {h}], "mesh": 0}}]"#
    );
    let s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, &rest));
    let Shape::Instance(inst) = &s.scene.objects[0].shape else {
        panic!("expected an instance")
    };
    let m = inst.world_from_local();
    assert_close(m.transform_point3(Vec3::X), Vec3::new(10.0, 4.0, 0.0), 1e-5);
    assert_close(m.transform_point3(Vec3::ZERO), Vec3::new(10.0, 2.0, 0.0), 1e-5);
    assert_close(m.transform_point3(Vec3::Y), Vec3::new(8.0, 2.0, 0.0), 1e-5);
    let (lo, hi) = s.scene.bounds().unwrap();
    assert_close(lo, Vec3::new(8.0, 2.0, 0.0), 1e-5);
    assert_close(hi, Vec3::new(10.0, 4.0, 0.0), 1e-5);
    // The same as one column-major matrix on the parent.
    let want = Affine3A::from_scale_rotation_translation(Vec3::splat(2.0), Quat::IDENTITY, Vec3::new(10.0, 0.0, 0.0))
        * Affine3A::from_rotation_translation(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2), Vec3::Y);
    let cols = glam::Mat4::from(want).to_cols_array();
    let rest = format!(
        r#""scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": [{{"matrix": {cols:?}, "children": [1]}}, {{"mesh": 0}}]"#
    );
    let s2 = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, &rest));
    assert_close(s2.scene.bounds().unwrap().0, lo, 1e-5);
    assert_close(s2.scene.bounds().unwrap().1, hi, 1e-5);
}

#[test]
fn one_mesh_used_by_two_nodes_is_shared() {
    let rest =
        r#""scene": 0, "scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, {"mesh": 0, "translation": [5, 0, 0]}]"#;
    let s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, rest));
    assert_eq!(s.scene.objects.len(), 2);
    let (Shape::Mesh(a), Shape::Instance(b)) = (&s.scene.objects[0].shape, &s.scene.objects[1].shape) else {
        panic!("expected a mesh and an instance")
    };
    let Shape::Mesh(b) = &b.shape else { panic!() };
    assert!(std::sync::Arc::ptr_eq(a, b));
}

/// Front faces (counter-clockwise, glTF's winding) of triangles in the z = 0 plane face +z.
fn all_face_up(s: &SceneFile, points: &[(f32, f32)]) {
    for &(x, y) in points {
        let ray = Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z);
        let hit = s
            .scene
            .intersect(&ray, 1e-4, 10.0)
            .unwrap_or_else(|| panic!("no hit at ({x}, {y})"));
        assert!(hit.surface.normal.z > 0.99, "({x}, {y}): normal {}", hit.surface.normal);
    }
}

#[test]
fn strips_and_fans_become_triangles_with_consistent_winding() {
    // A strip over a row of 5 vertices zig-zagging: 3 triangles, all facing +z.
    let strip = [
        [0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
    ];
    let s = parse(&doc(
        &geometry(&strip, None),
        r#""attributes": {"POSITION": 0}, "mode": 5"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 3);
    // Vertex 0 (0,0), 1 (0,1), 2 (1,0) is clockwise seen from +z; glTF's strip order
    // makes the first triangle (0, 1, 2): flip the strip to make it counter-clockwise.
    let strip_ccw = [
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
    ];
    let s = parse(&doc(
        &geometry(&strip_ccw, None),
        r#""attributes": {"POSITION": 0}, "mode": 5"#,
        ONE_NODE,
    ));
    all_face_up(&s, &[(0.3, 0.3), (0.7, 0.7), (1.3, 0.6)]);
    // A fan around the origin: 4 rim vertices, 3 triangles.
    let fan = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ];
    let s = parse(&doc(
        &geometry(&fan, None),
        r#""attributes": {"POSITION": 0}, "mode": 6"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 3);
    all_face_up(&s, &[(0.8, 0.3), (0.3, 0.8), (-0.3, 0.8)]);
    // Indexed fan: the same through indices.
    let s = parse(&doc(
        &geometry(&fan, Some(&[0, 1, 2, 3, 4])),
        r#""attributes": {"POSITION": 0}, "indices": 1, "mode": 6"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 3);
    // Points and lines are skipped with a warning (and then there is nothing to render).
    let e = parse_err(&doc(
        &geometry(&fan, None),
        r#""attributes": {"POSITION": 0}, "mode": 1"#,
        ONE_NODE,
    ));
    assert!(e.message.contains("no triangles"), "{e}");
}

#[test]
fn missing_indices_mean_consecutive_triangles() {
    let six = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
    ];
    let s = parse(&doc(
        &geometry(&six, None),
        r#""attributes": {"POSITION": 0}"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 2);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    all_face_up(&s, &[(0.2, 0.2), (2.2, 0.2)]);
    // With u16 indices, the same two triangles.
    let s = parse(&doc(
        &geometry(&six, Some(&[0, 1, 2, 3, 4, 5])),
        r#""attributes": {"POSITION": 0}, "indices": 1"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 2);
    // Left-over indices are warned about.
    let s = parse(&doc(
        &geometry(&six, Some(&[0, 1, 2, 3])),
        r#""attributes": {"POSITION": 0}, "indices": 1"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 1);
    assert!(s.warnings.iter().any(|w| w.contains("left over")), "{:?}", s.warnings);
}

#[test]
fn texcoords_are_flipped_to_glints_bottom_left_origin() {
    // One triangle with uvs (0, 0), (1, 0), (0, 1): glTF's (0, 0) is the image's top-left,
    // so glint's uv there must be (0, 1).
    let mut bytes: Vec<u8> = TRI.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    bytes.extend([0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0].iter().flat_map(|f| f.to_le_bytes()));
    let g = format!(
        r#""buffers": [{{"byteLength": 60, "uri": "data:application/octet-stream;base64,{}"}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}},
            {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]"#,
        base64(&bytes)
    );
    let s = parse(&doc(&g, r#""attributes": {"POSITION": 0, "TEXCOORD_0": 1}"#, ONE_NODE));
    for (x, y, uv) in [
        (0.01, 0.01, glam::Vec2::new(0.0, 1.0)),
        (0.98, 0.01, glam::Vec2::new(1.0, 1.0)),
        (0.01, 0.98, glam::Vec2::ZERO),
    ] {
        let hit = s
            .scene
            .intersect(&Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z), 1e-4, 10.0)
            .unwrap();
        assert!(
            (hit.surface.uv - uv).abs().max_element() < 0.03,
            "at ({x}, {y}): uv {} for {uv}",
            hit.surface.uv
        );
    }
}

#[test]
fn khr_lights_punctual_convert_one_to_one() {
    // 90 degrees about +Y turns -Z (a light's direction) into -X.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let rest = format!(
        r#""extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {{"KHR_lights_punctual": {{"lights": [
            {{"type": "point", "color": [1, 0.5, 0.25], "intensity": 10}},
            {{"type": "spot", "intensity": 20, "spot": {{"innerConeAngle": 0.2, "outerConeAngle": 0.5}}}},
            {{"type": "directional", "intensity": 3}}]}}}},
        "scene": 0, "scenes": [{{"nodes": [0, 1, 2, 3]}}],
        "nodes": [{{"mesh": 0}},
            {{"translation": [1, 2, 3], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}},
            {{"translation": [0, 5, 0], "rotation": [0, {h}, 0, {h}], "extensions": {{"KHR_lights_punctual": {{"light": 1}}}}}},
            {{"rotation": [0, {h}, 0, {h}], "extensions": {{"KHR_lights_punctual": {{"light": 2}}}}}}]"#
    );
    let s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, &rest));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let lights: Vec<&Light> = s.scene.lights.iter().map(|l| &l.light).collect();
    assert_eq!(lights.len(), 3, "no viewer key light when the file has lights");
    assert_eq!(s.scene.sky, Sky::default());
    let Light::Point { position, intensity } = lights[0] else {
        panic!("{:?}", lights[0])
    };
    assert_close(*position, Vec3::new(1.0, 2.0, 3.0), 1e-6);
    // candela taken as W/sr, times the colour.
    assert_close(*intensity, Vec3::new(10.0, 5.0, 2.5), 1e-6);
    let Light::Spot {
        position,
        direction,
        intensity,
        cos_falloff_start,
        cos_cutoff,
    } = lights[1]
    else {
        panic!("{:?}", lights[1])
    };
    assert_close(*position, Vec3::new(0.0, 5.0, 0.0), 1e-6);
    assert_close(*direction, Vec3::NEG_X, 1e-6);
    assert_close(*intensity, Vec3::splat(20.0), 1e-6);
    assert!((cos_falloff_start - 0.2f32.cos()).abs() < 1e-6 && (cos_cutoff - 0.5f32.cos()).abs() < 1e-6);
    let Light::Directional { direction, irradiance } = lights[2] else {
        panic!("{:?}", lights[2])
    };
    assert_close(*direction, Vec3::NEG_X, 1e-6);
    // lux taken as W/m^2.
    assert_close(*irradiance, Vec3::splat(3.0), 1e-6);
}

#[test]
fn camera_yfov_aspect_and_pose() {
    let rest = r#""cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 2.0, "znear": 0.1}}],
        "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"translation": [0, 0, 5], "camera": 0}]"#;
    let s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, rest));
    assert!(
        (s.camera.vfov_degrees - 0.5f32.to_degrees()).abs() < 1e-4,
        "{}",
        s.camera.vfov_degrees
    );
    assert_eq!((s.camera.width, s.camera.height), (640, 320));
    assert_close(s.camera.eye, Vec3::new(0.0, 0.0, 5.0), 1e-6);
    assert_close((s.camera.look_at - s.camera.eye).normalize(), Vec3::NEG_Z, 1e-6);
    assert!(s.camera.up.dot(Vec3::Y) > 0.99);
    // Orthographic: a warning and a perspective camera at the same place.
    let rest = r#""cameras": [{"type": "orthographic", "orthographic": {"xmag": 2, "ymag": 1, "znear": 0.1, "zfar": 10}}],
        "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0}, {"translation": [0, 0, 5], "camera": 0}]"#;
    let s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, rest));
    assert!(
        s.warnings.iter().any(|w| w.contains("cameras[0].orthographic")),
        "{:?}",
        s.warnings
    );
    assert_close(s.camera.eye, Vec3::new(0.0, 0.0, 5.0), 1e-6);
    assert_eq!(s.camera.vfov_degrees, DEFAULT_FOV);
}

#[test]
fn required_extensions_glint_lacks_are_an_error() {
    let rest = format!(r#""extensionsRequired": ["KHR_draco_mesh_compression", "KHR_lights_punctual"], {ONE_NODE}"#);
    let e = parse_err(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, &rest));
    assert_eq!(e.field, "extensionsRequired");
    assert!(e.message.contains("KHR_draco_mesh_compression"), "{e}");
    assert!(!e.message.contains("requires KHR_lights_punctual"), "{e}");
    // Used but not required: one warning each.
    let rest = format!(r#""extensionsUsed": ["KHR_materials_clearcoat", "KHR_materials_sheen"], {ONE_NODE}"#);
    let s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, &rest));
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    assert!(s.warnings[0].starts_with("inline.gltf: extensionsUsed[0]: ") && s.warnings[0].contains("clearcoat"));
}

#[test]
fn out_of_range_accessors_are_errors_naming_the_field() {
    let e = parse_err(&doc(
        &geometry(&TRI, None),
        r#""attributes": {"POSITION": 7}"#,
        ONE_NODE,
    ));
    assert!(e.field.starts_with("meshes[0].primitives[0].attributes"), "{e}");
    assert!(e.message.contains("out of range"), "{e}");
    // An accessor whose count needs more bytes than its view has.
    let g = geometry(&TRI, None).replace(r#""count": 3"#, r#""count": 4000000000"#);
    let e = parse_err(&doc(&g, r#""attributes": {"POSITION": 0}"#, ONE_NODE));
    assert_eq!(e.field, "accessors[0]", "{e}");
    assert!(e.message.contains("do not fit"), "{e}");
    // A view past the end of its buffer.
    let g = geometry(&TRI, None).replace(
        r#""byteOffset": 0, "byteLength": 36"#,
        r#""byteOffset": 30, "byteLength": 36"#,
    );
    let e = parse_err(&doc(&g, r#""attributes": {"POSITION": 0}"#, ONE_NODE));
    assert_eq!(e.field, "bufferViews[0]", "{e}");
    // Index values out of range are skipped triangles, with a warning.
    let s = parse(&doc(
        &geometry(&TRI, Some(&[0, 1, 2, 0, 1, 9])),
        r#""attributes": {"POSITION": 0}, "indices": 1"#,
        ONE_NODE,
    ));
    assert_eq!(triangles(&s), 1);
    assert!(
        s.warnings.iter().any(|w| w.contains("out of range")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn json_errors_have_line_and_column() {
    let e = parse_err("{\"asset\": {\"version\": \"2.0\"},\n  \"nodes\": [ {\"mesh\": } ]\n}");
    assert_eq!(e.line, 2, "{e}");
    assert!(e.column > 0);
    let e = parse_err(
        r#"{"asset": {"version": "2.0"}, "materials": [{}, {}, {"pbrMetallicRoughness": {"baseColorTexture": {"index": 4}}}]}"#,
    );
    assert_eq!(
        e.field, "materials[2].pbrMetallicRoughness.baseColorTexture.index",
        "{e}"
    );
}

#[test]
fn missing_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.gltf");
    std::fs::write(
        &p,
        r#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36, "uri": "missing%20file.bin"}]}"#,
    )
    .unwrap();
    let e = load_gltf(&p).unwrap_err();
    assert_eq!(e.field, "buffers[0].uri");
    assert!(e.message.contains("missing file.bin"), "{e}");
    // A missing image.
    let json = doc(
        &geometry(&TRI, None),
        r#""attributes": {"POSITION": 0}, "material": 0"#,
        &format!(
            r#"{ONE_NODE}, "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
            "textures": [{{"source": 0}}], "images": [{{"uri": "nowhere.png"}}]"#
        ),
    );
    std::fs::write(&p, json).unwrap();
    let e = load_gltf(&p).unwrap_err();
    assert_eq!(e.field, "images[0]");
    assert!(e.message.contains("nowhere.png"), "{e}");
}

#[test]
fn material_parameters_and_warnings() {
    let json = doc(
        &geometry(&TRI, None),
        r#""attributes": {"POSITION": 0}, "material": 0"#,
        &format!(
            r#"{ONE_NODE}, "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_emissive_strength"],
            "materials": [{{"name": "glow", "doubleSided": true, "alphaMode": "MASK",
                "pbrMetallicRoughness": {{"baseColorFactor": [0.1, 0.2, 0.3, 1], "metallicFactor": 0.25, "roughnessFactor": 0.5}},
                "emissiveFactor": [1, 0.5, 0],
                "extensions": {{"KHR_materials_transmission": {{"transmissionFactor": 0.75}},
                    "KHR_materials_ior": {{"ior": 1.33}},
                    "KHR_materials_emissive_strength": {{"emissiveStrength": 4}}}}}}]"#
        ),
    );
    let s = parse(&json);
    let Material::MetalRough {
        base_color,
        metallic,
        roughness,
        transmission,
        ior,
        normal_map,
    } = &s.scene.materials[s.scene.objects[0].material as usize]
    else {
        panic!()
    };
    assert_eq!(*base_color, Texture::Constant(Vec3::new(0.1, 0.2, 0.3)));
    assert_eq!(*metallic, Texture::Constant(Vec3::splat(0.25)));
    assert_eq!(*roughness, Texture::Constant(Vec3::splat(0.5)));
    assert_eq!((*transmission, *ior), (0.75, 1.33));
    assert!(normal_map.is_none());
    assert!(s.scene.objects[0].two_sided);
    let light = s.scene.objects[0].light.expect("emissive");
    let Light::Mesh(m) = &s.scene.lights[light as usize].light else {
        panic!()
    };
    assert_close(m.radiance, Vec3::new(4.0, 2.0, 0.0), 1e-6);
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0].contains("materials[0].alphaMode") && s.warnings[0].contains("opaque"));
}

#[test]
fn glb_containers_are_checked() {
    for bytes in [
        &b"glTF"[..],
        b"glTF\x02\0\0\0\x04\0\0\0",
        b"glTF\x02\0\0\0\xff\xff\xff\xff",
        b"glTF\x01\0\0\0\x0c\0\0\0",
        b"glTF\x02\0\0\0\x18\0\0\0\xff\0\0\0JSON{}  ",
    ] {
        let e = parse_gltf(bytes, "x.glb", Path::new(".")).unwrap_err();
        assert!(!e.message.is_empty());
    }
}

// ---- robustness ----

fn real_files() -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for rel in [
        "gltf-Box/glTF/Box.gltf",
        "gltf-Box/glTF-Binary/Box.glb",
        "gltf-BoxTextured/glTF/BoxTextured.gltf",
        "gltf-BoxTextured/glTF-Binary/BoxTextured.glb",
    ] {
        let p = Path::new(SHARED).join(rel);
        if let Ok(b) = std::fs::read(&p) {
            out.push((p.parent().unwrap().to_path_buf(), b));
        }
    }
    out
}

#[derive(Clone, Debug)]
enum Mutation {
    Set(usize, u8),
    Digit(usize, u8),
    Truncate(usize),
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::Set(a, b)),
        (any::<usize>(), 0u8..10).prop_map(|(a, b)| Mutation::Digit(a, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), 1usize..64).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (
            any::<usize>(),
            prop::collection::vec(
                prop_oneof![Just(b'9'), Just(b'-'), Just(b','), Just(b'"'), Just(b'['), any::<u8>()],
                1..8
            )
        )
            .prop_map(|(a, v)| Mutation::Insert(a, v)),
    ]
}

fn apply(bytes: &[u8], ms: &[Mutation]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for m in ms {
        if b.is_empty() {
            break;
        }
        let n = b.len();
        match m {
            Mutation::Set(a, v) => b[a % n] = *v,
            // Numbers are where the lengths, offsets, counts and indices are.
            Mutation::Digit(a, d) => {
                let digits: Vec<usize> = (0..n).filter(|&i| b[i].is_ascii_digit()).collect();
                if !digits.is_empty() {
                    b[digits[a % digits.len()]] = b'0' + d;
                }
            }
            Mutation::Truncate(a) => b.truncate(a % n),
            Mutation::Delete(a, k) => {
                let s = a % n;
                b.drain(s..(s + k).min(n));
            }
            Mutation::Insert(a, v) => {
                let s = a % n;
                b.splice(s..s, v.iter().copied());
            }
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn mutated_real_files_never_panic(which in any::<usize>(), ms in prop::collection::vec(mutation(), 1..5)) {
        let files = real_files();
        if files.is_empty() {
            return Ok(());
        }
        let (dir, bytes) = &files[which % files.len()];
        let mutated = apply(bytes, &ms);
        match parse_gltf(&mutated, "mutated.gltf", dir) {
            Ok(s) => prop_assert!(s.camera.width >= 1),
            Err(e) => prop_assert!(!e.message.is_empty()),
        }
    }
}

// ---- Khronos TextureSettingsTest: a self-checking conformance model ----

/// The rows of TextureSettingsTest, top to bottom, with each row's extent along world y
/// (from its mesh); its "Test" boxes span x in [0.005, 0.905], "Sample pass" x in [2.151, 3.051].
const SETTINGS_ROWS: [(&str, f32, f32); 8] = [
    ("single-sided", 2.095, 2.995),
    ("double-sided", 1.07, 1.97),
    ("texture clamp s", 0.017, 0.917),
    ("texture clamp t", -1.02, -0.12),
    ("texture repeat s", -2.054, -1.154),
    ("texture repeat t", -3.091, -2.191),
    ("texture mirror s", -4.128, -3.228),
    ("texture mirror t", -5.165, -4.265),
];

/// Renders the two columns seen straight on (a narrow field of view from far away, so a
/// world rectangle in the board's plane z = 0 maps to a pixel rectangle) and returns, per
/// row, the mean colour of the middle 60% of its (Test, Sample pass) boxes in the image and
/// in the first-hit albedo (the path tracer's; zero for Whitted).
type BoxPair = (Vec3, Vec3);
fn settings_boxes(s: &SceneFile, integrator: Integrator) -> Vec<(BoxPair, BoxPair)> {
    use glint_core::camera::Camera;
    use glint_core::film::{Accumulator, Film};
    use glint_core::render::{render_progressive, RenderControl, RenderSettings};
    let (cx, cy, half, dist) = (1.528f32, -1.085f32, 4.3f32, 20.0f32);
    let (w, h) = (64u32, 160u32);
    let vfov = 2.0 * (half / dist).atan().to_degrees();
    let camera = Camera::new(Vec3::new(cx, cy, dist), Vec3::new(cx, cy, 0.0), Vec3::Y, vfov, w, h).unwrap();
    let settings = RenderSettings {
        integrator,
        spp: 32,
        ..s.render
    };
    let mut scene = s.scene.clone();
    scene.build_accel(glint_core::scene::Accel::default());
    let mut acc = Accumulator::new(w, h);
    render_progressive(&scene, &camera, &settings, &mut acc, &RenderControl::new(&|_| {})).unwrap();
    let (film, albedo) = (acc.film(), acc.aux_films().0);
    let px_per_unit = h as f32 / 2.0 / half;
    let mean = |f: &Film, x0: f32, x1: f32, (y0, y1): (f32, f32)| {
        let inset = |a: f32, b: f32| (a + 0.2 * (b - a), b - 0.2 * (b - a));
        let ((x0, x1), (y0, y1)) = (inset(x0, x1), inset(y0, y1));
        let col = |x: f32| w as f32 / 2.0 + (x - cx) * px_per_unit;
        let row = |y: f32| h as f32 / 2.0 - (y - cy) * px_per_unit;
        let (mut sum, mut n) = (Vec3::ZERO, 0);
        for py in row(y1).ceil() as u32..row(y0).floor() as u32 {
            for px in col(x0).ceil() as u32..col(x1).floor() as u32 {
                sum += f.get(px, py);
                n += 1;
            }
        }
        assert!(n >= 25, "only {n} pixels in a box");
        sum / n as f32
    };
    let pair = |f: &Film, rows: (f32, f32)| (mean(f, 0.005, 0.905, rows), mean(f, 2.151, 3.051, rows));
    SETTINGS_ROWS
        .iter()
        .map(|&(_, y0, y1)| (pair(&film, (y0, y1)), pair(&albedo, (y0, y1))))
        .collect()
}

fn chromaticity(c: Vec3) -> Vec3 {
    c / (c.x + c.y + c.z).max(1e-6)
}

/// Each Test box looks like its Sample pass neighbour, in both integrators. Tolerances: the
/// boxes of a row show the same texels under the same light, so they differ by noise and
/// by where the texels fall on the pixels: measured at most 0.05 (relative colour,
/// chromaticity) and 0.03 (albedo). Each failure mode (culling off, wrapS used for t: a red
/// X, a solid red box, or black) measured at least 0.4 on the same scales. The bounds sit
/// between: 0.15 relative, 0.12 chromaticity, 0.1 albedo. The single-sided row is the
/// exception in brightness: the wrong-way polygon is invisible from the camera but its front
/// faces the check, so it shades it from the lights (as in any renderer that casts shadows;
/// the Khronos screenshot is unlit). There its colour (chromaticity) is compared, and in the
/// path tracer its first-hit albedo, which the conformance test is about.
#[test]
fn texture_settings_test_boxes_match_their_sample_pass() {
    let Some(p) = shared("gltf-TextureSettingsTest/glTF/TextureSettingsTest.gltf") else {
        return;
    };
    let s = load(&p);
    assert!(!s.warnings.iter().any(|w| w.contains("wrapS")), "{:?}", s.warnings);
    for integrator in [Integrator::Path, Integrator::Whitted] {
        let boxes = settings_boxes(&s, integrator);
        for ((name, _, _), ((test, sample), (test_albedo, sample_albedo))) in SETTINGS_ROWS.iter().zip(boxes) {
            let what = format!("{integrator:?}, row '{name}': Test {test} vs Sample pass {sample}");
            println!("{what}; albedo {test_albedo} vs {sample_albedo}");
            if *name == "single-sided" {
                let d = (chromaticity(test) - chromaticity(sample)).abs().max_element();
                assert!(d <= 0.12, "{what}: chromaticity differs by {d}");
                assert!(test.y >= 0.1 * sample.y, "{what}: black");
            } else {
                let d = ((test - sample).abs() / sample.max(Vec3::splat(0.02))).max_element();
                assert!(d <= 0.15, "{what}: differs by {d} relative");
            }
            assert_close(test_albedo, sample_albedo, 0.1);
        }
    }
}

// ---- single-sided materials, sampler wrap per axis ----

/// TRI (counter-clockwise seen from +z: its front faces +z) with `material`, on a node
/// with `node` properties.
fn culling_doc(materials: &str, node: &str) -> SceneFile {
    parse(&doc(
        &geometry(&TRI, None),
        r#""attributes": {"POSITION": 0}, "material": 0"#,
        &format!(
            r#""scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0 {node}}}], "materials": [{materials}]"#
        ),
    ))
}

#[test]
fn single_sided_triangles_are_invisible_from_behind_for_every_ray() {
    let front = Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z);
    let back = Ray::new(Vec3::new(0.2, 0.2, -1.0), Vec3::Z);
    let mut s = culling_doc("{}", "");
    for accel in [glint_core::scene::Accel::None, glint_core::scene::Accel::Bvh] {
        s.scene.build_accel(accel);
        assert!(s.scene.intersect(&front, 0.0, 10.0).is_some(), "{accel:?}");
        assert!(s.scene.occluded(&front, 0.0, 10.0, None).is_some());
        assert!(
            s.scene.intersect(&back, 0.0, 10.0).is_none(),
            "{accel:?}: the back is seen"
        );
        assert!(
            s.scene.occluded(&back, 0.0, 10.0, None).is_none(),
            "{accel:?}: the back shadows"
        );
    }
    // Double-sided: both sides are hit.
    let s = culling_doc(r#"{"doubleSided": true}"#, "");
    assert!(s.scene.intersect(&back, 0.0, 10.0).is_some());
    assert!(s.scene.occluded(&back, 0.0, 10.0, None).is_some());
    // A mirroring node (negative determinant) flips the winding in world space; glTF
    // defines the front by it, so the front still faces +z.
    let s = culling_doc("{}", r#", "scale": [-1, 1, 1]"#);
    let (front, back) = (
        Ray::new(Vec3::new(-0.2, 0.2, 1.0), Vec3::NEG_Z),
        Ray::new(Vec3::new(-0.2, 0.2, -1.0), Vec3::Z),
    );
    assert!(s.scene.intersect(&front, 0.0, 10.0).is_some());
    assert!(s.scene.intersect(&back, 0.0, 10.0).is_none());
    // No material: glTF's default material is single-sided too.
    let s = parse(&doc(
        &geometry(&TRI, None),
        r#""attributes": {"POSITION": 0}"#,
        ONE_NODE,
    ));
    assert!(s.scene.intersect(&back, 0.0, 10.0).is_none());
}

/// Writes a 2x2 PNG (top row red, green; bottom row blue, white) into `dir`.
fn write_png(dir: &Path) {
    let texels = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]];
    let tone = glint_io::image_out::ToneMap::Clamp;
    glint_io::image_out::write_image(&dir.join("t.png"), 2, 2, &texels, tone, 0.0).unwrap();
}

/// A unit square (corners in glTF uv (0, 0) to (`u`, `v`)) with the base colour texture t.png
/// under `samplers[0]`, in a temp dir.
fn textured_square(dir: &Path, sampler: &str, (u, v): (f32, f32), extra: &str) -> SceneFile {
    write_png(dir);
    let positions = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    // glTF's v grows downwards: the square's top edge (y = 1) has v = 0.
    let uvs = [[0.0f32, v], [u, v], [u, 0.0], [0.0, 0.0]];
    let mut bytes: Vec<u8> = positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    bytes.extend(uvs.iter().flatten().flat_map(|f| f.to_le_bytes()));
    bytes.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes()));
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}},
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
            {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"}},
            {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
            {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1 {extra}}}, "indices": 2, "material": 0}}]}}],
        "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
        "samplers": [{sampler}], "textures": [{{"source": 0, "sampler": 0}}], "images": [{{"uri": "t.png"}}],
        {ONE_NODE}}}"#,
        bytes.len(),
        base64(&bytes)
    );
    let p = dir.join("square.gltf");
    std::fs::write(&p, json).unwrap();
    load_gltf(&p).unwrap()
}

/// The base colour where a ray straight down hits the square at (x, y).
fn base_colour_at(s: &SceneFile, x: f32, y: f32) -> Vec3 {
    let hit = s
        .scene
        .intersect(&Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z), 0.0, 10.0)
        .expect("the square");
    metal_rough(s, hit.object as usize).0.eval(hit.surface.uv)
}

#[test]
fn sampler_wrap_s_and_t_apply_per_axis() {
    use glint_core::image_texture::Wrap;
    let dir = tempfile::tempdir().unwrap();
    // uv (0, 0) to (2, 2): the texture's 2x2 texels tile across the square, 4x4 texels.
    // Clamp in s (columns), mirror in t (rows).
    let s = textured_square(dir.path(), r#"{"wrapS": 33071, "wrapT": 33648}"#, (2.0, 2.0), "");
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let Texture::Image { image, .. } = metal_rough(&s, 0).0 else {
        panic!("an image texture")
    };
    assert_eq!((image.wrap, image.wrap_v), (Wrap::Clamp, Wrap::Mirror));
    // Texel centres at x, y = 1/8, 3/8, 5/8, 7/8. The top-left quarter is the image itself.
    let at = |x: f32, y: f32| base_colour_at(&s, x, y);
    assert_close(at(0.125, 0.875), Vec3::X, 1e-3);
    assert_close(at(0.375, 0.875), Vec3::Y, 1e-3);
    // Beyond u = 1 the right column repeats (clamp): green on top, white below.
    assert_close(at(0.875, 0.875), Vec3::Y, 1e-3);
    assert_close(at(0.875, 0.625), Vec3::ONE, 1e-3);
    // Beyond v = 1 the rows come back mirrored: the bottom row first (blue), then red.
    assert_close(at(0.125, 0.375), Vec3::Z, 1e-3);
    assert_close(at(0.125, 0.125), Vec3::X, 1e-3);
    // The other way round: repeat in s, clamp in t.
    let s = textured_square(dir.path(), r#"{"wrapS": 10497, "wrapT": 33071}"#, (2.0, 2.0), "");
    let at = |x: f32, y: f32| base_colour_at(&s, x, y);
    assert_close(at(0.625, 0.875), Vec3::X, 1e-3);
    assert_close(at(0.625, 0.125), Vec3::Z, 1e-3);
    assert_close(at(0.875, 0.125), Vec3::ONE, 1e-3);
}

// ---- cameras ----

#[test]
fn every_camera_node_is_listed_and_selectable_by_name_or_index() {
    let rest = r#""cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "aspectRatio": 2.0, "znear": 0.1}},
            {"name": "wide", "type": "perspective", "perspective": {"yfov": 1.0, "znear": 0.1}}],
        "scene": 0, "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [{"mesh": 0}, {"name": "front", "translation": [0, 0, 5], "camera": 0},
            {"translation": [0, 0, 9], "camera": 1}, {"translation": [0, 0, 7], "camera": 0}]"#;
    let mut s = parse(&doc(&geometry(&TRI, None), r#""attributes": {"POSITION": 0}"#, rest));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let names: Vec<&str> = s.cameras.iter().map(|c| c.name.as_str()).collect();
    // The node's name, else the camera's, else where the node is.
    assert_eq!(names, ["front", "wide", "nodes[3]"]);
    assert_eq!(s.camera, s.cameras[0].camera, "the first camera met is the default");
    s.select_camera("wide").unwrap();
    assert_close(s.camera.eye, Vec3::new(0.0, 0.0, 9.0), 1e-6);
    assert!((s.camera.vfov_degrees - 1f32.to_degrees()).abs() < 1e-4);
    s.select_camera("2").unwrap();
    assert_close(s.camera.eye, Vec3::new(0.0, 0.0, 7.0), 1e-6);
    assert_eq!((s.camera.width, s.camera.height), (640, 320), "camera 0's aspect ratio");
    let e = s.select_camera("back").unwrap_err();
    assert!(e.contains("0 'front', 1 'wide', 2 'nodes[3]'"), "{e}");
    // No camera: the framing camera, listed as the one camera.
    let s = parse(&doc(
        &geometry(&TRI, None),
        r#""attributes": {"POSITION": 0}"#,
        ONE_NODE,
    ));
    assert_eq!(s.cameras.len(), 1);
    assert_eq!((s.cameras[0].name.as_str(), s.cameras[0].camera), ("default", s.camera));
}

// ---- vertex colours ----

/// TRI with COLOR_0 from `color_bytes` (accessor 1: `accessor` JSON, after the positions).
fn coloured_triangle(color_bytes: &[u8], accessor: &str, material: &str) -> String {
    let mut bytes: Vec<u8> = TRI.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    bytes.extend(color_bytes);
    format!(
        r#"{{"asset": {{"version": "2.0"}},
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": {}}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}}, {{"bufferView": 1, "count": 3, {accessor}}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "COLOR_0": 1}}, "material": 0}}]}}],
        "materials": [{material}], {ONE_NODE}}}"#,
        bytes.len(),
        base64(&bytes),
        color_bytes.len()
    )
}

#[test]
fn vertex_colours_multiply_the_base_colour() {
    // Float RGB: red, green, blue corners.
    let rgb: Vec<u8> = [1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let base = r#"{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1, 1, 1], "metallicFactor": 0}}"#;
    let s = parse(&coloured_triangle(
        &rgb,
        r#""componentType": 5126, "type": "VEC3""#,
        base,
    ));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let at = |s: &SceneFile, x: f32, y: f32| {
        let ray = Ray::new(Vec3::new(x, y, 1.0), Vec3::NEG_Z);
        s.scene.intersect(&ray, 0.0, 10.0).unwrap().surface.color
    };
    // At (0.25, 0.5) the barycentrics of the corners (0, 0), (1, 0), (0, 1) are 0.25, 0.25, 0.5.
    assert_close(at(&s, 0.25, 0.5), Vec3::new(0.25, 0.25, 0.5), 1e-5);
    // Normalized unsigned bytes, RGBA (alpha unused): 255 is 1, 51 is 0.2.
    let rgba = [255u8, 51, 0, 7, 255, 51, 0, 7, 255, 51, 0, 7];
    let acc = r#""componentType": 5121, "normalized": true, "type": "VEC4""#;
    let s = parse(&coloured_triangle(&rgba, acc, base));
    assert_close(at(&s, 0.3, 0.3), Vec3::new(1.0, 0.2, 0.0), 1e-6);
    // Both integrators see base colour x vertex colour, (0.5, 0.2, 0): green 0.4 of red and
    // no blue in Whitted's diffuse; the path tracer's principled BSDF adds its white
    // specular layer (a few %).
    for integrator in [Integrator::Whitted, Integrator::Path] {
        let mut scene = s.scene.clone();
        scene.build_accel(glint_core::scene::Accel::default());
        let camera =
            glint_core::camera::Camera::new(Vec3::new(0.3, 0.3, 2.0), Vec3::new(0.3, 0.3, 0.0), Vec3::Y, 5.0, 4, 4)
                .unwrap();
        let settings = glint_core::render::RenderSettings {
            integrator,
            spp: 4,
            ..s.render
        };
        let (film, _) = glint_core::render::render(&scene, &camera, &settings, &|_| {}).unwrap();
        let c = film.mean();
        let tol = if integrator == Integrator::Whitted { 1e-4 } else { 0.1 };
        assert!(
            c.x > 0.0 && c.z <= tol * c.x && (c.y / c.x - 0.4).abs() <= tol,
            "{integrator:?}: {c}"
        );
    }
    // Unnormalized bytes are not colours glTF allows.
    let e = parse_err(&coloured_triangle(
        &rgba,
        r#""componentType": 5121, "type": "VEC4""#,
        base,
    ));
    assert_eq!(e.field, "meshes[0].primitives[0].attributes[\"COLOR_0\"]");
    assert!(e.message.contains("normalized"), "{e}");
}

/// Writes an 8x1 PNG `name` (left half `left`, right half `right`, sRGB) into `dir`: the
/// bilinear lookup blends the halves only for u in [7/16, 9/16].
fn write_two_texel_png(dir: &Path, name: &str, left: f32, right: f32) {
    let texels: Vec<[f32; 3]> = (0..8).map(|i| [if i < 4 { left } else { right }; 3]).collect();
    let tone = glint_io::image_out::ToneMap::Clamp;
    glint_io::image_out::write_image(&dir.join(name), 8, 1, &texels, tone, 0.0).unwrap();
}

/// A scene of two unit squares: an emitter at z = 1 facing down (-z) over x, y in [0, 1],
/// glTF uv u = x, with `emission` (material JSON members) and a diffuse grey floor at z = 0
/// facing up, twice as large (x, y in [-0.5, 1.5]). No other lights.
fn emitter_over_floor(dir: &Path, emission: &str) -> SceneFile {
    // Emitter: corners (0,0,1) (0,1,1) (1,1,1) (1,0,1), wound to face -z.
    let e = [[0.0f32, 0.0, 1.0], [0.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 0.0, 1.0]];
    let f = [
        [-0.5f32, -0.5, 0.0],
        [1.5, -0.5, 0.0],
        [1.5, 1.5, 0.0],
        [-0.5, 1.5, 0.0],
    ];
    let uvs = [[0.0f32, 1.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
    let mut bytes: Vec<u8> = e.iter().chain(&f).flatten().flat_map(|x| x.to_le_bytes()).collect();
    bytes.extend(uvs.iter().flatten().flat_map(|x| x.to_le_bytes()));
    bytes.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes()));
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {{"KHR_lights_punctual": {{"lights": [{{"type": "point", "intensity": 0}}]}}}},
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 48}},
            {{"buffer": 0, "byteOffset": 96, "byteLength": 32}}, {{"buffer": 0, "byteOffset": 128, "byteLength": 12}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"}},
            {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"}},
            {{"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}},
            {{"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 2}}, "indices": 3, "material": 0}}]}},
            {{"primitives": [{{"attributes": {{"POSITION": 1}}, "indices": 3, "material": 1}}]}}],
        "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}, {emission}}},
            {{"pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0, "roughnessFactor": 1}}}}],
        "samplers": [{{"magFilter": 9728, "wrapS": 33071, "wrapT": 33071}}],
        "textures": [{{"source": 0, "sampler": 0}}, {{"source": 1, "sampler": 0}}],
        "images": [{{"uri": "half.png"}}, {{"uri": "flat.png"}}],
        "scene": 0, "scenes": [{{"nodes": [0, 1, 2]}}], "nodes": [{{"mesh": 0}}, {{"mesh": 1}},
            {{"extensions": {{"KHR_lights_punctual": {{"light": 0}}}}, "translation": [0, 0, -5]}}]}}"#,
        bytes.len(),
        base64(&bytes)
    );
    let p = dir.join("emitter.gltf");
    std::fs::write(&p, json).unwrap();
    load_gltf(&p).unwrap()
}

/// Renders `s` with the path tracer (NEE and MIS) through a camera at `eye` looking at
/// `at`, 32 x 32 pixels, `spp` samples.
fn render_view(
    s: &SceneFile,
    eye: Vec3,
    at: Vec3,
    up: Vec3,
    spp: u32,
    integrator: Integrator,
) -> glint_core::film::Film {
    use glint_core::camera::Camera;
    use glint_core::film::Accumulator;
    use glint_core::render::{render_progressive, RenderControl, RenderSettings};
    let camera = Camera::new(eye, at, up, 40.0, 32, 32).unwrap();
    let settings = RenderSettings {
        integrator,
        spp,
        ..s.render
    };
    let mut scene = s.scene.clone();
    scene.sky = Sky::default();
    scene.build_accel(glint_core::scene::Accel::default());
    let mut acc = Accumulator::new(32, 32);
    render_progressive(&scene, &camera, &settings, &mut acc, &RenderControl::new(&|_| {})).unwrap();
    acc.film()
}

/// Mean of the film's pixels in columns `x0..x1`, rows `y0..y1`.
fn film_mean(f: &glint_core::film::Film, (x0, x1): (u32, u32), (y0, y1): (u32, u32)) -> Vec3 {
    let mut sum = Vec3::ZERO;
    for y in y0..y1 {
        for x in x0..x1 {
            sum += f.get(x, y);
        }
    }
    sum / ((x1 - x0) * (y1 - y0)) as f32
}

const HALF_EMISSION: &str = r#""emissiveFactor": [1, 0.5, 0.25], "emissiveTexture": {"index": 0},
    "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2}}"#;

#[test]
fn emissive_textures_vary_the_emitted_radiance() {
    let dir = tempfile::tempdir().unwrap();
    write_two_texel_png(dir.path(), "half.png", 0.0, 1.0);
    write_two_texel_png(dir.path(), "flat.png", 1.0, 1.0);
    let s = emitter_over_floor(dir.path(), HALF_EMISSION);
    assert!(!s.warnings.iter().any(|w| w.contains("emissive")), "{:?}", s.warnings);
    let light = s.scene.objects[0].light.expect("an emitter");
    let Light::Mesh(m) = &s.scene.lights[light as usize].light else {
        panic!("expected a mesh light")
    };
    assert!(m.is_textured());
    let factor = Vec3::new(2.0, 1.0, 0.5);
    let mut up_right_is_white = false;
    // The camera below the emitter looking up (+z), x to the right: the image's left half
    // sees the black texel, the right half factor x white.
    for integrator in [Integrator::Path, Integrator::Whitted] {
        let f = render_view(
            &s,
            Vec3::new(0.5, 0.5, 0.2),
            Vec3::new(0.5, 0.5, 1.0),
            Vec3::Y,
            4,
            integrator,
        );
        // 40 degrees at distance 0.8 spans about 0.58 units: the whole view is the emitter.
        // Columns 2..10 and 22..30 see u in about [0.25, 0.39] and [0.61, 0.75].
        let (left, right) = (film_mean(&f, (2, 10), (4, 28)), film_mean(&f, (22, 30), (4, 28)));
        let (dark, bright) = if left.max_element() < right.max_element() {
            (left, right)
        } else {
            (right, left)
        };
        assert!(dark.max_element() < 0.02, "{integrator:?}: {dark}");
        assert!(
            (bright - factor).abs().max_element() < 0.02,
            "{integrator:?}: {bright} vs {factor}"
        );
        if integrator == Integrator::Path {
            up_right_is_white = right.max_element() > left.max_element();
        }
    }
    // The floor seen from above (the emitter's back is culled), lit only through NEE and
    // MIS: brighter below the white half (x > 0.5; about 1.5 times at this height). Looking down instead of up with the same
    // up vector mirrors the image's x axis.
    let f = render_view(
        &s,
        Vec3::new(0.5, 0.5, 3.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::Y,
        64,
        Integrator::Path,
    );
    // Columns 10..14 and 18..22 see x in about [0.09, 0.36] and [0.64, 0.91].
    let (left, right) = (film_mean(&f, (10, 14), (10, 22)).x, film_mean(&f, (18, 22), (10, 22)).x);
    let (below_black, below_white) = if up_right_is_white {
        (right, left)
    } else {
        (left, right)
    };
    assert!(
        below_white > 1.25 * below_black && below_white > 0.05,
        "{below_white} vs {below_black}"
    );
}

#[test]
fn a_constant_emissive_texture_is_the_untextured_emitter() {
    let dir = tempfile::tempdir().unwrap();
    write_two_texel_png(dir.path(), "half.png", 1.0, 1.0);
    write_two_texel_png(dir.path(), "flat.png", 1.0, 1.0);
    let textured = emitter_over_floor(dir.path(), HALF_EMISSION);
    let plain = emitter_over_floor(
        dir.path(),
        r#""emissiveFactor": [1, 0.5, 0.25], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2}}"#,
    );
    let view = |s: &SceneFile| {
        render_view(
            s,
            Vec3::new(0.5, -1.0, 1.5),
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::Z,
            4,
            Integrator::Path,
        )
    };
    let (a, b) = (view(&textured), view(&plain));
    for y in 0..32 {
        for x in 0..32 {
            assert_eq!(a.get(x, y), b.get(x, y), "pixel ({x}, {y})");
        }
    }
}
