//! Projection maps (Jensen 1996): for each light, which emission directions can reach a
//! specular (delta) object, so that caustic photons are shot only there.
//!
//! A light's emission domain `(u_area, u_dir)` in `[0, 1)^2 x [0, 1)^2` (see
//! [`Light::sample_le`]) is cut into `A x A` area cells times `D x D` direction cells; every
//! cell carries the same share of the light's power, since both maps preserve measure. A
//! cell is *covered* when some ray from its part of the light in one of its directions could
//! meet the bounding ball of a specular object: the set of directions from a ball of radius
//! `r_a` about `c_a` to a ball of radius `r_s` about `c_s` is the cone about `c_s - c_a` of
//! half-angle `asin((r_a + r_s) / |c_s - c_a|)`, which is tested against the cone bounding
//! the cell's directions. Caustic photons are emitted only into covered cells, each with the
//! light's power times the covered fraction divided by their number: unbiased, because every
//! ray that can reach a specular object first lies in a covered cell.

use crate::accel::Shape;
use crate::geometry::Bounds;
use crate::light::Light;
use crate::world::Scene;
use glam::{Vec2, Vec3A};

/// A ball bounding (part of) a specular object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Centre.
    pub center: Vec3A,
    /// Radius.
    pub radius: f32,
}

/// A bounding cone of directions: unit axis and half-angle (radians).
#[derive(Debug, Clone, Copy)]
struct Cone {
    axis: Vec3A,
    half_angle: f32,
}

/// The covered cells of one light.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectionMap {
    area_cells: u32,
    dir_cells: u32,
    /// Indices `area_cell * D^2 + dir_cell` of the covered cells, ascending.
    covered: Vec<u32>,
}

impl ProjectionMap {
    /// The map of `light` towards `targets`, with `area_cells^2` area cells and
    /// `dir_cells^2` direction cells.
    pub fn build(light: &Light, targets: &[Ball], area_cells: u32, dir_cells: u32) -> Self {
        // Probe what the light's emission depends on: a light of one point (point, spot)
        // needs no area cells, a light of one direction (directional) no direction cells.
        let probe = |ua: [f32; 2], ud: [f32; 2]| light.sample_le(ua.into(), ud.into());
        let one_point = probe([0.1, 0.2], [0.3, 0.4]).point == probe([0.8, 0.7], [0.3, 0.4]).point;
        let one_dir = probe([0.1, 0.2], [0.3, 0.4]).dir == probe([0.1, 0.2], [0.8, 0.6]).dir;
        let a = if one_point {
            1
        } else if one_dir {
            4 * area_cells.max(1)
        } else {
            area_cells.max(1)
        };
        let d = if one_dir { 1 } else { dir_cells.max(1) };
        // An even count keeps the two sides of a two-sided light in separate cells.
        let d = d.next_multiple_of(2);
        let mut covered = Vec::new();
        if targets.is_empty() {
            return ProjectionMap {
                area_cells: a,
                dir_cells: d,
                covered,
            };
        }
        let area_balls: Vec<(Ball, f32)> = (0..a * a).map(|c| area_ball(light, c, a)).collect();
        // Direction cones are the same for every area cell of a light whose normal does not
        // turn (triangles, points, directional lights). Where it turns (spheres), the frame
        // of the direction map turns with it, discontinuously at places: such an area
        // cell's directions are bounded by the hemisphere about its central normal, widened
        // by the turn.
        let center_u = Vec2::splat(0.5);
        let normal_turns = area_balls.iter().any(|(_, spread)| *spread > 0.0);
        let dir_cones: Vec<Vec<Cone>> = if normal_turns {
            (0..a * a)
                .map(|c| {
                    let axis = light.sample_le(cell_center(c, a), center_u).normal;
                    let cone = Cone {
                        axis,
                        half_angle: std::f32::consts::FRAC_PI_2,
                    };
                    vec![cone; (d * d) as usize]
                })
                .collect()
        } else {
            vec![
                (0..d * d)
                    .map(|k| dir_cone(light, center_u, k, d))
                    .collect(),
            ]
        };
        for (ca, (ball, spread)) in area_balls.iter().enumerate() {
            let cones = &dir_cones[if dir_cones.len() == 1 { 0 } else { ca }];
            // The cone of directions towards each target, from anywhere in this cell.
            let towards: Vec<Cone> = targets
                .iter()
                .map(|t| {
                    let v = t.center - ball.center;
                    let dist = v.length();
                    let r = t.radius + ball.radius;
                    if dist <= r {
                        Cone {
                            axis: Vec3A::Z,
                            half_angle: std::f32::consts::PI,
                        }
                    } else {
                        Cone {
                            axis: v / dist,
                            half_angle: (r / dist).asin(),
                        }
                    }
                })
                .collect();
            for (k, cone) in cones.iter().enumerate() {
                let hit = towards.iter().any(|t| {
                    let cos = cone.axis.dot(t.axis).clamp(-1.0, 1.0);
                    cos.acos() <= cone.half_angle + t.half_angle + spread
                });
                if hit {
                    covered.push(ca as u32 * d * d + k as u32);
                }
            }
        }
        ProjectionMap {
            area_cells: a,
            dir_cells: d,
            covered,
        }
    }

