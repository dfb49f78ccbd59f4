//! OpenVDB density grids (`formats::vdb`):
//!
//! - files written by the OpenVDB library itself (`tests/data/vdb/`, made by
//!   `scripts/make_vdb.py` with Debian's python3-openvdb 10.0: Blosc-compressed, active
//!   mask compression, the default of `io::File`) give back exactly the values written: a
//!   ball of density 1 (1 inside, 0 outside), a ramp `0.25 i + j + 4 k + 8` over negative
//!   and positive indices, active tiles, half floats, the grid picked by name among
//!   several, and the world box from the voxel size and translation;
//! - files built here in the other codecs (raw, zlib, zlib stored raw, with and without
//!   active mask compression, two inactive values and their selection mask) read back;
//! - hostile files (every 97th truncation and byte flip of every real file, a wrong
//!   signature, huge counts and lengths, a grid too large, a negative density, a vector
//!   grid, corrupt zlib data) are located errors, never panics;
//! - a render through a VDB medium is the render of the same grid as a `.vol` file, bit
//!   for bit;
//! - ratio tracking's transmittance through the VDB ball along its axes is
//!   exp(-sigma_t chord), within 4.5 standard errors, and not the chord one voxel shorter.

use caustic_core::Color;
use caustic_core::film::Film;
use caustic_core::formats::load_scene_file;
use caustic_core::formats::vdb::{VdbGrid, parse_vdb};
use caustic_core::formats::vol;
use caustic_core::geometry::Ray;
use caustic_core::integrator::Integrator;
use caustic_core::medium::{DensityGrid, Grid, HenyeyGreenstein, Medium};
use caustic_core::render::{RenderRequest, render};
use caustic_core::sampling::mix64;
use caustic_core::world::Scene;
use glam::Vec3A;
use std::path::{Path, PathBuf};
use std::sync::Arc;

const K_SIGMA: f64 = 4.5;
const FIXTURES: [&str; 6] = ["sphere", "ramp", "transformed", "tiles", "multi", "half"];

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vdb")
        .join(format!("{name}.vdb"))
}

fn read(name: &str, grid: Option<&str>) -> VdbGrid {
    let path = fixture(name);
    let bytes = std::fs::read(&path).unwrap();
    parse_vdb(&bytes, &path, grid).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Every voxel of `g` against `want(index)`, exactly.
fn assert_values(g: &VdbGrid, want: impl Fn([i32; 3]) -> f32) {
    let [nx, ny, nz] = g.res;
    let mut i = 0;
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let p = [
                    g.index_min[0] + x as i32,
                    g.index_min[1] + y as i32,
                    g.index_min[2] + z as i32,
                ];
                assert_eq!(g.values[i], want(p), "{} at {p:?}", g.name);
                i += 1;
            }
        }
    }
}

fn ramp(p: [i32; 3]) -> f32 {
    0.25 * p[0] as f32 + p[1] as f32 + 4.0 * p[2] as f32 + 8.0
}

fn in_ball(p: [i32; 3]) -> bool {
    p.iter().map(|&c| (c - 12) * (c - 12)).sum::<i32>() <= 64
}

fn bounds_of(g: &VdbGrid) -> ([f32; 3], [f32; 3]) {
    (g.bounds.min.to_array(), g.bounds.max.to_array())
}

