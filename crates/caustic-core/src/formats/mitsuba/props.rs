//! A plugin element's properties, typed and located: `<float>`, `<integer>`, `<boolean>`,
//! `<string>`, `<rgb>`, `<spectrum>`, `<point>`, `<vector>`, `<transform>` and nested
//! objects (`<bsdf>`, `<texture>`, `<emitter>`, `<ref id="..."/>`), each read at most once
//! and those left unread warned about by name (Mitsuba 3 docs, "Scene file format").

use std::cell::{Cell, RefCell};
use std::collections::HashMap;

use glam::Mat4;

use super::transform;
use super::xml::{Loc, Node, Sources};
use crate::{Color, Result, Vec3};

/// What every part of the reader shares: the files, the `id`s and the warnings.
pub struct Ctx<'a> {
    /// The files read, for messages.
    pub sources: &'a Sources,
    /// Objects by their `id` attribute.
    pub ids: HashMap<&'a str, &'a Node>,
    /// What was approximated or left out, one line each.
    pub warnings: RefCell<Vec<String>>,
    /// A scene of version < 2: property names are camelCase and read as snake_case
    /// (Mitsuba 3 upgrades such files the same way).
    pub camel_case: bool,
}

impl<'a> Ctx<'a> {
    /// Adds a warning about `node`, located and naming it.
    pub fn warn(&self, node: &Node, msg: impl AsRef<str>) {
        let w = format!(
            "{}: {}: {}",
            self.sources.at(node.loc),
            describe(node),
            msg.as_ref()
        );
        self.warnings.borrow_mut().push(w);
    }

    /// A located error at `loc`.
    pub fn error(&self, loc: Loc, msg: impl Into<String>) -> crate::Error {
        self.sources.error(loc, msg)
    }

    /// The object `node` stands for: itself, or what a `<ref id>` names.
    pub fn resolve(&self, node: &'a Node) -> Result<&'a Node> {
        if node.tag != "ref" {
            return Ok(node);
        }
        let Some(id) = node.attr("id") else {
            return Err(self.error(node.loc, "<ref> needs an `id` attribute"));
        };
        self.ids.get(id).copied().ok_or_else(|| {
            let msg = format!("<ref id=\"{id}\">: no object has the id \"{id}\"");
            self.error(node.attr_loc("id"), msg)
        })
    }
}

/// `<tag type="...">` (with its `id` when it has one), for messages.
pub fn describe(node: &Node) -> String {
    let mut s = format!("<{}", node.tag);
    for key in ["type", "name", "id"] {
        if let Some(v) = node.attr(key) {
            s.push_str(&format!(" {key}=\"{v}\""));
        }
    }
    s.push('>');
    s
}

/// The tags of objects (plugins) that nest in others.
pub const OBJECT_TAGS: [&str; 11] = [
    "bsdf", "texture", "emitter", "shape", "sensor", "film", "sampler", "rfilter", "medium",
    "phase", "ref",
];

/// A colour that may be a texture.
#[derive(Debug, Clone, Copy)]
pub enum Value<'a> {
    /// A constant.
    Const(Color),
    /// A `<texture>` element (resolved).
    Texture(&'a Node),
}

/// The properties of one plugin element.
pub struct Plugin<'a> {
    /// The element.
    pub node: &'a Node,
    /// Its `type` attribute.
    pub ty: &'a str,
    ctx: &'a Ctx<'a>,
    /// Named children (properties and named objects), each with a flag set once read.
    props: Vec<(String, &'a Node, Cell<bool>)>,
    /// Unnamed nested objects, each with a flag set once read.
    objects: Vec<(&'a Node, Cell<bool>)>,
}

impl<'a> Plugin<'a> {
    /// The properties of `node` (an object element with a `type`).
    pub fn new(ctx: &'a Ctx<'a>, node: &'a Node) -> Result<Self> {
        let Some(ty) = node.attr("type") else {
            let msg = format!("<{}> needs a `type` attribute", node.tag);
            return Err(ctx.error(node.loc, msg));
        };
        let mut props = Vec::new();
        let mut objects = Vec::new();
        for child in &node.children {
            // A named object is a property only when it is a texture (`<texture
            // name="reflectance">`, or a `<ref>` to one); named BSDFs, emitters and the
            // like nest as objects.
            let texture = match child.tag.as_str() {
                "texture" => true,
                "ref" => ctx.resolve(child)?.tag == "texture",
                tag => !OBJECT_TAGS.contains(&tag),
            };
            match child.attr("name") {
                Some(name) if texture => {
                    let name = if ctx.camel_case {
                        snake_case(name)
                    } else {
                        name.to_string()
                    };
                    props.push((name, child, Cell::new(false)));
                }
                _ if OBJECT_TAGS.contains(&child.tag.as_str()) => {
                    objects.push((child, Cell::new(false)))
                }
                _ => {
                    let msg = format!(
                        "<{}> inside {} needs a `name` attribute",
                        child.tag,
                        describe(node)
                    );
                    return Err(ctx.error(child.loc, msg));
                }
            }
        }
        Ok(Plugin {
            node,
            ty,
            ctx,
            props,
            objects,
        })
    }

    /// Warns about `node` (see [`Ctx::warn`]).
    pub fn warn(&self, msg: impl AsRef<str>) {
        self.ctx.warn(self.node, msg);
    }

    /// A located error at the element.
    pub fn error(&self, msg: impl Into<String>) -> crate::Error {
        self.ctx.error(self.node.loc, msg)
    }

    /// An error from reading a file the element names, re-located at the element (the
    /// file's own location kept in the message).
    pub fn located(&self, e: crate::Error) -> crate::Error {
        match e {
            crate::Error::Input(d) => self.error(format!("{}: {d}", describe(self.node))),
            other => other,
        }
    }

    /// The path of a file name the element gives (see [`Sources::resolve`]).
    pub fn path(&self, name: &str) -> std::path::PathBuf {
        self.ctx.sources.resolve(self.node.loc, name)
    }

    /// The shared context.
    pub fn ctx(&self) -> &'a Ctx<'a> {
        self.ctx
    }

    /// The child named `name`, marked read.
    fn take(&self, name: &str) -> Option<&'a Node> {
        let p = self.props.iter().find(|p| p.0 == name)?;
        p.2.set(true);
        Some(p.1)
    }

    /// The tag of property `name` (`float`, `string`, ...), if it is given.
    pub fn tag(&self, name: &str) -> Option<&'a str> {
        let p = self.props.iter().find(|p| p.0 == name)?;
        Some(p.1.tag.as_str())
    }

