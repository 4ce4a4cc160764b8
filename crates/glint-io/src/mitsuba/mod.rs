//! Mitsuba 3 XML scenes (a subset: see `docs/formats.md`), loaded into glint's
//! [`SceneFile`].
//!
//! Three layers: [`xml`] reads the files into one tree (includes spliced in, `$name`
//! parameters substituted, every element knowing its file, line and column), this module turns
//! the tree's plugins (sensor, integrator, shapes, emitters) into glint's scene, camera and
//! render settings, and [`bsdf`] turns BSDFs and textures into glint materials. Colours
//! follow Mitsuba's `scalar_rgb` variant ([`spectrum`]).
//!
//! Whatever the loader does not support, it says so: every unsupported element, attribute or
//! parameter gives one warning `FILE:LINE:COL: <tag name=...>: what is unsupported and what
//! glint does instead` in [`SceneFile::warnings`]. Malformed XML, missing files, bad numbers
//! and unknown references are [`SceneError`]s with the file, line and column. Nothing here
//! panics, whatever the input.

mod bsdf;
mod plugins;
mod spectrum;
mod xml;

use crate::image_in::ImageCache;
use crate::image_out::ToneMap;
use crate::ply;
use crate::scene::{SceneError, SceneFile, MAX_DEPTH, MAX_IMAGE_SIDE, MAX_PIXELS, MAX_SPP};
use crate::suggest::suggest;
use glam::{Affine3A, DMat4, DVec3, Vec2, Vec3};
use glint_core::camera::Camera;
use glint_core::filter::Filter;
use glint_core::image_texture::{ImageTexture, Wrap};
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::render::RenderSettings;
use glint_core::scene::{MaterialId, Scene};
use glint_core::shape::{Instance, Quad, Shape, Sphere};
use glint_core::sky::{Environment, Sky};
use glint_core::texture::Texture;
use spectrum::ColorUse;
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;
use xml::{At, Files, Loader, Node};

/// What glint uses for Mitsuba's `max_depth = -1` (no limit).
pub const INFINITE_DEPTH: u32 = 64;
/// Segments of the fan that stands for a `disk` shape.
pub const DISK_SEGMENTS: u32 = 128;

/// Reads a Mitsuba 3 scene file (and what it includes; relative paths are relative to the file
/// that names them).
pub fn load_mitsuba(path: &Path) -> Result<SceneFile, SceneError> {
    let mut loader = Loader::new();
    let root = loader.load_file(path, None)?;
    build(loader, &root)
}

/// Parses a Mitsuba 3 scene from its XML text; `file_name` names it in messages and
/// `base_dir` is where its relative paths (meshes, includes) start.
pub fn parse_mitsuba(source: &str, file_name: &str, base_dir: &Path) -> Result<SceneFile, SceneError> {
    let mut loader = Loader::new();
    let root = loader.load_source(source.to_string(), file_name.to_string(), base_dir.to_path_buf())?;
    build(loader, &root)
}

fn build(loader: Loader, root: &Node) -> Result<SceneFile, SceneError> {
    let Loader { files, warnings, .. } = loader;
    let mut b = Builder {
        files: &files,
        ids: HashMap::new(),
        used_ids: HashSet::new(),
        warnings,
        scene: Scene::new(),
        materials: HashMap::new(),
        default_material: None,
        sky: Vec3::ZERO,
        sky_set: false,
        env_map: None,
        images: ImageCache::new(),
    };
    plugins::check(&files, root)?;
    b.version(root);
    b.collect_ids(root)?;
    b.scene_children(root)
}

/// A plugin element's children, each taken at most once; what is never taken is reported by
/// [`Props::finish`] as unsupported.
struct Props<'a> {
    node: &'a Node,
    used: Vec<bool>,
}

impl<'a> Props<'a> {
    fn new(node: &'a Node) -> Props<'a> {
        Props {
            node,
            used: vec![false; node.children.len()],
        }
    }

    /// The first child named `name` (a property, a named texture or reference).
    fn take(&mut self, name: &str) -> Option<&'a Node> {
        let node = self.node;
        let i = node
            .children
            .iter()
            .enumerate()
            .position(|(i, c)| !self.used[i] && c.get("name") == Some(name))?;
        self.used[i] = true;
        Some(&node.children[i])
    }

    /// The first child element with one of these tags, or a `<ref>` (resolved) to one.
    fn take_object(&mut self, b: &mut Builder<'a>, tags: &[&str]) -> Result<Option<&'a Node>, SceneError> {
        for i in 0..self.node.children.len() {
            if self.used[i] {
                continue;
            }
            let c = &self.node.children[i];
            let target = if c.tag == "ref" { b.resolve(c)? } else { c };
            if tags.contains(&target.tag.as_str()) {
                self.used[i] = true;
                return Ok(Some(target));
            }
        }
        Ok(None)
    }

    fn float(&mut self, b: &Builder, name: &str, default: f64) -> Result<f64, SceneError> {
        Ok(self.float_opt(b, name)?.unwrap_or(default))
    }

    fn float_opt(&mut self, b: &Builder, name: &str) -> Result<Option<f64>, SceneError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "float" && n.tag != "integer" {
            return Err(b
                .files
                .error(n.at, &n.describe(), format!("expected a <float> for `{name}`")));
        }
        xml::float_attr(b.files, n, "value", None).map(Some)
    }

    fn int(&mut self, b: &Builder, name: &str, default: i64) -> Result<i64, SceneError> {
        let Some(n) = self.take(name) else { return Ok(default) };
        let value = n.get("value").unwrap_or("");
        match (n.tag.as_str(), value.trim().parse::<i64>()) {
            ("integer", Ok(v)) => Ok(v),
            ("integer", Err(_)) => Err(b.files.error(
                n.at_attr("value"),
                &n.describe(),
                format!("expected an integer, found {value:?}"),
            )),
            _ => Err(b
                .files
                .error(n.at, &n.describe(), format!("expected an <integer> for `{name}`"))),
        }
    }

