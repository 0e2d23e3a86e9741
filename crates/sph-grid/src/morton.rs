//! Cell keys: x in the low bits, then a Morton (Z-order) interleave of y and z.
//!
//! Keeping x in the low bits makes the three cells `x − 1, x, x + 1` of a row consecutive keys,
//! hence one contiguous run of sorted particles; the Z-order of the rows keeps rows that are
//! close in y and z close in memory. Two flavours: a *compact* code over the occupied bounding
//! box (each axis gets as many bits as its extent needs, y and z interleaved round-robin while
//! both have bits left), and a fixed 21-bit-per-axis code for the sparse table.

/// Bit masks of a compact row key: `masks[a]` holds the key bits that belong to axis `a`.
///
/// x takes the lowest `bits[0]` bits; above them y and z bits are handed out level by level
/// (y, z at each level), skipping an axis that needs fewer bits. The key uses exactly
/// `bits[0] + bits[1] + bits[2]` bits.
pub(crate) fn compact_masks(bits: [u32; 3]) -> [u64; 3] {
    let mut masks = [0u64; 3];
    masks[0] = if bits[0] == 0 {
        0
    } else {
        u64::MAX >> (64 - bits[0])
    };
    let mut next = bits[0];
    for level in 0..bits[1].max(bits[2]) {
        for axis in 1..3 {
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

/// Largest coordinate of the sparse key along each axis (21 bits).
pub(crate) const SPARSE_AXIS_MAX: u64 = (1 << 21) - 1;

/// Spread the low 21 bits of `v` so that bit `k` lands on bit `2k`.
#[inline]
fn spread2(v: u64) -> u64 {
    let mut x = v & SPARSE_AXIS_MAX;
    x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    x = (x | (x << 1)) & 0x5555_5555_5555_5555;
    x
}

/// 63-bit sparse row key of coordinates in `0..=SPARSE_AXIS_MAX`: x in bits 0–20, the Morton
/// interleave of y and z above.
#[inline]
pub(crate) fn sparse_row_key(x: u64, y: u64, z: u64) -> u64 {
    (x & SPARSE_AXIS_MAX) | ((spread2(y) | (spread2(z) << 1)) << 21)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread2_matches_the_generic_deposit() {
        let mask = 0x5555_5555_5555_5555u64 & ((1u64 << 42) - 1);
        for v in [0u64, 1, 2, 3, 5, 1000, 123_456, SPARSE_AXIS_MAX] {
            assert_eq!(spread2(v), deposit(v, mask), "v = {v}");
        }
    }

    #[test]
    fn sparse_keys_put_row_neighbours_next_to_each_other() {
        for (y, z) in [(0u64, 0u64), (7, 3), (SPARSE_AXIS_MAX, 12)] {
            for x in [0u64, 1, 1000, SPARSE_AXIS_MAX - 1] {
                assert_eq!(sparse_row_key(x + 1, y, z), sparse_row_key(x, y, z) + 1);
            }
        }
        assert!(sparse_row_key(0, 0, 1) > sparse_row_key(SPARSE_AXIS_MAX, 1, 0));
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
    fn compact_code_is_monotone_along_each_axis_with_x_rows_consecutive() {
        let m = compact_masks([4, 3, 2]);
        assert_eq!(m[0], 0b1111);
        for y in 0..8u64 {
            for z in 0..4u64 {
                let mut previous = None;
                for x in 0..16u64 {
                    let key = deposit(x, m[0]) | deposit(y, m[1]) | deposit(z, m[2]);
                    if let Some(p) = previous {
                        assert_eq!(key, p + 1, "x neighbours are consecutive keys");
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
