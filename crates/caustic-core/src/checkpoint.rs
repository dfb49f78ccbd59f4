//! Render state files (`.cstate`): a film's raw accumulators with everything needed to
//! continue the render (`caustic render --resume`) or to merge the parts of a split render
//! (`caustic merge`), and to refuse files that do not belong together.
//!
//! Layout: the line `caustic-render-state 1`, a line with the byte length of the header,
//! the header as TOML ([`StateHeader`]), then the film as [`Film::write_raw`] writes it
//! (for the `sppm` integrator with its per-pixel [`crate::film::PhotonPixel`]s, which
//! resume and merge need; `samples_done` and `spp` then count SPPM passes; for a render
//! with `aovs = true` in its header, the feature sums after them,
//! [`crate::film::features::FeaturePixel`]).

use crate::desc::SceneDesc;
use crate::desc::limits::MAX_IMAGE_SIDE;
use crate::files::atomic_write;
use crate::files::read_input_file;
use crate::film::Film;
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
    /// Whether the film keeps feature buffers (`--aovs`: albedo, normal, depth); left out
    /// of the file when false, so states without them read and write as before.
    #[serde(default, skip_serializing_if = "is_false")]
    pub aovs: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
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
        let aovs = |on: bool| if on { "--aovs" } else { "no --aovs" }.to_string();
        check("feature buffers", aovs(self.aovs), aovs(other.aovs));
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

/// A stable 64-bit hash (FNV-1a) of a scene description's content, as hex: its `Debug`
/// text (every number, name and setting, and a digest of each mesh array, which covers
/// the bit pattern of every vertex and index, so the contents of mesh files too), then the texels of every image its textures use, which
/// that text only names. Editing a texture file changes the hash, so a render state or a
/// cached reference made with the old pixels is not taken for the new scene's. Costs one
/// pass over the scene's data (nothing is copied): compute it once per render.
pub fn scene_hash(desc: &SceneDesc) -> String {
    use std::fmt::Write as _;
    let mut h = crate::digest::Fnv1a::default();
    // Streamed, not formatted into a String: a large mesh's text would be hundreds of MB.
    write!(h, "{desc:?}").expect("hashing never fails");
    let mut seen: Vec<*const crate::texture::ImageData> = Vec::new();
    for image in desc.materials.iter().flat_map(|m| m.textures.images()) {
        // Each image once (materials share them), in the order of first use.
        let ptr = std::sync::Arc::as_ptr(image);
        if seen.contains(&ptr) {
            continue;
        }
        seen.push(ptr);
        h.bytes(&image.width.to_le_bytes());
        h.bytes(&image.height.to_le_bytes());
        h.bytes(&[image.has_alpha as u8]);
        h.bytes(image.texels.as_flattened());
    }
    format!("{:016x}", h.0)
}

/// Writes a render state atomically.
pub fn write_state(path: &Path, state: &RenderState) -> Result<()> {
    write_state_of(path, &state.header, &state.film)
}

/// [`write_state`] from its parts, for a caller that holds the film elsewhere (a
/// checkpoint after every pass need not copy the film into a [`RenderState`]).
///
/// # Errors
///
/// [`crate::Error::Output`] when the file cannot be written; no partial file is left.
pub fn write_state_of(path: &Path, header: &StateHeader, film: &Film) -> Result<()> {
    let header_text = toml::to_string(header).expect("the header serialises");
    atomic_write(path, |w| {
        writeln!(w, "{MAGIC}")?;
        writeln!(w, "{}", header_text.len())?;
        w.write_all(header_text.as_bytes())?;
        film.write_raw(w)
    })
}

/// The most parts a render may be split into (as `--part I/N` allows).
pub const MAX_PARTS: u32 = 65536;

