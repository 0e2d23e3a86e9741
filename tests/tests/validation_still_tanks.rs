//! Still water stays still: the still-water tanks of `cargo xtask validate --only still-tanks`
//! (box, half sphere, mesh cup; `xtask/src/validate_still.rs`, included by path) at the CI
//! size Δx = 2 cm, for both boundary models under both solvers, against the goals after
//! 1 s: 99 % of the particles slower than 0.01 √(g H), all slower than 0.03 √(g H), the
//! near-wall density within 1 % of ρ0, and under WCSPH the per-particle pressure within 2 %
//! (RMS) of ρ0 g H about ρ0 g depth.
//!
//! The cases the solver does not meet yet are `#[ignore]`d with the numbers they failed with;
//! run them after a solver change with
//! `cargo test -p wallsph-tests --test validation_still_tanks -- --include-ignored`.

#[allow(dead_code)]
#[path = "../../xtask/src/validate_still.rs"]
mod validate_still;

use std::sync::OnceLock;

use sph_solver::{BoundaryMethod, SolverMethod};
use validate_still::{
    Container, MAX_SPEED_GOAL, P99_SPEED_GOAL, PRESSURE_RMS_GOAL, StillMeasures, StillTankCase,
    StillTankResult, WALL_DENSITY_GOAL, run_still_tank,
};

/// The cases in macro order; each is run once and shared by its tests.
static RUNS: [OnceLock<Result<StillTankResult, String>>; 12] = [const { OnceLock::new() }; 12];

/// The 1 s, Δx = 2 cm run of case `index`, reported once.
fn run(index: usize, case: StillTankCase) -> &'static StillTankResult {
    let label = case.label();
    let result = RUNS[index].get_or_init(|| {
        let r = run_still_tank(&case).map_err(|e| e.to_string())?;
        let m = r.at(1.0).ok_or("no measures at 1 s")?;
        eprintln!(
            "{label}: {} particles, H = {:.3} m, p99 speed / √(gH) {:.4}, max {:.4}, pressure \
             RMS {:.4}, wall density {:.4} (mean {:.4}), kinetic energy {:.2e} J, {:.1} s",
            r.particles,
            r.depth,
            m.p99_speed_ratio,
            m.max_speed_ratio,
            m.pressure_rms,
            m.wall_density_error,
            m.wall_density_mean_error,
            m.kinetic_energy,
            r.wall_seconds
        );
        Ok(r)
    });
    result
        .as_ref()
        .unwrap_or_else(|e| panic!("{label}: the run failed: {e}"))
}

fn measures(r: &StillTankResult) -> StillMeasures {
    *r.at(1.0).expect("run() checked the measures at 1 s")
}

/// Still after 1 s: 99 % of the particles slower than 0.01 √(g H), all slower than 0.03 √(g H).
fn assert_stays_still(index: usize, case: StillTankCase) {
    let m = measures(run(index, case));
    let mut failures = Vec::new();
    if !m.p99_speed_ok() {
        failures.push(format!(
            "99 % speed {:.4} √(gH) > {P99_SPEED_GOAL}",
            m.p99_speed_ratio
        ));
    }
    if !m.max_speed_ok() {
        failures.push(format!(
            "max speed {:.4} √(gH) > {MAX_SPEED_GOAL}",
            m.max_speed_ratio
        ));
    }
    assert!(
        failures.is_empty(),
        "{}: {}",
        case.label(),
        failures.join("; ")
    );
}

/// Hydrostatic pressure after 1 s (asked of WCSPH): the RMS over every particle of
/// (p − ρ0 g depth) / (ρ0 g H) at most 2 %.
fn assert_hydrostatic_pressure(index: usize, case: StillTankCase) {
    let m = measures(run(index, case));
    assert!(
        m.pressure_ok(),
        "{}: pressure RMS {:.4} ρ0gH > {PRESSURE_RMS_GOAL}",
        case.label(),
        m.pressure_rms
    );
}

/// Near-wall density after 1 s: every particle within r_e of a wall (and r_e below the
/// surface) within 1 % of ρ0.
fn assert_near_wall_density(index: usize, case: StillTankCase) {
    let m = measures(run(index, case));
    assert!(
        m.wall_density_ok(),
        "{}: near-wall density error {:.4} > {WALL_DENSITY_GOAL} (mean {:.4})",
        case.label(),
        m.wall_density_error,
        m.wall_density_mean_error
    );
}

