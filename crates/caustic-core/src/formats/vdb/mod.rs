//! Density grids from OpenVDB `.vdb` files (Museth 2013, "VDB: High-resolution sparse
//! volumes with dynamic topology"; the layout is the one the OpenVDB library's `io::File`
//! writes, file format versions 222 to 224, OpenVDB 3 to 11), resampled onto a dense
//! [`DensityGrid`](crate::medium::DensityGrid) the way a `.vol` file is.
//!
//! What is read: float grids (`Tree_float_5_4_3`, and `_HalfFloat` ones saved as 16-bit
//! floats) with their tree of root tiles, internal nodes of 32^3 and 16^3 entries and
//! leaves of 8^3 voxels (`tree`); values raw, zlib-compressed (`COMPRESS_ZIP`) or in Blosc
//! frames of LZ4 (`COMPRESS_BLOSC`, the library's default, see `blosc`), with or without
//! active-mask compression; the transform when it is a scale and a translation
//! (`ScaleMap`, `ScaleTranslateMap`, their uniform forms and `TranslationMap`). Not read,
//! each a located error: other value types (a vector grid can sit in the same file; pick
//! the float grid by name), rotated or perspective transforms, instanced grids, files
//! written as a stream without grid offsets.
//!
//! Why not a crate: `vdb-rs` 0.6 (Traverse Research, MIT), the one pure-Rust reader, builds
//! C Blosc (`blosc-src`), pins glam <= 0.24 (caustic is on 0.34), and on hostile input
//! panics (`todo!`, `panic!` and `assert!` on unknown versions, transforms and buffer
//! counts) or allocates what the file says (a string length, a compressed size) before
//! checking it against the file. Here every count and length is checked against the bytes
//! left, the decompressed sizes are the ones the tree implies (never the file's), and the
//! dense grid is allocated only after its size is checked against [`MAX_VOXELS`].
//!
//! Placement: voxel `(i, j, k)` of the grid's index space has its centre at world
//! `(i, j, k) * scale + translation` (OpenVDB's cell-centred convention). The dense grid
//! spans the active voxels' bounding box, so its box is half a voxel beyond the outermost
//! active centres, and its voxels are the VDB voxels one for one: the trilinear lookup of
//! the `.vol` grid between their centres is OpenVDB's `BoxSampler`. Inactive voxels and
//! space without nodes have density 0 (a fog volume's convention).

mod blosc;
mod cursor;
mod tree;

use crate::Result;
use crate::desc::limits::MAX_VOXELS;
use crate::geometry::Bounds;
use cursor::Cursor;
use glam::Vec3A;
use std::path::Path;
use tree::{COMPRESS_ACTIVE_MASK, COMPRESS_BLOSC, COMPRESS_ZIP, Codec};

/// The first eight bytes of every `.vdb` file (the 64-bit integer 0x56444220, " BDV").
pub const MAGIC: [u8; 8] = [0x20, 0x42, 0x44, 0x56, 0, 0, 0, 0];
/// The file format versions read: 222 (node mask compression) to 224 (OpenVDB 6 on).
const VERSIONS: std::ops::RangeInclusive<u32> = 222..=224;
/// The grid name picked when none is asked for (then the first float grid).
pub const DEFAULT_GRID: &str = "density";

/// A float grid of a `.vdb` file on a dense voxel array.
#[derive(Debug, Clone, PartialEq)]
pub struct VdbGrid {
    /// The grid's name in the file.
    pub name: String,
    /// The index of the dense array's first voxel in the grid's index space.
    pub index_min: [i32; 3],
    /// Voxels per axis: the active voxels' bounding box.
    pub res: [usize; 3],
    /// The world box the voxels span (their cells, half a voxel beyond the outer centres).
    pub bounds: Bounds,
    /// The densities, x fastest, then y, then z; 0 where no voxel is active.
    pub values: Vec<f32>,
    /// The world size of a voxel per axis.
    pub voxel_size: [f64; 3],
    /// The world position of index (0, 0, 0).
    pub translation: [f64; 3],
}

/// A grid's entry in the file's table of grids.
struct Descriptor {
    name: String,
    ty: String,
    parent: String,
    grid_pos: i64,
    block_pos: i64,
    /// Where the entry starts (for errors).
    at: usize,
}

impl Descriptor {
    fn is_float(&self) -> bool {
        self.ty == "Tree_float_5_4_3" || self.ty == "Tree_float_5_4_3_HalfFloat"
    }

    /// The name without the suffix OpenVDB appends to tell grids of one name apart.
    fn base_name(&self) -> &str {
        self.name.split('\u{1e}').next().unwrap_or("")
    }
}

/// Whether `path` names a `.vdb` file.
pub fn is_vdb_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("vdb"))
}

