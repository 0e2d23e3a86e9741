//! The wall's second gradient moments `α(d)`, `β(d)`
//! (`Σ_k (x_k − x_i) ⊗ ∇W(x_i − x_k) = α n⊗n + β (I − n⊗n)`) and the full lattice's `F`
//! (`Σ_{j≠i} (x_j − x_i) ⊗ ∇W(x_i − x_j) = F I`): against brute-force sums over explicit
//! lattices, the completeness of fluid + wall next to a flat wall, their slopes, and the f32
//! table. Run with `--nocapture` for the measured numbers (they are in
//! docs/notes/wall-weights.md).

use proptest::prelude::*;
use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, Viscosity, WendlandC2};
use wall_weights::{
    WallWeightError, WallWeightFunctions, WallWeightTable, WeightMethod, half_space_integral,
    interior_gradient_moment,
};

mod common;
use common::{METHODS, SPACING, gradient_tables, name};

type Tensor = [[f64; 3]; 3];

/// Adds `(x_j − x_i) ⊗ ∇W(x_i − x_j)` for `x_i − x_j = offset` to `tensor`, from the kernel's
/// `dW/dr` (`∇W(x) = W′(|x|) x/|x|`), independent of the crate's plane identities.
fn add_pair<K: Kernel>(kernel: &K, offset: [f64; 3], tensor: &mut Tensor) {
    let r = (offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2]).sqrt();
    if r == 0.0 || r >= kernel.support_radius_f64() {
        return;
    }
    let scale = kernel.derivative_f64(r) / r;
    for (a, row) in tensor.iter_mut().enumerate() {
        for (b, entry) in row.iter_mut().enumerate() {
            *entry += -offset[a] * scale * offset[b];
        }
    }
}

/// The wall's tensor over an explicit virtual lattice behind the wall (surface at height 0,
/// layers at depths `(n + ½)Δx`, `n` = +z into the fluid) for particle `i` at `(0, 0, distance)`,
/// the lattice shifted sideways by `offset`.
fn brute_wall_tensor<K: Kernel>(kernel: &K, distance: f64, offset: [f64; 2]) -> Tensor {
    let re = kernel.support_radius_f64();
    let n = (re / SPACING).ceil() as i64 + 1;
    let mut tensor = [[0.0; 3]; 3];
    for layer in 0..=n {
        let zk = -(layer as f64 + 0.5) * SPACING;
        for a in -n..=n {
            for b in -n..=n {
                let xk = a as f64 * SPACING + offset[0];
                let yk = b as f64 * SPACING + offset[1];
                add_pair(kernel, [-xk, -yk, distance - zk], &mut tensor);
            }
        }
    }
    tensor
}

/// The fluid part for particle `i` at `(0, 0, distance)` of a rest lattice with layers at
/// `(l + ½)Δx` above the wall (`j ≠ i`), wide and deep enough for a full neighbourhood.
fn brute_fluid_tensor<K: Kernel>(kernel: &K, distance: f64) -> Tensor {
    let re = kernel.support_radius_f64();
    let n = (re / SPACING).ceil() as i64 + 1;
    let layers = ((distance + re) / SPACING).ceil() as i64 + 1;
    let mut tensor = [[0.0; 3]; 3];
    for layer in 0..layers {
        let zj = (layer as f64 + 0.5) * SPACING;
        for a in -n..=n {
            for b in -n..=n {
                let (xj, yj) = (a as f64 * SPACING, b as f64 * SPACING);
                add_pair(kernel, [-xj, -yj, distance - zj], &mut tensor);
            }
        }
    }
    tensor
}

