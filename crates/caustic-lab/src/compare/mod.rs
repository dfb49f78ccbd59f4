//! Comparing integrators on one scene (`caustic compare`): each method renders at equal
//! samples or equal time, its error against a reference is measured as it converges, and
//! the results are written as images, a contact sheet, false-colour error images, a
//! convergence plot and an `index.html` that shows them all.
//!
//! - [`metrics`]: RMSE, relative MSE, region MAE;
//! - [`reference`](mod@reference): the cached path-traced reference;
//! - [`sheet`]: the contact sheet and the error images;
//! - [`plot`]: the log-log convergence plot, PNG and SVG;
//! - [`html`]: the index page;
//! - [`draw`]: text in the embedded font, lines and shapes, for the pictures.
//!
//! The convergence curve of a method comes from its one render: after every pass whose
//! sample count is a power of two, the image so far is measured. Each such image is
//! exactly what `caustic render` would write if stopped after that pass (a time limit
//! does that), and its time is the render time so far, so no render is repeated.

pub mod draw;
pub mod html;
pub mod metrics;
pub mod plot;
pub mod reference;
pub mod sheet;

use caustic_core::desc::IntegratorKind;
use caustic_core::film::Film;
use caustic_core::image_io::{PngOptions, read_image, write_image, write_srgb8_png};
use caustic_core::integrator::Integrator;
use caustic_core::render::{PassJob, render_pass};
use caustic_core::world::Scene;
use caustic_core::{Diagnostic, Result};
use metrics::{Errors, Region};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

/// A linear RGB image: row-major, top row first, three `f32` per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` values.
    pub rgb: Vec<f32>,
}

impl Image {
    /// The film's pixel means.
    pub fn from_film(film: &Film) -> Image {
        Image {
            width: film.width(),
            height: film.height(),
            rgb: film.to_rgb_f32(),
        }
    }

    /// Reads an image file (EXR, PFM, HDR or PNG; see [`read_image`]).
    pub fn read(path: &Path) -> Result<Image> {
        let (width, height, rgb) = read_image(path)?;
        Ok(Image { width, height, rgb })
    }

    /// Writes the image, in the format of the path's extension, atomically.
    pub fn write(&self, path: &Path, png: &PngOptions) -> Result<()> {
        write_image(path, self.width, self.height, &self.rgb, png)
    }
}

/// How much each method may spend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Budget {
    /// Equal samples: this many per pixel.
    Spp(u32),
    /// Equal time: passes until this much render time is reached (the pass that reaches
    /// it is completed).
    Time(Duration),
}

impl Budget {
    /// E.g. "equal samples, 64 spp" or "equal time, 10 s".
    pub fn describe(&self) -> String {
        match self {
            Budget::Spp(n) => format!("equal samples, {n} spp"),
            Budget::Time(t) => format!("equal time, {} s", t.as_secs_f64()),
        }
    }
}

/// The image errors are measured against, and the region of the region MAE.
#[derive(Debug, Clone, Copy)]
pub struct Target<'a> {
    /// The reference (the size of the renders).
    pub reference: &'a Image,
    /// Region of the MAE, inside the image.
    pub region: Option<Region>,
}

/// One measurement of a converging render.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CurvePoint {
    /// Samples per pixel so far.
    pub spp: u32,
    /// Render time so far, in seconds (the integrator's set-up included).
    pub seconds: f64,
    /// The errors of the image so far.
    pub errors: Errors,
}

/// One method's render.
#[derive(Debug, Clone)]
pub struct MethodRun {
    /// The integrator.
    pub method: IntegratorKind,
    /// The final image.
    pub image: Image,
    /// Samples per pixel taken.
    pub spp: u32,
    /// Render time in seconds: set-up (the photon pass, for photon mapping) and passes;
    /// the scene's BVH, shared by every method, and the measurements are not counted.
    pub seconds: f64,
    /// The set-up part of `seconds`.
    pub setup_seconds: f64,
    /// Samples dropped for being NaN or infinite.
    pub dropped_samples: u64,
    /// Errors of the final image, when there was a target.
    pub errors: Option<Errors>,
    /// Errors along the way (empty without a target).
    pub curve: Vec<CurvePoint>,
}

