//! Materials: one enum of scattering models plus emission. Each variant's maths lives in
//! its own module; this file only dispatches.

use crate::Color;
use crate::geometry::Frame;
use crate::sampling::{cosine_hemisphere, cosine_hemisphere_pdf};
use crate::texture::MaterialTextures;
use glam::{Vec2, Vec3A};

pub mod conductor;
pub mod dielectric;
pub mod diffuse;
pub mod glossy;
pub mod microfacet;
pub mod plastic;
pub mod rough_dielectric;
pub mod transmissive;

pub use conductor::Conductor;

/// What a path carries, which decides the form of the BSDF it scatters by (Veach 1997,
/// sec. 3.7 and 5.3; pbrt-v4's `TransportMode`, Mitsuba 3's `TransportMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransportMode {
    /// Paths from the camera: `wo` points towards the camera, `wi` towards the light, and
    /// the BSDF is f(wo, wi) ([`Bsdf::eval`], [`Bsdf::sample`]).
    Radiance,
    /// Paths from the lights (photons): `wo` points back to where the photon came from,
    /// `wi` to where it goes on, and the BSDF is the adjoint f*(wo, wi) = f(wi, wo) times
    /// the [`shading_correction`]. For refraction this leaves out the 1/eta^2 that radiance
    /// takes (flux is not scaled).
    Importance,
}

/// Veach's correction of the adjoint BSDF for shading normals (1997, sec. 5.3; pbrt-v3
/// sec. 16.1, "Non-symmetry due to shading normals"): |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|),
/// `wo` towards where a photon came from, `wi` where it goes on, `ns` the shading and `ng`
/// the geometric normal. With it, f*(wo, wi) |wi.ns| is the particle weight that makes light
/// tracing converge to what path tracing (with cosines about `ns`) computes. Exactly 1
/// where `ns == ng`; 0 where the denominator vanishes.
#[inline]
pub fn shading_correction(wo: Vec3A, wi: Vec3A, ns: Vec3A, ng: Vec3A) -> f32 {
    if ns == ng {
        return 1.0;
    }
    let den = wo.dot(ng).abs() * wi.dot(ns).abs();
    if den == 0.0 {
        0.0
    } else {
        wo.dot(ns).abs() * wi.dot(ng).abs() / den
    }
}

/// A direction drawn from a BSDF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BsdfSample {
    /// The incident direction (pointing away from the surface).
    pub wi: Vec3A,
    /// f cos(theta_i) / pdf: what the path throughput is multiplied by.
    pub weight: Color,
    /// Solid-angle pdf of `wi` (the branch probability for delta lobes).
    pub pdf: f32,
    /// True for a perfectly specular (delta) direction: light sampling cannot find it.
    pub delta: bool,
    /// Relative index of refraction crossed (1 when reflected).
    pub eta: f32,
}

/// How a surface scatters light. Exponents `n` are Phong-lobe exponents (cos^n).
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// A metal: complex-index Fresnel on a smooth mirror or a GGX microfacet surface
    /// ([`conductor`]).
    Conductor(Conductor),
    /// A rough dielectric interface: GGX reflection and refraction ([`rough_dielectric`]).
    RoughDielectric {
        /// Index of refraction inside (outside is 1).
        ior: f32,
        /// GGX roughness in (0, 1].
        alpha: f32,
    },
}

impl Bsdf {
    /// A surface that reflects nothing (e.g. a pure emitter).
    pub const BLACK: Bsdf = Bsdf::Diffuse {
        albedo: Color::ZERO,
    };

    /// Straight transmission with no reflection: a smooth dielectric of index 1.
    pub const INVISIBLE: Bsdf = Bsdf::Transmissive {
        ior: 1.0,
        exponent: None,
        absorption: Color::ZERO,
    };

