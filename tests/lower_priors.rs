//! Tests of stage 3 (lower), priors: P_R against a brute-force count over
//! all cells and samples, forward kinematics against the closed form of a
//! 3R arm, and P_O of every distribution against its formula at chosen cells.

use cellc::ir::{Distribution, IDENTITY, Obstacle, Occupancy, Sampling, Shape};
use cellc::lower::robot::{
    bodies_in_world, forward_kinematics, radical_inverse, robot_prior, robot_prior_volume,
    sample_configurations,
};
use cellc::lower::shape::contains;
use cellc::lower::{Grid, priors, testing};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn forward_kinematics_matches_the_closed_form_of_a_3r_arm() {
    let robot = testing::arm_3r([0.1, -0.2, 0.05], 0.8, 0.6, 0.5, 0.08, [1, 1, 1]);
    for q in [[0.0, 0.0, 0.0], [0.7, -0.4, 1.1], [-2.5, 1.2, -0.3]] {
        let poses = forward_kinematics(&robot, &q);
        assert_eq!(poses.len(), 5);
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let shoulder = [0.1, -0.2, 0.85];
        let elbow = [
            shoulder[0] + 0.6 * c1 * q[1].cos(),
            shoulder[1] + 0.6 * s1 * q[1].cos(),
            shoulder[2] - 0.6 * q[1].sin(),
        ];
        let q23 = q[1] + q[2];
        let wrist = [
            elbow[0] + 0.5 * c1 * q23.cos(),
            elbow[1] + 0.5 * s1 * q23.cos(),
            elbow[2] - 0.5 * q23.sin(),
        ];
        for (frame, expected) in [(1, shoulder), (2, shoulder), (3, elbow), (4, wrist)] {
            let t = poses[frame].translation.vector;
            for a in 0..3 {
                assert!(
                    (t[a] - expected[a]).abs() < 1e-12,
                    "frame {frame} at {q:?}: {t:?} vs {expected:?}"
                );
            }
        }
        // The bodies: the column, then capsules shoulder-elbow and elbow-wrist.
        let bodies = bodies_in_world(&robot, &q);
        assert_eq!(bodies.len(), 3);
        match &bodies[2] {
            Shape::Capsule { a_m, b_m, radius_m } => {
                assert!((0..3).all(
                    |a| (a_m[a] - elbow[a]).abs() < 1e-12 && (b_m[a] - wrist[a]).abs() < 1e-12
                ));
                assert_eq!(*radius_m, 0.08);
            }
            other => panic!("expected a capsule, got {other:?}"),
        }
    }
    // A short configuration never panics: missing joints take 0.
    assert_eq!(forward_kinematics(&robot, &[0.3]).len(), 5);
}

#[test]
fn samples_follow_the_declared_scheme() {
    let mut robot = testing::arm_3r([0.0; 3], 0.8, 0.6, 0.5, 0.08, [2, 3, 1]);
    let samples = sample_configurations(&robot);
    assert_eq!(samples.len(), 6);
    // Joint 1 varies fastest, at the centres of equal sub-ranges.
    let (lo, hi) = robot.joints[0].range;
    assert!(close(samples[0][0], lo + 0.25 * (hi - lo)));
    assert!(close(samples[1][0], lo + 0.75 * (hi - lo)));
    let (lo2, hi2) = robot.joints[1].range;
    assert!(close(samples[2][1], lo2 + 0.5 * (hi2 - lo2)));
    assert!(close(samples[5][2], 0.0));
    robot.sampling = Sampling::Halton { n: 3 };
    let samples = sample_configurations(&robot);
    assert_eq!(samples.len(), 3);
    assert!(close(samples[0][0], lo + 0.5 * (hi - lo)));
    assert!(close(samples[1][1], lo2 + (2.0 / 3.0) * (hi2 - lo2)));
    assert_eq!(
        (
            radical_inverse(1, 2),
            radical_inverse(2, 2),
            radical_inverse(3, 2)
        ),
        (0.5, 0.25, 0.75)
    );
    assert!(close(radical_inverse(5, 3), 2.0 / 3.0 + 1.0 / 9.0));
}

