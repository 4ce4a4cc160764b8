//! The document layer: XML files (through `roxmltree`) become one owned tree of [`Node`]s,
//! with `<include>`s spliced in, `<default>`s collected and `$name` parameters substituted,
//! every node and attribute remembering its file and byte offset for messages. Then the typed
//! reading of property elements (`<float>`, `<rgb>`, `<transform>`...).

use super::spectrum::{spectrum_to_rgb, uniform_to_rgb, ColorUse};
use crate::scene::SceneError;
use glam::{DMat3, DMat4, DVec3, DVec4, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How deeply `<include>`s may nest.
pub(super) const MAX_INCLUDE_DEPTH: usize = 16;
/// How many `<include>`s a scene may have in all (also through nested ones): guards against
/// files that include each other's siblings exponentially.
pub(super) const MAX_INCLUDES: usize = 1024;
/// How many elements a scene may have in all, with everything included.
pub(super) const MAX_NODES: usize = 4_000_000;
/// How deeply elements may nest.
pub(super) const MAX_ELEMENT_DEPTH: usize = 64;
/// The longest attribute value after `$name` substitution, in bytes.
const MAX_ATTRIBUTE_LEN: usize = 64 << 20;
/// What `$name` substitution may add to the whole scene, in bytes.
const MAX_SUBSTITUTED: usize = 256 << 20;
/// The largest file read (an XML file, a .spd spectrum).
pub(super) const MAX_FILE_BYTES: u64 = 256 << 20;

/// The files of a scene (the main one and its includes), for turning offsets into
/// line:column.
#[derive(Default)]
pub(super) struct Files {
    names: Vec<String>,
    dirs: Vec<PathBuf>,
    /// The file that included each file (None for the scene file).
    parents: Vec<Option<usize>>,
    line_starts: Vec<Vec<usize>>,
    texts: Vec<String>,
}

/// A place in a file: the file's index and a byte offset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) struct At {
    pub file: usize,
    pub offset: usize,
}

impl Files {
    fn add(&mut self, name: String, dir: PathBuf, text: String, parent: Option<usize>) -> usize {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        self.names.push(name);
        self.dirs.push(dir);
        self.parents.push(parent);
        self.line_starts.push(starts);
        self.texts.push(text);
        self.names.len() - 1
    }

    pub fn name(&self, file: usize) -> &str {
        self.names.get(file).map_or("", String::as_str)
    }

    /// The folder that paths in the file are relative to.
    pub fn dir(&self, file: usize) -> &Path {
        self.dirs.get(file).map_or(Path::new("."), PathBuf::as_path)
    }

    /// A relative path named in `file`: tried against that file's folder, then against the
    /// folders of the files that included it, up to the scene file's (Mitsuba's file resolver
    /// does the same); the first candidate when none exists, for the error message.
    pub fn resolve(&self, file: usize, relative: &str) -> PathBuf {
        let first = self.dir(file).join(relative);
        let mut f = Some(file);
        let mut guard = 0;
        while let Some(i) = f {
            let candidate = self.dir(i).join(relative);
            if candidate.exists() {
                return candidate;
            }
            f = self.parents.get(i).copied().flatten();
            guard += 1;
            if guard > MAX_INCLUDE_DEPTH + 2 {
                break;
            }
        }
        first
    }

    /// 1-based line and column (in characters), as `roxmltree`'s `text_pos_at` counts them.
    pub fn line_col(&self, at: At) -> (usize, usize) {
        let (Some(starts), Some(text)) = (self.line_starts.get(at.file), self.texts.get(at.file)) else {
            return (0, 0);
        };
        let offset = at.offset.min(text.len());
        let line = starts.partition_point(|&s| s <= offset).max(1);
        let start = starts[line - 1];
        let column = text.get(start..offset).map_or(offset - start, |s| s.chars().count()) + 1;
        (line, column)
    }

    pub fn error(&self, at: At, field: &str, message: impl Into<String>) -> SceneError {
        let (line, column) = self.line_col(at);
        SceneError {
            file: self.name(at.file).to_string(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        }
    }

    /// `file:line:column: field: message`, the shape of a warning.
    pub fn warning(&self, at: At, field: &str, message: impl AsRef<str>) -> String {
        let (line, column) = self.line_col(at);
        format!("{}:{line}:{column}: {field}: {}", self.name(at.file), message.as_ref())
    }
}

#[derive(Clone, Debug)]
pub(super) struct Attr {
    pub name: String,
    pub value: String,
    pub at: At,
}

/// An element, with its attributes (after substitution) and element children.
#[derive(Clone, Debug)]
pub(super) struct Node {
    pub tag: String,
    pub attrs: Vec<Attr>,
    pub children: Vec<Node>,
    pub at: At,
}

impl Node {
    pub fn attr(&self, name: &str) -> Option<&Attr> {
        self.attrs.iter().find(|a| a.name == name)
    }

