//! A scene as plain, validated data: what a scene file or an importer produces and what
//! [`crate::world::Scene::build`] consumes. It knows nothing of file formats or BVHs.

pub mod generate;
pub mod limits;

use crate::geometry::Triangle;
use crate::material::Material;
use crate::medium::Medium;
use crate::{Color, Vec2, Vec3};

/// Which integrator renders the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntegratorKind {
    /// Whitted ray tracing: mirrors, Fresnel-weighted refraction, hard shadows.
    #[default]
    Whitted,
    /// Monte Carlo path tracing.
    Path,
    /// Photon mapping with final gathering.
    Photon,
    /// Stochastic progressive photon mapping (Hachisuka & Jensen 2009).
    Sppm,
    /// Bidirectional path tracing (Veach 1997), every connection strategy.
    Bdpt,
    /// Vertex connection and merging (Georgiev et al. 2012).
    Vcm,
}

impl IntegratorKind {
    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Whitted => "whitted",
            IntegratorKind::Path => "path",
            IntegratorKind::Photon => "photon",
            IntegratorKind::Sppm => "sppm",
            IntegratorKind::Bdpt => "bdpt",
            IntegratorKind::Vcm => "vcm",
        }
    }

    /// Parses a name as written in scene files and on the command line.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "whitted" => Some(IntegratorKind::Whitted),
            "path" => Some(IntegratorKind::Path),
            "photon" => Some(IntegratorKind::Photon),
            "sppm" => Some(IntegratorKind::Sppm),
            "bdpt" => Some(IntegratorKind::Bdpt),
            "vcm" => Some(IntegratorKind::Vcm),
            _ => None,
        }
    }

    /// Every integrator name, for error messages.
    pub const NAMES: [&'static str; 6] = ["whitted", "path", "photon", "sppm", "bdpt", "vcm"];
}

/// Settings of bidirectional path tracing and VCM (`[vcm]`, read by both).
#[derive(Debug, Clone, PartialEq)]
pub struct VcmSettings {
    /// Maximum bounces of a path; `None` means Russian roulette only.
    pub max_depth: Option<u32>,
    /// Bounces before Russian roulette starts.
    pub rr_start: u32,
    /// Merging radius of the first pass (`vcm`); `None` is 1/200 of the scene's
    /// bounding-box diagonal.
    pub initial_radius: Option<f32>,
    /// The radius of pass `i` (1-based) is `r_0 i^((alpha - 1) / 2)`; in (0, 1).
    pub alpha: f32,
}

impl Default for VcmSettings {
    fn default() -> Self {
        VcmSettings {
            max_depth: None,
            rr_start: 3,
            initial_radius: None,
            alpha: 2.0 / 3.0,
        }
    }
}

/// Settings of stochastic progressive photon mapping (`[sppm]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SppmSettings {
    /// Photons emitted per pass; `None` is one per pixel of the image (pbrt's default).
    pub photons_per_pass: Option<u32>,
    /// Search radius of every pixel before its first pass; `None` is 1/100 of the scene's
    /// bounding-box diagonal.
    pub initial_radius: Option<f32>,
    /// Fraction of the new photons kept per pass (Hachisuka & Jensen's alpha), in (0, 1).
    pub alpha: f32,
    /// Bounces of a camera path (through specular surfaces) and of a photon path.
    pub max_depth: u32,
}

impl Default for SppmSettings {
    fn default() -> Self {
        SppmSettings {
            photons_per_pass: None,
            initial_radius: None,
            alpha: 2.0 / 3.0,
            max_depth: 16,
        }
    }
}

/// Settings of the Whitted integrator.
#[derive(Debug, Clone, PartialEq)]
pub struct WhittedSettings {
    /// Maximum number of specular bounces (default 10).
    pub max_depth: u32,
}

impl Default for WhittedSettings {
    fn default() -> Self {
        WhittedSettings { max_depth: 10 }
    }
}