#[test]
fn robot_prior_equals_a_brute_force_count() {
    let mut robot = testing::arm_3r([0.05, 0.0, 0.0], 0.5, 0.4, 0.3, 0.07, [3, 2, 3]);
    robot.padding_m = 0.02;
    let grid = Grid {
        origin_m: [-0.8, -0.8, 0.0],
        cell_m: 0.1,
        dims: [17, 17, 12],
    };
    let p_robot = robot_prior(&robot, &[], &grid, &|| {});
    let samples = sample_configurations(&robot);
    let mut counts = vec![0usize; grid.n_cells()];
    for q in &samples {
        let bodies = bodies_in_world(&robot, q);
        for (cell, count) in counts.iter_mut().enumerate() {
            if bodies.iter().any(|b| contains(b, grid.centre(cell))) {
                *count += 1;
            }
        }
    }
    let mut some_partial = false;
    for cell in 0..grid.n_cells() {
        assert_eq!(
            p_robot[cell],
            counts[cell] as f64 / samples.len() as f64,
            "cell {cell}"
        );
        some_partial |= p_robot[cell] > 0.0 && p_robot[cell] < 1.0;
    }
    assert!(some_partial, "the test robot must move through some cells");
    // The column under the shoulder is in every sample.
    let base_cell = grid.index(8, 8, 2);
    assert_eq!(p_robot[base_cell], 1.0);
    // The same bits with one and with three threads.
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| robot_prior(&robot, &[], &grid, &|| {}))
    };
    assert_eq!(run(1), p_robot);
    assert_eq!(run(3), p_robot);
}

