//! `caustic compare` as a user runs it, on a tiny image so that it takes a second: the
//! files it writes, the page's links, the reference cache, and bad input.

mod common;

use common::{caustic, stderr, temp_dir};
use std::path::{Path, PathBuf};

fn scene() -> String {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("scenes/cornell-spheres.toml")
        .display()
        .to_string()
}

/// `compare` on a 32x24 cornell-spheres with 2 spp and a cheap reference cached in `dir`.
fn compare(dir: &Path, extra: &[&str]) -> std::process::Output {
    compare_with(dir, Some("2"), "8", extra)
}

/// `compare` on a 32x24 cornell-spheres into `dir/out`, with `spp` per method (none: the
/// budget is in `extra`) and a reference of `reference_spp` cached in `dir/cache`.
fn compare_with(
    dir: &Path,
    spp: Option<&str>,
    reference_spp: &str,
    extra: &[&str],
) -> std::process::Output {
    let scene = scene();
    let mut args = vec![
        "compare",
        &scene,
        "--width",
        "32",
        "--height",
        "24",
        "--reference-spp",
        reference_spp,
        "--cache-dir",
        "cache",
        "-o",
        "out",
    ];
    if let Some(spp) = spp {
        args.extend_from_slice(&["--spp", spp]);
    }
    args.extend_from_slice(extra);
    caustic(dir, &args)
}

