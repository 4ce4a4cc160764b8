//! Animated scenes on the command line: `glint render --time T` renders one instant,
//! `--frames A-B [--fps F]` renders frame n at time n / F into an image named by the
//! `#` run of `-o`. Sequences resume: a frame whose image exists is skipped, an
//! interrupted frame resumes from its checkpoint (`IMAGE.ckpt`, removed once the image is
//! written).

use crate::render_cmd::{default_output, render_scene, FrameJob, RenderArgs};
pub use glint_io::scene::frame_path;
use glint_io::scene::{check_shutter, check_time, frame_rate, frame_time, time_fingerprint};
use glint_io::scene_file::SceneFile;
use std::path::{Path, PathBuf};

/// `A-B` (or one frame `A`), frame numbers from 0, A <= B.
pub fn parse_frames(s: &str) -> Result<(u32, u32), String> {
    let number = |t: &str| {
        t.trim()
            .parse::<u32>()
            .map_err(|_| format!("expected frames as A-B (such as 0-47) or one frame number, found {s:?}"))
    };
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (number(a)?, number(b)?),
        None => (number(s)?, number(s)?),
    };
    if a > b {
        return Err(format!(
            "the first frame {a} is after the last frame {b}: write A-B with A <= B"
        ));
    }
    Ok((a, b))
}

/// `OPEN,CLOSE` seconds after the frame's time, OPEN <= CLOSE.
pub fn parse_shutter(s: &str) -> Result<(f32, f32), String> {
    let [open, close] = crate::vec_arg::parse_numbers::<2>(s)?;
    check_shutter(open, close)
}

/// The scene at `time`, moving over the shutter when there is one (glint-io's
/// `SceneFile::for_render`, which Python's `glint.render(time=, shutter=)` uses too).
pub fn at_time(sf: &SceneFile, time: f32, shutter: Option<(f32, f32)>) -> Result<SceneFile, String> {
    let time = check_time(time).map_err(|e| format!("--time: {e}"))?;
    sf.for_render(time, shutter).map_err(|e| e.to_string())
}

/// A checkpoint must not resume into another instant, or another shutter, of the same file.
pub fn fingerprint_at(fingerprint: u64, sf: &SceneFile) -> u64 {
    time_fingerprint(fingerprint, sf.animation.as_ref(), sf.scene.motion.as_deref())
}

/// `glint render --frames A-B`.
pub fn run(args: &RenderArgs, loaded: &SceneFile) -> Result<(), String> {
    let Some((first, last)) = args.frames else {
        return Err("--frames: no frames given".into());
    };
    let fps = frame_rate(args.fps, loaded.animation.as_ref()).map_err(|e| format!("--fps: {e}"))?;
    if loaded.animation.is_none() && !args.quiet {
        eprintln!("warning: the scene is not animated: every frame is the same image");
    }
    let pattern = match &args.output {
        Some(o) => o.clone(),
        None => {
            let o = default_output(args);
            let stem = o.file_stem().and_then(|s| s.to_str()).unwrap_or("frame");
            o.with_file_name(format!("{stem}_####.png"))
        }
    };
    if frame_path(&pattern, first).is_none() && first != last {
        return Err(format!(
            "-o {}: a sequence of frames needs a run of # in the file name for the frame number, such as frame_####.exr",
            pattern.display()
        ));
    }
    let count = (last - first + 1) as usize;
    for (i, n) in (first..=last).enumerate() {
        let output = frame_path(&pattern, n).unwrap_or_else(|| pattern.clone());
        let label = format!("frame {n} ({} of {count})", i + 1);
        let checkpoint = checkpoint_path(&output);
        // Images are written atomically, after the render finished: one that exists is whole.
        if output.exists() && !checkpoint.exists() {
            if !args.quiet {
                eprintln!("{label}: {} exists, skipped", output.display());
            }
            continue;
        }
        let sf = at_time(loaded, frame_time(n, fps), args.shutter)?;
        let job = FrameJob {
            label,
            output,
            checkpoint,
        };
        render_scene(args, sf, Some(&job))?;
        if job.checkpoint.exists() {
            std::fs::remove_file(&job.checkpoint).map_err(|e| {
                format!(
                    "{}: cannot remove the finished frame's checkpoint: {e}",
                    job.checkpoint.display()
                )
            })?;
        }
    }
    Ok(())
}

/// `out/frame_0003.exr` -> `out/frame_0003.exr.ckpt`.
fn checkpoint_path(output: &Path) -> PathBuf {
    let mut name = output.file_name().unwrap_or_default().to_os_string();
    name.push(".ckpt");
    output.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_parse_as_ranges() {
        assert_eq!(parse_frames("0-47"), Ok((0, 47)));
        assert_eq!(parse_frames("12"), Ok((12, 12)));
        assert!(parse_frames("5-2").unwrap_err().contains("A <= B"));
        assert!(parse_frames("a-b").unwrap_err().contains("A-B"));
        assert!(parse_frames("-3").is_err());
    }

    #[test]
    fn the_hash_run_becomes_the_padded_frame_number() {
        let p = |s: &str, n| frame_path(Path::new(s), n).map(|p| p.display().to_string());
        assert_eq!(p("out/frame_####.exr", 7).as_deref(), Some("out/frame_0007.exr"));
        assert_eq!(p("f#.png", 123).as_deref(), Some("f123.png"));
        // Only the file name's last run; a number wider than the run is not cut.
        assert_eq!(p("a##b###.png", 12345).as_deref(), Some("a##b12345.png"));
        assert_eq!(p("still.png", 1), None);
        assert_eq!(
            checkpoint_path(Path::new("o/f_01.exr")),
            PathBuf::from("o/f_01.exr.ckpt")
        );
    }
}
