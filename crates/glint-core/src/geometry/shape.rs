//! Shapes and their ray intersection: spheres (exact quadratic), quads (parallelograms)
//! and infinite planes. Every routine takes a ray with any non-zero direction and accepts
//! a hit only for t in [t_min, t_max].

pub use crate::geometry::hit::{PrimHit, SurfaceHit};
use crate::geometry::mesh::Mesh;
pub use crate::geometry::motion::Moving;
use crate::geometry::ray::Ray;
use glam::{Affine3A, Mat3A, Vec2, Vec3, Vec3A};
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
}

/// Everything the sphere quadratic a t^2 + b t + c = 0 says about one ray, for the
/// explainer (`glint trace`) and for tests. `roots` are sorted, `None` on a miss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereQuadratic {
    pub a: f32,
    pub b: f32,
    pub c: f32,
    pub discriminant: f32,
    pub roots: Option<(f32, f32)>,
}

impl SphereQuadratic {
    /// b^2 - 4ac as the textbook writes it, in double precision from these (single
    /// precision) coefficients: what a reader gets from the printed a, b and c. The hit
    /// decision and the roots use the robust [`SphereQuadratic::discriminant`] instead.
    pub fn textbook_discriminant(&self) -> f64 {
        let (a, b, c) = (f64::from(self.a), f64::from(self.b), f64::from(self.c));
        b * b - 4.0 * a * c
    }
}

impl Sphere {
    pub fn new(center: Vec3, radius: f32) -> Sphere {
        Sphere { center, radius }
    }

    /// Solves a t^2 + b t + c = 0 with a = D.D, b = 2 D.m, c = m.m - r^2, m = O - C.
    ///
    /// Two classic sources of error are avoided (Haines et al., Ray Tracing Gems ch. 7):
    /// the discriminant is computed as 4a(r^2 - |l|^2), where l = m - (D.m / a) D is the
    /// vector from the centre to the closest point on the line, instead of b^2 - 4ac, which
    /// cancels catastrophically for small or distant spheres; and the roots come from
    /// q = -(b/2 + sign(b) sqrt(disc)/2) as c/q and q/a, so neither root subtracts
    /// nearly equal numbers.
    #[inline]
    pub fn quadratic(&self, ray: &Ray) -> SphereQuadratic {
        let m = ray.origin - self.center;
        let a = ray.dir.dot(ray.dir);
        let half_b = ray.dir.dot(m);
        let c = m.dot(m) - self.radius * self.radius;
        let l = m - (half_b / a) * ray.dir;
        let quarter_disc = a * (self.radius * self.radius - l.dot(l));
        let discriminant = 4.0 * quarter_disc;
        let roots = if quarter_disc >= 0.0 && a > 0.0 {
            let q = -(half_b + quarter_disc.sqrt().copysign(half_b));
            if q == 0.0 {
                Some((0.0, 0.0))
            } else {
                let (t0, t1) = (c / q, q / a);
                Some((t0.min(t1), t0.max(t1)))
            }
        } else {
            None
        };
        SphereQuadratic {
            a,
            b: 2.0 * half_b,
            c,
            discriminant,
            roots,
        }
    }