/// Settings of the path tracer.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSettings {
    /// Optional maximum path length; `None` means Russian roulette only.
    pub max_depth: Option<u32>,
    /// Bounces before Russian roulette starts.
    pub rr_start: u32,
    /// Shadow rays per hit.
    pub shadow_rays: u32,
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            max_depth: None,
            rr_start: 3,
            shadow_rays: 1,
        }
    }
}

/// The filter that weights photons in a radiance estimate by their distance (Jensen 2001).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PhotonFilter {
    /// Every photon in the disc counts the same.
    Box,
    /// Weight 1 - d / (1.1 r), normalised by 1 - 2 / (3 * 1.1): sharper caustics.
    #[default]
    Cone,
    /// Jensen's normalised Gaussian (alpha = 0.918, beta = 1.953).
    Gaussian,
}

impl PhotonFilter {
    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            PhotonFilter::Box => "box",
            PhotonFilter::Cone => "cone",
            PhotonFilter::Gaussian => "gaussian",
        }
    }

    /// Parses a name as written in scene files.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "box" => Some(PhotonFilter::Box),
            "cone" => Some(PhotonFilter::Cone),
            "gaussian" => Some(PhotonFilter::Gaussian),
            _ => None,
        }
    }

    /// Every filter name, for error messages.
    pub const NAMES: [&'static str; 3] = ["box", "cone", "gaussian"];
}

/// How the photon mapper estimates the light that a ray through a medium gathers from
/// the volume photon maps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VolumeEstimate {
    /// The beam radiance estimate (Jarosz, Zwicker & Jensen 2008): every photon whose
    /// disc the ray crosses, with no step length.
    #[default]
    Beam,
    /// Ray marching (Jensen & Christensen 1998): k-nearest estimates at fixed steps.
    March,
}

impl VolumeEstimate {
    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            VolumeEstimate::Beam => "beam",
            VolumeEstimate::March => "march",
        }
    }

    /// Parses a name as written in scene files.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "beam" => Some(VolumeEstimate::Beam),
            "march" => Some(VolumeEstimate::March),
            _ => None,
        }
    }

    /// Every name, for error messages.
    pub const NAMES: [&'static str; 2] = ["beam", "march"];
}

/// The photon mapper's settings for participating media (the `volume_*` keys of
/// `[photon]`).
#[derive(Debug, Clone, PartialEq)]
pub struct VolumePhotonSettings {
    /// The estimate along rays through media.
    pub estimate: VolumeEstimate,
    /// Photons per march estimate, and the neighbour whose distance is a photon's radius
    /// in the beam estimate.
    pub k: u32,
    /// Largest photon radius (beam) and search radius (march); `None` is 1/20 of the
    /// scene's bounding-box diagonal.
    pub radius: Option<f32>,
    /// Step length of the march; `None` is half the largest radius.
    pub step: Option<f32>,
}

impl Default for VolumePhotonSettings {
    fn default() -> Self {
        VolumePhotonSettings {
            estimate: VolumeEstimate::Beam,
            k: 32,
            radius: None,
            step: None,
        }
    }
}

/// Settings of the photon mapper.
#[derive(Clone, PartialEq)]
pub struct PhotonSettings {
    /// Photons emitted for the global map (and the direct and shadow photons).
    pub global_photons: u32,
    /// Photons emitted for the caustic map, aimed at specular objects (more than for the
    /// global map: a caustic is seen directly, the global map only through final
    /// gathering).
    pub caustic_photons: u32,
    /// Photons per irradiance estimate of the global map.
    pub global_k: u32,
    /// Photons per radiance estimate of the caustic map.
    pub caustic_k: u32,
    /// Largest search radius of the global map; `None` is 1/10 of the scene's bounding-box
    /// diagonal.
    pub global_radius: Option<f32>,
    /// Largest search radius of the caustic map; `None` is 1/50 of the scene's bounding-box
    /// diagonal.
    pub caustic_radius: Option<f32>,
    /// Final-gather rays per camera hit (per pixel sample). Few, with more pixel samples, gave
    /// the least noise for the time on cornell-spheres (the direct light and the caustics
    /// are sampled again with each pixel sample).
    pub gather_rays: u32,
    /// Filter of the caustic estimate.
    pub filter: PhotonFilter,
    /// Light samples per camera hit.
    pub shadow_rays: u32,
    /// Use shadow photons to skip shadow rays at final-gather hits whose neighbourhood is
    /// all lit or all in shadow.
    pub shadow_photons: bool,
    /// Specular bounces followed from the camera and along a gather ray.
    pub max_depth: u32,
    /// How participating media are estimated.
    pub volume: VolumePhotonSettings,
}

