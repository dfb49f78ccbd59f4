//! Monte Carlo path tracing (report: "Monte Carlo Ray Tracing", "Russian Roulette"),
//! unbiased: next-event estimation with `shadow_rays` light samples per vertex, combined
//! with BSDF sampling by multiple importance sampling (the power heuristic of the
//! count-weighted densities, Veach 1997 sec. 9.2), and Russian roulette on the path throughput after `rr_start` bounces (no depth cap unless
//! one is set).

use super::TraceStats;
use super::direct::{LightCandidate, light_pdf, power_heuristic, sample_light};
use crate::Color;
use crate::desc::PathSettings;
use crate::geometry::{Ray, spawn_ray};
use crate::material::Bsdf;
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::Vec3A;

/// Bounces after which Russian roulette kills at least 5 % of the paths at every bounce,
/// whatever their throughput: a path trapped between lossless surfaces (a box of perfect
/// mirrors, total internal reflection) ends with probability 1 though no depth is set.
const RR_CAP_DEPTH: u32 = 64;

/// The probability that a path of throughput `rr` (max channel of beta times the eta^2
/// scaling it lost, pbrt-v4's `beta * etaScale`) survives its `depth`-th bounce: pbrt-v4's
/// rule (Pharr, Jakob, Humphreys 2023, sec. 14.1.3), no roulette while `rr >= 1`, `rr`
/// otherwise; past [`RR_CAP_DEPTH`] bounces at most 0.95. Measured against a 0.95 cap at
/// every depth on cornell-spheres in bench/russian-roulette.md.
#[inline]
fn survival(rr: f32, depth: u32) -> f32 {
    if depth < RR_CAP_DEPTH {
        rr.min(1.0)
    } else {
        rr.min(0.95)
    }
}

/// The path tracer's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PathTracer {
    /// Optional maximum number of bounces.
    pub max_depth: Option<u32>,
    /// Bounces before Russian roulette starts.
    pub rr_start: u32,
    /// Light samples per vertex.
    pub shadow_rays: u32,
}

impl PathTracer {
    /// From the scene file's settings.
    pub fn new(settings: &PathSettings) -> Self {
        PathTracer {
            max_depth: settings.max_depth,
            rr_start: settings.rr_start,
            shadow_rays: settings.shadow_rays.max(1),
        }
    }

