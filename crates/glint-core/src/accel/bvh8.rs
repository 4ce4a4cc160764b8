//! An 8-wide BVH for traversal, collapsed from the binary tree that [`crate::accel`] builds.
//!
//! Each node holds the boxes of up to eight children side by side (structure of arrays), so
//! one ray is tested against all eight at once: with one set of 8-lane AVX2 instructions
//! where the processor has them (detected at run time), else with two 4-lane halves
//! (glam's `Vec4`: SSE2 on x86-64, SIMD128 or scalar elsewhere, wasm32 included). Both
//! paths do the same IEEE operations in the same order, so they find the same hits, bit for
//! bit: a render does not depend on the machine's instruction set. Eight children per node
//! make the tree about a third as deep as the binary one, and a ray's time goes mostly into
//! waiting for nodes to arrive from memory: fewer levels, fewer waits.
//!
//! Node: 256 bytes, four cache lines, aligned: 6 x 8 box coordinates, then per child either
//! an interior node index (count 0) or a leaf's first primitive position and count; unused
//! slots have an empty box (min = +inf, max = -inf) that no ray can hit, and count
//! [`EMPTY`].
//!
//! Collapse: the children of a binary node are replaced, largest surface area first, by
//! their own children until there are eight or only leaves remain (the standard greedy
//! collapse; Wald et al. 2008, "Getting rid of packets").

use crate::accel::{BvhNode, TraversalCounter};
use crate::geometry::ray::Ray;
use glam::{Vec3, Vec4};

/// Children per node.
pub const WIDTH: usize = 8;

#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Node8 {
    pub min_x: [f32; WIDTH],
    pub min_y: [f32; WIDTH],
    pub min_z: [f32; WIDTH],
    pub max_x: [f32; WIDTH],
    pub max_y: [f32; WIDTH],
    pub max_z: [f32; WIDTH],
    /// Interior child: node index. Leaf child: first position of its primitives.
    pub child: [u32; WIDTH],
    /// 0: interior child; n > 0: a leaf of n primitives; [`EMPTY`]: unused slot.
    pub count: [u32; WIDTH],
}

const _: () = assert!(std::mem::size_of::<Node8>() == 256);

/// Count of an unused child slot.
pub const EMPTY: u32 = u32::MAX;

/// The deepest an 8-wide stack can get: seven entries pushed per level of a tree whose
/// binary depth is at most [`crate::accel::MAX_DEPTH`].
const STACK: usize = (WIDTH - 1) * crate::accel::MAX_DEPTH + WIDTH;

/// Relative slack of the slab test (2 gamma(3), as in the binary traversal): how far the
/// closest hit so far is pushed out before boxes beyond it are culled.
const SLAB_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// The far planes' distances are computed with 1/D scaled by this (pbrt's robust bounds
/// test, section 6.1.2 of the 4th edition: widen t_far by 1 + 2 gamma(3)), plus four unit
/// roundoffs for the rounding of the scaled inverse itself and of the product. Computed far
/// distances then never fall below the exact ones, so no box the ray touches is culled,
/// and the per-node test needs no slack arithmetic of its own.
const FAR_SCALE: f32 = 1.0 + SLAB_SLACK + 4.0 * f32::EPSILON * 0.5;

/// Offsets in f32 of each coordinate array within a [`Node8`].
const MIN_X: usize = 0;
const MAX_X: usize = 3 * WIDTH;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh8 {
    nodes: Vec<Node8>,
    /// The root as a child reference: a single leaf when the whole tree is one leaf.
    root: (u32, u32),
}

/// What a traversal does at each leaf it enters: `visit(first, count, &mut t_best, counter)`
/// tests the leaf's primitives, may lower t_best, and returns true to stop the traversal.
/// Any closure of that shape is one. A closure with a large body is left out of line,
/// compiled for the baseline processor (SSE2) and called per leaf; a struct whose `visit` is
/// `#[inline(always)]` is compiled into the AVX2 traversal itself. Which is faster was
/// measured, case by case (docs/perf.md, issue 11, session 10): the scene's closest-hit leaf
/// test (spheres four at a time, then other objects) is such a struct (`scene.rs`,
/// `NearestInLeaf`: 3-5 % more rays per second on the sphere scenes); the scene's any-hit
/// test and a mesh's triangle blocks stay closures (inlined, they were slower or ran more
/// instructions).
pub trait LeafVisitor<C> {
    fn visit(&mut self, first: u32, count: u32, t_best: &mut f32, counter: &mut C) -> bool;
}

