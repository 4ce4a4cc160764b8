//! `glint bench rays` on a hand-made benchmark scene (2 spheres) and ray set (3 rays),
//! written byte by byte with the header layout of shared/bench/FORMAT.md: the hits it
//! writes, and a clear error for a truncated ray file. (A correctness check, not timing:
//! it runs with --reps 1 --min-rep-time 0.)

use std::path::Path;
use std::process::{Command, Output};

const RAY_CONTENT_ID: u64 = 0x1122_3344_5566_7788;
const SCENE_CONTENT_ID: u64 = 0x0A0B_0C0D_0E0F_1011;

fn glint(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glint"))
        .args(args)
        .output()
        .expect("glint runs")
}

fn put(buf: &mut [u8], off: usize, bytes: &[u8]) {
    buf[off..off + bytes.len()].copy_from_slice(bytes);
}

/// A temporary folder holding `two.scn`, the scene of [`scene_file`], and its path.
fn two_spheres() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("two.scn");
    std::fs::write(&scene, scene_file()).unwrap();
    (dir, scene)
}

/// Two spheres: 0 at (0,0,5) radius 1, 1 at (3,0,10) radius 2.
fn scene_file() -> Vec<u8> {
    let mut h = vec![0u8; 128];
    put(&mut h, 0, b"RTBSCN01");
    put(&mut h, 8, &1u32.to_le_bytes()); // version
    put(&mut h, 12, &1u32.to_le_bytes()); // kind: spheres
    put(&mut h, 16, &2u64.to_le_bytes()); // prim_count
    put(&mut h, 24, &0u64.to_le_bytes()); // vert_count
    put(&mut h, 32, &SCENE_CONTENT_ID.to_le_bytes());
    put(&mut h, 40, &1u64.to_le_bytes()); // seed
    for (i, v) in [-1.0f32, -2.0, 4.0, 5.0, 2.0, 12.0].iter().enumerate() {
        put(&mut h, 48 + 4 * i, &v.to_le_bytes()); // bbox
    }
    put(&mut h, 72, b"two-spheres");
    for v in [0.0f32, 0.0, 5.0, 1.0, 3.0, 0.0, 10.0, 2.0] {
        h.extend_from_slice(&v.to_le_bytes());
    }
    h
}

/// Three rays: along +z from the origin (hits sphere 0 at t = 4), along +z from (3,0,0)
/// (hits sphere 1 at t = 8), along -x from the origin (misses). `query` 0 = closest hit,
/// 1 = occlusion; `tmax` of every ray.
fn ray_file(query: u32, tmax: f32) -> Vec<u8> {
    let mut h = vec![0u8; 128];
    put(&mut h, 0, b"RTBRAY01");
    put(&mut h, 8, &1u32.to_le_bytes()); // version
    put(&mut h, 12, &(if query == 1 { 2u32 } else { 0 }).to_le_bytes()); // set kind
    put(&mut h, 16, &3u64.to_le_bytes()); // count
    put(&mut h, 24, &query.to_le_bytes());
    put(&mut h, 28, &3u32.to_le_bytes()); // width
    put(&mut h, 32, &1u32.to_le_bytes()); // height
    put(&mut h, 40, &7u64.to_le_bytes()); // seed
    put(&mut h, 48, &RAY_CONTENT_ID.to_le_bytes());
    put(&mut h, 56, &SCENE_CONTENT_ID.to_le_bytes());
    put(&mut h, 76, b"two-spheres/test");
    let rays: [[f32; 8]; 3] = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, tmax],
        [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, tmax],
        [0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, tmax],
    ];
    for r in rays {
        for v in r {
            h.extend_from_slice(&v.to_le_bytes());
        }
    }
    for p in 0u32..3 {
        h.extend_from_slice(&p.to_le_bytes());
    }
    h
}

