//! The emission pass: photons leave the lights and are traced through the scene with
//! Russian roulette by material (report: "Photon mapping"; Jensen 1996).
//!
//! - Each light, and the scene's background radiance ([`Environment`]), gets a share of the
//!   global photons in proportion to its power (at least one if it has any), and each of
//!   its `n` photons carries exactly `power / n`: the powers of the emitted photons add up
//!   to the emitted power. A photon of an emission-textured triangle carries that times
//!   the texture at its starting point over the triangle's mean
//!   ([`Scene::emission_scale`]): the same in expectation, distributed as the texture.
//! - Photon `j` of light `l` draws its numbers from a [`Sampler`] keyed by (seed, map, `l`,
//!   `j`): the point on the light and the direction are one 4-D Owen-scrambled Sobol point,
//!   stratified over the light's photons, and each bounce takes the next 4-D set. Nothing
//!   depends on threads; chunks of photons are traced in parallel and concatenated in order.
//! - At a hit the BSDF is sampled in importance transport ([`TransportMode::Importance`]):
//!   the adjoint BSDF f*(wo, wi) = f(wi, wo), with Veach's shading-normal correction and
//!   without the `1/eta^2` that refraction takes in radiance (Veach 1997, ch. 3 and
//!   sec. 5.3). Sampling the radiance BSDF with the photon's arrival as its outgoing
//!   direction and undoing only `eta^2` converged to another image than the path tracer's
//!   with rough glass (not reciprocal) and smooth-shaded meshes. The photon goes on with
//!   probability `q = min(1, max channel of f* cos / pdf)` and its power is multiplied by
//!   `(f* cos / pdf) / q`, so the expected power is unchanged (for a grey surface the power
//!   itself is unchanged).
//! - A photon is stored with its flux times `|wi.ns| / |wi.ng|` ([`stored_power`]): the
//!   estimates divide by geometric area, the path tracer's cosines are about the shading
//!   normal (1 where the two normals agree).
//! - Global photons of the lights are stored at every non-delta hit but the first (direct
//!   light is computed with shadow rays); the first non-delta hit gets a *direct* photon,
//!   and, when asked for, the surfaces behind the first hit along the same light ray get
//!   *shadow* photons (the visibility map, for drawing and for skipping shadow rays).
//!   A global photon that reached its surface by specular bounces only (light, specular+,
//!   here) is flagged ([`Photon::is_caustic_path`]): the caustic map holds that light too.
//! - Photons of the environment are stored at every non-delta hit, the first included:
//!   no light sample sees the background, so a gather point's direct light from it comes
//!   from the global map, as its indirect light does. They are not aimed at specular
//!   objects: the background's caustics are found by the gather rays that leave the scene
//!   through a specular chain, as the path tracer finds them.
//! - Caustic photons are aimed at specular objects through [`ProjectionMap`]s and stored at
//!   the first non-delta hit after one or more delta bounces (light, specular+, diffuse),
//!   then end there; a caustic photon whose first hit is not specular is dropped.

use super::projection::ProjectionMap;
use super::store::{Photon, PhotonKind};
use super::volume::VolumePhoton;
use crate::Color;
use crate::geometry::Frame;
use crate::geometry::{Ray, spawn_ray};
use crate::light::{Light, power_weight, power_weights};
use crate::material::{Bsdf, TransportMode};
use crate::medium::FreeFlight;
use crate::sampling::{Sampler, mix64, uniform_disk, uniform_sphere};
use crate::world::Scene;
use glam::{Vec2, Vec3A};
use rayon::prelude::*;
use std::f32::consts::PI;
use std::sync::atomic::{AtomicBool, Ordering};

/// Bounces after which a photon is dropped (only a closed box of perfect mirrors gets here).
const MAX_BOUNCES: u32 = 64;
/// Scatterings in media and boundary crossings after which a photon is dropped (an
/// albedo-1 medium many mean free paths deep takes thousands).
const MAX_EVENTS: u32 = 1 << 16;
/// Shadow photons stored behind the first hit of a light ray, at most.
const MAX_SHADOW_PHOTONS: u32 = 8;
/// Photons traced per parallel task.
const CHUNK: u64 = 2048;
/// Keys that separate the random streams of the two emission passes.
const GLOBAL_KEY: u64 = 0x9e6c_63d0_676a_9a99;
const CAUSTIC_KEY: u64 = 0x3c79_ac49_2ba7_b653;

