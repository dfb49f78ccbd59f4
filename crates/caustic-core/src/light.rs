//! Lights: point, spot and directional lights, emissive primitives (any shape whose
//! material emits) and the environment map.
//!
//! Area lights are listed per emissive primitive, for sampling. [`EmitterObject`] groups
//! the primitives of one emissive object, for the Whitted integrator, which treats each
//! such object as a point light at its centre (hard shadows, as classic Whitted ray
//! tracing).

use crate::Color;
use crate::envmap::EnvironmentMap;
use crate::geometry::Frame;
use crate::geometry::{Ray, Sphere, Triangle};
use crate::sampling::{uniform_cone_1mc, uniform_sphere, uniform_triangle};
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;
use std::sync::Arc;

pub mod bvh;
pub use bvh::LightBvh;

/// One light.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// An isotropic point light of radiant intensity `intensity` (W/sr).
    Point {
        /// Position.
        position: Vec3A,
        /// Radiant intensity.
        intensity: Color,
    },
    /// An emissive triangle.
    Triangle {
        /// Geometry; emission leaves the side its winding normal points to, unless two-sided.
        tri: Triangle,
        /// Emitted radiance.
        emission: Color,
        /// Emits from both sides.
        two_sided: bool,
        /// Primitive index in the scene.
        prim: u32,
    },
    /// An emissive sphere (emits outward, and inward too when two-sided).
    Sphere {
        /// Geometry.
        sphere: Sphere,
        /// Emitted radiance.
        emission: Color,
        /// Emits into its inside as well.
        two_sided: bool,
        /// Primitive index in the scene.
        prim: u32,
    },
    /// A spot light: a point light whose intensity falls off from `cos_inner` to zero at
    /// `cos_outer` (the glTF falloff: the square of a linear ramp in cos theta).
    Spot {
        /// Position.
        position: Vec3A,
        /// Unit direction the cone points to.
        direction: Vec3A,
        /// Radiant intensity on the axis (W/sr).
        intensity: Color,
        /// Cosine of the angle where the falloff starts.
        cos_inner: f32,
        /// Cosine of the angle where the light ends (< `cos_inner`).
        cos_outer: f32,
    },
    /// A directional (distant) light: parallel light of irradiance `irradiance` (W/m^2 on
    /// a surface facing it) travelling along `direction`.
    Directional {
        /// Unit direction the light travels in.
        direction: Vec3A,
        /// Irradiance perpendicular to `direction`.
        irradiance: Color,
        /// Radius of a sphere about the scene's geometry (for power and shadow rays).
        scene_radius: f32,
        /// Centre of that sphere (for photon emission).
        scene_center: Vec3A,
    },
    /// Light from an environment map: radiance arriving from infinitely far away along
    /// every direction (pbrt's image infinite light).
    Environment {
        /// The map.
        map: Arc<EnvironmentMap>,
        /// Radius of a sphere about the scene's geometry (for power and photon emission).
        scene_radius: f32,
        /// Centre of that sphere.
        scene_center: Vec3A,
    },
}

impl Light {
    /// The spot falloff for the cosine `cos` of the angle to the axis, in [0, 1].
    #[inline]
    pub fn spot_falloff(cos: f32, cos_inner: f32, cos_outer: f32) -> f32 {
        if cos >= cos_inner {
            return 1.0;
        }
        let t = ((cos - cos_outer) / (cos_inner - cos_outer).max(1e-7)).clamp(0.0, 1.0);
        t * t
    }

    /// The radiant intensity of a point or spot light in the unit direction `w` away from
    /// it; zero for every other light.
    #[inline]
    pub fn intensity_towards(&self, w: Vec3A) -> Color {
        match self {
            Light::Point { intensity, .. } => *intensity,
            Light::Spot {
                direction,
                intensity,
                cos_inner,
                cos_outer,
                ..
            } => *intensity * Light::spot_falloff(w.dot(*direction), *cos_inner, *cos_outer),
            _ => Color::ZERO,
        }
    }
}

