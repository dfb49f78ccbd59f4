//! Texture coordinates and base colours: the lookups [`Scene`](super::Scene) makes at hits
//! and the mean emission of a textured emitter.

use crate::Color;
use crate::material::{Bsdf, Conductor};
use crate::sampling::uniform_triangle;
use crate::texture::Texture;
use glam::{Vec2, Vec3A};

/// Texture coordinates on a sphere at outward unit normal `n`: u around the y axis, v from
/// the north pole (v = 0, the top row of an image) to the south pole.
#[inline]
pub(super) fn sphere_uv(n: Vec3A) -> Vec2 {
    Vec2::new(
        0.5 + n.z.atan2(n.x) / std::f32::consts::TAU,
        n.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
    )
}

/// The scattering model with its reflectance multiplied by a base-colour texture value.
#[inline]
pub(super) fn tinted(bsdf: Bsdf, c: Color) -> Bsdf {
    let c = c.clamp(Color::ZERO, Color::ONE);
    match bsdf {
        Bsdf::Diffuse { albedo } => Bsdf::Diffuse { albedo: albedo * c },
        Bsdf::Plastic { kd, ks, exponent } => Bsdf::Plastic {
            kd: kd * c,
            ks,
            exponent,
        },
        Bsdf::Reflective { tint, exponent } => Bsdf::Reflective {
            tint: tint * c,
            exponent,
        },
        Bsdf::Conductor(m) => Bsdf::Conductor(Conductor {
            tint: m.tint * c,
            ..m
        }),
        t @ (Bsdf::Transmissive { .. } | Bsdf::RoughDielectric { .. }) => t,
    }
}

/// The texture coordinates of a triangle of a mesh that has none, at barycentrics `b`: the
/// barycentrics (b1, b2), so that vertices 0, 1, 2 sit at (0, 0), (1, 0), (0, 1) of the
/// image. One rule for every lookup (hits, light samples, photons, the mean below), as
/// docs/import.md says.
#[inline]
pub(super) fn uv_without_coordinates(b: [f32; 3]) -> Vec2 {
    Vec2::new(b[1], b[2])
}

/// The mean of an emission texture over a triangle of a mesh (stratified samples, more
/// for triangles that cover more texels), the texture read with the triangle's texture
/// coordinates, or [`uv_without_coordinates`] when the mesh has none.
pub(super) fn mean_over_triangle(t: &Texture, uvs: &[crate::Vec2], idx: &[u32; 3]) -> Color {
    let uv = idx
        .iter()
        .map(|&k| uvs.get(k as usize).copied())
        .collect::<Option<Vec<_>>>()
        .unwrap_or_else(|| {
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
                .map(uv_without_coordinates)
                .to_vec()
        });
    let texels = 0.5
        * (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]).abs()
        * (t.image.width as f32 * t.image.height as f32);
    let m = (texels.sqrt().ceil() as usize).clamp(1, 8);
    let mut sum = Color::ZERO;
    for i in 0..m {
        for j in 0..m {
            let u = Vec2::new((i as f32 + 0.5) / m as f32, (j as f32 + 0.5) / m as f32);
            let b = uniform_triangle(u);
            sum += t.color(uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2]);
        }
    }
    sum / (m * m) as f32
}
