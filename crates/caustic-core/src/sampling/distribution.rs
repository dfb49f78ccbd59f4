//! Piecewise-constant distributions in one and two dimensions, sampled by inverting their
//! cumulative distribution (the structure of pbrt-v4's `PiecewiseConstant1D` and
//! `PiecewiseConstant2D`, Pharr, Jakob, Humphreys 2023, sec. A.1 and A.5): environment maps
//! sample their directions with them.

use glam::Vec2;

/// A piecewise-constant density on [0, 1) with `n` equal pieces, proportional to the
/// non-negative values it was built from (uniform where they are all zero).
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution1D {
    /// The piece values (non-negative).
    func: Vec<f32>,
    /// `cdf[i]`: the mass of the pieces before `i`; `n + 1` entries, the last 1.
    cdf: Vec<f32>,
    /// The integral of the function over [0, 1): the mean of `func`.
    integral: f64,
}

impl Distribution1D {
    /// The distribution of `func` (one value per piece, at least one piece). Negative and
    /// non-finite values count as zero.
    pub fn new(func: &[f32]) -> Distribution1D {
        let n = func.len().max(1);
        let mut func: Vec<f32> = func
            .iter()
            .map(|&f| if f.is_finite() && f > 0.0 { f } else { 0.0 })
            .collect();
        if func.is_empty() {
            func.push(0.0);
        }
        let mut sums = Vec::with_capacity(n + 1);
        let mut running = 0.0f64;
        sums.push(0.0f64);
        for &f in &func {
            running += f as f64 / n as f64;
            sums.push(running);
        }
        let integral = running;
        let cdf = if integral > 0.0 {
            sums.iter().map(|&s| (s / integral) as f32).collect()
        } else {
            // All zero: sample uniformly (the density stays zero, see `pdf`).
            (0..=n).map(|i| i as f32 / n as f32).collect()
        };
        let mut cdf: Vec<f32> = cdf;
        cdf[n] = 1.0;
        Distribution1D {
            func,
            cdf,
            integral,
        }
    }

    /// Number of pieces.
    pub fn len(&self) -> usize {
        self.func.len()
    }

    /// Never true: a distribution has at least one piece.
    pub fn is_empty(&self) -> bool {
        self.func.is_empty()
    }

    /// The integral of the function over [0, 1).
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// The value of piece `i`.
    pub fn value(&self, i: usize) -> f32 {
        self.func[i]
    }

    /// A point `x` in [0, 1) for `u` in [0, 1), its density and its piece.
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let n = self.func.len();
        // The last piece whose start is <= u, skipping empty pieces a tie could land on.
        let i = (self.cdf.partition_point(|&c| c <= u).max(1) - 1).min(n - 1);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let t = if c1 > c0 { (u - c0) / (c1 - c0) } else { 0.5 };
        let x = ((i as f32 + t.clamp(0.0, 1.0)) / n as f32).min(1.0 - f32::EPSILON / 2.0);
        (x, self.pdf_piece(i), i)
    }

    /// The density of piece `i`: its value over the integral.
    #[inline]
    pub fn pdf_piece(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            (self.func[i] as f64 / self.integral) as f32
        } else {
            0.0
        }
    }

    /// The piece holding `x` in [0, 1].
    #[inline]
    pub fn piece_of(&self, x: f32) -> usize {
        ((x * self.func.len() as f32) as usize).min(self.func.len() - 1)
    }
}

/// A piecewise-constant density on [0, 1)^2 over a `width x height` grid of cells: the
/// row `v` by the marginal of the rows' integrals, then `u` within that row.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution2D {
    rows: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `func`, `width * height` values row by row (row 0 at v = 0).
    /// `width` and `height` are at least 1 and `func` has `width * height` values.
    pub fn new(func: &[f32], width: usize, height: usize) -> Distribution2D {
        assert!(width >= 1 && height >= 1 && func.len() == width * height);
        let rows: Vec<Distribution1D> = func.chunks_exact(width).map(Distribution1D::new).collect();
        let integrals: Vec<f32> = rows.iter().map(|r| r.integral() as f32).collect();
        Distribution2D {
            marginal: Distribution1D::new(&integrals),
            rows,
        }
    }

    /// The integral of the function over [0, 1)^2.
    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }

    /// A point of [0, 1)^2 for `u` and its density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (v, pdf_v, row) = self.marginal.sample(u.y);
        let (x, pdf_u, _) = self.rows[row].sample(u.x);
        (Vec2::new(x, v), pdf_v * pdf_u)
    }

    /// The density at `p` in [0, 1]^2.
    #[inline]
    pub fn pdf(&self, p: Vec2) -> f32 {
        let row = self.marginal.piece_of(p.y);
        let r = &self.rows[row];
        let col = r.piece_of(p.x);
        let total = self.marginal.integral();
        if total > 0.0 {
            (r.value(col) as f64 / total) as f32
        } else {
            0.0
        }
    }
}
