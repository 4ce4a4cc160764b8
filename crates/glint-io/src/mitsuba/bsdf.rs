//! Mitsuba BSDFs and textures as glint materials.

use super::spectrum::{conductor_preset, named_ior, ColorUse, CONDUCTOR_NAMES, IOR_TABLE};
use super::xml::{self, Node};
use super::{Builder, Props};
use crate::scene::SceneError;
use glam::Vec3;
use glint_core::image_texture::Wrap;
use glint_core::material::Material;
use glint_core::texture::Texture;

/// How deeply BSDFs may wrap each other (twosided of mask of ...), references included: a
/// reference cycle stops here.
const MAX_BSDF_DEPTH: usize = 16;

/// Mitsuba's defaults: bk7 inside, air outside.
const DEFAULT_INT_IOR: f32 = 1.5046;
const DEFAULT_EXT_IOR: f32 = 1.000277;
/// Mitsuba's plastic default inside.
const POLYPROPYLENE: f32 = 1.49;

/// A BSDF element as a material and whether it is two-sided (Mitsuba's `twosided`; the
/// dielectrics are two-sided by nature).
pub(super) fn bsdf<'a>(b: &mut Builder<'a>, node: &'a Node, depth: usize) -> Result<(Material, bool), SceneError> {
    if depth > MAX_BSDF_DEPTH {
        return Err(b.error(
            node,
            format!("BSDFs nested more than {MAX_BSDF_DEPTH} deep (a reference cycle?)"),
        ));
    }
    let kind = node.get("type").unwrap_or("");
    let mut p = Props::new(node);
    let result = match kind {
        "diffuse" => {
            let albedo = texture_prop(b, &mut p, "reflectance", 0.5)?;
            (Material::Diffuse { albedo }, false)
        }
        "conductor" | "roughconductor" => (conductor(b, &mut p, kind == "roughconductor")?, false),
        "dielectric" | "thindielectric" | "roughdielectric" => (dielectric(b, &mut p, kind)?, true),
        "plastic" | "roughplastic" => (plastic(b, &mut p, kind)?, false),
        "twosided" => {
            let front = p
                .take_object(b, &["bsdf"])?
                .ok_or_else(|| b.error(node, "expected a nested <bsdf> (or a <ref> to one)"))?;
            if let Some(back) = p.take_object(b, &["bsdf"])? {
                if back.at != front.at {
                    b.warn(
                        back,
                        "a different BSDF for the back side is not supported: glint uses the front one on both sides",
                    );
                }
            }
            let (m, _) = bsdf(b, front, depth + 1)?;
            (m, true)
        }
        "mask" | "bumpmap" | "normalmap" => {
            let nested = p
                .take_object(b, &["bsdf"])?
                .ok_or_else(|| b.error(node, "expected a nested <bsdf> (or a <ref> to one)"))?;
            let what = match kind {
                "mask" => "opacity masks are not supported: glint renders the nested BSDF fully opaque",
                "bumpmap" => "bump maps are not supported: glint renders the nested BSDF without them",
                _ => "normal maps are not supported: glint renders the nested BSDF without them",
            };
            b.warn(node, what);
            // The mask's opacity, the map's texture: read and dropped (warned above).
            p.ignore(&["opacity", "normalmap", "scale"]);
            while p.take_object(b, &["texture"])?.is_some() {}
            let r = bsdf(b, nested, depth + 1)?;
            p.finish(b);
            return Ok(r);
        }
        _ => {
            b.warn(
                node,
                format!("BSDF type {kind:?} is not supported: glint uses a grey diffuse (reflectance 0.5)"),
            );
            return Ok((
                Material::Diffuse {
                    albedo: Texture::Constant(Vec3::splat(0.5)),
                },
                false,
            ));
        }
    };
    p.finish(b);
    Ok(result)
}

