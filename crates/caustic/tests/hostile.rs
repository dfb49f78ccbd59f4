//! Hostile input through the real binary: every malformed scene, OBJ/MTL model and render
//! state of `tests/corpus/` and the cases generated below (empty, binary, non-UTF-8,
//! truncated, deeply nested, missing, unreadable, special and self-referencing files) must
//! make `caustic` exit with 2 and a diagnostic that starts with the file it is about (with
//! `:LINE:COLUMN` where the input has lines), within a time limit, and never panic.
//!
//! Corpus formats:
//! - `scenes/*.toml`: first line `# expect: LINE:COLUMN message fragment` (also checked in
//!   process by `tests/scene_file.rs`); run as `caustic check FILE`.
//! - `objs/*.obj`: first line `# expect: [FILE:]LINE:COLUMN message fragment`, where FILE
//!   (an MTL beside it) is where the diagnostic points when it is not the OBJ itself and
//!   `0:0` means the whole file; run through a scene that uses the OBJ as a mesh (with the
//!   MTL materials when the OBJ names a `mtllib` or `usemtl`, else with a scene material).
//! - `states/expect.txt`: `NAME LINE:COLUMN message fragment` per render state (`0:0`: the
//!   whole file); each is run as `caustic render --resume FILE` and `caustic merge FILE`.
//! - `models/expect.txt`: the same for glTF and GLB files (JSON has no comments); each is
//!   run as `caustic check FILE`.
//! - `mitsuba/expect.txt` and `pbrt/expect.txt`: the same for Mitsuba 3 and pbrt-v4 scene
//!   files, run as `caustic check FILE`.
//!
//! Generated `.vdb` density grids (every 97th truncation of a file the OpenVDB library
//! wrote, a wrong signature, a huge grid count, a grid too large for `MAX_VOXELS`, a Blosc
//! frame of the wrong size) are read through a scene's grid medium and must point at the
//! `.vdb` file and its byte.
//!
//! Unreadable files (mode 000) are skipped where permissions do not stop reads (as root).

#[path = "../../caustic-core/tests/common/corpus.rs"]
mod corpus;

use corpus::{corpus, expectation, files_with_extension, parse_expectation};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use caustic_core::checkpoint::{RenderState, StateHeader, write_state};
use caustic_core::film::Film;

const BIN: &str = env!("CARGO_BIN_EXE_caustic");
/// A case still running after this long has hung.
const TIMEOUT: Duration = Duration::from_secs(10);
/// The corpus must hold at least this many distinct inputs.
const MIN_CASES: usize = 100;

/// Where the diagnostic must point: the first line of stderr starts with it.
#[derive(Debug, Clone)]
enum Where {
    /// `FILE:LINE:COLUMN: error: `.
    At(PathBuf, usize, usize),
    /// `FILE:LINE:COLUMN: error: ` with any line and column (both at least 1).
    Lined(PathBuf),
    /// `FILE: error: `: the problem concerns the whole file (missing, empty, binary data).
    Whole(PathBuf),
}

struct Case {
    name: String,
    category: &'static str,
    /// The argument lists to run (each must fail as `want` says), in `cwd`.
    runs: Vec<Vec<String>>,
    cwd: PathBuf,
    want: Where,
    fragment: String,
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A file name for a case name.
fn slug(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

/// The files of a corpus folder listed in its `expect.txt` (`NAME LINE:COLUMN fragment`,
/// `#` comments), checking that every file with one of `extensions` is listed.
fn manifest(dir: &Path, extensions: &[&str]) -> Vec<(String, corpus::Expectation)> {
    let text = std::fs::read_to_string(dir.join("expect.txt")).unwrap();
    let listed: Vec<(String, corpus::Expectation)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (name, expect) = l.split_once(' ').unwrap();
            (name.to_string(), parse_expectation(expect))
        })
        .collect();
    for ext in extensions {
        for file in files_with_extension(dir, ext) {
            let name = file.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                listed.iter().any(|(n, _)| *n == name),
                "{} is not in expect.txt",
                file.display()
            );
        }
    }
    listed
}

fn located(file: PathBuf, line: usize, col: usize) -> Where {
    if line == 0 {
        Where::Whole(file)
    } else {
        Where::At(file, line, col)
    }
}

/// A scene whose grid medium reads `vdb` (beside it).
fn vdb_scene(vdb: &str) -> String {
    format!(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\nfov = 40\n\
         width = 8\nheight = 8\n\n[media.smoke]\ntype = \"grid\"\ndensity = \"{vdb}\"\n\
         sigma_s = 1\n\n[materials.smoke]\ntype = \"boundary\"\nmedium = \"smoke\"\n\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"smoke\"\n"
    )
}

/// A scene with one white material and `objects` after it.
fn scene_with(objects: &str) -> String {
    format!(
        "[camera]\neye = [0, 1, 3.4]\nlook_at = [0, 1, 0]\nfov = 40\nwidth = 64\nheight = 64\n\n\
         [materials.white]\ntype = \"diffuse\"\nalbedo = 0.725\n\n{objects}"
    )
}

