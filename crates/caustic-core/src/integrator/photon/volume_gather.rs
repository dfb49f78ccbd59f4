//! What a camera ray or a final-gather ray gathers on its way through a medium (Jensen &
//! Christensen 1998, sec. 4): the transmittance of the piece, direct in-scattering by
//! light sampling at points drawn along it, and the light of the photons (the volume
//! map's photons have all bounced or scattered before: direct in-scattering is never
//! counted twice), by the beam estimate or by ray marching
//! ([`crate::desc::VolumeEstimate`]; see [`super::volume`]).
//!
//! A camera ray takes the volume map's photons but those of caustic paths, and the volume
//! caustic map's (light, specular+, medium: the cone under a glass ball); a gather ray
//! takes the whole volume map, as its surface end takes the whole global map.

use super::PhotonMapper;
use super::delta_walk::WalkRng;
use super::kdtree::KnnHeap;
use super::volume::VolumePhotons;
use crate::Color;
use crate::desc::VolumeEstimate;
use crate::geometry::Ray;
use crate::integrator::TraceStats;
use crate::integrator::direct::sample_light_from_medium;
use crate::medium::{FreeFlight, Homogeneous, Medium};
use crate::world::Scene;
use glam::{Vec2, Vec3A};

/// Which ray a piece of ray in a medium belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum VolumeRay {
    /// A camera ray (or one that follows delta bounces from the camera).
    Camera,
    /// A final-gather ray or a secondary bounce.
    Gather,
}

/// March steps per piece of ray, at most (a step is lengthened to keep to it).
const MAX_MARCH_STEPS: f32 = 4096.0;

impl PhotonMapper {
    /// The radiance that the piece `(0, t_end)` of `ray` in medium `m` sends to the ray's
    /// origin, and the piece's transmittance. `heap` is the march's scratch (made on first
    /// use).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn medium_segment<R: WalkRng>(
        &self,
        scene: &Scene,
        ray: &Ray,
        t_end: f32,
        m: u32,
        kind: VolumeRay,
        heap: &mut Option<KnnHeap>,
        rng: &mut R,
        stats: &mut TraceStats,
    ) -> (Color, Color) {
        let medium = &scene.media[m as usize];
        let maps = self.maps();
        let mut l = Color::ZERO;

        // ---- direct in-scattering: light samples at points drawn along the piece
        let n = match kind {
            VolumeRay::Camera => self.settings.shadow_rays.max(1),
            VolumeRay::Gather => 1,
        };
        for _ in 0..n {
            let [u_channel, u_t, u_light, ux] = rng.next_4d();
            let uy = rng.next_1d();
            let Some((t, weight)) = sample_distance(medium, ray, t_end, u_channel, u_t, rng) else {
                continue;
            };
            let p = ray.at(t);
            let w = ray.dir.normalize();
            let u = Vec2::new(ux, uy);
            l += weight * direct_in_scattering(scene, p, w, m, u_light, u, rng, stats) / n as f32;
        }

        // ---- the photons
        let caustic_apart = !maps.volume_caustic.is_empty();
        let volume = match kind {
            VolumeRay::Camera if caustic_apart => VolumePhotons::NotCausticPaths,
            _ => VolumePhotons::All,
        };
        let sources = [
            (&maps.volume, volume),
            (&maps.volume_caustic, VolumePhotons::All),
        ];
        // A gather ray's light from the volume caustic map is in the volume map already.
        let sources = match kind {
            VolumeRay::Camera => &sources[..],
            VolumeRay::Gather => &sources[..1],
        };
        let next = &mut || rng.next_1d();
        match self.settings.volume.estimate {
            VolumeEstimate::Beam => {
                for &(map, which) in sources {
                    l += map.beam(&scene.media, ray, t_end, m, which, next);
                }
            }
            VolumeEstimate::March => {
                let k = self.settings.volume.k.max(1) as usize;
                let heap = heap.get_or_insert_with(|| KnnHeap::new(k));
                let radius = maps.volume.max_radius.max(maps.volume_caustic.max_radius);
                let step = self.settings.volume.step.unwrap_or(radius * 0.5);
                // A piece that leaves the scene is marched to the scene's far side.
                let far = scene.stats().bounds.diagonal_length();
                let len = ray.dir.length();
                let w = ray.dir / len;
                let s_end = (t_end * len).min(ray.origin.distance(scene_center(scene)) + far);
                let step = step.max(s_end / MAX_MARCH_STEPS);
                let mut s = step * next();
                let (mut prev, mut tr) = (0.0f32, Color::ONE);
                while s < s_end {
                    tr *= medium.transmittance(&Ray::new(ray.origin + w * prev, w), s - prev, next);
                    if tr == Color::ZERO {
                        break;
                    }
                    let p = ray.origin + w * s;
                    for &(map, which) in sources {
                        l += tr * map.source(&scene.media, heap, p, w, m, which) * step;
                    }
                    prev = s;
                    s += step;
                }
            }
        }
        (l, medium.transmittance(ray, t_end, next))
    }
}

