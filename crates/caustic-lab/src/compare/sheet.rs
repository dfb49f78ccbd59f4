//! Pictures of images: the contact sheet (the renders side by side, each labelled) and the
//! false-colour error images with their colour bar.
//!
//! Images smaller than [`MIN_PANEL`] pixels across are enlarged by a whole factor (nearest
//! neighbour, so pixels stay visible as pixels) to leave room for readable labels.

use super::Image;
use super::draw::{Anchor, BLACK, Canvas, GREY, Painter, Rgb, WHITE, text_width};
use super::metrics::Region;
use caustic_core::image_io::{PngOptions, to_srgb8};

/// Images are enlarged to at least this width in the pictures.
pub const MIN_PANEL: u32 = 220;

const PAD: u32 = 14;
const TITLE_SIZE: f32 = 17.0;
const LINE_SIZE: f32 = 14.0;
const LINE_HEIGHT: u32 = 20;

/// The whole factor images of `width` pixels are enlarged by.
pub fn scale_for(width: u32) -> u32 {
    MIN_PANEL.div_ceil(width.max(1)).max(1)
}

/// The image as 8-bit sRGB (with the PNG settings), enlarged `scale` times.
pub fn to_canvas(image: &Image, png: &PngOptions, scale: u32) -> Canvas {
    let bytes = to_srgb8(&image.rgb, png);
    Canvas::from_rgb8(image.width, image.height, &bytes, scale)
}

/// Outlines `region` (in image pixels) on a picture enlarged `scale` times: white inside
/// black, visible on dark and bright parts alike.
fn outline_region(canvas: &mut Canvas, x0: u32, y0: u32, region: Region, scale: u32) {
    let (x, y) = (x0 + region.x * scale, y0 + region.y * scale);
    let (w, h) = (region.w * scale, region.h * scale);
    canvas.outline(
        x.saturating_sub(1),
        y.saturating_sub(1),
        w + 2,
        h + 2,
        BLACK,
    );
    canvas.outline(x, y, w, h, WHITE);
}

/// One image of the contact sheet and its label: a title line, then smaller lines.
pub struct Panel<'a> {
    /// The image (linear RGB).
    pub image: &'a Image,
    /// Shown in bold size under the image.
    pub title: String,
    /// Shown under the title.
    pub lines: Vec<String>,
}

/// The panels side by side on white, each labelled underneath; `region`, when given, is
/// outlined on every image. All images must have the same size.
pub fn contact_sheet(panels: &[Panel], region: Option<Region>, png: &PngOptions) -> Canvas {
    let Some(first) = panels.first() else {
        return Canvas::new(1, 1, WHITE);
    };
    let scale = scale_for(first.image.width);
    let (iw, ih) = (first.image.width * scale, first.image.height * scale);
    let text_w = |p: &Panel| {
        let lines = p.lines.iter().map(|l| text_width(LINE_SIZE, l));
        lines
            .fold(text_width(TITLE_SIZE, &p.title), f32::max)
            .ceil() as u32
    };
    let cell_w = panels.iter().map(text_w).fold(iw, u32::max);
    let n_lines = panels.iter().map(|p| p.lines.len()).max().unwrap_or(0) as u32;
    let width = PAD + panels.len() as u32 * (cell_w + PAD);
    let height = PAD + ih + 10 + LINE_HEIGHT + 4 + n_lines * LINE_HEIGHT + PAD;
    let mut canvas = Canvas::new(width, height, WHITE);
    for (i, panel) in panels.iter().enumerate() {
        let x = PAD + i as u32 * (cell_w + PAD);
        canvas.blit(&to_canvas(panel.image, png, scale), x, PAD);
        if let Some(r) = region {
            outline_region(&mut canvas, x, PAD, r, scale);
        }
        let mut baseline = (PAD + ih + 10 + LINE_HEIGHT) as f32 - 4.0;
        let xf = x as f32;
        canvas.text(
            (xf, baseline),
            TITLE_SIZE,
            Anchor::Start,
            BLACK,
            &panel.title,
        );
        // A second pass, one pixel right, makes the title bold enough to stand out.
        canvas.text(
            (xf + 0.6, baseline),
            TITLE_SIZE,
            Anchor::Start,
            BLACK,
            &panel.title,
        );
        baseline += 4.0;
        for line in &panel.lines {
            baseline += LINE_HEIGHT as f32;
            canvas.text((xf, baseline), LINE_SIZE, Anchor::Start, GREY, line);
        }
    }
    canvas
}

