//! The uniform grid: rebuilding (sorting particles by cell) and neighbour queries.

use std::mem::MaybeUninit;

use glam::Vec3;
use rayon::prelude::*;

use crate::error::GridError;
use crate::morton;

/// The internal cell width is `cell_size · (1 + CELL_WIDTH_MARGIN)`, a hair wider than asked.
///
/// Why: a pair accepted by the f32 test `|x_i − x_j|² < r²` with `r ≤ cell_size` has a true
/// per-axis separation below `cell_size` (rounding is monotone), but the cell coordinates
/// `floor(x / width)` are computed in f64 with a relative error of about 2⁻⁵². The margin makes a
/// separation below `cell_size` strictly less than one (widened) cell, with room for that error
/// for every position whose f32 spacing (ulp) is finer than a cell. Coarser than that, two distinct
/// f32 coordinates are at least a cell apart and only identical ones can pair up.
const CELL_WIDTH_MARGIN: f64 = 1.0 / 65536.0;

/// Relative slack on the ring count of queries with a radius larger than the cell size.
const RING_MARGIN: f64 = 1.0 / 1_048_576.0;

/// Rows of cells stored per occupied cell: the 3 × 3 rows `(dy, dz)`, each the contiguous run of
/// cells `x − 1, x, x + 1`.
const ROWS_PER_CELL: usize = 9;

/// Kernel choices of the query internals (`const AVX2: u8`): portable code; AVX2 packing the
/// offsets and squared distances of accepted lanes for the closure; AVX2 packing only the slots
/// (for callers that ignore offsets, such as the CSR build; the flush recomputes them).
const PORTABLE: u8 = 0;
const PACKED: u8 = 1;
const SLOTS_ONLY: u8 = 2;

/// Candidates distance-tested together in the inner loop (two SSE or one AVX register).
const LANES: usize = 8;

/// Accepted neighbours collected before they are handed to the caller's closure: filtering
/// first, then a tight loop of calls, avoids one mispredicted branch per 8 candidates.
const BATCH: usize = 128;

/// `COMPACT_LANES[mask]`: the indices of the set bits of `mask`, ascending, one per byte.
const COMPACT_LANES: [u64; 1 << LANES] = {
    let mut table = [0u64; 1 << LANES];
    let mut mask = 0;
    while mask < 1 << LANES {
        let (mut packed, mut count, mut lane) = (0u64, 0, 0);
        while lane < LANES {
            if mask & (1 << lane) != 0 {
                packed |= (lane as u64) << (8 * count);
                count += 1;
            }
            lane += 1;
        }
        table[mask] = packed;
        mask += 1;
    }
    table
};

/// Accepted slots waiting for the caller's closure; `slots[..len]` are initialised.
struct Batch {
    slots: [MaybeUninit<u32>; BATCH],
    /// Offsets `point − x_slot` and squared distances of the slots, left-packed alongside
    /// them by the AVX2 kernel only (the portable flush recomputes them).
    offsets: [[MaybeUninit<f32>; BATCH]; 3],
    dist2: [MaybeUninit<f32>; BATCH],
    len: usize,
}

impl Batch {
    #[inline(always)]
    fn new() -> Self {
        Self {
            slots: [const { MaybeUninit::uninit() }; BATCH],
            offsets: [[const { MaybeUninit::uninit() }; BATCH]; 3],
            dist2: [const { MaybeUninit::uninit() }; BATCH],
            len: 0,
        }
    }
}

/// The neighbour rows of the last cell a query ran from ([`NeighborGrid::cell_rows`]), so that
/// the particles of one cell, queried in turn, compute them once.
#[derive(Clone, Copy, Default)]
pub(crate) struct RowCache {
    /// The rows of the last cell (all empty before the first query: no slot is in them).
    rows: [[u32; 4]; ROWS_PER_CELL],
}

/// The runs of slots one query scans ([`NeighborGrid::runs_around`]): `starts[k]..ends[k]`
/// for `k < count`, then entries of length 0 (the one at `count` may hold any position).
struct Runs {
    starts: [u32; ROWS_PER_CELL + 1],
    ends: [u32; ROWS_PER_CELL + 1],
    count: usize,
    /// Chunks of the query's width the runs make up.
    chunks: u32,
}

impl Runs {
    /// No runs, every entry empty: what [`NeighborGrid::runs_around`] fills in.
    #[inline(always)]
    fn new() -> Self {
        Self {
            starts: [0; ROWS_PER_CELL + 1],
            ends: [0; ROWS_PER_CELL + 1],
            count: 0,
            chunks: 0,
        }
    }
}

/// The row `(dy, dz) = (0, 0)` of [`NeighborGrid::cell_rows`], whose middle run is the cell's
/// own slots.
const OWN_ROW: usize = 4;

impl RowCache {
    /// The rows around the cell of `slot` at `p` (its position in `grid`'s last rebuild). Valid
    /// for one rebuild only: use a new cache after [`NeighborGrid::rebuild`].
    #[inline]
    fn rows(&mut self, grid: &NeighborGrid, slot: usize, p: Vec3) -> &[[u32; 4]; ROWS_PER_CELL] {
        let [_, own_start, own_end, _] = self.rows[OWN_ROW];
        if !(own_start as usize..own_end as usize).contains(&slot) {
            self.rows = grid.cell_rows(cell_coords(p, grid.inv_cell_width));
        }
        &self.rows
    }
}

/// A neighbour cell is skipped when the distance from the particle to it is provably at least
/// the radius. Provably: the lower bound is shrunk by `PRUNE_SLACK` cells (rounding of the f64
/// cell coordinates, at most ~2⁻²² cells below `PRUNE_MAX_CELLS`) and compared with
/// `radius² · (1 + PRUNE_MARGIN)` (f32 rounding of the distance test, ~10⁻⁶ relative).
const PRUNE_SLACK: f64 = 1.0e-6;
const PRUNE_MARGIN: f32 = 1.0e-5;
const PRUNE_MAX_CELLS: f64 = (1u64 << 30) as f64;

/// The dense layout is used while its key range stays below `max(DENSE_RANGE_PER_PARTICLE · N,
/// DENSE_RANGE_FLOOR)`.
const DENSE_RANGE_PER_PARTICLE: usize = 8;
const DENSE_RANGE_FLOOR: usize = 1 << 16;
/// Cells per axis beyond which the dense layout is never used.
const DENSE_MAX_AXIS_CELLS: i128 = 1 << 20;

/// The largest particle count one grid accepts (indices are `u32`, one value is reserved).
pub const MAX_PARTICLES: usize = u32::MAX as usize - 1;

/// A raw pointer that rayon tasks may share to write *disjoint* indices of one buffer.
#[derive(Clone, Copy)]
struct SharedMut<T>(*mut T);

// SAFETY: the pointer is only used through `write`, whose callers guarantee that no two tasks
// touch the same index and that the buffer outlives the parallel section.
unsafe impl<T: Send> Send for SharedMut<T> {}
// SAFETY: as above; shared references to the wrapper only allow disjoint writes.
unsafe impl<T: Send> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    fn new(slice: &mut [T]) -> Self {
        Self(slice.as_mut_ptr())
    }

    /// Write `value` at `index`.
    ///
    /// # Safety
    /// `index` is in bounds of the slice this was made from, that slice is alive and not
    /// otherwise borrowed, and no other thread reads or writes `index` during the parallel pass.
    #[inline]
    unsafe fn write(self, index: usize, value: T) {
        // SAFETY: guaranteed by the caller (see above).
        unsafe { self.0.add(index).write(value) }
    }
}

/// Dense layout: the occupied box of cells, keyed by a compact row key (x in the low bits, y and
/// z Morton-interleaved above), with a table of `key → first slot` covering the whole key range.
#[derive(Debug, Default, Clone)]
struct Dense {
    /// Cell coordinates of the box's lower corner.
    lo: [i64; 3],
    /// Cells per axis.
    extent: [i64; 3],
    /// `dilated[a][c]`: the key bits of coordinate `c` (relative to `lo`) along axis `a`
    /// (the identity for x).
    dilated: [Vec<u32>; 3],
    /// `key_start[k]..key_start[k + 1]`: the sorted slots of the cell with row key `k`.
    key_start: Vec<u32>,
}

/// Sparse layout: 21-bit-per-axis row keys of cell coordinates relative to `origin` and clamped
/// to `0..2²¹`, stored sorted and unique, looked up by binary search.
#[derive(Debug, Default, Clone)]
struct Sparse {
    /// Chosen so the median particle sits mid-range: 2²⁰ cells of room either way before
    /// coordinates clamp.
    origin: [i64; 3],
    /// Sorted, unique keys of the occupied cells; index = cell index.
    cell_keys: Vec<u64>,
}

/// Buffers a rebuild sorts with, released at its end: kept, they held 7–15 bytes per particle
/// between rebuilds for nothing (their reallocation is a small share of a rebuild: 4 bytes per
/// particle, filled once).
#[derive(Debug, Default, Clone)]
struct Scratch {
    dense_keys: Vec<u32>,
    histograms: Vec<u32>,
    pairs: Vec<(u64, u32)>,
    sample: Vec<i64>,
}

/// Uniform-grid neighbour search over particle positions, rebuilt every step.
///
/// See the [crate docs](crate) for the algorithm, the index spaces and an example.
#[derive(Debug, Clone)]
pub struct NeighborGrid {
    cell_size: f32,
    cell_width: f64,
    inv_cell_width: f64,
    particle_count: usize,
    finite_count: usize,
    /// `order[slot]`: index (into the last rebuild's positions) of the particle at `slot`.
    /// Empty while `reordered` (the identity).
    order: Vec<u32>,
    /// `rank[i]`: slot of particle `i`; inverse of `order`. Empty while `reordered`.
    rank: Vec<u32>,
    /// Set by [`NeighborGrid::mark_reordered`] until the next rebuild: indices are slots, and
    /// `order` and `rank` (the identity) are not stored (8 bytes per particle).
    reordered: bool,
    /// Positions in slot order, struct-of-arrays, finite particles only, then `LANES` NaNs.
    xs: Vec<f32>,
    ys: Vec<f32>,
    zs: Vec<f32>,
    /// Occupied cells in sorted order: `cell_start[c]..cell_start[c + 1]` are its slots.
    cell_start: Vec<u32>,
    dense_layout: bool,
    /// The running CPU supports AVX2 and POPCNT (x86-64 only; checked once in `new`).
    #[cfg(target_arch = "x86_64")]
    has_avx2: bool,
    /// The running CPU supports AVX-512F, POPCNT and FMA (x86-64 only; checked once in `new`): the
    /// list build's 16-lane walk ([`NeighborGrid::append_neighbor_indices`]).
    #[cfg(target_arch = "x86_64")]
    has_avx512: bool,
    dense: Dense,
    sparse: Sparse,
    scratch: Scratch,
}

