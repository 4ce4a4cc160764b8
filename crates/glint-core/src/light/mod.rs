//! Lights: point, spot and directional lights (delta lights: hard shadows) and area lights
//! on spheres (sampled by the cone they subtend), quads and triangle meshes (sampled by
//! area), which cast soft shadows. The sky ([`crate::sky`]) is the scene's one infinite
//! light.
//!
//! Every sample reports its solid-angle pdf, and [`Light::pdf`] gives the same density for a
//! direction found another way (a BSDF sample that hit the light): multiple importance
//! sampling needs both.

mod table;

pub use table::{LightDraw, LightTable};

use crate::geometry::shape::{Quad, Shape, Sphere};
use crate::image_texture::ImageTexture;
use crate::sampling::{sample_cone, sample_sphere};
use glam::{Affine3A, Vec2, Vec3};
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Radiant intensity `intensity` (W/sr) from a point: irradiance falls as 1/d^2.
    Point { position: Vec3, intensity: Vec3 },
    /// A point that shines `intensity` (W/sr) inside a cone around `direction` (unit): full
    /// inside `cos_falloff_start`, smoothly (smoothstep in cos) down to zero at
    /// `cos_cutoff` (pbrt-v4's spot light).
    Spot {
        position: Vec3,
        direction: Vec3,
        intensity: Vec3,
        cos_falloff_start: f32,
        cos_cutoff: f32,
    },
    /// Triangles (any mesh, placed in the world) that emit `radiance`, sampled by area.
    Mesh(Arc<MeshEmitter>),
    /// Light arriving from infinitely far along `direction` (the way the light travels,
    /// unit length), with `irradiance` on a surface facing it.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// A sphere that emits `radiance` from every point of its surface.
    Sphere { sphere: Sphere, radiance: Vec3 },
    /// A parallelogram that emits `radiance` from its front side (the side u x v points to).
    Quad { quad: Quad, radiance: Vec3 },
}

/// One sample of the light arriving at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the shading point towards the light.
    pub wi: Vec3,
    /// Distance to the sampled point on the light (the shadow ray's t_max); infinite for
    /// directional lights.
    pub distance: f32,
    /// Incident radiance divided by the sampling density (solid-angle measure), so that
    /// irradiance = incident * cos(theta_i). For point and directional lights it is the
    /// irradiance on a surface facing the light.
    pub incident: Vec3,
    /// The solid-angle density of `wi`; infinite for delta lights (point, spot,
    /// directional), which no BSDF sample can hit.
    pub pdf: f32,
}

/// An emitting triangle mesh in world space, with its triangles' areas for sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshEmitter {
    triangles: Vec<[Vec3; 3]>,
    /// Running sum of the triangle areas, normalised to end at 1.
    cdf: Vec<f32>,
    area: f32,
    /// The emitted radiance; with `texture`, the factor its texels are multiplied by.
    pub radiance: Vec3,
    /// Emits from both sides; otherwise only from the front (counter-clockwise winding).
    pub two_sided: bool,
    /// Radiance that varies over the surface: `radiance` x the image's colour at the
    /// point's uv. `None` (no cost) for constant emitters.
    texture: Option<EmissionTexture>,
}

/// An emitter's image and its triangles' corner uvs (in the order of its triangles).
#[derive(Clone, Debug, PartialEq)]
struct EmissionTexture {
    image: Arc<ImageTexture>,
    uvs: Vec<[Vec2; 3]>,
    /// The image's mean colour (for the light's power).
    mean: Vec3,
}

impl MeshEmitter {
    /// `None` when the shape has no area (no triangles, or all degenerate).
    pub fn new(triangles: Vec<[Vec3; 3]>, radiance: Vec3, two_sided: bool) -> Option<MeshEmitter> {
        let mut sum = 0.0f64;
        let mut cdf = Vec::with_capacity(triangles.len());
        for t in &triangles {
            let a = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length() as f64;
            sum += if a.is_finite() { a } else { 0.0 };
            cdf.push(sum);
        }
        if sum.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let cdf = cdf.into_iter().map(|c| (c / sum) as f32).collect();
        Some(MeshEmitter {
            triangles,
            cdf,
            area: sum as f32,
            radiance,
            two_sided,
            texture: None,
        })
    }

