//! Mitsuba 3 textures: `bitmap` (PNG and JPEG become caustic image textures; EXR, HDR and
//! PFM, which caustic's textures do not hold, their mean) and `checkerboard` (its mean,
//! warned). Mitsuba 3 docs, `bitmap`: `filename`, `raw` (no sRGB decoding, default false),
//! `wrap_mode` (repeat, mirror, clamp; default repeat), `filter_type` (bilinear, nearest).

use std::path::Path;
use std::sync::Arc;

use super::props::{Ctx, Plugin, Value};
use super::xml::Node;
use crate::image_io::read_image;
use crate::texture::{ImageData, Texture, Wrap};
use crate::{Color, Error, Result};

/// A texture as caustic can use it.
pub enum Tex {
    /// An image texture.
    Image(Arc<Texture>),
    /// A constant that stands for it.
    Mean(Color),
}

/// Maps the `<texture>` element `node`. As in Mitsuba, only `raw` decides whether 8-bit
/// images are sRGB-decoded, whatever the texture is used for.
pub fn map(ctx: &Ctx, node: &Node) -> Result<Tex> {
    let p = Plugin::new(ctx, node)?;
    let tex = match p.ty {
        "bitmap" => bitmap(ctx, &p)?,
        "checkerboard" => {
            let c0 = constant(&p, "color0", 0.4)?;
            let c1 = constant(&p, "color1", 0.2)?;
            let mean = (c0 + c1) * 0.5;
            p.warn(format!(
                "caustic has no procedural textures: the checkerboard is replaced by its mean \
                 {:?}",
                mean.to_array()
            ));
            Tex::Mean(mean)
        }
        other => {
            p.warn(format!(
                "the texture type \"{other}\" is not supported; grey 0.5 used"
            ));
            return Ok(Tex::Mean(Color::splat(0.5)));
        }
    };
    p.finish();
    Ok(tex)
}

/// The mean of a texture, for properties caustic takes as constants.
pub fn mean(ctx: &Ctx, node: &Node) -> Result<Color> {
    Ok(match map(ctx, node)? {
        Tex::Mean(c) => c,
        Tex::Image(t) => {
            let a = t.average();
            Color::new(a.x, a.y, a.z)
        }
    })
}

fn constant(p: &Plugin, name: &str, default: f32) -> Result<Color> {
    Ok(match p.color(name)? {
        Some(Value::Const(c)) => c,
        Some(Value::Texture(_)) => {
            p.warn(format!(
                "a texture for `{name}` is not supported; {default} used"
            ));
            Color::splat(default)
        }
        None => Color::splat(default),
    })
}

fn bitmap(ctx: &Ctx, p: &Plugin) -> Result<Tex> {
    let Some(filename) = p.string("filename")? else {
        return Err(ctx.error(p.node.loc, "<texture type=\"bitmap\"> needs a `filename`"));
    };
    let raw = p.bool_or("raw", false)?;
    let wrap = match p.string("wrap_mode")?.unwrap_or("repeat") {
        "repeat" => Wrap::Repeat,
        "mirror" => Wrap::MirroredRepeat,
        "clamp" => Wrap::ClampToEdge,
        other => {
            p.warn(format!("unknown wrap_mode \"{other}\"; repeat used"));
            Wrap::Repeat
        }
    };
    if p.string("filter_type")? == Some("nearest") {
        p.warn("nearest-neighbour lookups are not supported; bilinear used");
    }
    let path = p.path(filename);
    let ext = Path::new(filename)
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let loc = p.node.loc;
    if matches!(ext.as_str(), "exr" | "hdr" | "pfm") {
        let (w, h, rgb) = read_image(&path).map_err(|e| located(ctx, loc, e))?;
        let n = (w as usize * h as usize).max(1);
        let mut sum = [0.0f64; 3];
        for px in rgb.chunks_exact(3) {
            for c in 0..3 {
                sum[c] += px[c] as f64;
            }
        }
        let mean = Color::new(
            (sum[0] / n as f64) as f32,
            (sum[1] / n as f64) as f32,
            (sum[2] / n as f64) as f32,
        );
        p.warn(format!(
            "caustic's textures are 8-bit: the {ext} image is replaced by its mean {:?}",
            mean.to_array()
        ));
        return Ok(Tex::Mean(mean));
    }
    let image = ImageData::load(&path).map_err(|e| {
        let msg = format!("cannot read the bitmap \"{}\": {e}", path.display());
        ctx.error(p.node.attr_loc("type"), msg)
    })?;
    Ok(Tex::Image(Arc::new(Texture::new(
        Arc::new(image),
        !raw,
        [wrap; 2],
    ))))
}

/// An error from reading a file named at `loc`, with the location of the scene element.
pub fn located(ctx: &Ctx, loc: super::xml::Loc, e: Error) -> Error {
    match e {
        Error::Input(d) => ctx.error(loc, d.to_string()),
        other => other,
    }
}
