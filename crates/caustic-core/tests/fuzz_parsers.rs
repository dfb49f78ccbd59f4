//! A fuzzer on stable Rust: property-based, grammar-aware mutation of valid inputs for the
//! scene parser and the OBJ/MTL loader.
//!
//! Each case starts from a valid seed (a Cornell scene, a scene using every table and key,
//! an OBJ using every statement, an MTL using every key) and applies a few edits that keep
//! most of the structure: delete, duplicate, repeat or swap lines, replace a value or a word
//! with a token from the format's vocabulary (extreme numbers, NaN, wrong types, keys,
//! brackets, quotes), insert tokens or raw bytes (non-UTF-8 included), delete a range,
//! truncate. The properties: no panic, no hang (each input well under a second), and every
//! error is [`Error::Input`] with a diagnostic that names the file it is about and a line
//! within it; an accepted input holds only sane values (finite, in range, indices valid) and
//! builds into a scene.
//!
//! The default case count keeps CI short; run it long with, for example:
//!
//! ```text
//! CAUSTIC_FUZZ_CASES=200000 cargo test --test fuzz_parsers -- --nocapture
//! ```

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use caustic_core::desc::{SceneDesc, ShapeDesc};
use caustic_core::formats::{load_scene_file, obj};
use caustic_core::world::Scene;
use caustic_core::{Diagnostic, Error};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{TestCaseError, TestRunner};

/// Cases per property unless `CAUSTIC_FUZZ_CASES` says otherwise.
const DEFAULT_CASES: u32 = 300;
/// The longest one input may take (a hang, or a blow-up, beyond that).
const MAX_TIME: Duration = Duration::from_secs(5);

fn config() -> ProptestConfig {
    let cases = std::env::var("CAUSTIC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_CASES);
    ProptestConfig {
        cases,
        failure_persistence: None,
        max_shrink_iters: 4096,
        ..ProptestConfig::default()
    }
}

// ---------------------------------------------------------------------------------------
// Seeds: valid inputs, written to a folder of their own with the files they refer to.

const FEATURE_SCENE: &str = r#"# Every table and key of the format.
[camera]
eye = [0, 1, 3.4]
look_at = [0, 1, 0]
up = [0, 1, 0]
fov = 40.5
width = 32
height = 24
aperture = 0.01
focus_distance = 3.4

[render]
integrator = "path"
spp = 4
seed = 7
background = [0.1, 0.2, 0.3]

[whitted]
max_depth = 5

[path]
max_depth = 8
rr_start = 3
shadow_rays = 2

[materials.white]
type = "diffuse"
albedo = 0.725
two_sided = true

[materials.lamp]
type = "emitter"
emission = [17, 12, 4]
two_sided = false

[materials.mirror]
type = "mirror"
reflectance = [0.9, 0.9, 0.9]

[materials.brushed]
type = "glossy"
reflectance = 0.8
exponent = 50

[materials.glass]
type = "glass"
ior = 1.5
exponent = 1000
absorption = [0.1, 0, 0]

[materials.plastic]
type = "plastic"
kd = [0.5, 0.1, 0.1]
ks = 0.2
exponent = 30
emission = 0

[[objects]]
name = "ball"
type = "sphere"
center = [-0.4, 0.4, -0.3]
radius = 0.4
material = "mirror"

[[objects]]
type = "triangle"
corners = [[-1, 0, -1], [1, 0, -1], [1, 2, -1]]
facing = [0, 0, 1]
material = "brushed"

[[objects]]
name = "lamp"
type = "quad"
corners = [[-0.25, 1.99, -0.25], [0.25, 1.99, -0.25], [0.25, 1.99, 0.25], [-0.25, 1.99, 0.25]]
facing = [0, -1, 0]
material = "lamp"

[[objects]]
name = "model"
type = "mesh"
file = "seed.obj"
material = "plastic"
smooth = false
scale = [0.5, 0.5, -0.5]
rotate = [0, 45, 0]
translate = [0.3, 0, 0.2]

[[objects]]
type = "mesh"
file = "seed.obj"
scale = 0.25

[[lights]]
type = "point"
position = [0, 1.9, 0]
intensity = [1, 1, 1]
"#;

const SEED_OBJ: &str = "# Every statement the loader reads.\r
mtllib seed.mtl\r
o box\r
v -1 -1 -1\r
v 1 -1 -1\r
v 1 1 -1 1.0\r
v -1 1 -1 0.5 0.5 0.5\r
v -1 -1 1\r
v 1 -1 1\r
v 1 1 1\r
v -1 1 1\r
vt 0 0\r
vt 1 0\r
vt 1 1\r
vt 0 1 0\r
vn 0 0 -1\r
vn 0 0 1\r
vn 0 1 0\r
g front back\r
usemtl red\r
s 1\r
f 1/1/1 2/2/1 3/3/1 4/4/1\r
f 5//2 6//2 7//2\r
usemtl glass\r
f -8/1 -7/2 -6/3\r
f 4 3 7 8 # the top\r
g\r
usemtl lamp\r
f\t5 6\t2\r
l 1 2\r
p 3\r
";

const SEED_MTL: &str = "# Every key the loader maps.
newmtl red
Ka 0 0 0
Kd 0.6 0.1 0.1
Ks 0.2 0.2 0.2
Ns 30
illum 2

newmtl glass
Kd 0 0 0
Ni 1.45
d 0.2
Tr 0.8
Tf 0.9 0.95 1
illum 7

newmtl lamp
Kd 0 0 0
Ke 4 4 4
illum 1
";

/// The folder of the seed files (and each property's mutated copies).
fn seed_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("caustic-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("seed.obj"), SEED_OBJ).unwrap();
        std::fs::write(dir.join("seed.mtl"), SEED_MTL).unwrap();
        dir
    })
}