    /// True for the delta (perfectly specular) models, which shadow rays cannot sample.
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Bsdf::Reflective { exponent: None, .. } | Bsdf::Transmissive { exponent: None, .. }
        ) || matches!(self, Bsdf::Conductor(c) if c.is_smooth())
    }

    /// True for the models that let light through the surface (smooth, glossy and rough
    /// dielectrics): light sampling looks behind them, and photons gather from both sides.
    #[inline]
    pub fn transmits(&self) -> bool {
        matches!(
            self,
            Bsdf::Transmissive { .. } | Bsdf::RoughDielectric { .. }
        )
    }

    /// The non-delta part of f(wo, wi) in radiance transport (camera paths; for light
    /// paths see [`Bsdf::eval_mode`]). `n` is the shading normal on the side of `wo` and
    /// `front_face` says whether that is the outside of the surface; all directions are
    /// unit and point away from the surface. Delta lobes evaluate to zero.
    pub fn eval(&self, wo: Vec3A, wi: Vec3A, n: Vec3A, front_face: bool) -> Color {
        match self {
            Bsdf::Diffuse { albedo } => diffuse::eval(*albedo, wo, wi, n),
            Bsdf::Plastic { kd, ks, exponent } => plastic::eval(*kd, *ks, *exponent, wo, wi, n),
            Bsdf::Reflective {
                tint,
                exponent: Some(e),
            } => glossy::eval(*tint, *e, wo, wi, n),
            Bsdf::Reflective { exponent: None, .. } => Color::ZERO,
            Bsdf::Transmissive { ior, exponent, .. } => {
                let outward = if front_face { n } else { -n };
                Color::splat(transmissive::eval(*ior, *exponent, wo, wi, outward))
            }
            Bsdf::Conductor(c) => c.eval(wo, wi, n),
            Bsdf::RoughDielectric { ior, alpha } => {
                Color::splat(rough_dielectric::eval(*ior, *alpha, wo, wi, n, front_face))
            }
        }
    }

    /// f in transport `mode`: [`Bsdf::eval`] for radiance; for importance the adjoint
    /// `eval(wi, wo)` times [`shading_correction`] (`ng`, the geometric normal, only
    /// matters there). Conventions of [`Bsdf::eval`].
    #[inline]
    pub fn eval_mode(
        &self,
        wo: Vec3A,
        wi: Vec3A,
        ns: Vec3A,
        ng: Vec3A,
        front_face: bool,
        mode: TransportMode,
    ) -> Color {
        match mode {
            TransportMode::Radiance => self.eval(wo, wi, ns, front_face),
            TransportMode::Importance => {
                self.eval(wi, wo, ns, front_face) * shading_correction(wo, wi, ns, ng)
            }
        }
    }

    /// Solid-angle pdf with which [`Bsdf::sample_mode`] produces `wi` in `mode`: that of
    /// [`Bsdf::pdf`] but for the glossy dielectric in importance transport, whose sampler
    /// mixes in a far-side cosine lobe ([`transmissive::sample_importance`]).
    #[inline]
    pub fn pdf_mode(
        &self,
        wo: Vec3A,
        wi: Vec3A,
        n: Vec3A,
        front_face: bool,
        mode: TransportMode,
    ) -> f32 {
        match (mode, self) {
            (
                TransportMode::Importance,
                Bsdf::Transmissive {
                    ior,
                    exponent: Some(e),
                    ..
                },
            ) => {
                let outward = if front_face { n } else { -n };
                transmissive::pdf_importance(*ior, *e, wo, wi, outward)
            }
            _ => self.pdf(wo, wi, n, front_face),
        }
    }

    /// Solid-angle pdf with which [`Bsdf::sample`] produces `wi` (zero for delta lobes).
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A, n: Vec3A, front_face: bool) -> f32 {
        match self {
            Bsdf::Diffuse { .. } => {
                if wo.dot(n) <= 0.0 {
                    0.0
                } else {
                    cosine_hemisphere_pdf(wi.dot(n))
                }
            }
            Bsdf::Plastic { kd, ks, exponent } => {
                if wo.dot(n) <= 0.0 || wi.dot(n) <= 0.0 {
                    return 0.0;
                }
                let p_spec = plastic::specular_probability(*kd, *ks);
                (1.0 - p_spec) * cosine_hemisphere_pdf(wi.dot(n))
                    + p_spec * glossy::pdf(*exponent, wo, wi, n)
            }
            Bsdf::Reflective {
                exponent: Some(e), ..
            } => glossy::pdf(*e, wo, wi, n),
            Bsdf::Reflective { exponent: None, .. } => 0.0,
            Bsdf::Transmissive { ior, exponent, .. } => {
                let outward = if front_face { n } else { -n };
                transmissive::pdf(*ior, *exponent, wo, wi, outward)
            }
            Bsdf::Conductor(c) => c.pdf(wo, wi, n),
            Bsdf::RoughDielectric { ior, alpha } => {
                rough_dielectric::pdf(*ior, *alpha, wo, wi, n, front_face)
            }
        }
    }

    /// Draws a direction in transport `mode` (`ng` the geometric normal on the side of
    /// `wo`): for radiance, [`Bsdf::sample`]; for importance a direction weighted by
    /// f* |wi.ns| / pdf of the adjoint BSDF ([`Bsdf::eval_mode`], pdf [`Bsdf::pdf_mode`]).
    /// The reflectors are reciprocal, so they sample as for radiance and only the shading
    /// correction changes their weight; smooth and rough refraction lose their 1/eta^2; the
    /// glossy dielectric samples its adjoint ([`transmissive::sample_importance`]).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn sample_mode(
        &self,
        wo: Vec3A,
        ns: Vec3A,
        ng: Vec3A,
        front_face: bool,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        if mode == TransportMode::Radiance {
            return self.sample(wo, ns, front_face, u_lobe, u);
        }
        let mut s = match self {
            Bsdf::Transmissive { ior, exponent, .. } => {
                transmissive::sample(*ior, *exponent, wo, ns, front_face, u_lobe, u, mode)?
            }
            Bsdf::RoughDielectric { ior, alpha } => {
                rough_dielectric::sample(*ior, *alpha, wo, ns, front_face, u_lobe, u, mode)?
            }
            _ => self.sample(wo, ns, front_face, u_lobe, u)?,
        };
        s.weight *= shading_correction(wo, s.wi, ns, ng);
        Some(s)
    }

    /// Draws an incident direction for outgoing `wo` (conventions of [`Bsdf::eval`]) from
    /// `u_lobe` (choice of lobe) and `u`, in radiance transport. `None` when the sample
    /// carries no weight.
    pub fn sample(
        &self,
        wo: Vec3A,
        n: Vec3A,
        front_face: bool,
        u_lobe: f32,
        u: Vec2,
    ) -> Option<BsdfSample> {
        match self {
            Bsdf::Diffuse { albedo } => {
                if wo.dot(n) <= 0.0 || *albedo == Color::ZERO {
                    return None;
                }
                let wi = Frame::from_normal(n).to_world(cosine_hemisphere(u));
                let pdf = cosine_hemisphere_pdf(wi.dot(n));
                (pdf > 0.0).then_some(BsdfSample {
                    wi,
                    weight: *albedo,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Plastic { kd, ks, exponent } => {
                if wo.dot(n) <= 0.0 {
                    return None;
                }
                let p_spec = plastic::specular_probability(*kd, *ks);
                let wi = if u_lobe < p_spec {
                    glossy::sample_about(dielectric::reflect(wo, n), *exponent, u)
                } else {
                    Frame::from_normal(n).to_world(cosine_hemisphere(u))
                };
                let cos_i = wi.dot(n);
                let pdf = self.pdf(wo, wi, n, front_face);
                if cos_i <= 0.0 || pdf <= 0.0 {
                    return None;
                }
                Some(BsdfSample {
                    wi,
                    weight: plastic::eval(*kd, *ks, *exponent, wo, wi, n) * (cos_i / pdf),
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Bsdf::Reflective {
                tint,
                exponent: Some(e),
            } => glossy::sample(*tint, *e, wo, n, u),
            Bsdf::Reflective {
                tint,
                exponent: None,
            } => (wo.dot(n) > 0.0).then(|| BsdfSample {
                wi: dielectric::reflect(wo, n),
                weight: *tint,
                pdf: 1.0,
                delta: true,
                eta: 1.0,
            }),
            Bsdf::Transmissive { ior, exponent, .. } => {
                let mode = TransportMode::Radiance;
                transmissive::sample(*ior, *exponent, wo, n, front_face, u_lobe, u, mode)
            }
            Bsdf::Conductor(c) => c.sample(wo, n, u),
            Bsdf::RoughDielectric { ior, alpha } => {
                let mode = TransportMode::Radiance;
                rough_dielectric::sample(*ior, *alpha, wo, n, front_face, u_lobe, u, mode)
            }
        }
    }

    /// True when the model has no diffuse or glossy part that light sampling can see.
    pub fn is_black(&self) -> bool {
        matches!(self, Bsdf::Diffuse { albedo } if *albedo == Color::ZERO)
    }
}

/// A named material: a scattering model and optional emission.
#[derive(Clone, PartialEq)]
pub struct Material {
    /// The name it has in the scene file.
    pub name: String,
    /// How it scatters.
    pub bsdf: Bsdf,
    /// Emitted radiance (zero for non-emitters).
    pub emission: Color,
    /// Emits from both sides; otherwise only towards its geometric normal.
    pub two_sided_emission: bool,
    /// Textures (base colour, emission, alpha mask); empty for most materials.
    pub textures: MaterialTextures,
    /// The medium inside the closed object this material covers, as an index into the
    /// scene's media: a ray that crosses the surface from its front enters it, one that
    /// crosses from its back returns to [`Material::outside_medium`]. `None`: crossing the
    /// surface leaves the ray in the medium it was in.
    pub medium: Option<u32>,
    /// With [`Material::medium`], the medium outside the object (pbrt-v4's medium
    /// interface): `None` is the scene's medium; another lets objects with media sit inside
    /// each other (a glass of milk in a box of fog names the fog).
    pub outside_medium: Option<u32>,
    /// An invisible boundary (the surface of a smoke box): rays pass straight through it
    /// and only change medium; it is no vertex of a path and does not block shadow rays.
    /// Its `bsdf` is a dielectric of index 1 (straight transmission) for code that does
    /// not ask.
    pub boundary: bool,
}

/// The derived form, but with `medium` and `boundary` only when set, so that scenes
/// without media hash as before media existed (see `SceneDesc`'s `Debug`).
impl std::fmt::Debug for Material {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("Material");
        d.field("name", &self.name)
            .field("bsdf", &self.bsdf)
            .field("emission", &self.emission)
            .field("two_sided_emission", &self.two_sided_emission)
            .field("textures", &self.textures);
        if self.medium.is_some() || self.boundary {
            d.field("medium", &self.medium)
                .field("boundary", &self.boundary);
        }
        // Only when set, so that earlier scenes with media hash as before.
        if self.outside_medium.is_some() {
            d.field("outside_medium", &self.outside_medium);
        }
        d.finish()
    }
}

impl Material {
    /// A non-emissive material.
    pub fn new(name: impl Into<String>, bsdf: Bsdf) -> Self {
        Material {
            name: name.into(),
            bsdf,
            emission: Color::ZERO,
            two_sided_emission: false,
            textures: MaterialTextures::default(),
            medium: None,
            outside_medium: None,
            boundary: false,
        }
    }

    /// An invisible boundary around the medium `medium` (see [`Material::boundary`]).
    pub fn boundary(name: impl Into<String>, medium: u32) -> Self {
        let mut m = Material::new(name, Bsdf::INVISIBLE);
        m.medium = Some(medium);
        m.boundary = true;
        m
    }

    /// True if the material emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}
