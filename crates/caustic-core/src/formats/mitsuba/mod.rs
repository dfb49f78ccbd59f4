//! Mitsuba 3 scene files (`.xml`) read into a whole [`SceneDesc`]: camera, render settings,
//! shapes with their BSDFs and area emitters, and the stand-alone emitters.
//!
//! The file is parsed by `roxmltree` into a located tree ([`xml`]: includes, defaults and
//! `$name` substitution); each plugin element's properties are read through
//! [`props::Plugin`], which warns about every property caustic does not read. The mapping
//! of BSDFs lives in [`bsdf`], of shapes in [`shapes`], of emitters in [`emitters`], of the
//! sensor, film, sampler and integrator in [`sensor`]. What cannot be mapped exactly is a
//! warning in [`SceneDesc::warnings`] naming the element and its file:line:column; what is
//! malformed is an [`crate::Error::Input`] located the same way. `docs/import.md` has the
//! tables.

pub mod bsdf;
pub mod emitters;
pub mod media;
pub mod props;
pub mod sensor;
pub mod serialized;
pub mod shapes;
pub mod textures;
pub mod transform;
pub mod xml;

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::Path;

use crate::Result;
use crate::desc::{IntegratorKind, MediumDesc, ObjectDesc, SceneDesc};
use crate::material::Material;
use props::{Ctx, OBJECT_TAGS, Plugin};
use xml::{Node, Sources};

/// True if `path` names a Mitsuba scene file (extension `.xml`, any case).
pub fn is_mitsuba_file(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
}

/// Reads the Mitsuba 3 scene at `path` (and the files it includes and names).
pub fn load_mitsuba_scene(path: &Path) -> Result<SceneDesc> {
    let mut sources = Sources::default();
    let root = xml::read_scene(path, &mut sources)?;
    build(&root, &sources)
}

/// Collects every element with an `id` into `ids`; a repeated id is an error.
fn collect_ids<'a>(
    node: &'a Node,
    sources: &Sources,
    ids: &mut HashMap<&'a str, &'a Node>,
) -> Result<()> {
    for child in &node.children {
        if let Some(id) = child.attr("id")
            && child.tag != "ref"
            && OBJECT_TAGS.contains(&child.tag.as_str())
            && let Some(first) = ids.insert(id, child)
        {
            let msg = format!(
                "the id \"{id}\" is given twice (first at {})",
                sources.at(first.loc)
            );
            return Err(sources.error(child.attr_loc("id"), msg));
        }
        collect_ids(child, sources, ids)?;
    }
    Ok(())
}

