//! Benchmark of stage 4 at the paper's resolution (836,381 cells of 3 cm,
//! 640 x 480 pixels), with the real lowering: one evaluation of example A
//! (one depth sensor, every evaluation at a new s, so nothing is cached),
//! one of a three-sensor scenario like example C in which one sensor moved
//! (two sensors from the cache), where the time goes (lowering, the
//! per-sensor pass, fusion and cost), the per-sensor pass with other chunk
//! counts, and the peak resident memory. Scenarios are built in code.
//!
//! Like the `cellc` binary, the benchmark first calls
//! `cellc::keep_freed_memory` (freed blocks kept for reuse);
//! `CELLC_BENCH_SYSTEM_MALLOC=1` leaves the allocator as it is.

use cellc::ir::{Affine, Aggregate, Model, Mount, Orientation, Scenario, SensorKind};
use cellc::lower::incidence::RangeAndSlices;
use cellc::lower::testing::{paper_example_a, param, sensor};
use cellc::lower::view::view_fractions;
use cellc::prob::cells::{
    Aggregation, CellValues, attenuations, complements, sensor_cells_in_chunks,
};
use cellc::prob::{Evaluation, Evaluator};
use std::time::Instant;

/// Three sensors on three faces around example A's work cell, each with
/// two free coordinates, looking at a point near the arm (example C's
/// layout in example A's frame): a presence sensor above, two depth
/// sensors on the -x and -y walls.
fn three_sensor_scenario() -> Scenario {
    let mut scenario = paper_example_a();
    let target_m = [0.15, 0.35, 1.0];
    scenario.sensors.clear();
    scenario.params.clear();
    for (name, lo, hi, start) in [
        ("x1", -0.85, 1.15, 0.15),
        ("y1", -0.65, 1.35, 0.35),
        ("y2", -0.65, 1.35, 0.35),
        ("z2", 0.8, 2.8, 1.8),
        ("x3", -0.85, 1.15, 0.15),
        ("z3", 0.8, 2.8, 1.8),
    ] {
        scenario.params.push(param(name, lo, hi, start));
    }
    let mounts = [
        (
            "presence_1",
            SensorKind::Presence,
            [Affine::param(0), Affine::param(1), Affine::constant(3.1)],
        ),
        (
            "depth_2",
            SensorKind::Depth,
            [Affine::constant(-1.5), Affine::param(2), Affine::param(3)],
        ),
        (
            "depth_3",
            SensorKind::Depth,
            [Affine::param(4), Affine::constant(-1.5), Affine::param(5)],
        ),
    ];
    for (name, kind, coords) in mounts {
        let mut s = sensor(name, kind, 640, 480, [0.0; 3], target_m);
        s.mount = Mount::Point { coords };
        s.orientation = Orientation::LookAt {
            target_m,
            up: [0.0, 0.0, 1.0],
        };
        if kind == SensorKind::Presence {
            s.slice_m = scenario.workcell.cell_m;
            s.slice_declared = false;
        }
        scenario.sensors.push(s);
    }
    scenario.objective.separation_m = 0.3;
    scenario
}

/// Medians over evaluations of wall time and of each stage.
fn report(label: &str, evaluations: &[(f64, Evaluation)]) {
    let median = |f: &dyn Fn(&(f64, Evaluation)) -> f64| {
        let mut v: Vec<f64> = evaluations.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "{label}: median {:.1} ms per evaluation over {} (best {:.1} ms); of which sensors (lowering fused with the per-sensor pass) {:.1} ms, fusion and cost {:.1} ms; {} sensor(s) lowered each",
        median(&|e| e.0),
        evaluations.len(),
        evaluations
            .iter()
            .map(|e| e.0)
            .fold(f64::INFINITY, f64::min),
        median(&|e| e.1.timings.sensors_s * 1e3),
        median(&|e| e.1.timings.fuse_s * 1e3),
        evaluations[0].1.timings.sensors_lowered,
    );
}

fn timed(evaluator: &Evaluator, s: &[f64]) -> (f64, Evaluation) {
    let t = Instant::now();
    let evaluation = evaluator.evaluate(s).expect("a feasible placement");
    (t.elapsed().as_secs_f64() * 1e3, evaluation)
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// CPU time of the whole process so far (every thread), nanoseconds, from
/// `/proc/self/task/*/schedstat`. On a loaded shared machine it varies much
/// less than wall time, so it is printed beside it.
fn process_cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| {
            s.split_whitespace()
                .next()
                .and_then(|x| x.parse::<u64>().ok())
        })
        .sum()
}

/// A timing over several runs: best and median wall time, median CPU time
/// (all threads), milliseconds.
struct Timing {
    best_ms: f64,
    median_ms: f64,
    cpu_ms: f64,
}

impl std::fmt::Display for Timing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wall best {:.1} ms, median {:.1} ms; CPU {:.1} ms",
            self.best_ms, self.median_ms, self.cpu_ms
        )
    }
}

