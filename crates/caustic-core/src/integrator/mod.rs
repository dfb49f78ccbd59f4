//! Integrators: each computes the radiance arriving along a camera ray. One enum, one
//! module per method.

pub mod direct;
pub mod path;
pub mod photon;
pub mod sppm;
pub mod vcm;
mod volpath;
pub mod whitted;

use crate::Color;
use crate::Result;
use crate::desc::IntegratorKind;
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::world::Scene;
use std::sync::atomic::AtomicBool;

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
    /// Stochastic progressive photon mapping: renders by whole passes
    /// ([`crate::render::render_pass`] dispatches to [`sppm::Sppm::render_pass`]).
    Sppm(sppm::Sppm),
    /// Bidirectional path tracing or vertex connection and merging: renders by whole
    /// passes too ([`vcm::Vcm::render_pass`]).
    Vcm(vcm::Vcm),
}

impl Integrator {
    /// The integrator of `kind` for `scene`, with the scene's settings.
    pub fn new(scene: &Scene, kind: IntegratorKind) -> Result<Integrator> {
        let never = AtomicBool::new(false);
        Ok(Integrator::new_until(scene, kind, &never)?
            .expect("an integrator that is never stopped is made"))
    }

    /// [`Integrator::new`], abandoned (`Ok(None)`) when `stop` becomes true while its
    /// preparation (the photon pass) runs, as a render pass is ([`crate::render::render_pass`]).
    pub fn new_until(
        scene: &Scene,
        kind: IntegratorKind,
        stop: &AtomicBool,
    ) -> Result<Option<Integrator>> {
        match kind {
            IntegratorKind::Whitted => Ok(Some(Integrator::Whitted(whitted::Whitted {
                max_depth: scene.render.whitted.max_depth,
            }))),
            IntegratorKind::Path => Ok(Some(Integrator::Path(path::PathTracer::new(
                &scene.render.path,
            )))),
            IntegratorKind::Photon => {
                Ok(
                    photon::PhotonMapper::new_until(scene, &scene.render.photon, stop)
                        .map(Integrator::Photon),
                )
            }
            IntegratorKind::Sppm => Ok(Some(Integrator::Sppm(sppm::Sppm::new(
                scene,
                &scene.render.sppm,
            )))),
            IntegratorKind::Bdpt | IntegratorKind::Vcm => Ok(Some(Integrator::Vcm(vcm::Vcm::new(
                scene,
                &scene.render.vcm,
                kind == IntegratorKind::Vcm,
            )))),
        }
    }

    /// The passes of a render of `spp` samples per pixel over `pixels` pixels: the render
    /// loop's [`crate::render::pass_schedule`], or one pass per SPPM pass (each takes one
    /// sample per pixel, and its photons).
    pub fn passes(&self, spp: u32, pixels: u64) -> crate::render::PassSchedule {
        match self {
            Integrator::Sppm(_) | Integrator::Vcm(_) => crate::render::pass_schedule_capped(spp, 1),
            _ => crate::render::pass_schedule(spp, pixels),
        }
    }

    /// Radiance arriving at the camera along `ray`; for SPPM only the part that needs no
    /// photons ([`sppm::Sppm::li`]).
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
            Integrator::Sppm(s) => s.li(scene, ray, sampler, stats),
            Integrator::Vcm(v) => v.li(scene, ray, sampler, stats),
        }
    }
}
