//! The `caustic` command. Only argument handling, progress and error reporting live here
//! (in [`cli`]); everything else is the library's.

#[cfg(target_os = "linux")]
mod alloc;
mod cli;

#[cfg(target_os = "linux")]
#[global_allocator]
static ALLOCATOR: alloc::HugePageAlloc = alloc::HugePageAlloc;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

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
    Render(Box<cli::render::RenderArgs>),
    /// Validate a scene (or model file) and print what it holds.
    Check {
        /// The scene file (TOML, Mitsuba 3 .xml or pbrt-v4 .pbrt), or a model (.obj, .gltf, .glb, .ply).
        scene: PathBuf,
    },
    /// Draw the stored photons over the scene (as figure 15 of docs/report.md).
    Photons(cli::photons::PhotonsArgs),
    /// Run the benchmark suite (BVH rays/s, integrator samples/s).
    Bench(cli::bench::BenchArgs),
    /// Combine the parts of a split render (`render --part I/N -o part.cstate`).
    Merge(cli::merge::MergeArgs),
    /// Compare integrators on a scene: images, errors against a reference, a convergence
    /// plot and an index.html showing them.
    Compare(Box<cli::compare::CompareArgs>),
}

fn main() -> ExitCode {
    #[cfg(target_os = "linux")]
    alloc::configure();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cli::render::run(&args),
        Command::Check { scene } => cli::check::run(&scene).map(|()| 0),
        Command::Merge(args) => cli::merge::run(&args).map(|()| 0),
        Command::Bench(args) => cli::bench::run(&args).map(|()| 0),
        Command::Photons(args) => cli::photons::run(&args).map(|()| 0),
        Command::Compare(args) => cli::compare::run(&args).map(|()| 0),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.exit_code() as u8)
        }
    }
}