/// The derived form, but with `volume` only when it is not the default, so that scene
/// hashes (`checkpoint::scene_hash`) stay what they were before volume photon maps.
impl std::fmt::Debug for PhotonSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("PhotonSettings");
        d.field("global_photons", &self.global_photons)
            .field("caustic_photons", &self.caustic_photons)
            .field("global_k", &self.global_k)
            .field("caustic_k", &self.caustic_k)
            .field("global_radius", &self.global_radius)
            .field("caustic_radius", &self.caustic_radius)
            .field("gather_rays", &self.gather_rays)
            .field("filter", &self.filter)
            .field("shadow_rays", &self.shadow_rays)
            .field("shadow_photons", &self.shadow_photons)
            .field("max_depth", &self.max_depth);
        if self.volume != VolumePhotonSettings::default() {
            d.field("volume", &self.volume);
        }
        d.finish()
    }
}

impl Default for PhotonSettings {
    fn default() -> Self {
        PhotonSettings {
            global_photons: 200_000,
            caustic_photons: 1_000_000,
            global_k: 64,
            caustic_k: 64,
            global_radius: None,
            caustic_radius: None,
            gather_rays: 2,
            filter: PhotonFilter::Cone,
            shadow_rays: 1,
            shadow_photons: false,
            max_depth: 16,
            volume: VolumePhotonSettings::default(),
        }
    }
}

/// How light sampling at a shading point chooses a light (`[render] light_sampler`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LightSamplerKind {
    /// [`LightSamplerKind::Bvh`] when the scene has more than
    /// [`LightSamplerKind::AUTO_BVH_LIGHTS`] lights with a position, power otherwise.
    Auto,
    /// In proportion to power, wherever the point (`light::LightSampler`): the default,
    /// cheaper per sample than the tree and as good where every light sees every point
    /// alike (an emissive mesh in a room: bench/many-lights.md).
    #[default]
    Power,
    /// By each light's estimated contribution at the point (`light::LightBvh`).
    Bvh,
}

impl LightSamplerKind {
    /// Lights with a position (points, spots, emissive primitives) up to which `auto`
    /// keeps the power pick: few lights gain little from the tree, and scenes lit by one
    /// quad (two triangles) render as they did before it.
    pub const AUTO_BVH_LIGHTS: usize = 8;

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            LightSamplerKind::Auto => "auto",
            LightSamplerKind::Power => "power",
            LightSamplerKind::Bvh => "bvh",
        }
    }

    /// Parses a name as written in scene files.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(LightSamplerKind::Auto),
            "power" => Some(LightSamplerKind::Power),
            "bvh" => Some(LightSamplerKind::Bvh),
            _ => None,
        }
    }

    /// Every name, for error messages.
    pub const NAMES: [&'static str; 3] = ["auto", "power", "bvh"];
}

/// Render settings: integrator, sample count, seed.
#[derive(Clone, PartialEq)]
pub struct RenderSettings {
    /// The integrator to use.
    pub integrator: IntegratorKind,
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of every random number of the render.
    pub seed: u64,
    /// Whitted settings.
    pub whitted: WhittedSettings,
    /// Path tracer settings.
    pub path: PathSettings,
    /// Photon mapper settings.
    pub photon: PhotonSettings,
    /// Stochastic progressive photon mapping settings.
    pub sppm: SppmSettings,
    /// Bidirectional path tracing and VCM settings.
    pub vcm: VcmSettings,
    /// How light sampling at a shading point chooses a light.
    pub light_sampler: LightSamplerKind,
}