    pub fn get(&self, name: &str) -> Option<&str> {
        self.attr(name).map(|a| a.value.as_str())
    }

    /// `<float name="fov">`, `<bsdf type="diffuse" id="white">`: how messages name the element.
    pub fn describe(&self) -> String {
        let mut s = format!("<{}", self.tag);
        for key in ["name", "type", "id"] {
            if let Some(v) = self.get(key) {
                s.push_str(&format!(" {key}=\"{}\"", short(v)));
            }
        }
        s.push('>');
        s
    }

    /// The place of an attribute, or of the element when it has none of that name.
    pub fn at_attr(&self, name: &str) -> At {
        self.attr(name).map_or(self.at, |a| a.at)
    }
}

fn short(v: &str) -> String {
    if v.chars().count() > 40 {
        format!("{}...", v.chars().take(40).collect::<String>())
    } else {
        v.to_string()
    }
}

/// Reads a scene's XML files into one tree.
pub(super) struct Loader {
    pub files: Files,
    params: HashMap<String, String>,
    /// Canonical paths of the files being read, for include cycles.
    stack: Vec<PathBuf>,
    includes: usize,
    nodes: usize,
    /// The file whose <include> is being read.
    including: Option<usize>,
    /// Bytes produced by `$name` substitution so far.
    substituted: usize,
    pub warnings: Vec<String>,
}

impl Loader {
    pub fn new() -> Loader {
        Loader {
            files: Files::default(),
            params: HashMap::new(),
            stack: Vec::new(),
            includes: 0,
            nodes: 0,
            including: None,
            substituted: 0,
            warnings: Vec::new(),
        }
    }

    /// Parses a document and everything it includes; returns its root `<scene>` element.
    pub fn load_source(&mut self, text: String, name: String, dir: PathBuf) -> Result<Node, SceneError> {
        let file = self.files.add(name, dir, text, self.including);
        // The text lives in `files`; parse a copy of the reference's contents so that `self`
        // stays free to grow while the tree is walked.
        let text = self.files.texts[file].clone();
        let options = roxmltree::ParsingOptions {
            allow_dtd: true,
            nodes_limit: MAX_NODES as u32,
            ..roxmltree::ParsingOptions::default()
        };
        let doc = roxmltree::Document::parse_with_options(&text, options).map_err(|e| {
            let p = e.pos();
            SceneError {
                file: self.files.name(file).to_string(),
                line: p.row as usize,
                column: p.col as usize,
                field: String::new(),
                message: format!("malformed XML: {e}"),
            }
        })?;
        let root = doc.root_element();
        let at = At {
            file,
            offset: root.range().start,
        };
        if root.tag_name().name() != "scene" {
            return Err(self.files.error(
                at,
                &format!("<{}>", root.tag_name().name()),
                "expected a <scene> root element (a Mitsuba 3 scene file)",
            ));
        }
        let mut out = self.convert(file, root, 0)?;
        Ok(out.pop().unwrap_or(Node {
            tag: "scene".into(),
            attrs: Vec::new(),
            children: Vec::new(),
            at,
        }))
    }

    /// Reads and parses a file (the main scene or an include).
    pub fn load_file(&mut self, path: &Path, from: Option<(At, &str)>) -> Result<Node, SceneError> {
        let name = path.display().to_string();
        let fail = |loader: &Loader, message: String| match from {
            Some((at, field)) => loader.files.error(at, field, message),
            None => SceneError {
                file: name.clone(),
                line: 0,
                column: 0,
                field: String::new(),
                message,
            },
        };
        let canonical = std::fs::canonicalize(path).map_err(|e| fail(self, format!("cannot read {name}: {e}")))?;
        if self.stack.contains(&canonical) {
            return Err(fail(self, format!("{name} includes itself (an include cycle)")));
        }
        if self.stack.len() > MAX_INCLUDE_DEPTH {
            return Err(fail(
                self,
                format!("includes nested more than {MAX_INCLUDE_DEPTH} deep"),
            ));
        }
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        if size > MAX_FILE_BYTES {
            return Err(fail(self, format!("{name} is too large ({size} bytes)")));
        }
        let text = std::fs::read_to_string(path).map_err(|e| fail(self, format!("cannot read {name}: {e}")))?;
        let dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        self.stack.push(canonical);
        let result = self.load_source(text, name, dir);
        self.stack.pop();
        result
    }

