//! Benchmark of scanners and light curtains on the shipped guarded cell
//! (`scenarios/guarded-cell.cell`: a ceiling camera of 320 x 288, a
//! PSENscan of 2,750 beams, a light curtain of 60 beams; 242,109 cells of
//! 5 cm): the lowering of each sensor, a whole evaluation, and what the
//! ISO 13855 check adds to one. Prints medians over several runs.
//! Run with `cargo bench --bench guards`.

use cellc::lower::incidence::lower_sensor;
use cellc::lower::{Grid, sensor_pose};
use cellc::prob::Evaluator;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    median(
        (0..runs)
            .map(|_| {
                let start = Instant::now();
                std::hint::black_box(f());
                start.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

fn main() {
    let text =
        std::fs::read_to_string("scenarios/guarded-cell.cell").expect("the shipped scenario");
    let checked = cellc::check::check_source("guarded-cell.cell", &text);
    let scenario = checked.scenario.expect("the shipped scenario checks");
    let grid = Grid::from_workcell(&scenario.workcell);
    let s = scenario.start();
    println!(
        "guarded cell: {} cells of {} cm, {} rayon threads",
        grid.n_cells(),
        grid.cell_m * 100.0,
        rayon::current_num_threads()
    );
    for (i, sensor) in scenario.sensors.iter().enumerate() {
        let pose = sensor_pose(&scenario, i, &s).unwrap();
        let incidence = lower_sensor(&grid, sensor, &pose);
        let t = time(9, || lower_sensor(&grid, sensor, &pose));
        println!(
            "lower `{}` ({}, {} x {} pixels): {:.2} ms, {} entries",
            sensor.name,
            sensor.projection.word(),
            sensor.width_px,
            sensor.height_px,
            t * 1e3,
            incidence.n_entries()
        );
    }
    let evaluator = Evaluator::new(&scenario, false).unwrap();
    // Every sensor's pose changes between runs, so each run lowers all
    // three (no cache hit): a fresh evaluation.
    let params = scenario.params.len();
    let mut k = 0usize;
    let fresh = time(9, || {
        k += 1;
        let mut s = s.clone();
        for (j, value) in s.iter_mut().enumerate().take(params) {
            let p = &scenario.params[j];
            *value = p.lower + (p.upper - p.lower) * ((k * (j + 3)) % 17) as f64 / 17.0;
        }
        evaluator.evaluate(&s).unwrap()
    });
    println!("evaluation, every sensor lowered: {:.1} ms", fresh * 1e3);
    let cached = time(9, || evaluator.evaluate(&s).unwrap());
    println!(
        "evaluation, every sensor cached (fusion, cost and the ISO 13855 check): {:.1} ms",
        cached * 1e3
    );
    let safety = cellc::prob::standards::Safety::new(&scenario, &grid, evaluator.priors()).unwrap();
    let poses: Vec<_> = (0..scenario.sensors.len())
        .map(|i| sensor_pose(&scenario, i, &s).unwrap())
        .collect();
    let check = time(9, || safety.check(&scenario, &poses));
    let (findings, _) = safety.check(&scenario, &poses);
    println!(
        "ISO 13855 check of {} guards alone: {:.1} ms",
        findings.len(),
        check * 1e3
    );
}
