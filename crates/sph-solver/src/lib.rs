//! `sph-solver`: Weakly compressible SPH solver with distance-field wall boundaries (Harada et al. 2007) and a boundary-particle baseline.
#![warn(missing_docs)]

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
