//! glint-py: the `glint._glint` Python extension module (PyO3 + numpy).
//!
//! A thin layer over `glint-core` and `glint-io`: scenes built in code or loaded from
//! glint TOML files, rendering into numpy arrays, and vectorised ray casts. The pure-Python
//! package `glint` (in `python/glint`) re-exports this module and adds the helpers that are
//! easier to write in Python (warnings, progress bars, rich display).
//!
//! Every long call (render, intersect, occluded) releases the GIL. The core scene is held
//! in an `Arc`: a query clones the `Arc` and runs without borrowing the Python object, so
//! other Python threads may query (or even change, copy-on-write) the same scene meanwhile.

// pyo3 0.22's #[pymethods]/#[pyfunction] expansion converts PyErr into itself.
#![allow(clippy::useless_conversion)]

mod convert;
mod denoise;
mod dict_scene;
mod gpu;
mod render;

use convert::{color, float_rows, index_rows, per_ray, ray_rows, vec3, PerRay, Rows};
use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::ray::Ray;
use glint_core::render::RenderSettings;
use glint_core::scene::{Accel, MaterialId, Scene};
use glint_core::shape::{Plane, Quad, Shape, Sphere};
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_io::image_out::{encode_srgb8, write_image, ToneMap};
use glint_io::render_settings::fingerprint;
use glint_io::scene_file::{DEFAULT_FOV, DEFAULT_HEIGHT, DEFAULT_WIDTH};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

pyo3::create_exception!(
    glint,
    SceneError,
    PyValueError,
    "A scene file could not be loaded. The message is `file:line:column: field: message`; \
     the attributes `file`, `line`, `column`, `field` and `message` hold the parts."
);

/// Rays per parallel task in `intersect` and `occluded`.
const RAY_CHUNK: usize = 1024;

// ---------------------------------------------------------------------------------------
// Materials

/// A material: create with `diffuse`, `mirror`, `glass` or `emissive`.
#[pyclass(module = "glint._glint", name = "Material", frozen)]
#[derive(Clone)]
struct PyMaterial {
    inner: Material,
}

/// A Vec3 as a Python tuple.
type Triple = (f32, f32, f32);

fn tuple3(v: Vec3) -> Triple {
    (v.x, v.y, v.z)
}

#[pymethods]
impl PyMaterial {
    /// "diffuse", "mirror", "glass" or "emissive".
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }

    fn __repr__(&self) -> String {
        match &self.inner {
            Material::Diffuse {
                albedo: Texture::Constant(c),
            } => format!("glint.diffuse({:?})", tuple3(*c)),
            Material::Diffuse { albedo } => format!("glint.diffuse({albedo:?})"),
            Material::Mirror { tint } => format!("glint.mirror({:?})", tuple3(*tint)),
            Material::Glass { ior, tint } => format!("glint.glass({ior}, {:?})", tuple3(*tint)),
            Material::Emissive { radiance } => format!("glint.emissive({:?})", tuple3(*radiance)),
            other => format!("<glint.Material {} {other:?}>", other.kind()),
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .downcast::<PyMaterial>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }
}

/// A Lambertian material with albedo `color` (an RGB triple or one grey value).
#[pyfunction]
#[pyo3(signature = (color = None))]
fn diffuse(color: Option<&Bound<'_, PyAny>>) -> PyResult<PyMaterial> {
    let c = match color {
        Some(c) => convert::color(c, "color")?,
        None => Vec3::splat(0.8),
    };
    Ok(PyMaterial {
        inner: Material::Diffuse {
            albedo: Texture::Constant(c),
        },
    })
}

/// A perfect mirror whose reflection is multiplied by `tint`.
#[pyfunction]
#[pyo3(signature = (tint = None))]
fn mirror(tint: Option<&Bound<'_, PyAny>>) -> PyResult<PyMaterial> {
    let tint = match tint {
        Some(t) => color(t, "tint")?,
        None => Vec3::ONE,
    };
    Ok(PyMaterial {
        inner: Material::Mirror { tint },
    })
}

/// Smooth glass with index of refraction `ior`; `tint` multiplies reflection and transmission.
#[pyfunction]
#[pyo3(signature = (ior = 1.5, tint = None))]
fn glass(ior: f32, tint: Option<&Bound<'_, PyAny>>) -> PyResult<PyMaterial> {
    if !(ior.is_finite() && ior > 0.0) {
        return Err(PyValueError::new_err(format!(
            "ior must be a positive number, got {ior}"
        )));
    }
    let tint = match tint {
        Some(t) => color(t, "tint")?,
        None => Vec3::ONE,
    };
    Ok(PyMaterial {
        inner: Material::Glass { ior, tint },
    })
}

/// Any material of the scene format, from its table as JSON text (`glint.material`).
#[pyfunction]
fn _material_json(py: Python<'_>, json: &str) -> PyResult<PyMaterial> {
    dict_scene::material(json)
        .map(|inner| PyMaterial { inner })
        .map_err(|e| scene_error(py, e))
}

/// An emitter of `radiance` (it does not reflect light).
#[pyfunction]
fn emissive(radiance: &Bound<'_, PyAny>) -> PyResult<PyMaterial> {
    Ok(PyMaterial {
        inner: Material::Emissive {
            radiance: color(radiance, "radiance")?,
        },
    })
}

// ---------------------------------------------------------------------------------------
// Hits

/// The result of `Scene.intersect`: one entry per ray, as numpy arrays.
/// Every field is a read-only attribute (`get_all`).
#[pyclass(module = "glint._glint", name = "Hits", frozen, get_all)]
struct Hits {
    t: Py<PyArray1<f32>>,
    prim_id: Py<PyArray1<i64>>,
    instance_id: Py<PyArray1<i64>>,
    point: Py<PyArray2<f32>>,
    normal: Py<PyArray2<f32>>,
    /// Unit shading normal (interpolated vertex normals on smooth meshes), NaN on a miss.
    shading_normal: Py<PyArray2<f32>>,
    /// (N, 2) surface coordinates: a mesh's texture uv where it has them, else the
    /// barycentrics, else the shape's own parameterisation; NaN on a miss.
    uv: Py<PyArray2<f32>>,
    /// (N,) barycentric coordinates of triangle hits: the hit is (1 - u - v) A + u B + v C
    /// for the triangle (A, B, C) of `prim_id`; on a quad the edge coordinates (the hit is
    /// corner + u U + v V); 0 on spheres and planes, NaN on a miss.
    u: Py<PyArray1<f32>>,
    v: Py<PyArray1<f32>>,
}

/// The columns of a [`Hits`] being filled: plain vectors, handed to numpy without a copy
/// once full. Rays write straight into them (no per-ray records collected first: at a
/// million rays those were another 72 MB of fresh pages for the kernel to zero per call).
struct HitColumns {
    t: Vec<f32>,
    prim: Vec<i64>,
    object: Vec<i64>,
    point: Vec<f32>,
    normal: Vec<f32>,
    shading_normal: Vec<f32>,
    uv: Vec<f32>,
    u: Vec<f32>,
    v: Vec<f32>,
}

