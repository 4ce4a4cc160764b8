//! Triangle meshes (the `[meshes.NAME]` tables, and inline meshes on `type = "mesh"`
//! shapes) and the `transform` of shapes.
//!
//! Mesh data can be long, so it is read element by element without building a field path
//! until there is an error to report ([`Elem`]). Every index is checked against the number
//! of positions here, so that an error can point at the triangle element that is wrong;
//! what [`Mesh::new`] still skips (zero-area triangles) becomes a warning.

use super::doc::{value_pos, Ctx, Elem, Field, Obj};
use super::SceneError;
use glam::{Affine3A, DAffine3, DMat3, DQuat, DVec3, Vec2, Vec3};
use glint_core::mesh::{Mesh, MeshReport};
use glint_core::shape::{Instance, Shape};
use std::sync::Arc;
use toml_edit::{Item, Value};

/// The user's meshes, by name, in file order: each is built once and shared by every
/// shape that places it.
pub(super) type Meshes = Vec<(String, Arc<Mesh>)>;

/// The fields that hold a mesh's data, in a `[meshes.NAME]` table or inline on a shape.
pub(super) const MESH_DATA: [&str; 5] = ["positions", "triangles", "normals", "uvs", "colors"];

const VEC3: &str = "an array of 3 numbers [x, y, z]";

pub(super) fn read_meshes(ctx: &Ctx, root: &Obj, warnings: &mut Vec<String>) -> Result<Meshes, SceneError> {
    let mut out = Meshes::new();
    let Some(field) = root.get("meshes") else {
        return Ok(out);
    };
    let table = field.table(ctx, "the [meshes] table".to_string())?;
    for (name, _) in table.keys() {
        let Some(f) = table.get(name) else { continue };
        let t = f.table(ctx, format!("mesh `{name}`"))?;
        let mut fields = MESH_DATA.to_vec();
        fields.extend(["file", "vertex_colors"]);
        t.check_fields(ctx, &fields)?;
        let mesh =
            match t.get("file") {
                Some(f) if t.get("positions").is_none() => read_mesh_file(ctx, &t, &f, warnings)?,
                Some(f) => return Err(ctx.error(
                    f.pos,
                    &f.path,
                    "a mesh takes either `file` (a .ply or .obj file) or inline `positions` and `triangles`, not both",
                )),
                None => read_mesh(ctx, &t, warnings)?,
            };
        out.push((name.to_string(), Arc::new(mesh)));
    }
    Ok(out)
}

/// A `[meshes.NAME] file = "..."` mesh (the table `t`): a PLY, or all of an OBJ's groups as
/// one mesh. `vertex_colors = true` uses a PLY's `red green blue` as the mesh's colours.
fn read_mesh_file(ctx: &Ctx, t: &Obj, f: &super::doc::Field, warnings: &mut Vec<String>) -> Result<Mesh, SceneError> {
    let path = ctx.resolve(f.string(ctx)?);
    let colors_field = t.get("vertex_colors");
    let use_colors = match &colors_field {
        Some(c) => c.boolean(ctx)?,
        None => false,
    };
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let at = |e: SceneError| ctx.error(f.pos, &f.path, format!("cannot load the mesh: {e}"));
    let (mesh, report) = match ext.as_deref() {
        Some("ply") => {
            let d = crate::ply::read_ply(&path).map_err(at)?;
            let colors = if use_colors { d.colors } else { None };
            if let (true, None, Some(c)) = (use_colors, &colors, &colors_field) {
                warnings.push(
                    ctx.error(
                        c.pos,
                        &c.path,
                        "the PLY file has no `red green blue` vertex colours: none are used",
                    )
                    .to_string(),
                );
            }
            Mesh::with_colors(d.positions, d.triangles, d.normals, d.uvs, colors)
        }
        Some("obj") => {
            let models = crate::obj::read_obj(&path, warnings).map_err(at)?;
            // Concatenate the groups (their materials are not used here).
            let (mut p, mut t) = (Vec::new(), Vec::new());
            for m in &models {
                let base = p.len() as u32;
                p.extend(m.mesh.triangles().flatten());
                t.extend(
                    (0..m.mesh.triangle_count() as u32).map(|i| [base + 3 * i, base + 3 * i + 1, base + 3 * i + 2]),
                );
            }
            Mesh::new(p, t, None, None)
        }
        _ => {
            return Err(ctx.error(
                f.pos,
                &f.path,
                format!(
                    "unknown mesh file type {:?}: expected a .ply or .obj file",
                    path.display().to_string()
                ),
            ))
        }
    }
    .map_err(|e| ctx.error(f.pos, &f.path, e.to_string()))?;
    if report.skipped() > 0 {
        warnings.push(ctx.error(f.pos, &f.path, report.to_string()).to_string());
    }
    Ok(mesh)
}

