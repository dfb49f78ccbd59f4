//! A cursor over a `.vdb` file's bytes whose every read is checked against the bytes left,
//! and whose errors name the file and the byte offset.

use crate::{Diagnostic, Error};
use std::path::Path;

#[derive(Clone)]
pub(super) struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    pub(super) fn new(bytes: &'a [u8], path: &'a Path) -> Self {
        Cursor { bytes, at: 0, path }
    }

    /// The offset of the next byte read.
    pub(super) fn at(&self) -> usize {
        self.at
    }

    pub(super) fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// An error at byte `at`.
    pub(super) fn error_at(&self, at: usize, what: impl std::fmt::Display) -> Error {
        Diagnostic::whole_file(self.path, format!("byte {at}: {what}")).into()
    }

    /// Moves to `to`, an offset the file gave for `what`.
    pub(super) fn seek(&mut self, to: i64, what: &str) -> Result<(), Error> {
        match usize::try_from(to) {
            Ok(to) if to <= self.bytes.len() => {
                self.at = to;
                Ok(())
            }
            _ => Err(self.error_at(
                self.at,
                format!(
                    "{what} is at byte {to}, outside the file of {} bytes",
                    self.bytes.len()
                ),
            )),
        }
    }

    /// The next `n` bytes, which hold `what`.
    pub(super) fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], Error> {
        if n > self.left() {
            return Err(self.error_at(
                self.at,
                format!(
                    "the file ends inside {what} ({n} bytes needed, {} left)",
                    self.left()
                ),
            ));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    pub(super) fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], Error> {
        Ok(self.take(N, what)?.try_into().expect("N bytes"))
    }

    pub(super) fn u8(&mut self, what: &str) -> Result<u8, Error> {
        Ok(self.array::<1>(what)?[0])
    }

    pub(super) fn u32(&mut self, what: &str) -> Result<u32, Error> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    pub(super) fn i32(&mut self, what: &str) -> Result<i32, Error> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    pub(super) fn i64(&mut self, what: &str) -> Result<i64, Error> {
        Ok(i64::from_le_bytes(self.array(what)?))
    }

    pub(super) fn f32(&mut self, what: &str) -> Result<f32, Error> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    pub(super) fn f64(&mut self, what: &str) -> Result<f64, Error> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    pub(super) fn vec3d(&mut self, what: &str) -> Result<[f64; 3], Error> {
        Ok([self.f64(what)?, self.f64(what)?, self.f64(what)?])
    }

    pub(super) fn coord(&mut self, what: &str) -> Result<[i32; 3], Error> {
        Ok([self.i32(what)?, self.i32(what)?, self.i32(what)?])
    }

    /// A string: a 32-bit length, then its bytes (its length checked against the file
    /// before anything is read).
    pub(super) fn string(&mut self, what: &str) -> Result<String, Error> {
        let len = self.u32(what)? as usize;
        let bytes = self.take(len, what)?;
        Ok(String::from_utf8_lossy(bytes).into_owned())
    }

    /// Skips a metadata map: a count, then per entry a name, a type name and a sized value.
    pub(super) fn skip_metadata(&mut self, what: &str) -> Result<(), Error> {
        let count = self.u32(what)?;
        for _ in 0..count {
            // Each entry takes at least 12 bytes: a hostile count runs out of file here.
            self.string(what)?;
            self.string(what)?;
            let size = self.u32(what)? as usize;
            self.take(size, what)?;
        }
        Ok(())
    }
}
