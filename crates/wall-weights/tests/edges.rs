//! The edge and corner corrections of the covered-share density weight
//! ([`WallWeightFunctions::edge_density_correction`], [`WallWeightFunctions::corner_density_correction`]):
//! at the edge and corner sites of a fluid lattice at rest against orthogonal walls the
//! corrected weight behaves as the walls it is made of do; the lattice overlap against a brute
//! force over the virtual lattice; the continuous quarter-space and octant against midpoint
//! sums; the f32 tables against the f64 functions. Run with `--nocapture` for the numbers.

use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, Viscosity, WendlandC2};
use wall_weights::{EdgeCorrections, WallWeightFunctions, WeightMethod, interior_density_sum};

const SPACING: f64 = 0.02;

/// Every wall construction the tables are built with.
const METHODS: [WeightMethod; 3] = [
    WeightMethod::Lattice,
    WeightMethod::Continuous,
    WeightMethod::AlignedLattice,
];

/// Σ W over a rest lattice filling `x_k > 0` along the `walls` first axes (points at
/// `(a + ½)Δx` there, `aΔx` along the others) for its particle at `site` (lattice indices),
/// itself included.
fn fluid_sum<K: Kernel>(kernel: &K, walls: usize, site: [i64; 3]) -> f64 {
    let n = (kernel.support_radius_f64() / SPACING).ceil() as i64 + 1;
    let range = |axis: usize| {
        let lo = if axis < walls { 0 } else { site[axis] - n };
        lo..=site[axis] + n
    };
    let mut sum = 0.0;
    for a in range(0) {
        for b in range(1) {
            for c in range(2) {
                let d = [a - site[0], b - site[1], c - site[2]];
                let r = SPACING * ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f64).sqrt();
                sum += kernel.value_f64(r);
            }
        }
    }
    sum
}

/// For every edge and corner site of the rest lattice within the support of its walls: the
/// relative density error of the covered share alone and with the corrections, each minus the
/// sum of the errors its walls make alone at the same distances (the single-wall weight is an
/// average over lateral offsets, which the aligned lattice does not take). Returns the worst of
/// each over the sites.
fn excess_over_walls<K: Kernel>(kernel: K) -> (f64, f64) {
    let re = kernel.support_radius_f64();
    let functions =
        WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, WeightMethod::Lattice)
            .unwrap();
    let s = interior_density_sum(&kernel, SPACING).unwrap();
    let layers = (0..)
        .take_while(|&i| (i as f64 + 0.5) * SPACING < re)
        .count() as i64;
    let distance = |i: i64| (i as f64 + 0.5) * SPACING;
    let single =
        |i: i64| (fluid_sum(&kernel, 1, [i, 0, 0]) + functions.density(distance(i))) / s - 1.0;
    let (mut plain_worst, mut corrected_worst) = (0.0f64, 0.0f64);
    for i in 0..layers {
        for j in 0..=i {
            for k in [None].into_iter().chain((0..=j).map(Some)) {
                let (d1, d2) = (distance(i), distance(j));
                let (w1, w2) = (functions.density(d1), functions.density(d2));
                let (fluid, plain, corrected, walls) = match k {
                    None => {
                        let covered = s * (1.0 - (1.0 - w1 / s) * (1.0 - w2 / s));
                        let corrected = covered + functions.edge_density_correction(d1, d2);
                        (
                            fluid_sum(&kernel, 2, [i, j, 0]),
                            covered,
                            corrected,
                            single(i) + single(j),
                        )
                    }
                    Some(k) => {
                        let d3 = distance(k);
                        let w3 = functions.density(d3);
                        let covered = s * (1.0 - (1.0 - w1 / s) * (1.0 - w2 / s) * (1.0 - w3 / s));
                        let corrected = covered
                            + functions.edge_density_correction(d1, d2)
                            + functions.edge_density_correction(d1, d3)
                            + functions.edge_density_correction(d2, d3)
                            + functions.corner_density_correction(d1, d2, d3);
                        let walls = single(i) + single(j) + single(k);
                        (fluid_sum(&kernel, 3, [i, j, k]), covered, corrected, walls)
                    }
                };
                let plain_excess = (fluid + plain) / s - 1.0 - walls;
                let corrected_excess = (fluid + corrected) / s - 1.0 - walls;
                println!(
                    "site {i} {j} {k:?}: walls alone {walls:+.2e}; over them: covered share \
                     {plain_excess:+.2e}, corrected {corrected_excess:+.2e}"
                );
                plain_worst = plain_worst.max(plain_excess.abs());
                corrected_worst = corrected_worst.max(corrected_excess.abs());
            }
        }
    }
    (plain_worst, corrected_worst)
}