/// The consistent model's P_R: per cell the share of its 27 lattice points
/// inside the robot, averaged over the samples, against a brute force that
/// tests every lattice point of every cell against every body with
/// `contains`; a robot with every kind of body (a cylinder, two capsules,
/// an attached box and sphere), padded.
#[test]
fn robot_volume_prior_equals_a_brute_force_lattice_count() {
    let mut robot = testing::arm_3r([0.05, 0.0, 0.0], 0.5, 0.4, 0.3, 0.07, [3, 2, 3]);
    robot.padding_m = 0.01;
    robot.bodies.push(cellc::ir::Body::Attached {
        frame: 4,
        shape: Shape::Box {
            centre_m: [0.05, 0.0, 0.0],
            half_extent_m: [0.06, 0.03, 0.08],
            rotation: [[0.8, -0.6, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 1.0]],
        },
    });
    robot.bodies.push(cellc::ir::Body::Attached {
        frame: 2,
        shape: Shape::Sphere {
            centre_m: [0.0; 3],
            radius_m: 0.11,
        },
    });
    let grid = Grid {
        origin_m: [-0.8, -0.8, 0.0],
        cell_m: 0.1,
        dims: [17, 17, 12],
    };
    let eps = 0.2;
    let volume = robot_prior_volume(&robot, &[], &grid, eps, &|| {});
    let samples = sample_configurations(&robot);
    let step = grid.cell_m / 3.0;
    let mut partial = 0;
    let mut weight_differs = 0;
    for cell in 0..grid.n_cells() {
        let c = grid.centre(cell);
        let (mut inside, mut weight) = (0usize, 0.0);
        for n in 0..27 {
            let o = |i: usize| (i as f64 - 1.0) * step;
            let p = [c[0] + o(n % 3), c[1] + o(n / 3 % 3), c[2] + o(n / 9)];
            let hits = samples
                .iter()
                .filter(|q| bodies_in_world(&robot, q).iter().any(|b| contains(b, p)))
                .count();
            inside += hits;
            let p_point = hits as f64 / samples.len() as f64;
            if p_point <= 1.0 - eps {
                weight += p_point;
            }
        }
        let expected = inside as f64 / (27.0 * samples.len() as f64);
        assert!(
            (volume.p_robot[cell] - expected).abs() < 1e-15,
            "cell {cell}: {} against {expected}",
            volume.p_robot[cell]
        );
        let weight = weight / 27.0;
        assert!(
            (volume.weight[cell] - weight).abs() < 1e-15,
            "weight of cell {cell}"
        );
        partial += (expected > 0.0 && expected < 1.0) as usize;
        weight_differs += (weight < expected - 1e-9) as usize;
    }
    assert!(partial > 50, "only {partial} partly covered cells");
    assert!(
        weight_differs > 10,
        "the pointwise rule must matter somewhere"
    );
    // A cell wholly inside in every sample is exactly 1, and weighs 0.
    let column = robot_prior_volume(
        &testing::arm_3r([0.0; 3], 0.5, 0.4, 0.3, 0.12, [3, 2, 3]),
        &[],
        &grid,
        eps,
        &|| {},
    );
    assert_eq!(column.p_robot[grid.index(8, 8, 2)], 1.0);
    assert_eq!(column.weight[grid.index(8, 8, 2)], 0.0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    assert_eq!(
        pool.install(|| robot_prior_volume(&robot, &[], &grid, eps, &|| {})),
        volume
    );
}

/// A box obstacle between two corners.
fn slab(name: &str, min_m: [f64; 3], max_m: [f64; 3]) -> Obstacle {
    Obstacle {
        name: name.into(),
        shape: Shape::Box {
            centre_m: std::array::from_fn(|a| 0.5 * (min_m[a] + max_m[a])),
            half_extent_m: std::array::from_fn(|a| 0.5 * (max_m[a] - min_m[a])),
            rotation: IDENTITY,
        },
        span: None,
    }
}

/// The z extent of a body (every body of the test arm is a capsule).
fn z_extent(body: &Shape) -> (f64, f64) {
    match body {
        Shape::Capsule { a_m, b_m, radius_m } => {
            (a_m[2].min(b_m[2]) - radius_m, a_m[2].max(b_m[2]) + radius_m)
        }
        other => panic!("expected a capsule, got {other:?}"),
    }
}

#[test]
fn samples_that_run_into_an_obstacle_are_left_out_of_p_r() {
    // The arm stands on a wide plate (z from -4 cm to 0) that its column
    // reaches into in every configuration; the arm can also swing down
    // into the plate.
    let mut robot = testing::arm_3r([0.05, 0.0, 0.0], 0.5, 0.4, 0.3, 0.07, [6, 5, 5]);
    robot.padding_m = 0.02;
    robot.joints[1].range = (-0.6, 1.4);
    let obstacles = vec![slab("plate", [-2.0, -2.0, -0.04], [2.0, 2.0, 0.0])];
    let grid = Grid {
        origin_m: [-0.8, -0.8, -0.2],
        cell_m: 0.1,
        dims: [17, 17, 14],
    };
    let samples = sample_configurations(&robot);
    // The plate meets a capsule when their z ranges overlap (the plate is
    // wider than the arm's reach).
    let meets = |body: &Shape| {
        let (lo, hi) = z_extent(body);
        lo <= 0.0 && hi >= -0.04
    };
    // Not mounted: the column meets the plate in every sample, so every
    // sample is a collision and P_R is 0.
    let unmounted = robot_prior(&robot, &obstacles, &grid, &|| {});
    assert!(unmounted.iter().all(|&p| p == 0.0));
    // Mounted: the column is fastened; the samples whose arm dips into the
    // plate are dropped.
    robot.mounted_on = vec![0];
    let p_robot = robot_prior(&robot, &obstacles, &grid, &|| {});
    let free: Vec<&Vec<f64>> = samples
        .iter()
        .filter(|q| !bodies_in_world(&robot, q)[1..].iter().any(meets))
        .collect();
    assert!(
        free.len() > samples.len() / 3 && free.len() < samples.len(),
        "the test arm must dip into the plate in some samples: {} of {} free",
        free.len(),
        samples.len()
    );
    let contacts = cellc::lower::robot::sample_contacts(&robot, &obstacles);
    assert_eq!(contacts.fastened, vec![true, false, false]);
    assert_eq!(contacts.n_free(), free.len());
    let mut counts = vec![0usize; grid.n_cells()];
    for q in &free {
        let bodies = bodies_in_world(&robot, q);
        for (cell, count) in counts.iter_mut().enumerate() {
            let centre = grid.centre(cell);
            let in_plate = contains(&obstacles[0].shape, centre);
            let column = contains(&bodies[0], centre) && !in_plate;
            if column || bodies[1..].iter().any(|b| contains(b, centre)) {
                *count += 1;
            }
        }
    }
    for cell in 0..grid.n_cells() {
        assert_eq!(
            p_robot[cell],
            counts[cell] as f64 / free.len() as f64,
            "cell {cell}"
        );
        if contains(&obstacles[0].shape, grid.centre(cell)) {
            assert_eq!(p_robot[cell], 0.0, "robot probability inside the plate");
        }
    }
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| robot_prior(&robot, &obstacles, &grid, &|| {}))
    };
    assert_eq!(run(1), p_robot);
    assert_eq!(run(3), p_robot);
}

