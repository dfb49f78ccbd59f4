//! PNG and JPEG decoding stays what it was: textures (8-bit RGBA texels) and PNG reference
//! images (linear `f32`) decoded from inputs built here, PNGs of every colour type and bit
//! depth and JPEGs of every layout, compared by a fingerprint of their pixels with the
//! values that the `image` crate (0.25.10) gave when it decoded them; and every refusal keeps
//! its message, the size limit included. On a mismatch the test prints the whole table as
//! it now is.

mod codec_common;

use caustic_core::texture::ImageData;
use codec_common::{check_table, fnv, noise, read_bytes};
use png::{BitDepth, ColorType};

/// Big-endian 16-bit samples.
fn be16(values: impl IntoIterator<Item = u32>) -> Vec<u8> {
    values
        .into_iter()
        .flat_map(|v| (v as u16).to_be_bytes())
        .collect()
}

/// Every 16-bit value once, `channels` samples per pixel (channel k is `i * (2k + 1) + k`),
/// as a 256x256 image.
fn all_u16(channels: u32) -> Vec<u8> {
    be16((0..65536u32).flat_map(|i| (0..channels).map(move |k| i * (2 * k + 1) + k)))
}

struct Png {
    width: u32,
    height: u32,
    color: ColorType,
    depth: BitDepth,
    data: Vec<u8>,
    palette: Option<Vec<u8>>,
    trns: Option<Vec<u8>>,
    gamma: bool,
}

impl Png {
    fn new(width: u32, height: u32, color: ColorType, depth: BitDepth, data: Vec<u8>) -> Png {
        Png {
            width,
            height,
            color,
            depth,
            data,
            palette: None,
            trns: None,
            gamma: false,
        }
    }

    /// Noise of the right size for the colour type and depth (rows padded to whole bytes).
    fn noisy(width: u32, height: u32, color: ColorType, depth: BitDepth, seed: u64) -> Png {
        let bits = color.samples() * depth as usize;
        let row = (width as usize * bits).div_ceil(8);
        Png::new(
            width,
            height,
            color,
            depth,
            noise(row * height as usize, seed),
        )
    }

    fn palette(mut self, entries: usize, seed: u64) -> Png {
        self.palette = Some(noise(entries * 3, seed));
        self
    }

    fn trns(mut self, trns: Vec<u8>) -> Png {
        self.trns = Some(trns);
        self
    }

    fn encode(self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, self.width, self.height);
        e.set_color(self.color);
        e.set_depth(self.depth);
        if let Some(p) = self.palette {
            e.set_palette(p);
        }
        if let Some(t) = self.trns {
            e.set_trns(t);
        }
        if self.gamma {
            e.set_source_gamma(png::ScaledFloat::new(1.0));
        }
        let mut w = e.write_header().unwrap();
        w.write_image_data(&self.data).unwrap();
        w.finish().unwrap();
        out
    }
}

/// The PNG inputs: every colour type at every bit depth it allows, with and without tRNS.
fn pngs() -> Vec<(&'static str, Vec<u8>)> {
    use BitDepth::*;
    use ColorType::*;
    let ramp8: Vec<u8> = (0..=255).collect();
    let rgb8 = Png::noisy(17, 9, Rgb, Eight, 5);
    let first_rgb = be16(rgb8.data[..3].iter().map(|&v| u32::from(v)));
    let grey16 = Png::noisy(9, 5, Grayscale, Sixteen, 2);
    let first_grey16 = grey16.data[..2].to_vec();
    let mut gamma = Png::noisy(17, 9, Rgb, Eight, 5);
    gamma.gamma = true;
    let cases = vec![
        ("grey1", Png::noisy(13, 7, Grayscale, One, 1)),
        ("grey2", Png::noisy(13, 7, Grayscale, Two, 1)),
        ("grey4", Png::noisy(13, 7, Grayscale, Four, 1)),
        ("grey8", Png::new(16, 16, Grayscale, Eight, ramp8.clone())),
        (
            "grey8-trns",
            Png::new(16, 16, Grayscale, Eight, ramp8).trns(vec![0, 7]),
        ),
        ("grey16", Png::new(256, 256, Grayscale, Sixteen, all_u16(1))),
        ("grey16-trns", grey16.trns(first_grey16)),
        ("grey-alpha8", Png::noisy(11, 6, GrayscaleAlpha, Eight, 3)),
        (
            "grey-alpha16",
            Png::new(256, 256, GrayscaleAlpha, Sixteen, all_u16(2)),
        ),
        ("rgb8", rgb8),
        ("rgb8-gamma", gamma),
        (
            "rgb8-trns",
            Png::noisy(17, 9, Rgb, Eight, 5).trns(first_rgb),
        ),
        ("rgb16", Png::new(256, 256, Rgb, Sixteen, all_u16(3))),
        ("rgba8", Png::noisy(13, 10, Rgba, Eight, 4)),
        ("rgba16", Png::new(256, 256, Rgba, Sixteen, all_u16(4))),
        (
            "palette1",
            Png::noisy(21, 5, Indexed, One, 6).palette(2, 60),
        ),
        (
            "palette2",
            Png::noisy(21, 5, Indexed, Two, 6).palette(4, 61),
        ),
        (
            "palette4",
            Png::noisy(21, 5, Indexed, Four, 6).palette(16, 62),
        ),
        (
            "palette8",
            Png::noisy(21, 5, Indexed, Eight, 6).palette(256, 63),
        ),
        (
            "palette8-trns",
            Png::noisy(21, 5, Indexed, Eight, 6)
                .palette(256, 63)
                .trns(noise(100, 64)),
        ),
    ];
    cases.into_iter().map(|(n, p)| (n, p.encode())).collect()
}

