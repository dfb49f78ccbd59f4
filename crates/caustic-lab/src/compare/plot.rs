//! The convergence plot: error against time, both axes logarithmic, one curve per method.
//!
//! The plot is laid out once and drawn through [`Painter`], so the PNG and the SVG show the
//! same thing: decades as labelled major ticks with grid lines (and 2x, 5x ticks labelled
//! too when an axis spans less than two decades), a legend outside the plot area, units on
//! both axes.

use super::draw::{Anchor, BLACK, Canvas, GREY, Painter, Rgb, Svg, WHITE, text_width};

/// One curve: `(x, y)` points, both positive, drawn in order.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line and marker colour.
    pub color: Rgb,
    /// The points; those with a coordinate that is not positive and finite are skipped
    /// (a logarithmic axis cannot show them).
    pub points: Vec<(f64, f64)>,
}

/// Titles of a plot.
#[derive(Debug, Clone)]
pub struct Labels {
    /// Above the plot.
    pub title: String,
    /// Under the x axis, with its unit.
    pub x: String,
    /// Beside the y axis, with its unit.
    pub y: String,
}

/// Colours for curves: Okabe and Ito's palette for colour-blind readers (2008), in an order
/// that keeps neighbours apart.
pub const PALETTE: [Rgb; 6] = [
    [0, 114, 178],   // blue
    [213, 94, 0],    // vermillion
    [0, 158, 115],   // bluish green
    [204, 121, 167], // reddish purple
    [230, 159, 0],   // orange
    [86, 180, 233],  // sky blue
];

const WIDTH: u32 = 820;
const HEIGHT: u32 = 540;
const LEFT: f32 = 92.0;
const RIGHT: f32 = 170.0;
const TOP: f32 = 48.0;
const BOTTOM: f32 = 72.0;
const TICK_SIZE: f32 = 14.0;
const LABEL_SIZE: f32 = 16.0;
const GRID: Rgb = [225, 225, 225];

/// A logarithmic axis: the decades it spans and where its ticks go.
#[derive(Debug, Clone, PartialEq)]
struct LogAxis {
    /// log10 of the ends.
    lo: f64,
    hi: f64,
}

impl LogAxis {
    /// An axis holding `values` (positive) with a little room on both sides.
    fn fit(values: impl Iterator<Item = f64>) -> LogAxis {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values {
            lo = lo.min(v.log10());
            hi = hi.max(v.log10());
        }
        if !lo.is_finite() {
            return LogAxis { lo: -1.0, hi: 1.0 };
        }
        // At least a decade, plus 5 % of the span on each side.
        let mid = (lo + hi) / 2.0;
        let half = ((hi - lo) / 2.0).max(0.5) * 1.1;
        LogAxis {
            lo: mid - half,
            hi: mid + half,
        }
    }

    /// Where `v` falls, 0 at the low end and 1 at the high end.
    fn frac(&self, v: f64) -> f64 {
        (v.log10() - self.lo) / (self.hi - self.lo)
    }

    /// Ticks as `(value, labelled)`: decades are labelled; 2x and 5x (and the other
    /// multiples, unlabelled) too when the axis spans less than two decades.
    fn ticks(&self) -> Vec<(f64, bool)> {
        let few_decades = self.hi - self.lo < 2.0;
        let mut out = Vec::new();
        for k in (self.lo.floor() as i32)..=(self.hi.ceil() as i32) {
            for m in 1..10 {
                let v = f64::from(m) * 10f64.powi(k);
                let l = v.log10();
                if l < self.lo || l > self.hi {
                    continue;
                }
                let labelled = m == 1 || (few_decades && (m == 2 || m == 5));
                out.push((v, labelled));
            }
        }
        out
    }
}

/// `m x 10^k` written plainly: `0.002`, `0.5`, `20`; exponent form beyond 10^-4..10^5.
fn tick_label(v: f64) -> String {
    let k = v.log10().floor() as i32;
    let m = (v / 10f64.powi(k)).round();
    if (-4..5).contains(&k) {
        format!("{:.*}", (-k).max(0) as usize, v)
    } else {
        format!("{m}e{k}")
    }
}

