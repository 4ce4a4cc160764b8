//! Shapes that move while the shutter is open (motion blur). A [`Moving`] shape knows
//! where it is at a few key times across the shutter and is intersected at the time the
//! ray carries ([`Ray::time`]):
//!
//! - **Rigid** motion (a transform that changes: translation, rotation, scale): the keyed
//!   transforms are decomposed into scale, rotation and translation and interpolated between
//!   neighbouring keys (lerp, quaternion slerp on the shorter arc, lerp), as pbrt-v4's
//!   `AnimatedTransform` does; the ray is carried into the shape's own space, whose
//!   acceleration structure stays the static one. A transform that does not decompose
//!   (shear) is interpolated element by element.
//! - **Deforming** meshes (skins, morph targets, or anything whose vertices move): every
//!   vertex moves on a straight line between its keyed positions. Each time segment (between
//!   two keys) has its own tree over boxes that hold each triangle at both ends of the segment:
//!   a vertex on a segment stays inside the box of its two end points, so the boxes hold the
//!   triangle at every time of the segment. This is the time split of Embree's motion-blur
//!   BVH, with the split points at the keys.
//!
//! Static shapes never come here: a still scene pays nothing for motion blur.

use crate::accel::{Bvh, NoCount};
use crate::geometry::hit::{PrimHit, SurfaceHit};
use crate::geometry::mesh::{Mesh, TriangleData};
use crate::geometry::ray::Ray;
use crate::geometry::shape::{surface_to_world, transformed_box, Shape};
use crate::geometry::triangle::{intersect_triangle, ShearedRay};
use glam::{Affine3A, Quat, Vec3};

/// Key times: finite, strictly ascending, at least two.
#[derive(Clone, Debug, PartialEq)]
pub struct KeyTimes(Vec<f32>);

impl KeyTimes {
    /// `None` unless the times are at least two, finite and strictly ascending.
    pub fn new(times: Vec<f32>) -> Option<KeyTimes> {
        let ok = times.len() >= 2 && times.iter().all(|t| t.is_finite()) && times.windows(2).all(|w| w[0] < w[1]);
        ok.then_some(KeyTimes(times))
    }

    pub fn times(&self) -> &[f32] {
        &self.0
    }

    /// The segment `[times[s], times[s + 1]]` holding `t` and where in it `t` lies, in
    /// [0, 1]. Times outside the keys (and NaN) take the nearest end.
    #[inline]
    pub fn locate(&self, t: f32) -> (usize, f32) {
        let k = &self.0;
        let last = k.len() - 2;
        let s = k.partition_point(|&key| key <= t).saturating_sub(1).min(last);
        let f = (t - k[s]) / (k[s + 1] - k[s]);
        (s, if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) })
    }
}

/// A time segment's (start, end, box of the motion over it).
pub type SegmentBounds = (f32, f32, (Vec3, Vec3));

/// One keyed transform, with its decomposition when it has one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Xform {
    matrix: Affine3A,
    /// Scale, rotation, translation; `None` when they do not give the matrix back (shear).
    trs: Option<(Vec3, Quat, Vec3)>,
}

impl Xform {
    pub(crate) fn new(matrix: Affine3A) -> Xform {
        let (s, r, t) = matrix.to_scale_rotation_translation();
        let back = Affine3A::from_scale_rotation_translation(s, r, t);
        let size = matrix.matrix3.abs().to_cols_array().into_iter().fold(1.0f32, f32::max);
        let close = back.matrix3.abs_diff_eq(matrix.matrix3, 1e-5 * size)
            && back.translation.abs_diff_eq(
                matrix.translation,
                1e-5 * (1.0 + matrix.translation.abs().max_element()),
            );
        let finite = s.is_finite() && r.is_finite() && t.is_finite();
        Xform {
            matrix,
            trs: (close && finite).then_some((s, r, t)),
        }
    }
}

/// The transform a fraction `f` of the way from `a` to `b`; exactly `a` at 0 and `b` at 1.
#[inline]
pub(crate) fn interpolate(a: &Xform, b: &Xform, f: f32) -> Affine3A {
    if f <= 0.0 {
        return a.matrix;
    }
    if f >= 1.0 {
        return b.matrix;
    }
    match (a.trs, b.trs) {
        (Some((sa, ra, ta)), Some((sb, rb, tb))) => {
            Affine3A::from_scale_rotation_translation(sa.lerp(sb, f), ra.slerp(rb, f), ta.lerp(tb, f))
        }
        _ => Affine3A {
            matrix3: a.matrix.matrix3 * (1.0 - f) + b.matrix.matrix3 * f,
            translation: a.matrix.translation.lerp(b.matrix.translation, f),
        },
    }
}