    /// An emitter whose radiance is `radiance` x `image` at the surface's uv: `uvs` holds
    /// each triangle's corner uvs, in the order of `triangles`. `None` when the shape has no
    /// area or the uvs do not match the triangles.
    pub fn textured(
        triangles: Vec<[Vec3; 3]>,
        uvs: Vec<[Vec2; 3]>,
        radiance: Vec3,
        image: Arc<ImageTexture>,
        two_sided: bool,
    ) -> Option<MeshEmitter> {
        if uvs.len() != triangles.len() {
            return None;
        }
        let mut e = MeshEmitter::new(triangles, radiance, two_sided)?;
        let mean = image.mean().truncate();
        e.texture = Some(EmissionTexture { image, uvs, mean });
        Some(e)
    }

    /// The emitter of a shape placed in the world by `world_from_local` (meshes and
    /// instances of meshes; quads become two triangles).
    pub fn from_shape(
        shape: &Shape,
        world_from_local: Affine3A,
        radiance: Vec3,
        two_sided: bool,
    ) -> Option<MeshEmitter> {
        let mut tris = Vec::new();
        collect_triangles(shape, world_from_local, &mut tris);
        MeshEmitter::new(tris, radiance, two_sided)
    }

    /// [`MeshEmitter::from_shape`] with radiance `radiance` x `image` at the surface's uv
    /// (the uvs the shape's hits report).
    pub fn from_shape_textured(
        shape: &Shape,
        world_from_local: Affine3A,
        radiance: Vec3,
        image: Arc<ImageTexture>,
        two_sided: bool,
    ) -> Option<MeshEmitter> {
        let (mut tris, mut uvs) = (Vec::new(), Vec::new());
        collect_triangles(shape, world_from_local, &mut tris);
        collect_uvs(shape, &mut uvs);
        MeshEmitter::textured(tris, uvs, radiance, image, two_sided)
    }

    /// Whether the radiance varies over the surface (a texture).
    pub fn is_textured(&self) -> bool {
        self.texture.is_some()
    }

    /// A textured emitter's image: its colour at the surface's uv times `radiance` is the
    /// radiance (`glint convert` writes it out as a texture).
    pub fn texture_image(&self) -> Option<&Arc<ImageTexture>> {
        self.texture.as_ref().map(|t| &t.image)
    }

    /// A textured emitter's corner uvs, one triple per triangle in the order of its
    /// triangles (the GPU kernel interpolates them at the points it samples).
    pub fn triangle_uvs(&self) -> Option<&[[Vec2; 3]]> {
        self.texture.as_ref().map(|t| t.uvs.as_slice())
    }

    /// The radiance at surface coordinates `uv` (before the one-sided test).
    #[inline]
    pub fn radiance_at(&self, uv: Vec2) -> Vec3 {
        match self.texture {
            None => self.radiance,
            Some(ref t) => (self.radiance * t.image.eval(uv).truncate()).max(Vec3::ZERO),
        }
    }

    /// The mean radiance over the surface's texture (the radiance when untextured).
    pub fn mean_radiance(&self) -> Vec3 {
        match self.texture {
            None => self.radiance,
            Some(ref t) => (self.radiance * t.mean).max(Vec3::ZERO),
        }
    }

