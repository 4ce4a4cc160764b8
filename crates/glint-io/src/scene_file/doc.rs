//! Reading typed values out of a spanned TOML document, with errors that name the line,
//! the column and the field path of the offending value.
//!
//! Everything here works on `toml_edit`'s immutable, span-preserving document: a table is
//! either a `[header]` table or an `{ inline }` table ([`Obj`]), a field is a key with its
//! item ([`Field`]), and every accessor checks the type and the range of the value and
//! says what was expected and what was found.

use super::SceneError;
use crate::image_in::ImageCache;
use crate::suggest::suggest;
use glam::Vec3;
use std::cell::RefCell;
use toml_edit::{Array, InlineTable, Item, Table, Value};

/// The source being read, for turning byte offsets into positions, and the images it
/// names (each file decoded once however many fields name it).
pub(crate) struct Ctx<'s> {
    pub src: &'s str,
    pub file: &'s str,
    pub images: RefCell<ImageCache>,
    /// The time (seconds) at which animated values are read.
    pub time: f32,
    /// What the animated values seen so far add up to.
    pub anim: RefCell<super::animation::AnimInfo>,
}

impl<'s> Ctx<'s> {
    pub fn new(src: &'s str, file: &'s str) -> Ctx<'s> {
        Ctx {
            src,
            file,
            images: RefCell::new(ImageCache::new()),
            time: 0.0,
            anim: RefCell::default(),
        }
    }

    /// A path named in the file, relative to the file's folder unless absolute.
    pub fn resolve(&self, path: &str) -> std::path::PathBuf {
        let p = std::path::Path::new(path);
        if p.is_absolute() {
            return p.to_path_buf();
        }
        match std::path::Path::new(self.file).parent() {
            Some(dir) => dir.join(p),
            None => p.to_path_buf(),
        }
    }

    /// 1-based line and column (in characters) of byte `offset`.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let mut o = offset.min(self.src.len());
        while !self.src.is_char_boundary(o) {
            o -= 1;
        }
        let before = &self.src[..o];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, column)
    }

    pub fn error(&self, offset: usize, field: &str, message: impl Into<String>) -> SceneError {
        let (line, column) = self.line_col(offset);
        SceneError {
            file: self.file.to_string(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        }
    }

    /// The text of a span, shortened for messages.
    fn text(&self, span: Option<std::ops::Range<usize>>) -> Option<String> {
        let t = self.src.get(span?)?.trim();
        if t.chars().count() > 40 {
            Some(format!("{}...", t.chars().take(37).collect::<String>()))
        } else {
            Some(t.to_string())
        }
    }

    /// What a value is, for "found ..." in messages: numbers as written, other values
    /// with their type.
    pub fn describe(&self, item: &Item) -> String {
        match item {
            Item::None => "nothing".to_string(),
            Item::Table(_) => "a table".to_string(),
            Item::ArrayOfTables(_) => "an array of tables".to_string(),
            Item::Value(v) => self.describe_value(v),
        }
    }

    pub fn describe_value(&self, v: &Value) -> String {
        let text = self.text(v.span());
        match v {
            Value::String(s) => match text {
                Some(t) => format!("a string {t}"),
                None => format!("a string {:?}", s.value()),
            },
            Value::Integer(i) => text.unwrap_or_else(|| i.value().to_string()),
            Value::Float(f) => text.unwrap_or_else(|| f.value().to_string()),
            Value::Boolean(b) => format!("a boolean {}", b.value()),
            Value::Datetime(d) => format!("a date-time {}", d.value()),
            Value::Array(a) => match a.len() {
                0 => "an empty array".to_string(),
                1 => "an array of 1 element".to_string(),
                n => format!("an array of {n} elements"),
            },
            Value::InlineTable(_) => "an inline table".to_string(),
        }
    }
}

/// `parent.key`, quoting keys that are not bare TOML keys.
pub(crate) fn join(parent: &str, key: &str) -> String {
    let bare = !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    let key = if bare { key.to_string() } else { format!("{key:?}") };
    if parent.is_empty() {
        key
    } else {
        format!("{parent}.{key}")
    }
}

fn span_start(span: Option<std::ops::Range<usize>>) -> Option<usize> {
    span.map(|r| r.start)
}

/// "`a`, `b`, `c`"
pub(crate) fn list(names: &[&str]) -> String {
    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
}

