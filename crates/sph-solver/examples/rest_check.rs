//! Runs a scene of fluid at rest and prints, every 0.1 s, the speeds a still tank should not
//! have: the 99th percentile and the largest, against √(g H) of the fluid's depth H, and the
//! pressure's RMS departure from ρ0 g depth (depth below the highest particle plus Δx/2).
//!
//! `cargo run -p sph-solver --example rest_check -- scenes/hydrostatic_tank.toml 1.0`
//!
//! Diagnostics, set in the environment: `REST_CHECK_DETAIL=1` prints the centre of mass, the
//! mean velocity and density, the fastest particle and the list builds; `REST_CHECK_MAP=1`
//! prints a 10 × 10 map of the mean vertical velocity over (x, height) bins, of the speed with
//! `REST_CHECK_SPEED=1`, over (x, z) instead with `REST_CHECK_XZ=1`.

use std::path::PathBuf;

use sph_solver::{Scene, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().ok_or("usage: rest_check SCENE.toml [END_S]")?);
    let end: f64 = args.next().map_or(Ok(1.0), |s| s.parse())?;
    let scene = Scene::from_file(&path)?;
    let mut sim = Simulation::new(&scene)?;
    let g = sim.parameters().gravity;
    let up = -g.normalize();
    let dx = sim.parameters().spacing;
    let heights: Vec<f32> = sim.positions().iter().map(|x| up.dot(*x)).collect();
    let top = heights.iter().copied().fold(f32::MIN, f32::max) + 0.5 * dx;
    let bottom = heights.iter().copied().fold(f32::MAX, f32::min) - 0.5 * dx;
    let depth = top - bottom;
    let scale = (g.length() * depth).sqrt();
    let rho0 = sim.parameters().rest_density;
    println!(
        "{} particles, H = {depth:.3} m, sqrt(gH) = {scale:.3} m/s",
        sim.particle_count()
    );
    let mut t = 0.0;
    while t < end - 1e-9 {
        t += 0.1;
        sim.advance_to(t)?;
        let mut speeds: Vec<f32> = sim.velocities().iter().map(|v| v.length()).collect();
        speeds.sort_by(f32::total_cmp);
        let p99 = speeds[(speeds.len() * 99 / 100).min(speeds.len() - 1)];
        let max = speeds.last().copied().unwrap_or(0.0);
        let mut sq = 0.0f64;
        for (x, p) in sim.positions().iter().zip(sim.pressures()) {
            let d = (top - up.dot(*x)).max(0.0);
            let e = f64::from(*p - rho0 * g.length() * d) / f64::from(rho0 * g.length() * depth);
            sq += e * e;
        }
        let rms = (sq / sim.particle_count() as f64).sqrt();
        if std::env::var_os("REST_CHECK_MAP").is_some() {
            // vy averaged over columns of x (rows) and y (columns), 10 bins each.
            let (lo, hi) = sim.positions().iter().fold(
                (
                    sph_solver::glam::Vec3::splat(f32::MAX),
                    sph_solver::glam::Vec3::splat(f32::MIN),
                ),
                |(a, b), x| (a.min(*x), b.max(*x)),
            );
            let mut sum = [[0.0f32; 10]; 10];
            let mut count = [[0u32; 10]; 10];
            for (x, v) in sim.positions().iter().zip(sim.velocities()) {
                let f = (*x - lo) / (hi - lo + 1e-6);
                let (a, b) = (
                    (f.x * 10.0) as usize,
                    (if std::env::var_os("REST_CHECK_XZ").is_some() {
                        f.z
                    } else {
                        f.y
                    } * 10.0) as usize,
                );
                sum[a.min(9)][b.min(9)] += if std::env::var_os("REST_CHECK_SPEED").is_some() {
                    v.length()
                } else {
                    v.y
                };
                count[a.min(9)][b.min(9)] += 1;
            }
            for b in (0..10).rev() {
                let row: Vec<String> = (0..10)
                    .map(|a| format!("{:+.3}", sum[a][b] / count[a][b].max(1) as f32))
                    .collect();
                println!("    y{b}: {}", row.join(" "));
            }
        }
        if std::env::var_os("REST_CHECK_DETAIL").is_some() {
            let n = sim.particle_count() as f32;
            let com = sim
                .positions()
                .iter()
                .copied()
                .sum::<sph_solver::glam::Vec3>()
                / n;
            let mean_v = sim
                .velocities()
                .iter()
                .copied()
                .sum::<sph_solver::glam::Vec3>()
                / n;
            let mean_rho = sim.densities().iter().sum::<f32>() / n;
            let (k, _) = sim
                .velocities()
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.length().total_cmp(&b.1.length()))
                .unwrap_or((0, &sph_solver::glam::Vec3::ZERO));
            println!(
                "    centre {com:.5}, mean v {mean_v:.5}, mean rho {mean_rho:.3}, fastest at {:.3} v {:.4}, builds {} steps {}",
                sim.positions()[k],
                sim.velocities()[k],
                sim.phase_times().list_builds,
                sim.step_count()
            );
        }
        println!(
            "t = {t:.1} s: p99 {:.4} ({:.4} sqrt(gH)), max {:.4} ({:.4}), pressure RMS {:.2} % rho g H, KE {:.3e} J",
            p99,
            p99 / scale,
            max,
            max / scale,
            100.0 * rms,
            sim.kinetic_energy()
        );
    }
    Ok(())
}
