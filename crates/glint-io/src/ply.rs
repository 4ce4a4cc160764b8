//! A PLY reader (Stanford triangle format), written by hand: ascii, binary_little_endian
//! and binary_big_endian bodies; `element vertex` with `x y z` of any numeric type and
//! optional `nx ny nz` and `u v` (or `s t`, `texture_u texture_v`); `element face` with a
//! `vertex_indices` (or `vertex_index`) list, polygons fan-triangulated. Other elements and
//! properties are skipped by their declared types.
//!
//! Errors name the file, the header line or the byte offset and element in the body, and
//! what was expected. Nothing here panics, and no header count is trusted before it is
//! checked against the bytes that are left in the file.

use crate::scene::SceneError;
use glam::{Vec2, Vec3};
use std::path::Path;

/// The raw mesh data of a PLY file, ready for [`glint_core::mesh::Mesh::new`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<Vec2>>,
}

/// The longest header read, in bytes.
const MAX_HEADER: usize = 1 << 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Little,
    Big,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Ty::F32 | Ty::F64)
    }
}

#[derive(Clone, Debug)]
enum Prop {
    Scalar { name: String, ty: Ty },
    List { name: String, count: Ty, item: Ty },
}

impl Prop {
    fn name(&self) -> &str {
        match self {
            Prop::Scalar { name, .. } | Prop::List { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Prop>,
    line: usize,
}

const TYPES: &str = "char, uchar, short, ushort, int, uint, float, double (or int8 ... float64)";

/// Reads and parses a PLY file.
pub fn read_ply(path: &Path) -> Result<MeshData, SceneError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| err(&file, 0, format!("cannot read the PLY file: {e}")))?;
    parse_ply(&bytes, &file)
}

fn err(file: &str, line: usize, message: String) -> SceneError {
    SceneError {
        file: file.to_string(),
        line,
        column: if line > 0 { 1 } else { 0 },
        field: String::new(),
        message,
    }
}

/// Parses PLY data; `file` names it in errors.
pub fn parse_ply(bytes: &[u8], file: &str) -> Result<MeshData, SceneError> {
    let (format, elements, body_start) = parse_header(bytes, file)?;
    let body = &bytes[body_start..];
    read_body(body, body_start, format, &elements, file)
}

fn parse_header(bytes: &[u8], file: &str) -> Result<(Format, Vec<Element>, usize), SceneError> {
    let mut pos = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len() {
            return Err(err(
                file,
                line_no.max(1),
                "unexpected end of file in the header: expected a line `end_header`".into(),
            ));
        }
        if pos > MAX_HEADER {
            return Err(err(
                file,
                line_no,
                format!("the header is longer than {MAX_HEADER} bytes without an `end_header` line"),
            ));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(err(
                file,
                line_no,
                "the header line is not text (expected ASCII)".into(),
            ));
        };
        let text = text.trim_end_matches('\r');
        let words: Vec<&str> = text.split_whitespace().collect();
        if line_no == 1 {
            if text.trim() != "ply" {
                return Err(err(
                    file,
                    1,
                    "not a PLY file: expected the first line to be `ply`".into(),
                ));
            }
            continue;
        }
        let Some(&keyword) = words.first() else { continue };
        match keyword {
            "comment" | "obj_info" => {}
            "format" => format = Some(format_line(&words, file, line_no)?),
            "element" => elements.push(element_line(&words, file, line_no)?),
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(err(
                        file,
                        line_no,
                        "a property before any `element` line: expected `element NAME COUNT` first".into(),
                    ));
                };
                element.props.push(property_line(&words, file, line_no)?);
            }
            "end_header" => break,
            other => {
                return Err(err(
                    file,
                    line_no,
                    format!(
                        "unknown header keyword {other:?}: expected format, element, property, comment or end_header"
                    ),
                ))
            }
        }
    }
    let Some(format) = format else {
        return Err(err(file, line_no, "the header has no `format` line".into()));
    };
    Ok((format, elements, pos))
}

