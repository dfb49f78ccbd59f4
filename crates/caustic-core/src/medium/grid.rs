//! A heterogeneous medium from a density grid: voxel values trilinearly interpolated
//! inside an axis-aligned box (zero outside it), times constant coefficients, as pbrt-v4's
//! `GridMedium` and Mitsuba 3's `heterogeneous` medium with a `gridvolume` do.
//!
//! Voxel `(i, j, k)` of an `nx x ny x nz` grid sits at the centre of its cell, `min + (i +
//! 1/2, j + 1/2, k + 1/2) / n * (max - min)`, and lookups within half a voxel of a face
//! take the face's value (texture-style clamping; Mitsuba's convention for grids).
//!
//! Flights and transmittance track null collisions (`super::tracking`, shared with
//! [`super::Gradient`]), not against one majorant for the whole box but against a coarse grid of
//! majorants walked cell by cell with a 3-D DDA (Amanatides and Woo 1987), pbrt-v4's
//! `DDAMajorantIterator` (sec. 11.4.3): an empty region costs one step, not one tentative
//! collision per mean free path of the densest voxel. Memorylessness of the exponential
//! lets each cell's tracking start afresh at the cell's entry.

use super::FreeFlight;
use super::phase::HenyeyGreenstein;
use super::tracking::{Ratio, Spectral, Steps};
use crate::Color;
use crate::desc::limits::MAX_COORDINATE;
use crate::geometry::{Bounds, Ray};
use glam::Vec3A;
use std::sync::Arc;

/// Majorant cells per axis at most (fewer when the grid has fewer voxels).
const MAJORANT_CELLS: usize = 16;

/// A density grid over a box, with its majorant grid.
#[derive(Clone, PartialEq)]
pub struct DensityGrid {
    bounds: Bounds,
    res: [usize; 3],
    /// x fastest, then y, then z.
    values: Vec<f32>,
    majorant_res: [usize; 3],
    /// Per majorant cell, the largest density any point of the cell can take.
    majorants: Vec<f32>,
}

impl std::fmt::Debug for DensityGrid {
    /// The values as a digest (the scene hash formats descriptions; see
    /// [`crate::checkpoint::scene_hash`]).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DensityGrid")
            .field("bounds", &self.bounds)
            .field("res", &self.res)
            .field(
                "values",
                &crate::digest::array(self.values.len(), self.values.iter().map(|v| v.to_bits())),
            )
            .finish()
    }
}

impl DensityGrid {
    /// Whether a grid can span `bounds`: corners within [`MAX_COORDINATE`] of the origin,
    /// the low one below the high one on every axis. Every reader checks this before
    /// [`DensityGrid::new`].
    pub fn can_span(bounds: &Bounds) -> bool {
        let inside = |p: Vec3A| p.abs().max_element() <= MAX_COORDINATE;
        inside(bounds.min) && inside(bounds.max) && (bounds.max - bounds.min).min_element() > 0.0
    }

    /// A grid of `res` voxels (x fastest) over `bounds`. The caller has checked that
    /// `values` holds `res[0] * res[1] * res[2] > 0` finite values `>= 0` and that the grid
    /// [can span](DensityGrid::can_span) the box.
    pub fn new(bounds: Bounds, res: [usize; 3], values: Vec<f32>) -> DensityGrid {
        assert_eq!(values.len(), res.iter().product::<usize>());
        let majorant_res = res.map(|n| n.min(MAJORANT_CELLS));
        let mut grid = DensityGrid {
            bounds,
            res,
            values,
            majorant_res,
            majorants: vec![0.0; majorant_res.iter().product()],
        };
        grid.fill_majorants();
        grid
    }

    /// The box the grid spans.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// The largest density anywhere.
    pub fn max_density(&self) -> f32 {
        self.majorants.iter().fold(0.0, |a, &b| a.max(b))
    }

    fn voxel(&self, i: usize, j: usize, k: usize) -> f32 {
        self.values[(k * self.res[1] + j) * self.res[0] + i]
    }

    /// Each majorant cell takes the largest voxel whose value a point of the cell can
    /// interpolate: the voxels whose centres lie within one voxel of the cell.
    fn fill_majorants(&mut self) {
        let [mx, my, mz] = self.majorant_res;
        for cz in 0..mz {
            for cy in 0..my {
                for cx in 0..mx {
                    let range = |c: usize, m: usize, n: usize| {
                        // Cell c covers [c n / m, (c + 1) n / m) in voxel units; a voxel
                        // centre i + 1/2 influences points less than 1 away.
                        let lo = (c * n / m).saturating_sub(1);
                        let hi = ((c + 1) * n).div_ceil(m).min(n - 1);
                        lo..=hi
                    };
                    let mut max = 0.0f32;
                    for k in range(cz, mz, self.res[2]) {
                        for j in range(cy, my, self.res[1]) {
                            for i in range(cx, mx, self.res[0]) {
                                max = max.max(self.voxel(i, j, k));
                            }
                        }
                    }
                    self.majorants[(cz * my + cy) * mx + cx] = max;
                }
            }
        }
    }