/// What the emission pass produced.
#[derive(Debug, Clone, Default)]
pub struct Emitted {
    /// Global photons (after at least one bounce).
    pub global: Vec<Photon>,
    /// Caustic photons (light, specular+, diffuse).
    pub caustic: Vec<Photon>,
    /// Direct and shadow photons.
    pub visibility: Vec<Photon>,
    /// Photons where global photons scattered in a medium after a bounce or a scattering
    /// (the first scattering of a light's photon is direct light: not stored).
    pub volume: Vec<VolumePhoton>,
    /// Photons where caustic photons first scattered in a medium after one or more
    /// specular bounces (light, specular+, medium).
    pub volume_caustic: Vec<VolumePhoton>,
    /// Photons emitted for the global map, per light, then (last, when the background is
    /// not black) by the environment.
    pub global_emitted: Vec<u64>,
    /// Photons emitted for the caustic map, per light.
    pub caustic_emitted: Vec<u64>,
    /// For each light, the share of its power aimed at specular objects.
    pub caustic_fraction: Vec<f64>,
}

/// Power (W per channel) that one photon of light `light` carries when `n` are emitted.
pub fn photon_power(light: &Light, n: u64) -> Color {
    if n == 0 {
        Color::ZERO
    } else {
        light.power() / n as f32
    }
}

/// The scene's constant background radiance as a photon source (pbrt's infinite light,
/// Jensen 2001): radiance arriving from every direction, emitted inwards across discs that
/// cover a ball about the scene's geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Radiance of the background.
    pub radiance: Color,
    /// Centre of the ball.
    pub center: Vec3A,
    /// Radius of the ball: every point of the geometry is inside.
    pub radius: f32,
}

impl Environment {
    /// The environment of `scene`; `None` when its background is black or it is empty.
    pub fn of(scene: &Scene) -> Option<Environment> {
        let bounds = scene.accel().bounds();
        if scene.background == Color::ZERO || bounds.is_empty() {
            return None;
        }
        let center = (bounds.min + bounds.max) * 0.5;
        // A margin keeps the photons' starting points outside the geometry's box.
        let radius = 0.5 * bounds.diagonal_length() * 1.01 + 1e-6 * center.abs().max_element();
        Some(Environment {
            radiance: scene.background,
            center,
            radius,
        })
    }

    /// Power entering the ball: radiance times the disc's area (pi R^2) times the sphere
    /// of directions (4 pi).
    pub fn power(&self) -> Color {
        self.radiance * (4.0 * PI * PI * self.radius * self.radius)
    }

    /// A photon's ray from `u` in `[0, 1)^4`: a uniform direction of arrival, and a
    /// uniform point of the disc across it, outside the ball on the side the light comes
    /// from. Every line through the ball is equally likely (area times solid angle), as
    /// constant radiance has it.
    pub fn sample(&self, u: [f32; 4]) -> Ray {
        let towards_light = uniform_sphere(Vec2::new(u[0], u[1]));
        let d = uniform_disk(Vec2::new(u[2], u[3])) * self.radius;
        let frame = Frame::from_normal(towards_light);
        let origin =
            self.center + towards_light * self.radius + frame.to_world(Vec3A::new(d.x, d.y, 0.0));
        Ray::new(origin, -towards_light)
    }
}

/// Emission weights (mean power over the channels) of the lights, then of the environment
/// if there is one.
fn emitter_weights(scene: &Scene, env: Option<&Environment>) -> Vec<f64> {
    let mut w = power_weights(&scene.lights);
    if let Some(e) = env {
        w.push(power_weight(e.power()));
    }
    w
}

