//! The XML of a Mitsuba 3 scene as an owned tree: every file read through
//! [`read_input_file`], `<include>` expanded in place, `<default>` values collected and
//! `$name` references in attributes substituted, and every node located (file and byte
//! offset) for messages.
//!
//! Mitsuba 3 docs, "Scene file format": `<default name="spp" value="64"/>` declares a
//! parameter used as `$spp`; `<include filename="..."/>` inserts the children of another
//! file's `<scene>`; relative file names are resolved against the directory of the scene
//! file (and any `<path value="..."/>` folders).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::files::read_input_file;
use crate::{Diagnostic, Error, Result};

/// How deep `<include>` may nest (a file including itself stops here).
pub const MAX_INCLUDE_DEPTH: usize = 16;
/// How deeply elements may nest (Mitsuba scenes need a handful of levels).
pub const MAX_DEPTH: usize = 64;
/// The most XML nodes a scene (with its includes) may have.
pub const MAX_NODES: u32 = 10_000_000;

/// Where something is: a file of [`Sources`] and a byte offset into its text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Loc {
    /// Index into [`Sources::files`].
    pub file: usize,
    /// Byte offset in that file's text.
    pub offset: usize,
}

/// One element of the scene.
#[derive(Debug, Clone)]
pub struct Node {
    /// The tag (`shape`, `bsdf`, `float`, ...).
    pub tag: String,
    /// Attributes in document order, `$` references substituted, with their locations.
    pub attrs: Vec<(String, String, Loc)>,
    /// Child elements (text and comments dropped).
    pub children: Vec<Node>,
    /// Where the element starts.
    pub loc: Loc,
    /// A number unique within the scene (to share what is built once per node).
    pub uid: usize,
}

impl Node {
    /// The value of attribute `name`.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|a| a.0 == name)
            .map(|a| a.1.as_str())
    }

    /// Where attribute `name`'s value is (the element when it has none).
    pub fn attr_loc(&self, name: &str) -> Loc {
        self.attrs
            .iter()
            .find(|a| a.0 == name)
            .map_or(self.loc, |a| a.2)
    }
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
            None => Diagnostic::whole_file(Path::new("<mitsuba>"), msg).into(),
        }
    }

    /// `file:line:column` of `loc`, for warnings.
    pub fn at(&self, loc: Loc) -> String {
        match self.files.get(loc.file) {
            Some((path, text)) => {
                let d = Diagnostic::at_offset(path, text, loc.offset, "");
                format!("{}:{}:{}", path.display(), d.line, d.column)
            }
            None => "<mitsuba>".into(),
        }
    }

    /// The directory of the file of `loc`.
    pub fn dir_of(&self, loc: Loc) -> PathBuf {
        self.files
            .get(loc.file)
            .and_then(|(p, _)| p.parent())
            .unwrap_or(Path::new(""))
            .to_path_buf()
    }

    /// A file name written at `loc`: relative to the file it is written in, else (when
    /// nothing is there) to the scene file's directory, where Mitsuba's file resolver
    /// looks.
    pub fn resolve(&self, loc: Loc, name: &str) -> PathBuf {
        let here = self.dir_of(loc).join(name);
        if here.exists() || loc.file == 0 {
            return here;
        }
        let scene = self.dir_of(Loc::default()).join(name);
        if scene.exists() { scene } else { here }
    }
}

/// Reads the scene at `path`: its `<scene>` element as a tree, with includes expanded.
pub fn read_scene(path: &Path, sources: &mut Sources) -> Result<Node> {
    let mut reader = Reader {
        sources,
        defaults: HashMap::new(),
        next_uid: 0,
        nodes: 0,
    };
    reader.file(path, None, 0)
}

struct Reader<'s> {
    sources: &'s mut Sources,
    defaults: HashMap<String, String>,
    next_uid: usize,
    nodes: u64,
}

