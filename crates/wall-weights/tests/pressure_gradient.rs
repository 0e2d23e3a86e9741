//! The wall's pressure-gradient weight `G(d)` (`Σ_k ∇W(x_i − x_k) = −G n`): against a
//! brute-force lattice sum of `∇W`, against the slope of the density weight, the rest-lattice
//! force balance next to a wall, and the f32 table. Run with `--nocapture` for the measured
//! numbers (they are in docs/notes/wall-weights.md).

use proptest::prelude::*;
use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, Viscosity, WendlandC2};
use wall_weights::{WallWeightError, WallWeightFunctions, WallWeightTable, WeightMethod};

mod common;
use common::{METHODS, SPACING, gradient_tables, name};

/// The normal component (along `n`, into the fluid) of `Σ_k ∇W(x_i − x_k)` over an explicit
/// virtual lattice behind the wall at lateral `offset`, from the kernel's `dW/dr` (independent
/// of the crate's `−2π z W(z)` plane identity): `x_i − x_k = (−x, −y, z)`, `∇W·n = W'(r) z/r`.
fn brute_wall_normal_gradient<K: Kernel>(kernel: &K, distance: f64, offset: [f64; 2]) -> f64 {
    let re = kernel.support_radius_f64();
    let n = (re / SPACING).ceil() as i64 + 1;
    let mut sum = 0.0;
    for layer in 0..=n {
        let z = distance + (layer as f64 + 0.5) * SPACING;
        for a in -n..=n {
            for b in -n..=n {
                let x = a as f64 * SPACING + offset[0];
                let y = b as f64 * SPACING + offset[1];
                let r = (x * x + y * y + z * z).sqrt();
                sum += kernel.derivative_f64(r) * z / r;
            }
        }
    }
    sum
}

/// Lattice `G` = the offset average of the literal virtual lattice's `−Σ_k ∇W·n`, averaged over
/// a 16×16 grid of lateral offsets (a midpoint rule of step Δx/16 for each layer's plane
/// integral). Returns the largest error over `d ∈ [0, r_e)` relative to `G(0)`.
fn offset_average_error<K: Kernel>(kernel: K) -> f64 {
    let offsets = 16;
    let re = kernel.support_radius_f64();
    let functions =
        WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, WeightMethod::Lattice)
            .unwrap();
    let peak = functions.pressure_gradient(&kernel, 0.0);
    let offset = |i: usize| (i as f64 + 0.5) / offsets as f64 * SPACING;
    let mut worst = 0.0f64;
    for k in 0..16 {
        let d = re * k as f64 / 16.0;
        let mut sum = 0.0;
        for a in 0..offsets {
            for b in 0..offsets {
                sum += brute_wall_normal_gradient(&kernel, d, [offset(a), offset(b)]);
            }
        }
        let brute = -sum / (offsets * offsets) as f64;
        worst = worst.max((brute - functions.pressure_gradient(&kernel, d)).abs() / peak);
    }
    worst
}

#[test]
fn lattice_gradient_weight_is_the_offset_average_of_the_brute_force_lattice() {
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        let spiky = offset_average_error(Spiky::new(re));
        let poly6 = offset_average_error(Poly6::new(re));
        println!(
            "offset average (16×16) vs lattice G, r_e/Δx = {ratio}: spiky {spiky:.2e}, poly6 {poly6:.2e} of G(0)"
        );
        // The 16×16 average is a midpoint rule of step Δx/16 applied to each plane integral;
        // the normal-gradient integrand W'(r) z/r is C¹ at r = r_e for both kernels, so the
        // rule's error is small but not at f64 rounding: measured ≤ 1.8e-6 (poly6, r_e/Δx = 2),
        // bound 1e-5.
        assert!(
            spiky < BOUND_OFFSET_AVERAGE,
            "spiky r_e/Δx = {ratio}: {spiky:e}"
        );
        assert!(
            poly6 < BOUND_OFFSET_AVERAGE,
            "poly6 r_e/Δx = {ratio}: {poly6:e}"
        );
    }
}
const BOUND_OFFSET_AVERAGE: f64 = 1e-5;