/// A `[header]` table or an `{ inline }` table, with where it is and what it is.
#[derive(Clone, Copy)]
pub(crate) enum TableRef<'a> {
    Table(&'a Table),
    Inline(&'a InlineTable),
}

#[derive(Clone)]
pub(crate) struct Obj<'a> {
    t: TableRef<'a>,
    /// Field path of the table itself (`shapes[2]`, `materials.glass`, "" for the root).
    pub path: String,
    /// Where errors about the table as a whole (a missing field) point.
    pub pos: usize,
    /// What the table is, for messages: "a sphere", "the [camera] table".
    pub what: String,
}

/// A key of a table and its item.
pub(crate) struct Field<'a> {
    pub item: &'a Item,
    pub path: String,
    /// The start of the value (or of the key where the value has no span).
    pub pos: usize,
}

impl<'a> Obj<'a> {
    pub fn root(table: &'a Table) -> Obj<'a> {
        Obj {
            t: TableRef::Table(table),
            path: String::new(),
            pos: 0,
            what: "the top level of the file".to_string(),
        }
    }

    fn new(
        t: TableRef<'a>,
        path: String,
        span: Option<std::ops::Range<usize>>,
        fallback: usize,
        what: String,
    ) -> Obj<'a> {
        Obj {
            t,
            path,
            pos: span_start(span).unwrap_or(fallback),
            what,
        }
    }

    /// The keys in document order, each with where it is: the `[header]` of a table
    /// written as one, else the key itself.
    pub fn keys(&self) -> Vec<(&'a str, usize)> {
        let place = |key: &toml_edit::Key, item: &Item| {
            let header = match item {
                Item::Table(t) => span_start(t.span()),
                Item::ArrayOfTables(a) => a.get(0).and_then(|t| span_start(t.span())),
                _ => None,
            };
            header.or_else(|| span_start(key.span())).unwrap_or(self.pos)
        };
        match self.t {
            TableRef::Table(t) => t
                .iter()
                .filter_map(|(k, _)| t.get_key_value(k).map(|(key, item)| (k, place(key, item))))
                .collect(),
            TableRef::Inline(t) => t
                .iter()
                .filter_map(|(k, _)| t.get_key_value(k).map(|(key, item)| (k, place(key, item))))
                .collect(),
        }
    }

