//! A pbrt-v4 scene loader (`.pbrt`): the subset of the format that glint can render,
//! described in `docs/formats.md`. The tokenizer ([`lexer`]) and the parser are
//! written by hand; the directives are interpreted as they are read, with pbrt's graphics
//! state (current transform, material, area light, attribute stack).
//!
//! Everything glint cannot represent loads with a warning
//! `FILE:LINE:COL: Directive "name": what is unsupported and what glint does instead`;
//! syntax errors, wrong parameter types, missing files and unknown names are a
//! [`SceneError`] with the file, line and column. Nothing in here panics, `Include` and
//! `Import` are guarded against cycles and depth, and no count in a file is trusted.
//!
//! Coordinate conventions: pbrt's camera space is left-handed (x right, y up, z forward
//! on screen). glint's camera is right-handed (right = forward x up). When the file's
//! camera-to-world transform keeps its handedness, so that the image would come out
//! mirrored, the whole world is reflected through the plane of the camera's forward and
//! up axes instead (geometry, lights and winding), which gives pbrt's image.

mod lexer;
mod params;
mod spectrum;

use crate::image_in::{Encoding, ImageCache};
use crate::image_out::ToneMap;
use crate::scene::{SceneError, SceneFile, MAX_DEPTH, MAX_IMAGE_SIDE, MAX_PIXELS, MAX_SPP};
use glam::{Affine3A, DMat3, DMat4, DVec3, Vec2, Vec3};
use glint_core::camera::Camera;
use glint_core::envmap::{luminance, EnvMap};
use glint_core::filter::Filter;
use glint_core::image_texture::{ImageTexture, Wrap};
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::render::RenderSettings;
use glint_core::scene::{MaterialId, Scene};
use glint_core::shape::{Instance, Shape, Sphere};
use glint_core::sky::{Environment, Sky};
use glint_core::texture::Texture;
use lexer::{Tok, Token};
use params::{Loc, Param, Params, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use spectrum::blackbody_rgb;

/// The deepest `Include`/`Import` nesting.
pub const MAX_INCLUDE_DEPTH: usize = 32;
/// The most files included in all (a file included twice counts twice).
pub const MAX_INCLUDES: usize = 1000;
/// The deepest `AttributeBegin`/`TransformBegin` nesting.
pub const MAX_ATTRIBUTE_DEPTH: usize = 10_000;
/// After this many warnings of one kind, the rest are counted in a summary line.
const WARN_REPEAT: usize = 10;

/// Reads a pbrt-v4 scene file. Relative paths in it (`Include`, `Import`, `plymesh`) are
/// resolved against the file's directory.
pub fn load_pbrt(path: &Path) -> Result<SceneFile, SceneError> {
    let file = path.display().to_string();
    let source = std::fs::read_to_string(path)
        .map_err(|e| SceneError::whole_file(&file, format!("cannot read the pbrt file: {e}")))?;
    let dir = path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let main = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    parse_pass(&source, &file, &dir, Some(main), Pass::Start)
}

/// Parses pbrt-v4 source; `file_name` is used in messages and `base_dir` resolves relative
/// paths.
pub fn parse_pbrt(source: &str, file_name: &str, base_dir: &Path) -> Result<SceneFile, SceneError> {
    parse_pass(source, file_name, base_dir, None, Pass::Start)
}

/// Which of pbrt-v4's two transformation matrices a pass builds the scene with: the
/// start-time CTMs or the end-time ones (`ActiveTransform`). A file whose transforms differ
/// between the two moves during the shutter: the start pass is the scene glint loads, and
/// motion blur ([`crate::scene::SceneFile::for_render`]) builds the end pass beside it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pass {
    Start,
    End,
}

pub(crate) fn parse_pass(
    source: &str,
    file_name: &str,
    base_dir: &Path,
    main: Option<PathBuf>,
    pass: Pass,
) -> Result<SceneFile, SceneError> {
    let mut loader = Loader::new(base_dir.to_path_buf());
    loader.pass = pass;
    loader.include_stack.extend(main.clone());
    loader.run(file_name, source, base_dir)?;
    let mut sf = loader.finish()?;
    if let Some(a) = &mut sf.animation {
        a.source = crate::scene::AnimSource::Pbrt {
            source: source.into(),
            file: file_name.to_string(),
            dir: base_dir.to_path_buf(),
            main,
        };
    }
    Ok(sf)
}

/// Which CTMs a transform changes (`ActiveTransform`; pbrt-v4's default is both).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Active {
    All,
    Start,
    End,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mat {
    Id(MaterialId),
    /// pbrt's "interface" (or an empty type): no surface, only a boundary between media.
    Interface,
}

#[derive(Clone, Debug, PartialEq)]
struct AreaLight {
    radiance: Vec3,
    two_sided: bool,
    /// pbrt-v4's "power": the radiance is scaled so that the shape emits this much.
    power: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
struct GState {
    ctm: DMat4,
    /// `ActiveTransform`: which CTMs transforms change (part of the graphics state in
    /// pbrt-v4, so AttributeEnd restores it). A loader keeps the CTM of its [`Pass`] only.
    active: Active,
    reverse: bool,
    material: Mat,
    area: Option<AreaLight>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Block {
    Attribute,
    Transform,
    Object,
}

impl Block {
    /// The directive that opens the block.
    fn begin(self) -> &'static str {
        match self {
            Block::Attribute => "AttributeBegin",
            Block::Transform => "TransformBegin",
            Block::Object => "ObjectBegin",
        }
    }

    fn end(self) -> &'static str {
        match self {
            Block::Attribute => "AttributeEnd",
            Block::Transform => "TransformEnd",
            Block::Object => "ObjectEnd",
        }
    }
}

struct CameraDef {
    camera_to_world: DMat4,
    fov: f64,
    loc: Loc,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Illuminant,
    Reflectance,
    Unbounded,
}

struct Loader {
    base_dir: PathBuf,
    scene: Scene,
    warnings: Vec<String>,
    warn_counts: HashMap<String, usize>,
    warn_order: Vec<String>,
    include_stack: Vec<PathBuf>,
    includes: usize,
    width: u32,
    height: u32,
    render: RenderSettings,
    camera: Option<CameraDef>,
    /// Set by WorldBegin: the reflection applied to the world (identity when none).
    world: Option<DMat4>,
    gs: GState,
    stack: Vec<(GState, Block, Loc)>,
    named_coords: HashMap<String, DMat4>,
    named_materials: HashMap<String, Mat>,
    color_textures: HashMap<String, Texture>,
    /// Float textures: constants, or images read through their first channel.
    float_textures: HashMap<String, Texture>,
    /// Texture images and light maps, each file decoded once however many directives name it.
    images: ImageCache,
    /// Roughness images with pbrt's remapping (alpha = sqrt(roughness)) applied, by the
    /// address of the image they come from (kept alive in `images`).
    sqrt_images: HashMap<usize, Arc<ImageTexture>>,
    /// The first infinite light's environment map, placed in the world.
    env_map: Option<Environment>,
    objects: HashMap<String, Vec<(Shape, MaterialId)>>,
    current_object: Option<(String, Vec<(Shape, MaterialId)>)>,
    sky: Option<Vec3>,
    coated_warned: bool,
    shape_count: usize,
    /// The CTMs this loader keeps.
    pass: Pass,
    /// Whether a transform changed one CTM only: the start and end scenes differ.
    moves: bool,
    /// `TransformTimes` (default 0 1) and the camera's shutter (default 0 1), in seconds.
    transform_times: (f64, f64),
    shutter: (f64, f64),
}

/// A mesh's "integer indices", checked: a multiple of `per` (3 or 4), each naming one of the
/// `vertices` vertices. Without indices, a mesh of exactly one polygon is that polygon.
fn mesh_indices(ty: &str, per: usize, vertices: usize, p: &Params, loc: &Loc) -> Result<Vec<u32>, SceneError> {
    let field = "Directive \"Shape\"";
    let idx_loc = p.get("indices").map_or(loc.clone(), |q| q.loc.clone());
    let indices = match p.ints("indices")? {
        Some(v) => v,
        None if vertices == per => (0..per).map(|i| i as f64).collect(),
        None => {
            return Err(loc.error(
                field,
                format!("a {ty} with {vertices} vertices needs \"integer indices\""),
            ))
        }
    };
    if indices.len() % per != 0 {
        return Err(idx_loc.error(
            field,
            format!(
                "\"integer indices\" has {} values: expected a multiple of {per}",
                indices.len()
            ),
        ));
    }
    if let Some(bad) = indices.iter().find(|&&i| i < 0.0 || i >= vertices as f64) {
        return Err(idx_loc.error(
            field,
            format!(
                "index {bad} is out of range: expected 0 to {} (there are {vertices} vertices)",
                vertices as i64 - 1
            ),
        ));
    }
    Ok(indices.iter().map(|&i| i as u32).collect())
}

/// An error at parameter `name` unless its `count` values (when given) are one per vertex.
fn one_per_vertex(
    p: &Params,
    loc: &Loc,
    name: &str,
    what: &str,
    count: Option<usize>,
    vertices: usize,
) -> Result<(), SceneError> {
    match count {
        Some(n) if n != vertices => {
            let l = p.get(name).map_or(loc.clone(), |q| q.loc.clone());
            Err(l.error(
                "Directive \"Shape\"",
                format!("{n} {what} for {vertices} vertices: expected one per vertex"),
            ))
        }
        _ => Ok(()),
    }
}

fn det3(m: &DMat4) -> f64 {
    DMat3::from_mat4(*m).determinant()
}

fn to_vec3(p: DVec3) -> Vec3 {
    p.as_vec3()
}

