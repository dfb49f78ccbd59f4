//! Instanced meshes (`ShapeDesc::Instance`): a mesh stored once and placed by transforms
//! must trace, shade and render as the same mesh with its vertices transformed.

mod common;

use caustic_core::Color;
use caustic_core::desc::{InstanceDesc, IntegratorKind, MeshDesc, SceneDesc, ShapeDesc};
use caustic_core::film::Film;
use caustic_core::geometry::Ray;
use caustic_core::integrator::Integrator;
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;
use common::{cornell, object, uv_sphere};
use glam::{Affine3A, Quat, Vec3, Vec3A};
use std::sync::Arc;

/// Placements: rotated, non-uniformly scaled and moved (all keeping orientation).
fn placements() -> Vec<Affine3A> {
    vec![
        Affine3A::from_scale_rotation_translation(
            Vec3::new(0.25, 0.35, 0.25),
            Quat::from_rotation_y(0.4),
            Vec3::new(-0.45, 0.4, -0.3),
        ),
        Affine3A::from_scale_rotation_translation(
            Vec3::new(0.3, 0.2, 0.4),
            Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 0.2),
            Vec3::new(0.4, 0.6, 0.2),
        ),
        Affine3A::from_scale_rotation_translation(
            Vec3::splat(0.2),
            Quat::IDENTITY,
            Vec3::new(0.0, 1.5, -0.2),
        ),
    ]
}

/// A smooth-shaded sphere mesh of unit radius with texture coordinates (for the shading
/// data that instances share).
fn unit_ball() -> MeshDesc {
    let mut m = uv_sphere(Vec3::ZERO, 1.0, 12, 20);
    m.uvs = m
        .positions
        .iter()
        .map(|p| glam::Vec2::new(0.5 + 0.5 * p.x, 0.5 - 0.5 * p.y))
        .collect();
    m
}

/// `mesh` with its positions carried by `to_world` and its normals by the inverse
/// transpose: what an importer that flattens instances gives.
fn flattened(mesh: &MeshDesc, to_world: &Affine3A) -> MeshDesc {
    let normal = to_world.matrix3.inverse().transpose();
    MeshDesc {
        positions: mesh
            .positions
            .iter()
            .map(|&p| to_world.transform_point3(p))
            .collect(),
        normals: mesh
            .normals
            .iter()
            .map(|&n| Vec3::from(normal * Vec3A::from(n)).normalize())
            .collect(),
        ..mesh.clone()
    }
}

/// cornell-diffuse with the ball placed at each of [`placements`], once as instances of
/// one shared mesh and once flattened into meshes of their own, material `material`.
fn both_ways(material: u32) -> (SceneDesc, SceneDesc) {
    let ball = Arc::new(unit_ball());
    let mut instanced = cornell(false, 48, 48);
    let mut flat = instanced.clone();
    for (k, to_world) in placements().into_iter().enumerate() {
        instanced.objects.push(object(
            &format!("ball {k}"),
            ShapeDesc::Instance(InstanceDesc {
                mesh: ball.clone(),
                to_world,
            }),
            material,
        ));
        flat.objects.push(object(
            &format!("ball {k}"),
            ShapeDesc::Mesh(flattened(&ball, &to_world)),
            material,
        ));
    }
    (instanced, flat)
}

/// A deterministic stream of numbers in [0, 1).
fn uniform(state: &mut u64) -> f32 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 40) as f32 / (1u64 << 24) as f32
}

/// Rays from inside the box in every direction.
fn rays(n: usize) -> Vec<Ray> {
    let mut s = 7u64;
    (0..n)
        .map(|_| {
            let o = Vec3A::new(
                -0.95 + 1.9 * uniform(&mut s),
                0.05 + 1.9 * uniform(&mut s),
                -0.95 + 1.9 * uniform(&mut s),
            );
            let d = loop {
                let d = Vec3A::new(
                    2.0 * uniform(&mut s) - 1.0,
                    2.0 * uniform(&mut s) - 1.0,
                    2.0 * uniform(&mut s) - 1.0,
                );
                if d.length_squared() > 1e-3 && d.length_squared() <= 1.0 {
                    break d.normalize();
                }
            };
            Ray::new(o, d)
        })
        .collect()
}

