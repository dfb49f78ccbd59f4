//! The film: where radiance samples are accumulated into pixels.
//!
//! Pixels are addressed as `(x, y)` with `x` to the right and `y` *down* from the top row,
//! like a raster image: pixel `(0, 0)` is the top-left corner of the picture.
//!
//! The reconstruction filter is a box one pixel wide: each sample counts for the pixel it
//! falls in, with weight 1, so a pixel's value is the mean of its samples. Each pixel keeps
//! the sum of its samples in `f64` per channel (an `f32` sum stops growing once it is about
//! 2^24 times larger than a sample, which happens at high sample counts) and its sample
//! count.
//!
//! # Invalid samples
//!
//! A sample with a NaN, infinite or negative component never reaches the sums. It is
//! *dropped*: its value is not added, but it still counts as a sample taken for its pixel,
//! and the film's [`dropped_samples`](Film::dropped_samples) count goes up by one. A dropped
//! sample is thus treated as a sample of value zero: the mean stays an unbiased estimate of
//! the finite part of the integrand, and the rare bad path darkens the pixel by one sample
//! instead of poisoning it. The renderer reports the count so that a systematic problem is
//! seen rather than hidden.
//!
//! # Tiles and determinism
//!
//! A parallel render splits the film into [`FilmTile`]s ([`Film::tiles`]); each worker fills
//! its own tile and the tiles are merged back with [`Film::merge_tile`]. A tile holds its own
//! sums starting from zero and merging adds them to the film's, pixel by pixel. Within one
//! pass the tiles are disjoint, so the order in which they are merged does not change a
//! single bit; across passes the result depends only on the order of the passes, which the
//! renderer fixes. [`Film::merge`] adds whole films the same way, for renders split into
//! parts.

use crate::Color;
use crate::error::{Diagnostic, Error};

pub mod features;

use features::{FeatureImages, FeaturePixel, FeatureTile};

/// One pixel's accumulator: the sum of its samples and how many were taken.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct PixelSum {
    sum: [f64; 3],
    count: u64,
}

impl PixelSum {
    /// Adds one sample; returns `false` (and adds nothing but the count) when it is invalid.
    #[inline]
    fn add(&mut self, l: Color) -> bool {
        self.count += 1;
        if !is_valid_sample(l) {
            return false;
        }
        self.sum[0] += f64::from(l.r());
        self.sum[1] += f64::from(l.g());
        self.sum[2] += f64::from(l.b());
        true
    }

    #[inline]
    fn add_sum(&mut self, other: &PixelSum) {
        self.sum[0] += other.sum[0];
        self.sum[1] += other.sum[1];
        self.sum[2] += other.sum[2];
        self.count += other.count;
    }

    #[inline]
    fn mean_f64(&self) -> [f64; 3] {
        if self.count == 0 {
            return [0.0; 3];
        }
        let n = self.count as f64;
        [self.sum[0] / n, self.sum[1] / n, self.sum[2] / n]
    }

    #[inline]
    fn mean(&self) -> Color {
        let [r, g, b] = self.mean_f64();
        Color::new(r as f32, g as f32, b as f32)
    }
}

/// One pixel's statistics of stochastic progressive photon mapping (Hachisuka & Jensen
/// 2009; pbrt-v3 sec. 16.2 names them N, R and tau): what carries a pixel from one pass to
/// the next. The film's sums then hold the pixel's image ([`Film::set_pixel_sum`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhotonPixel {
    /// Sum over the passes of the light that needs no photons: emission seen along the
    /// camera path and direct light at its visible point.
    pub direct: [f64; 3],
    /// tau: the flux gathered so far, rescaled to the current radius at every update.
    pub tau: [f64; 3],
    /// R: the current search radius; 0 before the pixel's first update (the integrator's
    /// initial radius then holds).
    pub radius: f64,
    /// N: the photon count accumulated at the current radius.
    pub photons: f64,
}

