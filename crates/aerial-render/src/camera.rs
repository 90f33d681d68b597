//! The pinhole camera: maps a point on the film to a primary ray.

use aerial::{DVec3, Ray};

/// A pinhole camera at `position` looking at `look_at`, with vertical field of view `fov`.
///
/// Film coordinates run from (0, 0) at the top-left corner of the image to
/// (`width`, `height`) at the bottom-right, in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    position: DVec3,
    /// Unit view direction.
    forward: DVec3,
    /// Right vector scaled to half the film width at unit distance.
    right: DVec3,
    /// Up vector scaled to half the film height at unit distance.
    up: DVec3,
    width: f64,
    height: f64,
}

/// Why a [`Camera`] could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// `look_at` coincides with `position`.
    #[error("`look_at` must differ from `position`")]
    NoViewDirection,
    /// `up` is zero or parallel to the view direction.
    #[error(
        "`up` must be non-zero and not parallel to the view direction (look_at − position); `up` is [0, 0, 1] unless written: a camera looking straight up or down needs another, e.g. [0, 1, 0]"
    )]
    BadUp,
    /// `fov` outside (0, 180) degrees.
    #[error("`fov` must be in (0, 180) degrees, got {0}")]
    BadFov(f64),
    /// A zero image dimension.
    #[error("the image must be at least 1×1 pixels")]
    EmptyImage,
}

impl Camera {
    /// A camera for a `width`×`height` pixel image; `fov` is the vertical field of view in
    /// degrees. Inputs are assumed finite (the scene reader checks that).
    ///
    /// # Errors
    /// [`CameraError`] for a degenerate view.
    pub fn new(
        position: DVec3,
        look_at: DVec3,
        up: DVec3,
        fov: f64,
        width: u32,
        height: u32,
    ) -> Result<Self, CameraError> {
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage);
        }
        if !(fov > 0.0 && fov < 180.0) {
            return Err(CameraError::BadFov(fov));
        }
        // Points more than f64::MAX apart in some coordinate (1e308 and −1e308) look along
        // their halves' difference: the same direction, and where the whole difference is
        // finite it is not used, so those cameras keep their bits.
        let mut view = look_at - position;
        if !view.is_finite() {
            view = look_at * 0.5 - position * 0.5;
        }
        let forward = crate::normalized(view).ok_or(CameraError::NoViewDirection)?;
        let right = crate::normalized(forward.cross(up)).ok_or(CameraError::BadUp)?;
        let true_up = right.cross(forward);
        let half_h = (fov.to_radians() / 2.0).tan();
        let half_w = half_h * f64::from(width) / f64::from(height);
        Ok(Self {
            position,
            forward,
            right: right * half_w,
            up: true_up * half_h,
            width: f64::from(width),
            height: f64::from(height),
        })
    }

    /// The camera's position.
    pub fn position(&self) -> DVec3 {
        self.position
    }

    /// The unit view direction.
    pub fn forward(&self) -> DVec3 {
        self.forward
    }

    /// The primary ray through film point (`x`, `y`) in pixels (pixel (i, j) covers
    /// [i, i+1) × [j, j+1); its centre is (i + ½, j + ½)).
    #[inline(always)]
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        let u = 2.0 * x / self.width - 1.0;
        let v = 1.0 - 2.0 * y / self.height;
        let dir = self.forward + u * self.right + v * self.up;
        // The direction is finite and non-zero: forward is a unit vector orthogonal to the
        // film plane, so no film point maps to zero.
        Ray::new(self.position, dir).expect("camera rays are finite and non-zero")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `position` and `look_at` at ±1e308 (their difference overflows) still make a
    /// camera, looking as one at ±1 does; it used to be refused as "must differ".
    #[test]
    fn points_whose_difference_overflows_still_give_the_view_direction() {
        let far = Camera::new(
            DVec3::new(1e308, 0.0, 0.0),
            DVec3::new(-1e308, 0.0, 0.0),
            DVec3::Z,
            45.0,
            4,
            4,
        )
        .unwrap();
        let near = Camera::new(DVec3::X, -DVec3::X, DVec3::Z, 45.0, 4, 4).unwrap();
        assert_eq!(far.forward(), near.forward());
        assert_eq!(
            far.ray(1.5, 2.5).direction(),
            near.ray(1.5, 2.5).direction()
        );
    }

    #[test]
    fn centre_ray_looks_at_the_target_and_corners_span_the_fov() {
        let cam = Camera::new(DVec3::ZERO, DVec3::Y * 10.0, DVec3::Z, 90.0, 200, 100).unwrap();
        let c = cam.ray(100.0, 50.0);
        assert!((c.direction() - DVec3::Y).length() < 1e-15);
        // Top edge centre: 45° up.
        let top = cam.ray(100.0, 0.0).direction();
        assert!((top - DVec3::new(0.0, 1.0, 1.0).normalize()).length() < 1e-15);
        // Right edge centre: aspect 2 → tan = 2.
        let right = cam.ray(200.0, 50.0).direction();
        assert!((right - DVec3::new(2.0, 1.0, 0.0).normalize()).length() < 1e-15);
    }

    #[test]
    fn rejects_degenerate_views() {
        let p = DVec3::ZERO;
        assert_eq!(
            Camera::new(p, p, DVec3::Z, 45.0, 1, 1),
            Err(CameraError::NoViewDirection)
        );
        assert_eq!(
            Camera::new(p, DVec3::Z, DVec3::Z, 45.0, 1, 1),
            Err(CameraError::BadUp)
        );
        assert_eq!(
            Camera::new(p, DVec3::Y, DVec3::Z, 180.0, 1, 1),
            Err(CameraError::BadFov(180.0))
        );
        assert_eq!(
            Camera::new(p, DVec3::Y, DVec3::Z, 45.0, 0, 1),
            Err(CameraError::EmptyImage)
        );
    }

    /// Vectors beyond glam's `try_normalize` range (|v|² over- or underflowing) are
    /// directions like any other: the view from 10¹⁶⁰ away, toward a point 10⁻¹⁷⁰ off the
    /// origin, and an `up` of length 10⁻¹⁷⁰, against the same view at ordinary scales.
    #[test]
    fn huge_and_tiny_vectors_make_the_same_camera() {
        let ordinary =
            Camera::new(DVec3::new(1.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z, 45.0, 8, 8).unwrap();
        for (position, look_at, up) in [
            (DVec3::new(1e160, 0.0, 0.0), DVec3::ZERO, DVec3::Z),
            (DVec3::ZERO, DVec3::new(-1e-170, 0.0, 0.0), DVec3::Z),
            (DVec3::new(1.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z * 1e-170),
            // |up|² subnormal: glam's own normalisation keeps a few bits of the length.
            (DVec3::new(1.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z * 1e-161),
            // (Its x part lies along the view, so `up` is still +z for the camera.)
            (
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::ZERO,
                DVec3::new(3e-160, 0.0, 7e-160),
            ),
        ] {
            let cam = Camera::new(position, look_at, up, 45.0, 8, 8).unwrap();
            for (x, y) in [(0.0, 0.0), (4.0, 4.0), (8.0, 3.0)] {
                let (a, b) = (cam.ray(x, y).direction(), ordinary.ray(x, y).direction());
                assert!(
                    (a - b).length() < 1e-15,
                    "{position} {look_at} {up}: {a} {b}"
                );
            }
        }
    }
}
