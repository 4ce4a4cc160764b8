//! glTF 2.0 animations: the translation, rotation and scale channels of the nodes, with
//! LINEAR, STEP and CUBICSPLINE samplers, turned into the core's keyframe tracks. Every
//! animation of the file plays at once, from its own time 0. What glint cannot animate
//! (morph target weights) gives one warning per channel, naming its JSON path.

use super::data::read_accessor;
use super::{Buffers, Fail};
use glam::{Quat, Vec3};
use glint_core::animation::{Interpolation, Keyable, Track, TrsAnimation};
use gltf::json;
use gltf::json::accessor::Type;
use gltf::json::animation::{Interpolation as GltfInterp, Property};
use gltf::json::validation::Checked;
use std::collections::HashMap;

/// The animated nodes, by node index, and the key times they span.
#[derive(Default)]
pub(super) struct NodeAnimations {
    pub by_node: HashMap<usize, TrsAnimation>,
    pub range: Option<(f32, f32)>,
}

/// Reads every channel of every animation; `warn(path, message)` for what is skipped.
pub(super) fn read(
    root: &json::Root,
    buffers: &Buffers,
    warn: &mut dyn FnMut(String, String),
) -> Result<NodeAnimations, Fail> {
    let mut out = NodeAnimations::default();
    for (ai, anim) in root.animations.iter().enumerate() {
        for (ci, ch) in anim.channels.iter().enumerate() {
            let field = format!("animations[{ai}].channels[{ci}]");
            let node = ch.target.node.value();
            let Some(sampler) = anim.samplers.get(ch.sampler.value()) else {
                warn(
                    field,
                    "the channel's sampler does not exist; glint skips the channel".into(),
                );
                continue;
            };
            let sfield = format!("animations[{ai}].samplers[{}]", ch.sampler.value());
            let interp = match sampler.interpolation {
                Checked::Valid(GltfInterp::Step) => Interpolation::Step,
                Checked::Valid(GltfInterp::CubicSpline) => Interpolation::CubicSpline,
                _ => Interpolation::Linear,
            };
            let entry = out.by_node.entry(node).or_insert(TrsAnimation {
                translation: None,
                rotation: None,
                scale: None,
            });
            let keys = Keys {
                root,
                buffers,
                input: sampler.input.value(),
                output: sampler.output.value(),
                field: &sfield,
                interp,
            };
            let range = match ch.target.path {
                Checked::Valid(Property::Translation) => keys.vec3().map(|k| set(&mut entry.translation, k)),
                Checked::Valid(Property::Scale) => keys.vec3().map(|k| set(&mut entry.scale, k)),
                Checked::Valid(Property::Rotation) => keys.quat().map(|k| set(&mut entry.rotation, k)),
                _ => {
                    warn(
                        format!("{field}.target.path"),
                        "morph target weight animation is not supported; glint renders the base mesh".into(),
                    );
                    continue;
                }
            };
            match range {
                Ok(r) => out.range = Some(out.range.map_or(r, |o| glint_core::animation::union(o, r))),
                Err(message) => warn(field, format!("{message}; glint skips the channel")),
            }
        }
    }
    // Nodes whose every channel was skipped are not animated.
    out.by_node
        .retain(|_, a| a.translation.is_some() || a.rotation.is_some() || a.scale.is_some());
    Ok(out)
}

/// Stores a track, returning its range.
fn set<T: Keyable>(slot: &mut Option<Track<T>>, track: Track<T>) -> (f32, f32) {
    let range = track.range();
    *slot = Some(track);
    range
}

/// The accessors of one sampler.
struct Keys<'a> {
    root: &'a json::Root,
    buffers: &'a Buffers<'a>,
    input: usize,
    output: usize,
    field: &'a str,
    interp: Interpolation,
}

impl Keys<'_> {
    fn times(&self) -> Result<Vec<f32>, String> {
        let f = format!("{}.input", self.field);
        read_accessor(self.root, self.buffers, self.input, &f, &[Type::Scalar], |x| x as f32)
            .map(|(v, _)| v)
            .map_err(|e| format!("{}: {}", e.field, e.message))
    }

    fn values(&self, ty: Type) -> Result<Vec<f32>, String> {
        let f = format!("{}.output", self.field);
        read_accessor(self.root, self.buffers, self.output, &f, &[ty], |x| x as f32)
            .map(|(v, _)| v)
            .map_err(|e| format!("{}: {}", e.field, e.message))
    }

    fn vec3(&self) -> Result<Track<Vec3>, String> {
        let v: Vec<Vec3> = self.values(Type::Vec3)?.chunks_exact(3).map(Vec3::from_slice).collect();
        self.track(v)
    }

    fn quat(&self) -> Result<Track<Quat>, String> {
        let v: Vec<Quat> = self.values(Type::Vec4)?.chunks_exact(4).map(Quat::from_slice).collect();
        // Linear and step keys are rotations (normalised); cubic-spline tangents are not.
        let v = match self.interp {
            Interpolation::CubicSpline => v,
            _ => v.into_iter().map(Keyable::finish).collect(),
        };
        self.track(v)
    }

    fn track<T: Keyable>(&self, values: Vec<T>) -> Result<Track<T>, String> {
        let times = self.times()?;
        let track = match self.interp {
            Interpolation::CubicSpline => {
                if values.len() != 3 * times.len() {
                    return Err(format!(
                        "{}.output: a CUBICSPLINE sampler needs 3 values per key (in-tangent, value, out-tangent): {} values for {} keys",
                        self.field,
                        values.len(),
                        times.len()
                    ));
                }
                let triplets = values.chunks_exact(3).map(|c| (c[0], c[1], c[2])).collect();
                Track::cubic(times, triplets)
            }
            interp => Track::new(times, values, interp),
        };
        track.map_err(|e| format!("{}: {e}", self.field))
    }
}