/// Lattice `(α, β)` vs the literal virtual lattice's tensor averaged over a 16×16 grid of
/// lateral offsets (a midpoint rule of step Δx/16 for each plane integral). Returns the largest
/// errors over `d ∈ [0, r_e)` relative to `α(0)` and `β(0)`, and the largest off-diagonal
/// or lateral anisotropy (`|T_xx − T_yy|`, `|T_xy|`, `|T_xz|`, `|T_yz|`) relative to `β(0)`.
fn offset_average_errors<K: Kernel>(kernel: K) -> (f64, f64, f64) {
    let offsets = 16;
    let re = kernel.support_radius_f64();
    let functions =
        WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, WeightMethod::Lattice)
            .unwrap();
    let (alpha0, beta0) = functions.gradient_moments(&kernel, 0.0);
    let offset = |i: usize| (i as f64 + 0.5) / offsets as f64 * SPACING;
    let (mut worst_alpha, mut worst_beta, mut worst_shape) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..16 {
        let d = re * k as f64 / 16.0;
        let mut mean = [[0.0; 3]; 3];
        for a in 0..offsets {
            for b in 0..offsets {
                let t = brute_wall_tensor(&kernel, d, [offset(a), offset(b)]);
                for (row, trow) in mean.iter_mut().zip(t) {
                    for (m, v) in row.iter_mut().zip(trow) {
                        *m += v / (offsets * offsets) as f64;
                    }
                }
            }
        }
        let (alpha, beta) = functions.gradient_moments(&kernel, d);
        assert!(alpha >= 0.0 && beta >= 0.0, "d = {d}: ({alpha}, {beta})");
        worst_alpha = worst_alpha.max((mean[2][2] - alpha).abs() / alpha0);
        let tangential = 0.5 * (mean[0][0] + mean[1][1]);
        worst_beta = worst_beta.max((tangential - beta).abs() / beta0);
        for shape in [
            mean[0][0] - mean[1][1],
            mean[0][1],
            mean[0][2],
            mean[1][2],
            mean[2][0],
        ] {
            worst_shape = worst_shape.max(shape.abs() / beta0);
        }
    }
    (worst_alpha, worst_beta, worst_shape)
}

#[test]
fn lattice_moments_are_the_offset_average_of_the_brute_force_lattice() {
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        for (kernel, errors) in [
            ("spiky", offset_average_errors(Spiky::new(re))),
            ("poly6", offset_average_errors(Poly6::new(re))),
        ] {
            println!(
                "offset average (16×16) vs lattice, {kernel} r_e/Δx = {ratio}: α {:.2e} of α(0), \
                 β {:.2e} of β(0), off-diagonal/anisotropy {:.2e} of β(0)",
                errors.0, errors.1, errors.2
            );
            // A midpoint rule of step Δx/16 on C¹ integrands (W′ and W′·r vanish at r_e with
            // their first derivative for spiky and poly6): measured ≤ 4.0e-6; bound 2e-5.
            assert!(
                errors.0 < 2e-5 && errors.1 < 2e-5 && errors.2 < 2e-5,
                "{kernel} r_e/Δx = {ratio}: {errors:?}"
            );
        }
    }
}

/// Spiky at `r_e = 2Δx`, lattice, first rest layer: one virtual layer in reach, at `z = Δx`:
/// `α = 2π Δx² W(Δx)/Δx² = 15/32 Δx⁻³`, `β = P(Δx)/Δx² = 2π · 15/(64π) · 3/10 Δx⁻³ = 9/64 Δx⁻³`.
#[test]
fn spiky_first_layer_values_by_hand() {
    let re = 2.0 * SPACING;
    let spiky = Spiky::new(re);
    let functions =
        WallWeightFunctions::new(&spiky, &Viscosity::new(re), SPACING, WeightMethod::Lattice)
            .unwrap();
    let (alpha, beta) = functions.gradient_moments(&spiky, 0.5 * SPACING);
    let cube = SPACING.powi(3);
    let f = interior_gradient_moment(&spiky, SPACING).unwrap();
    // F by hand: −(1/3) Σ r W′(r) over 6 neighbours at Δx, 12 at √2 Δx, 8 at √3 Δx.
    let w_prime = |r: f64| -45.0 / (std::f64::consts::PI * re.powi(6)) * (re - r).powi(2);
    let by_hand = -(6.0 * SPACING * w_prime(SPACING)
        + 12.0 * 2f64.sqrt() * SPACING * w_prime(2f64.sqrt() * SPACING)
        + 8.0 * 3f64.sqrt() * SPACING * w_prime(3f64.sqrt() * SPACING))
        / 3.0;
    println!(
        "spiky lattice r_e = 2Δx: α(Δx/2) Δx³ = {:.6}, β(Δx/2) Δx³ = {:.6}, F Δx³ = {:.6}",
        alpha * cube,
        beta * cube,
        f * cube
    );
    assert!(
        (alpha * cube - 15.0 / 32.0).abs() < 1e-12,
        "{}",
        alpha * cube
    );
    assert!((beta * cube - 9.0 / 64.0).abs() < 1e-12, "{}", beta * cube);
    assert!((f - by_hand).abs() < 1e-12 * f, "{f} vs {by_hand}");
}

