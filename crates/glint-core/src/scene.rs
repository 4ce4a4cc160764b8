//! A scene: objects (a shape with a material), lights, a sky. Built in code or by a loader.
//!
//! Ray queries ([`Scene::intersect`], [`Scene::occluded`]) test every object (the naive
//! loop, O(objects) per ray) until [`Scene::build_accel`] builds a bounding volume
//! hierarchy ([`crate::accel`]) over the bounded objects; planes stay in a short list that is
//! tested for every ray. The caller builds it once the scene is complete: adding an object
//! or a light drops it (back to the naive loop), so a query never sees a stale tree.
//!
//! Both paths give the same closest hit, bit for bit: among hits at the same t the object
//! with the highest id wins, as in the naive loop. `occluded` reports *a* blocker, which
//! may be a different one with and without the tree.

use crate::accel::bvh8::LeafVisitor;
pub use crate::accel::{Accel, BvhStats, TraversalStats};
use crate::accel::{Bvh, NoCount, TraversalCounter};
use crate::geometry::hit::PrimHit;
pub use crate::geometry::hit::{CastHit, Hit};
use crate::geometry::ray::Ray;
use crate::geometry::shape::{Shape, Sphere, Sphere4};
use crate::light::Light;
use crate::material::Material;
use crate::sky::Sky;
use glam::Vec3;
use std::sync::Arc;

/// Index of a material in [`Scene::materials`].
pub type MaterialId = u32;
/// Index of an object in [`Scene::objects`].
pub type ObjectId = u32;
/// Index of a light in [`Scene::lights`].
pub type LightId = u32;

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub shape: Shape,
    pub material: MaterialId,
    /// The area light this object is the visible surface of, if any.
    pub light: Option<LightId>,
    /// Whether the back side (against the geometric normal) is shaded like the front. A
    /// one-sided object's back is black (as in Mitsuba); glass ignores this, because light
    /// must leave it through the back of its surface.
    pub two_sided: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct NamedLight {
    pub name: String,
    pub light: Light,
    /// The object that makes an area light visible (to the camera, mirrors and glass).
    pub object: Option<ObjectId>,
}

impl NamedLight {
    /// The object a shadow ray towards this light skips: the light's own surface when it
    /// cannot shadow itself ([`Light::shadows_itself`]), else none.
    pub fn shadow_ignore(&self) -> Option<ObjectId> {
        if self.light.shadows_itself() {
            None
        } else {
            self.object
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub objects: Vec<Object>,
    pub materials: Vec<Material>,
    pub material_names: Vec<String>,
    pub lights: Vec<NamedLight>,
    pub sky: Sky,
    /// Constant ambient light added to diffuse surfaces (Whitted's ambient term); zero by
    /// default, because it is not physical.
    pub ambient: Vec3,
    /// What moves while the shutter is open (motion blur), made by [`crate::motion::combine`];
    /// `None` for a scene at one instant.
    pub motion: Option<Arc<crate::motion::SceneMotion>>,
    /// The acceleration structure, if built (see [`Scene::build_accel`]).
    accel: AccelCache,
}

/// The BVH of a scene, shared between clones. It is a cache of `objects`, so it takes no
/// part in equality, and prints as its statistics.
#[derive(Clone, Default)]
struct AccelCache(Option<Arc<SceneBvh>>);

impl PartialEq for AccelCache {
    fn eq(&self, _: &AccelCache) -> bool {
        true
    }
}

impl std::fmt::Debug for AccelCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            None => f.write_str("None"),
            Some(a) => write!(f, "Bvh({:?})", a.stats),
        }
    }
}

/// Four spheres of one leaf, tested at once, with their object ids (16 + 4 bytes a sphere,
/// so that a leaf's spheres share cache lines: in a scene of a million spheres the object
/// list is a cache miss per access).
#[derive(Clone, Copy)]
struct SphereBlock {
    spheres: Sphere4,
    ids: [ObjectId; 4],
}

/// A leaf of the scene's tree: its spheres, in 4-wide blocks, and its other objects.
#[derive(Clone, Copy)]
struct SceneLeaf {
    first_block: u32,
    blocks: u32,
    first_other: u32,
    others: u32,
}

/// A [`Bvh`] over the bounded objects, its leaves pointing at their spheres' blocks and
/// other objects.
struct SceneBvh {
    bvh: Bvh,
    leaves: Vec<SceneLeaf>,
    blocks: Vec<SphereBlock>,
    /// Objects other than spheres, leaf by leaf.
    others: Vec<ObjectId>,
    /// Beside `others` when some object moves fast (motion blur): the time window in which
    /// each entry holds its object (a fast mover has an entry per time segment, each with
    /// the box of its motion in that segment); a ray tests the entries of its time only.
    /// Empty for a scene without such objects.
    windows: Vec<[f32; 2]>,
    /// Objects without (finite) bounds, planes: tested for every ray.
    unbounded: Vec<ObjectId>,
    /// `objects.len()` when built: a tree for fewer objects is never used.
    object_count: usize,
    /// The scene's one object when it has only one and that is not a sphere (a mesh, as in
    /// the ray-casting benchmarks): rays go straight to its shape, which tests its own
    /// bounds, instead of first testing the one-leaf tree's box around it.
    only: Option<ObjectId>,
    stats: BvhStats,
}

