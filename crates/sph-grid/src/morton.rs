//! Bit interleaving (Morton / Z-order codes) for cell coordinates.
//!
//! Two flavours: a *compact* code over a bounding box whose axes may need different numbers of
//! bits (bits are interleaved round-robin while every axis still has some, so the code range is
//! the product of the axes' power-of-two extents), and a fixed 21-bit-per-axis code used when the
//! occupied box is too large for a dense table.

/// Bit masks of a compact Morton code: `masks[a]` holds the key bits that belong to axis `a`.
///
/// Bits are handed out from the least significant end, level by level (x, y, z at each level),
/// skipping axes that need fewer bits. With `bits = [b0, b1, b2]` the code uses exactly
/// `b0 + b1 + b2` bits.
pub(crate) fn compact_masks(bits: [u32; 3]) -> [u64; 3] {
    let mut masks = [0u64; 3];
    let mut next = 0u32;
    let max_bits = bits.iter().copied().max().unwrap_or(0);
    for level in 0..max_bits {
        for axis in 0..3 {
            if level < bits[axis] {
                masks[axis] |= 1u64 << next;
                next += 1;
            }
        }
    }
    masks
}

/// Deposit the low bits of `value` into the set bits of `mask` (software `pdep`).
pub(crate) fn deposit(mut value: u64, mask: u64) -> u64 {
    let mut out = 0u64;
    let mut m = mask;
    while m != 0 && value != 0 {
        let lowest = m & m.wrapping_neg();
        if value & 1 != 0 {
            out |= lowest;
        }
        value >>= 1;
        m &= m - 1;
    }
    out
}

/// Number of bits needed to write every value in `0..extent` (0 for `extent <= 1`).
pub(crate) fn bits_for_extent(extent: u64) -> u32 {
    if extent <= 1 {
        0
    } else {
        64 - (extent - 1).leading_zeros()
    }
}

/// Mask of the 21 coordinate bits the sparse code keeps per axis.
pub(crate) const SPARSE_AXIS_MASK: u64 = (1 << 21) - 1;

/// Spread the low 21 bits of `v` so that bit `k` lands on bit `3k`.
#[inline]
fn spread21(v: u64) -> u64 {
    let mut x = v & SPARSE_AXIS_MASK;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// 63-bit Morton code of three coordinates taken modulo 2²¹.
#[inline]
pub(crate) fn morton21(x: u64, y: u64, z: u64) -> u64 {
    spread21(x) | (spread21(y) << 1) | (spread21(z) << 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread21_matches_the_generic_deposit() {
        let mask = 0x1249_2492_4924_9249u64;
        for v in [0u64, 1, 2, 3, 5, 1000, 123_456, SPARSE_AXIS_MASK] {
            assert_eq!(spread21(v), deposit(v, mask), "v = {v}");
        }
    }

    #[test]
    fn compact_masks_partition_the_used_bits() {
        for bits in [[0, 0, 0], [3, 3, 3], [8, 5, 0], [1, 6, 2], [20, 20, 20]] {
            let m = compact_masks(bits);
            assert_eq!(m[0] & m[1], 0);
            assert_eq!(m[1] & m[2], 0);
            assert_eq!(m[0] & m[2], 0);
            let total: u32 = bits.iter().sum();
            let all = m[0] | m[1] | m[2];
            assert_eq!(all.count_ones(), total);
            let expected = if total == 0 {
                0
            } else {
                u64::MAX >> (64 - total)
            };
            assert_eq!(all, expected, "bits {bits:?} must fill the low bits");
            for axis in 0..3 {
                assert_eq!(m[axis].count_ones(), bits[axis]);
            }
        }
    }

    #[test]
    fn compact_code_is_monotone_along_each_axis() {
        let m = compact_masks([4, 3, 2]);
        for y in 0..8u64 {
            for z in 0..4u64 {
                let mut previous = None;
                for x in 0..16u64 {
                    let key = deposit(x, m[0]) | deposit(y, m[1]) | deposit(z, m[2]);
                    if let Some(p) = previous {
                        assert!(key > p);
                    }
                    previous = Some(key);
                }
            }
        }
    }

    #[test]
    fn bits_for_extent_is_the_ceiling_log2() {
        assert_eq!(bits_for_extent(0), 0);
        assert_eq!(bits_for_extent(1), 0);
        assert_eq!(bits_for_extent(2), 1);
        assert_eq!(bits_for_extent(3), 2);
        assert_eq!(bits_for_extent(4), 2);
        assert_eq!(bits_for_extent(5), 3);
        assert_eq!(bits_for_extent(1 << 20), 20);
    }
}