/// Viridis (matplotlib's perceptually uniform colour map by van der Walt and Smith) at
/// `t` in [0, 1], as 8-bit sRGB, from Matt Zucker's degree-6 polynomial fit to it
/// (Shadertoy "WlfXRN", public domain).
pub fn viridis(t: f32) -> Rgb {
    const C: [[f64; 3]; 7] = [
        [
            0.277_727_327_223_417_7,
            0.005_407_344_544_966_578,
            0.334_099_805_335_306_1,
        ],
        [
            0.105_093_043_108_577_4,
            1.404_613_529_898_575,
            1.384_590_162_594_685,
        ],
        [
            -0.330_861_828_725_556_3,
            0.214_847_559_468_213,
            0.095_095_163_028_236_59,
        ],
        [
            -4.634_230_498_983_486,
            -5.799_100_973_351_585,
            -19.332_440_956_279_87,
        ],
        [
            6.228_269_936_347_081,
            14.179_933_366_805_09,
            56.690_552_600_681_05,
        ],
        [
            4.776_384_997_670_288,
            -13.745_145_377_746_01,
            -65.353_032_633_372_34,
        ],
        [
            -5.435_455_855_934_631,
            4.645_852_612_178_535,
            26.312_435_249_583_2,
        ],
    ];
    let t = f64::from(if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) });
    std::array::from_fn(|k| {
        let v = C.iter().rev().fold(0.0, |acc, c| acc * t + c[k]);
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    })
}

