//! The shading normal that normal and bump maps give a hit, and the bend that keeps it
//! usable: the one place every integrator's shading frame comes from
//! ([`Scene::surface_hit`](super::Scene::surface_hit) calls it).
//!
//! The tangent frame is that of the texture coordinates: dp/du and dp/dv of the triangle
//! (pbrt-v4's `Triangle::InteractionFromIntersection`, 4th ed. sec. 6.5.3) or of the
//! sphere's longitude-latitude mapping, the tangent made orthogonal to the shading normal
//! and the bitangent `n x t`, turned to point towards decreasing v (the image's top) so
//! that mirrored texture layouts read the map the right way round. A glTF `TANGENT`
//! (xyz, w the handedness) replaces the triangle's tangent where a mesh gives one.

use crate::texture::ShadingMap;
use glam::{Vec2, Vec3A, Vec4};

/// dp/du and dp/dv of a triangle with corners `p` and texture coordinates `uv` (pbrt-v4
/// sec. 6.5.3); for texture coordinates without area, two tangents of the geometric
/// normal `ng`.
pub fn triangle_tangents(p: [Vec3A; 3], uv: [Vec2; 3], ng: Vec3A) -> (Vec3A, Vec3A) {
    let (duv02, duv12) = (uv[0] - uv[2], uv[1] - uv[2]);
    let (dp02, dp12) = (p[0] - p[2], p[1] - p[2]);
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    let dpdu = (dp02 * duv12.y - dp12 * duv02.y) / det;
    let dpdv = (dp12 * duv02.x - dp02 * duv12.x) / det;
    if det.abs() < 1e-12
        || !dpdu.is_finite()
        || !dpdv.is_finite()
        || dpdu.cross(dpdv) == Vec3A::ZERO
    {
        let f = crate::geometry::Frame::from_normal(ng);
        return (f.s, -f.t);
    }
    (dpdu, dpdv)
}

/// dp/du and dp/dv of a sphere of radius `r` at outward unit normal `n`, for the mapping
/// of `texturing::sphere_uv` (u = 0.5 + atan2(z, x) / 2 pi, v = acos(y) / pi).
pub fn sphere_tangents(n: Vec3A, r: f32) -> (Vec3A, Vec3A) {
    let phi = n.z.atan2(n.x);
    let theta = n.y.clamp(-1.0, 1.0).acos();
    let (sp, cp) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let tau = std::f32::consts::TAU;
    let pi = std::f32::consts::PI;
    // At the poles dp/du vanishes: any tangent does.
    let dpdu = Vec3A::new(-sp, 0.0, cp) * (r * tau * st.max(1e-4));
    let dpdv = Vec3A::new(ct * cp, -st, ct * sp) * (r * pi);
    (dpdu, dpdv)
}

/// The normal `map` gives at `uv`, for the surface's own (not the ray's side) unit shading
/// normal `ns` and its tangents `dpdu`, `dpdv` (or a glTF `tangent`, xyz and handedness);
/// `None` where the map leaves `ns` as it is (flat there) or the result degenerates.
pub fn perturbed_normal(
    map: &ShadingMap,
    uv: Vec2,
    ns: Vec3A,
    dpdu: Vec3A,
    dpdv: Vec3A,
    tangent: Option<Vec4>,
) -> Option<Vec3A> {
    // Tangents in the plane of the shading normal.
    let in_plane = |v: Vec3A| v - ns * ns.dot(v);
    let n = match map {
        ShadingMap::Normal(m) => {
            let local = m.tangent_normal(uv)?;
            let (t, b) = match tangent {
                // glTF 2.0 sec. 3.7.2.1: bitangent = cross(normal, tangent.xyz) * w.
                Some(t4) => {
                    let t = in_plane(t4.truncate().into()).try_normalize()?;
                    (t, ns.cross(t) * t4.w.signum())
                }
                None => {
                    let t = in_plane(dpdu).try_normalize()?;
                    let b = ns.cross(t);
                    // Towards decreasing v, whatever the layout's handedness.
                    (t, if b.dot(dpdv) > 0.0 { -b } else { b })
                }
            };
            t * local.x + b * local.y + ns * local.z
        }
        ShadingMap::Bump(m) => {
            // pbrt-v4's BumpMap (sec. 10.5.1): dp/du + dh/du n, dp/dv + dh/dv n (the
            // term of the normal's own derivative is left out: zero on a flat triangle).
            let g = m.gradient(uv)?;
            let (su, sv) = (in_plane(dpdu), in_plane(dpdv));
            let n = (su + ns * g.x).cross(sv + ns * g.y);
            // Same side as the unbumped normal (cross(su, sv) may point either way).
            if n.dot(ns) < 0.0 { -n } else { n }
        }
    };
    n.try_normalize()
}

/// The smallest elevation above the geometric surface that [`bend`] gives the reflected
/// direction (the cosine with the geometric normal).
const MIN_REFLECTION_COS: f32 = 0.01;

