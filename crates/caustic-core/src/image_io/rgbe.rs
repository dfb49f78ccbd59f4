//! Radiance HDR (RGBE) writing and reading.
//!
//! Written by hand: the maintained decoder crates do not give the values that caustic's
//! earlier codec (the `image` crate's, 0.25) gave — zune-hdr wraps exponents beyond ±31
//! (values below about 5e-10 or above 2e9) and writes other bytes, radiant scales mantissas
//! by 1/255 instead of 1/256 — and renders and reference images must stay bit for bit what
//! they were. So this is that codec, step for step: the same header, the same RGBE rounding
//! (truncation), the same run-length encoding of each channel for widths 8 to 32767 (the
//! earlier codec also encoded 32768, unreadably) and flat pixels otherwise; and a strict
//! reader of `-Y H +X W` files with either run-length encoding, refusing what it refused
//! with the same messages.

use std::fmt::Display;
use std::io::{self, BufRead, Write};

use super::decode::MAX_DECODED_BYTES;

/// The largest value an RGBE exponent byte holds comfortably; above it the exponent wraps.
const RGBE_MAX: f32 = 1.0e38;
/// Below this (close to 2^-126) the RGBE exponent would underflow; such values become 0.
const RGBE_MIN: f32 = 1.0e-37;

/// The run-length encoding applies to scanlines of these widths: the scanline marker holds
/// the width in 15 bits (readers take a third byte of 128 or more for a flat pixel), so
/// 32768 is written flat. (The earlier codec encoded 32768 too, and wrote files that no
/// reader, itself included, could read.)
const RLE_WIDTHS: std::ops::RangeInclusive<usize> = 8..=32_767;

/// One linear RGB value as RGBE: 8-bit mantissas (truncated) sharing the exponent of the
/// largest channel. Negative channels become 0; tiny pixels are black.
fn to_rgbe(c: &[f32]) -> [u8; 4] {
    let max = c[0].max(c[1]).max(c[2]);
    let pix = if max < RGBE_MIN {
        [0.0; 3]
    } else {
        [0, 1, 2].map(|k| c[k].clamp(0.0, RGBE_MAX))
    };
    let mx = pix[0].max(pix[1].max(pix[2]));
    if mx <= 0.0 {
        return [0; 4];
    }
    let exp = mx.log2().floor() as i32 + 1;
    let mul = 2f32.powi(exp);
    let m = pix.map(|v| (v / mul * 256.0).trunc() as u8);
    [m[0], m[1], m[2], (exp + 128) as u8]
}

/// Appends `data` run-length encoded: runs of 3 to 127 equal bytes as (128 + n, byte),
/// everything else as literals of at most 128 bytes, (n, bytes...).
fn rle_compress(data: &[u8], out: &mut Vec<u8>) {
    const RUN_MAX: usize = 127;
    const LITERAL_MAX: usize = 128;
    let mut literal_start = 0;
    let mut literal_len = 0;
    let flush = |out: &mut Vec<u8>, start: usize, len: usize| {
        if len > 0 {
            out.push(len as u8);
            out.extend_from_slice(&data[start..start + len]);
        }
    };
    let mut i = 0;
    while i < data.len() {
        let run = data[i..]
            .iter()
            .take(RUN_MAX)
            .take_while(|&&v| v == data[i])
            .count();
        if run > 2 {
            flush(out, literal_start, literal_len);
            literal_len = 0;
            out.extend_from_slice(&[128 + run as u8, data[i]]);
        } else {
            if literal_len == 0 {
                literal_start = i;
            }
            literal_len += run;
            if literal_len >= LITERAL_MAX {
                flush(out, literal_start, LITERAL_MAX);
                literal_start += LITERAL_MAX;
                literal_len -= LITERAL_MAX;
            }
        }
        i += run;
    }
    flush(out, literal_start, literal_len);
}

/// Writes a linear RGB image (`width * height * 3` finite values) as Radiance HDR.
pub(super) fn encode(w: &mut impl Write, width: u32, height: u32, rgb: &[f32]) -> io::Result<()> {
    let pixels: Vec<[u8; 4]> = rgb.chunks_exact(3).map(to_rgbe).collect();
    w.write_all(b"#?RADIANCE\n# Rust HDR encoder\nFORMAT=32-bit_rle_rgbe\n\n")?;
    w.write_all(format!("-Y {height} +X {width}\n").as_bytes())?;
    let width = width as usize;
    if !RLE_WIDTHS.contains(&width) {
        return w.write_all(pixels.as_flattened());
    }
    let mut channel = vec![0u8; width];
    let mut encoded = Vec::with_capacity(width * 2);
    for row in pixels.chunks_exact(width) {
        encoded.clear();
        // The scanline marker holds the width, in 15 bits.
        encoded.extend_from_slice(&[2, 2, (width / 256) as u8, (width % 256) as u8]);
        for k in 0..4 {
            for (c, p) in channel.iter_mut().zip(row) {
                *c = p[k];
            }
            rle_compress(&channel, &mut encoded);
        }
        w.write_all(&encoded)?;
    }
    Ok(())
}