/// What is left after the corrections is the overlap's own offset average (the brute-force
/// lattice's columns along the edge are aligned, the tables' average over that offset), a
/// fraction of what the covered share leaves. Measured (poly6, r_e = 2Δx): at the edge site
/// Δx/2 from both walls the covered share is 6.9e-3 below its two walls, corrected 1.0e-3; at the
/// corner site 1.6e-2 and 3.1e-3 (its three edges' residuals).
#[test]
fn corrected_edges_and_corners_behave_as_their_walls() {
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        let results = [
            ("poly6", excess_over_walls(Poly6::new(re))),
            ("cubic spline", excess_over_walls(CubicSpline::new(re))),
            ("Wendland C2", excess_over_walls(WendlandC2::new(re))),
        ];
        for (name, (plain, corrected)) in results {
            println!(
                "{name}, r_e = {ratio}Δx: worst excess over the walls alone: covered share \
                 {plain:.2e}, corrected {corrected:.2e}"
            );
            assert!(
                corrected < 0.3 * plain,
                "{name}, r_e = {ratio}Δx: corrected {corrected:.2e}, covered share {plain:.2e}"
            );
        }
    }
}

/// With the aligned lattice ([`WeightMethod::AlignedLattice`]) every wall weight is the rest
/// lattice's own mirror, so the corrected covered share is the union of the walls' virtual
/// lattices exactly (inclusion–exclusion): at every edge and corner site within the support,
/// fluid sum + corrected weight = the interior sum, to f64 rounding (measured ≤ 1.1e-15 of S;
/// bound 1e-12), for three kernels at r_e = 2Δx and 3Δx.
#[test]
fn aligned_corrections_complete_the_rest_lattice_at_edges_and_corners() {
    fn worst<K: Kernel>(kernel: K) -> f64 {
        let re = kernel.support_radius_f64();
        let f = WallWeightFunctions::new(
            &kernel,
            &Viscosity::new(re),
            SPACING,
            WeightMethod::AlignedLattice,
        )
        .unwrap();
        let s = interior_density_sum(&kernel, SPACING).unwrap();
        let layers = (0..)
            .take_while(|&i| (i as f64 + 0.5) * SPACING < re)
            .count() as i64;
        let distance = |i: i64| (i as f64 + 0.5) * SPACING;
        let mut worst = 0.0f64;
        for i in 0..layers {
            let d1 = distance(i);
            let w1 = f.density(d1);
            worst = worst.max(((fluid_sum(&kernel, 1, [i, 0, 0]) + w1) / s - 1.0).abs());
            for j in 0..layers {
                let d2 = distance(j);
                let w2 = f.density(d2);
                let edge =
                    s * (1.0 - (1.0 - w1 / s) * (1.0 - w2 / s)) + f.edge_density_correction(d1, d2);
                worst = worst.max(((fluid_sum(&kernel, 2, [i, j, 0]) + edge) / s - 1.0).abs());
                for k in 0..layers {
                    let d3 = distance(k);
                    let w3 = f.density(d3);
                    let corner = s * (1.0 - (1.0 - w1 / s) * (1.0 - w2 / s) * (1.0 - w3 / s))
                        + f.edge_density_correction(d1, d2)
                        + f.edge_density_correction(d1, d3)
                        + f.edge_density_correction(d2, d3)
                        + f.corner_density_correction(d1, d2, d3);
                    let total = fluid_sum(&kernel, 3, [i, j, k]) + corner;
                    worst = worst.max((total / s - 1.0).abs());
                }
            }
        }
        worst
    }
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        for (name, e) in [
            ("poly6", worst(Poly6::new(re))),
            ("cubic spline", worst(CubicSpline::new(re))),
            ("Wendland C2", worst(WendlandC2::new(re))),
        ] {
            println!("{name}, r_e = {ratio}Δx, aligned lattice: worst |ρ/ρ0 − 1| {e:.1e}");
            assert!(e < 1e-12, "{name}, r_e = {ratio}Δx: {e:e}");
        }
    }
}

