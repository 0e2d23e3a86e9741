//! The grid's neighbour sets equal the O(N²) brute force, for random clouds and the awkward
//! cases: duplicates, points on cell faces, empty input, one particle, far offsets, particles
//! flying away, non-finite positions, radii larger than a cell, and after reordering.

use glam::Vec3;
use proptest::prelude::*;
use sph_grid::{GridError, NeighborGrid, NeighborLists, brute_force_neighbors};

/// The grid's neighbour set of every particle, sorted ascending.
fn grid_sets(grid: &NeighborGrid, radius: f32) -> Vec<Vec<usize>> {
    (0..grid.particle_count())
        .map(|i| {
            let mut js = Vec::new();
            grid.for_each_neighbor(i, radius, |j, _, _| js.push(j));
            js.sort_unstable();
            js
        })
        .collect()
}

/// The brute-force neighbour set of every particle (ascending by construction).
fn brute_sets(positions: &[Vec3], radius: f32) -> Vec<Vec<usize>> {
    positions
        .iter()
        .map(|&p| {
            if p.is_finite() {
                brute_force_neighbors(positions, p, radius)
            } else {
                Vec::new()
            }
        })
        .collect()
}

fn assert_matches_brute_force(positions: &[Vec3], cell_size: f32, radius: f32) {
    let mut grid = NeighborGrid::new(cell_size).expect("valid cell size");
    grid.rebuild(positions).expect("rebuild");
    assert_eq!(grid.particle_count(), positions.len());
    let got = grid_sets(&grid, radius);
    let want = brute_sets(positions, radius);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(
            g,
            w,
            "particle {i} at {:?}: grid (dense table: {}) differs from brute force",
            positions[i],
            grid.uses_dense_table()
        );
    }
    // CSR lists hold the same sets, in the same order as the on-the-fly walk.
    let mut lists = NeighborLists::new();
    lists.build(&grid, radius);
    assert_eq!(lists.len(), positions.len());
    for (i, w) in want.iter().enumerate() {
        let mut row: Vec<usize> = lists.neighbors(i).iter().map(|j| j as usize).collect();
        row.sort_unstable();
        assert_eq!(&row, w, "CSR row {i}");
    }
    assert_eq!(lists.pair_count(), want.iter().map(Vec::len).sum::<usize>());
}

