//! `caustic render`: progressive passes, time limits, previews, interrupts, checkpoints,
//! resume and split renders.

use super::common::{EnvmapArgs, FilmArgs, PngArgs};
use super::output::{self, is_state};
use super::time::parse_duration;
use caustic_core::checkpoint::{StateHeader, read_state, scene_hash};
use caustic_core::desc::{IntegratorKind, PhotonSettings, SceneDesc};
use caustic_core::film::Film;
use caustic_core::formats::builtin;
use caustic_core::image_io::PngOptions;
use caustic_core::integrator::Integrator;
use caustic_core::integrator::photon::PhotonMaps;
use caustic_core::integrator::sppm::Sppm;
use caustic_core::render::{Part, PassJob, RenderReport, pass_schedule, render_pass, thread_pool};
use caustic_core::world::Scene;
use caustic_core::{Diagnostic, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Scene name recorded for the built-in scene.
const BUILT_IN: &str = "<built-in>";
/// Exit code after SIGINT (128 + 2) and SIGTERM (128 + 15).
const EXIT_SIGINT: u8 = 130;
const EXIT_SIGTERM: u8 = 143;

/// Arguments of `caustic render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Scene file (TOML, Mitsuba 3 .xml or pbrt-v4 .pbrt) or model (.obj, .gltf, .glb, .ply). Without one,
    /// renders the built-in cornell-spheres scene.
    scene: Option<PathBuf>,
    /// Output file; the extension picks the format: .png, .exr, .hdr, .pfm, or .cstate
    /// (the render state, for --resume and merge). May be repeated. Default caustic.png.
    #[arg(short, long = "output")]
    output: Vec<PathBuf>,
    /// Integrator: whitted, path, photon, sppm, bdpt or vcm (for sppm, bdpt and vcm,
    /// --spp counts passes).
    #[arg(long)]
    integrator: Option<String>,
    /// Samples per pixel.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    spp: Option<u32>,
    #[command(flatten)]
    film: FilmArgs,
    #[command(flatten)]
    envmap: EnvmapArgs,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    threads: Option<u32>,
    /// Stop after the pass that reaches this time (e.g. 90s, 5m, 1h) and write the result.
    /// With --spp too, whichever comes first; alone, the render has no sample limit.
    #[arg(long, value_parser = parse_duration)]
    time_limit: Option<Duration>,
    /// Rewrite the outputs with the image so far this often (e.g. 10s).
    #[arg(long, value_parser = parse_duration)]
    preview_every: Option<Duration>,
    /// Keep a render state here, whatever its name (after every pass and on interrupt), for
    /// --resume.
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Continue the render stored in this render state (.cstate).
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Render part I of N (tiles shared round-robin); combine with `caustic merge`.
    #[arg(long, value_parser = parse_part)]
    part: Option<Part>,
    /// Also keep feature buffers ("AOVs") for denoising and compositing: per pixel the
    /// first hit's albedo, shading normal (world space) and depth, written as the layers
    /// albedo.R/G/B, normal.X/Y/Z and depth.Z of every .exr output (and kept in render
    /// states). Needs an .exr or .cstate output.
    #[arg(long)]
    aovs: bool,
    /// Denoise the image with Intel Open Image Denoise (beauty, albedo and normal; implies
    /// --aovs): each image output NAME.EXT gets a denoised NAME.denoised.EXT beside it.
    /// Needs a build with the `oidn` feature.
    #[arg(long)]
    denoise: bool,
    #[command(flatten)]
    png: PngArgs,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    quiet: bool,
}

