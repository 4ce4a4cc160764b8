//! Wavefront OBJ files through the `tobj` crate: faces triangulated, one index per vertex
//! (so normals and uvs line up), one mesh per model, its MTL material mapped to glint's
//! materials (see [`mtl_material`]) and its `Ke` to an area light.

use crate::image_in::ImageCache;
use crate::scene::SceneError;
use glam::{Vec2, Vec3};
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::texture::Texture;
use std::path::Path;

/// One model of an OBJ file.
pub struct ObjModel {
    pub name: String,
    pub mesh: Mesh,
    /// Its material from the .mtl, when that loaded and names one.
    pub material: Option<Material>,
    /// Its emitted radiance (`Ke`), when not black.
    pub emission: Option<Vec3>,
}

/// Reads an OBJ file; what loaded but was skipped (triangles, a missing .mtl) goes into
/// `warnings`.
pub fn read_obj(path: &Path, warnings: &mut Vec<String>) -> Result<Vec<ObjModel>, SceneError> {
    let file = path.display().to_string();
    let error = |message: String| SceneError::whole_file(&file, message);
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..tobj::LoadOptions::default()
    };
    // The .mtl files go through glint's own check first: tobj 4.0.5 panics on a colour line
    // with fewer than three numbers (found by fuzzing), and this way the warning names the line.
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mtl_problem = std::cell::RefCell::new(None::<String>);
    let bytes = std::fs::read(path).map_err(|e| error(format!("cannot read the OBJ file: {e}")))?;
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut std::io::BufReader::new(&bytes[..]), &options, |mtl: &Path| {
            let full = dir.join(mtl);
            let text = std::fs::read_to_string(&full).map_err(|_| tobj::LoadError::OpenFileFailed)?;
            if let Some((line, what)) = check_mtl(&text) {
                *mtl_problem.borrow_mut() = Some(format!("{}:{line}: {what}", full.display()));
                return Err(tobj::LoadError::MaterialParseError);
            }
            tobj::load_mtl_buf(&mut std::io::BufReader::new(text.as_bytes()))
        })
    }));
    let (models, materials) = match loaded {
        Ok(r) => r.map_err(|e| error(format!("cannot load the OBJ file: {e}")))?,
        Err(_) => {
            return Err(error(
                "cannot load the OBJ file: it is malformed (the OBJ reader gave up)".into(),
            ))
        }
    };
    let materials = match (materials, mtl_problem.into_inner()) {
        (Err(_), Some(problem)) => {
            warnings.push(format!("{file}: the materials did not load ({problem}): using grey"));
            Ok(Vec::new())
        }
        (m, _) => m,
    };
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            warnings.push(format!("{file}: the materials (.mtl) did not load ({e}): using grey"));
            Vec::new()
        }
    };
    let mut out = Vec::new();
    // Models that share a material share its images.
    let mut images = ImageCache::new();
    for (i, model) in models.into_iter().enumerate() {
        let m = model.mesh;
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let triangles: Vec<[u32; 3]> = m.indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let normals = (!m.normals.is_empty() && m.normals.len() == m.positions.len())
            .then(|| m.normals.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect());
        let uvs = (!m.texcoords.is_empty() && m.texcoords.len() / 2 == positions.len())
            .then(|| m.texcoords.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect());
        let name = if model.name.is_empty() {
            format!("model{i}")
        } else {
            model.name
        };
        if triangles.is_empty() {
            warnings.push(format!("{file}: model {name:?} has no faces: skipped"));
            continue;
        }
        let (mesh, report) =
            Mesh::new(positions, triangles, normals, uvs).map_err(|e| error(format!("model {name:?}: {e}")))?;
        if report.skipped() > 0 {
            warnings.push(format!("{file}: model {name:?}: {report}"));
        }
        let mtl = m.material_id.and_then(|id| materials.get(id));
        let material = mtl.map(|mat| mtl_material(mat, &dir, &file, &mut images, warnings));
        let emission = mtl
            .and_then(|mat| mat.emissive)
            .map(Vec3::from_array)
            .filter(|e| e.is_finite() && e.max_element() > 0.0);
        out.push(ObjModel {
            name,
            mesh,
            material,
            emission,
        });
    }
    if out.is_empty() {
        return Err(error(
            "the OBJ file has no faces: expected at least one `f` line".into(),
        ));
    }
    Ok(out)
}

