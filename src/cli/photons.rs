//! `caustic photons`: draw the stored photons over the scene, like the report's figure 15
//! (global photons white, shadow photons red, caustic photons cyan).

use caustic::Result;
use caustic::image_io::{PngOptions, write_image};
use caustic::integrator::photon::{PhotonMapper, draw_photons};
use caustic::scene::{Scene, builtin};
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
    /// Photons to emit into each map (the report's figure 15 used 10 000).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000_000))]
    photons: Option<u32>,
    /// Also store and draw shadow photons.
    #[arg(long)]
    shadow_photons: bool,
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
    let scene = Scene::build(&desc);
    let mapper = PhotonMapper::new(&scene, &desc.render.photon);
    let (w, h) = (desc.camera.width, desc.camera.height);
    let rgb = draw_photons(&scene, mapper.maps(), w, h);
    write_image(&args.output, w, h, &rgb, &PngOptions::default())?;
    eprintln!("photons drawn -> {}", args.output.display());
    Ok(())
}
