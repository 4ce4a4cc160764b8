//! Image files in, for lighting and shading: environment maps ([`load_env_map`]) and
//! textures ([`load_texture`], [`load_texture_from_memory`] for images embedded in `.glb`).
//!
//! Formats:
//! - `.hdr` (Radiance RGBE), decoded by the `image` crate: linear radiance;
//! - `.exr` and `.pfm`, through [`crate::image_out::read_image`]: linear, RGB (alpha 1);
//! - `.png` and `.jpg`/`.jpeg`: 8 or 16 bits per channel, grey, grey+alpha, RGB or RGBA.
//!   With `srgb = true` the colour channels are decoded from sRGB to linear (exact piecewise
//!   curve); alpha is always linear. Environment maps in these formats are taken as sRGB.
//!
//! Every failure is an [`ImageError`] naming the file (or, for memory, the caller's name for
//! it) and what was expected. Decoding never panics: corrupt data gives an error (decoder
//! panics, should a decoder have such a bug, are caught and reported as corrupt data).

use crate::image_out::{read_image, srgb_to_linear};
use glam::Vec3;
use glint_core::envmap::EnvMap;
use glint_core::image_texture::{ImageTexture, Wrap};
use std::collections::HashMap;
use std::fmt;
use std::fs;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Failure to load an image for lighting or shading: which file, and what went wrong.
///
/// The same shape as [`crate::image_out::ImageError`] (`path()`, `message()`, displayed as
/// `cannot read 'PATH': MESSAGE`); errors from [`read_image`] convert into it with `From`.
#[derive(Debug)]
pub struct ImageError {
    path: PathBuf,
    message: String,
}

impl ImageError {
    fn new(path: &Path, message: impl Into<String>) -> Self {
        ImageError {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// The file the error is about (for memory images, the name the caller gave).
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
        write!(f, "cannot read '{}': {}", self.path.display(), self.message)
    }
}

impl std::error::Error for ImageError {}

impl From<crate::image_out::ImageError> for ImageError {
    fn from(e: crate::image_out::ImageError) -> Self {
        ImageError::new(e.path(), e.message())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Png,
    Jpeg,
    Hdr,
    Exr,
    Pfm,
}

const SUPPORTED: &str = "expected .hdr, .exr, .pfm, .png, .jpg or .jpeg";

fn kind_from_path(path: &Path) -> Result<Kind, ImageError> {
    let Some(ext) = path.extension() else {
        return Err(ImageError::new(path, format!("no file extension; {SUPPORTED}")));
    };
    match ext.to_string_lossy().to_ascii_lowercase().as_str() {
        "png" => Ok(Kind::Png),
        "jpg" | "jpeg" => Ok(Kind::Jpeg),
        "hdr" => Ok(Kind::Hdr),
        "exr" => Ok(Kind::Exr),
        "pfm" => Ok(Kind::Pfm),
        _ => Err(ImageError::new(
            path,
            format!("unsupported extension '.{}'; {SUPPORTED}", ext.to_string_lossy()),
        )),
    }
}

/// Recognizes a format from its first bytes.
fn kind_from_magic(bytes: &[u8]) -> Option<Kind> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(Kind::Png)
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(Kind::Jpeg)
    } else if bytes.starts_with(b"#?") {
        Some(Kind::Hdr)
    } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(Kind::Exr)
    } else if bytes.starts_with(b"PF") || bytes.starts_with(b"Pf") {
        Some(Kind::Pfm)
    } else {
        None
    }
}

fn format_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Png => "PNG",
        Kind::Jpeg => "JPEG",
        Kind::Hdr => "Radiance HDR",
        Kind::Exr => "OpenEXR",
        Kind::Pfm => "PFM",
    }
}

/// Runs a decoder, turning a panic inside it into an error.
fn guarded<T>(kind: Kind, f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err(format!("{} decoder failed on corrupt data", format_name(kind))))
}

/// A decoded image: linear RGBA, row 0 at the top.
struct Decoded {
    width: u32,
    height: u32,
    rgba: Vec<[f32; 4]>,
}

