//! Drawing for the comparison's pictures: text in a real font (its outlines, read by
//! ab_glyph), anti-aliased lines and discs on an 8-bit sRGB raster drawn by tiny-skia
//! ([`Canvas`]), and the same primitives as SVG elements
//! ([`Svg`]), behind one [`Painter`] trait so that the plot is laid out once for both.
//!
//! The font is DejaVu Sans 2.37 (from Debian's `fonts-dejavu-core` package, file
//! `DejaVuSans.ttf`), embedded in the binary; its licence (Bitstream Vera, with the DejaVu
//! changes in the public domain) is `assets/fonts/LICENSE-DejaVu.txt`.

use ab_glyph::{Font, FontRef, OutlineCurve, PxScale, ScaleFont};
use std::fmt::Write;
use std::sync::LazyLock;
use tiny_skia::{
    Color, ColorU8, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, PixmapPaint,
    Rect, Stroke, Transform,
};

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

/// The glyph outlines of `text` at `size` pixels as one path, starting at `x = 0` with the
/// baseline at `y = 0` (`y` down); `None` when nothing would be drawn (blanks only).
fn text_path(size: f32, text: &str) -> Option<Path> {
    let font = FONT.as_scaled(PxScale::from(size));
    // Font units are `y` up; the raster is `y` down.
    let (sx, sy) = (font.h_scale_factor(), -font.v_scale_factor());
    let mut path = PathBuilder::new();
    let mut caret = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            caret += font.kern(p, id);
        }
        let at = |q: ab_glyph::Point| (caret + q.x * sx, q.y * sy);
        let mut pen: Option<ab_glyph::Point> = None;
        for curve in FONT.outline(id).map(|o| o.curves).unwrap_or_default() {
            let (start, end) = match curve {
                OutlineCurve::Line(a, b) | OutlineCurve::Quad(a, _, b) => (a, b),
                OutlineCurve::Cubic(a, _, _, b) => (a, b),
            };
            // A curve that does not continue the last one starts a new contour.
            if pen != Some(start) {
                if pen.is_some() {
                    path.close();
                }
                let (x, y) = at(start);
                path.move_to(x, y);
            }
            match curve {
                OutlineCurve::Line(_, b) => {
                    let (x, y) = at(b);
                    path.line_to(x, y);
                }
                OutlineCurve::Quad(_, c, b) => {
                    let ((cx, cy), (x, y)) = (at(c), at(b));
                    path.quad_to(cx, cy, x, y);
                }
                OutlineCurve::Cubic(_, c1, c2, b) => {
                    let ((ax, ay), (bx, by), (x, y)) = (at(c1), at(c2), at(b));
                    path.cubic_to(ax, ay, bx, by, x, y);
                }
            }
            pen = Some(end);
        }
        if pen.is_some() {
            path.close();
        }
        caret += font.h_advance(id);
        prev = Some(id);
    }
    path.finish()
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

/// An opaque 8-bit sRGB raster that text and shapes are drawn onto, anti-aliased, by
/// tiny-skia (blending in sRGB values, as browsers draw SVG).
pub struct Canvas {
    pixmap: Pixmap,
}

fn paint(color: Rgb) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color_rgba8(color[0], color[1], color[2], 255);
    paint.anti_alias = true;
    paint
}

impl Canvas {
    /// A `width` x `height` canvas filled with `background` (at least one pixel across).
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        let mut pixmap = Pixmap::new(width.max(1), height.max(1)).expect("a canvas fits in memory");
        pixmap.fill(Color::from_rgba8(
            background[0],
            background[1],
            background[2],
            255,
        ));
        Canvas { pixmap }
    }

    /// A canvas holding `rgb` (`width * height` sRGB triples, row-major), each pixel
    /// enlarged to a `scale` x `scale` block (nearest neighbour: pixels stay visible).
    pub fn from_rgb8(width: u32, height: u32, rgb: &[u8], scale: u32) -> Canvas {
        let mut canvas = Canvas::new(width * scale, height * scale, WHITE);
        let out_width = (width * scale) as usize;
        for (i, px) in canvas.pixmap.pixels_mut().iter_mut().enumerate() {
            let (x, y) = (
                i % out_width / scale as usize,
                i / out_width / scale as usize,
            );
            let j = (y * width as usize + x) * 3;
            *px = ColorU8::from_rgba(rgb[j], rgb[j + 1], rgb[j + 2], 255).premultiply();
        }
        canvas
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    /// The colour of pixel `(x, y)`, which must be inside.
    pub fn pixel(&self, x: u32, y: u32) -> Rgb {
        let c = self
            .pixmap
            .pixel(x, y)
            .expect("the pixel is inside")
            .demultiply();
        [c.red(), c.green(), c.blue()]
    }

    /// The pixels as sRGB triples, row-major, top row first.
    pub fn to_rgb8(&self) -> Vec<u8> {
        let pixels = self.pixmap.pixels().iter();
        pixels
            .flat_map(|p| [p.red(), p.green(), p.blue()])
            .collect()
    }

    /// Copies `src` with its top-left corner at `(x, y)`.
    pub fn blit(&mut self, src: &Canvas, x: u32, y: u32) {
        let paint = PixmapPaint::default();
        let at = Transform::identity();
        self.pixmap
            .draw_pixmap(x as i32, y as i32, src.pixmap.as_ref(), &paint, at, None);
    }

    /// A one-pixel rectangle outline around `x..x + w` by `y..y + h` (drawn just inside).
    pub fn outline(&mut self, x: u32, y: u32, w: u32, h: u32, color: Rgb) {
        if w == 0 || h == 0 {
            return;
        }
        let (x, y, w, h) = (x as f32, y as f32, w as f32, h as f32);
        self.fill_rect(x, y, w, 1.0, color);
        self.fill_rect(x, y + h - 1.0, w, 1.0, color);
        self.fill_rect(x, y, 1.0, h, color);
        self.fill_rect(x + w - 1.0, y, 1.0, h, color);
    }

    fn fill_text(&mut self, size: f32, text: &str, color: Rgb, at: Transform) {
        if let Some(path) = text_path(size, text) {
            // TrueType outlines are filled by the non-zero rule.
            let paint = paint(color);
            self.pixmap
                .fill_path(&path, &paint, FillRule::Winding, at, None);
        }
    }
}