/// Reads the float grid `grid` of a `.vdb` file's bytes (by default [`DEFAULT_GRID`], or
/// else the first float grid) onto a dense array of its active voxels. Errors name `path`,
/// the byte offset and what was expected.
pub fn parse_vdb(bytes: &[u8], path: &Path, grid: Option<&str>) -> Result<VdbGrid> {
    let mut c = Cursor::new(bytes, path);
    let descriptors = header(&mut c)?;
    let names = || {
        descriptors
            .iter()
            .map(|d| format!("\"{}\" ({})", d.base_name(), d.ty))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let chosen = match grid {
        Some(name) => descriptors.iter().find(|d| d.base_name() == name),
        None => descriptors
            .iter()
            .find(|d| d.base_name() == DEFAULT_GRID && d.is_float())
            .or_else(|| descriptors.iter().find(|d| d.is_float())),
    };
    let Some(d) = chosen else {
        let wanted = grid.map_or("float grid".to_string(), |g| format!("grid named \"{g}\""));
        return Err(c.error_at(0, format!("the file has no {wanted}; it holds {}", names())));
    };
    if !d.is_float() {
        return Err(c.error_at(
            d.at,
            format!(
                "the grid \"{}\" is of type {}; expected a float grid (Tree_float_5_4_3)",
                d.base_name(),
                d.ty
            ),
        ));
    }
    if !d.parent.is_empty() {
        return Err(c.error_at(
            d.at,
            format!(
                "the grid \"{}\" is an instance of \"{}\"; instanced grids are not read",
                d.base_name(),
                d.parent
            ),
        ));
    }
    read_grid(&mut c, d)
}

/// The file header and its table of grids.
fn header(c: &mut Cursor) -> Result<Vec<Descriptor>> {
    let magic = c.array::<8>("the OpenVDB signature")?;
    if magic != MAGIC {
        return Err(c.error_at(
            0,
            "expected the OpenVDB signature (the bytes 20 42 44 56 00 00 00 00)",
        ));
    }
    let version = c.u32("the file format version")?;
    if !VERSIONS.contains(&version) {
        return Err(c.error_at(
            8,
            format!(
                "file format version {version}; versions {} to {} are read (OpenVDB 3 on)",
                VERSIONS.start(),
                VERSIONS.end()
            ),
        ));
    }
    c.u32("the library version")?;
    c.u32("the library version")?;
    let offsets_at = c.at();
    if c.u8("the grid offsets flag")? == 0 {
        return Err(c.error_at(
            offsets_at,
            "the file has no grid offsets (written as a stream); expected a file written by \
             io::File",
        ));
    }
    c.take(36, "the file's UUID")?;
    c.skip_metadata("the file's metadata")?;
    let count = c.u32("the grid count")?;
    let mut descriptors = Vec::new();
    for _ in 0..count {
        // Each entry takes at least 36 bytes: a hostile count runs out of file.
        let at = c.at();
        let name = c.string("a grid's name")?;
        let ty = c.string("a grid's type")?;
        let parent = c.string("a grid's instance parent")?;
        let grid_pos = c.i64("a grid's position")?;
        let block_pos = c.i64("a grid's block position")?;
        let end_pos = c.i64("a grid's end position")?;
        descriptors.push(Descriptor {
            name,
            ty,
            parent,
            grid_pos,
            block_pos,
            at,
        });
        c.seek(end_pos, "the next grid's entry")?;
    }
    Ok(descriptors)
}

/// The grid's compression, transform, tree, and its voxels on a dense array.
fn read_grid(c: &mut Cursor, d: &Descriptor) -> Result<VdbGrid> {
    c.seek(d.grid_pos, "the grid")?;
    let at = c.at();
    let compression = c.u32("the grid's compression flags")?;
    if compression & !(COMPRESS_ZIP | COMPRESS_ACTIVE_MASK | COMPRESS_BLOSC) != 0 {
        return Err(c.error_at(
            at,
            format!(
                "compression flags {compression:#x}; expected zip (1), active mask (2), blosc (4)"
            ),
        ));
    }
    let codec = Codec {
        compression,
        half: d.ty.ends_with("_HalfFloat"),
    };
    c.skip_metadata("the grid's metadata")?;
    let (scale, translation) = transform(c)?;
    let (topology, _background) = tree::topology(c, &codec)?;
    let (index_min, res) = active_box(c, &topology)?;
    let [nx, ny, _] = res;
    let mut values = vec![0.0f32; res.iter().product()];
    let index = |p: [i32; 3]| {
        let r = [0, 1, 2].map(|a| (p[a] - index_min[a]) as usize);
        (r[2] * ny + r[1]) * nx + r[0]
    };
    let check = |c: &Cursor, value: f32, voxel: [i32; 3], at: usize| {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(c.error_at(
                at,
                format!(
                    "the grid \"{}\" has {value} at voxel {voxel:?}; expected finite densities \
                     >= 0 (a fog volume, not a level set)",
                    d.base_name()
                ),
            ))
        }
    };
    for tile in &topology.tiles {
        check(c, tile.value, tile.origin, tile.at)?;
        let s = tile.size;
        for z in 0..s {
            for y in 0..s {
                for x in 0..s {
                    let o = tile.origin;
                    values[index([o[0] + x, o[1] + y, o[2] + z])] = tile.value;
                }
            }
        }
    }
    c.seek(d.block_pos, "the grid's buffers")?;
    let mut reader = c.clone();
    let c: &Cursor = c;
    tree::buffers(
        &mut reader,
        &codec,
        &topology.leaves,
        |leaf, n, value, at| {
            let voxel = tree::leaf_voxel(leaf, n);
            check(c, value, voxel, at)?;
            values[index(voxel)] = value;
            Ok(())
        },
    )?;
    let world =
        |i: i32, a: usize, half: f64| ((i as f64 + half) * scale[a] + translation[a]) as f32;
    let max = [0, 1, 2].map(|a| index_min[a] + res[a] as i32 - 1);
    let bounds = Bounds {
        min: Vec3A::from([0, 1, 2].map(|a| world(index_min[a], a, -0.5))),
        max: Vec3A::from([0, 1, 2].map(|a| world(max[a], a, 0.5))),
    };
    Ok(VdbGrid {
        name: d.base_name().to_string(),
        index_min,
        res,
        bounds,
        values,
        voxel_size: scale,
        translation,
    })
}

