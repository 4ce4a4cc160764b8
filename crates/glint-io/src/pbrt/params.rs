//! Parameter lists: `"float fov" [ 45 ]`, `"rgb L" [ 1 1 1 ]`, `"bool twosided" true`, ...
//! Each parameter keeps where it was declared and whether the directive used it, so that
//! the ones it did not are reported.

use crate::scene::SceneError;
use std::cell::Cell;

/// A place in a file, for messages.
#[derive(Clone, Debug, PartialEq)]
pub struct Loc {
    pub file: String,
    pub line: usize,
    pub col: usize,
}

impl Loc {
    pub fn error(&self, field: &str, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.clone(),
            line: self.line,
            column: self.col,
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub fn warning(&self, directive: &str, message: &str) -> String {
        format!(
            "{}:{}:{}: Directive \"{directive}\": {message}",
            self.file, self.line, self.col
        )
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Str(String),
    Bool(bool),
}

/// The declared types pbrt-v4 knows, and the older aliases.
pub const TYPES: [&str; 17] = [
    "integer",
    "float",
    "point2",
    "vector2",
    "point3",
    "vector3",
    "normal",
    "normal3",
    "point",
    "vector",
    "color",
    "rgb",
    "spectrum",
    "blackbody",
    "bool",
    "string",
    "texture",
];

#[derive(Debug)]
pub struct Param {
    pub ty: String,
    pub name: String,
    pub values: Vec<Value>,
    pub loc: Loc,
    pub used: Cell<bool>,
}

impl Param {
    pub fn nums(&self) -> Option<Vec<f64>> {
        self.values
            .iter()
            .map(|v| match v {
                Value::Num(x) => Some(*x),
                _ => None,
            })
            .collect()
    }

    pub fn strs(&self) -> Option<Vec<&str>> {
        self.values
            .iter()
            .map(|v| match v {
                Value::Str(s) => Some(s.as_str()),
                _ => None,
            })
            .collect()
    }

    /// Checks the values against the declared type: numbers for numeric types, strings
    /// for string/texture, `true`/`false` for bool; spectrum takes either numbers or one
    /// string.
    pub fn check(&self, directive: &str) -> Result<(), SceneError> {
        let field = format!("Directive \"{directive}\"");
        let fail = |what: &str| {
            Err(self.loc.error(
                &field,
                format!("parameter \"{} {}\": expected {what}", self.ty, self.name),
            ))
        };
        let all_num = self.values.iter().all(|v| matches!(v, Value::Num(_)));
        let all_str = self.values.iter().all(|v| matches!(v, Value::Str(_)));
        let per = match self.ty.as_str() {
            "integer" | "float" | "blackbody" => 1,
            "point2" | "vector2" => 2,
            "point3" | "vector3" | "normal" | "normal3" | "point" | "vector" | "color" | "rgb" => 3,
            "bool" => {
                return if self.values.iter().all(|v| matches!(v, Value::Bool(_))) {
                    Ok(())
                } else {
                    fail("`true` or `false`")
                }
            }
            "string" | "texture" => return if all_str { Ok(()) } else { fail("strings") },
            "spectrum" => {
                if all_str && self.values.len() == 1 {
                    return Ok(());
                }
                if all_num && self.values.len().is_multiple_of(2) && !self.values.is_empty() {
                    return Ok(());
                }
                return fail("a named spectrum (one string) or wavelength-value pairs");
            }
            _ => unreachable!("types are checked when parsed"),
        };
        if !all_num {
            return fail("numbers");
        }
        if self.values.is_empty() || !self.values.len().is_multiple_of(per) {
            return fail(&format!("a multiple of {per} numbers, found {}", self.values.len()));
        }
        if self.ty == "integer" {
            if let Some(x) = self.nums().unwrap_or_default().iter().find(|x| x.fract() != 0.0) {
                return fail(&format!("integers, found {x}"));
            }
        }
        Ok(())
    }
}

/// The parameters of one directive.
#[derive(Debug, Default)]
pub struct Params {
    pub list: Vec<Param>,
    pub directive: String,
}

impl Params {
    fn field(&self) -> String {
        format!("Directive \"{}\"", self.directive)
    }

    /// The parameter `name`, marked used; the last one wins when repeated.
    pub fn get(&self, name: &str) -> Option<&Param> {
        let p = self.list.iter().rev().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    /// Marks a parameter used without reading it (glint ignores it on purpose).
    pub fn ignore(&self, name: &str) {
        for p in self.list.iter().filter(|p| p.name == name) {
            p.used.set(true);
        }
    }

    fn typed(&self, name: &str, types: &[&str]) -> Result<Option<&Param>, SceneError> {
        let Some(p) = self.get(name) else { return Ok(None) };
        if !types.contains(&p.ty.as_str()) {
            let want = types
                .iter()
                .map(|t| format!("\"{t} {name}\""))
                .collect::<Vec<_>>()
                .join(" or ");
            return Err(p.loc.error(
                &self.field(),
                format!("parameter \"{} {}\" has the wrong type: expected {want}", p.ty, p.name),
            ));
        }
        Ok(Some(p))
    }

    pub fn floats(&self, name: &str) -> Result<Option<Vec<f64>>, SceneError> {
        Ok(self.typed(name, &["float"])?.and_then(Param::nums))
    }

    pub fn float(&self, name: &str, default: f64) -> Result<f64, SceneError> {
        Ok(self.floats(name)?.and_then(|v| v.first().copied()).unwrap_or(default))
    }

    pub fn ints(&self, name: &str) -> Result<Option<Vec<f64>>, SceneError> {
        Ok(self.typed(name, &["integer"])?.and_then(Param::nums))
    }

    pub fn int(&self, name: &str, default: i64) -> Result<i64, SceneError> {
        Ok(self
            .ints(name)?
            .and_then(|v| v.first().copied())
            .map_or(default, |x| x as i64))
    }

    pub fn bool(&self, name: &str, default: bool) -> Result<bool, SceneError> {
        let Some(p) = self.typed(name, &["bool"])? else {
            return Ok(default);
        };
        Ok(match p.values.first() {
            Some(Value::Bool(b)) => *b,
            _ => default,
        })
    }

    pub fn string(&self, name: &str) -> Result<Option<String>, SceneError> {
        Ok(self
            .typed(name, &["string"])?
            .and_then(|p| p.strs())
            .and_then(|v| v.first().map(|s| s.to_string())))
    }

    pub fn strings(&self, name: &str) -> Result<Option<Vec<String>>, SceneError> {
        Ok(self
            .typed(name, &["string"])?
            .and_then(|p| p.strs())
            .map(|v| v.into_iter().map(str::to_string).collect()))
    }

    /// point3/vector3/normal values as triples.
    pub fn triples(&self, name: &str, types: &[&str]) -> Result<Option<Vec<[f64; 3]>>, SceneError> {
        Ok(self
            .typed(name, types)?
            .and_then(Param::nums)
            .map(|v| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()))
    }

    pub fn pairs(&self, name: &str, types: &[&str]) -> Result<Option<Vec<[f64; 2]>>, SceneError> {
        Ok(self
            .typed(name, types)?
            .and_then(Param::nums)
            .map(|v| v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()))
    }

    pub fn point3(&self, name: &str, default: [f64; 3]) -> Result<[f64; 3], SceneError> {
        Ok(self
            .triples(name, &["point3", "point", "vector3", "vector"])?
            .and_then(|v| v.first().copied())
            .unwrap_or(default))
    }

    /// The parameters nobody read.
    pub fn unused(&self) -> impl Iterator<Item = &Param> {
        self.list.iter().filter(|p| !p.used.get())
    }
}