/// A `dielectric`, `thindielectric` (rendered as a smooth dielectric, with a warning) or
/// `roughdielectric`.
fn dielectric<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, kind: &str) -> Result<Material, SceneError> {
    let node = p.node;
    let eta = eta(b, p, DEFAULT_INT_IOR)?;
    let tint = dielectric_tint(b, p)?;
    if kind == "thindielectric" {
        b.warn(
            node,
            "thin dielectrics are not supported: glint renders a smooth dielectric (glass) of the same index, which refracts",
        );
    }
    let alpha = if kind == "roughdielectric" {
        let a = alpha(b, p, 0.1, "beckmann")?;
        scalar_or_mean(b, node, &a, "alpha", "glint's rough dielectric")
    } else {
        0.0
    };
    if alpha > 0.0 {
        Ok(Material::RoughGlass {
            ior: eta,
            tint,
            roughness: alpha,
        })
    } else {
        Ok(Material::Glass { ior: eta, tint })
    }
}

/// A `plastic` or `roughplastic`.
fn plastic<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, kind: &str) -> Result<Material, SceneError> {
    let node = p.node;
    let diffuse = texture_prop(b, p, "diffuse_reflectance", 0.5)?;
    let eta = eta(b, p, POLYPROPYLENE)?;
    if let Some(s) = p.color(b, "specular_reflectance", ColorUse::Reflectance)? {
        if s != Vec3::ONE {
            b.warn(
                node,
                format!("specular_reflectance {s}: not supported, glint's coat reflects by Fresnel alone"),
            );
        }
    }
    if p.boolean(b, "nonlinear", false)? {
        b.warn(node, "nonlinear = true is not supported: glint's plastic is linear");
    }
    p.ignore(&["specular_sampling_weight"]);
    let roughness = if kind == "roughplastic" {
        let a = alpha(b, p, 0.1, "beckmann")?;
        scalar_or_mean(b, node, &a, "alpha", "glint's rough plastic")
    } else {
        0.0
    };
    Ok(Material::Plastic {
        diffuse,
        ior: eta,
        roughness,
    })
}

fn conductor<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, rough: bool) -> Result<Material, SceneError> {
    let node = p.node;
    let preset = p.string(b, "material")?;
    let eta_given = p.color(b, "eta", ColorUse::Unbounded)?;
    let k_given = p.color(b, "k", ColorUse::Unbounded)?;
    let tint = p
        .color(b, "specular_reflectance", ColorUse::Reflectance)?
        .unwrap_or(Vec3::ONE);
    let roughness = if rough {
        alpha(b, p, 0.1, "beckmann")?
    } else {
        Texture::Constant(Vec3::ZERO)
    };
    let (mut eta, mut k) = match &preset {
        None => (Vec3::ZERO, Vec3::ONE),
        Some((name, _)) if name == "none" => (Vec3::ZERO, Vec3::ONE),
        Some((name, n)) => match conductor_preset(name) {
            Some(ek) => ek,
            None => {
                let w = b.files.warning(
                    n.at_attr("value"),
                    &n.describe(),
                    format!(
                        "conductor material {name:?} is not in glint's table ({}): glint uses \"none\" (a perfect mirror)",
                        CONDUCTOR_NAMES.join(", ")
                    ),
                );
                b.warnings.push(w);
                (Vec3::ZERO, Vec3::ONE)
            }
        },
    };
    if preset.is_some() && (eta_given.is_some() || k_given.is_some()) {
        b.warn(node, "both `material` and eta/k: glint uses eta and k");
    }
    if let Some(e) = eta_given {
        eta = e;
    }
    if let Some(kk) = k_given {
        k = kk;
    }
    if eta == Vec3::ZERO && k == Vec3::ONE && roughness == Texture::Constant(Vec3::ZERO) {
        // Mitsuba's "none": a reflectance of exactly 1 at every angle.
        return Ok(Material::Mirror { tint });
    }
    Ok(Material::Conductor {
        eta,
        k,
        tint,
        roughness,
    })
}

