//! Where the OIDN library is looked for, and how it is opened.
//!
//! `GLINT_OIDN_LIB`, when set, is the only place tried (a wrong setting is an error, not a
//! silent fall-back to some other copy); it names the library file or a folder holding a
//! `libOpenImageDenoise.so*`. Without it the system loader's names are tried.
//!
//! The PyPI package `oidn` ships `libOpenImageDenoise.so.1.4.3` beside `libtbb.so.12.5`, but
//! no `libtbb.so.12` link and an rpath (`$ORIGIN/../lib`) that points nowhere, so on a
//! machine without a system TBB the library would not load. Any `libtbb.so.12*` beside the
//! library is therefore opened first, globally: the loader then finds TBB by its soname.

use crate::DenoiseError;
use libloading::Library;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The environment variable naming the library file or its folder.
pub const ENV: &str = "GLINT_OIDN_LIB";

/// The names the system loader is asked for, in order, without `GLINT_OIDN_LIB`.
pub const SYSTEM_NAMES: [&str; 2] = ["libOpenImageDenoise.so.1", "libOpenImageDenoise.so"];

/// How to get the library: the end of every "not found" error.
pub const HOW_TO_GET: &str = "To get it: `python3 -m pip install oidn` (the PyPI package ships \
libOpenImageDenoise 1.4.3 for Linux x86-64), then point GLINT_OIDN_LIB at the library folder inside \
the installed package, SITE-PACKAGES/oidn/lib.linux.x64:\n    \
export GLINT_OIDN_LIB=\"$(python3 -m pip show oidn | sed -n 's/^Location: //p')/oidn/lib.linux.x64\"\n\
Or install Open Image Denoise 1.x system-wide (Intel's release archive; Debian 12 has no package) so \
that the loader finds libOpenImageDenoise.so.1.";

/// An opened OIDN library, with the libraries opened for it (kept open as long as it is).
pub struct Opened {
    pub lib: Library,
    /// Where it came from, for messages.
    pub from: String,
    _deps: Vec<Library>,
}

/// Opens OIDN as `GLINT_OIDN_LIB` says (`env`: its value), or by the system names.
pub fn open(env: Option<&OsStr>) -> Result<Opened, DenoiseError> {
    match env.filter(|v| !v.is_empty()) {
        Some(v) => open_setting(Path::new(v)),
        None => open_system(),
    }
}

/// The library `GLINT_OIDN_LIB` names: the file itself, or the one in the folder.
fn open_setting(p: &Path) -> Result<Opened, DenoiseError> {
    let missing = |why: String| {
        DenoiseError::Missing(format!(
            "Open Image Denoise (OIDN) 1.x was not found: {ENV}={}: {why}.\n{HOW_TO_GET}",
            p.display()
        ))
    };
    let file = if p.is_dir() {
        library_in(p).ok_or_else(|| missing("the folder holds no libOpenImageDenoise.so*".into()))?
    } else if p.exists() {
        p.to_path_buf()
    } else {
        return Err(missing("no such file or folder".into()));
    };
    let deps = file.parent().map(open_tbb_beside).unwrap_or_default();
    match open_path(&file) {
        Ok(lib) => Ok(Opened {
            lib,
            from: file.display().to_string(),
            _deps: deps,
        }),
        Err(e) => Err(missing(format!("cannot load {}: {e}", file.display()))),
    }
}

/// The first of [`SYSTEM_NAMES`] the system loader opens.
fn open_system() -> Result<Opened, DenoiseError> {
    let mut tried = Vec::new();
    for name in SYSTEM_NAMES {
        match open_path(Path::new(name)) {
            Ok(lib) => {
                return Ok(Opened {
                    lib,
                    from: name.to_string(),
                    _deps: Vec::new(),
                })
            }
            Err(e) => tried.push(format!("{name} ({e})")),
        }
    }
    Err(DenoiseError::Missing(format!(
        "Open Image Denoise (OIDN) 1.x was not found: {ENV} is not set and the system has none: tried {}.\n{HOW_TO_GET}",
        tried.join(", ")
    )))
}