/// A scene whose one object is the mesh `file` (a TOML literal string, so no escapes).
fn mesh_scene(file: &Path, with_material: bool) -> String {
    let file = s(file);
    assert!(!file.contains('\''), "{file}");
    let material = if with_material {
        "material = \"white\"\n"
    } else {
        ""
    };
    scene_with(&format!(
        "[[objects]]\ntype = \"mesh\"\n{material}file = '{file}'\n"
    ))
}

/// The line (1-based) of the `file = ` line in [`mesh_scene`] text, and the column of its
/// value.
fn mesh_file_position(scene: &str) -> (usize, usize) {
    let line = scene
        .lines()
        .position(|l| l.starts_with("file = "))
        .unwrap();
    (line + 1, 8)
}

/// The line and column (1-based, in characters) where `bytes` stop being UTF-8.
fn utf8_error_position(bytes: &[u8]) -> (usize, usize) {
    let at = std::str::from_utf8(bytes).unwrap_err().valid_up_to();
    let valid = std::str::from_utf8(&bytes[..at]).unwrap();
    let line = valid.matches('\n').count() + 1;
    let start = valid.rfind('\n').map_or(0, |i| i + 1);
    (line, valid[start..].chars().count() + 1)
}

/// Deterministic junk.
fn junk(n: usize, mut seed: u64) -> Vec<u8> {
    (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 56) as u8
        })
        .collect()
}

fn write(path: &Path, bytes: impl AsRef<[u8]>) -> PathBuf {
    std::fs::write(path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path.to_path_buf()
}

/// Makes a FIFO with `mkfifo`; false where that is not possible here.
fn mkfifo(path: &Path) -> bool {
    Command::new("mkfifo")
        .arg(path)
        .status()
        .is_ok_and(|s| s.success())
}

/// Makes `path` unreadable; false where permissions do not stop reads (root).
#[cfg(unix)]
fn make_unreadable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o000)).unwrap();
    std::fs::read(path).is_err()
}

#[cfg(not(unix))]
fn make_unreadable(_: &Path) -> bool {
    false
}

#[cfg(unix)]
fn symlink(target: &Path, link: &Path) -> bool {
    std::os::unix::fs::symlink(target, link).is_ok()
}

#[cfg(not(unix))]
fn symlink(_: &Path, _: &Path) -> bool {
    false
}

// ---------------------------------------------------------------------------------------
// The cases.

struct Cases {
    tmp: PathBuf,
    list: Vec<Case>,
    skipped: Vec<String>,
}

impl Cases {
    fn check(&mut self, category: &'static str, name: &str, file: &Path, want: Where, f: &str) {
        self.list.push(Case {
            name: name.to_string(),
            category,
            runs: vec![vec!["check".into(), s(file)]],
            cwd: self.tmp.clone(),
            want,
            fragment: f.to_string(),
        });
    }

    /// A render state, run through `render --resume` and (unless `resume_only`) `merge`.
    fn state(&mut self, category: &'static str, name: &str, file: &Path, want: Where, f: &str) {
        self.state_runs(category, name, file, want, f, false);
    }

    fn state_runs(
        &mut self,
        category: &'static str,
        name: &str,
        file: &Path,
        want: Where,
        fragment: &str,
        resume_only: bool,
    ) {
        let mut runs = vec![vec!["render".into(), "--resume".into(), s(file)]];
        if !resume_only {
            let out = self.tmp.join(format!("merged-{}.png", slug(name)));
            runs.push(vec!["merge".into(), s(file), "-o".into(), s(&out)]);
        }
        self.list.push(Case {
            name: name.to_string(),
            category,
            runs,
            cwd: self.tmp.clone(),
            want,
            fragment: fragment.to_string(),
        });
    }

    fn skip(&mut self, name: &str, why: &str) {
        self.skipped.push(format!("{name}: {why}"));
    }

    // --- the corpus ---------------------------------------------------------------------

    fn scene_corpus(&mut self) {
        for file in files_with_extension(&corpus("scenes"), "toml") {
            let e = expectation(&file);
            let (line, col, fragment) = (e.line, e.column, e.fragment);
            let name = format!("scenes/{}", stem(&file));
            let want = located(file.clone(), line, col);
            self.check("scene file (corpus)", &name, &file, want, &fragment);
        }
    }

