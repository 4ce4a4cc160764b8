//! Keyframe animation: tracks of (time, value) keys sampled at any time t, and the
//! translation / rotation / scale (TRS) of a transform evaluated from them.
//!
//! A [`Track`] holds strictly increasing key times and one value per key (and, for
//! [`Interpolation::CubicSpline`], an in- and an out-tangent per key, as glTF stores them).
//! Sampling clamps: before the first key a track holds the first value, after the last key
//! the last value. Rotations are quaternions, interpolated along the shorter arc (slerp for
//! linear keys, a normalised Hermite spline for the cubic modes, as glTF prescribes).
//!
//! Nothing here knows about scenes: loaders evaluate the tracks at the time being rendered
//! and build the scene of that instant. Motion blur will plug in at the same place: a
//! renderer with a shutter samples a time per camera ray in [open, close] and asks these
//! tracks for the transform at that time, instead of at one time per frame.

use glam::{Affine3A, Quat, Vec3};
use std::ops::{Add, Mul, Sub};

/// How a track goes from one key to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Holds each key's value until the next key.
    Step,
    /// Straight lines between keys (slerp for rotations).
    Linear,
    /// A C1 curve through the keys (Catmull-Rom: the tangent at a key is the slope between
    /// its neighbours; one-sided at the ends), for camera paths without corners.
    Smooth,
    /// glTF's CUBICSPLINE: a Hermite spline with an in- and an out-tangent stored per key.
    CubicSpline,
}

impl Interpolation {
    /// The names scene files use, in the order of the variants.
    pub const NAMES: [&'static str; 4] = ["step", "linear", "smooth", "cubic"];

    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Step => "step",
            Interpolation::Linear => "linear",
            Interpolation::Smooth => "smooth",
            Interpolation::CubicSpline => "cubic",
        }
    }

    pub fn from_name(name: &str) -> Option<Interpolation> {
        match name {
            "step" => Some(Interpolation::Step),
            "linear" => Some(Interpolation::Linear),
            "smooth" => Some(Interpolation::Smooth),
            "cubic" => Some(Interpolation::CubicSpline),
            _ => None,
        }
    }
}

/// A value a track can interpolate: numbers, vectors, colours and quaternions.
pub trait Keyable: Copy + PartialEq + Add<Output = Self> + Sub<Output = Self> + Mul<f32, Output = Self> {
    /// The value a fraction `s` of the way from `a` to `b`.
    fn interpolate(a: Self, b: Self, s: f32) -> Self {
        a + (b - a) * s
    }
    /// `next`, or its equivalent nearest `prev` (a quaternion and its negation are the
    /// same rotation: the cubic modes need neighbours on the same side).
    fn align(_prev: Self, next: Self) -> Self {
        next
    }
    /// What a spline's raw result becomes (quaternions are normalised).
    fn finish(self) -> Self {
        self
    }
}

impl Keyable for f32 {}
impl Keyable for Vec3 {}

impl Keyable for Quat {
    fn interpolate(a: Quat, b: Quat, s: f32) -> Quat {
        a.slerp(Self::align(a, b), s)
    }
    fn align(prev: Quat, next: Quat) -> Quat {
        if prev.dot(next) < 0.0 {
            -next
        } else {
            next
        }
    }
    fn finish(self) -> Quat {
        // A spline of unit quaternions leaves the unit sphere between keys; a zero result
        // (opposite tangents cancelling) falls back to no rotation rather than NaN.
        let len = self.length();
        if len > 1e-12 && len.is_finite() {
            self * (1.0 / len)
        } else {
            Quat::IDENTITY
        }
    }
}

/// Why a track could not be built. Indices are of keys.
#[derive(Clone, Debug, PartialEq)]
pub enum TrackError {
    /// No keys at all.
    Empty,
    /// A time is NaN or infinite.
    NotFinite { index: usize },
    /// Key `index` is not later than the key before it.
    NotIncreasing { index: usize, previous: f32, time: f32 },
    /// `values` keys given for `times` times (for cubic splines: value triplets).
    LengthMismatch { times: usize, values: usize },
}

impl std::fmt::Display for TrackError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrackError::Empty => write!(f, "an animation track needs at least one key"),
            TrackError::NotFinite { index } => write!(f, "key time {index} is not a finite number"),
            TrackError::NotIncreasing { index, previous, time } => write!(
                f,
                "key times must increase: key {index} is at time {time}, not after key {} at time {previous}",
                index - 1
            ),
            TrackError::LengthMismatch { times, values } => {
                write!(f, "{times} key times but {values} values: give one value per time")
            }
        }
    }
}

