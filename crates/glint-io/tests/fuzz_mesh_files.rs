//! Mutation fuzzing of the mesh readers (PLY: glint's own parser; OBJ/MTL: tobj behind
//! glint's checks): byte flips, truncations, insertions and deletions of real files and
//! of small hand-written ones must give a mesh or an error, never a panic or a hang, and
//! never an allocation sized by a lying header.

use glint_io::ply::parse_ply;
use proptest::prelude::*;

const ASCII_PLY: &str =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
property float u\nproperty float v\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n\
0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n3 0 1 2\n4 0 1 2 3\n";

fn binary_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n"
        .to_vec();
    for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.push(3);
    for i in 0u32..3 {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

mod common;
use common::fuzz::{apply, Edit};

/// The bytes of a file under ../shared/scenes (None, recorded as a skip, without ../shared).
fn shared(rel: &str) -> Option<Vec<u8>> {
    let p = common::shared_scene(rel)?;
    Some(std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let one = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        any::<usize>().prop_map(Edit::Truncate),
        (
            any::<usize>(),
            prop::collection::vec(
                prop_oneof![Just(b' '), Just(b'\n'), Just(b'9'), Just(b'-'), any::<u8>()],
                1..12
            )
        )
            .prop_map(|(i, v)| Edit::Insert(i, v)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Delete(i, n)),
    ];
    prop::collection::vec(one, 1..5)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn mutated_ply_files_never_panic(e in edits()) {
        for base in [ASCII_PLY.as_bytes().to_vec(), binary_ply()] {
            let _ = parse_ply(&apply(base, &e), "fuzz.ply");
        }
    }

    #[test]
    fn mutated_obj_files_never_panic(e in edits()) {
        let dir = tempfile::tempdir().unwrap();
        let base = b"mtllib box.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\ng a\nusemtl red\nf 1//1 2//1 3//1\nf -4 -2 -1\n".to_vec();
        std::fs::write(dir.path().join("box.mtl"), apply(b"newmtl red\nKd 1 0 0\nKe 0 0 0\n".to_vec(), &e)).unwrap();
        let p = dir.path().join("m.obj");
        std::fs::write(&p, apply(base, &e)).unwrap();
        let _ = glint_io::formats::load(&p);
    }
}

#[test]
fn mutated_real_assets_never_panic() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 40,
        ..ProptestConfig::default()
    });
    if let Some(bunny) = shared("stanford-bunny/bun_zipper_res4.ply") {
        runner
            .run(&edits(), |e| {
                let _ = parse_ply(&apply(bunny.clone(), &e), "bunny.ply");
                Ok(())
            })
            .unwrap();
    }
    if let Some(obj) = shared("cornell-box-mcguire-obj/CornellBox-Original.obj") {
        let dir = tempfile::tempdir().unwrap();
        runner
            .run(&edits(), |e| {
                let p = dir.path().join("c.obj");
                std::fs::write(&p, apply(obj.clone(), &e)).unwrap();
                let _ = glint_io::formats::load(&p);
                Ok(())
            })
            .unwrap();
    }
}

#[test]
fn a_huge_declared_count_is_an_error_not_an_allocation() {
    let src = ASCII_PLY.replace("element vertex 4", "element vertex 4000000000000");
    let e = parse_ply(src.as_bytes(), "huge.ply").unwrap_err();
    assert!(e.to_string().contains("huge.ply"), "{e}");
}
