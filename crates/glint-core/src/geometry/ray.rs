//! Rays: P(t) = O + tD. The direction need not be unit length; every intersection
//! routine in glint is written to be correct for any non-zero D.

use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    /// The instant the ray samples, in seconds: what moving objects and lights are
    /// evaluated at under motion blur (see [`crate::motion`]). Rays of a still scene carry
    /// 0 and nothing reads it.
    pub time: f32,
}

impl Ray {
    /// A ray at time 0.
    #[inline]
    pub fn new(origin: Vec3, dir: Vec3) -> Ray {
        Ray { origin, dir, time: 0.0 }
    }

    /// A ray at `time`.
    #[inline]
    pub fn at_time(origin: Vec3, dir: Vec3, time: f32) -> Ray {
        Ray { origin, dir, time }
    }

    /// A new ray of the same path: same instant, new origin and direction. Every secondary
    /// ray (bounce, shadow) is spawned this way, so that a path sees one scene.
    #[inline]
    pub fn spawn(&self, origin: Vec3, dir: Vec3) -> Ray {
        Ray {
            origin,
            dir,
            time: self.time,
        }
    }

    /// The point at parameter t.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// 1/D per component, for the slab tests of the BVHs, in one SIMD division (the same
/// correctly rounded quotients as three scalar ones, at a third of the cost: a ray crosses
/// two trees, the scene's and a mesh's, and each needs them).
#[inline(always)]
pub fn inverse_dir(d: Vec3) -> [f32; 3] {
    let q = glam::Vec4::ONE / glam::Vec4::new(d.x, d.y, d.z, 1.0);
    [q.x, q.y, q.z]
}

/// Where a secondary ray may start so that it cannot re-hit the surface it leaves
/// ("shadow acne"). The offset is along the geometric normal `n` (pointing to the side the
/// ray leaves towards) and scales with the magnitude of the point's coordinates and the size
/// of the surface, because f32 rounding error grows with both; so it holds at any scene scale.
/// `epsilon = 0` turns the cure off.
#[inline]
pub fn offset_origin(p: Vec3, n: Vec3, epsilon: f32, extent: f32) -> Vec3 {
    let scale = p.abs().max_element() + extent;
    p + n * (epsilon * scale)
}

/// Where a secondary ray starts. With the cure (`epsilon > 0`) that is the re-projected
/// surface point `surface` pushed off along `n`; without it (`epsilon = 0`) it is the naive
/// choice, the computed hit point O + tD (`raw`), which lies on either side of the surface
/// by rounding: that is what makes shadow acne.
#[inline]
pub fn spawn_origin(raw: Vec3, surface: Vec3, n: Vec3, epsilon: f32, extent: f32) -> Vec3 {
    if epsilon == 0.0 {
        raw
    } else {
        offset_origin(surface, n, epsilon, extent)
    }
}

/// The t_min of secondary rays. With the cure, zero is excluded: t = 0 exactly happens for
/// surface points that are exactly representable (a floor through the origin), and the
/// offset handles every t > 0 that rounding produces. Without it (`epsilon = 0`), the naive
/// t >= 0.
#[inline]
pub fn secondary_t_min(epsilon: f32) -> f32 {
    if epsilon == 0.0 {
        0.0
    } else {
        f32::MIN_POSITIVE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_dir_is_the_scalar_reciprocal_bit_for_bit() {
        let values = [1.0f32, -3.0, 0.0, -0.0, 1e-30, -7e-39, 3.4e38, 0.1, f32::MIN_POSITIVE];
        for &x in &values {
            for &y in &values {
                let d = Vec3::new(x, y, 0.37);
                let inv = inverse_dir(d);
                for a in 0..3 {
                    assert_eq!(inv[a].to_bits(), (1.0 / d[a]).to_bits(), "{d:?} axis {a}");
                }
            }
        }
    }

    #[test]
    fn point_at_t() {
        let r = Ray::new(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.0, 2.0));
        assert_eq!(r.at(0.0), Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(r.at(1.5), Vec3::new(1.0, 2.0, 6.0));
    }

    #[test]
    fn offset_scales_with_coordinates() {
        let small = offset_origin(Vec3::splat(1.0), Vec3::Y, 1e-4, 0.0) - Vec3::splat(1.0);
        let big = offset_origin(Vec3::splat(1e4), Vec3::Y, 1e-4, 0.0) - Vec3::splat(1e4);
        assert!((small.y - 1e-4).abs() < 1e-6);
        assert!(
            big.y > 0.5 && big.y < 1.5,
            "offset at 1e4 should be about 1, got {}",
            big.y
        );
        assert_eq!(offset_origin(Vec3::ONE, Vec3::Y, 0.0, 1.0), Vec3::ONE);
    }
}