/// Σ ∇W(x_i − x_j) over the rest lattice of [`fluid_sum`] (its particle at `site` excluded):
/// the components along the lattice axes, the walls' normals for the first `walls`.
fn fluid_gradient<K: Kernel>(kernel: &K, walls: usize, site: [i64; 3]) -> [f64; 3] {
    let n = (kernel.support_radius_f64() / SPACING).ceil() as i64 + 1;
    let range = |axis: usize| {
        let lo = if axis < walls { 0 } else { site[axis] - n };
        lo..=site[axis] + n
    };
    let mut sum = [0.0; 3];
    for a in range(0) {
        for b in range(1) {
            for c in range(2) {
                let d = [site[0] - a, site[1] - b, site[2] - c].map(|k| k as f64 * SPACING);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if r > 0.0 {
                    for (s, x) in sum.iter_mut().zip(d) {
                        *s += kernel.derivative_f64(r) * x / r;
                    }
                }
            }
        }
    }
    sum
}

/// The pressure-gradient corrections complete the union of orthogonal walls: with the aligned
/// lattice, at every edge and corner site of the rest lattice within the support, the fluid's
/// Σ ∇W plus the walls' (−Σ G_k n_k, minus the edges' ∇O, plus the corner's) vanishes, as the
/// full lattice's does by symmetry — to the overlaps' finite differences (measured ≤ 8.1e-9 of
/// the one-wall G at d = 0; bound 1e-6) from the f64 functions, and from the f32 tables to
/// their interpolation (≤ 3.6e-9 at r_e = 2Δx, where the sites fall on the grids; 2.4e-4 at
/// 3Δx; bound 2e-3), spiky and poly6. Without the corrections the worst edge or corner site is
/// off by 14–46 % of G(0).
#[test]
fn gradient_corrections_complete_the_aligned_lattice_at_edges_and_corners() {
    fn worst<K: Kernel>(kernel: K) -> (f64, f64, f64) {
        let re = kernel.support_radius_f64();
        let method = WeightMethod::AlignedLattice;
        let f = WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, method).unwrap();
        let table =
            EdgeCorrections::build_with_gradient(&kernel, &kernel, SPACING, method).unwrap();
        assert!(table.has_gradient());
        let g0 = f.pressure_gradient(&kernel, 0.0);
        let layers = (0..)
            .take_while(|&i| (i as f64 + 0.5) * SPACING < re)
            .count() as i64;
        let distance = |i: i64| (i as f64 + 0.5) * SPACING;
        let (mut direct, mut tabulated, mut uncorrected) = (0.0f64, 0.0f64, 0.0f64);
        for walls in 1..=3usize {
            for i in 0..layers {
                for j in 0..if walls >= 2 { layers } else { 1 } {
                    for k in 0..if walls == 3 { layers } else { 1 } {
                        let site = [i, j, k];
                        let d = site.map(distance);
                        let fluid = fluid_gradient(&kernel, walls, site);
                        let mut plain = fluid;
                        for a in 0..walls {
                            plain[a] -= f.pressure_gradient(&kernel, d[a]);
                        }
                        let (mut exact, mut from_table) = (plain, plain);
                        for (a, b) in [(0, 1), (0, 2), (1, 2)] {
                            if b < walls {
                                exact[a] -= f.edge_gradient_correction(&kernel, d[a], d[b]);
                                exact[b] -= f.edge_gradient_correction(&kernel, d[b], d[a]);
                                let t = |x: f64, y: f64| {
                                    f64::from(table.edge_gradient(x as f32, y as f32))
                                };
                                from_table[a] -= t(d[a], d[b]);
                                from_table[b] -= t(d[b], d[a]);
                            }
                        }
                        if walls == 3 {
                            for (a, b, c) in [(0, 1, 2), (1, 0, 2), (2, 0, 1)] {
                                exact[a] += f.corner_gradient_correction(&kernel, d[a], d[b], d[c]);
                                from_table[a] += f64::from(table.corner_gradient(
                                    d[a] as f32,
                                    d[b] as f32,
                                    d[c] as f32,
                                ));
                            }
                        }
                        let norm = |v: [f64; 3]| v.iter().fold(0.0f64, |m, x| m.max(x.abs())) / g0;
                        direct = direct.max(norm(exact));
                        tabulated = tabulated.max(norm(from_table));
                        if walls >= 2 {
                            uncorrected = uncorrected.max(norm(plain));
                        }
                    }
                }
            }
        }
        (direct, tabulated, uncorrected)
    }
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        for (name, (direct, tabulated, uncorrected)) in [
            ("spiky", worst(Spiky::new(re))),
            ("poly6", worst(Poly6::new(re))),
        ] {
            println!(
                "{name}, r_e = {ratio}Δx, aligned lattice: net Σ ∇W / G(0): uncorrected \
                 {uncorrected:.1e}, corrected {direct:.1e} (tables {tabulated:.1e})"
            );
            assert!(direct < 1e-6, "{name} {ratio}: {direct:e}");
            assert!(tabulated < 2e-3, "{name} {ratio}: {tabulated:e}");
        }
    }
}

