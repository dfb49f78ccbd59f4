//! Film accumulation and image input/output: round trips for every format, the sRGB curve,
//! PFM orientation, atomic writes, the NaN guard, precision at high sample counts and tile
//! merging.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use caustic_core::Color;
use caustic_core::Error;
use caustic_core::film::{Film, FilmTile};
use caustic_core::image_io::{
    ImageFormat, PngOptions, ToneMap, linear_to_srgb8, read_image, srgb_decode, srgb_encode,
    srgb8_to_linear, write_image,
};

/// A fresh, empty directory for one test, removed when dropped.
struct TestDir(PathBuf);

impl TestDir {
    fn new(name: &str) -> TestDir {
        static N: AtomicU32 = AtomicU32::new(0);
        let dir = std::env::temp_dir().join(format!(
            "caustic-film-io-{}-{}-{name}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        TestDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Names of the entries in the directory, sorted.
    fn entries(&self) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A small deterministic test image with a spread of values in `[lo, hi)`.
fn test_image(width: u32, height: u32, lo: f32, hi: f32) -> Vec<f32> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    (0..width * height * 3)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 40) as f32 / (1u64 << 24) as f32;
            lo + (hi - lo) * u
        })
        .collect()
}

fn round_trip(dir: &TestDir, name: &str, w: u32, h: u32, rgb: &[f32]) -> Vec<f32> {
    let path = dir.path(name);
    write_image(&path, w, h, rgb, &PngOptions::default()).unwrap();
    let (rw, rh, back) = read_image(&path).unwrap();
    assert_eq!((rw, rh), (w, h), "{name}: size");
    assert_eq!(back.len(), rgb.len(), "{name}: value count");
    back
}

// ---------------------------------------------------------------------------------------
// Round trips
// ---------------------------------------------------------------------------------------

#[test]
fn exr_round_trip_is_exact() {
    let dir = TestDir::new("exr");
    let (w, h) = (37, 21);
    let mut rgb = test_image(w, h, -2.0, 50.0);
    rgb[0] = 1.0e-30;
    rgb[1] = 3.0e30;
    rgb[2] = -0.0;
    let back = round_trip(&dir, "a.exr", w, h, &rgb);
    for (i, (a, b)) in rgb.iter().zip(&back).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "value {i}: wrote {a}, read {b}");
    }
}

#[test]
fn pfm_round_trip_is_exact() {
    let dir = TestDir::new("pfm");
    let (w, h) = (13, 9);
    let rgb = test_image(w, h, -1.0, 1.0e4);
    let back = round_trip(&dir, "a.pfm", w, h, &rgb);
    for (i, (a, b)) in rgb.iter().zip(&back).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "value {i}: wrote {a}, read {b}");
    }
}

#[test]
fn hdr_round_trip_within_one_percent() {
    let dir = TestDir::new("hdr");
    let (w, h) = (40, 12); // wide enough for run-length-encoded scanlines
    let mut rgb = test_image(w, h, 0.0, 100.0);
    for (i, v) in rgb.iter_mut().enumerate().take(30) {
        *v = 1.0e-3 * (i + 1) as f32; // small values as well
    }
    let back = round_trip(&dir, "a.hdr", w, h, &rgb);
    for (p, (a, b)) in rgb.chunks(3).zip(back.chunks(3)).enumerate() {
        // RGBE shares one exponent per pixel: precision is relative to the largest channel.
        let max = a[0].max(a[1]).max(a[2]);
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 0.01 * max,
                "pixel {p} channel {c}: wrote {}, read {}",
                a[c],
                b[c]
            );
        }
    }
}

#[test]
fn hdr_writes_negative_as_zero() {
    let dir = TestDir::new("hdrneg");
    let back = round_trip(&dir, "n.hdr", 1, 1, &[-1.0, 2.0, -0.5]);
    assert_eq!(back[0], 0.0);
    assert!((back[1] - 2.0).abs() < 0.02);
    assert_eq!(back[2], 0.0);
}

#[test]
fn png_round_trip_within_one_step() {
    let dir = TestDir::new("png");
    let (w, h) = (31, 17);
    let rgb = test_image(w, h, 0.0, 1.0);
    let back = round_trip(&dir, "a.png", w, h, &rgb);
    for (i, (a, b)) in rgb.iter().zip(&back).enumerate() {
        let (ea, eb) = (srgb_encode(*a) * 255.0, srgb_encode(*b) * 255.0);
        assert!(
            (ea - eb).abs() <= 0.5 + 1e-3,
            "value {i}: wrote {a} (level {ea}), read {b} (level {eb})"
        );
    }
}

