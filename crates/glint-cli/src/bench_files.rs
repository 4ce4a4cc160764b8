//! The binary files of the ray-casting benchmark (`shared/bench/FORMAT.md`, version 1):
//! scenes (`.scn`), ray sets (`.ray`) and hit results (`.hit`), all little-endian with a
//! 128-byte header.
//!
//! Readers check everything before they trust it: the magic, the version, the kinds, that
//! the counts in the header neither overflow nor disagree with the file's length (which is
//! checked *before* anything is allocated from a count), and that every triangle index
//! names a vertex. Every error is a sentence that names the file and what is wrong with it.

use glam::Vec3;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Size of every header.
pub const HEADER_BYTES: usize = 128;
pub const SCENE_MAGIC: &[u8; 8] = b"RTBSCN01";
pub const RAY_MAGIC: &[u8; 8] = b"RTBRAY01";
pub const HIT_MAGIC: &[u8; 8] = b"RTBHIT01";
pub const VERSION: u32 = 1;
/// The prim of a miss, and of every occlusion record.
pub const INVALID_PRIM: u32 = 0xFFFF_FFFF;

/// The geometry of a scene file.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneGeometry {
    /// (centre, radius) per sphere.
    Spheres(Vec<[f32; 4]>),
    /// Vertex positions and vertex-index triples.
    Triangles {
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct SceneData {
    pub name: String,
    pub content_id: u64,
    pub geometry: SceneGeometry,
}

impl SceneData {
    /// Number of primitives (spheres or triangles).
    pub fn prims(&self) -> usize {
        match &self.geometry {
            SceneGeometry::Spheres(s) => s.len(),
            SceneGeometry::Triangles { triangles, .. } => triangles.len(),
        }
    }

    pub fn kind_name(&self) -> &'static str {
        match self.geometry {
            SceneGeometry::Spheres(_) => "spheres",
            SceneGeometry::Triangles { .. } => "triangles",
        }
    }
}

/// Closest hit or any hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    Closest,
    Occlusion,
}

impl Query {
    pub fn code(self) -> u32 {
        match self {
            Query::Closest => 0,
            Query::Occlusion => 1,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Query::Closest => "closest",
            Query::Occlusion => "occlusion",
        }
    }
}

/// One ray of a ray file: `origin + t dir` for t in [tmin, tmax] (inclusive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileRay {
    pub origin: Vec3,
    pub tmin: f32,
    pub dir: Vec3,
    pub tmax: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RayData {
    pub name: String,
    /// 0 = primary, 1 = diffuse, 2 = shadow.
    pub set_kind: u32,
    pub query: Query,
    pub width: u32,
    pub height: u32,
    pub content_id: u64,
    pub scene_content_id: u64,
    pub rays: Vec<FileRay>,
    pub pixels: Vec<u32>,
}

impl RayData {
    pub fn set_name(&self) -> &'static str {
        set_name(self.set_kind)
    }
}

pub fn set_name(kind: u32) -> &'static str {
    match kind {
        0 => "primary",
        1 => "diffuse",
        2 => "shadow",
        _ => "unknown",
    }
}

/// One record of a hit file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitRecord {
    pub t: f32,
    pub prim: u32,
}

impl HitRecord {
    pub const MISS: HitRecord = HitRecord {
        t: f32::INFINITY,
        prim: INVALID_PRIM,
    };
    pub const OCCLUDED: HitRecord = HitRecord {
        t: f32::NEG_INFINITY,
        prim: INVALID_PRIM,
    };

    /// Whether this is a hit (closest-hit query) or an occluded ray (occlusion query).
    pub fn is_hit(&self) -> bool {
        self.t.is_finite() || self.t == f32::NEG_INFINITY
    }
}

fn u32_at(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes([b[off], b[off + 1], b[off + 2], b[off + 3]])
}

fn u64_at(b: &[u8], off: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[off..off + 8]);
    u64::from_le_bytes(a)
}

fn f32_at(b: &[u8], off: usize) -> f32 {
    f32::from_bits(u32_at(b, off))
}

fn vec3_at(b: &[u8], off: usize) -> Vec3 {
    Vec3::new(f32_at(b, off), f32_at(b, off + 4), f32_at(b, off + 8))
}

