//! Image textures: decoded once (PNG or JPEG) into 8-bit RGBA texels shared through
//! [`Arc`], looked up with bilinear filtering in linear colour.
//!
//! Texture coordinates follow glTF: (0, 0) is the top-left corner of the image (its first
//! row), u grows to the right and v downwards; texel (i, j) covers
//! [i/w, (i+1)/w] x [j/h, (j+1)/h] and its centre is at ((i + 0.5)/w, (j + 0.5)/h). OBJ
//! texture coordinates (v up) are flipped when they are read. Colour textures are stored as
//! sRGB and decoded to linear on lookup (filtering happens after decoding); data textures
//! (coverage masks, metallic-roughness) are linear.

use crate::Color;
use glam::{Vec2, Vec4};
use std::fmt;
use std::path::Path;
use std::sync::{Arc, LazyLock};

mod normal_map;
mod transform;
pub use normal_map::{BumpMap, NormalMap, ShadingMap};
pub use transform::UvTransform;

/// What happens outside [0, 1] along one texture axis (the glTF sampler wrap modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// The image tiles the plane (glTF's default, OBJ's default).
    #[default]
    Repeat,
    /// The image tiles the plane, every other copy mirrored.
    MirroredRepeat,
    /// Coordinates are clamped to the edge texels.
    ClampToEdge,
}

impl Wrap {
    /// The texel index of integer coordinate `i` along an axis of `n` texels.
    #[inline]
    fn index(self, i: i64, n: i64) -> usize {
        let k = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m >= n { 2 * n - 1 - m } else { m }
            }
            Wrap::ClampToEdge => i.clamp(0, n - 1),
        };
        k as usize
    }
}

/// Decoded pixels, shared by every [`Texture`] that uses the same image.
#[derive(Clone, PartialEq)]
pub struct ImageData {
    /// Where the image came from, for messages.
    pub name: String,
    /// Width in texels (> 0).
    pub width: u32,
    /// Height in texels (> 0).
    pub height: u32,
    /// Row-major texels, top row first, RGBA, 8 bits per channel.
    pub texels: Vec<[u8; 4]>,
    /// True if the source image had an alpha channel.
    pub has_alpha: bool,
}

impl fmt::Debug for ImageData {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "ImageData({:?}, {}x{}{})",
            self.name,
            self.width,
            self.height,
            if self.has_alpha { ", alpha" } else { "" }
        )
    }
}

impl ImageData {
    /// Pixels given in code: `texels.len()` must be `width * height` (both > 0).
    pub fn from_rgba8(
        name: impl Into<String>,
        width: u32,
        height: u32,
        texels: Vec<[u8; 4]>,
    ) -> Option<Self> {
        (width > 0 && height > 0 && texels.len() == width as usize * height as usize).then(|| {
            ImageData {
                name: name.into(),
                width,
                height,
                texels,
                has_alpha: true,
            }
        })
    }

    /// Decodes a PNG or JPEG image (the format is told by its first bytes). The error says
    /// why in words, for a diagnostic.
    ///
    /// Greyscale is repeated into red, green and blue, 16-bit samples are rounded to 8 bits
    /// and images without alpha are opaque; an image whose decoded samples would take more
    /// than 512 MiB is refused before they are allocated.
    pub fn decode(bytes: &[u8], name: impl Into<String>) -> Result<Self, String> {
        use crate::image_io::decode;
        let format = decode::format_name(bytes)
            .ok_or_else(|| "not a PNG or JPEG image (unknown format)".to_string())?;
        let img = match format {
            "Png" => decode::decode_png(std::io::Cursor::new(bytes)),
            "Jpeg" => decode::decode_jpeg(bytes),
            _ => {
                return Err(format!(
                    "{format} images are not supported (only PNG and JPEG)"
                ));
            }
        }
        .map_err(|e| format!("cannot decode the {format} image: {e}"))?;
        if img.width == 0 || img.height == 0 {
            return Err("the image is empty (0 pixels)".into());
        }
        Ok(ImageData {
            name: name.into(),
            width: img.width,
            height: img.height,
            texels: img.to_rgba8(),
            has_alpha: img.layout.has_alpha(),
        })
    }