/// A shape whose transform changes over the keys.
#[derive(Clone, Debug)]
struct Rigid {
    shape: Shape,
    keys: Vec<Xform>,
    /// The largest scale of any key (for [`Shape::extent`]).
    scale: f32,
}

/// A mesh whose vertices move, triangle by triangle, key by key.
#[derive(Clone, Debug)]
struct Deform {
    /// Each triangle's input index (what hits report).
    ids: Vec<u32>,
    /// `positions[key][triangle]`.
    positions: Vec<Vec<[Vec3; 3]>>,
    /// `normals[key][triangle]`, or empty.
    normals: Vec<Vec<[Vec3; 3]>>,
    /// The first key's per-vertex uvs and colours, which do not move.
    first: Vec<TriangleData>,
    /// One tree per time segment.
    segments: Vec<Bvh>,
    cull_back_faces: bool,
}

#[derive(Clone, Debug)]
enum Kind {
    Rigid(Rigid),
    Deform(Deform),
}

/// A shape in motion (see the module docs).
#[derive(Clone, Debug)]
pub struct Moving {
    times: KeyTimes,
    kind: Kind,
    bounds: Option<(Vec3, Vec3)>,
}

impl PartialEq for Moving {
    fn eq(&self, other: &Moving) -> bool {
        std::ptr::eq(self, other)
    }
}

/// Why a set of keyed meshes cannot deform into one another.
#[derive(Clone, Debug, PartialEq)]
pub enum MotionError {
    KeyCount { times: usize, keys: usize },
    Topology { key: usize },
}

impl std::fmt::Display for MotionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MotionError::KeyCount { times, keys } => write!(f, "{keys} keyed shapes for {times} key times"),
            MotionError::Topology { key } => write!(
                f,
                "the mesh has other triangles at key {key} than at the first key (a deforming mesh must keep \
                 its triangles; only their vertices may move)"
            ),
        }
    }
}

impl Moving {
    /// `shape` moved by one transform per key time. `None` when the counts differ.
    pub fn rigid(times: KeyTimes, shape: Shape, transforms: &[Affine3A]) -> Option<Moving> {
        if transforms.len() != times.0.len() {
            return None;
        }
        let keys: Vec<Xform> = transforms.iter().map(|&m| Xform::new(m)).collect();
        let scale = transforms
            .iter()
            .map(|m| {
                m.matrix3
                    .x_axis
                    .length()
                    .max(m.matrix3.y_axis.length())
                    .max(m.matrix3.z_axis.length())
            })
            .fold(0.0, f32::max);
        let rigid = Rigid { shape, keys, scale };
        let bounds = rigid.bounds();
        Some(Moving {
            times,
            kind: Kind::Rigid(rigid),
            bounds,
        })
    }

    /// A mesh deforming through one keyed mesh per key time, each placed by its transform.
    /// The keys must keep the same triangles (same input indices); only vertices move.
    pub fn deform(times: KeyTimes, meshes: &[(&Mesh, Affine3A)]) -> Result<Moving, MotionError> {
        if meshes.len() != times.0.len() {
            return Err(MotionError::KeyCount {
                times: times.0.len(),
                keys: meshes.len(),
            });
        }
        let keyed: Vec<Vec<TriangleData>> = meshes.iter().map(|(m, w)| world_triangles(m, w)).collect();
        let first = &keyed[0];
        for (k, tris) in keyed.iter().enumerate().skip(1) {
            if tris.len() != first.len() || tris.iter().zip(first).any(|(a, b)| a.id != b.id) {
                return Err(MotionError::Topology { key: k });
            }
        }
        let positions: Vec<Vec<[Vec3; 3]>> = keyed.iter().map(|t| t.iter().map(|d| d.v).collect()).collect();
        let normals = if first.iter().all(|d| d.n.is_some()) && !first.is_empty() {
            keyed
                .iter()
                .map(|t| t.iter().map(|d| d.n.unwrap_or(d.v)).collect())
                .collect()
        } else {
            Vec::new()
        };
        let segments = positions.windows(2).map(|w| segment_tree(&w[0], &w[1])).collect();
        let bounds = points_box(positions.iter().flatten().flatten());
        let deform = Deform {
            ids: first.iter().map(|d| d.id).collect(),
            positions,
            normals,
            first: keyed.into_iter().next().unwrap_or_default(),
            segments,
            cull_back_faces: meshes[0].0.culls_back_faces(),
        };
        Ok(Moving {
            times,
            kind: Kind::Deform(deform),
            bounds,
        })
    }

