//! Equal-error time in the caustic under the glass sphere of cornell-spheres: path tracing
//! against photon mapping, both measured against a long path-traced reference of the region
//! (x 160..216, y 226..252 of 256 x 256).
//!
//! `cargo run --release --example caustic_region -- [OPTIONS]`
//!
//! - `--reference-spp N` (default 262144): samples per pixel of the reference. It renders
//!   only the region's pixels and is kept in `target/caustic_region/` for later runs.
//! - `--path-spp A,B,..` (default 64,256,1024,4096) and `--photon-spp A,B,..` (default
//!   2,4,8,16,32,64,128): the budgets measured.
//! - `--sppm-spp A,B,..` (default none): SPPM pass counts to measure too, with the scene's
//!   `[sppm]` settings (the whole image; each count is a render of its own).
//! - `--bdpt-spp A,B,..` and `--vcm-spp A,B,..` (default none): the same for
//!   bidirectional path tracing and VCM (passes, the scene's `[vcm]` settings).
//! - `--runs R` (default 3): each time is the median of R runs (the images are identical).
//! - `--region-only`: render only the region's pixels (the photon pass is still the whole
//!   scene's), a quick check while tuning; the default renders the whole image, as a user
//!   does, and measures the error in the region.
//! - `--set KEY=VALUE`: a `[photon]` setting (global_photons, caustic_photons, global_k,
//!   caustic_k, caustic_radius, global_radius, gather_rays, shadow_rays); may be repeated.
//! - `--scene FILE`: a cornell-spheres variant (the region is fixed).
//!
//! Why the whole image: the photon pass serves every pixel, and a user renders every pixel,
//! so each method is charged what a whole render of it costs; charging the pass to the
//! region alone (2 % of the pixels) would be unfair to photon mapping, and sharing it out
//! by pixel count would assume every pixel needs the pass equally.
//!
//! The error is the RMSE over the region's pixels (channels averaged) against the
//! reference, less the reference's own noise: `sqrt(max(0, rmse^2 - var_ref))`, `var_ref`
//! the mean over the pixels of the reference's sample variance over its sample count (the
//! reference and the images are independent, so their squared errors add). Times are wall
//! clock and process CPU (all threads; steadier on a shared machine). The path tracer's
//! time to reach an error is interpolated on its measured curve in log-log (beyond its
//! last point, extrapolated by error ~ time^-1/2, marked `~`). Measured figures:
//! `bench/caustic-region.md`.

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::formats::load_scene_file;
use caustic_core::integrator::{Integrator, TraceStats};
use caustic_core::render::{RenderRequest, render};
use caustic_core::sampling::{Sampler, mix64};
use caustic_core::world::Scene;
use glam::Vec2;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

const X: std::ops::Range<u32> = 160..216;
const Y: std::ops::Range<u32> = 226..252;

struct Options {
    reference_spp: u32,
    path_spp: Vec<u32>,
    photon_spp: Vec<u32>,
    sppm_spp: Vec<u32>,
    bdpt_spp: Vec<u32>,
    vcm_spp: Vec<u32>,
    runs: usize,
    region_only: bool,
    settings: Vec<(String, String)>,
    scene: PathBuf,
}

fn usage(msg: &str) -> ! {
    eprintln!("caustic_region: {msg} (see the example's documentation)");
    std::process::exit(2)
}

fn parse_list(s: &str) -> Vec<u32> {
    s.split(',')
        .map(|x| x.trim().parse().unwrap_or_else(|_| usage("bad number")))
        .collect()
}

