//! Options that several subcommands share, each defined once.

use caustic_core::desc::SceneDesc;
use caustic_core::image_io::{PngOptions, ToneMap};
use clap::Args;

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
