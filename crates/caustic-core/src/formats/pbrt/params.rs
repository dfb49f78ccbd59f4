//! Parameter lists: the `"type name" value` pairs after a directive (pbrt-v4 format docs,
//! "Parameter lists"). A value is one number, string or boolean, or a bracketed list of
//! them. Reading a parameter marks it used; [`Params::finish`] warns about every one that
//! caustic did not read, so that nothing is dropped silently.

use std::cell::Cell;

use super::tokens::{Kind, Loc, Sources};
use crate::{Color, Error, Vec3};

/// The values of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Numbers (`float`, `integer`, `rgb`, `point3`, `blackbody`, a `spectrum` given as
    /// wavelength-value pairs, ...).
    Nums(Vec<f64>),
    /// Strings (`string`, `texture`, a named or file `spectrum`).
    Strs(Vec<String>),
    /// Booleans (`bool`).
    Bools(Vec<bool>),
}

/// One parameter of a list.
#[derive(Debug, Clone)]
pub struct Param {
    /// Its declared type (`float`, `rgb`, `texture`, ...).
    pub ty: String,
    /// Its name.
    pub name: String,
    /// Its values.
    pub values: Values,
    /// Where its declaration (`"type name"`) is.
    pub loc: Loc,
    /// Whether caustic read it.
    pub used: Cell<bool>,
}

/// The parameters of one directive.
#[derive(Debug, Clone, Default)]
pub struct Params {
    /// In file order.
    pub list: Vec<Param>,
    /// Where the directive is.
    pub loc: Loc,
}

/// A colour-valued parameter as written.
#[derive(Debug, Clone, PartialEq)]
pub enum ColorValue {
    /// A constant.
    Const(Color),
    /// A named texture (`"texture reflectance" "name"`).
    Texture(String),
}

/// Reads parameters, gathering warnings.
pub struct Reader<'a> {
    /// The files, for errors.
    pub sources: &'a Sources,
    /// Warnings so far, each starting with its location.
    pub warnings: &'a mut Vec<String>,
}

impl Reader<'_> {
    /// A located error.
    pub fn error(&self, loc: Loc, msg: impl Into<String>) -> Error {
        self.sources.error(loc, msg)
    }

    /// A located warning.
    pub fn warn(&mut self, loc: Loc, msg: impl AsRef<str>) {
        let w = format!("{}: {}", self.sources.at(loc), msg.as_ref());
        self.warnings.push(w);
    }
}