impl Painter for Canvas {
    fn polyline(&mut self, points: &[(f32, f32)], width: f32, color: Rgb) {
        let Some((first, rest)) = points.split_first() else {
            return;
        };
        let mut path = PathBuilder::new();
        path.move_to(first.0, first.1);
        for p in rest {
            path.line_to(p.0, p.1);
        }
        let Some(path) = path.finish() else {
            return;
        };
        let stroke = Stroke {
            width,
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        let paint = paint(color);
        self.pixmap
            .stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }

    fn disc(&mut self, center: (f32, f32), radius: f32, color: Rgb) {
        if let Some(path) = PathBuilder::from_circle(center.0, center.1, radius) {
            let paint = paint(color);
            let at = Transform::identity();
            self.pixmap
                .fill_path(&path, &paint, FillRule::Winding, at, None);
        }
    }

    fn fill_rect(&mut self, x: f32, y: f32, w: f32, h: f32, color: Rgb) {
        // Whole pixels, so that edges stay sharp.
        let (x0, y0) = (x.round(), y.round());
        let (x1, y1) = ((x + w).round(), (y + h).round());
        if let Some(rect) = Rect::from_ltrb(x0, y0, x1, y1) {
            let mut paint = paint(color);
            paint.anti_alias = false;
            self.pixmap
                .fill_rect(rect, &paint, Transform::identity(), None);
        }
    }

    fn text(&mut self, pos: (f32, f32), size: f32, anchor: Anchor, color: Rgb, text: &str) {
        let shift = match anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => text_width(size, text) / 2.0,
            Anchor::End => text_width(size, text),
        };
        let at = Transform::from_translate(pos.0 - shift, pos.1);
        self.fill_text(size, text, color, at);
    }

    fn text_up(&mut self, pos: (f32, f32), size: f32, color: Rgb, text: &str) {
        // Text coordinates (u along the line, v down from the baseline) go to
        // x = pos.0 + v, y = pos.1 + width / 2 - u.
        let half = text_width(size, text) / 2.0;
        let at = Transform::from_row(0.0, -1.0, 1.0, 0.0, pos.0, pos.1 + half);
        self.fill_text(size, text, color, at);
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
        let dark = c.to_rgb8().chunks(3).filter(|p| p[0] < 128).count();
        assert!(dark > 20, "{dark} dark pixels");
        // Nothing is drawn left of the anchor, nor above the tallest glyph (the font's
        // ascent is 0.93 of the size: rows 0 to 4 stay white), nor below the descender.
        assert!((0..30).all(|y| c.pixel(0, y) == WHITE));
        assert!((0..80).all(|x| (0..4).chain(25..30).all(|y| c.pixel(x, y) == WHITE)));
    }

    #[test]
    fn upward_text_is_centred_with_its_tops_to_the_left() {
        let mut c = Canvas::new(40, 100, WHITE);
        let (size, text) = (16.0, "Ruler");
        c.text_up((24.0, 50.0), size, BLACK, text);
        let ink: Vec<(u32, u32)> = (0..100)
            .flat_map(|y| (0..40).map(move |x| (x, y)))
            .filter(|&(x, y)| c.pixel(x, y)[0] < 128)
            .collect();
        let (top, bottom) = (
            ink.iter().map(|p| p.1).min().unwrap(),
            ink.iter().map(|p| p.1).max().unwrap(),
        );
        let half = text_width(size, text) / 2.0;
        assert!((top as f32 - (50.0 - half)).abs() < 3.0, "top {top}");
        assert!(
            (bottom as f32 - (50.0 + half)).abs() < 3.0,
            "bottom {bottom}"
        );
        // Capitals stand on the baseline: all ink is left of it ("Ruler" has no
        // descender), within the cap height.
        assert!(ink.iter().all(|p| p.0 < 24 && p.0 + 14 > 24), "{ink:?}");
    }

    #[test]
    fn svg_text_is_escaped() {
        let mut s = Svg::new(10, 10);
        s.text((0.0, 0.0), 10.0, Anchor::Start, BLACK, "a<b & \"c\"");
        let doc = s.finish();
        assert!(doc.contains(">a&lt;b &amp; &quot;c&quot;</text>"), "{doc}");
    }
}
