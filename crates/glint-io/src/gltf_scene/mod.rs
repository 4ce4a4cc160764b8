//! glTF 2.0 scenes (.gltf with external or embedded buffers, .glb), read into glint's
//! scene: the default scene's node hierarchy (matrix or TRS, parent to child), meshes (every
//! triangle primitive; strips and fans converted), metallic-roughness materials with their
//! textures, normal maps, emission (as area lights), perspective cameras and
//! KHR_lights_punctual lights. `docs/formats.md` says what is read, what is converted
//! and how, and what is ignored with a warning.
//!
//! The gltf crate parses and validates the JSON (indices in range, enums known); everything
//! that reads bytes ([`data`]) checks offsets, strides and counts against the data before
//! reading or allocating. Nothing here panics on any input.

mod animation;
mod data;
mod deform;

use crate::cameras::NamedCamera;
use crate::image_in::{load_texture, load_texture_from_memory};
use crate::image_out::ToneMap;
use crate::mesh_file::{add_viewer_lights, frame};
use crate::scene_file::{SceneError, SceneFile, DEFAULT_FOV, DEFAULT_HEIGHT, DEFAULT_WIDTH};
use data::{read_accessor, resolve_uri, Buffers, UriData};
use glam::{Affine3A, Mat4, Quat, Vec2, Vec3};
use glint_core::camera::Camera;
use glint_core::image_texture::{ImageTexture, Wrap};
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::{Material, NormalMap};
use glint_core::mesh::Mesh;
use glint_core::render::RenderSettings;
use glint_core::scene::{MaterialId, Scene};
use glint_core::shape::{Instance, Shape};
use glint_core::texture::Texture;
use gltf::json;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::{Checked, Validate};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The extensions glint reads (others in `extensionsRequired` are an error; in
/// `extensionsUsed`, a warning).
pub const SUPPORTED_EXTENSIONS: [&str; 4] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_transmission",
];

/// Known and deliberately ignored, with a warning where it is used (not in `extensionsUsed`).
const TEXTURE_TRANSFORM: &str = "KHR_texture_transform";

/// The deepest node hierarchy followed.
const MAX_DEPTH: usize = 1024;

/// An error before the file name is attached.
#[derive(Debug)]
pub(crate) struct Fail {
    line: usize,
    column: usize,
    field: String,
    message: String,
}

impl Fail {
    fn at(field: impl Into<String>, message: impl Into<String>) -> Fail {
        Fail {
            line: 0,
            column: 0,
            field: field.into(),
            message: message.into(),
        }
    }

    fn into_error(self, file: &str) -> SceneError {
        SceneError {
            file: file.to_string(),
            line: self.line,
            column: self.column,
            field: self.field,
            message: self.message,
        }
    }
}

/// Reads a .gltf or .glb file; relative buffer and image URIs resolve against its folder.
pub fn load_gltf(path: &Path) -> Result<SceneFile, SceneError> {
    let file = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|e| Fail::at("", format!("cannot read the file: {e}")).into_error(&file))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_gltf(&bytes, &file, dir)
}

/// Parses a glTF document (.gltf JSON or .glb bytes). `file` names it in errors and
/// warnings; `dir` is the folder relative URIs resolve against.
pub fn parse_gltf(bytes: &[u8], file: &str, dir: &Path) -> Result<SceneFile, SceneError> {
    parse_gltf_at(bytes, file, dir, 0.0)
}

/// [`parse_gltf`] with the nodes' animations evaluated at `time` seconds. An animated
/// file's [`SceneFile::animation`] keeps the bytes, to evaluate it at other times.
pub fn parse_gltf_at(bytes: &[u8], file: &str, dir: &Path, time: f32) -> Result<SceneFile, SceneError> {
    let mut sf = parse(bytes, file, dir, time).map_err(|f| f.into_error(file))?;
    if let Some(a) = &mut sf.animation {
        a.source = crate::scene::AnimSource::Gltf {
            bytes: bytes.into(),
            file: file.to_string(),
            dir: dir.to_path_buf(),
        };
    }
    Ok(sf)
}

fn parse(bytes: &[u8], file: &str, dir: &Path, time: f32) -> Result<SceneFile, Fail> {
    let (json_bytes, bin) = if bytes.starts_with(b"glTF") {
        let glb = data::split_glb(bytes).map_err(|m| Fail::at("", m))?;
        (glb.json, glb.bin)
    } else {
        (bytes, None)
    };
    let root: json::Root = json::deserialize::from_slice(json_bytes).map_err(|e| Fail {
        line: e.line(),
        column: e.column(),
        field: String::new(),
        message: if bytes.starts_with(b"glTF") {
            format!("in the .glb's JSON chunk: {e}")
        } else {
            e.to_string()
        },
    })?;
    let unsupported: Vec<&str> = root
        .extensions_required
        .iter()
        .map(String::as_str)
        .filter(|e| !SUPPORTED_EXTENSIONS.contains(e))
        .collect();
    if !unsupported.is_empty() {
        return Err(Fail::at(
            "extensionsRequired",
            format!(
                "the asset requires {}, which glint does not support (glint reads {})",
                unsupported.join(", "),
                SUPPORTED_EXTENSIONS.join(", ")
            ),
        ));
    }
    // gltf-json's validation indexes the accessors by POSITION without a check: check first.
    for (mi, m) in root.meshes.iter().enumerate() {
        for (pi, p) in m.primitives.iter().enumerate() {
            if let Some(a) = p.attributes.get(&Checked::Valid(Semantic::Positions)) {
                if a.value() >= root.accessors.len() {
                    return Err(Fail::at(
                        format!("meshes[{mi}].primitives[{pi}].attributes[\"POSITION\"]"),
                        format!("index out of range: accessor {} does not exist", a.value()),
                    ));
                }
            }
        }
    }
    let mut errors = Vec::new();
    root.validate(&root, json::Path::new, &mut |path, error| {
        let path = path();
        // POSITION's min and max are required by the spec, but glint does not need them, and
        // a missing POSITION is a warning (the primitive is skipped).
        let lenient = path.0.ends_with("[\"POSITION\"].min")
            || path.0.ends_with("[\"POSITION\"].max")
            || (path.0.ends_with("[\"POSITION\"]") && error == json::validation::Error::Missing);
        if !lenient {
            errors.push((path, error));
        }
    });
    if let Some((path, error)) = errors.first() {
        let more = match errors.len() {
            1 => String::new(),
            n => format!(" (and {} more problems)", n - 1),
        };
        let what = match error {
            json::validation::Error::IndexOutOfBounds => "index out of range",
            json::validation::Error::Invalid => "invalid value",
            json::validation::Error::Missing => "required value missing",
            json::validation::Error::Oversize => "size exceeds the system's limits",
            json::validation::Error::Unsupported => "unsupported",
        };
        return Err(Fail::at(path.to_string(), format!("{what}{more}")));
    }
    let buffers = Buffers::load(&root, bin, dir)?;
    let mut warnings = Vec::new();
    let anims = animation::read(&root, &buffers, &mut |path, message| {
        warnings.push(format!("{file}: {path}: {message}"))
    })?;
    let mut loader = Loader {
        file,
        dir,
        root: &root,
        buffers,
        scene: Scene::new(),
        warnings,
        anims,
        time,
        textures: HashMap::new(),
        materials: HashMap::new(),
        meshes: HashMap::new(),
        bases: HashMap::new(),
        skins: HashMap::new(),
        parents: parents(&root),
        cameras: Vec::new(),
        lights: 0,
    };
    loader.run()?;
    loader.finish()
}

