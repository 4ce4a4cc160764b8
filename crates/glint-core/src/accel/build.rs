//! The SAH builder of the binary tree: binned surface area heuristic (16 bins per axis,
//! Wald 2007), top-down. One pass over a node's primitives both partitions them and bins
//! each child's share for the child's own split (the child's binning axis and range follow
//! from its centroid bounds, known from the parent's bins before the partition), so a
//! level of the tree costs one sweep over the primitives, not two; the SAH sweep visits
//! only occupied bins. Nodes are appended in depth-first order (no slot array to compact);
//! large subtrees build their right halves in parallel into vectors of their own, appended
//! in order afterwards, so the tree is the same whatever the thread count.

use super::{BvhNode, BINS, COST_INTERSECT, COST_TRAVERSAL, MAX_DEPTH};
use glam::{DVec3, Vec3, Vec3A, Vec4};

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Aabb {
    pub(super) min: Vec3A,
    pub(super) max: Vec3A,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    #[inline]
    fn grow(&mut self, o: &Aabb) {
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }

    #[inline]
    fn grow_point(&mut self, p: Vec3A) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Half the surface area, in f64 (no overflow for any finite f32 box); 0 when empty.
    #[inline]
    pub(super) fn half_area(&self) -> f64 {
        if self.min.x > self.max.x {
            return 0.0;
        }
        let d: DVec3 = self.max.as_dvec3() - self.min.as_dvec3();
        d.x * d.y + d.y * d.z + d.z * d.x
    }
}

/// A primitive's box during the build, 32 bytes: the caller's index rides in the unused
/// fourth lane of `min` as raw bits, with bit 30 set. The lane takes part in no decision,
/// but it goes through the same SIMD arithmetic as the others, and bit 30 makes its
/// exponent non-zero: a small index's bits alone would be a subnormal float, and every
/// operation on a subnormal costs a microcode assist (it made the build 2.5x slower).
#[derive(Clone, Copy)]
#[repr(C)]
struct BuildPrim {
    min: Vec4,
    max: Vec4,
}

/// The bit that keeps [`BuildPrim`]'s index lane a normal float.
pub(super) const INDEX_TAG: u32 = 1 << 30;

impl BuildPrim {
    fn new(min: Vec3, max: Vec3, index: u32, alone: bool) -> BuildPrim {
        debug_assert!(index < INDEX_TAG);
        BuildPrim {
            min: min.extend(f32::from_bits(index | INDEX_TAG)),
            max: max.extend(if alone { 1.0 } else { 0.0 }),
        }
    }

    /// Whether this primitive must be a leaf of its own (the fourth lane of `max`).
    #[inline(always)]
    fn alone(&self) -> bool {
        self.max.w != 0.0
    }

    #[inline(always)]
    fn index(&self) -> u32 {
        self.min.w.to_bits() & !INDEX_TAG
    }

    #[inline(always)]
    fn bounds(&self) -> Aabb {
        Aabb {
            min: Vec3A::from_vec4(self.min),
            max: Vec3A::from_vec4(self.max),
        }
    }

    /// The centroid's coordinate on one axis: the same value as `centroid()[axis]` (the
    /// same two products and sum), read straight from the two boxes' floats.
    #[inline(always)]
    fn centroid_on(&self, axis: usize) -> f32 {
        // SAFETY: BuildPrim is repr(C), two Vec4 of four f32 each, no padding.
        let f = unsafe { &*(self as *const BuildPrim as *const [f32; 8]) };
        f[axis] * 0.5 + f[4 + axis] * 0.5
    }

    /// Computed as min/2 + max/2 so that it cannot overflow.
    #[inline(always)]
    fn centroid(&self) -> Vec3A {
        Vec3A::from_vec4(self.min * 0.5 + self.max * 0.5)
    }
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    centroids: Aabb,
    count: u32,
}

impl Bin {
    const EMPTY: Bin = Bin {
        bounds: Aabb::EMPTY,
        centroids: Aabb::EMPTY,
        count: 0,
    };

    #[inline(always)]
    fn merge(&mut self, o: &Bin) {
        self.bounds.grow(&o.bounds);
        self.centroids.grow(&o.centroids);
        self.count += o.count;
    }

    #[inline(always)]
    fn add(&mut self, p: &BuildPrim, centroid: Vec3A) {
        self.bounds.grow(&p.bounds());
        self.centroids.grow_point(centroid);
        self.count += 1;
    }
}

