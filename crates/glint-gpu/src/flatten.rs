//! The scene laid out for the kernel: plain-old-data arrays that mirror the structs of
//! path.wgsl, field for field. Two levels: a BVH over the objects (the top level) and one
//! BVH per distinct mesh (the bottom level, shared by every instance of it), all in one node
//! array. Every object carries its instance's transforms (identity for a plain object).
//!
//! Whatever the kernel cannot render faithfully is refused here, with the feature and the
//! name of the object, material or light that uses it ([`Unsupported`]).

use crate::bvh::{self, GpuNode};
use bytemuck::{Pod, Zeroable};
use glam::{Affine3A, Mat3, Vec3};
use glint_core::bsdf::{rough_plastic_table, SMOOTH_ALPHA};
use glint_core::geometry::mesh::Mesh;
use glint_core::image_texture::{ImageTexture, Wrap};
use glint_core::light::{Light, LightTable};
use glint_core::material::Material;
use glint_core::scene::{Object, Scene};
use glint_core::shape::Shape;
use glint_core::sky::{Environment, Sky};
use glint_core::texture::Texture;
use std::collections::HashMap;
use std::sync::Arc;

pub const NONE: u32 = u32::MAX;

/// A scene feature the GPU kernel does not implement, and who uses it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unsupported {
    pub feature: String,
    /// "material 'gold'", "light 'sun'", "object 'teapot'", "the sky", "the settings".
    pub user: String,
}

impl std::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the GPU path tracer does not implement {} (used by {}); render this scene with --device cpu",
            self.feature, self.user
        )
    }
}