    fn boolean(&mut self, b: &Builder, name: &str, default: bool) -> Result<bool, SceneError> {
        let Some(n) = self.take(name) else { return Ok(default) };
        let value = n.get("value").unwrap_or("");
        match (n.tag.as_str(), value.trim()) {
            ("boolean", "true") => Ok(true),
            ("boolean", "false") => Ok(false),
            ("boolean", _) => Err(b.files.error(
                n.at_attr("value"),
                &n.describe(),
                format!("expected true or false, found {value:?}"),
            )),
            _ => Err(b
                .files
                .error(n.at, &n.describe(), format!("expected a <boolean> for `{name}`"))),
        }
    }

    fn string(&mut self, b: &Builder, name: &str) -> Result<Option<(String, &'a Node)>, SceneError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "string" {
            return Err(b
                .files
                .error(n.at, &n.describe(), format!("expected a <string> for `{name}`")));
        }
        match n.get("value") {
            Some(v) => Ok(Some((v.to_string(), n))),
            None => Err(b.files.error(n.at, &n.describe(), "expected a `value` attribute")),
        }
    }

    /// An `<rgb>` or `<spectrum>` (a `<float>` is grey).
    fn color(&mut self, b: &mut Builder<'a>, name: &str, use_: ColorUse) -> Result<Option<Vec3>, SceneError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        match n.tag.as_str() {
            "float" | "integer" => Ok(Some(Vec3::splat(xml::float_attr(b.files, n, "value", None)? as f32))),
            "rgb" | "color" | "spectrum" => xml::read_color(b.files, n, use_, &mut b.warnings).map(Some),
            "texture" | "ref" => {
                let target = if n.tag == "ref" { b.resolve(n)? } else { n };
                let texture = bsdf::texture(b, target)?;
                let constant = texture.max_value();
                b.warn(
                    n,
                    format!("a texture is not supported for `{name}` here: glint uses the constant {constant}"),
                );
                Ok(Some(constant))
            }
            _ => Err(b.files.error(
                n.at,
                &n.describe(),
                format!("expected an <rgb> or <spectrum> for `{name}`"),
            )),
        }
    }

    fn point(&mut self, b: &Builder, name: &str) -> Result<Option<DVec3>, SceneError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "point" && n.tag != "vector" {
            return Err(b.files.error(
                n.at,
                &n.describe(),
                format!("expected a <point> or <vector> for `{name}`"),
            ));
        }
        xml::read_vec3(b.files, n, 0.0).map(Some)
    }

    fn transform(&mut self, b: &mut Builder, name: &str) -> Result<Option<DMat4>, SceneError> {
        let Some(n) = self.take(name) else { return Ok(None) };
        if n.tag != "transform" {
            return Err(b
                .files
                .error(n.at, &n.describe(), format!("expected a <transform> for `{name}`")));
        }
        xml::read_transform(b.files, n, &mut b.warnings).map(Some)
    }

    /// Marks these children as read, without a warning: parameters that make no difference
    /// to glint's image (file formats, sampling strategies).
    fn ignore(&mut self, names: &[&str]) {
        for name in names {
            while self.take(name).is_some() {}
        }
    }

    /// One warning per child that was never taken.
    fn finish(self, b: &mut Builder) {
        for (i, c) in self.node.children.iter().enumerate() {
            if !self.used[i] {
                let owner = self.node.describe();
                let message = if c.get("name").is_some() || xml::PROPERTY_TAGS.contains(&c.tag.as_str()) {
                    format!("parameter not supported in {owner}: ignored")
                } else {
                    format!("not supported inside {owner}: ignored")
                };
                b.warn(c, message);
            }
        }
    }
}

struct Builder<'a> {
    files: &'a Files,
    ids: HashMap<String, &'a Node>,
    used_ids: HashSet<String>,
    warnings: Vec<String>,
    scene: Scene,
    /// Materials made from BSDF elements, by element, with their two-sidedness.
    materials: HashMap<At, (MaterialId, bool)>,
    default_material: Option<MaterialId>,
    sky: Vec3,
    sky_set: bool,
    /// The first `envmap` emitter's map, placed in the world.
    env_map: Option<Environment>,
    /// Texture images and environment maps, each file decoded once however many elements
    /// name it.
    images: ImageCache,
}

struct Settings {
    camera: Option<Camera>,
    render: RenderSettings,
}

impl<'a> Builder<'a> {
    fn warn(&mut self, node: &Node, message: impl AsRef<str>) {
        let w = self.files.warning(node.at, &node.describe(), message);
        self.warnings.push(w);
    }

    fn error(&self, node: &Node, message: impl Into<String>) -> SceneError {
        self.files.error(node.at, &node.describe(), message)
    }

    /// A texture image, decoded once per file however many textures name it. `fnode` is the
    /// `<string name="filename">` that names it (errors point at its value).
    fn image(&mut self, fnode: &Node, filename: &str, srgb: bool, wrap: Wrap) -> Result<Arc<ImageTexture>, SceneError> {
        let path = self.files.resolve(fnode.at.file, filename);
        self.images.texture(&path, srgb, wrap).map_err(|e| {
            self.files
                .error(fnode.at_attr("value"), &fnode.describe(), format!("texture: {e}"))
        })
    }

    fn version(&mut self, root: &Node) {
        match root.get("version") {
            None => self.warn(root, "no `version` attribute: read as Mitsuba 3 (version=\"3.0.0\")"),
            Some(v) => {
                let major = v.split('.').next().and_then(|m| m.trim().parse::<u32>().ok());
                if !matches!(major, Some(2) | Some(3)) {
                    let w = self.files.warning(
                        root.at_attr("version"),
                        &root.describe(),
                        format!(
                            "version {v:?}: glint reads Mitsuba 3 scenes; older parameter names are not translated"
                        ),
                    );
                    self.warnings.push(w);
                }
            }
        }
    }

    /// Every element with an `id`, anywhere in the tree.
    fn collect_ids(&mut self, node: &'a Node) -> Result<(), SceneError> {
        for c in &node.children {
            if c.tag != "ref" {
                if let Some(id) = c.get("id") {
                    if let Some(first) = self.ids.get(id) {
                        let (line, column) = self.files.line_col(first.at);
                        let first_file = self.files.name(first.at.file).to_string();
                        return Err(self.files.error(
                            c.at_attr("id"),
                            &c.describe(),
                            format!("duplicate id {id:?}: already used at {first_file}:{line}:{column}"),
                        ));
                    }
                    self.ids.insert(id.to_string(), c);
                }
            }
            self.collect_ids(c)?;
        }
        Ok(())
    }

