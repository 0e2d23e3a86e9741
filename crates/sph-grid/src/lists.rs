//! CSR neighbour lists (one offsets array + one indices array), built from a [`NeighborGrid`].

use rayon::prelude::*;

use crate::grid::NeighborGrid;

/// Rows per parallel task while building the lists.
const ROWS_PER_BLOCK: usize = 2048;

/// One task's output: row lengths and the concatenated neighbour indices of its rows.
#[derive(Debug, Default, Clone)]
struct Block {
    row_len: Vec<u32>,
    indices: Vec<u32>,
}

/// Neighbour lists in compressed sparse row form: the neighbours of particle `i` are
/// `indices()[offsets()[i]..offsets()[i + 1]]`, in the order
/// [`NeighborGrid::for_each_neighbor`] visits them (so including `i` itself).
///
/// Worth it when the same neighbourhoods are walked two or more times per step: building costs
/// about 1.2 on-the-fly walks, each later pass about a third of one (crate README). Buffers are
/// reused across [`build`](Self::build) calls. Rows are in the grid's current index space, so
/// rebuild the lists after [`NeighborGrid::rebuild`] and after
/// [`NeighborGrid::mark_reordered`].
#[derive(Debug, Default, Clone)]
pub struct NeighborLists {
    offsets: Vec<usize>,
    indices: Vec<u32>,
    blocks: Vec<Block>,
}

impl NeighborLists {
    /// Empty lists (no rows).
    #[must_use]
    pub fn new() -> Self {
        Self {
            offsets: vec![0],
            indices: Vec::new(),
            blocks: Vec::new(),
        }
    }

    /// Fill the lists with every pair `|x_i − x_j| < radius` of the grid's last rebuild, in the
    /// grid's current index space, in parallel.
    pub fn build(&mut self, grid: &NeighborGrid, radius: f32) {
        let n = grid.particle_count();
        let block_count = n.div_ceil(ROWS_PER_BLOCK);
        self.blocks.resize_with(block_count, Block::default);
        self.blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(b, block)| {
                block.row_len.clear();
                block.indices.clear();
                let rows = b * ROWS_PER_BLOCK..((b + 1) * ROWS_PER_BLOCK).min(n);
                for i in rows {
                    let before = block.indices.len();
                    grid.for_each_neighbor_index(i, radius, |j| block.indices.push(j as u32));
                    block.row_len.push((block.indices.len() - before) as u32);
                }
            });

        self.offsets.clear();
        self.offsets.reserve(n + 1);
        self.offsets.push(0);
        let mut running = 0usize;
        for block in &self.blocks {
            for &len in &block.row_len {
                running += len as usize;
                self.offsets.push(running);
            }
        }
        self.indices.resize(running, 0);
        let mut parts: Vec<&mut [u32]> = Vec::with_capacity(block_count);
        let mut rest = self.indices.as_mut_slice();
        for block in &self.blocks {
            let (head, tail) = rest.split_at_mut(block.indices.len());
            parts.push(head);
            rest = tail;
        }
        parts
            .into_par_iter()
            .zip(self.blocks.par_iter())
            .for_each(|(dst, block)| dst.copy_from_slice(&block.indices));
    }

    /// Number of rows (particles).
    #[must_use]
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Whether there are no rows.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of stored (ordered) pairs.
    #[must_use]
    pub fn pair_count(&self) -> usize {
        self.indices.len()
    }

    /// The neighbours of particle `i`.
    ///
    /// # Panics
    /// If `i >= len()`.
    #[must_use]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Row offsets, `len() + 1` entries, starting at 0.
    #[must_use]
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// All neighbour indices, row after row.
    #[must_use]
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }
}
