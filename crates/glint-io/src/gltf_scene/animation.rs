//! glTF 2.0 animations: the translation, rotation, scale and morph-target `weights`
//! channels of the nodes, with LINEAR, STEP and CUBICSPLINE samplers, turned into the
//! core's keyframe tracks (one scalar track per morph target). Every animation of the file
//! plays at once, from its own time 0. A channel glint cannot use gives one warning,
//! naming its JSON path; a `weights` output of the wrong length is an error.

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
    /// Per node, one track per morph target of its mesh.
    pub weights: HashMap<usize, Vec<Track<f32>>>,
    pub range: Option<(f32, f32)>,
}

impl NodeAnimations {
    /// How many nodes are animated (by TRS, weights or both).
    pub fn animated(&self) -> usize {
        let only_weights = self.weights.keys().filter(|n| !self.by_node.contains_key(n));
        self.by_node.len() + only_weights.count()
    }

    /// The node's morph weights at `t`, where a channel animates them.
    pub fn weights_at(&self, node: usize, t: f32) -> Option<Vec<f32>> {
        self.weights.get(&node).map(|w| w.iter().map(|k| k.sample(t)).collect())
    }

    /// Adds the channel `ch` (at JSON path `field`), whose sampler's keys are `keys`.
    fn add_channel(
        &mut self,
        keys: &Keys,
        ch: &json::animation::Channel,
        field: &str,
        warn: &mut dyn FnMut(String, String),
    ) -> Result<(), Fail> {
        let node = ch.target.node.value();
        let entry = self.by_node.entry(node).or_insert(TrsAnimation {
            translation: None,
            rotation: None,
            scale: None,
        });
        let range = match ch.target.path {
            Checked::Valid(Property::Translation) => keys.vec3().map(|k| set(&mut entry.translation, k)),
            Checked::Valid(Property::Scale) => keys.vec3().map(|k| set(&mut entry.scale, k)),
            Checked::Valid(Property::Rotation) => keys.quat().map(|k| set(&mut entry.rotation, k)),
            Checked::Valid(Property::MorphTargetWeights) => match keys.weights(node)? {
                Some(w) => w.map(|w| {
                    let range = w[0].range();
                    self.weights.insert(node, w);
                    range
                }),
                None => {
                    warn(
                        format!("{field}.target"),
                        format!("node {node} has no mesh with morph targets; glint skips the weights channel"),
                    );
                    return Ok(());
                }
            },
            Checked::Invalid => {
                warn(
                    format!("{field}.target.path"),
                    "an unknown animation path; glint skips the channel".into(),
                );
                return Ok(());
            }
        };
        match range {
            Ok(r) => self.range = Some(self.range.map_or(r, |o| glint_core::animation::union(o, r))),
            Err(message) => warn(field.to_string(), format!("{message}; glint skips the channel")),
        }
        Ok(())
    }
}

/// How many morph targets node `node`'s mesh has (0 without a mesh or targets).
pub(super) fn target_count(root: &json::Root, node: usize) -> usize {
    let mesh = root
        .nodes
        .get(node)
        .and_then(|n| n.mesh)
        .and_then(|m| root.meshes.get(m.value()));
    mesh.and_then(|m| {
        m.primitives
            .iter()
            .map(|p| p.targets.as_ref().map_or(0, Vec::len))
            .max()
    })
    .unwrap_or(0)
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
            let keys = Keys {
                root,
                buffers,
                input: sampler.input.value(),
                output: sampler.output.value(),
                field: &sfield,
                interp,
            };
            out.add_channel(&keys, ch, &field, warn)?;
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

    /// A `weights` output holds `n` values per key (three times that for CUBICSPLINE): any
    /// other length is an error (the file is broken, not merely beyond glint).
    fn check_weights_count(&self, n: usize) -> Result<(), Fail> {
        let count = |i: usize| self.root.accessors.get(i).map_or(0, |a| a.count.0 as usize);
        let per_key = if self.interp == Interpolation::CubicSpline {
            3 * n
        } else {
            n
        };
        let (keys, values) = (count(self.input), count(self.output));
        if keys.checked_mul(per_key) == Some(values) {
            return Ok(());
        }
        let spline = if per_key > n {
            " (in-tangent, value, out-tangent)"
        } else {
            ""
        };
        Err(Fail::at(
            format!("{}.output", self.field),
            format!(
                "a weights channel for {n} morph targets needs {per_key} values per key{spline}: accessor {} has {values} for {keys} keys",
                self.output
            ),
        ))
    }

    /// The weights channel of `node`: one scalar track per morph target of its mesh (`Err`
    /// for unusable keys, to warn about), `None` for a node without targets; an output of
    /// the wrong length is a [`Fail`].
    #[allow(clippy::type_complexity)]
    fn weights(&self, node: usize) -> Result<Option<Result<Vec<Track<f32>>, String>>, Fail> {
        let n = target_count(self.root, node);
        if n == 0 {
            return Ok(None);
        }
        self.check_weights_count(n)?;
        Ok(Some(self.target_tracks(n)))
    }

    /// One scalar track per morph target, from `n` weights per key (glTF interleaves the
    /// targets within a key, and a CUBICSPLINE key's in-tangents, values and out-tangents).
    fn target_tracks(&self, n: usize) -> Result<Vec<Track<f32>>, String> {
        let v = self.values(Type::Scalar)?;
        (0..n)
            .map(|i| {
                let per = match self.interp {
                    Interpolation::CubicSpline => v
                        .chunks_exact(3 * n)
                        .flat_map(|k| [k[i], k[n + i], k[2 * n + i]])
                        .collect(),
                    _ => v.chunks_exact(n).map(|k| k[i]).collect(),
                };
                self.track(per)
            })
            .collect()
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
