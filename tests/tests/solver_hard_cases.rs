//! Hard cases for walls (issue 4): a wall thinner than the support, a 30° concave V corner, a blob
//! hitting a wall at 10 m/s, and particles created inside a wall. Each runs the wall-weight
//! boundary (the paper) under both pressure solvers (WCSPH, DFSPH) with the same bounds and,
//! where stated, the boundary-particle baseline, at Δx = 0.02 m.

use sph_solver::glam::Vec3;
use sph_solver::{BoundaryMethod, FluidBlock, FluidSphere, Scene, Simulation, SolverMethod, Wall};

const SPACING: f32 = 0.02;

/// The wall weights under both solvers (asserted), then the baseline (printed, or asserted where
/// stated).
const CONFIGS: [(BoundaryMethod, SolverMethod); 3] = [
    (BoundaryMethod::WallWeights, SolverMethod::Wcsph),
    (BoundaryMethod::WallWeights, SolverMethod::Dfsph),
    (BoundaryMethod::Particles, SolverMethod::Wcsph),
];

fn base(method: BoundaryMethod, solver: SolverMethod) -> Scene {
    let mut scene = Scene::default();
    scene.fluid.spacing = SPACING;
    scene.fluid.viscosity = 5.0;
    scene.boundary.method = method;
    scene.solver.method = solver;
    scene
}

/// Steps to `end`, calling `check` after every step.
fn run(sim: &mut Simulation, end: f64, mut check: impl FnMut(&Simulation)) {
    while sim.time() < end {
        sim.step().expect("the run stays finite");
        check(sim);
    }
}

fn thin_wall_scene(method: BoundaryMethod, solver: SolverMethod) -> Scene {
    let mut scene = base(method, solver);
    // A column of water collapsing against a wall 1 cm thick (a quarter of the 4 cm support).
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], [0.2, 0.3, 0.1]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [0.6, 0.4, 0.1], true));
    scene
        .walls
        .push(Wall::cuboid([0.3, 0.0, -0.1], [0.31, 0.5, 0.2], false));
    scene
}

#[test]
fn no_particle_crosses_a_wall_thinner_than_the_support() {
    for (method, solver) in CONFIGS {
        let mut sim = Simulation::new(&thin_wall_scene(method, solver)).expect("scene builds");
        let mut max_x: f32 = 0.0;
        run(&mut sim, 0.6, |sim| {
            max_x = sim.positions().iter().map(|p| p.x).fold(max_x, f32::max);
        });
        println!(
            "{method:?}, {solver:?}: furthest x over 0.6 s = {max_x:.4} m (wall face at 0.3 m)"
        );
        // Bound: no particle reaches the wall's face at x = 0.3 m; the fluid side ends there.
        // Asserted for the paper's method only: the baseline samples the 1 cm wall with a single
        // layer of lattice particles (its depth is under one spacing), which the fluid passes —
        // the limitation of boundary particles the paper (§4) names; printed for the report.
        if method == BoundaryMethod::WallWeights {
            assert!(max_x < 0.3, "{method:?}: a particle reached x = {max_x}");
        }
    }
}

fn v_corner_scene(method: BoundaryMethod, solver: SolverMethod) -> Scene {
    let mut scene = base(method, solver);
    let half = 15f32.to_radians();
    let apex = [0.3, 0.05, 0.0];
    // Two planes through the apex, 30° apart; their normals point into the V.
    scene
        .walls
        .push(Wall::plane(apex, [half.cos(), half.sin(), 0.0]));
    scene
        .walls
        .push(Wall::plane(apex, [-half.cos(), half.sin(), 0.0]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [0.6, 0.6, 0.1], true));
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.24, 0.3, 0.0], [0.36, 0.42, 0.1]));
    scene
}

#[test]
fn fluid_dropped_into_a_30_degree_v_corner_neither_penetrates_nor_jets() {
    for solver in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
        let method = BoundaryMethod::WallWeights;
        let mut sim = Simulation::new(&v_corner_scene(method, solver)).expect("scene builds");
        let drop = 0.42 - 0.05;
        let free_fall = (2.0 * 9.81 * drop as f32).sqrt();
        let (mut min_phi, mut max_speed, mut most_fast) = (f32::MAX, 0.0f32, 0usize);
        run(&mut sim, 0.6, |sim| {
            let mut fast = 0;
            for (p, v) in sim.positions().iter().zip(sim.velocities()) {
                min_phi = min_phi.min(sim.wall_distance(*p));
                max_speed = max_speed.max(v.length());
                fast += usize::from(v.length() > 1.5 * free_fall);
            }
            most_fast = most_fast.max(fast);
        });
        let n = sim.particle_count();
        println!(
            "V corner, {solver:?}: min φ {min_phi:.5} m, max speed {max_speed:.3} m/s (free fall \
         {free_fall:.3}), at most {most_fast} of {n} particles faster than 1.5 × free fall"
        );
        // No penetration: φ stays above −Δx/10 (eq. 26 keeps particles at d_rest = Δx/2).
        assert!(min_phi > -0.1 * SPACING, "penetration to φ = {min_phi}");
        // No jet: at any step at most 2 % of the particles move faster than 1.5 × the free-fall
        // speed from the drop height. Not "none": single particles in the apex are squeezed out
        // along the corner line (measured up to 5.6 m/s), because the wall weights assume flat
        // walls and the two planes' combined weights underestimate the 330° of solid around the
        // apex — the paper's stated limitation, kept visible here.
        assert!(most_fast * 50 <= n, "{most_fast} of {n} particles in a jet");
    }

    // The baseline in the same corner, printed for the report (its lattice staircase has no
    // eq. 26 push, so nothing keeps particles out of the apex but pressure).
    let scene = v_corner_scene(BoundaryMethod::Particles, SolverMethod::Wcsph);
    let mut sim = Simulation::new(&scene).expect("builds");
    let (mut min_phi, mut max_speed) = (f32::MAX, 0.0f32);
    run(&mut sim, 0.6, |sim| {
        for (p, v) in sim.positions().iter().zip(sim.velocities()) {
            min_phi = min_phi.min(sim.wall_distance(*p));
            max_speed = max_speed.max(v.length());
        }
    });
    println!(
        "V corner, boundary particles ({} of them): min φ {min_phi:.5} m, max speed {max_speed:.3} m/s",
        sim.boundary_particle_count()
    );
}