    /// The density at `p`: trilinear between voxel centres, clamped at the faces, zero
    /// outside the box.
    pub fn density(&self, p: Vec3A) -> f32 {
        let b = self.bounds;
        if p.cmplt(b.min).any() || p.cmpgt(b.max).any() {
            return 0.0;
        }
        let u = (p - b.min) / (b.max - b.min);
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        let mut w = [0.0f32; 3];
        for axis in 0..3 {
            let n = self.res[axis];
            let x = (u[axis] * n as f32 - 0.5).clamp(0.0, (n - 1) as f32);
            let i = (x as usize).min(n - 1);
            lo[axis] = i;
            hi[axis] = (i + 1).min(n - 1);
            w[axis] = x - i as f32;
        }
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let row = |j: usize, k: usize| lerp(self.voxel(lo[0], j, k), self.voxel(hi[0], j, k), w[0]);
        let plane = |k: usize| lerp(row(lo[1], k), row(hi[1], k), w[1]);
        lerp(plane(lo[2]), plane(hi[2]), w[2])
    }

    /// Calls `visit(s0, s1, majorant)` for each majorant cell the ray `origin + s d` (unit
    /// `d`) crosses within lengths `[0, s_max]`, in order, until `visit` returns false.
    fn walk(
        &self,
        origin: Vec3A,
        d: Vec3A,
        s_max: f32,
        mut visit: impl FnMut(f32, f32, f32) -> bool,
    ) {
        let b = self.bounds;
        // The ray's entry and exit of the box (slabs).
        let inv = Vec3A::ONE / d;
        let t0 = (b.min - origin) * inv;
        let t1 = (b.max - origin) * inv;
        let (near, far) = (t0.min(t1), t0.max(t1));
        // NaN (a zero direction on the box's face) counts as no constraint.
        let enter = [near.x, near.y, near.z, 0.0]
            .into_iter()
            .filter(|v| !v.is_nan())
            .fold(0.0f32, f32::max);
        let exit = [far.x, far.y, far.z, s_max]
            .into_iter()
            .filter(|v| !v.is_nan())
            .fold(f32::INFINITY, f32::min);
        if enter >= exit {
            return;
        }
        let extent = b.max - b.min;
        let res = self.majorant_res;
        // Cell coordinates of the entry point, and per axis the step, the length to the
        // next cell boundary and the length across one cell.
        let p = (origin + d * enter - b.min) / extent;
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        let mut next = [f32::INFINITY; 3];
        let mut delta = [f32::INFINITY; 3];
        for axis in 0..3 {
            let n = res[axis] as f32;
            let c = ((p[axis] * n) as i64).clamp(0, res[axis] as i64 - 1);
            cell[axis] = c;
            let cell_len = extent[axis] / n;
            if d[axis] > 0.0 {
                step[axis] = 1;
                let boundary = b.min[axis] + (c + 1) as f32 * cell_len;
                next[axis] = (boundary - origin[axis]) / d[axis];
                delta[axis] = cell_len / d[axis];
            } else if d[axis] < 0.0 {
                step[axis] = -1;
                let boundary = b.min[axis] + c as f32 * cell_len;
                next[axis] = (boundary - origin[axis]) / d[axis];
                delta[axis] = -cell_len / d[axis];
            }
        }
        let mut s = enter;
        loop {
            let axis = if next[0] <= next[1] && next[0] <= next[2] {
                0
            } else if next[1] <= next[2] {
                1
            } else {
                2
            };
            let s_end = next[axis].min(exit);
            let index =
                ((cell[2] as usize * res[1]) + cell[1] as usize) * res[0] + cell[0] as usize;
            if s_end > s && !visit(s, s_end, self.majorants[index]) {
                return;
            }
            if next[axis] >= exit {
                return;
            }
            s = s_end.max(s);
            cell[axis] += step[axis];
            if cell[axis] < 0 || cell[axis] >= res[axis] as i64 {
                return;
            }
            next[axis] += delta[axis];
        }
    }
}

/// Coefficients at density 1 times a density grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Absorption coefficient per unit length where the density is 1.
    pub sigma_a: Color,
    /// Scattering coefficient per unit length where the density is 1.
    pub sigma_s: Color,
    /// The phase function.
    pub phase: HenyeyGreenstein,
    /// The densities (shared: media are cloned with their scene).
    pub density: Arc<DensityGrid>,
}

impl Grid {
    /// The scalar majorant at density 1: sigma_t's largest channel.
    #[inline]
    fn mu_unit(&self) -> f32 {
        (self.sigma_a + self.sigma_s).max_element()
    }

    /// A bound on sigma_t over the whole medium, per channel.
    pub fn majorant(&self) -> Color {
        (self.sigma_a + self.sigma_s) * self.density.max_density()
    }