    /// Reads and decodes an image file.
    pub fn load(path: &Path) -> Result<Self, String> {
        // Regular files only: a device such as /dev/zero would be read until memory ran out.
        let bytes =
            crate::files::read_input_file(path).map_err(|e| format!("cannot read it: {e}"))?;
        Self::decode(&bytes, path.display().to_string())
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.texels.len() * 4 + self.name.len() + std::mem::size_of::<Self>()
    }
}

/// Lookup tables from 8-bit values to linear floats.
static SRGB_TO_LINEAR: LazyLock<[f32; 256]> = LazyLock::new(|| {
    std::array::from_fn(|i| {
        let c = i as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    })
});
static UNORM_TO_LINEAR: LazyLock<[f32; 256]> =
    LazyLock::new(|| std::array::from_fn(|i| i as f32 / 255.0));

/// An image as a texture: how its values are decoded and how it wraps.
#[derive(Clone)]
pub struct Texture {
    /// The pixels (shared).
    pub image: Arc<ImageData>,
    /// True for colour data stored with the sRGB transfer curve (base colour, emission).
    pub srgb: bool,
    /// Wrap modes along u and v.
    pub wrap: [Wrap; 2],
    /// Applied to the texture coordinates before the lookup (glTF's
    /// `KHR_texture_transform`); `None` reads them as they are.
    pub transform: Option<UvTransform>,
    lut: &'static [f32; 256],
}

impl PartialEq for Texture {
    fn eq(&self, other: &Self) -> bool {
        self.srgb == other.srgb
            && self.wrap == other.wrap
            && self.transform == other.transform
            && self.image == other.image
    }
}

impl fmt::Debug for Texture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("Texture");
        d.field("image", &self.image)
            .field("srgb", &self.srgb)
            .field("wrap", &self.wrap);
        // Only when set, so that scenes without transforms hash as before.
        if let Some(t) = &self.transform {
            d.field("transform", t);
        }
        d.finish()
    }
}

impl Texture {
    /// A texture over `image`: `srgb` for colour, linear otherwise.
    pub fn new(image: Arc<ImageData>, srgb: bool, wrap: [Wrap; 2]) -> Self {
        let lut = if srgb {
            &*SRGB_TO_LINEAR
        } else {
            &*UNORM_TO_LINEAR
        };
        Texture {
            image,
            srgb,
            wrap,
            transform: None,
            lut,
        }
    }

    /// The same texture with its coordinates transformed by `transform` first (an
    /// identity transform is left out).
    pub fn with_transform(mut self, transform: UvTransform) -> Self {
        self.transform = (!transform.is_identity()).then_some(transform);
        self
    }

    /// One texel, decoded: linear RGB and alpha.
    #[inline]
    pub fn texel(&self, x: usize, y: usize) -> Vec4 {
        let t = self.image.texels[y * self.image.width as usize + x];
        Vec4::new(
            self.lut[t[0] as usize],
            self.lut[t[1] as usize],
            self.lut[t[2] as usize],
            t[3] as f32 * (1.0 / 255.0),
        )
    }