fn dvec(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

impl Loader {
    fn new(base_dir: PathBuf) -> Loader {
        let mut scene = Scene::new();
        let default = scene.add_material(
            "pbrt default (diffuse 0.5)",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::splat(0.5)),
            },
        );
        let render = RenderSettings {
            spp: 16,
            integrator: Integrator::Path,
            trace: glint_core::integrator::TraceSettings {
                // pbrt-v4's default: volpath, maxdepth 5 (bounces) = 6 segments.
                max_depth: 6,
                ..Default::default()
            },
            ..Default::default()
        };
        Loader {
            base_dir,
            scene,
            warnings: Vec::new(),
            warn_counts: HashMap::new(),
            warn_order: Vec::new(),
            include_stack: Vec::new(),
            includes: 0,
            width: 1280,
            height: 720,
            render,
            camera: None,
            world: None,
            gs: GState {
                ctm: DMat4::IDENTITY,
                active: Active::All,
                reverse: false,
                material: Mat::Id(default),
                area: None,
            },
            stack: Vec::new(),
            named_coords: HashMap::new(),
            named_materials: HashMap::new(),
            color_textures: HashMap::new(),
            float_textures: HashMap::new(),
            images: ImageCache::new(),
            sqrt_images: HashMap::new(),
            env_map: None,
            objects: HashMap::new(),
            current_object: None,
            sky: None,
            coated_warned: false,
            shape_count: 0,
            pass: Pass::Start,
            moves: false,
            transform_times: (0.0, 1.0),
            shutter: (0.0, 1.0),
        }
    }

    fn warn(&mut self, loc: &Loc, directive: &str, message: &str) {
        let key = format!("Directive \"{directive}\": {message}");
        let n = self.warn_counts.entry(key.clone()).or_insert(0);
        *n += 1;
        if *n == 1 {
            self.warn_order.push(key);
        }
        if *n <= WARN_REPEAT {
            self.warnings.push(loc.warning(directive, message));
        }
    }

    /// At the end of the files every AttributeBegin and ObjectBegin must be closed: pbrt-v4
    /// stops there ("Missing end to AttributeBegin"). The innermost open one is named (the
    /// block that most likely lacks its end). pbrt-v4 does not check TransformBegin, which
    /// it deprecates, and neither does glint.
    fn check_blocks_closed(&self) -> Result<(), SceneError> {
        let open: Vec<_> = self.stack.iter().filter(|(_, b, _)| *b != Block::Transform).collect();
        let Some((_, block, at)) = open.last() else {
            return Ok(());
        };
        let others = match open.len() - 1 {
            0 => String::new(),
            1 => " (and 1 block around it)".to_string(),
            n => format!(" (and {n} blocks around it)"),
        };
        Err(at.error(
            &format!("Directive \"{}\"", block.begin()),
            format!(
                "the {} at line {} is never closed: expected a matching {} before the end of the file{others}",
                block.begin(),
                at.line,
                block.end()
            ),
        ))
    }

    fn finish(mut self) -> Result<SceneFile, SceneError> {
        self.check_blocks_closed()?;
        for key in std::mem::take(&mut self.warn_order) {
            let n = self.warn_counts[&key];
            if n > WARN_REPEAT {
                self.warnings
                    .push(format!("({} more warnings like: {key})", n - WARN_REPEAT));
            }
        }
        if self.world.is_none() {
            // A file without WorldBegin: still build the camera from its options.
            self.world = Some(self.world_reflection());
        }
        if let Some(env) = self.env_map.take() {
            self.scene.sky = Sky::Map(env);
        } else if let Some(sky) = self.sky {
            self.scene.sky = Sky::Constant(sky);
        }
        let camera = self.make_camera()?;
        Ok(SceneFile {
            scene: self.scene,
            camera,
            cameras: vec![crate::cameras::NamedCamera::new("camera", camera)],
            render: self.render,
            tonemap: ToneMap::default(),
            exposure: 0.0,
            denoise: false,
            warnings: self.warnings,
            animation: self.moves.then_some(crate::scene::Animation {
                start: self.transform_times.0 as f32,
                end: self.transform_times.1 as f32,
                fps: None,
                animated: 1,
                time: self.transform_times.0 as f32,
                shutter: Some((self.shutter.0 as f32, self.shutter.1 as f32)),
                // Filled in by `parse_pass`, which holds the source.
                source: crate::scene::AnimSource::Still,
            }),
        })
    }

    /// The camera's (eye, forward, up, right) in pbrt's world.
    fn camera_frame(&self) -> (DVec3, DVec3, DVec3, DVec3) {
        let m = self.camera.as_ref().map_or(DMat4::IDENTITY, |c| c.camera_to_world);
        (
            m.transform_point3(DVec3::ZERO),
            m.transform_vector3(DVec3::Z),
            m.transform_vector3(DVec3::Y),
            m.transform_vector3(DVec3::X),
        )
    }

    /// The reflection that makes glint's right-handed camera see pbrt's image (identity when
    /// the camera transform already flips handedness, as Bitterli's exports do).
    fn world_reflection(&self) -> DMat4 {
        let (eye, f, u, r) = self.camera_frame();
        let n = f.cross(u);
        if !(n.is_finite() && n.length() > 0.0) || n.dot(r) >= 0.0 {
            return DMat4::IDENTITY;
        }
        let n = n.normalize();
        let lin = DMat3::IDENTITY - 2.0 * DMat3::from_cols(n * n.x, n * n.y, n * n.z);
        let t = 2.0 * n * n.dot(eye);
        DMat4::from_cols(
            lin.x_axis.extend(0.0),
            lin.y_axis.extend(0.0),
            lin.z_axis.extend(0.0),
            t.extend(1.0),
        )
    }

    fn make_camera(&self) -> Result<Camera, SceneError> {
        let (eye, f, u, _) = self.camera_frame();
        let fov = self.camera.as_ref().map_or(90.0, |c| c.fov);
        let loc = self.camera.as_ref().map_or(
            Loc {
                file: String::new(),
                line: 0,
                col: 0,
            },
            |c| c.loc.clone(),
        );
        let vfov = vertical_fov(fov, self.width, self.height);
        let f = f.normalize_or_zero();
        Camera::new(
            to_vec3(eye),
            to_vec3(eye + f),
            to_vec3(u),
            vfov as f32,
            self.width,
            self.height,
        )
        .map_err(|e| {
            loc.error(
                "Directive \"Camera\"",
                format!("the camera transform cannot be used: {e}"),
            )
        })
    }

    /// Runs the directives of one file.
    fn run(&mut self, file: &str, src: &str, dir: &Path) -> Result<(), SceneError> {
        let toks = lexer::tokenize(src).map_err(|(line, column, message)| SceneError {
            file: file.to_string(),
            line,
            column,
            field: String::new(),
            message,
        })?;
        let mut c = Cursor {
            toks: &toks,
            i: 0,
            file,
        };
        while let Some(t) = c.next() {
            let loc = c.loc_of(t);
            let Tok::Word(name) = &t.tok else {
                return Err(loc.error(
                    "",
                    format!("expected a directive (like Shape or WorldBegin), found {}", t.tok),
                ));
            };
            self.directive(name, loc, &mut c, dir)?;
        }
        Ok(())
    }

    /// One directive, by what it is about: the transformation matrix, blocks of state, the
    /// rendering options, or what is in the scene.
    fn directive(&mut self, name: &str, loc: Loc, c: &mut Cursor, dir: &Path) -> Result<(), SceneError> {
        let handled = self.transform_directive(name, &loc, c)?
            || self.block_directive(name, &loc, c)?
            || self.option_directive(name, &loc, c)?
            || self.scene_directive(name, &loc, c, dir)?;
        if handled {
            return Ok(());
        }
        Err(loc.error(
            "",
            format!("unknown directive `{name}`: expected a pbrt-v4 directive (Shape, Material, LightSource, ...)"),
        ))
    }

    /// Identity, Translate, Rotate, LookAt, CoordinateSystem, ...: the current transformation
    /// matrix (CTM) and orientation. Returns false for another directive.
    fn transform_directive(&mut self, name: &str, loc: &Loc, c: &mut Cursor) -> Result<bool, SceneError> {
        // Under `ActiveTransform StartTime` (or `EndTime`) a transform changes one CTM only:
        // a pass that keeps the other reads it and restores its CTM.
        let before = self.gs.ctm;
        let handled = self.transform_op(name, loc, c)?;
        let kept = matches!(
            (self.gs.active, self.pass),
            (Active::All, _) | (Active::Start, Pass::Start) | (Active::End, Pass::End)
        );
        if handled && self.gs.active != Active::All && self.gs.ctm != before {
            self.moves = true;
        }
        if !kept {
            self.gs.ctm = before;
        }
        Ok(handled)
    }

    fn transform_op(&mut self, name: &str, loc: &Loc, c: &mut Cursor) -> Result<bool, SceneError> {
        match name {
            "Identity" => self.gs.ctm = DMat4::IDENTITY,
            "Translate" => {
                let v = c.nums(3, name, loc)?;
                self.gs.ctm *= DMat4::from_translation(DVec3::new(v[0], v[1], v[2]));
            }
            "Scale" => {
                let v = c.nums(3, name, loc)?;
                self.gs.ctm *= DMat4::from_scale(DVec3::new(v[0], v[1], v[2]));
            }
            "Rotate" => {
                let v = c.nums(4, name, loc)?;
                let axis = DVec3::new(v[1], v[2], v[3]);
                match axis.try_normalize() {
                    Some(a) => self.gs.ctm *= DMat4::from_axis_angle(a, v[0].to_radians()),
                    None => self.warn(loc, name, "the rotation axis is zero; the rotation is ignored"),
                }
            }
            "LookAt" => {
                let v = c.nums(9, name, loc)?;
                match look_at(
                    dvec([v[0], v[1], v[2]]),
                    dvec([v[3], v[4], v[5]]),
                    dvec([v[6], v[7], v[8]]),
                ) {
                    Some(m) => self.gs.ctm *= m,
                    None => self.warn(
                        loc,
                        name,
                        "the eye equals the look-at point or the up vector is parallel to the view; ignored",
                    ),
                }
            }
            "Transform" | "ConcatTransform" => {
                let v = c.nums(16, name, loc)?;
                let mut a = [0.0; 16];
                a.copy_from_slice(&v);
                // pbrt lists the matrix column by column (the transpose of its rows).
                let m = DMat4::from_cols_array(&a);
                if name == "Transform" {
                    self.gs.ctm = m;
                } else {
                    self.gs.ctm *= m;
                }
            }
            "CoordinateSystem" => {
                let n = c.string(name, loc)?;
                self.named_coords.insert(n, self.gs.ctm);
            }
            "CoordSysTransform" => {
                let n = c.string(name, loc)?;
                match self.named_coords.get(&n) {
                    Some(m) => self.gs.ctm = *m,
                    None => self.warn(
                        loc,
                        name,
                        &format!("no coordinate system named \"{n}\"; the transform is unchanged"),
                    ),
                }
            }
            "TransformTimes" => {
                let v = c.nums(2, name, loc)?;
                if !(v[0].is_finite() && v[1].is_finite() && v[0] <= v[1]) {
                    return Err(loc.error(
                        &format!("Directive \"{name}\""),
                        format!(
                            "expected a start time and an end time, start <= end, found {} {}",
                            v[0], v[1]
                        ),
                    ));
                }
                self.transform_times = (v[0], v[1]);
            }
            "ActiveTransform" => {
                let w = c.word(name, loc)?;
                // pbrt-v4 keeps a start and an end CTM and applies transforms to the active
                // ones; each pass of glint's loader keeps one of them.
                self.gs.active = match w.as_str() {
                    "All" => Active::All,
                    "StartTime" => Active::Start,
                    "EndTime" => Active::End,
                    _ => {
                        return Err(loc.error(
                            &format!("Directive \"{name}\""),
                            format!("expected StartTime, EndTime or All, found `{w}`"),
                        ))
                    }
                };
            }
            "ReverseOrientation" => self.gs.reverse = !self.gs.reverse,
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// WorldBegin and the blocks that save and restore the graphics state (AttributeBegin,
    /// TransformBegin, ObjectBegin and their ends). Returns false for another directive.
    fn block_directive(&mut self, name: &str, loc: &Loc, c: &mut Cursor) -> Result<bool, SceneError> {
        match name {
            "WorldBegin" => {
                if self.world.is_some() {
                    self.warn(loc, name, "a second WorldBegin; ignored");
                } else {
                    self.world = Some(self.world_reflection());
                }
                self.gs.ctm = DMat4::IDENTITY;
                self.named_coords.insert("world".into(), DMat4::IDENTITY);
            }
            "WorldEnd" => {}
            "AttributeBegin" | "TransformBegin" => {
                if self.stack.len() >= MAX_ATTRIBUTE_DEPTH {
                    return Err(loc.error(
                        &format!("Directive \"{name}\""),
                        format!("more than {MAX_ATTRIBUTE_DEPTH} nested blocks"),
                    ));
                }
                let block = if name == "AttributeBegin" {
                    Block::Attribute
                } else {
                    Block::Transform
                };
                self.stack.push((self.gs.clone(), block, loc.clone()));
            }
            "AttributeEnd" | "TransformEnd" => {
                let want = if name == "AttributeEnd" {
                    Block::Attribute
                } else {
                    Block::Transform
                };
                match self.stack.last() {
                    Some((_, b, _)) if *b == want => {
                        let (gs, _, _) = self.stack.pop().expect("checked");
                        if want == Block::Attribute {
                            self.gs = gs;
                        } else {
                            self.gs.ctm = gs.ctm;
                        }
                    }
                    // pbrt-v4 reports a stray end ("Unmatched AttributeEnd encountered.
                    // Ignoring it.") and goes on.
                    open => {
                        let inner = open.map_or(String::new(), |(_, b, at)| {
                            format!(
                                " (the innermost open block is the {} at {}:{})",
                                b.begin(),
                                at.file,
                                at.line
                            )
                        });
                        self.warn(loc, name, &format!("no matching {}{inner}; ignored", want.begin()));
                    }
                }
            }
            "ObjectBegin" => {
                let n = c.string(name, loc)?;
                if self.current_object.is_some() {
                    return Err(loc.error(
                        &format!("Directive \"{name}\""),
                        "ObjectBegin inside another ObjectBegin: expected ObjectEnd first",
                    ));
                }
                self.require_world(name, loc)?;
                self.stack.push((self.gs.clone(), Block::Object, loc.clone()));
                self.current_object = Some((n, Vec::new()));
            }
            "ObjectEnd" => match self.stack.last() {
                Some((_, Block::Object, _)) => {
                    let (gs, _, _) = self.stack.pop().expect("checked");
                    self.gs = gs;
                    if let Some((n, shapes)) = self.current_object.take() {
                        self.objects.insert(n, shapes);
                    }
                }
                _ => self.warn(loc, name, "no matching ObjectBegin; ignored"),
            },
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// Camera, Film, Sampler, Integrator, PixelFilter and the options glint reads and ignores.
    /// Returns false for another directive.
    fn option_directive(&mut self, name: &str, loc: &Loc, c: &mut Cursor) -> Result<bool, SceneError> {
        // The directives of one type and a parameter list that glint reads.
        type Read = fn(&mut Loader, &str, &Params, &Loc) -> Result<(), SceneError>;
        let read: Option<Read> = match name {
            "Camera" => Some(|b, ty, p, loc| b.camera_directive(ty, p, loc.clone())),
            "Film" => Some(Self::film),
            "Sampler" => Some(Self::sampler),
            "Integrator" => Some(Self::integrator),
            "PixelFilter" => Some(Self::pixel_filter),
            _ => None,
        };
        if let Some(read) = read {
            let ty = c.string(name, loc)?;
            let p = c.params(name)?;
            read(self, &ty, &p, loc)?;
            self.unused(&p, loc);
            return Ok(true);
        }
        match name {
            "Accelerator" | "MakeNamedMedium" => {
                let ty = c.string(name, loc)?;
                let p = c.params(name)?;
                p.list.iter().for_each(|q| q.used.set(true));
                let what = match name {
                    "Accelerator" => "glint always builds its own BVH",
                    _ => "participating media are not supported; the medium is ignored",
                };
                self.warn(loc, name, &format!("\"{ty}\" is not supported: {what}"));
            }
            "ColorSpace" => {
                let n = c.string(name, loc)?;
                if n != "srgb" {
                    self.warn(
                        loc,
                        name,
                        &format!("colour space \"{n}\" is not supported; glint uses linear sRGB"),
                    );
                }
            }
            "Option" => {
                let p = c.params(name)?;
                for q in &p.list {
                    q.used.set(true);
                    self.warn(
                        &q.loc,
                        name,
                        &format!("option \"{}\" is not supported; ignored", q.name),
                    );
                }
            }
            "MediumInterface" => {
                c.string(name, loc)?;
                if matches!(c.peek().map(|t| &t.tok), Some(Tok::Str(_))) {
                    c.string(name, loc)?;
                }
                self.warn(loc, name, "participating media are not supported; ignored");
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    /// PixelFilter: box, gaussian, mitchell and triangle; any other (or invalid parameters)
    /// warns and keeps the box filter.
    fn pixel_filter(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let radius = |default: f64| -> Result<f32, SceneError> {
            let x = p.float("xradius", default)?;
            let y = p.float("yradius", default)?;
            Ok(x.max(y) as f32)
        };
        let filter = match ty {
            "box" => Some(Filter::Box { radius: radius(0.5)? }),
            "gaussian" => Some(Filter::Gaussian {
                radius: radius(1.5)?,
                sigma: p.float("sigma", 0.5)? as f32,
            }),
            "mitchell" => Some(Filter::Mitchell {
                radius: radius(2.0)?,
                b: p.float("B", 1.0 / 3.0)? as f32,
                c: p.float("C", 1.0 / 3.0)? as f32,
            }),
            "triangle" => Some(Filter::Triangle { radius: radius(2.0)? }),
            _ => None,
        };
        match filter.filter(|f| f.validate().is_ok()) {
            Some(f) => {
                if p.float("xradius", 0.0)? != p.float("yradius", 0.0)? {
                    self.warn(
                        loc,
                        "PixelFilter",
                        "different x and y radii: glint uses the larger for both",
                    );
                }
                self.render.filter = f;
            }
            None => {
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    "PixelFilter",
                    &format!("\"{ty}\" is not supported (or its parameters are invalid): glint uses a box filter"),
                );
            }
        }
        Ok(())
    }

    /// Shapes, materials, textures, lights, object instances and included files: what the
    /// scene holds. Returns false for another directive.
    fn scene_directive(&mut self, name: &str, loc: &Loc, c: &mut Cursor, dir: &Path) -> Result<bool, SceneError> {
        match name {
            "Shape" => {
                let ty = c.string(name, loc)?;
                let p = c.params(name)?;
                self.require_world(name, loc)?;
                self.shape(&ty, &p, loc)?;
                self.unused(&p, loc);
            }
            "Material" => {
                let ty = c.string(name, loc)?;
                let p = c.params(name)?;
                let m = self.material(&ty, &p, loc, name, &format!("{ty} material at line {}", loc.line))?;
                self.gs.material = m;
                self.unused(&p, loc);
            }
            "MakeNamedMaterial" => {
                let n = c.string(name, loc)?;
                let p = c.params(name)?;
                let field = format!("Directive \"{name}\"");
                let ty = p
                    .string("type")?
                    .ok_or_else(|| loc.error(&field, format!("material \"{n}\" has no \"string type\" parameter")))?;
                let m = self.material(&ty, &p, loc, name, &n)?;
                self.named_materials.insert(n, m);
                self.unused(&p, loc);
            }
            "NamedMaterial" => {
                let n = c.string(name, loc)?;
                match self.named_materials.get(&n) {
                    Some(m) => self.gs.material = *m,
                    None => {
                        return Err(loc.error(
                            &format!("Directive \"{name}\""),
                            format!(
                                "unknown named material \"{n}\": expected a name defined by MakeNamedMaterial before"
                            ),
                        ))
                    }
                }
            }
            "Texture" => {
                let n = c.string(name, loc)?;
                let ty = c.string(name, loc)?;
                let class = c.string(name, loc)?;
                let p = c.params(name)?;
                self.texture(&n, &ty, &class, &p, loc)?;
                self.unused(&p, loc);
            }
            "LightSource" => {
                let ty = c.string(name, loc)?;
                let p = c.params(name)?;
                self.require_world(name, loc)?;
                self.light(&ty, &p, loc)?;
                self.unused(&p, loc);
            }
            "AreaLightSource" => {
                let ty = c.string(name, loc)?;
                let p = c.params(name)?;
                self.area_light(&ty, &p, loc)?;
                self.unused(&p, loc);
            }
            "Attribute" => {
                c.string(name, loc)?;
                let p = c.params(name)?;
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(loc, name, "shared attributes are not supported; ignored");
            }
            "ObjectInstance" => {
                let n = c.string(name, loc)?;
                self.object_instance(&n, loc)?;
            }
            "Include" | "Import" => {
                let n = c.string(name, loc)?;
                self.include(&n, loc, dir, name)?;
            }
            _ => return Ok(false),
        }
        Ok(true)
    }

    fn require_world(&self, name: &str, loc: &Loc) -> Result<(), SceneError> {
        if self.world.is_none() {
            return Err(loc.error(
                &format!("Directive \"{name}\""),
                "only allowed after WorldBegin (the scene's options come first)",
            ));
        }
        Ok(())
    }

    fn unused(&mut self, p: &Params, loc: &Loc) {
        let _ = loc;
        let unused: Vec<(Loc, String)> = p
            .unused()
            .map(|q| {
                (
                    q.loc.clone(),
                    format!("parameter \"{} {}\" is not supported; ignored", q.ty, q.name),
                )
            })
            .collect();
        for (l, m) in unused {
            self.warn(&l, &p.directive, &m);
        }
    }

    fn include(&mut self, name: &str, loc: &Loc, dir: &Path, directive: &str) -> Result<(), SceneError> {
        let field = format!("Directive \"{directive}\"");
        let path = self.resolve(name, dir);
        if self.include_stack.len() >= MAX_INCLUDE_DEPTH {
            return Err(loc.error(&field, format!("more than {MAX_INCLUDE_DEPTH} nested includes")));
        }
        if self.includes >= MAX_INCLUDES {
            return Err(loc.error(&field, format!("more than {MAX_INCLUDES} included files in all")));
        }
        let canon = path.canonicalize().unwrap_or_else(|_| path.clone());
        if self.include_stack.contains(&canon) {
            return Err(loc.error(
                &field,
                format!("include cycle: \"{}\" is already being read", path.display()),
            ));
        }
        let source = std::fs::read_to_string(&path).map_err(|e| {
            loc.error(
                &field,
                format!("cannot read the included file \"{}\": {e}", path.display()),
            )
        })?;
        self.includes += 1;
        self.include_stack.push(canon);
        let sub_dir = path.parent().map_or_else(|| dir.to_path_buf(), Path::to_path_buf);
        let r = self.run(&path.display().to_string(), &source, &sub_dir);
        self.include_stack.pop();
        r
    }

    /// pbrt-v4 resolves relative names against the main file's directory; the including
    /// file's directory is tried next.
    fn resolve(&self, name: &str, dir: &Path) -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.to_path_buf();
        }
        let main = self.base_dir.join(p);
        if main.exists() {
            return main;
        }
        let local = dir.join(p);
        if local.exists() {
            local
        } else {
            main
        }
    }

    fn camera_directive(&mut self, ty: &str, p: &Params, loc: Loc) -> Result<(), SceneError> {
        if self.world.is_some() {
            self.warn(&loc, "Camera", "Camera after WorldBegin; ignored");
            p.list.iter().for_each(|q| q.used.set(true));
            return Ok(());
        }
        if ty != "perspective" {
            self.warn(
                &loc,
                "Camera",
                &format!("camera \"{ty}\" is not supported; glint uses a perspective (pinhole) camera"),
            );
        }
        let fov = p.float("fov", 90.0)?;
        if !(fov > 0.0 && fov < 180.0) {
            let l = p.get("fov").map_or(loc.clone(), |q| q.loc.clone());
            return Err(l.error(
                "Directive \"Camera\"",
                format!("\"float fov\" must be in (0, 180) degrees, found {fov}"),
            ));
        }
        if p.float("lensradius", 0.0)? > 0.0 {
            let l = p.get("lensradius").map_or(loc.clone(), |q| q.loc.clone());
            self.warn(
                &l,
                "Camera",
                "depth of field (lensradius) is not supported; glint renders a pinhole camera",
            );
        }
        p.ignore("focaldistance");
        let (open, close) = (p.float("shutteropen", 0.0)?, p.float("shutterclose", 1.0)?);
        if !(open.is_finite() && close.is_finite() && open <= close) {
            let l = p.get("shutterclose").map_or(loc.clone(), |q| q.loc.clone());
            return Err(l.error(
                "Directive \"Camera\"",
                format!("the shutter opens at {open} after it closes at {close}: expected shutteropen <= shutterclose"),
            ));
        }
        self.shutter = (open, close);
        let camera_from_world = self.gs.ctm;
        let camera_to_world = camera_from_world.inverse();
        if !camera_to_world.is_finite() || det3(&camera_from_world) == 0.0 {
            return Err(loc.error("Directive \"Camera\"", "the current transform is not invertible"));
        }
        self.named_coords.insert("camera".into(), camera_to_world);
        self.camera = Some(CameraDef {
            camera_to_world,
            fov,
            loc,
        });
        Ok(())
    }

    fn film(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        if ty != "rgb" {
            self.warn(
                loc,
                "Film",
                &format!("film \"{ty}\" is not supported; glint writes an RGB image"),
            );
        }
        let field = "Directive \"Film\"";
        let w = p.int("xresolution", 1280)?;
        let h = p.int("yresolution", 720)?;
        if !(1..=MAX_IMAGE_SIDE).contains(&w) || !(1..=MAX_IMAGE_SIDE).contains(&h) || w * h > MAX_PIXELS {
            return Err(loc.error(
                field,
                format!(
                    "image size {w} x {h}: expected 1 to {MAX_IMAGE_SIDE} per side and at most {MAX_PIXELS} pixels"
                ),
            ));
        }
        self.width = w as u32;
        self.height = h as u32;
        p.ignore("filename");
        Ok(())
    }

    fn sampler(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let spp = if ty == "stratified" {
            p.int("xsamples", 4)?.saturating_mul(p.int("ysamples", 4)?)
        } else {
            p.int("pixelsamples", 16)?
        };
        if !matches!(ty, "sobol" | "zsobol" | "independent" | "halton" | "stratified") {
            self.warn(
                loc,
                "Sampler",
                &format!("sampler \"{ty}\" is not supported; glint uses its own sampler"),
            );
        }
        if !(1..=MAX_SPP).contains(&spp) {
            return Err(loc.error(
                "Directive \"Sampler\"",
                format!("{spp} samples per pixel: expected 1 to {MAX_SPP}"),
            ));
        }
        self.render.spp = spp as u32;
        let seed = p.int("seed", 0)?;
        self.render.seed = seed.max(0) as u64;
        p.ignore("jitter");
        Ok(())
    }

    fn integrator(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        if !matches!(ty, "path" | "volpath") {
            self.warn(
                loc,
                "Integrator",
                &format!("integrator \"{ty}\" is not supported; glint uses its path tracer"),
            );
        }
        let depth = p.int("maxdepth", 5)?;
        if !(0..MAX_DEPTH).contains(&depth) {
            return Err(loc.error(
                "Directive \"Integrator\"",
                format!("\"integer maxdepth\" {depth}: expected 0 to {}", MAX_DEPTH - 1),
            ));
        }
        self.render.integrator = Integrator::Path;
        // pbrt counts bounces, glint counts path segments (the camera ray is the first).
        self.render.trace.max_depth = depth as u32 + 1;
        Ok(())
    }

    /// The world from the current object space: the world reflection times the CTM, or the
    /// CTM alone inside an object definition (the instance adds the reflection).
    fn world_from_object(&self) -> DMat4 {
        if self.current_object.is_some() {
            self.gs.ctm
        } else {
            self.world.unwrap_or(DMat4::IDENTITY) * self.gs.ctm
        }
    }

    fn shape(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        for unsupported in ["alpha", "emissionfilename"] {
            if let Some(q) = p.get(unsupported) {
                let l = q.loc.clone();
                self.warn(
                    &l,
                    "Shape",
                    &format!("\"{unsupported}\" is not supported; the shape is opaque"),
                );
            }
        }
        let mat = match self.gs.material {
            Mat::Interface => {
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    "Shape",
                    "the material is \"interface\" (a boundary between media, not a surface); the shape is left out",
                );
                return Ok(());
            }
            Mat::Id(id) => id,
        };
        match ty {
            "sphere" => self.sphere(p, loc, mat),
            "trianglemesh" | "bilinearmesh" | "loopsubdiv" => self.triangle_mesh(ty, p, loc),
            "plymesh" => self.ply_mesh(p, loc),
            _ => {
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    "Shape",
                    &format!("shape \"{ty}\" is not supported; it is left out"),
                );
                Ok(())
            }
        }
    }

    /// A whole sphere of "radius" (partial spheres warn), an instance when the transform
    /// does not keep it round.
    fn sphere(&mut self, p: &Params, loc: &Loc, mat: MaterialId) -> Result<(), SceneError> {
        let r = p.float("radius", 1.0)?;
        let zmin = p.float("zmin", -r)?;
        let zmax = p.float("zmax", r)?;
        let phimax = p.float("phimax", 360.0)?;
        if zmin > -r || zmax < r || phimax < 360.0 {
            self.warn(
                loc,
                "Shape",
                "partial spheres (zmin, zmax, phimax) are not supported; glint renders the whole sphere",
            );
        }
        if !(r > 0.0 && r.is_finite()) {
            self.warn(
                loc,
                "Shape",
                &format!("sphere radius {r} is not positive; the sphere is left out"),
            );
            return Ok(());
        }
        if self.gs.reverse && self.gs.area.is_some() {
            self.warn(
                loc,
                "Shape",
                "an inward-emitting sphere (ReverseOrientation) is not supported; it emits outwards",
            );
        }
        let m = self.world_from_object();
        let Some(shape) = sphere_shape(&m, r) else {
            self.warn(
                loc,
                "Shape",
                "the transform is not invertible or not affine; the sphere is left out",
            );
            return Ok(());
        };
        let area = match &shape {
            Shape::Sphere(s) => 4.0 * std::f64::consts::PI * (s.radius as f64).powi(2),
            _ => {
                let s = DMat3::from_mat4(m).determinant().abs().cbrt();
                4.0 * std::f64::consts::PI * (r * s).powi(2)
            }
        };
        self.place(shape, mat, area, loc, "sphere");
        Ok(())
    }

    /// trianglemesh, bilinearmesh (each quad as two triangles) and loopsubdiv (its control
    /// mesh), from "P", "indices" and the optional per-vertex "N" and "uv".
    fn triangle_mesh(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let field = "Directive \"Shape\"";
        let per = if ty == "bilinearmesh" { 4 } else { 3 };
        let pos = p
            .triples("P", &["point3", "point"])?
            .ok_or_else(|| loc.error(field, format!("a {ty} needs \"point3 P\"")))?;
        let idx = mesh_indices(ty, per, pos.len(), p, loc)?;
        let (normals, uvs) = if ty == "loopsubdiv" {
            p.ignore("levels");
            self.warn(
                loc,
                "Shape",
                "loop subdivision is not supported; glint renders the control mesh",
            );
            (None, None)
        } else {
            let n = p.triples("N", &["normal", "normal3"])?;
            let uv = p.pairs("uv", &["point2", "float"])?;
            one_per_vertex(p, loc, "N", "normals", n.as_ref().map(Vec::len), pos.len())?;
            one_per_vertex(p, loc, "uv", "uvs", uv.as_ref().map(Vec::len), pos.len())?;
            (n, uv)
        };
        for unsupported in ["S", "faceIndices"] {
            p.ignore(unsupported);
        }
        let tris: Vec<[u32; 3]> = if per == 4 {
            idx.chunks_exact(4)
                .flat_map(|q| [[q[0], q[1], q[3]], [q[0], q[3], q[2]]])
                .collect()
        } else {
            idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
        };
        let pos: Vec<DVec3> = pos.into_iter().map(dvec).collect();
        let normals = normals.map(|n| n.into_iter().map(dvec).collect());
        let uvs = uvs.map(|v| v.into_iter().map(|[u, v]| Vec2::new(u as f32, v as f32)).collect());
        self.mesh(pos, tris, normals, uvs, loc, ty)
    }

    /// A plymesh: the PLY file "filename", relative to the main file's folder.
    fn ply_mesh(&mut self, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let field = "Directive \"Shape\"";
        for unsupported in ["displacement", "edgelength"] {
            if let Some(q) = p.get(unsupported) {
                let l = q.loc.clone();
                self.warn(&l, "Shape", &format!("\"{unsupported}\" is not supported; ignored"));
            }
        }
        let name = p
            .string("filename")?
            .ok_or_else(|| loc.error(field, "a plymesh needs \"string filename\""))?;
        let path = self.resolve(&name, &self.base_dir.clone());
        if !path.is_file() {
            let l = p.get("filename").map_or(loc.clone(), |q| q.loc.clone());
            return Err(l.error(
                field,
                format!("cannot read the PLY file \"{}\": no such file", path.display()),
            ));
        }
        let data = crate::ply::read_ply(&path)?;
        let pos = data.positions.iter().map(|v| v.as_dvec3()).collect();
        let normals = data.normals.map(|n| n.iter().map(|v| v.as_dvec3()).collect());
        self.mesh(pos, data.triangles, normals, data.uvs, loc, "plymesh")
    }

    /// Places a triangle mesh given in object space (see the module notes on winding).
    fn mesh(
        &mut self,
        pos: Vec<DVec3>,
        mut tris: Vec<[u32; 3]>,
        normals: Option<Vec<DVec3>>,
        uvs: Option<Vec<Vec2>>,
        loc: &Loc,
        kind: &str,
    ) -> Result<(), SceneError> {
        let m = self.world_from_object();
        let lin = DMat3::from_mat4(m);
        let det = lin.determinant();
        let affine = m.row(3).abs_diff_eq(glam::DVec4::W, 1e-12);
        if !(det.is_finite() && det != 0.0 && affine && m.is_finite()) {
            self.warn(
                loc,
                "Shape",
                "the transform is not invertible or not affine; the shape is left out",
            );
            return Ok(());
        }
        let wpos: Vec<DVec3> = pos.iter().map(|&q| m.transform_point3(q)).collect();
        let normal_matrix = lin.inverse().transpose();
        let wn: Option<Vec<DVec3>> = normals.map(|n| n.iter().map(|&v| normal_matrix * v).collect());
        let flip_all = self.gs.reverse ^ (det < 0.0);
        let at = |v: &Vec<DVec3>, i: u32| v.get(i as usize).copied().unwrap_or(DVec3::ZERO);
        for t in tris.iter_mut() {
            let g = (at(&wpos, t[1]) - at(&wpos, t[0])).cross(at(&wpos, t[2]) - at(&wpos, t[0]));
            let flip = match &wn {
                // pbrt-v4 turns the geometric normal to the side of the shading normals.
                Some(n) => g.dot(at(n, t[0]) + at(n, t[1]) + at(n, t[2])) < 0.0,
                None => flip_all,
            };
            if flip {
                t.swap(1, 2);
            }
        }
        let area: f64 = tris
            .iter()
            .map(|t| {
                0.5 * (at(&wpos, t[1]) - at(&wpos, t[0]))
                    .cross(at(&wpos, t[2]) - at(&wpos, t[0]))
                    .length()
            })
            .filter(|a| a.is_finite())
            .sum();
        let positions: Vec<Vec3> = wpos.into_iter().map(to_vec3).collect();
        let normals = wn.map(|n| n.into_iter().map(to_vec3).collect());
        let (mesh, report) =
            Mesh::new(positions, tris, normals, uvs).map_err(|e| loc.error("Directive \"Shape\"", e.to_string()))?;
        if report.skipped() > 0 {
            self.warn(loc, "Shape", &format!("{kind}: {report}"));
        }
        if mesh.triangle_count() == 0 {
            self.warn(
                loc,
                "Shape",
                &format!("the {kind} has no triangles that can be rendered; it is left out"),
            );
            return Ok(());
        }
        let mat = match self.gs.material {
            Mat::Id(id) => id,
            Mat::Interface => return Ok(()),
        };
        self.place(Shape::Mesh(Arc::new(mesh)), mat, area, loc, kind);
        Ok(())
    }

    /// Adds a world-space shape (or keeps it for an object definition), with the current
    /// area light.
    fn place(&mut self, shape: Shape, mat: MaterialId, area: f64, loc: &Loc, kind: &str) {
        self.shape_count += 1;
        if let Some((_, shapes)) = &mut self.current_object {
            shapes.push((shape, mat));
            if self.gs.area.is_some() {
                self.warn(
                    loc,
                    "Shape",
                    "area lights in object definitions are not supported; the instances do not emit",
                );
            }
            return;
        }
        let name = format!("{kind} {}:{}", loc.line, loc.col);
        let id = self.scene.add_object(name, shape, mat);
        if let Some(a) = self.gs.area.clone() {
            let mut radiance = a.radiance;
            if let Some(power) = a.power {
                let k_e = (if a.two_sided { 2.0 } else { 1.0 }) * area * std::f64::consts::PI;
                if k_e > 0.0 {
                    radiance *= (power / k_e) as f32;
                }
            }
            if self.scene.add_emitter(id, radiance, a.two_sided).is_none() {
                self.warn(
                    loc,
                    "AreaLightSource",
                    "glint cannot make this shape an area light; it does not emit",
                );
            }
        }
    }

    fn object_instance(&mut self, name: &str, loc: &Loc) -> Result<(), SceneError> {
        let field = "Directive \"ObjectInstance\"";
        self.require_world("ObjectInstance", loc)?;
        if self.current_object.is_some() {
            return Err(loc.error(field, "ObjectInstance inside ObjectBegin: expected ObjectEnd first"));
        }
        let Some(shapes) = self.objects.get(name).cloned() else {
            return Err(loc.error(
                field,
                format!("unknown object \"{name}\": expected a name defined by ObjectBegin before"),
            ));
        };
        let m = self.world_from_object();
        let affine = m.row(3).abs_diff_eq(glam::DVec4::W, 1e-12);
        let a = Affine3A::from_mat4(m.as_mat4());
        for (k, (shape, mat)) in shapes.into_iter().enumerate() {
            let placed = if m == DMat4::IDENTITY {
                Some(shape)
            } else if affine {
                Instance::new(shape, a).map(|i| Shape::Instance(Arc::new(i)))
            } else {
                None
            };
            match placed {
                Some(s) => {
                    self.scene
                        .add_object(format!("{name} #{k} {}:{}", loc.line, loc.col), s, mat);
                }
                None => {
                    self.warn(
                        loc,
                        "ObjectInstance",
                        "the transform is not invertible or not affine; the instance is left out",
                    );
                    break;
                }
            }
        }
        Ok(())
    }

    /// A colour parameter (rgb, spectrum, blackbody or texture).
    fn color(&mut self, p: &Params, name: &str, kind: Kind) -> Result<Option<Texture>, SceneError> {
        let Some(q) = p.get(name) else { return Ok(None) };
        let field = format!("Directive \"{}\"", p.directive);
        match q.ty.as_str() {
            "texture" => {
                let n = q
                    .strs()
                    .and_then(|v| v.first().map(|s| s.to_string()))
                    .unwrap_or_default();
                if let Some(t) = self.color_textures.get(&n) {
                    return Ok(Some(t.clone()));
                }
                if let Some(t) = self.float_textures.get(&n) {
                    return Ok(Some(t.clone()));
                }
                Err(q.loc.error(
                    &field,
                    format!("unknown texture \"{n}\": expected a name defined by Texture before"),
                ))
            }
            "rgb" | "color" | "spectrum" | "blackbody" | "float" => {
                let loc = q.loc.clone();
                let (v, warning) = spectrum_value(q, kind);
                if let Some(w) = warning {
                    self.warn(&loc, &p.directive, &w);
                }
                Ok(v.map(Texture::Constant))
            }
            _ => Err(q.loc.error(
                &field,
                format!(
                    "parameter \"{} {}\" has the wrong type: expected rgb, spectrum, blackbody or texture",
                    q.ty, q.name
                ),
            )),
        }
    }

    fn color_const(&mut self, p: &Params, name: &str, kind: Kind) -> Result<Option<Vec3>, SceneError> {
        Ok(match self.color(p, name, kind)? {
            None => None,
            Some(Texture::Constant(c)) => Some(c),
            Some(t) => {
                let l = p.get(name).map(|q| q.loc.clone()).unwrap_or_else(|| Loc {
                    file: String::new(),
                    line: 0,
                    col: 0,
                });
                let d = p.directive.clone();
                self.warn(
                    &l,
                    &d,
                    &format!("a texture for \"{name}\" is not supported here; its brightest value is used"),
                );
                Some(t.max_value())
            }
        })
    }

    /// A float parameter that may be a float texture, as a texture (a constant for numbers).
    fn float_texture(&mut self, p: &Params, name: &str, default: f64) -> Result<Texture, SceneError> {
        let Some(q) = p.get(name) else {
            return Ok(Texture::Constant(Vec3::splat(default as f32)));
        };
        if q.ty == "texture" {
            let n = q
                .strs()
                .and_then(|v| v.first().map(|s| s.to_string()))
                .unwrap_or_default();
            return match self.float_textures.get(&n) {
                Some(t) => Ok(t.clone()),
                None if self.color_textures.contains_key(&n) => {
                    Ok(Texture::Constant(Vec3::splat(self.color_textures[&n].max_value().x)))
                }
                None => Err(q.loc.error(
                    &format!("Directive \"{}\"", p.directive),
                    format!("unknown texture \"{n}\": expected a float texture defined by Texture before"),
                )),
            };
        }
        Ok(Texture::Constant(Vec3::splat(p.float(name, default)? as f32)))
    }

    /// A float parameter that may be a float texture, where glint takes one number: an image
    /// texture gives its mean, with a warning.
    fn float_tex(&mut self, p: &Params, name: &str, default: f64) -> Result<f64, SceneError> {
        match self.float_texture(p, name, default)? {
            Texture::Constant(c) => Ok(f64::from(c.x)),
            t => {
                let mean = scalar_mean(&t);
                let l = p.get(name).map_or_else(
                    || Loc {
                        file: String::new(),
                        line: 0,
                        col: 0,
                    },
                    |q| q.loc.clone(),
                );
                let d = p.directive.clone();
                self.warn(
                    &l,
                    &d,
                    &format!("an image texture for \"{name}\" is not supported here; glint uses its mean, {mean}"),
                );
                Ok(f64::from(mean))
            }
        }
    }

    /// A conductor's roughness as glint's alpha texture: an image texture for "roughness"
    /// (with isotropic u and v) stays an image, with pbrt's remapping alpha = sqrt(roughness)
    /// applied to its texels when "remaproughness" is on; anything else is a constant.
    fn roughness_texture(&mut self, p: &Params, loc: &Loc, directive: &str) -> Result<Texture, SceneError> {
        let textured = p.get("uroughness").is_none()
            && p.get("vroughness").is_none()
            && p.get("roughness").is_some_and(|q| q.ty == "texture");
        if textured {
            if let Texture::Image { image, factor, channel } = self.float_texture(p, "roughness", 0.0)? {
                if !p.bool("remaproughness", true)? {
                    return Ok(Texture::Image { image, factor, channel });
                }
                let key = Arc::as_ptr(&image) as usize;
                let remapped = match self.sqrt_images.get(&key) {
                    Some(r) => r.clone(),
                    None => {
                        let mut r = (*image).clone();
                        for t in &mut r.texels {
                            for c in t.iter_mut() {
                                *c = c.max(0.0).sqrt();
                            }
                        }
                        let r = Arc::new(r);
                        self.sqrt_images.insert(key, r.clone());
                        r
                    }
                };
                // sqrt(s x) = sqrt(s) sqrt(x); pbrt remaps the filtered value, glint filters the
                // remapped texels (the same at texel centres).
                return Ok(Texture::Image {
                    image: remapped,
                    factor: factor.max(Vec3::ZERO).powf(0.5),
                    channel,
                });
            }
        }
        Ok(Texture::Constant(Vec3::splat(self.roughness(p, loc, directive)?)))
    }

    /// GGX alpha from pbrt's roughness parameters.
    fn roughness(&mut self, p: &Params, loc: &Loc, directive: &str) -> Result<f32, SceneError> {
        let r = self.float_tex(p, "roughness", 0.0)?;
        let u = self.float_tex(p, "uroughness", r)?;
        let v = self.float_tex(p, "vroughness", r)?;
        let remap = p.bool("remaproughness", true)?;
        if (u - v).abs() > 1e-6 {
            self.warn(
                loc,
                directive,
                "anisotropic roughness is not supported; glint uses the mean of u and v",
            );
        }
        let x = (0.5 * (u + v)).max(0.0);
        // pbrt-v4's RoughnessToAlpha is sqrt(roughness).
        Ok(if remap { x.sqrt() } else { x } as f32)
    }

    fn material(&mut self, ty: &str, p: &Params, loc: &Loc, directive: &str, name: &str) -> Result<Mat, SceneError> {
        p.ignore("type");
        for unsupported in ["displacement", "normalmap"] {
            if let Some(q) = p.get(unsupported) {
                let l = q.loc.clone();
                self.warn(&l, directive, &format!("\"{unsupported}\" is not supported; ignored"));
            }
        }
        let grey = |x: f32| Texture::Constant(Vec3::splat(x));
        let m = match ty {
            "" | "none" | "interface" => return Ok(Mat::Interface),
            "diffuse" => Material::Diffuse {
                albedo: self.color(p, "reflectance", Kind::Reflectance)?.unwrap_or(grey(0.5)),
            },
            "conductor" => self.conductor_material(p, loc, directive)?,
            "dielectric" | "thindielectric" => {
                if ty == "thindielectric" {
                    self.warn(
                        loc,
                        directive,
                        "\"thindielectric\" is not supported; glint uses a solid dielectric",
                    );
                }
                let eta = self.eta(p, directive)?;
                let roughness = self.roughness(p, loc, directive)?;
                if roughness > 0.0 {
                    Material::RoughGlass {
                        ior: eta,
                        tint: Vec3::ONE,
                        roughness,
                    }
                } else {
                    Material::Glass {
                        ior: eta,
                        tint: Vec3::ONE,
                    }
                }
            }
            "coateddiffuse" => self.coated_diffuse(p, loc, directive)?,
            "mix" => {
                p.ignore("amount");
                let names = p.strings("materials")?.unwrap_or_default();
                self.warn(
                    loc,
                    directive,
                    "\"mix\" is not supported; glint uses the first of the two materials",
                );
                return match names.first().and_then(|n| self.named_materials.get(n)) {
                    Some(m) => Ok(*m),
                    None => Err(loc.error(
                        &format!("Directive \"{directive}\""),
                        "a mix material needs \"string materials\" naming two materials defined before",
                    )),
                };
            }
            "coatedconductor" | "diffusetransmission" | "measured" | "hair" | "subsurface" => {
                let fallback = if ty == "diffusetransmission" {
                    self.color(p, "reflectance", Kind::Reflectance)?.unwrap_or(grey(0.25))
                } else {
                    grey(0.5)
                };
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    directive,
                    &format!("material \"{ty}\" is not supported; glint uses a diffuse material"),
                );
                Material::Diffuse { albedo: fallback }
            }
            _ => {
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    directive,
                    &format!("unknown material type \"{ty}\"; glint uses diffuse 0.5"),
                );
                Material::Diffuse { albedo: grey(0.5) }
            }
        };
        Ok(Mat::Id(self.scene.add_material(name, m)))
    }

    /// A `conductor`: its `reflectance`, else `eta` and `k` (copper's by default).
    fn conductor_material(&mut self, p: &Params, loc: &Loc, directive: &str) -> Result<Material, SceneError> {
        let roughness = self.roughness_texture(p, loc, directive)?;
        let (eta, k) = if let Some(r) = self.color_const(p, "reflectance", Kind::Reflectance)? {
            // pbrt-v4's reflectance mode: eta 1 and the k that gives this
            // reflectance at normal incidence.
            let r = r.clamp(Vec3::ZERO, Vec3::splat(0.9999));
            let k = 2.0 * r.powf(0.5) / (Vec3::ONE - r).powf(0.5);
            p.ignore("eta");
            p.ignore("k");
            (Vec3::ONE, k)
        } else {
            let eta = self.color_const(p, "eta", Kind::Unbounded)?;
            let k = self.color_const(p, "k", Kind::Unbounded)?;
            // pbrt-v4's defaults are copper's measured eta and k.
            let (cu_eta, cu_k) = spectrum::conductor("Cu").expect("copper is a core preset");
            (eta.unwrap_or(cu_eta), k.unwrap_or(cu_k))
        };
        Ok(Material::Conductor {
            eta,
            k,
            tint: Vec3::ONE,
            roughness,
        })
    }

    /// A `coateddiffuse`, approximated by glint's plastic (warned once).
    fn coated_diffuse(&mut self, p: &Params, loc: &Loc, directive: &str) -> Result<Material, SceneError> {
        if !self.coated_warned {
            self.coated_warned = true;
            self.warn(
                loc,
                directive,
                "\"coateddiffuse\" is approximated by glint's plastic (a diffuse base under a dielectric coat, without pbrt's layer simulation: thickness, albedo, g, maxdepth, nsamples)",
            );
        }
        for ignored in ["thickness", "albedo", "g", "maxdepth", "nsamples"] {
            p.ignore(ignored);
        }
        let diffuse = self
            .color(p, "reflectance", Kind::Reflectance)?
            .unwrap_or(Texture::Constant(Vec3::splat(0.5)));
        let ior = self.eta(p, directive)?;
        let roughness = self.roughness(p, loc, directive)?;
        Ok(Material::Plastic {
            diffuse,
            ior,
            roughness,
        })
    }

    fn eta(&mut self, p: &Params, directive: &str) -> Result<f32, SceneError> {
        let Some(q) = p.get("eta") else { return Ok(1.5) };
        let loc = q.loc.clone();
        let value = match q.ty.as_str() {
            "float" => q.nums().and_then(|v| v.first().copied()).map(|x| x as f32),
            "texture" => {
                self.warn(
                    &loc,
                    directive,
                    "a texture for \"eta\" is not supported; glint uses 1.5",
                );
                Some(1.5)
            }
            _ => {
                let (v, w) = spectrum_value(q, Kind::Unbounded);
                if let Some(w) = w {
                    self.warn(&loc, directive, &w);
                }
                if q.ty == "spectrum" && q.strs().is_none() {
                    self.warn(&loc, directive, "dispersion is not supported; glint uses eta at 550 nm");
                }
                v.map(|c| c.y)
            }
        };
        match value {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            _ => Err(loc.error(
                &format!("Directive \"{directive}\""),
                "\"eta\": expected a positive number",
            )),
        }
    }

    fn texture(&mut self, name: &str, ty: &str, class: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let field = "Directive \"Texture\"";
        let is_float = match ty {
            "float" => true,
            "spectrum" | "color" | "rgb" => false,
            _ => {
                return Err(loc.error(
                    field,
                    format!("texture type \"{ty}\": expected \"float\" or \"spectrum\""),
                ))
            }
        };
        // Textures resolve to constants or glint's checker.
        let value = |this: &mut Loader, key: &str, default: f32| -> Result<Texture, SceneError> {
            if is_float {
                this.float_texture(p, key, f64::from(default))
            } else {
                Ok(this
                    .color(p, key, Kind::Reflectance)?
                    .unwrap_or(Texture::Constant(Vec3::splat(default))))
            }
        };
        let tex = match class {
            "constant" => value(self, "value", 1.0)?,
            "checkerboard" => {
                let dim = p.int("dimension", 2)?;
                let a = value(self, "tex1", 1.0)?;
                let b = value(self, "tex2", 0.0)?;
                let us = p.float("uscale", 1.0)?;
                let vs = p.float("vscale", 1.0)?;
                let ud = p.float("udelta", 0.0)?;
                let vd = p.float("vdelta", 0.0)?;
                let mapping = p.string("mapping")?.unwrap_or_else(|| "uv".into());
                match (a.clone(), b.clone()) {
                    (Texture::Constant(a), Texture::Constant(b))
                        if dim == 2 && us == vs && us > 0.0 && ud == 0.0 && vd == 0.0 && mapping == "uv" =>
                    {
                        Texture::Checker {
                            a,
                            b,
                            scale: (1.0 / us) as f32,
                        }
                    }
                    _ => {
                        self.warn(
                            loc,
                            "Texture",
                            "this checkerboard (3D, non-uv mapping, uscale != vscale, deltas or textured squares) is not supported; glint uses the mean of tex1 and tex2",
                        );
                        Texture::Constant((a.max_value() + b.max_value()) * 0.5)
                    }
                }
            }
            "scale" => {
                let t = value(self, "tex", 1.0)?;
                let s = self.float_tex(p, "scale", 1.0)? as f32;
                match t {
                    Texture::Constant(c) => Texture::Constant(c * s),
                    Texture::Checker { a, b, scale } => Texture::Checker {
                        a: a * s,
                        b: b * s,
                        scale,
                    },
                    Texture::Image { image, factor, channel } => Texture::Image {
                        image,
                        factor: factor * s,
                        channel,
                    },
                }
            }
            "imagemap" => self.imagemap(p, loc, is_float)?,
            _ => {
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    "Texture",
                    &format!("texture \"{class}\" is not supported; glint uses a constant 0.5"),
                );
                Texture::Constant(Vec3::splat(0.5))
            }
        };
        if is_float {
            let tex = match tex {
                Texture::Image { .. } => tex,
                // Float checkerboards and the like: their brightest value, as before.
                t => Texture::Constant(Vec3::splat(t.max_value().x)),
            };
            self.float_textures.insert(name.to_string(), tex);
        } else {
            self.color_textures.insert(name.to_string(), tex);
        }
        Ok(())
    }

    /// An "imagemap" texture: the image through glint's cache, times "scale"; a float texture
    /// reads the image's first channel (as pbrt-v4's float image textures do).
    fn imagemap(&mut self, p: &Params, loc: &Loc, is_float: bool) -> Result<Texture, SceneError> {
        let field = "Directive \"Texture\"";
        let name = p
            .string("filename")?
            .ok_or_else(|| loc.error(field, "an imagemap needs \"string filename\""))?;
        let floc = p.get("filename").map_or_else(|| loc.clone(), |q| q.loc.clone());
        let here = |key: &str| p.get(key).map_or_else(|| loc.clone(), |q| q.loc.clone());
        let wrap = match p.string("wrap")?.as_deref().unwrap_or("repeat") {
            "repeat" => Wrap::Repeat,
            "clamp" => Wrap::Clamp,
            w @ ("black" | "octahedralsphere") => {
                let (glint, how) = if w == "black" {
                    (Wrap::Clamp, "clamps to the edge")
                } else {
                    (Wrap::Repeat, "repeats")
                };
                self.warn(
                    &here("wrap"),
                    "Texture",
                    &format!("wrap mode \"{w}\" is not supported; glint {how}"),
                );
                glint
            }
            w => {
                return Err(here("wrap").error(
                    field,
                    format!(
                        "wrap mode \"{w}\" unknown: expected \"repeat\", \"clamp\", \"black\" or \"octahedralsphere\""
                    ),
                ))
            }
        };
        // pbrt-v4's default: sRGB for PNG files, linear for everything else.
        let is_png = Path::new(&name)
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        let encoding_name = p
            .string("encoding")?
            .unwrap_or_else(|| if is_png { "sRGB" } else { "linear" }.to_string());
        let encoding = match encoding_name.as_str() {
            "sRGB" => Encoding::Srgb,
            "linear" => Encoding::Linear,
            g => match g.strip_prefix("gamma ").map(|x| x.trim().parse::<f32>()) {
                Some(Ok(gamma)) if gamma.is_finite() && gamma > 0.0 => Encoding::Gamma(gamma),
                _ => {
                    return Err(here("encoding").error(
                        field,
                        format!("encoding \"{g}\" unknown: expected \"sRGB\", \"linear\" or \"gamma <value>\""),
                    ))
                }
            },
        };
        let scale = p.float("scale", 1.0)? as f32;
        if p.bool("invert", false)? {
            self.warn(
                &here("invert"),
                "Texture",
                "\"invert\" is not supported; glint uses the image as it is",
            );
        }
        let mapping = p.string("mapping")?.unwrap_or_else(|| "uv".into());
        let mut moved = mapping != "uv";
        for (key, default) in [("uscale", 1.0), ("vscale", 1.0), ("udelta", 0.0), ("vdelta", 0.0)] {
            moved |= p.float(key, default)? != default;
        }
        if moved {
            self.warn(
                loc,
                "Texture",
                "texture coordinate mappings (\"mapping\" other than uv, uscale, vscale, udelta, vdelta) are not supported; glint looks the image up at the surface's uv",
            );
        }
        // Filtering only: glint interpolates bilinearly.
        p.ignore("filter");
        p.ignore("maxanisotropy");
        let path = self.resolve(&name, &self.base_dir.clone());
        let image = self.image(&path, encoding, wrap, &floc)?;
        Ok(Texture::Image {
            image,
            factor: Vec3::splat(scale),
            channel: is_float.then_some(0),
        })
    }

    /// A texture image, decoded once per (file, encoding) ("encoding" is pbrt-v4's name for
    /// how 8-bit values become linear). A missing or unreadable file is an error at `loc`
    /// (the "filename" parameter).
    fn image(
        &mut self,
        path: &Path,
        encoding: Encoding,
        wrap: Wrap,
        loc: &Loc,
    ) -> Result<Arc<ImageTexture>, SceneError> {
        self.images
            .texture_encoded(path, encoding, wrap)
            .map_err(|e| loc.error("Directive \"Texture\"", format!("image texture: {e}")))
    }

    /// The radiometric scale of a light: "scale", with "power" (or "illuminance") turned
    /// into a factor by `k_e` as pbrt-v4 does. pbrt-v4 also divides by the spectrum's
    /// luminance; for RGB that is the colour space's white (1 here), and spectra are
    /// already normalised to luminance 1.
    fn light_scale(&mut self, p: &Params, loc: &Loc, key: &str, k_e: f64) -> Result<f32, SceneError> {
        let mut s = p.float("scale", 1.0)?;
        let v = p.float(key, -1.0)?;
        if v > 0.0 {
            if k_e > 0.0 {
                s *= v / k_e;
            } else {
                self.warn(
                    loc,
                    "LightSource",
                    &format!("\"{key}\" cannot be applied to this light; ignored"),
                );
            }
        }
        Ok(s as f32)
    }

    fn light(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let m = self.world_from_object();
        let pi = std::f64::consts::PI;
        let name = format!("{ty} {}:{}", loc.line, loc.col);
        match ty {
            "point" => {
                let i = self.color_const(p, "I", Kind::Illuminant)?.unwrap_or(Vec3::ONE);
                let s = self.light_scale(p, loc, "power", 4.0 * pi)?;
                let from = m.transform_point3(dvec(p.point3("from", [0.0; 3])?));
                self.scene.add_light(
                    name,
                    Light::Point {
                        position: to_vec3(from),
                        intensity: i * s,
                    },
                );
            }
            "spot" => self.spot_light(p, loc, &m, name)?,
            "distant" => {
                let l = self.color_const(p, "L", Kind::Illuminant)?.unwrap_or(Vec3::ONE);
                let s = self.light_scale(p, loc, "illuminance", 1.0)?;
                let from = dvec(p.point3("from", [0.0; 3])?);
                let to = dvec(p.point3("to", [0.0, 0.0, 1.0])?);
                let Some(dir) = m.transform_vector3(to - from).try_normalize() else {
                    self.warn(
                        loc,
                        "LightSource",
                        "the distant light's from and to are the same point; it is left out",
                    );
                    return Ok(());
                };
                self.scene.add_light(
                    name,
                    Light::Directional {
                        direction: to_vec3(dir),
                        irradiance: l * s,
                    },
                );
            }
            "infinite" => {
                if let Some(f) = p.string("filename")? {
                    return self.image_infinite_light(&f, p, loc, &m);
                }
                if let Some(q) = p.get("portal") {
                    let l = q.loc.clone();
                    self.warn(&l, "LightSource", "portals are not supported; ignored");
                }
                self.constant_infinite_light(p, loc)?;
            }
            _ => {
                p.list.iter().for_each(|q| q.used.set(true));
                self.warn(
                    loc,
                    "LightSource",
                    &format!("light \"{ty}\" is not supported; it is left out"),
                );
            }
        }
        Ok(())
    }

    /// A `spot` light (left out, with a warning, when its from and to are the same point).
    fn spot_light(&mut self, p: &Params, loc: &Loc, m: &DMat4, name: String) -> Result<(), SceneError> {
        let i = self.color_const(p, "I", Kind::Illuminant)?.unwrap_or(Vec3::ONE);
        let cone = p.float("coneangle", 30.0)?;
        let delta = p.float("conedelta", 5.0)?;
        let cos_end = cone.to_radians().cos();
        let cos_start = (cone - delta).to_radians().cos();
        let k_e = 2.0 * std::f64::consts::PI * ((1.0 - cos_start) + (cos_start - cos_end) / 2.0);
        let s = self.light_scale(p, loc, "power", k_e)?;
        let from = dvec(p.point3("from", [0.0; 3])?);
        let to = dvec(p.point3("to", [0.0, 0.0, 1.0])?);
        let Some(dir) = m.transform_vector3(to - from).try_normalize() else {
            self.warn(
                loc,
                "LightSource",
                "the spot light's from and to are the same point; it is left out",
            );
            return Ok(());
        };
        self.scene.add_light(
            name,
            Light::Spot {
                position: to_vec3(m.transform_point3(from)),
                direction: to_vec3(dir),
                intensity: i * s,
                cos_falloff_start: cos_start as f32,
                cos_cutoff: cos_end as f32,
            },
        );
        Ok(())
    }

    /// An `infinite` light without an image: a constant sky (added to an earlier one; ignored
    /// besides an environment map).
    fn constant_infinite_light(&mut self, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        let l = self.color_const(p, "L", Kind::Illuminant)?.unwrap_or(Vec3::ONE);
        // A uniform sky of radiance L gives illuminance pi L on a surface.
        let s = self.light_scale(p, loc, "illuminance", std::f64::consts::PI)?;
        let add = l * s;
        if self.env_map.is_some() {
            self.warn(
                loc,
                "LightSource",
                "a constant infinite light besides an environment map: glint's sky is the map alone, this light is ignored",
            );
            return Ok(());
        }
        if self.sky.is_some() {
            self.warn(
                loc,
                "LightSource",
                "several infinite lights: glint adds their constant radiances",
            );
        }
        self.sky = Some(self.sky.unwrap_or(Vec3::ZERO) + add);
        Ok(())
    }

    /// An "infinite" light with an image: an equirectangular (2:1, pbrt's older latlong) map
    /// becomes glint's environment map; a square one is pbrt-v4's equal-area octahedral map,
    /// which glint cannot read: its mean radiance (exact, every texel of an equal-area map
    /// covers the same solid angle) becomes a constant sky.
    fn image_infinite_light(&mut self, file: &str, p: &Params, loc: &Loc, m: &DMat4) -> Result<(), SceneError> {
        let field = "Directive \"LightSource\"";
        let floc = p.get("filename").map_or_else(|| loc.clone(), |q| q.loc.clone());
        if let Some(q) = p.get("L") {
            let l = q.loc.clone();
            self.warn(
                &l,
                "LightSource",
                "\"L\" with \"filename\" (pbrt-v4 rejects the pair); glint uses the image",
            );
        }
        if let Some(q) = p.get("portal") {
            let l = q.loc.clone();
            self.warn(&l, "LightSource", "portals are not supported; ignored");
        }
        let mut scale = p.float("scale", 1.0)?;
        let illuminance = p.float("illuminance", -1.0)?;
        let path = self.resolve(file, &self.base_dir.clone());
        // Decoded as pbrt reads a light's image: PNG and JPEG from sRGB, float formats linear.
        let image = self
            .images
            .texture(&path, true, Wrap::Repeat)
            .map_err(|e| floc.error(field, format!("environment map: {e}")))?;
        let (w, h) = (image.width as usize, image.height as usize);
        let texels: Vec<Vec3> = image.texels.iter().map(|&[r, g, b, _]| Vec3::new(r, g, b)).collect();
        if w == h {
            let mean = image.mean().truncate();
            if illuminance > 0.0 {
                // A uniform sky of radiance L gives illuminance pi L on a surface.
                let e = std::f64::consts::PI * f64::from(luminance(mean));
                if e > 0.0 {
                    scale *= illuminance / e;
                }
            }
            let c = mean * scale as f32;
            self.warn(
                &floc,
                "LightSource",
                &format!("\"{file}\" is square, pbrt-v4's equal-area octahedral map: glint reads only equirectangular maps and uses its mean radiance {c} as a constant sky"),
            );
            if self.env_map.is_some() {
                self.warn(
                    loc,
                    "LightSource",
                    "a constant infinite light besides an environment map: glint's sky is the map alone, this light is ignored",
                );
            } else {
                self.sky = Some(self.sky.unwrap_or(Vec3::ZERO) + c);
            }
            return Ok(());
        }
        self.warn(
            &floc,
            "LightSource",
            &format!("\"{file}\" is not square: pbrt-v4 reads only square equal-area maps; glint reads it as an equirectangular (latitude-longitude, +Z up) map, as pbrt-v3 did"),
        );
        if illuminance > 0.0 {
            let e = latlong_illuminance(w, h, &texels);
            if e > 0.0 {
                scale *= illuminance / e;
            } else {
                self.warn(
                    loc,
                    "LightSource",
                    "\"illuminance\": the map's upper hemisphere is black; ignored",
                );
            }
        }
        let map = EnvMap::new(image.width, image.height, texels, scale as f32)
            .map_err(|e| floc.error(field, format!("environment map \"{}\": {e}", path.display())))?;
        if self.env_map.is_some() {
            self.warn(
                loc,
                "LightSource",
                "a second environment map: glint uses the first, this one is ignored",
            );
            return Ok(());
        }
        if let Some(c) = self.sky.take() {
            self.warn(
                loc,
                "LightSource",
                &format!("an environment map besides a constant infinite light: glint's sky is the map alone, the constant radiance {c} is ignored"),
            );
        }
        // world <- light (the CTM, with the world reflection) <- glint's map frame.
        let world_from_map = DMat3::from_mat4(*m) * pbrt_light_from_glint_map();
        self.env_map = Some(Environment::new(Arc::new(map), world_from_map.as_mat3()));
        Ok(())
    }

    fn area_light(&mut self, ty: &str, p: &Params, loc: &Loc) -> Result<(), SceneError> {
        if ty != "diffuse" {
            p.list.iter().for_each(|q| q.used.set(true));
            self.warn(
                loc,
                "AreaLightSource",
                &format!("area light \"{ty}\" is not supported; shapes do not emit"),
            );
            self.gs.area = None;
            return Ok(());
        }
        if let Some(f) = p.string("filename")? {
            self.warn(
                loc,
                "AreaLightSource",
                &format!("image area lights (\"{f}\") are not supported; glint uses L"),
            );
        }
        let l = self.color_const(p, "L", Kind::Illuminant)?.unwrap_or(Vec3::ONE);
        let scale = p.float("scale", 1.0)? as f32;
        let two_sided = p.bool("twosided", false)?;
        let power = p.float("power", -1.0)?;
        self.gs.area = Some(AreaLight {
            radiance: l * scale,
            two_sided,
            power: (power > 0.0).then_some(power),
        });
        Ok(())
    }
}

