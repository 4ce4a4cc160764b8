//! Scenes as Python data (`glint.load_dict`, `Scene.add`): the dictionary is the TOML
//! format's structure, so it goes through the TOML loader itself (as JSON from Python,
//! then TOML text). One format, one loader: the dictionary form can do exactly what a
//! file can. Errors name the key path (`shapes[0].radius`), not a line of the TOML text
//! made on the way.

use glint_core::scene::{ObjectId, Scene};
use glint_io::scene_file::{parse_scene, SceneError, SceneFile};

/// What errors call the dictionary in place of a file name.
pub const DICT: &str = "<dict>";

fn error(field: String, message: String) -> SceneError {
    SceneError {
        file: DICT.into(),
        line: 0,
        column: 0,
        field,
        message,
    }
}

/// JSON as TOML; `null` has no TOML form and is an error at its key path.
fn to_toml(v: serde_json::Value, path: &str) -> Result<toml::Value, SceneError> {
    use serde_json::Value as J;
    let at = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    Ok(match v {
        J::Null => return Err(error(path.into(), "None has no meaning here: leave the key out".into())),
        J::Bool(b) => toml::Value::Boolean(b),
        J::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        J::String(s) => toml::Value::String(s),
        J::Array(a) => toml::Value::Array(
            a.into_iter()
                .enumerate()
                .map(|(i, x)| to_toml(x, &format!("{path}[{i}]")))
                .collect::<Result<_, _>>()?,
        ),
        J::Object(m) => toml::Value::Table(
            m.into_iter()
                .map(|(k, x)| to_toml(x, &at(&k)).map(|t| (k, t)))
                .collect::<Result<_, _>>()?,
        ),
    })
}

/// Parses a scene given as JSON text in the TOML format's structure.
pub fn parse(json: &str) -> Result<SceneFile, SceneError> {
    parse_value(value_of(json)?)
}

/// Parses a part of a scene (materials, shapes, lights): the camera it needs to be a
/// scene file is made up, and not used.
pub fn parse_fragment(json: &str) -> Result<SceneFile, SceneError> {
    let mut value = value_of(json)?;
    with_camera(&mut value);
    parse_value(value)
}

fn with_camera(value: &mut serde_json::Value) {
    if let Some(m) = value.as_object_mut() {
        m.entry("camera")
            .or_insert_with(|| serde_json::json!({"eye": [0, 0, 1], "look_at": [0, 0, 0]}));
    }
}

/// A part of a scene, parsed, to be added to a scene with [`add`].
pub struct Fragment {
    file: SceneFile,
    sets_sky: bool,
    sets_ambient: bool,
    /// Materials the fragment's shapes name but do not define: the scene's own.
    borrowed: Vec<String>,
}

/// Parses a fragment whose shapes may also name materials of the scene (`existing`).
pub fn fragment(json: &str, existing: &[String]) -> Result<Fragment, SceneError> {
    let mut value = value_of(json)?;
    with_camera(&mut value);
    let borrowed = borrow_materials(&mut value, existing);
    let (sets_sky, sets_ambient) = (value.get("sky").is_some(), value.get("ambient").is_some());
    Ok(Fragment {
        file: parse_value(value)?,
        sets_sky,
        sets_ambient,
        borrowed,
    })
}

/// Defines a stand-in for each material the shapes name that only the scene has; returns
/// their names (the stand-ins are replaced by the scene's materials in [`add`]).
fn borrow_materials(value: &mut serde_json::Value, existing: &[String]) -> Vec<String> {
    let named: Vec<String> = value
        .get("shapes")
        .and_then(|s| s.as_array())
        .map(|shapes| {
            shapes
                .iter()
                .filter_map(|s| s.get("material")?.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let Some(root) = value.as_object_mut() else {
        return Vec::new();
    };
    let materials = root.entry("materials").or_insert_with(|| serde_json::json!({}));
    let Some(defined) = materials.as_object_mut() else {
        return Vec::new();
    };
    let mut borrowed = Vec::new();
    for name in named {
        if !defined.contains_key(&name) && existing.contains(&name) {
            defined.insert(name.clone(), serde_json::json!({"type": "diffuse"}));
            borrowed.push(name);
        }
    }
    borrowed
}

/// Adds a fragment to `scene`: its sky and ambient light if it sets them, then its
/// materials, objects and lights; returns the new objects' ids and the loader's warnings.
pub fn add(scene: &mut Scene, f: Fragment) -> (Vec<ObjectId>, Vec<String>) {
    if f.sets_sky {
        scene.sky = f.file.scene.sky.clone();
    }
    if f.sets_ambient {
        scene.ambient = f.file.scene.ambient;
    }
    (merge(scene, f.file.scene, &f.borrowed), f.file.warnings)
}

fn value_of(json: &str) -> Result<serde_json::Value, SceneError> {
    let value: serde_json::Value =
        serde_json::from_str(json).map_err(|e| error(String::new(), format!("not a scene dictionary: {e}")))?;
    if !value.is_object() {
        return Err(error(String::new(), "a scene must be a dict".into()));
    }
    Ok(value)
}

fn parse_value(value: serde_json::Value) -> Result<SceneFile, SceneError> {
    let text = toml::to_string(&to_toml(value, "")?).map_err(|e| error(String::new(), e.to_string()))?;
    parse_scene(&text, DICT).map_err(|e| SceneError {
        line: 0,
        column: 0,
        ..e
    })
}

/// Appends `other`'s materials, objects and lights to `scene` (ids renumbered); the
/// materials named in `borrowed` are the scene's own (already there). Returns the ids the
/// objects got.
fn merge(scene: &mut Scene, other: Scene, borrowed: &[String]) -> Vec<ObjectId> {
    let objects = scene.objects.len() as u32;
    let lights = scene.lights.len() as u32;
    let material_ids: Vec<u32> = other
        .materials
        .into_iter()
        .zip(other.material_names)
        .map(|(m, name)| match scene.material_id(&name) {
            Some(id) if borrowed.contains(&name) => id,
            _ => scene.add_material(name, m),
        })
        .collect();
    let mut ids = Vec::new();
    for o in other.objects {
        let id = scene.add_object(o.name, o.shape, material_ids[o.material as usize]);
        let added = &mut scene.objects[id as usize];
        added.light = o.light.map(|l| l + lights);
        added.two_sided = o.two_sided;
        ids.push(id);
    }
    for mut l in other.lights {
        l.object = l.object.map(|o| o + objects);
        scene.lights.push(l);
    }
    ids
}

/// One material, from its table as JSON text: errors name `materials.m.FIELD`.
pub fn material(json: &str) -> Result<glint_core::material::Material, SceneError> {
    let file = parse_fragment(&format!("{{\"materials\": {{\"m\": {json}}}}}"))?;
    let id = file.scene.material_id("m").unwrap_or(0) as usize;
    file.scene
        .materials
        .into_iter()
        .nth(id)
        .ok_or_else(|| error("materials.m".into(), "no material was made".into()))
}
