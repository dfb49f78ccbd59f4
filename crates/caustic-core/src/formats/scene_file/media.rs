//! Participating media: `[media.NAME]` tables into [`MediumDesc`]s, and the references to
//! them (`[render] medium`, a material's `medium`).

use std::collections::HashMap;

use toml::Spanned;
use toml::de::DeValue;

use super::tables::{GridIn, HomogeneousIn, MEDIUM_TYPES};
use super::values::{Num, Rgb};
use super::{Named, Parser, key_repr};
use crate::desc::MediumDesc;
use crate::desc::limits::{MAX_COORDINATE, MAX_SIGMA};
use crate::formats::{vdb, vol};
use crate::geometry::Bounds;
use crate::medium::{DensityGrid, Grid, Homogeneous, Medium};
use crate::{Color, Result};
use glam::Vec3A;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// The coefficient keys every medium type shares.
struct Coefficients<'m> {
    sigma_a: &'m Option<Spanned<Rgb>>,
    sigma_s: &'m Option<Spanned<Rgb>>,
    albedo: &'m Option<Spanned<Rgb>>,
    mean_free_path: &'m Option<Spanned<Rgb>>,
    g: &'m Option<Spanned<Num>>,
}

impl<'a> Parser<'a> {
    pub(super) fn medium(&self, name: &str, value: Spanned<DeValue<'a>>) -> Result<MediumDesc> {
        let path = format!("media.{}", key_repr(name));
        let p = path.as_str();
        let table_span = value.span();
        let medium = if self.type_of(&value, p, &MEDIUM_TYPES)? == "grid" {
            let m: GridIn = self.de(value, p)?;
            let c = Coefficients {
                sigma_a: &m.sigma_a,
                sigma_s: &m.sigma_s,
                albedo: &m.albedo,
                mean_free_path: &m.mean_free_path,
                g: &m.g,
            };
            let h = self.coefficients(p, &table_span, c)?;
            Medium::Grid(Grid {
                sigma_a: h.sigma_a,
                sigma_s: h.sigma_s,
                phase: h.phase,
                density: Arc::new(self.density_grid(p, &m)?),
            })
        } else {
            let m: HomogeneousIn = self.de(value, p)?;
            let c = Coefficients {
                sigma_a: &m.sigma_a,
                sigma_s: &m.sigma_s,
                albedo: &m.albedo,
                mean_free_path: &m.mean_free_path,
                g: &m.g,
            };
            Medium::Homogeneous(self.coefficients(p, &table_span, c)?)
        };
        Ok(MediumDesc {
            name: name.to_string(),
            medium,
        })
    }

    /// A grid medium's densities: the `.vol` or `.vdb` file `density` names (relative to
    /// the scene file; of a `.vdb`, the float grid `grid_name`), placed in `bounds` (the
    /// file's own box by default), times `density_scale`.
    fn density_grid(&self, p: &str, m: &GridIn) -> Result<DensityGrid> {
        let file = m.density.get_ref();
        let resolved = self.file.parent().unwrap_or(Path::new("")).join(file);
        let bytes = crate::files::read_input_file(&resolved).map_err(|e| {
            let msg = format!(
                "{p}.density: cannot read the density grid \"{file}\" ({}): {e}",
                resolved.display()
            );
            self.error(&m.density.span(), msg)
        })?;
        let grid = if vdb::is_vdb_file(&resolved) {
            let name = m.grid_name.as_ref().map(|n| n.get_ref().as_str());
            let g = vdb::parse_vdb(&bytes, &resolved, name)?;
            vol::VolGrid {
                res: g.res,
                bounds: g.bounds,
                values: g.values,
            }
        } else {
            if let Some(n) = &m.grid_name {
                let msg = format!(
                    "{p}.grid_name picks a grid of a .vdb file; \"{file}\" is a .vol file, \
                     which holds one"
                );
                return Err(self.error(&n.span(), msg));
            }
            vol::parse_vol(&bytes, &resolved)?
        };
        let bounds = match &m.bounds {
            Some(b) => match b.get_ref().as_slice() {
                [lo, hi] => Bounds {
                    min: Vec3A::from(lo.0),
                    max: Vec3A::from(hi.0),
                },
                _ => {
                    let msg = format!(
                        "{p}.bounds must be two corners [[x, y, z], [x, y, z]] (low, then high); \
                         found {} points",
                        b.get_ref().len()
                    );
                    return Err(self.error(&b.span(), msg));
                }
            },
            None => grid.bounds,
        };
        if !DensityGrid::can_span(&bounds) {
            let msg = format!(
                "{p}: the density grid's box must have a positive size on every axis (low \
                 corner below the high one) and corners within {MAX_COORDINATE:e}; it is \
                 {:?} to {:?}{}",
                bounds.min.to_array(),
                bounds.max.to_array(),
                if m.bounds.is_none() {
                    " (from the file)"
                } else {
                    ""
                }
            );
            let span = m.bounds.as_ref().map_or(m.density.span(), |b| b.span());
            return Err(self.error(&span, msg));
        }
        let scale = match &m.density_scale {
            Some(s) if !(s.get_ref().0 >= 0.0 && s.get_ref().0 <= MAX_SIGMA) => {
                let msg = format!(
                    "{p}.density_scale must be from 0 to {MAX_SIGMA:e}; found {}",
                    s.get_ref().0
                );
                return Err(self.error(&s.span(), msg));
            }
            Some(s) => s.get_ref().0,
            None => 1.0,
        };
        let values = grid.values.iter().map(|v| v * scale).collect();
        Ok(DensityGrid::new(bounds, grid.res, values))
    }

