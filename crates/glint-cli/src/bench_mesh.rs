//! The benchmark's use of glint-core's triangle meshes: a triangle scene file becomes one
//! mesh object. Everything that touches the mesh API is here.

use crate::bench_timing::{BenchRay, Kernel, Work, WorkCounter};
use glam::Vec3;
use glint_core::material::Material;
use glint_core::mesh::{Mesh, MeshReport};
use glint_core::scene::{BvhStats, CastHit, Scene};
use glint_core::shape::Shape;
use glint_core::texture::Texture;
use std::sync::Arc;

/// The primitive id of a hit on a mesh: the triangle's index in the input order.
#[inline(always)]
pub fn surface_prim(h: &CastHit) -> u32 {
    h.prim
}

/// What building the mesh said about it.
#[derive(Clone, Debug)]
pub struct MeshInfo {
    /// Memory of the mesh and its BVH ([`Mesh::bytes`]).
    pub bytes: usize,
    pub report: MeshReport,
    pub bvh: BvhStats,
}

/// Builds the mesh (with its BVH) and a scene holding it as its one object.
pub fn mesh_scene(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<(Scene, MeshInfo), String> {
    let (mesh, report) =
        Mesh::new(positions, triangles, None, None).map_err(|e| format!("cannot build the mesh: {e}"))?;
    let info = MeshInfo {
        bytes: mesh.bytes(),
        report,
        bvh: mesh.bvh().stats(),
    };
    let mut scene = Scene::new();
    let m = scene.add_material(
        "white",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(0.8)),
        },
    );
    scene.add_object("mesh", Shape::Mesh(Arc::new(mesh)), m);
    Ok((scene, info))
}

/// The work in the mesh's own BVH per ray (the scene-level counters stop at the mesh
/// object: one box, one node, one primitive test per ray), counted on every `stride`-th
/// ray with [`WorkCounter`], which tells inner nodes from leaves. `None` when the scene's
/// first object is not a mesh.
pub fn count_mesh_work(scene: &Scene, kernel: Kernel, rays: &[BenchRay], stride: usize) -> Option<Work> {
    let Shape::Mesh(mesh) = &scene.objects.first()?.shape else {
        return None;
    };
    let mut w = WorkCounter::default();
    for r in rays.iter().step_by(stride.max(1)) {
        match kernel {
            Kernel::Occlusion => {
                mesh.occluded(&r.ray, r.tmin, r.tmax, &mut w);
            }
            _ => {
                mesh.intersect_counted(&r.ray, r.tmin, r.tmax, &mut w);
            }
        }
        w.end_ray();
    }
    Some(w.work())
}
