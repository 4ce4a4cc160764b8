//! `glint convert`: writes any scene glint loaded as a scene in glint's own TOML format
//! (docs/scene-format.md). Meshes go to binary PLY files and images (textures, the
//! environment map) to PFM files in a folder beside the TOML, `NAME_data/`, referenced by
//! relative paths; the TOML itself stays small and readable.
//!
//! What the format cannot say is reported, never silently dropped: a custom filter radius
//! (the format names filters only), a time limit belongs to the command line.

use crate::image_out::{write_image, ToneMap};
use crate::scene::SceneFile;
use glam::{Affine3A, Vec2, Vec3};
use glint_core::filter::Filter;
use glint_core::geometry::hit::PrimHit;
use glint_core::image_texture::ImageTexture;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What went wrong writing the converted scene.
#[derive(Debug)]
pub struct ConvertError(pub String);

impl std::fmt::Display for ConvertError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConvertError {}

/// Writes `sf` to `out` (a .toml path) and its data files to `out`'s `NAME_data/` folder.
/// Returns notes on what the TOML could not express exactly.
pub fn write_glint_scene(sf: &SceneFile, out: &Path) -> Result<Vec<String>, ConvertError> {
    let mut w = Writer::new(out)?;
    let text = w.scene(sf)?;
    let tmp = out.with_extension("toml.tmp");
    std::fs::write(&tmp, text).map_err(|e| ConvertError(format!("{}: cannot write: {e}", tmp.display())))?;
    std::fs::rename(&tmp, out).map_err(|e| ConvertError(format!("{}: cannot write: {e}", out.display())))?;
    Ok(w.notes)
}

struct Writer {
    data_dir: PathBuf,
    /// The folder's name as the TOML refers to it.
    data_ref: String,
    /// Each mesh's file, and whether it has vertex colours (written to the PLY, and used
    /// by `vertex_colors = true`).
    meshes: HashMap<*const Mesh, (String, bool)>,
    images: HashMap<(*const ImageTexture, Option<u8>, [u32; 3]), String>,
    files: usize,
    notes: Vec<String>,
}

fn f(x: f32) -> String {
    let s = format!("{x:?}");
    if x.is_finite() {
        s
    } else {
        "0.0".into()
    }
}

fn v3(v: Vec3) -> String {
    format!("[{}, {}, {}]", f(v.x), f(v.y), f(v.z))
}

