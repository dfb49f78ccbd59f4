//! The reference image when none is given: a long path-traced render, kept in a cache
//! keyed by the scene's content so that later comparisons of the same scene reuse it.
//!
//! The cache is a directory of EXR files (`$XDG_CACHE_HOME/caustic/references`, else
//! `~/.cache/caustic/references`, or `--cache-dir`), one per scene hash, image size and
//! sample count. Files are written atomically; one that cannot be read or has the wrong
//! size is rendered again and replaced.

use super::Image;
use caustic_core::checkpoint::scene_hash;
use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::image_io::{PngOptions, read_image, write_image};
use caustic_core::sampling::mix64;
use std::path::{Path, PathBuf};

/// The reference's seed: another sequence than the renders it is compared with, whose
/// errors would otherwise be correlated with its own.
pub fn reference_seed(seed: u64) -> u64 {
    mix64(seed ^ 0x7265_6665_7265_6e63) // "referenc"
}

/// The scene as the reference renders it: path tracing, `spp` samples, its own seed.
pub fn reference_desc(desc: &SceneDesc, spp: u32) -> SceneDesc {
    let mut d = desc.clone();
    d.render.integrator = IntegratorKind::Path;
    d.render.spp = spp;
    d.render.seed = reference_seed(desc.render.seed);
    d.warnings.clear(); // notes about loading, not content
    d
}

/// The default cache directory: `$XDG_CACHE_HOME/caustic/references`, else
/// `$HOME/.cache/caustic/references`; `None` when neither variable is set (and absolute).
pub fn default_cache_dir() -> Option<PathBuf> {
    let absolute = |name: &str| {
        std::env::var_os(name)
            .map(PathBuf::from)
            .filter(|p| p.is_absolute())
    };
    let base = absolute("XDG_CACHE_HOME").or_else(|| absolute("HOME").map(|h| h.join(".cache")));
    base.map(|b| b.join("caustic").join("references"))
}

/// The cache file of the reference described by `reference` (see [`reference_desc`]): the
/// key ([`cache_key`]) covers the whole description, texels included, and the renderer's
/// version, so geometry, materials, textures, camera, size, sample count, settings and a
/// new caustic all change the name.
pub fn cache_path(dir: &Path, reference: &SceneDesc) -> PathBuf {
    dir.join(format!(
        "{}-{}x{}-{}spp.exr",
        cache_key(reference, caustic_core::VERSION),
        reference.camera.width,
        reference.camera.height,
        reference.render.spp
    ))
}

/// The hash that names a reference's cache file: the scene's content hash
/// ([`scene_hash`]) and the version of the renderer that made it, hashed together, so
/// that a release that fixes a bug does not keep serving the old reference.
pub fn cache_key(reference: &SceneDesc, version: &str) -> String {
    let mut h = mix64(u64::from_str_radix(&scene_hash(reference), 16).unwrap_or(0));
    for b in version.bytes() {
        h = mix64(h ^ b as u64);
    }
    format!("{h:016x}")
}

/// The cached image at `path` if it is there, readable and `width` x `height`.
pub fn load(path: &Path, width: u32, height: u32) -> Option<Image> {
    if !path.is_file() {
        return None;
    }
    match read_image(path) {
        Ok((w, h, rgb)) if (w, h) == (width, height) => Some(Image {
            width: w,
            height: h,
            rgb,
        }),
        _ => None,
    }
}

/// Stores `image` at `path` (creating the directory), atomically.
pub fn store(path: &Path, image: &Image) -> caustic_core::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| caustic_core::Error::Output {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    write_image(
        path,
        image.width,
        image.height,
        &image.rgb,
        &PngOptions::default(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_follows_content_size_and_samples() {
        let desc = caustic_core::formats::builtin::cornell_spheres();
        let dir = Path::new("/c");
        let base = cache_path(dir, &reference_desc(&desc, 1024));
        // The integrator and seed the scene asks for do not matter; the reference's do.
        let mut other = desc.clone();
        other.render.integrator = IntegratorKind::Photon;
        other.render.spp = 3;
        assert_eq!(cache_path(dir, &reference_desc(&other, 1024)), base);
        assert_ne!(cache_path(dir, &reference_desc(&desc, 2048)), base);
        let mut small = desc.clone();
        small.camera.width = 64;
        assert_ne!(cache_path(dir, &reference_desc(&small, 1024)), base);
        let mut moved = desc.clone();
        moved.camera.eye.x += 0.01;
        assert_ne!(cache_path(dir, &reference_desc(&moved, 1024)), base);
        assert!(base.to_str().unwrap().ends_with("-256x256-1024spp.exr"));
        assert_ne!(reference_seed(desc.render.seed), desc.render.seed);
    }

    #[test]
    fn the_key_changes_with_the_renderer_version() {
        let desc = reference_desc(&caustic_core::formats::builtin::cornell_spheres(), 1024);
        let now = cache_key(&desc, caustic_core::VERSION);
        assert_eq!(cache_key(&desc, caustic_core::VERSION), now);
        assert_ne!(cache_key(&desc, "0.0.0-older"), now);
        assert_ne!(
            cache_key(&desc, &format!("{}.1", caustic_core::VERSION)),
            now
        );
        assert!(
            cache_path(Path::new("/c"), &desc)
                .to_str()
                .unwrap()
                .starts_with(&format!("/c/{now}-"))
        );
    }
}
