//! The 5-4-3 tree of a float grid (OpenVDB's `Tree_float_5_4_3`): its topology (root
//! tiles and children, the child and value masks of the internal nodes of 32^3 and 16^3
//! entries, the tile values they hold, the leaves' value masks) and then its buffers (each
//! leaf's mask again and its 8^3 values), in the order OpenVDB's `writeTopology` and
//! `writeBuffers` write them (file format 222 and later).
//!
//! Values are read as OpenVDB's `readCompressedValues` reads them: a byte saying which
//! values follow (all of them, or only the active ones with at most two distinct inactive
//! values restored by a selection mask), then the values, raw, zlib-compressed or in a
//! Blosc frame, each preceded by its compressed length (negative: stored raw), as 32-bit
//! floats or, for a `_HalfFloat` grid, as 16-bit ones.

use super::blosc;
use super::cursor::Cursor;
use crate::Error;
use crate::desc::limits::MAX_VOXELS;

/// Leaves at most: a box of [`MAX_VOXELS`] meets fewer aligned 8^3 blocks than this, so a
/// file with more is too large anyway, and its list stays small (about 80 MB).
const MAX_LEAVES: usize = MAX_VOXELS / 256;

/// The grid's compression flags (`io::COMPRESS_*`).
pub(super) const COMPRESS_ZIP: u32 = 0x1;
pub(super) const COMPRESS_ACTIVE_MASK: u32 = 0x2;
pub(super) const COMPRESS_BLOSC: u32 = 0x4;

/// How a grid's values are stored.
pub(super) struct Codec {
    pub(super) compression: u32,
    pub(super) half: bool,
}

/// A leaf: its origin (a multiple of 8) and which of its 512 voxels are active.
pub(super) struct Leaf {
    pub(super) origin: [i32; 3],
    pub(super) mask: [u64; 8],
}

/// An active tile: a cube of `size` voxels from `origin`, all of one value.
pub(super) struct Tile {
    pub(super) origin: [i32; 3],
    pub(super) size: i32,
    pub(super) value: f32,
    /// Where its value was read (for errors).
    pub(super) at: usize,
}

/// A tree's topology: its leaves, in the order their buffers follow, and its active tiles.
pub(super) struct Topology {
    pub(super) leaves: Vec<Leaf>,
    pub(super) tiles: Vec<Tile>,
    /// The voxels of the tiles, together.
    tile_voxels: u64,
}

impl Topology {
    /// Adds an active tile, refusing tiles of more than [`MAX_VOXELS`] in all (before they
    /// are listed: a node's mask can name 32768 tiles).
    fn tile(&mut self, c: &Cursor, tile: Tile) -> Result<(), Error> {
        self.tile_voxels += (tile.size as u64).pow(3);
        if self.tile_voxels > MAX_VOXELS as u64 {
            return Err(c.error_at(
                tile.at,
                format!(
                    "the active tiles hold more than {MAX_VOXELS} voxels \
                     (desc::limits::MAX_VOXELS), the most a grid may have"
                ),
            ));
        }
        self.tiles.push(tile);
        Ok(())
    }
}

/// The bits of a node mask, 64 to a word as OpenVDB saves them.
fn mask(c: &mut Cursor, bits: usize, what: &str) -> Result<Vec<u64>, Error> {
    let bytes = c.take(bits / 8, what)?;
    Ok(bytes
        .chunks_exact(8)
        .map(|w| u64::from_le_bytes(w.try_into().expect("eight bytes")))
        .collect())
}

fn is_on(mask: &[u64], i: usize) -> bool {
    mask[i / 64] >> (i % 64) & 1 == 1
}

/// The position of entry `n` of a node of `2^log2` entries per axis (x slowest, z
/// fastest, OpenVDB's `offsetToLocalCoord`).
fn local(n: usize, log2: u32) -> [i32; 3] {
    let m = (1usize << log2) - 1;
    [
        (n >> (2 * log2)) as i32,
        ((n >> log2) & m) as i32,
        (n & m) as i32,
    ]
}

fn half_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = match exp {
        0 if frac == 0 => sign,
        // Subnormal: frac * 2^-24, exact in f32.
        0 => return sign_of(sign) * frac as f32 * (-24f32).exp2(),
        31 => sign | 0x7f80_0000 | (frac << 13),
        _ => sign | ((exp + 112) << 23) | (frac << 13),
    };
    f32::from_bits(bits)
}

fn sign_of(sign_bit: u32) -> f32 {
    if sign_bit == 0 { 1.0 } else { -1.0 }
}