fn options() -> Options {
    let mut o = Options {
        reference_spp: 262_144,
        path_spp: vec![64, 256, 1024, 4096],
        photon_spp: vec![2, 4, 8, 16, 32, 64, 128],
        sppm_spp: Vec::new(),
        bdpt_spp: Vec::new(),
        vcm_spp: Vec::new(),
        runs: 3,
        region_only: false,
        settings: Vec::new(),
        scene: Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .join("scenes/cornell-spheres.toml"),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || {
            args.next()
                .unwrap_or_else(|| usage(&format!("{a} needs a value")))
        };
        match a.as_str() {
            "--reference-spp" => o.reference_spp = parse_list(&value())[0].max(1),
            "--path-spp" => o.path_spp = parse_list(&value()),
            "--photon-spp" => o.photon_spp = parse_list(&value()),
            "--sppm-spp" => o.sppm_spp = parse_list(&value()),
            "--bdpt-spp" => o.bdpt_spp = parse_list(&value()),
            "--vcm-spp" => o.vcm_spp = parse_list(&value()),
            "--runs" => o.runs = parse_list(&value())[0].max(1) as usize,
            "--region-only" => o.region_only = true,
            "--scene" => o.scene = value().into(),
            "--set" => {
                let v = value();
                let (k, x) = v
                    .split_once('=')
                    .unwrap_or_else(|| usage("--set KEY=VALUE"));
                o.settings.push((k.to_string(), x.to_string()));
            }
            _ => usage(&format!("unknown argument {a}")),
        }
    }
    o
}

fn apply_settings(desc: &mut SceneDesc, settings: &[(String, String)]) {
    let p = &mut desc.render.photon;
    for (k, v) in settings {
        let n = || {
            v.parse::<u32>()
                .unwrap_or_else(|_| usage(&format!("bad {k}")))
        };
        let f = || {
            v.parse::<f32>()
                .unwrap_or_else(|_| usage(&format!("bad {k}")))
        };
        match k.as_str() {
            "global_photons" => p.global_photons = n(),
            "caustic_photons" => p.caustic_photons = n(),
            "global_k" => p.global_k = n(),
            "caustic_k" => p.caustic_k = n(),
            "gather_rays" => p.gather_rays = n(),
            "shadow_rays" => p.shadow_rays = n(),
            "caustic_radius" => p.caustic_radius = Some(f()),
            "global_radius" => p.global_radius = Some(f()),
            _ => usage(&format!("unknown setting {k}")),
        }
    }
}

/// Process CPU time (user + system, all threads) in seconds, from /proc; 0 elsewhere.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the parenthesised command name; utime and stime are the 14th and 15th.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}

/// The reference: per region pixel, the mean and the variance of that mean.
struct Reference {
    mean: Vec<[f64; 3]>,
    var_of_mean: Vec<[f64; 3]>,
}

impl Reference {
    /// Mean over the pixels and channels of the variance of the reference's pixel means.
    fn noise2(&self) -> f64 {
        let s: f64 = self.var_of_mean.iter().map(|v| v.iter().sum::<f64>()).sum();
        s / (3.0 * self.var_of_mean.len() as f64)
    }
}

fn region_pixels() -> Vec<(u32, u32)> {
    Y.flat_map(|y| X.map(move |x| (x, y))).collect()
}

fn reference(scene: &Scene, scene_text: &[u8], spp: u32) -> Reference {
    let key = scene_text
        .iter()
        .fold(mix64(spp as u64), |h, &b| mix64(h ^ b as u64));
    let dir =
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("target/caustic_region");
    let file = dir.join(format!("reference-{spp}-{key:016x}.bin"));
    let n = region_pixels().len();
    if let Ok(bytes) = std::fs::read(&file)
        && bytes.len() == n * 6 * 8
    {
        let v: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let three = |i: usize| [v[i], v[i + 1], v[i + 2]];
        println!(
            "reference: path tracing, {spp} spp, read from {}",
            file.display()
        );
        return Reference {
            mean: (0..n).map(|p| three(6 * p)).collect(),
            var_of_mean: (0..n).map(|p| three(6 * p + 3)).collect(),
        };
    }
    let start = Instant::now();
    let pt = Integrator::new(scene, IntegratorKind::Path).unwrap();
    let stats: Vec<([f64; 3], [f64; 3])> = region_samples(scene, &pt, spp, 1234)
        .into_iter()
        .map(|(sum, sum2)| {
            let m = sum.map(|s| s / spp as f64);
            let var = std::array::from_fn(|c| {
                (sum2[c] / spp as f64 - m[c] * m[c]).max(0.0) / (spp as f64 - 1.0).max(1.0)
            });
            (m, var)
        })
        .collect();
    println!(
        "reference: path tracing, {spp} spp, {:.1} s (kept in {})",
        start.elapsed().as_secs_f64(),
        file.display()
    );
    let bytes: Vec<u8> = stats
        .iter()
        .flat_map(|(m, v)| m.iter().chain(v).flat_map(|x| x.to_le_bytes()))
        .collect();
    let _ = std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&file, bytes));
    Reference {
        mean: stats.iter().map(|s| s.0).collect(),
        var_of_mean: stats.iter().map(|s| s.1).collect(),
    }
}