/// How a node's primitives are binned: along the longest axis of their centroids' bounds,
/// `BINS` equal bins from `lo`. Computed the same way for a node whether its parent bins
/// it (while partitioning) or it bins itself, so that both give the same bins.
#[derive(Clone, Copy)]
struct Plan {
    axis: usize,
    lo: f32,
    scale: f32,
}

impl Plan {
    /// `None` when the centroids coincide on the longest axis (nothing to bin).
    fn of(centroids: &Aabb) -> Option<Plan> {
        let ext = centroids.max - centroids.min;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let lo = centroids.min[axis];
        let extent = centroids.max[axis] as f64 - lo as f64;
        if extent <= 0.0 {
            return None;
        }
        Some(Plan {
            axis,
            lo,
            scale: (BINS as f64 / extent) as f32,
        })
    }

    /// The bin of a primitive: the same expression for binning and for partitioning, so
    /// both agree on every primitive. NaN (0 * inf for a subnormal extent) casts to 0 and
    /// overflow saturates, so every centroid lands in a valid bin.
    #[inline(always)]
    fn bin(&self, p: &BuildPrim) -> usize {
        let x = (p.centroid_on(self.axis) - self.lo) * self.scale;
        // Written so that each line is one maxss / minss: NaN becomes 0, and the result
        // lies in [0, BINS - 1], where truncation is exact.
        let x = if x > 0.0 { x } else { 0.0 };
        let x = if x < (BINS - 1) as f32 { x } else { (BINS - 1) as f32 };
        // SAFETY: x is finite and in [0, BINS - 1].
        unsafe { x.to_int_unchecked::<u32>() as usize }
    }
}

/// A node's primitives binned by its [`Plan`].
type Bins = [Bin; BINS];

/// Bins `prims` by `plan` (a node that its parent did not bin: the root).
fn bin_all(prims: &[BuildPrim], plan: &Plan) -> Bins {
    let mut bins = [Bin::EMPTY; BINS];
    for p in prims {
        bins[plan.bin(p)].add(p, p.centroid());
    }
    bins
}

/// A split of a node's primitives between its plan's bins: bins `..bin` go left.
struct Split {
    plan: Plan,
    bin: usize,
    left: Bin,
    right: Bin,
    /// SAH cost of the split relative to a leaf's (below 1: the split pays).
    relative_cost: f32,
}

/// Half the surface area of `b` after scaling by `s`; 0 when empty. The halves of min and
/// max are subtracted so that no finite box overflows.
#[inline(always)]
fn scaled_half_area(b: &Aabb, s: f32) -> f32 {
    if b.min.x > b.max.x {
        return 0.0;
    }
    let d = (b.max * 0.5 - b.min * 0.5) * (2.0 * s);
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// The SAH's intersection cost of `n` primitives tested `block` at a time, in units of
/// [`COST_INTERSECT`]: one test per block, as the traversal runs them (a leaf of 5
/// triangles costs two 4-wide tests, one of 4 a single test).
#[inline(always)]
pub(super) fn block_tests(n: u32, block: u32) -> f32 {
    n.div_ceil(block) as f32
}

/// Sweeps the bins for the split of least SAH cost; `None` when the primitives occupy a
/// single bin. Only occupied bins are visited: between two of them the cost of every split
/// plane is the same (empty bins change neither side), and the first plane of such a run
/// is the one a sweep over all bins would keep (it keeps a cost only when strictly lower),
/// so the split is the same as a full sweep's, at a fraction of the work for the many small
/// nodes, where most bins are empty.
fn sweep(bins: &Bins, plan: Plan, n: usize, block: u32, bounds: &Aabb) -> Option<Split> {
    let mut occupied = [0u8; BINS];
    let mut m = 0;
    for (i, b) in bins.iter().enumerate() {
        occupied[m] = i as u8;
        m += (b.count > 0) as usize;
    }
    if m < 2 {
        return None;
    }
    let occupied = &occupied[..m];
    // Areas relative to the node's size (at most 3), so that f32 neither overflows nor
    // loses the comparison at any scene scale.
    let size = (bounds.max.as_dvec3() - bounds.min.as_dvec3()).max_element();
    let s = if size > 0.0 { (1.0 / size) as f32 } else { 1.0 };
    // From the right: right_cost[k] is the cost term of occupied bins k.. .
    let mut right_cost = [0.0f32; BINS];
    let mut acc = Bin::EMPTY;
    for k in (1..m).rev() {
        acc.merge(&bins[occupied[k] as usize]);
        right_cost[k] = scaled_half_area(&acc.bounds, s) * block_tests(acc.count, block);
    }
    // From the left; candidate k puts occupied bins ..=k on the left.
    let (mut best_cost, mut best_k) = (f32::INFINITY, usize::MAX);
    let mut acc = Bin::EMPTY;
    let mut left = Bin::EMPTY;
    for k in 0..m - 1 {
        acc.merge(&bins[occupied[k] as usize]);
        let cost = scaled_half_area(&acc.bounds, s) * block_tests(acc.count, block) + right_cost[k + 1];
        if cost < best_cost {
            (best_cost, best_k, left) = (cost, k, acc);
        }
    }
    if best_k == usize::MAX {
        return None;
    }
    let mut right = Bin::EMPTY;
    for &i in &occupied[best_k + 1..] {
        right.merge(&bins[i as usize]);
    }
    let area = scaled_half_area(bounds, s) as f64;
    let leaf_cost = COST_INTERSECT * block_tests(n as u32, block) as f64 * area;
    let split_cost = COST_TRAVERSAL * area + COST_INTERSECT * best_cost as f64;
    Some(Split {
        plan,
        bin: occupied[best_k] as usize + 1,
        left,
        right,
        relative_cost: if leaf_cost > 0.0 {
            (split_cost / leaf_cost) as f32
        } else {
            1.0
        },
    })
}

/// Nodes of at least this many primitives bin each side into two sets of bins, taken in
/// turn: consecutive primitives are often neighbours in space, and with one set each update
/// of a bin would wait for the previous one to the same bin (a store-to-load chain). Small
/// nodes keep one set: clearing and merging a second would cost more than it saves.
const TWO_SETS: usize = 1024;

/// One side of a split, binned for its own split while the parent partitions: `SETS` sets
/// of bins used in turn (0 when neither side is binned: the plain partition).
struct Side<'a, const SETS: usize> {
    plan: Option<Plan>,
    sets: &'a mut [Bins; SETS],
    turn: usize,
}

