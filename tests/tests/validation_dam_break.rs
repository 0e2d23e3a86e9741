//! The dam break against experiment at a CI-sized resolution (a/Δx = 8, a 4-particle-deep slab):
//! the surge front of both boundary models against Martin & Moyce 1952 (a = 2.25 in, n² = 2), the
//! ideal dry-bed (Ritter) bound and the spread between the experiments themselves. The scene and
//! the front measure are those of `cargo xtask validate` (the same source files, included by path).

#[allow(dead_code)]
#[path = "../../xtask/src/validate_data.rs"]
mod validate_data;
#[allow(dead_code)]
#[path = "../../xtask/src/validate_scenes.rs"]
mod validate_scenes;

use sph_solver::{BoundaryMethod, SolverMethod};
use validate_data::{Experiment, compare, experiments, interpolate};
use validate_scenes::{DamBreakCase, DamBreakRun, run_dam_break};

/// The resolution of the tests: 8 particles across the column (512 fluid particles).
const RESOLUTION: u32 = 8;

fn experiment(key: &str) -> Experiment {
    experiments()
        .expect("embedded validation CSVs parse")
        .into_iter()
        .find(|e| e.key == key)
        .expect("known key")
}

fn run(method: BoundaryMethod) -> DamBreakRun {
    run_dam_break(&DamBreakCase::martin_moyce(RESOLUTION, method)).expect("the dam break runs")
}

/// How far apart the experiments themselves are: the RMS of Koshizuka & Oka's front against
/// Martin & Moyce's (interpolated at K&O's times), in Z = z/a.
fn experimental_spread() -> f64 {
    let mm = experiment("mm-2.25in-front");
    let ko = experiment("ko-front");
    compare(&mm.points, &ko.points)
        .map(|c| c.rms)
        .expect("the series overlap")
}

/// Checks that hold for any sound solver: the front starts at Z = 1, advances, and never outruns
/// the ideal dry-bed dam break (Ritter 1892: front speed 2√(g H0) with H0 = 2a, i.e.
/// Z ≤ 1 + 2T in Martin & Moyce's units; one spacing of slack for the particle tip).
fn assert_physical(run: &DamBreakRun, resolution: u32, label: &str) {
    let dx_over_a = 1.0 / f64::from(resolution);
    let first = run.front[0];
    assert!(
        first[0] == 0.0 && (first[1] - 1.0).abs() < 1e-6,
        "{label}: initial front {first:?}"
    );
    for p in &run.front {
        assert!(
            p[1] <= 1.0 + 2.0 * p[0] + dx_over_a,
            "{label}: front Z = {:.3} at T = {:.3} outruns Ritter's ideal 1 + 2T",
            p[1],
            p[0]
        );
    }
    // By T = 3 every experiment has the front beyond Z = 3; a front stuck near the column is a
    // broken solver, not a coarse one.
    let z3 = interpolate(&run.front, 3.0).expect("run reaches T = 3");
    assert!(z3 > 3.0, "{label}: front Z = {z3:.3} at T = 3");
}

#[test]
fn dam_break_fronts_are_physical_for_both_models() {
    for method in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
        let r = run(method);
        assert_physical(&r, RESOLUTION, &format!("{method:?}"));
    }
}

