//! Tests of stage 3 (lower), sensor incidence: every row of A against a
//! brute-force slab test over all cells, for random poses on small grids
//! (focal centre inside and outside the grid), and the degenerate rays
//! (edges, corners, face planes, misses, sensors looking away).

use cellc::ir::{Sensor, SensorKind, Vec3};
use cellc::lower::incidence::{
    RangeAndSlices, centre_depth_m, lower_into, lower_two_pass, lower_with, subray_points,
    traversal_window,
};
use cellc::lower::traverse::{GridAxes, Ray, cell_interval, traverse, visit_bound};
use cellc::lower::{
    Grid, Incidence, SensorPose, lower_sensor, ray_direction, sensor_pose, testing,
};
use proptest::prelude::*;

/// Per pixel, the `(cell, bin)` entries and their chords by brute force:
/// every cell of the grid is slab-tested against every sub-ray (from t = 0,
/// no clipping), the cells in range are sorted by (depth, cell) and
/// deduplicated, and each chord is the slab test's interval length, summed
/// over the sub-rays that cross the cell and divided by their number.
fn brute_force(
    grid: &Grid,
    width: u32,
    height: u32,
    range: &RangeAndSlices,
    pose: &SensorPose,
) -> Vec<Vec<(u32, u32, f64)>> {
    let axes = GridAxes::new(grid);
    let mut pixels = Vec::new();
    for v in 0..height {
        for u in 0..width {
            let mut entries: Vec<(f64, u32, f64)> = Vec::new();
            for (pu, pv) in subray_points(u, v, range.subrays) {
                let Some(dir) = ray_direction(pose, pu, pv) else {
                    continue;
                };
                let ray = Ray::new(pose.position_m, dir);
                for cell in 0..grid.n_cells() {
                    let c = grid.coords(cell);
                    if let Some((enter, exit)) = cell_interval(&axes, &ray, c, 0.0, f64::INFINITY) {
                        let depth = centre_depth_m(&axes, pose.position_m, c);
                        if range.range_min_m <= depth && depth < range.range_max_m {
                            entries.push((depth, cell as u32, exit - enter));
                        }
                    }
                }
            }
            entries.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut merged: Vec<(f64, u32, f64)> = Vec::new();
            for e in entries {
                match merged.last_mut() {
                    Some(last) if last.1 == e.1 => last.2 += e.2,
                    _ => merged.push(e),
                }
            }
            let per_ray = 1.0 / f64::from(range.subrays * range.subrays);
            let bins: Vec<(u32, u32, f64)> = merged
                .iter()
                .map(|&(d, c, chord)| {
                    let bin = ((d - range.range_min_m) / range.slice_m).floor() as u32;
                    let chord = if range.subrays > 1 {
                        chord * per_ray
                    } else {
                        chord
                    };
                    (c, bin, chord)
                })
                .collect();
            pixels.push(bins);
        }
    }
    pixels
}

