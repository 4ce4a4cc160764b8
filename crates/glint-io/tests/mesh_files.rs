//! PLY and OBJ loading, and `formats::load` on bare meshes.

use glint_io::formats::load;
use glint_io::ply::{parse_ply, MeshData};
use std::io::Write;
use std::path::{Path, PathBuf};

mod common;

/// A unit cube: 8 vertices, 6 quads (12 triangles).
const CUBE_V: [[f32; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];
const CUBE_F: [[u32; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [1, 2, 6, 5],
    [0, 4, 7, 3],
];

fn header(format: &str, extra: bool) -> String {
    let mut h = format!("ply\nformat {format} 1.0\ncomment a cube\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n");
    if extra {
        h += "property uchar red\nproperty double confidence\n";
    }
    h += "element face 6\nproperty list uchar int vertex_indices\n";
    if extra {
        h += "property list uchar float junk\nelement extra 2\nproperty short a\nproperty list ushort uint b\n";
    }
    h += "end_header\n";
    h
}

fn cube_ascii(extra: bool) -> Vec<u8> {
    let mut s = header("ascii", extra);
    for v in CUBE_V {
        s += &format!("{} {} {}", v[0], v[1], v[2]);
        s += if extra { " 255 0.5\n" } else { "\n" };
    }
    for f in CUBE_F {
        s += &format!("4 {} {} {} {}", f[0], f[1], f[2], f[3]);
        s += if extra { " 2 1.5 -2\n" } else { "\n" };
    }
    if extra {
        s += "7 3 1 2 3\n-1 0\n";
    }
    s.into_bytes()
}

fn cube_binary(big: bool, extra: bool) -> Vec<u8> {
    let mut out = header(
        if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        },
        extra,
    )
    .into_bytes();
    macro_rules! put {
        ($x:expr) => {
            if big {
                out.extend_from_slice(&$x.to_be_bytes())
            } else {
                out.extend_from_slice(&$x.to_le_bytes())
            }
        };
    }
    for v in CUBE_V {
        for c in v {
            put!(c);
        }
        if extra {
            put!(255u8);
            put!(0.5f64);
        }
    }
    for f in CUBE_F {
        put!(4u8);
        for i in f {
            put!(i as i32);
        }
        if extra {
            put!(2u8);
            put!(1.5f32);
            put!(-2.0f32);
        }
    }
    if extra {
        put!(7i16);
        put!(3u16);
        put!(1u32);
        put!(2u32);
        put!(3u32);
        put!(-1i16);
        put!(0u16);
    }
    out
}

fn check_cube(m: &MeshData) {
    assert_eq!(m.positions.len(), 8);
    assert_eq!(m.triangles.len(), 12);
    let lo = m.positions.iter().copied().reduce(|a, b| a.min(b)).unwrap();
    let hi = m.positions.iter().copied().reduce(|a, b| a.max(b)).unwrap();
    assert_eq!((lo.to_array(), hi.to_array()), ([0.0; 3], [1.0; 3]));
    assert!(m.normals.is_none() && m.uvs.is_none());
}

#[test]
fn ascii_and_binary_cubes_are_identical() {
    for extra in [false, true] {
        let a = parse_ply(&cube_ascii(extra), "a.ply").unwrap();
        let le = parse_ply(&cube_binary(false, extra), "le.ply").unwrap();
        let be = parse_ply(&cube_binary(true, extra), "be.ply").unwrap();
        check_cube(&a);
        assert_eq!(a, le, "extra {extra}");
        assert_eq!(a, be, "extra {extra}");
        assert_eq!(a.triangles[0], [0, 3, 2]);
        assert_eq!(a.triangles[1], [0, 2, 1]);
    }
}

#[test]
fn normals_and_uvs_are_read() {
    let src = "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty float s\nproperty float t\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n0 1 0 0 0 1 0 1\n3 0 1 2\n";
    let m = parse_ply(src.as_bytes(), "n.ply").unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    assert_eq!(m.normals.as_ref().unwrap().len(), 3);
    assert_eq!(m.uvs.as_ref().unwrap()[2].to_array(), [0.0, 1.0]);
}

fn err_of(bytes: &[u8]) -> String {
    parse_ply(bytes, "bad.ply").unwrap_err().to_string()
}

#[test]
fn malformed_headers_are_errors_naming_the_problem() {
    let cases: [(&str, &str); 7] = [
        ("plx\nformat ascii 1.0\nend_header\n", "bad.ply:1:1: not a PLY file"),
        (
            "ply\nformat ascii 2.0\nend_header\n",
            "bad.ply:2:1: unsupported PLY version",
        ),
        ("ply\nformat utf8 1.0\nend_header\n", "bad.ply:2:1: unknown format"),
        (
            "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
            "bad.ply:3:1: a property before any `element`",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n",
            "bad.ply:4:1: unknown property type \"flot\"",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex abc\n",
            "bad.ply:3:1: element vertex: expected a non-negative integer count",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 0\n",
            "unexpected end of file in the header",
        ),
    ];
    for (src, want) in cases {
        let e = err_of(src.as_bytes());
        assert!(e.contains(want), "{src:?}: {e}");
    }
    let e = err_of(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n1 2\n");
    assert!(e.contains("no scalar property `z`"), "{e}");
    let e = err_of(
        b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    );
    assert!(e.contains("no `element face`"), "{e}");
}

#[test]
fn truncated_bodies_are_errors() {
    let full = cube_binary(false, false);
    for cut in [1, 5, 30, 60] {
        let e = err_of(&full[..full.len() - cut]);
        assert!(e.contains("face") || e.contains("vertex"), "{e}");
        assert!(e.contains("byte") || e.contains("bytes are left"), "{e}");
    }
    let full = cube_ascii(false);
    let e = err_of(&full[..full.len() - 4]);
    assert!(e.contains("element face 5") && e.contains("expected a number"), "{e}");
    // A bad token.
    let src = String::from_utf8(cube_ascii(false))
        .unwrap()
        .replacen("4 0 3 2 1", "4 0 3 x 1", 1);
    let e = err_of(src.as_bytes());
    assert!(e.contains("expected a number") && e.contains("\"x\""), "{e}");
    // A list longer than the file.
    let mut b = cube_binary(false, false);
    let at = b.len() - 6 * 17;
    b[at] = 255;
    let e = err_of(&b);
    assert!(e.contains("does not fit") || e.contains("unexpected end"), "{e}");
}

#[test]
fn huge_declared_counts_are_errors_not_allocations() {
    for format in ["binary_little_endian", "binary_big_endian", "ascii"] {
        let mut src = format!("ply\nformat {format} 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n").into_bytes();
        src.extend(std::iter::repeat_n(0u8, 1000));
        let e = err_of(&src);
        assert!(
            e.contains("bad.ply:3:1: element vertex declares 1000000000000 entries"),
            "{e}"
        );
    }
    let e = err_of(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\nproperty double x\nend_header\n",
    );
    assert!(e.contains("declares"), "{e}");
}

fn temp_file(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::File::create(&p).unwrap().write_all(bytes).unwrap();
    p
}

#[test]
fn load_reads_ply_and_frames_it() {
    let dir = tempfile::tempdir().unwrap();
    let p = temp_file(dir.path(), "cube.ply", &cube_binary(true, true));
    let sf = load(&p).unwrap();
    assert_eq!(sf.scene.objects.len(), 1);
    assert_eq!(sf.scene.objects[0].shape.triangle_count(), 12);
    let (lo, hi) = sf.scene.bounds().unwrap();
    assert_eq!((lo.to_array(), hi.to_array()), ([0.0; 3], [1.0; 3]));
    assert_eq!(sf.camera.look_at.to_array(), [0.5; 3]);
    assert!(sf.camera.eye.z > 1.5 && sf.camera.eye.y > 0.5);
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
    assert_eq!(sf.scene.ambient.x, 0.1);
}

#[test]
fn load_warns_about_skipped_triangles_and_rejects_unknown_types() {
    let dir = tempfile::tempdir().unwrap();
    let src = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 0 1\n3 0 1 9\n";
    let sf = load(&temp_file(dir.path(), "t.ply", src.as_bytes())).unwrap();
    assert_eq!(sf.scene.objects[0].shape.triangle_count(), 1);
    assert_eq!(sf.warnings.len(), 1);
    assert!(sf.warnings[0].contains("1 of 3 triangles kept"), "{:?}", sf.warnings);
    let e = load(&temp_file(dir.path(), "x.stl", b"solid")).unwrap_err().to_string();
    assert!(
        e.contains("x.stl") && e.contains(".toml (glint scene)") && e.contains(".ply (PLY mesh)"),
        "{e}"
    );
}

#[test]
fn obj_quad_triangulates_and_reads_mtl() {
    let dir = tempfile::tempdir().unwrap();
    temp_file(dir.path(), "q.mtl", b"newmtl red\nKd 0.8 0.1 0.1\n");
    let obj = b"mtllib q.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl red\nf 1 2 3 4\n";
    let sf = load(&temp_file(dir.path(), "q.obj", obj)).unwrap();
    assert_eq!(sf.scene.objects.len(), 1);
    assert_eq!(sf.scene.objects[0].shape.triangle_count(), 2);
    let m = &sf.scene.materials[sf.scene.objects[0].material as usize];
    assert_eq!(
        format!("{m:?}"),
        format!(
            "{:?}",
            glint_core::material::Material::Diffuse {
                albedo: glint_core::texture::Texture::Constant(glam::Vec3::new(0.8, 0.1, 0.1))
            }
        )
    );
    // Without the .mtl: grey and a warning.
    let obj = b"mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl red\nf 1 2 3 4\n";
    let sf = load(&temp_file(dir.path(), "m.obj", obj)).unwrap();
    assert_eq!(sf.scene.objects[0].shape.triangle_count(), 2);
    assert!(sf.warnings.iter().any(|w| w.contains("grey")), "{:?}", sf.warnings);
    let e = load(&temp_file(dir.path(), "e.obj", b"v 0 0 0\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no faces"), "{e}");
}

#[test]
fn stanford_bunny_loads() {
    let Some(path) = common::shared_scene("stanford-bunny/bun_zipper.ply") else {
        return;
    };
    let sf = load(&path).unwrap();
    assert_eq!(sf.scene.objects[0].shape.triangle_count(), 69_451);
    let (lo, hi) = sf.scene.bounds().unwrap();
    let size = hi - lo;
    assert!(
        (0.1..0.2).contains(&size.x) && (0.1..0.2).contains(&size.y) && (0.08..0.15).contains(&size.z),
        "{lo} {hi}"
    );
    assert!(sf.warnings.is_empty(), "{:?}", sf.warnings);
}
