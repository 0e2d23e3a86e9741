//! `wall-weights`: the wall weight functions `Z_ρ` and `Z_ν` of Harada, Koshizuka & Kawaguchi
//! 2007 (§4.1–4.2, eqs. 22 and 25, tabulated as in §4.4) for SPH fluids whose walls are distance
//! fields.
//!
//! For a particle at distance `d` from a flat wall, the virtual wall particles behind it add
//! `Z_ρ(d) = m Σ_k W(r_ik)` to its density and `Z_ν(d) = (m/ρ0) Σ_k ∇²W_visc(r_ik)` to its
//! viscosity term. A third weight, `G(d)` with `Σ_k ∇W(x_i − x_k) = −G(d) n`, gives the wall's
//! share of the pressure force (eq. 11) when the virtual particles mirror the fluid particle's
//! pressure ([`WallWeightTable::pressure_gradient`]). Two more, the second moments `α(d)`, `β(d)`
//! with `Σ_k (x_k − x_i) ⊗ ∇W(x_i − x_k) = α n⊗n + β (I − n⊗n)`
//! ([`WallWeightTable::gradient_moments`]), add a hydrostatic wall pressure
//! `p_k = p_i + ρ_i g·(x_k − x_i)` (Adami, Hu & Adams 2012); the full lattice's moment is `F I`,
//! [`interior_gradient_moment`]. Sign conventions: `n` is the wall normal into the fluid and
//! `∇W(x) = W′(|x|) x/|x|`, so `G`, `α`, `β`, `F ≥ 0`. All depend on `d` alone, so
//! [`WallWeightTable`] computes them once (in f64, by [`WallWeightFunctions`]) and interpolates
//! them in f32. Monaghan's artificial viscosity against the virtual particles, with its approach
//! switch, depends also on the direction of motion relative to the wall:
//! [`WallWeightFunctions::artificial_viscosity`], tabulated over distance × direction by
//! [`ArtificialViscosityTable`]. Three constructions
//! ([`WeightMethod`]): the paper's lattice of virtual particles averaged over its lateral
//! offset, the continuous half-space integral, and the paper's lattice taken literally (a
//! column right behind the particle).
//! Where a solver combines orthogonal walls (a box's faces) as covered shares of the support,
//! [`EdgeCorrections`] tabulates what that combination misses at their edges and corners, for
//! the density and (built with a gradient kernel) for the pressure gradient, whose sum over
//! the walls counts the region behind two or three of them more than once.
//!
//! **Conventions** (chosen so fluid at rest next to a flat wall has the interior density): the
//! rest fluid lattice has layers at `Δx/2, 3Δx/2, …` from the wall surface and the virtual
//! lattice mirrors it at `Δx/2, 3Δx/2, …` behind; `d_rest` of eq. 26 is `Δx/2`. The table values
//! are per unit mass (1/m³, 1/m⁵, 1/m⁴ and 1/m³); calibrate the mass with [`interior_density_sum`]:
//! `m = ρ0 / S`.
//!
//! ```
//! use sph_kernels::{Poly6, Spiky, Viscosity};
//! use wall_weights::{WallWeightTable, WeightMethod, interior_density_sum};
//!
//! let (spacing, support_radius, rest_density) = (0.02, 0.04, 1000.0);
//! let poly6 = Poly6::new(support_radius);
//! let table = WallWeightTable::build_with_gradient(
//!     &poly6, &Viscosity::new(support_radius), &Spiky::new(support_radius),
//!     spacing, WeightMethod::Lattice, 1000,
//! )?;
//! let mass = rest_density / interior_density_sum(&poly6, spacing)?; // kg
//! assert_eq!(mass, table.particle_mass(rest_density));
//! let z_rho = mass as f32 * table.density(0.005); // kg/m³ added by the wall 5 mm away
//! assert!(z_rho > 0.0 && table.density(0.04) == 0.0);
//! assert_eq!(table.rest_distance(), 0.01);
//! // Σ_k ∇W_spiky = −G n: the wall pushes along n (1/m⁴; × m p/ρ → force per volume).
//! let g = table.pressure_gradient(table.rest_distance());
//! assert!((g * 0.02f32.powi(4) - 0.46875).abs() < 1e-5); // 15/32 Δx⁻⁴ at r_e = 2Δx
//! // Σ_k (x_k − x_i) ⊗ ∇W = α n⊗n + β (I − n⊗n) (1/m³): 15/32 and 9/64 Δx⁻³ here.
//! let (alpha, beta) = table.gradient_moments(table.rest_distance());
//! assert!((alpha * 0.02f32.powi(3) - 0.46875).abs() < 1e-5);
//! assert!((beta * 0.02f32.powi(3) - 0.140625).abs() < 1e-5);
//! assert!(table.interior_gradient_moment() > alpha as f64); // F: the full lattice's moment
//! assert!(table.interpolation_accuracy().density_max_relative < 1e-5);
//! # Ok::<(), wall_weights::WallWeightError>(())
//! ```
#![warn(missing_docs)]

mod approach;
mod corrections;
mod error;
mod functions;
mod quadrature;
mod table;

pub use approach::ArtificialViscosityTable;
pub use corrections::{CorrectionAccuracy, EdgeCorrections};
pub use error::WallWeightError;
pub use functions::{
    MAX_SUPPORT_OVER_SPACING, WallWeightFunctions, WeightMethod, half_space_integral,
    interior_density_sum, interior_gradient_moment, lattice_wall_sum,
};
pub use table::{InterpolationAccuracy, MAX_SAMPLES, TableSample, WallWeightTable, WallWeights};

/// The version of this crate, as published.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

// The README's examples, compiled and run by `cargo test --doc` so that they cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
mod readme_doctests {}
