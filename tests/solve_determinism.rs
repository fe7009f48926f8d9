//! Tests of stage 5 (solve): the same result and history for any thread
//! count; checkpoints that resume to the same continuation (also through
//! JSON and after an interruption); budget and stop flag; multi-start.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use cellc::solve::analytic::{Analytic, Family};
use cellc::solve::{
    Checkpoint, Objective, Options, Polling, Problem, Silent, SolveResult, StopReason, resume,
    solve,
};

use cellc::solve::analytic::Keeper;

fn rosenbrock4() -> Analytic {
    Analytic::new(Family::Rosenbrock, 4)
}

fn run(analytic: &Analytic, options: &Options) -> SolveResult {
    let objective = |s: &[f64]| analytic.value(s);
    solve(&analytic.problem, &objective, options, &mut Silent).unwrap()
}

#[test]
fn thread_count_does_not_change_anything() {
    let analytic = rosenbrock4();
    for polling in [Polling::Complete, Polling::Opportunistic { batch: 3 }] {
        let base = Options {
            polling,
            max_evaluations: 400,
            ..Options::default()
        };
        let one = run(
            &analytic,
            &Options {
                threads: 1,
                ..base.clone()
            },
        );
        assert!(one.iterations > 10);
        for threads in [2, 4] {
            let many = run(
                &analytic,
                &Options {
                    threads,
                    ..base.clone()
                },
            );
            assert_eq!(one, many, "{polling:?} with {threads} threads");
        }
    }
}

#[test]
fn resume_from_any_checkpoint_continues_identically() {
    let analytic = rosenbrock4();
    let objective = |s: &[f64]| analytic.value(s);
    let options = Options {
        max_evaluations: 300,
        threads: 2,
        ..Options::default()
    };
    let mut keeper = Keeper::default();
    let whole = solve(&analytic.problem, &objective, &options, &mut keeper).unwrap();
    assert_eq!(keeper.checkpoints.len(), whole.iterations);
    for k in [0, whole.iterations / 3, whole.iterations - 2] {
        let checkpoint = Checkpoint::from_json(&keeper.checkpoints[k]).unwrap();
        assert_eq!(checkpoint.iterations(), k + 1);
        let resumed = resume(
            &analytic.problem,
            &objective,
            &options,
            &mut Silent,
            &checkpoint,
        )
        .unwrap();
        assert_eq!(whole, resumed, "resumed after iteration {}", k + 1);
    }
}

#[test]
fn checkpoint_of_another_problem_is_refused() {
    let analytic = rosenbrock4();
    let objective = |s: &[f64]| analytic.value(s);
    let mut keeper = Keeper::default();
    let options = Options {
        max_evaluations: 50,
        ..Options::default()
    };
    solve(&analytic.problem, &objective, &options, &mut keeper).unwrap();
    let checkpoint = Checkpoint::from_json(&keeper.checkpoints[0]).unwrap();
    let mut other = analytic.problem.clone();
    other.upper[0] = 3.0;
    assert!(resume(&other, &objective, &options, &mut Silent, &checkpoint).is_err());
    let seeded = Options {
        seed: 7,
        ..options.clone()
    };
    assert!(
        resume(
            &analytic.problem,
            &objective,
            &seeded,
            &mut Silent,
            &checkpoint
        )
        .is_err()
    );
    assert!(Checkpoint::from_json("{\"format\": \"x\"}").is_err());
}

/// Raises the stop flag once `after` evaluations have been made.
struct Interrupting<'a> {
    analytic: &'a Analytic,
    calls: AtomicUsize,
    after: usize,
    flag: Arc<AtomicBool>,
}

impl Objective for Interrupting<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        if self.calls.fetch_add(1, Ordering::SeqCst) + 1 >= self.after {
            self.flag.store(true, Ordering::SeqCst);
        }
        Ok(self.analytic.value(s))
    }
}