/// A roughness that glint's material holds as one number: a texture's mean, with a warning.
fn scalar_or_mean(b: &mut Builder, node: &Node, t: &Texture, name: &str, what: &str) -> f32 {
    match t {
        Texture::Constant(c) => c.x,
        _ => {
            let mean = texture_mean(t);
            b.warn(
                node,
                format!("a texture for `{name}` is not supported by {what}: glint uses its mean, {mean}"),
            );
            mean
        }
    }
}

/// The mean of a scalar texture (its first channel).
fn texture_mean(t: &Texture) -> f32 {
    match t {
        Texture::Constant(c) => c.x,
        Texture::Checker { a, b, .. } => 0.5 * (a.x + b.x),
        Texture::Image { image, factor, channel } => factor.x * image.mean()[channel.unwrap_or(0).min(3) as usize],
    }
}

/// A scalar parameter: a number, or a texture (`<texture>` or a `<ref>` to one) read as its
/// first channel. Mitsuba's `eval_1` takes an RGB bitmap's luminance; glint takes the red
/// channel, the same for grey images (the usual roughness map), with a warning otherwise.
fn scalar_texture<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, name: &str) -> Result<Option<Texture>, SceneError> {
    let Some(n) = p.take(name) else { return Ok(None) };
    let target = match n.tag.as_str() {
        "float" | "integer" => {
            return Ok(Some(Texture::Constant(Vec3::splat(
                xml::float_attr(b.files, n, "value", None)? as f32,
            ))))
        }
        "texture" => n,
        "ref" => b.resolve(n)?,
        _ => return Err(b.error(n, format!("expected a <float> or <texture> for `{name}`"))),
    };
    if target.tag != "texture" {
        return Err(b.error(
            n,
            format!("expected a reference to a <texture>, found {}", target.describe()),
        ));
    }
    Ok(Some(match texture(b, target)? {
        Texture::Image { image, factor, .. } => {
            if image.texels.iter().any(|t| t[0] != t[1] || t[0] != t[2]) {
                b.warn(
                    target,
                    format!(
                        "a colour image for the scalar `{name}`: Mitsuba takes its luminance, glint its red channel"
                    ),
                );
            }
            Texture::Image {
                image,
                factor,
                channel: Some(0),
            }
        }
        Texture::Checker { a, b: c, scale } => Texture::Checker {
            a: Vec3::splat(a.x),
            b: Vec3::splat(c.x),
            scale,
        },
        Texture::Constant(c) => Texture::Constant(Vec3::splat(c.x)),
    }))
}