impl<'a, const SETS: usize> Side<'a, SETS> {
    #[inline(always)]
    fn add(&mut self, p: &BuildPrim) {
        if let Some(plan) = &self.plan {
            // The mask only tells the compiler what `bin` guarantees (no bounds check).
            self.sets[self.turn][plan.bin(p) & (BINS - 1)].add(p, p.centroid());
            if SETS > 1 {
                self.turn ^= 1;
            }
        }
    }

    /// The side's bins (the sets merged into the first), where it has a plan.
    fn finish(self) -> Option<&'a Bins> {
        self.plan?;
        let (first, rest) = self.sets.split_first_mut()?;
        for set in rest {
            for (b, o) in first.iter_mut().zip(set.iter()) {
                b.merge(o);
            }
        }
        Some(first)
    }
}

/// Partitions `v` in place by `split` (its left bins to the front) and bins each primitive
/// for the side it goes to, in the same pass: one sweep over the primitives per level of
/// the tree instead of two. Returns the number of primitives on the left. The order it
/// leaves is the one the classic two-ended partition leaves (each element is looked at
/// once, at the front; one that goes right swaps with the last unexamined one), which
/// fixes the order of the primitives within each leaf.
fn partition_binned<const SETS: usize>(
    v: &mut [BuildPrim],
    split: &Split,
    left: &mut Side<SETS>,
    right: &mut Side<SETS>,
) -> usize {
    let (mut i, mut j) = (0, v.len());
    while i < j {
        let p = &v[i];
        if split.plan.bin(p) < split.bin {
            left.add(p);
            i += 1;
        } else {
            right.add(p);
            j -= 1;
            v.swap(i, j);
        }
    }
    i
}

/// What the builder may do, fixed for one build.
#[derive(Clone, Copy)]
struct Params {
    /// Subtrees of at least this many primitives build their halves in parallel.
    parallel_threshold: usize,
    /// Nodes of at most this many primitives are leaves without asking the SAH.
    min_split: usize,
    /// The SAH costs a leaf by its tests of this many primitives at once (see
    /// [`block_tests`]): 4 for large trees of triangles or spheres
    /// ([`super::leaf_block_for`]), else 1 (per primitive).
    block: u32,
    /// Whether some primitives are marked to be leaves of their own: nodes that hold one
    /// split even where the SAH or `min_split` would make them leaves.
    any_alone: bool,
}

