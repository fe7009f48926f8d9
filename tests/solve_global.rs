//! Tests of stage 5's global phase and coarse-to-fine solving: independent
//! starts, the best basin found where a local search misses it, basins
//! already explored left early, the same bits for every thread count, and
//! checkpoints that resume to the same continuation in every phase.

use std::sync::atomic::{AtomicUsize, Ordering};

use cellc::solve::multimodal::{Landscape, Multimodal};
use cellc::solve::{
    Checkpoint, Global, Objective, Options, Refine, Silent, SolveResult, StepKind, resume, solve,
    solve_coarse_to_fine,
};

use cellc::solve::analytic::Keeper;

fn global_options(n: usize) -> Options {
    Options {
        global: Some(Global::sized(n, 2000)),
        starts: Global::DEFAULT_STARTS,
        ..Options::default()
    }
}

#[test]
fn extra_starts_draw_every_coordinate_afresh() {
    let m = Multimodal::new(Landscape::Wells, 6);
    let objective = |s: &[f64]| m.value(s);
    // A coarse tolerance: each start ends after a few polls.
    let options = Options {
        starts: 8,
        seed: 5,
        mesh_tolerance: 0.2,
        ..Options::default()
    };
    let result = solve(&m.problem, &objective, &options, &mut Silent).unwrap();
    let mut coordinates: Vec<f64> = result
        .starts
        .iter()
        .skip(1)
        .flat_map(|s| s.start_point.clone())
        .collect();
    assert_eq!(coordinates.len(), 7 * 6);
    let drawn = coordinates.len();
    coordinates.sort_by(f64::total_cmp);
    coordinates.dedup();
    assert_eq!(coordinates.len(), drawn, "a coordinate was reused");
}

#[test]
fn the_global_phase_finds_the_basin_a_local_search_misses() {
    let m = Multimodal::new(Landscape::Wells, 4);
    let objective = |s: &[f64]| m.value(s);
    let local = solve(&m.problem, &objective, &Options::default(), &mut Silent).unwrap();
    assert!(!m.in_best_basin(&local.best_point));
    let mut found = 0;
    for seed in 0..5 {
        let options = Options {
            seed,
            ..global_options(4)
        };
        let result = solve(&m.problem, &objective, &options, &mut Silent).unwrap();
        assert_eq!(result.samples, options.global.unwrap().samples);
        assert_eq!(result.infeasible_evaluations, 0);
        found += m.in_best_basin(&result.best_point) as usize;
    }
    assert!(found >= 3, "best basin in {found} of 5 seeds");
}

#[test]
fn a_start_that_falls_into_an_explored_basin_stops() {
    // One bowl: every local search ends at its bottom, so each one after the
    // first is stopped there, early.
    let problem = cellc::solve::Problem::in_box(vec![0.0; 3], vec![1.0; 3], vec![0.1; 3], &[]);
    let objective = |s: &[f64]| s.iter().map(|x| (x - 0.6) * (x - 0.6)).sum::<f64>();
    let options = Options {
        starts: 4,
        ..global_options(3)
    };
    let result = solve(&problem, &objective, &options, &mut Silent).unwrap();
    assert_eq!(result.starts.len(), 4);
    assert_eq!(result.starts[0].merged_into, None);
    for start in &result.starts[1..] {
        assert_eq!(start.merged_into, Some(0), "{start:?}");
        assert!(start.iterations < result.starts[0].iterations);
    }
}

/// The fine objective and a coarse one that is its value plus a smooth
/// error (what a coarser grid gives under a consistent model).
struct Counted<'a> {
    m: &'a Multimodal,
    error: f64,
    calls: AtomicUsize,
}

impl Objective for Counted<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        self.calls.fetch_add(1, Ordering::SeqCst);
        let wobble: f64 = s.iter().map(|x| (0.7 * x).sin()).sum();
        Ok(self.m.value(s) + self.error * wobble)
    }
}

fn counted(m: &Multimodal, error: f64) -> Counted<'_> {
    Counted {
        m,
        error,
        calls: AtomicUsize::new(0),
    }
}

fn refine_options(n: usize) -> Options {
    Options {
        refine: Some(Refine {
            switch_mesh: 0.04,
            finalists: 1,
        }),
        ..global_options(n)
    }
}

