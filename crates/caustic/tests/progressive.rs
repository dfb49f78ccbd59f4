//! Never lose a render: time limits, interrupts, checkpoints and resume, split and merge,
//! all through the real `caustic` binary.

mod common;

use caustic_core::checkpoint::read_state;
use common::{caustic, spawn, stderr, temp_dir};
use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// The raw accumulators of a render state (sums and counts, bit for bit).
fn film_bits(path: &Path) -> Vec<u8> {
    let state = read_state(path).unwrap();
    let mut raw = Vec::new();
    state.film.write_raw(&mut raw).unwrap();
    raw
}

const SMALL: [&str; 6] = ["--width", "24", "--height", "20", "--integrator", "path"];

fn args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["render"];
    v.extend_from_slice(&SMALL);
    v.extend_from_slice(extra);
    v
}

/// A 37-spp render with a time limit so short that it stops after its first pass, writing
/// `output` and the render state `checkpoint`.
fn cut_short(dir: &Path, output: &str, checkpoint: &str) -> std::process::Output {
    caustic(
        dir,
        &args(&[
            "--spp",
            "37",
            "--time-limit",
            "1ms",
            "-o",
            output,
            "--checkpoint",
            checkpoint,
        ]),
    )
}

/// A render far too long to finish during a test (100000 spp), for interrupting.
fn endless<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "render", "--spp", "100000", "--width", "12", "--height", "10",
    ];
    v.extend_from_slice(&["--integrator", "path"]);
    v.extend_from_slice(extra);
    v
}