/// Per region pixel, the sum of `spp` samples (seeded as the renderer seeds them) and the
/// sum of their squares, per channel; samples the film would drop count as zero.
fn region_samples(
    scene: &Scene,
    integrator: &Integrator,
    spp: u32,
    seed: u64,
) -> Vec<([f64; 3], [f64; 3])> {
    let width = scene.camera.width() as u64;
    region_pixels()
        .par_iter()
        .map(|&(x, y)| {
            let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
            let mut trace = TraceStats::default();
            for s in 0..spp {
                let mut sampler = Sampler::new(seed, y as u64 * width + x as u64, s, spp);
                let jitter = sampler.pixel_jitter();
                let ray = scene
                    .camera
                    .generate_ray(Vec2::new(x as f32, y as f32) + jitter, Vec2::ZERO);
                let l: Color = integrator.li(scene, &ray, &mut sampler, &mut trace);
                if caustic_core::film::is_valid_sample(l) {
                    for c in 0..3 {
                        sum[c] += l[c] as f64;
                        sum2[c] += (l[c] as f64).powi(2);
                    }
                }
            }
            (sum, sum2)
        })
        .collect()
}

/// Renders `spp` samples per pixel (the whole image, or the region only) and returns the
/// region's pixel means.
fn render_image(
    scene: &Scene,
    integrator: &Integrator,
    spp: u32,
    region_only: bool,
) -> Vec<[f64; 3]> {
    let (w, h) = (scene.camera.width(), scene.camera.height());
    if region_only {
        return region_samples(scene, integrator, spp, 7)
            .into_iter()
            .map(|(sum, _)| sum.map(|s| s / spp as f64))
            .collect();
    }
    let mut film = Film::new(w, h);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed: 7,
        threads: None,
    };
    render(scene, integrator, &request, &mut film, &|_| {}).expect("the render runs");
    region_pixels()
        .iter()
        .map(|&(x, y)| film.pixel_f64(x, y))
        .collect()
}

/// Error against the reference, less the reference's noise.
fn error(image: &[[f64; 3]], r: &Reference) -> f64 {
    let sum: f64 = image
        .iter()
        .zip(&r.mean)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>() / 3.0)
        .sum();
    (sum / image.len() as f64 - r.noise2()).max(0.0).sqrt()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One measured point: wall and CPU seconds (medians) and error.
#[derive(Clone, Copy)]
struct Point {
    wall: f64,
    cpu: f64,
    error: f64,
}

/// Times `run` (median of `runs`); `run` returns the error.
fn measure(runs: usize, mut run: impl FnMut() -> (f64, f64)) -> (Point, f64) {
    let (mut wall, mut cpu, mut err, mut pass) = (Vec::new(), Vec::new(), 0.0, Vec::new());
    for _ in 0..runs {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let (e, p) = run();
        wall.push(t0.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - c0);
        pass.push(p);
        err = e;
    }
    let point = Point {
        wall: median(wall),
        cpu: median(cpu),
        error: err,
    };
    (point, median(pass))
}

/// Time the path tracer needs for `error` on its curve (by `time` of the points), and
/// whether that was extrapolated.
fn path_time(curve: &[Point], error: f64, time: impl Fn(&Point) -> f64) -> (f64, bool) {
    let log = |p: &Point| (time(p).ln(), p.error.max(1e-12).ln());
    for w in curve.windows(2) {
        let ((t0, e0), (t1, e1)) = (log(&w[0]), log(&w[1]));
        if (e1..=e0).contains(&error.ln()) && e0 > e1 {
            let s = (error.ln() - e0) / (e1 - e0);
            return ((t0 + s * (t1 - t0)).exp(), false);
        }
    }
    // Outside the curve: error ~ time^-1/2 from the nearer end.
    let end = if error < curve.last().unwrap().error {
        curve.last().unwrap()
    } else {
        &curve[0]
    };
    (time(end) * (end.error / error).powi(2), true)
}

