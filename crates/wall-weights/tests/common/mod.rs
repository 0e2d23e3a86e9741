//! Helpers shared by the gradient-weight test files: the spacing, the three methods, kernel
//! names and tables built with a gradient kernel at the usual support ratios.

use sph_kernels::{Kernel, Poly6, Viscosity};
use wall_weights::{WallWeightTable, WeightMethod};

/// Fluid spacing Δx of the tests, m.
pub const SPACING: f64 = 0.02;
/// The three wall-weight constructions.
pub const METHODS: [WeightMethod; 3] = [
    WeightMethod::Lattice,
    WeightMethod::Continuous,
    WeightMethod::AlignedLattice,
];

/// The kernel's type name (`Spiky`, `Poly6`, …) for messages.
pub fn name<K: Kernel>(kernel: &K) -> String {
    format!("{kernel:?}")
        .split_whitespace()
        .next()
        .unwrap_or("kernel")
        .to_string()
}

/// Tables with poly6 density, viscosity Laplacian and `make(r_e)` as gradient kernel, at
/// r_e/Δx = 2, 2.5, 3, 4 and every method: (kernel name, ratio, table).
pub fn gradient_tables<K: Kernel>(make: impl Fn(f64) -> K) -> Vec<(String, f64, WallWeightTable)> {
    let mut out = Vec::new();
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let re = ratio * SPACING;
        for method in METHODS {
            let table = WallWeightTable::build_with_gradient(
                &Poly6::new(re),
                &Viscosity::new(re),
                &make(re),
                SPACING,
                method,
                1000,
            )
            .unwrap();
            out.push((name(&make(re)), ratio, table));
        }
    }
    out
}