/// `β′ = −G` for the lattice, `β = S · H_W(d + δ)` for the continuous method, and the analytic
/// slopes against central finite differences (step 1e-6 r_e; rounding ≈ 1e-10 relative).
fn check_slopes<K: Kernel>(kernel: K) -> f64 {
    let re = kernel.support_radius_f64();
    let h = 1e-6 * re;
    let mut worst = 0.0f64;
    for method in METHODS {
        let functions =
            WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, method).unwrap();
        let (alpha0, beta0) = functions.gradient_moments(&kernel, 0.0);
        let (s, delta) = (
            functions.interior_density_sum(),
            functions.continuous_wall_offset(),
        );
        for k in 1..40 {
            let d = re * k as f64 / 40.0;
            let (ap, bp) = functions.gradient_moments(&kernel, d + h);
            let (am, bm) = functions.gradient_moments(&kernel, d - h);
            let (a_slope, b_slope) = functions.gradient_moments_slope(&kernel, d);
            worst = worst.max(((ap - am) / (2.0 * h) - a_slope).abs() * re / alpha0);
            worst = worst.max(((bp - bm) / (2.0 * h) - b_slope).abs() * re / beta0);
            let (_, beta) = functions.gradient_moments(&kernel, d);
            match method {
                WeightMethod::Lattice => {
                    let g = functions.pressure_gradient(&kernel, d);
                    worst = worst.max((b_slope + g).abs() * re / beta0);
                }
                WeightMethod::Continuous => {
                    let expected = s * half_space_integral(&kernel, d + delta);
                    worst = worst.max((beta - expected).abs() / beta0);
                }
                WeightMethod::AlignedLattice => {
                    // The tensor of the virtual lattice with a column behind the particle.
                    let expected = brute_wall_tensor(&kernel, d, [0.0; 2])[0][0];
                    worst = worst.max((beta - expected).abs() / beta0);
                }
            }
        }
    }
    worst
}

#[test]
fn slopes_are_the_derivatives_and_beta_is_the_density_formula() {
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let re = ratio * SPACING;
        let errors = [
            check_slopes(Spiky::new(re)),
            check_slopes(Poly6::new(re)),
            check_slopes(CubicSpline::new(re)),
            check_slopes(WendlandC2::new(re)),
        ];
        println!(
            "slopes vs FD, β′ = −G, β = S·H: r_e/Δx = {ratio}: spiky {:.1e}, poly6 {:.1e}, cubic \
             {:.1e}, Wendland {:.1e}",
            errors[0], errors[1], errors[2], errors[3]
        );
        for e in errors {
            assert!(e < 1e-8, "r_e/Δx = {ratio}: {errors:?}");
        }
    }
}

/// The continuous `α = S ∫_{d+δ}^{r_e} 2π z² W(z) dz` against a fine midpoint sum
/// (100 000 slabs; error ≈ 1e-10).
#[test]
fn continuous_alpha_is_the_half_space_normal_moment() {
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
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
        let alpha0 = functions.gradient_moments(&spiky, 0.0).0;
        for k in 0..20 {
            let d = re * k as f64 / 20.0;
            let a = d + delta;
            let slabs = 100_000;
            let dz = (re - a) / slabs as f64;
            let sum: f64 = (0..slabs)
                .map(|i| {
                    let z = a + (i as f64 + 0.5) * dz;
                    2.0 * std::f64::consts::PI * z * z * spiky.value_f64(z) * dz
                })
                .sum();
            let alpha = functions.gradient_moments(&spiky, d).0;
            assert!(
                (s * sum - alpha).abs() < 1e-8 * alpha0,
                "r_e/Δx = {ratio}, d = {d}: {} vs {alpha}",
                s * sum
            );
        }
    }
}