/// Relative padding of the primitive boxes in the tree: the shapes' own intersection
/// routines may accept, by rounding, points a few ulps outside their exact bounds.
const BOUNDS_PADDING: f32 = 1e-6;

impl SceneBvh {
    fn build(objects: &[Object]) -> SceneBvh {
        let mut boxes = Vec::with_capacity(objects.len());
        let mut ids = Vec::with_capacity(objects.len());
        let mut entry_windows: Vec<Option<[f32; 2]>> = Vec::with_capacity(objects.len());
        let mut unbounded = Vec::new();
        for (i, o) in objects.iter().enumerate() {
            let pad = |(lo, hi): (Vec3, Vec3)| {
                let scale = lo.abs().max(hi.abs()).max_element() + (hi - lo).max_element();
                let pad = Vec3::splat(scale * BOUNDS_PADDING);
                (lo - pad, hi + pad)
            };
            let ok = |(lo, hi): (Vec3, Vec3)| lo.is_finite() && hi.is_finite() && lo.cmple(hi).all();
            let entries = match &o.shape {
                Shape::Moving(m) => time_split(m),
                shape => shape.bounds().map(|b| vec![(None, b)]),
            };
            match entries.map(|e| e.into_iter().map(|(w, b)| (w, pad(b))).collect::<Vec<_>>()) {
                Some(e) if !e.is_empty() && e.iter().all(|(_, b)| ok(*b)) => {
                    for (w, b) in e {
                        boxes.push(b);
                        ids.push(i as ObjectId);
                        entry_windows.push(w);
                    }
                }
                // Unbounded, or bounds that overflow or are NaN: always tested.
                _ => unbounded.push(i as ObjectId),
            }
        }
        let timed = entry_windows.iter().any(Option::is_some);
        let mut windows = Vec::new();
        // Spheres are tested four at once, so nodes of up to 4 become leaves (one block), and
        // a large tree costs its leaves in blocks (`accel::leaf_block_for`).
        // Any other object (a mesh, an instance, a quad) costs a call and often a tree of its
        // own: each gets a leaf of its own.
        let alone: Vec<bool> = ids
            .iter()
            .map(|&i| !matches!(objects[i as usize].shape, Shape::Sphere(_)))
            .collect();
        let mut bvh = Bvh::build_blocks(
            &boxes,
            crate::accel::PARALLEL_THRESHOLD,
            crate::accel::MIN_SPLIT_PRIMS,
            crate::accel::leaf_block_for(boxes.len()),
            &alone,
        );
        bvh.drop_binary_nodes();
        let order = bvh.take_indices();
        let (mut leaves, mut blocks, mut others) = (Vec::new(), Vec::new(), Vec::new());
        // Each leaf becomes (its index in `leaves`, its primitive count).
        bvh.wide_mut().remap_leaves(|first, count| {
            let mut leaf = SceneLeaf {
                first_block: blocks.len() as u32,
                blocks: 0,
                first_other: others.len() as u32,
                others: 0,
            };
            let mut block = SphereBlock {
                spheres: Sphere4::EMPTY,
                ids: [ObjectId::MAX; 4],
            };
            let mut lane = 0;
            for pos in first..first + count {
                let entry = order[pos as usize] as usize;
                let id = ids[entry];
                match objects[id as usize].shape {
                    Shape::Sphere(s) => {
                        block.spheres.set(lane, s);
                        block.ids[lane] = id;
                        lane += 1;
                        if lane == 4 {
                            blocks.push(block);
                            block.spheres = Sphere4::EMPTY;
                            block.ids = [ObjectId::MAX; 4];
                            lane = 0;
                        }
                    }
                    _ => {
                        others.push(id);
                        if timed {
                            windows.push(entry_windows[entry].unwrap_or([f32::NEG_INFINITY, f32::INFINITY]));
                        }
                    }
                }
            }
            if lane > 0 {
                blocks.push(block);
            }
            leaf.blocks = blocks.len() as u32 - leaf.first_block;
            leaf.others = others.len() as u32 - leaf.first_other;
            leaves.push(leaf);
            (leaves.len() as u32 - 1, count)
        });
        let stats = BvhStats {
            unbounded: unbounded.len(),
            ..bvh.stats()
        };
        let only =
            (unbounded.is_empty() && blocks.is_empty() && windows.is_empty() && others.len() == 1).then(|| others[0]);
        SceneBvh {
            bvh,
            leaves,
            blocks,
            others,
            windows,
            unbounded,
            object_count: objects.len(),
            only,
            stats,
        }
    }

    fn bytes(&self) -> usize {
        self.bvh.bytes()
            + self.leaves.capacity() * std::mem::size_of::<SceneLeaf>()
            + self.blocks.capacity() * std::mem::size_of::<SphereBlock>()
            + (self.others.capacity() + self.unbounded.capacity()) * 4
            + self.windows.capacity() * 8
    }

