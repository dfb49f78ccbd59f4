//! PNG and Radiance HDR output stays byte for byte what it was, and HDR input decodes to
//! the same values with the same refusals: images built here are written with
//! `write_image` and fingerprinted, and hand-made HDR files (flat and both run-length
//! encodings, every mantissa at every exponent, each malformed header and scanline) are
//! read with `read_image`; the expected values are what the `image` crate (0.25.10) wrote
//! and read. On a mismatch the test prints the whole table as it now is.

mod codec_common;

use caustic_core::image_io::{PngOptions, ToneMap, write_image};
use codec_common::{check_table, fnv, noise, read_bytes, read_line, scratch};

/// `n` values spread over [lo, hi), from deterministic noise.
fn values(n: usize, seed: u64, lo: f32, hi: f32) -> Vec<f32> {
    noise(n * 2, seed)
        .chunks_exact(2)
        .map(|b| lo + (hi - lo) * f32::from(u16::from_le_bytes([b[0], b[1]])) / 65536.0)
        .collect()
}

/// Images to write: sizes on both sides of the run-length encoding's width limits (8 and
/// 32768), runs and literals of every length around the encoding's maxima (127 and 128),
/// and values from below the smallest to above the largest that RGBE holds, negative,
/// NaN and infinite.
fn images() -> Vec<(&'static str, u32, u32, Vec<f32>)> {
    let mut runs = Vec::new();
    let mut len = 1;
    while runs.len() < 300 * 3 * 3 {
        let colour = values(3, len as u64, 0.0, 3.0);
        for _ in 0..len {
            runs.extend_from_slice(&colour);
        }
        runs.extend(values(
            3 * (len % 7 + len / 40),
            1000 + len as u64,
            0.0,
            3.0,
        ));
        len = len % 200 + 1 + len / 3;
    }
    runs.truncate(300 * 3 * 3);
    let range: Vec<f32> = (0..16 * 16 * 3)
        .map(|i| {
            let sign = if i % 5 == 3 { -1.0 } else { 1.0 };
            sign * 10f32.powf(i as f32 / (16.0 * 16.0 * 3.0) * 90.0 - 45.0)
        })
        .chain([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -0.0, 1e-38])
        .collect();
    let ramp = |w: u32| -> Vec<f32> { (0..w * 3).map(|i| i as f32 / (w * 3) as f32).collect() };
    vec![
        ("tiny", 5, 4, values(5 * 4 * 3, 1, 0.0, 4.0)),
        ("one", 1, 1, vec![0.25, 0.5, 1.0]),
        ("w7", 7, 3, values(7 * 3 * 3, 2, 0.0, 1.0)),
        ("w8", 8, 3, values(8 * 3 * 3, 3, 0.0, 1.0)),
        ("noise", 61, 37, values(61 * 37 * 3, 4, 0.0, 2.0)),
        ("runs", 300, 3, runs),
        ("range", 16, 16, range[..16 * 16 * 3].to_vec()),
        ("specials", 2, 1, range[16 * 16 * 3..].to_vec()),
        (
            "gradient",
            320,
            200,
            (0..320 * 200 * 3)
                .map(|i| (i % 960) as f32 / 700.0)
                .collect(),
        ),
        ("w32768", 32768, 1, ramp(32768)),
        ("w32769", 32769, 1, ramp(32769)),
    ]
}

/// Writes `rgb` as `ext` and returns the file's fingerprint, and the image read back.
fn write_line(name: &str, ext: &str, w: u32, h: u32, rgb: &[f32], png: &PngOptions) -> String {
    let path = scratch(&format!("{name}.{ext}"));
    let line = match write_image(&path, w, h, rgb, png) {
        Ok(()) => {
            let bytes = std::fs::read(&path).unwrap();
            format!("{name}.{ext} {} bytes {:016x}", bytes.len(), fnv(bytes))
        }
        Err(e) => format!("{name}.{ext} error: {e}"),
    };
    let _ = std::fs::remove_file(&path);
    line
}

