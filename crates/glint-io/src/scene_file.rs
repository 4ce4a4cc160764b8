//! glint's own scene format: a TOML file with a camera, render settings, a sky, named
//! materials, named triangle meshes, shapes (each placed by an optional transform) and
//! lights. `docs/scene-format.md` describes every table and field.
//!
//! The loader reads `toml_edit`'s span-preserving document by hand (no serde), so that
//! every error names the file, the line and column of the offending value, the field path
//! (`shapes[2].radius`, `materials.glass.ior`) and what was expected and found. Unknown
//! fields are errors, with a "did you mean" suggestion. Nothing in here panics on any
//! input.

mod animation;
mod doc;
mod geometry;
mod objects;

use crate::image_out::ToneMap;
use crate::suggest::suggest;
use animation::{Animate, FieldKind};
use doc::{Ctx, Obj};
use glam::Vec3;
use glint_core::camera::{Camera, CameraError};
use glint_core::filter::Filter;
use glint_core::integrator::{Integrator, TraceSettings};
use glint_core::render::RenderSettings;
use glint_core::sampler::SamplerKind;
use glint_core::scene::Scene;
use glint_core::sky::{Environment, Sky};
use std::path::Path;

// The types every loader returns live in `crate::scene`; they are re-exported here, where
// they were first defined, so that `glint_io::scene_file::SceneFile` keeps working.
pub use crate::scene::{
    SceneError, SceneFile, DEFAULT_FOV, DEFAULT_HEIGHT, DEFAULT_WIDTH, MAX_DEPTH, MAX_EXPOSURE, MAX_IMAGE_SIDE,
    MAX_LIGHT_SAMPLES, MAX_PIXELS, MAX_SPP,
};

/// The built-in showcase scene, rendered by `glint render` with no scene file.
pub const SHOWCASE_TOML: &str = include_str!("../../../scenes/showcase.toml");

/// The built-in showcase scene, parsed.
pub fn showcase() -> SceneFile {
    // SHOWCASE_TOML is a constant that the tests load: it cannot fail.
    parse_scene(SHOWCASE_TOML, "showcase.toml").expect("the built-in showcase scene is valid (tested)")
}

/// Reads and parses a scene file. I/O errors become a [`SceneError`] at line 0.
pub fn load_scene(path: &Path) -> Result<SceneFile, SceneError> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(source) => parse_scene(&source, &file),
        Err(e) => Err(SceneError::whole_file(file, format!("cannot read the scene file: {e}"))),
    }
}

const TOP_FIELDS: [&str; 9] = [
    "ambient",
    "animation",
    "camera",
    "render",
    "sky",
    "materials",
    "meshes",
    "shapes",
    "lights",
];

/// Parses a scene from TOML source; `file_name` is used in error messages. An animated
/// scene is read at time 0 (see [`parse_scene_at`]).
pub fn parse_scene(source: &str, file_name: &str) -> Result<SceneFile, SceneError> {
    parse_scene_at(source, file_name, 0.0)
}

/// Parses a scene from TOML source as it is at `time` seconds: every `animate` table is
/// sampled at that time. The result's [`SceneFile::animation`] keeps the source, so that
/// [`SceneFile::at_time`] can read it again at another time.
pub fn parse_scene_at(source: &str, file_name: &str, time: f32) -> Result<SceneFile, SceneError> {
    let mut ctx = Ctx::new(source, file_name);
    ctx.time = time;
    let document = toml_edit::ImDocument::parse(source).map_err(|e| syntax_error(&ctx, &e))?;
    let root = Obj::root(document.as_table());
    root.check_fields(&ctx, &TOP_FIELDS)?;

    let mut scene = Scene::new();
    scene.ambient = root.color_or(&ctx, "ambient", Vec3::ZERO)?;
    let render = read_render(&ctx, &root)?;
    scene.sky = read_sky(&ctx, &root)?;
    let materials = objects::read_materials(&ctx, &root, &mut scene)?;
    let mut warnings = Vec::new();
    let meshes = geometry::read_meshes(&ctx, &root, &mut warnings)?;
    objects::read_shapes(&ctx, &root, &mut scene, &materials, &meshes, &mut warnings)?;
    objects::read_lights(&ctx, &root, &mut scene)?;
    let camera = read_camera(&ctx, &root, render.width, render.height)?;
    let shutter = read_shutter(&ctx, &root)?;
    let fps = animation::read_fps(&ctx, &root)?;
    let info = *ctx.anim.borrow();
    let animation = info.range.map(|(start, end)| crate::scene::Animation {
        start,
        end,
        fps,
        animated: info.count,
        time,
        shutter,
        source: crate::scene::AnimSource::Toml {
            source: source.into(),
            file: file_name.to_string(),
        },
    });
    Ok(SceneFile {
        scene,
        camera,
        cameras: vec![crate::cameras::NamedCamera::new("camera", camera)],
        render: render.settings,
        tonemap: render.tonemap,
        exposure: render.exposure,
        denoise: render.denoise,
        warnings,
        animation,
    })
}