/// Splits `n` among weights in proportion (largest remainder), giving at least one to every
/// positive weight when `n` > 0.
pub fn allocate(weights: &[f64], n: u64) -> Vec<u64> {
    let total: f64 = weights.iter().filter(|w| **w > 0.0).sum();
    if n == 0 || total <= 0.0 {
        return vec![0; weights.len()];
    }
    let exact: Vec<f64> = weights
        .iter()
        .map(|&w| if w > 0.0 { w / total * n as f64 } else { 0.0 })
        .collect();
    let mut counts: Vec<u64> = exact.iter().map(|&e| e.floor() as u64).collect();
    let mut left = n.saturating_sub(counts.iter().sum());
    let mut order: Vec<usize> = (0..weights.len()).collect();
    order.sort_by(|&a, &b| {
        let (ra, rb) = (exact[a] - exact[a].floor(), exact[b] - exact[b].floor());
        rb.total_cmp(&ra).then(a.cmp(&b))
    });
    for &i in &order {
        if left == 0 {
            break;
        }
        if weights[i] > 0.0 {
            counts[i] += 1;
            left -= 1;
        }
    }
    for (c, &w) in counts.iter_mut().zip(weights) {
        if w > 0.0 && *c == 0 {
            *c = 1;
        }
    }
    counts
}

/// Index of the light owning global photon number `i`, given the prefix sums of the counts.
fn locate(prefix: &[u64], i: u64) -> (usize, u64) {
    let l = prefix.partition_point(|&p| p <= i) - 1;
    (l, i - prefix[l])
}

fn prefix_sums(counts: &[u64]) -> Vec<u64> {
    let mut prefix = Vec::with_capacity(counts.len() + 1);
    let mut sum = 0;
    prefix.push(0);
    for &c in counts {
        sum += c;
        prefix.push(sum);
    }
    prefix
}

/// Runs both emission passes.
pub fn emit(
    scene: &Scene,
    seed: u64,
    global_photons: u64,
    caustic_photons: u64,
    area_cells: u32,
    dir_cells: u32,
    shadow: bool,
) -> Emitted {
    let never = AtomicBool::new(false);
    let counts = (global_photons, caustic_photons);
    emit_until(scene, seed, counts, area_cells, dir_cells, shadow, &never)
        .expect("an emission that is never stopped completes")
}