    pub fn times(&self) -> &KeyTimes {
        &self.times
    }

    /// The keyed transforms of a rigid motion (`None` for a deforming mesh).
    pub fn rigid_transforms(&self) -> Option<Vec<Affine3A>> {
        match &self.kind {
            Kind::Rigid(r) => Some(r.keys.iter().map(|k| k.matrix).collect()),
            Kind::Deform(_) => None,
        }
    }

    /// Bounds over the whole motion; `None` for unbounded shapes and empty meshes.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.bounds
    }

    /// Each time segment as (start, end, bounds over the segment's motion), for a scene
    /// tree that splits the shutter where the whole motion's box is much larger than its
    /// parts (as Embree's motion-blur BVH splits time); `None` for unbounded shapes.
    pub fn segment_bounds(&self) -> Option<Vec<SegmentBounds>> {
        let boxes = match &self.kind {
            Kind::Rigid(r) => r.segment_bounds()?,
            Kind::Deform(d) => d
                .positions
                .windows(2)
                .map(|w| points_box(w[0].iter().chain(&w[1]).flatten()))
                .collect::<Option<Vec<_>>>()?,
        };
        let t = self.times.times();
        Some(
            boxes
                .into_iter()
                .enumerate()
                .map(|(s, b)| (t[s], t[s + 1], b))
                .collect(),
        )
    }

    pub fn kind_name(&self) -> &'static str {
        match &self.kind {
            Kind::Rigid(_) => "moving shape",
            Kind::Deform(_) => "deforming mesh",
        }
    }

    pub fn triangle_count(&self) -> usize {
        match &self.kind {
            Kind::Rigid(r) => r.shape.triangle_count(),
            Kind::Deform(d) => d.ids.len(),
        }
    }

    pub fn extent(&self) -> f32 {
        match &self.kind {
            Kind::Rigid(r) => r.shape.extent() * r.scale,
            Kind::Deform(_) => 0.0,
        }
    }

    /// The nearest hit at the ray's time.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<PrimHit> {
        match &self.kind {
            Kind::Rigid(r) => {
                let local = r.local_ray(&self.times, ray)?;
                r.shape.intersect_t(&local, t_min, t_max)
            }
            Kind::Deform(d) => d.closest(&self.times, ray, t_min, t_max, false),
        }
    }

    /// Whether anything is hit in [t_min, t_max] at the ray's time.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        match &self.kind {
            Kind::Rigid(r) => r
                .local_ray(&self.times, ray)
                .is_some_and(|local| r.shape.occluded(&local, t_min, t_max)),
            Kind::Deform(d) => d.closest(&self.times, ray, t_min, t_max, true).is_some(),
        }
    }

    /// The surface of a hit [`Moving::intersect_t`] found with the same ray.
    pub fn surface(&self, ray: &Ray, h: &PrimHit) -> SurfaceHit {
        match &self.kind {
            Kind::Rigid(r) => {
                let world_from_local = r.world_from_local(&self.times, ray.time);
                let local_from_world = world_from_local.inverse();
                let local = ray.spawn(
                    local_from_world.transform_point3(ray.origin),
                    local_from_world.transform_vector3(ray.dir),
                );
                let s = r.shape.surface(&local, h);
                surface_to_world(s, &world_from_local, &local_from_world.matrix3.transpose())
            }
            Kind::Deform(d) => d.surface(&self.times, ray.time, h),
        }
    }

    /// The input primitive of a hit (a mesh's triangle index).
    pub fn prim_index(&self, h: &PrimHit) -> u32 {
        match &self.kind {
            Kind::Rigid(r) => r.shape.prim_index(h),
            Kind::Deform(d) => d.ids.get(h.prim as usize).copied().unwrap_or(0),
        }
    }
}

impl Rigid {
    #[inline]
    fn world_from_local(&self, times: &KeyTimes, t: f32) -> Affine3A {
        let (s, f) = times.locate(t);
        interpolate(&self.keys[s], &self.keys[s + 1], f)
    }