#[test]
fn blob_at_10_m_per_s_does_not_pass_the_wall() {
    for (method, solver) in CONFIGS {
        let mut scene = base(method, solver);
        scene.fluid.gravity = [0.0; 3];
        scene.fluid_spheres.push(FluidSphere {
            center: [0.2, 0.2, 0.2],
            radius: 0.06,
            velocity: [10.0, 0.0, 0.0],
        });
        scene
            .walls
            .push(Wall::cuboid([0.0; 3], [0.4, 0.4, 0.4], true));
        let mut sim = Simulation::new(&scene).expect("scene builds");
        let mut max_x: f32 = 0.0;
        run(&mut sim, 0.05, |sim| {
            max_x = sim.positions().iter().map(|p| p.x).fold(max_x, f32::max);
        });
        println!("{method:?}, {solver:?}: blob at 10 m/s, furthest x {max_x:.4} m (wall at 0.4 m)");
        // Bound: no particle reaches the wall plane x = 0.4 m. Asserted for the paper's method;
        // the baseline's boundary particles only repel through pressure, which is clamped at 0
        // for the blob's under-dense front particles, so some pass (printed for the report).
        if method == BoundaryMethod::WallWeights {
            assert!(max_x < 0.4, "{method:?}: a particle passed to x = {max_x}");
        }
    }
}

#[test]
fn particles_created_inside_a_wall_are_removed_and_the_rest_pushed_out() {
    for solver in [SolverMethod::Wcsph, SolverMethod::Dfsph] {
        inside_wall_start(solver);
    }
}

fn inside_wall_start(solver: SolverMethod) {
    let obstacle_min = Vec3::new(0.115, -0.1, -0.1);
    let obstacle_max = Vec3::new(0.3, 0.1, 0.2);
    let mut scene = base(BoundaryMethod::WallWeights, solver);
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], [0.2, 0.2, 0.1]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [0.4, 0.4, 0.1], true));
    scene.walls.push(Wall::cuboid(
        obstacle_min.into(),
        obstacle_max.into(),
        false,
    ));
    // Count the lattice points inside the obstacle independently.
    let mut inside = 0;
    let mut near = 0;
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..5 {
                let p = (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * SPACING;
                if p.cmpgt(obstacle_min).all() && p.cmplt(obstacle_max).all() {
                    inside += 1;
                } else if p.x > obstacle_min.x - 0.5 * SPACING && p.y < obstacle_max.y {
                    near += 1; // within d_rest = Δx/2 of the obstacle's face
                }
            }
        }
    }
    let mut sim = Simulation::new(&scene).expect("scene builds");
    assert_eq!(sim.removed_inside_walls(), inside);
    assert_eq!(sim.particle_count(), 500 - inside);
    assert!(
        near > 0,
        "the scene must start some particles within d_rest"
    );
    let mut min_phi = f32::MAX;
    let mut max_speed: f32 = 0.0;
    run(&mut sim, 0.3, |sim| {
        for (p, v) in sim.positions().iter().zip(sim.velocities()) {
            min_phi = min_phi.min(sim.wall_distance(*p));
            max_speed = max_speed.max(v.length());
        }
    });
    println!(
        "inside-wall start, {solver:?}: removed {inside}, min φ {min_phi:.5}, max speed \
         {max_speed:.3}"
    );
    // Pushed out without blowing up: nothing inside a wall, and nothing faster than 1.25 × the
    // ideal dry-bed dam-break front speed 2√(g H) = 2.8 m/s of the 0.2 m column (Ritter), the
    // upper bound real fronts stay below.
    let ritter = 2.0 * (9.81f32 * 0.2).sqrt();
    assert!(min_phi > -0.1 * SPACING, "penetration to φ = {min_phi}");
    assert!(max_speed < 1.25 * ritter, "max speed {max_speed} m/s");
}
