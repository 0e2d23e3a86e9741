//! `sph-io`: MCAP recording and reading of SPH particle runs, readable by Foxglove.
#![warn(missing_docs)]

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