    /// An element as zero or more nodes: `<include>` becomes the included scene's children,
    /// `<default>` nothing.
    fn convert(&mut self, file: usize, el: roxmltree::Node, depth: usize) -> Result<Vec<Node>, SceneError> {
        let at = At {
            file,
            offset: el.range().start,
        };
        let tag = el.tag_name().name().to_string();
        if depth > MAX_ELEMENT_DEPTH {
            return Err(self.files.error(
                at,
                &format!("<{tag}>"),
                format!("elements nested more than {MAX_ELEMENT_DEPTH} deep"),
            ));
        }
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return Err(self.files.error(
                at,
                &format!("<{tag}>"),
                format!("the scene has more than {MAX_NODES} elements"),
            ));
        }
        let mut attrs = Vec::new();
        for a in el.attributes() {
            let at = At {
                file,
                offset: a.range().start,
            };
            let value = self.substitute(a.value(), at, &tag)?;
            attrs.push(Attr {
                name: a.name().to_string(),
                value,
                at,
            });
        }
        let node = Node {
            tag,
            attrs,
            children: Vec::new(),
            at,
        };
        if let Some(allowed) = allowed_attributes(&node.tag) {
            for a in node.attrs.iter().filter(|a| !allowed.contains(&a.name.as_str())) {
                let w = self.files.warning(
                    a.at,
                    &node.describe(),
                    format!("attribute `{}` is not supported here: ignored", a.name),
                );
                self.warnings.push(w);
            }
        }
        match node.tag.as_str() {
            "default" if depth > 0 => {
                let (Some(name), Some(value)) = (node.get("name"), node.get("value")) else {
                    return Err(self.files.error(
                        at,
                        &node.describe(),
                        "expected both a `name` and a `value` attribute",
                    ));
                };
                // A value given from outside (none yet) or by an earlier <default> wins.
                self.params.entry(name.to_string()).or_insert_with(|| value.to_string());
                return Ok(Vec::new());
            }
            "include" if depth > 0 => return self.include(&node),
            _ => {}
        }
        let mut node = node;
        for child in el.children().filter(|c| c.is_element()) {
            let nodes = self.convert(file, child, depth + 1)?;
            node.children.extend(nodes);
        }
        Ok(vec![node])
    }

    fn include(&mut self, node: &Node) -> Result<Vec<Node>, SceneError> {
        let field = node.describe();
        let Some(filename) = node.get("filename") else {
            return Err(self.files.error(node.at, &field, "expected a `filename` attribute"));
        };
        self.includes += 1;
        if self.includes > MAX_INCLUDES {
            return Err(self
                .files
                .error(node.at, &field, format!("more than {MAX_INCLUDES} includes in all")));
        }
        let path = self.files.resolve(node.at.file, filename);
        let at = node.at_attr("filename");
        let outer = self.including.replace(node.at.file);
        let root = self.load_file(&path, Some((at, &field)));
        self.including = outer;
        Ok(root?.children)
    }

    /// Replaces every `$name` by the parameter's value.
    fn substitute(&mut self, s: &str, at: At, tag: &str) -> Result<String, SceneError> {
        if !s.contains('$') {
            return Ok(s.to_string());
        }
        let mut out = String::new();
        let mut rest = s;
        let mut added = 0;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let n = after
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(after.len());
            if n == 0 {
                out.push('$');
                rest = after;
                continue;
            }
            let name = &after[..n];
            match self.params.get(name) {
                Some(v) => {
                    out.push_str(v);
                    added += v.len();
                }
                None => {
                    return Err(self.files.error(
                        at,
                        &format!("<{tag}>"),
                        format!(
                        "undefined parameter ${name}: declare it first with <default name=\"{name}\" value=\"...\"/>"
                    ),
                    ))
                }
            }
            if out.len() > MAX_ATTRIBUTE_LEN || self.substituted + added > MAX_SUBSTITUTED {
                return Err(self
                    .files
                    .error(at, &format!("<{tag}>"), "the attribute is too long after substitution"));
            }
            rest = &after[n..];
        }
        out.push_str(rest);
        self.substituted += added;
        Ok(out)
    }
}

/// The attributes each known element may have (None: an unknown element, warned about
/// where it is read).
fn allowed_attributes(tag: &str) -> Option<&'static [&'static str]> {
    Some(match tag {
        "scene" => &["version"],
        "shape" | "bsdf" | "emitter" | "sensor" | "film" | "sampler" | "rfilter" | "integrator" | "texture"
        | "medium" | "phase" | "volume" => &["type", "id", "name"],
        "float" | "integer" | "boolean" | "string" | "rgb" | "color" => &["name", "value"],
        "spectrum" => &["name", "value", "filename"],
        "point" | "vector" | "translate" | "scale" => &["name", "value", "x", "y", "z"],
        "rotate" => &["value", "x", "y", "z", "angle"],
        "transform" => &["name"],
        "matrix" => &["value"],
        "lookat" | "lookAt" => &["origin", "target", "up"],
        "ref" => &["id", "name"],
        "default" => &["name", "value"],
        "include" => &["filename"],
        _ => return None,
    })
}