/// Each node's parent (the first that lists it as a child), for joints' world transforms.
fn parents(root: &json::Root) -> Vec<Option<usize>> {
    let mut parents = vec![None; root.nodes.len()];
    for (i, n) in root.nodes.iter().enumerate() {
        for c in n.children.iter().flatten() {
            if let Some(p @ None) = parents.get_mut(c.value()) {
                *p = Some(i);
            }
        }
    }
    parents
}

/// A primitive as the file gives it (its rest pose): what its meshes are built from.
struct Base {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    colors: Option<Vec<Vec3>>,
    /// Every triangle of the primitive, in file order (the mesh drops the unusable ones).
    triangles: Vec<[u32; 3]>,
    targets: Vec<deform::Target>,
    cull_back_faces: bool,
}

/// What a loaded material adds to the objects that use it.
#[derive(Clone)]
struct MatInfo {
    id: MaterialId,
    emission: Option<Vec3>,
    /// The emission's texture (sRGB decoded, TEXCOORD_0): radiance = `emission` x texel.
    emission_texture: Option<Arc<ImageTexture>>,
    double_sided: bool,
}

struct Loader<'a> {
    file: &'a str,
    dir: &'a Path,
    root: &'a json::Root,
    buffers: Buffers<'a>,
    scene: Scene,
    warnings: Vec<String>,
    /// The nodes' animations, evaluated at `time` (seconds).
    anims: animation::NodeAnimations,
    time: f32,
    /// By image, sRGB decoding, and wrap along s and t.
    textures: HashMap<(usize, bool, Wrap, Wrap), Arc<ImageTexture>>,
    materials: HashMap<Option<usize>, MatInfo>,
    meshes: HashMap<(usize, usize), Option<Arc<Mesh>>>,
    /// The primitives as read, by (mesh, primitive).
    bases: HashMap<(usize, usize), Option<Arc<Base>>>,
    /// Joint matrices at `time`, by skin.
    skins: HashMap<usize, Arc<[Mat4]>>,
    parents: Vec<Option<usize>>,
    /// The camera nodes met, in traversal order (the first is the one rendered).
    cameras: Vec<NamedCamera>,
    lights: usize,
}

fn finite_affine(m: &Affine3A) -> bool {
    m.matrix3.is_finite() && m.translation.is_finite()
}

fn local_transform(node: &json::Node) -> Mat4 {
    if let Some(m) = node.matrix {
        return Mat4::from_cols_array(&m);
    }
    let t = node.translation.map_or(Vec3::ZERO, Vec3::from);
    let r = node
        .rotation
        .map_or(Quat::IDENTITY, |q| Quat::from_array(q.0).normalize());
    let s = node.scale.map_or(Vec3::ONE, Vec3::from);
    Mat4::from_scale_rotation_translation(s, r, t)
}