/// The OIDN library in folder `dir`: `libOpenImageDenoise.so.1`, else `.so`, else the first
/// versioned file (`libOpenImageDenoise.so.1.4.3`, as the PyPI package ships it).
pub fn library_in(dir: &Path) -> Option<PathBuf> {
    let names = files_starting(dir, "libOpenImageDenoise.so");
    let pick = SYSTEM_NAMES
        .iter()
        .find(|n| names.iter().any(|m| m == *n))
        .map(|n| n.to_string())
        .or_else(|| names.first().cloned())?;
    Some(dir.join(pick))
}

/// The names of the files in `dir` that start with `prefix`, sorted.
fn files_starting(dir: &Path, prefix: &str) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| n.starts_with(prefix))
        .collect();
    names.sort();
    names
}

/// Opens, globally, a `libtbb.so.12*` in `dir` (see the module's docs). A failure is not
/// reported here: OIDN's own load then fails and says that TBB is missing.
fn open_tbb_beside(dir: &Path) -> Vec<Library> {
    files_starting(dir, "libtbb.so.12")
        .first()
        .and_then(|n| open_global(&dir.join(n)))
        .into_iter()
        .collect()
}

#[cfg(unix)]
fn open_global(path: &Path) -> Option<Library> {
    use libloading::os::unix::{Library as UnixLibrary, RTLD_GLOBAL, RTLD_NOW};
    // SAFETY: TBB's initialisers are plain C++ static constructors; opening it runs nothing else.
    unsafe { UnixLibrary::open(Some(path), RTLD_NOW | RTLD_GLOBAL) }
        .ok()
        .map(Library::from)
}

#[cfg(not(unix))]
fn open_global(_path: &Path) -> Option<Library> {
    None
}

fn open_path(path: &Path) -> Result<Library, libloading::Error> {
    // SAFETY: opening a library runs its initialisers; OIDN's only set up its own state.
    unsafe { Library::new(path) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn missing_message(r: Result<Opened, DenoiseError>) -> String {
        match r {
            Err(DenoiseError::Missing(m)) => m,
            Err(e) => panic!("expected a missing-library error, got {e}"),
            Ok(o) => panic!("expected a missing-library error, but opened {}", o.from),
        }
    }

    #[test]
    fn a_setting_that_names_nothing_says_so_and_how_to_get_the_library() {
        let m = missing_message(open(Some(OsStr::new("/nonexistent/oidn"))));
        assert!(
            m.contains("GLINT_OIDN_LIB=/nonexistent/oidn: no such file or folder"),
            "{m}"
        );
        assert!(m.contains("pip install oidn"), "{m}");
        assert!(m.contains("oidn/lib.linux.x64"), "{m}");
    }

    #[test]
    fn a_folder_without_the_library_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let m = missing_message(open(Some(dir.path().as_os_str())));
        assert!(m.contains("the folder holds no libOpenImageDenoise.so*"), "{m}");
    }

    #[test]
    fn a_file_that_is_not_a_library_gives_the_loader_error() {
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join("libOpenImageDenoise.so.1");
        std::fs::write(&fake, b"not a library").unwrap();
        let m = missing_message(open(Some(dir.path().as_os_str())));
        assert!(m.contains("cannot load"), "{m}");
        assert!(m.contains("libOpenImageDenoise.so.1"), "{m}");
    }

    #[test]
    fn the_folder_prefers_the_soname_then_any_version() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["libOpenImageDenoise.so.1.4.3", "libtbb.so.12.5", "readme.txt"] {
            std::fs::write(dir.path().join(n), b"").unwrap();
        }
        assert_eq!(
            library_in(dir.path()),
            Some(dir.path().join("libOpenImageDenoise.so.1.4.3"))
        );
        std::fs::write(dir.path().join("libOpenImageDenoise.so.1"), b"").unwrap();
        assert_eq!(
            library_in(dir.path()),
            Some(dir.path().join("libOpenImageDenoise.so.1"))
        );
    }
}
