//! Stage 4 properties (proptest over random scenarios): probabilities stay
//! in [0, 1]; without obstacles every seen cell is clear; a new sensor never
//! raises P_GA; mirrored inputs give equal J; unseen cells are fixed dark
//! area.

mod prob_common;

use cellc::ir::{Aggregate, Objective, SensorKind};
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

fn aggregate(bit: bool) -> Aggregate {
    if bit {
        Aggregate::Union
    } else {
        Aggregate::Mean
    }
}

/// Evaluates sensors with the given kinds and one incidence each, at s = 0.
fn fields_of(
    priors: &Priors,
    sensors: &[(SensorKind, Incidence)],
    objective: &Objective,
) -> (cellc::prob::Evaluation, cellc::prob::CellFields) {
    let kinds: Vec<SensorKind> = sensors.iter().map(|s| s.0).collect();
    let incidences = sensors.iter().map(|s| vec![s.1.clone()]).collect();
    let scenario = scenario(DIMS, &kinds, 1, objective.clone());
    let lowering = Arc::new(FakeLowering::new(priors.clone(), incidences));
    let evaluator = Evaluator::with_lowering(&scenario, lowering, false).unwrap();
    evaluator
        .evaluate_with_fields(&vec![0.0; kinds.len()])
        .unwrap()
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
    fn every_probability_is_in_the_unit_interval(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), union in any::<bool>()) {
        let mut rng = SplitMix(seed);
        let priors = random_priors(&mut rng, DIMS.iter().product());
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = Objective { aggregate: aggregate(union), ..Objective::default() };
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
    fn without_obstacles_only_unseen_cells_count(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), union in any::<bool>()) {
        let mut rng = SplitMix(seed);
        let n_cells: usize = DIMS.iter().product();
        let mut priors = random_priors(&mut rng, n_cells);
        priors.p_obstacle = vec![0.0; n_cells];
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = Objective { aggregate: aggregate(union), ..Objective::default() };
        let (evaluation, fields) = fields_of(&priors, &sensors, &objective);
        let seen = seen_by_any(&sensors);
        let mut unseen_weight = 0.0;
        for (c, &seen) in seen.iter().enumerate() {
            if seen {
                prop_assert_eq!(fields.p_ga[c], 0.0);
            } else {
                let p_r = priors.p_robot[c];
                unseen_weight += if p_r <= 1.0 - objective.eps { p_r } else { 0.0 };
            }
        }
        prop_assert_eq!(evaluation.uo, 0.0);
        prop_assert!(close(evaluation.so, unseen_weight / n_cells as f64, 1e-12));
    }

    #[test]
    fn adding_a_sensor_never_raises_p_ga(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 2..4), union in any::<bool>()) {
        let mut rng = SplitMix(seed);
        let priors = random_priors(&mut rng, DIMS.iter().product());
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = Objective { aggregate: aggregate(union), ..Objective::default() };
        let (_, fewer) = fields_of(&priors, &sensors[..sensors.len() - 1], &objective);
        let (_, more) = fields_of(&priors, &sensors, &objective);
        for (after, before) in more.p_ga.iter().zip(&fewer.p_ga) {
            prop_assert!(after <= before);
        }
    }

    #[test]
    fn mirrored_inputs_give_equal_j(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), union in any::<bool>()) {
        let mut rng = SplitMix(seed);
        let n_cells: usize = DIMS.iter().product();
        // Priors symmetric under the x mirror.
        let mut priors = random_priors(&mut rng, n_cells);
        for c in 0..n_cells {
            let m = mirror(c as u32) as usize;
            priors.p_obstacle[m] = priors.p_obstacle[c.min(m)];
            priors.p_robot[m] = priors.p_robot[c.min(m)];
            priors.p_obstacle[c] = priors.p_obstacle[c.min(m)];
            priors.p_robot[c] = priors.p_robot[c.min(m)];
        }
        let sensors = random_sensors(&mut rng, &kinds);
        let mirrored: Vec<(SensorKind, Incidence)> = sensors
            .iter()
            .map(|(k, inc)| (*k, Incidence { cells: inc.cells.iter().map(|&c| mirror(c)).collect(), ..inc.clone() }))
            .collect();
        let objective = Objective { aggregate: aggregate(union), k: 14.0, ..Objective::default() };
        let (a, _) = fields_of(&priors, &sensors, &objective);
        let (b, _) = fields_of(&priors, &mirrored, &objective);
        prop_assert!(close(a.j, b.j, 1e-12), "{} vs {}", a.j, b.j);
    }

    #[test]
    fn an_unseen_cell_is_fixed_dark_area(seed in any::<u64>(), kinds in prop::collection::vec(any::<bool>(), 1..4), union in any::<bool>()) {
        let mut rng = SplitMix(seed);
        let priors = random_priors(&mut rng, DIMS.iter().product());
        let sensors = random_sensors(&mut rng, &kinds);
        let objective = Objective { aggregate: aggregate(union), ..Objective::default() };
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
