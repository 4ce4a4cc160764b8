//! Triangle meshes (`[meshes.NAME]`, `type = "mesh"`), instancing (one shared mesh placed
//! many times) and the `transform` of shapes: what loads, in which order transforms apply,
//! and where every mistake is reported.

use glint_core::mesh::Mesh;
use glint_core::ray::Ray;
use glint_core::scene::{Accel, Object};
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::Vec3;
use glint_io::scene_file::{load_scene, parse_scene, SceneFile};
use std::path::Path;
use std::sync::Arc;

mod common;
use common::toml::{assert_err_at as assert_err, parse};

/// 1-based line and column (in characters) of the first occurrence of `needle` in `src`
/// after the common [`CAMERA`] prefix.
fn at(src: &str, needle: &str) -> (usize, usize) {
    let skip = if src.starts_with(CAMERA) { CAMERA.len() } else { 0 };
    let offset = skip
        + src[skip..]
            .find(needle)
            .unwrap_or_else(|| panic!("{needle:?} is not in the source"));
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap().chars().count() + 1;
    (line, column)
}

const CAMERA: &str = "[camera]\neye = [0, 1, 5]\nlook_at = [0, 0, 0]\n[materials.w]\ntype = \"diffuse\"\n";

/// A square pyramid: apex, then the 4 base corners.
const PYRAMID: &str = "[meshes.pyramid]\n\
    positions = [[0, 1, 0], [-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]\n\
    triangles = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]]\n";

/// A scene with the pyramid and `shapes`, TOML for the [[shapes]] and anything after.
fn with_pyramid(shapes: &str) -> String {
    format!("{CAMERA}{PYRAMID}{shapes}")
}

fn mesh_shape(extra: &str) -> String {
    format!("[[shapes]]\ntype = \"mesh\"\nmesh = \"pyramid\"\nmaterial = \"w\"\n{extra}")
}

fn sphere(transform: &str) -> String {
    format!("{CAMERA}[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"w\"\ntransform = {transform}\n")
}

/// The mesh of a mesh shape or a mesh instance.
fn mesh_of(shape: &Shape) -> &Arc<Mesh> {
    match shape {
        Shape::Mesh(m) => m,
        Shape::Instance(i) => match &i.shape {
            Shape::Mesh(m) => m,
            other => panic!("an instance of {}, not of a mesh", other.kind()),
        },
        other => panic!("a {}, not a mesh", other.kind()),
    }
}

fn only_object(s: &SceneFile) -> &Object {
    assert_eq!(s.scene.objects.len(), 1);
    &s.scene.objects[0]
}

#[track_caller]
fn assert_close(a: Vec3, b: Vec3) {
    assert!((a - b).length() < 1e-5, "{a} != {b}");
}

// ---- Meshes and instancing ----

#[test]
fn placements_share_one_mesh() {
    let s = parse(&with_pyramid(&format!(
        "{}{}{}",
        mesh_shape("name = \"plain\"\n"),
        mesh_shape("transform = { translate = [3, 0, 0] }\n"),
        mesh_shape("transform = { rotate = { axis = [0, 1, 0], angle = 45 }, scale = 2 }\n"),
    )));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let o = &s.scene.objects;
    assert_eq!(o.len(), 3);
    assert_eq!(o[0].name, "plain");
    assert_eq!(o[1].name, "mesh #1");
    // Without a transform the mesh is placed as it is; with one, in an instance.
    assert!(matches!(o[0].shape, Shape::Mesh(_)), "{}", o[0].shape.kind());
    assert!(matches!(o[1].shape, Shape::Instance(_)), "{}", o[1].shape.kind());
    assert_eq!(o[2].shape.kind(), "mesh instance");
    let m = mesh_of(&o[0].shape);
    assert!(Arc::ptr_eq(m, mesh_of(&o[1].shape)));
    assert!(Arc::ptr_eq(m, mesh_of(&o[2].shape)));
    assert_eq!((m.vertex_count(), m.triangle_count()), (5, 4));
    assert!(!m.has_normals());
    assert_eq!(m.bounds(), Some((Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 1.0, 1.0))));
    assert_eq!(
        o[1].shape.bounds(),
        Some((Vec3::new(2.0, 0.0, -1.0), Vec3::new(4.0, 1.0, 1.0)))
    );
    assert_eq!(o[2].material, 0);
    // The apex of the translated pyramid.
    let mut scene = s.scene.clone();
    scene.build_accel(Accel::Bvh);
    let hit = scene.intersect(&Ray::new(Vec3::new(3.0, 5.0, 0.0), -Vec3::Y), 0.0, f32::INFINITY);
    let hit = hit.expect("the translated pyramid is hit");
    assert_eq!(hit.object, 1);
    assert_close(hit.surface.point, Vec3::new(3.0, 1.0, 0.0));
}

