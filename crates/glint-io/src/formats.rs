//! The one list of the file formats glint reads and writes. Every front end (the `glint`
//! command's render, info, trace, bench and convert; the Python package; the web page)
//! loads through [`load`] or [`load_str`], and every list of formats shown to a user
//! (`glint --help`, errors for an unknown extension) is made from [`FORMATS`], so that a
//! format added here is known everywhere at once.
//!
//! To add a format: write its loader (a `fn(&Path) -> Result<SceneFile, SceneError>`, and
//! for a text format a `fn(&str, &str)` that parses source held in memory), add a
//! [`Format`] row to [`FORMATS`], and add its tests beside the loader and in
//! `tests/formats.rs`.

use crate::convert::{write_glint_scene, ConvertError};
use crate::scene::{SceneError, SceneFile};
use std::path::Path;

/// Loads a file of the format.
pub type LoadFn = fn(&Path) -> Result<SceneFile, SceneError>;
/// Parses source text held in memory: `(source, file name for messages)`. Relative paths in
/// it (meshes, textures, includes) are resolved against the current folder.
pub type ParseFn = fn(&str, &str) -> Result<SceneFile, SceneError>;
/// Writes a scene in the format; returns notes on what the format could not hold.
pub type WriteFn = fn(&SceneFile, &Path) -> Result<Vec<String>, ConvertError>;

/// One file format: how to recognize, read and (for `glint convert`) write it.
pub struct Format {
    /// What it is, for help text: "glint scene", "PLY mesh", ...
    pub name: &'static str,
    /// The file extensions, lower case, without the dot.
    pub extensions: &'static [&'static str],
    pub load: LoadFn,
    /// For text formats: reading from memory (the web page has no files).
    pub parse: Option<ParseFn>,
    /// For the formats `glint convert` can write.
    pub write: Option<WriteFn>,
}

/// Every format glint reads, in the order help texts list them.
pub const FORMATS: [Format; 6] = [
    Format {
        name: "glint scene",
        extensions: &["toml"],
        load: crate::scene_file::load_scene,
        parse: Some(crate::scene_file::parse_scene),
        write: Some(write_glint_scene),
    },
    Format {
        name: "pbrt-v4 scene",
        extensions: &["pbrt"],
        load: crate::pbrt::load_pbrt,
        parse: Some(|source, file| crate::pbrt::parse_pbrt(source, file, Path::new("."))),
        write: None,
    },
    Format {
        name: "Mitsuba 3 scene",
        extensions: &["xml"],
        load: crate::mitsuba::load_mitsuba,
        parse: Some(|source, file| crate::mitsuba::parse_mitsuba(source, file, Path::new("."))),
        write: None,
    },
    Format {
        name: "glTF 2.0 scene",
        extensions: &["gltf", "glb"],
        load: crate::gltf_scene::load_gltf,
        parse: None,
        write: None,
    },
    Format {
        name: "PLY mesh",
        extensions: &["ply"],
        load: crate::mesh_file::load_ply,
        parse: None,
        write: None,
    },
    Format {
        name: "OBJ mesh",
        extensions: &["obj"],
        load: crate::mesh_file::load_obj,
        parse: None,
        write: None,
    },
];

const fn extension_count() -> usize {
    let mut n = 0;
    let mut i = 0;
    while i < FORMATS.len() {
        n += FORMATS[i].extensions.len();
        i += 1;
    }
    n
}

/// Every extension of [`FORMATS`], in its order (made from the table at compile time).
pub const EXTENSIONS: [&str; extension_count()] = {
    let mut out = [""; extension_count()];
    let (mut i, mut k) = (0, 0);
    while i < FORMATS.len() {
        let mut j = 0;
        while j < FORMATS[i].extensions.len() {
            out[k] = FORMATS[i].extensions[j];
            k += 1;
            j += 1;
        }
        i += 1;
    }
    out
};

/// The format of a file name or a bare extension (`"scene.PBRT"`, `"pbrt"`, `".pbrt"`),
/// by its extension, ignoring case.
pub fn find(name_or_ext: &str) -> Option<&'static Format> {
    let ext = match name_or_ext.rsplit_once('.') {
        Some((_, ext)) => ext,
        None => name_or_ext,
    };
    let ext = ext.to_ascii_lowercase();
    FORMATS.iter().find(|f| f.extensions.contains(&ext.as_str()))
}

/// `.toml (glint scene), .pbrt (pbrt-v4 scene), ...` for the formats `keep` selects.
pub fn describe(keep: impl Fn(&Format) -> bool) -> String {
    let mut parts = Vec::new();
    for f in FORMATS.iter().filter(|f| keep(f)) {
        let exts = f
            .extensions
            .iter()
            .map(|e| format!(".{e}"))
            .collect::<Vec<_>>()
            .join(", ");
        parts.push(format!("{exts} ({})", f.name));
    }
    parts.join("; ")
}

