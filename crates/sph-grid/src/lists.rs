//! Neighbour lists (blocks of rows in compressed sparse row form), built from a [`NeighborGrid`].

use rayon::prelude::*;

use crate::grid::{NeighborGrid, RowCache};

/// Rows per parallel task while building the lists.
const ROWS_PER_BLOCK: usize = 2048;

thread_local! {
    /// One block's indices while it is built, before they are stored narrow or wide.
    static BUILD_SCRATCH: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// One task's rows: their neighbour indices, concatenated, and where each row starts.
#[derive(Debug, Default, Clone)]
struct Block {
    /// `row_start[r]..row_start[r + 1]`: where the block's row `r` lies in its storage (`rows +
    /// 1` entries): its neighbours, or for [`BlockIndices::RowNarrow`] its `u16` slots.
    row_start: Vec<u32>,
    indices: BlockIndices,
    /// Stored pairs (for `RowNarrow` not the slot count).
    pairs: usize,
    /// Of them, those held as `u16` offsets.
    narrow_pairs: usize,
}

/// A block's indices: `u16` offsets from the block's smallest index when the whole block spans
/// fewer than 2¹⁶ indices (the rule for particles sorted along the grid); else each row on its
/// own ([`BlockIndices::RowNarrow`]): `u16` offsets from the row's smallest index when the row
/// spans fewer (4 bytes more per row, 2 less per pair), its `u32` indices when not; `u32` for
/// the whole block when no row is narrow.
#[derive(Debug, Clone)]
enum BlockIndices {
    Narrow {
        base: u32,
        offsets: Vec<u16>,
    },
    /// `bases[r]`: row `r`'s smallest index, or [`WIDE_ROW`] for a row spanning 2¹⁶ or more.
    /// `slots`, seen as `u16`s (a `u32` buffer, so 4-byte aligned): a narrow row's offsets, a
    /// wide row's `u32` indices as two slots each, starting at an even slot. Measured on a
    /// 1 M-particle lattice (lists of radius 2.2Δx): 13.6 % of the rows but 45 % of the
    /// blocks span 2¹⁶ or more, so blocks stored whole as `u32` held 46 % of the pairs at 4
    /// bytes where rows on their own hold 14 %.
    RowNarrow {
        bases: Vec<u32>,
        slots: Vec<u32>,
    },
    Wide(Vec<u32>),
}

/// `bases[r]` of a row stored as `u32` indices in a [`BlockIndices::RowNarrow`] block (no row
/// of `u16` offsets can have it as its base: its indices would all be `u32::MAX`, which the
/// grid never hands out).
const WIDE_ROW: u32 = u32::MAX;

impl Default for BlockIndices {
    fn default() -> Self {
        BlockIndices::Narrow {
            base: 0,
            offsets: Vec::new(),
        }
    }
}

/// Room for `len` entries and 1/8 more, in a buffer that gives back an excess of over a third:
/// so that a block rarely doubles its buffer (which would leave up to half of it unused).
fn refill<T: Copy>(buffer: &mut Vec<T>, values: impl ExactSizeIterator<Item = T>) {
    refill_with_len(buffer, values.len(), values);
}

/// [`refill`] with the count of `values` given (`len` exactly).
fn refill_with_len<T: Copy>(buffer: &mut Vec<T>, len: usize, values: impl Iterator<Item = T>) {
    buffer.clear();
    if buffer.capacity() > len + len / 3 + 64 {
        buffer.shrink_to(len + len / 8 + 64);
    }
    buffer.reserve_exact(len + len / 8);
    buffer.extend(values);
}

/// The smallest of `indices` when they span fewer than 2¹⁶ (0 for none), else `None`: the base
/// their `u16` offsets are taken from. Compiled a second time with AVX2 where the CPU has it
/// (the x86-64 baseline has no unsigned 32-bit min and max, so the portable reduction stays
/// scalar).
fn narrow_base(indices: &[u32]) -> Option<u32> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU reports AVX2.
        return unsafe { narrow_base_avx2(indices) };
    }
    narrow_base_portable(indices)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn narrow_base_avx2(indices: &[u32]) -> Option<u32> {
    narrow_base_portable(indices)
}

#[inline(always)]
fn narrow_base_portable(indices: &[u32]) -> Option<u32> {
    let (mut lo, mut hi) = (u32::MAX, 0);
    for &j in indices {
        lo = lo.min(j);
        hi = hi.max(j);
    }
    let lo = lo.min(hi); // empty: (MAX, 0) → base 0
    (hi - lo <= u32::from(u16::MAX)).then_some(lo)
}

