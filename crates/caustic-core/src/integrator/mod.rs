//! Integrators: each computes the radiance arriving along a camera ray. One enum, one
//! module per method.

pub mod direct;
pub mod path;
pub mod photon;
pub mod whitted;

use crate::Color;
use crate::Result;
use crate::desc::IntegratorKind;
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::world::Scene;

/// Counters each worker keeps while tracing (summed for the summary at the end).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TraceStats {
    /// Rays traced: camera, bounce and shadow rays.
    pub rays: u64,
}

/// A ready-to-run integrator.
#[derive(Debug, Clone)]
pub enum Integrator {
    /// Whitted ray tracing.
    Whitted(whitted::Whitted),
    /// Monte Carlo path tracing.
    Path(path::PathTracer),
    /// Photon mapping with final gathering (the maps are built by [`Integrator::new`]).
    Photon(photon::PhotonMapper),
}

impl Integrator {
    /// The integrator of `kind` for `scene`, with the scene's settings.
    pub fn new(scene: &Scene, kind: IntegratorKind) -> Result<Integrator> {
        match kind {
            IntegratorKind::Whitted => Ok(Integrator::Whitted(whitted::Whitted {
                max_depth: scene.render.whitted.max_depth,
            })),
            IntegratorKind::Path => Ok(Integrator::Path(path::PathTracer::new(&scene.render.path))),
            IntegratorKind::Photon => Ok(Integrator::Photon(photon::PhotonMapper::new(
                scene,
                &scene.render.photon,
            ))),
        }
    }

    /// Radiance arriving at the camera along `ray`.
    #[inline]
    pub fn li(
        &self,
        scene: &Scene,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        match self {
            Integrator::Whitted(w) => w.li(scene, ray, sampler, stats),
            Integrator::Path(p) => p.li(scene, ray, sampler, stats),
            Integrator::Photon(p) => p.li(scene, ray, sampler, stats),
        }
    }
}
