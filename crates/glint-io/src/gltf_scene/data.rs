//! The bytes of a glTF asset: the .glb container, buffers (the GLB's BIN chunk, `data:`
//! URIs, external files), and accessors read from them. Every offset, length, stride and
//! count is checked against the bytes actually there before anything is read or allocated:
//! a declared count never sizes an allocation larger than the data that backs it.

use super::Fail;
use gltf::json;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;
use std::borrow::Cow;
use std::path::Path;

/// The parts of a .glb file: its JSON chunk and its first BIN chunk.
pub(super) struct Glb<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a .glb (the caller has seen the "glTF" magic). Chunks of unknown type are skipped,
/// as the spec asks.
pub(super) fn split_glb(bytes: &[u8]) -> Result<Glb<'_>, String> {
    let version = u32_at(bytes, 4).ok_or("the .glb header is truncated (fewer than 12 bytes)")?;
    if version != 2 {
        return Err(format!("a .glb of version {version}; glint reads glTF 2.0 (version 2)"));
    }
    let length = u32_at(bytes, 8).ok_or("the .glb header is truncated (fewer than 12 bytes)")? as usize;
    if length < 12 || length > bytes.len() {
        return Err(format!(
            "the .glb header gives a length of {length} bytes, but the file has {}",
            bytes.len()
        ));
    }
    let bytes = &bytes[..length];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    let mut index = 0;
    while at < bytes.len() {
        let (Some(len), Some(kind)) = (u32_at(bytes, at), bytes.get(at + 4..at + 8)) else {
            return Err(format!("chunk {index} at byte {at}: the chunk header is truncated"));
        };
        let start = at + 8;
        let end = start
            .checked_add(len as usize)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                format!(
                    "chunk {index} at byte {at}: {len} bytes of data declared but only {} are left",
                    bytes.len() - start
                )
            })?;
        match kind {
            b"JSON" if index == 0 => json = Some(&bytes[start..end]),
            b"BIN\0" if index == 1 => bin = Some(&bytes[start..end]),
            _ if index == 0 => return Err("the first chunk of a .glb must be JSON".into()),
            _ => {}
        }
        index += 1;
        // Chunks are padded to 4 bytes.
        at = (end + 3) & !3;
    }
    let json = json.ok_or("the .glb has no JSON chunk")?;
    Ok(Glb { json, bin })
}

/// Standard base64 (RFC 4648, with or without padding; whitespace is skipped).
pub(super) fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0;
    let mut padding = false;
    for (i, c) in text.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => {
                padding = true;
                continue;
            }
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return Err(format!("invalid base64: byte {c:#04x} at {i}")),
        };
        if padding {
            return Err(format!("invalid base64: data after '=' padding at {i}"));
        }
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Ok(out)
}

/// `%XX` escapes in a URI (relative file names with spaces, for example).
pub(super) fn percent_decode(uri: &str) -> Cow<'_, str> {
    if !uri.contains('%') {
        return Cow::Borrowed(uri);
    }
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    Cow::Owned(String::from_utf8_lossy(&out).into_owned())
}

/// Where a URI's bytes come from.
pub(super) enum UriData {
    Bytes(Vec<u8>),
    /// A file relative to the asset's folder (or absolute).
    File(std::path::PathBuf),
}

/// Decodes a `data:` URI or resolves a relative path against `dir`.
pub(super) fn resolve_uri(uri: &str, dir: &Path) -> Result<UriData, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, payload) = rest
            .split_once(',')
            .ok_or("a data: URI without a ',' before its data")?;
        if header.ends_with(";base64") {
            return base64_decode(payload).map(UriData::Bytes);
        }
        return Ok(UriData::Bytes(percent_decode(payload).into_owned().into_bytes()));
    }
    if let Some((scheme, _)) = uri.split_once("://") {
        return Err(format!(
            "'{uri}': a {scheme}:// URI; glint reads only files next to the asset and data: URIs"
        ));
    }
    Ok(UriData::File(dir.join(&*percent_decode(uri))))
}

/// The bytes of every buffer of the document, in order.
pub(super) struct Buffers<'a> {
    pub data: Vec<Cow<'a, [u8]>>,
}