/// A NUL-padded ASCII field as a string (invalid bytes are replaced, never an error).
fn name_at(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

fn describe_magic(m: &[u8]) -> String {
    match m {
        b"RTBSCN01" => "a scene file (RTBSCN01)".into(),
        b"RTBRAY01" => "a ray file (RTBRAY01)".into(),
        b"RTBHIT01" => "a hit file (RTBHIT01)".into(),
        _ => format!("magic bytes {}", String::from_utf8_lossy(m).escape_debug()),
    }
}

/// Opens `path`, reads and returns its header, the file's length, and the open file
/// positioned at the payload. `what` is "scene" or "ray" for the messages.
fn open_with_header(path: &Path, what: &str, magic: &[u8; 8]) -> Result<([u8; HEADER_BYTES], u64, File), String> {
    let p = path.display();
    let mut file = File::open(path).map_err(|e| format!("{p}: cannot open {what} file: {e}"))?;
    let len = file
        .metadata()
        .map_err(|e| format!("{p}: cannot read the file's size: {e}"))?
        .len();
    if len < HEADER_BYTES as u64 {
        return Err(format!(
            "{p}: {len} bytes, shorter than the {HEADER_BYTES}-byte header of a {what} file \
             (truncated, or not a benchmark file)"
        ));
    }
    let mut header = [0u8; HEADER_BYTES];
    file.read_exact(&mut header)
        .map_err(|e| format!("{p}: cannot read the header: {e}"))?;
    if &header[0..8] != magic {
        return Err(format!(
            "{p}: not a {what} file: it starts with {}, expected {}",
            describe_magic(&header[0..8]),
            String::from_utf8_lossy(magic)
        ));
    }
    let version = u32_at(&header, 8);
    if version != VERSION {
        return Err(format!(
            "{p}: {what} file format version {version}, but only version {VERSION} is supported"
        ));
    }
    Ok((header, len, file))
}

/// Checks that the payload the header describes is exactly what the file holds, and
/// returns its size. `parts` are (count, bytes per item, what) as the header gives them.
fn check_payload(path: &Path, len: u64, parts: &[(u64, u64, &str)]) -> Result<usize, String> {
    let p = path.display();
    let mut total: u64 = 0;
    let mut described = Vec::new();
    for &(count, size, what) in parts {
        let bytes = count.checked_mul(size).ok_or_else(|| {
            format!("{p}: the header's {what} count {count} is impossibly large ({count} x {size} bytes overflows)")
        })?;
        total = total
            .checked_add(bytes)
            .ok_or_else(|| format!("{p}: the header's counts are impossibly large (the payload size overflows)"))?;
        described.push(format!("{count} {what} x {size} B"));
    }
    let have = len - HEADER_BYTES as u64;
    if have < total {
        return Err(format!(
            "{p}: truncated: the header promises {} = {total} bytes after the {HEADER_BYTES}-byte header, \
             but the file has only {have}",
            described.join(" + ")
        ));
    }
    if have > total {
        return Err(format!(
            "{p}: {} extra bytes after the payload ({} = {total} bytes): the header's counts do not match the file",
            have - total,
            described.join(" + ")
        ));
    }
    usize::try_from(total).map_err(|_| format!("{p}: payload of {total} bytes is too large for this machine"))
}

fn read_payload(path: &Path, file: &mut File, bytes: usize) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    buf.try_reserve_exact(bytes)
        .map_err(|_| format!("{}: cannot allocate {bytes} bytes for the payload", path.display()))?;
    file.take(bytes as u64)
        .read_to_end(&mut buf)
        .map_err(|e| format!("{}: read failed: {e}", path.display()))?;
    if buf.len() != bytes {
        return Err(format!(
            "{}: the file shrank while it was read ({} of {bytes} payload bytes)",
            path.display(),
            buf.len()
        ));
    }
    Ok(buf)
}