/// `G = −dZ/dd` for the density weight `Z` built with the same kernel, both methods: central
/// finite difference of step 1e-6 r_e (rounding ~ 1e-16 Z/(h G) ≈ 1e-10 relative dominates;
/// measured ≤ 3.2e-10, bound 1e-8). Also checks the analytic slope `G′` the same way.
fn check_minus_slope<K: Kernel>(kernel: K) -> f64 {
    let re = kernel.support_radius_f64();
    let h = 1e-6 * re;
    let mut worst = 0.0f64;
    for method in METHODS {
        let functions =
            WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, method).unwrap();
        let peak = functions.pressure_gradient(&kernel, 0.0);
        for k in 1..40 {
            let d = re * k as f64 / 40.0;
            let fd = -(functions.density(d + h) - functions.density(d - h)) / (2.0 * h);
            let g = functions.pressure_gradient(&kernel, d);
            assert!(g >= 0.0, "{method}: G({d}) = {g} < 0");
            worst = worst.max((fd - g).abs() / peak);
            // The table slope is the analytic derivative of G.
            let fd_slope = (functions.pressure_gradient(&kernel, d + h)
                - functions.pressure_gradient(&kernel, d - h))
                / (2.0 * h);
            let slope = functions.pressure_gradient_slope(&kernel, d);
            worst = worst.max((fd_slope - slope).abs() * re / peak);
        }
    }
    worst
}

#[test]
fn gradient_weight_is_minus_the_slope_of_the_density_weight() {
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let re = ratio * SPACING;
        let errors = [
            check_minus_slope(Spiky::new(re)),
            check_minus_slope(Poly6::new(re)),
            check_minus_slope(CubicSpline::new(re)),
            check_minus_slope(WendlandC2::new(re)),
        ];
        println!(
            "−dZ/dd vs G (and G' vs its FD), r_e/Δx = {ratio}: spiky {:.1e}, poly6 {:.1e}, cubic {:.1e}, Wendland {:.1e} of G(0)",
            errors[0], errors[1], errors[2], errors[3]
        );
        for e in errors {
            assert!(e < 1e-8, "r_e/Δx = {ratio}: {errors:?}");
        }
    }
}

/// With another gradient kernel the continuous method keeps the density kernel's `S` and `δ`:
/// `G = −S · d/dd H_spiky(d + δ)` with `S`, `δ` of poly6.
#[test]
fn continuous_gradient_weight_uses_the_density_calibration() {
    let re = 2.0 * SPACING;
    let (poly6, spiky) = (Poly6::new(re), Spiky::new(re));
    let functions = WallWeightFunctions::new(
        &poly6,
        &Viscosity::new(re),
        SPACING,
        WeightMethod::Continuous,
    )
    .unwrap();
    let (s, delta) = (
        functions.interior_density_sum(),
        functions.continuous_wall_offset(),
    );
    assert!(delta != 0.0);
    let h = 1e-6 * re;
    let peak = functions.pressure_gradient(&spiky, 0.0);
    for k in 0..40 {
        let d = re * k as f64 / 40.0;
        let fd = -s
            * (wall_weights::half_space_integral(&spiky, d + delta + h)
                - wall_weights::half_space_integral(&spiky, d + delta - h))
            / (2.0 * h);
        let g = functions.pressure_gradient(&spiky, d);
        assert!((fd - g).abs() < 1e-7 * peak, "d = {d}: {fd} vs {g}");
    }
}

/// The fluid part of `Σ_j ∇W·n` for particle `i` at `(0, 0, distance)` in a rest lattice with
/// layers at `Δx/2 + kΔx` (j ≠ i), wide and deep enough for a full neighbourhood.
fn fluid_normal_gradient<K: Kernel>(kernel: &K, distance: f64) -> f64 {
    let re = kernel.support_radius_f64();
    let n = (re / SPACING).ceil() as i64 + 1;
    let layers = ((distance + re) / SPACING).ceil() as i64 + 1;
    let mut sum = 0.0;
    for layer in 0..layers {
        let zj = (layer as f64 + 0.5) * SPACING;
        for a in -n..=n {
            for b in -n..=n {
                let (x, y, z) = (-(a as f64) * SPACING, -(b as f64) * SPACING, distance - zj);
                let r = (x * x + y * y + z * z).sqrt();
                if r > 0.0 {
                    sum += kernel.derivative_f64(r) * z / r;
                }
            }
        }
    }
    sum
}

