//! The light sampler of next-event estimation: lights (and the sky) picked by power from an
//! alias table, then sampled as seen from the shading point.

use crate::light::Light;
use crate::math::luminance;
use crate::sampling::distribution::AliasTable;
use crate::scene::{LightId, ObjectId, Scene};
use glam::Vec3;

/// What a light pick refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Pick {
    Light(LightId),
    Sky,
}

/// Lights picked by power: a discrete distribution over the scene's lights and the sky.
#[derive(Clone, Debug)]
pub struct LightTable {
    table: Option<AliasTable>,
    picks: Vec<Pick>,
    /// Probability of picking each of `scene.lights`, and the sky.
    light_pmf: Vec<f32>,
    sky_pmf: f32,
}

impl LightTable {
    /// Weights each light by its power (luminance). Lights at infinity (directional, the
    /// sky) get their power through the disc of the scene's bounding sphere.
    pub fn new(scene: &Scene) -> LightTable {
        let radius = scene
            .bounds()
            .map_or(1.0, |(lo, hi)| (0.5 * (hi - lo).length()).max(1e-3));
        let cross_section = std::f32::consts::PI * radius * radius;
        let lum = |c: Vec3| luminance(c).max(0.0);
        let mut weights = Vec::new();
        let mut picks = Vec::new();
        for (i, l) in scene.lights.iter().enumerate() {
            let p = match l.light {
                Light::Directional { irradiance, .. } => lum(irradiance) * cross_section,
                ref other => lum(other.power()),
            };
            if p.is_finite() && p > 0.0 {
                weights.push(p);
                picks.push(Pick::Light(i as LightId));
            }
        }
        let sky = scene.sky.mean_radiance();
        let sky_power = lum(sky) * std::f32::consts::PI * cross_section * 4.0;
        if sky_power.is_finite() && sky_power > 0.0 {
            weights.push(sky_power);
            picks.push(Pick::Sky);
        }
        let mut light_pmf = vec![0.0; scene.lights.len()];
        let mut sky_pmf = 0.0;
        let table = if weights.is_empty() {
            None
        } else {
            let t = AliasTable::new(&weights);
            for (k, pick) in picks.iter().enumerate() {
                match *pick {
                    Pick::Light(i) => light_pmf[i as usize] = t.pmf(k),
                    Pick::Sky => sky_pmf = t.pmf(k),
                }
            }
            Some(t)
        };
        LightTable {
            table,
            picks,
            light_pmf,
            sky_pmf,
        }
    }

    fn pick(&self, u: f32) -> Option<(Pick, f32)> {
        let t = self.table.as_ref()?;
        let (k, pmf) = t.sample(u);
        Some((self.picks[k], pmf))
    }

    /// Probability of picking light `id`.
    pub fn light_pmf(&self, id: LightId) -> f32 {
        self.light_pmf.get(id as usize).copied().unwrap_or(0.0)
    }

    /// Probability of picking the sky.
    pub fn sky_pmf(&self) -> f32 {
        self.sky_pmf
    }
}

/// One light sample for next-event estimation: a light picked by power, then a direction
/// towards it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightDraw {
    /// Unit direction from the shading point towards the light.
    pub wi: Vec3,
    /// Distance to the sampled point on the light; infinite for the sky and directional lights.
    pub distance: f32,
    /// Incident radiance divided by the solid-angle density (see [`crate::light::LightSample`]).
    pub incident: Vec3,
    /// Solid-angle density of `wi` given the pick; infinite for delta lights.
    pub pdf: f32,
    /// Probability of the pick.
    pub pmf: f32,
    /// The object the shadow ray must skip (see [`crate::scene::NamedLight::shadow_ignore`]).
    pub ignore: Option<ObjectId>,
    /// The light picked; `None` for the sky.
    pub light: Option<LightId>,
}

