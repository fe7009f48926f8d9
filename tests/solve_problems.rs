//! Tests of stage 5 (solve) on the analytic benchmark problems: the
//! reference optima against a brute-force grid, and the evaluations needed
//! to reach `f_L + 1e-3 (f0 - f_L)` against the targets (at most
//! twice LINCOA's counts), with no evaluation outside the polytope.

use cellc::solve::analytic::{Analytic, Family, Recorder};
use cellc::solve::{Options, Silent, solve};

/// Evaluations to the target, the final gap to f_L, and the count outside.
fn evaluations_to_target(
    family: Family,
    n: usize,
    options: &Options,
) -> (Option<usize>, f64, usize) {
    let analytic = Analytic::new(family, n);
    let f_l = analytic.reference_value();
    let recorder = Recorder::new(&analytic);
    let result = solve(&analytic.problem, &recorder, options, &mut Silent).unwrap();
    let values = recorder.values();
    let target = f_l + 1e-3 * (values[0] - f_l);
    let reached = values.iter().position(|v| *v <= target).map(|i| i + 1);
    let outside = recorder.infeasible();
    (reached, result.best_value.unwrap() - f_l, outside)
}

#[test]
fn reference_optima_match_a_brute_force_grid() {
    // n = 2: a 401 x 401 grid over the box, feasible points only.
    for family in [
        Family::Quadratic,
        Family::AbsoluteSum,
        Family::FlooredQuadratic,
    ] {
        let analytic = Analytic::new(family, 2);
        let p = &analytic.problem;
        let mut best = f64::INFINITY;
        for i in 0..=400 {
            for j in 0..=400 {
                let s = [
                    p.lower[0] + (p.upper[0] - p.lower[0]) * i as f64 / 400.0,
                    p.lower[1] + (p.upper[1] - p.lower[1]) * j as f64 / 400.0,
                ];
                if p.polytope.contains(&s, 0.0) {
                    best = best.min(analytic.value(&s));
                }
            }
        }
        let reference = analytic.reference_value();
        assert!(
            reference <= best + 1e-9,
            "{family:?}: reference {reference} above grid {best}"
        );
        assert!(
            best - reference < 2e-3,
            "{family:?}: reference {reference}, grid {best}"
        );
    }
}

#[test]
fn model_search_meets_the_lincoa_targets() {
    let options = Options {
        threads: 1,
        ..Options::default()
    };
    // (family, n, twice LINCOA's count)
    for (family, n, limit) in [
        (Family::Quadratic, 4, 26),
        (Family::Quadratic, 8, 42),
        (Family::Rosenbrock, 2, 152),
    ] {
        let (reached, _, outside) = evaluations_to_target(family, n, &options);
        assert_eq!(outside, 0);
        let reached = reached.unwrap_or(usize::MAX);
        assert!(
            reached <= limit,
            "{family:?} n = {n}: {reached} evaluations, target {limit}"
        );
    }
}

#[test]
fn non_smooth_and_floored_costs_reach_the_target() {
    let options = Options {
        threads: 1,
        ..Options::default()
    };
    for family in [Family::AbsoluteSum, Family::FlooredQuadratic] {
        for n in [1, 2, 4] {
            let (reached, gap, outside) = evaluations_to_target(family, n, &options);
            assert_eq!(outside, 0);
            assert!(
                reached.is_some(),
                "{family:?} n = {n}: target not reached, gap {gap}"
            );
            assert!(gap.abs() < 0.011, "{family:?} n = {n}: gap {gap}");
        }
    }
}

#[test]
fn model_search_beats_plain_compass_search() {
    let with = Options {
        threads: 1,
        ..Options::default()
    };
    let without = Options {
        model_search: false,
        ..with.clone()
    };
    let (a, _, _) = evaluations_to_target(Family::Quadratic, 4, &with);
    let (b, _, _) = evaluations_to_target(Family::Quadratic, 4, &without);
    assert!(a.unwrap() < b.unwrap_or(usize::MAX), "{a:?} vs {b:?}");
}