/// A TOML basic string.
fn q(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

impl Writer {
    fn new(out: &Path) -> Result<Writer, ConvertError> {
        let stem = out
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
        let data_ref = format!("{stem}_data");
        let data_dir = out.with_file_name(&data_ref);
        Ok(Writer {
            data_dir,
            data_ref,
            meshes: HashMap::new(),
            images: HashMap::new(),
            files: 0,
            notes: Vec::new(),
        })
    }

    fn data_file(&mut self, name: &str) -> Result<(PathBuf, String), ConvertError> {
        std::fs::create_dir_all(&self.data_dir)
            .map_err(|e| ConvertError(format!("{}: cannot create the folder: {e}", self.data_dir.display())))?;
        self.files += 1;
        let file = format!("{:03}_{name}", self.files);
        Ok((self.data_dir.join(&file), format!("{}/{file}", self.data_ref)))
    }

    /// An image (texture or environment) as a PFM, with `factor` and the channel baked in.
    fn image(&mut self, img: &Arc<ImageTexture>, factor: Vec3, channel: Option<u8>) -> Result<String, ConvertError> {
        let key = (Arc::as_ptr(img), channel, factor.to_array().map(f32::to_bits));
        if let Some(r) = self.images.get(&key) {
            return Ok(r.clone());
        }
        let (path, r) = self.data_file("texture.pfm")?;
        // Row 0 of the texture is the top of the image, as in files.
        let rgb: Vec<[f32; 3]> = img
            .texels
            .iter()
            .map(|t| match channel {
                Some(c) => [t[(c as usize).min(3)] * factor.x; 3],
                None => [t[0] * factor.x, t[1] * factor.y, t[2] * factor.z],
            })
            .collect();
        write_image(&path, img.width, img.height, &rgb, ToneMap::Clamp, 0.0)
            .map_err(|e| ConvertError(e.to_string()))?;
        self.images.insert(key, r.clone());
        Ok(r)
    }

    /// A colour or scalar texture as a TOML value.
    fn texture(&mut self, t: &Texture, scalar: bool) -> Result<String, ConvertError> {
        Ok(match t {
            Texture::Constant(c) if scalar => f(c.x),
            Texture::Constant(c) => v3(*c),
            Texture::Checker { a, b, scale } => format!("{{ a = {}, b = {}, scale = {} }}", v3(*a), v3(*b), f(*scale)),
            Texture::Image { image, factor, channel } => {
                let ch = if scalar { Some(channel.unwrap_or(0)) } else { *channel };
                q(&self.image(image, *factor, ch)?)
            }
        })
    }

    fn mesh(&mut self, m: &Arc<Mesh>) -> Result<String, ConvertError> {
        if let Some((r, _)) = self.meshes.get(&Arc::as_ptr(m)) {
            return Ok(r.clone());
        }
        let (path, r) = self.data_file("mesh.ply")?;
        write_ply(&path, m).map_err(|e| ConvertError(format!("{}: cannot write: {e}", path.display())))?;
        self.meshes.insert(Arc::as_ptr(m), (r.clone(), m.has_colors()));
        Ok(r)
    }

    fn scene(&mut self, sf: &SceneFile) -> Result<String, ConvertError> {
        let mut s = String::new();
        self.camera_and_render(&mut s, sf);
        self.sky(&mut s, &sf.scene.sky)?;
        let names = self.materials(&mut s, sf)?;
        let light_objects = light_objects(sf);
        self.shapes(&mut s, sf, &names, &light_objects)?;
        lights(&mut s, sf, &light_objects);
        self.mesh_tables(&mut s);
        Ok(s)
    }

    /// The header, `[camera]` and `[render]`; a note when the filter's parameters are lost.
    fn camera_and_render(&mut self, s: &mut String, sf: &SceneFile) {
        let c = &sf.camera;
        let r = &sf.render;
        let _ = writeln!(
            s,
            "# Converted by `glint convert`. Data files are in {}/.\n",
            self.data_ref
        );
        if sf.scene.ambient != Vec3::ZERO {
            let _ = writeln!(s, "ambient = {}\n", v3(sf.scene.ambient));
        }
        let _ = writeln!(
            s,
            "[camera]\neye = {}\nlook_at = {}\nup = {}\nfov = {}",
            v3(c.eye),
            v3(c.look_at),
            v3(c.up),
            f(c.vfov_degrees)
        );
        if c.aperture_radius > 0.0 {
            let _ = writeln!(
                s,
                "aperture = {}\nfocus_distance = {}",
                f(c.aperture_radius),
                f(c.focus_distance)
            );
        }
        let _ = writeln!(
            s,
            "\n[render]\nwidth = {}\nheight = {}\nspp = {}\nseed = {}\nmax_depth = {}\nintegrator = {}\nray_epsilon = {}\nlight_samples = {}\nsampler = {}\nfilter = {}\nmin_spp = {}\ntonemap = {}\nexposure = {}",
            c.width,
            c.height,
            r.spp,
            r.seed,
            r.trace.max_depth,
            q(r.integrator.name()),
            f(r.trace.ray_epsilon),
            r.trace.light_samples,
            q(r.sampler.name()),
            q(r.filter.name()),
            r.min_spp,
            q(&sf.tonemap.to_string()),
            f(sf.exposure)
        );
        if let Some(t) = r.noise_threshold {
            let _ = writeln!(s, "noise_threshold = {}", f(t));
        }
        if let Some(x) = r.clamp {
            let _ = writeln!(s, "clamp = {}", f(x));
        }
        if r.filter != Filter::from_name(r.filter.name()).unwrap_or(r.filter) {
            self.notes.push(format!(
                "the {} filter's parameters ({:?}) are not expressible; the converted scene uses its defaults",
                r.filter.name(),
                r.filter
            ));
        }
    }

    /// `[sky]`, with an environment map written as PFM.
    fn sky(&mut self, s: &mut String, sky: &Sky) -> Result<(), ConvertError> {
        match sky {
            Sky::Constant(c) if *c == Vec3::ZERO => {}
            Sky::Constant(c) => {
                let _ = writeln!(s, "\n[sky]\ntype = \"constant\"\ncolor = {}", v3(*c));
            }
            Sky::Gradient {
                horizon,
                zenith,
                ground,
            } => {
                let _ = writeln!(
                    s,
                    "\n[sky]\ntype = \"gradient\"\nhorizon = {}\nzenith = {}\nground = {}",
                    v3(*horizon),
                    v3(*zenith),
                    v3(*ground)
                );
            }
            Sky::Sun {
                horizon,
                zenith,
                ground,
                sun,
            } => {
                let omc = sun.one_minus_cos;
                let sin2 = omc * (2.0 - omc);
                let diameter = 2.0 * (1.0 - omc).clamp(-1.0, 1.0).acos().to_degrees();
                let _ = writeln!(
                    s,
                    "\n[sky]\ntype = \"sun\"\nhorizon = {}\nzenith = {}\nground = {}\nsun_direction = {}\nsun_irradiance = {}\nsun_angle = {}",
                    v3(*horizon),
                    v3(*zenith),
                    v3(*ground),
                    v3(sun.direction),
                    v3(sun.radiance * (std::f32::consts::PI * sin2)),
                    f(diameter)
                );
            }
            Sky::Map(env) => {
                let (path, rf) = self.data_file("environment.pfm")?;
                let map = &env.map;
                let rgb: Vec<[f32; 3]> = map.texels().iter().map(|t| (*t * map.scale()).to_array()).collect();
                write_image(&path, map.width, map.height, &rgb, ToneMap::Clamp, 0.0)
                    .map_err(|e| ConvertError(e.to_string()))?;
                let m = env.world_from_map();
                let row = |i: usize| format!("[{}, {}, {}, 0.0]", f(m.row(i).x), f(m.row(i).y), f(m.row(i).z));
                let _ = writeln!(
                    s,
                    "\n[sky]\ntype = \"envmap\"\nfile = {}\nmatrix = [{}, {}, {}, [0.0, 0.0, 0.0, 1.0]]",
                    q(&rf),
                    row(0),
                    row(1),
                    row(2)
                );
            }
        }
        Ok(())
    }

    /// `[materials.NAME]` tables; returns the names, by material index.
    fn materials(&mut self, s: &mut String, sf: &SceneFile) -> Result<Vec<String>, ConvertError> {
        // Materials, by index (names made unique).
        let mut names = Vec::new();
        for (i, m) in sf.scene.materials.iter().enumerate() {
            let base = sf.scene.material_names.get(i).cloned().unwrap_or_default();
            let name = if base.is_empty() || names.contains(&base) {
                format!("{base}#{i}")
            } else {
                base
            };
            names.push(name.clone());
            let _ = writeln!(s, "\n[materials.{}]", q(&name));
            let body = match m {
                Material::Diffuse { albedo } => match albedo {
                    Texture::Checker { .. } => {
                        format!("type = \"diffuse\"\nchecker = {}", self.texture(albedo, false)?)
                    }
                    _ => format!("type = \"diffuse\"\nalbedo = {}", self.texture(albedo, false)?),
                },
                Material::Mirror { tint } => format!("type = \"mirror\"\ntint = {}", v3(*tint)),
                Material::Glass { ior, tint } => format!("type = \"glass\"\nior = {}\ntint = {}", f(*ior), v3(*tint)),
                Material::RoughGlass { ior, tint, roughness } => format!(
                    "type = \"glass\"\nior = {}\ntint = {}\nroughness = {}",
                    f(*ior),
                    v3(*tint),
                    f(*roughness)
                ),
                Material::Conductor {
                    eta,
                    k,
                    tint,
                    roughness,
                } => format!(
                    "type = \"conductor\"\neta = {}\nk = {}\ntint = {}\nroughness = {}",
                    v3(*eta),
                    v3(*k),
                    v3(*tint),
                    self.texture(roughness, true)?
                ),
                Material::Plastic {
                    diffuse,
                    ior,
                    roughness,
                } => format!(
                    "type = \"plastic\"\nalbedo = {}\nior = {}\nroughness = {}",
                    self.texture(diffuse, false)?,
                    f(ior.max(1.0001)),
                    f(*roughness)
                ),
                Material::MetalRough {
                    base_color,
                    metallic,
                    roughness,
                    transmission,
                    ior,
                    normal_map,
                } => {
                    let mut b = format!(
                        "type = \"metal-rough\"\nbase_color = {}\nmetallic = {}\nroughness = {}\ntransmission = {}\nior = {}",
                        self.texture(base_color, false)?,
                        self.texture(metallic, true)?,
                        self.texture(roughness, true)?,
                        f(*transmission),
                        f(*ior)
                    );
                    if let Some(nm) = normal_map {
                        let r = self.image(&nm.image, Vec3::ONE, None)?;
                        let _ = write!(b, "\nnormal_map = {}\nnormal_scale = {}", q(&r), f(nm.scale));
                    }
                    b
                }
                Material::Emissive { radiance } => format!("type = \"emissive\"\nradiance = {}", v3(*radiance)),
            };
            let _ = writeln!(s, "{body}");
        }
        Ok(names)
    }

    /// `[[shapes]]`, but for the objects of `light_objects` (written as `[[lights]]`).
    fn shapes(
        &mut self,
        s: &mut String,
        sf: &SceneFile,
        names: &[String],
        light_objects: &[u32],
    ) -> Result<(), ConvertError> {
        for (i, o) in sf.scene.objects.iter().enumerate() {
            if light_objects.contains(&(i as u32)) {
                continue;
            }
            let (shape, m) = flatten(&o.shape);
            let _ = writeln!(s, "\n[[shapes]]\nname = {}", q(&o.name));
            match shape {
                Shape::Sphere(sp) => {
                    let _ = writeln!(
                        s,
                        "type = \"sphere\"\ncenter = {}\nradius = {}",
                        v3(sp.center),
                        f(sp.radius)
                    );
                }
                Shape::Quad(qd) => {
                    let _ = writeln!(
                        s,
                        "type = \"quad\"\ncorner = {}\nu = {}\nv = {}",
                        v3(qd.corner),
                        v3(qd.u),
                        v3(qd.v)
                    );
                }
                Shape::Plane(p) => {
                    let _ = writeln!(
                        s,
                        "type = \"plane\"\npoint = {}\nnormal = {}",
                        v3(p.point),
                        v3(p.normal)
                    );
                }
                Shape::Mesh(mesh) => {
                    // [meshes] tables are collected below (mesh_tables): this one is among them.
                    self.mesh(mesh)?;
                    let key = format!("mesh{}", Arc::as_ptr(mesh) as usize);
                    let _ = writeln!(s, "type = \"mesh\"\nmesh = {}", q(&key));
                }
                Shape::Instance(_) => unreachable!("flatten removes instances"),
                // Loaders never make moving shapes: motion blur builds them for a render.
                Shape::Moving(_) => {
                    return Err(ConvertError(format!(
                        "object '{}' is a shape in motion (motion blur): convert the scene file itself, not a scene built over a shutter",
                        o.name
                    )))
                }
            }
            let _ = writeln!(s, "material = {}", q(&names[o.material as usize]));
            if !o.two_sided {
                let _ = writeln!(s, "two_sided = false");
            }
            if let Some(m) = m {
                let c = m.to_cols_array_2d();
                // Rows of the 4x4 matrix (glam stores columns).
                let row = |r: usize| format!("[{}, {}, {}, {}]", f(c[0][r]), f(c[1][r]), f(c[2][r]), f(c[3][r]));
                let _ = writeln!(
                    s,
                    "transform = {{ matrix = [{}, {}, {}, [0.0, 0.0, 0.0, 1.0]] }}",
                    row(0),
                    row(1),
                    row(2)
                );
            }
            if let Some(id) = o.light {
                self.emission(s, &sf.scene.lights[id as usize].light)?;
            }
        }
        Ok(())
    }

    /// A shape's `emission`: a colour, or a textured emitter's image with its radiance
    /// baked in (the shape's uvs, written with it, map it as before).
    fn emission(&mut self, s: &mut String, light: &Light) -> Result<(), ConvertError> {
        let (value, both) = match light {
            Light::Sphere { radiance, .. } | Light::Quad { radiance, .. } if *radiance != Vec3::ZERO => {
                (v3(*radiance), false)
            }
            Light::Mesh(me) => match me.texture_image() {
                Some(image) => (q(&self.image(image, me.radiance, None)?), me.two_sided),
                None if me.radiance != Vec3::ZERO => (v3(me.radiance), me.two_sided),
                None => return Ok(()),
            },
            _ => return Ok(()),
        };
        let _ = writeln!(s, "emission = {value}");
        if both {
            let _ = writeln!(s, "emission_two_sided = true");
        }
        Ok(())
    }

    /// `[meshes.NAME]` tables for every mesh the shapes named.
    fn mesh_tables(&self, s: &mut String) {
        let mut meshes: Vec<(&*const Mesh, &(String, bool))> = self.meshes.iter().collect();
        meshes.sort_by(|a, b| a.1.cmp(b.1));
        for (ptr, (file, coloured)) in meshes {
            let _ = writeln!(
                s,
                "\n[meshes.{}]\nfile = {}",
                q(&format!("mesh{}", *ptr as usize)),
                q(file)
            );
            if *coloured {
                let _ = writeln!(s, "vertex_colors = true");
            }
        }
    }
}

/// Sphere and quad lights made by `add_light` own an emissive object: they are written as
/// `[[lights]]` and their objects are not written as shapes.
fn light_objects(sf: &SceneFile) -> Vec<u32> {
    sf.scene
        .lights
        .iter()
        .filter(|l| matches!(l.light, Light::Sphere { .. } | Light::Quad { .. }))
        .filter_map(|l| l.object)
        .filter(|&o| {
            matches!(
                sf.scene.materials.get(sf.scene.objects[o as usize].material as usize),
                Some(Material::Emissive { .. })
            )
        })
        .collect()
}

/// `[[lights]]`, but for emitting shapes (written with their shape).
fn lights(s: &mut String, sf: &SceneFile, light_objects: &[u32]) {
    for l in &sf.scene.lights {
        let body = match &l.light {
            Light::Point { position, intensity } => {
                format!(
                    "type = \"point\"\nposition = {}\nintensity = {}",
                    v3(*position),
                    v3(*intensity)
                )
            }
            Light::Directional { direction, irradiance } => format!(
                "type = \"directional\"\ndirection = {}\nirradiance = {}",
                v3(*direction),
                v3(*irradiance)
            ),
            Light::Spot {
                position,
                direction,
                intensity,
                cos_falloff_start,
                cos_cutoff,
            } => {
                let cone = cos_cutoff.clamp(-1.0, 1.0).acos().to_degrees();
                let start = cos_falloff_start.clamp(-1.0, 1.0).acos().to_degrees();
                format!(
                    "type = \"spot\"\nposition = {}\nlook_at = {}\nintensity = {}\ncone_angle = {}\nfalloff_angle = {}",
                    v3(*position),
                    v3(*position + *direction),
                    v3(*intensity),
                    f(cone.clamp(1e-3, 90.0)),
                    f((cone - start).clamp(0.0, 90.0))
                )
            }
            Light::Sphere { sphere, radiance } if l.object.is_none_or(|o| light_objects.contains(&o)) => format!(
                "type = \"sphere\"\ncenter = {}\nradius = {}\nradiance = {}",
                v3(sphere.center),
                f(sphere.radius),
                v3(*radiance)
            ),
            Light::Quad { quad, radiance } if l.object.is_none_or(|o| light_objects.contains(&o)) => format!(
                "type = \"quad\"\ncorner = {}\nu = {}\nv = {}\nradiance = {}",
                v3(quad.corner),
                v3(quad.u),
                v3(quad.v),
                v3(*radiance)
            ),
            // Emitting shapes: written with their shape above.
            _ => continue,
        };
        let _ = writeln!(s, "\n[[lights]]\nname = {}\n{body}", q(&l.name));
    }
}

/// A shape without instances and the transform that places it (instances of instances are
/// composed).
fn flatten(shape: &Shape) -> (&Shape, Option<Affine3A>) {
    let mut m: Option<Affine3A> = None;
    let mut s = shape;
    while let Shape::Instance(inst) = s {
        let here = inst.world_from_local();
        m = Some(m.map_or(here, |outer| outer * here));
        s = &inst.shape;
    }
    (s, m)
}

/// Each triangle's corner colours, in the order of [`Mesh::corners`], where the mesh has
/// vertex colours. The core's mesh hands them out only through its surface at a hit, which
/// at a triangle's corner (barycentrics (0, 0), (1, 0), (0, 1)) is that corner's colour.
fn corner_colors(mesh: &Mesh) -> Option<Vec<Vec3>> {
    if !mesh.has_colors() {
        return None;
    }
    let mut by_id: Vec<(u32, [Vec3; 3])> = Vec::with_capacity(mesh.triangle_count());
    // Primitives are numbered four to a block, empty lanes (id u32::MAX) included; every
    // kept triangle is in some lane and every block holds one, so the loop ends inside the
    // last block (the bound only guards that promise).
    let count = mesh.triangle_count();
    let mut prim = 0u32;
    while by_id.len() < count {
        if prim as usize >= 4 * count {
            return None;
        }
        let corner = |b1: f32, b2: f32| mesh.surface(&PrimHit { t: 0.0, prim, b1, b2 });
        let id = corner(0.0, 0.0).prim;
        if id != u32::MAX {
            by_id.push((
                id,
                [corner(0.0, 0.0), corner(1.0, 0.0), corner(0.0, 1.0)].map(|s| s.color),
            ));
        }
        prim += 1;
    }
    by_id.sort_by_key(|t| t.0);
    Some(by_id.into_iter().flat_map(|t| t.1).collect())
}

/// A binary little-endian PLY of the mesh's triangles (unindexed: three vertices each), with
/// float `red green blue` where the mesh has vertex colours.
fn write_ply(path: &Path, mesh: &Mesh) -> std::io::Result<()> {
    let (p, n, uv) = mesh.corners();
    let colors = corner_colors(mesh);
    let mut out = Vec::with_capacity(p.len() * 32 + 256);
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by glint convert\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        p.len()
    );
    if n.is_some() {
        header += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    if uv.is_some() {
        header += "property float u\nproperty float v\n";
    }
    if colors.is_some() {
        header += "property float red\nproperty float green\nproperty float blue\n";
    }
    let _ = write!(
        header,
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        p.len() / 3
    );
    out.extend_from_slice(header.as_bytes());
    for (i, v) in p.iter().enumerate() {
        for x in v.to_array() {
            out.extend_from_slice(&x.to_le_bytes());
        }
        if let Some(n) = &n {
            for x in n[i].to_array() {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        if let Some(uv) = &uv {
            let t: Vec2 = uv[i];
            out.extend_from_slice(&t.x.to_le_bytes());
            out.extend_from_slice(&t.y.to_le_bytes());
        }
        if let Some(c) = &colors {
            for x in c[i].to_array() {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    for t in 0..(p.len() / 3) as i32 {
        out.push(3);
        for k in 0..3 {
            out.extend_from_slice(&(3 * t + k).to_le_bytes());
        }
    }
    let tmp = path.with_extension("ply.tmp");
    std::fs::write(&tmp, out)?;
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glint_core::ray::Ray;

    /// A scene with a vertex-coloured triangle and a square lamp whose emission is a 2x1
    /// image (black left, (4, 2, 1) right).
    fn coloured_scene(dir: &Path) -> PathBuf {
        let lamp = [[0.0; 3], [4.0, 2.0, 1.0]];
        write_image(&dir.join("lamp.pfm"), 2, 1, &lamp, ToneMap::Clamp, 0.0).unwrap();
        let src = dir.join("in.toml");
        let toml = r#"
[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]

[materials.white]
type = "diffuse"
albedo = 1

[[shapes]]
name = "tri"
type = "mesh"
material = "white"
positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
triangles = [[0, 1, 2]]
colors = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]

[[shapes]]
name = "lamp"
type = "mesh"
material = "white"
positions = [[2, 0, 0], [3, 0, 0], [3, 1, 0], [2, 1, 0]]
triangles = [[0, 1, 2], [0, 2, 3]]
uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
emission = "lamp.pfm"
"#;
        std::fs::write(&src, toml).unwrap();
        src
    }

    /// The triangle's colour at (0.25, 0.5), and the lamp's radiance at u = 0.25 and 0.75.
    fn colours(sf: &SceneFile) -> (Vec3, Vec3, Vec3) {
        let ray = Ray::new(Vec3::new(0.25, 0.5, 1.0), Vec3::NEG_Z);
        let hit = sf.scene.intersect(&ray, 0.0, 10.0).expect("the triangle");
        let lamp = sf.scene.lights.iter().find_map(|l| match &l.light {
            Light::Mesh(m) => Some(m.clone()),
            _ => None,
        });
        let lamp = lamp.expect("the lamp is a mesh light");
        assert!(lamp.is_textured(), "the lamp emits its image, not a constant");
        let at = |u: f32| lamp.radiance_at(Vec2::new(u, 0.5));
        (hit.surface.color, at(0.25), at(0.75))
    }

    #[test]
    fn vertex_colours_and_emission_images_survive_conversion() {
        let dir = tempfile::tempdir().unwrap();
        let original = crate::formats::load(&coloured_scene(dir.path())).unwrap();
        let (color, dark, bright) = colours(&original);
        // Barycentrics at (0.25, 0.5) are 0.25, 0.25, 0.5 for red, green, blue.
        assert!(
            (color - Vec3::new(0.25, 0.25, 0.5)).abs().max_element() < 1e-5,
            "{color}"
        );
        assert!(dark.max_element() < 1e-6 && (bright - Vec3::new(4.0, 2.0, 1.0)).length() < 1e-5);
        let out = dir.path().join("out.toml");
        let notes = write_glint_scene(&original, &out).unwrap();
        assert!(notes.is_empty(), "nothing is lost: {notes:?}");
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(text.contains("vertex_colors = true"), "{text}");
        let converted = crate::formats::load(&out).unwrap();
        assert!(converted.warnings.is_empty(), "{:?}", converted.warnings);
        let (c2, d2, b2) = colours(&converted);
        assert!((c2 - color).abs().max_element() < 1e-6, "{c2} vs {color}");
        assert!((d2 - dark).abs().max_element() < 1e-6, "{d2} vs {dark}");
        assert!((b2 - bright).abs().max_element() < 1e-5, "{b2} vs {bright}");
    }
}