impl Light {
    /// Total emitted power (W per channel): pi A Le per emitting side, 4 pi I for a point.
    pub fn power(&self) -> Color {
        match self {
            Light::Point { intensity, .. } => *intensity * 4.0 * PI,
            Light::Spot {
                intensity,
                cos_inner,
                cos_outer,
                ..
            } => {
                // Integral of the falloff over the sphere: 2 pi [(1 - ci) + (ci - co) / 3].
                *intensity * (2.0 * PI * ((1.0 - cos_inner) + (cos_inner - cos_outer) / 3.0))
            }
            Light::Directional {
                irradiance,
                scene_radius,
                ..
            } => *irradiance * (PI * scene_radius * scene_radius),
            // The radiance crossing a disc of the scene's radius from every direction.
            Light::Environment {
                map, scene_radius, ..
            } => map.radiance_integral() * (PI * scene_radius * scene_radius),
            Light::Triangle {
                tri,
                emission,
                two_sided,
                ..
            } => {
                let sides = if *two_sided { 2.0 } else { 1.0 };
                *emission * (PI * tri.area() * sides)
            }
            Light::Sphere {
                sphere,
                emission,
                two_sided,
                ..
            } => {
                let sides = if *two_sided { 2.0 } else { 1.0 };
                *emission * (PI * sphere.area() * sides)
            }
        }
    }

    /// True for lights that only a light sample can reach (points).
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. }
        )
    }

    /// Samples a point of the light as seen from `p`; `None` when the sample carries no
    /// light towards `p`. The pdf is per solid angle at `p` (1 for a point light).
    #[inline]
    pub fn sample_li(&self, p: Vec3A, u: Vec2) -> Option<LightSample> {
        match self {
            Light::Point {
                position,
                intensity,
            } => {
                let d = *position - p;
                let dist2 = d.length_squared();
                (dist2 > 0.0).then(|| LightSample {
                    wi: d / dist2.sqrt(),
                    radiance: *intensity / dist2,
                    pdf: 1.0,
                    point: *position,
                    point_error: Vec3A::ZERO,
                    normal: Vec3A::ZERO,
                })
            }
            Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => {
                let d = *position - p;
                let dist2 = d.length_squared();
                if dist2 == 0.0 {
                    return None;
                }
                let wi = d / dist2.sqrt();
                let falloff = Light::spot_falloff(-wi.dot(*direction), *cos_inner, *cos_outer);
                (falloff > 0.0).then(|| LightSample {
                    wi,
                    radiance: *intensity * (falloff / dist2),
                    pdf: 1.0,
                    point: *position,
                    point_error: Vec3A::ZERO,
                    normal: Vec3A::ZERO,
                })
            }
            Light::Directional {
                direction,
                irradiance,
                scene_radius,
                ..
            } => {
                let wi = -*direction;
                Some(LightSample {
                    wi,
                    radiance: *irradiance,
                    pdf: 1.0,
                    // Beyond everything: the shadow ray covers the whole scene.
                    point: p + wi * (2.0 * scene_radius.max(1e-3)),
                    point_error: Vec3A::ZERO,
                    normal: Vec3A::ZERO,
                })
            }
            Light::Environment {
                map,
                scene_radius,
                scene_center,
            } => {
                let (wi, radiance, pdf) = map.sample(u)?;
                // Beyond everything from `p`, which may lie outside the scene's sphere.
                let reach = 2.0 * (scene_radius.max(1e-3) + (p - *scene_center).length());
                Some(LightSample {
                    wi,
                    radiance,
                    pdf,
                    point: p + wi * reach,
                    point_error: Vec3A::ZERO,
                    normal: Vec3A::ZERO,
                })
            }
            Light::Triangle {
                tri,
                emission,
                two_sided,
                ..
            } => {
                let (point, point_error) = tri.surface_point(uniform_triangle(u));
                let normal = tri.cross().normalize_or_zero();
                let d = point - p;
                let dist2 = d.length_squared();
                let wi = d / dist2.sqrt();
                let cos_l = -wi.dot(normal);
                let cos_l = if *two_sided { cos_l.abs() } else { cos_l };
                if cos_l <= 0.0 || dist2 == 0.0 {
                    return None;
                }
                Some(LightSample {
                    wi,
                    radiance: *emission,
                    pdf: dist2 / (cos_l * tri.area()),
                    point,
                    point_error,
                    normal,
                })
            }
            Light::Sphere {
                sphere,
                emission,
                two_sided,
                ..
            } => {
                let to_center = sphere.center - p;
                let dist2 = to_center.length_squared();
                let r2 = sphere.radius * sphere.radius;
                if dist2 <= r2 {
                    // Inside: uniform area sampling; only a two-sided sphere lights it.
                    if !two_sided {
                        return None;
                    }
                    let normal = uniform_sphere(u);
                    let point = sphere.center + normal * sphere.radius;
                    let d = point - p;
                    let dl2 = d.length_squared();
                    let wi = d / dl2.sqrt();
                    let cos_l = wi.dot(normal).abs();
                    if cos_l <= 0.0 {
                        return None;
                    }
                    let (point, point_error, normal) =
                        sphere.surface_point(&Ray::new(p, wi), dl2.sqrt());
                    return Some(LightSample {
                        wi,
                        radiance: *emission,
                        pdf: dl2 / (cos_l * sphere.area()),
                        point,
                        point_error,
                        normal,
                    });
                }
                // Outside: uniform in the cone the sphere subtends.
                let sin2_max = r2 / dist2;
                let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
                let axis = to_center / dist2.sqrt();
                // Sample with the same 1 - cos_max as the pdf, without cancellation.
                let one_minus_cos = sin2_max / (1.0 + cos_max);
                let wi = Frame::from_normal(axis).to_world(uniform_cone_1mc(u, one_minus_cos));
                let ray = Ray::new(p, wi);
                let t = sphere.intersect(&ray)?;
                let (point, point_error, normal) = sphere.surface_point(&ray, t);
                Some(LightSample {
                    wi,
                    radiance: *emission,
                    pdf: cone_pdf(sin2_max, cos_max),
                    point,
                    point_error,
                    normal,
                })
            }
        }
    }

    /// Solid-angle pdf at `p` with which [`Light::sample_li`] picks the light's point `q`
    /// of geometric normal `n_q` (zero for point lights, which a ray never hits, and for the
    /// environment, whose pdf is per direction: [`EnvironmentMap::pdf`]).
    #[inline]
    pub fn pdf_li(&self, p: Vec3A, q: Vec3A, n_q: Vec3A) -> f32 {
        match self {
            Light::Point { .. }
            | Light::Spot { .. }
            | Light::Directional { .. }
            | Light::Environment { .. } => 0.0,
            Light::Triangle { tri, .. } => {
                let d = q - p;
                let dist2 = d.length_squared();
                let cos_l = d.dot(n_q).abs() / dist2.sqrt();
                if cos_l <= 0.0 {
                    0.0
                } else {
                    dist2 / (cos_l * tri.area())
                }
            }
            Light::Sphere { sphere, .. } => {
                let dist2 = (sphere.center - p).length_squared();
                let r2 = sphere.radius * sphere.radius;
                if dist2 <= r2 {
                    let d = q - p;
                    let dl2 = d.length_squared();
                    let cos_l = d.dot(n_q).abs() / dl2.sqrt();
                    if cos_l <= 0.0 {
                        0.0
                    } else {
                        dl2 / (cos_l * sphere.area())
                    }
                } else {
                    let sin2_max = r2 / dist2;
                    cone_pdf(sin2_max, (1.0 - sin2_max).max(0.0).sqrt())
                }
            }
        }
    }
}

