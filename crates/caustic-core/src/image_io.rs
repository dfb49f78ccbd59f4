//! Writing and reading images: PNG, OpenEXR, Radiance HDR and PFM.
//!
//! Images are passed around as linear RGB `f32`, row-major, row 0 at the top, three values
//! per pixel, as [`Film::to_rgb_f32`](crate::film::Film::to_rgb_f32) makes them.
//!
//! - **PNG**: 8-bit sRGB. Each value is multiplied by 2^exposure, tone mapped (or not, see
//!   [`ToneMap`]), encoded with the exact sRGB transfer curve, clamped to [0, 1] and rounded
//!   to the nearest of the 256 levels.
//! - **EXR**: linear `f32` R, G, B channels, lossless ZIP compression. With feature
//!   buffers ([`write_image_with_features`]) the same part holds, beside R, G, B, the
//!   layers `albedo` (`albedo.R`, `albedo.G`, `albedo.B`), `normal` (`normal.X`,
//!   `normal.Y`, `normal.Z`) and `depth` (`depth.Z`): OpenEXR's naming convention for
//!   layers ("channel C in layer L is called L.C", OpenEXR documentation, "Layers"), which
//!   Nuke, Blender and OpenImageIO group by, `depth.Z` being Nuke's own depth channel.
//! - **HDR**: Radiance RGBE (8-bit mantissas sharing an exponent, about 1% precision).
//!   Negative values cannot be stored and are written as zero.
//! - **PFM**: linear little-endian `f32`, written by hand; the format stores its rows from
//!   the bottom of the image up, and [`read_image`] turns them back.
//!
//! # Guarantees of [`write_image`]
//!
//! - *No NaN or infinity ever reaches a file*: such a value is written as 0. The film drops
//!   such samples already; this is the last guard for any other source of pixels. The one
//!   exception is `depth.Z`, which is `+inf` where a pixel saw no surface (no depth is the
//!   honest value there; 0 would be a surface at the eye).
//! - *Writes are atomic*: the image goes to a temporary file in the target's directory
//!   (`.NAME.tmp-PID-N`), which is flushed to disk and then renamed over the target. A
//!   viewer or a later run sees either the old file or the complete new one, never a part;
//!   on failure the temporary file is removed and the target is left as it was.

pub(crate) mod decode;
mod rgbe;

use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Seek, Write};
use std::path::Path;
use std::str::FromStr;

use crate::error::{Diagnostic, Error};
use crate::files::atomic_write;
use crate::film::features::FeatureImages;

/// The image file formats caustic reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// 8-bit sRGB PNG (`.png`).
    Png,
    /// OpenEXR, linear `f32` (`.exr`).
    Exr,
    /// Radiance RGBE (`.hdr`).
    Hdr,
    /// Portable float map, linear `f32` (`.pfm`).
    Pfm,
}

impl ImageFormat {
    /// Every format, in the order the error messages list them.
    pub const ALL: [ImageFormat; 4] = [
        ImageFormat::Png,
        ImageFormat::Exr,
        ImageFormat::Hdr,
        ImageFormat::Pfm,
    ];

    /// The file extension of the format, lower case, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Exr => "exr",
            ImageFormat::Hdr => "hdr",
            ImageFormat::Pfm => "pfm",
        }
    }

    /// The format named by an extension (without the dot, any case), if it is one of ours.
    pub fn from_extension(ext: &str) -> Option<ImageFormat> {
        ImageFormat::ALL
            .into_iter()
            .find(|f| ext.eq_ignore_ascii_case(f.extension()))
    }

    /// The format of `path`, told by its extension (case-insensitive).
    ///
    /// # Errors
    ///
    /// [`Error::Input`] (a command-line diagnostic) naming the supported extensions when the
    /// path has none or an unknown one.
    pub fn from_path(path: &Path) -> crate::Result<ImageFormat> {
        let ext = path.extension().and_then(|e| e.to_str());
        if let Some(format) = ext.and_then(ImageFormat::from_extension) {
            return Ok(format);
        }
        let supported = ImageFormat::ALL
            .map(|f| format!(".{}", f.extension()))
            .join(", ");
        let what = match path.extension() {
            Some(e) => format!("unknown image extension `.{}`", e.to_string_lossy()),
            None => "no file extension".to_string(),
        };
        Err(Diagnostic::command_line(format!(
            "cannot tell the image format of `{}`: {what}; supported: {supported}",
            path.display()
        ))
        .into())
    }
}

impl fmt::Display for ImageFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ImageFormat::Png => "PNG",
            ImageFormat::Exr => "OpenEXR",
            ImageFormat::Hdr => "Radiance HDR",
            ImageFormat::Pfm => "PFM",
        })
    }
}

