//! Hydrostatic tank at rest (issue 4): a 0.4 m column of water in a 0.16 × 0.45 × 0.16 m tank,
//! spacing 0.02 m (1 280 particles), simulated for 2 s with the wall-weight boundary.
//!
//! The column starts on the rest lattice with zero pressure, so it first settles under gravity;
//! μ = 5 Pa·s damps the settling waves (on top of the default artificial viscosity α = 0.05).
//! With water's μ alone the tank keeps sloshing (≈ 0.1 m/s; see `tanks_come_to_rest` in
//! `validation_hydrostatic.rs` and the closing notes of issue 4).

use sph_solver::glam::Vec3;
use sph_solver::{
    DensityMethod, FluidBlock, Scene, Simulation, SolverMethod, Wall, WallDensity, WeightTabulation,
};

const SPACING: f32 = 0.02;
const WIDTH: f32 = 0.16;
const DEPTH: f32 = 0.4;
const G: f32 = 9.81;
const RHO0: f32 = 1000.0;

fn tank() -> Scene {
    let mut scene = Scene::default();
    scene.fluid.spacing = SPACING;
    scene.fluid.viscosity = 5.0;
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], [WIDTH, DEPTH, WIDTH]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [WIDTH, 0.45, WIDTH], true));
    scene
}

/// Distance to the nearest side wall (x or z), m.
fn side_distance(p: Vec3) -> f32 {
    p.x.min(WIDTH - p.x).min(p.z).min(WIDTH - p.z)
}

struct Sample {
    time: f64,
    kinetic: f64,
    max_speed: f32,
    /// The 99th percentile of the particle speeds, m/s.
    p99_speed: f32,
    floor_pressure: f32,
    wall_density_error: f32,
    wall_density_mean_error: f32,
    interior_density_error: f32,
}

fn sample(sim: &Simulation) -> Sample {
    let support = sim.parameters().support_radius;
    let top = sim.positions().iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let (mut floor_sum, mut floor_n) = (0.0f32, 0usize);
    let mut wall_density_error: f32 = 0.0;
    let (mut wall_sum, mut wall_n) = (0.0f32, 0usize);
    let mut interior_density_error: f32 = 0.0;
    for (i, p) in sim.positions().iter().enumerate() {
        let side = side_distance(*p);
        if p.y < SPACING && side >= support {
            floor_sum += sim.pressures()[i];
            floor_n += 1;
        }
        // Next to exactly one wall (edges and corners are measured separately), and at least a
        // support radius below the free surface, whose density sum is deficient by construction.
        let walls_near = [side < support, p.y < support]
            .iter()
            .filter(|b| **b)
            .count();
        let below_surface = p.y < top - support;
        let one_face = walls_near == 1
            && [
                p.x < support,
                WIDTH - p.x < support,
                p.z < support,
                WIDTH - p.z < support,
            ]
            .iter()
            .filter(|b| **b)
            .count()
                <= 1;
        let error = (sim.densities()[i] / RHO0 - 1.0).abs();
        if one_face && below_surface {
            wall_density_error = wall_density_error.max(error);
            wall_sum += error;
            wall_n += 1;
        }
        if walls_near == 0 && below_surface {
            interior_density_error = interior_density_error.max(error);
        }
    }
    Sample {
        time: sim.time(),
        kinetic: sim.kinetic_energy(),
        max_speed: sim
            .velocities()
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max),
        p99_speed: {
            let mut speeds: Vec<f32> = sim.velocities().iter().map(|v| v.length()).collect();
            speeds.sort_by(f32::total_cmp);
            speeds[(speeds.len() * 99) / 100]
        },
        floor_pressure: floor_sum / floor_n.max(1) as f32,
        wall_density_error,
        wall_density_mean_error: wall_sum / wall_n.max(1) as f32,
        interior_density_error,
    }
}

/// What both tests check, over the 40 samples of a 2 s run (every 0.05 s).
struct Summary {
    /// Mean kinetic energy over the first and the last 0.5 s, J.
    first_kinetic: f64,
    last_kinetic: f64,
    /// M g H / 2 of the column, J.
    energy_scale: f64,
    /// Largest and 99th-percentile speed after 1 s, m/s.
    late_speed: f32,
    late_p99: f32,
    /// Floor pressure over the last 0.5 s and the expected ρ g (H − Δx/2), Pa.
    floor: f32,
    expected: f32,
    /// Largest and largest-mean density error next to one wall, largest in the interior, over
    /// the last 0.5 s.
    wall_rho: f32,
    wall_rho_mean: f32,
    interior_rho: f32,
}