/// Rays `[first, first + len)` of a [`HitColumns`]: the part one worker fills.
struct HitRows<'a> {
    t: &'a mut [f32],
    prim: &'a mut [i64],
    object: &'a mut [i64],
    point: &'a mut [f32],
    normal: &'a mut [f32],
    shading_normal: &'a mut [f32],
    uv: &'a mut [f32],
    u: &'a mut [f32],
    v: &'a mut [f32],
}

impl HitColumns {
    fn new(n: usize) -> HitColumns {
        HitColumns {
            t: vec![0.0; n],
            prim: vec![0; n],
            object: vec![0; n],
            point: vec![0.0; 3 * n],
            normal: vec![0.0; 3 * n],
            shading_normal: vec![0.0; 3 * n],
            uv: vec![0.0; 2 * n],
            u: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    /// The columns cut into runs of `rays` rays (the last may be shorter), in ray order.
    fn rows(&mut self, rays: usize) -> Vec<HitRows<'_>> {
        let mut out = Vec::new();
        let mut t = self.t.chunks_mut(rays);
        let mut prim = self.prim.chunks_mut(rays);
        let mut object = self.object.chunks_mut(rays);
        let mut point = self.point.chunks_mut(3 * rays);
        let mut normal = self.normal.chunks_mut(3 * rays);
        let mut shading_normal = self.shading_normal.chunks_mut(3 * rays);
        let mut uv = self.uv.chunks_mut(2 * rays);
        let mut u = self.u.chunks_mut(rays);
        let mut v = self.v.chunks_mut(rays);
        // Every column has the same number of runs: the same ray count, cut alike.
        while let (
            Some(t),
            Some(prim),
            Some(object),
            Some(point),
            Some(normal),
            Some(shading_normal),
            Some(uv),
            Some(u),
            Some(v),
        ) = (
            t.next(),
            prim.next(),
            object.next(),
            point.next(),
            normal.next(),
            shading_normal.next(),
            uv.next(),
            u.next(),
            v.next(),
        ) {
            out.push(HitRows {
                t,
                prim,
                object,
                point,
                normal,
                shading_normal,
                uv,
                u,
                v,
            });
        }
        out
    }

    fn into_hits(self, py: Python<'_>) -> PyResult<Hits> {
        let n = self.t.len();
        let col = |data: Vec<f32>, cols: usize| -> PyResult<Py<PyArray2<f32>>> {
            Ok(PyArray1::from_vec_bound(py, data).reshape([n, cols])?.unbind())
        };
        Ok(Hits {
            t: PyArray1::from_vec_bound(py, self.t).unbind(),
            prim_id: PyArray1::from_vec_bound(py, self.prim).unbind(),
            instance_id: PyArray1::from_vec_bound(py, self.object).unbind(),
            point: col(self.point, 3)?,
            normal: col(self.normal, 3)?,
            shading_normal: col(self.shading_normal, 3)?,
            uv: col(self.uv, 2)?,
            u: PyArray1::from_vec_bound(py, self.u).unbind(),
            v: PyArray1::from_vec_bound(py, self.v).unbind(),
        })
    }
}

impl HitRows<'_> {
    fn len(&self) -> usize {
        self.t.len()
    }

    fn set(&mut self, k: usize, r: &RayResult) {
        self.t[k] = r.t;
        self.prim[k] = r.prim;
        self.object[k] = r.object;
        self.point[3 * k..3 * k + 3].copy_from_slice(&r.point);
        self.normal[3 * k..3 * k + 3].copy_from_slice(&r.normal);
        self.shading_normal[3 * k..3 * k + 3].copy_from_slice(&r.shading_normal);
        self.uv[2 * k..2 * k + 2].copy_from_slice(&r.uv);
        self.u[k] = r.bary[0];
        self.v[k] = r.bary[1];
    }
}

#[pymethods]
impl Hits {
    /// Boolean mask: which rays hit something.
    #[getter]
    fn hit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let ids = self.instance_id.bind(py).readonly();
        let mask: Vec<bool> = ids
            .as_slice()
            .map(|s| s.iter().map(|&i| i >= 0).collect())
            .unwrap_or_default();
        PyArray1::from_vec_bound(py, mask)
    }

    fn __len__(&self, py: Python<'_>) -> usize {
        self.t.bind(py).len()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let ids = self.instance_id.bind(py).readonly();
        let hits = ids
            .as_slice()
            .map(|s| s.iter().filter(|&&i| i >= 0).count())
            .unwrap_or(0);
        format!("<glint.Hits: {} rays, {} hits>", self.t.bind(py).len(), hits)
    }
}

/// Origins, directions (both (N, 3), read in place) and t_max.
type RayArgs<'py> = (Rows<'py>, Rows<'py>, PerRay);

#[derive(Clone, Copy)]
struct RayResult {
    t: f32,
    prim: i64,
    object: i64,
    point: [f32; 3],
    normal: [f32; 3],
    shading_normal: [f32; 3],
    uv: [f32; 2],
    bary: [f32; 2],
}

impl RayResult {
    /// The hit's record, with the primitive's parameters as the scene's search found them
    /// (`Scene::intersect_params`: one search per ray, and they belong to `prim`).
    fn of(h: &glint_core::scene::Hit, bary: [f32; 2]) -> RayResult {
        let s = &h.surface;
        RayResult {
            t: s.t,
            prim: s.prim as i64,
            object: h.object as i64,
            point: s.point.to_array(),
            normal: s.normal.to_array(),
            shading_normal: s.shading_normal.to_array(),
            uv: s.uv.to_array(),
            bary,
        }
    }
}

const MISS: RayResult = RayResult {
    t: f32::INFINITY,
    prim: -1,
    object: -1,
    point: [f32::NAN; 3],
    normal: [f32::NAN; 3],
    shading_normal: [f32::NAN; 3],
    uv: [f32::NAN; 2],
    bary: [f32::NAN; 2],
};

// ---------------------------------------------------------------------------------------
// Scene

/// A scene: objects, materials, lights, sky and (optionally) a camera and render settings.
#[pyclass(module = "glint._glint", name = "Scene", subclass)]
struct PyScene {
    scene: Arc<Scene>,
    camera: Option<Camera>,
    settings: RenderSettings,
    tonemap: ToneMap,
    exposure: f32,
    /// The file's `[render] denoise` (what `glint.render(denoise=None)` does).
    denoise: bool,
    /// Whether `scene`'s BVH is up to date.
    accel_ready: bool,
    /// The file the scene was loaded from, while it is unchanged (checkpoints name it).
    file: Option<std::path::PathBuf>,
    /// The loaded file's cameras (`scene.cameras`, `scene.select_camera`); empty for a
    /// scene built in code.
    cameras: Vec<glint_io::cameras::NamedCamera>,
    /// Which of `cameras` the scene's camera is, so that a render at another time takes
    /// that camera at that time; None once `set_camera` gave one of its own.
    camera_pick: Option<usize>,
    /// What an animated file needs to be built at another time; None when still.
    animated: Option<Animated>,
}

