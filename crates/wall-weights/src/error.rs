//! The crate's error type.

/// Why a wall weight table could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WallWeightError {
    /// The particle spacing is zero, negative, infinite or NaN.
    #[error(
        "particle spacing must be a finite number > 0 m, got {0}; \
         use the initial particle spacing Δx of the fluid"
    )]
    InvalidSpacing(f64),
    /// The kernel's support radius is smaller than the particle spacing, so no neighbour
    /// (fluid or wall) would ever be inside it.
    #[error(
        "support radius {support_radius} m is smaller than the particle spacing {spacing} m; \
         SPH needs a support radius of about 2 to 4 spacings"
    )]
    SupportSmallerThanSpacing {
        /// The kernel support radius, m.
        support_radius: f64,
        /// The particle spacing, m.
        spacing: f64,
    },
    /// The support radius is so many spacings that the lattice sums would take too long.
    #[error(
        "support radius / spacing = {ratio} exceeds {max}; \
         SPH uses 2 to 4 — check the units of the spacing and the support radius"
    )]
    SpacingTooFine {
        /// support radius / spacing.
        ratio: f64,
        /// The largest accepted ratio.
        max: f64,
    },
    /// The density and viscosity kernels have different support radii; one table covers one
    /// support radius.
    #[error(
        "the density kernel's support radius ({density} m) differs from the viscosity kernel's \
         ({viscosity} m); build both kernels with the same support radius"
    )]
    SupportRadiusMismatch {
        /// The density kernel's support radius, m.
        density: f64,
        /// The viscosity kernel's support radius, m.
        viscosity: f64,
    },
    /// The pressure-gradient kernel's support radius differs from the density kernel's; one
    /// table covers one support radius.
    #[error(
        "the pressure-gradient kernel's support radius ({gradient} m) differs from the density \
         kernel's ({density} m); build all kernels of a wall weight table with the same support \
         radius"
    )]
    GradientSupportRadiusMismatch {
        /// The density kernel's support radius, m.
        density: f64,
        /// The pressure-gradient kernel's support radius, m.
        gradient: f64,
    },
    /// Fewer than 2 samples, or more than the table accepts.
    #[error(
        "a wall weight table needs between 2 and {max} samples, got {samples}; \
         about 1000 keep the interpolation error below 1e-6 of the peak"
    )]
    InvalidSampleCount {
        /// The requested number of samples.
        samples: usize,
        /// The largest accepted number.
        max: usize,
    },
}