// ---------------------------------------------------------------------------------------
// Tone mapping and the sRGB curve
// ---------------------------------------------------------------------------------------

/// How PNG output compresses linear values above 1 before the sRGB curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ToneMap {
    /// No tone mapping: values are clamped to [0, 1].
    #[default]
    None,
    /// Reinhard, per channel: `x / (1 + x)`.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve, per channel:
    /// `x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)`, clamped to [0, 1].
    Aces,
}

impl ToneMap {
    /// Every tone map, in the order help text lists them.
    pub const ALL: [ToneMap; 3] = [ToneMap::None, ToneMap::Reinhard, ToneMap::Aces];

    /// The name used on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            ToneMap::None => "none",
            ToneMap::Reinhard => "reinhard",
            ToneMap::Aces => "aces",
        }
    }

    /// Applies the curve to one linear, non-negative value. The result is linear and in
    /// [0, 1] for [`Reinhard`](ToneMap::Reinhard) and [`Aces`](ToneMap::Aces); [`None`]
    /// returns its input unchanged (clamping happens at encoding).
    ///
    /// [`None`]: ToneMap::None
    #[inline]
    pub fn apply(self, x: f32) -> f32 {
        match self {
            ToneMap::None => x,
            ToneMap::Reinhard => {
                let x = x.max(0.0);
                if x.is_infinite() { 1.0 } else { x / (1.0 + x) }
            }
            ToneMap::Aces => {
                let x = x.max(0.0);
                if x > 1.0e6 {
                    return 1.0; // the fit tends to 2.51 / 2.43 > 1, clamped anyway
                }
                let y = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14);
                y.clamp(0.0, 1.0)
            }
        }
    }
}

impl fmt::Display for ToneMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ToneMap {
    type Err = String;

    /// Parses `none`, `reinhard` or `aces` (any case).
    fn from_str(s: &str) -> Result<ToneMap, String> {
        ToneMap::ALL
            .into_iter()
            .find(|t| s.eq_ignore_ascii_case(t.name()))
            .ok_or_else(|| {
                let names: Vec<_> = ToneMap::ALL.iter().map(|t| t.name()).collect();
                format!(
                    "unknown tone map `{s}`; expected one of: {}",
                    names.join(", ")
                )
            })
    }
}

/// Settings for PNG output (the other formats store linear values as they are).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PngOptions {
    /// Exposure in stops: values are multiplied by 2^exposure before tone mapping.
    /// Default 0 (unchanged).
    pub exposure: f32,
    /// The tone map applied after exposure. Default [`ToneMap::None`] (clamp).
    pub tonemap: ToneMap,
}

/// The sRGB transfer function (IEC 61966-2-1): linear to encoded, both nominally in [0, 1].
///
/// `12.92 v` up to `v = 0.0031308`, `1.055 v^(1/2.4) - 0.055` above. Values below 0 give 0;
/// values above 1 follow the curve (callers clamp).
#[inline]
pub fn srgb_encode(v: f32) -> f32 {
    if v.is_nan() || v <= 0.0 {
        0.0
    } else if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer function: encoded to linear.
///
/// `v / 12.92` up to `v = 0.04045`, `((v + 0.055) / 1.055)^2.4` above. Values below 0 give 0.
#[inline]
pub fn srgb_decode(v: f32) -> f32 {
    if v.is_nan() || v <= 0.0 {
        0.0
    } else if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// One linear value to an 8-bit sRGB level with the given PNG settings: exposure, tone map,
/// sRGB curve, clamp to [0, 1], round to nearest. NaN gives 0.
#[inline]
pub fn linear_to_srgb8(v: f32, png: &PngOptions) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v };
    let mapped = png.tonemap.apply(v * png.exposure.exp2());
    let encoded = srgb_encode(mapped).clamp(0.0, 1.0);
    (encoded * 255.0).round() as u8
}

/// An 8-bit sRGB level to a linear value in [0, 1].
#[inline]
pub fn srgb8_to_linear(v: u8) -> f32 {
    srgb_decode(f32::from(v) / 255.0)
}

/// A linear RGB image to 8-bit sRGB bytes with the given settings (see [`linear_to_srgb8`]).
pub fn to_srgb8(rgb: &[f32], png: &PngOptions) -> Vec<u8> {
    rgb.iter().map(|&v| linear_to_srgb8(v, png)).collect()
}

// ---------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------