/// `|d|²` written out, the one formula both the grid and [`brute_force_neighbors`] use, so
/// that their f32 results agree bit for bit.
#[inline(always)]
pub(crate) fn distance_squared(dx: f32, dy: f32, dz: f32) -> f32 {
    (dx * dx) + (dy * dy) + (dz * dz)
}

/// `floor(v / width)` as an integer cell coordinate, saturating beyond ±2⁶³ cells (which keeps the
/// map monotone and 1-Lipschitz, so neighbouring coordinates stay neighbouring).
#[inline]
fn floor_cell(v: f32, inv_width: f64) -> i64 {
    floor_to_i64(f64::from(v) * inv_width)
}

/// `u.floor() as i64` without a libm call (baseline x86-64 has no rounding instruction):
/// truncate (saturating), then step down for negative non-integers.
#[inline]
fn floor_to_i64(u: f64) -> i64 {
    let t = u as i64;
    if (t as f64) > u {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `r > 0`, false for NaN.
#[inline]
fn is_positive(r: f32) -> bool {
    r > 0.0
}

#[inline]
fn is_finite(p: Vec3) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

impl NeighborGrid {
    /// An empty grid whose cells are `cell_size` metres wide.
    ///
    /// Use the kernel's support radius: queries with `radius ≤ cell_size` are the fast path.
    ///
    /// # Errors
    /// [`GridError::InvalidCellSize`] unless `cell_size` is finite and `> 0`.
    pub fn new(cell_size: f32) -> Result<Self, GridError> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(GridError::InvalidCellSize { cell_size });
        }
        Ok(Self::empty(cell_size))
    }

    /// A grid of `cell_size` (valid) with no particles.
    fn empty(cell_size: f32) -> Self {
        let width = f64::from(cell_size) * (1.0 + CELL_WIDTH_MARGIN);
        Self {
            cell_size,
            cell_width: width,
            inv_cell_width: 1.0 / width,
            particle_count: 0,
            finite_count: 0,
            order: Vec::new(),
            rank: Vec::new(),
            reordered: false,
            xs: vec![f32::NAN; LANES],
            ys: vec![f32::NAN; LANES],
            zs: vec![f32::NAN; LANES],
            cell_start: vec![0],
            dense_layout: true,
            #[cfg(target_arch = "x86_64")]
            has_avx2: std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("popcnt"),
            #[cfg(target_arch = "x86_64")]
            has_avx512: std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("popcnt")
                && std::arch::is_x86_feature_detected!("fma"),
            dense: Dense::default(),
            sparse: Sparse::default(),
            scratch: Scratch::default(),
        }
    }

    /// The cell size given to [`new`](Self::new), m.
    #[must_use]
    pub fn cell_size(&self) -> f32 {
        self.cell_size
    }

    /// Number of positions passed to the last [`rebuild`](Self::rebuild).
    #[must_use]
    pub fn particle_count(&self) -> usize {
        self.particle_count
    }

    /// Number of those positions that were finite (the others are never neighbours).
    #[must_use]
    pub fn finite_count(&self) -> usize {
        self.finite_count
    }

    /// Heap bytes held (capacities: the sorted copy of the positions, the cell tables and the
    /// buffers kept for the next rebuild).
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let u32s = self.order.capacity()
            + self.rank.capacity()
            + self.cell_start.capacity()
            + self.dense.dilated.iter().map(Vec::capacity).sum::<usize>()
            + self.dense.key_start.capacity()
            + self.scratch.dense_keys.capacity()
            + self.scratch.histograms.capacity();
        let f32s = self.xs.capacity() + self.ys.capacity() + self.zs.capacity();
        u32s * size_of::<u32>()
            + f32s * size_of::<f32>()
            + self.sparse.cell_keys.capacity() * size_of::<u64>()
            + self.scratch.pairs.capacity() * size_of::<(u64, u32)>()
            + self.scratch.sample.capacity() * size_of::<i64>()
    }

    /// Number of occupied cells after the last rebuild.
    #[must_use]
    pub fn occupied_cells(&self) -> usize {
        self.cell_start.len() - 1
    }

    /// Whether the last rebuild used the dense cell table (`true`, the fast path for a compact
    /// cloud) or the sparse sorted-key table (`false`, chosen when the particles' bounding box
    /// holds far more cells than particles, e.g. one particle flying away).
    #[must_use]
    pub fn uses_dense_table(&self) -> bool {
        self.dense_layout
    }

    /// The locality-preserving sort order of the last rebuild: the `k`-th particle in cell order
    /// is `positions[sorted_order()[k]]`. Particles with non-finite positions come last, in their
    /// original order. `None` after [`mark_reordered`](Self::mark_reordered): the order is then
    /// the identity, which the grid does not store.
    #[must_use]
    pub fn sorted_order(&self) -> Option<&[u32]> {
        (!self.reordered).then_some(&self.order[..])
    }

    /// Whether [`mark_reordered`](Self::mark_reordered) was called since the last rebuild.
    #[must_use]
    pub fn is_reordered(&self) -> bool {
        self.reordered
    }

    /// The slot of particle `i` (`i < particle_count`).
    #[inline(always)]
    fn slot_of(&self, i: usize) -> usize {
        if self.reordered {
            i
        } else {
            self.rank[i] as usize
        }
    }

    /// Sort `positions` into cells. Call once per step, after moving the particles.
    ///
    /// Afterwards every query returns indices into this `positions` slice (until
    /// [`mark_reordered`](Self::mark_reordered)). Positions with a NaN or infinite component are
    /// kept (they count in [`particle_count`](Self::particle_count)) but are never anyone's
    /// neighbour and have no neighbours. The tables are reused between rebuilds; the sort's
    /// scratch buffers are released at the end of each.
    ///
    /// # Errors
    /// [`GridError::TooManyParticles`] above [`MAX_PARTICLES`] positions.
    pub fn rebuild(&mut self, positions: &[Vec3]) -> Result<(), GridError> {
        let n = positions.len();
        if n > MAX_PARTICLES {
            return Err(GridError::TooManyParticles {
                count: n,
                max: MAX_PARTICLES,
            });
        }
        self.particle_count = n;
        self.reordered = false;
        self.order.resize(n, 0);
        self.rank.resize(n, 0);

        let bounds = finite_bounds(positions);
        let Some((min, max)) = bounds else {
            // Empty or all non-finite: every particle is in the trailing non-finite block.
            self.finite_count = 0;
            self.order
                .par_iter_mut()
                .enumerate()
                .for_each(|(s, o)| *o = s as u32);
            self.rank
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, r)| *r = i as u32);
            for coords in [&mut self.xs, &mut self.ys, &mut self.zs] {
                coords.clear();
                coords.resize(LANES, f32::NAN);
            }
            self.cell_start.clear();
            self.cell_start.push(0);
            self.dense_layout = true;
            self.dense.extent = [0; 3];
            return Ok(());
        };

        let inv = self.inv_cell_width;
        let lo = [
            floor_cell(min.x, inv),
            floor_cell(min.y, inv),
            floor_cell(min.z, inv),
        ];
        let hi = [
            floor_cell(max.x, inv),
            floor_cell(max.y, inv),
            floor_cell(max.z, inv),
        ];
        let extent: [i128; 3] = std::array::from_fn(|a| i128::from(hi[a]) - i128::from(lo[a]) + 1);
        let bits: [u32; 3] = std::array::from_fn(|a| {
            if extent[a] > DENSE_MAX_AXIS_CELLS {
                u32::MAX
            } else {
                morton::bits_for_extent(extent[a] as u64)
            }
        });
        let range_limit = (DENSE_RANGE_PER_PARTICLE * n).clamp(DENSE_RANGE_FLOOR, 1 << 31);
        let total_bits = bits.iter().try_fold(0u32, |acc, &b| acc.checked_add(b));
        let dense = matches!(total_bits, Some(t) if t <= 31 && (1usize << t) <= range_limit);

        if dense {
            let extent = std::array::from_fn(|a| extent[a] as i64);
            self.sort_dense(positions, lo, extent, bits);
        } else {
            let origin = self.sparse_origin(positions);
            self.sort_sparse(positions, origin);
        }
        self.dense_layout = dense;
        self.gather_positions(positions);
        self.find_cells();
        self.scratch = Scratch::default();
        Ok(())
    }

    /// Counting sort by compact row key (dense layout).
    fn sort_dense(&mut self, positions: &[Vec3], lo: [i64; 3], extent: [i64; 3], bits: [u32; 3]) {
        let n = positions.len();
        let masks = morton::compact_masks(bits);
        let total_bits: u32 = bits.iter().sum();
        let key_range = 1usize << total_bits;
        let dense = &mut self.dense;
        dense.lo = lo;
        dense.extent = extent;
        for a in 0..3 {
            let table = &mut dense.dilated[a];
            table.clear();
            table.extend((0..extent[a] as u64).map(|c| morton::deposit(c, masks[a]) as u32));
        }

        // Keys: one bucket per row key, plus bucket `key_range` for non-finite positions.
        let non_finite = key_range as u32;
        let keys = &mut self.scratch.dense_keys;
        keys.resize(n, 0);
        let inv = self.inv_cell_width;
        let tables = &dense.dilated;
        keys.par_iter_mut()
            .zip(positions.par_iter())
            .with_min_len(4096)
            .for_each(|(key, &p)| {
                *key = if is_finite(p) {
                    let x = (floor_cell(p.x, inv) - lo[0]) as usize;
                    let y = (floor_cell(p.y, inv) - lo[1]) as usize;
                    let z = (floor_cell(p.z, inv) - lo[2]) as usize;
                    tables[0][x] | tables[1][y] | tables[2][z]
                } else {
                    non_finite
                };
            });

        // Stable parallel counting sort: one histogram per chunk of particles.
        let buckets = key_range + 1;
        // One histogram per chunk: at most 8, at least 16 384 particles each, and all of them
        // together at most about two entries per particle (plus a floor), so memory stays O(N).
        let chunk_count = rayon::current_num_threads()
            .clamp(1, 8)
            .min(n.div_ceil(16_384))
            .min((2 * n + DENSE_RANGE_FLOOR) / buckets)
            .max(1);
        let chunk_len = n.div_ceil(chunk_count);
        let chunk_count = n.div_ceil(chunk_len);
        let histograms = &mut self.scratch.histograms;
        histograms.resize(chunk_count * buckets, 0);
        histograms
            .par_chunks_mut(buckets)
            .zip(keys.par_chunks(chunk_len))
            .for_each(|(hist, ks)| {
                hist.fill(0);
                for &k in ks {
                    hist[k as usize] += 1;
                }
            });
        let key_start = &mut dense.key_start;
        key_start.resize(buckets + 1, 0);
        let mut running = 0u32;
        for k in 0..buckets {
            key_start[k] = running;
            for c in 0..chunk_count {
                let h = &mut histograms[c * buckets + k];
                let count = *h;
                *h = running;
                running += count;
            }
        }
        key_start[buckets] = running;
        self.finite_count = key_start[key_range] as usize;

        let order = SharedMut::new(&mut self.order);
        histograms
            .par_chunks_mut(buckets)
            .zip(keys.par_chunks(chunk_len))
            .zip(self.rank.par_chunks_mut(chunk_len))
            .enumerate()
            .for_each(|(c, ((cursor, ks), ranks))| {
                let first = c * chunk_len;
                for (local, (&k, rank)) in ks.iter().zip(ranks.iter_mut()).enumerate() {
                    let slot = cursor[k as usize];
                    cursor[k as usize] = slot + 1;
                    *rank = slot;
                    // SAFETY: the cursors of all chunks partition `0..n` (exclusive prefix sums
                    // of the histograms), so every slot is written by exactly one iteration;
                    // `order` has length `n` and is not otherwise borrowed here.
                    unsafe { order.write(slot as usize, (first + local) as u32) };
                }
            });
    }

    /// Origin of the sparse key: per axis, the median cell of a sample of particles, less 2²⁰.
    fn sparse_origin(&mut self, positions: &[Vec3]) -> [i64; 3] {
        let inv = self.inv_cell_width;
        let stride = positions.len().div_ceil(1024).max(1);
        let sample = &mut self.scratch.sample;
        std::array::from_fn(|a| {
            sample.clear();
            sample.extend(
                positions
                    .iter()
                    .step_by(stride)
                    .filter(|p| is_finite(**p))
                    .map(|&p| cell_coords(p, inv)[a]),
            );
            if sample.is_empty() {
                return 0;
            }
            let mid = sample.len() / 2;
            let (_, median, _) = sample.select_nth_unstable(mid);
            median.saturating_sub(1 << 20)
        })
    }

    /// Comparison sort by sparse row key (sparse layout).
    fn sort_sparse(&mut self, positions: &[Vec3], origin: [i64; 3]) {
        let inv = self.inv_cell_width;
        self.sparse.origin = origin;
        let pairs = &mut self.scratch.pairs;
        pairs.resize(positions.len(), (0, 0));
        pairs
            .par_iter_mut()
            .zip(positions.par_iter())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, (pair, &p))| {
                let key = if is_finite(p) {
                    let [x, y, z] = sparse_relative(origin, cell_coords(p, inv));
                    morton::sparse_row_key(x as u64, y as u64, z as u64)
                } else {
                    u64::MAX
                };
                *pair = (key, i as u32);
            });
        pairs.par_sort_unstable();
        let finite = pairs.partition_point(|&(k, _)| k != u64::MAX);
        self.finite_count = finite;
        let rank = SharedMut::new(&mut self.rank);
        self.order
            .par_iter_mut()
            .zip(pairs.par_iter())
            .enumerate()
            .for_each(|(slot, (o, &(_, i)))| {
                *o = i;
                // SAFETY: `order` is a permutation of `0..n`, so each `i` is written once;
                // `rank` has length `n` and is not otherwise borrowed here.
                unsafe { rank.write(i as usize, slot as u32) };
            });
        let keys = &mut self.sparse.cell_keys;
        keys.clear();
        self.cell_start.clear();
        let mut previous = None;
        for (slot, &(k, _)) in pairs[..finite].iter().enumerate() {
            if previous != Some(k) {
                keys.push(k);
                self.cell_start.push(slot as u32);
                previous = Some(k);
            }
        }
        self.cell_start.push(finite as u32);
    }

    /// Copy the finite positions into slot order (struct of arrays).
    fn gather_positions(&mut self, positions: &[Vec3]) {
        let finite = self.finite_count;
        for coords in [&mut self.xs, &mut self.ys, &mut self.zs] {
            // `LANES` entries of padding (NaN: never within any radius) for the inner loop.
            coords.resize(finite + LANES, f32::NAN);
            coords[finite..].fill(f32::NAN);
        }
        self.xs
            .par_iter_mut()
            .zip(self.ys.par_iter_mut())
            .zip(self.zs.par_iter_mut())
            .zip(self.order[..finite].par_iter())
            .with_min_len(4096)
            .for_each(|(((x, y), z), &i)| {
                let p = positions[i as usize];
                *x = p.x;
                *y = p.y;
                *z = p.z;
            });
    }

    /// List the occupied cells (dense layout; the sparse sort lists them itself).
    fn find_cells(&mut self) {
        if self.dense_layout {
            self.cell_start.clear();
            let key_start = &self.dense.key_start;
            let key_range = key_start.len() - 2;
            for k in 0..key_range {
                if key_start[k + 1] > key_start[k] {
                    self.cell_start.push(key_start[k]);
                }
            }
            self.cell_start.push(self.finite_count as u32);
        }
    }

    /// The slot boundaries of the 9 neighbour rows of `cell` (a particle's cell coordinates in
    /// the last rebuild), for the row `r = (dy + 1) + 3 (dz + 1)`: `[s0, s1, s2, s3]` of its cells
    /// `x − 1` (`s0..s1`), `x` (`s1..s2`) and `x + 1` (`s2..s3`). Computed per query cell, not
    /// stored: a table of them held 16–28 bytes per particle (9 × 16 bytes per occupied cell);
    /// [`RowCache`] keeps the last cell's for the particles of one cell queried in turn.
    fn cell_rows(&self, cell: [i64; 3]) -> [[u32; 4]; ROWS_PER_CELL] {
        if self.dense_layout {
            return self.dense_cell_rows(cell);
        }
        let extent = self.axis_extent();
        let [x, y, z] = self.relative(cell);
        let mut out = [[0; 4]; ROWS_PER_CELL];
        let mut r = 0;
        for dz in -1..=1 {
            for dy in -1..=1 {
                let (ry, rz) = (y + dy, z + dz);
                if (0..extent[1]).contains(&ry) && (0..extent[2]).contains(&rz) {
                    let key = self.row_key(ry, rz) + x as u64;
                    out[r] = self.row_bounds(key, x > 0, x + 1 < extent[0]);
                }
                r += 1;
            }
        }
        out
    }

    /// [`Self::cell_rows`] in the dense layout, where `cell` (a particle's) lies in the box: the
    /// same slot boundaries, from the key table directly in i64 arithmetic. Against the general
    /// path (`examples/cpu_time.rs`, 1 M particles, 2 threads, three alternating runs): CSR
    /// build 99–102 against 110–125 ns per particle, forward walk 70 against 81–82.
    #[inline]
    fn dense_cell_rows(&self, cell: [i64; 3]) -> [[u32; 4]; ROWS_PER_CELL] {
        let d = &self.dense;
        let [x, y, z] = std::array::from_fn(|a| cell[a] - d.lo[a]);
        let (has_left, has_right) = (x > 0, x + 1 < d.extent[0]);
        let key_start = &d.key_start;
        let mut out = [[0; 4]; ROWS_PER_CELL];
        for (k, dz) in (-1..=1).enumerate() {
            let rz = z + dz;
            if !(0..d.extent[2]).contains(&rz) {
                continue;
            }
            let z_bits = d.dilated[2][rz as usize];
            for (j, dy) in (-1..=1).enumerate() {
                let ry = y + dy;
                if !(0..d.extent[1]).contains(&ry) {
                    continue;
                }
                let key = (d.dilated[1][ry as usize] | z_bits) as usize + x as usize;
                let (s1, s2) = (key_start[key], key_start[key + 1]);
                let s0 = if has_left { key_start[key - 1] } else { s1 };
                let s3 = if has_right { key_start[key + 2] } else { s2 };
                out[j + 3 * k] = [s0, s1, s2, s3];
            }
        }
        out
    }

    /// Cells per axis of the key space: the bounding box (dense) or 2²¹ (sparse).
    fn axis_extent(&self) -> [i128; 3] {
        if self.dense_layout {
            self.dense.extent.map(i128::from)
        } else {
            [i128::from(morton::SPARSE_AXIS_MAX) + 1; 3]
        }
    }

    /// Cell coordinates relative to the key space: `cell − lo` (dense; may be out of range), or
    /// relative to the sparse origin and clamped into range (sparse).
    #[inline]
    fn relative(&self, cell: [i64; 3]) -> [i128; 3] {
        if self.dense_layout {
            std::array::from_fn(|a| i128::from(cell[a]) - i128::from(self.dense.lo[a]))
        } else {
            sparse_relative(self.sparse.origin, cell)
        }
    }

    /// Key of the cell `(0, y, z)` (in-range relative coordinates); add x for the others.
    #[inline]
    fn row_key(&self, y: i128, z: i128) -> u64 {
        if self.dense_layout {
            let d = &self.dense;
            u64::from(d.dilated[1][y as usize] | d.dilated[2][z as usize])
        } else {
            morton::sparse_row_key(0, y as u64, z as u64)
        }
    }

    /// The slot boundaries `[s0, s1, s2, s3]` of the cells `key − 1`, `key` and `key + 1` of one
    /// row (`s0 = s1` without a left cell, `s3 = s2` without a right one): in the sparse layout
    /// one binary search, then a walk over at most three keys.
    #[inline]
    fn row_bounds(&self, key: u64, has_left: bool, has_right: bool) -> [u32; 4] {
        if self.dense_layout {
            let s1 = self.boundary(key);
            let s2 = self.boundary(key + 1);
            let s0 = if has_left { self.boundary(key - 1) } else { s1 };
            let s3 = if has_right {
                self.boundary(key + 2)
            } else {
                s2
            };
            return [s0, s1, s2, s3];
        }
        let keys = &self.sparse.cell_keys;
        let first = if has_left { key - 1 } else { key };
        let mut c = keys.partition_point(|&k| k < first);
        let mut below = |limit: u64| {
            while c < keys.len() && keys[c] < limit {
                c += 1;
            }
            self.cell_start[c]
        };
        let s0 = below(first);
        let s1 = below(key);
        let s2 = below(key + 1);
        let s3 = if has_right { below(key + 2) } else { s2 };
        [s0, s1, s2, s3]
    }

    /// First slot of the first occupied cell whose key is `>= key`.
    #[inline]
    fn boundary(&self, key: u64) -> u32 {
        if self.dense_layout {
            self.dense.key_start[key as usize]
        } else {
            let c = self.sparse.cell_keys.partition_point(|&k| k < key);
            self.cell_start[c]
        }
    }

    /// Visit every neighbour `j` of particle `i` with `|x_i − x_j| < radius`, including `i`
    /// itself, calling `visit(j, x_i − x_j, |x_i − x_j|²)`.
    ///
    /// `j` and `i` index the positions of the last [`rebuild`](Self::rebuild) (or the reordered
    /// arrays after [`mark_reordered`](Self::mark_reordered)); offsets and distances use those
    /// positions, in f32, with exactly the formula of [`brute_force_neighbors`]. Neighbours come
    /// in a fixed (deterministic) order. Takes `&self`: call it from any number of threads, e.g.
    /// inside `par_iter` over particles. A particle with a non-finite position visits nothing.
    ///
    /// `radius ≤ cell_size` is the fast path (precomputed cell ranges); a larger radius is still
    /// exact, by scanning more cells.
    ///
    /// # Panics
    /// If `i >= particle_count()`.
    #[inline]
    pub fn for_each_neighbor<F>(&self, i: usize, radius: f32, visit: F)
    where
        F: FnMut(usize, Vec3, f32),
    {
        self.walk::<PACKED, false, F>(i, radius, &mut RowCache::default(), visit);
    }

    /// [`for_each_neighbor`](Self::for_each_neighbor) for callers that use only `j` (the CSR
    /// build): the AVX2 kernel skips packing offsets and distances (same visits, same order).
    /// `cache` keeps the last query cell's rows: ask for the particles of a cell in turn.
    #[inline]
    pub(crate) fn for_each_neighbor_index<F>(
        &self,
        i: usize,
        radius: f32,
        cache: &mut RowCache,
        mut visit: F,
    ) where
        F: FnMut(usize),
    {
        self.walk::<SLOTS_ONLY, false, _>(i, radius, cache, |j, _, _| visit(j));
    }

    /// Appends to `out` the neighbours of particle `i` within `radius`, as
    /// [`for_each_neighbor_index`](Self::for_each_neighbor_index) visits them (same indices,
    /// same order): the lists' build. On CPUs with AVX-512F, for a radius up to the cell size,
    /// a 16-lane walk that compresses the accepted slots straight into `out` (no batch, no
    /// per-neighbour call); otherwise that walk, pushing each index.
    #[inline]
    pub(crate) fn append_neighbor_indices(
        &self,
        i: usize,
        radius: f32,
        cache: &mut RowCache,
        out: &mut Vec<u32>,
    ) {
        self.append_neighbor_indices_summing(i, radius, None, cache, out);
    }

    /// [`append_neighbor_indices`](Self::append_neighbor_indices), also returning
    /// `Σ_j max(1 − r_ij² · inv_kernel_radius2, 0)³` over the appended neighbours when
    /// `inv_kernel_radius2` is given (0 otherwise): the poly6 kernel's shape, from the walk's
    /// own `r²` (`distance_squared`'s formula). The AVX-512 walk sums in its registers (the
    /// lanes within h, `1 − r²/h²` by a fused multiply-add); the others sum over the appended
    /// row afterwards.
    #[inline]
    pub(crate) fn append_neighbor_indices_summing(
        &self,
        i: usize,
        radius: f32,
        inv_kernel_radius2: Option<f32>,
        cache: &mut RowCache,
        out: &mut Vec<u32>,
    ) -> f32 {
        #[cfg(target_arch = "x86_64")]
        if self.has_avx512 && radius > 0.0 && radius <= self.cell_size && i < self.particle_count {
            // SAFETY: `has_avx512` is only set when the running CPU reports AVX-512F, POPCNT and
            // FMA.
            return unsafe {
                match inv_kernel_radius2 {
                    Some(inv) => {
                        self.append_neighbor_slots_avx512::<true>(i, radius, inv, cache, out)
                    }
                    None => self.append_neighbor_slots_avx512::<false>(i, radius, 0.0, cache, out),
                }
            };
        }
        let first_new = out.len();
        self.for_each_neighbor_index(i, radius, cache, |j| out.push(j as u32));
        let Some(inv_kernel_radius2) = inv_kernel_radius2 else {
            return 0.0;
        };
        let slot = self.slot_of(i);
        let p = Vec3::new(self.xs[slot], self.ys[slot], self.zs[slot]);
        out[first_new..]
            .iter()
            .map(|&j| {
                let s = self.slot_of(j as usize);
                let q = Vec3::new(self.xs[s], self.ys[s], self.zs[s]);
                let d = p - q;
                let t = (1.0 - distance_squared(d.x, d.y, d.z) * inv_kernel_radius2).max(0.0);
                t * t * t
            })
            .sum()
    }

    /// [`append_neighbor_indices`](Self::append_neighbor_indices)' AVX-512 walk: the same runs
    /// as the other walks, each scanned 16 slots at a time with masked loads (lanes past the run
    /// are neither read nor accepted), the same IEEE distance test (no fused multiply-add, so
    /// the same pairs), and the accepted slots compressed in a register and stored whole at
    /// `out`'s end, in order (the memory form of the compress is far slower on Intel cores).
    /// With `SUM`, also returns the poly6 shape over the row for `inv_kernel_radius2` (see
    /// [`append_neighbor_indices_summing`](Self::append_neighbor_indices_summing)); without, 0
    /// (and the plain walk carries no test for it).
    ///
    /// # Safety
    /// The CPU must support AVX-512F, POPCNT and FMA; `i` must be below the particle count and
    /// `0 < radius <= cell_size`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,popcnt,fma")]
    unsafe fn append_neighbor_slots_avx512<const SUM: bool>(
        &self,
        i: usize,
        radius: f32,
        inv_kernel_radius2: f32,
        cache: &mut RowCache,
        out: &mut Vec<u32>,
    ) -> f32 {
        use std::arch::x86_64::{
            _CMP_LT_OQ, _mm512_add_epi32, _mm512_add_ps, _mm512_cmp_ps_mask, _mm512_fnmadd_ps,
            _mm512_mask3_fmadd_ps, _mm512_maskz_compress_epi32, _mm512_maskz_loadu_ps,
            _mm512_mul_ps, _mm512_reduce_add_ps, _mm512_set1_epi32, _mm512_set1_ps,
            _mm512_setr_epi32, _mm512_setzero_ps, _mm512_storeu_si512, _mm512_sub_ps,
        };
        const WIDE: usize = 16;
        debug_assert!(i < self.particle_count);
        let slot = self.slot_of(i);
        if slot >= self.finite_count {
            return 0.0;
        }
        let p = Vec3::new(self.xs[slot], self.ys[slot], self.zs[slot]);
        let r2 = radius * radius;
        let mut runs = Runs::new();
        self.runs_around::<WIDE>(p, slot, 0, r2, cache, &mut runs);
        // Room for every lane of every chunk, so that the compressed stores stay in capacity.
        out.reserve(runs.chunks as usize * WIDE);
        let first_new = out.len();
        let mut len = first_new;
        // SAFETY: AVX-512F is enabled for this function (required of the caller). Each run
        // lies within `0..finite_count`, so the masked loads read only slots `t..end` of the
        // coordinate arrays (masked-off lanes are not accessed). The store of chunk `c` (of
        // `chunks`) writes `WIDE` values at `len`, and `len` is at most `c · WIDE` past the
        // length on entry (each chunk adds at most `WIDE`), so every store ends within the
        // `chunks · WIDE` reserved above; `len` then counts only accepted slots, all written,
        // so `set_len` covers initialised values only.
        let total = unsafe {
            let (px, py, pz) = (
                _mm512_set1_ps(p.x),
                _mm512_set1_ps(p.y),
                _mm512_set1_ps(p.z),
            );
            let radius2 = _mm512_set1_ps(r2);
            let inv_h2 = _mm512_set1_ps(inv_kernel_radius2);
            let (one, mut sum) = (_mm512_set1_ps(1.0), _mm512_setzero_ps());
            // h², from 1/h² (the compare keeps t ≥ 0 on the lanes summed, up to rounding).
            let kernel2 = _mm512_set1_ps(inv_kernel_radius2.recip());
            let lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
            let dst = out.as_mut_ptr();
            // One loop over all chunks, stepping from run to run by selects (as the other
            // walks): one loop exit per particle instead of one per run.
            let (mut k, mut t, mut end) = (0, runs.starts[0], runs.ends[0]);
            for _ in 0..runs.chunks {
                // `t < end`: every chunk scanned lies in a run, so at least one lane is valid.
                let valid = (u32::MAX >> (32 - (end - t).min(WIDE as u32))) as u16;
                let at = t as usize;
                let dx = _mm512_sub_ps(px, _mm512_maskz_loadu_ps(valid, self.xs.as_ptr().add(at)));
                let dy = _mm512_sub_ps(py, _mm512_maskz_loadu_ps(valid, self.ys.as_ptr().add(at)));
                let dz = _mm512_sub_ps(pz, _mm512_maskz_loadu_ps(valid, self.zs.as_ptr().add(at)));
                // `(dx² + dy²) + dz²`, as `distance_squared`.
                let d2 = _mm512_add_ps(
                    _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                    _mm512_mul_ps(dz, dz),
                );
                let accepted = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(d2, radius2) & valid;
                if SUM {
                    // t = 1 − r²/h², t³ added on the accepted lanes within h.
                    let within = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(d2, kernel2) & accepted;
                    let w = _mm512_fnmadd_ps(d2, inv_h2, one);
                    sum = _mm512_mask3_fmadd_ps(_mm512_mul_ps(w, w), w, sum, within);
                }
                let slots = _mm512_add_epi32(lanes, _mm512_set1_epi32(t as i32));
                // The lanes past the accepted ones are overwritten by the next store or
                // left past `len`.
                _mm512_storeu_si512(
                    dst.add(len).cast(),
                    _mm512_maskz_compress_epi32(accepted, slots),
                );
                len += accepted.count_ones() as usize;
                t += WIDE as u32;
                let next = t >= end;
                k += usize::from(next);
                // `k <= count <= ROWS_PER_CELL`: the entry after the last run is never scanned.
                t = std::hint::select_unpredictable(next, runs.starts[k], t);
                end = std::hint::select_unpredictable(next, runs.ends[k], end);
            }
            out.set_len(len);
            if SUM { _mm512_reduce_add_ps(sum) } else { 0.0 }
        };
        if !self.reordered {
            // Slots to the indices of the last rebuild's positions.
            for j in &mut out[first_new..] {
                *j = self.order[*j as usize];
            }
        }
        total
    }

    /// Visit the neighbours `j ≠ i` of particle `i` that come *after* it in the grid's cell
    /// order (slot order: [`sorted_order`](Self::sorted_order)), calling
    /// `visit(j, x_i − x_j, |x_i − x_j|²)`. Over all `i`, every unordered neighbour pair is
    /// visited exactly once: the half of the work for pairwise-symmetric sums (a force applied
    /// as `+f` to `i` and `−f` to `j`). Same exactness, indices and deterministic order as
    /// [`for_each_neighbor`](Self::for_each_neighbor), of which it visits a subset.
    ///
    /// # Panics
    /// If `i >= particle_count()`.
    #[inline]
    pub fn for_each_forward_neighbor<F>(&self, i: usize, radius: f32, visit: F)
    where
        F: FnMut(usize, Vec3, f32),
    {
        self.walk::<PACKED, true, F>(i, radius, &mut RowCache::default(), visit);
    }

    /// The walks' dispatch: the AVX2 kernel in its `AVX2` form when the CPU has it, else the
    /// portable one.
    #[inline]
    fn walk<const AVX2: u8, const FORWARD: bool, F>(
        &self,
        i: usize,
        radius: f32,
        cache: &mut RowCache,
        visit: F,
    ) where
        F: FnMut(usize, Vec3, f32),
    {
        #[cfg(target_arch = "x86_64")]
        if self.has_avx2 {
            // SAFETY: `has_avx2` is only set when the running CPU reports AVX2 and POPCNT.
            unsafe { self.for_each_neighbor_avx2::<AVX2, FORWARD, F>(i, radius, cache, visit) };
            return;
        }
        self.for_each_neighbor_impl::<PORTABLE, FORWARD, F>(i, radius, cache, visit);
    }

    /// [`for_each_neighbor`](Self::for_each_neighbor) compiled for AVX2 (8-wide distance tests;
    /// the same IEEE operations, so the same results).
    ///
    /// # Safety
    /// The CPU must support AVX2 and POPCNT.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    unsafe fn for_each_neighbor_avx2<const AVX2: u8, const FORWARD: bool, F>(
        &self,
        i: usize,
        radius: f32,
        cache: &mut RowCache,
        visit: F,
    ) where
        F: FnMut(usize, Vec3, f32),
    {
        self.for_each_neighbor_impl::<AVX2, FORWARD, F>(i, radius, cache, visit);
    }

    #[inline(always)]
    /// The query behind both public walks; `FORWARD` keeps only slots after `i`'s own.
    fn for_each_neighbor_impl<const AVX2: u8, const FORWARD: bool, F>(
        &self,
        i: usize,
        radius: f32,
        cache: &mut RowCache,
        mut visit: F,
    ) where
        F: FnMut(usize, Vec3, f32),
    {
        assert!(
            i < self.particle_count,
            "particle {i} of a grid of {}",
            self.particle_count
        );
        let slot = self.slot_of(i);
        if slot >= self.finite_count {
            return;
        }
        let p = Vec3::new(self.xs[slot], self.ys[slot], self.zs[slot]);
        if !(radius > 0.0 && radius <= self.cell_size) {
            if FORWARD {
                let mut forward = |j: usize, offset: Vec3, d2: f32| {
                    if self.slot_of(j) > slot {
                        visit(j, offset, d2);
                    }
                };
                self.visit_point::<AVX2, _>(p, radius, &mut forward);
            } else {
                self.visit_point::<AVX2, F>(p, radius, &mut visit);
            }
            return;
        }
        // Forward walks scan only slots after the particle's own.
        let first = if FORWARD { slot as u32 + 1 } else { 0 };
        let r2 = radius * radius;
        let mut runs = Runs::new();
        self.runs_around::<LANES>(p, slot, first, r2, cache, &mut runs);
        let Runs {
            starts,
            ends,
            chunks,
            ..
        } = &runs;
        let chunks = *chunks;
        // ... scanned as one loop of `chunks` chunks of `LANES` slots, stepping from run to run
        // by selects: one loop exit per particle instead of one hard-to-predict exit per row.
        let mut batch = Batch::new();
        let (mut k, mut t, mut end) = (0, starts[0], ends[0]);
        for _ in 0..chunks {
            if batch.len > BATCH - LANES {
                self.flush::<AVX2, F>(p, &mut batch, &mut visit);
            }
            let valid = !(u32::MAX << (end - t).min(LANES as u32));
            self.scan_chunk_dispatch::<AVX2>(p, r2, t as usize, valid, &mut batch);
            t += LANES as u32;
            let next = t >= end;
            k += usize::from(next);
            // `k <= runs <= ROWS_PER_CELL`: the entry after the last run is never scanned.
            t = std::hint::select_unpredictable(next, starts[k], t);
            end = std::hint::select_unpredictable(next, ends[k], end);
        }
        self.flush::<AVX2, F>(p, &mut batch, &mut visit);
    }

    /// The runs of slots a fast-path query of `p` (at `slot`, radius² `r2`) scans: each of the
    /// 3 × 3 rows around its cell is one contiguous run of slots; rows, and the end cells of
    /// rows, that are provably out of reach are dropped, as are slots before `first`. Listed
    /// without branches, the non-empty runs first, into `out` (empty on entry); `chunks` counts
    /// chunks of `CHUNK` slots.
    #[inline(always)]
    fn runs_around<const CHUNK: usize>(
        &self,
        p: Vec3,
        slot: usize,
        first: u32,
        r2: f32,
        cache: &mut RowCache,
        out: &mut Runs,
    ) {
        let prune2 = r2 * (1.0 + PRUNE_MARGIN);
        let gaps = if prune2.is_finite() {
            self.pruning_gaps(p)
        } else {
            [[0.0; 3]; 3] // radius² overflows f32: nothing is provably out of reach
        };
        let rows = cache.rows(self, slot, p);
        let [gx_lo, _, gx_hi] = gaps[0];
        let mut r = 0;
        for gz in gaps[2] {
            for gy in gaps[1] {
                let [s0, s1, s2, s3] = rows[r];
                r += 1;
                let gyz = gy + gz;
                let lo = (if gx_lo + gyz < prune2 { s0 } else { s1 }).max(first);
                let hi = if gyz >= prune2 {
                    lo
                } else if gx_hi + gyz < prune2 {
                    s3
                } else {
                    s2
                }
                .max(lo);
                out.starts[out.count] = lo;
                out.ends[out.count] = hi;
                out.count += usize::from(hi > lo);
                out.chunks += (hi - lo).div_ceil(CHUNK as u32);
            }
        }
    }

    /// Squared lower bounds on the distance from `p` to the cells at offsets −1, 0, +1 along each
    /// axis: `[frac · width, 0, (1 − frac) · width]²`, shrunk by a slack that covers the rounding
    /// of the cell coordinates, and all zero (no pruning) far from the origin.
    #[inline]
    fn pruning_gaps(&self, p: Vec3) -> [[f32; 3]; 3] {
        let (width, inv) = (self.cell_width, self.inv_cell_width);
        [
            axis_gaps(p.x, width, inv),
            axis_gaps(p.y, width, inv),
            axis_gaps(p.z, width, inv),
        ]
    }

    /// Visit every particle `j` with `|point − x_j| < radius`, calling
    /// `visit(j, point − x_j, |point − x_j|²)`. For probes and boundary samples: `point` need not
    /// be a particle, and may lie anywhere. A non-finite `point` or a radius that is not `> 0`
    /// visits nothing. Indices as in [`for_each_neighbor`](Self::for_each_neighbor).
    pub fn for_each_neighbor_of_point<F>(&self, point: Vec3, radius: f32, mut visit: F)
    where
        F: FnMut(usize, Vec3, f32),
    {
        self.visit_point::<PORTABLE, F>(point, radius, &mut visit);
    }

    /// The general query: rings of cells around `point`, or a scan of every particle when that
    /// is cheaper (huge radius).
    fn visit_point<const AVX2: u8, F>(&self, point: Vec3, radius: f32, visit: &mut F)
    where
        F: FnMut(usize, Vec3, f32),
    {
        if !is_finite(point) || !is_positive(radius) || self.finite_count == 0 {
            return;
        }
        let r2 = radius * radius;
        let reach = f64::from(radius) * self.inv_cell_width * (1.0 + RING_MARGIN);
        let rings = if reach < 1.0e6 {
            reach.floor() as i64 + 1
        } else {
            i64::MAX
        };
        let rows_in_box = (2 * i128::from(rings) + 1).pow(2);
        if rings == i64::MAX || rows_in_box > 4 * self.occupied_cells() as i128 + 64 {
            let mut batch = Batch::new();
            self.scan_slots::<AVX2, F>(point, r2, 0, self.finite_count, &mut batch, visit);
            self.flush::<AVX2, F>(point, &mut batch, visit);
            return;
        }
        let [x, y, z] = self.relative(cell_coords(point, self.inv_cell_width));
        let extent = self.axis_extent();
        let k = i128::from(rings);
        let (x_lo, x_hi) = ((x - k).max(0), (x + k).min(extent[0] - 1));
        if x_lo > x_hi {
            return;
        }
        let mut batch = Batch::new();
        for rz in (z - k).max(0)..=(z + k).min(extent[2] - 1) {
            for ry in (y - k).max(0)..=(y + k).min(extent[1] - 1) {
                let key = self.row_key(ry, rz);
                let a = self.boundary(key + x_lo as u64);
                let b = self.boundary(key + x_hi as u64 + 1);
                self.scan_slots::<AVX2, F>(point, r2, a as usize, b as usize, &mut batch, visit);
            }
        }
        self.flush::<AVX2, F>(point, &mut batch, visit);
    }

    /// The inner loop: distance test of `point` against slots `a..b`, `LANES` at a time
    /// (vectorised; the position arrays are padded so the last chunk may read past `b`, and a
    /// mask drops those lanes). Accepted slots are appended to `batch` without branching on the
    /// outcome; a full batch is flushed to `visit`.
    #[inline(always)]
    fn scan_slots<const AVX2: u8, F>(
        &self,
        point: Vec3,
        r2: f32,
        a: usize,
        b: usize,
        batch: &mut Batch,
        visit: &mut F,
    ) where
        F: FnMut(usize, Vec3, f32),
    {
        debug_assert!(a <= b && b <= self.finite_count);
        debug_assert!(self.xs.len() == self.finite_count + LANES);
        let b = b.min(self.finite_count);
        let mut t = a;
        while t < b {
            if batch.len > BATCH - LANES {
                self.flush::<AVX2, F>(point, batch, visit);
            }
            // Lanes past `b` (only in the last chunk of a run) are dropped by the mask.
            let valid = !(u32::MAX << (b - t).min(LANES));
            self.scan_chunk_dispatch::<AVX2>(point, r2, t, valid, batch);
            t += LANES;
        }
    }

    /// One chunk: [`scan_chunk_avx2`](Self::scan_chunk_avx2) when `AVX2`, else
    /// [`scan_chunk`](Self::scan_chunk). `AVX2` may only be true inside
    /// `for_each_neighbor_avx2`. Needs `t < finite_count` and `batch.len <= BATCH - LANES`.
    #[inline(always)]
    fn scan_chunk_dispatch<const AVX2: u8>(
        &self,
        point: Vec3,
        r2: f32,
        t: usize,
        valid: u32,
        batch: &mut Batch,
    ) {
        #[cfg(target_arch = "x86_64")]
        if AVX2 != PORTABLE {
            // SAFETY: `AVX2` is only non-zero inside `for_each_neighbor_avx2`, which runs only on
            // CPUs with AVX2 and POPCNT; the bounds are required of the caller, as
            // `scan_chunk_avx2` requires.
            unsafe { self.scan_chunk_avx2::<AVX2>(point, r2, t, valid, batch) };
            return;
        }
        self.scan_chunk(point, r2, t, valid, batch);
    }

    /// One chunk of [`scan_slots`](Self::scan_slots), portable: distance-test slots
    /// `t..t + LANES` and append those accepted (and in `valid`) to `batch`. Needs
    /// `t < finite_count` and `batch.len <= BATCH - LANES`.
    #[inline(always)]
    fn scan_chunk(&self, point: Vec3, r2: f32, t: usize, valid: u32, batch: &mut Batch) {
        debug_assert!(t < self.finite_count && batch.len <= BATCH - LANES);
        // SAFETY: `t < finite_count` (required of the caller) and the coordinate arrays hold
        // `finite_count + LANES` values (padding), so `t..t + LANES` is in bounds of each.
        let (xs, ys, zs) = unsafe {
            (
                &*self.xs.as_ptr().add(t).cast::<[f32; LANES]>(),
                &*self.ys.as_ptr().add(t).cast::<[f32; LANES]>(),
                &*self.zs.as_ptr().add(t).cast::<[f32; LANES]>(),
            )
        };
        let mut d2 = [0.0f32; LANES];
        for k in 0..LANES {
            d2[k] = distance_squared(point.x - xs[k], point.y - ys[k], point.z - zs[k]);
        }
        let mask = lanes_below(&d2, r2) & valid;
        // Left-pack the accepted lanes: the table lists the set bits of `mask`, one byte
        // each; all 8 entries are written (those past the count are overwritten later).
        let packed = COMPACT_LANES[mask as usize];
        // SAFETY: `batch.len <= BATCH - LANES` (required of the caller), so `len..len + LANES` is
        // in bounds.
        let dst = unsafe {
            &mut *batch
                .slots
                .as_mut_ptr()
                .add(batch.len)
                .cast::<[MaybeUninit<u32>; LANES]>()
        };
        for (k, d) in dst.iter_mut().enumerate() {
            d.write(t as u32 + ((packed >> (8 * k)) & 0xff) as u32);
        }
        batch.len += mask.count_ones() as usize;
    }

    /// [`scan_chunk`](Self::scan_chunk) in AVX2 intrinsics: one 8-wide distance test (the same
    /// IEEE operations in the same order, no fused multiply-add, so bit-identical results),
    /// then the accepted lanes left-packed with one byte-to-dword widening of the table entry;
    /// with `AVX2 == PACKED` their offsets and squared distances are packed alongside.
    ///
    /// # Safety
    /// The CPU must support AVX2 and POPCNT; `t < finite_count` and
    /// `batch.len <= BATCH - LANES`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,popcnt")]
    #[inline]
    unsafe fn scan_chunk_avx2<const AVX2: u8>(
        &self,
        point: Vec3,
        r2: f32,
        t: usize,
        valid: u32,
        batch: &mut Batch,
    ) {
        use std::arch::x86_64::{
            _CMP_LT_OQ, _mm_cvtsi64_si128, _mm256_add_epi32, _mm256_add_ps, _mm256_cmp_ps,
            _mm256_cvtepu8_epi32, _mm256_loadu_ps, _mm256_movemask_ps, _mm256_mul_ps,
            _mm256_permutevar8x32_ps, _mm256_set1_epi32, _mm256_set1_ps, _mm256_storeu_ps,
            _mm256_storeu_si256, _mm256_sub_ps,
        };
        debug_assert!(t < self.finite_count && batch.len <= BATCH - LANES);
        // SAFETY: the caller guarantees AVX2 and `t < finite_count`; the coordinate arrays hold
        // `finite_count + LANES` values, so the unaligned 8-wide loads stay in bounds; the store
        // writes `batch.slots[len..len + LANES]`, in bounds as `len <= BATCH - LANES`.
        unsafe {
            let dx = _mm256_sub_ps(
                _mm256_set1_ps(point.x),
                _mm256_loadu_ps(self.xs.as_ptr().add(t)),
            );
            let dy = _mm256_sub_ps(
                _mm256_set1_ps(point.y),
                _mm256_loadu_ps(self.ys.as_ptr().add(t)),
            );
            let dz = _mm256_sub_ps(
                _mm256_set1_ps(point.z),
                _mm256_loadu_ps(self.zs.as_ptr().add(t)),
            );
            // `(dx² + dy²) + dz²`, as `distance_squared`.
            let d2 = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            let below = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, _mm256_set1_ps(r2));
            let mask = (_mm256_movemask_ps(below) as u32) & valid;
            let lanes =
                _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(COMPACT_LANES[mask as usize] as i64));
            let slots = _mm256_add_epi32(lanes, _mm256_set1_epi32(t as i32));
            let len = batch.len;
            _mm256_storeu_si256(batch.slots.as_mut_ptr().add(len).cast(), slots);
            if AVX2 == PACKED {
                for (dst, v) in batch.offsets.iter_mut().zip([dx, dy, dz]) {
                    _mm256_storeu_ps(
                        dst.as_mut_ptr().add(len).cast(),
                        _mm256_permutevar8x32_ps(v, lanes),
                    );
                }
                _mm256_storeu_ps(
                    batch.dist2.as_mut_ptr().add(len).cast(),
                    _mm256_permutevar8x32_ps(d2, lanes),
                );
            }
            batch.len += mask.count_ones() as usize;
        }
    }

    /// Call `visit` for every slot collected in `batch`, then empty it. With `AVX2` the offsets
    /// and distances stored by the AVX2 kernel are passed on; otherwise they are recomputed
    /// with the same f32 operations as the test (the same values either way).
    #[inline(always)]
    fn flush<const AVX2: u8, F>(&self, point: Vec3, batch: &mut Batch, visit: &mut F)
    where
        F: FnMut(usize, Vec3, f32),
    {
        if AVX2 == PACKED {
            for k in 0..batch.len {
                // SAFETY: entries `..len` of `slots`, `offsets` and `dist2` were all written by
                // `scan_chunk_avx2::<PACKED>` (the only kernel used when `AVX2 == PACKED`) before
                // `len` grew past them; `len <= BATCH`.
                let (s, dx, dy, dz, d2) = unsafe {
                    (
                        batch.slots.get_unchecked(k).assume_init() as usize,
                        batch.offsets[0].get_unchecked(k).assume_init(),
                        batch.offsets[1].get_unchecked(k).assume_init(),
                        batch.offsets[2].get_unchecked(k).assume_init(),
                        batch.dist2.get_unchecked(k).assume_init(),
                    )
                };
                let j = if self.reordered {
                    s
                } else {
                    // SAFETY: only slots `< finite_count` (accepted lanes) are collected, and
                    // `order` (stored unless `reordered`) is at least `finite_count` long.
                    unsafe { *self.order.get_unchecked(s) as usize }
                };
                visit(j, Vec3::new(dx, dy, dz), d2);
            }
            batch.len = 0;
            return;
        }
        for slot in &batch.slots[..batch.len] {
            // SAFETY: `slots[..len]` were written by `scan_slots` before `len` grew past them.
            let s = unsafe { slot.assume_init() } as usize;
            // SAFETY: only slots `< finite_count` (accepted lanes) are collected, and the
            // coordinate arrays and `order` (stored unless `reordered`) are at least
            // `finite_count` long.
            let (x, y, z, j) = unsafe {
                (
                    *self.xs.get_unchecked(s),
                    *self.ys.get_unchecked(s),
                    *self.zs.get_unchecked(s),
                    if self.reordered {
                        s
                    } else {
                        *self.order.get_unchecked(s) as usize
                    },
                )
            };
            let offset = Vec3::new(point.x - x, point.y - y, point.z - z);
            visit(j, offset, distance_squared(offset.x, offset.y, offset.z));
        }
        batch.len = 0;
    }

    /// Gather `src` into sorted order: `dst[k] = src[sorted_order()[k]]`, in parallel.
    ///
    /// # Errors
    /// [`GridError::LengthMismatch`] unless both slices have
    /// [`particle_count`](Self::particle_count) entries.
    pub fn permute_into<T: Copy + Send + Sync>(
        &self,
        src: &[T],
        dst: &mut [T],
    ) -> Result<(), GridError> {
        self.check_len("source slice", src.len())?;
        self.check_len("destination slice", dst.len())?;
        if self.reordered {
            dst.copy_from_slice(src);
            return Ok(());
        }
        dst.par_iter_mut()
            .zip(self.order.par_iter())
            .with_min_len(4096)
            .for_each(|(d, &i)| *d = src[i as usize]);
        Ok(())
    }

    /// Reorder `data` into sorted order in place (through one temporary copy), so that
    /// particles that are neighbours sit close in memory. Apply it to every per-particle array,
    /// then call [`mark_reordered`](Self::mark_reordered).
    ///
    /// # Errors
    /// [`GridError::LengthMismatch`] unless `data` has one entry per particle.
    pub fn reorder<T: Copy + Send + Sync>(&self, data: &mut Vec<T>) -> Result<(), GridError> {
        self.check_len("reordered array", data.len())?;
        if self.reordered {
            return Ok(()); // already in sorted order
        }
        let mut sorted = Vec::with_capacity(data.len());
        self.order
            .par_iter()
            .map(|&i| data[i as usize])
            .collect_into_vec(&mut sorted);
        *data = sorted;
        Ok(())
    }

    /// Forgets the last rebuild and releases everything it holds (the sorted positions, the
    /// order, the cell tables and their kept buffers): the grid is then as [`new`](Self::new)
    /// returned it, with no particles, until the next [`rebuild`](Self::rebuild). For a caller
    /// that needs the grid only to build [`NeighborLists`](crate::NeighborLists) and tracks
    /// displacements itself: nothing is held between rebuilds (the next one allocates again).
    pub fn clear(&mut self) {
        *self = Self::empty(self.cell_size);
    }

    /// Declare that the caller has reordered its per-particle arrays with
    /// [`reorder`](Self::reorder) / [`permute_into`](Self::permute_into): from now on, until the
    /// next rebuild, indices are slots in sorted order (`sorted_order()` becomes the identity).
    /// The grid's own copy of the positions is already in that order, so no rebuild is needed.
    /// The order (now the identity) and its inverse are released until the next rebuild: 8
    /// bytes per particle that a solver reordering after every rebuild never holds between
    /// steps. Calling it again before the next rebuild changes nothing.
    pub fn mark_reordered(&mut self) {
        self.reordered = true;
        self.order = Vec::new();
        self.rank = Vec::new();
    }

    /// `max_i |positions[i] − x_i|²`, m², where `x_i` is particle `i`'s position in the grid's
    /// copy of the last rebuild (current index space, so after
    /// [`mark_reordered`](Self::mark_reordered) the reordered arrays): how far the particles have
    /// moved since then, in parallel.
    ///
    /// This decides when Verlet lists built with a radius `r + skin` (a
    /// [`NeighborLists`](crate::NeighborLists) over this grid) still hold every pair within
    /// `r`: while every particle has moved less than `skin / 2`, a pair now closer than `r` was
    /// closer than `r + skin` at the rebuild (triangle inequality).
    ///
    /// `+∞` when `positions` does not have [`particle_count`](Self::particle_count) entries, or
    /// when a particle's position now or at the rebuild is not finite: rebuild then.
    #[must_use]
    pub fn max_displacement_squared(&self, positions: &[Vec3]) -> f32 {
        if positions.len() != self.particle_count {
            return f32::INFINITY;
        }
        let (xs, ys, zs) = (&self.xs, &self.ys, &self.zs);
        let finite = self.finite_count;
        positions
            .par_iter()
            .enumerate()
            .with_min_len(4096)
            .map(|(i, p)| {
                let slot = self.slot_of(i);
                if slot >= finite {
                    return f32::INFINITY;
                }
                let d2 = distance_squared(p.x - xs[slot], p.y - ys[slot], p.z - zs[slot]);
                // NaN (a position that stopped being finite) counts as infinitely far.
                if d2 <= f32::MAX { d2 } else { f32::INFINITY }
            })
            .reduce(|| 0.0, f32::max)
    }

    fn check_len(&self, what: &'static str, actual: usize) -> Result<(), GridError> {
        if actual == self.particle_count {
            Ok(())
        } else {
            Err(GridError::LengthMismatch {
                what,
                expected: self.particle_count,
                actual,
            })
        }
    }
}

