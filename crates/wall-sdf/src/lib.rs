//! `wall-sdf`: signed distance fields for SPH walls — analytic shapes and a narrow-band baked field
//! from meshes, stored zero-copy.
//!
//! Walls are described by a signed distance field φ (Harada, Koshizuka & Kawaguchi 2007, §4.4):
//! `φ(x)` is the distance (m) from `x` to the closest wall point, **positive in fluid space and
//! negative inside the solid**, and `n(x) = ∇φ/|∇φ|` is the unit wall normal pointing into the
//! fluid. The solver reads `d_i = φ(x_i)` and `n_i = n(x_i)` for its wall terms (eqs. 21–26).
//!
//! ```
//! use glam::Vec3;
//! use wall_sdf::{ContainerBox, Sdf, Sphere, Union};
//!
//! // A 1 m tank with a ball of radius 0.2 m resting on its floor: one field.
//! let tank = ContainerBox::from_min_max(Vec3::ZERO, Vec3::ONE)?;
//! let ball = Sphere::new(Vec3::new(0.5, 0.2, 0.5), 0.2)?;
//! let walls = Union::new(vec![Box::new(tank) as Box<dyn Sdf>, Box::new(ball)])?;
//!
//! let p = Vec3::new(0.1, 0.05, 0.5); // fluid, 5 cm above the floor
//! let (d, n) = walls.distance_and_normal(p);
//! assert!((d - 0.05).abs() < 1e-6);
//! assert!((n - Vec3::Y).length() < 1e-6);
//! assert!(walls.distance(Vec3::new(0.5, 0.2, 0.5)) < 0.0); // inside the ball: solid
//! # Ok::<(), wall_sdf::SdfError>(())
//! ```
//!
//! Any exact field can be baked onto a narrow band and stored; meshes go through the baker
//! (feature `bake`: `MeshSource`, `MeshSdf`, `bake_meshes`, or `cargo xtask bake`):
//!
//! ```
//! use glam::Vec3;
//! use wall_sdf::{BakedField, FieldParams, FieldView, Provenance, Sdf, Sphere, sample_field};
//!
//! let ball = Sphere::new(Vec3::ZERO, 0.3)?;
//! let params = FieldParams::new(0.01, 0.04); // 1 cm cells, values kept for |φ| ≤ 4 cm
//! let field = sample_field(&ball, Vec3::splat(-0.3), Vec3::splat(0.3), &params,
//!                          Provenance::default(), &|_, _| {})?;
//! let p = Vec3::new(0.0, 0.32, 0.0);
//! assert!((field.distance(p) - 0.02).abs() < 1e-3); // trilinear error ≪ cell here
//! assert_eq!(field.distance(Vec3::new(0.0, 0.5, 0.0)), 0.04); // clamped beyond the band
//!
//! let bytes = field.to_file_bytes()?;          // what `write` puts in a file
//! let view = FieldView::from_file_bytes(&bytes)?; // validated, zero-copy
//! assert_eq!(view.distance_and_normal(p), field.distance_and_normal(p));
//! # Ok::<(), wall_sdf::SdfError>(())
//! ```
#![warn(missing_docs)]

#[cfg(feature = "bake")]
mod bake;
mod combine;
mod error;
mod field;
mod format;
mod sampler;
mod sdf;
mod shapes;

#[cfg(feature = "bake")]
pub use bake::{
    ErrorStats, MeshSdf, MeshSource, MeshTransform, SignMode, TriangleMesh, bake_meshes,
    measure_error,
};
pub use combine::{Complement, Intersection, Transformed, Union};
pub use error::SdfError;
pub use field::{BakedField, FieldStats, FieldView, MappedField};
pub use format::{
    ArchivedFieldData, ArchivedProvenance, ArchivedSourceMesh, BLOCK_CELLS, EMPTY_SLOT,
    FORMAT_VERSION, FieldData, HEADER_BYTES, MAGIC, NODES_PER_BLOCK, Provenance, SourceMesh,
    checksum64,
};
pub use sampler::{FieldParams, sample_field};
pub use sdf::{Sdf, finite_difference_normal};
pub use shapes::{Capsule, ContainerBox, Cylinder, Plane, SolidBox, Sphere};

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

// The README's examples, compiled and run by `cargo test --doc` so that they cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
mod readme_doctests {}
