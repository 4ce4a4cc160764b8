//! glTF morph targets and skins: hand-built files whose deformed vertices are known
//! analytically (LINEAR, STEP and CUBICSPLINE weights; node and mesh weights; a two-joint
//! skin under a moved parent), the errors bad ones give, and the shared
//! AnimatedMorphCube and CesiumMan (skipped without ../shared).

mod common;

use glam::Vec3;
use glint_core::mesh::Mesh;
use glint_core::shape::Shape;
use glint_io::gltf_scene::parse_gltf_at;
use glint_io::scene_file::SceneFile;
use serde_json::{json, Value};
use std::path::Path;

/// A glTF under construction: one buffer (a base64 data URI), a view and an accessor per
/// array of data.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// A buffer view of `bytes`.
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// An accessor of `ty` over `bytes` (`count` elements of component type `comp`).
    fn raw(&mut self, bytes: &[u8], count: usize, ty: &str, comp: u32, normalized: bool) -> usize {
        let view = self.view(bytes);
        let mut a = json!({"bufferView": view, "count": count, "type": ty, "componentType": comp});
        if normalized {
            a["normalized"] = json!(true);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[f32], ty: &str) -> usize {
        let per = match ty {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            _ => 16,
        };
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.raw(&bytes, v.len() / per, ty, 5126, false)
    }

    fn vec3s(&mut self, v: &[Vec3]) -> usize {
        let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
        self.floats(&flat, "VEC3")
    }

    /// The document: `rest` (nodes, meshes, ...) with the buffer, views and accessors.
    fn finish(self, mut rest: Value) -> Vec<u8> {
        rest["asset"] = json!({"version": "2.0"});
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        rest["buffers"] = json!([{"byteLength": self.bin.len(), "uri": uri}]);
        rest["bufferViews"] = Value::Array(self.views);
        rest["accessors"] = Value::Array(self.accessors);
        serde_json::to_vec(&rest).unwrap()
    }
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = c
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &b)| n | u32::from(b) << (16 - 8 * i));
        for k in 0..4 {
            let ch = if k <= c.len() {
                A[((n >> (18 - 6 * k)) & 63) as usize] as char
            } else {
                '='
            };
            out.push(ch);
        }
    }
    out
}

fn load(bytes: &[u8], t: f32) -> Result<SceneFile, String> {
    parse_gltf_at(bytes, "deform.gltf", Path::new("."), t).map_err(|e| e.to_string())
}

fn mesh_of(shape: &Shape) -> &Mesh {
    match shape {
        Shape::Mesh(m) => m,
        other => panic!("expected a mesh (no instance), found {}", other.kind()),
    }
}

/// The corners of object `obj`'s triangles, in the mesh's input order.
fn corners(sf: &SceneFile, obj: usize) -> Vec<Vec3> {
    mesh_of(&sf.scene.objects[obj].shape).corners().0
}

fn assert_close(got: &[Vec3], want: &[Vec3], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (g, w) in got.iter().zip(want) {
        assert!(g.abs_diff_eq(*w, 1e-5), "{what}: {got:?}, expected {want:?}");
    }
}

const TRI: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];
/// The morph target: moves vertex 1 along +x and vertex 2 along +z.
const TARGET: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Z];

fn morphed(w: f32) -> Vec<Vec3> {
    TRI.iter().zip(TARGET).map(|(p, d)| *p + d * w).collect()
}

