//! The sort order: a permutation, the same for any thread count (so simulations are
//! reproducible), and locality-preserving (after reordering, neighbours sit close in memory).

use glam::Vec3;
use sph_grid::{NeighborGrid, brute_force_neighbors};

const SPACING: f32 = 0.02;
const SUPPORT: f32 = 2.0 * SPACING;

/// A `side³` lattice with hashed jitter of ±0.25 spacing, listed in a scrambled order.
fn scrambled_lattice(side: usize) -> Vec<Vec3> {
    let n = side * side * side;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut positions: Vec<Vec3> = (0..n)
        .map(|k| {
            let lattice = Vec3::new(
                (k % side) as f32,
                ((k / side) % side) as f32,
                (k / (side * side)) as f32,
            );
            let mut jitter = || ((next() >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.5;
            (lattice + Vec3::new(jitter(), jitter(), jitter())) * SPACING
        })
        .collect();
    // Fisher–Yates with the same generator: the input order carries no locality.
    for i in (1..n).rev() {
        let j = (next() % (i as u64 + 1)) as usize;
        positions.swap(i, j);
    }
    positions
}

fn rebuild_with_threads(threads: usize, positions: &[Vec3]) -> NeighborGrid {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    pool.install(|| {
        let mut grid = NeighborGrid::new(SUPPORT).expect("valid");
        grid.rebuild(positions).expect("rebuild");
        grid
    })
}

#[test]
fn sort_order_is_a_permutation_independent_of_the_thread_count() {
    let positions = scrambled_lattice(36); // 46 656 particles: several counting-sort chunks
    let one = rebuild_with_threads(1, &positions);
    let three = rebuild_with_threads(3, &positions);
    assert!(one.uses_dense_table());
    assert_eq!(one.sorted_order(), three.sorted_order());
    let mut seen = vec![false; positions.len()];
    for &i in one.sorted_order().expect("not reordered") {
        assert!(!seen[i as usize], "index {i} appears twice");
        seen[i as usize] = true;
    }
    assert!(seen.iter().all(|&s| s));
    // Neighbour visits come in the same order too, and match the brute force.
    for i in (0..positions.len()).step_by(97) {
        let mut a = Vec::new();
        let mut b = Vec::new();
        one.for_each_neighbor(i, SUPPORT, |j, _, _| a.push(j));
        three.for_each_neighbor(i, SUPPORT, |j, _, _| b.push(j));
        assert_eq!(a, b);
        a.sort_unstable();
        assert_eq!(a, brute_force_neighbors(&positions, positions[i], SUPPORT));
    }
}

/// Mean `|i − j|` over all neighbour pairs: how far apart in memory neighbours are.
fn mean_index_distance(grid: &NeighborGrid) -> f64 {
    let (mut total, mut pairs) = (0.0f64, 0usize);
    for i in 0..grid.particle_count() {
        grid.for_each_neighbor(i, SUPPORT, |j, _, _| {
            total += (i as f64 - j as f64).abs();
            pairs += 1;
        });
    }
    total / pairs as f64
}

#[test]
fn reordering_puts_neighbours_close_in_memory() {
    let mut positions = scrambled_lattice(24); // 13 824 particles
    let n = positions.len() as f64;
    let mut grid = NeighborGrid::new(SUPPORT).expect("valid");
    grid.rebuild(&positions).expect("rebuild");
    let before = mean_index_distance(&grid);
    // Scrambled: neighbours are about N/3 apart, like random pairs.
    assert!(before > 0.25 * n, "before = {before}");
    grid.reorder(&mut positions).expect("same length");
    let held = grid.memory_bytes();
    assert!(!grid.is_reordered() && grid.sorted_order().is_some());
    grid.mark_reordered();
    // The order is now the identity and is not stored: 8 bytes per particle less, a later
    // `reorder` changes nothing, and the positions have not moved since the rebuild.
    assert!(grid.is_reordered() && grid.sorted_order().is_none());
    assert!(
        held - grid.memory_bytes() >= 8 * positions.len(),
        "{held} → {}",
        grid.memory_bytes()
    );
    let mut again = positions.clone();
    grid.reorder(&mut again).expect("same length");
    assert_eq!(again, positions);
    assert_eq!(grid.max_displacement_squared(&positions), 0.0);
    let after = mean_index_distance(&grid);
    // Sorted: neighbours are within a few rows of cells. A 24³ lattice has 12 cells per axis
    // of ~8 particles; one row of cells is ~100 particles, one layer ~1200. Z-ordered rows keep
    // the mean below half a layer (measured: ~470, i.e. 3.4 % of N, against ~N/3 before).
    assert!(after < 0.05 * n, "after = {after} (N = {n})");
    assert!(after * 8.0 < before, "before {before}, after {after}");
    // The reordered grid still answers exactly.
    for i in (0..positions.len()).step_by(61) {
        let mut js = Vec::new();
        grid.for_each_neighbor(i, SUPPORT, |j, _, _| js.push(j));
        js.sort_unstable();
        assert_eq!(js, brute_force_neighbors(&positions, positions[i], SUPPORT));
    }
    // Rebuilding from the reordered positions gives (nearly) the identity: the stable sort keeps
    // the order within cells.
    grid.rebuild(&positions).expect("rebuild");
    let fixed = grid
        .sorted_order()
        .expect("rebuilt")
        .iter()
        .enumerate()
        .filter(|&(k, &i)| k == i as usize)
        .count();
    assert_eq!(
        fixed,
        positions.len(),
        "sorting sorted input is the identity"
    );
}

/// `clear` releases everything a rebuild filled (the grid is as new: no particles, a few
/// bytes), and the next rebuild answers as before.
#[test]
fn clear_releases_the_rebuild_and_a_rebuild_restores_it() {
    let positions = scrambled_lattice(16);
    let mut grid = NeighborGrid::new(SUPPORT).expect("valid");
    let empty = grid.memory_bytes();
    grid.rebuild(&positions).expect("rebuild");
    let mut before = Vec::new();
    grid.for_each_neighbor(7, SUPPORT, |j, _, _| before.push(j));
    assert!(grid.memory_bytes() > empty + 20 * positions.len());
    grid.clear();
    assert_eq!(grid.particle_count(), 0);
    assert_eq!(grid.memory_bytes(), empty);
    assert_eq!(grid.cell_size(), SUPPORT);
    grid.rebuild(&positions).expect("rebuild");
    let mut after = Vec::new();
    grid.for_each_neighbor(7, SUPPORT, |j, _, _| after.push(j));
    assert_eq!(before, after);
}
