//! The comparison's `index.html` (relative links only, no external resources, so the
//! directory can be moved or mailed as it is) and its `results.json`.

use super::draw::escape_xml as esc;
use super::metrics::{Errors, REL_MSE_EPS};
use super::{CurvePoint, Report, files, significant};
use serde::Serialize;
use std::fmt::Write;

/// The numbers of a comparison, for programs (`results.json`).
#[derive(Debug, Serialize)]
pub struct Summary {
    /// Scene as given.
    pub scene: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The budget in words.
    pub budget: String,
    /// Where the reference came from, in words.
    pub reference: String,
    /// `x,y,w,h` of the region MAE.
    pub region: Option<String>,
    /// The `eps` of the relative MSE.
    pub rel_mse_eps: f64,
    /// The top of the error images' colour scale.
    pub error_scale_max: f32,
    /// One entry per method.
    pub methods: Vec<MethodSummary>,
}

/// One method's numbers.
#[derive(Debug, Serialize)]
pub struct MethodSummary {
    /// Integrator name.
    pub method: String,
    /// Samples per pixel.
    pub spp: u32,
    /// Render time, seconds.
    pub seconds: f64,
    /// Set-up part of it (the photon pass).
    pub setup_seconds: f64,
    /// Errors of the final image.
    pub errors: Option<Errors>,
    /// Errors along the way.
    pub curve: Vec<CurvePoint>,
}

/// The numbers of `report`; `error_max` is the error images' scale.
pub fn summary(report: &Report, error_max: f32) -> Summary {
    Summary {
        scene: report.scene.clone(),
        width: report.reference.width,
        height: report.reference.height,
        budget: report.budget.describe(),
        reference: report.reference_source.describe(),
        region: report.region.map(|r| r.to_string()),
        rel_mse_eps: REL_MSE_EPS,
        error_scale_max: error_max,
        methods: report
            .methods
            .iter()
            .map(|m| MethodSummary {
                method: m.method.name().into(),
                spp: m.spp,
                seconds: m.seconds,
                setup_seconds: m.setup_seconds,
                errors: m.errors,
                curve: m.curve.clone(),
            })
            .collect(),
    }
}

const STYLE: &str = "body{font-family:'DejaVu Sans',Verdana,Arial,sans-serif;margin:2em auto;\
max-width:1200px;padding:0 1em;color:#222}h1{font-size:1.6em}h2{font-size:1.25em;\
margin-top:1.6em}img{max-width:100%;height:auto;image-rendering:pixelated}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #ccc;padding:.35em .7em}\
td.n{text-align:right;font-variant-numeric:tabular-nums}th{background:#f2f2f2}\
tr.best td.n{font-weight:bold}figure{display:inline-block;margin:0 1em 1em 0;\
vertical-align:top}.note{color:#555;font-size:.9em}";

