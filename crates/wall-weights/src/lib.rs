//! `wall-weights`: Tabulated wall weight functions Z_rho and Z_nu for distance-field SPH boundaries (Harada et al. 2007).
#![warn(missing_docs)]

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