/// Five nodes sharing one morphed triangle: three animated by LINEAR, STEP and
/// CUBICSPLINE weights, one with its own weights, one with the mesh's.
fn morph_file() -> Vec<u8> {
    let mut b = Builder::default();
    let pos = b.vec3s(&TRI);
    let target = b.vec3s(&TARGET);
    let times = b.floats(&[0.0, 1.0, 2.0], "SCALAR");
    let linear = b.floats(&[0.0, 1.0, 0.5], "SCALAR");
    let cubic_times = b.floats(&[0.0, 1.0], "SCALAR");
    // (in-tangent, value, out-tangent) per key: leaves 0 rising at 1 per second, lands on 1.
    let cubic = b.floats(&[0.0, 0.0, 1.0, 0.0, 1.0, 0.0], "SCALAR");
    let sampler = |input, output, interp| json!({"input": input, "output": output, "interpolation": interp});
    let channel = |s, node| json!({"sampler": s, "target": {"node": node, "path": "weights"}});
    b.finish(json!({
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4]}],
        "nodes": [{"mesh": 0}, {"mesh": 0}, {"mesh": 0}, {"mesh": 0, "weights": [0.25]}, {"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "targets": [{"POSITION": target}]}], "weights": [0.75]}],
        "animations": [{
            "samplers": [sampler(times, linear, "LINEAR"), sampler(times, linear, "STEP"), sampler(cubic_times, cubic, "CUBICSPLINE")],
            "channels": [channel(0, 0), channel(1, 1), channel(2, 2)]
        }]
    }))
}

#[test]
fn morph_weights_move_the_vertices_at_the_times_asked_for() {
    let file = morph_file();
    let sf = load(&file, 0.0).unwrap();
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    let a = sf.animation.as_ref().expect("the weights are animated");
    assert_eq!((a.start, a.end, a.animated), (0.0, 2.0, 3));
    // (time, LINEAR, STEP, CUBICSPLINE) weights: the spline is 0.625 halfway (Hermite with
    // an out-tangent of 1 at 0 and 0 at 1).
    for (t, lin, step, cubic) in [
        (0.0, 0.0, 0.0, 0.0),
        (0.5, 0.5, 0.0, 0.625),
        (1.5, 0.75, 1.0, 1.0),
        (9.0, 0.5, 0.5, 1.0),
    ] {
        let at = sf.at_time(t).unwrap();
        assert_close(&corners(&at, 0), &morphed(lin), &format!("LINEAR at {t}"));
        assert_close(&corners(&at, 1), &morphed(step), &format!("STEP at {t}"));
        assert_close(&corners(&at, 2), &morphed(cubic), &format!("CUBICSPLINE at {t}"));
        // The node's weights override the mesh's; the mesh's are the default.
        assert_close(&corners(&at, 3), &morphed(0.25), "node weights");
        assert_close(&corners(&at, 4), &morphed(0.75), "mesh weights");
    }
}

/// A triangle that collapses at weight 1 (vertex 1 onto vertex 0), beside one degenerate
/// at rest. The target is a sparse accessor without a buffer view: zeros but for vertex 1.
fn collapsing_file(weight: f32) -> Vec<u8> {
    let mut b = Builder::default();
    let pos = b.vec3s(&[Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::X * 2.0]);
    let (indices, values) = (b.view(&[1]), b.view(&[-1f32, 0.0, 0.0].map(f32::to_le_bytes).concat()));
    b.accessors
        .push(json!({"count": 4, "type": "VEC3", "componentType": 5126, "sparse": {
            "count": 1,
            "indices": {"bufferView": indices, "componentType": 5121},
            "values": {"bufferView": values}
        }}));
    let target = b.accessors.len() - 1;
    let idx = b.raw(&[0, 1, 2, 0, 1, 3], 6, "SCALAR", 5121, false);
    b.finish(json!({
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "weights": [weight]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": idx, "targets": [{"POSITION": target}]}]}]
    }))
}

#[test]
fn a_deformed_mesh_keeps_its_triangles_at_every_weight() {
    for w in [0.0, 0.5, 1.0] {
        let sf = load(&collapsing_file(w), 0.0).unwrap();
        let m = mesh_of(&sf.scene.objects[0].shape);
        // Decided from the rest pose: the collapsed triangle stays, the one degenerate at
        // rest goes (with its warning), at every weight.
        assert_eq!((m.triangle_count(), m.vertex_count()), (1, 4), "weight {w}");
        assert!(
            sf.warnings.iter().any(|x| x.contains("1 degenerate")),
            "{:?}",
            sf.warnings
        );
        let want = [Vec3::ZERO, Vec3::X * (1.0 - w), Vec3::Y];
        assert_close(&m.corners().0, &want, "collapsing triangle");
    }
}