    /// A medium's coefficients and phase function: sigma_a and sigma_s, or albedo and
    /// mean_free_path, and g.
    fn coefficients(
        &self,
        p: &str,
        table_span: &Range<usize>,
        m: Coefficients,
    ) -> Result<Homogeneous> {
        let g = match &m.g {
            Some(g) if !(g.get_ref().0 > -1.0 && g.get_ref().0 < 1.0) => {
                let msg = format!(
                    "{p}.g (the Henyey-Greenstein asymmetry) must be between -1 and 1, \
                     exclusive; found {}",
                    g.get_ref().0
                );
                return Err(self.error(&g.span(), msg));
            }
            Some(g) => g.get_ref().0,
            None => 0.0,
        };
        let physical = m.sigma_a.as_ref().or(m.sigma_s.as_ref());
        let artist = m.albedo.as_ref().or(m.mean_free_path.as_ref());
        let h = match (physical, artist) {
            (Some(_), Some(a)) => {
                let msg = format!(
                    "{p}: give either sigma_a and sigma_s, or albedo and mean_free_path, not both"
                );
                return Err(self.error(&a.span(), msg));
            }
            (None, None) => {
                let msg = format!(
                    "{p} has no coefficients: give sigma_a and sigma_s (per unit length), or \
                     albedo and mean_free_path"
                );
                return Err(self.error(table_span, msg));
            }
            (Some(_), None) => {
                let sigma_a = self.sigma(m.sigma_a, &format!("{p}.sigma_a"))?;
                let sigma_s = self.sigma(m.sigma_s, &format!("{p}.sigma_s"))?;
                Homogeneous::new(sigma_a, sigma_s, g)
            }
            (None, Some(given)) => {
                let (Some(albedo), Some(mfp)) = (m.albedo, m.mean_free_path) else {
                    let missing = if m.albedo.is_none() {
                        "albedo"
                    } else {
                        "mean_free_path"
                    };
                    let msg = format!(
                        "{p}: {missing} is missing (albedo and mean_free_path go together)"
                    );
                    return Err(self.error(&given.span(), msg));
                };
                let a = albedo.get_ref().0;
                if let Some(i) = a.iter().position(|x| !(0.0..=1.0).contains(x)) {
                    let msg = format!(
                        "{p}.albedo (the single-scattering albedo) must be in [0, 1] per \
                         channel; channel {} is {}",
                        CHANNELS[i], a[i]
                    );
                    return Err(self.error(&albedo.span(), msg));
                }
                let d = mfp.get_ref().0;
                if let Some(i) = d.iter().position(|x| *x < 1.0 / MAX_SIGMA) {
                    let msg = format!(
                        "{p}.mean_free_path must be at least {:e} per channel (a length > 0); \
                         channel {} is {}",
                        1.0 / MAX_SIGMA,
                        CHANNELS[i],
                        d[i]
                    );
                    return Err(self.error(&mfp.span(), msg));
                }
                Homogeneous::from_albedo(Color::from(a), Color::from(d), g)
            }
        };
        Ok(h)
    }

    /// A coefficient per unit length: >= 0 and at most [`MAX_SIGMA`] per channel; 0 when
    /// absent.
    fn sigma(&self, c: &Option<Spanned<Rgb>>, path: &str) -> Result<Color> {
        let Some(c) = c else {
            return Ok(Color::ZERO);
        };
        let v = c.get_ref().0;
        if let Some(i) = v.iter().position(|x| !(0.0..=MAX_SIGMA).contains(x)) {
            let msg = format!(
                "{path} (per unit length) must be from 0 to {MAX_SIGMA:e} per channel; channel \
                 {} is {}",
                CHANNELS[i], v[i]
            );
            return Err(self.error(&c.span(), msg));
        }
        Ok(c.get_ref().color())
    }

    /// The index of the medium `m` names; `path` is the key that names it.
    pub(super) fn medium_index(
        &self,
        m: &Spanned<String>,
        names: &HashMap<String, usize>,
        path: &str,
    ) -> Result<u32> {
        self.named_index(m, names, path, "", Named::MEDIUM)
    }
}
