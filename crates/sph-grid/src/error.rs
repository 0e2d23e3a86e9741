//! The one error type of `sph-grid`.

use thiserror::Error;

/// What can go wrong when building or using a [`NeighborGrid`](crate::NeighborGrid).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GridError {
    /// The cell size must be a finite, strictly positive length.
    #[error(
        "invalid grid cell size {cell_size} m: it must be finite and > 0 \
         (use the kernel's support radius)"
    )]
    InvalidCellSize {
        /// The rejected value, m.
        cell_size: f32,
    },
    /// Particle indices are stored as `u32`.
    #[error(
        "{count} particles is too many for one grid: at most {max} are supported \
         (split the domain)"
    )]
    TooManyParticles {
        /// The number of positions passed to `rebuild`.
        count: usize,
        /// The largest supported count.
        max: usize,
    },
    /// A slice passed to a permutation helper does not have one entry per particle.
    #[error(
        "{what} has {actual} entries but the grid was rebuilt with {expected} particles \
         (pass one entry per position given to the last `rebuild`)"
    )]
    LengthMismatch {
        /// Which argument was wrong.
        what: &'static str,
        /// The grid's particle count.
        expected: usize,
        /// The slice's length.
        actual: usize,
    },
}