const POSITIONS: &str = "an array of vertex positions [[x, y, z], ...]";
const TRIANGLES: &str = "an array of triangles [[a, b, c], ...], each 3 indices into `positions`";
const NORMALS: &str = "an array of vertex normals [[x, y, z], ...]";
const UVS: &str = "an array of texture coordinates [[u, v], ...]";
const COLORS: &str = "an array of linear RGB vertex colours [[r, g, b], ...]";

/// The mesh in the `positions`, `triangles`, `normals` and `uvs` fields of `t` (a
/// `[meshes.NAME]` table or a mesh shape). Warnings (skipped triangles) point at `t`.
pub(super) fn read_mesh(ctx: &Ctx, t: &Obj, warnings: &mut Vec<String>) -> Result<Mesh, SceneError> {
    let pf = t.require(ctx, "positions", POSITIONS)?;
    let positions = vec3_list(ctx, &pf, POSITIONS, "a vertex position")?;
    let tf = t.require(ctx, "triangles", TRIANGLES)?;
    let triangles = read_triangles(ctx, &tf, positions.len())?;
    let normals = match t.get("normals") {
        None => None,
        Some(f) => {
            count_per_vertex(ctx, &f, NORMALS, "normal", positions.len())?;
            let normals = vec3_list(ctx, &f, NORMALS, "a vertex normal")?;
            if let Some(first) = normals.iter().position(|n| *n == Vec3::ZERO) {
                let zeros = normals.iter().filter(|n| **n == Vec3::ZERO).count();
                let message = format!(
                    "{zeros} of {} normals are zero (the first is {}[{first}]); the triangles use their face normal at those vertices",
                    normals.len(),
                    f.path
                );
                warnings.push(ctx.error(f.pos, &f.path, message).to_string());
            }
            Some(normals)
        }
    };
    let uvs = match t.get("uvs") {
        None => None,
        Some(f) => {
            count_per_vertex(ctx, &f, UVS, "uv", positions.len())?;
            let uvs = number_list::<2>(ctx, &f, UVS, "texture coordinates: an array of 2 numbers [u, v]")?;
            Some(uvs.into_iter().map(Vec2::from).collect())
        }
    };
    let colors = match t.get("colors") {
        None => None,
        Some(f) => {
            count_per_vertex(ctx, &f, COLORS, "colour", positions.len())?;
            Some(vec3_list(ctx, &f, COLORS, "a vertex colour")?)
        }
    };
    let no_triangles = triangles.is_empty();
    // The counts and indices are checked above; what is left is the mesh being too large
    // to index with 32 bits.
    let (mesh, report) = Mesh::with_colors(positions, triangles, normals, uvs, colors)
        .map_err(|e| ctx.error(t.pos, &t.path, e.to_string()))?;
    if no_triangles {
        warnings.push(
            ctx.error(tf.pos, &tf.path, "the mesh has no triangles: it is invisible")
                .to_string(),
        );
    } else if report.skipped() > 0 {
        warnings.push(ctx.error(t.pos, &t.path, skipped(&report)).to_string());
    }
    Ok(mesh)
}

/// "skipped 2 of 10 triangles (2 degenerate, zero area)".
fn skipped(r: &MeshReport) -> String {
    let mut why = Vec::new();
    if r.degenerate > 0 {
        why.push(format!("{} degenerate, zero area", r.degenerate));
    }
    if r.non_finite > 0 {
        why.push(format!("{} with NaN or infinite vertices", r.non_finite));
    }
    if r.bad_index > 0 {
        why.push(format!("{} with vertex indices out of range", r.bad_index));
    }
    let mut message = format!(
        "skipped {} of {} triangles ({})",
        r.skipped(),
        r.triangles_in,
        why.join("; ")
    );
    if r.triangles_kept == 0 {
        message.push_str(": nothing is left of the mesh, it is invisible");
    }
    message
}

