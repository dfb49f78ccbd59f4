//! Bidirectional path tracing and VCM under an environment map and through a thin lens:
//! BDPT (and light tracing alone, which sees the map only through the light subpaths it
//! emits) agrees with the path tracer per channel and region within the standard error,
//! VCM and SPPM converge to the path tracer's image under the map, and the renders are the
//! same bits on any number of threads and resumed.

mod common;

use common::regions::{passes_into, raw, region_stats, render_with};

use caustic_core::Color;
use caustic_core::Vec3;
use caustic_core::desc::{EnvironmentDesc, IntegratorKind, SceneDesc, ShapeDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::material::{Bsdf, Material};
use caustic_core::render::Part;
use caustic_core::world::Scene;

/// A sky map built in code: blue above, dark below the horizon, and a small bright sun
/// (one texel), turned 20 degrees about y.
fn sky() -> EnvironmentDesc {
    let (w, h) = (32u32, 17u32);
    let mut rgb = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let up = (1.0 - y as f32 / (h - 1) as f32).max(0.1);
            let sun = if (x, y) == (20, 4) { 30.0 } else { 0.0 };
            rgb.extend_from_slice(&[0.3 * up + sun, 0.5 * up + 0.9 * sun, 0.9 * up + 0.7 * sun]);
        }
    }
    EnvironmentDesc {
        width: w,
        height: h,
        rgb: std::sync::Arc::new(rgb),
        scale: 1.0,
        to_world: EnvironmentDesc::rotation_y(20.0),
    }
}

/// A diffuse sphere and a glossy plastic one on a diffuse floor under [`sky`], with a
/// constant background on top (no light: only camera walks find it), seen from above.
fn sky_scene(width: u32, height: u32) -> SceneDesc {
    let mut desc = SceneDesc {
        materials: vec![
            common::diffuse("ball", [0.7, 0.6, 0.5]),
            common::diffuse("floor", [0.5; 3]),
            Material::new(
                "plastic",
                Bsdf::Plastic {
                    kd: Color::new(0.1, 0.3, 0.5),
                    ks: Color::splat(0.3),
                    exponent: 20.0,
                },
            ),
        ],
        objects: vec![
            common::object(
                "ball",
                ShapeDesc::Sphere {
                    center: Vec3::ZERO,
                    radius: 1.0,
                },
                0,
            ),
            common::object(
                "glossy",
                ShapeDesc::Sphere {
                    center: Vec3::new(1.6, -0.4, 0.8),
                    radius: 0.6,
                },
                2,
            ),
            common::object(
                "floor",
                common::quad(
                    [
                        [-4.0, -1.0, -4.0],
                        [4.0, -1.0, -4.0],
                        [4.0, -1.0, 4.0],
                        [-4.0, -1.0, 4.0],
                    ],
                    [0.0, 1.0, 0.0],
                ),
                1,
            ),
        ],
        environment: Some(sky()),
        ..Default::default()
    };
    desc.background = Color::splat(0.05);
    desc.camera = caustic_core::desc::CameraDesc {
        eye: Vec3::new(0.5, 3.0, 3.5),
        look_at: Vec3::new(0.0, -0.5, 0.0),
        up: Vec3::Y,
        fov_x_degrees: 70.0,
        width,
        height,
        ..Default::default()
    };
    desc
}

/// The diffuse Cornell box (two white spheres at different depths) through a thin lens
/// focused on the box's middle (z = 0): the back wall lies behind the focal plane, the
/// front sphere and the box's front edges before it.
fn lens_box(width: u32, height: u32) -> SceneDesc {
    let mut desc = common::cornell(false, width, height);
    desc.camera.aperture_radius = 0.6;
    desc.camera.focus_distance = Some(3.4);
    desc
}

/// Asserts that `a` and `b` agree per region and channel within 5 combined standard
/// errors plus `bias` of `b` (0 for unbiased estimators), and that the test could see a
/// `sensitivity` relative error of the mean.
fn assert_agree(
    name: &str,
    a: &[[(f64, f64); 3]],
    b: &[[(f64, f64); 3]],
    bias: f64,
    sensitivity: f64,
) {
    let mut worst = 0.0f64;
    for (r, (ra, rb)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let ((ma, sa), (mb, sb)) = (ra[c], rb[c]);
            let se = (sa * sa + sb * sb).sqrt();
            let z = (ma - mb) / se.max(1e-12);
            worst = worst.max(z.abs());
            assert!(
                (ma - mb).abs() < 5.0 * se + bias * mb,
                "{name}: region {r} channel {c}: {ma} +- {sa} against {mb} +- {sb} (z = {z:.2})"
            );
            if mb > 0.05 {
                assert!(
                    5.0 * se < sensitivity * mb,
                    "{name}: region {r} channel {c}: too noisy to see {sensitivity}: {se} of {mb}"
                );
            }
        }
    }
    eprintln!("{name}: worst |z| {worst:.2}");
}