#[test]
fn coarse_to_fine_ends_on_the_fine_objective_with_few_fine_evaluations() {
    let m = Multimodal::new(Landscape::Wells, 4);
    let coarse = counted(&m, 0.01);
    let fine = counted(&m, 0.0);
    let options = Options {
        seed: 1,
        ..refine_options(4)
    };
    let result =
        solve_coarse_to_fine(&m.problem, &coarse, &fine, &options, &mut Silent, None).unwrap();
    assert_eq!(result.best_level, 1);
    let [c, f] = result.level_evaluations[..] else {
        panic!("{:?}", result.level_evaluations)
    };
    assert_eq!(c, coarse.calls.load(Ordering::SeqCst));
    assert_eq!(f, fine.calls.load(Ordering::SeqCst));
    assert_eq!(c + f, result.evaluations);
    // The value is the fine objective's, at a point in the best basin, as
    // good as the fine objective's own global search gets.
    assert_eq!(result.best_value, Some(m.value(&result.best_point)));
    assert!(m.in_best_basin(&result.best_point));
    let fine_options = Options {
        seed: 1,
        ..global_options(4)
    };
    let fine_only = solve(
        &m.problem,
        &|s: &[f64]| m.value(s),
        &fine_options,
        &mut Silent,
    )
    .unwrap();
    assert!(result.best_value.unwrap() <= fine_only.best_value.unwrap() + 1e-4);
    assert!(
        2 * f < fine_only.evaluations,
        "{f} fine evaluations against {}",
        fine_only.evaluations
    );
    // The history says which objective each iteration used.
    let first_fine = result.history.iter().position(|h| h.level == 1).unwrap();
    assert!(result.history[..first_fine].iter().all(|h| h.level == 0));
    assert!(result.history[first_fine..].iter().all(|h| h.level == 1));
    assert!(result.history.iter().any(|h| h.step == StepKind::Sample));
}

#[test]
fn thread_count_changes_nothing_in_any_phase() {
    let m = Multimodal::new(Landscape::Rastrigin, 3);
    let run = |threads: usize| -> (SolveResult, SolveResult) {
        let plain = |s: &[f64]| m.value(s);
        let global = solve(
            &m.problem,
            &plain,
            &Options {
                threads,
                ..global_options(3)
            },
            &mut Silent,
        )
        .unwrap();
        let coarse = counted(&m, 0.02);
        let fine = counted(&m, 0.0);
        let refined = solve_coarse_to_fine(
            &m.problem,
            &coarse,
            &fine,
            &Options {
                threads,
                ..refine_options(3)
            },
            &mut Silent,
            None,
        )
        .unwrap();
        (global, refined)
    };
    let one = run(1);
    assert!(one.0.samples > 0 && one.1.level_evaluations[1] > 0);
    for threads in [2, 4] {
        assert_eq!(one, run(threads), "{threads} threads");
    }
}

#[test]
fn every_checkpoint_resumes_to_the_same_result() {
    let m = Multimodal::new(Landscape::Wells, 3);
    let coarse = counted(&m, 0.01);
    let fine = counted(&m, 0.0);
    let options = Options {
        threads: 1,
        ..refine_options(3)
    };
    let mut keeper = Keeper::default();
    let whole =
        solve_coarse_to_fine(&m.problem, &coarse, &fine, &options, &mut keeper, None).unwrap();
    let n = keeper.checkpoints.len();
    assert!(n > 10);
    // In the global phase, in the coarse local searches, in the fine phase.
    let steps: Vec<usize> = vec![0, 1, n / 3, n / 2, n - 2];
    for k in steps {
        let checkpoint = Checkpoint::from_json(&keeper.checkpoints[k]).unwrap();
        let resumed = solve_coarse_to_fine(
            &m.problem,
            &coarse,
            &fine,
            &options,
            &mut Silent,
            Some(&checkpoint),
        )
        .unwrap();
        assert_eq!(whole, resumed, "from checkpoint {k} of {n}");
    }
    // A global-only checkpoint is refused by coarse-to-fine, and back.
    let plain = |s: &[f64]| m.value(s);
    let mut keeper = Keeper::default();
    solve(&m.problem, &plain, &global_options(3), &mut keeper).unwrap();
    let checkpoint = Checkpoint::from_json(&keeper.checkpoints[3]).unwrap();
    assert!(checkpoint.check_resumable(&m.problem, &options).is_err());
    assert!(
        resume(
            &m.problem,
            &plain,
            &global_options(3),
            &mut Silent,
            &checkpoint
        )
        .is_ok()
    );
}