#[test]
fn png_clamps_and_applies_exposure_and_tone_maps() {
    let dir = TestDir::new("pngopts");
    let path = dir.path("o.png");
    let rgb = [4.0, 0.25, 1.0, 0.0, 0.5, 1.0e9];
    let opts = PngOptions {
        exposure: 1.0,
        tonemap: ToneMap::None,
    };
    write_image(&path, 2, 1, &rgb, &opts).unwrap();
    let (_, _, back) = read_image(&path).unwrap();
    let levels: Vec<u8> = back
        .iter()
        .map(|&v| (srgb_encode(v) * 255.0).round() as u8)
        .collect();
    // 4 -> 8 clamps to 255; 0.25 -> 0.5 -> 188; 1 -> 2 -> 255; 0 -> 0; 0.5 -> 1 -> 255.
    assert_eq!(levels, [255, 188, 255, 0, 255, 255]);

    let reinhard = PngOptions {
        exposure: 0.0,
        tonemap: ToneMap::Reinhard,
    };
    assert_eq!(linear_to_srgb8(1.0, &reinhard), 188); // 1 / (1 + 1) = 0.5
    assert_eq!(linear_to_srgb8(f32::INFINITY, &reinhard), 255);
    let aces = PngOptions {
        exposure: 0.0,
        tonemap: ToneMap::Aces,
    };
    assert_eq!(linear_to_srgb8(0.0, &aces), 0);
    assert_eq!(linear_to_srgb8(1.0e7, &aces), 255);
    let mut last = 0;
    for i in 0..1000 {
        let l = linear_to_srgb8(i as f32 * 0.02, &aces);
        assert!(l >= last, "ACES curve must be monotonic");
        last = l;
    }
    assert_eq!("Reinhard".parse::<ToneMap>(), Ok(ToneMap::Reinhard));
    assert_eq!("aces".parse::<ToneMap>(), Ok(ToneMap::Aces));
    assert!(
        "filmic"
            .parse::<ToneMap>()
            .unwrap_err()
            .contains("reinhard")
    );
}

// ---------------------------------------------------------------------------------------
// sRGB curve
// ---------------------------------------------------------------------------------------

#[test]
fn srgb_curve_known_values() {
    let plain = PngOptions::default();
    assert_eq!(linear_to_srgb8(0.0, &plain), 0);
    assert_eq!(linear_to_srgb8(1.0, &plain), 255);
    assert_eq!(linear_to_srgb8(0.5, &plain), 188);
    assert_eq!(linear_to_srgb8(0.18, &plain), 118); // middle grey
    assert_eq!(linear_to_srgb8(-1.0, &plain), 0);
    assert_eq!(linear_to_srgb8(2.0, &plain), 255);
    assert_eq!(linear_to_srgb8(f32::NAN, &plain), 0);

    // The linear segment below the threshold, the power segment above, continuous at it.
    let t = 0.003_130_8_f32;
    assert!((srgb_encode(t * 0.5) - 12.92 * t * 0.5).abs() < 1e-7);
    let below = srgb_encode(t);
    let above = srgb_encode(t * (1.0 + 1e-6));
    assert!((below - 0.040_45).abs() < 1e-5, "{below}");
    assert!((above - below).abs() < 1e-5, "{below} {above}");
    assert!((srgb_encode(0.5) - 0.735_356_6).abs() < 1e-6);

    // Decoding inverts encoding and the 8-bit levels round-trip.
    for i in 0..=1000 {
        let v = i as f32 / 1000.0;
        assert!((srgb_decode(srgb_encode(v)) - v).abs() < 2e-6, "{v}");
    }
    for level in 0..=255u8 {
        assert_eq!(linear_to_srgb8(srgb8_to_linear(level), &plain), level);
    }
}

// ---------------------------------------------------------------------------------------
// PFM orientation
// ---------------------------------------------------------------------------------------