fn scene_center(scene: &Scene) -> Vec3A {
    let b = scene.stats().bounds;
    (b.min + b.max) * 0.5
}

/// A point of the piece `(0, t_end)` of `ray` at which to sample direct in-scattering,
/// and its weight `T(t) sigma_s / p(t)` (per unit length of the distance measure), or
/// `None`. A homogeneous medium draws it from the exponential of one channel truncated to
/// the piece, weighted by the mean of the three channels' densities (so that every sample
/// lands in the piece, however thin the fog); other media take a free flight (a flight that
/// passes the piece gives nothing).
fn sample_distance<R: WalkRng>(
    medium: &Medium,
    ray: &Ray,
    t_end: f32,
    u_channel: f32,
    u: f32,
    rng: &mut R,
) -> Option<(f32, Color)> {
    match medium {
        Medium::Homogeneous(h) => truncated_exponential(h, ray, t_end, u_channel, u),
        _ => match medium.sample_free_flight(ray, t_end, &mut || rng.next_1d()) {
            FreeFlight::Scatter { t, weight } => Some((t, weight)),
            FreeFlight::Pass { .. } => None,
        },
    }
}

/// [`sample_distance`] in a homogeneous medium.
fn truncated_exponential(
    h: &Homogeneous,
    ray: &Ray,
    t_end: f32,
    u_channel: f32,
    u: f32,
) -> Option<(f32, Color)> {
    if h.sigma_s == Color::ZERO {
        return None;
    }
    let len = ray.dir.length();
    let s_max = t_end * len;
    let st = h.sigma_t().to_array();
    // Each channel's density of the distance s (an exponential cut at s_max; uniform for a
    // clear channel over a finite piece).
    let density = |sigma: f32, s: f32| -> f32 {
        if sigma * s_max < 1e-4 {
            if s_max.is_finite() { 1.0 / s_max } else { 0.0 }
        } else {
            sigma * (-sigma * s).exp() / -(-sigma * s_max).exp_m1()
        }
    };
    let hero = ((u_channel * 3.0) as usize).min(2);
    let sigma = st[hero];
    let s = if sigma * s_max < 1e-4 {
        if !s_max.is_finite() {
            return None;
        }
        u * s_max
    } else {
        // Inverse of the truncated cdf (1 - e^{-sigma s}) / (1 - e^{-sigma s_max}).
        -(u * (-sigma * s_max).exp_m1()).ln_1p() / sigma
    };
    let s = s.min(s_max * (1.0 - f32::EPSILON));
    let pdf = (density(st[0], s) + density(st[1], s) + density(st[2], s)) / 3.0;
    if !(pdf > 0.0 && pdf.is_finite()) {
        return None;
    }
    let tr = Color::new((-st[0] * s).exp(), (-st[1] * s).exp(), (-st[2] * s).exp());
    Some((s / len, h.sigma_s * tr / pdf))
}

/// Light-sampled radiance arriving at the point `p` of medium `m` and scattered by its
/// phase function towards `-w` (`w` the unit direction the ray travels): one light
/// sample, its shadow ray carrying the transmittance of the media it crosses. Camera and
/// gather rays never sample the phase function, so there is nothing to weight against.
#[allow(clippy::too_many_arguments)]
fn direct_in_scattering<R: WalkRng>(
    scene: &Scene,
    p: Vec3A,
    w: Vec3A,
    m: u32,
    u_light: f32,
    u: Vec2,
    rng: &mut R,
    stats: &mut TraceStats,
) -> Color {
    let Some(ls) = sample_light_from_medium(scene, p, u_light, u) else {
        return Color::ZERO;
    };
    let f = scene.media[m as usize].phase().p(-ls.wi, -w);
    if f.is_nan() || f <= 0.0 {
        return Color::ZERO;
    }
    stats.rays += 1;
    let tr = scene.transmittance(&ls.shadow, Some(m), &mut || rng.next_1d());
    ls.le * tr * (f / ls.pdf)
}