#[test]
fn normals_and_uvs_are_read() {
    let s = parse(&format!(
        "{CAMERA}[meshes.tri]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\n\
         normals = [[0, 0, 1], [0.5, 0, 1], [0, 0.5, 2]]\nuvs = [[0, 0], [1, 0], [0, 1.5]]\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"tri\"\nmaterial = \"w\"\n"
    ));
    let m = mesh_of(&only_object(&s).shape);
    assert!(m.has_normals());
    let h = m
        .intersect_t(&Ray::new(Vec3::new(0.0, 1.0 - 1e-3, 1.0), -Vec3::Z), 0.0, f32::INFINITY)
        .unwrap();
    let surface = m.surface(&h);
    // Near vertex 2 the uv is about (0, 1.5) and the normal leans towards +y.
    assert!((surface.uv.y - 1.5).abs() < 1e-2, "{}", surface.uv);
    assert!(surface.shading_normal.y > 0.1, "{}", surface.shading_normal);
}

#[test]
fn inline_meshes() {
    let src = format!(
        "{CAMERA}[[shapes]]\ntype = \"mesh\"\nmaterial = \"w\"\n\
         positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\n\
         [[shapes]]\ntype = \"mesh\"\nmaterial = \"w\"\ntransform = {{ scale = 2 }}\n\
         positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\n"
    );
    let s = parse(&src);
    let o = &s.scene.objects;
    assert!(matches!(o[0].shape, Shape::Mesh(_)));
    assert_eq!(o[1].shape.kind(), "mesh instance");
    // Each inline mesh is its own.
    assert!(!Arc::ptr_eq(mesh_of(&o[0].shape), mesh_of(&o[1].shape)));
    assert_eq!(o[1].shape.bounds(), Some((Vec3::ZERO, Vec3::new(2.0, 2.0, 0.0))));
}

#[test]
fn meshes_can_be_written_in_any_toml_form() {
    // An inline table in [meshes], and a transform written as a sub-table with an array
    // of rotation tables.
    let s = parse(&format!(
        "{CAMERA}[meshes]\ntri = {{ positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]], triangles = [[0, 1, 2]] }}\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"tri\"\nmaterial = \"w\"\n\
         [shapes.transform]\ntranslate = [0, 0, 5]\n\
         [[shapes.transform.rotate]]\naxis = [0, 0, 1]\nangle = 90\n"
    ));
    let (lo, hi) = only_object(&s).shape.bounds().unwrap();
    assert_close(lo, Vec3::new(-1.0, 0.0, 5.0));
    assert_close(hi, Vec3::new(0.0, 1.0, 5.0));
}

#[test]
fn large_meshes_load() {
    // A 150 x 150 grid: 22,500 vertices and 44,402 triangles.
    let n = 150;
    let mut src = format!("{CAMERA}[meshes.grid]\npositions = [");
    for j in 0..n {
        for i in 0..n {
            src.push_str(&format!("[{i}, 0, {j}], "));
        }
    }
    src.push_str("]\ntriangles = [");
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let k = j * n + i;
            src.push_str(&format!(
                "[{k}, {}, {}], [{k}, {}, {}], ",
                k + n,
                k + 1,
                k + n,
                k + n + 1
            ));
        }
    }
    src.push_str("]\n[[shapes]]\ntype = \"mesh\"\nmesh = \"grid\"\nmaterial = \"w\"\n");
    let s = parse(&src);
    let m = mesh_of(&only_object(&s).shape);
    assert_eq!((m.vertex_count(), m.triangle_count()), (n * n, 2 * (n - 1) * (n - 1)));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
}

// ---- Transforms ----

