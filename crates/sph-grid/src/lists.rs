//! Neighbour lists (blocks of rows in compressed sparse row form), built from a [`NeighborGrid`].

use rayon::prelude::*;

use crate::grid::NeighborGrid;

/// Rows per parallel task while building the lists.
const ROWS_PER_BLOCK: usize = 2048;

/// One task's rows: their neighbour indices, concatenated, and where each row starts.
#[derive(Debug, Default, Clone)]
struct Block {
    /// `row_start[r]..row_start[r + 1]`: the neighbours of the block's row `r` in `indices`
    /// (`rows + 1` entries).
    row_start: Vec<u32>,
    indices: Vec<u32>,
}

/// Neighbour lists: the neighbours of particle `i` are [`neighbors(i)`](Self::neighbors), in
/// the order [`NeighborGrid::for_each_neighbor`] visits them (so including `i` itself).
///
/// Stored as blocks of 2048 rows, each block in compressed sparse row form and
/// filled by one parallel task, so a build writes every index once (no concatenation copy) and
/// the lists take 4 bytes per stored pair plus 4 per row.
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
                // Room for the last build's pairs and 1/8 more, so that a block rarely doubles
                // its buffer (which would leave up to half of it unused).
                let expected = block.indices.len() + block.indices.len() / 8;
                block.row_start.clear();
                block.indices.clear();
                block.indices.reserve_exact(expected);
                block.row_start.push(0);
                let rows = b * ROWS_PER_BLOCK..((b + 1) * ROWS_PER_BLOCK).min(n);
                for i in rows {
                    grid.for_each_neighbor_index(i, radius, |j| block.indices.push(j as u32));
                    block.row_start.push(block.indices.len() as u32);
                }
                // A block that doubled (or whose particles spread out) gives the excess back.
                let len = block.indices.len();
                if block.indices.capacity() > len + len / 3 + 64 {
                    block.indices.shrink_to(len + len / 8 + 64);
                }
            });
        self.rows = n;
        self.pairs = self.blocks[..block_count]
            .iter()
            .map(|b| b.indices.len())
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
    pub fn neighbors(&self, i: usize) -> &[u32] {
        assert!(i < self.rows, "row {i} of {} lists", self.rows);
        let block = &self.blocks[i / ROWS_PER_BLOCK];
        let r = i % ROWS_PER_BLOCK;
        &block.indices[block.row_start[r] as usize..block.row_start[r + 1] as usize]
    }

    /// Heap bytes held (capacities, including the buffers kept for the next build).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.blocks
            .iter()
            .map(|b| (b.row_start.capacity() + b.indices.capacity()) * size_of::<u32>())
            .sum::<usize>()
            + self.blocks.capacity() * size_of::<Block>()
    }
}
