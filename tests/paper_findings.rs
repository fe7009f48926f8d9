//! Tests of the paper's findings (docs/results.md) on the four
//! paper scenarios at a coarse resolution (6 cm cells, 160 x 120 images),
//! through the library: sweeps with `cellc::sweep`, searches with
//! `cellc::solve`. Where the reconstruction does not reproduce a finding,
//! the test asserts the cause found instead (docs/results.md): the scene of
//! example A is mirror-symmetric, so J(s) = J(1 - s).

use cellc::ir::{Aggregate, Scenario};
use cellc::prob::Evaluator;
use cellc::solve::{Objective, Options, Problem, Silent, solve};
use cellc::sweep::{Sweep, parse_axis, run};

fn coarse(name: &str) -> Scenario {
    let path = format!(
        "{}/scenarios/paper/literal/{name}.cell",
        env!("CARGO_MANIFEST_DIR")
    );
    cellc::check::check_file(std::path::Path::new(&path))
        .scenario
        .unwrap_or_else(|| panic!("{name} checks"))
        .with_cell_size(0.06)
        .with_image_size(160, 120)
}

fn sweep(scenario: &Scenario, specs: &[&str]) -> Sweep {
    let evaluator = Evaluator::new(scenario, false).unwrap();
    let axes: Vec<_> = specs
        .iter()
        .map(|s| parse_axis(scenario, s).unwrap())
        .collect();
    run(&evaluator, &scenario.start(), &axes).unwrap()
}

struct Cost(Evaluator);

impl Objective for Cost {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        self.0.evaluate(s).map(|e| e.j).map_err(|e| e.to_string())
    }
}

/// s* and J* from the scenario's start with the scenario's tolerance.
fn solve_scenario(scenario: &Scenario) -> (Vec<f64>, f64) {
    let problem = Problem::from_scenario(scenario);
    let options = Options {
        mesh_tolerance: scenario.solver.mesh_tolerance,
        ..Options::default()
    };
    let cost = Cost(Evaluator::new(scenario, false).unwrap());
    let result = solve(&problem, &cost, &options, &mut Silent).unwrap();
    assert_eq!(result.infeasible_evaluations, 0);
    (
        result.best_point,
        result.best_value.expect("an evaluation succeeded"),
    )
}

#[test]
fn example_a_wall_sweep_shape_and_presence_optimum() {
    let depth = coarse("a-depth");
    let presence = coarse("a-presence");
    let jd = sweep(&depth, &["s_d=0:1:41"]).j_values();
    let jp = sweep(&presence, &["s_p=0:1:41"]).j_values();
    let max_d = jd.iter().copied().fold(f64::MIN, f64::max);
    // "J is largest at s = 0": the sensor behind the wall. At s in
    // [0, 0.125] the wall hides the whole cell and J is flat; the largest
    // value there exceeds J(0) by 0.07 % at this resolution.
    assert!(jd[0] >= 0.995 * max_d, "J(0) = {} vs max {max_d}", jd[0]);
    assert!(
        jd[0] > 1.5 * jd[20],
        "the wall must cost: {} vs {}",
        jd[0],
        jd[20]
    );
    // The reconstruction is mirror-symmetric about y = 135 cm: J(s) =
    // J(1 - s) to rounding, which is why s*_depth = 0.5781 cannot appear.
    for i in 0..=40 {
        let rel = (jd[i] - jd[40 - i]).abs() / jd[i];
        assert!(rel < 1e-9, "J({}) != J(1 - s): {rel}", i as f64 / 40.0);
    }
    // J_depth < J_presence: with the paper's union it holds at the optima
    // of both (s = 0.25, 0.5, 0.75), not at every point (docs/results.md).
    for i in [10, 20, 30] {
        assert!(
            jd[i] < jp[i],
            "s = {}: {} vs {}",
            i as f64 / 40.0,
            jd[i],
            jp[i]
        );
    }
    let (s_p, _) = solve_scenario(&presence);
    assert!((s_p[0] - 0.5).abs() <= 0.02, "s*_presence = {}", s_p[0]);
    let (s_d, j_d) = solve_scenario(&depth);
    // Symmetric scene: the depth optimum is the symmetric point 0.5
    // (the paper's 0.5781 lies outside this reconstruction's reach).
    assert!((s_d[0] - 0.5).abs() <= 0.02, "s*_depth = {}", s_d[0]);
    assert!(j_d <= jd.iter().copied().fold(f64::MAX, f64::min) * (1.0 + 1e-9));
}

#[test]
fn example_a_mean_aggregation_puts_depth_below_presence() {
    // With the mean aggregation (docs/model.md section 6) depth is never above
    // presence: strictly below wherever a sensor sees some of the cell, and
    // equal on the wall plateau, where the wall hides the whole cell from
    // either kind of sensor. The wall position is the strict maximum.
    let mut depth = coarse("a-depth");
    let mut presence = coarse("a-presence");
    depth.objective.aggregate = Aggregate::Mean;
    presence.objective.aggregate = Aggregate::Mean;
    let jd = sweep(&depth, &["s_d=0:1:41"]).j_values();
    let jp = sweep(&presence, &["s_p=0:1:41"]).j_values();
    let max_d = jd.iter().copied().fold(f64::MIN, f64::max);
    assert_eq!(jd[0], max_d);
    for i in 0..=40 {
        assert!(
            jd[i] < jp[i] || (jd[i] == jp[i] && jd[i] == jd[0]),
            "s = {}: {} vs {}",
            i as f64 / 40.0,
            jd[i],
            jp[i]
        );
    }
    let below = (0..=40).filter(|&i| jd[i] < jp[i]).count();
    assert!(below >= 33, "depth below presence at {below} of 41 points");
}

#[test]
fn example_b_landscape_and_optimum() {
    let b = coarse("b-two-sensors");
    let grid = sweep(&b, &["s_d=0:1:9", "s_p=0:1:9"]);
    let j = grid.j_values();
    let at = |i: usize, k: usize| j[i * 9 + k];
    let best = grid.best().unwrap().j();
    // High cost behind the wall (s_d = 0) and at the sensor-dependence
    // point (0.5, 0), where the separation penalty applies.
    assert!(
        at(0, 4) > 1.5 * best,
        "behind the wall: {} vs {best}",
        at(0, 4)
    );
    assert!(
        at(4, 0) > 10.0 * best,
        "dependence point: {} vs {best}",
        at(4, 0)
    );
    let (s, j_star) = solve_scenario(&b);
    // The search from (0, 0) ends in a local minimum within 0.1 % of the
    // best point of the 9 x 9 grid (docs/results.md).
    assert!(j_star <= best * 1.01, "s* {s:?} J* {j_star} vs grid {best}");
    // The depth coordinate of the paper's optimum, 0.5, is reproduced
    // within a poll step at the final mesh (0.01).
    assert!((s[0] - 0.5).abs() <= 0.02, "s*_d = {}", s[0]);
}

#[test]
fn example_c_improves_on_the_start_and_stays_on_the_squares() {
    let c = coarse("c-three-sensors");
    let evaluator = Evaluator::new(&c, false).unwrap();
    let j0 = evaluator.evaluate(&c.start()).unwrap().j;
    let (s, j_star) = solve_scenario(&c);
    assert!(j_star < 0.8 * j0, "J(s*) = {j_star} vs J(s0) = {j0}");
    for (value, p) in s.iter().zip(&c.params) {
        assert!(
            *value >= p.lower - 1e-12 && *value <= p.upper + 1e-12,
            "{} = {value} outside [{}, {}]",
            p.name,
            p.lower,
            p.upper
        );
    }
}