/// Decodes PNG, JPEG or HDR bytes. `srgb` applies to PNG and JPEG only.
fn decode_with_image_crate(bytes: &[u8], kind: Kind, srgb: bool) -> Result<Decoded, String> {
    let format = match kind {
        Kind::Png => image::ImageFormat::Png,
        Kind::Jpeg => image::ImageFormat::Jpeg,
        Kind::Hdr => image::ImageFormat::Hdr,
        Kind::Exr | Kind::Pfm => unreachable!("float formats go through read_image"),
    };
    let name = format_name(kind);
    let img = guarded(kind, || {
        image::load_from_memory_with_format(bytes, format).map_err(|e| format!("{name} decoding failed: {e}"))
    })?;
    let (width, height) = (img.width(), img.height());
    if width == 0 || height == 0 {
        return Err(format!("{name} image is empty ({width}x{height})"));
    }
    let rgba = if kind == Kind::Hdr {
        img.into_rgba32f().pixels().map(|p| p.0).collect()
    } else if srgb && image_is_8bit(&img) {
        let lut: Vec<f32> = (0..=255u8).map(|v| srgb_to_linear(f32::from(v) / 255.0)).collect();
        img.into_rgba8()
            .pixels()
            .map(|p| {
                let [r, g, b, a] = p.0;
                [lut[r as usize], lut[g as usize], lut[b as usize], f32::from(a) / 255.0]
            })
            .collect()
    } else {
        img.into_rgba32f()
            .pixels()
            .map(|p| {
                let [r, g, b, a] = p.0;
                if srgb {
                    [srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b), a]
                } else {
                    [r, g, b, a]
                }
            })
            .collect()
    };
    Ok(Decoded { width, height, rgba })
}

fn image_is_8bit(img: &image::DynamicImage) -> bool {
    let c = img.color();
    c.bytes_per_pixel() == c.channel_count()
}

/// Reads and decodes a file of any supported kind.
fn decode_file(path: &Path, srgb: bool) -> Result<Decoded, ImageError> {
    let kind = kind_from_path(path)?;
    let err = |msg: String| ImageError::new(path, msg);
    match kind {
        Kind::Exr | Kind::Pfm => {
            // read_image's own wording is kept (it gives the OS error for a missing file).
            let (width, height, rgb) =
                guarded(kind, || read_image(path).map_err(|e| e.message().to_string())).map_err(err)?;
            if width == 0 || height == 0 {
                return Err(err(format!("{} image is empty ({width}x{height})", format_name(kind))));
            }
            let rgba = rgb.into_iter().map(|[r, g, b]| [r, g, b, 1.0]).collect();
            Ok(Decoded { width, height, rgba })
        }
        _ => {
            let bytes = fs::read(path).map_err(|e| err(e.to_string()))?;
            decode_with_image_crate(&bytes, kind, srgb).map_err(err)
        }
    }
}

fn into_texture(d: Decoded, wrap: Wrap, what: &Path) -> Result<ImageTexture, ImageError> {
    ImageTexture::new(d.width, d.height, d.rgba, wrap).map_err(|m| ImageError::new(what, m))
}

/// Loads an equirectangular environment map (row 0 = zenith; see
/// [`glint_core::envmap`] for the direction convention). `.hdr`, `.exr` and `.pfm` are
/// linear; `.png` and `.jpg` are decoded from sRGB. `scale` multiplies the radiance.
pub fn load_env_map(path: &Path, scale: f32) -> Result<EnvMap, ImageError> {
    let d = decode_file(path, true)?;
    let texels = d.rgba.iter().map(|&[r, g, b, _]| Vec3::new(r, g, b)).collect();
    EnvMap::new(d.width, d.height, texels, scale).map_err(|m| ImageError::new(path, m))
}

/// Loads a texture. PNG and JPEG colour channels are decoded from sRGB when `srgb` is true
/// (alpha stays linear); HDR, EXR and PFM are linear whatever `srgb` says.
pub fn load_texture(path: &Path, srgb: bool, wrap: Wrap) -> Result<ImageTexture, ImageError> {
    let d = decode_file(path, srgb)?;
    into_texture(d, wrap, path)
}

