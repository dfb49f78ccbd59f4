//! Normal maps and bump maps: textures that tilt the shading normal (the frame they act in
//! is built at the hit, `world::shading_normal`).
//!
//! A normal map stores a tangent-space normal in its linear RGB: each channel in [0, 1]
//! maps to [-1, 1], x along the tangent (the direction of growing u), y along the
//! bitangent (towards the image's top, i.e. decreasing v, glTF's and Mitsuba 3's
//! convention) and z along the surface normal; `scale` multiplies x and y (glTF 2.0
//! specification, sec. 3.9.3, `normalTexture.scale`). A bump map stores a height: its
//! gradient tilts the normal as pbrt-v4's `BumpMap` does (Pharr, Jakob & Humphreys, 4th
//! ed., sec. 10.5.1).

use std::sync::Arc;

use glam::{Vec2, Vec3A};

use super::Texture;

/// Half a quantisation step of an 8-bit channel decoded to [-1, 1]: 8-bit images cannot
/// store 0.5, so a flat map is written as 128 (or 127), which decodes to +-1/255.
const FLAT_EPSILON: f32 = 1.0 / 255.0 + 1e-6;

/// A tangent-space normal map.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    /// The map, read linear (raw values).
    pub texture: Arc<Texture>,
    /// Multiplies the tangent-space x and y (1: the map as stored).
    pub scale: f32,
}

impl NormalMap {
    /// The tangent-space normal at `uv` (not normalised), or `None` where the map is flat:
    /// x and y both within half an 8-bit step of zero, so that a flat map leaves the
    /// shading normal exactly as it was.
    #[inline]
    pub fn tangent_normal(&self, uv: Vec2) -> Option<Vec3A> {
        let c = self.texture.sample(uv);
        let x = (c.x * 2.0 - 1.0) * self.scale;
        let y = (c.y * 2.0 - 1.0) * self.scale;
        let z = c.z * 2.0 - 1.0;
        if x.abs() <= FLAT_EPSILON * self.scale.abs().max(1.0)
            && y.abs() <= FLAT_EPSILON * self.scale.abs().max(1.0)
            && z > 0.0
        {
            return None;
        }
        Some(Vec3A::new(x, y, z))
    }
}

/// A bump map: a height field over the surface.
#[derive(Debug, Clone, PartialEq)]
pub struct BumpMap {
    /// The heights, read linear; a texel's height is the mean of its red, green and blue.
    pub texture: Arc<Texture>,
    /// World units of height per unit of texture value.
    pub scale: f32,
}

impl BumpMap {
    /// The height at `uv` (texture value times `scale`).
    #[inline]
    pub fn height(&self, uv: Vec2) -> f32 {
        let c = self.texture.sample(uv);
        (c.x + c.y + c.z) * (1.0 / 3.0) * self.scale
    }

    /// The steps in u and v of the finite differences: half a texel. pbrt-v4 takes half
    /// the ray differentials' footprint; caustic has no ray differentials, and half a texel
    /// is the footprint at which the bilinear lookup's gradient is exact.
    #[inline]
    pub fn steps(&self) -> Vec2 {
        Vec2::new(
            0.5 / self.texture.image.width as f32,
            0.5 / self.texture.image.height as f32,
        )
    }

    /// The height's derivatives (dh/du, dh/dv) at `uv` by forward differences (pbrt-v4's
    /// `BumpMap`), or `None` where both vanish (a flat height field leaves the shading
    /// normal exactly as it was).
    #[inline]
    pub fn gradient(&self, uv: Vec2) -> Option<Vec2> {
        let d = self.steps();
        let h = self.height(uv);
        // Differences within the rounding of the bilinear blend (t (1 - f) + t f need not
        // be t) are no slope: a constant height field is exactly flat.
        let tolerance = 8.0 * f32::EPSILON * h.abs();
        let difference = |h1: f32| {
            if (h1 - h).abs() <= tolerance {
                0.0
            } else {
                h1 - h
            }
        };
        let dh_du = difference(self.height(uv + Vec2::new(d.x, 0.0))) / d.x;
        let dh_dv = difference(self.height(uv + Vec2::new(0.0, d.y))) / d.y;
        (dh_du != 0.0 || dh_dv != 0.0).then_some(Vec2::new(dh_du, dh_dv))
    }
}

/// What tilts a material's shading normal.
#[derive(Debug, Clone, PartialEq)]
pub enum ShadingMap {
    /// A tangent-space normal map.
    Normal(NormalMap),
    /// A height field.
    Bump(BumpMap),
}

impl ShadingMap {
    /// The texture it reads.
    pub fn texture(&self) -> &Arc<Texture> {
        match self {
            ShadingMap::Normal(m) => &m.texture,
            ShadingMap::Bump(m) => &m.texture,
        }
    }
}
