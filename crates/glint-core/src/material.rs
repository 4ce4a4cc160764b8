//! Materials: what a surface is made of, as a scene describes it (with textures), and what it
//! is at one surface point. The material layer turns a material into what an integrator
//! shades with, textures looked up: [`Material::bsdf`] for the path tracer,
//! [`Material::smooth`] (diffuse, mirror or glass: the closest smooth equivalent) for the
//! Whitted integrator, and [`Material::shading_normal`] (normal maps) for both.
//!
//! Roughness is the GGX `alpha` everywhere (Mitsuba's convention: 0 = perfectly smooth),
//! except in [`Material::MetalRough`], which keeps glTF's perceptual roughness (alpha =
//! roughness^2). Scalar textures (roughness, metallic) use the texture's first channel.

use crate::bsdf::{Bsdf, ConductorFresnel};
use crate::geometry::hit::SurfaceHit;
use crate::texture::Texture;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    /// Lambertian: reflects `albedo / pi` of the irradiance in every direction.
    Diffuse { albedo: Texture },
    /// A perfect mirror whose reflection is multiplied by `tint`.
    Mirror { tint: Vec3 },
    /// A smooth dielectric (glass, water) with index of refraction `ior` (relative to the
    /// outside medium, vacuum); `tint` multiplies both reflection and transmission.
    Glass { ior: f32, tint: Vec3 },
    /// A rough dielectric (Walter et al. 2007, GGX): frosted glass. `roughness` is alpha > 0.
    RoughGlass { ior: f32, tint: Vec3, roughness: f32 },
    /// A metal with complex index of refraction `eta + i k` (per RGB channel; see
    /// [`crate::bsdf::conductor_preset`]), smooth when `roughness` is 0, GGX otherwise.
    /// `tint` multiplies the Fresnel reflectance.
    Conductor {
        eta: Vec3,
        k: Vec3,
        tint: Vec3,
        roughness: Texture,
    },
    /// A diffuse base under a smooth (roughness 0) or rough dielectric coat of index `ior`:
    /// Mitsuba's plastic / roughplastic.
    Plastic { diffuse: Texture, ior: f32, roughness: f32 },
    /// glTF 2.0's metallic-roughness model: `roughness` is perceptual (alpha = r^2);
    /// `transmission` is KHR_materials_transmission's factor, `ior` KHR_materials_ior's.
    MetalRough {
        base_color: Texture,
        metallic: Texture,
        roughness: Texture,
        transmission: f32,
        ior: f32,
        /// A tangent-space normal map (glTF's convention: +Y green up, linear RGB in [0, 1]
        /// mapped to [-1, 1]), with its strength `scale`.
        normal_map: Option<NormalMap>,
    },
    /// Emits `radiance` from its front side (and both sides for closed shapes seen from
    /// outside). Emitters do not reflect light.
    Emissive { radiance: Vec3 },
}

/// A tangent-space normal map: the shading normal at uv is `image(uv) * 2 - 1` in the frame
/// (tangent = dP/du, bitangent, normal), with x and y scaled by `scale`.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalMap {
    pub image: std::sync::Arc<crate::image_texture::ImageTexture>,
    pub scale: f32,
}

impl NormalMap {
    /// The shading normal at `uv` for a surface with unit shading normal `n` and uv gradient
    /// (`dpdu`, `dpdv`): the map's vector in the frame (T, B, N), where T is dP/du made
    /// orthogonal to N and B = N x T, flipped where the uv mapping is mirrored (so that B
    /// follows dP/dv, glTF's +Y). `n` itself where there is no usable frame.
    pub fn perturb(&self, uv: glam::Vec2, n: Vec3, dpdu: Vec3, dpdv: Vec3) -> Vec3 {
        let t = (dpdu - n * n.dot(dpdu)).try_normalize();
        let Some(t) = t else { return n };
        let mut b = n.cross(t);
        if b.dot(dpdv) < 0.0 {
            b = -b;
        }
        let m = self.image.eval(uv).truncate() * 2.0 - Vec3::ONE;
        let v = t * (m.x * self.scale) + b * (m.y * self.scale) + n * m.z;
        v.try_normalize().filter(|v| v.is_finite()).unwrap_or(n)
    }
}