/// Tags of property elements.
pub(super) const PROPERTY_TAGS: [&str; 10] = [
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "point",
    "vector",
    "transform",
    "color",
];

/// Numbers separated by commas and/or white space.
pub(super) fn numbers(files: &Files, node: &Node, key: &str, what: &str) -> Result<Vec<f64>, SceneError> {
    let at = node.at_attr(key);
    let Some(text) = node.get(key) else {
        return Err(files.error(
            node.at,
            &node.describe(),
            format!("expected a `{key}` attribute with {what}"),
        ));
    };
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| parse_f64(files, node, at, t, what))
        .collect()
}

fn parse_f64(files: &Files, node: &Node, at: At, t: &str, what: &str) -> Result<f64, SceneError> {
    match t.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(files.error(at, &node.describe(), format!("expected {what}, found {:?}", short(t)))),
    }
}

pub(super) fn float_attr(files: &Files, node: &Node, key: &str, default: Option<f64>) -> Result<f64, SceneError> {
    match node.get(key) {
        Some(t) => parse_f64(files, node, node.at_attr(key), t, "a number"),
        None => default.ok_or_else(|| {
            files.error(
                node.at,
                &node.describe(),
                format!("expected a `{key}` attribute (a number)"),
            )
        }),
    }
}

/// A `<point>` or `<vector>`: `x`, `y`, `z` attributes (0 when missing) or a `value` of three
/// numbers.
pub(super) fn read_vec3(files: &Files, node: &Node, default: f64) -> Result<DVec3, SceneError> {
    if node.get("value").is_some() {
        let v = numbers(files, node, "value", "three numbers")?;
        return match v.as_slice() {
            [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
            [s] => Ok(DVec3::splat(*s)),
            _ => Err(files.error(
                node.at_attr("value"),
                &node.describe(),
                format!("expected three numbers, found {}", v.len()),
            )),
        };
    }
    Ok(DVec3::new(
        float_attr(files, node, "x", Some(default))?,
        float_attr(files, node, "y", Some(default))?,
        float_attr(files, node, "z", Some(default))?,
    ))
}

/// A `<transform>`'s operations, composed in document order: each one is applied after the
/// ones before it (M = op * M), as Mitsuba does.
pub(super) fn read_transform(files: &Files, node: &Node, warnings: &mut Vec<String>) -> Result<DMat4, SceneError> {
    let mut m = DMat4::IDENTITY;
    for op in &node.children {
        let field = op.describe();
        let t = match op.tag.as_str() {
            "translate" => DMat4::from_translation(read_vec3(files, op, 0.0)?),
            "scale" => {
                let s = read_vec3(files, op, 1.0)?;
                if s.x == 0.0 || s.y == 0.0 || s.z == 0.0 {
                    return Err(files.error(op.at, &field, "expected non-zero scale factors"));
                }
                DMat4::from_scale(s)
            }
            "rotate" => {
                let axis = read_vec3(files, op, 0.0)?;
                let angle = float_attr(files, op, "angle", None)?;
                let Some(axis) = axis.try_normalize() else {
                    return Err(files.error(op.at, &field, "expected a non-zero rotation axis (x, y, z or value)"));
                };
                DMat4::from_axis_angle(axis, angle.to_radians())
            }
            "matrix" => {
                let v = numbers(files, op, "value", "16 (or 9) numbers, row by row")?;
                match v.len() {
                    16 => DMat4::from_cols_array(&[
                        v[0], v[4], v[8], v[12], v[1], v[5], v[9], v[13], v[2], v[6], v[10], v[14], v[3], v[7], v[11],
                        v[15],
                    ]),
                    9 => DMat4::from_mat3(DMat3::from_cols_array(&[
                        v[0], v[3], v[6], v[1], v[4], v[7], v[2], v[5], v[8],
                    ])),
                    n => {
                        return Err(files.error(
                            op.at_attr("value"),
                            &field,
                            format!("expected 16 (or 9) numbers, row by row, found {n}"),
                        ))
                    }
                }
            }
            "lookat" | "lookAt" => {
                let get = |key: &str| -> Result<DVec3, SceneError> {
                    let v = numbers(files, op, key, "three numbers")?;
                    match v.as_slice() {
                        [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
                        _ => Err(files.error(
                            op.at_attr(key),
                            &field,
                            format!("expected three numbers, found {}", v.len()),
                        )),
                    }
                };
                let origin = get("origin")?;
                let target = get("target")?;
                let up = if op.get("up").is_some() { get("up")? } else { DVec3::Y };
                look_at(origin, target, up).ok_or_else(|| {
                    files.error(
                        op.at,
                        &field,
                        "expected an origin different from the target and an up vector not parallel to the view",
                    )
                })?
            }
            _ => {
                warnings.push(files.warning(op.at, &field, "unknown transform operation: ignored"));
                continue;
            }
        };
        m = t * m;
    }
    if !m.is_finite() {
        return Err(files.error(node.at, &node.describe(), "the transform is not finite"));
    }
    Ok(m)
}

/// Mitsuba's `Transform::look_at`: columns left, up, forward, origin (camera space looks
/// along +z with +y up and +x to the left of the image).
pub(super) fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        DVec4::new(origin.x, origin.y, origin.z, 1.0),
    ))
}