/// Checks the incidence against the brute force: the entries of every
/// pixel, the rows of A (faer), their labels and E.
fn assert_matches_brute_force(
    grid: &Grid,
    width: u32,
    height: u32,
    range: &RangeAndSlices,
    pose: &SensorPose,
) {
    let incidence = lower_with(grid, width, height, range, pose);
    assert_eq!(incidence, lower_two_pass(grid, width, height, range, pose));
    let expected = brute_force(grid, width, height, range, pose);
    assert_eq!(incidence.pixel_ptr.len(), expected.len() + 1);
    let mut expected_rows: Vec<(u32, u32, Vec<u32>)> = Vec::new();
    for (p, want) in expected.iter().enumerate() {
        let got: Vec<(u32, u32)> = incidence
            .pixel_entries(p)
            .map(|e| (incidence.cells[e], incidence.bins[e]))
            .collect();
        let want_cells: Vec<(u32, u32)> = want.iter().map(|&(c, b, _)| (c, b)).collect();
        assert_eq!(got, want_cells, "pixel {p}");
        for (e, &(_, _, chord)) in incidence.pixel_entries(p).zip(want) {
            let got = incidence.chords[e];
            // One ray: the slab test's own interval, bit for bit; sub-rays:
            // the same chords summed in another order.
            let exact = range.subrays == 1 && got == chord;
            assert!(
                exact || (range.subrays > 1 && (got - chord).abs() <= 1e-12 * chord),
                "pixel {p} entry {e}: chord {got} against {chord}"
            );
            assert!(got > 0.0);
        }
        for &(cell, bin, _) in want {
            match expected_rows.last_mut() {
                Some(row) if row.0 == p as u32 && row.1 == bin => row.2.push(cell),
                _ => expected_rows.push((p as u32, bin, vec![cell])),
            }
        }
    }
    let a = incidence.to_faer();
    assert_eq!(a.nrows(), expected_rows.len());
    assert_eq!(a.ncols(), grid.n_cells());
    assert_eq!(incidence.n_rows(), expected_rows.len());
    let labels = incidence.row_pixels_and_bins();
    for (r, (pixel, bin, mut cells)) in expected_rows.into_iter().enumerate() {
        cells.sort_unstable();
        let got: Vec<u32> = a.as_ref().symbolic().col_idx_of_row_raw(r).to_vec();
        assert_eq!(got, cells, "row {r}");
        assert!(a.as_ref().val_of_row(r).iter().all(|&v| v == 1.0));
        assert_eq!(labels[r], (pixel, bin));
    }
    let seen = incidence.seen();
    for (cell, &s) in seen.iter().enumerate() {
        assert_eq!(
            s,
            expected
                .iter()
                .any(|px| px.iter().any(|e| e.0 == cell as u32)),
            "E of cell {cell}"
        );
    }
}

fn small_grid(dims: [usize; 3], cell_m: f64, origin_m: Vec3) -> Grid {
    Grid {
        origin_m,
        cell_m,
        dims,
    }
}

fn pose_looking_at(sensor: &Sensor, position_m: Vec3, target_m: Vec3) -> Option<SensorPose> {
    let mut scenario = testing::scenario([0.0; 3], [1.0; 3], 0.5);
    let mut sensor = sensor.clone();
    sensor.mount = cellc::ir::Mount::Point {
        coords: position_m.map(cellc::ir::Affine::constant),
    };
    sensor.orientation = cellc::ir::Orientation::LookAt {
        target_m,
        up: [0.0, 0.0, 1.0],
    };
    scenario.sensors.push(sensor);
    sensor_pose(&scenario, 0, &[]).ok()
}