    /// The nearest root in [t_min, t_max]: the near root from outside, the far root
    /// from inside.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<f32> {
        let (t0, t1) = self.quadratic(ray).roots?;
        if t0 >= t_min && t0 <= t_max {
            Some(t0)
        } else if t1 >= t_min && t1 <= t_max {
            Some(t1)
        } else {
            None
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<SurfaceHit> {
        let t = self.intersect_t(ray, t_min, t_max)?;
        Some(self.surface_at(ray.at(t), t))
    }

    /// The surface at the hit `t` of `ray` found by [`Sphere::intersect_t`].
    #[inline]
    pub fn intersect_surface(&self, ray: &Ray, t: f32) -> SurfaceHit {
        self.surface_at(ray.at(t), t)
    }

    fn surface_at(&self, p: Vec3, t: f32) -> SurfaceHit {
        let mut s = self.surface_at_without_uv(p, t);
        let n = s.normal;
        let phi = n.z.atan2(n.x) + std::f32::consts::PI;
        let theta = n.y.clamp(-1.0, 1.0).acos();
        s.uv = Vec2::new(phi * self.radius, theta * self.radius);
        // u = r phi and v = r theta, with n = (-sin theta cos phi, cos theta, -sin theta sin phi):
        // dP/du = dn/dphi and dP/dv = dn/dtheta (the radius cancels). Zero at the poles, where
        // the parameterisation has no frame (a normal map is then not applied).
        let sin_theta = (n.x * n.x + n.z * n.z).sqrt();
        if sin_theta > 0.0 {
            s.dpdu = Vec3::new(-n.z, 0.0, n.x);
            s.dpdv = Vec3::new(n.y * n.x / sin_theta, -sin_theta, n.y * n.z / sin_theta);
        }
        s
    }

    /// [`Sphere::intersect_surface`] with uv left zero: for surfaces whose shading does not
    /// read it, the atan2 and acos are most of a sphere hit's cost.
    pub fn intersect_surface_without_uv(&self, ray: &Ray, t: f32) -> SurfaceHit {
        self.surface_at_without_uv(ray.at(t), t)
    }

    fn surface_at_without_uv(&self, p: Vec3, t: f32) -> SurfaceHit {
        let dir = p - self.center;
        let len = dir.length();
        let normal = if len > 0.0 { dir / len } else { Vec3::Y };
        // Re-project onto the sphere: the error is then relative to |C| + r, not to |O| + |tD|.
        let point = self.center + normal * self.radius;
        SurfaceHit::flat(t, point, normal, Vec2::ZERO)
    }
}

/// Up to four spheres side by side (structure of arrays), tested against one ray at once
/// with 4-lane SIMD: the leaves of the scene's tree keep their spheres this way. Unused
/// lanes have a NaN radius, which fails every comparison and so never hits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct Sphere4 {
    pub cx: [f32; 4],
    pub cy: [f32; 4],
    pub cz: [f32; 4],
    pub r: [f32; 4],
}

impl Sphere4 {
    pub const EMPTY: Sphere4 = Sphere4 {
        cx: [0.0; 4],
        cy: [0.0; 4],
        cz: [0.0; 4],
        r: [f32::NAN; 4],
    };

    pub fn set(&mut self, lane: usize, s: Sphere) {
        self.cx[lane] = s.center.x;
        self.cy[lane] = s.center.y;
        self.cz[lane] = s.center.z;
        self.r[lane] = s.radius;
    }

    pub fn sphere(&self, lane: usize) -> Sphere {
        Sphere::new(
            Vec3::new(self.cx[lane], self.cy[lane], self.cz[lane]),
            self.radius(lane),
        )
    }

    fn radius(&self, lane: usize) -> f32 {
        self.r[lane]
    }

    /// [`Sphere::intersect_t`] on the four lanes at once, with the same operations in the
    /// same order lane by lane (so the same roots): the hit distance per lane, NaN where
    /// a lane misses or is unused. Bit `i` of the returned mask is set when lane `i` hits.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> (u32, [f32; 4]) {
        use glam::Vec4;
        let s = Vec4::splat;
        let (dx, dy, dz) = (s(ray.dir.x), s(ray.dir.y), s(ray.dir.z));
        let mx = s(ray.origin.x) - Vec4::from(self.cx);
        let my = s(ray.origin.y) - Vec4::from(self.cy);
        let mz = s(ray.origin.z) - Vec4::from(self.cz);
        let r = Vec4::from(self.r);
        let a = ray.dir.dot(ray.dir);
        let half_b = dx * mx + dy * my + dz * mz;
        let c = (mx * mx + my * my + mz * mz) - r * r;
        let k = half_b / s(a);
        let (lx, ly, lz) = (mx - k * dx, my - k * dy, mz - k * dz);
        let quarter_disc = s(a) * (r * r - (lx * lx + ly * ly + lz * lz));
        let real = quarter_disc.cmpge(Vec4::ZERO) & s(a).cmpgt(Vec4::ZERO);
        if real.bitmask() == 0 {
            return (0, [f32::NAN; 4]);
        }
        let root = Vec4::from(quarter_disc.to_array().map(f32::sqrt));
        let q = -(half_b + root.copysign(half_b));
        let q_zero = q.cmpeq(Vec4::ZERO);
        let (r0, r1) = (c / q, q / s(a));
        // As the scalar test: sorted roots, both 0 where q = 0.
        let t0 = Vec4::select(q_zero, Vec4::ZERO, r0.min(r1));
        let t1 = Vec4::select(q_zero, Vec4::ZERO, r0.max(r1));
        let in_range = |t: Vec4| t.cmpge(s(t_min)) & t.cmple(s(t_max));
        let (near_ok, far_ok) = (in_range(t0) & real, in_range(t1) & real);
        let t = Vec4::select(near_ok, t0, Vec4::select(far_ok, t1, s(f32::NAN)));
        ((near_ok | far_ok).bitmask(), t.to_array())
    }
}

