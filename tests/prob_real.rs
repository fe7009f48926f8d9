//! Stage 4 tests on the real lowering: a coarse version of the paper's
//! example A (both sensor kinds, both models and both aggregations of the
//! paper's) against the loop-based reference over stage 3's matrices A and
//! L, and the mirror symmetry of J along the circle.

mod prob_common;

use cellc::ir::{Aggregate, Model, Scenario, SensorKind};
use cellc::lower::incidence::RangeAndSlices;
use cellc::lower::testing::paper_example_a;
use cellc::lower::view::view_fractions;
use cellc::prob::Evaluator;
use prob_common::{MODELS, close, reference};

/// Example A at 15 cm cells and 40 x 30 pixels (7,581 cells), with a
/// human-like obstacle prior so that both cost terms are non-zero.
fn coarse_example(kind: SensorKind, model: (Model, Aggregate)) -> Scenario {
    let mut scenario = paper_example_a()
        .with_cell_size(0.15)
        .with_image_size(40, 30);
    scenario.sensors[0].kind = kind;
    if kind == SensorKind::Presence {
        scenario.sensors[0].range_m = None;
        scenario.sensors[0].slice_m = 0.15;
    }
    scenario.objective.model = model.0;
    scenario.objective.aggregate = model.1;
    scenario.objective.k = 14.0;
    scenario.occupancy.push(cellc::ir::Occupancy {
        name: "operator".into(),
        peak: 0.05,
        distribution: cellc::ir::Distribution::Gaussian {
            mean_m: [0.3, 0.0, 1.0],
            sigma_m: [Some(0.4), Some(0.4), None],
        },
        height_m: Some((0.0, 1.9)),
        thickness_m: 0.3,
        thickness_span: None,
        span: None,
    });
    scenario
}

#[test]
fn real_lowering_matches_the_reference() {
    for kind in [SensorKind::Depth, SensorKind::Presence] {
        for model in MODELS {
            let scenario = coarse_example(kind, model);
            let evaluator = Evaluator::new(&scenario, false).unwrap();
            for s in [0.0, 0.3, 0.55] {
                let (evaluation, fields) = evaluator.evaluate_with_fields(&[s]).unwrap();
                let pose = cellc::lower::sensor_pose(&scenario, 0, &[s]).unwrap();
                let sensor = &scenario.sensors[0];
                let incidence = cellc::lower::lower_sensor(evaluator.grid(), sensor, &pose);
                let range = RangeAndSlices::of(sensor, evaluator.grid());
                let view = view_fractions(evaluator.grid(), 40, 30, &range, &pose);
                let expected = reference(
                    &[(kind, &incidence, Some(&view))],
                    evaluator.priors(),
                    &scenario.objective,
                    &[pose.position_m],
                    evaluator.grid().dims,
                );
                let what = format!("{kind:?}, {model:?}, s = {s}");
                assert!(
                    evaluation.so > 0.0 && evaluation.uo > 0.0,
                    "{what}: both terms present"
                );
                assert!(
                    close(evaluation.j, expected.j, 1e-12),
                    "{what}: J {} vs {}",
                    evaluation.j,
                    expected.j
                );
                for (g, w) in fields.p_so.iter().zip(&expected.p_so) {
                    assert!((g - w).abs() <= 1e-12, "{what}: P_SO {g} vs {w}");
                }
                for (g, w) in fields.p_uo.iter().zip(&expected.p_uo) {
                    assert!((g - w).abs() <= 1e-12, "{what}: P_UO {g} vs {w}");
                }
            }
        }
    }
}

#[test]
fn j_is_mirror_symmetric_along_the_circle() {
    // Example A without the operator is symmetric under y -> -y, which
    // maps the sensor at s to the sensor at 1 - s.
    for model in [Model::Paper, Model::Consistent] {
        let scenario = paper_example_a()
            .with_cell_size(0.15)
            .with_image_size(40, 30)
            .with_model(model, Aggregate::Union);
        let evaluator = Evaluator::new(&scenario, false).unwrap();
        for s in [0.1, 0.2, 0.35] {
            let a = evaluator.evaluate(&[s]).unwrap().j;
            let b = evaluator.evaluate(&[1.0 - s]).unwrap().j;
            assert!(a > 0.0);
            assert!(
                close(a, b, 1e-12),
                "{model:?}: J({s}) = {a}, J({}) = {b}",
                1.0 - s
            );
        }
    }
}

#[test]
fn same_bits_with_one_and_two_threads_on_the_real_lowering() {
    for model in MODELS {
        let scenario = coarse_example(SensorKind::Depth, model);
        assert_eq!(
            run_threads(&scenario, 1),
            run_threads(&scenario, 2),
            "{model:?}"
        );
    }
}

fn run_threads(scenario: &Scenario, threads: usize) -> (u64, Vec<u64>) {
    {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let evaluator = Evaluator::new(scenario, false).unwrap();
            let (evaluation, fields) = evaluator.evaluate_with_fields(&[0.3]).unwrap();
            let bits: Vec<u64> = fields
                .p_so
                .iter()
                .chain(&fields.p_uo)
                .map(|x| x.to_bits())
                .collect();
            (evaluation.j.to_bits(), bits)
        })
    }
}
