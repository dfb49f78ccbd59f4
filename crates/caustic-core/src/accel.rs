//! One acceleration structure over every primitive of a scene, spheres and triangles
//! together: closest hit for camera and bounce rays, any hit for shadow rays. The tree is
//! obvhs's compressed 8-wide BVH (Ylitie et al. 2017), built in parallel; scenes of at most
//! [`FLAT_MAX_PRIMS`] primitives use a flat array of boxes instead (see [`flat`]).

pub mod flat;

use crate::geometry::triangle::RayShear;
use crate::geometry::{Bounds, Ray, Sphere, Triangle};
use flat::FlatBoxes;
use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh;
use obvhs::ray::RayHit;
use obvhs::{Boundable, BvhBuildParams};
use std::time::Duration;

/// A primitive's geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A triangle.
    Triangle(Triangle),
    /// An implicit sphere.
    Sphere(Sphere),
}

impl Shape {
    /// Bounding box.
    pub fn bounds(&self) -> Bounds {
        match self {
            Shape::Triangle(tri) => Bounds {
                min: tri.p[0].min(tri.p[1]).min(tri.p[2]),
                max: tri.p[0].max(tri.p[1]).max(tri.p[2]),
            },
            Shape::Sphere(s) => Bounds {
                min: s.center - Vec3A::splat(s.radius),
                max: s.center + Vec3A::splat(s.radius),
            },
        }
    }

    /// The ray's nearest hit with this shape: `t` and barycentrics (zero for spheres).
    #[inline]
    fn intersect(&self, ray: &Ray, shear: &RayShear) -> Option<(f32, [f32; 3])> {
        match self {
            Shape::Triangle(tri) => tri.intersect(ray, shear).map(|h| (h.t, h.b)),
            Shape::Sphere(s) => s.intersect(ray).map(|t| (t, [0.0; 3])),
        }
    }
}

/// A shape with the box the BVH sees: obvhs's ray-box test does not allow for rounding, so
/// a ray meeting a primitive within rounding of its box's face (at the edge where two walls
/// of a closed box meet) could miss both boxes and escape. Boxes grow by `pad` on every side.
struct PaddedShape {
    bounds: Bounds,
}

impl Boundable for PaddedShape {
    fn aabb(&self) -> Aabb {
        Aabb::new(self.bounds.min, self.bounds.max)
    }
}

/// Padding of BVH boxes in a scene with bounds `b`: 2^-20 of its largest coordinate
/// magnitude, ~16 times the slab test's rounding of 3 ulp of a distance across the scene.
fn box_padding(b: Bounds) -> f32 {
    b.min.abs().max(b.max.abs()).max_element() * (1.0 / (1u32 << 20) as f32)
}

/// The closest hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Index of the primitive in the order it was given to [`Accel::build`].
    pub prim: u32,
    /// Barycentric weights of the triangle's corners (zero for spheres).
    pub b: [f32; 3],
}

/// Scenes with at most this many primitives get the flat layout by default. Measured with
/// callgrind: the path tracer on cornell-spheres (14 primitives) runs 13 % fewer
/// instructions in all; in a closed room with spheres (`cargo bench --bench bvh -- small`
/// has the scenes), closest and any hits cost 22 % fewer instructions at 14 primitives,
/// 28 % at 32, 19 % at 48 and 6 % at 64.
pub const FLAT_MAX_PRIMS: usize = 64;

/// How [`Accel`] organises its primitives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The compressed 8-wide BVH.
    Bvh,
    /// Every box tested at once (at most [`flat::FlatBoxes::MAX`] primitives).
    Flat,
}

/// The structure proper.
enum Tree {
    Empty,
    Bvh(CwBvh),
    Flat {
        boxes: FlatBoxes,
        /// Per primitive, the triangles that a hit on it makes pointless to test.
        partners: Vec<u64>,
    },
}