/// A loaded animated file, kept to be evaluated at other times by glint-io's
/// `SceneFile::at_time`, the function `glint render --time` uses.
struct Animated {
    /// The file as loaded, but with an empty scene: `at_time` reads the file again and
    /// takes only the cameras from here, so the objects need not be held twice.
    file: glint_io::scene_file::SceneFile,
    /// Whether the scene was changed in code since: a file read again would lose that.
    edited: bool,
}

impl Animated {
    fn animation(&self) -> Option<&glint_io::scene::Animation> {
        self.file.animation.as_ref()
    }
}

/// Reads a `[f32; 3]`-ish Python value or None as an optional Vec3.
fn opt_vec3(v: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<Vec3>> {
    v.map(|v| vec3(v, name)).transpose()
}

fn positive(v: f32, name: &str) -> PyResult<f32> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must be a positive finite number, got {v}"
        )))
    }
}

/// A loader's error as a `glint.SceneError` with its parts as attributes.
fn scene_error(py: Python<'_>, e: glint_io::scene_file::SceneError) -> PyErr {
    let err = SceneError::new_err(e.to_string());
    let v = err.value_bound(py);
    let _ = v.setattr("file", e.file.clone());
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("column", e.column);
    let _ = v.setattr("field", e.field.clone());
    let _ = v.setattr("message", e.message.clone());
    err
}

/// A camera choice that names no camera of the file, as a `glint.SceneError`.
fn camera_error(py: Python<'_>, file: &str, message: String) -> PyErr {
    let text = if file.is_empty() {
        message.clone()
    } else {
        format!("{file}: {message}")
    };
    let err = SceneError::new_err(text);
    let v = err.value_bound(py);
    let _ = v.setattr("file", file);
    let _ = v.setattr("line", 0);
    let _ = v.setattr("column", 0);
    let _ = v.setattr("field", "camera");
    let _ = v.setattr("message", message);
    err
}

/// The arrays of a ray query as Python gives them: origins, directions and t_max.
type RayQuery<'a, 'py> = (
    &'a Bound<'py, PyAny>,
    &'a Bound<'py, PyAny>,
    Option<&'a Bound<'py, PyAny>>,
);

impl PyScene {
    /// `per_ray(scene, ray, t_max)` for each of the N rays of a query, in parallel chunks
    /// with the GIL released; `miss` fills the output first.
    fn cast<'py, T: Clone + Send>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        (origins, directions, t_max): RayQuery<'_, 'py>,
        miss: T,
        per_ray: impl Fn(&Scene, &Ray, f32) -> T + Sync,
    ) -> PyResult<Vec<T>> {
        let none = py.None().into_bound(py);
        let (o, d, t) = PyScene::rays(py, origins, directions, t_max.unwrap_or(&none))?;
        let scene = PyScene::shared(slf)?;
        let (os, ds) = (o.slice()?, d.slice()?);
        let tmax = &t;
        let n = os.len();
        Ok(py.allow_threads(|| {
            let mut out = vec![miss; n];
            out.par_chunks_mut(RAY_CHUNK).enumerate().for_each(|(c, chunk)| {
                for (k, r) in chunk.iter_mut().enumerate() {
                    let i = c * RAY_CHUNK + k;
                    *r = per_ray(&scene, &Ray::new(os.row(i), ds.row(i)), tmax.get(i));
                }
            });
            out
        }))
    }

    /// The loaded file's camera `which` (a name in `cameras`, else an index into it), as
    /// `glint render --camera` picks it; a `glint.SceneError` listing the cameras otherwise.
    /// Its index in `cameras`.
    fn file_camera(&self, py: Python<'_>, which: &Bound<'_, PyAny>) -> PyResult<usize> {
        let which = match which.extract::<String>() {
            Ok(s) => s,
            Err(_) => which.extract::<i64>()?.to_string(),
        };
        glint_io::cameras::pick(&self.cameras, &which).map_err(|e| {
            let file = self
                .file
                .as_ref()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            camera_error(py, &file, e)
        })
    }

    /// Takes a loaded scene's contents; returns its warnings.
    fn replace(&mut self, mut file: glint_io::scene_file::SceneFile) -> Vec<String> {
        // An animated file is kept whole: glint-io builds it again at other times, and at the
        // loaded time (a shutter opening then) it is its own scene. Meshes and images are
        // shared (Arc), so the copy is of the object and material lists only.
        let scene = if file.animation.is_some() {
            file.scene.clone()
        } else {
            std::mem::replace(&mut file.scene, Scene::new())
        };
        self.scene = Arc::new(scene);
        self.camera = Some(file.camera);
        // The loaded camera is the first of the file's (glint-io's SceneFile::cameras).
        self.camera_pick = (!file.cameras.is_empty()).then_some(0);
        self.cameras = file.cameras.clone();
        self.settings = file.render;
        self.tonemap = file.tonemap;
        self.exposure = file.exposure;
        self.denoise = file.denoise;
        self.accel_ready = false;
        self.file = None;
        let warnings = std::mem::take(&mut file.warnings);
        self.animated = file.animation.is_some().then_some(Animated { file, edited: false });
        warnings
    }

    fn scene_mut(&mut self) -> &mut Scene {
        self.accel_ready = false;
        self.file = None;
        if let Some(a) = &mut self.animated {
            a.edited = true;
        }
        Arc::make_mut(&mut self.scene)
    }

    /// The file's scene at `time` (None: the time it was evaluated at), moving over the
    /// shutter (`shutter`, else the file's) when there is one, its BVH built, for a render;
    /// None where the scene as it is now is that scene: a still scene (the same at every
    /// time), or the instant the file was evaluated at.
    fn scene_at(
        &self,
        py: Python<'_>,
        time: Option<f32>,
        shutter: Option<(f32, f32)>,
    ) -> PyResult<Option<glint_io::scene_file::SceneFile>> {
        let time = time
            .map(|t| glint_io::scene::check_time(t).map_err(|e| PyValueError::new_err(format!("time: {e}"))))
            .transpose()?;
        let shutter = shutter
            .map(|(o, c)| {
                glint_io::scene::check_shutter(o, c).map_err(|e| PyValueError::new_err(format!("shutter: {e}")))
            })
            .transpose()?;
        let Some(a) = &self.animated else { return Ok(None) };
        let loaded_at = a.animation().map_or(0.0, |anim| anim.time);
        let time = time.unwrap_or(loaded_at);
        let blur = shutter.or(a.animation().and_then(|anim| anim.shutter));
        let instant = blur.filter(|(o, c)| o == c).map_or(time, |(o, _)| time + o);
        if instant == loaded_at && !blur.is_some_and(|(o, c)| o < c) {
            return Ok(None);
        }
        if a.edited {
            return Err(PyValueError::new_err(
                "time: this animated scene was changed in code after it was loaded, and a render at another \
                 time builds the scene from its file again, without those changes: render the times you need \
                 before changing the scene, or make the changes in the file (or in the dict given to glint.load_dict)",
            ));
        }
        let file = &a.file;
        let mut sf = py
            .allow_threads(|| {
                let mut sf = file.for_render(time, shutter)?;
                sf.scene.build_accel(Accel::Bvh);
                Ok(sf)
            })
            .map_err(|e| scene_error(py, e))?;
        sf.warnings.clear();
        Ok(Some(sf))
    }

    /// The scene with an up-to-date BVH, shared: cheap to clone, used without the GIL and
    /// without borrowing the Python object (so other threads may use it meanwhile).
    fn shared(slf: &Bound<'_, Self>) -> PyResult<Arc<Scene>> {
        {
            let s = slf.try_borrow()?;
            if s.accel_ready {
                return Ok(s.scene.clone());
            }
        }
        Ok(slf.try_borrow_mut()?.ready())
    }

    fn ready(&mut self) -> Arc<Scene> {
        if !self.accel_ready {
            Arc::make_mut(&mut self.scene).build_accel(Accel::Bvh);
            self.accel_ready = true;
        }
        self.scene.clone()
    }

    /// A material argument: None (a default grey diffuse), a `Material`, or the name of a
    /// material already in the scene.
    fn material_arg(&mut self, m: Option<&Bound<'_, PyAny>>) -> PyResult<MaterialId> {
        let material = match m {
            None => Material::Diffuse {
                albedo: Texture::Constant(Vec3::splat(0.8)),
            },
            Some(m) => {
                if let Ok(pm) = m.downcast::<PyMaterial>() {
                    pm.get().inner.clone()
                } else if let Ok(name) = m.extract::<String>() {
                    return self.scene.material_id(&name).ok_or_else(|| {
                        PyValueError::new_err(format!(
                            "material: no material named '{name}' in the scene; it has: {}",
                            self.scene.material_names.join(", ")
                        ))
                    });
                } else {
                    return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                        "material must be a glint.Material (glint.diffuse(...), ...) or the name of \
                         a material in the scene, got {}",
                        m.get_type().name()?
                    )));
                }
            }
        };
        // Reuse an identical material added from Python before.
        let scene = self.scene_mut();
        if let Some(i) = scene
            .materials
            .iter()
            .zip(&scene.material_names)
            .position(|(x, n)| *x == material && n.starts_with("py:"))
        {
            return Ok(i as MaterialId);
        }
        let name = format!("py:{}", scene.materials.len());
        Ok(scene.add_material(name, material))
    }

    fn add_shape(
        &mut self,
        kind: &str,
        name: Option<String>,
        shape: Shape,
        material: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<i64> {
        let m = self.material_arg(material)?;
        let scene = self.scene_mut();
        let name = name.unwrap_or_else(|| format!("{kind}{}", scene.objects.len()));
        Ok(scene.add_object(name, shape, m) as i64)
    }

    fn add_light_named(&mut self, kind: &str, name: Option<String>, light: Light) -> i64 {
        let scene = self.scene_mut();
        let name = name.unwrap_or_else(|| format!("{kind}{}", scene.lights.len()));
        scene.add_light(name, light) as i64
    }

    fn rays<'py>(
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        t_max: &Bound<'py, PyAny>,
    ) -> PyResult<RayArgs<'py>> {
        let o = ray_rows(py, origins, "origins")?;
        let d = ray_rows(py, directions, "directions")?;
        let n = o.rows();
        if d.rows() != n {
            return Err(PyValueError::new_err(format!(
                "origins and directions must have the same number of rows, got {} and {}",
                n,
                d.rows()
            )));
        }
        let t = per_ray(py, t_max, "t_max", n)?;
        Ok((o, d, t))
    }
}

