//! Hydrostatic tank at rest (issue 4): a 0.4 m column of water in a 0.16 × 0.45 × 0.16 m tank,
//! spacing 0.02 m (1 280 particles), simulated for 2 s with the wall-weight boundary.
//!
//! The column starts on the rest lattice with zero pressure, so it first settles under gravity;
//! μ = 5 Pa·s damps the settling waves (on top of the default artificial viscosity α = 0.05).
//! With water's μ alone the tank keeps a slow circulation along its vertical edges (≈ 0.1 m/s:
//! the covered-share wall density is 0.3 % short at a right-angled edge, which the equation of
//! state turns into a pressure deficit of ≈ 0.3 % ρ0 c²), see the closing notes of issue 4.

use sph_solver::glam::Vec3;
use sph_solver::{FluidBlock, Scene, Simulation, Wall};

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

#[test]
fn hydrostatic_tank_settles_at_rest() {
    let mut sim = Simulation::new(&tank()).expect("tank builds");
    assert_eq!(sim.particle_count(), 8 * 20 * 8);
    let mut samples = Vec::new();
    for k in 1..=40 {
        sim.advance_to(f64::from(k) * 0.05).expect("stable");
        samples.push(sample(&sim));
    }
    let first: f64 = samples[..10].iter().map(|s| s.kinetic).sum::<f64>() / 10.0;
    let last: f64 = samples[30..].iter().map(|s| s.kinetic).sum::<f64>() / 10.0;
    let late_speed = samples[20..]
        .iter()
        .map(|s| s.max_speed)
        .fold(0.0, f32::max);
    let floor: f32 = samples[30..].iter().map(|s| s.floor_pressure).sum::<f32>() / 10.0;
    let late = &samples[30..];
    let wall_rho = late
        .iter()
        .map(|s| s.wall_density_error)
        .fold(0.0, f32::max);
    let wall_rho_mean = late
        .iter()
        .map(|s| s.wall_density_mean_error)
        .fold(0.0, f32::max);
    let interior_rho = late
        .iter()
        .map(|s| s.interior_density_error)
        .fold(0.0, f32::max);
    // The hydrostatic floor pressure at the first layer's depth.
    let height = sim.particle_count() as f32 * SPACING.powi(3) / (WIDTH * WIDTH);
    let expected = RHO0 * G * (height - 0.5 * SPACING);
    for s in &samples {
        println!(
            "t = {:.2} s: KE {:.3e} J, max speed {:.3} m/s, floor p {:.0} Pa ({:.3} of ρgH), \
             wall density error max {:.4} mean {:.4}, interior max {:.4}",
            s.time,
            s.kinetic,
            s.max_speed,
            s.floor_pressure,
            s.floor_pressure / expected,
            s.wall_density_error,
            s.wall_density_mean_error,
            s.interior_density_error
        );
    }
    println!(
        "KE mean first 0.5 s {first:.3e} J, last 0.5 s {last:.3e} J; floor {floor:.0} Pa vs {expected:.0} Pa"
    );

    // Kinetic energy decays: the last 0.5 s hold under half of the settling phase's, and under
    // 2e-4 of the potential energy the settling releases scale, M g H / 2 (measured 2.4e-3 J
    // against 1.2e-2 J in the first 0.5 s; M g H / 2 ≈ 20 J).
    let mass = sim.parameters().mass as f64 * sim.particle_count() as f64;
    let energy_scale = 0.5 * mass * f64::from(G) * f64::from(DEPTH);
    assert!(last < 0.5 * first, "KE {first:e} → {last:e}");
    assert!(
        last < 2e-4 * energy_scale,
        "KE {last:e} J late vs M g H / 2 = {energy_scale:e} J"
    );
    // After 1 s, 99 % of the particles move slower than 0.15 m/s (5 % of √(2 g H) = 2.8 m/s,
    // the speed of a free fall over the column's height), and none faster than 0.75 m/s.
    // Measured: 99th percentile ≤ 0.1 m/s; the maximum 0.56 m/s is one particle at the
    // floor–wall edge, whose wall density is short (p clamps to 0) so that it drops into the
    // edge until eq. 26 stops it — the known edge defect of the module docs.
    let late_p99 = samples[20..]
        .iter()
        .map(|s| s.p99_speed)
        .fold(0.0, f32::max);
    println!("after 1 s: max speed {late_speed} m/s, 99th percentile {late_p99} m/s");
    assert!(
        late_p99 < 0.15,
        "99th percentile speed after 1 s: {late_p99} m/s"
    );
    assert!(late_speed < 0.75, "max speed after 1 s: {late_speed} m/s");
    // Density next to a wall (one wall within the support, one support below the surface),
    // over the last 0.5 s: on average within 1 % of ρ0 (the auto speed of sound allows 0.5 %
    // hydrostatic compression, the rest is the wall-weight error), and for every particle
    // within 2 % — the settled WCSPH fluid scatters by about 1 % even far from walls (the
    // printout shows the interior maximum beside it).
    assert!(
        wall_rho_mean < 0.01,
        "mean wall density error {wall_rho_mean}"
    );
    assert!(
        wall_rho < 0.02,
        "max wall density error {wall_rho} (interior {interior_rho})"
    );
    // Floor pressure (mean over the last 0.5 s and the floor layer away from the side walls).
    // Measured 0.944 ρgH (3610 Pa vs 3826 Pa) in this coarse tank (8 particles across, so the
    // floor layer away from the side walls is 4 × 4 particles); the validation tank
    // (Δx = 0.0125 m, 16 across, `cargo xtask validate`) is within 2 %. Bound 8 %: the equation
    // of state magnifies density errors by ρ0 c² / (ρ0 g H) ≈ 200, so 3 % of ρgH here is
    // 0.015 % of ρ0, below the scatter of the settled particles (±0.2 % in density).
    assert!(
        (floor / expected - 1.0).abs() < 0.08,
        "floor pressure {floor} Pa vs ρ g H = {expected} Pa"
    );
    // No particle below the floor or outside the tank.
    assert!(sim.positions().iter().all(|p| sim.wall_distance(*p) > 0.0));
}