fn u32_at(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes(b[off..off + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], off: usize) -> u64 {
    u64::from_le_bytes(b[off..off + 8].try_into().unwrap())
}

/// Runs `glint bench rays` and returns the hit file's header and (t, prim) records.
fn run_and_read(dir: &Path, scene: &Path, rays: &Path, extra: &[&str]) -> (Vec<u8>, Vec<(f32, u32)>) {
    let out = dir.join("out.hit");
    let mut args = vec![
        "bench",
        "rays",
        scene.to_str().unwrap(),
        rays.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--reps",
        "1",
        "--build-reps",
        "1",
        "--min-rep-time",
        "0",
        "--threads",
        "1,2",
    ];
    args.extend_from_slice(extra);
    let o = glint(&args);
    assert!(
        o.status.success(),
        "glint failed: {}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let b = std::fs::read(&out).unwrap();
    assert_eq!(b.len(), 128 + 3 * 8, "header + 3 records");
    let recs = (0..3)
        .map(|i| {
            let off = 128 + 8 * i;
            (f32::from_bits(u32_at(&b, off)), u32_at(&b, off + 4))
        })
        .collect();
    (b[..128].to_vec(), recs)
}

#[test]
fn hits_of_a_hand_made_scene() {
    let (dir, scene) = two_spheres();

    // Closest hit.
    let rays = dir.path().join("two.primary.ray");
    std::fs::write(&rays, ray_file(0, f32::INFINITY)).unwrap();
    let (h, recs) = run_and_read(dir.path(), &scene, &rays, &[]);
    assert_eq!(&h[0..8], b"RTBHIT01");
    assert_eq!(u32_at(&h, 8), 1, "version");
    assert_eq!(u32_at(&h, 12), 0, "query: closest");
    assert_eq!(u64_at(&h, 16), 3, "count");
    assert_eq!(u64_at(&h, 24), RAY_CONTENT_ID, "content id of the ray file");
    assert_eq!(u32_at(&h, 32), 0, "flags");
    assert_eq!(u32_at(&h, 36), 0, "reserved");
    let producer = &h[40..72];
    assert_eq!(&producer[..9], b"glint-0.1");
    assert!(producer[9..].iter().all(|&c| c == 0));
    assert!(h[72..128].iter().all(|&c| c == 0), "reserved bytes are zero");
    assert_eq!(recs[0], (4.0, 0), "sphere 0 at t = 4");
    assert_eq!(recs[1], (8.0, 1), "sphere 1 at t = 8");
    assert_eq!(recs[2], (f32::INFINITY, 0xFFFF_FFFF), "miss");

    // The same with the naive loop.
    let (_, naive) = run_and_read(dir.path(), &scene, &rays, &["--accel", "none"]);
    assert_eq!(naive, recs);

    // tmax is inclusive: tmax = 4 still hits sphere 0, not sphere 1 (t = 8).
    std::fs::write(&rays, ray_file(0, 4.0)).unwrap();
    let (_, recs) = run_and_read(dir.path(), &scene, &rays, &[]);
    assert_eq!(recs[0], (4.0, 0));
    assert_eq!(recs[1], (f32::INFINITY, 0xFFFF_FFFF));

    // Occlusion: occluded = -inf, else +inf; prim always 0xFFFFFFFF.
    let shadow = dir.path().join("two.shadow.ray");
    std::fs::write(&shadow, ray_file(1, 100.0)).unwrap();
    let (h, recs) = run_and_read(dir.path(), &scene, &shadow, &["--json"]);
    assert_eq!(u32_at(&h, 12), 1, "query: occlusion");
    assert_eq!(
        recs,
        vec![
            (f32::NEG_INFINITY, 0xFFFF_FFFF),
            (f32::NEG_INFINITY, 0xFFFF_FFFF),
            (f32::INFINITY, 0xFFFF_FFFF)
        ]
    );
}

#[test]
fn json_has_the_headline_fields() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("two.scn");
    let rays = dir.path().join("two.primary.ray");
    std::fs::write(&scene, scene_file()).unwrap();
    std::fs::write(&rays, ray_file(0, f32::INFINITY)).unwrap();
    let o = glint(&[
        "bench",
        "rays",
        scene.to_str().unwrap(),
        rays.to_str().unwrap(),
        "--json",
        "--reps",
        "1",
        "--min-rep-time",
        "0",
        "--threads",
        "1,all",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["scene"], "two-spheres");
    assert_eq!(v["rays"], 3);
    assert!(v["build_seconds"].as_f64().unwrap() >= 0.0);
    assert!(v["mrays_per_second_1_thread"].as_f64().unwrap() > 0.0);
    assert!(v["mrays_per_second_all_threads"].as_f64().unwrap() > 0.0);
    assert!((v["hit_fraction"].as_f64().unwrap() - 2.0 / 3.0).abs() < 1e-9);
}

#[test]
fn truncated_and_mismatched_files_give_clear_errors() {
    let (dir, scene) = two_spheres();
    let out = dir.path().join("never.hit");

    // A ray file cut short in its payload.
    let rays = dir.path().join("cut.ray");
    let full = ray_file(0, f32::INFINITY);
    std::fs::write(&rays, &full[..full.len() - 5]).unwrap();
    let o = glint(&[
        "bench",
        "rays",
        scene.to_str().unwrap(),
        rays.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("cut.ray") && err.contains("truncated"), "{err}");
    assert!(
        err.contains("3 rays") && err.contains("108 bytes"),
        "says what was expected: {err}"
    );
    assert!(!out.exists(), "no hit file on error");

    // Cut inside the header.
    std::fs::write(&rays, &full[..100]).unwrap();
    let o = glint(&["bench", "rays", scene.to_str().unwrap(), rays.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("cut.ray") && err.contains("header"),
        "{err}"
    );

    // A count that would overflow the size computation.
    let mut huge = full.clone();
    put(&mut huge, 16, &(u64::MAX / 4).to_le_bytes());
    std::fs::write(&rays, &huge).unwrap();
    let o = glint(&["bench", "rays", scene.to_str().unwrap(), rays.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.contains("cut.ray") && err.contains("overflows"), "{err}");

    // Arguments swapped: the ray file where the scene belongs.
    std::fs::write(&rays, &full).unwrap();
    let o = glint(&["bench", "rays", rays.to_str().unwrap(), scene.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("not a scene file") && err.contains("a ray file"),
        "{err}"
    );
}
