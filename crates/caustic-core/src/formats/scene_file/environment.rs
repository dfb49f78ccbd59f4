//! `[environment]`: an environment map read from an image file (EXR, HDR, PFM or PNG)
//! relative to the scene file, with a scale and a rotation about the up axis.

use std::path::Path;

use super::Parser;
use super::tables::EnvironmentIn;
use crate::Result;
use crate::desc::EnvironmentDesc;

impl Parser<'_> {
    /// The environment map of `[environment]` (its numbers checked before the file is
    /// read): errors about the file point at `file`.
    pub(super) fn environment(&self, e: &EnvironmentIn) -> Result<EnvironmentDesc> {
        let file = e.file.get_ref();
        let resolved = self.file.parent().unwrap_or(Path::new("")).join(file);
        let image_error = |why: String| {
            let msg = format!(
                "environment.file: cannot use the environment map \"{file}\" ({}): {why}",
                resolved.display()
            );
            self.error(&e.file.span(), msg)
        };
        let scale = match &e.scale {
            Some(s) if s.get_ref().0 < 0.0 => {
                let msg = format!(
                    "environment.scale must not be negative, found {}",
                    s.get_ref().0
                );
                return Err(self.error(&s.span(), msg));
            }
            Some(s) => s.get_ref().0,
            None => 1.0,
        };
        let degrees = e.rotate_y.as_ref().map_or(0.0, |r| r.get_ref().0);
        let desc = EnvironmentDesc::from_file(&resolved, scale, degrees).map_err(image_error)?;
        Ok(desc)
    }
}
