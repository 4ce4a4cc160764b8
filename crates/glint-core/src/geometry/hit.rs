//! The records of a ray hit: [`PrimHit`] (the cheap part a shape's intersection test
//! returns), [`SurfaceHit`] (the full local geometry, computed once for the nearest hit) and
//! [`Hit`] (a surface hit on one object of a scene).

use crate::scene::ObjectId;
use glam::{Vec2, Vec3};

/// The geometry of a hit, before any material is looked at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    pub t: f32,
    /// The hit point, re-projected onto the surface to remove most of the error of O + tD.
    pub point: Vec3,
    /// Unit outward (geometric) normal of the surface: the true orientation of the surface,
    /// used for offsets and to tell front from back.
    pub normal: Vec3,
    /// Unit shading normal: the interpolated vertex normal of smooth meshes, else `normal`.
    pub shading_normal: Vec3,
    /// Surface coordinates (world units for analytic shapes; the mesh's uvs, or barycentrics).
    pub uv: Vec2,
    /// Which primitive of the shape was hit: the triangle's index in the mesh's input, else 0.
    pub prim: u32,
    /// Where secondary rays start from (before the offset): `point`, except on smooth
    /// meshes, where it is lifted onto the curved surface that the vertex normals describe
    /// (Hanika 2021, "Hacking the shadow terminator"), so that flat facets do not shadow
    /// themselves where the shading says the surface faces the light.
    pub shading_point: Vec3,
    /// How the point moves with the uv coordinates (dP/du, dP/dv; not normalised): the
    /// tangent frame of normal maps. Spheres, quads and planes have theirs (their uv are in
    /// world units, so these are unit vectors); zero where the shape has no such
    /// parameterisation (meshes without uvs, a sphere's poles, a hit found without uv).
    pub dpdu: Vec3,
    pub dpdv: Vec3,
    /// The mesh's per-vertex colour interpolated (glTF's `COLOR_0`), which multiplies the
    /// material's base colour; white where the shape has none.
    pub color: Vec3,
}

impl SurfaceHit {
    /// A hit on a surface whose shading normal is its geometric normal.
    pub fn flat(t: f32, point: Vec3, normal: Vec3, uv: Vec2) -> SurfaceHit {
        SurfaceHit {
            t,
            point,
            normal,
            shading_normal: normal,
            uv,
            prim: 0,
            shading_point: point,
            dpdu: Vec3::ZERO,
            dpdv: Vec3::ZERO,
            color: Vec3::ONE,
        }
    }
}

/// The cheap part of a hit: the distance, the primitive and two surface parameters
/// (barycentrics for triangles, edge coordinates for quads). [`crate::geometry::shape::Shape::surface`] turns it
/// into a [`SurfaceHit`] once the nearest hit over all objects is known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimHit {
    pub t: f32,
    pub prim: u32,
    pub b1: f32,
    pub b2: f32,
}

impl PrimHit {
    #[inline]
    pub fn at(t: f32) -> PrimHit {
        PrimHit {
            t,
            prim: 0,
            b1: 0.0,
            b2: 0.0,
        }
    }
}

/// The nearest hit as a ray cast reports it, without the surface: which object, which of
/// its primitives (as [`SurfaceHit::prim`] numbers them) and where along the ray. What
/// Embree's `rtcIntersect1` gives; [`crate::scene::Scene::cast`] finds it without building
/// the surface (normals, uv) that shading needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CastHit {
    pub object: ObjectId,
    pub prim: u32,
    pub t: f32,
}

/// A hit on an object of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub object: ObjectId,
    pub surface: SurfaceHit,
}
