//! Indexed triangle meshes with their own BVH (the bottom level of the two-level tree:
//! a mesh placed many times by [`crate::geometry::shape::Instance`] shares one copy of this).

use crate::accel::build::BuildInput;
use crate::accel::{Bvh, NoCount, TraversalCounter};
use crate::geometry::ray::Ray;
use crate::geometry::shape::{PrimHit, SurfaceHit};
use crate::geometry::triangle::{intersect_tri4_sided, ShearedRay, Tri4};
use glam::{Vec2, Vec3};

/// What [`Mesh::new`] kept and skipped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshReport {
    pub triangles_in: usize,
    pub triangles_kept: usize,
    /// Zero-area triangles (collinear or repeated vertices): they can never be hit.
    pub degenerate: usize,
    /// Triangles with a NaN or infinite vertex.
    pub non_finite: usize,
    /// Triangles that name a vertex that does not exist.
    pub bad_index: usize,
}

impl MeshReport {
    pub fn skipped(&self) -> usize {
        self.degenerate + self.non_finite + self.bad_index
    }
}

impl std::fmt::Display for MeshReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} of {} triangles kept", self.triangles_kept, self.triangles_in)?;
        if self.skipped() > 0 {
            write!(
                f,
                "; skipped {} degenerate (zero area), {} with NaN or infinite vertices, {} with vertex indices out of range",
                self.degenerate, self.non_finite, self.bad_index
            )?;
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// Per-vertex normals or uvs must have one entry per vertex.
    AttributeCount {
        attribute: &'static str,
        expected: usize,
        got: usize,
    },
    /// More than 2^32 - 2 vertices or triangles.
    TooLarge,
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshError::AttributeCount {
                attribute,
                expected,
                got,
            } => {
                write!(
                    f,
                    "the mesh has {expected} vertices but {got} {attribute}; expected one per vertex"
                )
            }
            MeshError::TooLarge => write!(f, "the mesh has more than 4294967294 vertices or triangles"),
        }
    }
}

impl std::error::Error for MeshError {}

/// A triangle mesh. For speed the triangles are stored in BVH leaf order, four to a block
/// ([`Tri4`]: one SIMD test per block), each leaf of the tree pointing at its blocks; hits
/// report the triangle's index in the input. Vertex indices are kept only when there are
/// per-vertex normals or uvs to interpolate.
#[derive(Clone)]
pub struct Mesh {
    blocks: Vec<Tri4>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    /// Per-vertex colours (multiplying the base colour), or empty.
    colors: Vec<Vec3>,
    /// Input triangles (vertex indices, input order), when normals, uvs or colours need them.
    triangles: Vec<[u32; 3]>,
    vertex_count: usize,
    triangle_count: usize,
    bvh: Bvh,
    bounds: Option<(Vec3, Vec3)>,
    report: MeshReport,
    /// Rays pass through the back of every triangle (glTF's single-sided materials).
    cull_back_faces: bool,
}

impl std::fmt::Debug for Mesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mesh")
            .field("vertices", &self.vertex_count)
            .field("triangles", &self.triangle_count)
            .field("smooth", &!self.normals.is_empty())
            .finish()
    }
}

impl PartialEq for Mesh {
    fn eq(&self, other: &Mesh) -> bool {
        std::ptr::eq(self, other)
    }
}

impl Mesh {
    /// Builds a mesh and its BVH. Triangles that can never be hit (zero area, NaN or
    /// infinite vertices, indices out of range) are skipped and counted in the report,
    /// never a panic. Normals (smooth shading) and uvs are optional, one per vertex;
    /// normals need not be unit length, and invalid ones fall back to the face normal.
    pub fn new(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
    ) -> Result<(Mesh, MeshReport), MeshError> {
        Mesh::with_colors(positions, triangles, normals, uvs, None)
    }

    /// [`Mesh::new`] with per-vertex colours too (one per vertex), interpolated into
    /// [`SurfaceHit::color`].
    pub fn with_colors(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        colors: Option<Vec<Vec3>>,
    ) -> Result<(Mesh, MeshReport), MeshError> {
        Mesh::build(positions, triangles, normals, uvs, colors, None)
    }