#[test]
fn transform_order_is_scale_then_rotate_then_translate() {
    // Scale x by 2, turn x onto y, then move to x = 10: the ellipsoid spans x 9..11 and
    // y -2..2. (Translating before rotating would put it at y = 10.)
    let s = parse(&sphere(
        "{ translate = [10, 0, 0], rotate = { axis = [0, 0, 1], angle = 90 }, scale = [2, 1, 1] }",
    ));
    let shape = &only_object(&s).shape;
    assert_eq!(shape.kind(), "transformed shape");
    let (lo, hi) = shape.bounds().unwrap();
    assert_close(lo, Vec3::new(9.0, -2.0, -1.0));
    assert_close(hi, Vec3::new(11.0, 2.0, 1.0));
    let down = shape.intersect(&Ray::new(Vec3::new(10.0, 10.0, 0.0), -Vec3::Y), 0.0, f32::INFINITY);
    let down = down.expect("hit from above");
    assert!((down.t - 8.0).abs() < 1e-4, "{}", down.t);
    assert_close(down.point, Vec3::new(10.0, 2.0, 0.0));
    assert_close(down.normal, Vec3::Y);
    let side = shape.intersect(&Ray::new(Vec3::new(20.0, 0.0, 0.0), -Vec3::X), 0.0, f32::INFINITY);
    assert!((side.unwrap().t - 9.0).abs() < 1e-4);
}

#[test]
fn rotations_in_a_list_apply_in_order() {
    // First 90 degrees about x (y goes to z), then 90 about y (z goes to x).
    let s = parse(&sphere(
        "{ rotate = [{ axis = [1, 0, 0], angle = 90 }, { axis = [0, 1, 0], angle = 90 }] }",
    ));
    let Shape::Instance(i) = &only_object(&s).shape else {
        panic!("an instance")
    };
    assert_close(i.world_from_local().transform_vector3(Vec3::Y), Vec3::X);
    // Any axis length; negative angles turn the other way.
    let s = parse(&sphere("{ rotate = { axis = [0, 0, 7], angle = -90 } }"));
    let Shape::Instance(i) = &only_object(&s).shape else {
        panic!("an instance")
    };
    assert_close(i.world_from_local().transform_vector3(Vec3::X), -Vec3::Y);
}

#[test]
fn matrix_equals_translate_and_scale() {
    let world = |t: &str| {
        let s = parse(&sphere(t));
        match &only_object(&s).shape {
            Shape::Instance(i) => i.world_from_local(),
            other => panic!("expected an instance, found a {}", other.kind()),
        }
    };
    let by_parts = world("{ translate = [1, 2, 3], scale = [2, 3, 4] }");
    let by_matrix = world("{ matrix = [[2, 0, 0, 1], [0, 3, 0, 2], [0, 0, 4, 3], [0, 0, 0, 1]] }");
    assert_eq!(by_parts, by_matrix);
    assert_close(by_matrix.transform_point3(Vec3::ONE), Vec3::new(3.0, 5.0, 7.0));
    // A rotation as a matrix: rows of the rotation by 90 degrees about z.
    let rotated = world("{ rotate = { axis = [0, 0, 1], angle = 90 } }");
    let matrix = world("{ matrix = [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]] }");
    assert!(rotated.abs_diff_eq(matrix, 1e-7), "{rotated:?} vs {matrix:?}");
    // The matrix applies last: after the translation, so it scales it too.
    let both = world("{ translate = [1, 0, 0], matrix = [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]] }");
    assert_close(both.transform_point3(Vec3::ZERO), Vec3::new(2.0, 0.0, 0.0));
    // Uniform scale as a number.
    assert_eq!(world("{ scale = 3 }"), world("{ scale = [3, 3, 3] }"));
}

#[test]
fn transforms_apply_to_every_shape_type() {
    let s = parse(&format!(
        "{CAMERA}[[shapes]]\ntype = \"quad\"\ncorner = [0, 0, 0]\nu = [1, 0, 0]\nv = [0, 1, 0]\nmaterial = \"w\"\n\
         transform = {{ translate = [0, 0, -2], scale = 3 }}\n\
         [[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmaterial = \"w\"\n\
         transform = {{ rotate = {{ axis = [1, 0, 0], angle = 90 }}, translate = [0, 0, -5] }}\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"w\"\n"
    ));
    let o = &s.scene.objects;
    assert_eq!(o[0].shape.kind(), "transformed shape");
    assert_eq!(
        o[0].shape.bounds(),
        Some((Vec3::new(0.0, 0.0, -2.0), Vec3::new(3.0, 3.0, -2.0)))
    );
    // The plane, turned to face +z and moved back, is hit from the front.
    let hit = o[1]
        .shape
        .intersect(&Ray::new(Vec3::new(7.0, 3.0, 0.0), -Vec3::Z), 0.0, f32::INFINITY)
        .unwrap();
    assert!((hit.t - 5.0).abs() < 1e-5);
    assert_close(hit.normal.abs(), Vec3::Z);
    // No transform: the shape itself.
    assert!(matches!(o[2].shape, Shape::Sphere(_)));
}