/// The gradient tables of every method interpolate their functions within the accuracy they
/// report, and the corrections point the right way (the overlap shrinks as the particle moves
/// off a wall: `∂O/∂d ≤ 0`).
#[test]
fn gradient_tables_interpolate_and_have_the_overlaps_sign() {
    let re = 2.0 * SPACING;
    for method in METHODS {
        let (poly6, spiky) = (Poly6::new(re), Spiky::new(re));
        let table = EdgeCorrections::build_with_gradient(&poly6, &spiky, SPACING, method).unwrap();
        let f = WallWeightFunctions::new(&poly6, &Viscosity::new(re), SPACING, method).unwrap();
        let accuracy = table.accuracy();
        println!(
            "{method}: edge gradient table error {:.2e}, corner {:.2e} of their peaks",
            accuracy.edge_gradient_max_relative, accuracy.corner_gradient_max_relative
        );
        assert!(accuracy.edge_gradient_max_relative < 2e-2, "{method}");
        assert!(accuracy.corner_gradient_max_relative < 5e-2, "{method}");
        assert!(
            !EdgeCorrections::build(&poly6, SPACING, method)
                .unwrap()
                .has_gradient()
        );
        for (a, b, c) in [
            (0.013, 0.0071, 0.002),
            (0.0, 0.02, 0.01),
            (0.01, 0.01, 0.01),
        ] {
            let direct = f.edge_gradient_correction(&spiky, f64::from(a), f64::from(b));
            assert!(direct <= 0.0, "{method}: {direct}");
            let t = f64::from(table.edge_gradient(a, b));
            assert!(
                (t - direct).abs() <= accuracy.edge_gradient_max_abs + 1e-6 * direct.abs(),
                "{method} ({a}, {b}): table {t} direct {direct}"
            );
            let corner =
                f.corner_gradient_correction(&spiky, f64::from(a), f64::from(b), f64::from(c));
            assert!(corner <= 0.0, "{method}: {corner}");
            let t = f64::from(table.corner_gradient(a, b, c));
            assert!(
                (t - corner).abs() <= accuracy.corner_gradient_max_abs + 1e-6 * corner.abs(),
                "{method} ({a}, {b}, {c}): table {t} direct {corner}"
            );
        }
        assert_eq!(table.edge_gradient(re as f32, 0.01), 0.0);
        assert_eq!(table.corner_gradient(0.01, re as f32, 0.01), 0.0);
        assert!(table.edge_gradient(f32::NAN, 0.01).is_nan());
    }
}