/// Runs the tank for 2 s, printing every sample.
fn run_tank(scene: &Scene) -> Summary {
    let mut sim = Simulation::new(scene).expect("tank builds");
    assert_eq!(sim.particle_count(), 8 * 20 * 8);
    let mut samples = Vec::new();
    let mut iterations = 0;
    for k in 1..=40 {
        let stats = sim.advance_to(f64::from(k) * 0.05).expect("stable");
        iterations = iterations.max(stats.density_iterations);
        samples.push(sample(&sim));
    }
    let late = &samples[30..];
    let max_of =
        |f: fn(&Sample) -> f32, from: usize| samples[from..].iter().map(f).fold(0.0, f32::max);
    let height = sim.particle_count() as f32 * SPACING.powi(3) / (WIDTH * WIDTH);
    let mass = f64::from(sim.parameters().mass) * sim.particle_count() as f64;
    let summary = Summary {
        first_kinetic: samples[..10].iter().map(|s| s.kinetic).sum::<f64>() / 10.0,
        last_kinetic: late.iter().map(|s| s.kinetic).sum::<f64>() / 10.0,
        energy_scale: 0.5 * mass * f64::from(G) * f64::from(DEPTH),
        late_speed: max_of(|s| s.max_speed, 20),
        late_p99: max_of(|s| s.p99_speed, 20),
        floor: late.iter().map(|s| s.floor_pressure).sum::<f32>() / 10.0,
        // The hydrostatic floor pressure at the first layer's depth.
        expected: RHO0 * G * (height - 0.5 * SPACING),
        wall_rho: max_of(|s| s.wall_density_error, 30),
        wall_rho_mean: max_of(|s| s.wall_density_mean_error, 30),
        interior_rho: max_of(|s| s.interior_density_error, 30),
    };
    for s in &samples {
        println!(
            "t = {:.2} s: KE {:.3e} J, max speed {:.3} m/s, p99 {:.3} m/s, floor p {:.0} Pa \
             ({:.3} of ρgH), wall density error max {:.4} mean {:.4}, interior max {:.4}",
            s.time,
            s.kinetic,
            s.max_speed,
            s.p99_speed,
            s.floor_pressure,
            s.floor_pressure / summary.expected,
            s.wall_density_error,
            s.wall_density_mean_error,
            s.interior_density_error
        );
    }
    println!(
        "{} steps (most density iterations in a sampled step: {iterations}); KE mean first \
         0.5 s {:.3e} J, last 0.5 s {:.3e} J; floor {:.0} Pa vs {:.0} Pa; after 1 s: max speed \
         {} m/s, 99th percentile {} m/s",
        sim.step_count(),
        summary.first_kinetic,
        summary.last_kinetic,
        summary.floor,
        summary.expected,
        summary.late_speed,
        summary.late_p99
    );
    // No particle below the floor or outside the tank.
    assert!(sim.positions().iter().all(|p| sim.wall_distance(*p) > 0.0));
    summary
}

impl Summary {
    /// The checks of a settled tank; the bounds that differ between the solvers are arguments
    /// (the reasons and the measured values stand at the tests).
    fn assert_settled(&self, p99_speed_bound: f32, wall_density_bound: f32) {
        // Kinetic energy decays: the last 0.5 s hold under half of the settling phase's, and
        // under 2e-4 of the potential energy the settling releases scale, M g H / 2.
        assert!(
            self.last_kinetic < 0.5 * self.first_kinetic,
            "KE {:e} → {:e}",
            self.first_kinetic,
            self.last_kinetic
        );
        assert!(
            self.last_kinetic < 2e-4 * self.energy_scale,
            "KE {:e} J late vs M g H / 2 = {:e} J",
            self.last_kinetic,
            self.energy_scale
        );
        assert!(
            self.late_p99 < p99_speed_bound,
            "99th percentile speed after 1 s: {}",
            self.late_p99
        );
        assert!(
            self.late_speed < 0.75,
            "max speed after 1 s: {}",
            self.late_speed
        );
        assert!(
            self.wall_rho_mean < 0.01,
            "mean wall density error {}",
            self.wall_rho_mean
        );
        assert!(
            self.wall_rho < wall_density_bound,
            "max wall density error {} (interior {})",
            self.wall_rho,
            self.interior_rho
        );
        assert!(
            (self.floor / self.expected - 1.0).abs() < 0.08,
            "floor pressure {} Pa vs ρ g H = {} Pa",
            self.floor,
            self.expected
        );
    }
}

