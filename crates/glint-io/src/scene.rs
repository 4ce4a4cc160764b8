//! What every scene loader returns, whatever the file format: a [`SceneFile`] (the scene,
//! its camera and the render settings stored in the file, with the warnings of the load)
//! or a [`SceneError`] naming the file, line, column and field. The limits the loaders
//! check values against, and the defaults they fill in, are here too, so that a setting
//! means the same in every format.

use crate::image_out::ToneMap;
use glint_core::camera::Camera;
use glint_core::render::RenderSettings;
use glint_core::scene::Scene;
use std::fmt;

/// A loaded scene file: everything needed to render it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFile {
    pub scene: Scene,
    /// Built with the file's image width and height.
    pub camera: Camera,
    /// Every camera the file defines, in file order, the first being `camera` as loaded
    /// (a camera glint makes for a file without one is listed as `default`); see
    /// [`SceneFile::select_camera`].
    pub cameras: Vec<crate::cameras::NamedCamera>,
    /// spp, seed, integrator and trace settings from the file; `threads` is 0 (all cores).
    pub render: RenderSettings,
    pub tonemap: ToneMap,
    /// Exposure in stops: the image is multiplied by 2^exposure before tone mapping.
    pub exposure: f32,
    /// Denoise the finished image (glint TOML's `[render] denoise`; false in other formats).
    pub denoise: bool,
    /// What loaded but is probably not what was meant (triangles skipped because they have
    /// zero area, a mesh without triangles, zero normals), each as
    /// `file:line:column: field: message` like an error. Empty for a clean file.
    pub warnings: Vec<String>,
    /// The file's keyframe animation, `None` for a still scene; this `SceneFile` is the
    /// scene at [`Animation::time`], [`SceneFile::at_time`] gives it at any other time.
    pub animation: Option<Animation>,
}

/// What a scene's animation spans, and what is needed to build the scene at any time.
///
/// A scene at time t is built anew (loaded again and evaluated at t, its BVH rebuilt): a
/// frame sequence pays one scene load and BVH build per frame, small beside the render.
/// Motion blur builds on the same point: [`SceneFile::for_render`] with a shutter
/// [open, close] builds the scene at [`SHUTTER_SEGMENTS`] + 1 key times across it, and the
/// core's `motion::combine` makes one scene of them in which each camera ray has its time.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// The first and last key times over every animated thing, in seconds.
    pub start: f32,
    pub end: f32,
    /// The file's frame rate (frames per second), where it gives one.
    pub fps: Option<f32>,
    /// How many things (shapes, lights, cameras, glTF nodes, ...) are animated.
    pub animated: usize,
    /// The time the scene was evaluated at.
    pub time: f32,
    /// The camera's shutter the file gives (glint TOML's `[camera] shutter`), in seconds after
    /// the frame's time; `None`: a frame is an instant.
    pub shutter: Option<(f32, f32)>,
    pub(crate) source: AnimSource,
}

/// Where an animated scene is read again from.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum AnimSource {
    /// glint TOML source held in memory.
    Toml { source: std::sync::Arc<str>, file: String },
    /// A glTF file's bytes, its name and the folder its URIs resolve against.
    Gltf {
        bytes: std::sync::Arc<[u8]>,
        file: String,
        dir: std::path::PathBuf,
    },
    /// pbrt-v4 source (with the canonical path of the main file when it was loaded from
    /// one): its start-time and end-time transforms (`ActiveTransform`) are two keys.
    Pbrt {
        source: std::sync::Arc<str>,
        file: String,
        dir: std::path::PathBuf,
        main: Option<std::path::PathBuf>,
    },
    /// Not known yet (while a loader is still building the file).
    Still,
}

/// The frame rate frames are numbered by when neither the file nor the user gives one.
pub const DEFAULT_FPS: f32 = 24.0;

