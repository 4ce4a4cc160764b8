//! A 4-wide BVH for traversal, collapsed from the binary tree that [`crate::bvh`] builds.
//!
//! Each node holds the boxes of up to four children side by side (structure of arrays), so
//! one ray is tested against all four with a handful of 4-lane SIMD operations (glam's
//! `Vec4`: SSE2 on x86-64, scalar elsewhere), instead of four separate slab tests. Four
//! children per node also halves the depth of the tree, and with it the number of dependent
//! memory loads per ray, which is what a binary BVH mostly waits on.
//!
//! Node: 128 bytes, two cache lines, aligned: 6 x 4 box coordinates, then per child either
//! an interior node index (count 0) or a leaf's first primitive position and count; unused
//! slots have an empty box (min = +inf, max = -inf) that no ray can hit.
//!
//! Collapse: the children of a binary node are replaced, largest surface area first, by
//! their own children until there are four or only leaves remain (the standard greedy
//! collapse; Wald et al. 2008, "Getting rid of packets").

use crate::bvh::{BvhNode, TraversalCounter};
use crate::ray::Ray;
use glam::{Vec3, Vec4};

#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Node4 {
    pub min_x: [f32; 4],
    pub min_y: [f32; 4],
    pub min_z: [f32; 4],
    pub max_x: [f32; 4],
    pub max_y: [f32; 4],
    pub max_z: [f32; 4],
    /// Interior child: node index. Leaf child: first position of its primitives.
    pub child: [u32; 4],
    /// 0: interior child; n > 0: a leaf of n primitives; [`EMPTY`]: unused slot.
    pub count: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<Node4>() == 128);

/// Count of an unused child slot.
pub const EMPTY: u32 = u32::MAX;

/// The deepest a 4-wide stack can get: three entries pushed per level of a tree whose
/// binary depth is at most [`crate::bvh::MAX_DEPTH`].
const STACK: usize = 3 * crate::bvh::MAX_DEPTH + 4;

/// Relative slack of the slab test (2 gamma(3), as in the binary traversal).
const SLAB_SLACK: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Bvh4 {
    nodes: Vec<Node4>,
    /// The root as a child reference: a single leaf when the whole tree is one leaf.
    root: (u32, u32),
}

fn area(n: &BvhNode) -> f32 {
    let d = Vec3::from(n.max) - Vec3::from(n.min);
    d.x * d.y + d.y * d.z + d.z * d.x
}

impl Bvh4 {
    pub fn from_binary(binary: &[BvhNode]) -> Bvh4 {
        let Some(root) = binary.first() else {
            return Bvh4::default();
        };
        if root.is_leaf() {
            return Bvh4 {
                nodes: Vec::new(),
                root: (root.left_first, root.count),
            };
        }
        let mut out = Bvh4 {
            nodes: Vec::with_capacity(binary.len() / 2 + 1),
            root: (0, 0),
        };
        out.collapse(binary, 0);
        out.nodes.shrink_to_fit();
        out
    }