fn arb_point(lo: f64, hi: f64) -> impl Strategy<Value = Vec3> {
    [lo..hi, lo..hi, lo..hi]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random poses, inside and outside the grid, depth and presence, with
    /// and without sub-rays.
    #[test]
    fn every_row_matches_a_brute_force_slab_test(
        dims in [2usize..6, 2usize..6, 2usize..6],
        cell_m in 0.1f64..0.4,
        position_m in arb_point(-1.0, 2.0),
        target_m in arb_point(-0.5, 1.5),
        depth in any::<bool>(),
        range_min_m in 0.0f64..0.8,
        range_len_m in 0.2f64..3.0,
        slice_m in 0.05f64..0.4,
        subrays in 1u32..4,
        (width, height) in (1u32..7, 1u32..6),
    ) {
        let kind = if depth { SensorKind::Depth } else { SensorKind::Presence };
        let mut sensor = testing::sensor("s", kind, width, height, position_m, target_m);
        sensor.fov_h_rad = 1.2;
        sensor.fov_v_rad = 0.9;
        let grid = small_grid(dims, cell_m, [0.0, 0.1, -0.2]);
        let Some(pose) = pose_looking_at(&sensor, position_m, target_m) else { return Ok(()) };
        let range = if depth {
            RangeAndSlices { range_min_m, range_max_m: range_min_m + range_len_m, slice_m, subrays, growth: 0.0 }
        } else {
            RangeAndSlices { range_min_m: 0.0, range_max_m: f64::INFINITY, slice_m, subrays, growth: 0.0 }
        };
        assert_matches_brute_force(&grid, width, height, &range, &pose);
    }

    /// The traversal against an independent slab test written with
    /// divisions on the cube bounds (it may differ only on exact ties, which
    /// random rays do not hit), so the shared crossing-time code is checked
    /// too.
    #[test]
    fn traversal_visits_the_cubes_an_independent_slab_test_finds(
        dims in [1usize..7, 1usize..7, 1usize..7],
        origin_m in arb_point(-1.0, 3.0),
        dir in arb_point(-1.0, 1.0),
    ) {
        let grid = small_grid(dims, 0.37, [0.2, -0.1, 0.3]);
        let axes = GridAxes::new(&grid);
        let Some(dir) = cellc::lower::geom::normalize(dir) else { return Ok(()) };
        let ray = Ray::new(origin_m, dir);
        let mut visited = Vec::new();
        let mut chords = Vec::new();
        traverse(&axes, &ray, 0.0, f64::INFINITY, |x, y, z, chord| {
            visited.push(grid.index(x, y, z));
            chords.push(chord);
        });
        prop_assert!(visit_bound(&axes, &ray, 0.0, f64::INFINITY) >= visited.len());
        let mut expected = Vec::new();
        for cell in 0..grid.n_cells() {
            let centre = grid.centre(cell);
            let (mut enter, mut exit) = (0.0f64, f64::INFINITY);
            for a in 0..3 {
                let lo = (centre[a] - grid.cell_m / 2.0 - origin_m[a]) / dir[a];
                let hi = (centre[a] + grid.cell_m / 2.0 - origin_m[a]) / dir[a];
                enter = enter.max(lo.min(hi));
                exit = exit.min(lo.max(hi));
            }
            if enter < exit {
                expected.push((enter, cell, exit - enter));
            }
        }
        expected.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (got, want) in chords.iter().zip(&expected) {
            // The chord is the length of the cell's interval (computed here
            // with a division instead of a multiplication by 1 / d).
            prop_assert!((got - want.2).abs() <= 1e-12, "chord {} against {}", got, want.2);
        }
        let expected: Vec<usize> = expected.into_iter().map(|e| e.1).collect();
        prop_assert_eq!(visited, expected);
    }
}

/// The cells a ray visits, unclipped.
fn visit(grid: &Grid, origin_m: Vec3, dir: Vec3) -> Vec<[usize; 3]> {
    let axes = GridAxes::new(grid);
    let mut cells = Vec::new();
    traverse(
        &axes,
        &Ray::new(origin_m, dir),
        0.0,
        f64::INFINITY,
        |x, y, z, _| cells.push([x, y, z]),
    );
    cells
}

#[test]
fn a_ray_through_edges_steps_both_axes_at_once() {
    let grid = small_grid([4, 4, 2], 1.0, [0.0; 3]);
    let d = std::f64::consts::FRAC_1_SQRT_2;
    // From (-1, -1, 0.2) along (1, 1, 0): through the edges at (i + 0.5, i + 0.5).
    let cells = visit(&grid, [-1.0, -1.0, 0.2], [d, d, 0.0]);
    assert_eq!(cells, vec![[0, 0, 0], [1, 1, 0], [2, 2, 0], [3, 3, 0]]);
}

#[test]
fn a_ray_through_corners_visits_only_the_diagonal() {
    let grid = small_grid([3, 3, 3], 1.0, [0.0; 3]);
    let d = 1.0 / 3f64.sqrt();
    let cells = visit(&grid, [-1.0, -1.0, -1.0], [d, d, d]);
    assert_eq!(cells, vec![[0, 0, 0], [1, 1, 1], [2, 2, 2]]);
    // And backwards from beyond the far corner.
    let cells = visit(&grid, [3.0, 3.0, 3.0], [-d, -d, -d]);
    assert_eq!(cells, vec![[2, 2, 2], [1, 1, 1], [0, 0, 0]]);
}