    /// True if a property `name` is given (without reading it).
    pub fn has(&self, name: &str) -> bool {
        self.props.iter().any(|p| p.0 == name)
    }

    /// The `value` attribute of a property element.
    fn value_of(&self, node: &'a Node) -> Result<&'a str> {
        node.attr("value").ok_or_else(|| {
            let msg = format!("<{}> needs a `value` attribute", node.tag);
            self.ctx.error(node.loc, msg)
        })
    }

    fn expect(&self, node: &Node, tags: &[&str], what: &str) -> Result<()> {
        if tags.contains(&node.tag.as_str()) {
            return Ok(());
        }
        let msg = format!(
            "property `{}` of {} must be {what}, found <{}>",
            node.attr("name").unwrap_or(""),
            describe(self.node),
            node.tag
        );
        Err(self.ctx.error(node.loc, msg))
    }

    /// A `<float>` (or `<integer>`).
    pub fn float(&self, name: &str) -> Result<Option<f32>> {
        let Some(node) = self.take(name) else {
            return Ok(None);
        };
        self.expect(node, &["float", "integer"], "a <float>")?;
        let v = self.value_of(node)?;
        parse_float(v)
            .map(Some)
            .ok_or_else(|| self.bad_number(node, v, "a finite number"))
    }

    /// A `<float>` with a default.
    pub fn float_or(&self, name: &str, default: f32) -> Result<f32> {
        Ok(self.float(name)?.unwrap_or(default))
    }

    /// An `<integer>`.
    pub fn int(&self, name: &str) -> Result<Option<i64>> {
        let Some(node) = self.take(name) else {
            return Ok(None);
        };
        self.expect(node, &["integer"], "an <integer>")?;
        let v = self.value_of(node)?;
        v.trim()
            .parse::<i64>()
            .map(Some)
            .map_err(|_| self.bad_number(node, v, "a whole number"))
    }

    /// A `<boolean>` (`true` or `false`).
    pub fn bool_or(&self, name: &str, default: bool) -> Result<bool> {
        let Some(node) = self.take(name) else {
            return Ok(default);
        };
        self.expect(node, &["boolean"], "a <boolean>")?;
        match self.value_of(node)?.trim() {
            "true" => Ok(true),
            "false" => Ok(false),
            v => {
                let msg = format!("expected `true` or `false`, found `{v}`");
                Err(self.ctx.error(node.attr_loc("value"), msg))
            }
        }
    }

    /// A `<string>`.
    pub fn string(&self, name: &str) -> Result<Option<&'a str>> {
        let Some(node) = self.take(name) else {
            return Ok(None);
        };
        self.expect(node, &["string"], "a <string>")?;
        self.value_of(node).map(Some)
    }

