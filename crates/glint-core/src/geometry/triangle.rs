//! Watertight ray-triangle intersection (Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013).
//!
//! The ray is sheared so that it points along +z; the triangle's vertices are transformed
//! the same way and the hit test becomes a 2D edge-function test at the origin. Because
//! a shared edge gives exactly opposite edge functions in both triangles, a ray through an
//! edge or a vertex cannot slip between two triangles that share it ("watertight").

use crate::geometry::ray::Ray;
use glam::{DVec3, Vec3};

/// The per-ray part of the test, computed once per ray and reused for every triangle.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    pub origin: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    /// The origin's coordinates on axes kx, ky and kz: picked once per ray, because
    /// indexing a vector by a run-time axis costs a branch per use.
    o_k: [f32; 3],
    sx: f32,
    sy: f32,
    sz: f32,
}

impl ShearedRay {
    /// Written without branches on the direction (array lookups and selects): the axes of
    /// diffuse rays are random, and every mispredicted branch cost more than the lookups.
    #[inline]
    pub fn new(ray: &Ray) -> ShearedRay {
        let d = ray.dir.to_array();
        let o = ray.origin.to_array();
        let ad = ray.dir.abs();
        // The dominant axis: x over y on x > y, then it over z on > (ties go to the later axis).
        let x_over_y = ad.x > ad.y;
        let (first, first_abs) = if x_over_y { (0, ad.x) } else { (1, ad.y) };
        let kz = if first_abs > ad.z { first } else { 2 };
        // Keep the winding: swap kx and ky when the dominant axis points backwards.
        const NEXT: [[usize; 2]; 3] = [[1, 2], [2, 0], [0, 1]];
        let [a, b] = NEXT[kz];
        let back = d[kz] < 0.0;
        let (kx, ky) = if back { (b, a) } else { (a, b) };
        let sz = 1.0 / d[kz];
        ShearedRay {
            origin: ray.origin,
            kx,
            ky,
            kz,
            o_k: [o[kx], o[ky], o[kz]],
            sx: d[kx] * sz,
            sy: d[ky] * sz,
            sz,
        }
    }
}

/// A hit on a triangle: distance and barycentric weights of (v0, v1, v2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    pub t: f32,
    pub b0: f32,
    pub b1: f32,
    pub b2: f32,
}

#[inline]
pub fn intersect_triangle(r: &ShearedRay, v0: Vec3, v1: Vec3, v2: Vec3, t_min: f32, t_max: f32) -> Option<TriangleHit> {
    let a = v0 - r.origin;
    let b = v1 - r.origin;
    let c = v2 - r.origin;
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let ax = a[kx] - r.sx * a[kz];
    let ay = a[ky] - r.sy * a[kz];
    let bx = b[kx] - r.sx * b[kz];
    let by = b[ky] - r.sy * b[kz];
    let cx = c[kx] - r.sx * c[kz];
    let cy = c[ky] - r.sy * c[kz];
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    // Exactly zero means the ray passes through an edge (or f32 could not tell): decide in f64.
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64);
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let az = r.sz * a[kz];
    let bz = r.sz * b[kz];
    let cz = r.sz * c[kz];
    let t_scaled = u * az + v * bz + w * cz;
    let inv = 1.0 / det;
    let t = t_scaled * inv;
    if !(t >= t_min && t <= t_max) {
        return None;
    }
    Some(TriangleHit {
        t,
        b0: u * inv,
        b1: v * inv,
        b2: w * inv,
    })
}

/// Up to four triangles packed side by side (structure of arrays) so that one ray is tested
/// against all of them with 4-lane SIMD: `v[vertex][axis][lane]`. Unused lanes hold NaN
/// vertices, which fail every comparison and so never hit.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct Tri4 {
    pub v: [[[f32; 4]; 3]; 3],
    /// Caller's id of the triangle in each lane; `u32::MAX` for an unused lane.
    pub id: [u32; 4],
}

impl Tri4 {
    pub const EMPTY: Tri4 = Tri4 {
        v: [[[f32::NAN; 4]; 3]; 3],
        id: [u32::MAX; 4],
    };