/// `render` of cornell-spheres at `width` x `height` and `spp` into `output` in `dir`,
/// quietly, with `extra` options.
fn render(dir: &Path, size: [&str; 2], spp: &str, output: &str, extra: &[&str]) {
    let scene = scene();
    let mut args = vec![
        "render", &scene, "--width", size[0], "--height", size[1], "--spp", spp, "-o", output,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = caustic(dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The values of every `src="..."` and `href="..."` attribute.
fn links(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').expect("attribute closed");
            out.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    out
}

fn results(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("out/results.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn every_link_of_the_page_names_a_file_in_the_directory() {
    let dir = temp_dir("compare-links");
    let o = compare(&dir, &["--region", "16,14,8,6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.join("out");
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let links = links(&html);
    for link in &links {
        assert!(
            !link.contains(':') && !link.starts_with('/') && !link.contains(".."),
            "not a relative link into the directory: {link}"
        );
        assert!(
            out.join(link).is_file(),
            "index.html names a missing file: {link}"
        );
    }
    // The page shows the sheet, the plot and an error image per method, and links both
    // formats of every image.
    for name in [
        "contact-sheet.png",
        "convergence.svg",
        "convergence.png",
        "reference.png",
        "reference.exr",
        "results.json",
    ] {
        assert!(links.iter().any(|l| l == name), "{name} not linked");
    }
    for method in ["whitted", "path", "photon", "sppm"] {
        for suffix in [".png", ".exr", "-error.png"] {
            let name = format!("{method}{suffix}");
            assert!(links.contains(&name), "{name} not linked");
        }
        assert!(
            html.contains(&format!("<td>{method}</td>")),
            "{method} not in the table"
        );
    }
    assert!(html.contains("region MAE"));
    let svg = std::fs::read_to_string(out.join("convergence.svg")).unwrap();
    assert!(svg.contains(">render time (seconds)</text>"), "{svg}");
    // Images have the render's size; pictures are enlarged for their labels.
    let (w, h, _) = caustic_core::image_io::read_image(&out.join("photon.exr")).unwrap();
    assert_eq!((w, h), (32, 24));
    let sheet = caustic_core::image_io::read_image(&out.join("contact-sheet.png")).unwrap();
    assert!(sheet.0 > 4 * 200, "the sheet is {}x{}", sheet.0, sheet.1);
    // Every number is there: a curve per method ending at the final image.
    let r = results(&dir);
    let methods = r["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 4);
    for m in methods {
        assert_eq!(m["spp"], 2);
        let curve = m["curve"].as_array().unwrap();
        assert_eq!(curve.len(), 2, "{m}");
        assert_eq!(curve[1]["errors"], m["errors"]);
        assert!(m["errors"]["rmse"].as_f64().unwrap() > 0.0);
        assert!(m["errors"]["region_mae"].as_f64().is_some());
    }
}

#[test]
fn the_reference_is_rendered_once_then_taken_from_the_cache() {
    let dir = temp_dir("compare-cache");
    let o = compare(&dir, &["--methods", "whitted"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("rendering the reference"),
        "{}",
        stderr(&o)
    );
    let cached: Vec<PathBuf> = std::fs::read_dir(dir.join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(cached.len(), 1, "{cached:?}");
    assert!(cached[0].to_str().unwrap().ends_with("-32x24-8spp.exr"));
    let first = results(&dir);
    let o = compare(&dir, &["--methods", "whitted"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !stderr(&o).contains("rendering the reference"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("from the cache"), "{}", stderr(&o));
    // The same reference, so the same (deterministic) errors.
    assert_eq!(
        first["methods"][0]["errors"],
        results(&dir)["methods"][0]["errors"]
    );
    // Another reference sample count is another cache entry.
    let o = compare_with(&dir, Some("1"), "4", &["--methods", "whitted"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(dir.join("cache")).unwrap().count(), 2);
}

#[test]
fn a_reference_equal_to_the_render_has_no_error() {
    // `render` with the same settings gives the same pixels as compare's path render.
    let dir = temp_dir("compare-own-reference");
    render(
        &dir,
        ["32", "24"],
        "2",
        "ref.exr",
        &["--integrator", "path"],
    );
    let o = compare(
        &dir,
        &["--methods", "path,whitted", "--reference", "ref.exr"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = results(&dir);
    assert_eq!(r["methods"][0]["method"], "path");
    assert_eq!(r["methods"][0]["errors"]["rmse"], 0.0);
    assert_eq!(r["methods"][0]["errors"]["rel_mse"], 0.0);
    assert!(r["methods"][1]["errors"]["rmse"].as_f64().unwrap() > 0.0);
    assert!(r["reference"].as_str().unwrap().contains("ref.exr"));
    assert!(
        !dir.join("cache").exists(),
        "a given reference needs no cache"
    );
}

#[test]
fn equal_time_renders_until_the_time_is_spent() {
    let dir = temp_dir("compare-time");
    let o = compare(&dir, &["--methods", "whitted,path", "--time", "0.2s"]);
    // --spp and --time exclude each other; the helper passes --spp, so drop it here.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = compare_with(
        &dir,
        None,
        "8",
        &["--methods", "whitted,path", "--time", "0.2s"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for m in results(&dir)["methods"].as_array().unwrap() {
        assert!(m["seconds"].as_f64().unwrap() >= 0.2, "{m}");
        assert!(m["spp"].as_u64().unwrap() > 2, "{m}");
    }
}

#[test]
fn bad_input_exits_2_with_a_message_and_writes_nothing() {
    let dir = temp_dir("compare-bad");
    std::fs::write(dir.join("notes.txt"), "not a directory").unwrap();
    render(&dir, ["16", "16"], "1", "small.exr", &[]);
    let cases: &[(&[&str], &str)] = &[
        (
            &["--methods", "whitted,raytrace"],
            "unknown method 'raytrace'",
        ),
        (&["--methods", "path,path"], "listed twice"),
        (&["--region", "1,2,3"], "not a region"),
        (&["--region", "a,b,c,d"], "not a region"),
        (&["--region", "0,0,0,4"], "empty"),
        (&["--region", "30,20,8,8"], "leaves the 32x24 image"),
        (&["--reference", "missing.exr"], "missing.exr"),
        (
            &["--reference", "small.exr"],
            "the reference is 16x16 but the renders are 32x24",
        ),
        (&["--reference", "notes.txt"], "notes.txt"),
        (&["--time", "soon"], "not a duration"),
    ];
    for (extra, message) in cases {
        let o = compare(&dir, extra);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(message), "{extra:?}: {err}");
        assert!(!err.contains("panicked"), "{extra:?}: {err}");
        assert!(!dir.join("out").join("index.html").exists(), "{extra:?}");
    }
    // A reference inside the output directory, named like an output, would be overwritten.
    std::fs::create_dir_all(dir.join("out")).unwrap();
    render(&dir, ["32", "24"], "1", "out/path.exr", &[]);
    let before = std::fs::read(dir.join("out/path.exr")).unwrap();
    let o = compare(&dir, &["--reference", "out/path.exr"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("copy the reference elsewhere"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(dir.join("out/path.exr")).unwrap(), before);
    let scene = scene();
    let o = caustic(
        &dir,
        &["compare", &scene, "-o", "notes.txt", "--methods", "x"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = caustic(
        &dir,
        &[
            "compare",
            &scene,
            "--width",
            "8",
            "--height",
            "8",
            "-o",
            "notes.txt",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a directory"), "{}", stderr(&o));
    let o = caustic(&dir, &["compare", "nowhere.toml", "-o", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nowhere.toml"), "{}", stderr(&o));
}
