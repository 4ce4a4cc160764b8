//! A bounding volume hierarchy (BVH) over axis-aligned boxes: what makes the cost of a ray
//! grow roughly with the logarithm of the object count instead of linearly.
//!
//! **Layout.** Nodes are flattened into one `Vec<BvhNode>`, 32 bytes each (half a cache
//! line, and aligned to it): the box as `min`/`max`, then `left_first` and `count`. A leaf
//! has `count > 0` primitives, at positions `left_first .. left_first + count` of the
//! reordered primitive array ([`Bvh::indices`] maps those positions back to the caller's
//! box indices). An interior node has `count == 0` and its two children are adjacent, at
//! `left_first` and `left_first + 1`. The root is node 0; nodes are in depth-first order
//! (a pair of siblings, then the left sibling's subtree, then the right one's).
//!
//! **Builder.** Top-down binned SAH (Wald 2007): the centroids of a node's primitives are
//! binned into [`BINS`] equal bins along the longest axis of their bounds, and the split
//! between two bins with the lowest surface area heuristic cost is taken when it is cheaper
//! than a leaf, with the costs [`COST_TRAVERSAL`] and [`COST_INTERSECT`]; where the
//! traversal tests primitives in blocks (a mesh's triangles and the scene's spheres, four at
//! once: [`LEAF_BLOCK`]), a tree of more than [`BLOCK_COST_PRIMS`] of them costs a leaf by
//! its tests, one per block (Embree's builders do the same), which makes leaves that fill
//! their blocks and a smaller tree. A node becomes a
//! leaf when it has at most `min_split` primitives ([`MIN_SPLIT_PRIMS`] by default), when
//! the SAH says splitting does not pay, when all its centroids coincide (nothing to bin),
//! or at depth [`MAX_DEPTH`] (which bounds the traversal stack); a mesh of at most
//! [`SMALL_TREE_PRIMS`] triangles is a single leaf; primitives the caller
//! marks `alone` (the scene's meshes, quads and instances) are split off into leaves of
//! their own regardless. The SAH sweep works in f32 on areas relative to the node's own
//! size (at most 3), so boxes of 1e30 and more neither overflow into infinite or NaN costs
//! nor lose the comparison. Build primitives are 32 bytes (the caller's index rides in a
//! spare SIMD lane). One pass over a node's primitives partitions them and bins each
//! child's share for the child's own split (large nodes into two interleaved sets of bins,
//! which breaks the dependency between consecutive updates of one bin), and the sweep visits
//! only occupied bins. The large arrays of a build ask for transparent huge pages on Linux
//! ([`huge`]). Above [`PARALLEL_THRESHOLD`] primitives the two halves are built in
//! parallel (`rayon::join`), the right one into a node vector of its own appended in order,
//! so the tree does not depend on the number of threads.
//!
//! **Traversal.** Rays traverse the tree collapsed to 8-wide nodes ([`crate::bvh8`]):
//! iterative, with a fixed-size stack of (node, entry distance) on the program stack, no
//! allocation per ray, nearest child first; a pushed child is skipped when popped if it now
//! starts beyond the closest hit. [`Bvh::any`] stops at the first primitive the caller
//! accepts (shadow rays). Only a tree that is a single leaf tests its root box on its own.
//!
//! **The slab test** (the root box here; [`crate::bvh8`] does the same per lane) uses the inverse direction precomputed per ray. For each axis it takes
//! the near and far slab planes by the sign bit of the direction (so -0.0 counts as
//! negative, consistent with 1/-0 = -inf) and combines them with `f32::max`/`f32::min`,
//! which ignore a NaN operand. A zero direction component gives an infinite inverse; then
//! (plane - origin) * inf is +-inf (the ray is inside or outside that slab for every t),
//! or NaN when the origin lies exactly on the plane, which is ignored: the ray runs along
//! the face, which counts as inside. So axis-parallel rays get exact answers, with neither
//! false hits nor false misses. The interval is widened by 2 gamma(3) relative (pbrt's
//! robust bounds test), so rounding in the test never culls a box the ray touches.

pub(crate) mod build;
pub mod bvh8;
pub(crate) mod huge;
mod stats;

use stats::compute_stats;
pub use stats::{BvhStats, NoCount, TraversalCounter, TraversalStats};