#[test]
fn a_ray_in_a_face_plane_belongs_to_the_upper_cell() {
    let grid = small_grid([3, 3, 3], 1.0, [0.0; 3]);
    // y = 0.5 is the face between iy = 0 and iy = 1.
    assert_eq!(
        visit(&grid, [-1.0, 0.5, 0.0], [1.0, 0.0, 0.0]),
        vec![[0, 1, 0], [1, 1, 0], [2, 1, 0]]
    );
    // Along an edge line: y = 0.5 and z = 1.5.
    assert_eq!(
        visit(&grid, [3.0, 0.5, 1.5], [-1.0, 0.0, 0.0]),
        vec![[2, 1, 2], [1, 1, 2], [0, 1, 2]]
    );
    // The upper face of the grid box is outside (half-open cells).
    assert!(visit(&grid, [-1.0, 2.5, 0.0], [1.0, 0.0, 0.0]).is_empty());
    assert_eq!(visit(&grid, [-1.0, -0.5, 0.0], [1.0, 0.0, 0.0]).len(), 3);
}

#[test]
fn rays_that_miss_or_look_away_cross_nothing() {
    let grid = small_grid([3, 3, 3], 1.0, [0.0; 3]);
    assert!(visit(&grid, [-5.0, -5.0, 0.0], [0.0, -1.0, 0.0]).is_empty());
    assert!(visit(&grid, [-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]).is_empty());
    let d = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        visit(&grid, [-3.0, 0.0, 0.0], [d, 0.0, d]).is_empty(),
        "passes above the box"
    );
    assert!(visit(&grid, [0.0, 0.0, 0.0], [f64::NAN, 0.0, 1.0]).is_empty());
    // A whole sensor looking away from the grid has no entries.
    let mut scenario = testing::scenario([0.0; 3], [1.0; 3], 0.25);
    scenario.sensors.push(testing::sensor(
        "away",
        SensorKind::Presence,
        8,
        6,
        [-1.0, 0.5, 0.5],
        [-2.0, 0.5, 0.5],
    ));
    let grid = Grid::from_workcell(&scenario.workcell);
    let pose = sensor_pose(&scenario, 0, &[]).unwrap();
    let incidence = lower_sensor(&grid, &scenario.sensors[0], &pose);
    assert_eq!(incidence.n_entries(), 0);
    assert_eq!(incidence.to_faer().nrows(), 0);
    assert!(incidence.seen().iter().all(|s| !s));
}

#[test]
fn a_focal_centre_inside_the_grid_starts_in_its_own_cell() {
    let grid = small_grid([5, 5, 5], 1.0, [0.0; 3]);
    for dir in [
        [1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.6, -0.48, 0.64],
        [-0.36, 0.48, -0.8],
    ] {
        let cells = visit(&grid, [2.2, 1.7, 3.4], dir);
        assert_eq!(cells[0], [2, 2, 3], "{dir:?}");
        // Every consecutive pair of cells shares a face (no diagonal jumps
        // for a generic ray).
        for pair in cells.windows(2) {
            let steps: usize = (0..3).map(|a| pair[0][a].abs_diff(pair[1][a])).sum();
            assert_eq!(steps, 1);
        }
    }
}

#[test]
fn the_range_clips_by_centre_depth_and_bins_start_at_range_min() {
    // A single-pixel sensor looking down the x axis of a 10 x 1 x 1 row.
    let grid = small_grid([10, 1, 1], 1.0, [0.0; 3]);
    let pose = SensorPose {
        position_m: [-0.5, 0.0, 0.0],
        rotation: [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
        projection: cellc::lower::PixelRays::Pinhole {
            k: [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]],
        },
    };
    // Centre depths are 0.5, 1.5, ..., 9.5.
    let range = RangeAndSlices {
        range_min_m: 1.5,
        range_max_m: 5.5,
        slice_m: 2.0,
        subrays: 1,
        growth: 0.0,
    };
    let incidence = lower_with(&grid, 1, 1, &range, &pose);
    assert_eq!(incidence.cells, vec![1, 2, 3, 4]);
    assert_eq!(incidence.bins, vec![0, 0, 1, 1]);
    assert_eq!(incidence.row_pixels_and_bins(), vec![(0, 0), (0, 1)]);
}

