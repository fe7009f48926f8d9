//! Benchmark of the per-sensor pass over several operating conditions at
//! once (`prob::cells::sensor_cells_lowered_multi`): each pixel of the
//! sensor is lowered once and its entries serve every condition's priors,
//! against the pass for one condition. On the paper's example C at full
//! resolution (836,381 cells of 3 cm, a 640 x 480 depth sensor), for 1, 2
//! and 4 conditions. Prints medians over several runs.
//! Run with `cargo bench --bench conditions`.

use cellc::lower::incidence::{PixelLowering, RangeAndSlices};
use cellc::lower::view::view_fractions;
use cellc::lower::{Grid, priors, sensor_pose};
use cellc::prob::cells::{Aggregation, CellValues, attenuations, sensor_cells_lowered_multi};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let path = "scenarios/paper/c-three-sensors.cell";
    let text = std::fs::read_to_string(path).expect("the shipped scenario");
    let scenario = cellc::check::check_source(path, &text)
        .scenario
        .expect("the shipped scenario checks");
    let grid = Grid::from_workcell(&scenario.workcell);
    let priors = priors(&scenario, &grid, false);
    let base = attenuations(&priors.mu_obstacle, &priors.mu_robot);
    // Other conditions: the same cell with the operator's attenuation
    // scaled (what another station or shift changes), so that no two sets
    // are alike.
    let sets: Vec<Vec<[f64; 2]>> = (0..4)
        .map(|k| {
            base.iter()
                .map(|&[o, r]| [o * (1.0 + 0.25 * k as f64), r])
                .collect()
        })
        .collect();
    let s = scenario.start();
    println!(
        "example C: {} cells of {} cm, {} rayon threads",
        grid.n_cells(),
        grid.cell_m * 100.0,
        rayon::current_num_threads()
    );
    // A whole evaluation (every sensor lowered) without conditions, and
    // with 2 and 4 conditions: copies of the scenario (the work of so many
    // conditions that agree everywhere), and shifts in which the operator
    // is there a different share of the time (the operator's peak scaled
    // by 1, 3/4, 1/2, 1/4: the conditions differ wherever the operator
    // can be, 60 % of the cells).
    let base_time = time_evaluation(&scenario);
    println!(
        "evaluation, every sensor lowered, no conditions: {:.0} ms",
        base_time * 1e3
    );
    for (case, scale) in [("copies", false), ("shifts", true)] {
        for k in [2usize, 4] {
            let mut with = scenario.clone();
            with.conditions = (0..k)
                .map(|c| {
                    let mut occupancy = scenario.occupancy.clone();
                    if scale {
                        for o in &mut occupancy {
                            o.peak *= 1.0 - 0.25 * c as f64;
                        }
                    }
                    cellc::ir::Condition {
                        name: format!("{case} {c}"),
                        weight: 1.0,
                        occupancy,
                        robots: scenario.robots.clone(),
                        span: None,
                    }
                })
                .collect();
            let t = time_evaluation(&with);
            println!(
                "evaluation, every sensor lowered, {k} conditions ({case}): {:.0} ms, {:.2} x none",
                t * 1e3,
                t / base_time
            );
        }
    }
    if std::env::var("CONDITIONS_ONLY").is_ok_and(|v| v == "evaluation") {
        return;
    }
    for (i, sensor) in scenario.sensors.iter().enumerate() {
        let pose = sensor_pose(&scenario, i, &s).unwrap();
        let range = RangeAndSlices::of(sensor, &grid);
        let view = view_fractions(&grid, sensor.width_px, sensor.height_px, &range, &pose);
        let mut one = 0.0;
        for k in [1, 2, 4] {
            let refs: Vec<&[[f64; 2]]> = sets[..k].iter().map(|v| v.as_slice()).collect();
            let refs = CellValues::interleave(&refs).unwrap();
            let t = median(
                (0..5)
                    .map(|_| {
                        let started = Instant::now();
                        let lowering = PixelLowering::new(
                            &grid,
                            sensor.width_px,
                            sensor.height_px,
                            &range,
                            &pose,
                        );
                        std::hint::black_box(
                            sensor_cells_lowered_multi(
                                &lowering,
                                sensor.kind,
                                &refs,
                                Aggregation::ChordMean,
                                Some(&view),
                            )
                            .unwrap(),
                        );
                        started.elapsed().as_secs_f64()
                    })
                    .collect(),
            );
            if k == 1 {
                one = t;
            }
            println!(
                "`{}` ({:?}, {} x {}): {k} condition(s) {:.0} ms, {:.2} x one",
                sensor.name,
                sensor.kind,
                sensor.width_px,
                sensor.height_px,
                t * 1e3,
                t / one
            );
        }
    }
}

/// The median time of three evaluations of a fresh evaluator, each at a
/// placement where every parameter moved (so every sensor is lowered).
fn time_evaluation(scenario: &cellc::ir::Scenario) -> f64 {
    let evaluator = cellc::prob::Evaluator::new(scenario, false).unwrap();
    let s = scenario.start();
    median(
        (0..3)
            .map(|run| {
                let at: Vec<f64> = s.iter().map(|x| x + 1e-4 * (run + 1) as f64).collect();
                let started = Instant::now();
                std::hint::black_box(evaluator.evaluate(&at).unwrap());
                started.elapsed().as_secs_f64()
            })
            .collect(),
    )
}