    /// The element a `<ref id>` names.
    fn resolve(&mut self, r: &Node) -> Result<&'a Node, SceneError> {
        let Some(id) = r.get("id") else {
            return Err(self.error(r, "expected an `id` attribute"));
        };
        match self.ids.get(id) {
            Some(n) => {
                self.used_ids.insert(id.to_string());
                Ok(n)
            }
            None => {
                let mut known: Vec<&str> = self.ids.keys().map(String::as_str).collect();
                known.sort_unstable();
                let hint = suggest(id, &known).map_or(String::new(), |s| format!("; did you mean {s:?}?"));
                Err(self.files.error(
                    r.at_attr("id"),
                    &r.describe(),
                    format!("unknown reference id {id:?}: no element has this id{hint}"),
                ))
            }
        }
    }

    fn scene_children(mut self, root: &'a Node) -> Result<SceneFile, SceneError> {
        let mut settings = Settings {
            camera: None,
            render: RenderSettings {
                integrator: Integrator::Path,
                ..RenderSettings::default()
            },
        };
        let mut integrator_seen = false;
        let mut cameras = Vec::new();
        let mut shape_index = 0;
        for c in &root.children {
            match c.tag.as_str() {
                "integrator" => {
                    if integrator_seen {
                        self.warn(c, "a second integrator: ignored (glint uses the first)");
                        continue;
                    }
                    integrator_seen = true;
                    self.integrator(c, &mut settings.render)?;
                }
                "sensor" => self.sensor_child(c, &mut settings, &mut cameras)?,
                "shape" => {
                    shape_index += 1;
                    self.shape(c, shape_index)?;
                }
                "emitter" => self.emitter(c)?,
                // Declarations: made when referenced.
                "bsdf" | "texture" if c.get("id").is_some() => {}
                "bsdf" | "texture" => self.warn(c, "a top-level element without an `id` cannot be used: ignored"),
                "ref" => self.warn(c, "a reference at the top level of the scene: ignored"),
                "medium" | "phase" | "volume" => self.warn(
                    c,
                    "participating media are not supported: ignored (glint renders without the medium)",
                ),
                t if xml::PROPERTY_TAGS.contains(&t) => self.warn(c, "a parameter of the scene itself: ignored"),
                _ => self.warn(c, "unknown element: ignored"),
            }
        }
        self.finish(root, settings, cameras, integrator_seen)
    }

    /// A top-level `<sensor>`: the first sensor's film and sampler set the render; a later
    /// one (for --camera) brings its camera and image size alone; one glint cannot read is a
    /// warning, not an error, and is left out of the list.
    fn sensor_child(
        &mut self,
        c: &'a Node,
        settings: &mut Settings,
        cameras: &mut Vec<crate::cameras::NamedCamera>,
    ) -> Result<(), SceneError> {
        let mut later = Settings {
            camera: None,
            render: settings.render,
        };
        let camera = if cameras.is_empty() {
            self.sensor(c, settings)?;
            settings.camera
        } else {
            match self.sensor(c, &mut later) {
                Ok(()) => later.camera,
                Err(e) => {
                    self.warn(c, format!("{}; glint leaves this sensor out of the cameras", e.message));
                    None
                }
            }
        };
        if let Some(camera) = camera {
            let name = c
                .get("id")
                .map_or_else(|| format!("sensor {}", cameras.len()), String::from);
            cameras.push(crate::cameras::NamedCamera::new(name, camera));
        }
        Ok(())
    }

    /// After the scene's children: Mitsuba's defaults for what the file left out, warnings
    /// for what it declared but never used, and the loaded scene.
    fn finish(
        mut self,
        root: &'a Node,
        mut settings: Settings,
        mut cameras: Vec<crate::cameras::NamedCamera>,
        integrator_seen: bool,
    ) -> Result<SceneFile, SceneError> {
        if !integrator_seen {
            // Mitsuba's default integrator is a path tracer without a depth limit.
            settings.render.trace.max_depth = INFINITE_DEPTH;
            self.warn(
                root,
                format!("no <integrator>: Mitsuba's default (path, max_depth -1 = no limit) becomes glint's path tracer with max_depth {INFINITE_DEPTH}"),
            );
        }
        let camera = match settings.camera {
            Some(c) => c,
            None => {
                self.warn(
                    root,
                    "no <sensor>: glint uses Mitsuba's default camera (at the origin looking along +z, 768 x 576, 39.6 degrees horizontal field of view)",
                );
                let vfov = vfov_from(FovAxis::X, 39.597_755, 768.0 / 576.0);
                camera_from(DMat4::IDENTITY, vfov, 768, 576, &mut self.warnings, self.files, root)?
            }
        };
        // Area emitters declared with an id but never attached to a shape.
        let mut unused: Vec<(&String, &&Node)> = self
            .ids
            .iter()
            .filter(|(id, n)| n.tag == "emitter" && n.get("type") == Some("area") && !self.used_ids.contains(*id))
            .collect();
        unused.sort_by_key(|(_, n)| (n.at.file, n.at.offset));
        let unused: Vec<&Node> = unused.into_iter().map(|(_, n)| *n).collect();
        for n in unused {
            self.warn(n, "an area emitter that no shape references: ignored");
        }
        if let Some(env) = self.env_map.take() {
            self.scene.sky = Sky::Map(env);
        } else if self.sky_set {
            self.scene.sky = Sky::Constant(self.sky);
        }
        if cameras.is_empty() {
            cameras.push(crate::cameras::NamedCamera::new("default", camera));
        }
        Ok(SceneFile {
            scene: self.scene,
            camera,
            cameras,
            render: settings.render,
            tonemap: ToneMap::default(),
            exposure: 0.0,
            denoise: false,
            warnings: self.warnings,
            animation: None,
        })
    }

    fn integrator(&mut self, node: &'a Node, render: &mut RenderSettings) -> Result<(), SceneError> {
        let mut p = Props::new(node);
        let kind = node.get("type").unwrap_or("");
        let max_depth = p.int(self, "max_depth", -1)?;
        match kind {
            "path" => {}
            "direct" => {
                p.ignore(&["emitter_samples", "bsdf_samples", "shading_samples"]);
                self.warn(
                    node,
                    "direct illumination only: glint renders it with its path tracer at max_depth 2 (emitters seen directly plus one bounce of direct light)",
                );
                render.trace.max_depth = 2;
                p.finish(self);
                return Ok(());
            }
            "volpath" | "volpathmis" => self.warn(
                node,
                format!("{kind}: glint has no participating media and renders it with its path tracer"),
            ),
            _ => self.warn(node, format!("unknown integrator {kind:?}: glint uses its path tracer")),
        }
        let rr_depth = p.int(self, "rr_depth", 5)?;
        if rr_depth != 5 {
            self.warn(
                node,
                format!("rr_depth {rr_depth}: ignored (glint starts Russian roulette at its own depth)"),
            );
        }
        if p.boolean(self, "hide_emitters", false)? {
            self.warn(
                node,
                "hide_emitters is not supported: glint shows emitters seen directly",
            );
        }
        render.trace.max_depth = match max_depth {
            -1 => {
                self.warn(
                    node,
                    format!("max_depth -1 (no limit): glint stops paths after {INFINITE_DEPTH} segments"),
                );
                INFINITE_DEPTH
            }
            d if d < -1 => {
                return Err(self.error(
                    node,
                    format!("max_depth {d}: expected -1 (no limit) or a depth of at least 0"),
                ))
            }
            0 => {
                self.warn(
                    node,
                    "max_depth 0 renders black in Mitsuba: glint uses 1 (emitters seen directly)",
                );
                1
            }
            d if d > MAX_DEPTH => {
                self.warn(node, format!("max_depth {d}: glint stops at {MAX_DEPTH}"));
                MAX_DEPTH as u32
            }
            d => d as u32,
        };
        p.finish(self);
        Ok(())
    }

    fn sensor(&mut self, node: &'a Node, settings: &mut Settings) -> Result<(), SceneError> {
        let kind = node.get("type").unwrap_or("");
        let mut p = Props::new(node);
        match kind {
            "perspective" => {}
            "thinlens" => {
                p.ignore(&["aperture_radius"]);
                self.warn(node, "depth of field is not supported: glint renders a pinhole camera");
            }
            _ => {
                return Err(self.error(
                    node,
                    format!(
                    "unsupported sensor type {kind:?}: glint renders perspective (and thinlens, as a pinhole) sensors"
                ),
                ))
            }
        }
        // Film first: the field of view's axis needs its aspect.
        let (width, height) = match p.take_object(self, &["film"])? {
            Some(film) => self.film(film, &mut settings.render)?,
            None => (768, 576),
        };
        if let Some(sampler) = p.take_object(self, &["sampler"])? {
            self.sampler(sampler, &mut settings.render)?;
        } else {
            settings.render.spp = 4;
        }
        let vfov = self.sensor_vfov(node, &mut p, width as f64 / height as f64)?;
        // Clipping planes, focus distance, shutter: no part of a pinhole's still image.
        p.ignore(&[
            "near_clip",
            "far_clip",
            "focus_distance",
            "shutter_open",
            "shutter_close",
        ]);
        for name in ["principal_point_offset_x", "principal_point_offset_y"] {
            if let Some(off) = p.float_opt(self, name)? {
                if off != 0.0 {
                    self.warn(node, format!("{name} {off}: not supported, glint centres the image"));
                }
            }
        }
        let to_world = p.transform(self, "to_world")?.unwrap_or(DMat4::IDENTITY);
        p.finish(self);
        settings.camera = Some(camera_from(
            to_world,
            vfov,
            width,
            height,
            &mut self.warnings,
            self.files,
            node,
        )?);
        Ok(())
    }

    /// A sensor's vertical field of view, from `fov` and `fov_axis` or else `focal_length`.
    fn sensor_vfov(&mut self, node: &'a Node, p: &mut Props<'a>, aspect: f64) -> Result<f64, SceneError> {
        let axis_name = p.string(self, "fov_axis")?;
        let axis = match &axis_name {
            None => FovAxis::X,
            Some((name, n)) => match FovAxis::parse(name, aspect) {
                Some(a) => a,
                None => {
                    return Err(self.files.error(
                        n.at_attr("value"),
                        &n.describe(),
                        format!("unknown fov_axis {name:?}: expected one of \"x\", \"y\", \"diagonal\", \"smaller\", \"larger\""),
                    ))
                }
            },
        };
        let fov = p.float_opt(self, "fov")?;
        let focal = p.string(self, "focal_length")?;
        let (fov, axis) = match (fov, focal) {
            (Some(f), _) => (f, axis),
            (None, focal) => {
                let mm = match focal {
                    None => 50.0,
                    Some((text, n)) => text
                        .trim()
                        .trim_end_matches("mm")
                        .trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|f| *f > 0.0)
                        .ok_or_else(|| {
                            self.files.error(
                                n.at_attr("value"),
                                &n.describe(),
                                format!("expected a focal length like \"50mm\", found {text:?}"),
                            )
                        })?,
                };
                // Mitsuba: the diagonal field of view of a 36 x 24 mm film.
                (
                    2.0 * ((36.0f64.hypot(24.0)) / (2.0 * mm)).atan().to_degrees(),
                    FovAxis::Diagonal,
                )
            }
        };
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.error(node, format!("fov {fov}: expected degrees between 0 and 180")));
        }
        Ok(vfov_from(axis, fov, aspect))
    }

    fn film(&mut self, node: &'a Node, render: &mut RenderSettings) -> Result<(u32, u32), SceneError> {
        let kind = node.get("type").unwrap_or("");
        if kind != "hdrfilm" {
            self.warn(node, format!("film type {kind:?}: glint reads it as an hdrfilm"));
        }
        let mut p = Props::new(node);
        let width = p.int(self, "width", 768)?;
        let height = p.int(self, "height", 576)?;
        for (v, name) in [(width, "width"), (height, "height")] {
            if !(1..=MAX_IMAGE_SIDE).contains(&v) {
                return Err(self.error(node, format!("film {name} {v}: expected 1 to {MAX_IMAGE_SIDE} pixels")));
            }
        }
        if width * height > MAX_PIXELS {
            return Err(self.error(
                node,
                format!("the image is too large: {width} x {height} pixels, at most {MAX_PIXELS} in all"),
            ));
        }
        match p.take_object(self, &["rfilter"])? {
            None => {
                // Mitsuba's default: a Gaussian of stddev 0.5 out to 4 stddev.
                render.filter = Filter::Gaussian {
                    radius: 2.0,
                    sigma: 0.5,
                };
            }
            Some(f) => {
                let ft = f.get("type").unwrap_or("");
                let mut fp = Props::new(f);
                render.filter = match ft {
                    "box" => Filter::Box { radius: 0.5 },
                    "tent" => Filter::Triangle {
                        radius: fp.float(self, "radius", 1.0)? as f32,
                    },
                    "gaussian" => {
                        let sigma = fp.float(self, "stddev", 0.5)? as f32;
                        Filter::Gaussian {
                            radius: 4.0 * sigma,
                            sigma,
                        }
                    }
                    "mitchell" => Filter::Mitchell {
                        radius: 2.0,
                        b: fp.float(self, "B", 1.0 / 3.0)? as f32,
                        c: fp.float(self, "C", 1.0 / 3.0)? as f32,
                    },
                    _ => {
                        self.warn(
                            f,
                            format!("{ft:?} reconstruction filter is not supported: glint uses a box filter"),
                        );
                        fp.ignore(&["radius", "lobes", "B", "C", "stddev"]);
                        Filter::Box { radius: 0.5 }
                    }
                };
                if let Err(e) = render.filter.validate() {
                    return Err(self.error(f, e));
                }
                fp.finish(self);
            }
        }
        // Output formats: no difference to the image.
        p.ignore(&[
            "pixel_format",
            "component_format",
            "file_format",
            "banner",
            "sample_border",
            "compensate",
        ]);
        for name in ["crop_offset_x", "crop_offset_y", "crop_width", "crop_height"] {
            if let Some(c) = p.take(name) {
                self.warn(c, "cropping is not supported: glint renders the whole image");
            }
        }
        p.finish(self);
        Ok((width as u32, height as u32))
    }

    fn sampler(&mut self, node: &'a Node, render: &mut RenderSettings) -> Result<(), SceneError> {
        let kind = node.get("type").unwrap_or("");
        let mut p = Props::new(node);
        if kind != "independent" {
            self.warn(
                node,
                format!("sampler {kind:?}: glint draws independent random samples (the sample count is kept)"),
            );
            p.ignore(&["jitter", "scramble_seed", "dimension"]);
        }
        let spp = p.int(self, "sample_count", 4)?;
        if !(1..=MAX_SPP).contains(&spp) {
            return Err(self.error(node, format!("sample_count {spp}: expected 1 to {MAX_SPP}")));
        }
        render.spp = spp as u32;
        let seed = p.int(self, "seed", 0)?;
        if seed < 0 {
            return Err(self.error(node, format!("seed {seed}: expected a number of at least 0")));
        }
        render.seed = seed as u64;
        p.finish(self);
        Ok(())
    }

    /// The material of a BSDF element, made once per element.
    fn material(&mut self, node: &'a Node) -> Result<(MaterialId, bool), SceneError> {
        if let Some(&m) = self.materials.get(&node.at) {
            return Ok(m);
        }
        let (material, two_sided) = bsdf::bsdf(self, node, 0)?;
        let name = node
            .get("id")
            .map_or_else(|| format!("{} bsdf", node.get("type").unwrap_or("")), str::to_string);
        let id = self.scene.add_material(name, material);
        self.materials.insert(node.at, (id, two_sided));
        Ok((id, two_sided))
    }

    fn default_material(&mut self) -> MaterialId {
        *self.default_material.get_or_insert_with(|| {
            self.scene.add_material(
                "default (diffuse 0.5)",
                Material::Diffuse {
                    albedo: Texture::Constant(Vec3::splat(0.5)),
                },
            )
        })
    }

    fn shape(&mut self, node: &'a Node, index: usize) -> Result<(), SceneError> {
        let kind = node.get("type").unwrap_or("");
        let mut p = Props::new(node);
        let to_world = p.transform(self, "to_world")?.unwrap_or(DMat4::IDENTITY);
        let flip = p.boolean(self, "flip_normals", false)?;
        let name = node.get("id").map_or_else(|| format!("{kind} {index}"), str::to_string);
        let shape = match kind {
            "obj" | "ply" => self.mesh_file(node, &mut p, kind, to_world, flip)?,
            "sphere" => {
                let center = p.point(self, "center")?.unwrap_or(DVec3::ZERO);
                let radius = p.float(self, "radius", 1.0)?;
                if radius <= 0.0 {
                    return Err(self.error(node, format!("sphere radius {radius}: expected more than 0")));
                }
                if flip {
                    self.warn(
                        node,
                        "flip_normals on a sphere is not supported: ignored (normals point outwards)",
                    );
                }
                let m = to_world * DMat4::from_translation(center) * DMat4::from_scale(DVec3::splat(radius));
                sphere_shape(m).ok_or_else(|| self.error(node, "the sphere's transform is not invertible"))?
            }
            "rectangle" => {
                let corner = to_world.transform_point3(DVec3::new(-1.0, -1.0, 0.0));
                let mut u = to_world.transform_vector3(DVec3::new(2.0, 0.0, 0.0));
                let mut v = to_world.transform_vector3(DVec3::new(0.0, 2.0, 0.0));
                // The normal (u x v) follows Mitsuba's transformed normal: a mirroring
                // transform or flip_normals turns it around.
                if (to_world.determinant() < 0.0) != flip {
                    std::mem::swap(&mut u, &mut v);
                }
                match Quad::new(corner.as_vec3(), u.as_vec3(), v.as_vec3()) {
                    Some(q) => Some(Shape::Quad(q)),
                    None => {
                        self.warn(node, "the rectangle has no area after its transform: skipped");
                        None
                    }
                }
            }
            "cube" => {
                let (pos, tris) = cube();
                self.mesh(node, pos, tris, None, None, to_world, flip)?
            }
            "disk" => {
                let (pos, tris) = disk(DISK_SEGMENTS);
                self.mesh(node, pos, tris, None, None, to_world, flip)?
            }
            _ => {
                self.warn(node, format!("shape type {kind:?} is not supported: skipped"));
                return Ok(());
            }
        };
        let material = match p.take_object(self, &["bsdf"])? {
            Some(b) => Some(self.material(b)?),
            None => None,
        };
        let emitter = p.take_object(self, &["emitter"])?;
        let radiance = match emitter {
            Some(e) => self.area_emitter(e)?,
            None => None,
        };
        p.finish(self);
        let Some(shape) = shape else { return Ok(()) };
        let (material, two_sided) = match material {
            Some(m) => m,
            // Mitsuba's default BSDF: a one-sided diffuse of reflectance 0.5.
            None => (self.default_material(), false),
        };
        let id = self.scene.add_object(name, shape, material);
        self.scene.objects[id as usize].two_sided = two_sided;
        if let (Some(radiance), Some(e)) = (radiance, emitter) {
            if self.scene.add_emitter(id, radiance, false).is_none() {
                self.warn(e, "this shape cannot emit in glint (no area, or a non-uniformly scaled sphere): the emitter is ignored");
            }
        }
        Ok(())
    }

    /// An `obj` or `ply` shape: its mesh file, smoothed as Mitsuba does without normals.
    fn mesh_file(
        &mut self,
        node: &'a Node,
        p: &mut Props<'a>,
        kind: &str,
        to_world: DMat4,
        flip: bool,
    ) -> Result<Option<Shape>, SceneError> {
        let (filename, fnode) = p
            .string(self, "filename")?
            .ok_or_else(|| self.error(node, "expected a <string name=\"filename\">"))?;
        let face_normals = p.boolean(self, "face_normals", false)?;
        let path = self.files.resolve(node.at.file, &filename);
        let data = if kind == "obj" {
            let flip_v = p.boolean(self, "flip_tex_coords", true)?;
            read_obj_merged(&path, flip_v).map_err(|m| self.error(fnode, m))?
        } else {
            let d =
                ply::read_ply(&path).map_err(|e| self.files.error(fnode.at, &fnode.describe(), format!("{}", e)))?;
            let uvs = d.uvs.map(|uvs| uvs.into_iter().map(glint_uv).collect());
            (d.positions, d.triangles, d.normals, uvs)
        };
        let (pos, tris, normals, uvs) = data;
        // Without normals in the file, Mitsuba smooths the mesh (angle-weighted vertex
        // normals) unless face_normals is set.
        let normals = match (face_normals, normals) {
            (true, _) => None,
            (false, Some(n)) => Some(n),
            (false, None) => Some(vertex_normals(&pos, &tris)),
        };
        self.mesh(node, pos, tris, normals, uvs, to_world, flip)
    }

    /// The radiance of an area emitter attached to a shape.
    fn area_emitter(&mut self, node: &'a Node) -> Result<Option<Vec3>, SceneError> {
        let kind = node.get("type").unwrap_or("");
        if kind != "area" {
            self.warn(
                node,
                format!("{kind:?} emitter inside a shape is not supported: ignored"),
            );
            return Ok(None);
        }
        let mut p = Props::new(node);
        let radiance = p.color(self, "radiance", ColorUse::Emission)?.unwrap_or(Vec3::ONE);
        p.ignore(&["sampling_weight"]);
        p.finish(self);
        Ok(Some(radiance))
    }

    #[allow(clippy::too_many_arguments)]
    fn mesh(
        &mut self,
        node: &Node,
        positions: Vec<Vec3>,
        mut triangles: Vec<[u32; 3]>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        m: DMat4,
        flip: bool,
    ) -> Result<Option<Shape>, SceneError> {
        let positions: Vec<Vec3> = positions
            .iter()
            .map(|p| m.transform_point3(p.as_dvec3()).as_vec3())
            .collect();
        let normal_matrix = m.inverse().transpose();
        let sign = if flip { -1.0 } else { 1.0 };
        let normals = normals.map(|ns| {
            ns.iter()
                .map(|n| (normal_matrix.transform_vector3(n.as_dvec3()).normalize_or_zero() * sign).as_vec3())
                .collect()
        });
        if flip {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        let (mesh, report) =
            Mesh::new(positions, triangles, normals, uvs).map_err(|e| self.error(node, e.to_string()))?;
        if report.skipped() > 0 {
            self.warn(node, format!("{report}"));
        }
        if mesh.triangle_count() == 0 {
            self.warn(node, "the mesh has no triangles that can be rendered: skipped");
            return Ok(None);
        }
        Ok(Some(Shape::Mesh(Arc::new(mesh))))
    }

    fn emitter(&mut self, node: &'a Node) -> Result<(), SceneError> {
        let kind = node.get("type").unwrap_or("");
        let name = node.get("id").map_or_else(|| format!("{kind} emitter"), str::to_string);
        let mut p = Props::new(node);
        p.ignore(&["sampling_weight"]);
        match kind {
            "area" => {
                if node.get("id").is_none() {
                    self.warn(node, "an area emitter outside a shape without an `id`: ignored");
                }
                // Read when a shape references it.
                return Ok(());
            }
            "point" => {
                let intensity = p.color(self, "intensity", ColorUse::Emission)?.unwrap_or(Vec3::ONE);
                let to_world = p.transform(self, "to_world")?;
                let position = match p.point(self, "position")? {
                    Some(pos) => pos,
                    None => to_world.unwrap_or(DMat4::IDENTITY).transform_point3(DVec3::ZERO),
                };
                self.scene.add_light(
                    name,
                    Light::Point {
                        position: position.as_vec3(),
                        intensity,
                    },
                );
            }
            "spot" => self.spot(node, &mut p, name)?,
            "directional" => {
                let irradiance = p.color(self, "irradiance", ColorUse::Emission)?.unwrap_or(Vec3::ONE);
                let m = p.transform(self, "to_world")?;
                let direction = match p.point(self, "direction")? {
                    Some(d) => d,
                    None => m.unwrap_or(DMat4::IDENTITY).transform_vector3(DVec3::Z),
                };
                let direction = direction
                    .try_normalize()
                    .ok_or_else(|| self.error(node, "the directional light has no direction (a zero vector)"))?;
                self.scene.add_light(
                    name,
                    Light::Directional {
                        direction: direction.as_vec3(),
                        irradiance,
                    },
                );
            }
            "constant" => {
                let radiance = p.color(self, "radiance", ColorUse::Emission)?.unwrap_or(Vec3::ONE);
                if self.env_map.is_some() {
                    self.warn(
                        node,
                        "a constant emitter besides an environment map: glint's sky is the map alone, this radiance is ignored",
                    );
                } else {
                    if self.sky_set {
                        self.warn(node, "a second environment emitter: glint adds their radiance");
                    }
                    self.sky += radiance;
                    self.sky_set = true;
                }
            }
            "envmap" => self.envmap(node, &mut p)?,
            _ => {
                self.warn(node, format!("emitter type {kind:?} is not supported: ignored"));
                return Ok(());
            }
        }
        p.finish(self);
        Ok(())
    }

    /// A spot light: Mitsuba's cone along +z of `to_world`, `cutoff_angle` and `beam_width`.
    fn spot(&mut self, node: &'a Node, p: &mut Props<'a>, name: String) -> Result<(), SceneError> {
        let intensity = p.color(self, "intensity", ColorUse::Emission)?.unwrap_or(Vec3::ONE);
        let cutoff = p.float(self, "cutoff_angle", 20.0)?;
        let beam = p.float(self, "beam_width", cutoff * 0.75)?;
        let m = p.transform(self, "to_world")?.unwrap_or(DMat4::IDENTITY);
        let position = m.transform_point3(DVec3::ZERO);
        let direction = m
            .transform_vector3(DVec3::Z)
            .try_normalize()
            .ok_or_else(|| self.error(node, "the spot light's transform has no direction"))?;
        if !(cutoff > 0.0 && cutoff <= 180.0) {
            return Err(self.error(node, format!("cutoff_angle {cutoff}: expected degrees in (0, 180]")));
        }
        self.warn(
            node,
            "the falloff from beam_width to cutoff_angle is glint's (smooth in the cosine), not Mitsuba's (linear in the angle)",
        );
        self.scene.add_light(
            name,
            Light::Spot {
                position: position.as_vec3(),
                direction: direction.as_vec3(),
                intensity,
                cos_falloff_start: (beam.min(cutoff).to_radians().cos()) as f32,
                cos_cutoff: cutoff.to_radians().cos() as f32,
            },
        );
        Ok(())
    }

    /// An `envmap` emitter: the first becomes the sky (a `constant` emitter's radiance is
    /// then dropped, with a warning); later ones warn.
    fn envmap(&mut self, node: &'a Node, p: &mut Props<'a>) -> Result<(), SceneError> {
        let (file, fnode) = p
            .string(self, "filename")?
            .ok_or_else(|| self.error(node, "expected a <string name=\"filename\"> (the environment map)"))?;
        let scale = p.float(self, "scale", 1.0)?;
        let to_world = p.transform(self, "to_world")?.unwrap_or(DMat4::IDENTITY);
        if let Some((filter, f)) = p.string(self, "filter_type")? {
            if filter != "bilinear" {
                self.warn(
                    f,
                    format!("filter_type {filter:?} is not supported: glint interpolates the map bilinearly"),
                );
            }
        }
        // Sampling only: no difference to the expected image.
        p.ignore(&["mis_compensation"]);
        let path = self.files.resolve(fnode.at.file, &file);
        let map = self.images.env_map(&path, scale as f32).map_err(|e| {
            self.files.error(
                fnode.at_attr("value"),
                &fnode.describe(),
                format!("environment map: {e}"),
            )
        })?;
        if map.bad_texels() > 0 {
            self.warn(
                fnode,
                format!(
                    "{} texels of {file:?} are negative, infinite or NaN: glint reads them as black",
                    map.bad_texels()
                ),
            );
        }
        if self.env_map.is_some() {
            self.warn(
                node,
                "a second environment map: glint uses the first, this one is ignored",
            );
        } else {
            if self.sky_set && self.sky != Vec3::ZERO {
                self.warn(
                    node,
                    format!("an environment map besides a constant emitter: glint's sky is the map alone, the constant radiance {} is ignored", self.sky),
                );
            }
            // The map's frame is Mitsuba's envmap frame exactly (see glint_core::envmap):
            // to_world's linear part places it (Environment keeps only its rotation).
            let m = glam::DMat3::from_mat4(to_world).as_mat3();
            self.env_map = Some(Environment::new(map, m));
        }
        self.sky_set = true;
        Ok(())
    }
}

