//! Error metrics between a rendered image and a reference, on linear radiance.
//!
//! Every metric averages over pixels *and* channels, in `f64`:
//!
//! - RMSE: `sqrt(mean((a - b)^2))`;
//! - relative MSE: `mean((a - b)^2 / (b^2 + eps))` with `eps` = [`REL_MSE_EPS`], so that
//!   an error counts relative to the brightness of the reference, and black reference
//!   pixels do not divide by zero;
//! - region MAE: `mean(|a - b|)` over the pixels of a [`Region`] only (e.g. a caustic).

use super::Image;
use std::fmt;

/// The `eps` of the relative MSE: 0.01, as in Rousselle et al.'s denoising papers (a
/// reference value of 0.1 then weighs half as much as it would without it).
pub const REL_MSE_EPS: f64 = 0.01;

/// A rectangle of pixels: `x..x + w` by `y..y + h`, with `(0, 0)` the top-left pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Region {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width, at least 1.
    pub w: u32,
    /// Height, at least 1.
    pub h: u32,
}

impl Region {
    /// Parses `x,y,w,h` (whitespace around the numbers allowed; `w` and `h` positive).
    pub fn parse(text: &str) -> Result<Region, String> {
        let bad = || format!("'{text}' is not a region; expected x,y,w,h, e.g. 160,226,56,26");
        let parts: Vec<u32> = text
            .split(',')
            .map(|p| p.trim().parse::<u32>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad())?;
        let [x, y, w, h] = parts[..] else {
            return Err(bad());
        };
        if w == 0 || h == 0 {
            return Err(format!(
                "region '{text}' is empty: width and height must be > 0"
            ));
        }
        Ok(Region { x, y, w, h })
    }

    /// Checks that the region lies inside a `width` x `height` image.
    pub fn check_inside(&self, width: u32, height: u32) -> Result<(), String> {
        let right = u64::from(self.x) + u64::from(self.w);
        let bottom = u64::from(self.y) + u64::from(self.h);
        if right > u64::from(width) || bottom > u64::from(height) {
            return Err(format!(
                "region {self} (x {}..{right}, y {}..{bottom}) leaves the {width}x{height} image",
                self.x, self.y
            ));
        }
        Ok(())
    }
}

impl fmt::Display for Region {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.x, self.y, self.w, self.h)
    }
}

/// The errors of one image against the reference.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Errors {
    /// Root-mean-square error.
    pub rmse: f64,
    /// Relative mean squared error (see [`REL_MSE_EPS`]).
    pub rel_mse: f64,
    /// Mean absolute error inside the region, when one was given.
    pub region_mae: Option<f64>,
}

/// Every metric of `image` against `reference` (same size; the region inside it).
pub fn errors(image: &Image, reference: &Image, region: Option<Region>) -> Errors {
    Errors {
        rmse: rmse(image, reference),
        rel_mse: rel_mse(image, reference),
        region_mae: region.map(|r| region_mae(image, reference, r)),
    }
}

fn check_sizes(a: &Image, b: &Image) {
    assert!(
        a.width == b.width && a.height == b.height,
        "images of different sizes: {}x{} and {}x{}",
        a.width,
        a.height,
        b.width,
        b.height
    );
}

/// Mean of `f(a, b)` over every channel of every pixel.
fn mean_over(a: &[f32], b: &[f32], f: impl Fn(f64, f64) -> f64) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| f(f64::from(x), f64::from(y)))
        .sum();
    sum / a.len() as f64
}

/// Root-mean-square error over pixels and channels.
///
/// # Panics
///
/// If the sizes differ.
pub fn rmse(image: &Image, reference: &Image) -> f64 {
    check_sizes(image, reference);
    mean_over(&image.rgb, &reference.rgb, |a, b| (a - b) * (a - b)).sqrt()
}

/// Relative MSE over pixels and channels: `mean((a - b)^2 / (b^2 + eps))`.
///
/// # Panics
///
/// If the sizes differ.
pub fn rel_mse(image: &Image, reference: &Image) -> f64 {
    check_sizes(image, reference);
    mean_over(&image.rgb, &reference.rgb, |a, b| {
        (a - b) * (a - b) / (b * b + REL_MSE_EPS)
    })
}

/// Mean absolute error over the pixels and channels of `region`.
///
/// # Panics
///
/// If the sizes differ or the region leaves the image.
pub fn region_mae(image: &Image, reference: &Image, region: Region) -> f64 {
    check_sizes(image, reference);
    assert!(region.check_inside(image.width, image.height).is_ok());
    let row = |img: &Image, y: u32| {
        let start = (y as usize * img.width as usize + region.x as usize) * 3;
        start..start + region.w as usize * 3
    };
    let sum: f64 = (region.y..region.y + region.h)
        .map(|y| {
            let r = row(image, y);
            mean_over(&image.rgb[r.clone()], &reference.rgb[r], |a, b| {
                (a - b).abs()
            })
        })
        .sum();
    sum / region.h as f64
}

