//! Blosc 1 frames with LZ4 inside, the compression OpenVDB writes by default (its
//! `bloscToStream`: c-blosc's `lz4` codec, byte shuffle, one element per value).
//!
//! A frame (c-blosc 1.x, `README_HEADER.rst`): 16 bytes of header, version, codec
//! version, flags, type size, then little-endian 32-bit: bytes decompressed, block
//! size, bytes compressed; unless the frame is a plain copy (flag 2) one 32-bit start per
//! block follows, and each block is `typesize` streams (one when flag 0x10 says so, and
//! for the short last block), each a 32-bit length and an LZ4 block (or the stream raw when
//! its length equals the stream's). Flag 1 shuffles bytes: a block holds byte 0 of every
//! element, then byte 1, ... The LZ4 block format is LZ4's `lz4_Block_format.md`.
//!
//! Every length is checked against the frame and the output before it is used; the output
//! is allocated at the size the caller expects, never at a size the frame gives.

/// Flag bits of the header's third byte.
const SHUFFLE: u8 = 0x1;
const MEMCPYED: u8 = 0x2;
const BITSHUFFLE: u8 = 0x4;
const DONT_SPLIT: u8 = 0x10;
/// The codec in the flags' top three bits: 1 is LZ4 (LZ4HC writes the same blocks).
const LZ4_FORMAT: u8 = 1;
const HEADER: usize = 16;

fn u32_at(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]) as usize
}

/// Decompresses a Blosc frame that must hold exactly `expected` bytes. Errors say what
/// is wrong, with the offset inside the frame.
pub fn decompress(frame: &[u8], expected: usize) -> Result<Vec<u8>, String> {
    if frame.len() < HEADER {
        return Err(format!(
            "a Blosc frame of {} bytes is shorter than its {HEADER}-byte header",
            frame.len()
        ));
    }
    let (flags, typesize) = (frame[2], frame[3] as usize);
    let nbytes = u32_at(frame, 4);
    let blocksize = u32_at(frame, 8);
    let cbytes = u32_at(frame, 12);
    if nbytes != expected {
        return Err(format!(
            "the Blosc frame holds {nbytes} bytes; expected {expected}"
        ));
    }
    if cbytes != frame.len() {
        return Err(format!(
            "the Blosc frame says it is {cbytes} bytes long; it is {}",
            frame.len()
        ));
    }
    if flags & MEMCPYED != 0 {
        let data = &frame[HEADER..];
        if data.len() != nbytes {
            return Err(format!(
                "a copied Blosc frame holds {} bytes after its header; expected {nbytes}",
                data.len()
            ));
        }
        return Ok(data.to_vec());
    }
    if flags & BITSHUFFLE != 0 {
        return Err("the Blosc frame is bit-shuffled; only byte shuffling is read".into());
    }
    if flags >> 5 != LZ4_FORMAT {
        return Err(format!(
            "the Blosc frame uses codec {}; only LZ4 (1) is read",
            flags >> 5
        ));
    }
    if typesize == 0 || blocksize == 0 || blocksize > nbytes.max(1) {
        return Err(format!(
            "the Blosc frame's type size {typesize} or block size {blocksize} is invalid"
        ));
    }
    let nblocks = nbytes.div_ceil(blocksize);
    if HEADER + 4 * nblocks > frame.len() {
        return Err(format!(
            "the Blosc frame's {nblocks} block starts do not fit in its {} bytes",
            frame.len()
        ));
    }
    let mut out = vec![0u8; nbytes];
    let mut scratch = vec![0u8; blocksize];
    for b in 0..nblocks {
        let start = u32_at(frame, HEADER + 4 * b);
        let bsize = blocksize.min(nbytes - b * blocksize);
        let leftover = bsize < blocksize;
        let streams = if flags & DONT_SPLIT != 0 || leftover {
            1
        } else {
            typesize
        };
        if !bsize.is_multiple_of(streams) {
            return Err(format!(
                "Blosc block {b} of {bsize} bytes does not split into {streams} streams"
            ));
        }
        let stream_len = bsize / streams;
        let shuffled = flags & SHUFFLE != 0 && typesize > 1;
        let dest = if shuffled {
            &mut scratch[..bsize]
        } else {
            &mut out[b * blocksize..b * blocksize + bsize]
        };
        let mut at = start;
        for s in 0..streams {
            if at.checked_add(4).is_none_or(|end| end > frame.len()) {
                return Err(format!(
                    "Blosc block {b}, stream {s}: its length at byte {at} lies outside the frame"
                ));
            }
            let len = u32_at(frame, at);
            at += 4;
            let Some(src) = frame.get(at..at.saturating_add(len)) else {
                return Err(format!(
                    "Blosc block {b}, stream {s}: {len} bytes from byte {at} lie outside the frame"
                ));
            };
            let target = &mut dest[s * stream_len..(s + 1) * stream_len];
            if len == stream_len {
                target.copy_from_slice(src);
            } else {
                lz4_block(src, target)
                    .map_err(|e| format!("Blosc block {b}, stream {s} (LZ4 at byte {at}): {e}"))?;
            }
            at += len;
        }
        if shuffled {
            unshuffle(
                typesize,
                &scratch[..bsize],
                &mut out[b * blocksize..b * blocksize + bsize],
            );
        }
    }
    Ok(out)
}