    /// A deforming mesh (morphed or skinned) at one instant: which triangles are kept is
    /// decided from the `rest` positions (its undeformed vertices, one per vertex), never
    /// from `positions`, so that the mesh has the same triangles, in the same order and
    /// with the same ids, at every time (motion blur interpolates them by index). A
    /// triangle that collapses to zero area at this time is kept: the intersection test
    /// never hits it. A vertex that is not finite at this time takes its rest position.
    pub fn deformed(
        rest: &[Vec3],
        mut positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        colors: Option<Vec<Vec3>>,
    ) -> Result<(Mesh, MeshReport), MeshError> {
        if rest.len() != positions.len() {
            return Err(MeshError::AttributeCount {
                attribute: "rest positions",
                expected: positions.len(),
                got: rest.len(),
            });
        }
        for (p, r) in positions.iter_mut().zip(rest) {
            if !p.is_finite() {
                *p = *r;
            }
        }
        Mesh::build(positions, triangles, normals, uvs, colors, Some(rest))
    }

    /// [`Mesh::with_colors`], the kept triangles decided from `rest` where given.
    fn build(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
        colors: Option<Vec<Vec3>>,
        rest: Option<&[Vec3]>,
    ) -> Result<(Mesh, MeshReport), MeshError> {
        if positions.len() >= u32::MAX as usize || triangles.len() >= u32::MAX as usize {
            return Err(MeshError::TooLarge);
        }
        let normals = normals.unwrap_or_default();
        let uvs = uvs.unwrap_or_default();
        let colors = colors.unwrap_or_default();
        for (attribute, got) in [
            ("normals", normals.len()),
            ("uvs", uvs.len()),
            ("colours", colors.len()),
        ] {
            if got != 0 && got != positions.len() {
                return Err(MeshError::AttributeCount {
                    attribute,
                    expected: positions.len(),
                    got,
                });
            }
        }
        let mut report = MeshReport {
            triangles_in: triangles.len(),
            ..MeshReport::default()
        };
        // The boxes go straight to the builder (no array of their own), each under its input
        // triangle's index, so that no array maps kept boxes back to triangles (the builder
        // takes indices below 2^30, as it took at most 2^30 boxes before), and their union is
        // folded here in input order, as a reduction over them would.
        let mut boxes = BuildInput::with_capacity(triangles.len());
        let mut bounds: Option<(Vec3, Vec3)> = None;
        let judged = rest.unwrap_or(&positions);
        for (i, tri) in triangles.iter().enumerate() {
            let [Some(a), Some(b), Some(c)] = tri.map(|k| judged.get(k as usize).copied()) else {
                report.bad_index += 1;
                continue;
            };
            let v = [a, b, c];
            if !v.iter().all(|p| p.is_finite()) {
                report.non_finite += 1;
                continue;
            }
            let n = (v[1] - v[0]).cross(v[2] - v[0]);
            if n.length_squared() <= 0.0 || !n.is_finite() {
                report.degenerate += 1;
                continue;
            }
            // The box of the triangle where it is now (`v` itself for a still mesh).
            let v = if rest.is_some() {
                tri.map(|k| positions[k as usize])
            } else {
                v
            };
            let (lo, hi) = (v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]));
            boxes.push_indexed(lo, hi, i as u32, false);
            bounds = Some(match bounds {
                None => (lo, hi),
                Some((a, b)) => (a.min(lo), b.max(hi)),
            });
        }
        let kept = boxes.len();
        report.triangles_kept = kept;
        let mut bvh = Bvh::build_input(boxes);
        bvh.drop_binary_nodes();
        // For each position of the tree's order, its input triangle.
        let order = bvh.take_indices();
        // Pack each leaf's triangles into blocks of four, and point the leaf at its blocks.
        // Exactly as many blocks as the leaves need, so that no shrinking copies them.
        let mut block_count = 0;
        bvh.wide()
            .for_each_leaf(|_, count| block_count += count.div_ceil(4) as usize);
        let mut blocks: Vec<Tri4> = crate::accel::huge::vec_with_capacity(block_count);
        bvh.wide_mut().remap_leaves(|first, count| {
            let start = blocks.len() as u32;
            for chunk in (first..first + count).step_by(4) {
                // Filled in place: no 160-byte block copied per push.
                blocks.push(Tri4::EMPTY);
                let block = blocks.last_mut().expect("just pushed");
                for (lane, pos) in (chunk..(chunk + 4).min(first + count)).enumerate() {
                    let id = order[pos as usize];
                    block.set(lane, triangles[id as usize].map(|k| positions[k as usize]), id);
                }
            }
            (start, blocks.len() as u32 - start)
        });
        debug_assert_eq!(blocks.len(), block_count);
        let per_vertex = !normals.is_empty() || !uvs.is_empty() || !colors.is_empty();
        let mesh = Mesh {
            blocks,
            normals,
            uvs,
            colors,
            triangles: if per_vertex { triangles } else { Vec::new() },
            vertex_count: positions.len(),
            triangle_count: kept,
            bvh,
            bounds,
            report,
            cull_back_faces: false,
        };
        Ok((mesh, report))
    }

    /// Triangles kept (the input's, less the skipped ones).
    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    pub fn report(&self) -> MeshReport {
        self.report
    }

    pub fn has_normals(&self) -> bool {
        !self.normals.is_empty()
    }

    pub fn has_colors(&self) -> bool {
        !self.colors.is_empty()
    }

    /// Bounds of the kept triangles; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.bounds
    }

    /// Heap memory of the mesh and its BVH, in bytes.
    pub fn bytes(&self) -> usize {
        self.blocks.capacity() * std::mem::size_of::<Tri4>()
            + self.normals.capacity() * 12
            + self.uvs.capacity() * 8
            + self.colors.capacity() * 12
            + self.triangles.capacity() * 12
            + self.bvh.bytes()
    }

    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// Makes the back of every triangle invisible to every ray (closest hits and shadow
    /// rays alike): the front is the side from which the vertices run counter-clockwise,
    /// the side the normal `(v1 - v0) x (v2 - v0)` points to, as in glTF.
    pub fn set_cull_back_faces(&mut self, cull: bool) {
        self.cull_back_faces = cull;
    }

    pub fn culls_back_faces(&self) -> bool {
        self.cull_back_faces
    }

    /// The nearest triangle hit in [t_min, t_max], in the mesh's own space.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<PrimHit> {
        self.intersect_counted(ray, t_min, t_max, &mut NoCount)
    }

    #[inline]
    pub fn intersect_counted<C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> Option<PrimHit> {
        // One test per ray and mesh: the traversal itself is compiled for each case.
        if self.cull_back_faces {
            self.closest::<true, C>(ray, t_min, t_max, counter)
        } else {
            self.closest::<false, C>(ray, t_min, t_max, counter)
        }
    }

    #[inline]
    fn closest<const CULL_BACK: bool, C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> Option<PrimHit> {
        let sheared = ShearedRay::new(ray);
        let mut best: Option<PrimHit> = None;
        let visit = |first: u32, count: u32, t_best: &mut f32, counter: &mut C| {
            for b in first..first + count {
                let block = &self.blocks[b as usize];
                for &id in &block.id {
                    if id != u32::MAX {
                        counter.prim();
                    }
                }
                if let Some((lane, h)) = intersect_tri4_sided::<CULL_BACK>(&sheared, block, t_min, *t_best) {
                    *t_best = h.t;
                    best = Some(PrimHit {
                        t: h.t,
                        prim: b * 4 + lane as u32,
                        b1: h.b1,
                        b2: h.b2,
                    });
                }
            }
            false
        };
        if self.is_one_leaf() {
            self.bvh.wide().traverse_leaves(ray, t_min, t_max, counter, visit);
        } else {
            self.bvh.traverse_leaves(ray, t_min, t_max, counter, visit);
        }
        best
    }

    /// Whether the mesh's tree is a single leaf (small meshes, see
    /// [`crate::accel::SMALL_TREE_PRIMS`]). Such a mesh skips the test of its own box: rays
    /// reach a mesh through the scene's tree, which has tested that box already (or through
    /// the naive loop, where at most a few blocks cost about what the box test would save).
    /// Skipping a box test never changes a hit; only the blocks decide.
    #[inline]
    fn is_one_leaf(&self) -> bool {
        self.bvh.wide().nodes().is_empty()
    }

    /// Whether any triangle is hit in [t_min, t_max].
    #[inline]
    pub fn occluded<C: TraversalCounter>(&self, ray: &Ray, t_min: f32, t_max: f32, counter: &mut C) -> bool {
        if self.cull_back_faces {
            self.any_hit::<true, C>(ray, t_min, t_max, counter)
        } else {
            self.any_hit::<false, C>(ray, t_min, t_max, counter)
        }
    }

    #[inline]
    fn any_hit<const CULL_BACK: bool, C: TraversalCounter>(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        counter: &mut C,
    ) -> bool {
        let sheared = ShearedRay::new(ray);
        let visit = |first: u32, count: u32, _: &mut f32, counter: &mut C| {
            (first..first + count).any(|b| {
                counter.prim();
                intersect_tri4_sided::<CULL_BACK>(&sheared, &self.blocks[b as usize], t_min, t_max).is_some()
            })
        };
        if self.is_one_leaf() {
            self.bvh.wide().traverse_leaves_any(ray, t_min, t_max, counter, visit)
        } else {
            self.bvh.traverse_leaves_any(ray, t_min, t_max, counter, visit)
        }
    }

    /// The full surface description of a hit found by [`Mesh::intersect_t`].
    /// The kept triangles as unindexed data, three corners per triangle in input order:
    /// positions, and the corners' normals and uvs when the mesh has them (for writing the
    /// mesh to a file).
    pub fn corners(&self) -> (Vec<Vec3>, Option<Vec<Vec3>>, Option<Vec<Vec2>>) {
        let mut tris: Vec<(u32, [Vec3; 3])> = Vec::with_capacity(self.triangle_count);
        for b in &self.blocks {
            for l in 0..4 {
                if b.id[l] != u32::MAX {
                    tris.push((b.id[l], b.vertices(l)));
                }
            }
        }
        tris.sort_by_key(|t| t.0);
        let positions = tris.iter().flat_map(|t| t.1).collect();
        let per_corner = |data: &[Vec3]| -> Vec<Vec3> {
            tris.iter()
                .flat_map(|(id, _)| self.triangles[*id as usize].map(|i| data[i as usize]))
                .collect()
        };
        let normals = (!self.normals.is_empty()).then(|| per_corner(&self.normals));
        let uvs = (!self.uvs.is_empty()).then(|| {
            tris.iter()
                .flat_map(|(id, _)| self.triangles[*id as usize].map(|i| self.uvs[i as usize]))
                .collect()
        });
        (positions, normals, uvs)
    }

    /// Every kept triangle's vertices (in the mesh's space), in BVH leaf order.
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.blocks
            .iter()
            .flat_map(|b| (0..4).filter(|&l| b.id[l] != u32::MAX).map(move |l| b.vertices(l)))
    }

    /// Every kept triangle's corner uvs, in the order of [`Mesh::triangles`]: the hit's uv
    /// at barycentrics (b1, b2) is `(1 - b1 - b2) * t[0] + b1 * t[1] + b2 * t[2]` (without
    /// per-vertex uvs, the barycentrics themselves, as [`Mesh::surface`] reports).
    pub fn triangle_uvs(&self) -> impl Iterator<Item = [Vec2; 3]> + '_ {
        self.blocks.iter().flat_map(move |b| {
            (0..4)
                .filter(|&l| b.id[l] != u32::MAX)
                .map(move |l| match self.triangles.get(b.id[l] as usize) {
                    Some(t) if !self.uvs.is_empty() => t.map(|i| self.uvs[i as usize]),
                    _ => [Vec2::ZERO, Vec2::X, Vec2::Y],
                })
        })
    }

    /// The input triangle index of a hit found by [`Mesh::intersect_t`] (what
    /// [`Mesh::surface`] reports as `prim`).
    #[inline]
    pub fn prim_index(&self, hit: &PrimHit) -> u32 {
        self.blocks[(hit.prim / 4) as usize].id[(hit.prim % 4) as usize]
    }

    pub fn surface(&self, hit: &PrimHit) -> SurfaceHit {
        let block = &self.blocks[(hit.prim / 4) as usize];
        let lane = (hit.prim % 4) as usize;
        self.triangle(block.vertices(lane), block.id[lane]).surface(hit)
    }

    /// Triangle `id` (vertices `v`) with its per-vertex attributes.
    fn triangle(&self, v: [Vec3; 3], id: u32) -> TriangleData {
        let [a, b, c] = self.triangles.get(id as usize).copied().unwrap_or([0; 3]);
        let (a, b, c) = (a as usize, b as usize, c as usize);
        let pick = |d: &[Vec3]| (!d.is_empty()).then(|| [d[a], d[b], d[c]]);
        TriangleData {
            id,
            v,
            n: pick(&self.normals),
            uv: (!self.uvs.is_empty()).then(|| [self.uvs[a], self.uvs[b], self.uvs[c]]),
            color: pick(&self.colors),
        }
    }

    /// Whether `other` holds the same triangles, attributes and flags (a mesh loaded twice
    /// from one file is; what [`PartialEq`], by identity, does not see).
    pub fn same_geometry(&self, other: &Mesh) -> bool {
        self.triangle_count == other.triangle_count
            && self.cull_back_faces == other.cull_back_faces
            && self.blocks == other.blocks
            && self.normals == other.normals
            && self.uvs == other.uvs
            && self.colors == other.colors
            && self.triangles == other.triangles
    }

    /// Every kept triangle with its attributes, by input index (what a deforming mesh
    /// interpolates between keys: [`crate::geometry::motion`]).
    pub fn triangle_data(&self) -> Vec<TriangleData> {
        let mut out: Vec<TriangleData> = Vec::with_capacity(self.triangle_count);
        for b in &self.blocks {
            for l in 0..4 {
                if b.id[l] != u32::MAX {
                    out.push(self.triangle(b.vertices(l), b.id[l]));
                }
            }
        }
        out.sort_by_key(|t| t.id);
        out
    }
}

