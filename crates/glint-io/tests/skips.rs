//! The helper every test that needs ../shared goes through (tests/common): it skips, and
//! records the skip, only when ../shared is absent, and fails when ../shared is there but
//! lacks a file a test names.

mod common;

use std::path::Path;

#[test]
fn an_absent_shared_folder_skips_and_a_present_one_must_hold_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("skips.log");
    assert_eq!(
        common::shared_logged(&dir.path().join("no-such-folder"), "scenes/a.ply", Some(&log)),
        None
    );
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.ends_with(": ../shared is absent (needs ../shared/scenes/a.ply)\n"),
        "{text}"
    );
    std::fs::create_dir(dir.path().join("scenes")).unwrap();
    std::fs::write(dir.path().join("scenes/a.ply"), "ply").unwrap();
    assert_eq!(
        common::shared_in(dir.path(), "scenes/a.ply"),
        Some(dir.path().join("scenes/a.ply"))
    );
    let missing = std::panic::catch_unwind(|| common::shared_in(dir.path(), "scenes/b.ply"));
    let message = missing.unwrap_err();
    let message = message.downcast_ref::<String>().map_or("", String::as_str);
    assert!(message.starts_with("../shared/scenes/b.ply is missing"), "{message}");
}

#[test]
fn skips_are_appended_to_the_log_once_each() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("skips.log");
    common::skip_to(Some(&log), "needs the moon");
    common::skip_to(Some(&log), "needs the moon");
    common::skip_to(Some(&log), "needs the sun");
    let text = std::fs::read_to_string(&log).unwrap();
    let test = "skips_are_appended_to_the_log_once_each";
    assert_eq!(
        text,
        format!("glint-io/skips::{test}: needs the moon\nglint-io/skips::{test}: needs the sun\n")
    );
    assert!(!Path::new(&dir.path().join("other.log")).exists());
}
