//! pbrt-v4 scene files (`.pbrt`) read into a whole [`SceneDesc`]: camera, film, sampler
//! and integrator, shapes with their materials, area lights and media, the light sources,
//! named materials, textures and media, object instances (flattened), and included files.
//!
//! The text is split into located tokens ([`tokens`]), read directive by directive
//! ([`parser`]) with their parameter lists ([`params`], which warns about every parameter
//! caustic does not read). The graphics state (transformation, material, area light,
//! media, reverse orientation) is kept here, as pbrt-v4's `BasicSceneBuilder` keeps it.
//! The mapping of materials lives in [`materials`], of shapes in [`shapes`], of lights in
//! [`lights`], of the camera and settings in [`settings`]. What cannot be mapped exactly is
//! a warning in [`SceneDesc::warnings`] naming the directive and its file:line:column;
//! what is malformed is an [`crate::Error::Input`] located the same way. `docs/import.md`
//! has the tables.

pub mod color;
pub mod lights;
pub mod materials;
pub mod octahedral;
pub mod params;
pub mod parser;
pub mod settings;
pub mod shapes;
pub mod textures;
pub mod tokens;

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use glam::Mat4;

use crate::desc::limits::MAX_SIGMA;
use crate::desc::{
    InstanceDesc, IntegratorKind, MediumDesc, MeshDesc, ObjectDesc, SceneDesc, ShapeDesc,
};
use crate::material::Material;
use crate::medium::{Homogeneous, Medium};
use crate::{Color, Result, Vec3};
use lights::AreaLight;
use materials::Mapped;
use params::{Params, Reader};
use parser::Parser;
use tokens::Loc;

/// Shapes that `ObjectInstance` places as instances of one mesh (others, spheres, are
/// copied into the scene).
const INSTANCED_SHAPES: [&str; 4] = ["trianglemesh", "plymesh", "bilinearmesh", "disk"];

/// The most triangles instancing may flatten into the scene (2^28: some 20 GiB of
/// caustic's meshes): a few lines of `ObjectInstance` could otherwise ask for any number.
pub const MAX_INSTANCED_TRIANGLES: u64 = 1 << 28;

/// True if `path` names a pbrt scene file (extension `.pbrt`, any case).
pub fn is_pbrt_file(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("pbrt"))
}

/// Reads the pbrt-v4 scene at `path` (and the files it includes and names).
pub fn load_pbrt_scene(path: &Path) -> Result<SceneDesc> {
    let parser = Parser::open(path)?;
    let mut b = Builder::new(parser);
    b.run()?;
    b.finish()
}

/// Which material a shape gets.
#[derive(Debug, Clone, PartialEq)]
enum MaterialRef {
    /// One of [`Builder::anonymous`] (a `Material` directive).
    Anonymous(usize),
    /// A `NamedMaterial`, resolved when a shape uses it (pbrt-v4 resolves names at the end).
    Named(String, Loc),
}

/// pbrt-v4's graphics state: what `AttributeBegin` saves and `AttributeEnd` restores.
#[derive(Debug, Clone)]
struct State {
    ctm: Mat4,
    reverse: bool,
    material: MaterialRef,
    area: Option<AreaLight>,
    inside: Option<String>,
    outside: Option<String>,
}

/// A shape as written, kept for instancing.
#[derive(Debug, Clone)]
struct ShapeCall {
    ty: String,
    params: Params,
    state: State,
}

/// A saved state and what saved it.
enum Saved {
    Attribute(State),
    Transform(Mat4),
}