impl<'a> Buffers<'a> {
    pub fn load(root: &json::Root, bin: Option<&'a [u8]>, dir: &Path) -> Result<Buffers<'a>, Fail> {
        let mut data = Vec::with_capacity(root.buffers.len());
        for (i, b) in root.buffers.iter().enumerate() {
            let field = format!("buffers[{i}]");
            let declared = b.byte_length.0;
            let bytes: Cow<'a, [u8]> = match &b.uri {
                None => match bin {
                    Some(bin) => Cow::Borrowed(bin),
                    None => {
                        return Err(Fail::at(
                            field,
                            "the buffer has no uri, so it is the .glb's BIN chunk, but this file has none",
                        ))
                    }
                },
                Some(uri) => match resolve_uri(uri, dir).map_err(|m| Fail::at(format!("{field}.uri"), m))? {
                    UriData::Bytes(v) => Cow::Owned(v),
                    UriData::File(path) => Cow::Owned(std::fs::read(&path).map_err(|e| {
                        Fail::at(
                            format!("{field}.uri"),
                            format!("cannot read the buffer file '{}': {e}", path.display()),
                        )
                    })?),
                },
            };
            if (bytes.len() as u64) < declared {
                return Err(Fail::at(
                    format!("{field}.byteLength"),
                    format!("{declared} bytes declared, but the data has only {}", bytes.len()),
                ));
            }
            data.push(bytes);
        }
        Ok(Buffers { data })
    }

    /// The bytes of a buffer view, checked against its buffer.
    pub fn view(&self, root: &json::Root, view: usize, field: &str) -> Result<(&[u8], Option<usize>), Fail> {
        let v = root
            .buffer_views
            .get(view)
            .ok_or_else(|| Fail::at(field, format!("bufferView {view} does not exist")))?;
        let buffer = self
            .data
            .get(v.buffer.value())
            .ok_or_else(|| Fail::at(format!("bufferViews[{view}].buffer"), "no such buffer"))?;
        let offset = v.byte_offset.map_or(0, |o| o.0);
        let length = v.byte_length.0;
        let end = offset.checked_add(length).filter(|&e| e <= buffer.len() as u64);
        let Some(end) = end else {
            return Err(Fail::at(
                format!("bufferViews[{view}]"),
                format!(
                    "bytes {offset}..{offset}+{length} lie outside buffer {} ({} bytes)",
                    v.buffer.value(),
                    buffer.len()
                ),
            ));
        };
        let stride = v.byte_stride.map(|s| s.0).filter(|&s| s > 0);
        Ok((&buffer[offset as usize..end as usize], stride))
    }
}

/// The number of components of an accessor type.
fn components(t: Type) -> usize {
    match t {
        Type::Scalar => 1,
        Type::Vec2 => 2,
        Type::Vec3 => 3,
        Type::Vec4 | Type::Mat2 => 4,
        Type::Mat3 => 9,
        Type::Mat4 => 16,
    }
}

fn type_name(t: Type) -> &'static str {
    match t {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn comp_size(c: ComponentType) -> usize {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

/// One component at the start of `b` (which holds at least its size), normalised to [0, 1]
/// or [-1, 1] per the glTF spec when `normalized`.
fn component(b: &[u8], c: ComponentType, normalized: bool) -> f64 {
    let raw = match c {
        ComponentType::I8 => f64::from(b[0] as i8),
        ComponentType::U8 => f64::from(b[0]),
        ComponentType::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        ComponentType::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
        ComponentType::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        ComponentType::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    };
    if !normalized {
        return raw;
    }
    match c {
        ComponentType::I8 => (raw / 127.0).max(-1.0),
        ComponentType::U8 => raw / 255.0,
        ComponentType::I16 => (raw / 32767.0).max(-1.0),
        ComponentType::U16 => raw / 65535.0,
        ComponentType::U32 => raw / f64::from(u32::MAX),
        ComponentType::F32 => raw,
    }
}

/// The largest accessor without a buffer view (all zeros) or sparse base, in elements: such
/// an accessor's count is not backed by any data, so it is limited here.
const MAX_UNBACKED: u64 = 1 << 24;

/// A run of elements in a buffer view, checked: `count` elements of `n` components of type
/// `comp`, `stride` bytes apart, all inside `bytes`.
struct Run<'b> {
    bytes: &'b [u8],
    stride: usize,
    count: usize,
    comp: ComponentType,
    normalized: bool,
}

impl Run<'_> {
    fn get(&self, i: usize, k: usize) -> f64 {
        let at = i * self.stride + k * comp_size(self.comp);
        component(&self.bytes[at..], self.comp, self.normalized)
    }
}