/// The JPEG inputs: greyscale, RGB at each chroma subsampling, progressive, with restart
/// markers, and the four-channel layouts (CMYK, YCCK) that decode to RGB.
fn jpegs() -> Vec<(&'static str, Vec<u8>)> {
    use jpeg_encoder::{ColorType as C, SamplingFactor as S};
    let image = |w: u16, h: u16, channels: usize| -> Vec<u8> {
        let (w, h) = (usize::from(w), usize::from(h));
        (0..w * h * channels)
            .map(|i| {
                let (p, c) = (i / channels, i % channels);
                let (x, y) = (p % w, p / w);
                ((x * (13 + c * 7) + y * (19 - c * 5) + (x * y * (c + 3)) % 29) & 255) as u8
            })
            .collect()
    };
    let cases: [(&str, u16, u16, C, S, bool, u16); 8] = [
        ("jpeg-grey", 16, 16, C::Luma, S::F_1_1, false, 0),
        ("jpeg-rgb444", 19, 13, C::Rgb, S::R_4_4_4, false, 0),
        ("jpeg-rgb420", 33, 17, C::Rgb, S::R_4_2_0, false, 0),
        (
            "jpeg-rgb422-progressive",
            24,
            20,
            C::Rgb,
            S::R_4_2_2,
            true,
            0,
        ),
        ("jpeg-rgb420-restarts", 40, 24, C::Rgb, S::R_4_2_0, false, 2),
        ("jpeg-rgba", 15, 11, C::Rgba, S::R_4_2_0, false, 0),
        ("jpeg-cmyk", 16, 12, C::Cmyk, S::F_1_1, false, 0),
        ("jpeg-ycck", 16, 12, C::CmykAsYcck, S::R_4_2_0, false, 0),
    ];
    cases
        .into_iter()
        .map(|(name, w, h, color, sampling, progressive, restarts)| {
            let channels = match color {
                C::Luma => 1,
                C::Rgb => 3,
                _ => 4,
            };
            let mut out = Vec::new();
            let mut e = jpeg_encoder::Encoder::new(&mut out, 80);
            e.set_sampling_factor(sampling);
            e.set_progressive(progressive);
            if restarts > 0 {
                e.set_restart_interval(restarts);
            }
            e.encode(&image(w, h, channels), w, h, color).unwrap();
            (name, out)
        })
        .collect()
}

fn texture_line(name: &str, bytes: &[u8]) -> String {
    match ImageData::decode(bytes, name) {
        Ok(img) => {
            let texels = img.texels.iter().flatten().copied();
            format!(
                "{name} {}x{} alpha={} {:016x}",
                img.width,
                img.height,
                img.has_alpha,
                fnv(texels)
            )
        }
        Err(e) => format!("{name} error: {e}"),
    }
}

fn reference_line(name: &str, bytes: &[u8]) -> String {
    read_bytes(name, &format!("{name}.png"), bytes)
}

#[test]
fn png_and_jpeg_textures_decode_to_the_same_texels() {
    let got: Vec<String> = pngs()
        .iter()
        .chain(&jpegs())
        .map(|(name, bytes)| texture_line(name, bytes))
        .collect();
    check_table("texture decoding", &got, TEXTURES);
}