    /// The share of the light's power in covered cells.
    pub fn covered_fraction(&self) -> f64 {
        let total = (self.area_cells * self.area_cells * self.dir_cells * self.dir_cells) as f64;
        self.covered.len() as f64 / total
    }

    /// True if no cell is covered.
    pub fn is_empty(&self) -> bool {
        self.covered.is_empty()
    }

    /// Maps `u` in `[0, 1)^4` uniformly onto the covered cells: `(u_area, u_dir)`.
    /// Stratification of `u` carries over (the first coordinate picks the cell and its
    /// remainder is the position in the cell along the first area axis).
    pub fn sample(&self, u: [f32; 4]) -> (Vec2, Vec2) {
        let n = self.covered.len();
        let x = u[0] * n as f32;
        let i = (x as usize).min(n - 1);
        let frac = (x - i as f32).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
        let cell = self.covered[i];
        let dd = self.dir_cells * self.dir_cells;
        let (ca, cd) = (cell / dd, cell % dd);
        let (a, d) = (self.area_cells as f32, self.dir_cells as f32);
        let u_area = Vec2::new(
            ((ca % self.area_cells) as f32 + frac) / a,
            ((ca / self.area_cells) as f32 + u[1]) / a,
        );
        let u_dir = Vec2::new(
            ((cd % self.dir_cells) as f32 + u[2]) / d,
            ((cd / self.dir_cells) as f32 + u[3]) / d,
        );
        let below_one = Vec2::splat(1.0 - f32::EPSILON / 2.0);
        (u_area.min(below_one), u_dir.min(below_one))
    }
}

fn cell_center(cell: u32, n: u32) -> Vec2 {
    Vec2::new(
        ((cell % n) as f32 + 0.5) / n as f32,
        ((cell / n) as f32 + 0.5) / n as f32,
    )
}

/// Points on the boundary of cell `cell` of an `n x n` grid, corners included (5 per side).
fn cell_boundary(cell: u32, n: u32) -> impl Iterator<Item = Vec2> {
    let (x0, y0) = ((cell % n) as f32 / n as f32, (cell / n) as f32 / n as f32);
    let s = 1.0 / n as f32;
    const STEPS: u32 = 4;
    (0..4 * STEPS).map(move |i| {
        let side = i / STEPS;
        let t = (i % STEPS) as f32 / STEPS as f32 * s;
        let p = match side {
            0 => Vec2::new(x0 + t, y0),
            1 => Vec2::new(x0 + s, y0 + t),
            2 => Vec2::new(x0 + s - t, y0 + s),
            _ => Vec2::new(x0, y0 + s - t),
        };
        p.min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
    })
}