impl Params {
    /// How a child of `n` primitives at `depth` will be binned, if it will be: `None` where
    /// it becomes a leaf whatever its bins say, or its centroids coincide.
    fn plan_for(&self, n: usize, depth: usize, centroids: &Aabb) -> Option<Plan> {
        let may_split = n > 1 && depth < MAX_DEPTH && (n > self.min_split || self.any_alone);
        if may_split {
            Plan::of(centroids)
        } else {
            None
        }
    }
}

/// A node to build: its primitives (at `first` in the global array), bounds, centroid
/// bounds, depth, and its bins where its parent binned it already.
struct Task<'a> {
    prims: &'a mut [BuildPrim],
    first: u32,
    bounds: Aabb,
    centroids: Aabb,
    depth: usize,
    bins: Option<&'a Bins>,
}

/// The split of a node, or `None` when it stays a leaf.
fn choose_split(params: &Params, t: &Task) -> Option<Split> {
    let n = t.prims.len();
    if n == 1 || t.depth >= MAX_DEPTH {
        return None;
    }
    // Greedy top-down SAH cannot see that an 8-wide node tests eight boxes at once: a node of
    // a few large, overlapping objects (the walls of a room) looks cheaper as one leaf, and
    // then every ray tests every object. Objects marked `alone` are split off regardless.
    let must_split = params.any_alone && t.prims.iter().any(BuildPrim::alone);
    if n <= params.min_split && !must_split {
        return None;
    }
    // All centroids coincide: binning cannot separate them, and no split of boxes around
    // one point can shrink them much; a leaf is the safe answer.
    let plan = Plan::of(&t.centroids)?;
    let split = match t.bins {
        Some(bins) => sweep(bins, plan, n, params.block, &t.bounds),
        None => sweep(&bin_all(t.prims, &plan), plan, n, params.block, &t.bounds),
    }?;
    if split.relative_cost >= 1.0 && !must_split {
        return None;
    }
    Some(split)
}

fn leaf(bounds: &Aabb, first: u32, count: usize) -> BvhNode {
    BvhNode {
        min: bounds.min.to_array(),
        left_first: first,
        max: bounds.max.to_array(),
        count: count as u32,
    }
}

/// Builds the subtree of `t` into `out[at]` and, for its descendants, nodes appended to
/// `out`: a split appends the two children, then the left subtree, then the right one,
/// which is depth-first order with siblings adjacent. Interior nodes' `left_first` are
/// indices into `out`. Large subtrees build their right half into a vector of their own,
/// in parallel, appended afterwards: the same nodes in the same order whatever the
/// thread count.
fn build_rec(params: &Params, t: Task, out: &mut Vec<BvhNode>, at: usize) {
    let n = t.prims.len();
    out[at] = leaf(&t.bounds, t.first, n);
    let Some(split) = choose_split(params, &t) else {
        return;
    };
    let child_depth = t.depth + 1;
    let plans = (
        params.plan_for(split.left.count as usize, child_depth, &split.left.centroids),
        params.plan_for(split.right.count as usize, child_depth, &split.right.centroids),
    );
    if plans.0.is_none() && plans.1.is_none() {
        split_node::<0>(params, t, &split, plans, out, at);
    } else if n >= TWO_SETS {
        split_node::<2>(params, t, &split, plans, out, at);
    } else {
        split_node::<1>(params, t, &split, plans, out, at);
    }
}

/// Partitions the node of `t` by `split`, binning the children's shares into `SETS` sets
/// of bins per side (on this frame, so no bins are copied), and builds the children.
fn split_node<const SETS: usize>(
    params: &Params,
    t: Task,
    split: &Split,
    plans: (Option<Plan>, Option<Plan>),
    out: &mut Vec<BvhNode>,
    at: usize,
) {
    let n = t.prims.len();
    let mut left_sets = [[Bin::EMPTY; BINS]; SETS];
    let mut right_sets = [[Bin::EMPTY; BINS]; SETS];
    let mut left = Side {
        plan: plans.0,
        sets: &mut left_sets,
        turn: 0,
    };
    let mut right = Side {
        plan: plans.1,
        sets: &mut right_sets,
        turn: 0,
    };
    let mid = partition_binned(t.prims, split, &mut left, &mut right);
    debug_assert_eq!(mid, split.left.count as usize);
    let (left_bins, right_bins) = (left.finish(), right.finish());

    let children = out.len();
    out[at].left_first = children as u32;
    out[at].count = 0;
    out.push(BvhNode::ZERO);
    out.push(BvhNode::ZERO);
    let child_depth = t.depth + 1;
    let (left_prims, right_prims) = t.prims.split_at_mut(mid);
    let left_task = Task {
        prims: left_prims,
        first: t.first,
        bounds: split.left.bounds,
        centroids: split.left.centroids,
        depth: child_depth,
        bins: left_bins,
    };
    let right_task = Task {
        prims: right_prims,
        first: t.first + mid as u32,
        bounds: split.right.bounds,
        centroids: split.right.centroids,
        depth: child_depth,
        bins: right_bins,
    };
    // One thread gains nothing from the separate vector (it would only copy it).
    if n >= params.parallel_threshold && rayon::current_num_threads() > 1 {
        let mut right_out = Vec::with_capacity(2 * right_task.prims.len() - 1);
        right_out.push(BvhNode::ZERO);
        rayon::join(
            || build_rec(params, left_task, out, children),
            || build_rec(params, right_task, &mut right_out, 0),
        );
        append_subtree(out, children + 1, &right_out);
    } else {
        build_rec(params, left_task, out, children);
        build_rec(params, right_task, out, children + 1);
    }
}

