//! SPPM, BDPT and VCM in scenes with participating media, with scenes built in code:
//!
//! - in a purely absorbing fog under a point light, one bounce: each agrees per channel
//!   and region with the closed form (rho / pi) I cos / d^2 exp(-sigma_a (d_light +
//!   d_camera)), averaged over sub-pixel rays;
//! - in a foggy Cornell box, and with a glass sphere that holds a scattering medium, BDPT
//!   and VCM agree with the volumetric path tracer per channel and region within the
//!   standard error, SPPM within it plus its (shrinking) bias;
//! - renders of the foggy box are the same bits on any number of threads, resumed after a
//!   pass and split into parts.
//!
//! The MIS weights with medium vertices are tested in `vcm.rs` (they sum to one on random
//! paths). Tolerances are 5 standard errors of the difference (estimated from independent
//! seeds), and each comparison checks that it could see a small relative error.

mod common;

use common::regions::{passes_into, raw, render_image};

use caustic_core::desc::{IntegratorKind, MediumDesc, SceneDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::medium::{Homogeneous, Medium};
use caustic_core::render::{Part, TILE_SIZE};
use caustic_core::world::Scene;

fn fog(name: &str, sigma_a: [f32; 3], sigma_s: [f32; 3], g: f32) -> MediumDesc {
    MediumDesc {
        name: name.into(),
        medium: Medium::Homogeneous(Homogeneous::new(sigma_a.into(), sigma_s.into(), g)),
    }
}

/// The diffuse Cornell box (or with its mirror and glass spheres) filled with fog that
/// scatters a little forwards, camera included.
fn foggy_cornell(spheres: bool, width: u32, height: u32) -> SceneDesc {
    let mut desc = common::cornell(spheres, width, height);
    desc.media
        .push(fog("fog", [0.02, 0.02, 0.03], [0.15, 0.12, 0.1], 0.3));
    desc.medium = Some(0);
    desc.render.sppm.photons_per_pass = Some(8192);
    desc
}

/// Per region (a `regions` x `regions` grid) and channel, the mean over `seeds`
/// independent renders and the standard error of that mean.
fn region_stats(
    desc: &SceneDesc,
    kind: IntegratorKind,
    spp: u32,
    seeds: u64,
    regions: u32,
) -> Vec<[(f64, f64); 3]> {
    let (w, h) = (desc.camera.width, desc.camera.height);
    let per_seed: Vec<Vec<[f64; 3]>> = (0..seeds)
        .map(|seed| {
            let film = render_image(desc, kind, spp, 300 + seed);
            region_means(w, h, regions, |x, y| film.pixel_f64(x, y))
        })
        .collect();
    (0..(regions * regions) as usize)
        .map(|r| {
            [0, 1, 2].map(|c| {
                let n = seeds as f64;
                let mean = per_seed.iter().map(|s| s[r][c]).sum::<f64>() / n;
                let var = per_seed
                    .iter()
                    .map(|s| (s[r][c] - mean).powi(2))
                    .sum::<f64>()
                    / (n - 1.0);
                (mean, (var / n).sqrt())
            })
        })
        .collect()
}

/// The mean of `pixel` over each region of a `regions` x `regions` grid.
fn region_means(
    w: u32,
    h: u32,
    regions: u32,
    pixel: impl Fn(u32, u32) -> [f64; 3],
) -> Vec<[f64; 3]> {
    let mut sums = vec![[0.0f64; 3]; (regions * regions) as usize];
    for y in 0..h {
        for x in 0..w {
            let r = (y * regions / h * regions + x * regions / w) as usize;
            let p = pixel(x, y);
            for c in 0..3 {
                sums[r][c] += p[c] / f64::from(w * h / (regions * regions));
            }
        }
    }
    sums
}

/// Asserts that `a` and `b` agree per region and channel within 5 combined standard errors
/// plus `bias` (relative to `b`), and that the test could see a `sensitivity` relative
/// error in most of them (the median relative standard error: in fog, the regions under
/// the light are several times noisier than the others, BDPT's most).
fn assert_agree(
    name: &str,
    a: &[[(f64, f64); 3]],
    b: &[[(f64, f64); 3]],
    bias: f64,
    sensitivity: f64,
) {
    let mut worst = 0.0f64;
    let mut relative_se = Vec::new();
    let mut failures = Vec::new();
    for (r, (ra, rb)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let ((ma, sa), (mb, sb)) = (ra[c], rb[c]);
            let se = (sa * sa + sb * sb).sqrt();
            let z = (ma - mb) / se.max(1e-12);
            worst = worst.max(z.abs());
            if (ma - mb).abs() >= 5.0 * se + bias * mb.abs() {
                failures.push(format!(
                    "region {r} channel {c}: {ma} +- {sa} against {mb} +- {sb} (z = {z:.2})"
                ));
            }
            if mb > 0.02 {
                relative_se.push(se / mb);
            }
        }
    }
    relative_se.sort_by(f64::total_cmp);
    let median_se = relative_se[relative_se.len() / 2];
    let worst_se = relative_se.last().copied().unwrap_or(0.0);
    eprintln!(
        "{name}: worst |z| {worst:.2}; relative SE median {median_se:.4}, largest {worst_se:.4}"
    );
    assert!(failures.is_empty(), "{name}: {failures:#?}");
    assert!(
        5.0 * median_se < sensitivity,
        "{name}: too noisy to see a relative error of {sensitivity}: median SE {median_se}"
    );
}