/// A ball holding the part of the light that area cell `cell` (of `n x n`) maps to, and
/// the angle by which the light's normal turns across it.
fn area_ball(light: &Light, cell: u32, n: u32) -> (Ball, f32) {
    let center_dir = Vec2::splat(0.25);
    let c = light.sample_le(cell_center(cell, n), center_dir);
    if let Light::Triangle { .. } = light {
        // The map (u, v) -> barycentrics is bilinear in (sqrt(u), v): the cell's image
        // lies in the convex hull of its corners' images.
        let corners: Vec<Vec3A> = [(0, 0), (1, 0), (0, 1), (1, 1)]
            .iter()
            .map(|&(i, j)| {
                let u = Vec2::new(
                    ((cell % n) + i) as f32 / n as f32,
                    ((cell / n) + j) as f32 / n as f32,
                );
                light.sample_le(u, center_dir).point
            })
            .collect();
        let center = corners.iter().copied().sum::<Vec3A>() / 4.0;
        let r = corners
            .iter()
            .map(|p| (*p - center).length())
            .fold(0.0, f32::max);
        let ball = Ball {
            center,
            radius: r * 1.001 + 1e-6 * center.abs().max_element(),
        };
        return (ball, 0.0);
    }
    // Any other light: samples along the cell's boundary, with a margin of the largest gap
    // between neighbouring samples for the parts of the image between them.
    let samples: Vec<_> = cell_boundary(cell, n)
        .map(|u| light.sample_le(u, center_dir))
        .collect();
    let mut r = 0.0f32;
    let mut spread = 0.0f32;
    let mut gap = 0.0f32;
    let mut turn = 0.0f32;
    for (i, s) in samples.iter().enumerate() {
        let next = &samples[(i + 1) % samples.len()];
        r = r.max((s.point - c.point).length());
        gap = gap.max((next.point - s.point).length());
        if s.normal != Vec3A::ZERO && c.normal != Vec3A::ZERO {
            spread = spread.max(s.normal.dot(c.normal).clamp(-1.0, 1.0).acos());
            turn = turn.max(s.normal.dot(next.normal).clamp(-1.0, 1.0).acos());
        }
    }
    let ball = Ball {
        center: c.point,
        radius: (r + gap) * 1.001 + 1e-6 * c.point.abs().max_element(),
    };
    (ball, spread + turn)
}

/// The cone bounding the directions of direction cell `cell` (of `n x n`), emitted from
/// the light point of `u_area`.
fn dir_cone(light: &Light, u_area: Vec2, cell: u32, n: u32) -> Cone {
    let axis = light.sample_le(u_area, cell_center(cell, n)).dir;
    let mut half = 0.0f32;
    let mut prev: Option<Vec3A> = None;
    let mut step = 0.0f32;
    let mut first = None;
    for u in cell_boundary(cell, n) {
        let d = light.sample_le(u_area, u).dir;
        half = half.max(axis.dot(d).clamp(-1.0, 1.0).acos());
        if let Some(p) = prev {
            step = step.max(p.dot(d).clamp(-1.0, 1.0).acos());
        }
        first.get_or_insert(d);
        prev = Some(d);
    }
    if let (Some(p), Some(f)) = (prev, first) {
        step = step.max(p.dot(f).clamp(-1.0, 1.0).acos());
    }
    // Between two boundary samples the boundary strays from them by less than the spacing.
    Cone {
        axis,
        half_angle: half + step,
    }
}

/// Balls bounding the scene's delta-material primitives: runs of consecutive primitives of
/// one material, at most 64 to a ball.
pub fn specular_balls(scene: &Scene) -> Vec<Ball> {
    let accel = scene.accel();
    let mut balls = Vec::new();
    let mut run: Option<(u32, Bounds, u32)> = None;
    let flush = |run: &mut Option<(u32, Bounds, u32)>, balls: &mut Vec<Ball>| {
        if let Some((_, b, _)) = run.take() {
            let center = (b.min + b.max) * 0.5;
            let radius = (b.max - b.min).length() * 0.5;
            balls.push(Ball {
                center,
                radius: radius * 1.001 + 1e-6 * center.abs().max_element(),
            });
        }
    };
    for prim in 0..accel.len() as u32 {
        let shape = accel.shape(prim);
        let material = scene.prim_material(prim);
        if !scene.materials[material as usize].bsdf.is_delta() {
            flush(&mut run, &mut balls);
            continue;
        }
        if let Shape::Sphere(s) = shape {
            flush(&mut run, &mut balls);
            balls.push(Ball {
                center: s.center,
                radius: s.radius * 1.001,
            });
            continue;
        }
        match &mut run {
            Some((m, b, count)) if *m == material && *count < 64 => {
                *b = b.union(shape.bounds());
                *count += 1;
            }
            _ => {
                flush(&mut run, &mut balls);
                run = Some((material, shape.bounds(), 1));
            }
        }
    }
    flush(&mut run, &mut balls);
    balls
}
