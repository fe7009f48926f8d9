//! The fused pass (`prob::cells::sensor_cells_lowered`: each pixel lowered
//! as the per-sensor pass reaches it, the incidence never stored) against
//! the pass over the stored incidence of `lower_sensor`: the same bits, for
//! both sensor kinds, both models (and both aggregations of the paper's),
//! sub-rays, several poses and any thread count. `prob_real.rs` ties the stored pass to the loop-based
//! reference over the faer matrix A, so this closes the chain.

use cellc::ir::{Aggregate, Model, SensorKind};
use cellc::lower::incidence::{PixelLowering, RangeAndSlices};
use cellc::lower::testing::paper_example_a;
use cellc::lower::view::view_fractions;
use cellc::lower::{Grid, lower_sensor, priors, sensor_pose};
use cellc::prob::cells::{
    Aggregation, CellValues, SensorCells, attenuations, complements, sensor_cells,
    sensor_cells_lowered, sensor_cells_lowered_multi,
};

#[test]
fn the_fused_pass_gives_the_stored_pass_bit_for_bit() {
    let scenario = paper_example_a()
        .with_cell_size(0.09)
        .with_image_size(80, 60);
    let grid = Grid::from_workcell(&scenario.workcell);
    let priors = priors(&scenario, &grid, false);
    let complements = complements(&priors.p_obstacle, &priors.p_robot);
    let attenuations = attenuations(&priors.mu_obstacle, &priors.mu_robot);
    let mut checked = 0;
    for s in [0.0, 0.27, 0.6] {
        let pose = sensor_pose(&scenario, 0, &[s]).unwrap();
        for kind in [SensorKind::Depth, SensorKind::Presence] {
            for subrays in [1, 2] {
                let mut sensor = scenario.sensors[0].clone();
                sensor.kind = kind;
                sensor.subrays = subrays;
                if kind == SensorKind::Presence {
                    sensor.range_m = None;
                    sensor.slice_m = grid.cell_m;
                }
                let incidence = lower_sensor(&grid, &sensor, &pose);
                assert!(incidence.n_entries() > 10_000);
                let range = RangeAndSlices::of(&sensor, &grid);
                let lowering =
                    PixelLowering::new(&grid, sensor.width_px, sensor.height_px, &range, &pose);
                let view = view_fractions(&grid, 80, 60, &range, &pose);
                for aggregation in [
                    Aggregation::Union,
                    Aggregation::Mean,
                    Aggregation::ChordMean,
                ] {
                    let (values, view) = match aggregation {
                        Aggregation::ChordMean => (&attenuations, Some(view.as_slice())),
                        _ => (&complements, None),
                    };
                    let stored = sensor_cells(&incidence, kind, values, aggregation, view).unwrap();
                    let fused =
                        sensor_cells_lowered(&lowering, kind, values, aggregation, view).unwrap();
                    assert_same_bits(
                        &stored,
                        &fused,
                        &format!("s {s} {kind:?} k {subrays} {aggregation:?}"),
                    );
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 36);
}

#[test]
fn the_fused_pass_does_not_depend_on_the_thread_count() {
    for model in [Model::Paper, Model::Consistent] {
        let scenario = paper_example_a()
            .with_cell_size(0.09)
            .with_image_size(80, 60)
            .with_model(model, Aggregate::Union);
        let grid = Grid::from_workcell(&scenario.workcell);
        let priors = priors(&scenario, &grid, false);
        let (values, aggregation) = match model {
            Model::Paper => (
                complements(&priors.p_obstacle, &priors.p_robot),
                Aggregation::Union,
            ),
            Model::Consistent => (
                attenuations(&priors.mu_obstacle, &priors.mu_robot),
                Aggregation::ChordMean,
            ),
        };
        let sensor = &scenario.sensors[0];
        let pose = sensor_pose(&scenario, 0, &[0.4]).unwrap();
        let range = RangeAndSlices::of(sensor, &grid);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let view = view_fractions(&grid, 80, 60, &range, &pose);
                let view = (aggregation == Aggregation::ChordMean).then_some(view.as_slice());
                let lowering =
                    PixelLowering::new(&grid, sensor.width_px, sensor.height_px, &range, &pose);
                sensor_cells_lowered(&lowering, sensor.kind, &values, aggregation, view).unwrap()
            })
        };
        let one = run(1);
        assert!(one.seen.iter().filter(|&&s| s).count() > 1000);
        assert_same_bits(&one, &run(3), &format!("{model:?}: 1 vs 3 threads"));
    }
}

#[test]
fn the_fused_pass_refuses_complements_of_another_grid() {
    let scenario = paper_example_a().with_cell_size(0.3).with_image_size(8, 6);
    let grid = Grid::from_workcell(&scenario.workcell);
    let sensor = &scenario.sensors[0];
    let pose = sensor_pose(&scenario, 0, &[0.0]).unwrap();
    let range = RangeAndSlices::of(sensor, &grid);
    let lowering = PixelLowering::new(&grid, sensor.width_px, sensor.height_px, &range, &pose);
    let wrong = vec![[1.0, 1.0]; grid.n_cells() + 1];
    assert!(
        sensor_cells_lowered(&lowering, sensor.kind, &wrong, Aggregation::Union, None).is_err()
    );
    let right = vec![[0.0, 0.0]; grid.n_cells()];
    let short_view = vec![1.0f32; grid.n_cells() - 1];
    assert!(
        sensor_cells_lowered(
            &lowering,
            sensor.kind,
            &right,
            Aggregation::ChordMean,
            Some(&short_view)
        )
        .is_err()
    );
}