// ---------------------------------------------------------------- closed form

#[test]
fn a_floor_in_absorbing_fog_under_a_point_light_matches_the_closed_form() {
    // One bounce (light, floor, camera): light sampling and light tracing for BDPT and
    // VCM, light sampling alone for SPPM (its photons carry only light that bounced).
    let sigma_a = [0.1f32, 0.25, 0.5];
    let (rho, intensity, light) = (0.6f64, [2.0f32, 3.0, 4.0], [0.4f32, 1.2, -0.3]);
    let mut desc = common::lit_plane([rho as f32; 3], vec![common::point_light(light, intensity)]);
    desc.camera.width = 16;
    desc.camera.height = 12;
    desc.camera.eye = caustic_core::Vec3::new(0.3, 2.0, 0.2);
    desc.media.push(fog("ink", sigma_a, [0.0; 3], 0.0));
    desc.medium = Some(0);
    desc.render.vcm.max_depth = Some(1);
    // A merging radius small against the floor's gradient (the default, 1/200 of the
    // 100-unit plane's diagonal, blurs it by 5 %).
    desc.render.vcm.initial_radius = Some(0.02);
    desc.render.sppm.max_depth = 1;
    desc.render.sppm.photons_per_pass = Some(2048);
    let scene = Scene::build(&desc);
    let (w, h) = (desc.camera.width, desc.camera.height);
    let l = glam::DVec3::from_array(light.map(f64::from));
    let expected_pixel = |x: u32, y: u32| {
        let rays = common::sub_pixel_rays(&scene.camera, x, y, 6);
        let mut sum = [0.0f64; 3];
        for (o, d) in &rays {
            let t = -o.y / d.y;
            let p = *o + *d * t;
            let to_light = l - p;
            let dl = to_light.length();
            let cos = to_light.y / dl;
            for c in 0..3 {
                let s = f64::from(sigma_a[c]);
                sum[c] += rho / std::f64::consts::PI * f64::from(intensity[c]) * cos / (dl * dl)
                    * (-s * (dl + t)).exp();
            }
        }
        sum.map(|v| v / rays.len() as f64)
    };
    let expected = region_means(w, h, 2, expected_pixel);
    let exact: Vec<[(f64, f64); 3]> = expected.iter().map(|r| r.map(|m| (m, 0.0))).collect();
    for (kind, passes) in [
        (IntegratorKind::Bdpt, 64),
        (IntegratorKind::Vcm, 64),
        (IntegratorKind::Sppm, 32),
    ] {
        // 40 seeds: with 8, the standard error's own error let |z| reach 4 on a correct
        // render.
        let got = region_stats(&desc, kind, passes, 40, 2);
        assert_agree(&format!("{kind:?}, absorbing fog"), &got, &exact, 0.0, 0.04);
    }
    // The test sees the fog: without it the floor is brighter than the bound allows.
    let mut clear = desc.clone();
    clear.medium = None;
    let got = region_stats(&clear, IntegratorKind::Bdpt, 16, 4, 2);
    assert!(got[0][2].0 > 1.1 * expected[0][2], "{got:?} {expected:?}");
}

// ---------------------------------------------------------------- against the path tracer