/// The first line of an MTL file whose colour statement (`Ka`, `Kd`, `Ks`, `Ke`, `Tf`) does
/// not have three numbers, with what is wrong.
fn check_mtl(text: &str) -> Option<(usize, String)> {
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        if matches!(key, "Ka" | "Kd" | "Ks" | "Ke" | "Tf") {
            let numbers = words.take(3).filter(|w| w.parse::<f32>().is_ok()).count();
            if numbers < 3 {
                return Some((i + 1, format!("`{key}` needs three numbers (r g b), found {numbers}")));
            }
        }
    }
    None
}

/// An MTL material as glint's: `illum` 3 and 5 (ray-traced reflection) a mirror tinted by
/// `Ks`; 4, 6, 7 or `d` < 1 (transparency) glass of index `Ni`; a non-black `Ks` a plastic
/// whose roughness follows the Phong exponent `Ns` (alpha = sqrt(2 / (Ns + 2)), the usual
/// Phong-to-microfacet match); otherwise Lambertian `Kd`, or the `map_Kd` image. What is not
/// mapped (bump and other maps) is a warning.
pub fn mtl_material(
    mat: &tobj::Material,
    dir: &Path,
    file: &str,
    images: &mut ImageCache,
    warnings: &mut Vec<String>,
) -> Material {
    let rgb = |c: Option<[f32; 3]>, d: f32| c.map_or(Vec3::splat(d), Vec3::from_array).clamp(Vec3::ZERO, Vec3::ONE);
    let kd = rgb(mat.diffuse, 0.8);
    let ks = rgb(mat.specular, 0.0);
    let albedo = match &mat.diffuse_texture {
        Some(t) => match images.texture(&dir.join(t.replace('\\', "/")), true, Default::default()) {
            Ok(image) => Texture::Image {
                image,
                factor: mat.diffuse.map_or(Vec3::ONE, Vec3::from_array),
                channel: None,
            },
            Err(e) => {
                warnings.push(format!("{file}: material {:?}: map_Kd: {e}; using Kd", mat.name));
                Texture::Constant(kd)
            }
        },
        None => Texture::Constant(kd),
    };
    for (what, present) in [
        ("map_Ks", mat.specular_texture.is_some()),
        ("map_bump / bump", mat.normal_texture.is_some()),
        ("map_d", mat.dissolve_texture.is_some()),
        ("map_Ns", mat.shininess_texture.is_some()),
    ] {
        if present {
            warnings.push(format!(
                "{file}: material {:?}: {what} is not supported: ignored",
                mat.name
            ));
        }
    }
    let ior = mat.optical_density.filter(|n| n.is_finite() && *n > 1.0).unwrap_or(1.5);
    let illum = mat.illumination_model.unwrap_or(2);
    let transparent = matches!(illum, 4 | 6 | 7) || mat.dissolve.is_some_and(|d| d < 1.0);
    if transparent {
        return Material::Glass { ior, tint: Vec3::ONE };
    }
    if matches!(illum, 3 | 5) && ks.max_element() > 0.0 {
        return Material::Mirror { tint: ks };
    }
    if ks.max_element() > 0.0 && illum >= 2 {
        let ns = mat.shininess.filter(|n| n.is_finite() && *n >= 0.0).unwrap_or(10.0);
        return Material::Plastic {
            diffuse: albedo,
            ior,
            roughness: (2.0 / (ns + 2.0)).sqrt().clamp(1e-3, 1.0),
        };
    }
    Material::Diffuse { albedo }
}