/// A parallelogram: corner `corner`, edges `u` and `v`. Its normal is u x v, normalised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quad {
    pub corner: Vec3,
    pub u: Vec3,
    pub v: Vec3,
    normal: Vec3,
    /// With w = u x v / |u x v|^2: v x w and w x u, whose dot products with a point of the
    /// plane (relative to the corner) are its edge coordinates (alpha, beta); kept so that a
    /// hit test costs two dot products instead of two cross products and two dots.
    alpha_dir: Vec3,
    beta_dir: Vec3,
    /// |u x v|, kept: light sampling asks for it twice per sample.
    area: f32,
}

impl Quad {
    /// `None` when the edges are parallel or zero (a degenerate quad).
    pub fn new(corner: Vec3, u: Vec3, v: Vec3) -> Option<Quad> {
        let n = u.cross(v);
        let nn = n.dot(n);
        if nn <= 0.0 || !nn.is_finite() || !corner.is_finite() {
            return None;
        }
        Some(Quad {
            corner,
            u,
            v,
            normal: n / nn.sqrt(),
            alpha_dir: v.cross(n / nn),
            beta_dir: (n / nn).cross(u),
            area: n.length(),
        })
    }

    pub fn normal(&self) -> Vec3 {
        self.normal
    }

    pub fn area(&self) -> f32 {
        self.area
    }

    /// The hit distance, with the edge coordinates (alpha, beta) in `b1`, `b2`.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<PrimHit> {
        let denom = self.normal.dot(ray.dir);
        if denom == 0.0 {
            return None;
        }
        let t = self.normal.dot(self.corner - ray.origin) / denom;
        if !(t >= t_min && t <= t_max) {
            return None;
        }
        let hp = ray.at(t) - self.corner;
        let alpha = hp.dot(self.alpha_dir);
        let beta = hp.dot(self.beta_dir);
        if !(0.0..=1.0).contains(&alpha) || !(0.0..=1.0).contains(&beta) {
            return None;
        }
        Some(PrimHit {
            t,
            prim: 0,
            b1: alpha,
            b2: beta,
        })
    }

    fn surface(&self, h: &PrimHit) -> SurfaceHit {
        // Rebuild the point from its edge coordinates: it then lies in the plane up to
        // rounding of |corner| + |u| + |v|.
        let point = self.corner + h.b1 * self.u + h.b2 * self.v;
        let (lu, lv) = (self.u.length(), self.v.length());
        let uv = Vec2::new(h.b1 * lu, h.b2 * lv);
        SurfaceHit {
            dpdu: self.u / lu,
            dpdv: self.v / lv,
            ..SurfaceHit::flat(h.t, point, self.normal, uv)
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<SurfaceHit> {
        self.intersect_t(ray, t_min, t_max).map(|h| self.surface(&h))
    }
}

/// An infinite plane through `point` with unit normal `normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: Vec3,
    pub normal: Vec3,
    tangent: Vec3,
    bitangent: Vec3,
}

impl Plane {
    /// `None` when the normal is zero or not finite.
    pub fn new(point: Vec3, normal: Vec3) -> Option<Plane> {
        let n = normal.try_normalize()?;
        if !point.is_finite() {
            return None;
        }
        let (tangent, bitangent) = crate::math::orthonormal_basis(n);
        Some(Plane {
            point,
            normal: n,
            tangent,
            bitangent,
        })
    }

    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<f32> {
        let denom = self.normal.dot(ray.dir);
        if denom == 0.0 {
            return None;
        }
        let t = self.normal.dot(self.point - ray.origin) / denom;
        (t >= t_min && t <= t_max).then_some(t)
    }

