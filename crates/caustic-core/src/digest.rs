//! FNV-1a, 64 bits (Fowler, Noll, Vo; the offset basis and prime of the reference): the
//! stable content hash behind [`crate::checkpoint::scene_hash`] and the digests of mesh
//! arrays in a scene description's `Debug` text.

/// A running FNV-1a hash.
pub(crate) struct Fnv1a(pub(crate) u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Hashes `bytes` in.
    pub(crate) fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Hashes 32-bit words in, little-endian.
    pub(crate) fn words(&mut self, words: impl IntoIterator<Item = u32>) {
        for w in words {
            self.bytes(&w.to_le_bytes());
        }
    }
}

impl std::fmt::Write for Fnv1a {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.bytes(s.as_bytes());
        Ok(())
    }
}

/// An array shown by its length and the FNV-1a digest of its contents.
pub(crate) struct ArrayDigest {
    pub(crate) len: usize,
    pub(crate) hash: u64,
}

impl std::fmt::Debug for ArrayDigest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{} items, fnv1a {:016x}]", self.len, self.hash)
    }
}

/// The digest of an array of `len` items whose numbers, as 32-bit words (a float's bit
/// pattern), are `words`.
pub(crate) fn array(len: usize, words: impl IntoIterator<Item = u32>) -> ArrayDigest {
    let mut h = Fnv1a::default();
    h.words(words);
    ArrayDigest { len, hash: h.0 }
}