fn scene_seeds() -> &'static [String] {
    static SEEDS: OnceLock<Vec<String>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let repo = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
        let mut seeds = vec![FEATURE_SCENE.to_string()];
        for name in ["scenes/cornell-spheres.toml", "scenes/cornell-diffuse.toml"] {
            seeds.push(std::fs::read_to_string(repo.join(name)).unwrap());
        }
        seeds
    })
}

// ---------------------------------------------------------------------------------------
// Vocabularies.

const SCENE_TOKENS: &[&str] = &[
    // numbers: extreme, tiny, signed zero, overflowing, special
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "0",
    "-0",
    "-0.0",
    "1",
    "-1",
    "0.5",
    "1e39",
    "-1e39",
    "3.4e38",
    "3.5e38",
    "1e308",
    "1e-46",
    "-1e-46",
    "1e-40",
    "1e15",
    "1.0000001e15",
    "1e16",
    "180",
    "179.999",
    "65536",
    "65537",
    "268435456",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999999999999999999999999",
    "0x7fffffff",
    "0xffffffffffffffffff",
    "0o777",
    "0b101",
    "1_000",
    "1__0",
    "01",
    "1.",
    ".5",
    "1e",
    "+",
    // other types
    "true",
    "false",
    "1979-05-27",
    "07:32:00",
    "1979-05-27T07:32:00Z",
    "\"\"",
    "\"x\"",
    "''",
    "'''x'''",
    "\"\"\"x\"\"\"",
    "\"\\u0000\"",
    "\"\\uD800\"",
    "\"white\"",
    "\"nothing\"",
    "\"diffuse\"",
    "\"mirror\"",
    "\"glossy\"",
    "\"glass\"",
    "\"plastic\"",
    "\"emitter\"",
    "\"sphere\"",
    "\"triangle\"",
    "\"quad\"",
    "\"mesh\"",
    "\"point\"",
    "\"whitted\"",
    "\"path\"",
    "\"photon\"",
    "\"seed.obj\"",
    "\"seed.mtl\"",
    "\"missing.obj\"",
    "\"x.gltf\"",
    "\".obj\"",
    "\"./seed.obj\"",
    "\"/\"",
    "\"seed.obj/\"",
    // arrays and tables
    "[]",
    "[0]",
    "[0, 0]",
    "[0, 0, 0]",
    "[1, 1, 1]",
    "[0, 0, 0, 0]",
    "[[0, 0, 0]]",
    "[[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
    "[nan, 0, 0]",
    "[1e39, 0, 0]",
    "[0, -0.0, 0]",
    "[\"a\", 1]",
    "[[[]]]",
    "{}",
    "{ type = \"diffuse\", albedo = 0.5 }",
    "{ a = { b = 1 } }",
    // structure
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "=",
    ",",
    ".",
    "\"",
    "'",
    "\"\"\"",
    "#",
    "\\",
    "\n",
    "\r",
    "\r\n",
    "\t",
    " ",
    "\u{0}",
    "\u{feff}",
    "\u{7f}",
    "é",
    "\u{10ffff}",
    // keys and headers
    "type",
    "eye",
    "look_at",
    "up",
    "fov",
    "width",
    "height",
    "aperture",
    "focus_distance",
    "integrator",
    "spp",
    "seed",
    "background",
    "environment",
    "[environment]",
    "rotate_y",
    "max_depth",
    "rr_start",
    "shadow_rays",
    "albedo",
    "emission",
    "two_sided",
    "reflectance",
    "exponent",
    "ior",
    "absorption",
    "kd",
    "ks",
    "center",
    "radius",
    "material",
    "materials",
    "name",
    "corners",
    "facing",
    "file",
    "smooth",
    "scale",
    "rotate",
    "translate",
    "position",
    "intensity",
    "[camera]",
    "[render]",
    "[whitted]",
    "[path]",
    "[photon]",
    "[materials]",
    "[materials.white]",
    "[materials.\"\"]",
    "[[objects]]",
    "[[lights]]",
    "[objects]",
    "[[materials]]",
    "camera.fov",
    "a.b.c",
];

