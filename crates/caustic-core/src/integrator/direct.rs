//! Light sampling at a surface point, shared by the path tracer and the photon mapper:
//! choose a light (by power, or by the light BVH's estimate of its contribution at the
//! point: [`Scene::choose_light`]), sample a point on it, and weigh it against BSDF
//! sampling.

use crate::Color;
use crate::geometry::offset::SHADOW_EPSILON;
use crate::geometry::{Ray, offset_ray_origin, spawn_ray_to};
use crate::material::Bsdf;
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// A sampled light point that the BSDF sees, not yet tested for visibility.
#[derive(Debug, Clone, Copy)]
pub struct LightCandidate {
    /// f * Le: BSDF value times the radiance arriving from the light point.
    pub f_le: Color,
    /// |cos| at the shading point.
    pub cos: f32,
    /// Probability density of the sample: light choice times solid-angle pdf.
    pub p_light: f32,
    /// Direction towards the light point.
    pub wi: Vec3A,
    /// The shadow ray to test before counting it.
    pub shadow: Ray,
    /// True for point-like lights, which BSDF sampling cannot find (no MIS).
    pub delta: bool,
}

impl LightCandidate {
    /// The estimate f Le |cos| / p, scaled by an MIS `weight`.
    #[inline]
    pub fn weighted(&self, weight: f32) -> Color {
        self.f_le * (self.cos * weight / self.p_light)
    }

    /// The MIS weight of this sample, one of `light_samples` taken at the vertex, against
    /// one BSDF sample of `bsdf` (1 for delta lights): the power heuristic of the
    /// count-weighted densities `light_samples * p_light` and `p_bsdf` (Veach 1997, sec.
    /// 9.2), so that more light samples take a larger share where light sampling is the
    /// better strategy. The BSDF sample's weight must use the same counts
    /// ([`power_heuristic`]`(p_bsdf, light_samples * p_light)`).
    #[inline]
    pub fn mis_weight(&self, bsdf: &Bsdf, wo: Vec3A, hit: &SurfaceHit, light_samples: u32) -> f32 {
        if self.delta {
            1.0
        } else {
            let p_bsdf = bsdf.pdf(wo, self.wi, hit.ns, hit.front_face);
            power_heuristic(light_samples as f32 * self.p_light, p_bsdf)
        }
    }
}

/// One light sample at `hit` for outgoing `wo`, from `u_light` (which light) and `u`
/// (where on it); `None` when it cannot contribute.
#[inline]
pub fn sample_light(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    u_light: f32,
    u: Vec2,
) -> Option<LightCandidate> {
    let (index, pmf) = scene.choose_light(hit.p, hit.ns, u_light)?;
    let light = &scene.lights[index];
    let ls = light.sample_li(hit.p, u)?;
    let cos = ls.wi.dot(hit.ns);
    if cos <= 0.0 && !bsdf.transmits() {
        return None;
    }
    let f = bsdf.eval(wo, ls.wi, hit.ns, hit.front_face);
    if f == Color::ZERO || ls.pdf <= 0.0 {
        return None;
    }
    Some(LightCandidate {
        f_le: f * scene.light_sample_radiance(index, &ls),
        cos: cos.abs(),
        p_light: pmf * ls.pdf,
        wi: ls.wi,
        shadow: spawn_ray_to(
            hit.p,
            hit.p_error,
            hit.n,
            ls.point,
            ls.point_error,
            ls.normal,
        ),
        delta: light.is_delta(),
    })
}

/// A light sample seen from a point in a medium, before the phase function and the
/// transmittance of its shadow ray, which its callers weigh in their own ways.
pub struct MediumLightSample {
    /// The light's index in `Scene::lights`.
    pub light: usize,
    /// Unit direction from the point towards the light.
    pub wi: Vec3A,
    /// Radiance (or intensity, irradiance) arriving, before transmittance.
    pub le: Color,
    /// Density of the sample, the light's choice included (per solid angle, or 1 for a
    /// delta light).
    pub pdf: f32,
    /// The segment from the point to the light: a point in a medium has no error box to
    /// leave, so only the light's end is offset.
    pub shadow: Ray,
}

/// One light chosen by `u_light` and sampled by `u` from the point `p` in a medium:
/// `None` when the sample carries nothing (no light, zero density or radiance).
#[inline]
pub fn sample_light_from_medium(
    scene: &Scene,
    p: Vec3A,
    u_light: f32,
    u: Vec2,
) -> Option<MediumLightSample> {
    // No surface: the tree's bound leaves out the receiver's cosine.
    let (light, pmf) = scene.choose_light(p, Vec3A::ZERO, u_light)?;
    let ls = scene.lights[light].sample_li(p, u)?;
    let le = scene.light_sample_radiance(light, &ls);
    let pdf = pmf * ls.pdf;
    if pdf.is_nan() || pdf <= 0.0 || le == Color::ZERO {
        return None;
    }
    let target = offset_ray_origin(ls.point, ls.point_error, ls.normal, p - ls.point);
    let shadow = Ray {
        origin: p,
        dir: target - p,
        t_max: 1.0 - SHADOW_EPSILON,
    };
    Some(MediumLightSample {
        light,
        wi: ls.wi,
        le,
        pdf,
        shadow,
    })
}

/// Density with which light sampling at `p` (shading normal `n`, zero in a medium: the
/// same as [`sample_light`] or [`sample_light_from_medium`] was given there) would have
/// chosen the point `hit` (zero when it is not on a light).
#[inline]
pub fn light_pdf(scene: &Scene, p: Vec3A, n: Vec3A, hit: &SurfaceHit) -> f32 {
    let Some(index) = scene.light_of_prim(hit.prim) else {
        return 0.0;
    };
    let pmf = scene.light_pmf(p, n, index);
    if pmf == 0.0 {
        return 0.0;
    }
    pmf * scene.lights[index].pdf_li(p, hit.p, hit.n)
}

/// Veach's power heuristic (beta = 2) for two strategies' (count-weighted) densities.
#[inline]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let (a, b) = (pdf_a * pdf_a, pdf_b * pdf_b);
    if a + b == 0.0 {
        0.0
    } else if a.is_infinite() {
        1.0
    } else {
        a / (a + b)
    }
}