/// One axis of [`NeighborGrid::pruning_gaps`].
#[inline(always)]
fn axis_gaps(v: f32, width: f64, inv_width: f64) -> [f32; 3] {
    let u = f64::from(v) * inv_width;
    if u.abs() >= PRUNE_MAX_CELLS {
        return [0.0; 3];
    }
    let frac = u - floor_to_i64(u) as f64;
    let lo = ((frac - PRUNE_SLACK).max(0.0) * width) as f32;
    let hi = ((1.0 - frac - PRUNE_SLACK).max(0.0) * width) as f32;
    [lo * lo, 0.0, hi * hi]
}

/// Bit `k` set iff `d2[k] < r2` (false for NaN), as `movmskps` computes it.
#[inline(always)]
fn lanes_below(d2: &[f32; LANES], r2: f32) -> u32 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cmplt_ps, _mm_movemask_ps, _mm_set1_ps, _mm_setr_ps};
        // SAFETY: SSE is part of the x86-64 baseline, so these intrinsics are always available;
        // they only read their (by-value) arguments.
        let bits = unsafe {
            let r = _mm_set1_ps(r2);
            let lo = _mm_setr_ps(d2[0], d2[1], d2[2], d2[3]);
            let hi = _mm_setr_ps(d2[4], d2[5], d2[6], d2[7]);
            _mm_movemask_ps(_mm_cmplt_ps(lo, r)) | (_mm_movemask_ps(_mm_cmplt_ps(hi, r)) << 4)
        };
        bits as u32
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut mask = 0u32;
        for (k, &d) in d2.iter().enumerate() {
            mask |= u32::from(d < r2) << k;
        }
        mask
    }
}