#[test]
fn pfm_keeps_top_left_and_stores_bottom_row_first() {
    let dir = TestDir::new("pfmorient");
    let path = dir.path("o.pfm");
    let (w, h) = (3u32, 2u32);
    // Top-left pixel (1, 2, 3); everything else distinct.
    let rgb: Vec<f32> = (1..=w * h * 3).map(|v| v as f32).collect();
    write_image(&path, w, h, &rgb, &PngOptions::default()).unwrap();

    let bytes = fs::read(&path).unwrap();
    let header = b"PF\n3 2\n-1.0\n";
    assert_eq!(&bytes[..header.len()], header);
    let data = &bytes[header.len()..];
    assert_eq!(data.len(), (w * h * 3 * 4) as usize);
    let floats: Vec<f32> = data
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    // The first stored row is the bottom row of the image (values 10..=18).
    let row = (w * 3) as usize;
    assert_eq!(&floats[..row], &rgb[row..]);
    assert_eq!(&floats[row..], &rgb[..row]);

    let (_, _, back) = read_image(&path).unwrap();
    assert_eq!(&back[..3], &[1.0, 2.0, 3.0], "top-left stays top-left");
    assert_eq!(back, rgb);
}

#[test]
fn pfm_reads_greyscale_and_big_endian() {
    let dir = TestDir::new("pfmgrey");
    let path = dir.path("g.pfm");
    let mut bytes = b"Pf\n2 1\n1.0\n".to_vec();
    for v in [0.25f32, 4.0] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    fs::write(&path, bytes).unwrap();
    let (w, h, rgb) = read_image(&path).unwrap();
    assert_eq!((w, h), (2, 1));
    assert_eq!(rgb, [0.25, 0.25, 0.25, 4.0, 4.0, 4.0]);
}

// ---------------------------------------------------------------------------------------
// Atomic writes and errors
// ---------------------------------------------------------------------------------------

#[test]
fn writes_leave_no_temporary_files() {
    let dir = TestDir::new("atomic");
    let rgb = test_image(8, 8, 0.0, 1.0);
    for name in ["a.png", "b.exr", "c.hdr", "d.pfm"] {
        write_image(&dir.path(name), 8, 8, &rgb, &PngOptions::default()).unwrap();
    }
    // Overwriting an existing file replaces it whole.
    let other = vec![0.5; 4 * 4 * 3];
    write_image(&dir.path("d.pfm"), 4, 4, &other, &PngOptions::default()).unwrap();
    assert_eq!(read_image(&dir.path("d.pfm")).unwrap(), (4, 4, other));
    assert_eq!(dir.entries(), ["a.png", "b.exr", "c.hdr", "d.pfm"]);
}

