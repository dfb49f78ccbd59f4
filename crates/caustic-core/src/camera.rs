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

    /// The pinhole: where every ray of a camera without a lens starts.
    pub fn position(&self) -> Vec3A {
        self.eye
    }

    /// The unit viewing direction (the optical axis).
    pub fn forward(&self) -> Vec3A {
        -self.w
    }

    /// The film position (pixels, as [`Camera::generate_ray`] takes it) at which the
    /// pinhole sees the world point `p`; `None` behind the camera or outside the image.
    /// The inverse of [`Camera::generate_ray`] for a camera without a lens.
    #[inline]
    pub fn project(&self, p: Vec3A) -> Option<Vec2> {
        let d = p - self.eye;
        let z = -d.dot(self.w);
        if z <= 0.0 {
            return None;
        }
        let (x, y) = (d.dot(self.u) / z, d.dot(self.v) / z);
        let (w, h) = (self.width as f32, self.height as f32);
        let film = Vec2::new(
            (x / self.tan_half_x * w + w) * 0.5,
            (h - y / self.tan_half_y * h) * 0.5,
        );
        (film.x >= 0.0 && film.x < w && film.y >= 0.0 && film.y < h).then_some(film)
    }

    /// A point of the lens, uniform over its disc, from `u` in [0,1)^2 (as
    /// [`Camera::generate_ray`] draws the origin of its ray with the same `u`); the
    /// pinhole for a camera without a lens.
    #[inline]
    pub fn lens_point(&self, u: Vec2) -> Vec3A {
        if self.aperture_radius <= 0.0 {
            return self.eye;
        }
        let lens = uniform_disk(u) * self.aperture_radius;
        self.eye + self.u * lens.x + self.v * lens.y
    }

    /// The film position (pixels) of the ray that leaves the lens at `lens` (a point of
    /// the lens, [`Camera::lens_point`]) towards the world point `p`: where the pinhole ray
    /// through the point at which that ray crosses the focal plane lands, since every
    /// ray from the film position through the lens meets there (pbrt-v3's thin lens,
    /// `PerspectiveCamera::We`). `None` behind the lens or outside the image. For a
    /// pinhole it is [`Camera::project`].
    #[inline]
    pub fn project_from_lens(&self, lens: Vec3A, p: Vec3A) -> Option<Vec2> {
        if self.aperture_radius <= 0.0 {
            return self.project(p);
        }
        let d = p - lens;
        let z = -d.dot(self.w);
        if z <= 0.0 {
            return None;
        }
        // Camera-space lens offset plus the ray's run to the focal plane (z = -focus),
        // over the focus distance: the tangents of the pinhole ray through that point.
        let o = lens - self.eye;
        let t = self.focus_distance / z;
        let x = (o.dot(self.u) + d.dot(self.u) * t) / self.focus_distance;
        let y = (o.dot(self.v) + d.dot(self.v) * t) / self.focus_distance;
        let (w, h) = (self.width as f32, self.height as f32);
        let film = Vec2::new(
            (x / self.tan_half_x * w + w) * 0.5,
            (h - y / self.tan_half_y * h) * 0.5,
        );
        (film.x >= 0.0 && film.x < w && film.y >= 0.0 && film.y < h).then_some(film)
    }

    /// The solid-angle density of the direction `dir` (unit, from the pinhole) of a ray
    /// through a uniformly chosen point of one pixel: 1 / (A cos^3 theta), with `A` a
    /// pixel's area on the image plane at distance 1 and theta the angle to the axis.
    /// It is also the pixel's importance times cos theta (We cos, pbrt-v3 sec. 16.1.1 with
    /// a pixel as the sensor), which light tracing needs to splat onto the film; zero for
    /// directions behind the camera. With a thin lens it holds for the direction from the
    /// ray's point on the lens: the pixel's footprint on the focal plane, seen from there,
    /// has the same density, and the lens's area density 1 / (pi r^2) is shared by every
    /// strategy and cancels against the lens area in pbrt-v3's `We`.
    #[inline]
    pub fn pixel_pdf_w(&self, dir: Vec3A) -> f32 {
        let cos = -dir.dot(self.w);
        if cos <= 0.0 {
            return 0.0;
        }
        let pixel_area = (2.0 * self.tan_half_x / self.width as f32)
            * (2.0 * self.tan_half_y / self.height as f32);
        1.0 / (pixel_area * cos * cos * cos)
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
    fn projection_inverts_ray_generation() {
        let cam = camera(64, 48);
        for (i, film) in [
            Vec2::new(0.5, 0.5),
            Vec2::new(63.9, 0.1),
            Vec2::new(31.25, 40.75),
            Vec2::new(12.0, 47.5),
        ]
        .into_iter()
        .enumerate()
        {
            let r = cam.generate_ray(film, Vec2::ZERO);
            let p = r.at(0.5 + i as f32);
            let back = cam.project(p).expect("a point in front, on the image");
            assert!((back - film).length() < 2e-3, "{film} -> {back}");
        }
        // Behind the camera and beside the image: no position.
        assert!(cam.project(cam.position() - cam.forward()).is_none());
        let outside = cam.position() + cam.forward() + cam.u * 10.0;
        assert!(cam.project(outside).is_none());
    }

    #[test]
    fn pixel_density_integrates_to_the_pixel_count() {
        // Over the directions the image covers, the density of one pixel's rays sums to
        // the number of pixels: E[pdf 4 pi 1{on the image}] over uniform directions.
        let cam = camera(8, 6);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let u = crate::sampling::spherical_fibonacci(i, n);
            let x = if cam.project(cam.position() + u).is_some() {
                f64::from(cam.pixel_pdf_w(u)) * 4.0 * std::f64::consts::PI
            } else {
                0.0
            };
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        assert!((mean - 48.0).abs() < 5.0 * se + 1e-3, "{mean} +- {se}");
        // Near the centre the density is 1 / pixel area.
        let area = (2.0 * cam.tan_half_x / 8.0) * (2.0 * cam.tan_half_y / 6.0);
        assert!((cam.pixel_pdf_w(cam.forward()) * area - 1.0).abs() < 1e-5);
    }

    #[test]
    fn lens_projection_inverts_thin_lens_ray_generation() {
        let cam = Camera::new(&CameraDesc {
            aperture_radius: 0.3,
            focus_distance: Some(2.5),
            width: 64,
            height: 48,
            ..Default::default()
        });
        for (i, (film, u)) in [
            (Vec2::new(0.5, 0.5), Vec2::new(0.1, 0.9)),
            (Vec2::new(63.9, 0.1), Vec2::new(0.7, 0.3)),
            (Vec2::new(31.25, 40.75), Vec2::new(0.5, 0.5)),
            (Vec2::new(12.0, 47.5), Vec2::new(0.99, 0.01)),
        ]
        .into_iter()
        .enumerate()
        {
            let r = cam.generate_ray(film, u);
            let lens = cam.lens_point(u);
            assert!((r.origin - lens).length() < 1e-5, "{} vs {lens}", r.origin);
            // In front of and behind the focal plane alike.
            for t in [0.7 + i as f32, 6.0] {
                let back = cam.project_from_lens(lens, r.at(t)).expect("on the image");
                assert!((back - film).length() < 2e-3, "{film} -> {back}");
            }
        }
        // Behind the lens: no position.
        let lens = cam.lens_point(Vec2::new(0.2, 0.6));
        assert!(cam.project_from_lens(lens, lens - cam.forward()).is_none());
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
