//! What the photon maps hold: photons of 32 bytes, and the irradiance points of the global
//! map (Christensen 1999).
//!
//! A photon keeps its power in full `f32` precision (every photon of a light has the same
//! power, so a shared-exponent format would round them all the same way: a bias, not
//! noise), its incident direction as a 16-bit-per-axis octahedral code (about 0.01 degree),
//! the surface normal as three signed bytes (about 1 degree; it only decides which photons
//! lie on the query's surface, and decodes with three multiplications), and one byte for
//! its kind and the kd-tree's split axis.

use super::kdtree::KdPoint;
use crate::Color;
use glam::{Vec2, Vec3A};

/// Which map a photon belongs to and what it means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum PhotonKind {
    /// Arrived after at least one bounce (the global map).
    Global = 0,
    /// Light, one or more specular bounces, then this surface (the caustic map).
    Caustic = 1,
    /// The first surface a light ray meets: directly lit (the visibility map).
    Direct = 2,
    /// A surface behind the first one along a light ray: in shadow (the visibility map).
    Shadow = 3,
}

/// One stored photon: 32 bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Photon {
    /// Where it landed.
    pub position: [f32; 3],
    /// Its power (W per channel); on a smooth-shaded surface its flux times
    /// |wi.ns| / |wi.ng| ([`super::emit::stored_power`]).
    pub power: [f32; 3],
    dir: [u16; 2],
    normal: [i8; 3],
    /// Kind in bits 0-1, split axis in bits 2-3, [`CAUSTIC_PATH`] in bit 4.
    flags: u8,
}

const _: () = assert!(std::mem::size_of::<Photon>() == 32);

/// Flag of a global photon whose path from the light was specular all the way to this
/// surface (light, specular+, here): the caustic map holds the same light, so an estimate
/// that adds the caustic map must leave these out.
const CAUSTIC_PATH: u8 = 1 << 4;

impl Photon {
    /// A photon at `position` of `power`, arrived from direction `wi` (unit, pointing away
    /// from the surface, towards where the light came from) on a surface of unit normal `n`.
    pub fn new(position: Vec3A, power: Color, wi: Vec3A, n: Vec3A, kind: PhotonKind) -> Self {
        Photon {
            position: position.into(),
            power: power.into(),
            dir: encode_oct16(wi),
            normal: encode_snorm8(n),
            flags: kind as u8,
        }
    }

    /// Its position.
    #[inline]
    pub fn pos(&self) -> Vec3A {
        Vec3A::from(self.position)
    }

    /// Its power.
    #[inline]
    pub fn power(&self) -> Color {
        Color::from(self.power)
    }

    /// The direction it came from (unit, away from the surface).
    #[inline]
    pub fn wi(&self) -> Vec3A {
        decode_oct(Vec2::new(self.dir[0] as f32, self.dir[1] as f32) / 65535.0)
    }

    /// The normal of the surface it landed on (on the side it arrived from; unit to within
    /// 1 %).
    #[inline(always)]
    pub fn normal(&self) -> Vec3A {
        decode_snorm8(self.normal)
    }

    /// The photon marked as having come from a light by specular bounces only.
    pub fn on_caustic_path(mut self) -> Self {
        self.flags |= CAUSTIC_PATH;
        self
    }

    /// Whether it came from a light by specular bounces only (light, specular+, here).
    #[inline]
    pub fn is_caustic_path(&self) -> bool {
        self.flags & CAUSTIC_PATH != 0
    }

    /// Its kind.
    #[inline]
    pub fn kind(&self) -> PhotonKind {
        match self.flags & 3 {
            0 => PhotonKind::Global,
            1 => PhotonKind::Caustic,
            2 => PhotonKind::Direct,
            _ => PhotonKind::Shadow,
        }
    }
}

impl KdPoint for Photon {
    #[inline(always)]
    fn position(&self) -> [f32; 3] {
        self.position
    }
    #[inline(always)]
    fn axis(&self) -> usize {
        ((self.flags >> 2) & 3) as usize
    }
    #[inline(always)]
    fn set_axis(&mut self, axis: usize) {
        self.flags = (self.flags & !(3 << 2)) | ((axis as u8) << 2);
    }
}

/// Irradiance precomputed at a photon's position (Christensen 1999): a final-gather ray
/// that lands near it reads it with one nearest-point query.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct IrradiancePoint {
    /// Position.
    pub position: [f32; 3],
    /// Irradiance (W m^-2 per channel) from the global map's photons.
    pub irradiance: [f32; 3],
    /// Radius of the disc the estimate covered.
    pub radius: f32,
    normal: [i8; 3],
    axis: u8,
}

const _: () = assert!(std::mem::size_of::<IrradiancePoint>() == 32);