/// `out[k] = indices[k] − base` as `u16` (every index within 2¹⁶ of `base`), with AVX2 where
/// the CPU has it.
fn fill_offsets(out: &mut [u16], indices: &[u32], base: u32) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the running CPU reports AVX2.
        return unsafe { fill_offsets_avx2(out, indices, base) };
    }
    fill_offsets_portable(out, indices, base);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fill_offsets_avx2(out: &mut [u16], indices: &[u32], base: u32) {
    fill_offsets_portable(out, indices, base);
}

#[inline(always)]
fn fill_offsets_portable(out: &mut [u16], indices: &[u32], base: u32) {
    for (o, &j) in out.iter_mut().zip(indices) {
        *o = j.wrapping_sub(base) as u16;
    }
}

/// Fills a [`BlockIndices::RowNarrow`] block from the block's `indices` (rows delimited by
/// `row_start`, which is rewritten to delimit the rows' slots) and each row's base (`None`: the
/// row is stored as `u32`). Returns the pairs stored as `u16` offsets.
fn fill_row_narrow(
    indices: &[u32],
    row_start: &mut [u32],
    row_bases: &[Option<u32>],
    bases: &mut Vec<u32>,
    slots: &mut Vec<u32>,
) -> usize {
    // Slots needed: one per narrow pair, two per wide pair plus one of padding at most.
    let needed: usize = row_start
        .windows(2)
        .zip(row_bases)
        .map(|(w, base)| {
            let len = (w[1] - w[0]) as usize;
            if base.is_some() { len } else { 2 * len + 1 }
        })
        .sum();
    refill(slots, std::iter::repeat_n(0u32, needed.div_ceil(2)));
    refill(bases, row_bases.iter().map(|b| b.unwrap_or(WIDE_ROW)));
    let out: &mut [u16] = bytemuck::cast_slice_mut(slots.as_mut_slice());
    let mut slot = 0usize;
    let mut narrow = 0;
    let mut start = row_start[0] as usize;
    row_start[0] = 0;
    for (r, base) in row_bases.iter().enumerate() {
        let end = row_start[r + 1] as usize;
        let row = &indices[start..end];
        match base {
            Some(base) => {
                fill_offsets(&mut out[slot..slot + row.len()], row, *base);
                slot += row.len();
                narrow += row.len();
            }
            None => {
                // Rows of u32 start at an even slot, 4-byte aligned in the u32 buffer; the
                // padding slot (if any) belongs to this row's range.
                slot += slot % 2;
                let wide: &mut [u32] =
                    bytemuck::cast_slice_mut(&mut out[slot..slot + 2 * row.len()]);
                wide.copy_from_slice(row);
                slot += 2 * row.len();
            }
        }
        start = end;
        row_start[r + 1] = slot as u32;
    }
    narrow
}

/// Fills block `b` of the lists of the grid's `n` particles (and, with `sums`, the block's rows'
/// poly6 sums, see [`NeighborLists::build_with_poly6_sums`]).
fn fill_block(
    grid: &NeighborGrid,
    radius: f32,
    b: usize,
    n: usize,
    block: &mut Block,
    mut sums: Option<(f32, &mut [f32])>,
) {
    BUILD_SCRATCH.with_borrow_mut(|scratch| {
        scratch.clear();
        block.row_start.clear();
        block.row_start.push(0);
        let rows = b * ROWS_PER_BLOCK..((b + 1) * ROWS_PER_BLOCK).min(n);
        let mut cache = RowCache::default();
        match &mut sums {
            Some((inv_kernel_radius2, sums)) => {
                for (i, sum) in rows.zip(sums.iter_mut()) {
                    *sum = grid.append_neighbor_indices_summing(
                        i,
                        radius,
                        Some(*inv_kernel_radius2),
                        &mut cache,
                        scratch,
                    );
                    block.row_start.push(scratch.len() as u32);
                }
            }
            None => {
                for i in rows {
                    grid.append_neighbor_indices(i, radius, &mut cache, scratch);
                    block.row_start.push(scratch.len() as u32);
                }
            }
        }
        let pairs = scratch.len();
        block.pairs = pairs;
        let previous = std::mem::take(&mut block.indices);
        block.indices = if let Some(base) = narrow_base(scratch) {
            let mut offsets = match previous {
                BlockIndices::Narrow { offsets, .. } => offsets,
                _ => Vec::new(),
            };
            refill(&mut offsets, std::iter::repeat_n(0u16, scratch.len()));
            fill_offsets(&mut offsets, scratch, base);
            block.narrow_pairs = pairs;
            BlockIndices::Narrow { base, offsets }
        } else {
            // Each row's own base, or none for a row spanning 2¹⁶ or more.
            let row_bases: Vec<Option<u32>> = block
                .row_start
                .windows(2)
                .map(|w| narrow_base(&scratch[w[0] as usize..w[1] as usize]))
                .collect();
            if row_bases.iter().all(Option::is_none) {
                let mut indices = match previous {
                    BlockIndices::Wide(indices) => indices,
                    _ => Vec::new(),
                };
                refill(&mut indices, scratch.iter().copied());
                block.narrow_pairs = 0;
                BlockIndices::Wide(indices)
            } else {
                let (mut bases, mut slots) = match previous {
                    BlockIndices::RowNarrow { bases, slots } => (bases, slots),
                    _ => (Vec::new(), Vec::new()),
                };
                block.narrow_pairs = fill_row_narrow(
                    scratch,
                    &mut block.row_start,
                    &row_bases,
                    &mut bases,
                    &mut slots,
                );
                BlockIndices::RowNarrow { bases, slots }
            }
        };
    });
}