/// Puts a subtree built into a vector of its own (its root at 0, interior nodes' indices
/// local to it) into `out`: the root at `at`, the rest appended.
fn append_subtree(out: &mut Vec<BvhNode>, at: usize, sub: &[BvhNode]) {
    // Local index k >= 1 lands at base + k - 1.
    let base = out.len() as u32;
    let relocate = |mut node: BvhNode| {
        if !node.is_leaf() {
            node.left_first = node.left_first + base - 1;
        }
        node
    };
    out[at] = relocate(sub[0]);
    out.extend(sub[1..].iter().map(|&node| relocate(node)));
}

/// The boxes of a build as the builder keeps them, collected one by one: a caller that
/// makes its boxes in a loop of its own (a mesh validating its triangles) hands them over
/// without an intermediate array. Checks that every box is finite with min <= max.
pub(crate) struct BuildInput {
    prims: Vec<BuildPrim>,
    bounds: Aabb,
    centroids: Aabb,
    /// Every box so far finite with min <= max (checked without a branch per box).
    valid: bool,
    /// Some index given to [`BuildInput::push_indexed`] was 2^30 or more.
    index_overflow: bool,
    any_alone: bool,
}

impl BuildInput {
    pub(crate) fn with_capacity(n: usize) -> BuildInput {
        BuildInput {
            prims: super::huge::vec_with_capacity(n),
            bounds: Aabb::EMPTY,
            centroids: Aabb::EMPTY,
            valid: true,
            index_overflow: false,
            any_alone: false,
        }
    }

    /// Adds the next box, which the tree's indices will call by its position among the
    /// boxes pushed; `alone` asks for a leaf of its own.
    #[inline]
    pub(crate) fn push(&mut self, min: Vec3, max: Vec3, alone: bool) {
        // A position past the limit is caught in `build`, before it could alias another.
        self.push_indexed(min, max, self.prims.len() as u32, alone);
    }

    /// [`BuildInput::push`] with the index that the tree's indices report for this box
    /// chosen by the caller (below 2^30): a mesh gives its input triangle's, so that it
    /// needs no array mapping kept boxes back to triangles.
    #[inline]
    pub(crate) fn push_indexed(&mut self, min: Vec3, max: Vec3, index: u32, alone: bool) {
        self.valid &= min.is_finite() & max.is_finite() & min.cmple(max).all();
        self.index_overflow |= index >= INDEX_TAG;
        self.any_alone |= alone;
        let p = BuildPrim::new(min, max, index & (INDEX_TAG - 1), alone);
        self.bounds.grow(&p.bounds());
        self.centroids.grow_point(p.centroid());
        self.prims.push(p);
    }

    pub(crate) fn len(&self) -> usize {
        self.prims.len()
    }
}

