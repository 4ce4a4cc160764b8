//! Integrators: how the colour of a ray is computed.
//!
//! [`Integrator::Whitted`] is the classic recursive ray tracer (Whitted 1980): direct light
//! with shadow rays at diffuse surfaces, recursion for perfect mirrors and for glass
//! (reflection and refraction weighted by the exact Fresnel term). `Normals` and `Depth` are
//! debug views ([`debug`]). The path tracer is [`path`].
//!
//! Every integrator reports what it does to an [`Observer`]. Rendering uses [`NoObserver`],
//! whose empty methods compile away, so the hot path pays nothing and allocates nothing;
//! `glint trace --pixel` uses [`Recorder`] to explain a pixel bounce by bounce.

mod debug;
mod observer;
pub mod path;
mod whitted;

pub use observer::{NoObserver, Observer, Recorder, Segment, SegmentKind, ShadowRay};

use crate::geometry::ray::Ray;
use crate::sampling::Sampler;
use crate::scene::Scene;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    #[default]
    Whitted,
    /// Unidirectional path tracing with next-event estimation and multiple importance
    /// sampling ([`crate::integrator::path`]): the physically based one.
    Path,
    /// Outward geometric normal mapped to colour: (n + 1) / 2. Black on a miss.
    Normals,
    /// Distance from the eye to the first hit, in scene units. Zero on a miss.
    Depth,
}

impl Integrator {
    pub const NAMES: [&'static str; 4] = ["whitted", "path", "normals", "depth"];

    pub fn name(&self) -> &'static str {
        match self {
            Integrator::Whitted => "whitted",
            Integrator::Path => "path",
            Integrator::Normals => "normals",
            Integrator::Depth => "depth",
        }
    }

    pub fn from_name(name: &str) -> Option<Integrator> {
        match name.to_ascii_lowercase().as_str() {
            "whitted" => Some(Integrator::Whitted),
            "path" => Some(Integrator::Path),
            "normals" => Some(Integrator::Normals),
            "depth" => Some(Integrator::Depth),
            _ => None,
        }
    }
}

/// The settings an integrator needs per ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSettings {
    /// Maximum number of path segments, counting the primary ray (1 = no reflections).
    pub max_depth: u32,
    /// Relative offset of secondary ray origins (see [`crate::geometry::ray::offset_origin`]); 0 shows acne.
    pub ray_epsilon: f32,
    /// Shadow rays per area light at each diffuse hit.
    pub light_samples: u32,
}

impl Default for TraceSettings {
    fn default() -> TraceSettings {
        TraceSettings {
            max_depth: 8,
            ray_epsilon: 1e-6,
            light_samples: 1,
        }
    }
}

/// The radiance arriving at the camera along a primary ray.
#[inline]
pub fn radiance<S: Sampler, O: Observer>(
    integrator: Integrator,
    scene: &Scene,
    ray: &Ray,
    settings: &TraceSettings,
    rng: &mut S,
    obs: &mut O,
) -> Vec3 {
    match integrator {
        // The renderer builds the light table once per image; a lone ray builds its own.
        Integrator::Path => {
            let lights = path::LightTable::new(scene);
            path::radiance(scene, &lights, ray, settings, rng, obs, &mut Default::default())
        }
        Integrator::Whitted => whitted::whitted(scene, ray, settings, rng, obs),
        Integrator::Normals => debug::normals(scene, ray, obs),
        Integrator::Depth => debug::depth(scene, ray, obs),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shape::{Plane, Shape};
    use crate::light::Light;
    use crate::material::Material;
    use crate::sampling::Rng;
    use crate::texture::Texture;

    /// The radiance `integrator` finds along `ray` with the default settings and seed.
    pub(super) fn shade<O: Observer>(integrator: Integrator, scene: &Scene, ray: &Ray, obs: &mut O) -> Vec3 {
        radiance(
            integrator,
            scene,
            ray,
            &TraceSettings::default(),
            &mut Rng::new(0, 0),
            obs,
        )
    }

    pub(super) fn lit_floor(ambient: Vec3) -> Scene {
        let mut s = Scene::new();
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::splat(0.5)),
            },
        );
        s.add_object("floor", Shape::Plane(Plane::new(Vec3::ZERO, Vec3::Y).unwrap()), white);
        s.add_light(
            "sun",
            Light::Directional {
                direction: -Vec3::Y,
                irradiance: Vec3::splat(std::f32::consts::PI),
            },
        );
        s.ambient = ambient;
        s
    }

    #[test]
    fn debug_integrators() {
        let s = lit_floor(Vec3::ZERO);
        let ray = Ray::new(Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, -2.0, 0.0));
        let n = shade(Integrator::Normals, &s, &ray, &mut NoObserver::default());
        assert_eq!(n, Vec3::new(0.5, 1.0, 0.5));
        let d = shade(Integrator::Depth, &s, &ray, &mut NoObserver::default());
        assert!((d.x - 2.0).abs() < 1e-6);
        let up = Ray::new(Vec3::Y, Vec3::Y);
        assert_eq!(
            shade(Integrator::Depth, &s, &up, &mut NoObserver::default()),
            Vec3::ZERO
        );
        assert_eq!(Integrator::from_name("NORMALS"), Some(Integrator::Normals));
        assert_eq!(Integrator::from_name("path"), Some(Integrator::Path));
        assert_eq!(Integrator::from_name("bidir"), None);
    }
}