/// An array of `[x, y, z]`; `what` names one element ("a vertex position").
fn vec3_list(ctx: &Ctx, f: &Field, expect: &str, what: &str) -> Result<Vec<Vec3>, SceneError> {
    let list = number_list::<3>(ctx, f, expect, &format!("{what}: {VEC3}"))?;
    Ok(list.into_iter().map(Vec3::from).collect())
}

/// An array of arrays of `N` numbers; `elem_expect` says what one element must be.
fn number_list<const N: usize>(
    ctx: &Ctx,
    f: &Field,
    expect: &str,
    elem_expect: &str,
) -> Result<Vec<[f32; N]>, SceneError> {
    let a = f.array(ctx, expect)?;
    let mut out = Vec::with_capacity(a.len());
    for (index, v) in a.iter().enumerate() {
        let e = Elem {
            v,
            parent: &f.path,
            index,
            fallback: f.pos,
        };
        out.push(e.numbers::<N>(ctx, elem_expect)?);
    }
    Ok(out)
}

/// Normals and uvs come one per vertex.
fn count_per_vertex(ctx: &Ctx, f: &Field, expect: &str, what: &str, vertices: usize) -> Result<(), SceneError> {
    let got = f.array(ctx, expect)?.len();
    if got == vertices {
        return Ok(());
    }
    Err(ctx.error(
        f.pos,
        &f.path,
        format!("expected one {what} per vertex, {vertices} (as many as `positions` has), found {got} {what}s"),
    ))
}

fn read_triangles(ctx: &Ctx, f: &Field, vertices: usize) -> Result<Vec<[u32; 3]>, SceneError> {
    const EXPECT: &str = "a triangle: an array of 3 vertex indices [a, b, c]";
    let a = f.array(ctx, TRIANGLES)?;
    let range = match vertices {
        0 => "a vertex index, but `positions` is empty".to_string(),
        n => format!("a vertex index: an integer from 0 to {}", n - 1),
    };
    let mut out = Vec::with_capacity(a.len());
    for (index, v) in a.iter().enumerate() {
        let e = Elem {
            v,
            parent: &f.path,
            index,
            fallback: f.pos,
        };
        let (corners, path) = e.elems(ctx, EXPECT)?;
        if corners.len() != 3 {
            return Err(e.wrong(ctx, EXPECT));
        }
        let mut tri = [0u32; 3];
        for (k, (slot, c)) in tri.iter_mut().zip(corners.iter()).enumerate() {
            match c {
                // vertices < u32::MAX (Mesh::new checks), so the index fits.
                Value::Integer(i) if (0..vertices as i64).contains(i.value()) => *slot = *i.value() as u32,
                _ => {
                    let c = Elem {
                        v: c,
                        parent: &path,
                        index: k,
                        fallback: e.pos(),
                    };
                    return Err(bad_index(ctx, &c, &range, vertices));
                }
            }
        }
        out.push(tri);
    }
    Ok(out)
}

fn bad_index(ctx: &Ctx, c: &Elem, range: &str, vertices: usize) -> SceneError {
    let found = ctx.describe_value(c.v);
    let message = match c.v {
        Value::Integer(i) if *i.value() < 0 => {
            format!("expected {range}, found {found} (indices are 0-based and cannot be negative)")
        }
        Value::Integer(i) => match vertices {
            0 => format!("vertex index {} is out of range: `positions` is empty", i.value()),
            1 => format!(
                "vertex index {} is out of range: `positions` has 1 vertex, so the only index is 0",
                i.value()
            ),
            n => format!(
                "vertex index {} is out of range: `positions` has {n} vertices, so indices go from 0 to {}",
                i.value(),
                n - 1
            ),
        },
        Value::Float(_) => format!("expected {range}, found {found} (a float; indices are integers)"),
        _ => format!("expected {range}, found {found}"),
    };
    ctx.error(c.pos(), &c.path(), message)
}

// ---- Transforms ----

/// A number for messages, in its shortest form: `1`, `0.25`, `1e-30`.
fn num(x: f32) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map_or(s.clone(), str::to_string)
}

/// `[1, 0.5, 1e-30]`
fn nums(v: Vec3) -> String {
    format!("[{}, {}, {}]", num(v.x), num(v.y), num(v.z))
}

