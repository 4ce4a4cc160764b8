//! A binary BVH for the GPU, built here rather than flattened from the core's trees: the core
//! keeps 8-wide nodes with SIMD blocks of 4 spheres or triangles, a layout that a scalar GPU
//! kernel would have to unpack anyway. This one is the simplest layout a stack traversal
//! reads: 32-byte nodes, the two children of an interior node side by side.
//!
//! Built by median split on the longest axis of the centroids' box: O(n log n) with
//! `select_nth_unstable`, and good enough for correctness on lavapipe. A binned SAH build
//! would trace faster on a real GPU (see docs/gpu.md).

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// One node, as `Node` in path.wgsl: an interior node (`count` 0) has its children at `a`
/// and `a + 1`; a leaf holds the `count` primitives from position `a` of the build order.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuNode {
    pub lo: [f32; 3],
    pub a: u32,
    pub hi: [f32; 3],
    pub count: u32,
}

/// A tree over boxes: its nodes (the root first) and the order of the primitives (leaf `a`
/// ranges index into `order`).
pub struct Tree {
    pub nodes: Vec<GpuNode>,
    pub order: Vec<u32>,
}

/// Builds a tree over `boxes` with at most `leaf_size` primitives a leaf. `boxes` must not
/// be empty.
pub fn build(boxes: &[(Vec3, Vec3)], leaf_size: usize) -> Tree {
    let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
    let centroids: Vec<Vec3> = boxes.iter().map(|(lo, hi)| 0.5 * (*lo + *hi)).collect();
    let mut nodes = vec![GpuNode::zeroed()];
    // An explicit work list rather than recursion: a degenerate input cannot overflow the
    // thread's stack. Each item: (node index, first, end).
    let mut work = vec![(0usize, 0usize, boxes.len())];
    while let Some((ni, first, end)) = work.pop() {
        let (lo, hi) = bounds(&order[first..end], boxes);
        nodes[ni].lo = lo.to_array();
        nodes[ni].hi = hi.to_array();
        let count = end - first;
        let Some(axis) = split_axis(&order[first..end], &centroids).filter(|_| count > leaf_size) else {
            nodes[ni].a = first as u32;
            nodes[ni].count = count as u32;
            continue;
        };
        let mid = first + count / 2;
        order[first..end].select_nth_unstable_by(count / 2, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        let left = nodes.len();
        nodes.push(GpuNode::zeroed());
        nodes.push(GpuNode::zeroed());
        nodes[ni].a = left as u32;
        nodes[ni].count = 0;
        work.push((left, first, mid));
        work.push((left + 1, mid, end));
    }
    Tree { nodes, order }
}

fn bounds(ids: &[u32], boxes: &[(Vec3, Vec3)]) -> (Vec3, Vec3) {
    ids.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &i| (lo.min(boxes[i as usize].0), hi.max(boxes[i as usize].1)),
    )
}

/// The longest axis of the centroids' box; `None` when they all coincide (a leaf then,
/// however many: no split can separate them).
fn split_axis(ids: &[u32], centroids: &[Vec3]) -> Option<usize> {
    let (lo, hi) = ids.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &i| (lo.min(centroids[i as usize]), hi.max(centroids[i as usize])),
    );
    let ext = hi - lo;
    if ext.max_element() <= 0.0 {
        return None;
    }
    Some(if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    })
}

/// The tree's depth (a leaf alone is 1): the GPU's traversal stack must hold it.
pub fn depth(nodes: &[GpuNode]) -> usize {
    let mut deepest = 0;
    let mut work = vec![(0usize, 1usize)];
    while let Some((i, d)) = work.pop() {
        deepest = deepest.max(d);
        let n = nodes[i];
        if n.count == 0 {
            work.push((n.a as usize, d + 1));
            work.push((n.a as usize + 1, d + 1));
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_boxes(n: usize) -> Vec<(Vec3, Vec3)> {
        (0..n)
            .map(|i| {
                let c = Vec3::new(i as f32, (i % 7) as f32, (i % 3) as f32);
                (c - Vec3::splat(0.5), c + Vec3::splat(0.5))
            })
            .collect()
    }

    #[test]
    fn every_primitive_is_in_exactly_one_leaf_inside_its_box() {
        let boxes = unit_boxes(1000);
        let t = build(&boxes, 4);
        let mut seen = vec![0u32; boxes.len()];
        for n in t.nodes.iter().filter(|n| n.count > 0) {
            assert!(n.count <= 4);
            for &p in &t.order[n.a as usize..(n.a + n.count) as usize] {
                seen[p as usize] += 1;
                let (lo, hi) = boxes[p as usize];
                assert!(Vec3::from(n.lo).cmple(lo).all() && Vec3::from(n.hi).cmpge(hi).all());
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert!(depth(&t.nodes) <= 12, "median split: depth {}", depth(&t.nodes));
    }

    #[test]
    fn coincident_primitives_make_one_leaf() {
        let boxes = vec![(Vec3::ZERO, Vec3::ONE); 9];
        let t = build(&boxes, 4);
        assert_eq!(t.nodes.len(), 1);
        assert_eq!(t.nodes[0].count, 9);
    }
}