#[test]
fn hydrostatic_tank_settles_at_rest() {
    // Kinetic energy: measured 3.0e-4 J in the last 0.5 s against 8.3e-3 J in the first (4.8e-4
    // and 1.0e-2 J on the rebuild schedule before the relative displacement; 6.6e-4 and
    // 9.0e-3 J before the edge and corner corrections of the wall density); M g H / 2 ≈ 20 J.
    // Speed: after 1 s, 99 % of the particles move slower than 0.15 m/s (5 % of √(2 g H) =
    // 2.8 m/s, the speed of a free fall over the column's height), and none faster than
    // 0.75 m/s. Measured: 99th percentile ≤ 0.029 m/s, the maximum 0.11 m/s (0.035 and
    // 0.17 m/s on the earlier rebuild schedule; before the
    // corrections ≤ 0.065 and 0.45 m/s: a particle at the floor–wall edge, whose wall density
    // was short so that its pressure clamped to 0 and it dropped into the edge).
    // Density next to a wall (one wall within the support, one support below the surface),
    // over the last 0.5 s: on average within 1 % of ρ0 (the auto speed of sound allows 0.5 %
    // hydrostatic compression, the rest is the wall-weight error), and for every particle
    // within 2 % — the settled WCSPH fluid scatters by about 1 % even far from walls (the
    // printout shows the interior maximum beside it).
    // Floor pressure (mean over the last 0.5 s and the floor layer away from the side walls):
    // measured 1.007 ρgH (3851 Pa vs 3826 Pa; 0.986 on the earlier rebuild schedule, 0.992
    // before the corrections) in this coarse tank (8 particles across, so the
    // floor layer away from the side walls is 4 × 4 particles); the validation tank
    // (Δx = 0.0125 m, 16 across, `cargo xtask validate`) is within 2 %. Bound 8 %: the equation
    // of state magnifies density errors by ρ0 c² / (ρ0 g H) ≈ 200, so 3 % of ρgH here is
    // 0.015 % of ρ0, below the scatter of the settled particles (±0.2 % in density).
    run_tank(&tank()).assert_settled(0.15, 0.02);
}

/// The same tank under DFSPH (`solver.method = "dfsph"`): the pressure comes from the density
/// solve instead of the equation of state, with steps bound by the fluid's speed (here
/// `time.max_dt`: 440 steps for the 2 s).
#[test]
fn dfsph_tank_settles_at_rest() {
    let mut scene = tank();
    scene.solver.method = SolverMethod::Dfsph;
    // The bounds of the WCSPH test (the 99th percentile tighter, the worst wall density looser).
    // Measured: KE 4.8e-3 J in the first 0.5 s, 6.4e-4 J in the last; 99th-percentile speed
    // after 1 s 0.038 m/s, largest 0.085 m/s; floor 1.026 ρgH (earlier: 4.3e-3 / 5.9e-4 J,
    // 0.041 / 0.11 m/s, 1.043); wall density error 0.3 % on average; at worst 2.1 % (1.8 %
    // with the scalar factor sums: the same formulas, other rounding) — the density solve stops at a mean error of 0.1 % (`solver.density_tolerance`)
    // and the particles it corrects last sit at walls.
    run_tank(&scene).assert_settled(0.1, 0.03);
}