struct Builder {
    p: Parser,
    warnings: Vec<String>,
    scene: SceneDesc,
    state: State,
    stack: Vec<(Saved, Loc)>,
    named_coords: HashMap<String, Mat4>,
    /// `Material` directives: a name for messages (`type@file:line:column`) and the mapping.
    anonymous: Vec<(String, Mapped)>,
    named: materials::Named,
    textures: textures::Textures,
    /// Media by name: their index in the scene, `None` for types caustic cannot read.
    media: HashMap<String, Option<u32>>,
    /// Scene material by (material, inside medium, outside medium), for shapes without
    /// emission.
    material_cache: HashMap<(String, Option<u32>, Option<u32>), u32>,
    /// The object being defined (`ObjectBegin`), and every object defined.
    object: Option<(String, Vec<ShapeCall>, Loc)>,
    objects: HashMap<String, Vec<ShapeCall>>,
    instanced_triangles: u64,
    /// Meshes of objects' shapes, read once in object space (see [`Importer::instanced`]):
    /// by object, shape, and whether the placement mirrors in caustic's and in pbrt's
    /// world; `None` for a shape that maps to nothing.
    shared_meshes: HashMap<(String, usize, bool, bool), Option<Arc<MeshDesc>>>,
    /// Options before `WorldBegin`.
    camera: Option<(String, Params, Mat4)>,
    film: (u32, u32),
    world: Option<Mat4>,
    camera_medium: Option<String>,
    /// `ActiveTransform EndTime`: transforms apply to the end of the shutter only, which
    /// caustic (no motion blur) ignores.
    end_time_only: bool,
}

impl Builder {
    fn new(p: Parser) -> Builder {
        let mut scene = SceneDesc::default();
        scene.render.integrator = IntegratorKind::Path;
        scene.render.spp = 16;
        scene.render.path.max_depth = Some(5);
        Builder {
            p,
            warnings: Vec::new(),
            scene,
            state: State {
                ctm: Mat4::IDENTITY,
                reverse: false,
                material: MaterialRef::Anonymous(0),
                area: None,
                inside: None,
                outside: None,
            },
            stack: Vec::new(),
            named_coords: HashMap::new(),
            anonymous: vec![("default".to_string(), materials::default_material())],
            named: HashMap::new(),
            textures: HashMap::new(),
            media: HashMap::new(),
            material_cache: HashMap::new(),
            object: None,
            objects: HashMap::new(),
            instanced_triangles: 0,
            shared_meshes: HashMap::new(),
            camera: None,
            film: (1280, 720),
            world: None,
            camera_medium: None,
            end_time_only: false,
        }
    }

