//! Line splitting and number parsing shared by the OBJ and MTL readers, with the byte
//! offset of every token kept so that each problem names its line and column.

use std::path::Path;

use crate::{Diagnostic, Error, Result};

/// Checks that `bytes` (the contents of `path`, a `what` file) are UTF-8; the error points
/// at the line and column of the first bad byte.
pub(super) fn utf8<'a>(bytes: &'a [u8], path: &Path, what: &str) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        // The line itself cannot be shown: it is not text.
        let at = e.valid_up_to();
        let valid = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        let msg = format!("the {what} file is not UTF-8 text");
        let mut d = Diagnostic::at_offset(path, valid, at, msg);
        d.source_line = None;
        d.into()
    })
}

/// Lines of `text` with the byte offset where each starts, `\r` and comments removed:
/// the lines `text.split('\n')` gives, found by `memchr` (SIMD), as is each line's `#`. The
/// `char` searches of `str::split` and `str::find` were a fifth of the instructions of
/// loading a million-triangle OBJ (callgrind).
pub(super) fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let bytes = text.as_bytes();
    let mut start = 0;
    let mut done = false;
    std::iter::from_fn(move || {
        if done {
            return None;
        }
        let at = start;
        let end = match memchr::memchr(b'\n', &bytes[at..]) {
            Some(i) => {
                start = at + i + 1;
                at + i
            }
            None => {
                done = true;
                bytes.len()
            }
        };
        // `\n` and `#` are never inside a multi-byte character: the cuts are boundaries.
        let raw = &text[at..end];
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        let line = memchr::memchr(b'#', line.as_bytes()).map_or(line, |i| &line[..i]);
        Some((at, line))
    })
}

/// One line split into its keyword and arguments, with absolute byte offsets.
pub(super) struct Line<'a> {
    at: usize,
    text: &'a str,
    /// The first word.
    pub keyword: &'a str,
    /// Where the first word starts.
    pub keyword_at: usize,
    /// The other words and where each starts.
    pub args: Vec<(usize, &'a str)>,
}

impl<'a> Line<'a> {
    /// Splits the line `text` that starts at byte `at`; `None` for a blank line.
    pub fn split(at: usize, text: &'a str) -> Option<Self> {
        Self::split_reusing(at, text, Vec::new()).ok()
    }

    /// [`split`](Self::split) with `args` (emptied) holding the arguments, so that a loop
    /// over millions of lines allocates once; a blank line gives `args` back. Take the
    /// buffer back from [`args`](Self::args) for the next line.
    pub fn split_reusing(
        at: usize,
        text: &'a str,
        mut args: Vec<(usize, &'a str)>,
    ) -> std::result::Result<Self, Vec<(usize, &'a str)>> {
        args.clear();
        let offset = |t: &str| at + (t.as_ptr() as usize - text.as_ptr() as usize);
        if !ascii_words(text, |t| args.push((offset(t), t))) {
            args.clear();
            args.extend(text.split_whitespace().map(|t| (offset(t), t)));
        }
        if args.is_empty() {
            return Err(args);
        }
        let (keyword_at, keyword) = args.remove(0);
        Ok(Line {
            at,
            text,
            keyword,
            keyword_at,
            args,
        })
    }

    /// The rest of the line after the keyword, trimmed (names may hold spaces), and its
    /// offset.
    pub fn rest(&self) -> (usize, &'a str) {
        let after = &self.text[self.keyword_at - self.at + self.keyword.len()..];
        let trimmed = after.trim_start();
        let offset = self.at + (self.text.len() - trimmed.len());
        (offset, trimmed.trim_end())
    }

    /// The offset just past the line's last character.
    pub fn end(&self) -> usize {
        self.at + self.text.len()
    }
}

/// Calls `word` with each word of `text`, split where `str::split_whitespace` splits ASCII
/// text (space, tab, line feed, vertical tab, form feed, carriage return), byte by byte:
/// the `char` decoding of the general split was a tenth of loading a million-triangle
/// OBJ. False, part way, if `text` is not ASCII (a byte of another character is never a
/// space, so it shows up in a word): the caller then splits it the general way.
#[inline]
fn ascii_words<'a>(text: &'a str, mut word: impl FnMut(&'a str)) -> bool {
    let is_space = |b: u8| matches!(b, b' ' | b'\t' | b'\n' | b'\x0b' | b'\x0c' | b'\r');
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        while i < bytes.len() && is_space(bytes[i]) {
            i += 1;
        }
        let start = i;
        let mut high = 0u8;
        while i < bytes.len() && !is_space(bytes[i]) {
            high |= bytes[i];
            i += 1;
        }
        if high >= 0x80 {
            return false;
        }
        if i > start {
            // Both ends are ASCII bytes, so character boundaries.
            word(&text[start..i]);
        }
    }
    true
}