    fn obj_corpus(&mut self) {
        let dir = corpus("objs");
        std::fs::create_dir_all(self.tmp.join("objs")).unwrap();
        for obj in files_with_extension(&dir, "obj") {
            let text = String::from_utf8_lossy(&std::fs::read(&obj).unwrap()).into_owned();
            let e = expectation(&obj);
            let file = e.file.map_or_else(|| obj.clone(), |f| dir.join(f));
            let (line, col, fragment) = (e.line, e.column, e.fragment);
            let uses_mtl = text.contains("mtllib") || text.contains("usemtl");
            let scene = self.tmp.join("objs").join(format!("{}.toml", stem(&obj)));
            write(&scene, mesh_scene(&obj, !uses_mtl));
            let name = format!("objs/{}", stem(&obj));
            let category = if file == obj {
                "OBJ model (corpus)"
            } else {
                "MTL library (corpus)"
            };
            let want = located(file, line, col);
            let mut runs = vec![vec!["check".into(), s(&scene)]];
            if !uses_mtl {
                // Also read directly as a model (`caustic check model.obj`).
                runs.push(vec!["check".into(), s(&obj)]);
            }
            self.list.push(Case {
                name,
                category,
                runs,
                cwd: self.tmp.clone(),
                want,
                fragment,
            });
        }
    }

    fn state_corpus(&mut self) {
        let dir = corpus("states");
        let copies = self.tmp.join("states");
        std::fs::create_dir_all(&copies).unwrap();
        for (name, e) in manifest(&dir, &["cstate"]) {
            // A copy: a resumed render writes its checkpoint back to the state it read.
            let copy = copies.join(&name);
            std::fs::copy(dir.join(&name), &copy).unwrap();
            let want = located(copy.clone(), e.line, e.column);
            let case = format!("states/{name}");
            self.state("render state (corpus)", &case, &copy, want, &e.fragment);
        }
    }

    fn mitsuba_corpus(&mut self) {
        let dir = corpus("mitsuba");
        for (name, e) in manifest(&dir, &["xml"]) {
            let file = dir.join(&name);
            let want = located(file.clone(), e.line, e.column);
            let case = format!("mitsuba/{name}");
            self.check("Mitsuba scene (corpus)", &case, &file, want, &e.fragment);
        }
    }

    fn pbrt_corpus(&mut self) {
        let dir = corpus("pbrt");
        for (name, e) in manifest(&dir, &["pbrt"]) {
            let file = dir.join(&name);
            let want = located(file.clone(), e.line, e.column);
            let case = format!("pbrt/{name}");
            self.check("pbrt scene (corpus)", &case, &file, want, &e.fragment);
        }
    }

    fn ply_corpus(&mut self) {
        let dir = corpus("plys");
        for (name, e) in manifest(&dir, &["ply"]) {
            let file = dir.join(&name);
            let want = located(file.clone(), e.line, e.column);
            let case = format!("plys/{name}");
            self.check("PLY mesh (corpus)", &case, &file, want, &e.fragment);
        }
    }

    fn model_corpus(&mut self) {
        let dir = corpus("models");
        for (name, e) in manifest(&dir, &["gltf", "glb"]) {
            let file = dir.join(&name);
            let want = located(file.clone(), e.line, e.column);
            let case = format!("models/{name}");
            self.check("glTF model (corpus)", &case, &file, want, &e.fragment);
        }
    }

    // --- generated scene files ----------------------------------------------------------

