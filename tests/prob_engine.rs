//! Stage 4 tests: the whole J of the `Evaluator` against the loop-based
//! reference of sections 5 to 7 on small random scenarios, the per-sensor
//! cache, the errors, and bit-identical results for 1 and 2 threads.

mod prob_common;

use cellc::ir::{Aggregate, Objective, SensorKind};
use cellc::lower::Incidence;
use cellc::prob::{EvalError, Evaluator};
use prob_common::*;
use std::sync::Arc;
use std::sync::atomic::Ordering;

const DIMS: [usize; 3] = [4, 3, 3];

/// A random scenario of one to three sensors, two placements each.
fn random_case(seed: u64) -> (cellc::ir::Scenario, Arc<FakeLowering>) {
    let mut rng = SplitMix(seed);
    let n_cells = DIMS.iter().product();
    let n_sensors = 1 + rng.below(3);
    let kinds: Vec<SensorKind> = (0..n_sensors)
        .map(|_| {
            if rng.below(2) == 0 {
                SensorKind::Depth
            } else {
                SensorKind::Presence
            }
        })
        .collect();
    let objective = Objective {
        k: 1.0 + 20.0 * rng.unit(),
        eps: 0.01,
        scale_by_n: rng.below(2) == 0,
        separation_m: 2.0 * rng.unit(),
        separation_weight: rng.unit(),
        model: MODELS[rng.below(3)].0,
        model_span: None,
        aggregate: if rng.below(2) == 0 {
            Aggregate::Union
        } else {
            Aggregate::Mean
        },
        safety_weight: 0.0,
        conditions: Default::default(),
        span: None,
    };
    let priors = random_priors(&mut rng, n_cells);
    let incidences = (0..n_sensors)
        .map(|_| {
            (0..2)
                .map(|_| random_incidence(&mut rng, n_cells, 3, 2, 8))
                .collect()
        })
        .collect();
    let scenario = scenario(DIMS, &kinds, 2, objective);
    (scenario, Arc::new(FakeLowering::new(priors, incidences)))
}

fn reference_at(scenario: &cellc::ir::Scenario, lowering: &FakeLowering, s: &[f64]) -> Reference {
    let n_cells = lowering.priors.p_obstacle.len();
    let views: Vec<Vec<f32>> = (0..s.len())
        .map(|i| fake_view(i, s[i] as usize, n_cells))
        .collect();
    let chosen: Vec<(SensorKind, &Incidence, Option<&[f32]>)> = scenario
        .sensors
        .iter()
        .enumerate()
        .map(|(i, sensor)| {
            (
                sensor.kind,
                &lowering.incidences[i][s[i] as usize],
                Some(views[i].as_slice()),
            )
        })
        .collect();
    let positions: Vec<[f64; 3]> = (0..s.len()).map(|i| [i as f64, s[i], 0.0]).collect();
    reference(
        &chosen,
        &lowering.priors,
        &scenario.objective,
        &positions,
        DIMS,
    )
}

#[test]
fn j_matches_the_loop_reference_on_random_scenarios() {
    for seed in 0..200 {
        let (scenario, lowering) = random_case(seed);
        let evaluator = Evaluator::with_lowering(&scenario, lowering.clone(), false).unwrap();
        let n = scenario.params.len();
        for placement in 0..(1usize << n) {
            let s: Vec<f64> = (0..n).map(|i| ((placement >> i) & 1) as f64).collect();
            let (evaluation, fields) = evaluator.evaluate_with_fields(&s).unwrap();
            let expected = reference_at(&scenario, &lowering, &s);
            let what = format!("seed {seed}, s = {s:?}");
            assert!(
                close(evaluation.j, expected.j, 1e-12),
                "{what}: J {} vs {}",
                evaluation.j,
                expected.j
            );
            assert!(close(evaluation.so, expected.so, 1e-12), "{what}: so");
            assert!(close(evaluation.uo, expected.uo, 1e-12), "{what}: uo");
            assert_eq!(evaluation.penalty, expected.penalty, "{what}: penalty");
            for (name, got, want) in [
                ("p_ga", &fields.p_ga, &expected.p_ga),
                ("p_vda", &fields.p_vda, &expected.p_vda),
                ("p_so", &fields.p_so, &expected.p_so),
                ("p_uo", &fields.p_uo, &expected.p_uo),
            ] {
                for (c, (g, w)) in got.iter().zip(want).enumerate() {
                    assert!(
                        (g - w).abs() <= 1e-12,
                        "{what}: {name}[{c}] = {g}, expected {w}"
                    );
                }
            }
            // J is its parts.
            assert_eq!(
                evaluation.j,
                evaluation.so + evaluation.uo + evaluation.penalty
            );
            let c = evaluation.coverage;
            let total = c.clear + c.shadowed + c.unobserved + c.unviewed;
            assert!(
                c.weight_cells == 0.0 || (total - 1.0).abs() < 1e-12,
                "{what}: coverage sums to {total}"
            );
        }
    }
}