/// Which extent of the image Mitsuba's `fov` spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    X,
    Y,
    Diagonal,
}

impl FovAxis {
    /// `smaller` and `larger` become `x` or `y` by the aspect (width / height), as in Mitsuba.
    pub fn parse(name: &str, aspect: f64) -> Option<FovAxis> {
        Some(match name {
            "x" => FovAxis::X,
            "y" => FovAxis::Y,
            "diagonal" => FovAxis::Diagonal,
            "smaller" if aspect > 1.0 => FovAxis::Y,
            "smaller" => FovAxis::X,
            "larger" if aspect > 1.0 => FovAxis::X,
            "larger" => FovAxis::Y,
            _ => return None,
        })
    }
}

/// glint's vertical field of view (degrees) for Mitsuba's `fov` (degrees) along `axis`, with
/// `aspect` = width / height: tan(v/2) = tan(x/2) / aspect = tan(d/2) / sqrt(1 + aspect^2).
pub fn vfov_from(axis: FovAxis, fov: f64, aspect: f64) -> f64 {
    let t = (fov.to_radians() * 0.5).tan();
    let tv = match axis {
        FovAxis::X => t / aspect,
        FovAxis::Y => t,
        FovAxis::Diagonal => t / (1.0 + aspect * aspect).sqrt(),
    };
    2.0 * tv.atan().to_degrees()
}

