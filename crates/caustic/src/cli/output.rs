//! Writing what a render asked for: images (by extension) and render states (`.cstate`).

use caustic_core::checkpoint::{StateHeader, write_state_of};
use caustic_core::film::Film;
use caustic_core::image_io::{ImageFormat, PngOptions, write_image_with_features};
use caustic_core::{Diagnostic, Result};
use std::path::{Path, PathBuf};

/// The extension of render-state files.
pub const STATE_EXTENSION: &str = "cstate";

/// True for a render-state path.
pub fn is_state(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(STATE_EXTENSION))
}

/// True for an OpenEXR path (the one format that takes the feature buffers).
pub fn is_exr(path: &Path) -> bool {
    ImageFormat::from_path(path).is_ok_and(|f| f == ImageFormat::Exr)
}

/// Checks every output path's extension before anything is rendered.
pub fn check_extensions(outputs: &[PathBuf]) -> Result<()> {
    for out in outputs {
        if !is_state(out) {
            ImageFormat::from_path(out).map_err(|_| {
                Diagnostic::command_line(format!(
                    "-o {}: unknown output format; use .png, .exr, .hdr, .pfm or .{STATE_EXTENSION}",
                    out.display()
                ))
            })?;
        }
    }
    Ok(())
}

/// Writes every output: images of the film (EXRs with the film's feature buffers as extra
/// layers, when it keeps them), and the render state to `.cstate` outputs.
pub fn write_all(
    outputs: &[PathBuf],
    film: &Film,
    header: &StateHeader,
    png: &PngOptions,
) -> Result<()> {
    let mut rgb = None;
    let mut features = None;
    for out in outputs {
        if is_state(out) {
            write_checkpoint(out, film, header)?;
        } else {
            let rgb = rgb.get_or_insert_with(|| film.to_rgb_f32());
            let features = if is_exr(out) {
                features
                    .get_or_insert_with(|| film.feature_images())
                    .as_ref()
            } else {
                None
            };
            write_image_with_features(out, film.width(), film.height(), rgb, features, png)?;
        }
    }
    Ok(())
}

/// Writes the render state to `path`, whatever its extension: a checkpoint (`--checkpoint
/// run`, `--resume run`) is a render state by what it is for, not by its name.
pub fn write_checkpoint(path: &Path, film: &Film, header: &StateHeader) -> Result<()> {
    write_state_of(path, header, film)
}
