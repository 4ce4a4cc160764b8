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
pub mod toml;

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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

/// Records that the running test skips, and why: a line on stderr, and one appended to the
/// file named by `GLINT_SKIP_LOG` when it is set.
pub fn skip(why: &str) {
    skip_to(skip_log().as_deref(), why);
}

/// The file `GLINT_SKIP_LOG` names, if it is set.
fn skip_log() -> Option<PathBuf> {
    std::env::var_os("GLINT_SKIP_LOG").map(PathBuf::from)
}

/// [`skip`] with the log file given. Each line once per test binary (a property test asks
/// at each of its cases).
pub fn skip_to(log: Option<&Path>, why: &str) {
    static SEEN: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("?");
    let line = format!(
        "{}/{}::{test}: {why}\n",
        env!("CARGO_PKG_NAME"),
        env!("CARGO_CRATE_NAME")
    );
    let new = SEEN.lock().map_or(true, |mut seen| seen.insert(line.clone()));
    if !new {
        return;
    }
    eprint!("skipped: {line}");
    if let Some(log) = log {
        // One write of one short line to a file opened for appending: lines from tests
        // running at the same time do not interleave.
        let written = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(log)
            .and_then(|mut f| f.write_all(line.as_bytes()));
        if let Err(e) = written {
            panic!("cannot record the skip in GLINT_SKIP_LOG={}: {e}", log.display());
        }
    }
}
