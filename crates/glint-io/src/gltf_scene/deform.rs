//! Deforming glTF meshes: morph targets (`targets`, with the mesh's or node's `weights`,
//! maybe animated) and skins (`JOINTS_n` / `WEIGHTS_n` against a skin's joints and
//! inverse bind matrices). At time t a vertex is first morphed,
//! `p = base + sum_i w_i * target_i` (normals likewise, then renormalised), then skinned,
//! `p' = sum_j w_j * (world(joint_j) * inverseBind_j) * p`, normals by the inverse
//! transpose of the blended matrix.
//!
//! The vertices and triangles are the rest pose's at every time (the core's
//! [`glint_core::mesh::Mesh::deformed`] decides which triangles to keep from the rest
//! positions), so a deformed mesh has the same triangles in the same order at every time.

use super::data::{component_type, read_accessor, Buffers};
use super::Fail;
use glam::{Mat3, Mat4, Vec3};
use gltf::json;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::mesh::Semantic;
use gltf::json::validation::Checked;

/// The displacements of one morph target, one per vertex (absent attributes are zero).
pub(super) struct Target {
    pub positions: Option<Vec<Vec3>>,
    pub normals: Option<Vec<Vec3>>,
}

/// Up to four joint influences of one vertex: (joint index in the skin, weight).
pub(super) type Influences = [(u32, f32); 4];

/// Reads a primitive's morph targets (POSITION and NORMAL; TANGENT is not read, as glint
/// derives its tangents from the uvs). Each must hold one displacement per vertex.
pub(super) fn read_targets(
    root: &json::Root,
    buffers: &Buffers,
    prim: &json::mesh::Primitive,
    field: &str,
    n: usize,
) -> Result<Vec<Target>, Fail> {
    let read = |a: Option<json::Index<json::Accessor>>, f: String| -> Result<Option<Vec<Vec3>>, Fail> {
        let Some(a) = a else { return Ok(None) };
        let (v, _) = read_accessor(root, buffers, a.value(), &f, &[Type::Vec3], |x| x as f32)?;
        let v: Vec<Vec3> = v.chunks_exact(3).map(Vec3::from_slice).collect();
        if v.len() != n {
            return Err(Fail::at(f, format!("{} displacements for {n} vertices", v.len())));
        }
        Ok(Some(v))
    };
    let targets = prim.targets.as_deref().unwrap_or_default();
    targets
        .iter()
        .enumerate()
        .map(|(i, t)| {
            Ok(Target {
                positions: read(t.positions, format!("{field}.targets[{i}].POSITION"))?,
                normals: read(t.normals, format!("{field}.targets[{i}].NORMAL"))?,
            })
        })
        .collect()
}

/// The base positions and normals moved by the targets with `weights` (one per target).
pub(super) fn morph(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    targets: &[Target],
    weights: &[f32],
) -> (Vec<Vec3>, Option<Vec<Vec3>>) {
    let mut p = positions.to_vec();
    let mut nrm = normals.map(<[Vec3]>::to_vec);
    for (t, &w) in targets.iter().zip(weights) {
        if w == 0.0 {
            continue;
        }
        if let Some(d) = &t.positions {
            p.iter_mut().zip(d).for_each(|(p, d)| *p += *d * w);
        }
        if let (Some(nrm), Some(d)) = (nrm.as_mut(), &t.normals) {
            nrm.iter_mut().zip(d).for_each(|(n, d)| *n += *d * w);
        }
    }
    // Zero normals stay zero: the mesh falls back to the face normal there.
    let nrm = nrm.map(|v| v.into_iter().map(Vec3::normalize_or_zero).collect());
    (p, nrm)
}