    fn reader(&mut self) -> Reader<'_> {
        Reader {
            sources: &self.p.sources,
            warnings: &mut self.warnings,
        }
    }

    fn warn(&mut self, loc: Loc, msg: impl AsRef<str>) {
        self.reader().warn(loc, msg);
    }

    fn error(&self, loc: Loc, msg: impl Into<String>) -> crate::Error {
        self.p.sources.error(loc, msg)
    }

    fn transform(&mut self, m: Mat4, loc: Loc) -> Result<()> {
        if !m.is_finite() {
            return Err(self.error(loc, "the transformation is not finite"));
        }
        if self.end_time_only {
            return Ok(());
        }
        self.state.ctm *= m;
        if !self.state.ctm.is_finite() {
            return Err(self.error(loc, "the transformation overflows"));
        }
        Ok(())
    }

    fn nums3(&mut self, what: &str) -> Result<Vec3> {
        let v = self.p.numbers(3, what)?;
        Ok(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32))
    }

    fn in_world(&self, name: &str, loc: Loc) -> Result<()> {
        if self.world.is_none() {
            return Err(self.error(loc, format!("{name} is only allowed after WorldBegin")));
        }
        Ok(())
    }

    fn before_world(&self, name: &str, loc: Loc) -> Result<()> {
        if self.world.is_some() && name == "WorldBegin" {
            return Err(self.error(loc, "WorldBegin is given twice"));
        }
        if self.world.is_some() {
            return Err(self.error(loc, format!("{name} is only allowed before WorldBegin")));
        }
        Ok(())
    }

    fn run(&mut self) -> Result<()> {
        while let Some((name, loc)) = self.p.directive()? {
            self.directive(&name, loc)?;
        }
        if let Some((_, _, loc)) = &self.object {
            let loc = *loc;
            return Err(self.error(loc, "this ObjectBegin has no ObjectEnd"));
        }
        if let Some((_, loc)) = self.stack.last() {
            let loc = *loc;
            return Err(self.error(
                loc,
                "this AttributeBegin (or TransformBegin) has no matching end",
            ));
        }
        Ok(())
    }

    fn directive(&mut self, name: &str, loc: Loc) -> Result<()> {
        match name {
            "Identity" => {
                self.state.ctm = if self.end_time_only {
                    self.state.ctm
                } else {
                    Mat4::IDENTITY
                }
            }
            "Translate" => {
                let v = self.nums3("Translate's dx dy dz")?;
                self.transform(Mat4::from_translation(v), loc)?;
            }
            "Scale" => {
                let v = self.nums3("Scale's sx sy sz")?;
                self.transform(Mat4::from_scale(v), loc)?;
            }
            "Rotate" => {
                let v = self.p.numbers(4, "Rotate's angle x y z")?;
                let axis = Vec3::new(v[1] as f32, v[2] as f32, v[3] as f32);
                let Some(axis) = axis.try_normalize() else {
                    return Err(self.error(loc, "Rotate needs a non-zero axis"));
                };
                self.transform(Mat4::from_axis_angle(axis, (v[0] as f32).to_radians()), loc)?;
            }
            "LookAt" => {
                let v = self.p.numbers(9, "LookAt's eye, look and up points")?;
                let f = |i: usize| Vec3::new(v[i] as f32, v[i + 1] as f32, v[i + 2] as f32);
                let (eye, look, up) = (f(0), f(3), f(6));
                let m = look_at(eye, look, up).ok_or_else(|| {
                    self.error(loc, "LookAt: the eye and look points coincide, or up is parallel to the view direction")
                })?;
                self.transform(m, loc)?;
            }
            "Transform" | "ConcatTransform" => {
                let v = self.p.numbers(16, &format!("{name}'s 16 numbers"))?;
                let a: Vec<f32> = v.iter().map(|x| *x as f32).collect();
                // pbrt-v4 reads the 16 numbers as the columns of the matrix.
                let m = Mat4::from_cols_slice(&a);
                if name == "Transform" {
                    if !m.is_finite() {
                        return Err(self.error(loc, "the transformation is not finite"));
                    }
                    if !self.end_time_only {
                        self.state.ctm = m;
                    }
                } else {
                    self.transform(m, loc)?;
                }
            }
            "CoordinateSystem" => {
                let (n, _) = self.p.string("a coordinate system's name")?;
                self.named_coords.insert(n, self.state.ctm);
            }
            "CoordSysTransform" => {
                let (n, nloc) = self.p.string("a coordinate system's name")?;
                match self.named_coords.get(&n) {
                    Some(m) => self.state.ctm = *m,
                    None => self.warn(nloc, format!("no coordinate system named \"{n}\"; ignored")),
                }
            }
            "ActiveTransform" => {
                let (w, wloc) = self.p.word("StartTime, EndTime or All")?;
                match w.as_str() {
                    "StartTime" | "All" => self.end_time_only = false,
                    "EndTime" => {
                        self.warn(
                            wloc,
                            "motion blur is not supported: transforms for the end time are ignored",
                        );
                        self.end_time_only = true;
                    }
                    other => {
                        return Err(self.error(
                            wloc,
                            format!("expected StartTime, EndTime or All, found `{other}`"),
                        ));
                    }
                }
            }
            "TransformTimes" => {
                self.p.numbers(2, "TransformTimes' start and end")?;
            }
            "ReverseOrientation" => self.state.reverse = !self.state.reverse,
            "AttributeBegin" => self.push(Saved::Attribute(self.state.clone()), loc)?,
            "TransformBegin" => {
                self.warn(
                    loc,
                    "TransformBegin is pbrt-v3's; read as saving the transformation",
                );
                self.push(Saved::Transform(self.state.ctm), loc)?;
            }
            "AttributeEnd" | "TransformEnd" => match self.stack.pop() {
                Some((Saved::Attribute(s), _)) if name == "AttributeEnd" => self.state = s,
                Some((Saved::Transform(m), _)) if name == "TransformEnd" => self.state.ctm = m,
                Some((_, open)) => {
                    let msg = format!(
                        "{name} does not match the {} at {}",
                        if name == "AttributeEnd" {
                            "TransformBegin"
                        } else {
                            "AttributeBegin"
                        },
                        self.p.sources.at(open)
                    );
                    return Err(self.error(loc, msg));
                }
                None => return Err(self.error(loc, format!("{name} without a matching begin"))),
            },
            "Attribute" => {
                let (target, _) = self
                    .p
                    .string("the attribute's target (shape, light, material, medium or texture)")?;
                let params = self.p.params(loc)?;
                self.warn(
                    loc,
                    format!(
                        "Attribute \"{target}\" (default parameters) is not supported; ignored"
                    ),
                );
                drop(params);
            }
            "Option" => {
                let params = self.p.params(loc)?;
                for p in &params.list {
                    let msg = format!("the option \"{}\" is not supported; ignored", p.name);
                    self.warn(p.loc, msg);
                }
            }
            "ColorSpace" => {
                let (n, nloc) = self.p.string("a colour space's name")?;
                if n != "srgb" {
                    self.warn(nloc, format!("the colour space \"{n}\" is not supported: values are read as linear sRGB"));
                }
            }
            "Camera" => {
                self.before_world(name, loc)?;
                let (ty, _) = self.p.string("the camera type (\"perspective\")")?;
                let params = self.p.params(loc)?;
                // pbrt-v4: the camera's medium is the outside medium in effect here, and
                // "camera" names the camera's coordinate system.
                self.camera_medium = self.state.outside.clone();
                self.named_coords
                    .insert("camera".into(), self.state.ctm.inverse());
                self.camera = Some((ty, params, self.state.ctm));
            }
            "Film" | "Sampler" | "Integrator" | "PixelFilter" | "Accelerator" => {
                self.before_world(name, loc)?;
                let (ty, _) = self.p.string(&format!("the {name}'s type"))?;
                let params = self.p.params(loc)?;
                let mut r = Reader {
                    sources: &self.p.sources,
                    warnings: &mut self.warnings,
                };
                match name {
                    "Film" => self.film = settings::film(&mut r, &ty, &params)?,
                    "Sampler" => settings::sampler(&mut r, &ty, &params, &mut self.scene.render)?,
                    "Integrator" => {
                        settings::integrator(&mut r, &ty, &params, &mut self.scene.render)?
                    }
                    "PixelFilter" => {
                        if ty != "box" {
                            r.warn(loc, format!("the pixel filter \"{ty}\" is read as caustic's one-pixel box filter"));
                        }
                        params.ignore("xradius");
                        params.ignore("yradius");
                        params.finish(&mut r, "PixelFilter");
                    }
                    _ => {}
                }
            }
            "WorldBegin" => {
                self.before_world(name, loc)?;
                self.world_begin()?;
            }
            "WorldEnd" => {
                self.warn(loc, "WorldEnd is pbrt-v3's; ignored");
            }
            "Include" | "Import" => {
                let (file, floc) = self.p.string("a file name")?;
                self.p.include(&file, floc)?;
            }
            "MakeNamedMedium" => {
                let (n, _) = self.p.string("the medium's name")?;
                let params = self.p.params(loc)?;
                self.make_medium(n, &params)?;
            }
            "MediumInterface" => {
                let (inside, _) = self.p.string("the inside medium's name")?;
                let outside = self
                    .p
                    .optional_string()
                    .map_or_else(|| inside.clone(), |s| s.0);
                let name = |s: String| (!s.is_empty()).then_some(s);
                self.state.inside = name(inside);
                self.state.outside = name(outside);
            }
            "Texture" => {
                let (n, _) = self.p.string("the texture's name")?;
                let (kind, kloc) = self
                    .p
                    .string("the texture's type (\"spectrum\" or \"float\")")?;
                if !matches!(kind.as_str(), "spectrum" | "float" | "color" | "rgb") {
                    return Err(self.error(
                        kloc,
                        format!(
                            "expected the texture type \"spectrum\" or \"float\", found \"{kind}\""
                        ),
                    ));
                }
                let (class, _) = self.p.string("the texture's class (\"imagemap\", ...)")?;
                let params = self.p.params(loc)?;
                let dir = self.p.dir.clone();
                let mut r = Reader {
                    sources: &self.p.sources,
                    warnings: &mut self.warnings,
                };
                let tex = textures::map_texture(&mut r, &class, &params, &dir, &self.textures)?;
                self.textures.insert(n, tex);
            }
            "Material" => {
                let (ty, _) = self.p.string("the material's type")?;
                let params = self.p.params(loc)?;
                let m = self.map_material(&ty, &params)?;
                let name = format!("{ty}@{}", self.p.sources.at(loc));
                self.anonymous.push((name, m));
                self.state.material = MaterialRef::Anonymous(self.anonymous.len() - 1);
            }
            "MakeNamedMaterial" => {
                let (n, _) = self.p.string("the material's name")?;
                let params = self.p.params(loc)?;
                let ty = params.string(&self.reader(), "type")?.map(str::to_string);
                let Some(ty) = ty else {
                    return Err(self.error(
                        loc,
                        format!("MakeNamedMaterial \"{n}\" needs a \"string type\""),
                    ));
                };
                let m = self.map_material(&ty, &params)?;
                self.named.insert(n, m);
            }
            "NamedMaterial" => {
                let (n, nloc) = self.p.string("the material's name")?;
                self.state.material = MaterialRef::Named(n, nloc);
            }
            "AreaLightSource" => {
                let (ty, _) = self.p.string("the area light's type (\"diffuse\")")?;
                let params = self.p.params(loc)?;
                let mut r = self.reader();
                self.state.area = lights::area_light(&mut r, &ty, &params)?;
            }
            "LightSource" => {
                self.in_world(name, loc)?;
                let (ty, _) = self.p.string("the light's type")?;
                let params = self.p.params(loc)?;
                let to_world = self.world.unwrap_or(Mat4::IDENTITY) * self.state.ctm;
                let dir = self.p.dir.clone();
                let mut r = Reader {
                    sources: &self.p.sources,
                    warnings: &mut self.warnings,
                };
                lights::light_source(&mut r, &ty, &params, to_world, &dir, &mut self.scene)?;
            }
            "Shape" => {
                self.in_world(name, loc)?;
                let (ty, _) = self.p.string("the shape's type")?;
                let params = self.p.params(loc)?;
                let call = ShapeCall {
                    ty,
                    params,
                    state: self.state.clone(),
                };
                match &mut self.object {
                    Some((_, shapes, _)) => shapes.push(call),
                    None => {
                        self.emit(&call, Mat4::IDENTITY, None)?;
                    }
                }
            }
            "ObjectBegin" => {
                self.in_world(name, loc)?;
                let (n, _) = self.p.string("the object's name")?;
                if let Some((_, _, open)) = &self.object {
                    let msg = format!(
                        "ObjectBegin inside the object begun at {}",
                        self.p.sources.at(*open)
                    );
                    return Err(self.error(loc, msg));
                }
                self.push(Saved::Attribute(self.state.clone()), loc)?;
                self.object = Some((n, Vec::new(), loc));
            }
            "ObjectEnd" => {
                let Some((n, shapes, _)) = self.object.take() else {
                    return Err(self.error(loc, "ObjectEnd without ObjectBegin"));
                };
                match self.stack.pop() {
                    Some((Saved::Attribute(s), _)) => self.state = s,
                    _ => {
                        return Err(self
                            .error(loc, "ObjectEnd does not match its ObjectBegin's attributes"));
                    }
                }
                self.objects.insert(n, shapes);
            }
            "ObjectInstance" => {
                self.in_world(name, loc)?;
                let (n, nloc) = self.p.string("the object's name")?;
                if self.object.is_some() {
                    return Err(self.error(
                        loc,
                        "ObjectInstance inside ObjectBegin (instances do not nest)",
                    ));
                }
                let Some(shapes) = self.objects.get(&n).cloned() else {
                    return Err(self.error(
                        nloc,
                        format!("no object named \"{n}\" is defined before this"),
                    ));
                };
                let ctm = self.state.ctm;
                for (k, call) in shapes.iter().enumerate() {
                    let triangles = self.emit(call, ctm, Some((&n, k)))?;
                    self.instanced_triangles += triangles;
                    if self.instanced_triangles > MAX_INSTANCED_TRIANGLES {
                        return Err(self.error(
                            loc,
                            format!("instances flatten into more than {MAX_INSTANCED_TRIANGLES} triangles"),
                        ));
                    }
                }
            }
            "MakeNamedCamera" | "CameraMedium" => {
                return Err(self.error(loc, format!("unknown directive `{name}`")));
            }
            other => {
                let msg = format!(
                    "unknown directive `{other}`: expected one of pbrt-v4's (Shape, Material, \
                     LightSource, LookAt, AttributeBegin, WorldBegin, ...)"
                );
                return Err(self.error(loc, msg));
            }
        }
        Ok(())
    }

    fn push(&mut self, saved: Saved, loc: Loc) -> Result<()> {
        // Bounded by the file's length; a limit keeps a hostile file's state stack small.
        if self.stack.len() >= 1 << 16 {
            return Err(self.error(loc, "attributes nest deeper than 65536 levels"));
        }
        self.stack.push((saved, loc));
        Ok(())
    }

    fn map_material(&mut self, ty: &str, params: &Params) -> Result<Mapped> {
        let dir = self.p.dir.clone();
        let mut r = Reader {
            sources: &self.p.sources,
            warnings: &mut self.warnings,
        };
        materials::map_material(&mut r, ty, params, &self.textures, &self.named, &dir)
    }

    fn world_begin(&mut self) -> Result<()> {
        let (w, h) = self.film;
        let (ty, params, ctm) = match self.camera.take() {
            Some(c) => c,
            None => ("perspective".to_string(), Params::default(), Mat4::IDENTITY),
        };
        let mut r = self.reader();
        let setup = settings::camera(&mut r, &ty, &params, ctm, w, h)?;
        self.scene.camera = setup.camera;
        self.world = Some(setup.world);
        self.state.ctm = Mat4::IDENTITY;
        self.named_coords.insert("world".into(), Mat4::IDENTITY);
        Ok(())
    }

    fn make_medium(&mut self, name: String, params: &Params) -> Result<()> {
        let mut r = Reader {
            sources: &self.p.sources,
            warnings: &mut self.warnings,
        };
        let ty = params.string(&r, "type")?.unwrap_or("");
        if ty != "homogeneous" {
            let msg = format!("the medium type \"{ty}\" is not supported: \"{name}\" is vacuum");
            r.warn(params.loc, msg);
            for p in &params.list {
                p.used.set(true);
            }
            self.media.insert(name, None);
            return Ok(());
        }
        let coefficient = |r: &mut Reader, n: &str| -> Result<Color> {
            Ok(match params.color(r, n, false)? {
                Some(params::ColorValue::Const(c)) => c,
                Some(params::ColorValue::Texture(_)) => {
                    return Err(r.error(
                        params.loc_of(n),
                        format!("`{n}` of a medium cannot be a texture"),
                    ));
                }
                None => Color::ONE,
            })
        };
        let sigma_a = coefficient(&mut r, "sigma_a")?;
        let sigma_s = coefficient(&mut r, "sigma_s")?;
        let scale = params.float_or(&r, "scale", 1.0)?;
        let g = params.float_or(&r, "g", 0.0)?;
        if params.has("preset") {
            r.warn(
                params.loc_of("preset"),
                "named medium presets are not supported; sigma_a and sigma_s are used",
            );
            params.ignore("preset");
        }
        for p in ["Le", "Lescale"] {
            if params.has(p) {
                r.warn(
                    params.loc_of(p),
                    "emissive media are not supported; the emission is ignored",
                );
                params.ignore(p);
            }
        }
        let (sa, ss) = (sigma_a * scale, sigma_s * scale);
        for (n, c) in [("sigma_a", sa), ("sigma_s", ss)] {
            if !(c.is_non_negative() && c.max_element() <= MAX_SIGMA) {
                return Err(r.error(
                    params.loc_of(n),
                    format!(
                        "`{n}` x scale must be from 0 to {MAX_SIGMA:e} per channel, found {:?}",
                        c.to_array()
                    ),
                ));
            }
        }
        if !(g > -1.0 && g < 1.0) {
            return Err(r.error(
                params.loc_of("g"),
                format!("g must lie in (-1, 1), found {g}"),
            ));
        }
        params.finish(&mut r, "MakeNamedMedium \"homogeneous\"");
        let i = u32::try_from(self.scene.media.len()).unwrap_or(u32::MAX);
        self.scene.media.push(MediumDesc {
            name: name.clone(),
            medium: Medium::Homogeneous(Homogeneous::new(sa, ss, g)),
        });
        self.media.insert(name, Some(i));
        Ok(())
    }

    /// The index of the medium `name` (`None`: vacuum); an unknown name is an error at
    /// `loc`.
    fn medium(&self, name: &Option<String>, loc: Loc) -> Result<Option<u32>> {
        match name {
            None => Ok(None),
            Some(n) => self.media.get(n).copied().ok_or_else(|| {
                self.error(loc, format!("no medium named \"{n}\" is made before this"))
            }),
        }
    }

    /// Shape `k` of object `object` placed `at`, as an instance of its mesh read once in
    /// object space. caustic's winding follows the placement's handedness, so a mirroring
    /// placement instances a mirrored copy of the mesh (read under x -> -x, placed by the
    /// transform times that mirror: orientation-keeping, with the same world geometry).
    fn instanced(
        &mut self,
        call: &ShapeCall,
        at: shapes::Placement,
        object: &str,
        k: usize,
    ) -> Result<Option<shapes::Shape>> {
        let mirrors = at.to_world.determinant() < 0.0;
        let flip = if mirrors {
            Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0))
        } else {
            Mat4::IDENTITY
        };
        let key = (object.to_string(), k, mirrors, at.pbrt_mirrors);
        if !self.shared_meshes.contains_key(&key) {
            let local = shapes::Placement {
                to_world: flip,
                ..at
            };
            let dir = self.p.dir.clone();
            let mut r = Reader {
                sources: &self.p.sources,
                warnings: &mut self.warnings,
            };
            let read = shapes::map_shape(&mut r, &call.ty, &call.params, local, &dir)?;
            let mesh = read.and_then(|s| match s.shape {
                ShapeDesc::Mesh(m) => Some(Arc::new(m)),
                _ => None,
            });
            self.shared_meshes.insert(key.clone(), mesh);
        }
        let Some(mesh) = self.shared_meshes[&key].clone() else {
            return Ok(None);
        };
        let shape = ShapeDesc::Instance(InstanceDesc {
            mesh,
            to_world: glam::Affine3A::from_mat4(at.to_world * flip),
        });
        let (mut min, mut max) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        shape.grow_bounds(&mut min, &mut max);
        let r = Reader {
            sources: &self.p.sources,
            warnings: &mut self.warnings,
        };
        if shape.triangle_count() > 0 {
            shapes::check_point(&r, &call.params, min)?;
            shapes::check_point(&r, &call.params, max)?;
        }
        Ok(Some(shapes::Shape {
            shape,
            inward: false,
        }))
    }

    /// Builds one shape under `instance` (the identity outside instances); returns its
    /// triangle count. `object` names the object and the shape's place in it when an
    /// `ObjectInstance` places it: its mesh is then read once and instanced.
    fn emit(
        &mut self,
        call: &ShapeCall,
        instance: Mat4,
        object: Option<(&str, usize)>,
    ) -> Result<u64> {
        let world = self.world.unwrap_or(Mat4::IDENTITY);
        let pbrt_ctm = instance * call.state.ctm;
        let at = shapes::Placement {
            to_world: world * pbrt_ctm,
            pbrt_mirrors: pbrt_ctm.determinant() < 0.0,
            reverse: call.state.reverse,
        };
        let shape = match object {
            Some((name, k)) if INSTANCED_SHAPES.contains(&call.ty.as_str()) => {
                self.instanced(call, at, name, k)?
            }
            _ => {
                let dir = self.p.dir.clone();
                let mut r = Reader {
                    sources: &self.p.sources,
                    warnings: &mut self.warnings,
                };
                shapes::map_shape(&mut r, &call.ty, &call.params, at, &dir)?
            }
        };
        let Some(shape) = shape else {
            return Ok(0);
        };
        let loc = call.params.loc;
        let (key, mapped) = match &call.state.material {
            MaterialRef::Anonymous(i) => self.anonymous[*i].clone(),
            MaterialRef::Named(n, nloc) => match self.named.get(n) {
                Some(m) => (n.clone(), m.clone()),
                None => {
                    return Err(self.error(
                        *nloc,
                        format!("no material named \"{n}\" is made (MakeNamedMaterial)"),
                    ));
                }
            },
        };
        let inside = self.medium(&call.state.inside, loc)?;
        let outside = self.medium(&call.state.outside, loc)?;
        let camera_medium = self.medium(&self.camera_medium.clone(), loc)?;
        let crosses = inside != outside;
        let outside_medium = if outside == camera_medium {
            None
        } else {
            outside
        };
        let mut m = Material::new(key.clone(), mapped.bsdf);
        m.textures = mapped.textures.clone();
        if crosses {
            match (inside, mapped.interface, mapped.bsdf) {
                (Some(i), true, _) => {
                    m = Material::boundary(key.clone(), i);
                    m.outside_medium = outside_medium;
                }
                (Some(i), false, bsdf) if bsdf.transmits() => {
                    m.medium = Some(i);
                    m.outside_medium = outside_medium;
                }
                (Some(_), false, _) => self.warn(
                    loc,
                    "a medium inside a shape whose material lets no light in is never reached; ignored",
                ),
                (None, _, _) => self.warn(
                    loc,
                    "a shape with vacuum inside and a medium outside other than the camera's: \
                     caustic changes media only where an inside medium begins; ignored",
                ),
            }
        }
        if mapped.interface && m.medium.is_none() && call.state.area.is_none() {
            self.warn(loc, "an `interface` material with no change of medium is read as an invisible surface (it still blocks shadow rays)");
        }
        if shape.inward && (call.state.area.is_some() || m.bsdf.transmits()) {
            self.warn(
                loc,
                "this sphere faces inwards in pbrt (ReverseOrientation or a mirroring transform); \
                 caustic's spheres face outwards",
            );
        }
        let index = match call.state.area {
            Some(area) => {
                m.emission = area.radiance;
                m.two_sided_emission = area.two_sided;
                m.name = format!("{}+arealight", m.name);
                self.push_material(m)
            }
            None => {
                let cache_key = (key, m.medium, m.outside_medium);
                match self.material_cache.get(&cache_key) {
                    Some(&i) => i,
                    None => {
                        let i = self.push_material(m);
                        self.material_cache.insert(cache_key, i);
                        i
                    }
                }
            }
        };
        let triangles = match &shape.shape {
            ShapeDesc::Sphere { .. } => 1,
            other => other.triangle_count() as u64,
        };
        if !matches!(shape.shape, ShapeDesc::Sphere { .. }) && shape.shape.triangle_count() == 0 {
            return Ok(0);
        }
        let name = format!("{}@{}", call.ty, self.p.sources.at(loc));
        self.scene.objects.push(ObjectDesc {
            name,
            shape: shape.shape,
            material: index,
        });
        Ok(triangles)
    }

    fn push_material(&mut self, m: Material) -> u32 {
        let i = u32::try_from(self.scene.materials.len()).unwrap_or(u32::MAX);
        self.scene.materials.push(m);
        i
    }

    fn finish(mut self) -> Result<SceneDesc> {
        if self.world.is_none() {
            let loc = Loc {
                file: 0,
                offset: self.p.sources.files[0].1.len(),
            };
            return Err(self.error(loc, "the scene has no WorldBegin"));
        }
        if self.scene.objects.is_empty() {
            return Err(self.error(
                Loc::default(),
                "the scene has no shapes that caustic can render",
            ));
        }
        if let Some(m) = self.camera_medium.clone() {
            self.scene.medium = self.medium(&Some(m), Loc::default())?;
        }
        let mut seen = std::collections::HashSet::new();
        self.warnings.retain(|w| seen.insert(w.clone()));
        self.scene.warnings = self.warnings;
        Ok(self.scene)
    }
}

/// pbrt-v4's `LookAt`: the camera-from-world matrix of a camera at `eye` looking at `look`,
/// whose x axis is `normalize(up) x dir` (a left-handed camera frame).
pub fn look_at(eye: Vec3, look: Vec3, up: Vec3) -> Option<Mat4> {
    let dir = (look - eye).try_normalize()?;
    let right = up.try_normalize()?.cross(dir).try_normalize()?;
    let new_up = dir.cross(right);
    let world_from_camera = Mat4::from_cols(
        right.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        eye.extend(1.0),
    );
    Some(world_from_camera.inverse())
}