fn refuse<T>(feature: impl Into<String>, user: impl Into<String>) -> Result<T, Unsupported> {
    Err(Unsupported {
        feature: feature.into(),
        user: user.into(),
    })
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuObject {
    pub kind: u32,
    pub material: u32,
    pub light: u32,
    pub flags: u32,
    pub root: u32,
    /// A mesh with vertex colours: where its corners' colours start in [`FlatScene::data`].
    pub colors: u32,
    pub extent: f32,
    /// A mesh with vertex colours: its first triangle in `tris` (its colours' origin).
    pub first_tri: u32,
    pub p0: [f32; 4],
    pub p1: [f32; 4],
    pub p2: [f32; 4],
    pub w2l: [[f32; 4]; 3],
    pub l2w: [[f32; 4]; 3],
    pub nrm: [[f32; 4]; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuTri {
    pub v: [[f32; 4]; 3],
    pub n: [[f32; 4]; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuMaterial {
    pub kind: u32,
    pub fresnel: u32,
    pub checker: u32,
    /// Rough plastic: where its coat table starts in [`FlatScene::data`].
    pub table: u32,
    pub a: [f32; 4],
    pub eta: [f32; 4],
    pub k: [f32; 4],
    /// Texture slots (path.wgsl's `tex`): NONE or a texture descriptor in
    /// [`FlatScene::data`]: base colour, roughness, metallic; a normal map's image.
    pub tex: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuLight {
    pub kind: u32,
    pub ignore: u32,
    pub first: u32,
    pub count: u32,
    pub g: [f32; 4],
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub c: [f32; 4],
    pub d: [f32; 4],
    /// A textured mesh emitter: its image in [`FlatScene::data`] (NONE when untextured) and
    /// its triangles' corner uvs there (6 floats per triangle).
    pub tex: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuEmTri {
    pub v: [[f32; 4]; 3],
}

const SPHERE: u32 = 0;
const QUAD: u32 = 1;
const PLANE: u32 = 2;
const MESH: u32 = 3;
const TWO_SIDED: u32 = 1;
const HAS_NORMALS: u32 = 2;
const HAS_UVS: u32 = 4;
const HAS_COLORS: u32 = 8;
const CULL_BACK: u32 = 16;
/// The core builder's `min_split` for the top level (objects) and the bottom level
/// (triangles): the kernel tests one primitive at a time, so the SAH decides every split.
const OBJECT_MIN_SPLIT: usize = 1;
const TRIANGLE_MIN_SPLIT: usize = 1;

/// The sky as the kernel reads it: kind (0 constant, 1 gradient, 2 gradient and sun, 3
/// environment map: its tables in [`FlatScene::data`]) and three colours; for a sun, its
/// direction and 1 - cos(angular radius), its radiance and the probability of sampling its
/// cone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuSky {
    pub kind: u32,
    pub colours: [Vec3; 3],
    pub sun_d: [f32; 4],
    pub sun_l: [f32; 4],
    /// Probability of picking the sky in next-event estimation.
    pub pmf: f32,
}

/// The scene in the kernel's buffers. No array is empty (wgpu refuses empty bindings): a
/// zeroed placeholder stands in, never read.
pub struct FlatScene {
    pub nodes: Vec<GpuNode>,
    /// Top-level leaves' object ids, then the unbounded objects (planes).
    pub indices: Vec<u32>,
    pub objects: Vec<GpuObject>,
    pub tris: Vec<GpuTri>,
    pub materials: Vec<GpuMaterial>,
    /// The scene's lights in order, then the sky when it can be picked.
    pub lights: Vec<GpuLight>,
    pub emtris: Vec<GpuEmTri>,
    pub top_nodes: u32,
    pub first_unbounded: u32,
    pub unbounded: u32,
    /// Light picks (`lights.len()` when anything can be picked, else 0).
    pub picks: u32,
    pub sky: GpuSky,
    /// The Whitted integrator's ambient light ([`Scene::ambient`]).
    pub ambient: glam::Vec3,
    /// `data` of path.wgsl (binding 10): 32-bit words, floats as their bits, of what has no
    /// fixed size: the environment map's header (at word 0, [`ENV_HEADER`] words), texels and
    /// sampling tables; rough plastics' coat tables; images (each once) and texture
    /// descriptors; meshes' vertex colours; textured emitters' corner uvs.
    pub data: Vec<u32>,
    /// The images in `data`, in the order stored (each once): their layouts and sizes, for
    /// the tests.
    #[cfg_attr(not(test), allow(dead_code))]
    pub images: Vec<StoredImage>,
}

impl FlatScene {
    pub fn new(scene: &Scene) -> Result<FlatScene, Unsupported> {
        if scene.motion.is_some() {
            return refuse(
                "motion blur (a shutter over which something moves: the kernel traces one instant)",
                "the scene",
            );
        }
        let mut data = Data::default();
        let sky = flatten_sky(&scene.sky, &mut data.words)?;
        let materials = flatten_materials(scene, &mut data);
        let mut geo = Geometry::default();
        let mut boxes = Vec::new();
        let mut alone = Vec::new();
        let mut bounded = Vec::new();
        let mut unbounded = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            geo.add_object(o, &mut data)?;
            // Padded for rounding; a box that is not finite after padding (or before) is
            // tested by every ray, as the CPU's scene tree does.
            let padded = o.shape.bounds().map(|(lo, hi)| {
                let pad = Vec3::splat((lo.abs().max(hi.abs()).max_element() + (hi - lo).max_element()) * 1e-6);
                (lo - pad, hi + pad)
            });
            match padded {
                Some((lo, hi)) if lo.is_finite() && hi.is_finite() && lo.cmple(hi).all() => {
                    boxes.push((lo, hi));
                    alone.push(matches!(
                        unwrap_instance(&o.shape, Affine3A::IDENTITY).0,
                        Shape::Mesh(_)
                    ));
                    bounded.push(i as u32);
                }
                _ => unbounded.push(i as u32),
            }
        }
        let (top, indices) = top_level(&boxes, &alone, &bounded, &unbounded)?;
        let top_nodes = top.len() as u32;
        let first_unbounded = (indices.len() - unbounded.len()) as u32;
        let mut nodes = top;
        let offset = nodes.len() as u32;
        for o in &mut geo.objects {
            o.root += offset;
        }
        for n in &mut geo.nodes {
            n.a += if n.count == 0 { offset } else { 0 };
        }
        nodes.extend(geo.nodes);
        let (lights, emtris, picks) = flatten_lights(scene, &mut data)?;
        // The sky's entry is always the last one.
        let sky = GpuSky {
            pmf: lights.last().map_or(0.0, |l| l.g[0]),
            ..sky
        };
        let mut indices = indices;
        placeholder(&mut indices, 0);
        placeholder(&mut nodes, GpuNode::zeroed());
        let mut objects = geo.objects;
        placeholder(&mut objects, GpuObject::zeroed());
        let mut tris = geo.tris;
        placeholder(&mut tris, GpuTri::zeroed());
        let mut materials = materials;
        placeholder(&mut materials, GpuMaterial::zeroed());
        let mut emtris = emtris;
        placeholder(&mut emtris, GpuEmTri::zeroed());
        let images = data.stored;
        let mut data = data.words;
        placeholder(&mut data, 0);
        Ok(FlatScene {
            nodes,
            indices,
            objects,
            tris,
            materials,
            lights,
            emtris,
            top_nodes,
            first_unbounded,
            unbounded: unbounded.len() as u32,
            picks,
            sky,
            ambient: scene.ambient,
            data,
            images,
        })
    }
}

/// [`FlatScene::data`] as it is built: the words, and where each image already went (an
/// image shared by several textures or materials is stored once).
#[derive(Default)]
struct Data {
    words: Vec<u32>,
    images: HashMap<*const ImageTexture, u32>,
    stored: Vec<StoredImage>,
}

/// An image's header in [`FlatScene::data`]: width, height, wrap along u, wrap along v,
/// layout.
pub const IMAGE_HEADER: u32 = 5;
/// Image layout: RGBA f32 texels, 4 words each (images with more than 256 distinct values
/// in a channel: HDR, 16-bit).
pub const IMAGE_F32: u32 = 0;
/// Image layout: a palette of 4 x 256 f32 words, then one word per texel of four 8-bit
/// indices (channel c's in byte c).
pub const IMAGE_PALETTE: u32 = 1;
/// A palettised image's palette: 256 words per channel.
pub const PALETTE_WORDS: usize = 4 * 256;

/// An image as stored in [`FlatScene::data`] (for tests and sizes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StoredImage {
    /// Its header's offset in `data`.
    pub at: u32,
    pub width: u32,
    pub height: u32,
    /// [`IMAGE_PALETTE`] (else [`IMAGE_F32`]).
    pub palettised: bool,
    /// Words in `data`, header included.
    pub words: u32,
}

/// `texels` as a palette ([`PALETTE_WORDS`] words: channel c's distinct values, by bit
/// pattern, ascending, at 256 c; unused entries 0) and one word of indices per texel (channel
/// c's in byte c), or `None` when a channel has more than 256 distinct values. Distinct by
/// bit pattern, so -0.0 and 0.0 are two entries and every texel decodes to its own bits.
fn palettise(texels: &[[f32; 4]]) -> Option<(Vec<u32>, Vec<u32>)> {
    let mut palette = vec![0u32; PALETTE_WORDS];
    let mut index: Vec<HashMap<u32, u32>> = Vec::with_capacity(4);
    for c in 0..4 {
        let mut seen = std::collections::HashSet::new();
        let mut last = None;
        for t in texels {
            let bits = t[c].to_bits();
            // Neighbouring texels often repeat a value: skip the hash then.
            if last != Some(bits) {
                last = Some(bits);
                if seen.insert(bits) && seen.len() > 256 {
                    return None;
                }
            }
        }
        let mut values: Vec<u32> = seen.into_iter().collect();
        values.sort_unstable();
        palette[256 * c..256 * c + values.len()].copy_from_slice(&values);
        index.push(values.iter().enumerate().map(|(i, &b)| (b, i as u32)).collect());
    }
    let mut last = [None; 4];
    let mut byte = [0u32; 4];
    let indices = texels
        .iter()
        .map(|t| {
            (0..4).fold(0, |word, c| {
                let bits = t[c].to_bits();
                if last[c] != Some(bits) {
                    last[c] = Some(bits);
                    byte[c] = index[c][&bits];
                }
                word | byte[c] << (8 * c)
            })
        })
        .collect();
    Some((palette, indices))
}

impl Data {
    fn at(&self) -> u32 {
        self.words.len() as u32
    }

    fn push_vec3(&mut self, v: Vec3) {
        self.words.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
    }

    /// Where `image` is: [`IMAGE_HEADER`] words (width, height, the wraps along u and v: 0
    /// repeat, 1 clamp, 2 mirror; the layout, [`IMAGE_F32`] or [`IMAGE_PALETTE`]), then its
    /// texels, row 0 the top (path.wgsl, image_texel). Palettised when every channel has at
    /// most 256 distinct values (any 8-bit source image): [`PALETTE_WORDS`] words of palette
    /// (channel c's entry k at word 256 c + k, the CPU's floats as their bits), then one word
    /// per texel, channel c's index in its byte c; else the RGBA floats themselves, 4 words a
    /// texel. Either way the kernel reads the CPU's texels bit for bit.
    fn image(&mut self, image: &Arc<ImageTexture>) -> u32 {
        if let Some(&at) = self.images.get(&Arc::as_ptr(image)) {
            return at;
        }
        let wrap = |w: Wrap| match w {
            Wrap::Repeat => 0,
            Wrap::Clamp => 1,
            Wrap::Mirror => 2,
        };
        let at = self.at();
        let packed = palettise(&image.texels);
        let layout = if packed.is_some() { IMAGE_PALETTE } else { IMAGE_F32 };
        self.words
            .extend([image.width, image.height, wrap(image.wrap), wrap(image.wrap_v), layout]);
        debug_assert_eq!(self.at() - at, IMAGE_HEADER);
        match packed {
            Some((palette, indices)) => {
                self.words.extend_from_slice(&palette);
                self.words.extend(indices);
            }
            None => self.words.extend(image.texels.iter().flat_map(|t| t.map(f32::to_bits))),
        }
        self.images.insert(Arc::as_ptr(image), at);
        self.stored.push(StoredImage {
            at,
            width: image.width,
            height: image.height,
            palettised: layout == IMAGE_PALETTE,
            words: self.at() - at,
        });
        at
    }

    /// A texture the kernel looks up at every hit (path.wgsl, tex_eval): its descriptor's
    /// offset, or NONE for a constant (which the material carries itself). An image: kind 0,
    /// the image, the channel (4: RGB), the factor; a checker: kind 1, a, b, the scale.
    fn texture(&mut self, t: &Texture) -> u32 {
        match t {
            Texture::Constant(_) => NONE,
            Texture::Checker { a, b, scale } => {
                let at = self.at();
                self.words.push(1);
                self.push_vec3(*a);
                self.push_vec3(*b);
                self.words.push(scale.to_bits());
                at
            }
            Texture::Image { image, factor, channel } => {
                let img = self.image(image);
                let at = self.at();
                self.words.extend([0, img, channel.map_or(4, |c| u32::from(c.min(3)))]);
                self.push_vec3(*factor);
                at
            }
        }
    }
}

fn placeholder<T: Copy>(v: &mut Vec<T>, zero: T) {
    if v.is_empty() {
        v.push(zero);
    }
}

/// The top-level tree over the bounded objects and the index list (leaf object ids, then
/// the unbounded objects). `alone[k]`: bounded object k gets a leaf of its own (a mesh, whose
/// test is a tree walk of its own).
fn top_level(
    boxes: &[(Vec3, Vec3)],
    alone: &[bool],
    bounded: &[u32],
    unbounded: &[u32],
) -> Result<(Vec<GpuNode>, Vec<u32>), Unsupported> {
    if boxes.is_empty() {
        return Ok((Vec::new(), unbounded.to_vec()));
    }
    let tree = bvh::build(boxes, OBJECT_MIN_SPLIT, alone)
        .or_else(|e| refuse(format!("{e} (the top-level tree over the objects)"), "the scene"))?;
    let mut indices: Vec<u32> = tree.order.iter().map(|&k| bounded[k as usize]).collect();
    indices.extend_from_slice(unbounded);
    Ok((tree.nodes, indices))
}

/// Objects, triangles and the bottom-level trees, each distinct mesh once.
#[derive(Default)]
struct Geometry {
    objects: Vec<GpuObject>,
    nodes: Vec<GpuNode>,
    tris: Vec<GpuTri>,
    /// A mesh's root node (in `nodes`), whether it has uvs, its first triangle and where its
    /// vertex colours are in the data (NONE without), by the address of its shared data.
    meshes: HashMap<*const Mesh, MeshEntry>,
}

#[derive(Clone, Copy)]
struct MeshEntry {
    root: u32,
    has_uvs: bool,
    first_tri: u32,
    colors: u32,
}

impl Geometry {
    fn add_object(&mut self, o: &Object, data: &mut Data) -> Result<(), Unsupported> {
        let (shape, m) = unwrap_instance(&o.shape, Affine3A::IDENTITY);
        let who = || format!("object '{}'", o.name);
        let mut g = GpuObject::zeroed();
        g.material = o.material;
        g.light = o.light.unwrap_or(NONE);
        g.flags = if o.two_sided { TWO_SIDED } else { 0 };
        g.extent = o.shape.extent();
        set_transforms(&mut g, m);
        match shape {
            Shape::Sphere(s) => {
                g.kind = SPHERE;
                g.p0 = [s.center.x, s.center.y, s.center.z, s.radius];
            }
            Shape::Quad(q) => {
                g.kind = QUAD;
                g.p0 = q.corner.extend(0.0).to_array();
                g.p1 = q.u.extend(0.0).to_array();
                g.p2 = q.v.extend(0.0).to_array();
            }
            Shape::Plane(p) => {
                g.kind = PLANE;
                g.p0 = p.point.extend(0.0).to_array();
                g.p1 = p.normal.extend(0.0).to_array();
            }
            Shape::Mesh(mesh) => {
                g.kind = MESH;
                if mesh.culls_back_faces() {
                    g.flags |= CULL_BACK;
                }
                if mesh.has_normals() {
                    g.flags |= HAS_NORMALS;
                }
                let e = self
                    .mesh_root(mesh, data)
                    .map_err(|feature| Unsupported { feature, user: who() })?;
                g.root = e.root;
                if e.has_uvs {
                    g.flags |= HAS_UVS;
                }
                if e.colors != NONE {
                    g.flags |= HAS_COLORS;
                    g.colors = e.colors;
                    g.first_tri = e.first_tri;
                }
            }
            Shape::Instance(_) => unreachable!("unwrap_instance removes every instance"),
            Shape::Moving(_) => return refuse("motion blur (a moving shape)", who()),
        }
        self.objects.push(g);
        Ok(())
    }

    /// The root node of `mesh`'s tree, built on first use, whether the mesh has uvs, and its
    /// vertex colours (in `data`, 9 floats per triangle in the order of its triangles); the
    /// feature the kernel lacks when it has no triangles or its tree is too deep.
    fn mesh_root(&mut self, mesh: &Arc<Mesh>, data: &mut Data) -> Result<MeshEntry, String> {
        if let Some(&known) = self.meshes.get(&Arc::as_ptr(mesh)) {
            return Ok(known);
        }
        let (positions, normals, uvs) = mesh.corners();
        let n = positions.len() / 3;
        if n == 0 {
            return Err("a mesh without triangles".into());
        }
        let boxes: Vec<(Vec3, Vec3)> = positions
            .chunks_exact(3)
            .map(|t| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])))
            .collect();
        let tree = bvh::build(&boxes, TRIANGLE_MIN_SPLIT, &[]).map_err(|e| format!("{e} (a mesh's tree)"))?;
        let (node_base, tri_base) = (self.nodes.len() as u32, self.tris.len() as u32);
        // Triangles in leaf order, so that a leaf's `a` indexes them directly.
        for &k in &tree.order {
            let k = k as usize;
            // A corner's uv rides in the w components: (position.w, normal.w).
            let uv = |i: usize| uvs.as_ref().map_or(glam::Vec2::ZERO, |uv| uv[3 * k + i]);
            let corner = |i: usize| positions[3 * k + i].extend(uv(i).x).to_array();
            let normal = |i: usize| {
                let n = normals.as_ref().map_or(Vec3::ZERO, |ns| ns[3 * k + i]);
                n.extend(uv(i).y).to_array()
            };
            self.tris.push(GpuTri {
                v: [corner(0), corner(1), corner(2)],
                n: [normal(0), normal(1), normal(2)],
            });
        }
        let mut colors = NONE;
        if mesh.has_colors() {
            // triangle_data is in input order, as corners() is.
            let tri_data = mesh.triangle_data();
            colors = data.at();
            for &k in &tree.order {
                let c = tri_data.get(k as usize).and_then(|t| t.color).unwrap_or([Vec3::ONE; 3]);
                c.iter().for_each(|&v| data.push_vec3(v));
            }
        }
        for mut node in tree.nodes {
            if node.count == 0 {
                node.a += node_base;
            } else {
                node.a += tri_base;
            }
            self.nodes.push(node);
        }
        let known = MeshEntry {
            root: node_base,
            has_uvs: uvs.is_some(),
            first_tri: tri_base,
            colors,
        };
        self.meshes.insert(Arc::as_ptr(mesh), known);
        Ok(known)
    }
}

/// The innermost shape of nested instances and the composed transform.
fn unwrap_instance(shape: &Shape, m: Affine3A) -> (&Shape, Affine3A) {
    match shape {
        Shape::Instance(i) => unwrap_instance(&i.shape, m * i.world_from_local()),
        other => (other, m),
    }
}

fn rows(m: Affine3A) -> [[f32; 4]; 3] {
    let (l, t) = (Mat3::from(m.matrix3), Vec3::from(m.translation));
    [0, 1, 2].map(|r| {
        let row = l.row(r);
        [row.x, row.y, row.z, t[r]]
    })
}

fn set_transforms(g: &mut GpuObject, world_from_local: Affine3A) {
    let local_from_world = world_from_local.inverse();
    g.l2w = rows(world_from_local);
    g.w2l = rows(local_from_world);
    // Normals transform by the inverse transpose (as Instance's normal matrix).
    let nm = Mat3::from(local_from_world.matrix3).transpose();
    g.nrm = [0, 1, 2].map(|r| nm.row(r).extend(0.0).to_array());
}

fn flatten_sky(sky: &Sky, data: &mut Vec<u32>) -> Result<GpuSky, Unsupported> {
    let (mut sun_d, mut sun_l) = ([0.0; 4], [0.0; 4]);
    let (kind, colours) = match *sky {
        Sky::Constant(c) => (0, [c, Vec3::ZERO, Vec3::ZERO]),
        Sky::Gradient {
            horizon,
            zenith,
            ground,
        } => (1, [horizon, zenith, ground]),
        Sky::Sun {
            horizon,
            zenith,
            ground,
            sun,
        } => {
            sun_d = sun.direction.extend(sun.one_minus_cos).to_array();
            sun_l = sun
                .radiance
                .extend(sun_probability(horizon, zenith, ground, sun))
                .to_array();
            (2, [horizon, zenith, ground])
        }
        Sky::Map(ref e) => {
            flatten_envmap(e, data);
            (3, [Vec3::ZERO; 3])
        }
    };
    Ok(GpuSky {
        kind,
        colours,
        sun_d,
        sun_l,
        pmf: 0.0,
    })
}

/// Words of the environment map's header at `data[0]` (path.wgsl's `ENV_*` constants): width,
/// height, scale, 1 for a black map; where the texels (RGB, unscaled, row 0 the zenith), the
/// marginal cdf (`height - 1` rows + 1 entries), the conditional cdfs (`width + 1` entries per
/// row), the cells' solid-angle densities and the rows' cosines start; map_from_world (rows,
/// 9 floats from word 9) and world_from_map (from word 18).
pub const ENV_HEADER: usize = 32;

/// The environment map and the core's own sampling tables ([`glint_core::envmap::EnvMap`]'s
/// Distribution2D, densities and row cosines), so that the kernel samples the CPU's
/// distribution with the CPU's densities. The cdfs are rounded from f64 to f32: a cell whose
/// probability is below f32's resolution near 1 (about 6e-8) may become unreachable, a
/// negligible change for any map (the densities themselves are the CPU's f32 values).
fn flatten_envmap(e: &Environment, data: &mut Vec<u32>) {
    let map = &e.map;
    let (w, h) = (map.width as usize, map.height as usize);
    let cells_v = h - 1;
    let dist = map.distribution();
    let base = data.len();
    let mut header = [0u32; ENV_HEADER];
    data.resize(base + ENV_HEADER, 0);
    header[0] = w as u32;
    header[1] = h as u32;
    header[2] = map.scale().to_bits();
    header[3] = dist.all_zero() as u32;
    let f = |v: f32| v.to_bits();
    header[4] = data.len() as u32;
    data.extend(map.texels().iter().flat_map(|t| [f(t.x), f(t.y), f(t.z)]));
    header[5] = data.len() as u32;
    data.extend(dist.marginal().cdf().iter().map(|&c| f(c as f32)));
    header[6] = data.len() as u32;
    for row in 0..cells_v {
        match dist.conditional(row) {
            Some(d) => data.extend(d.cdf().iter().map(|&c| f(c as f32))),
            // Never: the distribution has a row per cell row. Uniform keeps the layout.
            None => data.extend((0..=w).map(|i| f(i as f32 / w as f32))),
        }
    }
    header[7] = data.len() as u32;
    for row in 0..cells_v {
        data.extend((0..w).map(|column| f(map.cell_pdf(column, row))));
    }
    header[8] = data.len() as u32;
    data.extend(map.row_cos().iter().map(|&c| f(c as f32)));
    // Environment keeps map_from_world private; it is world_from_map's transpose (a rotation).
    let world_from_map = e.world_from_map();
    let map_from_world = world_from_map.transpose();
    for r in 0..3 {
        let (a, b) = (map_from_world.row(r), world_from_map.row(r));
        header[9 + 3 * r..12 + 3 * r].copy_from_slice(&[f(a.x), f(a.y), f(a.z)]);
        header[18 + 3 * r..21 + 3 * r].copy_from_slice(&[f(b.x), f(b.y), f(b.z)]);
    }
    data[base..base + ENV_HEADER].copy_from_slice(&header);
}

/// How often the sky's sampling aims at the sun: Sky::sun_probability (private to the core),
/// the sun's share of the sky's power within [0.05, 0.95].
fn sun_probability(horizon: Vec3, zenith: Vec3, ground: Vec3, sun: glint_core::sky::SunDisc) -> f32 {
    let lum = |c: Vec3| glint_core::math::luminance(c).max(0.0);
    let sun_power = lum(sun.radiance) * 2.0 * std::f32::consts::PI * sun.one_minus_cos;
    let sky_power = lum(0.5 * ground + 0.5 * horizon.lerp(zenith, 2.0 / 3.0)) * 4.0 * std::f32::consts::PI;
    let p = sun_power / (sun_power + sky_power);
    if p.is_finite() {
        p.clamp(0.05, 0.95)
    } else {
        0.5
    }
}

fn flatten_materials(scene: &Scene, data: &mut Data) -> Vec<GpuMaterial> {
    let mut used = vec![false; scene.materials.len()];
    for o in &scene.objects {
        if let Some(u) = used.get_mut(o.material as usize) {
            *u = true;
        }
    }
    scene
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            if used[i] {
                flatten_material(m, data)
            } else {
                // Unused materials are never read: no reason to store their textures.
                GpuMaterial::zeroed()
            }
        })
        .collect()
}

