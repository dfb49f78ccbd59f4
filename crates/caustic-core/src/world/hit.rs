//! What an integrator learns where a ray meets a surface.

use crate::Color;
use crate::geometry::Ray;
use crate::material::{Bsdf, BsdfSample, TransportMode};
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
    /// Unit shading normal (interpolated for smooth meshes, tilted by a normal or bump
    /// map and then bent for the ray, `world::shading_normal`), on the same side as `n`.
    pub ns: Vec3A,
    /// True where a normal or bump map tilted `ns`: BSDF samples on the wrong side of the
    /// geometric surface are then rejected ([`SurfaceHit::keeps_side`]).
    pub mapped: bool,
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
    /// False where `wi` leaves on one side of the shading surface and the other of the
    /// geometric one, at a hit whose normal a map tilted: a reflection that would go
    /// through the surface, or a refraction that would stay in front of it. pbrt-v3's
    /// `BSDF::f` (sec. 9.1) decides reflection against transmission by the geometric
    /// normal for the same reason: light must not leak through a surface. Always true
    /// where no map tilted the normal (smooth meshes keep what they did before maps).
    #[inline]
    pub fn keeps_side(&self, wi: Vec3A) -> bool {
        !self.mapped || (wi.dot(self.ns) > 0.0) == (wi.dot(self.n) > 0.0)
    }

    /// [`Bsdf::sample`] in this hit's shading frame, `None` where the sample ends on the
    /// wrong side ([`SurfaceHit::keeps_side`]).
    #[inline]
    pub fn sample_bsdf(&self, bsdf: &Bsdf, wo: Vec3A, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let s = bsdf.sample(wo, self.ns, self.front_face, u_lobe, u)?;
        self.keeps_side(s.wi).then_some(s)
    }

    /// [`Bsdf::sample_mode`] in this hit's frames, `None` where the sample ends on the
    /// wrong side ([`SurfaceHit::keeps_side`]).
    #[inline]
    pub fn sample_bsdf_mode(
        &self,
        bsdf: &Bsdf,
        wo: Vec3A,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        let s = bsdf.sample_mode(wo, self.ns, self.n, self.front_face, u_lobe, u, mode)?;
        self.keeps_side(s.wi).then_some(s)
    }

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