/// A header's `format ascii|binary_little_endian|binary_big_endian 1.0` line.
fn format_line(words: &[&str], file: &str, line_no: usize) -> Result<Format, SceneError> {
    if words.len() != 3 {
        return Err(err(
            file,
            line_no,
            "expected `format ascii|binary_little_endian|binary_big_endian 1.0`".into(),
        ));
    }
    let format = match words[1] {
        "ascii" => Format::Ascii,
        "binary_little_endian" => Format::Little,
        "binary_big_endian" => Format::Big,
        other => {
            return Err(err(
                file,
                line_no,
                format!("unknown format {other:?}: expected ascii, binary_little_endian or binary_big_endian"),
            ))
        }
    };
    if words[2] != "1.0" {
        return Err(err(
            file,
            line_no,
            format!("unsupported PLY version {:?}: expected 1.0", words[2]),
        ));
    }
    Ok(format)
}

/// A header's `element NAME COUNT` line.
fn element_line(words: &[&str], file: &str, line_no: usize) -> Result<Element, SceneError> {
    if words.len() != 3 {
        return Err(err(file, line_no, "expected `element NAME COUNT`".into()));
    }
    let count = words[2].parse::<u64>().map_err(|_| {
        err(
            file,
            line_no,
            format!(
                "element {}: expected a non-negative integer count, found {:?}",
                words[1], words[2]
            ),
        )
    })?;
    Ok(Element {
        name: words[1].to_string(),
        count,
        props: Vec::new(),
        line: line_no,
    })
}

/// A header's `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME` line.
fn property_line(words: &[&str], file: &str, line_no: usize) -> Result<Prop, SceneError> {
    let ty = |s: &str| {
        Ty::parse(s).ok_or_else(|| {
            err(
                file,
                line_no,
                format!("unknown property type {s:?}: expected one of {TYPES}"),
            )
        })
    };
    let prop = if words.get(1) == Some(&"list") {
        if words.len() != 5 {
            return Err(err(
                file,
                line_no,
                "expected `property list COUNT_TYPE ITEM_TYPE NAME`".into(),
            ));
        }
        let count = ty(words[2])?;
        if !count.is_int() {
            return Err(err(
                file,
                line_no,
                format!("a list count type must be an integer type, found {:?}", words[2]),
            ));
        }
        Prop::List {
            name: words[4].to_string(),
            count,
            item: ty(words[3])?,
        }
    } else {
        if words.len() != 3 {
            return Err(err(file, line_no, "expected `property TYPE NAME`".into()));
        }
        Prop::Scalar {
            name: words[2].to_string(),
            ty: ty(words[1])?,
        }
    };
    Ok(prop)
}

/// Where each vertex attribute is among an element's properties.
#[derive(Default)]
struct VertexSlots {
    pos: [Option<usize>; 3],
    normal: [Option<usize>; 3],
    uv: [Option<usize>; 2],
}

fn find(props: &[Prop], names: &[&str]) -> Option<usize> {
    props
        .iter()
        .position(|p| matches!(p, Prop::Scalar { .. }) && names.contains(&p.name()))
}

/// A reader over the body, ascii or binary, that knows its byte offset.
struct Body<'a> {
    data: &'a [u8],
    pos: usize,
    base: usize,
    format: Format,
}