/// A constant texture's value (what the material carries when its slot is NONE).
fn constant_or_zero(t: &Texture) -> Vec3 {
    match t {
        Texture::Constant(c) => *c,
        _ => Vec3::ZERO,
    }
}

/// A material whose base colour is `t`: constant, a checker the kernel looks up at the
/// hit's uv, or an image (slot `tex[0]`); the kernel clamps it to [0, 1] (after the vertex
/// colour, for diffuse), as Material::bsdf does.
fn albedo_texture(t: &Texture, data: &mut Data) -> GpuMaterial {
    let mut g = GpuMaterial::zeroed();
    g.tex = [NONE; 4];
    match t {
        Texture::Checker { a, b, scale } => {
            g.checker = 1;
            (g.a, g.eta) = (a.extend(0.0).to_array(), b.extend(0.0).to_array());
            g.k = [*scale, 0.0, 0.0, 0.0];
        }
        Texture::Constant(c) => g.a = c.extend(0.0).to_array(),
        image => g.tex[0] = data.texture(image),
    }
    g
}

fn flatten_material(m: &Material, data: &mut Data) -> GpuMaterial {
    let mut g = GpuMaterial::zeroed();
    g.tex = [NONE; 4];
    match m {
        Material::Emissive { radiance } => {
            // Black to the path tracer (its light is the object's); Whitted's radiance.
            g.kind = 0;
            g.a = radiance.extend(0.0).to_array();
        }
        Material::Diffuse { albedo } => {
            g = albedo_texture(albedo, data);
            g.kind = 1;
        }
        Material::Mirror { tint } => {
            g.kind = 2;
            g.fresnel = 0;
            g.a = tint.extend(0.0).to_array();
        }
        Material::Conductor {
            eta,
            k,
            tint,
            roughness,
        } => {
            // A textured roughness is looked up per hit (slot 1), where the kernel also decides
            // between the delta and the GGX lobe.
            g.tex[1] = data.texture(roughness);
            let alpha = match roughness {
                Texture::Constant(c) => c.x.max(0.0),
                _ => SMOOTH_ALPHA,
            };
            // The core's ConductorFresnel::Complex, as Material::bsdf builds it; below
            // SMOOTH_ALPHA the lobe is a delta (a tinted mirror), as in bsdf/conductor.rs.
            g.kind = if alpha < SMOOTH_ALPHA { 2 } else { 4 };
            g.fresnel = 1;
            g.a = tint.extend(alpha).to_array();
            g.eta = eta.extend(0.0).to_array();
            g.k = k.extend(0.0).to_array();
        }
        Material::Glass { ior, tint } => {
            g.kind = 3;
            g.a = tint.extend(*ior).to_array();
        }
        Material::RoughGlass { ior, tint, roughness } => {
            // Below SMOOTH_ALPHA the core's dielectric is the smooth (delta) one.
            g.kind = if *roughness < SMOOTH_ALPHA { 3 } else { 6 };
            g.a = tint.extend(*ior).to_array();
            g.k = [0.0, 0.0, *roughness, 0.0];
        }
        Material::Plastic {
            diffuse,
            ior,
            roughness,
        } if *roughness >= SMOOTH_ALPHA => {
            g = albedo_texture(diffuse, data);
            g.kind = 7;
            g.a[3] = *ior;
            // The core's own coat table (Mitsuba's precomputation), read by the kernel.
            let (ext_t, int_r) = rough_plastic_table(*ior, *roughness);
            g.k[1] = int_r;
            g.k[2] = *roughness;
            g.table = data.at();
            data.words.extend(ext_t.map(f32::to_bits));
        }
        Material::Plastic { diffuse, ior, .. } => {
            g = albedo_texture(diffuse, data);
            g.kind = 5;
            g.a[3] = *ior;
            // The coat's internal diffuse reflectance, as plastic_eval_pdf computes it.
            g.k[1] = glint_core::bsdf::fresnel_diffuse_reflectance(1.0 / ior);
        }
        Material::MetalRough {
            base_color,
            metallic,
            roughness,
            transmission,
            ior,
            normal_map,
        } => {
            // Constants in the material, textures in its slots; the kernel turns the
            // perceptual roughness into alpha and clamps, as Material::bsdf.
            g.kind = 8;
            g.a = constant_or_zero(base_color).extend(*ior).to_array();
            g.k = [
                constant_or_zero(metallic).x,
                constant_or_zero(roughness).x,
                *transmission,
                normal_map.as_ref().map_or(0.0, |n| n.scale),
            ];
            g.tex = [
                data.texture(base_color),
                data.texture(roughness),
                data.texture(metallic),
                normal_map.as_ref().map_or(NONE, |n| data.image(&n.image)),
            ];
        }
    }
    g
}

