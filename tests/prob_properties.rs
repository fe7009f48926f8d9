//! Stage 4 properties (proptest over random scenarios, under both models
//! and both aggregations of the paper's): probabilities stay in [0, 1];
//! without obstacles every seen cell is clear (under the consistent model:
//! clear but for the part of it out of view); a new sensor never raises
//! P_GA; mirrored inputs give equal J; unseen cells are fixed dark area.

mod prob_common;

use cellc::ir::{Model, Objective, SensorKind};
use cellc::lower::{Incidence, Priors};
use cellc::prob::Evaluator;
use prob_common::*;
use proptest::prelude::*;
use std::sync::Arc;

const DIMS: [usize; 3] = [5, 4, 3];

fn kind(bit: bool) -> SensorKind {
    if bit {
        SensorKind::Depth
    } else {
        SensorKind::Presence
    }
}

/// The objective of model `index` of `MODELS`, with `k`.
fn objective_of(index: usize, k: f64) -> Objective {
    Objective {
        k,
        ..objective(MODELS[index % MODELS.len()])
    }
}

/// Evaluates sensors with the given kinds and one incidence each, at s = 0,
/// with the stand-in's view fractions (`views[i]` for sensor i when given).
fn fields_with_views(
    priors: &Priors,
    sensors: &[(SensorKind, Incidence)],
    objective: &Objective,
    views: Option<Vec<Vec<f32>>>,
) -> (cellc::prob::Evaluation, cellc::prob::CellFields) {
    let kinds: Vec<SensorKind> = sensors.iter().map(|s| s.0).collect();
    let incidences = sensors.iter().map(|s| vec![s.1.clone()]).collect();
    let scenario = scenario(DIMS, &kinds, 1, objective.clone());
    let mut lowering = FakeLowering::new(priors.clone(), incidences);
    lowering.views = views.map(|v| v.into_iter().map(|one| vec![one]).collect());
    let evaluator = Evaluator::with_lowering(&scenario, Arc::new(lowering), false).unwrap();
    evaluator
        .evaluate_with_fields(&vec![0.0; kinds.len()])
        .unwrap()
}

fn fields_of(
    priors: &Priors,
    sensors: &[(SensorKind, Incidence)],
    objective: &Objective,
) -> (cellc::prob::Evaluation, cellc::prob::CellFields) {
    fields_with_views(priors, sensors, objective, None)
}

/// A cell's weight in the sums and the sum of all weights: 1 and N under
/// the paper's model, the trapezoidal volume weights under the consistent one.
fn quadrature(cell: usize, model: Model) -> (f64, f64) {
    match model {
        Model::Paper => (1.0, DIMS.iter().product::<usize>() as f64),
        Model::Consistent => (volume_weight(cell, DIMS), volume_in_cells(DIMS)),
    }
}

/// The part of each cell that no sensor views: under the paper's model 1
/// for a cell no sensor's ray crosses, else 0; under the consistent model
/// the product over the sensors that cross it of `1 - f` (the stand-in's
/// fractions).
fn unviewed(sensors: &[(SensorKind, Incidence)], model: Model) -> Vec<f64> {
    let n_cells = sensors[0].1.n_cells;
    let mut out = vec![1.0; n_cells];
    for (i, (_, incidence)) in sensors.iter().enumerate() {
        let view = fake_view(i, 0, n_cells);
        for (c, crossed) in incidence.seen().into_iter().enumerate() {
            if crossed {
                out[c] *= match model {
                    Model::Paper => 0.0,
                    Model::Consistent => 1.0 - f64::from(view[c]),
                };
            }
        }
    }
    out
}

fn random_sensors(rng: &mut SplitMix, kinds: &[bool]) -> Vec<(SensorKind, Incidence)> {
    let n_cells = DIMS.iter().product();
    kinds
        .iter()
        .map(|&k| (kind(k), random_incidence(rng, n_cells, 3, 3, 10)))
        .collect()
}

/// Cells some sensor sees.
fn seen_by_any(sensors: &[(SensorKind, Incidence)]) -> Vec<bool> {
    let mut seen = vec![false; sensors[0].1.n_cells];
    for (_, incidence) in sensors {
        for &c in &incidence.cells {
            seen[c as usize] = true;
        }
    }
    seen
}

