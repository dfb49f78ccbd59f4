//! The token stream of a scene and its included files, read directive by directive: the
//! directive's name, its positional arguments (strings and numbers, as each directive
//! takes them) and its parameter list.

use std::path::{Path, PathBuf};

use super::params::{self, Param, Params, Values};
use super::tokens::{self, Kind, Loc, Sources, Token};
use crate::files::read_input_file;
use crate::{Diagnostic, Error, Result};

/// How deep `Include` and `Import` may nest (a file including itself stops here).
pub const MAX_INCLUDE_DEPTH: usize = 16;

/// The most values one parameter may hold: larger lists are rejected before they grow
/// further (2^28 numbers is 2 GiB of f64).
pub const MAX_VALUES: usize = 1 << 28;

/// Tokens of the files being read, innermost include last.
pub struct Parser {
    /// Every file read, for messages.
    pub sources: Sources,
    stack: Vec<(Vec<Token>, usize)>,
    /// The directory of the scene file: pbrt-v4 resolves every relative file name (includes,
    /// meshes, images) against it.
    pub dir: PathBuf,
    /// Where the last token read ends up being (for "expected ... at the end of the file").
    last: Loc,
}

/// Reads the whole of `path` as UTF-8 text.
fn read_text(path: &Path) -> std::result::Result<String, String> {
    let bytes = read_input_file(path).map_err(|e| e.to_string())?;
    if bytes.contains(&0) {
        return Err("the file holds binary data (a NUL byte), not pbrt text".into());
    }
    String::from_utf8(bytes).map_err(|e| format!("the file is not UTF-8 text ({e})"))
}

impl Parser {
    /// A parser at the start of the scene file `path`.
    pub fn open(path: &Path) -> Result<Parser> {
        let text = read_text(path).map_err(|e| {
            Diagnostic::whole_file(path, format!("cannot read the pbrt scene: {e}"))
        })?;
        let mut sources = Sources::default();
        sources.files.push((path.to_path_buf(), text));
        let tokens = tokens::tokenize(&sources.files[0].1, 0, &sources)?;
        Ok(Parser {
            sources,
            stack: vec![(tokens, 0)],
            dir: path.parent().unwrap_or(Path::new("")).to_path_buf(),
            last: Loc::default(),
        })
    }

    /// A path written in the scene, resolved against the scene file's directory.
    pub fn resolve(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Continues with the tokens of `name` (an `Include` at `loc`), then returns here.
    pub fn include(&mut self, name: &str, loc: Loc) -> Result<()> {
        if self.stack.len() > MAX_INCLUDE_DEPTH {
            let msg = format!(
                "includes nest deeper than {MAX_INCLUDE_DEPTH} levels (does a file include itself?)"
            );
            return Err(self.sources.error(loc, msg));
        }
        let path = self.resolve(name);
        let text = read_text(&path).map_err(|e| {
            self.sources
                .error(loc, format!("cannot include \"{}\": {e}", path.display()))
        })?;
        let file = self.sources.files.len();
        self.sources.files.push((path, text));
        let tokens = tokens::tokenize(&self.sources.files[file].1, file, &self.sources)?;
        self.stack.push((tokens, 0));
        Ok(())
    }

    /// The next token, without taking it.
    pub fn peek(&mut self) -> Option<&Token> {
        loop {
            let (tokens, i) = self.stack.last()?;
            if *i < tokens.len() {
                break;
            }
            if self.stack.len() == 1 {
                return None;
            }
            self.stack.pop();
        }
        let (tokens, i) = self.stack.last()?;
        tokens.get(*i)
    }

    /// Takes the next token.
    pub fn take(&mut self) -> Option<Token> {
        self.peek()?;
        let (tokens, i) = self.stack.last_mut()?;
        let t = tokens.get(*i).cloned();
        *i += 1;
        if let Some(t) = &t {
            self.last = t.loc;
        }
        t
    }

    fn unexpected(&self, found: Option<&Token>, what: &str) -> Error {
        match found {
            Some(t) => self
                .sources
                .error(t.loc, format!("expected {what}, found {}", t.describe())),
            None => self.sources.error(
                self.last,
                format!("expected {what}, found the end of the file"),
            ),
        }
    }

    /// The next directive's name and location, or `None` at the end of the scene.
    pub fn directive(&mut self) -> Result<Option<(String, Loc)>> {
        match self.take() {
            None => Ok(None),
            Some(Token {
                kind: Kind::Word(w),
                loc,
            }) => Ok(Some((w, loc))),
            Some(t) => Err(self.unexpected(Some(&t), "a directive (Shape, Material, LookAt, ...)")),
        }
    }

    /// A quoted string argument.
    pub fn string(&mut self, what: &str) -> Result<(String, Loc)> {
        match self.take() {
            Some(Token {
                kind: Kind::Str(s),
                loc,
            }) => Ok((s, loc)),
            t => Err(self.unexpected(t.as_ref(), what)),
        }
    }

    /// A quoted string argument if one follows (`MediumInterface`'s optional second).
    pub fn optional_string(&mut self) -> Option<(String, Loc)> {
        if matches!(self.peek(), Some(Token { kind: Kind::Str(s), .. }) if params::declaration(s).is_none())
        {
            return self.string("").ok();
        }
        None
    }

    /// `n` numbers, bare or in brackets (`Transform [ ... ]`).
    pub fn numbers(&mut self, n: usize, what: &str) -> Result<Vec<f64>> {
        let bracketed = matches!(
            self.peek(),
            Some(Token {
                kind: Kind::Open,
                ..
            })
        );
        if bracketed {
            self.take();
        }
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            match self.take() {
                Some(Token {
                    kind: Kind::Num(x), ..
                }) => out.push(x),
                t => {
                    let msg = format!("{what} (number {} of {n})", k + 1);
                    return Err(self.unexpected(t.as_ref(), &msg));
                }
            }
        }
        if bracketed {
            match self.take() {
                Some(Token {
                    kind: Kind::Close, ..
                }) => {}
                t => return Err(self.unexpected(t.as_ref(), &format!("`]` after {n} numbers"))),
            }
        }
        Ok(out)
    }