const OBJ_TOKENS: &[&str] = &[
    "v",
    "vt",
    "vn",
    "vp",
    "f",
    "l",
    "p",
    "o",
    "g",
    "s",
    "usemtl",
    "mtllib",
    "newmtl",
    "#",
    "0",
    "1",
    "2",
    "3",
    "4",
    "8",
    "9",
    "-1",
    "-2",
    "-8",
    "-9",
    "+1",
    "4294967295",
    "4294967296",
    "4294967297",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999",
    "1/1",
    "1/1/1",
    "1//1",
    "1/",
    "1//",
    "//1",
    "/",
    "//",
    "///",
    "1/1/1/1",
    "1/-1/1",
    "-1//-1",
    "0/0/0",
    "a/b/c",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "3.4e38",
    "1e-46",
    "-0",
    "-0.0",
    "0.5",
    "1e16",
    "0x10",
    "1,5",
    "",
    " ",
    "\t",
    "\r",
    "\n",
    "\r\n",
    "\\",
    "\\\n",
    "\u{0}",
    "\u{feff}",
    "é",
    "red",
    "glass",
    "lamp",
    "nothing",
    "seed.mtl",
    "seed.obj",
    "missing.mtl",
    ".",
    "/",
    "seed.mtl seed.mtl",
];

const MTL_TOKENS: &[&str] = &[
    "newmtl",
    "Ka",
    "Kd",
    "Ks",
    "Ke",
    "Ns",
    "Ni",
    "d",
    "Tr",
    "Tf",
    "illum",
    "map_Kd",
    "map_Ke",
    "map_d",
    "map_Bump",
    "bump",
    "#",
    "0",
    "1",
    "2",
    "7",
    "9",
    "10",
    "255",
    "256",
    "-1",
    "0.5",
    "1.5",
    "nan",
    "inf",
    "-inf",
    "1e39",
    "-1e39",
    "1e-46",
    "-0",
    "1e30",
    "x",
    "",
    " ",
    "\t",
    "\r\n",
    "\n",
    "\u{0}",
    "é",
    "red",
    "glass",
    "lamp",
    "seed.obj",
    "missing.png",
    ".",
    "-s 1 1 1",
];

// ---------------------------------------------------------------------------------------
// Edits.

#[derive(Debug, Clone)]
enum Edit {
    DeleteLine(Index),
    DuplicateLine(Index, Index),
    RepeatLine(Index, usize),
    SwapLines(Index, Index),
    /// Replace what follows the first `=` (or, without one, the words after the first).
    ReplaceValue(Index, &'static str),
    ReplaceWord(Index, Index, &'static str),
    InsertToken(Index, &'static str),
    InsertBytes(Index, Vec<u8>),
    DeleteRange(Index, usize),
    Truncate(Index),
}

fn edit(tokens: &'static [&'static str]) -> impl Strategy<Value = Edit> {
    let tok = || prop::sample::select(tokens);
    prop_oneof![
        1 => any::<Index>().prop_map(Edit::DeleteLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::DuplicateLine(a, b)),
        1 => (any::<Index>(), 2usize..64).prop_map(|(a, n)| Edit::RepeatLine(a, n)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        4 => (any::<Index>(), tok()).prop_map(|(a, t)| Edit::ReplaceValue(a, t)),
        3 => (any::<Index>(), any::<Index>(), tok()).prop_map(|(a, w, t)| Edit::ReplaceWord(a, w, t)),
        3 => (any::<Index>(), tok()).prop_map(|(a, t)| Edit::InsertToken(a, t)),
        1 => (any::<Index>(), prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(a, b)| Edit::InsertBytes(a, b)),
        1 => (any::<Index>(), 1usize..40).prop_map(|(a, n)| Edit::DeleteRange(a, n)),
        1 => any::<Index>().prop_map(Edit::Truncate),
    ]
}

fn edits(tokens: &'static [&'static str]) -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(edit(tokens), 1..6)
}

fn split_lines(bytes: &[u8]) -> Vec<Vec<u8>> {
    bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect()
}

fn join_lines(lines: &[Vec<u8>]) -> Vec<u8> {
    lines.join(&b'\n')
}

/// Word spans (start, end) of a line, split at ASCII whitespace.
fn words(line: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, b) in line.iter().enumerate() {
        match (b.is_ascii_whitespace(), start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, line.len()));
    }
    out
}