    /// Fails on the first key that is not in `allowed`, suggesting the nearest valid one.
    pub fn check_fields(&self, ctx: &Ctx, allowed: &[&str]) -> Result<(), SceneError> {
        for (key, pos) in self.keys() {
            if !allowed.contains(&key) {
                let hint = match suggest(key, allowed) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None if allowed.is_empty() => "it takes no fields".to_string(),
                    None => format!("the valid fields are {}", list(allowed)),
                };
                return Err(ctx.error(
                    pos,
                    &join(&self.path, key),
                    format!("unknown field `{key}` in {}; {hint}", self.what),
                ));
            }
        }
        Ok(())
    }

    pub fn get(&self, key: &str) -> Option<Field<'a>> {
        let (k, item) = match self.t {
            TableRef::Table(t) => t.get_key_value(key)?,
            TableRef::Inline(t) => t.get_key_value(key)?,
        };
        if item.is_none() {
            return None;
        }
        let pos = span_start(item.span())
            .or_else(|| span_start(k.span()))
            .unwrap_or(self.pos);
        Some(Field {
            item,
            path: join(&self.path, key),
            pos,
        })
    }

    /// A field that must be there; `expected` describes its value for the error.
    pub fn require(&self, ctx: &Ctx, key: &str, expected: &str) -> Result<Field<'a>, SceneError> {
        self.get(key).ok_or_else(|| {
            ctx.error(
                self.pos,
                &join(&self.path, key),
                format!("missing required field `{key}` in {}: expected {expected}", self.what),
            )
        })
    }

    /// The `type` field, which must be one of `types`.
    pub fn kind(&self, ctx: &Ctx, types: &[&'static str], family: &str) -> Result<&'static str, SceneError> {
        let names = types.iter().map(|t| format!("\"{t}\"")).collect::<Vec<_>>().join(", ");
        let f = self.require(ctx, "type", &format!("one of {names}"))?;
        let s = f.string(ctx)?;
        if let Some(t) = types.iter().find(|t| **t == s) {
            return Ok(t);
        }
        let hint = match suggest(s, types) {
            Some(t) => format!("; did you mean \"{t}\"?"),
            None => String::new(),
        };
        Err(ctx.error(
            f.pos,
            &f.path,
            format!("unknown {family} type {s:?}: expected one of {names}{hint}"),
        ))
    }

    // Optional fields with defaults.

    pub fn f32_or(
        &self,
        ctx: &Ctx,
        key: &str,
        default: f32,
        expect: &str,
        ok: impl Fn(f64) -> bool,
    ) -> Result<f32, SceneError> {
        self.get(key).map_or(Ok(default), |f| f.f32_where(ctx, expect, ok))
    }

    pub fn int_or(&self, ctx: &Ctx, key: &str, default: i64, lo: i64, hi: i64) -> Result<i64, SceneError> {
        self.get(key).map_or(Ok(default), |f| f.int_in(ctx, lo, hi))
    }

    pub fn color_or(&self, ctx: &Ctx, key: &str, default: Vec3) -> Result<Vec3, SceneError> {
        self.get(key).map_or(Ok(default), |f| f.color(ctx))
    }

    pub fn vec3_or(&self, ctx: &Ctx, key: &str, default: Vec3) -> Result<Vec3, SceneError> {
        self.get(key).map_or(Ok(default), |f| f.vec3(ctx))
    }

    // Required fields.

    pub fn req_vec3(&self, ctx: &Ctx, key: &str) -> Result<(Vec3, Field<'a>), SceneError> {
        let f = self.require(ctx, key, "an array of 3 numbers [x, y, z]")?;
        Ok((f.vec3(ctx)?, f))
    }

    pub fn req_color(&self, ctx: &Ctx, key: &str) -> Result<Vec3, SceneError> {
        self.require(ctx, key, "a colour: [r, g, b] or a single number")?
            .color(ctx)
    }

    pub fn req_positive(&self, ctx: &Ctx, key: &str) -> Result<f32, SceneError> {
        self.require(ctx, key, "a positive number")?
            .f32_where(ctx, "a positive number", |x| x > 0.0)
    }

    /// The optional `name` field.
    pub fn name_or(&self, ctx: &Ctx, default: impl FnOnce() -> String) -> Result<String, SceneError> {
        match self.get("name") {
            Some(f) => Ok(f.string(ctx)?.to_string()),
            None => Ok(default()),
        }
    }
}

impl<'a> Field<'a> {
    fn value(&self) -> Option<&'a Value> {
        self.item.as_value()
    }

    pub fn wrong(&self, ctx: &Ctx, expected: &str) -> SceneError {
        ctx.error(
            self.pos,
            &self.path,
            format!("expected {expected}, found {}", ctx.describe(self.item)),
        )
    }

    pub fn boolean(&self, ctx: &Ctx) -> Result<bool, SceneError> {
        match self.value() {
            Some(Value::Boolean(b)) => Ok(*b.value()),
            _ => Err(self.wrong(ctx, "true or false")),
        }
    }

    pub fn string(&self, ctx: &Ctx) -> Result<&'a str, SceneError> {
        match self.value() {
            Some(Value::String(s)) => Ok(s.value().as_str()),
            _ => Err(self.wrong(ctx, "a string")),
        }
    }

    /// A finite number (integer or float) for which `ok` holds, as an f32.
    pub fn f32_where(&self, ctx: &Ctx, expect: &str, ok: impl Fn(f64) -> bool) -> Result<f32, SceneError> {
        value_f32(
            ctx,
            self.value(),
            ctx.describe(self.item),
            &self.path,
            self.pos,
            expect,
            ok,
        )
    }

    /// An integer in [lo, hi].
    pub fn int_in(&self, ctx: &Ctx, lo: i64, hi: i64) -> Result<i64, SceneError> {
        let expect = if hi == i64::MAX {
            format!("an integer of at least {lo}")
        } else {
            format!("an integer from {lo} to {hi}")
        };
        match self.value() {
            Some(Value::Integer(i)) if (lo..=hi).contains(i.value()) => Ok(*i.value()),
            Some(Value::Float(_)) => Err(ctx.error(
                self.pos,
                &self.path,
                format!("expected {expect}, found {} (a float)", ctx.describe(self.item)),
            )),
            _ => Err(self.wrong(ctx, &expect)),
        }
    }

    /// An array of exactly 3 finite numbers.
    pub fn vec3(&self, ctx: &Ctx) -> Result<Vec3, SceneError> {
        self.triple(ctx, "an array of 3 numbers [x, y, z]", "a finite number", |_| true)
    }

    /// A colour: `[r, g, b]` or one number for grey; every component finite and >= 0.
    pub fn color(&self, ctx: &Ctx) -> Result<Vec3, SceneError> {
        const EXPECT: &str = "a non-negative number";
        match self.value() {
            Some(Value::Integer(_) | Value::Float(_)) => Ok(Vec3::splat(self.f32_where(
                ctx,
                "a colour: a non-negative number or [r, g, b]",
                |x| x >= 0.0,
            )?)),
            _ => self.triple(ctx, "a colour: [r, g, b] or a single number", EXPECT, |x| x >= 0.0),
        }
    }

    fn triple(&self, ctx: &Ctx, expect: &str, elem: &str, ok: impl Fn(f64) -> bool) -> Result<Vec3, SceneError> {
        let Some(Value::Array(a)) = self.value() else {
            return Err(self.wrong(ctx, expect));
        };
        if a.len() != 3 {
            return Err(self.wrong(ctx, expect));
        }
        let mut out = [0.0f32; 3];
        for (i, v) in a.iter().enumerate() {
            let path = format!("{}[{i}]", self.path);
            let pos = span_start(v.span()).unwrap_or(self.pos);
            out[i] = value_f32(ctx, Some(v), ctx.describe_value(v), &path, pos, elem, &ok)?;
        }
        Ok(Vec3::from(out))
    }

    /// An inline array (`[1, 2, 3]`); `expected` describes it for the error.
    pub fn array(&self, ctx: &Ctx, expected: &str) -> Result<&'a Array, SceneError> {
        match self.value() {
            Some(Value::Array(a)) => Ok(a),
            _ => Err(self.wrong(ctx, expected)),
        }
    }

    /// The elements of an inline array, each a field of its own (`path[i]`) that is read
    /// like any field (the key values of an animation); `expect` describes the array.
    pub fn elements(&self, ctx: &Ctx, expect: &str) -> Result<Vec<Element>, SceneError> {
        let a = self.array(ctx, expect)?;
        Ok(a.iter()
            .enumerate()
            .map(|(i, v)| Element {
                // A copy keeps the span: errors still point into the file.
                item: Item::Value(v.clone()),
                path: format!("{}[{i}]", self.path),
                pos: value_pos(v, self.pos),
            })
            .collect())
    }

    /// Whether the value is a `[header]` or `{ inline }` table.
    pub fn is_table(&self) -> bool {
        matches!(self.item, Item::Table(_) | Item::Value(Value::InlineTable(_)))
    }

    /// A `[header]` or `{ inline }` table; `what` names it in later messages.
    pub fn table(&self, ctx: &Ctx, what: String) -> Result<Obj<'a>, SceneError> {
        match self.item {
            Item::Table(t) => Ok(Obj::new(
                TableRef::Table(t),
                self.path.clone(),
                t.span(),
                self.pos,
                what,
            )),
            Item::Value(Value::InlineTable(t)) => Ok(Obj::new(
                TableRef::Inline(t),
                self.path.clone(),
                t.span(),
                self.pos,
                what,
            )),
            _ => Err(self.wrong(ctx, "a table")),
        }
    }

    /// `[[name]]` tables, or an inline array of inline tables; `what(i)` names element i.
    pub fn tables(&self, ctx: &Ctx, what: impl Fn(usize) -> String) -> Result<Vec<Obj<'a>>, SceneError> {
        let expect = "an array of tables ([[...]] sections)";
        match self.item {
            Item::ArrayOfTables(a) => Ok(a
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    Obj::new(
                        TableRef::Table(t),
                        format!("{}[{i}]", self.path),
                        t.span(),
                        self.pos,
                        what(i),
                    )
                })
                .collect()),
            Item::Value(Value::Array(a)) => a
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let path = format!("{}[{i}]", self.path);
                    match v {
                        Value::InlineTable(t) => Ok(Obj::new(TableRef::Inline(t), path, t.span(), self.pos, what(i))),
                        _ => Err(ctx.error(
                            span_start(v.span()).unwrap_or(self.pos),
                            &path,
                            format!("expected a table, found {}", ctx.describe_value(v)),
                        )),
                    }
                })
                .collect(),
            _ => Err(self.wrong(ctx, expect)),
        }
    }
}

