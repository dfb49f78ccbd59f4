//! The glTF buffers (the GLB binary chunk, data URIs, external files), each checked against
//! its `byteLength`, and the checked bytes of a buffer view.

use super::Importer;
use super::uri::{read_uri, short};
use crate::Result;

impl Importer<'_> {
    /// Reads every buffer; `blob` is the GLB binary chunk, if there is one.
    pub(super) fn load_buffers(&mut self, mut blob: Option<Vec<u8>>) -> Result<()> {
        let dir = self.dir();
        for buffer in self.doc.buffers() {
            let i = buffer.index();
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    self.err(format!(
                        "buffers[{i}] refers to the GLB binary chunk, but there is none"
                    ))
                })?,
                gltf::buffer::Source::Uri(uri) => read_uri(uri, &dir)
                    .map_err(|why| self.err(format!("buffers[{i}] ({}): {why}", short(uri))))?,
            };
            if data.len() < buffer.length() {
                return Err(self.err(format!(
                    "buffers[{i}] holds {} bytes, but its byteLength is {}",
                    data.len(),
                    buffer.length()
                )));
            }
            self.buffers.push(data);
        }
        Ok(())
    }

    /// The bytes of a buffer view, checked against its buffer.
    pub(super) fn view_bytes(&self, view: &gltf::buffer::View, what: &str) -> Result<&[u8]> {
        let b = view.buffer().index();
        let data = &self.buffers[b];
        let (start, len) = (view.offset(), view.length());
        start
            .checked_add(len)
            .filter(|&end| end <= data.len())
            .map(|end| &data[start..end])
            .ok_or_else(|| {
                self.err(format!(
                    "bufferViews[{}] (of {what}) covers bytes {start}..{} of buffers[{b}], which \
                     has {} bytes",
                    view.index(),
                    start.saturating_add(len),
                    data.len()
                ))
            })
    }
}