/// Writes a linear RGB image (row-major, row 0 at the top, `width * height * 3` values) to
/// `path`, in the format its extension names. `png` is used only for PNG output.
///
/// NaN and infinite values are written as 0. The write is atomic; see the
/// [module documentation](self).
///
/// # Errors
///
/// - [`Error::Input`] when the extension is not one of `.png`, `.exr`, `.hdr`, `.pfm`;
/// - [`Error::Internal`] when `rgb` does not hold `width * height * 3` values or the image is
///   empty;
/// - [`Error::Output`] when the file cannot be written (missing directory, no permission,
///   disk full, encoder failure); no partial file is left behind.
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[f32],
    png: &PngOptions,
) -> crate::Result<()> {
    let format = ImageFormat::from_path(path)?;
    write_image_as(path, format, width, height, rgb, png)
}

/// [`write_image`] with the format given explicitly instead of taken from the extension.
///
/// # Errors
///
/// As [`write_image`], less the unknown extension.
pub fn write_image_as(
    path: &Path,
    format: ImageFormat,
    width: u32,
    height: u32,
    rgb: &[f32],
    png: &PngOptions,
) -> crate::Result<()> {
    let expected = width as usize * height as usize * 3;
    if width == 0 || height == 0 {
        return Err(Error::Internal(format!(
            "cannot write {}: the image is empty ({width}x{height})",
            path.display()
        )));
    }
    if rgb.len() != expected {
        return Err(Error::Internal(format!(
            "cannot write {}: a {width}x{height} RGB image needs {expected} values, got {}",
            path.display(),
            rgb.len()
        )));
    }
    let clean: Vec<f32> = rgb
        .iter()
        .map(|&v| if v.is_finite() { v } else { 0.0 })
        .collect();
    atomic_write(path, |w| match format {
        ImageFormat::Png => encode_png(w, width, height, &clean, png),
        ImageFormat::Exr => encode_exr(w, width, height, &clean),
        ImageFormat::Hdr => rgbe::encode(w, width, height, &clean),
        ImageFormat::Pfm => encode_pfm(w, width, height, &clean),
    })
}

/// [`write_image`], with the film's feature images (albedo, normal, depth) as extra
/// layers when `path` is an EXR and `features` is given (see the [module
/// documentation](self) for their channel names); other formats take the beauty only.
/// Without features the file is exactly what [`write_image`] writes.
///
/// # Errors
///
/// As [`write_image`]; [`Error::Internal`] when a feature image has the wrong length.
pub fn write_image_with_features(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[f32],
    features: Option<&FeatureImages>,
    png: &PngOptions,
) -> crate::Result<()> {
    let format = ImageFormat::from_path(path)?;
    let Some(features) = features.filter(|_| format == ImageFormat::Exr) else {
        return write_image_as(path, format, width, height, rgb, png);
    };
    let n = width as usize * height as usize;
    if width == 0
        || height == 0
        || rgb.len() != n * 3
        || features.albedo.len() != n * 3
        || features.normal.len() != n * 3
        || features.depth.len() != n
    {
        return Err(Error::Internal(format!(
            "cannot write {}: the beauty or a feature image does not fit {width}x{height}",
            path.display()
        )));
    }
    let finite = |v: &[f32]| -> Vec<f32> {
        v.iter()
            .map(|&x| if x.is_finite() { x } else { 0.0 })
            .collect()
    };
    // +inf marks a pixel without a surface; NaN never does.
    let depth: Vec<f32> = features
        .depth
        .iter()
        .map(|&d| if d.is_nan() { f32::INFINITY } else { d })
        .collect();
    let (rgb, albedo, normal) = (
        finite(rgb),
        finite(&features.albedo),
        finite(&features.normal),
    );
    atomic_write(path, |w| {
        encode_exr_layers(w, width, height, &rgb, &albedo, &normal, &depth)
    })
}

/// The channel names of an EXR with feature buffers, as
/// [`write_image_with_features`] writes them: the beauty, then albedo, normal, depth.
pub const FEATURE_EXR_CHANNELS: [&str; 10] = [
    "R", "G", "B", "albedo.R", "albedo.G", "albedo.B", "normal.X", "normal.Y", "normal.Z",
    "depth.Z",
];

/// Writes 8-bit sRGB pixels (`width * height` triples, row-major, top row first) as a PNG,
/// atomically: for pictures drawn rather than rendered (plots, contact sheets).
///
/// # Errors
///
/// [`Error::Internal`] when `rgb` does not hold `width * height * 3` bytes or the image is
/// empty; [`Error::Output`] when the file cannot be written (no partial file is left).
pub fn write_srgb8_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> crate::Result<()> {
    if width == 0 || height == 0 || rgb.len() != width as usize * height as usize * 3 {
        return Err(Error::Internal(format!(
            "cannot write {}: a {width}x{height} picture with {} bytes",
            path.display(),
            rgb.len()
        )));
    }
    atomic_write(path, |w| encode_srgb8_png(w, width, height, rgb))
}