impl Animation {
    /// The frame rate of the file, else [`DEFAULT_FPS`].
    pub fn fps_or_default(&self) -> f32 {
        self.fps.unwrap_or(DEFAULT_FPS)
    }
}

// The checks and numbering of times and frames, shared by `glint render --time/--frames`
// and Python's `glint.render(time=)` / `glint.frames`, so that both front ends render frame
// n at the very same f32 time. Messages leave out the option's name, which each front end
// spells its own way (`--fps`, `fps`).

/// A time given by a user, in seconds: any finite number (before the first key a scene is
/// as at its first key, after the last as at its last).
pub fn check_time(time: f32) -> Result<f32, String> {
    if time.is_finite() {
        Ok(time)
    } else {
        Err(format!("expected a finite number of seconds, found {time}"))
    }
}

/// The frame rate of a sequence: `given` (a positive finite number), else the file's,
/// else [`DEFAULT_FPS`] (a still scene included: its frames are all the same image).
pub fn frame_rate(given: Option<f32>, animation: Option<&Animation>) -> Result<f32, String> {
    match given {
        Some(f) if f > 0.0 && f.is_finite() => Ok(f),
        Some(f) => Err(format!("expected a positive number of frames per second, found {f}")),
        None => Ok(animation.map_or(DEFAULT_FPS, Animation::fps_or_default)),
    }
}

/// The time of frame `n` at `fps` frames per second, computed in f64 so that frame n is
/// exactly the time n / fps as the shell (or Python, with an f32 fps) writes it.
pub fn frame_time(n: u32, fps: f32) -> f32 {
    (n as f64 / fps as f64) as f32
}

/// `pattern` with its file name's last run of `#` replaced by `n`, zero-padded to the run's
/// length (`frame_####.exr`, 7: `frame_0007.exr`); `None` when the name has no `#`.
pub fn frame_path(pattern: &std::path::Path, n: u32) -> Option<std::path::PathBuf> {
    let name = pattern.file_name()?.to_str()?;
    let end = name.rfind('#')? + 1;
    let start = name[..end].trim_end_matches('#').len();
    let width = end - start;
    let named = format!("{}{n:0width$}{}", &name[..start], &name[end..]);
    Some(pattern.with_file_name(named))
}

/// A checkpoint must not resume into another instant of the same file: an animated
/// scene's time joins the fingerprint (still scenes keep theirs, so old checkpoints resume).
/// Under motion blur the shutter's times join it too.
pub fn time_fingerprint(
    fingerprint: u64,
    animation: Option<&Animation>,
    motion: Option<&glint_core::motion::SceneMotion>,
) -> u64 {
    let f = match animation {
        Some(a) => glint_core::sampling::mix64(fingerprint ^ u64::from(a.time.to_bits())),
        None => fingerprint,
    };
    match motion {
        Some(m) => glint_core::sampling::mix64(f ^ (u64::from(m.open.to_bits()) << 32 | u64::from(m.close.to_bits()))),
        None => f,
    }
}

/// How many segments motion blur splits the shutter into: the scene is built at one key time
/// more than this, and moving things are interpolated between neighbouring keys (transforms
/// decomposed, with slerp; vertices and light parameters linearly).
pub const SHUTTER_SEGMENTS: u32 = 8;

/// A shutter interval given by a user, [open, close] in seconds after the frame's time:
/// finite, open <= close (equal: an instant).
pub fn check_shutter(open: f32, close: f32) -> Result<(f32, f32), String> {
    if !(open.is_finite() && close.is_finite()) {
        return Err(format!("expected finite times in seconds, found [{open}, {close}]"));
    }
    if open > close {
        return Err(format!(
            "the shutter opens at {open} s, after it closes at {close} s: give [open, close] with open <= close"
        ));
    }
    Ok((open, close))
}