impl Body<'_> {
    fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// Reads one value; the error message says what was expected.
    fn value(&mut self, ty: Ty) -> Result<f64, String> {
        let at = self.base + self.pos;
        if self.format == Format::Ascii {
            while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            let start = self.pos;
            while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            if start == self.pos {
                return Err(format!("unexpected end of file at byte {at}: expected a number"));
            }
            let token = std::str::from_utf8(&self.data[start..self.pos]).unwrap_or("?");
            let v: f64 = token
                .parse()
                .map_err(|_| format!("expected a number at byte {}, found {token:?}", self.base + start))?;
            if ty.is_int() && v.fract() != 0.0 {
                return Err(format!(
                    "expected an integer at byte {}, found {token:?}",
                    self.base + start
                ));
            }
            return Ok(v);
        }
        let n = ty.size();
        if self.remaining() < n {
            return Err(format!(
                "unexpected end of file at byte {at}: expected {n} more bytes ({} left)",
                self.remaining()
            ));
        }
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&self.data[self.pos..self.pos + n]);
        if self.format == Format::Big {
            b[..n].reverse();
        }
        self.pos += n;
        Ok(match ty {
            Ty::I8 => b[0] as i8 as f64,
            Ty::U8 => b[0] as f64,
            Ty::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Ty::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Ty::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Ty::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Ty::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Ty::F64 => f64::from_le_bytes(b),
        })
    }

    /// Reads a list's length, checked against the bytes left.
    fn list_len(&mut self, count: Ty, item: Ty) -> Result<usize, String> {
        let at = self.base + self.pos;
        let n = self.value(count)?;
        if n < 0.0 {
            return Err(format!("a negative list length {n} at byte {at}"));
        }
        // Each item takes at least its size in binary, and at least 2 bytes ("0 ") in ascii
        // (1 for the last one).
        let min = if self.format == Format::Ascii {
            1.0
        } else {
            item.size() as f64
        };
        if n * min > self.remaining() as f64 {
            return Err(format!(
                "a list of {n} items at byte {at} does not fit in the {} bytes left in the file",
                self.remaining()
            ));
        }
        Ok(n as usize)
    }
}

/// The least bytes element `e` can take, checked against the `remaining` bytes of the body:
/// no count is trusted beyond the file's size.
fn min_size(e: &Element, format: Format, remaining: usize, file: &str) -> Result<usize, SceneError> {
    let min_size: usize = e
        .props
        .iter()
        .map(|p| match (format, p) {
            (Format::Ascii, _) => 1,
            (_, Prop::Scalar { ty, .. }) => ty.size(),
            (_, Prop::List { count, .. }) => count.size(),
        })
        .sum();
    let need = (e.count as u128) * (min_size as u128);
    if need > remaining as u128 {
        return Err(err(
            file,
            e.line,
            format!(
                "element {} declares {} entries, which need at least {need} bytes, but only {} bytes are left in the file",
                e.name, e.count, remaining
            ),
        ));
    }
    Ok(min_size)
}

/// Where the vertex element's positions (required), normals and uvs are.
fn vertex_slots(e: &Element, file: &str) -> Result<VertexSlots, SceneError> {
    let mut slots = VertexSlots::default();
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        slots.pos[i] = find(&e.props, &[axis]);
        if slots.pos[i].is_none() {
            return Err(err(
                file,
                e.line,
                format!("element vertex has no scalar property `{axis}`: expected x, y and z"),
            ));
        }
    }
    for (i, axis) in ["nx", "ny", "nz"].iter().enumerate() {
        slots.normal[i] = find(&e.props, &[axis]);
    }
    slots.uv[0] = find(&e.props, &["u", "s", "texture_u", "texture_s"]);
    slots.uv[1] = find(&e.props, &["v", "t", "texture_v", "texture_t"]);
    Ok(slots)
}

/// Which of the face element's properties is its list of vertex indices.
fn face_indices(e: &Element, file: &str) -> Result<usize, SceneError> {
    e.props
        .iter()
        .position(|p| matches!(p, Prop::List { .. }) && matches!(p.name(), "vertex_indices" | "vertex_index"))
        .ok_or_else(|| {
            err(
                file,
                e.line,
                "element face has no `property list <count type> <index type> vertex_indices`".into(),
            )
        })
}

