//! Drawing for the comparison's pictures: text in a real font, anti-aliased lines and
//! discs on an 8-bit sRGB raster ([`Canvas`]), and the same primitives as SVG elements
//! ([`Svg`]), behind one [`Painter`] trait so that the plot is laid out once for both.
//!
//! The font is DejaVu Sans 2.37 (from Debian's `fonts-dejavu-core` package, file
//! `DejaVuSans.ttf`), embedded in the binary; its licence (Bitstream Vera, with the DejaVu
//! changes in the public domain) is `assets/fonts/LICENSE-DejaVu.txt`.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use image::RgbImage;
use std::fmt::Write;
use std::sync::LazyLock;

/// An 8-bit sRGB colour.
pub type Rgb = [u8; 3];

/// Black.
pub const BLACK: Rgb = [0, 0, 0];
/// White.
pub const WHITE: Rgb = [255, 255, 255];
/// The grey of secondary text and axes.
pub const GREY: Rgb = [90, 90, 90];

/// The name SVG files give the font (with fallbacks where DejaVu Sans is not installed).
pub const SVG_FONT_FAMILY: &str = "DejaVu Sans, Verdana, Arial, sans-serif";

static FONT: LazyLock<FontRef<'static>> = LazyLock::new(|| {
    FontRef::try_from_slice(include_bytes!("../../assets/fonts/DejaVuSans.ttf"))
        .expect("the embedded font parses")
});

/// Horizontal placement of text relative to its anchor point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The text starts at the point.
    Start,
    /// The text is centred on the point.
    Middle,
    /// The text ends at the point.
    End,
}

/// Width in pixels of `text` set at `size` pixels (the font's ascent to descent).
pub fn text_width(size: f32, text: &str) -> f32 {
    let font = FONT.as_scaled(PxScale::from(size));
    let mut width = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            width += font.kern(p, id);
        }
        width += font.h_advance(id);
        prev = Some(id);
    }
    width
}

/// Coverage of `text` at `size` pixels: `(width, height, alpha)` with the baseline at row
/// `ascent` (returned last), row-major.
fn text_mask(size: f32, text: &str) -> (usize, usize, Vec<f32>, f32) {
    let scale = PxScale::from(size);
    let font = FONT.as_scaled(scale);
    let ascent = font.ascent().ceil();
    let width = text_width(size, text).ceil() as usize + 2;
    let height = (font.ascent() - font.descent()).ceil() as usize + 2;
    let mut mask = vec![0.0f32; width * height];
    let mut caret = 1.0;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            caret += font.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, point(caret, ascent));
        caret += font.h_advance(id);
        prev = Some(id);
        if let Some(outline) = FONT.outline_glyph(glyph) {
            let b = outline.px_bounds();
            outline.draw(|x, y, coverage| {
                let (px, py) = (b.min.x as i64 + x as i64, b.min.y as i64 + y as i64);
                if px >= 0 && py >= 0 && (px as usize) < width && (py as usize) < height {
                    let a = &mut mask[py as usize * width + px as usize];
                    *a = (*a + coverage).min(1.0);
                }
            });
        }
    }
    (width, height, mask, ascent)
}

/// What the plot draws with; coordinates are pixels, `y` down, in `f32`.
pub trait Painter {
    /// A polyline of `width` pixels.
    fn polyline(&mut self, points: &[(f32, f32)], width: f32, color: Rgb);
    /// A filled disc.
    fn disc(&mut self, center: (f32, f32), radius: f32, color: Rgb);
    /// A filled rectangle.
    fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Rgb);
    /// Text with its baseline at `pos.1`, placed horizontally by `anchor`.
    fn text(&mut self, pos: (f32, f32), size: f32, anchor: Anchor, color: Rgb, text: &str);
    /// Text turned 90 degrees counter-clockwise (reading upwards), centred on `pos.1`,
    /// with its baseline at `pos.0`.
    fn text_up(&mut self, pos: (f32, f32), size: f32, color: Rgb, text: &str);
}

/// An 8-bit sRGB raster that text and shapes are blended onto.
pub struct Canvas {
    /// The pixels.
    pub image: RgbImage,
}