impl Params {
    fn find(&self, name: &str) -> Option<&Param> {
        let p = self.list.iter().rev().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    /// True if the list names `name` (not marking it used).
    pub fn has(&self, name: &str) -> bool {
        self.list.iter().any(|p| p.name == name)
    }

    /// Where parameter `name` is declared (the directive when absent).
    pub fn loc_of(&self, name: &str) -> Loc {
        self.list
            .iter()
            .rev()
            .find(|p| p.name == name)
            .map_or(self.loc, |p| p.loc)
    }

    fn nums<'p>(
        &'p self,
        r: &Reader,
        name: &str,
        types: &[&str],
    ) -> Result<Option<&'p [f64]>, Error> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match &p.values {
            Values::Nums(v) if types.contains(&p.ty.as_str()) => Ok(Some(v)),
            _ => Err(r.error(
                p.loc,
                format!(
                    "parameter `{name}`: expected {} numbers, found a `{}` parameter of {}",
                    types.join(" or "),
                    p.ty,
                    describe(&p.values)
                ),
            )),
        }
    }

    /// One float (`float`; an `integer` is accepted).
    pub fn float(&self, r: &Reader, name: &str) -> Result<Option<f32>, Error> {
        let Some(v) = self.nums(r, name, &["float", "integer"])? else {
            return Ok(None);
        };
        match v {
            [x] => finite(r, self.loc_of(name), name, *x).map(Some),
            _ => Err(r.error(
                self.loc_of(name),
                format!("parameter `{name}`: expected one number, found {}", v.len()),
            )),
        }
    }

    /// One float, or `default`.
    pub fn float_or(&self, r: &Reader, name: &str, default: f32) -> Result<f32, Error> {
        Ok(self.float(r, name)?.unwrap_or(default))
    }

    /// One integer.
    pub fn int(&self, r: &Reader, name: &str) -> Result<Option<i64>, Error> {
        let Some(v) = self.nums(r, name, &["integer"])? else {
            return Ok(None);
        };
        match v {
            [x] if x.fract() == 0.0 && x.abs() < 1e15 => Ok(Some(*x as i64)),
            [x] => Err(r.error(
                self.loc_of(name),
                format!("parameter `{name}`: expected an integer, found {x}"),
            )),
            _ => Err(r.error(
                self.loc_of(name),
                format!(
                    "parameter `{name}`: expected one integer, found {}",
                    v.len()
                ),
            )),
        }
    }

    /// Every number of a parameter of one of `types`, as f32, each finite.
    pub fn floats(
        &self,
        r: &Reader,
        name: &str,
        types: &[&str],
    ) -> Result<Option<Vec<f32>>, Error> {
        let Some(v) = self.nums(r, name, types)? else {
            return Ok(None);
        };
        let loc = self.loc_of(name);
        v.iter()
            .map(|x| finite(r, loc, name, *x))
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// Integers (indices), each in [0, 2^32).
    pub fn indices(&self, r: &Reader, name: &str) -> Result<Option<Vec<u32>>, Error> {
        let Some(v) = self.nums(r, name, &["integer"])? else {
            return Ok(None);
        };
        let loc = self.loc_of(name);
        v.iter()
            .map(|x| {
                if x.fract() == 0.0 && (0.0..4294967296.0).contains(x) {
                    Ok(*x as u32)
                } else {
                    Err(r.error(
                        loc,
                        format!("parameter `{name}`: {x} is not an index (a whole number >= 0)"),
                    ))
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    /// Three numbers (`point3`, `vector3`, `normal`, or `point`/`vector`/`normal3`).
    pub fn vec3(&self, r: &Reader, name: &str) -> Result<Option<Vec3>, Error> {
        let types = ["point3", "point", "vector3", "vector", "normal", "normal3"];
        let Some(v) = self.floats(r, name, &types)? else {
            return Ok(None);
        };
        match v[..] {
            [x, y, z] => Ok(Some(Vec3::new(x, y, z))),
            _ => Err(r.error(
                self.loc_of(name),
                format!(
                    "parameter `{name}`: expected three numbers, found {}",
                    v.len()
                ),
            )),
        }
    }

    /// Triples of numbers (`point3 P`, `normal N`): a count that is a multiple of 3.
    pub fn vec3s(&self, r: &Reader, name: &str) -> Result<Option<Vec<Vec3>>, Error> {
        let types = ["point3", "point", "vector3", "vector", "normal", "normal3"];
        let Some(v) = self.floats(r, name, &types)? else {
            return Ok(None);
        };
        if v.len() % 3 != 0 {
            return Err(r.error(
                self.loc_of(name),
                format!(
                    "parameter `{name}`: {} numbers are not whole triples (x y z each)",
                    v.len()
                ),
            ));
        }
        Ok(Some(
            v.chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect(),
        ))
    }

    /// One string (`string`, or `texture` when `texture` is set).
    pub fn string<'p>(&'p self, r: &Reader, name: &str) -> Result<Option<&'p str>, Error> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match &p.values {
            Values::Strs(v) if v.len() == 1 && p.ty == "string" => Ok(Some(&v[0])),
            _ => Err(r.error(
                p.loc,
                format!(
                    "parameter `{name}`: expected one string, found a `{}` parameter of {}",
                    p.ty,
                    describe(&p.values)
                ),
            )),
        }
    }

    /// Strings (`string`).
    pub fn strings(&self, r: &Reader, name: &str) -> Result<Option<Vec<String>>, Error> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match &p.values {
            Values::Strs(v) if p.ty == "string" => Ok(Some(v.clone())),
            _ => Err(r.error(
                p.loc,
                format!(
                    "parameter `{name}`: expected strings, found {}",
                    describe(&p.values)
                ),
            )),
        }
    }

    /// One boolean, or `default`.
    pub fn bool_or(&self, r: &Reader, name: &str, default: bool) -> Result<bool, Error> {
        let Some(p) = self.find(name) else {
            return Ok(default);
        };
        match &p.values {
            Values::Bools(v) if v.len() == 1 && p.ty == "bool" => Ok(v[0]),
            _ => Err(r.error(
                p.loc,
                format!(
                    "parameter `{name}`: expected one `bool` (true or false), found a `{}` \
                     parameter of {}",
                    p.ty,
                    describe(&p.values)
                ),
            )),
        }
    }

    /// A colour parameter: `rgb` (three numbers), `float` (grey; one number), `spectrum`
    /// (wavelength-value pairs, a named spectrum or a file: see [`super::color`]),
    /// `blackbody` (a temperature) or `texture` (a name). `illuminant` says whether it is
    /// emitted light (a blackbody is normalised to luminance 1, as pbrt-v4 does) or a
    /// reflectance.
    pub fn color(
        &self,
        r: &mut Reader,
        name: &str,
        illuminant: bool,
    ) -> Result<Option<ColorValue>, Error> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        let loc = p.loc;
        let bad = |r: &Reader, what: &str| {
            Err(r.error(
                loc,
                format!(
                    "parameter `{name}`: {what}, found a `{}` parameter of {}",
                    p.ty,
                    describe(&p.values)
                ),
            ))
        };
        let nums = |r: &Reader| -> Result<Vec<f32>, Error> {
            match &p.values {
                Values::Nums(v) => v.iter().map(|x| finite(r, loc, name, *x)).collect(),
                _ => Err(r.error(loc, format!("parameter `{name}`: expected numbers"))),
            }
        };
        let c = match (p.ty.as_str(), &p.values) {
            ("rgb" | "color", Values::Nums(_)) => match nums(r)?[..] {
                [a, b, c] => Color::new(a, b, c),
                _ => return bad(r, "expected three numbers (r g b)"),
            },
            ("float", Values::Nums(_)) => match nums(r)?[..] {
                [v] => Color::splat(v),
                _ => return bad(r, "expected one number"),
            },
            ("blackbody", Values::Nums(_)) => {
                let v = nums(r)?;
                let Some(&t) = v.first() else {
                    return bad(r, "expected a temperature in kelvin");
                };
                if !(t > 0.0 && t < 1e6) {
                    return Err(r.error(
                        loc,
                        format!("parameter `{name}`: a blackbody temperature must be in (0, 1e6) kelvin, found {t}"),
                    ));
                }
                // pbrt-v3 wrote `blackbody [T scale]`.
                let scale = v.get(1).copied().unwrap_or(1.0);
                let rgb = super::color::blackbody_rgb(t) * scale;
                if !illuminant {
                    r.warn(
                        loc,
                        format!(
                            "a blackbody reflectance `{name}` is read as its colour of luminance 1"
                        ),
                    );
                }
                rgb
            }
            ("spectrum", Values::Nums(_)) => {
                let v = nums(r)?;
                if v.len() < 2 || v.len() % 2 != 0 {
                    return bad(r, "expected wavelength-value pairs");
                }
                let values: Vec<f32> = v.chunks_exact(2).map(|c| c[1]).collect();
                let mean = values.iter().sum::<f32>() / values.len() as f32;
                r.warn(
                    loc,
                    format!(
                        "the spectrum `{name}` is read as grey {mean}, the mean of its values \
                         (caustic renders in RGB)"
                    ),
                );
                Color::splat(mean)
            }
            ("spectrum", Values::Strs(v)) if v.len() == 1 => {
                match super::color::named_spectrum(&v[0]) {
                    Some(c) => c,
                    None => {
                        r.warn(
                            loc,
                            format!(
                                "the spectrum \"{}\" of `{name}` is neither a named spectrum \
                                 caustic knows nor read from a file; the parameter's default \
                                 is used",
                                v[0]
                            ),
                        );
                        return Ok(None);
                    }
                }
            }
            ("texture", Values::Strs(v)) if v.len() == 1 => {
                return Ok(Some(ColorValue::Texture(v[0].clone())));
            }
            _ => {
                return bad(
                    r,
                    "expected an rgb, float, spectrum, blackbody or texture value",
                );
            }
        };
        Ok(Some(ColorValue::Const(c)))
    }

    /// A float parameter that may also be a texture (`"texture roughness" "name"`): the
    /// number, or the texture's name.
    pub fn float_or_texture(&self, r: &Reader, name: &str) -> Result<Option<ColorValue>, Error> {
        let Some(p) = self.list.iter().rev().find(|p| p.name == name) else {
            return Ok(None);
        };
        if p.ty == "texture" {
            p.used.set(true);
            return match &p.values {
                Values::Strs(v) if v.len() == 1 => Ok(Some(ColorValue::Texture(v[0].clone()))),
                _ => Err(r.error(
                    p.loc,
                    format!("parameter `{name}`: expected one texture name"),
                )),
            };
        }
        Ok(self
            .float(r, name)?
            .map(|v| ColorValue::Const(Color::splat(v))))
    }

    /// Marks parameter `name` read without reading it (what caustic deliberately drops,
    /// said in the mapping's own warning).
    pub fn ignore(&self, name: &str) {
        self.list
            .iter()
            .filter(|p| p.name == name)
            .for_each(|p| p.used.set(true));
    }

    /// The name of a `spectrum` parameter given as one string (a named spectrum such as
    /// `metal-Cu-eta`), marking it used; `None` for any other parameter.
    pub fn spectrum_name(&self, name: &str) -> Option<&str> {
        let p = self.list.iter().rev().find(|p| p.name == name)?;
        match &p.values {
            Values::Strs(v) if p.ty == "spectrum" && v.len() == 1 => {
                p.used.set(true);
                Some(&v[0])
            }
            _ => None,
        }
    }

    /// Warns about every parameter that was not read, naming `what` (the directive).
    pub fn finish(&self, r: &mut Reader, what: &str) {
        for p in &self.list {
            if !p.used.get() {
                r.warn(
                    p.loc,
                    format!(
                        "{what}: the parameter \"{} {}\" is not supported; ignored",
                        p.ty, p.name
                    ),
                );
            }
        }
    }
}

