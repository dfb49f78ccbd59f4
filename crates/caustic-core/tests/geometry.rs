//! Ray-primitive intersection against analytic answers, and the BVH against brute force.

use caustic_core::accel::{Accel, Layout, Shape};
use caustic_core::geometry::triangle::RayShear;
use caustic_core::geometry::{Ray, Sphere, Triangle, spawn_ray};
use glam::Vec3A;
use proptest::prelude::*;

fn sphere() -> Sphere {
    Sphere {
        center: Vec3A::new(1.0, 2.0, 3.0),
        radius: 2.0,
    }
}

#[test]
fn sphere_from_outside_hits_the_near_side() {
    let s = sphere();
    let ray = Ray::new(Vec3A::new(1.0, 2.0, 13.0), Vec3A::NEG_Z);
    let t = s.intersect(&ray).unwrap();
    assert!((t - 8.0).abs() < 1e-5);
    let (p, _, n) = s.surface_point(&ray, t);
    assert!((p - Vec3A::new(1.0, 2.0, 5.0)).length() < 1e-5);
    assert!((n - Vec3A::Z).length() < 1e-6);
}

#[test]
fn sphere_from_inside_hits_the_far_side() {
    let s = sphere();
    let ray = Ray::new(Vec3A::new(1.0, 2.5, 3.0), Vec3A::X);
    let t = s.intersect(&ray).unwrap();
    let expected = (4.0f32 - 0.25).sqrt();
    assert!((t - expected).abs() < 1e-5, "{t} vs {expected}");
}

#[test]
fn sphere_behind_and_beside_the_ray_is_missed() {
    let s = sphere();
    assert!(
        s.intersect(&Ray::new(Vec3A::new(1.0, 2.0, 13.0), Vec3A::Z))
            .is_none()
    );
    assert!(
        s.intersect(&Ray::new(Vec3A::new(3.5, 2.0, 13.0), Vec3A::NEG_Z))
            .is_none()
    );
    let mut short = Ray::new(Vec3A::new(1.0, 2.0, 13.0), Vec3A::NEG_Z);
    short.t_max = 7.9;
    assert!(s.intersect(&short).is_none(), "beyond t_max");
}

#[test]
fn sphere_tangent_ray_touches_once_or_misses_without_nan() {
    let s = sphere();
    let ray = Ray::new(Vec3A::new(3.0, 2.0, 13.0), Vec3A::NEG_Z);
    if let Some(t) = s.intersect(&ray) {
        assert!((t - 10.0).abs() < 1e-2, "{t}");
    }
}

#[test]
fn sphere_hit_works_with_unnormalised_directions() {
    let s = sphere();
    let ray = Ray::new(Vec3A::new(1.0, 2.0, 13.0), Vec3A::new(0.0, 0.0, -4.0));
    let t = s.intersect(&ray).unwrap();
    assert!((t - 2.0).abs() < 1e-5);
}

