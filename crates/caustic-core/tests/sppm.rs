//! Stochastic progressive photon mapping (`--integrator sppm`): it converges to the path
//! tracer's image at the rate theory predicts, and a render made of passes is the same bits
//! on any number of threads, resumed after any pass or split into parts and assembled.

mod common;

use common::regions::{passes_into, raw};

use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::render::{Part, RenderRequest, TILE_SIZE, render};
use caustic_core::world::Scene;
use std::sync::OnceLock;

/// The Cornell box with its mirror and glass spheres (cornell-spheres) for SPPM.
fn cornell_sppm(width: u32, height: u32, photons_per_pass: Option<u32>) -> SceneDesc {
    let mut desc = common::cornell(true, width, height);
    desc.render.integrator = IntegratorKind::Sppm;
    desc.render.sppm.photons_per_pass = photons_per_pass;
    desc
}

/// A 16 x 16 path-traced reference of cornell-spheres: four renders of 4096 spp with
/// different seeds, their mean image, and per pixel the variance of that mean.
fn reference() -> &'static (Vec<[f64; 3]>, Vec<f64>) {
    static REF: OnceLock<(Vec<[f64; 3]>, Vec<f64>)> = OnceLock::new();
    REF.get_or_init(|| path_reference(common::cornell(true, 16, 16), 4096))
}

/// Four path-traced renders of `desc` at `spp` with different seeds: their mean image and
/// per pixel the variance of that mean.
fn path_reference(mut desc: SceneDesc, spp: u32) -> (Vec<[f64; 3]>, Vec<f64>) {
    {
        desc.render.integrator = IntegratorKind::Path;
        let (w, h) = (desc.camera.width, desc.camera.height);
        let images: Vec<Vec<[f64; 3]>> = (0..4)
            .map(|seed| {
                desc.render.seed = 1000 + seed;
                let scene = Scene::build(&desc);
                let integrator = Integrator::new(&scene, IntegratorKind::Path).unwrap();
                let mut film = Film::new(w, h);
                let request = RenderRequest {
                    spp,
                    samples: 0..spp,
                    seed: desc.render.seed,
                    threads: None,
                };
                render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
                pixels_f64(&film)
            })
            .collect();
        let n = images[0].len();
        let mean: Vec<[f64; 3]> = (0..n)
            .map(|i| [0, 1, 2].map(|c| images.iter().map(|im| im[i][c]).sum::<f64>() / 4.0))
            .collect();
        // Variance of the mean of four, per pixel (averaged over the channels).
        let var: Vec<f64> = (0..n)
            .map(|i| {
                let s: f64 = (0..3)
                    .map(|c| {
                        images
                            .iter()
                            .map(|im| (im[i][c] - mean[i][c]).powi(2))
                            .sum::<f64>()
                            / 3.0
                    })
                    .sum();
                s / 3.0 / 4.0
            })
            .collect();
        (mean, var)
    }
}

fn pixels_f64(film: &Film) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    for y in 0..film.height() {
        for x in 0..film.width() {
            out.push(film.pixel_f64(x, y));
        }
    }
    out
}

fn image_mean(pixels: &[[f64; 3]]) -> f64 {
    pixels
        .iter()
        .map(|p| p.iter().sum::<f64>() / 3.0)
        .sum::<f64>()
        / pixels.len() as f64
}

#[test]
fn the_image_mean_converges_to_the_path_tracers() {
    let (ref_pixels, _) = reference();
    let ref_mean = image_mean(ref_pixels);
    // The standard error of the reference's mean: pixels are independent.
    let se_ref = standard_error(reference());
    assert!(
        3.0 * se_ref < 0.003 * ref_mean,
        "the reference is too noisy to test 0.5 % ({se_ref})"
    );
    // The image mean does not depend on the resolution (a box filter): SPPM at 48 x 48,
    // where visible points cover more of the surfaces, so that fewer photons are wasted.
    // Across seeds 1-3 at 128 passes its mean spread by +-0.16 % (and the initial radius's
    // bias, -0.5 % after 16 passes, has shrunk below that).
    let desc = cornell_sppm(48, 48, Some(4096));
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Sppm).unwrap();
    let mut film = Film::new(48, 48);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        128,
        0..128,
        Part::WHOLE,
        2,
        &mut film,
    );
    let mean = image_mean(&pixels_f64(&film));
    let rel = mean / ref_mean - 1.0;
    eprintln!(
        "SPPM mean {mean}, path tracer {ref_mean} +- {se_ref}: {:+.3} %",
        rel * 100.0
    );
    assert!(
        rel.abs() < 0.005,
        "SPPM mean {mean} against the path tracer's {ref_mean} +- {se_ref}: {:.3} %",
        rel * 100.0
    );
}