#[test]
fn only_the_moved_sensor_is_lowered_again() {
    let mut rng = SplitMix(7);
    let n_cells = DIMS.iter().product();
    let kinds = [SensorKind::Depth, SensorKind::Presence, SensorKind::Depth];
    let incidences = (0..3)
        .map(|_| {
            (0..2)
                .map(|_| random_incidence(&mut rng, n_cells, 4, 3, 8))
                .collect()
        })
        .collect();
    let lowering = Arc::new(FakeLowering::new(
        random_priors(&mut rng, n_cells),
        incidences,
    ));
    let scenario = scenario(DIMS, &kinds, 2, Objective::default());
    let evaluator = Evaluator::with_lowering(&scenario, lowering.clone(), false).unwrap();
    let first = evaluator.evaluate(&[0.0, 0.0, 0.0]).unwrap();
    assert_eq!(lowering.lowerings.load(Ordering::Relaxed), 3);
    let moved = evaluator.evaluate(&[0.0, 1.0, 0.0]).unwrap();
    assert_eq!(lowering.lowerings.load(Ordering::Relaxed), 4);
    assert_eq!(moved.timings.sensors_lowered, 1);
    let back = evaluator.evaluate(&[0.0, 0.0, 0.0]).unwrap();
    assert_eq!(
        lowering.lowerings.load(Ordering::Relaxed),
        4,
        "both placements of sensor 1 are cached"
    );
    assert_eq!(back.j.to_bits(), first.j.to_bits());
    // A cached result equals a fresh one, bit for bit.
    let fresh = Evaluator::with_lowering(&scenario, lowering.clone(), false).unwrap();
    assert_eq!(
        fresh.evaluate(&[0.0, 1.0, 0.0]).unwrap().j.to_bits(),
        moved.j.to_bits()
    );
    let stats = evaluator.stats();
    assert_eq!(
        (stats.evaluations, stats.lowerings, stats.cache_hits),
        (3, 4, 5)
    );
}