    /// The bilinearly filtered value at `uv` (linear RGB and alpha). Non-finite
    /// coordinates read as 0.
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Vec4 {
        let uv = match &self.transform {
            Some(t) => t.apply(uv),
            None => uv,
        };
        let (w, h) = (self.image.width as i64, self.image.height as i64);
        let fix = |c: f32| {
            if c.is_finite() {
                c.clamp(-1e7, 1e7)
            } else {
                0.0
            }
        };
        let x = fix(uv.x) * w as f32 - 0.5;
        let y = fix(uv.y) * h as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let [wu, wv] = self.wrap;
        let (xa, xb) = (wu.index(xi, w), wu.index(xi + 1, w));
        let (ya, yb) = (wv.index(yi, h), wv.index(yi + 1, h));
        let top = self.texel(xa, ya) * (1.0 - fx) + self.texel(xb, ya) * fx;
        let bottom = self.texel(xa, yb) * (1.0 - fx) + self.texel(xb, yb) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The colour at `uv` (linear RGB).
    #[inline]
    pub fn color(&self, uv: Vec2) -> Color {
        Color::from(self.sample(uv).truncate().to_array())
    }

    /// The mean of every texel, decoded (linear RGB and alpha).
    pub fn average(&self) -> Vec4 {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let mut sum = glam::DVec4::ZERO;
        for y in 0..h {
            for x in 0..w {
                sum += self.texel(x, y).as_dvec4();
            }
        }
        (sum / (w * h) as f64).as_vec4()
    }
}

/// An alpha-mask cut-out: where the coverage is below `cutoff` the surface is not there
/// (rays pass through it).
#[derive(Debug, Clone, PartialEq)]
pub struct AlphaMask {
    /// Coverage texture (optional); its channel `channel` multiplies `factor`.
    pub texture: Option<Arc<Texture>>,
    /// Which channel of `texture` is the coverage: 0 red ... 3 alpha.
    pub channel: usize,
    /// Constant coverage factor.
    pub factor: f32,
    /// Coverage below this is a hole.
    pub cutoff: f32,
}

impl AlphaMask {
    /// The coverage at `uv`.
    #[inline]
    pub fn coverage(&self, uv: Vec2) -> f32 {
        match &self.texture {
            Some(t) => self.factor * t.sample(uv)[self.channel.min(3)],
            None => self.factor,
        }
    }

    /// True if the surface is there at `uv`.
    #[inline]
    pub fn opaque_at(&self, uv: Vec2) -> bool {
        self.coverage(uv) >= self.cutoff
    }
}

/// The spatially varying parts of a material. Everything is optional; a material without
/// textures pays nothing for them at render time.
#[derive(Clone, PartialEq, Default)]
pub struct MaterialTextures {
    /// Multiplies the reflectance (diffuse albedo, plastic `kd`, mirror and glossy tint) per
    /// channel. Glass is not tinted.
    pub base_color: Option<Arc<Texture>>,
    /// Multiplies the material's emission per channel.
    pub emission: Option<Arc<Texture>>,
    /// Alpha-mask cut-out.
    pub alpha: Option<AlphaMask>,
    /// A normal map or bump map tilting the shading normal.
    pub shading: Option<ShadingMap>,
}

/// The derived form, but with `shading` only when set, so that scenes without normal or
/// bump maps hash as before they existed.
impl fmt::Debug for MaterialTextures {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut d = f.debug_struct("MaterialTextures");
        d.field("base_color", &self.base_color)
            .field("emission", &self.emission)
            .field("alpha", &self.alpha);
        if let Some(s) = &self.shading {
            d.field("shading", s);
        }
        d.finish()
    }
}

impl MaterialTextures {
    /// True if nothing is textured.
    pub fn is_empty(&self) -> bool {
        self.base_color.is_none()
            && self.emission.is_none()
            && self.alpha.is_none()
            && self.shading.is_none()
    }

    /// The distinct images the textures use, for memory accounting.
    pub fn images(&self) -> impl Iterator<Item = &Arc<ImageData>> {
        let mask = self.alpha.as_ref().and_then(|a| a.texture.as_ref());
        let shading = self.shading.as_ref().map(ShadingMap::texture);
        [
            self.base_color.as_ref(),
            self.emission.as_ref(),
            mask,
            shading,
        ]
        .into_iter()
        .flatten()
        .map(|t| &t.image)
    }
}