/// The page: contact sheet, table of numbers, convergence plot, error images, downloads.
/// `error_max` is the error images' scale.
pub fn index_html(report: &Report, error_max: f32) -> String {
    let mut h = String::new();
    let (w, ht) = (report.reference.width, report.reference.height);
    let title = format!("caustic compare: {}", report.scene);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    let _ = writeln!(
        h,
        "<p>{w}x{ht} pixels, {}. Reference: {} (<a href=\"{}\">PNG</a>, \
         <a href=\"{}\">EXR</a>).{}</p>",
        esc(&report.budget.describe()),
        esc(&report.reference_source.describe()),
        files::reference("png"),
        files::reference("exr"),
        match report.region {
            Some(r) => format!(
                " Region of the region MAE: x {}..{}, y {}..{} (outlined in the images).",
                r.x,
                r.x + r.w,
                r.y,
                r.y + r.h
            ),
            None => String::new(),
        }
    );

    let _ = writeln!(
        h,
        "<h2>Images</h2>\n<p><img src=\"{}\" alt=\"the reference and each method's \
         image, labelled\"></p>",
        files::SHEET
    );

    // The table; the lowest RMSE is in bold.
    let best = report
        .methods
        .iter()
        .filter_map(|m| m.errors.map(|e| e.rmse))
        .fold(f64::INFINITY, f64::min);
    let region = report.region.is_some();
    let _ = writeln!(
        h,
        "<h2>Errors</h2>\n<table>\n<tr><th>method</th><th>spp</th><th>seconds</th>\
         <th>RMSE</th><th>relMSE</th>{}<th>files</th></tr>",
        if region { "<th>region MAE</th>" } else { "" }
    );
    for m in &report.methods {
        let e = m.errors;
        let cell = |v: Option<f64>| v.map_or_else(|| "–".to_string(), significant);
        let row_class = if e.is_some_and(|e| e.rmse == best) {
            " class=\"best\""
        } else {
            ""
        };
        let _ = writeln!(
            h,
            "<tr{row_class}><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{:.2}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td>{}<td><a href=\"{}\">PNG</a> \
             <a href=\"{}\">EXR</a> <a href=\"{}\">error</a></td></tr>",
            m.method.name(),
            m.spp,
            m.seconds,
            cell(e.map(|e| e.rmse)),
            cell(e.map(|e| e.rel_mse)),
            if region {
                format!(
                    "<td class=\"n\">{}</td>",
                    cell(e.and_then(|e| e.region_mae))
                )
            } else {
                String::new()
            },
            files::image(m.method, "png"),
            files::image(m.method, "exr"),
            files::error(m.method),
        );
    }
    let _ = writeln!(
        h,
        "</table>\n<p class=\"note\">Errors are measured on linear radiance, averaged over \
         pixels and the three channels: RMSE = sqrt(mean((a − b)²)); relMSE = \
         mean((a − b)² / (b² + {REL_MSE_EPS})) with b the reference; region MAE = \
         mean(|a − b|) inside the region. Seconds are render time: the integrator's set-up \
         (the photon pass, for photon mapping) and its passes, not the scene's BVH.</p>"
    );

    let _ = writeln!(
        h,
        "<h2>Convergence</h2>\n<p><img src=\"{}\" alt=\"RMSE against render time, \
         log-log, one curve per method\"></p>\n<p class=\"note\">Each point is the image \
         after a power-of-two number of samples per pixel, as a render stopped there would \
         be; <a href=\"{}\">PNG</a>, <a href=\"{}\">numbers (JSON)</a>.</p>",
        files::PLOT_SVG,
        files::PLOT_PNG,
        files::JSON
    );
    let _ = writeln!(h, "<details><summary>The measurements</summary>\n<table>");
    let _ = writeln!(
        h,
        "<tr><th>method</th><th>spp</th><th>seconds</th><th>RMSE</th><th>relMSE</th>{}</tr>",
        if region { "<th>region MAE</th>" } else { "" }
    );
    for m in &report.methods {
        for p in &m.curve {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{:.3}</td>\
                 <td class=\"n\">{}</td><td class=\"n\">{}</td>{}</tr>",
                m.method.name(),
                p.spp,
                p.seconds,
                significant(p.errors.rmse),
                significant(p.errors.rel_mse),
                p.errors.region_mae.map_or_else(String::new, |v| format!(
                    "<td class=\"n\">{}</td>",
                    significant(v)
                )),
            );
        }
    }
    let _ = writeln!(h, "</table>\n</details>");

    let _ = writeln!(
        h,
        "<h2>Error images</h2>\n<p class=\"note\">Per pixel |image − reference|, averaged \
         over the channels, on one logarithmic scale for every method: {} decades up to {} \
         (the 99th percentile of all of them, rounded up); pixels outside it are clipped.</p>",
        super::sheet::ERROR_DECADES,
        error_max
    );
    for m in &report.methods {
        let _ = writeln!(
            h,
            "<figure><img src=\"{}\" alt=\"{} error image\"></figure>",
            files::error(m.method),
            m.method.name(),
        );
    }
    let _ = writeln!(
        h,
        "<p class=\"note\">Written by caustic {}.</p>\n</body>\n</html>",
        env!("CARGO_PKG_VERSION")
    );
    h
}