#[test]
fn png_references_decode_to_the_same_linear_values() {
    let got: Vec<String> = pngs()
        .iter()
        .map(|(name, bytes)| reference_line(name, bytes))
        .collect();
    check_table("PNG reference decoding", &got, REFERENCES);
}

/// A PNG signature and IHDR for a `width` x `height` image of the given type, then, if
/// `idat`, an empty IDAT chunk, then IEND: enough to pass the header, no pixels.
fn header_only_png(width: u32, height: u32, color: u8, depth: u8, idat: bool) -> Vec<u8> {
    let chunk = |kind: &[u8; 4], data: &[u8]| -> Vec<u8> {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend_from_slice(kind);
        c.extend_from_slice(data);
        let mut crc = crc32(kind);
        crc = crc32_update(crc, data);
        c.extend_from_slice(&(!crc).to_be_bytes());
        c
    };
    let mut ihdr = width.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[depth, color, 0, 0, 0]);
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    out.extend(chunk(b"IHDR", &ihdr));
    if idat {
        out.extend(chunk(
            b"IDAT",
            &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
        ));
    }
    out.extend(chunk(b"IEND", &[]));
    out
}

fn crc32(data: &[u8]) -> u32 {
    crc32_update(0xffff_ffff, data)
}

fn crc32_update(mut crc: u32, data: &[u8]) -> u32 {
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    crc
}

/// `jpeg` with the frame's dimensions replaced.
fn jpeg_with_size(jpeg: &[u8], width: u16, height: u16) -> Vec<u8> {
    let mut out = jpeg.to_vec();
    let sof = out
        .windows(2)
        .position(|w| w[0] == 0xff && matches!(w[1], 0xc0 | 0xc2))
        .expect("a frame header");
    out[sof + 5..sof + 7].copy_from_slice(&height.to_be_bytes());
    out[sof + 7..sof + 9].copy_from_slice(&width.to_be_bytes());
    out
}

/// Inputs that must be refused, and how.
fn refused() -> Vec<(&'static str, Vec<u8>)> {
    let rgb8 = pngs().into_iter().find(|(n, _)| *n == "rgb8").unwrap().1;
    let rgb_jpeg = jpegs()
        .into_iter()
        .find(|(n, _)| *n == "jpeg-rgb420")
        .unwrap()
        .1;
    let mut bad_crc = rgb8.clone();
    bad_crc[29] ^= 0xff; // inside IHDR's CRC
    let mut bad_idat = rgb8.clone();
    let last = bad_idat.len() - 20;
    bad_idat[last] ^= 0x55;
    let magic = |m: &[u8]| -> Vec<u8> { [m, &[0u8; 16][..]].concat() };
    vec![
        ("empty", Vec::new()),
        ("text", b"v 0 0 0\nf 1 2 3\n".to_vec()),
        ("gif", magic(b"GIF89a")),
        ("webp", magic(b"RIFF\x10\x00\x00\x00WEBPVP8 ")),
        ("tiff", magic(b"II*\x00")),
        ("bmp", magic(b"BM")),
        ("hdr", magic(b"#?RADIANCE\n")),
        ("exr", magic(&[0x76, 0x2f, 0x31, 0x01])),
        ("avif", magic(b"\x00\x00\x00\x1cftypavif")),
        ("qoi", magic(b"qoif")),
        ("pnm", magic(b"P6")),
        ("ico", magic(&[0, 0, 1, 0])),
        ("dds", magic(b"DDS ")),
        ("farbfeld", magic(b"farbfeld")),
        ("png-truncated", rgb8[..rgb8.len() / 2].to_vec()),
        ("png-signature-only", rgb8[..8].to_vec()),
        ("png-bad-crc", bad_crc),
        ("png-bad-idat", bad_idat),
        ("png-zero-width", header_only_png(0, 4, 2, 8, true)),
        ("png-bad-depth", header_only_png(4, 4, 2, 4, true)),
        (
            "png-huge-no-idat",
            header_only_png(100_000, 100_000, 6, 8, false),
        ),
        ("png-huge", header_only_png(100_000, 100_000, 6, 8, true)),
        (
            "png-huge-16bit-grey",
            header_only_png(65_536, 65_536, 0, 16, true),
        ),
        (
            "png-just-over-limit",
            header_only_png(8192, 16385, 6, 8, true),
        ),
        ("png-at-limit", header_only_png(8192, 16384, 6, 8, true)),
        ("jpeg-truncated", rgb_jpeg[..rgb_jpeg.len() / 2].to_vec()),
        ("jpeg-soi-only", rgb_jpeg[..3].to_vec()),
        ("jpeg-zero-width", jpeg_with_size(&rgb_jpeg, 0, 17)),
        ("jpeg-huge", jpeg_with_size(&rgb_jpeg, 65_000, 65_000)),
        (
            "jpeg-just-over-limit",
            jpeg_with_size(&rgb_jpeg, 16384, 10923),
        ),
    ]
}

