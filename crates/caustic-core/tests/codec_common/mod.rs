//! Helpers shared by the codec tests: pixel fingerprints, deterministic noise, scratch files
//! and expectation tables that print themselves when they no longer hold.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use caustic_core::Error;
use caustic_core::image_io::read_image;

/// FNV-1a, 64 bits: a fingerprint of decoded pixels.
pub fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// `n` deterministic pseudo-random bytes.
pub fn noise(n: usize, seed: u64) -> Vec<u8> {
    let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 32) as u8
        })
        .collect()
}

/// Compares `got` with `want` line by line; on any difference prints the whole of `got`
/// (ready to paste) and fails.
pub fn check_table(what: &str, got: &[String], want: &[&str]) {
    if got.iter().map(String::as_str).ne(want.iter().copied()) {
        let mut report = String::new();
        for (i, g) in got.iter().enumerate() {
            let mark = if want.get(i) == Some(&g.as_str()) {
                ' '
            } else {
                '!'
            };
            report.push_str(&format!("{mark}    {g:?},\n"));
        }
        panic!(
            "{what} changed ({} expected, {} now; `!` marks a difference):\n{report}",
            want.len(),
            got.len()
        );
    }
}

/// A path for a file of this test run (the directory is made on first use).
pub fn scratch(name: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = std::env::temp_dir().join(format!("caustic-codecs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{}-{name}", N.fetch_add(1, Ordering::Relaxed)))
}

/// Reads `path` with `read_image`: its size and a fingerprint of the values, or the message
/// of the refusal.
pub fn read_line(name: &str, path: &Path) -> String {
    match read_image(path) {
        Ok((w, h, rgb)) => {
            let bits = rgb.iter().flat_map(|v| v.to_bits().to_le_bytes());
            format!("{name} {w}x{h} {:016x}", fnv(bits))
        }
        Err(Error::Input(d)) => format!("{name} error: {}", d.message),
        Err(e) => format!("{name} other error: {e}"),
    }
}

/// [`read_line`] of `bytes` written to a scratch file called `file_name`.
pub fn read_bytes(name: &str, file_name: &str, bytes: &[u8]) -> String {
    let path = scratch(file_name);
    std::fs::write(&path, bytes).unwrap();
    let line = read_line(name, &path);
    let _ = std::fs::remove_file(&path);
    line
}
