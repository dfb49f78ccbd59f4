//! The TOML scene file format: reading, checking and converting a scene file into a
//! [`SceneDesc`]. `docs/scene-format.md` is the reference for the format.
//!
//! Parsing is strict: an unknown key, a value of the wrong type, a missing field, a number
//! that is not finite or out of range, a reference to a material that does not exist or a
//! degenerate shape is an [`Error::Input`] whose [`Diagnostic`] names the file, the 1-based
//! line and column of the offending value and what was expected. No input panics.
//!
//! The document is first parsed into `toml`'s spanned tree; `[[objects]]`, `[materials.*]`
//! and `[[lights]]` entries are dispatched on their `type` and each deserialised (with
//! `deny_unknown_fields`) into the struct of that type, so that error messages list exactly
//! the keys that type takes. Every value that a later check may reject is kept as a
//! [`Spanned`] so the check can point at it.

mod environment;
mod materials;
mod media;
mod objects;
mod shading_maps;
mod tables;
mod values;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use crate::desc::limits::*;
use crate::desc::{
    CameraDesc, IntegratorKind, LightSamplerKind, PathSettings, PhotonFilter, PhotonSettings,
    RenderSettings, SceneDesc, SppmSettings, VcmSettings, VolumeEstimate, WhittedSettings,
};
use crate::files::read_input_file;
use crate::{Color, Diagnostic, Error, Result, Vec3};
use tables::{CameraIn, SettingsIn};
use values::{Int, Num, Rgb, show};

/// Reads and parses the scene file at `path`. An unreadable, non-UTF-8 or empty file is an
/// [`Error::Input`] like any other problem in it.
pub fn load_scene_file(path: &Path) -> Result<SceneDesc> {
    let bytes = read_input_file(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the scene file: {e}")))?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        let at = e.valid_up_to();
        let valid = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        let mut d = Diagnostic::at_offset(
            path,
            valid,
            at,
            "the scene file is not UTF-8 text (TOML files must be UTF-8)",
        );
        d.source_line = None;
        d
    })?;
    parse_scene_str(text, path)
}

/// Parses the text of a scene file. `path` is the file it came from: it names the file in
/// messages, and relative mesh paths are resolved against its parent directory.
pub fn parse_scene_str(text: &str, path: &Path) -> Result<SceneDesc> {
    if text.trim().is_empty() {
        let msg = "the scene file is empty; it needs at least a [camera] table";
        return Err(Diagnostic::whole_file(path, msg).into());
    }
    Parser { file: path, text }.scene()
}

// ---------------------------------------------------------------------------------------
// The parser: checks and conversion.

struct Parser<'a> {
    file: &'a Path,
    text: &'a str,
}

type Span = Range<usize>;

/// A key as written in a TOML path: bare when it can be, quoted otherwise.
fn key_repr(key: &str) -> String {
    let bare = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

/// `prefix` followed by the path serde took, without its last `drop_last` segments.
fn join_path(prefix: &str, path: &serde_path_to_error::Path, drop_last: usize) -> String {
    use serde_path_to_error::Segment;
    let mut s = prefix.to_string();
    let segments: Vec<&Segment> = path
        .iter()
        .filter(|s| !matches!(s, Segment::Map { key } if key.starts_with("$__")))
        .collect();
    for segment in &segments[..segments.len().saturating_sub(drop_last)] {
        match segment {
            Segment::Seq { index } => {
                let _ = write!(s, "[{index}]");
            }
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(&key_repr(key));
            }
            Segment::Unknown => {}
        }
    }
    s
}

fn one_of(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    quoted.join(", ")
}

/// A kind of named table that objects and materials refer to, for the messages about an
/// unknown name.
struct Named {
    /// One of them ("material").
    singular: &'static str,
    /// Several ("materials").
    plural: &'static str,
    /// The table that defines them ("materials").
    table: &'static str,
}

