//! The `[materials.NAME]` tables, the `[[shapes]]` and the `[[lights]]`.

use super::animation::{Animate, FieldKind};
use super::doc::{join, list, Ctx, Field, Obj};
use super::geometry::{self, Meshes, MESH_DATA};
use super::SceneError;
use crate::suggest::suggest;
use glam::Vec3;
use glint_core::image_texture::ImageTexture;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::scene::{MaterialId, Scene};
use glint_core::shape::{Plane, Quad, Shape, Sphere};
use glint_core::texture::Texture;
use std::sync::Arc;

/// The user's materials, by name, in file order.
pub(super) type Materials = Vec<(String, MaterialId)>;

const MATERIAL_TYPES: [&str; 7] = [
    "diffuse",
    "mirror",
    "glass",
    "conductor",
    "plastic",
    "metal-rough",
    "emissive",
];
const DEFAULT_ALBEDO: f32 = 0.8;
const DEFAULT_IOR: f32 = 1.5;

pub(super) fn read_materials(ctx: &Ctx, root: &Obj, scene: &mut Scene) -> Result<Materials, SceneError> {
    let mut out = Materials::new();
    let Some(field) = root.get("materials") else {
        return Ok(out);
    };
    let table = field.table(ctx, "the [materials] table".to_string())?;
    for (name, _) in table.keys() {
        let Some(f) = table.get(name) else { continue };
        let t = f.table(ctx, format!("material `{name}`"))?;
        let material = read_material(ctx, t)?;
        out.push((name.to_string(), scene.add_material(name, material)));
    }
    Ok(out)
}

/// A colour-valued field: `[r, g, b]` (or one grey number), a checker table
/// `{ a = .., b = .., scale = .. }`, or the path of an image (sRGB for colours, linear for
/// numbers such as roughness), relative to the scene file.
fn read_texture(ctx: &Ctx, t: &Obj, key: &str, default: Vec3, colour: bool) -> Result<Texture, SceneError> {
    let Some(f) = t.get(key) else {
        return Ok(Texture::Constant(default));
    };
    if f.is_table() {
        return read_checker(ctx, &f);
    }
    if let Ok(path) = f.string(ctx) {
        let full = ctx.resolve(path);
        let image = (ctx.images.borrow_mut())
            .texture(&full, colour, Default::default())
            .map_err(|e| ctx.error(f.pos, &f.path, format!("cannot load the texture: {e}")))?;
        return Ok(Texture::Image {
            image,
            factor: Vec3::ONE,
            channel: (!colour).then_some(0),
        });
    }
    if colour {
        Ok(Texture::Constant(f.color(ctx)?))
    } else {
        let x = f.f32_where(ctx, "a number from 0 to 1, or the path of an image", |x| {
            (0.0..=1.0).contains(&x)
        })?;
        Ok(Texture::Constant(Vec3::splat(x)))
    }
}

fn read_material(ctx: &Ctx, mut t: Obj) -> Result<Material, SceneError> {
    let kind = t.kind(ctx, &MATERIAL_TYPES, "material")?;
    t.what = format!("{} (a {kind} material)", t.what);
    let roughness = |t: &Obj| {
        t.f32_or(ctx, "roughness", 0.0, "a GGX alpha from 0 (smooth) to 1", |x| {
            (0.0..=1.0).contains(&x)
        })
    };
    Ok(match kind {
        "conductor" => read_conductor(ctx, &t)?,
        "plastic" => {
            t.check_fields(ctx, &["type", "albedo", "ior", "roughness"])?;
            Material::Plastic {
                diffuse: read_texture(ctx, &t, "albedo", Vec3::splat(DEFAULT_ALBEDO), true)?,
                ior: t.f32_or(ctx, "ior", DEFAULT_IOR, "an index of refraction greater than 1", |x| {
                    x > 1.0
                })?,
                roughness: roughness(&t)?,
            }
        }
        "metal-rough" => read_metal_rough(ctx, &t)?,
        "diffuse" => {
            t.check_fields(ctx, &["type", "albedo", "checker"])?;
            let albedo = match (t.get("albedo"), t.get("checker")) {
                (Some(_), Some(c)) => {
                    return Err(ctx.error(
                        c.pos,
                        &c.path,
                        "a diffuse material takes either `albedo` or `checker`, not both",
                    ));
                }
                (None, Some(c)) => read_checker(ctx, &c)?,
                _ => read_texture(ctx, &t, "albedo", Vec3::splat(DEFAULT_ALBEDO), true)?,
            };
            Material::Diffuse { albedo }
        }
        "mirror" => {
            t.check_fields(ctx, &["type", "tint"])?;
            Material::Mirror {
                tint: t.color_or(ctx, "tint", Vec3::ONE)?,
            }
        }
        "glass" => {
            t.check_fields(ctx, &["type", "ior", "tint", "roughness"])?;
            let ior = t.f32_or(ctx, "ior", DEFAULT_IOR, "a positive index of refraction", |x| x > 0.0)?;
            let tint = t.color_or(ctx, "tint", Vec3::ONE)?;
            match roughness(&t)? {
                r if r > 0.0 => Material::RoughGlass {
                    ior,
                    tint,
                    roughness: r,
                },
                _ => Material::Glass { ior, tint },
            }
        }
        _ => {
            t.check_fields(ctx, &["type", "radiance"])?;
            Material::Emissive {
                radiance: t.req_color(ctx, "radiance")?,
            }
        }
    })
}

