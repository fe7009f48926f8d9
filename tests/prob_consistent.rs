//! The resolution-consistent model keeps its promises (docs/model.md
//! sections 9 and 10), at sizes CI can afford: J converges as the cells
//! shrink on a shipped scenario (the quickstart), does not move with the
//! image size where the paper's model does, and a plate thinner than the
//! cells still hides what is behind it.

use cellc::ir::{Aggregate, Model, Scenario};
use cellc::prob::Evaluator;
use std::path::Path;

fn quickstart() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/quickstart.cell");
    cellc::check::check_file(&path)
        .scenario
        .expect("the quickstart checks")
}

/// J at `points` (the quickstart's one parameter) for a scenario.
fn j_at(scenario: &Scenario, points: &[f64]) -> Vec<f64> {
    let evaluator = Evaluator::new(scenario, false).unwrap();
    points
        .iter()
        .map(|&s| evaluator.evaluate(&[s]).unwrap().j)
        .collect()
}

/// The mean over the points of `|a - b| / b`.
fn mean_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b).abs() / b).sum::<f64>() / a.len() as f64
}

const POINTS: [f64; 5] = [0.05, 0.2, 0.3, 0.45, 0.6];

/// 12, 9, 6 and 4.5 cm cells (the quickstart's arm has links 10 and 12 cm
/// thick, so these are coarse): each refinement changes J less than the
/// one before, and the last by a few per cent.
#[test]
fn j_converges_as_the_cells_shrink() {
    let base = quickstart().with_image_size(160, 120);
    assert_eq!(base.objective.model, Model::Consistent);
    let runs: Vec<Vec<f64>> = [0.12, 0.09, 0.06, 0.045]
        .iter()
        .map(|&h| j_at(&base.clone().with_cell_size(h), &POINTS))
        .collect();
    let changes: Vec<f64> = runs.windows(2).map(|w| mean_change(&w[0], &w[1])).collect();
    assert!(
        changes.windows(2).all(|c| c[1] < c[0]),
        "refinements must change J less and less: {changes:?} ({runs:?})"
    );
    assert!(changes[2] < 0.15, "6 -> 4.5 cm: {changes:?}");
    assert!(runs.iter().flatten().all(|&j| j > 0.0));
}

/// At 6 cm, four image sizes from 80 x 60 to 640 x 480: the consistent
/// model's J stays within 2 %, the paper's union moves by more than 5 %
/// (it counts every ray that crosses a cell as another witness).
#[test]
fn j_does_not_move_with_the_image_size() {
    let spread = |model: Model| {
        let base = quickstart()
            .with_model(model, Aggregate::Union)
            .with_cell_size(0.06);
        let runs: Vec<Vec<f64>> = [(80, 60), (160, 120), (320, 240), (640, 480)]
            .iter()
            .map(|&(w, h)| j_at(&base.clone().with_image_size(w, h), &[0.2, 0.45]))
            .collect();
        (0..2)
            .map(|p| {
                let values: Vec<f64> = runs.iter().map(|r| r[p]).collect();
                let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
                (hi - lo) / lo
            })
            .fold(0.0, f64::max)
    };
    let consistent = spread(Model::Consistent);
    let paper = spread(Model::Paper);
    assert!(consistent < 0.02, "consistent model: {consistent}");
    assert!(paper > 0.05, "paper's model: {paper}");
}

/// A 2 cm plate standing between the centres of 9 cm cells: under the
/// consistent model (conservative rasterisation) every cell a depth sensor
/// sees behind it, wholly in view, is gray area with probability 1; under
/// the paper's model no cell centre is inside the plate, so it is lost and
/// the same cells are clear.
#[test]
fn a_thin_plate_hides_what_is_behind_it_at_coarse_cells() {
    let text = r#"
workcell { extent x 0 cm .. 180 cm, y 0 cm .. 180 cm, z 0 cm .. 180 cm; cell 9 cm }
wall plate { box from (41 cm, -20 cm, -20 cm) to (43 cm, 200 cm, 200 cm) }
param x in -150 cm .. -140 cm
sensor cam: depth {
    image 64 x 48 px
    fov 40 deg x 30 deg
    range 20 cm .. 500 cm
    resolution 2 cm
    mount point (x, 90 cm, 90 cm)
    look at (90 cm, 90 cm, 90 cm)
}
"#;
    let checked = cellc::check::check_source("plate.cell", text);
    let scenario = checked.scenario.expect("the plate scenario checks");
    let grid = cellc::lower::Grid::from_workcell(&scenario.workcell);
    let behind = |cell: usize| grid.centre(cell)[0] > 0.5;
    for model in [Model::Consistent, Model::Paper] {
        let scenario = scenario.clone().with_model(model, Aggregate::Union);
        let evaluator = Evaluator::new(&scenario, false).unwrap();
        let (_, fields) = evaluator.evaluate_with_fields(&[-1.5]).unwrap();
        let p_o = &evaluator.priors().p_obstacle;
        // No cell centre lies in the plate (x from 41 to 43 cm, centres at
        // 36 and 45 cm).
        assert!(p_o.iter().all(|&p| p < 1.0), "{model:?}");
        let seen_behind: Vec<usize> = (0..grid.n_cells())
            .filter(|&c| behind(c) && fields.p_ga[c] < 1.0)
            .collect();
        match model {
            Model::Consistent => {
                assert!(
                    seen_behind.is_empty(),
                    "{} cells behind the plate are seen",
                    seen_behind.len()
                );
                let blocks = evaluator
                    .priors()
                    .mu_obstacle
                    .iter()
                    .filter(|m| m.is_infinite());
                assert_eq!(blocks.count(), grid.dims[1] * grid.dims[2]);
            }
            Model::Paper => assert!(
                seen_behind.len() > 1000,
                "the paper's model loses the plate: {} cells seen behind it",
                seen_behind.len()
            ),
        }
    }
}