impl PhotonPixel {
    /// The eight numbers in storage order.
    fn words(&self) -> [f64; 8] {
        let [d0, d1, d2] = self.direct;
        let [t0, t1, t2] = self.tau;
        [d0, d1, d2, t0, t1, t2, self.radius, self.photons]
    }

    /// True when every number is finite and not negative (what a stored state must hold).
    pub fn is_valid(&self) -> bool {
        self.words().iter().all(|w| w.is_finite() && *w >= 0.0)
    }
}

/// Bytes per pixel of the feature buffers in [`Film::write_raw`]: nine little-endian
/// words ([`FeaturePixel`]).
pub const FEATURE_PIXEL_BYTES: u64 = 72;

/// Whether a radiance sample may be accumulated: every component finite and not negative.
#[inline]
pub fn is_valid_sample(l: Color) -> bool {
    l.is_finite() && l.is_non_negative()
}

/// An image being rendered: per pixel the sum of its radiance samples and their count.
///
/// See the [module documentation](self) for the pixel convention, the filter, how invalid
/// samples are handled and how tiles merge.
#[derive(Debug, Clone, PartialEq)]
pub struct Film {
    /// The whole image as one tile at (0, 0): films and tiles accumulate alike.
    whole: FilmTile,
    /// Per-pixel progressive photon mapping statistics, for a film that SPPM renders.
    photon_pixels: Option<Vec<PhotonPixel>>,
    /// Per-pixel feature sums (albedo, normal, depth), for a film that keeps them.
    features: Option<Vec<FeaturePixel>>,
}