#[test]
fn the_table_scenario_puts_no_robot_probability_inside_the_table() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/table-two-operators.cell");
    let checked = cellc::check::check_file(&path);
    let scenario = checked
        .scenario
        .expect("the table scenario checks")
        .with_cell_size(0.08);
    let robot = &scenario.robots[0];
    let grid = Grid::from_workcell(&scenario.workcell);
    let in_table = |cell: usize| {
        scenario
            .obstacles
            .iter()
            .any(|o| contains(&o.shape, grid.centre(cell)))
    };
    let count = |p: &[f64]| {
        (0..grid.n_cells())
            .filter(|&c| p[c] > 0.0 && in_table(c))
            .count()
    };
    // For the record: cells whose cube (not only its centre) overlaps the
    // table, the conservative wall cells of docs/model.md section 9.
    let touches_table = |cell: usize| {
        let centre = grid.centre(cell);
        scenario.obstacles.iter().any(|o| {
            let (lo, hi) = cellc::lower::shape::bounding_box(&o.shape);
            (0..3).all(|a| {
                centre[a] + 0.5 * grid.cell_m > lo[a] && centre[a] - 0.5 * grid.cell_m < hi[a]
            })
        })
    };
    let count_cubes = |p: &[f64]| {
        (0..grid.n_cells())
            .filter(|&c| p[c] > 0.0 && touches_table(c))
            .count()
    };
    // Every sample counted, as before `mounted on` and the contact test.
    let every_sample = robot_prior(robot, &[], &grid, &|| {});
    let p_robot = robot_prior(robot, &scenario.obstacles, &grid, &|| {});
    eprintln!(
        "cells inside the table with P_R > 0 at 8 cm: centres {} counting every sample, {} now; \
         cubes overlapping it {} and {}",
        count(&every_sample),
        count(&p_robot),
        count_cubes(&every_sample),
        count_cubes(&p_robot)
    );
    assert!(count(&every_sample) > 0);
    assert_eq!(count(&p_robot), 0);
}

fn occupancy(peak: f64, distribution: Distribution) -> Occupancy {
    Occupancy {
        name: "human".into(),
        peak,
        distribution,
        height_m: None,
        thickness_m: 0.3,
        thickness_span: None,
        span: None,
    }
}