#[allow(clippy::too_many_arguments)]
fn run<'b>(
    bytes: &'b [u8],
    view_stride: Option<usize>,
    offset: u64,
    count: u64,
    n: usize,
    comp: ComponentType,
    normalized: bool,
    field: &str,
) -> Result<Run<'b>, Fail> {
    let elem = n * comp_size(comp);
    let stride = view_stride.unwrap_or(elem);
    if stride < elem {
        return Err(Fail::at(
            field,
            format!("the buffer view's byteStride {stride} is smaller than one element ({elem} bytes)"),
        ));
    }
    let need = if count == 0 {
        Some(offset)
    } else {
        (count - 1)
            .checked_mul(stride as u64)
            .and_then(|x| x.checked_add(elem as u64))
            .and_then(|x| x.checked_add(offset))
    };
    match need {
        Some(need) if need <= bytes.len() as u64 => Ok(Run {
            bytes: &bytes[offset as usize..],
            stride,
            count: count as usize,
            comp,
            normalized,
        }),
        _ => Err(Fail::at(
            field,
            format!(
                "{count} elements of {elem} bytes ({stride} apart) from byte {offset} do not fit in its buffer view of {} bytes",
                bytes.len()
            ),
        )),
    }
}

/// Reads accessor `index` as `count x n` components converted by `conv`, checking that its
/// type is one of `types`. Sparse accessors are applied on their base (or zeros).
pub(super) fn read_accessor<T: Copy + Default>(
    root: &json::Root,
    buffers: &Buffers,
    index: usize,
    field: &str,
    types: &[Type],
    conv: impl Fn(f64) -> T,
) -> Result<(Vec<T>, usize), Fail> {
    let acc = root
        .accessors
        .get(index)
        .ok_or_else(|| Fail::at(field, format!("accessor {index} does not exist")))?;
    let afield = format!("accessors[{index}]");
    let (Checked::Valid(t), Checked::Valid(c)) = (acc.type_, acc.component_type) else {
        return Err(Fail::at(afield, "the accessor's type or componentType is not valid"));
    };
    let comp = c.0;
    if !types.contains(&t) {
        let want: Vec<_> = types.iter().map(|&t| type_name(t)).collect();
        return Err(Fail::at(
            field,
            format!("accessor {index} is {}; expected {}", type_name(t), want.join(" or ")),
        ));
    }
    let n = components(t);
    let count = acc.count.0;
    let mut out: Vec<T> = match acc.buffer_view {
        Some(v) => {
            let (bytes, stride) = buffers.view(root, v.value(), &format!("{afield}.bufferView"))?;
            let offset = acc.byte_offset.map_or(0, |o| o.0);
            let r = run(bytes, stride, offset, count, n, comp, acc.normalized, &afield)?;
            let mut out = Vec::with_capacity(r.count * n);
            for i in 0..r.count {
                for k in 0..n {
                    out.push(conv(r.get(i, k)));
                }
            }
            out
        }
        None => {
            if count > MAX_UNBACKED {
                return Err(Fail::at(
                    afield,
                    format!("{count} elements without a bufferView (all zeros); glint allows at most {MAX_UNBACKED}"),
                ));
            }
            vec![conv(0.0); count as usize * n]
        }
    };
    if let Some(sparse) = &acc.sparse {
        let sfield = format!("{afield}.sparse");
        let scount = sparse.count.0;
        if scount > count {
            return Err(Fail::at(
                sfield,
                format!("{scount} sparse values for an accessor of {count}"),
            ));
        }
        let ic = match sparse.indices.component_type {
            Checked::Valid(c) => c.0,
            Checked::Invalid => return Err(Fail::at(sfield, "invalid sparse index componentType")),
        };
        let (ibytes, _) = buffers.view(root, sparse.indices.buffer_view.value(), &format!("{sfield}.indices"))?;
        let ir = run(
            ibytes,
            None,
            sparse.indices.byte_offset.0,
            scount,
            1,
            ic,
            false,
            &format!("{sfield}.indices"),
        )?;
        let (vbytes, _) = buffers.view(root, sparse.values.buffer_view.value(), &format!("{sfield}.values"))?;
        let vr = run(
            vbytes,
            None,
            sparse.values.byte_offset.0,
            scount,
            n,
            comp,
            acc.normalized,
            &format!("{sfield}.values"),
        )?;
        for s in 0..ir.count {
            let target = ir.get(s, 0) as u64;
            if target >= count {
                return Err(Fail::at(
                    format!("{sfield}.indices"),
                    format!("sparse index {target} is out of range (the accessor has {count} elements)"),
                ));
            }
            for k in 0..n {
                out[target as usize * n + k] = conv(vr.get(s, k));
            }
        }
    }
    Ok((out, n))
}

/// The component type of accessor `index`, if it exists and is valid.
pub(super) fn component_type(root: &json::Root, index: usize) -> Option<ComponentType> {
    match root.accessors.get(index)?.component_type {
        Checked::Valid(c) => Some(c.0),
        Checked::Invalid => None,
    }
}