    /// The ray in the shape's space at its time; `None` where the interpolated transform
    /// is singular there (a scale passing through zero): nothing to hit.
    #[inline]
    fn local_ray(&self, times: &KeyTimes, ray: &Ray) -> Option<Ray> {
        let inv = self.world_from_local(times, ray.time).inverse();
        let local = ray.spawn(inv.transform_point3(ray.origin), inv.transform_vector3(ray.dir));
        (local.origin.is_finite() && local.dir.is_finite()).then_some(local)
    }

    /// Bounds over the motion (the union of [`Rigid::segment_bounds`]).
    fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.segment_bounds()?
            .into_iter()
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }

    /// Bounds over each segment's motion: the segment is walked in `STEPS` steps, the
    /// shape's box taken at every step, and the union widened by how far a point can stray
    /// between two steps (the arc a rotation sweeps, the change of scale and translation).
    fn segment_bounds(&self) -> Option<Vec<(Vec3, Vec3)>> {
        const STEPS: usize = 16;
        let (lo, hi) = self.shape.bounds()?;
        let reach = lo.abs().max(hi.abs()).length();
        let mut out = Vec::with_capacity(self.keys.len() - 1);
        for w in self.keys.windows(2) {
            let mut prev: Option<Affine3A> = None;
            let mut seg: Option<(Vec3, Vec3)> = None;
            for i in 0..=STEPS {
                let m = interpolate(&w[0], &w[1], i as f32 / STEPS as f32);
                let b = transformed_box(&m, lo, hi);
                let pad = prev.map_or(0.0, |p| stray(&p, &m, reach));
                let b = (b.0 - Vec3::splat(pad), b.1 + Vec3::splat(pad));
                seg = Some(seg.map_or(b, |o| (o.0.min(b.0), o.1.max(b.1))));
                prev = Some(m);
            }
            // The padding covers what the steps miss; a last relative margin covers rounding.
            out.extend(seg.map(|(lo, hi)| {
                let e = (hi - lo).max_element() * 1e-4 + 1e-6;
                (lo - Vec3::splat(e), hi + Vec3::splat(e))
            }));
        }
        Some(out)
    }
}

/// The box of some points; `None` for none.
fn points_box<'a>(points: impl Iterator<Item = &'a Vec3>) -> Option<(Vec3, Vec3)> {
    points.fold(None, |b, &p| {
        Some(b.map_or((p, p), |(lo, hi): (Vec3, Vec3)| (lo.min(p), hi.max(p))))
    })
}

/// How far a point within `reach` of the local origin can be, between two neighbouring
/// steps `a` and `b`, from where it is at either step: bounded by how much the two
/// transforms differ on such a point (the sum of the column differences times the reach,
/// plus the change of translation), halved because every time is within half a step of one
/// of them, and doubled for the curvature of the slerp path between them.
fn stray(a: &Affine3A, b: &Affine3A, reach: f32) -> f32 {
    let d = a.matrix3 - b.matrix3;
    let linear = d.x_axis.length() + d.y_axis.length() + d.z_axis.length();
    linear * reach + (a.translation - b.translation).length()
}

/// A mesh's kept triangles (by input index), placed in the world by `w`.
fn world_triangles(m: &Mesh, w: &Affine3A) -> Vec<TriangleData> {
    let normal_matrix = w.matrix3.inverse().transpose();
    m.triangle_data()
        .into_iter()
        .map(|d| TriangleData {
            v: d.v.map(|p| w.transform_point3(p)),
            n: d.n.map(|n| n.map(|n| (normal_matrix * glam::Vec3A::from(n)).into())),
            ..d
        })
        .collect()
}

/// The tree of one time segment: each triangle's box holds it at both ends.
fn segment_tree(a: &[[Vec3; 3]], b: &[[Vec3; 3]]) -> Bvh {
    let boxes: Vec<(Vec3, Vec3)> = a
        .iter()
        .zip(b)
        .map(|(ta, tb)| {
            let lo = ta.iter().chain(tb).fold(Vec3::splat(f32::INFINITY), |l, &p| l.min(p));
            let hi = ta
                .iter()
                .chain(tb)
                .fold(Vec3::splat(f32::NEG_INFINITY), |h, &p| h.max(p));
            (lo, hi)
        })
        .collect();
    let mut bvh = Bvh::build(&boxes);
    bvh.drop_binary_nodes();
    bvh
}

impl Deform {
    /// Triangle `i`'s vertices a fraction `f` into segment `s`.
    #[inline]
    fn vertices(&self, s: usize, f: f32, i: usize) -> [Vec3; 3] {
        let (a, b) = (&self.positions[s][i], &self.positions[s + 1][i]);
        [a[0].lerp(b[0], f), a[1].lerp(b[1], f), a[2].lerp(b[2], f)]
    }

