//! The `caustic` command: render, check. Only argument handling, progress and error
//! reporting live here; everything else is the library's.

use caustic::film::Film;
use caustic::image_io::{PngOptions, ToneMap, write_image};
use caustic::integrator::Integrator;
use caustic::render::{RenderRequest, render};
use caustic::scene::{IntegratorKind, Scene, SceneDesc, builtin, load_scene_file};
use caustic::{Diagnostic, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// caustic: a physically based global-illumination renderer.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (the built-in cornell-spheres scene when none is given).
    Render(RenderArgs),
    /// Validate a scene and print what it holds.
    Check {
        /// The scene file.
        scene: PathBuf,
    },
}

#[derive(Args)]
struct RenderArgs {
    /// Scene file (TOML). Without one, renders the built-in cornell-spheres scene.
    scene: Option<PathBuf>,
    /// Output image; the extension picks the format: .png, .exr, .hdr, .pfm.
    /// May be given several times.
    #[arg(short, long = "output", default_value = "caustic.png")]
    output: Vec<PathBuf>,
    /// Integrator: whitted, path or photon.
    #[arg(long)]
    integrator: Option<String>,
    /// Samples per pixel.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    spp: Option<u32>,
    /// Image width in pixels (the horizontal field of view is kept).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    width: Option<u32>,
    /// Image height in pixels.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    height: Option<u32>,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    threads: Option<u32>,
    /// Random seed.
    #[arg(long)]
    seed: Option<u64>,
    /// PNG exposure in stops.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// PNG tone map: none, reinhard or aces.
    #[arg(long, default_value = "none")]
    tonemap: ToneMap,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => run_render(&args),
        Command::Check { scene } => run_check(&scene),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}

/// The scene of the command line with its overrides applied.
fn scene_desc(args: &RenderArgs) -> Result<SceneDesc> {
    let mut desc = match &args.scene {
        Some(path) => load_scene_file(path)?,
        None => builtin::cornell_spheres(),
    };
    if let Some(name) = &args.integrator {
        desc.render.integrator = IntegratorKind::from_name(name).ok_or_else(|| {
            Diagnostic::command_line(format!(
                "--integrator: unknown integrator '{name}'; expected one of: {}",
                IntegratorKind::NAMES.join(", ")
            ))
        })?;
    }
    if let Some(spp) = args.spp {
        desc.render.spp = spp;
    }
    if let Some(w) = args.width {
        desc.camera.width = w;
    }
    if let Some(h) = args.height {
        desc.camera.height = h;
    }
    if let Some(seed) = args.seed {
        desc.render.seed = seed;
    }
    Ok(desc)
}

/// Refuses outputs that would overwrite the scene file.
fn check_outputs(args: &RenderArgs) -> Result<()> {
    for out in &args.output {
        caustic::image_io::ImageFormat::from_path(out)?;
        if let (Some(scene), Ok(out_abs)) = (&args.scene, std::fs::canonicalize(out))
            && std::fs::canonicalize(scene).is_ok_and(|s| s == out_abs)
        {
            return Err(Diagnostic::command_line(format!(
                "-o {}: refusing to overwrite the scene file",
                out.display()
            ))
            .into());
        }
    }
    Ok(())
}

fn run_render(args: &RenderArgs) -> Result<()> {
    check_outputs(args)?;
    let desc = scene_desc(args)?;
    let load_start = Instant::now();
    let scene = Scene::build(&desc);
    let build_time = load_start.elapsed();
    let integrator = Integrator::new(&scene, desc.render.integrator)?;
    let (width, height) = (desc.camera.width, desc.camera.height);
    let spp = desc.render.spp;
    let total = width as u64 * height as u64 * spp as u64;

    let bar = if !args.quiet && std::io::stderr().is_terminal() {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% eta {eta}",
            )
            .expect("progress template is valid"),
        );
        Some(bar)
    } else {
        None
    };
    let progress = |done: u64| {
        if let Some(bar) = &bar {
            bar.set_position(done);
        }
    };
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed: desc.render.seed,
        threads: args.threads.map(|t| t as usize),
    };
    let mut film = Film::new(width, height);
    let report = render(&scene, &integrator, &request, &mut film, &progress)?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    write_outputs(args, &film)?;

    if !args.quiet {
        let secs = report.elapsed.as_secs_f64().max(1e-9);
        let mut line = format!(
            "{} {}x{} {} spp: {:.2} s (BVH {:.2} s), {:.2} M samples/s, {:.2} M rays/s -> {}",
            desc.render.integrator.name(),
            width,
            height,
            spp,
            secs,
            build_time.as_secs_f64(),
            report.samples as f64 / secs / 1e6,
            report.rays as f64 / secs / 1e6,
            args.output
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
    Ok(())
}

fn write_outputs(args: &RenderArgs, film: &Film) -> Result<()> {
    let rgb = film.to_rgb_f32();
    let png = PngOptions {
        exposure: args.exposure,
        tonemap: args.tonemap,
    };
    for out in &args.output {
        write_image(out, film.width(), film.height(), &rgb, &png)?;
    }
    Ok(())
}

fn run_check(path: &Path) -> Result<()> {
    let start = Instant::now();
    let desc = load_scene_file(path)?;
    let load = start.elapsed();
    let start = Instant::now();
    let scene = Scene::build(&desc);
    let build = start.elapsed();
    let s = scene.stats();
    let c = &desc.camera;
    println!("{}: ok", path.display());
    println!(
        "  camera     eye {:?} look_at {:?} fov {} deg, {}x{}{}",
        c.eye.to_array(),
        c.look_at.to_array(),
        c.fov_x_degrees,
        c.width,
        c.height,
        if c.aperture_radius > 0.0 {
            format!(", lens radius {}", c.aperture_radius)
        } else {
            String::new()
        }
    );
    println!(
        "  render     {} at {} spp, seed {}",
        desc.render.integrator.name(),
        desc.render.spp,
        desc.render.seed
    );
    println!("  objects    {}", s.objects);
    println!("  triangles  {}", s.triangles);
    println!("  spheres    {}", s.spheres);
    println!(
        "  lights     {} emissive primitives, {} point lights",
        s.area_lights, s.point_lights
    );
    let names: Vec<&str> = desc.materials.iter().map(|m| m.name.as_str()).collect();
    println!("  materials  {} ({})", s.materials, names.join(", "));
    if s.bounds.is_empty() {
        println!("  bounds     empty");
    } else {
        println!(
            "  bounds     {:?} to {:?}",
            s.bounds.min.to_array(),
            s.bounds.max.to_array()
        );
    }
    println!(
        "  time       load {:.3} s, BVH build {:.3} s",
        load.as_secs_f64(),
        build.as_secs_f64()
    );
    Ok(())
}