use crate::geometry::ray::Ray;
use glam::Vec3;

/// Number of centroid bins per split.
pub const BINS: usize = 16;
/// Nodes with at most this many primitives are always leaves.
pub const MAX_LEAF_PRIMS: usize = 4;
/// By default, nodes with at most this many primitives are never split (right for
/// triangles, tested four at once); [`Bvh::build_with`] lets expensive, one-at-a-time
/// primitives (spheres) split further when the SAH says it pays.
pub const MIN_SPLIT_PRIMS: usize = 4;
/// A mesh of at most this many triangles is one leaf (at most four blocks of four, tested
/// one after the other), not a tree: its 8-wide root node and the ray set-up for it cost more
/// than the blocks it would skip. The scene's tree has tested the mesh's box already, and
/// many scenes are built of such meshes (the boxes of a Cornell box, a glTF file's parts).
pub const SMALL_TREE_PRIMS: usize = 16;
/// Triangles (a mesh's `Tri4`) and spheres (the scene's `Sphere4`) are tested in blocks of
/// this many, one SIMD lane each. In a large tree the SAH counts a leaf's cost in blocks
/// ([`Bvh::build_blocks`], see [`leaf_block_for`]), as Embree's builders do, so that a leaf
/// of 5 costs what two full blocks cost and a leaf of 4 what one does.
pub const LEAF_BLOCK: usize = 4;
/// Trees over more primitives than this cost their leaves in blocks of [`LEAF_BLOCK`];
/// smaller ones per primitive. Measured (docs/perf.md, session 9): block costs make fewer,
/// fuller leaves and a tree about 30 % smaller, which pays where the tree does not fit the
/// caches (a million triangles or spheres: 3-11 % faster rays, 1.15x faster builds) and costs
/// where it does (the bunny's 69,451 triangles: 3 % slower; 1,000 and 10,000 spheres: 5-16 %),
/// with no difference at 100,000 spheres. 2^18 primitives is about 16 MB of tree.
pub const BLOCK_COST_PRIMS: usize = 1 << 18;

/// The block size a tree over `primitives` primitives tested [`LEAF_BLOCK`] at a time is
/// built with: [`LEAF_BLOCK`] above [`BLOCK_COST_PRIMS`], else 1 (per-primitive costs).
pub fn leaf_block_for(primitives: usize) -> usize {
    if primitives > BLOCK_COST_PRIMS {
        LEAF_BLOCK
    } else {
        1
    }
}
/// Maximum depth of a leaf (the root has depth 0); also the traversal stack size.
pub const MAX_DEPTH: usize = 64;
/// SAH cost of visiting an interior node (two box tests), relative to [`COST_INTERSECT`].
pub const COST_TRAVERSAL: f64 = 1.0;
/// SAH cost of one primitive intersection test.
pub const COST_INTERSECT: f64 = 1.0;
/// Subtrees with at least this many primitives build their two halves in parallel.
pub const PARALLEL_THRESHOLD: usize = 16 * 1024;

/// 2 gamma(3) with gamma(n) = n u / (1 - n u), u = 2^-24: the relative slack of the
/// robust slab test (pbrt-v3, section 3.9.2).
const SLAB_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Which acceleration structure [`crate::scene::Scene`] uses for its ray queries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Accel {
    /// Test every object (O(objects) per ray); for comparisons and tiny scenes.
    None,
    /// A bounding volume hierarchy over the bounded objects; planes are tested separately.
    #[default]
    Bvh,
}

impl Accel {
    pub const NAMES: [&'static str; 2] = ["none", "bvh"];

    pub fn name(&self) -> &'static str {
        match self {
            Accel::None => "none",
            Accel::Bvh => "bvh",
        }
    }

    pub fn from_name(name: &str) -> Option<Accel> {
        match name.to_ascii_lowercase().as_str() {
            "none" => Some(Accel::None),
            "bvh" => Some(Accel::Bvh),
            _ => None,
        }
    }
}

/// One node of the flattened tree (see the module documentation).
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhNode {
    pub min: [f32; 3],
    /// Interior: index of the left child (the right one follows it). Leaf: first position
    /// in the reordered primitive array.
    pub left_first: u32,
    pub max: [f32; 3],
    /// Number of primitives of a leaf; 0 for an interior node.
    pub count: u32,
}

