//! Recording a skipped test where it will be read: on stderr and in the file
//! `GLINT_SKIP_LOG` names (`./test.sh` sets it and lists the skips at its end). Standard
//! library only, so that every crate's tests can include it
//! (`#[path = "../../glint-io/tests/common/skip.rs"] mod skip;`).

// Each including test file uses part of it.
#![allow(dead_code)]

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Records that the running test skips, and why: a line on stderr, and one appended to the
/// file named by `GLINT_SKIP_LOG` when it is set.
pub fn skip(why: &str) {
    skip_to(skip_log().as_deref(), why);
}

/// The file `GLINT_SKIP_LOG` names, if it is set.
pub fn skip_log() -> Option<PathBuf> {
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
