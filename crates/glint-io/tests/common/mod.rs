//! Helpers shared by glint-io's test files (each includes them with `mod common;`).
//!
//! ../shared, beside the repository, holds public assets (scenes, Mitsuba references) that
//! are never copied into it. A test that needs them and finds ../shared absent is skipped,
//! and says so where it will be read: on stderr and, when `GLINT_SKIP_LOG` names a file
//! (`./test.sh` sets it), as one line in that file, which `./test.sh` prints at the end. When
//! ../shared is there but a file a test names is not, the checkout is broken: the test fails.

// Every test file includes this module but none uses all of it.
#![allow(dead_code)]

pub mod fuzz;
pub mod images;
pub mod skip;
pub mod toml;

// Each test file uses some of them.
#[allow(unused_imports)]
pub use skip::{skip, skip_log, skip_to};

use std::path::{Path, PathBuf};

/// ../shared beside the repository, or the folder `GLINT_SHARED` names (to check what the
/// suite does without it: `GLINT_SHARED=/nonexistent ./test.sh`).
pub fn shared_root() -> PathBuf {
    match std::env::var_os("GLINT_SHARED") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared"),
    }
}

/// A file or folder under ../shared (such as `scenes/stanford-bunny/bun_zipper.ply`), or
/// `None` when ../shared is absent (the skip is recorded: see [`skip`]). Panics when
/// ../shared is there but `rel` is not.
#[track_caller]
pub fn shared(rel: &str) -> Option<PathBuf> {
    shared_in(&shared_root(), rel)
}

/// [`shared`] with ../shared at `root`.
#[track_caller]
pub fn shared_in(root: &Path, rel: &str) -> Option<PathBuf> {
    shared_logged(root, rel, skip_log().as_deref())
}

/// [`shared_in`] recording a skip in `log` rather than in `GLINT_SKIP_LOG` (so the tests of
/// this helper do not list themselves as skipped in the suite's summary).
#[track_caller]
pub fn shared_logged(root: &Path, rel: &str, log: Option<&Path>) -> Option<PathBuf> {
    if !root.is_dir() {
        skip_to(log, &format!("../shared is absent (needs ../shared/{rel})"));
        return None;
    }
    let p = root.join(rel);
    assert!(
        p.exists(),
        "../shared/{rel} is missing: ../shared is here, so the test needs it (a broken or old checkout of ../shared?)"
    );
    Some(p)
}

/// A file under ../shared/scenes: [`shared`] for `scenes/{rel}`.
#[track_caller]
pub fn shared_scene(rel: &str) -> Option<PathBuf> {
    shared(&format!("scenes/{rel}"))
}