fn finite(r: &Reader, loc: Loc, name: &str, x: f64) -> Result<f32, Error> {
    let v = x as f32;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(r.error(
            loc,
            format!("parameter `{name}`: {x} does not fit a 32-bit float"),
        ))
    }
}

/// How values read in a message.
pub fn describe(v: &Values) -> String {
    match v {
        Values::Nums(n) => format!("{} number(s)", n.len()),
        Values::Strs(s) => format!("{} string(s)", s.len()),
        Values::Bools(b) => format!("{} boolean(s)", b.len()),
    }
}

/// Parses a parameter declaration `"type name"` (the quotes already removed).
pub fn declaration(text: &str) -> Option<(String, String)> {
    let mut it = text.split_whitespace();
    let ty = it.next()?;
    let name = it.next()?;
    if it.next().is_some() {
        return None;
    }
    Some((ty.to_string(), name.to_string()))
}

/// The kind of value a declared type holds.
pub fn value_kind(ty: &str) -> Option<&'static str> {
    Some(match ty {
        "float" | "integer" | "rgb" | "color" | "point" | "point2" | "point3" | "vector"
        | "vector2" | "vector3" | "normal" | "normal3" | "blackbody" => "number",
        "string" | "texture" => "string",
        "bool" => "bool",
        "spectrum" => "spectrum",
        _ => return None,
    })
}

/// True if a token may start a value.
pub fn is_value(kind: &Kind) -> bool {
    matches!(kind, Kind::Open | Kind::Num(_))
        || matches!(kind, Kind::Word(w) if w == "true" || w == "false")
}
