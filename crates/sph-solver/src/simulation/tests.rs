//! The step's contracts: non-finite values named, phase times, thread independence, restored
//! state, list reuse.

use super::*;
use crate::scene::{FluidBlock, Wall};

/// A block of fluid from the origin to `block_max` at Δx = 2 cm in a 0.6 × 0.4 × 0.1 m tank,
/// stepped by `method`: a small dam break.
fn dam_break(block_max: [f32; 3], method: SolverMethod) -> Scene {
    let mut scene = Scene::default();
    scene.fluid.spacing = 0.02;
    scene.solver.method = method;
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], block_max));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [0.6, 0.4, 0.1], true));
    scene
}

/// A non-finite value stops the step before it changes the state, naming the step, the
/// first such particle and what was not finite; finite values whose check sum overflows
/// (the finite check's fast path) are not reported.
#[test]
fn a_non_finite_value_stops_the_step_naming_it() {
    for method in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
        let scene = dam_break([0.16, 0.16, 0.1], method);
        let mut sim = Simulation::new(&scene).expect("scene builds");
        sim.step().expect("stable step");
        // Finite, but the fast check's sum of the components overflows to +∞.
        let k = sim.particle_count() / 3;
        let (x_k, v_k) = (sim.positions[k], sim.velocities[k]);
        sim.positions[k].x = f32::MAX;
        sim.velocities[k].x = f32::MAX;
        assert!(sim.finite_extremes().is_ok(), "{method:?}");
        (sim.positions[k], sim.velocities[k]) = (x_k, v_k);
        // Two NaN velocities: the step stops before it moves anything.
        let (first, second) = (sim.particle_count() / 2, sim.particle_count() - 1);
        sim.velocities[second].y = f32::NAN;
        sim.velocities[first].z = f32::NAN;
        let steps = sim.step_count();
        let before = sim.positions.clone();
        let err = sim.step().expect_err("a NaN velocity stops the step");
        match &err {
            SolverError::NonFinite {
                step,
                particle,
                cause,
            } => {
                assert_eq!(*step, steps, "{method:?}");
                // The NaN velocities reach their neighbours' accelerations in the force
                // pass: the first particle with any non-finite value is named.
                let expected = (0..sim.particle_count())
                    .find(|&i| {
                        !(sim.positions[i].is_finite()
                            && sim.velocities[i].is_finite()
                            && sim.accelerations[i].is_finite()
                            && sim.densities[i].is_finite())
                    })
                    .expect("a non-finite value");
                assert!(expected <= first, "{method:?}");
                assert_eq!(*particle, expected, "{method:?}: {err}");
                assert!(
                    cause.starts_with("acceleration") || cause.starts_with("velocity"),
                    "{method:?}: {err}"
                );
            }
            other => panic!("{method:?}: {other}"),
        }
        assert_eq!(sim.step_count(), steps, "{method:?}: no step counted");
        assert_eq!(sim.positions, before, "{method:?}: positions untouched");
    }
}

/// The phase times count every step of both solvers, cover the steps' wall time (the
/// phases are consecutive laps of one clock, so their sum is at most the time the steps
/// took), charge every phase of a walled dam break, and start again from zero on reset.
#[test]
fn phase_times_cover_the_steps() {
    for method in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
        let scene = dam_break([0.16, 0.16, 0.1], method);
        let mut sim = Simulation::new(&scene).expect("scene builds");
        assert_eq!(*sim.phase_times(), PhaseTimes::default());
        let started = std::time::Instant::now();
        for _ in 0..8 {
            sim.step().expect("stable step");
        }
        let elapsed = started.elapsed();
        let t = *sim.phase_times();
        assert_eq!(t.steps, 8, "{method:?}");
        assert!(
            t.list_builds >= 1 && t.list_builds <= 8,
            "{method:?}: {t:?}"
        );
        assert!(t.total() <= elapsed, "{method:?}: {t:?} in {elapsed:?}");
        for (name, phase) in [
            ("lists", t.neighbor_lists),
            ("boundary", t.boundary),
            ("density", t.density),
            ("pressure", t.pressure),
            ("forces", t.forces),
            ("integrate", t.integrate),
        ] {
            assert!(
                phase > std::time::Duration::ZERO,
                "{method:?}: {name} {t:?}"
            );
        }
        sim.reset_phase_times();
        assert_eq!(*sim.phase_times(), PhaseTimes::default());
        sim.step().expect("stable step");
        assert_eq!(sim.phase_times().steps, 1);
    }
}

