//! One BVH over every primitive of a scene, spheres and triangles together: closest hit
//! for camera and bounce rays, any hit for shadow rays. The tree is obvhs's compressed
//! 8-wide BVH (Ylitie et al. 2017), built in parallel.

use crate::geometry::triangle::RayShear;
use crate::geometry::{Bounds, Ray, Sphere, Triangle};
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

impl Boundable for Shape {
    fn aabb(&self) -> Aabb {
        let b = self.bounds();
        Aabb::new(b.min, b.max)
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
}

/// The acceleration structure; primitives are stored in BVH order for locality.
pub struct Accel {
    bvh: Option<CwBvh>,
    shapes: Vec<Shape>,
    /// BVH-order index to the caller's primitive index.
    original_index: Vec<u32>,
    /// The caller's primitive index to BVH order.
    bvh_index: Vec<u32>,
    bounds: Bounds,
}

impl Accel {
    /// Builds the BVH over `shapes` (on all rayon threads).
    pub fn build(shapes: &[Shape]) -> Accel {
        let bounds = shapes
            .iter()
            .fold(Bounds::EMPTY, |b, s| b.union(s.bounds()));
        if shapes.is_empty() {
            return Accel {
                bvh: None,
                shapes: Vec::new(),
                original_index: Vec::new(),
                bvh_index: Vec::new(),
                bounds,
            };
        }
        let bvh = build_cwbvh(
            shapes,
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
            bvh: Some(bvh),
            shapes: ordered,
            original_index,
            bvh_index,
            bounds,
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
        let bvh = self.bvh.as_ref()?;
        let shear = RayShear::new(ray.dir);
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

    /// True if anything that `accept` accepts (see [`Accel::closest_hit_filtered`]) lies on
    /// the segment `(0, ray.t_max)`.
    #[inline]
    pub fn occluded_filtered(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, f32, [f32; 3]) -> bool,
    ) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let shear = RayShear::new(ray.dir);
        !bvh.ray_traverse_miss(Self::obvhs_ray(ray), |_, i| {
            match self.shapes[i].intersect(ray, &shear) {
                Some((t, b)) if accept(self.original_index[i], t, b) => t,
                _ => f32::INFINITY,
            }
        })
    }

    /// Bytes held by the tree and its primitives.
    pub fn memory_bytes(&self) -> usize {
        let tree = self.bvh.as_ref().map_or(0, |b| {
            b.nodes.capacity() * std::mem::size_of::<obvhs::cwbvh::node::CwBvhNode>()
                + b.primitive_indices.capacity() * 4
                + b.exact_node_aabbs
                    .as_ref()
                    .map_or(0, |a| a.capacity() * std::mem::size_of::<Aabb>())
        });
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