#[test]
fn interruption_keeps_the_best_point_and_resumes_identically() {
    let analytic = rosenbrock4();
    let plain = |s: &[f64]| analytic.value(s);
    let options = Options {
        max_evaluations: 300,
        threads: 1,
        ..Options::default()
    };
    let whole = solve(&analytic.problem, &plain, &options, &mut Silent).unwrap();

    let flag = Arc::new(AtomicBool::new(false));
    let interrupting = Interrupting {
        analytic: &analytic,
        calls: AtomicUsize::new(0),
        after: 60,
        flag: flag.clone(),
    };
    let stopped_options = Options {
        stop: Some(flag.clone()),
        ..options.clone()
    };
    let mut keeper = Keeper::default();
    let stopped = solve(
        &analytic.problem,
        &interrupting,
        &stopped_options,
        &mut keeper,
    )
    .unwrap();
    assert_eq!(stopped.stop_reason, StopReason::Interrupted);
    assert!(
        stopped.evaluations <= 60 && stopped.evaluations >= 50,
        "{}",
        stopped.evaluations
    );
    // The best so far is the least value evaluated so far.
    let best = stopped.best_value.unwrap();
    assert!((analytic.value(&stopped.best_point) - best).abs() == 0.0);
    assert!(best <= whole.history[stopped.history.len() - 1].best_value.unwrap());

    let last = Checkpoint::from_json(keeper.checkpoints.last().unwrap()).unwrap();
    let resumed = resume(&analytic.problem, &plain, &options, &mut Silent, &last).unwrap();
    assert_eq!(whole, resumed);
}

#[test]
fn budget_is_respected_and_reported() {
    let analytic = Analytic::new(Family::Quadratic, 8);
    let result = run(
        &analytic,
        &Options {
            max_evaluations: 20,
            ..Options::default()
        },
    );
    assert_eq!(result.stop_reason, StopReason::EvaluationBudget);
    assert_eq!(result.evaluations, 20);
    let full = run(&analytic, &Options::default());
    assert_eq!(full.stop_reason, StopReason::MeshBelowTolerance);
    assert!(full.history.last().unwrap().mesh_size < 0.01);
}

#[test]
fn multi_start_finds_the_other_basin_deterministically() {
    // Two wells on [0, 1]^2: a shallow one near (0.15, 0.15) beside the
    // start and a deep one near (0.85, 0.8).
    let problem = Problem::in_box(
        vec![0.0; 2],
        vec![1.0; 2],
        vec![0.1, 0.1],
        &[(vec![1.0, 1.0], 1.7)],
    );
    let well = |s: &[f64], c: [f64; 2], depth: f64| {
        -depth * (-((s[0] - c[0]).powi(2) + (s[1] - c[1]).powi(2)) / 0.02).exp()
    };
    let objective = |s: &[f64]| well(s, [0.15, 0.15], 1.0) + well(s, [0.85, 0.8], 2.0);
    let single = solve(&problem, &objective, &Options::default(), &mut Silent).unwrap();
    assert!(single.best_value.unwrap() > -1.5, "{:?}", single.best_point);
    let options = Options {
        starts: 6,
        seed: 3,
        ..Options::default()
    };
    let multi = solve(&problem, &objective, &options, &mut Silent).unwrap();
    assert!(multi.best_value.unwrap() < -1.9, "{:?}", multi.best_point);
    assert_eq!(multi.starts.len(), 6);
    assert!(multi.history.iter().any(|h| h.start == 5));
    let again = solve(
        &problem,
        &objective,
        &Options {
            threads: 3,
            ..options.clone()
        },
        &mut Silent,
    )
    .unwrap();
    assert_eq!(multi, again);
}

#[test]
fn failed_evaluations_never_become_the_incumbent() {
    // The objective fails right of s0 = 0.6 and returns NaN above s1 = 0.8.
    struct Failing;
    impl Objective for Failing {
        fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
            if s[0] > 0.6 {
                return Err("outside the model".into());
            }
            Ok(if s[1] > 0.8 { f64::NAN } else { -(s[0] + s[1]) })
        }
    }
    let problem = Problem::in_box(vec![0.0; 2], vec![1.0; 2], vec![0.0, 0.0], &[]);
    let result = solve(&problem, &Failing, &Options::default(), &mut Silent).unwrap();
    assert!(result.failed_evaluations > 0);
    assert!(result.last_failure.is_some());
    let s = &result.best_point;
    assert!(s[0] <= 0.6 && s[1] <= 0.8, "{s:?}");
    assert!(s[0] > 0.55 && s[1] > 0.75, "{s:?}");
}