impl Film {
    /// A black film of `width` x `height` pixels with no samples.
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            whole: FilmTile::new(0, 0, width, height),
            photon_pixels: None,
            features: None,
        }
    }

    /// A black film that also keeps feature buffers ([`features`]): the renderer then
    /// traces every sample's first hit for them.
    pub fn with_features(width: u32, height: u32) -> Film {
        let mut film = Film::new(width, height);
        film.features = Some(vec![
            FeaturePixel::default();
            width as usize * height as usize
        ]);
        film
    }

    /// True when this film keeps feature buffers.
    pub fn has_features(&self) -> bool {
        self.features.is_some()
    }

    /// The feature sums, row-major, if this film keeps them.
    pub fn feature_pixels(&self) -> Option<&[FeaturePixel]> {
        self.features.as_deref()
    }

    /// Adds a tile's feature sums into the film (nothing if the film keeps none).
    ///
    /// # Panics
    ///
    /// If the tile does not lie inside the film.
    pub fn merge_feature_tile(&mut self, tile: &FeatureTile) {
        let width = self.whole.width as usize;
        let Some(features) = &mut self.features else {
            return;
        };
        assert!(
            tile.x0 + tile.width <= self.whole.width && tile.y0 + tile.height <= self.whole.height
        );
        let tw = tile.width as usize;
        if tw == 0 {
            return;
        }
        for (ty, row) in tile.pixels.chunks_exact(tw).enumerate() {
            let start = (tile.y0 as usize + ty) * width + tile.x0 as usize;
            for (dst, src) in features[start..start + tw].iter_mut().zip(row) {
                dst.add_sum(src);
            }
        }
    }

    /// The feature images (means per pixel), if this film keeps feature buffers.
    pub fn feature_images(&self) -> Option<FeatureImages> {
        let features = self.features.as_ref()?;
        Some(FeatureImages {
            albedo: features
                .iter()
                .flat_map(FeaturePixel::mean_albedo)
                .collect(),
            normal: features
                .iter()
                .flat_map(FeaturePixel::mean_normal)
                .collect(),
            depth: features.iter().map(FeaturePixel::mean_depth).collect(),
        })
    }

    /// The progressive photon mapping statistics, row-major, if this film has them.
    pub fn photon_pixels(&self) -> Option<&[PhotonPixel]> {
        self.photon_pixels.as_deref()
    }

    /// The progressive photon mapping statistics, row-major, created (all zero) when the
    /// film has none yet.
    pub fn photon_pixels_mut(&mut self) -> &mut [PhotonPixel] {
        let n = self.whole.pixels.len();
        self.photon_pixels
            .get_or_insert_with(|| vec![PhotonPixel::default(); n])
    }

    /// Replaces pixel `(x, y)`'s sum and sample count (a progressive integrator that keeps
    /// its own statistics writes its image this way).
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the film.
    pub fn set_pixel_sum(&mut self, x: u32, y: u32, sum: [f64; 3], count: u64) {
        let i = self.whole.index(x, y);
        self.whole.pixels[i] = PixelSum { sum, count };
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.whole.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.whole.height
    }

    /// Adds the radiance sample `l` to pixel `(x, y)`.
    ///
    /// A sample with a NaN, infinite or negative component is dropped: it adds nothing to the
    /// sum but still counts as a sample of the pixel, and [`dropped_samples`] goes up.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the film.
    ///
    /// [`dropped_samples`]: Film::dropped_samples
    #[inline]
    pub fn add_sample(&mut self, x: u32, y: u32, l: Color) {
        self.whole.add_sample(x, y, l);
    }

    /// How many samples were dropped because they had a NaN, infinite or negative component,
    /// including those of merged tiles and films.
    pub fn dropped_samples(&self) -> u64 {
        self.whole.dropped
    }

    /// How many samples pixel `(x, y)` has taken, dropped ones included.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the film.
    pub fn samples(&self, x: u32, y: u32) -> u64 {
        self.whole.samples(x, y)
    }

    /// Samples taken over the whole film, dropped ones included.
    pub fn total_samples(&self) -> u64 {
        self.whole.pixels.iter().map(|p| p.count).sum()
    }

    /// The mean radiance of pixel `(x, y)`: black when it has no samples.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the film.
    pub fn pixel(&self, x: u32, y: u32) -> Color {
        self.whole.pixels[self.whole.index(x, y)].mean()
    }

    /// The mean radiance of pixel `(x, y)` at full (`f64`) precision; zero when it has no
    /// samples.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the film.
    pub fn pixel_f64(&self, x: u32, y: u32) -> [f64; 3] {
        self.whole.pixels[self.whole.index(x, y)].mean_f64()
    }

    /// The raw sum of the accepted samples of pixel `(x, y)`, per channel.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the film.
    pub fn pixel_sum(&self, x: u32, y: u32) -> [f64; 3] {
        self.whole.pixels[self.whole.index(x, y)].sum
    }

    /// The image as linear RGB `f32`: row-major, row 0 at the top, three values per pixel
    /// (`width * height * 3` in all). Pixels without samples are black.
    pub fn to_rgb_f32(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.whole.pixels.len() * 3);
        for p in &self.whole.pixels {
            let c = p.mean();
            out.extend_from_slice(&c.to_array());
        }
        out
    }

    /// The mean over all pixels of their mean radiance (each pixel counts once, whatever its
    /// sample count). Black for an empty (zero-sized) film.
    pub fn mean_color(&self) -> Color {
        if self.whole.pixels.is_empty() {
            return Color::ZERO;
        }
        let mut acc = [0.0f64; 3];
        for p in &self.whole.pixels {
            let m = p.mean_f64();
            acc[0] += m[0];
            acc[1] += m[1];
            acc[2] += m[2];
        }
        let n = self.whole.pixels.len() as f64;
        Color::new(
            (acc[0] / n) as f32,
            (acc[1] / n) as f32,
            (acc[2] / n) as f32,
        )
    }

    /// Empty tiles of at most `tile_size` x `tile_size` pixels covering the film exactly once,
    /// in row-major order (left to right, then top to bottom).
    ///
    /// # Panics
    ///
    /// If `tile_size` is zero.
    pub fn tiles(&self, tile_size: u32) -> Vec<FilmTile> {
        assert!(tile_size > 0, "tile size must be positive");
        let mut tiles = Vec::new();
        let mut y0 = 0;
        while y0 < self.whole.height {
            let h = tile_size.min(self.whole.height - y0);
            let mut x0 = 0;
            while x0 < self.whole.width {
                let w = tile_size.min(self.whole.width - x0);
                tiles.push(FilmTile::new(x0, y0, w, h));
                x0 += w;
            }
            y0 += h;
        }
        tiles
    }

    /// Adds a tile's sums, sample counts and dropped-sample count into the film.
    ///
    /// # Panics
    ///
    /// If the tile does not lie inside the film.
    pub fn merge_tile(&mut self, tile: &FilmTile) {
        assert!(
            u64::from(tile.x0) + u64::from(tile.width) <= u64::from(self.whole.width)
                && u64::from(tile.y0) + u64::from(tile.height) <= u64::from(self.whole.height),
            "tile {}x{} at ({}, {}) outside a {}x{} film",
            tile.width,
            tile.height,
            tile.x0,
            tile.y0,
            self.whole.width,
            self.whole.height
        );
        let tw = tile.width as usize;
        if tw == 0 {
            self.whole.dropped += tile.dropped;
            return;
        }
        for (ty, row) in tile.pixels.chunks_exact(tw).enumerate() {
            let start = (tile.y0 as usize + ty) * self.whole.width as usize + tile.x0 as usize;
            for (dst, src) in self.whole.pixels[start..start + tw].iter_mut().zip(row) {
                dst.add_sum(src);
            }
        }
        self.whole.dropped += tile.dropped;
    }

    /// Copies the pixels of the rectangle `x0..x0 + w` by `y0..y0 + h` from `other` (a film
    /// of the same size), replacing this film's; used to assemble a render from parts.
    ///
    /// # Panics
    ///
    /// If the sizes differ or the rectangle leaves the film.
    pub fn copy_rect_from(&mut self, other: &Film, x0: u32, y0: u32, w: u32, h: u32) {
        assert!(self.whole.width == other.whole.width && self.whole.height == other.whole.height);
        assert!(x0 + w <= self.whole.width && y0 + h <= self.whole.height);
        for y in y0..y0 + h {
            let start = (y * self.whole.width + x0) as usize;
            let end = start + w as usize;
            self.whole.pixels[start..end].copy_from_slice(&other.whole.pixels[start..end]);
            if let Some(src) = &other.photon_pixels {
                self.photon_pixels_mut()[start..end].copy_from_slice(&src[start..end]);
            }
            if let (Some(dst), Some(src)) = (&mut self.features, &other.features) {
                dst[start..end].copy_from_slice(&src[start..end]);
            }
        }
    }

    /// Sets the dropped-sample count (when assembling a film from stored parts).
    pub fn set_dropped_samples(&mut self, dropped: u64) {
        self.whole.dropped = dropped;
    }

    /// Writes the raw accumulators (sums and counts of every pixel, then the dropped count,
    /// then, for a film with [`PhotonPixel`]s, their eight numbers per pixel, then, for a
    /// film with feature buffers, their nine words per pixel ([`FeaturePixel`]),
    /// little-endian, for checkpoints. [`Film::read_raw`] reads them back bit for bit.
    pub fn write_raw(&self, w: &mut impl std::io::Write) -> std::io::Result<()> {
        let mut buf = Vec::with_capacity(self.whole.pixels.len() * 32 + 8);
        for p in &self.whole.pixels {
            for c in p.sum {
                buf.extend_from_slice(&c.to_le_bytes());
            }
            buf.extend_from_slice(&p.count.to_le_bytes());
        }
        buf.extend_from_slice(&self.whole.dropped.to_le_bytes());
        w.write_all(&buf)?;
        if let Some(pp) = &self.photon_pixels {
            let mut buf = Vec::with_capacity(pp.len() * 64);
            for p in pp {
                for word in p.words() {
                    buf.extend_from_slice(&word.to_le_bytes());
                }
            }
            w.write_all(&buf)?;
        }
        if let Some(features) = &self.features {
            let mut buf = Vec::with_capacity(features.len() * FEATURE_PIXEL_BYTES as usize);
            for p in features {
                for word in p.words() {
                    buf.extend_from_slice(&word.to_le_bytes());
                }
            }
            w.write_all(&buf)?;
        }
        Ok(())
    }

    /// Number of bytes [`Film::write_raw`] writes for a film of this size, with or without
    /// [`PhotonPixel`]s and feature buffers.
    pub fn raw_len_of(width: u32, height: u32, photon_pixels: bool, features: bool) -> u64 {
        let n = width as u64 * height as u64;
        Film::raw_len(width, height)
            + if photon_pixels { n * 64 } else { 0 }
            + if features { n * FEATURE_PIXEL_BYTES } else { 0 }
    }

    /// Number of bytes [`Film::write_raw`] writes for a film of this size without
    /// [`PhotonPixel`]s.
    pub fn raw_len(width: u32, height: u32) -> u64 {
        width as u64 * height as u64 * 32 + 8
    }

    /// Number of bytes [`Film::write_raw`] writes for a film of this size with
    /// [`PhotonPixel`]s.
    pub fn raw_len_with_photon_pixels(width: u32, height: u32) -> u64 {
        Film::raw_len(width, height) + width as u64 * height as u64 * 64
    }

    /// Reads a film written by [`Film::write_raw`], with [`PhotonPixel`]s and feature
    /// buffers as its length tells ([`Film::raw_len_of`]: the four layouts differ in length
    /// for every size); `None` if it has none of those lengths.
    pub fn read_raw(width: u32, height: u32, bytes: &[u8]) -> Option<Film> {
        let len = bytes.len() as u64;
        let (photon, features) = [(false, false), (true, false), (false, true), (true, true)]
            .into_iter()
            .find(|&(p, f)| Film::raw_len_of(width, height, p, f) == len)?;
        let n = width as usize * height as usize;
        let base = Film::raw_len(width, height) as usize;
        let photon_pixels = photon.then(|| {
            let words = &bytes[base..];
            let f = |i: usize| f64::from_le_bytes(words[i * 8..i * 8 + 8].try_into().unwrap());
            (0..n)
                .map(|i| PhotonPixel {
                    direct: [f(8 * i), f(8 * i + 1), f(8 * i + 2)],
                    tau: [f(8 * i + 3), f(8 * i + 4), f(8 * i + 5)],
                    radius: f(8 * i + 6),
                    photons: f(8 * i + 7),
                })
                .collect()
        });
        let features = features.then(|| {
            let start = base + if photon { n * 64 } else { 0 };
            bytes[start..]
                .chunks_exact(FEATURE_PIXEL_BYTES as usize)
                .map(|p| {
                    FeaturePixel::from_words(std::array::from_fn(|k| {
                        u64::from_le_bytes(p[k * 8..k * 8 + 8].try_into().unwrap())
                    }))
                })
                .collect()
        });
        let word = |i: usize| u64::from_le_bytes(bytes[i * 8..i * 8 + 8].try_into().unwrap());
        let pixels = (0..n)
            .map(|i| PixelSum {
                sum: [
                    f64::from_bits(word(4 * i)),
                    f64::from_bits(word(4 * i + 1)),
                    f64::from_bits(word(4 * i + 2)),
                ],
                count: word(4 * i + 3),
            })
            .collect();
        Some(Film {
            whole: FilmTile {
                x0: 0,
                y0: 0,
                width,
                height,
                pixels,
                dropped: word(4 * n),
            },
            photon_pixels,
            features,
        })
    }

    /// Adds another film of the same size into this one: sums, counts and dropped samples.
    ///
    /// # Errors
    ///
    /// [`Error::Input`] when the sizes differ (films from renders that do not belong
    /// together); this film is then unchanged.
    pub fn merge(&mut self, other: &Film) -> crate::Result<()> {
        if self.whole.width != other.whole.width || self.whole.height != other.whole.height {
            return Err(Error::from(Diagnostic::command_line(format!(
                "cannot merge a {}x{} film into a {}x{} one: the parts of a render must have \
                 the same size",
                other.whole.width, other.whole.height, self.whole.width, self.whole.height
            ))));
        }
        if self.photon_pixels.is_some() || other.photon_pixels.is_some() {
            return Err(Error::from(Diagnostic::command_line(
                "cannot add progressive photon mapping films: their radii shrink pass by \
                 pass, so their statistics do not add",
            )));
        }
        if self.features.is_some() != other.features.is_some() {
            return Err(Error::from(Diagnostic::command_line(
                "cannot add a film with feature buffers (--aovs) to one without",
            )));
        }
        for (dst, src) in self.whole.pixels.iter_mut().zip(&other.whole.pixels) {
            dst.add_sum(src);
        }
        if let (Some(dst), Some(src)) = (&mut self.features, &other.features) {
            for (d, s) in dst.iter_mut().zip(src) {
                d.add_sum(s);
            }
        }
        self.whole.dropped += other.whole.dropped;
        Ok(())
    }
}

