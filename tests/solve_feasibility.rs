//! Tests of stage 5 (solve): the objective is never called outside the
//! polytope, on random polytopes (property tests), with equalities, at
//! degenerate vertices, and when the start must be projected.

use std::sync::Mutex;

use cellc::polytope::{Row, RowOrigin};
use cellc::solve::{Objective, Options, Problem, Silent, SolveError, solve};
use proptest::prelude::*;

/// A quadratic bowl that records every point it is called at.
struct Watched<'a> {
    problem: &'a Problem,
    centre: Vec<f64>,
    calls: Mutex<Vec<Vec<f64>>>,
}

impl Objective for Watched<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        self.calls.lock().unwrap().push(s.to_vec());
        Ok(s.iter()
            .zip(&self.centre)
            .map(|(a, c)| (a - c) * (a - c))
            .sum())
    }
}

fn outside(problem: &Problem, calls: &[Vec<f64>]) -> usize {
    calls
        .iter()
        .filter(|s| !problem.polytope.contains(s, 1e-12))
        .count()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random rows `a . s <= a . p + margin` through a random interior
    /// point p, a bowl centred outside, a start on the boundary of the box.
    #[test]
    fn never_evaluates_outside(
        n in 1usize..5,
        seed_rows in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 5), 1..6),
        margins in proptest::collection::vec(0.0f64..0.5, 6),
        centre in proptest::collection::vec(-3.0f64..3.0, 5),
        widths in proptest::collection::vec(0.1f64..10.0, 5),
    ) {
        let lower: Vec<f64> = (0..n).map(|i| -widths[i] / 2.0).collect();
        let upper: Vec<f64> = (0..n).map(|i| widths[i] / 2.0).collect();
        // Rows through the centre of the box, loosened by a margin: the box
        // centre stays feasible, so the start (the centre) is too.
        let rows: Vec<(Vec<f64>, f64)> = seed_rows
            .iter()
            .zip(&margins)
            .map(|(a, m)| (a[..n].to_vec(), m * widths[0]))
            .collect();
        let problem = Problem::in_box(lower, upper, vec![0.0; n], &rows);
        let objective = Watched {
            problem: &problem,
            centre: centre[..n].iter().zip(&widths).map(|(c, w)| c * w).collect(),
            calls: Mutex::new(Vec::new()),
        };
        let options = Options { max_evaluations: 300, threads: 1, ..Options::default() };
        let result = solve(&problem, &objective, &options, &mut Silent).unwrap();
        let calls = objective.calls.lock().unwrap().clone();
        prop_assert_eq!(outside(objective.problem, &calls), 0);
        prop_assert_eq!(result.infeasible_evaluations, 0);
        prop_assert_eq!(result.guard_rejections, 0);
        prop_assert_eq!(calls.len(), result.evaluations);
        // The cache: no point is evaluated twice.
        for (i, a) in calls.iter().enumerate() {
            for b in &calls[..i] {
                prop_assert!(a.iter().zip(b).any(|(x, y)| (x - y).abs() > 1e-13));
            }
        }
        // The best point is feasible and no worse than the start.
        prop_assert!(problem.polytope.contains(&result.best_point, 1e-12));
        let start_value = objective.evaluate(&problem.start).unwrap();
        prop_assert!(result.best_value.unwrap() <= start_value);
    }
}

#[test]
fn equalities_hold_at_every_evaluation() {
    // s0 + s1 + s2 == 1 and s0 - s2 == 0.2 in [0, 1]^3: a segment.
    let mut problem = Problem::in_box(vec![0.0; 3], vec![1.0; 3], vec![0.4, 0.4, 0.2], &[]);
    for (coeffs, rhs) in [(vec![1.0, 1.0, 1.0], 1.0), (vec![1.0, 0.0, -1.0], 0.2)] {
        problem.polytope.equalities.push(Row {
            coeffs,
            rhs,
            origin: RowOrigin::Constraint(0),
        });
    }
    let objective = Watched {
        problem: &problem,
        centre: vec![0.9, 0.0, 0.5],
        calls: Mutex::new(Vec::new()),
    };
    let result = solve(&problem, &objective, &Options::default(), &mut Silent).unwrap();
    let calls = objective.calls.lock().unwrap().clone();
    assert_eq!(outside(&problem, &calls), 0);
    assert!(calls.len() > 3);
    // On the segment s = (0.2 + t, 0.8 - 2t, t), the bowl's derivative is
    // 12 t - 5.6, least at t = 0.467, but s1 >= 0 stops it at t = 0.4.
    let t = result.best_point[2];
    assert!((t - 0.4).abs() < 0.01, "{:?}", result.best_point);
}