impl<C, F: FnMut(u32, u32, &mut f32, &mut C) -> bool> LeafVisitor<C> for F {
    #[inline(always)]
    fn visit(&mut self, first: u32, count: u32, t_best: &mut f32, counter: &mut C) -> bool {
        self(first, count, t_best, counter)
    }
}

fn area(n: &BvhNode) -> f32 {
    let d = Vec3::from(n.max) - Vec3::from(n.min);
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// What the box test needs of a ray, computed once per ray.
#[derive(Clone, Copy)]
struct RayLanes {
    origin: [f32; 3],
    inv: [f32; 3],
    /// `inv` times [`FAR_SCALE`], for the far planes.
    inv_far: [f32; 3],
    /// For each axis, the offset (in f32) of the near and far planes' array in a node:
    /// the min array for a positive direction, the max array for a negative one.
    near: [usize; 3],
    far: [usize; 3],
    t_min: f32,
}

impl RayLanes {
    #[inline(always)]
    fn new(ray: &Ray, t_min: f32) -> RayLanes {
        let inv = crate::geometry::ray::inverse_dir(ray.dir);
        let mut near = [0; 3];
        let mut far = [0; 3];
        for a in 0..3 {
            let neg = ray.dir[a].is_sign_negative();
            near[a] = if neg { MAX_X } else { MIN_X } + a * WIDTH;
            far[a] = if neg { MIN_X } else { MAX_X } + a * WIDTH;
        }
        RayLanes {
            origin: ray.origin.to_array(),
            inv,
            inv_far: inv.map(|i| i * FAR_SCALE),
            near,
            far,
            t_min,
        }
    }
}

/// The coordinates of a node as one flat array, to pick the near or far planes by offset.
#[inline(always)]
fn coords(n: &Node8) -> &[f32; 6 * WIDTH] {
    // SAFETY: Node8 is repr(C) and starts with six [f32; WIDTH] arrays, no padding between.
    unsafe { &*(n as *const Node8 as *const [f32; 6 * WIDTH]) }
}

/// The slab test of one node on two 4-lane halves: bit i of the mask is set when the ray
/// enters child i's box within [t_min, t_cut] (t_cut: the closest hit so far, widened);
/// `entry` holds the entry distances.
#[inline(always)]
fn node_hits_portable(n: &Node8, r: &RayLanes, t_cut: f32, entry: &mut [f32; WIDTH]) -> u32 {
    let c = coords(n);
    let mut mask = 0;
    for half in 0..2 {
        let lane = |offset: usize| Vec4::from_slice(&c[offset + 4 * half..offset + 4 * half + 4]);
        let near = |a: usize| (lane(r.near[a]) - Vec4::splat(r.origin[a])) * Vec4::splat(r.inv[a]);
        let far = |a: usize| (lane(r.far[a]) - Vec4::splat(r.origin[a])) * Vec4::splat(r.inv_far[a]);
        // `a.max(acc)` keeps acc when a is NaN (0 * inf: the ray lies in a slab plane), on
        // SSE (maxps returns its second operand) and in scalar code; AVX's vmaxps alike.
        let t0 = near(2).max(near(1).max(near(0).max(Vec4::splat(r.t_min))));
        let t1 = far(2).min(far(1).min(far(0).min(Vec4::splat(t_cut))));
        mask |= t0.cmple(t1).bitmask() << (4 * half);
        entry[4 * half..4 * half + 4].copy_from_slice(&t0.to_array());
    }
    mask
}

/// The ray of [`RayLanes`] broadcast to 8-lane AVX registers once per ray.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Avx2Ray {
    origin: [std::arch::x86_64::__m256; 3],
    inv: [std::arch::x86_64::__m256; 3],
    inv_far: [std::arch::x86_64::__m256; 3],
    t_lo: std::arch::x86_64::__m256,
    near: [usize; 3],
    far: [usize; 3],
}

#[cfg(target_arch = "x86_64")]
impl Avx2Ray {
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn new(r: &RayLanes) -> Avx2Ray {
        use std::arch::x86_64::_mm256_set1_ps;
        Avx2Ray {
            origin: r.origin.map(|o| _mm256_set1_ps(o)),
            inv: r.inv.map(|i| _mm256_set1_ps(i)),
            inv_far: r.inv_far.map(|i| _mm256_set1_ps(i)),
            t_lo: _mm256_set1_ps(r.t_min),
            near: r.near,
            far: r.far,
        }
    }