/// Decodes a texture held in memory (an image embedded in a `.glb`), recognizing PNG, JPEG
/// and Radiance HDR by their first bytes. `what` names the image in errors (for example
/// `"scene.glb: image 3"`).
pub fn load_texture_from_memory(bytes: &[u8], srgb: bool, wrap: Wrap, what: &str) -> Result<ImageTexture, ImageError> {
    let path = Path::new(what);
    let kind = kind_from_magic(bytes).ok_or_else(|| {
        ImageError::new(
            path,
            format!(
                "not a recognized image ({} bytes); expected PNG, JPEG or Radiance HDR data",
                bytes.len()
            ),
        )
    })?;
    if matches!(kind, Kind::Exr | Kind::Pfm) {
        return Err(ImageError::new(
            path,
            format!(
                "embedded {} images are not supported; expected PNG, JPEG or Radiance HDR data",
                format_name(kind)
            ),
        ));
    }
    let d = decode_with_image_crate(bytes, kind, srgb).map_err(|m| ImageError::new(path, m))?;
    into_texture(d, wrap, path)
}

/// How a texture's stored values become linear: sRGB or linear (see [`load_texture`]), or
/// a power `gamma` (pbrt-v4's `"gamma G"` encoding), applied to 8- and 16-bit images only,
/// as pbrt-v4 does: float images (HDR, EXR, PFM) are linear whatever the encoding says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Encoding {
    Linear,
    Srgb,
    Gamma(f32),
}

impl Encoding {
    /// Hashable: the gamma by its bits.
    fn key(self) -> (u8, u32) {
        match self {
            Encoding::Linear => (0, 0),
            Encoding::Srgb => (1, 0),
            Encoding::Gamma(g) => (2, g.to_bits()),
        }
    }
}

/// Loads a texture with an [`Encoding`].
pub fn load_texture_encoded(path: &Path, encoding: Encoding, wrap: Wrap) -> Result<ImageTexture, ImageError> {
    let mut t = load_texture(path, encoding == Encoding::Srgb, wrap)?;
    if let Encoding::Gamma(gamma) = encoding {
        if matches!(kind_from_path(path)?, Kind::Png | Kind::Jpeg) {
            for texel in &mut t.texels {
                for c in &mut texel[..3] {
                    *c = c.max(0.0).powf(gamma);
                }
            }
        }
    }
    Ok(t)
}

/// A texture file (canonical path) and its [`Encoding::key`].
type TextureKey = (PathBuf, (u8, u32));

/// The images of one scene load, each decoded once however many times the scene names it:
/// textures by (file, encoding), with one [`ImageTexture`] per wrap mode asked for (sharing
/// nothing but the decode), and environment maps by (file, scale). Files are told apart by
/// their canonical path, so `a/../tex.png` and `tex.png` are one image. A loader makes one
/// cache per load, so that a file changed between loads is read again.
#[derive(Default)]
pub struct ImageCache {
    textures: HashMap<TextureKey, Vec<Arc<ImageTexture>>>,
    env_maps: HashMap<(PathBuf, u32), Arc<EnvMap>>,
}

fn canonical(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
}

impl ImageCache {
    pub fn new() -> ImageCache {
        ImageCache::default()
    }

    /// [`load_texture`], through the cache.
    pub fn texture(&mut self, path: &Path, srgb: bool, wrap: Wrap) -> Result<Arc<ImageTexture>, ImageError> {
        let encoding = if srgb { Encoding::Srgb } else { Encoding::Linear };
        self.texture_encoded(path, encoding, wrap)
    }

    /// [`load_texture_encoded`], through the cache.
    pub fn texture_encoded(
        &mut self,
        path: &Path,
        encoding: Encoding,
        wrap: Wrap,
    ) -> Result<Arc<ImageTexture>, ImageError> {
        let key = (canonical(path), encoding.key());
        if let Some(list) = self.textures.get_mut(&key) {
            if let Some(t) = list.iter().find(|t| t.wrap == wrap && t.wrap_v == wrap) {
                return Ok(t.clone());
            }
            // Decoded already, for another wrap mode: the same texels.
            let t = Arc::new(ImageTexture {
                wrap,
                wrap_v: wrap,
                ..(*list[0]).clone()
            });
            list.push(t.clone());
            return Ok(t);
        }
        let t = Arc::new(load_texture_encoded(path, encoding, wrap)?);
        self.textures.insert(key, vec![t.clone()]);
        Ok(t)
    }