/// Renders `scene` with `method` within `budget`, measuring against `target` (when given)
/// at every power-of-two sample count and at the end. `progress` is told the samples and
/// seconds after every pass.
pub fn render_method(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    method: IntegratorKind,
    budget: Budget,
    seed: u64,
    target: Option<Target>,
    progress: &mut dyn FnMut(u32, f64),
) -> Result<MethodRun> {
    let setup_start = Instant::now();
    let integrator = pool.install(|| Integrator::new(scene, method))?;
    let setup_seconds = setup_start.elapsed().as_secs_f64();
    let (width, height) = (scene.camera.width(), scene.camera.height());
    // A time budget has no sample limit: stratify over 2^31 samples as `render` does.
    let spp = match budget {
        Budget::Spp(n) => n,
        Budget::Time(_) => 1 << 31,
    };
    let mut film = Film::new(width, height);
    let mut seconds = setup_seconds;
    let mut samples_done = 0;
    let mut curve = Vec::new();
    let never = AtomicBool::new(false);
    let measure = |film: &Film, spp: u32, seconds: f64| {
        target.map(|t| CurvePoint {
            spp,
            seconds,
            errors: metrics::errors(&Image::from_film(film), t.reference, t.region),
        })
    };
    for pass in integrator.passes(spp, width as u64 * height as u64) {
        let job = PassJob {
            spp,
            seed,
            samples: pass.clone(),
            part: caustic_core::render::Part::WHOLE,
        };
        let report = render_pass(pool, scene, &integrator, &job, &mut film, &never, &|_| {})?
            .ok_or_else(|| {
                caustic_core::Error::Internal("a pass that is never stopped stopped".into())
            })?;
        seconds += report.elapsed.as_secs_f64();
        samples_done = pass.end;
        progress(samples_done, seconds);
        if samples_done.is_power_of_two() {
            curve.extend(measure(&film, samples_done, seconds));
        }
        if let Budget::Time(limit) = budget
            && seconds >= limit.as_secs_f64()
        {
            break;
        }
    }
    if curve.last().is_some_and(|p| p.spp != samples_done) {
        curve.extend(measure(&film, samples_done, seconds));
    }
    let image = Image::from_film(&film);
    let errors = target.map(|t| metrics::errors(&image, t.reference, t.region));
    Ok(MethodRun {
        method,
        image,
        spp: samples_done,
        seconds,
        setup_seconds,
        dropped_samples: film.dropped_samples(),
        errors,
        curve,
    })
}

/// Where the reference came from.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceSource {
    /// A file the user gave.
    File(PathBuf),
    /// Path traced now with this many samples, in this many seconds.
    Rendered {
        /// Samples per pixel.
        spp: u32,
        /// Render time.
        seconds: f64,
    },
    /// Path traced earlier with this many samples, read from the cache.
    Cached {
        /// Samples per pixel.
        spp: u32,
        /// The cache file.
        path: PathBuf,
    },
}

impl ReferenceSource {
    /// One line for people.
    pub fn describe(&self) -> String {
        match self {
            ReferenceSource::File(p) => format!("the image {}", p.display()),
            ReferenceSource::Rendered { spp, seconds } => {
                format!("path traced, {spp} spp, rendered now in {seconds:.1} s")
            }
            ReferenceSource::Cached { spp, path } => {
                format!(
                    "path traced, {spp} spp, from the cache ({})",
                    path.display()
                )
            }
        }
    }
}

/// Everything a comparison found, ready to be written.
#[derive(Debug, Clone)]
pub struct Report {
    /// The scene's name as the user gave it.
    pub scene: String,
    /// The budget of every method.
    pub budget: Budget,
    /// The region of the region MAE.
    pub region: Option<Region>,
    /// The reference image.
    pub reference: Image,
    /// Where it came from.
    pub reference_source: ReferenceSource,
    /// The methods, in the order asked for, each with errors and curve.
    pub methods: Vec<MethodRun>,
}

/// The files a comparison writes into its directory (names relative to it).
pub mod files {
    use caustic_core::desc::IntegratorKind;

    /// The contact sheet.
    pub const SHEET: &str = "contact-sheet.png";
    /// The convergence plot as PNG.
    pub const PLOT_PNG: &str = "convergence.png";
    /// The convergence plot as SVG.
    pub const PLOT_SVG: &str = "convergence.svg";
    /// The numbers, for programs.
    pub const JSON: &str = "results.json";
    /// The page showing it all.
    pub const INDEX: &str = "index.html";
    /// The reference, with extension `ext`.
    pub fn reference(ext: &str) -> String {
        format!("reference.{ext}")
    }
    /// A method's image, with extension `ext`.
    pub fn image(method: IntegratorKind, ext: &str) -> String {
        format!("{}.{ext}", method.name())
    }
    /// A method's false-colour error image.
    pub fn error(method: IntegratorKind) -> String {
        format!("{}-error.png", method.name())
    }
}

/// A number with four significant digits, plain where it is readable that way.
pub fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let k = v.abs().log10().floor() as i32;
    if (-4..6).contains(&k) {
        format!("{:.*}", (3 - k).max(0) as usize, v)
    } else {
        format!("{v:.3e}")
    }
}