    fn surface(&self, ray: &Ray, t: f32) -> SurfaceHit {
        let rel = ray.at(t) - self.point;
        let (s, r) = (rel.dot(self.tangent), rel.dot(self.bitangent));
        // Re-project into the plane to drop the error along the normal.
        let point = self.point + s * self.tangent + r * self.bitangent;
        SurfaceHit {
            dpdu: self.tangent,
            dpdv: self.bitangent,
            ..SurfaceHit::flat(t, point, self.normal, Vec2::new(s, r))
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<SurfaceHit> {
        self.intersect_t(ray, t_min, t_max).map(|t| self.surface(ray, t))
    }
}

/// A shape placed by an affine transform (translate, rotate, scale, any matrix). The inner
/// shape is in its own ("local") space; a mesh inside is shared, not copied, however many
/// times it is placed: the two-level BVH (top level over objects, bottom level per mesh).
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    pub shape: Shape,
    world_from_local: Affine3A,
    local_from_world: Affine3A,
    /// Transforms normals: the inverse transpose of the linear part.
    normal_matrix: Mat3A,
    bounds: Option<(Vec3, Vec3)>,
    scale: f32,
}

impl Instance {
    /// `None` when the matrix is not invertible or not finite.
    pub fn new(shape: Shape, world_from_local: Affine3A) -> Option<Instance> {
        let det = world_from_local.matrix3.determinant();
        if !(det.is_finite() && det != 0.0 && world_from_local.translation.is_finite()) {
            return None;
        }
        let local_from_world = world_from_local.inverse();
        if !(local_from_world.matrix3.is_finite() && local_from_world.translation.is_finite()) {
            return None;
        }
        let normal_matrix = local_from_world.matrix3.transpose();
        let bounds = shape
            .bounds()
            .map(|(lo, hi)| transformed_box(&world_from_local, lo, hi));
        let m = world_from_local.matrix3;
        let scale = m.x_axis.length().max(m.y_axis.length()).max(m.z_axis.length());
        Some(Instance {
            shape,
            world_from_local,
            local_from_world,
            normal_matrix,
            bounds,
            scale,
        })
    }

    pub fn world_from_local(&self) -> Affine3A {
        self.world_from_local
    }

    /// The ray in local space. The direction is not renormalised, so t is the same in both.
    #[inline]
    fn local_ray(&self, ray: &Ray) -> Ray {
        ray.spawn(
            self.local_from_world.transform_point3(ray.origin),
            self.local_from_world.transform_vector3(ray.dir),
        )
    }

    fn surface(&self, ray: &Ray, h: &PrimHit) -> SurfaceHit {
        let local = self.shape.surface(&self.local_ray(ray), h);
        surface_to_world(local, &self.world_from_local, &self.normal_matrix)
    }
}

/// The world box of the local box (lo, hi) under `m`: the box of its eight corners.
pub(crate) fn transformed_box(m: &Affine3A, lo: Vec3, hi: Vec3) -> (Vec3, Vec3) {
    let mut b = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let w = m.transform_point3(c);
        b = (b.0.min(w), b.1.max(w));
    }
    b
}

/// A surface found in a shape's own space, carried into the world: points and tangents by
/// `world_from_local`, normals by `normal_matrix` (the inverse transpose of its linear part).
#[inline]
pub(crate) fn surface_to_world(local: SurfaceHit, world_from_local: &Affine3A, normal_matrix: &Mat3A) -> SurfaceHit {
    let to_world = |n: Vec3| (*normal_matrix * Vec3A::from(n)).normalize_or_zero().into();
    SurfaceHit {
        point: world_from_local.transform_point3(local.point),
        shading_point: world_from_local.transform_point3(local.shading_point),
        normal: to_world(local.normal),
        shading_normal: to_world(local.shading_normal),
        dpdu: world_from_local.transform_vector3(local.dpdu),
        dpdv: world_from_local.transform_vector3(local.dpdv),
        ..local
    }
}

/// The closed set of shapes. A `match` here is the whole dispatch: no vtables. Meshes and
/// instances are behind `Arc`s: cloning a shape never copies triangles.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere(Sphere),
    Quad(Quad),
    Plane(Plane),
    Mesh(Arc<Mesh>),
    Instance(Arc<Instance>),
    /// A shape that moves while the shutter is open (motion blur).
    Moving(Arc<Moving>),
}

