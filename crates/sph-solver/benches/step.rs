//! Criterion bench: wall time of one simulation step on the peer scene (SPlisHSPlasH's
//! DamBreakModel geometry, 21 952 particles at Δx = 0.035 m) and a larger copy (Δx = 0.021 m,
//! ≈ 100 k particles), for both boundary models. Each case first advances 0.05 s so that the
//! column is moving and the arrays have been reordered, then times single steps.
//!
//! Besides criterion's times it prints, once per case, ns per particle-step and the heap bytes
//! per particle (the solver's own arrays and boundary model, and the process's resident-set
//! growth while building and stepping the case, which also counts the neighbour grid).
//!
//! `cargo bench -p sph-solver --bench step`; `RAYON_NUM_THREADS=1` for one thread.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use sph_solver::{BoundaryMethod, Scene, Simulation};

const PEER_SCENE: &str = include_str!("../scenes/peer_dam_break.toml");

/// The process's resident set, bytes (Linux; 0 elsewhere).
fn resident_bytes() -> usize {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<usize>().ok())
        .map_or(0, |pages| pages * 4096)
}

fn scene(spacing: f32, method: BoundaryMethod) -> Scene {
    let mut scene =
        Scene::from_toml_str(PEER_SCENE, std::path::Path::new(".")).expect("the peer scene parses");
    scene.fluid.spacing = spacing;
    scene.boundary.method = method;
    scene
}

fn bench_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(10);
    for (label, spacing) in [("peer-22k", 0.035f32), ("peer-100k", 0.021)] {
        for method in [BoundaryMethod::WallWeights, BoundaryMethod::Particles] {
            let rss_before = resident_bytes();
            let mut sim = Simulation::new(&scene(spacing, method)).expect("scene builds");
            sim.advance_to(0.05).expect("the first 0.05 s is stable");
            let rss_after = resident_bytes();
            let n = sim.particle_count();
            let name = format!("{label}/{}", sim.boundary_name());
            // One timed burst outside criterion for the per-particle figures.
            let steps = 20;
            let start = Instant::now();
            for _ in 0..steps {
                black_box(sim.step().expect("stable step"));
            }
            let per_step = start.elapsed().as_secs_f64() / f64::from(steps);
            println!(
                "{name}: {n} fluid particles, {} boundary particles, {:.2} ms/step, \
                 {:.1} ns per particle-step, {} solver bytes/particle, {} RSS bytes/particle, \
                 {} threads",
                sim.boundary_particle_count(),
                per_step * 1e3,
                per_step * 1e9 / n as f64,
                sim.memory_bytes() / n,
                rss_after.saturating_sub(rss_before) / n,
                rayon::current_num_threads(),
            );
            group.bench_function(&name, |b| {
                b.iter(|| black_box(sim.step().expect("stable step")));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