#[test]
fn identity_transforms_add_no_instance() {
    for t in ["{}", "{ scale = 1 }", "{ translate = [0, 0, 0], rotate = [] }"] {
        let s = parse(&sphere(t));
        assert!(matches!(only_object(&s).shape, Shape::Sphere(_)), "{t}");
    }
    let s = parse(&with_pyramid(&mesh_shape(
        "transform = { rotate = { axis = [0, 1, 0], angle = 0 } }\n",
    )));
    assert!(matches!(only_object(&s).shape, Shape::Mesh(_)));
}

// ---- Warnings ----

#[test]
fn degenerate_triangles_are_a_warning() {
    let src = format!(
        "{CAMERA}[meshes.flat]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]]\n\
         triangles = [[0, 1, 2], [0, 1, 3], [2, 2, 2]]\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"flat\"\nmaterial = \"w\"\n"
    );
    let s = parse(&src);
    let (line, column) = at(&src, "[meshes.flat]");
    assert_eq!(
        s.warnings,
        [format!(
            "test.toml:{line}:{column}: meshes.flat: skipped 2 of 3 triangles (2 degenerate, zero area)"
        )]
    );
    assert_eq!(mesh_of(&only_object(&s).shape).triangle_count(), 1);
    // Inline meshes warn at their shape, also when nothing is left.
    let src = format!(
        "{CAMERA}[[shapes]]\ntype = \"mesh\"\nmaterial = \"w\"\n\
         positions = [[0, 0, 0], [1, 0, 0]]\ntriangles = [[0, 1, 1]]\n"
    );
    let (line, column) = at(&src, "[[shapes]]");
    assert_eq!(
        parse(&src).warnings,
        [format!(
            "test.toml:{line}:{column}: shapes[0]: skipped 1 of 1 triangles (1 degenerate, zero area): nothing is left of the mesh, it is invisible"
        )]
    );
}

#[test]
fn other_warnings() {
    let src = format!("{CAMERA}[meshes.none]\npositions = []\ntriangles = []\n");
    let (line, column) = at(&src, "[]\n");
    let (line, column) = (line + 1, column);
    assert_eq!(
        parse(&src).warnings,
        [format!(
            "test.toml:{line}:{column}: meshes.none.triangles: the mesh has no triangles: it is invisible"
        )]
    );
    let src = format!(
        "{CAMERA}[meshes.tri]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\n\
         normals = [[0, 0, 1], [0, 0, 0], [0, 0, 0]]\n"
    );
    let w = parse(&src).warnings;
    assert_eq!(w.len(), 1, "{w:?}");
    let (line, column) = at(&src, "[[0, 0, 1], [0, 0, 0]");
    assert!(
        w[0].starts_with(&format!(
            "test.toml:{line}:{column}: meshes.tri.normals: 2 of 3 normals are zero (the first is meshes.tri.normals[1])"
        )),
        "{}",
        w[0]
    );
}

// ---- Errors ----

#[test]
fn wrong_lengths() {
    let src = format!("{CAMERA}[meshes.m]\npositions = [[0, 0, 0], [1, 0]]\ntriangles = []\n");
    assert_err(
        &src,
        at(&src, "[1, 0]"),
        "meshes.m.positions[1]",
        "expected a vertex position: an array of 3 numbers [x, y, z], found an array of 2 elements",
    );
    let src =
        format!("{CAMERA}[meshes.m]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2, 0]]\n");
    assert_err(
        &src,
        at(&src, "[0, 1, 2, 0]"),
        "meshes.m.triangles[0]",
        "expected a triangle: an array of 3 vertex indices [a, b, c], found an array of 4 elements",
    );
    let src = format!("{CAMERA}[meshes.m]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nuvs = [[0, 0], [1], [0, 1]]\n");
    assert_err(
        &src,
        at(&src, "[1], "),
        "meshes.m.uvs[1]",
        "expected texture coordinates: an array of 2 numbers [u, v], found an array of 1 element",
    );
    let src = format!("{CAMERA}[meshes.m]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\nnormals = [[0, 0, 1], [0, 0, 1], 1]\n");
    assert_err(
        &src,
        at(&src, "1]\n"),
        "meshes.m.normals[2]",
        "expected a vertex normal: an array of 3 numbers [x, y, z], found 1",
    );
    // A flat list instead of a list of triples.
    let src = format!("{CAMERA}[meshes.m]\npositions = [0, 0, 0]\ntriangles = []\n");
    assert_err(
        &src,
        at(&src, "0, 0, 0]\n"),
        "meshes.m.positions[0]",
        "expected a vertex position",
    );
    let src = format!("{CAMERA}[meshes.m]\npositions = 3\ntriangles = []\n");
    assert_err(
        &src,
        at(&src, "3\n"),
        "meshes.m.positions",
        "expected an array of vertex positions [[x, y, z], ...], found 3",
    );
}