/// Reads a scene file (see the module documentation for what is checked).
pub fn read_scene(path: &Path) -> Result<SceneData, String> {
    let p = path.display();
    let (h, len, mut file) = open_with_header(path, "scene", SCENE_MAGIC)?;
    let kind = u32_at(&h, 12);
    let prim_count = u64_at(&h, 16);
    let vert_count = u64_at(&h, 24);
    let content_id = u64_at(&h, 32);
    let name = name_at(&h[72..128]);
    // primIDs are u32 in hit files, and 0xFFFFFFFF / 0xFFFFFFFE are reserved.
    if prim_count >= 0xFFFF_FFFE {
        return Err(format!(
            "{p}: prim_count {prim_count} is too large: primitive ids must fit in 32 bits"
        ));
    }
    match kind {
        1 => {
            if vert_count != 0 {
                return Err(format!(
                    "{p}: a sphere scene (kind 1) must have vert_count 0, the header says {vert_count}"
                ));
            }
            let bytes = check_payload(path, len, &[(prim_count, 16, "spheres")])?;
            let buf = read_payload(path, &mut file, bytes)?;
            let mut spheres = Vec::with_capacity(prim_count as usize);
            for (i, c) in buf.chunks_exact(16).enumerate() {
                let s = [f32_at(c, 0), f32_at(c, 4), f32_at(c, 8), f32_at(c, 12)];
                if !s.iter().all(|v| v.is_finite()) || s[3] < 0.0 {
                    return Err(format!(
                        "{p}: sphere {i} is invalid: centre ({}, {}, {}) radius {} (need finite numbers and radius >= 0)",
                        s[0], s[1], s[2], s[3]
                    ));
                }
                spheres.push(s);
            }
            Ok(SceneData {
                name,
                content_id,
                geometry: SceneGeometry::Spheres(spheres),
            })
        }
        2 => {
            if vert_count > u32::MAX as u64 {
                return Err(format!(
                    "{p}: vert_count {vert_count} is too large: vertex indices are 32-bit"
                ));
            }
            let bytes = check_payload(
                path,
                len,
                &[(vert_count, 12, "vertices"), (prim_count, 12, "triangles")],
            )?;
            let buf = read_payload(path, &mut file, bytes)?;
            let (vb, tb) = buf.split_at(vert_count as usize * 12);
            let positions: Vec<Vec3> = vb.chunks_exact(12).map(|c| vec3_at(c, 0)).collect();
            let mut triangles = Vec::with_capacity(prim_count as usize);
            for (i, c) in tb.chunks_exact(12).enumerate() {
                let t = [u32_at(c, 0), u32_at(c, 4), u32_at(c, 8)];
                if let Some(&bad) = t.iter().find(|&&v| v as u64 >= vert_count) {
                    return Err(format!(
                        "{p}: triangle {i} uses vertex {bad}, but the file has only {vert_count} vertices"
                    ));
                }
                triangles.push(t);
            }
            Ok(SceneData {
                name,
                content_id,
                geometry: SceneGeometry::Triangles { positions, triangles },
            })
        }
        k => Err(format!("{p}: unknown scene kind {k} (1 = spheres, 2 = triangles)")),
    }
}

/// Reads a ray file (see the module documentation for what is checked).
pub fn read_rays(path: &Path) -> Result<RayData, String> {
    let p = path.display();
    let (h, len, mut file) = open_with_header(path, "ray", RAY_MAGIC)?;
    let set_kind = u32_at(&h, 12);
    if set_kind > 2 {
        return Err(format!(
            "{p}: unknown ray set kind {set_kind} (0 = primary, 1 = diffuse, 2 = shadow)"
        ));
    }
    let count = u64_at(&h, 16);
    let query = match u32_at(&h, 24) {
        0 => Query::Closest,
        1 => Query::Occlusion,
        q => return Err(format!("{p}: unknown query type {q} (0 = closest hit, 1 = occlusion)")),
    };
    let bytes = check_payload(path, len, &[(count, 32, "rays"), (count, 4, "pixel indices")])?;
    let buf = read_payload(path, &mut file, bytes)?;
    let n = count as usize;
    let (rb, pb) = buf.split_at(n * 32);
    let rays = rb
        .chunks_exact(32)
        .map(|c| FileRay {
            origin: vec3_at(c, 0),
            tmin: f32_at(c, 12),
            dir: vec3_at(c, 16),
            tmax: f32_at(c, 28),
        })
        .collect();
    let pixels = pb.chunks_exact(4).map(|c| u32_at(c, 0)).collect();
    Ok(RayData {
        name: name_at(&h[76..128]),
        set_kind,
        query,
        width: u32_at(&h, 28),
        height: u32_at(&h, 32),
        content_id: u64_at(&h, 48),
        scene_content_id: u64_at(&h, 56),
        rays,
        pixels,
    })
}

