//! Dielectrics: smooth glass (Fresnel chooses reflection or refraction, one ray) and the
//! glossy refraction: the same Fresnel choice, then a cos^n lobe about
//! the ideal reflected or refracted direction. A lobe direction that falls on the wrong
//! side of the surface carries zero weight.
//!
//! The glossy variant's value is f = F lobe(wi) / |cos| for reflection and
//! (1 - F) lobe(wi) / (eta^2 |cos|) for refraction, lobe the normalised Phong density, so
//! that sampling it has weight 1 (or 1/eta^2): it conserves energy, but it is not reciprocal
//! (F is taken at the outgoing direction).

use super::BsdfSample;
use super::dielectric::{fresnel_dielectric, reflect, refract};
use super::glossy::sample_about;
use crate::sampling::phong_lobe_pdf;
use glam::{Vec2, Vec3A};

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
/// `wo` is outside the object. `u_lobe` chooses reflection or refraction.
#[inline]
pub fn sample(
    ior: f32,
    exponent: Option<f32>,
    wo: Vec3A,
    n: Vec3A,
    entering: bool,
    u_lobe: f32,
    u: Vec2,
) -> Option<BsdfSample> {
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
    let radiance_scale = if choose_reflection {
        1.0
    } else {
        1.0 / (eta * eta)
    };
    Some(BsdfSample {
        wi,
        weight: crate::Color::splat(radiance_scale),
        pdf,
        delta: exponent.is_none(),
        eta: if choose_reflection { 1.0 } else { eta },
    })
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
