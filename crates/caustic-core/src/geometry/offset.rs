//! Spawning rays from surfaces without self-intersection, at any scene scale.
//!
//! Each hit point carries a conservative bound on its floating-point error. A new ray
//! starts just outside that error box, along the geometric normal, on the side it leaves
//! towards (pbrt-v4, section 6.8.6). The offset scales with the coordinates, so a scene
//! scaled by 1e-3 or 1e4 behaves the same.

use super::{Ray, next_float_down, next_float_up};
use glam::Vec3A;

/// Shadow rays stop this fraction short of their target, so they do not hit the target.
pub const SHADOW_EPSILON: f32 = 1e-4;

/// Moves `p` (with absolute error bound `p_error`) off its surface of normal `n`, to the
/// side that `w` points to.
#[inline]
pub fn offset_ray_origin(p: Vec3A, p_error: Vec3A, n: Vec3A, w: Vec3A) -> Vec3A {
    let d = n.abs().dot(p_error);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// A ray leaving a surface point in direction `dir`.
#[inline]
pub fn spawn_ray(p: Vec3A, p_error: Vec3A, n: Vec3A, dir: Vec3A) -> Ray {
    Ray::new(offset_ray_origin(p, p_error, n, dir), dir)
}

/// A shadow ray from one surface point to another (or to a point light with zero error):
/// both ends are offset, and the segment stops just short of the target.
/// The direction is `to - from`, so the target sits at `t = 1`.
#[inline]
pub fn spawn_ray_to(
    from: Vec3A,
    from_error: Vec3A,
    from_n: Vec3A,
    to: Vec3A,
    to_error: Vec3A,
    to_n: Vec3A,
) -> Ray {
    let pf = offset_ray_origin(from, from_error, from_n, to - from);
    let pt = offset_ray_origin(to, to_error, to_n, pf - to);
    Ray {
        origin: pf,
        dir: pt - pf,
        t_max: 1.0 - SHADOW_EPSILON,
    }
}
