//! Properties of the wall weight functions and their f32 table: support, continuity,
//! monotonicity, the poly6 closed forms, lattice vs continuous as Δx → 0, the lateral average of
//! the paper's lattice, the reported interpolation error, and input validation.

use proptest::prelude::*;
use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, Viscosity, WendlandC2};
use wall_weights::{
    MAX_SAMPLES, WallWeightError, WallWeightFunctions, WallWeightTable, WeightMethod,
    half_space_integral, interior_density_sum, lattice_wall_sum,
};

const SPACING: f64 = 0.02;
const METHODS: [WeightMethod; 2] = [WeightMethod::Lattice, WeightMethod::Continuous];

/// `315/(256 r_e⁹) ∫_d^{r_e} (r_e² − z²)⁴ dz` (DESIGN.md §1), integrated by hand.
fn poly6_half_space_closed_form(re: f64, d: f64) -> f64 {
    let antiderivative = |z: f64| {
        re.powi(8) * z - 4.0 * re.powi(6) * z.powi(3) / 3.0 + 6.0 * re.powi(4) * z.powi(5) / 5.0
            - 4.0 * re * re * z.powi(7) / 7.0
            + z.powi(9) / 9.0
    };
    315.0 / (256.0 * re.powi(9)) * (antiderivative(re) - antiderivative(d))
}

fn tables_for<K: Kernel>(kernel: K) -> Vec<WallWeightTable> {
    let viscosity = Viscosity::new(kernel.support_radius_f64());
    METHODS
        .iter()
        .map(|&m| WallWeightTable::build(&kernel, &viscosity, SPACING, m, 1000).unwrap())
        .collect()
}

fn all_tables() -> Vec<WallWeightTable> {
    let mut out = Vec::new();
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let re = ratio * SPACING;
        out.extend(tables_for(Poly6::new(re)));
        out.extend(tables_for(CubicSpline::new(re)));
        out.extend(tables_for(WendlandC2::new(re)));
    }
    out
}

#[test]
fn zero_at_and_beyond_the_support_radius_and_clamped_below_zero() {
    for table in all_tables() {
        let re = table.support_radius();
        for d in [re, re * 1.0001, 2.0 * re, 1e6, f32::INFINITY] {
            assert_eq!(table.density(d), 0.0, "{:?} at {d}", table.method());
            assert_eq!(table.viscosity(d), 0.0, "{:?} at {d}", table.method());
        }
        assert!(table.density(0.0) > 0.0 && table.viscosity(0.0) > 0.0);
        assert_eq!(table.density(-0.01), table.density(0.0));
        assert_eq!(table.viscosity(-1e9), table.viscosity(0.0));
        assert!(table.density(f32::NAN).is_nan());
        // The last stored sample is the support radius, with value 0.
        let last = table.samples().last().unwrap();
        assert_eq!(
            (last.distance, last.density, last.viscosity),
            (re, 0.0, 0.0)
        );
    }
}

/// Continuity: on a fine probe grid the table never jumps more than its steepest slope allows,
/// and it is monotone (non-increasing) wherever the kernel is (W for all three density kernels,
/// ∇²W of the viscosity kernel), to f32 rounding.
#[test]
fn continuous_and_monotone() {
    for table in all_tables() {
        let re = table.support_radius();
        let probes = 20_000;
        let step = re / probes as f32;
        let peak_density = table.density(0.0);
        let peak_viscosity = table.viscosity(0.0);
        let slope_bound = |f: &dyn Fn(f32) -> f32| {
            table
                .samples()
                .collect::<Vec<_>>()
                .windows(2)
                .map(|w| {
                    (f(w[1].distance) - f(w[0].distance)).abs() / (w[1].distance - w[0].distance)
                })
                .fold(0.0f32, f32::max)
        };
        let density_slope = slope_bound(&|d| table.density(d));
        let viscosity_slope = slope_bound(&|d| table.viscosity(d));
        let (mut previous_density, mut previous_viscosity) = (peak_density, peak_viscosity);
        for i in 1..=probes + 10 {
            let d = i as f32 * step;
            let (density, viscosity) = (table.density(d), table.viscosity(d));
            // 1.5 × the steepest secant over one probe step covers the cubic's curvature.
            assert!(
                (density - previous_density).abs()
                    <= 1.5 * density_slope * step + 1e-6 * peak_density,
                "density jumps at {d}: {previous_density} → {density}"
            );
            assert!(
                (viscosity - previous_viscosity).abs()
                    <= 1.5 * viscosity_slope * step + 1e-6 * peak_viscosity
            );
            assert!(
                density <= previous_density + 1e-6 * peak_density,
                "density rises at {d}"
            );
            assert!(
                viscosity <= previous_viscosity + 1e-6 * peak_viscosity,
                "viscosity rises at {d}"
            );
            assert!(density >= 0.0 && viscosity >= 0.0, "negative weight at {d}");
            previous_density = density;
            previous_viscosity = viscosity;
        }
    }
}