fn vec3_in(extent: f32) -> impl Strategy<Value = Vec3> {
    (0.0..extent, 0.0..extent, 0.0..extent).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// A cloud with duplicates: random points, some repeated verbatim.
fn cloud_with_duplicates(extent: f32) -> impl Strategy<Value = Vec<Vec3>> {
    (
        prop::collection::vec(vec3_in(extent), 0..160),
        prop::collection::vec(any::<prop::sample::Index>(), 0..40),
    )
        .prop_map(|(mut points, dups)| {
            if !points.is_empty() {
                for d in dups {
                    let p = points[d.index(points.len())];
                    points.push(p);
                }
            }
            points
        })
}

/// Points whose coordinates are exact multiples of the cell size, or one ulp either side.
fn points_on_cell_faces(cell_size: f32) -> impl Strategy<Value = Vec<Vec3>> {
    let coord = (-3i32..4, -1i32..=1).prop_map(move |(k, nudge)| {
        let c = k as f32 * cell_size;
        match nudge {
            -1 => c.next_down(),
            1 => c.next_up(),
            _ => c,
        }
    });
    prop::collection::vec(
        (coord.clone(), coord.clone(), coord).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
        0..120,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn random_clouds_with_duplicates(
        points in cloud_with_duplicates(0.3),
        cell_size in 0.02f32..0.2,
        radius_fraction in 0.3f32..=1.0,
    ) {
        assert_matches_brute_force(&points, cell_size, cell_size * radius_fraction);
    }

    #[test]
    fn radius_equal_to_the_cell_size(
        points in cloud_with_duplicates(0.2),
        cell_size in 0.01f32..0.1,
    ) {
        assert_matches_brute_force(&points, cell_size, cell_size);
    }

    #[test]
    fn points_exactly_on_cell_faces(
        (cell_size, points) in prop::sample::select(vec![0.04f32, 0.1, 0.25, 1.0, 0.3])
            .prop_flat_map(|c| (Just(c), points_on_cell_faces(c))),
    ) {
        // Distances of exactly one cell are not neighbours (strict test), one ulp less are.
        assert_matches_brute_force(&points, cell_size, cell_size);
    }

    #[test]
    fn clouds_offset_by_1e5_m(
        points in cloud_with_duplicates(0.5),
        offset in prop::sample::select(vec![
            Vec3::splat(1.0e5), Vec3::new(-1.0e5, 3.0e4, 1.0e5), Vec3::new(0.0, -1.0e5, 0.0),
        ]),
        cell_size in 0.02f32..0.2,
    ) {
        // The shifted positions are whatever f32 values the shift rounds to (ulp 7.8 mm at 1e5
        // m); the brute force sees exactly those values.
        let shifted: Vec<Vec3> = points.iter().map(|&p| p + offset).collect();
        assert_matches_brute_force(&shifted, cell_size, cell_size);
    }

    #[test]
    fn a_particle_flying_away_switches_to_the_sparse_table(
        points in cloud_with_duplicates(0.3),
        far in prop::sample::select(vec![
            Vec3::new(1.0e7, 0.0, 0.0), Vec3::new(-3.0e8, 2.0e9, 5.0), Vec3::splat(1.0e30),
            Vec3::new(f32::MAX, -f32::MAX, 0.0), Vec3::new(84_000.0, 84_000.0, 84_000.0),
        ]),
        companions in 0usize..3,
    ) {
        let cell_size = 0.05;
        let mut all = points.clone();
        // The flyer, and maybe companions right next to it: they must find each other.
        all.push(far);
        for k in 0..companions {
            all.push(far + Vec3::new(0.01 * (k as f32 + 1.0), 0.0, 0.0));
        }
        assert_matches_brute_force(&all, cell_size, cell_size);
        let mut grid = NeighborGrid::new(cell_size).expect("valid");
        grid.rebuild(&all).expect("rebuild");
        if !points.is_empty() {
            prop_assert!(!grid.uses_dense_table(), "a flyer must not get a dense table");
        }
        prop_assert!(grid.occupied_cells() <= all.len());
    }

    #[test]
    fn scattered_clusters_use_the_sparse_table(
        centres in prop::collection::vec(vec3_in(2000.0), 1..6),
        offsets in prop::collection::vec((any::<prop::sample::Index>(), vec3_in(0.15)), 1..150),
    ) {
        // Clusters kilometres apart: the bounding box holds ~10¹⁵ cells, far too many for a
        // dense table, but each cluster is a dense little cloud.
        let points: Vec<Vec3> = offsets
            .iter()
            .map(|(c, o)| centres[c.index(centres.len())] + *o)
            .collect();
        assert_matches_brute_force(&points, 0.05, 0.05);
        let mut grid = NeighborGrid::new(0.05).expect("valid");
        grid.rebuild(&points).expect("rebuild");
        let first = centres[offsets[0].0.index(centres.len())];
        let far_apart = offsets
            .iter()
            .any(|(c, _)| centres[c.index(centres.len())].distance(first) > 100.0);
        if far_apart {
            prop_assert!(!grid.uses_dense_table());
        }
    }

    #[test]
    fn non_finite_positions_are_never_neighbours(
        points in cloud_with_duplicates(0.3),
        bad in prop::collection::vec(
            (any::<prop::sample::Index>(), prop::sample::select(vec![
                f32::NAN, f32::INFINITY, f32::NEG_INFINITY,
            ]), 0usize..3),
            0..10,
        ),
    ) {
        let mut points = points;
        for (at, value, axis) in bad {
            if points.is_empty() { break; }
            let i = at.index(points.len());
            points[i][axis] = value;
        }
        assert_matches_brute_force(&points, 0.05, 0.05);
        let mut grid = NeighborGrid::new(0.05).expect("valid");
        grid.rebuild(&points).expect("rebuild");
        let finite = points.iter().filter(|p| p.is_finite()).count();
        prop_assert_eq!(grid.finite_count(), finite);
        // Non-finite particles come last in the sort order.
        for &i in &grid.sorted_order().expect("not reordered")[finite..] {
            prop_assert!(!points[i as usize].is_finite());
        }
    }

    #[test]
    fn radius_larger_than_a_cell(points in cloud_with_duplicates(0.4), factor in 1.0f32..3.5) {
        let cell_size = 0.05;
        assert_matches_brute_force(&points, cell_size, cell_size * factor);
    }

    #[test]
    fn point_queries_anywhere(
        points in cloud_with_duplicates(0.3),
        probes in prop::collection::vec(
            (-0.1f32..0.4, -0.1f32..0.4, -0.1f32..0.4).prop_map(|(x, y, z)| Vec3::new(x, y, z)),
            1..20,
        ),
        radius_factor in 0.1f32..2.5,
    ) {
        let cell_size = 0.06;
        let radius = cell_size * radius_factor;
        let mut grid = NeighborGrid::new(cell_size).expect("valid");
        grid.rebuild(&points).expect("rebuild");
        for probe in probes.into_iter().chain([Vec3::splat(1.0e20), Vec3::splat(f32::NAN)]) {
            let mut got = Vec::new();
            grid.for_each_neighbor_of_point(probe, radius, |j, offset, dist2| {
                assert_eq!(offset, probe - points[j]);
                assert_eq!(dist2, offset.x * offset.x + offset.y * offset.y + offset.z * offset.z);
                got.push(j);
            });
            got.sort_unstable();
            prop_assert_eq!(got, brute_force_neighbors(&points, probe, radius));
        }
    }

    #[test]
    fn reordered_arrays_keep_neighbour_sets(points in cloud_with_duplicates(0.3)) {
        let cell_size = 0.05;
        let mut grid = NeighborGrid::new(cell_size).expect("valid");
        grid.rebuild(&points).expect("rebuild");
        let ids: Vec<usize> = (0..points.len()).collect();
        let mut sorted_points = points.clone();
        let mut sorted_ids = ids.clone();
        grid.reorder(&mut sorted_points).expect("same length");
        let mut via_permute = vec![0usize; ids.len()];
        grid.permute_into(&ids, &mut via_permute).expect("same length");
        grid.reorder(&mut sorted_ids).expect("same length");
        prop_assert_eq!(&via_permute, &sorted_ids);
        grid.mark_reordered();
        // In the new index space, the sets are the brute force of the reordered positions ...
        let got = grid_sets(&grid, cell_size);
        prop_assert_eq!(&got, &brute_sets(&sorted_points, cell_size));
        // ... and, mapped back through the ids, the original sets.
        let original = brute_sets(&points, cell_size);
        for (k, set) in got.iter().enumerate() {
            let mut back: Vec<usize> = set.iter().map(|&j| sorted_ids[j]).collect();
            back.sort_unstable();
            prop_assert_eq!(&back, &original[sorted_ids[k]]);
        }
    }

    /// Verlet lists: lists built with `radius + skin` still hold every pair now within
    /// `radius` while [`NeighborGrid::max_displacement_squared`] stays below `(skin / 2)²`,
    /// which equals the brute-force largest move (in the reordered index space too).
    #[test]
    fn verlet_lists_hold_every_pair_while_moves_stay_below_half_the_skin(
        points in cloud_with_duplicates(0.3),
        moves in prop::collection::vec(vec3_in(1.0), 300),
        skin_ratio in 0.05f32..0.5,
        reorder in any::<bool>(),
    ) {
        let radius = 0.04;
        let skin = skin_ratio * radius;
        let mut grid = NeighborGrid::new(radius + skin).expect("valid");
        grid.rebuild(&points).expect("rebuild");
        let mut built = points.clone();
        if reorder {
            grid.reorder(&mut built).expect("same length");
            grid.mark_reordered();
        }
        prop_assert_eq!(grid.max_displacement_squared(&built), 0.0);
        let mut lists = NeighborLists::new();
        lists.build(&grid, radius + skin);
        // Move every particle in any direction by less than skin / 2.
        let moved: Vec<Vec3> = built
            .iter()
            .zip(moves.iter().cycle())
            .map(|(&p, &m)| p + (m - Vec3::splat(0.5)).clamp_length_max(0.5) * skin * 0.999)
            .collect();
        let largest = built
            .iter()
            .zip(&moved)
            .map(|(a, b)| a.distance_squared(*b))
            .fold(0.0f32, f32::max);
        let reported = grid.max_displacement_squared(&moved);
        prop_assert!((reported - largest).abs() <= 1e-6 * largest.max(1e-12), "{reported} vs {largest}");
        prop_assert!(reported < (0.5 * skin) * (0.5 * skin));
        for (i, want) in brute_sets(&moved, radius).iter().enumerate() {
            let row = lists.neighbors(i);
            for &j in want {
                prop_assert!(row.contains(j as u32), "pair ({i}, {j}) missing from the lists");
            }
        }
    }
}

#[test]
fn max_displacement_is_infinite_for_new_counts_and_non_finite_positions() {
    let points = [Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0), Vec3::splat(f32::NAN)];
    let mut grid = NeighborGrid::new(0.05).expect("valid");
    grid.rebuild(&points[..2]).expect("rebuild");
    assert_eq!(grid.max_displacement_squared(&points[..2]), 0.0);
    // A particle added (emission) or removed: the lists no longer cover the index space.
    assert_eq!(grid.max_displacement_squared(&points), f32::INFINITY);
    assert_eq!(grid.max_displacement_squared(&points[..1]), f32::INFINITY);
    // A position that became NaN since the rebuild, or was NaN at the rebuild.
    assert_eq!(
        grid.max_displacement_squared(&[Vec3::ZERO, Vec3::splat(f32::NAN)]),
        f32::INFINITY
    );
    grid.rebuild(&points).expect("rebuild");
    assert_eq!(grid.max_displacement_squared(&points), f32::INFINITY);
    let moved = [Vec3::new(0.0, 0.003, 0.004), points[1], Vec3::ZERO];
    grid.rebuild(&moved[..2]).expect("rebuild");
    assert!((grid.max_displacement_squared(&points[..2]) - 0.005 * 0.005).abs() < 1e-9);
}

#[test]
fn empty_input_and_one_particle() {
    let mut grid = NeighborGrid::new(0.1).expect("valid");
    grid.rebuild(&[]).expect("rebuild");
    assert_eq!(grid.particle_count(), 0);
    assert_eq!(grid.occupied_cells(), 0);
    let mut visited = 0;
    grid.for_each_neighbor_of_point(Vec3::ZERO, 0.1, |_, _, _| visited += 1);
    assert_eq!(visited, 0);

    let one = [Vec3::new(-3.0, 2.0, 1.0e5)];
    assert_matches_brute_force(&one, 0.1, 0.1);
    grid.rebuild(&one).expect("rebuild");
    let mut seen = Vec::new();
    grid.for_each_neighbor(0, 0.1, |j, offset, dist2| seen.push((j, offset, dist2)));
    assert_eq!(
        seen,
        vec![(0, Vec3::ZERO, 0.0)],
        "a particle is its own neighbour"
    );

    // All-NaN input: kept, never neighbours.
    let nans = [Vec3::splat(f32::NAN); 3];
    grid.rebuild(&nans).expect("rebuild");
    assert_eq!(grid.particle_count(), 3);
    assert_eq!(grid.finite_count(), 0);
    grid.for_each_neighbor(1, 0.1, |_, _, _| visited += 1);
    assert_eq!(visited, 0);
}

#[test]
fn coincident_points_are_all_mutual_neighbours() {
    let points = vec![Vec3::new(0.3, -0.2, 7.0); 50];
    let mut grid = NeighborGrid::new(0.01).expect("valid");
    grid.rebuild(&points).expect("rebuild");
    for i in 0..points.len() {
        let mut count = 0;
        grid.for_each_neighbor(i, 0.01, |_, offset, dist2| {
            assert_eq!(offset, Vec3::ZERO);
            assert_eq!(dist2, 0.0);
            count += 1;
        });
        assert_eq!(count, points.len());
    }
}

#[test]
fn invalid_cell_sizes_are_rejected_with_their_value() {
    for bad in [0.0f32, -0.1, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let err = NeighborGrid::new(bad).expect_err("must reject");
        assert!(matches!(err, GridError::InvalidCellSize { .. }), "{err}");
        assert!(err.to_string().contains("support radius"), "{err}");
    }
}

#[test]
fn permutation_helpers_reject_wrong_lengths() {
    let mut grid = NeighborGrid::new(0.1).expect("valid");
    grid.rebuild(&[Vec3::ZERO, Vec3::ONE]).expect("rebuild");
    let mut short = vec![1.0f32];
    let err = grid.reorder(&mut short).expect_err("length 1 ≠ 2");
    assert_eq!(
        err,
        GridError::LengthMismatch {
            what: "reordered array",
            expected: 2,
            actual: 1
        }
    );
    let mut dst = [0u8; 3];
    assert!(grid.permute_into(&[1u8, 2], &mut dst).is_err());
}

#[test]
fn extreme_cell_sizes_stay_exact() {
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut unit = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for cell_size in [1.0e-30f32, 1.0e-6, 1.0e20, 1.0e30, f32::MAX] {
        for scale in [1.0e-30f32, 1.0e-6, 1.0, 1.0e19, 1.0e30] {
            let points: Vec<Vec3> = (0..60)
                .map(|_| Vec3::new(unit(), unit(), unit()) * scale * 4.0)
                .collect();
            assert_matches_brute_force(&points, cell_size, cell_size);
            assert_matches_brute_force(&points, cell_size, cell_size * 0.5);
        }
    }
}

/// Lists of a cloud whose sort order puts neighbours more than 2¹⁶ slots apart (a 200 × 200
/// cell sheet: the Morton order of y and z separates neighbouring rows by up to half the sheet)
/// store exactly the rows spanning 2¹⁶ or more as `u32` and all others as `u16` offsets, and
/// every row still holds exactly its neighbours, in the grid's visiting order.
#[test]
fn lists_store_far_apart_rows_wide_and_near_ones_narrow() {
    let spacing = 0.01f32;
    let radius = 0.02f32;
    // 2 × 256 × 256 particles on a sheet: 131 072 particles, rows of 2 cells per row of y.
    let mut positions = Vec::new();
    for y in 0..256 {
        for z in 0..256 {
            for x in 0..2 {
                positions.push(Vec3::new(
                    x as f32 * spacing,
                    y as f32 * spacing,
                    z as f32 * spacing,
                ));
            }
        }
    }
    let mut grid = NeighborGrid::new(radius).unwrap();
    grid.rebuild(&positions).unwrap();
    grid.reorder(&mut positions).unwrap();
    grid.mark_reordered();
    let mut lists = NeighborLists::new();
    lists.build(&grid, radius);
    // Every row as the grid visits it (the walk is checked against brute force above).
    let (mut wide_rows, mut wide_pairs) = (0, 0);
    for i in 0..positions.len() {
        let row: Vec<u32> = lists.neighbors(i).iter().collect();
        // The guarantee unsafe readers rely on, in every storage form.
        assert!(row.iter().all(|&j| (j as usize) < lists.len()), "row {i}");
        let mut walked = Vec::new();
        grid.for_each_neighbor(i, radius, |j, _, _| walked.push(j as u32));
        assert_eq!(row, walked, "row {i}");
        let (lo, hi) = row
            .iter()
            .fold((u32::MAX, 0), |(lo, hi), &j| (lo.min(j), hi.max(j)));
        if hi - lo > u32::from(u16::MAX) {
            wide_rows += 1;
            wide_pairs += row.len();
        }
    }
    assert!(wide_rows > 0, "the sheet has rows spanning 2¹⁶ or more");
    let share = lists.narrow_share();
    let expected = 1.0 - wide_pairs as f64 / lists.pair_count() as f64;
    assert!(
        (share - expected).abs() < 1e-12 && share < 1.0,
        "narrow share {share}, rows spanning < 2¹⁶ hold {expected}"
    );
    // Every 97th row against brute force (all of them would take seconds in debug builds).
    for i in (0..positions.len()).step_by(97) {
        let mut row: Vec<usize> = lists.neighbors(i).iter().map(|j| j as usize).collect();
        row.sort_unstable();
        assert_eq!(
            row,
            brute_force_neighbors(&positions, positions[i], radius),
            "row {i}"
        );
    }
    // Small clouds are narrow throughout: 2 bytes per stored pair.
    let small: Vec<Vec3> = positions[..4000].to_vec();
    grid.rebuild(&small).unwrap();
    lists.build(&grid, radius);
    assert_eq!(lists.narrow_share(), 1.0);
}