/// Builds the binary tree over `input`'s boxes: its nodes in depth-first order and, for each
/// position of the reordered primitive array, the index of its box. See
/// [`super::Bvh::build_with`] for the parameters. Panics on a box that is not finite with
/// min <= max, or on more than 2^30 boxes.
pub(super) fn build(
    input: BuildInput,
    parallel_threshold: usize,
    min_split: usize,
    block: usize,
) -> (Vec<BvhNode>, Vec<u32>) {
    assert!(input.valid, "Bvh::build needs finite boxes with min <= max");
    assert!(
        input.prims.len() < INDEX_TAG as usize && !input.index_overflow,
        "too many primitives for a Bvh (at most 2^30)"
    );
    let BuildInput {
        mut prims,
        bounds,
        centroids,
        any_alone,
        ..
    } = input;
    if prims.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let params = Params {
        parallel_threshold: parallel_threshold.max(2),
        min_split: min_split.max(1),
        block: block.clamp(1, 64) as u32,
        any_alone,
    };
    // A binary tree over n primitives has at most 2 n - 1 nodes; the capacity is only
    // reserved, so the pages a smaller tree never touches cost nothing.
    let mut nodes = super::huge::vec_with_capacity(2 * prims.len() - 1);
    nodes.push(BvhNode::ZERO);
    let root_bins = params
        .plan_for(prims.len(), 0, &centroids)
        .map(|plan| bin_all(&prims, &plan));
    let root = Task {
        prims: &mut prims,
        first: 0,
        bounds,
        centroids,
        depth: 0,
        bins: root_bins.as_ref(),
    };
    build_rec(&params, root, &mut nodes, 0);
    // Not shrunk to fit: that copies every node into a fresh allocation (the allocator
    // seldom shrinks in place), and glint's own callers drop the binary nodes right after
    // the collapse; the untouched capacity costs address space, not memory.
    let mut indices = super::huge::vec_with_capacity(prims.len());
    indices.extend(prims.iter().map(BuildPrim::index));
    (nodes, indices)
}

