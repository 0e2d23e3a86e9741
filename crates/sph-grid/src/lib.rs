//! `sph-grid`: Parallel uniform-grid neighbour search for SPH particles, sorted in a locality-preserving order.
#![warn(missing_docs)]

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