impl std::error::Error for TrackError {}

/// Keys of one animated value.
#[derive(Clone, Debug, PartialEq)]
pub struct Track<T> {
    times: Vec<f32>,
    values: Vec<T>,
    /// Per key (in-tangent, out-tangent), in value units per second; only for
    /// [`Interpolation::CubicSpline`].
    tangents: Vec<(T, T)>,
    interpolation: Interpolation,
}

impl<T: Keyable> Track<T> {
    /// A track of `Step`, `Linear` or `Smooth` keys. `CubicSpline` without tangents is
    /// read as tangents of zero.
    pub fn new(times: Vec<f32>, values: Vec<T>, interpolation: Interpolation) -> Result<Track<T>, TrackError> {
        check_times(&times, values.len())?;
        let tangents = match interpolation {
            Interpolation::CubicSpline => values.iter().map(|v| (*v * 0.0, *v * 0.0)).collect(),
            _ => Vec::new(),
        };
        Ok(Track {
            times,
            values,
            tangents,
            interpolation,
        })
    }

    /// A glTF CUBICSPLINE track: `triplets` holds (in-tangent, value, out-tangent) per key.
    pub fn cubic(times: Vec<f32>, triplets: Vec<(T, T, T)>) -> Result<Track<T>, TrackError> {
        check_times(&times, triplets.len())?;
        Ok(Track {
            times,
            values: triplets.iter().map(|k| k.1).collect(),
            tangents: triplets.iter().map(|k| (k.0, k.2)).collect(),
            interpolation: Interpolation::CubicSpline,
        })
    }

    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    pub fn times(&self) -> &[f32] {
        &self.times
    }

    /// The first and last key times.
    pub fn range(&self) -> (f32, f32) {
        // `new` and `cubic` refuse empty tracks.
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// The value at time `t`, clamped to the first and last keys.
    pub fn sample(&self, t: f32) -> T {
        let last = self.times.len() - 1;
        if t.is_nan() || t <= self.times[0] {
            return self.values[0];
        }
        if t >= self.times[last] {
            return self.values[last];
        }
        // The segment [times[i], times[i + 1]) holding t: 0 <= i < last here.
        let i = self.times.partition_point(|&k| k <= t) - 1;
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        let dt = t1 - t0;
        let s = (t - t0) / dt;
        let a = self.values[i];
        let b = T::align(a, self.values[i + 1]);
        // Where `b` had to be negated to stay near `a`, its tangent turns with it.
        let sign = if b == self.values[i + 1] { 1.0 } else { -1.0 };
        match self.interpolation {
            Interpolation::Step => a,
            Interpolation::Linear => T::interpolate(a, b, s),
            Interpolation::Smooth => hermite(a, self.slope(i), b, self.slope(i + 1) * sign, s, dt).finish(),
            Interpolation::CubicSpline => {
                let m0 = self.tangents[i].1;
                let m1 = self.tangents[i + 1].0 * sign;
                hermite(a, m0, b, m1, s, dt).finish()
            }
        }
    }

    /// The Catmull-Rom tangent at key `k` (value units per second, on the side of key k's
    /// own value), one-sided at the ends.
    fn slope(&self, k: usize) -> T {
        let last = self.times.len() - 1;
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(last));
        let at = self.values[k];
        let (a, b) = (T::align(at, self.values[lo]), T::align(at, self.values[hi]));
        (b - a) * (1.0 / (self.times[hi] - self.times[lo]))
    }
}

fn check_times(times: &[f32], values: usize) -> Result<(), TrackError> {
    if times.is_empty() {
        return Err(TrackError::Empty);
    }
    if values != times.len() {
        return Err(TrackError::LengthMismatch {
            times: times.len(),
            values,
        });
    }
    for (index, &time) in times.iter().enumerate() {
        if !time.is_finite() {
            return Err(TrackError::NotFinite { index });
        }
        if index > 0 && time <= times[index - 1] {
            return Err(TrackError::NotIncreasing {
                index,
                previous: times[index - 1],
                time,
            });
        }
    }
    Ok(())
}

/// The cubic Hermite curve from `p0` (tangent `m0`) to `p1` (tangent `m1`) at fraction `s`
/// of a segment `dt` long; tangents are per unit time, hence the factor `dt`.
fn hermite<T: Keyable>(p0: T, m0: T, p1: T, m1: T, s: f32, dt: f32) -> T {
    let (s2, s3) = (s * s, s * s * s);
    p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + m0 * ((s3 - 2.0 * s2 + s) * dt)
        + p1 * (-2.0 * s3 + 3.0 * s2)
        + m1 * ((s3 - s2) * dt)
}