impl IrradiancePoint {
    /// A point of unit normal `n`.
    pub fn new(position: Vec3A, irradiance: Color, radius: f32, n: Vec3A) -> Self {
        IrradiancePoint {
            position: position.into(),
            irradiance: irradiance.into(),
            radius,
            normal: encode_snorm8(n),
            axis: 0,
        }
    }

    /// The surface normal there (unit to within 1 %).
    #[inline(always)]
    pub fn normal(&self) -> Vec3A {
        decode_snorm8(self.normal)
    }
}

impl KdPoint for IrradiancePoint {
    #[inline(always)]
    fn position(&self) -> [f32; 3] {
        self.position
    }
    #[inline(always)]
    fn axis(&self) -> usize {
        self.axis as usize
    }
    #[inline(always)]
    fn set_axis(&mut self, axis: usize) {
        self.axis = axis as u8;
    }
}

/// Octahedral map of a unit vector to [0, 1]^2 (Cigolle et al. 2014).
#[inline]
fn oct_unit(v: Vec3A) -> Vec2 {
    let l1 = v.x.abs() + v.y.abs() + v.z.abs();
    if l1 == 0.0 || !l1.is_finite() {
        return Vec2::splat(0.5);
    }
    let p = Vec2::new(v.x, v.y) / l1;
    let p = if v.z < 0.0 {
        (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * Vec2::new(sign(p.x), sign(p.y))
    } else {
        p
    };
    p * 0.5 + Vec2::splat(0.5)
}

#[inline]
fn sign(x: f32) -> f32 {
    if x >= 0.0 { 1.0 } else { -1.0 }
}

#[inline]
pub(super) fn encode_oct16(v: Vec3A) -> [u16; 2] {
    let u = oct_unit(v).clamp(Vec2::ZERO, Vec2::ONE) * 65535.0;
    [u.x.round() as u16, u.y.round() as u16]
}

#[inline]
fn encode_snorm8(v: Vec3A) -> [i8; 3] {
    let q = (v.clamp(Vec3A::NEG_ONE, Vec3A::ONE) * 127.0).round();
    [q.x as i8, q.y as i8, q.z as i8]
}

#[inline(always)]
fn decode_snorm8(q: [i8; 3]) -> Vec3A {
    Vec3A::new(q[0] as f32, q[1] as f32, q[2] as f32) * (1.0 / 127.0)
}

/// Inverse of the octahedral map, from [0, 1]^2.
#[inline]
pub(super) fn decode_oct(u: Vec2) -> Vec3A {
    let p = u * 2.0 - Vec2::ONE;
    let z = 1.0 - p.x.abs() - p.y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - p.y.abs()) * sign(p.x), (1.0 - p.x.abs()) * sign(p.y))
    } else {
        (p.x, p.y)
    };
    Vec3A::new(x, y, z).normalize_or_zero()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octahedral_codes_round_trip() {
        for i in 0..5000 {
            let v = crate::sampling::spherical_fibonacci(i, 5000);
            let p = Photon::new(Vec3A::ZERO, Color::ONE, v, v, PhotonKind::Global);
            assert!(p.wi().dot(v) > 0.99999, "{v} -> {}", p.wi());
            let n = p.normal();
            assert!(
                // 8 bits a component: the direction is right, the length within 1 %.
                n.normalize().dot(v) > 0.999 && (n.length() - 1.0).abs() < 0.01,
                "{v} -> {n}"
            );
        }
        for v in [
            Vec3A::X,
            Vec3A::NEG_X,
            Vec3A::Y,
            Vec3A::NEG_Y,
            Vec3A::Z,
            Vec3A::NEG_Z,
        ] {
            let p = Photon::new(Vec3A::ZERO, Color::ONE, v, v, PhotonKind::Shadow);
            assert!(p.wi().dot(v) > 0.99999 && p.normal().dot(v) > 0.999);
            assert_eq!(p.kind(), PhotonKind::Shadow);
        }
    }

    /// The kind, the split axis and the caustic-path flag do not overwrite each other.
    #[test]
    fn flags_keep_apart() {
        for kind in [
            PhotonKind::Global,
            PhotonKind::Caustic,
            PhotonKind::Direct,
            PhotonKind::Shadow,
        ] {
            for caustic_path in [false, true] {
                let mut p = Photon::new(Vec3A::ZERO, Color::ONE, Vec3A::Z, Vec3A::Z, kind);
                if caustic_path {
                    p = p.on_caustic_path();
                }
                for axis in [2, 0, 1] {
                    p.set_axis(axis);
                    assert_eq!(
                        (p.kind(), p.axis(), p.is_caustic_path()),
                        (kind, axis, caustic_path)
                    );
                }
            }
        }
    }
}