#[pymethods]
impl PyScene {
    #[new]
    fn new() -> PyScene {
        PyScene {
            scene: Arc::new(Scene::new()),
            camera: None,
            settings: RenderSettings::default(),
            tonemap: ToneMap::Clamp,
            exposure: 0.0,
            denoise: false,
            accel_ready: false,
            file: None,
            cameras: Vec::new(),
            camera_pick: None,
            animated: None,
        }
    }

    /// Replaces this scene with the scene file at `path` (any format glint reads); returns
    /// the loader's warnings (use `glint.load`, which turns them into Python warnings).
    /// `camera` (a name or an index) picks one of the file's cameras instead of the first.
    #[pyo3(signature = (path, camera = None))]
    fn _load(&mut self, py: Python<'_>, path: std::path::PathBuf, camera: Option<String>) -> PyResult<Vec<String>> {
        let file = py
            .allow_threads(|| glint_io::formats::load(&path))
            .map_err(|e| scene_error(py, e))?;
        let pick = camera
            .map(|which| glint_io::cameras::pick(&file.cameras, &which))
            .transpose()
            .map_err(|e| camera_error(py, &path.to_string_lossy(), e))?;
        let warnings = self.replace(file);
        self.file = Some(path);
        if let Some(i) = pick {
            self.camera = Some(self.cameras[i].camera);
            self.camera_pick = Some(i);
        }
        Ok(warnings)
    }

    /// The names of the loaded file's cameras, in the file's order (an index into this list
    /// also selects one); empty for a scene built in code.
    #[getter]
    fn cameras(&self) -> Vec<String> {
        self.cameras.iter().map(|c| c.name.clone()).collect()
    }

    /// Makes one of the loaded file's cameras (a name in `cameras`, else an index into it)
    /// the scene's camera; raises `glint.SceneError` listing the cameras otherwise.
    fn select_camera(&mut self, py: Python<'_>, which: &Bound<'_, PyAny>) -> PyResult<()> {
        let i = self.file_camera(py, which)?;
        self.camera = Some(self.cameras[i].camera);
        self.camera_pick = Some(i);
        Ok(())
    }

    /// Replaces this scene with one given as JSON text in the TOML format's structure
    /// (`glint.load_dict`). Errors name the key path (`shapes[0].radius`).
    fn _load_json(&mut self, py: Python<'_>, json: &str) -> PyResult<Vec<String>> {
        let file = dict_scene::parse(json).map_err(|e| scene_error(py, e))?;
        Ok(self.replace(file))
    }

    /// Adds the materials, meshes, shapes and lights of a scene fragment given as JSON in
    /// the TOML format's structure (`Scene.add`); its shapes may name the scene's own
    /// materials. Returns the new objects' ids and the loader's warnings.
    fn _add_json(&mut self, py: Python<'_>, json: &str) -> PyResult<(Vec<i64>, Vec<String>)> {
        let fragment = dict_scene::fragment(json, &self.scene.material_names).map_err(|e| scene_error(py, e))?;
        let (ids, warnings) = dict_scene::add(self.scene_mut(), fragment);
        Ok((ids.into_iter().map(|i| i as i64).collect(), warnings))
    }

    /// Adds a sphere; returns its object id.
    #[pyo3(signature = (center, radius, material = None, *, name = None))]
    fn add_sphere(
        &mut self,
        center: &Bound<'_, PyAny>,
        radius: f32,
        material: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let c = vec3(center, "center")?;
        let r = positive(radius, "radius")?;
        self.add_shape("sphere", name, Shape::Sphere(Sphere::new(c, r)), material)
    }

    /// Adds an infinite plane through `point` with normal `normal`; returns its object id.
    #[pyo3(signature = (point, normal, material = None, *, name = None))]
    fn add_plane(
        &mut self,
        point: &Bound<'_, PyAny>,
        normal: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let plane = Plane::new(vec3(point, "point")?, vec3(normal, "normal")?)
            .ok_or_else(|| PyValueError::new_err("normal must be a non-zero vector"))?;
        self.add_shape("plane", name, Shape::Plane(plane), material)
    }

