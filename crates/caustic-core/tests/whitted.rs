//! The Whitted integrator on analytic and canonical scenes; determinism and scale
//! invariance of the whole render.

mod common;

use caustic_core::Color;
use caustic_core::desc::SceneDesc;
use caustic_core::film::Film;
use caustic_core::integrator::{Integrator, TraceStats};
use caustic_core::render::{RenderRequest, render};
use caustic_core::sampling::Sampler;
use caustic_core::world::Scene;
use glam::{Vec2, Vec3A};
use std::f32::consts::PI;

fn render_desc(desc: &SceneDesc, spp: u32, threads: usize) -> Film {
    let scene = Scene::build(desc);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed: 7,
        threads: Some(threads),
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    film
}

/// A white diffuse plane y = 0 under a point light, seen from above.
fn lit_plane(albedo: f32, light: [f32; 3], intensity: f32) -> SceneDesc {
    common::lit_plane(
        [albedo; 3],
        vec![common::point_light(light, [intensity; 3])],
    )
}

#[test]
fn diffuse_plane_under_a_point_light_matches_the_analytic_radiance_per_pixel() {
    let (albedo, light, intensity) = (0.6, [0.4, 1.5, -0.3], 3.0);
    let desc = lit_plane(albedo, light, intensity);
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let light = Vec3A::from(light);
    for y in 0..desc.camera.height {
        for x in 0..desc.camera.width {
            let ray = scene
                .camera
                .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::ZERO);
            let mut sampler = Sampler::new(0, 0, 0, 1);
            let l = integrator.li(&scene, &ray, &mut sampler, &mut TraceStats::default());
            // Where the ray meets the plane, L = albedo/pi * I cos(theta) / d^2.
            let t = -ray.origin.y / ray.dir.y;
            let p = ray.at(t);
            let to_light = light - p;
            let d2 = to_light.length_squared();
            let cos = to_light.y / d2.sqrt();
            let expected = albedo / PI * intensity * cos / d2;
            for c in 0..3 {
                let rel = (l[c] - expected).abs() / expected;
                assert!(rel < 1e-4, "pixel ({x},{y}): {} vs {expected}", l[c]);
            }
        }
    }
}

#[test]
fn same_seed_same_image_on_one_and_two_threads() {
    let desc = common::cornell(true, 64, 48);
    let a = render_desc(&desc, 5, 1).to_rgb_f32();
    let b = render_desc(&desc, 5, 2).to_rgb_f32();
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
}

/// The same scene scaled by 1e-3 and 1e4 renders the same image: no acne, no leaks.
#[test]
fn cornell_spheres_renders_the_same_at_any_scale() {
    let desc = common::cornell(true, 96, 96);
    let reference = render_desc(&desc, 4, 2).to_rgb_f32();
    for scale in [1e-3f32, 1e4] {
        let img = render_desc(&common::scaled(&desc, scale), 4, 2).to_rgb_f32();
        let n = reference.len() as f32;
        let mean_ref: f32 = reference.iter().sum::<f32>() / n;
        let mean_abs_diff: f32 = reference
            .iter()
            .zip(&img)
            .map(|(a, b)| (a - b).abs())
            .sum::<f32>()
            / n;
        // Pixels that differ visibly (rounding can move a silhouette sample, nothing more).
        let differing = reference
            .iter()
            .zip(&img)
            .filter(|(a, b)| (*a - *b).abs() > 0.02 * (a.abs() + 0.05))
            .count();
        assert!(
            mean_abs_diff < 1e-3 * mean_ref,
            "scale {scale}: mean |diff| {mean_abs_diff} (mean {mean_ref})"
        );
        assert!(
            (differing as f32) < 0.002 * n,
            "scale {scale}: {differing} of {n} values differ"
        );
    }
}

#[test]
fn cornell_spheres_has_the_expected_light_and_colours() {
    let desc = common::cornell(true, 64, 64);
    let film = render_desc(&desc, 4, 2);
    // The lamp is visible at the top centre with its own radiance.
    let lamp = film.pixel(32, 6);
    assert!(
        Vec3A::from(lamp - Color::new(17.0, 12.0, 4.0)).length() < 1e-3,
        "{lamp}"
    );
    // The left wall is red, the right wall green.
    let left = film.pixel(2, 32);
    let right = film.pixel(61, 32);
    assert!(
        left.r() > 3.0 * left.g() && left.r() > 3.0 * left.b(),
        "{left}"
    );
    assert!(
        right.g() > 2.0 * right.r() && right.g() > 2.0 * right.b(),
        "{right}"
    );
}

/// A diffuse plane whose vertices all have colour (0.5, 0.5, 0.5) (glTF COLOR_0, a factor
/// of the base colour) reflects half the light of the same plane without colours: per
/// pixel, to rounding, with the Whitted and the path tracer (nothing else in the scene, so
/// both see the point light directly, with the same samples).
#[test]
fn vertex_colour_of_one_half_halves_the_radiance_of_a_diffuse_plane() {
    use caustic_core::desc::{IntegratorKind, ShapeDesc};
    for kind in [IntegratorKind::Whitted, IntegratorKind::Path] {
        let mut plain = lit_plane(0.6, [0.4, 1.5, -0.3], 3.0);
        plain.render.integrator = kind;
        let mut colored = plain.clone();
        let ShapeDesc::Mesh(m) = &mut colored.objects[0].shape else {
            unreachable!()
        };
        m.colors = vec![Color::new(0.5, 0.5, 0.5); m.positions.len()];
        let (a, b) = (Scene::build(&plain), Scene::build(&colored));
        let ia = Integrator::new(&a, kind).unwrap();
        let ib = Integrator::new(&b, kind).unwrap();
        for y in 0..plain.camera.height {
            for x in 0..plain.camera.width {
                let ray = a
                    .camera
                    .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), Vec2::ZERO);
                let li = |s: &Scene, i: &Integrator| {
                    let pixel = u64::from(y * plain.camera.width + x);
                    let mut sampler = Sampler::new(7, pixel, 0, 1);
                    i.li(s, &ray, &mut sampler, &mut TraceStats::default())
                };
                let (la, lb) = (li(&a, &ia), li(&b, &ib));
                for c in 0..3 {
                    assert!(la[c] > 0.0, "{kind:?} pixel ({x},{y}) is black");
                    let rel = (lb[c] - 0.5 * la[c]).abs() / (0.5 * la[c]);
                    assert!(
                        rel < 1e-5,
                        "{kind:?} pixel ({x},{y}): {} vs {}",
                        lb[c],
                        la[c]
                    );
                }
            }
        }
    }
}