/// The property the solver relies on: a particle of the rest lattice at uniform pressure next to
/// a wall feels no net pressure force. Fluid `Σ_j ∇W·n` + wall `−G` ≈ 0 in the first layer
/// (d = Δx/2), relative to the one-sided fluid sum. Exact for the aligned virtual lattice (the
/// full lattice's `Σ ∇W` is 0 by symmetry); the table is the lateral average, which differs.
fn balance_errors<K: Kernel>(kernel: K, ratio: f64) -> Vec<(WeightMethod, Vec<f64>)> {
    let re = kernel.support_radius_f64();
    let viscosity = Viscosity::new(re);
    let layers_in_reach = (ratio - 0.5).ceil() as usize;
    let mut out = Vec::new();
    for method in METHODS {
        let table = WallWeightTable::build_with_gradient(
            &kernel, &viscosity, &kernel, SPACING, method, 1000,
        )
        .unwrap();
        let mut errors = Vec::new();
        let first = fluid_normal_gradient(&kernel, 0.5 * SPACING);
        for layer in 0..layers_in_reach {
            let d = (layer as f64 + 0.5) * SPACING;
            let fluid = fluid_normal_gradient(&kernel, d);
            let mirror = brute_wall_normal_gradient(&kernel, d, [0.0; 2]);
            assert!(
                (fluid + mirror).abs() < 1e-10 * first,
                "{}: layer {layer}: fluid {fluid} + aligned wall {mirror} ≠ 0",
                name(&kernel)
            );
            let net = fluid - table.pressure_gradient(d as f32) as f64;
            errors.push(net / first);
        }
        out.push((method, errors));
    }
    out
}

fn check_balance<K: Kernel>(make: impl Fn(f64) -> K) {
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let kernel = make(ratio * SPACING);
        for (method, errors) in balance_errors(kernel, ratio) {
            let layers: Vec<String> = errors
                .iter()
                .map(|e| format!("{:+.3}%", 100.0 * e))
                .collect();
            println!(
                "{:<6} {method:<10} r_e/Δx = {ratio:<3}: net/one-sided per layer [{}]",
                name(&kernel),
                layers.join(", ")
            );
            let bound = balance_bound(method, ratio);
            assert!(
                errors[0].abs() < bound,
                "{} {method} r_e/Δx = {ratio}: first-layer residual {:.3}% ≥ {:.1}%",
                name(&kernel),
                100.0 * errors[0],
                100.0 * bound
            );
        }
    }
}

/// The first-layer residual bound, from the measured values (spiky and poly6;
/// docs/notes/wall-weights.md):
/// - lattice: the table is the lateral average of the virtual lattice, the rest fluid sees the
///   aligned one; measured +2.5 % (poly6) and +2.0 % (spiky) at `r_e/Δx = 2`, −2.0 % (poly6)
///   at 2.5, ≤ 0.4 % from 3 on.
/// - continuous: `S` and `δ` are calibrated so the first layer's *density* is exact, not its
///   gradient sum; measured +15.4 % (poly6) and +8.6 % (spiky) at 2, 3.8 % at 2.5, ≤ 4.6 %
///   from 3 on.
/// - aligned lattice: the rest lattice's own mirror, so only the f32 table is left (measured
///   ≤ 2e-7; bound 1e-5).
fn balance_bound(method: WeightMethod, ratio: f64) -> f64 {
    match (method, ratio < 3.0) {
        (WeightMethod::AlignedLattice, _) => 1e-5,
        (WeightMethod::Lattice, true) => 0.03,
        (WeightMethod::Lattice, false) => 0.005,
        (WeightMethod::Continuous, true) => 0.17,
        (WeightMethod::Continuous, false) => 0.05,
    }
}