/// [`emit`] of `(global, caustic)` photons, abandoned (`None`) when `stop` becomes true:
/// each chunk of 2048 photons looks at the flag before it starts, so a signal stops
/// the pass within one chunk's time.
pub fn emit_until(
    scene: &Scene,
    seed: u64,
    (global_photons, caustic_photons): (u64, u64),
    area_cells: u32,
    dir_cells: u32,
    shadow: bool,
    stop: &AtomicBool,
) -> Option<Emitted> {
    let stopped = || stop.load(Ordering::Relaxed);
    let lights = &scene.lights;
    let env = Environment::of(scene);
    let global_emitted = allocate(&emitter_weights(scene, env.as_ref()), global_photons);
    let weights = power_weights(lights);

    let targets = if caustic_photons > 0 {
        super::projection::specular_balls(scene)
    } else {
        Vec::new()
    };
    // Fewer cells per light when there are many lights (an emissive mesh).
    let (a, d) = match lights.len() {
        0..=16 => (area_cells, dir_cells),
        17..=256 => (area_cells.min(2), dir_cells.min(16)),
        _ => (1, dir_cells.min(8)),
    };
    let maps: Vec<ProjectionMap> = if targets.is_empty() {
        Vec::new()
    } else {
        lights
            .par_iter()
            .map(|l| ProjectionMap::build(l, &targets, a, d))
            .collect()
    };
    // No caustic photons leave an environment map: the rays that leave the scene through
    // a specular chain find its caustics.
    let caustic_fraction: Vec<f64> = if maps.is_empty() {
        vec![0.0; lights.len()]
    } else {
        maps.iter()
            .zip(lights)
            .map(|(m, l)| match l {
                Light::Environment { .. } => 0.0,
                _ => m.covered_fraction(),
            })
            .collect()
    };
    let caustic_weights: Vec<f64> = weights
        .iter()
        .zip(&caustic_fraction)
        .map(|(w, f)| w * f)
        .collect();
    let caustic_emitted = allocate(&caustic_weights, caustic_photons);

    // ---- global pass
    let prefix = prefix_sums(&global_emitted);
    let total = *prefix.last().unwrap_or(&0);
    let chunks: Vec<([Vec<Photon>; 2], Vec<VolumePhoton>)> = (0..total.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut global = Vec::new();
            let mut visibility = Vec::new();
            let mut volume = Vec::new();
            if stopped() {
                return ([global, visibility], volume);
            }
            for i in c * CHUNK..((c + 1) * CHUNK).min(total) {
                let (l, ray, power, mut sampler) = global_photon(
                    scene,
                    env.as_ref(),
                    seed ^ GLOBAL_KEY,
                    &prefix,
                    &global_emitted,
                    i,
                );
                let first = if l < lights.len() {
                    FirstHit::Direct { shadow }
                } else {
                    FirstHit::Global
                };
                trace_global(
                    scene,
                    ray,
                    power,
                    first,
                    &mut sampler,
                    &mut global,
                    &mut visibility,
                    &mut volume,
                );
            }
            ([global, visibility], volume)
        })
        .collect();
    if stopped() {
        return None;
    }
    let mut out = Emitted {
        global_emitted,
        caustic_emitted: caustic_emitted.clone(),
        caustic_fraction: caustic_fraction.clone(),
        ..Default::default()
    };
    for ([g, v], m) in chunks {
        out.global.extend_from_slice(&g);
        out.visibility.extend_from_slice(&v);
        out.volume.extend_from_slice(&m);
    }

    // ---- caustic pass
    let prefix = prefix_sums(&caustic_emitted);
    let total = *prefix.last().unwrap_or(&0);
    let chunks: Vec<(Vec<Photon>, Vec<VolumePhoton>)> = (0..total.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut caustic = Vec::new();
            let mut volume = Vec::new();
            if stopped() {
                return (caustic, volume);
            }
            for i in c * CHUNK..((c + 1) * CHUNK).min(total) {
                let (l, j) = locate(&prefix, i);
                let n = caustic_emitted[l];
                let mut sampler = photon_sampler(seed ^ CAUSTIC_KEY, l, j, n);
                let (u_area, u_dir) = maps[l].sample(sampler.next_4d());
                let light = &lights[l];
                let e = light.sample_le(u_area, u_dir);
                let ray = emission_ray(light, &e);
                let power = light.power()
                    * (caustic_fraction[l] / n as f64) as f32
                    * scene.emission_scale(l, e.point);
                trace_caustic(scene, ray, power, &mut sampler, &mut caustic, &mut volume);
            }
            (caustic, volume)
        })
        .collect();
    if stopped() {
        return None;
    }
    for (c, m) in chunks {
        out.caustic.extend_from_slice(&c);
        out.volume_caustic.extend_from_slice(&m);
    }
    Some(out)
}

/// The photons that leave the lights and the environment for the global map when `n` are
/// emitted: emitter index (a light's, or `scene.lights.len()` for the environment), ray
/// and power, in emission order (what [`emit`] traces).
pub fn emission(scene: &Scene, seed: u64, n: u64) -> Vec<(usize, Ray, Color)> {
    let env = Environment::of(scene);
    let counts = allocate(&emitter_weights(scene, env.as_ref()), n);
    let prefix = prefix_sums(&counts);
    let total = *prefix.last().unwrap_or(&0);
    (0..total)
        .into_par_iter()
        .map(|i| {
            let key = seed ^ GLOBAL_KEY;
            let (l, ray, power, _) = global_photon(scene, env.as_ref(), key, &prefix, &counts, i);
            (l, ray, power)
        })
        .collect()
}

/// The photons of one emission, shared among the lights and the environment by power: what
/// stochastic progressive photon mapping emits at every pass (`integrator::sppm`).
#[derive(Debug, Clone)]
pub struct EmissionPlan {
    env: Option<Environment>,
    counts: Vec<u64>,
    prefix: Vec<u64>,
}

impl EmissionPlan {
    /// About `n` photons (every emitter with power gets at least one), as [`emit`] shares
    /// its global photons.
    pub fn new(scene: &Scene, n: u64) -> EmissionPlan {
        let env = Environment::of(scene);
        let counts = allocate(&emitter_weights(scene, env.as_ref()), n);
        let prefix = prefix_sums(&counts);
        EmissionPlan {
            env,
            counts,
            prefix,
        }
    }

