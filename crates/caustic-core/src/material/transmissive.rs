//! Dielectrics: smooth glass (Fresnel chooses reflection or refraction, one ray) and the
//! glossy refraction: the same Fresnel choice, then a cos^n lobe about
//! the ideal reflected or refracted direction. A lobe direction that falls on the wrong
//! side of the surface carries zero weight.
//!
//! The glossy variant's value is f = F lobe(wi) / |cos| for reflection and
//! (1 - F) lobe(wi) / (eta^2 |cos|) for refraction, lobe the normalised Phong density, so
//! that sampling it has weight 1 (or 1/eta^2): it conserves energy, but it is not reciprocal
//! (F is taken at the outgoing direction, the lobe is about the ideal direction of the
//! outgoing one). Light paths therefore scatter by its adjoint f*(wo, wi) = f(wi, wo)
//! ([`TransportMode::Importance`]; Veach 1997, sec. 3.7), not by the radiance weight times
//! eta^2. The adjoint's refraction lobe is not where the radiance sampler puts its
//! directions (from inside beyond the critical angle that sampler never refracts, while
//! light from outside refracts into a broad lobe's tail there), so importance sampling
//! mixes in a cosine lobe on the far side ([`sample_importance`]).

use super::dielectric::{fresnel_dielectric, reflect, refract};
use super::glossy::sample_about;
use super::{BsdfSample, TransportMode};
use crate::geometry::Frame;
use crate::sampling::{cosine_hemisphere, phong_lobe_pdf};
use glam::{Vec2, Vec3A};
use std::f32::consts::FRAC_1_PI;

/// Share of the glossy dielectric's importance samples drawn from a cosine lobe on the far
/// side of the surface (defensive sampling, Hesterberg 1995): it covers the adjoint's
/// refraction where the radiance sampler has no density.
pub const IMPORTANCE_DEFENSIVE: f32 = 0.1;

/// Relative index (behind / in front) seen from the side `wo` is on.
#[inline]
fn relative_eta(ior: f32, wo: Vec3A, n_outward: Vec3A) -> f32 {
    if wo.dot(n_outward) >= 0.0 {
        ior
    } else {
        1.0 / ior
    }
}

/// Samples the interface. `n` is the shading normal facing `wo`; `entering` is true when
/// `wo` is outside the object. `u_lobe` chooses reflection or refraction. Smooth glass
/// draws the same directions in both modes, and in [`TransportMode::Importance`] its
/// refraction carries no 1/eta^2 (flux is not scaled; pbrt-v4's `DielectricBxDF`); the
/// glossy variant's importance samples come from [`sample_importance`].
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn sample(
    ior: f32,
    exponent: Option<f32>,
    wo: Vec3A,
    n: Vec3A,
    entering: bool,
    u_lobe: f32,
    u: Vec2,
    mode: TransportMode,
) -> Option<BsdfSample> {
    if let (TransportMode::Importance, Some(e)) = (mode, exponent) {
        return sample_importance(ior, e, wo, n, entering, u_lobe, u);
    }
    let eta = if entering { ior } else { 1.0 / ior };
    let cos_o = wo.dot(n);
    if cos_o <= 0.0 {
        return None;
    }
    let fr = fresnel_dielectric(cos_o, eta);
    let refracted = refract(wo, n, eta);
    let choose_reflection = refracted.is_none() || u_lobe < fr;
    let (ideal, p_branch) = match (choose_reflection, refracted) {
        (true, _) => (reflect(wo, n), if refracted.is_some() { fr } else { 1.0 }),
        (false, Some(wt)) => (wt, 1.0 - fr),
        (false, None) => unreachable!("refraction chosen only when it exists"),
    };
    let (wi, pdf) = match exponent {
        None => (ideal, p_branch),
        Some(e) => {
            let wi = sample_about(ideal, e, u);
            // Reflections stay on the side of wo, refractions cross.
            let side = wi.dot(n);
            if (choose_reflection && side <= 0.0) || (!choose_reflection && side >= 0.0) {
                return None;
            }
            (wi, p_branch * phong_lobe_pdf(ideal.dot(wi), e))
        }
    };
    // Smooth refraction scales radiance by 1/eta^2, not flux (pbrt-v4's DielectricBxDF).
    let weight = if choose_reflection || mode == TransportMode::Importance {
        1.0
    } else {
        1.0 / (eta * eta)
    };
    Some(BsdfSample {
        wi,
        weight: crate::Color::splat(weight),
        pdf,
        delta: exponent.is_none(),
        eta: if choose_reflection { 1.0 } else { eta },
    })
}