/// The derived form, but with `vcm` and `light_sampler` only when they are not the
/// default, so that scenes hash as before BDPT and the light BVH existed and their render
/// states still resume.
impl std::fmt::Debug for RenderSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("RenderSettings");
        d.field("integrator", &self.integrator)
            .field("spp", &self.spp)
            .field("seed", &self.seed)
            .field("whitted", &self.whitted)
            .field("path", &self.path)
            .field("photon", &self.photon)
            .field("sppm", &self.sppm);
        if self.vcm != VcmSettings::default() {
            d.field("vcm", &self.vcm);
        }
        if self.light_sampler != LightSamplerKind::Power {
            d.field("light_sampler", &self.light_sampler);
        }
        d.finish()
    }
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            integrator: IntegratorKind::Whitted,
            spp: 16,
            seed: 0,
            whitted: WhittedSettings::default(),
            path: PathSettings::default(),
            photon: PhotonSettings::default(),
            sppm: SppmSettings::default(),
            vcm: VcmSettings::default(),
            light_sampler: LightSamplerKind::Power,
        }
    }
}

/// A pinhole camera looking through a view plane, optionally with a thin lens.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraDesc {
    /// Eye position.
    pub eye: Vec3,
    /// Point the camera looks at.
    pub look_at: Vec3,
    /// Up direction (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Horizontal field of view in degrees, in (0, 180).
    pub fov_x_degrees: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Lens radius; 0 is a pinhole.
    pub aperture_radius: f32,
    /// Distance to the plane in focus; `None` focuses on `look_at`.
    pub focus_distance: Option<f32>,
}

impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            eye: Vec3::new(0.0, 0.0, 1.0),
            look_at: Vec3::ZERO,
            up: Vec3::Y,
            fov_x_degrees: 45.0,
            width: 256,
            height: 256,
            aperture_radius: 0.0,
            focus_distance: None,
        }
    }
}

/// A triangle mesh in world space.
#[derive(Clone, PartialEq, Default)]
pub struct MeshDesc {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals (same length as `positions`), or empty.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates (same length as `positions`), or empty. (0, 0) is
    /// the top-left corner of an image texture, v grows downwards (the glTF convention;
    /// the OBJ reader flips OBJ's v).
    pub uvs: Vec<Vec2>,
    /// Per-vertex colours (same length as `positions`), or empty: linear RGB in [0, 1]
    /// multiplying the material's base colour (albedo, kd, tint) at each hit, interpolated
    /// by barycentrics (glTF's COLOR_0, glTF 2.0 specification, section 3.9.2).
    pub colors: Vec<Color>,
    /// Per-vertex tangents (same length as `positions`), or empty: xyz along growing u,
    /// w (+1 or -1) the sign of the bitangent `cross(normal, xyz) * w` (glTF's TANGENT,
    /// glTF 2.0 specification, sec. 3.7.2.1); they orient a normal map.
    pub tangents: Vec<glam::Vec4>,
    /// Triangles as indices into the vertex arrays; every index is in range.
    pub indices: Vec<[u32; 3]>,
}

/// Each array by its length and a digest of its contents, not number by number: a
/// million-vertex mesh's text is tens of megabytes, and formatting it for the scene hash
/// took 0.43 s of a 1.1M-triangle OBJ's time to first pixel (the digests: 0.05 s).
impl std::fmt::Debug for MeshDesc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::digest::array;
        fn floats(len: usize, v: impl Iterator<Item = f32>) -> crate::digest::ArrayDigest {
            array(len, v.map(f32::to_bits))
        }
        let (p, n, t, c) = (&self.positions, &self.normals, &self.uvs, &self.colors);
        let mut d = f.debug_struct("MeshDesc");
        d.field(
            "positions",
            &floats(p.len(), p.iter().flat_map(|v| v.to_array())),
        )
        .field(
            "normals",
            &floats(n.len(), n.iter().flat_map(|v| v.to_array())),
        )
        .field("uvs", &floats(t.len(), t.iter().flat_map(|v| v.to_array())))
        .field(
            "colors",
            &floats(c.len(), c.iter().flat_map(|c| [c.r(), c.g(), c.b()])),
        )
        .field(
            "indices",
            &array(self.indices.len(), self.indices.iter().flatten().copied()),
        );
        // Only when given, so that meshes without tangents hash as before.
        if !self.tangents.is_empty() {
            let tg = &self.tangents;
            d.field(
                "tangents",
                &floats(tg.len(), tg.iter().flat_map(|v| v.to_array())),
            );
        }
        d.finish()
    }
}

