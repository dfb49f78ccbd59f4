//! The uniform hash grid over one pass's visible points (Hachisuka & Jensen 2009, sec. 4;
//! pbrt-v3 sec. 16.2.3): each point is entered in every cell its search ball overlaps, so a
//! photon looks in its own cell only. Cells are twice the largest radius wide (a ball
//! overlaps at most 2 x 2 x 2 of them) and hash into as many buckets as there are points
//! (rounded up to a power of two), filled by a counting sort: the memory is bounded by the
//! pixels, not the photons.

use glam::Vec3A;

/// A visible point's entry: its index and the cell it is entered in (buckets are shared
/// by cells that hash alike).
#[derive(Debug, Clone, Copy)]
struct Entry {
    point: u32,
    cell: [i32; 3],
}

/// Bytes of one grid entry.
pub const ENTRY_BYTES: usize = std::mem::size_of::<Entry>();

/// The grid of one pass.
#[derive(Debug, Clone)]
pub struct Grid {
    origin: Vec3A,
    inv_cell: f32,
    mask: u32,
    /// Bucket `b` holds `entries[starts[b]..starts[b + 1]]`.
    starts: Vec<u32>,
    entries: Vec<Entry>,
}

/// Spatial hash of a cell (Teschner et al. 2003, as pbrt-v3 uses).
#[inline]
fn hash(c: [i32; 3]) -> u32 {
    (c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791)
}

impl Grid {
    /// The grid of `points` (position and search radius each; at most `u32::MAX`).
    pub fn build(points: &[(Vec3A, f32)]) -> Grid {
        let max_radius = points.iter().map(|p| p.1).fold(0.0f32, f32::max);
        let origin = points
            .iter()
            .map(|&(p, r)| p - Vec3A::splat(r))
            .fold(Vec3A::splat(f32::INFINITY), Vec3A::min);
        let cell = 2.0 * max_radius;
        let inv_cell = if cell > 0.0 && cell.is_finite() {
            1.0 / cell
        } else {
            0.0
        };
        let buckets = points.len().max(1).next_power_of_two().min(1 << 30);
        let mut grid = Grid {
            origin: if points.is_empty() {
                Vec3A::ZERO
            } else {
                origin
            },
            inv_cell,
            mask: buckets as u32 - 1,
            starts: vec![0; buckets + 1],
            entries: Vec::new(),
        };
        // Counting sort: count per bucket, prefix sums, then place in point order.
        let mut cells = Vec::with_capacity(points.len() * 8);
        for (i, &(p, r)) in points.iter().enumerate() {
            let lo = grid.cell_of(p - Vec3A::splat(r));
            let hi = grid.cell_of(p + Vec3A::splat(r));
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        cells.push(Entry {
                            point: i as u32,
                            cell: [x, y, z],
                        });
                    }
                }
            }
        }
        for e in &cells {
            let b = grid.bucket(e.cell);
            grid.starts[b + 1] += 1;
        }
        for b in 0..buckets {
            grid.starts[b + 1] += grid.starts[b];
        }
        let mut next = grid.starts.clone();
        let mut entries = vec![
            Entry {
                point: 0,
                cell: [0; 3]
            };
            cells.len()
        ];
        for e in cells {
            let b = grid.bucket(e.cell);
            entries[next[b] as usize] = e;
            next[b] += 1;
        }
        grid.entries = entries;
        grid
    }

    #[inline]
    fn cell_of(&self, p: Vec3A) -> [i32; 3] {
        // `as` saturates: far outside the grid every point maps to a border cell, and the
        // distance test sorts them out. Monotone in `p`, so a photon within a ball lands
        // in one of the cells the ball was entered in.
        let c = ((p - self.origin) * self.inv_cell).floor();
        [c.x as i32, c.y as i32, c.z as i32]
    }

    #[inline]
    fn bucket(&self, c: [i32; 3]) -> usize {
        (hash(c) & self.mask) as usize
    }

    /// Calls `f` with every point entered in the cell of `p`, each once, in build order:
    /// the candidates whose ball may hold `p` (the caller tests the distance).
    #[inline]
    pub fn for_each_candidate(&self, p: Vec3A, mut f: impl FnMut(u32)) {
        let c = self.cell_of(p);
        let b = self.bucket(c);
        let (start, end) = (self.starts[b] as usize, self.starts[b + 1] as usize);
        for e in &self.entries[start..end] {
            if e.cell == c {
                f(e.point);
            }
        }
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.starts.len() * 4 + self.entries.len() * std::mem::size_of::<Entry>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_ball_that_holds_a_point_once() {
        let mut points = Vec::new();
        for i in 0..200u32 {
            let f = |k: u32| ((i.wrapping_mul(2_654_435_761).rotate_left(k)) % 1000) as f32 / 500.0;
            points.push((Vec3A::new(f(0), f(7), f(13)), 0.05 + f(21) * 0.05));
        }
        let grid = Grid::build(&points);
        for j in 0..500u32 {
            let g = |k: u32| ((j.wrapping_mul(40_503).rotate_left(k)) % 1000) as f32 / 480.0;
            let q = Vec3A::new(g(3), g(11), g(17));
            let mut found = Vec::new();
            grid.for_each_candidate(q, |i| {
                let (p, r) = points[i as usize];
                if p.distance_squared(q) <= r * r {
                    found.push(i);
                }
            });
            let expected: Vec<u32> = (0..points.len() as u32)
                .filter(|&i| {
                    let (p, r) = points[i as usize];
                    p.distance_squared(q) <= r * r
                })
                .collect();
            let mut sorted = found.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), found.len(), "a point found twice");
            assert_eq!(sorted, expected);
        }
    }
}
