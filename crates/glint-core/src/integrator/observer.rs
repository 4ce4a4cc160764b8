//! The observer: what an integrator reports as it traces, segment by segment. Rendering uses
//! [`NoObserver`], whose empty methods compile away; `glint trace --pixel` uses
//! [`Recorder`] to explain a pixel bounce by bounce.

use crate::geometry::hit::Hit;
use crate::geometry::ray::Ray;
use crate::scene::{LightId, ObjectId};
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentKind {
    Primary,
    Reflection,
    Refraction,
}

impl SegmentKind {
    pub fn name(&self) -> &'static str {
        match self {
            SegmentKind::Primary => "primary",
            SegmentKind::Reflection => "reflection",
            SegmentKind::Refraction => "refraction",
        }
    }
}

/// One shadow ray towards a light, as the integrator saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowRay {
    pub light: LightId,
    pub ray: Ray,
    pub distance: f32,
    /// cos(theta) between the surface normal and the direction to the light.
    pub cos_theta: f32,
    pub blocked_by: Option<ObjectId>,
    /// Radiance this shadow ray adds to the surface's outgoing radiance (albedo / pi x
    /// incident x cos, divided by the number of samples), before the segment's weight.
    pub contribution: Vec3,
}

/// Receives what an integrator does. Segment ids are the order of `begin_segment` calls.
pub trait Observer {
    /// Whether this observer keeps what it is told (the path tracer then keeps the little
    /// extra bookkeeping that `end_segment` needs; rendering skips it).
    const RECORDS: bool = false;
    fn begin_segment(
        &mut self,
        _parent: Option<u32>,
        _kind: SegmentKind,
        _depth: u32,
        _ray: &Ray,
        _weight: Vec3,
    ) -> u32 {
        0
    }
    fn hit(&mut self, _segment: u32, _hit: &Hit) {}
    fn miss(&mut self, _segment: u32, _sky: Vec3) {}
    fn shadow(&mut self, _segment: u32, _shadow: &ShadowRay) {}
    fn emitted(&mut self, _segment: u32, _radiance: Vec3) {}
    fn fresnel(&mut self, _segment: u32, _reflectance: f32, _total_internal_reflection: bool) {}
    fn end_segment(&mut self, _segment: u32, _radiance: Vec3) {}
    /// Counts rays for statistics.
    fn count_rays(&mut self, _n: u64) {}
}

/// The observer for rendering: counts rays, records nothing.
#[derive(Default)]
pub struct NoObserver {
    pub rays: u64,
}

impl Observer for NoObserver {
    #[inline(always)]
    fn count_rays(&mut self, n: u64) {
        self.rays += n;
    }
}

/// A traced path segment, for explanation.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub parent: Option<u32>,
    pub kind: SegmentKind,
    pub depth: u32,
    pub ray: Ray,
    /// How much of this segment's radiance reaches the pixel (product of the tints and
    /// Fresnel factors on the way).
    pub weight: Vec3,
    pub hit: Option<Hit>,
    pub sky: Option<Vec3>,
    pub shadows: Vec<ShadowRay>,
    pub emitted: Vec3,
    pub fresnel: Option<(f32, bool)>,
    /// Radiance arriving along this segment (its own light plus everything after it).
    pub radiance: Vec3,
}

/// Records every segment and shadow ray (allocates; for `trace --pixel`, not for rendering).
#[derive(Default, Debug)]
pub struct Recorder {
    pub segments: Vec<Segment>,
    pub rays: u64,
}

impl Observer for Recorder {
    const RECORDS: bool = true;
    fn begin_segment(&mut self, parent: Option<u32>, kind: SegmentKind, depth: u32, ray: &Ray, weight: Vec3) -> u32 {
        self.segments.push(Segment {
            parent,
            kind,
            depth,
            ray: *ray,
            weight,
            hit: None,
            sky: None,
            shadows: Vec::new(),
            emitted: Vec3::ZERO,
            fresnel: None,
            radiance: Vec3::ZERO,
        });
        (self.segments.len() - 1) as u32
    }
    fn hit(&mut self, s: u32, hit: &Hit) {
        self.segments[s as usize].hit = Some(*hit);
    }
    fn miss(&mut self, s: u32, sky: Vec3) {
        self.segments[s as usize].sky = Some(sky);
    }
    fn shadow(&mut self, s: u32, shadow: &ShadowRay) {
        self.segments[s as usize].shadows.push(*shadow);
    }
    fn emitted(&mut self, s: u32, radiance: Vec3) {
        self.segments[s as usize].emitted = radiance;
    }
    fn fresnel(&mut self, s: u32, reflectance: f32, tir: bool) {
        self.segments[s as usize].fresnel = Some((reflectance, tir));
    }
    fn end_segment(&mut self, s: u32, radiance: Vec3) {
        self.segments[s as usize].radiance = radiance;
    }
    fn count_rays(&mut self, n: u64) {
        self.rays += n;
    }
}