/// The grid's transform as a scale and a translation per axis.
fn transform(c: &mut Cursor) -> Result<([f64; 3], [f64; 3])> {
    let at = c.at();
    let map = c.string("the grid's transform")?;
    let what = "the grid's transform";
    let (scale, translation, derived) = match map.as_str() {
        // After the scale: the voxel size, the inverse scale, its square and half of it.
        "ScaleMap" | "UniformScaleMap" => (c.vec3d(what)?, [0.0; 3], 4),
        "ScaleTranslateMap" | "UniformScaleTranslateMap" => {
            let t = c.vec3d(what)?;
            (c.vec3d(what)?, t, 4)
        }
        "TranslationMap" => ([1.0; 3], c.vec3d(what)?, 0),
        other => {
            return Err(c.error_at(
                at,
                format!(
                    "the transform \"{other}\" is not read; expected a scale and a \
                     translation (ScaleMap, ScaleTranslateMap, their Uniform forms, \
                     TranslationMap)"
                ),
            ));
        }
    };
    for _ in 0..derived {
        c.vec3d(what)?;
    }
    let fine = |v: f64| v.is_finite() && v.abs() <= crate::desc::limits::MAX_COORDINATE as f64;
    if !(scale.iter().all(|&s| s > 0.0 && fine(s)) && translation.iter().all(|&t| fine(t))) {
        return Err(c.error_at(
            at,
            format!(
                "a voxel size of {scale:?} and a translation of {translation:?}; expected \
                 sizes > 0 and finite values"
            ),
        ));
    }
    Ok((scale, translation))
}

/// The index box of the active voxels and tiles: its low corner and size, checked against
/// [`MAX_VOXELS`].
fn active_box(c: &Cursor, t: &tree::Topology) -> Result<([i32; 3], [usize; 3])> {
    let mut lo = [i64::MAX; 3];
    let mut hi = [i64::MIN; 3];
    let mut include = |a: [i32; 3], b: [i64; 3]| {
        for k in 0..3 {
            lo[k] = lo[k].min(a[k] as i64);
            hi[k] = hi[k].max(a[k] as i64 + b[k]);
        }
    };
    for tile in &t.tiles {
        include(tile.origin, [tile.size as i64 - 1; 3]);
    }
    for leaf in &t.leaves {
        for n in 0..512 {
            if leaf.mask[n / 64] >> (n % 64) & 1 == 1 {
                include(tree::leaf_voxel(leaf, n), [0; 3]);
            }
        }
    }
    if lo[0] > hi[0] {
        return Err(c.error_at(c.at(), "the grid has no active voxels"));
    }
    let res = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
    let voxels = res
        .iter()
        .try_fold(1u64, |p, &n| p.checked_mul(n))
        .filter(|&v| v <= MAX_VOXELS as u64);
    if voxels.is_none() {
        return Err(c.error_at(
            c.at(),
            format!(
                "the active voxels span {} x {} x {} voxels (index {:?} to {:?}); at most \
                 {MAX_VOXELS} (desc::limits::MAX_VOXELS) are read",
                res[0], res[1], res[2], lo, hi
            ),
        ));
    }
    Ok((lo.map(|v| v as i32), res.map(|n| n as usize)))
}
