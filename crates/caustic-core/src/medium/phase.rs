//! The Henyey-Greenstein phase function (Henyey & Greenstein 1941; pbrt-v4 sec. 11.3.1),
//! written for propagation directions: `cos_theta` is the cosine between the direction a
//! ray travelled in and the direction it scatters into, so `g > 0` scatters forwards.
//! The same cosine is that of light going the other way, so radiance and importance
//! transport use it alike.

use crate::geometry::Frame;
use glam::{Vec2, Vec3A};
use std::f32::consts::{PI, TAU};

/// Below this |g| the phase function is sampled as isotropic (the closed-form inversion
/// loses its precision to cancellation) and the sample weighted by p / pdf.
const ISOTROPIC_G: f32 = 1e-3;

/// A Henyey-Greenstein phase function of asymmetry `g` in (-1, 1): the mean cosine of
/// the scattering angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HenyeyGreenstein {
    /// Asymmetry: 0 is isotropic, > 0 forward, < 0 backward scattering.
    pub g: f32,
}

/// A direction drawn from a phase function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseSample {
    /// The new unit propagation direction.
    pub wi: Vec3A,
    /// Solid-angle pdf of `wi`.
    pub pdf: f32,
    /// p / pdf: 1, but near g = 0 where the sampler is isotropic.
    pub weight: f32,
}

impl HenyeyGreenstein {
    /// The phase function's value (per steradian) at the scattering-angle cosine
    /// `cos_theta`; integrates to 1 over the sphere.
    #[inline]
    pub fn eval(&self, cos_theta: f32) -> f32 {
        let g = self.g;
        let denom = (1.0 + g * g - 2.0 * g * cos_theta.clamp(-1.0, 1.0)).max(1e-12);
        (1.0 - g * g) / (4.0 * PI * denom * denom.sqrt())
    }

    /// The value for a ray travelling along unit `d_in` that scatters into unit `d_out`;
    /// also the pdf with which [`HenyeyGreenstein::sample`] draws `d_out` (|g| >= 1e-3).
    #[inline]
    pub fn p(&self, d_in: Vec3A, d_out: Vec3A) -> f32 {
        self.eval(d_in.dot(d_out))
    }

    /// The solid-angle density with which [`HenyeyGreenstein::sample`] draws `d_out`.
    #[inline]
    pub fn pdf(&self, d_in: Vec3A, d_out: Vec3A) -> f32 {
        if self.g.abs() < ISOTROPIC_G {
            1.0 / (4.0 * PI)
        } else {
            self.p(d_in, d_out)
        }
    }

    /// Draws a new direction for a ray travelling along unit `d_in`, by inverting the
    /// cdf of the cosine (pbrt-v4 sec. 11.3.1, in propagation convention).
    #[inline]
    pub fn sample(&self, d_in: Vec3A, u: Vec2) -> PhaseSample {
        let g = self.g;
        let isotropic = g.abs() < ISOTROPIC_G;
        let cos_theta = if isotropic {
            1.0 - 2.0 * u.x
        } else {
            let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u.x);
            (1.0 + g * g - s * s) / (2.0 * g)
        }
        .clamp(-1.0, 1.0);
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let (sin_phi, cos_phi) = (TAU * u.y).sin_cos();
        let local = Vec3A::new(sin_theta * cos_phi, sin_theta * sin_phi, cos_theta);
        let wi = Frame::from_normal(d_in).to_world(local).normalize();
        let p = self.eval(cos_theta);
        if isotropic {
            let pdf = 1.0 / (4.0 * PI);
            PhaseSample {
                wi,
                pdf,
                weight: p / pdf,
            }
        } else {
            PhaseSample {
                wi,
                pdf: p,
                weight: 1.0,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_to_one_and_has_mean_cosine_g() {
        for g in [-0.9f32, -0.3, 0.0, 0.0005, 0.5, 0.95] {
            let hg = HenyeyGreenstein { g };
            // Midpoint rule over cos theta (the azimuth gives 2 pi).
            let n = 200_000;
            let (mut mass, mut mean) = (0.0f64, 0.0f64);
            for i in 0..n {
                let c = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
                let v = hg.eval(c as f32) as f64 * std::f64::consts::TAU * 2.0 / n as f64;
                mass += v;
                mean += v * c;
            }
            assert!((mass - 1.0).abs() < 2e-3, "g {g}: mass {mass}");
            assert!((mean - g as f64).abs() < 2e-3, "g {g}: mean cosine {mean}");
        }
    }

    #[test]
    fn samples_are_unit_and_weights_finite() {
        let d = Vec3A::new(0.3, -0.5, 0.8).normalize();
        for g in [-0.99f32, 0.0, 0.7, 0.99] {
            let hg = HenyeyGreenstein { g };
            for i in 0..64 {
                for j in 0..8 {
                    let u = Vec2::new(i as f32 / 64.0, j as f32 / 8.0);
                    let s = hg.sample(d, u);
                    assert!((s.wi.length() - 1.0).abs() < 1e-4);
                    assert!(s.pdf > 0.0 && s.pdf.is_finite() && s.weight.is_finite());
                    assert!((s.pdf - hg.pdf(d, s.wi)).abs() <= 2e-3 * s.pdf + 1e-5);
                }
            }
        }
    }
}
