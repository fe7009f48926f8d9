//! Bench for stage 5 (solve): evaluations to reach `f <= f_L + 1e-3 (f0 - f_L)`
//! (Moré and Wild's test) on the analytic problems with an active linear
//! constraint, and infeasible evaluations, for the model-based search and
//! for plain tangent-cone compass search. Run: `cargo bench --bench solver`.

use std::time::Instant;

use cellc::solve::analytic::{Analytic, Family, Recorder};
use cellc::solve::multimodal::{Landscape, Multimodal};
use cellc::solve::{Global, Objective, Options, Refine, Silent, solve};

/// The LINCOA figures for the same test (quadratic n = 4, 8, 12;
/// Rosenbrock n = 2, 4).
fn lincoa(family: Family, n: usize) -> Option<usize> {
    match (family, n) {
        (Family::Quadratic, 4) => Some(13),
        (Family::Quadratic, 8) => Some(21),
        (Family::Quadratic, 12) => Some(29),
        (Family::Rosenbrock, 2) => Some(76),
        (Family::Rosenbrock, 4) => Some(102),
        _ => None,
    }
}

fn main() {
    println!("solver benchmark (threads = 1 so that call order is evaluation order)");
    println!(
        "{:<18} {:>3} {:>8} {:>7} {:>7} {:>9} {:>6} {:>6} {:>10} {:>8}",
        "problem", "n", "search", "LINCOA", "compass", "total", "iters", "infeas", "f - f_L", "ms"
    );
    for family in Family::ALL {
        for n in [1, 2, 4, 8, 12] {
            if family == Family::Rosenbrock && n < 2 {
                continue;
            }
            let analytic = Analytic::new(family, n);
            let f_l = analytic.reference_value();
            let mut reached = [None, None];
            let mut totals = [0usize; 2];
            let mut figures = (0, 0, 0.0, 0.0);
            for (k, model_search) in [true, false].into_iter().enumerate() {
                let recorder = Recorder::new(&analytic);
                let options = Options {
                    model_search,
                    threads: 1,
                    max_evaluations: 5000,
                    ..Options::default()
                };
                let clock = Instant::now();
                let result = match solve(&analytic.problem, &recorder, &options, &mut Silent) {
                    Ok(r) => r,
                    Err(e) => {
                        println!("{:<18} {n:>3} error: {e}", family.name());
                        continue;
                    }
                };
                let elapsed_ms = clock.elapsed().as_secs_f64() * 1e3;
                let values = recorder.values();
                let f0 = values[0];
                let target = f_l + 1e-3 * (f0 - f_l);
                reached[k] = values.iter().position(|v| *v <= target).map(|i| i + 1);
                totals[k] = result.evaluations;
                if model_search {
                    let infeasible = recorder.infeasible() + result.infeasible_evaluations;
                    figures = (
                        result.iterations,
                        infeasible,
                        result.best_value.unwrap_or(f64::NAN) - f_l,
                        elapsed_ms,
                    );
                }
            }
            let show = |v: Option<usize>| v.map_or("-".to_string(), |v| v.to_string());
            println!(
                "{:<18} {n:>3} {:>8} {:>7} {:>7} {:>9} {:>6} {:>6} {:>10.2e} {:>8.1}",
                family.name(),
                show(reached[0]),
                show(lincoa(family, n)),
                show(reached[1]),
                format!("{}/{}", totals[0], totals[1]),
                figures.0,
                figures.1,
                figures.2,
                figures.3
            );
        }
    }
    println!(
        "search/compass: evaluations to reach f_L + 1e-3 (f0 - f_L) ('-': not within the run)"
    );
    println!("total: distinct evaluations until the mesh fell below 0.01 (search/compass)");
    parallel_polls();
    best_basin();
}

/// The default search of `cellc solve` for `n` free parameters: the global
/// phase and screening (docs/solver.md).
fn default_global(n: usize, seed: u64) -> Options {
    Options {
        seed,
        global: Some(Global::sized(n, 2000)),
        starts: Global::DEFAULT_STARTS,
        refine: Some(Refine::default_for(0.01, 0.25)),
        ..Options::default()
    }
}

/// How often each search ends in the best basin of the multimodal problems,
/// over 20 seeds, and its mean evaluations.
fn best_basin() {
    const SEEDS: u64 = 20;
    println!();
    println!("best basin over {SEEDS} seeds (fraction of seeds, mean evaluations)");
    println!(
        "{:<10} {:>3} {:>16} {:>18} {:>18}",
        "problem", "n", "local (start)", "3 design starts", "global (default)"
    );
    for landscape in Landscape::ALL {
        for n in [2, 4, 6, 8] {
            let m = Multimodal::new(landscape, n);
            let objective = |s: &[f64]| m.value(s);
            let mut cells = Vec::new();
            for variant in 0..3 {
                let mut found = 0;
                let mut evaluations = 0;
                for seed in 0..SEEDS {
                    let options = match variant {
                        0 => Options {
                            seed,
                            ..Options::default()
                        },
                        1 => Options {
                            seed,
                            starts: 3,
                            ..Options::default()
                        },
                        _ => default_global(n, seed),
                    };
                    let result =
                        solve(&m.problem, &objective, &options, &mut Silent).expect("feasible");
                    found += m.in_best_basin(&result.best_point) as usize;
                    evaluations += result.evaluations;
                }
                cells.push(format!(
                    "{:.2} ({:.0})",
                    found as f64 / SEEDS as f64,
                    evaluations as f64 / SEEDS as f64
                ));
            }
            println!(
                "{:<10} {n:>3} {:>16} {:>18} {:>18}",
                landscape.name(),
                cells[0],
                cells[1],
                cells[2]
            );
        }
    }
}

/// An objective that waits about `micros` per call, as a stand-in for an
/// expensive cost. It sleeps rather than burns CPU: the machine the figures
/// come from has 2 cores shared by several sessions, so a CPU-bound stand-in
/// measures the load, not whether a poll's evaluations overlap.
struct Slow<'a> {
    analytic: &'a Analytic,
    micros: u64,
}

impl Objective for Slow<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        std::thread::sleep(std::time::Duration::from_micros(self.micros));
        Ok(self.analytic.value(s))
    }
}

fn parallel_polls() {
    let analytic = Analytic::new(Family::Rosenbrock, 8);
    let slow = Slow {
        analytic: &analytic,
        micros: 2000,
    };
    let mut results = Vec::new();
    for threads in [1, 2, 4] {
        let options = Options {
            threads,
            max_evaluations: 300,
            ..Options::default()
        };
        let clock = Instant::now();
        let result = solve(&analytic.problem, &slow, &options, &mut Silent).expect("feasible");
        let seconds = clock.elapsed().as_secs_f64();
        println!(
            "parallel polls (compass only): rosenbrock n = 8, 2 ms per evaluation, {threads} thread(s): {} evaluations in {seconds:.2} s",
            result.evaluations
        );
        results.push(result);
    }
    println!(
        "same result and history on 1, 2 and 4 threads: {}",
        results.iter().all(|r| *r == results[0])
    );
}