/// For each primitive, a bit per other triangle that shares an edge with it and lies in its
/// plane (the two halves of a quad): once one is hit, the other can only be hit at the same
/// distance, so it need not be tested.
fn coplanar_partners(shapes: &[Shape]) -> Vec<u64> {
    let plane_normal = |t: &Triangle| t.cross().normalize_or_zero();
    shapes
        .iter()
        .map(|a| {
            let Shape::Triangle(a) = a else { return 0 };
            let na = plane_normal(a);
            let mut mask = 0u64;
            for (j, b) in shapes.iter().enumerate() {
                let Shape::Triangle(b) = b else { continue };
                let shared = a.p.iter().filter(|p| b.p.contains(p)).count();
                // Sharing exactly two corners rules out `b == a`; the normals must agree.
                if shared == 2 && na != Vec3A::ZERO && na.dot(plane_normal(b)).abs() > 1.0 - 1e-6 {
                    mask |= 1 << j;
                }
            }
            mask
        })
        .collect()
}

/// The acceleration structure; primitives are stored in BVH order for locality.
pub struct Accel {
    tree: Tree,
    shapes: Vec<Shape>,
    /// BVH-order index to the caller's primitive index.
    original_index: Vec<u32>,
    /// The caller's primitive index to BVH order.
    bvh_index: Vec<u32>,
    bounds: Bounds,
}

impl Accel {
    /// Builds the structure over `shapes` (on all rayon threads), flat for small scenes.
    pub fn build(shapes: &[Shape]) -> Accel {
        let layout = if shapes.len() <= FLAT_MAX_PRIMS {
            Layout::Flat
        } else {
            Layout::Bvh
        };
        Self::build_with(shapes, layout)
    }

    /// Builds the structure with the given layout (`Flat` needs at most
    /// [`flat::FlatBoxes::MAX`] primitives; beyond that it builds the BVH).
    pub fn build_with(shapes: &[Shape], layout: Layout) -> Accel {
        let bounds = shapes
            .iter()
            .fold(Bounds::EMPTY, |b, s| b.union(s.bounds()));
        let identity = || (0..shapes.len() as u32).collect::<Vec<_>>();
        if shapes.is_empty() {
            return Accel {
                tree: Tree::Empty,
                shapes: Vec::new(),
                original_index: Vec::new(),
                bvh_index: Vec::new(),
                bounds,
            };
        }
        if layout == Layout::Flat && shapes.len() <= FlatBoxes::MAX {
            let boxes: Vec<Bounds> = shapes.iter().map(Shape::bounds).collect();
            return Accel {
                tree: Tree::Flat {
                    boxes: FlatBoxes::new(&boxes),
                    partners: coplanar_partners(shapes),
                },
                shapes: shapes.to_vec(),
                original_index: identity(),
                bvh_index: identity(),
                bounds,
            };
        }
        let pad = Vec3A::splat(box_padding(bounds));
        let padded: Vec<PaddedShape> = shapes
            .iter()
            .map(|s| {
                let b = s.bounds();
                PaddedShape {
                    bounds: Bounds {
                        min: b.min - pad,
                        max: b.max + pad,
                    },
                }
            })
            .collect();
        let bvh = build_cwbvh(
            &padded,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let original_index = bvh.primitive_indices.clone();
        let ordered = original_index.iter().map(|&i| shapes[i as usize]).collect();
        let mut bvh_index = vec![0; shapes.len()];
        for (ordered_i, &i) in original_index.iter().enumerate() {
            bvh_index[i as usize] = ordered_i as u32;
        }
        Accel {
            tree: Tree::Bvh(bvh),
            shapes: ordered,
            original_index,
            bvh_index,
            bounds,
        }
    }

    /// The layout in use (`None` for an empty scene).
    pub fn layout(&self) -> Option<Layout> {
        match self.tree {
            Tree::Empty => None,
            Tree::Bvh(_) => Some(Layout::Bvh),
            Tree::Flat { .. } => Some(Layout::Flat),
        }
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// True if there are no primitives.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// The shape of primitive `prim` (the caller's index).
    #[inline]
    pub fn shape(&self, prim: u32) -> Shape {
        self.shapes[self.bvh_index[prim as usize] as usize]
    }

    /// Bounds of everything.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    fn obvhs_ray(ray: &Ray) -> obvhs::ray::Ray {
        // A direction component of -0.0 makes obvhs's traversal miss everything (its inverse
        // is -inf); adding +0.0 turns it into +0.0 and changes nothing else.
        obvhs::ray::Ray::new(ray.origin, ray.dir + Vec3A::ZERO, 0.0, ray.t_max)
    }

    /// The nearest hit in `(0, ray.t_max)`.
    #[inline]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.closest_hit_filtered(ray, |_, _, _| true)
    }