impl Material {
    /// Whether shading this material reads the surface coordinates (a texture or a normal
    /// map): where it does not, the integrators skip computing them (a sphere's cost an
    /// atan2 and an acos per hit).
    pub fn reads_uv(&self) -> bool {
        match self {
            Material::Diffuse { albedo } => albedo.reads_uv(),
            Material::Conductor { roughness, .. } => roughness.reads_uv(),
            Material::Plastic { diffuse, .. } => diffuse.reads_uv(),
            Material::MetalRough {
                base_color,
                metallic,
                roughness,
                normal_map,
                ..
            } => base_color.reads_uv() || metallic.reads_uv() || roughness.reads_uv() || normal_map.is_some(),
            Material::Mirror { .. }
            | Material::Glass { .. }
            | Material::RoughGlass { .. }
            | Material::Emissive { .. } => false,
        }
    }

    /// The BSDF at surface coordinates `uv`, textures looked up: what the path tracer
    /// scatters with. `color` (a mesh's vertex colour, [`SurfaceHit::color`]; white
    /// elsewhere) multiplies the base colour. Emitters do not reflect ([`Bsdf::Black`]).
    pub fn bsdf(&self, uv: Vec2, color: Vec3) -> Bsdf {
        match self {
            Material::Diffuse { albedo } => Bsdf::Diffuse {
                albedo: (albedo.eval(uv) * color).clamp(Vec3::ZERO, Vec3::ONE),
            },
            Material::Mirror { tint } => Bsdf::Conductor {
                fresnel: ConductorFresnel::One,
                tint: *tint,
                alpha: 0.0,
            },
            Material::Glass { ior, tint } => Bsdf::Dielectric {
                eta: *ior,
                tint: *tint,
                alpha: 0.0,
            },
            Material::RoughGlass { ior, tint, roughness } => Bsdf::Dielectric {
                eta: *ior,
                tint: *tint,
                alpha: *roughness,
            },
            Material::Conductor {
                eta,
                k,
                tint,
                roughness,
            } => Bsdf::Conductor {
                fresnel: ConductorFresnel::Complex { eta: *eta, k: *k },
                tint: *tint,
                alpha: roughness.eval(uv).x.max(0.0),
            },
            Material::Plastic {
                diffuse,
                ior,
                roughness,
            } => Bsdf::Plastic {
                diffuse: diffuse.eval(uv).clamp(Vec3::ZERO, Vec3::ONE),
                eta: *ior,
                alpha: *roughness,
            },
            Material::MetalRough {
                base_color,
                metallic,
                roughness,
                transmission,
                ior,
                ..
            } => {
                let r = roughness.eval(uv).x.clamp(0.0, 1.0);
                Bsdf::Principled {
                    base_color: (base_color.eval(uv) * color).clamp(Vec3::ZERO, Vec3::ONE),
                    metallic: metallic.eval(uv).x.clamp(0.0, 1.0),
                    alpha: r * r,
                    transmission: transmission.clamp(0.0, 1.0),
                    eta: *ior,
                }
            }
            Material::Emissive { .. } => Bsdf::Black,
        }
    }

    /// The tangent-space normal map, for the materials that have one.
    pub fn normal_map(&self) -> Option<&NormalMap> {
        match self {
            Material::MetalRough { normal_map, .. } => normal_map.as_ref(),
            _ => None,
        }
    }

    /// The shading normal at hit `s`, turned to the side of the unit normal `n` (the
    /// geometric normal, or its reverse on the side a ray arrived from), with the normal map
    /// applied where the material has one. A mapped normal that would dip below the true
    /// surface (within 1e-3 of it) is ignored: it would let light through the surface.
    pub fn shading_normal(&self, s: &SurfaceHit, n: Vec3) -> Vec3 {
        let ns = if s.shading_normal.dot(n) < 0.0 {
            -s.shading_normal
        } else {
            s.shading_normal
        };
        match self.normal_map() {
            Some(map) => {
                let mapped = map.perturb(s.uv, ns, s.dpdu, s.dpdv);
                if mapped.dot(n) > 1e-3 {
                    mapped
                } else {
                    ns
                }
            }
            None => ns,
        }
    }