#[test]
fn real_files_give_back_the_exact_values_openvdb_wrote() {
    let ball = read("sphere", None);
    assert_eq!((ball.index_min, ball.res), ([4, 4, 4], [17, 17, 17]));
    assert_values(&ball, |p| if in_ball(p) { 1.0 } else { 0.0 });
    assert_eq!(bounds_of(&ball), ([3.5; 3], [20.5; 3]));

    // Two root children (i < 0 and i >= 0).
    let r = read("ramp", None);
    assert_eq!((r.index_min, r.res), ([-3, 0, 0], [24, 10, 5]));
    assert_values(&r, ramp);
    assert_eq!(bounds_of(&r), ([-3.5, -0.5, -0.5], [20.5, 9.5, 4.5]));

    // Half floats: the ramp's values are exact in 11 bits.
    let h = read("half", None);
    assert_eq!((h.index_min, h.res), ([0, 0, 0], [21, 10, 5]));
    assert_values(&h, ramp);

    // Active tiles of 8^3 (no leaves under them) and one leaf voxel.
    let t = read("tiles", None);
    assert_eq!((t.index_min, t.res), ([0, 0, 0], [21, 16, 16]));
    assert_values(&t, |p| match p {
        [20, 0, 0] => 3.0,
        [x, y, z] if x < 16 && y < 16 && z < 16 => 2.0,
        _ => 0.0,
    });

    // Several grids: "density" by default although "temperature" comes first; any by name.
    let d = read("multi", None);
    assert_eq!(d.name, "density");
    assert_eq!(d.values, ball.values);
    let temperature = read("multi", Some("temperature"));
    assert_values(&temperature, ramp);
}

#[test]
fn a_real_transform_places_the_voxels_in_world_space() {
    // Voxel size 0.25, translation (1, 2, 3): voxel i's centre is at 0.25 i + t.
    let g = read("transformed", None);
    assert_eq!(g.voxel_size, [0.25; 3]);
    assert_eq!(g.translation, [1.0, 2.0, 3.0]);
    assert_eq!((g.index_min, g.res), ([0, 0, 0], [21, 10, 5]));
    assert_values(&g, ramp);
    assert_eq!(
        bounds_of(&g),
        ([0.875, 1.875, 2.875], [6.125, 4.375, 4.125])
    );
    // The dense grid's trilinear lookup at a voxel centre is the voxel.
    let dense = DensityGrid::new(g.bounds, g.res, g.values.clone());
    let centre = |i: [i32; 3]| Vec3A::from(i.map(|c| c as f32 * 0.25)) + Vec3A::new(1.0, 2.0, 3.0);
    for p in [[0, 0, 0], [7, 3, 2], [20, 9, 4]] {
        assert_eq!(dense.density(centre(p)), ramp(p), "{p:?}");
    }
}

// ------------------------------------------------------------- files built here

const ZIP: u32 = 1;
const MASK: u32 = 2;

/// How a built file stores its values.
#[derive(Clone, Copy)]
struct Codec {
    compression: u32,
    /// With MASK: two distinct inactive values and a selection mask (code 5), else code 0.
    two_inactive: bool,
    /// With ZIP: store the bytes raw behind a negative length, as OpenVDB does when zlib
    /// does not help.
    zip_raw: bool,
}

