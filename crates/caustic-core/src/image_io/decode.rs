//! PNG and JPEG decoding (with the `png` and `zune-jpeg` crates) into samples, and their
//! conversion to 8-bit RGBA texels or linear-ready `f32` RGB.
//!
//! Every choice here reproduces what caustic's earlier decoder, the `image` crate (0.25),
//! did with these two crates, so that the same files give the same texels and the same
//! refusals: PNGs are expanded (palette to RGB or RGBA, tRNS to an alpha channel, 1-, 2- and
//! 4-bit samples to 8 bits) and 16-bit samples kept; JPEGs keep greyscale and decode every
//! other layout (CMYK, YCCK) to RGB; an image whose samples would take more than
//! [`MAX_DECODED_BYTES`] is refused before anything is allocated; and the error messages
//! read as they did.

use std::io::{BufRead, Seek};

/// The most bytes an image's decoded samples may take (512 MiB): larger images are refused
/// before their pixels are allocated.
pub(crate) const MAX_DECODED_BYTES: u64 = 512 * 1024 * 1024;

/// The message for an image over [`MAX_DECODED_BYTES`].
pub(crate) const MEMORY_LIMIT: &str = "Memory limit exceeded";

/// How the channels of a decoded image are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layout {
    Luma,
    LumaAlpha,
    Rgb,
    Rgba,
}

impl Layout {
    fn channels(self) -> usize {
        match self {
            Layout::Luma => 1,
            Layout::LumaAlpha => 2,
            Layout::Rgb => 3,
            Layout::Rgba => 4,
        }
    }

    /// True if the layout has an alpha channel.
    pub(crate) fn has_alpha(self) -> bool {
        matches!(self, Layout::LumaAlpha | Layout::Rgba)
    }
}

/// Decoded samples, row-major, top row first, `layout.channels()` per pixel.
#[derive(Debug)]
pub(crate) enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
}

/// A decoded image.
#[derive(Debug)]
pub(crate) struct Decoded {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) layout: Layout,
    pub(crate) samples: Samples,
}

/// The decoded size in bytes, refused over [`MAX_DECODED_BYTES`].
fn checked_size(width: u32, height: u32, bytes_per_pixel: usize) -> Result<usize, String> {
    let total = (u64::from(width) * u64::from(height)).saturating_mul(bytes_per_pixel as u64);
    if total > MAX_DECODED_BYTES {
        return Err(MEMORY_LIMIT.into());
    }
    Ok(total as usize)
}

fn png_error(e: png::DecodingError) -> String {
    match e {
        png::DecodingError::IoError(e) => e.to_string(),
        e @ png::DecodingError::Format(_) => format!("Format error decoding Png: {e}"),
        e @ png::DecodingError::Parameter(_) => format!("The parameter is malformed: {e}"),
        png::DecodingError::LimitsExceeded => MEMORY_LIMIT.into(),
    }
}

fn unsupported_png(color: png::ColorType, depth: png::BitDepth) -> String {
    format!("The encoder or decoder for Png does not support the color type `{color:?}{depth:?}`")
}

/// Decodes a PNG image.
pub(crate) fn decode_png(reader: impl BufRead + Seek) -> Result<Decoded, String> {
    let limits = png::Limits {
        bytes: MAX_DECODED_BYTES as usize,
    };
    let mut decoder = png::Decoder::new_with_limits(reader, limits);
    // Text chunks are parsed (and a malformed one refused), as before.
    decoder.set_ignore_text_chunk(false);
    decoder.read_header_info().map_err(png_error)?;
    // EXPAND alone: 16-bit samples stay 16-bit (the default would strip them to 8).
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(png_error)?;
    let (color, depth) = reader.output_color_type();
    let wide = match depth {
        png::BitDepth::Eight => false,
        png::BitDepth::Sixteen => true,
        // EXPAND leaves no palette and no sample below 8 bits; refused should one remain.
        _ => return Err(unsupported_png(color, depth)),
    };
    let layout = match color {
        png::ColorType::Grayscale => Layout::Luma,
        png::ColorType::GrayscaleAlpha => Layout::LumaAlpha,
        png::ColorType::Rgb => Layout::Rgb,
        png::ColorType::Rgba => Layout::Rgba,
        png::ColorType::Indexed => return Err(unsupported_png(color, depth)),
    };
    let (width, height) = reader.info().size();
    let bytes_per_sample = if wide { 2 } else { 1 };
    let size = checked_size(width, height, layout.channels() * bytes_per_sample)?;
    let mut buf = vec![0u8; size];
    reader.next_frame(&mut buf).map_err(png_error)?;
    let samples = if wide {
        Samples::U16(
            buf.chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]]))
                .collect(),
        )
    } else {
        Samples::U8(buf)
    };
    Ok(Decoded {
        width,
        height,
        layout,
        samples,
    })
}