/// Completeness next to a flat wall, for particles of an aligned rest lattice in the layers
/// within reach of the wall: fluid tensor + aligned virtual lattice tensor = `F I` (exactly: the
/// two form the full lattice), and fluid + the table's `α n⊗n + β (I − n⊗n)` (the lateral
/// average) leaves a residual. Returns per layer the normal and tangential residuals over `F`.
fn completeness_residuals<K: Kernel>(
    kernel: &K,
    ratio: f64,
) -> Vec<(WeightMethod, Vec<(f64, f64)>)> {
    let re = kernel.support_radius_f64();
    let viscosity = Viscosity::new(re);
    let f = interior_gradient_moment(kernel, SPACING).unwrap();
    let layers_in_reach = (ratio - 0.5).ceil() as usize;
    let mut fluid = Vec::new();
    for layer in 0..layers_in_reach {
        let d = (layer as f64 + 0.5) * SPACING;
        let fluid_part = brute_fluid_tensor(kernel, d);
        let wall = brute_wall_tensor(kernel, d, [0.0; 2]);
        for a in 0..3 {
            for b in 0..3 {
                let identity = if a == b { f } else { 0.0 };
                let total = fluid_part[a][b] + wall[a][b];
                assert!(
                    (total - identity).abs() < 1e-10 * f,
                    "{} layer {layer}: ({a},{b}) fluid + aligned wall = {total}, F = {f}",
                    name(kernel)
                );
            }
        }
        fluid.push((d, fluid_part));
    }
    let mut out = Vec::new();
    for method in METHODS {
        let table =
            WallWeightTable::build_with_gradient(kernel, &viscosity, kernel, SPACING, method, 1000)
                .unwrap();
        assert_eq!(table.interior_gradient_moment(), f);
        let residuals = fluid
            .iter()
            .map(|(d, t)| {
                let (alpha, beta) = table.gradient_moments(*d as f32);
                (
                    (t[2][2] + alpha as f64 - f) / f,
                    (t[0][0] + beta as f64 - f) / f,
                )
            })
            .collect();
        out.push((method, residuals));
    }
    out
}

fn check_completeness<K: Kernel>(make: impl Fn(f64) -> K) {
    for ratio in [2.0, 2.5, 3.0, 4.0] {
        let kernel = make(ratio * SPACING);
        for (method, residuals) in completeness_residuals(&kernel, ratio) {
            let layers: Vec<String> = residuals
                .iter()
                .map(|(n, t)| format!("nn {:+.3}% tt {:+.3}%", 100.0 * n, 100.0 * t))
                .collect();
            println!(
                "{:<6} {method:<10} r_e/Δx = {ratio:<3}: (fluid + table − F I)/F per layer [{}]",
                name(&kernel),
                layers.join(", ")
            );
            let bound = completeness_bound(method, ratio);
            for (layer, &(normal, tangential)) in residuals.iter().enumerate() {
                let e = if normal.abs() > tangential.abs() {
                    normal
                } else {
                    tangential
                };
                assert!(
                    e.abs() < bound,
                    "{} {method} r_e/Δx = {ratio} layer {layer}: {:.3}% ≥ {:.1}%",
                    name(&kernel),
                    100.0 * e,
                    100.0 * bound
                );
            }
        }
    }
}

/// Bounds on the largest residual component over all layers in reach, from the measured values
/// (spiky and poly6; docs/notes/wall-weights.md): the table is the lateral average, the aligned
/// rest lattice differs from it most at `r_e/Δx` = 2 and 2.5 (lattice: ≤ 2.41 %, poly6 at 2; ≤ 0.38 % from 3 on);
/// the continuous method's `S`, `δ` are calibrated on density, not on these moments (≤ 8.4 %,
/// poly6 at 2; ≤ 1.9 % from 3 on); the aligned lattice is the rest lattice's own mirror, so
/// only the f32 table is left (measured ≤ 2e-7; bound 1e-5).
fn completeness_bound(method: WeightMethod, ratio: f64) -> f64 {
    match (method, ratio < 3.0) {
        (WeightMethod::AlignedLattice, _) => 1e-5,
        (WeightMethod::Lattice, true) => 0.03,
        (WeightMethod::Lattice, false) => 0.005,
        (WeightMethod::Continuous, true) => 0.10,
        (WeightMethod::Continuous, false) => 0.025,
    }
}

#[test]
fn fluid_plus_wall_moments_complete_the_interior_lattice_spiky() {
    check_completeness(Spiky::new);
}