#[test]
fn degenerate_vertex_start_is_left_without_infeasible_steps() {
    // Start at the origin where s0 >= 0, s1 >= 0, s0 >= s1 / 2 and
    // s1 >= s0 / 2 meet: four rows at a 2-D vertex.
    let rows = vec![(vec![-1.0, 0.5], 0.0), (vec![0.5, -1.0], 0.0)];
    let problem = Problem::in_box(vec![0.0; 2], vec![1.0; 2], vec![0.0, 0.0], &rows);
    let objective = Watched {
        problem: &problem,
        centre: vec![0.8, 0.8],
        calls: Mutex::new(Vec::new()),
    };
    let result = solve(&problem, &objective, &Options::default(), &mut Silent).unwrap();
    assert_eq!(outside(&problem, &objective.calls.lock().unwrap()), 0);
    assert!(
        result.best_point.iter().all(|v| (v - 0.8).abs() < 0.01),
        "{:?}",
        result.best_point
    );
}

#[test]
fn active_general_constraint_is_followed_to_the_optimum() {
    // Minimise |s - (1, 1)|^2 subject to s0 + 2 s1 <= 1: the optimum is the
    // projection (0.6, 0.2), found by sliding along the face.
    let problem = Problem::in_box(
        vec![-1.0; 2],
        vec![2.0; 2],
        vec![-1.0, -1.0],
        &[(vec![1.0, 2.0], 1.0)],
    );
    let objective = Watched {
        problem: &problem,
        centre: vec![1.0, 1.0],
        calls: Mutex::new(Vec::new()),
    };
    for model_search in [true, false] {
        let options = Options {
            model_search,
            ..Options::default()
        };
        let result = solve(&problem, &objective, &options, &mut Silent).unwrap();
        // Within the final mesh (0.01 of the range 3) for plain compass
        // search, much closer with the model.
        let s = &result.best_point;
        let tolerance = if model_search { 0.005 } else { 0.06 };
        assert!(
            (s[0] - 0.6).abs() < tolerance && (s[1] - 0.2).abs() < tolerance,
            "model {model_search}: {s:?}"
        );
    }
    assert_eq!(outside(&problem, &objective.calls.lock().unwrap()), 0);
}

#[test]
fn infeasible_start_is_an_error_or_a_projected_warning() {
    let problem = Problem::in_box(
        vec![0.0; 2],
        vec![1.0; 2],
        vec![1.0, 1.0],
        &[(vec![1.0, 1.0], 1.0)],
    );
    let objective = Watched {
        problem: &problem,
        centre: vec![0.0, 0.0],
        calls: Mutex::new(Vec::new()),
    };
    match solve(&problem, &objective, &Options::default(), &mut Silent) {
        Err(SolveError::InfeasibleStart { violations }) => {
            assert_eq!(violations.len(), 1);
            assert_eq!(violations[0].origin, RowOrigin::Constraint(0));
        }
        other => panic!("expected an infeasible start, got {other:?}"),
    }
    assert!(objective.calls.lock().unwrap().is_empty());
    let options = Options {
        project_start: true,
        ..Options::default()
    };
    let result = solve(&problem, &objective, &options, &mut Silent).unwrap();
    assert_eq!(result.warnings.len(), 1, "{:?}", result.warnings);
    assert!(
        result.starts[0]
            .start_point
            .iter()
            .all(|v| (v - 0.5).abs() < 1e-4)
    );
    assert_eq!(outside(&problem, &objective.calls.lock().unwrap()), 0);
}

#[test]
fn empty_polytope_names_the_conflicting_rows() {
    let problem = Problem::in_box(
        vec![0.0; 2],
        vec![1.0; 2],
        vec![0.0, 0.0],
        &[(vec![-1.0, -1.0], -3.0)],
    );
    let objective = |s: &[f64]| s[0];
    match solve(&problem, &objective, &Options::default(), &mut Silent) {
        Err(SolveError::EmptyPolytope { involved }) => {
            assert!(involved.contains(&RowOrigin::Constraint(0)));
            assert!(
                involved.contains(&RowOrigin::Upper(0)) && involved.contains(&RowOrigin::Upper(1))
            );
        }
        other => panic!("expected an empty polytope, got {other:?}"),
    }
}

#[test]
fn malformed_problems_are_errors_not_panics() {
    let mut problem = Problem::in_box(vec![0.0; 2], vec![1.0; 2], vec![0.5, 0.5], &[]);
    problem.upper[1] = f64::NAN;
    assert!(matches!(
        solve(
            &problem,
            &|s: &[f64]| s[0],
            &Options::default(),
            &mut Silent
        ),
        Err(SolveError::Malformed(_))
    ));
    let problem = Problem::in_box(vec![0.0; 2], vec![1.0; 2], vec![0.5], &[]);
    assert!(matches!(
        solve(
            &problem,
            &|s: &[f64]| s[0],
            &Options::default(),
            &mut Silent
        ),
        Err(SolveError::Malformed(_))
    ));
}
