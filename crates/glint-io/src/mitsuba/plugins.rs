//! The plugin types Mitsuba 3 itself knows. Mitsuba instantiates every object of a scene
//! file, referenced or not, so a `<bsdf>`, `<emitter>` or `<shape>` whose type names no
//! plugin stops its load ("Plugin ... not found"); glint does the same, before building
//! anything. A type Mitsuba knows but glint does not render is not an error: the builder
//! warns about it and says what glint does instead.

use super::xml::{Files, Node};
use crate::scene::SceneError;
use crate::suggest::suggest;

/// Mitsuba 3's BSDF plugins (`src/bsdfs/`).
pub(super) const BSDFS: [&str; 23] = [
    "blendbsdf",
    "bumpmap",
    "circular",
    "conductor",
    "dielectric",
    "diffuse",
    "hair",
    "mask",
    "measured",
    "measured_polarized",
    "normalmap",
    "null",
    "plastic",
    "polarizer",
    "pplastic",
    "principled",
    "principledthin",
    "retarder",
    "roughconductor",
    "roughdielectric",
    "roughplastic",
    "thindielectric",
    "twosided",
];

/// Mitsuba 3's emitter plugins (`src/emitters/`).
pub(super) const EMITTERS: [&str; 10] = [
    "area",
    "avg_sunsky",
    "constant",
    "directional",
    "directionalarea",
    "envmap",
    "point",
    "projector",
    "spot",
    "sunsky",
];

/// Mitsuba 3's shape plugins (`src/shapes/`).
pub(super) const SHAPES: [&str; 17] = [
    "blender",
    "bsplinecurve",
    "cube",
    "cylinder",
    "disk",
    "ellipsoids",
    "ellipsoidsmesh",
    "instance",
    "linearcurve",
    "merge",
    "obj",
    "ply",
    "rectangle",
    "sdfgrid",
    "serialized",
    "shapegroup",
    "sphere",
];

fn known(tag: &str) -> Option<&'static [&'static str]> {
    match tag {
        "bsdf" => Some(&BSDFS),
        "emitter" => Some(&EMITTERS),
        "shape" => Some(&SHAPES),
        _ => None,
    }
}

/// The first `<bsdf>`, `<emitter>` or `<shape>` anywhere under `node` (itself included, in
/// document order) whose type is no Mitsuba 3 plugin, as an error at its `type` attribute.
pub(super) fn check(files: &Files, node: &Node) -> Result<(), SceneError> {
    if let (Some(names), Some(ty)) = (known(&node.tag), node.get("type")) {
        if !names.contains(&ty) {
            let hint = suggest(ty, names).map_or(String::new(), |s| format!("; did you mean \"{s}\"?"));
            let message = format!(
                "unknown {} plugin {ty:?}: Mitsuba 3 has no such plugin (it knows {}){hint}",
                node.tag,
                names.join(", ")
            );
            return Err(files.error(node.at_attr("type"), &node.describe(), message));
        }
    }
    node.children.iter().try_for_each(|c| check(files, c))
}