    /// Radiance arriving along a camera ray.
    pub fn li(
        &self,
        scene: &Scene,
        camera_ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        if scene.has_media() {
            return self.li_volumetric(scene, camera_ray, sampler, stats);
        }
        let mut l = Color::ZERO;
        let mut beta = Color::ONE;
        // Throughput without the eta^2 radiance scaling, for Russian roulette.
        let mut eta_scale = 1.0f32;
        let mut ray = *camera_ray;
        // The previous vertex: whether its BSDF sample was a delta, and its pdf.
        let mut prev_delta = true;
        let mut prev_pdf = 0.0f32;
        let mut prev_p = ray.origin;
        let mut prev_n = Vec3A::ZERO;
        let mut depth = 0u32;
        loop {
            stats.rays += 1;
            let Some(hit) = scene.intersect(&ray) else {
                l += beta * self.escaped(scene, ray.dir, prev_delta, prev_pdf);
                break;
            };
            let bsdf = scene.bsdf_at(&hit);
            if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
                beta *= transmittance;
            }

            // ---- emission found by the BSDF sample (weighted against light sampling)
            let le = scene.emitted(&hit);
            if le != Color::ZERO {
                l += beta
                    * le
                    * self.emission_weight(scene, prev_delta, prev_pdf, prev_p, prev_n, &hit);
            }
            if bsdf.is_black() {
                break;
            }
            if self.max_depth.is_some_and(|max| depth >= max) {
                break;
            }
            let wo = -ray.dir.normalize();

            // Every bounce draws the same sets of numbers, whatever its material, so that each
            // set keeps its meaning (and its stratification) from sample to sample.
            let [u_lobe, u_x, u_y, u_rr] = sampler.next_4d();

            // ---- next-event estimation
            if !bsdf.is_delta() {
                l += beta * self.direct_light(scene, &hit, wo, &bsdf, sampler, stats);
            } else {
                self.skip_light_samples(sampler);
            }

            // ---- continue the path by sampling the BSDF
            let u = glam::Vec2::new(u_x, u_y);
            let Some(bs) = hit.sample_bsdf(&bsdf, wo, u_lobe, u) else {
                break;
            };
            if bs.weight == Color::ZERO {
                break;
            }
            beta *= bs.weight;
            if bs.eta != 1.0 {
                eta_scale *= bs.eta * bs.eta;
            }
            prev_delta = bs.delta;
            prev_pdf = bs.pdf;
            prev_p = hit.p;
            prev_n = hit.ns;
            ray = spawn_ray(hit.p, hit.p_error, hit.n, bs.wi);
            depth += 1;

            if !self.roulette(&mut beta, eta_scale, depth, u_rr) {
                break;
            }
        }
        l
    }

    /// The MIS weight of emission found at `hit` by the previous vertex's BSDF (or phase)
    /// sample of density `prev_pdf`, taken at `prev_p` of shading normal `prev_n` (zero in a
    /// medium): against that vertex's
    /// `shadow_rays` light samples (Veach 1997, 9.2); 1 after a delta sample.
    #[inline]
    pub(super) fn emission_weight(
        &self,
        scene: &Scene,
        prev_delta: bool,
        prev_pdf: f32,
        prev_p: Vec3A,
        prev_n: Vec3A,
        hit: &SurfaceHit,
    ) -> f32 {
        if prev_delta {
            1.0
        } else {
            let p_light = light_pdf(scene, prev_p, prev_n, hit);
            power_heuristic(prev_pdf, self.shadow_rays as f32 * p_light)
        }
    }

    /// Radiance of a ray that left the scene along `dir` after a BSDF (or phase) sample of
    /// density `prev_pdf`: the background, and the environment map weighted against the
    /// previous vertex's light samples ([`Self::escaped_environment`]).
    #[inline]
    pub(super) fn escaped(
        &self,
        scene: &Scene,
        dir: Vec3A,
        prev_delta: bool,
        prev_pdf: f32,
    ) -> Color {
        if !scene.has_environment() {
            return scene.background;
        }
        scene.background + self.escaped_environment(scene, dir, prev_delta, prev_pdf)
    }

    /// The environment map's radiance along `dir` found by a BSDF (or phase) sample of
    /// density `prev_pdf`, weighted against that vertex's `shadow_rays` light samples,
    /// which find it too (1 after a delta sample, or for a camera ray).
    #[inline]
    pub(crate) fn escaped_environment(
        &self,
        scene: &Scene,
        dir: Vec3A,
        prev_delta: bool,
        prev_pdf: f32,
    ) -> Color {
        let le = scene.environment_radiance(dir);
        if prev_delta || le == Color::ZERO {
            return le;
        }
        let p_light = scene.environment_pdf(dir);
        le * power_heuristic(prev_pdf, self.shadow_rays as f32 * p_light)
    }

    /// Russian roulette after `rr_start` bounces: continue with probability q in (0, 1],
    /// weight 1/q. False when the path ends; otherwise `beta` is reweighted.
    #[inline]
    pub(super) fn roulette(&self, beta: &mut Color, eta_scale: f32, depth: u32, u_rr: f32) -> bool {
        if depth >= self.rr_start {
            let q = survival(beta.max_element() * eta_scale, depth);
            if q < 1.0 {
                if q <= 0.0 || u_rr >= q {
                    return false;
                }
                *beta /= q;
            }
        }
        true
    }

    /// Draws the numbers [`Self::direct_light`] would have, to keep later bounces aligned.
    #[inline]
    pub(super) fn skip_light_samples(&self, sampler: &mut Sampler) {
        for _ in 0..self.shadow_rays {
            sampler.next_4d();
        }
    }

    /// Light-sampled direct illumination at `hit`, MIS-weighted against BSDF sampling,
    /// averaged over `shadow_rays` samples.
    fn direct_light(
        &self,
        scene: &Scene,
        hit: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        self.direct_light_through(scene, hit, wo, bsdf, sampler, stats, |c, _| {
            (!scene.occluded(&c.shadow)).then_some(Color::ONE)
        })
    }

    /// [`Self::direct_light`] with each shadow ray's transmittance from `transmittance`
    /// (`None` or zero: blocked), which may draw numbers of its own from the sampler.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(super) fn direct_light_through(
        &self,
        scene: &Scene,
        hit: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
        mut transmittance: impl FnMut(&LightCandidate, &mut Sampler) -> Option<Color>,
    ) -> Color {
        let mut sum = Color::ZERO;
        for _ in 0..self.shadow_rays {
            let [u_light, u_x, u_y, _] = sampler.next_4d();
            let u = glam::Vec2::new(u_x, u_y);
            // A light behind the geometric surface is not seen through a mapped normal.
            let Some(c) =
                sample_light(scene, hit, wo, bsdf, u_light, u).filter(|c| hit.keeps_side(c.wi))
            else {
                continue;
            };
            stats.rays += 1;
            let Some(tr) = transmittance(&c, sampler).filter(|&tr| tr != Color::ZERO) else {
                continue;
            };
            sum += c.weighted(c.mis_weight(bsdf, wo, hit, self.shadow_rays)) * tr;
        }
        sum / self.shadow_rays as f32
    }
}