#[test]
fn rest_lattice_next_to_wall_feels_no_net_pressure_force_spiky() {
    check_balance(Spiky::new);
}

#[test]
fn rest_lattice_next_to_wall_feels_no_net_pressure_force_poly6() {
    check_balance(Poly6::new);
}

#[test]
fn gradient_table_interpolation_error_is_reported_and_small() {
    let mut tables = gradient_tables(Spiky::new);
    tables.extend(gradient_tables(Poly6::new));
    tables.extend(gradient_tables(CubicSpline::new));
    tables.extend(gradient_tables(WendlandC2::new));
    let mut worst = 0.0f64;
    for (kernel, ratio, table) in &tables {
        let accuracy = table.interpolation_accuracy();
        println!(
            "{kernel:<12} {:<10} r_e/Δx = {ratio:<3}: pressure gradient {:.2e} rel ({:.2e} 1/m⁴)",
            table.method(),
            accuracy.pressure_gradient_max_relative,
            accuracy.pressure_gradient_max_abs
        );
        assert!(accuracy.pressure_gradient_max_abs > 0.0, "{accuracy:?}");
        worst = worst.max(accuracy.pressure_gradient_max_relative);
    }
    // f32 rounding of the values is 6e-8 relative; the cubic's own error at 1000 samples is
    // below it except where the limiter zeroes a slope (G′ changes sign, see below).
    assert!(worst < 1e-6, "worst {worst:e}");
}

/// G is non-increasing on `[0, r_e]` for spiky at every ratio and for poly6 at 2, 3, 4 (see
/// `gradient_weight_is_monotone_except_poly6_lattice_at_2_5`), but
/// poly6 at `r_e/Δx = 2.5` (lattice) rises by 0.06 % over `d < 0.025 Δx` (the first layer's
/// `2π z W(z)` peaks at `z = r_e/√7`). The Fritsch–Carlson limiter zeroes the slope at a sample
/// where `G′` disagrees in sign with a neighbouring secant: check that this keeps the table
/// within its reported error there, with 40 probes per interval, and that it keeps the rise.
#[test]
fn limiter_keeps_a_non_monotone_gradient_weight_accurate() {
    let re = 2.5 * SPACING;
    let (poly6, viscosity) = (Poly6::new(re), Viscosity::new(re));
    let functions =
        WallWeightFunctions::new(&poly6, &viscosity, SPACING, WeightMethod::Lattice).unwrap();
    let samples = 1000;
    let table = WallWeightTable::build(&poly6, &viscosity, SPACING, WeightMethod::Lattice, samples)
        .unwrap();
    let step = re / (samples - 1) as f64;
    // The rise is real in f64 …
    let slope0 = functions.pressure_gradient_slope(&poly6, 0.0);
    let top = (0..2000)
        .map(|i| 0.05 * SPACING * i as f64 / 2000.0)
        .max_by(|a, b| {
            functions
                .pressure_gradient(&poly6, *a)
                .total_cmp(&functions.pressure_gradient(&poly6, *b))
        })
        .unwrap();
    assert!(slope0 > 0.0 && top > 0.0, "slope {slope0}, top at {top}");
    // … and the table follows it within its report.
    let peak = functions.pressure_gradient(&poly6, 0.0);
    let mut worst = 0.0f64;
    for i in 0..40 {
        for probe in 0..40 {
            let d = ((i as f64 + probe as f64 / 40.0) * step) as f32;
            let error = (table.pressure_gradient(d) as f64
                - functions.pressure_gradient(&poly6, d as f64))
            .abs();
            worst = worst.max(error);
        }
    }
    let accuracy = table.interpolation_accuracy();
    println!(
        "poly6 lattice r_e/Δx = 2.5 near the maximum at d = {:.4} Δx: error {:.2e} of G(0), \
         report {:.2e}",
        top / SPACING,
        worst / peak,
        accuracy.pressure_gradient_max_relative
    );
    assert!(worst <= 1.5 * accuracy.pressure_gradient_max_abs + 1e-7 * peak);
    assert!(table.pressure_gradient(top as f32) > table.pressure_gradient(0.0));
}