fn jpeg_error(e: zune_jpeg::errors::DecodeErrors) -> String {
    use zune_jpeg::errors::DecodeErrors;
    match e {
        DecodeErrors::Unsupported(scheme) => {
            format!("The decoder for Jpeg does not support the format features {scheme:?}")
        }
        DecodeErrors::LargeDimensions(_) => "Image size exceeds limit".into(),
        e => format!("Format error decoding Jpeg: {e}"),
    }
}

/// Decoder options: lenient with damaged files, no dimension limit but
/// [`MAX_DECODED_BYTES`].
fn jpeg_options() -> zune_core::options::DecoderOptions {
    zune_core::options::DecoderOptions::default()
        .set_strict_mode(false)
        .set_max_width(usize::MAX)
        .set_max_height(usize::MAX)
}

/// Decodes a JPEG image.
pub(crate) fn decode_jpeg(bytes: &[u8]) -> Result<Decoded, String> {
    use zune_core::bytestream::ZCursor;
    use zune_core::colorspace::ColorSpace;
    let mut headers = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), jpeg_options());
    headers.decode_headers().map_err(jpeg_error)?;
    let (width, height) = headers.dimensions().ok_or("the JPEG has no frame header")?;
    // A JPEG frame header holds 16-bit dimensions.
    let (width, height) = (width as u32, height as u32);
    let (space, layout) = match headers.input_colorspace() {
        Some(ColorSpace::Luma) => (ColorSpace::Luma, Layout::Luma),
        Some(ColorSpace::LumaA) => (ColorSpace::LumaA, Layout::LumaAlpha),
        Some(ColorSpace::RGBA) => (ColorSpace::RGBA, Layout::Rgba),
        _ => (ColorSpace::RGB, Layout::Rgb),
    };
    let size = checked_size(width, height, layout.channels())?;
    let mut buf = vec![0u8; size];
    let options = jpeg_options().jpeg_set_out_colorspace(space);
    zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options)
        .decode_into(&mut buf)
        .map_err(jpeg_error)?;
    Ok(Decoded {
        width,
        height,
        layout,
        samples: Samples::U8(buf),
    })
}

// The conversions below are the `image` crate's, step for step: RGB and RGBA samples
// convert one by one (8-bit to 8-bit unchanged, 16-bit to 8-bit by `(v + 128) / 257`, to
// f32 by division by the maximum); greyscale expands to colour through f32 (a sample times
// the reciprocal of its maximum, back to 8 bits by rounding), which can differ from the
// direct formulas in the last bit of an f32.

/// An 8- or 16-bit sample.
trait Sample: Copy {
    const MAX: f32;
    fn to_f32(self) -> f32;
    /// Division by the maximum (same-layout conversion to f32).
    fn to_unit(self) -> f32 {
        (self.to_f32() / Self::MAX).clamp(0.0, 1.0)
    }
    /// Multiplication by the reciprocal of the maximum (greyscale expansion).
    fn expand(self) -> f32 {
        self.to_f32() * (1.0 / Self::MAX)
    }
    /// To 8 bits when the channel layout is kept.
    fn to_u8(self) -> u8;
}

impl Sample for u8 {
    const MAX: f32 = 255.0;
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
    fn to_u8(self) -> u8 {
        self
    }
}

impl Sample for u16 {
    const MAX: f32 = 65535.0;
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
    fn to_u8(self) -> u8 {
        ((u32::from(self) + 128) / 257) as u8
    }
}

/// A value in [0, 1] to 8 bits, rounded (saturating outside).
fn unit_to_u8(v: f32) -> u8 {
    (v * 255.0).round() as u8
}