impl Loader<'_> {
    /// The node's transform at the loader's time: its animated parts sampled, the others
    /// as the node gives them. glTF forbids animating a node given by a matrix.
    fn local_transform(&mut self, n: usize, node: &json::Node) -> Mat4 {
        if node.matrix.is_some() && self.anims.by_node.contains_key(&n) {
            self.warn(
                format!("nodes[{n}].matrix"),
                "an animated node must not have a matrix (glTF 2.0, 5.25); glint ignores its animation",
            );
        }
        self.pose(n, node)
    }

    /// [`Loader::local_transform`] without the warning (for joints, met again and again).
    fn pose(&self, n: usize, node: &json::Node) -> Mat4 {
        let Some(anim) = self.anims.by_node.get(&n).filter(|_| node.matrix.is_none()) else {
            return local_transform(node);
        };
        let rest = glint_core::animation::Trs {
            translation: node.translation.map_or(Vec3::ZERO, Vec3::from),
            rotation: node
                .rotation
                .map_or(Quat::IDENTITY, |q| Quat::from_array(q.0).normalize()),
            scale: node.scale.map_or(Vec3::ONE, Vec3::from),
        };
        Mat4::from(anim.at(self.time, rest).matrix())
    }

    fn warn(&mut self, path: impl AsRef<str>, message: impl AsRef<str>) {
        self.warnings
            .push(format!("{}: {}: {}", self.file, path.as_ref(), message.as_ref()));
    }

    fn run(&mut self) -> Result<(), Fail> {
        let root = self.root;
        for (i, e) in root.extensions_used.iter().enumerate() {
            if !SUPPORTED_EXTENSIONS.contains(&e.as_str()) && e != TEXTURE_TRANSFORM {
                self.warn(
                    format!("extensionsUsed[{i}]"),
                    format!("the extension {e} is not supported; glint ignores it"),
                );
            }
        }
        let roots: Vec<usize> = match root.scene {
            Some(s) => root
                .scenes
                .get(s.value())
                .map_or(Vec::new(), |s| s.nodes.iter().map(|n| n.value()).collect()),
            None if !root.scenes.is_empty() => root.scenes[0].nodes.iter().map(|n| n.value()).collect(),
            None => {
                // No scenes at all: every node that is nobody's child.
                let mut child = vec![false; root.nodes.len()];
                for n in &root.nodes {
                    for c in n.children.iter().flatten() {
                        if let Some(f) = child.get_mut(c.value()) {
                            *f = true;
                        }
                    }
                }
                if !root.nodes.is_empty() {
                    self.warn("scenes", "the asset has no scenes; glint renders every root node");
                }
                (0..root.nodes.len()).filter(|&i| !child[i]).collect()
            }
        };
        if root.scene.is_none() && root.scenes.len() > 1 {
            self.warn(
                "scene",
                format!(
                    "no default scene among {} scenes; glint renders scenes[0]",
                    root.scenes.len()
                ),
            );
        }
        let mut visited = vec![false; root.nodes.len()];
        // Depth first, in document order (the first camera met is the one rendered).
        let mut stack: Vec<(usize, Mat4, usize)> = roots.iter().rev().map(|&n| (n, Mat4::IDENTITY, 0)).collect();
        while let Some((n, parent, depth)) = stack.pop() {
            let Some(node) = root.nodes.get(n) else { continue };
            let field = format!("nodes[{n}]");
            if visited[n] {
                self.warn(
                    &field,
                    "the node is reached twice (a node may have only one parent); glint places it once",
                );
                continue;
            }
            visited[n] = true;
            if depth > MAX_DEPTH {
                self.warn(
                    &field,
                    format!("the node hierarchy is deeper than {MAX_DEPTH}; glint skips what is below"),
                );
                continue;
            }
            let world = parent * self.local_transform(n, node);
            self.node(n, node, world)?;
            if let Some(children) = &node.children {
                for c in children.iter().rev() {
                    stack.push((c.value(), world, depth + 1));
                }
            }
        }
        Ok(())
    }

    fn node(&mut self, n: usize, node: &json::Node, world: Mat4) -> Result<(), Fail> {
        let field = format!("nodes[{n}]");
        let affine = Affine3A::from_mat4(world);
        let finite = finite_affine(&affine);
        self.camera_and_light(node, &field, affine, finite);
        let Some(m) = node.mesh else { return Ok(()) };
        let mi = m.value();
        let Some(mesh) = self.root.meshes.get(mi) else {
            return Ok(());
        };
        let skin = match node.skin {
            Some(s) => Some(self.joint_matrices(s.value())?),
            None => None,
        };
        if !finite && skin.is_none() {
            self.warn(&field, "the node's transform is not finite; glint skips its mesh");
            return Ok(());
        }
        let weights = self.node_weights(n, node, mi, mesh)?;
        let base = node
            .name
            .clone()
            .or_else(|| mesh.name.clone())
            .unwrap_or_else(|| field.clone());
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let Some((arc, skinned)) = self.placed_primitive(n, mi, pi, prim, weights.as_deref(), skin.as_deref())?
            else {
                continue;
            };
            // A skinned mesh's vertices are in world space already: the joints place it, and
            // glTF ignores the transform of its node (glTF 2.0, 3.7.3.3).
            let shape = if skinned || affine == Affine3A::IDENTITY {
                Shape::Mesh(arc)
            } else if !finite {
                self.warn(&field, "the node's transform is not finite; glint skips its mesh");
                return Ok(());
            } else {
                match Instance::new(Shape::Mesh(arc), affine) {
                    Some(inst) => Shape::Instance(Arc::new(inst)),
                    None => {
                        self.warn(&field, "the node's transform is not invertible; glint skips its mesh");
                        return Ok(());
                    }
                }
            };
            let name = if mesh.primitives.len() > 1 {
                format!("{base} #{pi}")
            } else {
                base.clone()
            };
            let mat = self.material(prim.material.map(|m| m.value()))?;
            self.add_object(name, shape, &mat, &format!("{field} (meshes[{mi}].primitives[{pi}])"));
        }
        Ok(())
    }

    /// The node's camera and KHR_lights_punctual light, where it has them.
    fn camera_and_light(&mut self, node: &json::Node, field: &str, affine: Affine3A, finite: bool) {
        if let Some(c) = node.camera {
            if let Some(camera) = self.camera_node(c.value(), affine, finite) {
                let name = node
                    .name
                    .clone()
                    .or_else(|| self.root.cameras.get(c.value()).and_then(|c| c.name.clone()))
                    .unwrap_or(field.to_string());
                self.cameras.push(NamedCamera::new(name, camera));
            }
        }
        if let Some(l) = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()) {
            self.light_node(field, l.light.value(), affine, finite, node.name.as_deref());
        }
    }

    /// Adds an object of material `mat`, and its area light where the material glows.
    fn add_object(&mut self, name: String, shape: Shape, mat: &MatInfo, field: &str) {
        let obj = self.scene.add_object(name, shape, mat.id);
        self.scene.objects[obj as usize].two_sided = mat.double_sided;
        if let Some(radiance) = mat.emission {
            let light = match mat.emission_texture.clone() {
                Some(image) => self.scene.add_textured_emitter(obj, radiance, image, mat.double_sided),
                None => self.scene.add_emitter(obj, radiance, mat.double_sided),
            };
            if light.is_none() {
                self.warn(
                    field,
                    "the emissive primitive has no area; glint cannot make it a light",
                );
            }
        }
    }

    /// The camera `ci` placed by its node's `world` transform; `None` (warned) where it
    /// cannot be placed.
    fn camera_node(&mut self, ci: usize, world: Affine3A, finite: bool) -> Option<Camera> {
        let cam = self.root.cameras.get(ci)?;
        let cfield = format!("cameras[{ci}]");
        let (vfov, aspect) = match (cam.type_, &cam.perspective, &cam.orthographic) {
            (Checked::Valid(json::camera::Type::Perspective), Some(p), _) => (p.yfov.to_degrees(), p.aspect_ratio),
            (_, _, Some(o)) => {
                self.warn(
                    format!("{cfield}.orthographic"),
                    format!(
                        "orthographic cameras are not supported; glint uses a perspective camera with a {DEFAULT_FOV} degree field of view at the same place"
                    ),
                );
                (DEFAULT_FOV, Some(o.xmag / o.ymag))
            }
            _ => {
                self.warn(
                    &cfield,
                    "the camera has no projection; glint leaves it out (a file without cameras is framed)",
                );
                return None;
            }
        };
        let (width, height) = match aspect {
            Some(a) if a.is_finite() && a > 0.0 => {
                let h = (DEFAULT_WIDTH as f32 / a).round().clamp(1.0, 65536.0) as u32;
                (DEFAULT_WIDTH, h)
            }
            _ => (DEFAULT_WIDTH, DEFAULT_HEIGHT),
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        let camera = if finite && forward != Vec3::ZERO && up != Vec3::ZERO {
            Camera::new(eye, eye + forward, up, vfov, width, height).map_err(|e| e.to_string())
        } else {
            Err("its node's transform is degenerate".to_string())
        };
        match camera {
            Ok(c) => Some(c),
            Err(e) => {
                self.warn(
                    &cfield,
                    format!("cannot place the camera ({e}); glint leaves it out (a file without cameras is framed)"),
                );
                None
            }
        }
    }

    fn light_node(&mut self, field: &str, li: usize, world: Affine3A, finite: bool, name: Option<&str>) {
        let Some(light) = self
            .root
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .and_then(|l| l.lights.get(li))
        else {
            return;
        };
        use json::extensions::scene::khr_lights_punctual::Type as L;
        let lfield = format!("extensions.KHR_lights_punctual.lights[{li}]");
        let power = Vec3::from(light.color) * light.intensity;
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        if !(finite && power.is_finite() && power.min_element() >= 0.0) {
            self.warn(
                &lfield,
                format!("the light (on {field}) has a negative or non-finite intensity or transform; glint skips it"),
            );
            return;
        }
        if light.range.is_some() {
            self.warn(
                format!("{lfield}.range"),
                "range is not supported; glint's light falls off as 1/d^2 without a cutoff",
            );
        }
        let l = match light.type_ {
            Checked::Valid(L::Point) => Light::Point {
                position,
                intensity: power,
            },
            Checked::Valid(L::Spot) if direction != Vec3::ZERO => {
                let (inner, outer) = light.spot.as_ref().map_or((0.0, std::f32::consts::FRAC_PI_4), |s| {
                    (s.inner_cone_angle, s.outer_cone_angle)
                });
                let outer = if outer.is_finite() {
                    outer.clamp(1e-4, std::f32::consts::FRAC_PI_2)
                } else {
                    std::f32::consts::FRAC_PI_4
                };
                let inner = if inner.is_finite() {
                    inner.clamp(0.0, outer)
                } else {
                    0.0
                };
                Light::Spot {
                    position,
                    direction,
                    intensity: power,
                    cos_falloff_start: inner.cos(),
                    cos_cutoff: outer.cos(),
                }
            }
            Checked::Valid(L::Directional) if direction != Vec3::ZERO => Light::Directional {
                direction,
                irradiance: power,
            },
            _ => {
                self.warn(
                    &lfield,
                    format!("the light (on {field}) has no valid type or direction; glint skips it"),
                );
                return;
            }
        };
        self.lights += 1;
        let name = light.name.clone().or(name.map(String::from)).unwrap_or(lfield);
        self.scene.add_light(name, l);
    }

    /// The mesh of one primitive, shared by every node that uses the mesh; `None` when the
    /// primitive has nothing glint can render (warned once).
    fn primitive(&mut self, mi: usize, pi: usize, prim: &json::mesh::Primitive) -> Result<Option<Arc<Mesh>>, Fail> {
        if let Some(m) = self.meshes.get(&(mi, pi)) {
            return Ok(m.clone());
        }
        // Read afresh rather than through `base`: a still mesh takes the vectors, uncopied.
        let built = match self.read_base(mi, pi, prim)? {
            Some(b) => {
                let field = format!("meshes[{mi}].primitives[{pi}]");
                let cull = b.cull_back_faces;
                let made = Mesh::with_colors(b.positions, b.triangles, b.normals, b.uvs, b.colors);
                self.checked_mesh(made, cull, &field)?.map(Arc::new)
            }
            None => None,
        };
        self.meshes.insert((mi, pi), built.clone());
        Ok(built)
    }

    /// A built mesh with its back faces culled as glTF does, its skipped triangles warned
    /// about; `None` (warned) when none is left.
    fn checked_mesh(
        &mut self,
        made: Result<(Mesh, glint_core::mesh::MeshReport), glint_core::mesh::MeshError>,
        cull_back_faces: bool,
        field: &str,
    ) -> Result<Option<Mesh>, Fail> {
        let (mut mesh, report) = made.map_err(|e| Fail::at(field, e.to_string()))?;
        mesh.set_cull_back_faces(cull_back_faces);
        if report.skipped() > 0 {
            self.warn(field, report.to_string());
        }
        if report.triangles_kept == 0 {
            self.warn(
                field,
                "the primitive has no triangles that can be rendered; glint skips it",
            );
            return Ok(None);
        }
        Ok(Some(mesh))
    }

    /// The primitive as the file gives it, shared by every node that uses the mesh; `None`
    /// when it has nothing glint can render (warned once).
    fn base(&mut self, mi: usize, pi: usize, prim: &json::mesh::Primitive) -> Result<Option<Arc<Base>>, Fail> {
        if let Some(b) = self.bases.get(&(mi, pi)) {
            return Ok(b.clone());
        }
        let built = self.read_base(mi, pi, prim)?.map(Arc::new);
        self.bases.insert((mi, pi), built.clone());
        Ok(built)
    }

    fn read_base(&mut self, mi: usize, pi: usize, prim: &json::mesh::Primitive) -> Result<Option<Base>, Fail> {
        let root = self.root;
        let field = format!("meshes[{mi}].primitives[{pi}]");
        let mode = match prim.mode {
            Checked::Valid(m) => m,
            Checked::Invalid => return Err(Fail::at(format!("{field}.mode"), "invalid mode")),
        };
        if matches!(mode, Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip) {
            self.warn(
                format!("{field}.mode"),
                "points and lines are not supported; glint skips the primitive",
            );
            return Ok(None);
        }
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let Some(pos) = attr(Semantic::Positions) else {
            self.warn(&field, "the primitive has no POSITION; glint skips it");
            return Ok(None);
        };
        let pfield = format!("{field}.attributes[\"POSITION\"]");
        let (p, _) = read_accessor(root, &self.buffers, pos, &pfield, &[Type::Vec3], |x| x as f32)?;
        let positions: Vec<Vec3> = p.chunks_exact(3).map(Vec3::from_slice).collect();
        let n = positions.len();
        let (normals, uvs, colors) = self.vertex_attributes(prim, &field, n)?;
        let indices = self.indices(prim, &field, &pfield, n)?;
        let triangles = match triangles(mode, &indices) {
            Ok(t) => t,
            Err(left) => {
                self.warn(
                    &field,
                    format!("{left} indices left over after the last whole triangle; glint ignores them"),
                );
                triangles_lenient(&indices)
            }
        };
        let targets = deform::read_targets(root, &self.buffers, prim, &field, n)?;
        // glTF culls the back faces of single-sided materials (the default one included).
        let material = prim.material.and_then(|m| root.materials.get(m.value()));
        Ok(Some(Base {
            positions,
            normals,
            uvs,
            colors,
            triangles,
            targets,
            cull_back_faces: !material.is_some_and(|m| m.double_sided),
        }))
    }

    /// NORMAL, TEXCOORD_0 and COLOR_0, where the primitive has them, for `n` vertices.
    #[allow(clippy::type_complexity)]
    fn vertex_attributes(
        &self,
        prim: &json::mesh::Primitive,
        field: &str,
        n: usize,
    ) -> Result<(Option<Vec<Vec3>>, Option<Vec<Vec2>>, Option<Vec<Vec3>>), Fail> {
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let afield = |name: &str| format!("{field}.attributes[\"{name}\"]");
        let normals = match attr(Semantic::Normals) {
            Some(a) => Some(self.per_vertex(a, &afield("NORMAL"), "normals", n, 3, Vec3::from_slice)?),
            None => None,
        };
        // glTF's uv origin is the image's top-left; glint's is the bottom-left.
        let uvs = match attr(Semantic::TexCoords(0)) {
            Some(a) => Some(self.per_vertex(a, &afield("TEXCOORD_0"), "uvs", n, 2, |c| Vec2::new(c[0], 1.0 - c[1]))?),
            None => None,
        };
        let colors = match attr(Semantic::Colors(0)) {
            Some(a) => Some(self.vertex_colors(a, &afield("COLOR_0"), n)?),
            None => None,
        };
        Ok((normals, uvs, colors))
    }

    /// The mesh of primitive `pi` of mesh `mi` as node `n` shows it, and whether it is
    /// skinned (its vertices in world space). A primitive with morph targets, or under a
    /// skin, is built for its node at the loader's time (morphed with `weights`, skinned
    /// with the skin's joint matrices), always with the rest pose's triangles; any other
    /// is shared by every node that uses it.
    fn placed_primitive(
        &mut self,
        n: usize,
        mi: usize,
        pi: usize,
        prim: &json::mesh::Primitive,
        weights: Option<&[f32]>,
        skin: Option<&[Mat4]>,
    ) -> Result<Option<(Arc<Mesh>, bool)>, Fail> {
        let field = format!("meshes[{mi}].primitives[{pi}]");
        let has = |s: Semantic| prim.attributes.contains_key(&Checked::Valid(s));
        let skin = match skin {
            Some(_) if !(has(Semantic::Joints(0)) && has(Semantic::Weights(0))) => {
                self.warn(
                    format!("nodes[{n}].skin"),
                    format!("{field} has no JOINTS_0 and WEIGHTS_0; glint places it by its node, unskinned"),
                );
                None
            }
            s => s,
        };
        let morphed = prim.targets.as_ref().is_some_and(|t| !t.is_empty());
        if !morphed && skin.is_none() {
            return Ok(self.primitive(mi, pi, prim)?.map(|m| (m, false)));
        }
        let Some(base) = self.base(mi, pi, prim)? else {
            return Ok(None);
        };
        let (mut p, mut nrm) = match weights.filter(|_| morphed) {
            Some(w) => deform::morph(&base.positions, base.normals.as_deref(), &base.targets, w),
            None => (base.positions.clone(), base.normals.clone()),
        };
        if let Some(mats) = skin {
            let count = base.positions.len();
            let (sets, more) = deform::read_influences(self.root, &self.buffers, prim, &field, count, mats.len())?;
            if let Some(message) = more {
                self.warn(format!("{field}.attributes"), message);
            }
            (p, nrm) = deform::skin(&p, nrm.as_deref(), &sets, mats);
        }
        let b = base.as_ref();
        let made = Mesh::deformed(
            &b.positions,
            p,
            b.triangles.clone(),
            nrm,
            b.uvs.clone(),
            b.colors.clone(),
        );
        Ok(self
            .checked_mesh(made, b.cull_back_faces, &field)?
            .map(|m| (Arc::new(m), skin.is_some())))
    }

    /// The morph weights of node `n` (showing mesh `mi`) at the loader's time: animated,
    /// else the node's, else the mesh's, else zeros; `None` for a mesh without targets.
    fn node_weights(
        &self,
        n: usize,
        node: &json::Node,
        mi: usize,
        mesh: &json::Mesh,
    ) -> Result<Option<Vec<f32>>, Fail> {
        let count = animation::target_count(self.root, n);
        if count == 0 {
            return Ok(None);
        }
        for (pi, p) in mesh.primitives.iter().enumerate() {
            let t = p.targets.as_ref().map_or(0, Vec::len);
            if t != count {
                return Err(Fail::at(
                    format!("meshes[{mi}].primitives[{pi}].targets"),
                    format!("{t} morph targets where another primitive of the mesh has {count}: glTF asks the same number of every primitive"),
                ));
            }
        }
        if let Some(w) = self.anims.weights_at(n, self.time) {
            return Ok(Some(w));
        }
        let (w, field) = match (&node.weights, &mesh.weights) {
            (Some(w), _) => (w, format!("nodes[{n}].weights")),
            (None, Some(w)) => (w, format!("meshes[{mi}].weights")),
            (None, None) => return Ok(Some(vec![0.0; count])),
        };
        if w.len() != count {
            return Err(Fail::at(
                field,
                format!(
                    "{} weights for {count} morph targets: give one weight per target",
                    w.len()
                ),
            ));
        }
        Ok(Some(w.clone()))
    }

    /// Skin `si`'s joint matrices at the loader's time: world(joint) * inverseBind, per
    /// joint (computed once per skin).
    fn joint_matrices(&mut self, si: usize) -> Result<Arc<[Mat4]>, Fail> {
        if let Some(m) = self.skins.get(&si) {
            return Ok(m.clone());
        }
        let root = self.root;
        let ibm = deform::inverse_binds(root, &self.buffers, si)?;
        let joints = root.skins.get(si).map_or(&[][..], |s| &s.joints[..]);
        let mats: Arc<[Mat4]> = joints
            .iter()
            .zip(&ibm)
            .map(|(j, ibm)| Ok(self.world_at(j.value())? * *ibm))
            .collect::<Result<_, Fail>>()?;
        self.skins.insert(si, mats.clone());
        Ok(mats)
    }

    /// Node `n`'s world transform at the loader's time, up its chain of parents.
    fn world_at(&self, n: usize) -> Result<Mat4, Fail> {
        let mut world = Mat4::IDENTITY;
        let mut at = Some(n);
        for _ in 0..=MAX_DEPTH {
            let Some(k) = at else { return Ok(world) };
            let node = self
                .root
                .nodes
                .get(k)
                .ok_or_else(|| Fail::at(format!("nodes[{n}]"), "no such node"))?;
            world = self.pose(k, node) * world;
            at = self.parents[k];
        }
        Err(Fail::at(
            format!("nodes[{n}]"),
            format!("the node's ancestors form a cycle or are more than {MAX_DEPTH} deep"),
        ))
    }

    /// A per-vertex attribute (accessor `a`) of `width` floats per vertex (VEC2 or VEC3),
    /// each turned into a value by `make`; there must be one per position.
    fn per_vertex<T>(
        &self,
        a: usize,
        field: &str,
        what: &str,
        n: usize,
        width: usize,
        make: impl Fn(&[f32]) -> T,
    ) -> Result<Vec<T>, Fail> {
        let ty = if width == 2 { Type::Vec2 } else { Type::Vec3 };
        let (v, _) = read_accessor(self.root, &self.buffers, a, field, &[ty], |x| x as f32)?;
        let v: Vec<T> = v.chunks_exact(width).map(make).collect();
        if v.len() != n {
            return Err(Fail::at(field, format!("{} {what} for {n} positions", v.len())));
        }
        Ok(v)
    }

    /// The primitive's vertex indices (unsigned integers), or 0..n without an index accessor.
    fn indices(&self, prim: &json::mesh::Primitive, field: &str, pfield: &str, n: usize) -> Result<Vec<u32>, Fail> {
        let Some(a) = prim.indices else {
            if n >= u32::MAX as usize {
                return Err(Fail::at(pfield, "more than 2^32 - 2 vertices"));
            }
            return Ok((0..n as u32).collect());
        };
        let f = format!("{field}.indices");
        let a = a.value();
        match data::component_type(self.root, a) {
            Some(ComponentType::U8 | ComponentType::U16 | ComponentType::U32) => {}
            _ => {
                return Err(Fail::at(
                    f,
                    "indices must be UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                ))
            }
        }
        Ok(read_accessor(self.root, &self.buffers, a, &f, &[Type::Scalar], |x| x as u32)?.0)
    }

    /// COLOR_0 (accessor `a`) for `n` vertices: RGB or RGBA (alpha unused, as glint renders
    /// opaque), float or normalized unsigned byte / short (the accessor reader maps those to
    /// [0, 1]); linear, multiplying the base colour.
    fn vertex_colors(&self, a: usize, field: &str, n: usize) -> Result<Vec<Vec3>, Fail> {
        let normalized = self.root.accessors.get(a).is_some_and(|acc| acc.normalized);
        match data::component_type(self.root, a) {
            Some(ComponentType::F32) => {}
            Some(ComponentType::U8 | ComponentType::U16) if normalized => {}
            _ => {
                return Err(Fail::at(
                    field,
                    "COLOR_0 must be FLOAT, or UNSIGNED_BYTE or UNSIGNED_SHORT with normalized: true",
                ))
            }
        }
        let (v, per) = read_accessor(self.root, &self.buffers, a, field, &[Type::Vec3, Type::Vec4], |x| {
            x as f32
        })?;
        let colors: Vec<Vec3> = v
            .chunks_exact(per)
            .map(|c| Vec3::new(c[0], c[1], c[2]).max(Vec3::ZERO))
            .collect();
        if colors.len() != n {
            return Err(Fail::at(field, format!("{} colours for {n} positions", colors.len())));
        }
        Ok(colors)
    }

    /// The image of texture `ti` (decoded from sRGB when `srgb`), with its sampler's wrap.
    fn texture(&mut self, ti: usize, srgb: bool, field: &str) -> Result<Arc<ImageTexture>, Fail> {
        let root = self.root;
        let tex = root
            .textures
            .get(ti)
            .ok_or_else(|| Fail::at(field, format!("texture {ti} does not exist")))?;
        let to_wrap = |w: Checked<json::texture::WrappingMode>| match w {
            Checked::Valid(json::texture::WrappingMode::ClampToEdge) => Wrap::Clamp,
            Checked::Valid(json::texture::WrappingMode::MirroredRepeat) => Wrap::Mirror,
            _ => Wrap::Repeat,
        };
        // s runs along u, t along v (flipped at load, which wraps the same).
        let (wrap, wrap_t) = tex
            .sampler
            .and_then(|si| root.samplers.get(si.value()))
            .map_or((Wrap::Repeat, Wrap::Repeat), |s| (to_wrap(s.wrap_s), to_wrap(s.wrap_t)));
        let ii = tex.source.value();
        let key = (ii, srgb, wrap, wrap_t);
        if let Some(t) = self.textures.get(&key) {
            return Ok(t.clone());
        }
        let ifield = format!("images[{ii}]");
        let image = root
            .images
            .get(ii)
            .ok_or_else(|| Fail::at(format!("textures[{ti}].source"), format!("image {ii} does not exist")))?;
        let what = format!("{}: {ifield}", self.file);
        let loaded = if let Some(bv) = image.buffer_view {
            let (bytes, _) = self.buffers.view(root, bv.value(), &format!("{ifield}.bufferView"))?;
            load_texture_from_memory(bytes, srgb, wrap, &what)
        } else if let Some(uri) = &image.uri {
            match resolve_uri(uri, self.dir).map_err(|m| Fail::at(format!("{ifield}.uri"), m))? {
                UriData::Bytes(b) => load_texture_from_memory(&b, srgb, wrap, &what),
                UriData::File(path) => load_texture(&path, srgb, wrap),
            }
        } else {
            return Err(Fail::at(&ifield, "the image has neither a uri nor a bufferView"));
        };
        let t = Arc::new(
            loaded
                .map_err(|e| Fail::at(&ifield, e.to_string()))?
                .with_wrap_v(wrap_t),
        );
        self.textures.insert(key, t.clone());
        Ok(t)
    }

    /// Warnings about a texture reference glint reads only in part.
    fn texture_ref(&mut self, field: &str, tex_coord: u32, transform: bool) {
        if tex_coord != 0 {
            self.warn(
                format!("{field}.texCoord"),
                format!("TEXCOORD_{tex_coord} is not supported; glint uses TEXCOORD_0"),
            );
        }
        if transform {
            self.warn(
                format!("{field}.extensions.{TEXTURE_TRANSFORM}"),
                "texture transforms are not supported; glint uses the untransformed uvs",
            );
        }
    }

    fn info(&mut self, info: &json::texture::Info, srgb: bool, field: &str) -> Result<Arc<ImageTexture>, Fail> {
        let transform = info
            .extensions
            .as_ref()
            .is_some_and(|e| e.others.contains_key(TEXTURE_TRANSFORM));
        self.texture_ref(field, info.tex_coord, transform);
        self.texture(info.index.value(), srgb, field)
    }

    fn material(&mut self, index: Option<usize>) -> Result<MatInfo, Fail> {
        if let Some(m) = self.materials.get(&index) {
            return Ok(m.clone());
        }
        let info = match index.and_then(|i| self.root.materials.get(i).map(|m| (i, m))) {
            Some((i, m)) => self.build_material(i, m)?,
            None => {
                // glTF's default material: white, fully metallic, fully rough.
                let id = self.scene.add_material(
                    "default",
                    Material::MetalRough {
                        base_color: Texture::Constant(Vec3::ONE),
                        metallic: Texture::Constant(Vec3::ONE),
                        roughness: Texture::Constant(Vec3::ONE),
                        transmission: 0.0,
                        ior: 1.5,
                        normal_map: None,
                    },
                );
                MatInfo {
                    id,
                    emission: None,
                    emission_texture: None,
                    double_sided: false,
                }
            }
        };
        self.materials.insert(index, info.clone());
        Ok(info)
    }

    fn build_material(&mut self, i: usize, m: &json::Material) -> Result<MatInfo, Fail> {
        let field = format!("materials[{i}]");
        let (base_color, metallic, roughness) = self.metal_rough_textures(&m.pbr_metallic_roughness, &field)?;
        let normal_map = self.normal_map(m, &field)?;
        // occlusionTexture: ignored, a path tracer computes occlusion itself.
        let (transmission, ior, strength) = self.material_extensions(m, &field);
        match m.alpha_mode {
            Checked::Valid(json::material::AlphaMode::Mask) => self.warn(
                format!("{field}.alphaMode"),
                "alphaMode MASK is not supported; glint renders the material opaque",
            ),
            Checked::Valid(json::material::AlphaMode::Blend) => self.warn(
                format!("{field}.alphaMode"),
                "alphaMode BLEND is not supported; glint renders the material opaque",
            ),
            _ => {}
        }
        let (emission, emission_texture) = self.emission(m, &field, strength)?;
        let name = m.name.clone().unwrap_or(field);
        let id = self.scene.add_material(
            name,
            Material::MetalRough {
                base_color,
                metallic,
                roughness,
                transmission,
                ior,
                normal_map,
            },
        );
        Ok(MatInfo {
            id,
            emission,
            emission_texture,
            double_sided: m.double_sided,
        })
    }

    /// pbrMetallicRoughness: base colour, metallic and roughness (textures times factors).
    fn metal_rough_textures(
        &mut self,
        pbr: &json::material::PbrMetallicRoughness,
        field: &str,
    ) -> Result<(Texture, Texture, Texture), Fail> {
        let pfield = format!("{field}.pbrMetallicRoughness");
        let [r, g, b, _alpha] = pbr.base_color_factor.0;
        let base = Vec3::new(r, g, b);
        let base_color = match &pbr.base_color_texture {
            Some(t) => Texture::Image {
                image: self.info(t, true, &format!("{pfield}.baseColorTexture"))?,
                factor: base,
                channel: None,
            },
            None => Texture::Constant(base),
        };
        let (mf, rf) = (pbr.metallic_factor.0, pbr.roughness_factor.0);
        let (metallic, roughness) = match &pbr.metallic_roughness_texture {
            Some(t) => {
                let image = self.info(t, false, &format!("{pfield}.metallicRoughnessTexture"))?;
                (
                    Texture::Image {
                        image: image.clone(),
                        factor: Vec3::splat(mf),
                        channel: Some(2),
                    },
                    Texture::Image {
                        image,
                        factor: Vec3::splat(rf),
                        channel: Some(1),
                    },
                )
            }
            None => (Texture::Constant(Vec3::splat(mf)), Texture::Constant(Vec3::splat(rf))),
        };
        Ok((base_color, metallic, roughness))
    }

    /// normalTexture, with its scale.
    fn normal_map(&mut self, m: &json::Material, field: &str) -> Result<Option<NormalMap>, Fail> {
        Ok(match &m.normal_texture {
            Some(n) => {
                let nfield = format!("{field}.normalTexture");
                let transform = n
                    .extensions
                    .as_ref()
                    .is_some_and(|e| e.others.contains_key(TEXTURE_TRANSFORM));
                self.texture_ref(&nfield, n.tex_coord, transform);
                Some(NormalMap {
                    image: self.texture(n.index.value(), false, &nfield)?,
                    scale: n.scale,
                })
            }
            None => None,
        })
    }

    /// KHR_materials_transmission, _ior and _emissive_strength: (transmission, ior,
    /// emissive strength), out-of-range values replaced by the defaults.
    fn material_extensions(&mut self, m: &json::Material, field: &str) -> (f32, f32, f32) {
        let ext = m.extensions.as_ref();
        let (transmission, ior, strength) = match ext {
            Some(e) => {
                if e.transmission
                    .as_ref()
                    .is_some_and(|t| t.transmission_texture.is_some())
                {
                    self.warn(
                        format!("{field}.extensions.KHR_materials_transmission.transmissionTexture"),
                        "transmission textures are not supported; glint uses transmissionFactor alone",
                    );
                }
                (
                    e.transmission.as_ref().map_or(0.0, |t| t.transmission_factor.0),
                    e.ior.as_ref().map_or(1.5, |i| i.ior.0),
                    e.emissive_strength.as_ref().map_or(1.0, |s| s.emissive_strength.0),
                )
            }
            None => (0.0, 1.5, 1.0),
        };
        let ior = if ior.is_finite() && ior >= 1.0 { ior } else { 1.5 };
        let transmission = if transmission.is_finite() {
            transmission.clamp(0.0, 1.0)
        } else {
            0.0
        };
        (transmission, ior, strength)
    }

    /// The emission (factor x strength x texture) and its texture where it varies; `None`
    /// for a material that does not glow.
    fn emission(
        &mut self,
        m: &json::Material,
        field: &str,
        strength: f32,
    ) -> Result<(Option<Vec3>, Option<Arc<ImageTexture>>), Fail> {
        let mut emission = Vec3::from(m.emissive_factor.0) * strength;
        let mut emission_texture = None;
        if let Some(t) = m.emissive_texture.as_ref().filter(|_| emission.max_element() > 0.0) {
            let efield = format!("{field}.emissiveTexture");
            let image = self.info(t, true, &efield)?;
            // A texture of one colour is that colour: the emitter stays constant (no cost).
            let first = image.texels.first().map(|t| [t[0], t[1], t[2]]);
            if image.texels.iter().all(|t| Some([t[0], t[1], t[2]]) == first) {
                emission *= image.mean().truncate();
            } else {
                emission_texture = Some(image);
            }
        }
        let emission = (emission.is_finite() && emission.max_element() > 0.0).then_some(emission.max(Vec3::ZERO));
        Ok((emission, emission_texture))
    }

    fn finish(mut self) -> Result<SceneFile, Fail> {
        let Some((lo, hi)) = self.scene.bounds() else {
            return Err(Fail::at("", "the scene has no triangles that can be rendered"));
        };
        if self.lights == 0 {
            // No KHR_lights_punctual light: light it as a viewer would (emissive surfaces
            // alone rarely light an asset).
            add_viewer_lights(&mut self.scene);
        }
        if self.cameras.is_empty() {
            let framing = frame(lo, hi, DEFAULT_FOV, DEFAULT_WIDTH, DEFAULT_HEIGHT)
                .ok_or_else(|| Fail::at("", "cannot frame the scene: its bounds are not finite"))?;
            self.cameras.push(NamedCamera::new("default", framing));
        }
        Ok(SceneFile {
            scene: self.scene,
            camera: self.cameras[0].camera,
            cameras: self.cameras,
            render: RenderSettings {
                integrator: Integrator::Path,
                ..RenderSettings::default()
            },
            tonemap: ToneMap::default(),
            exposure: 0.0,
            denoise: false,
            warnings: self.warnings,
            animation: self.anims.range.map(|(start, end)| crate::scene::Animation {
                start,
                end,
                fps: None,
                animated: self.anims.animated(),
                time: self.time,
                shutter: None,
                // Filled in by `parse_gltf_at`, which holds the bytes.
                source: crate::scene::AnimSource::Still,
            }),
        })
    }
}

/// Triangles of a primitive of the given mode (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN),
/// with glTF's winding; `Err(left over)` for a TRIANGLES list whose length is not a
/// multiple of 3.
pub(crate) fn triangles(mode: Mode, idx: &[u32]) -> Result<Vec<[u32; 3]>, usize> {
    Ok(match mode {
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i], idx[i + 2], idx[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..idx.len().saturating_sub(1))
            .map(|i| [idx[i], idx[i + 1], idx[0]])
            .collect(),
        _ => {
            let left = idx.len() % 3;
            if left > 0 {
                return Err(left);
            }
            triangles_lenient(idx)
        }
    })
}

fn triangles_lenient(idx: &[u32]) -> Vec<[u32; 3]> {
    idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}