    /// A bare word argument (`ActiveTransform StartTime`).
    pub fn word(&mut self, what: &str) -> Result<(String, Loc)> {
        match self.take() {
            Some(Token {
                kind: Kind::Word(w),
                loc,
            }) => Ok((w, loc)),
            t => Err(self.unexpected(t.as_ref(), what)),
        }
    }

    /// The parameter list that follows (possibly empty); `loc` is the directive's.
    pub fn params(&mut self, loc: Loc) -> Result<Params> {
        let mut list = Vec::new();
        while let Some(Token {
            kind: Kind::Str(decl),
            loc: decl_loc,
        }) = self.peek().cloned()
        {
            self.take();
            let Some((ty, name)) = params::declaration(&decl) else {
                let msg = format!(
                    "expected a parameter declaration \"type name\" (such as \"float radius\"), \
                     found \"{decl}\""
                );
                return Err(self.sources.error(decl_loc, msg));
            };
            let Some(kind) = params::value_kind(&ty) else {
                let msg = format!(
                    "unknown parameter type `{ty}`: expected integer, float, point2, vector2, \
                     point3, vector3, normal, rgb, spectrum, blackbody, bool, string or texture"
                );
                return Err(self.sources.error(decl_loc, msg));
            };
            let values = self.values(&ty, &name, kind, decl_loc)?;
            list.push(Param {
                ty,
                name,
                values,
                loc: decl_loc,
                used: std::cell::Cell::new(false),
            });
        }
        Ok(Params { list, loc })
    }

    /// The value of one parameter: one item or a bracketed list.
    fn values(&mut self, ty: &str, name: &str, kind: &str, decl: Loc) -> Result<Values> {
        let mut items = Vec::new();
        match self.peek().map(|t| t.kind.clone()) {
            Some(Kind::Open) => {
                self.take();
                loop {
                    match self.take() {
                        Some(Token {
                            kind: Kind::Close, ..
                        }) => break,
                        Some(
                            t @ Token {
                                kind: Kind::Num(_) | Kind::Str(_) | Kind::Word(_),
                                ..
                            },
                        ) => {
                            if items.len() >= MAX_VALUES {
                                let msg =
                                    format!("parameter `{name}` has more than {MAX_VALUES} values");
                                return Err(self.sources.error(decl, msg));
                            }
                            items.push(t);
                        }
                        t => {
                            let msg = format!("a value of `{ty} {name}` or `]`");
                            return Err(self.unexpected(t.as_ref(), &msg));
                        }
                    }
                }
            }
            Some(Kind::Num(_) | Kind::Str(_) | Kind::Word(_)) => {
                let t = self
                    .take()
                    .ok_or_else(|| self.unexpected(None, "a value"))?;
                items.push(t);
            }
            _ => {
                let t = self.take();
                return Err(self.unexpected(t.as_ref(), &format!("a value for `{ty} {name}`")));
            }
        }
        let wrong = |p: &Parser, t: &Token, want: &str| {
            p.sources.error(
                t.loc,
                format!(
                    "parameter `{ty} {name}`: expected {want}, found {}",
                    t.describe()
                ),
            )
        };
        match kind {
            "number" => items
                .iter()
                .map(|t| match t.kind {
                    Kind::Num(x) if ty == "integer" && x.fract() != 0.0 => {
                        Err(wrong(self, t, "an integer"))
                    }
                    Kind::Num(x) => Ok(x),
                    _ => Err(wrong(self, t, "a number")),
                })
                .collect::<Result<Vec<_>>>()
                .map(Values::Nums),
            "string" => items
                .iter()
                .map(|t| match &t.kind {
                    Kind::Str(s) => Ok(s.clone()),
                    _ => Err(wrong(self, t, "a quoted string")),
                })
                .collect::<Result<Vec<_>>>()
                .map(Values::Strs),
            "bool" => items
                .iter()
                .map(|t| match &t.kind {
                    Kind::Str(s) | Kind::Word(s) if s == "true" => Ok(true),
                    Kind::Str(s) | Kind::Word(s) if s == "false" => Ok(false),
                    _ => Err(wrong(self, t, "true or false")),
                })
                .collect::<Result<Vec<_>>>()
                .map(Values::Bools),
            // A spectrum: wavelength-value pairs, or one string (a named spectrum or a
            // file).
            _ => {
                if items.iter().all(|t| matches!(t.kind, Kind::Num(_))) {
                    Ok(Values::Nums(
                        items
                            .iter()
                            .map(|t| if let Kind::Num(x) = t.kind { x } else { 0.0 })
                            .collect(),
                    ))
                } else {
                    items
                        .iter()
                        .map(|t| match &t.kind {
                            Kind::Str(s) => Ok(s.clone()),
                            _ => Err(wrong(self, t, "numbers or one quoted name")),
                        })
                        .collect::<Result<Vec<_>>>()
                        .map(Values::Strs)
                }
            }
        }
    }
}