/// Cell coordinates of a finite position.
#[inline]
fn cell_coords(p: Vec3, inv_width: f64) -> [i64; 3] {
    [
        floor_cell(p.x, inv_width),
        floor_cell(p.y, inv_width),
        floor_cell(p.z, inv_width),
    ]
}

/// Sparse relative coordinates: `cell − origin`, clamped to `0..=2²¹ − 1`. Clamping is monotone
/// and moves neighbouring coordinates by at most their distance, so cells within reach stay
/// within reach; particles beyond the range share the edge cells, which costs distance tests,
/// never correctness.
#[inline]
fn sparse_relative(origin: [i64; 3], cell: [i64; 3]) -> [i128; 3] {
    std::array::from_fn(|a| {
        (i128::from(cell[a]) - i128::from(origin[a])).clamp(0, i128::from(morton::SPARSE_AXIS_MAX))
    })
}

/// Bounding box of the finite positions, or `None` if there are none.
fn finite_bounds(positions: &[Vec3]) -> Option<(Vec3, Vec3)> {
    positions
        .par_iter()
        .with_min_len(8192)
        .fold(
            || None,
            |acc: Option<(Vec3, Vec3)>, &p| {
                if !is_finite(p) {
                    return acc;
                }
                Some(match acc {
                    None => (p, p),
                    Some((lo, hi)) => (lo.min(p), hi.max(p)),
                })
            },
        )
        .reduce(
            || None,
            |a, b| match (a, b) {
                (None, x) | (x, None) => x,
                (Some((lo1, hi1)), Some((lo2, hi2))) => Some((lo1.min(lo2), hi1.max(hi2))),
            },
        )
}

