//! KHR_lights_punctual lights: point, spot and directional, their `color` times `intensity`
//! taken as caustic's radiometric quantity.

use glam::Mat4;

use super::Importer;
use crate::desc::{DirectionalLightDesc, PointLightDesc, SpotLightDesc};
use crate::{Color, Vec3};

impl Importer<'_> {
    /// Adds `light`, placed by `world` (skipped with a warning when it is not finite).
    pub(super) fn light(&mut self, light: &gltf::khr_lights_punctual::Light, world: &Mat4) {
        use gltf::khr_lights_punctual::Kind;
        let color = Color::from(light.color()).max(Color::ZERO) * light.intensity().max(0.0);
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(Vec3::NEG_Z);
        let direction = direction.try_normalize().unwrap_or(Vec3::NEG_Z);
        if !color.is_finite() || !position.is_finite() {
            self.warn(format!("lights[{}] is not finite; not used", light.index()));
            return;
        }
        match light.kind() {
            Kind::Point => self.model.point_lights.push(PointLightDesc {
                position,
                intensity: color,
            }),
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => self.model.spot_lights.push(SpotLightDesc {
                position,
                direction,
                intensity: color,
                inner_angle: inner_cone_angle.max(0.0),
                outer_angle: outer_cone_angle.clamp(1e-4, std::f32::consts::FRAC_PI_2),
            }),
            Kind::Directional => self.model.directional_lights.push(DirectionalLightDesc {
                direction,
                irradiance: color,
            }),
        }
    }
}
