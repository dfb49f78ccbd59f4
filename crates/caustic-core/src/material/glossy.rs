//! A glossy lobe: cos^n about the mirror (or refraction) direction, sampled with the
//! Phong-lobe warp (pdf (n+1)/(2 pi) cos^n; Lafortune and Willems 1994). As a reflector it is the
//! specular half of the modified Phong BRDF, ks (n+2)/(2 pi) cos^n(alpha): reciprocal,
//! and never reflecting more than ks.

use super::BsdfSample;
use super::dielectric::reflect;
use crate::Color;
use crate::geometry::Frame;
use crate::sampling::{phong_lobe, phong_lobe_pdf};
use glam::{Vec2, Vec3A};
use std::f32::consts::TAU;

/// BRDF value of the lobe with reflectance `ks` and exponent `n`.
#[inline]
pub fn eval(ks: Color, exponent: f32, wo: Vec3A, wi: Vec3A, n: Vec3A) -> Color {
    if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
        return Color::ZERO;
    }
    let cos_alpha = reflect(wo, n).dot(wi).max(0.0);
    ks * ((exponent + 2.0) / TAU * cos_alpha.powf(exponent))
}

/// Solid-angle pdf of [`sample`] producing `wi`.
#[inline]
pub fn pdf(exponent: f32, wo: Vec3A, wi: Vec3A, n: Vec3A) -> f32 {
    if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
        return 0.0;
    }
    phong_lobe_pdf(reflect(wo, n).dot(wi), exponent)
}

/// A direction about `axis` from the lobe warp (any hemisphere).
#[inline]
pub fn sample_about(axis: Vec3A, exponent: f32, u: Vec2) -> Vec3A {
    Frame::from_normal(axis).to_world(phong_lobe(u, exponent))
}

/// Samples the lobe; a direction below the surface carries zero weight (`None`).
#[inline]
pub fn sample(ks: Color, exponent: f32, wo: Vec3A, n: Vec3A, u: Vec2) -> Option<BsdfSample> {
    let wi = sample_about(reflect(wo, n), exponent, u);
    let cos_i = wi.dot(n);
    if cos_i <= 0.0 || wo.dot(n) <= 0.0 {
        return None;
    }
    let pdf = pdf(exponent, wo, wi, n);
    if pdf <= 0.0 {
        return None;
    }
    // f cos / pdf = ks (n+2)/(n+1) cos(theta_i).
    Some(BsdfSample {
        wi,
        weight: ks * ((exponent + 2.0) / (exponent + 1.0) * cos_i),
        pdf,
        delta: false,
        eta: 1.0,
    })
}
