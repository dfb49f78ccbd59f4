//! Errors the library returns. Bad user input is a [`Diagnostic`] (the CLI exits 2);
//! anything else is an internal failure (exit 1).

use std::fmt;
use std::path::{Path, PathBuf};

/// A problem with something the user wrote or loaded, located in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The file the problem is in (or the command line, shown as `<command line>`).
    pub file: PathBuf,
    /// 1-based line; 0 when the problem concerns the whole file.
    pub line: usize,
    /// 1-based column; 0 when unknown.
    pub column: usize,
    /// What is wrong and what was expected.
    pub message: String,
    /// The offending source line, shown under the message when known.
    pub source_line: Option<String>,
}

impl Diagnostic {
    /// A problem with the whole file (unreadable, missing, not UTF-8, ...).
    pub fn whole_file(file: &Path, message: impl Into<String>) -> Self {
        Diagnostic {
            file: file.to_path_buf(),
            line: 0,
            column: 0,
            message: message.into(),
            source_line: None,
        }
    }

    /// A problem at a byte offset of `text`, the contents of `file`.
    pub fn at_offset(file: &Path, text: &str, offset: usize, message: impl Into<String>) -> Self {
        let offset = offset.min(text.len());
        let before = &text[..floor_char_boundary(text, offset)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        let source_line = text[line_start..].lines().next().map(str::to_string);
        Diagnostic {
            file: file.to_path_buf(),
            line,
            column,
            message: message.into(),
            source_line,
        }
    }

    /// A problem with a command-line argument.
    pub fn command_line(message: impl Into<String>) -> Self {
        Diagnostic::whole_file(Path::new("<command line>"), message)
    }
}

fn floor_char_boundary(text: &str, mut offset: usize) -> usize {
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
            if self.column > 0 {
                write!(f, ":{}", self.column)?;
            }
        }
        write!(f, ": error: {}", self.message)?;
        if let Some(src) = &self.source_line {
            let src: String = src.chars().take(200).collect();
            write!(f, "\n    | {src}")?;
            if self.column > 0 {
                let pad = " ".repeat(self.column.saturating_sub(1).min(200));
                write!(f, "\n    | {pad}^")?;
            }
        }
        Ok(())
    }
}

/// Everything that can go wrong in the library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input from the user: a scene, a model, a flag. Exit code 2.
    #[error("{0}")]
    Input(Box<Diagnostic>),
    /// Writing an output failed (a path the user gave). Exit code 2.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file that could not be written.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A bug or an unexpected condition inside caustic. Exit code 1.
    #[error("internal error: {0}")]
    Internal(String),
}

impl From<Diagnostic> for Error {
    fn from(d: Diagnostic) -> Self {
        Error::Input(Box::new(d))
    }
}

impl Error {
    /// The process exit code this error maps to.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) | Error::Output { .. } => 2,
            Error::Internal(_) => 1,
        }
    }
}

/// Result with the library's error.
pub type Result<T> = std::result::Result<T, Error>;