#[test]
fn the_example_sensor_is_deterministic_across_thread_counts() {
    let mut scenario = testing::paper_example_a()
        .with_cell_size(0.09)
        .with_image_size(40, 30);
    scenario.robots.clear();
    let grid = Grid::from_workcell(&scenario.workcell);
    let pose = sensor_pose(&scenario, 0, &[0.3]).unwrap();
    let run = |threads: usize| -> Incidence {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| lower_sensor(&grid, &scenario.sensors[0], &pose))
    };
    let one = run(1);
    assert!(one.n_entries() > 1000);
    assert_eq!(one, run(3));
    // Lowering into the allocations of another pose gives the same result.
    let other = sensor_pose(&scenario, 0, &[0.8]).unwrap();
    let mut reused = lower_sensor(&grid, &scenario.sensors[0], &other);
    let range = RangeAndSlices::of(&scenario.sensors[0], &grid);
    lower_into(&grid, 40, 30, &range, &pose, &mut reused);
    assert_eq!(reused, one);
}

/// The packet walk (four rays in the lanes of a vector, `lower::packet`)
/// must give the scalar walk's entries bit for bit, ties included. Poses
/// whose focal centre lies on grid nodes and face planes, with pixel rays
/// whose direction components are equal (so that face times tie exactly),
/// checked against the scalar two-pass lowering and the brute force.
#[test]
fn the_packet_walk_matches_the_scalar_walk_on_tie_heavy_poses() {
    let grid = small_grid([8, 8, 8], 0.1, [0.05; 3]);
    let axes = GridAxes::new(&grid);
    let range = RangeAndSlices {
        range_min_m: 0.0,
        range_max_m: 10.0,
        slice_m: 0.05,
        subrays: 1,
        growth: 0.0,
    };
    let focal_points = [
        [0.4, 0.4, -0.3],
        [0.4, 0.4, 0.4],
        [0.3, 0.5, 0.2],
        [0.0, 0.0, -0.1],
        [-0.2, 0.4, -0.2],
    ];
    for (i, &position_m) in focal_points.iter().enumerate() {
        for focal in [1.25, 2.5, 5.0] {
            let pose = SensorPose {
                position_m,
                rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                projection: cellc::lower::PixelRays::Pinhole {
                    k: [[focal, 0.0, 2.5], [0.0, focal, 2.5], [0.0, 0.0, 1.0]],
                },
            };
            if i == 0 && focal == 2.5 {
                // On x86-64 with AVX2 (every development and CI machine so
                // far) this test exercises the packet walk itself.
                let packet =
                    cellc::lower::packet::Packet::new(&grid, &axes, &pose, &range, (0.0, 10.0));
                if cfg!(target_arch = "x86_64") && std::arch::is_x86_feature_detected!("avx2") {
                    assert!(packet.is_some(), "the packet walk declined a small grid");
                }
            }
            assert_matches_brute_force(&grid, 5, 5, &range, &pose);
        }
    }
}

/// The same on the paper's example A at a coarse resolution: thousands of
/// rays through the wall, the floor and the grid's sides.
#[test]
fn the_packet_walk_matches_the_scalar_walk_on_the_example() {
    let mut scenario = testing::paper_example_a()
        .with_cell_size(0.06)
        .with_image_size(64, 48);
    scenario.robots.clear();
    let grid = Grid::from_workcell(&scenario.workcell);
    let range = RangeAndSlices::of(&scenario.sensors[0], &grid);
    for s in [0.0, 0.37, 0.8] {
        let pose = sensor_pose(&scenario, 0, &[s]).unwrap();
        let fast = lower_with(&grid, 64, 48, &range, &pose);
        assert!(fast.n_entries() > 10_000);
        assert_eq!(
            fast,
            lower_two_pass(&grid, 64, 48, &range, &pose),
            "s = {s}"
        );
    }
}

