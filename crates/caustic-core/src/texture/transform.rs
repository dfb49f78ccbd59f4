//! Texture-coordinate transforms: glTF's `KHR_texture_transform` extension.

use glam::Vec2;

/// An affine map of texture coordinates, `uv' = T * R * S * uv` (the extension's order:
/// scale, then rotation, then offset).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvTransform {
    /// The first row of the 2x2 part and its translation: `u' = m[0] u + m[1] v + m[2]`.
    pub u_row: [f32; 3],
    /// The second row: `v' = m[0] u + m[1] v + m[2]`.
    pub v_row: [f32; 3],
}

impl UvTransform {
    /// The identity.
    pub const IDENTITY: UvTransform = UvTransform {
        u_row: [1.0, 0.0, 0.0],
        v_row: [0.0, 1.0, 0.0],
    };

    /// The extension's transform from its `offset`, `rotation` (radians) and `scale`. Its
    /// matrix, as the extension's README writes it (glTF's v points down, so a positive
    /// rotation turns the image counter-clockwise as seen):
    ///
    /// ```text
    /// | 1 0 ox |   |  cos r  sin r  0 |   | sx 0  0 |
    /// | 0 1 oy | * | -sin r  cos r  0 | * | 0  sy 0 |
    /// | 0 0 1  |   |  0      0      1 |   | 0  0  1 |
    /// ```
    pub fn khr(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Self {
        let (s, c) = rotation.sin_cos();
        UvTransform {
            u_row: [c * scale[0], s * scale[1], offset[0]],
            v_row: [-s * scale[0], c * scale[1], offset[1]],
        }
    }

    /// True for the identity (nothing to apply).
    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }

    /// The transformed coordinates.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let [a, b, c] = self.u_row;
        let [d, e, f] = self.v_row;
        Vec2::new(a * uv.x + b * uv.y + c, d * uv.x + e * uv.y + f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extensions_example_matrix() {
        // Scale first, then rotate, then offset: the point (1, 0) scaled by 2 is (2, 0),
        // rotated by 90 degrees it is (0, -2) (row two is -sin, cos), offset (0.5, 0.25).
        let t = UvTransform::khr([0.5, 0.25], std::f32::consts::FRAC_PI_2, [2.0, 3.0]);
        let p = t.apply(Vec2::new(1.0, 0.0));
        assert!((p - Vec2::new(0.5, -1.75)).length() < 1e-6, "{p}");
        let q = t.apply(Vec2::new(0.0, 1.0));
        // (0, 1) scaled is (0, 3), rotated (3, 0), offset (3.5, 0.25).
        assert!((q - Vec2::new(3.5, 0.25)).length() < 1e-6, "{q}");
        assert!(UvTransform::khr([0.0; 2], 0.0, [1.0; 2]).is_identity());
    }
}
