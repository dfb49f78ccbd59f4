//! A material's `normal_map` / `normal_scale` and `bump_map` / `bump_scale`: image files
//! relative to the scene file that tilt its shading normal (`texture::ShadingMap`).

use std::path::Path;
use std::sync::Arc;

use toml::Spanned;
use toml::de::DeValue;

use super::Parser;
use super::values::Num;
use crate::Result;
use crate::texture::{BumpMap, ImageData, NormalMap, ShadingMap, Texture, Wrap};

/// The keys, taken out of the material's table before its type's fields are read.
const KEYS: [&str; 4] = ["normal_map", "normal_scale", "bump_map", "bump_scale"];

impl<'a> Parser<'a> {
    /// Takes the shading-map keys out of the material table `value` (at `p`) and reads
    /// them: at most one of the two maps, a scale only beside its map, the image decoded
    /// (errors about it point at the file name).
    pub(super) fn take_shading_map(
        &self,
        value: &mut Spanned<DeValue<'a>>,
        p: &str,
    ) -> Result<Option<ShadingMap>> {
        let DeValue::Table(table) = value.get_mut() else {
            return Ok(None);
        };
        let [normal, normal_scale, bump, bump_scale] = KEYS.map(|k| table.remove(k));
        let file = |v: Spanned<DeValue<'a>>, key: &str| -> Result<Spanned<String>> {
            self.de(v, &format!("{p}.{key}"))
        };
        let scale = |v: Option<Spanned<DeValue<'a>>>, key: &str| -> Result<f32> {
            let Some(v) = v else { return Ok(1.0) };
            let n: Spanned<Num> = self.de(v, &format!("{p}.{key}"))?;
            let s = n.get_ref().0;
            if !s.is_finite() {
                let msg = format!("{p}.{key} must be a finite number, found {s}");
                return Err(self.error(&n.span(), msg));
            }
            Ok(s)
        };
        match (normal, bump) {
            (Some(_), Some(b)) => {
                let msg = format!(
                    "{p}: give either `normal_map` or `bump_map`, not both (both tilt the \
                     shading normal)"
                );
                Err(self.error(&b.span(), msg))
            }
            (Some(n), None) => {
                if let Some(s) = bump_scale {
                    return Err(self.lone_scale(&s, p, "bump_scale", "bump_map"));
                }
                let name = file(n, "normal_map")?;
                let texture = self.map_texture(&name, p, "normal_map")?;
                let scale = scale(normal_scale, "normal_scale")?;
                Ok(Some(ShadingMap::Normal(NormalMap { texture, scale })))
            }
            (None, Some(b)) => {
                if let Some(s) = normal_scale {
                    return Err(self.lone_scale(&s, p, "normal_scale", "normal_map"));
                }
                let name = file(b, "bump_map")?;
                let texture = self.map_texture(&name, p, "bump_map")?;
                let scale = scale(bump_scale, "bump_scale")?;
                Ok(Some(ShadingMap::Bump(BumpMap { texture, scale })))
            }
            (None, None) => match (normal_scale, bump_scale) {
                (Some(s), _) => Err(self.lone_scale(&s, p, "normal_scale", "normal_map")),
                (_, Some(s)) => Err(self.lone_scale(&s, p, "bump_scale", "bump_map")),
                (None, None) => Ok(None),
            },
        }
    }

    fn lone_scale(&self, s: &Spanned<DeValue<'a>>, p: &str, key: &str, map: &str) -> crate::Error {
        self.error(
            &s.span(),
            format!("{p}.{key} scales a `{map}`, and the material has none"),
        )
    }

    /// A map's image, relative to the scene file, read linear (raw values) and repeating.
    fn map_texture(&self, name: &Spanned<String>, p: &str, key: &str) -> Result<Arc<Texture>> {
        let file = name.get_ref();
        let resolved = self.file.parent().unwrap_or(Path::new("")).join(file);
        let image = ImageData::load(&resolved).map_err(|why| {
            let msg = format!(
                "{p}.{key}: cannot use the image \"{file}\" ({}): {why}",
                resolved.display()
            );
            self.error(&name.span(), msg)
        })?;
        Ok(Arc::new(Texture::new(
            Arc::new(image),
            false,
            [Wrap::Repeat; 2],
        )))
    }
}