fn build(root: &Node, sources: &Sources) -> Result<SceneDesc> {
    let mut ids = HashMap::new();
    collect_ids(root, sources, &mut ids)?;
    let version = root.attr("version").unwrap_or("3.0.0");
    let major: u32 = version
        .split('.')
        .next()
        .and_then(|m| m.trim().parse().ok())
        .ok_or_else(|| {
            let msg = format!("expected a version like \"3.0.0\", found \"{version}\"");
            sources.error(root.attr_loc("version"), msg)
        })?;
    let ctx = Ctx {
        sources,
        ids,
        warnings: RefCell::new(Vec::new()),
        camel_case: major < 2,
    };
    if root.attr("version").is_none() {
        ctx.warn(root, "no `version` attribute; read as a Mitsuba 3 scene");
    } else if major < 2 {
        ctx.warn(
            root,
            format!(
                "a version {version} scene: property names are read as snake_case, as Mitsuba \
                 3 upgrades them; other changes between versions are not made"
            ),
        );
    }
    let mut scene = SceneDesc::default();
    scene.render.integrator = IntegratorKind::Path;
    scene.render.spp = 4;
    let mut builder = Builder {
        ctx: &ctx,
        materials: HashMap::new(),
        media: HashMap::new(),
        exteriors: Vec::new(),
    };
    let (mut sensor, mut integrator) = (false, false);
    let mut sensor_medium = None;
    for child in &root.children {
        match child.tag.as_str() {
            "integrator" if !integrator => {
                integrator = true;
                sensor::map_integrator(&ctx, child, &mut scene.render)?;
            }
            "sensor" if !sensor => {
                sensor = true;
                sensor_medium =
                    sensor::map_sensor(&ctx, child, &mut scene.camera, &mut scene.render)?;
            }
            "integrator" | "sensor" => ctx.warn(child, "only the first is used; ignored"),
            "shape" => builder.shape(child, &mut scene)?,
            "emitter" => emitters::map_emitter(&ctx, child, &mut scene)?,
            "bsdf" | "texture" if child.attr("id").is_some() => {}
            "bsdf" | "texture" => ctx.warn(child, "declared without an `id`, so unused"),
            "medium" if child.attr("id").is_some() => {}
            "medium" | "phase" | "volume" => ctx.warn(
                child,
                "a medium outside a shape or sensor (and not referenced by `id`) is unused",
            ),
            "path" => ctx.warn(child, "extra search paths are not supported; ignored"),
            "ref" | "film" | "sampler" | "rfilter" => {
                ctx.warn(child, "not expected at the top of a scene; ignored")
            }
            other => {
                let msg = format!(
                    "unknown element <{other}>: expected integrator, sensor, shape, emitter, \
                     bsdf, texture, default or include"
                );
                return Err(sources.error(child.loc, msg));
            }
        }
    }
    if let Some(m) = sensor_medium {
        scene.medium = Some(builder.medium_index(m, &mut scene)?);
    }
    for (shape, exterior) in std::mem::take(&mut builder.exteriors) {
        if sensor_medium.map(|m| m.uid) != Some(exterior) {
            ctx.warn(
                shape,
                "an `exterior` medium on a shape without an `interior` one, other than the \
                 sensor's: caustic changes media only where an interior begins; ignored",
            );
        }
    }
    if scene.objects.is_empty() {
        return Err(sources.error(root.loc, "the scene has no shapes that caustic can render"));
    }
    if !sensor {
        let (min, max) = bounds(&scene.objects);
        scene.camera = crate::formats::load::framing_camera(min, max);
        ctx.warn(
            root,
            "no sensor: a camera looking along -z frames the scene (Mitsuba's default sensor \
             differs)",
        );
    }
    scene.warnings = ctx.warnings.into_inner();
    Ok(scene)
}

/// Builds shapes and their materials; BSDFs shared by several shapes (by `ref`) become one
/// material.
struct Builder<'c, 'a> {
    ctx: &'c Ctx<'a>,
    /// Material index by the BSDF element's uid (0: the default BSDF) and the interior and
    /// exterior media (their index + 1; 0: none).
    materials: HashMap<(usize, usize, usize), u32>,
    /// Medium index by the medium element's uid.
    media: HashMap<usize, u32>,
    /// Shapes that name an `exterior` medium (its uid), checked against the sensor's at the
    /// end.
    exteriors: Vec<(&'a Node, usize)>,
}

impl<'a> Builder<'_, 'a> {
    /// The index in `scene.media` of the `<medium>` `node`, mapped once.
    fn medium_index(&mut self, node: &Node, scene: &mut SceneDesc) -> Result<u32> {
        if let Some(&i) = self.media.get(&node.uid) {
            return Ok(i);
        }
        let medium = media::map_medium(self.ctx, node)?;
        let name = node.attr("id").map_or_else(
            || format!("medium@{}", self.ctx.sources.at(node.loc)),
            str::to_string,
        );
        let i = u32::try_from(scene.media.len()).unwrap_or(u32::MAX);
        scene.media.push(MediumDesc { name, medium });
        self.media.insert(node.uid, i);
        Ok(i)
    }