/// A leaf of a built file: its index within the one 16^3 node, its values and mask.
struct Leaf {
    n: usize,
    values: Vec<f32>,
    mask: [u64; 8],
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

fn put_f32s(out: &mut Vec<u8>, v: &[f32]) {
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

fn bit(mask: &[u64], i: usize) -> bool {
    mask[i / 64] >> (i % 64) & 1 == 1
}

fn mask_bytes(mask: &[u64]) -> Vec<u8> {
    mask.iter().flat_map(|w| w.to_le_bytes()).collect()
}

/// OpenVDB's `writeCompressedValues` for a node's `values` under `mask`.
fn put_values(out: &mut Vec<u8>, codec: Codec, values: &[f32], mask: &[u64]) {
    let stored: Vec<f32> = if codec.compression & MASK != 0 {
        if codec.two_inactive {
            out.push(5);
            put_f32s(out, &[0.5, 0.75]);
            let selection: Vec<u64> = (0..mask.len())
                .map(|i| 0x5555_5555_5555_5555u64.rotate_left(i as u32))
                .collect();
            out.extend(mask_bytes(&selection));
        } else {
            out.push(0);
        }
        (0..values.len())
            .filter(|&i| bit(mask, i))
            .map(|i| values[i])
            .collect()
    } else {
        out.push(6);
        values.to_vec()
    };
    let mut bytes = Vec::new();
    put_f32s(&mut bytes, &stored);
    if codec.compression & ZIP != 0 {
        if codec.zip_raw {
            out.extend_from_slice(&(-(bytes.len() as i64)).to_le_bytes());
            out.extend(bytes);
        } else {
            let z = miniz_oxide::deflate::compress_to_vec_zlib(&bytes, 6);
            out.extend_from_slice(&(z.len() as i64).to_le_bytes());
            out.extend(z);
        }
    } else {
        out.extend(bytes);
    }
}

/// A `.vdb` file (format 224) of one float grid "density": a root child at each of
/// `roots`, each holding one 16^3 node with `leaves`; `root_tile` adds an active root
/// tile.
fn build(codec: Codec, leaves: &[Leaf], roots: &[[i32; 3]], root_tile: bool) -> Vec<u8> {
    let mut out = vec![0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0];
    for v in [224u32, 10, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.push(1);
    out.extend_from_slice(&[b'0'; 36]);
    out.extend_from_slice(&0u32.to_le_bytes()); // file metadata
    out.extend_from_slice(&1u32.to_le_bytes()); // grids
    put_str(&mut out, "density");
    put_str(&mut out, "Tree_float_5_4_3");
    put_str(&mut out, "");
    let positions = out.len();
    out.extend_from_slice(&[0; 24]);
    let grid_pos = out.len();
    out.extend_from_slice(&codec.compression.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // grid metadata
    put_str(&mut out, "UniformScaleTranslateMap");
    for v in [
        [0.5f64, -1.0, 2.0],
        [0.1; 3],
        [0.1; 3],
        [10.0; 3],
        [100.0; 3],
        [5.0; 3],
    ] {
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out.extend_from_slice(&1u32.to_le_bytes()); // buffers
    out.extend_from_slice(&0f32.to_le_bytes()); // background
    out.extend_from_slice(&(root_tile as u32).to_le_bytes());
    out.extend_from_slice(&(roots.len() as u32).to_le_bytes());
    if root_tile {
        for c in [-4096i32, 0, 0] {
            out.extend_from_slice(&c.to_le_bytes());
        }
        out.extend_from_slice(&1f32.to_le_bytes());
        out.push(1);
    }
    for root in roots {
        for c in root {
            out.extend_from_slice(&c.to_le_bytes());
        }
        let mut child5 = vec![0u64; 512];
        child5[0] = 1;
        out.extend(mask_bytes(&child5));
        out.extend(mask_bytes(&[0u64; 512]));
        put_values(&mut out, codec, &[0.0; 32768], &[0u64; 512]);
        let mut child4 = vec![0u64; 64];
        for l in leaves {
            child4[l.n / 64] |= 1 << (l.n % 64);
        }
        out.extend(mask_bytes(&child4));
        out.extend(mask_bytes(&[0u64; 64]));
        put_values(&mut out, codec, &[0.0; 4096], &[0u64; 64]);
        for l in leaves {
            out.extend(mask_bytes(&l.mask));
        }
    }
    let block_pos = out.len();
    for _ in roots {
        for l in leaves {
            out.extend(mask_bytes(&l.mask));
            put_values(&mut out, codec, &l.values, &l.mask);
        }
    }
    let end_pos = out.len();
    for (k, v) in [grid_pos, block_pos, end_pos].into_iter().enumerate() {
        out[positions + 8 * k..positions + 8 * k + 8].copy_from_slice(&(v as i64).to_le_bytes());
    }
    out
}

/// Two leaves: node entries 0 (origin 0) and 17 (origin (0, 8, 8)), values from a hash,
/// about half the voxels active.
fn leaves() -> Vec<Leaf> {
    [0usize, 17]
        .into_iter()
        .map(|n| {
            let values = (0..512)
                .map(|i| (mix64((n * 512 + i) as u64) >> 44) as f32 / 4096.0)
                .collect();
            let mask = [0, 1, 2, 3, 4, 5, 6, 7].map(|w| mix64((n * 8 + w) as u64 + 99));
            Leaf { n, values, mask }
        })
        .collect()
}

fn leaf_origin(n: usize) -> [i32; 3] {
    [
        (n >> 8) as i32 * 8,
        ((n >> 4) & 15) as i32 * 8,
        (n & 15) as i32 * 8,
    ]
}

/// What a reader must give for `leaves()`: active voxels' values, 0 elsewhere.
fn expected(leaves: &[Leaf], p: [i32; 3]) -> f32 {
    for l in leaves {
        let o = leaf_origin(l.n);
        let d = [0, 1, 2].map(|a| p[a] - o[a]);
        if d.iter().all(|&c| (0..8).contains(&c)) {
            let i = (d[0] * 64 + d[1] * 8 + d[2]) as usize;
            return if bit(&l.mask, i) { l.values[i] } else { 0.0 };
        }
    }
    0.0
}

const CODECS: [Codec; 5] = [
    Codec {
        compression: 0,
        two_inactive: false,
        zip_raw: false,
    },
    Codec {
        compression: ZIP,
        two_inactive: false,
        zip_raw: false,
    },
    Codec {
        compression: MASK,
        two_inactive: true,
        zip_raw: false,
    },
    Codec {
        compression: ZIP | MASK,
        two_inactive: false,
        zip_raw: false,
    },
    Codec {
        compression: ZIP | MASK,
        two_inactive: true,
        zip_raw: true,
    },
];

#[test]
fn built_files_read_back_in_every_codec() {
    let leaves = leaves();
    for (k, codec) in CODECS.into_iter().enumerate() {
        let bytes = build(codec, &leaves, &[[0, 0, 0]], false);
        let g = parse_vdb(&bytes, Path::new("built.vdb"), None)
            .unwrap_or_else(|e| panic!("codec {k}: {e}"));
        assert_eq!(g.res, [8, 16, 16], "codec {k}");
        assert_values(&g, |p| expected(&leaves, p));
        // Voxel size 0.1, translation (0.5, -1, 2).
        let lo =
            [0, 1, 2].map(|a| ((g.index_min[a] as f64 - 0.5) * 0.1 + [0.5, -1.0, 2.0][a]) as f32);
        assert_eq!(g.bounds.min.to_array(), lo, "codec {k}");
    }
}

// ------------------------------------------------------------------ hostile files

fn error_of(bytes: &[u8], grid: Option<&str>) -> Option<String> {
    parse_vdb(bytes, Path::new("hostile.vdb"), grid)
        .err()
        .map(|e| e.to_string())
}

fn assert_located(case: &str, bytes: &[u8], fragment: &str) {
    let Some(e) = error_of(bytes, None) else {
        panic!("{case}: read without error")
    };
    assert!(
        e.contains("hostile.vdb") && e.contains("byte ") && e.contains(fragment),
        "{case}: {e:?} lacks the file, the byte or {fragment:?}"
    );
}

#[test]
fn truncated_and_flipped_real_files_are_located_errors() {
    let mut cases = 0;
    for name in FIXTURES {
        let bytes = std::fs::read(fixture(name)).unwrap();
        for at in (0..bytes.len()).step_by(97) {
            assert_located(&format!("{name} cut at {at}"), &bytes[..at], "");
            cases += 1;
        }
        // Any byte flipped: an error, if any, is located (many flips only change a value).
        for at in (0..bytes.len()).step_by(97) {
            let mut b = bytes.clone();
            b[at] ^= 0xa5;
            if let Some(e) = error_of(&b, None) {
                assert!(e.contains("byte "), "{name} flipped at {at}: {e}");
            }
            cases += 1;
        }
    }
    assert!(cases > 1000, "{cases}");
}

#[test]
fn hostile_headers_counts_and_sizes_are_located_errors() {
    let real = std::fs::read(fixture("ramp")).unwrap();
    let patched = |at: usize, with: &[u8]| {
        let mut b = real.clone();
        b[at..at + with.len()].copy_from_slice(with);
        b
    };
    // The header: signature 0-7, version 8, grid offsets flag 20, UUID 21-56, the file's
    // metadata count 57, the grid count 61, the first name's length 65.
    assert_located("signature", &patched(0, b"VDB "), "signature");
    assert_located("version", &patched(8, &300u32.to_le_bytes()), "version 300");
    assert_located("no offsets", &patched(20, &[0]), "grid offsets");
    assert_located(
        "metadata count",
        &patched(57, &u32::MAX.to_le_bytes()),
        "the file ends inside",
    );
    assert_located(
        "grid count",
        &patched(61, &u32::MAX.to_le_bytes()),
        "the file ends inside",
    );
    assert_located(
        "name length",
        &patched(65, &u32::MAX.to_le_bytes()),
        "4294967295 bytes needed",
    );
    let two = leaves();
    let plain = CODECS[1];
    assert_located(
        "grid too large",
        &build(
            plain,
            &two,
            &[[0, 0, 0], [1 << 20, 1 << 20, 1 << 20]],
            false,
        ),
        "at most 268435456",
    );
    assert_located(
        "active root tile",
        &build(plain, &two, &[[0, 0, 0]], true),
        "more than 268435456 voxels",
    );
    assert_located(
        "root child off the grid",
        &build(plain, &two, &[[5, 0, 0]], false),
        "multiples of 4096",
    );
    let mut negative = two;
    negative[1].values.fill(-1.0);
    assert_located(
        "negative density",
        &build(plain, &negative, &[[0, 0, 0]], false),
        "expected finite densities >= 0",
    );
    // Corrupt zlib data: the last leaf's stream, past its two-byte header.
    let mut b = build(plain, &leaves(), &[[0, 0, 0]], false);
    let n = b.len();
    b[n - 40..n - 20].fill(0xff);
    assert_located("corrupt zlib", &b, "");
    // A compressed length past the end of the file: the last leaf's, 8 bytes before its
    // zlib stream (all 512 values, as this codec stores them).
    let mut b = build(plain, &leaves(), &[[0, 0, 0]], false);
    let mut last = Vec::new();
    put_f32s(&mut last, &leaves()[1].values);
    let at = b.len() - miniz_oxide::deflate::compress_to_vec_zlib(&last, 6).len() - 8;
    b[at..at + 8].copy_from_slice(&i64::MAX.to_le_bytes());
    assert_located("huge compressed length", &b, "bytes needed");

    let multi = std::fs::read(fixture("multi")).unwrap();
    let e = error_of(&multi, Some("v")).unwrap();
    assert!(
        e.contains("Tree_vec3s_5_4_3") && e.contains("expected a float grid"),
        "{e}"
    );
    let e = error_of(&multi, Some("smoke")).unwrap();
    assert!(e.contains("no grid named \"smoke\""), "{e}");
    assert!(
        e.contains("\"temperature\"") && e.contains("\"density\""),
        "{e}"
    );
}

// ----------------------------------------------------------------- rendering

fn scene_toml(grid_file: &str) -> String {
    format!(
        r#"
[camera]
eye = [12, 12, 60]
look_at = [12, 12, 12]
up = [0, 1, 0]
fov = 30
width = 16
height = 12

[render]
integrator = "path"
spp = 4
seed = 3
background = [1, 1, 1]

[media.ball]
type = "grid"
density = "{grid_file}"
sigma_a = [0.05, 0.1, 0.2]
sigma_s = 0.3
g = 0.2

[materials.ball]
type = "boundary"
medium = "ball"

[[objects]]
type = "sphere"
center = [12, 12, 12]
radius = 10
material = "ball"
"#
    )
}

fn render_file(path: &Path) -> (Film, Medium) {
    let desc = load_scene_file(path).unwrap_or_else(|e| panic!("{e}"));
    let medium = desc.media[0].medium.clone();
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp: 4,
        samples: 0..4,
        seed: 3,
        threads: None,
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    (film, medium)
}

#[test]
fn a_vdb_medium_renders_as_the_same_grid_given_as_vol() {
    let dir = std::env::temp_dir().join(format!("caustic-vdb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(fixture("sphere"), dir.join("ball.vdb")).unwrap();
    let g = read("sphere", None);
    std::fs::write(
        dir.join("ball.vol"),
        vol::write_vol(g.res, g.bounds, &g.values),
    )
    .unwrap();
    for (name, file) in [("vdb.toml", "ball.vdb"), ("vol.toml", "ball.vol")] {
        std::fs::write(dir.join(name), scene_toml(file)).unwrap();
    }
    let (a, ma) = render_file(&dir.join("vdb.toml"));
    let (b, mb) = render_file(&dir.join("vol.toml"));
    assert_eq!(ma, mb, "the two media differ");
    let mut lit = 0;
    for y in 0..a.height() {
        for x in 0..a.width() {
            let (pa, pb) = (a.pixel_sum(x, y), b.pixel_sum(x, y));
            assert_eq!(pa.map(f64::to_bits), pb.map(f64::to_bits), "pixel {x}, {y}");
            lit += (pa[0] > 0.0) as usize;
        }
    }
    assert!(lit > 0);
    // The ball darkens the centre against the background of 1.
    let centre = a.pixel(8, 6);
    assert!(
        centre.max_element() < 0.95 * a.pixel(0, 0).min_element(),
        "{centre:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A uniform number in [0, 1) from a counter (splitmix64).
fn rng(seed: u64) -> impl FnMut() -> f32 {
    let mut state = mix64(seed);
    move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (mix64(state) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

#[test]
fn transmittance_through_the_vdb_ball_is_exp_minus_sigma_t_chord() {
    let g = read("sphere", None);
    let (sa, ss) = ([0.02f32, 0.05, 0.1], [0.03f32, 0.03, 0.02]);
    let m = Medium::Grid(Grid {
        sigma_a: Color::from(sa),
        sigma_s: Color::from(ss),
        phase: HenyeyGreenstein { g: 0.0 },
        density: Arc::new(DensityGrid::new(g.bounds, g.res, g.values)),
    });
    // Along an axis through the centre (12, 12, 12) the density is 1 over the 17 voxels
    // of the ball's diameter, from 3.5 to 20.5 (clamped at the faces), 0 beyond.
    let chord = 17.0f64;
    let n = 40_000;
    for (axis, d) in [Vec3A::X, Vec3A::Y, Vec3A::Z].into_iter().enumerate() {
        let origin = Vec3A::splat(12.0) - d * 14.0;
        let ray = Ray::new(origin, d * 2.0);
        let mut u = rng(500 + axis as u64);
        let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
        for _ in 0..n {
            let t = m.transmittance(&ray, 14.0, &mut u).to_array();
            for c in 0..3 {
                sum[c] += t[c] as f64;
                sum2[c] += (t[c] as f64).powi(2);
            }
        }
        for c in 0..3 {
            let mean = sum[c] / n as f64;
            let se = ((sum2[c] / n as f64 - mean * mean).max(0.0) / (n as f64 - 1.0)).sqrt();
            let sigma_t = (sa[c] + ss[c]) as f64;
            let want = (-sigma_t * chord).exp();
            let shorter = (-sigma_t * (chord - 1.0)).exp();
            assert!(
                (mean - want).abs() <= K_SIGMA * se,
                "axis {axis}, channel {c}: {mean} vs {want} (se {se})"
            );
            assert!(
                (mean - shorter).abs() > K_SIGMA * se,
                "axis {axis}, channel {c}: cannot tell the chord from one voxel less"
            );
        }
    }
}