/// `count` values of a node whose value mask is `value_mask` (OpenVDB's
/// `readCompressedValues`); `what` names the node for errors.
pub(super) fn values(
    c: &mut Cursor,
    codec: &Codec,
    value_mask: &[u64],
    count: usize,
    what: &str,
) -> Result<Vec<f32>, Error> {
    let start = c.at();
    let metadata = c.u8(what)?;
    if metadata > 6 {
        return Err(c.error_at(
            start,
            format!("{what}: a value compression code of {metadata}; expected 0 to 6"),
        ));
    }
    // 2, 4, 5: one inactive value (two for 5), as full floats even in half grids.
    let mut inactive = [0.0f32; 2];
    if matches!(metadata, 2 | 4 | 5) {
        inactive[0] = c.f32(what)?;
        if metadata == 5 {
            inactive[1] = c.f32(what)?;
        }
    }
    let selection = if matches!(metadata, 3..=5) {
        Some(mask(c, count, what)?)
    } else {
        None
    };
    let active: usize = value_mask.iter().map(|w| w.count_ones() as usize).sum();
    let stored = if codec.compression & COMPRESS_ACTIVE_MASK != 0 && metadata != 6 {
        active
    } else {
        count
    };
    let size = if codec.half { 2 } else { 4 };
    let bytes = stored * size;
    let data_at = c.at();
    // OpenVDB's `HalfReader` reads nothing at all for no values; `readData` still reads
    // a compressed length (and Blosc an empty frame).
    let data: std::borrow::Cow<[u8]> = if codec.half && stored == 0 {
        (&[][..]).into()
    } else if codec.compression & (COMPRESS_ZIP | COMPRESS_BLOSC) != 0 {
        let n = c.i64(what)?;
        if n <= 0 {
            if n.unsigned_abs() != bytes as u64 {
                return Err(c.error_at(
                    data_at,
                    format!("{what}: {} raw bytes; expected {bytes}", n.unsigned_abs()),
                ));
            }
            c.take(bytes, what)?.into()
        } else {
            let frame_at = c.at();
            let frame = c.take(n as usize, what)?;
            let out = if codec.compression & COMPRESS_BLOSC != 0 {
                blosc::decompress(frame, bytes)
            } else {
                miniz_oxide::inflate::decompress_to_vec_zlib_with_limit(frame, bytes)
                    .map_err(|e| format!("cannot inflate it ({:?})", e.status))
                    .and_then(|out| {
                        if out.len() == bytes {
                            Ok(out)
                        } else {
                            Err(format!(
                                "it inflates to {} bytes; expected {bytes}",
                                out.len()
                            ))
                        }
                    })
            };
            out.map_err(|e| c.error_at(frame_at, format!("{what}: {e}")))?
                .into()
        }
    } else {
        c.take(bytes, what)?.into()
    };
    let decoded: Vec<f32> = if codec.half {
        data.chunks_exact(2)
            .map(|b| half_to_f32(u16::from_le_bytes([b[0], b[1]])))
            .collect()
    } else {
        data.chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().expect("four bytes")))
            .collect()
    };
    if stored == count {
        return Ok(decoded);
    }
    // Only the active values were stored: put the inactive ones back.
    let mut next = decoded.into_iter();
    Ok((0..count)
        .map(|i| {
            if is_on(value_mask, i) {
                next.next().unwrap_or(0.0)
            } else if selection.as_ref().is_some_and(|s| is_on(s, i)) {
                inactive[1]
            } else {
                inactive[0]
            }
        })
        .collect())
}

/// Reads the topology of the tree (after the grid's transform); returns it and the
/// background value.
pub(super) fn topology(c: &mut Cursor, codec: &Codec) -> Result<(Topology, f32), Error> {
    let at = c.at();
    let buffers = c.u32("the tree's buffer count")?;
    if buffers != 1 {
        return Err(c.error_at(at, format!("the tree has {buffers} buffers; expected 1")));
    }
    let background = c.f32("the background value")?;
    let tiles = c.u32("the root's tile count")?;
    let children = c.u32("the root's child count")?;
    let mut t = Topology {
        leaves: Vec::new(),
        tiles: Vec::new(),
        tile_voxels: 0,
    };
    for _ in 0..tiles {
        let origin = c.coord("a root tile")?;
        let at = c.at();
        let value = c.f32("a root tile")?;
        if c.u8("a root tile")? != 0 {
            let tile = Tile {
                origin,
                size: 4096,
                value,
                at,
            };
            t.tile(c, tile)?;
        }
    }
    for _ in 0..children {
        let at = c.at();
        let origin = c.coord("a root child's origin")?;
        if origin
            .iter()
            .any(|&o| o % 4096 != 0 || o.unsigned_abs() > 1 << 30)
        {
            return Err(c.error_at(
                at,
                format!("a root child at {origin:?}; expected multiples of 4096 within 2^30 of 0"),
            ));
        }
        internal(c, codec, origin, 5, &mut t)?;
    }
    Ok((t, background))
}