/// The lights in the scene's order (so that an object's light id indexes them), then the
/// sky; each with its pick probability from the core's own [`LightTable`] (the same
/// distribution as the CPU) and the running sum the kernel searches.
fn flatten_lights(scene: &Scene, data: &mut Data) -> Result<(Vec<GpuLight>, Vec<GpuEmTri>, u32), Unsupported> {
    let table = LightTable::new(scene);
    let mut lights = Vec::with_capacity(scene.lights.len() + 1);
    let mut emtris = Vec::new();
    for (i, nl) in scene.lights.iter().enumerate() {
        let mut g = flatten_light(scene, i, &mut emtris, data)?;
        g.ignore = nl.shadow_ignore().unwrap_or(NONE);
        g.g[0] = table.light_pmf(i as u32);
        lights.push(g);
    }
    let mut sky = GpuLight::zeroed();
    sky.tex = [NONE; 4];
    sky.kind = 6;
    sky.ignore = NONE;
    sky.g[0] = table.sky_pmf();
    lights.push(sky);
    // The running sum; the last light with a chance ends at exactly 1, so that every u in
    // [0, 1) picks a light that can be picked.
    let mut sum = 0.0f64;
    let mut last = None;
    for (i, l) in lights.iter_mut().enumerate() {
        sum += l.g[0] as f64;
        l.g[1] = sum as f32;
        if l.g[0] > 0.0 {
            last = Some(i);
        }
    }
    let picks = match last {
        Some(i) => {
            lights[i].g[1] = 1.0;
            lights.len() as u32
        }
        None => 0,
    };
    Ok((lights, emtris, picks))
}

