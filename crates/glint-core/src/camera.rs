//! A camera: eye, look-at point, up vector and vertical field of view; a pinhole by default,
//! a thin lens (depth of field) with an aperture radius and a focus distance.

use crate::geometry::ray::Ray;
use glam::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub vfov_degrees: f32,
    pub width: u32,
    pub height: u32,
    /// Radius of the thin lens, in scene units; 0 is a pinhole (everything sharp).
    pub aperture_radius: f32,
    /// Distance from the eye to the plane in focus, along the view direction.
    pub focus_distance: f32,
    // Derived: the image plane at distance 1 in front of the eye.
    forward: Vec3,
    right: Vec3,
    true_up: Vec3,
    half_height: f32,
    half_width: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub enum CameraError {
    EyeAtLookAt,
    UpParallelToView,
    BadFov(f32),
    BadSize(u32, u32),
    NotFinite,
    BadLens(f32, f32),
}

impl std::fmt::Display for CameraError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CameraError::EyeAtLookAt => write!(f, "the eye and the look-at point are the same point"),
            CameraError::UpParallelToView => write!(f, "the up vector is parallel to the viewing direction"),
            CameraError::BadFov(v) => write!(f, "vertical field of view {v} is not in (0, 180) degrees"),
            CameraError::BadSize(w, h) => write!(f, "image size {w}x{h}: both must be at least 1"),
            CameraError::NotFinite => write!(f, "camera vectors must be finite numbers"),
            CameraError::BadLens(a, d) => write!(
                f,
                "thin lens with aperture radius {a} and focus distance {d}: the radius must be at least 0 \
                 and the focus distance greater than 0, both finite"
            ),
        }
    }
}

impl std::error::Error for CameraError {}

