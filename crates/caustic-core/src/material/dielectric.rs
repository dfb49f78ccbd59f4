//! Reflection and refraction at a smooth interface, with the exact Fresnel reflectance of
//! unpolarised light.

use glam::Vec3A;

/// Mirror direction of `wo` about `n`: R = 2 (n . wo) n - wo.
#[inline]
pub fn reflect(wo: Vec3A, n: Vec3A) -> Vec3A {
    2.0 * wo.dot(n) * n - wo
}

/// Refracted direction of `wo` (pointing away from the surface, on the side of `n`) into
/// the medium behind `n`, with `eta` = (index behind) / (index in front).
/// `None` on total internal reflection.
#[inline]
pub fn refract(wo: Vec3A, n: Vec3A, eta: f32) -> Option<Vec3A> {
    let cos_i = wo.dot(n);
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wo / eta + (cos_i / eta - cos_t) * n)
}

/// Fresnel reflectance for light meeting the interface at cosine `cos_i` (>= 0) from the
/// side of relative index `eta` = (index behind) / (index in front).
#[inline]
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parallel = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perpendicular = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parallel * r_parallel + r_perpendicular * r_perpendicular)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_incidence_matches_the_closed_form() {
        // ((n - 1) / (n + 1))^2 = 0.04 for n = 1.5, from either side.
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-6);
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        let critical = (1.0f32 / 1.5).asin();
        let just_below = (critical - 0.01).cos();
        let just_above = (critical + 0.01).cos();
        assert!(fresnel_dielectric(just_below, 1.0 / 1.5) < 1.0);
        assert_eq!(fresnel_dielectric(just_above, 1.0 / 1.5), 1.0);
        let wo = Vec3A::new((critical + 0.01).sin(), 0.0, just_above);
        assert!(refract(wo, Vec3A::Z, 1.0 / 1.5).is_none());
    }

    #[test]
    fn refraction_obeys_snell() {
        let theta_i = 0.7f32;
        let wo = Vec3A::new(theta_i.sin(), 0.0, theta_i.cos());
        let wt = refract(wo, Vec3A::Z, 1.5).unwrap();
        assert!((wt.length() - 1.0).abs() < 1e-6);
        let sin_t = (wt.x * wt.x + wt.y * wt.y).sqrt();
        assert!((theta_i.sin() - 1.5 * sin_t).abs() < 1e-6);
        assert!(wt.z < 0.0 && wt.x < 0.0, "goes through, to the other side");
        let r = reflect(wo, Vec3A::Z);
        assert!((r - Vec3A::new(-wo.x, 0.0, wo.z)).length() < 1e-6);
    }

    #[test]
    fn brewster_angle_has_no_parallel_reflection() {
        // At Brewster's angle only the perpendicular part reflects.
        let theta_b = 1.5f32.atan();
        let cos_i = theta_b.cos();
        let cos_t = (1.0 - (theta_b.sin() / 1.5).powi(2)).sqrt();
        let r_perp = (cos_i - 1.5 * cos_t) / (cos_i + 1.5 * cos_t);
        assert!((fresnel_dielectric(cos_i, 1.5) - 0.5 * r_perp * r_perp).abs() < 1e-6);
    }
}