impl Named {
    const MATERIAL: Named = Named {
        singular: "material",
        plural: "materials",
        table: "materials",
    };
    const MEDIUM: Named = Named {
        singular: "medium",
        plural: "media",
        table: "media",
    };
}

impl<'a> Parser<'a> {
    fn error(&self, span: &Span, message: impl Into<String>) -> Error {
        Diagnostic::at_offset(self.file, self.text, span.start, message).into()
    }

    /// The index of the `kind` that `m` names among `names`; otherwise an error at `m`
    /// naming the key (`path` then `suffix`) and the names the file defines.
    fn named_index(
        &self,
        m: &Spanned<String>,
        names: &HashMap<String, usize>,
        path: &str,
        suffix: &str,
        kind: Named,
    ) -> Result<u32> {
        if let Some(&i) = names.get(m.get_ref()) {
            return Ok(u32::try_from(i).unwrap_or(u32::MAX));
        }
        let Named {
            singular,
            plural,
            table,
        } = kind;
        let name = m.get_ref();
        let msg = if names.is_empty() {
            format!(
                "{path}{suffix}: unknown {singular} \"{name}\"; the file defines no {plural} \
                 (add a [{table}.{}] table)",
                key_repr(name)
            )
        } else {
            let mut known: Vec<&str> = names.keys().map(String::as_str).collect();
            known.sort_unstable();
            format!(
                "{path}{suffix}: unknown {singular} \"{name}\"; the file defines {}",
                one_of(&known)
            )
        };
        Err(self.error(&m.span(), msg))
    }

    fn toml_error(&self, e: &toml::de::Error, path: &str) -> Error {
        let mut msg = e.message().trim().to_string();
        let span = e.span().unwrap_or(0..0);
        if msg == "duplicate key" {
            let key = self.text.get(span.clone()).unwrap_or("").trim();
            msg = format!(
                "duplicate key `{key}`: it is already defined above (each key, material name \
                 and table may appear only once)"
            );
        }
        if !path.is_empty() {
            msg = format!("{path}: {msg}");
        }
        self.error(&span, msg)
    }

    /// Deserialises `value`; errors name `prefix` plus the path inside the value.
    fn de<T: DeserializeOwned>(&self, value: Spanned<DeValue<'a>>, prefix: &str) -> Result<T> {
        serde_path_to_error::deserialize(ValueDeserializer::from(value)).map_err(|e| {
            // For an unknown key the path ends in the key itself: name the table it is in.
            let unknown = e.inner().message().starts_with("unknown field");
            let path = join_path(prefix, e.path(), usize::from(unknown));
            self.toml_error(e.inner(), &path)
        })
    }

    fn scene(&self) -> Result<SceneDesc> {
        let root = DeTable::parse(self.text).map_err(|e| self.toml_error(&e, ""))?;
        let root_span = root.span();
        let mut table = root.into_inner();
        let materials = table.remove("materials");
        let objects = table.remove("objects");
        let lights = table.remove("lights");
        let media = table.remove("media");
        let settings: SettingsIn = self.de(Spanned::new(root_span, DeValue::Table(table)), "")?;

        let camera = self.camera(&settings.camera)?;
        let (render, background) = self.render(&settings)?;
        let mut scene = SceneDesc {
            camera,
            render,
            background,
            ..Default::default()
        };
        if let Some(e) = &settings.environment {
            scene.environment = Some(self.environment(e)?);
        }

        // Media first: materials and [render] name them, wherever their tables are.
        let mut medium_names = HashMap::new();
        if let Some(m) = media {
            for (name, value) in self.named_tables(m, "media")? {
                if name.get_ref().is_empty() {
                    return Err(self.error(&name.span(), "a medium name must not be empty"));
                }
                let medium = self.medium(name.get_ref(), value)?;
                medium_names.insert(name.into_inner(), scene.media.len());
                scene.media.push(medium);
            }
        }
        if let Some(m) = &settings.render.medium {
            scene.medium = Some(self.medium_index(m, &medium_names, "render.medium")?);
        }
        let mut names = HashMap::new();
        if let Some(m) = materials {
            for (name, value) in self.named_tables(m, "materials")? {
                if name.get_ref().is_empty() {
                    return Err(self.error(&name.span(), "a material name must not be empty"));
                }
                let material = self.material(name.get_ref(), value, &medium_names)?;
                names.insert(name.into_inner(), scene.materials.len());
                scene.materials.push(material);
            }
        }
        if let Some(o) = objects {
            for (i, value) in self.array_of_tables(o, "objects")?.into_iter().enumerate() {
                self.object(i, value, &names, &mut scene)?;
            }
        }
        if let Some(l) = lights {
            for (i, value) in self.array_of_tables(l, "lights")?.into_iter().enumerate() {
                scene.point_lights.push(self.light(i, value)?);
            }
        }
        Ok(scene)
    }

