//! The GPU's trees are glint-core's: the binned-SAH binary tree of
//! [`Bvh::build_with`] (the builder the CPU's trees come from), its nodes copied one for one
//! into the kernel's layout. The core's [`BvhNode`] already is the layout a scalar stack
//! traversal reads: 32 bytes, the box, then the first child or primitive and the primitive
//! count, the two children of an interior node side by side, the root first. [`GpuNode`]
//! is the same fields in the same order, as plain old data for the storage buffer. (The CPU
//! traverses the same tree collapsed to 8-wide nodes with SIMD blocks of 4 triangles or
//! spheres, a layout a scalar GPU kernel would have to unpack: the GPU reads the binary
//! nodes the collapse starts from.)
//!
//! The kernel's traversal (path.wgsl, `trace` and `hit_mesh`) keeps a stack of at most one
//! pending sibling per level, plus the two children of the node it is in: a tree of `L`
//! levels needs `L` entries. The core stops splitting at depth [`MAX_DEPTH`] (the root has
//! depth 0), so its trees have at most `MAX_DEPTH + 1` levels, and the kernel's stack is that
//! big ([`STACK`]); a deeper tree (which the core's builder does not make) is refused with
//! [`TooDeep`] rather than traversed with entries dropped.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use glint_core::accel::{Bvh, BvhNode, MAX_DEPTH, PARALLEL_THRESHOLD};

/// One node, as `Node` in path.wgsl and [`BvhNode`] in the core: an interior node (`count`
/// 0) has its children at `a` and `a + 1`; a leaf holds the `count` primitives from position
/// `a` of the build order.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct GpuNode {
    pub lo: [f32; 3],
    pub a: u32,
    pub hi: [f32; 3],
    pub count: u32,
}

impl From<&BvhNode> for GpuNode {
    fn from(n: &BvhNode) -> GpuNode {
        GpuNode {
            lo: n.min,
            a: n.left_first,
            hi: n.max,
            count: n.count,
        }
    }
}

/// The entries of the kernel's traversal stack (`STACK` in path.wgsl; a test checks they
/// agree): the levels of the deepest tree the core's builder makes.
pub const STACK: usize = MAX_DEPTH + 1;

/// A tree over boxes: its nodes (the root first) and the order of the primitives (leaf `a`
/// ranges index into `order`, which holds indices into the boxes).
pub struct Tree {
    pub nodes: Vec<GpuNode>,
    pub order: Vec<u32>,
}

/// A tree with more levels than the kernel's stack holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TooDeep {
    pub levels: usize,
}

impl std::fmt::Display for TooDeep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a tree of {} levels, deeper than the kernel's traversal stack ({STACK} levels)",
            self.levels
        )
    }
}

/// The core's SAH tree over `boxes` (finite, min <= max, not empty), with its parameters
/// (see [`Bvh::build_with`]): nodes of at most `min_split` primitives stay leaves without
/// asking the SAH, and primitives `i` with `alone[i]` get leaves of their own.
pub fn build(boxes: &[(Vec3, Vec3)], min_split: usize, alone: &[bool]) -> Result<Tree, TooDeep> {
    let bvh = Bvh::build_with(boxes, PARALLEL_THRESHOLD, min_split, alone);
    let nodes: Vec<GpuNode> = bvh.nodes().iter().map(GpuNode::from).collect();
    let levels = depth(&nodes);
    if levels > STACK {
        return Err(TooDeep { levels });
    }
    Ok(Tree {
        nodes,
        order: bvh.indices().to_vec(),
    })
}

/// The tree's levels (a leaf alone is 1): the GPU's traversal stack must hold them.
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

/// The kernel's traversal in Rust, for tests: what it visits, and checks of a tree.
#[cfg(test)]
pub(crate) mod emulate {
    use super::GpuNode;
    use glam::Vec3;

    /// What a traversal did, summed over rays.
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct Counts {
        pub rays: u64,
        /// Nodes taken off the stack.
        pub nodes: u64,
        pub box_tests: u64,
        pub prims: u64,
    }

    impl Counts {
        pub fn per_ray(&self) -> (f64, f64, f64) {
            let r = self.rays.max(1) as f64;
            (self.nodes as f64 / r, self.box_tests as f64 / r, self.prims as f64 / r)
        }
    }