/// A transform as translation, rotation and scale, each optionally animated; what is not
/// animated keeps its rest value.
#[derive(Clone, Debug, PartialEq)]
pub struct TrsAnimation {
    pub translation: Option<Track<Vec3>>,
    pub rotation: Option<Track<Quat>>,
    pub scale: Option<Track<Vec3>>,
}

/// The rest pose of a TRS transform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl Default for Trs {
    fn default() -> Trs {
        Trs {
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }
}

impl Trs {
    /// T * R * S: scale first, then rotation, then translation.
    pub fn matrix(&self) -> Affine3A {
        Affine3A::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

impl TrsAnimation {
    /// The pose at time `t`: each animated part sampled, the others from `rest`.
    pub fn at(&self, t: f32, rest: Trs) -> Trs {
        Trs {
            translation: self.translation.as_ref().map_or(rest.translation, |k| k.sample(t)),
            rotation: self.rotation.as_ref().map_or(rest.rotation, |k| k.sample(t)),
            scale: self.scale.as_ref().map_or(rest.scale, |k| k.sample(t)),
        }
    }

    /// The first and last key times over all parts, `None` when nothing is animated.
    pub fn range(&self) -> Option<(f32, f32)> {
        let parts = [
            self.translation.as_ref().map(Track::range),
            self.rotation.as_ref().map(Track::range),
            self.scale.as_ref().map(Track::range),
        ];
        parts.into_iter().flatten().reduce(union)
    }
}

/// The smallest range holding both.
pub fn union(a: (f32, f32), b: (f32, f32)) -> (f32, f32) {
    (a.0.min(b.0), a.1.max(b.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::FRAC_PI_2;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    fn track(interp: Interpolation) -> Track<f32> {
        Track::new(vec![1.0, 2.0, 4.0], vec![10.0, 20.0, 0.0], interp).unwrap()
    }

    #[test]
    fn linear_is_halfway_between_keys_halfway_in_time() {
        let k = track(Interpolation::Linear);
        assert_eq!(k.sample(1.5), 15.0);
        // Between 2 s (20) and 4 s (0): at 3 s, 10; at 3.5 s, 5.
        assert_eq!(k.sample(3.0), 10.0);
        assert_eq!(k.sample(3.5), 5.0);
        assert_eq!(k.sample(2.0), 20.0);
    }

    #[test]
    fn tracks_clamp_before_the_first_and_after_the_last_key() {
        for interp in [Interpolation::Step, Interpolation::Linear, Interpolation::Smooth] {
            let k = track(interp);
            assert_eq!(k.sample(-5.0), 10.0, "{interp:?}");
            assert_eq!(k.sample(1.0), 10.0, "{interp:?}");
            assert_eq!(k.sample(4.0), 0.0, "{interp:?}");
            assert_eq!(k.sample(100.0), 0.0, "{interp:?}");
            assert_eq!(k.sample(f32::NAN), 10.0, "{interp:?}");
        }
        let one = Track::new(vec![3.0], vec![Vec3::X], Interpolation::Linear).unwrap();
        assert_eq!(one.sample(0.0), Vec3::X);
        assert_eq!(one.sample(9.0), Vec3::X);
    }

    #[test]
    fn step_holds_the_previous_value() {
        let k = track(Interpolation::Step);
        assert_eq!(k.sample(1.999), 10.0);
        assert_eq!(k.sample(2.0), 20.0);
        assert_eq!(k.sample(3.99), 20.0);
    }

    #[test]
    fn smooth_passes_through_the_keys_with_catmull_rom_slopes() {
        let k = track(Interpolation::Smooth);
        assert!(close(k.sample(2.0), 20.0));
        // Keys (1, 10), (2, 20), (4, 0). Slopes: at 1 s one-sided (20 - 10) / 1 = 10; at 2 s
        // (0 - 10) / 3 = -10/3. Halfway (s = 0.5, dt = 1): h00 = h01 = 0.5, h10 = 0.125,
        // h11 = -0.125: 5 + 10 + 0.125 * 10 - 0.125 * (-10/3) = 16.6666...
        assert!(close(k.sample(1.5), 15.0 + 1.25 + 1.25 / 3.0), "{}", k.sample(1.5));
    }

    #[test]
    fn slerp_of_90_degrees_at_half_time_gives_45() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_z(FRAC_PI_2);
        let k = Track::new(vec![0.0, 1.0], vec![a, b], Interpolation::Linear).unwrap();
        let q = k.sample(0.5);
        let (axis, angle) = q.to_axis_angle();
        assert!(close(angle, FRAC_PI_2 / 2.0), "{angle}");
        assert!(axis.abs_diff_eq(Vec3::Z, 1e-5));
        // X turned by 45 degrees about Z.
        let x = q * Vec3::X;
        assert!(x.abs_diff_eq(Vec3::new(0.5f32.sqrt(), 0.5f32.sqrt(), 0.0), 1e-5));
    }

    #[test]
    fn rotations_take_the_shorter_arc() {
        // -b is b: the 90-degree turn stored with the opposite sign must still give 45
        // degrees halfway, not the 270-degree way round.
        let b = -Quat::from_rotation_y(FRAC_PI_2);
        for interp in [Interpolation::Linear, Interpolation::Smooth] {
            let k = Track::new(vec![0.0, 2.0], vec![Quat::IDENTITY, b], interp).unwrap();
            let q = k.sample(1.0);
            let v = q * Vec3::X;
            assert!(
                v.abs_diff_eq(Vec3::new(0.5f32.sqrt(), 0.0, -(0.5f32.sqrt())), 1e-5),
                "{interp:?}: {v}"
            );
        }
    }

    #[test]
    fn cubic_spline_reproduces_keys_and_tangents() {
        // Keys at 0 s (value 1, out-tangent 2) and 2 s (value 5, in-tangent -1).
        let k = Track::cubic(vec![0.0, 2.0], vec![(0.0, 1.0, 2.0), (-1.0, 5.0, 0.0)]).unwrap();
        assert!(close(k.sample(0.0), 1.0));
        assert!(close(k.sample(2.0), 5.0));
        // Halfway: 0.5 * 1 + 0.125 * 2 * 2 + 0.5 * 5 - 0.125 * 2 * (-1) = 3.75.
        assert!(close(k.sample(1.0), 3.75), "{}", k.sample(1.0));
        // The slopes at the ends are the tangents (finite differences).
        let h = 1e-3;
        assert!(((k.sample(h) - k.sample(0.0)) / h - 2.0).abs() < 1e-2);
        assert!(((k.sample(2.0) - k.sample(2.0 - h)) / h + 1.0).abs() < 1e-2);
    }

    #[test]
    fn bad_keys_are_refused() {
        let lin = Interpolation::Linear;
        assert_eq!(Track::<f32>::new(vec![], vec![], lin), Err(TrackError::Empty));
        assert_eq!(
            Track::new(vec![0.0, 1.0], vec![1.0], lin),
            Err(TrackError::LengthMismatch { times: 2, values: 1 })
        );
        let e = Track::new(vec![0.0, 1.0, 1.0], vec![1.0, 2.0, 3.0], lin).unwrap_err();
        assert_eq!(
            e,
            TrackError::NotIncreasing {
                index: 2,
                previous: 1.0,
                time: 1.0
            }
        );
        assert!(e.to_string().contains("key 2 is at time 1, not after key 1"));
        assert_eq!(
            Track::new(vec![0.0, f32::NAN], vec![1.0, 2.0], lin),
            Err(TrackError::NotFinite { index: 1 })
        );
    }

    #[test]
    fn trs_evaluates_animated_parts_over_the_rest_pose() {
        let anim = TrsAnimation {
            translation: Some(
                Track::new(
                    vec![0.0, 1.0],
                    vec![Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0)],
                    Interpolation::Linear,
                )
                .unwrap(),
            ),
            rotation: None,
            scale: Some(Track::new(vec![0.5, 3.0], vec![Vec3::ONE, Vec3::ONE], Interpolation::Step).unwrap()),
        };
        assert_eq!(anim.range(), Some((0.0, 3.0)));
        let rest = Trs {
            rotation: Quat::from_rotation_z(FRAC_PI_2),
            ..Trs::default()
        };
        let m = anim.at(0.5, rest).matrix();
        // X rotated to Y, then moved by (1, 0, 0).
        assert!(m.transform_point3(Vec3::X).abs_diff_eq(Vec3::new(1.0, 1.0, 0.0), 1e-5));
        assert_eq!(
            TrsAnimation {
                translation: None,
                rotation: None,
                scale: None
            }
            .range(),
            None
        );
    }

    #[test]
    fn names_round_trip() {
        for name in Interpolation::NAMES {
            assert_eq!(Interpolation::from_name(name).map(Interpolation::name), Some(name));
        }
        assert_eq!(Interpolation::from_name("cubicspline"), None);
    }
}