/// The accuracy claim: at a/Δx = 8 the front should be no further from Martin & Moyce than the
/// experiments are from each other (K&O vs M&M), plus one particle spacing (the front is one
/// particle's position: Δx/a = 1/8 in Z).
///
/// Failed before artificial viscosity and the mirrored wall pressure (commit e0094b8: wall
/// weights RMS 0.385, bias +0.318 > bound 0.296); measured now: wall weights 0.207 (bias
/// −0.122; 0.211 / −0.126 on the rebuild schedule before the relative displacement; 0.229 /
/// −0.146 before the edge and corner corrections of the wall density: at this
/// coarse resolution the walls' artificial viscosity, α c h with h ∝ Δx, holds the front back;
/// 0.071 with free-slip walls before the corrections, which run ahead from a/Δx ≈ 10 on, see
/// VALIDATION.md), boundary particles 0.171 (0.159 with pressure mirroring, before the Adami
/// wall pressure).
#[test]
fn dam_break_front_is_within_the_experimental_spread() {
    let mm = experiment("mm-2.25in-front");
    let bound = experimental_spread() + 1.0 / f64::from(RESOLUTION);
    for method in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
        let r = run(method);
        let c = r.compare(&mm).expect("the run covers the experiment");
        eprintln!(
            "{method:?}: front RMS {:.3} (bias {:+.3}), bound {bound:.3}",
            c.rms, c.bias
        );
        assert_eq!(
            c.points,
            mm.points.len(),
            "every experimental point compared"
        );
        assert!(
            c.rms <= bound,
            "{method:?}: front RMS error {:.3} (bias {:+.3}) > bound {bound:.3}",
            c.rms,
            c.bias
        );
    }
}

#[test]
fn experimental_spread_is_a_meaningful_bound() {
    // The bound above rests on the two experiments agreeing to a fraction of the column width.
    let spread = experimental_spread();
    assert!(spread > 0.0 && spread < 0.5, "K&O vs M&M RMS {spread:.3}");
}

/// The residual column at the back wall drains: by τ = t√(g/a) = 2 Martin & Moyce measure
/// H = η/(2a) = 0.5; anything above 0.7 (their value at τ ≈ 1.5) means fluid is held up at the
/// back wall.
///
/// Failed with eq. 26 alone (commit e0094b8: wall weights H = 1.04 at τ = 2: particles climbed
/// the back wall); the mirrored wall pressure fixed it (H ≈ 0.54 at τ = 2 at a/Δx = 8).
#[test]
fn dam_break_residual_column_drains() {
    for method in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
        let r = run(method);
        let h = interpolate(&r.height, 2.0).expect("run reaches τ = 2");
        assert!(h < 0.7, "{method:?}: residual height H = {h:.3} at τ = 2");
    }
}

/// DFSPH with supports wider than the paper's 2Δx (`fluid.support_ratio`): its Jacobi solves
/// are relaxed by the rest lattice's spectral bound (`ResolvedParameters::
/// pressure_solve_relaxation`). Before (ω = 1 for every support): r_e = 3.5Δx stopped with a
/// NaN acceleration in the first step at a/Δx = 12, and r_e = 3Δx at a/Δx = 16 ran to the end
/// with the fluid blown apart (front RMS 5.26 against Martin & Moyce, 30 % compression).
/// Measured now: front RMS 0.327 / 0.183 (these wide kernels at this coarse resolution smooth
/// the collapse and hold the front back: biases −0.235 / −0.094), worst compression 2.9 % /
/// 2.4 %. Bounds: the physical front checks of `assert_physical` and at most 5 % compression
/// (the solves stop at a mean error of 0.1 %; the default 2Δx column reaches 2–8 %).
#[test]
fn dfsph_with_wide_supports_stays_physical() {
    for (resolution, support_ratio) in [(12, 3.5), (16, 3.0)] {
        let mut case = DamBreakCase::martin_moyce(resolution, BoundaryMethod::WallWeights);
        case.solver = SolverMethod::Dfsph;
        case.support_ratio = support_ratio;
        let label = format!("DFSPH, r_e = {support_ratio} Δx, a/Δx = {resolution}");
        let r = run_dam_break(&case).unwrap_or_else(|e| panic!("{label}: {e}"));
        let c = r
            .compare(&experiment("mm-2.25in-front"))
            .expect("the run covers the experiment");
        eprintln!(
            "{label}: front RMS {:.3} (bias {:+.3}), worst compression {:.4}",
            c.rms, c.bias, r.max_density_error
        );
        assert_physical(&r, resolution, &label);
        assert!(
            r.max_density_error < 0.05,
            "{label}: compression {:.4}",
            r.max_density_error
        );
    }
}