    /// path.wgsl's `hit_box`: the entry distance, or infinity on a miss.
    fn hit_box(n: &GpuNode, o: Vec3, inv_d: Vec3, t_min: f32, t_max: f32) -> f32 {
        let a = (Vec3::from(n.lo) - o) * inv_d;
        let b = (Vec3::from(n.hi) - o) * inv_d;
        let t0 = a.min(b).max_element().max(t_min);
        let t1 = a.max(b).min_element().min(t_max);
        // 1 + 2 ulp: the f32 that path.wgsl's 1.00000024 rounds to.
        if t0 <= t1 * (1.0 + 2.0 * f32::EPSILON) + 1e-30 {
            t0
        } else {
            f32::INFINITY
        }
    }

    /// path.wgsl's `safe_inverse`.
    fn safe_inverse(d: Vec3) -> Vec3 {
        let tiny = 1e-30;
        Vec3::from(d.to_array().map(|c| {
            if c.abs() < tiny {
                if c >= 0.0 {
                    1.0 / tiny
                } else {
                    -1.0 / tiny
                }
            } else {
                1.0 / c
            }
        }))
    }

    /// path.wgsl's closest-hit traversal from `root` (`hit_mesh`; with `retest`, `trace`'s,
    /// which tests a node's box again when it comes off the stack). `test(position, t_max)`
    /// tests a leaf's primitive and returns its hit distance if it is closer.
    #[allow(clippy::too_many_arguments)]
    pub fn closest(
        nodes: &[GpuNode],
        root: usize,
        o: Vec3,
        d: Vec3,
        retest: bool,
        counts: &mut Counts,
        mut test: impl FnMut(u32, f32) -> Option<f32>,
    ) -> Option<f32> {
        counts.rays += 1;
        let inv_d = safe_inverse(d);
        let (t_min, mut t_max) = (0.0f32, f32::INFINITY);
        let mut best = None;
        counts.box_tests += 1;
        if hit_box(&nodes[root], o, inv_d, t_min, t_max) == f32::INFINITY {
            return None;
        }
        let mut stack = vec![root as u32];
        while let Some(i) = stack.pop() {
            let n = nodes[i as usize];
            counts.nodes += 1;
            if retest {
                counts.box_tests += 1;
                if hit_box(&n, o, inv_d, t_min, t_max) == f32::INFINITY {
                    continue;
                }
            }
            if n.count > 0 {
                for k in n.a..n.a + n.count {
                    counts.prims += 1;
                    if let Some(t) = test(k, t_max) {
                        best = Some(t);
                        t_max = t;
                    }
                }
                continue;
            }
            counts.box_tests += 2;
            let ta = hit_box(&nodes[n.a as usize], o, inv_d, t_min, t_max);
            let tb = hit_box(&nodes[n.a as usize + 1], o, inv_d, t_min, t_max);
            let (near, far) = if ta <= tb {
                ((ta, n.a), (tb, n.a + 1))
            } else {
                ((tb, n.a + 1), (ta, n.a))
            };
            for (t, c) in [far, near] {
                if t != f32::INFINITY {
                    stack.push(c);
                }
            }
        }
        best
    }

    /// path.wgsl's `hit_triangle` (Moller-Trumbore, both faces): the hit distance in
    /// [0, t_max].
    pub fn hit_triangle(v: [Vec3; 3], o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 {
            return None;
        }
        let inv = 1.0 / det;
        let s = o - v[0];
        let b1 = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&b1) {
            return None;
        }
        let q = s.cross(e1);
        let b2 = d.dot(q) * inv;
        if !(b2 >= 0.0 && b1 + b2 <= 1.0) {
            return None;
        }
        let t = e2.dot(q) * inv;
        (t >= 0.0 && t <= t_max).then_some(t)
    }

    /// Checks the tree from `root` over primitives `first .. first + count` of the
    /// positions its leaves name: every node's children inside it and after it, every
    /// position in exactly one leaf, inside that leaf's box (`prim_box(position)`), no more
    /// levels than the kernel's stack. Returns the levels.
    pub fn check_tree(
        nodes: &[GpuNode],
        root: usize,
        first: u32,
        count: u32,
        prim_box: impl Fn(u32) -> (Vec3, Vec3),
    ) -> usize {
        let inside =
            |n: &GpuNode, lo: Vec3, hi: Vec3| Vec3::from(n.lo).cmple(lo).all() && Vec3::from(n.hi).cmpge(hi).all();
        let mut seen = vec![0u32; count as usize];
        let mut work = vec![(root, 1usize)];
        let mut levels = 0;
        while let Some((i, level)) = work.pop() {
            levels = levels.max(level);
            let n = &nodes[i];
            assert!(Vec3::from(n.lo).cmple(Vec3::from(n.hi)).all(), "node {i}: an empty box");
            if n.count > 0 {
                for p in n.a..n.a + n.count {
                    assert!(
                        p >= first && p < first + count,
                        "node {i}: position {p} outside its tree's"
                    );
                    seen[(p - first) as usize] += 1;
                    let (lo, hi) = prim_box(p);
                    assert!(inside(n, lo, hi), "leaf {i} does not contain primitive {p}");
                }
                continue;
            }
            let c = n.a as usize;
            assert!(
                c > i && c + 1 < nodes.len(),
                "node {i}: children {c}, {} after it",
                c + 1
            );
            for c in [c, c + 1] {
                assert!(
                    inside(n, nodes[c].lo.into(), nodes[c].hi.into()),
                    "node {i} does not contain child {c}"
                );
                work.push((c, level + 1));
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "every primitive in exactly one leaf");
        assert!(levels <= super::STACK, "{levels} levels");
        levels
    }
}