    /// A `<point>` or `<vector>`: `x`, `y`, `z` attributes (0 when absent) or `value`.
    pub fn vec3(&self, name: &str) -> Result<Option<Vec3>> {
        let Some(node) = self.take(name) else {
            return Ok(None);
        };
        self.expect(node, &["point", "vector"], "a <point> or <vector>")?;
        vec3_of(self.ctx, node, 0.0).map(Some)
    }

    /// A `<transform>`.
    pub fn transform(&self, name: &str) -> Result<Option<Mat4>> {
        let Some(node) = self.take(name) else {
            return Ok(None);
        };
        self.expect(node, &["transform"], "a <transform>")?;
        transform::parse(self.ctx, node).map(Some)
    }

    /// A colour: `<rgb>`, `<spectrum>`, `<float>` (grey) or a texture.
    pub fn color(&self, name: &str) -> Result<Option<Value<'a>>> {
        let Some(node) = self.take(name) else {
            return Ok(None);
        };
        let node = self.ctx.resolve(node)?;
        match node.tag.as_str() {
            "texture" => Ok(Some(Value::Texture(node))),
            "rgb" => {
                let v = self.value_of(node)?;
                let c = parse_numbers(v)
                    .and_then(|n| match n.as_slice() {
                        [g] => Some(Color::splat(*g)),
                        [r, g, b] => Some(Color::new(*r, *g, *b)),
                        _ => None,
                    })
                    .ok_or_else(|| self.bad_number(node, v, "three numbers `r, g, b`"))?;
                Ok(Some(Value::Const(c)))
            }
            "float" | "integer" => {
                let v = self.value_of(node)?;
                let g = parse_float(v).ok_or_else(|| self.bad_number(node, v, "a number"))?;
                Ok(Some(Value::Const(Color::splat(g))))
            }
            "spectrum" => self.spectrum(node).map(|c| c.map(Value::Const)),
            "blackbody" => {
                self.ctx.warn(
                    node,
                    "blackbody spectra are not converted; the property keeps its default",
                );
                Ok(None)
            }
            _ => {
                self.expect(node, &["rgb", "spectrum", "float", "texture"], "a colour")?;
                Ok(None)
            }
        }
    }

    /// A `<spectrum>`: one value (grey), or `wavelength:value` pairs (their mean, warned).
    fn spectrum(&self, node: &'a Node) -> Result<Option<Color>> {
        if node.attr("filename").is_some() {
            self.ctx.warn(
                node,
                "spectra from files are not read; the property keeps its default",
            );
            return Ok(None);
        }
        let v = self.value_of(node)?;
        if !v.contains(':') {
            let g = parse_float(v).ok_or_else(|| self.bad_number(node, v, "a number"))?;
            return Ok(Some(Color::splat(g)));
        }
        let mut values = Vec::new();
        for pair in v.split(',') {
            let value = pair
                .split_once(':')
                .and_then(|(w, x)| parse_float(w).and(parse_float(x)));
            match value {
                Some(x) => values.push(x),
                None => {
                    return Err(self.bad_number(node, v, "`wavelength:value` pairs"));
                }
            }
        }
        let mean = values.iter().sum::<f32>() / values.len().max(1) as f32;
        self.ctx.warn(
            node,
            format!("a sampled spectrum is taken as grey, its mean value {mean}"),
        );
        Ok(Some(Color::splat(mean)))
    }

    fn bad_number(&self, node: &Node, v: &str, what: &str) -> crate::Error {
        let msg = format!(
            "property `{}` of {}: expected {what}, found `{v}`",
            node.attr("name").unwrap_or(""),
            describe(self.node)
        );
        self.ctx.error(node.attr_loc("value"), msg)
    }

    /// The unnamed nested objects of tag `tag` (`<ref>`s resolved), marked read.
    pub fn objects(&self, tag: &str) -> Result<Vec<&'a Node>> {
        let mut out = Vec::new();
        for (node, used) in &self.objects {
            let resolved = self.ctx.resolve(node)?;
            if resolved.tag == tag {
                used.set(true);
                out.push(resolved);
            }
        }
        Ok(out)
    }

    /// The property `name` if it is a `<volume>` (a `<ref>` to one resolved), marked read;
    /// `None`, and nothing marked, when it is absent or of another kind.
    pub fn volume(&self, name: &str) -> Result<Option<&'a Node>> {
        let Some(p) = self.props.iter().find(|p| p.0 == name) else {
            return Ok(None);
        };
        let node = self.ctx.resolve(p.1)?;
        if node.tag != "volume" {
            return Ok(None);
        }
        p.2.set(true);
        Ok(Some(node))
    }

    /// The nested object of tag `tag` whose `name` attribute (on it, or on the `<ref>`
    /// that points to it) is `name`, marked read.
    pub fn named_object(&self, tag: &str, name: &str) -> Result<Option<&'a Node>> {
        for (node, used) in &self.objects {
            if node.attr("name") != Some(name) {
                continue;
            }
            let resolved = self.ctx.resolve(node)?;
            if resolved.tag == tag {
                used.set(true);
                return Ok(Some(resolved));
            }
        }
        Ok(None)
    }

    /// Warns about every property and nested object that was not read.
    pub fn finish(&self) {
        for (name, node, used) in &self.props {
            if !used.get() {
                self.warn(format!(
                    "property `{name}` (<{}>) is not read by caustic; ignored",
                    node.tag
                ));
            }
        }
        for (node, used) in &self.objects {
            if !used.get() {
                self.warn(format!(
                    "the nested {} is not read by caustic; ignored",
                    describe(node)
                ));
            }
        }
    }
}

