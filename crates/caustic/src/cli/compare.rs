//! `caustic compare`: render a scene with several integrators at equal samples or equal
//! time and write images, errors against a reference, a convergence plot and index.html.

use super::common::{FilmArgs, PngArgs};
use super::render::check_memory;
use super::time::parse_duration;
use caustic_core::desc::IntegratorKind;
use caustic_core::render::thread_pool;
use caustic_core::world::Scene;
use caustic_core::{Diagnostic, Error, Result};
use caustic_lab::compare::metrics::Region;
use caustic_lab::compare::{
    self, Budget, Image, MethodRun, ReferenceSource, Report, Target, check_reference_size,
    reference, significant,
};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Samples per pixel of each method when neither --spp nor --time is given.
const DEFAULT_SPP: u32 = 16;
/// Samples per pixel of the path-traced reference.
const DEFAULT_REFERENCE_SPP: u32 = 1024;

/// Arguments of `caustic compare`.
#[derive(Args)]
pub struct CompareArgs {
    /// Scene file (TOML, Mitsuba 3 .xml or pbrt-v4 .pbrt) or model (.obj, .gltf, .glb, .ply).
    scene: PathBuf,
    /// Output directory (created if missing); index.html in it shows everything.
    #[arg(short, long = "output")]
    output: PathBuf,
    /// Methods to compare, comma-separated: whitted, path, photon, sppm, bdpt, vcm.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "whitted,path,photon,sppm"
    )]
    methods: Vec<String>,
    /// Equal samples: every method takes this many per pixel (default 16).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..), conflicts_with = "time")]
    spp: Option<u32>,
    /// Equal time: every method renders passes until this much render time (e.g. 10s).
    #[arg(long, value_parser = parse_duration)]
    time: Option<Duration>,
    /// The reference image (EXR, PFM, HDR or PNG, the renders' size). Without one, a
    /// path-traced reference is rendered, or reused from the cache.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Samples per pixel of the rendered reference.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..), default_value_t = DEFAULT_REFERENCE_SPP)]
    reference_spp: u32,
    /// Where rendered references are kept (default $XDG_CACHE_HOME/caustic/references or
    /// ~/.cache/caustic/references).
    #[arg(long)]
    cache_dir: Option<PathBuf>,
    /// Also measure the mean absolute error inside this rectangle of pixels: x,y,w,h with
    /// (0, 0) the top-left pixel, e.g. the caustic under a glass sphere.
    #[arg(long, value_parser = Region::parse)]
    region: Option<Region>,
    #[command(flatten)]
    film: FilmArgs,
    /// Worker threads (default: every core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    threads: Option<u32>,
    #[command(flatten)]
    png: PngArgs,
    /// Print nothing but errors.
    #[arg(short, long)]
    quiet: bool,
}

fn parse_methods(names: &[String]) -> Result<Vec<IntegratorKind>> {
    let mut methods = Vec::new();
    for name in names.iter().map(|n| n.trim()) {
        let method = IntegratorKind::from_name(name).ok_or_else(|| {
            Diagnostic::command_line(format!(
                "--methods: unknown method '{name}'; expected a comma-separated list of: {}",
                IntegratorKind::NAMES.join(", ")
            ))
        })?;
        if methods.contains(&method) {
            return Err(
                Diagnostic::command_line(format!("--methods: '{name}' is listed twice")).into(),
            );
        }
        methods.push(method);
    }
    if methods.is_empty() {
        return Err(Diagnostic::command_line("--methods: no method given").into());
    }
    Ok(methods)
}

/// Creates the output directory, refusing a path that is a file.
fn output_dir(path: &Path) -> Result<()> {
    if path.exists() && !path.is_dir() {
        return Err(Diagnostic::command_line(format!(
            "-o {}: exists and is not a directory",
            path.display()
        ))
        .into());
    }
    std::fs::create_dir_all(path).map_err(|source| Error::Output {
        path: path.to_path_buf(),
        source,
    })
}

/// Refuses a reference that the comparison would overwrite with one of its outputs.
fn refuse_overwriting(reference: &Path, dir: &Path, methods: &[IntegratorKind]) -> Result<()> {
    let (Ok(reference), Ok(dir)) = (std::fs::canonicalize(reference), std::fs::canonicalize(dir))
    else {
        return Ok(());
    };
    if compare::output_names(methods)
        .iter()
        .any(|name| dir.join(name) == reference)
    {
        return Err(Diagnostic::command_line(format!(
            "--reference {}: this comparison writes a file of that name in {}; copy the \
             reference elsewhere first",
            reference.display(),
            dir.display()
        ))
        .into());
    }
    Ok(())
}

/// Prints what a method did.
fn log_run(quiet: bool, run: &MethodRun) {
    if quiet {
        return;
    }
    let errors = run.errors.map_or_else(String::new, |e| {
        let mut s = format!(
            ", RMSE {}, relMSE {}",
            significant(e.rmse),
            significant(e.rel_mse)
        );
        if let Some(mae) = e.region_mae {
            s += &format!(", region MAE {}", significant(mae));
        }
        s
    });
    let dropped = if run.dropped_samples > 0 {
        format!(" ({} NaN/Inf samples dropped)", run.dropped_samples)
    } else {
        String::new()
    };
    eprintln!(
        "{:8} {:5} spp {:8.2} s{errors}{dropped}",
        run.method.name(),
        run.spp,
        run.seconds
    );
}

