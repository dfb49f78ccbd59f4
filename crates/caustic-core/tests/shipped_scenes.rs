//! Every scene shipped in `scenes/` parses and renders with every integrator that exists,
//! the scenes with participating media and environment maps included.

use caustic_core::desc::IntegratorKind;
use caustic_core::film::Film;
use caustic_core::formats::load_scene_file;
use caustic_core::integrator::Integrator;
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;
use std::path::Path;

fn scene_files() -> Vec<std::path::PathBuf> {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes");
    let mut files = Vec::new();
    for dir in [root.clone(), root.join("report")] {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

#[test]
fn every_shipped_scene_renders_with_every_integrator() {
    let files = scene_files();
    assert!(files.len() >= 7, "{files:?}");
    for path in files {
        let mut desc = load_scene_file(&path).unwrap_or_else(|e| panic!("{e}"));
        desc.camera.width = 12;
        desc.camera.height = 9;
        // Small photon maps: this checks that the scenes work, not how they look.
        desc.render.photon.global_photons = 5_000;
        desc.render.photon.caustic_photons = 5_000;
        for kind in [
            IntegratorKind::Whitted,
            IntegratorKind::Path,
            IntegratorKind::Photon,
            IntegratorKind::Sppm,
            IntegratorKind::Bdpt,
            IntegratorKind::Vcm,
        ] {
            desc.render.integrator = kind;
            let scene = Scene::build(&desc);
            let integrator = Integrator::new(&scene, kind).unwrap();
            let mut film = Film::new(12, 9);
            let request = RenderRequest {
                spp: 2,
                samples: 0..2,
                seed: 1,
                threads: Some(1),
            };
            render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
            let mean = film.mean_color();
            assert!(
                mean.is_finite() && mean.max_element() > 0.0,
                "{}: {kind:?} gave {mean}",
                path.display()
            );
            assert_eq!(film.dropped_samples(), 0, "{}", path.display());
        }
    }
}

#[test]
fn the_shipped_gltf_sample_renders_with_its_camera_and_lights() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("scenes/models/cornell-box.gltf");
    let (mut desc, notes) = caustic_core::formats::load_model_scene(&path).unwrap();
    assert!(
        notes.iter().any(|n| n.contains("model's camera")),
        "{notes:?}"
    );
    assert!(desc.warnings.is_empty(), "{:?}", desc.warnings);
    desc.camera.width = 16;
    desc.camera.height = 16;
    let scene = Scene::build(&desc);
    assert!(
        scene.stats().area_lights > 0,
        "the emissive panel is a light"
    );
    let integrator = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let mut film = Film::new(16, 16);
    let request = RenderRequest {
        spp: 4,
        samples: 0..4,
        seed: 1,
        threads: Some(1),
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    // Red on the left, green on the right, as in the canonical box.
    let (left, right) = (film.pixel(0, 8), film.pixel(15, 8));
    assert!(left.r() > 2.0 * left.g(), "{left}");
    assert!(right.g() > 2.0 * right.r(), "{right}");
}