    /// The nearest hit at the ray's time (`any`: the first found).
    fn closest(&self, times: &KeyTimes, ray: &Ray, t_min: f32, t_max: f32, any: bool) -> Option<PrimHit> {
        let (s, f) = times.locate(ray.time);
        let bvh = &self.segments[s];
        let sheared = ShearedRay::new(ray);
        let mut best: Option<PrimHit> = None;
        let mut test = |pos: usize, t_best: f32| -> Option<f32> {
            let i = *bvh.indices().get(pos)? as usize;
            let v = self.vertices(s, f, i);
            let h = intersect_triangle(&sheared, v[0], v[1], v[2], t_min, t_best)?;
            // glTF's single-sided materials: a back face (normal away from the ray) is not hit.
            if self.cull_back_faces && (v[1] - v[0]).cross(v[2] - v[0]).dot(ray.dir) >= 0.0 {
                return None;
            }
            best = Some(PrimHit {
                t: h.t,
                prim: i as u32,
                b1: h.b1,
                b2: h.b2,
            });
            Some(h.t)
        };
        if any {
            bvh.any(ray, t_min, t_max, &mut NoCount, |pos| test(pos, t_max).is_some());
        } else {
            bvh.closest(ray, t_min, t_max, &mut NoCount, test);
        }
        best
    }