#[test]
fn unwritable_target_is_an_output_error_without_partial_file() {
    let dir = TestDir::new("unwritable");
    let rgb = vec![0.5; 2 * 2 * 3];
    let missing = dir.path("no-such-dir").join("out.exr");
    match write_image(&missing, 2, 2, &rgb, &PngOptions::default()) {
        Err(Error::Output { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected an output error, got {other:?}"),
    }
    assert!(dir.entries().is_empty());

    // A failure after the temporary file exists (the target is a directory) cleans up too.
    let target = dir.path("taken.png");
    fs::create_dir(&target).unwrap();
    let err = write_image(&target, 2, 2, &rgb, &PngOptions::default()).unwrap_err();
    assert!(matches!(err, Error::Output { .. }), "{err:?}");
    assert_eq!(err.exit_code(), 2);
    assert_eq!(dir.entries(), ["taken.png"]);
    assert!(fs::read_dir(&target).unwrap().next().is_none());
}

#[test]
fn unknown_extension_is_an_input_error_naming_the_formats() {
    let dir = TestDir::new("ext");
    let rgb = vec![0.0; 3];
    for name in ["out.jpg", "out"] {
        let err = write_image(&dir.path(name), 1, 1, &rgb, &PngOptions::default()).unwrap_err();
        let Error::Input(d) = &err else {
            panic!("expected an input error, got {err:?}")
        };
        for ext in [".png", ".exr", ".hdr", ".pfm"] {
            assert!(d.message.contains(ext), "{}", d.message);
        }
        assert!(matches!(read_image(&dir.path(name)), Err(Error::Input(_))));
    }
    assert!(dir.entries().is_empty());
    // Extensions are case-insensitive.
    assert_eq!(
        ImageFormat::from_path(Path::new("X.PnG")).unwrap(),
        ImageFormat::Png
    );
    write_image(&dir.path("UPPER.EXR"), 1, 1, &rgb, &PngOptions::default()).unwrap();
    assert_eq!(read_image(&dir.path("UPPER.EXR")).unwrap().2, rgb);
}

#[test]
fn missing_or_corrupt_files_are_input_errors() {
    let dir = TestDir::new("corrupt");
    for name in ["a.png", "a.exr", "a.hdr", "a.pfm"] {
        let path = dir.path(name);
        let Err(Error::Input(d)) = read_image(&path) else {
            panic!("{name}: missing file must be an input error")
        };
        assert_eq!(d.file, path);
        fs::write(&path, b"this is not an image").unwrap();
        let Err(Error::Input(d)) = read_image(&path) else {
            panic!("{name}: corrupt file must be an input error")
        };
        assert!(d.message.contains("not a valid"), "{}", d.message);
    }
    // A PFM whose data is shorter than its header says.
    let path = dir.path("short.pfm");
    fs::write(&path, b"PF\n4 4\n-1.0\n\0\0\0\0").unwrap();
    assert!(matches!(read_image(&path), Err(Error::Input(_))));
}

#[test]
fn wrong_buffer_size_is_an_internal_error() {
    let dir = TestDir::new("size");
    let err = write_image(&dir.path("a.pfm"), 2, 2, &[0.0; 5], &PngOptions::default());
    assert!(matches!(err, Err(Error::Internal(_))));
    assert!(dir.entries().is_empty());
}

#[test]
fn nan_and_inf_never_reach_a_file() {
    let dir = TestDir::new("nan");
    let rgb = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.5, 1.0, 2.0];
    for name in ["n.exr", "n.pfm", "n.hdr", "n.png"] {
        let back = round_trip(&dir, name, 2, 1, &rgb);
        assert!(back.iter().all(|v| v.is_finite()), "{name}: {back:?}");
        assert_eq!(&back[..3], &[0.0, 0.0, 0.0], "{name}");
    }
}

// ---------------------------------------------------------------------------------------
// Film
// ---------------------------------------------------------------------------------------

#[test]
fn invalid_samples_are_dropped_and_counted() {
    let mut film = Film::new(2, 2);
    film.add_sample(1, 0, Color::new(f32::NAN, 1.0, 1.0));
    film.add_sample(1, 0, Color::new(1.0, f32::INFINITY, 1.0));
    film.add_sample(1, 0, Color::new(1.0, 1.0, -0.5));
    film.add_sample(1, 0, Color::new(4.0, 8.0, 12.0));
    film.add_sample(0, 1, Color::new(0.0, -0.0, 1.0)); // -0 is fine
    assert_eq!(film.dropped_samples(), 3);
    assert_eq!(film.samples(1, 0), 4, "dropped samples still count");
    assert_eq!(
        film.pixel(1, 0),
        Color::new(1.0, 2.0, 3.0),
        "treated as zero"
    );
    assert_eq!(film.samples(0, 1), 1);
    assert_eq!(film.pixel(0, 0), Color::ZERO, "no samples is black");
    assert_eq!(film.total_samples(), 5);
    assert!(film.to_rgb_f32().iter().all(|v| v.is_finite()));

    let mut tile = FilmTile::new(0, 0, 1, 1);
    tile.add_sample(0, 0, Color::splat(f32::NAN));
    assert_eq!(tile.dropped_samples(), 1);
    film.merge_tile(&tile);
    assert_eq!(film.dropped_samples(), 4);
    assert_eq!(film.samples(0, 0), 1);
}

#[test]
fn high_sample_counts_keep_precision() {
    const N: u64 = 10_000_000;
    let v = 0.1f32;
    let mut film = Film::new(1, 1);
    let mut f32_sum = 0.0f32;
    for _ in 0..N {
        film.add_sample(0, 0, Color::splat(v));
        f32_sum += v;
    }
    let exact = f64::from(v);
    let mean = film.pixel_f64(0, 0)[0];
    assert_eq!(film.samples(0, 0), N);
    assert!(
        ((mean - exact) / exact).abs() < 1e-9,
        "f64 mean {mean} vs {exact}"
    );
    // The same sum in f32 is far off: the test would catch an f32 accumulator.
    let f32_mean = f64::from(f32_sum) / N as f64;
    assert!(
        ((f32_mean - exact) / exact).abs() > 1e-2,
        "f32 mean {f32_mean}"
    );
    assert_eq!(film.pixel(0, 0), Color::splat(v));
}

/// A deterministic radiance for sample `s` of pixel `(x, y)`.
fn radiance(x: u32, y: u32, s: u32) -> Color {
    let h = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663) ^ s.wrapping_mul(83_492_791))
        % 10_007;
    Color::new(
        h as f32 * 0.013,
        (h % 97) as f32 * 0.31,
        1.0 / (1.0 + h as f32),
    )
}