#[test]
fn poly6_continuous_table_equals_its_closed_form() {
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let re = ratio * SPACING;
        let poly6 = Poly6::new(re);
        // The half-space fraction itself, by quadrature vs by hand.
        for k in 0..=200 {
            let d = re * k as f64 / 200.0;
            let exact = poly6_half_space_closed_form(re, d);
            let quadrature = half_space_integral(&poly6, d);
            assert!(
                (quadrature - exact).abs() < 1e-13,
                "H({d}) = {quadrature} vs {exact}"
            );
            // Beyond the plane on the other side: 1 − H(|d|).
            let mirrored = half_space_integral(&poly6, -d);
            assert!((mirrored - (1.0 - exact)).abs() < 1e-13);
        }
        assert!((poly6_half_space_closed_form(re, 0.0) - 0.5).abs() < 1e-15);
        // The table: S · closed form at d + δ, to the table's reported accuracy.
        let table = WallWeightTable::build(
            &poly6,
            &Viscosity::new(re),
            SPACING,
            WeightMethod::Continuous,
            1000,
        )
        .unwrap();
        let s = table.interior_density_sum();
        let offset = table.continuous_wall_offset();
        let peak = table.density(0.0) as f64;
        for k in 0..=997 {
            let d = (re * k as f64 / 997.0) as f32;
            let shifted = (d as f64 + offset).min(re);
            let exact = s * poly6_half_space_closed_form(re, shifted);
            assert!(
                (table.density(d) as f64 - exact).abs() < 2e-6 * peak,
                "continuous table at {d}: {} vs closed form {exact}",
                table.density(d)
            );
        }
    }
}

#[test]
fn poly6_lattice_layers_are_the_closed_form_plane_integral() {
    // Each virtual layer at depth z contributes 315/(256 r_e⁹)(r_e² − z²)⁴ / Δx³ · Δx (the
    // slab integrand of DESIGN.md §1) once averaged over lateral offsets.
    let re = 3.0 * SPACING;
    let functions = WallWeightFunctions::new(
        &Poly6::new(re),
        &Viscosity::new(re),
        SPACING,
        WeightMethod::Lattice,
    )
    .unwrap();
    for k in 0..=100 {
        let d = re * k as f64 / 100.0;
        let mut expected = 0.0;
        let mut z = d + 0.5 * SPACING;
        while z < re {
            expected +=
                315.0 / (256.0 * re.powi(9)) * (re * re - z * z).powi(4) / (SPACING * SPACING);
            z += SPACING;
        }
        let got = functions.density(d);
        assert!(
            (got - expected).abs() <= 1e-12 * expected.max(1.0),
            "{d}: {got} vs {expected}"
        );
    }
}