    pub fn set(&mut self, lane: usize, tri: [Vec3; 3], id: u32) {
        for (k, vertex) in tri.iter().enumerate() {
            for axis in 0..3 {
                self.v[k][axis][lane] = vertex[axis];
            }
        }
        self.id[lane] = id;
    }

    pub fn vertices(&self, lane: usize) -> [Vec3; 3] {
        [0, 1, 2].map(|k| Vec3::new(self.v[k][0][lane], self.v[k][1][lane], self.v[k][2][lane]))
    }
}

/// The watertight test of [`intersect_triangle`] on four triangles at once, with the same
/// arithmetic lane by lane (so the same answers). Returns the nearest hit's lane.
#[inline]
pub fn intersect_tri4(r: &ShearedRay, tris: &Tri4, t_min: f32, t_max: f32) -> Option<(usize, TriangleHit)> {
    intersect_tri4_sided::<false>(r, tris, t_min, t_max)
}

/// [`intersect_tri4`], and with `CULL_BACK` the back faces are not hit: a triangle whose
/// vertices run clockwise as the ray sees them (its normal `(v1 - v0) x (v2 - v0)` faces
/// away from the ray) is transparent, as glTF's single-sided materials are. A compile-time
/// flag so that double-sided meshes pay nothing for it. Always inlined into the mesh's leaf
/// test, so that a block costs no call (that leaf test is compiled for the baseline
/// processor: see `accel::bvh8::LeafVisitor`).
#[inline(always)]
pub fn intersect_tri4_sided<const CULL_BACK: bool>(
    r: &ShearedRay,
    tris: &Tri4,
    t_min: f32,
    t_max: f32,
) -> Option<(usize, TriangleHit)> {
    use glam::Vec4;
    let axes = [r.kx, r.ky, r.kz];
    // Vertex k's coordinates on axis slot j (0: kx, 1: ky, 2: kz) minus the origin's.
    let rel = |k: usize, j: usize| {
        debug_assert!(axes[j] < 3);
        // SAFETY: kx, ky and kz are axis numbers 0..3, set only by ShearedRay::new.
        let lanes = unsafe { tris.v[k].get_unchecked(axes[j]) };
        Vec4::from(*lanes) - Vec4::splat(r.o_k[j])
    };
    let (sx, sy) = (Vec4::splat(r.sx), Vec4::splat(r.sy));
    let (az, bz, cz) = (rel(0, 2), rel(1, 2), rel(2, 2));
    let ax = rel(0, 0) - sx * az;
    let ay = rel(0, 1) - sy * az;
    let bx = rel(1, 0) - sx * bz;
    let by = rel(1, 1) - sy * bz;
    let cx = rel(2, 0) - sx * cz;
    let cy = rel(2, 1) - sy * cz;
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    let zero = Vec4::ZERO;
    let on_edge = (u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero)).bitmask();
    if on_edge != 0 {
        // As in the scalar test: decide exact zeros in f64, lane by lane.
        let (axa, aya, bxa, bya, cxa, cya) = (
            ax.to_array(),
            ay.to_array(),
            bx.to_array(),
            by.to_array(),
            cx.to_array(),
            cy.to_array(),
        );
        let (mut ua, mut va, mut wa) = (u.to_array(), v.to_array(), w.to_array());
        for lane in 0..4 {
            if on_edge & (1 << lane) != 0 {
                let (ax, ay, bx, by, cx, cy) = (
                    axa[lane] as f64,
                    aya[lane] as f64,
                    bxa[lane] as f64,
                    bya[lane] as f64,
                    cxa[lane] as f64,
                    cya[lane] as f64,
                );
                ua[lane] = (cx * by - cy * bx) as f32;
                va[lane] = (ax * cy - ay * cx) as f32;
                wa[lane] = (bx * ay - by * ax) as f32;
            }
        }
        (u, v, w) = (Vec4::from(ua), Vec4::from(va), Vec4::from(wa));
    }
    let outside = (u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero)) & (u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero));
    let det = u + v + w;
    let sz = Vec4::splat(r.sz);
    let t_scaled = u * (sz * az) + v * (sz * bz) + w * (sz * cz);
    let inv = Vec4::ONE / det;
    let t = t_scaled * inv;
    let valid = !outside & det.cmpne(zero) & t.cmpge(Vec4::splat(t_min)) & t.cmple(Vec4::splat(t_max)) & finite(det);
    // The sheared frame keeps the winding, and a front face (counter-clockwise seen from
    // the ray's origin) gives det > 0 there.
    let valid = if CULL_BACK { valid & det.cmpgt(zero) } else { valid };
    let mut mask = valid.bitmask();
    if mask == 0 {
        return None;
    }
    let ta = t.to_array();
    let mut best = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    while mask != 0 {
        let lane = mask.trailing_zeros() as usize;
        if ta[lane] < ta[best] {
            best = lane;
        }
        mask &= mask - 1;
    }
    let (inv, u, v, w) = (
        inv.to_array()[best],
        u.to_array()[best],
        v.to_array()[best],
        w.to_array()[best],
    );
    Some((
        best,
        TriangleHit {
            t: ta[best],
            b0: u * inv,
            b1: v * inv,
            b2: w * inv,
        },
    ))
}