/// Two joints under an "armature" node moved by (0, 0, 3): joint 0 at its origin, joint 1
/// (its child, at y = 1) turning about z by 90 degrees from t = 0 to 1. Vertex 0 follows
/// joint 0, vertices 1 and 2 follow joint 1. The mesh's own node, moved by (5, 0, 0), must
/// not move it. `joints`/`ibm_count` break the file for the error tests.
fn skin_file(joints: [u8; 3], ibm_count: usize) -> Vec<u8> {
    let (b, doc) = skin_doc(joints, ibm_count);
    b.finish(doc)
}

/// [`skin_file`] before it is finished, to add to.
fn skin_doc(joints: [u8; 3], ibm_count: usize) -> (Builder, Value) {
    let mut b = Builder::default();
    // Counter-clockwise seen from +z (its front, with the normals).
    let pos = b.vec3s(&[
        Vec3::new(0.5, 0.0, 0.0),
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    ]);
    let nrm = b.vec3s(&[Vec3::Z; 3]);
    let j: Vec<u8> = joints.iter().flat_map(|&j| [j, 0, 0, 0]).collect();
    let jacc = b.raw(&j, 3, "VEC4", 5121, false);
    // Normalised unsigned bytes: 255 is a weight of 1.
    let wacc = b.raw(&[255, 0, 0, 0, 255, 0, 0, 0, 255, 0, 0, 0], 3, "VEC4", 5121, true);
    let ibm: Vec<f32> = [Vec3::new(0.0, 0.0, -3.0), Vec3::new(0.0, -1.0, -3.0)]
        .iter()
        .take(ibm_count)
        .flat_map(|t| glam::Mat4::from_translation(*t).to_cols_array())
        .collect();
    let ibm = b.floats(&ibm, "MAT4");
    let times = b.floats(&[0.0, 1.0], "SCALAR");
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let rot = b.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, s, s], "VEC4");
    let doc = json!({
        "scenes": [{"nodes": [0, 3]}],
        "nodes": [
            {"name": "armature", "translation": [0, 0, 3], "children": [1]},
            {"name": "joint0", "children": [2]},
            {"name": "joint1", "translation": [0, 1, 0]},
            {"name": "skinned", "mesh": 0, "skin": 0, "translation": [5, 0, 0]}
        ],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": ibm, "skeleton": 1}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "JOINTS_0": jacc, "WEIGHTS_0": wacc}}]}],
        "animations": [{
            "samplers": [{"input": times, "output": rot}],
            "channels": [{"sampler": 0, "target": {"node": 2, "path": "rotation"}}]
        }]
    });
    (b, doc)
}

#[test]
fn a_turning_joint_carries_its_vertices() {
    let sf = load(&skin_file([0, 1, 1], 2), 0.0).unwrap();
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    let h = std::f32::consts::FRAC_1_SQRT_2;
    // Vertex 1 is at (1, 1) from joint 1 (at (0, 1)), vertex 2 at (0, 1) from it: both turn
    // about (0, 1) by the joint's angle; vertex 0 stays with joint 0.
    let v0 = Vec3::new(0.5, 0.0, 0.0);
    for (t, v1, v2) in [
        (0.0, Vec3::new(1.0, 2.0, 0.0), Vec3::new(0.0, 2.0, 0.0)),
        (0.5, Vec3::new(0.0, 1.0 + 2.0 * h, 0.0), Vec3::new(-h, 1.0 + h, 0.0)),
        (1.0, Vec3::new(-1.0, 2.0, 0.0), Vec3::new(-1.0, 1.0, 0.0)),
    ] {
        let at = sf.at_time(t).unwrap();
        assert_close(&corners(&at, 0), &[v0, v1, v2], &format!("t = {t}"));
        let hit = at.scene.objects[0].shape.intersect(
            &glint_core::ray::Ray::new((v0 + v1 + v2) / 3.0 + Vec3::Z, -Vec3::Z),
            0.0,
            f32::INFINITY,
        );
        // A turn about z leaves the normals along z.
        let n = hit.expect("the ray hits the triangle").shading_normal;
        assert!(n.abs_diff_eq(Vec3::Z, 1e-5), "t = {t}: {n}");
    }
}