/// The tests of one case (index into [`RUNS`], container, boundary model, solver), one per goal:
/// the speeds, the near-wall density and, where given (WCSPH), the pressure; each with its own
/// `#[ignore]` where today's solver misses the goal.
macro_rules! still_case {
    (
        $index:literal, $container:ident, $method:ident, $solver:ident,
        speeds: $(#[$still_attr:meta])* $still:ident,
        density: $(#[$density_attr:meta])* $density:ident
        $(, pressure: $(#[$pressure_attr:meta])* $pressure:ident)? $(,)?
    ) => {
        $(#[$still_attr])*
        #[test]
        fn $still() {
            assert_stays_still(
                $index,
                case(
                    Container::$container,
                    BoundaryMethod::$method,
                    SolverMethod::$solver,
                ),
            );
        }

        $(#[$density_attr])*
        #[test]
        fn $density() {
            assert_near_wall_density(
                $index,
                case(
                    Container::$container,
                    BoundaryMethod::$method,
                    SolverMethod::$solver,
                ),
            );
        }

        $(
            $(#[$pressure_attr])*
            #[test]
            fn $pressure() {
                assert_hydrostatic_pressure(
                    $index,
                    case(
                        Container::$container,
                        BoundaryMethod::$method,
                        SolverMethod::$solver,
                    ),
                );
            }
        )?
    };
}

/// The CI size: Δx = 2 cm, 1 s.
fn case(container: Container, method: BoundaryMethod, solver: SolverMethod) -> StillTankCase {
    StillTankCase::new(container, 0.02, method, solver)
}

// Measured with the defaults (continuity density with Shepard's re-initialisation, hydrostatic
// start; the walls' artificial viscosity off for wall weights, on for boundary particles).
// No case stays still yet: under WCSPH the 99 % speed is 0.012–0.026 √(gH) against 0.01 (the
// max within 0.03 for the spheres' and the cup's particles; 0.032–0.043 for the box and the
// cup's wall weights), under DFSPH 0.08–0.23. The motion is an instability of the three or four
// fluid layers next to vertical walls, the same under both boundary models. Met and asserted:
// the near-wall density under WCSPH everywhere and the WCSPH pressure RMS except the wall
// weights' box (0.027). DFSPH misses the near-wall density (1.4–3.0 %).
still_case!(
    0, Box, WallWeights, Wcsph,
    speeds: #[ignore = "fails: 99 % speed 0.0180 √(gH) > 0.01, max 0.0350 > 0.03"]
    box_wall_weights_wcsph_stays_still,
    density: box_wall_weights_wcsph_near_wall_density,
    pressure: #[ignore = "fails: pressure RMS 0.0268 ρ0gH > 0.02"]
    box_wall_weights_wcsph_pressure_is_hydrostatic,
);
still_case!(
    1, Box, Particles, Wcsph,
    speeds: #[ignore = "fails: 99 % speed 0.0225 √(gH) > 0.01, max 0.0322 > 0.03"]
    box_particles_wcsph_stays_still,
    density: box_particles_wcsph_near_wall_density,
    pressure: box_particles_wcsph_pressure_is_hydrostatic,
);
still_case!(
    2, Box, WallWeights, Dfsph,
    speeds: #[ignore = "fails: 99 % speed 0.0900 √(gH) > 0.01, max 0.1876 > 0.03"]
    box_wall_weights_dfsph_stays_still,
    density: #[ignore = "fails: near-wall |ρ/ρ0 − 1| up to 0.0195 > 0.01"]
    box_wall_weights_dfsph_near_wall_density,
);
still_case!(
    3, Box, Particles, Dfsph,
    speeds: #[ignore = "fails: 99 % speed 0.2126 √(gH) > 0.01, max 0.3156 > 0.03"]
    box_particles_dfsph_stays_still,
    density: #[ignore = "fails: near-wall |ρ/ρ0 − 1| up to 0.0202 > 0.01"]
    box_particles_dfsph_near_wall_density,
);
still_case!(
    4, HalfSphere, WallWeights, Wcsph,
    speeds: #[ignore = "fails: 99 % speed 0.0153 √(gH) > 0.01, max ok"]
    half_sphere_wall_weights_wcsph_stays_still,
    density: half_sphere_wall_weights_wcsph_near_wall_density,
    pressure: half_sphere_wall_weights_wcsph_pressure_is_hydrostatic,
);
still_case!(
    5, HalfSphere, Particles, Wcsph,
    speeds: #[ignore = "fails: 99 % speed 0.0124 √(gH) > 0.01, max ok"]
    half_sphere_particles_wcsph_stays_still,
    density: half_sphere_particles_wcsph_near_wall_density,
    pressure: half_sphere_particles_wcsph_pressure_is_hydrostatic,
);
still_case!(
    6, HalfSphere, WallWeights, Dfsph,
    speeds: #[ignore = "fails: 99 % speed 0.1085 √(gH) > 0.01, max 0.1385 > 0.03"]
    half_sphere_wall_weights_dfsph_stays_still,
    density: #[ignore = "fails: near-wall |ρ/ρ0 − 1| up to 0.0140 > 0.01"]
    half_sphere_wall_weights_dfsph_near_wall_density,
);
still_case!(
    7, HalfSphere, Particles, Dfsph,
    speeds: #[ignore = "fails: 99 % speed 0.2313 √(gH) > 0.01, max 0.4464 > 0.03"]
    half_sphere_particles_dfsph_stays_still,
    density: #[ignore = "fails: near-wall |ρ/ρ0 − 1| up to 0.0225 > 0.01"]
    half_sphere_particles_dfsph_near_wall_density,
);
still_case!(
    8, MeshCup, WallWeights, Wcsph,
    speeds: #[ignore = "fails: 99 % speed 0.0262 √(gH) > 0.01, max 0.0426 > 0.03"]
    mesh_cup_wall_weights_wcsph_stays_still,
    density: mesh_cup_wall_weights_wcsph_near_wall_density,
    pressure: mesh_cup_wall_weights_wcsph_pressure_is_hydrostatic,
);
still_case!(
    9, MeshCup, Particles, Wcsph,
    speeds: #[ignore = "fails: 99 % speed 0.0126 √(gH) > 0.01, max ok"]
    mesh_cup_particles_wcsph_stays_still,
    density: mesh_cup_particles_wcsph_near_wall_density,
    pressure: mesh_cup_particles_wcsph_pressure_is_hydrostatic,
);
still_case!(
    10, MeshCup, WallWeights, Dfsph,
    speeds: #[ignore = "fails: 99 % speed 0.0796 √(gH) > 0.01, max 0.1180 > 0.03"]
    mesh_cup_wall_weights_dfsph_stays_still,
    density: #[ignore = "fails: near-wall |ρ/ρ0 − 1| up to 0.0296 > 0.01"]
    mesh_cup_wall_weights_dfsph_near_wall_density,
);
still_case!(
    11, MeshCup, Particles, Dfsph,
    speeds: #[ignore = "fails: 99 % speed 0.2143 √(gH) > 0.01, max 0.2716 > 0.03"]
    mesh_cup_particles_dfsph_stays_still,
    density: #[ignore = "fails: near-wall |ρ/ρ0 − 1| up to 0.0230 > 0.01"]
    mesh_cup_particles_dfsph_near_wall_density,
);

/// The cup's OBJ is watertight (every edge in exactly two triangles, each direction once: a
/// consistent winding) and wound outward (positive signed volume, π r² h to the facets'
/// polygon area).
#[test]
fn the_cup_mesh_is_closed_and_outward() {
    let text = validate_still::cup_obj();
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[usize; 3]> = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let v: Vec<f64> = words.map(|w| w.parse().expect("a number")).collect();
                vertices.push([v[0], v[1], v[2]]);
            }
            Some("f") => {
                let f: Vec<usize> = words
                    .map(|w| w.parse::<usize>().expect("an index") - 1)
                    .collect();
                faces.push([f[0], f[1], f[2]]);
            }
            _ => {}
        }
    }
    let mut edges = std::collections::HashMap::new();
    let mut volume = 0.0;
    for f in &faces {
        for k in 0..3 {
            *edges.entry((f[k], f[(k + 1) % 3])).or_insert(0) += 1;
        }
        let [a, b, c] = f.map(|i| vertices[i]);
        // Signed volume of the tetrahedron (origin, a, b, c).
        volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))
            / 6.0;
    }
    for (&(i, j), &n) in &edges {
        assert_eq!(n, 1, "edge {i}-{j} appears {n} times in one direction");
        assert_eq!(edges.get(&(j, i)), Some(&1), "edge {i}-{j} has no twin");
    }
    let segments = 64.0f64;
    let polygon = 0.5 * segments * 0.12f64.powi(2) * (std::f64::consts::TAU / segments).sin();
    let expected = polygon * 0.3;
    assert!(
        (volume - expected).abs() < 1e-9,
        "signed volume {volume} m³, expected {expected} m³"
    );
}