/// One triangle and its per-vertex attributes (normals, uvs, colours where the mesh has
/// them): what a hit on it is shaded from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TriangleData {
    /// The input triangle index.
    pub id: u32,
    pub v: [Vec3; 3],
    pub n: Option<[Vec3; 3]>,
    pub uv: Option<[Vec2; 3]>,
    pub color: Option<[Vec3; 3]>,
}

impl TriangleData {
    /// The surface at the hit's barycentrics.
    pub fn surface(&self, hit: &PrimHit) -> SurfaceHit {
        let [v0, v1, v2] = self.v;
        let id = self.id;
        let b0 = 1.0 - hit.b1 - hit.b2;
        // The point from barycentrics lies on the triangle up to rounding of the vertices,
        // whatever the ray's origin: the same re-projection the other shapes do.
        let point = b0 * v0 + hit.b1 * v1 + hit.b2 * v2;
        let normal = (v1 - v0).cross(v2 - v0).normalize();
        let (shading_normal, shading_point) = if let Some([na, nb, nc]) = self.n {
            let n = b0 * na + hit.b1 * nb + hit.b2 * nc;
            // Lift the point onto the vertices' tangent planes where it lies below them,
            // blended by the barycentrics (Hanika 2021).
            let lift = |v: Vec3, vn: Vec3| {
                let vn = vn.try_normalize().unwrap_or(normal);
                -(point - v).dot(vn).min(0.0) * vn
            };
            let lifted = point + b0 * lift(v0, na) + hit.b1 * lift(v1, nb) + hit.b2 * lift(v2, nc);
            let lifted = if lifted.is_finite() { lifted } else { point };
            (n.try_normalize().filter(|n| n.is_finite()).unwrap_or(normal), lifted)
        } else {
            (normal, point)
        };
        let (uv, dpdu, dpdv) = if let Some([ta, tb, tc]) = self.uv {
            // Solve [e1 e2] = [dpdu dpdv] [duv1 duv2] for the triangle's uv gradient.
            let (e1, e2, d1, d2) = (v1 - v0, v2 - v0, tb - ta, tc - ta);
            let det = d1.x * d2.y - d1.y * d2.x;
            let (dpdu, dpdv) = if det.abs() > 1e-20 && det.is_finite() {
                ((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det)
            } else {
                (Vec3::ZERO, Vec3::ZERO)
            };
            (b0 * ta + hit.b1 * tb + hit.b2 * tc, dpdu, dpdv)
        } else {
            (Vec2::new(hit.b1, hit.b2), Vec3::ZERO, Vec3::ZERO)
        };
        let color = match self.color {
            Some([ca, cb, cc]) => b0 * ca + hit.b1 * cb + hit.b2 * cc,
            None => Vec3::ONE,
        };
        SurfaceHit {
            t: hit.t,
            point,
            normal,
            shading_normal,
            uv,
            prim: id,
            shading_point,
            dpdu,
            dpdv,
            color,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_mesh() -> Mesh {
        // Two triangles making the unit square in z = 0, normal +z.
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]], None, None).unwrap().0
    }