/// The geometry of one object.
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeDesc {
    /// An implicit sphere.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius, > 0.
        radius: f32,
    },
    /// Triangles (scene-file triangles and quads become meshes too).
    Mesh(MeshDesc),
    /// A mesh placed by a transform: every instance sharing one `Arc` is stored once.
    Instance(InstanceDesc),
}

/// A placement of a shared mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceDesc {
    /// The mesh in its own (object) coordinates.
    pub mesh: std::sync::Arc<MeshDesc>,
    /// Object to world coordinates: affine, invertible, finite, and keeping orientation
    /// (a positive determinant: a mirrored placement is given as a mesh of its own).
    pub to_world: glam::Affine3A,
}

impl ShapeDesc {
    /// Triangles it renders (an instance counts its mesh's; a sphere none).
    pub fn triangle_count(&self) -> usize {
        match self {
            ShapeDesc::Mesh(m) => m.indices.len(),
            ShapeDesc::Instance(i) => i.mesh.indices.len(),
            ShapeDesc::Sphere { .. } => 0,
        }
    }

    /// The box `(min, max)` grown to hold its every vertex (or sphere) in world space.
    pub fn grow_bounds(&self, min: &mut Vec3, max: &mut Vec3) {
        let mut grow = |p: Vec3| {
            *min = min.min(p);
            *max = max.max(p);
        };
        match self {
            ShapeDesc::Mesh(m) => m.positions.iter().for_each(|&p| grow(p)),
            ShapeDesc::Instance(i) => i
                .mesh
                .positions
                .iter()
                .for_each(|&p| grow(i.to_world.transform_point3(p))),
            ShapeDesc::Sphere { center, radius } => {
                grow(*center - Vec3::splat(*radius));
                grow(*center + Vec3::splat(*radius));
            }
        }
    }
}

/// One object: a shape and the index of its material in [`SceneDesc::materials`].
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectDesc {
    /// A name for messages and `caustic check`.
    pub name: String,
    /// The geometry.
    pub shape: ShapeDesc,
    /// Index into [`SceneDesc::materials`].
    pub material: u32,
}

/// An isotropic point light.
#[derive(Debug, Clone, PartialEq)]
pub struct PointLightDesc {
    /// Position.
    pub position: Vec3,
    /// Radiant intensity in W/sr per channel.
    pub intensity: Color,
}

/// A spot light (glTF KHR_lights_punctual `spot`).
#[derive(Debug, Clone, PartialEq)]
pub struct SpotLightDesc {
    /// Position.
    pub position: Vec3,
    /// Direction the cone points to (need not be unit length; not zero).
    pub direction: Vec3,
    /// Radiant intensity on the axis in W/sr per channel.
    pub intensity: Color,
    /// Angle from the axis where the falloff starts, in radians, in [0, outer).
    pub inner_angle: f32,
    /// Angle from the axis where the light ends, in radians, in (0, pi/2].
    pub outer_angle: f32,
}

/// A directional (distant) light.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionalLightDesc {
    /// Direction the light travels in (need not be unit length; not zero).
    pub direction: Vec3,
    /// Irradiance on a surface facing the light, in W/m^2 per channel.
    pub irradiance: Color,
}

/// An environment map: an equirectangular (latitude-longitude) radiance image around the
/// scene ([`crate::envmap`] has the mapping, Mitsuba 3's).
#[derive(Clone, PartialEq)]
pub struct EnvironmentDesc {
    /// Width in texels (at least 1).
    pub width: u32,
    /// Height in texels (at least 1).
    pub height: u32,
    /// Linear RGB radiance, 3 floats per texel, row 0 at the top (straight up); finite and
    /// non-negative.
    pub rgb: std::sync::Arc<Vec<f32>>,
    /// Multiplier of the radiance.
    pub scale: f32,
    /// Rotation from the map's frame (+y up, the image's middle column along +z) to the
    /// world, row-major.
    pub to_world: [[f32; 3]; 3],
}

