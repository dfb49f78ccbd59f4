//! Instances: a mesh stored once, with its own tree in object space, and placed any number
//! of times by affine transforms. A small binary BVH over the placements' world boxes finds
//! the ones a ray may meet; the ray is carried into each one's object space and traced
//! there (the two-level structure of pbrt-v4's `BVHAggregate` over `TransformedPrimitive`s,
//! Pharr, Jakob and Humphreys 2023, sec. 7.1.3, and of Embree's instanced scenes).
//!
//! An affine map keeps ray parameters and barycentrics: a hit at `t` on the object-space
//! ray is the hit at `t` on the world ray, so hits of different instances and of the
//! scene's other primitives compare directly.

use super::{Accel, Hit, Shape};
use crate::geometry::{Bounds, Ray, Triangle, gamma};
use glam::{Affine3A, Vec3A};

/// One placement of a mesh.
#[derive(Debug, Clone, Copy)]
struct Placement {
    to_world: Affine3A,
    to_object: Affine3A,
    /// Index into [`InstanceSet::meshes`].
    mesh: u32,
    /// The scene's index of the placement's first primitive; its triangle `k` is
    /// primitive `first + k`.
    first: u32,
}

/// A node of the tree over the placements: a leaf holds `count > 0` placements from
/// `start` in [`InstanceSet::order`]; an inner node's children are `start` and `start + 1`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Bounds,
    start: u32,
    count: u32,
}

/// Placements per leaf of the tree over them.
const LEAF_PLACEMENTS: usize = 2;

/// Instanced meshes and their placements.
pub struct InstanceSet {
    meshes: Vec<Accel>,
    placements: Vec<Placement>,
    /// Placement indices in tree order (leaves hold runs of it).
    order: Vec<u32>,
    nodes: Vec<Node>,
    bounds: Bounds,
    /// Primitives over all placements.
    prims: usize,
}

/// A world box holding `local` carried by `to_world`: the box of its eight transformed
/// corners, grown by their rounding (pbrt-v4's `Transform::operator()(Bounds3f)` up to the
/// error term).
fn world_bounds(local: Bounds, to_world: &Affine3A) -> Bounds {
    if local.is_empty() {
        return Bounds::EMPTY;
    }
    let mut b = Bounds::EMPTY;
    for corner in 0..8 {
        let pick = |axis: usize| {
            if corner >> axis & 1 == 0 {
                local.min[axis]
            } else {
                local.max[axis]
            }
        };
        let p = to_world.transform_point3a(Vec3A::new(pick(0), pick(1), pick(2)));
        b = b.including(p);
    }
    let slack = Vec3A::splat(gamma(3)) * (b.min.abs().max(b.max.abs()) + Vec3A::ONE);
    Bounds {
        min: b.min - slack,
        max: b.max + slack,
    }
}

impl InstanceSet {
    /// Placements of `meshes` (trees in object space; triangles only), each given as the
    /// mesh's index, its object-to-world transform (invertible) and its first primitive.
    pub fn new(meshes: Vec<Accel>, placements: &[(u32, Affine3A, u32)]) -> InstanceSet {
        let placements: Vec<Placement> = placements
            .iter()
            .map(|&(mesh, to_world, first)| Placement {
                to_world,
                to_object: to_world.inverse(),
                mesh,
                first,
            })
            .collect();
        let boxes: Vec<Bounds> = placements
            .iter()
            .map(|p| world_bounds(meshes[p.mesh as usize].bounds(), &p.to_world))
            .collect();
        let prims = placements
            .iter()
            .map(|p| meshes[p.mesh as usize].len())
            .sum();
        let mut set = InstanceSet {
            meshes,
            order: (0..placements.len() as u32).collect(),
            placements,
            nodes: Vec::new(),
            bounds: boxes.iter().fold(Bounds::EMPTY, |a, &b| a.union(b)),
            prims,
        };
        if !set.placements.is_empty() {
            set.nodes.push(Node {
                bounds: Bounds::EMPTY,
                start: 0,
                count: 0,
            });
            set.split(0, 0, set.placements.len(), &boxes);
        }
        set
    }