/// `WeightMethod::Lattice` is the paper's lattice sum averaged over the lattice's lateral
/// offset: compare with a brute-force average of `lattice_wall_sum` over a 12×12 grid of offsets.
fn check_offset_average<K: Kernel>(kernel: K) {
    let offsets = 12;
    let re = kernel.support_radius_f64();
    let viscosity = Viscosity::new(re);
    let functions =
        WallWeightFunctions::new(&kernel, &viscosity, SPACING, WeightMethod::Lattice).unwrap();
    let peak = functions.density(0.0);
    let viscosity_peak = functions.viscosity(0.0);
    let offset = |i: usize| (i as f64 + 0.5) / offsets as f64 * SPACING;
    // Brute force, independent of the crate: Σ ∇²W_visc over the virtual lattice at one offset.
    let laplacian_sum = |d: f64, o: [f64; 2]| {
        let n = (re / SPACING).ceil() as i64 + 1;
        let mut sum = 0.0;
        for layer in 0..=n {
            for a in -n..=n {
                for b in -n..=n {
                    let x = a as f64 * SPACING + o[0];
                    let y = b as f64 * SPACING + o[1];
                    let z = d + (layer as f64 + 0.5) * SPACING;
                    sum += viscosity.laplacian_f64((x * x + y * y + z * z).sqrt());
                }
            }
        }
        sum
    };
    for k in 0..20 {
        let d = re * k as f64 / 20.0;
        let (mut density, mut laplacian) = (0.0, 0.0);
        for a in 0..offsets {
            for b in 0..offsets {
                let o = [offset(a), offset(b)];
                density += lattice_wall_sum(&kernel, SPACING, d, o).unwrap();
                laplacian += laplacian_sum(d, o);
            }
        }
        let count = (offsets * offsets) as f64;
        let diff = density / count - functions.density(d);
        assert!(
            diff.abs() < 1e-6 * peak,
            "{kernel:?} d = {d}: {diff} (peak {peak})"
        );
        let diff = laplacian / count - functions.viscosity(d);
        // ∇²W_visc has a kink at r_e (it drops linearly to 0), so the 12×12 offset average
        // converges more slowly than for W: measured 7e-5 of the peak at d = 0, r_e/Δx = 2.
        assert!(
            diff.abs() < 2e-4 * viscosity_peak,
            "viscosity d = {d}: {diff} (peak {viscosity_peak})"
        );
    }
}

#[test]
fn lattice_method_is_the_offset_average_of_the_papers_lattice() {
    for ratio in [2.0, 3.0] {
        check_offset_average(Poly6::new(ratio * SPACING));
        check_offset_average(WendlandC2::new(ratio * SPACING));
    }
}

/// As Δx → 0 at fixed r_e both constructions tend to `S·H(d)`: their difference, relative to
/// the interior sum, shrinks (measured: printed with --nocapture).
#[test]
fn lattice_and_continuous_agree_as_spacing_shrinks() {
    let re = 0.04;
    let mut previous = f64::INFINITY;
    for ratio in [2.0, 4.0, 8.0, 16.0] {
        let spacing = re / ratio;
        let kd = Poly6::new(re);
        let kv = Viscosity::new(re);
        let lattice = WallWeightFunctions::new(&kd, &kv, spacing, WeightMethod::Lattice).unwrap();
        let continuous =
            WallWeightFunctions::new(&kd, &kv, spacing, WeightMethod::Continuous).unwrap();
        let s = lattice.interior_density_sum();
        let (mut density_gap, mut viscosity_gap) = (0.0f64, 0.0f64);
        let viscosity_peak = lattice.viscosity(0.0);
        for k in 0..=400 {
            let d = re * k as f64 / 400.0;
            density_gap = density_gap.max((lattice.density(d) - continuous.density(d)).abs() / s);
            viscosity_gap = viscosity_gap
                .max((lattice.viscosity(d) - continuous.viscosity(d)).abs() / viscosity_peak);
        }
        println!(
            "r_e/Δx = {ratio:>4}: max |lattice − continuous| density {:.2e} of S, viscosity {:.2e} \
             of its peak; δ/Δx = {:.4}",
            density_gap,
            viscosity_gap,
            continuous.continuous_wall_offset() / spacing
        );
        assert!(density_gap < previous, "no convergence at r_e/Δx = {ratio}");
        previous = density_gap;
    }
    assert!(
        previous < 1e-3,
        "at r_e/Δx = 16 the methods differ by {previous} of S"
    );
}

