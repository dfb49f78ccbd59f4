//! `caustic render --denoise`: Intel Open Image Denoise on the beauty with the albedo and
//! normal feature buffers, in builds with the `oidn` cargo feature.
//!
//! Each image output `NAME.EXT` gets `NAME.denoised.EXT` beside it; the noisy outputs are
//! written as without `--denoise`, so nothing the render made is lost.

use caustic_core::film::Film;
use caustic_core::image_io::PngOptions;
use caustic_core::{Diagnostic, Result};
use std::path::{Path, PathBuf};

/// Refuses `--denoise` before anything is rendered in a build without the `oidn` feature.
pub fn check_available(denoise: bool) -> Result<()> {
    if denoise && !cfg!(feature = "oidn") {
        return Err(Diagnostic::command_line(
            "--denoise needs Intel Open Image Denoise: this caustic was built without the \
             `oidn` cargo feature (build with `cargo build --release --features oidn`, \
             OIDN_DIR pointing at an Open Image Denoise install); --aovs writes the albedo \
             and normal buffers for denoising elsewhere",
        )
        .into());
    }
    Ok(())
}

/// Where the denoised image of output `path` goes: `NAME.denoised.EXT`.
#[cfg_attr(not(feature = "oidn"), allow(dead_code))]
pub fn denoised_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let ext = path.extension().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!("{stem}.denoised.{ext}"))
}

/// Denoises the film's image and writes it beside every image output.
#[cfg(not(feature = "oidn"))]
pub fn write_denoised(_outputs: &[PathBuf], _film: &Film, _png: &PngOptions) -> Result<()> {
    // `check_available` has refused --denoise before the render in such a build.
    Err(caustic_core::Error::Internal(
        "--denoise in a build without the oidn feature".into(),
    ))
}

/// Denoises the film's image with Open Image Denoise's "RT" filter (HDR, the albedo and
/// normal feature buffers as auxiliary images) and writes it to [`denoised_path`] of every
/// image output.
///
/// # Errors
///
/// [`caustic_core::Error::Internal`] when the film has no feature buffers or the library
/// reports an error; [`caustic_core::Error::Output`] when a file cannot be written.
#[cfg(feature = "oidn")]
pub fn write_denoised(outputs: &[PathBuf], film: &Film, png: &PngOptions) -> Result<()> {
    use caustic_core::Error;
    let features = film
        .feature_images()
        .ok_or_else(|| Error::Internal("--denoise without feature buffers".into()))?;
    let (w, h) = (film.width() as usize, film.height() as usize);
    let color = film.to_rgb_f32();
    // OIDN wants albedo in [0, 1] and normals in [-1, 1]; the film's means already are.
    let mut denoised = vec![0.0f32; color.len()];
    let device = oidn::Device::new();
    oidn::RayTracing::new(&device)
        .hdr(true)
        .albedo_normal(&features.albedo, &features.normal)
        .image_dimensions(w, h)
        .filter(&color, &mut denoised)
        .map_err(|e| Error::Internal(format!("Open Image Denoise: {e:?}")))?;
    if let Err((e, message)) = device.get_error() {
        return Err(Error::Internal(format!(
            "Open Image Denoise: {e:?}: {message}"
        )));
    }
    for out in outputs.iter().filter(|o| !super::output::is_state(o)) {
        caustic_core::image_io::write_image(
            &denoised_path(out),
            film.width(),
            film.height(),
            &denoised,
            png,
        )?;
    }
    Ok(())
}
