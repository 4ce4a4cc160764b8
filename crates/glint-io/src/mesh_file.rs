//! Bare mesh files (.ply, .obj) as scenes, "as a viewer would show them": the mesh in
//! light grey, a camera framing its bounds from the +z side and a bit above, a gradient
//! sky, a directional key light from above the front and a little ambient light.

use crate::image_out::ToneMap;
use crate::scene::{SceneError, SceneFile, DEFAULT_FOV, DEFAULT_HEIGHT, DEFAULT_WIDTH};
use crate::{obj, ply};
use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::render::RenderSettings;
use glint_core::scene::Scene;
use glint_core::shape::Shape;
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use std::path::Path;
use std::sync::Arc;

const MESH_GREY: f32 = 0.75;

/// A bare PLY mesh as a viewer would show it.
pub fn load_ply(path: &Path) -> Result<SceneFile, SceneError> {
    let file = path.display().to_string();
    let data = ply::read_ply(path)?;
    let (mesh, report) = Mesh::new(data.positions, data.triangles, data.normals, data.uvs)
        .map_err(|e| SceneError::whole_file(&file, e.to_string()))?;
    let mut warnings = Vec::new();
    if report.skipped() > 0 {
        warnings.push(format!("{file}: {report}"));
    }
    let name = path
        .file_stem()
        .map_or("mesh".into(), |s| s.to_string_lossy().into_owned());
    let mesh = ViewerMesh {
        name,
        mesh,
        material: None,
        emission: None,
    };
    viewer_scene(&file, vec![mesh], warnings)
}

/// A bare OBJ file (with its .mtl materials and lamps) as a viewer would show it.
pub fn load_obj(path: &Path) -> Result<SceneFile, SceneError> {
    let file = path.display().to_string();
    let mut warnings = Vec::new();
    let models = obj::read_obj(path, &mut warnings)?;
    let meshes = models
        .into_iter()
        .map(|m| ViewerMesh {
            name: m.name,
            mesh: m.mesh,
            material: m.material,
            emission: m.emission,
        })
        .collect();
    viewer_scene(&file, meshes, warnings)
}

/// A scene of the given meshes (name, mesh, diffuse albedo or the default grey).
/// One mesh of a bare mesh file: its material (grey when `None`) and emitted radiance.
pub struct ViewerMesh {
    pub name: String,
    pub mesh: Mesh,
    pub material: Option<Material>,
    pub emission: Option<Vec3>,
}

pub fn viewer_scene(file: &str, meshes: Vec<ViewerMesh>, warnings: Vec<String>) -> Result<SceneFile, SceneError> {
    let error = |message: String| SceneError::whole_file(file, message);
    let mut scene = Scene::new();
    let grey = scene.add_material(
        "default",
        Material::Diffuse {
            albedo: Texture::Constant(Vec3::splat(MESH_GREY)),
        },
    );
    let mut bounds: Option<(Vec3, Vec3)> = None;
    let mut lamps = 0;
    for m in meshes {
        if let Some((lo, hi)) = m.mesh.bounds() {
            bounds = Some(bounds.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
        }
        let material = match m.material {
            Some(mat) => scene.add_material(format!("{} (mtl)", m.name), mat),
            None => grey,
        };
        let id = scene.add_object(m.name, Shape::Mesh(Arc::new(m.mesh)), material);
        if let Some(e) = m.emission {
            lamps += scene.add_emitter(id, e, false).is_some() as usize;
        }
    }
    let Some((lo, hi)) = bounds else {
        return Err(error("the mesh has no triangles that can be rendered".into()));
    };
    // A file with its own lamps (OBJ `Ke`) is lit by them, physically: no viewer lights.
    let mut render = RenderSettings::default();
    if lamps == 0 {
        add_viewer_lights(&mut scene);
    } else {
        render.integrator = glint_core::integrator::Integrator::Path;
        render.spp = 64;
    }
    let camera = frame(lo, hi, DEFAULT_FOV, DEFAULT_WIDTH, DEFAULT_HEIGHT)
        .ok_or_else(|| error("cannot frame the mesh: its bounds are not finite".into()))?;
    Ok(SceneFile {
        scene,
        camera,
        cameras: vec![crate::cameras::NamedCamera::new("default", camera)],
        render,
        tonemap: ToneMap::default(),
        exposure: 0.0,
        denoise: false,
        warnings,
        animation: None,
    })
}

/// The viewer's lighting: a gradient sky, a little ambient light and a directional key light
/// from above the front.
pub fn add_viewer_lights(scene: &mut Scene) {
    scene.sky = Sky::Gradient {
        horizon: Vec3::new(0.8, 0.85, 0.92),
        zenith: Vec3::new(0.35, 0.5, 0.8),
        ground: Vec3::splat(0.35),
    };
    scene.ambient = Vec3::splat(0.1);
    scene.add_light(
        "key",
        Light::Directional {
            direction: Vec3::new(-0.4, -1.0, -0.7).normalize(),
            irradiance: Vec3::splat(3.0),
        },
    );
}

/// A camera looking at the centre of the bounds from the +z side and a bit above, far
/// enough that the bounding sphere fits the field of view (the narrower of the vertical
/// and horizontal) with a margin.
pub fn frame(lo: Vec3, hi: Vec3, vfov: f32, width: u32, height: u32) -> Option<Camera> {
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let half_v = (vfov * 0.5).to_radians();
    let aspect = width as f32 / height as f32;
    let half_h = (half_v.tan() * aspect).atan();
    let half = half_v.min(half_h);
    let distance = radius / half.sin() * 1.1;
    let dir = Vec3::new(0.0, 0.35, 1.0).normalize();
    Camera::new(center + dir * distance, center, Vec3::Y, vfov, width, height).ok()
}