    /// [`load_env_map`], through the cache.
    pub fn env_map(&mut self, path: &Path, scale: f32) -> Result<Arc<EnvMap>, ImageError> {
        let key = (canonical(path), scale.to_bits());
        if let Some(m) = self.env_maps.get(&key) {
            return Ok(m.clone());
        }
        let m = Arc::new(load_env_map(path, scale)?);
        self.env_maps.insert(key, m.clone());
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_out::{write_image, ToneMap};
    use glam::{Vec2, Vec4};
    use glint_core::envmap::luminance;
    use glint_core::sampling::Rng;
    use std::io::Cursor;

    fn shared(rel: &str) -> Option<PathBuf> {
        let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/scenes/")).join(rel);
        if p.exists() {
            Some(p)
        } else {
            println!("SKIP: {} not found (no ../shared checkout)", p.display());
            None
        }
    }

    fn check_hdri(map: &EnvMap) -> (f32, usize, f64) {
        assert_eq!((map.width, map.height), (1024, 512));
        assert!(map.texels().iter().all(|t| t.is_finite()));
        assert_eq!(map.bad_texels(), 0);
        let (mut max, mut max_row) = (0.0f32, 0usize);
        let mut lum_sum = 0.0f64;
        for (i, t) in map.texels().iter().enumerate() {
            if t.max_element() > max {
                max = t.max_element();
                max_row = i / 1024;
            }
            lum_sum += luminance(*t) as f64;
        }
        (max, max_row, lum_sum / map.texels().len() as f64)
    }

    /// Importance sampling concentrates near the brightest texel and the estimator of the
    /// mean radiance agrees with the exact value.
    fn check_sampling(map: &EnvMap, name: &str) {
        let w = map.width as usize;
        let (imax, _) = map.texels().iter().enumerate().fold((0, 0.0f32), |(bi, bv), (i, t)| {
            if luminance(*t) > bv {
                (i, luminance(*t))
            } else {
                (bi, bv)
            }
        });
        let brightest = map.texel_direction((imax % w) as u32, (imax / w) as u32);
        let cos_limit = 3f32.to_radians().cos();
        let uniform_fraction = (1.0 - cos_limit as f64) / 2.0;
        let mut rng = Rng::new(1, 1);
        let n = 50_000;
        let (mut near, mut est, mut sampled_lum) = (0usize, 0.0f64, 0.0f64);
        for _ in 0..n {
            let (d, l, pdf) = map.sample(rng.next_2d());
            assert!(pdf > 0.0 && pdf.is_finite() && l.is_finite());
            if d.dot(brightest) > cos_limit {
                near += 1;
            }
            est += luminance(l) as f64 / pdf as f64;
            sampled_lum += luminance(l) as f64;
        }
        let frac = near as f64 / n as f64;
        let est = est / n as f64 / (4.0 * std::f64::consts::PI);
        let exact = luminance(map.mean_radiance()) as f64;
        // The share of the map's power inside the 3-degree cap, by uniform sampling of the cap:
        // what the fraction of importance samples there should be.
        let m = 40_000;
        let mut cap = 0.0f64;
        for _ in 0..m {
            let (d, _) = glint_core::sampling::sample_cone(brightest, 1.0 - cos_limit, rng.next_2d());
            cap += luminance(map.eval(d)) as f64;
        }
        let cap_solid_angle = 2.0 * std::f64::consts::PI * (1.0 - cos_limit as f64);
        let share = cap / m as f64 * cap_solid_angle / (exact * 4.0 * std::f64::consts::PI);
        println!(
            "{name}: {:.2}% of samples within 3 deg of the brightest texel (its power share {:.2}%, \
             uniform {:.3}%), mean sampled luminance {:.1} vs map mean {exact:.3}, \
             IS estimate of mean {est:.4} vs exact {exact:.4}",
            100.0 * frac,
            100.0 * share,
            100.0 * uniform_fraction,
            sampled_lum / n as f64
        );
        assert!(
            share > uniform_fraction,
            "{name}: the brightest texel's surroundings are dim?"
        );
        assert!(
            (frac - share).abs() < 0.15 * share + 3e-4,
            "{name}: {frac} of samples near the peak, expected {share}"
        );
        assert!((est - exact).abs() < 0.02 * exact, "{name}: {est} vs {exact}");
    }

    #[test]
    fn loads_royal_esplanade_hdr() {
        let Some(p) = shared("hdri-royal-esplanade-1k/royal_esplanade_1k.hdr") else {
            return;
        };
        let map = load_env_map(&p, 1.0).unwrap();
        let (max, row, mean_lum) = check_hdri(&map);
        println!("royal esplanade: max channel {max} at row {row}, mean texel luminance {mean_lum:.3}");
        // SOURCE.md: max about 49,700 at row 18, mean luminance 2.28.
        assert!(max > 4.0e4 && max < 6.0e4, "{max}");
        assert!(row < 40, "brightest texel should be near the zenith, got row {row}");
        assert!((mean_lum - 2.28).abs() < 0.05, "{mean_lum}");
        check_sampling(&map, "royal esplanade");
        // scale multiplies.
        let half = load_env_map(&p, 0.5).unwrap();
        let d = Vec3::new(0.3, 0.5, -0.8).normalize();
        assert!((half.eval(d) * 2.0 - map.eval(d)).abs().max_element() <= 1e-6 * map.eval(d).max_element());
    }

    #[test]
    fn loads_venice_sunset_hdr() {
        let Some(p) = shared("hdri-venice-sunset-1k/venice_sunset_1k.hdr") else {
            return;
        };
        let map = load_env_map(&p, 1.0).unwrap();
        let (max, row, mean_lum) = check_hdri(&map);
        println!("venice sunset: max channel {max} at row {row}, mean texel luminance {mean_lum:.3}");
        assert!(max > 1.0);
        check_sampling(&map, "venice sunset");
    }

    #[test]
    fn gltf_box_texture_srgb_decoding() {
        let Some(p) = shared("gltf-BoxTextured/glTF/CesiumLogoFlat.png") else {
            return;
        };
        let t = load_texture(&p, true, Wrap::Repeat).unwrap();
        assert_eq!((t.width, t.height), (256, 256));
        // Texel (column 100, row 60 from the top) is sRGB (91, 156, 215, 255); by hand,
        // ((v / 255 + 0.055) / 1.055)^2.4 = 0.104616, 0.332452, 0.679542.
        let want = [0.104616, 0.332452, 0.679542, 1.0];
        let got = t.texels[60 * 256 + 100];
        for k in 0..4 {
            assert!((got[k] - want[k]).abs() < 1e-5, "{got:?} vs {want:?}");
        }
        let at_centre = t.eval(Vec2::new(100.5 / 256.0, 1.0 - 60.5 / 256.0));
        assert!((at_centre - Vec4::from_array(want)).abs().max_element() < 1e-5);
        // Linear load keeps the raw values.
        let raw = load_texture(&p, false, Wrap::Repeat).unwrap();
        assert!((raw.texels[60 * 256 + 100][0] - 91.0 / 255.0).abs() < 1e-6);
        // The same bytes through the memory path (as a .glb would hand them over).
        let bytes = fs::read(&p).unwrap();
        let m = load_texture_from_memory(&bytes, true, Wrap::Repeat, "BoxTextured.glb: image 0").unwrap();
        assert_eq!(m, t);
    }

    fn encode_png(img: image::DynamicImage) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn png_layouts_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let s = |v: u8| srgb_to_linear(f32::from(v) / 255.0);
        // RGBA8, 2x1.
        let rgba = image::RgbaImage::from_raw(2, 1, vec![0, 128, 255, 128, 10, 20, 30, 255]).unwrap();
        let p = dir.path().join("rgba8.png");
        fs::write(&p, encode_png(rgba.into())).unwrap();
        let t = load_texture(&p, true, Wrap::Clamp).unwrap();
        assert_eq!((t.width, t.height, t.wrap), (2, 1, Wrap::Clamp));
        assert_eq!(t.texels[0], [0.0, s(128), 1.0, 128.0 / 255.0]);
        assert_eq!(t.texels[1], [s(10), s(20), s(30), 1.0]);
        assert!((s(128) - 0.215861).abs() < 1e-5);
        let lin = load_texture(&p, false, Wrap::Clamp).unwrap();
        assert_eq!(lin.texels[0], [0.0, 128.0 / 255.0, 1.0, 128.0 / 255.0]);

        // Grey8 and grey+alpha: grey replicated, sRGB-decoded; alpha linear.
        let grey = image::GrayImage::from_raw(1, 2, vec![64, 200]).unwrap();
        let p = dir.path().join("grey.png");
        fs::write(&p, encode_png(grey.into())).unwrap();
        let t = load_texture(&p, true, Wrap::Repeat).unwrap();
        assert_eq!(
            t.texels,
            vec![[s(64), s(64), s(64), 1.0], [s(200), s(200), s(200), 1.0]]
        );
        let ga = image::GrayAlphaImage::from_raw(1, 1, vec![100, 50]).unwrap();
        let p = dir.path().join("ga.png");
        fs::write(&p, encode_png(ga.into())).unwrap();
        let t = load_texture(&p, true, Wrap::Repeat).unwrap();
        assert_eq!(t.texels, vec![[s(100), s(100), s(100), 50.0 / 255.0]]);

        // 16-bit RGB and grey.
        let rgb16 = image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(1, 1, vec![0u16, 32768, 65535]).unwrap();
        let p = dir.path().join("rgb16.png");
        fs::write(&p, encode_png(image::DynamicImage::ImageRgb16(rgb16))).unwrap();
        let t = load_texture(&p, true, Wrap::Repeat).unwrap();
        let mid = srgb_to_linear(32768.0 / 65535.0);
        let got = t.texels[0];
        assert!(got[0] == 0.0 && (got[1] - mid).abs() < 1e-6 && (got[2] - 1.0).abs() < 1e-6 && got[3] == 1.0);
        let g16 = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(1, 1, vec![1000u16]).unwrap();
        let p = dir.path().join("g16.png");
        fs::write(&p, encode_png(image::DynamicImage::ImageLuma16(g16))).unwrap();
        let t = load_texture(&p, false, Wrap::Repeat).unwrap();
        assert!((t.texels[0][0] - 1000.0 / 65535.0).abs() < 1e-7);

        // A PNG environment map is decoded from sRGB.
        let env = image::RgbImage::from_raw(
            2,
            3,
            vec![
                255, 255, 255, 128, 128, 128, 200, 200, 200, 50, 50, 50, 0, 0, 0, 64, 64, 64,
            ],
        )
        .unwrap();
        let p = dir.path().join("env.png");
        fs::write(&p, encode_png(env.into())).unwrap();
        let m = load_env_map(&p, 2.0).unwrap();
        assert_eq!(m.texels()[1], Vec3::splat(s(128)));
        let e = m.eval(m.texel_direction(0, 1)); // row 1 of 3: the horizon
        assert!((e - Vec3::splat(2.0 * s(200))).abs().max_element() < 1e-5, "{e}");
    }

