//! The acceleration structure of small scenes: every primitive's bounding box in
//! structure-of-arrays chunks of eight, all tested against the ray at once, then only the
//! primitives whose boxes the ray enters.
//!
//! A box test of four lanes costs about as much as a BVH node's, and a scene of a few dozen
//! primitives (a Cornell box: 14) needs several nodes per ray plus the traversal's set-up
//! and stack; here a ray pays one pass over the boxes.

use crate::geometry::{Bounds, Ray, gamma};
use glam::Vec3A;

/// Lanes per chunk: one SSE register per axis and side.
const LANES: usize = 4;

/// Four boxes, one array per axis and side.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
struct Chunk {
    lo: [[f32; LANES]; 3],
    hi: [[f32; LANES]; 3],
}

/// Bounding boxes of up to [`FlatBoxes::MAX`] primitives.
#[derive(Debug, Clone)]
pub struct FlatBoxes {
    chunks: Vec<Chunk>,
    /// One bit per real primitive (the last chunk's spare lanes stay clear).
    valid: u64,
}

impl FlatBoxes {
    /// The most primitives the candidate mask holds.
    pub const MAX: usize = 64;

    /// Boxes of `bounds` (at most [`FlatBoxes::MAX`]), in the given order.
    pub fn new(bounds: &[Bounds]) -> FlatBoxes {
        assert!(
            bounds.len() <= Self::MAX,
            "too many primitives for a flat layout"
        );
        let mut chunks = vec![
            Chunk {
                lo: [[0.0; LANES]; 3],
                hi: [[0.0; LANES]; 3],
            };
            bounds.len().div_ceil(LANES)
        ];
        for (i, b) in bounds.iter().enumerate() {
            let chunk = &mut chunks[i / LANES];
            for axis in 0..3 {
                chunk.lo[axis][i % LANES] = b.min[axis];
                chunk.hi[axis][i % LANES] = b.max[axis];
            }
        }
        let valid = if bounds.len() == 64 {
            u64::MAX
        } else {
            (1u64 << bounds.len()) - 1
        };
        FlatBoxes { chunks, valid }
    }

    /// One bit per primitive whose box the ray meets within `(0, ray.t_max)`.
    ///
    /// Conservative: the far slab distance is enlarged by pbrt-v4's 1 + 2 gamma(3) so that
    /// rounding never loses a flat box (an axis-aligned wall), and a box with a NaN slab
    /// distance (0 times infinity: a ray with a zero direction component whose origin lies
    /// on the box's face) is always a candidate.
    #[inline]
    pub fn candidates(&self, ray: &Ray) -> u64 {
        let inv = Vec3A::ONE / ray.dir;
        // Only an infinite inverse (a zero or subnormal direction component) can make a slab
        // distance NaN; other rays skip the check.
        if inv.is_finite() {
            self.candidates_with::<false>(ray, inv)
        } else {
            self.candidates_with::<true>(ray, inv)
        }
    }

    #[inline]
    fn candidates_with<const CHECK_NAN: bool>(&self, ray: &Ray, inv: Vec3A) -> u64 {
        let mut mask = 0u64;
        for (c, chunk) in self.chunks.iter().enumerate() {
            let bits = chunk_hits::<CHECK_NAN>(chunk, ray.origin, inv, ray.t_max);
            mask |= (bits as u64) << (c * LANES);
        }
        mask & self.valid
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.chunks.capacity() * std::mem::size_of::<Chunk>()
    }
}

/// Lane bits of the boxes of `chunk` that the ray (origin `o`, inverse direction `inv`)
/// meets in `(0, t_max)`; with `CHECK_NAN`, also those with a NaN slab distance.
///
/// The far distance is grown once, after the minimum over the axes: rounding is monotonic,
/// so that equals growing each axis's distance as pbrt does.
#[cfg(target_arch = "x86_64")]
#[inline]
fn chunk_hits<const CHECK_NAN: bool>(chunk: &Chunk, o: Vec3A, inv: Vec3A, t_max: f32) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY: SSE is part of x86_64; the loads read 16-byte-aligned [f32; 4] arrays.
    unsafe {
        let mut near = _mm_setzero_ps();
        let mut far = _mm_set1_ps(f32::INFINITY);
        let mut nan = _mm_setzero_ps();
        for axis in 0..3 {
            let o = _mm_set1_ps(o[axis]);
            let inv = _mm_set1_ps(inv[axis]);
            let t0 = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(chunk.lo[axis].as_ptr()), o), inv);
            let t1 = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(chunk.hi[axis].as_ptr()), o), inv);
            near = _mm_max_ps(_mm_min_ps(t0, t1), near);
            far = _mm_min_ps(_mm_max_ps(t0, t1), far);
            if CHECK_NAN {
                nan = _mm_or_ps(nan, _mm_cmpunord_ps(t0, t1));
            }
        }
        let grow = _mm_set1_ps(1.0 + 2.0 * gamma(3));
        far = _mm_min_ps(_mm_mul_ps(far, grow), _mm_set1_ps(t_max));
        let hit = _mm_cmple_ps(near, far);
        let hit = if CHECK_NAN { _mm_or_ps(hit, nan) } else { hit };
        _mm_movemask_ps(hit) as u32
    }
}

/// Lane bits of the boxes of `chunk` that the ray meets (portable version).
#[cfg(not(target_arch = "x86_64"))]
#[inline]
fn chunk_hits<const CHECK_NAN: bool>(chunk: &Chunk, o: Vec3A, inv: Vec3A, t_max: f32) -> u32 {
    let grow = 1.0 + 2.0 * gamma(3);
    let mut bits = 0;
    for lane in 0..LANES {
        let (mut near, mut far, mut nan) = (0.0f32, t_max, false);
        for axis in 0..3 {
            let t0 = (chunk.lo[axis][lane] - o[axis]) * inv[axis];
            let t1 = (chunk.hi[axis][lane] - o[axis]) * inv[axis];
            near = near.max(t0.min(t1));
            far = far.min(t0.max(t1) * grow);
            nan |= CHECK_NAN && (t0.is_nan() || t1.is_nan());
        }
        bits |= ((near <= far || nan) as u32) << lane;
    }
    bits
}