#[test]
fn interpolation_error_is_reported_and_small() {
    for table in all_tables() {
        let accuracy = table.interpolation_accuracy();
        println!(
            "{:?} r_e = {:.3}: density {:.2e} rel, viscosity {:.2e} rel over {} probes",
            table.method(),
            table.support_radius(),
            accuracy.density_max_relative,
            accuracy.viscosity_max_relative,
            accuracy.probes
        );
        assert_eq!(accuracy.probes, 3 * 999);
        assert!(accuracy.density_max_relative < 1e-6, "{accuracy:?}");
        assert!(accuracy.viscosity_max_relative < 1e-6, "{accuracy:?}");
        assert!(
            accuracy.density_max_abs > 0.0,
            "an exact f32 table is implausible: {accuracy:?}"
        );
    }
    // Fewer samples, larger error: the report tracks it (cubic Hermite, ~ step⁴ until f32).
    let re = 0.04;
    let coarse = WallWeightTable::build(
        &Poly6::new(re),
        &Viscosity::new(re),
        SPACING,
        WeightMethod::Lattice,
        20,
    )
    .unwrap();
    let fine = WallWeightTable::build(
        &Poly6::new(re),
        &Viscosity::new(re),
        SPACING,
        WeightMethod::Lattice,
        200,
    )
    .unwrap();
    let (c, f) = (
        coarse.interpolation_accuracy(),
        fine.interpolation_accuracy(),
    );
    println!(
        "20 samples: {:.2e}, 200 samples: {:.2e}",
        c.density_max_relative, f.density_max_relative
    );
    assert!(c.density_max_relative > 10.0 * f.density_max_relative);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Any distance: the f32 table is within twice its reported error (plus f32 rounding of the
    /// peak) of the f64 functions.
    #[test]
    fn table_matches_direct_evaluation_within_its_report(
        ratio in 2.0f64..4.0,
        fraction in 0.0f64..1.0,
        continuous in any::<bool>(),
        samples in 50usize..2000,
    ) {
        let re = ratio * SPACING;
        let method = if continuous { WeightMethod::Continuous } else { WeightMethod::Lattice };
        let (kd, kv) = (CubicSpline::new(re), Viscosity::new(re));
        let functions = WallWeightFunctions::new(&kd, &kv, SPACING, method).unwrap();
        let table = WallWeightTable::build(&kd, &kv, SPACING, method, samples).unwrap();
        let accuracy = table.interpolation_accuracy();
        let d = (fraction * re) as f32;
        let density_error = (table.density(d) as f64 - functions.density(d as f64)).abs();
        let viscosity_error = (table.viscosity(d) as f64 - functions.viscosity(d as f64)).abs();
        prop_assert!(density_error <= 2.0 * accuracy.density_max_abs + 3e-7 * functions.density(0.0));
        prop_assert!(
            viscosity_error <= 2.0 * accuracy.viscosity_max_abs + 3e-7 * functions.viscosity(0.0)
        );
    }
}

#[test]
fn bad_input_gives_errors_that_name_the_value() {
    let re = 0.04;
    let (kd, kv) = (Poly6::new(re), Viscosity::new(re));
    let build = |spacing, samples| {
        WallWeightTable::build(&kd, &kv, spacing, WeightMethod::Lattice, samples)
    };
    for bad in [0.0, -0.02, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(build(bad, 100), Err(WallWeightError::InvalidSpacing(_))),
            "{bad}"
        );
        assert!(interior_density_sum(&kd, bad).is_err());
        assert!(lattice_wall_sum(&kd, bad, 0.0, [0.0; 2]).is_err());
    }
    let error = build(0.05, 100).unwrap_err();
    assert!(matches!(
        error,
        WallWeightError::SupportSmallerThanSpacing { .. }
    ));
    assert!(
        error.to_string().contains("0.05") && error.to_string().contains("0.04"),
        "{error}"
    );
    assert!(matches!(
        build(1e-4, 100),
        Err(WallWeightError::SpacingTooFine { .. })
    ));
    for samples in [0, 1, MAX_SAMPLES + 1] {
        let error = build(0.02, samples).unwrap_err();
        assert!(matches!(error, WallWeightError::InvalidSampleCount { .. }));
        assert!(error.to_string().contains(&samples.to_string()), "{error}");
    }
    let mismatch =
        WallWeightTable::build(&kd, &Viscosity::new(0.05), 0.02, WeightMethod::Lattice, 100);
    assert!(matches!(
        mismatch,
        Err(WallWeightError::SupportRadiusMismatch { .. })
    ));
    // Support equal to the spacing is allowed (degenerate: the rest lattice has no neighbour
    // inside r_e, and neither has a particle at the rest distance from the wall).
    let table = build(0.04, 1000).unwrap();
    assert!(table.density(table.rest_distance()) <= 1e-6 * table.density(0.0));
    assert_eq!(table.interior_density_sum(), kd.value_f64(0.0));
}

#[test]
fn other_viscosity_kernels_are_accepted() {
    // Z_ν with the spiky Laplacian (singular at 0, but wall particles are never at r = 0).
    let re = 0.06;
    let table = WallWeightTable::build(
        &Poly6::new(re),
        &Spiky::new(re),
        SPACING,
        WeightMethod::Lattice,
        500,
    )
    .unwrap();
    assert!(table.viscosity(0.0).is_finite());
    assert!(table.interpolation_accuracy().viscosity_max_relative < 1e-5);
}