    #[test]
    fn jpeg_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let img = image::RgbImage::from_pixel(16, 8, image::Rgb([200, 100, 50]));
        let mut bytes = Cursor::new(Vec::new());
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
            .encode_image(&img)
            .unwrap();
        let p = dir.path().join("flat.JPG"); // extension case is ignored
        fs::write(&p, bytes.get_ref()).unwrap();
        let t = load_texture(&p, false, Wrap::Repeat).unwrap();
        assert_eq!((t.width, t.height), (16, 8));
        for (k, v) in [200.0f32, 100.0, 50.0].iter().enumerate() {
            assert!((t.texels[37][k] * 255.0 - v).abs() <= 3.0, "{:?}", t.texels[37]);
        }
        let s = load_texture(&p, true, Wrap::Repeat).unwrap();
        assert!((s.texels[37][0] - srgb_to_linear(200.0 / 255.0)).abs() < 0.01);
        let m = load_texture_from_memory(bytes.get_ref(), false, Wrap::Repeat, "mem.jpg").unwrap();
        assert_eq!(m.texels, t.texels);
    }

    #[test]
    fn float_formats_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (4u32, 3u32);
        let rgb: Vec<[f32; 3]> = (0..w * h)
            .map(|i| [i as f32 * 0.5, 100.0 + i as f32, 1e-3 * i as f32])
            .collect();
        for ext in ["exr", "pfm"] {
            let p = dir.path().join(format!("img.{ext}"));
            write_image(&p, w, h, &rgb, ToneMap::Clamp, 0.0).unwrap();
            let t = load_texture(&p, true, Wrap::Repeat).unwrap(); // srgb ignored: linear
            assert_eq!((t.width, t.height), (w, h));
            for (a, b) in t.texels.iter().zip(&rgb) {
                assert_eq!([a[0], a[1], a[2], a[3]], [b[0], b[1], b[2], 1.0], "{ext}");
            }
            let m = load_env_map(&p, 1.0).unwrap();
            assert_eq!(m.texels()[5], Vec3::from_array(rgb[5]), "{ext}");
        }
        // Radiance HDR written by the image crate's encoder: RGBE keeps about 1%.
        let p = dir.path().join("img.hdr");
        let px: Vec<image::Rgb<f32>> = rgb.iter().map(|&c| image::Rgb(c)).collect();
        let mut bytes = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut bytes)
            .encode(&px, w as usize, h as usize)
            .unwrap();
        fs::write(&p, &bytes).unwrap();
        let m = load_env_map(&p, 1.0).unwrap();
        assert_eq!((m.width, m.height), (w, h));
        for (a, b) in m.texels().iter().zip(&rgb) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() <= 0.01 * b[0].max(b[1]).max(b[2]), "{a} vs {b:?}");
            }
        }
        let t = load_texture_from_memory(&bytes, true, Wrap::Repeat, "mem.hdr").unwrap();
        assert_eq!(t.texels[5][1], m.texels()[5].y);
    }

    fn assert_error(r: Result<impl std::fmt::Debug, ImageError>, path_part: &str, words: &[&str]) {
        let e = r.expect_err("expected an error");
        let text = e.to_string();
        assert!(text.contains(path_part), "error does not name '{path_part}': {text}");
        for w in words {
            assert!(text.to_lowercase().contains(&w.to_lowercase()), "'{w}' not in: {text}");
        }
    }

    #[test]
    fn bad_files_give_errors_not_panics() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.hdr");
        assert_error(load_env_map(&missing, 1.0), "nope.hdr", &["cannot read"]);
        assert_error(
            load_texture(&dir.path().join("nope.exr"), true, Wrap::Repeat),
            "nope.exr",
            &[],
        );
        assert_error(
            load_texture(&dir.path().join("x.bmp"), true, Wrap::Repeat),
            "x.bmp",
            &["unsupported", ".png"],
        );
        assert_error(
            load_texture(&dir.path().join("noext"), true, Wrap::Repeat),
            "noext",
            &["extension"],
        );

        // Truncated and corrupt PNG.
        let png = encode_png(image::RgbImage::from_pixel(64, 64, image::Rgb([1, 2, 3])).into());
        for (name, bytes) in [
            ("trunc.png", &png[..png.len() / 2]),
            ("header.png", &png[..20]),
            ("garbage.png", &b"this is not a png at all"[..]),
        ] {
            let p = dir.path().join(name);
            fs::write(&p, bytes).unwrap();
            assert_error(load_texture(&p, true, Wrap::Repeat), name, &["PNG"]);
        }
        // Corrupt HDR: a real one truncated, and a bad header.
        let mut hdr = Vec::new();
        let px = vec![image::Rgb([1.0f32, 2.0, 3.0]); 64 * 32];
        image::codecs::hdr::HdrEncoder::new(&mut hdr)
            .encode(&px, 64, 32)
            .unwrap();
        for (name, bytes) in [
            ("trunc.hdr", hdr[..hdr.len() / 2].to_vec()),
            ("header.hdr", hdr[..30].to_vec()),
            (
                "bad.hdr",
                b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 99999999 +X 99999999\n".to_vec(),
            ),
        ] {
            let p = dir.path().join(name);
            fs::write(&p, &bytes).unwrap();
            assert_error(load_env_map(&p, 1.0), name, &["HDR"]);
        }
        if let Some(real) = shared("hdri-venice-sunset-1k/venice_sunset_1k.hdr") {
            let bytes = fs::read(real).unwrap();
            for cut in [100, bytes.len() / 3, bytes.len() - 10] {
                let p = dir.path().join("venice_cut.hdr");
                fs::write(&p, &bytes[..cut]).unwrap();
                assert_error(load_env_map(&p, 1.0), "venice_cut.hdr", &[]);
            }
        }
        // Corrupt EXR and PFM.
        let exr = dir.path().join("a.exr");
        write_image(&exr, 8, 8, &[[1.0; 3]; 64], ToneMap::Clamp, 0.0).unwrap();
        let bytes = fs::read(&exr).unwrap();
        fs::write(&exr, &bytes[..bytes.len() / 2]).unwrap();
        assert_error(load_texture(&exr, false, Wrap::Repeat), "a.exr", &["EXR"]);
        let pfm = dir.path().join("a.pfm");
        fs::write(&pfm, b"PF\n4 4\n-1.0\n\0\0\0\0").unwrap();
        assert_error(load_env_map(&pfm, 1.0), "a.pfm", &[]);
        // Too small for an environment map; bad scale.
        let tiny = dir.path().join("tiny.png");
        fs::write(
            &tiny,
            encode_png(image::RgbImage::from_pixel(1, 1, image::Rgb([9, 9, 9])).into()),
        )
        .unwrap();
        assert_error(load_env_map(&tiny, 1.0), "tiny.png", &["at least"]);
        let ok = dir.path().join("ok.png");
        fs::write(&ok, &png).unwrap();
        assert_error(load_env_map(&ok, f32::NAN), "ok.png", &["scale"]);

        // Memory.
        assert_error(
            load_texture_from_memory(b"", true, Wrap::Repeat, "scene.glb: image 2"),
            "scene.glb: image 2",
            &["expected PNG"],
        );
        assert_error(
            load_texture_from_memory(&png[..100], true, Wrap::Repeat, "scene.glb: image 3"),
            "image 3",
            &["PNG"],
        );
        assert_error(
            load_texture_from_memory(&bytes, true, Wrap::Repeat, "m"),
            "m",
            &["not supported"],
        );
    }

    #[test]
    fn the_cache_decodes_each_file_once_per_encoding() {
        let dir = tempfile::tempdir().unwrap();
        let grey = image::GrayImage::from_raw(2, 2, vec![64, 200, 0, 255]).unwrap();
        let p = dir.path().join("t.png");
        fs::write(&p, encode_png(grey.into())).unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let mut cache = ImageCache::new();
        let a = cache.texture(&p, true, Wrap::Repeat).unwrap();
        // The same file by another path: one Arc.
        let b = cache
            .texture(&dir.path().join("sub/../t.png"), true, Wrap::Repeat)
            .unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        // Another wrap: the same texels in another texture; another encoding: decoded again.
        let c = cache.texture(&p, true, Wrap::Clamp).unwrap();
        assert!(!Arc::ptr_eq(&a, &c) && c.texels == a.texels && c.wrap == Wrap::Clamp);
        assert!(Arc::ptr_eq(&c, &cache.texture(&p, true, Wrap::Clamp).unwrap()));
        let lin = cache.texture(&p, false, Wrap::Repeat).unwrap();
        assert_eq!(lin.texels[0][0], 64.0 / 255.0);
        let g = cache.texture_encoded(&p, Encoding::Gamma(2.0), Wrap::Repeat).unwrap();
        assert!((g.texels[0][0] - (64.0f32 / 255.0).powi(2)).abs() < 1e-6);
        assert!(Arc::ptr_eq(
            &g,
            &cache.texture_encoded(&p, Encoding::Gamma(2.0), Wrap::Repeat).unwrap()
        ));
        // Environment maps by (file, scale).
        let e1 = cache.env_map(&p, 1.0).unwrap();
        assert!(Arc::ptr_eq(&e1, &cache.env_map(&p, 1.0).unwrap()));
        assert!(!Arc::ptr_eq(&e1, &cache.env_map(&p, 2.0).unwrap()));
        // Errors are not cached: a file written after a failed load is read.
        let late = dir.path().join("late.png");
        assert!(cache.texture(&late, true, Wrap::Repeat).is_err());
        fs::copy(&p, &late).unwrap();
        assert!(cache.texture(&late, true, Wrap::Repeat).is_ok());
    }
}