fn assert_same_bits(a: &SensorCells, b: &SensorCells, what: &str) {
    assert_eq!(a.seen, b.seen, "{what}: seen");
    assert_eq!(a.view, b.view, "{what}: view");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(bits(&a.p_ga) == bits(&b.p_ga), "{what}: P_GA differs");
    assert!(bits(&a.p_vda) == bits(&b.p_vda), "{what}: P_VDA differs");
}

/// Several sets of cell values in one walk (the operating conditions):
/// each set's result is the single pass's with that set alone, bit for
/// bit, for both kinds and every aggregation; and an operator moved in one
/// set changes that set's result only.
#[test]
fn one_walk_serves_several_conditions_bit_for_bit() {
    let scenario = paper_example_a()
        .with_cell_size(0.09)
        .with_image_size(80, 60);
    let grid = Grid::from_workcell(&scenario.workcell);
    let priors = priors(&scenario, &grid, false);
    // A second condition: a crowd everywhere, over the first one's priors
    // (an attenuation of 0.5 per metre more, P_O one tenth nearer 1).
    let p_o2: Vec<f64> = priors
        .p_obstacle
        .iter()
        .map(|p| 1.0 - 0.9 * (1.0 - p))
        .collect();
    let mu_o2: Vec<f64> = priors.mu_obstacle.iter().map(|m| m + 0.5).collect();
    let sets_complements = [
        complements(&priors.p_obstacle, &priors.p_robot),
        complements(&p_o2, &priors.p_robot),
    ];
    let sets_attenuations = [
        attenuations(&priors.mu_obstacle, &priors.mu_robot),
        attenuations(&mu_o2, &priors.mu_robot),
    ];
    let pose = sensor_pose(&scenario, 0, &[0.27]).unwrap();
    for kind in [SensorKind::Depth, SensorKind::Presence] {
        let mut sensor = scenario.sensors[0].clone();
        sensor.kind = kind;
        if kind == SensorKind::Presence {
            sensor.range_m = None;
            sensor.slice_m = grid.cell_m;
        }
        let range = RangeAndSlices::of(&sensor, &grid);
        let lowering = PixelLowering::new(&grid, sensor.width_px, sensor.height_px, &range, &pose);
        let view = view_fractions(&grid, 80, 60, &range, &pose);
        for aggregation in [
            Aggregation::Union,
            Aggregation::Mean,
            Aggregation::ChordMean,
        ] {
            let (sets, view) = match aggregation {
                Aggregation::ChordMean => (&sets_attenuations, Some(view.as_slice())),
                _ => (&sets_complements, None),
            };
            // Three sets (one group) and six (a group of four and one of
            // two, side by side per cell).
            for n_sets in [3, 6] {
                let refs: Vec<&[[f64; 2]]> = (0..n_sets)
                    .map(|k| sets[[0, 1, 0, 1, 1, 0][k]].as_slice())
                    .collect();
                let values = CellValues::interleave(&refs).unwrap();
                let multi = sensor_cells_lowered_multi(&lowering, kind, &values, aggregation, view)
                    .unwrap();
                assert_eq!(multi.len(), n_sets);
                for (k, set) in refs.iter().enumerate() {
                    let single =
                        sensor_cells_lowered(&lowering, kind, set, aggregation, view).unwrap();
                    assert_same_bits(
                        &single,
                        &multi[k],
                        &format!("{kind:?} {aggregation:?} set {k} of {n_sets}"),
                    );
                    assert_eq!(values.set(k).unwrap().as_ref(), *set);
                }
                // The sets differ, and so do their results.
                let differ = multi[0].p_ga != multi[1].p_ga || multi[0].p_vda != multi[1].p_vda;
                assert!(
                    differ,
                    "{kind:?} {aggregation:?}: the second set changed nothing"
                );
            }
        }
    }
    // No set: no result, and sets of different sizes are an error.
    let range = RangeAndSlices::of(&scenario.sensors[0], &grid);
    let lowering = PixelLowering::new(&grid, 80, 60, &range, &pose);
    let none = CellValues::interleave(&[]).unwrap();
    assert!(
        sensor_cells_lowered_multi(
            &lowering,
            SensorKind::Depth,
            &none,
            Aggregation::Union,
            None
        )
        .unwrap()
        .is_empty()
    );
    let short = vec![[1.0, 1.0]; 5];
    let refs: Vec<&[[f64; 2]]> = vec![&sets_complements[0], &short];
    assert!(CellValues::interleave(&refs).is_err());
    // A set of the wrong size for the grid is an error, not a panic.
    let refs: Vec<&[[f64; 2]]> = vec![&short, &short];
    let values = CellValues::interleave(&refs).unwrap();
    assert!(
        sensor_cells_lowered_multi(
            &lowering,
            SensorKind::Depth,
            &values,
            Aggregation::Union,
            None
        )
        .is_err()
    );
}
