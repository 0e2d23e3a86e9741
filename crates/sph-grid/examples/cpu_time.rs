//! Per-phase timing of a rebuild, one on-the-fly neighbour pass, building CSR lists and one pass
//! over them, and one forward (half-pair) walk, in wall time and in CPU time, on the jittered lattice of the criterion bench
//! (spacing Δx = 0.02 m, support 2Δx).
//!
//! On a shared machine wall time mostly measures the other processes; the CPU time the process
//! actually ran (Linux `/proc/self/task/*/schedstat`) is a steadier figure for comparing code
//! versions. Best of `repeats` runs; a third argument `sorted` first puts the positions in the
//! grid's cell order, as a solver that reorders its arrays every step sees them:
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo run --release -p sph-grid --example cpu_time -- 100 5 [sorted]
//! ```

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use sph_grid::{NeighborGrid, NeighborLists};

const SPACING: f32 = 0.02; // m
const SUPPORT_RADIUS: f32 = 2.0 * SPACING; // m

fn jittered_lattice(side: usize) -> Vec<Vec3> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut jitter = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.5 * SPACING
    };
    let mut positions = Vec::with_capacity(side * side * side);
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

/// CPU time of all threads of this process so far, ns (0 where `/proc` is unavailable).
fn process_cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .flatten()
        .filter_map(|task| std::fs::read_to_string(task.path().join("schedstat")).ok())
        .filter_map(|line| line.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let side: usize = args.next().map_or(Ok(46), |s| s.parse())?;
    let repeats: usize = args.next().map_or(Ok(5), |s| s.parse())?;
    let sorted = args.next().is_some_and(|a| a == "sorted");
    let mut positions = jittered_lattice(side);
    let n = positions.len();
    let mut grid = NeighborGrid::new(SUPPORT_RADIUS)?;
    if sorted {
        grid.rebuild(&positions)?;
        grid.reorder(&mut positions)?;
    }
    let mut sums = vec![0.0f32; n];
    let r2 = SUPPORT_RADIUS * SUPPORT_RADIUS;
    let mut lists = NeighborLists::new();
    // Wall then CPU time, ns: rebuild, on-the-fly pass, CSR build, CSR pass, forward walk.
    let mut best = [f64::MAX; 10];
    for _ in 0..repeats.max(1) {
        let (cpu0, wall0) = (process_cpu_ns(), Instant::now());
        grid.rebuild(&positions)?;
        let (cpu1, wall1) = (process_cpu_ns(), Instant::now());
        sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
            let mut acc = 0.0;
            grid.for_each_neighbor(i, SUPPORT_RADIUS, |_, _, d2| {
                let w = r2 - d2;
                acc += w * w * w;
            });
            *sum = acc;
        });
        let (cpu2, wall2) = (process_cpu_ns(), Instant::now());
        lists.build(&grid, SUPPORT_RADIUS);
        let (cpu3, wall3) = (process_cpu_ns(), Instant::now());
        sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
            let p = positions[i];
            let mut acc = 0.0;
            for j in lists.neighbors(i).iter() {
                let w = r2 - (p - positions[j as usize]).length_squared();
                acc += w * w * w;
            }
            *sum = acc;
        });
        let (cpu4, wall4) = (process_cpu_ns(), Instant::now());
        // Each unordered pair once; the sum over pairs stands in for a symmetric scatter.
        sums.par_iter_mut().enumerate().for_each(|(i, sum)| {
            let mut acc = 0.0;
            grid.for_each_forward_neighbor(i, SUPPORT_RADIUS, |_, _, d2| {
                let w = r2 - d2;
                acc += w * w * w;
            });
            *sum = acc;
        });
        let (cpu5, wall5) = (process_cpu_ns(), Instant::now());
        let run = [
            (wall1 - wall0).as_nanos() as f64,
            (wall2 - wall1).as_nanos() as f64,
            (wall3 - wall2).as_nanos() as f64,
            (wall4 - wall3).as_nanos() as f64,
            (wall5 - wall4).as_nanos() as f64,
            (cpu1 - cpu0) as f64,
            (cpu2 - cpu1) as f64,
            (cpu3 - cpu2) as f64,
            (cpu4 - cpu3) as f64,
            (cpu5 - cpu4) as f64,
        ];
        for (b, r) in best.iter_mut().zip(run) {
            *b = b.min(r);
        }
    }
    let mut pairs = 0usize;
    for i in 0..n {
        grid.for_each_neighbor(i, SUPPORT_RADIUS, |_, _, _| pairs += 1);
    }
    let per = |ns: f64| ns / n as f64;
    println!(
        "{n} particles{}, {} threads, {:.1} neighbours each, {} occupied cells",
        if sorted { " in cell order" } else { "" },
        rayon::current_num_threads(),
        pairs as f64 / n as f64,
        grid.occupied_cells()
    );
    for (what, b) in [("wall", &best[..5]), ("cpu ", &best[5..])] {
        println!(
            "{what}: rebuild {:.1}, on-the-fly pass {:.1}, CSR build {:.1}, CSR pass {:.1}, \
             forward walk {:.1} ns/particle",
            per(b[0]),
            per(b[1]),
            per(b[2]),
            per(b[3]),
            per(b[4])
        );
    }
    println!("(cpu: all threads summed; best of each phase over the repeats)");
    Ok(())
}