    fn shape(&mut self, node: &'a Node, scene: &mut SceneDesc) -> Result<()> {
        let ctx = self.ctx;
        let p = Plugin::new(ctx, node)?;
        let Some(shape) = shapes::map_shape(&p)? else {
            // Skipped (warned); what it holds is not read either.
            let _ = p.objects("bsdf");
            let _ = p.objects("emitter");
            return Ok(());
        };
        let bsdfs = p.objects("bsdf")?;
        if bsdfs.len() > 1 {
            p.warn("a shape has one BSDF; the first is used");
        }
        let bsdf = bsdfs.first().copied();
        let interior = match p.named_object("medium", "interior")? {
            Some(m) => Some(self.medium_index(m, scene)?),
            None => None,
        };
        // Around an interior medium the exterior is the material's outside medium; alone,
        // it can only be the sensor's (checked at the end).
        let exterior = match (interior, p.named_object("medium", "exterior")?) {
            (Some(_), Some(m)) => Some(self.medium_index(m, scene)?),
            (None, Some(m)) => {
                self.exteriors.push((node, m.uid));
                None
            }
            (_, None) => None,
        };
        let slot = |m: Option<u32>| m.map_or(0, |i| i as usize + 1);
        let key = (bsdf.map_or(0, |b| b.uid), slot(interior), slot(exterior));
        let mut radiance = None;
        for e in p.objects("emitter")? {
            let ep = Plugin::new(ctx, e)?;
            if ep.ty == "area" {
                if radiance.is_some() {
                    ep.warn("a shape has one area emitter; the first is used");
                } else {
                    radiance = Some(emitters::spectrum(ctx, &ep, "radiance", crate::Color::ONE)?);
                }
            } else {
                ep.warn("only area emitters can sit in a shape; ignored");
            }
            ep.finish();
        }
        let material = match (radiance, self.materials.get(&key)) {
            (None, Some(&i)) => i,
            _ => {
                let surface = match bsdf {
                    // A `null` BSDF around a medium is its invisible boundary (below),
                    // which shadow rays pass: nothing to warn about.
                    Some(b) if interior.is_some() && b.attr("type") == Some("null") => {
                        bsdf::Surface {
                            bsdf: crate::material::Bsdf::INVISIBLE,
                            textures: Default::default(),
                        }
                    }
                    Some(b) => bsdf::map_bsdf(ctx, b, false)?,
                    None => bsdf::default_surface(),
                };
                let name = match bsdf {
                    Some(b) => b
                        .attr("id")
                        .map_or_else(|| format!("bsdf@{}", ctx.sources.at(b.loc)), str::to_string),
                    None => "default".to_string(),
                };
                let mut m = Material::new(name, surface.bsdf);
                m.textures = surface.textures;
                if let Some(medium) = interior {
                    match m.bsdf {
                        // Mitsuba's `null` BSDF around a medium: only its boundary.
                        b if b == crate::material::Bsdf::INVISIBLE => {
                            m = Material::boundary(m.name, medium);
                            m.outside_medium = exterior;
                        }
                        b if b.transmits() => {
                            m.medium = Some(medium);
                            m.outside_medium = exterior;
                        }
                        _ => p.warn(
                            "an `interior` medium behind a BSDF that lets no light in is never \
                             reached; ignored",
                        ),
                    }
                }
                let i = u32::try_from(scene.materials.len()).unwrap_or(u32::MAX);
                if let Some(radiance) = radiance {
                    // Mitsuba's area emitter radiates from the side its normal faces.
                    m.emission = radiance;
                    m.name = format!("{}+emitter", m.name);
                } else {
                    self.materials.insert(key, i);
                }
                scene.materials.push(m);
                i
            }
        };
        let name = node.attr("id").map_or_else(
            || format!("shape@{}", ctx.sources.at(node.loc)),
            str::to_string,
        );
        p.finish();
        scene.objects.push(ObjectDesc {
            name,
            shape,
            material,
        });
        Ok(())
    }
}

fn bounds(objects: &[ObjectDesc]) -> (crate::Vec3, crate::Vec3) {
    use crate::Vec3;
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for o in objects {
        o.shape.grow_bounds(&mut min, &mut max);
    }
    (min, max)
}