/// The raw colour of an `<rgb>` or `<spectrum>` element, converted for its use.
pub(super) fn read_color(
    files: &Files,
    node: &Node,
    use_: ColorUse,
    warnings: &mut Vec<String>,
) -> Result<Vec3, SceneError> {
    let field = node.describe();
    match node.tag.as_str() {
        "rgb" | "color" => {
            let v = numbers(files, node, "value", "one or three numbers")?;
            match v.as_slice() {
                [g] => Ok(Vec3::splat(*g as f32)),
                [r, g, b] => Ok(Vec3::new(*r as f32, *g as f32, *b as f32)),
                _ => Err(files.error(
                    node.at_attr("value"),
                    &field,
                    format!("expected one or three numbers, found {}", v.len()),
                )),
            }
        }
        "spectrum" => {
            let pairs = if let Some(filename) = node.get("filename") {
                read_spd(files, node, filename)?
            } else {
                let at = node.at_attr("value");
                let Some(text) = node.get("value") else {
                    return Err(files.error(node.at, &field, "expected a `value` (or `filename`) attribute"));
                };
                if !text.contains(':') {
                    let v = numbers(files, node, "value", "a number or wavelength:value pairs")?;
                    return match v.as_slice() {
                        [g] => Ok(uniform_to_rgb(*g, use_)),
                        _ => Err(files.error(at, &field, "expected a number or wavelength:value pairs")),
                    };
                }
                let mut pairs = Vec::new();
                for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                    let Some((w, v)) = item.split_once(':') else {
                        return Err(files.error(
                            at,
                            &field,
                            format!("expected wavelength:value, found {:?}", short(item)),
                        ));
                    };
                    let w = parse_f64(files, node, at, w, "a wavelength in nm")?;
                    let v = parse_f64(files, node, at, v, "a number")?;
                    pairs.push((w, v));
                }
                pairs
            };
            if pairs.len() < 2 || pairs.windows(2).any(|p| p[1].0 <= p[0].0) {
                return Err(files.error(
                    node.at,
                    &field,
                    "expected at least two wavelength:value pairs with increasing wavelengths",
                ));
            }
            let (rgb, clamped) = spectrum_to_rgb(&pairs, use_);
            if clamped {
                warnings.push(files.warning(
                    node.at,
                    &field,
                    format!("the spectrum is out of the sRGB gamut: clamped to {rgb} (as Mitsuba does)"),
                ));
            }
            Ok(rgb)
        }
        _ => Err(files.error(node.at, &field, "expected an <rgb> or <spectrum>")),
    }
}

/// A `.spd` file: lines of `wavelength value`, `#` comments.
fn read_spd(files: &Files, node: &Node, filename: &str) -> Result<Vec<(f64, f64)>, SceneError> {
    let path = files.resolve(node.at.file, filename);
    let at = node.at_attr("filename");
    let field = node.describe();
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    if size > MAX_FILE_BYTES {
        return Err(files.error(at, &field, format!("{} is too large", path.display())));
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| files.error(at, &field, format!("cannot read {}: {e}", path.display())))?;
    let mut pairs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_whitespace().map(str::parse::<f64>);
        match (it.next(), it.next()) {
            (Some(Ok(w)), Some(Ok(v))) if w.is_finite() && v.is_finite() => pairs.push((w, v)),
            _ => {
                return Err(files.error(
                    at,
                    &field,
                    format!("{}:{}: expected `wavelength value`", path.display(), i + 1),
                ))
            }
        }
    }
    Ok(pairs)
}