/// A `conductor`: a named `metal` or its `eta` and `k`.
fn read_conductor(ctx: &Ctx, t: &Obj) -> Result<Material, SceneError> {
    t.check_fields(ctx, &["type", "metal", "eta", "k", "tint", "roughness"])?;
    let (eta, k) = match t.get("metal") {
        Some(f) => {
            let name = f.string(ctx)?;
            glint_core::bsdf::conductor_preset(name).ok_or_else(|| {
                let names = glint_core::bsdf::CONDUCTOR_PRESETS;
                let hint = suggest(name, names).map_or(String::new(), |s| format!("did you mean `{s}`? "));
                ctx.error(
                    f.pos,
                    &f.path,
                    format!("unknown metal {name:?}: {hint}the known metals are {}", list(names)),
                )
            })?
        }
        None => (t.req_color(ctx, "eta")?, t.req_color(ctx, "k")?),
    };
    Ok(Material::Conductor {
        eta,
        k,
        tint: t.color_or(ctx, "tint", Vec3::ONE)?,
        roughness: read_texture(ctx, t, "roughness", Vec3::ZERO, false)?,
    })
}

/// A `metal-rough` material (glTF's), with its optional normal map.
fn read_metal_rough(ctx: &Ctx, t: &Obj) -> Result<Material, SceneError> {
    t.check_fields(
        ctx,
        &[
            "type",
            "base_color",
            "metallic",
            "roughness",
            "transmission",
            "ior",
            "normal_map",
            "normal_scale",
        ],
    )?;
    let normal_map = match t.get("normal_map") {
        None => None,
        Some(f) => {
            let path = ctx.resolve(f.string(ctx)?);
            let image = (ctx.images.borrow_mut())
                .texture(&path, false, Default::default())
                .map_err(|e| ctx.error(f.pos, &f.path, format!("cannot load the normal map: {e}")))?;
            Some(glint_core::material::NormalMap {
                image,
                scale: t.f32_or(ctx, "normal_scale", 1.0, "a number", |x| x.is_finite())?,
            })
        }
    };
    Ok(Material::MetalRough {
        base_color: read_texture(ctx, t, "base_color", Vec3::splat(DEFAULT_ALBEDO), true)?,
        metallic: read_texture(ctx, t, "metallic", Vec3::ZERO, false)?,
        roughness: read_texture(ctx, t, "roughness", Vec3::splat(0.5), false)?,
        transmission: t.f32_or(ctx, "transmission", 0.0, "a number from 0 to 1", |x| {
            (0.0..=1.0).contains(&x)
        })?,
        ior: t.f32_or(ctx, "ior", DEFAULT_IOR, "a positive index of refraction", |x| x > 0.0)?,
        normal_map,
    })
}

fn read_checker(ctx: &Ctx, field: &Field) -> Result<Texture, SceneError> {
    let t = field.table(ctx, "a checker texture".to_string())?;
    t.check_fields(ctx, &["a", "b", "scale"])?;
    let a = t.req_color(ctx, "a")?;
    let b = t.req_color(ctx, "b")?;
    let scale = t.f32_or(ctx, "scale", 1.0, "a positive size in scene units", |x| x > 0.0)?;
    Ok(Texture::Checker { a, b, scale })
}

const SHAPE_TYPES: [&str; 4] = ["sphere", "quad", "plane", "mesh"];

