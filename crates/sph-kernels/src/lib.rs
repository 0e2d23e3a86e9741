//! `sph-kernels`: SPH smoothing kernels (poly6, spiky, viscosity, cubic spline, Wendland C2) behind one trait, in f32 and f64.
#![warn(missing_docs)]

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