/// What `glint convert` reads and writes, for its help text.
pub fn convert_help() -> String {
    format!(
        "Convert any scene glint reads to one it writes. Reads: {}. Writes: {}.",
        describe(|_| true),
        describe(|f| f.write.is_some())
    )
}

fn unknown(file: &str, ext: &str, what: &str, keep: impl Fn(&Format) -> bool) -> SceneError {
    let found = if ext.is_empty() {
        "no extension".to_string()
    } else {
        format!("'.{ext}'")
    };
    SceneError::whole_file(file, format!("unknown file type ({found}): {what} {}", describe(keep)))
}

fn extension(path: &Path) -> String {
    path.extension()
        .map_or(String::new(), |e| e.to_string_lossy().to_ascii_lowercase())
}

/// Loads a scene or mesh file of any format in [`FORMATS`], chosen by its extension.
pub fn load(path: &Path) -> Result<SceneFile, SceneError> {
    let ext = extension(path);
    match find(&ext).filter(|_| !ext.is_empty()) {
        Some(format) => (format.load)(path),
        None => Err(unknown(&path.display().to_string(), &ext, "glint reads", |_| true)),
    }
}

/// Parses a text format from memory; `name` is the file's name (its extension picks the
/// format, and messages name it) or a bare extension.
pub fn load_str(source: &str, name: &str) -> Result<SceneFile, SceneError> {
    let parse = find(name).and_then(|f| f.parse);
    match parse {
        Some(parse) => parse(source, name),
        None => {
            let ext = name.rsplit_once('.').map_or(name, |(_, e)| e).to_ascii_lowercase();
            Err(unknown(name, &ext, "from text, glint reads", |f| f.parse.is_some()))
        }
    }
}

/// The writer for `out`'s extension (for `glint convert`, which asks before loading), or
/// an error listing the formats glint writes.
pub fn writer(out: &Path) -> Result<WriteFn, ConvertError> {
    let ext = extension(out);
    let write = find(&ext).filter(|_| !ext.is_empty()).and_then(|f| f.write);
    write.ok_or_else(|| {
        ConvertError(unknown(&out.display().to_string(), &ext, "glint writes", |f| f.write.is_some()).to_string())
    })
}

/// Writes `sf` in the format of `out`'s extension; returns notes on what that format
/// could not hold.
pub fn write(sf: &SceneFile, out: &Path) -> Result<Vec<String>, ConvertError> {
    writer(out)?(sf, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_extension_belongs_to_one_format() {
        assert_eq!(EXTENSIONS, ["toml", "pbrt", "xml", "gltf", "glb", "ply", "obj"]);
        for ext in EXTENSIONS {
            let owners = FORMATS.iter().filter(|f| f.extensions.contains(&ext)).count();
            assert_eq!(owners, 1, "{ext}");
            assert_eq!(ext, ext.to_ascii_lowercase());
        }
    }

    #[test]
    fn find_takes_names_and_extensions_in_any_case() {
        assert_eq!(find("a/b/Scene.PBRT").map(|f| f.name), Some("pbrt-v4 scene"));
        assert_eq!(find("glb").map(|f| f.name), Some("glTF 2.0 scene"));
        assert_eq!(find(".obj").map(|f| f.name), Some("OBJ mesh"));
        assert!(find("mesh.stl").is_none());
    }

    #[test]
    fn unknown_extensions_list_what_is_supported() {
        let e = load(Path::new("model.stl")).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("model.stl", 0));
        assert!(e.message.contains("'.stl'"), "{e}");
        for ext in EXTENSIONS {
            assert!(e.message.contains(&format!(".{ext}")), "{e}");
        }
        let e = load(Path::new("Makefile")).unwrap_err();
        assert!(e.message.contains("no extension"), "{e}");
    }

    #[test]
    fn text_formats_load_from_memory() {
        let toml = "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n";
        let sf = load_str(toml, "mine.toml").unwrap();
        assert!(sf.scene.objects.is_empty());
        let e = load_str("[camera", "bad.toml").unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("bad.toml", 1));
        let pbrt = "WorldBegin\nShape \"sphere\" \"float radius\" 2\n";
        assert_eq!(load_str(pbrt, "pbrt").unwrap().scene.objects.len(), 1);
        let xml = "<scene version=\"3.0.0\"><shape type=\"sphere\"/></scene>";
        assert_eq!(load_str(xml, "s.xml").unwrap().scene.objects.len(), 1);
        let e = load_str("ply", "m.ply").unwrap_err();
        assert!(
            e.message.contains(".toml (glint scene)") && !e.message.contains("PLY mesh"),
            "{e}"
        );
    }

    #[test]
    fn only_glint_scenes_are_written() {
        let sf = crate::scene_file::showcase();
        let dir = std::env::temp_dir().join(format!("glint-formats-{}", std::process::id()));
        let e = write(&sf, &dir.join("out.pbrt")).unwrap_err();
        assert!(e.0.contains("glint writes .toml (glint scene)"), "{e}");
        assert!(convert_help().contains("Writes: .toml (glint scene)."));
    }
}