/// The lattice overlap behind two walls is the virtual lattice's sum there averaged over its
/// offset along the edge: against an explicit lattice at 64 offsets.
#[test]
fn lattice_edge_overlap_is_the_offset_average() {
    let re = 2.0 * SPACING;
    let kernel = Poly6::new(re);
    let functions =
        WallWeightFunctions::new(&kernel, &Viscosity::new(re), SPACING, WeightMethod::Lattice)
            .unwrap();
    let s = functions.interior_density_sum();
    let mut worst = 0.0f64;
    for (d1, d2) in [(0.5, 0.5), (0.2, 0.9), (0.0, 0.0), (1.2, 0.4), (0.05, 1.4)] {
        let (d1, d2) = (d1 * SPACING, d2 * SPACING);
        let offsets = 64;
        let mut overlap = 0.0;
        for o in 0..offsets {
            let shift = SPACING * o as f64 / offsets as f64;
            for a in 0..3 {
                for b in 0..3 {
                    for c in -3..=3 {
                        let x = [
                            d1 + (a as f64 + 0.5) * SPACING,
                            d2 + (b as f64 + 0.5) * SPACING,
                            c as f64 * SPACING + shift,
                        ];
                        overlap +=
                            kernel.value_f64((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt());
                    }
                }
            }
        }
        overlap /= offsets as f64;
        let expected = functions.density(d1) * functions.density(d2) / s - overlap;
        let got = functions.edge_density_correction(d1, d2);
        worst = worst.max((got - expected).abs() / s);
    }
    println!("lattice edge overlap against 64 offsets: {worst:.2e} of S");
    assert!(worst < 1e-6, "{worst:.2e}");
}

/// The continuous method: the overlaps are `S ∫ W dV` over the quarter-space and the octant
/// behind the surfaces (offset δ), against midpoint sums on grids aligned with their faces.
#[test]
fn continuous_overlaps_are_the_integrals() {
    let re = 2.0 * SPACING;
    let kernel = Poly6::new(re);
    let functions = WallWeightFunctions::new(
        &kernel,
        &Viscosity::new(re),
        SPACING,
        WeightMethod::Continuous,
    )
    .unwrap();
    let s = functions.interior_density_sum();
    let delta = functions.continuous_wall_offset();
    let cells = 160;
    let h = re / cells as f64;
    // S ∫ W over {a > lo[0], b > lo[1], c > lo[2]} (None: the whole line).
    let integral = |lo: [Option<f64>; 3]| {
        let start = |l: Option<f64>| l.unwrap_or(-re);
        let mut sum = 0.0;
        let steps = |l: Option<f64>| ((re - start(l)) / h).ceil() as usize;
        for ia in 0..steps(lo[0]) {
            let a = start(lo[0]) + (ia as f64 + 0.5) * h;
            for ib in 0..steps(lo[1]) {
                let b = start(lo[1]) + (ib as f64 + 0.5) * h;
                if a * a + b * b >= re * re {
                    continue;
                }
                for ic in 0..steps(lo[2]) {
                    let c = start(lo[2]) + (ic as f64 + 0.5) * h;
                    sum += kernel.value_f64((a * a + b * b + c * c).sqrt());
                }
            }
        }
        sum * h * h * h * s
    };
    let mut worst = 0.0f64;
    for (d1, d2, d3) in [
        (0.5, 0.5, 0.5),
        (0.2, 0.9, 0.1),
        (0.0, 0.0, 0.0),
        (1.2, 0.4, 0.3),
    ] {
        let d = [d1 * SPACING, d2 * SPACING, d3 * SPACING];
        let w = d.map(|d| functions.density(d));
        let edge = w[0] * w[1] / s - integral([Some(d[0] + delta), Some(d[1] + delta), None]);
        let corner = integral([Some(d[0] + delta), Some(d[1] + delta), Some(d[2] + delta)])
            - w[0] * w[1] * w[2] / (s * s);
        let (got_edge, got_corner) = (
            functions.edge_density_correction(d[0], d[1]),
            functions.corner_density_correction(d[0], d[1], d[2]),
        );
        println!(
            "continuous {d:?}: edge {got_edge:.5e} (midpoint {edge:.5e}), corner \
             {got_corner:.5e} (midpoint {corner:.5e})"
        );
        worst = worst
            .max((got_edge - edge).abs() / s)
            .max((got_corner - corner).abs() / s);
    }
    assert!(worst < 2e-5, "continuous overlaps off by {worst:.2e} of S");
}

/// The f32 tables: symmetric (to rounding: the interpolation's order of operations follows the
/// arguments'), equal to the f64 functions within the accuracy they report
/// (which is small), 0 at and beyond r_e, clamped below 0, NaN for NaN.
#[test]
fn edge_and_corner_tables_interpolate_the_functions() {
    let re = 2.0 * SPACING;
    for method in METHODS {
        let density = Poly6::new(re);
        let table = EdgeCorrections::build(&density, SPACING, method).unwrap();
        let functions =
            WallWeightFunctions::new(&density, &Viscosity::new(re), SPACING, method).unwrap();
        let accuracy = table.accuracy();
        println!(
            "{method}: edge table error {:.2e} of S, corner table {:.2e} of S",
            accuracy.edge_max_relative, accuracy.corner_max_relative
        );
        assert!(accuracy.edge_max_relative < 3e-5, "{method}");
        assert!(accuracy.corner_max_relative < 3e-4, "{method}");
        let s = functions.interior_density_sum();
        for (a, b, c) in [
            (0.013, 0.0071, 0.002),
            (0.0, 0.02, 0.01),
            (0.01, 0.01, 0.01),
            (0.031, 0.002, 0.0),
        ] {
            let t = f64::from(table.edge(a, b));
            let direct = functions.edge_density_correction(f64::from(a), f64::from(b));
            assert!(
                (t - direct).abs() <= accuracy.edge_max_abs + 1e-6 * s,
                "{method} ({a}, {b}): table {t} direct {direct}"
            );
            let close = |x: f32, y: f32| (x - y).abs() <= 1e-6 * x.abs().max(y.abs()) + 1e-3;
            assert!(close(table.edge(a, b), table.edge(b, a)));
            let t = f64::from(table.corner(a, b, c));
            let direct =
                functions.corner_density_correction(f64::from(a), f64::from(b), f64::from(c));
            assert!(
                (t - direct).abs() <= 3e-4 * s,
                "{method} ({a}, {b}, {c}): corner table {t} direct {direct}"
            );
            assert!(close(table.corner(a, b, c), table.corner(c, a, b)));
        }
        let re32 = re as f32;
        assert_eq!(table.edge(re32, 0.01), 0.0);
        assert_eq!(table.edge(0.01, 1.0), 0.0);
        assert_eq!(table.corner(0.01, 0.0, re32), 0.0);
        assert_eq!(table.edge(-0.01, 0.01), table.edge(0.0, 0.01));
        assert_eq!(table.corner(-0.01, 0.01, 0.0), table.corner(0.0, 0.01, 0.0));
        assert!(table.edge(f32::NAN, 0.01).is_nan());
        assert!(table.corner(0.0, f32::NAN, 0.01).is_nan());
        // Continuous where they meet 0: just inside r_e they are (nearly) 0.
        let edge = table.edge(re32 * 0.9999, 0.0);
        let corner = table.corner(re32 * 0.9999, 0.0, 0.0);
        assert!(f64::from(edge).abs() < 1e-4 * s, "{method}: {edge}");
        assert!(f64::from(corner).abs() < 1e-4 * s, "{method}: {corner}");
    }
}
