//! What an integrator learns where a ray meets a surface.

use crate::Color;
use crate::geometry::Ray;
use crate::material::Bsdf;
use glam::{Vec2, Vec3A};

/// Where a ray met a surface, with what shading needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Ray parameter.
    pub t: f32,
    /// The point on the surface.
    pub p: Vec3A,
    /// Absolute floating-point error bound of `p`, for spawning rays.
    pub p_error: Vec3A,
    /// Unit geometric normal, on the side the ray came from.
    pub n: Vec3A,
    /// Unit shading normal (interpolated for smooth meshes), on the same side as `n`.
    pub ns: Vec3A,
    /// True if the ray hit the side the surface's own normal (winding or outward) points to.
    pub front_face: bool,
    /// Texture coordinates (zero on a sphere whose material has no texture).
    pub uv: Vec2,
    /// The interpolated vertex colour multiplying the material's base colour; exactly
    /// [`Color::ONE`] (no multiplication) where the mesh has no vertex colours.
    pub vertex_color: Color,
    /// Material index.
    pub material: u32,
    /// Primitive index.
    pub prim: u32,
}

impl SurfaceHit {
    /// The transmittance of the segment `ray` travelled to reach this hit, when that
    /// segment lay inside an absorbing dielectric (the ray hit the back of a transmissive
    /// surface with non-zero absorption): Beer's law, `exp(-absorption * distance)`.
    /// `None` where nothing was absorbed, so that callers skip the multiplication.
    #[inline]
    pub fn interior_transmittance(&self, bsdf: &Bsdf, ray: &Ray) -> Option<Color> {
        match bsdf {
            Bsdf::Transmissive { absorption, .. }
                if !self.front_face && *absorption != Color::ZERO =>
            {
                Some((-*absorption * (self.t * ray.dir.length())).exp())
            }
            _ => None,
        }
    }
}
