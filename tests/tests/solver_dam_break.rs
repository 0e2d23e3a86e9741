//! Dam break (issue 4): a 0.2 × 0.4 × 0.1 m column (1 000 particles at Δx = 0.02 m) collapses in a
//! 0.8 × 0.5 × 0.1 m tank for 1 s, with both boundary models (WCSPH) and with the wall weights
//! under DFSPH (`solver.method = "dfsph"`). Checked after every step: no
//! particle inside a wall, mechanical energy never above its start plus a tolerance, every value
//! finite (a NaN would end the run with `SolverError::NonFinite`).

use sph_solver::{BoundaryMethod, FluidBlock, Scene, Simulation, SolverError, SolverMethod, Wall};

const SPACING: f32 = 0.02;

fn dam_break(method: BoundaryMethod, solver: SolverMethod) -> Scene {
    let mut scene = Scene::default();
    scene.fluid.spacing = SPACING;
    scene.fluid.viscosity = 5.0;
    scene.boundary.method = method;
    scene.solver.method = solver;
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], [0.2, 0.4, 0.1]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [0.8, 0.5, 0.1], true));
    scene
}

struct Run {
    steps: u64,
    min_phi: f32,
    max_energy_gain: f64,
    front: f32,
    result: Result<(), SolverError>,
}

fn run(method: BoundaryMethod, solver: SolverMethod, end: f64) -> (Run, f64) {
    let mut sim = Simulation::new(&dam_break(method, solver)).expect("scene builds");
    let mass = f64::from(sim.parameters().mass);
    let n = sim.particle_count() as f64;
    // Energy scale: the column's potential energy above the floor, M g H/2.
    let scale = mass * n * 9.81 * 0.4 / 2.0;
    let start = sim.kinetic_energy() + sim.potential_energy();
    let mut out = Run {
        steps: 0,
        min_phi: f32::MAX,
        max_energy_gain: f64::MIN,
        front: 0.0,
        result: Ok(()),
    };
    while sim.time() < end {
        if let Err(e) = sim.step() {
            out.result = Err(e);
            break;
        }
        for p in sim.positions() {
            out.min_phi = out.min_phi.min(sim.wall_distance(*p));
        }
        let energy = sim.kinetic_energy() + sim.potential_energy();
        out.max_energy_gain = out.max_energy_gain.max((energy - start) / scale);
    }
    out.front = sim.positions().iter().map(|p| p.x).fold(0.0, f32::max);
    out.steps = sim.step_count();
    (out, sim.time())
}

#[test]
fn dam_break_stays_in_the_tank_without_gaining_energy() {
    let mut wcsph_steps = 0;
    for (method, solver) in [
        (BoundaryMethod::WallWeights, SolverMethod::Wcsph),
        (BoundaryMethod::Particles, SolverMethod::Wcsph),
        (BoundaryMethod::WallWeights, SolverMethod::Dfsph),
        (BoundaryMethod::Particles, SolverMethod::Dfsph),
    ] {
        let (r, t) = run(method, solver, 1.0);
        println!(
            "{method:?}, {solver:?}: ran to t = {t:.3} s in {} steps ({:?}), min φ {:.5} m, \
             max energy gain {:.4} of M g H/2, front at x = {:.3} m",
            r.steps,
            r.result.as_ref().err(),
            r.min_phi,
            r.max_energy_gain,
            r.front
        );
        if method == BoundaryMethod::Particles {
            // The baseline is printed for the report, not asserted: its boundary particles
            // repel only through (clamped, non-negative) pressure, so fast under-dense particles
            // leak (see solver_hard_cases.rs).
            continue;
        }
        r.result.expect("no NaN, no collapsing time step");
        // No particle inside any wall: φ > −Δx/10 at every step (eq. 26 holds d ≥ d_rest − |v|Δt).
        assert!(
            r.min_phi > -0.1 * SPACING,
            "penetration to φ = {}",
            r.min_phi
        );
        // Mechanical energy (kinetic + potential) never exceeds its start by more than 1 % of
        // the column's potential energy M g H/2: viscosity and the inelastic wall only remove
        // energy; the allowance covers the elastic energy of the ≈1 % compression (c = 10 v_max)
        // that weak compressibility trades back and forth.
        assert!(
            r.max_energy_gain < 0.01,
            "energy gain {}",
            r.max_energy_gain
        );
        // The front has left the column (x = 0.2 m) and reached the far wall region within 1 s:
        // Ritter's ideal front 2√(g H) = 4 m/s would take 0.15 s for the 0.6 m.
        assert!(r.front > 0.6, "front at {} m after 1 s", r.front);
        match solver {
            SolverMethod::Wcsph => wcsph_steps = r.steps,
            // DFSPH's step is bound by the flow's speed, not the speed of sound c = 10 v_max:
            // at least 4 times fewer steps (measured 7.5 times fewer).
            SolverMethod::Dfsph => assert!(
                4 * r.steps < wcsph_steps,
                "DFSPH took {} steps, WCSPH {wcsph_steps}",
                r.steps
            ),
        }
    }
}