    pub fn area(&self) -> f32 {
        self.area
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// A point on the surface, uniform by area: (point, unit geometric normal, triangle,
    /// barycentrics (b1, b2)).
    fn sample_point(&self, u: [f32; 2]) -> (Vec3, Vec3, usize, f32, f32) {
        let i = self.cdf.partition_point(|&c| c <= u[0]).min(self.triangles.len() - 1);
        // Reuse u[0] within the chosen triangle's share of [0, 1).
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let w = self.cdf[i] - lo;
        let u0 = if w > 0.0 {
            ((u[0] - lo) / w).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let [a, b, c] = self.triangles[i];
        // Uniform on a triangle: the square-root map (Shirley's).
        let s = u0.sqrt();
        let (b1, b2) = (1.0 - s, u[1] * s);
        let p = a * (1.0 - b1 - b2) + b * b1 + c * b2;
        let n = (b - a).cross(c - a).normalize_or_zero();
        (p, n, i, b1, b2)
    }

    /// Samples a point by area and converts to solid angle as seen from `p`.
    #[inline]
    fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        let (q, n, i, b1, b2) = self.sample_point(u);
        let (wi, distance, d2) = towards(p, q)?;
        let radiance = match self.texture {
            None => self.radiance,
            Some(ref t) => {
                let [ta, tb, tc] = t.uvs[i];
                self.radiance_at(ta * (1.0 - b1 - b2) + tb * b1 + tc * b2)
            }
        };
        let le = one_sided(radiance, n, -wi, self.two_sided);
        let cos_light = n.dot(wi).abs();
        if le == Vec3::ZERO || cos_light <= 0.0 {
            return None;
        }
        let pdf = d2 / (self.area * cos_light);
        if !pdf.is_finite() {
            return None;
        }
        Some(LightSample {
            wi,
            distance,
            incident: le / pdf,
            pdf,
        })
    }
}

/// An emitting shape's world-space triangles, in the order [`MeshEmitter::from_shape`]
/// takes them (what the GPU's emitter tables follow too).
pub fn shape_triangles(shape: &Shape) -> Vec<[Vec3; 3]> {
    let mut out = Vec::new();
    collect_triangles(shape, Affine3A::IDENTITY, &mut out);
    out
}

fn collect_triangles(shape: &Shape, m: Affine3A, out: &mut Vec<[Vec3; 3]>) {
    match shape {
        Shape::Mesh(mesh) => out.extend(mesh.triangles().map(|t| t.map(|v| m.transform_point3(v)))),
        Shape::Instance(inst) => collect_triangles(&inst.shape, m * inst.world_from_local(), out),
        Shape::Quad(q) => {
            let c = [q.corner, q.corner + q.u, q.corner + q.u + q.v, q.corner + q.v].map(|v| m.transform_point3(v));
            out.push([c[0], c[1], c[2]]);
            out.push([c[0], c[2], c[3]]);
        }
        Shape::Sphere(_) | Shape::Plane(_) | Shape::Moving(_) => {}
    }
}

/// The corner uvs of the triangles [`collect_triangles`] finds, in its order.
fn collect_uvs(shape: &Shape, out: &mut Vec<[Vec2; 3]>) {
    match shape {
        Shape::Mesh(mesh) => out.extend(mesh.triangle_uvs()),
        Shape::Instance(inst) => collect_uvs(&inst.shape, out),
        Shape::Quad(q) => {
            let (a, b) = (q.u.length(), q.v.length());
            let c = [Vec2::ZERO, Vec2::new(a, 0.0), Vec2::new(a, b), Vec2::new(0.0, b)];
            out.push([c[0], c[1], c[2]]);
            out.push([c[0], c[2], c[3]]);
        }
        Shape::Sphere(_) | Shape::Plane(_) | Shape::Moving(_) => {}
    }
}

/// Radiance leaving an area light's surface with unit normal `n` towards `w` (pointing
/// away from the surface).
#[inline]
fn one_sided(radiance: Vec3, n: Vec3, w: Vec3, two_sided: bool) -> Vec3 {
    if two_sided || n.dot(w) > 0.0 {
        radiance
    } else {
        Vec3::ZERO
    }
}

/// The unit direction, distance and squared distance from `p` to `q`; `None` when they
/// coincide or the distance is not a number.
#[inline]
fn towards(p: Vec3, q: Vec3) -> Option<(Vec3, f32, f32)> {
    let d = q - p;
    let d2 = d.length_squared();
    if d2.is_nan() || d2 <= 0.0 {
        return None;
    }
    let distance = d2.sqrt();
    Some((d / distance, distance, d2))
}

/// Samples the cone a sphere subtends from `p`: uniform in solid angle. `None` inside it.
#[inline]
fn sample_sphere_light(sphere: &Sphere, radiance: Vec3, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
    let to_c = sphere.center - p;
    let dc2 = to_c.length_squared();
    let r2 = sphere.radius * sphere.radius;
    if dc2 <= r2 {
        return None;
    }
    let dc = dc2.sqrt();
    let axis = to_c / dc;
    // Sample the cone the sphere subtends: uniform in solid angle.
    let sin2_max = r2 / dc2;
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    let one_minus_cos_max = sin2_max / (1.0 + cos_max);
    let (wi, _) = sample_cone(axis, one_minus_cos_max, u);
    let pdf = 1.0 / (2.0 * std::f32::consts::PI * one_minus_cos_max);
    let ray = crate::geometry::ray::Ray::new(p, wi);
    // The sampled direction may graze the rim and miss by rounding: use the
    // tangent distance then.
    let distance = sphere
        .intersect_t(&ray, 0.0, f32::INFINITY)
        .unwrap_or((dc2 - r2).sqrt());
    Some(LightSample {
        wi,
        distance,
        incident: radiance / pdf,
        pdf,
    })
}

/// pbrt-v4's spot falloff: smoothstep in cos(theta) between the cutoff and the falloff start.
#[inline]
fn spot_falloff(cos: f32, cos_falloff_start: f32, cos_cutoff: f32) -> f32 {
    if cos >= cos_falloff_start {
        return 1.0;
    }
    if cos <= cos_cutoff || cos_falloff_start <= cos_cutoff {
        return 0.0;
    }
    let t = (cos - cos_cutoff) / (cos_falloff_start - cos_cutoff);
    t * t * (3.0 - 2.0 * t)
}

impl Light {
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Spot { .. } => "spot",
            Light::Mesh(_) => "mesh",
            Light::Directional { .. } => "directional",
            Light::Sphere { .. } => "sphere",
            Light::Quad { .. } => "quad",
        }
    }

    /// True for lights that need several samples to estimate (they cast soft shadows).
    pub fn is_area(&self) -> bool {
        matches!(self, Light::Sphere { .. } | Light::Quad { .. } | Light::Mesh(_))
    }

    /// Samples the light as seen from point `p`. `None` when the light cannot reach `p`
    /// at all (behind a one-sided quad, or `p` inside a light sphere).
    #[inline]
    pub fn sample(&self, p: Vec3, u: [f32; 2]) -> Option<LightSample> {
        match *self {
            Light::Point { position, intensity } => {
                let (wi, distance, d2) = towards(p, position)?;
                Some(LightSample {
                    wi,
                    distance,
                    incident: intensity / d2,
                    pdf: f32::INFINITY,
                })
            }
            Light::Spot {
                position,
                direction,
                intensity,
                cos_falloff_start,
                cos_cutoff,
            } => {
                let (wi, distance, d2) = towards(p, position)?;
                let f = spot_falloff(direction.dot(-wi), cos_falloff_start, cos_cutoff);
                if f <= 0.0 {
                    return None;
                }
                Some(LightSample {
                    wi,
                    distance,
                    incident: intensity * (f / d2),
                    pdf: f32::INFINITY,
                })
            }
            Light::Mesh(ref m) => m.sample(p, u),
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -direction,
                distance: f32::INFINITY,
                incident: irradiance,
                pdf: f32::INFINITY,
            }),
            Light::Sphere { sphere, radiance } => sample_sphere_light(&sphere, radiance, p, u),
            Light::Quad { quad, radiance } => {
                let q = quad.corner + u[0] * quad.u + u[1] * quad.v;
                let (wi, distance, d2) = towards(p, q)?;
                let cos_light = -quad.normal().dot(wi);
                if cos_light <= 0.0 {
                    return None;
                }
                // Area sampling converted to solid angle: pdf = d^2 / (A cos_light).
                let incident = radiance * (quad.area() * cos_light / d2);
                Some(LightSample {
                    wi,
                    distance,
                    incident,
                    pdf: d2 / (quad.area() * cos_light),
                })
            }
        }
    }

    /// The solid-angle density with which [`Light::sample`] from `p` returns the direction
    /// to `q`, a point on the light with unit geometric normal `n` (found by a BSDF
    /// sample); zero for delta lights.
    pub fn pdf(&self, p: Vec3, q: Vec3, n: Vec3) -> f32 {
        let d = q - p;
        let d2 = d.length_squared();
        if d2.is_nan() || d2 <= 0.0 {
            return 0.0;
        }
        let wi = d / d2.sqrt();
        let area_pdf = |area: f32| {
            let c = n.dot(wi).abs();
            if c > 0.0 && area > 0.0 {
                d2 / (area * c)
            } else {
                0.0
            }
        };
        match *self {
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } => 0.0,
            Light::Sphere { sphere, .. } => {
                let dc2 = (sphere.center - p).length_squared();
                let r2 = sphere.radius * sphere.radius;
                if dc2 <= r2 {
                    return 0.0;
                }
                let sin2_max = r2 / dc2;
                let one_minus_cos_max = sin2_max / (1.0 + (1.0 - sin2_max).max(0.0).sqrt());
                1.0 / (2.0 * std::f32::consts::PI * one_minus_cos_max)
            }
            Light::Quad { quad, .. } => {
                if quad.normal().dot(wi) >= 0.0 {
                    0.0
                } else {
                    area_pdf(quad.area())
                }
            }
            Light::Mesh(ref m) => {
                if !m.two_sided && n.dot(wi) >= 0.0 {
                    0.0
                } else {
                    area_pdf(m.area)
                }
            }
        }
    }

    /// Radiance the light's surface sends from a point with unit geometric normal `n` and
    /// surface coordinates `uv` towards `w` (unit, pointing away from the surface). Zero for
    /// delta lights.
    pub fn emitted(&self, n: Vec3, w: Vec3, uv: Vec2) -> Vec3 {
        match *self {
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } => Vec3::ZERO,
            Light::Sphere { radiance, .. } => one_sided(radiance, n, w, false),
            Light::Quad { radiance, quad } => one_sided(radiance, quad.normal(), w, false),
            Light::Mesh(ref m) => {
                if m.texture.is_none() {
                    one_sided(m.radiance, n, w, m.two_sided)
                } else {
                    one_sided(m.radiance_at(uv), n, w, m.two_sided)
                }
            }
        }
    }

    /// Whether the light's emission depends on the surface coordinates (a textured emitter).
    pub fn reads_uv(&self) -> bool {
        matches!(self, Light::Mesh(m) if m.texture.is_some())
    }

    /// Whether the light's own surface may block a shadow ray towards a point sampled on it.
    /// Convex emitters (spheres, quads) cannot shadow themselves: shadow rays towards them
    /// skip their object, so that rounding at the sampled point cannot block the ray. A mesh
    /// can (a lamp with a shade), and so is tested like any other object.
    pub fn shadows_itself(&self) -> bool {
        !matches!(self, Light::Sphere { .. } | Light::Quad { .. })
    }

    /// True for lights no ray can hit (point, spot, directional).
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. }
        )
    }

    /// Total emitted power (W), used to report and to pick lights. A directional light
    /// has no finite power: this is its power through a unit area; callers scale it by
    /// the scene's cross-section.
    pub fn power(&self) -> Vec3 {
        use std::f32::consts::PI;
        match *self {
            Light::Point { intensity, .. } => 4.0 * PI * intensity,
            Light::Spot {
                intensity,
                cos_falloff_start,
                cos_cutoff,
                ..
            } => 2.0 * PI * intensity * (1.0 - 0.5 * (cos_falloff_start + cos_cutoff)),
            Light::Mesh(ref m) => m.mean_radiance() * (PI * m.area * if m.two_sided { 2.0 } else { 1.0 }),
            Light::Directional { irradiance, .. } => irradiance, // per unit area; no finite power
            Light::Sphere { sphere, radiance } => radiance * (4.0 * PI * PI * sphere.radius * sphere.radius),
            Light::Quad { quad, radiance } => radiance * (PI * quad.area()),
        }
    }

    /// A uniformly random point on the light's surface (for tests and visualisation).
    pub fn sample_point(&self, u: [f32; 2]) -> Vec3 {
        match *self {
            Light::Point { position, .. } | Light::Spot { position, .. } => position,
            Light::Mesh(ref m) => m.sample_point(u).0,
            Light::Directional { direction, .. } => -direction * f32::INFINITY,
            Light::Sphere { sphere, .. } => sphere.center + sphere.radius * sample_sphere(u),
            Light::Quad { quad, .. } => quad.corner + u[0] * quad.u + u[1] * quad.v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;
    use std::f32::consts::PI;

    /// Irradiance at p on a surface with normal n, by Monte Carlo over the light's samples.
    fn estimate_irradiance(light: &Light, p: Vec3, n: Vec3, samples: usize) -> f32 {
        let mut rng = Rng::new(11, 0);
        let mut e = 0.0;
        for _ in 0..samples {
            if let Some(s) = light.sample(p, rng.next_2d()) {
                e += s.incident.x * s.wi.dot(n).max(0.0);
            }
        }
        e / samples as f32
    }

    #[test]
    fn point_light_inverse_square() {
        let l = Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::splat(8.0),
        };
        let s = l.sample(Vec3::ZERO, [0.5, 0.5]).unwrap();
        assert_eq!(s.wi, Vec3::Y);
        assert_eq!(s.distance, 2.0);
        assert_eq!(s.incident, Vec3::splat(2.0));
    }

    #[test]
    fn sphere_light_matches_analytic_irradiance() {
        // A sphere of radiance L seen face-on subtends sin^2(theta_max); its irradiance is
        // pi L sin^2(theta_max) (Nusselt analogue), exactly, when wholly above the horizon.
        let l = Light::Sphere {
            sphere: Sphere::new(Vec3::new(0.0, 4.0, 0.0), 1.0),
            radiance: Vec3::ONE,
        };
        let e = estimate_irradiance(&l, Vec3::ZERO, Vec3::Y, 200_000);
        let exact = PI * (1.0 / 16.0);
        assert!((e - exact).abs() < 0.01 * exact, "E = {e}, exact {exact}");
    }

    #[test]
    fn small_distant_sphere_behaves_like_a_point() {
        let r = 1e-3f32;
        let radiance = 1.0 / (PI * r * r); // intensity 1 W/sr towards the receiver
        let l = Light::Sphere {
            sphere: Sphere::new(Vec3::new(0.0, 100.0, 0.0), r),
            radiance: Vec3::splat(radiance),
        };
        let e = estimate_irradiance(&l, Vec3::ZERO, Vec3::Y, 1000);
        assert!((e - 1e-4).abs() < 1e-6, "E = {e}");
    }

    #[test]
    fn quad_light_matches_analytic_irradiance() {
        // Irradiance under the centre of a square light of side 2a at height h (radiance L):
        // E = 4 L * [a / sqrt(a^2 + h^2)] * atan(a / sqrt(a^2 + h^2)) (standard form factor).
        let (a, h) = (1.0f32, 2.0f32);
        let quad = Quad::new(
            Vec3::new(-a, h, -a),
            Vec3::new(2.0 * a, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0 * a),
        )
        .unwrap();
        assert!(quad.normal().y < 0.0, "emits downwards");
        let l = Light::Quad {
            quad,
            radiance: Vec3::ONE,
        };
        let e = estimate_irradiance(&l, Vec3::ZERO, Vec3::Y, 400_000);
        let s = (a * a + h * h).sqrt();
        let exact = 4.0 * (a / s) * (a / s).atan();
        assert!((e - exact).abs() < 0.01 * exact, "E = {e}, exact {exact}");
        // Behind the light: nothing.
        assert!(l.sample(Vec3::new(0.0, 5.0, 0.0), [0.5, 0.5]).is_none());
    }

    #[test]
    fn inside_light_sphere_gets_nothing() {
        let l = Light::Sphere {
            sphere: Sphere::new(Vec3::ZERO, 1.0),
            radiance: Vec3::ONE,
        };
        assert!(l.sample(Vec3::new(0.1, 0.0, 0.0), [0.2, 0.3]).is_none());
    }

    /// A downward-facing unit square at height 1 (x, z in [0, 1]) whose uv is (x, z),
    /// textured black for x < 0.5 and white for x > 0.5 (2x1 texels, clamped).
    fn half_black_square(image: Arc<ImageTexture>) -> Light {
        let (a, b, c, d) = (
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        );
        // Winding so that the normal points down (-y).
        let tris = vec![[a, b, c], [a, c, d]];
        let uv = |p: Vec3| Vec2::new(p.x, p.z);
        let uvs = vec![[uv(a), uv(b), uv(c)], [uv(a), uv(c), uv(d)]];
        let m = MeshEmitter::textured(tris, uvs, Vec3::splat(2.0), image, false).unwrap();
        Light::Mesh(Arc::new(m))
    }

    #[test]
    fn textured_mesh_emitter_varies_over_its_surface() {
        use crate::image_texture::Wrap;
        let img = ImageTexture::new(2, 1, vec![[0.0, 0.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0]], Wrap::Clamp).unwrap();
        let l = half_black_square(Arc::new(img));
        // Seen directly: factor x texel, black where the texture is.
        assert_eq!(l.emitted(Vec3::NEG_Y, Vec3::NEG_Y, Vec2::new(0.1, 0.5)), Vec3::ZERO);
        assert_eq!(
            l.emitted(Vec3::NEG_Y, Vec3::NEG_Y, Vec2::new(0.9, 0.5)),
            Vec3::splat(2.0)
        );
        assert_eq!(
            l.emitted(Vec3::NEG_Y, Vec3::Y, Vec2::new(0.9, 0.5)),
            Vec3::ZERO,
            "one-sided"
        );
        // Power from the mean (radiance 1 over area 1, one side).
        assert!((l.power().x - PI).abs() < 1e-5, "{}", l.power());
        // Light sampling: below the white half is brighter than below the black half, and
        // a sample on the black half sends nothing.
        let dark = estimate_irradiance(&l, Vec3::new(0.0, 0.9, 0.5), Vec3::Y, 20_000);
        let bright = estimate_irradiance(&l, Vec3::new(1.0, 0.9, 0.5), Vec3::Y, 20_000);
        assert!(bright > 5.0 * dark && bright > 0.5, "{bright} vs {dark}");
        let mut rng = Rng::new(3, 0);
        for _ in 0..1000 {
            let u = rng.next_2d();
            if let Some(ls) = l.sample(Vec3::new(0.5, 0.0, 0.5), u) {
                let q = Vec3::new(0.5, 0.0, 0.5) + ls.wi * ls.distance;
                assert!(q.x > 0.25, "a sample at {q} on the black half contributed");
            }
        }
    }

    #[test]
    fn constant_texture_emitter_matches_the_constant_emitter() {
        use crate::image_texture::Wrap;
        let img = ImageTexture::new(2, 2, vec![[0.5, 0.25, 1.0, 1.0]; 4], Wrap::Repeat).unwrap();
        let textured = half_black_square(Arc::new(img));
        let Light::Mesh(ref tm) = textured else { unreachable!() };
        let plain = Light::Mesh(Arc::new(
            MeshEmitter::new(tm.triangles.clone(), Vec3::new(1.0, 0.5, 2.0), false).unwrap(),
        ));
        assert_eq!(textured.power(), plain.power());
        let p = Vec3::new(0.3, 0.2, 0.6);
        for u in [[0.1, 0.2], [0.7, 0.9], [0.45, 0.05]] {
            let (a, b) = (textured.sample(p, u).unwrap(), plain.sample(p, u).unwrap());
            assert_eq!((a.wi, a.pdf), (b.wi, b.pdf));
            assert!((a.incident - b.incident).abs().max_element() <= 1e-6 * b.incident.max_element());
        }
    }
}