    /// Photons emitted in all.
    pub fn total(&self) -> u64 {
        *self.prefix.last().unwrap_or(&0)
    }

    /// Photon `i` (below [`Self::total`]) of the stream keyed by `key`: its emitter (a
    /// light's index, or `scene.lights.len()` for the environment), ray, power (the
    /// emitter's power over its photon count) and the sampler for its bounces.
    pub fn photon(&self, scene: &Scene, key: u64, i: u64) -> (usize, Ray, Color, Sampler) {
        global_photon(scene, self.env.as_ref(), key, &self.prefix, &self.counts, i)
    }
}

/// Global photon number `i`: its emitter (light, or the environment after the lights), ray,
/// power and the sampler for its bounces, from the stream `key`.
fn global_photon(
    scene: &Scene,
    env: Option<&Environment>,
    key: u64,
    prefix: &[u64],
    counts: &[u64],
    i: u64,
) -> (usize, Ray, Color, Sampler) {
    let (l, j) = locate(prefix, i);
    let n = counts[l];
    let mut sampler = photon_sampler(key, l, j, n);
    let [ua, ub, uc, ud] = sampler.next_4d();
    let Some(light) = scene.lights.get(l) else {
        let env = env.expect("an emitter after the lights is the environment");
        return (
            l,
            env.sample([ua, ub, uc, ud]),
            env.power() / n as f32,
            sampler,
        );
    };
    let e = light.sample_le(Vec2::new(ua, ub), Vec2::new(uc, ud));
    // A textured emitter's photon carries the texture at its starting point, an
    // environment map's its radiance over its density.
    let power = photon_power(light, n)
        * scene.emission_scale(l, e.point)
        * light.environment_emission_scale(e.dir);
    (l, emission_ray(light, &e), power, sampler)
}

/// The numbers of photon `j` of the `n` of light `light`.
fn photon_sampler(key: u64, light: usize, j: u64, n: u64) -> Sampler {
    // Sobol points are stratified in blocks of 2^16 photons; `Sampler` takes a new seed per
    // block, and the light and the block together pick the scramble.
    Sampler::new(
        mix64(key),
        light as u64,
        j as u32,
        n.min(u32::MAX as u64) as u32,
    )
}

fn emission_ray(light: &Light, e: &crate::light::EmissionSample) -> Ray {
    if light.is_delta() {
        Ray::new(e.point, e.dir)
    } else {
        spawn_ray(e.point, e.point_error, e.normal, e.dir)
    }
}

/// Samples the BSDF for a photon arriving along `dir`: the new direction and the factor
/// its power is multiplied by after Russian roulette, or `None` when it is absorbed.
#[inline]
pub(crate) fn scatter(
    bsdf: &Bsdf,
    hit: &crate::world::SurfaceHit,
    dir: Vec3A,
    sampler: &mut Sampler,
) -> Option<(Vec3A, Color, bool)> {
    let [u_lobe, ux, uy, u_rr] = sampler.next_4d();
    let wo = -dir;
    let u = Vec2::new(ux, uy);
    let mode = TransportMode::Importance;
    let bs = hit.sample_bsdf_mode(bsdf, wo, u_lobe, u, mode)?;
    let weight = bs.weight;
    let q = weight.max_element().min(1.0);
    if q.is_nan() || q <= 0.0 || u_rr >= q {
        return None;
    }
    Some((bs.wi, weight / q, bs.delta))
}

/// The power a photon that arrived from `wi` (unit, towards where it came from) is stored
/// with at `hit`: its flux times `|wi.ns| / |wi.ng|`. A density estimate divides flux by
/// geometric area, which gives irradiance about the geometric normal, while the path
/// tracer integrates cosines about the shading normal: with shading normals the BSDF in
/// the geometric measure is f |wi.ns| / |wi.ng| (Veach 1997, sec. 5.3). Exactly `power`
/// where the normals agree.
#[inline]
pub fn stored_power(power: Color, wi: Vec3A, hit: &crate::world::SurfaceHit) -> Color {
    if hit.ns == hit.n {
        return power;
    }
    let cos_g = wi.dot(hit.n).abs();
    if cos_g == 0.0 {
        Color::ZERO
    } else {
        power * (wi.dot(hit.ns).abs() / cos_g)
    }
}