const _: () = assert!(std::mem::size_of::<BvhNode>() == 32);
const _: () = assert!(std::mem::align_of::<BvhNode>() == 32);

impl BvhNode {
    const ZERO: BvhNode = BvhNode {
        min: [0.0; 3],
        left_first: 0,
        max: [0.0; 3],
        count: 0,
    };

    #[inline]
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    pub fn bounds(&self) -> (Vec3, Vec3) {
        (Vec3::from(self.min), Vec3::from(self.max))
    }
}

/// A bounding volume hierarchy over boxes given by the caller (see the module docs).
#[derive(Clone, Default, PartialEq)]
pub struct Bvh {
    nodes: Vec<BvhNode>,
    /// The same tree collapsed to 8-wide nodes: what rays traverse.
    wide: crate::accel::bvh8::Bvh8,
    /// The root node (its box), kept when the binary nodes are dropped.
    root: Option<BvhNode>,
    /// Reordered primitive positions -> the caller's box index.
    indices: Vec<u32>,
    stats: BvhStats,
}

impl std::fmt::Debug for Bvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bvh")
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Per-ray data of the slab test.
struct RayBox {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    negative: [bool; 3],
}

impl RayBox {
    #[inline]
    fn new(ray: &Ray) -> RayBox {
        let d = ray.dir;
        RayBox {
            origin: ray.origin.to_array(),
            inv_dir: crate::geometry::ray::inverse_dir(d),
            negative: [d.x.is_sign_negative(), d.y.is_sign_negative(), d.z.is_sign_negative()],
        }
    }

    /// Where the ray enters the node's box within [t_lo, t_hi], or `None` if it misses.
    #[inline(always)]
    fn hit(&self, n: &BvhNode, t_lo: f32, t_hi: f32) -> Option<f32> {
        let mut t_near = f32::NEG_INFINITY;
        let mut t_far = f32::INFINITY;
        for a in 0..3 {
            let (near, far) = if self.negative[a] {
                (n.max[a], n.min[a])
            } else {
                (n.min[a], n.max[a])
            };
            // A NaN (0 * inf) fails the comparison and is ignored; written this way each
            // line is one maxss / minss.
            let t0 = (near - self.origin[a]) * self.inv_dir[a];
            let t1 = (far - self.origin[a]) * self.inv_dir[a];
            t_near = if t0 > t_near { t0 } else { t_near };
            t_far = if t1 < t_far { t1 } else { t_far };
        }
        // Widen for rounding. An infinite t_near (or -infinite t_far), a miss, becomes NaN
        // here, and then every comparison below fails: still a miss.
        let t_near = t_near - t_near.abs() * SLAB_SLACK;
        let t_far = t_far + t_far.abs() * SLAB_SLACK;
        if t_near <= t_far && t_near <= t_hi && t_far >= t_lo {
            Some(t_near.max(t_lo))
        } else {
            None
        }
    }
}

/// The bound used to cull boxes against the closest hit so far, widened like the boxes.
#[inline(always)]
fn widen(t: f32) -> f32 {
    t + t.abs() * SLAB_SLACK
}

impl Bvh {
    /// Builds a tree over `boxes` (min, max), which must be finite with min <= max.
    pub fn build(boxes: &[(Vec3, Vec3)]) -> Bvh {
        Bvh::build_with_threshold(boxes, PARALLEL_THRESHOLD)
    }

    /// [`Bvh::build`] with the subtree size above which halves are built in parallel
    /// (`usize::MAX`: never). The tree is the same whatever the threshold.
    pub fn build_with_threshold(boxes: &[(Vec3, Vec3)], parallel_threshold: usize) -> Bvh {
        Bvh::build_with(boxes, parallel_threshold, MIN_SPLIT_PRIMS, &[])
    }

    /// Builds with explicit parameters: subtrees of `parallel_threshold` or more primitives
    /// build their halves in parallel; nodes of at most `min_split` primitives become
    /// leaves without asking the SAH (at least 1); primitives `i` with `alone[i]` (an empty
    /// slice: none) are split off into leaves of their own wherever their centroids differ
    /// from their neighbours'.
    /// The SAH costs a leaf by its primitive count (one test each); for primitives tested
    /// in blocks, see [`Bvh::build_blocks`].
    pub fn build_with(boxes: &[(Vec3, Vec3)], parallel_threshold: usize, min_split: usize, alone: &[bool]) -> Bvh {
        Bvh::build_blocks(boxes, parallel_threshold, min_split, 1, alone)
    }