    /// Adds the parallelogram corner + a*u + b*v (a, b in [0, 1]); returns its object id.
    #[pyo3(signature = (corner, u, v, material = None, *, name = None))]
    fn add_quad(
        &mut self,
        corner: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let quad = Quad::new(vec3(corner, "corner")?, vec3(u, "u")?, vec3(v, "v")?)
            .ok_or_else(|| PyValueError::new_err("u and v must be non-zero and not parallel"))?;
        self.add_shape("quad", name, Shape::Quad(quad), material)
    }

    /// Adds a triangle mesh from (N, 3) vertices and (M, 3) integer indices; returns its
    /// object id. Triangle `k` of `indices` is reported as prim_id `k` by `intersect`.
    #[pyo3(signature = (vertices, indices, material = None, normals = None, *, name = None))]
    fn add_mesh(
        &mut self,
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        indices: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        normals: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let v = float_rows(py, vertices, "vertices", 3)?;
        let v = v.readonly();
        let positions: Vec<Vec3> = v.as_slice()?.chunks_exact(3).map(Vec3::from_slice).collect();
        let triangles = index_rows(py, indices, "indices", positions.len())?;
        let normals = match normals {
            None => None,
            Some(n) => {
                let n = float_rows(py, n, "normals", 3)?;
                if n.shape()[0] != positions.len() {
                    return Err(PyValueError::new_err(format!(
                        "normals must have shape ({}, 3) like vertices, got ({}, 3)",
                        positions.len(),
                        n.shape()[0]
                    )));
                }
                let n = n.readonly();
                Some(n.as_slice()?.chunks_exact(3).map(Vec3::from_slice).collect())
            }
        };
        let (mesh, report) = py
            .allow_threads(|| Mesh::new(positions, triangles, normals, None))
            .map_err(|e| PyValueError::new_err(format!("add_mesh: {e:?}")))?;
        if report.skipped() > 0 {
            PyErr::warn_bound(
                py,
                &py.get_type_bound::<PyUserWarning>(),
                &format!(
                    "add_mesh: skipped {} of {} triangles that can never be hit ({} degenerate, {} with \
                     non-finite vertices)",
                    report.skipped(),
                    report.triangles_in,
                    report.degenerate,
                    report.non_finite
                ),
                1,
            )?;
        }
        self.add_shape("mesh", name, Shape::Mesh(Arc::new(mesh)), material)
    }

    /// Adds another copy of object `object_id`'s shape placed by `matrix` (a 4x4 or 3x4
    /// world-from-local transform, rows first): an instance, sharing a mesh's triangles and
    /// BVH. `material` defaults to the object's. Returns the new object's id.
    #[pyo3(signature = (object_id, matrix, material = None, *, name = None))]
    fn add_instance(
        &mut self,
        py: Python<'_>,
        object_id: usize,
        matrix: &Bound<'_, PyAny>,
        material: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let source = self
            .scene
            .objects
            .get(object_id)
            .ok_or_else(|| PyValueError::new_err(format!("no object with id {object_id}")))?;
        let (shape, own_material) = (source.shape.clone(), source.material);
        let affine = convert::affine(py, matrix, "matrix")?;
        let instance = glint_core::shape::Instance::new(shape, affine)
            .ok_or_else(|| PyValueError::new_err("matrix: the transform must be invertible"))?;
        let m = match material {
            Some(_) => self.material_arg(material)?,
            None => own_material,
        };
        let scene = self.scene_mut();
        let name = name.unwrap_or_else(|| format!("instance{}", scene.objects.len()));
        Ok(scene.add_object(name, Shape::Instance(Arc::new(instance)), m) as i64)
    }