impl SceneFile {
    /// The scene to render for a frame at `time`: with a shutter (`shutter`, else the file's),
    /// the scene moving over [time + open, time + close] for motion blur, else the scene at
    /// the instant `time`. A shutter of zero length is that instant exactly, and a scene
    /// in which nothing moves during the shutter is its still scene at the opening time.
    /// Frontends (`glint render --time --shutter`, Python's `glint.render(time=, shutter=)`)
    /// all come here.
    pub fn for_render(&self, time: f32, shutter: Option<(f32, f32)>) -> Result<SceneFile, SceneError> {
        let shutter = shutter.or(self.animation.as_ref().and_then(|a| a.shutter));
        match shutter {
            Some((open, close)) if open < close && self.animation.is_some() => {
                self.over_shutter(time + open, time + close)
            }
            Some((open, _)) => self.at_time(time + open),
            None => self.at_time(time),
        }
    }

    /// The scene moving from `open` to `close` (see [`SceneFile::for_render`]).
    fn over_shutter(&self, open: f32, close: f32) -> Result<SceneFile, SceneError> {
        if let Some(Animation {
            source:
                AnimSource::Pbrt {
                    source,
                    file,
                    dir,
                    main,
                },
            start,
            end,
            ..
        }) = &self.animation
        {
            let end_pass = crate::pbrt::parse_pass(source, file, dir, main.clone(), crate::pbrt::Pass::End)?;
            return self.combined(vec![(*start, self.clone()), (*end, end_pass)], (open, close));
        }
        let n = SHUTTER_SEGMENTS;
        // Key times in f64, so that the last is `close` itself; equal neighbours (a shutter
        // too short for f32 to split) are dropped.
        let mut times: Vec<f32> = (0..=n)
            .map(|k| (open as f64 + (close as f64 - open as f64) * k as f64 / n as f64) as f32)
            .collect();
        times.dedup();
        if times.len() < 2 {
            return self.at_time(open);
        }
        let keys = times
            .iter()
            .map(|&t| self.at_time(t).map(|sf| (t, sf)))
            .collect::<Result<Vec<_>, _>>()?;
        self.combined(keys, (open, close))
    }

    /// One scene moving through `keys` (time, scene), the shutter open over `shutter`.
    fn combined(&self, keys: Vec<(f32, SceneFile)>, shutter: (f32, f32)) -> Result<SceneFile, SceneError> {
        let key_refs: Vec<glint_core::motion::Key> = keys
            .iter()
            .map(|(time, k)| glint_core::motion::Key {
                time: *time,
                scene: &k.scene,
                camera: k.camera,
            })
            .collect();
        let scene = glint_core::motion::combine_over(&key_refs, shutter)
            .map_err(|e| SceneError::whole_file(self.file_label(), format!("motion blur: {e}")))?;
        let mut first = keys.into_iter().next().map_or_else(|| self.clone(), |k| k.1);
        let moves = scene
            .motion
            .as_ref()
            .is_some_and(|m| m.moving_objects > 0 || m.moving_lights() > 0 || m.camera_moves());
        if moves {
            first.scene = scene;
        }
        Ok(first)
    }

    /// The file's name for messages.
    fn file_label(&self) -> String {
        self.animation
            .as_ref()
            .map_or_else(String::new, |a| a.file_name().to_string())
    }

    /// The scene as it is at `time` seconds, with the same cameras list and settings as the
    /// file gives (overrides are the caller's to apply again). A still scene is the same at
    /// every time.
    /// The scene at the time it was evaluated at is itself (not loaded again).
    pub fn at_time(&self, time: f32) -> Result<SceneFile, SceneError> {
        let Some(anim) = self.animation.as_ref().filter(|a| a.time != time) else {
            return Ok(self.clone());
        };
        if !time.is_finite() {
            return Err(SceneError::whole_file(
                anim.file_name(),
                format!("the time {time} is not a finite number of seconds"),
            ));
        }
        match &anim.source {
            AnimSource::Toml { source, file } => crate::scene_file::parse_scene_at(source, file, time),
            AnimSource::Gltf { bytes, file, dir } => {
                let mut sf = crate::gltf_scene::parse_gltf_at(bytes, file, dir, time)?;
                // A camera glint framed the scene with stays where it was framed at load:
                // it must not follow the moving bounds from frame to frame.
                if self.cameras.first().is_some_and(|c| c.name == "default") {
                    sf.cameras = self.cameras.clone();
                    sf.camera = self.camera;
                }
                Ok(sf)
            }
            // pbrt-v4 has two transforms, not tracks: a still frame is the start time's
            // (the shutter blurs between them: `over_shutter`).
            AnimSource::Pbrt { .. } | AnimSource::Still => Ok(self.clone()),
        }
    }
}

