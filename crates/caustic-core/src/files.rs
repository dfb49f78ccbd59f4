//! Files in and out: inputs are read only when they are regular files, outputs are written
//! whole or not at all. Everything that reads a scene, a model, a texture or a render state
//! and everything that writes an image or a state goes through here.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::Error;

/// Reads a whole input file (a scene, a model, a render state). Only regular files (and
/// directories, which fail with the usual error) are opened: a device such as `/dev/zero`
/// never ends and a FIFO may block forever, so they are refused.
pub fn read_input_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() && !meta.is_dir() {
        let msg = "not a regular file (a device, pipe or socket cannot be read as one)";
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, msg));
    }
    std::fs::read(path)
}

/// Makes temporary file names unique within the process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes a file through a temporary sibling that is synced and renamed over `path`, so
/// that a reader never sees a half-written file and a crash never leaves a truncated one.
pub fn atomic_write(
    path: &Path,
    encode: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> crate::Result<()> {
    let output_error = |source: io::Error| Error::Output {
        path: path.to_path_buf(),
        source,
    };
    let Some(name) = path.file_name() else {
        return Err(output_error(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path does not name a file",
        )));
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let temp = dir.join(format!(
        ".{}.tmp-{}-{n}",
        name.to_string_lossy(),
        std::process::id()
    ));

    let file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temp)
        .map_err(output_error)?;
    let result = (|| {
        let mut w = BufWriter::new(file);
        encode(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&temp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&temp);
        return Err(output_error(e));
    }
    // Make the rename itself durable where the platform allows syncing a directory.
    #[cfg(unix)]
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