/// The wall-weight density at a box's edges and corners (the edge and corner corrections of
/// the covered share, `sph_solver`'s `WallWeightBoundary::with_edge_corrections`): a block at
/// rest on the lattice, without gravity, in a closed box; after one step the mean density of
/// the particles next to one wall, two (an edge) and three (a corner). The default
/// offset-averaged lattice's single-wall table is 0.19 % over the aligned lattice's density
/// (poly6, r_e = 2Δx), so its reference is the one-wall particles: measured edges +0.08 %,
/// corners +0.06 % over one wall (without the corrections −0.50 % and −1.27 %, which the
/// equation of state turned into a pressure deficit as large as the hydrostatic pressure 30 cm
/// down). Bounds: 0.2 % and 0.4 %. With the aligned lattice (`boundary.weights =
/// "aligned-lattice"`), in which the rest lattice is its own mirror, every one of them has ρ0:
/// measured within 1e-6 (bound 1e-4).
#[test]
fn box_edges_and_corners_get_the_density_of_their_walls() {
    // (one wall − ρ0, edges over one wall, corners over one wall), relative.
    let box_densities = |weights: WeightTabulation| {
        let mut scene = Scene::default();
        scene.fluid.spacing = SPACING;
        scene.fluid.gravity = [0.0; 3];
        scene.boundary.weights = weights;
        let side = 8.0 * SPACING;
        scene
            .fluid_blocks
            .push(FluidBlock::new([0.0; 3], [side, side, side]));
        scene
            .walls
            .push(Wall::cuboid([0.0; 3], [side, side, side], true));
        let mut sim = Simulation::new(&scene).expect("the box runs");
        sim.step().expect("a step");
        let mut sums = [(0.0f64, 0usize); 4];
        for (x, rho) in sim.positions().iter().zip(sim.densities()) {
            let walls = [x.x, x.y, x.z]
                .iter()
                .filter(|&&c| c < SPACING || c > side - SPACING)
                .count();
            sums[walls].0 += f64::from(*rho);
            sums[walls].1 += 1;
        }
        let mean = |k: usize| sums[k].0 / sums[k].1 as f64;
        let (edge, corner) = (mean(2) / mean(1) - 1.0, mean(3) / mean(1) - 1.0);
        let one_wall = mean(1) / f64::from(RHO0) - 1.0;
        eprintln!(
            "{weights:?}: one wall {one_wall:+.6} of ρ0 ({} particles); over one wall: edges \
             {edge:+.6} ({}), corners {corner:+.6} ({}); interior {:+.6} of ρ0",
            sums[1].1,
            sums[2].1,
            sums[3].1,
            mean(0) / f64::from(RHO0) - 1.0
        );
        assert_eq!((sums[2].1, sums[3].1), (12 * 6, 8));
        (one_wall, edge, corner)
    };
    let (_, edge, corner) = box_densities(WeightTabulation::Lattice);
    assert!(edge.abs() < 0.002, "edges {edge:+.5} over one wall");
    assert!(corner.abs() < 0.004, "corners {corner:+.5} over one wall");
    let (one_wall, edge, corner) = box_densities(WeightTabulation::AlignedLattice);
    for (what, error) in [("one wall", one_wall), ("edges", edge), ("corners", corner)] {
        assert!(error.abs() < 1e-4, "aligned lattice, {what}: {error:+.6}");
    }
}

/// The largest acceleration (m/s²) in the first step of an 8 × 8 × 8 tank pre-compressed to its
/// hydrostatic state (each particle lowered by the compression of the fluid below it:
/// ρ − ρ0 = ρ0 g depth / c², c² the solver's stiffness), over the particles within r_e of a
/// side wall or the floor (edges and corners included) and more than 2.5Δx below the free
/// surface (whose deficient density sums are not in equilibrium). From the velocity after the
/// step over Δt (the wall constraint cancels the velocity into the wall of the particles
/// closer than d_rest, so their pull into the floor does not show).
fn first_step_wall_acceleration(weights: WeightTabulation, density: WallDensity) -> f32 {
    let mut scene = Scene::default();
    scene.fluid.spacing = SPACING;
    scene.fluid.viscosity = 1.0;
    scene.boundary.weights = weights;
    scene.boundary.wall_density = density;
    // The summed density (the positions' compression is the state here; the continuity
    // density starts hydrostatic by itself).
    scene.solver.density = DensityMethod::Summation;
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], [WIDTH, WIDTH, WIDTH]));
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [WIDTH, 1.5 * WIDTH, WIDTH], true));
    let mut sim = Simulation::new(&scene).expect("the tank runs");
    let stiffness = sim.parameters().stiffness;
    let support = sim.parameters().support_radius;
    let compressed: Vec<Vec3> = sim
        .positions()
        .iter()
        .map(|x| {
            let shift = G / stiffness * (WIDTH * x.y - 0.5 * x.y * x.y);
            Vec3::new(x.x, x.y - shift, x.z)
        })
        .collect();
    let at_rest = vec![Vec3::ZERO; compressed.len()];
    sim.restore_state(0.0, &compressed, &at_rest)
        .expect("a valid state");
    let dt = sim.step().expect("a step").dt;
    sim.positions()
        .iter()
        .zip(sim.velocities())
        .filter(|(x, _)| {
            let near_wall = x.x.min(WIDTH - x.x).min(x.z).min(WIDTH - x.z).min(x.y) < support;
            near_wall && x.y < WIDTH - 2.5 * SPACING
        })
        .map(|(_, v)| v.length() / dt)
        .fold(0.0, f32::max)
}

