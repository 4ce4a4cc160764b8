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

use convert::{color, float_rows, index_rows, per_ray, vec3, PerRay};
use glam::Vec3;
use glint_core::camera::Camera;
use glint_core::integrator::Integrator;
use glint_core::light::Light;
use glint_core::material::Material;
use glint_core::mesh::Mesh;
use glint_core::ray::Ray;
use glint_core::render::{render, RenderSettings};
use glint_core::scene::{Accel, MaterialId, Scene};
use glint_core::shape::{Plane, Quad, Shape, Sphere};
use glint_core::sky::Sky;
use glint_core::texture::Texture;
use glint_io::image_out::{encode_srgb8, write_image, ToneMap};
use glint_io::scene_file::{load_scene, DEFAULT_FOV, DEFAULT_HEIGHT, DEFAULT_WIDTH};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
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
#[pyclass(module = "glint._glint", name = "Hits", frozen)]
struct Hits {
    #[pyo3(get)]
    t: Py<PyArray1<f32>>,
    #[pyo3(get)]
    prim_id: Py<PyArray1<i64>>,
    #[pyo3(get)]
    instance_id: Py<PyArray1<i64>>,
    #[pyo3(get)]
    point: Py<PyArray2<f32>>,
    #[pyo3(get)]
    normal: Py<PyArray2<f32>>,
    len: usize,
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

    fn __len__(&self) -> usize {
        self.len
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let ids = self.instance_id.bind(py).readonly();
        let hits = ids
            .as_slice()
            .map(|s| s.iter().filter(|&&i| i >= 0).count())
            .unwrap_or(0);
        format!("<glint.Hits: {} rays, {} hits>", self.len, hits)
    }
}

/// Origins, directions (both (N, 3) float32) and t_max.
type RayArgs<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>, PerRay);

#[derive(Clone, Copy)]
struct RayResult {
    t: f32,
    prim: i64,
    object: i64,
    point: [f32; 3],
    normal: [f32; 3],
}

