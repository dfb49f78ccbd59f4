//! Participating media (pbrt-v4 ch. 11 and 14): what fills the space between surfaces.
//!
//! A medium lives inside a closed object, named by the object's material
//! ([`crate::material::Material::medium`]), or fills everything outside the objects (the
//! scene's medium, which the camera starts in). One enum, dispatched by `match` in the
//! integrators' loops; each variant answers three questions along a ray segment: where a
//! free flight ends ([`Medium::sample_free_flight`]), how much light gets through
//! ([`Medium::transmittance`]) and how it scatters ([`Medium::phase`]). Heterogeneous
//! media ([`Grid`], a density grid, and the procedural [`Gradient`]) sample their flights by
//! delta tracking against a majorant (Woodcock et al. 1965) and estimate transmittance by
//! ratio tracking (Novák et al. 2014) behind the same three calls.

pub mod gradient;
pub mod grid;
pub mod homogeneous;
pub mod phase;
mod tracking;

pub use gradient::Gradient;
pub use grid::{DensityGrid, Grid};
pub use homogeneous::Homogeneous;
pub use phase::{HenyeyGreenstein, PhaseSample};

use crate::Color;
use crate::geometry::Ray;

/// What a free flight along a ray segment found. The path throughput multiplies by
/// `weight`: the transmittance (and at a collision sigma_s) over the flight's density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FreeFlight {
    /// A scattering collision at ray parameter `t`.
    Scatter {
        /// Where, as a parameter of the ray.
        t: f32,
        /// T(t) sigma_s / p(t), per channel (zero for a purely absorbing medium).
        weight: Color,
    },
    /// The flight reached the segment's end.
    Pass {
        /// T(t_max) / P(pass), per channel.
        weight: Color,
    },
}

/// A participating medium.
#[derive(Debug, Clone, PartialEq)]
pub enum Medium {
    /// Constant coefficients.
    Homogeneous(Homogeneous),
    /// A procedural heterogeneous medium (a linear density), built in code: no scene file
    /// names it yet. It is tracked as a density grid would be.
    Gradient(Gradient),
    /// Densities from a grid of voxels.
    Grid(Grid),
}

impl Medium {
    /// Samples where a flight along `ray` over parameters `(0, t_max)` first scatters, or
    /// that it passes (`t_max` may be infinite). `rng` gives uniform numbers in [0, 1).
    #[inline]
    pub fn sample_free_flight(
        &self,
        ray: &Ray,
        t_max: f32,
        rng: &mut impl FnMut() -> f32,
    ) -> FreeFlight {
        match self {
            Medium::Homogeneous(h) => {
                let u_channel = rng();
                let u = rng();
                h.sample_free_flight(ray, t_max, u_channel, u)
            }
            Medium::Gradient(g) => g.sample_free_flight(ray, t_max, rng),
            Medium::Grid(g) => g.sample_free_flight(ray, t_max, rng),
        }
    }

    /// The transmittance of `ray` over parameters `(0, t_max)`: exact for a homogeneous
    /// medium; an unbiased estimate (drawing from `rng`) for one that is not.
    #[inline]
    pub fn transmittance(&self, ray: &Ray, t_max: f32, rng: &mut impl FnMut() -> f32) -> Color {
        match self {
            Medium::Homogeneous(h) => h.transmittance(ray, t_max),
            Medium::Gradient(g) => g.transmittance(ray, t_max, rng),
            Medium::Grid(g) => g.transmittance(ray, t_max, rng),
        }
    }

    /// The phase function (at every point, for the media there are now).
    #[inline]
    pub fn phase(&self) -> HenyeyGreenstein {
        match self {
            Medium::Homogeneous(h) => h.phase,
            Medium::Gradient(g) => g.phase,
            Medium::Grid(g) => g.phase,
        }
    }

    /// A bound on sigma_t over the whole medium, per channel (the majorant of delta
    /// tracking; sigma_t itself for a homogeneous medium).
    pub fn majorant(&self) -> Color {
        match self {
            Medium::Homogeneous(h) => h.sigma_t(),
            Medium::Gradient(g) => g.sigma_a + g.sigma_s,
            Medium::Grid(g) => g.majorant(),
        }
    }
}