/// The fields every shape takes.
const SHAPE_COMMON: [&str; 8] = [
    "type",
    "material",
    "name",
    "transform",
    "animate",
    "two_sided",
    "emission",
    "emission_two_sided",
];

/// `SHAPE_COMMON` and `own`.
fn shape_fields<'f>(own: &[&'f str]) -> Vec<&'f str> {
    let mut all = SHAPE_COMMON[..1].to_vec();
    all.extend_from_slice(own);
    all.extend_from_slice(&SHAPE_COMMON[1..]);
    all
}

pub(super) fn read_shapes(
    ctx: &Ctx,
    root: &Obj,
    scene: &mut Scene,
    materials: &Materials,
    meshes: &Meshes,
    warnings: &mut Vec<String>,
) -> Result<(), SceneError> {
    let Some(field) = root.get("shapes") else {
        return Ok(());
    };
    for (i, mut t) in field.tables(ctx, |i| format!("shapes[{i}]"))?.into_iter().enumerate() {
        let kind = t.kind(ctx, &SHAPE_TYPES, "shape")?;
        t.what = format!("a {kind} ({})", t.path);
        let shape = match kind {
            "sphere" => {
                t.check_fields(ctx, &shape_fields(&["center", "radius"]))?;
                let (center, _) = t.req_vec3(ctx, "center")?;
                Shape::Sphere(Sphere::new(center, t.req_positive(ctx, "radius")?))
            }
            "quad" => {
                t.check_fields(ctx, &shape_fields(&["corner", "u", "v"]))?;
                Shape::Quad(read_quad(ctx, &t)?)
            }
            "plane" => {
                t.check_fields(ctx, &shape_fields(&["point", "normal"]))?;
                let (point, _) = t.req_vec3(ctx, "point")?;
                let (normal, nf) = t.req_vec3(ctx, "normal")?;
                Shape::Plane(Plane::new(point, normal).ok_or_else(|| zero_vector(ctx, &nf, normal))?)
            }
            _ => {
                let mut own = vec!["mesh"];
                own.extend_from_slice(&MESH_DATA);
                t.check_fields(ctx, &shape_fields(&own))?;
                read_mesh_shape(ctx, &t, meshes, warnings)?
            }
        };
        let motion = Animate::read(ctx, &t, &[], true)?.motion;
        let shape = geometry::transformed(ctx, &t, shape, motion)?;
        let material = material_ref(ctx, &t, materials)?;
        let name = t.name_or(ctx, || format!("{kind} #{i}"))?;
        let two_sided = match t.get("two_sided") {
            Some(f) => f.boolean(ctx)?,
            None => true,
        };
        let id = scene.add_object(name, shape, material);
        scene.objects[id as usize].two_sided = two_sided;
        if let Some(f) = t.get("emission") {
            let both = match t.get("emission_two_sided") {
                Some(b) => b.boolean(ctx)?,
                None => false,
            };
            let emits = match read_emission(ctx, &t, &f)? {
                (radiance, None) if radiance == Vec3::ZERO => true,
                (radiance, None) => scene.add_emitter(id, radiance, both).is_some(),
                (radiance, Some(image)) => scene.add_textured_emitter(id, radiance, image, both).is_some(),
            };
            if !emits {
                return Err(ctx.error(
                    f.pos,
                    &f.path,
                    format!("a {kind} cannot emit light: glint's area lights need a finite surface (a sphere, quad or mesh; spheres only scaled uniformly)"),
                ));
            }
        }
    }
    Ok(())
}

/// A shape's `emission`: a colour, or the path of an image (its texels at the surface's uv
/// are the radiance; sRGB-decoded where the file is 8-bit, as colour textures are).
fn read_emission(ctx: &Ctx, t: &Obj, f: &Field) -> Result<(Vec3, Option<Arc<ImageTexture>>), SceneError> {
    match read_texture(ctx, t, "emission", Vec3::ZERO, true)? {
        Texture::Constant(c) => Ok((c, None)),
        Texture::Image { image, factor, .. } => Ok((factor, Some(image))),
        Texture::Checker { .. } => Err(ctx.error(
            f.pos,
            &f.path,
            "expected a colour [r, g, b] or the path of an image, found a table",
        )),
    }
}