/// `I/N` with 1 <= I <= N.
fn parse_part(text: &str) -> std::result::Result<Part, String> {
    let (i, n) = text
        .split_once('/')
        .ok_or_else(|| format!("'{text}' is not a part; expected I/N, e.g. 2/4"))?;
    let (i, n): (u32, u32) = (
        i.trim()
            .parse()
            .map_err(|_| format!("bad part number in '{text}'"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("bad part count in '{text}'"))?,
    );
    if n == 0 || i == 0 || i > n || n > 65536 {
        return Err(format!(
            "part '{text}' is out of range: need 1 <= I <= N <= 65536"
        ));
    }
    Ok(Part {
        index: i - 1,
        count: n,
    })
}

/// Everything that decides the image, settled from the flags or a resumed state.
struct Plan {
    desc: SceneDesc,
    scene_name: String,
    /// [`scene_hash`] of `desc`, computed once (it reads every texel and vertex).
    scene_hash: String,
    outputs: Vec<PathBuf>,
    checkpoint: Option<PathBuf>,
    png: PngOptions,
    part: Part,
    /// Samples per pixel already in the film (resume).
    samples_done: u32,
    seconds_before: f64,
    film: Option<Film>,
    /// Whether the film keeps feature buffers (`--aovs`, or a resumed state that has them).
    aovs: bool,
}

/// The scene named on the command line (or stored in a state) with the overrides applied.
fn scene_desc(args: &RenderArgs, stored: Option<&StateHeader>) -> Result<(SceneDesc, String)> {
    let scene_path = match (&args.scene, stored) {
        (Some(p), _) => Some(p.clone()),
        (None, Some(h)) if h.scene != BUILT_IN => Some(PathBuf::from(&h.scene)),
        _ => None,
    };
    let environment = args.envmap.read()?;
    let (mut desc, name) = match &scene_path {
        Some(path) => {
            let name = std::fs::canonicalize(path)
                .unwrap_or_else(|_| path.clone())
                .display()
                .to_string();
            (super::input::load_lit(path, args.quiet, environment)?, name)
        }
        None => {
            let mut desc = builtin::cornell_spheres();
            if let Some(env) = environment {
                desc.environment = Some(env);
                desc.background = caustic_core::Color::ZERO;
            }
            (desc, BUILT_IN.to_string())
        }
    };
    if let Some(h) = stored {
        // The stored settings first; flags given now override them (and are then checked).
        desc.render.integrator = IntegratorKind::from_name(&h.integrator).unwrap_or_default();
        desc.render.spp = h.spp;
        desc.render.seed = h.seed;
        desc.camera.width = h.width;
        desc.camera.height = h.height;
    }
    if let Some(name) = &args.integrator {
        desc.render.integrator = IntegratorKind::from_name(name).ok_or_else(|| {
            Diagnostic::command_line(format!(
                "--integrator: unknown integrator '{name}'; expected one of: {}",
                IntegratorKind::NAMES.join(", ")
            ))
        })?;
    }
    if args.time_limit.is_some() && args.spp.is_none() && stored.is_none() {
        // A time limit alone: no sample limit (the stratification is then over 2^31).
        desc.render.spp = 1 << 31;
    }
    if let Some(spp) = args.spp {
        desc.render.spp = spp;
    }
    args.film.apply(&mut desc);
    Ok((desc, name))
}

fn plan(args: &RenderArgs) -> Result<Plan> {
    let state = args.resume.as_deref().map(read_state).transpose()?;
    let stored = state.as_ref().map(|s| &s.header);
    let (desc, scene_name) = scene_desc(args, stored)?;
    let mut outputs = args.output.clone();
    if outputs.is_empty() {
        outputs = match stored {
            Some(h) => h.outputs.iter().map(PathBuf::from).collect(),
            None => vec![PathBuf::from("caustic.png")],
        };
    }
    output::check_extensions(&outputs)?;
    refuse_overwriting_inputs(args, &outputs)?;
    let part = args
        .part
        .or(stored.map(|h| Part {
            index: h.part_index,
            count: h.part_count,
        }))
        .unwrap_or(Part::WHOLE);
    if part.count > 1 && !outputs.iter().any(|o| is_state(o)) {
        return Err(Diagnostic::command_line(
            "--part needs a render-state output to merge later, e.g. -o part1.cstate",
        )
        .into());
    }
    let png = args
        .png
        .options(stored.map(|h| (h.exposure, h.tonemap.as_str())));
    let asked_aovs = args.aovs || args.denoise;
    if let Some(h) = stored
        && asked_aovs
        && !h.aovs
    {
        return Err(Diagnostic::whole_file(
            args.resume.as_deref().unwrap_or(Path::new("")),
            "this render state has no feature buffers (it was started without --aovs), so \
             its samples so far have none; resume it without --aovs/--denoise, or start again \
             with --aovs",
        )
        .into());
    }
    let aovs = asked_aovs || stored.is_some_and(|h| h.aovs);
    if aovs && !args.denoise && !outputs.iter().any(|o| is_state(o) || output::is_exr(o)) {
        return Err(Diagnostic::command_line(
            "--aovs: the feature buffers are written to .exr outputs (and kept in .cstate \
             ones); add one, e.g. -o render.exr",
        )
        .into());
    }
    check_resources(&desc, aovs)?;
    let mut plan = Plan {
        scene_hash: scene_hash(&desc),
        desc,
        scene_name,
        outputs,
        checkpoint: args.checkpoint.clone().or(args.resume.clone()),
        png,
        part,
        samples_done: 0,
        seconds_before: 0.0,
        film: None,
        aovs,
    };
    if let Some(state) = state {
        let now = header(&plan, 0, 0.0);
        let mut diffs = state.header.differences(&now);
        if state.header.part_index != now.part_index {
            diffs.push(format!(
                "part: {} here, {} there",
                now.part_index + 1,
                state.header.part_index + 1
            ));
        }
        if !diffs.is_empty() {
            return Err(Diagnostic::whole_file(
                args.resume.as_deref().unwrap_or(Path::new("")),
                format!(
                    "this render state belongs to another render: {}",
                    diffs.join("; ")
                ),
            )
            .into());
        }
        plan.samples_done = state.header.samples_done;
        plan.seconds_before = state.header.seconds;
        plan.film = Some(state.film);
    }
    Ok(plan)
}

/// caustic never overwrites its own inputs.
fn refuse_overwriting_inputs(args: &RenderArgs, outputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<PathBuf> = args
        .scene
        .iter()
        .filter_map(|p| std::fs::canonicalize(p).ok())
        .collect();
    for out in outputs {
        if let Ok(out_abs) = std::fs::canonicalize(out)
            && inputs.contains(&out_abs)
        {
            return Err(Diagnostic::command_line(format!(
                "-o {}: refusing to overwrite an input file",
                out.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// Refuses a film, or photon maps, that cannot fit in memory, before allocating them.
fn check_resources(desc: &SceneDesc, aovs: bool) -> Result<()> {
    // Film accumulators, an RGB copy for output, an 8-bit PNG buffer and a tile's worth of
    // slack per pixel; with feature buffers their sums, a tile's and the images.
    let film_per_pixel = 32 + 12 + 3 + 32 + if aovs { 2 * 72 + 28 } else { 0 };
    check_memory(desc.camera.width, desc.camera.height, film_per_pixel)?;
    if desc.render.integrator == IntegratorKind::Photon {
        let film = desc.camera.width as u64 * desc.camera.height as u64 * film_per_pixel;
        check_photon_memory(&desc.render.photon, film)?;
    }
    if desc.render.integrator == IntegratorKind::Sppm {
        // The per-pixel statistics in the film and their copy in a checkpoint, and a pass's
        // visible points, grid and sums.
        let per_pixel = film_per_pixel + 2 * 64 + Sppm::bytes_per_pixel();
        check_memory(desc.camera.width, desc.camera.height, per_pixel)?;
    }
    if matches!(
        desc.render.integrator,
        IntegratorKind::Bdpt | IntegratorKind::Vcm
    ) {
        // A pass's light vertices, grid and splat image.
        let per_pixel = film_per_pixel + caustic_core::integrator::vcm::Vcm::bytes_per_pixel();
        check_memory(desc.camera.width, desc.camera.height, per_pixel)?;
    }
    Ok(())
}

/// Refuses photon maps that cannot fit in memory beside `other_bytes` (the film), before a
/// photon is traced: the estimate of [`PhotonMaps::estimated_bytes`], against the same
/// available memory as the film.
pub(super) fn check_photon_memory(settings: &PhotonSettings, other_bytes: u64) -> Result<()> {
    let needed = PhotonMaps::estimated_bytes(settings).saturating_add(other_bytes);
    let limit = available_memory();
    if needed > limit {
        return Err(Diagnostic::command_line(format!(
            "[photon] global_photons = {}, caustic_photons = {}{} need about {:.1} GiB for the \
             photon maps and the image, more than the {:.1} GiB of memory available; ask for \
             fewer photons",
            settings.global_photons,
            settings.caustic_photons,
            if settings.shadow_photons {
                " and shadow_photons"
            } else {
                ""
            },
            needed as f64 / (1u64 << 30) as f64,
            limit as f64 / (1u64 << 30) as f64
        ))
        .into());
    }
    Ok(())
}

/// Refuses an image of `width` x `height` when `bytes_per_pixel` for each of its pixels
/// would exceed the memory available.
pub(super) fn check_memory(width: u32, height: u32, bytes_per_pixel: u64) -> Result<()> {
    let needed = width as u64 * height as u64 * bytes_per_pixel;
    let limit = available_memory();
    if needed > limit {
        return Err(Diagnostic::command_line(format!(
            "a {width}x{height} image needs about {:.1} GiB, more than the {:.1} GiB of memory \
             available",
            needed as f64 / (1u64 << 30) as f64,
            limit as f64 / (1u64 << 30) as f64
        ))
        .into());
    }
    Ok(())
}

/// MemAvailable from /proc/meminfo (8 GiB where that cannot be read), or the process's
/// address-space limit (`ulimit -v`) where that is lower: past it an allocation fails
/// whatever the machine has free.
fn available_memory() -> u64 {
    let free = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024)
        })
        .unwrap_or(8 << 30);
    // "Max address space   <soft>   <hard>   bytes", soft "unlimited" or a number.
    let address_space = std::fs::read_to_string("/proc/self/limits")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("Max address space"))?;
            let soft = line["Max address space".len()..]
                .split_whitespace()
                .next()?;
            soft.parse::<u64>().ok()
        });
    address_space.map_or(free, |limit| free.min(limit))
}

fn header(plan: &Plan, samples_done: u32, seconds: f64) -> StateHeader {
    StateHeader {
        caustic_version: env!("CARGO_PKG_VERSION").to_string(),
        scene: plan.scene_name.clone(),
        scene_hash: plan.scene_hash.clone(),
        integrator: plan.desc.render.integrator.name().to_string(),
        spp: plan.desc.render.spp,
        seed: plan.desc.render.seed,
        width: plan.desc.camera.width,
        height: plan.desc.camera.height,
        part_index: plan.part.index,
        part_count: plan.part.count,
        samples_done,
        seconds,
        outputs: plan
            .outputs
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        exposure: plan.png.exposure,
        tonemap: plan.png.tonemap.name().to_string(),
        aovs: plan.aovs,
    }
}

/// Signals: the first SIGINT or SIGTERM asks the render to stop; a second one ends the
/// process at once (outputs are written atomically, so none is left truncated).
struct Interrupts {
    stop: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

impl Interrupts {
    fn install() -> Result<Interrupts> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        let stop = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        let register = || -> std::io::Result<()> {
            for (sig, code) in [(SIGINT, EXIT_SIGINT), (SIGTERM, EXIT_SIGTERM)] {
                // Order matters: the exit hook sees the flag of the *previous* signal.
                flag::register_conditional_shutdown(sig, code as i32, Arc::clone(&stop))?;
                flag::register(sig, Arc::clone(&stop))?;
                flag::register_usize(sig, Arc::clone(&signal), sig as usize)?;
            }
            Ok(())
        };
        register().map_err(|e| {
            caustic_core::Error::Internal(format!("cannot install signal handlers: {e}"))
        })?;
        Ok(Interrupts { stop, signal })
    }

    fn exit_code(&self) -> Option<u8> {
        match self.signal.load(Ordering::SeqCst) as i32 {
            0 => None,
            signal_hook::consts::SIGTERM => Some(EXIT_SIGTERM),
            _ => Some(EXIT_SIGINT),
        }
    }
}

/// Runs `caustic render`; returns the exit code (0, or 130/143 after an interrupt).
pub fn run(args: &RenderArgs) -> Result<u8> {
    super::denoise::check_available(args.denoise)?;
    let interrupts = Interrupts::install()?;
    let mut plan = plan(args)?;
    let (width, height) = (plan.desc.camera.width, plan.desc.camera.height);
    let spp = plan.desc.render.spp;
    let pool = thread_pool(args.threads.map(|t| t as usize))?;

    let build_start = Instant::now();
    let scene = pool.install(|| Scene::build(&plan.desc));
    // The scene holds what it needs of the meshes and the plan has hashed them: the
    // description's copies are freed, and after the photon pass the build's buffers are
    // handed back, before the render's long run.
    plan.desc.release_meshes();
    let desc = &plan.desc;
    // The photon pass watches the stop flag as the render passes do: an interrupt during
    // it leaves no integrator, and the render goes straight to writing what it has.
    let integrator =
        pool.install(|| Integrator::new_until(&scene, desc.render.integrator, &interrupts.stop))?;
    #[cfg(target_os = "linux")]
    crate::alloc::release_free_memory();
    let build_time = build_start.elapsed();

    let mut film = plan.film.clone().unwrap_or_else(|| {
        if plan.aovs {
            Film::with_features(width, height)
        } else {
            Film::new(width, height)
        }
    });
    let pixels = width as u64 * height as u64;
    let schedule = match &integrator {
        Some(integrator) => integrator.passes(spp, pixels),
        None => pass_schedule(spp, pixels),
    };
    let passes = schedule.filter(|p| p.end > plan.samples_done);
    let part_pixels = part_pixel_count(&film, plan.part);
    let remaining = part_pixels * (spp - plan.samples_done) as u64;
    // A time-limited render shows time against its limit; otherwise samples.
    let bar_total = args
        .time_limit
        .map_or(remaining, |limit| limit.as_millis() as u64);
    let bar = progress_bar(args.quiet, bar_total, args.time_limit);

    let start = Instant::now();
    let mut last_preview = Instant::now();
    let mut samples_done = plan.samples_done;
    let mut report = RenderReport::default();
    for pass in passes {
        let Some(integrator) = &integrator else { break };
        let done_before = report.samples;
        let progress = |n: u64| {
            if let Some(bar) = &bar {
                match args.time_limit {
                    Some(_) => bar.set_position(start.elapsed().as_millis() as u64),
                    None => bar.set_position(done_before + n),
                }
            }
        };
        let job = PassJob {
            spp,
            seed: desc.render.seed,
            samples: pass.clone(),
            part: plan.part,
        };
        let outcome = render_pass(
            &pool,
            &scene,
            integrator,
            &job,
            &mut film,
            &interrupts.stop,
            &progress,
        )?;
        let Some(pass_report) = outcome else { break };
        report.add(&pass_report);
        samples_done = pass.end;
        let seconds = plan.seconds_before + start.elapsed().as_secs_f64();
        if let Some(path) = &plan.checkpoint {
            output::write_checkpoint(path, &film, &header(&plan, samples_done, seconds))?;
        }
        if args
            .preview_every
            .is_some_and(|every| last_preview.elapsed() >= every)
            && samples_done < spp
        {
            output::write_all(
                &plan.outputs,
                &film,
                &header(&plan, samples_done, seconds),
                &plan.png,
            )?;
            last_preview = Instant::now();
        }
        if args
            .time_limit
            .is_some_and(|limit| start.elapsed() >= limit)
        {
            break;
        }
    }
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    report.elapsed = start.elapsed();
    let seconds = plan.seconds_before + report.elapsed.as_secs_f64();
    let final_header = header(&plan, samples_done, seconds);
    output::write_all(&plan.outputs, &film, &final_header, &plan.png)?;
    if args.denoise {
        super::denoise::write_denoised(&plan.outputs, &film, &plan.png)?;
    }

    let interrupted = interrupts.exit_code();
    let mut checkpoint_note = String::new();
    if interrupted.is_some() || samples_done < spp {
        // Whatever stopped the render early, leave a state to resume from.
        let path = plan
            .checkpoint
            .clone()
            .or_else(|| plan.outputs.iter().find(|o| is_state(o)).cloned())
            .unwrap_or_else(|| plan.outputs[0].with_extension(output::STATE_EXTENSION));
        output::write_checkpoint(&path, &film, &final_header)?;
        checkpoint_note = format!("; resume with: caustic render --resume {}", path.display());
    }
    if !args.quiet {
        summarize(
            &plan,
            &report,
            build_time,
            samples_done,
            interrupted.is_some(),
        );
        if let Some(Integrator::Photon(mapper)) = &integrator {
            eprintln!("{}", photon_pass_line(mapper.maps()));
        }
        if let Some(Integrator::Sppm(sppm)) = &integrator {
            eprintln!(
                "sppm: passes of {} photons, initial radius {}, alpha {:.4}",
                sppm.photons_per_pass, sppm.initial_radius, sppm.alpha
            );
        }
        if let Some(Integrator::Vcm(vcm)) = &integrator {
            match vcm.initial_radius {
                Some(r) => eprintln!(
                    "vcm: one light path per pixel per pass, merging radius {r} shrinking with alpha {:.4}",
                    vcm.alpha
                ),
                None => eprintln!("bdpt: one light path per pixel per pass"),
            }
        }
        if !checkpoint_note.is_empty() {
            eprintln!(
                "stopped after {samples_done} of {} spp{checkpoint_note}",
                if spp == 1 << 31 {
                    "unlimited".to_string()
                } else {
                    spp.to_string()
                }
            );
        }
    }
    Ok(interrupted.unwrap_or(0))
}

/// What the photon pass did and what it cost (part of the "scene build" time): for tuning
/// the `[photon]` settings.
fn photon_pass_line(maps: &PhotonMaps) -> String {
    let st = &maps.stats;
    format!(
        "photon pass: {} global and {} caustic photons emitted, {} global, {} caustic and {} \
         direct/shadow photons stored ({:.1} MB); tracing {:.2} s, kd-trees {:.2} s, \
         irradiance {:.2} s",
        st.global_emitted,
        st.caustic_emitted,
        maps.global.len(),
        maps.caustic.len(),
        maps.visibility.len(),
        maps.memory_bytes() as f64 / 1e6,
        st.emit_time.as_secs_f64(),
        st.build_time.as_secs_f64(),
        st.irradiance_time.as_secs_f64(),
    )
}

fn part_pixel_count(film: &Film, part: Part) -> u64 {
    film.tiles(caustic_core::render::TILE_SIZE)
        .iter()
        .enumerate()
        .filter(|(i, _)| part.owns(*i))
        .map(|(_, t)| (t.width() * t.height()) as u64)
        .sum()
}

fn progress_bar(quiet: bool, total: u64, time_limit: Option<Duration>) -> Option<ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let template = if time_limit.is_some() {
        "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% (time-limited)"
    } else {
        "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% eta {eta}"
    };
    bar.set_style(ProgressStyle::with_template(template).expect("progress template is valid"));
    Some(bar)
}

fn summarize(
    plan: &Plan,
    report: &RenderReport,
    build: Duration,
    spp_done: u32,
    interrupted: bool,
) {
    let secs = report.elapsed.as_secs_f64().max(1e-9);
    let mut line = format!(
        "{} {}x{} {} spp{}: {:.2} s (scene build {:.2} s), {:.2} M samples/s, {:.2} M rays/s -> {}",
        plan.desc.render.integrator.name(),
        plan.desc.camera.width,
        plan.desc.camera.height,
        spp_done,
        if interrupted { " (interrupted)" } else { "" },
        secs,
        build.as_secs_f64(),
        report.samples as f64 / secs / 1e6,
        report.rays as f64 / secs / 1e6,
        plan.outputs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    if report.dropped_samples > 0 {
        line += &format!(" ({} NaN/Inf samples dropped)", report.dropped_samples);
    }
    eprintln!("{line}");
}
