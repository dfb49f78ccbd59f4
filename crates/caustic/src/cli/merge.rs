//! `caustic merge`: assemble the parts of a split render into the whole.

use super::common::PngArgs;
use super::output;
use caustic_core::checkpoint::{RenderState, read_state};
use caustic_core::film::Film;
use caustic_core::render::{Part, TILE_SIZE};
use caustic_core::{Diagnostic, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `caustic merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The parts' render states (.cstate), in any order.
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// Output file(s): .png, .exr, .hdr, .pfm or .cstate.
    #[arg(short, long = "output", required = true)]
    output: Vec<PathBuf>,
    /// Merge even when parts are missing or unfinished (their pixels stay black), and say so.
    #[arg(long)]
    allow_partial: bool,
    #[command(flatten)]
    png: PngArgs,
}

/// Checks that the parts belong together and assembles them.
pub fn run(args: &MergeArgs) -> Result<()> {
    output::check_extensions(&args.output)?;
    let states: Vec<(PathBuf, RenderState)> = args
        .parts
        .iter()
        .map(|p| Ok((p.clone(), read_state(p)?)))
        .collect::<Result<_>>()?;
    let (first_path, first) = &states[0];
    let count = first.header.part_count;
    let mut owner: Vec<Option<usize>> = vec![None; count as usize];
    for (i, (path, state)) in states.iter().enumerate() {
        let diffs = first.header.differences(&state.header);
        if !diffs.is_empty() {
            return Err(Diagnostic::whole_file(
                path,
                format!(
                    "does not belong with {}: {}",
                    first_path.display(),
                    diffs.join("; ")
                ),
            )
            .into());
        }
        let index = state.header.part_index as usize;
        if let Some(other) = owner[index] {
            return Err(Diagnostic::whole_file(
                path,
                format!(
                    "part {}/{count} is given twice (also {})",
                    index + 1,
                    states[other].0.display()
                ),
            )
            .into());
        }
        if !state.header.is_complete() && !args.allow_partial {
            return Err(Diagnostic::whole_file(
                path,
                format!(
                    "part {}/{count} is unfinished ({} of {} spp); finish it with `caustic render \
                     --resume {}` or merge with --allow-partial",
                    index + 1,
                    state.header.samples_done,
                    state.header.spp,
                    path.display()
                ),
            )
            .into());
        }
        owner[index] = Some(i);
    }
    let missing: Vec<String> = owner
        .iter()
        .enumerate()
        .filter(|(_, o)| o.is_none())
        .map(|(i, _)| format!("{}/{count}", i + 1))
        .collect();
    if !missing.is_empty() {
        let message = format!("missing parts: {}", missing.join(", "));
        if !args.allow_partial {
            return Err(Diagnostic::command_line(format!(
                "{message} (merge anyway with --allow-partial)"
            ))
            .into());
        }
        eprintln!("warning: {message}; their pixels are black");
    }

    let (width, height) = (first.header.width, first.header.height);
    let mut film = if first.header.aovs {
        Film::with_features(width, height)
    } else {
        Film::new(width, height)
    };
    let mut dropped = 0;
    for (tile_index, tile) in film.tiles(TILE_SIZE).iter().enumerate() {
        let part = tile_index % count as usize;
        if let Some(i) = owner[part] {
            let src = &states[i].1.film;
            debug_assert!(
                Part {
                    index: part as u32,
                    count
                }
                .owns(tile_index)
            );
            film.copy_rect_from(src, tile.x0(), tile.y0(), tile.width(), tile.height());
        }
    }
    for (_, state) in &states {
        dropped += state.film.dropped_samples();
    }
    film.set_dropped_samples(dropped);

    let mut header = first.header.clone();
    header.part_index = 0;
    header.part_count = 1;
    header.samples_done = states
        .iter()
        .map(|(_, s)| s.header.samples_done)
        .min()
        .unwrap_or(0);
    header.seconds = states.iter().map(|(_, s)| s.header.seconds).sum();
    header.outputs = args
        .output
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let png = args
        .png
        .options(Some((first.header.exposure, first.header.tonemap.as_str())));
    output::write_all(&args.output, &film, &header, &png)
}