fn encode_png(
    w: &mut BufWriter<File>,
    width: u32,
    height: u32,
    rgb: &[f32],
    png: &PngOptions,
) -> io::Result<()> {
    encode_srgb8_png(w, width, height, &to_srgb8(rgb, png))
}

fn encode_srgb8_png(
    w: &mut BufWriter<File>,
    width: u32,
    height: u32,
    bytes: &[u8],
) -> io::Result<()> {
    let mut encoder = png::Encoder::new(w, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // Fast deflate with adaptive filtering, set in this order (the compression level also
    // sets a filter): the settings caustic has always written PNGs with, so that a render
    // gives the same bytes.
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::Filter::Adaptive);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(bytes)?;
    Ok(writer.finish()?)
}

fn encode_exr(w: &mut BufWriter<File>, width: u32, height: u32, rgb: &[f32]) -> io::Result<()> {
    use exr::prelude::*;
    let (wu, hu) = (width as usize, height as usize);
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let i = (pos.y() * wu + pos.x()) * 3;
        (rgb[i], rgb[i + 1], rgb[i + 2])
    });
    let mut attributes = LayerAttributes::named("");
    attributes.software_name = Some(Text::from("caustic"));
    let layer = Layer::new((wu, hu), attributes, Encoding::SMALL_LOSSLESS, channels);
    Image::from_layer(layer)
        .write()
        .to_buffered(w)
        .map_err(exr_to_io)
}

