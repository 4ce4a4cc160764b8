//! A scene: objects (a shape with a material), lights, a sky. Built in code or by a loader.
//!
//! The nearest hit is found by testing every object (the naive loop, O(objects) per ray);
//! the acceleration structure replaces exactly [`Scene::intersect`] and [`Scene::occluded`].

use crate::light::Light;
use crate::material::Material;
use crate::ray::Ray;
use crate::shape::{Shape, Sphere, SurfaceHit};
use crate::sky::Sky;
use glam::Vec3;

/// Index of a material in [`Scene::materials`].
pub type MaterialId = u32;
/// Index of an object in [`Scene::objects`].
pub type ObjectId = u32;
/// Index of a light in [`Scene::lights`].
pub type LightId = u32;

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    pub shape: Shape,
    pub material: MaterialId,
    /// The area light this object is the visible surface of, if any.
    pub light: Option<LightId>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct NamedLight {
    pub name: String,
    pub light: Light,
    /// The object that makes an area light visible (to the camera, mirrors and glass).
    pub object: Option<ObjectId>,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    pub objects: Vec<Object>,
    pub materials: Vec<Material>,
    pub material_names: Vec<String>,
    pub lights: Vec<NamedLight>,
    pub sky: Sky,
    /// Constant ambient light added to diffuse surfaces (Whitted's ambient term); zero by
    /// default, because it is not physical.
    pub ambient: Vec3,
}

/// A hit on an object of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub object: ObjectId,
    pub surface: SurfaceHit,
}

impl Scene {
    pub fn new() -> Scene {
        Scene::default()
    }

    pub fn add_material(&mut self, name: impl Into<String>, material: Material) -> MaterialId {
        self.materials.push(material);
        self.material_names.push(name.into());
        (self.materials.len() - 1) as MaterialId
    }

    pub fn material_id(&self, name: &str) -> Option<MaterialId> {
        self.material_names
            .iter()
            .position(|n| n == name)
            .map(|i| i as MaterialId)
    }

    pub fn add_object(&mut self, name: impl Into<String>, shape: Shape, material: MaterialId) -> ObjectId {
        self.objects.push(Object {
            name: name.into(),
            shape,
            material,
            light: None,
        });
        (self.objects.len() - 1) as ObjectId
    }

    /// Adds a light. Area lights (sphere, quad) also get an emissive object so that the
    /// camera, mirrors and glass see them.
    pub fn add_light(&mut self, name: impl Into<String>, light: Light) -> LightId {
        let name = name.into();
        let id = self.lights.len() as LightId;
        let object = match light {
            Light::Sphere { sphere, radiance } => Some((Shape::Sphere(sphere), radiance)),
            Light::Quad { quad, radiance } => Some((Shape::Quad(quad), radiance)),
            Light::Point { .. } | Light::Directional { .. } => None,
        }
        .map(|(shape, radiance)| {
            let m = self.add_material(format!("{name} (emitter)"), Material::Emissive { radiance });
            let o = self.add_object(name.clone(), shape, m);
            self.objects[o as usize].light = Some(id);
            o
        });
        self.lights.push(NamedLight { name, light, object });
        id
    }

    /// Convenience for code and tests: a sphere with a material.
    pub fn add_sphere(&mut self, name: impl Into<String>, center: Vec3, radius: f32, material: MaterialId) -> ObjectId {
        self.add_object(name, Shape::Sphere(Sphere::new(center, radius)), material)
    }

    /// The nearest hit with t in [t_min, t_max] over all objects.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        for (i, obj) in self.objects.iter().enumerate() {
            if let Some(surface) = obj.shape.intersect(ray, t_min, t_best) {
                t_best = surface.t;
                best = Some(Hit {
                    object: i as ObjectId,
                    surface,
                });
            }
        }
        best
    }

    /// Any hit with t in [t_min, t_max], skipping object `ignore` (the light being sampled):
    /// returns the first blocker found, so shadow rays stop early.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32, ignore: Option<ObjectId>) -> Option<ObjectId> {
        self.objects
            .iter()
            .enumerate()
            .find(|(i, obj)| Some(*i as ObjectId) != ignore && obj.shape.intersect(ray, t_min, t_max).is_some())
            .map(|(i, _)| i as ObjectId)
    }

    /// Bounds of all bounded objects, `None` when there are none.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.objects
            .iter()
            .filter_map(|o| o.shape.bounds())
            .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Texture;

    fn two_spheres() -> Scene {
        let mut s = Scene::new();
        let m = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        s.add_sphere("far", Vec3::new(10.0, 0.0, 0.0), 1.0, m);
        s.add_sphere("near", Vec3::new(3.0, 0.0, 0.0), 1.0, m);
        s
    }

    #[test]
    fn nearest_hit_over_objects() {
        let s = two_spheres();
        let hit = s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.object, 1);
        assert_eq!(hit.surface.t, 2.0);
        // Limited t_max: nothing.
        assert!(s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 0.0, 1.5).is_none());
        // t_min past the near sphere: the far one.
        let far = s.intersect(&Ray::new(Vec3::ZERO, Vec3::X), 5.0, f32::INFINITY).unwrap();
        assert_eq!(far.object, 0);
    }

    #[test]
    fn occlusion_skips_ignored_object() {
        let s = two_spheres();
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert!(s.occluded(&ray, 0.0, 20.0, None).is_some());
        assert_eq!(s.occluded(&ray, 0.0, 20.0, Some(1)), Some(0));
        assert_eq!(s.occluded(&ray, 0.0, 1.0, None), None);
    }

    #[test]
    fn area_light_gets_an_emissive_object() {
        let mut s = Scene::new();
        let id = s.add_light(
            "bulb",
            Light::Sphere {
                sphere: Sphere::new(Vec3::Y * 5.0, 0.5),
                radiance: Vec3::splat(3.0),
            },
        );
        let obj = s.lights[id as usize].object.unwrap();
        assert_eq!(s.objects[obj as usize].light, Some(id));
        assert!(matches!(
            s.materials[s.objects[obj as usize].material as usize],
            Material::Emissive { .. }
        ));
        let p = s.add_light(
            "sun",
            Light::Directional {
                direction: -Vec3::Y,
                irradiance: Vec3::ONE,
            },
        );
        assert_eq!(s.lights[p as usize].object, None);
        assert_eq!(s.objects.len(), 1);
    }
}
