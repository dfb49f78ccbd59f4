//! One acceleration structure over every primitive of a scene, spheres and triangles
//! together: closest hit for camera and bounce rays, any hit for shadow rays. The tree is
//! an 8-wide BVH with triangles in packets of four (see [`wide`]), built in parallel;
//! scenes of at most [`FLAT_MAX_PRIMS`] primitives use a flat array of boxes instead (see
//! [`flat`]). Meshes placed many times are stored once and traced through their
//! placements (see [`instances`]).

pub mod flat;
pub mod instances;
pub mod tri4;
pub mod wide;

use crate::geometry::triangle::RayShear;
use crate::geometry::{Bounds, Ray, Sphere, Triangle};
use flat::FlatBoxes;
use glam::Vec3A;
use instances::InstanceSet;
use wide::Bvh8;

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

/// The closest hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Index of the primitive in the order it was given to [`Accel::build`].
    pub prim: u32,
    /// Barycentric weights of the triangle's corners (zero for spheres).
    pub b: [f32; 3],
    /// The primitive's geometry, read where the traversal found it (a packet still in the
    /// cache), not looked up again by index.
    pub shape: Shape,
}

/// Scenes with at most this many primitives get the flat layout by default. Measured with
/// callgrind: the path tracer on cornell-spheres (14 primitives) runs 13 % fewer
/// instructions in all; in a closed room with spheres (`cargo bench --bench bvh -- small`
/// has the scenes), closest and any hits cost 22 % fewer instructions at 14 primitives,
/// 28 % at 32, 19 % at 48 and 6 % at 64 (against the compressed 8-wide BVH of obvhs used
/// then). Against the packet BVH that replaced it, closest hits in the same rooms were
/// 1.2-1.5x faster flat at 14, 32 and 64 primitives (one run of the bench, wall time).
pub const FLAT_MAX_PRIMS: usize = 64;

/// How [`Accel`] organises its primitives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The 8-wide BVH.
    Bvh,
    /// Every box tested at once (at most [`flat::FlatBoxes::MAX`] primitives).
    Flat,
}

/// The structure proper.
enum Tree {
    Empty,
    Bvh(Bvh8),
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

/// The acceleration structure. The flat layout keeps the shapes in the caller's order;
/// the BVH keeps them only in its packets (and finds a primitive's from its index).
pub struct Accel {
    tree: Tree,
    shapes: Vec<Shape>,
    len: usize,
    bounds: Bounds,
    /// Instanced meshes, numbered after the shapes given to [`Accel::build`].
    instances: Option<Box<InstanceSet>>,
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
        if shapes.is_empty() {
            return Accel {
                tree: Tree::Empty,
                shapes: Vec::new(),
                len: 0,
                bounds,
                instances: None,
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
                len: shapes.len(),
                bounds,
                instances: None,
            };
        }
        Accel {
            tree: Tree::Bvh(Bvh8::build(shapes)),
            shapes: Vec::new(),
            len: shapes.len(),
            bounds,
            instances: None,
        }
    }

    /// The structure with `set`'s placements added; their primitives must be numbered
    /// from [`Accel::len`] on, placement after placement.
    pub fn with_instances(mut self, set: InstanceSet) -> Accel {
        if set.is_empty() {
            return self;
        }
        self.len += set.len();
        self.bounds = self.bounds.union(set.bounds());
        self.instances = Some(Box::new(set));
        self
    }

    /// Primitives stored once each: the shapes, and each instanced mesh once (what memory
    /// is spent on, where [`Accel::len`] counts every placement's).
    pub fn stored_len(&self) -> usize {
        match &self.instances {
            Some(set) => self.len - set.len() + set.stored_prims(),
            None => self.len,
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
        self.len
    }

    /// True if there are no primitives.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The shape of primitive `prim` (the caller's index).
    #[inline]
    pub fn shape(&self, prim: u32) -> Shape {
        if let Some(set) = &self.instances
            && prim as usize >= self.len - set.len()
        {
            return set.shape(prim);
        }
        match &self.tree {
            Tree::Bvh(bvh) => bvh.shape(prim),
            _ => self.shapes[prim as usize],
        }
    }

    /// The wide tree's nodes and packets (all zero for a flat or empty structure).
    pub fn bvh_layout(&self) -> wide::BvhLayout {
        match &self.tree {
            Tree::Bvh(bvh) => bvh.layout(),
            _ => wide::BvhLayout::default(),
        }
    }

    /// Bounds of everything.
    pub fn bounds(&self) -> Bounds {
        self.bounds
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
        // Scenes without instances return the tree's hit as it is (no copy of it).
        match &self.instances {
            Some(set) => set.closest_hit(ray, self.closest_in_tree(ray, &accept), &accept),
            None => self.closest_in_tree(ray, &accept),
        }
    }

    /// [`Accel::closest_hit_filtered`] over the shapes alone.
    #[inline(always)]
    fn closest_in_tree(
        &self,
        ray: &Ray,
        accept: &impl Fn(u32, f32, [f32; 3]) -> bool,
    ) -> Option<Hit> {
        match &self.tree {
            Tree::Empty => None,
            Tree::Flat { boxes, partners } => {
                let shear = RayShear::new(ray.dir);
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
                        best = Some(Hit {
                            t,
                            prim: i,
                            b,
                            shape: self.shapes[i as usize],
                        });
                        candidates &= !partners[i as usize];
                    }
                }
                best
            }
            Tree::Bvh(bvh) => bvh.closest_hit(ray, accept),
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
        self.occluded_in_tree(ray, &accept)
            || self
                .instances
                .as_ref()
                .is_some_and(|set| set.occluded(ray, &accept))
    }

    /// [`Accel::occluded_filtered`] over the shapes alone.
    #[inline]
    fn occluded_in_tree(&self, ray: &Ray, accept: &impl Fn(u32, f32, [f32; 3]) -> bool) -> bool {
        match &self.tree {
            Tree::Empty => false,
            Tree::Flat { boxes, .. } => {
                let shear = RayShear::new(ray.dir);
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
            Tree::Bvh(bvh) => bvh.occluded(ray, accept),
        }
    }

    /// Bytes held by the tree and its primitives.
    pub fn memory_bytes(&self) -> usize {
        let tree = match &self.tree {
            Tree::Empty => 0,
            Tree::Flat { boxes, partners } => boxes.memory_bytes() + partners.capacity() * 8,
            Tree::Bvh(b) => b.memory_bytes(),
        };
        tree + self.shapes.capacity() * std::mem::size_of::<Shape>()
            + self.instances.as_ref().map_or(0, |set| set.memory_bytes())
    }

    /// Brute-force closest hit over every primitive (for tests and as a reference).
    pub fn closest_hit_brute_force(&self, ray: &Ray) -> Option<Hit> {
        let shear = RayShear::new(ray.dir);
        let mut best: Option<Hit> = None;
        let mut bounded = *ray;
        for (i, shape) in (0..self.len as u32).map(|i| self.shape(i)).enumerate() {
            if let Some((t, b)) = shape.intersect(&bounded, &shear) {
                bounded.t_max = t;
                best = Some(Hit {
                    t,
                    prim: i as u32,
                    b,
                    shape,
                });
            }
        }
        best
    }
}
