//! Four triangles stored for one ray test on all of them at once: the corners in
//! structure-of-arrays form (one 4-lane vector per corner and axis), the layout of Embree's
//! `Triangle4` (Wald et al., "Embree: A Kernel Framework for Efficient CPU Ray Tracing",
//! 2014), tested with the watertight algorithm of Woop, Benthin and Wald (JCGT 2013).
//!
//! The arithmetic is, lane by lane, that of [`Triangle::intersect`](crate::geometry::Triangle)
//! (same operations in the same order, no fused multiply-adds), so a packet finds exactly
//! the hits the scalar test finds: the watertightness argument carries over unchanged.

use crate::geometry::triangle::shear_axes;
use crate::geometry::{Ray, Triangle, gamma};
use glam::{BVec4A, Vec3A, Vec4};

/// Lanes of a packet.
pub const LANES: usize = 4;

/// Four triangles; unused lanes hold NaN corners, which no ray hits.
#[derive(Debug, Clone, Copy)]
pub struct Tri4 {
    /// `corners[v][axis]`: lane `i` holds corner `v` of triangle `i`.
    corners: [[Vec4; 3]; 3],
    /// The caller's primitive index per lane (`u32::MAX` in unused lanes).
    pub prims: [u32; LANES],
}

impl Tri4 {
    /// A packet of up to four triangles with their primitive indices.
    pub fn new(tris: &[(Triangle, u32)]) -> Tri4 {
        assert!(tris.len() <= LANES, "a packet holds at most four triangles");
        let mut corners = [[[f32::NAN; LANES]; 3]; 3];
        let mut prims = [u32::MAX; LANES];
        for (lane, (tri, prim)) in tris.iter().enumerate() {
            for (v, corner) in corners.iter_mut().enumerate() {
                for (axis, lanes) in corner.iter_mut().enumerate() {
                    lanes[lane] = tri.p[v][axis];
                }
            }
            prims[lane] = *prim;
        }
        Tri4 {
            corners: corners.map(|c| c.map(Vec4::from_array)),
            prims,
        }
    }

    /// Triangle `lane` (for a lane that holds one).
    pub fn triangle(&self, lane: usize) -> Triangle {
        let corner = |v: usize| {
            let [x, y, z] = self.corners[v].map(|a| a.to_array()[lane]);
            Vec3A::new(x, y, z)
        };
        Triangle {
            p: [corner(0), corner(1), corner(2)],
        }
    }

    /// The lanes hit in `(0, t_max)`: a bit per lane, with each lane's `t` and
    /// barycentrics.
    #[inline(always)]
    pub fn intersect(&self, ray: &ShearedRay, t_max: f32) -> PacketHits {
        let [kx, ky, kz] = ray.axes;
        // Corners relative to the origin, then in the ray's sheared frame (x, y across
        // the ray, z along it): x = d[kx] - sx d[kz], as the scalar test's matrix gives.
        let sheared = |v: usize| {
            let d = |axis: usize| self.corners[v][axis] - Vec4::splat(ray.origin[axis]);
            let (dx, dy, dz) = (d(kx), d(ky), d(kz));
            (dx - ray.sx * dz, dy - ray.sy * dz, ray.sz * dz)
        };
        let (ax, ay, az) = sheared(0);
        let (bx, by, bz) = sheared(1);
        let (cx, cy, cz) = sheared(2);
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        let zero = Vec4::ZERO;
        let on_edge = u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero);
        if on_edge.any() {
            (u, v, w) = edge_in_double(on_edge, [ax, ay, bx, by, cx, cy], [u, v, w]);
        }
        let negative = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
        let positive = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
        let det = u + v + w;
        let t_scaled = u * az + v * bz + w * cz;
        let limit = Vec4::splat(t_max) * det;
        let behind_neg = det.cmplt(zero) & (t_scaled.cmpge(zero) | t_scaled.cmplt(limit));
        let behind_pos = det.cmpgt(zero) & (t_scaled.cmple(zero) | t_scaled.cmpgt(limit));
        let rejected = (negative & positive) | det.cmpeq(zero) | behind_neg | behind_pos;
        // NaN lanes (unused ones) fail every comparison; `t < t_max` drops them below.
        if rejected.bitmask() == 0b1111 {
            return PacketHits::NONE;
        }
        let inv_det = Vec4::ONE / det;
        let t = t_scaled * inv_det;
        let mut hit = !rejected & t.cmplt(Vec4::splat(t_max));
        if !hit.any() {
            return PacketHits::NONE;
        }