    /// The leaf's blocks of spheres, its other objects and their time windows (empty when
    /// nothing in the scene is split in time).
    #[inline(always)]
    fn leaf(&self, leaf: u32) -> (&[SphereBlock], &[ObjectId], &[[f32; 2]]) {
        let l = self.leaves[leaf as usize];
        let blocks = &self.blocks[l.first_block as usize..(l.first_block + l.blocks) as usize];
        let range = l.first_other as usize..(l.first_other + l.others) as usize;
        let windows = if self.windows.is_empty() {
            &[][..]
        } else {
            &self.windows[range.clone()]
        };
        (blocks, &self.others[range], windows)
    }
}

/// Whether entry `k` of a leaf's others holds its object at `time` (see `SceneBvh::windows`).
#[inline(always)]
fn in_window(windows: &[[f32; 2]], k: usize, time: f32) -> bool {
    windows.get(k).is_none_or(|w| time >= w[0] && time <= w[1])
}

/// A box in the scene tree, with the time window it holds its object in (`None`: always).
type TreeEntry = (Option<[f32; 2]>, (Vec3, Vec3));

/// The tree entries of a moving object: one box over its whole motion, or, where that box
/// is much larger than its segments' (a fast mover: twice their mean area), one per time
/// segment, each for its window of time. `None` when it is unbounded.
fn time_split(m: &crate::geometry::shape::Moving) -> Option<Vec<TreeEntry>> {
    let whole = m.bounds()?;
    let area = |(lo, hi): (Vec3, Vec3)| {
        let d = (hi - lo).max(Vec3::ZERO);
        d.x * d.y + d.y * d.z + d.z * d.x
    };
    let segments = m.segment_bounds()?;
    let mean = segments.iter().map(|s| area(s.2)).sum::<f32>() / segments.len().max(1) as f32;
    if segments.len() < 2 || area(whole) <= 2.0 * mean {
        return Some(vec![(None, whole)]);
    }
    Some(segments.into_iter().map(|(t0, t1, b)| (Some([t0, t1]), b)).collect())
}

/// Whether a hit at `t` on `object`, found with t_max = the best t so far, replaces `best`:
/// nearer, or as near and a higher id (what the naive loop does, testing in id order with
/// an inclusive t_max).
#[inline(always)]
fn replaces(t: f32, object: ObjectId, best: &Option<(ObjectId, PrimHit, Winner)>) -> bool {
    match best {
        None => true,
        Some((id, h, _)) => t < h.t || object > *id,
    }
}

/// Where the surface of the nearest hit is computed from: the tree's own copy of a sphere
/// (already in cache; in a scene of a million spheres the object list is not), or the
/// object's shape.
#[derive(Clone, Copy)]
enum Winner<'a> {
    Sphere(Sphere),
    Shape(&'a Shape),
}

/// The closest-hit search of [`Scene::nearest`] at a leaf of the scene's tree: its sphere
/// blocks four at a time, then its other objects (a struct rather than a closure so that
/// it is inlined into the AVX2 traversal: see [`LeafVisitor`]).
struct NearestInLeaf<'a, 'b> {
    scene: &'a Scene,
    accel: &'a SceneBvh,
    ray: &'b Ray,
    t_min: f32,
    best: &'b mut Option<(ObjectId, PrimHit, Winner<'a>)>,
}

impl<C: TraversalCounter> LeafVisitor<C> for NearestInLeaf<'_, '_> {
    #[inline(always)]
    fn visit(&mut self, leaf: u32, _: u32, t_best: &mut f32, counter: &mut C) -> bool {
        let (ray, t_min) = (self.ray, self.t_min);
        let best = &mut *self.best;
        let (blocks, others, windows) = self.accel.leaf(leaf);
        for b in blocks {
            let (mut mask, t) = b.spheres.intersect_t(ray, t_min, *t_best);
            for &id in &b.ids {
                if id != ObjectId::MAX {
                    counter.prim();
                }
            }
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                // Tested lane by lane against the closest hit so far, as one sphere at a
                // time would be.
                if t[lane] <= *t_best && replaces(t[lane], b.ids[lane], best) {
                    *t_best = t[lane];
                    let sphere = b.spheres.sphere(lane);
                    *best = Some((b.ids[lane], PrimHit::at(t[lane]), Winner::Sphere(sphere)));
                }
            }
        }
        for (k, &object) in others.iter().enumerate() {
            if !in_window(windows, k, ray.time) {
                continue;
            }
            counter.prim();
            let shape = &self.scene.objects[object as usize].shape;
            if let Some(h) = shape.intersect_t(ray, t_min, *t_best) {
                if replaces(h.t, object, best) {
                    *t_best = h.t;
                    *best = Some((object, h, Winner::Shape(shape)));
                }
            }
        }
        false
    }
}

/// What [`Scene::memory`] counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct SceneMemory {
    /// The object list (with names and instance transforms).
    pub objects: usize,
    /// Triangle meshes with their own (bottom-level) BVHs, each shared mesh once.
    pub meshes: usize,
    /// The top-level BVH over objects.
    pub accel: usize,
    /// Triangles stored (a mesh placed many times counts once).
    pub unique_triangles: usize,
}

impl SceneMemory {
    pub fn total(&self) -> usize {
        self.objects + self.meshes + self.accel
    }
}

impl Scene {
    pub fn new() -> Scene {
        Scene::default()
    }