#[test]
fn instances_hit_and_shade_as_the_flattened_meshes() {
    let (instanced, flat) = both_ways(0);
    let (a, b) = (Scene::build(&instanced), Scene::build(&flat));
    assert_eq!(a.stats().triangles, b.stats().triangles);
    let mut hits = 0;
    let mut ball_hits = 0;
    let walls = cornell(false, 8, 8)
        .objects
        .iter()
        .map(|o| o.shape.triangle_count())
        .sum::<usize>() as u32;
    for ray in rays(20_000) {
        let (ha, hb) = (a.intersect(&ray), b.intersect(&ray));
        match (ha, hb) {
            (None, None) => {}
            (Some(ha), Some(hb)) => {
                hits += 1;
                // Instances are met in object space: the same hit up to the rounding of
                // the coordinates.
                let tol = 1e-5 * (1.0 + ray.origin.abs().max_element() + hb.t);
                assert!((ha.t - hb.t).abs() <= tol, "t {} vs {}", ha.t, hb.t);
                // A tie at an edge may pick the neighbour; elsewhere the same triangle.
                if ha.prim != hb.prim {
                    assert!((ha.t - hb.t).abs() <= tol);
                    continue;
                }
                if ha.prim >= walls {
                    ball_hits += 1;
                }
                assert!((ha.p - hb.p).length() <= 1e-4 * (1.0 + hb.p.length()));
                assert!(ha.n.dot(hb.n) > 1.0 - 1e-5, "{} vs {}", ha.n, hb.n);
                // Under a non-uniform scale, normals interpolated in object space and then
                // carried out differ slightly from normals carried out and then
                // interpolated; a wrong normal transform differs by far more.
                assert!(ha.ns.dot(hb.ns) > 1.0 - 1e-3, "{} vs {}", ha.ns, hb.ns);
                assert_eq!(ha.front_face, hb.front_face);
                assert!((ha.uv - hb.uv).length() < 1e-4);
                assert_eq!(ha.material, hb.material);
            }
            (ha, hb) => panic!("one hit, one miss: {ha:?} / {hb:?} on {ray:?}"),
        }
        let segment = Ray { t_max: 1.5, ..ray };
        assert_eq!(a.occluded(&segment), b.occluded(&segment));
    }
    assert!(hits > 15_000, "{hits} hits");
    assert!(ball_hits > 1_000, "{ball_hits} rays met an instance");
}

#[test]
fn the_tree_finds_the_brute_force_hit_through_instances() {
    let (instanced, _) = both_ways(0);
    let scene = Scene::build(&instanced);
    let accel = scene.accel();
    for ray in rays(5_000) {
        let fast = accel.closest_hit(&ray);
        let slow = accel.closest_hit_brute_force(&ray);
        match (fast, slow) {
            (None, None) => {}
            (Some(f), Some(s)) => {
                // The tree meets instances in object space, brute force in world space:
                // the same hit up to rounding of the coordinates.
                let scale = 1.0 + ray.origin.abs().max_element() + s.t;
                assert!((f.t - s.t).abs() <= 1e-5 * scale, "{f:?} vs {s:?}");
            }
            other => panic!("{other:?} on {ray:?}"),
        }
    }
}

#[test]
fn a_shared_mesh_is_stored_once() {
    let mesh = Arc::new(uv_sphere(Vec3::ZERO, 1.0, 64, 128));
    let count = 40;
    let mut instanced = cornell(false, 8, 8);
    let mut flat = instanced.clone();
    for k in 0..count {
        let to_world = Affine3A::from_scale_rotation_translation(
            Vec3::splat(0.02),
            Quat::from_rotation_y(k as f32),
            Vec3::new(-0.9 + 0.045 * k as f32, 1.0, 0.0),
        );
        instanced.objects.push(object(
            "ball",
            ShapeDesc::Instance(InstanceDesc {
                mesh: mesh.clone(),
                to_world,
            }),
            0,
        ));
        flat.objects.push(object(
            "ball",
            ShapeDesc::Mesh(flattened(&mesh, &to_world)),
            0,
        ));
    }
    let (a, b) = (Scene::build(&instanced), Scene::build(&flat));
    assert_eq!(a.stats().triangles, b.stats().triangles);
    assert_eq!(a.accel().len(), b.accel().len());
    let stored = a.accel().stored_len();
    assert_eq!(stored, b.accel().len() - (count - 1) * mesh.indices.len());
    // One mesh's tree and shading data against forty.
    assert!(
        a.memory_bytes() * 10 < b.memory_bytes(),
        "{} vs {} bytes",
        a.memory_bytes(),
        b.memory_bytes()
    );
}

fn render_mean(desc: &SceneDesc, spp: u32, seed: u64) -> (Film, Color) {
    let scene = Scene::build(desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let mut film = Film::new(scene.camera.width(), scene.camera.height());
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: None,
    };
    let report = render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    assert_eq!(report.dropped_samples, 0);
    let mean = film.mean_color();
    (film, mean)
}

#[test]
fn instanced_renders_match_flattened_ones_pixel_by_pixel() {
    // Diffuse balls, and emissive ones (their lights are placed too).
    for material in [0, 3] {
        let (instanced, flat) = both_ways(material);
        let (fa, ma) = render_mean(&instanced, 16, 3);
        let (fb, mb) = render_mean(&flat, 16, 3);
        // The same seed: sample for sample the same paths, except where rounding sends one
        // across an edge; so pixels agree closely, not only means.
        let mut differing = 0;
        for y in 0..fa.height() {
            for x in 0..fa.width() {
                let (pa, pb) = (fa.pixel(x, y), fb.pixel(x, y));
                if (pa - pb).abs().max_element() > 1e-3 * (1.0 + pb.max_element()) {
                    differing += 1;
                }
            }
        }
        let pixels = fa.width() * fa.height();
        assert!(
            differing * 20 < pixels,
            "{differing} of {pixels} pixels differ"
        );
        let rel = ((ma - mb).abs() / mb).max_element();
        assert!(rel < 5e-3, "means {ma:?} vs {mb:?} (material {material})");
        if material == 3 {
            // The emissive balls brighten the image: their lights are really there.
            let (_, plain) = render_mean(&both_ways(0).1, 16, 3);
            assert!(ma.max_element() > 1.05 * plain.max_element());
        }
    }
}