fn time_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> Timing {
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for _ in 0..runs {
        let (t, c) = (Instant::now(), process_cpu_ns());
        std::hint::black_box(f());
        wall.push(t.elapsed().as_secs_f64() * 1e3);
        cpu.push((process_cpu_ns() - c) as f64 * 1e-6);
    }
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    Timing {
        best_ms: wall[0],
        median_ms: wall[runs / 2],
        cpu_ms: cpu[runs / 2],
    }
}

fn main() {
    if std::env::var_os("CELLC_BENCH_SYSTEM_MALLOC").is_none() {
        cellc::keep_freed_memory();
    }
    println!(
        "stage 4 benchmark, {} rayon threads, {} cores on this machine (shared)",
        rayon::current_num_threads(),
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    // `cargo bench --bench eval -- pass` times only the per-sensor pass;
    // `-- consistent` or `-- paper` only that model.
    let args: Vec<String> = std::env::args().collect();
    let only_pass = args.iter().any(|a| a == "pass");
    let models: Vec<Model> = match (
        args.iter().any(|a| a == "consistent"),
        args.iter().any(|a| a == "paper"),
    ) {
        (true, false) => vec![Model::Consistent],
        (false, true) => vec![Model::Paper],
        _ => vec![Model::Consistent, Model::Paper],
    };
    for model in models {
        println!("== model: {model:?} ==");
        bench_model(model, only_pass);
    }
    println!("peak RSS (VmHWM): {:.0} MiB", peak_rss_mib());
}

/// The benchmark of one model: example A uncached, the per-sensor pass
/// alone, three sensors with one moved.
fn bench_model(model: Model, only_pass: bool) {
    let a = paper_example_a().with_model(model, Aggregate::Union);
    let t = Instant::now();
    let evaluator = Evaluator::new(&a, false).expect("example A lowers");
    println!(
        "example A: {} cells; grid and priors (robot sampling included) in {:.0} ms",
        evaluator.grid().n_cells(),
        t.elapsed().as_secs_f64() * 1e3
    );
    let runs: Vec<(f64, Evaluation)> = (0..if only_pass { 1 } else { 7 })
        .map(|i| timed(&evaluator, &[0.1 + 0.1 * i as f64]))
        .collect();
    report("example A, one depth sensor, uncached", &runs);
    println!(
        "  J at s = 0.1 .. 0.7: {:?}",
        runs.iter().map(|r| r.1.j).collect::<Vec<_>>()
    );

    // The per-sensor pass alone on one real incidence, for each chunk count.
    let s = [0.3];
    let pose = cellc::lower::sensor_pose(&a, 0, &s).expect("a pose");
    let t = Instant::now();
    let incidence = cellc::lower::lower_sensor(evaluator.grid(), &a.sensors[0], &pose);
    println!(
        "one lowering: {} entries ({:.1} per pixel) in {:.0} ms",
        incidence.n_entries(),
        incidence.n_entries() as f64 / incidence.n_pixels() as f64,
        t.elapsed().as_secs_f64() * 1e3
    );
    let priors = evaluator.priors();
    let (values, aggregations, view) = match model {
        Model::Paper => (
            complements(&priors.p_obstacle, &priors.p_robot),
            vec![Aggregation::Union, Aggregation::Mean],
            None,
        ),
        Model::Consistent => {
            let range = RangeAndSlices::of(&a.sensors[0], evaluator.grid());
            let t = Instant::now();
            let view = view_fractions(evaluator.grid(), 640, 480, &range, &pose);
            println!(
                "view fractions of one pose: {:.1} ms",
                t.elapsed().as_secs_f64() * 1e3
            );
            (
                attenuations(&priors.mu_obstacle, &priors.mu_robot),
                vec![Aggregation::ChordMean],
                Some(view),
            )
        }
    };
    for kind in [SensorKind::Depth, SensorKind::Presence] {
        for &aggregation in &aggregations {
            for n_chunks in if only_pass { vec![4] } else { vec![1, 2, 4, 8] } {
                let timing = time_ms(5, || {
                    sensor_cells_in_chunks(
                        &incidence,
                        kind,
                        &CellValues::single(&values),
                        aggregation,
                        view.as_deref(),
                        n_chunks,
                    )
                });
                println!(
                    "  per-sensor pass, {kind:?}, {aggregation:?}, {n_chunks} chunk(s): {timing}"
                );
            }
        }
    }
    drop((incidence, values, evaluator));
    if only_pass {
        return;
    }

    let c = three_sensor_scenario().with_model(model, Aggregate::Union);
    let evaluator = Evaluator::new(&c, false).expect("the three-sensor scenario lowers");
    let start = c.start();
    let cold = timed(&evaluator, &start);
    report("three sensors, all lowered", &[cold]);
    let mut moved = Vec::new();
    for i in 0..6 {
        let mut s = start.clone();
        // Move depth_2 (y2) only: the other two come from the cache.
        s[2] += 0.05 * (i + 1) as f64;
        moved.push(timed(&evaluator, &s));
    }
    report("three sensors, one moved", &moved);
    println!("  stats: {:?}", evaluator.stats());
}