/// 1 / solid angle of a cone, written so that small cones do not cancel to zero:
/// 1 - cos = sin^2 / (1 + cos).
#[inline]
fn cone_pdf(sin2_max: f32, cos_max: f32) -> f32 {
    let one_minus_cos = sin2_max / (1.0 + cos_max);
    if one_minus_cos <= 0.0 {
        0.0
    } else {
        1.0 / (std::f32::consts::TAU * one_minus_cos)
    }
}

/// A sampled point of a light, as seen from the shading point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightSample {
    /// Unit direction from the shading point to the light point.
    pub wi: Vec3A,
    /// Radiance arriving along `wi` (for a point light, intensity / distance^2; for a
    /// directional light, its irradiance).
    pub radiance: Color,
    /// Solid-angle pdf of `wi`, not counting the choice of light.
    pub pdf: f32,
    /// The point on the light (the shadow ray's target).
    pub point: Vec3A,
    /// Its floating-point error bound.
    pub point_error: Vec3A,
    /// Its geometric normal (zero for point lights).
    pub normal: Vec3A,
}

/// Chooses lights in proportion to their power.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LightSampler {
    cdf: Vec<f32>,
    pmf: Vec<f32>,
}

/// How strongly an emitter of total power `power` is chosen among others, by light sampling
/// and by photon emission alike: the mean of its channels.
pub fn power_weight(power: Color) -> f64 {
    power.element_sum() as f64 / 3.0
}

/// The [`power_weight`] of each light.
pub fn power_weights(lights: &[Light]) -> Vec<f64> {
    lights.iter().map(|l| power_weight(l.power())).collect()
}

impl LightSampler {
    /// The sampler over `lights`, each in proportion to its [`power_weight`].
    pub fn new(lights: &[Light]) -> Self {
        let powers = power_weights(lights);
        let total: f64 = powers.iter().sum();
        if total <= 0.0 {
            return LightSampler::default();
        }
        let pmf: Vec<f32> = powers.iter().map(|&p| (p / total) as f32).collect();
        let mut running = 0.0f64;
        let mut cdf: Vec<f32> = powers
            .iter()
            .map(|&p| {
                running += p / total;
                running as f32
            })
            .collect();
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        LightSampler { cdf, pmf }
    }