fn format_error(what: impl Display) -> String {
    format!("Format error decoding Hdr: {what}")
}

fn unsupported(feature: impl Display) -> String {
    format!("The decoder for Hdr does not support the format features {feature}")
}

fn io_error(e: io::Error) -> String {
    e.to_string()
}

/// At most `len` characters of `s`, then `...` if it was longer.
fn truncated(s: &str, len: usize) -> String {
    if s.chars().count() > len {
        s.chars().take(len).chain("...".chars()).collect()
    } else {
        s.into()
    }
}

/// The line up to `\n` or the end of the input, without the `\n`; `None` at the end.
fn read_line(r: &mut impl BufRead) -> Result<Option<Vec<u8>>, String> {
    let mut line = Vec::new();
    loop {
        let mut byte = [0];
        if r.read(&mut byte).map_err(io_error)? == 0 || byte[0] == b'\n' {
            if line.is_empty() && byte[0] != b'\n' {
                return Ok(None);
            }
            return Ok(Some(line));
        }
        line.push(byte[0]);
    }
}

/// Checks a `KEY=value` header line (`=` neither first nor last); other lines, and keys
/// other than FORMAT, EXPOSURE, PIXASPECT and COLORCORR, are ignored.
fn check_header_line(line: &str) -> Result<(), String> {
    let Some(p) = line.find('=').filter(|&p| p > 0 && p + 1 < line.len()) else {
        return Ok(());
    };
    let (key, value) = (line[..p].trim(), &line[p + 1..]);
    let parse = |what: &str, v: &str| {
        v.parse::<f32>()
            .map_err(|e| format_error(format_args!("Cannot parse {what} value as f32: {e}")))
    };
    match key {
        "FORMAT" if value.trim() != "32-bit_rle_rgbe" => Err(format!(
            "The image format `{}` is not supported",
            truncated(value, 20)
        )),
        "EXPOSURE" | "PIXASPECT" => parse(key, value.trim()).map(drop),
        "COLORCORR" => {
            let mut numbers = value.split_whitespace();
            for _ in 0..3 {
                let n = numbers
                    .next()
                    .ok_or_else(|| format_error("Not enough numbers in COLORCORR"))?;
                parse(key, n)?;
            }
            match numbers.next() {
                Some(_) => Err(format_error("Extra numbers in COLORCORR")),
                None => Ok(()),
            }
        }
        _ => Ok(()),
    }
}

/// Parses `-Y height +X width`, the only orientation read.
fn parse_dimensions(line: &str) -> Result<(u32, u32), String> {
    let parts: Vec<&str> = line.split_whitespace().take(5).collect();
    if parts.len() < 4 {
        return Err(format_error(format_args!(
            "Dimensions line too short: have {} elements, expected 4",
            parts.len()
        )));
    }
    if parts.len() > 4 {
        return Err(format_error(
            "Dimensions line too long, expected 4 elements",
        ));
    }
    if (parts[0], parts[2]) != ("-Y", "+X") {
        return Err(unsupported(format_args!(
            "Orientation {} {}",
            truncated(parts[0], 4),
            truncated(parts[2], 4)
        )));
    }
    let dim = |s: &str, what: &str| {
        s.parse::<u32>().map_err(|e| {
            format_error(format_args!(
                "Cannot parse {what} dimension value as u32: {e}"
            ))
        })
    };
    let height = dim(parts[1], "height")?;
    let width = dim(parts[3], "width")?;
    Ok((width, height))
}

fn read_rgbe(r: &mut impl BufRead) -> Result<[u8; 4], String> {
    let mut p = [0; 4];
    r.read_exact(&mut p).map_err(io_error)?;
    Ok(p)
}

fn wrong_length(got: usize, width: usize) -> String {
    format_error(format_args!(
        "Wrong length of decoded scanline: got {got}, expected {width}"
    ))
}