    /// Walks the tentative collisions along `ray` over `(0, t_max)`, cell by majorant cell,
    /// calling `collide(rho, mu, rng)` with the density there and the cell's majorant; the
    /// ray parameter where tracking stopped ([`Steps::segment`]), or `None` when it passed
    /// the end.
    fn track<R: FnMut() -> f32>(
        &self,
        ray: &Ray,
        t_max: f32,
        rng: &mut R,
        mut collide: impl FnMut(f32, f32, &mut R) -> bool,
    ) -> Option<f32> {
        let len = ray.dir.length();
        let d = ray.dir / len;
        let mu_unit = self.mu_unit();
        let mut steps = Steps::default();
        let mut stopped = None;
        self.density
            .walk(ray.origin, d, t_max * len, |s0, s1, majorant| {
                let mu = mu_unit * majorant;
                if mu <= 0.0 {
                    return true;
                }
                let at = steps.segment(s0, s1, mu, rng, |s, rng| {
                    collide(self.density.density(ray.origin + d * s), mu, rng)
                });
                stopped = at.map(|s| s / len);
                stopped.is_none()
            });
        stopped
    }

    /// Ratio tracking over the ray's parameters `(0, t_max)`.
    pub fn transmittance(&self, ray: &Ray, t_max: f32, rng: &mut impl FnMut() -> f32) -> Color {
        let mut ratio = Ratio::new(self.sigma_a + self.sigma_s);
        let stopped = self.track(ray, t_max, rng, |rho, mu, _| ratio.collide(rho, mu));
        ratio.transmittance(stopped.is_some())
    }

    /// A free flight over `(0, t_max)` by delta (spectral) tracking.
    pub fn sample_free_flight(
        &self,
        ray: &Ray,
        t_max: f32,
        rng: &mut impl FnMut() -> f32,
    ) -> FreeFlight {
        let mut spectral = Spectral::new(self.sigma_a, self.sigma_s);
        let stopped = self.track(ray, t_max, rng, |rho, mu, rng| {
            spectral.collide(rho, mu, rng())
        });
        spectral.flight(stopped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Bounds {
        Bounds {
            min: Vec3A::ZERO,
            max: Vec3A::ONE,
        }
    }

    #[test]
    fn density_interpolates_between_voxel_centres_and_clamps_at_faces() {
        // Two voxels along x: centres at x = 0.25 (value 0) and 0.75 (value 1).
        let g = DensityGrid::new(unit_box(), [2, 1, 1], vec![0.0, 1.0]);
        let at = |x: f32| g.density(Vec3A::new(x, 0.5, 0.5));
        assert_eq!(at(0.1), 0.0);
        assert_eq!(at(0.25), 0.0);
        assert!((at(0.5) - 0.5).abs() < 1e-6);
        assert_eq!(at(0.75), 1.0);
        assert_eq!(at(0.95), 1.0);
        assert_eq!(at(1.5), 0.0);
    }

    #[test]
    fn majorants_bound_the_density_everywhere() {
        let res = [7, 5, 19];
        let values: Vec<f32> = (0..res.iter().product::<usize>())
            .map(|i| ((i * 2654435761) % 1000) as f32 / 1000.0 * (i % 3) as f32)
            .collect();
        let g = DensityGrid::new(unit_box(), res, values);
        let mut state = 1u64;
        let mut rng = || {
            state = crate::sampling::mix64(state);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..20000 {
            let p = Vec3A::new(rng(), rng(), rng());
            let mut bound = None;
            g.walk(p - Vec3A::X * 2.0, Vec3A::X, 4.0, |s0, s1, m| {
                if (s0..=s1).contains(&2.0) {
                    bound = Some(bound.map_or(m, |b: f32| b.max(m)));
                }
                true
            });
            let bound = bound.expect("the walk passes the point");
            assert!(g.density(p) <= bound, "{p}: {} > {bound}", g.density(p));
        }
    }

    #[test]
    fn the_walk_covers_the_box_part_of_the_ray_without_gaps() {
        let g = DensityGrid::new(unit_box(), [16, 16, 16], vec![1.0; 4096]);
        let origin = Vec3A::new(-0.3, 0.2, -0.1);
        let d = Vec3A::new(1.0, 0.37, 0.61).normalize();
        let mut last: Option<f32> = None;
        let mut covered = 0.0;
        g.walk(origin, d, 10.0, |s0, s1, _| {
            if let Some(end) = last {
                assert!((s0 - end).abs() < 1e-5, "gap between {end} and {s0}");
            }
            last = Some(s1);
            covered += s1 - s0;
            true
        });
        // The slabs give the box's chord exactly.
        let inv = Vec3A::ONE / d;
        let (t0, t1) = ((Vec3A::ZERO - origin) * inv, (Vec3A::ONE - origin) * inv);
        let chord = t0.max(t1).min_element() - t0.min(t1).max_element().max(0.0);
        assert!((covered - chord).abs() < 1e-4, "{covered} vs {chord}");
    }
}