    pub fn add_material(&mut self, name: impl Into<String>, material: Material) -> MaterialId {
        self.materials.push(material);
        self.material_names.push(name.into());
        (self.materials.len() - 1) as MaterialId
    }

    pub fn material_id(&self, name: &str) -> Option<MaterialId> {
        self.material_names
            .iter()
            .position(|n| n == name)
            .map(|i| i as MaterialId)
    }

    /// Adds an object; drops a built acceleration structure (call [`Scene::build_accel`]
    /// again when the scene is complete).
    pub fn add_object(&mut self, name: impl Into<String>, shape: Shape, material: MaterialId) -> ObjectId {
        self.accel = AccelCache::default();
        self.objects.push(Object {
            name: name.into(),
            shape,
            material,
            light: None,
            two_sided: true,
        });
        (self.objects.len() - 1) as ObjectId
    }

    /// Adds a light. Area lights (sphere, quad) also get an emissive object so that the
    /// camera, mirrors and glass see them. Drops a built acceleration structure.
    pub fn add_light(&mut self, name: impl Into<String>, light: Light) -> LightId {
        self.accel = AccelCache::default();
        let name = name.into();
        let id = self.lights.len() as LightId;
        let object = match light {
            Light::Sphere { sphere, radiance } => Some((Shape::Sphere(sphere), radiance)),
            Light::Quad { quad, radiance } => Some((Shape::Quad(quad), radiance)),
            // A mesh light is made visible by the object it came from: see `add_emitter`.
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } | Light::Mesh(_) => None,
        }
        .map(|(shape, radiance)| {
            let m = self.add_material(format!("{name} (emitter)"), Material::Emissive { radiance });
            let o = self.add_object(name.clone(), shape, m);
            self.objects[o as usize].light = Some(id);
            o
        });
        self.lights.push(NamedLight { name, light, object });
        id
    }

    /// Makes an existing object an area light that emits `radiance` (from its front, or both
    /// sides when `two_sided`), keeping its material (a lamp's surface may also reflect).
    /// Spheres (also uniformly scaled instances of spheres) are sampled by solid angle, any
    /// other shape by area. `None` when the shape has no area to emit from (a plane, or a
    /// degenerate mesh) or is a non-uniformly scaled sphere.
    pub fn add_emitter(&mut self, object: ObjectId, radiance: Vec3, two_sided: bool) -> Option<LightId> {
        self.add_emitter_with(object, radiance, None, two_sided)
    }

    /// [`Scene::add_emitter`] with radiance `radiance` x `image` at the surface's uv (the
    /// uvs its hits report, as textures see them). Any shape but a sphere is sampled by area
    /// with the radiance at the sampled point; a sphere emits `radiance` x the image's mean.
    pub fn add_textured_emitter(
        &mut self,
        object: ObjectId,
        radiance: Vec3,
        image: Arc<crate::image_texture::ImageTexture>,
        two_sided: bool,
    ) -> Option<LightId> {
        self.add_emitter_with(object, radiance, Some(image), two_sided)
    }

    fn add_emitter_with(
        &mut self,
        object: ObjectId,
        radiance: Vec3,
        image: Option<Arc<crate::image_texture::ImageTexture>>,
        two_sided: bool,
    ) -> Option<LightId> {
        let o = self.objects.get(object as usize)?;
        let sphere_like = matches!(o.shape, Shape::Sphere(_))
            || matches!(&o.shape, Shape::Instance(inst) if matches!(inst.shape, Shape::Sphere(_)));
        let (radiance, image) = match image {
            Some(img) if sphere_like => (radiance * img.mean().truncate(), None),
            other => (radiance, other),
        };
        if let Some(image) = image {
            let light = Light::Mesh(Arc::new(crate::light::MeshEmitter::from_shape_textured(
                &o.shape,
                glam::Affine3A::IDENTITY,
                radiance,
                image,
                two_sided,
            )?));
            return Some(self.push_emitter(object, light));
        }
        let light = match &o.shape {
            Shape::Sphere(sphere) => Light::Sphere {
                sphere: *sphere,
                radiance,
            },
            Shape::Quad(quad) if !two_sided => Light::Quad { quad: *quad, radiance },
            Shape::Instance(inst) if matches!(inst.shape, Shape::Sphere(_)) => {
                let Shape::Sphere(sp) = inst.shape else { unreachable!() };
                let m = inst.world_from_local();
                let (sx, sy, sz) = (
                    m.matrix3.x_axis.length(),
                    m.matrix3.y_axis.length(),
                    m.matrix3.z_axis.length(),
                );
                let uniform = (sx - sy).abs() <= 1e-4 * sx && (sx - sz).abs() <= 1e-4 * sx;
                if !uniform {
                    return None;
                }
                Light::Sphere {
                    sphere: Sphere::new(m.transform_point3(sp.center), sp.radius * sx),
                    radiance,
                }
            }
            shape => Light::Mesh(Arc::new(crate::light::MeshEmitter::from_shape(
                shape,
                glam::Affine3A::IDENTITY,
                radiance,
                two_sided,
            )?)),
        };
        Some(self.push_emitter(object, light))
    }

    /// Adds `light` as the emitter of (existing) `object`.
    fn push_emitter(&mut self, object: ObjectId, light: Light) -> LightId {
        let id = self.lights.len() as LightId;
        let name = self.objects[object as usize].name.clone();
        self.lights.push(NamedLight {
            name,
            light,
            object: Some(object),
        });
        self.objects[object as usize].light = Some(id);
        self.accel = AccelCache::default();
        id
    }

    /// Drops the acceleration structure after objects were changed in place.
    pub(crate) fn invalidate_accel(&mut self) {
        self.accel = AccelCache::default();
    }

    /// Light `id` as it is at `time`: itself unless it moves under motion blur.
    #[inline]
    pub fn light_at(&self, id: LightId, time: f32) -> crate::motion::LightAt<'_> {
        let light = &self.lights[id as usize].light;
        match &self.motion {
            None => crate::motion::LightAt::Still(light),
            Some(m) => m.light_at(id, light, time),
        }
    }

    /// Convenience for code and tests: a sphere with a material.
    pub fn add_sphere(&mut self, name: impl Into<String>, center: Vec3, radius: f32, material: MaterialId) -> ObjectId {
        self.add_object(name, Shape::Sphere(Sphere::new(center, radius)), material)
    }

    /// Builds the acceleration structure that [`Scene::intersect`] and [`Scene::occluded`]
    /// use from now on (`Accel::None` drops it: the naive loop). Call it after the last
    /// object is added; adding objects or lights drops it again. The objects must not be
    /// changed in place while it is built: it holds copies of their spheres.
    pub fn build_accel(&mut self, accel: Accel) {
        self.accel = match accel {
            Accel::None => AccelCache::default(),
            Accel::Bvh => AccelCache(Some(Arc::new(SceneBvh::build(&self.objects)))),
        };
    }

    /// The acceleration structure the ray queries use now.
    pub fn accel(&self) -> Accel {
        match self.bvh() {
            Some(_) => Accel::Bvh,
            None => Accel::None,
        }
    }

    /// Statistics of the BVH, `None` when the queries use the naive loop.
    pub fn accel_stats(&self) -> Option<BvhStats> {
        self.bvh().map(|a| a.stats)
    }

    /// The scene's meshes, placed directly or by instances, each shared mesh once.
    pub fn unique_meshes(&self) -> Vec<&Arc<crate::geometry::mesh::Mesh>> {
        let mut unique: Vec<&Arc<crate::geometry::mesh::Mesh>> = Vec::new();
        for o in &self.objects {
            let mesh = match &o.shape {
                Shape::Mesh(m) => Some(m),
                Shape::Instance(i) => match &i.shape {
                    Shape::Mesh(m) => Some(m),
                    _ => None,
                },
                _ => None,
            };
            if let Some(m) = mesh {
                if !unique.iter().any(|u| Arc::ptr_eq(u, m)) {
                    unique.push(m);
                }
            }
        }
        unique
    }

    /// Memory the scene holds, in bytes, counting each shared mesh once.
    pub fn memory(&self) -> SceneMemory {
        let unique = self.unique_meshes();
        let meshes = unique.iter().map(|m| m.bytes()).sum();
        let triangles = unique.iter().map(|m| m.triangle_count()).sum();
        let instances = self
            .objects
            .iter()
            .map(|o| match &o.shape {
                Shape::Instance(_) => std::mem::size_of::<crate::geometry::shape::Instance>(),
                _ => 0,
            })
            .sum::<usize>();
        let objects = self.objects.capacity() * std::mem::size_of::<Object>()
            + self.objects.iter().map(|o| o.name.capacity()).sum::<usize>()
            + instances;
        let accel = self.bvh().map_or(0, SceneBvh::bytes);
        SceneMemory {
            objects,
            meshes,
            accel,
            unique_triangles: triangles,
        }
    }

    /// The built BVH, unless objects were pushed since (through the public field).
    #[inline(always)]
    fn bvh(&self) -> Option<&SceneBvh> {
        self.accel.0.as_deref().filter(|a| a.object_count == self.objects.len())
    }

    /// The nearest hit with t in [t_min, t_max] over all objects.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        self.intersect_with::<_, true>(ray, t_min, t_max, &mut NoCount)
    }

    /// [`Scene::intersect`] for shading: the same hit, but the surface coordinates (uv) are
    /// computed only where the object's material or emitter reads them, and are zero
    /// elsewhere. The integrators use it; a sphere's uv costs an atan2 and an acos.
    #[inline]
    pub fn intersect_shading(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        self.intersect_with::<_, false>(ray, t_min, t_max, &mut NoCount)
    }

    /// Whether shading object `id` reads its surface coordinates.
    #[inline]
    fn reads_uv(&self, id: ObjectId) -> bool {
        let o = &self.objects[id as usize];
        self.materials.get(o.material as usize).is_none_or(Material::reads_uv)
            || o.light
                .is_some_and(|l| self.lights.get(l as usize).is_none_or(|nl| nl.light.reads_uv()))
    }

    /// [`Scene::intersect`], counting the work into `stats`.
    pub fn intersect_counted(&self, ray: &Ray, t_min: f32, t_max: f32, stats: &mut TraversalStats) -> Option<Hit> {
        stats.rays += 1;
        self.intersect_with::<_, true>(ray, t_min, t_max, stats)
    }

    /// The nearest hit without its surface (object, primitive, distance): the ray cast of
    /// benchmarks and of callers that need no normals or uv, as Embree's `rtcIntersect1`.
    #[inline]
    pub fn cast(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<CastHit> {
        self.nearest(ray, t_min, t_max, &mut NoCount)
            .map(|(object, h, winner)| CastHit {
                object,
                prim: match winner {
                    Winner::Sphere(_) => 0,
                    Winner::Shape(shape) => shape.prim_index(&h),
                },
                t: h.t,
            })
    }

    /// The nearest hit; `ALL_UV` false skips the uv of spheres whose shading does not read it.
    #[inline]
    fn intersect_with<C: TraversalCounter, const ALL_UV: bool>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> Option<Hit> {
        self.intersect_params_with::<C, ALL_UV>(ray, t_min, t_max, counter)
            .map(|(hit, _)| hit)
    }

    /// [`Scene::intersect`] with the winning primitive's two surface parameters as the
    /// search found them: barycentrics (b1, b2) of the triangle hit, the edge coordinates of
    /// a quad, zeros for spheres and planes (Python's `Hits.bary`). They belong to the very
    /// primitive the hit reports, and cost no second search.
    #[inline]
    pub fn intersect_params(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(Hit, [f32; 2])> {
        self.intersect_params_with::<_, true>(ray, t_min, t_max, &mut NoCount)
    }

    #[inline]
    fn intersect_params_with<C: TraversalCounter, const ALL_UV: bool>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> Option<(Hit, [f32; 2])> {
        self.nearest(ray, t_min, t_max, counter).map(|(object, h, winner)| {
            let surface = match winner {
                Winner::Sphere(s) if ALL_UV || self.reads_uv(object) => s.intersect_surface(ray, h.t),
                Winner::Sphere(s) => s.intersect_surface_without_uv(ray, h.t),
                Winner::Shape(shape) => shape.surface(ray, &h),
            };
            (Hit { object, surface }, [h.b1, h.b2])
        })
    }

    /// The search of the nearest hit: its object, the shape's cheap hit record and where
    /// its surface is computed from.
    #[inline]
    fn nearest<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> Option<(ObjectId, PrimHit, Winner<'_>)> {
        let Some(accel) = self.bvh() else {
            return self.nearest_naive(ray, t_min, t_max, counter);
        };
        if let Some(id) = accel.only {
            counter.prim();
            let shape = &self.objects[id as usize].shape;
            return shape
                .intersect_t(ray, t_min, t_max)
                .map(|h| (id, h, Winner::Shape(shape)));
        }
        // Only distances are computed during the search; the surface of the winner once.
        let mut best: Option<(ObjectId, PrimHit, Winner)> = None;
        let mut t_best = t_max;
        for &id in &accel.unbounded {
            counter.prim();
            let shape = &self.objects[id as usize].shape;
            if let Some(h) = shape.intersect_t(ray, t_min, t_best) {
                if replaces(h.t, id, &best) {
                    t_best = h.t;
                    best = Some((id, h, Winner::Shape(shape)));
                }
            }
        }
        accel.bvh.traverse_leaves(
            ray,
            t_min,
            t_best,
            counter,
            NearestInLeaf {
                scene: self,
                accel,
                ray,
                t_min,
                best: &mut best,
            },
        );
        best
    }

    /// [`Scene::nearest`] by the naive loop over every object (`--accel none`).
    #[inline]
    fn nearest_naive<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> Option<(ObjectId, PrimHit, Winner<'_>)> {
        let mut best: Option<(usize, PrimHit)> = None;
        let mut t_best = t_max;
        for (i, obj) in self.objects.iter().enumerate() {
            counter.prim();
            if let Some(h) = obj.shape.intersect_t(ray, t_min, t_best) {
                t_best = h.t;
                best = Some((i, h));
            }
        }
        best.map(|(i, h)| (i as ObjectId, h, Winner::Shape(&self.objects[i].shape)))
    }

    /// Any hit with t in [t_min, t_max], skipping object `ignore` (the light being sampled):
    /// returns the first blocker found, so shadow rays stop early. Which blocker that is
    /// depends on the search order (object order, or the tree's front-to-back order).
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32, ignore: Option<ObjectId>) -> Option<ObjectId> {
        self.occluded_with::<_, true>(ray, t_min, t_max, ignore, &mut NoCount)
    }

    /// Whether anything but `ignore` is hit with t in [t_min, t_max]: [`Scene::occluded`]
    /// for callers that need only the answer (shadow rays of the path tracer, `glint bench
    /// rays`, Python's `occluded`). The tree is searched in its own order, not front to
    /// back, which skips sorting each node's children; the answer is the same either way,
    /// only which blocker is found first differs.
    #[inline]
    pub fn is_occluded(&self, ray: &Ray, t_min: f32, t_max: f32, ignore: Option<ObjectId>) -> bool {
        self.occluded_with::<_, false>(ray, t_min, t_max, ignore, &mut NoCount)
            .is_some()
    }

    /// [`Scene::occluded`], counting the work into `stats`.
    pub fn occluded_counted(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        ignore: Option<ObjectId>,
        stats: &mut TraversalStats,
    ) -> Option<ObjectId> {
        stats.rays += 1;
        self.occluded_with::<_, true>(ray, t_min, t_max, ignore, stats)
    }

    #[inline]
    fn occluded_with<C: TraversalCounter, const ORDERED: bool>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        ignore: Option<ObjectId>,
        counter: &mut C,
    ) -> Option<ObjectId> {
        let blocks = |id: ObjectId, shape: &Shape, counter: &mut C| {
            counter.prim();
            Some(id) != ignore && shape.occluded(ray, t_min, t_max)
        };
        let Some(accel) = self.bvh() else {
            return self
                .objects
                .iter()
                .enumerate()
                .find(|(i, obj)| blocks(*i as ObjectId, &obj.shape, counter))
                .map(|(i, _)| i as ObjectId);
        };
        if let Some(id) = accel.only {
            return blocks(id, &self.objects[id as usize].shape, counter).then_some(id);
        }
        if let Some(&id) = accel
            .unbounded
            .iter()
            .find(|&&id| blocks(id, &self.objects[id as usize].shape, counter))
        {
            return Some(id);
        }
        let mut blocker = None;
        let mut visit = |leaf: u32, _: u32, _: &mut f32, counter: &mut C| {
            let (blocks, others, windows) = accel.leaf(leaf);
            for b in blocks {
                for &id in &b.ids {
                    if id != ObjectId::MAX {
                        counter.prim();
                    }
                }
                let (mut mask, _) = b.spheres.intersect_t(ray, t_min, t_max);
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if Some(b.ids[lane]) != ignore {
                        blocker = Some(b.ids[lane]);
                        return true;
                    }
                }
            }
            for (k, &id) in others.iter().enumerate() {
                if !in_window(windows, k, ray.time) {
                    continue;
                }
                counter.prim();
                if Some(id) != ignore && self.objects[id as usize].shape.occluded(ray, t_min, t_max) {
                    blocker = Some(id);
                    return true;
                }
            }
            false
        };
        if ORDERED {
            accel.bvh.traverse_leaves(ray, t_min, t_max, counter, &mut visit);
        } else {
            accel.bvh.traverse_leaves_any(ray, t_min, t_max, counter, &mut visit);
        }
        blocker
    }

    /// Bounds of all bounded objects, `None` when there are none.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.objects
            .iter()
            .filter_map(|o| o.shape.bounds())
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::hit::SurfaceHit;
    use crate::texture::Texture;
    use glam::Vec2;

    fn two_spheres() -> Scene {
        let mut s = Scene::new();
        let m = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        s.add_sphere("far", Vec3::new(10.0, 0.0, 0.0), 1.0, m);
        s.add_sphere("near", Vec3::new(3.0, 0.0, 0.0), 1.0, m);
        s
    }

    /// The shading query finds the same hit as `intersect`, leaving out uv only where no
    /// texture reads it: a checkered sphere keeps its uv, a plain one gets zero.
    #[test]
    fn shading_hits_skip_only_unread_uvs() {
        let mut s = two_spheres();
        let checker = s.add_material(
            "checker",
            Material::Diffuse {
                albedo: Texture::Checker {
                    a: Vec3::ONE,
                    b: Vec3::ZERO,
                    scale: 0.5,
                },
            },
        );
        s.add_sphere("textured", Vec3::new(0.0, 4.0, 0.0), 1.0, checker);
        s.build_accel(Accel::Bvh);
        for (dir, textured) in [(Vec3::new(1.0, 0.1, 0.05), false), (Vec3::new(0.05, 1.0, 0.1), true)] {
            let ray = Ray::new(Vec3::ZERO, dir.normalize());
            let full = s.intersect(&ray, 0.0, f32::INFINITY).unwrap();
            let lean = s.intersect_shading(&ray, 0.0, f32::INFINITY).unwrap();
            assert_eq!(lean.object, full.object);
            assert_ne!(full.surface.uv, Vec2::ZERO);
            let expected_uv = if textured { full.surface.uv } else { Vec2::ZERO };
            assert_eq!(lean.surface.uv, expected_uv);
            // The uv gradient (normal maps' frame) comes with the uv.
            assert_eq!(lean.surface.dpdu == Vec3::ZERO, !textured);
            assert_eq!(
                SurfaceHit {
                    uv: full.surface.uv,
                    dpdu: full.surface.dpdu,
                    dpdv: full.surface.dpdv,
                    ..lean.surface
                },
                full.surface
            );
        }
    }

    /// The parameters `intersect_params` reports are those of the primitive it reports: on a
    /// mesh the barycentrics rebuild the hit point from that triangle's corners, on a quad the
    /// edge coordinates rebuild it from the corner and edges; the hit itself is `intersect`'s.
    #[test]
    fn intersect_params_belong_to_the_reported_primitive() {
        let mut s = Scene::new();
        let m = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        // A bumpy 20 x 20 grid of triangles in z = 0..1, and a quad beside it.
        let n = 20u32;
        let mut r = crate::sampling::Rng::new(5, 2);
        let positions: Vec<Vec3> = (0..(n + 1) * (n + 1))
            .map(|i| Vec3::new((i % (n + 1)) as f32, (i / (n + 1)) as f32, r.next_f32()))
            .collect();
        let mut tris = Vec::new();
        for y in 0..n {
            for x in 0..n {
                let a = y * (n + 1) + x;
                tris.push([a, a + 1, a + n + 2]);
                tris.push([a, a + n + 2, a + n + 1]);
            }
        }
        let (mesh, _) = crate::geometry::mesh::Mesh::new(positions.clone(), tris.clone(), None, None).unwrap();
        s.add_object("grid", Shape::Mesh(Arc::new(mesh)), m);
        let (corner, u, v) = (
            Vec3::new(25.0, 0.0, 0.0),
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(0.0, 20.0, 0.0),
        );
        s.add_object(
            "quad",
            Shape::Quad(crate::geometry::shape::Quad::new(corner, u, v).unwrap()),
            m,
        );
        s.build_accel(Accel::Bvh);
        let (mut on_mesh, mut on_quad) = (0, 0);
        for _ in 0..2000 {
            let o = Vec3::new(r.next_f32() * 30.0, r.next_f32() * 20.0, 5.0);
            let target = Vec3::new(r.next_f32() * 30.0, r.next_f32() * 20.0, 0.0);
            let ray = Ray::new(o, (target - o).normalize());
            let plain = s.intersect(&ray, 0.0, f32::INFINITY);
            let with = s.intersect_params(&ray, 0.0, f32::INFINITY);
            assert_eq!(plain, with.map(|(h, _)| h));
            let Some((h, [b1, b2])) = with else { continue };
            let p = h.surface.point;
            if h.object == 0 {
                let [a, b, c] = tris[h.surface.prim as usize].map(|i| positions[i as usize]);
                let rebuilt = (1.0 - b1 - b2) * a + b1 * b + b2 * c;
                assert!((rebuilt - p).length() < 1e-4, "{rebuilt} vs {p}");
                on_mesh += 1;
            } else {
                assert!((corner + b1 * u + b2 * v - p).length() < 1e-4);
                on_quad += 1;
            }
        }
        assert!(on_mesh > 500 && on_quad > 100, "{on_mesh} {on_quad}");
    }

    #[test]
    fn nearest_hit_over_objects() {
        let s = two_spheres();
        let hit = s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.object, 1);
        assert_eq!(hit.surface.t, 2.0);
        // Limited t_max: nothing.
        assert!(s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 0.0, 1.5).is_none());
        // t_min past the near sphere: the far one.
        let far = s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 5.0, f32::INFINITY).unwrap();
        assert_eq!(far.object, 0);
    }

    #[test]
    fn occlusion_skips_ignored_object() {
        let s = two_spheres();
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert!(s.occluded(&ray, 0.0, 20.0, None).is_some());
        assert_eq!(s.occluded(&ray, 0.0, 20.0, Some(1)), Some(0));
        assert_eq!(s.occluded(&ray, 0.0, 1.0, None), None);
    }

    /// The any-order search answers as the front-to-back one and the naive loop do, for
    /// random rays, intervals and ignored objects in a scene of many spheres.
    #[test]
    fn unordered_occlusion_gives_the_same_answer() {
        let mut s = Scene::new();
        let m = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        let mut r = crate::sampling::Rng::new(3, 1);
        for i in 0..400 {
            let c = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) * 20.0;
            s.add_sphere(format!("s{i}"), c, 0.2 + r.next_f32() * 0.6, m);
        }
        let mut naive = s.clone();
        naive.build_accel(Accel::None);
        s.build_accel(Accel::Bvh);
        let mut blocked = 0;
        for k in 0..3000 {
            let o = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) * 20.0;
            let ray = Ray::new(o, crate::sampling::sample_sphere(r.next_2d()));
            let t_max = [f32::INFINITY, 5.0, 1.0][k % 3];
            let ignore = (k % 4 == 0).then_some((k % 400) as ObjectId);
            let any = s.is_occluded(&ray, 1e-3, t_max, ignore);
            assert_eq!(any, s.occluded(&ray, 1e-3, t_max, ignore).is_some(), "ray {k}");
            assert_eq!(any, naive.occluded(&ray, 1e-3, t_max, ignore).is_some(), "ray {k}");
            blocked += usize::from(any);
        }
        assert!(
            blocked > 300 && blocked < 2700,
            "a mix of blocked and free rays: {blocked}"
        );
    }

    #[test]
    fn area_light_gets_an_emissive_object() {
        let mut s = Scene::new();
        let id = s.add_light(
            "bulb",
            Light::Sphere {
                sphere: Sphere::new(Vec3::Y * 5.0, 0.5),
                radiance: Vec3::splat(3.0),
            },
        );
        let obj = s.lights[id as usize].object.unwrap();
        assert_eq!(s.objects[obj as usize].light, Some(id));
        assert!(matches!(
            s.materials[s.objects[obj as usize].material as usize],
            Material::Emissive { .. }
        ));
        let p = s.add_light(
            "sun",
            Light::Directional {
                direction: -Vec3::Y,
                irradiance: Vec3::ONE,
            },
        );
        assert_eq!(s.lights[p as usize].object, None);
        assert_eq!(s.objects.len(), 1);
    }
}
