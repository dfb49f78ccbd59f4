//! Options that several subcommands share, each defined once.

use caustic_core::desc::{EnvironmentDesc, SceneDesc};
use caustic_core::image_io::{PngOptions, ToneMap};
use caustic_core::{Diagnostic, Result};
use clap::Args;
use std::path::PathBuf;

/// Changes to a loaded scene's image size and seed (`render`, `compare`).
#[derive(Args)]
pub struct FilmArgs {
    /// Image width in pixels (the horizontal field of view is kept).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub width: Option<u32>,
    /// Image height in pixels.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub height: Option<u32>,
    /// Random seed.
    #[arg(long)]
    pub seed: Option<u64>,
}

impl FilmArgs {
    /// Writes the options given into `desc`.
    pub fn apply(&self, desc: &mut SceneDesc) {
        if let Some(w) = self.width {
            desc.camera.width = w;
        }
        if let Some(h) = self.height {
            desc.camera.height = h;
        }
        if let Some(seed) = self.seed {
            desc.render.seed = seed;
        }
    }
}

/// An environment map for a scene that has none, or in place of its own (`render`): a
/// bare model under a sky.
#[derive(Args)]
pub struct EnvmapArgs {
    /// Light the scene by this equirectangular map (EXR, HDR, PFM or PNG; Mitsuba's
    /// lat-long layout), in place of the scene's environment map and background (or a bare
    /// model's default lights). A render resumed from a state needs the same flags again.
    #[arg(long)]
    pub envmap: Option<PathBuf>,
    /// Multiplier of the --envmap radiance.
    #[arg(
        long,
        default_value_t = 1.0,
        allow_negative_numbers = true,
        requires = "envmap"
    )]
    pub envmap_scale: f32,
    /// Rotation of the --envmap about the up axis, in degrees.
    #[arg(
        long,
        default_value_t = 0.0,
        allow_negative_numbers = true,
        requires = "envmap"
    )]
    pub envmap_rotate: f32,
}

impl EnvmapArgs {
    /// The map given, read and checked; `None` without `--envmap`.
    pub fn read(&self) -> Result<Option<EnvironmentDesc>> {
        let Some(path) = &self.envmap else {
            return Ok(None);
        };
        let bad = |why: String| -> caustic_core::Error { Diagnostic::command_line(why).into() };
        if !self.envmap_scale.is_finite() || self.envmap_scale < 0.0 {
            return Err(bad(format!(
                "--envmap-scale must be finite and not negative, found {}",
                self.envmap_scale
            )));
        }
        if !self.envmap_rotate.is_finite() {
            return Err(bad(format!(
                "--envmap-rotate must be a finite number of degrees, found {}",
                self.envmap_rotate
            )));
        }
        EnvironmentDesc::from_file(path, self.envmap_scale, self.envmap_rotate)
            .map(Some)
            .map_err(|why| {
                bad(format!(
                    "--envmap: cannot use the environment map \"{}\": {why}",
                    path.display()
                ))
            })
    }
}

/// How PNG outputs are made (`render`, `merge`, `compare`).
#[derive(Args)]
pub struct PngArgs {
    /// PNG exposure in stops (default: the render state's, else 0).
    #[arg(long, allow_negative_numbers = true)]
    pub exposure: Option<f32>,
    /// PNG tone map: none, reinhard or aces (default: the render state's, else none).
    #[arg(long)]
    pub tonemap: Option<ToneMap>,
}

impl PngArgs {
    /// The options given, else those a render state recorded (`stored`: exposure and
    /// tone-map name), else the defaults.
    pub fn options(&self, stored: Option<(f32, &str)>) -> PngOptions {
        PngOptions {
            exposure: self.exposure.or(stored.map(|s| s.0)).unwrap_or(0.0),
            tonemap: self
                .tonemap
                .or(stored.and_then(|s| s.1.parse().ok()))
                .unwrap_or_default(),
        }
    }
}
