//! The corpus of bad inputs (`tests/corpus` at the repository's root): the first line of
//! each file, `# expect: [FILE:]LINE:COLUMN message fragment`, says where its error must be
//! reported. Shared by the library's tests and the command line's (`hostile.rs` includes
//! this file by path).

use std::path::{Path, PathBuf};

/// The folder `sub` of the corpus.
pub fn corpus(sub: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("tests/corpus")
        .join(sub)
}

/// The files of `dir` with extension `ext`, sorted.
pub fn files_with_extension(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    files
}

/// Where a corpus file's error must be reported, and what its message must contain.
pub struct Expectation {
    /// The file the error is in, when it is not the corpus file itself (an MTL library).
    pub file: Option<String>,
    /// 1-based line; 0 for the whole file.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// A part of the message.
    pub fragment: String,
}

/// The expectation on the first line of `path` (read as lossy UTF-8: some files are not).
pub fn expectation(path: &Path) -> Expectation {
    let text = String::from_utf8_lossy(&std::fs::read(path).unwrap()).into_owned();
    let expect = text
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("# expect: "))
        .unwrap_or_else(|| panic!("{}: no `# expect:` line", path.display()));
    parse_expectation(expect)
}

/// An expectation written `[FILE:]LINE:COLUMN message fragment`.
pub fn parse_expectation(expect: &str) -> Expectation {
    let (pos, fragment) = expect.split_once(' ').unwrap_or((expect, ""));
    let parts: Vec<&str> = pos.split(':').collect();
    let (file, line, column) = match parts[..] {
        [line, column] => (None, line, column),
        [file, line, column] => (Some(file.to_string()), line, column),
        _ => panic!("bad expectation {expect:?}"),
    };
    Expectation {
        file,
        line: line.parse().unwrap(),
        column: column.parse().unwrap(),
        fragment: fragment.to_string(),
    }
}