/// [`build`] over a slice of boxes; `alone[i]` (missing: false) marks box i.
pub(super) fn build_boxes(
    boxes: &[(Vec3, Vec3)],
    parallel_threshold: usize,
    min_split: usize,
    block: usize,
    alone: &[bool],
) -> (Vec<BvhNode>, Vec<u32>) {
    let mut input = BuildInput::with_capacity(boxes.len());
    for (i, &(min, max)) in boxes.iter().enumerate() {
        input.push(min, max, alone.get(i).copied().unwrap_or(false));
    }
    build(input, parallel_threshold, min_split, block)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::stats::compute_stats;
    use proptest::prelude::*;

    /// The builder as it was before the fused partition (commit 3cbd80c): bins every node in
    /// a pass of its own, sweeps all bins, writes nodes into 2 n - 1 preassigned slots and
    /// compacts them. Kept here as the reference the faster builder must reproduce node for
    /// node: the same tree means the same hits, so the same images.
    mod reference {
        use super::super::*;

        fn find_split(prims: &[BuildPrim], block: u32, bounds: &Aabb, centroids: &Aabb) -> Option<Split> {
            let n = prims.len();
            let plan = Plan::of(centroids)?;
            let bins = bin_all(prims, &plan);
            let size = (bounds.max.as_dvec3() - bounds.min.as_dvec3()).max_element();
            let s = if size > 0.0 { (1.0 / size) as f32 } else { 1.0 };
            let mut right_cost = [0.0f32; BINS];
            let mut acc = Bin::EMPTY;
            for i in (1..BINS).rev() {
                acc.merge(&bins[i]);
                right_cost[i] = scaled_half_area(&acc.bounds, s) * block_tests(acc.count, block);
            }
            let mut best = (f32::INFINITY, 0usize);
            let mut acc = Bin::EMPTY;
            for i in 1..BINS {
                acc.merge(&bins[i - 1]);
                let n_left = acc.count as usize;
                if n_left == 0 || n_left == n {
                    continue;
                }
                let cost = scaled_half_area(&acc.bounds, s) * block_tests(n_left as u32, block) + right_cost[i];
                if cost < best.0 {
                    best = (cost, i);
                }
            }
            let bin = best.1;
            if bin == 0 {
                return None;
            }
            let (mut left, mut right) = (Bin::EMPTY, Bin::EMPTY);
            bins[..bin].iter().for_each(|b| left.merge(b));
            bins[bin..].iter().for_each(|b| right.merge(b));
            let area = scaled_half_area(bounds, s) as f64;
            let leaf_cost = COST_INTERSECT * block_tests(n as u32, block) as f64 * area;
            let split_cost = COST_TRAVERSAL * area + COST_INTERSECT * best.0 as f64;
            Some(Split {
                plan,
                bin,
                left,
                right,
                relative_cost: if leaf_cost > 0.0 {
                    (split_cost / leaf_cost) as f32
                } else {
                    1.0
                },
            })
        }

        fn partition(v: &mut [BuildPrim], left: impl Fn(&BuildPrim) -> bool) -> usize {
            let (mut i, mut j) = (0, v.len());
            while i < j {
                if left(&v[i]) {
                    i += 1;
                } else {
                    j -= 1;
                    v.swap(i, j);
                }
            }
            i
        }

        #[allow(clippy::too_many_arguments)]
        fn build_rec(
            params: &Params,
            prims: &mut [BuildPrim],
            first: u32,
            bounds: Aabb,
            centroids: Aabb,
            slots: &mut [BvhNode],
            at: usize,
            below: usize,
            depth: usize,
        ) {
            let n = prims.len();
            slots[at] = leaf(&bounds, first, n);
            if n == 1 || depth >= MAX_DEPTH {
                return;
            }
            let must_split = params.any_alone && prims.iter().any(BuildPrim::alone);
            if n <= params.min_split && !must_split {
                return;
            }
            let Some(split) = find_split(prims, params.block, &bounds, &centroids) else {
                return;
            };
            if split.relative_cost >= 1.0 && !must_split {
                return;
            }
            let mid = partition(prims, |p| split.plan.bin(p) < split.bin);
            slots[at].left_first = below as u32;
            slots[at].count = 0;
            let (l, r) = prims.split_at_mut(mid);
            let (left, right) = (split.left, split.right);
            build_rec(
                params,
                l,
                first,
                left.bounds,
                left.centroids,
                slots,
                below,
                below + 2,
                depth + 1,
            );
            let right_below = below + 2 + 2 * mid - 2;
            let right_first = first + mid as u32;
            build_rec(
                params,
                r,
                right_first,
                right.bounds,
                right.centroids,
                slots,
                below + 1,
                right_below,
                depth + 1,
            );
        }

        fn compact(slots: &[BvhNode]) -> Vec<BvhNode> {
            let mut out = vec![slots[0]];
            let mut stack = vec![(0usize, 0usize)];
            while let Some((old, new)) = stack.pop() {
                let n = slots[old];
                if n.is_leaf() {
                    continue;
                }
                let l = n.left_first as usize;
                let c = out.len();
                out.push(slots[l]);
                out.push(slots[l + 1]);
                out[new].left_first = c as u32;
                stack.push((l + 1, c + 1));
                stack.push((l, c));
            }
            out
        }

        pub fn build(
            boxes: &[(Vec3, Vec3)],
            min_split: usize,
            block: usize,
            alone: &[bool],
        ) -> (Vec<BvhNode>, Vec<u32>) {
            let mut prims: Vec<BuildPrim> = Vec::new();
            let (mut bounds, mut centroids) = (Aabb::EMPTY, Aabb::EMPTY);
            for (i, &(min, max)) in boxes.iter().enumerate() {
                let p = BuildPrim::new(min, max, i as u32, alone.get(i).copied().unwrap_or(false));
                bounds.grow(&p.bounds());
                centroids.grow_point(p.centroid());
                prims.push(p);
            }
            let params = Params {
                parallel_threshold: usize::MAX,
                min_split: min_split.max(1),
                block: block as u32,
                any_alone: alone.contains(&true),
            };
            let mut slots = vec![BvhNode::ZERO; 2 * prims.len() - 1];
            build_rec(&params, &mut prims, 0, bounds, centroids, &mut slots, 0, 1, 0);
            (compact(&slots), prims.iter().map(BuildPrim::index).collect())
        }
    }

    /// Boxes from (centre, half size) triples, some of them on a coarse grid so that
    /// centroids repeat and bins are shared.
    fn boxes_from(raw: &[(f32, f32, f32, f32)]) -> Vec<(Vec3, Vec3)> {
        raw.iter()
            .enumerate()
            .map(|(i, &(x, y, z, h))| {
                let c = if i % 3 == 0 {
                    (Vec3::new(x, y, z) * 0.25).round() * 4.0
                } else {
                    Vec3::new(x, y, z)
                };
                let h = Vec3::new(h, h * 0.5 + 0.01, h * 2.0);
                (c - h, c + h)
            })
            .collect()
    }

    /// Checks every invariant of a built tree: each primitive in exactly one leaf, inside
    /// its leaf's box; children inside their parents, after them, adjacent; every node
    /// reached once; depth bounded.
    fn check_tree(nodes: &[BvhNode], indices: &[u32], boxes: &[(Vec3, Vec3)]) {
        let inside =
            |o: &BvhNode, lo: Vec3, hi: Vec3| Vec3::from(o.min).cmple(lo).all() && Vec3::from(o.max).cmpge(hi).all();
        let mut seen = vec![0u32; boxes.len()];
        let mut reached = vec![false; nodes.len()];
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, depth)) = stack.pop() {
            assert!(!reached[i], "node {i} reached twice");
            reached[i] = true;
            assert!(depth <= MAX_DEPTH);
            let n = &nodes[i];
            if n.is_leaf() {
                for pos in n.left_first..n.left_first + n.count {
                    let prim = indices[pos as usize] as usize;
                    seen[prim] += 1;
                    assert!(
                        inside(n, boxes[prim].0, boxes[prim].1),
                        "primitive {prim} outside leaf {i}"
                    );
                }
            } else {
                let l = n.left_first as usize;
                assert!(l > i && l + 1 < nodes.len());
                for c in [l, l + 1] {
                    let (lo, hi) = nodes[c].bounds();
                    assert!(inside(n, lo, hi), "child {c} outside node {i}");
                    stack.push((c, depth + 1));
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "every primitive in exactly one leaf");
        assert!(reached.iter().all(|&r| r), "no unreachable nodes");
    }

    /// The SAH cost by its definition, recursively: independent of the statistics' loop.
    fn sah(nodes: &[BvhNode], i: usize, root_area: f64, block: u32) -> f64 {
        let n = &nodes[i];
        let b = Aabb {
            min: Vec3A::from(n.min),
            max: Vec3A::from(n.max),
        };
        let rel = b.half_area() / root_area;
        if n.is_leaf() {
            COST_INTERSECT * block_tests(n.count, block) as f64 * rel
        } else {
            let l = n.left_first as usize;
            COST_TRAVERSAL * rel + sah(nodes, l, root_area, block) + sah(nodes, l + 1, root_area, block)
        }
    }

    fn build_in_pool(
        threads: usize,
        boxes: &[(Vec3, Vec3)],
        min_split: usize,
        block: usize,
        alone: &[bool],
    ) -> (Vec<BvhNode>, Vec<u32>) {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        // A low threshold, so that small inputs take the parallel path too.
        pool.install(|| build_boxes(boxes, 64, min_split, block, alone))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        #[test]
        fn same_tree_as_the_reference_builder_valid_and_thread_independent(
            raw in prop::collection::vec((-50.0f32..50.0, -50.0f32..50.0, -5.0f32..5.0, 0.0f32..3.0), 1..3000),
            min_split in 1usize..6,
            block in prop::sample::select(vec![1usize, 2, 4]),
            alone_every in 0usize..40,
        ) {
            let boxes = boxes_from(&raw);
            let alone: Vec<bool> = (0..boxes.len()).map(|i| alone_every > 0 && i % alone_every == 0).collect();
            let expected = reference::build(&boxes, min_split, block, &alone);
            let one = build_in_pool(1, &boxes, min_split, block, &alone);
            let two = build_in_pool(2, &boxes, min_split, block, &alone);
            prop_assert!(one == expected, "the tree differs from the reference builder's");
            prop_assert!(two == expected, "the tree depends on the thread count");
            check_tree(&one.0, &one.1, &boxes);
            let stats = compute_stats(&one.0, boxes.len(), block);
            let root_area = Aabb { min: Vec3A::from(one.0[0].min), max: Vec3A::from(one.0[0].max) }.half_area();
            if root_area > 0.0 {
                let direct = sah(&one.0, 0, root_area, 1);
                prop_assert!((stats.sah_cost - direct).abs() <= 1e-9 * direct.max(1.0), "{} vs {direct}", stats.sah_cost);
                let direct = sah(&one.0, 0, root_area, block as u32);
                prop_assert!((stats.block_sah_cost - direct).abs() <= 1e-9 * direct.max(1.0), "{} vs {direct}", stats.block_sah_cost);
            }
        }
    }

    #[test]
    fn sweep_over_occupied_bins_equals_the_full_sweep() {
        // Nodes whose primitives fill only a few bins, and ones that fill them all.
        for (n, spread) in [(5, 1.0f32), (9, 3.0), (40, 0.01), (200, 50.0), (5000, 10.0)] {
            let raw: Vec<_> = (0..n)
                .map(|i| {
                    let t = (i as f32 * 0.618_034).fract();
                    (t * spread, (t * 7.0).fract(), 0.0, 0.1 + t)
                })
                .collect();
            let boxes = boxes_from(&raw);
            assert!(
                build_in_pool(1, &boxes, 4, 4, &[]) == reference::build(&boxes, 4, 4, &[]),
                "n {n}"
            );
        }
    }
}