/// The standard error of the mean of a reference's image: its pixels are independent.
fn standard_error((_, var): &(Vec<[f64; 3]>, Vec<f64>)) -> f64 {
    var.iter().sum::<f64>().sqrt() / var.len() as f64
}

#[test]
fn every_kind_of_light_converges_to_the_path_tracers_mean() {
    use caustic_core::desc::{DirectionalLightDesc, SpotLightDesc};
    use caustic_core::material::Bsdf;
    use caustic_core::{Color, Vec3};
    // The Cornell box without its spheres, a plastic red wall, a point, a spot and a
    // directional light (through the open front) and a background that is not black.
    // (Smooth mirrors and glass lit by point-like lights make caustics that the path tracer
    // cannot find: light, delta, diffuse, eye paths have no light sample and no chance of
    // hitting the light. With cornell-spheres and a point light, SPPM and the photon mapper
    // agreed on +4.7 % and +5.0 % over the path tracer; without the spheres all three
    // agree.)
    let scene_of = |w, h| {
        let mut d = common::cornell(false, w, h);
        d.materials[1].bsdf = Bsdf::Plastic {
            kd: Color::new(0.5, 0.1, 0.1),
            ks: Color::splat(0.3),
            exponent: 30.0,
        };
        d.point_lights
            .push(common::point_light([0.5, 1.5, 0.3], [0.6, 0.6, 0.6]));
        d.spot_lights.push(SpotLightDesc {
            position: Vec3::new(-0.6, 1.8, 0.5),
            direction: Vec3::new(0.3, -1.0, -0.2),
            intensity: Color::new(1.0, 1.5, 2.0),
            inner_angle: 0.3,
            outer_angle: 0.5,
        });
        d.directional_lights.push(DirectionalLightDesc {
            direction: Vec3::new(0.2, -0.4, -1.0),
            irradiance: Color::new(0.5, 0.4, 0.3),
        });
        d.background = Color::new(0.1, 0.15, 0.2);
        d
    };
    let reference = path_reference(scene_of(16, 16), 2048);
    let ref_mean = image_mean(&reference.0);
    let se = standard_error(&reference);
    let mut desc = scene_of(48, 48);
    desc.render.integrator = IntegratorKind::Sppm;
    desc.render.sppm.photons_per_pass = Some(4096);
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Sppm).unwrap();
    let mut film = Film::new(48, 48);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        256,
        0..256,
        Part::WHOLE,
        2,
        &mut film,
    );
    let mean = image_mean(&pixels_f64(&film));
    let rel = mean / ref_mean - 1.0;
    eprintln!(
        "every light: SPPM mean {mean}, path tracer {ref_mean} +- {se}: {:+.3} %",
        rel * 100.0
    );
    assert!(
        3.0 * se < 0.004 * ref_mean,
        "the reference is too noisy ({se})"
    );
    assert!(
        rel.abs() < 0.01,
        "SPPM mean {mean} against the path tracer's {ref_mean} +- {se}: {:.3} %",
        rel * 100.0
    );
}

