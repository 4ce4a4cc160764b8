//! The SAH builder of the binary tree: binned surface area heuristic (16 bins per axis,
//! Wald 2007), top-down, the two halves of large subtrees built in parallel; nodes are
//! written into pre-assigned slots so the tree is the same whatever the thread count.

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

/// Partitions `v` in place; returns the number of elements for which `left` is true,
/// which are then at the front.
fn partition<T>(v: &mut [T], mut left: impl FnMut(&T) -> bool) -> usize {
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

/// What the builder may do, fixed for one build.
#[derive(Clone, Copy)]
struct Params {
    /// Subtrees of at least this many primitives build their halves in parallel.
    parallel_threshold: usize,
    /// Nodes of at most this many primitives are leaves without asking the SAH.
    min_split: usize,
    /// Whether some primitives are marked to be leaves of their own: nodes that hold one
    /// split even where the SAH or `min_split` would make them leaves.
    any_alone: bool,
}

/// A split of a node's primitives between centroid bins: bins `..bin` go left.
struct Split {
    axis: usize,
    lo: f32,
    scale: f32,
    bin: usize,
    left: Bin,
    right: Bin,
    /// SAH cost of the split relative to a leaf's (below 1: the split pays).
    relative_cost: f32,
}

impl Split {
    /// The bin of a primitive: the same expression for binning and for partitioning, so
    /// both agree on every primitive. NaN (0 * inf for a subnormal extent) casts to 0 and
    /// overflow saturates, so every centroid lands in a valid bin.
    #[inline(always)]
    fn bin_of(axis: usize, lo: f32, scale: f32, p: &BuildPrim) -> usize {
        let x = (p.centroid_on(axis) - lo) * scale;
        // Written so that each line is one maxss / minss: NaN becomes 0, and the result
        // lies in [0, BINS - 1], where truncation is exact.
        let x = if x > 0.0 { x } else { 0.0 };
        let x = if x < (BINS - 1) as f32 { x } else { (BINS - 1) as f32 };
        // SAFETY: x is finite and in [0, BINS - 1].
        unsafe { x.to_int_unchecked::<u32>() as usize }
    }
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

/// Bins the centroids along the longest axis of their bounds and sweeps the bins for the
/// split of least SAH cost. `None` when the centroids coincide (nothing to bin) or no
/// split separates them.
fn find_split(prims: &[BuildPrim], bounds: &Aabb, centroids: &Aabb) -> Option<Split> {
    let n = prims.len();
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
    let scale = (BINS as f64 / extent) as f32;
    let mut bins = [Bin::EMPTY; BINS];
    if n < 1024 {
        for p in prims {
            bins[Split::bin_of(axis, lo, scale, p)].add(p, p.centroid());
        }
    } else {
        // Two sets of bins, alternating: consecutive primitives are often neighbours in
        // space, and one set would make each update wait for the previous one to the same
        // bin. (Small nodes, most of them, skip it: clearing and merging a second set would
        // cost more than it saves.)
        let mut odd = [Bin::EMPTY; BINS];
        let mut pairs = prims.chunks_exact(2);
        for pair in &mut pairs {
            bins[Split::bin_of(axis, lo, scale, &pair[0])].add(&pair[0], pair[0].centroid());
            odd[Split::bin_of(axis, lo, scale, &pair[1])].add(&pair[1], pair[1].centroid());
        }
        for p in pairs.remainder() {
            bins[Split::bin_of(axis, lo, scale, p)].add(p, p.centroid());
        }
        for (b, o) in bins.iter_mut().zip(&odd) {
            b.merge(o);
        }
    }
    // Areas relative to the node's size (at most 3), so that f32 neither overflows nor
    // loses the comparison at any scene scale.
    let size = (bounds.max.as_dvec3() - bounds.min.as_dvec3()).max_element();
    let s = if size > 0.0 { (1.0 / size) as f32 } else { 1.0 };
    // Sweep from the right: cost terms of the right side of every split plane.
    let mut right_cost = [0.0f32; BINS];
    let mut acc = Bin::EMPTY;
    for i in (1..BINS).rev() {
        acc.merge(&bins[i]);
        right_cost[i] = scaled_half_area(&acc.bounds, s) * acc.count as f32;
    }
    // Sweep from the left; split i puts bins[..i] on the left.
    let mut best = (f32::INFINITY, 0usize);
    let mut acc = Bin::EMPTY;
    for i in 1..BINS {
        acc.merge(&bins[i - 1]);
        let n_left = acc.count as usize;
        if n_left == 0 || n_left == n {
            continue;
        }
        let cost = scaled_half_area(&acc.bounds, s) * n_left as f32 + right_cost[i];
        if cost < best.0 {
            best = (cost, i);
        }
    }
    let bin = best.1;
    if bin == 0 {
        return None;
    }
    let mut left = Bin::EMPTY;
    let mut right = Bin::EMPTY;
    for b in &bins[..bin] {
        left.merge(b);
    }
    for b in &bins[bin..] {
        right.merge(b);
    }
    let area = scaled_half_area(bounds, s) as f64;
    let leaf_cost = COST_INTERSECT * n as f64 * area;
    let split_cost = COST_TRAVERSAL * area + COST_INTERSECT * best.0 as f64;
    Some(Split {
        axis,
        lo,
        scale,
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

/// Builds the subtree of `prims` (at `first` in the global primitive array) into `node`,
/// with `below` (2 n - 2 slots, the first at global index `below_base`) for its
/// descendants: a split into n_l + n_r takes two slots for the children, then 2 n_l - 2 for
/// the left subtree and 2 n_r - 2 for the right one. Slots a leaf does not need stay
/// unused and are squeezed out afterwards.
#[allow(clippy::too_many_arguments)]
fn build_rec(
    params: Params,
    prims: &mut [BuildPrim],
    first: u32,
    bounds: Aabb,
    centroids: Aabb,
    node: &mut BvhNode,
    below: &mut [BvhNode],
    below_base: u32,
    depth: usize,
) {
    let n = prims.len();
    *node = BvhNode {
        min: bounds.min.to_array(),
        left_first: first,
        max: bounds.max.to_array(),
        count: n as u32,
    };
    let Some(split) = choose_split(params, prims, &bounds, &centroids, depth) else {
        return;
    };
    let Split { axis, lo, scale, .. } = split;
    let mid = partition(prims, |p| Split::bin_of(axis, lo, scale, p) < split.bin);
    debug_assert_eq!(mid, split.left.count as usize);

    node.left_first = below_base;
    node.count = 0;
    let (children, rest) = below.split_at_mut(2);
    let (left_below, right_below) = rest.split_at_mut(2 * mid - 2);
    let (left_node, right_node) = children.split_at_mut(1);
    let (left_prims, right_prims) = prims.split_at_mut(mid);
    let (left, right) = (split.left, split.right);
    let mut build_left = || {
        build_rec(
            params,
            left_prims,
            first,
            left.bounds,
            left.centroids,
            &mut left_node[0],
            left_below,
            below_base + 2,
            depth + 1,
        )
    };
    let mut build_right = || {
        build_rec(
            params,
            right_prims,
            first + mid as u32,
            right.bounds,
            right.centroids,
            &mut right_node[0],
            right_below,
            below_base + 2 * mid as u32,
            depth + 1,
        )
    };
    if n >= params.parallel_threshold {
        rayon::join(build_left, build_right);
    } else {
        build_left();
        build_right();
    }
}

/// The split of a node over `prims`, or `None` when the node stays a leaf.
#[inline]
fn choose_split(params: Params, prims: &[BuildPrim], bounds: &Aabb, centroids: &Aabb, depth: usize) -> Option<Split> {
    let n = prims.len();
    if n == 1 || depth >= MAX_DEPTH {
        return None;
    }
    // Greedy top-down SAH cannot see that an 8-wide node tests eight boxes at once: a node of
    // a few large, overlapping objects (the walls of a room) looks cheaper as one leaf, and
    // then every ray tests every object. Objects marked `alone` are split off regardless.
    let must_split = params.any_alone && prims.iter().any(BuildPrim::alone);
    if n <= params.min_split && !must_split {
        return None;
    }
    // All centroids coincide: binning cannot separate them, and no split of boxes around
    // one point can shrink them much; a leaf is the safe answer.
    let split = find_split(prims, bounds, centroids)?;
    if split.relative_cost >= 1.0 && !must_split {
        return None;
    }
    Some(split)
}

/// Copies the used slots into depth-first order, siblings adjacent.
fn compact(slots: &[BvhNode]) -> Vec<BvhNode> {
    let mut out = Vec::with_capacity(slots.len() / 2 + 1);
    out.push(slots[0]);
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

/// Builds the binary tree over `boxes` (checked finite by the caller): its nodes in
/// depth-first order and, for each position of the reordered primitive array, the index
/// of its box. See [`super::Bvh::build_with`] for the parameters.
pub(super) fn build(
    boxes: &[(Vec3, Vec3)],
    parallel_threshold: usize,
    min_split: usize,
    alone: &[bool],
) -> (Vec<BvhNode>, Vec<u32>) {
    let mut prims: Vec<BuildPrim> = Vec::with_capacity(boxes.len());
    let mut bounds = Aabb::EMPTY;
    let mut centroids = Aabb::EMPTY;
    for (i, &(min, max)) in boxes.iter().enumerate() {
        let p = BuildPrim::new(min, max, i as u32, alone.get(i).copied().unwrap_or(false));
        bounds.grow(&p.bounds());
        centroids.grow_point(p.centroid());
        prims.push(p);
    }
    let mut slots = vec![BvhNode::ZERO; 2 * prims.len() - 1];
    let (root, below) = slots.split_first_mut().expect("at least one slot");
    let params = Params {
        parallel_threshold: parallel_threshold.max(2),
        min_split: min_split.max(1),
        any_alone: alone.contains(&true),
    };
    build_rec(params, &mut prims, 0, bounds, centroids, root, below, 1, 0);
    let nodes = compact(&slots);
    let indices: Vec<u32> = prims.iter().map(BuildPrim::index).collect();
    (nodes, indices)
}