fn apply(seed: &str, edits: &[Edit]) -> Vec<u8> {
    let mut bytes = seed.as_bytes().to_vec();
    for e in edits {
        let mut lines = split_lines(&bytes);
        let n = lines.len();
        match e {
            Edit::DeleteLine(i) => {
                lines.remove(i.index(n));
            }
            Edit::DuplicateLine(i, to) => {
                let line = lines[i.index(n)].clone();
                lines.insert(to.index(n + 1), line);
            }
            Edit::RepeatLine(i, k) => {
                let at = i.index(n);
                let line = lines[at].clone();
                for _ in 1..*k {
                    lines.insert(at, line.clone());
                }
            }
            Edit::SwapLines(a, b) => lines.swap(a.index(n), b.index(n)),
            Edit::ReplaceValue(i, t) => {
                let line = &mut lines[i.index(n)];
                let cut = match line.iter().position(|&b| b == b'=') {
                    Some(eq) => eq + 1,
                    None => words(line).first().map_or(0, |w| w.1),
                };
                line.truncate(cut);
                line.push(b' ');
                line.extend_from_slice(t.as_bytes());
            }
            Edit::ReplaceWord(i, w, t) => {
                let line = &mut lines[i.index(n)];
                let ws = words(line);
                if !ws.is_empty() {
                    let (s, e) = ws[w.index(ws.len())];
                    line.splice(s..e, t.bytes());
                }
            }
            _ => {}
        }
        if !matches!(
            e,
            Edit::InsertToken(..)
                | Edit::InsertBytes(..)
                | Edit::DeleteRange(..)
                | Edit::Truncate(_)
        ) {
            bytes = join_lines(&lines);
            continue;
        }
        let len = bytes.len();
        match e {
            Edit::InsertToken(at, t) => {
                let at = at.index(len + 1);
                bytes.splice(at..at, t.bytes());
            }
            Edit::InsertBytes(at, b) => {
                let at = at.index(len + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::DeleteRange(at, k) => {
                let at = at.index(len + 1);
                bytes.drain(at..(at + k).min(len));
            }
            Edit::Truncate(at) => bytes.truncate(at.index(len + 1)),
            _ => unreachable!(),
        }
    }
    bytes
}

// ---------------------------------------------------------------------------------------
// Properties.

/// The number of lines of a file as the diagnostics count them.
fn line_count(file: &Path) -> usize {
    std::fs::read(file).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count() + 1)
}

/// An error must be bad input, located in a file that exists (or the one asked for), at a
/// line it has.
fn check_error(e: Error, files: &[&Path], input: &[u8]) -> Result<(), TestCaseError> {
    let d: Diagnostic = match e {
        Error::Input(d) => *d,
        other => {
            return Err(TestCaseError::fail(format!(
                "not an input error: {other:?}\n--- input ---\n{}",
                String::from_utf8_lossy(input)
            )));
        }
    };
    let shown = d.to_string();
    prop_assert!(!shown.is_empty());
    let known = files.iter().any(|f| d.file == *f) || d.file.starts_with(seed_dir());
    prop_assert!(known, "the diagnostic names {}: {shown}", d.file.display());
    if d.line > 0 {
        let lines = line_count(&d.file);
        prop_assert!(
            d.line <= lines.max(1),
            "line {} of a {lines}-line file: {shown}",
            d.line
        );
    }
    prop_assert!(
        d.line == 0 || d.column > 0 || d.message.contains("UTF-8"),
        "a line without a column: {shown}"
    );
    Ok(())
}

fn check_scene(desc: &SceneDesc) -> Result<(), TestCaseError> {
    let c = &desc.camera;
    prop_assert!(c.width >= 1 && c.height >= 1 && c.width <= 65536 && c.height <= 65536);
    prop_assert!(c.eye.is_finite() && c.look_at.is_finite() && c.up.is_finite());
    prop_assert!(c.fov_x_degrees > 0.0 && c.fov_x_degrees < 180.0);
    prop_assert!(desc.render.spp >= 1);
    for o in &desc.objects {
        prop_assert!((o.material as usize) < desc.materials.len(), "{o:?}");
        match &o.shape {
            ShapeDesc::Sphere { center, radius } => {
                prop_assert!(center.is_finite() && radius.is_finite() && *radius > 0.0);
            }
            ShapeDesc::Mesh(m) => {
                let n = m.positions.len();
                prop_assert!(m.positions.iter().all(|p| p.is_finite()));
                prop_assert!(m.indices.iter().flatten().all(|&i| (i as usize) < n));
                prop_assert!(m.normals.is_empty() || m.normals.len() == n);
                prop_assert!(m.normals.iter().all(|v| v.is_finite()));
                prop_assert!(m.uvs.is_empty() || m.uvs.len() == n);
            }
            #[allow(unreachable_patterns)]
            _ => {}
        }
    }
    for m in &desc.materials {
        prop_assert!(
            m.emission.is_finite() && m.emission.min_element() >= 0.0,
            "{m:?}"
        );
    }
    for l in &desc.point_lights {
        prop_assert!(l.position.is_finite() && l.intensity.is_finite());
    }
    Ok(())
}

fn timed<T>(input: &[u8], f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    let start = Instant::now();
    let out = f();
    let took = start.elapsed();
    prop_assert!(
        took < MAX_TIME,
        "took {took:?}\n--- input ---\n{}",
        String::from_utf8_lossy(input)
    );
    Ok(out)
}

/// Accepted scenes whose build hit the known obvhs debug check (see [`build`]).
static OBVHS_DEBUG_CHECK: AtomicU64 = AtomicU64::new(0);

/// Builds an accepted scene. One panic is tolerated (and counted): obvhs 0.4 validates
/// each BVH it builds in debug builds, with an absolute tolerance of 1e-5 that f32 rounding
/// exceeds once coordinates reach about 2^17 (a sphere of radius 131072 fails it), so
/// `assert!(node.p.cmpge((parent_bounds.min - 1.0e-5).into()).all())` fires there. Release
/// builds skip that check.
fn build(desc: &SceneDesc, input: &[u8]) -> Result<(), TestCaseError> {
    let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let scene = Scene::build(desc);
        let _ = scene.stats();
    }));
    let Err(payload) = built else {
        return Ok(());
    };
    let message = (payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    if message.contains("parent_bounds") {
        OBVHS_DEBUG_CHECK.fetch_add(1, Ordering::Relaxed);
        return Ok(());
    }
    Err(TestCaseError::fail(format!(
        "Scene::build panicked: {message}\n--- input ---\n{}",
        String::from_utf8_lossy(input)
    )))
}

