//! Helpers for tests that need the OIDN library: they run where it loads and skip, with the
//! skip recorded for `./test.sh`'s summary, where it is absent. Other crates' tests include
//! this file by path (`#[path = "../../glint-denoise/tests/common/mod.rs"] mod oidn_common;`).

// Each including test file uses part of it.
#![allow(dead_code)]

#[path = "../../../glint-io/tests/common/skip.rs"]
pub mod skip;

/// True when OIDN loads. Without it: false, and the skip is recorded, when `GLINT_OIDN_LIB`
/// is unset (a machine without OIDN); a panic when it is set (the setting is broken, and
/// a test run that was meant to denoise must not pass by skipping).
#[track_caller]
pub fn oidn_loads() -> bool {
    match glint_denoise::available() {
        Ok(()) => true,
        Err(e) if std::env::var_os(glint_denoise::find::ENV).is_some() => {
            panic!("{} is set but OIDN does not load: {e}", glint_denoise::find::ENV)
        }
        Err(_) => {
            skip::skip("needs Open Image Denoise (./test.sh installs it; or set GLINT_OIDN_LIB)");
            false
        }
    }
}