    /// True if no light has power.
    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }

    /// A light index for `u` in [0, 1) and its probability.
    #[inline]
    pub fn choose(&self, u: f32) -> Option<(usize, f32)> {
        if self.cdf.is_empty() {
            return None;
        }
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.cdf.len() - 1);
        // Skip zero-power lights that a rounding tie could land on.
        let i = (i..self.cdf.len()).find(|&k| self.pmf[k] > 0.0)?;
        Some((i, self.pmf[i]))
    }

    /// Probability of choosing light `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }
}

/// The lights of one emissive object, seen from afar as a point at its centre.
#[derive(Debug, Clone, PartialEq)]
pub struct EmitterObject {
    /// Area-weighted centroid.
    pub center: Vec3A,
    /// Range of this object's primitives in [`crate::world::Scene::lights`].
    pub lights: std::ops::Range<usize>,
}

/// A ray leaving a light, for photon emission ([`Light::sample_le`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmissionSample {
    /// The point on the light.
    pub point: Vec3A,
    /// Its floating-point error bound.
    pub point_error: Vec3A,
    /// The geometric normal on the side the light leaves (zero for point lights).
    pub normal: Vec3A,
    /// Unit direction of the emitted light.
    pub dir: Vec3A,
}

impl Light {
    /// For an environment light, how much more (per channel) a photon emitted along `dir`
    /// carries than [`Light::power`] over the photon count: `L / (pdf * integral of L)`,
    /// the map's radiance over the density [`Light::sample_le`] drew `dir` with, so that
    /// photons drawn by luminance carry each channel's share exactly; one for every other
    /// light. Zero where the density is zero (such photons are never drawn).
    pub fn environment_emission_scale(&self, dir: Vec3A) -> Color {
        let Light::Environment { map, .. } = self else {
            return Color::ONE;
        };
        let towards = -dir;
        let pdf = map.pdf(towards);
        let total = map.radiance_integral();
        if pdf <= 0.0 {
            return Color::ZERO;
        }
        let l = map.radiance(towards) / pdf;
        let ratio = |a: f32, b: f32| if b > 0.0 { a / b } else { 0.0 };
        Color::new(
            ratio(l.r(), total.r()),
            ratio(l.g(), total.g()),
            ratio(l.b(), total.b()),
        )
    }