/// Where G is monotone (spiky, all ratios and methods), so is the table, and it is never negative.
#[test]
fn spiky_gradient_table_is_non_increasing_and_non_negative() {
    for (_, ratio, table) in gradient_tables(Spiky::new) {
        let re = table.support_radius();
        let mut previous = table.pressure_gradient(0.0);
        for i in 1..=20_000 {
            let g = table.pressure_gradient(re * i as f32 / 20_000.0);
            assert!(g >= 0.0, "r_e/Δx = {ratio}: G = {g} < 0");
            assert!(
                g <= previous,
                "{} r_e/Δx = {ratio}: rises at step {i}: {previous} → {g}",
                table.method()
            );
            previous = g;
        }
    }
}

#[test]
fn gradient_weight_clamps_like_the_others() {
    for (_, _, table) in gradient_tables(Spiky::new) {
        let re = table.support_radius();
        for d in [re, re * 1.000_001, 1.0, f32::INFINITY] {
            assert_eq!(table.pressure_gradient(d), 0.0);
        }
        assert!(table.pressure_gradient(0.0) > 0.0);
        assert_eq!(table.pressure_gradient(-0.01), table.pressure_gradient(0.0));
        assert_eq!(table.pressure_gradient(-1e9), table.pressure_gradient(0.0));
        assert_eq!(
            table.pressure_gradient(f32::NEG_INFINITY),
            table.pressure_gradient(0.0)
        );
        assert!(table.pressure_gradient(f32::NAN).is_nan());
        // Beyond the lattice's reach (d ≥ r_e − Δx/2) the weight is +0, not −0.
        let beyond = table.pressure_gradient(re - 0.25 * table.spacing());
        if table.method() == WeightMethod::Lattice {
            assert!(beyond == 0.0 && beyond.is_sign_positive(), "{beyond}");
        }
        // The stored samples are the values the table returns at their distances (up to the
        // f32 rounding of `distance / step`, which lands a hair off the node).
        let samples: Vec<_> = table.samples().collect();
        let peak = samples[0].pressure_gradient;
        assert_eq!(peak, table.pressure_gradient(0.0));
        assert_eq!(samples.last().unwrap().pressure_gradient, 0.0);
        for s in &samples[..samples.len() - 1] {
            let error = (s.pressure_gradient - table.pressure_gradient(s.distance)).abs();
            assert!(error <= 1e-6 * peak, "at {}: {error}", s.distance);
        }
    }
}

#[test]
fn build_uses_the_density_kernels_own_gradient() {
    let re = 3.0 * SPACING;
    let (poly6, spiky, viscosity) = (Poly6::new(re), Spiky::new(re), Viscosity::new(re));
    for method in METHODS {
        let plain = WallWeightTable::build(&poly6, &viscosity, SPACING, method, 500).unwrap();
        let same =
            WallWeightTable::build_with_gradient(&poly6, &viscosity, &poly6, SPACING, method, 500)
                .unwrap();
        assert_eq!(plain, same);
        let with_spiky =
            WallWeightTable::build_with_gradient(&poly6, &viscosity, &spiky, SPACING, method, 500)
                .unwrap();
        // Density and viscosity weights do not depend on the gradient kernel …
        assert_eq!(
            plain
                .samples()
                .map(|s| (s.density, s.viscosity))
                .collect::<Vec<_>>(),
            with_spiky
                .samples()
                .map(|s| (s.density, s.viscosity))
                .collect::<Vec<_>>()
        );
        // … the gradient weight does, and matches the f64 function of spiky.
        let functions = WallWeightFunctions::new(&poly6, &viscosity, SPACING, method).unwrap();
        let d = 0.5 * SPACING;
        let direct = functions.pressure_gradient(&spiky, d);
        assert!(((with_spiky.pressure_gradient(d as f32) as f64) - direct).abs() < 1e-6 * direct);
        assert!((plain.pressure_gradient(d as f32) as f64 - direct).abs() > 0.01 * direct);
    }
}