impl Shape {
    /// The nearest hit, as cheaply as possible: the distance and what [`Shape::surface`]
    /// needs to finish the job (done once, for the nearest hit of all objects only).
    #[inline]
    pub fn intersect_t(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<PrimHit> {
        match self {
            Shape::Sphere(s) => s.intersect_t(ray, t_min, t_max).map(PrimHit::at),
            Shape::Quad(q) => q.intersect_t(ray, t_min, t_max),
            Shape::Plane(p) => p.intersect_t(ray, t_min, t_max).map(PrimHit::at),
            Shape::Mesh(m) => m.intersect_t(ray, t_min, t_max),
            Shape::Instance(i) => i.shape.intersect_t(&i.local_ray(ray), t_min, t_max),
            Shape::Moving(m) => m.intersect_t(ray, t_min, t_max),
        }
    }

    /// Whether anything is hit in [t_min, t_max] (stops at the first hit for meshes).
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        match self {
            Shape::Mesh(m) => m.occluded(ray, t_min, t_max, &mut crate::accel::NoCount),
            Shape::Instance(i) => i.shape.occluded(&i.local_ray(ray), t_min, t_max),
            Shape::Moving(m) => m.occluded(ray, t_min, t_max),
            _ => self.intersect_t(ray, t_min, t_max).is_some(),
        }
    }

    /// The full description of a hit found by [`Shape::intersect_t`] with the same ray.
    pub fn surface(&self, ray: &Ray, h: &PrimHit) -> SurfaceHit {
        match self {
            Shape::Sphere(s) => s.surface_at(ray.at(h.t), h.t),
            Shape::Quad(q) => q.surface(h),
            Shape::Plane(p) => p.surface(ray, h.t),
            Shape::Mesh(m) => m.surface(h),
            Shape::Instance(i) => i.surface(ray, h),
            Shape::Moving(m) => m.surface(ray, h),
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<SurfaceHit> {
        self.intersect_t(ray, t_min, t_max).map(|h| self.surface(ray, &h))
    }

    /// The primitive of hit `h` as [`Shape::surface`] reports it in [`SurfaceHit::prim`]
    /// (a mesh's input triangle index, else 0), without computing the surface.
    #[inline]
    pub fn prim_index(&self, h: &PrimHit) -> u32 {
        match self {
            Shape::Mesh(m) => m.prim_index(h),
            Shape::Instance(i) => i.shape.prim_index(h),
            Shape::Moving(m) => m.prim_index(h),
            Shape::Sphere(_) | Shape::Quad(_) | Shape::Plane(_) => 0,
        }
    }

    /// A length that bounds the rounding error of points on the shape together with the
    /// point's own coordinates (see [`crate::geometry::ray::offset_origin`]). Triangles are small
    /// next to their coordinates, whose error the offset already covers: 0.
    pub fn extent(&self) -> f32 {
        match self {
            Shape::Sphere(s) => s.radius,
            Shape::Quad(q) => q.u.abs().max_element() + q.v.abs().max_element(),
            Shape::Plane(_) | Shape::Mesh(_) => 0.0,
            Shape::Instance(i) => i.shape.extent() * i.scale,
            Shape::Moving(m) => m.extent(),
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Sphere(_) => "sphere",
            Shape::Quad(_) => "quad",
            Shape::Plane(_) => "plane",
            Shape::Mesh(_) => "mesh",
            Shape::Instance(i) => match i.shape {
                Shape::Mesh(_) => "mesh instance",
                _ => "transformed shape",
            },
            Shape::Moving(m) => m.kind_name(),
        }
    }

    /// Axis-aligned bounds, `None` for unbounded shapes (planes) and empty meshes.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        match self {
            Shape::Sphere(s) => Some((s.center - Vec3::splat(s.radius), s.center + Vec3::splat(s.radius))),
            Shape::Quad(q) => {
                let pts = [q.corner, q.corner + q.u, q.corner + q.v, q.corner + q.u + q.v];
                let lo = pts.iter().fold(Vec3::splat(f32::INFINITY), |a, &p| a.min(p));
                let hi = pts.iter().fold(Vec3::splat(f32::NEG_INFINITY), |a, &p| a.max(p));
                Some((lo, hi))
            }
            Shape::Plane(_) => None,
            Shape::Mesh(m) => m.bounds(),
            Shape::Instance(i) => i.bounds,
            Shape::Moving(m) => m.bounds(),
        }
    }