#[test]
fn refusals_keep_their_messages() {
    let got: Vec<String> = refused()
        .iter()
        .map(|(name, bytes)| texture_line(name, bytes))
        .collect();
    check_table("texture refusals", &got, TEXTURE_REFUSALS);
    let got: Vec<String> = refused()
        .iter()
        .filter(|(name, _)| name.starts_with("png-"))
        .map(|(name, bytes)| reference_line(name, bytes))
        .collect();
    check_table("PNG reference refusals", &got, REFERENCE_REFUSALS);
}

const TEXTURES: &[&str] = &[
    "grey1 13x7 alpha=false dc961c5dfe41b050",
    "grey2 13x7 alpha=false 69ded12ac4918106",
    "grey4 13x7 alpha=false 2780f20b70db3a1f",
    "grey8 16x16 alpha=false 12d903f0f6e0a125",
    "grey8-trns 16x16 alpha=true 4c4e07da254fd808",
    "grey16 256x256 alpha=false 73841272ba415325",
    "grey16-trns 9x5 alpha=true f13b4129e1b1f88e",
    "grey-alpha8 11x6 alpha=true 0430f3c149100485",
    "grey-alpha16 256x256 alpha=true 9775bbc49d32efbd",
    "rgb8 17x9 alpha=false 2d81f6c98f73070d",
    "rgb8-gamma 17x9 alpha=false 2d81f6c98f73070d",
    "rgb8-trns 17x9 alpha=true cf285a3dc5067b04",
    "rgb16 256x256 alpha=false fab3755800c89d51",
    "rgba8 13x10 alpha=true be44b674cf420a9d",
    "rgba16 256x256 alpha=true 2fe714ee48be8211",
    "palette1 21x5 alpha=false dc516534125d9bb3",
    "palette2 21x5 alpha=false f852a0e562973269",
    "palette4 21x5 alpha=false c1db86c7b68e298f",
    "palette8 21x5 alpha=false 29d319c26ff74b0c",
    "palette8-trns 21x5 alpha=true 44444c6aed54d391",
    "jpeg-grey 16x16 alpha=false 9525a7d0596cc3cc",
    "jpeg-rgb444 19x13 alpha=false 08d3589862511a25",
    "jpeg-rgb420 33x17 alpha=false b4954c454260028e",
    "jpeg-rgb422-progressive 24x20 alpha=false f5af1b07870bb0da",
    "jpeg-rgb420-restarts 40x24 alpha=false ecc48778f798fa3e",
    "jpeg-rgba 15x11 alpha=false 5f425fc1166a2239",
    "jpeg-cmyk 16x12 alpha=false 2474b3d6723d3f29",
    "jpeg-ycck 16x12 alpha=false 3aaa989ddb32e147",
];
const REFERENCES: &[&str] = &[
    "grey1 13x7 89d39f25702a5865",
    "grey2 13x7 4daee2a572bc82a9",
    "grey4 13x7 edb71d70b30798ba",
    "grey8 16x16 c11221c679b6b5f9",
    "grey8-trns 16x16 c11221c679b6b5f9",
    "grey16 256x256 76e704e753d6f086",
    "grey16-trns 9x5 d1f697e6ebc29345",
    "grey-alpha8 11x6 633c0b1d97ebc417",
    "grey-alpha16 256x256 76e704e753d6f086",
    "rgb8 17x9 6139fdcdb562cacd",
    "rgb8-gamma 17x9 6139fdcdb562cacd",
    "rgb8-trns 17x9 6139fdcdb562cacd",
    "rgb16 256x256 d732d4507cb65a71",
    "rgba8 13x10 b04a9410052bfb18",
    "rgba16 256x256 d732d4507cb65a71",
    "palette1 21x5 b0120f22255cf028",
    "palette2 21x5 f2d9db1ce50d1ec9",
    "palette4 21x5 c1c30379c0d332b3",
    "palette8 21x5 ce2d8ed4d3b4e120",
    "palette8-trns 21x5 ce2d8ed4d3b4e120",
];
const TEXTURE_REFUSALS: &[&str] = &[
    "empty error: not a PNG or JPEG image (unknown format)",
    "text error: not a PNG or JPEG image (unknown format)",
    "gif error: Gif images are not supported (only PNG and JPEG)",
    "webp error: WebP images are not supported (only PNG and JPEG)",
    "tiff error: Tiff images are not supported (only PNG and JPEG)",
    "bmp error: Bmp images are not supported (only PNG and JPEG)",
    "hdr error: Hdr images are not supported (only PNG and JPEG)",
    "exr error: OpenExr images are not supported (only PNG and JPEG)",
    "avif error: Avif images are not supported (only PNG and JPEG)",
    "qoi error: Qoi images are not supported (only PNG and JPEG)",
    "pnm error: Pnm images are not supported (only PNG and JPEG)",
    "ico error: Ico images are not supported (only PNG and JPEG)",
    "dds error: Dds images are not supported (only PNG and JPEG)",
    "farbfeld error: Farbfeld images are not supported (only PNG and JPEG)",
    "png-truncated error: cannot decode the Png image: unexpected end of file",
    "png-signature-only error: cannot decode the Png image: unexpected end of file",
    "png-bad-crc error: cannot decode the Png image: Format error decoding Png: CRC error: expected 0xa48a505b have 0x5b8a505b while decoding ChunkType { type: IHDR, critical: true, private: false, reserved: false, safecopy: false } chunk.",
    "png-bad-idat error: cannot decode the Png image: Format error decoding Png: CRC error: expected 0x54a0a7cc have 0xa873585c while decoding ChunkType { type: IDAT, critical: true, private: false, reserved: false, safecopy: false } chunk.",
    "png-zero-width error: cannot decode the Png image: Format error decoding Png: Invalid image dimensions",
    "png-bad-depth error: cannot decode the Png image: Format error decoding Png: Invalid color/depth combination in header: Rgb/Four",
    "png-huge-no-idat error: cannot decode the Png image: Format error decoding Png: IDAT or fdAT chunk is missing.",
    "png-huge error: cannot decode the Png image: Memory limit exceeded",
    "png-huge-16bit-grey error: cannot decode the Png image: Memory limit exceeded",
    "png-just-over-limit error: cannot decode the Png image: Memory limit exceeded",
    "png-at-limit error: cannot decode the Png image: Format error decoding Png: IDAT or fDAT chunk does not have enough data for image.",
    "jpeg-truncated error: cannot decode the Jpeg image: Format error decoding Jpeg: I/O errors Not enough bytes, expected 162 but found 154\n",
    "jpeg-soi-only error: cannot decode the Jpeg image: Format error decoding Jpeg: I/O errors Not enough bytes, expected 1 but found 0\n",
    "jpeg-zero-width error: cannot decode the Jpeg image: Format error decoding Jpeg: Image width or height is set to zero, cannot continue",
    "jpeg-huge error: cannot decode the Jpeg image: Memory limit exceeded",
    "jpeg-just-over-limit error: cannot decode the Jpeg image: Memory limit exceeded",
];
const REFERENCE_REFUSALS: &[&str] = &[
    "png-truncated error: not a valid PNG image: unexpected end of file",
    "png-signature-only error: not a valid PNG image: unexpected end of file",
    "png-bad-crc error: not a valid PNG image: Format error decoding Png: CRC error: expected 0xa48a505b have 0x5b8a505b while decoding ChunkType { type: IHDR, critical: true, private: false, reserved: false, safecopy: false } chunk.",
    "png-bad-idat error: not a valid PNG image: Format error decoding Png: CRC error: expected 0x54a0a7cc have 0xa873585c while decoding ChunkType { type: IDAT, critical: true, private: false, reserved: false, safecopy: false } chunk.",
    "png-zero-width error: not a valid PNG image: Format error decoding Png: Invalid image dimensions",
    "png-bad-depth error: not a valid PNG image: Format error decoding Png: Invalid color/depth combination in header: Rgb/Four",
    "png-huge-no-idat error: not a valid PNG image: Format error decoding Png: IDAT or fdAT chunk is missing.",
    "png-huge error: not a valid PNG image: Memory limit exceeded",
    "png-huge-16bit-grey error: not a valid PNG image: Memory limit exceeded",
    "png-just-over-limit error: not a valid PNG image: Memory limit exceeded",
    "png-at-limit error: not a valid PNG image: Format error decoding Png: IDAT or fDAT chunk does not have enough data for image.",
];