/// An element of an array, held as a field (see [`Field::elements`]).
pub(crate) struct Element {
    item: Item,
    pub path: String,
    pub pos: usize,
}

impl Element {
    pub fn field(&self) -> Field<'_> {
        Field {
            item: &self.item,
            path: self.path.clone(),
            pos: self.pos,
        }
    }
}

/// Where an array element starts, or `fallback` where it has no span.
pub(crate) fn value_pos(v: &Value, fallback: usize) -> usize {
    span_start(v.span()).unwrap_or(fallback)
}

/// A number as an f32 when it is finite and fits, else `None`: the quick check for long
/// arrays (mesh data), which report errors through [`value_f32`].
#[inline]
fn quick_f32(v: &Value) -> Option<f32> {
    let x = match v {
        Value::Integer(i) => *i.value() as f64,
        Value::Float(f) => *f.value(),
        _ => return None,
    };
    (x.is_finite() && x.abs() <= f32::MAX as f64).then_some(x as f32)
}

/// An element of a long array (`positions[17]`, `triangles[3][2]`): its value, and its
/// path, which is only built when there is an error to report.
pub(crate) struct Elem<'a, 'p> {
    pub v: &'a Value,
    pub parent: &'p str,
    pub index: usize,
    /// Where the element points when it has no span of its own.
    pub fallback: usize,
}