    /// Triangles in this shape (0 for analytic shapes).
    pub fn triangle_count(&self) -> usize {
        match self {
            Shape::Mesh(m) => m.triangle_count(),
            Shape::Instance(i) => i.shape.triangle_count(),
            Shape::Moving(m) => m.triangle_count(),
            _ => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit_sphere_at_3() -> Sphere {
        Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0)
    }

    /// dP/du and dP/dv of a shape's surface, by central differences in f64 of the point at
    /// the surface coordinates `uv` (`point_at` maps uv back to the surface).
    fn uv_gradient(point_at: impl Fn(f64, f64) -> glam::DVec3, uv: Vec2) -> (Vec3, Vec3) {
        let (u, v, h) = (uv.x as f64, uv.y as f64, 1e-4);
        let du = (point_at(u + h, v) - point_at(u - h, v)) / (2.0 * h);
        let dv = (point_at(u, v + h) - point_at(u, v - h)) / (2.0 * h);
        (du.as_vec3(), dv.as_vec3())
    }

    #[test]
    fn analytic_shapes_report_their_uv_gradient() {
        // The tangent frame of normal maps: a sphere's (u = r phi, v = r theta), a quad's
        // and a plane's, against differences of the points their uv parameterise.
        let sphere = Sphere::new(Vec3::new(1.0, -2.0, 0.5), 2.0);
        let r = sphere.radius as f64;
        let c = sphere.center.as_dvec3();
        let on_sphere = |u: f64, v: f64| {
            let (phi, theta) = (u / r, v / r);
            c + r * glam::DVec3::new(-theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin())
        };
        let mut rng = crate::sampling::Rng::new(5, 0);
        for _ in 0..200 {
            let d = crate::sampling::sample_sphere(rng.next_2d());
            if d.y.abs() > 0.999 {
                continue;
            }
            let ray = Ray::new(sphere.center + d * 10.0, -d);
            let s = sphere.intersect(&ray, 0.0, f32::INFINITY).expect("a hit");
            let (du, dv) = uv_gradient(on_sphere, s.uv);
            assert!(
                (s.dpdu - du).length() < 1e-3 && (s.dpdv - dv).length() < 1e-3,
                "{s:?}: {du} {dv}"
            );
            assert!(s.dpdu.dot(s.normal).abs() < 1e-5 && s.dpdv.dot(s.normal).abs() < 1e-5);
        }
        // The poles have no frame: zero, so a normal map leaves the normal as it is.
        let top = sphere
            .intersect(&Ray::new(sphere.center + Vec3::Y * 5.0, -Vec3::Y), 0.0, f32::INFINITY)
            .unwrap();
        assert_eq!((top.dpdu, top.dpdv), (Vec3::ZERO, Vec3::ZERO));
        let quad = Quad::new(
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(2.0, 0.0, 0.5),
            Vec3::new(0.0, 3.0, 0.0),
        )
        .unwrap();
        let s = quad
            .intersect(&Ray::new(Vec3::new(1.0, 1.0, 5.0), -Vec3::Z), 0.0, f32::INFINITY)
            .unwrap();
        let on_quad = |u: f64, v: f64| {
            let (qu, qv) = (quad.u.as_dvec3(), quad.v.as_dvec3());
            quad.corner.as_dvec3() + qu * (u / qu.length()) + qv * (v / qv.length())
        };
        let (du, dv) = uv_gradient(on_quad, s.uv);
        assert!((s.dpdu - du).length() < 1e-4 && (s.dpdv - dv).length() < 1e-4, "{s:?}");
        let plane = Plane::new(Vec3::new(0.0, -1.0, 0.0), Vec3::new(0.2, 1.0, 0.1)).unwrap();
        let s = plane
            .intersect(&Ray::new(Vec3::new(0.3, 4.0, 0.2), -Vec3::Y), 0.0, f32::INFINITY)
            .unwrap();
        let on_plane =
            |u: f64, v: f64| plane.point.as_dvec3() + plane.tangent.as_dvec3() * u + plane.bitangent.as_dvec3() * v;
        let (du, dv) = uv_gradient(on_plane, s.uv);
        assert!((s.dpdu - du).length() < 1e-4 && (s.dpdv - dv).length() < 1e-4, "{s:?}");
    }

    #[test]
    fn worked_example_hit() {
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        let q = unit_sphere_at_3().quadratic(&ray);
        assert_eq!((q.a, q.b, q.c, q.discriminant), (1.0, -6.0, 8.0, 4.0));
        assert_eq!(q.textbook_discriminant(), 4.0);
        assert_eq!(q.roots, Some((2.0, 4.0)));
        let hit = unit_sphere_at_3().intersect(&ray, 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.t, 2.0);
        assert_eq!(hit.point, Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(hit.normal, Vec3::new(-1.0, 0.0, 0.0));
        assert_eq!(crate::math::reflect(ray.dir, hit.normal), Vec3::new(-1.0, 0.0, 0.0));
    }

    #[test]
    fn worked_example_miss() {
        let ray = Ray::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0));
        let q = unit_sphere_at_3().quadratic(&ray);
        assert_eq!((q.a, q.b, q.c), (5.0, -6.0, 8.0));
        assert!((q.discriminant - -124.0).abs() < 1e-4, "{}", q.discriminant);
        // The robust form rounds differently; the textbook's from the coefficients is exact.
        assert_ne!(q.discriminant, -124.0);
        assert_eq!(q.textbook_discriminant(), -124.0);
        assert_eq!(q.roots, None);
        assert!(unit_sphere_at_3().intersect(&ray, 0.0, f32::INFINITY).is_none());
    }