fn scene_case(name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    let file = seed_dir().join(name);
    std::fs::write(&file, bytes).unwrap();
    match timed(bytes, || load_scene_file(&file))? {
        Ok(desc) => {
            check_scene(&desc)?;
            // An accepted scene must build (BVH, lights) without a panic.
            timed(bytes, || build(&desc, bytes))?
        }
        Err(e) => check_error(e, &[&file], bytes),
    }
}

fn obj_case(name: &str, obj: &[u8], mtl: &[u8], materials: bool) -> Result<(), TestCaseError> {
    // The OBJ names `seed.mtl`; its mutated copy goes beside it, under the OBJ's own name.
    let dir = seed_dir().join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let (obj_file, mtl_file) = (dir.join("seed.obj"), dir.join("seed.mtl"));
    // On disk too: a mutated `mtllib` may name the OBJ itself, and diagnostics count lines.
    std::fs::write(&obj_file, obj).unwrap();
    std::fs::write(&mtl_file, mtl).unwrap();
    let mut input = obj.to_vec();
    input.extend_from_slice(b"\n--- MTL ---\n");
    input.extend_from_slice(mtl);
    match timed(&input, || obj::parse_obj(obj, &obj_file, materials))? {
        Ok(data) => {
            prop_assert!(!data.meshes.is_empty());
            for m in &data.meshes {
                let n = m.mesh.positions.len();
                prop_assert!(m.mesh.positions.iter().all(|p| p.is_finite()));
                prop_assert!(m.mesh.indices.iter().flatten().all(|&i| (i as usize) < n));
                prop_assert!(m.mesh.normals.is_empty() || m.mesh.normals.len() == n);
                prop_assert!(m.mesh.uvs.is_empty() || m.mesh.uvs.len() == n);
                prop_assert!(m.material.is_none_or(|k| k < data.materials.len()));
            }
            for m in &data.materials {
                prop_assert!(m.emission.is_finite() && m.emission.min_element() >= 0.0);
            }
            Ok(())
        }
        Err(e) => check_error(e, &[&obj_file, &mtl_file], &input),
    }
}

#[test]
fn the_seeds_are_valid() {
    for (i, seed) in scene_seeds().iter().enumerate() {
        let file = seed_dir().join(format!("valid-{i}.toml"));
        std::fs::write(&file, seed).unwrap();
        if let Err(e) = load_scene_file(&file) {
            panic!("scene seed {i} does not load: {e}");
        }
    }
    let obj_file = seed_dir().join("seed.obj");
    for materials in [false, true] {
        let data = obj::parse_obj(SEED_OBJ.as_bytes(), &obj_file, materials)
            .unwrap_or_else(|e| panic!("the OBJ seed does not load: {e}"));
        assert!(data.meshes.len() >= 2, "{data:?}");
        assert_eq!(data.materials.len(), if materials { 3 } else { 0 });
    }
}