impl Elem<'_, '_> {
    pub fn path(&self) -> String {
        format!("{}[{}]", self.parent, self.index)
    }

    pub fn pos(&self) -> usize {
        value_pos(self.v, self.fallback)
    }

    /// `expected EXPECT, found ...` at the element.
    pub fn wrong(&self, ctx: &Ctx, expect: &str) -> SceneError {
        ctx.error(
            self.pos(),
            &self.path(),
            format!("expected {expect}, found {}", ctx.describe_value(self.v)),
        )
    }

    /// Exactly N finite numbers, `[x, y, z]` or `[u, v]`; `expect` describes the array.
    pub fn numbers<const N: usize>(&self, ctx: &Ctx, expect: &str) -> Result<[f32; N], SceneError> {
        let Value::Array(a) = self.v else {
            return Err(self.wrong(ctx, expect));
        };
        if a.len() != N {
            return Err(self.wrong(ctx, expect));
        }
        let mut out = [0.0f32; N];
        for (i, (o, v)) in out.iter_mut().zip(a.iter()).enumerate() {
            *o = match quick_f32(v) {
                Some(x) => x,
                None => {
                    let path = format!("{}[{i}]", self.path());
                    let pos = value_pos(v, self.pos());
                    value_f32(
                        ctx,
                        Some(v),
                        ctx.describe_value(v),
                        &path,
                        pos,
                        "a finite number",
                        |_| true,
                    )?
                }
            };
        }
        Ok(out)
    }

    /// The element as an array, with its path (the parent of its own elements); `expect`
    /// describes the array for the error.
    pub fn elems(&self, ctx: &Ctx, expect: &str) -> Result<(&Array, String), SceneError> {
        match self.v {
            Value::Array(a) => Ok((a, self.path())),
            _ => Err(self.wrong(ctx, expect)),
        }
    }
}

/// A finite number that fits an f32 and satisfies `ok`.
fn value_f32(
    ctx: &Ctx,
    v: Option<&Value>,
    found: String,
    path: &str,
    pos: usize,
    expect: &str,
    ok: impl Fn(f64) -> bool,
) -> Result<f32, SceneError> {
    let x = match v {
        Some(Value::Integer(i)) => *i.value() as f64,
        Some(Value::Float(f)) => *f.value(),
        _ => return Err(ctx.error(pos, path, format!("expected {expect}, found {found}"))),
    };
    if !x.is_finite() {
        return Err(ctx.error(
            pos,
            path,
            format!("expected {expect}, found {found} (numbers must be finite)"),
        ));
    }
    if x.abs() > f32::MAX as f64 {
        return Err(ctx.error(
            pos,
            path,
            format!("expected {expect}, found {found} (too large for 32-bit floats)"),
        ));
    }
    if !ok(x) {
        return Err(ctx.error(pos, path, format!("expected {expect}, found {found}")));
    }
    Ok(x as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_one_based_in_characters() {
        let ctx = Ctx::new("ab\ncé = 1\n", "f");
        assert_eq!(ctx.line_col(0), (1, 1));
        assert_eq!(ctx.line_col(1), (1, 2));
        assert_eq!(ctx.line_col(3), (2, 1));
        // After the two-byte 'é': column 3.
        assert_eq!(ctx.line_col(6), (2, 3));
        // Inside 'é': the character's own column.
        assert_eq!(ctx.line_col(5), (2, 2));
        assert_eq!(ctx.line_col(1000), (3, 1));
    }

    #[test]
    fn paths_quote_odd_keys() {
        assert_eq!(join("", "camera"), "camera");
        assert_eq!(join("materials", "glass"), "materials.glass");
        assert_eq!(join("materials", "my glass"), "materials.\"my glass\"");
    }
}
