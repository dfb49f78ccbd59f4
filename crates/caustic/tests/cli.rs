//! The `caustic` command as a user runs it: outputs, exit codes and diagnostics.

mod common;

use common::{caustic, stderr, temp_dir};
use std::path::{Path, PathBuf};

fn scenes_dir() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes")
}

#[test]
fn render_without_a_scene_writes_the_default_picture_in_the_current_directory() {
    let dir = temp_dir("cli-default");
    let o = caustic(
        &dir,
        &["render", "--width", "32", "--height", "32", "--spp", "1"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let png = dir.join("caustic.png");
    let img = std::fs::read(&png).unwrap();
    assert_eq!(&img[1..4], b"PNG");
    // One summary line with the time and rates, no progress bar (stderr is not a terminal).
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("samples/s") && err.contains("rays/s"), "{err}");
}

#[test]
fn every_output_format_is_written_and_quiet_prints_nothing() {
    let dir = temp_dir("cli-formats");
    let scene = scenes_dir().join("cornell-spheres.toml");
    let o = caustic(
        &dir,
        &[
            "render",
            scene.to_str().unwrap(),
            "--width",
            "24",
            "--height",
            "16",
            "--spp",
            "2",
            "--threads",
            "1",
            "--seed",
            "3",
            "-o",
            "a.png",
            "-o",
            "a.exr",
            "-o",
            "a.hdr",
            "-o",
            "a.pfm",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    for f in ["a.png", "a.exr", "a.hdr", "a.pfm"] {
        let (w, h, _) = caustic_core::image_io::read_image(&dir.join(f)).unwrap();
        assert_eq!((w, h), (24, 16), "{f}");
    }
}

#[test]
fn every_integrator_renders_and_an_unknown_one_is_a_clear_error() {
    let dir = temp_dir("cli-integrators");
    for integrator in ["whitted", "path", "photon"] {
        let o = caustic(
            &dir,
            &[
                "render",
                "--integrator",
                integrator,
                "--width",
                "16",
                "--height",
                "16",
                "--spp",
                "1",
            ],
        );
        assert!(o.status.success(), "{integrator}: {}", stderr(&o));
        // The photon mapper says what its photon pass stored and what each part cost.
        assert_eq!(
            stderr(&o).contains("photon pass: 200000 global and 1000000 caustic photons emitted"),
            integrator == "photon",
            "{integrator}: {}",
            stderr(&o)
        );
    }
    let o = caustic(&dir, &["render", "--integrator", "radiosity"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("expected one of: whitted, path, photon"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_flags_exit_with_code_2() {
    let dir = temp_dir("cli-flags");
    for args in [
        &["render", "--spp", "0"][..],
        &["render", "--width", "-3"],
        &["render", "--threads", "0"],
        &["render", "-o", "picture.jpg"],
        &["render", "missing-scene.toml"],
        &["check"],
    ] {
        let o = caustic(&dir, args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).is_empty());
    }
    assert!(!dir.join("picture.jpg").exists());
}

#[test]
fn a_bad_scene_names_file_line_and_column() {
    let dir = temp_dir("cli-bad-scene");
    let text = std::fs::read_to_string(scenes_dir().join("cornell-spheres.toml"))
        .unwrap()
        .replace("radius = 0.4", "radius = -0.4");
    std::fs::write(dir.join("bad.toml"), &text).unwrap();
    let line = text
        .lines()
        .position(|l| l.contains("radius = -0.4"))
        .unwrap()
        + 1;
    for cmd in ["render", "check"] {
        let o = caustic(&dir, &[cmd, "bad.toml"]);
        assert_eq!(o.status.code(), Some(2));
        let err = stderr(&o);
        assert!(err.starts_with(&format!("bad.toml:{line}:")), "{err}");
        assert!(err.contains("radius"), "{err}");
    }
    assert!(
        !dir.join("caustic.png").exists(),
        "nothing written on bad input"
    );
}

#[test]
fn check_prints_what_the_scene_holds() {
    let dir = temp_dir("cli-check");
    let scene = scenes_dir().join("cornell-spheres.toml");
    let o = caustic(&dir, &["check", scene.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    for expected in [
        "objects    8",
        "triangles  12",
        "spheres    2",
        "2 emissive",
        "bounds",
    ] {
        assert!(out.contains(expected), "{expected:?} missing from:\n{out}");
    }
}

#[test]
fn the_scene_file_is_never_overwritten() {
    let dir = temp_dir("cli-overwrite");
    let text = std::fs::read_to_string(scenes_dir().join("cornell-spheres.toml")).unwrap();
    std::fs::write(dir.join("scene.pfm"), &text).unwrap();
    let o = caustic(&dir, &["render", "scene.pfm", "-o", "scene.pfm"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(dir.join("scene.pfm")).unwrap(),
        text
    );
}

#[test]
fn a_model_file_renders_directly_with_a_framing_camera_and_default_light() {
    let dir = temp_dir("cli-model");
    std::fs::write(
        dir.join("tri.obj"),
        "v -1 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 -1\nf 1 2 3\nf 1 2 4\n",
    )
    .unwrap();
    let o = caustic(
        &dir,
        &[
            "render", "tri.obj", "--spp", "1", "--width", "8", "--height", "8", "-o", "tri.png",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("no camera") && err.contains("no lights"),
        "{err}"
    );
    assert!(dir.join("tri.png").exists());
    let o = caustic(&dir, &["check", "tri.obj"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("bytes per triangle"));
}

#[test]
fn photons_draws_the_photon_maps() {
    let dir = temp_dir("cli-photons");
    let o = caustic(
        &dir,
        &[
            "photons",
            "--photons",
            "2000",
            "--shadow-photons",
            "-o",
            "p.png",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, rgb) = caustic_core::image_io::read_image(&dir.join("p.png")).unwrap();
    assert_eq!((w, h), (256, 256));
    let lit = rgb.chunks(3).filter(|p| p.iter().any(|&c| c > 0.5)).count();
    assert!(lit > 500, "only {lit} photon pixels");
    // Shadow photons are drawn red: some pixels are red and not white.
    let red = rgb
        .chunks(3)
        .filter(|p| p[0] > 0.5 && p[1] < 0.1 && p[2] < 0.1)
        .count();
    assert!(red > 10, "no shadow photons drawn");
    assert!(
        stderr(&o).contains("photons stored: global") && !stderr(&o).contains("drawn)"),
        "2000 photons a map are all drawn: {}",
        stderr(&o)
    );

    // The scene's own maps (1M caustic photons) are thinned to one photon per 8 pixels.
    let o = caustic(&dir, &["photons", "-o", "full.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("drawn)"), "{}", stderr(&o));
    let (_, _, rgb) = caustic_core::image_io::read_image(&dir.join("full.png")).unwrap();
    let lit = rgb.chunks(3).filter(|p| p.iter().any(|&c| c > 0.5)).count();
    assert!(
        lit < 3 * 256 * 256 / 8,
        "{lit} of {} pixels lit: the picture is a wash",
        256 * 256
    );
}

#[test]
fn every_integrator_renders_a_scene_with_media() {
    let dir = temp_dir("cli-media");
    let scene = scenes_dir().join("fog-cornell.toml");
    let scene = scene.to_str().unwrap();
    let small = ["--width", "8", "--height", "8", "--spp", "1"];
    for integrator in ["whitted", "path", "photon", "sppm", "bdpt", "vcm"] {
        let mut args = vec!["render", scene, "--integrator", integrator, "-o", "fog.png"];
        args.extend(small);
        let o = caustic(&dir, &args);
        assert!(o.status.success(), "{integrator}: {}", stderr(&o));
    }
    let o = caustic(&dir, &["photons", scene, "-o", "photons.png"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("volume photons stored: volume "),
        "{}",
        stderr(&o)
    );
    let o = caustic(&dir, &["check", scene]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("media      1 (fog); outside the objects: fog"),
        "{out}"
    );
}

/// A constant `w` x `h` PFM environment map of radiance `rgb`.
fn write_constant_pfm(path: &Path, w: u32, h: u32, rgb: [f32; 3]) {
    let mut bytes = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    for _ in 0..w * h {
        for c in rgb {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn envmap_lights_a_model_in_place_of_its_default_lights() {
    let dir = temp_dir("cli-envmap");
    std::fs::write(dir.join("tri.obj"), "v -1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    write_constant_pfm(&dir.join("sky.pfm"), 8, 4, [0.5, 0.25, 1.0]);
    let render = |extra: &[&str]| {
        let mut args = vec![
            "render", "tri.obj", "--spp", "2", "--width", "16", "--height", "16", "-o", "out.pfm",
        ];
        args.extend_from_slice(extra);
        caustic(&dir, &args)
    };
    // The image's corner sees the map itself, exactly (a constant map interpolates to its
    // value), and nothing of the default background.
    for (extra, expected) in [
        (&["--envmap", "sky.pfm"][..], [0.5, 0.25, 1.0]),
        (
            &["--envmap", "sky.pfm", "--envmap-scale", "2"][..],
            [1.0, 0.5, 2.0],
        ),
    ] {
        let o = render(extra);
        assert!(o.status.success(), "{}", stderr(&o));
        let err = stderr(&o);
        assert!(
            err.contains("lit by the environment map") && !err.contains("no lights"),
            "{err}"
        );
        let (_, _, rgb) = caustic_core::image_io::read_image(&dir.join("out.pfm")).unwrap();
        assert_eq!(&rgb[..3], &expected[..], "{extra:?}");
    }
    // Bad maps and values: exit 2 with the flag named.
    for (extra, says) in [
        (&["--envmap", "missing.pfm"][..], "missing.pfm"),
        (&["--envmap", "tri.obj"][..], "--envmap"),
        (
            &["--envmap", "sky.pfm", "--envmap-scale", "-1"][..],
            "--envmap-scale",
        ),
        (&["--envmap-scale", "2"][..], "--envmap"),
    ] {
        let o = render(extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{extra:?}: {}", stderr(&o));
    }
}