/// Runs `test` on `config().cases` inputs from `strategy`; failures are shrunk to a
/// minimal input and reported.
fn fuzz<S: Strategy>(name: &str, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let config = config();
    let mut runner = TestRunner::new(config.clone());
    let start = Instant::now();
    let result = runner.run(&strategy, test);
    eprintln!(
        "{name}: {} cases in {:.1} s ({} scene builds so far hit the obvhs debug check)",
        config.cases,
        start.elapsed().as_secs_f64(),
        OBVHS_DEBUG_CHECK.load(Ordering::Relaxed)
    );
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

#[test]
fn mutated_scenes_fail_cleanly() {
    let strategy = (any::<Index>(), edits(SCENE_TOKENS));
    fuzz("mutated scenes", strategy, |(seed, edits)| {
        let seeds = scene_seeds();
        let bytes = apply(&seeds[seed.index(seeds.len())], &edits);
        scene_case("mutated-scene.toml", &bytes)
    });
}

#[test]
fn mutated_objs_fail_cleanly() {
    let strategy = (edits(OBJ_TOKENS), any::<bool>());
    fuzz("mutated OBJs", strategy, |(edits, materials)| {
        let obj = apply(SEED_OBJ, &edits);
        obj_case("mutated-obj", &obj, SEED_MTL.as_bytes(), materials)
    });
}

#[test]
fn mutated_mtls_fail_cleanly() {
    fuzz("mutated MTLs", edits(MTL_TOKENS), |edits| {
        let mtl = apply(SEED_MTL, &edits);
        obj_case("mutated-mtl", SEED_OBJ.as_bytes(), &mtl, true)
    });
}

#[test]
fn mutated_objs_in_scenes_fail_cleanly() {
    let strategy = (
        edits(OBJ_TOKENS),
        prop::collection::vec(edit(SCENE_TOKENS), 0..2),
    );
    fuzz(
        "mutated OBJs in scenes",
        strategy,
        |(obj_edits, scene_edits)| {
            // The feature scene's meshes read `seed.obj` beside it: put the mutated OBJ there.
            let dir = seed_dir().join("mutated-obj-in-scene");
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("seed.obj"), apply(SEED_OBJ, &obj_edits)).unwrap();
            std::fs::write(dir.join("seed.mtl"), SEED_MTL).unwrap();
            let scene = apply(FEATURE_SCENE, &scene_edits);
            scene_case("mutated-obj-in-scene/scene.toml", &scene)
        },
    );
}

/// `.vol` density grids: a valid grid with bytes overwritten (header fields included,
/// with extreme values) and cut short. Every outcome is a grid whose size matches its
/// voxel counts, or an input error naming the file.
#[test]
fn mutated_vol_files_fail_cleanly() {
    use caustic_core::formats::vol::{parse_vol, write_vol};
    use caustic_core::geometry::Bounds;
    let bounds = Bounds {
        min: glam::Vec3A::ZERO,
        max: glam::Vec3A::ONE,
    };
    let seed = write_vol([3, 2, 2], bounds, &[0.5; 12]);
    let extremes = prop_oneof![
        any::<u32>(),
        Just(0u32),
        Just(u32::MAX),
        Just(1 << 31),
        Just(f32::NAN.to_bits()),
        Just(f32::INFINITY.to_bits()),
        Just((-1.0f32).to_bits()),
    ];
    let strategy = (
        prop::collection::vec((0usize..seed.len(), extremes), 1..4),
        prop::option::of(0usize..seed.len() + 8),
    );
    fuzz("mutated .vol files", strategy, |(writes, cut)| {
        let mut bytes = seed.clone();
        for (at, word) in writes {
            let at = at.min(bytes.len() - 4);
            bytes[at..at + 4].copy_from_slice(&word.to_le_bytes());
        }
        if let Some(cut) = cut {
            bytes.resize(cut, 7);
        }
        let path = Path::new("grid.vol");
        match timed(&bytes, || parse_vol(&bytes, path))? {
            Ok(grid) => {
                prop_assert_eq!(grid.values.len(), grid.res.iter().product::<usize>());
                prop_assert!(grid.values.iter().all(|v| v.is_finite() && *v >= 0.0));
                Ok(())
            }
            Err(e) => check_error(e, &[path], &bytes),
        }
    });
}

// ---------------------------------------------------------------------------------------
// Mitsuba 3 and pbrt-v4 scene files and PLY meshes: the corpus (tests/corpus/mitsuba,
// tests/corpus/pbrt, tests/corpus/plys,
// each with an expect.txt) read through the library, and mutated seeds.

#[path = "common/corpus.rs"]
#[allow(dead_code)]
mod corpus;

use caustic_core::formats::{load_mitsuba_scene, ply};

/// `NAME LINE:COLUMN fragment` lines of a corpus folder's expect.txt.
fn manifest(dir: &Path) -> Vec<(PathBuf, corpus::Expectation)> {
    let text = std::fs::read_to_string(dir.join("expect.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (name, expect) = l.split_once(' ').unwrap();
            (dir.join(name), corpus::parse_expectation(expect))
        })
        .collect()
}

#[test]
fn corpus_of_bad_mitsuba_scenes_and_plys() {
    for (sub, ext) in [("mitsuba", "xml"), ("plys", "ply"), ("pbrt", "pbrt")] {
        let dir = corpus::corpus(sub);
        let cases = manifest(&dir);
        assert_eq!(
            cases.len(),
            corpus::files_with_extension(&dir, ext).len(),
            "every {sub} file is listed in expect.txt"
        );
        for (file, e) in cases {
            let result = if ext == "xml" {
                load_mitsuba_scene(&file).map(|_| ())
            } else if ext == "pbrt" {
                caustic_core::formats::load_pbrt_scene(&file).map(|_| ())
            } else {
                ply::load_ply(&file).map(|_| ())
            };
            match result {
                Err(Error::Input(d)) => {
                    assert_eq!(d.file, file, "{d}");
                    assert_eq!((d.line, d.column), (e.line, e.column), "{d}");
                    assert!(d.message.contains(&e.fragment), "{}: {d}", file.display());
                }
                other => panic!("{}: expected Error::Input, got {other:?}", file.display()),
            }
        }
    }
}

