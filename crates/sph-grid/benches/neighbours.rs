//! Build + one full neighbour pass, for 100k and 1M particles on a jittered lattice (spacing Δx,
//! support 2Δx: about 33 neighbours inside the support), on-the-fly iteration against CSR lists.
//!
//! Also: the rebuild alone, and one extra pass over an existing grid / existing lists (the cost
//! of each further pass in a step, which decides when CSR lists pay off).
//!
//! The pass is a density-like sum `Σ_j (r² − |x_i − x_j|²)³` written to one value per particle,
//! so every pair is visited and used. Throughput is reported in particles per second; divide
//! the time by the particle count for ns per particle. `RAYON_NUM_THREADS` picks the threads.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use rayon::prelude::*;
use sph_grid::{NeighborGrid, NeighborLists};

const SPACING: f32 = 0.02; // m
const SUPPORT_RADIUS: f32 = 2.0 * SPACING; // m

/// A cube lattice of `side³` particles, each moved by up to ±0.25 Δx per axis (hashed jitter).
fn jittered_lattice(side: usize) -> Vec<Vec3> {
    let mut positions = Vec::with_capacity(side * side * side);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut jitter = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.5 * SPACING
    };
    for z in 0..side {
        for y in 0..side {
            for x in 0..side {
                let lattice = Vec3::new(x as f32, y as f32, z as f32) * SPACING;
                positions.push(lattice + Vec3::new(jitter(), jitter(), jitter()));
            }
        }
    }
    positions
}

#[inline]
fn density_term(r2: f32, dist2: f32) -> f32 {
    let w = r2 - dist2;
    w * w * w
}

fn neighbours(c: &mut Criterion) {
    let mut group = c.benchmark_group("build_and_pass");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    let r2 = SUPPORT_RADIUS * SUPPORT_RADIUS;

    for side in [46usize, 100] {
        let positions = jittered_lattice(side);
        let n = positions.len();
        group.throughput(Throughput::Elements(n as u64));
        let mut grid = NeighborGrid::new(SUPPORT_RADIUS).expect("valid cell size");
        let mut sums = vec![0.0f32; n];

        group.bench_with_input(
            BenchmarkId::new("on_the_fly", n),
            &positions,
            |b, positions| {
                b.iter(|| {
                    grid.rebuild(positions).expect("rebuild");
                    sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
                        let mut acc = 0.0;
                        grid.for_each_neighbor(i, SUPPORT_RADIUS, |_, _, d2| {
                            acc += density_term(r2, d2);
                        });
                        *sum = acc;
                    });
                    black_box(&sums);
                });
            },
        );

        let mut lists = NeighborLists::new();
        group.bench_with_input(
            BenchmarkId::new("csr_lists", n),
            &positions,
            |b, positions| {
                b.iter(|| {
                    grid.rebuild(positions).expect("rebuild");
                    lists.build(&grid, SUPPORT_RADIUS);
                    sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
                        let p = positions[i];
                        let mut acc = 0.0;
                        for j in lists.neighbors(i).iter() {
                            let d = p - positions[j as usize];
                            acc += density_term(r2, d.length_squared());
                        }
                        *sum = acc;
                    });
                    black_box(&sums);
                });
            },
        );

        // One more pass over an existing grid or existing lists: the cost of each pass after
        // the first, which decides when building CSR lists pays off.
        grid.rebuild(&positions).expect("rebuild");
        group.bench_function(BenchmarkId::new("pass_only_on_the_fly", n), |b| {
            b.iter(|| {
                sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
                    let mut acc = 0.0;
                    grid.for_each_neighbor(i, SUPPORT_RADIUS, |_, _, d2| {
                        acc += density_term(r2, d2);
                    });
                    *sum = acc;
                });
                black_box(&sums);
            });
        });
        lists.build(&grid, SUPPORT_RADIUS);
        group.bench_function(BenchmarkId::new("pass_only_csr", n), |b| {
            b.iter(|| {
                sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
                    let p = positions[i];
                    let mut acc = 0.0;
                    for j in lists.neighbors(i).iter() {
                        let d = p - positions[j as usize];
                        acc += density_term(r2, d.length_squared());
                    }
                    *sum = acc;
                });
                black_box(&sums);
            });
        });

        group.bench_with_input(
            BenchmarkId::new("rebuild_only", n),
            &positions,
            |b, positions| {
                b.iter(|| {
                    grid.rebuild(positions).expect("rebuild");
                    black_box(grid.occupied_cells());
                });
            },
        );
    }
    group.finish();
}

criterion_group!(benches, neighbours);
criterion_main!(benches);