/// The mean of a scalar texture (its first channel, or the selected one).
fn scalar_mean(t: &Texture) -> f32 {
    match t {
        Texture::Constant(c) => c.x,
        Texture::Checker { a, b, .. } => 0.5 * (a.x + b.x),
        Texture::Image { image, factor, channel } => factor.x * image.mean()[channel.unwrap_or(0).min(3) as usize],
    }
}

/// glint's environment-map frame (Mitsuba's: +Y up, texel (c, r) of a W x H map at
/// phi = 2 pi (c + 1/2) / W, theta = pi r / (H - 1), direction (sin phi sin theta, cos theta,
/// -cos phi sin theta); see glint_core::envmap) in pbrt's light frame for an equirectangular
/// map.
///
/// pbrt's latitude-longitude map (pbrt-v3's `InfiniteAreaLight::Le`, the map pbrt-v4's equal-
/// area square replaced) is +Z up: a light-space direction w is looked up at
/// `(s, t) = (SphericalPhi(w) / 2 pi, SphericalTheta(w) / pi)` with `SphericalTheta = acos(w.z)`
/// and `SphericalPhi = atan2(w.y, w.x)` in [0, 2 pi), t = 0 the image's first (top) row and texel
/// centres at (i + 1/2) / size. So texel (c, r) is at phi = 2 pi (c + 1/2) / W, theta =
/// pi (r + 1/2) / H, direction (sin theta cos phi, sin theta sin phi, cos theta).
///
/// For the same (phi, theta) glint's direction g and pbrt's w are related by w = (-g.z, g.x, g.y):
/// glint's x (sin phi sin theta) is pbrt's y, glint's up y is pbrt's up z, and glint's
/// z (-cos phi sin theta) is minus pbrt's x. That matrix has determinant -1: pbrt's phi turns
/// counter-clockwise about +Z, glint's (Mitsuba's) clockwise about +Y (seen from above), so the
/// map is mirrored, not only turned (Environment keeps the reflection). Columns are the images of
/// glint's x, y and z axes.
///
/// Worked example: texel (c, r) = (1, 1) of an 8 x 4 map has phi = 2 pi 1.5 / 8 = 67.5 degrees
/// and theta = pi 1.5 / 4 = 67.5 degrees: pbrt shows it towards (sin 67.5 cos 67.5,
/// sin 67.5 sin 67.5, cos 67.5) = (0.354, 0.854, 0.383) in light space. Horizontally glint puts
/// the texel at the same phi (EnvMap's half-texel shift matches pbrt's texel centres);
/// vertically glint's rows run pole to pole (theta = pi r / (H - 1) = 60 degrees here) where
/// pbrt's are cell centres, an offset of at most half a row (none at the equator).
pub fn pbrt_light_from_glint_map() -> DMat3 {
    DMat3::from_cols(DVec3::Y, DVec3::Z, -DVec3::X)
}

