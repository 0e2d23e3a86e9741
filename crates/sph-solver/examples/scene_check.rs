//! Runs a scene file for a while and prints what a user wants to know before a long run: the
//! mesh bakes (baked now or reused), the particle count, the deepest wall penetration and the
//! largest density error.
//!
//! `cargo run -p sph-solver --example scene_check -- scenes/pour_on_bunny.toml 0.5`

use std::path::PathBuf;
use std::time::Instant;

use sph_solver::{Scene, Simulation, prepare_mesh_walls};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().ok_or("usage: scene_check SCENE.toml [END_S]")?);
    let end: f64 = args.next().map_or(Ok(0.2), |s| s.parse())?;
    let scene = Scene::from_file(&path)?;
    let started = Instant::now();
    for bake in prepare_mesh_walls(&scene)? {
        println!(
            "wall {}: {} → {} (cell {} m, band {} m, {})",
            bake.wall,
            bake.mesh.display(),
            bake.field.display(),
            bake.cell_size,
            bake.band,
            if bake.reused { "reused" } else { "baked now" }
        );
    }
    println!(
        "mesh walls ready in {:.2} s",
        started.elapsed().as_secs_f64()
    );
    let mut sim = Simulation::new(&scene)?;
    let started = Instant::now();
    let mut deepest = f32::MAX;
    let mut worst_density = 0.0f32;
    while sim.time() < end {
        let stats = sim.step()?;
        worst_density = worst_density.max(stats.max_density_error);
        for p in sim.positions() {
            deepest = deepest.min(sim.wall_distance(*p));
        }
    }
    println!(
        "t = {:.3} s after {} steps in {:.1} s: {} particles, min φ {:.4} m (spacing {} m), \
         max density error {:.3}",
        sim.time(),
        sim.step_count(),
        started.elapsed().as_secs_f64(),
        sim.particle_count(),
        deepest,
        scene.fluid.spacing,
        worst_density
    );
    Ok(())
}