#[test]
fn concurrent_evaluations_agree_with_sequential_ones() {
    let (scenario, lowering) = random_case(11);
    let evaluator = Evaluator::with_lowering(&scenario, lowering, false).unwrap();
    let n = scenario.params.len();
    let points: Vec<Vec<f64>> = (0..(1usize << n))
        .map(|p| (0..n).map(|i| ((p >> i) & 1) as f64).collect())
        .collect();
    let sequential: Vec<u64> = points
        .iter()
        .map(|s| evaluator.evaluate(s).unwrap().j.to_bits())
        .collect();
    let parallel: Vec<u64> = std::thread::scope(|scope| {
        let handles: Vec<_> = points
            .iter()
            .map(|s| scope.spawn(|| evaluator.evaluate(s).unwrap().j.to_bits()))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(sequential, parallel);
}

#[test]
fn infeasible_placements_name_the_violated_bound() {
    let (scenario, lowering) = random_case(3);
    let evaluator = Evaluator::with_lowering(&scenario, lowering, false).unwrap();
    let n = scenario.params.len();
    let mut s = vec![0.0; n];
    s[0] = 1.5;
    match evaluator.evaluate(&s) {
        Err(EvalError::Infeasible { violated }) => {
            assert_eq!(violated.len(), 1);
            assert_eq!(violated[0].text, "p0 <= 1");
            assert!((violated[0].amount - 0.5).abs() < 1e-12);
        }
        other => panic!("expected an infeasible placement, got {other:?}"),
    }
    s[0] = f64::NAN;
    assert_eq!(
        evaluator.evaluate(&s).unwrap_err(),
        EvalError::NotFinite { name: "p0".into() }
    );
    assert!(matches!(
        evaluator.evaluate(&[]),
        Err(EvalError::WrongLength { got: 0, .. })
    ));
    let message = evaluator.evaluate(&vec![-1.0; n]).unwrap_err().to_string();
    assert!(message.contains("p0 >= 0"), "{message}");
}

#[test]
fn a_constraint_is_named_by_its_text() {
    let (mut scenario, lowering) = random_case(5);
    let n = scenario.params.len();
    let mut coeffs = vec![0.0; n];
    coeffs[0] = 1.0;
    scenario.constraints.push(cellc::ir::Constraint {
        coeffs,
        rhs: 0.5,
        kind: cellc::ir::ConstraintKind::LessEq,
        text: "p0 <= 0.5".into(),
        span: None,
    });
    let evaluator = Evaluator::with_lowering(&scenario, lowering, false).unwrap();
    let mut s = vec![0.0; n];
    assert!(evaluator.evaluate(&s).is_ok());
    s[0] = 1.0;
    let message = evaluator.evaluate(&s).unwrap_err().to_string();
    assert!(message.contains("`p0 <= 0.5`"), "{message}");
}

#[test]
fn same_bits_with_one_and_two_threads() {
    // Larger than the other cases, so that every chunk of the scatter and
    // several blocks of the reductions are non-trivial.
    let mut rng = SplitMix(99);
    let dims = [40, 30, 20];
    let n_cells: usize = dims.iter().product();
    let kinds = [SensorKind::Depth, SensorKind::Presence];
    let incidences = (0..2)
        .map(|_| vec![random_incidence(&mut rng, n_cells, 64, 48, 40)])
        .collect();
    let lowering = Arc::new(FakeLowering::new(
        random_priors(&mut rng, n_cells),
        incidences,
    ));
    for model in MODELS {
        let scenario = scenario(dims, &kinds, 1, objective(model));
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let evaluator =
                    Evaluator::with_lowering(&scenario, lowering.clone(), false).unwrap();
                evaluator.evaluate_with_fields(&[0.0, 0.0]).unwrap()
            })
        };
        let (one, one_fields) = run(1);
        let (two, two_fields) = run(2);
        assert_eq!(one.j.to_bits(), two.j.to_bits());
        assert_eq!(one.so.to_bits(), two.so.to_bits());
        assert_eq!(one.uo.to_bits(), two.uo.to_bits());
        let bits = |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(&one_fields.p_ga), bits(&two_fields.p_ga));
        assert_eq!(bits(&one_fields.p_vda), bits(&two_fields.p_vda));
        assert!(one.j > 0.0);
    }
}

#[test]
fn a_malformed_incidence_is_an_error_not_a_panic() {
    let n_cells: usize = DIMS.iter().product();
    let good = Incidence {
        n_cells,
        width: 1,
        height: 1,
        pixel_ptr: vec![0, 2],
        cells: vec![0, 1],
        bins: vec![0, 1],
        chords: vec![0.03, 0.03],
    };
    let out_of_grid = Incidence {
        cells: vec![0, n_cells as u32],
        ..good.clone()
    };
    let short_pointers = Incidence {
        pixel_ptr: vec![0],
        ..good.clone()
    };
    let wrong_size = Incidence {
        n_cells: n_cells + 1,
        ..good.clone()
    };
    for bad in [out_of_grid, short_pointers, wrong_size] {
        let priors = cellc::lower::Priors {
            p_obstacle: vec![0.0; n_cells],
            p_robot: vec![0.5; n_cells],
            mu_obstacle: vec![0.0; n_cells],
            mu_robot: vec![1.0; n_cells],
            robot_weight: vec![0.5; n_cells],
            weighting: cellc::lower::Weighting::Robot,
        };
        let lowering = Arc::new(FakeLowering::new(priors, vec![vec![bad]]));
        let scenario = scenario(DIMS, &[SensorKind::Depth], 1, Objective::default());
        let evaluator = Evaluator::with_lowering(&scenario, lowering, false).unwrap();
        assert!(matches!(
            evaluator.evaluate(&[0.0]),
            Err(EvalError::Scenario { .. })
        ));
    }
}