/// One part, the beauty and the feature layers as [`FEATURE_EXR_CHANNELS`] names them (the
/// file lists them sorted, as OpenEXR requires), `f32`, the beauty's compression.
fn encode_exr_layers(
    w: &mut BufWriter<File>,
    width: u32,
    height: u32,
    rgb: &[f32],
    albedo: &[f32],
    normal: &[f32],
    depth: &[f32],
) -> io::Result<()> {
    use exr::prelude::*;
    let plane = |v: &[f32], k: usize, stride: usize| -> FlatSamples {
        FlatSamples::F32(v.iter().skip(k).step_by(stride).copied().collect())
    };
    let sources: [(&[f32], usize, usize); 10] = [
        (rgb, 0, 3),
        (rgb, 1, 3),
        (rgb, 2, 3),
        (albedo, 0, 3),
        (albedo, 1, 3),
        (albedo, 2, 3),
        (normal, 0, 3),
        (normal, 1, 3),
        (normal, 2, 3),
        (depth, 0, 1),
    ];
    let list = FEATURE_EXR_CHANNELS
        .iter()
        .zip(sources)
        .map(|(name, (v, k, stride))| AnyChannel::new(*name, plane(v, k, stride)))
        .collect();
    let mut attributes = LayerAttributes::named("");
    attributes.software_name = Some(Text::from("caustic"));
    let size = (width as usize, height as usize);
    let layer = Layer::new(
        size,
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    Image::from_layer(layer)
        .write()
        .to_buffered(w)
        .map_err(exr_to_io)
}

fn exr_to_io(e: exr::error::Error) -> io::Error {
    match e {
        exr::error::Error::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

fn encode_pfm(w: &mut BufWriter<File>, width: u32, height: u32, rgb: &[f32]) -> io::Result<()> {
    write!(w, "PF\n{width} {height}\n-1.0\n")?;
    let row_len = width as usize * 3;
    let mut bytes = Vec::with_capacity(row_len * 4);
    // PFM stores the bottom row first.
    for row in rgb.chunks_exact(row_len).rev() {
        bytes.clear();
        for v in row {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&bytes)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------

/// Reads an image as `(width, height, rgb)`: linear RGB `f32`, row-major, row 0 at the top.
///
/// EXR, PFM and HDR values are returned as stored (linear); PNG levels are decoded from sRGB
/// to linear. Alpha channels are ignored; a greyscale PFM is expanded to RGB.
///
/// # Errors
///
/// [`Error::Input`] when the extension is unknown, the file is missing or unreadable, or it
/// is not a valid image of its format.
pub fn read_image(path: &Path) -> crate::Result<(u32, u32, Vec<f32>)> {
    let format = ImageFormat::from_path(path)?;
    let bad = |message: String| Error::from(Diagnostic::whole_file(path, message));
    let file = File::open(path).map_err(|e| bad(format!("cannot open the image: {e}")))?;
    let reader = BufReader::new(file);
    let invalid = |e: &dyn fmt::Display| bad(format!("not a valid {format} image: {e}"));
    match format {
        ImageFormat::Png => {
            let img = decode::decode_png(reader).map_err(|e| invalid(&e))?;
            let mut data = img.to_rgb_f32();
            for v in &mut data {
                *v = srgb_decode(*v);
            }
            Ok((img.width, img.height, data))
        }
        ImageFormat::Hdr => rgbe::decode(reader).map_err(|e| invalid(&e)),
        ImageFormat::Exr => read_exr(reader).map_err(|e| invalid(&e)),
        ImageFormat::Pfm => read_pfm(reader).map_err(|e| invalid(&e)),
    }
}

fn read_exr(reader: impl Read + Seek + Send) -> Result<(u32, u32, Vec<f32>), String> {
    use exr::prelude::*;
    struct Pixels {
        width: usize,
        data: Vec<f32>,
    }
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |size: Vec2<usize>, _| Pixels {
                width: size.width(),
                data: vec![0.0; size.area() * 3],
            },
            |px: &mut Pixels, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                let i = (pos.y() * px.width + pos.x()) * 3;
                px.data[i..i + 3].copy_from_slice(&[r, g, b]);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
        .map_err(|e| e.to_string())?;
    let size = image.layer_data.size;
    let w = u32::try_from(size.width()).map_err(|_| "the image is too wide".to_string())?;
    let h = u32::try_from(size.height()).map_err(|_| "the image is too tall".to_string())?;
    Ok((w, h, image.layer_data.channel_data.pixels.data))
}

/// Reads the next whitespace-delimited header token of a PFM file.
fn pfm_token(bytes: &[u8], pos: &mut usize) -> Result<String, String> {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && *pos - start < 32 {
        *pos += 1;
    }
    if start == *pos {
        return Err("the header ends early".to_string());
    }
    Ok(String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
}

fn read_pfm(mut reader: impl Read) -> Result<(u32, u32, Vec<f32>), String> {
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes).map_err(|e| e.to_string())?;
    let mut pos = 0;
    let magic = pfm_token(&bytes, &mut pos)?;
    let channels = match magic.as_str() {
        "PF" => 3,
        "Pf" => 1,
        other => {
            return Err(format!(
                "the file starts with `{other}`, not `PF` (colour) or `Pf` (greyscale)"
            ));
        }
    };
    let dim = |s: String, what: &str| -> Result<u32, String> {
        match s.parse::<u32>() {
            Ok(v) if v > 0 => Ok(v),
            _ => Err(format!("the {what} `{s}` is not a positive integer")),
        }
    };
    let width = dim(pfm_token(&bytes, &mut pos)?, "width")?;
    let height = dim(pfm_token(&bytes, &mut pos)?, "height")?;
    let scale_text = pfm_token(&bytes, &mut pos)?;
    let scale: f32 = scale_text
        .parse()
        .ok()
        .filter(|s: &f32| s.is_finite() && *s != 0.0)
        .ok_or_else(|| format!("the scale `{scale_text}` is not a non-zero number"))?;
    // Exactly one whitespace character separates the header from the data.
    if pos >= bytes.len() || !bytes[pos].is_ascii_whitespace() {
        return Err("the header ends early".to_string());
    }
    pos += 1;
    let little_endian = scale < 0.0;

    let row_values = width as usize * channels;
    let needed = (row_values as u64) * u64::from(height) * 4;
    let available = (bytes.len() - pos) as u64;
    if available < needed {
        return Err(format!(
            "a {width}x{height} image needs {needed} bytes of pixels, the file has {available}"
        ));
    }
    let data = &bytes[pos..pos + needed as usize];
    let mut out = vec![0.0f32; width as usize * height as usize * 3];
    let row_bytes = row_values * 4;
    for (stored_row, chunk) in data.chunks_exact(row_bytes).enumerate() {
        // Stored rows run from the bottom of the image up.
        let y = height as usize - 1 - stored_row;
        let dst = &mut out[y * width as usize * 3..(y + 1) * width as usize * 3];
        for (x, px) in chunk.chunks_exact(4 * channels).enumerate() {
            for c in 0..3 {
                let k = if channels == 3 { c } else { 0 };
                let b: [u8; 4] = px[4 * k..4 * k + 4].try_into().expect("4 bytes");
                dst[x * 3 + c] = if little_endian {
                    f32::from_le_bytes(b)
                } else {
                    f32::from_be_bytes(b)
                };
            }
        }
    }
    Ok((width, height, out))
}