impl LightTable {
    /// Picks a light (or the sky) by power with `u_pick` and samples a direction towards it
    /// from `p` with `u`, the lights as they are at `time`. `None` when there is no light or
    /// the pick cannot reach `p`.
    #[inline]
    pub fn sample(&self, scene: &Scene, p: Vec3, time: f32, u_pick: f32, u: [f32; 2]) -> Option<LightDraw> {
        let (pick, pmf) = self.pick(u_pick)?;
        match pick {
            Pick::Light(id) => {
                let nl = &scene.lights[id as usize];
                scene.light_at(id, time).sample(p, u).map(|ls| LightDraw {
                    wi: ls.wi,
                    distance: ls.distance,
                    incident: ls.incident,
                    pdf: ls.pdf,
                    pmf,
                    ignore: nl.shadow_ignore(),
                    light: Some(id),
                })
            }
            Pick::Sky => {
                let (wi, le, pdf) = scene.sky.sample(u);
                (pdf > 0.0).then(|| LightDraw {
                    wi,
                    distance: f32::INFINITY,
                    incident: le / pdf,
                    pdf,
                    pmf,
                    ignore: None,
                    light: None,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::shape::{Shape, Sphere};
    use crate::material::Material;
    use crate::sky::Sky;
    use crate::texture::Texture;

    /// Two point lights, one three times as bright, and a black sky.
    fn two_lamps() -> Scene {
        let mut s = Scene::new();
        let white = s.add_material(
            "white",
            Material::Diffuse {
                albedo: Texture::Constant(Vec3::ONE),
            },
        );
        s.add_object("ball", Shape::Sphere(Sphere::new(Vec3::ZERO, 1.0)), white);
        for (name, power) in [("dim", 1.0), ("bright", 3.0)] {
            s.add_light(
                name,
                Light::Point {
                    position: Vec3::new(0.0, 5.0, 0.0),
                    intensity: Vec3::splat(power),
                },
            );
        }
        s.sky = Sky::Constant(Vec3::ZERO);
        s
    }

    #[test]
    fn lights_are_picked_by_power() {
        let scene = two_lamps();
        let table = LightTable::new(&scene);
        assert!((table.light_pmf(0) - 0.25).abs() < 1e-6 && (table.light_pmf(1) - 0.75).abs() < 1e-6);
        assert_eq!(table.sky_pmf(), 0.0);
        let p = Vec3::new(0.0, 2.0, 0.0);
        let picks: Vec<LightDraw> = (0..1000)
            .filter_map(|i| table.sample(&scene, p, 0.0, (i as f32 + 0.5) / 1000.0, [0.5, 0.5]))
            .collect();
        assert_eq!(picks.len(), 1000);
        let bright = picks.iter().filter(|d| d.light == Some(1)).count();
        assert!((bright as f32 / 1000.0 - 0.75).abs() < 0.01, "{bright}");
        let d = picks[0];
        assert_eq!(d.wi, Vec3::Y);
        assert!((d.distance - 3.0).abs() < 1e-6 && d.pdf.is_infinite());
        assert_eq!(d.ignore, None, "a point light has no surface to skip");
    }

    #[test]
    fn convex_emitters_skip_their_own_object() {
        let mut scene = two_lamps();
        let ball = scene.add_sphere("lamp", Vec3::new(3.0, 0.0, 0.0), 0.5, 0);
        let id = scene.add_emitter(ball, Vec3::ONE, false).unwrap();
        let lamp = &scene.lights[id as usize];
        assert!(!lamp.light.shadows_itself());
        assert_eq!(lamp.shadow_ignore(), Some(ball));
        // A mesh can shadow itself (a lamp with a shade): its shadow rays test it too.
        let tri = crate::light::MeshEmitter::new(vec![[Vec3::ZERO, Vec3::X, Vec3::Y]], Vec3::ONE, false).unwrap();
        assert!(Light::Mesh(std::sync::Arc::new(tri)).shadows_itself());
    }
}