/// The sizes, scale and rotation, and a digest of the texels (the render-state hash reads
/// this; the texels themselves would be megabytes of text).
impl std::fmt::Debug for EnvironmentDesc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let texels = crate::digest::array(self.rgb.len(), self.rgb.iter().map(|v| v.to_bits()));
        f.debug_struct("EnvironmentDesc")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("rgb", &texels)
            .field("scale", &self.scale)
            .field("to_world", &self.to_world)
            .finish()
    }
}

impl EnvironmentDesc {
    /// The map in the image file `path` (EXR, HDR, PFM or PNG; texels below zero count as
    /// black) with its radiance times `scale`, turned by `rotate_y_degrees` about the up
    /// axis, and checked ([`EnvironmentDesc::validate`]); the message says why it cannot be
    /// used.
    pub fn from_file(
        path: &std::path::Path,
        scale: f32,
        rotate_y_degrees: f32,
    ) -> Result<EnvironmentDesc, String> {
        let (width, height, rgb) = crate::image_io::read_image(path).map_err(|err| match err {
            crate::Error::Input(d) => d.message,
            other => other.to_string(),
        })?;
        let desc = EnvironmentDesc {
            width,
            height,
            rgb: std::sync::Arc::new(rgb.into_iter().map(|v| v.max(0.0)).collect()),
            scale,
            to_world: EnvironmentDesc::rotation_y(rotate_y_degrees),
        };
        desc.validate()?;
        Ok(desc)
    }

    /// The checks a map must pass, for importers: sizes within [`limits`] and matching
    /// the texels, every value finite and non-negative, a finite non-negative scale and a
    /// rotation (orthonormal rows, determinant 1, within 1e-3). The message says what is
    /// wrong.
    pub fn validate(&self) -> Result<(), String> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 {
            return Err(format!("the environment map is empty ({w} x {h} texels)"));
        }
        if w > limits::MAX_IMAGE_SIDE
            || h > limits::MAX_IMAGE_SIDE
            || w as u64 * h as u64 > limits::MAX_PIXELS
        {
            return Err(format!(
                "the environment map is too large ({w} x {h} texels; at most {} a side and {} in all)",
                limits::MAX_IMAGE_SIDE,
                limits::MAX_PIXELS
            ));
        }
        if self.rgb.len() as u64 != 3 * w as u64 * h as u64 {
            return Err(format!(
                "the environment map has {} values for {w} x {h} RGB texels",
                self.rgb.len()
            ));
        }
        if let Some(i) = self.rgb.iter().position(|v| !v.is_finite() || *v < 0.0) {
            let t = i / 3;
            return Err(format!(
                "the environment map's texel ({}, {}) is {} (radiance must be finite and not negative)",
                t % w as usize,
                t / w as usize,
                self.rgb[i]
            ));
        }
        if !self.scale.is_finite() || self.scale < 0.0 {
            return Err(format!(
                "the environment map's scale {} must be finite and not negative",
                self.scale
            ));
        }
        let m = glam::Mat3::from_cols_array_2d(&self.to_world).transpose();
        let orthonormal = (m * m.transpose()).abs_diff_eq(glam::Mat3::IDENTITY, 1e-3)
            && (m.determinant() - 1.0).abs() < 1e-3;
        if !orthonormal || !m.is_finite() {
            return Err(
                "the environment map's orientation must be a rotation (no scale, shear or mirror)"
                    .to_string(),
            );
        }
        Ok(())
    }

    /// The rotation about +y (degrees, counter-clockwise seen from above, the right-hand rule)
    /// as a `to_world` matrix.
    pub fn rotation_y(degrees: f32) -> [[f32; 3]; 3] {
        let (s, c) = degrees.to_radians().sin_cos();
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    }
}

/// A named participating medium.
#[derive(Debug, Clone, PartialEq)]
pub struct MediumDesc {
    /// The name it has in the scene file.
    pub name: String,
    /// Its coefficients and phase function.
    pub medium: Medium,
}

