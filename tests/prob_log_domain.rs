//! docs/model.md section 5 states the slice priors in the log domain, as one
//! sparse product: log(1 - P(S)) = A log(1 - P(C)), with factors equal to
//! zero (walls, P = 1) counted apart. The engine computes the same numbers
//! as plain products of the complements 1 - P(C), where a wall's factor is
//! the IEEE zero itself (`prob::slices`). This test computes the paper's
//! form with faer, A (`Incidence::to_faer`) times the two columns
//! log(1 - P_O), log(1 - P_R) and times the two indicator columns of
//! P = 1, and checks that both agree on every slice of a real sensor.

use cellc::ir::{Aggregate, Model};
use cellc::lower::testing::paper_example_a;
use cellc::lower::{Grid, lower_sensor, priors, sensor_pose};
use cellc::prob::cells::complements;
use cellc::prob::slices::{slice_complements, transmittance_pair};
use faer::Mat;

#[test]
fn the_log_domain_sparse_product_gives_the_engines_slice_priors() {
    let scenario = paper_example_a()
        .with_cell_size(0.09)
        .with_image_size(40, 30)
        .with_model(Model::Paper, Aggregate::Union);
    let grid = Grid::from_workcell(&scenario.workcell);
    let priors = priors(&scenario, &grid, false);
    let complements = complements(&priors.p_obstacle, &priors.p_robot);
    let n = grid.n_cells();
    let columns = [&priors.p_obstacle, &priors.p_robot];
    // log(1 - P) where P < 1, and the indicator of P = 1 (a zero factor).
    let logs = Mat::<f64>::from_fn(n, 2, |i, j| {
        let p = columns[j][i];
        if p < 1.0 { (-p).ln_1p() } else { 0.0 }
    });
    let ones = Mat::<f64>::from_fn(n, 2, |i, j| (columns[j][i] >= 1.0) as u8 as f64);
    let mut walls_seen = 0;
    let mut robot_slices = 0;
    for s in [0.0, 0.5] {
        let pose = sensor_pose(&scenario, 0, &[s]).unwrap();
        let incidence = lower_sensor(&grid, &scenario.sensors[0], &pose);
        let a = incidence.to_faer();
        let log_sums: Mat<f64> = a.as_ref() * logs.as_ref();
        let zero_counts: Mat<f64> = a.as_ref() * ones.as_ref();
        let mut r = 0;
        incidence.for_each_row(|row| {
            let cells = &incidence.cells[row.start as usize..row.end as usize];
            let q = slice_complements(&complements, cells);
            for j in 0..2 {
                let paper = if zero_counts[(r, j)] > 0.0 {
                    1.0
                } else {
                    -log_sums[(r, j)].exp_m1()
                };
                let engine = 1.0 - q[j];
                if zero_counts[(r, j)] > 0.0 {
                    // A wall makes the slice exactly 1 in both forms.
                    assert_eq!(engine, 1.0, "row {r}");
                    walls_seen += 1;
                } else {
                    assert!(
                        (engine - paper).abs() <= 1e-12 * paper.abs().max(1e-4),
                        "row {r}, column {j}: engine {engine}, log domain {paper}"
                    );
                }
                robot_slices += (j == 1 && paper > 0.0) as usize;
            }
            r += 1;
        });
        assert_eq!(r, a.nrows());
    }
    assert!(walls_seen > 20, "the wall is on some rays: {walls_seen}");
    assert!(
        robot_slices > 100,
        "the robot is on some rays: {robot_slices}"
    );
}

/// The consistent model's slice priors as one sparse product: the optical
/// depth of every slice is `L mu`, L the chord matrix
/// (`Incidence::to_faer_chords`), and `P(S) = 1 - exp(-L mu)`; the engine
/// multiplies per-entry transmittances instead (`slices::transmittance_pair`,
/// a Taylor polynomial for short optical depths). Both agree on every
/// slice of a real sensor, walls and the never-moving robot exactly 1.
#[test]
fn the_optical_depth_product_gives_the_engines_slice_priors() {
    let mut scenario = paper_example_a()
        .with_cell_size(0.09)
        .with_image_size(40, 30);
    scenario.occupancy.push(cellc::ir::Occupancy {
        name: "operator".into(),
        peak: 0.05,
        distribution: cellc::ir::Distribution::Uniform,
        height_m: Some((0.0, 1.9)),
        thickness_m: 0.3,
        thickness_span: None,
        span: None,
    });
    let grid = Grid::from_workcell(&scenario.workcell);
    let priors = priors(&scenario, &grid, false);
    let n = grid.n_cells();
    let columns = [&priors.mu_obstacle, &priors.mu_robot];
    let finite = Mat::<f64>::from_fn(n, 2, |i, j| {
        let mu = columns[j][i];
        if mu.is_finite() { mu } else { 0.0 }
    });
    let infinite = Mat::<f64>::from_fn(n, 2, |i, j| columns[j][i].is_infinite() as u8 as f64);
    let (mut blocked, mut attenuated) = (0, 0);
    for s in [0.0, 0.5] {
        let pose = sensor_pose(&scenario, 0, &[s]).unwrap();
        let incidence = lower_sensor(&grid, &scenario.sensors[0], &pose);
        let l = incidence.to_faer_chords();
        let depths: Mat<f64> = l.as_ref() * finite.as_ref();
        let walls: Mat<f64> = incidence.to_faer().as_ref() * infinite.as_ref();
        let mut r = 0;
        incidence.for_each_row(|row| {
            let mut q = [1.0, 1.0];
            for e in row.start as usize..row.end as usize {
                let mu = priors.mu_obstacle[incidence.cells[e] as usize];
                let mu_r = priors.mu_robot[incidence.cells[e] as usize];
                let t = transmittance_pair([incidence.chords[e] * mu, incidence.chords[e] * mu_r]);
                q[0] *= t[0];
                q[1] *= t[1];
            }
            for j in 0..2 {
                let engine = 1.0 - q[j];
                if walls[(r, j)] > 0.0 {
                    assert_eq!(engine, 1.0, "row {r}");
                    blocked += 1;
                } else {
                    let product = -(-depths[(r, j)]).exp_m1();
                    // 1 - prod(T) loses up to a few ulps of 1 to cancellation.
                    assert!(
                        (engine - product).abs() <= 1e-12 * product.abs() + 4.0 * f64::EPSILON,
                        "row {r}, column {j}: engine {engine}, L mu {product}"
                    );
                    attenuated += (product > 0.0) as usize;
                }
            }
            r += 1;
        });
    }
    assert!(
        blocked > 20,
        "the robot's fixed column blocks some rays: {blocked}"
    );
    assert!(
        attenuated > 1000,
        "the operator and the arm attenuate: {attenuated}"
    );
}