#[test]
fn a_time_limited_render_resumed_equals_the_uninterrupted_one() {
    let dir = temp_dir("prog-resume");
    let full = caustic(
        &dir,
        &args(&["--spp", "37", "-o", "full.cstate", "-o", "full.exr"]),
    );
    assert!(full.status.success(), "{}", stderr(&full));
    // A limit this short stops after the first pass.
    let part = cut_short(&dir, "cut.exr", "cut.cstate");
    assert!(part.status.success(), "{}", stderr(&part));
    assert!(stderr(&part).contains("resume with"), "{}", stderr(&part));
    let state = read_state(&dir.join("cut.cstate")).unwrap();
    assert!(state.header.samples_done < 37);
    assert!(caustic_core::image_io::read_image(&dir.join("cut.exr")).is_ok());
    let resumed = caustic(&dir, &["render", "--resume", "cut.cstate"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(
        read_state(&dir.join("cut.cstate"))
            .unwrap()
            .header
            .samples_done,
        37
    );
    assert_eq!(
        film_bits(&dir.join("cut.cstate")),
        film_bits(&dir.join("full.cstate"))
    );
    let a = caustic_core::image_io::read_image(&dir.join("cut.exr")).unwrap();
    let b = caustic_core::image_io::read_image(&dir.join("full.exr")).unwrap();
    assert_eq!(a, b, "the resumed image equals the uninterrupted one");
}

#[test]
fn a_checkpoint_is_a_render_state_whatever_its_name() {
    // `--checkpoint run` used to fail: "cannot tell the image format".
    let dir = temp_dir("prog-checkpoint-name");
    let part = cut_short(&dir, "cut.png", "run");
    assert!(part.status.success(), "{}", stderr(&part));
    assert!(stderr(&part).contains("--resume run"), "{}", stderr(&part));
    assert!(read_state(&dir.join("run")).unwrap().header.samples_done < 37);
    let resumed = caustic(&dir, &["render", "--resume", "run", "--quiet"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert_eq!(
        read_state(&dir.join("run")).unwrap().header.samples_done,
        37
    );
}

#[test]
fn resume_refuses_another_render_and_says_what_differs() {
    let dir = temp_dir("prog-refuse");
    let o = caustic(
        &dir,
        &args(&["--spp", "4", "--seed", "1", "-o", "a.cstate"]),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = caustic(
        &dir,
        &args(&["--spp", "8", "--seed", "2", "--resume", "a.cstate"]),
    );
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("spp: 4") && err.contains("seed: 1"), "{err}");
    let o = caustic(&dir, &["render", "--resume", "missing.cstate"]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::write(
        dir.join("junk.cstate"),
        b"caustic-render-state 1\n99999\nxx",
    )
    .unwrap();
    let o = caustic(&dir, &["render", "--resume", "junk.cstate"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("junk.cstate"));
}

#[test]
fn parts_merged_equal_the_whole_render() {
    let dir = temp_dir("prog-parts");
    let whole = caustic(
        &dir,
        &args(&["--spp", "9", "-o", "whole.cstate", "-o", "whole.pfm"]),
    );
    assert!(whole.status.success(), "{}", stderr(&whole));
    // Parts rendered as separate processes, in parallel, like a farm would.
    let children: Vec<Child> = (1..=3)
        .map(|i| {
            let part = format!("{i}/3");
            let out = format!("part{i}.cstate");
            spawn(&dir, &args(&["--spp", "9", "--part", &part, "-o", &out]))
        })
        .collect();
    for child in children {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let merged = caustic(
        &dir,
        &[
            "merge",
            "part3.cstate",
            "part1.cstate",
            "part2.cstate",
            "-o",
            "merged.cstate",
            "-o",
            "merged.pfm",
        ],
    );
    assert!(merged.status.success(), "{}", stderr(&merged));
    assert_eq!(
        film_bits(&dir.join("merged.cstate")),
        film_bits(&dir.join("whole.cstate"))
    );
    assert_eq!(
        std::fs::read(dir.join("merged.pfm")).unwrap(),
        std::fs::read(dir.join("whole.pfm")).unwrap()
    );

    // Duplicates, gaps and foreign parts are refused; a gap is allowed when asked for.
    let dup = caustic(
        &dir,
        &[
            "merge",
            "part1.cstate",
            "part1.cstate",
            "part2.cstate",
            "-o",
            "x.exr",
        ],
    );
    assert_eq!(dup.status.code(), Some(2));
    assert!(stderr(&dup).contains("given twice"), "{}", stderr(&dup));
    let gap = caustic(
        &dir,
        &["merge", "part1.cstate", "part3.cstate", "-o", "x.exr"],
    );
    assert_eq!(gap.status.code(), Some(2));
    assert!(
        stderr(&gap).contains("missing parts: 2/3"),
        "{}",
        stderr(&gap)
    );
    let allowed = caustic(
        &dir,
        &[
            "merge",
            "part1.cstate",
            "part3.cstate",
            "--allow-partial",
            "-o",
            "x.exr",
        ],
    );
    assert!(allowed.status.success(), "{}", stderr(&allowed));
    assert!(stderr(&allowed).contains("missing parts: 2/3"));
    let other = caustic(
        &dir,
        &args(&[
            "--spp",
            "9",
            "--seed",
            "5",
            "--part",
            "2/3",
            "-o",
            "other.cstate",
        ]),
    );
    assert!(other.status.success());
    let foreign = caustic(
        &dir,
        &[
            "merge",
            "part1.cstate",
            "other.cstate",
            "part3.cstate",
            "-o",
            "x.exr",
        ],
    );
    assert_eq!(foreign.status.code(), Some(2));
    assert!(stderr(&foreign).contains("seed"), "{}", stderr(&foreign));
    assert!(!dir.join("x.exr.tmp").exists());
}

#[test]
fn sppm_resumed_and_merged_equal_the_whole_render_bit_for_bit() {
    let dir = temp_dir("prog-sppm");
    let sppm = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["render", "--width", "24", "--height", "20"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(["--integrator", "sppm", "--spp", "7"].map(String::from));
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let run = |args: Vec<String>| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = caustic(&dir, &args);
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    run(sppm(&["-o", "whole.cstate", "-o", "whole.pfm"]));
    // Stopped after its first pass, then resumed.
    let cut = run(sppm(&[
        "--time-limit",
        "1ms",
        "-o",
        "cut.pfm",
        "--checkpoint",
        "cut.cstate",
    ]));
    assert!(stderr(&cut).contains("resume with"), "{}", stderr(&cut));
    assert_eq!(
        read_state(&dir.join("cut.cstate"))
            .unwrap()
            .header
            .samples_done,
        1
    );
    run(vec![
        "render".into(),
        "--resume".into(),
        "cut.cstate".into(),
    ]);
    let whole_bits = film_bits(&dir.join("whole.cstate"));
    assert!(
        read_state(&dir.join("whole.cstate"))
            .unwrap()
            .film
            .photon_pixels()
            .is_some()
    );
    assert_eq!(film_bits(&dir.join("cut.cstate")), whole_bits);
    assert_eq!(
        std::fs::read(dir.join("cut.pfm")).unwrap(),
        std::fs::read(dir.join("whole.pfm")).unwrap()
    );
    // Two parts, each tracing every photon but keeping its own pixels, then merged.
    for i in 1..=2 {
        run(sppm(&[
            "--part",
            &format!("{i}/2"),
            "-o",
            &format!("p{i}.cstate"),
        ]));
    }
    run([
        "merge",
        "p2.cstate",
        "p1.cstate",
        "-o",
        "m.cstate",
        "-o",
        "m.pfm",
    ]
    .map(String::from)
    .to_vec());
    assert_eq!(film_bits(&dir.join("m.cstate")), whole_bits);
    assert_eq!(
        std::fs::read(dir.join("m.pfm")).unwrap(),
        std::fs::read(dir.join("whole.pfm")).unwrap()
    );
}

/// Waits until `path` exists (the render has finished at least one pass).
fn wait_for(path: &Path, limit: Duration) {
    let start = Instant::now();
    while !path.exists() {
        assert!(start.elapsed() < limit, "{} never appeared", path.display());
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn sigint_stops_within_two_seconds_writes_everything_and_resumes_exactly() {
    let dir = temp_dir("prog-sigint");
    let long = [
        "--spp",
        "6000",
        "--width",
        "12",
        "--height",
        "10",
        "--integrator",
        "path",
    ];
    let mut render_args = vec!["render"];
    render_args.extend_from_slice(&long);
    render_args.extend_from_slice(&[
        "-o",
        "out.png",
        "-o",
        "out.exr",
        "--checkpoint",
        "run.cstate",
    ]);
    let child = spawn(&dir, &render_args);
    wait_for(&dir.join("run.cstate"), Duration::from_secs(30));
    let sent = Instant::now();
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    assert!(
        sent.elapsed() < Duration::from_secs(2),
        "took {:?}",
        sent.elapsed()
    );
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    for f in ["out.png", "out.exr"] {
        assert!(
            caustic_core::image_io::read_image(&dir.join(f)).is_ok(),
            "{f}"
        );
    }
    let state = read_state(&dir.join("run.cstate")).unwrap();
    assert!(state.header.samples_done > 0 && state.header.samples_done < 6000);

    let resumed = caustic(&dir, &["render", "--resume", "run.cstate", "--quiet"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let mut whole_args = vec!["render"];
    whole_args.extend_from_slice(&long);
    whole_args.extend_from_slice(&["-o", "whole.cstate", "--quiet"]);
    let whole = caustic(&dir, &whole_args);
    assert!(whole.status.success());
    assert_eq!(
        film_bits(&dir.join("run.cstate")),
        film_bits(&dir.join("whole.cstate"))
    );
}

#[test]
fn sigterm_exits_143_and_a_second_interrupt_ends_at_once_without_truncated_files() {
    let dir = temp_dir("prog-sigterm");
    let child = spawn(&dir, &endless(&["-o", "a.exr", "--checkpoint", "a.cstate"]));
    wait_for(&dir.join("a.cstate"), Duration::from_secs(30));
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));

    let child = spawn(&dir, &endless(&["-o", "b.exr", "--checkpoint", "b.cstate"]));
    wait_for(&dir.join("b.cstate"), Duration::from_secs(30));
    signal(&child, "INT");
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130));
    // Whatever was written is whole: every output that exists reads back.
    if dir.join("b.exr").exists() {
        assert!(caustic_core::image_io::read_image(&dir.join("b.exr")).is_ok());
    }
    assert!(read_state(&dir.join("b.cstate")).is_ok());
}

#[test]
fn requests_that_cannot_fit_are_refused_before_allocating() {
    let dir = temp_dir("prog-huge");
    let o = caustic(
        &dir,
        &[
            "render", "--width", "65536", "--height", "65536", "--spp", "1",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("GiB"), "{}", stderr(&o));
}

#[test]
fn preview_every_rewrites_the_output_while_the_render_runs() {
    let dir = temp_dir("prog-preview");
    let child = spawn(
        &dir,
        &endless(&["--preview-every", "50ms", "-o", "live.pfm"]),
    );
    // The preview appears long before a 100000-spp render could finish.
    wait_for(&dir.join("live.pfm"), Duration::from_secs(30));
    let first = caustic_core::image_io::read_image(&dir.join("live.pfm")).unwrap();
    let start = Instant::now();
    let mut changed = false;
    while start.elapsed() < Duration::from_secs(20) && !changed {
        std::thread::sleep(Duration::from_millis(100));
        if let Ok(now) = caustic_core::image_io::read_image(&dir.join("live.pfm")) {
            changed = now != first;
        }
    }
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    assert!(changed, "the preview was never rewritten");
}

#[test]
fn a_state_from_another_caustic_version_is_refused() {
    let dir = temp_dir("prog-version");
    let o = caustic(&dir, &args(&["--spp", "2", "-o", "v.cstate"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(dir.join("v.cstate")).unwrap();
    let version = env!("CARGO_PKG_VERSION");
    let old = format!("caustic_version = \"{version}\"");
    // Same length, so the header's byte count stays right.
    let new = format!("caustic_version = \"{}\"", "9".repeat(version.len()));
    let at = bytes
        .windows(old.len())
        .position(|w| w == old.as_bytes())
        .expect("the header names the version");
    let mut edited = bytes.clone();
    edited[at..at + old.len()].copy_from_slice(new.as_bytes());
    std::fs::write(dir.join("v.cstate"), edited).unwrap();
    let o = caustic(&dir, &["render", "--resume", "v.cstate"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("caustic version"), "{}", stderr(&o));
}

/// The shipped cornell-spheres scene with `photon` appended (a `[photon]` table), written
/// into `dir` as `scene.toml`.
fn photon_scene(dir: &Path, photon: &str) -> String {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cornell-spheres.toml");
    let text = std::fs::read_to_string(shipped).unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        format!("{text}\n[photon]\n{photon}\n"),
    )
    .unwrap();
    "scene.toml".to_string()
}

/// Waits up to `limit` for `child` to end; kills it (and fails) if it does not.
fn exit_within(mut child: Child, limit: Duration, what: &str) -> std::process::Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            let o = child.wait_with_output().unwrap();
            panic!("{what}: still running after {limit:?}\n{}", stderr(&o));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn a_signal_stops_the_photon_pass_within_two_seconds() {
    let dir = temp_dir("prog-photon-signal");
    // Twenty million photons: a minute or more of tracing in a debug build.
    let scene = photon_scene(&dir, "global_photons = 20000000\ncaustic_photons = 1000");
    let child = spawn(
        &dir,
        &[
            "render",
            &scene,
            "--integrator",
            "photon",
            "--width",
            "8",
            "--height",
            "8",
            "--spp",
            "1",
            "-o",
            "p.pfm",
        ],
    );
    // The handlers are installed before the scene is read; by now the photon pass runs.
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "TERM");
    let o = exit_within(
        child,
        Duration::from_secs(2),
        "after SIGTERM in the photon pass",
    );
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    // What it has (no samples) is written, with a state to resume from.
    assert_eq!(
        read_state(&dir.join("p.cstate"))
            .unwrap()
            .header
            .samples_done,
        0
    );
}

#[cfg(target_os = "linux")]
#[test]
fn photon_maps_that_cannot_fit_are_refused_before_tracing() {
    let dir = temp_dir("prog-photon-huge");
    let scene = photon_scene(
        &dir,
        "global_photons = 100000000\ncaustic_photons = 100000000\nshadow_photons = true",
    );
    // A 4 GiB address space (`ulimit -v`): the maps of 10^8 photons need several times that.
    let child = Command::new("sh")
        .args(["-c", "ulimit -v 4194304 && exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_caustic"))
        .args(["render", &scene, "--integrator", "photon", "--spp", "1"])
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let o = exit_within(
        child,
        Duration::from_secs(10),
        "a photon count that cannot fit",
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let text = stderr(&o);
    assert!(
        text.contains("global_photons") && text.contains("GiB"),
        "{text}"
    );
    assert!(!dir.join("caustic.png").exists());
}

#[test]
fn bdpt_and_vcm_resumed_and_merged_equal_the_whole_render_bit_for_bit() {
    for integrator in ["bdpt", "vcm"] {
        let dir = temp_dir(&format!("prog-{integrator}"));
        let render = |extra: &[&str]| -> Vec<String> {
            let mut v: Vec<String> = ["render", "--width", "24", "--height", "20"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            v.extend(["--integrator", integrator, "--spp", "5"].map(String::from));
            v.extend(extra.iter().map(|s| s.to_string()));
            v
        };
        let run = |args: Vec<String>| {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = caustic(&dir, &args);
            assert!(o.status.success(), "{integrator}: {}", stderr(&o));
            o
        };
        run(render(&["-o", "whole.cstate", "-o", "whole.pfm"]));
        // Stopped after its first pass, then resumed.
        let cut = run(render(&[
            "--time-limit",
            "1ms",
            "-o",
            "cut.pfm",
            "--checkpoint",
            "cut.cstate",
        ]));
        assert!(stderr(&cut).contains("resume with"), "{}", stderr(&cut));
        run(vec![
            "render".into(),
            "--resume".into(),
            "cut.cstate".into(),
        ]);
        let whole_bits = film_bits(&dir.join("whole.cstate"));
        assert_eq!(
            film_bits(&dir.join("cut.cstate")),
            whole_bits,
            "{integrator}"
        );
        // Two parts, each tracing every light path but keeping its own pixels' splats.
        for i in 1..=2 {
            run(render(&[
                "--part",
                &format!("{i}/2"),
                "-o",
                &format!("p{i}.cstate"),
            ]));
        }
        run([
            "merge",
            "p2.cstate",
            "p1.cstate",
            "-o",
            "m.cstate",
            "-o",
            "m.pfm",
        ]
        .map(String::from)
        .to_vec());
        assert_eq!(film_bits(&dir.join("m.cstate")), whole_bits, "{integrator}");
        assert_eq!(
            std::fs::read(dir.join("m.pfm")).unwrap(),
            std::fs::read(dir.join("whole.pfm")).unwrap(),
            "{integrator}"
        );
    }
}