/// Draws the plot onto `p` (of [`WIDTH`] x [`HEIGHT`]).
fn draw(p: &mut impl Painter, series: &[Series], labels: &Labels) {
    let clean: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && *x > 0.0 && y.is_finite() && *y > 0.0)
                .collect()
        })
        .collect();
    let xs = LogAxis::fit(clean.iter().flatten().map(|p| p.0));
    let ys = LogAxis::fit(clean.iter().flatten().map(|p| p.1));
    let (x0, x1) = (LEFT, WIDTH as f32 - RIGHT);
    let (y0, y1) = (TOP, HEIGHT as f32 - BOTTOM);
    let px = |v: f64| x0 + (x1 - x0) * xs.frac(v) as f32;
    let py = |v: f64| y1 - (y1 - y0) * ys.frac(v) as f32;

    // Grid and ticks.
    for (v, labelled) in xs.ticks() {
        let x = px(v);
        let (color, len) = if labelled {
            (GRID, 7.0)
        } else {
            ([240; 3], 4.0)
        };
        p.polyline(&[(x, y0), (x, y1)], 1.0, color);
        p.polyline(&[(x, y1), (x, y1 + len)], 1.0, GREY);
        if labelled {
            p.text(
                (x, y1 + 10.0 + TICK_SIZE),
                TICK_SIZE,
                Anchor::Middle,
                BLACK,
                &tick_label(v),
            );
        }
    }
    for (v, labelled) in ys.ticks() {
        let y = py(v);
        let (color, len) = if labelled {
            (GRID, 7.0)
        } else {
            ([240; 3], 4.0)
        };
        p.polyline(&[(x0, y), (x1, y)], 1.0, color);
        p.polyline(&[(x0 - len, y), (x0, y)], 1.0, GREY);
        if labelled {
            let baseline = y + TICK_SIZE * 0.36;
            p.text(
                (x0 - 10.0, baseline),
                TICK_SIZE,
                Anchor::End,
                BLACK,
                &tick_label(v),
            );
        }
    }
    // The frame.
    p.polyline(
        &[(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
        1.0,
        GREY,
    );

    // Curves with a marker at every measurement.
    for (s, points) in series.iter().zip(&clean) {
        let pts: Vec<(f32, f32)> = points.iter().map(|&(x, y)| (px(x), py(y))).collect();
        p.polyline(&pts, 2.5, s.color);
        for &pt in &pts {
            p.disc(pt, 4.0, s.color);
            p.disc(pt, 1.8, WHITE);
        }
    }

    // Titles.
    p.text(
        (WIDTH as f32 / 2.0, 30.0),
        18.0,
        Anchor::Middle,
        BLACK,
        &labels.title,
    );
    p.text(
        ((x0 + x1) / 2.0, HEIGHT as f32 - 18.0),
        LABEL_SIZE,
        Anchor::Middle,
        BLACK,
        &labels.x,
    );
    p.text_up((26.0, (y0 + y1) / 2.0), LABEL_SIZE, BLACK, &labels.y);

    // Legend, right of the plot area.
    let lx = x1 + 20.0;
    let widest = series
        .iter()
        .map(|s| text_width(LABEL_SIZE, &s.label))
        .fold(0.0, f32::max);
    let box_w = (widest + 52.0).min(RIGHT - 26.0);
    let box_h = series.len() as f32 * 26.0 + 12.0;
    p.fill_rect(lx, y0, box_w, box_h, [245; 3]);
    for (i, s) in series.iter().enumerate() {
        let y = y0 + 19.0 + i as f32 * 26.0;
        p.polyline(&[(lx + 8.0, y), (lx + 32.0, y)], 2.5, s.color);
        p.disc((lx + 20.0, y), 4.0, s.color);
        p.disc((lx + 20.0, y), 1.8, WHITE);
        p.text(
            (lx + 40.0, y + 5.5),
            LABEL_SIZE,
            Anchor::Start,
            BLACK,
            &s.label,
        );
    }
}

/// The plot as an image.
pub fn plot_png(series: &[Series], labels: &Labels) -> Canvas {
    let mut canvas = Canvas::new(WIDTH, HEIGHT, WHITE);
    draw(&mut canvas, series, labels);
    canvas
}

/// The plot as an SVG document.
pub fn plot_svg(series: &[Series], labels: &Labels) -> String {
    let mut svg = Svg::new(WIDTH, HEIGHT);
    draw(&mut svg, series, labels);
    svg.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_plain_numbers() {
        assert_eq!(tick_label(0.01), "0.01");
        assert_eq!(tick_label(0.3), "0.3");
        assert_eq!(tick_label(1.0), "1");
        assert_eq!(tick_label(20.0), "20");
        assert_eq!(tick_label(5e-3), "0.005");
        assert_eq!(tick_label(1e-6), "1e-6");
        assert_eq!(tick_label(2e7), "2e7");
    }

    #[test]
    fn axes_span_the_data_in_whole_decades_of_ticks() {
        let a = LogAxis::fit([0.05, 20.0].into_iter());
        assert!(a.lo < 0.05f64.log10() && a.hi > 20f64.log10());
        let labelled: Vec<f64> = a.ticks().iter().filter(|t| t.1).map(|t| t.0).collect();
        assert_eq!(labelled, vec![0.1, 1.0, 10.0]);
        // A narrow span still gets labelled ticks.
        let b = LogAxis::fit([0.3, 0.4].into_iter());
        assert!(b.ticks().iter().filter(|t| t.1).count() >= 2);
    }

    #[test]
    fn svg_has_real_text_and_one_curve_per_series() {
        let series = vec![
            Series {
                label: "path".into(),
                color: PALETTE[0],
                points: vec![(0.1, 0.2), (0.2, 0.14), (0.4, 0.1)],
            },
            Series {
                label: "photon".into(),
                color: PALETTE[1],
                points: vec![(1.0, 0.05), (0.0, 1.0)],
            },
        ];
        let labels = Labels {
            title: "t".into(),
            x: "time (seconds)".into(),
            y: "RMSE".into(),
        };
        let svg = plot_svg(&series, &labels);
        assert!(svg.contains(">time (seconds)</text>") && svg.contains(">RMSE</text>"));
        assert!(svg.contains(">path</text>") && svg.contains(">photon</text>"));
        assert_eq!(svg.matches("stroke-width=\"2.5\"").count(), 4); // curves and legend
        let png = plot_png(&series, &labels);
        assert_eq!((png.width(), png.height()), (WIDTH, HEIGHT));
    }
}