/// Reads JOINTS_k / WEIGHTS_k for every set k present (two sets, eight influences, at most;
/// more give `Ok` with a warning message). Joint indices must name joints of a skin with
/// `joints` joints.
pub(super) fn read_influences(
    root: &json::Root,
    buffers: &Buffers,
    prim: &json::mesh::Primitive,
    field: &str,
    n: usize,
    joints: usize,
) -> Result<(Vec<Vec<Influences>>, Option<String>), Fail> {
    let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
    let mut sets = Vec::new();
    for k in 0..2 {
        let (Some(j), Some(w)) = (attr(Semantic::Joints(k)), attr(Semantic::Weights(k))) else {
            break;
        };
        let jfield = format!("{field}.attributes[\"JOINTS_{k}\"]");
        let wfield = format!("{field}.attributes[\"WEIGHTS_{k}\"]");
        let ji = read_joints(root, buffers, j, &jfield, n, joints)?;
        let wi = read_weights(root, buffers, w, &wfield, n)?;
        sets.push(
            ji.into_iter()
                .zip(wi)
                .map(|(j, w)| std::array::from_fn(|i| (j[i], w[i])))
                .collect(),
        );
    }
    let more = prim
        .attributes
        .keys()
        .any(|s| matches!(s, Checked::Valid(Semantic::Joints(k) | Semantic::Weights(k)) if *k >= 2));
    let warning = more.then(|| {
        "more than 8 joint influences per vertex (JOINTS_2 and beyond) are not supported; glint uses JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1".to_string()
    });
    Ok((sets, warning))
}