/// A pinhole camera from a Mitsuba sensor's `to_world`: camera space looks along +z with +y
/// up, and Mitsuba's image x runs along camera -x (to_world's first column points to the
/// image's left).
fn camera_from(
    to_world: DMat4,
    vfov: f64,
    width: u32,
    height: u32,
    warnings: &mut Vec<String>,
    files: &Files,
    node: &Node,
) -> Result<Camera, SceneError> {
    let eye = to_world.transform_point3(DVec3::ZERO);
    let forward = to_world.transform_vector3(DVec3::Z).normalize_or_zero();
    let up = to_world.transform_vector3(DVec3::Y).normalize_or_zero();
    let left = to_world.transform_vector3(DVec3::X).normalize_or_zero();
    // glint's image right is forward x up; Mitsuba's is -left.
    if forward.cross(up).dot(-left) < 0.0 {
        warnings.push(files.warning(
            node.at,
            &node.describe(),
            "the sensor's to_world mirrors the image (a left-handed camera frame): glint renders it unmirrored",
        ));
    }
    Camera::new(
        eye.as_vec3(),
        (eye + forward).as_vec3(),
        up.as_vec3(),
        vfov as f32,
        width,
        height,
    )
    .map_err(|e| files.error(node.at, &node.describe(), format!("cannot make the camera: {e}")))
}