fn syntax_error(ctx: &Ctx, e: &toml_edit::TomlError) -> SceneError {
    let offset = e.span().map_or(0, |s| s.start);
    let message = e.message().trim().replace('\n', "; ");
    let message = if !message.is_empty() {
        message
    } else if offset >= ctx.src.trim_end().len() {
        "unexpected end of file".to_string()
    } else {
        "invalid TOML".to_string()
    };
    ctx.error(offset, "", format!("TOML syntax error: {message}"))
}

struct RenderPart {
    settings: RenderSettings,
    width: u32,
    height: u32,
    tonemap: ToneMap,
    exposure: f32,
    denoise: bool,
}

const RENDER_FIELDS: [&str; 17] = [
    "width",
    "height",
    "spp",
    "max_depth",
    "seed",
    "integrator",
    "ray_epsilon",
    "light_samples",
    "tonemap",
    "exposure",
    "sampler",
    "filter",
    "noise_threshold",
    "min_spp",
    "time_limit",
    "clamp",
    "denoise",
];

fn read_render(ctx: &Ctx, root: &Obj) -> Result<RenderPart, SceneError> {
    let mut part = RenderPart {
        settings: RenderSettings::default(),
        width: DEFAULT_WIDTH,
        height: DEFAULT_HEIGHT,
        tonemap: ToneMap::default(),
        exposure: 0.0,
        denoise: false,
    };
    let Some(field) = root.get("render") else {
        return Ok(part);
    };
    let t = field.table(ctx, "the [render] table".to_string())?;
    t.check_fields(ctx, &RENDER_FIELDS)?;
    let width = t.int_or(ctx, "width", DEFAULT_WIDTH.into(), 1, MAX_IMAGE_SIDE)?;
    let height = t.int_or(ctx, "height", DEFAULT_HEIGHT.into(), 1, MAX_IMAGE_SIDE)?;
    if width * height > MAX_PIXELS {
        let at = t.get("height").or_else(|| t.get("width"));
        let (pos, path) = at.map_or((t.pos, "render.height".to_string()), |f| (f.pos, f.path));
        return Err(ctx.error(
            pos,
            &path,
            format!(
                "the image is too large: {width} x {height} pixels, at most {MAX_PIXELS} pixels (16384 x 16384) in all"
            ),
        ));
    }
    // Both are within 1..=65536 here.
    part.width = width as u32;
    part.height = height as u32;
    let s = &mut part.settings;
    s.spp = t.int_or(ctx, "spp", s.spp.into(), 1, MAX_SPP)? as u32;
    s.seed = t.int_or(ctx, "seed", 0, 0, i64::MAX)? as u64;
    let max_depth = t.int_or(ctx, "max_depth", s.trace.max_depth.into(), 1, MAX_DEPTH)? as u32;
    let light_samples = t.int_or(ctx, "light_samples", s.trace.light_samples.into(), 1, MAX_LIGHT_SAMPLES)? as u32;
    let ray_epsilon = t.f32_or(ctx, "ray_epsilon", s.trace.ray_epsilon, "a number from 0 to 1", |x| {
        (0.0..=1.0).contains(&x)
    })?;
    s.trace = TraceSettings {
        max_depth,
        ray_epsilon,
        light_samples,
    };
    if let Some(f) = t.get("integrator") {
        let name = f.string(ctx)?;
        s.integrator = Integrator::from_name(name)
            .ok_or_else(|| ctx.error(f.pos, &f.path, one_of("integrator", name, &Integrator::NAMES)))?;
    }
    if let Some(f) = t.get("sampler") {
        let name = f.string(ctx)?;
        s.sampler = SamplerKind::from_name(name)
            .ok_or_else(|| ctx.error(f.pos, &f.path, one_of("sampler", name, SamplerKind::NAMES)))?;
    }
    if let Some(f) = t.get("filter") {
        let name = f.string(ctx)?;
        s.filter =
            Filter::from_name(name).ok_or_else(|| ctx.error(f.pos, &f.path, one_of("filter", name, Filter::NAMES)))?;
    }
    if let Some(f) = t.get("noise_threshold") {
        s.noise_threshold = Some(f.f32_where(ctx, "a relative error greater than 0, such as 0.01", |x| x > 0.0)?);
    }
    s.min_spp = t.int_or(ctx, "min_spp", s.min_spp.into(), 1, MAX_SPP)? as u32;
    if let Some(f) = t.get("time_limit") {
        s.time_limit = Some(f.f32_where(ctx, "a positive number of seconds", |x| x > 0.0 && x.is_finite())?);
    }
    if let Some(f) = t.get("clamp") {
        s.clamp = Some(f.f32_where(ctx, "a positive radiance", |x| x > 0.0)?);
    }
    if let Some(f) = t.get("tonemap") {
        let name = f.string(ctx)?;
        part.tonemap = name
            .parse()
            .map_err(|_| ctx.error(f.pos, &f.path, one_of("tone map", name, &ToneMap::NAMES)))?;
    }
    part.exposure = t.f32_or(ctx, "exposure", 0.0, "a number of stops from -64 to 64", |x| {
        x.abs() <= MAX_EXPOSURE
    })?;
    if let Some(f) = t.get("denoise") {
        part.denoise = f.boolean(ctx)?;
    }
    Ok(part)
}