#[test]
fn tile_merge_equals_direct_accumulation() {
    let (w, h, spp) = (23u32, 17u32, 5u32);
    // One pass, all samples of a pixel in one tile: bit-identical to direct accumulation.
    let mut direct = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            for s in 0..spp {
                direct.add_sample(x, y, radiance(x, y, s));
            }
        }
    }
    direct.add_sample(3, 4, Color::splat(f32::NAN));

    let mut tiled = Film::new(w, h);
    let mut tiles = tiled.tiles(8);
    assert_eq!(tiles.len(), 3 * 3);
    let covered: u32 = tiles.iter().map(|t| t.width() * t.height()).sum();
    assert_eq!(covered, w * h);
    for tile in &mut tiles {
        for (x, y) in tile.pixel_coords().collect::<Vec<_>>() {
            for s in 0..spp {
                tile.add_sample(x, y, radiance(x, y, s));
            }
            if (x, y) == (3, 4) {
                tile.add_sample(x, y, Color::splat(f32::NAN));
            }
        }
    }
    // Tiles of one pass are disjoint: merge order does not matter, to the bit.
    let mut reversed = tiled.clone();
    for tile in &tiles {
        tiled.merge_tile(tile);
    }
    for tile in tiles.iter().rev() {
        reversed.merge_tile(tile);
    }
    assert_eq!(tiled, direct);
    assert_eq!(reversed, direct);
    assert_eq!(tiled.to_rgb_f32(), direct.to_rgb_f32());
    assert_eq!(tiled.dropped_samples(), 1);

    // Several passes of one sample each equal direct accumulation in pass order.
    let mut passes = Film::new(w, h);
    for s in 0..spp {
        for mut tile in passes.tiles(5) {
            for (x, y) in tile.pixel_coords().collect::<Vec<_>>() {
                tile.add_sample(x, y, radiance(x, y, s));
            }
            passes.merge_tile(&tile);
        }
    }
    let mut direct_passes = Film::new(w, h);
    for s in 0..spp {
        for y in 0..h {
            for x in 0..w {
                direct_passes.add_sample(x, y, radiance(x, y, s));
            }
        }
    }
    assert_eq!(passes, direct_passes);
}

#[test]
fn films_merge_and_reject_other_sizes() {
    let (w, h) = (6u32, 4u32);
    let mut whole = Film::new(w, h);
    let mut a = Film::new(w, h);
    let mut b = Film::new(w, h);
    for y in 0..h {
        for x in 0..w {
            for s in 0..4 {
                let l = radiance(x, y, s);
                whole.add_sample(x, y, l);
                let part = if s < 2 { &mut a } else { &mut b };
                part.add_sample(x, y, l);
            }
        }
    }
    b.add_sample(0, 0, Color::splat(f32::INFINITY));
    a.merge(&b).unwrap();
    assert_eq!(a.dropped_samples(), 1);
    assert_eq!(a.samples(0, 0), 5);
    assert_eq!(a.samples(5, 3), 4);
    for y in 0..h {
        for x in 0..w {
            let (m, s) = (a.pixel_sum(x, y), whole.pixel_sum(x, y));
            for c in 0..3 {
                assert!((m[c] - s[c]).abs() <= 1e-12 * s[c].abs().max(1.0));
            }
        }
    }

    let before = a.clone();
    let err = a.merge(&Film::new(w, h + 1)).unwrap_err();
    assert!(matches!(err, Error::Input(_)), "{err:?}");
    assert_eq!(a, before, "a failed merge changes nothing");
}