#[cfg(test)]
mod tests {
    use super::emulate::{check_tree, closest, hit_triangle, Counts};
    use super::*;
    use glint_core::accel::BvhStats;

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
        for min_split in [1, 4] {
            let t = build(&boxes, min_split, &[]).expect("shallow enough");
            check_tree(&t.nodes, 0, 0, boxes.len() as u32, |p| {
                boxes[t.order[p as usize] as usize]
            });
        }
    }

    #[test]
    fn coincident_primitives_make_one_leaf() {
        let boxes = vec![(Vec3::ZERO, Vec3::ONE); 9];
        let t = build(&boxes, 1, &[]).expect("one leaf");
        assert_eq!(t.nodes.len(), 1);
        assert_eq!(t.nodes[0].count, 9);
    }

    #[test]
    fn the_nodes_are_the_cores() {
        let boxes = unit_boxes(300);
        let alone: Vec<bool> = (0..300).map(|i| i % 5 == 0).collect();
        let t = build(&boxes, 1, &alone).expect("shallow enough");
        let core = Bvh::build_with(&boxes, PARALLEL_THRESHOLD, 1, &alone);
        assert_eq!(t.nodes.len(), core.nodes().len());
        assert!(t.nodes.iter().zip(core.nodes()).all(|(g, c)| *g == GpuNode::from(c)));
        assert_eq!(t.order, core.indices());
        assert_eq!(
            depth(&t.nodes),
            core.stats().max_depth + 1,
            "levels = the core's leaf depth + 1"
        );
    }

    #[test]
    fn the_kernels_stack_holds_the_deepest_core_tree() {
        let wgsl = crate::kernel::KERNEL_WGSL;
        let line = wgsl
            .lines()
            .find(|l| l.trim_start().starts_with("const STACK: u32 ="))
            .expect("path.wgsl declares STACK");
        assert_eq!(line.trim(), format!("const STACK: u32 = {STACK}u;"));
        // A chain of 70 levels (each interior node's right child a leaf), deeper than any
        // tree of the core's builder, which stops splitting at MAX_DEPTH.
        let mut chain = Vec::new();
        for level in 0..69u32 {
            let a = 2 * level + 1;
            chain.push(GpuNode {
                lo: [0.0; 3],
                a,
                hi: [1.0; 3],
                count: 0,
            });
            if level > 0 {
                chain.push(GpuNode {
                    lo: [0.0; 3],
                    a: level,
                    hi: [1.0; 3],
                    count: 1,
                });
            }
        }
        chain.push(GpuNode {
            lo: [0.0; 3],
            a: 0,
            hi: [1.0; 3],
            count: 1,
        });
        chain.push(GpuNode {
            lo: [0.0; 3],
            a: 69,
            hi: [1.0; 3],
            count: 1,
        });
        assert_eq!(depth(&chain), 70);
        assert_eq!(
            TooDeep { levels: 70 }.to_string(),
            "a tree of 70 levels, deeper than the kernel's traversal stack (65 levels)"
        );
    }

    fn stats(t: &Tree) -> BvhStats {
        let nodes: Vec<BvhNode> = t
            .nodes
            .iter()
            .map(|n| BvhNode {
                min: n.lo,
                left_first: n.a,
                max: n.hi,
                count: n.count,
            })
            .collect();
        BvhStats::of_nodes(&nodes, t.order.len())
    }

    /// A closed, bumpy sphere of `2 * n * n` triangles: a mesh with triangles of many sizes.
    fn bumpy_sphere(n: usize) -> Vec<[Vec3; 3]> {
        let p = |i: usize, j: usize| {
            let (th, ph) = (
                std::f32::consts::PI * i as f32 / n as f32,
                std::f32::consts::TAU * j as f32 / n as f32,
            );
            let r = 1.0 + 0.3 * (3.0 * th).sin() * (5.0 * ph).cos();
            r * Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin())
        };
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
        tris
    }

    fn boxes_of(tris: &[[Vec3; 3]]) -> Vec<(Vec3, Vec3)> {
        tris.iter()
            .map(|t| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])))
            .collect()
    }

    /// A 64x64 camera looking at the tree's root box from the front, a little above.
    fn camera_at(t: &Tree) -> glint_core::camera::Camera {
        let (lo, hi) = (Vec3::from(t.nodes[0].lo), Vec3::from(t.nodes[0].hi));
        let (c, r) = (0.5 * (lo + hi), 0.5 * (hi - lo).length());
        let eye = c + Vec3::new(0.3, 0.2, 1.0).normalize() * 3.0 * r;
        glint_core::camera::Camera::new(eye, c, Vec3::Y, 40.0, 64, 64).expect("a camera")
    }

    /// Camera rays at the mesh from the front, 64x64, and rays from random points of its
    /// box in random directions (as bounces would be).
    fn visits(t: &Tree, tris: &[[Vec3; 3]]) -> (Counts, Counts) {
        let (lo, hi) = (Vec3::from(t.nodes[0].lo), Vec3::from(t.nodes[0].hi));
        let cam = camera_at(t);
        let test =
            |o: Vec3, d: Vec3| move |p: u32, t_max: f32| hit_triangle(tris[t.order[p as usize] as usize], o, d, t_max);
        let mut primary = Counts::default();
        for y in 0..64 {
            for x in 0..64 {
                let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
                closest(
                    &t.nodes,
                    0,
                    ray.origin,
                    ray.dir,
                    false,
                    &mut primary,
                    test(ray.origin, ray.dir),
                );
            }
        }
        let mut rng = glint_core::sampling::Rng::new(7, 3);
        let mut random = Counts::default();
        for _ in 0..4096 {
            let o = lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let d = glint_core::sampling::sample_sphere([rng.next_f32(), rng.next_f32()]);
            closest(&t.nodes, 0, o, d, false, &mut random, test(o, d));
        }
        (primary, random)
    }

    #[test]
    fn the_sah_tree_costs_less_than_the_former_median_split() {
        // The former builder (median split of the centroids on their box's longest axis, 4
        // triangles a leaf, deleted when the kernel moved to the core's SAH tree) on this
        // mesh, measured with this test's visits() and stats() on it (commit 52a0065):
        // SAH cost 46.168, 4095 nodes, 12 levels; per camera ray 6.77 nodes, 13.23 box
        // tests, 2.61 triangle tests; per random ray 18.47 nodes, 34.38 box tests, 7.13
        // triangle tests.
        let tris = bumpy_sphere(64);
        let boxes = boxes_of(&tris);
        let t = build(&boxes, 1, &[]).expect("shallow enough");
        check_tree(&t.nodes, 0, 0, boxes.len() as u32, |p| {
            boxes[t.order[p as usize] as usize]
        });
        let s = stats(&t);
        let (primary, random) = visits(&t, &tris);
        let (p, r) = (primary.per_ray(), random.per_ray());
        eprintln!(
            "SAH cost {:.3}, {} nodes, {} levels; per camera ray {p:.2?}, per random ray {r:.2?} (nodes, box tests, triangles)",
            s.sah_cost,
            s.nodes,
            depth(&t.nodes)
        );
        // Measured: 35.340, 8669 nodes, 17 levels; (6.43, 12.87, 0.99) and (17.48, 33.22, 2.77).
        assert!(s.sah_cost <= 46.168 * 0.8, "SAH cost {}", s.sah_cost);
        assert!(p.0 <= 6.77 && p.2 <= 2.61 * 0.5, "camera rays: {p:?}");
        assert!(r.0 <= 18.47 && r.2 <= 7.13 * 0.5, "random rays: {r:?}");
        // Every camera ray finds the same hit as a test of every triangle.
        let cam = camera_at(&t);
        for (x, y) in [(32, 32), (20, 40), (45, 25), (10, 10)] {
            let ray = cam.ray(x as f32 + 0.5, y as f32 + 0.5);
            let walked = closest(
                &t.nodes,
                0,
                ray.origin,
                ray.dir,
                false,
                &mut Counts::default(),
                |p, t_max| hit_triangle(tris[t.order[p as usize] as usize], ray.origin, ray.dir, t_max),
            );
            let brute = tris
                .iter()
                .filter_map(|&v| hit_triangle(v, ray.origin, ray.dir, f32::INFINITY))
                .min_by(f32::total_cmp);
            assert_eq!(walked, brute, "pixel ({x}, {y})");
        }
    }
}