#[test]
fn screening_refines_the_best_local_result_with_one_objective() {
    let m = Multimodal::new(Landscape::Wells, 4);
    let plain = |s: &[f64]| m.value(s);
    let options = Options {
        starts: 6,
        seed: 1,
        ..refine_options(4)
    };
    let result = solve(&m.problem, &plain, &options, &mut Silent).unwrap();
    assert_eq!(result.level_evaluations, vec![result.evaluations]);
    assert_eq!(result.best_level, 0);
    // Six screening runs that stop at the switch mesh (or in a basin already
    // explored), then one finalist run to the tolerance.
    let screened: Vec<_> = result.starts.iter().take(6).collect();
    assert_eq!(result.starts.len(), 7);
    let finalist = &result.starts[6];
    assert!(
        screened
            .iter()
            .all(|s| s.best_value.unwrap() >= finalist.best_value.unwrap())
    );
    assert!(result.history.last().unwrap().mesh_size < 0.01);
    assert!(m.in_best_basin(&result.best_point));
}

#[test]
fn malformed_settings_are_refused() {
    let m = Multimodal::new(Landscape::Wells, 2);
    let plain = |s: &[f64]| m.value(s);
    // A switch below the tolerance.
    let low = Options {
        refine: Some(Refine {
            switch_mesh: 0.005,
            finalists: 1,
        }),
        ..Options::default()
    };
    assert!(solve_coarse_to_fine(&m.problem, &plain, &plain, &low, &mut Silent, None).is_err());
    let empty = Options {
        global: Some(Global {
            samples: 0,
            distinct: 0.2,
            basin_radius: 0.1,
        }),
        ..Options::default()
    };
    assert!(solve(&m.problem, &plain, &empty, &mut Silent).is_err());
}

#[test]
fn the_final_phase_keeps_a_quarter_of_the_budget() {
    let m = Multimodal::new(Landscape::Wells, 3);
    let coarse = counted(&m, 0.01);
    let fine = counted(&m, 0.0);
    for budget in [1, 2, 5, 20, 37] {
        let options = Options {
            max_evaluations: budget,
            ..refine_options(3)
        };
        let result =
            solve_coarse_to_fine(&m.problem, &coarse, &fine, &options, &mut Silent, None).unwrap();
        assert!(result.evaluations <= budget, "{budget}");
        // The fine objective is always reached, and gives the value.
        assert_eq!(result.best_level, 1, "{budget}");
        assert!(result.level_evaluations[1] >= 1, "{budget}");
        assert!(
            result.level_evaluations[0] <= budget - budget.div_ceil(4),
            "{budget}"
        );
        assert!(result.best_value.is_some(), "{budget}");
    }
}

#[test]
fn checkpoints_of_another_number_of_objectives_are_refused_and_the_tolerance_may_change() {
    let m = Multimodal::new(Landscape::Wells, 3);
    let plain = |s: &[f64]| m.value(s);
    let options = Options {
        threads: 1,
        ..refine_options(3)
    };
    let mut keeper = Keeper::default();
    let whole = solve(&m.problem, &plain, &options, &mut keeper).unwrap();
    let checkpoint = Checkpoint::from_json(&keeper.checkpoints[5]).unwrap();
    let coarse = counted(&m, 0.01);
    let refused = solve_coarse_to_fine(
        &m.problem,
        &coarse,
        &plain,
        &options,
        &mut Silent,
        Some(&checkpoint),
    );
    assert!(refused.is_err());
    // A smaller tolerance on resume (and with it another default switch
    // mesh) is accepted; the switch mesh in force stays the checkpoint's.
    let tighter = Options {
        mesh_tolerance: 0.005,
        refine: Some(Refine {
            switch_mesh: 0.02,
            finalists: 1,
        }),
        ..options.clone()
    };
    let resumed = resume(&m.problem, &plain, &tighter, &mut Silent, &checkpoint).unwrap();
    assert!(resumed.best_value.unwrap() <= whole.best_value.unwrap() + 1e-12);
}
