//! Lambertian reflection: f = albedo / pi on the side the light and viewer share.

use crate::Color;
use glam::Vec3A;
use std::f32::consts::FRAC_1_PI;

/// BRDF value for directions `wo`, `wi` about normal `n` (both pointing away).
#[inline]
pub fn eval(albedo: Color, wo: Vec3A, wi: Vec3A, n: Vec3A) -> Color {
    if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
        return Color::ZERO;
    }
    albedo * FRAC_1_PI
}
