//! The tokens of a pbrt-v4 scene file, each located (file and byte offset) for messages.
//!
//! pbrt-v4's file format ("The pbrt-v4 scene description format", pbrt.org): a file is a
//! sequence of tokens separated by white space: quoted strings (`"..."`, with `\"`, `\\`,
//! `\n` and `\t` escapes, on one line), `[` and `]`, `#` comments to the end of the line,
//! and bare words (directive names, numbers, `true`/`false`). Tokenizing never panics and
//! allocates only for what the text holds.

use std::path::{Path, PathBuf};

use crate::{Diagnostic, Error};

/// The longest quoted string or bare word (a file name, a parameter name): longer ones are
/// malformed input, not scenes.
pub const MAX_TOKEN_BYTES: usize = 1 << 16;

/// Where something is: a file of [`Sources`] and a byte offset into its text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Loc {
    /// Index into [`Sources::files`].
    pub file: usize,
    /// Byte offset in that file's text.
    pub offset: usize,
}

/// The text of every file read, for located messages.
#[derive(Debug, Default)]
pub struct Sources {
    /// Path and text of each file, the scene first.
    pub files: Vec<(PathBuf, String)>,
}

impl Sources {
    /// A located error.
    pub fn error(&self, loc: Loc, msg: impl Into<String>) -> Error {
        match self.files.get(loc.file) {
            Some((path, text)) => Diagnostic::at_offset(path, text, loc.offset, msg).into(),
            None => Diagnostic::whole_file(Path::new("<pbrt>"), msg).into(),
        }
    }

    /// `file:line:column` of `loc`, for warnings.
    pub fn at(&self, loc: Loc) -> String {
        match self.files.get(loc.file) {
            Some((path, text)) => {
                let d = Diagnostic::at_offset(path, text, loc.offset, "");
                format!("{}:{}:{}", path.display(), d.line, d.column)
            }
            None => "<pbrt>".into(),
        }
    }
}

/// What a token is.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// A quoted string, escapes resolved.
    Str(String),
    /// A bare word that reads as a number.
    Num(f64),
    /// Any other bare word: a directive, `true`, `false`.
    Word(String),
    /// `[`.
    Open,
    /// `]`.
    Close,
}

/// One token and where it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Token {
    /// Its kind and value.
    pub kind: Kind,
    /// Where it starts.
    pub loc: Loc,
}

impl Token {
    /// How the token reads in a message.
    pub fn describe(&self) -> String {
        match &self.kind {
            Kind::Str(s) => format!("the string \"{}\"", clip(s)),
            Kind::Num(n) => format!("the number {n}"),
            Kind::Word(w) => format!("`{}`", clip(w)),
            Kind::Open => "`[`".into(),
            Kind::Close => "`]`".into(),
        }
    }
}

fn clip(s: &str) -> String {
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

/// The tokens of `text`, the contents of file number `file` of `sources`.
pub fn tokenize(text: &str, file: usize, sources: &Sources) -> Result<Vec<Token>, Error> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let loc = |offset| Loc { file, offset };
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b' ' | b'\t' | b'\r' | b'\n' => i += 1,
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'[' => {
                out.push(Token {
                    kind: Kind::Open,
                    loc: loc(i),
                });
                i += 1;
            }
            b']' => {
                out.push(Token {
                    kind: Kind::Close,
                    loc: loc(i),
                });
                i += 1;
            }
            b'"' => {
                let start = i;
                i += 1;
                let mut s = String::new();
                loop {
                    let Some(&b) = bytes.get(i) else {
                        return Err(sources.error(loc(start), "unterminated string"));
                    };
                    match b {
                        b'"' => {
                            i += 1;
                            break;
                        }
                        b'\n' => {
                            return Err(sources.error(
                                loc(start),
                                "unterminated string (a string ends on its own line)",
                            ));
                        }
                        b'\\' => {
                            let e = bytes.get(i + 1).copied();
                            let ch = match e {
                                Some(b'n') => '\n',
                                Some(b't') => '\t',
                                Some(b'r') => '\r',
                                Some(b'b') => '\u{8}',
                                Some(b'f') => '\u{c}',
                                Some(b'"') => '"',
                                Some(b'\\') => '\\',
                                Some(b'\'') => '\'',
                                _ => {
                                    let msg = "unknown escape in a string: expected \\n, \\t, \
                                               \\r, \\b, \\f, \\\", \\' or \\\\";
                                    return Err(sources.error(loc(i), msg));
                                }
                            };
                            s.push(ch);
                            i += 2;
                        }
                        _ => {
                            // A whole UTF-8 character (the text is valid UTF-8).
                            let ch = text[i..].chars().next().unwrap_or('\u{fffd}');
                            s.push(ch);
                            i += ch.len_utf8();
                        }
                    }
                    if s.len() > MAX_TOKEN_BYTES {
                        let msg = format!("a string longer than {MAX_TOKEN_BYTES} bytes");
                        return Err(sources.error(loc(start), msg));
                    }
                }
                out.push(Token {
                    kind: Kind::Str(s),
                    loc: loc(start),
                });
            }
            _ => {
                let start = i;
                while i < bytes.len() && !b" \t\r\n\"[]#".contains(&bytes[i]) {
                    i += 1;
                }
                if i - start > MAX_TOKEN_BYTES {
                    let msg = format!("a word longer than {MAX_TOKEN_BYTES} bytes");
                    return Err(sources.error(loc(start), msg));
                }
                let word = &text[start..i];
                let numeric = word
                    .as_bytes()
                    .first()
                    .is_some_and(|b| b.is_ascii_digit() || b"+-.".contains(b));
                let kind = if numeric {
                    match word.parse::<f64>() {
                        Ok(n) if n.is_finite() => Kind::Num(n),
                        _ => {
                            let msg = format!("expected a number, found `{}`", clip(word));
                            return Err(sources.error(loc(start), msg));
                        }
                    }
                } else {
                    Kind::Word(word.to_string())
                };
                out.push(Token {
                    kind,
                    loc: loc(start),
                });
            }
        }
    }
    Ok(out)
}
