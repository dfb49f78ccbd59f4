//! Linear RGB colours (sRGB/Rec.709 primaries), their own type so that a colour is never
//! taken for a position, a direction or a normal.
//!
//! [`Color`] wraps a [`Vec3A`] and offers only what colours need: componentwise
//! arithmetic, scaling, the largest component, exponentials (transmittance) and so on.
//! Each operation is the wrapped vector's own, so results are bit for bit those of the
//! vector arithmetic.

use glam::Vec3A;
use std::fmt;
use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, DivAssign, Index, Mul, MulAssign, Neg, Sub, SubAssign};

/// A linear RGB triple: radiance, irradiance, power, reflectance or throughput.
#[derive(Clone, Copy, PartialEq, Default)]
#[repr(transparent)]
pub struct Color(Vec3A);

impl Color {
    /// Black.
    pub const ZERO: Color = Color(Vec3A::ZERO);
    /// White (1 in every channel).
    pub const ONE: Color = Color(Vec3A::ONE);

    /// The colour `(r, g, b)`.
    #[inline]
    pub const fn new(r: f32, g: f32, b: f32) -> Color {
        Color(Vec3A::new(r, g, b))
    }

    /// The grey `(v, v, v)`.
    #[inline]
    pub const fn splat(v: f32) -> Color {
        Color(Vec3A::splat(v))
    }

    /// Red.
    #[inline]
    pub fn r(self) -> f32 {
        self.0.x
    }

    /// Green.
    #[inline]
    pub fn g(self) -> f32 {
        self.0.y
    }

    /// Blue.
    #[inline]
    pub fn b(self) -> f32 {
        self.0.z
    }

    /// `[r, g, b]`.
    #[inline]
    pub fn to_array(self) -> [f32; 3] {
        self.0.to_array()
    }

    /// The largest channel.
    #[inline]
    pub fn max_element(self) -> f32 {
        self.0.max_element()
    }

    /// The smallest channel.
    #[inline]
    pub fn min_element(self) -> f32 {
        self.0.min_element()
    }

    /// r + g + b.
    #[inline]
    pub fn element_sum(self) -> f32 {
        self.0.element_sum()
    }

    /// True if every channel is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.0.is_finite()
    }

    /// True if any channel is NaN.
    #[inline]
    pub fn is_nan(self) -> bool {
        self.0.is_nan()
    }

    /// True if every channel is at least 0 (false where a channel is NaN).
    #[inline]
    pub fn is_non_negative(self) -> bool {
        self.0.cmpge(Vec3A::ZERO).all()
    }

    /// Each channel's magnitude (of a difference of colours).
    #[inline]
    pub fn abs(self) -> Color {
        Color(self.0.abs())
    }

    /// e to the power of each channel (transmittance: `(-sigma * d).exp()`).
    #[inline]
    pub fn exp(self) -> Color {
        Color(self.0.exp())
    }

    /// Each channel to the power `e`.
    #[inline]
    pub fn powf(self, e: f32) -> Color {
        Color(self.0.powf(e))
    }

    /// The channelwise minimum.
    #[inline]
    pub fn min(self, other: Color) -> Color {
        Color(self.0.min(other.0))
    }

    /// The channelwise maximum.
    #[inline]
    pub fn max(self, other: Color) -> Color {
        Color(self.0.max(other.0))
    }

    /// Each channel clamped to `lo..=hi`.
    #[inline]
    pub fn clamp(self, lo: Color, hi: Color) -> Color {
        Color(self.0.clamp(lo.0, hi.0))
    }
}

/// The channels as a 3-vector, for storage that keeps colours and vectors alike (the
/// photon map's packed records, textures sampled as vectors).
impl From<Color> for Vec3A {
    #[inline]
    fn from(c: Color) -> Vec3A {
        c.0
    }
}

impl From<[f32; 3]> for Color {
    #[inline]
    fn from(a: [f32; 3]) -> Color {
        Color(Vec3A::from(a))
    }
}

impl From<Color> for [f32; 3] {
    #[inline]
    fn from(c: Color) -> [f32; 3] {
        c.0.to_array()
    }
}

impl Color {
    /// The colour whose channels are the vector's x, y, z: only where a vector really holds
    /// a colour (a texture's texel, a packed photon's power).
    #[inline]
    pub fn from_vec3a(v: Vec3A) -> Color {
        Color(v)
    }
}

/// The wrapped vector's formatting: scene descriptions are hashed from their `Debug`
/// text (`checkpoint::scene_hash`), and render states and cached references written
/// before colours had their own type must keep matching.
impl fmt::Debug for Color {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl fmt::Display for Color {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

macro_rules! channelwise {
    ($Op:ident, $op:ident, $OpAssign:ident, $op_assign:ident) => {
        impl $Op for Color {
            type Output = Color;
            #[inline]
            fn $op(self, rhs: Color) -> Color {
                Color(self.0.$op(rhs.0))
            }
        }
        impl $Op<f32> for Color {
            type Output = Color;
            #[inline]
            fn $op(self, rhs: f32) -> Color {
                Color(self.0.$op(rhs))
            }
        }
        impl $Op<Color> for f32 {
            type Output = Color;
            #[inline]
            fn $op(self, rhs: Color) -> Color {
                Color(self.$op(rhs.0))
            }
        }
        impl $OpAssign for Color {
            #[inline]
            fn $op_assign(&mut self, rhs: Color) {
                self.0.$op_assign(rhs.0)
            }
        }
        impl $OpAssign<f32> for Color {
            #[inline]
            fn $op_assign(&mut self, rhs: f32) {
                self.0.$op_assign(rhs)
            }
        }
    };
}

channelwise!(Add, add, AddAssign, add_assign);
channelwise!(Sub, sub, SubAssign, sub_assign);
channelwise!(Mul, mul, MulAssign, mul_assign);
channelwise!(Div, div, DivAssign, div_assign);

/// Channel `i`: 0 red, 1 green, 2 blue.
impl Index<usize> for Color {
    type Output = f32;
    #[inline]
    fn index(&self, i: usize) -> &f32 {
        &self.0[i]
    }
}

impl Neg for Color {
    type Output = Color;
    #[inline]
    fn neg(self) -> Color {
        Color(-self.0)
    }
}

impl Sum for Color {
    fn sum<I: Iterator<Item = Color>>(iter: I) -> Color {
        Color(iter.map(|c| c.0).sum())
    }
}

impl<'a> Sum<&'a Color> for Color {
    fn sum<I: Iterator<Item = &'a Color>>(iter: I) -> Color {
        Color(iter.map(|c| c.0).sum())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_is_the_vectors() {
        let (a, b) = (Vec3A::new(0.1, 0.7, 3.0), Vec3A::new(1.3, 0.2, 0.9));
        let (ca, cb) = (Color::from_vec3a(a), Color::from_vec3a(b));
        assert_eq!(
            Vec3A::from(ca * cb + ca / 3.0 - 0.5 * cb),
            a * b + a / 3.0 - 0.5 * b
        );
        assert_eq!(Vec3A::from((-ca).exp()), (-a).exp());
        assert_eq!(format!("{ca:?}"), format!("{a:?}"));
    }
}