fn rgba8<T: Sample>(layout: Layout, s: &[T]) -> Vec<[u8; 4]> {
    let n = layout.channels();
    let px = s.chunks_exact(n);
    match layout {
        Layout::Rgba => px.map(|p| [p[0], p[1], p[2], p[3]].map(T::to_u8)).collect(),
        Layout::Rgb => px
            .map(|p| [p[0].to_u8(), p[1].to_u8(), p[2].to_u8(), 255])
            .collect(),
        Layout::Luma | Layout::LumaAlpha => px
            .map(|p| {
                let l = unit_to_u8(p[0].expand());
                let a = if n == 2 {
                    unit_to_u8(p[1].expand())
                } else {
                    255
                };
                [l, l, l, a]
            })
            .collect(),
    }
}

fn rgb_f32<T: Sample>(layout: Layout, s: &[T]) -> Vec<f32> {
    let px = s.chunks_exact(layout.channels());
    match layout {
        Layout::Rgb | Layout::Rgba => px
            .flat_map(|p| [p[0], p[1], p[2]].map(T::to_unit))
            .collect(),
        Layout::Luma | Layout::LumaAlpha => px.flat_map(|p| [p[0].expand(); 3]).collect(),
    }
}

impl Decoded {
    /// The texels as 8-bit RGBA (opaque where the image has no alpha).
    pub(crate) fn to_rgba8(&self) -> Vec<[u8; 4]> {
        match &self.samples {
            Samples::U8(s) => rgba8(self.layout, s),
            Samples::U16(s) => rgba8(self.layout, s),
        }
    }

    /// The pixels as RGB `f32` in [0, 1], as stored (alpha dropped, grey repeated).
    pub(crate) fn to_rgb_f32(&self) -> Vec<f32> {
        match &self.samples {
            Samples::U8(s) => rgb_f32(self.layout, s),
            Samples::U16(s) => rgb_f32(self.layout, s),
        }
    }
}

/// The leading bytes of the image formats that caustic recognises (to name them when it
/// refuses them), in the order they are tested; a mask, where given, selects the bits of
/// the leading bytes that must match.
const SIGNATURES: [(&[u8], &[u8], &str); 22] = [
    (b"\x89PNG\r\n\x1a\n", b"", "Png"),
    (&[0xff, 0xd8, 0xff], b"", "Jpeg"),
    (b"GIF89a", b"", "Gif"),
    (b"GIF87a", b"", "Gif"),
    (b"RIFF\0\0\0\0WEBP", b"\xFF\xFF\xFF\xFF\0\0\0\0", "WebP"),
    (b"MM\x00*", b"", "Tiff"),
    (b"II*\x00", b"", "Tiff"),
    (b"DDS ", b"", "Dds"),
    (b"BM", b"", "Bmp"),
    (&[0, 0, 1, 0], b"", "Ico"),
    (b"#?RADIANCE", b"", "Hdr"),
    (b"\0\0\0\0ftypavif", b"\xFF\xFF\0\0", "Avif"),
    (&[0x76, 0x2f, 0x31, 0x01], b"", "OpenExr"),
    (b"qoif", b"", "Qoi"),
    (b"P1", b"", "Pnm"),
    (b"P2", b"", "Pnm"),
    (b"P3", b"", "Pnm"),
    (b"P4", b"", "Pnm"),
    (b"P5", b"", "Pnm"),
    (b"P6", b"", "Pnm"),
    (b"P7", b"", "Pnm"),
    (b"farbfeld", b"", "Farbfeld"),
];

/// The name of the image format that `bytes` start with (`Png`, `Jpeg`, `Gif`, ...), if
/// any.
pub(crate) fn format_name(bytes: &[u8]) -> Option<&'static str> {
    SIGNATURES.iter().find_map(|&(signature, mask, name)| {
        let matches = if mask.is_empty() {
            bytes.starts_with(signature)
        } else {
            bytes.len() >= signature.len()
                && bytes
                    .iter()
                    .zip(signature)
                    .zip(mask.iter().chain(std::iter::repeat(&0xff)))
                    .all(|((&b, &s), &m)| b & m == s)
        };
        matches.then_some(name)
    })
}
