//! The bounds a valid scene description stays within, whatever format it came from: past
//! them an image, a photon map or a coordinate would not fit in memory or in `f32`.

/// The largest image width or height a scene file may ask for.
pub const MAX_IMAGE_SIDE: u32 = 65536;
/// The largest number of pixels (width x height) a scene file may ask for.
pub const MAX_PIXELS: u64 = 1 << 28;
/// The largest `[whitted] max_depth`.
pub const MAX_WHITTED_DEPTH: u32 = 1000;
/// The largest magnitude of a coordinate (and of a sphere radius): larger ones would
/// overflow `f32` in areas and intersection tests.
pub const MAX_COORDINATE: f32 = 1e15;
/// The largest `[path] shadow_rays` (and `[photon] shadow_rays`).
pub const MAX_SHADOW_RAYS: u32 = 1024;
/// The largest `[photon] global_photons` and `caustic_photons`.
pub const MAX_PHOTONS: u32 = 100_000_000;
/// The largest `[photon] global_k` and `caustic_k`.
pub const MAX_PHOTON_K: u32 = 4096;
/// The largest `[photon] gather_rays`.
pub const MAX_GATHER_RAYS: u32 = 4096;
/// The largest `[photon] max_depth`.
pub const MAX_PHOTON_DEPTH: u32 = 1000;
/// The largest medium coefficient (sigma_a, sigma_s, 1 / mean_free_path) per unit length:
/// their sum must stay finite in `f32`.
pub const MAX_SIGMA: f32 = 1e30;
/// The most voxels a density grid may have (2^28: 1 GiB of 32-bit densities).
pub const MAX_VOXELS: usize = 1 << 28;
