//! The Trowbridge-Reitz (GGX) microfacet distribution with Smith masking (Walter, Marschner,
//! Li and Torrance 2007, "Microfacet Models for Refraction through Rough Surfaces"; Heitz
//! 2014, "Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs"), and
//! sampling of its visible normals by spherical caps (Dupuy and Benyoub 2023, "Sound and
//! Complete Visible Normal Sampling of GGX Distributions", after Heitz 2018).
//!
//! Everything here works in the local frame of the macro-surface: the normal is +z.

use glam::{Vec2, Vec3A};
use std::f32::consts::{PI, TAU};

/// A GGX distribution of microfacet normals with roughness `alpha_x`, `alpha_y` along the
/// frame's x and y axes (equal for an isotropic surface).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ggx {
    /// Roughness along x (the slope scale; alpha = perceptual roughness squared).
    pub alpha_x: f32,
    /// Roughness along y.
    pub alpha_y: f32,
}

impl Ggx {
    /// An isotropic distribution of roughness `alpha`.
    #[inline]
    pub fn isotropic(alpha: f32) -> Self {
        Ggx {
            alpha_x: alpha,
            alpha_y: alpha,
        }
    }

    /// The density of microfacet normals per projected area, D(m): integrates to 1 as
    /// D(m) cos(theta_m) over the hemisphere. Zero below the macro-surface.
    #[inline]
    pub fn d(&self, m: Vec3A) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        // 1 / (pi ax ay (x^2/ax^2 + y^2/ay^2 + z^2)^2), Walter 2007 eq. 33 rewritten
        // without tan^2, which is ill-conditioned at grazing m.
        let s = (m.x / ax).powi(2) + (m.y / ay).powi(2) + m.z * m.z;
        1.0 / (PI * ax * ay * s * s)
    }

    /// Smith's Lambda(w) for GGX (Heitz 2014, eq. 72).
    #[inline]
    pub fn lambda(&self, w: Vec3A) -> f32 {
        let z2 = w.z * w.z;
        if z2 == 0.0 {
            return f32::INFINITY;
        }
        let a2_tan2 = ((self.alpha_x * w.x).powi(2) + (self.alpha_y * w.y).powi(2)) / z2;
        0.5 * ((1.0 + a2_tan2).sqrt() - 1.0)
    }

    /// Smith's masking G1(w) = 1 / (1 + Lambda(w)).
    #[inline]
    pub fn g1(&self, w: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// The height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Lambda(wo) +
    /// Lambda(wi)) (Heitz 2014, eq. 99): symmetric in its arguments.
    #[inline]
    pub fn g2(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// The density of normals visible from `w`, D_w(m) = G1(w) max(0, w.m) D(m) / |w.z|
    /// (Heitz 2014, eq. 38): the density [`Ggx::sample_visible`] draws `m` with, per solid
    /// angle of `m`. `w` may lie on either side; it is mirrored to +z first.
    #[inline]
    pub fn pdf_visible(&self, w: Vec3A, m: Vec3A) -> f32 {
        let w = if w.z < 0.0 { -w } else { w };
        if w.z == 0.0 {
            return 0.0;
        }
        self.g1(w) * w.dot(m).max(0.0) * self.d(m) / w.z
    }

    /// A microfacet normal drawn from the normals visible from `w` (density
    /// [`Ggx::pdf_visible`]), from `u` in [0, 1)^2. The spherical-cap method of Dupuy and
    /// Benyoub (2023, listing 3): in the frame where the distribution is the unit
    /// hemisphere, the visible normals are the sum of the view direction and a uniform
    /// point on the cap of the unit sphere above the plane through `-w` orthogonal to z.
    #[inline]
    pub fn sample_visible(&self, w: Vec3A, u: Vec2) -> Vec3A {
        let w = if w.z < 0.0 { -w } else { w };
        // Stretch to the hemisphere configuration.
        let ws = Vec3A::new(self.alpha_x * w.x, self.alpha_y * w.y, w.z).normalize();
        let phi = TAU * u.x;
        let z = (1.0 - u.y) * (1.0 + ws.z) - ws.z;
        let sin_theta = (1.0 - z * z).clamp(0.0, 1.0).sqrt();
        let cap = Vec3A::new(sin_theta * phi.cos(), sin_theta * phi.sin(), z);
        let h = cap + ws;
        // Unstretch; the normal's z stays >= 0, and tiny negative rounding is clamped.
        let m = Vec3A::new(self.alpha_x * h.x, self.alpha_y * h.y, h.z.max(1e-7));
        m.normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projected_distribution_integrates_to_one() {
        // Midpoint quadrature of D(m) cos(theta_m) over the hemisphere (theta, phi).
        for alpha in [0.1f32, 0.4, 1.0] {
            let ggx = Ggx::isotropic(alpha);
            let (nt, np) = (4000, 8);
            let mut sum = 0.0f64;
            for i in 0..nt {
                let t = (i as f32 + 0.5) / nt as f32 * PI / 2.0;
                for j in 0..np {
                    let p = (j as f32 + 0.5) / np as f32 * TAU;
                    let m = Vec3A::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
                    sum += (ggx.d(m) * m.z * t.sin()) as f64;
                }
            }
            let integral = sum * (PI as f64 / 2.0 / nt as f64) * (TAU as f64 / np as f64);
            assert!((integral - 1.0).abs() < 2e-3, "alpha {alpha}: {integral}");
        }
    }

    #[test]
    fn masking_is_one_at_normal_incidence_and_symmetric() {
        let ggx = Ggx::isotropic(0.5);
        assert!((ggx.g1(Vec3A::Z) - 1.0).abs() < 1e-6);
        let a = Vec3A::new(0.6, 0.0, 0.8);
        let b = Vec3A::new(0.0, -0.28, 0.96);
        assert_eq!(ggx.g2(a, b), ggx.g2(b, a));
        assert!(ggx.g2(a, b) <= ggx.g1(a).min(ggx.g1(b)));
    }
}