fn tri(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Triangle {
    Triangle {
        p: [a.into(), b.into(), c.into()],
    }
}

fn hit(t: &Triangle, ray: &Ray) -> Option<f32> {
    t.intersect(ray, &RayShear::new(ray.dir)).map(|h| h.t)
}

#[test]
fn triangle_hits_inside_with_right_barycentrics() {
    let t = tri([0., 0., 0.], [1., 0., 0.], [0., 1., 0.]);
    let ray = Ray::new(Vec3A::new(0.25, 0.5, 2.0), Vec3A::NEG_Z);
    let h = t.intersect(&ray, &RayShear::new(ray.dir)).unwrap();
    assert!((h.t - 2.0).abs() < 1e-6);
    assert!((h.b[0] - 0.25).abs() < 1e-6 && (h.b[1] - 0.25).abs() < 1e-6);
    assert!((h.b[2] - 0.5).abs() < 1e-6);
    // From behind too (no culling).
    let back = Ray::new(Vec3A::new(0.25, 0.5, -2.0), Vec3A::Z);
    assert!((hit(&t, &back).unwrap() - 2.0).abs() < 1e-6);
}

#[test]
fn triangle_misses_outside_behind_and_parallel() {
    let t = tri([0., 0., 0.], [1., 0., 0.], [0., 1., 0.]);
    assert!(hit(&t, &Ray::new(Vec3A::new(0.8, 0.8, 2.0), Vec3A::NEG_Z)).is_none());
    assert!(hit(&t, &Ray::new(Vec3A::new(0.2, 0.2, 2.0), Vec3A::Z)).is_none());
    assert!(hit(&t, &Ray::new(Vec3A::new(-1.0, 0.2, 0.0), Vec3A::X)).is_none());
    assert!(hit(&t, &Ray::new(Vec3A::new(-1.0, 0.2, 1.0), Vec3A::X)).is_none());
}

/// Rays through a shared edge or vertex of a fan of triangles hit at least one of them.
#[test]
fn shared_edges_and_vertices_leave_no_cracks() {
    // A fan of 8 triangles around the origin in the plane z = 0.
    let n = 8;
    let tris: Vec<Triangle> = (0..n)
        .map(|i| {
            let a0 = i as f32 / n as f32 * std::f32::consts::TAU;
            let a1 = (i + 1) as f32 / n as f32 * std::f32::consts::TAU;
            tri(
                [0., 0., 0.],
                [a0.cos(), a0.sin(), 0.],
                [a1.cos(), a1.sin(), 0.],
            )
        })
        .collect();
    let mut targets = vec![Vec3A::ZERO];
    for i in 0..n {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        for r in [0.1f32, 0.37, 0.5, 0.93] {
            targets.push(Vec3A::new(r * a.cos(), r * a.sin(), 0.0));
        }
    }
    for target in targets {
        for origin in [
            Vec3A::new(0.0, 0.0, 3.0),
            Vec3A::new(0.3, -0.7, 2.0),
            Vec3A::new(-1.1, 0.4, -1.7),
        ] {
            let ray = Ray::new(origin, target - origin);
            let hits = tris.iter().filter(|t| hit(t, &ray).is_some()).count();
            assert!(hits >= 1, "crack at {target} from {origin}");
        }
    }
}

#[test]
fn spawned_rays_do_not_hit_their_own_surface_at_any_scale() {
    for scale in [1e-3f32, 1.0, 1e4] {
        let s = Sphere {
            center: Vec3A::new(0.3, -0.2, 0.1) * scale,
            radius: 0.7 * scale,
        };
        let t = tri([-1., -1., 0.3], [1., -1., 0.3], [0.0, 1.2, 0.3]);
        let t = Triangle {
            p: t.p.map(|p| p * scale),
        };
        for i in 0..200 {
            let a = i as f32 * 0.7;
            let dir = Vec3A::new(a.cos(), a.sin(), -0.8 + (i as f32 / 200.0)).normalize();
            // Sphere: leave outward from a point hit from outside.
            let ray = Ray::new(s.center - dir * 3.0 * scale, dir);
            if let Some(th) = s.intersect(&ray) {
                let (p, err, n) = s.surface_point(&ray, th);
                let out = spawn_ray(p, err, n, reflect(dir, n));
                assert!(s.intersect(&out).is_none(), "sphere acne at scale {scale}");
            }
            let ray = Ray::new(
                Vec3A::new(0.0, 0.0, 2.0) * scale,
                Vec3A::new(dir.x, dir.y, -1.0),
            );
            let shear = RayShear::new(ray.dir);
            if let Some(h) = t.intersect(&ray, &shear) {
                let (p, err) = t.surface_point(h.b);
                let ng = t.cross().normalize();
                let back = spawn_ray(p, err, ng, reflect(ray.dir.normalize(), ng));
                assert!(hit(&t, &back).is_none(), "triangle acne at scale {scale}");
            }
        }
    }
}

fn reflect(d: Vec3A, n: Vec3A) -> Vec3A {
    d - 2.0 * d.dot(n) * n
}

fn random_shapes(seeds: &[(f32, f32, f32, f32)]) -> Vec<Shape> {
    seeds
        .iter()
        .enumerate()
        .map(|(i, &(x, y, z, s))| {
            let c = Vec3A::new(x, y, z);
            if i % 3 == 0 {
                Shape::Sphere(Sphere {
                    center: c,
                    radius: 0.05 + s.abs() * 0.5,
                })
            } else {
                let e1 = Vec3A::new(s, 0.3 * y.sin(), 0.5).normalize() * (0.2 + s.abs());
                let e2 = Vec3A::new(0.2 * x.cos(), s, -0.4).normalize() * (0.3 + s.abs());
                Shape::Triangle(Triangle {
                    p: [c, c + e1, c + e2],
                })
            }
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The flat layout of small scenes and the BVH find the same hits.
    #[test]
    fn flat_layout_equals_the_bvh(
        seeds in prop::collection::vec((-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0, -1.0f32..1.0), 1..=64),
        rays in prop::collection::vec((-8.0f32..8.0, -8.0f32..8.0, -8.0f32..8.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 32),
    ) {
        let shapes = random_shapes(&seeds);
        let flat = Accel::build_with(&shapes, Layout::Flat);
        let bvh = Accel::build_with(&shapes, Layout::Bvh);
        prop_assert_eq!(flat.layout(), Some(Layout::Flat));
        prop_assert_eq!(bvh.layout(), Some(Layout::Bvh));
        for (ox, oy, oz, dx, dy, dz) in rays {
            let dir = Vec3A::new(dx, dy, dz);
            prop_assume!(dir.length() > 1e-3);
            let ray = Ray::new(Vec3A::new(ox, oy, oz), dir.normalize());
            match (flat.closest_hit(&ray), bvh.closest_hit(&ray)) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    prop_assert!((a.t - b.t).abs() <= 1e-6 * a.t.max(1.0), "t {} vs {}", a.t, b.t);
                }
                (a, b) => prop_assert!(false, "flat {:?} vs bvh {:?}", a, b),
            }
            prop_assert_eq!(flat.occluded(&ray), bvh.occluded(&ray));
        }
    }

    /// The BVH's closest hit is the brute-force closest hit over every primitive.
    #[test]
    fn bvh_closest_hit_equals_brute_force(
        seeds in prop::collection::vec((-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0, -1.0f32..1.0), 1..200),
        rays in prop::collection::vec((-8.0f32..8.0, -8.0f32..8.0, -8.0f32..8.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 32),
    ) {
        let shapes = random_shapes(&seeds);
        let accel = Accel::build(&shapes);
        for (ox, oy, oz, dx, dy, dz) in rays {
            let dir = Vec3A::new(dx, dy, dz);
            prop_assume!(dir.length() > 1e-3);
            let ray = Ray::new(Vec3A::new(ox, oy, oz), dir.normalize());
            let bvh = accel.closest_hit(&ray);
            let brute = accel.closest_hit_brute_force(&ray);
            match (bvh, brute) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    prop_assert!((a.t - b.t).abs() <= 1e-5 * a.t.max(1.0), "t {} vs {}", a.t, b.t);
                    if a.prim != b.prim {
                        // Only a tie at the same distance may pick another primitive.
                        prop_assert!((a.t - b.t).abs() <= 1e-6 * a.t.max(1.0));
                    }
                }
                (a, b) => prop_assert!(false, "bvh {:?} vs brute force {:?}", a, b),
            }
            prop_assert_eq!(accel.occluded(&ray), brute.is_some());
        }
    }
}

#[test]
fn empty_and_single_primitive_scenes_work() {
    let empty = Accel::build(&[]);
    let ray = Ray::new(Vec3A::ZERO, Vec3A::X);
    assert!(empty.closest_hit(&ray).is_none());
    assert!(!empty.occluded(&ray));
    let one = Accel::build(&[Shape::Sphere(Sphere {
        center: Vec3A::new(5.0, 0.0, 0.0),
        radius: 1.0,
    })]);
    let h = one.closest_hit(&ray).unwrap();
    assert_eq!(h.prim, 0);
    assert!((h.t - 4.0).abs() < 1e-5);
}

/// The six walls of the unit cube as axis-aligned quads (two triangles each), whose
/// bounding boxes have zero thickness.
fn closed_cube() -> Vec<Shape> {
    caustic_core::desc::generate::unit_cube()
        .triangles()
        .map(Shape::Triangle)
        .collect()
}

/// In a closed box of quads (where the flat layout skips the second half of a quad once the
/// first is hit), both layouts find the same wall at the same distance.
#[test]
fn layouts_agree_inside_a_box_of_quads() {
    // Spheres after the walls: a wall hit must not end the search before them.
    let mut shapes = closed_cube();
    for k in 0..8 {
        let c = Vec3A::new((k & 1) as f32, ((k >> 1) & 1) as f32, (k >> 2) as f32);
        shapes.push(Shape::Sphere(Sphere {
            center: Vec3A::splat(0.25) + 0.5 * c,
            radius: 0.1,
        }));
    }
    let flat = Accel::build_with(&shapes, Layout::Flat);
    let bvh = Accel::build_with(&shapes, Layout::Bvh);
    for i in 0..5000u32 {
        let f = |k: u32| ((i * 7919 + k * 104_729) % 1000) as f32 / 1000.0;
        let o = Vec3A::new(0.05 + 0.9 * f(1), 0.05 + 0.9 * f(2), 0.05 + 0.9 * f(3));
        let d = Vec3A::new(f(4) - 0.5, f(5) - 0.5, f(6) - 0.5);
        if d.length() < 1e-3 {
            continue;
        }
        let ray = Ray::new(o, d);
        let (a, b) = (
            flat.closest_hit(&ray).unwrap(),
            bvh.closest_hit(&ray).unwrap(),
        );
        assert!((a.t - b.t).abs() <= 1e-6 * a.t, "{ray:?}: {a:?} vs {b:?}");
        // The same wall or sphere: the hit triangles' planes agree.
        match (shapes[a.prim as usize], shapes[b.prim as usize]) {
            (Shape::Triangle(x), Shape::Triangle(y)) => {
                let dot = x.cross().normalize().dot(y.cross().normalize());
                assert!(dot > 0.999, "{ray:?}: {a:?} vs {b:?}");
            }
            (Shape::Sphere(_), Shape::Sphere(_)) => assert_eq!(a.prim, b.prim),
            _ => panic!("{ray:?}: {a:?} vs {b:?}"),
        }
    }
}

/// Rays from inside a closed box always hit a wall, in both layouts, also when a direction
/// component is exactly zero (of either sign) and the origin lies on a wall's plane
/// extension: flat boxes and parallel rays must not fall between slabs.
#[test]
fn rays_inside_a_closed_box_always_hit_a_wall() {
    let shapes = closed_cube();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for layout in [Layout::Flat, Layout::Bvh] {
        let accel = Accel::build_with(&shapes, layout);
        for i in 0..20_000 {
            let o = Vec3A::new(
                0.01 + 0.98 * next(),
                0.01 + 0.98 * next(),
                0.01 + 0.98 * next(),
            );
            let mut d = Vec3A::new(next() - 0.5, next() - 0.5, next() - 0.5);
            // Every fourth ray has one or two exact zeros, with either sign.
            if i % 4 == 0 {
                d[i / 4 % 3] = if i % 8 == 0 { 0.0 } else { -0.0 };
            }
            if i % 12 == 0 {
                d[(i / 4 + 1) % 3] = -0.0;
            }
            if d.length() < 1e-3 {
                continue;
            }
            let ray = Ray::new(o, d);
            assert!(
                accel.closest_hit(&ray).is_some(),
                "{layout:?}: {ray:?} escaped"
            );
            assert!(accel.occluded(&ray), "{layout:?}: {ray:?} unoccluded");
        }
        // Aimed exactly at an edge or a corner, where two or three walls' boxes end and
        // rounding decides.
        for i in 0..20_000 {
            let o = Vec3A::new(
                0.01 + 0.98 * next(),
                0.01 + 0.98 * next(),
                0.01 + 0.98 * next(),
            );
            let mut target = Vec3A::new(next(), next(), next());
            target[i % 3] = (i / 3 % 2) as f32;
            target[(i + 1) % 3] = (i / 6 % 2) as f32;
            if i % 5 == 0 {
                target[(i + 2) % 3] = (i / 12 % 2) as f32;
            }
            let ray = Ray::new(o, target - o);
            assert!(
                accel.closest_hit(&ray).is_some(),
                "{layout:?}: {ray:?} escaped"
            );
            assert!(accel.occluded(&ray), "{layout:?}: {ray:?} unoccluded");
        }
        // Along the box's edges' planes: origin on the plane x = 0.5 and y = 0.5 exactly.
        for d in [
            Vec3A::X,
            Vec3A::NEG_X,
            Vec3A::Y,
            Vec3A::NEG_Z,
            Vec3A::new(0.0, -0.0, 1.0),
        ] {
            let ray = Ray::new(Vec3A::splat(0.5), d);
            let hit = accel.closest_hit(&ray).expect("axis ray escaped");
            assert!((hit.t - 0.5).abs() < 1e-6, "{layout:?}: t {}", hit.t);
        }
    }
}

/// A ray that runs exactly along a face of a primitive's box (a zero direction component,
/// the origin on the face's plane) still reaches the primitive: 0 times infinity must not
/// turn the slab test into a miss.
#[test]
fn a_ray_along_a_box_face_hits_the_edge_it_runs_along() {
    // A floor quad over x in [0.5, 1], z in [0, 1] at y = 0, and a ray in the plane x = 0.5.
    let p = [
        Vec3A::new(0.5, 0.0, 0.0),
        Vec3A::new(1.0, 0.0, 0.0),
        Vec3A::new(1.0, 0.0, 1.0),
        Vec3A::new(0.5, 0.0, 1.0),
    ];
    let shapes = [
        Shape::Triangle(Triangle {
            p: [p[0], p[2], p[1]],
        }),
        Shape::Triangle(Triangle {
            p: [p[0], p[3], p[2]],
        }),
    ];
    for layout in [Layout::Flat, Layout::Bvh] {
        let accel = Accel::build_with(&shapes, layout);
        for dir in [Vec3A::new(0.0, -1.0, 0.3), Vec3A::new(-0.0, -1.0, -0.2)] {
            let ray = Ray::new(Vec3A::new(0.5, 1.0, 0.5), dir);
            let hit = accel.closest_hit(&ray);
            assert!(hit.is_some(), "{layout:?}: {dir} missed the edge");
            assert!(accel.occluded(&ray), "{layout:?}: {dir} unoccluded");
        }
    }
}

/// Random triangles with degenerate ones among them: zero-area slivers (collinear corners),
/// repeated corners, and exact copies of a neighbour (a tie at equal distance).
fn random_meshy_shapes(seeds: &[(f32, f32, f32, f32)]) -> Vec<Shape> {
    let mut shapes = random_shapes(seeds);
    for (i, shape) in shapes.iter_mut().enumerate() {
        let Shape::Triangle(t) = shape else { continue };
        match i % 7 {
            1 => t.p[2] = t.p[0] + (t.p[1] - t.p[0]) * 0.5,
            3 => t.p[1] = t.p[0],
            _ => {}
        }
    }
    let copies: Vec<Shape> = shapes.iter().step_by(5).copied().collect();
    shapes.extend(copies);
    shapes
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// The 4-wide BVH with its triangle packets finds exactly what the scalar tests find
    /// over every primitive: the same distance bit for bit (the packet test does the scalar
    /// test's arithmetic lane by lane), the same primitive unless two tie, and the same
    /// answer to shadow queries, on rays of unbounded and of bounded length.
    #[test]
    fn bvh_packets_equal_brute_force_on_degenerate_meshes(
        seeds in prop::collection::vec((-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0, -1.0f32..1.0), 60..400),
        rays in prop::collection::vec((-8.0f32..8.0, -8.0f32..8.0, -8.0f32..8.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.5f32..12.0), 48),
    ) {
        let shapes = random_meshy_shapes(&seeds);
        let accel = Accel::build_with(&shapes, Layout::Bvh);
        prop_assert_eq!(accel.layout(), Some(Layout::Bvh));
        for (i, (ox, oy, oz, dx, dy, dz, length)) in rays.into_iter().enumerate() {
            let dir = Vec3A::new(dx, dy, dz);
            prop_assume!(dir.length() > 1e-3);
            let mut ray = Ray::new(Vec3A::new(ox, oy, oz), dir.normalize());
            if i % 2 == 1 {
                ray.t_max = length;
            }
            let bvh = accel.closest_hit(&ray);
            let brute = accel.closest_hit_brute_force(&ray);
            match (bvh, brute) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    prop_assert_eq!(a.t, b.t, "{:?}: {:?} vs {:?}", ray, a, b);
                    if a.prim == b.prim {
                        prop_assert_eq!(a.b, b.b);
                    }
                }
                (a, b) => prop_assert!(false, "{:?}: bvh {:?} vs brute force {:?}", ray, a, b),
            }
            prop_assert_eq!(accel.occluded(&ray), brute.is_some());
        }
    }
}

