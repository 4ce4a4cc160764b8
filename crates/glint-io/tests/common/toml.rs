//! Small glint TOML scenes parsed from strings named `test.toml`, and where their errors are.

use glint_io::scene_file::{parse_scene, SceneError, SceneFile};

#[track_caller]
pub fn parse(src: &str) -> SceneFile {
    parse_scene(src, "test.toml").unwrap_or_else(|e| panic!("should parse: {e}\n{src}"))
}

#[track_caller]
pub fn err(src: &str) -> SceneError {
    match parse_scene(src, "test.toml") {
        Ok(_) => panic!("should fail:\n{src}"),
        Err(e) => e,
    }
}

/// Asserts the error's line, column, field and a piece of its message.
#[track_caller]
pub fn assert_err_at(src: &str, (line, column): (usize, usize), field: &str, message: &str) {
    let e = err(src);
    assert_eq!(
        (e.line, e.column, e.field.as_str()),
        (line, column, field),
        "wrong place for: {e}"
    );
    assert!(
        e.message.contains(message),
        "message {:?} should contain {:?}",
        e.message,
        message
    );
    assert_eq!(e.file, "test.toml");
}