/// Undoes the byte shuffle of one block: byte `j` of element `i` sits at `j * n + i`;
/// the bytes past the last whole element are not shuffled.
fn unshuffle(typesize: usize, src: &[u8], dest: &mut [u8]) {
    let n = src.len() / typesize;
    for i in 0..n {
        for j in 0..typesize {
            dest[i * typesize + j] = src[j * n + i];
        }
    }
    let whole = n * typesize;
    dest[whole..].copy_from_slice(&src[whole..]);
}

/// Decodes one LZ4 block into `out`, which it must fill exactly.
fn lz4_block(src: &[u8], out: &mut [u8]) -> Result<(), String> {
    let (mut i, mut o) = (0usize, 0usize);
    // A length is 4 bits, extended by bytes of 255 while they last.
    let length = |i: &mut usize, nibble: usize| -> Result<usize, String> {
        let mut n = nibble;
        if nibble == 15 {
            loop {
                let Some(&b) = src.get(*i) else {
                    return Err("a length runs past the end of the block".into());
                };
                *i += 1;
                n = n.checked_add(b as usize).ok_or("a length overflows")?;
                if b != 255 {
                    break;
                }
            }
        }
        Ok(n)
    };
    loop {
        let Some(&token) = src.get(i) else {
            return Err("the block ends before a sequence".into());
        };
        i += 1;
        let literals = length(&mut i, (token >> 4) as usize)?;
        let (Some(from), Some(to)) = (
            src.get(i..i.saturating_add(literals)),
            o.checked_add(literals),
        ) else {
            return Err(format!("{literals} literals run past the end of the block"));
        };
        if to > out.len() {
            return Err(format!(
                "{literals} literals overflow the {} bytes expected",
                out.len()
            ));
        }
        out[o..to].copy_from_slice(from);
        i += literals;
        o = to;
        if i == src.len() {
            break;
        }
        let Some(offset) = src.get(i..i + 2) else {
            return Err("the block ends inside a match offset".into());
        };
        let offset = u16::from_le_bytes([offset[0], offset[1]]) as usize;
        i += 2;
        if offset == 0 || offset > o {
            return Err(format!(
                "a match offset of {offset} reaches before the start of the output"
            ));
        }
        let len = length(&mut i, (token & 15) as usize)?
            .checked_add(4)
            .ok_or("a match length overflows")?;
        if o + len > out.len() {
            return Err(format!(
                "a match of {len} bytes overflows the {} bytes expected",
                out.len()
            ));
        }
        // Byte by byte: a match may overlap the bytes it copies (a run).
        for k in 0..len {
            out[o + k] = out[o + k - offset];
        }
        o += len;
    }
    if o != out.len() {
        return Err(format!(
            "the block decodes to {o} bytes; expected {}",
            out.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lz4_literals_and_overlapping_matches() {
        // "abc" then a match of 9 at offset 3 ("abcabcabc"), then the literal "xy".
        let block = [0x35, b'a', b'b', b'c', 3, 0, 0x20, b'x', b'y'];
        let mut out = [0u8; 14];
        lz4_block(&block, &mut out).unwrap();
        assert_eq!(&out, b"abcabcabcabcxy");
        let mut short = [0u8; 13];
        assert!(lz4_block(&block, &mut short).is_err());
        let bad_offset = [0x35, b'a', b'b', b'c', 9, 0, 0x20, b'x', b'y'];
        assert!(lz4_block(&bad_offset, &mut out).is_err());
    }

    #[test]
    fn a_copied_frame_and_bad_headers() {
        let mut frame = vec![2, 1, MEMCPYED | SHUFFLE, 4];
        for v in [8u32, 8, 24] {
            frame.extend_from_slice(&v.to_le_bytes());
        }
        frame.extend_from_slice(&[1, 2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(decompress(&frame, 8).unwrap(), [1, 2, 3, 4, 5, 6, 7, 8]);
        assert!(decompress(&frame, 12).is_err());
        assert!(decompress(&frame[..20], 8).is_err());
        assert!(decompress(&frame[..10], 8).is_err());
    }
}