/// A rectangle of a [`Film`] with its own sums, filled by one worker and merged back with
/// [`Film::merge_tile`].
///
/// Samples are added in *film* coordinates; a tile starts with no samples.
#[derive(Debug, Clone, PartialEq)]
pub struct FilmTile {
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
    pixels: Vec<PixelSum>,
    dropped: u64,
}

impl FilmTile {
    /// An empty tile covering the film pixels `x0..x0 + width` by `y0..y0 + height`.
    pub fn new(x0: u32, y0: u32, width: u32, height: u32) -> FilmTile {
        FilmTile {
            x0,
            y0,
            width,
            height,
            pixels: vec![PixelSum::default(); width as usize * height as usize],
            dropped: 0,
        }
    }

    /// Left column of the tile, in film pixels.
    pub fn x0(&self) -> u32 {
        self.x0
    }

    /// Top row of the tile, in film pixels.
    pub fn y0(&self) -> u32 {
        self.y0
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The film pixels this tile covers, in row-major order.
    pub fn pixel_coords(&self) -> impl Iterator<Item = (u32, u32)> + use<> {
        let (x0, y0, w, h) = (self.x0, self.y0, self.width, self.height);
        (y0..y0 + h).flat_map(move |y| (x0..x0 + w).map(move |x| (x, y)))
    }

    #[inline]
    fn index(&self, x: u32, y: u32) -> usize {
        let (dx, dy) = (x.wrapping_sub(self.x0), y.wrapping_sub(self.y0));
        assert!(
            dx < self.width && dy < self.height,
            "pixel ({x}, {y}) outside the {}x{} tile at ({}, {})",
            self.width,
            self.height,
            self.x0,
            self.y0
        );
        dy as usize * self.width as usize + dx as usize
    }

    /// Adds the radiance sample `l` to film pixel `(x, y)`, with the same rule for invalid
    /// samples as [`Film::add_sample`].
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the tile.
    #[inline]
    pub fn add_sample(&mut self, x: u32, y: u32, l: Color) {
        let i = self.index(x, y);
        if !self.pixels[i].add(l) {
            self.dropped += 1;
        }
    }

    /// How many samples this tile has dropped.
    pub fn dropped_samples(&self) -> u64 {
        self.dropped
    }

    /// How many samples film pixel `(x, y)` has taken in this tile, dropped ones included.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the tile.
    pub fn samples(&self, x: u32, y: u32) -> u64 {
        self.pixels[self.index(x, y)].count
    }
}
