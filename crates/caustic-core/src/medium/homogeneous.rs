//! A homogeneous medium: constant absorption and scattering coefficients.
//!
//! Free flights are sampled exactly (the exponential distribution: what delta tracking,
//! Woodcock et al. 1965, does when the majorant equals sigma_t, every tentative collision
//! being real). Chromatic coefficients use single-channel ("hero") sampling: a channel is
//! chosen uniformly for each flight and the distance drawn from its exponential, and the
//! sample is weighted by the mean of the three channels' densities, the one-sample balance
//! heuristic over channels (spectral MIS, as pbrt-v4 sec. 14.2.2 and Mitsuba 3's volpath
//! do). Each channel's weight is then at most 3 and no channel is ever left unsampled.

use super::FreeFlight;
use super::phase::HenyeyGreenstein;
use crate::Color;
use crate::geometry::Ray;

/// Constant coefficients per unit length and a Henyey-Greenstein phase function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homogeneous {
    /// Absorption coefficient per unit length, >= 0 per channel.
    pub sigma_a: Color,
    /// Scattering coefficient per unit length, >= 0 per channel.
    pub sigma_s: Color,
    /// The phase function.
    pub phase: HenyeyGreenstein,
}

/// exp(-sigma s), with 0 * infinity taken as 0 (a clear channel over an unbounded ray).
#[inline]
fn exp_neg(sigma: f32, s: f32) -> f32 {
    if sigma == 0.0 {
        1.0
    } else {
        (-sigma * s).exp()
    }
}

impl Homogeneous {
    /// From absorption and scattering coefficients and the asymmetry `g`.
    pub fn new(sigma_a: Color, sigma_s: Color, g: f32) -> Self {
        Homogeneous {
            sigma_a,
            sigma_s,
            phase: HenyeyGreenstein { g },
        }
    }

    /// From the single-scattering albedo (in [0, 1]) and the mean free path (> 0, per
    /// channel), as artists give them: sigma_t = 1 / mean_free_path, sigma_s = albedo
    /// sigma_t, sigma_a = sigma_t - sigma_s.
    pub fn from_albedo(albedo: Color, mean_free_path: Color, g: f32) -> Self {
        let sigma_t = Color::ONE / mean_free_path;
        let sigma_s = albedo * sigma_t;
        Homogeneous::new(sigma_t - sigma_s, sigma_s, g)
    }

    /// The extinction coefficient sigma_a + sigma_s.
    #[inline]
    pub fn sigma_t(&self) -> Color {
        self.sigma_a + self.sigma_s
    }

    /// exp(-sigma_t d) over the ray's parameters `(0, t_max)` (d = t_max |dir|).
    #[inline]
    pub fn transmittance(&self, ray: &Ray, t_max: f32) -> Color {
        let s = t_max * ray.dir.length();
        let st = self.sigma_t();
        Color::new(exp_neg(st.r(), s), exp_neg(st.g(), s), exp_neg(st.b(), s))
    }

    /// A free flight over `(0, t_max)` from `u_channel` (the hero channel) and `u` (the
    /// distance), both in [0, 1).
    #[inline]
    pub fn sample_free_flight(&self, ray: &Ray, t_max: f32, u_channel: f32, u: f32) -> FreeFlight {
        let len = ray.dir.length();
        let s_max = t_max * len;
        let st = self.sigma_t().to_array();
        let hero = ((u_channel * 3.0) as usize).min(2);
        let s = if st[hero] > 0.0 {
            -(1.0 - u).ln() / st[hero]
        } else {
            f32::INFINITY
        };
        // Densities relative to the clearest channel's, so that nothing underflows: the
        // hero channel's term is at least sigma_hero e^-17 (u < 1 - 2^-24).
        let m = st[0].min(st[1]).min(st[2]);
        let rel = |s: f32| st.map(|x| exp_neg(x - m, s));
        if s < s_max {
            let e = rel(s);
            let mean = (st[0] * e[0] + st[1] * e[1] + st[2] * e[2]) / 3.0;
            let weight = if mean > 0.0 {
                self.sigma_s * Color::from(e) / mean
            } else {
                Color::ZERO
            };
            FreeFlight::Scatter { t: s / len, weight }
        } else {
            let e = rel(s_max);
            let mean = (e[0] + e[1] + e[2]) / 3.0;
            let weight = if mean > 0.0 {
                Color::from(e) / mean
            } else {
                Color::ZERO
            };
            FreeFlight::Pass { weight }
        }
    }
}