/// A mesh shape: `mesh = "NAME"` places a mesh from `[meshes]` (shared, not copied);
/// `positions`, `triangles`, ... give the shape its own mesh.
fn read_mesh_shape(ctx: &Ctx, t: &Obj, meshes: &Meshes, warnings: &mut Vec<String>) -> Result<Shape, SceneError> {
    let inline = t
        .keys()
        .into_iter()
        .find(|(k, _)| MESH_DATA.contains(k))
        .and_then(|(k, _)| t.get(k));
    match (t.get("mesh"), inline) {
        (Some(_), Some(d)) => Err(ctx.error(
            d.pos,
            &d.path,
            "a mesh shape takes either `mesh` (the name of a mesh from [meshes]) or an inline mesh (`positions`, `triangles`, ...), not both",
        )),
        (None, Some(_)) => Ok(Shape::Mesh(Arc::new(geometry::read_mesh(ctx, t, warnings)?))),
        (_, None) => {
            let f = t.require(
                ctx,
                "mesh",
                "the name of a mesh defined in a [meshes.NAME] table, or an inline mesh (`positions` and `triangles`)",
            )?;
            let name = f.string(ctx)?;
            match meshes.iter().find(|(n, _)| n == name) {
                Some((_, mesh)) => Ok(Shape::Mesh(Arc::clone(mesh))),
                None => {
                    let names: Vec<&str> = meshes.iter().map(|(n, _)| n.as_str()).collect();
                    Err(ctx.error(f.pos, &f.path, unknown_name("mesh", "meshes", name, &names)))
                }
            }
        }
    }
}

fn zero_vector(ctx: &Ctx, f: &Field, v: Vec3) -> SceneError {
    ctx.error(
        f.pos,
        &f.path,
        format!("expected a non-zero vector, found [{}, {}, {}]", v.x, v.y, v.z),
    )
}

/// `corner`, `u`, `v` of a quad shape or light, checked for degeneracy.
fn read_quad(ctx: &Ctx, t: &Obj) -> Result<Quad, SceneError> {
    let (corner, _) = t.req_vec3(ctx, "corner")?;
    let (u, uf) = t.req_vec3(ctx, "u")?;
    let (v, vf) = t.req_vec3(ctx, "v")?;
    if u == Vec3::ZERO {
        return Err(zero_vector(ctx, &uf, u));
    }
    if v == Vec3::ZERO {
        return Err(zero_vector(ctx, &vf, v));
    }
    Quad::new(corner, u, v).ok_or_else(|| {
        ctx.error(
            vf.pos,
            &vf.path,
            format!(
                "the quad is degenerate: expected edges `u` and `v` that are not parallel, found u = [{}, {}, {}] and v = [{}, {}, {}] (u x v = 0)",
                u.x, u.y, u.z, v.x, v.y, v.z
            ),
        )
    })
}

fn material_ref(ctx: &Ctx, t: &Obj, materials: &Materials) -> Result<MaterialId, SceneError> {
    let f = t.require(
        ctx,
        "material",
        "the name of a material defined in a [materials.NAME] table",
    )?;
    let name = f.string(ctx)?;
    if let Some((_, id)) = materials.iter().find(|(n, _)| n == name) {
        return Ok(*id);
    }
    let names: Vec<&str> = materials.iter().map(|(n, _)| n.as_str()).collect();
    Err(ctx.error(f.pos, &f.path, unknown_name("material", "materials", name, &names)))
}

/// `unknown material "glas": did you mean `glass`? the defined materials are ...`, for a
/// reference to a `[TABLE.NAME]` that does not exist.
fn unknown_name(what: &str, table: &str, name: &str, names: &[&str]) -> String {
    if names.is_empty() {
        format!(
            "unknown {what} {name:?}: no {table} are defined; add a [{}] table",
            join(table, name)
        )
    } else {
        let hint = suggest(name, names).map_or(String::new(), |s| format!("did you mean `{s}`? "));
        format!("unknown {what} {name:?}: {hint}the defined {table} are {}", list(names))
    }
}

const POSITION: (&str, FieldKind) = ("position", FieldKind::Vec3);
const INTENSITY: (&str, FieldKind) = ("intensity", FieldKind::Color);
const RADIANCE: (&str, FieldKind) = ("radiance", FieldKind::Color);

const LIGHT_TYPES: [&str; 5] = ["point", "spot", "directional", "sphere", "quad"];