    #[test]
    fn non_unit_direction_gives_same_point() {
        let s = unit_sphere_at_3();
        let h1 = s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 0.0, f32::INFINITY).unwrap();
        let h2 = s
            .intersect(&Ray::new(Vec3::ZERO, Vec3::X * 10.0), 0.0, f32::INFINITY)
            .unwrap();
        assert!((h2.t - 0.2).abs() < 1e-6);
        assert_eq!(h1.point, h2.point);
    }

    #[test]
    fn inside_sphere_takes_far_root() {
        let s = unit_sphere_at_3();
        let hit = s
            .intersect(&Ray::new(Vec3::new(3.0, 0.0, 0.0), Vec3::Y), 0.0, f32::INFINITY)
            .unwrap();
        assert_eq!(hit.t, 1.0);
        assert_eq!(hit.normal, Vec3::Y);
    }

    #[test]
    fn t_range_is_respected() {
        let s = unit_sphere_at_3();
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert_eq!(s.intersect_t(&ray, 0.0, 1.9), None);
        assert_eq!(s.intersect_t(&ray, 2.5, 10.0), Some(4.0));
        assert_eq!(s.intersect_t(&ray, 4.5, 10.0), None);
        // Behind the ray.
        assert_eq!(s.intersect_t(&Ray::new(Vec3::ZERO, -Vec3::X), 0.0, f32::INFINITY), None);
    }

    #[test]
    fn tiny_distant_sphere_is_hit_accurately() {
        // b^2 - 4ac in f32 would be pure cancellation noise here.
        let s = Sphere::new(Vec3::new(0.0, 0.0, -1.0e4), 1.0e-2);
        let ray = Ray::new(Vec3::ZERO, Vec3::new(0.0, 0.5e-6, -1.0));
        let t = s.intersect_t(&ray, 0.0, f32::INFINITY).expect("should hit");
        assert!((t - (1.0e4 - 1.0e-2)).abs() < 0.05, "t = {t}");
    }

    #[test]
    fn quad_hits_inside_only() {
        let q = Quad::new(
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
        )
        .unwrap();
        let down = Ray::new(Vec3::new(0.5, 2.0, 0.5), -Vec3::Y);
        let hit = q.intersect(&down, 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.t, 2.0);
        assert_eq!(hit.point, Vec3::new(0.5, 0.0, 0.5));
        assert!((hit.normal - -Vec3::Y).length() < 1e-6, "u x v = x cross z = -y");
        let outside = Ray::new(Vec3::new(1.5, 2.0, 0.5), -Vec3::Y);
        assert!(q.intersect(&outside, 0.0, f32::INFINITY).is_none());
        let parallel = Ray::new(Vec3::new(0.0, 0.0, 0.0), Vec3::X);
        assert!(q.intersect(&parallel, 0.0, f32::INFINITY).is_none());
        assert!(Quad::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0).is_none());
        assert!((q.area() - 4.0).abs() < 1e-6);
    }

    #[test]
    fn plane_hit_and_parallel_miss() {
        let p = Plane::new(Vec3::ZERO, Vec3::Y * 3.0).unwrap();
        let hit = p
            .intersect(
                &Ray::new(Vec3::new(5.0, 4.0, -2.0), Vec3::new(0.0, -2.0, 0.0)),
                0.0,
                f32::INFINITY,
            )
            .unwrap();
        assert_eq!(hit.t, 2.0);
        assert!((hit.point - Vec3::new(5.0, 0.0, -2.0)).length() < 1e-5);
        assert_eq!(hit.point.y, 0.0);
        assert!(p.intersect(&Ray::new(Vec3::Y, Vec3::X), 0.0, f32::INFINITY).is_none());
        assert!(Plane::new(Vec3::ZERO, Vec3::ZERO).is_none());
    }

    /// f64 reference for the nearest hit, by the textbook formula.
    fn reference_t(o: [f64; 3], d: [f64; 3], c: [f64; 3], r: f64) -> Option<f64> {
        let m = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
        let dot = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        let a = dot(d, d);
        let b = 2.0 * dot(d, m);
        let cc = dot(m, m) - r * r;
        let disc = b * b - 4.0 * a * cc;
        if disc < 0.0 {
            return None;
        }
        let t0 = (-b - disc.sqrt()) / (2.0 * a);
        let t1 = (-b + disc.sqrt()) / (2.0 * a);
        [t0, t1].into_iter().find(|&t| t >= 0.0)
    }

    /// The 4-wide sphere test gives the scalar test's answer, bit for bit, lane by lane
    /// (including empty lanes, rays from inside and ranges that cut off a root).
    #[test]
    fn sphere4_matches_scalar_bit_for_bit() {
        let mut rng = crate::sampling::Rng::new(11, 3);
        let mut f = || rng.next_f32();
        for k in 0..20000 {
            let mut block = Sphere4::EMPTY;
            let mut spheres = Vec::new();
            for lane in 0..(1 + k % 4) {
                let s = Sphere::new(
                    Vec3::new(f() * 8.0 - 4.0, f() * 8.0 - 4.0, f() * 8.0 - 4.0),
                    f() * 2.0 + 1e-3,
                );
                block.set(lane, s);
                spheres.push(s);
            }
            let d = Vec3::new(f() - 0.5, f() - 0.5, f() - 0.5) * if k % 3 == 0 { 1e-3 } else { 10.0 };
            let ray = Ray::new(Vec3::new(f() * 8.0 - 4.0, f() * 8.0 - 4.0, f() * 8.0 - 4.0), d);
            let (t_min, t_max) = if k % 5 == 0 {
                (0.0, f() * 3.0)
            } else {
                (1e-4 * f(), f32::INFINITY)
            };
            let (mask, t) = block.intersect_t(&ray, t_min, t_max);
            for lane in 0..4 {
                let scalar = spheres.get(lane).and_then(|s| s.intersect_t(&ray, t_min, t_max));
                assert_eq!(mask & (1 << lane) != 0, scalar.is_some(), "case {k} lane {lane}");
                if let Some(ts) = scalar {
                    assert_eq!(ts.to_bits(), t[lane].to_bits(), "case {k} lane {lane}");
                    assert_eq!(block.sphere(lane), spheres[lane]);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Random rays against random spheres agree with an f64 reference wherever the
        /// answer is not a grazing hit (where hit or miss is legitimately ambiguous).
        #[test]
        fn sphere_agrees_with_f64(
            o in prop::array::uniform3(-50.0f32..50.0),
            d in prop::array::uniform3(-3.0f32..3.0),
            c in prop::array::uniform3(-50.0f32..50.0),
            r in 0.01f32..20.0,
        ) {
            let dv = Vec3::from(d);
            prop_assume!(dv.length() > 1e-2);
            let s = Sphere::new(Vec3::from(c), r);
            let ray = Ray::new(Vec3::from(o), dv);
            let to64 = |v: [f32; 3]| [v[0] as f64, v[1] as f64, v[2] as f64];
            let reference = reference_t(to64(o), to64(d), to64(c), r as f64);
            // Skip near-tangent rays and rays starting on the surface.
            let m = Vec3::from(o) - Vec3::from(c);
            let l = m - (dv.dot(m) / dv.dot(dv)) * dv;
            prop_assume!((l.length() - r).abs() > 1e-3 * (r + m.length()));
            prop_assume!((m.length() - r).abs() > 1e-3 * (r + m.length()));
            let got = s.intersect_t(&ray, 0.0, f32::INFINITY);
            match (got, reference) {
                (None, None) => {}
                (Some(t), Some(tr)) => {
                    let p = ray.at(t);
                    let err = ((p - Vec3::from(c)).length() - r).abs();
                    prop_assert!(err <= 1e-4 * (r + Vec3::from(c).abs().max_element() + Vec3::from(o).abs().max_element()),
                        "point off the sphere by {err}");
                    prop_assert!(((t as f64) - tr).abs() <= 1e-4 * tr.abs().max(1.0), "t {t} vs {tr}");
                }
                (g, r) => prop_assert!(false, "glint {:?} vs reference {:?}", g, r),
            }
        }
    }
}
