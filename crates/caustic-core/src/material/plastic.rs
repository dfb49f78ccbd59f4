//! The energy-conserving modified Phong BRDF (Lafortune and Willems, "Using the Modified
//! Phong Reflectance Model for Physically Based Rendering", 1994):
//! f = kd / pi + ks (n + 2) / (2 pi) cos^n(alpha), alpha the angle between `wi` and the
//! mirror direction of `wo`. With kd + ks <= 1 it never reflects more than it receives.

use super::glossy;
use crate::Color;
use glam::Vec3A;
use std::f32::consts::FRAC_1_PI;

/// BRDF value for directions `wo`, `wi` about normal `n` (both pointing away).
#[inline]
pub fn eval(kd: Color, ks: Color, exponent: f32, wo: Vec3A, wi: Vec3A, n: Vec3A) -> Color {
    if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
        return Color::ZERO;
    }
    kd * FRAC_1_PI + glossy::eval(ks, exponent, wo, wi, n)
}

/// Probability of sampling the specular lobe: its share of the mean reflectance.
#[inline]
pub fn specular_probability(kd: Color, ks: Color) -> f32 {
    let (d, s) = (kd.element_sum(), ks.element_sum());
    if d + s <= 0.0 { 0.0 } else { s / (d + s) }
}
