//! Materials: one enum of scattering models plus emission. Each variant's maths lives in
//! its own module; this file only dispatches.

use crate::Color;
use glam::Vec3A;

pub mod dielectric;
pub mod diffuse;
pub mod plastic;

/// How a surface scatters light. Exponents `n` are the report's Phong-lobe exponents.
#[derive(Debug, Clone, PartialEq)]
pub enum Bsdf {
    /// Lambertian reflector, f = albedo / pi.
    Diffuse {
        /// Reflectance in [0, 1] per channel.
        albedo: Color,
    },
    /// Mirror (`exponent: None`) or glossy reflector: a cos^n lobe about the mirror direction.
    Reflective {
        /// Reflectance tint in [0, 1].
        tint: Color,
        /// Phong exponent; `None` is a perfect mirror.
        exponent: Option<f32>,
    },
    /// Dielectric interface with exact Fresnel; optionally glossy, optionally absorbing.
    Transmissive {
        /// Index of refraction inside (outside is 1).
        ior: f32,
        /// Phong exponent of the reflection and refraction lobes; `None` is smooth glass.
        exponent: Option<f32>,
        /// Beer's-law absorption coefficient per unit length inside the medium.
        absorption: Color,
    },
    /// Energy-conserving modified Phong: kd/pi + ks (n+2)/(2 pi) cos^n, with kd + ks <= 1.
    Plastic {
        /// Diffuse reflectance.
        kd: Color,
        /// Specular reflectance.
        ks: Color,
        /// Phong exponent.
        exponent: f32,
    },
}

impl Bsdf {
    /// A surface that reflects nothing (e.g. a pure emitter).
    pub const BLACK: Bsdf = Bsdf::Diffuse {
        albedo: Color::ZERO,
    };

    /// True for the delta (perfectly specular) models, which shadow rays cannot sample.
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Bsdf::Reflective { exponent: None, .. } | Bsdf::Transmissive { exponent: None, .. }
        )
    }

    /// The non-delta part of the BSDF for `wo`, `wi` about shading normal `n` (all unit,
    /// pointing away from the surface). Delta lobes evaluate to zero.
    pub fn eval(&self, wo: Vec3A, wi: Vec3A, n: Vec3A) -> Color {
        match self {
            Bsdf::Diffuse { albedo } => diffuse::eval(*albedo, wo, wi, n),
            Bsdf::Plastic { kd, ks, exponent } => plastic::eval(*kd, *ks, *exponent, wo, wi, n),
            Bsdf::Reflective { .. } | Bsdf::Transmissive { .. } => Color::ZERO,
        }
    }

    /// True when the model has no diffuse or glossy part that light sampling can see.
    pub fn is_black(&self) -> bool {
        matches!(self, Bsdf::Diffuse { albedo } if *albedo == Color::ZERO)
    }
}

/// A named material: a scattering model and optional emission.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// The name it has in the scene file.
    pub name: String,
    /// How it scatters.
    pub bsdf: Bsdf,
    /// Emitted radiance (zero for non-emitters).
    pub emission: Color,
    /// Emits from both sides; otherwise only towards its geometric normal.
    pub two_sided_emission: bool,
}

impl Material {
    /// A non-emissive material.
    pub fn new(name: impl Into<String>, bsdf: Bsdf) -> Self {
        Material {
            name: name.into(),
            bsdf,
            emission: Color::ZERO,
            two_sided_emission: false,
        }
    }

    /// True if the material emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}
