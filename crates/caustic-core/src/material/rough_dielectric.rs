//! A rough dielectric interface: GGX microfacet reflection and refraction (Walter,
//! Marschner, Li and Torrance 2007, "Microfacet Models for Refraction through Rough
//! Surfaces", eqs. 20-21 and 38-41), each microfacet a smooth Fresnel interface, sampled
//! through the normals visible from `wo` ([`Ggx::sample_visible`]); the structure of
//! pbrt-v4's rough `DielectricBxDF` (sec. 9.7), written anew.
//!
//! Directions are in the frame of the object's outward normal. With `eta` the relative
//! index seen from `wo` (inside over outside when `wo` is outside), the generalised half
//! vector of a refraction is m ~ eta wi + wo. In radiance transport refraction carries the
//! 1/eta^2 of radiance crossing an interface; the adjoint (light paths) does not, and it is
//! exactly `eval(wi, wo)` (Walter et al. 2007, eq. 22: f_t(wo, wi) / eta_i^2 =
//! f_t(wi, wo) / eta_o^2).

use super::dielectric::{fresnel_dielectric, reflect, refract};
use super::microfacet::Ggx;
use super::{BsdfSample, TransportMode};
use crate::Color;
use crate::geometry::Frame;
use glam::{Vec2, Vec3A};

/// The interface's generalised half vector for `o`, `i` (local, outward z), flipped to +z,
/// with the relative index `eta` seen from `o`; `None` where it is degenerate or a
/// microfacet would face away from either direction.
#[inline]
fn half_vector(ior: f32, o: Vec3A, i: Vec3A) -> Option<(Vec3A, f32, bool)> {
    if o.z == 0.0 || i.z == 0.0 {
        return None;
    }
    let reflection = o.z * i.z > 0.0;
    let eta = if o.z > 0.0 { ior } else { 1.0 / ior };
    let m = if reflection { o + i } else { o + eta * i };
    let m = m.try_normalize()?;
    let m = if m.z < 0.0 { -m } else { m };
    // A microfacet seen from its back by either direction contributes nothing.
    if m.dot(i) * i.z <= 0.0 || m.dot(o) * o.z <= 0.0 {
        return None;
    }
    Some((m, eta, reflection))
}

/// f(wo, wi) in radiance transport and the pdf with which [`sample`] draws `wi`, for local
/// directions about the outward normal.
#[inline]
fn eval_pdf_local(ior: f32, alpha: f32, o: Vec3A, i: Vec3A) -> (f32, f32) {
    let Some((m, eta, reflection)) = half_vector(ior, o, i) else {
        return (0.0, 0.0);
    };
    let ggx = Ggx::isotropic(alpha);
    let o_m = o.dot(m);
    let i_m = i.dot(m);
    // Fresnel at the microfacet, from the side of `o`.
    let fr = fresnel_dielectric(o_m.abs(), eta);
    let d = ggx.d(m);
    let g = ggx.g2(o, i);
    let visible = ggx.pdf_visible(o, m);
    if reflection {
        let f = fr * d * g / (4.0 * (o.z * i.z).abs());
        let pdf = fr * visible / (4.0 * o_m.abs());
        (f, pdf)
    } else {
        // Walter et al. eq. 21 with the Jacobian |i.m| / (i.m + o.m / eta)^2 of eq. 17,
        // in the form of pbrt-v4 (the index of `o` set to 1).
        let denom = (i_m + o_m / eta).powi(2);
        if denom == 0.0 {
            return (0.0, 0.0);
        }
        let t = 1.0 - fr;
        let f = t * d * g * (i_m * o_m).abs() / ((o.z * i.z).abs() * denom) / (eta * eta);
        let pdf = t * visible * i_m.abs() / denom;
        (f, pdf)
    }
}

/// The outward frame and the local directions.
#[inline]
fn local(n: Vec3A, front_face: bool) -> Frame {
    Frame::from_normal(if front_face { n } else { -n })
}

/// f(wo, wi) in radiance transport; `n` the shading normal on the side of `wo`,
/// `front_face` whether that is the outside.
#[inline]
pub fn eval(ior: f32, alpha: f32, wo: Vec3A, wi: Vec3A, n: Vec3A, front_face: bool) -> f32 {
    let frame = local(n, front_face);
    eval_pdf_local(ior, alpha, frame.to_local(wo), frame.to_local(wi)).0
}

/// Solid-angle pdf of [`sample`] producing `wi` (the same in both transport modes).
#[inline]
pub fn pdf(ior: f32, alpha: f32, wo: Vec3A, wi: Vec3A, n: Vec3A, front_face: bool) -> f32 {
    let frame = local(n, front_face);
    eval_pdf_local(ior, alpha, frame.to_local(wo), frame.to_local(wi)).1
}

/// Draws `wi`: a normal visible from `wo`, then reflection with the microfacet's Fresnel
/// reflectance, else refraction through it. In [`TransportMode::Importance`] the weight
/// is that of the adjoint, eta^2 times radiance's for a refraction.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn sample(
    ior: f32,
    alpha: f32,
    wo: Vec3A,
    n: Vec3A,
    front_face: bool,
    u_lobe: f32,
    u: Vec2,
    mode: TransportMode,
) -> Option<BsdfSample> {
    let frame = local(n, front_face);
    let o = frame.to_local(wo);
    if o.z == 0.0 {
        return None;
    }
    let ggx = Ggx::isotropic(alpha);
    let m = ggx.sample_visible(o, u);
    // The microfacet normal on the side of `o`.
    let m_o = if o.z < 0.0 { -m } else { m };
    let cos = o.dot(m_o);
    if cos <= 0.0 {
        return None;
    }
    let eta = if o.z > 0.0 { ior } else { 1.0 / ior };
    let fr = fresnel_dielectric(cos, eta);
    let reflected = u_lobe < fr;
    let i = if reflected {
        reflect(o, m_o)
    } else {
        refract(o, m_o, eta)?
    };
    // A direction on the wrong side for its branch has no weight (its density is not in
    // `pdf`, which counts each branch on its own side only).
    let refracted = i.z * o.z < 0.0;
    if refracted == reflected || i.z == 0.0 {
        return None;
    }
    let (f, pdf) = eval_pdf_local(ior, alpha, o, i);
    if pdf <= 0.0 || f <= 0.0 {
        return None;
    }
    let mut weight = f * i.z.abs() / pdf;
    if refracted && mode == TransportMode::Importance {
        weight *= eta * eta;
    }
    if !weight.is_finite() {
        return None;
    }
    Some(BsdfSample {
        wi: frame.to_world(i),
        weight: Color::splat(weight),
        pdf,
        delta: false,
        eta: if refracted { eta } else { 1.0 },
    })
}