/// Writes every output of `report` into `dir` (which must exist): images, error images,
/// contact sheet, plot, `results.json` and, last, `index.html`. Each file is written
/// atomically; returns their names.
pub fn write_outputs(dir: &Path, report: &Report, png: &PngOptions) -> Result<Vec<String>> {
    let mut written = Vec::new();
    let mut images = vec![(
        files::reference("png"),
        files::reference("exr"),
        &report.reference,
    )];
    for m in &report.methods {
        images.push((
            files::image(m.method, "png"),
            files::image(m.method, "exr"),
            &m.image,
        ));
    }
    for (png_name, exr_name, image) in images {
        for name in [png_name, exr_name] {
            image.write(&dir.join(&name), png)?;
            written.push(name);
        }
    }

    let errors: Vec<Vec<f32>> = report
        .methods
        .iter()
        .map(|m| metrics::pixel_abs_error(&m.image, &report.reference))
        .collect();
    let slices: Vec<&[f32]> = errors.iter().map(Vec::as_slice).collect();
    let max = sheet::error_scale(&slices);
    let (width, height) = (report.reference.width, report.reference.height);
    for (m, e) in report.methods.iter().zip(&errors) {
        let title = format!("{}: |image − reference|, log scale", m.method.name());
        let img = sheet::error_image(e, width, height, max, &title);
        written.push(write_png(dir, files::error(m.method), &img)?);
    }
    let sheet = sheet::contact_sheet(&panels(report), report.region, png);
    written.push(write_png(dir, files::SHEET.into(), &sheet)?);

    let (series, labels) = plot_data(report);
    let plot_png = plot::plot_png(&series, &labels);
    written.push(write_png(dir, files::PLOT_PNG.into(), &plot_png)?);
    let svg = plot::plot_svg(&series, &labels);
    written.push(write_text(dir, files::PLOT_SVG.into(), &svg)?);

    let json = serde_json::to_string_pretty(&html::summary(report, max))
        .map_err(|e| caustic_core::Error::Internal(format!("JSON encoding failed: {e}")))?;
    written.push(write_text(dir, files::JSON.into(), &json)?);
    written.push(write_text(
        dir,
        files::INDEX.into(),
        &html::index_html(report, max),
    )?);
    Ok(written)
}

/// The names of every file [`write_outputs`] writes for `methods`.
pub fn output_names(methods: &[IntegratorKind]) -> Vec<String> {
    let mut names = vec![files::reference("png"), files::reference("exr")];
    for &m in methods {
        names.extend([
            files::image(m, "png"),
            files::image(m, "exr"),
            files::error(m),
        ]);
    }
    names.extend(
        [
            files::SHEET,
            files::PLOT_PNG,
            files::PLOT_SVG,
            files::JSON,
            files::INDEX,
        ]
        .map(String::from),
    );
    names
}

fn write_text(dir: &Path, name: String, text: &str) -> Result<String> {
    caustic_core::files::atomic_write(&dir.join(&name), |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    Ok(name)
}

fn write_png(dir: &Path, name: String, picture: &draw::Canvas) -> Result<String> {
    let (width, height) = (picture.width(), picture.height());
    write_srgb8_png(&dir.join(&name), width, height, &picture.to_rgb8())?;
    Ok(name)
}

/// The contact sheet's panels: the reference, then each method with its numbers.
fn panels(report: &Report) -> Vec<sheet::Panel<'_>> {
    let reference_line = match &report.reference_source {
        ReferenceSource::File(p) => p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        ),
        ReferenceSource::Rendered { spp, .. } | ReferenceSource::Cached { spp, .. } => {
            format!("path, {spp} spp")
        }
    };
    let mut lines = vec![reference_line];
    match &report.reference_source {
        ReferenceSource::Rendered { seconds, .. } => {
            lines.push(format!("rendered in {seconds:.1} s"))
        }
        ReferenceSource::Cached { .. } => lines.push("from the cache".into()),
        ReferenceSource::File(_) => {}
    }
    let mut out = vec![sheet::Panel {
        image: &report.reference,
        title: "reference".into(),
        lines,
    }];
    for m in &report.methods {
        let mut lines = vec![format!("{} spp, {:.2} s", m.spp, m.seconds)];
        if let Some(e) = &m.errors {
            lines.push(format!("RMSE {}", significant(e.rmse)));
            lines.push(format!("relMSE {}", significant(e.rel_mse)));
            if let Some(mae) = e.region_mae {
                lines.push(format!("region MAE {}", significant(mae)));
            }
        }
        out.push(sheet::Panel {
            image: &m.image,
            title: m.method.name().into(),
            lines,
        });
    }
    out
}

