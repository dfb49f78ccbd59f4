//! Triangles with the watertight ray test of Woop, Benthin and Wald, "Watertight
//! Ray/Triangle Intersection" (JCGT 2013): rays through a shared edge or vertex hit one
//! of the triangles, never neither. The conservative `t` bound follows pbrt-v4.

use super::{Ray, gamma};
use glam::{DVec3, Mat3A, Vec3A};

/// A triangle's three corners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// Corners in winding order; the geometric normal is (p1 - p0) x (p2 - p0).
    pub p: [Vec3A; 3],
}

/// Per-ray set-up of the watertight test: the axis permutation and shear that map the ray
/// onto +z, as one matrix, so that transforming a vertex is three multiply-adds instead of
/// indexing by axis. (Its columns hold only 0, 1 and the shear factors, so the products are
/// bit for bit those of the paper's permute-then-shear.)
#[derive(Debug, Clone, Copy)]
pub struct RayShear {
    m: Mat3A,
}

impl RayShear {
    /// Prepares `dir` (which must not be zero) for many triangle tests.
    #[inline]
    pub fn new(dir: Vec3A) -> Self {
        let [kx, ky, kz] = shear_axes(dir);
        let (sx, sy, sz) = (dir[kx] / dir[kz], dir[ky] / dir[kz], 1.0 / dir[kz]);
        let mut cols = [Vec3A::ZERO; 3];
        cols[kx] = Vec3A::X;
        cols[ky] = Vec3A::Y;
        cols[kz] = Vec3A::new(-sx, -sy, sz);
        RayShear {
            m: Mat3A::from_cols(cols[0], cols[1], cols[2]),
        }
    }
}

/// The watertight test's axes for direction `dir`: `kz` its largest component, `kx` and `ky`
/// the other two, swapped when `dir[kz]` is negative so that the winding is kept.
#[inline]
pub fn shear_axes(dir: Vec3A) -> [usize; 3] {
    let a = dir.abs();
    let kz = if a.x > a.y {
        if a.x > a.z { 0 } else { 2 }
    } else if a.y > a.z {
        1
    } else {
        2
    };
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if dir[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    [kx, ky, kz]
}

/// Where a ray met a triangle: distance and barycentric weights of p0, p1, p2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter.
    pub t: f32,
    /// Barycentric weights (b0 + b1 + b2 = 1).
    pub b: [f32; 3],
}

impl Triangle {
    /// The ray's hit in `(0, ray.t_max)`, if any. `shear` is `RayShear::new(ray.dir)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, shear: &RayShear) -> Option<TriangleHit> {
        // Vertices in the ray's sheared frame: x, y across the ray, z scaled along it.
        let a = shear.m * (self.p[0] - ray.origin);
        let b = shear.m * (self.p[1] - ray.origin);
        let c = shear.m * (self.p[2] - ray.origin);
        let (ax, ay) = (a.x, a.y);
        let (bx, by) = (b.x, b.y);
        let (cx, cy) = (c.x, c.y);
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // An edge passes exactly through the ray: decide in double precision.
            let (ax, ay, bx, by, cx, cy) = (
                ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
            );
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let (az, bz, cz) = (a.z, b.z, c.z);
        let t_scaled = u * az + v * bz + w * cz;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < ray.t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > ray.t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if t.is_nan() || t >= ray.t_max {
            return None;
        }

        // Reject hits whose t is within its own rounding error of zero (pbrt-v4 6.8.7).
        let max_zt = az.abs().max(bz.abs()).max(cz.abs());
        let delta_z = gamma(3) * max_zt;
        let max_xt = ax.abs().max(bx.abs()).max(cx.abs());
        let max_yt = ay.abs().max(by.abs()).max(cy.abs());
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = u.abs().max(v.abs()).max(w.abs());
        let delta_t =
            3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            return None;
        }
        Some(TriangleHit {
            t,
            b: [u * inv_det, v * inv_det, w * inv_det],
        })
    }

    /// The hit point from barycentrics, and its absolute error bound.
    #[inline]
    pub fn surface_point(&self, b: [f32; 3]) -> (Vec3A, Vec3A) {
        let terms = [self.p[0] * b[0], self.p[1] * b[1], self.p[2] * b[2]];
        let p = terms[0] + terms[1] + terms[2];
        let abs_sum = terms[0].abs() + terms[1].abs() + terms[2].abs();
        (p, gamma(7) * abs_sum)
    }

    /// The unnormalised geometric normal (length = twice the area).
    #[inline]
    pub fn cross(&self) -> Vec3A {
        (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0])
    }

    /// Area, computed in double precision so that thin triangles are not rounded to zero.
    pub fn area(&self) -> f32 {
        let d = |v: Vec3A| DVec3::new(v.x as f64, v.y as f64, v.z as f64);
        let (a, b, c) = (d(self.p[0]), d(self.p[1]), d(self.p[2]));
        (0.5 * (b - a).cross(c - a).length()) as f32
    }
}
