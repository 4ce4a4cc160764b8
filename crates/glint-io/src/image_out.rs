//! Image files out (and back in): PNG for looking at, EXR and PFM for keeping the
//! linear radiance the renderer produced.
//!
//! The renderer hands over a linear RGB framebuffer. Display formats (PNG) need it
//! squeezed into `[0, 1]` by a tone curve and then sRGB-encoded; float formats
//! (EXR, PFM) store the linear values as they are, so that nothing is lost before
//! compositing or comparison against a reference.
//!
//! Every write goes through a temporary file in the target's directory followed by
//! a rename, so an interrupted or failed render never leaves a half-written image
//! where a good one used to be.

use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};

/// How linear radiance is mapped into the displayable `[0, 1]` range for 8-bit
/// output. Float formats never apply a tone curve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ToneMap {
    /// Clip each channel to `[0, 1]`: faithful below 1, harsh highlights above.
    #[default]
    Clamp,
    /// `x / (1 + x)` per channel: never clips, but desaturates and flattens.
    Reinhard,
    /// Krzysztof Narkowicz's 2015 rational fit of the ACES filmic curve. Chosen
    /// because it gives the pleasant filmic shoulder and toe of the full ACES
    /// RRT+ODT at the cost of five multiply-adds, with no lookup tables.
    Aces,
}

impl ToneMap {
    /// The names accepted by [`ToneMap::from_str`].
    pub const NAMES: [&'static str; 3] = ["clamp", "reinhard", "aces"];
}

impl FromStr for ToneMap {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "clamp" => Ok(ToneMap::Clamp),
            "reinhard" => Ok(ToneMap::Reinhard),
            "aces" => Ok(ToneMap::Aces),
            _ => Err(format!(
                "unknown tone map '{s}'; expected one of: {}",
                ToneMap::NAMES.join(", ")
            )),
        }
    }
}

impl fmt::Display for ToneMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ToneMap::Clamp => "clamp",
            ToneMap::Reinhard => "reinhard",
            ToneMap::Aces => "aces",
        })
    }
}

/// The file formats glint reads and writes, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit sRGB, tone-mapped: for viewing.
    Png,
    /// OpenEXR, linear float32 RGB: for compositing and archiving.
    Exr,
    /// Portable float map, linear float32 RGB: trivial to parse from any tool.
    Pfm,
}

const SUPPORTED: &str = "expected .png, .exr or .pfm";