impl Animation {
    fn file_name(&self) -> &str {
        match &self.source {
            AnimSource::Toml { file, .. } | AnimSource::Gltf { file, .. } | AnimSource::Pbrt { file, .. } => file,
            AnimSource::Still => "",
        }
    }
}

/// Why a scene file could not be loaded, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub file: String,
    /// 1-based; 0 when the error is not about a place in the file (it could not be read).
    pub line: usize,
    /// 1-based, in characters; 0 with line 0.
    pub column: usize,
    /// The field path, like `shapes[2].radius` or `materials.glass.ior`; empty for syntax
    /// and I/O errors.
    pub field: String,
    pub message: String,
}

impl SceneError {
    /// An error about the whole file (it cannot be read, it is of an unknown type), not
    /// about a place in it.
    pub fn whole_file(file: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError {
            file: file.into(),
            line: 0,
            column: 0,
            field: String::new(),
            message: message.into(),
        }
    }
}

impl fmt::Display for SceneError {
    /// `file:line:column: field: message`; the field part is left out when empty, and the
    /// position when the line is 0.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        if !self.field.is_empty() {
            write!(f, ": {}", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// The largest image side, in pixels.
pub const MAX_IMAGE_SIDE: i64 = 65536;
/// The largest image, in pixels (width x height): 16384 x 16384.
pub const MAX_PIXELS: i64 = 1 << 28;
pub const MAX_SPP: i64 = 1_000_000;
pub const MAX_DEPTH: i64 = 1024;
pub const MAX_LIGHT_SAMPLES: i64 = 4096;
/// Exposure is limited to +-this many stops.
pub const MAX_EXPOSURE: f64 = 64.0;

pub const DEFAULT_WIDTH: u32 = 640;
pub const DEFAULT_HEIGHT: u32 = 360;
pub const DEFAULT_FOV: f32 = 40.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_n_is_at_n_over_fps() {
        assert_eq!(frame_time(0, 24.0), 0.0);
        assert_eq!(frame_time(12, 24.0), 0.5);
        assert_eq!(frame_time(1, 3.0), (1.0f64 / 3.0) as f32);
    }

    #[test]
    fn frame_rates_and_times_are_checked() {
        assert_eq!(frame_rate(None, None), Ok(DEFAULT_FPS));
        assert_eq!(frame_rate(Some(30.0), None), Ok(30.0));
        for bad in [0.0, -24.0, f32::NAN, f32::INFINITY] {
            assert!(frame_rate(Some(bad), None)
                .unwrap_err()
                .contains("positive number of frames per second"));
        }
        assert_eq!(check_time(-1.5), Ok(-1.5));
        assert!(check_time(f32::NAN).unwrap_err().contains("finite number of seconds"));
    }

    #[test]
    fn errors_show_the_place_only_when_there_is_one() {
        let e = SceneError::whole_file("a.toml", "cannot read the scene file");
        assert_eq!(e.to_string(), "a.toml: cannot read the scene file");
        let e = SceneError {
            line: 3,
            column: 7,
            field: "shapes[0].radius".into(),
            ..e
        };
        assert_eq!(
            e.to_string(),
            "a.toml:3:7: shapes[0].radius: cannot read the scene file"
        );
    }
}
