//! `caustic photons`: draw the stored photons over the scene, like figure 15 of docs/report.md
//! (global photons white, shadow photons red, caustic photons cyan; in media, volume photons
//! orange and volume caustic photons magenta).

use caustic_core::Result;
use caustic_core::formats::builtin;
use caustic_core::image_io::{PngOptions, write_image};
use caustic_core::integrator::photon::{PhotonMapper, draw_photons, draw_volume_photons};
use caustic_core::world::Scene;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `caustic photons`.
#[derive(Args)]
pub struct PhotonsArgs {
    /// Scene file or model; the built-in cornell-spheres scene when omitted.
    scene: Option<PathBuf>,
    /// Output image.
    #[arg(short, long = "output", default_value = "photons.png")]
    output: PathBuf,
    /// Photons to emit into each map (figure 15 of docs/report.md used 10 000).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000_000))]
    photons: Option<u32>,
    /// Also store and draw shadow photons.
    #[arg(long)]
    shadow_photons: bool,
    /// Photons drawn per map at most, an even share of a larger map (0: all). Default: one
    /// per 8 pixels; denser, the dots merge into a wash.
    #[arg(long)]
    max_drawn: Option<usize>,
}

/// Traces the photons and writes the picture.
pub fn run(args: &PhotonsArgs) -> Result<()> {
    super::output::check_extensions(std::slice::from_ref(&args.output))?;
    let mut desc = match &args.scene {
        Some(path) => super::input::load(path, false)?,
        None => builtin::cornell_spheres(),
    };
    let settings = &mut desc.render.photon;
    if let Some(n) = args.photons {
        settings.global_photons = n;
        settings.caustic_photons = n;
    }
    settings.shadow_photons |= args.shadow_photons;
    // The maps and the picture (linear RGB and 8 bits) must fit before a photon is traced.
    let (w, h) = (desc.camera.width, desc.camera.height);
    super::render::check_memory(w, h, 12 + 3)?;
    super::render::check_photon_memory(&desc.render.photon, w as u64 * h as u64 * 15)?;
    let scene = Scene::build(&desc);
    let mapper = PhotonMapper::new(&scene, &desc.render.photon);
    let max_per_map = match args.max_drawn {
        Some(0) => usize::MAX,
        Some(n) => n,
        None => (w as usize * h as usize / 8).max(1),
    };
    let (mut rgb, drawn) = draw_photons(&scene, mapper.maps(), w, h, max_per_map);
    let drawn_volume = draw_volume_photons(&scene, mapper.maps(), &mut rgb, w, h, max_per_map);
    write_image(&args.output, w, h, &rgb, &PngOptions::default())?;
    let maps = mapper.maps();
    let share = |name: &str, len: usize, drawn: f64| {
        if drawn < 1.0 {
            format!("{name} {len} (1 in {:.0} drawn)", 1.0 / drawn)
        } else {
            format!("{name} {len}")
        }
    };
    eprintln!(
        "photons stored: {}, {}, {} -> {}",
        share("global", maps.global.len(), drawn[0]),
        share("caustic", maps.caustic.len(), drawn[1]),
        share("direct/shadow", maps.visibility.len(), drawn[2]),
        args.output.display()
    );
    eprintln!(
        "volume photons stored: {}, {}",
        share("volume", maps.volume.len(), drawn_volume[0]),
        share("volume caustic", maps.volume_caustic.len(), drawn_volume[1]),
    );
    Ok(())
}