    /// Adds a point light with radiant intensity `intensity` (W/sr); returns its light id.
    #[pyo3(signature = (position, intensity, *, name = None))]
    fn add_point_light(
        &mut self,
        position: &Bound<'_, PyAny>,
        intensity: &Bound<'_, PyAny>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let light = Light::Point {
            position: vec3(position, "position")?,
            intensity: color(intensity, "intensity")?,
        };
        Ok(self.add_light_named("point", name, light))
    }

    /// Adds a directional light travelling along `direction`; returns its light id.
    #[pyo3(signature = (direction, irradiance, *, name = None))]
    fn add_directional_light(
        &mut self,
        direction: &Bound<'_, PyAny>,
        irradiance: &Bound<'_, PyAny>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let direction = vec3(direction, "direction")?
            .try_normalize()
            .ok_or_else(|| PyValueError::new_err("direction must be a non-zero vector"))?;
        let light = Light::Directional {
            direction,
            irradiance: color(irradiance, "irradiance")?,
        };
        Ok(self.add_light_named("directional", name, light))
    }

    /// Adds a spherical area light (also a visible emissive object); returns its light id.
    #[pyo3(signature = (center, radius, radiance, *, name = None))]
    fn add_sphere_light(
        &mut self,
        center: &Bound<'_, PyAny>,
        radius: f32,
        radiance: &Bound<'_, PyAny>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let light = Light::Sphere {
            sphere: Sphere::new(vec3(center, "center")?, positive(radius, "radius")?),
            radiance: color(radiance, "radiance")?,
        };
        Ok(self.add_light_named("sphere_light", name, light))
    }

    /// Adds a parallelogram area light emitting from the side u x v points to; returns its
    /// light id.
    #[pyo3(signature = (corner, u, v, radiance, *, name = None))]
    fn add_quad_light(
        &mut self,
        corner: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        radiance: &Bound<'_, PyAny>,
        name: Option<String>,
    ) -> PyResult<i64> {
        let quad = Quad::new(vec3(corner, "corner")?, vec3(u, "u")?, vec3(v, "v")?)
            .ok_or_else(|| PyValueError::new_err("u and v must be non-zero and not parallel"))?;
        let light = Light::Quad {
            quad,
            radiance: color(radiance, "radiance")?,
        };
        Ok(self.add_light_named("quad_light", name, light))
    }

    /// The object id of area light `light_id`'s visible surface (None for point and
    /// directional lights).
    fn light_object(&self, light_id: usize) -> PyResult<Option<i64>> {
        self.scene
            .lights
            .get(light_id)
            .map(|l| l.object.map(|o| o as i64))
            .ok_or_else(|| PyValueError::new_err(format!("no light with id {light_id}")))
    }

    /// Sets the sky: a constant colour, or a gradient from `horizon` to `zenith` with
    /// `ground` below the horizon.
    #[pyo3(signature = (color = None, *, horizon = None, zenith = None, ground = None))]
    fn set_sky(
        &mut self,
        color: Option<&Bound<'_, PyAny>>,
        horizon: Option<&Bound<'_, PyAny>>,
        zenith: Option<&Bound<'_, PyAny>>,
        ground: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let sky = match (color, horizon, zenith, ground) {
            (Some(c), None, None, None) => Sky::Constant(convert::color(c, "color")?),
            (None, h, z, g) if h.is_some() || z.is_some() => Sky::Gradient {
                horizon: opt_color(h, "horizon")?.unwrap_or(Vec3::ONE),
                zenith: opt_color(z, "zenith")?.unwrap_or(Vec3::new(0.5, 0.7, 1.0)),
                ground: opt_color(g, "ground")?.unwrap_or(Vec3::splat(0.2)),
            },
            (None, None, None, None) => Sky::Constant(Vec3::ZERO),
            _ => {
                return Err(PyValueError::new_err(
                    "set_sky takes either one colour or horizon=/zenith=/ground= (a gradient)",
                ))
            }
        };
        self.scene_mut().sky = sky;
        Ok(())
    }

    /// The sky: `("constant", color)`, `("gradient", horizon, zenith, ground)` or
    /// `("envmap", mean radiance)` for an environment map from a scene file. Assign a
    /// colour, or a dict with keys horizon/zenith/ground, to change it.
    #[getter]
    fn get_sky(&self) -> (&'static str, Vec<(f32, f32, f32)>) {
        match self.scene.sky {
            Sky::Constant(c) => ("constant", vec![tuple3(c)]),
            Sky::Gradient {
                horizon,
                zenith,
                ground,
            } => ("gradient", vec![tuple3(horizon), tuple3(zenith), tuple3(ground)]),
            ref map @ Sky::Map(_) => ("envmap", vec![tuple3(map.mean_radiance())]),
            Sky::Sun {
                horizon,
                zenith,
                ground,
                sun,
            } => (
                "sun",
                vec![
                    tuple3(horizon),
                    tuple3(zenith),
                    tuple3(ground),
                    tuple3(sun.direction),
                    tuple3(sun.radiance),
                ],
            ),
        }
    }

    #[setter(sky)]
    fn assign_sky(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        if let Ok(d) = value.downcast::<PyDict>() {
            for k in d.keys() {
                let k: String = k.extract()?;
                if !["horizon", "zenith", "ground"].contains(&k.as_str()) {
                    return Err(PyValueError::new_err(format!(
                        "sky: unknown key '{k}'; expected horizon, zenith, ground"
                    )));
                }
            }
            let h = d.get_item("horizon")?;
            let z = d.get_item("zenith")?;
            let g = d.get_item("ground")?;
            return self.set_sky(None, h.as_ref(), z.as_ref(), g.as_ref());
        }
        self.set_sky(Some(value), None, None, None)
    }

    /// Constant ambient light added to diffuse surfaces (Whitted's ambient term).
    #[getter]
    fn get_ambient(&self) -> (f32, f32, f32) {
        tuple3(self.scene.ambient)
    }

    #[setter]
    fn set_ambient(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = color(value, "ambient")?;
        self.scene_mut().ambient = c;
        Ok(())
    }

    /// Sets the camera. `fov` is the vertical field of view in degrees; width and height
    /// default to the current camera's (640 x 360 for a new scene). `aperture` > 0 makes
    /// it a thin lens (the aperture's radius), sharp at `focus_distance` (default: the
    /// distance to `look_at`).
    #[pyo3(signature = (eye, look_at, up = None, fov = None, width = None, height = None,
                        aperture = 0.0, focus_distance = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_camera(
        &mut self,
        eye: &Bound<'_, PyAny>,
        look_at: &Bound<'_, PyAny>,
        up: Option<&Bound<'_, PyAny>>,
        fov: Option<f32>,
        width: Option<u32>,
        height: Option<u32>,
        aperture: f32,
        focus_distance: Option<f32>,
    ) -> PyResult<()> {
        let (w0, h0) = self
            .camera
            .map_or((DEFAULT_WIDTH, DEFAULT_HEIGHT), |c| (c.width, c.height));
        let cam = Camera::new(
            vec3(eye, "eye")?,
            vec3(look_at, "look_at")?,
            opt_vec3(up, "up")?.unwrap_or(Vec3::Y),
            fov.unwrap_or(DEFAULT_FOV),
            width.unwrap_or(w0),
            height.unwrap_or(h0),
        )
        .map_err(|e| PyValueError::new_err(format!("set_camera: {e}")))?;
        let focus = focus_distance.unwrap_or(cam.focus_distance);
        let cam = cam
            .with_lens(aperture, focus)
            .map_err(|e| PyValueError::new_err(format!("set_camera: {e}")))?;
        self.camera = Some(cam);
        // The user's camera, at every time.
        self.camera_pick = None;
        Ok(())
    }

    /// The camera as a dict (eye, look_at, up, fov, width, height), or None if not set.
    #[getter]
    fn camera<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(c) = self.camera else { return Ok(None) };
        let d = PyDict::new_bound(py);
        d.set_item("eye", tuple3(c.eye))?;
        d.set_item("look_at", tuple3(c.look_at))?;
        d.set_item("up", tuple3(c.up))?;
        d.set_item("fov", c.vfov_degrees)?;
        d.set_item("width", c.width)?;
        d.set_item("height", c.height)?;
        d.set_item("aperture", c.aperture_radius)?;
        d.set_item("focus_distance", c.focus_distance)?;
        Ok(Some(d))
    }

    /// Render defaults (from the scene file, else glint's): spp, seed, integrator,
    /// max_depth, light_samples, tonemap, exposure.
    #[getter]
    fn render_settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new_bound(py);
        d.set_item("spp", self.settings.spp)?;
        d.set_item("seed", self.settings.seed)?;
        d.set_item("integrator", self.settings.integrator.name())?;
        d.set_item("max_depth", self.settings.trace.max_depth)?;
        d.set_item("light_samples", self.settings.trace.light_samples)?;
        d.set_item("sampler", self.settings.sampler.name())?;
        d.set_item("filter", self.settings.filter.name())?;
        d.set_item("time_limit", self.settings.time_limit)?;
        d.set_item("noise_threshold", self.settings.noise_threshold)?;
        d.set_item("min_spp", self.settings.min_spp)?;
        d.set_item("clamp", self.settings.clamp)?;
        d.set_item("tonemap", self.tonemap.to_string())?;
        d.set_item("exposure", self.exposure)?;
        Ok(d)
    }

    /// What the loaded file's animation spans, as `glint info --json` gives it: a dict
    /// with start and end (seconds), fps (the file's, else 24), fps_from_file and animated
    /// (how many things move); None for a still scene.
    #[getter]
    fn animation<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(a) = self.animated.as_ref().and_then(Animated::animation) else {
            return Ok(None);
        };
        let d = PyDict::new_bound(py);
        d.set_item("start", a.start)?;
        d.set_item("end", a.end)?;
        d.set_item("fps", a.fps_or_default())?;
        d.set_item("fps_from_file", a.fps.is_some())?;
        d.set_item("shutter", a.shutter.map(|(o, c)| vec![o, c]))?;
        d.set_item("animated", a.animated)?;
        Ok(Some(d))
    }

    /// The frame rate of `glint.frames`: `fps`, else the file's, else 24, exactly as
    /// `glint render --frames --fps` picks it; and the time of each frame number, n / fps
    /// computed as the CLI does, so that Python's frame n is the CLI's.
    #[pyo3(signature = (numbers, fps = None))]
    fn _frame_times(&self, numbers: Vec<i64>, fps: Option<f32>) -> PyResult<Vec<f32>> {
        let animation = self.animated.as_ref().and_then(Animated::animation);
        let fps =
            glint_io::scene::frame_rate(fps, animation).map_err(|e| PyValueError::new_err(format!("fps: {e}")))?;
        numbers
            .into_iter()
            .map(|n| {
                let n = u32::try_from(n).map_err(|_| {
                    PyValueError::new_err(format!("frames: frame numbers run from 0 to {}, found {n}", u32::MAX))
                })?;
                Ok(glint_io::scene::frame_time(n, fps))
            })
            .collect()
    }

    /// Number of objects (ids run from 0 to object_count - 1).
    #[getter]
    fn object_count(&self) -> usize {
        self.scene.objects.len()
    }

    /// Number of lights.
    #[getter]
    fn light_count(&self) -> usize {
        self.scene.lights.len()
    }

    /// Object names, indexed by object id.
    #[getter]
    fn object_names(&self) -> Vec<String> {
        self.scene.objects.iter().map(|o| o.name.clone()).collect()
    }

    /// Material names, usable as the `material=` of add_*.
    #[getter]
    fn material_names(&self) -> Vec<String> {
        self.scene.material_names.clone()
    }

    /// The material called `name`.
    fn material(&self, name: String) -> PyResult<PyMaterial> {
        self.scene
            .material_id(&name)
            .map(|i| PyMaterial {
                inner: self.scene.materials[i as usize].clone(),
            })
            .ok_or_else(|| PyValueError::new_err(format!("no material named '{name}'")))
    }

    /// Axis-aligned bounds of the bounded objects: ((x0, y0, z0), (x1, y1, z1)), or None.
    fn bounds(&self) -> Option<(Triple, Triple)> {
        self.scene.bounds().map(|(lo, hi)| (tuple3(lo), tuple3(hi)))
    }

    /// Builds the BVH now (it is otherwise built before the first query or render).
    fn build_accel(&mut self) {
        self.ready();
    }

    /// Nearest hits of N rays: origins and directions are (N, 3) arrays; t_max a number or
    /// an (N,) array. Returns `Hits`.
    #[pyo3(signature = (origins, directions, t_max = None, t_min = 0.0))]
    fn intersect(
        slf: &Bound<'_, Self>,
        py: Python<'_>,
        origins: &Bound<'_, PyAny>,
        directions: &Bound<'_, PyAny>,
        t_max: Option<&Bound<'_, PyAny>>,
        t_min: f32,
    ) -> PyResult<Hits> {
        let none = py.None().into_bound(py);
        let (o, d, t) = PyScene::rays(py, origins, directions, t_max.unwrap_or(&none))?;
        let scene = PyScene::shared(slf)?;
        let (os, ds) = (o.slice()?, d.slice()?);
        let tmax = &t;
        let mut cols = HitColumns::new(os.len());
        py.allow_threads(|| {
            cols.rows(RAY_CHUNK)
                .into_par_iter()
                .enumerate()
                .for_each(|(c, mut rows)| {
                    for k in 0..rows.len() {
                        let i = c * RAY_CHUNK + k;
                        let ray = Ray::new(os.row(i), ds.row(i));
                        let r = scene
                            .intersect_params(&ray, t_min, tmax.get(i))
                            .map_or(MISS, |(h, bary)| RayResult::of(&h, bary));
                        rows.set(k, &r);
                    }
                });
        });
        cols.into_hits(py)
    }

    /// Whether each of N rays is blocked in [t_min, t_max]: an (N,) bool array.
    #[pyo3(signature = (origins, directions, t_max = None, t_min = 0.0))]
    fn occluded<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
        origins: &Bound<'py, PyAny>,
        directions: &Bound<'py, PyAny>,
        t_max: Option<&Bound<'py, PyAny>>,
        t_min: f32,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let blocked = PyScene::cast(slf, py, (origins, directions, t_max), false, |scene, ray, t_max| {
            scene.is_occluded(ray, t_min, t_max, None)
        })?;
        Ok(PyArray1::from_vec_bound(py, blocked))
    }

    /// Renders through the shared settings path of `glint render` (see `glint.render`):
    /// returns (a dict with the image, aux images and stats; checkpoint warnings; the
    /// exception a signal handler raised, which stopped the render, or None).
    /// `camera` renders one of the loaded file's cameras (as `select_camera` picks it)
    /// without changing the scene's.
    #[pyo3(signature = (settings, aux = false, checkpoint = None, checkpoint_interval = 60.0,
                        resume = None, progress = None, window = None, camera = None, denoise = None,
                        time = None, shutter = None, device = "cpu", gpu_kernel = None))]
    #[allow(clippy::too_many_arguments)]
    fn _render<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
        settings: &Bound<'_, PyDict>,
        aux: bool,
        checkpoint: Option<std::path::PathBuf>,
        checkpoint_interval: f32,
        resume: Option<std::path::PathBuf>,
        progress: Option<PyObject>,
        window: Option<(u32, u32, u32, u32)>,
        camera: Option<&Bound<'_, PyAny>>,
        denoise: Option<bool>,
        time: Option<f32>,
        shutter: Option<(f32, f32)>,
        device: &str,
        gpu_kernel: Option<&str>,
    ) -> PyResult<(Bound<'py, PyDict>, Vec<String>, Option<PyObject>)> {
        let device = gpu::Device::parse(device)?;
        let gpu_options = gpu::options(device, gpu_kernel)?;
        let (camera, base, file, at, loaded_animation, scene_denoise) = {
            let s = slf.try_borrow()?;
            let chosen = camera.map(|which| s.file_camera(py, which)).transpose()?;
            let at = s.scene_at(py, time, shutter)?;
            // At another time the file's cameras have moved: take the chosen one, else the
            // scene's own if it is one of the file's, from the file at that time.
            let (cameras, pick) = match &at {
                Some(sf) => (&sf.cameras, chosen.or(s.camera_pick)),
                None => (&s.cameras, chosen),
            };
            let camera = pick.and_then(|i| cameras.get(i)).map(|c| c.camera).or(s.camera);
            let loaded_animation = s.animated.as_ref().and_then(Animated::animation).cloned();
            (camera, s.settings, s.file.clone(), at, loaded_animation, s.denoise)
        };
        let denoise = denoise::choice(denoise, scene_denoise, window.is_some())?;
        if device == gpu::Device::Gpu {
            // By name, before anything else is looked for (the denoiser, an adapter).
            gpu::refuse_options(&[("window", window.is_some())])?;
        }
        if denoise {
            denoise::check_available()?;
        }
        let camera =
            camera.ok_or_else(|| PyValueError::new_err("the scene has no camera: call scene.set_camera(...) first"))?;
        let (camera, settings) = render::apply(&render::overrides(settings)?, camera, base)?;
        if !(checkpoint_interval.is_finite() && checkpoint_interval >= 0.0) {
            return Err(PyValueError::new_err(
                "checkpoint_interval must be a number of seconds >= 0",
            ));
        }
        let ckpt = glint_io::render_settings::Checkpoints {
            save: checkpoint,
            interval: Duration::from_secs_f32(checkpoint_interval),
            resume,
        };
        // The tile (x0, y0, x1, y1) only, each pixel as in the whole image (glint.farm).
        let window = window.map(|(x0, y0, x1, y1)| glint_core::render::Window { x0, y0, x1, y1 });
        if let Some(w) = window {
            w.check(camera.width, camera.height).map_err(PyValueError::new_err)?;
        }
        // The fingerprint of checkpoints, as the CLI's: the file (or the contents) and the
        // time an animated scene is at.
        let (scene, animation) = match at {
            Some(sf) => (Arc::new(sf.scene), sf.animation),
            None => (PyScene::shared(slf)?, loaded_animation),
        };
        let fp = glint_io::scene::time_fingerprint(
            fingerprint(render::source(&scene, file.as_ref()), &camera, &settings),
            animation.as_ref(),
            scene.motion.as_deref(),
        );
        if device == gpu::Device::Gpu {
            let fp = glint_gpu::checkpoint_fingerprint(fp);
            let (out, warnings, interrupt) = gpu::render(
                py,
                &scene,
                &camera,
                &settings,
                &gpu_options,
                progress,
                aux,
                denoise,
                fp,
                &ckpt,
            )?;
            return Ok((out, warnings, interrupt.map(|e| e.into_value(py).into_any())));
        }
        let (out, warnings, interrupt) = render::run(py, &scene, &camera, &settings, fp, &ckpt, progress, window)?;
        let denoised = if denoise {
            Some(denoise::render(py, &out.acc, settings.integrator)?)
        } else {
            None
        };
        let result = render::result(py, out, aux, settings.spp, denoised)?;
        Ok((result, warnings, interrupt.map(|e| e.into_value(py).into_any())))
    }

    fn __repr__(&self) -> String {
        format!(
            "<glint.Scene: {} objects, {} lights, {} materials{}>",
            self.scene.objects.len(),
            self.scene.lights.len(),
            self.scene.materials.len(),
            self.camera
                .map(|c| format!(", camera {}x{}", c.width, c.height))
                .unwrap_or_default()
        )
    }
}