#[test]
fn bad_indices() {
    let m = |tris: &str| format!("{CAMERA}{PYRAMID}").replace("[[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]]", tris);
    let src = m("[[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]");
    assert_err(
        &src,
        at(&src, "5]]"),
        "meshes.pyramid.triangles[3][2]",
        "vertex index 5 is out of range: `positions` has 5 vertices, so indices go from 0 to 4",
    );
    let src = m("[[0, -1, 2]]");
    assert_err(
        &src,
        at(&src, "-1, 2]]"),
        "meshes.pyramid.triangles[0][1]",
        "expected a vertex index: an integer from 0 to 4, found -1 (indices are 0-based and cannot be negative)",
    );
    let src = m("[[0, 1, 2], [1.0, 2, 3]]");
    assert_err(
        &src,
        at(&src, "1.0"),
        "meshes.pyramid.triangles[1][0]",
        "found 1.0 (a float; indices are integers)",
    );
    let src = m("[[0, \"1\", 2]]");
    assert_err(
        &src,
        at(&src, "\"1\""),
        "meshes.pyramid.triangles[0][1]",
        "expected a vertex index: an integer from 0 to 4, found a string \"1\"",
    );
    let src = m("[[0, 1, 99999999999999999]]");
    assert_err(&src, at(&src, "9999"), "meshes.pyramid.triangles[0][2]", "out of range");
    let src = format!("{CAMERA}[meshes.m]\npositions = []\ntriangles = [[0, 0, 0]]\n");
    assert_err(
        &src,
        at(&src, "0, 0, 0]]"),
        "meshes.m.triangles[0][0]",
        "vertex index 0 is out of range: `positions` is empty",
    );
}

#[test]
fn attribute_counts_must_match() {
    let src = format!("{CAMERA}{PYRAMID}normals = [[0, 1, 0], [0, 1, 0]]\n");
    assert_err(
        &src,
        at(&src, "[[0, 1, 0], [0, 1, 0]]"),
        "meshes.pyramid.normals",
        "expected one normal per vertex, 5 (as many as `positions` has), found 2 normals",
    );
    let src = format!("{CAMERA}{PYRAMID}uvs = [[0, 0], [0, 0], [0, 0], [0, 0], [0, 0], [0, 0]]\n");
    assert_err(
        &src,
        at(&src, "[[0, 0], "),
        "meshes.pyramid.uvs",
        "expected one uv per vertex, 5 (as many as `positions` has), found 6 uvs",
    );
}

#[test]
fn non_finite_mesh_numbers() {
    let src = format!("{CAMERA}[meshes.m]\npositions = [[0, 0, 0], [1, 0, nan]]\ntriangles = []\n");
    assert_err(
        &src,
        at(&src, "nan"),
        "meshes.m.positions[1][2]",
        "expected a finite number, found nan (numbers must be finite)",
    );
    let src = format!("{CAMERA}[meshes.m]\npositions = [[0, 0, 0], [1, 0, 1e39]]\ntriangles = []\n");
    assert_err(
        &src,
        at(&src, "1e39"),
        "meshes.m.positions[1][2]",
        "too large for 32-bit floats",
    );
    let src = format!("{CAMERA}{PYRAMID}uvs = [[0, 0], [0, 0], [0, -inf], [0, 0], [0, 0]]\n");
    assert_err(
        &src,
        at(&src, "-inf"),
        "meshes.pyramid.uvs[2][1]",
        "numbers must be finite",
    );
    let src = sphere("{ translate = [0, inf, 0] }");
    assert_err(
        &src,
        at(&src, "inf"),
        "shapes[0].transform.translate[1]",
        "numbers must be finite",
    );
}

#[test]
fn mesh_tables_are_checked() {
    let src = format!("{CAMERA}{PYRAMID}normal = []\n");
    assert_err(
        &src,
        at(&src, "normal ="),
        "meshes.pyramid.normal",
        "unknown field `normal` in mesh `pyramid`; did you mean `normals`?",
    );
    let src = format!("{CAMERA}[meshes.m]\npositions = []\n");
    assert_err(
        &src,
        at(&src, "[meshes.m]"),
        "meshes.m.triangles",
        "missing required field `triangles` in mesh `m`",
    );
    let src = format!("{CAMERA}[meshes]\nm = 4\n");
    assert_err(&src, at(&src, "4\n"), "meshes.m", "expected a table, found 4");
}