    /// True if anything lies on the segment `(0, ray.t_max)`; stops at the first hit.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_filtered(ray, |_, _, _| true)
    }

    /// The nearest hit in `(0, ray.t_max)` that `accept(prim, t, b)` accepts (the
    /// caller's primitive index, ray parameter, barycentrics): rejected hits are passed
    /// through, as alpha-mask cut-outs need.
    #[inline]
    pub fn closest_hit_filtered(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, f32, [f32; 3]) -> bool,
    ) -> Option<Hit> {
        let shear = RayShear::new(ray.dir);
        match &self.tree {
            Tree::Empty => None,
            Tree::Flat { boxes, partners } => {
                let mut candidates = boxes.candidates(ray);
                let mut bounded = *ray;
                let mut best = None;
                while candidates != 0 {
                    let i = candidates.trailing_zeros();
                    candidates &= candidates - 1;
                    if let Some((t, b)) = self.shapes[i as usize].intersect(&bounded, &shear)
                        && accept(i, t, b)
                    {
                        bounded.t_max = t;
                        best = Some(Hit { t, prim: i, b });
                        candidates &= !partners[i as usize];
                    }
                }
                best
            }
            Tree::Bvh(bvh) => {
                let mut best_b = [0.0; 3];
                let mut rh = RayHit::none();
                let found = bvh.ray_traverse(Self::obvhs_ray(ray), &mut rh, |r, i| {
                    let bounded = Ray {
                        t_max: r.tmax,
                        ..*ray
                    };
                    match self.shapes[i].intersect(&bounded, &shear) {
                        Some((t, b)) if accept(self.original_index[i], t, b) => {
                            best_b = b;
                            t
                        }
                        _ => f32::INFINITY,
                    }
                });
                found.then(|| Hit {
                    t: rh.t,
                    prim: self.original_index[rh.primitive_id as usize],
                    b: best_b,
                })
            }
        }
    }

    /// True if anything that `accept` accepts (see [`Accel::closest_hit_filtered`]) lies on
    /// the segment `(0, ray.t_max)`.
    #[inline]
    pub fn occluded_filtered(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, f32, [f32; 3]) -> bool,
    ) -> bool {
        let shear = RayShear::new(ray.dir);
        match &self.tree {
            Tree::Empty => false,
            Tree::Flat { boxes, .. } => {
                let mut candidates = boxes.candidates(ray);
                while candidates != 0 {
                    let i = candidates.trailing_zeros();
                    candidates &= candidates - 1;
                    if let Some((t, b)) = self.shapes[i as usize].intersect(ray, &shear)
                        && accept(i, t, b)
                    {
                        return true;
                    }
                }
                false
            }
            Tree::Bvh(bvh) => !bvh.ray_traverse_miss(Self::obvhs_ray(ray), |_, i| {
                match self.shapes[i].intersect(ray, &shear) {
                    Some((t, b)) if accept(self.original_index[i], t, b) => t,
                    _ => f32::INFINITY,
                }
            }),
        }
    }

    /// Bytes held by the tree and its primitives.
    pub fn memory_bytes(&self) -> usize {
        let tree = match &self.tree {
            Tree::Empty => 0,
            Tree::Flat { boxes, partners } => boxes.memory_bytes() + partners.capacity() * 8,
            Tree::Bvh(b) => {
                b.nodes.capacity() * std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>()
                    + b.primitive_indices.capacity() * 4
                    + b.exact_node_aabbs
                        .as_ref()
                        .map_or(0, |a| a.capacity() * std::mem::size_of::<Aabb>())
            }
        };
        tree + self.shapes.capacity() * std::mem::size_of::<Shape>()
            + (self.original_index.capacity() + self.bvh_index.capacity()) * 4
    }

    /// Brute-force closest hit over every primitive (for tests and as a reference).
    pub fn closest_hit_brute_force(&self, ray: &Ray) -> Option<Hit> {
        let shear = RayShear::new(ray.dir);
        let mut best: Option<Hit> = None;
        let mut bounded = *ray;
        for (i, shape) in self.shapes.iter().enumerate() {
            if let Some((t, b)) = shape.intersect(&bounded, &shear) {
                bounded.t_max = t;
                best = Some(Hit {
                    t,
                    prim: self.original_index[i],
                    b,
                });
            }
        }
        best
    }
}