    // --- top-level shapes -------------------------------------------------------------

    /// The entries of `[materials.NAME]` tables, in file order.
    #[allow(clippy::type_complexity)]
    fn named_tables(
        &self,
        value: Spanned<DeValue<'a>>,
        what: &str,
    ) -> Result<Vec<(Spanned<String>, Spanned<DeValue<'a>>)>> {
        let span = value.span();
        let DeValue::Table(table) = value.into_inner() else {
            let msg = format!("`{what}` must be a table of named tables: [{what}.NAME]");
            return Err(self.error(&span, msg));
        };
        let mut entries: Vec<_> = table
            .into_iter()
            .map(|(k, v)| (Spanned::new(k.span(), k.into_inner().into_owned()), v))
            .collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        Ok(entries)
    }

    fn array_of_tables(
        &self,
        value: Spanned<DeValue<'a>>,
        what: &str,
    ) -> Result<Vec<Spanned<DeValue<'a>>>> {
        let span = value.span();
        let DeValue::Array(items) = value.into_inner() else {
            let msg = format!("`{what}` must be an array of tables: write each as [[{what}]]");
            return Err(self.error(&span, msg));
        };
        Ok(items.into_iter().collect())
    }

    /// The `type` of a material, object or light table, checked against `types`.
    fn type_of(&self, value: &Spanned<DeValue<'a>>, path: &str, types: &[&str]) -> Result<String> {
        let DeValue::Table(table) = value.get_ref() else {
            let msg = format!(
                "{path} must be a table, found {}",
                value.get_ref().type_str()
            );
            return Err(self.error(&value.span(), msg));
        };
        let Some(ty) = table.get("type") else {
            let msg = format!(
                "{path} has no `type`; expected type = one of {}",
                one_of(types)
            );
            return Err(self.error(&value.span(), msg));
        };
        match ty.get_ref().as_str() {
            Some(t) if types.contains(&t) => Ok(t.to_string()),
            Some(t) => {
                let msg = format!(
                    "{path}.type: unknown type \"{t}\"; expected one of {}",
                    one_of(types)
                );
                Err(self.error(&ty.span(), msg))
            }
            None => {
                let msg = format!(
                    "{path}.type: expected a string, one of {}; found {}",
                    one_of(types),
                    ty.get_ref().type_str()
                );
                Err(self.error(&ty.span(), msg))
            }
        }
    }

    // --- checks -------------------------------------------------------------------------

    fn int(&self, v: &Spanned<Int>, path: &str, lo: i128, hi: i128) -> Result<i128> {
        let n = v.get_ref().0;
        if n < lo || n > hi {
            let msg = if hi == i128::from(u32::MAX) && n > hi {
                format!("{path} must be at most {hi}, found {n}")
            } else {
                format!("{path} must be a whole number from {lo} to {hi}, found {n}")
            };
            return Err(self.error(&v.span(), msg));
        }
        Ok(n)
    }

    fn u32(&self, v: &Spanned<Int>, path: &str, lo: u32, hi: u32) -> Result<u32> {
        let n = self.int(v, path, lo.into(), hi.into())?;
        Ok(u32::try_from(n).unwrap_or(hi))
    }

    /// A colour with every channel in [0, 1].
    fn unit_color(&self, c: &Spanned<Rgb>, path: &str) -> Result<Color> {
        let v = c.get_ref().0;
        if let Some(i) = v.iter().position(|x| !(0.0..=1.0).contains(x)) {
            let msg = format!(
                "{path} must be in [0, 1] per channel (a surface cannot reflect more light than \
                 it receives); channel {} is {}",
                ["red", "green", "blue"][i],
                v[i]
            );
            return Err(self.error(&c.span(), msg));
        }
        Ok(c.get_ref().color())
    }

    /// A colour with no negative channel.
    fn nonneg_color(&self, c: &Spanned<Rgb>, path: &str) -> Result<Color> {
        let v = c.get_ref().0;
        if let Some(i) = v.iter().position(|x| *x < 0.0) {
            let msg = format!(
                "{path} must not be negative; channel {} is {}",
                ["red", "green", "blue"][i],
                v[i]
            );
            return Err(self.error(&c.span(), msg));
        }
        Ok(c.get_ref().color())
    }

    fn exponent(&self, e: &Spanned<Num>, path: &str) -> Result<f32> {
        let n = e.get_ref().0;
        if n < 0.0 {
            let msg = format!("{path}.exponent (Phong exponent) must be >= 0, found {n}");
            return Err(self.error(&e.span(), msg));
        }
        Ok(n)
    }

    // --- camera and render settings ---------------------------------------------------

    fn camera(&self, c: &CameraIn) -> Result<CameraDesc> {
        let eye = c.eye.get_ref().vec3();
        let look_at = c.look_at.get_ref().vec3();
        let Some(dir) = (look_at - eye).try_normalize() else {
            let msg = format!(
                "camera.look_at must differ from camera.eye (both are {})",
                show(eye.into())
            );
            return Err(self.error(&c.look_at.span(), msg));
        };
        let up = c.up.as_ref().map_or(Vec3::Y, |u| u.get_ref().vec3());
        let up_span = c.up.as_ref().map_or(c.look_at.span(), |u| u.span());
        let Some(up_n) = up.try_normalize() else {
            return Err(self.error(&up_span, "camera.up must not be the zero vector"));
        };
        if dir.cross(up_n).length() < 1e-4 {
            let msg = if c.up.is_some() {
                "camera.up is parallel to the view direction (look_at - eye); give an up \
                 direction that is not"
                    .to_string()
            } else {
                "the camera looks straight up or down, so the default up = [0, 1, 0] is parallel \
                 to the view direction; give camera.up"
                    .to_string()
            };
            return Err(self.error(&up_span, msg));
        }
        let fov = c.fov.get_ref().0;
        if !(fov > 0.0 && fov < 180.0) {
            let msg = format!(
                "camera.fov (horizontal, in degrees) must be between 0 and 180, exclusive; found {fov}"
            );
            return Err(self.error(&c.fov.span(), msg));
        }
        let width = self.u32(&c.width, "camera.width", 1, MAX_IMAGE_SIDE)?;
        let height = self.u32(&c.height, "camera.height", 1, MAX_IMAGE_SIDE)?;
        if u64::from(width) * u64::from(height) > MAX_PIXELS {
            let msg = format!(
                "the image of {width} x {height} pixels is too large (at most {MAX_PIXELS} pixels)"
            );
            return Err(self.error(&c.height.span(), msg));
        }
        let aperture = match &c.aperture {
            Some(a) if a.get_ref().0 < 0.0 => {
                let msg = format!(
                    "camera.aperture (lens radius) must be >= 0, found {}",
                    a.get_ref().0
                );
                return Err(self.error(&a.span(), msg));
            }
            Some(a) => a.get_ref().0,
            None => 0.0,
        };
        let focus_distance = match &c.focus_distance {
            Some(f) if f.get_ref().0 <= 0.0 => {
                let msg = format!("camera.focus_distance must be > 0, found {}", f.get_ref().0);
                return Err(self.error(&f.span(), msg));
            }
            Some(f) => Some(f.get_ref().0),
            None => None,
        };
        Ok(CameraDesc {
            eye,
            look_at,
            up,
            fov_x_degrees: fov,
            width,
            height,
            aperture_radius: aperture,
            focus_distance,
        })
    }

    fn render(&self, s: &SettingsIn) -> Result<(RenderSettings, Color)> {
        let r = &s.render;
        let mut out = RenderSettings::default();
        if let Some(name) = &r.integrator {
            out.integrator = IntegratorKind::from_name(name.get_ref()).ok_or_else(|| {
                let msg = format!(
                    "render.integrator: unknown integrator \"{}\"; expected one of {}",
                    name.get_ref(),
                    one_of(&IntegratorKind::NAMES)
                );
                self.error(&name.span(), msg)
            })?;
        }
        if let Some(name) = &r.light_sampler {
            out.light_sampler = LightSamplerKind::from_name(name.get_ref()).ok_or_else(|| {
                let msg = format!(
                    "render.light_sampler: unknown light sampler \"{}\"; expected one of {}",
                    name.get_ref(),
                    one_of(&LightSamplerKind::NAMES)
                );
                self.error(&name.span(), msg)
            })?;
        }
        if let Some(spp) = &r.spp {
            out.spp = self.u32(spp, "render.spp", 1, u32::MAX)?;
        }
        if let Some(seed) = &r.seed {
            out.seed = u64::try_from(self.int(seed, "render.seed", 0, u64::MAX.into())?)
                .unwrap_or_default();
        }
        let background = match &r.background {
            Some(b) => self.nonneg_color(b, "render.background")?,
            None => Color::ZERO,
        };
        if let Some(d) = &s.whitted.max_depth {
            out.whitted = WhittedSettings {
                max_depth: self.u32(d, "whitted.max_depth", 0, MAX_WHITTED_DEPTH)?,
            };
        }
        let p = &s.path;
        let mut path = PathSettings::default();
        if let Some(d) = &p.max_depth {
            path.max_depth = Some(self.u32(d, "path.max_depth", 0, u32::MAX)?);
        }
        if let Some(d) = &p.rr_start {
            path.rr_start = self.u32(d, "path.rr_start", 0, u32::MAX)?;
        }
        if let Some(d) = &p.shadow_rays {
            path.shadow_rays = self.u32(d, "path.shadow_rays", 1, MAX_SHADOW_RAYS)?;
        }
        out.path = path;
        out.photon = self.photon(&s.photon)?;
        out.sppm = self.sppm(&s.sppm)?;
        out.vcm = self.vcm(&s.vcm)?;
        Ok((out, background))
    }

    fn vcm(&self, p: &tables::VcmIn) -> Result<VcmSettings> {
        let mut out = VcmSettings::default();
        if let Some(d) = &p.max_depth {
            out.max_depth = Some(self.u32(d, "vcm.max_depth", 0, u32::MAX)?);
        }
        if let Some(d) = &p.rr_start {
            out.rr_start = self.u32(d, "vcm.rr_start", 0, u32::MAX)?;
        }
        if let Some(r) = &p.initial_radius {
            let v = r.get_ref().0;
            if !(v > 0.0 && v.is_finite()) {
                let msg = format!("vcm.initial_radius must be a finite number > 0, found {v}");
                return Err(self.error(&r.span(), msg));
            }
            out.initial_radius = Some(v);
        }
        if let Some(a) = &p.alpha {
            let v = a.get_ref().0;
            if !(v > 0.0 && v < 1.0) {
                let msg = format!("vcm.alpha must be > 0 and < 1, found {v}");
                return Err(self.error(&a.span(), msg));
            }
            out.alpha = v;
        }
        Ok(out)
    }

    fn sppm(&self, p: &tables::SppmIn) -> Result<SppmSettings> {
        let mut out = SppmSettings::default();
        if let Some(n) = &p.photons_per_pass {
            out.photons_per_pass = Some(self.u32(n, "sppm.photons_per_pass", 1, MAX_PHOTONS)?);
        }
        if let Some(r) = &p.initial_radius {
            let v = r.get_ref().0;
            if !(v > 0.0 && v.is_finite()) {
                let msg = format!("sppm.initial_radius must be a finite number > 0, found {v}");
                return Err(self.error(&r.span(), msg));
            }
            out.initial_radius = Some(v);
        }
        if let Some(a) = &p.alpha {
            let v = a.get_ref().0;
            if !(v > 0.0 && v < 1.0) {
                let msg = format!("sppm.alpha must be > 0 and < 1, found {v}");
                return Err(self.error(&a.span(), msg));
            }
            out.alpha = v;
        }
        if let Some(d) = &p.max_depth {
            out.max_depth = self.u32(d, "sppm.max_depth", 0, MAX_PHOTON_DEPTH)?;
        }
        Ok(out)
    }

    fn photon(&self, p: &tables::PhotonIn) -> Result<PhotonSettings> {
        let mut out = PhotonSettings::default();
        if let Some(n) = &p.global_photons {
            out.global_photons = self.u32(n, "photon.global_photons", 0, MAX_PHOTONS)?;
        }
        if let Some(n) = &p.caustic_photons {
            out.caustic_photons = self.u32(n, "photon.caustic_photons", 0, MAX_PHOTONS)?;
        }
        if let Some(k) = &p.global_k {
            out.global_k = self.u32(k, "photon.global_k", 1, MAX_PHOTON_K)?;
        }
        if let Some(k) = &p.caustic_k {
            out.caustic_k = self.u32(k, "photon.caustic_k", 1, MAX_PHOTON_K)?;
        }
        for (r, name, slot) in [
            (
                &p.global_radius,
                "photon.global_radius",
                &mut out.global_radius,
            ),
            (
                &p.caustic_radius,
                "photon.caustic_radius",
                &mut out.caustic_radius,
            ),
            (
                &p.volume_radius,
                "photon.volume_radius",
                &mut out.volume.radius,
            ),
            (&p.volume_step, "photon.volume_step", &mut out.volume.step),
        ] {
            if let Some(r) = r {
                let v = r.get_ref().0;
                if v <= 0.0 {
                    let msg = format!("{name} must be > 0, found {v}");
                    return Err(self.error(&r.span(), msg));
                }
                *slot = Some(v);
            }
        }
        if let Some(n) = &p.gather_rays {
            out.gather_rays = self.u32(n, "photon.gather_rays", 0, MAX_GATHER_RAYS)?;
        }
        if let Some(name) = &p.filter {
            out.filter = PhotonFilter::from_name(name.get_ref()).ok_or_else(|| {
                let msg = format!(
                    "photon.filter: unknown filter \"{}\"; expected one of {}",
                    name.get_ref(),
                    one_of(&PhotonFilter::NAMES)
                );
                self.error(&name.span(), msg)
            })?;
        }
        if let Some(n) = &p.shadow_rays {
            out.shadow_rays = self.u32(n, "photon.shadow_rays", 1, MAX_SHADOW_RAYS)?;
        }
        if let Some(b) = p.shadow_photons {
            out.shadow_photons = b;
        }
        if let Some(d) = &p.max_depth {
            out.max_depth = self.u32(d, "photon.max_depth", 0, MAX_PHOTON_DEPTH)?;
        }
        if let Some(name) = &p.volume_estimate {
            out.volume.estimate = VolumeEstimate::from_name(name.get_ref()).ok_or_else(|| {
                let msg = format!(
                    "photon.volume_estimate: unknown estimate \"{}\"; expected one of {}",
                    name.get_ref(),
                    one_of(&VolumeEstimate::NAMES)
                );
                self.error(&name.span(), msg)
            })?;
        }
        if let Some(k) = &p.volume_k {
            out.volume.k = self.u32(k, "photon.volume_k", 1, MAX_PHOTON_K)?;
        }
        Ok(out)
    }
}