    /// [`Bvh::build_with`] for primitives tested `block` at a time (the traversal's blocks
    /// of [`LEAF_BLOCK`] spheres or triangles): the SAH costs a leaf of n primitives
    /// ceil(n / block) tests, so it prefers leaves that fill their blocks.
    pub fn build_blocks(
        boxes: &[(Vec3, Vec3)],
        parallel_threshold: usize,
        min_split: usize,
        block: usize,
        alone: &[bool],
    ) -> Bvh {
        let block = block.clamp(1, 64);
        Bvh::from_parts(
            build::build_boxes(boxes, parallel_threshold, min_split, block, alone),
            block,
        )
    }

    /// [`Bvh::build`] over boxes collected in a [`build::BuildInput`].
    pub(crate) fn build_input(input: build::BuildInput) -> Bvh {
        let min_split = if input.len() <= SMALL_TREE_PRIMS {
            input.len()
        } else {
            MIN_SPLIT_PRIMS
        };
        let block = leaf_block_for(input.len());
        Bvh::from_parts(build::build(input, PARALLEL_THRESHOLD, min_split, block), block)
    }

    /// The tree around a built binary tree: statistics and the 8-wide collapse.
    fn from_parts((nodes, indices): (Vec<BvhNode>, Vec<u32>), block: usize) -> Bvh {
        if nodes.is_empty() {
            return Bvh::default();
        }
        let stats = compute_stats(&nodes, indices.len(), block);
        let wide = crate::accel::bvh8::Bvh8::from_binary(&nodes);
        let root = nodes.first().copied();
        Bvh {
            nodes,
            wide,
            root,
            indices,
            stats,
        }
    }

    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// For each position of the reordered primitive array, the index of its box in the
    /// slice given to [`Bvh::build`].
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Moves the position -> box index map out, for callers that reorder their primitives
    /// into tree order and keep their own ids (it is then empty here).
    pub fn take_indices(&mut self) -> Vec<u32> {
        std::mem::take(&mut self.indices)
    }

