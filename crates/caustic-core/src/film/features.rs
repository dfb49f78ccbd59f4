//! Feature buffers ("AOVs"): per pixel, what the camera rays' first hits saw (the
//! surface's albedo, its shading normal and its depth), summed over the pixel's samples
//! with the beauty's box filter, for denoisers (Intel Open Image Denoise takes `albedo`
//! and `normal` images beside the noisy one) and compositing (`depth`).
//!
//! The film only sums what it is given; [`crate::render::features`] traces the first hits.
//! Albedo and normal are means over *all* of a pixel's samples (a sample that sees the
//! background adds zero), as Open Image Denoise expects of anti-aliased feature images; the
//! depth is the mean over the samples that hit a surface, `+inf` where none did (a mean
//! with the background's infinite or zero depth would give a depth of no surface there).

use crate::Color;

/// What one camera sample's first hit saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureSample {
    /// Reflectance of the surface in [0, 1]; zero for the background.
    pub albedo: Color,
    /// Unit shading normal in world space, facing the camera; zero for the background.
    pub normal: [f32; 3],
    /// Distance of the hit along the camera's optical axis; `None` for the background.
    pub depth: Option<f32>,
}

impl FeatureSample {
    /// What a ray that leaves the scene sees.
    pub const BACKGROUND: FeatureSample = FeatureSample {
        albedo: Color::ZERO,
        normal: [0.0; 3],
        depth: None,
    };
}

/// One pixel's feature sums (72 bytes in a render state).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FeaturePixel {
    /// Sum of the samples' albedos.
    pub albedo: [f64; 3],
    /// Sum of the samples' normals.
    pub normal: [f64; 3],
    /// Sum of the depths of the samples that hit a surface.
    pub depth: f64,
    /// Samples that hit a surface.
    pub hits: u64,
    /// Samples taken.
    pub count: u64,
}

impl FeaturePixel {
    /// Adds one sample; a non-finite component (none is expected) counts as zero, and a
    /// non-finite depth as a miss, so that no NaN reaches a sum.
    #[inline]
    pub fn add(&mut self, s: &FeatureSample) {
        let finite = |v: f32| if v.is_finite() { f64::from(v) } else { 0.0 };
        for (sum, v) in self.albedo.iter_mut().zip(s.albedo.to_array()) {
            *sum += finite(v);
        }
        for (sum, v) in self.normal.iter_mut().zip(s.normal) {
            *sum += finite(v);
        }
        if let Some(d) = s.depth.filter(|d| d.is_finite()) {
            self.depth += f64::from(d);
            self.hits += 1;
        }
        self.count += 1;
    }

    /// Adds another pixel's sums.
    #[inline]
    pub fn add_sum(&mut self, o: &FeaturePixel) {
        for (d, s) in self.albedo.iter_mut().zip(o.albedo) {
            *d += s;
        }
        for (d, s) in self.normal.iter_mut().zip(o.normal) {
            *d += s;
        }
        self.depth += o.depth;
        self.hits += o.hits;
        self.count += o.count;
    }

    /// Mean albedo (zero without samples).
    pub fn mean_albedo(&self) -> [f32; 3] {
        self.albedo.map(|s| mean(s, self.count))
    }

    /// Mean normal, not renormalised (Open Image Denoise takes accumulated normals as they
    /// are, in [-1, 1]); zero without samples.
    pub fn mean_normal(&self) -> [f32; 3] {
        self.normal.map(|s| mean(s, self.count))
    }

    /// Mean depth of the samples that hit a surface; `+inf` where none did.
    pub fn mean_depth(&self) -> f32 {
        if self.hits == 0 {
            f32::INFINITY
        } else {
            mean(self.depth, self.hits)
        }
    }

    /// The nine words in storage order (seven `f64` bit patterns, then the two counts).
    pub(crate) fn words(&self) -> [u64; 9] {
        let [a0, a1, a2] = self.albedo.map(f64::to_bits);
        let [n0, n1, n2] = self.normal.map(f64::to_bits);
        [
            a0,
            a1,
            a2,
            n0,
            n1,
            n2,
            self.depth.to_bits(),
            self.hits,
            self.count,
        ]
    }

    /// From the words of [`FeaturePixel::words`].
    pub(crate) fn from_words(w: [u64; 9]) -> FeaturePixel {
        let f = f64::from_bits;
        FeaturePixel {
            albedo: [f(w[0]), f(w[1]), f(w[2])],
            normal: [f(w[3]), f(w[4]), f(w[5])],
            depth: f(w[6]),
            hits: w[7],
            count: w[8],
        }
    }

    /// True when the sums are what samples can make: finite, albedo in [0, count], each
    /// normal component within [-count, count], depth not negative, hits <= count.
    pub fn is_valid(&self) -> bool {
        let n = self.count as f64;
        self.albedo
            .iter()
            .all(|a| a.is_finite() && (0.0..=n).contains(a))
            && self.normal.iter().all(|c| c.is_finite() && c.abs() <= n)
            && self.depth.is_finite()
            && self.depth >= 0.0
            && self.hits <= self.count
    }
}

#[inline]
fn mean(sum: f64, n: u64) -> f32 {
    if n == 0 { 0.0 } else { (sum / n as f64) as f32 }
}

/// The feature images of a film, each row-major with row 0 at the top: `albedo` and
/// `normal` three values per pixel, `depth` one.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureImages {
    /// Mean albedo, RGB.
    pub albedo: Vec<f32>,
    /// Mean shading normal, XYZ in world space.
    pub normal: Vec<f32>,
    /// Mean depth (`+inf` where no sample hit a surface).
    pub depth: Vec<f32>,
}

/// A rectangle of feature sums, filled by one worker and merged into a film with
/// [`crate::film::Film::merge_feature_tile`].
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureTile {
    pub(super) x0: u32,
    pub(super) y0: u32,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) pixels: Vec<FeaturePixel>,
}

impl FeatureTile {
    /// An empty tile over the film pixels `x0..x0 + width` by `y0..y0 + height`.
    pub fn new(x0: u32, y0: u32, width: u32, height: u32) -> FeatureTile {
        FeatureTile {
            x0,
            y0,
            width,
            height,
            pixels: vec![FeaturePixel::default(); width as usize * height as usize],
        }
    }

    /// Adds a sample to film pixel `(x, y)`.
    ///
    /// # Panics
    ///
    /// If `(x, y)` is outside the tile.
    #[inline]
    pub fn add(&mut self, x: u32, y: u32, s: &FeatureSample) {
        let (dx, dy) = (x.wrapping_sub(self.x0), y.wrapping_sub(self.y0));
        assert!(
            dx < self.width && dy < self.height,
            "pixel outside the tile"
        );
        self.pixels[dy as usize * self.width as usize + dx as usize].add(s);
    }
}