    /// Rough glass is traced as smooth glass, metals as mirrors tinted by their normal-incidence
    /// reflectance, plastic as its diffuse base, glTF materials by their dominant lobe.
    /// `color` multiplies the base colour, as in [`Material::bsdf`].
    pub fn smooth(&self, uv: Vec2, color: Vec3) -> SmoothMaterial {
        match self {
            Material::Diffuse { albedo } => SmoothMaterial::Diffuse {
                albedo: albedo.eval(uv) * color,
            },
            Material::Mirror { tint } => SmoothMaterial::Mirror { tint: *tint },
            Material::Glass { ior, tint } | Material::RoughGlass { ior, tint, .. } => {
                SmoothMaterial::Glass { ior: *ior, tint: *tint }
            }
            Material::Emissive { radiance } => SmoothMaterial::Emissive { radiance: *radiance },
            Material::Conductor { eta, k, tint, .. } => {
                let (eta, k) = (*eta, *k);
                let r0 =
                    ((eta - Vec3::ONE) * (eta - Vec3::ONE) + k * k) / ((eta + Vec3::ONE) * (eta + Vec3::ONE) + k * k);
                SmoothMaterial::Mirror { tint: *tint * r0 }
            }
            Material::Plastic { diffuse, .. } => SmoothMaterial::Diffuse {
                albedo: diffuse.eval(uv),
            },
            Material::MetalRough {
                base_color,
                metallic,
                transmission,
                ior,
                ..
            } => {
                let base = base_color.eval(uv) * color;
                if *transmission > 0.5 {
                    SmoothMaterial::Glass { ior: *ior, tint: base }
                } else if metallic.eval(uv).x > 0.5 {
                    SmoothMaterial::Mirror { tint: base }
                } else {
                    SmoothMaterial::Diffuse { albedo: base }
                }
            }
        }
    }

    /// True for materials that let light through (their backs are never black).
    pub fn transmits(&self) -> bool {
        match self {
            Material::Glass { .. } | Material::RoughGlass { .. } => true,
            Material::MetalRough { transmission, .. } => *transmission > 0.0,
            _ => false,
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Material::Diffuse { .. } => "diffuse",
            Material::Mirror { .. } => "mirror",
            Material::Glass { .. } => "glass",
            Material::RoughGlass { .. } => "rough-glass",
            Material::Conductor { .. } => "conductor",
            Material::Plastic { .. } => "plastic",
            Material::MetalRough { .. } => "metal-rough",
            Material::Emissive { .. } => "emissive",
        }
    }
}