/// The smallest of 1, 2 or 5 times a power of ten that is at least `v` (> 0).
pub fn nice_ceil(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let decade = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&n| n >= v * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

/// The top of a colour scale shared by every error image: the 99th percentile of all the
/// per-pixel errors, rounded up to a [`nice_ceil`] number (a few outliers would otherwise
/// leave everything else dark).
pub fn error_scale(errors: &[&[f32]]) -> f32 {
    let mut all: Vec<f32> = errors.iter().flat_map(|e| e.iter().copied()).collect();
    if all.is_empty() {
        return 1.0;
    }
    let k = ((all.len() - 1) as f64 * 0.99).round() as usize;
    let (_, p99, _) = all.select_nth_unstable_by(k, f32::total_cmp);
    nice_ceil(f64::from(*p99)) as f32
}

/// Decades the error images' logarithmic colour scale spans below its top.
pub const ERROR_DECADES: f32 = 3.0;

/// Where error `e` falls on the colour scale topped by `max`: 0 at `max / 10^DECADES` and
/// below, 1 at `max` and above, logarithmic between (errors span orders of magnitude; a
/// linear scale would leave a converged method's picture uniformly dark).
pub fn error_position(e: f32, max: f32) -> f32 {
    if e.is_nan() || e <= 0.0 {
        return 0.0;
    }
    ((e / max).log10() / ERROR_DECADES + 1.0).clamp(0.0, 1.0)
}

/// Writes a colour-bar value: few digits, no trailing zeros.
fn scale_label(v: f32) -> String {
    if v < 1e-3 {
        return format!("{v:.0e}");
    }
    let text = format!("{v:.4}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A false-colour picture of per-pixel errors (`width` x `height`, row-major) through
/// [`viridis`] on the logarithmic scale of [`error_position`], with a labelled colour bar
/// (one tick a decade) and a title.
pub fn error_image(errors: &[f32], width: u32, height: u32, max: f32, title: &str) -> Canvas {
    let scale = scale_for(width);
    let colors: Vec<u8> = errors
        .iter()
        .flat_map(|&e| viridis(error_position(e, max)))
        .collect();
    let map = Canvas::from_rgb8(width, height, &colors, scale);
    let (iw, ih) = (map.width(), map.height());
    let top = PAD + LINE_HEIGHT + 8;
    let bar_x = PAD + iw + 14;
    let bar_w = 18;
    let decades = ERROR_DECADES as usize;
    // Tick i (from the bottom) is at max / 10^(decades - i).
    let labels: Vec<String> = (0..=decades)
        .map(|i| {
            let text = scale_label(max / 10f32.powi((decades - i) as i32));
            match i {
                0 => format!("≤ {text}"),
                i if i == decades => format!("≥ {text}"),
                _ => text,
            }
        })
        .collect();
    let label_w = labels
        .iter()
        .map(|l| text_width(LINE_SIZE, l))
        .fold(0.0, f32::max)
        .ceil() as u32;
    let caption_x = bar_x + bar_w + 8 + label_w + 8;
    let width_px = (caption_x + 22 + PAD).max(PAD + text_width(TITLE_SIZE, title) as u32 + PAD);
    let bar_h = ih.max(160);
    let mut canvas = Canvas::new(width_px, top + bar_h + PAD, WHITE);
    canvas.text(
        (PAD as f32, (PAD + LINE_HEIGHT) as f32 - 4.0),
        TITLE_SIZE,
        Anchor::Start,
        BLACK,
        title,
    );
    canvas.blit(&map, PAD, top);
    // The bar: the bottom of the scale at the bottom.
    for y in 0..bar_h {
        let t = 1.0 - y as f32 / (bar_h - 1) as f32;
        let (x, y) = (bar_x as f32, (top + y) as f32);
        canvas.fill_rect(x, y, bar_w as f32, 1.0, viridis(t));
    }
    canvas.outline(bar_x, top, bar_w, bar_h, GREY);
    for (i, label) in labels.iter().enumerate() {
        let y = top as f32 + (bar_h - 1) as f32 * (1.0 - i as f32 / decades as f32);
        let tick_x = (bar_x + bar_w) as f32;
        canvas.polyline(&[(tick_x, y), (tick_x + 5.0, y)], 1.0, GREY);
        let baseline = (y + LINE_SIZE * 0.36).clamp(top as f32 + 11.0, (top + bar_h) as f32);
        canvas.text(
            (tick_x + 8.0, baseline),
            LINE_SIZE,
            Anchor::Start,
            BLACK,
            label,
        );
    }
    canvas.text_up(
        (caption_x as f32 + 14.0, top as f32 + bar_h as f32 / 2.0),
        LINE_SIZE,
        BLACK,
        "absolute error (radiance)",
    );
    canvas
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_from_purple_through_teal_to_yellow() {
        // matplotlib's viridis: #440154 at 0, #21918c at 0.5, #fde725 at 1 (within the fit).
        let close = |a: Rgb, b: Rgb| a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 6);
        assert!(
            close(viridis(0.0), [0x44, 0x01, 0x54]),
            "{:?}",
            viridis(0.0)
        );
        assert!(
            close(viridis(0.5), [0x21, 0x91, 0x8c]),
            "{:?}",
            viridis(0.5)
        );
        assert!(
            close(viridis(1.0), [0xfd, 0xe7, 0x25]),
            "{:?}",
            viridis(1.0)
        );
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f32::NAN), viridis(0.0));
    }

    #[test]
    fn scales_round_up_to_nice_numbers() {
        assert_eq!(nice_ceil(0.013), 0.02);
        assert_eq!(nice_ceil(0.2), 0.2);
        assert_eq!(nice_ceil(0.21), 0.5);
        assert_eq!(nice_ceil(6.0), 10.0);
        assert_eq!(nice_ceil(0.0), 1.0);
        let errors: Vec<f32> = (0..1000).map(|i| i as f32 / 1000.0).collect();
        assert_eq!(error_scale(&[&errors]), 1.0);
        assert_eq!(error_scale(&[&[0.03; 10], &[0.001; 10]]), 0.05);
        assert_eq!(scale_label(0.05), "0.05");
        assert_eq!(scale_label(0.025), "0.025");
        assert_eq!(scale_label(2.0), "2");
        assert_eq!(scale_label(0.0005), "5e-4");
    }

    #[test]
    fn the_error_scale_is_logarithmic_over_three_decades() {
        assert_eq!(error_position(0.5, 0.5), 1.0);
        assert_eq!(error_position(7.0, 0.5), 1.0);
        assert!((error_position(0.05, 0.5) - 2.0 / 3.0).abs() < 1e-6);
        assert!((error_position(0.0005, 0.5)).abs() < 1e-6);
        assert_eq!(error_position(0.0, 0.5), 0.0);
        assert_eq!(error_position(f32::NAN, 0.5), 0.0);
    }

    #[test]
    fn small_images_are_enlarged_for_their_labels() {
        assert_eq!(scale_for(32), 7);
        assert_eq!(scale_for(256), 1);
        let img = Image {
            width: 2,
            height: 1,
            rgb: vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        };
        let big = to_canvas(&img, &PngOptions::default(), 3);
        assert_eq!((big.width(), big.height()), (6, 3));
        assert_eq!(big.pixel(2, 2), WHITE);
        assert_eq!(big.pixel(3, 0), BLACK);
    }
}