impl ImageFormat {
    /// Picks the format from the path's extension (case-insensitive). The error is
    /// phrased for writing; [`read_image`] rephrases it for reading.
    pub fn from_path(path: &Path) -> Result<ImageFormat, ImageError> {
        let ext = match path.extension() {
            Some(ext) => ext.to_string_lossy().to_ascii_lowercase(),
            None => {
                return Err(ImageError::new(
                    Op::Write,
                    path,
                    format!("no file extension; {SUPPORTED}"),
                ))
            }
        };
        match ext.as_str() {
            "png" => Ok(ImageFormat::Png),
            "exr" => Ok(ImageFormat::Exr),
            "pfm" => Ok(ImageFormat::Pfm),
            _ => Err(ImageError::new(
                Op::Write,
                path,
                format!(
                    "unsupported extension '.{}'; {SUPPORTED}",
                    path.extension().unwrap_or_default().to_string_lossy()
                ),
            )),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Op {
    Read,
    Write,
}

/// Failure to read or write an image: which file, and what went wrong (including
/// the operating system's error text where there is one).
#[derive(Debug)]
pub struct ImageError {
    op: Op,
    path: PathBuf,
    message: String,
}

impl ImageError {
    fn new(op: Op, path: &Path, message: impl Into<String>) -> Self {
        ImageError {
            op,
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// The file the operation was about (the target, never a temporary file).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What went wrong, without the path.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verb = match self.op {
            Op::Read => "read",
            Op::Write => "write",
        };
        write!(f, "cannot {verb} '{}': {}", self.path.display(), self.message)
    }
}

impl std::error::Error for ImageError {}

// ---------------------------------------------------------------------------
// Colour
// ---------------------------------------------------------------------------

/// `2^stops`, exact for integral stops, never NaN or infinite (a non-finite
/// exposure is treated as 0 stops, overflow saturates).
fn exposure_scale(stops: f32) -> f32 {
    if !stops.is_finite() {
        return 1.0;
    }
    let scale = if stops.fract() == 0.0 && stops.abs() <= 126.0 {
        2f32.powi(stops as i32)
    } else {
        stops.exp2()
    };
    scale.min(f32::MAX)
}

/// Non-finite samples become 0; finite ones are kept, including negatives.
fn finite_or_zero(x: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// Value stored in float formats: exposure applied, never NaN or infinite
/// (overflow from a large exposure saturates at the largest finite float).
fn float_sample(x: f32, scale: f32) -> f32 {
    (finite_or_zero(x) * scale).clamp(-f32::MAX, f32::MAX)
}

fn tone_channel(x: f32, tone: ToneMap) -> f32 {
    // f64 so the ACES quadratic cannot overflow for huge (but finite) radiance.
    let x = f64::from(x.max(0.0));
    let y = match tone {
        ToneMap::Clamp => x,
        ToneMap::Reinhard => x / (1.0 + x),
        ToneMap::Aces => {
            const A: f64 = 2.51;
            const B: f64 = 0.03;
            const C: f64 = 2.43;
            const D: f64 = 0.59;
            const E: f64 = 0.14;
            (x * (A * x + B)) / (x * (C * x + D) + E)
        }
    };
    let y = y.clamp(0.0, 1.0) as f32;
    if y.is_nan() {
        0.0
    } else {
        y
    }
}

/// Maps linear radiance to display-linear `[0, 1]`: scales by `2^exposure_stops`,
/// then applies `tone` per channel. Non-finite input channels become 0, so one
/// bad sample shows as a black pixel rather than poisoning the encoder.
pub fn tonemap(rgb: [f32; 3], tone: ToneMap, exposure_stops: f32) -> [f32; 3] {
    let scale = exposure_scale(exposure_stops);
    rgb.map(|c| tone_channel(float_sample(c, scale), tone))
}

/// The exact piecewise sRGB transfer function (IEC 61966-2-1), not the `x^(1/2.2)`
/// approximation, which visibly lifts the darkest shades. Input is clamped to
/// `[0, 1]`; NaN maps to 0.
pub fn linear_to_srgb(x: f32) -> f32 {
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Inverse of [`linear_to_srgb`]. Input is clamped to `[0, 1]`; NaN maps to 0.
pub fn srgb_to_linear(x: f32) -> f32 {
    if x.is_nan() || x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Tone-maps and sRGB-encodes a linear framebuffer into RGB8 bytes, row-major,
/// top row first, rounding to nearest. Encodes at most `width * height` pixels of
/// `rgb` (3 bytes each); [`write_image`] checks the length strictly.
pub fn encode_srgb8(width: u32, height: u32, rgb: &[[f32; 3]], tone: ToneMap, exposure_stops: f32) -> Vec<u8> {
    let pixels = (width as usize).saturating_mul(height as usize).min(rgb.len());
    let mut out = Vec::with_capacity(pixels.saturating_mul(3));
    for &px in &rgb[..pixels] {
        for c in tonemap(px, tone, exposure_stops) {
            out.push((linear_to_srgb(c) * 255.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

// ---------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------

/// Writes a linear RGB framebuffer (row-major, top row first) in the format named
/// by `path`'s extension. PNG is tone-mapped and sRGB-encoded; EXR and PFM get the
/// linear values scaled by `2^exposure_stops` but no tone curve. Non-finite values
/// are written as 0 in every format.
///
/// Everything is validated and encoded in memory first, then written to a
/// temporary file beside the target and renamed over it: a rename within one
/// directory is atomic, so readers (and a previous good render) never see a
/// truncated file. On error the temporary file is removed and any existing
/// target is left untouched.
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    tone: ToneMap,
    exposure_stops: f32,
) -> Result<(), ImageError> {
    let format = ImageFormat::from_path(path)?;
    let err = |msg: String| ImageError::new(Op::Write, path, msg);
    if width == 0 || height == 0 {
        return Err(err(format!("image dimensions must be non-zero, got {width}x{height}")));
    }
    let expected = (width as usize)
        .checked_mul(height as usize)
        .ok_or_else(|| err(format!("image dimensions {width}x{height} are too large")))?;
    if rgb.len() != expected {
        return Err(err(format!(
            "pixel buffer holds {} pixels but {width}x{height} needs {expected}",
            rgb.len()
        )));
    }
    let bytes = match format {
        ImageFormat::Png => encode_png(width, height, rgb, tone, exposure_stops).map_err(err)?,
        ImageFormat::Exr => encode_exr(width, height, rgb, exposure_stops).map_err(err)?,
        ImageFormat::Pfm => encode_pfm(width, height, rgb, exposure_stops).map_err(err)?,
    };
    write_atomically(path, &bytes)
}

fn encode_png(
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    tone: ToneMap,
    exposure_stops: f32,
) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    let pixels = encode_srgb8(width, height, rgb, tone, exposure_stops);
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&pixels, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(out)
}

fn encode_exr(width: u32, height: u32, rgb: &[[f32; 3]], exposure_stops: f32) -> Result<Vec<u8>, String> {
    use exr::prelude::{Encoding, Image, LineOrder, SpecificChannels, Vec2, WritableImage};
    let (w, h) = (width as usize, height as usize);
    let scale = exposure_scale(exposure_stops);
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let [r, g, b] = rgb
            .get(y * w + x)
            .copied()
            .unwrap_or([0.0; 3])
            .map(|c| float_sample(c, scale));
        (r, g, b)
    });
    let mut out = Cursor::new(Vec::new());
    // Blocks in increasing order: blocks compressed in parallel are otherwise written in the
    // order they finish, so the same pixels could make different files from run to run.
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    Image::from_encoded_channels((w, h), encoding, channels)
        .write()
        .to_buffered(&mut out)
        .map_err(|e| format!("EXR encoding failed: {e}"))?;
    Ok(out.into_inner())
}

/// PFM stores rows bottom-to-top; a negative scale marks little-endian samples.
fn encode_pfm(width: u32, height: u32, rgb: &[[f32; 3]], exposure_stops: f32) -> Result<Vec<u8>, String> {
    let header = format!("PF\n{width} {height}\n-1.0\n");
    let w = width as usize;
    let data_len = rgb
        .len()
        .checked_mul(12)
        .and_then(|n| n.checked_add(header.len()))
        .ok_or_else(|| "image is too large for memory".to_string())?;
    let scale = exposure_scale(exposure_stops);
    let mut out = Vec::with_capacity(data_len);
    out.extend_from_slice(header.as_bytes());
    for row in rgb.chunks(w).rev() {
        for px in row {
            for &c in px {
                out.extend_from_slice(&float_sample(c, scale).to_le_bytes());
            }
        }
    }
    Ok(out)
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `.{name}.tmp-{pid}-{n}` beside `path`, syncs it, and renames
/// it over `path`. The temporary lives in the same directory because rename is
/// only atomic within one file system. `create_new` means we never clobber
/// someone else's file that happens to have the temporary name.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    let err = |msg: String| ImageError::new(Op::Write, path, msg);
    let name = path
        .file_name()
        .ok_or_else(|| err("path has no file name".to_string()))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let counter = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp_name = format!(".{}.tmp-{}-{}", name.to_string_lossy(), std::process::id(), counter);
    let tmp = dir.join(tmp_name);

    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| err(format!("cannot create temporary file: {e}")))?;

    let result = file
        .write_all(bytes)
        .and_then(|()| file.flush())
        .and_then(|()| file.sync_all())
        .map_err(|e| err(format!("write failed: {e}")));
    drop(file);
    let result = result.and_then(|()| fs::rename(&tmp, path).map_err(|e| err(format!("rename failed: {e}"))));
    if result.is_err() {
        // Best effort: the original error is what the caller needs to see.
        let _ = fs::remove_file(&tmp);
        return result;
    }
    // Persist the rename itself; failure here does not un-write the image.
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------

/// Reads an image back as `(width, height, linear RGB)`, row-major, top row first.
/// PNG is decoded from sRGB to linear (no inverse tone curve); EXR and PFM return
/// the stored floats unchanged. Useful for tests, reference comparisons and
/// environment maps.
pub fn read_image(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>), ImageError> {
    let format = ImageFormat::from_path(path).map_err(|mut e| {
        e.op = Op::Read;
        e
    })?;
    let err = |msg: String| ImageError::new(Op::Read, path, msg);
    let bytes = fs::read(path).map_err(|e| err(e.to_string()))?;
    match format {
        ImageFormat::Png => decode_png(&bytes),
        ImageFormat::Exr => decode_exr(bytes),
        ImageFormat::Pfm => decode_pfm(&bytes),
    }
    .map_err(err)
}

fn decode_png(bytes: &[u8]) -> Result<(u32, u32, Vec<[f32; 3]>), String> {
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| format!("PNG decoding failed: {e}"))?
        .into_rgb32f();
    let (w, h) = img.dimensions();
    let pixels = img.pixels().map(|p| p.0.map(srgb_to_linear)).collect::<Vec<_>>();
    Ok((w, h, pixels))
}

fn decode_exr(bytes: Vec<u8>) -> Result<(u32, u32, Vec<[f32; 3]>), String> {
    use exr::prelude::{read, ReadChannels, ReadLayers, RgbChannels, Vec2};
    struct Pixels {
        width: usize,
        data: Vec<[f32; 3]>,
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size: Vec2<usize>, _: &RgbChannels| Pixels {
                width: size.width(),
                data: vec![[0.0; 3]; size.area()],
            },
            |px: &mut Pixels, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                let i = pos.y() * px.width + pos.x();
                if let Some(slot) = px.data.get_mut(i) {
                    *slot = [r, g, b];
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| format!("EXR decoding failed: {e}"))?;
    let size = image.layer_data.size;
    let (w, h) = (
        u32::try_from(size.width()).map_err(|_| "EXR width too large".to_string())?,
        u32::try_from(size.height()).map_err(|_| "EXR height too large".to_string())?,
    );
    Ok((w, h, image.layer_data.channel_data.pixels.data))
}

/// Parses `PF` (RGB) or `Pf` (greyscale, expanded to RGB). The scale's sign gives
/// the byte order (negative: little-endian); its magnitude is ignored, as most
/// writers do. Rows are stored bottom-to-top and returned top-to-bottom.
fn decode_pfm(bytes: &[u8]) -> Result<(u32, u32, Vec<[f32; 3]>), String> {
    let bad = |what: &str| format!("malformed PFM header: {what}");
    let mut pos = 0usize;
    let mut token = || -> Option<&[u8]> {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        (pos > start).then(|| &bytes[start..pos])
    };
    let channels = match token() {
        Some(b"PF") => 3usize,
        Some(b"Pf") => 1usize,
        _ => return Err(bad("expected 'PF' or 'Pf'")),
    };
    let mut number = |what: &str| -> Result<String, String> {
        token()
            .and_then(|t| std::str::from_utf8(t).ok())
            .map(str::to_owned)
            .ok_or_else(|| bad(&format!("missing {what}")))
    };
    let width: u32 = number("width")?.parse().map_err(|_| bad("invalid width"))?;
    let height: u32 = number("height")?.parse().map_err(|_| bad("invalid height"))?;
    let scale: f32 = number("scale")?.parse().map_err(|_| bad("invalid scale"))?;
    if width == 0 || height == 0 {
        return Err(bad(&format!("zero dimension {width}x{height}")));
    }
    if scale == 0.0 || !scale.is_finite() {
        return Err(bad("scale must be finite and non-zero"));
    }
    // Exactly one whitespace byte separates the header from the samples.
    if pos >= bytes.len() || !bytes[pos].is_ascii_whitespace() {
        return Err(bad("no sample data after header"));
    }
    let data = &bytes[pos + 1..];
    let little_endian = scale < 0.0;

    let (w, h) = (width as usize, height as usize);
    let needed = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(channels * 4))
        .ok_or_else(|| bad("dimensions too large"))?;
    if data.len() < needed {
        return Err(format!(
            "PFM data truncated: {width}x{height} needs {needed} bytes, found {}",
            data.len()
        ));
    }
    let sample = |chunk: &[u8]| -> f32 {
        let mut b = [0u8; 4];
        b.copy_from_slice(chunk);
        if little_endian {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let row_bytes = w * channels * 4;
    let mut pixels = Vec::with_capacity(w * h);
    for row in data[..needed].chunks_exact(row_bytes).rev() {
        for px in row.chunks_exact(channels * 4) {
            let mut s = px.chunks_exact(4).map(sample);
            let first = s.next().unwrap_or(0.0);
            pixels.push(if channels == 3 {
                [first, s.next().unwrap_or(0.0), s.next().unwrap_or(0.0)]
            } else {
                [first; 3]
            });
        }
    }
    Ok((width, height, pixels))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn approx(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    /// A 3x2 image whose every sample is distinct, so transposition or row
    /// flips show up; includes negatives and values above 1.
    fn test_image() -> (u32, u32, Vec<[f32; 3]>) {
        let (w, h) = (3u32, 2u32);
        let px = (0..w * h)
            .map(|i| {
                let i = i as f32;
                [i * 0.37 - 0.5, i * 1.25 + 0.001, 1.0 / (i + 1.0) + 3.5]
            })
            .collect();
        (w, h, px)
    }

    fn dir_entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    // --- sRGB -------------------------------------------------------------

    #[test]
    fn srgb_endpoints_and_midpoint() {
        assert_eq!(linear_to_srgb(0.0), 0.0);
        assert_eq!(linear_to_srgb(1.0), 1.0);
        assert!(approx(linear_to_srgb(0.5), 0.7354, 1e-4), "{}", linear_to_srgb(0.5));
        let bytes = encode_srgb8(1, 1, &[[0.5; 3]], ToneMap::Clamp, 0.0);
        assert_eq!(bytes, vec![188, 188, 188]);
        assert_eq!(
            encode_srgb8(1, 1, &[[1.0, 0.0, 2.0]], ToneMap::Clamp, 0.0),
            vec![255, 0, 255]
        );
    }

    #[test]
    fn srgb_is_continuous_at_the_linear_segment_boundary() {
        let t = 0.003_130_8f32;
        let below = linear_to_srgb(t - 1e-7);
        let at = linear_to_srgb(t);
        let above = linear_to_srgb(t + 1e-7);
        assert!(approx(at, 12.92 * t, 1e-6));
        assert!(approx(below, above, 1e-5), "{below} vs {above}");
        assert!(below <= at && at <= above);
        // And the inverse's boundary.
        assert!(approx(
            srgb_to_linear(0.040_45 - 1e-6),
            srgb_to_linear(0.040_45 + 1e-6),
            1e-6
        ));
    }

    #[test]
    fn srgb_round_trips_over_a_sweep() {
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            let back = srgb_to_linear(linear_to_srgb(x));
            assert!(approx(back, x, 1e-5), "x = {x}, back = {back}");
        }
        assert_eq!(linear_to_srgb(f32::NAN), 0.0);
        assert_eq!(srgb_to_linear(f32::NAN), 0.0);
    }

    // --- tone mapping -------------------------------------------------------

    #[test]
    fn clamp_clips_at_one() {
        assert_eq!(tonemap([0.25, 1.0, 7.0], ToneMap::Clamp, 0.0), [0.25, 1.0, 1.0]);
        assert_eq!(tonemap([-3.0, 0.0, 0.0], ToneMap::Clamp, 0.0), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn reinhard_is_x_over_one_plus_x() {
        let [a, b, c] = tonemap([1.0, 3.0, 0.0], ToneMap::Reinhard, 0.0);
        assert!(approx(a, 0.5, 1e-6));
        assert!(approx(b, 0.75, 1e-6));
        assert_eq!(c, 0.0);
        assert!(tonemap([1e30; 3], ToneMap::Reinhard, 0.0)[0] <= 1.0);
    }

    #[test]
    fn aces_is_monotone_and_bounded() {
        assert!(tonemap([0.0; 3], ToneMap::Aces, 0.0)[0].abs() < 1e-6);
        let mut prev = -1.0f32;
        for i in 0..=2000 {
            let x = i as f32 * 0.01;
            let y = tonemap([x; 3], ToneMap::Aces, 0.0)[0];
            assert!(y >= prev, "not monotone at {x}: {y} < {prev}");
            assert!((0.0..=1.0).contains(&y));
            prev = y;
        }
        for big in [1e3f32, 1e10, f32::MAX] {
            let y = tonemap([big; 3], ToneMap::Aces, 0.0)[0];
            assert!(y <= 1.0 && y > 0.99, "aces({big}) = {y}");
        }
        // Mid-grey lands in the middle, not clipped or crushed.
        let mid = tonemap([0.18; 3], ToneMap::Aces, 0.0)[0];
        assert!(mid > 0.2 && mid < 0.35, "{mid}");
    }

    #[test]
    fn exposure_plus_one_doubles_the_input() {
        for tone in [ToneMap::Clamp, ToneMap::Reinhard, ToneMap::Aces] {
            let doubled = tonemap([0.2, 0.3, 0.45], tone, 1.0);
            let direct = tonemap([0.4, 0.6, 0.9], tone, 0.0);
            assert_eq!(doubled, direct, "{tone}");
        }
        assert_eq!(tonemap([0.8; 3], ToneMap::Clamp, -2.0), [0.2; 3]);
    }

    #[test]
    fn non_finite_becomes_zero() {
        for tone in [ToneMap::Clamp, ToneMap::Reinhard, ToneMap::Aces] {
            let out = tonemap([f32::NAN, f32::INFINITY, f32::NEG_INFINITY], tone, 0.0);
            assert_eq!(out, [0.0; 3], "{tone}");
        }
        // A non-finite exposure does not turn good pixels into NaN.
        let out = tonemap([0.5; 3], ToneMap::Clamp, f32::NAN);
        assert_eq!(out, [0.5; 3]);
    }

    #[test]
    fn tone_map_names_parse() {
        assert_eq!("clamp".parse::<ToneMap>(), Ok(ToneMap::Clamp));
        assert_eq!("Reinhard".parse::<ToneMap>(), Ok(ToneMap::Reinhard));
        assert_eq!("ACES".parse::<ToneMap>(), Ok(ToneMap::Aces));
        let err = "filmic".parse::<ToneMap>().unwrap_err();
        assert!(
            err.contains("filmic") && err.contains("clamp") && err.contains("aces"),
            "{err}"
        );
        assert_eq!(ToneMap::default(), ToneMap::Clamp);
    }

    // --- formats --------------------------------------------------------------

    #[test]
    fn format_from_extension() {
        assert_eq!(ImageFormat::from_path(Path::new("a/b.png")).unwrap(), ImageFormat::Png);
        assert_eq!(ImageFormat::from_path(Path::new("B.EXR")).unwrap(), ImageFormat::Exr);
        assert_eq!(ImageFormat::from_path(Path::new("c.Pfm")).unwrap(), ImageFormat::Pfm);
        let e = ImageFormat::from_path(Path::new("out.jpg")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cannot write 'out.jpg': unsupported extension '.jpg'; expected .png, .exr or .pfm"
        );
        let e = ImageFormat::from_path(Path::new("noext")).unwrap_err();
        assert!(e.to_string().contains(".png"), "{e}");
    }

    #[test]
    fn unsupported_extension_is_rejected_without_touching_disk() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("render.tiff");
        let e = write_image(&target, 1, 1, &[[1.0; 3]], ToneMap::Clamp, 0.0).unwrap_err();
        assert!(e.to_string().contains(".tiff"), "{e}");
        assert_eq!(e.path(), target.as_path());
        assert!(dir_entries(dir.path()).is_empty());
        let e = read_image(&target).unwrap_err();
        assert!(e.to_string().starts_with("cannot read"), "{e}");
    }

    #[test]
    fn pfm_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.pfm");
        let (w, h, px) = test_image();
        write_image(&path, w, h, &px, ToneMap::Aces, 0.0).unwrap();
        let bytes = fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"PF\n3 2\n-1.0\n"));
        assert_eq!(bytes.len(), b"PF\n3 2\n-1.0\n".len() + 6 * 12);
        // Bottom row first on disk: the first stored sample is pixel (0, 1).
        let off = b"PF\n3 2\n-1.0\n".len();
        let first = f32::from_le_bytes(bytes[off..off + 4].try_into().unwrap());
        assert_eq!(first, px[3][0]);
        assert_eq!(read_image(&path).unwrap(), (w, h, px));
        assert_eq!(dir_entries(dir.path()), vec!["out.pfm".to_string()]);
    }

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.exr");
        let (w, h, px) = test_image();
        write_image(&path, w, h, &px, ToneMap::Reinhard, 0.0).unwrap();
        assert_eq!(read_image(&path).unwrap(), (w, h, px));
        assert_eq!(dir_entries(dir.path()), vec!["out.exr".to_string()]);
    }

    #[test]
    fn float_formats_apply_exposure_but_not_tone_and_zero_non_finite() {
        let dir = tempfile::tempdir().unwrap();
        let px = vec![[1.5, f32::NAN, -2.0], [f32::INFINITY, 0.25, f32::NEG_INFINITY]];
        let want = vec![[3.0, 0.0, -4.0], [0.0, 0.5, 0.0]];
        for name in ["e.exr", "p.pfm"] {
            let path = dir.path().join(name);
            write_image(&path, 2, 1, &px, ToneMap::Aces, 1.0).unwrap();
            assert_eq!(read_image(&path).unwrap(), (2, 1, want.clone()), "{name}");
        }
    }

    #[test]
    fn png_round_trip_within_quantisation() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.png");
        let (w, h) = (3u32, 2u32);
        let px: Vec<[f32; 3]> = (0..6)
            .map(|i| {
                let t = i as f32 / 5.0;
                [t, 1.0 - t, (t * 0.5 + 0.1).min(1.0)]
            })
            .collect();
        write_image(&path, w, h, &px, ToneMap::Clamp, 0.0).unwrap();
        let (rw, rh, back) = read_image(&path).unwrap();
        assert_eq!((rw, rh), (w, h));
        for (a, b) in px.iter().zip(&back) {
            for c in 0..3 {
                // Half an 8-bit step in sRGB space, measured back in linear.
                let s = linear_to_srgb(a[c]);
                let tol = srgb_to_linear((s + 0.5 / 255.0).min(1.0)) - a[c];
                let tol = tol.max(a[c] - srgb_to_linear((s - 0.5 / 255.0).max(0.0)));
                assert!((a[c] - b[c]).abs() <= tol + 1e-6, "{a:?} vs {b:?}");
            }
        }
        // NaN is black in PNG too.
        write_image(&path, 1, 1, &[[f32::NAN, 1.0, 0.5]], ToneMap::Clamp, 0.0).unwrap();
        let (_, _, back) = read_image(&path).unwrap();
        assert_eq!(back[0][0], 0.0);
        assert_eq!(back[0][1], 1.0);
    }

    #[test]
    fn big_endian_pfm_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("be.pfm");
        // 2x2, rows bottom-to-top on disk: bottom row is pixels 2, 3.
        let top = [[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0]];
        let bottom = [[-7.5f32, 8.25, 9.0], [1e-3, 1e6, 0.0]];
        let mut bytes = b"PF\n2 2\n1.0\n".to_vec();
        for px in bottom.iter().chain(&top) {
            for c in px {
                bytes.extend_from_slice(&c.to_be_bytes());
            }
        }
        fs::write(&path, &bytes).unwrap();
        let (w, h, px) = read_image(&path).unwrap();
        assert_eq!((w, h), (2, 2));
        assert_eq!(px, vec![top[0], top[1], bottom[0], bottom[1]]);
    }

    #[test]
    fn truncated_pfm_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("short.pfm");
        fs::write(&path, b"PF\n4 4\n-1.0\n\0\0\0\0").unwrap();
        let e = read_image(&path).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
        fs::write(&path, b"P6\n1 1\n255\n").unwrap();
        assert!(read_image(&path).is_err());
    }

    // --- atomic writes ----------------------------------------------------------

    #[test]
    fn failed_write_leaves_existing_file_untouched() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["good.png", "good.exr", "good.pfm"] {
            let path = dir.path().join(name);
            write_image(&path, 2, 1, &[[0.1; 3], [0.9; 3]], ToneMap::Clamp, 0.0).unwrap();
            let before = fs::read(&path).unwrap();

            // Wrong buffer length.
            let e = write_image(&path, 2, 2, &[[0.5; 3]; 3], ToneMap::Clamp, 0.0).unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
            // Zero dimensions.
            assert!(write_image(&path, 0, 1, &[], ToneMap::Clamp, 0.0).is_err());

            assert_eq!(fs::read(&path).unwrap(), before, "{name}");
        }
        let mut want: Vec<String> = ["good.exr", "good.pfm", "good.png"].map(String::from).to_vec();
        want.sort();
        assert_eq!(dir_entries(dir.path()), want);
    }

    #[test]
    fn missing_directory_is_an_error_naming_the_target() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("no-such-dir").join("out.pfm");
        let e = write_image(&target, 1, 1, &[[1.0; 3]], ToneMap::Clamp, 0.0).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&target.display().to_string()), "{msg}");
        assert!(msg.to_lowercase().contains("no such file"), "{msg}");
        assert!(dir_entries(dir.path()).is_empty());
    }

    #[test]
    fn failed_rename_removes_the_temporary_file() {
        // The target is an existing non-empty directory: the temp file is written
        // fine but cannot be renamed over it.
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("occupied.pfm");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("keep"), b"x").unwrap();
        let e = write_image(&target, 1, 1, &[[1.0; 3]], ToneMap::Clamp, 0.0).unwrap_err();
        assert!(e.to_string().contains("occupied.pfm"), "{e}");
        assert_eq!(dir_entries(dir.path()), vec!["occupied.pfm".to_string()]);
        assert_eq!(fs::read(target.join("keep")).unwrap(), b"x");
    }

    #[test]
    fn overwrite_replaces_content_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame.pfm");
        write_image(&path, 1, 1, &[[1.0; 3]], ToneMap::Clamp, 0.0).unwrap();
        write_image(&path, 1, 1, &[[2.0; 3]], ToneMap::Clamp, 0.0).unwrap();
        assert_eq!(read_image(&path).unwrap().2, vec![[2.0; 3]]);
        assert_eq!(dir_entries(dir.path()), vec!["frame.pfm".to_string()]);
    }

    #[test]
    fn encode_srgb8_never_panics_on_short_buffers() {
        assert_eq!(encode_srgb8(2, 2, &[[1.0; 3]], ToneMap::Clamp, 0.0).len(), 3);
        assert_eq!(encode_srgb8(1, 1, &[[1.0; 3]; 4], ToneMap::Clamp, 0.0).len(), 3);
        assert!(encode_srgb8(0, 5, &[[1.0; 3]], ToneMap::Clamp, 0.0).is_empty());
    }
}