/// Per pixel, the absolute error averaged over the three channels (for error images).
pub fn pixel_abs_error(image: &Image, reference: &Image) -> Vec<f32> {
    check_sizes(image, reference);
    image
        .rgb
        .chunks_exact(3)
        .zip(reference.rgb.chunks_exact(3))
        .map(|(a, b)| ((a[0] - b[0]).abs() + (a[1] - b[1]).abs() + (a[2] - b[2]).abs()) / 3.0)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: u32, height: u32, rgb: Vec<f32>) -> Image {
        Image { width, height, rgb }
    }

    #[test]
    fn rmse_of_known_images() {
        // Differences 0, 1, 2, 3, 0, 0 over two pixels: mean of squares 14/6.
        let a = image(2, 1, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let b = image(2, 1, vec![1.0, 1.0, 1.0, 1.0, 5.0, 6.0]);
        assert!((rmse(&a, &b) - (14.0f64 / 6.0).sqrt()).abs() < 1e-12);
        assert_eq!(rmse(&a, &a), 0.0);
        // A constant offset of 0.5 everywhere has RMSE 0.5 (not 0.5 * sqrt(3), the
        // per-pixel colour distance, nor 0.25, the MSE).
        let c = image(2, 1, a.rgb.iter().map(|v| v + 0.5).collect());
        assert!((rmse(&c, &a) - 0.5).abs() < 1e-7);
    }

    #[test]
    fn relative_mse_divides_by_the_reference_squared_plus_eps() {
        // Channel by channel: error 1 on a reference of 1 gives 1 / (1 + 0.01); error 0.1
        // on a black reference gives 0.01 / (0 + 0.01) = 1; no error gives 0.
        let a = image(1, 1, vec![2.0, 0.1, 0.0]);
        let b = image(1, 1, vec![1.0, 0.0, 0.0]);
        let expected = (1.0 / 1.01 + 0.01f64 / 0.01 + 0.0) / 3.0;
        assert!(
            (rel_mse(&a, &b) - expected).abs() < 1e-7,
            "{}",
            rel_mse(&a, &b)
        );
        // Scaling both images scales nothing when the reference is bright (eps negligible).
        let a = image(1, 1, vec![2000.0, 2000.0, 2000.0]);
        let b = image(1, 1, vec![1000.0, 1000.0, 1000.0]);
        assert!((rel_mse(&a, &b) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn region_mae_sees_only_the_region() {
        // 3x2 image; the error is 1 in pixel (1, 0), 3 in pixel (2, 1) (one channel each),
        // 100 in pixel (0, 0) outside the region.
        let b = image(3, 2, vec![0.0; 18]);
        let mut a = b.clone();
        a.rgb[0] = 100.0;
        a.rgb[3] = 1.0;
        a.rgb[3 * 5 + 2] = -3.0;
        let r = Region {
            x: 1,
            y: 0,
            w: 2,
            h: 2,
        };
        // Four pixels, twelve values, |errors| sum to 4.
        assert!((region_mae(&a, &b, r) - 4.0 / 12.0).abs() < 1e-12);
        let whole = Region {
            x: 0,
            y: 0,
            w: 3,
            h: 2,
        };
        assert!((region_mae(&a, &b, whole) - 104.0 / 18.0).abs() < 1e-12);
        let e = errors(&a, &b, Some(r));
        assert_eq!(e.region_mae, Some(region_mae(&a, &b, r)));
        assert_eq!(errors(&a, &b, None).region_mae, None);
    }

    #[test]
    fn pixel_errors_average_the_channels() {
        let a = image(2, 1, vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0]);
        let b = image(2, 1, vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.3]);
        let e = pixel_abs_error(&a, &b);
        assert_eq!(e.len(), 2);
        assert!((e[0] - 2.0).abs() < 1e-6 && (e[1] - 0.1).abs() < 1e-6);
    }

    #[test]
    fn regions_parse_and_must_fit() {
        let r = Region::parse(" 1, 2,3 ,4").unwrap();
        assert_eq!((r.x, r.y, r.w, r.h), (1, 2, 3, 4));
        assert_eq!(r.to_string(), "1,2,3,4");
        for bad in [
            "",
            "1,2,3",
            "1,2,3,4,5",
            "a,b,c,d",
            "-1,0,2,2",
            "0,0,0,5",
            "1.5,0,2,2",
        ] {
            assert!(Region::parse(bad).is_err(), "{bad}");
        }
        assert!(r.check_inside(4, 6).is_ok());
        assert!(r.check_inside(3, 6).is_err());
        assert!(r.check_inside(4, 5).is_err());
        let huge = Region::parse("4294967295,0,4294967295,1").unwrap();
        assert!(huge.check_inside(100, 100).is_err());
    }
}
