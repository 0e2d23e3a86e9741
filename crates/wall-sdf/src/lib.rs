//! `wall-sdf`: Signed distance fields for SPH walls: analytic shapes and a narrow-band baked field from meshes, stored zero-copy.
#![warn(missing_docs)]

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