    fn generated_scenes(&mut self) {
        const CAT: &str = "scene file (generated)";
        let dir = self.tmp.join("gen-scenes");
        std::fs::create_dir_all(&dir).unwrap();
        let valid = std::fs::read_to_string(
            Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
                .join("scenes/cornell-spheres.toml"),
        )
        .unwrap();

        let f = write(&dir.join("empty.toml"), "");
        self.check(
            CAT,
            "empty",
            &f,
            Where::Whole(f.clone()),
            "the scene file is empty",
        );
        let f = write(&dir.join("whitespace.toml"), " \n\t\r\n  \n");
        self.check(CAT, "whitespace only", &f, Where::Whole(f.clone()), "empty");
        let f = write(&dir.join("comments.toml"), "# a comment\n\n# another\n");
        let want = Where::At(f.clone(), 1, 1);
        self.check(CAT, "comments only", &f, want, "missing field `camera`");
        let f = write(&dir.join("bom.toml"), "\u{feff}");
        let want = Where::At(f.clone(), 1, 1);
        self.check(
            CAT,
            "byte-order mark only",
            &f,
            want,
            "missing field `camera`",
        );

        // Binary junk and non-UTF-8 text: the position of the first bad byte.
        for (name, bytes) in [
            ("binary junk", junk(4096, 1)),
            ("binary junk after a valid start", {
                let mut b = valid.as_bytes()[..300].to_vec();
                b.extend(junk(300, 2));
                b
            }),
            (
                "UTF-16 with a byte-order mark",
                b"\xff\xfe[\0c\0a\0m\0".to_vec(),
            ),
            ("Latin-1 in a string", {
                valid
                    .replacen(
                        "integrator = \"whitted\"",
                        "integrator = \"wh\u{e9}tted\"",
                        1,
                    )
                    .chars()
                    .map(|c| u8::try_from(c as u32).unwrap_or(b'?'))
                    .collect()
            }),
            ("non-UTF-8 in a comment", {
                let mut b = b"[camera] # \xc3\x28\n".to_vec();
                b.extend(valid.as_bytes());
                b
            }),
            ("truncated UTF-8 sequence at the end", {
                let mut b = valid.as_bytes().to_vec();
                b.extend(b"# \xe2\x82");
                b
            }),
            (
                "overlong UTF-8 encoding",
                b"[camera]\neye = \"\xc0\xaf\"\n".to_vec(),
            ),
            (
                "UTF-8 surrogate half",
                b"[camera]\nfov = 4\xed\xa0\x80\n".to_vec(),
            ),
        ] {
            let f = write(&dir.join(format!("{}.toml", slug(name))), &bytes);
            let (line, col) = utf8_error_position(&bytes);
            self.check(CAT, name, &f, Where::At(f.clone(), line, col), "not UTF-8");
        }

        // Text that is UTF-8 but not TOML.
        let ascii_junk: String = junk(2000, 3).iter().map(|b| char::from(b % 128)).collect();
        for (name, text) in [
            ("control characters", ascii_junk),
            ("NUL bytes", "[camera]\0\neye = [0, 1, 3.4]\n".to_string()),
            ("NUL in a key", valid.replacen("fov", "f\0v", 1)),
            (
                "a 1 MB line",
                format!("[camera]\n{} = 1\n", "k".repeat(1 << 20)),
            ),
            (
                "a 1 MB string",
                format!("[camera]\nx = \"{}\"\n", "s".repeat(1 << 20)),
            ),
            (
                "200000 lines before the error",
                format!("{}[camera]\nfov = nan\n", "# line\n".repeat(200_000)),
            ),
        ] {
            let f = write(&dir.join(format!("{}.toml", slug(name))), text);
            self.check(CAT, name, &f, Where::Lined(f.clone()), "");
        }

        // Truncated copies of a valid scene.
        for (name, cut_after, fragment) in [
            ("cut mid-table-header", "[materials.wh", "unclosed table"),
            (
                "cut mid-string",
                "integrator = \"whi",
                "invalid basic string",
            ),
            ("cut mid-array", "eye = [0, 1,", "unclosed array"),
            (
                "cut mid-array-of-tables header",
                "[[obj",
                "unclosed array table",
            ),
            ("cut mid-key", "[render]\nint", "key with no value"),
            ("cut after an equals sign", "[render]\nintegrator =", ""),
            ("cut mid-number", "fov = 4", ""),
            (
                "cut mid-nested-array",
                "corners = [[-1, 0, -1], [1,",
                "unclosed array",
            ),
        ] {
            let end = valid.find(cut_after).unwrap() + cut_after.len();
            let f = write(&dir.join(format!("{}.toml", slug(name))), &valid[..end]);
            self.check(CAT, name, &f, Where::Lined(f.clone()), fragment);
        }

        // Deep nesting: the TOML parser must refuse it, not overflow the stack.
        let n = 10_000;
        for (name, text) in [
            (
                "10000 nested arrays",
                format!("[camera]\neye = {}{}\n", "[".repeat(n), "]".repeat(n)),
            ),
            (
                "100000 nested arrays",
                format!(
                    "[camera]\neye = {}{}\n",
                    "[".repeat(10 * n),
                    "]".repeat(10 * n)
                ),
            ),
            (
                "10000 nested inline tables",
                format!("[camera]\neye = {}1{}\n", "{a = ".repeat(n), "}".repeat(n)),
            ),
            (
                "10000 nested arrays of inline tables",
                format!(
                    "[camera]\neye = {}1{}\n",
                    "[{a = ".repeat(n),
                    "}]".repeat(n)
                ),
            ),
            (
                "10000 unclosed arrays",
                format!("[camera]\neye = {}\n", "[".repeat(n)),
            ),
            (
                "10000-part dotted key",
                format!("[camera]\n{} = 1\n", vec!["a"; n].join(".")),
            ),
            (
                "10000-part table header",
                format!("[{}]\n", vec!["a"; n].join(".")),
            ),
            (
                "10000-part array-of-tables header",
                format!("[[{}]]\n", vec!["a"; n].join(".")),
            ),
            (
                "10000-part dotted key in an inline table",
                format!("[camera]\neye = {{ {} = 1 }}\n", vec!["a"; n].join(".")),
            ),
        ] {
            let f = write(&dir.join(format!("{}.toml", slug(name))), text);
            self.check(CAT, name, &f, Where::Lined(f.clone()), "");
        }

        // Missing, unreadable and special files.
        let f = dir.join("missing.toml");
        self.check(
            CAT,
            "missing",
            &f,
            Where::Whole(f.clone()),
            "cannot read the scene file",
        );
        let d = dir.join("a-directory.toml");
        std::fs::create_dir_all(&d).unwrap();
        self.check(
            CAT,
            "a directory",
            &d,
            Where::Whole(d.clone()),
            "cannot read the scene file",
        );
        let f = write(&dir.join("unreadable.toml"), &valid);
        if make_unreadable(&f) {
            self.check(
                CAT,
                "unreadable (mode 000)",
                &f,
                Where::Whole(f.clone()),
                "cannot read",
            );
        } else {
            self.skip(
                "unreadable scene",
                "permissions do not stop reads here (root)",
            );
        }
        let zero = Path::new("/dev/zero");
        if zero.exists() {
            let want = Where::Whole(zero.to_path_buf());
            self.check(CAT, "/dev/zero", zero, want, "not a regular file");
            let link = dir.join("zero.toml");
            if symlink(zero, &link) {
                let want = Where::Whole(link.clone());
                self.check(
                    CAT,
                    "a link to /dev/zero",
                    &link,
                    want,
                    "not a regular file",
                );
            }
        }
        let fifo = dir.join("fifo.toml");
        if mkfifo(&fifo) {
            self.check(
                CAT,
                "a FIFO",
                &fifo,
                Where::Whole(fifo.clone()),
                "not a regular file",
            );
        } else {
            self.skip("FIFO scene", "mkfifo failed");
        }
        let (a, b) = (dir.join("loop-a.toml"), dir.join("loop-b.toml"));
        if symlink(&b, &a) && symlink(&a, &b) {
            self.check(
                CAT,
                "a symlink loop",
                &a,
                Where::Whole(a.clone()),
                "cannot read",
            );
        }

        // Self-referencing: a scene whose mesh is the scene itself (through a link with the
        // extension of a model), a scene saved as a model, a special file as the mesh.
        let me = dir.join("self.toml");
        let link = dir.join("self-link.obj");
        if symlink(&me, &link) {
            write(&me, mesh_scene(&link, true));
            let want = Where::Whole(link.clone());
            self.check(
                CAT,
                "mesh is a link to the scene itself",
                &me,
                want,
                "no faces",
            );
        }
        let me = dir.join("scene-as-model.obj");
        write(&me, mesh_scene(&me, true));
        let want = Where::Whole(me.clone());
        self.check(
            CAT,
            "a scene saved as .obj, read as a model",
            &me,
            want,
            "no faces",
        );
        let mesh_case = |cases: &mut Self, name: &str, mesh: &Path, fragment: &str| {
            let text = mesh_scene(mesh, true);
            let (line, col) = mesh_file_position(&text);
            let scene = write(&dir.join(format!("{}.toml", slug(name))), &text);
            cases.check(
                CAT,
                name,
                &scene,
                Where::At(scene.clone(), line, col),
                fragment,
            );
        };
        mesh_case(
            self,
            "mesh missing",
            &dir.join("none.obj"),
            "cannot read the mesh",
        );
        let d = dir.join("dir.obj");
        std::fs::create_dir_all(&d).unwrap();
        mesh_case(self, "mesh is a directory", &d, "cannot read the mesh");
        let link = dir.join("zero.obj");
        if zero.exists() && symlink(zero, &link) {
            mesh_case(
                self,
                "mesh is a link to /dev/zero",
                &link,
                "not a regular file",
            );
        }
        let fifo = dir.join("fifo.obj");
        if mkfifo(&fifo) {
            mesh_case(self, "mesh is a FIFO", &fifo, "not a regular file");
        }
        let (a, b) = (dir.join("loop-a.obj"), dir.join("loop-b.obj"));
        if symlink(&b, &a) && symlink(&a, &b) {
            mesh_case(self, "mesh is a symlink loop", &a, "cannot read the mesh");
        }
        let f = write(
            &dir.join("unreadable.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        );
        if make_unreadable(&f) {
            mesh_case(
                self,
                "mesh unreadable (mode 000)",
                &f,
                "cannot read the mesh",
            );
        } else {
            self.skip(
                "unreadable mesh",
                "permissions do not stop reads here (root)",
            );
        }
    }

    // --- generated OBJ and MTL files ----------------------------------------------------

    fn generated_objs(&mut self) {
        const CAT: &str = "OBJ/MTL model (generated)";
        let dir = self.tmp.join("gen-objs");
        std::fs::create_dir_all(&dir).unwrap();
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        let obj_case =
            |cases: &mut Self, name: &str, bytes: &[u8], want: &dyn Fn(&Path) -> Where, f: &str| {
                let base = slug(name);
                let obj = write(&dir.join(format!("{base}.obj")), bytes);
                let uses_mtl = String::from_utf8_lossy(bytes).contains("mtllib");
                let scene = write(
                    &dir.join(format!("{base}.toml")),
                    mesh_scene(&obj, !uses_mtl),
                );
                cases.check(CAT, name, &scene, want(&obj), f);
            };
        obj_case(
            self,
            "empty OBJ",
            b"",
            &|o| Where::Whole(o.into()),
            "no faces",
        );
        let bytes = junk(4096, 4);
        let (l, c) = utf8_error_position(&bytes);
        obj_case(
            self,
            "binary OBJ",
            &bytes,
            &|o| Where::At(o.into(), l, c),
            "not UTF-8",
        );
        let bytes = format!("{tri}f 1 \u{fffd}\n").replace('\u{fffd}', "\u{1}");
        let mut bytes = bytes.into_bytes();
        let at = bytes.iter().position(|&b| b == 1).unwrap();
        bytes[at] = 0xff;
        obj_case(
            self,
            "non-UTF-8 OBJ",
            &bytes,
            &|o| Where::At(o.into(), 4, 5),
            "not UTF-8",
        );
        let line = format!("{tri}x {}\n", "y".repeat(1 << 20));
        obj_case(
            self,
            "OBJ with a 1 MB line",
            line.as_bytes(),
            &|o| Where::Whole(o.into()),
            "no faces",
        );
        let face: String = (1..=100_000).map(|i| format!(" {}", i % 3 + 1)).collect();
        let text = format!("{tri}f{face} 4\n");
        let col = text.lines().nth(3).unwrap().len();
        let want = move |o: &Path| Where::At(o.into(), 4, col);
        obj_case(
            self,
            "OBJ face of 100001 vertices, the last bad",
            text.as_bytes(),
            &want,
            "vertex index 4",
        );
        let text = format!("{}f 1 2 0\n", "v 0 0 0\n".repeat(100_000));
        let want = |o: &Path| Where::At(o.into(), 100_001, 7);
        obj_case(
            self,
            "OBJ of 100000 vertices, a face with index 0",
            text.as_bytes(),
            &want,
            "indices start at 1",
        );

        let zero = Path::new("/dev/zero");
        let link = dir.join("zero.mtl");
        if zero.exists() && symlink(zero, &link) {
            let text = format!("mtllib zero.mtl\nusemtl m\n{tri}f 1 2 3\n");
            let want = |o: &Path| Where::At(o.into(), 1, 8);
            obj_case(
                self,
                "mtllib is a link to /dev/zero",
                text.as_bytes(),
                &want,
                "not a regular file",
            );
        }
        let fifo = dir.join("fifo.mtl");
        if mkfifo(&fifo) {
            let text = format!("mtllib fifo.mtl\nusemtl m\n{tri}f 1 2 3\n");
            let want = |o: &Path| Where::At(o.into(), 1, 8);
            obj_case(
                self,
                "mtllib is a FIFO",
                text.as_bytes(),
                &want,
                "not a regular file",
            );
        }
        let latin1 = b"newmtl m\nKd 0.5 0.5 0.5 # caf\xe9\n";
        let mtl = write(&dir.join("latin1.mtl"), latin1);
        let (l, c) = utf8_error_position(latin1);
        let text = format!("mtllib latin1.mtl\nusemtl m\n{tri}f 1 2 3\n");
        let want = move |_: &Path| Where::At(mtl.clone(), l, c);
        obj_case(self, "non-UTF-8 MTL", text.as_bytes(), &want, "not UTF-8");
        let mtl = write(&dir.join("unreadable.mtl"), "newmtl m\n");
        if make_unreadable(&mtl) {
            let text = format!("mtllib unreadable.mtl\nusemtl m\n{tri}f 1 2 3\n");
            let want = |o: &Path| Where::At(o.into(), 1, 8);
            obj_case(
                self,
                "MTL unreadable (mode 000)",
                text.as_bytes(),
                &want,
                "cannot read the MTL",
            );
        } else {
            self.skip(
                "unreadable MTL",
                "permissions do not stop reads here (root)",
            );
        }
    }

    // --- generated OpenVDB grids -----------------------------------------------------------

    fn generated_vdbs(&mut self) {
        const CAT: &str = "OpenVDB grid (generated)";
        let dir = self.tmp.join("gen-vdb");
        std::fs::create_dir_all(&dir).unwrap();
        let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../caustic-core/tests/data/vdb");
        let ramp = std::fs::read(data.join("ramp.vdb")).unwrap();
        let tiles = std::fs::read(data.join("tiles.vdb")).unwrap();
        let case = |cases: &mut Cases, name: &str, bytes: &[u8], fragment: &str| {
            let vdb = write(&dir.join(format!("{}.vdb", slug(name))), bytes);
            let scene = dir.join(format!("{}.toml", slug(name)));
            write(&scene, vdb_scene(&format!("{}.vdb", slug(name))));
            cases.check(CAT, name, &scene, Where::Whole(vdb), fragment);
        };
        for at in (0..tiles.len()).step_by(97) {
            case(
                self,
                &format!("tiles.vdb cut at {at}"),
                &tiles[..at],
                "byte ",
            );
        }
        let patched = |at: usize, with: &[u8]| {
            let mut b = ramp.clone();
            b[at..at + with.len()].copy_from_slice(with);
            b
        };
        case(
            self,
            "vdb: flipped signature",
            &patched(1, b"b"),
            "byte 0: expected the OpenVDB signature",
        );
        case(
            self,
            "vdb: huge grid count",
            &patched(61, &u32::MAX.to_le_bytes()),
            "the file ends inside",
        );
        // The first root child's origin (-4096, 0, 0) moved to -2^30: 2^30 voxels across.
        let origin = ramp
            .windows(12)
            .position(|w| w == [0x00, 0xf0, 0xff, 0xff, 0, 0, 0, 0, 0, 0, 0, 0])
            .expect("the root child at (-4096, 0, 0)");
        let far = (-(1i32 << 30)).to_le_bytes();
        case(
            self,
            "vdb: huge dimensions",
            &patched(origin, &far),
            "at most 268435456",
        );
        // The first leaf's Blosc frame says it holds 2^32 - 1 bytes: after the leaf's mask
        // (64 bytes), the compression code (1) and the frame's length (8), 4 bytes in.
        let block = i64::from_le_bytes(ramp[108..116].try_into().unwrap()) as usize;
        let nbytes = block + 64 + 1 + 8 + 4;
        case(
            self,
            "vdb: Blosc frame of the wrong size",
            &patched(nbytes, &u32::MAX.to_le_bytes()),
            "the Blosc frame holds 4294967295 bytes",
        );
    }

    // --- generated render states ----------------------------------------------------------

    fn generated_states(&mut self) {
        const CAT: &str = "render state (generated)";
        let dir = self.tmp.join("gen-states");
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("missing.cstate");
        self.state(
            CAT,
            "missing",
            &f,
            Where::Whole(f.clone()),
            "cannot read the render state",
        );
        let d = dir.join("a-directory.cstate");
        std::fs::create_dir_all(&d).unwrap();
        self.state(
            CAT,
            "a directory",
            &d,
            Where::Whole(d.clone()),
            "cannot read the render state",
        );
        let zero = Path::new("/dev/zero");
        if zero.exists() {
            self.state(
                CAT,
                "/dev/zero",
                zero,
                Where::Whole(zero.into()),
                "not a regular file",
            );
        }
        let fifo = dir.join("fifo.cstate");
        if mkfifo(&fifo) {
            self.state(
                CAT,
                "a FIFO",
                &fifo,
                Where::Whole(fifo.clone()),
                "not a regular file",
            );
        }

        // Well-formed states written by caustic itself, that must still be refused.
        let header = StateHeader {
            caustic_version: env!("CARGO_PKG_VERSION").into(),
            scene: "<built-in>".into(),
            scene_hash: "0000000000000000".into(),
            integrator: "whitted".into(),
            spp: 4,
            seed: 0,
            width: 8,
            height: 8,
            part_index: 0,
            part_count: 1,
            samples_done: 2,
            seconds: 0.5,
            outputs: vec![s(&dir.join("out.png"))],
            exposure: 0.0,
            tonemap: "none".into(),
            aovs: false,
        };
        let save = |name: &str, h: &StateHeader| -> PathBuf {
            let file = dir.join(format!("{}.cstate", slug(name)));
            let film = Film::new(h.width, h.height);
            let state = RenderState {
                header: h.clone(),
                film,
            };
            write_state(&file, &state).unwrap();
            file
        };
        let h = StateHeader {
            caustic_version: "0.0.0-other".into(),
            ..header.clone()
        };
        let f = save("of another caustic version", &h);
        let want = Where::Whole(f.clone());
        self.state_runs(
            CAT,
            "of another caustic version",
            &f,
            want,
            "caustic version",
            true,
        );
        let f = save("of another scene", &header);
        let want = Where::Whole(f.clone());
        self.state_runs(CAT, "of another scene", &f, want, "the scene differs", true);
        // Its scene is the state itself: read as TOML, it fails at its first line.
        let own = dir.join("its-own-scene.cstate");
        let h = StateHeader {
            scene: s(&own),
            ..header.clone()
        };
        let f = save("its own scene", &h);
        assert_eq!(f, own);
        self.state_runs(CAT, "its own scene", &f, Where::Lined(f.clone()), "", true);
        let f = save("unreadable", &header);
        if make_unreadable(&f) {
            let want = Where::Whole(f.clone());
            self.state(
                CAT,
                "unreadable (mode 000)",
                &f,
                want,
                "cannot read the render state",
            );
        } else {
            self.skip(
                "unreadable render state",
                "permissions do not stop reads here (root)",
            );
        }
        // A state whose scene file is gone: the diagnostic names the scene it looked for.
        let gone = dir.join("gone.toml");
        let h = StateHeader {
            scene: s(&gone),
            ..header.clone()
        };
        let f = save("its scene is gone", &h);
        let want = Where::Whole(gone);
        self.state_runs(
            CAT,
            "its scene is gone",
            &f,
            want,
            "cannot read the scene file",
            true,
        );
    }
}

// ---------------------------------------------------------------------------------------
// Running.

/// Runs the binary with `args` in `cwd`; `None` when it had to be killed.
fn run(args: &[String], cwd: &Path, stderr_file: &Path) -> Option<(Option<i32>, String)> {
    let err = std::fs::File::create(stderr_file).unwrap();
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = String::from_utf8_lossy(&std::fs::read(stderr_file).unwrap()).into_owned();
    status.map(|s| (s.code(), stderr))
}

/// What is wrong with the outcome of one run, if anything.
fn judge(case: &Case, outcome: Option<(Option<i32>, String)>) -> Option<String> {
    let Some((code, stderr)) = outcome else {
        return Some(format!("hang: still running after {TIMEOUT:?}"));
    };
    if stderr.contains("panicked") {
        return Some(format!("panic:\n{stderr}"));
    }
    if code != Some(2) {
        return Some(format!("exit code {code:?}, expected 2; stderr:\n{stderr}"));
    }
    let first = stderr.lines().next().unwrap_or("");
    if first.is_empty() {
        return Some("no diagnostic on stderr".into());
    }
    let ok = match &case.want {
        Where::At(file, line, col) => {
            first.starts_with(&format!("{}:{line}:{col}: error: ", file.display()))
        }
        Where::Whole(file) => first.starts_with(&format!("{}: error: ", file.display())),
        Where::Lined(file) => first
            .strip_prefix(&format!("{}:", file.display()))
            .and_then(|rest| rest.split_once(": error: "))
            .and_then(|(pos, _)| pos.split_once(':'))
            .is_some_and(|(l, c)| {
                l.parse::<usize>().is_ok_and(|l| l > 0) && c.parse::<usize>().is_ok_and(|c| c > 0)
            }),
    };
    if !ok {
        return Some(format!(
            "expected a diagnostic at {:?}, got:\n{stderr}",
            case.want
        ));
    }
    if !first.contains(&case.fragment) {
        return Some(format!(
            "the diagnostic lacks {:?}:\n{stderr}",
            case.fragment
        ));
    }
    None
}

#[test]
fn hostile_inputs_exit_2_with_a_located_diagnostic() {
    let tmp = std::env::temp_dir().join(format!("caustic-hostile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).unwrap();
    let mut cases = Cases {
        tmp: tmp.clone(),
        list: Vec::new(),
        skipped: Vec::new(),
    };
    cases.scene_corpus();
    cases.obj_corpus();
    cases.state_corpus();
    cases.model_corpus();
    cases.mitsuba_corpus();
    cases.pbrt_corpus();
    cases.ply_corpus();
    cases.generated_scenes();
    cases.generated_objs();
    cases.generated_states();
    cases.generated_vdbs();

    let mut names = std::collections::HashSet::new();
    for c in &cases.list {
        assert!(
            names.insert((c.category, &c.name)),
            "two cases are named {}",
            c.name
        );
    }
    let mut by_category: BTreeMap<&str, usize> = BTreeMap::new();
    for c in &cases.list {
        *by_category.entry(c.category).or_default() += 1;
    }

    let start = Instant::now();
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let runs = AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get().clamp(2, 8));
    std::thread::scope(|scope| {
        for worker in 0..workers {
            let (cases, next, failures, runs, tmp) = (&cases.list, &next, &failures, &runs, &tmp);
            scope.spawn(move || {
                let stderr_file = tmp.join(format!("stderr-{worker}.txt"));
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    for args in &case.runs {
                        runs.fetch_add(1, Ordering::Relaxed);
                        let outcome = run(args, &case.cwd, &stderr_file);
                        if let Some(why) = judge(case, outcome) {
                            failures.lock().unwrap().push(format!(
                                "{} [{}] `caustic {}`: {why}",
                                case.name,
                                case.category,
                                args.join(" ")
                            ));
                        }
                    }
                }
            });
        }
    });

    let total = cases.list.len();
    eprintln!(
        "{total} hostile inputs ({} runs of the binary) in {:.2} s on {workers} threads:",
        runs.load(Ordering::Relaxed),
        start.elapsed().as_secs_f64()
    );
    for (category, n) in &by_category {
        eprintln!("  {n:4}  {category}");
    }
    for s in &cases.skipped {
        eprintln!("  skipped: {s}");
    }
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of {total} hostile inputs failed:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    assert!(
        total >= MIN_CASES,
        "only {total} hostile inputs, need {MIN_CASES}"
    );
    // Best effort: the unreadable files need their permissions back to be removed.
    #[cfg(unix)]
    for entry in walk(&tmp) {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&entry, std::fs::Permissions::from_mode(0o644));
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// Every file under `dir` (not following links).
#[cfg(unix)]
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                out.extend(walk(&p));
            } else if e.file_type().is_ok_and(|t| t.is_file()) {
                out.push(p);
            }
        }
    }
    out
}