/// Bends the shading normal `ns` for the outgoing direction `wo` so that the mirror
/// reflection of `wo` about it stays above the geometric surface (`ng` on the side of `wo`):
/// the "bent normal" of Keller et al. 2017 ("The Iray Light Transport Simulation and
/// Rendering System", appendix A.3). Where the reflection `r` of `wo` falls below (or too
/// close to) the surface, `r` is lifted to a small elevation above it and the normal
/// becomes the half vector of `wo` and the lifted `r`.
///
/// Why this and not Schüßler et al. 2017 (microfacet-based normal mapping): the bend is a
/// change of the frame alone, made once per hit, so every BSDF and every integrator keeps
/// its code (and a flat map stays exact); the microfacet model would need a BSDF of its
/// own around each material, with its own sampling, pdf and adjoint. What the bend
/// guarantees is what removes the black fringes: `wo` is always above the bent normal
/// (wo . ns > 0: it is a half vector of `wo`), so no BSDF refuses to scatter; samples that
/// still end on the wrong side of the geometric surface are rejected
/// ([`SurfaceHit::keeps_side`](super::SurfaceHit::keeps_side)).
pub fn bend(ns: Vec3A, ng: Vec3A, wo: Vec3A) -> Vec3A {
    let r = ns * (2.0 * wo.dot(ns)) - wo;
    let cos_r = r.dot(ng);
    if cos_r >= MIN_REFLECTION_COS {
        return ns;
    }
    // r's part in the tangent plane, tilted up to the minimum elevation.
    let flat = (r - ng * cos_r).normalize_or_zero();
    let sin_min = (1.0 - MIN_REFLECTION_COS * MIN_REFLECTION_COS).sqrt();
    let lifted = flat * sin_min + ng * MIN_REFLECTION_COS;
    (wo + lifted).try_normalize().unwrap_or(ng)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bend_keeps_the_reflection_above_and_wo_above_the_normal() {
        let ng = Vec3A::Z;
        for i in 0..400 {
            let a = i as f32 * 0.37;
            // Shading normals tilted up to 80 degrees, views down to 1 degree of grazing.
            let tilt = (i % 9) as f32 * 10.0_f32.to_radians();
            let ns = Vec3A::new(tilt.sin() * a.cos(), tilt.sin() * a.sin(), tilt.cos());
            let e = (1.0 + (i % 7) as f32 * 12.0).to_radians();
            let b = a * 1.7;
            let wo = Vec3A::new(e.cos() * b.cos(), e.cos() * b.sin(), e.sin());
            let bent = bend(ns, ng, wo);
            assert!((bent.length() - 1.0).abs() < 1e-4);
            assert!(wo.dot(bent) > 0.0, "wo below the bent normal: {ns} {wo}");
            let r = bent * (2.0 * wo.dot(bent)) - wo;
            assert!(r.dot(ng) > 0.5 * MIN_REFLECTION_COS, "{ns} {wo} {r}");
            // Unchanged where the reflection was above already.
            let r0 = ns * (2.0 * wo.dot(ns)) - wo;
            if r0.dot(ng) >= MIN_REFLECTION_COS {
                assert_eq!(bent, ns);
            }
        }
    }

    #[test]
    fn triangle_tangents_follow_the_texture_coordinates() {
        let p = [
            Vec3A::ZERO,
            Vec3A::new(2.0, 0.0, 0.0),
            Vec3A::new(0.0, 3.0, 0.0),
        ];
        let uv = [Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        let (dpdu, dpdv) = triangle_tangents(p, uv, Vec3A::Z);
        assert!((dpdu - Vec3A::new(2.0, 0.0, 0.0)).length() < 1e-6);
        assert!((dpdv - Vec3A::new(0.0, 3.0, 0.0)).length() < 1e-6);
        // No area in uv: a frame of the normal.
        let (a, b) = triangle_tangents(p, [Vec2::ZERO; 3], Vec3A::Z);
        assert!(a.dot(Vec3A::Z).abs() < 1e-6 && b.dot(Vec3A::Z).abs() < 1e-6);
        assert!(a.cross(b).length() > 0.5);
    }

    #[test]
    fn sphere_tangents_are_the_derivatives_of_its_mapping() {
        let r = 2.0;
        let n = Vec3A::new(0.3, 0.5, -0.6).normalize();
        let (dpdu, dpdv) = sphere_tangents(n, r);
        // Finite differences of the point at (u, v).
        let point = |u: f32, v: f32| {
            let phi = (u - 0.5) * std::f32::consts::TAU;
            let theta = v * std::f32::consts::PI;
            Vec3A::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ) * r
        };
        let u = 0.5 + n.z.atan2(n.x) / std::f32::consts::TAU;
        let v = n.y.acos() / std::f32::consts::PI;
        let h = 1e-3;
        let fu = (point(u + h, v) - point(u - h, v)) / (2.0 * h);
        let fv = (point(u, v + h) - point(u, v - h)) / (2.0 * h);
        assert!((fu - dpdu).length() < 1e-2 * dpdu.length(), "{fu} {dpdu}");
        assert!((fv - dpdv).length() < 1e-2 * dpdv.length(), "{fv} {dpdv}");
    }
}
