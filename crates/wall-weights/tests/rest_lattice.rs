//! THE contract of the conventions: a cubic lattice of fluid particles at rest in the half-space
//! next to a flat wall (layers at `d_rest + nΔx`) gets fluid sum + wall weight = the interior
//! density, within 1 % for the lattice and continuous methods and within 10⁻⁵ (the f32 table)
//! for the aligned lattice, which is that lattice's own mirror, for `r_e/Δx` = 2, 2.5, 3 and 4,
//! and for every density kernel. Run with `--nocapture` to see the measured errors (they are in
//! docs/notes/wall-weights.md).

use sph_kernels::{CubicSpline, Kernel, Poly6, Viscosity, WendlandC2};
use wall_weights::{
    WallWeightTable, WeightMethod, half_space_integral, interior_density_sum, lattice_wall_sum,
};

const SPACING: f64 = 0.02;
const RATIOS: [f64; 4] = [2.0, 2.5, 3.0, 4.0];

/// The fluid lattice: columns at `(aΔx, bΔx)`, layers at `d_rest + nΔx`, wide and deep enough
/// that every probe particle has a full neighbourhood except for the wall.
fn fluid_lattice(support_radius: f64, rest_distance: f64, layers: usize) -> Vec<[f64; 3]> {
    let n = (support_radius / SPACING).ceil() as i64 + 1;
    let mut points = Vec::new();
    for a in -n..=n {
        for b in -n..=n {
            for layer in 0..layers {
                points.push([
                    a as f64 * SPACING,
                    b as f64 * SPACING,
                    rest_distance + layer as f64 * SPACING,
                ]);
            }
        }
    }
    points
}

fn fluid_sum<K: Kernel>(kernel: &K, fluid: &[[f64; 3]], probe: [f64; 3]) -> f64 {
    fluid
        .iter()
        .map(|p| {
            let r =
                ((p[0] - probe[0]).powi(2) + (p[1] - probe[1]).powi(2) + (p[2] - probe[2]).powi(2))
                    .sqrt();
            kernel.value_f64(r)
        })
        .sum()
}

/// Largest relative density error over the layers that see the wall, per method; also checks
/// the placement itself (mirror lattice: fluid + aligned virtual lattice = interior, exactly).
fn density_errors<K: Kernel>(kernel: K, ratio: f64) -> Vec<(WeightMethod, Vec<f64>, f64)> {
    let name = format!("{kernel:?}");
    let support_radius = kernel.support_radius_f64();
    let viscosity = Viscosity::new(support_radius);
    let wall_layers = (ratio - 0.5).ceil() as usize; // layers n with (n + ½)Δx < r_e
    let deep = wall_layers + 1;
    let fluid = fluid_lattice(
        support_radius,
        0.5 * SPACING,
        deep + ratio.ceil() as usize + 2,
    );
    let interior = interior_density_sum(&kernel, SPACING).unwrap();
    // A particle beyond the wall's reach has the interior sum: checks interior_density_sum.
    let deep_sum = fluid_sum(&kernel, &fluid, [0.0, 0.0, (deep as f64 + 0.5) * SPACING]);
    assert!(
        (deep_sum - interior).abs() < 1e-12 * interior,
        "{name}: {deep_sum} vs {interior}"
    );

    let mut out = Vec::new();
    for method in [
        WeightMethod::Lattice,
        WeightMethod::Continuous,
        WeightMethod::AlignedLattice,
    ] {
        let table = WallWeightTable::build(&kernel, &viscosity, SPACING, method, 1000).unwrap();
        assert_eq!(table.rest_distance() as f64, (0.5 * SPACING) as f32 as f64);
        assert_eq!(table.interior_density_sum(), interior);
        let mut errors = Vec::new();
        for layer in 0..deep {
            let distance = table.rest_distance() as f64 + layer as f64 * SPACING;
            let fluid_part = fluid_sum(&kernel, &fluid, [0.0, 0.0, distance]);
            // The placement convention: the aligned virtual lattice completes the fluid lattice.
            let mirror = lattice_wall_sum(&kernel, SPACING, distance, [0.0, 0.0]).unwrap();
            assert!(
                (fluid_part + mirror - interior).abs() < 1e-12 * interior,
                "{name}: layer {layer}: fluid {fluid_part} + mirror lattice {mirror} ≠ {interior}"
            );
            let total = fluid_part + table.density(distance as f32) as f64;
            errors.push((total - interior) / interior);
        }
        out.push((method, errors, table.continuous_wall_offset() / SPACING));
    }
    // For the record (not asserted): the continuum without its calibrated offset, S·H(d).
    let uncalibrated: Vec<String> = (0..deep)
        .map(|layer| {
            let distance = (layer as f64 + 0.5) * SPACING;
            let fluid_part = fluid_sum(&kernel, &fluid, [0.0, 0.0, distance]);
            let wall = interior * half_space_integral(&kernel, distance);
            format!("{:+.3}%", 100.0 * (fluid_part + wall - interior) / interior)
        })
        .collect();
    println!(
        "{:<12} continuous without offset (δ = 0), r_e/Δx = {ratio:<3}: per layer [{}]",
        name.split_whitespace().next().unwrap_or(""),
        uncalibrated.join(", ")
    );
    out
}

fn check_kernel<K: Kernel>(make: impl Fn(f64) -> K) {
    for ratio in RATIOS {
        let kernel = make(ratio * SPACING);
        let name = format!("{kernel:?}");
        let name = name
            .split_whitespace()
            .next()
            .unwrap_or("kernel")
            .to_string();
        for (method, errors, offset) in density_errors(kernel, ratio) {
            let worst = errors.iter().fold(0.0f64, |a, e| a.max(e.abs()));
            let layers: Vec<String> = errors
                .iter()
                .map(|e| format!("{:+.3}%", 100.0 * e))
                .collect();
            println!(
                "{name:<12} {method:<10} r_e/Δx = {ratio:<3}: max |error| {:.3}%  per layer [{}]  δ/Δx = {offset:.4}",
                100.0 * worst,
                layers.join(", ")
            );
            let bound = if method == WeightMethod::AlignedLattice {
                1e-5
            } else {
                0.01
            };
            assert!(
                worst < bound,
                "{name} {method} r_e/Δx = {ratio}: density error {:.5}% ≥ {:.3}%",
                100.0 * worst,
                100.0 * bound
            );
        }
    }
}

#[test]
fn rest_lattice_next_to_wall_has_interior_density_poly6() {
    check_kernel(Poly6::new);
}

#[test]
fn rest_lattice_next_to_wall_has_interior_density_cubic_spline() {
    check_kernel(CubicSpline::new);
}

#[test]
fn rest_lattice_next_to_wall_has_interior_density_wendland_c2() {
    check_kernel(WendlandC2::new);
}