const MISS: RayResult = RayResult {
    t: f32::INFINITY,
    prim: -1,
    object: -1,
    point: [f32::NAN; 3],
    normal: [f32::NAN; 3],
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
    /// Whether `scene`'s BVH is up to date.
    accel_ready: bool,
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

impl PyScene {
    fn scene_mut(&mut self) -> &mut Scene {
        self.accel_ready = false;
        Arc::make_mut(&mut self.scene)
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
        let o = float_rows(py, origins, "origins", 3)?;
        let d = float_rows(py, directions, "directions", 3)?;
        let n = o.shape()[0];
        if d.shape()[0] != n {
            return Err(PyValueError::new_err(format!(
                "origins and directions must have the same number of rows, got {} and {}",
                n,
                d.shape()[0]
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
            accel_ready: false,
        }
    }

    /// Replaces this scene with the glint TOML scene file at `path`; returns the loader's
    /// warnings (use `glint.load`, which turns them into Python warnings).
    fn _load(&mut self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<Vec<String>> {
        let file = py.allow_threads(|| load_scene(&path)).map_err(|e| {
            let err = SceneError::new_err(e.to_string());
            let v = err.value_bound(py);
            let _ = v.setattr("file", e.file.clone());
            let _ = v.setattr("line", e.line);
            let _ = v.setattr("column", e.column);
            let _ = v.setattr("field", e.field.clone());
            let _ = v.setattr("message", e.message.clone());
            err
        })?;
        self.scene = Arc::new(file.scene);
        self.camera = Some(file.camera);
        self.settings = file.render;
        self.tonemap = file.tonemap;
        self.exposure = file.exposure;
        self.accel_ready = false;
        Ok(file.warnings)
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

    /// Sets the pinhole camera. `fov` is the vertical field of view in degrees; width and
    /// height default to the current camera's (640 x 360 for a new scene).
    #[pyo3(signature = (eye, look_at, up = None, fov = None, width = None, height = None))]
    fn set_camera(
        &mut self,
        eye: &Bound<'_, PyAny>,
        look_at: &Bound<'_, PyAny>,
        up: Option<&Bound<'_, PyAny>>,
        fov: Option<f32>,
        width: Option<u32>,
        height: Option<u32>,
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
        self.camera = Some(cam);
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
        d.set_item("tonemap", self.tonemap.to_string())?;
        d.set_item("exposure", self.exposure)?;
        Ok(d)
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
        let (o, d) = (o.readonly(), d.readonly());
        let (os, ds) = (o.as_slice()?, d.as_slice()?);
        let tmax = &t;
        let n = os.len() / 3;
        let results: Vec<RayResult> = py.allow_threads(|| {
            let mut out = vec![MISS; n];
            out.par_chunks_mut(RAY_CHUNK).enumerate().for_each(|(c, chunk)| {
                for (k, r) in chunk.iter_mut().enumerate() {
                    let i = c * RAY_CHUNK + k;
                    let ray = Ray::new(Vec3::from_slice(&os[3 * i..]), Vec3::from_slice(&ds[3 * i..]));
                    if let Some(h) = scene.intersect(&ray, t_min, tmax.get(i)) {
                        *r = RayResult {
                            t: h.surface.t,
                            prim: h.surface.prim as i64,
                            object: h.object as i64,
                            point: h.surface.point.to_array(),
                            normal: h.surface.normal.to_array(),
                        };
                    }
                }
            });
            out
        });
        let mut t = Vec::with_capacity(n);
        let mut prim = Vec::with_capacity(n);
        let mut obj = Vec::with_capacity(n);
        let mut point = Vec::with_capacity(3 * n);
        let mut normal = Vec::with_capacity(3 * n);
        for r in &results {
            t.push(r.t);
            prim.push(r.prim);
            obj.push(r.object);
            point.extend_from_slice(&r.point);
            normal.extend_from_slice(&r.normal);
        }
        Ok(Hits {
            t: PyArray1::from_vec_bound(py, t).unbind(),
            prim_id: PyArray1::from_vec_bound(py, prim).unbind(),
            instance_id: PyArray1::from_vec_bound(py, obj).unbind(),
            point: PyArray1::from_vec_bound(py, point).reshape([n, 3])?.unbind(),
            normal: PyArray1::from_vec_bound(py, normal).reshape([n, 3])?.unbind(),
            len: n,
        })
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
        let none = py.None().into_bound(py);
        let (o, d, t) = PyScene::rays(py, origins, directions, t_max.unwrap_or(&none))?;
        let scene = PyScene::shared(slf)?;
        let (o, d) = (o.readonly(), d.readonly());
        let (os, ds) = (o.as_slice()?, d.as_slice()?);
        let tmax = &t;
        let n = os.len() / 3;
        let blocked: Vec<bool> = py.allow_threads(|| {
            let mut out = vec![false; n];
            out.par_chunks_mut(RAY_CHUNK).enumerate().for_each(|(c, chunk)| {
                for (k, b) in chunk.iter_mut().enumerate() {
                    let i = c * RAY_CHUNK + k;
                    let ray = Ray::new(Vec3::from_slice(&os[3 * i..]), Vec3::from_slice(&ds[3 * i..]));
                    *b = scene.occluded(&ray, t_min, tmax.get(i), None).is_some();
                }
            });
            out
        });
        Ok(PyArray1::from_vec_bound(py, blocked))
    }

    /// Renders the scene into an (H, W, 3) float32 array of linear RGB (see `glint.render`).
    #[pyo3(signature = (spp = None, integrator = None, threads = 0, seed = None, width = None,
                        height = None, max_depth = None, progress = None))]
    #[allow(clippy::too_many_arguments)]
    fn _render<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
        spp: Option<u32>,
        integrator: Option<String>,
        threads: usize,
        seed: Option<u64>,
        width: Option<u32>,
        height: Option<u32>,
        max_depth: Option<u32>,
        progress: Option<PyObject>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let (camera, mut settings) = {
            let s = slf.try_borrow()?;
            (s.camera, s.settings)
        };
        let mut cam =
            camera.ok_or_else(|| PyValueError::new_err("the scene has no camera: call scene.set_camera(...) first"))?;
        if width.is_some() || height.is_some() {
            let (w, h) = match (width, height) {
                (Some(w), Some(h)) => (w, h),
                (Some(w), None) => (
                    w,
                    ((w as f64 * cam.height as f64 / cam.width as f64).round() as u32).max(1),
                ),
                (None, Some(h)) => (
                    ((h as f64 * cam.width as f64 / cam.height as f64).round() as u32).max(1),
                    h,
                ),
                (None, None) => unreachable!(),
            };
            cam = cam
                .with_size(w, h)
                .map_err(|e| PyValueError::new_err(format!("render: {e}")))?;
        }
        settings.threads = threads;
        if let Some(spp) = spp {
            if spp == 0 {
                return Err(PyValueError::new_err("spp must be at least 1"));
            }
            settings.spp = spp;
        }
        if let Some(seed) = seed {
            settings.seed = seed;
        }
        if let Some(name) = integrator {
            settings.integrator = Integrator::from_name(&name).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "unknown integrator '{name}'; expected one of: {}",
                    Integrator::NAMES.join(", ")
                ))
            })?;
        }
        if let Some(d) = max_depth {
            if d == 0 {
                return Err(PyValueError::new_err("max_depth must be at least 1"));
            }
            settings.trace.max_depth = d;
        }
        let scene = PyScene::shared(slf)?;
        let samples_done = AtomicU64::new(0);
        let total = settings.spp as u64 * cam.width as u64 * cam.height as u64;
        let run = || {
            render(&scene, &cam, &settings, &|p| {
                samples_done.fetch_max(p.samples_done, Ordering::Relaxed);
            })
        };
        let finished = AtomicBool::new(false);
        let result = match progress {
            None => py.allow_threads(run),
            Some(cb) => std::thread::scope(|s| -> PyResult<_> {
                let finished = &finished;
                let handle = s.spawn(|| {
                    let r = run();
                    finished.store(true, Ordering::Release);
                    r
                });
                let mut callback_error = None;
                loop {
                    py.allow_threads(|| {
                        for _ in 0..20 {
                            if finished.load(Ordering::Acquire) {
                                break;
                            }
                            std::thread::sleep(Duration::from_millis(5));
                        }
                    });
                    let done = finished.load(Ordering::Acquire);
                    if callback_error.is_none() {
                        if let Err(e) = cb.call1(py, (samples_done.load(Ordering::Relaxed), total)) {
                            callback_error = Some(e);
                        }
                    }
                    if done {
                        break;
                    }
                }
                let r = py
                    .allow_threads(|| handle.join())
                    .map_err(|_| PyRuntimeError::new_err("the render thread panicked"))?;
                match callback_error {
                    Some(e) => Err(e),
                    None => Ok(r),
                }
            })?,
        };
        let (film, _stats) = result.map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let (w, h) = (film.width as usize, film.height as usize);
        let flat: Vec<f32> = film.pixels.into_iter().flatten().collect();
        PyArray1::from_vec_bound(py, flat).reshape([h, w, 3])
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

/// The native part of the `glint` package.
#[pymodule]
fn _glint(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SceneError", m.py().get_type_bound::<SceneError>())?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyMaterial>()?;
    m.add_class::<Hits>()?;
    m.add_function(wrap_pyfunction!(diffuse, m)?)?;
    m.add_function(wrap_pyfunction!(mirror, m)?)?;
    m.add_function(wrap_pyfunction!(glass, m)?)?;
    m.add_function(wrap_pyfunction!(emissive, m)?)?;
    m.add_function(wrap_pyfunction!(_write_image, m)?)?;
    m.add_function(wrap_pyfunction!(_encode_png, m)?)?;
    Ok(())
}
