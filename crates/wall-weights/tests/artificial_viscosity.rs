//! The wall's artificial viscosity with Monaghan's approach switch
//! (`Σ_k ∇W(x_ik) (v̂·x_ik)/(|x_ik|² + ε)` over the virtual particles with `v̂·x_ik < 0`):
//! against a brute-force sum over an explicit virtual lattice averaged over lateral offsets,
//! its symmetries and limits, and the f32 table. Run with `--nocapture` for the numbers.

use sph_kernels::{Kernel, Poly6, Spiky};
use wall_weights::{ArtificialViscosityTable, WallWeightFunctions, WeightMethod};

const SPACING: f64 = 0.02;

/// The switched sum over an explicit virtual lattice (surface at height 0, layers at depths
/// `(n + ½)Δx`, `n` = +z) for particle `i` at `(0, 0, distance)` moving along
/// `(sin θ, 0, cos θ)`, the lattice shifted sideways by `offset`; returns its (z, x) parts.
fn brute<K: Kernel>(
    kernel: &K,
    softening: f64,
    distance: f64,
    cos: f64,
    offset: [f64; 2],
) -> (f64, f64) {
    let re = kernel.support_radius_f64();
    let sin = (1.0 - cos * cos).sqrt();
    let n = (re / SPACING).ceil() as i64 + 1;
    let (mut normal, mut tangential) = (0.0, 0.0);
    for layer in 0..=n {
        let zk = -(layer as f64 + 0.5) * SPACING;
        for a in -n..=n {
            for b in -n..=n {
                let x = [
                    -(a as f64 * SPACING + offset[0]),
                    -(b as f64 * SPACING + offset[1]),
                    distance - zk,
                ];
                let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                let approach = sin * x[0] + cos * x[2];
                if r == 0.0 || r >= re || approach >= 0.0 {
                    continue;
                }
                let scale = kernel.derivative_f64(r) / r * approach / (r * r + softening);
                normal += scale * x[2];
                tangential += scale * x[0];
            }
        }
    }
    (normal, tangential)
}

#[test]
fn lattice_values_are_the_offset_average_of_the_brute_force_lattice() {
    let offsets = 32;
    let mut worst = 0.0f64;
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        let spiky = Spiky::new(re);
        let poly6 = Poly6::new(re);
        let softening = 0.01 * (0.5 * re) * (0.5 * re);
        let functions =
            WallWeightFunctions::new(&poly6, &poly6, SPACING, WeightMethod::Lattice).unwrap();
        let peak = functions
            .artificial_viscosity(&spiky, softening, 0.0, -1.0)
            .0;
        assert!(
            peak > 0.0,
            "an approach straight at the wall is braked: {peak}"
        );
        for k in 0..8 {
            let d = re * k as f64 / 8.0;
            for cos in [-1.0, -0.7, -0.3, 0.0, 0.4, 0.9, 1.0] {
                let (mut n, mut t) = (0.0, 0.0);
                for a in 0..offsets {
                    for b in 0..offsets {
                        let o = |i: usize| (i as f64 + 0.5) / offsets as f64 * SPACING;
                        let (bn, bt) = brute(&spiky, softening, d, cos, [o(a), o(b)]);
                        n += bn / (offsets * offsets) as f64;
                        t += bt / (offsets * offsets) as f64;
                    }
                }
                let (fn_, ft) = functions.artificial_viscosity(&spiky, softening, d, cos);
                let err = (n - fn_).abs().max((t - ft).abs()) / peak;
                worst = worst.max(err);
                assert!(
                    err < 2e-3,
                    "r_e = {ratio}Δx, d = {d}, cos θ = {cos}: brute ({n}, {t}) vs ({fn_}, {ft})"
                );
            }
        }
    }
    println!("artificial viscosity vs offset-averaged lattice: worst {worst:.2e} of the peak");
}

/// The switch splits the virtual particles between `v̂` and `−v̂` (each is approached by exactly
/// one of them) and the pair factor `v̂ · x` changes sign with `v̂`, so `A(v̂) − A(−v̂)` is the
/// unswitched sum `M v̂`, linear in `v̂` (`M` the symmetric tensor `Σ ∇W ⊗ x/(r² + ε)`): with
/// `v̂ = c n + s t`, `A_n(c) − A_n(−c) = M_nn c` and `A_t(c) + A_t(−c) = M_tt s` for constants
/// `M_nn`, `M_tt`. Checked for both methods.
#[test]
fn opposite_directions_add_up_to_the_unswitched_linear_sum() {
    for method in [WeightMethod::Lattice, WeightMethod::Continuous] {
        for ratio in [2.0, 3.0] {
            let re = ratio * SPACING;
            let (poly6, spiky) = (Poly6::new(re), Spiky::new(re));
            let softening = 0.01 * (0.5 * re) * (0.5 * re);
            let f = WallWeightFunctions::new(&poly6, &poly6, SPACING, method).unwrap();
            let a = |d: f64, c: f64| f.artificial_viscosity(&spiky, softening, d, c);
            for k in 0..6 {
                let d = re * k as f64 / 8.0;
                let peak = a(d, -1.0).0;
                assert!(peak > 0.0, "{method} d = {d}: {peak}");
                let m_nn = a(d, 1.0).0 - a(d, -1.0).0;
                let m_tt = 2.0 * a(d, 0.0).1;
                for c in [-0.9f64, -0.6, -0.2, 0.3, 0.7] {
                    let s = (1.0 - c * c).sqrt();
                    let (forward, backward) = (a(d, c), a(d, -c));
                    let normal = forward.0 - backward.0;
                    let tangential = forward.1 + backward.1;
                    assert!(
                        (normal - m_nn * c).abs() < 1e-9 * peak
                            && (tangential - m_tt * s).abs() < 1e-9 * peak,
                        "{method} r_e = {ratio}Δx, d = {d}, c = {c}: ({normal}, {tangential}) vs \
                         ({}, {})",
                        m_nn * c,
                        m_tt * s
                    );
                }
                // Braking straight in and nothing straight out; lift and drag when sliding.
                assert_eq!(a(d, 1.0), (0.0, 0.0));
                assert_eq!(a(d, -1.0).1, 0.0);
                let sliding = a(d, 0.0);
                assert!(
                    sliding.0 > 0.0 && sliding.1 < 0.0,
                    "{method} d = {d}: {sliding:?}"
                );
            }
        }
    }
}

