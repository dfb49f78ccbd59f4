//! A view-plane camera: the image plane at z = -1 in camera space, spanned by the
//! tangent of half the field of view on each axis, and an
//! optional thin lens for depth of field.

use crate::desc::CameraDesc;
use crate::geometry::Ray;
use crate::sampling::uniform_disk;
use glam::{Vec2, Vec3A};

/// A pinhole or thin-lens camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    eye: Vec3A,
    /// Camera-space axes in world space: right, up, and backwards (the camera looks down -w).
    u: Vec3A,
    v: Vec3A,
    w: Vec3A,
    tan_half_x: f32,
    tan_half_y: f32,
    width: u32,
    height: u32,
    aperture_radius: f32,
    focus_distance: f32,
}

impl Camera {
    /// Builds the camera; `desc` must be valid (eye != look_at, up not along the view).
    pub fn new(desc: &CameraDesc) -> Self {
        let eye = Vec3A::from(desc.eye);
        let w = (eye - Vec3A::from(desc.look_at)).normalize();
        let u = Vec3A::from(desc.up).cross(w).normalize();
        let v = w.cross(u);
        let tan_half_x = (desc.fov_x_degrees.to_radians() * 0.5).tan();
        // The tangents, not the angles, scale with the aspect ratio (equal pixel pitch).
        let tan_half_y = tan_half_x * desc.height as f32 / desc.width as f32;
        let focus_distance = desc
            .focus_distance
            .unwrap_or_else(|| (desc.look_at - desc.eye).length());
        Camera {
            eye,
            u,
            v,
            w,
            tan_half_x,
            tan_half_y,
            width: desc.width,
            height: desc.height,
            aperture_radius: desc.aperture_radius,
            focus_distance,
        }
    }

    /// Image width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The ray through film position `film` (pixels, (0, 0) the top-left corner of the
    /// image), with `lens` in [0,1)^2 choosing the point on the lens.
    #[inline]
    pub fn generate_ray(&self, film: Vec2, lens: Vec2) -> Ray {
        let x = (2.0 * film.x - self.width as f32) / self.width as f32 * self.tan_half_x;
        // Row 0 is the top of the image.
        let y = (self.height as f32 - 2.0 * film.y) / self.height as f32 * self.tan_half_y;
        let dir_camera = Vec3A::new(x, y, -1.0);
        if self.aperture_radius <= 0.0 {
            let dir = self.u * dir_camera.x + self.v * dir_camera.y + self.w * dir_camera.z;
            return Ray::new(self.eye, dir.normalize());
        }
        // Thin lens: every ray through the lens meets the pinhole ray on the focal plane.
        let lens = uniform_disk(lens) * self.aperture_radius;
        let focus = dir_camera * self.focus_distance;
        let origin_camera = Vec3A::new(lens.x, lens.y, 0.0);
        let d = focus - origin_camera;
        let origin = self.eye + self.u * origin_camera.x + self.v * origin_camera.y;
        let dir = self.u * d.x + self.v * d.y + self.w * d.z;
        Ray::new(origin, dir.normalize())
    }

    /// True if the camera has a lens (depth of field).
    pub fn has_lens(&self) -> bool {
        self.aperture_radius > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    fn camera(width: u32, height: u32) -> Camera {
        Camera::new(&CameraDesc {
            eye: Vec3::new(0.0, 1.0, 3.4),
            look_at: Vec3::new(0.0, 1.0, 0.0),
            up: Vec3::Y,
            fov_x_degrees: 40.0,
            width,
            height,
            ..Default::default()
        })
    }

    #[test]
    fn image_centre_looks_at_the_target() {
        let cam = camera(256, 256);
        let r = cam.generate_ray(Vec2::new(128.0, 128.0), Vec2::ZERO);
        assert!((r.dir - Vec3A::new(0.0, 0.0, -1.0)).length() < 1e-6);
    }

    #[test]
    fn image_edges_span_the_horizontal_field_of_view() {
        let cam = camera(300, 200);
        let left = cam.generate_ray(Vec2::new(0.0, 100.0), Vec2::ZERO);
        let angle = left.dir.dot(Vec3A::NEG_Z).acos().to_degrees();
        assert!((angle - 20.0).abs() < 1e-3, "{angle}");
        assert!(left.dir.x < 0.0);
        // Vertical: tan(fov_y/2) = h/w tan(fov_x/2).
        let top = cam.generate_ray(Vec2::new(150.0, 0.0), Vec2::ZERO);
        assert!(top.dir.y > 0.0, "row 0 must be the top of the image");
        let tan_y = top.dir.y / -top.dir.z;
        let expected = 200.0 / 300.0 * 20f32.to_radians().tan();
        assert!((tan_y - expected).abs() < 1e-5);
    }

    #[test]
    fn thin_lens_rays_meet_on_the_focal_plane() {
        let cam = Camera::new(&CameraDesc {
            aperture_radius: 0.2,
            focus_distance: Some(2.0),
            ..Default::default()
        });
        let film = Vec2::new(40.0, 200.0);
        let pinhole = Camera::new(&CameraDesc::default()).generate_ray(film, Vec2::ZERO);
        // The camera sits at z = 1 looking down -z: the focal plane is z = -1.
        let on_focal_plane = |r: &Ray| r.at((-1.0 - r.origin.z) / r.dir.z);
        for lens in [Vec2::new(0.1, 0.9), Vec2::new(0.7, 0.3)] {
            let r = cam.generate_ray(film, lens);
            assert!(
                (r.origin - pinhole.origin).length() > 1e-3,
                "lens not sampled"
            );
            let (a, b) = (on_focal_plane(&r), on_focal_plane(&pinhole));
            assert!((a - b).length() < 1e-5, "{a} vs {b}");
        }
    }
}