/// The bytes of a hit file: header (producer truncated to 31 bytes) and records.
pub fn encode_hits(query: Query, ray_content_id: u64, producer: &str, records: &[HitRecord]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + 8 * records.len());
    out.extend_from_slice(HIT_MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&query.code().to_le_bytes());
    out.extend_from_slice(&(records.len() as u64).to_le_bytes());
    out.extend_from_slice(&ray_content_id.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // flags: complete
    out.extend_from_slice(&0u32.to_le_bytes()); // reserved
    let mut prod = [0u8; 32];
    let pb = producer.as_bytes();
    let n = pb.len().min(31);
    prod[..n].copy_from_slice(&pb[..n]);
    out.extend_from_slice(&prod);
    out.resize(HEADER_BYTES, 0);
    for r in records {
        out.extend_from_slice(&r.t.to_le_bytes());
        out.extend_from_slice(&r.prim.to_le_bytes());
    }
    out
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to a temporary file beside `path` (same directory, so the rename is
/// atomic), syncs it and renames it over `path`: a reader never sees a half-written file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let p = path.display();
    let name = path
        .file_name()
        .ok_or_else(|| format!("{p}: the output path has no file name"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| format!("{p}: cannot create a temporary file in {}: {e}", dir.display()))?;
    let result = file
        .write_all(bytes)
        .and_then(|()| file.sync_all())
        .map_err(|e| format!("{p}: write failed: {e}"));
    drop(file);
    let result = result.and_then(|()| fs::rename(&tmp, path).map_err(|e| format!("{p}: rename failed: {e}")));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_header(kind: u32, prims: u64, verts: u64) -> Vec<u8> {
        let mut h = vec![0u8; HEADER_BYTES];
        h[0..8].copy_from_slice(SCENE_MAGIC);
        h[8..12].copy_from_slice(&1u32.to_le_bytes());
        h[12..16].copy_from_slice(&kind.to_le_bytes());
        h[16..24].copy_from_slice(&prims.to_le_bytes());
        h[24..32].copy_from_slice(&verts.to_le_bytes());
        h[72..77].copy_from_slice(b"tests");
        h
    }

    fn write_tmp(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let p = dir.join(name);
        fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn scene_errors_are_clear() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        // Too short.
        let e = read_scene(&write_tmp(d, "short.scn", b"RTBSCN01")).unwrap_err();
        assert!(
            e.contains("short.scn") && e.contains("shorter than the 128-byte header"),
            "{e}"
        );
        // Wrong magic: a ray file.
        let mut h = scene_header(1, 0, 0);
        h[0..8].copy_from_slice(RAY_MAGIC);
        let e = read_scene(&write_tmp(d, "ray.scn", &h)).unwrap_err();
        assert!(e.contains("not a scene file") && e.contains("a ray file"), "{e}");
        // Version.
        let mut h = scene_header(1, 0, 0);
        h[8..12].copy_from_slice(&2u32.to_le_bytes());
        let e = read_scene(&write_tmp(d, "v2.scn", &h)).unwrap_err();
        assert!(e.contains("version 2"), "{e}");
        // Count that overflows, and one that exceeds the file: no allocation, clear error.
        let e = read_scene(&write_tmp(d, "huge.scn", &scene_header(2, 1 << 30, u32::MAX as u64))).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        let e = read_scene(&write_tmp(d, "big.scn", &scene_header(1, 0xFFFF_FFF0, 0))).unwrap_err();
        assert!(e.contains("truncated") && e.contains("spheres"), "{e}");
        let e = read_scene(&write_tmp(d, "ids.scn", &scene_header(1, u64::MAX, 0))).unwrap_err();
        assert!(e.contains("32 bits"), "{e}");
        // Bad kind, bad index, extra bytes.
        let e = read_scene(&write_tmp(d, "kind.scn", &scene_header(3, 0, 0))).unwrap_err();
        assert!(e.contains("unknown scene kind 3"), "{e}");
        let mut tri = scene_header(2, 1, 3);
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            tri.extend_from_slice(&v.to_le_bytes());
        }
        for i in [0u32, 1, 3] {
            tri.extend_from_slice(&i.to_le_bytes());
        }
        let e = read_scene(&write_tmp(d, "idx.scn", &tri)).unwrap_err();
        assert!(e.contains("triangle 0 uses vertex 3"), "{e}");
        let mut extra = scene_header(1, 0, 0);
        extra.push(0);
        let e = read_scene(&write_tmp(d, "extra.scn", &extra)).unwrap_err();
        assert!(e.contains("1 extra bytes"), "{e}");
    }

    #[test]
    fn ray_count_overflow_is_caught() {
        let dir = tempfile::tempdir().unwrap();
        let mut h = vec![0u8; HEADER_BYTES];
        h[0..8].copy_from_slice(RAY_MAGIC);
        h[8..12].copy_from_slice(&1u32.to_le_bytes());
        h[16..24].copy_from_slice(&(u64::MAX / 8).to_le_bytes());
        let e = read_rays(&write_tmp(dir.path(), "o.ray", &h)).unwrap_err();
        assert!(e.contains("overflows"), "{e}");
    }

    #[test]
    fn hit_header_layout() {
        let b = encode_hits(
            Query::Occlusion,
            0x0102_0304_0506_0708,
            "glint-0.1",
            &[HitRecord::OCCLUDED],
        );
        assert_eq!(b.len(), 136);
        assert_eq!(&b[0..8], HIT_MAGIC);
        assert_eq!(u32_at(&b, 12), 1);
        assert_eq!(u64_at(&b, 16), 1);
        assert_eq!(u64_at(&b, 24), 0x0102_0304_0506_0708);
        assert_eq!(name_at(&b[40..72]), "glint-0.1");
        assert!(b[72..128].iter().all(|&x| x == 0));
        assert_eq!(f32_at(&b, 128), f32::NEG_INFINITY);
        assert_eq!(u32_at(&b, 132), INVALID_PRIM);
    }
}