/// A run's state does not depend on the number of threads: the passes write each
/// particle's own values, the wall scatters run in particle order, the reductions that steer
/// the run are maxima or ordered sums. Checked bit for bit on pools of 1, 2 and 3 threads
/// for both solvers and both boundary models (a step called inside `ThreadPool::install`
/// runs on that pool).
#[test]
fn results_do_not_depend_on_the_thread_count() {
    for method in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
        for boundary in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
            let mut scene = dam_break([0.16, 0.16, 0.1], method);
            scene.boundary.method = boundary;
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("a thread pool");
                pool.install(|| {
                    assert_eq!(rayon::current_num_threads(), threads);
                    let mut sim = Simulation::new(&scene).expect("scene builds");
                    for _ in 0..12 {
                        sim.step().expect("stable step");
                    }
                    let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
                        v.iter()
                            .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
                            .collect()
                    };
                    (
                        bits(sim.positions()),
                        bits(sim.velocities()),
                        sim.particle_ids().to_vec(),
                        sim.time().to_bits(),
                    )
                })
            };
            let one = run(1);
            for threads in [2, 3] {
                assert!(
                    run(threads) == one,
                    "{method:?}, {boundary:?}: {threads} threads differ from 1"
                );
            }
        }
    }
}

/// The lists' displacement bound is reset by what moves particles outside the steps: after
/// `restore_state` (here with the particles in reverse order and shifted by 1.5 skins, so
/// the old lists are wrong in both index and distance) the next list update rebuilds them,
/// and they hold every pair within r_e again.
#[test]
fn restored_state_rebuilds_the_lists() {
    let scene = dam_break([0.16, 0.16, 0.1], SolverMethod::Wcsph);
    let mut sim = Simulation::new(&scene).expect("scene builds");
    for _ in 0..5 {
        sim.step().expect("stable step");
    }
    let skin = sim.grid.cell_size() - sim.params.support_radius;
    let shift = Vec3::new(1.5 * skin, 0.0, 0.0);
    let positions: Vec<Vec3> = sim.positions.iter().rev().map(|x| *x + shift).collect();
    let velocities: Vec<Vec3> = sim.velocities.iter().rev().copied().collect();
    sim.restore_state(sim.time(), &positions, &velocities)
        .expect("valid state");
    assert_eq!(sim.moved_since_lists, f32::INFINITY);
    sim.update_neighbor_lists().expect("lists update");
    assert_eq!(sim.moved_since_lists, 0.0, "rebuilt");
    let support = sim.params.support_radius;
    let x = &sim.positions;
    for i in 0..x.len() {
        let row = sim.lists.neighbors(i);
        for j in 0..x.len() {
            if x[i].distance_squared(x[j]) < support * support {
                assert!(row.contains(j as u32), "pair ({i}, {j}) is missing");
            }
        }
    }
    sim.step().expect("stable step after the restore");
}