        // Reject hits whose t is within its own rounding error of zero (pbrt-v4 6.8.7).
        let max3 = |a: Vec4, b: Vec4, c: Vec4| a.abs().max(b.abs()).max(c.abs());
        let max_zt = max3(az, bz, cz);
        let delta_z = Vec4::splat(gamma(3)) * max_zt;
        let max_xt = max3(ax, bx, cx);
        let max_yt = max3(ay, by, cy);
        let delta_x = Vec4::splat(gamma(5)) * (max_xt + max_zt);
        let delta_y = Vec4::splat(gamma(5)) * (max_yt + max_zt);
        let delta_e = Vec4::splat(2.0)
            * (Vec4::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = max3(u, v, w);
        let delta_t = Vec4::splat(3.0)
            * (Vec4::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
            * inv_det.abs();
        hit &= t.cmpgt(delta_t);
        PacketHits {
            mask: hit.bitmask(),
            t,
            b: [u * inv_det, v * inv_det, w * inv_det],
        }
    }
}

/// The edge functions of the lanes in `on_edge` recomputed in double precision: an edge
/// passes exactly through the ray, and only the exact sign decides which triangle owns it.
#[cold]
fn edge_in_double(on_edge: BVec4A, xy: [Vec4; 6], uvw: [Vec4; 3]) -> (Vec4, Vec4, Vec4) {
    let [ax, ay, bx, by, cx, cy] = xy.map(|a| a.to_array().map(f64::from));
    let mut out = uvw.map(|a| a.to_array());
    for lane in 0..LANES {
        if on_edge.bitmask() & (1 << lane) != 0 {
            let (ax, ay, bx, by, cx, cy) =
                (ax[lane], ay[lane], bx[lane], by[lane], cx[lane], cy[lane]);
            out[0][lane] = (cx * by - cy * bx) as f32;
            out[1][lane] = (ax * cy - ay * cx) as f32;
            out[2][lane] = (bx * ay - by * ax) as f32;
        }
    }
    let [u, v, w] = out.map(Vec4::from_array);
    (u, v, w)
}

/// What a packet test found.
#[derive(Debug, Clone, Copy)]
pub struct PacketHits {
    /// A bit per lane hit.
    pub mask: u32,
    /// Ray parameter per lane (meaningful where `mask` is set).
    pub t: Vec4,
    /// Barycentric weights per lane.
    pub b: [Vec4; 3],
}

impl PacketHits {
    const NONE: PacketHits = PacketHits {
        mask: 0,
        t: Vec4::ZERO,
        b: [Vec4::ZERO; 3],
    };

    /// Lane `lane`'s `t` and barycentrics.
    #[inline]
    pub fn lane(&self, lane: usize) -> (f32, [f32; 3]) {
        let b = self.b.map(|b| b.to_array()[lane]);
        (self.t.to_array()[lane], b)
    }
}

/// A ray prepared for many packet tests: the axis permutation and shear of the watertight
/// test, as in [`RayShear`](crate::geometry::triangle::RayShear).
#[derive(Debug, Clone, Copy)]
pub struct ShearedRay {
    origin: Vec3A,
    /// kx, ky, kz: kz the largest direction component, kx and ky chosen to keep winding.
    axes: [usize; 3],
    sx: Vec4,
    sy: Vec4,
    sz: Vec4,
}

impl ShearedRay {
    /// Prepares `ray` (its direction must not be zero).
    #[inline]
    pub fn new(ray: &Ray) -> ShearedRay {
        let dir = ray.dir;
        let [kx, ky, kz] = shear_axes(dir);
        ShearedRay {
            origin: ray.origin,
            axes: [kx, ky, kz],
            sx: Vec4::splat(dir[kx] / dir[kz]),
            sy: Vec4::splat(dir[ky] / dir[kz]),
            sz: Vec4::splat(1.0 / dir[kz]),
        }
    }
}