/// `unknown integrator "path": expected one of "whitted", "normals", "depth"`.
fn one_of(what: &str, found: &str, names: &[&str]) -> String {
    let quoted = names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ");
    let hint = suggest(found, names).map_or(String::new(), |s| format!("; did you mean \"{s}\"?"));
    format!("unknown {what} {found:?}: expected one of {quoted}{hint}")
}

fn read_sky(ctx: &Ctx, root: &Obj) -> Result<Sky, SceneError> {
    let Some(field) = root.get("sky") else {
        return Ok(Sky::default());
    };
    let mut t = field.table(ctx, "the [sky] table".to_string())?;
    let kind = t.kind(ctx, &["constant", "gradient", "envmap", "sun"], "sky")?;
    t.what = format!("a {kind} sky");
    match kind {
        "sun" => {
            t.check_fields(
                ctx,
                &[
                    "type",
                    "horizon",
                    "zenith",
                    "ground",
                    "sun_direction",
                    "sun_irradiance",
                    "sun_angle",
                ],
            )?;
            let (dir, df) = t.req_vec3(ctx, "sun_direction")?;
            let irradiance = t.color_or(ctx, "sun_irradiance", Vec3::splat(3.0))?;
            let angle = t.f32_or(
                ctx,
                "sun_angle",
                0.53,
                "an angular diameter in degrees, from 0 to 90",
                |x| x > 0.0 && x < 90.0,
            )?;
            let sun = glint_core::sky::SunDisc::new(dir, irradiance, angle)
                .ok_or_else(|| ctx.error(df.pos, &df.path, "expected a non-zero direction towards the sun"))?;
            let horizon = t.color_or(ctx, "horizon", Vec3::new(0.75, 0.85, 1.0))?;
            Ok(Sky::Sun {
                horizon,
                zenith: t.color_or(ctx, "zenith", Vec3::new(0.25, 0.45, 0.9))?,
                ground: t.color_or(ctx, "ground", horizon * 0.5)?,
                sun,
            })
        }
        "envmap" => {
            t.check_fields(ctx, &["type", "file", "scale", "rotate_y", "matrix"])?;
            let f = t.require(ctx, "file", "the path of an equirectangular image (.hdr, .exr or .pfm)")?;
            let path = ctx.resolve(f.string(ctx)?);
            let scale = t.f32_or(ctx, "scale", 1.0, "a non-negative multiplier", |x| x >= 0.0)?;
            let map = ctx
                .images
                .borrow_mut()
                .env_map(&path, scale)
                .map_err(|e| ctx.error(f.pos, &f.path, format!("cannot load the environment map: {e}")))?;
            let turn = t.f32_or(ctx, "rotate_y", 0.0, "an angle in degrees", |x| x.is_finite())?;
            let matrix = match t.get("matrix") {
                Some(f) => geometry::read_matrix(ctx, &f)?.matrix3.as_mat3(),
                None => glam::Mat3::IDENTITY,
            };
            Ok(Sky::Map(Environment::new(
                map,
                matrix * glam::Mat3::from_rotation_y(turn.to_radians()),
            )))
        }
        "constant" => {
            t.check_fields(ctx, &["type", "color"])?;
            Ok(Sky::Constant(t.req_color(ctx, "color")?))
        }
        _ => {
            t.check_fields(ctx, &["type", "horizon", "zenith", "ground"])?;
            let horizon = t.req_color(ctx, "horizon")?;
            let zenith = t.req_color(ctx, "zenith")?;
            let ground = t.color_or(ctx, "ground", horizon * 0.5)?;
            Ok(Sky::Gradient {
                horizon,
                zenith,
                ground,
            })
        }
    }
}