/// The illuminance that an equirectangular map (pbrt's latlong layout, texels row-major from
/// the top, unscaled) gives a patch facing its +Z (pbrt-v4 normalises "illuminance" on the
/// upward-facing patch), with pbrt's row cells.
fn latlong_illuminance(width: usize, height: usize, texels: &[Vec3]) -> f64 {
    let pi = std::f64::consts::PI;
    let mut e = 0.0f64;
    for r in 0..height {
        let (t0, t1) = (pi * r as f64 / height as f64, pi * (r + 1) as f64 / height as f64);
        if t0 >= pi / 2.0 {
            break;
        }
        let t1 = t1.min(pi / 2.0);
        // Integral of cos(theta) sin(theta) over the row, times the column's 2 pi / W.
        let w = 0.5 * (t1.sin().powi(2) - t0.sin().powi(2)) * 2.0 * pi / width as f64;
        let row: f64 = texels[r * width..(r + 1) * width]
            .iter()
            .map(|&t| f64::from(luminance(t)))
            .sum();
        e += row * w;
    }
    e
}

/// The vertical field of view for glint from pbrt's, which spans the shorter image axis.
pub fn vertical_fov(fov_degrees: f64, width: u32, height: u32) -> f64 {
    if height <= width {
        fov_degrees
    } else {
        let half = (fov_degrees.to_radians() * 0.5).tan() * height as f64 / width as f64;
        2.0 * half.atan().to_degrees()
    }
}

