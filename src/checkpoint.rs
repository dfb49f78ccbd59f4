//! Render state files (`.cstate`): a film's raw accumulators with everything needed to
//! continue the render (`caustic render --resume`) or to merge the parts of a split render
//! (`caustic merge`), and to refuse files that do not belong together.
//!
//! Layout: the line `caustic-render-state 1`, a line with the byte length of the header,
//! the header as TOML ([`StateHeader`]), then the film as [`Film::write_raw`] writes it.

use crate::film::Film;
use crate::image_io::atomic_write;
use crate::scene::SceneDesc;
use crate::{Diagnostic, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

const MAGIC: &str = "caustic-render-state 1";

/// What a render state holds besides the pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateHeader {
    /// The caustic version that wrote it.
    pub caustic_version: String,
    /// The scene file (absolute path), or `<built-in>`.
    pub scene: String,
    /// Hash of the whole scene description with its overrides (geometry, materials,
    /// camera, settings).
    pub scene_hash: String,
    /// Integrator name.
    pub integrator: String,
    /// Samples per pixel of the whole render.
    pub spp: u32,
    /// Seed.
    pub seed: u64,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// This part (0-based) of `part_count`.
    pub part_index: u32,
    /// Number of parts the render is split into (1 for a whole render).
    pub part_count: u32,
    /// Samples per pixel completed (the end of the last completed pass).
    pub samples_done: u32,
    /// Render time spent so far, in seconds.
    pub seconds: f64,
    /// The outputs the render was asked for, to write them again on resume.
    pub outputs: Vec<String>,
    /// PNG exposure in stops.
    pub exposure: f32,
    /// PNG tone map name.
    pub tonemap: String,
}

impl StateHeader {
    /// True when every sample of this part is done.
    pub fn is_complete(&self) -> bool {
        self.samples_done >= self.spp
    }

    /// The ways in which `other` does not belong to the same render as `self`
    /// (parts and progress aside); empty when they match.
    pub fn differences(&self, other: &StateHeader) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |what: &str, a: String, b: String| {
            if a != b {
                out.push(format!("{what}: {a} here, {b} there"));
            }
        };
        check(
            "caustic version",
            self.caustic_version.clone(),
            other.caustic_version.clone(),
        );
        check(
            "integrator",
            self.integrator.clone(),
            other.integrator.clone(),
        );
        check("spp", self.spp.to_string(), other.spp.to_string());
        check("seed", self.seed.to_string(), other.seed.to_string());
        check(
            "image size",
            format!("{}x{}", self.width, self.height),
            format!("{}x{}", other.width, other.height),
        );
        check(
            "part count",
            self.part_count.to_string(),
            other.part_count.to_string(),
        );
        if out.is_empty() && self.scene_hash != other.scene_hash {
            out.push(format!(
                "the scene differs (geometry, materials, camera or settings): {} here, {} there",
                self.scene, other.scene
            ));
        }
        out
    }
}

/// A stored render: header and film.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderState {
    /// What it is.
    pub header: StateHeader,
    /// The accumulated samples.
    pub film: Film,
}

/// A stable 64-bit hash (FNV-1a) of a scene description, as hex.
pub fn scene_hash(desc: &SceneDesc) -> String {
    let text = format!("{desc:?}");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Writes a render state atomically.
pub fn write_state(path: &Path, state: &RenderState) -> Result<()> {
    let header = toml::to_string(&state.header).expect("the header serialises");
    atomic_write(path, |w| {
        writeln!(w, "{MAGIC}")?;
        writeln!(w, "{}", header.len())?;
        w.write_all(header.as_bytes())?;
        state.film.write_raw(w)
    })
}

/// Reads a render state, with a diagnostic naming the file for anything wrong in it.
pub fn read_state(path: &Path) -> Result<RenderState> {
    let bad =
        |what: &str| Diagnostic::whole_file(path, format!("not a caustic render state: {what}"));
    let bytes = std::fs::read(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the render state: {e}")))?;
    let mut rest = bytes.as_slice();
    let mut line = || -> Option<&[u8]> {
        let end = rest.iter().position(|&b| b == b'\n')?;
        let (l, r) = rest.split_at(end);
        rest = &r[1..];
        Some(l)
    };
    if line() != Some(MAGIC.as_bytes()) {
        return Err(bad("it does not start with the caustic-render-state line").into());
    }
    let len: usize = line()
        .and_then(|l| std::str::from_utf8(l).ok()?.trim().parse().ok())
        .ok_or_else(|| bad("the header length is missing"))?;
    if len > rest.len() {
        return Err(bad("it is truncated").into());
    }
    let (header_bytes, data) = rest.split_at(len);
    let text = std::str::from_utf8(header_bytes).map_err(|_| bad("the header is not UTF-8"))?;
    let header: StateHeader =
        toml::from_str(text).map_err(|e| bad(&format!("bad header: {}", e.message())))?;
    if header.part_count == 0 || header.part_index >= header.part_count {
        return Err(bad("its part number is out of range").into());
    }
    let film = Film::read_raw(header.width, header.height, data).ok_or_else(|| {
        bad(&format!(
            "it is truncated or has extra bytes ({} bytes of pixels for {}x{})",
            data.len(),
            header.width,
            header.height
        ))
    })?;
    Ok(RenderState { header, film })
}