/// The camera's fields an `animate` table may key.
const CAMERA_ANIMATED: [(&str, FieldKind); 6] = [
    ("eye", FieldKind::Vec3),
    ("look_at", FieldKind::Vec3),
    ("up", FieldKind::Vec3),
    (
        "fov",
        FieldKind::Number(
            "a vertical field of view in degrees, greater than 0 and less than 180",
            |x| x > 0.0 && x < 180.0,
        ),
    ),
    (
        "aperture",
        FieldKind::Number("a lens radius of at least 0 (0 = pinhole)", |x| x >= 0.0),
    ),
    ("focus_distance", FieldKind::Number("a positive distance", |x| x > 0.0)),
];

fn read_camera(ctx: &Ctx, root: &Obj, width: u32, height: u32) -> Result<Camera, SceneError> {
    let t = root
        .require(ctx, "camera", "a [camera] table with at least `eye` and `look_at`")?
        .table(ctx, "the [camera] table".to_string())?;
    t.check_fields(
        ctx,
        &[
            "eye",
            "look_at",
            "up",
            "fov",
            "aperture",
            "focus_distance",
            "shutter",
            "animate",
        ],
    )?;
    let anim = Animate::read(ctx, &t, &CAMERA_ANIMATED, false)?;
    let (eye, _) = t.req_vec3(ctx, "eye")?;
    let (look_at, look_field) = t.req_vec3(ctx, "look_at")?;
    let up = t.vec3_or(ctx, "up", Vec3::Y)?;
    let (eye, look_at, up) = (
        anim.vec3("eye", eye),
        anim.vec3("look_at", look_at),
        anim.vec3("up", up),
    );
    let fov = t.f32_or(
        ctx,
        "fov",
        DEFAULT_FOV,
        "a vertical field of view in degrees, greater than 0 and less than 180",
        |x| x > 0.0 && x < 180.0,
    )?;
    let aperture = t.f32_or(ctx, "aperture", 0.0, "a lens radius of at least 0 (0 = pinhole)", |x| {
        x >= 0.0 && x.is_finite()
    })?;
    let focus = match t.get("focus_distance") {
        Some(f) => Some(f.f32_where(ctx, "a positive distance", |x| x > 0.0 && x.is_finite())?),
        None => None,
    };
    let fov = anim.number("fov", fov);
    let aperture = anim.number("aperture", aperture);
    let focus = focus
        .map(|d| anim.number("focus_distance", d))
        .or_else(|| anim.has("focus_distance").then(|| anim.number("focus_distance", 1.0)));
    Camera::new(eye, look_at, up, fov, width, height)
        .and_then(|c| {
            let d = focus.unwrap_or(c.focus_distance);
            c.with_lens(aperture, d)
        })
        .map_err(|e| {
        let (pos, path, message) = match e {
            CameraError::EyeAtLookAt => (
                look_field.pos,
                look_field.path,
                format!("expected a point different from the eye, found the eye's position {}: the camera would look nowhere", show(look_at)),
            ),
            CameraError::UpParallelToView => {
                let (pos, path) = t.get("up").map_or((t.pos, "camera.up".to_string()), |f| (f.pos, f.path));
                (pos, path, format!("the up vector {} is zero or parallel to the viewing direction (from `eye` to `look_at`); set `up` to another direction", show(up)))
            }
            other => (t.pos, "camera".to_string(), other.to_string()),
        };
        ctx.error(pos, &path, message)
    })
}

/// `[camera] shutter = [open, close]`: seconds after the frame's time (motion blur).
fn read_shutter(ctx: &Ctx, root: &Obj) -> Result<Option<(f32, f32)>, SceneError> {
    const EXPECT: &str = "a shutter interval [open, close] in seconds after the frame's time, open <= close";
    let Some(camera) = root.get("camera").filter(|c| c.is_table()) else {
        return Ok(None);
    };
    let Some(f) = camera.table(ctx, "the [camera] table".to_string())?.get("shutter") else {
        return Ok(None);
    };
    let elements = f.elements(ctx, EXPECT)?;
    let [open, close] = elements.as_slice() else {
        return Err(f.wrong(ctx, EXPECT));
    };
    let open = open
        .field()
        .f32_where(ctx, "a finite time in seconds", f64::is_finite)?;
    let close = close
        .field()
        .f32_where(ctx, "a finite time in seconds", f64::is_finite)?;
    crate::scene::check_shutter(open, close)
        .map(Some)
        .map_err(|message| ctx.error(f.pos, &f.path, message))
}

/// `[1, 2, 3]` for messages.
fn show(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}