/// Each vector kernel of this machine (AVX-512 with eight lanes, AVX2 with
/// four), driven directly: every lane it reports as complete holds exactly
/// the scalar path's entries for its pixel, and it reports nearly every
/// lane complete (the rest go to the scalar path, which sorts).
#[test]
fn every_packet_kernel_matches_the_scalar_walk_lane_by_lane() {
    use cellc::lower::packet::{Packet, available_kernels};
    let kernels = available_kernels();
    if cfg!(target_arch = "x86_64") && std::arch::is_x86_feature_detected!("avx2") {
        assert!(!kernels.is_empty());
    }
    let mut scenario = testing::paper_example_a()
        .with_cell_size(0.06)
        .with_image_size(64, 48);
    scenario.robots.clear();
    let grid = Grid::from_workcell(&scenario.workcell);
    let axes = GridAxes::new(&grid);
    let range = RangeAndSlices::of(&scenario.sensors[0], &grid);
    let window = traversal_window(&grid, &range);
    for kernel in kernels {
        for s in [0.0, 0.55] {
            let pose = sensor_pose(&scenario, 0, &[s]).unwrap();
            let reference = lower_two_pass(&grid, 64, 48, &range, &pose);
            let packet = Packet::with_kernel(kernel, &grid, &axes, &pose, &range, window)
                .expect("an available kernel");
            let mut out = packet.out();
            let (mut complete, mut total) = (0, 0);
            for first in (0..64 * 48).step_by(packet.lanes()) {
                let dirs: Vec<Option<Vec3>> = (first..first + packet.lanes())
                    .map(|p| ray_direction(&pose, (p % 64) as f64 + 0.5, (p / 64) as f64 + 0.5))
                    .collect();
                packet.walk(&axes, &dirs, &mut out);
                for l in 0..packet.lanes() {
                    total += 1;
                    if let Some(lane) = out.lane(l) {
                        complete += 1;
                        let e = reference.pixel_entries(first + l);
                        assert_eq!(
                            lane.cells,
                            &reference.cells[e.clone()],
                            "{kernel:?} pixel {}",
                            first + l
                        );
                        assert_eq!(
                            lane.bins,
                            &reference.bins[e.clone()],
                            "{kernel:?} pixel {}",
                            first + l
                        );
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(
                            bits(lane.chords),
                            bits(&reference.chords[e]),
                            "{kernel:?} pixel {}: chords",
                            first + l
                        );
                    }
                }
            }
            assert!(
                complete * 100 >= total * 99,
                "{kernel:?}: {complete} of {total} lanes complete"
            );
        }
    }
}

/// The packet walk declines what its lanes cannot hold: a non-positive
/// slice width, and grids whose lane buffers would need indices of 2^31
/// or more; the scalar path lowers those.
#[test]
fn the_packet_walk_declines_what_its_lanes_cannot_hold() {
    use cellc::lower::packet::{Packet, available_kernels};
    let pose = SensorPose {
        position_m: [-1.0, 0.5, 0.5],
        rotation: [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
        projection: cellc::lower::PixelRays::Pinhole {
            k: [[4.0, 0.0, 4.0], [0.0, 4.0, 4.0], [0.0, 0.0, 1.0]],
        },
    };
    let mut range = RangeAndSlices {
        range_min_m: 0.0,
        range_max_m: 10.0,
        slice_m: -0.1,
        subrays: 1,
        growth: 0.0,
    };
    let small = small_grid([4, 4, 4], 0.25, [0.125; 3]);
    // One long row of cells: fewer than 2^31 of them, but 8 lane buffers of
    // nx + ny + nz + 1 entries would need larger indices.
    let long = small_grid([(1 << 28) + 1, 1, 1], 0.01, [0.0; 3]);
    for kernel in available_kernels() {
        let axes = GridAxes::new(&small);
        assert!(Packet::with_kernel(kernel, &small, &axes, &pose, &range, (0.0, 10.0)).is_none());
        range.slice_m = 0.1;
        assert!(Packet::with_kernel(kernel, &small, &axes, &pose, &range, (0.0, 10.0)).is_some());
        // (Axes that do not match their grid are declined too, without
        // being read.)
        let long_axes = GridAxes {
            faces: [vec![0.0, 1.0], vec![0.0, 1.0], vec![0.0, 1.0]],
            centres: [vec![0.5], vec![0.5], vec![0.5]],
            dims: long.dims,
        };
        let declined = Packet::with_kernel(kernel, &long, &long_axes, &pose, &range, (0.0, 10.0));
        assert!(declined.is_none(), "{kernel:?}");
        range.slice_m = -0.1;
    }
}