    /// Heap memory of the tree: binary and 8-wide nodes and the index map.
    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<BvhNode>() + self.wide.bytes() + self.indices.capacity() * 4
    }

    /// Drops the binary nodes, which only tests and statistics look at (computed already):
    /// rays traverse the 8-wide tree. Saves 32 bytes per binary node.
    pub fn drop_binary_nodes(&mut self) {
        self.nodes = Vec::new();
    }

    /// The 8-wide tree that rays traverse.
    pub fn wide(&self) -> &crate::accel::bvh8::Bvh8 {
        &self.wide
    }

    /// The 8-wide tree, to remap its leaves ([`crate::accel::bvh8::Bvh8::remap_leaves`]).
    pub fn wide_mut(&mut self) -> &mut crate::accel::bvh8::Bvh8 {
        &mut self.wide
    }

    /// Ordered traversal leaf by leaf (see [`crate::accel::bvh8::Bvh8::traverse_leaves`]); the root
    /// box is tested first only when the whole tree is one leaf.
    #[inline]
    pub fn traverse_leaves<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl crate::accel::bvh8::LeafVisitor<C>,
    ) -> bool {
        self.may_hit(ray, t_min, t_max, counter) && self.wide.traverse_leaves(ray, t_min, t_max, counter, leaf)
    }

    /// [`Bvh::traverse_leaves`] in the tree's order, for any-hit queries (see
    /// [`crate::accel::bvh8::Bvh8::traverse_leaves_any`]).
    #[inline]
    pub fn traverse_leaves_any<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl crate::accel::bvh8::LeafVisitor<C>,
    ) -> bool {
        self.may_hit(ray, t_min, t_max, counter) && self.wide.traverse_leaves_any(ray, t_min, t_max, counter, leaf)
    }

    /// Whether a ray with this interval can hit anything: not when the tree is empty or the
    /// interval is (NaN or reversed). The root box is tested only when the whole tree is one
    /// leaf: otherwise the 8-wide root node tests its children's boxes at once, and a ray that
    /// misses them all costs one node test, about what the scalar root test would.
    #[inline]
    fn may_hit<C: TraversalCounter>(&self, ray: &Ray, t_min: f32, t_max: f32, counter: &mut C) -> bool {
        let Some(root) = &self.root else {
            return false;
        };
        if t_min.is_nan() || t_max.is_nan() || t_min > t_max {
            return false;
        }
        if self.wide.nodes().is_empty() {
            counter.box_test();
            if RayBox::new(ray).hit(root, t_min, widen(t_max)).is_none() {
                return false;
            }
        }
        true
    }

    pub fn stats(&self) -> BvhStats {
        self.stats
    }

    /// The ray's closest-hit traversal. `hit(position, t_max)` tests the primitive at
    /// `position` of the reordered array for a hit in [t_min, t_max] and returns the hit's
    /// t if it accepts it as the new closest (then boxes beyond it are culled).
    #[inline]
    pub fn closest<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        mut hit: impl FnMut(usize, f32) -> Option<f32>,
    ) {
        self.traverse(ray, t_min, t_max, counter, |i, t| {
            if let Some(new_t) = hit(i, *t) {
                *t = new_t;
            }
            false
        });
    }

    /// The ray's any-hit traversal: returns true as soon as `hit(position)` does.
    #[inline]
    pub fn any<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        mut hit: impl FnMut(usize) -> bool,
    ) -> bool {
        self.traverse(ray, t_min, t_max, counter, |i, _| hit(i))
    }

    /// Ordered traversal; `leaf(position, &mut t_best)` may lower t_best and returns true
    /// to stop. Returns whether it was stopped.
    #[inline]
    fn traverse<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl FnMut(usize, &mut f32) -> bool,
    ) -> bool {
        self.may_hit(ray, t_min, t_max, counter) && self.wide.traverse(ray, t_min, t_max, counter, leaf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    fn node(min: [f32; 3], max: [f32; 3]) -> BvhNode {
        BvhNode {
            min,
            left_first: 0,
            max,
            count: 1,
        }
    }

    fn hits(o: Vec3, d: Vec3, n: &BvhNode) -> Option<f32> {
        RayBox::new(&Ray::new(o, d)).hit(n, 0.0, f32::INFINITY)
    }

    #[test]
    fn node_is_32_bytes() {
        assert_eq!(std::mem::size_of::<BvhNode>(), 32);
        assert_eq!(std::mem::align_of::<BvhNode>(), 32);
    }

    #[test]
    fn slab_test_basic() {
        let b = node([1.0, -1.0, -1.0], [3.0, 1.0, 1.0]);
        let t = hits(Vec3::ZERO, Vec3::X, &b).unwrap();
        assert!((t - 1.0).abs() < 1e-6);
        assert!(hits(Vec3::ZERO, -Vec3::X, &b).is_none(), "behind");
        assert!(hits(Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0), &b).is_none());
        // t range.
        let rb = RayBox::new(&Ray::new(Vec3::ZERO, Vec3::X));
        assert!(rb.hit(&b, 0.0, 0.5).is_none());
        assert!(rb.hit(&b, 3.5, 10.0).is_none());
        assert_eq!(rb.hit(&b, 2.0, 10.0), Some(2.0), "inside: entry is t_min");
    }

    #[test]
    fn slab_test_axis_parallel_rays_are_exact() {
        let b = node([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]);
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let mut d = [0.0f32; 3];
                d[axis] = sign;
                let d = Vec3::from(d);
                for zero_sign in [1.0f32, -1.0] {
                    // The zero components carry both signs of zero.
                    let d = Vec3::select(d.cmpeq(Vec3::ZERO), Vec3::splat(0.0 * zero_sign), d);
                    for (off, expect) in [
                        (0.0, true),
                        (0.5, true),
                        (1.0, true),
                        (-1.0, true),
                        (1.0001, false),
                        (-1.5, false),
                    ] {
                        for other in 0..3 {
                            if other == axis {
                                continue;
                            }
                            let mut o = [0.0f32; 3];
                            o[axis] = -5.0 * sign;
                            o[other] = off;
                            let got = hits(Vec3::from(o), d, &b);
                            assert_eq!(
                                got.is_some(),
                                expect,
                                "axis {axis} sign {sign} other {other} off {off} d {d}"
                            );
                            if let Some(t) = got {
                                assert!((t - 4.0).abs() < 1e-5, "{t}");
                            }
                        }
                    }
                    // Along an edge (two coordinates on faces) and along a face.
                    let mut o = [1.0f32; 3];
                    o[axis] = -5.0 * sign;
                    assert!(hits(Vec3::from(o), d, &b).is_some(), "edge");
                    o = [-1.0f32; 3];
                    o[axis] = -5.0 * sign;
                    assert!(hits(Vec3::from(o), d, &b).is_some(), "edge");
                }
            }
        }
        // A flat box (zero thickness) hit by a ray in its plane and across it.
        let flat = node([-1.0, 0.0, -1.0], [1.0, 0.0, 1.0]);
        assert!(hits(Vec3::new(-5.0, 0.0, 0.0), Vec3::X, &flat).is_some());
        assert!(hits(Vec3::new(-5.0, 0.0, 0.0), -Vec3::X, &flat).is_none());
        assert!(hits(Vec3::new(0.0, 3.0, 0.0), -Vec3::Y, &flat).is_some());
        assert!(hits(Vec3::new(0.0, 3.0, 0.0), Vec3::Y, &flat).is_none());
        assert!(hits(Vec3::new(-5.0, 1e-3, 0.0), Vec3::X, &flat).is_none());
        // The origin on a face with the ray running along it, and an origin inside.
        assert!(hits(Vec3::new(-1.0, 0.0, 0.0), Vec3::Y, &b).is_some());
        assert!(hits(Vec3::new(0.2, 0.3, 0.4), Vec3::Z, &b).is_some());
    }

    #[test]
    fn slab_test_huge_boxes() {
        let b = node([-1e30, -1e30, -1e30], [1e30, 1e30, 1e30]);
        assert!(hits(Vec3::ZERO, Vec3::X, &b).is_some());
        assert!(hits(Vec3::splat(-3e30), Vec3::ONE, &b).is_some());
        assert!(hits(Vec3::new(-3e30, 2e30, 0.0), Vec3::X, &b).is_none());
        let far = node([1e30, -1.0, -1.0], [1.1e30, 1.0, 1.0]);
        let t = hits(Vec3::ZERO, Vec3::X, &far).unwrap();
        assert!((t / 1e30 - 1.0).abs() < 1e-5);
        let max = node([-f32::MAX, -f32::MAX, -f32::MAX], [f32::MAX, f32::MAX, f32::MAX]);
        assert!(hits(Vec3::ZERO, Vec3::new(0.0, -1.0, 0.0), &max).is_some());
    }

    fn random_boxes(n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
        let mut rng = Rng::new(seed, 1);
        (0..n)
            .map(|_| {
                let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 100.0 - 50.0;
                let h = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 2.0;
                (c - h, c + h)
            })
            .collect()
    }

    /// Checks the tree's invariants; returns the maximum leaf depth.
    fn check_structure(bvh: &Bvh, boxes: &[(Vec3, Vec3)]) {
        let nodes = bvh.nodes();
        assert_eq!(bvh.indices().len(), boxes.len());
        if boxes.is_empty() {
            assert!(nodes.is_empty());
            return;
        }
        let contains = |outer: &BvhNode, lo: Vec3, hi: Vec3| {
            Vec3::from(outer.min).cmple(lo).all() && Vec3::from(outer.max).cmpge(hi).all()
        };
        let mut seen = vec![0u32; boxes.len()];
        let mut reached = vec![false; nodes.len()];
        let mut stack = vec![(0usize, 0usize)];
        let mut max_depth = 0;
        while let Some((i, depth)) = stack.pop() {
            assert!(!reached[i], "node {i} reached twice");
            reached[i] = true;
            let n = &nodes[i];
            assert!(Vec3::from(n.min).cmple(Vec3::from(n.max)).all());
            if n.is_leaf() {
                max_depth = max_depth.max(depth);
                for pos in n.left_first..n.left_first + n.count {
                    let prim = bvh.indices()[pos as usize] as usize;
                    seen[prim] += 1;
                    let (lo, hi) = boxes[prim];
                    assert!(contains(n, lo, hi), "leaf {i} does not contain primitive {prim}");
                }
            } else {
                let l = n.left_first as usize;
                assert!(l > i && l + 1 < nodes.len(), "children after parent");
                for c in [l, l + 1] {
                    let (lo, hi) = nodes[c].bounds();
                    assert!(contains(n, lo, hi), "node {i} does not contain child {c}");
                    stack.push((c, depth + 1));
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "every primitive exactly once");
        assert!(reached.iter().all(|&r| r), "no unreachable nodes");
        assert!(max_depth <= MAX_DEPTH);
        let s = bvh.stats();
        assert_eq!(
            compute_stats(nodes, boxes.len(), s.leaf_block),
            s,
            "the statistics of the same nodes"
        );
        assert_eq!(
            BvhStats::of_nodes(nodes, boxes.len()).sah_cost,
            s.sah_cost,
            "the public statistics of the same nodes"
        );
        assert_eq!(s.nodes, nodes.len());
        assert_eq!(s.leaves, nodes.len().div_ceil(2), "binary tree: leaves = interior + 1");
        assert_eq!(s.max_depth, max_depth);
        assert_eq!(s.primitives, boxes.len());
        assert!(s.sah_cost.is_finite() && s.sah_cost > 0.0);
    }

    /// The boxes of the triangles of a wavy grid of `n` x `n` quads (a displaced-mesh-like
    /// surface: coherent, like the meshes the block cost is for).
    fn wavy_grid_boxes(n: usize) -> Vec<(Vec3, Vec3)> {
        let p = |i: usize, j: usize| {
            let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
            Vec3::new(x, 0.1 * (9.0 * x).sin() * (7.0 * z).cos(), z)
        };
        let mut boxes = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for t in [
                    [p(i, j), p(i + 1, j), p(i, j + 1)],
                    [p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)],
                ] {
                    boxes.push((t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])));
                }
            }
        }
        boxes
    }

    #[test]
    fn block_costs_make_fuller_leaves_and_a_cheaper_tree_by_blocks() {
        let boxes = wavy_grid_boxes(60);
        let per_prim = Bvh::build_blocks(&boxes, usize::MAX, MIN_SPLIT_PRIMS, 1, &[]);
        let blocks = Bvh::build_blocks(&boxes, usize::MAX, MIN_SPLIT_PRIMS, LEAF_BLOCK, &[]);
        check_structure(&blocks, &boxes);
        let (a, b) = (per_prim.stats(), blocks.stats());
        assert_eq!((a.leaf_block, b.leaf_block), (1, LEAF_BLOCK));
        assert_eq!(a.sah_cost, a.block_sah_cost, "one at a time: both costs agree");
        // The per-primitive tree costed the way the traversal runs it (blocks of four).
        let a_in_blocks = compute_stats(per_prim.nodes(), boxes.len(), LEAF_BLOCK).block_sah_cost;
        assert!(
            b.block_sah_cost < a_in_blocks,
            "block SAH {} against the per-primitive tree's {a_in_blocks}",
            b.block_sah_cost
        );
        // Fewer, fuller leaves.
        assert!(b.leaves * 4 < a.leaves * 3, "{} leaves against {}", b.leaves, a.leaves);
        let lanes_used = |bvh: &Bvh| {
            let (mut used, mut lanes) = (0, 0);
            bvh.wide().for_each_leaf(|_, count| {
                used += count as usize;
                lanes += (count as usize).div_ceil(LEAF_BLOCK) * LEAF_BLOCK;
            });
            used as f64 / lanes as f64
        };
        let (ua, ub) = (lanes_used(&per_prim), lanes_used(&blocks));
        assert!(ub > ua, "lanes used {ub} against {ua}");
        // Block size 1 is the per-primitive builder, node for node.
        assert!(Bvh::build_with(&boxes, usize::MAX, MIN_SPLIT_PRIMS, &[]).nodes() == per_prim.nodes());
    }

    #[test]
    fn only_trees_beyond_the_caches_cost_leaves_in_blocks() {
        assert_eq!(leaf_block_for(0), 1);
        assert_eq!(leaf_block_for(BLOCK_COST_PRIMS), 1);
        assert_eq!(leaf_block_for(BLOCK_COST_PRIMS + 1), LEAF_BLOCK);
    }

    #[test]
    fn structure_of_random_trees() {
        for (n, seed) in [(1, 1), (2, 2), (5, 3), (17, 4), (100, 5), (3000, 6)] {
            let boxes = random_boxes(n, seed);
            let bvh = Bvh::build(&boxes);
            check_structure(&bvh, &boxes);
            if n > 100 {
                assert!(bvh.stats().leaves > n / (2 * MAX_LEAF_PRIMS), "{:?}", bvh.stats());
                assert!(bvh.stats().max_depth < 40, "{:?}", bvh.stats());
            }
        }
    }

    #[test]
    fn empty_and_identical_and_huge() {
        let empty = Bvh::build(&[]);
        check_structure(&empty, &[]);
        let mut c = NoCount;
        assert!(!empty.any(&Ray::new(Vec3::ZERO, Vec3::X), 0.0, f32::INFINITY, &mut c, |_| true));

        // Identical centroids, different sizes: a valid tree (one leaf).
        let same: Vec<_> = (0..1000)
            .map(|i| (Vec3::splat(-1.0 - i as f32), Vec3::splat(1.0 + i as f32)))
            .collect();
        let bvh = Bvh::build(&same);
        check_structure(&bvh, &same);
        assert_eq!(bvh.stats().leaves, 1);

        // Huge coordinates: finite SAH costs, a real tree, no NaN boxes.
        let huge: Vec<_> = random_boxes(500, 9)
            .into_iter()
            .map(|(lo, hi)| (lo * 1e30, hi * 1e30))
            .collect();
        let bvh = Bvh::build(&huge);
        check_structure(&bvh, &huge);
        assert!(bvh.stats().leaves > 50, "{:?}", bvh.stats());
        assert!(bvh
            .nodes()
            .iter()
            .all(|n| n.bounds().0.is_finite() && n.bounds().1.is_finite()));
        let extreme = [
            (Vec3::splat(-f32::MAX), Vec3::splat(f32::MAX)),
            (Vec3::splat(f32::MAX * 0.5), Vec3::splat(f32::MAX)),
            (Vec3::splat(-f32::MAX), Vec3::splat(-f32::MAX * 0.5)),
            (Vec3::ZERO, Vec3::ONE),
            (Vec3::ONE, Vec3::splat(2.0)),
            (Vec3::splat(3.0), Vec3::splat(4.0)),
        ];
        check_structure(&Bvh::build(&extreme), &extreme);
    }

    #[test]
    fn parallel_build_equals_sequential() {
        let boxes = random_boxes(20_000, 11);
        let seq = Bvh::build_with_threshold(&boxes, usize::MAX);
        let par = Bvh::build_with_threshold(&boxes, 64);
        check_structure(&par, &boxes);
        assert!(seq == par, "the tree must not depend on the threading");
    }

    #[test]
    fn any_and_closest_visit_the_right_primitives() {
        // Boxes on the x axis; a ray along it meets them in order.
        let boxes: Vec<_> = (0..64)
            .map(|i| {
                (
                    Vec3::new(i as f32 * 2.0, -0.5, -0.5),
                    Vec3::new(i as f32 * 2.0 + 1.0, 0.5, 0.5),
                )
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        let ray = Ray::new(Vec3::new(-1.0, 0.0, 0.0), Vec3::X);
        let mut stats = TraversalStats::default();
        let mut best = None;
        bvh.closest(&ray, 0.0, f32::INFINITY, &mut stats, |pos, t_max| {
            let i = bvh.indices()[pos] as usize;
            let t = boxes[i].0.x + 1.0;
            if t <= t_max {
                best = Some(i);
                Some(t)
            } else {
                None
            }
        });
        assert_eq!(best, Some(0));
        assert!(
            stats.prims <= 2 * MAX_LEAF_PRIMS as u64,
            "front to back culls the rest: {stats:?}"
        );
        let mut tested = Vec::new();
        let found = bvh.any(&ray, 0.0, f32::INFINITY, &mut NoCount, |pos| {
            tested.push(pos);
            bvh.indices()[pos] == 40
        });
        assert!(found);
        assert!(tested.len() < 64);
        // t_max before every box: nothing is tested.
        let mut stats = TraversalStats::default();
        assert!(!bvh.any(&ray, 0.0, 0.5, &mut stats, |_| true));
        assert_eq!(stats.prims, 0);
    }
}