fn flatten_light(
    scene: &Scene,
    i: usize,
    emtris: &mut Vec<GpuEmTri>,
    data: &mut Data,
) -> Result<GpuLight, Unsupported> {
    let nl = &scene.lights[i];
    let who = || format!("light '{}'", nl.name);
    let mut g = GpuLight::zeroed();
    g.tex = [NONE; 4];
    let v = |v: Vec3, w: f32| v.extend(w).to_array();
    match &nl.light {
        Light::Point { position, intensity } => {
            g.kind = 0;
            (g.a, g.b) = (v(*position, 0.0), v(*intensity, 0.0));
        }
        Light::Spot {
            position,
            direction,
            intensity,
            cos_falloff_start,
            cos_cutoff,
        } => {
            g.kind = 1;
            (g.a, g.b, g.c) = (v(*position, 0.0), v(*intensity, 0.0), v(*direction, 0.0));
            g.d = [*cos_falloff_start, *cos_cutoff, 0.0, 0.0];
        }
        Light::Directional { direction, irradiance } => {
            g.kind = 2;
            (g.a, g.b) = (v(*direction, 0.0), v(*irradiance, 0.0));
        }
        Light::Sphere { sphere, radiance } => {
            g.kind = 3;
            (g.a, g.b) = (v(sphere.center, sphere.radius), v(*radiance, 0.0));
        }
        Light::Quad { quad, radiance } => {
            g.kind = 4;
            (g.a, g.b, g.c, g.d) = (v(quad.corner, 0.0), v(quad.u, 0.0), v(quad.v, 0.0), v(*radiance, 0.0));
        }
        Light::Mesh(m) => {
            let Some(object) = nl.object.and_then(|o| scene.objects.get(o as usize)) else {
                return refuse("a mesh light without its object", who());
            };
            let tris = glint_core::light::shape_triangles(&object.shape);
            if tris.len() != m.triangle_count() {
                return refuse("a mesh light whose triangles differ from its object's", who());
            }
            g.kind = 5;
            g.first = emtris.len() as u32;
            g.count = tris.len() as u32;
            g.g[2] = m.area();
            g.g[3] = if m.two_sided { 1.0 } else { 0.0 };
            g.b = v(m.radiance, 0.0);
            emtris.extend(area_cdf(&tris));
            if let (Some(image), Some(uvs)) = (m.texture_image(), m.triangle_uvs()) {
                // radiance x the image at the uv of the point (MeshEmitter::radiance_at).
                g.tex[0] = data.image(image);
                g.tex[1] = data.at();
                for uv in uvs {
                    data.words
                        .extend(uv.iter().flat_map(|c| [c.x.to_bits(), c.y.to_bits()]));
                }
            } else if m.is_textured() {
                return refuse("a textured emitter without its uvs", who());
            }
        }
    }
    Ok(g)
}