#[test]
fn gradient_kernel_with_another_support_radius_is_rejected() {
    let re = 2.0 * SPACING;
    let error = WallWeightTable::build_with_gradient(
        &Poly6::new(re),
        &Viscosity::new(re),
        &Spiky::new(1.5 * re),
        SPACING,
        WeightMethod::Lattice,
        100,
    )
    .unwrap_err();
    assert_eq!(
        error,
        WallWeightError::GradientSupportRadiusMismatch {
            density: re,
            gradient: 1.5 * re
        }
    );
    let message = error.to_string();
    assert!(
        message.contains("0.06") && message.contains("same support radius"),
        "{message}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    /// Any distance: the f32 gradient table is within twice its reported error (plus f32
    /// rounding of the peak) of the f64 function.
    #[test]
    fn gradient_table_matches_direct_evaluation_within_its_report(
        ratio in 2.0f64..4.0,
        fraction in -0.1f64..1.1,
        continuous in any::<bool>(),
        samples in 50usize..2000,
    ) {
        let re = ratio * SPACING;
        let method = if continuous { WeightMethod::Continuous } else { WeightMethod::Lattice };
        let (kd, kv, kg) = (Poly6::new(re), Viscosity::new(re), Spiky::new(re));
        let functions = WallWeightFunctions::new(&kd, &kv, SPACING, method).unwrap();
        let table =
            WallWeightTable::build_with_gradient(&kd, &kv, &kg, SPACING, method, samples).unwrap();
        let accuracy = table.interpolation_accuracy();
        let d = (fraction * re) as f32;
        let direct = if d >= table.support_radius() {
            0.0
        } else {
            functions.pressure_gradient(&kg, d as f64)
        };
        let error = (table.pressure_gradient(d) as f64 - direct).abs();
        prop_assert!(
            error <= 2.0 * accuracy.pressure_gradient_max_abs
                + 3e-7 * functions.pressure_gradient(&kg, 0.0),
            "d = {d}: error {error:e}, report {accuracy:?}"
        );
    }
}

/// Where `G` rises: on a 4000-point grid over `[0, r_e]` in f64, spiky never (any ratio of
/// 2, 2.5, 3, 4, every method), poly6 only with the lattices near `d = 0`: offset-averaged at
/// `r_e/Δx = 2.5`, aligned at 2.5 and 4.
#[test]
fn gradient_weight_is_monotone_except_poly6_lattices_at_2_5() {
    fn rises<K: Kernel>(kernel: &K, method: WeightMethod) -> Vec<f64> {
        let re = kernel.support_radius_f64();
        let functions =
            WallWeightFunctions::new(kernel, &Viscosity::new(re), SPACING, method).unwrap();
        let grid: Vec<f64> = (0..=4000).map(|i| re * i as f64 / 4000.0).collect();
        grid.windows(2)
            .filter(|w| {
                functions.pressure_gradient(kernel, w[1])
                    > functions.pressure_gradient(kernel, w[0])
            })
            .map(|w| w[1] / SPACING)
            .collect()
    }
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let re = ratio * SPACING;
        for method in METHODS {
            assert!(
                rises(&Spiky::new(re), method).is_empty(),
                "spiky {method} {ratio}"
            );
            let poly6 = rises(&Poly6::new(re), method);
            let near_wall = match method {
                WeightMethod::Lattice => ratio == 2.5,
                WeightMethod::AlignedLattice => ratio == 2.5 || ratio == 4.0,
                WeightMethod::Continuous => false,
            };
            if near_wall {
                // Near the wall only: the lattice within 0.025 Δx, the aligned one within
                // 0.035 Δx (measured 0.035 at 2.5, 0.007 at 4).
                assert!(
                    !poly6.is_empty() && poly6.iter().all(|&d| d <= 0.035),
                    "{method} {ratio}: {poly6:?}"
                );
            } else {
                assert!(
                    poly6.is_empty(),
                    "poly6 {method} {ratio}: rises at {poly6:?} Δx"
                );
            }
        }
    }
}