/// An internal node of `2^log2` entries per axis (5: children of 128 voxels, 4: leaves
/// of 8).
fn internal(
    c: &mut Cursor,
    codec: &Codec,
    origin: [i32; 3],
    log2: u32,
    t: &mut Topology,
) -> Result<(), Error> {
    let entries = 1usize << (3 * log2);
    let child_log2 = if log2 == 5 { 7 } else { 3 };
    let what = if log2 == 5 {
        "an internal node of 32^3"
    } else {
        "an internal node of 16^3"
    };
    let child_mask = mask(c, entries, what)?;
    let value_mask = mask(c, entries, what)?;
    let at = c.at();
    let values = values(c, codec, &value_mask, entries, what)?;
    let offset = |n: usize| {
        let l = local(n, log2);
        [0, 1, 2].map(|a| origin[a] + (l[a] << child_log2))
    };
    for (n, &value) in values.iter().enumerate() {
        if is_on(&value_mask, n) && !is_on(&child_mask, n) {
            let tile = Tile {
                origin: offset(n),
                size: 1 << child_log2,
                value,
                at,
            };
            t.tile(c, tile)?;
        }
    }
    for n in 0..entries {
        if is_on(&child_mask, n) {
            if log2 == 5 {
                internal(c, codec, offset(n), 4, t)?;
            } else {
                if t.leaves.len() == MAX_LEAVES {
                    return Err(c.error_at(
                        c.at(),
                        format!(
                            "more than {MAX_LEAVES} leaves; a grid of at most {MAX_VOXELS} \
                             voxels (desc::limits::MAX_VOXELS) has fewer"
                        ),
                    ));
                }
                let m = mask(c, 512, "a leaf's value mask")?;
                t.leaves.push(Leaf {
                    origin: offset(n),
                    mask: m.try_into().expect("eight words"),
                });
            }
        }
    }
    Ok(())
}

/// Reads the leaves' buffers (from the grid's block position), calling `visit(leaf,
/// voxel, value, byte)` for each active voxel: `voxel` indexes the leaf's 8^3 (x slowest),
/// `byte` is where the leaf's values begin.
pub(super) fn buffers(
    c: &mut Cursor,
    codec: &Codec,
    leaves: &[Leaf],
    mut visit: impl FnMut(&Leaf, usize, f32, usize) -> Result<(), Error>,
) -> Result<(), Error> {
    for leaf in leaves {
        let at = c.at();
        let m = mask(c, 512, "a leaf's value mask")?;
        if m[..] != leaf.mask[..] {
            return Err(c.error_at(
                at,
                format!(
                    "the value mask of the leaf at {:?} differs from the one in the tree's \
                     topology",
                    leaf.origin
                ),
            ));
        }
        let data_at = c.at();
        let v = values(c, codec, &m, 512, "a leaf's values")?;
        for (i, &value) in v.iter().enumerate() {
            if is_on(&m, i) {
                visit(leaf, i, value, data_at)?;
            }
        }
    }
    Ok(())
}

/// The position of voxel `n` of a leaf.
pub(super) fn leaf_voxel(leaf: &Leaf, n: usize) -> [i32; 3] {
    let l = local(n, 3);
    [0, 1, 2].map(|a| leaf.origin[a] + l[a])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_convert_exactly() {
        assert_eq!(half_to_f32(0x3c00), 1.0);
        assert_eq!(half_to_f32(0xc000), -2.0);
        assert_eq!(half_to_f32(0x3400), 0.25);
        assert_eq!(half_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(half_to_f32(0x7bff), 65504.0);
        assert!(half_to_f32(0x7e00).is_nan());
        assert_eq!(half_to_f32(0x7c00), f32::INFINITY);
    }

    #[test]
    fn local_coordinates_put_z_fastest() {
        assert_eq!(local(1, 3), [0, 0, 1]);
        assert_eq!(local(8, 3), [0, 1, 0]);
        assert_eq!(local(64, 3), [1, 0, 0]);
        assert_eq!(local(32 * 32 + 2, 5), [1, 0, 2]);
    }
}