/// The lists' bound is on relative motion: a block coasting at 1.5 m/s (no gravity) keeps
/// the lists of its first step while it moves several skins (the largest displacement
/// alone would rebuild them every few steps), and every pair within r_e stays in them
/// (brute force). As it goes on into the tank's wall the walls' candidates follow it
/// (refreshed on the absolute displacement, also between list builds): each step's wall
/// density terms equal a full lookup's, bit for bit.
#[test]
fn a_coasting_block_keeps_its_lists_and_its_wall_terms() {
    let mut scene = Scene::default();
    scene.fluid.spacing = 0.02;
    scene.fluid.gravity = [0.0; 3];
    let mut block = FluidBlock::new([0.7, 0.1, 0.1], [0.9, 0.3, 0.3]);
    block.velocity = [1.5, 0.0, 0.0];
    scene.fluid_blocks.push(block);
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [1.0, 0.4, 0.4], true));
    let mut sim = Simulation::new(&scene).expect("scene builds");
    // Never stepped: its wall weights hold no candidates and look at every particle.
    let mut full_lookup = Simulation::new(&scene).expect("scene builds");
    let support = sim.params.support_radius;
    let skin = sim.grid.cell_size() - support;
    let n = sim.particle_count();
    sim.step().expect("stable step");
    let start = sim.positions.clone();
    let mut travelled = 0.0f32;
    let (mut rebuilt, mut coasting_rebuilds, mut refreshed_alone, mut wall_steps) = (0, 0, 0, 0);
    while wall_steps < 30 {
        sim.step().expect("stable step");
        sim.update_neighbor_lists().expect("lists update");
        let x = &sim.positions;
        if sim.moved_since_lists == 0.0 {
            rebuilt += 1;
        } else if sim.moved_since_candidates == 0.0 {
            refreshed_alone += 1;
        }
        if rebuilt == 0 {
            travelled = x
                .iter()
                .zip(&start)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f32::max);
        }
        if travelled < 6.0 * skin {
            coasting_rebuilds = rebuilt;
        }
        for i in 0..n {
            let row = sim.lists.neighbors(i);
            for j in 0..n {
                if x[i].distance_squared(x[j]) < support * support {
                    assert!(row.contains(j as u32), "pair ({i}, {j}) is missing");
                }
            }
        }
        let wall_terms = |boundary: &mut dyn Boundary| {
            boundary.update(x);
            let mut terms = vec![0.0; n];
            boundary.add_density(x, &mut terms);
            terms
        };
        let want = wall_terms(&mut *full_lookup.boundary);
        assert!(wall_terms(&mut *sim.boundary) == want, "wall terms differ");
        wall_steps += usize::from(want.iter().any(|&t| t > 0.0));
    }
    assert!(travelled >= 6.0 * skin, "coasted {travelled} m");
    assert_eq!(coasting_rebuilds, 0, "rebuilt while coasting {travelled} m");
    assert!(
        refreshed_alone > 0,
        "the candidates were refreshed between builds"
    );
}

/// The Verlet lists' contract, over a dam break's first 120 steps: after each step's list
/// update, every pair now closer than r_e (brute force over all pairs) is in the lists, and
/// the lists are reused for most steps (the point of the skin); at the end the densities
/// equal the brute-force sum Σ_j m W_poly6 plus the wall term, to f32 rounding.
#[test]
fn verlet_lists_hold_every_pair_within_the_support() {
    let scene = dam_break([0.2, 0.3, 0.1], SolverMethod::Wcsph);
    let mut sim = Simulation::new(&scene).expect("scene builds");
    let support = sim.params.support_radius;
    let n = sim.particle_count();
    let (mut rebuilt, steps) = (0, 120);
    for _ in 0..steps {
        sim.step().expect("stable step");
        sim.update_neighbor_lists().expect("lists update");
        let x = &sim.positions;
        // Just rebuilt (and reordered).
        if sim.moved_since_lists == 0.0 {
            rebuilt += 1;
        }
        for i in 0..n {
            let row = sim.lists.neighbors(i);
            for j in 0..n {
                if x[i].distance_squared(x[j]) < support * support {
                    assert!(row.contains(j as u32), "pair ({i}, {j}) is missing");
                }
            }
        }
    }
    assert!(
        rebuilt < steps / 2,
        "rebuilt {rebuilt} times in {steps} steps"
    );
    assert!(
        rebuilt > 0,
        "the column moves more than the skin: lists are rebuilt"
    );

    sim.boundary.update(&sim.positions);
    sim.compute_densities();
    sim.boundary.add_density(&sim.positions, &mut sim.densities);
    let mut wall_terms = vec![0.0; n];
    sim.boundary.add_density(&sim.positions, &mut wall_terms);
    let x = &sim.positions;
    for i in 0..n {
        let fluid: f32 = (0..n)
            .map(|j| {
                sim.density_kernel
                    .value_from_squared(x[i].distance_squared(x[j]))
            })
            .sum();
        let want = sim.params.mass * fluid + wall_terms[i];
        let got = sim.densities[i];
        assert!(
            (got - want).abs() <= 1e-4 * want,
            "particle {i}: density {got} from the lists, {want} by brute force"
        );
    }
}