fn opt_color(v: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<Vec3>> {
    v.map(|v| color(v, name)).transpose()
}

// ---------------------------------------------------------------------------------------
// Images

fn image_rows<'py>(py: Python<'py>, image: &Bound<'py, PyAny>) -> PyResult<(u32, u32, Vec<[f32; 3]>)> {
    let arr = convert::float_image(py, image, "image")?;
    let (h, w) = (arr.shape()[0], arr.shape()[1]);
    let ro = arr.readonly();
    let px = ro.as_slice()?.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Ok((w as u32, h as u32, px))
}

fn tone(name: &str) -> PyResult<ToneMap> {
    name.parse::<ToneMap>().map_err(PyValueError::new_err)
}

/// Writes an (H, W, 3) linear RGB image; the format follows the extension (.png, .exr,
/// .pfm). PNG is tone-mapped (`tonemap`: clamp, reinhard, aces) after scaling by
/// 2^exposure and sRGB-encoded.
#[pyfunction]
#[pyo3(signature = (path, image, tonemap = String::from("clamp"), exposure = 0.0))]
fn _write_image(
    py: Python<'_>,
    path: std::path::PathBuf,
    image: &Bound<'_, PyAny>,
    tonemap: String,
    exposure: f32,
) -> PyResult<()> {
    let (w, h, px) = image_rows(py, image)?;
    let tone = tone(&tonemap)?;
    py.allow_threads(|| write_image(Path::new(&path), w, h, &px, tone, exposure))
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))
}