/// `shape` placed by the `transform` field of `t` and then moved by `motion` (the
/// animated transform at the time being loaded), if it has either: an [`Instance`]; the
/// shape itself without them, or where they make exactly the identity.
pub(super) fn transformed(ctx: &Ctx, t: &Obj, shape: Shape, motion: Option<Affine3A>) -> Result<Shape, SceneError> {
    let (world, f) = match t.get("transform") {
        Some(f) => (read_transform(ctx, &f)?, Some(f)),
        None => (Affine3A::IDENTITY, None),
    };
    let world = motion.map_or(world, |m| m * world);
    if world == Affine3A::IDENTITY {
        return Ok(shape);
    }
    let (pos, path) = match (&motion, f) {
        (None, Some(f)) => (f.pos, f.path),
        _ => t.get("animate").map_or((t.pos, t.path.clone()), |a| (a.pos, a.path)),
    };
    match Instance::new(shape, world) {
        Some(instance) => Ok(Shape::Instance(Arc::new(instance))),
        None => Err(ctx.error(
            pos,
            &path,
            format!(
                "the transform is not invertible in 32-bit floats: its parts multiply to a matrix with determinant {} and translation {}",
                num(world.matrix3.determinant()),
                nums(world.translation.into())
            ),
        )),
    }
}

/// world = matrix * translate * rotate * scale (scale applies first), composed in f64 and
/// rounded to f32 once. Each part is checked on its own, so that an error points at the
/// part that makes the transform singular; [`transformed`] checks the whole.
pub(super) fn read_transform(ctx: &Ctx, f: &Field) -> Result<Affine3A, SceneError> {
    let t = f.table(ctx, format!("the transform ({})", f.path))?;
    t.check_fields(ctx, &["translate", "rotate", "scale", "matrix"])?;
    let translate = match t.get("translate") {
        Some(f) => DAffine3::from_translation(f.vec3(ctx)?.as_dvec3()),
        None => DAffine3::IDENTITY,
    };
    let rotate = match t.get("rotate") {
        Some(f) => read_rotations(ctx, &f)?,
        None => DAffine3::IDENTITY,
    };
    let scale = match t.get("scale") {
        Some(f) => read_scale(ctx, &f)?,
        None => DAffine3::IDENTITY,
    };
    let matrix = match t.get("matrix") {
        Some(f) => read_matrix(ctx, &f)?,
        None => DAffine3::IDENTITY,
    };
    Ok(to_f32(&(matrix * translate * rotate * scale)))
}

fn to_f32(a: &DAffine3) -> Affine3A {
    Affine3A::from_mat3_translation(a.matrix3.as_mat3(), a.translation.as_vec3())
}

/// What [`Instance::new`] accepts: finite, invertible, with a finite inverse, in f32.
fn invertible(a: &DAffine3) -> bool {
    let a = to_f32(a);
    let det = a.matrix3.determinant();
    if !(det.is_finite() && det != 0.0 && a.translation.is_finite()) {
        return false;
    }
    let inverse = a.inverse();
    inverse.matrix3.is_finite() && inverse.translation.is_finite()
}

const ROTATE: &str = "a rotation { axis = [x, y, z], angle = degrees } or an array of them";

/// One rotation, or a list applied in order (the first is applied first).
fn read_rotations(ctx: &Ctx, f: &Field) -> Result<DAffine3, SceneError> {
    if f.is_table() {
        return read_rotation(ctx, f.table(ctx, format!("the rotation ({})", f.path))?);
    }
    if !matches!(f.item, Item::ArrayOfTables(_) | Item::Value(Value::Array(_))) {
        return Err(ctx.error(
            f.pos,
            &f.path,
            format!("expected {ROTATE}, found {}", ctx.describe(f.item)),
        ));
    }
    let mut out = DAffine3::IDENTITY;
    for t in f.tables(ctx, |i| format!("the rotation ({}[{i}])", f.path))? {
        out = read_rotation(ctx, t)? * out;
    }
    Ok(out)
}

pub(super) fn read_rotation(ctx: &Ctx, t: Obj) -> Result<DAffine3, SceneError> {
    t.check_fields(ctx, &["axis", "angle"])?;
    let (axis, af) = t.req_vec3(ctx, "axis")?;
    // Every non-zero f32 vector has a finite, non-zero length in f64.
    let Some(unit) = axis.as_dvec3().try_normalize() else {
        return Err(ctx.error(
            af.pos,
            &af.path,
            format!("expected a non-zero axis, found {}", nums(axis)),
        ));
    };
    let angle = t
        .require(ctx, "angle", "an angle in degrees")?
        .f32_where(ctx, "an angle in degrees", |_| true)?;
    let q = DQuat::from_axis_angle(unit, (angle as f64).to_radians());
    Ok(DAffine3::from_mat3(DMat3::from_quat(q)))
}