fn main() {
    let o = options();
    let text = std::fs::read(&o.scene).unwrap_or_else(|e| usage(&format!("{e}")));
    let mut desc = load_scene_file(&o.scene).unwrap_or_else(|e| usage(&format!("{e}")));
    let base = Scene::build(&desc);
    let r = reference(&base, &text, o.reference_spp);
    let mean: f64 = r
        .mean
        .iter()
        .map(|m| m.iter().sum::<f64>() / 3.0)
        .sum::<f64>()
        / r.mean.len() as f64;
    println!(
        "  region mean {mean:.4}, reference noise (rms) {:.5}; rendering {} ({} threads, \
         times are medians of {} runs)",
        r.noise2().sqrt(),
        if o.region_only {
            "the region only"
        } else {
            "the whole 256x256 image"
        },
        rayon::current_num_threads(),
        o.runs
    );

    let pt = Integrator::new(&base, IntegratorKind::Path).unwrap();
    let mut path = Vec::new();
    for &spp in &o.path_spp {
        let (p, _) = measure(o.runs, || {
            (
                error(&render_image(&base, &pt, spp, o.region_only), &r),
                0.0,
            )
        });
        println!(
            "path   {spp:5} spp: {:8.3} s wall, {:8.3} s cpu, error {:.4}",
            p.wall, p.cpu, p.error
        );
        path.push(p);
    }

    apply_settings(&mut desc, &o.settings);
    let s = &desc.render.photon;
    println!(
        "photon settings: {} global, {} caustic photons, k {} / {}, {} gather rays, {} shadow \
         rays",
        s.global_photons, s.caustic_photons, s.global_k, s.caustic_k, s.gather_rays, s.shadow_rays
    );
    let scene = Scene::build(&desc);
    for &spp in &o.photon_spp {
        let (p, pass) = measure(o.runs, || {
            let t = Instant::now();
            let pm = Integrator::new(&scene, IntegratorKind::Photon).unwrap();
            let pass = t.elapsed().as_secs_f64();
            (
                error(&render_image(&scene, &pm, spp, o.region_only), &r),
                pass,
            )
        });
        if p.error == 0.0 {
            println!(
                "photon {spp:5} spp: {:8.3} s wall, error below the reference's noise (a longer \
                 reference is needed)",
                p.wall
            );
            continue;
        }
        let (tw, xw) = path_time(&path, p.error, |p| p.wall);
        let (tc, xc) = path_time(&path, p.error, |p| p.cpu);
        let mark = |x: bool| if x { "~" } else { "" };
        println!(
            "photon {spp:5} spp: {:8.3} s wall ({pass:.3} s photon pass), {:8.3} s cpu, error \
             {:.4}; path needs {}{tw:.2} s wall / {}{tc:.2} s cpu: {:.1}x / {:.1}x",
            p.wall,
            p.cpu,
            p.error,
            mark(xw),
            mark(xc),
            tw / p.wall,
            tc / p.cpu.max(1e-9)
        );
    }
    let progressive = [
        (IntegratorKind::Sppm, &o.sppm_spp),
        (IntegratorKind::Bdpt, &o.bdpt_spp),
        (IntegratorKind::Vcm, &o.vcm_spp),
    ];
    for (kind, counts) in progressive {
        for &passes in counts {
            let (p, _) = measure(o.runs, || {
                let integrator = Integrator::new(&scene, kind).unwrap();
                (
                    error(&render_image(&scene, &integrator, passes, false), &r),
                    0.0,
                )
            });
            let (tw, xw) = path_time(&path, p.error, |p| p.wall);
            let (tc, xc) = path_time(&path, p.error, |p| p.cpu);
            let mark = |x: bool| if x { "~" } else { "" };
            println!(
                "{:6} {passes:5} passes: {:8.3} s wall, {:8.3} s cpu, error {:.4}; path needs \
                 {}{tw:.2} s wall / {}{tc:.2} s cpu: {:.1}x / {:.1}x",
                kind.name(),
                p.wall,
                p.cpu,
                p.error,
                mark(xw),
                mark(xc),
                tw / p.wall,
                tc / p.cpu.max(1e-9)
            );
        }
    }
}
