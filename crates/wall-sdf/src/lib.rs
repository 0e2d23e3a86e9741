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
    ArchivedFieldData, ArchivedProvenance, ArchivedSourceMesh, BLOCK_CELLS, FORMAT_VERSION,
    FieldData, HEADER_BYTES, MAGIC, NODES_PER_BLOCK, Provenance, SourceMesh, checksum64,
};
pub use sampler::{FieldParams, sample_field};
pub use sdf::{Sdf, finite_difference_normal};
pub use shapes::{Capsule, ContainerBox, Cylinder, Plane, SolidBox, Sphere};

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
