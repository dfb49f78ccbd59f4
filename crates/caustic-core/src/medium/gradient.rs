//! A procedural heterogeneous medium: density varying linearly through space, clamped to
//! [0, 1], times constant coefficients. It exercises the machinery a density grid needs
//! (null collisions against a majorant) with answers known in closed form along a ray.
//!
//! Free flights are sampled by delta tracking (Woodcock et al. 1965) against the scalar
//! majorant mu = max channel of sigma_t (density <= 1). At each tentative collision the
//! event (absorption, scattering or a null collision) is chosen with the probabilities of
//! the mean coefficients over channels, mean(sigma_x) / mu, which sum to one, and the
//! throughput is weighted by sigma_x / mean(sigma_x) per channel: spectral tracking (Kutz
//! et al. 2017), unbiased in every channel and exactly analog delta tracking for a grey
//! medium. Transmittance is estimated by ratio tracking (Novák et al. 2014): the product
//! of 1 - sigma_t / mu over the tentative collisions. Tracking runs only over the part of
//! the ray where the density is positive (the linear density's zero is found exactly), so
//! rays that leave into empty space end.

use super::FreeFlight;
use super::phase::HenyeyGreenstein;
use super::tracking::{Ratio, Spectral, Steps};
use crate::Color;
use crate::geometry::Ray;
use glam::Vec3A;

/// Coefficients at density 1 and a density `base + slope . x` clamped to [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gradient {
    /// Absorption coefficient per unit length where the density is 1.
    pub sigma_a: Color,
    /// Scattering coefficient per unit length where the density is 1.
    pub sigma_s: Color,
    /// The phase function.
    pub phase: HenyeyGreenstein,
    /// The density at the origin (before clamping).
    pub base: f32,
    /// The density's gradient.
    pub slope: Vec3A,
}

impl Gradient {
    /// The density at `p`, in [0, 1].
    #[inline]
    pub fn density(&self, p: Vec3A) -> f32 {
        (self.base + self.slope.dot(p)).clamp(0.0, 1.0)
    }

    /// The scalar majorant: sigma_t's largest channel (the density is at most 1).
    #[inline]
    fn mu(&self) -> f32 {
        (self.sigma_a + self.sigma_s).max_element()
    }

    /// The unit direction of `ray`, its length scale, and the distances `[lo, hi]` within
    /// `(0, t_max)` (as lengths) where the density is positive; `None` if nowhere.
    #[inline]
    fn support(&self, ray: &Ray, t_max: f32) -> Option<(Vec3A, f32, f32, f32)> {
        let len = ray.dir.length();
        let d = ray.dir / len;
        let s_max = t_max * len;
        // Along the ray the unclamped density is a + b s.
        let (a, b) = (self.base + self.slope.dot(ray.origin), self.slope.dot(d));
        let (lo, hi) = if b > 0.0 {
            ((-a / b).max(0.0), s_max)
        } else if b < 0.0 {
            (0.0, (-a / b).min(s_max))
        } else if a > 0.0 {
            (0.0, s_max)
        } else {
            return None;
        };
        (lo < hi).then_some((d, len, lo, hi))
    }

    /// Ratio tracking over the ray's parameters `(0, t_max)`.
    pub fn transmittance(&self, ray: &Ray, t_max: f32, rng: &mut impl FnMut() -> f32) -> Color {
        let mu = self.mu();
        let Some((d, _, lo, hi)) = self.support(ray, t_max).filter(|_| mu > 0.0) else {
            return Color::ONE;
        };
        let mut ratio = Ratio::new(self.sigma_a + self.sigma_s);
        let stopped = Steps::default().segment(lo, hi, mu, rng, |s, _| {
            ratio.collide(self.density(ray.origin + d * s), mu)
        });
        ratio.transmittance(stopped.is_some())
    }

    /// A free flight over `(0, t_max)` by delta (spectral) tracking.
    pub fn sample_free_flight(
        &self,
        ray: &Ray,
        t_max: f32,
        rng: &mut impl FnMut() -> f32,
    ) -> FreeFlight {
        let mu = self.mu();
        let Some((d, len, lo, hi)) = self.support(ray, t_max).filter(|_| mu > 0.0) else {
            return FreeFlight::Pass { weight: Color::ONE };
        };
        let mut spectral = Spectral::new(self.sigma_a, self.sigma_s);
        let stopped = Steps::default().segment(lo, hi, mu, rng, |s, rng| {
            spectral.collide(self.density(ray.origin + d * s), mu, rng())
        });
        spectral.flight(stopped.map(|s| s / len))
    }
}