/// Runs `caustic compare`.
pub fn run(args: &CompareArgs) -> Result<()> {
    // Everything the user gave is checked before anything is rendered.
    let methods = parse_methods(&args.methods)?;
    let mut desc = super::input::load(&args.scene, args.quiet)?;
    args.film.apply(&mut desc);
    let (width, height) = (desc.camera.width, desc.camera.height);
    // The film and its tiles (64 bytes a pixel), linear images of the reference, every
    // method and a snapshot (12 each), error maps (4 each) and 8-bit pictures.
    let images = methods.len() as u64 + 2;
    let mut per_pixel = 64 + 12 * images + 4 * images + 3 * (images + 2);
    if methods.contains(&IntegratorKind::Sppm) {
        // Its per-pixel statistics and a pass's visible points, grid and sums.
        per_pixel += 64 + caustic_core::integrator::sppm::Sppm::bytes_per_pixel();
    }
    check_memory(width, height, per_pixel)?;
    if methods.contains(&IntegratorKind::Photon) {
        let images = width as u64 * height as u64 * per_pixel;
        super::render::check_photon_memory(&desc.render.photon, images)?;
    }
    let given_reference = match &args.reference {
        Some(path) => {
            let image = Image::read(path)?;
            check_reference_size(path, &image, width, height)?;
            Some((path.clone(), image))
        }
        None => None,
    };
    if let Some(r) = args.region {
        r.check_inside(width, height)
            .map_err(|m| Diagnostic::command_line(format!("--region: {m}")))?;
    }
    output_dir(&args.output)?;
    if let Some((path, _)) = &given_reference {
        refuse_overwriting(path, &args.output, &methods)?;
    }
    let budget = match args.time {
        Some(t) => Budget::Time(t),
        None => Budget::Spp(args.spp.unwrap_or(DEFAULT_SPP)),
    };
    let png = args.png.options(None);
    let pool = thread_pool(args.threads.map(|t| t as usize))?;
    let scene = pool.install(|| Scene::build(&desc));

    let (reference, reference_source) = match given_reference {
        Some((path, image)) => (image, ReferenceSource::File(path)),
        None => path_traced_reference(args, &pool, &scene, &desc)?,
    };
    let target = Target {
        reference: &reference,
        region: args.region,
    };
    if !args.quiet {
        eprintln!(
            "{} {width}x{height}, {}; reference: {}",
            args.scene.display(),
            budget.describe(),
            reference_source.describe()
        );
    }
    let mut runs = Vec::new();
    for method in methods {
        let bar = Progress::new(args.quiet, method.name(), budget);
        let run = compare::render_method(
            &pool,
            &scene,
            method,
            budget,
            desc.render.seed,
            Some(target),
            &mut |spp, seconds| bar.update(spp, seconds),
        )?;
        bar.finish();
        log_run(args.quiet, &run);
        runs.push(run);
    }
    let report = Report {
        scene: args.scene.display().to_string(),
        budget,
        region: args.region,
        reference,
        reference_source,
        methods: runs,
    };
    compare::write_outputs(&args.output, &report, &png)?;
    if !args.quiet {
        eprintln!("open {}", args.output.join(compare::files::INDEX).display());
    }
    Ok(())
}

/// A progress bar on a terminal: samples, or time against a time budget.
struct Progress {
    bar: Option<ProgressBar>,
    budget: Budget,
}

impl Progress {
    fn new(quiet: bool, label: &str, budget: Budget) -> Progress {
        let total = match budget {
            Budget::Spp(n) => u64::from(n),
            Budget::Time(t) => t.as_millis() as u64,
        };
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            let template = format!("{label:8} [{{elapsed_precise}}] {{wide_bar}} {{percent:>3}}%");
            bar.set_style(ProgressStyle::with_template(&template).expect("template is valid"));
            bar
        });
        Progress { bar, budget }
    }

    fn update(&self, spp: u32, seconds: f64) {
        if let Some(bar) = &self.bar {
            bar.set_position(match self.budget {
                Budget::Spp(_) => u64::from(spp),
                Budget::Time(_) => (seconds * 1000.0) as u64,
            });
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// The cached reference for this scene, or a new one (then cached).
fn path_traced_reference(
    args: &CompareArgs,
    pool: &rayon::ThreadPool,
    scene: &Scene,
    desc: &caustic_core::desc::SceneDesc,
) -> Result<(Image, ReferenceSource)> {
    let spp = args.reference_spp;
    let ref_desc = reference::reference_desc(desc, spp);
    let cache_dir = args.cache_dir.clone().or_else(reference::default_cache_dir);
    let cache_file = cache_dir.map(|d| reference::cache_path(&d, &ref_desc));
    let (w, h) = (desc.camera.width, desc.camera.height);
    if let Some(path) = &cache_file
        && let Some(image) = reference::load(path, w, h)
    {
        let source = ReferenceSource::Cached {
            spp,
            path: path.clone(),
        };
        return Ok((image, source));
    }
    if !args.quiet {
        eprintln!("rendering the reference: path tracing, {spp} spp (cached for next time)");
    }
    // The scene differs from the reference's description only in render settings, which
    // the integrator and seed passed here replace.
    let budget = Budget::Spp(spp);
    let bar = Progress::new(args.quiet, "reference", budget);
    let run = compare::render_method(
        pool,
        scene,
        IntegratorKind::Path,
        budget,
        ref_desc.render.seed,
        None,
        &mut |spp, seconds| bar.update(spp, seconds),
    )?;
    bar.finish();
    match &cache_file {
        Some(path) => {
            if let Err(e) = reference::store(path, &run.image)
                && !args.quiet
            {
                eprintln!("warning: the reference is not cached: {e}");
            }
        }
        None if !args.quiet => {
            eprintln!("warning: no cache directory (set XDG_CACHE_HOME or --cache-dir)")
        }
        None => {}
    }
    let seconds = run.seconds;
    Ok((run.image, ReferenceSource::Rendered { spp, seconds }))
}