#[test]
fn fluid_plus_wall_moments_complete_the_interior_lattice_poly6() {
    check_completeness(Poly6::new);
}

/// `F` tends to the number density `1/Δx³` (`∫ x ⊗ ∇W dV = −I`) as `r_e/Δx` grows.
#[test]
fn interior_moment_tends_to_the_number_density() {
    let mut previous = f64::INFINITY;
    for ratio in [2.0, 4.0, 8.0, 16.0] {
        let re = ratio * SPACING;
        let error = (interior_gradient_moment(&Spiky::new(re), SPACING).unwrap() * SPACING.powi(3)
            - 1.0)
            .abs();
        let poly6 = (interior_gradient_moment(&Poly6::new(re), SPACING).unwrap() * SPACING.powi(3)
            - 1.0)
            .abs();
        println!("|F Δx³ − 1| at r_e/Δx = {ratio}: spiky {error:.2e}, poly6 {poly6:.2e}");
        assert!(error < previous, "spiky {ratio}: {error} ≥ {previous}");
        previous = error;
    }
    assert!(previous < 1e-3, "{previous}");
}

#[test]
fn moment_table_interpolation_error_is_reported_and_small() {
    let mut all = gradient_tables(Spiky::new);
    all.extend(gradient_tables(Poly6::new));
    all.extend(gradient_tables(CubicSpline::new));
    all.extend(gradient_tables(WendlandC2::new));
    let (mut worst_normal, mut worst_tangential) = (0.0f64, 0.0f64);
    for (kernel, ratio, table) in &all {
        let accuracy = table.interpolation_accuracy();
        println!(
            "{kernel:<12} {:<10} r_e/Δx = {ratio:<3}: α {:.2e} rel, β {:.2e} rel",
            table.method(),
            accuracy.gradient_moment_normal_max_relative,
            accuracy.gradient_moment_tangential_max_relative,
        );
        assert!(
            accuracy.gradient_moment_normal_max_abs > 0.0,
            "{accuracy:?}"
        );
        assert!(
            accuracy.gradient_moment_tangential_max_abs > 0.0,
            "{accuracy:?}"
        );
        worst_normal = worst_normal.max(accuracy.gradient_moment_normal_max_relative);
        worst_tangential = worst_tangential.max(accuracy.gradient_moment_tangential_max_relative);
    }
    println!("worst: α {worst_normal:.2e}, β {worst_tangential:.2e} of the peak");
    assert!(worst_normal < 2e-6, "α {worst_normal:e}");
    assert!(worst_tangential < 1e-6, "β {worst_tangential:e}");
}

#[test]
fn moments_clamp_like_the_other_weights() {
    for (_, _, table) in gradient_tables(Spiky::new) {
        let re = table.support_radius();
        for d in [re, re * 1.000_001, 1.0, f32::INFINITY] {
            assert_eq!(table.gradient_moments(d), (0.0, 0.0));
        }
        let at_wall = table.gradient_moments(0.0);
        assert!(at_wall.0 > 0.0 && at_wall.1 > 0.0);
        for d in [-0.01, -1e9, f32::NEG_INFINITY] {
            assert_eq!(table.gradient_moments(d), at_wall);
        }
        let (a, b) = table.gradient_moments(f32::NAN);
        assert!(a.is_nan() && b.is_nan());
        // Beyond the lattice's reach (d ≥ r_e − Δx/2) both are +0.
        if table.method() == WeightMethod::Lattice {
            let (a, b) = table.gradient_moments(re - 0.25 * table.spacing());
            assert!(a == 0.0 && a.is_sign_positive() && b == 0.0 && b.is_sign_positive());
        }
        let samples: Vec<_> = table.samples().collect();
        let last = samples.last().unwrap();
        assert_eq!(
            (last.gradient_moment_normal, last.gradient_moment_tangential),
            (0.0, 0.0)
        );
        assert_eq!(
            (
                samples[0].gradient_moment_normal,
                samples[0].gradient_moment_tangential
            ),
            at_wall
        );
        for s in &samples {
            assert!(s.gradient_moment_normal >= 0.0 && s.gradient_moment_tangential >= 0.0);
        }
    }
}