/// Rays from inside a closed, finely tessellated sphere aimed exactly at its vertices and
/// edge midpoints (where two or more triangles meet) always hit it in the BVH, and rays
/// from outside through those points do too: no crack between packets or leaves.
#[test]
fn rays_through_shared_edges_of_a_closed_mesh_never_escape() {
    let mesh = caustic_core::desc::generate::icosphere(3);
    let shapes: Vec<Shape> = mesh.triangles().map(Shape::Triangle).collect();
    let accel = Accel::build_with(&shapes, Layout::Bvh);
    let mut targets = Vec::new();
    for t in mesh.triangles() {
        targets.extend(t.p);
        targets.extend([0, 1, 2].map(|k| (t.p[k] + t.p[(k + 1) % 3]) * 0.5));
    }
    let origins = [
        Vec3A::ZERO,
        Vec3A::new(0.3, -0.2, 0.1),
        Vec3A::new(-0.05, 0.41, -0.33),
    ];
    for target in &targets {
        for o in origins {
            let ray = Ray::new(o, *target - o);
            assert!(accel.closest_hit(&ray).is_some(), "{ray:?} escaped");
            assert!(accel.occluded(&ray), "{ray:?} unoccluded");
        }
        let outside = *target * 3.0 + Vec3A::new(0.1, 0.2, -0.3);
        let ray = Ray::new(outside, *target - outside);
        assert!(accel.closest_hit(&ray).is_some(), "{ray:?} missed");
    }
}
