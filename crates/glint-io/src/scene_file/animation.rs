//! Keyframe animation in glint's TOML: the `animate` table of a shape, a light or the
//! camera, and the top-level `[animation]` table (the frame rate).
//!
//! The loader reads the scene of one instant: every `animate` table is parsed and checked
//! (times increasing, one value per time, a known interpolation), sampled at the time being
//! loaded, and the sampled values replace the table's rest values. What a loaded file needs
//! to be read again at another time is in [`crate::scene::Animation`].

use super::doc::{list, Ctx, Field, Obj};
use super::geometry;
use super::SceneError;
use crate::suggest::suggest;
use glam::{Affine3A, Quat, Vec3};
use glint_core::animation::{Interpolation, Keyable, Track, TrackError};

/// The interpolations a TOML file may name (glTF's cubic spline needs tangents, which
/// glint's format does not store).
const INTERPOLATIONS: [&str; 3] = ["step", "linear", "smooth"];

/// What the loader learns about the file's animation while it reads it.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AnimInfo {
    /// First and last key times over every track.
    pub range: Option<(f32, f32)>,
    /// How many shapes, lights and cameras are animated.
    pub count: usize,
}

/// An `animate` table, sampled at the loader's time: the values of its tracks, by field.
pub(super) struct Animate {
    vec3s: Vec<(&'static str, Vec3)>,
    numbers: Vec<(&'static str, f32)>,
    /// The shape's animated transform, for `translate`, `rotate`, `scale`.
    pub motion: Option<Affine3A>,
}

impl Animate {
    fn none() -> Animate {
        Animate {
            vec3s: Vec::new(),
            numbers: Vec::new(),
            motion: None,
        }
    }

    /// `rest`, or the value of the `key` track at the loader's time.
    pub fn vec3(&self, key: &str, rest: Vec3) -> Vec3 {
        self.vec3s.iter().find(|(k, _)| *k == key).map_or(rest, |(_, v)| *v)
    }

    /// Whether the table has a track for `key`.
    pub fn has(&self, key: &str) -> bool {
        self.vec3s.iter().any(|(k, _)| *k == key) || self.numbers.iter().any(|(k, _)| *k == key)
    }

    pub fn number(&self, key: &str, rest: f32) -> f32 {
        self.numbers.iter().find(|(k, _)| *k == key).map_or(rest, |(_, v)| *v)
    }

    /// The `animate` table of `t` (nothing when it has none), with tracks for the fields
    /// `vec3s` (positions, directions), `colors` and `numbers`; `transform` adds
    /// `translate`, `rotate` and `scale`.
    pub fn read(
        ctx: &Ctx,
        t: &Obj,
        fields: &[(&'static str, FieldKind)],
        transform: bool,
    ) -> Result<Animate, SceneError> {
        let Some(f) = t.get("animate") else {
            return Ok(Animate::none());
        };
        let a = f.table(ctx, format!("the animation ({})", f.path))?;
        let mut allowed = vec!["times", "interpolation"];
        allowed.extend(fields.iter().map(|(k, _)| *k));
        if transform {
            allowed.extend(["translate", "rotate", "scale"]);
        }
        a.check_fields(ctx, &allowed)?;
        let keys = Keys::read(ctx, &a)?;
        let mut out = Animate::none();
        let mut any = false;
        for (key, kind) in fields {
            let Some(vf) = a.get(key) else { continue };
            any = true;
            match kind {
                FieldKind::Vec3 => out.vec3s.push((key, keys.sample(ctx, &vf, |e| e.vec3(ctx))?)),
                FieldKind::Color => out.vec3s.push((key, keys.sample(ctx, &vf, |e| e.color(ctx))?)),
                FieldKind::Number(expect, ok) => out
                    .numbers
                    .push((key, keys.sample(ctx, &vf, |e| e.f32_where(ctx, expect, ok))?)),
            }
        }
        if transform {
            let (motion, moved) = keys.motion(ctx, &a)?;
            out.motion = motion;
            any |= moved;
        }
        if !any {
            return Err(ctx.error(
                a.pos,
                &a.path,
                format!(
                    "the animation animates nothing: give key values for one of {}",
                    list(&allowed[2..])
                ),
            ));
        }
        let mut info = ctx.anim.borrow_mut();
        info.count += 1;
        info.range = Some(match info.range {
            Some(r) => glint_core::animation::union(r, keys.range()),
            None => keys.range(),
        });
        Ok(out)
    }
}

/// What the values of an animated field are; `Number` says what is expected and checks it.
#[derive(Clone, Copy)]
pub(super) enum FieldKind {
    Vec3,
    Color,
    Number(&'static str, fn(f64) -> bool),
}

/// The `times` and `interpolation` of an `animate` table.
struct Keys {
    times: Vec<f32>,
    /// The path of `times`, for messages.
    times_path: String,
    interpolation: Interpolation,
}

impl Keys {
    fn read(ctx: &Ctx, a: &Obj) -> Result<Keys, SceneError> {
        let tf = a.require(ctx, "times", "the key times in seconds, increasing: [0, 1, 2.5]")?;
        let elems = tf.elements(ctx, "an array of key times in seconds, such as [0, 1, 2.5]")?;
        let mut times = Vec::with_capacity(elems.len());
        for e in &elems {
            times.push(e.field().f32_where(ctx, "a time in seconds", |_| true)?);
        }
        if let Err(e) = Track::new(times.clone(), times.clone(), Interpolation::Step) {
            let (pos, path) = match &e {
                TrackError::NotIncreasing { index, .. } | TrackError::NotFinite { index } => {
                    (elems[*index].pos, elems[*index].path.clone())
                }
                _ => (tf.pos, tf.path.clone()),
            };
            return Err(ctx.error(pos, &path, e.to_string()));
        }
        let interpolation = match a.get("interpolation") {
            None => Interpolation::Linear,
            Some(f) => {
                let name = f.string(ctx)?;
                if !INTERPOLATIONS.contains(&name) {
                    let hint =
                        suggest(name, &INTERPOLATIONS).map_or(String::new(), |s| format!("did you mean \"{s}\"? "));
                    return Err(ctx.error(
                        f.pos,
                        &f.path,
                        format!(
                            "unknown interpolation {name:?}: {hint}expected one of {}",
                            list(&INTERPOLATIONS)
                        ),
                    ));
                }
                // One of INTERPOLATIONS, all known to the core.
                Interpolation::from_name(name).unwrap_or(Interpolation::Linear)
            }
        };
        Ok(Keys {
            times,
            times_path: tf.path.clone(),
            interpolation,
        })
    }

    fn range(&self) -> (f32, f32) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// The track of field `vf` (one value per key time, each read by `value`) at the
    /// loader's time.
    fn sample<T: Keyable>(
        &self,
        ctx: &Ctx,
        vf: &Field,
        value: impl Fn(&Field) -> Result<T, SceneError>,
    ) -> Result<T, SceneError> {
        Ok(self.track(ctx, vf, value)?.sample(ctx.time))
    }

    fn track<T: Keyable>(
        &self,
        ctx: &Ctx,
        vf: &Field,
        value: impl Fn(&Field) -> Result<T, SceneError>,
    ) -> Result<Track<T>, SceneError> {
        let elems = vf.elements(ctx, "an array of key values, one per time in `times`")?;
        if elems.len() != self.times.len() {
            return Err(ctx.error(
                vf.pos,
                &vf.path,
                format!(
                    "{} key values for {} key times (`{}`): give one value per time",
                    elems.len(),
                    self.times.len(),
                    self.times_path
                ),
            ));
        }
        let values = elems.iter().map(|e| value(&e.field())).collect::<Result<Vec<_>, _>>()?;
        // The times were checked in `read` and the lengths just now.
        Track::new(self.times.clone(), values, self.interpolation)
            .map_err(|e| ctx.error(vf.pos, &vf.path, e.to_string()))
    }

    /// The animated transform T(t) * R(t) * S(t) of `translate`, `rotate` and `scale`
    /// (each optional), and whether any of them is there.
    fn motion(&self, ctx: &Ctx, a: &Obj) -> Result<(Option<Affine3A>, bool), SceneError> {
        let translate = match a.get("translate") {
            Some(f) => Some(self.sample(ctx, &f, |e| e.vec3(ctx))?),
            None => None,
        };
        let rotate = match a.get("rotate") {
            Some(f) => Some(self.sample(ctx, &f, |e| {
                let r = geometry::read_rotation(ctx, e.table(ctx, format!("the rotation ({})", e.path))?)?;
                Ok(Quat::from_mat3(&r.matrix3.as_mat3()))
            })?),
            None => None,
        };
        let scale = match a.get("scale") {
            Some(f) => Some(self.sample(ctx, &f, |e| {
                let m = geometry::read_scale(ctx, e)?.matrix3;
                Ok(Vec3::new(m.x_axis.x as f32, m.y_axis.y as f32, m.z_axis.z as f32))
            })?),
            None => None,
        };
        if translate.is_none() && rotate.is_none() && scale.is_none() {
            return Ok((None, false));
        }
        let m = Affine3A::from_scale_rotation_translation(
            scale.unwrap_or(Vec3::ONE),
            rotate.unwrap_or(Quat::IDENTITY),
            translate.unwrap_or(Vec3::ZERO),
        );
        Ok((Some(m), true))
    }
}

/// The top-level `[animation]` table: the frame rate frames are numbered by.
pub(super) fn read_fps(ctx: &Ctx, root: &Obj) -> Result<Option<f32>, SceneError> {
    let Some(f) = root.get("animation") else {
        return Ok(None);
    };
    let t = f.table(ctx, "the [animation] table".to_string())?;
    t.check_fields(ctx, &["fps"])?;
    match t.get("fps") {
        Some(f) => {
            Ok(Some(f.f32_where(ctx, "frames per second, greater than 0", |x| {
                x > 0.0 && x <= 1e6
            })?))
        }
        None => Ok(None),
    }
}
