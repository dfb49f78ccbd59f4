//! Meshes generated in code, for tests and benchmarks that must not depend on files.

use super::MeshDesc;
use crate::Vec3;
use std::collections::HashMap;

/// A unit icosphere (centred at the origin) after `subdivisions` 4-to-1 splits:
/// 20 * 4^subdivisions triangles, wound counter-clockwise seen from outside.
pub fn icosphere(subdivisions: u32) -> MeshDesc {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| Vec3::from(p).normalize())
    .collect();
    let mut indices: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<Vec3>| {
            let key = (a.min(b), a.max(b));
            *midpoints.entry(key).or_insert_with(|| {
                let p = ((positions[a as usize] + positions[b as usize]) * 0.5).normalize();
                positions.push(p);
                positions.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(indices.len() * 4);
        for [a, b, c] in indices {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        indices = next;
    }
    let normals = positions.clone();
    MeshDesc {
        positions,
        normals,
        uvs: Vec::new(),
        colors: Vec::new(),
        tangents: Vec::new(),
        indices,
    }
}

/// An icosphere with its radius modulated by a few smooth bumps, so that a BVH over it
/// is not just a sphere's (rays meet silhouettes, concavities and overlaps).
pub fn bumpy_sphere(subdivisions: u32) -> MeshDesc {
    let mut mesh = icosphere(subdivisions);
    for p in &mut mesh.positions {
        let bump = 0.15 * (7.0 * p.x).sin() * (5.0 * p.y).cos() + 0.1 * (9.0 * p.z).sin();
        *p *= 1.0 + bump;
    }
    mesh.normals.clear();
    mesh
}

/// A bumpy UV sphere with about `triangles` triangles (2 rings x segments, segments =
/// 2 rings), for benchmarks that need a given size.
pub fn bumpy_uv_sphere(triangles: u32) -> MeshDesc {
    let rings = ((triangles as f32 / 4.0).sqrt().round() as u32).max(2);
    let segments = 2 * rings;
    let mut positions = Vec::with_capacity(((rings + 1) * segments) as usize);
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let p = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            let bump = 0.15 * (7.0 * p.x).sin() * (5.0 * p.y).cos() + 0.1 * (9.0 * p.z).sin();
            positions.push(p * (1.0 + bump));
        }
    }
    let at = |r: u32, s: u32| r * segments + s % segments;
    let mut indices = Vec::with_capacity((2 * rings * segments) as usize);
    for r in 0..rings {
        for s in 0..segments {
            // Triangles at the poles degenerate to zero area; keep the mesh simple and
            // skip them.
            if r > 0 {
                indices.push([at(r, s), at(r, s + 1), at(r + 1, s)]);
            }
            if r + 1 < rings {
                indices.push([at(r, s + 1), at(r + 1, s + 1), at(r + 1, s)]);
            }
        }
    }
    MeshDesc {
        positions,
        normals: Vec::new(),
        uvs: Vec::new(),
        colors: Vec::new(),
        tangents: Vec::new(),
        indices,
    }
}

/// A flat grid of `n` x `n` quads (2 n^2 triangles) over [-1, 1]^2 in the plane y = 0,
/// facing +y.
pub fn grid(n: u32) -> MeshDesc {
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(
                -1.0 + 2.0 * i as f32 / n as f32,
                0.0,
                -1.0 + 2.0 * j as f32 / n as f32,
            ));
        }
    }
    let mut indices = Vec::with_capacity((2 * n * n) as usize);
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            indices.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            indices.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    MeshDesc {
        positions,
        normals: Vec::new(),
        uvs: Vec::new(),
        colors: Vec::new(),
        tangents: Vec::new(),
        indices,
    }
}

/// The six faces of the unit cube [0, 1]^3 as quads (12 triangles sharing 8 corners),
/// wound counter-clockwise seen from inside: a closed room.
pub fn unit_cube() -> MeshDesc {
    let positions = (0..8u32)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32))
        .collect();
    let faces = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let indices = faces
        .iter()
        .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
        .collect();
    MeshDesc {
        positions,
        normals: Vec::new(),
        uvs: Vec::new(),
        colors: Vec::new(),
        tangents: Vec::new(),
        indices,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_cube_is_closed_and_faces_inward() {
        let m = unit_cube();
        assert_eq!(m.indices.len(), 12);
        let centre = Vec3::splat(0.5);
        let mut edges = HashMap::new();
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let n = (b - a).cross(c - a);
            assert!(n.dot(centre - a) > 0.0, "outward triangle {t:?}");
            for (u, v) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((u.min(v), u.max(v))).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2), "not closed");
    }

    #[test]
    fn icosphere_is_closed_and_outward() {
        let m = icosphere(2);
        assert_eq!(m.indices.len(), 320);
        let mut edges = HashMap::new();
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0, "inward triangle");
            for (u, v) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((u.min(v), u.max(v))).or_insert(0) += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2), "every edge shared by two");
    }

    #[test]
    fn bumpy_uv_sphere_has_about_the_asked_size() {
        for n in [10_000u32, 100_000] {
            let m = bumpy_uv_sphere(n);
            let got = m.indices.len() as f32;
            assert!((got / n as f32 - 1.0).abs() < 0.05, "{n}: {got}");
        }
    }

    #[test]
    fn grid_faces_up() {
        let m = grid(3);
        assert_eq!(m.indices.len(), 18);
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).y > 0.0);
        }
    }
}