/// A sphere placed by `m` (the unit sphere's transform): an analytic sphere when `m` is a
/// similarity, a transformed instance otherwise.
fn sphere_shape(m: DMat4) -> Option<Option<Shape>> {
    let (x, y, z) = (m.x_axis.truncate(), m.y_axis.truncate(), m.z_axis.truncate());
    let r = x.length();
    let similar = r > 0.0
        && (y.length() - r).abs() <= 1e-6 * r
        && (z.length() - r).abs() <= 1e-6 * r
        && x.dot(y).abs() <= 1e-6 * r * r
        && x.dot(z).abs() <= 1e-6 * r * r
        && y.dot(z).abs() <= 1e-6 * r * r;
    let center = m.transform_point3(DVec3::ZERO);
    if similar && center.is_finite() && r.is_finite() {
        return Some(Some(Shape::Sphere(Sphere::new(center.as_vec3(), r as f32))));
    }
    let affine = Affine3A::from_mat4(m.as_mat4());
    let unit = Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0));
    Instance::new(unit, affine).map(|i| Some(Shape::Instance(Arc::new(i))))
}

/// glint's uv for Mitsuba's: Mitsuba's bitmap textures put v = 0 at the image's first (top) row
/// (Dr.Jit's texture lookup), glint's at its bottom row (see glint_core::image_texture), so v
/// turns over; u is the same.
fn glint_uv(uv: Vec2) -> Vec2 {
    Vec2::new(uv.x, 1.0 - uv.y)
}