pub(super) fn read_lights(ctx: &Ctx, root: &Obj, scene: &mut Scene) -> Result<(), SceneError> {
    let Some(field) = root.get("lights") else {
        return Ok(());
    };
    for (i, mut t) in field.tables(ctx, |i| format!("lights[{i}]"))?.into_iter().enumerate() {
        let kind = t.kind(ctx, &LIGHT_TYPES, "light")?;
        t.what = format!("a {kind} light ({})", t.path);
        let light = match kind {
            "point" => {
                t.check_fields(ctx, &["type", "position", "intensity", "name", "animate"])?;
                let anim = Animate::read(ctx, &t, &[POSITION, INTENSITY], false)?;
                let (position, _) = t.req_vec3(ctx, "position")?;
                Light::Point {
                    position: anim.vec3("position", position),
                    intensity: anim.vec3("intensity", t.req_color(ctx, "intensity")?),
                }
            }
            "spot" => {
                t.check_fields(
                    ctx,
                    &[
                        "type",
                        "position",
                        "look_at",
                        "intensity",
                        "cone_angle",
                        "falloff_angle",
                        "name",
                        "animate",
                    ],
                )?;
                let anim = Animate::read(ctx, &t, &[POSITION, ("look_at", FieldKind::Vec3), INTENSITY], false)?;
                let (position, _) = t.req_vec3(ctx, "position")?;
                let (target, tf) = t.req_vec3(ctx, "look_at")?;
                let (position, target) = (anim.vec3("position", position), anim.vec3("look_at", target));
                let direction = (target - position)
                    .try_normalize()
                    .ok_or_else(|| ctx.error(tf.pos, &tf.path, "expected a point different from `position`"))?;
                let cone = t.f32_or(
                    ctx,
                    "cone_angle",
                    30.0,
                    "a half-angle in degrees, greater than 0 and at most 90",
                    |x| x > 0.0 && x <= 90.0,
                )?;
                let falloff = t.f32_or(
                    ctx,
                    "falloff_angle",
                    5.0,
                    "an angle in degrees from 0 to cone_angle",
                    |x| (0.0..=90.0).contains(&x),
                )?;
                Light::Spot {
                    position,
                    direction,
                    intensity: anim.vec3("intensity", t.req_color(ctx, "intensity")?),
                    cos_falloff_start: (cone - falloff).max(0.0).to_radians().cos(),
                    cos_cutoff: cone.to_radians().cos(),
                }
            }
            "directional" => {
                t.check_fields(ctx, &["type", "direction", "irradiance", "name", "animate"])?;
                let anim = Animate::read(
                    ctx,
                    &t,
                    &[("direction", FieldKind::Vec3), ("irradiance", FieldKind::Color)],
                    false,
                )?;
                let (direction, df) = t.req_vec3(ctx, "direction")?;
                let direction = anim.vec3("direction", direction);
                let direction = direction
                    .try_normalize()
                    .ok_or_else(|| zero_vector(ctx, &df, direction))?;
                Light::Directional {
                    direction,
                    irradiance: anim.vec3("irradiance", t.req_color(ctx, "irradiance")?),
                }
            }
            "sphere" => {
                t.check_fields(ctx, &["type", "center", "radius", "radiance", "name", "animate"])?;
                let radius = ("radius", FieldKind::Number("a positive number", |x| x > 0.0));
                let anim = Animate::read(ctx, &t, &[("center", FieldKind::Vec3), radius, RADIANCE], false)?;
                let (center, _) = t.req_vec3(ctx, "center")?;
                let radius = anim.number("radius", t.req_positive(ctx, "radius")?);
                Light::Sphere {
                    sphere: Sphere::new(anim.vec3("center", center), radius),
                    radiance: anim.vec3("radiance", t.req_color(ctx, "radiance")?),
                }
            }
            _ => {
                t.check_fields(ctx, &["type", "corner", "u", "v", "radiance", "name", "animate"])?;
                let anim = Animate::read(ctx, &t, &[("corner", FieldKind::Vec3), RADIANCE], false)?;
                let quad = read_quad(ctx, &t)?;
                // Moving the corner moves the quad: its edges stay as they are.
                let quad = Quad::new(anim.vec3("corner", quad.corner), quad.u, quad.v).unwrap_or(quad);
                Light::Quad {
                    quad,
                    radiance: anim.vec3("radiance", t.req_color(ctx, "radiance")?),
                }
            }
        };
        let name = t.name_or(ctx, || format!("{kind} light #{i}"))?;
        scene.add_light(name, light);
    }
    Ok(())
}
