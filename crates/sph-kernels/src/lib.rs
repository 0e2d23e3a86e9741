//! `sph-kernels`: SPH smoothing kernels (poly6, spiky, viscosity, cubic spline, Wendland C2)
//! behind one trait, in f32 for the hot path and f64 for tabulation.
//!
//! Every kernel is radially symmetric with compact support: `W(r) = 0` for `r ≥ r_e`, where
//! `r_e` is the support (effective) radius in metres. Values are in 1/m³, derivatives in 1/m⁴,
//! Laplacians in 1/m⁵. All kernels are normalised in 3-D: `∫ W dV = 1`.
//!
//! | type | W | use (Harada et al. 2007) |
//! |---|---|---|
//! | [`Poly6`] | `315/(64π r_e⁹) (r_e² − r²)³` | density, eq. 18 |
//! | [`Spiky`] | `15/(π r_e⁶) (r_e − r)³` | pressure gradient, eq. 19 |
//! | [`Viscosity`] | Müller 2003 eq. 22, `∇²W = 45/(π r_e⁶)(r_e − r)` | viscosity Laplacian, eq. 20 |
//! | [`CubicSpline`] | Monaghan 1992 M4 spline, support `r_e = 2h` | general purpose |
//! | [`WendlandC2`] | Wendland 1995 C2, `21/(2π r_e³)(1 − q)⁴(1 + 4q)` | general purpose |
//!
//! ```
//! use sph_kernels::{Kernel, Poly6, Spiky};
//! use glam::Vec3;
//!
//! let support_radius = 0.04; // m
//! let density = Poly6::new(support_radius);
//! // The kernel peaks at r = 0 and vanishes at the support radius.
//! assert!(density.value(0.0) > density.value(0.02));
//! assert_eq!(density.value(0.04), 0.0);
//! // value_from_squared skips the square root in the density loop.
//! assert_eq!(density.value_from_squared(0.01 * 0.01), density.value(0.01));
//!
//! // The spiky gradient points from j towards i (offset = x_i − x_j) with a negative sign:
//! // it pulls i back towards j, so −∇W pushes i away.
//! let pressure = Spiky::new(support_radius);
//! let g = pressure.gradient(Vec3::new(0.01, 0.0, 0.0));
//! assert!(g.x < 0.0 && g.y == 0.0 && g.z == 0.0);
//! ```
#![warn(missing_docs)]

mod cubic_spline;
mod error;
mod kernel;
mod poly6;
mod real;
mod spiky;
mod viscosity;
mod wendland;

pub use cubic_spline::CubicSpline;
pub use error::KernelError;
pub use kernel::Kernel;
pub use poly6::Poly6;
pub use spiky::Spiky;
pub use viscosity::Viscosity;
pub use wendland::WendlandC2;

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

// The README's examples, compiled and run by `cargo test --doc` so that they cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
mod readme_doctests {}