type MeshParts = (Vec<Vec3>, Vec<[u32; 3]>, Option<Vec<Vec3>>, Option<Vec<Vec2>>);

/// An OBJ file as one mesh (Mitsuba merges its objects), without its materials; uvs in glint's
/// convention (see [`glint_uv`]).
fn read_obj_merged(path: &Path, flip_v: bool) -> Result<MeshParts, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..tobj::LoadOptions::default()
    };
    let (models, _materials) =
        tobj::load_obj(path, &options).map_err(|e| format!("cannot load the OBJ file {}: {e}", path.display()))?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let all_normals = models.iter().all(|m| !m.mesh.normals.is_empty());
    let all_uvs = models.iter().all(|m| !m.mesh.texcoords.is_empty());
    for model in &models {
        let m = &model.mesh;
        let base = positions.len() as u32;
        let count = m.positions.len() / 3;
        positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if all_normals {
            normals.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2])));
            normals.resize(positions.len(), Vec3::ZERO);
        }
        if all_uvs {
            uvs.extend(
                m.texcoords
                    .chunks_exact(2)
                    // Mitsuba's v is 1 - the file's with flip_tex_coords; glint's is 1 - Mitsuba's.
                    .map(|t| Vec2::new(t[0], if flip_v { t[1] } else { 1.0 - t[1] })),
            );
            uvs.resize(positions.len(), Vec2::ZERO);
        }
        for t in m.indices.chunks_exact(3) {
            // Out-of-range indices are dropped by Mesh::new (counted in its report).
            let idx = |i: u32| if (i as usize) < count { base + i } else { u32::MAX };
            triangles.push([idx(t[0]), idx(t[1]), idx(t[2])]);
        }
    }
    let normals = (all_normals && !positions.is_empty()).then_some(normals);
    let uvs = (all_uvs && !positions.is_empty()).then_some(uvs);
    Ok((positions, triangles, normals, uvs))
}