#[test]
fn png_output_is_byte_identical() {
    let options = [
        ("", PngOptions::default()),
        (
            "-aces",
            PngOptions {
                exposure: 1.5,
                tonemap: ToneMap::Aces,
            },
        ),
        (
            "-reinhard",
            PngOptions {
                exposure: -2.0,
                tonemap: ToneMap::Reinhard,
            },
        ),
    ];
    let mut got = Vec::new();
    for (name, w, h, rgb) in images() {
        for (suffix, png) in &options {
            if suffix.is_empty() || name == "noise" {
                got.push(write_line(
                    &format!("{name}{suffix}"),
                    "png",
                    w,
                    h,
                    &rgb,
                    png,
                ));
            }
        }
    }
    check_table("PNG output", &got, PNG_OUTPUT);
}

#[test]
fn hdr_output_is_byte_identical_and_reads_back_the_same() {
    let mut written = Vec::new();
    let mut read = Vec::new();
    for (name, w, h, rgb) in images() {
        written.push(write_line(name, "hdr", w, h, &rgb, &PngOptions::default()));
        let path = scratch(&format!("{name}.hdr"));
        write_image(&path, w, h, &rgb, &PngOptions::default()).unwrap();
        read.push(read_line(name, &path));
        let _ = std::fs::remove_file(&path);
    }
    check_table("HDR output", &written, HDR_OUTPUT);
    check_table("HDR read back", &read, HDR_READ_BACK);
}

const HEAD: &[u8] = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n";