impl Canvas {
    /// A `width` x `height` canvas filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        Canvas {
            image: RgbImage::from_pixel(width, height, image::Rgb(background)),
        }
    }

    /// Blends `color` over pixel `(x, y)` with opacity `alpha`; outside pixels are ignored.
    pub fn blend(&mut self, x: i64, y: i64, color: Rgb, alpha: f32) {
        if x < 0 || y < 0 || x >= self.image.width() as i64 || y >= self.image.height() as i64 {
            return;
        }
        let alpha = alpha.clamp(0.0, 1.0);
        let p = self.image.get_pixel_mut(x as u32, y as u32);
        for (dst, src) in p.0.iter_mut().zip(color) {
            *dst = (f32::from(*dst) * (1.0 - alpha) + f32::from(src) * alpha).round() as u8;
        }
    }

    /// Copies `src` with its top-left corner at `(x, y)`.
    pub fn blit(&mut self, src: &RgbImage, x: u32, y: u32) {
        for (sx, sy, p) in src.enumerate_pixels() {
            if x + sx < self.image.width() && y + sy < self.image.height() {
                self.image.put_pixel(x + sx, y + sy, *p);
            }
        }
    }

    /// A one-pixel rectangle outline around `x..x + w` by `y..y + h` (drawn just inside).
    pub fn outline(&mut self, x: u32, y: u32, w: u32, h: u32, color: Rgb) {
        if w == 0 || h == 0 {
            return;
        }
        let (x, y, w, h) = (x as i64, y as i64, w as i64, h as i64);
        for i in 0..w {
            self.blend(x + i, y, color, 1.0);
            self.blend(x + i, y + h - 1, color, 1.0);
        }
        for j in 0..h {
            self.blend(x, y + j, color, 1.0);
            self.blend(x + w - 1, y + j, color, 1.0);
        }
    }

    fn blit_mask(&mut self, x0: i64, y0: i64, w: usize, mask: &[f32], color: Rgb, up: bool) {
        let h = mask.len() / w.max(1);
        for row in 0..h {
            for col in 0..w {
                let a = mask[row * w + col];
                if a > 0.0 {
                    // Turned up: the mask's column becomes the row from the bottom.
                    let (dx, dy) = if up {
                        (row as i64, (w - 1 - col) as i64)
                    } else {
                        (col as i64, row as i64)
                    };
                    self.blend(x0 + dx, y0 + dy, color, a);
                }
            }
        }
    }
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: (f32, f32), a: (f32, f32), b: (f32, f32)) -> f32 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (cx, cy) = (a.0 + t * dx - p.0, a.1 + t * dy - p.1);
    (cx * cx + cy * cy).sqrt()
}

impl Painter for Canvas {
    fn polyline(&mut self, points: &[(f32, f32)], width: f32, color: Rgb) {
        if points.is_empty() {
            return;
        }
        let half = width / 2.0;
        let pad = half + 1.0;
        let min_x = points.iter().map(|p| p.0).fold(f32::INFINITY, f32::min) - pad;
        let max_x = points.iter().map(|p| p.0).fold(f32::NEG_INFINITY, f32::max) + pad;
        let min_y = points.iter().map(|p| p.1).fold(f32::INFINITY, f32::min) - pad;
        let max_y = points.iter().map(|p| p.1).fold(f32::NEG_INFINITY, f32::max) + pad;
        let (x0, x1) = (min_x.floor().max(0.0) as i64, max_x.ceil() as i64);
        let (y0, y1) = (min_y.floor().max(0.0) as i64, max_y.ceil() as i64);
        let x1 = x1.min(self.image.width() as i64 - 1);
        let y1 = y1.min(self.image.height() as i64 - 1);
        // Coverage is the largest over the segments, so that joints are not blended twice.
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = (x as f32 + 0.5, y as f32 + 0.5);
                let d = if points.len() == 1 {
                    segment_distance(p, points[0], points[0])
                } else {
                    points
                        .windows(2)
                        .map(|s| segment_distance(p, s[0], s[1]))
                        .fold(f32::INFINITY, f32::min)
                };
                let coverage = (half + 0.5 - d).clamp(0.0, 1.0);
                if coverage > 0.0 {
                    self.blend(x, y, color, coverage);
                }
            }
        }
    }

    fn disc(&mut self, center: (f32, f32), radius: f32, color: Rgb) {
        self.polyline(&[center], radius * 2.0, color);
    }

    fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Rgb) {
        let (x0, y0) = (x.round() as i64, y.round() as i64);
        let (x1, y1) = ((x + w).round() as i64, (y + h).round() as i64);
        for py in y0..y1 {
            for px in x0..x1 {
                self.blend(px, py, color, 1.0);
            }
        }
    }

    fn text(&mut self, pos: (f32, f32), size: f32, anchor: Anchor, color: Rgb, text: &str) {
        let (w, _, mask, ascent) = text_mask(size, text);
        let shift = match anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => text_width(size, text) / 2.0,
            Anchor::End => text_width(size, text),
        };
        let x0 = (pos.0 - shift - 1.0).round() as i64;
        let y0 = (pos.1 - ascent).round() as i64;
        self.blit_mask(x0, y0, w, &mask, color, false);
    }

    fn text_up(&mut self, pos: (f32, f32), size: f32, color: Rgb, text: &str) {
        let (w, _, mask, ascent) = text_mask(size, text);
        let x0 = (pos.0 - ascent).round() as i64;
        let y0 = (pos.1 - w as f32 / 2.0).round() as i64;
        self.blit_mask(x0, y0, w, &mask, color, true);
    }
}

