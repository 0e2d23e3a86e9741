//! `sph-grid`: parallel uniform-grid neighbour search for SPH particles, sorted in a
//! locality-preserving order (Harada et al. 2007, §3.5: a grid of cells as wide as the support
//! radius, so the neighbours of a particle lie in its own cell and the 26 around it).
//!
//! # Use
//!
//! ```
//! use glam::Vec3;
//! use rayon::prelude::*;
//! use sph_grid::{NeighborGrid, brute_force_neighbors};
//!
//! let spacing = 0.02_f32; // m
//! let support_radius = 2.0 * spacing; // m
//! let mut positions: Vec<Vec3> = (0..1000)
//!     .map(|k| Vec3::new((k % 10) as f32, ((k / 10) % 10) as f32, (k / 100) as f32) * spacing)
//!     .collect();
//!
//! let mut grid = NeighborGrid::new(support_radius)?;
//! grid.rebuild(&positions)?; // every step, after moving the particles
//!
//! // Optional, once per rebuild: put neighbours close in memory, in every per-particle array.
//! grid.reorder(&mut positions)?;
//! grid.mark_reordered(); // indices now refer to the reordered arrays
//!
//! // Lock-free queries from a parallel pass (`&self`): here a neighbour count.
//! let counts: Vec<usize> = (0..positions.len())
//!     .into_par_iter()
//!     .map(|i| {
//!         let mut count = 0;
//!         grid.for_each_neighbor(i, support_radius, |_j, _offset_ij, _dist2| count += 1);
//!         count
//!     })
//!     .collect();
//! // Same answer as the O(N²) reference (which includes the particle itself).
//! let reference = brute_force_neighbors(&positions, positions[555], support_radius);
//! assert_eq!(counts[555], reference.len());
//!
//! // Any point, e.g. a probe or a boundary sample, far outside the cloud or not.
//! let mut near = Vec::new();
//! grid.for_each_neighbor_of_point(Vec3::splat(0.05), support_radius, |j, _, _| near.push(j));
//! assert!(!near.is_empty());
//! # Ok::<(), sph_grid::GridError>(())
//! ```
//!
//! # Index spaces
//!
//! Every query returns indices into the `positions` slice passed to the last
//! [`NeighborGrid::rebuild`]. After the caller reorders its arrays with
//! [`NeighborGrid::reorder`] (or [`NeighborGrid::permute_into`]) and calls
//! [`NeighborGrid::mark_reordered`], indices refer to the reordered arrays instead. Offsets and
//! distances are computed from the grid's own copy of the positions of the last rebuild.
//!
//! # Algorithm
//!
//! A rebuild computes each particle's cell `floor(x / cell_size)` (in f64, see below) and keys
//! it by a locality-preserving code of the cell coordinates relative to the particles' bounding
//! box: x in the low bits, y and z Morton (Z-order) interleaved above. Particles are sorted by
//! key with a stable parallel counting sort (per-thread histograms, exclusive prefix sums,
//! scatter). Particles of one cell are contiguous, the cells `x − 1, x, x + 1` of a row are
//! consecutive keys and hence one contiguous run, and Z-ordered rows keep cells close in y and z
//! close in memory. A query looks up the slot ranges of its 3 × 3 neighbour rows in the key
//! table (the lists' build, which asks for a cell's particles in turn, once per cell), so it
//! is at most 9 contiguous scans of struct-of-arrays f32 positions (vectorised, 8 candidates at
//! a time, AVX2 when the CPU has it; the lists' build 16 at a time with AVX-512), without
//! hashing, locks or allocation. Rows and row ends that are provably out of reach of the
//! particle are skipped.
//!
//! **Unbounded domains.** The dense table (one entry per key of the bounding box) is used while
//! the box holds at most about 4 keys per particle. Otherwise — one particle flying away, clouds
//! far apart — the grid switches to a sparse table: 21-bit-per-axis keys of the cell coordinates
//! relative to the median particle's cell, sorted, unique, found by binary search. Memory stays
//! O(N) wherever the particles are. Coordinates more than 2²⁰ cells from the median clamp to the
//! edge of that range; clamping keeps neighbouring cells neighbouring, so particles out there are
//! still found, they just share edge cells (more distance tests). A binary search costs more
//! than a table look-up, but only at rebuild time: queries read the stored rows either way.
//!
//! **Non-finite positions** (NaN or ±∞ in any component) are kept in the index space but are
//! never neighbours and have none; they come last in [`NeighborGrid::sorted_order`].
//!
//! **Exactness.** A pair is a neighbour iff `dx² + dy² + dz² < radius²` in f32 with
//! `d = x_i − x_j`, exactly as [`brute_force_neighbors`] computes it, also 10⁵ m from the
//! origin: the internal cell is wider than `cell_size` by a relative 2⁻¹⁶, which absorbs the
//! rounding of the f64 cell coordinates, and skipped cells are skipped only with a margin. The
//! property tests check equality with the brute force, set for set.
//!
//! **On-the-fly or lists.** [`NeighborGrid::for_each_neighbor`] walks the 3 × 3 × 3 cells on
//! the fly; [`NeighborLists`] stores CSR lists (offsets + indices), built by one such walk.
//! Measured (`docs/notes/sph-grid.md` in the repository): for a rebuild plus a single pass the
//! on-the-fly walk is faster (the lists cost about 1.2 walks to build), but a pass over stored
//! lists is about 3 times cheaper than a walk, which tests ~5 candidates per neighbour. So with two
//! or more passes per step over the same neighbourhoods (density, then forces) build the lists once
//! per rebuild. [`NeighborGrid::for_each_forward_neighbor`] visits each unordered pair once (the
//! neighbours after the particle in cell order), for sums that are antisymmetric in the pair.
#![warn(missing_docs)]

mod error;
mod grid;
mod lists;
mod morton;

pub use error::GridError;
pub use grid::{MAX_PARTICLES, NeighborGrid, brute_force_neighbors};
pub use lists::{NeighborLists, NeighborRow};

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

// The README's examples, compiled and run by `cargo test --doc` so that they cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
mod readme_doctests {}