fn only_light_tracing(i: &mut Integrator) {
    if let Integrator::Vcm(v) = i {
        v.light_tracing_only = true;
    }
}

#[test]
fn bdpt_agrees_with_the_path_tracer_under_an_environment_map() {
    let desc = sky_scene(16, 12);
    let path = region_stats(&desc, IntegratorKind::Path, 128, 10, 2, |_| {});
    let bdpt = region_stats(&desc, IntegratorKind::Bdpt, 32, 10, 2, |_| {});
    assert_agree("bdpt, sky", &bdpt, &path, 0.0, 0.05);
}

#[test]
fn light_tracing_alone_agrees_with_the_path_tracer_under_an_environment_map() {
    // Light tracing alone sees the map (apart from the camera rays that leave the scene
    // directly) only through the light subpaths that start on the scene's disc: this
    // checks their emission (direction from the map, point on the disc, throughput).
    // The constant background is no light: without it the two must agree.
    let mut desc = sky_scene(16, 12);
    desc.background = Color::ZERO;
    let path = region_stats(&desc, IntegratorKind::Path, 256, 10, 2, |_| {});
    let lt = region_stats(&desc, IntegratorKind::Bdpt, 256, 10, 2, only_light_tracing);
    // (assert_agree also checks that the test would see a 10 % error.)
    assert_agree("light tracing, sky", &lt, &path, 0.0, 0.1);
}

#[test]
fn bdpt_and_light_tracing_agree_with_the_path_tracer_through_a_thin_lens() {
    // 4 x 4 regions of 4 x 4 pixels: the blur moves light between them.
    let desc = lens_box(16, 16);
    let path = region_stats(&desc, IntegratorKind::Path, 256, 10, 4, |_| {});
    let bdpt = region_stats(&desc, IntegratorKind::Bdpt, 64, 10, 4, |_| {});
    assert_agree("bdpt, thin lens", &bdpt, &path, 0.0, 0.1);
    let lt = region_stats(&desc, IntegratorKind::Bdpt, 128, 10, 4, only_light_tracing);
    assert_agree("light tracing, thin lens", &lt, &path, 0.0, 0.12);
}

/// The mean colour of `film`, per channel.
fn mean3(film: &Film) -> [f64; 3] {
    let m = film.mean_color();
    [m.r() as f64, m.g() as f64, m.b() as f64]
}

fn mean_se(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[test]
fn vcm_and_sppm_converge_to_the_path_tracer_under_a_map_through_a_lens() {
    // The sky scene through a thin lens focused on the big sphere: the image mean per
    // channel within 5 standard errors plus 2 % for the merging radius's blur.
    let mut desc = sky_scene(16, 12);
    desc.camera.aperture_radius = 0.2;
    desc.camera.focus_distance = Some(3.8);
    desc.render.sppm.photons_per_pass = Some(2048);
    let runs = |kind, spp| -> Vec<[f64; 3]> {
        (0..4)
            .map(|s| mean3(&render_with(&desc, kind, spp, 40 + s, |_| {})))
            .collect()
    };
    let path = runs(IntegratorKind::Path, 128);
    for (kind, passes) in [(IntegratorKind::Vcm, 48), (IntegratorKind::Sppm, 64)] {
        let other = runs(kind, passes);
        for c in 0..3 {
            let (a, sa) = mean_se(&path.iter().map(|m| m[c]).collect::<Vec<_>>());
            let (b, sb) = mean_se(&other.iter().map(|m| m[c]).collect::<Vec<_>>());
            eprintln!(
                "{kind:?} channel {c}: path {a:.4} +- {sa:.4}, {b:.4} +- {sb:.4} ({:+.2} %)",
                100.0 * (b / a - 1.0)
            );
            assert!(
                (a - b).abs() < 5.0 * sa.hypot(sb) + 0.02 * a,
                "{kind:?} channel {c}: {b} vs path {a}"
            );
        }
    }
}

#[test]
fn env_lit_lens_renders_are_the_same_bits_on_any_threads_and_resumed() {
    let (w, h) = (40, 36);
    let mut desc = sky_scene(w, h);
    desc.camera.aperture_radius = 0.2;
    let scene = Scene::build(&desc);
    for kind in [IntegratorKind::Bdpt, IntegratorKind::Vcm] {
        let integrator = Integrator::new(&scene, kind).unwrap();
        let total = 4;
        let mut one = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            0..total,
            Part::WHOLE,
            1,
            &mut one,
        );
        let mut three = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            0..total,
            Part::WHOLE,
            3,
            &mut three,
        );
        assert_eq!(raw(&one), raw(&three), "{kind:?}: threads");
        let mut first = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            0..1,
            Part::WHOLE,
            2,
            &mut first,
        );
        let mut resumed = Film::read_raw(w, h, &raw(&first)).unwrap();
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            1..total,
            Part::WHOLE,
            2,
            &mut resumed,
        );
        assert_eq!(raw(&resumed), raw(&one), "{kind:?}: resumed");
        assert!(one.mean_color().max_element() > 0.0);
    }
}