/// The cell mirrored in x: `ix -> nx - 1 - ix`.
fn mirror(cell: u32) -> u32 {
    let c = cell as usize;
    let (ix, rest) = (c % DIMS[0], c / DIMS[0]);
    (DIMS[0] - 1 - ix + DIMS[0] * rest) as u32
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn every_probability_is_in_the_unit_interval(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), model in 0usize..3) {
        let mut rng = SplitMix(seed);
        let priors = random_priors(&mut rng, DIMS.iter().product());
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = objective_of(model, 1.0);
        let (evaluation, fields) = fields_of(&priors, &sensors, &objective);
        for v in [&fields.p_ga, &fields.p_vda, &fields.p_so, &fields.p_uo] {
            prop_assert!(v.iter().all(|p| (0.0..=1.0).contains(p)));
        }
        let c = evaluation.coverage;
        for f in [c.clear, c.shadowed, c.unobserved, c.unviewed] {
            prop_assert!((0.0..=1.0 + 1e-12).contains(&f));
        }
        prop_assert!(evaluation.so >= 0.0 && evaluation.uo >= 0.0);
    }

    #[test]
    fn without_obstacles_only_unseen_cells_count(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), model in 0usize..3) {
        let mut rng = SplitMix(seed);
        let n_cells: usize = DIMS.iter().product();
        let random = random_priors(&mut rng, n_cells);
        let priors = priors_with_attenuation(vec![0.0; n_cells], random.p_robot);
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = objective_of(model, 1.0);
        let (evaluation, fields) = fields_of(&priors, &sensors, &objective);
        let unviewed = unviewed(&sensors, objective.model);
        let mut unseen_weight = 0.0;
        for (c, &dark) in unviewed.iter().enumerate() {
            // Nothing hides anything: P_GA is the part out of every view.
            prop_assert!((fields.p_ga[c] - dark).abs() <= 1e-12, "cell {}: {} vs {}", c, fields.p_ga[c], dark);
            let p_r = priors.p_robot[c];
            let (volume, _) = quadrature(c, objective.model);
            let w = match objective.model {
                Model::Consistent => priors.robot_weight[c],
                Model::Paper if p_r <= 1.0 - objective.eps => p_r,
                Model::Paper => 0.0,
            };
            unseen_weight += volume * dark * w;
        }
        prop_assert_eq!(evaluation.uo, 0.0);
        let (_, total) = quadrature(0, objective.model);
        prop_assert!(close(evaluation.so, unseen_weight / total, 1e-12));
    }

    #[test]
    fn adding_a_sensor_never_raises_p_ga(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 2..4), model in 0usize..3) {
        let mut rng = SplitMix(seed);
        let priors = random_priors(&mut rng, DIMS.iter().product());
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = objective_of(model, 1.0);
        let (_, fewer) = fields_of(&priors, &sensors[..sensors.len() - 1], &objective);
        let (_, more) = fields_of(&priors, &sensors, &objective);
        for (after, before) in more.p_ga.iter().zip(&fewer.p_ga) {
            prop_assert!(after <= before);
        }
    }

    #[test]
    fn mirrored_inputs_give_equal_j(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), model in 0usize..3) {
        let mut rng = SplitMix(seed);
        let n_cells: usize = DIMS.iter().product();
        // Priors symmetric under the x mirror.
        let mut random = random_priors(&mut rng, n_cells);
        for c in 0..n_cells {
            let m = mirror(c as u32) as usize;
            random.p_obstacle[m] = random.p_obstacle[c.min(m)];
            random.p_robot[m] = random.p_robot[c.min(m)];
            random.p_obstacle[c] = random.p_obstacle[c.min(m)];
            random.p_robot[c] = random.p_robot[c.min(m)];
        }
        let priors = priors_with_attenuation(random.p_obstacle, random.p_robot);
        let sensors = random_sensors(&mut rng, &kinds);
        let mirrored: Vec<(SensorKind, Incidence)> = sensors
            .iter()
            .map(|(k, inc)| (*k, Incidence { cells: inc.cells.iter().map(|&c| mirror(c)).collect(), ..inc.clone() }))
            .collect();
        // The view fractions mirrored with the incidences.
        let views: Vec<Vec<f32>> = (0..sensors.len()).map(|i| fake_view(i, 0, n_cells)).collect();
        let mirrored_views: Vec<Vec<f32>> = views
            .iter()
            .map(|v| (0..n_cells).map(|c| v[mirror(c as u32) as usize]).collect())
            .collect();
        let objective = objective_of(model, 14.0);
        let (a, _) = fields_with_views(&priors, &sensors, &objective, Some(views));
        let (b, _) = fields_with_views(&priors, &mirrored, &objective, Some(mirrored_views));
        prop_assert!(close(a.j, b.j, 1e-12), "{} vs {}", a.j, b.j);
    }

    #[test]
    fn an_unseen_cell_is_fixed_dark_area(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), model in 0usize..3) {
        let mut rng = SplitMix(seed);
        let priors = random_priors(&mut rng, DIMS.iter().product());
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = objective_of(model, 1.0);
        let (_, fields) = fields_of(&priors, &sensors, &objective);
        let seen = seen_by_any(&sensors);
        prop_assume!(seen.iter().any(|s| !s));
        for c in (0..seen.len()).filter(|&c| !seen[c]) {
            prop_assert_eq!(fields.p_ga[c], 1.0);
            prop_assert_eq!(fields.p_vda[c], 0.0);
            prop_assert_eq!(fields.p_so[c], 1.0 - priors.p_obstacle[c]);
        }
    }
}