fn read_joints(
    root: &json::Root,
    buffers: &Buffers,
    a: usize,
    field: &str,
    n: usize,
    joints: usize,
) -> Result<Vec<[u32; 4]>, Fail> {
    if !matches!(component_type(root, a), Some(ComponentType::U8 | ComponentType::U16)) {
        return Err(Fail::at(field, "joint indices must be UNSIGNED_BYTE or UNSIGNED_SHORT"));
    }
    let (v, _) = read_accessor(root, buffers, a, field, &[Type::Vec4], |x| x as u32)?;
    if v.len() != 4 * n {
        return Err(Fail::at(field, format!("{} joint sets for {n} vertices", v.len() / 4)));
    }
    if let Some((i, &j)) = v.iter().enumerate().find(|&(_, &j)| j as usize >= joints) {
        return Err(Fail::at(
            field,
            format!(
                "vertex {} names joint {j}, but the node's skin has {joints} joints",
                i / 4
            ),
        ));
    }
    Ok(v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
}

fn read_weights(root: &json::Root, buffers: &Buffers, a: usize, field: &str, n: usize) -> Result<Vec<[f32; 4]>, Fail> {
    let normalized = root.accessors.get(a).is_some_and(|acc| acc.normalized);
    match component_type(root, a) {
        Some(ComponentType::F32) => {}
        Some(ComponentType::U8 | ComponentType::U16) if normalized => {}
        _ => {
            return Err(Fail::at(
                field,
                "joint weights must be FLOAT, or UNSIGNED_BYTE or UNSIGNED_SHORT with normalized: true",
            ))
        }
    }
    let (v, _) = read_accessor(root, buffers, a, field, &[Type::Vec4], |x| x as f32)?;
    if v.len() != 4 * n {
        return Err(Fail::at(field, format!("{} weight sets for {n} vertices", v.len() / 4)));
    }
    Ok(v.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect())
}

/// A skin's inverse bind matrices, one per joint (identity where the skin gives none).
pub(super) fn inverse_binds(root: &json::Root, buffers: &Buffers, si: usize) -> Result<Vec<Mat4>, Fail> {
    let Some(skin) = root.skins.get(si) else {
        return Err(Fail::at(format!("skins[{si}]"), "the skin does not exist"));
    };
    let joints = skin.joints.len();
    let Some(a) = skin.inverse_bind_matrices else {
        return Ok(vec![Mat4::IDENTITY; joints]);
    };
    let field = format!("skins[{si}].inverseBindMatrices");
    let (v, _) = read_accessor(root, buffers, a.value(), &field, &[Type::Mat4], |x| x as f32)?;
    let m: Vec<Mat4> = v.chunks_exact(16).map(Mat4::from_cols_slice).collect();
    if m.len() < joints {
        return Err(Fail::at(
            field,
            format!(
                "{} matrices for {joints} joints: one inverse bind matrix per joint",
                m.len()
            ),
        ));
    }
    Ok(m)
}

/// Skins positions and normals with `joint_mats` (world(joint) * inverseBind, per joint).
/// Weights are scaled to sum to one (quantised weights rarely sum exactly); a vertex with
/// no weight at all stays where the mesh puts it.
pub(super) fn skin(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    sets: &[Vec<Influences>],
    joint_mats: &[Mat4],
) -> (Vec<Vec3>, Option<Vec<Vec3>>) {
    let mut p = Vec::with_capacity(positions.len());
    let mut nrm = normals.map(|n| Vec::with_capacity(n.len()));
    for (v, &pos) in positions.iter().enumerate() {
        let m = blend(sets.iter().flat_map(|s| s[v]), joint_mats);
        p.push(m.transform_point3(pos));
        if let (Some(out), Some(n)) = (nrm.as_mut(), normals) {
            out.push(normal_matrix(Mat3::from_mat4(m)) * n[v]);
        }
    }
    let nrm = nrm.map(|v| v.into_iter().map(Vec3::normalize_or_zero).collect());
    (p, nrm)
}

/// The weighted sum of the joints' matrices (joint indices were checked when read).
fn blend(influences: impl Iterator<Item = (u32, f32)>, joint_mats: &[Mat4]) -> Mat4 {
    let mut sum = Mat4::ZERO;
    let mut total = 0.0;
    for (j, w) in influences {
        if w != 0.0 {
            if let Some(m) = joint_mats.get(j as usize) {
                sum += *m * w;
                total += w;
            }
        }
    }
    if total > 0.0 && total.is_finite() {
        sum * (1.0 / total)
    } else {
        Mat4::IDENTITY
    }
}

/// The matrix normals transform by: the inverse transpose, computed as the cofactor matrix
/// (the inverse transpose times the determinant, with its sign taken out) so that a
/// singular matrix gives a usable (or zero) normal instead of infinities.
fn normal_matrix(m: Mat3) -> Mat3 {
    let (a, b, c) = (m.x_axis, m.y_axis, m.z_axis);
    let cof = Mat3::from_cols(b.cross(c), c.cross(a), a.cross(b));
    if m.determinant() < 0.0 {
        -cof
    } else {
        cof
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    #[test]
    fn morph_adds_the_weighted_targets_and_renormalises_normals() {
        let base = [Vec3::ZERO, Vec3::X];
        let normals = [Vec3::Z, Vec3::Z];
        let targets = [
            Target {
                positions: Some(vec![Vec3::Y, Vec3::Y]),
                normals: Some(vec![Vec3::X, Vec3::ZERO]),
            },
            Target {
                positions: Some(vec![Vec3::Z, Vec3::ZERO]),
                normals: None,
            },
        ];
        let (p, n) = morph(&base, Some(&normals), &targets, &[0.5, 2.0]);
        assert_eq!(p, [Vec3::new(0.0, 0.5, 2.0), Vec3::new(1.0, 0.5, 0.0)]);
        let n = n.unwrap();
        assert!(n[0].abs_diff_eq(Vec3::new(0.5, 0.0, 1.0).normalize(), 1e-6));
        assert_eq!(n[1], Vec3::Z);
    }

    #[test]
    fn skinning_blends_the_joint_matrices() {
        let quarter = Mat4::from_rotation_z(FRAC_PI_2);
        let moved = Mat4::from_translation(Vec3::new(0.0, 0.0, 3.0));
        let mats = [quarter, moved];
        let sets = vec![vec![
            [(0, 1.0), (1, 0.0), (0, 0.0), (0, 0.0)],
            [(0, 0.5), (1, 0.5), (0, 0.0), (0, 0.0)],
            [(0, 0.0); 4],
        ]];
        let p = [Vec3::X, Vec3::X, Vec3::X];
        let (out, n) = skin(&p, Some(&[Vec3::X; 3]), &sets, &mats);
        assert!(out[0].abs_diff_eq(Vec3::Y, 1e-6));
        // Half a quarter turn's matrix plus half a translation (a linear blend, not a turn).
        assert!(out[1].abs_diff_eq(Vec3::new(0.5, 0.5, 1.5), 1e-6), "{}", out[1]);
        assert_eq!(out[2], Vec3::X);
        assert!(n.unwrap()[0].abs_diff_eq(Vec3::Y, 1e-6));
    }

    #[test]
    fn normals_follow_the_inverse_transpose() {
        // Squashing y by 1/2 tilts a 45-degree normal towards y, and a mirror keeps it outward.
        let m = Mat3::from_diagonal(Vec3::new(1.0, 0.5, 1.0));
        let n = (normal_matrix(m) * Vec3::new(1.0, 1.0, 0.0)).normalize();
        assert!(n.abs_diff_eq(Vec3::new(1.0, 2.0, 0.0).normalize(), 1e-6));
        let mirror = Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0));
        assert!((normal_matrix(mirror) * Vec3::X).abs_diff_eq(-Vec3::X, 1e-6));
    }
}
