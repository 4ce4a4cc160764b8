//! What a tree looks like (node and leaf counts, depth, SAH cost) and what a traversal does
//! (counters that compile away when unused).

use super::build::{block_tests, Aabb};
use super::{BvhNode, COST_INTERSECT, COST_TRAVERSAL};
use glam::Vec3A;

/// Shape of a built tree. `sah_cost` is the expected cost of a ray that hits the root box,
/// in units of [`COST_INTERSECT`]: the sum over interior nodes of [`COST_TRAVERSAL`] and
/// over leaves of [`COST_INTERSECT`] times their primitive count, each weighted by the
/// node's surface area relative to the root's. `block_sah_cost` is the same sum with each
/// leaf costed by its tests of `leaf_block` primitives at once (a leaf of n costs
/// ceil(n / leaf_block)): the cost the builder minimised, equal to `sah_cost` for a tree
/// built for one-at-a-time tests.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BvhStats {
    /// Primitives in the tree.
    pub primitives: usize,
    /// Objects outside the tree (unbounded ones, planes), tested for every ray. Always 0
    /// for a bare [`Bvh`]; filled in by the scene.
    pub unbounded: usize,
    pub nodes: usize,
    pub leaves: usize,
    /// Depth of the deepest leaf; the root has depth 0.
    pub max_depth: usize,
    pub max_leaf_size: usize,
    pub sah_cost: f64,
    /// Primitives tested at once in a leaf, as the builder costed them (1 or 4).
    pub leaf_block: usize,
    pub block_sah_cost: f64,
}

impl BvhStats {
    /// The statistics of a binary tree in [`BvhNode`] layout (the root at index 0, children
    /// of an interior node at `left_first` and `left_first + 1`) over `primitives`
    /// primitives: what [`super::Bvh::stats`] reports for the tree it built, here for any
    /// such tree, such as a copy of a built one laid out for another traversal or a tree
    /// from another builder (to compare SAH costs). Panics on a child index out of range.
    pub fn of_nodes(nodes: &[BvhNode], primitives: usize) -> BvhStats {
        compute_stats(nodes, primitives, 1)
    }

    /// "SAH cost C" for a print-out, with "(B in blocks of K)" where leaves were costed in
    /// blocks; `digits` after the point.
    pub fn sah_summary(&self, digits: usize) -> String {
        if self.leaf_block > 1 {
            format!(
                "SAH cost {:.digits$} ({:.digits$} in blocks of {})",
                self.sah_cost, self.block_sah_cost, self.leaf_block
            )
        } else {
            format!("SAH cost {:.digits$}", self.sah_cost)
        }
    }
}

/// Counts what a traversal does. The no-op [`NoCount`] compiles away.
pub trait TraversalCounter {
    /// A node was entered (its box had been hit).
    #[inline(always)]
    fn node(&mut self) {}
    /// A node's box was tested against the ray.
    #[inline(always)]
    fn box_test(&mut self) {}
    /// A primitive was tested against the ray.
    #[inline(always)]
    fn prim(&mut self) {}
}

/// Counts nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCount;

impl TraversalCounter for NoCount {}

/// Traversal cost counters, summed over rays (for tests, benchmarks and `--stats`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// Queries counted (incremented by the scene's `*_counted` methods).
    pub rays: u64,
    /// Nodes entered.
    pub nodes: u64,
    /// Node boxes tested.
    pub box_tests: u64,
    /// Primitive intersection tests, including the always-tested unbounded objects.
    pub prims: u64,
}

impl TraversalStats {
    /// Mean number of nodes entered plus primitives tested per ray.
    pub fn cost_per_ray(&self) -> f64 {
        (self.nodes + self.prims) as f64 / self.rays.max(1) as f64
    }
}

impl TraversalCounter for TraversalStats {
    #[inline(always)]
    fn node(&mut self) {
        self.nodes += 1;
    }
    #[inline(always)]
    fn box_test(&mut self) {
        self.box_tests += 1;
    }
    #[inline(always)]
    fn prim(&mut self) {
        self.prims += 1;
    }
}

pub(super) fn compute_stats(nodes: &[BvhNode], primitives: usize, leaf_block: usize) -> BvhStats {
    let leaf_block = leaf_block.max(1);
    let mut s = BvhStats {
        primitives,
        nodes: nodes.len(),
        leaf_block,
        ..BvhStats::default()
    };
    let Some(root) = nodes.first() else {
        return s;
    };
    let area = |n: &BvhNode| {
        Aabb {
            min: Vec3A::from(n.min),
            max: Vec3A::from(n.max),
        }
        .half_area()
    };
    let root_area = area(root);
    let mut stack = vec![(0usize, 0usize)];
    while let Some((i, depth)) = stack.pop() {
        let n = &nodes[i];
        let rel = if root_area > 0.0 { area(n) / root_area } else { 1.0 };
        if n.is_leaf() {
            s.leaves += 1;
            s.max_depth = s.max_depth.max(depth);
            s.max_leaf_size = s.max_leaf_size.max(n.count as usize);
            s.sah_cost += COST_INTERSECT * n.count as f64 * rel;
            s.block_sah_cost += COST_INTERSECT * block_tests(n.count, leaf_block as u32) as f64 * rel;
        } else {
            s.sah_cost += COST_TRAVERSAL * rel;
            s.block_sah_cost += COST_TRAVERSAL * rel;
            stack.push((n.left_first as usize, depth + 1));
            stack.push((n.left_first as usize + 1, depth + 1));
        }
    }
    s
}