    #[test]
    fn uv_gradient_of_a_stretched_mapping() {
        // The square [0, 2] x [0, 3] mapped to uv [0, 1]^2: dP/du = (2, 0, 0), dP/dv = (0, 3, 0).
        let p = vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 3.0, 0.0),
            Vec3::new(0.0, 3.0, 0.0),
        ];
        let uv = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let (m, _) = Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]], None, Some(uv)).unwrap();
        for (x, y) in [(1.5, 0.5), (0.3, 2.5)] {
            let ray = Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z);
            let h = m.intersect_t(&ray, 0.0, f32::INFINITY).unwrap();
            let s = m.surface(&h);
            assert!((s.dpdu - Vec3::new(2.0, 0.0, 0.0)).length() < 1e-5, "{}", s.dpdu);
            assert!((s.dpdv - Vec3::new(0.0, 3.0, 0.0)).length() < 1e-5, "{}", s.dpdv);
            assert!((s.uv - Vec2::new(x / 2.0, y / 3.0)).length() < 1e-5);
        }
    }

    #[test]
    fn hits_report_input_triangle_index_and_normal() {
        let m = quad_mesh();
        let ray = Ray::new(Vec3::new(0.2, 0.7, 1.0), -Vec3::Z);
        let h = m.intersect_t(&ray, 0.0, f32::INFINITY).unwrap();
        let s = m.surface(&h);
        assert_eq!(s.prim, 1, "the point (0.2, 0.7) is in the second triangle");
        assert!((s.t - 1.0).abs() < 1e-6);
        assert!((s.point - Vec3::new(0.2, 0.7, 0.0)).length() < 1e-6);
        assert!((s.normal - Vec3::Z).length() < 1e-6);
        assert_eq!(s.normal, s.shading_normal);
        let h = m
            .intersect_t(&Ray::new(Vec3::new(0.7, 0.2, 1.0), -Vec3::Z), 0.0, f32::INFINITY)
            .unwrap();
        assert_eq!(m.surface(&h).prim, 0);
        assert!(m
            .intersect_t(&Ray::new(Vec3::new(1.2, 0.2, 1.0), -Vec3::Z), 0.0, f32::INFINITY)
            .is_none());
        assert!(m.occluded(&ray, 0.0, 2.0, &mut NoCount));
        assert!(!m.occluded(&ray, 0.0, 0.5, &mut NoCount));
    }

    #[test]
    fn culled_back_faces_let_every_ray_through() {
        // Two parallel unit squares facing +z, at z = 0 and z = -1.
        let mut p: Vec<Vec3> = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        p.extend(p.clone().iter().map(|v| *v - Vec3::Z));
        let tris = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
        let (mut m, _) = Mesh::new(p, tris, None, None).unwrap();
        let down = Ray::new(Vec3::new(0.3, 0.6, 1.0), -Vec3::Z);
        let up = Ray::new(Vec3::new(0.3, 0.6, -2.0), Vec3::Z);
        assert!(!m.culls_back_faces());
        assert_eq!(m.intersect_t(&up, 0.0, f32::INFINITY).map(|h| h.t), Some(1.0));
        m.set_cull_back_faces(true);
        // From the front, the first square as before; from behind, nothing at all.
        assert_eq!(m.intersect_t(&down, 0.0, f32::INFINITY).map(|h| h.t), Some(1.0));
        assert_eq!(m.intersect_t(&down, 1.5, f32::INFINITY).map(|h| h.t), Some(2.0));
        assert!(m.intersect_t(&up, 0.0, f32::INFINITY).is_none());
        assert!(!m.occluded(&up, 0.0, f32::INFINITY, &mut NoCount));
        assert!(m.occluded(&down, 0.0, f32::INFINITY, &mut NoCount));
    }

    #[test]
    fn vertex_colours_are_interpolated() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let c = vec![Vec3::X, Vec3::Y, Vec3::Z];
        let (m, _) = Mesh::with_colors(p.clone(), vec![[0, 1, 2]], None, None, Some(c)).unwrap();
        assert!(m.has_colors());
        let h = m
            .intersect_t(&Ray::new(Vec3::new(0.5, 0.25, 1.0), -Vec3::Z), 0.0, f32::INFINITY)
            .unwrap();
        assert!((m.surface(&h).color - Vec3::new(0.25, 0.5, 0.25)).length() < 1e-6);
        let (plain, _) = Mesh::new(p.clone(), vec![[0, 1, 2]], None, None).unwrap();
        assert_eq!(plain.surface(&h).color, Vec3::ONE);
        let e = Mesh::with_colors(p, vec![[0, 1, 2]], None, None, Some(vec![Vec3::ONE])).unwrap_err();
        assert!(e.to_string().contains("3 vertices but 1 colours"), "{e}");
    }

    #[test]
    fn smooth_normals_are_interpolated() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let n = vec![Vec3::new(-1.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::Z * 2.0];
        let (m, _) = Mesh::new(p, vec![[0, 1, 2]], Some(n), None).unwrap();
        assert!(m.has_normals());
        // Halfway along the edge v0-v1 the interpolated normal is straight up.
        let h = m
            .intersect_t(&Ray::new(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z), 0.0, f32::INFINITY)
            .unwrap();
        let s = m.surface(&h);
        assert!((s.shading_normal - Vec3::Z).length() < 1e-5, "{}", s.shading_normal);
        // Near v0 it leans towards -x, while the geometric normal stays +z.
        let h = m
            .intersect_t(&Ray::new(Vec3::new(0.05, 0.05, 1.0), -Vec3::Z), 0.0, f32::INFINITY)
            .unwrap();
        let s = m.surface(&h);
        assert!(s.shading_normal.x < -0.3);
        assert!((s.normal - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn a_deformed_mesh_keeps_the_triangles_of_its_rest_pose() {
        let rest = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::X * 2.0];
        // Triangle 1 is degenerate at rest, triangle 0 collapses at this time.
        let tris = vec![[0, 1, 2], [0, 1, 3], [1, 3, 2]];
        let now = vec![Vec3::ZERO, Vec3::X, Vec3::X * 3.0, Vec3::NAN];
        let (m, r) = Mesh::deformed(&rest, now, tris.clone(), None, None, None).unwrap();
        assert_eq!((r.triangles_kept, r.degenerate), (2, 1));
        assert_eq!(m.triangle_count(), 2);
        // The NaN vertex took its rest place; the collapsed triangle is there but never hit.
        let (corners, _, _) = m.corners();
        assert_eq!(corners[..3], [Vec3::ZERO, Vec3::X, Vec3::X * 3.0]);
        assert_eq!(corners[4], Vec3::X * 2.0);
        let down = Ray::new(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z);
        assert!(m.intersect_t(&down, 0.0, f32::INFINITY).is_none());
        let short = Mesh::deformed(&rest[..2], rest.clone(), tris, None, None, None);
        assert!(short.is_err());
    }

    #[test]
    fn degenerate_input_is_skipped_and_counted() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::X * 2.0, Vec3::NAN, Vec3::INFINITY];
        let tris = vec![[0, 1, 2], [0, 1, 3], [0, 1, 4], [5, 1, 2], [0, 1, 99], [2, 2, 2]];
        let (m, r) = Mesh::new(p, tris, None, None).unwrap();
        assert_eq!(
            r,
            MeshReport {
                triangles_in: 6,
                triangles_kept: 1,
                degenerate: 2,
                non_finite: 2,
                bad_index: 1
            }
        );
        assert_eq!(m.triangle_count(), 1);
        assert!(r.to_string().contains("skipped 2 degenerate"));
        let (empty, r) = Mesh::new(vec![], vec![], None, None).unwrap();
        assert_eq!(r.triangles_kept, 0);
        assert!(empty.bounds().is_none());
        assert!(empty
            .intersect_t(&Ray::new(Vec3::Z, -Vec3::Z), 0.0, f32::INFINITY)
            .is_none());
    }

    #[test]
    fn attribute_counts_are_checked() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let e = Mesh::new(p, vec![[0, 1, 2]], Some(vec![Vec3::Z]), None).unwrap_err();
        assert!(e.to_string().contains("3 vertices but 1 normals"), "{e}");
    }

    /// A closed tetrahedron-fan mesh: random rays from inside always hit (watertight through
    /// the BVH and the shared edges).
    #[test]
    fn closed_mesh_has_no_leaks() {
        // An octahedron.
        let p = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        let tris = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        let (m, _) = Mesh::new(p, tris, None, None).unwrap();
        let mut rng = crate::sampling::Rng::new(3, 3);
        for i in 0..20_000 {
            // Aim at vertices and edges often.
            let d = if i % 3 == 0 {
                crate::sampling::sample_sphere(rng.next_2d())
            } else {
                let a = [Vec3::X, Vec3::Y, Vec3::Z][i % 3];
                let b = [Vec3::Y, Vec3::Z, -Vec3::X][(i / 3) % 3];
                a.lerp(b, rng.next_f32())
            };
            let o = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.0;
            assert!(
                m.intersect_t(&Ray::new(o, d), 0.0, f32::INFINITY).is_some(),
                "ray {i} {d} leaked"
            );
        }
    }

    /// A mesh of at most `SMALL_TREE_PRIMS` triangles is one leaf, a larger one a tree; both
    /// find the nearest triangle a brute-force loop over the triangles finds.
    #[test]
    fn small_meshes_are_one_leaf_and_find_the_nearest_triangle() {
        let mut rng = crate::sampling::Rng::new(9, 4);
        for n in [
            1,
            5,
            12,
            crate::accel::SMALL_TREE_PRIMS,
            crate::accel::SMALL_TREE_PRIMS + 1,
            40,
        ] {
            let mut p = Vec::new();
            let mut tris = Vec::new();
            for k in 0..n as u32 {
                let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 4.0;
                for _ in 0..3 {
                    p.push(c + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5);
                }
                tris.push([3 * k, 3 * k + 1, 3 * k + 2]);
            }
            let (m, _) = Mesh::new(p.clone(), tris.clone(), None, None).unwrap();
            let stats = m.bvh().stats();
            if n <= crate::accel::SMALL_TREE_PRIMS {
                assert_eq!((stats.nodes, stats.leaves), (1, 1), "{n} triangles");
            } else {
                assert!(stats.leaves > 1, "{n} triangles: {stats:?}");
            }
            for _ in 0..2000 {
                let o = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 8.0 - 2.0;
                let ray = Ray::new(o, crate::sampling::sample_sphere(rng.next_2d()));
                let sheared = crate::geometry::triangle::ShearedRay::new(&ray);
                let brute = tris
                    .iter()
                    .filter_map(|t| {
                        let [a, b, c] = t.map(|i| p[i as usize]);
                        crate::geometry::triangle::intersect_triangle(&sheared, a, b, c, 0.0, f32::INFINITY)
                            .map(|h| h.t)
                    })
                    .fold(f32::INFINITY, f32::min);
                let found = m.intersect_t(&ray, 0.0, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
                assert_eq!(found, brute, "{n} triangles");
            }
        }
    }
}