#[test]
fn build_uses_the_density_kernel_and_the_table_its_gradient_kernels_f() {
    let re = 3.0 * SPACING;
    let (poly6, spiky, viscosity) = (Poly6::new(re), Spiky::new(re), Viscosity::new(re));
    for method in METHODS {
        let plain = WallWeightTable::build(&poly6, &viscosity, SPACING, method, 500).unwrap();
        assert_eq!(
            plain.interior_gradient_moment(),
            interior_gradient_moment(&poly6, SPACING).unwrap()
        );
        let with_spiky =
            WallWeightTable::build_with_gradient(&poly6, &viscosity, &spiky, SPACING, method, 500)
                .unwrap();
        assert_eq!(
            with_spiky.interior_gradient_moment(),
            interior_gradient_moment(&spiky, SPACING).unwrap()
        );
        let functions = WallWeightFunctions::new(&poly6, &viscosity, SPACING, method).unwrap();
        let d = 0.5 * SPACING;
        let (alpha, beta) = functions.gradient_moments(&spiky, d);
        let (a32, b32) = with_spiky.gradient_moments(d as f32);
        assert!((a32 as f64 - alpha).abs() < 1e-6 * alpha);
        assert!((b32 as f64 - beta).abs() < 1e-6 * beta);
        let (pa, pb) = functions.gradient_moments(&poly6, d);
        let (p32a, p32b) = plain.gradient_moments(d as f32);
        assert!((p32a as f64 - pa).abs() < 1e-6 * pa);
        assert!((p32b as f64 - pb).abs() < 1e-6 * pb);
    }
}

#[test]
fn interior_moment_rejects_bad_spacing() {
    let spiky = Spiky::new(0.04);
    for spacing in [0.0, -0.02, f64::NAN, f64::INFINITY] {
        let error = interior_gradient_moment(&spiky, spacing).unwrap_err();
        assert!(
            matches!(error, WallWeightError::InvalidSpacing(_)),
            "{error}"
        );
    }
    assert_eq!(
        interior_gradient_moment(&spiky, 0.05).unwrap_err(),
        WallWeightError::SupportSmallerThanSpacing {
            support_radius: 0.04,
            spacing: 0.05
        }
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Any distance: the f32 moment table is within twice its reported error (plus f32 rounding
    /// of the peak) of the f64 functions.
    #[test]
    fn moment_table_matches_direct_evaluation_within_its_report(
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
        let (alpha, beta) = if d >= table.support_radius() {
            (0.0, 0.0)
        } else {
            functions.gradient_moments(&kg, d as f64)
        };
        let peak = functions.gradient_moments(&kg, 0.0);
        let (a32, b32) = table.gradient_moments(d);
        // α peaks inside [0, r_e) for spiky; bound by its value at the wall times 2.
        prop_assert!(
            (a32 as f64 - alpha).abs()
                <= 2.0 * accuracy.gradient_moment_normal_max_abs + 6e-7 * peak.0,
            "d = {d}: α {a32} vs {alpha}, report {accuracy:?}"
        );
        prop_assert!(
            (b32 as f64 - beta).abs()
                <= 2.0 * accuracy.gradient_moment_tangential_max_abs + 3e-7 * peak.1,
            "d = {d}: β {b32} vs {beta}, report {accuracy:?}"
        );
    }
}

#[test]
fn all_five_weights_at_once_equal_the_single_lookups() {
    for (name, ratio, table) in common::gradient_tables(Spiky::new) {
        let support = table.support_radius();
        for k in 0..=400 {
            // From behind the wall (clamped to d = 0) to past the support (zeros).
            let d = support * (k as f32 / 350.0) - 0.05 * support;
            let all = table.weights(d);
            let (alpha, beta) = table.gradient_moments(d);
            let single = [
                table.density(d),
                table.viscosity(d),
                table.pressure_gradient(d),
                alpha,
                beta,
            ];
            let fused = [
                all.density,
                all.viscosity,
                all.pressure_gradient,
                all.gradient_moment_normal,
                all.gradient_moment_tangential,
            ];
            assert_eq!(fused, single, "{name} r_e/Δx = {ratio}, d = {d}");
        }
        assert!(table.weights(f32::NAN).density.is_nan());
        assert_eq!(table.weights(support), wall_weights::WallWeights::default());
    }
}