/// The O(N²) reference: indices `j` with `|point − positions[j]|² < radius²`, ascending,
/// computed in f32 with the same formula as the grid. Non-finite positions never match.
#[must_use]
pub fn brute_force_neighbors(positions: &[Vec3], point: Vec3, radius: f32) -> Vec<usize> {
    let r2 = radius * radius;
    if !is_finite(point) || !is_positive(radius) {
        return Vec::new();
    }
    positions
        .iter()
        .enumerate()
        .filter(|&(_, &q)| {
            is_finite(q) && distance_squared(point.x - q.x, point.y - q.y, point.z - q.z) < r2
        })
        .map(|(j, _)| j)
        .collect()
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::{
        NeighborGrid, PORTABLE, RowCache, brute_force_neighbors, distance_squared, floor_to_i64,
    };

    /// The portable chunk kernel (used on CPUs without AVX2) gives the brute-force sets, and the
    /// AVX2 kernel (where the CPU has it) the same visits in the same order.
    /// Forward walks visit every unordered brute-force pair exactly once (portable and
    /// dispatched kernels alike), and nothing else.
    #[test]
    fn forward_walks_visit_each_pair_once() {
        let positions = scattered(2000, 0x9e37_79b9_7f4a_7c15, 0.25);
        let support_radius = 0.04;
        let mut grid = NeighborGrid::new(support_radius).expect("valid cell size");
        grid.rebuild(&positions).expect("few particles");
        for radius in [support_radius, 0.6 * support_radius, 1.7 * support_radius] {
            let mut expected = Vec::new();
            for i in 0..positions.len() {
                for j in brute_force_neighbors(&positions, positions[i], radius) {
                    if i < j {
                        expected.push((i, j));
                    }
                }
            }
            let (mut portable, mut dispatched) = (Vec::new(), Vec::new());
            for i in 0..positions.len() {
                let key = |j: usize| (i.min(j), i.max(j));
                grid.for_each_neighbor_impl::<PORTABLE, true, _>(
                    i,
                    radius,
                    &mut RowCache::default(),
                    |j, offset, d2| {
                        let expected_offset = positions[i] - positions[j];
                        assert_eq!(
                            (offset, d2),
                            (
                                expected_offset,
                                distance_squared(
                                    expected_offset.x,
                                    expected_offset.y,
                                    expected_offset.z
                                )
                            )
                        );
                        portable.push(key(j));
                    },
                );
                grid.for_each_forward_neighbor(i, radius, |j, _, _| dispatched.push(key(j)));
            }
            for found in [&mut portable, &mut dispatched] {
                found.sort_unstable();
                assert_eq!(*found, expected, "radius {radius}");
            }
        }
    }

    fn scattered(count: usize, seed: u64, side: f32) -> Vec<Vec3> {
        let mut state = seed;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..count)
            .map(|_| Vec3::new(uniform(), uniform(), uniform()) * side)
            .collect()
    }

    #[test]
    fn portable_and_avx2_kernels_match_brute_force() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let positions: Vec<Vec3> = (0..3000)
            .map(|_| Vec3::new(uniform(), uniform(), uniform()) * 0.3)
            .collect();
        let support_radius = 0.04;
        let mut grid = NeighborGrid::new(support_radius).expect("valid cell size");
        grid.rebuild(&positions).expect("few particles");
        for radius in [support_radius, 0.7 * support_radius, 2.5 * support_radius] {
            for i in (0..positions.len()).step_by(7) {
                let mut portable = Vec::new();
                grid.for_each_neighbor_impl::<PORTABLE, false, _>(
                    i,
                    radius,
                    &mut RowCache::default(),
                    |j, offset, d2| {
                        portable.push((j, offset, d2));
                    },
                );
                let mut found: Vec<usize> = portable.iter().map(|v| v.0).collect();
                found.sort_unstable();
                assert_eq!(
                    found,
                    brute_force_neighbors(&positions, positions[i], radius)
                );
                let mut dispatched = Vec::new();
                grid.for_each_neighbor(i, radius, |j, offset, d2| {
                    dispatched.push((j, offset, d2));
                });
                assert_eq!(portable, dispatched, "particle {i}, radius {radius}");
                let mut indices = Vec::new();
                grid.for_each_neighbor_index(i, radius, &mut RowCache::default(), |j| {
                    indices.push(j)
                });
                let dispatched: Vec<usize> = dispatched.iter().map(|v| v.0).collect();
                assert_eq!(indices, dispatched, "particle {i}, radius {radius}");
            }
        }
    }

    /// The list build's walk (`append_neighbor_indices`: 16 lanes with AVX-512 on a reordered
    /// grid, else the index walk) appends exactly the index walk's neighbours in its order, for
    /// dense and sparse clouds, radii below, at and above the cell size, with a row cache
    /// shared along the cells (as the build uses it), reordered or not, near and far from the
    /// origin; and after a non-empty `out`, only appends.
    #[test]
    fn appended_neighbours_are_the_index_walk_in_order() {
        for (count, side, offset) in [
            (4000usize, 0.25f32, 0.0f32),
            (3000, 2.0, 0.0),
            (2000, 0.3, 1.0e4),
        ] {
            let mut positions: Vec<Vec3> = scattered(count, 0x9e37_79b9 + count as u64, side)
                .into_iter()
                .map(|p| p + Vec3::splat(offset))
                .collect();
            let cell = 0.03;
            let mut grid = NeighborGrid::new(cell).expect("valid cell size");
            grid.rebuild(&positions).expect("few particles");
            for reordered in [false, true] {
                if reordered {
                    grid.reorder(&mut positions).expect("same length");
                    grid.mark_reordered();
                }
                for radius in [cell, 0.55 * cell, 1.7 * cell] {
                    let mut appended = vec![u32::MAX];
                    let mut walked = vec![u32::MAX];
                    let (mut cache_a, mut cache_w) = (RowCache::default(), RowCache::default());
                    for i in 0..positions.len() {
                        grid.append_neighbor_indices(i, radius, &mut cache_a, &mut appended);
                        grid.for_each_neighbor_index(i, radius, &mut cache_w, |j| {
                            walked.push(j as u32);
                        });
                        assert_eq!(
                            appended.len(),
                            walked.len(),
                            "particle {i}, radius {radius}, reordered {reordered}"
                        );
                    }
                    assert_eq!(
                        appended, walked,
                        "{count} in {side} m at {offset}, radius {radius}"
                    );
                    let mut found: Vec<u32> = Vec::new();
                    let i = count / 2;
                    grid.append_neighbor_indices(i, radius, &mut RowCache::default(), &mut found);
                    found.sort_unstable();
                    let expected: Vec<u32> =
                        brute_force_neighbors(&positions, positions[i], radius)
                            .into_iter()
                            .map(|j| j as u32)
                            .collect();
                    assert_eq!(found, expected, "particle {i}, radius {radius}");
                }
            }
        }
    }

    /// The summing walks append the same rows as the plain one and return the poly6 shape
    /// Σ max(1 − r²/h², 0)³ over them (against an f64 sum over the row), on the AVX-512 walk
    /// where the CPU has it and on the portable walk; the lists' build with sums stores the same
    /// rows as without and one sum per row.
    #[test]
    fn summing_walks_sum_the_poly6_shape_of_their_rows() {
        for (count, side) in [(4000usize, 0.25f32), (1500, 0.6)] {
            let mut positions = scattered(count, 0x51ed_2701 + count as u64, side);
            let cell = 0.03;
            let mut grid = NeighborGrid::new(cell).expect("valid cell size");
            grid.rebuild(&positions).expect("few particles");
            for (reordered, simd) in [(false, true), (true, true), (true, false)] {
                if reordered && !grid.reordered {
                    grid.reorder(&mut positions).expect("same length");
                    grid.mark_reordered();
                }
                let had_avx512 = grid.has_avx512;
                grid.has_avx512 = had_avx512 && simd;
                for kernel_radius in [cell, 0.8 * cell] {
                    let inv_h2 = 1.0 / (kernel_radius * kernel_radius);
                    let (mut plain, mut summed) = (Vec::new(), Vec::new());
                    let mut cache = RowCache::default();
                    let mut worst = 0.0f64;
                    for i in 0..positions.len() {
                        let start = summed.len();
                        grid.append_neighbor_indices(i, cell, &mut cache, &mut plain);
                        let sum = grid.append_neighbor_indices_summing(
                            i,
                            cell,
                            Some(inv_h2),
                            &mut cache,
                            &mut summed,
                        );
                        let expected: f64 = summed[start..]
                            .iter()
                            .map(|&j| {
                                let r2 = f64::from(
                                    (positions[i] - positions[j as usize]).length_squared(),
                                );
                                (1.0 - r2 * f64::from(inv_h2)).max(0.0).powi(3)
                            })
                            .sum();
                        assert!(expected >= 1.0, "the particle itself is in its row");
                        worst = worst.max((f64::from(sum) - expected).abs() / expected);
                    }
                    assert_eq!(plain, summed, "reordered {reordered}, simd {simd}");
                    assert!(worst < 1e-5, "relative error {worst:e}, simd {simd}");
                    if reordered {
                        let mut lists = crate::NeighborLists::new();
                        lists.build(&grid, cell);
                        let mut with_sums = crate::NeighborLists::new();
                        let mut sums = vec![0.0f32; positions.len()];
                        with_sums.build_with_poly6_sums(&grid, cell, kernel_radius, &mut sums);
                        let mut cache = RowCache::default();
                        for (i, built) in sums.iter().enumerate() {
                            let row: Vec<u32> = lists.neighbors(i).iter().collect();
                            assert_eq!(row, with_sums.neighbors(i).iter().collect::<Vec<_>>());
                            let mut scratch = Vec::new();
                            let sum = grid.append_neighbor_indices_summing(
                                i,
                                cell,
                                Some(inv_h2),
                                &mut cache,
                                &mut scratch,
                            );
                            assert_eq!(*built, sum, "particle {i}");
                        }
                    }
                }
                grid.has_avx512 = had_avx512;
            }
        }
    }

    #[test]
    fn floor_to_i64_matches_floor_and_saturates() {
        for u in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.75,
            -2.75,
            1.0e15 + 0.5,
            -1.0e15 - 0.5,
            4.0e18,
        ] {
            assert_eq!(floor_to_i64(u), u.floor() as i64, "u = {u}");
        }
        assert_eq!(floor_to_i64(1.0e30), i64::MAX);
        assert_eq!(floor_to_i64(-1.0e30), i64::MIN);
        assert_eq!(floor_to_i64(f64::MAX), i64::MAX);
        assert_eq!(floor_to_i64(-f64::MAX), i64::MIN);
        assert_eq!(floor_to_i64(-(2.0f64.powi(63))), i64::MIN);
    }
}