/// pbrt's LookAt: the camera-from-world matrix.
fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let dir = (target - eye).try_normalize()?;
    let right = up.try_normalize()?.cross(dir).try_normalize()?;
    let new_up = dir.cross(right);
    let world_from_camera = DMat4::from_cols(right.extend(0.0), new_up.extend(0.0), dir.extend(0.0), eye.extend(1.0));
    let m = world_from_camera.inverse();
    m.is_finite().then_some(m)
}

/// A sphere of radius `r` at the origin placed by `m`: a world sphere when `m` is a
/// similarity, an instance otherwise.
fn sphere_shape(m: &DMat4, r: f64) -> Option<Shape> {
    let lin = DMat3::from_mat4(*m);
    let (sx, sy, sz) = (lin.x_axis.length(), lin.y_axis.length(), lin.z_axis.length());
    let orthogonal = lin.x_axis.dot(lin.y_axis).abs() <= 1e-9 * sx * sy
        && lin.x_axis.dot(lin.z_axis).abs() <= 1e-9 * sx * sz
        && lin.y_axis.dot(lin.z_axis).abs() <= 1e-9 * sy * sz;
    let affine = m.row(3).abs_diff_eq(glam::DVec4::W, 1e-12);
    if !affine || !m.is_finite() {
        return None;
    }
    if orthogonal && (sx - sy).abs() <= 1e-9 * sx && (sx - sz).abs() <= 1e-9 * sx && sx > 0.0 {
        let c = m.transform_point3(DVec3::ZERO);
        return Some(Shape::Sphere(Sphere::new(to_vec3(c), (r * sx) as f32)));
    }
    let inst = Instance::new(
        Shape::Sphere(Sphere::new(Vec3::ZERO, r as f32)),
        Affine3A::from_mat4(m.as_mat4()),
    )?;
    Some(Shape::Instance(Arc::new(inst)))
}