/// Where a global photon's first hit goes.
#[derive(Debug, Clone, Copy)]
enum FirstHit {
    /// A light's photon: a direct photon (light sampling computes direct light), with
    /// shadow photons behind it if `shadow`.
    Direct { shadow: bool },
    /// The environment's photon: the global map, as any later hit.
    Global,
}

#[allow(clippy::too_many_arguments)]
fn trace_global(
    scene: &Scene,
    mut ray: Ray,
    mut power: Color,
    first: FirstHit,
    sampler: &mut Sampler,
    global: &mut Vec<Photon>,
    visibility: &mut Vec<Photon>,
    volume: &mut Vec<VolumePhoton>,
) {
    // Whether every bounce so far was specular, on a light's photon (light, specular*);
    // not on the background's, which the caustic map does not hold.
    let mut specular_so_far = matches!(first, FirstHit::Direct { .. });
    // Whether the photon has bounced or scattered yet: until then it carries direct light.
    let mut interacted = false;
    // Photons leave the lights in the scene's medium.
    let mut medium = scene.medium;
    let (mut bounces, mut events) = (0u32, 0u32);
    while bounces < MAX_BOUNCES && events < MAX_EVENTS {
        let hit = scene.intersect(&ray);
        if let Some((m, p, weight)) = flight(scene, &ray, hit.as_ref(), medium, &mut power, sampler)
        {
            events += 1;
            let dir = ray.dir.normalize();
            // Direct in-scattering is the camera's light sampling, but for the
            // environment's photons, which no light sample sees.
            if interacted || matches!(first, FirstHit::Global) {
                let photon = VolumePhoton::new(p, power, dir, m);
                volume.push(if specular_so_far && interacted {
                    photon.on_caustic_path()
                } else {
                    photon
                });
            }
            interacted = true;
            specular_so_far = false;
            let Some(wi) = scatter_in_medium(scene, m, dir, weight, &mut power, sampler) else {
                return;
            };
            ray = Ray::new(p, wi);
            continue;
        }
        let Some(hit) = hit else {
            return;
        };
        let material = scene.material(&hit);
        if material.boundary {
            events += 1;
            medium = scene.medium_across(material, &hit, medium);
            ray = spawn_ray(hit.p, hit.p_error, hit.n, ray.dir);
            continue;
        }
        bounces += 1;
        let bsdf = scene.bsdf_at(&hit);
        if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
            power *= transmittance;
        }
        let dir = ray.dir.normalize();
        let stores = !bsdf.is_delta() && !bsdf.is_black();
        if let (false, FirstHit::Direct { shadow }) = (interacted, first) {
            if stores {
                visibility.push(Photon::new(hit.p, power, -dir, hit.n, PhotonKind::Direct));
            }
            if shadow {
                shadow_photons(scene, &hit, dir, visibility);
            }
        } else if stores {
            let stored = stored_power(power, -dir, &hit);
            let photon = Photon::new(hit.p, stored, -dir, hit.n, PhotonKind::Global);
            global.push(if specular_so_far && interacted {
                photon.on_caustic_path()
            } else {
                photon
            });
        }
        specular_so_far &= bsdf.is_delta();
        interacted = true;
        let Some((wi, factor, _)) = scatter(&bsdf, &hit, dir, sampler) else {
            return;
        };
        power *= factor;
        if wi.dot(hit.n) < 0.0 {
            medium = scene.medium_across(material, &hit, medium);
        }
        ray = spawn_ray(hit.p, hit.p_error, hit.n, wi);
    }
}

/// The free flight of a photon along `ray` in `medium` (if any) up to `hit` (if any):
/// where it scatters (the medium, the point and the flight's weight, by which its power
/// is multiplied), or `None` when it reaches the surface (its power times the pass
/// weight). Chromatic media weigh the one channel sampled against all three
/// ([`crate::medium::Homogeneous`]), so each channel's power stays unbiased.
#[inline]
pub(crate) fn flight(
    scene: &Scene,
    ray: &Ray,
    hit: Option<&crate::world::SurfaceHit>,
    medium: Option<u32>,
    power: &mut Color,
    sampler: &mut Sampler,
) -> Option<(u32, Vec3A, Color)> {
    let m = medium?;
    let t_max = hit.map_or(f32::INFINITY, |h| h.t);
    match scene.media[m as usize].sample_free_flight(ray, t_max, &mut || sampler.next_1d()) {
        FreeFlight::Pass { weight } => {
            *power *= weight;
            None
        }
        FreeFlight::Scatter { t, weight } => {
            *power *= weight;
            Some((m, ray.at(t), weight))
        }
    }
}