/// Lanes that are neither infinite nor NaN (NaN fails the comparison): glam's
/// `is_finite_mask`, which the compiler left as a call.
#[inline(always)]
fn finite(x: glam::Vec4) -> glam::BVec4A {
    x.abs().cmplt(glam::Vec4::splat(f32::INFINITY))
}

/// f64 Moller-Trumbore, the reference for tests.
pub fn reference_intersect(o: DVec3, d: DVec3, v0: DVec3, v1: DVec3, v2: DVec3) -> Option<f64> {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - v0;
    let u = s.dot(p) * inv;
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use proptest::prelude::*;

    fn hit(o: Vec3, d: Vec3, v: [Vec3; 3]) -> Option<TriangleHit> {
        intersect_triangle(&ShearedRay::new(&Ray::new(o, d)), v[0], v[1], v[2], 0.0, f32::INFINITY)
    }

    /// The branch-free axis choice equals the textbook one (nested comparisons), on random
    /// directions and on ties and zeros.
    #[test]
    fn shear_axes_match_the_nested_comparisons() {
        let textbook = |d: Vec3| {
            let ad = d.abs();
            let kz = if ad.x > ad.y {
                if ad.x > ad.z {
                    0
                } else {
                    2
                }
            } else if ad.y > ad.z {
                1
            } else {
                2
            };
            let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
            if d[kz] < 0.0 {
                std::mem::swap(&mut kx, &mut ky);
            }
            (kx, ky, kz)
        };
        let mut rng = Rng::new(3, 4);
        let mut dirs: Vec<Vec3> = (0..2000)
            .map(|_| Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, rng.next_f32() - 0.5))
            .collect();
        for a in [-1.0f32, 0.0, 1.0] {
            for b in [-1.0f32, 0.0, 1.0] {
                for c in [-1.0f32, 0.0, 1.0, -0.0] {
                    dirs.push(Vec3::new(a, b, c));
                }
            }
        }
        for d in dirs {
            let r = ShearedRay::new(&Ray::new(Vec3::new(1.0, 2.0, 3.0), d));
            assert_eq!((r.kx, r.ky, r.kz), textbook(d), "{d}");
            assert_eq!(r.o_k, [r.kx, r.ky, r.kz].map(|k| [1.0, 2.0, 3.0][k]));
        }
    }

    #[test]
    fn hits_centre_with_barycentrics() {
        let v = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let h = hit(Vec3::new(0.25, 0.25, 2.0), -Vec3::Z, v).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6);
        assert!((h.b0 - 0.5).abs() < 1e-6 && (h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.25).abs() < 1e-6);
        // Both sides are hit (culling is the material's business), and barycentrics agree.
        let back = hit(Vec3::new(0.25, 0.25, -2.0), Vec3::Z, v).unwrap();
        assert!((back.b1 - 0.25).abs() < 1e-6);
        assert!(hit(Vec3::new(0.75, 0.75, 2.0), -Vec3::Z, v).is_none());
        assert!(hit(Vec3::new(0.25, 0.25, 2.0), Vec3::Z, v).is_none(), "behind the ray");
        // Non-unit direction.
        let h = hit(Vec3::new(0.25, 0.25, 2.0), -Vec3::Z * 4.0, v).unwrap();
        assert!((h.t - 0.5).abs() < 1e-6);
    }

    #[test]
    fn degenerate_triangles_never_hit() {
        let v = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert!(hit(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z, v).is_none());
        let p = [Vec3::ONE; 3];
        assert!(hit(Vec3::new(1.0, 1.0, 2.0), -Vec3::Z, p).is_none());
        let nan = [Vec3::NAN, Vec3::X, Vec3::Y];
        assert!(hit(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, nan).is_none());
    }

    /// A fan of triangles around a centre vertex: rays aimed exactly at shared edges and the
    /// shared vertex must hit at least one triangle (no cracks).
    #[test]
    fn shared_edges_are_watertight() {
        let n = 7;
        let centre = Vec3::new(0.1, -0.2, 0.0);
        let ring: Vec<Vec3> = (0..n)
            .map(|i| {
                let a = i as f32 / n as f32 * std::f32::consts::TAU;
                centre + Vec3::new(a.cos(), a.sin(), 0.3 * (i as f32 * 1.7).sin())
            })
            .collect();
        let tris: Vec<[Vec3; 3]> = (0..n).map(|i| [centre, ring[i], ring[(i + 1) % n]]).collect();
        let mut rng = Rng::new(42, 0);
        for (i, &corner) in ring.iter().enumerate() {
            for k in 0..50 {
                // A point on the edge centre -> corner, at a random fraction, seen from random origins.
                let f = if k == 0 { 0.0 } else { rng.next_f32() };
                let target = centre + (corner - centre) * f;
                let o = target + Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, 1.0 + rng.next_f32()) * 3.0;
                let d = target - o;
                let hits = tris.iter().filter(|t| hit(o, d, **t).is_some()).count();
                assert!(hits >= 1, "ray through edge {i} at {f} leaked");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// The 4-lane test gives exactly the scalar test's nearest hit.
        #[test]
        fn tri4_matches_scalar(
            o in prop::array::uniform3(-4.0f32..4.0),
            d in prop::array::uniform3(-1.0f32..1.0),
            tris in prop::collection::vec(prop::array::uniform3(prop::array::uniform3(-3.0f32..3.0)), 1..=4),
            grid in any::<bool>(),
        ) {
            // On a grid, rays often pass exactly through edges and vertices.
            let snap = |x: f32| if grid { x.round() } else { x };
            let o = Vec3::from(o).map(snap);
            let d = Vec3::from(d).map(|x| if grid { (x * 2.0).round() } else { x });
            prop_assume!(d.length() > 1e-3);
            let ray = ShearedRay::new(&Ray::new(o, d));
            let mut block = Tri4::EMPTY;
            let mut best: Option<(usize, TriangleHit)> = None;
            for (lane, t) in tris.iter().enumerate() {
                let v = t.map(|p| Vec3::from(p).map(snap));
                block.set(lane, v, lane as u32);
                if let Some(h) = intersect_triangle(&ray, v[0], v[1], v[2], 0.0, f32::INFINITY) {
                    if best.is_none_or(|(_, b)| h.t < b.t) {
                        best = Some((lane, h));
                    }
                }
            }
            let got = intersect_tri4(&ray, &block, 0.0, f32::INFINITY);
            match (got, best) {
                (None, None) => {}
                (Some((_, g)), Some((_, b))) => {
                    prop_assert_eq!(g.t, b.t);
                }
                (g, b) => prop_assert!(false, "tri4 {:?} vs scalar {:?}", g, b),
            }
        }
    }

    #[test]
    fn culling_hides_back_faces_only() {
        // Counter-clockwise seen from +z: the front faces +z.
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let mut block = Tri4::EMPTY;
        block.set(0, v, 0);
        // Lane 1: the same triangle, clockwise from +z, a little farther from the +z origin.
        block.set(1, [Vec3::ZERO, Vec3::Y, Vec3::X].map(|p| p - Vec3::Z), 1);
        let test = |o: Vec3, d: Vec3, cull: bool| {
            let r = ShearedRay::new(&Ray::new(o, d));
            let got = if cull {
                intersect_tri4_sided::<true>(&r, &block, 0.0, f32::INFINITY)
            } else {
                intersect_tri4(&r, &block, 0.0, f32::INFINITY)
            };
            got.map(|(lane, h)| (lane, h.t))
        };
        let (above, below) = (Vec3::new(0.2, 0.3, 2.0), Vec3::new(0.2, 0.3, -3.0));
        assert_eq!(test(above, -Vec3::Z, false), Some((0, 2.0)));
        assert_eq!(test(above, -Vec3::Z, true), Some((0, 2.0)), "lane 0's front");
        // From below, lane 1 is nearer and faces the ray, lane 0 shows its back.
        assert_eq!(test(below, Vec3::Z, true), Some((1, 2.0)));
        // Lane 1 is hidden behind lane 0 from above without culling, and its back is culled.
        let r = ShearedRay::new(&Ray::new(above, -Vec3::Z));
        assert!(intersect_tri4_sided::<true>(&r, &block, 2.5, f32::INFINITY).is_none());
        assert!(intersect_tri4(&r, &block, 2.5, f32::INFINITY).is_some());
        // Every ray direction: culled exactly when the normal faces along the ray.
        let mut rng = Rng::new(7, 1);
        for _ in 0..2000 {
            let d = crate::sampling::sample_sphere(rng.next_2d());
            let target = Vec3::new(0.1 + 0.3 * rng.next_f32(), 0.1 + 0.3 * rng.next_f32(), 0.0);
            let r = ShearedRay::new(&Ray::new(target - d * 2.0, d));
            let mut one = Tri4::EMPTY;
            one.set(0, v, 0);
            let culled = intersect_tri4_sided::<true>(&r, &one, 0.0, f32::INFINITY).is_none();
            assert!(intersect_tri4(&r, &one, 0.0, f32::INFINITY).is_some());
            assert_eq!(culled, d.z > 0.0, "direction {d}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        #[test]
        fn agrees_with_f64_reference(
            o in prop::array::uniform3(-10.0f32..10.0),
            d in prop::array::uniform3(-1.0f32..1.0),
            a in prop::array::uniform3(-5.0f32..5.0),
            b in prop::array::uniform3(-5.0f32..5.0),
            c in prop::array::uniform3(-5.0f32..5.0),
        ) {
            let (o, d, a, b, c) = (Vec3::from(o), Vec3::from(d), Vec3::from(a), Vec3::from(b), Vec3::from(c));
            prop_assume!(d.length() > 1e-3);
            let n = (b - a).cross(c - a);
            prop_assume!(n.length() > 1e-3);
            let reference = reference_intersect(o.as_dvec3(), d.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
            let got = hit(o, d, [a, b, c]);
            match (got, reference) {
                (Some(h), Some(t)) => prop_assert!(((h.t as f64) - t).abs() <= 1e-3 * t.max(1.0), "t {} vs {}", h.t, t),
                (None, None) => {}
                (g, r) => {
                    // Disagreement is allowed only within rounding of an edge: check the
                    // reference's barycentrics are near an edge.
                    let e1 = (b - a).as_dvec3(); let e2 = (c - a).as_dvec3();
                    let p = d.as_dvec3().cross(e2); let det = e1.dot(p);
                    let s = (o - a).as_dvec3(); let u = s.dot(p) / det; let q = s.cross(e1); let v = d.as_dvec3().dot(q) / det;
                    let near_edge = u.abs() < 1e-4 || v.abs() < 1e-4 || (1.0 - u - v).abs() < 1e-4;
                    let t_ref = e2.dot(q) / det;
                    prop_assert!(near_edge || t_ref.abs() < 1e-4, "glint {:?} vs reference {:?} (u {u}, v {v})", g, r);
                }
            }
        }
    }
}
