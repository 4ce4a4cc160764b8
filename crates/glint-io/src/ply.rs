//! A PLY reader (Stanford triangle format), written by hand: ascii, binary_little_endian
//! and binary_big_endian bodies; `element vertex` with `x y z` of any numeric type and
//! optional `nx ny nz`, `u v` (or `s t`, `texture_u texture_v`) and `red green blue`
//! (integer colours scaled to 0..1 by their type's maximum); `element face` with a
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
    /// Linear RGB per vertex, where the file has `red green blue`. The loaders of bare PLY,
    /// pbrt and Mitsuba leave them unused (as those renderers do); a glint scene's mesh
    /// uses them with `vertex_colors = true`.
    pub colors: Option<Vec<Vec3>>,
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

    /// What a colour of this type is divided by to be 0..1: an integer type's maximum.
    fn colour_scale(self) -> f64 {
        match self {
            Ty::I8 => i8::MAX as f64,
            Ty::U8 => u8::MAX as f64,
            Ty::I16 => i16::MAX as f64,
            Ty::U16 => u16::MAX as f64,
            Ty::I32 => i32::MAX as f64,
            Ty::U32 => u32::MAX as f64,
            Ty::F32 | Ty::F64 => 1.0,
        }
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
    color: [Option<usize>; 3],
    /// What each colour channel is divided by (see [`Ty::colour_scale`]).
    color_scale: [f64; 3],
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
    for (i, channel) in ["red", "green", "blue"].iter().enumerate() {
        slots.color[i] = find(&e.props, &[channel, &format!("diffuse_{channel}")]);
        slots.color_scale[i] = match slots.color[i].map(|k| &e.props[k]) {
            Some(Prop::Scalar { ty, .. }) => ty.colour_scale(),
            _ => 1.0,
        };
    }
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

/// The vertex element's attributes as they are read, each kept only where the file has
/// all of its properties.
#[derive(Default)]
struct Vertices {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    colors: Option<Vec<Vec3>>,
}

impl Vertices {
    fn new(slots: &VertexSlots, count: usize) -> Vertices {
        let all = |s: &[Option<usize>]| s.iter().all(Option::is_some);
        Vertices {
            positions: Vec::with_capacity(count),
            normals: all(&slots.normal).then(|| Vec::with_capacity(count)),
            uvs: all(&slots.uv).then(|| Vec::with_capacity(count)),
            colors: all(&slots.color).then(|| Vec::with_capacity(count)),
        }
    }

    /// Adds the vertex whose scalars are `row`.
    fn push(&mut self, slots: &VertexSlots, row: &[f64]) {
        let get = |s: Option<usize>| s.map_or(0.0, |i| row[i]) as f32;
        let vec3 = |s: &[Option<usize>; 3]| Vec3::new(get(s[0]), get(s[1]), get(s[2]));
        self.positions.push(vec3(&slots.pos));
        if let Some(n) = &mut self.normals {
            n.push(vec3(&slots.normal));
        }
        if let Some(uv) = &mut self.uvs {
            uv.push(Vec2::new(get(slots.uv[0]), get(slots.uv[1])));
        }
        if let Some(c) = &mut self.colors {
            let scale = Vec3::from(slots.color_scale.map(|x| x as f32));
            c.push(vec3(&slots.color) / scale);
        }
    }
}

/// Fan-triangulates the polygon of vertex indices `poly` onto `triangles`. Out-of-range and
/// negative indices become u32::MAX: Mesh::new counts and skips those triangles.
fn push_polygon(triangles: &mut Vec<[u32; 3]>, poly: &[f64]) {
    let idx = |v: f64| {
        if v >= 0.0 && v < u32::MAX as f64 && v.fract() == 0.0 {
            v as u32
        } else {
            u32::MAX
        }
    };
    for j in 2..poly.len() {
        triangles.push([idx(poly[0]), idx(poly[j - 1]), idx(poly[j])]);
    }
}

fn read_body(
    data: &[u8],
    base: usize,
    format: Format,
    elements: &[Element],
    file: &str,
) -> Result<MeshData, SceneError> {
    let mut vertices: Option<Vertices> = None;
    let mut triangles: Option<Vec<[u32; 3]>> = None;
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
        let mut slots = VertexSlots::default();
        let mut index_prop = None;
        if e.name == "vertex" {
            if vertices.is_some() {
                return Err(err(file, e.line, "a second `element vertex`: expected one".into()));
            }
            slots = vertex_slots(e, file)?;
            vertices = Some(Vertices::new(&slots, count));
        } else if e.name == "face" {
            if triangles.is_some() {
                return Err(err(file, e.line, "a second `element face`: expected one".into()));
            }
            index_prop = Some(face_indices(e, file)?);
            triangles = Some(Vec::with_capacity(count.min(body.remaining() / 4)));
        }
        for k in 0..count {
            read_row(&mut body, e, index_prop, &mut row, &mut poly)
                .map_err(|m| err(file, 0, format!("element {} {k}: {m}", e.name)))?;
            if let (Some(v), true) = (&mut vertices, e.name == "vertex") {
                v.push(&slots, &row);
            } else if let (Some(t), true) = (&mut triangles, e.name == "face") {
                push_polygon(t, &poly);
            }
        }
    }
    let Some(v) = vertices else {
        return Err(err(file, 0, "the header declares no `element vertex`".into()));
    };
    let Some(triangles) = triangles else {
        return Err(err(
            file,
            0,
            "the header declares no `element face`: expected triangles or polygons (a point cloud cannot be rendered)"
                .into(),
        ));
    };
    // An element of count 0 is skipped above, so its attributes are never empty here.
    Ok(MeshData {
        positions: v.positions,
        triangles,
        normals: v.normals.filter(|n| !n.is_empty()),
        uvs: v.uvs.filter(|u| !u.is_empty()),
        colors: v.colors.filter(|c| !c.is_empty()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ascii(vertex_props: &str, rows: &str) -> String {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n{vertex_props}element face 1\nproperty list uchar int vertex_indices\nend_header\n{rows}3 0 1 2\n"
        )
    }

    #[test]
    fn vertex_colours_are_read_and_integers_scaled_to_one() {
        let props = "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n";
        let d = parse_ply(
            ascii(props, "0 0 0 255 0 51 9\n1 0 0 0 255 0 9\n0 1 0 0 0 255 9\n").as_bytes(),
            "c.ply",
        )
        .unwrap();
        let c = d.colors.expect("colours");
        assert_eq!(c[0], Vec3::new(1.0, 0.0, 0.2));
        assert_eq!(c[2], Vec3::Z);
        let floats = "property float red\nproperty float green\nproperty float blue\n";
        let d = parse_ply(
            ascii(floats, "0 0 0 0.5 2 0\n1 0 0 0 0 0\n0 1 0 0 0 0\n").as_bytes(),
            "c.ply",
        )
        .unwrap();
        assert_eq!(
            d.colors.unwrap()[0],
            Vec3::new(0.5, 2.0, 0.0),
            "float colours as they are"
        );
        // Two of three channels are no colour.
        let partial = "property uchar red\nproperty uchar green\n";
        let d = parse_ply(ascii(partial, "0 0 0 1 1\n1 0 0 1 1\n0 1 0 1 1\n").as_bytes(), "c.ply").unwrap();
        assert_eq!((d.colors, d.positions.len(), d.triangles.len()), (None, 3, 1));
    }
}