/// The neighbour indices of one particle, as stored: `u32` indices, or `u16` offsets from a
/// base index. [`get`](Self::get) and [`iter`](Self::iter) give the indices either way.
#[derive(Debug, Clone, Copy)]
pub enum NeighborRow<'a> {
    /// The indices themselves.
    Wide(&'a [u32]),
    /// Index `k` is `base + offsets[k]`.
    Narrow {
        /// Added to every offset.
        base: u32,
        /// The indices less `base`.
        offsets: &'a [u16],
    },
}

impl NeighborRow<'_> {
    /// Number of neighbours.
    #[must_use]
    #[inline]
    pub fn len(&self) -> usize {
        match self {
            NeighborRow::Wide(s) => s.len(),
            NeighborRow::Narrow { offsets, .. } => offsets.len(),
        }
    }

    /// Whether the row is empty.
    #[must_use]
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `k`-th neighbour index.
    ///
    /// # Panics
    /// If `k >= len()`.
    #[must_use]
    #[inline]
    pub fn get(&self, k: usize) -> u32 {
        match self {
            NeighborRow::Wide(s) => s[k],
            NeighborRow::Narrow { base, offsets } => base + u32::from(offsets[k]),
        }
    }

    /// The neighbour indices in order.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        (0..self.len()).map(|k| self.get(k))
    }

    /// Whether `j` is in the row.
    #[must_use]
    pub fn contains(&self, j: u32) -> bool {
        self.iter().any(|k| k == j)
    }
}

/// Neighbour lists: the neighbours of particle `i` are [`neighbors(i)`](Self::neighbors), in
/// the order [`NeighborGrid::for_each_neighbor`] visits them (so including `i` itself).
///
/// Guaranteed: every index of every row is below [`len`](Self::len) (the rows are the grid's
/// walks over its `len()` particles, and nothing else can fill them); unsafe code may rely on it
/// (the solver's eight-lane pair sums read their neighbours' records unchecked).
///
/// Stored as blocks of 2048 rows, each block in compressed sparse row form, filled by one
/// parallel task and read in place (no concatenation copy). A block whose indices span fewer
/// than 2¹⁶ (particles sorted along the grid: all blocks of a cloud below 65 536 particles, most
/// blocks of larger ones) stores them as `u16` offsets from its smallest index: 2 bytes per
/// stored pair plus 4 per row. In a block that spans more, each row that spans fewer stores
/// `u16` offsets from its own smallest index (4 bytes more per row) and each row that spans
/// more its `u32` indices: on a 1 M-particle lattice 86 % of the pairs are then held in
/// 2 bytes, 93 B per particle (lists of radius 2.2Δx).
///
/// Worth it when the same neighbourhoods are walked two or more times per step: building costs
/// about 1.2 on-the-fly walks, each later pass about a third of one (`docs/notes/sph-grid.md`).
/// Buffers are reused across [`build`](Self::build) calls. Rows are in the grid's current index
/// space, so rebuild the lists after [`NeighborGrid::rebuild`] and after
/// [`NeighborGrid::mark_reordered`].
#[derive(Debug, Default, Clone)]
pub struct NeighborLists {
    rows: usize,
    pairs: usize,
    /// Only the first `rows.div_ceil(ROWS_PER_BLOCK)` are in use (the rest are kept buffers).
    blocks: Vec<Block>,
}

impl NeighborLists {
    /// Empty lists (no rows).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Fill the lists with every pair `|x_i − x_j| < radius` of the grid's last rebuild, in the
    /// grid's current index space, in parallel.
    pub fn build(&mut self, grid: &NeighborGrid, radius: f32) {
        let n = grid.particle_count();
        let block_count = self.prepare(n);
        self.blocks[..block_count]
            .par_iter_mut()
            .enumerate()
            .for_each(|(b, block)| fill_block(grid, radius, b, n, block, None));
        self.finish(n, block_count);
    }