    /// [`node_hits_portable`] on one 8-lane AVX register: the same operations in the same
    /// order, so the same bits.
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn node_hits(&self, n: &Node8, t_cut: f32, entry: &mut [f32; WIDTH]) -> u32 {
        use std::arch::x86_64::*;
        let c = coords(n).as_ptr();
        let slab = |offset: usize, a: usize, inv: &[__m256; 3]| {
            // SAFETY: offset + 8 <= 48 floats of the node, which is 64-byte aligned, and
            // every array starts at a multiple of 32 bytes.
            let planes = unsafe { _mm256_load_ps(c.add(offset)) };
            _mm256_mul_ps(_mm256_sub_ps(planes, self.origin[a]), inv[a])
        };
        let near = |a: usize| slab(self.near[a], a, &self.inv);
        let far = |a: usize| slab(self.far[a], a, &self.inv_far);
        let t0 = _mm256_max_ps(near(2), _mm256_max_ps(near(1), _mm256_max_ps(near(0), self.t_lo)));
        let t1 = _mm256_min_ps(
            far(2),
            _mm256_min_ps(far(1), _mm256_min_ps(far(0), _mm256_set1_ps(t_cut))),
        );
        _mm256_storeu_ps(entry.as_mut_ptr(), t0);
        _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1)) as u32
    }
}