#[test]
fn a_second_set_of_influences_is_blended_and_a_third_warned_about() {
    let (mut b, mut doc) = skin_doc([0, 1, 1], 2);
    // Vertex 0: half on joint 0 (set 0, its weight halved) and half on joint 1 (set 1).
    let j1 = b.raw(&[1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], 3, "VEC4", 5121, false);
    let w1 = b.floats(&[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "VEC4");
    let w0 = b.floats(&[0.5, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "VEC4");
    let attributes = &mut doc["meshes"][0]["primitives"][0]["attributes"];
    attributes["JOINTS_1"] = json!(j1);
    attributes["WEIGHTS_1"] = json!(w1);
    attributes["WEIGHTS_0"] = json!(w0);
    attributes["JOINTS_2"] = json!(j1);
    attributes["WEIGHTS_2"] = json!(w1);
    let sf = load(&b.finish(doc), 1.0).unwrap();
    // At t = 1 joint 1 has turned (0.5, 0, 0) about (0, 1) by 90 degrees to (1, 1.5, 0);
    // joint 0 leaves it at (0.5, 0, 0): the blend is halfway.
    let v0 = corners(&sf, 0)[0];
    assert!(v0.abs_diff_eq(Vec3::new(0.75, 0.75, 0.0), 1e-5), "{v0}");
    assert_eq!(sf.warnings.len(), 1, "{:?}", sf.warnings);
    assert!(
        sf.warnings[0].contains("meshes[0].primitives[0].attributes: more than 8 joint influences"),
        "{:?}",
        sf.warnings
    );
}

#[test]
fn bad_skins_and_weights_are_errors_naming_the_json_path() {
    let e = load(&skin_file([0, 1, 5], 2), 0.0).unwrap_err();
    assert!(
        e.contains("meshes[0].primitives[0].attributes[\"JOINTS_0\"]") && e.contains("joint 5"),
        "{e}"
    );
    let e = load(&skin_file([0, 1, 1], 1), 0.0).unwrap_err();
    assert!(
        e.contains("skins[0].inverseBindMatrices") && e.contains("1 matrices for 2 joints"),
        "{e}"
    );

    let mut doc: Value = serde_json::from_slice(&morph_file()).unwrap();
    doc["nodes"][3]["weights"] = json!([0.25, 0.5]);
    let e = load(&serde_json::to_vec(&doc).unwrap(), 0.0).unwrap_err();
    assert!(e.contains("nodes[3].weights: 2 weights for 1 morph targets"), "{e}");

    // The LINEAR sampler's output read by a sampler of two keys: 3 values for 2 keys.
    let mut doc: Value = serde_json::from_slice(&morph_file()).unwrap();
    doc["animations"][0]["samplers"][0]["input"] = doc["animations"][0]["samplers"][2]["input"].clone();
    let e = load(&serde_json::to_vec(&doc).unwrap(), 0.0).unwrap_err();
    assert!(
        e.contains("animations[0].samplers[0].output") && e.contains("has 3 for 2 keys"),
        "{e}"
    );
    // And a CUBICSPLINE output needs three values per key.
    let mut doc: Value = serde_json::from_slice(&morph_file()).unwrap();
    doc["animations"][0]["samplers"][2]["output"] = doc["animations"][0]["samplers"][0]["output"].clone();
    let e = load(&serde_json::to_vec(&doc).unwrap(), 0.0).unwrap_err();
    assert!(
        e.contains("animations[0].samplers[2].output") && e.contains("(in-tangent"),
        "{e}"
    );
}

#[test]
fn weights_for_a_node_without_targets_are_skipped_with_a_warning() {
    let mut doc: Value = serde_json::from_slice(&morph_file()).unwrap();
    doc["nodes"][0] = json!({});
    let sf = load(&serde_json::to_vec(&doc).unwrap(), 0.0).unwrap();
    assert!(
        sf.warnings
            .iter()
            .any(|w| w.contains("deform.gltf: animations[0].channels[0].target: node 0 has no mesh with morph targets")),
        "{:?}",
        sf.warnings
    );
}

/// The positions of every mesh vertex of the scene at `t` (instances applied).
fn world_corners(sf: &SceneFile) -> Vec<Vec3> {
    let mut out = Vec::new();
    for o in &sf.scene.objects {
        match &o.shape {
            Shape::Mesh(m) => out.extend(m.corners().0),
            Shape::Instance(i) => {
                let Shape::Mesh(m) = &i.shape else { continue };
                out.extend(m.corners().0.iter().map(|p| i.world_from_local().transform_point3(*p)));
            }
            _ => {}
        }
    }
    out
}

fn extent(points: &[Vec3]) -> Vec3 {
    let lo = points.iter().copied().reduce(Vec3::min).unwrap();
    let hi = points.iter().copied().reduce(Vec3::max).unwrap();
    hi - lo
}

#[test]
fn animated_morph_cube_morphs() {
    for rel in [
        "scenes/gltf-AnimatedMorphCube/glTF/AnimatedMorphCube.gltf",
        "scenes/gltf-AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
    ] {
        let Some(path) = common::shared(rel) else { return };
        let sf = glint_io::formats::load(&path).unwrap();
        assert!(sf.warnings.is_empty(), "{rel}: {:?}", sf.warnings);
        let a = sf.animation.as_ref().expect("the cube is animated");
        assert!(a.start == 0.0 && a.end > 1.0, "{rel}: {} to {}", a.start, a.end);
        let (p0, p1) = (world_corners(&sf), world_corners(&sf.at_time(a.end / 4.0).unwrap()));
        assert_eq!(p0.len(), p1.len(), "{rel}: the same triangles at every time");
        assert!(p0.iter().zip(&p1).any(|(a, b)| a.distance(*b) > 1e-3), "{rel}");
        // A cube of 0.02 (scaled by 100 in its node) at rest; the targets move vertices by
        // up to 0.019 (before the scale) along one axis: a box between about 0.1 and 4.
        let (e0, e1) = (extent(&p0), extent(&p1));
        assert!(e0.abs_diff_eq(Vec3::splat(2.0), 1e-3), "{rel}: {e0}");
        assert!((e1 - e0).abs().max_element() > 0.1, "{rel}: {e1}");
        assert!(e1.min_element() > 0.05 && e1.max_element() < 4.0, "{rel}: {e1}");
    }
}

#[test]
fn cesium_man_walks() {
    let Some(path) = common::shared("scenes/gltf-CesiumMan/glTF-Binary/CesiumMan.glb") else {
        return;
    };
    let sf = glint_io::formats::load(&path).unwrap();
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    let a = sf.animation.as_ref().expect("CesiumMan is animated");
    assert!(
        a.start == 0.0 && a.end > 1.0 && a.animated >= 19,
        "{} to {}, {}",
        a.start,
        a.end,
        a.animated
    );
    let poses: Vec<Vec<Vec3>> = [0.0, a.end / 2.0]
        .iter()
        .map(|&t| world_corners(&sf.at_time(t).unwrap()))
        .collect();
    assert_eq!(poses[0].len(), poses[1].len());
    let moved = poses[0]
        .iter()
        .zip(&poses[1])
        .filter(|(a, b)| a.distance(**b) > 0.01)
        .count();
    assert!(
        moved > poses[0].len() / 10,
        "{moved} of {} corners moved",
        poses[0].len()
    );
    for p in &poses {
        // A man about 1.5 m tall standing up the y axis (the file's root turns its z-up
        // armature to y-up), his arms spanning less than 1.5 m.
        let e = extent(p);
        assert!(e.y > 1.2 && e.y < 2.0 && e.x < 1.5 && e.z < 1.5, "{e}");
    }
}