/// The roughness alpha of a rough BSDF, with its microfacet distribution (glint's is GGX).
fn alpha<'a>(
    b: &mut Builder<'a>,
    p: &mut Props<'a>,
    default: f64,
    default_distribution: &str,
) -> Result<Texture, SceneError> {
    let node = p.node;
    let distribution = p.string(b, "distribution")?;
    let (dist, at_node) = match &distribution {
        Some((d, n)) => (d.as_str(), *n),
        None => (default_distribution, node),
    };
    match dist {
        "ggx" => {}
        "beckmann" => {
            let how = if distribution.is_some() {
                ""
            } else {
                " (Mitsuba's default)"
            };
            b.warn(
                at_node,
                format!("the Beckmann distribution{how} is not supported: glint uses GGX with the same alpha"),
            );
        }
        other => {
            return Err(b.files.error(
                at_node.at_attr("value"),
                &at_node.describe(),
                format!("unknown microfacet distribution {other:?}: expected \"ggx\" or \"beckmann\""),
            ))
        }
    }
    p.ignore(&["sample_visible"]);
    let alpha = scalar_texture(b, p, "alpha")?;
    if let Some(t @ (Texture::Image { .. } | Texture::Checker { .. })) = &alpha {
        for name in ["alpha_u", "alpha_v"] {
            if let Some(n) = p.take(name) {
                b.warn(n, "`alpha` is given: ignored");
            }
        }
        return Ok(t.clone());
    }
    let alpha = alpha.map(|t| f64::from(texture_mean(&t)));
    let mut uv = [None, None];
    for (k, name) in ["alpha_u", "alpha_v"].into_iter().enumerate() {
        uv[k] = match scalar_texture(b, p, name)? {
            Some(t @ (Texture::Image { .. } | Texture::Checker { .. })) => Some(f64::from(scalar_or_mean(
                b,
                node,
                &t,
                name,
                "glint's anisotropic roughness",
            ))),
            t => t.map(|t| f64::from(texture_mean(&t))),
        };
    }
    let [au, av] = uv;
    let a = match (alpha, au, av) {
        (Some(a), _, _) => a,
        (None, Some(u), Some(v)) => {
            if u != v {
                b.warn(
                    node,
                    format!(
                        "anisotropic roughness (alpha_u {u}, alpha_v {v}) is not supported: glint uses alpha {}",
                        (u * v).sqrt()
                    ),
                );
            }
            (u * v).sqrt()
        }
        (None, Some(a), None) | (None, None, Some(a)) => a,
        (None, None, None) => default,
    };
    if !(0.0..=4.0).contains(&a) {
        return Err(b.error(node, format!("alpha {a}: expected a roughness from 0 to 4")));
    }
    Ok(Texture::Constant(Vec3::splat(a as f32)))
}

/// int_ior / ext_ior, each a number or a name from Mitsuba's table.
fn eta<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, default_int: f32) -> Result<f32, SceneError> {
    let int = ior(b, p, "int_ior", default_int)?;
    let ext = ior(b, p, "ext_ior", DEFAULT_EXT_IOR)?;
    Ok(int / ext)
}

fn ior<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, name: &str, default: f32) -> Result<f32, SceneError> {
    let Some(n) = p.take(name) else { return Ok(default) };
    let value = n.get("value").unwrap_or("");
    let v = match n.tag.as_str() {
        "float" | "integer" => xml::float_attr(b.files, n, "value", None)? as f32,
        "string" => named_ior(value).ok_or_else(|| {
            let names: Vec<&str> = IOR_TABLE.iter().map(|(n, _)| *n).collect();
            b.files.error(
                n.at_attr("value"),
                &n.describe(),
                format!(
                    "unknown index of refraction {value:?}: expected a number or one of {}",
                    names.join(", ")
                ),
            )
        })?,
        _ => return Err(b.error(n, format!("expected a <float> or <string> for `{name}`"))),
    };
    if !(v > 0.0 && v.is_finite()) {
        return Err(b.files.error(
            n.at_attr("value"),
            &n.describe(),
            format!("index of refraction {v}: expected more than 0"),
        ));
    }
    Ok(v)
}

fn dielectric_tint<'a>(b: &mut Builder<'a>, p: &mut Props<'a>) -> Result<Vec3, SceneError> {
    let node = p.node;
    let r = p.color(b, "specular_reflectance", ColorUse::Reflectance)?;
    let t = p.color(b, "specular_transmittance", ColorUse::Reflectance)?;
    Ok(match (r, t) {
        (None, None) => Vec3::ONE,
        (Some(c), None) | (None, Some(c)) => {
            if c != Vec3::ONE && r.is_some() {
                b.warn(
                    node,
                    format!("specular_reflectance {c}: glint's glass tints reflection and transmission alike"),
                );
            }
            c
        }
        (Some(r), Some(t)) => {
            if r != t {
                b.warn(
                    node,
                    format!("different specular_reflectance {r} and specular_transmittance {t}: glint tints both by the transmittance"),
                );
            }
            t
        }
    })
}