const SEED_XML: &str = r#"<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <default name="spp" value="4"/>
    <default name="mat" value="white"/>
    <include filename="seed-include.xml"/>
    <integrator type="path">
        <integer name="max_depth" value="8"/>
        <integer name="rr_depth" value="3"/>
    </integrator>
    <sensor type="thinlens">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="smaller"/>
        <float name="aperture_radius" value="0.01"/>
        <float name="focus_distance" value="3"/>
        <transform name="to_world">
            <lookat origin="0, 1, 3.4" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="16"/>
            <integer name="height" value="12"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="roughconductor" id="metal">
        <float name="alpha" value="0.2"/>
        <string name="material" value="Au"/>
    </bsdf>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="2" y="2"/>
            <rotate x="1" angle="-90"/>
            <translate y="0"/>
        </transform>
        <ref id="$mat"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.3"/>
            <matrix value="1 0 0 0.5  0 1 0 0.3  0 0 1 0  0 0 0 1"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.4, 0.6"/>
        </bsdf>
    </shape>
    <shape type="disk">
        <transform name="to_world"><translate z="-1"/></transform>
        <bsdf type="dielectric"><float name="int_ior" value="1.5"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.4" y="0.4" z="0"/>
        <float name="radius" value="0.4"/>
        <ref id="metal"/>
    </shape>
    <shape type="ply">
        <string name="filename" value="seed.ply"/>
        <bsdf type="twosided"><bsdf type="diffuse"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.25" y="0.25"/>
            <rotate x="1" angle="90"/>
            <translate y="1.99"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="17, 12, 4"/></emitter>
    </shape>
    <emitter type="point"><point name="position" x="0" y="1.5" z="1"/><rgb name="intensity" value="1"/></emitter>
    <emitter type="spot"><transform name="to_world"><lookat origin="0, 1.9, 0" target="0, 0, 0" up="0, 0, 1"/></transform></emitter>
    <emitter type="directional"><vector name="direction" x="0" y="-1" z="0"/></emitter>
    <emitter type="constant"><spectrum name="radiance" value="0.05"/></emitter>
</scene>
"#;

const SEED_XML_INCLUDE: &str = r#"<scene version="3.0.0">
    <bsdf type="twosided" id="white">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.725, 0.725, 0.725"/></bsdf>
    </bsdf>
</scene>
"#;

const SEED_PLY: &str = "ply\nformat ascii 1.0\ncomment a quad and a triangle\nelement vertex 5\n\
property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n\
property float nz\nproperty float u\nproperty float v\nelement face 2\n\
property list uchar int vertex_indices\nend_header\n\
0 0 0 0 0 1 0 0\n1 0 0 0 0 1 1 0\n1 1 0 0 0 1 1 1\n0 1 0 0 0 1 0 1\n0.5 2 0 0 0 1 0.5 0.5\n\
4 0 1 2 3\n3 3 2 4\n";

const XML_TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-1",
    "0",
    "1e38",
    "-1e38",
    "1e-45",
    "2.5",
    "4294967296",
    "\"",
    "'",
    "<",
    ">",
    "/>",
    "</shape>",
    "<shape type=\"cube\">",
    "<bsdf type=\"mask\">",
    "<ref id=\"metal\"/>",
    "<ref id=\"nothing\"/>",
    "$spp",
    "$nope",
    "$",
    "&amp;",
    "&bogus;",
    "<!--",
    "-->",
    "<include filename=\"seed.xml\"/>",
    "<include filename=\"missing.xml\"/>",
    "<float name=\"radius\" value=\"0\"/>",
    "type=\"sphere\"",
    "type=\"bogus\"",
    "name=\"\"",
    "value=\"1, 2\"",
    "value=\"\"",
    "id=\"white\"",
    "<transform name=\"to_world\">",
    "<scale value=\"0\"/>",
    "<rotate angle=\"90\"/>",
    "<lookat origin=\"0,0,0\" target=\"0,0,0\"/>",
    "<texture type=\"bitmap\"><string name=\"filename\" value=\"seed.ply\"/></texture>",
    "<integer name=\"width\" value=\"100000\"/>",
    "<string name=\"filename\" value=\"seed.xml\"/>",
    "\u{0}",
    "é",
    " ",
    "\n",
];