/// Reads a render state, with a diagnostic naming the file for anything wrong in it (and
/// the line and column, for the text lines at its start).
///
/// Nothing in the file is trusted: the sizes and part numbers are checked before anything
/// is allocated for them, and pixels that are not finite and non-negative are refused, so
/// that they never reach an output.
pub fn read_state(path: &Path) -> Result<RenderState> {
    let bad =
        |what: &str| Diagnostic::whole_file(path, format!("not a caustic render state: {what}"));
    let bytes = read_input_file(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the render state: {e}")))?;
    // The two text lines before the header, for line and column numbers.
    let at_line = |line: usize, what: &str| {
        let mut d = bad(what);
        d.line = line;
        d.column = 1;
        d
    };
    let mut rest = bytes.as_slice();
    let mut line = || -> Option<&[u8]> {
        let end = rest.iter().position(|&b| b == b'\n')?;
        let (l, r) = rest.split_at(end);
        rest = &r[1..];
        Some(l)
    };
    if line() != Some(MAGIC.as_bytes()) {
        let what = format!("it does not start with the line `{MAGIC}`");
        return Err(at_line(1, &what).into());
    }
    let len: usize = line()
        .and_then(|l| std::str::from_utf8(l).ok()?.trim().parse().ok())
        .ok_or_else(|| at_line(2, "the second line must be the header length in bytes"))?;
    if len > rest.len() {
        let what = format!(
            "it is truncated: the header is said to be {len} bytes long, but only {} bytes follow",
            rest.len()
        );
        return Err(at_line(2, &what).into());
    }
    let (header_bytes, data) = rest.split_at(len);
    let text = std::str::from_utf8(header_bytes).map_err(|e| {
        let valid = std::str::from_utf8(&header_bytes[..e.valid_up_to()]).unwrap_or_default();
        let mut d = Diagnostic::at_offset(path, valid, valid.len(), "");
        d.line += 2;
        d.source_line = None;
        d.message = "not a caustic render state: the header is not UTF-8".into();
        d
    })?;
    // A problem in the header, at `offset` of its text (or at the line of `key`).
    let in_header = |offset: Option<usize>, what: String| -> Diagnostic {
        let Some(offset) = offset else {
            return bad(&what);
        };
        let mut d = Diagnostic::at_offset(path, text, offset, "");
        d.line += 2;
        d.message = format!("not a caustic render state: {what}");
        d
    };
    let key_at = |key: &str| -> Option<usize> {
        let mut start = 0;
        for l in text.split_inclusive('\n') {
            let trimmed = l.trim_start();
            if let Some(after) = trimmed.strip_prefix(key)
                && after.trim_start().starts_with('=')
            {
                let value = after.trim_start()[1..].trim_start();
                return Some(start + l.len() - value.len());
            }
            start += l.len();
        }
        None
    };
    let header: StateHeader = toml::from_str(text).map_err(|e| {
        let what = format!("bad header: {}", e.message().trim());
        in_header(e.span().map(|s| s.start), what)
    })?;
    let h = &header;
    let check = |ok: bool, key: &str, what: String| -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(in_header(key_at(key), what).into())
        }
    };
    for (key, n) in [("width", h.width), ("height", h.height)] {
        check(
            (1..=MAX_IMAGE_SIDE).contains(&n),
            key,
            format!("its image {key} {n} is out of range (1 to {MAX_IMAGE_SIDE})"),
        )?;
    }
    check(
        h.part_count >= 1 && h.part_count <= MAX_PARTS,
        "part_count",
        format!(
            "its part count {} is out of range (1 to {MAX_PARTS})",
            h.part_count
        ),
    )?;
    check(
        h.part_index < h.part_count,
        "part_index",
        format!(
            "its part number is out of range (part_index {} of part_count {})",
            h.part_index, h.part_count
        ),
    )?;
    check(h.spp >= 1, "spp", "its spp is 0".into())?;
    check(
        h.samples_done <= h.spp,
        "samples_done",
        format!(
            "it has more samples done ({}) than the render takes ({} spp)",
            h.samples_done, h.spp
        ),
    )?;
    check(
        h.seconds.is_finite() && h.seconds >= 0.0,
        "seconds",
        format!(
            "its render time {} s is not a finite number >= 0",
            h.seconds
        ),
    )?;
    check(
        h.exposure.is_finite(),
        "exposure",
        format!("its exposure {} is not a finite number", h.exposure),
    )?;
    // A progressive photon mapping render stores its per-pixel statistics after the film.
    let progressive = header.integrator == crate::desc::IntegratorKind::Sppm.name();
    let expected = Film::raw_len_of(header.width, header.height, progressive, header.aovs);
    let film = Film::read_raw(header.width, header.height, data)
        .filter(|_| data.len() as u64 == expected)
        .ok_or_else(|| {
            bad(&format!(
                "it is truncated or has extra bytes ({} bytes of pixels for {}x{}{}, which take \
                 {expected})",
                data.len(),
                header.width,
                header.height,
                match (progressive, header.aovs) {
                    (true, true) => " with progressive photon statistics and feature buffers",
                    (true, false) => " with progressive photon statistics",
                    (false, true) => " with feature buffers",
                    (false, false) => "",
                },
            ))
        })?;
    if let Some(i) = film
        .photon_pixels()
        .and_then(|pp| pp.iter().position(|p| !p.is_valid()))
    {
        let (x, y) = (i % header.width as usize, i / header.width as usize);
        return Err(bad(&format!(
            "pixel ({x}, {y}) holds progressive photon statistics that are not finite, \
             non-negative numbers"
        ))
        .into());
    }
    if let Some(i) = film
        .feature_pixels()
        .and_then(|fp| fp.iter().position(|p| !p.is_valid()))
    {
        let (x, y) = (i % header.width as usize, i / header.width as usize);
        return Err(bad(&format!(
            "pixel ({x}, {y}) holds feature sums (albedo, normal, depth) that no samples make"
        ))
        .into());
    }
    // Each pixel is 3 f64 sums and a u64 count; its mean must be a finite, non-negative f32.
    let pixel_data = &data[..Film::raw_len(header.width, header.height) as usize - 8];
    for (i, p) in pixel_data.chunks_exact(32).enumerate() {
        let word = |k: usize| u64::from_le_bytes(p[k * 8..k * 8 + 8].try_into().unwrap_or([0; 8]));
        let count = word(3).max(1) as f64;
        let sums = [0, 1, 2].map(|k| f64::from_bits(word(k)));
        if !sums
            .iter()
            .all(|s| *s >= 0.0 && ((s / count) as f32).is_finite())
        {
            let (x, y) = (i % header.width as usize, i / header.width as usize);
            return Err(bad(&format!(
                "pixel ({x}, {y}) holds {sums:?} over {} samples, which is not a finite, \
                 non-negative colour",
                word(3)
            ))
            .into());
        }
    }
    Ok(RenderState { header, film })
}