pub(super) fn read_scale(ctx: &Ctx, f: &Field) -> Result<DAffine3, SceneError> {
    let s = match f.item.as_value() {
        Some(Value::Integer(_) | Value::Float(_)) => DVec3::splat(f.f32_where(
            ctx,
            "a non-zero scale factor (a zero scale flattens the shape: the transform would not be invertible)",
            |x| x != 0.0,
        )? as f64),
        _ => {
            let expect = "a scale factor or an array of 3 of them [x, y, z]";
            let v = match f.item.as_value() {
                Some(Value::Array(_)) => f.vec3(ctx)?,
                _ => {
                    return Err(ctx.error(
                        f.pos,
                        &f.path,
                        format!("expected {expect}, found {}", ctx.describe(f.item)),
                    ))
                }
            };
            if v.cmpeq(Vec3::ZERO).any() {
                return Err(ctx.error(
                    f.pos,
                    &f.path,
                    format!(
                        "expected non-zero scale factors, found {} (a zero scale flattens the shape: the transform would not be invertible)",
                        nums(v)
                    ),
                ));
            }
            v.as_dvec3()
        }
    };
    let scale = DAffine3::from_scale(s);
    if !invertible(&scale) {
        return Err(ctx.error(
            f.pos,
            &f.path,
            format!(
                "the scale {} is too extreme: the transform would not be invertible in 32-bit floats",
                nums(s.as_vec3())
            ),
        ));
    }
    Ok(scale)
}

/// A 4x4 matrix, written as 4 rows; the last row must be [0, 0, 0, 1].
pub(super) fn read_matrix(ctx: &Ctx, f: &Field) -> Result<DAffine3, SceneError> {
    const EXPECT: &str = "a 4x4 matrix: an array of 4 rows of 4 numbers, the last row [0, 0, 0, 1]";
    let a = f.array(ctx, EXPECT)?;
    if a.len() != 4 {
        return Err(ctx.error(
            f.pos,
            &f.path,
            format!("expected {EXPECT}, found {}", ctx.describe(f.item)),
        ));
    }
    const LAST: [f32; 4] = [0.0, 0.0, 0.0, 1.0];
    let mut rows = [[0.0f64; 4]; 4];
    for (index, (row, v)) in rows.iter_mut().zip(a.iter()).enumerate() {
        let e = Elem {
            v,
            parent: &f.path,
            index,
            fallback: f.pos,
        };
        let r = e.numbers::<4>(ctx, "a matrix row: an array of 4 numbers")?;
        *row = r.map(f64::from);
        if index < 3 {
            continue;
        }
        if let (Some(k), Value::Array(elems)) = ((0..4).find(|&k| r[k] != LAST[k]), v) {
            let pos = elems.get(k).map_or(e.pos(), |x| value_pos(x, e.pos()));
            return Err(ctx.error(
                pos,
                &format!("{}[{k}]", e.path()),
                format!(
                    "expected {}: the last row of the matrix must be [0, 0, 0, 1] (only affine transforms are supported), found {}",
                    LAST[k],
                    ctx.describe_value(elems.get(k).unwrap_or(v))
                ),
            ));
        }
    }
    let m = DAffine3::from_cols(
        DVec3::new(rows[0][0], rows[1][0], rows[2][0]),
        DVec3::new(rows[0][1], rows[1][1], rows[2][1]),
        DVec3::new(rows[0][2], rows[1][2], rows[2][2]),
        DVec3::new(rows[0][3], rows[1][3], rows[2][3]),
    );
    if !invertible(&m) {
        let det = to_f32(&m).matrix3.determinant();
        let why = if det == 0.0 {
            "its 3x3 part has determinant 0: it would flatten the shape".to_string()
        } else {
            format!(
                "its 3x3 part has determinant {}: too extreme for 32-bit floats",
                num(det)
            )
        };
        return Err(ctx.error(f.pos, &f.path, format!("the matrix is not invertible: {why}")));
    }
    Ok(m)
}