/// A material as the Whitted model sees it at one point: textures looked up, and every
/// material mapped to its closest smooth equivalent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SmoothMaterial {
    Diffuse { albedo: Vec3 },
    Mirror { tint: Vec3 },
    Glass { ior: f32, tint: Vec3 },
    Emissive { radiance: Vec3 },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_map_tilts_along_the_tangent_frame() {
        use crate::image_texture::{ImageTexture, Wrap};
        // A texel pointing half-way towards +u: (x, y, z) = (0.6, 0, 0.8) encoded in [0, 1].
        let enc = |v: f32| 0.5 * (v + 1.0);
        let img = ImageTexture::new(1, 1, vec![[enc(0.6), enc(0.0), enc(0.8), 1.0]], Wrap::Repeat).unwrap();
        let map = NormalMap {
            image: std::sync::Arc::new(img),
            scale: 1.0,
        };
        let p = map.perturb(glam::Vec2::ZERO, Vec3::Z, Vec3::new(2.0, 0.0, 0.5), Vec3::Y);
        assert!((p - Vec3::new(0.6, 0.0, 0.8)).length() < 1e-2, "{p}");
        // Green = +v: a texel (0, 0.6, 0.8) tilts towards dP/dv, also when v is mirrored.
        let img = ImageTexture::new(1, 1, vec![[enc(0.0), enc(0.6), enc(0.8), 1.0]], Wrap::Repeat).unwrap();
        let map = NormalMap {
            image: std::sync::Arc::new(img),
            scale: 1.0,
        };
        let up = map.perturb(glam::Vec2::ZERO, Vec3::Z, Vec3::X, Vec3::Y);
        let down = map.perturb(glam::Vec2::ZERO, Vec3::Z, Vec3::X, -Vec3::Y);
        assert!(up.y > 0.55 && down.y < -0.55, "{up} {down}");
        // No frame: the normal is kept.
        assert_eq!(map.perturb(glam::Vec2::ZERO, Vec3::Z, Vec3::ZERO, Vec3::ZERO), Vec3::Z);
    }

    /// A 1x1 normal map whose texel is the unit vector `v` of tangent space.
    fn flat_map(v: Vec3) -> NormalMap {
        use crate::image_texture::{ImageTexture, Wrap};
        let e = v * 0.5 + Vec3::splat(0.5);
        let img = ImageTexture::new(1, 1, vec![[e.x, e.y, e.z, 1.0]], Wrap::Repeat).unwrap();
        NormalMap {
            image: std::sync::Arc::new(img),
            scale: 1.0,
        }
    }

    fn metal_rough(roughness: f32, normal_map: Option<NormalMap>) -> Material {
        Material::MetalRough {
            base_color: Texture::Constant(Vec3::new(0.8, 0.4, 0.2)),
            metallic: Texture::Constant(Vec3::ONE),
            roughness: Texture::Constant(Vec3::splat(roughness)),
            transmission: 0.0,
            ior: 1.5,
            normal_map,
        }
    }

    #[test]
    fn bsdf_looks_textures_up_and_maps_parameters() {
        let uv = Vec2::new(0.3, 0.7);
        let diffuse = Material::Diffuse {
            albedo: Texture::Constant(Vec3::new(1.5, 0.5, -0.1)),
        };
        // Albedo is clamped to [0, 1]: no BSDF may create energy.
        assert_eq!(
            diffuse.bsdf(uv, Vec3::ONE),
            Bsdf::Diffuse {
                albedo: Vec3::new(1.0, 0.5, 0.0)
            }
        );
        // glTF's perceptual roughness 0.5 is GGX alpha 0.25.
        match metal_rough(0.5, None).bsdf(uv, Vec3::ONE) {
            Bsdf::Principled { alpha, metallic, .. } => assert!(alpha == 0.25 && metallic == 1.0),
            other => panic!("{other:?}"),
        }
        let mirror = Material::Mirror { tint: Vec3::splat(0.9) };
        assert_eq!(
            mirror.bsdf(uv, Vec3::ONE),
            Bsdf::Conductor {
                fresnel: ConductorFresnel::One,
                tint: Vec3::splat(0.9),
                alpha: 0.0
            }
        );
        let lamp = Material::Emissive { radiance: Vec3::ONE };
        assert_eq!(lamp.bsdf(uv, Vec3::ONE), Bsdf::Black);
        assert_eq!(
            lamp.smooth(uv, Vec3::ONE),
            SmoothMaterial::Emissive { radiance: Vec3::ONE }
        );
        // Whitted sees a metal as a mirror tinted by its normal-incidence reflectance.
        let gold = Material::Conductor {
            eta: Vec3::splat(0.5),
            k: Vec3::splat(2.0),
            tint: Vec3::ONE,
            roughness: Texture::Constant(Vec3::ZERO),
        };
        let r0 = (0.25 + 4.0) / (2.25 + 4.0);
        match gold.smooth(uv, Vec3::ONE) {
            SmoothMaterial::Mirror { tint } => assert!((tint - Vec3::splat(r0)).abs().max_element() < 1e-6),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn shading_normal_faces_n_and_follows_the_normal_map() {
        let mut s = SurfaceHit::flat(1.0, Vec3::ZERO, Vec3::Z, Vec2::ZERO);
        s.dpdu = Vec3::X;
        s.dpdv = Vec3::Y;
        let plain = metal_rough(0.5, None);
        assert_eq!(plain.shading_normal(&s, Vec3::Z), Vec3::Z);
        // Seen from below, the normal is turned to the side the ray came from.
        assert_eq!(plain.shading_normal(&s, -Vec3::Z), -Vec3::Z);
        let tilt = Vec3::new(0.6, 0.0, 0.8);
        let mapped = metal_rough(0.5, Some(flat_map(tilt))).shading_normal(&s, Vec3::Z);
        assert!((mapped - tilt).length() < 1e-2, "{mapped}");
        // A mapped normal lying in the surface would let light through it: ignored.
        let flat = metal_rough(0.5, Some(flat_map(Vec3::X))).shading_normal(&s, Vec3::Z);
        assert_eq!(flat, Vec3::Z);
        assert!(plain.normal_map().is_none());
        assert!(Material::Mirror { tint: Vec3::ONE }.normal_map().is_none());
    }
}
