//! Debug views: what the first hit of a camera ray is, without any light transport.
//! `Normals` shows the shading normal mapped to colour, (n + 1) / 2; `Depth` the distance
//! from the eye. Both are black on a miss.

use super::{Observer, SegmentKind};
use crate::geometry::hit::Hit;
use crate::geometry::ray::Ray;
use crate::scene::Scene;
use glam::Vec3;

/// The shading normal at the first hit, as a colour in [0, 1].
pub(super) fn normals<O: Observer>(scene: &Scene, ray: &Ray, obs: &mut O) -> Vec3 {
    first_hit_view(scene, ray, obs, |hit| (hit.surface.shading_normal + Vec3::ONE) * 0.5)
}

/// The distance from the ray's origin to the first hit, in scene units.
pub(super) fn depth<O: Observer>(scene: &Scene, ray: &Ray, obs: &mut O) -> Vec3 {
    first_hit_view(scene, ray, obs, |hit| Vec3::splat(hit.surface.t * ray.dir.length()))
}

/// Traces one primary segment and shows `view` of its hit (zero on a miss).
#[inline]
fn first_hit_view<O: Observer>(scene: &Scene, ray: &Ray, obs: &mut O, view: impl Fn(&Hit) -> Vec3) -> Vec3 {
    let seg = obs.begin_segment(None, SegmentKind::Primary, 1, ray, Vec3::ONE);
    obs.count_rays(1);
    let value = match scene.intersect(ray, 0.0, f32::INFINITY) {
        Some(hit) => {
            obs.hit(seg, &hit);
            view(&hit)
        }
        None => {
            obs.miss(seg, Vec3::ZERO);
            Vec3::ZERO
        }
    };
    obs.end_segment(seg, value);
    value
}
