//! Feature buffers (`caustic render --aovs`): albedo, normal and depth of the first hit in
//! a multi-layer EXR, exact on surfaces of known albedo, orientation and distance; the same
//! for every integrator; resumed and merged bit for bit; and no change at all without the
//! flag.

mod common;

use caustic_core::checkpoint::read_state;
use common::{caustic, stderr, temp_dir};
use std::collections::BTreeMap;
use std::path::Path;

/// Every channel of an EXR's first layer by name, as `f32` planes.
fn exr_channels(path: &Path) -> BTreeMap<String, Vec<f32>> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap_or_else(|e| panic!("{} reads back: {e}", path.display()));
    image
        .layer_data
        .channel_data
        .list
        .iter()
        .map(|c| {
            let values = c.sample_data.values_as_f32().collect();
            (c.name.to_string(), values)
        })
        .collect()
}

/// A camera at z = 5 looking down -z at a diffuse square at z = 2 (3 in front of it),
/// facing the camera; `half` is the square's half-width (large: it fills the image; small:
/// the background shows around it).
fn plane_scene(dir: &Path, half: f32, albedo: [f32; 3]) -> String {
    let text = format!(
        r#"
[camera]
eye = [0, 0, 5]
look_at = [0, 0, 0]
up = [0, 1, 0]
fov = 40
width = 16
height = 12

[render]
integrator = "path"
spp = 4

[materials.wall]
type = "diffuse"
albedo = [{a0}, {a1}, {a2}]

[[objects]]
type = "quad"
corners = [[-{h}, -{h}, 2], [{h}, -{h}, 2], [{h}, {h}, 2], [-{h}, {h}, 2]]
facing = [0, 0, 1]
material = "wall"

[[lights]]
type = "point"
position = [0, 0, 4]
intensity = [1, 1, 1]
"#,
        a0 = albedo[0],
        a1 = albedo[1],
        a2 = albedo[2],
        h = half
    );
    let path = dir.join("plane.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

const CHANNELS: [&str; 10] = [
    "B", "G", "R", "albedo.B", "albedo.G", "albedo.R", "depth.Z", "normal.X", "normal.Y",
    "normal.Z",
];

#[test]
fn a_plane_of_known_albedo_normal_and_distance_fills_the_feature_layers() {
    let dir = temp_dir("aov-plane");
    let albedo = [0.2f32, 0.5, 0.7];
    let scene = plane_scene(&dir, 10.0, albedo);
    let o = caustic(
        &dir,
        &["render", &scene, "--aovs", "-o", "p.exr", "--quiet"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ch = exr_channels(&dir.join("p.exr"));
    // The documented names, and nothing else (the file lists them sorted).
    let names: Vec<&str> = ch.keys().map(String::as_str).collect();
    let mut documented = caustic_core::image_io::FEATURE_EXR_CHANNELS.to_vec();
    documented.sort_unstable();
    assert_eq!(names, documented);
    assert_eq!(names, CHANNELS);
    let pixels = 16 * 12;
    for (k, name) in ["albedo.R", "albedo.G", "albedo.B"].iter().enumerate() {
        // Every sample sees the same albedo: the mean is that value exactly.
        assert!(
            ch[*name].iter().all(|&v| v == albedo[k]),
            "{name}: {:?}",
            &ch[*name][..4]
        );
        assert_eq!(ch[*name].len(), pixels);
    }
    for (name, want) in [("normal.X", 0.0), ("normal.Y", 0.0), ("normal.Z", 1.0)] {
        assert!(
            ch[name].iter().all(|&v| (v - want).abs() < 1e-6),
            "{name}: {:?}",
            &ch[name][..4]
        );
    }
    // Planar depth: 3 in every pixel (the quad is perpendicular to the optical axis).
    assert!(
        ch["depth.Z"].iter().all(|&d| (d - 3.0).abs() < 1e-5),
        "{:?}",
        &ch["depth.Z"][..4]
    );
    // The beauty is lit (the point light faces the plane), so R, G, B are not the albedo.
    assert!(ch["R"].iter().all(|&v| v > 0.0));
}

#[test]
fn the_background_has_no_albedo_no_normal_and_infinite_depth() {
    let dir = temp_dir("aov-background");
    // A square 0.5 wide at distance 3 covers the middle of the 40-degree view only.
    let scene = plane_scene(&dir, 0.25, [1.0, 1.0, 1.0]);
    let o = caustic(
        &dir,
        &["render", &scene, "--aovs", "-o", "b.exr", "--quiet"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ch = exr_channels(&dir.join("b.exr"));
    let corner = 0; // the top-left pixel sees past the square
    let centre = 6 * 16 + 8;
    assert_eq!(ch["albedo.G"][corner], 0.0);
    assert_eq!(ch["normal.Z"][corner], 0.0);
    assert_eq!(ch["depth.Z"][corner], f32::INFINITY);
    assert_eq!(ch["albedo.G"][centre], 1.0);
    assert!((ch["depth.Z"][centre] - 3.0).abs() < 1e-5);
    // Depth is the mean over the samples that hit: finite wherever any did, and never
    // drawn towards the eye by samples that missed.
    for (i, &d) in ch["depth.Z"].iter().enumerate() {
        let a = ch["albedo.G"][i];
        if a > 0.0 {
            assert!(
                (d - 3.0).abs() < 1e-5,
                "pixel {i}: depth {d} with albedo {a}"
            );
        } else {
            assert_eq!(d, f32::INFINITY, "pixel {i}");
        }
    }
    // Partly covered pixels average albedo over all samples: somewhere strictly between.
    assert!(ch["albedo.G"].iter().any(|&a| a > 0.0 && a < 1.0));
}

#[test]
fn every_integrator_gives_the_same_feature_buffers_and_its_own_beauty() {
    let dir = temp_dir("aov-integrators");
    let mut first: Option<BTreeMap<String, Vec<f32>>> = None;
    for integrator in ["whitted", "path", "photon", "sppm", "bdpt", "vcm"] {
        let out = format!("{integrator}.exr");
        let o = caustic(
            &dir,
            &[
                "render",
                "--integrator",
                integrator,
                "--spp",
                "3",
                "--width",
                "20",
                "--height",
                "16",
                "--aovs",
                "-o",
                &out,
                "--quiet",
            ],
        );
        assert!(o.status.success(), "{integrator}: {}", stderr(&o));
        let mut ch = exr_channels(&dir.join(&out));
        for c in ["R", "G", "B"] {
            ch.remove(c);
        }
        match &first {
            None => first = Some(ch),
            Some(f) => assert!(*f == ch, "{integrator}'s features differ from whitted's"),
        }
    }
    // The cornell-spheres box: walls, a mirror and a glass ball, all seen.
    let f = first.unwrap();
    assert!(f["depth.Z"].iter().all(|d| d.is_finite() && *d > 0.0));
    // Glass and the mirror's tint are white; the red wall is not.
    assert!(f["albedo.R"].contains(&1.0));
    assert!(f["albedo.G"].iter().any(|&g| g < 0.1));
}

#[test]
fn without_the_flag_the_exr_is_the_beauty_alone_and_equal_to_the_layered_beauty() {
    let dir = temp_dir("aov-unchanged");
    let base = [
        "render", "--spp", "2", "--width", "20", "--height", "16", "--quiet",
    ];
    let mut plain = base.to_vec();
    plain.extend(["-o", "plain.exr", "-o", "plain.cstate"]);
    let mut layered = base.to_vec();
    layered.extend(["--aovs", "-o", "layered.exr", "-o", "layered.cstate"]);
    for args in [&plain, &layered] {
        let o = caustic(&dir, args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let p = exr_channels(&dir.join("plain.exr"));
    let l = exr_channels(&dir.join("layered.exr"));
    assert_eq!(p.keys().collect::<Vec<_>>(), ["B", "G", "R"]);
    for c in ["R", "G", "B"] {
        assert!(
            p[c] == l[c],
            "channel {c}: the feature pass changed the beauty"
        );
    }
    // caustic's own reader takes the beauty of a layered file.
    let (_, _, rgb_plain) = caustic_core::image_io::read_image(&dir.join("plain.exr")).unwrap();
    let (_, _, rgb_layered) = caustic_core::image_io::read_image(&dir.join("layered.exr")).unwrap();
    assert_eq!(rgb_plain, rgb_layered);
    // A state without features has no `aovs` line and the old length.
    let text = std::fs::read(dir.join("plain.cstate")).unwrap();
    assert!(!String::from_utf8_lossy(&text).contains("aovs"));
    let state = read_state(&dir.join("plain.cstate")).unwrap();
    assert!(!state.header.aovs && !state.film.has_features());
    assert!(read_state(&dir.join("layered.cstate")).unwrap().header.aovs);
}

const SMALL: [&str; 6] = ["--width", "24", "--height", "20", "--integrator", "path"];

fn render_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["render"];
    v.extend_from_slice(&SMALL);
    v.extend_from_slice(extra);
    v
}

#[test]
fn a_resumed_render_with_features_equals_the_uninterrupted_one_bit_for_bit() {
    let dir = temp_dir("aov-resume");
    let full = caustic(
        &dir,
        &render_args(&[
            "--spp",
            "37",
            "--aovs",
            "-o",
            "full.exr",
            "-o",
            "full.cstate",
        ]),
    );
    assert!(full.status.success(), "{}", stderr(&full));
    // So short a limit stops after the first pass.
    let cut = caustic(
        &dir,
        &render_args(&[
            "--spp",
            "37",
            "--aovs",
            "--time-limit",
            "1ms",
            "-o",
            "cut.exr",
            "--checkpoint",
            "cut.cstate",
        ]),
    );
    assert!(cut.status.success(), "{}", stderr(&cut));
    assert!(
        read_state(&dir.join("cut.cstate"))
            .unwrap()
            .header
            .samples_done
            < 37
    );
    // --aovs is taken from the state.
    let resumed = caustic(&dir, &["render", "--resume", "cut.cstate", "--quiet"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(
        std::fs::read(dir.join("cut.exr")).unwrap(),
        std::fs::read(dir.join("full.exr")).unwrap(),
        "the resumed multi-layer EXR equals the uninterrupted one"
    );
    let (a, b) = (
        read_state(&dir.join("cut.cstate")).unwrap(),
        read_state(&dir.join("full.cstate")).unwrap(),
    );
    assert_eq!(a.film, b.film);
}

#[test]
fn parts_with_features_merged_equal_the_whole_render_for_path_and_sppm() {
    for integrator in ["path", "sppm"] {
        let dir = temp_dir(&format!("aov-parts-{integrator}"));
        let common = [
            "render",
            "--width",
            "40",
            "--height",
            "20",
            "--spp",
            "3",
            "--integrator",
            integrator,
            "--aovs",
            "--quiet",
        ];
        let mut whole = common.to_vec();
        whole.extend(["-o", "whole.exr"]);
        let o = caustic(&dir, &whole);
        assert!(o.status.success(), "{}", stderr(&o));
        for i in 1..=3 {
            let (part, out) = (format!("{i}/3"), format!("part{i}.cstate"));
            let mut args = common.to_vec();
            args.extend(["--part", &part, "-o", &out]);
            let o = caustic(&dir, &args);
            assert!(o.status.success(), "{}", stderr(&o));
        }
        let o = caustic(
            &dir,
            &[
                "merge",
                "part2.cstate",
                "part3.cstate",
                "part1.cstate",
                "-o",
                "merged.exr",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            std::fs::read(dir.join("merged.exr")).unwrap(),
            std::fs::read(dir.join("whole.exr")).unwrap(),
            "{integrator}: merged parts equal the whole multi-layer EXR"
        );
    }
}

#[test]
fn parts_with_and_without_features_do_not_merge_and_an_old_state_resumes_without_them() {
    let dir = temp_dir("aov-mixed");
    for (i, aovs) in [(1, true), (2, false)] {
        let (part, out) = (format!("{i}/2"), format!("p{i}.cstate"));
        let mut args = render_args(&["--spp", "2", "--part", &part, "-o", &out, "--quiet"]);
        if aovs {
            args.push("--aovs");
        }
        let o = caustic(&dir, &args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = caustic(&dir, &["merge", "p1.cstate", "p2.cstate", "-o", "m.exr"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("feature buffers"), "{}", stderr(&o));

    // A state made without features (as every state before them) resumes as it was, and
    // refuses to gain features it has no samples of.
    let cut = caustic(
        &dir,
        &render_args(&["--spp", "9", "--time-limit", "1ms", "-o", "old.cstate"]),
    );
    assert!(cut.status.success(), "{}", stderr(&cut));
    let o = caustic(
        &dir,
        &["render", "--resume", "old.cstate", "--aovs", "--quiet"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no feature buffers"), "{}", stderr(&o));
    let o = caustic(&dir, &["render", "--resume", "old.cstate", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let state = read_state(&dir.join("old.cstate")).unwrap();
    assert_eq!(state.header.samples_done, 9);
    assert!(!state.film.has_features());
}

#[test]
fn aovs_need_an_exr_or_state_output_and_denoise_names_its_feature() {
    let dir = temp_dir("aov-flags");
    let o = caustic(&dir, &["render", "--spp", "1", "--aovs", "-o", "x.png"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(".exr"), "{}", stderr(&o));
    if !cfg!(feature = "oidn") {
        let o = caustic(&dir, &["render", "--spp", "1", "--denoise", "-o", "x.png"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("`oidn`"), "{}", stderr(&o));
        assert!(!dir.join("x.png").exists());
    }
}