#[test]
fn mesh_references() {
    let src = with_pyramid("[[shapes]]\ntype = \"mesh\"\nmesh = \"pyramd\"\nmaterial = \"w\"\n");
    assert_err(
        &src,
        at(&src, "\"pyramd\""),
        "shapes[0].mesh",
        "unknown mesh \"pyramd\": did you mean `pyramid`? the defined meshes are `pyramid`",
    );
    let src = format!("{CAMERA}[[shapes]]\ntype = \"mesh\"\nmesh = \"gem\"\nmaterial = \"w\"\n");
    assert_err(
        &src,
        at(&src, "\"gem\""),
        "shapes[0].mesh",
        "unknown mesh \"gem\": no meshes are defined; add a [meshes.gem] table",
    );
    let src = with_pyramid("[[shapes]]\ntype = \"mesh\"\nmaterial = \"w\"\n");
    assert_err(
        &src,
        at(&src, "[[shapes]]"),
        "shapes[0].mesh",
        "missing required field `mesh` in a mesh (shapes[0]): expected the name of a mesh defined in a [meshes.NAME] table, or an inline mesh",
    );
    let src =
        with_pyramid("[[shapes]]\ntype = \"mesh\"\nmesh = \"pyramid\"\ntriangles = [[0, 1, 2]]\nmaterial = \"w\"\n");
    assert_err(
        &src,
        at(&src, "[[0, 1, 2]]\nmaterial"),
        "shapes[0].triangles",
        "either `mesh` (the name of a mesh from [meshes]) or an inline mesh (`positions`, `triangles`, ...), not both",
    );
    // An inline mesh needs both positions and triangles.
    let src = format!("{CAMERA}[[shapes]]\ntype = \"mesh\"\nmaterial = \"w\"\ntriangles = []\n");
    assert_err(
        &src,
        at(&src, "[[shapes]]"),
        "shapes[0].positions",
        "missing required field `positions` in a mesh (shapes[0])",
    );
    let src = with_pyramid("[[shapes]]\ntype = \"mesh\"\nmesh = 3\nmaterial = \"w\"\n");
    assert_err(
        &src,
        at(&src, "3\nmaterial"),
        "shapes[0].mesh",
        "expected a string, found 3",
    );
    let src = with_pyramid("[[shapes]]\ntype = \"mesh\"\nmesh = \"pyramid\"\nradius = 1\nmaterial = \"w\"\n");
    assert_err(
        &src,
        at(&src, "radius"),
        "shapes[0].radius",
        "unknown field `radius` in a mesh (shapes[0])",
    );
}

#[test]
fn non_invertible_transforms() {
    let src = sphere("{ scale = 0 }");
    assert_err(
        &src,
        at(&src, "0 }"),
        "shapes[0].transform.scale",
        "expected a non-zero scale factor (a zero scale flattens the shape: the transform would not be invertible), found 0",
    );
    let src = sphere("{ scale = [1, 0, 1] }");
    assert_err(
        &src,
        at(&src, "[1, 0, 1]"),
        "shapes[0].transform.scale",
        "expected non-zero scale factors, found [1, 0, 1]",
    );
    let src = sphere("{ scale = 1e-20 }");
    assert_err(
        &src,
        at(&src, "1e-20"),
        "shapes[0].transform.scale",
        "too extreme: the transform would not be invertible in 32-bit floats",
    );
    let src = sphere("{ matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [1, 1, 0, 0], [0, 0, 0, 1]] }");
    assert_err(
        &src,
        at(&src, "[[1, 0"),
        "shapes[0].transform.matrix",
        "the matrix is not invertible: its 3x3 part has determinant 0: it would flatten the shape",
    );
    // Each part is fine; together they are not.
    let src =
        sphere("{ scale = 1e-12, matrix = [[1e-12, 0, 0, 0], [0, 1e-12, 0, 0], [0, 0, 1e-12, 0], [0, 0, 0, 1]] }");
    assert_err(
        &src,
        at(&src, "{ scale"),
        "shapes[0].transform",
        "the transform is not invertible in 32-bit floats",
    );
    let src = sphere(
        "{ translate = [3e38, 0, 0], scale = 2, matrix = [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]] }",
    );
    assert_err(&src, at(&src, "{ translate"), "shapes[0].transform", "not invertible");
    // A negative scale (a mirror image) is fine.
    let s = parse(&sphere("{ scale = [-1, 1, 1] }"));
    assert_eq!(only_object(&s).shape.kind(), "transformed shape");
}

