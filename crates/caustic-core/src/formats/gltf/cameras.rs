//! Cameras: the first perspective camera found, 640 pixels wide with its aspect ratio.

use glam::Mat4;

use super::Importer;
use crate::Vec3;
use crate::desc::CameraDesc;

impl Importer<'_> {
    /// Takes `camera`, placed by `world`, as the model's camera unless one was found before
    /// (or it is orthographic or degenerate, with a warning).
    pub(super) fn camera(&mut self, camera: &gltf::Camera, world: &Mat4) {
        if self.model.camera.is_some() {
            return; // the first camera found is the one used
        }
        let gltf::camera::Projection::Perspective(p) = camera.projection() else {
            self.warn(format!(
                "cameras[{}] is orthographic; only perspective cameras are used",
                camera.index()
            ));
            return;
        };
        let aspect = p
            .aspect_ratio()
            .filter(|a| a.is_finite() && *a > 0.01 && *a < 100.0)
            .unwrap_or(16.0 / 9.0);
        let yfov = p.yfov();
        let fov_x = (2.0 * ((yfov * 0.5).tan() * aspect).atan()).to_degrees();
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        if !(fov_x > 0.0 && fov_x < 179.0) || forward == Vec3::ZERO || up == Vec3::ZERO {
            self.warn(format!(
                "cameras[{}] is degenerate (field of view or transform); not used",
                camera.index()
            ));
            return;
        }
        let width = 640u32;
        let height = ((width as f32 / aspect).round() as u32).clamp(1, 65536);
        self.model.camera = Some(CameraDesc {
            eye,
            look_at: eye + forward,
            up,
            fov_x_degrees: fov_x,
            width,
            height,
            ..Default::default()
        });
    }
}
