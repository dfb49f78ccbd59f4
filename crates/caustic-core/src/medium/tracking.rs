//! Null-collision tracking, shared by the heterogeneous media ([`super::Gradient`],
//! [`super::Grid`]): each walks its ray in segments of constant scalar majorant mu and asks
//! [`Steps::segment`] for the tentative collisions in each, exponential steps at rate mu
//! (Woodcock et al. 1965). What a tentative collision does is the estimator's:
//! - [`Ratio`]: ratio tracking (Novák et al. 2014), the transmittance as the product of
//!   1 - sigma_t / mu over the collisions;
//! - [`Spectral`]: delta tracking with spectral-tracking weights (Kutz et al. 2017): the
//!   event (absorption, scattering or a null collision) chosen with the probabilities of
//!   the mean coefficients over channels, mean(sigma_x) / mu, which sum to one, and the
//!   throughput weighted by sigma_x / mean(sigma_x) per channel; unbiased in every channel
//!   and exactly analog delta tracking for a grey medium.
//!
//! The exponential is memoryless, so each segment's steps start afresh at its beginning.

use super::FreeFlight;
use crate::Color;

/// Tentative collisions one ray may take before it is given up (absorbed, or opaque); far
/// more than a medium whose majorant fits it comes near (a safeguard against hanging only).
const MAX_STEPS: u32 = 1 << 20;

/// The mean of a colour's channels.
#[inline]
fn mean(c: Color) -> f32 {
    c.element_sum() / 3.0
}

/// The tentative collisions of one ray, segment after segment.
#[derive(Debug, Default)]
pub struct Steps {
    taken: u32,
}

impl Steps {
    /// Exponential steps at majorant `mu` (> 0) over lengths `[s0, s1)`, calling
    /// `collide(s, rng)` at each; the length where `collide` (returning false) or the step
    /// budget stopped them, or `None` when they passed `s1`.
    #[inline]
    pub fn segment<R: FnMut() -> f32>(
        &mut self,
        s0: f32,
        s1: f32,
        mu: f32,
        rng: &mut R,
        mut collide: impl FnMut(f32, &mut R) -> bool,
    ) -> Option<f32> {
        let mut s = s0;
        loop {
            s += -(1.0 - rng()).ln() / mu;
            if s >= s1 {
                return None;
            }
            self.taken += 1;
            if !collide(s, rng) || self.taken >= MAX_STEPS {
                return Some(s);
            }
        }
    }
}

/// Ratio tracking's running transmittance.
#[derive(Debug)]
pub struct Ratio {
    sigma_t: Color,
    tr: Color,
}

impl Ratio {
    /// For a medium of extinction `sigma_t` where the density is 1.
    pub fn new(sigma_t: Color) -> Self {
        Ratio {
            sigma_t,
            tr: Color::ONE,
        }
    }

    /// A tentative collision at density `rho` under majorant `mu`; false once nothing is
    /// left to carry on for.
    #[inline]
    pub fn collide(&mut self, rho: f32, mu: f32) -> bool {
        self.tr *= Color::ONE - self.sigma_t * (rho / mu);
        self.tr.max_element() > 0.0
    }

    /// The estimate: zero if tracking stopped before the end.
    pub fn transmittance(&self, stopped: bool) -> Color {
        if stopped { Color::ZERO } else { self.tr }
    }
}

/// Delta tracking's running weight and outcome.
#[derive(Debug)]
pub struct Spectral {
    sigma_a: Color,
    sigma_s: Color,
    weight: Color,
    scattered: Option<Color>,
}

impl Spectral {
    /// For a medium of coefficients `sigma_a`, `sigma_s` where the density is 1.
    pub fn new(sigma_a: Color, sigma_s: Color) -> Self {
        Spectral {
            sigma_a,
            sigma_s,
            weight: Color::ONE,
            scattered: None,
        }
    }

    /// A tentative collision at density `rho` under majorant `mu`, the event chosen by `u`
    /// in [0, 1): false when the flight ends there (scattered or absorbed).
    #[inline]
    pub fn collide(&mut self, rho: f32, mu: f32, u: f32) -> bool {
        let (sa, ss) = (self.sigma_a * rho, self.sigma_s * rho);
        let sn = Color::splat(mu) - sa - ss;
        // The three means add up to mu.
        let u = u * mu;
        if u < mean(sa) {
            return false;
        }
        if u < mean(sa) + mean(ss) {
            self.scattered = Some(self.weight * ss / mean(ss));
            return false;
        }
        let mn = mean(sn);
        if mn <= 0.0 {
            return false;
        }
        self.weight *= sn / mn;
        true
    }

    /// The flight, given the ray parameter where tracking stopped (`None`: it passed the
    /// end). A stop without scattering is an absorption: the path ends there.
    pub fn flight(&self, stopped: Option<f32>) -> FreeFlight {
        match (stopped, self.scattered) {
            (None, _) => FreeFlight::Pass {
                weight: self.weight,
            },
            (Some(t), Some(weight)) => FreeFlight::Scatter { t, weight },
            (Some(t), None) => FreeFlight::Scatter {
                t,
                weight: Color::ZERO,
            },
        }
    }
}