/// The widest run-length encoded scanline is 32767 pixels (its width is stored in 15 bits:
/// the marker's third byte must stay below 128). A 32768-pixel row is written flat; before,
/// it was written run-length encoded behind a marker that readers (this one included) take
/// for a flat pixel.
#[test]
fn hdr_rows_of_32767_and_32768_pixels_read_back() {
    for width in [32_767u32, 32_768] {
        let rgb = values(width as usize * 3, u64::from(width), 0.01, 50.0);
        let path = scratch(&format!("wide-{width}.hdr"));
        write_image(&path, width, 1, &rgb, &PngOptions::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let header_end = bytes.windows(2).position(|w| w == b"X ").unwrap();
        let pixels = &bytes[bytes[header_end..]
            .iter()
            .position(|&b| b == b'\n')
            .unwrap()
            + header_end
            + 1..];
        let run_length = pixels[..2] == [2, 2];
        assert_eq!(run_length, width < 32_768, "width {width}");
        let (w, h, back) = caustic_core::image_io::read_image(&path).unwrap();
        assert_eq!((w, h), (width, 1));
        // RGBE keeps 8 bits of mantissa under the pixel's largest channel, truncated.
        for (a, b) in rgb.chunks_exact(3).zip(back.chunks_exact(3)) {
            let step = a.iter().copied().fold(0.0f32, f32::max) / 128.0;
            assert!(
                a.iter().zip(b).all(|(x, y)| (x - y).abs() <= step),
                "{a:?} read as {b:?}"
            );
        }
        let _ = std::fs::remove_file(&path);
    }
}

fn cat(parts: &[&[u8]]) -> Vec<u8> {
    parts.concat()
}

/// Hand-made HDR files, valid and not.
fn hdr_files() -> Vec<(&'static str, Vec<u8>)> {
    // Every mantissa (x) at every exponent (y), stored flat (no pixel is a run marker).
    let every: Vec<u8> = (0..=255u8)
        .flat_map(|e| (0..=255u8).flat_map(move |c| [c, 255 - c, c ^ 0x55, e]))
        .collect();
    let (a, b, c) = ([9, 20, 30, 130], [200, 100, 50, 127], [1, 2, 3, 140]);
    let old_rle = cat(&[&a, &[1, 1, 1, 4], &b, &c, &[1, 1, 1, 3], &a, &[1, 1, 1, 9]]);
    // Consecutive markers multiply: 2 + 1 * 256 = 258 copies.
    let long_run = cat(&[&b, &[1, 1, 1, 2], &[1, 1, 1, 1], &a]);
    let new_rle: &[u8] = &[
        2, 2, 0, 12, // marker, width 12
        130, 5, 10, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, // red: a run of 2, then 10 literals
        12, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 255, 254, // green: 12 literals
        140, 77, // blue: a run of 12
        134, 130, 6, 125, 126, 127, 128, 129, 131, // exponent: a run of 6, 6 literals
    ];
    // The signature, a FORMAT line, `extra` if not empty, the empty line, `dims`.
    let header = |extra: &str, dims: &str| -> Vec<u8> {
        let extra = if extra.is_empty() {
            String::new()
        } else {
            format!("{extra}\n")
        };
        format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n{extra}\n{dims}\n").into_bytes()
    };
    let pixels = |n: usize| -> Vec<u8> { noise(n * 4, 7).iter().map(|v| v | 0x80).collect() };
    vec![
        ("every-rgbe", cat(&[HEAD, b"-Y 256 +X 256\n", &every])),
        ("old-rle", cat(&[HEAD, b"-Y 2 +X 10\n", &old_rle])),
        (
            "old-rle-long-run",
            cat(&[HEAD, b"-Y 1 +X 260\n", &long_run]),
        ),
        ("new-rle", cat(&[HEAD, b"-Y 1 +X 12\n", new_rle])),
        (
            "header-lines",
            cat(&[
                b"#?RADIANCE and more\n# a comment\nEXPOSURE=2.0\nEXPOSURE= 1.5\nPIXASPECT=1\n",
                b"COLORCORR=1 0.5 2\nSOFTWARE=x=y\nno equals sign\n\n-Y 1 +X 2\n",
                &pixels(2),
            ]),
        ),
        (
            "no-format-line",
            cat(&[b"#?RADIANCE\n\n-Y 1 +X 3\n", &pixels(3)]),
        ),
        ("zero-height", cat(&[HEAD, b"-Y 0 +X 5\n"])),
        ("zero-width", cat(&[HEAD, b"-Y 5 +X 0\n"])),
        ("trailing-bytes", cat(&[HEAD, b"-Y 1 +X 2\n", &pixels(3)])),
        (
            "signature-rgbe",
            cat(&[b"#?RGBE\n\n-Y 1 +X 1\n", &pixels(1)]),
        ),
        ("signature-short", b"#?RAD".to_vec()),
        ("empty", Vec::new()),
        (
            "header-unterminated",
            b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n".to_vec(),
        ),
        ("dimensions-missing", HEAD.to_vec()),
        ("format-xyze", header("FORMAT=32-bit_rle_xyze", "-Y 1 +X 1")),
        ("exposure-bad", header("EXPOSURE=bright", "-Y 1 +X 1")),
        ("pixaspect-bad", header("PIXASPECT=", "-Y 1 +X 1")),
        ("colorcorr-short", header("COLORCORR=1 1", "-Y 1 +X 1")),
        ("colorcorr-extra", header("COLORCORR=1 1 1 1", "-Y 1 +X 1")),
        ("colorcorr-bad", header("COLORCORR=1 x 1", "-Y 1 +X 1")),
        ("dimensions-empty", header("", "")),
        ("dimensions-short", header("", "-Y 4 +X")),
        ("dimensions-long", header("", "-Y 4 +X 4 5")),
        ("orientation", header("", "+Y 4 +X 4")),
        ("orientation-long-tags", header("", "-Yyyyyy 4 +Xxxxxx 4")),
        ("height-bad", header("", "-Y four +X 4")),
        ("width-too-big", header("", "-Y 1 +X 4294967296")),
        (
            "dimensions-overflow",
            header("", "-Y 4294967295 +X 4294967295"),
        ),
        ("huge", header("", "-Y 100000 +X 100000")),
        ("just-over-limit", header("", "-Y 1 +X 44739243")),
        ("data-truncated", cat(&[HEAD, b"-Y 2 +X 3\n", &pixels(5)])),
        ("data-missing", cat(&[HEAD, b"-Y 2 +X 3\n"])),
        (
            "first-pixel-marker",
            cat(&[HEAD, b"-Y 1 +X 3\n", &[1, 1, 1, 2], &pixels(2)]),
        ),
        (
            "old-rle-overrun",
            cat(&[HEAD, b"-Y 1 +X 3\n", &a, &[1, 1, 1, 5]]),
        ),
        (
            "new-rle-run-overrun",
            cat(&[HEAD, b"-Y 1 +X 8\n", &[2, 2, 0, 8, 137, 1]]),
        ),
        (
            "new-rle-literal-overrun",
            cat(&[HEAD, b"-Y 1 +X 8\n", &[2, 2, 0, 8, 9], &[0; 9]]),
        ),
        (
            "new-rle-truncated",
            cat(&[HEAD, b"-Y 1 +X 8\n", &[2, 2, 0, 8, 136]]),
        ),
    ]
}

#[test]
fn hdr_files_read_as_before() {
    let got: Vec<String> = hdr_files()
        .into_iter()
        .map(|(name, bytes)| read_bytes(name, &format!("{name}.hdr"), &bytes))
        .collect();
    check_table("HDR reading", &got, HDR_READING);
}

const PNG_OUTPUT: &[&str] = &[
    "tiny.png 132 bytes 291b58c314330bd3",
    "one.png 72 bytes 8e848b7e6573656e",
    "w7.png 134 bytes a25a4f13af48d529",
    "w8.png 143 bytes 530051a9e55846fe",
    "noise.png 6876 bytes c400ec0d115b4a58",
    "noise-aces.png 6092 bytes 0a4311cc272062f6",
    "noise-reinhard.png 6876 bytes ec97b318330ffc47",
    "runs.png 343 bytes 3c560bb4a2aad305",
    "range.png 280 bytes b0ac9e6b2e2b96e4",
    "specials.png 75 bytes 8ca3c0ef67b6fd1e",
    "gradient.png 1776 bytes 8742134ffb20dcf4",
    "w32768.png 1323 bytes 58fb94122b78365d",
    "w32769.png 1324 bytes 15d3c5722d649a06",
];
const HDR_OUTPUT: &[&str] = &[
    "tiny.hdr 144 bytes ebecffd933d74f00",
    "one.hdr 68 bytes 59f6ba4063840f71",
    "w7.hdr 148 bytes fa3a2bf66aaefffe",
    "w8.hdr 168 bytes 41f7c540e95d5ff6",
    "noise.hdr 8144 bytes 1e61f0cfa6861574",
    "runs.hdr 470 bytes fc0abe8efa862ca0",
    "range.hdr 1077 bytes 2be7c27494cfc0ad",
    "specials.hdr 72 bytes 4d5ac30eb7f09f29",
    "gradient.hdr 198268 bytes 277fa892a96c5ef3",
    "w32768.hdr 131140 bytes 194908f69effbe14",
    "w32769.hdr 131144 bytes f365651ed9798d0d",
];
const HDR_READ_BACK: &[&str] = &[
    "tiny 5x4 fc3fa369e505b6f6",
    "one 1x1 2b5094701fa15adb",
    "w7 7x3 f937c0327a4f180b",
    "w8 8x3 981987cadc0e7479",
    "noise 61x37 83c1029745743af8",
    "runs 300x3 575a25f1044d557d",
    "range 16x16 5343dfb8fe8eddaf",
    "specials 2x1 81d23fd7003c2305",
    "gradient 320x200 c30fc8acf8904865",
    "w32768 32768x1 07a039423b238826",
    "w32769 32769x1 f1a7fe05b2521edc",
];
const HDR_READING: &[&str] = &[
    "every-rgbe 256x256 4e0e63f8624379fc",
    "old-rle 10x2 09e0e3aac4c1bc64",
    "old-rle-long-run 260x1 d9b30772e8d52e44",
    "new-rle 12x1 d6d3b06315443873",
    "header-lines 2x1 8cc654431ab3294f",
    "no-format-line 3x1 b7678dc6f40c3652",
    "zero-height 5x0 cbf29ce484222325",
    "zero-width 0x5 cbf29ce484222325",
    "trailing-bytes 2x1 8cc654431ab3294f",
    "signature-rgbe error: not a valid Radiance HDR image: Format error decoding Hdr: Radiance HDR signature not found",
    "signature-short error: not a valid Radiance HDR image: failed to fill whole buffer",
    "empty error: not a valid Radiance HDR image: failed to fill whole buffer",
    "header-unterminated error: not a valid Radiance HDR image: Format error decoding Hdr: EOF in header",
    "dimensions-missing error: not a valid Radiance HDR image: Format error decoding Hdr: EOF in dimensions line",
    "format-xyze error: not a valid Radiance HDR image: The image format `32-bit_rle_xyze` is not supported",
    "exposure-bad error: not a valid Radiance HDR image: Format error decoding Hdr: Cannot parse EXPOSURE value as f32: invalid float literal",
    "pixaspect-bad error: not a valid Radiance HDR image: failed to fill whole buffer",
    "colorcorr-short error: not a valid Radiance HDR image: Format error decoding Hdr: Not enough numbers in COLORCORR",
    "colorcorr-extra error: not a valid Radiance HDR image: Format error decoding Hdr: Extra numbers in COLORCORR",
    "colorcorr-bad error: not a valid Radiance HDR image: Format error decoding Hdr: Cannot parse COLORCORR value as f32: invalid float literal",
    "dimensions-empty error: not a valid Radiance HDR image: Format error decoding Hdr: Dimensions line too short: have 0 elements, expected 4",
    "dimensions-short error: not a valid Radiance HDR image: Format error decoding Hdr: Dimensions line too short: have 3 elements, expected 4",
    "dimensions-long error: not a valid Radiance HDR image: Format error decoding Hdr: Dimensions line too long, expected 4 elements",
    "orientation error: not a valid Radiance HDR image: The decoder for Hdr does not support the format features Orientation +Y +X",
    "orientation-long-tags error: not a valid Radiance HDR image: The decoder for Hdr does not support the format features Orientation -Yyy... +Xxx...",
    "height-bad error: not a valid Radiance HDR image: Format error decoding Hdr: Cannot parse height dimension value as u32: invalid digit found in string",
    "width-too-big error: not a valid Radiance HDR image: Format error decoding Hdr: Cannot parse width dimension value as u32: number too large to fit in target type",
    "dimensions-overflow error: not a valid Radiance HDR image: The decoder for Hdr does not support the format features Image dimensions (4294967295x4294967295) are too large",
    "huge error: not a valid Radiance HDR image: Memory limit exceeded",
    "just-over-limit error: not a valid Radiance HDR image: Memory limit exceeded",
    "data-truncated error: not a valid Radiance HDR image: failed to fill whole buffer",
    "data-missing error: not a valid Radiance HDR image: failed to fill whole buffer",
    "first-pixel-marker error: not a valid Radiance HDR image: Format error decoding Hdr: First pixel of a scanline shouldn't be run length marker",
    "old-rle-overrun error: not a valid Radiance HDR image: Format error decoding Hdr: Wrong length of decoded scanline: got 6, expected 3",
    "new-rle-run-overrun error: not a valid Radiance HDR image: Format error decoding Hdr: Wrong length of decoded scanline: got 9, expected 8",
    "new-rle-literal-overrun error: not a valid Radiance HDR image: Format error decoding Hdr: Wrong length of decoded scanline: got 9, expected 8",
    "new-rle-truncated error: not a valid Radiance HDR image: failed to fill whole buffer",
];
