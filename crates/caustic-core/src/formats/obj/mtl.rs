//! MTL libraries read into [`MtlMaterial`]s, each statement checked (a problem is a
//! [`Diagnostic`] at its line and column in the MTL file). Statements before the first
//! `newmtl` are checked and belong to no material; when a statement comes twice in one
//! material, the last one counts.

use std::path::{Path, PathBuf};
use std::rc::Rc;

use super::text::{Line, lines, numbers, utf8};
use crate::files::read_input_file;
use crate::{Diagnostic, Error, Result};

/// An MTL file's path and text, shared by its materials for their messages.
pub(super) type Source = Rc<(PathBuf, String)>;

/// One `newmtl` and the statements of it that caustic reads.
#[derive(Debug)]
pub(super) struct MtlMaterial {
    pub name: String,
    /// The file the material is defined in.
    pub source: Source,
    /// Where its `newmtl`, last `Kd` and last `Ke` are, for messages.
    pub newmtl_at: usize,
    pub kd_at: Option<usize>,
    pub ke_at: Option<usize>,
    pub kd: Option<[f32; 3]>,
    pub ks: Option<[f32; 3]>,
    pub ke: Option<[f32; 3]>,
    pub ns: Option<f32>,
    pub ni: Option<f32>,
    pub d: Option<f32>,
    pub tr: Option<f32>,
    /// `Tf`: one number or three.
    pub tf: Option<Vec<f32>>,
    pub illum: Option<u8>,
    /// The text after `map_Kd`, `map_d` and `map_Ke`: a file name, perhaps after options.
    pub map_kd: Option<String>,
    pub map_d: Option<String>,
    pub map_ke: Option<String>,
}

impl MtlMaterial {
    fn new(name: &str, source: &Source, newmtl_at: usize) -> Self {
        MtlMaterial {
            name: name.to_string(),
            source: source.clone(),
            newmtl_at,
            kd_at: None,
            ke_at: None,
            kd: None,
            ks: None,
            ke: None,
            ns: None,
            ni: None,
            d: None,
            tr: None,
            tf: None,
            illum: None,
            map_kd: None,
            map_d: None,
            map_ke: None,
        }
    }
}

/// Reads the library (or libraries, when the name is a list) of one `mtllib` line of the
/// OBJ file `obj_path` (text `obj_text`): `name` and the offset `at` of the name there,
/// resolved against `dir`.
pub(super) fn load_libraries(
    dir: &Path,
    (name, at): &(String, usize),
    obj_text: &str,
    obj_path: &Path,
) -> Result<Vec<MtlMaterial>> {
    let whole = dir.join(name);
    let files: Vec<PathBuf> = if whole.is_file() || !name.contains(char::is_whitespace) {
        vec![whole]
    } else {
        name.split_whitespace().map(|n| dir.join(n)).collect()
    };
    let mut materials = Vec::new();
    for file in files {
        let bytes = read_input_file(&file).map_err(|e| {
            let msg = format!("cannot read the MTL file {}: {e}", file.display());
            Diagnostic::at_offset(obj_path, obj_text, *at, msg)
        })?;
        let text = utf8(&bytes, &file, "MTL")?.to_string();
        materials.extend(read_mtl(&Rc::new((file, text)))?);
    }
    Ok(materials)
}

/// The materials of one MTL file.
fn read_mtl(source: &Source) -> Result<Vec<MtlMaterial>> {
    let (path, text) = (&source.0, source.1.as_str());
    let err =
        |at: usize, msg: String| -> Error { Diagnostic::at_offset(path, text, at, msg).into() };
    let mut materials: Vec<MtlMaterial> = Vec::new();
    for (line_at, raw) in lines(text) {
        let Some(line) = Line::split(line_at, raw) else {
            continue;
        };
        let (kw, kw_at, args) = (line.keyword, line.keyword_at, &line.args);
        if kw == "newmtl" {
            if args.is_empty() {
                return Err(err(kw_at, "`newmtl` needs a name".into()));
            }
            materials.push(MtlMaterial::new(line.rest().1, source, kw_at));
            continue;
        }
        // Checked whether or not a material is open.
        let value = match kw {
            "Ka" | "Kd" | "Ks" | "Ke" => {
                if args.len() < 3 {
                    return Err(err(kw_at, format!("expected three numbers `{kw} r g b`")));
                }
                let v = numbers(&args[..3], &err)?;
                Value::Rgb([v[0], v[1], v[2]])
            }
            "Tf" => {
                if !matches!(args.len(), 1 | 3) {
                    return Err(err(kw_at, "expected `Tf r g b` (or `Tf x`)".into()));
                }
                Value::List(numbers(args, &err)?)
            }
            "Ns" | "Ni" | "d" | "Tr" => {
                if args.is_empty() {
                    return Err(err(kw_at, format!("expected a number after `{kw}`")));
                }
                Value::Number(numbers(&args[..1], &err)?[0])
            }
            "illum" => match args.first().map(|(_, t)| t.parse::<u8>()) {
                Some(Ok(model)) => Value::Illum(model),
                _ => {
                    let msg = "expected an illumination model number after `illum`";
                    return Err(err(kw_at, msg.into()));
                }
            },
            k if k.starts_with("map_") || k == "bump" => {
                if args.is_empty() {
                    return Err(err(kw_at, format!("`{kw}` needs a file name")));
                }
                Value::Text(line.rest().1.to_string())
            }
            _ => continue,
        };
        let Some(m) = materials.last_mut() else {
            continue;
        };
        match (kw, value) {
            ("Kd", Value::Rgb(c)) => (m.kd, m.kd_at) = (Some(c), Some(kw_at)),
            ("Ks", Value::Rgb(c)) => m.ks = Some(c),
            ("Ke", Value::Rgb(c)) => (m.ke, m.ke_at) = (Some(c), Some(kw_at)),
            ("Tf", Value::List(v)) => m.tf = Some(v),
            ("Ns", Value::Number(x)) => m.ns = Some(x),
            ("Ni", Value::Number(x)) => m.ni = Some(x),
            ("d", Value::Number(x)) => m.d = Some(x),
            ("Tr", Value::Number(x)) => m.tr = Some(x),
            ("illum", Value::Illum(model)) => m.illum = Some(model),
            ("map_Kd", Value::Text(s)) => m.map_kd = Some(s),
            ("map_d", Value::Text(s)) => m.map_d = Some(s),
            ("map_Ke", Value::Text(s)) => m.map_ke = Some(s),
            // `Ka`, `map_Ka`, `map_Ks`, `bump`, ...: checked, not used.
            _ => {}
        }
    }
    Ok(materials)
}

/// The value of one MTL statement.
enum Value {
    Rgb([f32; 3]),
    List(Vec<f32>),
    Number(f32),
    Illum(u8),
    Text(String),
}