/// Reads one entry of element `e`: its scalars into `row` (a list counts as 0.0 there), the
/// list at `index_prop` into `poly`.
fn read_row(
    body: &mut Body<'_>,
    e: &Element,
    index_prop: Option<usize>,
    row: &mut Vec<f64>,
    poly: &mut Vec<f64>,
) -> Result<(), String> {
    row.clear();
    for (pi, p) in e.props.iter().enumerate() {
        match p {
            Prop::Scalar { ty, .. } => row.push(body.value(*ty)?),
            Prop::List { count, item, .. } => {
                let n = body.list_len(*count, *item)?;
                row.push(0.0);
                let keep = index_prop == Some(pi);
                if keep {
                    poly.clear();
                }
                for _ in 0..n {
                    let v = body.value(*item)?;
                    if keep {
                        poly.push(v);
                    }
                }
            }
        }
    }
    Ok(())
}

fn read_body(
    data: &[u8],
    base: usize,
    format: Format,
    elements: &[Element],
    file: &str,
) -> Result<MeshData, SceneError> {
    let mut out = MeshData::default();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut have_vertex = false;
    let mut have_face = false;
    let mut body = Body {
        data,
        pos: 0,
        base,
        format,
    };
    let mut row = Vec::new();
    let mut poly: Vec<f64> = Vec::new();
    for e in elements {
        if min_size(e, format, body.remaining(), file)? == 0 {
            continue; // nothing to read
        }
        let count = e.count as usize;
        let is_vertex = e.name == "vertex";
        let is_face = e.name == "face";
        let mut slots = VertexSlots::default();
        let mut index_prop = None;
        if is_vertex {
            if have_vertex {
                return Err(err(file, e.line, "a second `element vertex`: expected one".into()));
            }
            have_vertex = true;
            slots = vertex_slots(e, file)?;
            out.positions = Vec::with_capacity(count);
            if slots.normal.iter().all(Option::is_some) {
                normals = Vec::with_capacity(count);
            }
            if slots.uv.iter().all(Option::is_some) {
                uvs = Vec::with_capacity(count);
            }
        } else if is_face {
            if have_face {
                return Err(err(file, e.line, "a second `element face`: expected one".into()));
            }
            have_face = true;
            index_prop = Some(face_indices(e, file)?);
            out.triangles = Vec::with_capacity(count.min(body.remaining() / 4));
        }
        for k in 0..count {
            read_row(&mut body, e, index_prop, &mut row, &mut poly)
                .map_err(|m| err(file, 0, format!("element {} {k}: {m}", e.name)))?;
            if is_vertex {
                let get = |s: Option<usize>| s.map_or(0.0, |i| row[i]) as f32;
                out.positions
                    .push(Vec3::new(get(slots.pos[0]), get(slots.pos[1]), get(slots.pos[2])));
                if slots.normal.iter().all(Option::is_some) {
                    normals.push(Vec3::new(
                        get(slots.normal[0]),
                        get(slots.normal[1]),
                        get(slots.normal[2]),
                    ));
                }
                if slots.uv.iter().all(Option::is_some) {
                    uvs.push(Vec2::new(get(slots.uv[0]), get(slots.uv[1])));
                }
            } else if is_face {
                // Out-of-range and negative indices become u32::MAX: Mesh::new counts
                // and skips those triangles.
                let idx = |v: f64| {
                    if v >= 0.0 && v < u32::MAX as f64 && v.fract() == 0.0 {
                        v as u32
                    } else {
                        u32::MAX
                    }
                };
                for j in 2..poly.len() {
                    out.triangles.push([idx(poly[0]), idx(poly[j - 1]), idx(poly[j])]);
                }
            }
        }
    }
    if !have_vertex {
        return Err(err(file, 0, "the header declares no `element vertex`".into()));
    }
    if !have_face {
        return Err(err(
            file,
            0,
            "the header declares no `element face`: expected triangles or polygons (a point cloud cannot be rendered)"
                .into(),
        ));
    }
    if !normals.is_empty() {
        out.normals = Some(normals);
    }
    if !uvs.is_empty() {
        out.uvs = Some(uvs);
    }
    Ok(out)
}