#[test]
fn bdpt_vcm_and_sppm_agree_with_the_path_tracer_in_the_foggy_box() {
    let desc = foggy_cornell(false, 16, 16);
    let path = region_stats(&desc, IntegratorKind::Path, 256, 12, 2);
    let bdpt = region_stats(&desc, IntegratorKind::Bdpt, 32, 12, 2);
    // Under the light BDPT's regions are the noisiest (about 2.5 % SE at 32 passes): this
    // test sees 12 % errors there and 2-3 % in the lower half; the closed-form test above
    // sees 2 %.
    assert_agree("bdpt, foggy box", &bdpt, &path, 0.0, 0.12);
    // VCM merges on the surfaces: its bias shrinks with the radius, small after 32 passes.
    let vcm = region_stats(&desc, IntegratorKind::Vcm, 32, 12, 2);
    assert_agree("vcm, foggy box", &vcm, &path, 0.01, 0.12);
    // SPPM is consistent, not unbiased: its surface estimate is blurred by the radius.
    // After 64 passes of 8192 photons at 16 x 16 its regions were within 1.5 % of the path
    // tracer's (|z| up to 4 without the allowance); the bound allows 2 %.
    let sppm = region_stats(&desc, IntegratorKind::Sppm, 64, 8, 2);
    assert_agree("sppm, foggy box", &sppm, &path, 0.02, 0.08);
}

#[test]
fn bdpt_and_sppm_agree_with_the_path_tracer_with_a_scattering_glass_sphere() {
    // The glass sphere of cornell-spheres holds a dense scattering medium (light enters
    // it by refraction only), in the clear box: every light path through it is a path
    // with medium vertices behind specular ones.
    let mut desc = common::cornell(true, 16, 16);
    desc.media
        .push(fog("milk", [0.05, 0.1, 0.3], [2.0, 1.5, 1.0], 0.5));
    desc.materials[5].medium = Some(0);
    desc.render.sppm.photons_per_pass = Some(8192);
    let path = region_stats(&desc, IntegratorKind::Path, 512, 12, 2);
    let bdpt = region_stats(&desc, IntegratorKind::Bdpt, 32, 12, 2);
    assert_agree("bdpt, scattering glass", &bdpt, &path, 0.0, 0.08);
    let sppm = region_stats(&desc, IntegratorKind::Sppm, 64, 6, 2);
    assert_agree("sppm, scattering glass", &sppm, &path, 0.02, 0.08);
}

// ---------------------------------------------------------------- determinism

#[test]
fn foggy_renders_are_the_same_bits_on_any_threads_resumed_and_split() {
    // 40 x 36: three columns of tiles and a ragged edge.
    let (w, h) = (40, 36);
    let mut desc = foggy_cornell(true, w, h);
    desc.render.sppm.photons_per_pass = Some(2000);
    let scene = Scene::build(&desc);
    for kind in [
        IntegratorKind::Sppm,
        IntegratorKind::Bdpt,
        IntegratorKind::Vcm,
    ] {
        let integrator = Integrator::new(&scene, kind).unwrap();
        let total = 4;
        let whole_on = |threads| {
            let mut film = Film::new(w, h);
            passes_into(
                &scene,
                &integrator,
                9,
                total,
                0..total,
                Part::WHOLE,
                threads,
                &mut film,
            );
            film
        };
        let whole = whole_on(1);
        assert_eq!(raw(&whole), raw(&whole_on(3)), "{kind:?}: threads");

        let mut first = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            9,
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
            9,
            total,
            1..total,
            Part::WHOLE,
            2,
            &mut resumed,
        );
        assert_eq!(raw(&resumed), raw(&whole), "{kind:?}: resumed");

        let count = 3;
        let parts: Vec<Film> = (0..count)
            .map(|index| {
                let mut film = Film::new(w, h);
                let part = Part { index, count };
                passes_into(&scene, &integrator, 9, total, 0..total, part, 2, &mut film);
                film
            })
            .collect();
        let mut assembled = Film::new(w, h);
        for (i, tile) in assembled.tiles(TILE_SIZE).iter().enumerate() {
            let src = &parts[i % count as usize];
            assembled.copy_rect_from(src, tile.x0(), tile.y0(), tile.width(), tile.height());
        }
        assert_eq!(raw(&assembled), raw(&whole), "{kind:?}: parts assembled");
        assert!(whole.mean_color().max_element() > 0.0);
        // The fog is in the picture: the same render without it differs.
        let mut clear = desc.clone();
        clear.medium = None;
        let clear_scene = Scene::build(&clear);
        let clear_integrator = Integrator::new(&clear_scene, kind).unwrap();
        let mut film = Film::new(w, h);
        passes_into(
            &clear_scene,
            &clear_integrator,
            9,
            total,
            0..total,
            Part::WHOLE,
            2,
            &mut film,
        );
        assert_ne!(raw(&film), raw(&whole), "{kind:?}");
    }
}