const PLY_TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-1",
    "0",
    "1e38",
    "1e30",
    "255",
    "4294967295",
    "4294967296",
    "1.5",
    "x",
    "ply",
    "format",
    "binary_little_endian",
    "binary_big_endian",
    "ascii",
    "element",
    "vertex",
    "face",
    "property",
    "list",
    "uchar",
    "int",
    "float",
    "double",
    "char",
    "end_header",
    "vertex_indices",
    "\u{0}",
    " ",
    "\n",
];

fn xml_case(xml: &[u8], include: &[u8], ply_bytes: &[u8]) -> Result<(), TestCaseError> {
    let dir = seed_dir().join("mutated-xml");
    std::fs::create_dir_all(&dir).unwrap();
    let (file, inc, mesh) = (
        dir.join("seed.xml"),
        dir.join("seed-include.xml"),
        dir.join("seed.ply"),
    );
    std::fs::write(&file, xml).unwrap();
    std::fs::write(&inc, include).unwrap();
    std::fs::write(&mesh, ply_bytes).unwrap();
    let mut input = xml.to_vec();
    input.extend_from_slice(b"\n--- include ---\n");
    input.extend_from_slice(include);
    match timed(&input, || load_mitsuba_scene(&file))? {
        Ok(desc) => {
            check_scene(&desc)?;
            timed(&input, || build(&desc, &input))?
        }
        Err(e) => check_error(e, &[&file, &inc, &mesh], &input),
    }
}

fn ply_case(bytes: &[u8]) -> Result<(), TestCaseError> {
    let file = seed_dir().join("mutated.ply");
    std::fs::write(&file, bytes).unwrap();
    match timed(bytes, || ply::load_ply(&file))? {
        Ok(data) => {
            let m = &data.mesh;
            let n = m.positions.len();
            prop_assert!(!m.indices.is_empty());
            prop_assert!(m.positions.iter().all(|p| p.is_finite()));
            prop_assert!(m.indices.iter().flatten().all(|&i| (i as usize) < n));
            prop_assert!(m.normals.is_empty() || m.normals.len() == n);
            prop_assert!(m.uvs.is_empty() || m.uvs.len() == n);
            Ok(())
        }
        Err(e) => check_error(e, &[&file], bytes),
    }
}

/// The seed PLY in binary (little or big endian): same mesh, float vertices.
fn binary_ply(big: bool) -> Vec<u8> {
    let data = ply::parse_ply(SEED_PLY.as_bytes(), Path::new("seed.ply")).unwrap();
    let m = data.mesh;
    let name = if big {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    };
    let mut out = format!(
        "ply\nformat {name} 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        m.positions.len(),
        m.indices.len()
    )
    .into_bytes();
    for p in &m.positions {
        for v in p.to_array() {
            out.extend(if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            });
        }
    }
    for t in &m.indices {
        out.push(3);
        for i in t {
            out.extend(if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
    }
    out
}

#[test]
fn the_mitsuba_and_ply_seeds_are_valid() {
    xml_case(
        SEED_XML.as_bytes(),
        SEED_XML_INCLUDE.as_bytes(),
        SEED_PLY.as_bytes(),
    )
    .unwrap();
    let dir = seed_dir().join("mutated-xml");
    let desc = load_mitsuba_scene(&dir.join("seed.xml")).unwrap();
    assert_eq!(desc.objects.len(), 6);
    for big in [false, true] {
        ply_case(&binary_ply(big)).unwrap();
    }
    ply_case(SEED_PLY.as_bytes()).unwrap();
}

#[test]
fn mutated_mitsuba_scenes_fail_cleanly() {
    let strategy = (
        edits(XML_TOKENS),
        prop::collection::vec(edit(XML_TOKENS), 0..2),
    );
    fuzz(
        "mutated Mitsuba scenes",
        strategy,
        |(edits, include_edits)| {
            let xml = apply(SEED_XML, &edits);
            let include = apply(SEED_XML_INCLUDE, &include_edits);
            xml_case(&xml, &include, SEED_PLY.as_bytes())
        },
    );
}

#[test]
fn mutated_plys_fail_cleanly() {
    fuzz("mutated PLYs", edits(PLY_TOKENS), |edits| {
        ply_case(&apply(SEED_PLY, &edits))
    });
    // Binary bodies: bytes replaced, ranges cut out, the file truncated.
    let strategy = (
        any::<bool>(),
        prop::collection::vec((any::<Index>(), any::<u8>()), 0..6),
        prop::option::of(any::<Index>()),
        prop::option::of((any::<Index>(), 1usize..16)),
    );
    fuzz(
        "mutated binary PLYs",
        strategy,
        |(big, bytes, cut, hole)| {
            let mut b = binary_ply(big);
            for (i, v) in bytes {
                let at = i.index(b.len());
                b[at] = v;
            }
            if let Some((i, n)) = hole {
                let at = i.index(b.len());
                b.drain(at..(at + n).min(b.len()));
            }
            if let Some(i) = cut {
                b.truncate(i.index(b.len() + 1));
            }
            ply_case(&b)
        },
    );
}