    /// Emits the 4-wide node for binary interior node `b`; returns its index.
    fn collapse(&mut self, binary: &[BvhNode], b: usize) -> u32 {
        let first = binary[b].left_first as usize;
        let mut kids: Vec<usize> = vec![first, first + 1];
        while kids.len() < 4 {
            // Open the interior child with the largest surface area.
            let Some((k, _)) = kids
                .iter()
                .enumerate()
                .filter(|(_, &c)| !binary[c].is_leaf())
                .max_by(|a, b| area(&binary[*a.1]).total_cmp(&area(&binary[*b.1])))
            else {
                break;
            };
            let c = kids.swap_remove(k);
            let f = binary[c].left_first as usize;
            kids.push(f);
            kids.push(f + 1);
        }
        let index = self.nodes.len();
        self.nodes.push(Node4 {
            min_x: [f32::INFINITY; 4],
            min_y: [f32::INFINITY; 4],
            min_z: [f32::INFINITY; 4],
            max_x: [f32::NEG_INFINITY; 4],
            max_y: [f32::NEG_INFINITY; 4],
            max_z: [f32::NEG_INFINITY; 4],
            child: [0; 4],
            count: [EMPTY; 4],
        });
        for (slot, &c) in kids.iter().enumerate() {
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

    pub fn nodes(&self) -> &[Node4] {
        &self.nodes
    }

    pub fn bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node4>()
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
        self.traverse_leaves(ray, t_min, t_max, counter, |first, count, t_best, counter| {
            for i in first as usize..(first + count) as usize {
                counter.prim();
                if leaf(i, t_best) {
                    return true;
                }
            }
            false
        })
    }

    /// Rewrites every leaf's (first, count), e.g. to point at blocks of primitives packed
    /// for SIMD tests; [`Bvh4::traverse_leaves`] then hands the new values to its callback.
    pub fn remap_leaves(&mut self, mut f: impl FnMut(u32, u32) -> (u32, u32)) {
        if self.root.1 > 0 {
            self.root = f(self.root.0, self.root.1);
        }
        for n in &mut self.nodes {
            for s in 0..4 {
                if n.count[s] != 0 && n.count[s] != EMPTY {
                    (n.child[s], n.count[s]) = f(n.child[s], n.count[s]);
                }
            }
        }
    }

    /// Ordered traversal calling `leaf(first, count, &mut t_best, counter)` once per leaf
    /// whose box the ray enters before the closest hit so far; it returns true to stop.
    #[inline]
    pub fn traverse_leaves<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
        mut leaf: impl FnMut(u32, u32, &mut f32, &mut C) -> bool,
    ) -> bool {
        let mut t_best = t_max;
        let (root_child, root_count) = self.root;
        if root_count > 0 {
            // The whole tree is one leaf (the caller tested its box).
            counter.node();
            return leaf(root_child, root_count, &mut t_best, counter);
        }
        if self.nodes.is_empty() {
            return false;
        }
        let o = ray.origin;
        let inv = Vec3::ONE / ray.dir;
        let (ox, oy, oz) = (Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z));
        let (ix, iy, iz) = (Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z));
        let (nx, ny, nz) = (
            ray.dir.x.is_sign_negative(),
            ray.dir.y.is_sign_negative(),
            ray.dir.z.is_sign_negative(),
        );
        let t_lo = Vec4::splat(t_min);
        // Stack of (child, count, entry distance).
        let mut stack = [(0u32, 0u32, 0.0f32); STACK];
        let mut sp = 0usize;
        let mut cur = (0u32, 0u32, t_min);
        loop {
            let (child, count, entry) = cur;
            if entry <= t_best + t_best.abs() * SLAB_SLACK {
                if count > 0 {
                    counter.node();
                    if leaf(child, count, &mut t_best, counter) {
                        return true;
                    }
                } else {
                    counter.node();
                    let n = &self.nodes[child as usize];
                    let pick = |neg: bool, lo: &[f32; 4], hi: &[f32; 4]| {
                        if neg {
                            (Vec4::from(*hi), Vec4::from(*lo))
                        } else {
                            (Vec4::from(*lo), Vec4::from(*hi))
                        }
                    };
                    let (nearx, farx) = pick(nx, &n.min_x, &n.max_x);
                    let (neary, fary) = pick(ny, &n.min_y, &n.max_y);
                    let (nearz, farz) = pick(nz, &n.min_z, &n.max_z);
                    // `a.max(acc)` keeps acc when a is NaN (0 * inf: the ray lies in a slab
                    // plane), on SSE (maxps returns its second operand) and in scalar code.
                    let t0 = ((nearz - oz) * iz).max(((neary - oy) * iy).max(((nearx - ox) * ix).max(t_lo)));
                    let t_hi = Vec4::splat(t_best);
                    let t1 = ((farz - oz) * iz)
                        .min(((fary - oy) * iy).min(((farx - ox) * ix).min(t_hi + t_hi.abs() * SLAB_SLACK)));
                    let t0 = t0 - t0.abs() * SLAB_SLACK;
                    let t1 = t1 + t1.abs() * SLAB_SLACK;
                    let mask = t0.cmple(t1).bitmask();
                    for _ in 0..4 {
                        counter.box_test();
                    }
                    if mask != 0 {
                        // Collect the hit children and visit them nearest first.
                        let t0 = t0.to_array();
                        let mut hits = [(0u32, 0u32, 0.0f32); 4];
                        let mut k = 0;
                        for (lane, &entry) in t0.iter().enumerate() {
                            if mask & (1 << lane) != 0 && n.count[lane] != EMPTY {
                                let e = (n.child[lane], n.count[lane], entry);
                                // Insertion sort, farthest first.
                                let mut j = k;
                                while j > 0 && hits[j - 1].2 < e.2 {
                                    hits[j] = hits[j - 1];
                                    j -= 1;
                                }
                                hits[j] = e;
                                k += 1;
                            }
                        }
                        if k > 0 {
                            for &h in &hits[..k - 1] {
                                stack[sp] = h;
                                sp += 1;
                            }
                            cur = hits[k - 1];
                            continue;
                        }
                    }
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::Bvh;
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

    /// Every primitive range of the binary tree's leaves appears exactly once in the 4-wide
    /// tree, and every interior slot's box contains its node's boxes.
    #[test]
    fn collapse_keeps_every_leaf_and_nests_boxes() {
        let boxes = random_boxes(3000, 1);
        let bvh = Bvh::build(&boxes);
        let wide = Bvh4::from_binary(bvh.nodes());
        let mut seen = vec![0u32; boxes.len()];
        for n in wide.nodes() {
            for s in 0..4 {
                match n.count[s] {
                    EMPTY => assert!(n.min_x[s] > n.max_x[s], "empty slots never hit"),
                    0 => {
                        let c = &wide.nodes()[n.child[s] as usize];
                        for t in 0..4 {
                            if c.count[t] != EMPTY {
                                assert!(c.min_x[t] >= n.min_x[s] && c.max_x[t] <= n.max_x[s]);
                                assert!(c.min_y[t] >= n.min_y[s] && c.max_z[t] <= n.max_z[s]);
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
        assert!(wide.nodes().len() * 2 < bvh.nodes().len(), "4-wide has far fewer nodes");
    }

    /// The 4-wide traversal finds the same nearest box hit as brute force.
    #[test]
    fn traversal_matches_brute_force() {
        let boxes = random_boxes(500, 2);
        let bvh = Bvh::build(&boxes);
        let order = bvh.indices().to_vec();
        let wide = Bvh4::from_binary(bvh.nodes());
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
            let o = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32()) * 30.0 - Vec3::splat(5.0);
            let mut d = crate::sampling::sample_sphere(r.next_2d());
            if k % 5 == 0 {
                d = Vec3::new(0.0, 0.0, if k % 2 == 0 { 1.0 } else { -1.0 });
            }
            let ray = Ray::new(o, d);
            let brute = boxes
                .iter()
                .filter_map(|b| entry(b, &ray))
                .fold(f32::INFINITY, f32::min);
            let mut best = f32::INFINITY;
            wide.traverse(&ray, 0.0, f32::INFINITY, &mut crate::bvh::NoCount, |pos, t_best| {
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

    #[test]
    fn single_leaf_and_empty_trees() {
        let boxes = random_boxes(3, 3);
        let bvh = Bvh::build(&boxes);
        let wide = Bvh4::from_binary(bvh.nodes());
        assert!(wide.nodes().is_empty());
        let mut visited = 0;
        wide.traverse(
            &Ray::new(Vec3::ZERO, Vec3::X),
            0.0,
            f32::INFINITY,
            &mut crate::bvh::NoCount,
            |_, _| {
                visited += 1;
                false
            },
        );
        assert_eq!(visited, 3);
        let empty = Bvh4::from_binary(&[]);
        assert!(!empty.traverse(
            &Ray::new(Vec3::ZERO, Vec3::X),
            0.0,
            1.0,
            &mut crate::bvh::NoCount,
            |_, _| true
        ));
    }
}