    fn surface(&self, times: &KeyTimes, t: f32, h: &PrimHit) -> SurfaceHit {
        let (s, f) = times.locate(t);
        let i = (h.prim as usize).min(self.ids.len().saturating_sub(1));
        let n = (!self.normals.is_empty()).then(|| {
            let (a, b) = (&self.normals[s][i], &self.normals[s + 1][i]);
            [a[0].lerp(b[0], f), a[1].lerp(b[1], f), a[2].lerp(b[2], f)]
        });
        let data = TriangleData {
            v: self.vertices(s, f, i),
            n,
            ..self.first[i]
        };
        data.surface(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shape::Sphere;

    fn times(t: &[f32]) -> KeyTimes {
        KeyTimes::new(t.to_vec()).unwrap()
    }

    #[test]
    fn key_times_are_checked() {
        assert!(KeyTimes::new(vec![0.0]).is_none());
        assert!(KeyTimes::new(vec![0.0, 0.0]).is_none());
        assert!(KeyTimes::new(vec![0.0, f32::NAN]).is_none());
        assert!(KeyTimes::new(vec![1.0, 0.5]).is_none());
    }

    #[test]
    fn locate_finds_segment_and_fraction() {
        let k = times(&[0.0, 1.0, 3.0]);
        assert_eq!(k.locate(0.0), (0, 0.0));
        assert_eq!(k.locate(0.5), (0, 0.5));
        assert_eq!(k.locate(1.0), (1, 0.0));
        assert_eq!(k.locate(2.0), (1, 0.5));
        assert_eq!(k.locate(3.0), (1, 1.0));
        assert_eq!(k.locate(-5.0), (0, 0.0));
        assert_eq!(k.locate(9.0), (1, 1.0));
        assert_eq!(k.locate(f32::NAN), (0, 0.0));
    }

    #[test]
    fn a_translating_sphere_is_hit_where_it_is_at_the_ray_time() {
        let k = times(&[0.0, 1.0]);
        let keys = [Affine3A::IDENTITY, Affine3A::from_translation(Vec3::new(4.0, 0.0, 0.0))];
        let m = Moving::rigid(k, Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), &keys).unwrap();
        for (time, x) in [(0.0, 0.0), (0.25, 1.0), (0.5, 2.0), (1.0, 4.0)] {
            let ray = Ray::at_time(Vec3::new(x, 0.0, 5.0), -Vec3::Z, time);
            let h = m.intersect_t(&ray, 0.0, f32::INFINITY).expect("hit");
            assert!((h.t - 4.0).abs() < 1e-5, "time {time}: t {}", h.t);
            let s = m.surface(&ray, &h);
            assert!((s.point - Vec3::new(x, 0.0, 1.0)).length() < 1e-5);
            assert!((s.normal - Vec3::Z).length() < 1e-5);
            // Beside where it is, the ray misses.
            let away = Ray::at_time(Vec3::new(x + 2.5, 0.0, 5.0), -Vec3::Z, time);
            assert!(m.intersect_t(&away, 0.0, f32::INFINITY).is_none());
            assert!(!m.occluded(&away, 0.0, f32::INFINITY));
        }
        let (lo, hi) = m.bounds().unwrap();
        assert!(lo.x <= -1.0 && hi.x >= 5.0 && lo.y <= -1.0 && hi.y >= 1.0);
    }

    #[test]
    fn rotation_is_interpolated_on_the_arc() {
        // A quarter turn about z: halfway, a point at x = 1 is at 45 degrees, still at radius 1
        // (a matrix lerp would shrink it to 0.707).
        let k = times(&[0.0, 1.0]);
        let a = Xform::new(Affine3A::IDENTITY);
        let b = Xform::new(Affine3A::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let p = interpolate(&a, &b, 0.5).transform_point3(Vec3::X);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!((p - Vec3::new(h, h, 0.0)).length() < 1e-6, "{p}");
        // The bounds of a rotating bar hold it at every time.
        let bar = Shape::Quad(
            crate::geometry::shape::Quad::new(Vec3::new(-0.1, 0.0, 0.0), Vec3::X * 0.2, Vec3::Y * 3.0).unwrap(),
        );
        let keys = [
            Affine3A::IDENTITY,
            Affine3A::from_rotation_z(std::f32::consts::PI * 0.9),
        ];
        let m = Moving::rigid(k, bar, &keys).unwrap();
        let (lo, hi) = m.bounds().unwrap();
        for i in 0..=100 {
            let f = i as f32 / 100.0;
            let w = interpolate(&Xform::new(keys[0]), &Xform::new(keys[1]), f);
            for c in [
                Vec3::new(-0.1, 0.0, 0.0),
                Vec3::new(0.1, 3.0, 0.0),
                Vec3::new(-0.1, 3.0, 0.0),
            ] {
                let p = w.transform_point3(c);
                assert!(p.cmpge(lo).all() && p.cmple(hi).all(), "{p} outside {lo} {hi} at {f}");
            }
        }
    }

    #[test]
    fn sheared_keys_fall_back_to_element_lerp() {
        let shear = Affine3A::from_cols_array(&[1.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let x = Xform::new(shear);
        assert!(x.trs.is_none());
        let m = interpolate(&Xform::new(Affine3A::IDENTITY), &x, 0.5);
        assert!((Vec3::from(m.matrix3.y_axis) - Vec3::new(0.25, 1.0, 0.0)).length() < 1e-6);
    }

    fn quad_mesh(z: f32) -> Mesh {
        let p = vec![
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(0.0, 1.0, z),
        ];
        Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]], None, None).unwrap().0
    }

    #[test]
    fn a_deforming_mesh_moves_its_vertices_on_lines() {
        let (a, b) = (quad_mesh(0.0), quad_mesh(2.0));
        let k = times(&[0.0, 1.0]);
        let m = Moving::deform(k, &[(&a, Affine3A::IDENTITY), (&b, Affine3A::IDENTITY)]).unwrap();
        for (time, z) in [(0.0, 0.0), (0.5, 1.0), (1.0, 2.0)] {
            let ray = Ray::at_time(Vec3::new(0.7, 0.2, 5.0), -Vec3::Z, time);
            let h = m.intersect_t(&ray, 0.0, f32::INFINITY).expect("hit");
            assert!((h.t - (5.0 - z)).abs() < 1e-5, "time {time}");
            assert_eq!(m.prim_index(&h), 0);
            let s = m.surface(&ray, &h);
            assert!((s.point.z - z).abs() < 1e-5);
            assert_eq!(s.prim, 0);
            let other = Ray::at_time(Vec3::new(0.2, 0.7, 5.0), -Vec3::Z, time);
            let h = m.intersect_t(&other, 0.0, f32::INFINITY).unwrap();
            assert_eq!(m.prim_index(&h), 1);
            assert!(m.occluded(&other, 0.0, f32::INFINITY));
            assert!(!m.occluded(&other, 0.0, 4.9 - z));
        }
    }

    #[test]
    fn deforming_keys_must_keep_their_triangles() {
        let a = quad_mesh(0.0);
        let one = Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]], None, None)
            .unwrap()
            .0;
        let err = Moving::deform(
            times(&[0.0, 1.0]),
            &[(&a, Affine3A::IDENTITY), (&one, Affine3A::IDENTITY)],
        );
        assert_eq!(err.unwrap_err(), MotionError::Topology { key: 1 });
    }
}