/// Asks for the cache line holding `p` (a hint; nothing on other targets).
#[inline(always)]
fn prefetch<T>(p: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: prefetching is a hint that never faults; SSE is part of x86-64.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(p as *const T as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// The lowest set lane of a non-zero child mask, known to the compiler to be below
/// [`WIDTH`] (so the lane's loads need no bounds check).
#[inline(always)]
fn lane_of(mask: u32) -> usize {
    mask.trailing_zeros() as usize & (WIDTH - 1)
}

/// Whether this processor runs the AVX2 traversal (checked once, then cached by std).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

impl Bvh8 {
    pub fn from_binary(binary: &[BvhNode]) -> Bvh8 {
        let Some(root) = binary.first() else {
            return Bvh8::default();
        };
        if root.is_leaf() {
            return Bvh8 {
                nodes: Vec::new(),
                root: (root.left_first, root.count),
            };
        }
        let mut out = Bvh8 {
            nodes: crate::accel::huge::vec_with_capacity(binary.len() / 4 + 1),
            root: (0, 0),
        };
        out.collapse(binary, 0);
        out.nodes.shrink_to_fit();
        out
    }

    /// Emits the 8-wide node for binary interior node `b`; returns its index.
    fn collapse(&mut self, binary: &[BvhNode], b: usize) -> u32 {
        let first = binary[b].left_first as usize;
        let mut kids = [0usize; WIDTH];
        // Each kid's area, computed once when it becomes a kid (not once per kid and step);
        // a leaf's is -inf, below any interior node's (areas are >= +0 or NaN), so it is
        // never opened.
        let mut areas = [f32::NEG_INFINITY; WIDTH];
        let openable = |c: usize| {
            if binary[c].is_leaf() {
                f32::NEG_INFINITY
            } else {
                area(&binary[c])
            }
        };
        kids[..2].copy_from_slice(&[first, first + 1]);
        areas[..2].copy_from_slice(&[openable(first), openable(first + 1)]);
        let mut k = 2;
        while k < WIDTH {
            // Open the interior child with the largest surface area (the last of equals,
            // as `max_by` picks).
            let (i, &a) = areas[..k]
                .iter()
                .enumerate()
                .max_by(|x, y| x.1.total_cmp(y.1))
                .expect("k >= 2");
            if a == f32::NEG_INFINITY {
                break;
            }
            let f = binary[kids[i]].left_first as usize;
            (kids[i], areas[i]) = (f, openable(f));
            (kids[k], areas[k]) = (f + 1, openable(f + 1));
            k += 1;
        }
        let index = self.nodes.len();
        self.nodes.push(Node8 {
            min_x: [f32::INFINITY; WIDTH],
            min_y: [f32::INFINITY; WIDTH],
            min_z: [f32::INFINITY; WIDTH],
            max_x: [f32::NEG_INFINITY; WIDTH],
            max_y: [f32::NEG_INFINITY; WIDTH],
            max_z: [f32::NEG_INFINITY; WIDTH],
            child: [0; WIDTH],
            count: [EMPTY; WIDTH],
        });
        for (slot, &c) in kids[..k].iter().enumerate() {
            let n = binary[c];
            let (child, count) = if n.is_leaf() {
                (n.left_first, n.count)
            } else {
                (self.collapse(binary, c), 0)
            };
            let node = &mut self.nodes[index];
            node.min_x[slot] = n.min[0];
            node.min_y[slot] = n.min[1];
            node.min_z[slot] = n.min[2];
            node.max_x[slot] = n.max[0];
            node.max_y[slot] = n.max[1];
            node.max_z[slot] = n.max[2];
            node.child[slot] = child;
            node.count[slot] = count;
        }
        index as u32
    }

    pub fn nodes(&self) -> &[Node8] {
        &self.nodes
    }

    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node8>()
    }

    /// Ordered traversal: `leaf(position, &mut t_best)` may lower t_best and returns true
    /// to stop. Returns whether it was stopped.
    #[inline]
    pub fn traverse<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        mut leaf: impl FnMut(usize, &mut f32) -> bool,
    ) -> bool {
        self.traverse_leaves(
            ray,
            t_min,
            t_max,
            counter,
            |first: u32, count: u32, t_best: &mut f32, counter: &mut C| {
                for i in first as usize..(first + count) as usize {
                    counter.prim();
                    if leaf(i, t_best) {
                        return true;
                    }
                }
                false
            },
        )
    }

    /// Calls `f(first, count)` for every leaf, in the order [`Bvh8::remap_leaves`] visits
    /// them.
    pub fn for_each_leaf(&self, mut f: impl FnMut(u32, u32)) {
        if self.root.1 > 0 {
            f(self.root.0, self.root.1);
        }
        for n in &self.nodes {
            for s in 0..WIDTH {
                if n.count[s] != 0 && n.count[s] != EMPTY {
                    f(n.child[s], n.count[s]);
                }
            }
        }
    }

    /// Rewrites every leaf's (first, count), e.g. to point at blocks of primitives packed
    /// for SIMD tests; [`Bvh8::traverse_leaves`] then hands the new values to its callback.
    pub fn remap_leaves(&mut self, mut f: impl FnMut(u32, u32) -> (u32, u32)) {
        if self.root.1 > 0 {
            self.root = f(self.root.0, self.root.1);
        }
        for n in &mut self.nodes {
            for s in 0..WIDTH {
                if n.count[s] != 0 && n.count[s] != EMPTY {
                    (n.child[s], n.count[s]) = f(n.child[s], n.count[s]);
                }
            }
        }
    }

    /// Ordered traversal calling `leaf(first, count, &mut t_best, counter)` once per leaf
    /// whose box the ray enters before the closest hit so far; it returns true to stop.
    /// Runs the AVX2 box test where the processor has it, else the portable one: the same
    /// leaves in the same order either way.
    #[inline]
    pub fn traverse_leaves<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl LeafVisitor<C>,
    ) -> bool {
        self.dispatch::<C, true>(ray, t_min, t_max, counter, leaf)
    }

    /// [`Bvh8::traverse_leaves`] for any-hit queries: the leaves the ray's interval
    /// [t_min, t_max] enters, in the tree's own order rather than front to back. The
    /// children a node's test finds are pushed as they come, with no sorting, which is
    /// all a shadow ray needs: whether anything at all blocks it does not depend on the
    /// order it is searched in. The callback's t_best stays t_max.
    #[inline]
    pub fn traverse_leaves_any<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl LeafVisitor<C>,
    ) -> bool {
        self.dispatch::<C, false>(ray, t_min, t_max, counter, leaf)
    }

    #[inline]
    fn dispatch<C: TraversalCounter, const ORDERED: bool>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl LeafVisitor<C>,
    ) -> bool {
        let (root_child, root_count) = self.root;
        if root_count > 0 {
            // The whole tree is one leaf (the caller tested its box): no ray set-up.
            counter.node();
            let mut t_best = t_max;
            let mut leaf = leaf;
            return leaf.visit(root_child, root_count, &mut t_best, counter);
        }
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { self.traverse_avx2::<C, ORDERED>(ray, t_min, t_max, counter, leaf) };
        }
        self.traverse_portable_in::<C, ORDERED>(ray, t_min, t_max, counter, leaf)
    }

    /// The traversal with the two-half box test, whatever the processor (for tests, and the
    /// path of processors without AVX2).
    #[inline]
    pub fn traverse_portable<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl LeafVisitor<C>,
    ) -> bool {
        self.traverse_portable_in::<C, true>(ray, t_min, t_max, counter, leaf)
    }

    #[inline]
    fn traverse_portable_in<C: TraversalCounter, const ORDERED: bool>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl LeafVisitor<C>,
    ) -> bool {
        let r = RayLanes::new(ray, t_min);
        self.traverse_with::<C, ORDERED>(t_min, t_max, counter, leaf, |n, t, e| node_hits_portable(n, &r, t, e))
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn traverse_avx2<C: TraversalCounter, const ORDERED: bool>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        leaf: impl LeafVisitor<C>,
    ) -> bool {
        // SAFETY: this function only runs where AVX2 is present.
        let r = unsafe { Avx2Ray::new(&RayLanes::new(ray, t_min)) };
        self.traverse_with::<C, ORDERED>(t_min, t_max, counter, leaf, |n, t, e| unsafe { r.node_hits(n, t, e) })
    }

    /// The traversal loop, generic over the node test (inlined into each caller so that
    /// the AVX2 caller compiles it, and the leaf callback, with AVX2 enabled).
    #[inline(always)]
    fn traverse_with<C: TraversalCounter, const ORDERED: bool>(
        &self,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        mut leaf: impl LeafVisitor<C>,
        node_hits: impl Fn(&Node8, f32, &mut [f32; WIDTH]) -> u32,
    ) -> bool {
        let mut t_best = t_max;
        // Boxes that start beyond the closest hit so far, widened for rounding, are culled.
        let mut t_cut = t_best + t_best.abs() * SLAB_SLACK;
        let (root_child, root_count) = self.root;
        if root_count > 0 {
            // The whole tree is one leaf (the caller tested its box).
            counter.node();
            return leaf.visit(root_child, root_count, &mut t_best, counter);
        }
        if self.nodes.is_empty() {
            return false;
        }
        // Stack of (child, count, entry distance). Left uninitialised: zeroing its 5 kB
        // cost more than a short ray's whole traversal (a memset per ray).
        let mut stack = [std::mem::MaybeUninit::<(u32, u32, f32)>::uninit(); STACK];
        let mut sp = 0usize;
        let mut cur = (0u32, 0u32, t_min);
        let mut entry = [0.0f32; WIDTH];
        loop {
            let (child, count, t_entry) = cur;
            if t_entry <= t_cut {
                counter.node();
                if count > 0 {
                    if leaf.visit(child, count, &mut t_best, counter) {
                        return true;
                    }
                    t_cut = t_best + t_best.abs() * SLAB_SLACK;
                } else {
                    debug_assert!((child as usize) < self.nodes.len());
                    // SAFETY: interior children are node indices written by `collapse`
                    // (remap_leaves rewrites leaves only), so always in bounds.
                    let n = unsafe { self.nodes.get_unchecked(child as usize) };
                    // The child references sit on the node's last cache line, which the box
                    // test does not touch: ask for it now, so that its miss overlaps the
                    // boxes' instead of following them.
                    prefetch(&n.child);
                    let mut mask = node_hits(n, t_cut, &mut entry);
                    for _ in 0..WIDTH {
                        counter.box_test();
                    }
                    if !ORDERED {
                        // Any hit will do: push the hit children in lane order and go on
                        // with the last one (none hit: pop below).
                        if mask != 0 {
                            while mask & mask.wrapping_sub(1) != 0 {
                                let lane = lane_of(mask);
                                mask &= mask - 1;
                                debug_assert!(sp < STACK);
                                // SAFETY: sp < STACK, as for the ordered pushes below.
                                unsafe { stack.get_unchecked_mut(sp) }.write((
                                    n.child[lane],
                                    n.count[lane],
                                    entry[lane],
                                ));
                                sp += 1;
                            }
                            let lane = lane_of(mask);
                            cur = (n.child[lane], n.count[lane], entry[lane]);
                            continue;
                        }
                    } else {
                        let rest = mask & mask.wrapping_sub(1);
                        if rest == 0 {
                            // One child hit (or none): no order to choose.
                            if mask != 0 {
                                let lane = lane_of(mask);
                                cur = (n.child[lane], n.count[lane], entry[lane]);
                                continue;
                            }
                        } else if rest & rest.wrapping_sub(1) == 0 {
                            // Two: visit the nearer, push the other (the same order as the sort
                            // below: on a tie the higher lane goes first).
                            let (a, b) = (lane_of(mask), lane_of(rest));
                            let (near, far) = if entry[a] < entry[b] { (a, b) } else { (b, a) };
                            debug_assert!(sp < STACK);
                            // SAFETY: sp < STACK: a node pushes at most WIDTH - 1 entries more
                            // than it pops, and the tree is at most MAX_DEPTH deep (see STACK).
                            unsafe { stack.get_unchecked_mut(sp) }.write((n.child[far], n.count[far], entry[far]));
                            sp += 1;
                            cur = (n.child[near], n.count[near], entry[near]);
                            continue;
                        }
                        // Push the hit children, then sort what was pushed, farthest first, and
                        // take the nearest off the top.
                        let base = sp;
                        while mask != 0 {
                            let lane = lane_of(mask);
                            mask &= mask - 1;
                            // No check for unused slots: their empty box (min +inf, max -inf)
                            // gives t0 = +inf - inf * slack = NaN, and NaN <= t1 is false.
                            let e = (n.child[lane], n.count[lane], entry[lane]);
                            let mut j = sp;
                            debug_assert!(sp < STACK);
                            // SAFETY: base <= j <= sp < STACK (as above), and entries below sp
                            // were written.
                            unsafe {
                                while j > base && stack.get_unchecked(j - 1).assume_init().2 < e.2 {
                                    *stack.get_unchecked_mut(j) = *stack.get_unchecked(j - 1);
                                    j -= 1;
                                }
                                stack.get_unchecked_mut(j).write(e);
                            }
                            sp += 1;
                        }
                        if sp > base {
                            sp -= 1;
                            // SAFETY: written just above.
                            cur = unsafe { stack.get_unchecked(sp).assume_init() };
                            continue;
                        }
                    }
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            // SAFETY: entries below sp were written.
            cur = unsafe { stack.get_unchecked(sp).assume_init() };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::Bvh;
    use crate::sampling::Rng;

    fn random_boxes(n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
        let mut r = Rng::new(seed, 0);
        (0..n)
            .map(|_| {
                let c = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) * 20.0;
                let h = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) * 0.8 + Vec3::splat(0.01);
                (c - h, c + h)
            })
            .collect()
    }

    /// The collapse as it was before the areas were cached (commit 16cf84c): the reference
    /// the faster one must reproduce node for node.
    fn reference_collapse(out: &mut Vec<Node8>, binary: &[BvhNode], b: usize) -> u32 {
        let first = binary[b].left_first as usize;
        let mut kids = [0usize; WIDTH];
        kids[..2].copy_from_slice(&[first, first + 1]);
        let mut k = 2;
        while k < WIDTH {
            let Some((i, _)) = kids[..k]
                .iter()
                .enumerate()
                .filter(|(_, &c)| !binary[c].is_leaf())
                .max_by(|a, b| area(&binary[*a.1]).total_cmp(&area(&binary[*b.1])))
            else {
                break;
            };
            let f = binary[kids[i]].left_first as usize;
            kids[i] = f;
            kids[k] = f + 1;
            k += 1;
        }
        let index = out.len();
        out.push(Node8 {
            min_x: [f32::INFINITY; WIDTH],
            min_y: [f32::INFINITY; WIDTH],
            min_z: [f32::INFINITY; WIDTH],
            max_x: [f32::NEG_INFINITY; WIDTH],
            max_y: [f32::NEG_INFINITY; WIDTH],
            max_z: [f32::NEG_INFINITY; WIDTH],
            child: [0; WIDTH],
            count: [EMPTY; WIDTH],
        });
        for (slot, &c) in kids[..k].iter().enumerate() {
            let n = binary[c];
            let (child, count) = if n.is_leaf() {
                (n.left_first, n.count)
            } else {
                (reference_collapse(out, binary, c), 0)
            };
            let node = &mut out[index];
            (node.min_x[slot], node.min_y[slot], node.min_z[slot]) = (n.min[0], n.min[1], n.min[2]);
            (node.max_x[slot], node.max_y[slot], node.max_z[slot]) = (n.max[0], n.max[1], n.max[2]);
            (node.child[slot], node.count[slot]) = (child, count);
        }
        index as u32
    }

    /// Trees of many shapes (random boxes, boxes of equal size on a grid, so that areas tie,
    /// and a few leaves of several primitives) collapse to exactly the reference's nodes.
    #[test]
    fn collapse_equals_the_reference_collapse() {
        for (n, seed, grid) in [
            (2, 1, false),
            (9, 2, false),
            (3000, 3, false),
            (2000, 4, true),
            (700, 5, true),
        ] {
            let mut boxes = random_boxes(n, seed);
            if grid {
                for b in &mut boxes {
                    let c = ((b.0 + b.1) * 0.5).round();
                    *b = (c - Vec3::splat(0.5), c + Vec3::splat(0.5));
                }
            }
            for min_split in [1, 4] {
                let bvh = Bvh::build_with(&boxes, usize::MAX, min_split, &[]);
                let mut expected = Vec::new();
                if !bvh.nodes()[0].is_leaf() {
                    reference_collapse(&mut expected, bvh.nodes(), 0);
                }
                assert!(
                    Bvh8::from_binary(bvh.nodes()).nodes() == expected.as_slice(),
                    "n {n}, seed {seed}"
                );
            }
        }
    }

    /// Every primitive range of the binary tree's leaves appears exactly once in the 8-wide
    /// tree, and every interior slot's box contains its node's boxes.
    #[test]
    fn collapse_keeps_every_leaf_and_nests_boxes() {
        let boxes = random_boxes(3000, 1);
        let bvh = Bvh::build(&boxes);
        let wide = Bvh8::from_binary(bvh.nodes());
        let mut seen = vec![0u32; boxes.len()];
        for n in wide.nodes() {
            for s in 0..WIDTH {
                match n.count[s] {
                    EMPTY => assert!(n.min_x[s] > n.max_x[s], "empty slots never hit"),
                    0 => {
                        let c = &wide.nodes()[n.child[s] as usize];
                        for t in 0..WIDTH {
                            if c.count[t] != EMPTY {
                                assert!(c.min_x[t] >= n.min_x[s] && c.max_x[t] <= n.max_x[s]);
                                assert!(c.min_y[t] >= n.min_y[s] && c.max_y[t] <= n.max_y[s]);
                                assert!(c.min_z[t] >= n.min_z[s] && c.max_z[t] <= n.max_z[s]);
                            }
                        }
                    }
                    k => {
                        for p in n.child[s]..n.child[s] + k {
                            seen[p as usize] += 1;
                        }
                    }
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert!(wide.nodes().len() * 4 < bvh.nodes().len(), "8-wide has far fewer nodes");
    }

    fn random_ray(r: &mut Rng, k: usize) -> Ray {
        let o = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) * 30.0 - Vec3::splat(5.0);
        let mut d = crate::sampling::sample_sphere(r.next_2d());
        let sign = [1.0f32, -1.0][k & 1];
        if k % 5 < 1 {
            d = Vec3::new(0.0, 0.0, sign);
        }
        if k % 7 < 1 {
            d.x = 0.0 * sign;
        }
        Ray::new(o, d)
    }

    /// The 8-wide traversal finds the same nearest box hit as brute force.
    #[test]
    fn traversal_matches_brute_force() {
        let boxes = random_boxes(500, 2);
        let bvh = Bvh::build(&boxes);
        let order = bvh.indices().to_vec();
        let wide = Bvh8::from_binary(bvh.nodes());
        let mut r = Rng::new(9, 9);
        let entry = |b: &(Vec3, Vec3), ray: &Ray| -> Option<f32> {
            let inv = Vec3::ONE / ray.dir;
            let t0 = (b.0 - ray.origin) * inv;
            let t1 = (b.1 - ray.origin) * inv;
            let tn = t0.min(t1).max_element().max(0.0);
            let tf = t0.max(t1).min_element();
            (tn <= tf).then_some(tn)
        };
        for k in 0..2000 {
            let ray = random_ray(&mut r, k);
            if k % 7 < 1 {
                continue; // zero components: brute force's min/max of NaN differ
            }
            let brute = boxes
                .iter()
                .filter_map(|b| entry(b, &ray))
                .fold(f32::INFINITY, f32::min);
            let mut best = f32::INFINITY;
            wide.traverse(&ray, 0.0, f32::INFINITY, &mut crate::accel::NoCount, |pos, t_best| {
                if let Some(t) = entry(&boxes[order[pos] as usize], &ray) {
                    if t < *t_best {
                        *t_best = t;
                        best = best.min(t);
                    }
                }
                false
            });
            assert_eq!(best, brute, "ray {k}");
        }
    }

    /// The AVX2 and the portable traversal visit the same leaves in the same order with the
    /// same culling distances, so every render is the same on every processor.
    #[test]
    fn avx2_and_portable_paths_agree_exactly() {
        let boxes = random_boxes(4000, 4);
        let bvh = Bvh::build(&boxes);
        let wide = Bvh8::from_binary(bvh.nodes());
        let mut r = Rng::new(5, 5);
        for k in 0..3000 {
            let ray = random_ray(&mut r, k);
            let run = |portable: bool| {
                let mut visits = Vec::new();
                let mut leaf = |first: u32, count: u32, t_best: &mut f32, _: &mut crate::accel::NoCount| {
                    visits.push((first, count, t_best.to_bits()));
                    // Shrink t_best as a closest-hit search would, deterministically.
                    *t_best = (*t_best).min(10.0 + (first % 17) as f32);
                    false
                };
                if portable {
                    wide.traverse_portable(&ray, 0.0, f32::INFINITY, &mut crate::accel::NoCount, &mut leaf);
                } else {
                    wide.traverse_leaves(&ray, 0.0, f32::INFINITY, &mut crate::accel::NoCount, &mut leaf);
                }
                visits
            };
            assert_eq!(run(true), run(false), "ray {k}");
        }
    }

    /// The any-hit traversal enters exactly the leaves the ordered one enters when the
    /// interval does not shrink (only the order differs), on the AVX2 and the portable
    /// path alike; and stopping at the first leaf stops it.
    #[test]
    fn any_hit_traversal_visits_the_same_leaves() {
        let boxes = random_boxes(4000, 6);
        let bvh = Bvh::build(&boxes);
        let wide = Bvh8::from_binary(bvh.nodes());
        let mut r = Rng::new(7, 7);
        for k in 0..2000 {
            let ray = random_ray(&mut r, k);
            let t_max = [f32::INFINITY, 12.0, 3.0][k % 3];
            let visits = |ordered: bool, portable: bool| {
                let mut v = Vec::new();
                let mut leaf = |first: u32, count: u32, t: &mut f32, _: &mut crate::accel::NoCount| {
                    assert_eq!(*t, t_max, "the any-hit callback sees t_max");
                    v.push((first, count));
                    false
                };
                let mut c = crate::accel::NoCount;
                let stopped = match (ordered, portable) {
                    (true, _) => wide.traverse_leaves(&ray, 0.0, t_max, &mut c, &mut leaf),
                    (false, true) => wide.traverse_portable_in::<_, false>(&ray, 0.0, t_max, &mut c, &mut leaf),
                    (false, false) => wide.traverse_leaves_any(&ray, 0.0, t_max, &mut c, &mut leaf),
                };
                assert!(!stopped);
                v.sort_unstable();
                v
            };
            let ordered = visits(true, false);
            assert_eq!(visits(false, false), ordered, "ray {k}");
            assert_eq!(visits(false, true), ordered, "ray {k}");
            let mut calls = 0;
            let stopped = wide.traverse_leaves_any(
                &ray,
                0.0,
                t_max,
                &mut crate::accel::NoCount,
                |_: u32, _: u32, _: &mut f32, _: &mut crate::accel::NoCount| {
                    calls += 1;
                    true
                },
            );
            assert_eq!(
                (stopped, calls),
                (!ordered.is_empty(), usize::from(!ordered.is_empty())),
                "ray {k}"
            );
        }
    }

    #[test]
    fn single_leaf_and_empty_trees() {
        let boxes = random_boxes(3, 3);
        let bvh = Bvh::build(&boxes);
        let wide = Bvh8::from_binary(bvh.nodes());
        assert!(wide.nodes().is_empty());
        let mut visited = 0;
        wide.traverse(
            &Ray::new(Vec3::ZERO, Vec3::X),
            0.0,
            f32::INFINITY,
            &mut crate::accel::NoCount,
            |_, _| {
                visited += 1;
                false
            },
        );
        assert_eq!(visited, 3);
        let empty = Bvh8::from_binary(&[]);
        assert!(!empty.traverse(
            &Ray::new(Vec3::ZERO, Vec3::X),
            0.0,
            1.0,
            &mut crate::accel::NoCount,
            |_, _| true
        ));
    }
}