#[test]
fn rgb_layout_is_row_major_from_the_top() {
    let mut film = Film::new(3, 2);
    film.add_sample(1, 0, Color::new(1.0, 2.0, 3.0));
    film.add_sample(0, 1, Color::new(4.0, 5.0, 6.0));
    film.add_sample(0, 1, Color::new(0.0, 1.0, 2.0));
    let rgb = film.to_rgb_f32();
    assert_eq!(rgb.len(), 3 * 2 * 3);
    assert_eq!(&rgb[3..6], &[1.0, 2.0, 3.0]);
    assert_eq!(&rgb[9..12], &[2.0, 3.0, 4.0]);
    let mean = film.mean_color();
    assert!((mean - Color::new(3.0, 5.0, 7.0) / 6.0).abs().max_element() < 1e-6);
    assert_eq!(Film::new(0, 0).mean_color(), Color::ZERO);
}

#[test]
fn film_to_file_and_back() {
    let dir = TestDir::new("film");
    let mut film = Film::new(4, 3);
    for (x, y) in FilmTile::new(0, 0, 4, 3).pixel_coords() {
        film.add_sample(x, y, radiance(x, y, 0));
    }
    let path = dir.path("film.exr");
    let rgb = film.to_rgb_f32();
    write_image(
        &path,
        film.width(),
        film.height(),
        &rgb,
        &PngOptions::default(),
    )
    .unwrap();
    let (w, h, back) = read_image(&path).unwrap();
    assert_eq!((w, h), (4, 3));
    assert_eq!(back, rgb);
}

#[test]
fn feature_buffers_round_trip_bit_for_bit_and_add_as_samples() {
    use caustic_core::film::features::{FeatureSample, FeatureTile};
    let (w, h) = (5, 3);
    let sample = |x: u32, _y: u32, s: u32| FeatureSample {
        albedo: Color::new(0.1 * x as f32, 0.3, 1.0 / (1 + s) as f32),
        normal: [0.6, -0.8, 0.0],
        depth: (!s.is_multiple_of(3)).then_some(1.5 + x as f32 + 0.1 * s as f32),
    };
    let mut film = Film::with_features(w, h);
    let mut tile = FeatureTile::new(0, 0, w, h);
    for y in 0..h {
        for x in 0..w {
            for s in 0..4 {
                tile.add(x, y, &sample(x, y, s));
            }
        }
    }
    film.merge_feature_tile(&tile);
    let mut raw = Vec::new();
    film.write_raw(&mut raw).unwrap();
    assert_eq!(raw.len() as u64, Film::raw_len_of(w, h, false, true));
    let back = Film::read_raw(w, h, &raw).unwrap();
    assert_eq!(back, film);
    let p = &back.feature_pixels().unwrap()[(w + 2) as usize]; // pixel (2, 1)
    assert_eq!((p.count, p.hits), (4, 2));
    // Depth: the mean of samples 1 and 2 (0 and 3 missed), not of all four.
    assert!((p.mean_depth() - (3.5 + 0.15)).abs() < 1e-6);
    assert!((p.mean_albedo()[2] - (1.0 + 0.5 + 1.0 / 3.0 + 0.25) / 4.0).abs() < 1e-6);
    assert_eq!(p.mean_normal(), [0.6, -0.8, 0.0]);
    // A film without features reads as before, and the two do not add.
    let plain = Film::new(w, h);
    let mut raw_plain = Vec::new();
    plain.write_raw(&mut raw_plain).unwrap();
    assert_eq!(raw_plain.len() as u64, Film::raw_len(w, h));
    assert!(!Film::read_raw(w, h, &raw_plain).unwrap().has_features());
    assert!(Film::read_raw(w, h, &raw[..raw.len() - 1]).is_none());
    assert!(film.clone().merge(&plain).is_err());
    // Two halves added give the whole.
    let mut a = Film::with_features(w, h);
    let mut b = Film::with_features(w, h);
    let (mut ta, mut tb) = (FeatureTile::new(0, 0, w, h), FeatureTile::new(0, 0, w, h));
    for y in 0..h {
        for x in 0..w {
            for s in 0..4 {
                let t = if s < 2 { &mut ta } else { &mut tb };
                t.add(x, y, &sample(x, y, s));
            }
        }
    }
    a.merge_feature_tile(&ta);
    b.merge_feature_tile(&tb);
    a.merge(&b).unwrap();
    let (fa, ff) = (a.feature_images().unwrap(), film.feature_images().unwrap());
    assert_eq!(fa.depth, ff.depth);
    for (x, y) in fa.albedo.iter().zip(&ff.albedo) {
        assert!((x - y).abs() < 1e-6);
    }
}