    /// [`build`](Self::build), and the poly6 kernel's shape summed over each row while the walk
    /// has the distances: `sums[i] = Σ_j max(1 − r_ij²/h², 0)³` over the neighbours `j` of `i`
    /// (itself included, so at least 1 for a finite particle), `h = kernel_radius` (pairs at
    /// or beyond it add 0). Times `m W(0)` it is the SPH density of Müller et al.'s poly6
    /// kernel, without a pass over the lists; `r²` is the walk's own (`(dx² + dy²) + dz²`, no
    /// fused multiply-add; the AVX-512 walk forms `1 − r²/h²` with one), the sums' order the
    /// walk's, so it equals a separate pass to rounding.
    ///
    /// # Panics
    /// If `sums.len()` is not the grid's particle count.
    pub fn build_with_poly6_sums(
        &mut self,
        grid: &NeighborGrid,
        radius: f32,
        kernel_radius: f32,
        sums: &mut [f32],
    ) {
        let n = grid.particle_count();
        assert_eq!(sums.len(), n, "one sum per particle");
        let inv_kernel_radius2 = 1.0 / (kernel_radius * kernel_radius);
        let block_count = self.prepare(n);
        self.blocks[..block_count]
            .par_iter_mut()
            .zip(sums.par_chunks_mut(ROWS_PER_BLOCK))
            .enumerate()
            .for_each(|(b, (block, sums))| {
                fill_block(grid, radius, b, n, block, Some((inv_kernel_radius2, sums)));
            });
        self.finish(n, block_count);
    }

    /// Enough blocks for `n` rows; returns how many are used.
    fn prepare(&mut self, n: usize) -> usize {
        let block_count = n.div_ceil(ROWS_PER_BLOCK);
        if self.blocks.len() < block_count {
            self.blocks.resize_with(block_count, Block::default);
        }
        block_count
    }

    fn finish(&mut self, n: usize, block_count: usize) {
        self.rows = n;
        self.pairs = self.blocks[..block_count].iter().map(|b| b.pairs).sum();
    }

    /// Number of rows (particles).
    #[must_use]
    pub fn len(&self) -> usize {
        self.rows
    }

    /// Whether there are no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of stored (ordered) pairs.
    #[must_use]
    pub fn pair_count(&self) -> usize {
        self.pairs
    }

    /// The neighbours of particle `i`.
    ///
    /// # Panics
    /// If `i >= len()`.
    #[must_use]
    #[inline]
    pub fn neighbors(&self, i: usize) -> NeighborRow<'_> {
        assert!(i < self.rows, "row {i} of {} lists", self.rows);
        let block = &self.blocks[i / ROWS_PER_BLOCK];
        let r = i % ROWS_PER_BLOCK;
        let range = block.row_start[r] as usize..block.row_start[r + 1] as usize;
        match &block.indices {
            BlockIndices::Narrow { base, offsets } => NeighborRow::Narrow {
                base: *base,
                offsets: &offsets[range],
            },
            BlockIndices::RowNarrow { bases, slots } => {
                let slots: &[u16] = bytemuck::cast_slice(slots);
                match bases[r] {
                    // The row's u32s start at the first even slot of its range (one slot of
                    // padding at most) and end at its end (`fill_row_narrow`): an even start
                    // and length in a 4-byte aligned buffer, so the cast cannot fail.
                    WIDE_ROW => {
                        let start = range.start.next_multiple_of(2);
                        NeighborRow::Wide(bytemuck::cast_slice(&slots[start..range.end]))
                    }
                    base => NeighborRow::Narrow {
                        base,
                        offsets: &slots[range],
                    },
                }
            }
            BlockIndices::Wide(indices) => NeighborRow::Wide(&indices[range]),
        }
    }

    /// Heap bytes held (capacities, including the buffers kept for the next build; not the
    /// per-thread build buffer of one block).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| {
                b.row_start.capacity() * size_of::<u32>()
                    + match &b.indices {
                        BlockIndices::Narrow { offsets, .. } => {
                            offsets.capacity() * size_of::<u16>()
                        }
                        BlockIndices::RowNarrow { bases, slots } => {
                            (slots.capacity() + bases.capacity()) * size_of::<u32>()
                        }
                        BlockIndices::Wide(indices) => indices.capacity() * size_of::<u32>(),
                    }
            })
            .sum::<usize>()
            + self.blocks.capacity() * size_of::<Block>()
    }

    /// The share of stored pairs held as 2-byte offsets (0 to 1).
    #[must_use]
    pub fn narrow_share(&self) -> f64 {
        let block_count = self.rows.div_ceil(ROWS_PER_BLOCK);
        let narrow: usize = self.blocks[..block_count]
            .iter()
            .map(|b| b.narrow_pairs)
            .sum();
        if self.pairs == 0 {
            1.0
        } else {
            narrow as f64 / self.pairs as f64
        }
    }
}