/// The convergence plot's curves (RMSE against seconds) and titles.
fn plot_data(report: &Report) -> (Vec<plot::Series>, plot::Labels) {
    let series = report
        .methods
        .iter()
        .enumerate()
        .map(|(i, m)| plot::Series {
            label: m.method.name().into(),
            color: plot::PALETTE[i % plot::PALETTE.len()],
            points: m.curve.iter().map(|p| (p.seconds, p.errors.rmse)).collect(),
        })
        .collect();
    let labels = plot::Labels {
        title: format!(
            "{} ({}x{}): error against render time",
            Path::new(&report.scene).file_name().map_or_else(
                || report.scene.clone(),
                |n| n.to_string_lossy().into_owned()
            ),
            report.reference.width,
            report.reference.height
        ),
        x: "render time (seconds)".into(),
        y: "RMSE against the reference (radiance)".into(),
    };
    (series, labels)
}

/// Checks that a reference image fits renders of `width` x `height`.
pub fn check_reference_size(path: &Path, image: &Image, width: u32, height: u32) -> Result<()> {
    if (image.width, image.height) != (width, height) {
        return Err(Diagnostic::whole_file(
            path,
            format!(
                "the reference is {}x{} but the renders are {width}x{height}; render the \
                 reference at the scene's size (or pass --width {} --height {})",
                image.width, image.height, image.width, image.height
            ),
        )
        .into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_four_significant_digits() {
        assert_eq!(significant(0.012345), "0.01235");
        assert_eq!(significant(1.5), "1.500");
        assert_eq!(significant(1234.5), "1234");
        assert_eq!(significant(0.0), "0");
        assert_eq!(significant(1.5e-7), "1.500e-7");
    }

    #[test]
    fn every_output_is_written_and_named() {
        let image = |v: f32| Image {
            width: 3,
            height: 2,
            rgb: vec![v; 18],
        };
        let run = |method, v| MethodRun {
            method,
            image: image(v),
            spp: 4,
            seconds: 0.5,
            setup_seconds: 0.1,
            dropped_samples: 0,
            errors: Some(metrics::errors(&image(v), &image(0.5), None)),
            curve: vec![CurvePoint {
                spp: 4,
                seconds: 0.5,
                errors: metrics::errors(&image(v), &image(0.5), None),
            }],
        };
        let report = Report {
            scene: "a <scene>".into(),
            budget: Budget::Spp(4),
            region: None,
            reference: image(0.5),
            reference_source: ReferenceSource::Rendered {
                spp: 8,
                seconds: 1.0,
            },
            methods: vec![
                run(IntegratorKind::Photon, 0.4),
                run(IntegratorKind::Whitted, 0.7),
            ],
        };
        let dir = std::env::temp_dir().join(format!("caustic-unit-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut written = write_outputs(&dir, &report, &PngOptions::default()).unwrap();
        let mut expected = output_names(&[IntegratorKind::Photon, IntegratorKind::Whitted]);
        written.sort();
        expected.sort();
        assert_eq!(written, expected);
        let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        on_disk.sort();
        assert_eq!(on_disk, expected, "no temporary file is left behind");
        let html = std::fs::read_to_string(dir.join(files::INDEX)).unwrap();
        assert!(
            html.contains("a &lt;scene&gt;"),
            "the scene name is escaped"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn curves_are_measured_at_powers_of_two_and_the_end() {
        let mut desc = caustic_core::formats::builtin::cornell_spheres();
        desc.camera.width = 16;
        desc.camera.height = 12;
        let scene = Scene::build(&desc);
        let pool = caustic_core::render::thread_pool(Some(1)).unwrap();
        let reference = Image {
            width: 16,
            height: 12,
            rgb: vec![0.0; 16 * 12 * 3],
        };
        let target = Target {
            reference: &reference,
            region: None,
        };
        let mut passes = 0;
        let run = render_method(
            &pool,
            &scene,
            IntegratorKind::Path,
            Budget::Spp(6),
            1,
            Some(target),
            &mut |_, _| passes += 1,
        )
        .unwrap();
        assert_eq!(run.spp, 6);
        let spps: Vec<u32> = run.curve.iter().map(|p| p.spp).collect();
        assert_eq!(spps, vec![1, 2, 4, 6]);
        assert!(run.curve.windows(2).all(|w| w[0].seconds <= w[1].seconds));
        assert_eq!(run.errors, Some(run.curve[3].errors));
        // Against black, the RMSE is the image's own root-mean-square.
        let rms = metrics::rmse(&run.image, &reference);
        assert!(rms > 0.0 && (run.errors.unwrap().rmse - rms).abs() < 1e-12);
        assert!(passes >= 3);
    }
}