/// Importance sampling of the glossy variant's adjoint f*(wo, wi) = f(wi, wo) (`wo`
/// towards where the light came from, `n` the shading normal facing it): with probability
/// [`IMPORTANCE_DEFENSIVE`] a cosine lobe about `-n`, else the radiance sampler's
/// direction; weighted by f* |cos| / pdf with the mixture's pdf ([`pdf_importance`]),
/// which is zero where f* is.
#[inline]
pub fn sample_importance(
    ior: f32,
    e: f32,
    wo: Vec3A,
    n: Vec3A,
    entering: bool,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
    if wo.dot(n) <= 0.0 {
        return None;
    }
    let wi = if u_lobe < IMPORTANCE_DEFENSIVE {
        Frame::from_normal(-n).to_world(cosine_hemisphere(u))
    } else {
        let u_lobe = (u_lobe - IMPORTANCE_DEFENSIVE) / (1.0 - IMPORTANCE_DEFENSIVE);
        let mode = TransportMode::Radiance;
        sample(ior, Some(e), wo, n, entering, u_lobe, u, mode)?.wi
    };
    let outward = if entering { n } else { -n };
    let pdf = pdf_importance(ior, e, wo, wi, outward);
    // Zero where the adjoint vanishes (light from there does not refract to wo), which the
    // pdf still counts: the directions follow `pdf_importance` exactly.
    let weight = eval_pdf(ior, e, wi, wo, outward).0 * wi.dot(n).abs() / pdf;
    if !weight.is_finite() {
        return None;
    }
    let eta = if entering { ior } else { 1.0 / ior };
    Some(BsdfSample {
        wi,
        weight: crate::Color::splat(weight),
        pdf,
        delta: false,
        eta: if wi.dot(n) < 0.0 { eta } else { 1.0 },
    })
}

/// Solid-angle pdf of [`sample_importance`] producing `wi`.
#[inline]
pub fn pdf_importance(ior: f32, e: f32, wo: Vec3A, wi: Vec3A, n_outward: Vec3A) -> f32 {
    let n = if wo.dot(n_outward) >= 0.0 {
        n_outward
    } else {
        -n_outward
    };
    let far = (-wi.dot(n)).max(0.0) * FRAC_1_PI;
    (1.0 - IMPORTANCE_DEFENSIVE) * eval_pdf(ior, e, wo, wi, n_outward).1
        + IMPORTANCE_DEFENSIVE * far
}

/// Value f(wo, wi) of the glossy variant (zero for smooth glass, a delta).
/// `n_outward` is the object's outward shading normal.
#[inline]
pub fn eval(ior: f32, exponent: Option<f32>, wo: Vec3A, wi: Vec3A, n_outward: Vec3A) -> f32 {
    let Some(e) = exponent else { return 0.0 };
    let (value, _) = eval_pdf(ior, e, wo, wi, n_outward);
    value
}

/// Solid-angle pdf of [`sample`] producing `wi` (zero for smooth glass).
#[inline]
pub fn pdf(ior: f32, exponent: Option<f32>, wo: Vec3A, wi: Vec3A, n_outward: Vec3A) -> f32 {
    let Some(e) = exponent else { return 0.0 };
    eval_pdf(ior, e, wo, wi, n_outward).1
}

fn eval_pdf(ior: f32, e: f32, wo: Vec3A, wi: Vec3A, n_outward: Vec3A) -> (f32, f32) {
    let n = if wo.dot(n_outward) >= 0.0 {
        n_outward
    } else {
        -n_outward
    };
    let eta = relative_eta(ior, wo, n_outward);
    let cos_o = wo.dot(n);
    let cos_i = wi.dot(n);
    if cos_o <= 0.0 || cos_i == 0.0 {
        return (0.0, 0.0);
    }
    let fr = fresnel_dielectric(cos_o, eta);
    if cos_i > 0.0 {
        let refracts = refract(wo, n, eta).is_some();
        let p_branch = if refracts { fr } else { 1.0 };
        let lobe = phong_lobe_pdf(reflect(wo, n).dot(wi), e);
        (p_branch * lobe / cos_i, p_branch * lobe)
    } else {
        let Some(wt) = refract(wo, n, eta) else {
            return (0.0, 0.0);
        };
        let lobe = phong_lobe_pdf(wt.dot(wi), e);
        let p = (1.0 - fr) * lobe;
        (p / (eta * eta * -cos_i), p)
    }
}