/// A spectrum-valued parameter as RGB, with a warning when glint had to guess.
fn spectrum_value(q: &Param, kind: Kind) -> (Option<Vec3>, Option<String>) {
    let nums = q.nums().unwrap_or_default();
    match q.ty.as_str() {
        "rgb" | "color" => (Some(Vec3::new(nums[0] as f32, nums[1] as f32, nums[2] as f32)), None),
        "float" => (nums.first().map(|&x| Vec3::splat(x as f32)), None),
        "blackbody" => {
            let mut c = spectrum::blackbody_rgb(nums[0]);
            // pbrt-v3 gave a second value, a scale.
            if let Some(&s) = nums.get(1) {
                c *= s as f32;
            }
            (Some(c), None)
        }
        _ => {
            if let Some(v) = q.strs() {
                let n = v.first().copied().unwrap_or_default();
                return match spectrum::named(n) {
                    Some(spectrum::Named::Rgb(c)) => (Some(c), None),
                    Some(spectrum::Named::Ior(x)) => (Some(Vec3::splat(x)), None),
                    None => (
                        None,
                        Some(format!(
                            "spectrum \"{n}\" (a named spectrum or file) is not known to glint; the default is used"
                        )),
                    ),
                };
            }
            let mut pairs: Vec<(f64, f64)> = nums.chunks_exact(2).map(|c| (c[0], c[1])).collect();
            pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
            let f = spectrum::piecewise(&pairs);
            let c = match kind {
                Kind::Illuminant => spectrum::illuminant_rgb(f),
                Kind::Reflectance => spectrum::reflectance_rgb(f),
                Kind::Unbounded => spectrum::sampled_rgb(f),
            };
            (Some(c), None)
        }
    }
}

