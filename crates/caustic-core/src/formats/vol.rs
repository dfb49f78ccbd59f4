//! Density grids in Mitsuba's `.vol` format (Mitsuba 0.6 and 3, the `gridvolume` plugin's
//! documentation): a 48-byte little-endian header, then the voxels.
//!
//! | bytes | content |
//! | --- | --- |
//! | 0-2 | `VOL` |
//! | 3 | version, 3 |
//! | 4-7 | encoding, 1 = 32-bit float (the only one read here) |
//! | 8-19 | the voxel counts x, y, z |
//! | 20-23 | channels: 1 (a density) |
//! | 24-47 | the bounding box, min x y z then max x y z, as floats |
//! | 48- | the values, x fastest, then y, then z |
//!
//! Every size is checked against the file's length before anything is allocated.

use crate::desc::limits::MAX_VOXELS;
use crate::geometry::Bounds;
use crate::{Diagnostic, Result};
use glam::Vec3A;
use std::path::Path;

/// The header's length.
const HEADER: usize = 48;

/// A density grid as a file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct VolGrid {
    /// Voxels per axis.
    pub res: [usize; 3],
    /// The box the file says the grid spans.
    pub bounds: Bounds,
    /// The densities, x fastest.
    pub values: Vec<f32>,
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().expect("four bytes"))
}

fn f32_at(bytes: &[u8], at: usize) -> f32 {
    f32::from_le_bytes(bytes[at..at + 4].try_into().expect("four bytes"))
}

/// Reads a `.vol` file's bytes; errors name `path`, the byte offset and what was expected.
pub fn parse_vol(bytes: &[u8], path: &Path) -> Result<VolGrid> {
    let fail = |at: usize, what: String| -> crate::Error {
        Diagnostic::whole_file(path, format!("byte {at}: {what}")).into()
    };
    if bytes.len() < HEADER {
        return Err(fail(
            bytes.len(),
            format!(
                "the file ends inside the {HEADER}-byte header of a .vol density grid ({} bytes)",
                bytes.len()
            ),
        ));
    }
    if &bytes[0..3] != b"VOL" {
        return Err(fail(
            0,
            "expected the signature \"VOL\" of a .vol density grid".into(),
        ));
    }
    if bytes[3] != 3 {
        return Err(fail(
            3,
            format!("expected .vol version 3, found {}", bytes[3]),
        ));
    }
    let encoding = u32_at(bytes, 4);
    if encoding != 1 {
        return Err(fail(
            4,
            format!("expected encoding 1 (32-bit floats), found {encoding}"),
        ));
    }
    let res = [8, 12, 16].map(|at| u32_at(bytes, at) as usize);
    if let Some(axis) = res.iter().position(|&n| n == 0) {
        return Err(fail(
            8 + 4 * axis,
            "a voxel count is 0; expected at least 1".into(),
        ));
    }
    let channels = u32_at(bytes, 20);
    if channels != 1 {
        return Err(fail(
            20,
            format!("expected 1 channel (a density), found {channels}"),
        ));
    }
    let voxels = res
        .iter()
        .try_fold(1usize, |a, &n| a.checked_mul(n))
        .filter(|&v| v <= MAX_VOXELS);
    let Some(voxels) = voxels else {
        return Err(fail(
            8,
            format!(
                "a grid of {} x {} x {} voxels; at most {MAX_VOXELS} are read",
                res[0], res[1], res[2]
            ),
        ));
    };
    let expected = HEADER + 4 * voxels;
    if bytes.len() != expected {
        return Err(fail(
            bytes.len().min(expected),
            format!(
                "{} x {} x {} voxels of 4 bytes need a file of {expected} bytes; it has {}",
                res[0],
                res[1],
                res[2],
                bytes.len()
            ),
        ));
    }
    let corner = |at: usize| {
        Vec3A::new(
            f32_at(bytes, at),
            f32_at(bytes, at + 4),
            f32_at(bytes, at + 8),
        )
    };
    let bounds = Bounds {
        min: corner(24),
        max: corner(36),
    };
    let mut values = Vec::with_capacity(voxels);
    for (i, chunk) in bytes[HEADER..].chunks_exact(4).enumerate() {
        let v = f32::from_le_bytes(chunk.try_into().expect("four bytes"));
        if !(v.is_finite() && v >= 0.0) {
            return Err(fail(
                HEADER + 4 * i,
                format!("voxel {i} is {v}; expected a finite density >= 0"),
            ));
        }
        values.push(v);
    }
    Ok(VolGrid {
        res,
        bounds,
        values,
    })
}

/// The bytes of a `.vol` file of one channel (for tests and tools that write grids).
pub fn write_vol(res: [usize; 3], bounds: Bounds, values: &[f32]) -> Vec<u8> {
    assert_eq!(values.len(), res.iter().product::<usize>());
    let mut out = Vec::with_capacity(HEADER + 4 * values.len());
    out.extend_from_slice(b"VOL");
    out.push(3);
    out.extend_from_slice(&1u32.to_le_bytes());
    for n in res {
        out.extend_from_slice(&(n as u32).to_le_bytes());
    }
    out.extend_from_slice(&1u32.to_le_bytes());
    for v in bounds
        .min
        .to_array()
        .into_iter()
        .chain(bounds.max.to_array())
    {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Bounds {
        Bounds {
            min: Vec3A::ZERO,
            max: Vec3A::ONE,
        }
    }

    #[test]
    fn a_written_grid_reads_back() {
        let values: Vec<f32> = (0..24).map(|i| i as f32 * 0.5).collect();
        let bytes = write_vol([2, 3, 4], unit(), &values);
        let grid = parse_vol(&bytes, Path::new("g.vol")).unwrap();
        assert_eq!(grid.res, [2, 3, 4]);
        assert_eq!(grid.bounds, unit());
        assert_eq!(grid.values, values);
    }

    #[test]
    fn bad_headers_and_sizes_are_located_errors() {
        let good = write_vol([2, 2, 2], unit(), &[1.0; 8]);
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (
                good[..20].to_vec(),
                "byte 20: the file ends inside the 48-byte header",
            ),
            (
                [b"VOX".as_slice(), &good[3..]].concat(),
                "byte 0: expected the signature",
            ),
            (
                good[..good.len() - 1].to_vec(),
                "need a file of 80 bytes; it has 79",
            ),
            (
                {
                    let mut b = good.clone();
                    b[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
                    b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
                    b
                },
                "at most",
            ),
            (
                {
                    let mut b = good.clone();
                    b[48..52].copy_from_slice(&f32::NAN.to_le_bytes());
                    b
                },
                "byte 48: voxel 0 is NaN",
            ),
            (
                {
                    let mut b = good.clone();
                    b[20] = 3;
                    b
                },
                "byte 20: expected 1 channel",
            ),
        ];
        for (bytes, expected) in cases {
            let err = parse_vol(&bytes, Path::new("g.vol"))
                .unwrap_err()
                .to_string();
            assert!(err.contains(expected), "{err:?} lacks {expected:?}");
            assert!(err.contains("g.vol"), "{err:?} names no file");
        }
    }
}
