//! The first four Owen-scrambled Sobol dimensions, bit for bit those of
//! `sobol_burley::sample_4d(index, 0, seed)` (Burley 2020), with the Sobol matrix product
//! done by two table lookups instead of a loop over the index's bits.
//!
//! A Sobol point is linear over GF(2) in the bits of its index: the point of `i ^ j` is the
//! XOR of the points of `i` and `j`. Indices below 2^16 are two bytes, so the points of every
//! byte value (512 entries, 8 KiB) give any point with one XOR. The scrambles stay the
//! crate's own functions.

use sobol_burley::parts::{Int4, hash, hash_int4, owen_scramble_int4_rev, owen_scramble_rev};
use std::sync::LazyLock;

/// Unscrambled Sobol points (bit-reversed, dimensions 0..4) of each value of the index's
/// high byte (`[0]`) and low byte (`[1]`), both as the crate reads a reversed index.
static BYTE_POINTS: LazyLock<[[[u32; 4]; 256]; 2]> = LazyLock::new(|| {
    let mut table = [[[0; 4]; 256]; 2];
    for byte in 0..256u32 {
        // The crate reads the top 16 bits of the reversed index.
        table[0][byte as usize] = sobol_burley::parts::sobol_int4_rev(byte << 24, 0).into();
        table[1][byte as usize] = sobol_burley::parts::sobol_int4_rev(byte << 16, 0).into();
    }
    table
});

/// Four numbers in [0, 1): point `index` (< 2^16) of the 4-D Sobol sequence scrambled by
/// `seed`, equal to `sobol_burley::sample_4d(index, 0, seed)`.
#[inline]
pub fn sample_4d(index: u32, seed: u32) -> [f32; 4] {
    debug_assert!(index < 1 << 16);
    let shuffled_rev = owen_scramble_rev(index.reverse_bits(), hash(seed ^ 0x79c6_8e4a));
    let table = &*BYTE_POINTS;
    let hi: Int4 = table[0][(shuffled_rev >> 24) as usize].into();
    let lo: Int4 = table[1][((shuffled_rev >> 16) & 0xff) as usize].into();
    let sobol = hi ^ lo;
    // The crate's scramble for dimension set 0.
    let seed4: Int4 = [seed.wrapping_mul(0x9c8f_2d3b); 4].into();
    let scramble = seed4 ^ [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8].into();
    owen_scramble_int4_rev(sobol, hash_int4(scramble))
        .reverse_bits()
        .to_f32_norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_crate_bit_for_bit() {
        let mut seed = 0x1234_5678u32;
        for index in (0..1 << 16).step_by(7).chain([0, 1, 0xfffe, 0xffff]) {
            seed = hash(seed ^ index);
            for s in [seed, 0, u32::MAX] {
                let ours = sample_4d(index, s);
                let theirs = sobol_burley::sample_4d(index, 0, s);
                assert_eq!(
                    ours.map(f32::to_bits),
                    theirs.map(f32::to_bits),
                    "index {index} seed {s}"
                );
            }
        }
    }
}