#[test]
fn malformed_transforms() {
    let src = sphere("{ matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0.5, 0, 1]] }");
    assert_err(
        &src,
        at(&src, "0.5"),
        "shapes[0].transform.matrix[3][1]",
        "expected 0: the last row of the matrix must be [0, 0, 0, 1] (only affine transforms are supported), found 0.5",
    );
    let src = sphere("{ matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 2]] }");
    assert_err(&src, at(&src, "2]]"), "shapes[0].transform.matrix[3][3]", "expected 1");
    let src = sphere("{ matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]] }");
    assert_err(
        &src,
        at(&src, "[[1"),
        "shapes[0].transform.matrix",
        "expected a 4x4 matrix: an array of 4 rows of 4 numbers, the last row [0, 0, 0, 1], found an array of 3 elements",
    );
    let src = sphere("{ matrix = [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]] }");
    assert_err(
        &src,
        at(&src, "[0, 1, 0]"),
        "shapes[0].transform.matrix[1]",
        "expected a matrix row: an array of 4 numbers, found an array of 3 elements",
    );
    let src = sphere("{ rotate = { axis = [0, 0, 0], angle = 30 } }");
    assert_err(
        &src,
        at(&src, "[0, 0, 0], angle"),
        "shapes[0].transform.rotate.axis",
        "expected a non-zero axis, found [0, 0, 0]",
    );
    let src = sphere("{ rotate = { axis = [0, 1, 0] } }");
    assert_err(
        &src,
        at(&src, "{ axis"),
        "shapes[0].transform.rotate.angle",
        "missing required field `angle` in the rotation (shapes[0].transform.rotate): expected an angle in degrees",
    );
    let src = sphere("{ rotate = [{ axis = [0, 1, 0], angle = 10 }, { axis = [0, 1, 0], angel = 10 }] }");
    assert_err(
        &src,
        at(&src, "angel"),
        "shapes[0].transform.rotate[1].angel",
        "did you mean `angle`?",
    );
    let src = sphere("{ rotate = 45 }");
    assert_err(
        &src,
        at(&src, "45"),
        "shapes[0].transform.rotate",
        "expected a rotation { axis = [x, y, z], angle = degrees } or an array of them, found 45",
    );
    let src = sphere("{ rotate = [45] }");
    assert_err(
        &src,
        at(&src, "45"),
        "shapes[0].transform.rotate[0]",
        "expected a table, found 45",
    );
    let src = sphere("{ rotation = 45 }");
    assert_err(
        &src,
        at(&src, "rotation"),
        "shapes[0].transform.rotation",
        "unknown field `rotation` in the transform (shapes[0].transform); the valid fields are `translate`, `rotate`, `scale`, `matrix`",
    );
    let src = sphere("{ scael = 2 }");
    assert_err(
        &src,
        at(&src, "scael"),
        "shapes[0].transform.scael",
        "did you mean `scale`?",
    );
    let src = sphere("{ scale = \"big\" }");
    assert_err(
        &src,
        at(&src, "\"big\""),
        "shapes[0].transform.scale",
        "expected a scale factor or an array of 3 of them [x, y, z], found a string \"big\"",
    );
    let src = sphere("{ scale = [1, 2] }");
    assert_err(
        &src,
        at(&src, "[1, 2]"),
        "shapes[0].transform.scale",
        "found an array of 2 elements",
    );
    let src = sphere("[0, 0, 1]");
    assert_err(
        &src,
        at(&src, "[0, 0, 1]"),
        "shapes[0].transform",
        "expected a table, found an array of 3 elements",
    );
    // Lights take no transform.
    let src = format!("{CAMERA}[[lights]]\ntype = \"point\"\nposition = [0, 0, 0]\nintensity = 1\ntransform = {{}}\n");
    assert_err(
        &src,
        at(&src, "transform"),
        "lights[0].transform",
        "unknown field `transform`",
    );
}

// ---- The example scene ----