/// After a scattering in medium `m` whose flight weighed `weight` (the photon's power
/// already multiplied by it): Russian roulette on that weight (the albedo, in a grey
/// medium: the power of a surviving photon is then unchanged), then a direction from the
/// phase function. `None` when the photon is absorbed.
#[inline]
pub(crate) fn scatter_in_medium(
    scene: &Scene,
    m: u32,
    dir: Vec3A,
    weight: Color,
    power: &mut Color,
    sampler: &mut Sampler,
) -> Option<Vec3A> {
    let [u_rr, ux, uy, _] = sampler.next_4d();
    let q = weight.max_element().min(1.0);
    if q.is_nan() || q <= 0.0 || u_rr >= q {
        return None;
    }
    let ps = scene.media[m as usize]
        .phase()
        .sample(dir, Vec2::new(ux, uy));
    *power *= ps.weight / q;
    Some(ps.wi)
}

/// Shadow photons at the surfaces behind `first` along the light ray `dir`.
fn shadow_photons(
    scene: &Scene,
    first: &crate::world::SurfaceHit,
    dir: Vec3A,
    out: &mut Vec<Photon>,
) {
    let mut ray = spawn_ray(first.p, first.p_error, first.n, dir);
    for _ in 0..MAX_SHADOW_PHOTONS {
        let Some(hit) = scene.intersect(&ray) else {
            return;
        };
        let bsdf = scene.bsdf_at(&hit);
        if !bsdf.is_delta() && !bsdf.is_black() {
            out.push(Photon::new(
                hit.p,
                Color::ZERO,
                -dir,
                hit.n,
                PhotonKind::Shadow,
            ));
        }
        ray = spawn_ray(hit.p, hit.p_error, hit.n, dir);
    }
}

fn trace_caustic(
    scene: &Scene,
    mut ray: Ray,
    mut power: Color,
    sampler: &mut Sampler,
    caustic: &mut Vec<Photon>,
    volume_caustic: &mut Vec<VolumePhoton>,
) {
    let mut medium = scene.medium;
    let (mut bounces, mut events) = (0u32, 0u32);
    while bounces < MAX_BOUNCES && events < MAX_EVENTS {
        let hit = scene.intersect(&ray);
        if let Some((m, p, _)) = flight(scene, &ray, hit.as_ref(), medium, &mut power, sampler) {
            // A volume caustic after one or more specular bounces; scattered before
            // one, the photon is the global map's light.
            if bounces > 0 {
                let dir = ray.dir.normalize();
                volume_caustic.push(VolumePhoton::new(p, power, dir, m));
            }
            return;
        }
        let Some(hit) = hit else {
            return;
        };
        let material = scene.material(&hit);
        if material.boundary {
            events += 1;
            medium = scene.medium_across(material, &hit, medium);
            ray = spawn_ray(hit.p, hit.p_error, hit.n, ray.dir);
            continue;
        }
        let bsdf = scene.bsdf_at(&hit);
        if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
            power *= transmittance;
        }
        let dir = ray.dir.normalize();
        if !bsdf.is_delta() {
            if bounces > 0 && !bsdf.is_black() {
                let stored = stored_power(power, -dir, &hit);
                caustic.push(Photon::new(hit.p, stored, -dir, hit.n, PhotonKind::Caustic));
            }
            return;
        }
        bounces += 1;
        let Some((wi, factor, _)) = scatter(&bsdf, &hit, dir, sampler) else {
            return;
        };
        power *= factor;
        if wi.dot(hit.n) < 0.0 {
            medium = scene.medium_across(material, &hit, medium);
        }
        ray = spawn_ray(hit.p, hit.p_error, hit.n, wi);
    }
}