/// One channel of a run-length encoded scanline into channel `k` of `line`.
fn decode_channel(r: &mut impl BufRead, line: &mut [[u8; 4]], k: usize) -> Result<(), String> {
    let width = line.len();
    let mut literal = [0; 128];
    let mut pos = 0;
    while pos < width {
        let mut n = [0];
        r.read_exact(&mut n).map_err(io_error)?;
        let (count, run) = if n[0] <= 128 {
            (n[0] as usize, false)
        } else {
            (n[0] as usize - 128, true)
        };
        if pos + count > width {
            return Err(wrong_length(pos + count, width));
        }
        let values = if run {
            let mut value = [0];
            r.read_exact(&mut value).map_err(io_error)?;
            literal[..count].fill(value[0]);
            &literal[..count]
        } else {
            r.read_exact(&mut literal[..count]).map_err(io_error)?;
            &literal[..count]
        };
        for (p, &v) in line[pos..pos + count].iter_mut().zip(values) {
            p[k] = v;
        }
        pos += count;
    }
    Ok(())
}

/// A flat scanline whose first pixel is `first`, where (1, 1, 1, n) repeats the previous
/// pixel n times (consecutive markers multiply by 256).
fn decode_flat(r: &mut impl BufRead, first: [u8; 4], line: &mut [[u8; 4]]) -> Result<(), String> {
    let width = line.len();
    let marker = |p: [u8; 4]| (p[..3] == [1, 1, 1]).then_some(p[3] as usize);
    if marker(first).is_some() {
        return Err(format_error(
            "First pixel of a scanline shouldn't be run length marker",
        ));
    }
    line[0] = first;
    let (mut x, mut multiplier, mut previous) = (1, 1, first);
    while x < width {
        let p = read_rgbe(r)?;
        if let Some(n) = marker(p) {
            let n = n * multiplier;
            multiplier *= 256;
            if x + n > width {
                return Err(wrong_length(x + n, width));
            }
            line[x..x + n].fill(previous);
            x += n;
        } else {
            multiplier = 1;
            previous = p;
            line[x] = p;
            x += 1;
        }
    }
    Ok(())
}

/// An RGBE pixel as linear RGB: mantissa times 2^(e - 136), with 0 for e = 0.
fn from_rgbe(p: [u8; 4]) -> [f32; 3] {
    let e = u32::from(p[3]);
    // 2^(e - 128) built from its bits; e = 1 needs the subnormal 2^-127.
    let scale = f32::from_bits(if e > 1 { (e - 1) << 23 } else { e << 22 }) * (1.0 / 256.0);
    [0, 1, 2].map(|k| scale * f32::from(p[k]))
}

/// Reads a Radiance HDR file as `(width, height, rgb)`, linear, row 0 at the top.
pub(super) fn decode(mut r: impl BufRead) -> Result<(u32, u32, Vec<f32>), String> {
    let r = &mut r;
    let mut signature = [0; 10];
    r.read_exact(&mut signature).map_err(io_error)?;
    if &signature != b"#?RADIANCE" {
        return Err(format_error("Radiance HDR signature not found"));
    }
    read_line(r)?;
    loop {
        match read_line(r)? {
            None => return Err(format_error("EOF in header")),
            Some(line) if line.is_empty() => break,
            Some(line) if line[0] == b'#' => {}
            Some(line) => check_header_line(&String::from_utf8_lossy(&line))?,
        }
    }
    let line = read_line(r)?.ok_or_else(|| format_error("EOF in dimensions line"))?;
    let (width, height) = parse_dimensions(&String::from_utf8_lossy(&line))?;
    let pixels = u64::from(width) * u64::from(height);
    if pixels > u64::MAX / 3 {
        return Err(unsupported(format_args!(
            "Image dimensions ({width}x{height}) are too large"
        )));
    }
    if pixels.saturating_mul(12) > MAX_DECODED_BYTES {
        return Err(super::decode::MEMORY_LIMIT.into());
    }
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 {
        return Ok((width, height, Vec::new()));
    }
    let mut out = vec![0.0f32; w * h * 3];
    let mut line = vec![[0u8; 4]; w];
    for row in out.chunks_exact_mut(w * 3) {
        let first = read_rgbe(r)?;
        if first[0] == 2 && first[1] == 2 && first[2] < 128 {
            for k in 0..4 {
                decode_channel(r, &mut line, k)?;
            }
        } else {
            decode_flat(r, first, &mut line)?;
        }
        for (dst, &p) in row.chunks_exact_mut(3).zip(&line) {
            dst.copy_from_slice(&from_rgbe(p));
        }
    }
    Ok((width, height, out))
}