/// An SVG document being written: real `<text>` elements in [`SVG_FONT_FAMILY`].
pub struct Svg {
    body: String,
    width: u32,
    height: u32,
}

/// `#rrggbb`.
pub fn hex(color: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", color[0], color[1], color[2])
}

/// Escapes `&`, `<`, `>` and `"` for XML and HTML text and attribute values.
pub fn escape_xml(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

impl Svg {
    /// An empty `width` x `height` drawing on a white background.
    pub fn new(width: u32, height: u32) -> Svg {
        let mut svg = Svg {
            body: String::new(),
            width,
            height,
        };
        svg.fill_rect(0.0, 0.0, width as f32, height as f32, WHITE);
        svg
    }

    /// The whole document.
    pub fn finish(self) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
             <svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
             viewBox=\"0 0 {w} {h}\" font-family=\"{SVG_FONT_FAMILY}\">\n{body}</svg>\n",
            w = self.width,
            h = self.height,
            body = self.body
        )
    }
}

impl Painter for Svg {
    fn polyline(&mut self, points: &[(f32, f32)], width: f32, color: Rgb) {
        let mut coords = String::new();
        for (x, y) in points {
            let _ = write!(coords, "{x:.1},{y:.1} ");
        }
        let _ = writeln!(
            self.body,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width}\" \
             stroke-linejoin=\"round\" stroke-linecap=\"round\"/>",
            coords.trim_end(),
            hex(color)
        );
    }

    fn disc(&mut self, center: (f32, f32), radius: f32, color: Rgb) {
        let _ = writeln!(
            self.body,
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{radius}\" fill=\"{}\"/>",
            center.0,
            center.1,
            hex(color)
        );
    }

    fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Rgb) {
        let _ = writeln!(
            self.body,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{h:.1}\" fill=\"{}\"/>",
            hex(color)
        );
    }

    fn text(&mut self, pos: (f32, f32), size: f32, anchor: Anchor, color: Rgb, text: &str) {
        let anchor = match anchor {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        };
        let _ = writeln!(
            self.body,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"{size}\" text-anchor=\"{anchor}\" \
             fill=\"{}\">{}</text>",
            pos.0,
            pos.1,
            hex(color),
            escape_xml(text)
        );
    }

    fn text_up(&mut self, pos: (f32, f32), size: f32, color: Rgb, text: &str) {
        let _ = writeln!(
            self.body,
            "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{size}\" text-anchor=\"middle\" \
             fill=\"{}\" transform=\"rotate(-90 {x:.1} {y:.1})\">{}</text>",
            hex(color),
            escape_xml(text),
            x = pos.0,
            y = pos.1,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_with_the_font() {
        assert!(text_width(14.0, "RMSE") > 20.0);
        assert!(text_width(28.0, "RMSE") > 1.9 * text_width(14.0, "RMSE"));
        let mut c = Canvas::new(80, 30, WHITE);
        c.text((2.0, 20.0), 16.0, Anchor::Start, BLACK, "Hg");
        let dark = c.image.pixels().filter(|p| p.0[0] < 128).count();
        assert!(dark > 20, "{dark} dark pixels");
        // Nothing is drawn left of the anchor or above the ascent.
        assert!((0..30).all(|y| c.image.get_pixel(0, y).0 == WHITE));
    }

    #[test]
    fn svg_text_is_escaped() {
        let mut s = Svg::new(10, 10);
        s.text((0.0, 0.0), 10.0, Anchor::Start, BLACK, "a<b & \"c\"");
        let doc = s.finish();
        assert!(doc.contains(">a&lt;b &amp; &quot;c&quot;</text>"), "{doc}");
    }
}