/// Reads tokens of one file.
struct Cursor<'a> {
    toks: &'a [Token],
    i: usize,
    file: &'a str,
}

impl<'a> Cursor<'a> {
    fn next(&mut self) -> Option<&'a Token> {
        let t = self.toks.get(self.i)?;
        self.i += 1;
        Some(t)
    }

    fn peek(&self) -> Option<&'a Token> {
        self.toks.get(self.i)
    }

    fn loc_of(&self, t: &Token) -> Loc {
        Loc {
            file: self.file.to_string(),
            line: t.line,
            col: t.col,
        }
    }

    /// Where the next token is, or the directive's place at the end of the file.
    fn here(&self, fallback: &Loc) -> Loc {
        self.peek().map_or_else(|| fallback.clone(), |t| self.loc_of(t))
    }

    fn found(&self) -> String {
        self.peek()
            .map_or_else(|| "the end of the file".to_string(), |t| t.tok.to_string())
    }

    fn string(&mut self, directive: &str, loc: &Loc) -> Result<String, SceneError> {
        if let Some(Token { tok: Tok::Str(s), .. }) = self.peek() {
            self.i += 1;
            return Ok(s.clone());
        }
        Err(self.here(loc).error(
            &format!("Directive \"{directive}\""),
            format!("expected a quoted string, found {}", self.found()),
        ))
    }

    fn word(&mut self, directive: &str, loc: &Loc) -> Result<String, SceneError> {
        if let Some(Token { tok: Tok::Word(s), .. }) = self.peek() {
            self.i += 1;
            return Ok(s.clone());
        }
        Err(self.here(loc).error(
            &format!("Directive \"{directive}\""),
            format!("expected a word, found {}", self.found()),
        ))
    }

    /// `n` numbers, optionally in brackets.
    fn nums(&mut self, n: usize, directive: &str, loc: &Loc) -> Result<Vec<f64>, SceneError> {
        let field = format!("Directive \"{directive}\"");
        let bracket = matches!(self.peek().map(|t| &t.tok), Some(Tok::Open));
        if bracket {
            self.i += 1;
        }
        let mut v = Vec::with_capacity(n);
        while v.len() < n {
            match self.peek() {
                Some(Token { tok: Tok::Num(x), .. }) => {
                    v.push(*x);
                    self.i += 1;
                }
                _ => {
                    return Err(self.here(loc).error(
                        &field,
                        format!("expected {n} numbers, found {} after {}", self.found(), v.len()),
                    ))
                }
            }
        }
        if bracket {
            match self.peek() {
                Some(Token { tok: Tok::Close, .. }) => self.i += 1,
                _ => {
                    return Err(self.here(loc).error(
                        &field,
                        format!("expected `]` after {n} numbers, found {}", self.found()),
                    ))
                }
            }
        }
        Ok(v)
    }

    /// A parameter list: `"type name" value` or `"type name" [ values ]`, repeated.
    fn params(&mut self, directive: &str) -> Result<Params, SceneError> {
        let field = format!("Directive \"{directive}\"");
        let mut out = Params {
            list: Vec::new(),
            directive: directive.to_string(),
        };
        while let Some(t) = self.peek() {
            let Tok::Str(decl) = &t.tok else { break };
            let loc = self.loc_of(t);
            self.i += 1;
            let parts: Vec<&str> = decl.split_whitespace().collect();
            let [ty, name] = parts[..] else {
                return Err(loc.error(
                    &field,
                    format!("expected a parameter declaration \"type name\" (like \"float radius\"), found {decl:?}"),
                ));
            };
            if !params::TYPES.contains(&ty) {
                return Err(loc.error(
                    &field,
                    format!(
                        "unknown parameter type \"{ty}\" in {decl:?}: expected one of {}",
                        params::TYPES.join(", ")
                    ),
                ));
            }
            let values = self.param_values(&field, decl, ty, &loc)?;
            let p = Param {
                ty: ty.to_string(),
                name: name.to_string(),
                values,
                loc,
                used: std::cell::Cell::new(false),
            };
            p.check(directive)?;
            out.list.push(p);
        }
        Ok(out)
    }

    /// The value of parameter `decl` (of type `ty`, declared at `loc`): one value, or a
    /// bracketed list.
    fn param_values(&mut self, field: &str, decl: &str, ty: &str, loc: &Loc) -> Result<Vec<Value>, SceneError> {
        let is_bool = ty == "bool";
        let Some(first) = self.peek() else {
            return Err(loc.error(
                field,
                format!("parameter {decl:?}: expected a value, found the end of the file"),
            ));
        };
        let unexpected = |this: &Self, t: &Token, expected: &str| {
            this.loc_of(t).error(
                field,
                format!("parameter {decl:?}: expected {expected}, found {}", t.tok),
            )
        };
        if !matches!(first.tok, Tok::Open) {
            // A bare value: numbers only where the type takes no strings.
            let takes_string = matches!(ty, "string" | "texture" | "spectrum" | "bool");
            return match token_value(first, is_bool) {
                Some(v) if takes_string || !matches!(v, Value::Str(_)) => {
                    self.i += 1;
                    Ok(vec![v])
                }
                _ => Err(unexpected(self, first, "a value or `[`")),
            };
        }
        let open_loc = self.loc_of(first);
        self.i += 1;
        let mut values = Vec::new();
        loop {
            match self.peek() {
                Some(Token { tok: Tok::Close, .. }) => {
                    self.i += 1;
                    return Ok(values);
                }
                Some(t) => {
                    let Some(v) = token_value(t, is_bool) else {
                        return Err(unexpected(self, t, "a value or `]`"));
                    };
                    values.push(v);
                    self.i += 1;
                }
                None => {
                    return Err(open_loc.error(field, format!("parameter {decl:?}: `[` is never closed (expected `]`)")))
                }
            }
        }
    }
}

/// A token as a parameter value; `true`/`false` in quotes are booleans only in a `bool`
/// parameter (elsewhere they are strings).
fn token_value(t: &Token, is_bool: bool) -> Option<Value> {
    match &t.tok {
        Tok::Num(x) => Some(Value::Num(*x)),
        Tok::Str(s) if is_bool && (s == "true" || s == "false") => Some(Value::Bool(s == "true")),
        Tok::Str(s) => Some(Value::Str(s.clone())),
        Tok::Word(w) if w == "true" || w == "false" => Some(Value::Bool(w == "true")),
        _ => None,
    }
}