    /// A ray of emitted light: a point uniform over the light's area from `u_area` and a
    /// direction from `u_dir`, cosine-distributed about the normal on the emitting side
    /// (two-sided lights choose the side with `u_dir.x < 0.5`; point lights emit uniformly
    /// over the sphere and ignore `u_area`). The density of these rays is proportional to
    /// the emitted radiance times the cosine, so each of `n` rays drawn with stratified
    /// `(u_area, u_dir)` carries [`Light::power`]` / n`. Both maps preserve measure: a cell
    /// of `[0, 1)^2 x [0, 1)^2` holds the share of the light's power equal to its volume.
    pub fn sample_le(&self, u_area: Vec2, u_dir: Vec2) -> EmissionSample {
        let (point, point_error, outward, two_sided) = match self {
            Light::Point { position, .. } => {
                return EmissionSample {
                    point: *position,
                    point_error: Vec3A::ZERO,
                    normal: Vec3A::ZERO,
                    dir: uniform_sphere(u_dir),
                };
            }
            Light::Spot {
                position,
                direction,
                cos_inner,
                cos_outer,
                ..
            } => {
                // cos theta with density proportional to the falloff: the ramp (ci - co)/3
                // of the mass, with t^2 density (inverse cdf cbrt), then the flat core.
                let (ci, co) = (*cos_inner, *cos_outer);
                let ramp = (ci - co) / 3.0;
                let p_ramp = ramp / (ramp + (1.0 - ci)).max(1e-12);
                let cos = if u_dir.x < p_ramp {
                    co + (ci - co) * (u_dir.x / p_ramp).cbrt()
                } else {
                    ci + (1.0 - ci) * (u_dir.x - p_ramp) / (1.0 - p_ramp).max(1e-12)
                };
                let cos = cos.clamp(-1.0, 1.0);
                let sin = (1.0 - cos * cos).max(0.0).sqrt();
                let phi = std::f32::consts::TAU * u_dir.y;
                let local = Vec3A::new(sin * phi.cos(), sin * phi.sin(), cos);
                return EmissionSample {
                    point: *position,
                    point_error: Vec3A::ZERO,
                    normal: Vec3A::ZERO,
                    dir: Frame::from_normal(*direction).to_world(local).normalize(),
                };
            }
            Light::Directional {
                direction,
                scene_radius,
                scene_center,
                ..
            } => {
                // A disk of the scene's radius across the light, upstream of the scene.
                let d = crate::sampling::uniform_disk(u_area) * *scene_radius;
                let frame = Frame::from_normal(*direction);
                let point = *scene_center - *direction * *scene_radius
                    + frame.to_world(Vec3A::new(d.x, d.y, 0.0));
                return EmissionSample {
                    point,
                    point_error: Vec3A::ZERO,
                    normal: *direction,
                    dir: *direction,
                };
            }
            Light::Environment {
                map,
                scene_radius,
                scene_center,
            } => {
                // A direction from the map, then a disc of the scene's radius across it,
                // outside the scene on the side the light comes from (Mitsuba's
                // `sample_ray`); the photon's power is rescaled by
                // [`Light::environment_emission_scale`].
                let towards = match map.sample(u_dir) {
                    Some((wi, _, _)) => wi,
                    None => Vec3A::Y,
                };
                let d = crate::sampling::uniform_disk(u_area) * *scene_radius;
                let frame = Frame::from_normal(towards);
                let point = *scene_center
                    + towards * *scene_radius
                    + frame.to_world(Vec3A::new(d.x, d.y, 0.0));
                return EmissionSample {
                    point,
                    point_error: Vec3A::ZERO,
                    normal: -towards,
                    dir: -towards,
                };
            }
            Light::Triangle { tri, two_sided, .. } => {
                let (p, err) = tri.surface_point(uniform_triangle(u_area));
                (p, err, tri.cross().normalize_or_zero(), *two_sided)
            }
            Light::Sphere {
                sphere, two_sided, ..
            } => {
                let n = uniform_sphere(u_area);
                let local = n * sphere.radius;
                let p = sphere.center + local;
                let err = crate::geometry::gamma(6) * (sphere.center.abs() + local.abs());
                (p, err, n, *two_sided)
            }
        };
        let (normal, u) = if two_sided && u_dir.x >= 0.5 {
            (-outward, Vec2::new(2.0 * u_dir.x - 1.0, u_dir.y))
        } else if two_sided {
            (outward, Vec2::new(2.0 * u_dir.x, u_dir.y))
        } else {
            (outward, u_dir)
        };
        let u = u.min(Vec2::splat(1.0 - f32::EPSILON / 2.0));
        let dir = Frame::from_normal(normal).to_world(crate::sampling::cosine_hemisphere(u));
        EmissionSample {
            point,
            point_error,
            normal,
            dir: dir.normalize(),
        }
    }

    /// The densities with which [`Light::sample_le`] draws a ray leaving the light at a
    /// point of geometric normal `normal` (on the side the light leaves; ignored by point
    /// lights) in the unit direction `dir`: the area density of the point (1 for point and
    /// spot lights, whose point is fixed; per area of the disc across a directional light)
    /// and the solid-angle density of the direction (1 for a directional light, whose
    /// direction is fixed). Bidirectional path tracing needs both for its MIS weights.
    pub fn pdf_le(&self, normal: Vec3A, dir: Vec3A) -> (f32, f32) {
        let cosine = |area: f32, two_sided: bool| {
            let cos = normal.dot(dir);
            let cos = if two_sided { cos.abs() * 0.5 } else { cos };
            (1.0 / area, cos.max(0.0) / PI)
        };
        match self {
            Light::Point { .. } => (1.0, 1.0 / (4.0 * PI)),
            Light::Spot {
                direction,
                cos_inner,
                cos_outer,
                ..
            } => {
                // The falloff over its integral (see `power`).
                let total = 2.0 * PI * ((1.0 - cos_inner) + (cos_inner - cos_outer) / 3.0);
                let falloff = Light::spot_falloff(dir.dot(*direction), *cos_inner, *cos_outer);
                (1.0, if total > 0.0 { falloff / total } else { 0.0 })
            }
            Light::Directional { scene_radius, .. } => (
                1.0 / (PI * scene_radius * scene_radius).max(f32::MIN_POSITIVE),
                1.0,
            ),
            Light::Triangle { tri, two_sided, .. } => cosine(tri.area(), *two_sided),
            Light::Sphere {
                sphere, two_sided, ..
            } => cosine(sphere.area(), *two_sided),
            // A disc of the scene's radius across the direction the light comes from
            // (`-dir`), drawn from the map (see `sample_le`).
            Light::Environment {
                map, scene_radius, ..
            } => (
                1.0 / (PI * scene_radius * scene_radius).max(f32::MIN_POSITIVE),
                map.pdf(-dir),
            ),
        }
    }
}