impl Camera {
    pub fn new(
        eye: Vec3,
        look_at: Vec3,
        up: Vec3,
        vfov_degrees: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, CameraError> {
        if !(eye.is_finite() && look_at.is_finite() && up.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        if !(vfov_degrees > 0.0 && vfov_degrees < 180.0) {
            return Err(CameraError::BadFov(vfov_degrees));
        }
        if width == 0 || height == 0 {
            return Err(CameraError::BadSize(width, height));
        }
        let forward = (look_at - eye).try_normalize().ok_or(CameraError::EyeAtLookAt)?;
        let right = forward.cross(up).try_normalize().ok_or(CameraError::UpParallelToView)?;
        let true_up = right.cross(forward);
        let half_height = (vfov_degrees.to_radians() * 0.5).tan();
        let half_width = half_height * width as f32 / height as f32;
        Ok(Camera {
            eye,
            look_at,
            up,
            vfov_degrees,
            width,
            height,
            aperture_radius: 0.0,
            focus_distance: (look_at - eye).length(),
            forward,
            right,
            true_up,
            half_height,
            half_width,
        })
    }

    /// The same camera with another image size (the field of view stays vertical).
    pub fn with_size(&self, width: u32, height: u32) -> Result<Camera, CameraError> {
        Camera::new(self.eye, self.look_at, self.up, self.vfov_degrees, width, height)?
            .with_lens(self.aperture_radius, self.focus_distance)
    }

    /// The same camera with a thin lens: depth of field, sharp at `focus_distance`.
    pub fn with_lens(mut self, aperture_radius: f32, focus_distance: f32) -> Result<Camera, CameraError> {
        if !(aperture_radius >= 0.0
            && aperture_radius.is_finite()
            && focus_distance > 0.0
            && focus_distance.is_finite())
        {
            return Err(CameraError::BadLens(aperture_radius, focus_distance));
        }
        self.aperture_radius = aperture_radius;
        self.focus_distance = focus_distance;
        Ok(self)
    }

    /// The primary ray through image position (x, y) through lens position `u` (two
    /// uniform numbers, mapped to the aperture disc concentrically). A pinhole ignores `u`.
    #[inline]
    pub fn ray_lens(&self, x: f32, y: f32, u: [f32; 2]) -> Ray {
        let pinhole = self.ray(x, y);
        if self.aperture_radius == 0.0 {
            return pinhole;
        }
        // Where the pinhole ray meets the plane of focus is sharp: every lens ray aims there.
        let t = self.focus_distance / pinhole.dir.dot(self.forward);
        let focus = self.eye + pinhole.dir * t;
        let (lx, ly) = crate::sampling::concentric_disk(u);
        let origin = self.eye + self.aperture_radius * (lx * self.right + ly * self.true_up);
        Ray::new(origin, (focus - origin).normalize())
    }

    /// The primary ray through image position (x, y) in pixel units: (0, 0) is the top-left
    /// corner of the image, (px + 0.5, py + 0.5) is the centre of pixel (px, py).
    /// The direction is unit length.
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let sx = (2.0 * x / self.width as f32 - 1.0) * self.half_width;
        let sy = (1.0 - 2.0 * y / self.height as f32) * self.half_height;
        let dir = (self.forward + sx * self.right + sy * self.true_up).normalize();
        Ray::new(self.eye, dir)
    }

    pub fn forward(&self) -> Vec3 {
        self.forward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_forward() {
        let cam = Camera::new(Vec3::ZERO, Vec3::new(0.0, 0.0, -5.0), Vec3::Y, 90.0, 101, 101).unwrap();
        let r = cam.ray(50.5, 50.5);
        assert!((r.dir - -Vec3::Z).length() < 1e-6);
        assert_eq!(r.origin, Vec3::ZERO);
    }

    #[test]
    fn field_of_view_edges() {
        // 90 degrees vertical: the top edge of the image is 45 degrees up.
        let cam = Camera::new(Vec3::ZERO, -Vec3::Z, Vec3::Y, 90.0, 200, 100).unwrap();
        let top = cam.ray(100.0, 0.0).dir;
        assert!((top.y - top.z.abs()).abs() < 1e-6 && top.y > 0.0);
        // Width is twice the height: the right edge is at atan(2) horizontally.
        let right = cam.ray(200.0, 50.0).dir;
        assert!((right.x / -right.z - 2.0).abs() < 1e-5);
        // Image y grows downwards.
        assert!(cam.ray(100.0, 99.0).dir.y < 0.0);
    }

    #[test]
    fn thin_lens_focuses_on_its_plane() {
        let cam = Camera::new(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 64, 48)
            .unwrap()
            .with_lens(0.2, 5.0)
            .unwrap();
        let pin = cam.ray(20.3, 11.7);
        let focus = pin.at(5.0 / pin.dir.dot(-Vec3::Z));
        let mut spread = 0.0f32;
        for u in [[0.1, 0.9], [0.5, 0.5], [0.95, 0.2], [0.3, 0.3]] {
            let r = cam.ray_lens(20.3, 11.7, u);
            assert!(
                r.origin.z == 0.0 && r.origin.length() <= 0.2 + 1e-6,
                "origin on the lens disc"
            );
            // Every lens ray passes through the pinhole ray's point on the focus plane.
            let t = (focus.z - r.origin.z) / r.dir.z;
            assert!((r.at(t) - focus).length() < 1e-4, "{:?} vs {focus:?}", r.at(t));
            spread = spread.max(r.origin.length());
        }
        assert!(spread > 0.05, "the lens has an aperture");
        assert_eq!(cam.with_size(32, 24).unwrap().aperture_radius, 0.2);
        assert!(cam.with_lens(-1.0, 1.0).is_err() && cam.with_lens(0.1, 0.0).is_err());
    }

    #[test]
    fn bad_cameras_are_errors() {
        assert_eq!(
            Camera::new(Vec3::ONE, Vec3::ONE, Vec3::Y, 40.0, 10, 10),
            Err(CameraError::EyeAtLookAt)
        );
        assert_eq!(
            Camera::new(Vec3::ZERO, Vec3::Y, Vec3::Y, 40.0, 10, 10),
            Err(CameraError::UpParallelToView)
        );
        assert_eq!(
            Camera::new(Vec3::ZERO, Vec3::X, Vec3::Y, 180.0, 10, 10),
            Err(CameraError::BadFov(180.0))
        );
        assert_eq!(
            Camera::new(Vec3::ZERO, Vec3::X, Vec3::Y, 40.0, 0, 10),
            Err(CameraError::BadSize(0, 10))
        );
        assert_eq!(
            Camera::new(Vec3::NAN, Vec3::X, Vec3::Y, 40.0, 1, 1),
            Err(CameraError::NotFinite)
        );
    }
}