/// A whole scene, validated: finite numbers, positive sizes, indices in range.
#[derive(Clone, PartialEq, Default)]
pub struct SceneDesc {
    /// The camera.
    pub camera: CameraDesc,
    /// Integrator, samples, seed.
    pub render: RenderSettings,
    /// Materials; objects refer to them by index.
    pub materials: Vec<Material>,
    /// Objects.
    pub objects: Vec<ObjectDesc>,
    /// Point lights.
    pub point_lights: Vec<PointLightDesc>,
    /// Spot lights.
    pub spot_lights: Vec<SpotLightDesc>,
    /// Directional lights.
    pub directional_lights: Vec<DirectionalLightDesc>,
    /// Constant radiance of everything a ray that leaves the scene sees (added to the
    /// environment map's, when there is one).
    pub background: Color,
    /// An environment map around the scene: a light that light sampling finds.
    pub environment: Option<EnvironmentDesc>,
    /// Participating media; materials and [`SceneDesc::medium`] refer to them by index.
    pub media: Vec<MediumDesc>,
    /// The medium that fills the space outside every object (the camera is in it), as an
    /// index into [`SceneDesc::media`]; `None` is vacuum.
    pub medium: Option<u32>,
    /// What loading left out or approximated (unsupported glTF extensions of included
    /// models, ...), one line each, for the user to see. Empty for most scenes.
    pub warnings: Vec<String>,
}

/// The derived form, but with `media` and `medium` only when the scene has media and
/// `environment` only when it has one: the render-state hash
/// ([`crate::checkpoint::scene_hash`]) of a scene without them stays what it was before
/// they existed, so its render states still resume.
impl std::fmt::Debug for SceneDesc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("SceneDesc");
        d.field("camera", &self.camera)
            .field("render", &self.render)
            .field("materials", &self.materials)
            .field("objects", &self.objects)
            .field("point_lights", &self.point_lights)
            .field("spot_lights", &self.spot_lights)
            .field("directional_lights", &self.directional_lights)
            .field("background", &self.background);
        if let Some(env) = &self.environment {
            d.field("environment", env);
        }
        if !self.media.is_empty() || self.medium.is_some() {
            d.field("media", &self.media).field("medium", &self.medium);
        }
        d.field("warnings", &self.warnings).finish()
    }
}

impl SceneDesc {
    /// True if some ray can be in a medium: the scene has one, or a material names one.
    pub fn uses_media(&self) -> bool {
        self.medium.is_some() || self.materials.iter().any(|m| m.medium.is_some())
    }

    /// Frees every mesh's arrays, leaving empty meshes: for a render that has built its
    /// [`Scene`](crate::world::Scene) (which holds what it needs of them) and hashed the
    /// description, so that a large model is not held twice while it renders. The
    /// description no longer describes the scene's geometry afterwards.
    pub fn release_meshes(&mut self) {
        for object in &mut self.objects {
            match &mut object.shape {
                ShapeDesc::Mesh(mesh) => *mesh = MeshDesc::default(),
                // The shared mesh goes with its last placement.
                ShapeDesc::Instance(instance) => instance.mesh = Default::default(),
                ShapeDesc::Sphere { .. } => {}
            }
        }
    }
}

impl MeshDesc {
    /// A planar quad with corners in order (two triangles 0-1-2 and 0-2-3).
    pub fn quad(corners: [Vec3; 4]) -> Self {
        MeshDesc {
            positions: corners.to_vec(),
            indices: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        }
    }

    /// Its triangles, in index order, as the geometry the BVH holds.
    pub fn triangles(&self) -> impl Iterator<Item = Triangle> + '_ {
        self.indices.iter().map(|idx| Triangle {
            p: idx.map(|i| glam::Vec3A::from(self.positions[i as usize])),
        })
    }

    /// A single triangle.
    pub fn triangle(corners: [Vec3; 3]) -> Self {
        MeshDesc {
            positions: corners.to_vec(),
            indices: vec![[0, 1, 2]],
            ..Default::default()
        }
    }
}