#[test]
fn the_error_falls_with_the_passes_at_the_predicted_rate() {
    let (ref_pixels, ref_var) = reference();
    let noise_floor = ref_var.iter().sum::<f64>() / ref_var.len() as f64;
    let desc = cornell_sppm(16, 16, Some(1024));
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Sppm).unwrap();
    let total = 256;
    let mut film = Film::new(16, 16);
    let mut points = Vec::new(); // (ln passes, ln RMS error)
    let mut done = 0;
    for passes in [8u32, 16, 32, 64, 128, 256] {
        passes_into(
            &scene,
            &integrator,
            scene.render.seed,
            total,
            done..passes,
            Part::WHOLE,
            2,
            &mut film,
        );
        done = passes;
        let img = pixels_f64(&film);
        let mse = img
            .iter()
            .zip(ref_pixels)
            .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>() / 3.0)
            .sum::<f64>()
            / img.len() as f64;
        // The reference's own noise adds to the squared error; take it out.
        let rms = (mse - noise_floor).max(1e-12).sqrt();
        points.push((f64::from(passes).ln(), rms.ln()));
    }
    let n = points.len() as f64;
    let (mx, my) = (
        points.iter().map(|p| p.0).sum::<f64>() / n,
        points.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    eprintln!("log-log slope {slope:.3} ({points:?})");
    // Theory (Knaus & Zwicker 2011, sec. 4): with alpha = 2/3, R^2 falls as P^(-1/3), so
    // the bias (about R^2) does, and the variance of the photon estimate falls as
    // P^(-alpha): asymptotically the RMS error goes as P^(-1/3). The direct light is plain
    // Monte Carlo, P^(-1/2). Over the first passes the error falls faster: a pixel's first
    // update with photons multiplies R^2 by alpha at once, and the initial radius's bias
    // dominates (measured: -0.56 over 8-256 passes). A slope flatter than -1/4 would mean
    // the radius does not shrink (a biased, fixed-radius estimate levels off at its bias);
    // one steeper than -3/4 is faster than any term can fall.
    assert!(
        (-0.75..=-0.25).contains(&slope),
        "log-log slope of the RMS error against the passes: {slope} ({points:?})"
    );
}

#[test]
fn passes_are_the_same_bits_on_any_number_of_threads() {
    let desc = cornell_sppm(20, 18, Some(2000));
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Sppm).unwrap();
    let mut one = Film::new(20, 18);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        6,
        0..6,
        Part::WHOLE,
        1,
        &mut one,
    );
    let mut three = Film::new(20, 18);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        6,
        0..6,
        Part::WHOLE,
        3,
        &mut three,
    );
    assert!(one.photon_pixels().is_some());
    assert_eq!(raw(&one), raw(&three));
}

#[test]
fn a_resumed_render_and_assembled_parts_equal_the_whole_bit_for_bit() {
    // 40 x 36: three columns of tiles and a ragged edge.
    let (w, h) = (40, 36);
    let desc = cornell_sppm(w, h, Some(3000));
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Sppm).unwrap();
    let total = 10;
    let mut whole = Film::new(w, h);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        total,
        0..total,
        Part::WHOLE,
        2,
        &mut whole,
    );

    // Stopped after four passes, stored, read back and finished.
    let mut first = Film::new(w, h);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        total,
        0..4,
        Part::WHOLE,
        2,
        &mut first,
    );
    let mut resumed = Film::read_raw(w, h, &raw(&first)).unwrap();
    assert_eq!(resumed, first);
    passes_into(
        &scene,
        &integrator,
        scene.render.seed,
        total,
        4..total,
        Part::WHOLE,
        1,
        &mut resumed,
    );
    assert_eq!(raw(&resumed), raw(&whole));

    // Three parts, assembled tile by tile as `caustic merge` does.
    let count = 3;
    let parts: Vec<Film> = (0..count)
        .map(|index| {
            let mut film = Film::new(w, h);
            let part = Part { index, count };
            passes_into(
                &scene,
                &integrator,
                scene.render.seed,
                total,
                0..total,
                part,
                2,
                &mut film,
            );
            film
        })
        .collect();
    let mut merged = Film::new(w, h);
    for (i, tile) in merged.tiles(TILE_SIZE).iter().enumerate() {
        let src = &parts[i % count as usize];
        merged.copy_rect_from(src, tile.x0(), tile.y0(), tile.width(), tile.height());
    }
    assert_eq!(raw(&merged), raw(&whole));
    // Statistics that shrink pass by pass do not add.
    assert!(parts[0].clone().merge(&parts[1]).is_err());
}