impl Reader<'_> {
    /// Reads one file: its root `<scene>` element. `from` is the `<include>` naming it.
    fn file(&mut self, path: &Path, from: Option<Loc>, depth: usize) -> Result<Node> {
        let whole = |sources: &Sources, msg: String| -> Error {
            match from {
                Some(loc) => sources.error(loc, msg),
                None => Diagnostic::whole_file(path, msg).into(),
            }
        };
        if depth > MAX_INCLUDE_DEPTH {
            let msg = format!(
                "includes nest deeper than {MAX_INCLUDE_DEPTH} files (does a file include \
                 itself?)"
            );
            return Err(whole(self.sources, msg));
        }
        let bytes = read_input_file(path).map_err(|e| {
            whole(
                self.sources,
                format!("cannot read \"{}\": {e}", path.display()),
            )
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let msg = format!("\"{}\" is not UTF-8 text (byte {at})", path.display());
            whole(self.sources, msg)
        })?;
        let file = self.sources.files.len();
        self.sources.files.push((path.to_path_buf(), text));
        let node = self.parse(file)?;
        if node.tag != "scene" {
            let msg = format!(
                "expected the root element <scene version=\"3.0.0\">, found <{}>",
                node.tag
            );
            return Err(self.sources.error(node.loc, msg));
        }
        self.expand(node, depth)
    }

    /// Parses file `file` of the sources into a tree.
    fn parse(&mut self, file: usize) -> Result<Node> {
        let text = &self.sources.files[file].1;
        let options = roxmltree::ParsingOptions {
            allow_dtd: false,
            nodes_limit: MAX_NODES,
            ..Default::default()
        };
        let doc = match roxmltree::Document::parse_with_options(text, options) {
            Ok(doc) => doc,
            Err(e) => {
                let pos = e.pos();
                let offset = offset_of(text, pos.row as usize, pos.col as usize);
                let msg = format!("malformed XML: {e}");
                return Err(self.sources.error(Loc { file, offset }, msg));
            }
        };
        self.nodes += doc.descendants().count() as u64;
        if self.nodes > MAX_NODES as u64 {
            let msg = format!("the scene and its includes have more than {MAX_NODES} XML nodes");
            return Err(self.sources.error(Loc { file, offset: 0 }, msg));
        }
        copy(doc.root_element(), file, &mut self.next_uid, 0).map_err(|offset| {
            let msg = format!("elements nest deeper than {MAX_DEPTH} levels");
            self.sources.error(Loc { file, offset }, msg)
        })
    }

    /// Collects `<default>`s, substitutes `$name`s and splices in `<include>`d scenes.
    fn expand(&mut self, mut node: Node, depth: usize) -> Result<Node> {
        // Mitsuba 3: defaults are declared at the top of the scene; a parameter given
        // twice keeps its first value.
        for child in &node.children {
            if child.tag == "default" {
                let (Some(name), Some(value)) = (child.attr("name"), child.attr("value")) else {
                    let msg = "<default> needs a `name` and a `value` attribute";
                    return Err(self.sources.error(child.loc, msg));
                };
                self.defaults
                    .entry(name.to_string())
                    .or_insert_with(|| value.to_string());
            }
        }
        let children = std::mem::take(&mut node.children);
        self.substitute(&mut node)?;
        for mut child in children {
            match child.tag.as_str() {
                "default" => {}
                "include" => {
                    self.substitute(&mut child)?;
                    let Some(name) = child.attr("filename") else {
                        let msg = "<include> needs a `filename` attribute";
                        return Err(self.sources.error(child.loc, msg));
                    };
                    let path = self.sources.resolve(child.loc, name);
                    let included = self.file(&path, Some(child.attr_loc("filename")), depth + 1)?;
                    node.children.extend(included.children);
                }
                _ => {
                    self.substitute_tree(&mut child)?;
                    node.children.push(child);
                }
            }
        }
        Ok(node)
    }

    fn substitute_tree(&mut self, node: &mut Node) -> Result<()> {
        self.substitute(node)?;
        for child in &mut node.children {
            self.substitute_tree(child)?;
        }
        Ok(())
    }

    /// Replaces `$name` in every attribute by the parameter's value.
    fn substitute(&self, node: &mut Node) -> Result<()> {
        for (_, value, loc) in &mut node.attrs {
            if !value.contains('$') {
                continue;
            }
            let mut out = String::new();
            let mut rest = value.as_str();
            while let Some(i) = rest.find('$') {
                out.push_str(&rest[..i]);
                let after = &rest[i + 1..];
                let len = after
                    .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                    .unwrap_or(after.len());
                let name = &after[..len];
                match self.defaults.get(name) {
                    Some(v) => out.push_str(v),
                    None => {
                        let msg = format!(
                            "the parameter `${name}` has no value: declare it with <default \
                             name=\"{name}\" value=\"...\"/>"
                        );
                        return Err(self.sources.error(*loc, msg));
                    }
                }
                rest = &after[len..];
            }
            out.push_str(rest);
            *value = out;
        }
        Ok(())
    }
}

/// The byte offset of 1-based `row` and `col` (in characters) of `text`.
fn offset_of(text: &str, row: usize, col: usize) -> usize {
    let mut offset = 0;
    for (i, line) in text.split('\n').enumerate() {
        if i + 1 == row {
            return offset
                + line
                    .char_indices()
                    .nth(col.saturating_sub(1))
                    .map_or(line.len(), |(j, _)| j);
        }
        offset += line.len() + 1;
    }
    text.len()
}

/// An owned copy of `node` and its element children; `Err` with the offset of an element
/// nested deeper than [`MAX_DEPTH`].
fn copy(
    node: roxmltree::Node,
    file: usize,
    uid: &mut usize,
    depth: usize,
) -> std::result::Result<Node, usize> {
    if depth > MAX_DEPTH {
        return Err(node.range().start);
    }
    let attrs = node
        .attributes()
        .map(|a| {
            let loc = Loc {
                file,
                offset: a.range_value().start,
            };
            (a.name().to_string(), a.value().to_string(), loc)
        })
        .collect();
    *uid += 1;
    let me = *uid;
    Ok(Node {
        tag: node.tag_name().name().to_string(),
        attrs,
        children: node
            .children()
            .filter(|c| c.is_element())
            .map(|c| copy(c, file, uid, depth + 1))
            .collect::<std::result::Result<_, _>>()?,
        loc: Loc {
            file,
            offset: node.range().start,
        },
        uid: me,
    })
}