/// A point or vector element: `x`, `y`, `z` (`missing` when absent) or `value="x, y, z"`.
pub fn vec3_of(ctx: &Ctx, node: &Node, missing: f32) -> Result<Vec3> {
    if let Some(v) = node.attr("value") {
        return match parse_numbers(v).as_deref() {
            Some([x, y, z]) => Ok(Vec3::new(*x, *y, *z)),
            Some([s]) => Ok(Vec3::splat(*s)),
            _ => {
                let msg = format!(
                    "{}: expected three numbers `x, y, z`, found `{v}`",
                    describe(node)
                );
                Err(ctx.error(node.attr_loc("value"), msg))
            }
        };
    }
    let mut out = [missing; 3];
    for (i, key) in ["x", "y", "z"].into_iter().enumerate() {
        if let Some(v) = node.attr(key) {
            out[i] = parse_float(v).ok_or_else(|| {
                let msg = format!(
                    "{}: expected a number for `{key}`, found `{v}`",
                    describe(node)
                );
                ctx.error(node.attr_loc(key), msg)
            })?;
        }
    }
    Ok(Vec3::from_array(out))
}

/// A finite number.
pub fn parse_float(v: &str) -> Option<f32> {
    let x: f32 = v.trim().parse().ok()?;
    x.is_finite().then_some(x)
}

/// Numbers separated by commas and/or spaces; `None` if one is not a finite number.
pub fn parse_numbers(v: &str) -> Option<Vec<f32>> {
    v.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(parse_float)
        .collect()
}

/// `fovAxis` -> `fov_axis`, `intIOR` -> `int_ior`: an underscore before each capital that
/// follows a lower-case letter or digit, then lower case: how Mitsuba 3 renames the
/// properties of version 0.x/1.x scenes.
pub fn snake_case(name: &str) -> String {
    let mut s = String::with_capacity(name.len() + 4);
    let mut prev_lower = false;
    for c in name.chars() {
        if c.is_ascii_uppercase() && prev_lower {
            s.push('_');
        }
        prev_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        s.push(c.to_ascii_lowercase());
    }
    s
}