#[test]
fn obstacle_prior_follows_each_formula() {
    let mut scenario = testing::scenario([0.0, 0.0, 0.0], [2.0, 1.0, 1.0], 0.25);
    let grid = Grid::from_workcell(&scenario.workcell);
    assert_eq!(grid.dims, [9, 5, 5]);
    let at = |ix, iy, iz| grid.index(ix, iy, iz);

    // Uniform inside a height band.
    let mut uniform = occupancy(0.2, Distribution::Uniform);
    uniform.height_m = Some((0.2, 0.6));
    scenario.occupancy = vec![uniform];
    let p = priors(&scenario, &grid, false).p_obstacle;
    assert_eq!(p[at(3, 2, 1)], 0.2);
    assert_eq!(p[at(3, 2, 2)], 0.2);
    assert_eq!(p[at(3, 2, 3)], 0.0, "z = 0.75 is above the band");
    assert_eq!(p[at(3, 2, 0)], 0.0);

    // Linear fall-off from the peak point (1, 0.5) in x and y to the walls.
    let linear = Distribution::Linear {
        peak_min_m: [1.0, 0.5, 0.0],
        peak_max_m: [1.0, 0.5, 0.0],
        axes: [true, true, false],
    };
    scenario.occupancy = vec![occupancy(0.5, linear)];
    let p = priors(&scenario, &grid, false).p_obstacle;
    assert_eq!(p[at(4, 2, 0)], 0.5, "at the peak");
    // (1.5, 0.5): the ray from the peak along +x reaches x = 2 at twice the distance.
    assert!(close(p[at(6, 2, 3)], 0.25));
    // (1.25, 0.75): along (1, 1) the ray leaves at y = 1 (t_b = 2).
    assert!(close(p[at(5, 3, 1)], 0.25));
    // (0.5, 0.25): along (-2, -1) the ray leaves at x = 0 (t_b = 2).
    assert!(close(p[at(2, 1, 4)], 0.25));
    assert_eq!(p[at(8, 2, 0)], 0.0, "on the wall");

    // Gaussian in x only.
    let gaussian = Distribution::Gaussian {
        mean_m: [1.0, 0.0, 0.0],
        sigma_m: [Some(0.5), None, None],
    };
    scenario.occupancy = vec![occupancy(0.3, gaussian)];
    let p = priors(&scenario, &grid, false).p_obstacle;
    assert!(close(p[at(6, 0, 4)], 0.3 * (-0.5f64).exp()));
    assert!(close(p[at(4, 4, 0)], 0.3));

    // Inside a sphere, combined with a uniform source: 1 - (1 - a)(1 - b).
    let ball = Distribution::Inside {
        shape: Shape::Sphere {
            centre_m: [0.5, 0.5, 0.5],
            radius_m: 0.3,
        },
    };
    scenario.occupancy = vec![occupancy(0.4, ball), occupancy(0.1, Distribution::Uniform)];
    let p = priors(&scenario, &grid, false).p_obstacle;
    assert!(close(p[at(2, 2, 2)], 1.0 - 0.6 * 0.9));
    assert!(close(p[at(2, 2, 4)], 0.1));

    // A static box is exactly 1 and overrides the occupancy.
    scenario.obstacles = vec![Obstacle {
        name: "wall".into(),
        shape: Shape::Box {
            centre_m: [1.5, 0.5, 0.5],
            half_extent_m: [0.1, 0.6, 0.6],
            rotation: IDENTITY,
        },
        span: None,
    }];
    let p = priors(&scenario, &grid, false).p_obstacle;
    assert_eq!(p[at(6, 0, 0)], 1.0);
    assert_eq!(p[at(6, 4, 4)], 1.0);
    assert!(close(p[at(7, 4, 4)], 0.1));
    assert!(p.iter().all(|&v| (0.0..=1.0).contains(&v)));
    // No robot: P_R is 0 everywhere.
    assert!(
        priors(&scenario, &grid, false)
            .p_robot
            .iter()
            .all(|&v| v == 0.0)
    );
}