    /// Makes node `node` over `order[lo..hi]`, halving at the median centroid along the
    /// widest axis.
    fn split(&mut self, node: usize, lo: usize, hi: usize, boxes: &[Bounds]) {
        let bounds = self.order[lo..hi]
            .iter()
            .fold(Bounds::EMPTY, |a, &i| a.union(boxes[i as usize]));
        if hi - lo <= LEAF_PLACEMENTS {
            self.nodes[node] = Node {
                bounds,
                start: lo as u32,
                count: (hi - lo) as u32,
            };
            return;
        }
        let centre = |i: u32| boxes[i as usize].min + boxes[i as usize].max;
        let extent = self.order[lo..hi]
            .iter()
            .fold(Bounds::EMPTY, |a, &i| a.including(centre(i)));
        let size = extent.max - extent.min;
        let axis = if size.x >= size.y && size.x >= size.z {
            0
        } else if size.y >= size.z {
            1
        } else {
            2
        };
        let mid = (lo + hi) / 2;
        // Ties broken by index: the tree does not depend on the sort's algorithm.
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
            centre(a)[axis].total_cmp(&centre(b)[axis]).then(a.cmp(&b))
        });
        let children = self.nodes.len();
        let empty = Node {
            bounds: Bounds::EMPTY,
            start: 0,
            count: 0,
        };
        self.nodes.extend([empty, empty]);
        self.nodes[node] = Node {
            bounds,
            start: children as u32,
            count: 0,
        };
        self.split(children, lo, mid, boxes);
        self.split(children + 1, mid, hi, boxes);
    }

    /// World bounds of every placement.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// Primitives over all placements.
    pub fn len(&self) -> usize {
        self.prims
    }

    /// True if nothing is placed.
    pub fn is_empty(&self) -> bool {
        self.prims == 0
    }

    /// Bytes held: the meshes' trees once, the placements and the tree over them.
    pub fn memory_bytes(&self) -> usize {
        self.meshes.iter().map(Accel::memory_bytes).sum::<usize>()
            + self.placements.capacity() * std::mem::size_of::<Placement>()
            + self.order.capacity() * 4
            + self.nodes.capacity() * std::mem::size_of::<Node>()
    }

    /// Triangles stored (each mesh once).
    pub fn stored_prims(&self) -> usize {
        self.meshes.iter().map(Accel::len).sum()
    }

    /// The world-space shape of instanced primitive `prim` (a scene index at or above the
    /// first placement's).
    pub fn shape(&self, prim: u32) -> Shape {
        // Placements are numbered in primitive order.
        let i = self.placements.partition_point(|p| p.first <= prim) - 1;
        let p = &self.placements[i];
        to_world(
            self.meshes[p.mesh as usize].shape(prim - p.first),
            &p.to_world,
        )
    }

    /// The ray carried into placement `p`'s object space (same parameters).
    #[inline]
    fn local_ray(p: &Placement, ray: &Ray) -> Ray {
        Ray {
            origin: p.to_object.transform_point3a(ray.origin),
            dir: p.to_object.transform_vector3a(ray.dir),
            t_max: ray.t_max,
        }
    }

    /// Visits every placement whose box the ray meets within `(0, t_max())` (read anew at
    /// each node, so a closer hit prunes the rest); `visit` returns true to stop.
    #[inline]
    fn walk<'s>(
        &'s self,
        ray: &Ray,
        t_max: impl Fn() -> f32,
        mut visit: impl FnMut(&'s Placement) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = Vec3A::ONE / ray.dir;
        // A median split halves the placements at each level: at most 33 levels for
        // `u32` counts, and the stack never holds more than one entry a level plus one.
        let mut stack = [0u32; 64];
        let mut depth = 1;
        stack[0] = 0;
        while depth > 0 {
            depth -= 1;
            let node = &self.nodes[stack[depth] as usize];
            if !meets(&node.bounds, ray.origin, inv, t_max()) {
                continue;
            }
            if node.count == 0 {
                stack[depth] = node.start;
                stack[depth + 1] = node.start + 1;
                depth += 2;
                continue;
            }
            let run = node.start as usize..(node.start + node.count) as usize;
            for &i in &self.order[run] {
                if visit(&self.placements[i as usize]) {
                    return;
                }
            }
        }
    }

    /// The nearest instanced hit that `accept` takes and that is nearer than `best`.
    #[inline]
    pub fn closest_hit(
        &self,
        ray: &Ray,
        best: Option<Hit>,
        accept: &impl Fn(u32, f32, [f32; 3]) -> bool,
    ) -> Option<Hit> {
        let t_max = std::cell::Cell::new(best.map_or(ray.t_max, |h| h.t));
        let mut found: Option<(Hit, &Placement)> = None;
        self.walk(
            ray,
            || t_max.get(),
            |p| {
                let local = Ray {
                    t_max: t_max.get(),
                    ..Self::local_ray(p, ray)
                };
                let mesh = &self.meshes[p.mesh as usize];
                // The meshes' own trees (never instanced themselves: no recursion).
                if let Some(hit) =
                    mesh.closest_in_tree(&local, &|k, t, b| accept(p.first + k, t, b))
                {
                    t_max.set(hit.t);
                    found = Some((hit, p));
                }
                false
            },
        );
        match found {
            Some((hit, p)) => Some(Hit {
                t: hit.t,
                prim: p.first + hit.prim,
                b: hit.b,
                shape: to_world(hit.shape, &p.to_world),
            }),
            None => best,
        }
    }

    /// True if some instanced primitive that `accept` takes lies on `(0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray, accept: &impl Fn(u32, f32, [f32; 3]) -> bool) -> bool {
        let mut blocked = false;
        self.walk(
            ray,
            || ray.t_max,
            |p| {
                let local = Self::local_ray(p, ray);
                let mesh = &self.meshes[p.mesh as usize];
                blocked = mesh.occluded_in_tree(&local, &|k, t, b| accept(p.first + k, t, b));
                blocked
            },
        );
        blocked
    }
}

/// A shape carried into world space.
fn to_world(shape: Shape, to_world: &Affine3A) -> Shape {
    match shape {
        Shape::Triangle(t) => Shape::Triangle(Triangle {
            p: t.p.map(|p| to_world.transform_point3a(p)),
        }),
        // Instanced meshes hold triangles only (see `InstanceSet::new`).
        other => other,
    }
}

/// The slab test, its far distance grown as the wide tree's (pbrt-v4, 6.8.2) so that no
/// box a hit lies in is missed.
#[inline]
fn meets(b: &Bounds, origin: Vec3A, inv: Vec3A, t_max: f32) -> bool {
    let t0 = (b.min - origin) * inv;
    let t1 = (b.max - origin) * inv;
    let near = t0.min(t1);
    let far = t0.max(t1);
    // NaN (0 times infinity: the origin in a slab's plane, direction along it) keeps the box.
    let near = near.x.max(near.y).max(near.z).max(0.0);
    let far = far.x.min(far.y).min(far.z) * (1.0 + 2.0 * gamma(3));
    let nan = t0.is_nan_mask().any() || t1.is_nan_mask().any();
    nan || near <= far.min(t_max)
}
