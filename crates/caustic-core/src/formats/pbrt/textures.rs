//! pbrt-v4 `Texture` directives: `imagemap` (PNG and JPEG become caustic image textures;
//! EXR, HDR and PFM their mean), `constant`, `scale`, and `checkerboard` and `mix` as
//! their means (caustic has no procedural textures). Others are grey 0.5, warned.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use super::params::{ColorValue, Params, Reader};
use super::tokens::Loc;
use crate::image_io::read_image;
use crate::texture::{ImageData, Texture, Wrap};
use crate::{Color, Result};

/// A named texture once read.
#[derive(Debug, Clone)]
pub enum Tex {
    /// An image times a constant.
    Image(Arc<Texture>, Color),
    /// A constant (or what stands for a texture caustic cannot evaluate).
    Const(Color),
}

/// The textures declared so far, by name.
pub type Textures = HashMap<String, Tex>;

/// A colour or float parameter that may name a texture: a constant, or an image times a
/// constant. `default` when absent. An unknown texture name is an error.
pub fn lookup(
    r: &mut Reader,
    params: &Params,
    name: &str,
    default: Color,
    illuminant: bool,
    textures: &Textures,
) -> Result<Tex> {
    match params.color(r, name, illuminant)? {
        None => Ok(Tex::Const(default)),
        Some(ColorValue::Const(c)) => Ok(Tex::Const(c)),
        Some(ColorValue::Texture(t)) => named(r, params.loc_of(name), &t, textures),
    }
}

/// The texture called `name`, referred to at `loc`.
pub fn named(r: &Reader, loc: Loc, name: &str, textures: &Textures) -> Result<Tex> {
    textures.get(name).cloned().ok_or_else(|| {
        r.error(
            loc,
            format!("no texture named \"{name}\" is declared before this"),
        )
    })
}

/// The mean of a texture, for parameters caustic takes as constants.
pub fn mean(t: &Tex) -> Color {
    match t {
        Tex::Const(c) => *c,
        Tex::Image(t, s) => {
            let a = t.average();
            Color::new(a.x, a.y, a.z) * *s
        }
    }
}

/// The texture of a `Texture "name" "type" "class" ...` directive.
pub fn map_texture(
    r: &mut Reader,
    class: &str,
    params: &Params,
    dir: &Path,
    textures: &Textures,
) -> Result<Tex> {
    let tex = match class {
        "imagemap" => imagemap(r, params, dir)?,
        "constant" => lookup(r, params, "value", Color::ONE, false, textures)?,
        "scale" => {
            let a = lookup(r, params, "tex", Color::ONE, false, textures)?;
            let b = lookup(r, params, "scale", Color::ONE, false, textures)?;
            match (a, b) {
                (Tex::Image(t, s), Tex::Const(c)) | (Tex::Const(c), Tex::Image(t, s)) => {
                    Tex::Image(t, s * c)
                }
                (a, b) => {
                    let m = mean(&a) * mean(&b);
                    if matches!(a, Tex::Image(..)) {
                        r.warn(
                            params.loc,
                            "a product of two image textures is read as the product of their means",
                        );
                    }
                    Tex::Const(m)
                }
            }
        }
        "checkerboard" | "mix" => {
            let (d1, d2) = if class == "checkerboard" {
                (Color::ONE, Color::ZERO)
            } else {
                (Color::ZERO, Color::ONE)
            };
            let a = mean(&lookup(r, params, "tex1", d1, false, textures)?);
            let b = mean(&lookup(r, params, "tex2", d2, false, textures)?);
            let amount = if class == "mix" {
                match params.float_or_texture(r, "amount")? {
                    Some(ColorValue::Const(c)) => c.r(),
                    Some(ColorValue::Texture(t)) => {
                        mean(&named(r, params.loc_of("amount"), &t, textures)?).r()
                    }
                    None => 0.5,
                }
            } else {
                0.5
            };
            let m = a * (1.0 - amount) + b * amount;
            r.warn(
                params.loc,
                format!(
                    "caustic has no procedural textures: the {class} texture is replaced by its \
                     mean {:?}",
                    m.to_array()
                ),
            );
            Tex::Const(m)
        }
        other => {
            r.warn(
                params.loc,
                format!("the texture class \"{other}\" is not supported; grey 0.5 used"),
            );
            return Ok(Tex::Const(Color::splat(0.5)));
        }
    };
    params.finish(r, &format!("Texture \"{class}\""));
    Ok(tex)
}

fn imagemap(r: &mut Reader, params: &Params, dir: &Path) -> Result<Tex> {
    let Some(filename) = params.string(r, "filename")? else {
        return Err(r.error(
            params.loc,
            "an imagemap texture needs a \"string filename\"",
        ));
    };
    let path = dir.join(filename);
    let scale = params.float_or(r, "scale", 1.0)?;
    if params.bool_or(r, "invert", false)? {
        r.warn(
            params.loc_of("invert"),
            "inverted image textures are not supported; read as they are",
        );
    }
    let srgb = match params.string(r, "encoding")? {
        None | Some("sRGB") => true,
        Some("linear") => false,
        Some(other) => {
            r.warn(
                params.loc_of("encoding"),
                format!("the encoding \"{other}\" is not supported; sRGB used"),
            );
            true
        }
    };
    let wrap = match params.string(r, "wrap")? {
        None | Some("repeat") => Wrap::Repeat,
        Some("clamp") => Wrap::ClampToEdge,
        Some(other) => {
            r.warn(
                params.loc_of("wrap"),
                format!("the wrap mode \"{other}\" is not supported; repeat used"),
            );
            Wrap::Repeat
        }
    };
    let _ = params.string(r, "filter")?;
    let _ = params.float(r, "maxanisotropy")?;
    let ext = Path::new(filename)
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let loc = params.loc_of("filename");
    if matches!(ext.as_str(), "exr" | "hdr" | "pfm") {
        let (w, h, rgb) = read_image(&path).map_err(|e| {
            r.error(
                loc,
                format!("cannot read the image \"{}\": {e}", path.display()),
            )
        })?;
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
        ) * scale;
        r.warn(
            loc,
            format!(
                "caustic's textures are 8-bit: the {ext} image is replaced by its mean {:?}",
                mean.to_array()
            ),
        );
        return Ok(Tex::Const(mean));
    }
    let image = ImageData::load(&path).map_err(|e| {
        r.error(
            loc,
            format!("cannot read the image \"{}\": {e}", path.display()),
        )
    })?;
    Ok(Tex::Image(
        Arc::new(Texture::new(Arc::new(image), srgb, [wrap; 2])),
        Color::splat(scale),
    ))
}
