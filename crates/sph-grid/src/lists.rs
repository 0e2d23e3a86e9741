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
    /// `row_start[r]..row_start[r + 1]`: the neighbours of the block's row `r` (`rows + 1`
    /// entries).
    row_start: Vec<u32>,
    indices: BlockIndices,
}

/// A block's indices: `u16` offsets from the block's smallest index when the whole block spans
/// fewer than 2¹⁶ indices (the rule for particles sorted along the grid); else `u16` offsets
/// from each row's smallest index when every row spans fewer (most blocks of large clouds,
/// whose y/z Morton order puts some neighbour rows far apart: 4 bytes more per row, 2 less
/// per pair); else `u32`.
#[derive(Debug, Clone)]
enum BlockIndices {
    Narrow { base: u32, offsets: Vec<u16> },
    RowNarrow { bases: Vec<u32>, offsets: Vec<u16> },
    Wide(Vec<u32>),
}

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
/// their `u16` offsets are taken from.
fn narrow_base(indices: &[u32]) -> Option<u32> {
    let (lo, hi) = indices
        .iter()
        .fold((u32::MAX, 0), |(lo, hi), &j| (lo.min(j), hi.max(j)));
    let lo = lo.min(hi); // empty: (MAX, 0) → base 0
    (hi - lo <= u32::from(u16::MAX)).then_some(lo)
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
/// Stored as blocks of 2048 rows, each block in compressed sparse row form, filled by one
/// parallel task and read in place (no concatenation copy). A block whose indices span fewer
/// than 2¹⁶ (particles sorted along the grid: all blocks of a cloud below 65 536 particles, most
/// blocks of larger ones) stores them as `u16` offsets from its smallest index: 2 bytes per
/// stored pair, else 4; plus 4 bytes per row.
///
/// Worth it when the same neighbourhoods are walked two or more times per step: building costs
/// about 1.2 on-the-fly walks, each later pass about a third of one (crate README). Buffers are
/// reused across [`build`](Self::build) calls. Rows are in the grid's current index space, so
/// rebuild the lists after [`NeighborGrid::rebuild`] and after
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
        let block_count = n.div_ceil(ROWS_PER_BLOCK);
        if self.blocks.len() < block_count {
            self.blocks.resize_with(block_count, Block::default);
        }
        self.blocks[..block_count]
            .par_iter_mut()
            .enumerate()
            .for_each(|(b, block)| {
                BUILD_SCRATCH.with_borrow_mut(|scratch| {
                    scratch.clear();
                    block.row_start.clear();
                    block.row_start.push(0);
                    let rows = b * ROWS_PER_BLOCK..((b + 1) * ROWS_PER_BLOCK).min(n);
                    let mut cache = RowCache::default();
                    for i in rows {
                        grid.for_each_neighbor_index(i, radius, &mut cache, |j| {
                            scratch.push(j as u32);
                        });
                        block.row_start.push(scratch.len() as u32);
                    }
                    let lo = narrow_base(scratch);
                    // Each row's smallest index, when every row spans fewer than 2¹⁶.
                    let row_bases = lo
                        .is_none()
                        .then(|| {
                            block
                                .row_start
                                .windows(2)
                                .map(|w| narrow_base(&scratch[w[0] as usize..w[1] as usize]))
                                .collect::<Option<Vec<u32>>>()
                        })
                        .flatten();
                    // The last build's buffers when they are of the same kind (else new ones).
                    let previous = std::mem::take(&mut block.indices);
                    block.indices = if lo.is_some() || row_bases.is_some() {
                        let (mut offsets, mut bases) = match previous {
                            BlockIndices::Narrow { offsets, .. } => (offsets, Vec::new()),
                            BlockIndices::RowNarrow { bases, offsets } => (offsets, bases),
                            BlockIndices::Wide(_) => (Vec::new(), Vec::new()),
                        };
                        if let Some(row_bases) = row_bases {
                            let rows = block.row_start.windows(2).zip(&row_bases);
                            let values = rows.flat_map(|(w, &base)| {
                                scratch[w[0] as usize..w[1] as usize]
                                    .iter()
                                    .map(move |&j| (j - base) as u16)
                            });
                            refill_with_len(&mut offsets, scratch.len(), values);
                            refill(&mut bases, row_bases.into_iter());
                            BlockIndices::RowNarrow { bases, offsets }
                        } else {
                            let base = lo.unwrap_or(0);
                            refill(&mut offsets, scratch.iter().map(|&j| (j - base) as u16));
                            BlockIndices::Narrow { base, offsets }
                        }
                    } else {
                        let mut indices = match previous {
                            BlockIndices::Wide(indices) => indices,
                            _ => Vec::new(),
                        };
                        refill(&mut indices, scratch.iter().copied());
                        BlockIndices::Wide(indices)
                    };
                });
            });
        self.rows = n;
        self.pairs = self.blocks[..block_count]
            .iter()
            .map(|b| *b.row_start.last().unwrap_or(&0) as usize)
            .sum();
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
            BlockIndices::RowNarrow { bases, offsets } => NeighborRow::Narrow {
                base: bases[r],
                offsets: &offsets[range],
            },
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
                        BlockIndices::RowNarrow { bases, offsets } => {
                            offsets.capacity() * size_of::<u16>()
                                + bases.capacity() * size_of::<u32>()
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
            .map(|b| match &b.indices {
                BlockIndices::Narrow { offsets, .. } | BlockIndices::RowNarrow { offsets, .. } => {
                    offsets.len()
                }
                BlockIndices::Wide(_) => 0,
            })
            .sum();
        if self.pairs == 0 {
            1.0
        } else {
            narrow as f64 / self.pairs as f64
        }
    }
}