#[test]
fn instancing_example_scene() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/instancing.toml");
    let mut s = load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let o = &s.scene.objects;
    let gems: Vec<&Object> = o.iter().filter(|o| o.shape.kind() == "mesh instance").collect();
    assert!(gems.len() >= 20, "{} gems", gems.len());
    let first = mesh_of(&gems[0].shape);
    assert!(gems.iter().all(|g| Arc::ptr_eq(first, mesh_of(&g.shape))));
    // Several materials.
    let mut materials: Vec<u32> = gems.iter().map(|g| g.material).collect();
    materials.sort();
    materials.dedup();
    assert!(materials.len() >= 4);
    // The ellipsoid: a sphere with a non-uniform scale.
    let ellipsoid = o.iter().find(|o| o.name == "ellipsoid").expect("an ellipsoid");
    let Shape::Instance(e) = &ellipsoid.shape else {
        panic!("the ellipsoid is an instance")
    };
    assert!(matches!(e.shape, Shape::Sphere(_)));
    let (lo, hi) = ellipsoid.shape.bounds().unwrap();
    let size = hi - lo;
    assert!(size.max_element() > 1.5 * size.min_element(), "{size}");
    assert!(!s.scene.lights.is_empty());
    assert!(matches!(s.scene.sky, Sky::Gradient { .. }));
    // The gems rest on the ground: rays going up from below it do not reach them before
    // y = -0.002.
    for g in &gems {
        let (lo, hi) = g.shape.bounds().unwrap();
        for i in 0..=10 {
            for k in 0..=10 {
                let p = lo.lerp(hi, i as f32 / 10.0);
                let q = lo.lerp(hi, k as f32 / 10.0);
                let up = Ray::new(Vec3::new(p.x, -1.0, q.z), Vec3::Y);
                assert!(
                    g.shape.intersect_t(&up, 0.0, 0.998).is_none(),
                    "{} sinks into the ground",
                    g.name
                );
            }
        }
    }
    // Built into a BVH, the centre ray hits something.
    s.scene.build_accel(Accel::Bvh);
    let ray = s.camera.ray(s.camera.width as f32 / 2.0, s.camera.height as f32 / 2.0);
    assert!(s.scene.intersect(&ray, 0.0, f32::INFINITY).is_some());
}

#[test]
fn extreme_values_never_panic() {
    // Coordinates near the f32 limit, huge and tiny transforms: loaded or refused, and
    // rendered rays neither panic.
    let cases = [
        "[meshes.m]\npositions = [[3e38, 0, 0], [3e38, 1e19, 0], [3e38, 0, 1e19], [-3e38, 0, 0], [-3e38, 1e19, 0], [-3e38, 0, 1e19]]\n\
         triangles = [[0, 1, 2], [3, 4, 5], [0, 4, 2]]\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"m\"\nmaterial = \"w\"\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"m\"\nmaterial = \"w\"\ntransform = { scale = 1e-3 }\n",
        "[meshes.m]\npositions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\ntriangles = [[0, 1, 2]]\n\
         [[shapes]]\ntype = \"mesh\"\nmesh = \"m\"\nmaterial = \"w\"\ntransform = { scale = 1e12, translate = [3e38, 3e38, 3e38] }\n",
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 3e38\nmaterial = \"w\"\n\
         transform = { rotate = { axis = [1e-45, 0, 0], angle = 1e30 }, scale = [1e10, 1e-10, 1] }\n",
        "[[shapes]]\ntype = \"plane\"\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nmaterial = \"w\"\n\
         transform = { matrix = [[1e30, 1e30, 0, 0], [1e30, -1e30, 0, 0], [0, 0, 1e-30, 0], [0, 0, 0, 1]] }\n",
    ];
    for case in cases {
        let src = format!("{CAMERA}{case}");
        if let Ok(mut s) = parse_scene(&src, "test.toml") {
            s.scene.build_accel(Accel::Bvh);
            for (x, y) in [(0.5, 0.5), (100.5, 50.5), (639.5, 359.5)] {
                let ray = s.camera.ray(x, y);
                let _ = s.scene.intersect(&ray, 0.0, f32::INFINITY);
                let _ = s.scene.occluded(&ray, 0.0, 1e30, None);
            }
        }
    }
}

#[test]
fn two_sided_flag_is_read_and_checked() {
    let base = "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n[materials.m]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n";
    let sf = glint_io::scene_file::parse_scene(&format!("{base}two_sided = false\n"), "s.toml").unwrap();
    assert!(!sf.scene.objects[0].two_sided);
    let sf = glint_io::scene_file::parse_scene(base, "s.toml").unwrap();
    assert!(sf.scene.objects[0].two_sided);
    let e = glint_io::scene_file::parse_scene(&format!("{base}two_sided = \"no\"\n"), "s.toml").unwrap_err();
    assert_eq!((e.line, e.column), (11, 13), "{e}");
    assert!(
        e.field.ends_with("two_sided") && e.message.contains("true or false"),
        "{e}"
    );
}