/// A colour parameter that may be a texture.
fn texture_prop<'a>(b: &mut Builder<'a>, p: &mut Props<'a>, name: &str, default: f32) -> Result<Texture, SceneError> {
    let Some(n) = p.take(name) else {
        return Ok(Texture::Constant(Vec3::splat(default)));
    };
    match n.tag.as_str() {
        "float" | "integer" => Ok(Texture::Constant(Vec3::splat(
            xml::float_attr(b.files, n, "value", None)? as f32,
        ))),
        "rgb" | "color" | "spectrum" => Ok(Texture::Constant(xml::read_color(
            b.files,
            n,
            ColorUse::Reflectance,
            &mut b.warnings,
        )?)),
        "texture" => texture(b, n),
        "ref" => {
            let target = b.resolve(n)?;
            if target.tag != "texture" {
                return Err(b.error(
                    n,
                    format!("expected a reference to a <texture>, found {}", target.describe()),
                ));
            }
            texture(b, target)
        }
        _ => Err(b.error(n, format!("expected an <rgb>, <spectrum> or <texture> for `{name}`"))),
    }
}

/// A `<texture>` element: checkerboards become glint's checker; other types a constant, with a
/// warning.
pub(super) fn texture<'a>(b: &mut Builder<'a>, node: &'a Node) -> Result<Texture, SceneError> {
    let kind = node.get("type").unwrap_or("");
    let mut p = Props::new(node);
    let t = match kind {
        "checkerboard" => {
            let a = p.color(b, "color0", ColorUse::Reflectance)?.unwrap_or(Vec3::splat(0.4));
            let c = p.color(b, "color1", ColorUse::Reflectance)?.unwrap_or(Vec3::splat(0.2));
            let mut scale = 0.5f32;
            if let Some(m) = p.transform(b, "to_uv")? {
                let (sx, sy) = (m.x_axis.x, m.y_axis.y);
                let plain = m.x_axis.y == 0.0 && m.y_axis.x == 0.0 && m.w_axis.x == 0.0 && m.w_axis.y == 0.0;
                if plain && sx == sy && sx > 0.0 {
                    scale = (0.5 / sx) as f32;
                } else {
                    b.warn(
                        node,
                        "only a uniform scale is supported in to_uv: glint ignores the transform",
                    );
                }
            }
            Texture::Checker { a, b: c, scale }
        }
        "bitmap" => {
            let (file, fnode) = p
                .string(b, "filename")?
                .ok_or_else(|| b.error(node, "expected a <string name=\"filename\"> (the image)"))?;
            // raw: no sRGB decoding (Mitsuba's linear data, e.g. roughness or normal maps).
            let srgb = !p.boolean(b, "raw", false)?;
            let wrap = match p.string(b, "wrap_mode")? {
                None => Wrap::Repeat,
                Some((w, n)) => match w.as_str() {
                    "repeat" => Wrap::Repeat,
                    "mirror" => Wrap::Mirror,
                    "clamp" => Wrap::Clamp,
                    _ => {
                        return Err(b.files.error(
                            n.at_attr("value"),
                            &n.describe(),
                            format!("unknown wrap_mode {w:?}: expected \"repeat\", \"mirror\" or \"clamp\""),
                        ))
                    }
                },
            };
            if let Some(m) = p.transform(b, "to_uv")? {
                if m != glam::DMat4::IDENTITY {
                    b.warn(
                        node,
                        "to_uv is not supported for bitmaps: glint looks the image up at the surface's own uv",
                    );
                }
            }
            // Filtering (bilinear or nearest), storage precision, hardware lookups: glint always
            // interpolates bilinearly in f32.
            p.ignore(&["filter_type", "format", "accel"]);
            let image = b.image(fnode, &file, srgb, wrap)?;
            Texture::Image {
                image,
                factor: Vec3::ONE,
                channel: None,
            }
        }
        _ => {
            b.warn(
                node,
                format!("texture type {kind:?} is not supported: glint uses a constant grey 0.5"),
            );
            return Ok(Texture::Constant(Vec3::splat(0.5)));
        }
    };
    p.finish(b);
    Ok(t)
}