/// The continuum is the lattice's layer sum made continuous: at `r_e = 4Δx` (eight layers) the
/// two agree to within 10 % of the peak (measured 7.4 %: the pair factor's `1/(r² + ε)` peaks
/// sharply next to the particle, where a sum over layers is a coarse rule), and both vanish
/// beyond the support.
#[test]
fn continuous_values_approach_the_lattice_and_vanish_beyond_the_support() {
    let re = 4.0 * SPACING;
    let (poly6, spiky) = (Poly6::new(re), Spiky::new(re));
    let softening = 0.01 * (0.5 * re) * (0.5 * re);
    let lattice = WallWeightFunctions::new(&poly6, &poly6, SPACING, WeightMethod::Lattice).unwrap();
    let continuous =
        WallWeightFunctions::new(&poly6, &poly6, SPACING, WeightMethod::Continuous).unwrap();
    let peak = lattice.artificial_viscosity(&spiky, softening, 0.0, -1.0).0;
    let mut worst = 0.0f64;
    for k in 0..12 {
        let d = re * k as f64 / 12.0;
        for c in [-1.0, -0.5, 0.0, 0.5] {
            let l = lattice.artificial_viscosity(&spiky, softening, d, c);
            let m = continuous.artificial_viscosity(&spiky, softening, d, c);
            worst = worst.max((l.0 - m.0).abs().max((l.1 - m.1).abs()) / peak);
        }
    }
    println!("continuous vs lattice at r_e = 4Δx: worst {worst:.3} of the peak");
    assert!(worst < 0.1, "{worst}");
    for f in [&lattice, &continuous] {
        assert_eq!(
            f.artificial_viscosity(&spiky, softening, re, -1.0),
            (0.0, 0.0)
        );
        // d < 0 clamps to 0.
        assert_eq!(
            f.artificial_viscosity(&spiky, softening, -0.01, -0.5),
            f.artificial_viscosity(&spiky, softening, 0.0, -0.5)
        );
    }
}

/// The f32 table reproduces the functions (reported accuracy, and probes off the grid), stores
/// the tangential part per unit of wall-parallel speed, and clamps like the other weights.
#[test]
fn table_interpolates_the_functions() {
    for ratio in [2.0, 3.0] {
        let re = ratio * SPACING;
        let (poly6, spiky) = (Poly6::new(re), Spiky::new(re));
        let softening = 0.01 * (0.5 * re) * (0.5 * re);
        let table = ArtificialViscosityTable::build(&poly6, &spiky, SPACING, softening).unwrap();
        println!("r_e = {ratio}Δx: table accuracy {:.2e}", table.accuracy());
        assert!(table.accuracy() < 5e-3, "{}", table.accuracy());
        let f = WallWeightFunctions::new(&poly6, &poly6, SPACING, WeightMethod::Lattice).unwrap();
        let peak = f.artificial_viscosity(&spiky, softening, 0.0, -1.0).0;
        for (d, c) in [(0.013, -0.37), (0.005, 0.21), (0.021, -0.88), (0.0, 0.0)] {
            let (n, t) = f.artificial_viscosity(&spiky, softening, d, c);
            let (tn, tt) = table.lookup(d as f32, c as f32);
            let s = (1.0 - c * c).sqrt();
            assert!((f64::from(tn) - n).abs() < 5e-3 * peak, "({d}, {c}) normal");
            assert!(
                (f64::from(tt) * s - t).abs() < 5e-3 * peak,
                "({d}, {c}) tangential"
            );
        }
        assert_eq!(table.lookup(re as f32, -1.0), (0.0, 0.0));
        assert_eq!(table.lookup(f32::NAN, -1.0), (0.0, 0.0));
        assert_eq!(table.lookup(-1.0, -0.5), table.lookup(0.0, -0.5));
        assert_eq!(table.lookup(0.01, -3.0), table.lookup(0.01, -1.0));
        assert!(table.memory_bytes() > 0);
    }
    let re = 2.0 * SPACING;
    let mismatched =
        ArtificialViscosityTable::build(&Poly6::new(re), &Spiky::new(1.5 * re), SPACING, 0.0);
    assert!(mismatched.is_err());
}