/// Parses every token of `args` as a finite `f32`; `err` makes the error at a token.
pub(super) fn numbers(
    args: &[(usize, &str)],
    err: &impl Fn(usize, String) -> Error,
) -> Result<Vec<f32>> {
    args.iter().map(|&(at, t)| number(at, t, err)).collect()
}

/// [`numbers`] of the first `N` tokens of `args` (which has at least `N`), without
/// allocating: the OBJ scanner calls it for every vertex.
pub(super) fn first_numbers<const N: usize>(
    args: &[(usize, &str)],
    err: &impl Fn(usize, String) -> Error,
) -> Result<[f32; N]> {
    let mut out = [0.0; N];
    for (x, &(at, t)) in out.iter_mut().zip(args) {
        *x = number(at, t, err)?;
    }
    Ok(out)
}

/// The token `t` at byte `at` as a finite `f32`.
fn number(at: usize, t: &str, err: &impl Fn(usize, String) -> Error) -> Result<f32> {
    match t.parse::<f32>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(err(at, format!("expected a finite number, found `{t}`"))),
        Err(_) => Err(err(at, format!("expected a number, found `{t}`"))),
    }
}

/// Where a diagnostic points, as `file:line:column`, for warnings.
pub(super) fn location(d: &Diagnostic) -> String {
    if d.line > 0 {
        format!("{}:{}:{}", d.file.display(), d.line, d.column)
    } else {
        d.file.display().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(text: &str) -> Vec<(usize, &str)> {
        Line::split(0, text)
            .map(|l| {
                [(l.keyword_at, l.keyword)]
                    .into_iter()
                    .chain(l.args)
                    .collect()
            })
            .unwrap_or_default()
    }

    fn general(text: &str) -> Vec<(usize, &str)> {
        text.split_whitespace()
            .map(|t| (t.as_ptr() as usize - text.as_ptr() as usize, t))
            .collect()
    }

    #[test]
    fn ascii_lines_split_where_split_whitespace_splits() {
        for b in 0u8..128 {
            let c = b as char;
            for text in [
                format!("v{c}1{c}{c}2"),
                format!("{c}f 1/2{c}3"),
                format!("{c}"),
                format!("g a{c}"),
            ] {
                assert_eq!(words(&text), general(&text), "byte {b:#04x} in {text:?}");
            }
        }
    }

    #[test]
    fn lines_are_those_of_split_with_comments_and_returns_removed() {
        let texts = [
            "",
            "\n",
            "v 1 2 3",
            "v 1 2 3\n",
            "v 1 2 3\r\nf 1 2 3 # a face\n\n#only\r\n\u{e9}# x\r",
            "a\r\r\nb#c#d\n#\n",
        ];
        for text in texts {
            let mut start = 0;
            let expected: Vec<(usize, &str)> = text
                .split('\n')
                .map(|raw| {
                    let at = start;
                    start += raw.len() + 1;
                    let line = raw.strip_suffix('\r').unwrap_or(raw);
                    (at, line.find('#').map_or(line, |i| &line[..i]))
                })
                .collect();
            assert_eq!(lines(text).collect::<Vec<_>>(), expected, "{text:?}");
        }
    }

    #[test]
    fn non_ascii_lines_split_on_unicode_spaces_too() {
        let text = "v 1\u{3000}2\u{a0}3 é";
        assert_eq!(words(text), general(text));
        assert_eq!(words(text).len(), 5);
    }
}