/// Encodes an (H, W, 3) linear RGB image as PNG bytes (tone-mapped, sRGB).
#[pyfunction]
#[pyo3(signature = (image, tonemap = String::from("clamp"), exposure = 0.0))]
fn _encode_png<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    tonemap: String,
    exposure: f32,
) -> PyResult<Bound<'py, PyBytes>> {
    use image::ImageEncoder;
    let (w, h, px) = image_rows(py, image)?;
    let tone = tone(&tonemap)?;
    let bytes = encode_srgb8(w, h, &px, tone, exposure);
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&bytes, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| PyRuntimeError::new_err(format!("PNG encoding failed: {e}")))?;
    Ok(PyBytes::new_bound(py, &out))
}

/// Converts any scene glint reads to glint's TOML format (as `glint convert`); returns the
/// loader's warnings and the converter's notes.
#[pyfunction]
fn _convert(py: Python<'_>, src: std::path::PathBuf, dst: std::path::PathBuf) -> PyResult<(Vec<String>, Vec<String>)> {
    if dst.extension().and_then(|e| e.to_str()) != Some("toml") {
        return Err(PyValueError::new_err(format!(
            "{}: the output must be a .toml file",
            dst.display()
        )));
    }
    let sf = py
        .allow_threads(|| glint_io::formats::load(&src))
        .map_err(|e| scene_error(py, e))?;
    let notes = py
        .allow_threads(|| glint_io::convert::write_glint_scene(&sf, &dst))
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
    Ok((sf.warnings, notes))
}

/// Reads an image as an (H, W, 3) float32 array: EXR and PFM as stored, PNG decoded from
/// sRGB to linear.
#[pyfunction]
fn read_image(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Bound<'_, numpy::PyArray3<f32>>> {
    let (width, height, pixels) = py
        .allow_threads(|| glint_io::image_out::read_image(&path))
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
    render::image(py, glint_core::film::Film { width, height, pixels })
}

/// The native part of the `glint` package.
/// Frame `n`'s file from a `#` pattern (`frame_####.exr` -> `frame_0007.exr`), as
/// `glint render --frames -o` names it; None when the name has no `#` (use `glint.frames`).
#[pyfunction]
fn _frame_path(pattern: std::path::PathBuf, n: u32) -> Option<std::path::PathBuf> {
    glint_io::scene::frame_path(&pattern, n)
}

#[pymodule]
fn _glint(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SceneError", m.py().get_type_bound::<SceneError>())?;
    gpu::register(m)?;
    // The names `glint.render` passes on to the shared settings layer.
    m.add("_SETTINGS", glint_io::render_settings::Overrides::NAMES.to_vec())?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyMaterial>()?;
    m.add_class::<Hits>()?;
    m.add_function(wrap_pyfunction!(diffuse, m)?)?;
    m.add_function(wrap_pyfunction!(mirror, m)?)?;
    m.add_function(wrap_pyfunction!(glass, m)?)?;
    m.add_function(wrap_pyfunction!(emissive, m)?)?;
    m.add_function(wrap_pyfunction!(_material_json, m)?)?;
    m.add_function(wrap_pyfunction!(_convert, m)?)?;
    m.add_function(wrap_pyfunction!(read_image, m)?)?;
    m.add_function(wrap_pyfunction!(_frame_path, m)?)?;
    m.add_function(wrap_pyfunction!(_write_image, m)?)?;
    m.add_function(wrap_pyfunction!(_encode_png, m)?)?;
    m.add_function(wrap_pyfunction!(denoise::_denoise, m)?)?;
    Ok(())
}