/// The wall-weight model's consistent form: with the aligned lattice's tables
/// (`boundary.weights = "aligned-lattice"`, a rest lattice its own mirror), the virtual
/// particles at the particle's density (`boundary.wall_density = "mirrored"`) and the
/// pressure gradient's edge and corner corrections, a tank that starts in its hydrostatic
/// state starts close to equilibrium at its faces, edges and corners. Measured: 3.4 m/s² at
/// worst, the floor's second layer (the pre-compression leaves the interior 0.02 % over the
/// equation of state's density and the floor's first layer 0.03 % under it: this
/// initialisation's, not the walls'; next to the side walls 0.8 m/s² at worst); with eq. 22's
/// density (the virtual particles at ρ0, so the first layer misses the compression of its
/// virtual neighbours) 13.5 m/s²; the offset-averaged lattice table (the default) 14.0 m/s²,
/// 24.5 with the mirrored density (its first layer 0.19 % over the aligned lattice's).
/// Bounds: under 5 m/s², the others over 10.
#[test]
fn a_hydrostatic_tank_starts_in_equilibrium_with_the_consistent_wall_weights() {
    let consistent =
        first_step_wall_acceleration(WeightTabulation::AlignedLattice, WallDensity::Mirrored);
    let paper_density =
        first_step_wall_acceleration(WeightTabulation::AlignedLattice, WallDensity::Paper);
    let default = first_step_wall_acceleration(WeightTabulation::Lattice, WallDensity::Paper);
    let lattice_mirrored =
        first_step_wall_acceleration(WeightTabulation::Lattice, WallDensity::Mirrored);
    eprintln!(
        "largest first-step acceleration next to the walls: aligned + mirrored density \
         {consistent:.2}, aligned {paper_density:.2}, lattice {default:.2}, lattice + mirrored \
         density {lattice_mirrored:.2} m/s²"
    );
    assert!(consistent < 5.0, "{consistent}");
    for other in [paper_density, default, lattice_mirrored] {
        assert!(other > 10.0, "{other}");
    }
}

/// The continuity density (the WCSPH default) starts a tank at the density of its hydrostatic
/// pressure: after the first step every particle's pressure is ρ0 g depth (depth below the
/// block's top face) within 0.5 % of ρ0 g H, and a ball in the air (touching no wall) starts at
/// ρ0. Measured: largest departure 0.001 % of ρ0 g H in the tank (the first step's Δt only
/// moves the density by its rate), the ball at ρ0 exactly.
#[test]
fn the_continuity_density_starts_at_the_hydrostatic_pressure() {
    let (dx, depth) = (0.02f32, 0.2f32);
    let mut scene = Scene::default();
    scene.fluid.spacing = dx;
    scene
        .fluid_blocks
        .push(FluidBlock::new([0.0; 3], [0.16, depth, 0.16]));
    scene.fluid_spheres.push(sph_solver::FluidSphere {
        center: [0.08, 0.4, 0.08],
        radius: 0.05,
        velocity: [0.0; 3],
    });
    scene
        .walls
        .push(Wall::cuboid([0.0; 3], [0.16, 0.6, 0.16], true));
    let mut sim = Simulation::new(&scene).expect("the tank builds");
    sim.step().expect("one step");
    let p = sim.parameters();
    let (rho0, g) = (p.rest_density, 9.81f32);
    let mut largest: f32 = 0.0;
    let mut ball = 0;
    for ((x, pressure), rho) in sim
        .positions()
        .iter()
        .zip(sim.pressures())
        .zip(sim.densities())
    {
        if x.y > 0.3 {
            ball += 1;
            assert!((rho - rho0).abs() < 1e-3, "ball particle at {x}: {rho}");
            continue;
        }
        let expected = rho0 * g * (depth - x.y);
        largest = largest.max((pressure - expected).abs() / (rho0 * g * depth));
    }
    eprintln!(
        "largest departure from ρ0 g depth: {:.3} % of ρ0 g H",
        100.0 * largest
    );
    assert!(ball > 0);
    assert!(largest < 0.005, "{largest}");
}