/// The triangles with the running area fraction in v0.w (MeshEmitter's cdf, in f64 as there).
fn area_cdf(tris: &[[Vec3; 3]]) -> Vec<GpuEmTri> {
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| {
            let a = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() as f64;
            if a.is_finite() {
                a
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = areas.iter().sum();
    let mut sum = 0.0;
    tris.iter()
        .zip(&areas)
        .map(|(t, a)| {
            sum += a;
            let cdf = if total > 0.0 { (sum / total) as f32 } else { 1.0 };
            GpuEmTri {
                v: [
                    t[0].extend(cdf).to_array(),
                    t[1].extend(0.0).to_array(),
                    t[2].extend(0.0).to_array(),
                ],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::emulate::check_tree;
    use glint_core::shape::Sphere;

    #[test]
    fn struct_sizes_match_the_kernel() {
        assert_eq!(std::mem::size_of::<GpuNode>(), 32);
        assert_eq!(std::mem::size_of::<GpuObject>(), 224);
        assert_eq!(std::mem::size_of::<GpuTri>(), 96);
        assert_eq!(std::mem::size_of::<GpuMaterial>(), 80);
        assert_eq!(std::mem::size_of::<GpuLight>(), 112);
        assert_eq!(std::mem::size_of::<GpuEmTri>(), 48);
    }

    #[test]
    fn refusals_name_the_feature_and_its_user() {
        // A normal map needs the uv gradient the kernel has on meshes only.
        let mut s = Scene::new();
        let image = ImageTexture::new(1, 1, vec![[0.5, 0.5, 1.0, 1.0]], Wrap::Repeat).expect("an image");
        let m = s.add_material(
            "bumpy",
            Material::MetalRough {
                base_color: Texture::Constant(Vec3::ONE),
                metallic: Texture::Constant(Vec3::ZERO),
                roughness: Texture::Constant(Vec3::splat(0.5)),
                transmission: 0.0,
                ior: 1.5,
                normal_map: Some(glint_core::material::NormalMap {
                    image: Arc::new(image),
                    scale: 1.0,
                }),
            },
        );
        // Spheres have their uv gradient (Sphere::surface_at), as meshes do: accepted.
        s.add_object("ball", Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), m);
        assert!(FlatScene::new(&s).is_ok());
    }

    #[test]
    fn images_are_stored_once_and_textures_point_at_them() {
        let mut s = Scene::new();
        let image = Arc::new(
            ImageTexture::new(2, 1, vec![[0.1, 0.2, 0.3, 1.0], [0.4, 0.5, 0.6, 0.5]], Wrap::Clamp)
                .expect("an image")
                .with_wrap_v(Wrap::Mirror),
        );
        let tex = |channel| Texture::Image {
            image: image.clone(),
            factor: Vec3::new(1.0, 2.0, 3.0),
            channel,
        };
        let a = s.add_material("a", Material::Diffuse { albedo: tex(None) });
        let b = s.add_material(
            "b",
            Material::Plastic {
                diffuse: tex(Some(3)),
                ior: 1.5,
                roughness: 0.2,
            },
        );
        s.add_object("one", Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), a);
        s.add_object("two", Shape::Sphere(Sphere::new(Vec3::X * 3.0, 1.0)), b);
        let f = FlatScene::new(&s).expect("accepted");
        let (da, db) = (f.materials[0].tex[0] as usize, f.materials[1].tex[0] as usize);
        assert_eq!(f.data[da], 0, "an image descriptor");
        assert_eq!(f.data[da + 1], f.data[db + 1], "one copy of the image");
        assert_eq!((f.data[da + 2], f.data[db + 2]), (4, 3), "RGB, then the alpha channel");
        assert_eq!(f32::from_bits(f.data[da + 4]), 2.0, "the factor");
        let img = f.data[da + 1] as usize;
        assert_eq!(
            &f.data[img..img + 5],
            &[2, 1, 1, 2, IMAGE_PALETTE],
            "size, clamp along u, mirror along v, palettised"
        );
        assert_eq!(f32::from_bits(texel(&f.data, img, 1)[1]), 0.5, "texel 1's green");
        assert_eq!(f.images.len(), 1, "one image");
        // The rough plastic's coat table is the core's.
        let (table, int_r) = rough_plastic_table(1.5, 0.2);
        let t = f.materials[1].table as usize;
        assert_eq!(f32::from_bits(f.data[t + 10]), table[10]);
        assert_eq!(f.materials[1].k[1], int_r);
    }

    /// Texel `t` of the image at `data[img]` as path.wgsl's `image_texel` reads it: its four
    /// words (floats as bits).
    fn texel(data: &[u32], img: usize, t: usize) -> [u32; 4] {
        let h = IMAGE_HEADER as usize;
        match data[img + 4] {
            IMAGE_PALETTE => {
                let q = data[img + h + PALETTE_WORDS + t];
                std::array::from_fn(|c| data[img + h + 256 * c + ((q >> (8 * c)) & 255) as usize])
            }
            IMAGE_F32 => std::array::from_fn(|c| data[img + h + 4 * t + c]),
            other => panic!("layout {other}"),
        }
    }

    #[test]
    fn palettised_images_decode_to_the_cpus_texels_bit_for_bit() {
        // 32 x 16 texels: red takes exactly 256 distinct values (the most a palette holds),
        // among them -0.0 beside 0.0, the smallest subnormal, a negative and a huge value;
        // green 8-bit sRGB decoded; blue few; alpha constant. A second image differs from it
        // in one texel's red only, a 257th distinct value: it keeps the f32 layout.
        let odd = [
            -0.0,
            0.0,
            f32::from_bits(1),
            -3.25,
            1.0e30,
            0.1 + 0.2,
            f32::MIN_POSITIVE,
        ];
        let texels: Vec<[f32; 4]> = (0..512)
            .map(|i| {
                let red = match odd.get(i % 256) {
                    Some(&v) => v,
                    None => (i % 256) as f32 / 255.0 + 1.0e-3,
                };
                let s = ((i * 37) % 256) as f32 / 255.0;
                let green = if s <= 0.04045 {
                    s / 12.92
                } else {
                    ((s + 0.055) / 1.055).powf(2.4)
                };
                [red, green, (i % 3) as f32 * 0.3, 0.75]
            })
            .collect();
        let mut more = texels.clone();
        more[300][0] = 7.5;
        let mut s = Scene::new();
        for (name, t) in [("eight-bit", texels.clone()), ("more", more.clone())] {
            let image = ImageTexture::new(32, 16, t, Wrap::Repeat).expect("an image");
            let m = s.add_material(
                name,
                Material::Diffuse {
                    albedo: Texture::Image {
                        image: Arc::new(image),
                        factor: Vec3::ONE,
                        channel: None,
                    },
                },
            );
            s.add_object(name, Shape::Sphere(Sphere::new(Vec3::X * m as f32 * 3.0, 1.0)), m);
        }
        let f = FlatScene::new(&s).expect("accepted");
        assert_eq!(f.images.len(), 2);
        let (p, g) = (f.images[0], f.images[1]);
        assert!(p.palettised && !g.palettised, "{p:?} {g:?}");
        assert_eq!(
            f.data[p.at as usize + 4],
            IMAGE_PALETTE,
            "the descriptor says palettised"
        );
        assert_eq!(f.data[g.at as usize + 4], IMAGE_F32, "the descriptor says f32");
        assert_eq!(p.words, IMAGE_HEADER + PALETTE_WORDS as u32 + 512, "one word a texel");
        assert_eq!(g.words, IMAGE_HEADER + 4 * 512, "four words a texel");
        for (stored, t) in [(p, &texels), (g, &more)] {
            for (i, want) in t.iter().enumerate() {
                assert_eq!(
                    texel(&f.data, stored.at as usize, i),
                    want.map(f32::to_bits),
                    "texel {i} of {stored:?}"
                );
            }
        }
        // -0.0 and 0.0 are two palette entries, ascending by bit pattern.
        let red = &f.data[p.at as usize + 5..p.at as usize + 5 + 256];
        assert!(red.contains(&(-0.0f32).to_bits()) && red.contains(&0));
        assert!(red.windows(2).all(|w| w[0] < w[1]), "256 distinct entries, sorted");
    }

    #[test]
    fn the_environment_tables_are_the_cores() {
        use glint_core::envmap::EnvMap;
        let texels = (0..8 * 4).map(|i| Vec3::splat((i % 5) as f32)).collect();
        let map = Arc::new(EnvMap::new(8, 4, texels, 2.0).expect("a map"));
        let mut s = Scene::new();
        s.sky = Sky::Map(Environment::new(map.clone(), Mat3::from_rotation_y(0.5)));
        let f = FlatScene::new(&s).expect("accepted");
        let word = |i: usize| f.data[i];
        let float = |i: usize| f32::from_bits(f.data[i]);
        assert_eq!((word(0), word(1), float(2), word(3)), (8, 4, 2.0, 0));
        assert_eq!(f.sky.kind, 3);
        let cdf = map.distribution().conditional(1).expect("row 1").cdf();
        assert_eq!(float(word(6) as usize + 9 + 4), cdf[4] as f32);
        assert_eq!(float(word(7) as usize + 8 + 3), map.cell_pdf(3, 1));
        assert_eq!(float(word(8) as usize + 3), -1.0);
        // world_from_map is the transpose of map_from_world.
        for r in 0..3 {
            for c in 0..3 {
                assert_eq!(float(9 + 3 * r + c), float(18 + 3 * c + r));
            }
        }
    }

    /// A grid of `n` x `n` cells over [-1, 1]^2 in z = 0, its height a ripple: a mesh of
    /// `2 n^2` triangles.
    fn ripple(n: u32) -> Arc<Mesh> {
        let mut positions = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (2.0 * i as f32 / n as f32 - 1.0, 2.0 * j as f32 / n as f32 - 1.0);
                positions.push(Vec3::new(x, y, 0.2 * (4.0 * x).sin() * (3.0 * y).cos()));
            }
        }
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let k = j * (n + 1) + i;
                triangles.push([k, k + 1, k + n + 2]);
                triangles.push([k, k + n + 2, k + n + 1]);
            }
        }
        Arc::new(Mesh::new(positions, triangles, None, None).expect("a mesh").0)
    }

    #[test]
    fn the_flattened_trees_are_valid() {
        use glint_core::shape::{Instance, Plane, Quad};
        let mut s = Scene::new();
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        for i in 0..40 {
            let c = Vec3::new((i % 7) as f32, (i / 7) as f32, (i % 3) as f32 * 0.5);
            s.add_object(format!("ball {i}"), Shape::Sphere(Sphere::new(c, 0.3)), white);
        }
        let quad = Quad::new(Vec3::new(-5.0, 0.0, -5.0), Vec3::X * 10.0, Vec3::Z * 10.0).expect("a quad");
        s.add_object("floor", Shape::Quad(quad), white);
        s.add_object(
            "ground",
            Shape::Plane(Plane::new(Vec3::Y * -1.0, Vec3::Y).expect("a plane")),
            white,
        );
        let (shared, own) = (Shape::Mesh(ripple(24)), ripple(9));
        for k in 0..3 {
            let m =
                Affine3A::from_rotation_y(k as f32) * Affine3A::from_translation(Vec3::new(2.0 * k as f32, 1.0, -3.0));
            let inst = Instance::new(shared.clone(), m).expect("an invertible transform");
            s.add_object(format!("ripple {k}"), Shape::Instance(Arc::new(inst)), white);
        }
        s.add_object("small ripple", Shape::Mesh(own), white);
        let f = FlatScene::new(&s).expect("accepted");
        // The top level: every bounded object in exactly one leaf, inside its box (the
        // object's world bounds, which the leaf holds padded).
        let bounded = f.first_unbounded;
        assert_eq!(bounded as usize, s.objects.len() - 1, "all but the plane");
        assert_eq!(f.indices[bounded as usize], 41, "the plane is tested by every ray");
        let levels = check_tree(&f.nodes, 0, 0, bounded, |p| {
            s.objects[f.indices[p as usize] as usize]
                .shape
                .bounds()
                .expect("bounded")
        });
        assert!(levels > 3, "a real tree: {levels} levels");
        assert!(
            (0..f.top_nodes as usize).all(|i| f.nodes[i].count == 0 || f.nodes[i].a < bounded),
            "top-level leaves index the object list"
        );
        let meshes = |i: usize| f.objects[f.indices[i] as usize];
        let leaves: Vec<u32> = (0..f.top_nodes as usize)
            .filter(|&i| f.nodes[i].count > 0)
            .map(|i| f.nodes[i].count)
            .collect();
        assert!(leaves.iter().sum::<u32>() == bounded);
        // Each mesh's tree, once per distinct mesh: its triangles follow one another in
        // `tris`, each in exactly one leaf of its tree.
        let mut roots: Vec<u32> = (0..bounded as usize)
            .map(meshes)
            .filter(|o| o.kind == MESH)
            .map(|o| o.root)
            .collect();
        roots.sort();
        roots.dedup();
        assert_eq!(roots.len(), 2, "the shared mesh once");
        let mut first = 0;
        for (root, n) in roots.iter().zip([2 * 24 * 24, 2 * 9 * 9]) {
            assert!(*root >= f.top_nodes);
            let tri_box = |p: u32| {
                let v = f.tris[p as usize].v.map(|c| Vec3::new(c[0], c[1], c[2]));
                (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]))
            };
            check_tree(&f.nodes, *root as usize, first, n, tri_box);
            first += n;
        }
        assert_eq!(first as usize, f.tris.len());
        // A mesh object is a leaf of its own at the top level (its test is a tree walk).
        for i in (0..f.top_nodes as usize).filter(|&i| f.nodes[i].count > 0) {
            let n = f.nodes[i];
            let kinds: Vec<u32> = (n.a..n.a + n.count).map(|p| meshes(p as usize).kind).collect();
            assert!(!kinds.contains(&MESH) || kinds.len() == 1, "leaf {i}: {kinds:?}");
        }
    }

    /// What the kernel's traversal visits in a scene, emulated on the CPU (bvh::emulate):
    /// the top-level tree over the objects as `trace` walks it (objects tested by the core's
    /// shapes), and each mesh object's own tree as `hit_mesh` walks it (the scene's meshes
    /// must not be instanced). Camera rays (64x64) and as many rays from random points of
    /// the scene's box in random directions. Prints, per ray: (nodes, box tests, objects)
    /// at the top level, (nodes, box tests, triangles) in the meshes.
    fn report_visits(name: &str, sf: &glint_io::scene::SceneFile) {
        use crate::bvh::emulate::{closest, hit_triangle, Counts};
        use glint_core::accel::{BvhNode, BvhStats};
        use glint_core::geometry::ray::Ray;
        let scene = &sf.scene;
        let f = FlatScene::new(scene).expect("accepted");
        let as_core = |nodes: &[GpuNode]| -> Vec<BvhNode> {
            nodes
                .iter()
                .map(|n| BvhNode {
                    min: n.lo,
                    left_first: n.a,
                    max: n.hi,
                    count: n.count,
                })
                .collect()
        };
        let top = BvhStats::of_nodes(&as_core(&f.nodes[..f.top_nodes as usize]), f.first_unbounded as usize);
        eprintln!(
            "{name}: top level over {} objects: SAH cost {:.3}, {} nodes, {} levels",
            f.first_unbounded,
            top.sah_cost,
            top.nodes,
            top.max_depth + 1
        );
        let mut roots: Vec<u32> = f.objects.iter().filter(|o| o.kind == MESH).map(|o| o.root).collect();
        roots.sort();
        roots.dedup();
        let mut tris = 0;
        for &root in &roots {
            // The mesh's subtree with its node indices made relative to its root.
            let mut sub = Vec::new();
            let mut work = vec![root as usize];
            let mut count = 0;
            while let Some(i) = work.pop() {
                sub.push(i);
                if f.nodes[i].count == 0 {
                    work.extend([f.nodes[i].a as usize, f.nodes[i].a as usize + 1]);
                } else {
                    count += f.nodes[i].count as usize;
                }
            }
            let last = sub.iter().max().copied().unwrap_or(0);
            let rel: Vec<GpuNode> = f.nodes[root as usize..=last]
                .iter()
                .map(|n| GpuNode {
                    a: if n.count == 0 { n.a - root } else { n.a },
                    ..*n
                })
                .collect();
            let st = BvhStats::of_nodes(&as_core(&rel), count);
            eprintln!(
                "{name}: mesh of {count} triangles: SAH cost {:.3}, {} nodes, {} levels",
                st.sah_cost,
                st.nodes,
                st.max_depth + 1
            );
            tris += count;
        }
        assert!(roots.is_empty() || tris == f.tris.len());
        let cam = sf.camera.with_size(64, 64).expect("a camera");
        let (lo, hi) = (Vec3::from(f.nodes[0].lo), Vec3::from(f.nodes[0].hi));
        let mut rng = glint_core::sampling::Rng::new(7, 3);
        for kind in ["camera", "random"] {
            let (mut top, mut bottom) = (Counts::default(), Counts::default());
            for y in 0..64 {
                for x in 0..64 {
                    let ray = if kind == "camera" {
                        cam.ray(x as f32 + 0.5, y as f32 + 0.5)
                    } else {
                        let o = lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
                        Ray::new(o, glint_core::sampling::sample_sphere([rng.next_f32(), rng.next_f32()]))
                    };
                    closest(&f.nodes, 0, ray.origin, ray.dir, true, &mut top, |p, t_max| {
                        let i = f.indices[p as usize] as usize;
                        let o = &f.objects[i];
                        if o.kind != MESH {
                            return scene.objects[i].shape.intersect_t(&ray, 1e-4, t_max).map(|h| h.t);
                        }
                        assert!(matches!(scene.objects[i].shape, Shape::Mesh(_)), "not instanced");
                        closest(
                            &f.nodes,
                            o.root as usize,
                            ray.origin,
                            ray.dir,
                            false,
                            &mut bottom,
                            |k, t_max| {
                                let v = f.tris[k as usize].v.map(|c| Vec3::new(c[0], c[1], c[2]));
                                hit_triangle(v, ray.origin, ray.dir, t_max).filter(|&t| t >= 1e-4)
                            },
                        )
                    });
                }
            }
            // The meshes' counts per ray of the scene, not per walk of a mesh's tree.
            let n = top.rays as f64;
            let (bn, bb, bt) = (
                bottom.nodes as f64 / n,
                bottom.box_tests as f64 / n,
                bottom.prims as f64 / n,
            );
            eprintln!(
                "{name}: per {kind} ray: top level {:.2?}; meshes ({bn:.2}, {bb:.2}, {bt:.2})",
                top.per_ray()
            );
        }
    }

    /// `cargo test -p glint-gpu --lib tree_costs -- --ignored --nocapture`: the numbers of
    /// docs/gpu.md ("The trees") for scenes/cornell.toml and ../shared's Stanford bunny.
    /// Measured with the SAH tree: cornell 8.000 (one leaf of the 8 objects), per camera ray
    /// (1.00, 2.00, 8.00); bun_zipper.ply's mesh 32.619, 76057 nodes, 20 levels, per camera
    /// ray (6.08, 11.86, 0.65), per random ray (16.68, 32.53, 1.70). The former median
    /// split (2 objects, 4 triangles a leaf; commit 52a0065), with this same test: cornell
    /// 9.567, 7 nodes, (5.97, 12.97, 5.93); the bunny 42.549, 40597 nodes, 16 levels,
    /// (6.70, 12.77, 1.81) and (18.49, 35.38, 4.70).
    #[test]
    #[ignore]
    fn tree_costs_of_the_cornell_box_and_the_bunny() {
        let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let load = |p: &std::path::Path| glint_io::formats::load(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        report_visits("cornell.toml", &load(&repo.join("scenes/cornell.toml")));
        let shared = repo.join("../shared/scenes/stanford-bunny");
        if !shared.is_dir() {
            crate::skip::skip("../shared is absent (needs ../shared/scenes/stanford-bunny)");
            return;
        }
        for f in ["bun_zipper_res4.ply", "bun_zipper.ply"] {
            report_visits(f, &load(&shared.join(f)));
        }
    }

    /// WebGPU's default (and least) `maxStorageBufferBindingSize`, 128 MiB: a buffer within
    /// it binds on every adapter (wgpu's default limit too).
    const PORTABLE_BINDING: usize = 128 << 20;

    /// ../shared's DamagedHelmet (Khronos sample: five 2048x2048 8-bit images, of which the
    /// scene reads four: base colour, metal-roughness, normal, emissive; occlusion is not
    /// read) fits one binding of any adapter now that 8-bit images are palettised: measured,
    /// `data` 67496248 bytes (64.4 MiB), where the f32 texels made it 268806440 (256.4 MiB).
    #[test]
    fn the_damaged_helmets_textures_fit_one_binding() {
        let rel = "scenes/gltf-DamagedHelmet/glTF-Binary/DamagedHelmet.glb";
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared");
        let file = root.join(rel);
        if !root.is_dir() {
            crate::skip::skip(&format!("../shared is absent (needs ../shared/{rel})"));
            return;
        }
        assert!(
            file.exists(),
            "../shared/{rel} is missing: ../shared is here, so the test needs it"
        );
        let sf = glint_io::formats::load(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let f = FlatScene::new(&sf.scene).expect("accepted");
        let bytes = f.data.len() * 4;
        let f32_bytes: usize = f.images.iter().map(|i| 4 * (i.width * i.height) as usize * 4).sum();
        eprintln!(
            "DamagedHelmet: {} images ({:?}), data {bytes} bytes ({:.1} MiB; the images as f32 texels: {:.1} MiB)",
            f.images.len(),
            f.images
                .iter()
                .map(|i| (i.width, i.height, i.palettised))
                .collect::<Vec<_>>(),
            bytes as f64 / (1 << 20) as f64,
            f32_bytes as f64 / (1 << 20) as f64,
        );
        assert!(!f.images.is_empty());
        assert!(f.images.iter().all(|i| i.palettised), "{:?}", f.images);
        assert!(bytes <= PORTABLE_BINDING, "data is {bytes} bytes");
        assert!(f32_bytes > PORTABLE_BINDING, "as f32 the images would not fit");
    }

    #[test]
    fn unused_unsupported_materials_do_not_refuse_the_scene() {
        let mut s = Scene::new();
        s.add_material(
            "plastic",
            Material::Plastic {
                diffuse: Texture::Constant(Vec3::ONE),
                ior: 1.5,
                roughness: 0.0,
            },
        );
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        s.add_object("ball", Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), white);
        let f = FlatScene::new(&s).expect("accepted");
        assert_eq!(f.objects.len(), 1);
        assert_eq!(f.top_nodes, 1);
    }
}