/// Mitsuba's `recompute_vertex_normals`: each face's unit normal, weighted by the face's
/// angle at the vertex (zero vectors where no face has area: Mesh::new then uses the face
/// normal).
fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [Some(&p0), Some(&p1), Some(&p2)] = t.map(|i| positions.get(i as usize)) else {
            continue;
        };
        let Some(n) = (p1 - p0).cross(p2 - p0).try_normalize() else {
            continue;
        };
        let corners = [(p0, p1, p2), (p1, p2, p0), (p2, p0, p1)];
        for (k, (a, b, c)) in corners.into_iter().enumerate() {
            let (Some(d0), Some(d1)) = ((b - a).try_normalize(), (c - a).try_normalize()) else {
                continue;
            };
            let angle = d0.dot(d1).clamp(-1.0, 1.0).acos();
            if angle.is_finite() {
                normals[t[k] as usize] += n * angle;
            }
        }
    }
    for n in &mut normals {
        *n = n.normalize_or_zero();
    }
    normals
}

/// Mitsuba's `cube`: [-1, 1]^3, faces outwards.
fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let n = Vec3::from_array(std::array::from_fn(|i| if i == axis { sign } else { 0.0 }));
            let u = Vec3::from_array(std::array::from_fn(|i| if i == (axis + 1) % 3 { 1.0 } else { 0.0 }));
            let v = n.cross(u);
            let base = positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                positions.push(n + u * a + v * b);
            }
            triangles.push([base, base + 1, base + 2]);
            triangles.push([base, base + 2, base + 3]);
        }
    }
    (positions, triangles)
}

/// Mitsuba's `disk` (radius 1 in the z = 0 plane, facing +z) as a fan of `n` triangles.
fn disk(n: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut positions = vec![Vec3::ZERO];
    for i in 0..n {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        positions.push(Vec3::new(a.cos(), a.sin(), 0.0));
    }
    let triangles = (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect();
    (positions, triangles)
}
