//! Operating conditions (issue 18, the engine): several sets of operators
//! and robots over one geometry, their costs combined as the objective
//! asks. Conditions that are copies of the scenario give its J bit for
//! bit, one condition is the plain scenario, and the combinations (mean,
//! worst case, CVaR) weigh the conditions as documented.

use cellc::check::check_source;
use cellc::ir::{Condition, ConditionObjective, Scenario};
use cellc::prob::{Evaluator, condition_shares};

fn load(path: &str, cell_m: f64) -> Scenario {
    let text = std::fs::read_to_string(path).unwrap();
    check_source(path, &text)
        .into_scenario()
        .unwrap_or_else(|e| panic!("{e:#?}"))
        .with_cell_size(cell_m)
}

/// The scenario's own operators and robots as a condition.
fn copy(scenario: &Scenario, name: &str, weight: f64) -> Condition {
    Condition {
        name: name.into(),
        weight,
        occupancy: scenario.occupancy.clone(),
        robots: scenario.robots.clone(),
        span: None,
    }
}

#[test]
fn copies_of_the_scenario_give_its_cost_bit_for_bit() {
    for path in [
        "scenarios/guarded-cell.cell",
        "scenarios/table-two-operators.cell",
    ] {
        let base = load(path, 0.1);
        let s = base.start();
        let plain = Evaluator::new(&base, false).unwrap().evaluate(&s).unwrap();
        for how in [
            ConditionObjective::Mean,
            ConditionObjective::Worst,
            ConditionObjective::Cvar(0.3),
        ] {
            let mut with = base.clone();
            with.objective.conditions = how;
            with.conditions = vec![
                copy(&base, "a", 1.0),
                copy(&base, "b", 2.0),
                copy(&base, "c", 0.7),
            ];
            let e = Evaluator::new(&with, false).unwrap().evaluate(&s).unwrap();
            assert_eq!(e.j.to_bits(), plain.j.to_bits(), "{path} {how:?}");
            assert_eq!(e.conditions.len(), 3);
            for c in &e.conditions {
                assert_eq!(c.j.to_bits(), plain.j.to_bits(), "{path} {}", c.name);
                assert_eq!(c.safety, plain.safety);
            }
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
            assert!(
                close(e.so, plain.so) && close(e.uo, plain.uo),
                "{path} {how:?}"
            );
            let total: f64 = e.conditions.iter().map(|c| c.share).sum();
            assert!((total - 1.0).abs() < 1e-12);
        }
        // One condition of weight 1 is the plain scenario.
        let mut one = base.clone();
        one.conditions = vec![copy(&base, "only", 1.0)];
        let e = Evaluator::new(&one, false).unwrap().evaluate(&s).unwrap();
        assert_eq!(e.j.to_bits(), plain.j.to_bits());
        assert_eq!(e.so.to_bits(), plain.so.to_bits());
        assert_eq!(e.uo.to_bits(), plain.uo.to_bits());
        assert_eq!(e.coverage, plain.coverage);
    }
}

/// Two conditions that differ: the table's two operators, one at a time.
/// The mean lies between them by their weights, the worst case is the
/// costlier, and each condition is its own scenario.
#[test]
fn conditions_that_differ_combine_as_documented() {
    let base = load("scenarios/table-two-operators.cell", 0.1);
    assert_eq!(base.occupancy.len(), 2, "the table's two operators");
    let s = base.start();
    let mut with = base.clone();
    with.conditions = (0..2)
        .map(|k| Condition {
            name: base.occupancy[k].name.clone(),
            weight: [3.0, 1.0][k],
            occupancy: vec![base.occupancy[k].clone()],
            robots: base.robots.clone(),
            span: None,
        })
        .collect();
    let alone: Vec<f64> = (0..2)
        .map(|c| {
            let plain = with.condition(c).unwrap();
            Evaluator::new(&plain, false)
                .unwrap()
                .evaluate(&s)
                .unwrap()
                .j
        })
        .collect();
    assert_ne!(alone[0], alone[1]);
    let evaluate = |how| {
        let mut w = with.clone();
        w.objective.conditions = how;
        Evaluator::new(&w, false).unwrap().evaluate(&s).unwrap()
    };
    let mean = evaluate(ConditionObjective::Mean);
    for (c, j) in mean.conditions.iter().zip(&alone) {
        assert_eq!(
            c.j.to_bits(),
            j.to_bits(),
            "{}: the condition is its own scenario",
            c.name
        );
    }
    let expected = 0.75 * alone[0] + 0.25 * alone[1];
    assert!(
        (mean.j - expected).abs() <= 1e-12 * expected,
        "{} vs {expected}",
        mean.j
    );
    let worst = evaluate(ConditionObjective::Worst);
    assert_eq!(worst.j.to_bits(), alone[0].max(alone[1]).to_bits());
    let binding = worst.conditions.iter().find(|c| c.share == 1.0).unwrap();
    assert_eq!(binding.j, worst.j);
    // CVaR at 1 is the mean; at a level below the costlier's weight share
    // it is the worst case.
    let all = evaluate(ConditionObjective::Cvar(1.0));
    assert!((all.j - mean.j).abs() <= 1e-12 * mean.j);
    let tail = evaluate(ConditionObjective::Cvar(0.2));
    assert_eq!(tail.j.to_bits(), worst.j.to_bits());
}

#[test]
fn shares_sum_to_one_and_follow_the_objective() {
    let costs = [3.0, 5.0, 1.0, 5.0];
    let weights = [1.0, 1.0, 2.0, 4.0];
    let mean = condition_shares(&costs, &weights, ConditionObjective::Mean);
    assert_eq!(mean, vec![0.125, 0.125, 0.25, 0.5]);
    // The worst case: the first of the costliest.
    let worst = condition_shares(&costs, &weights, ConditionObjective::Worst);
    assert_eq!(worst, vec![0.0, 1.0, 0.0, 0.0]);
    // CVaR at 0.5: the costliest half of the weight, 1/8 of condition 1
    // and 3/8 of condition 3 (ties in order), rescaled.
    let half = condition_shares(&costs, &weights, ConditionObjective::Cvar(0.5));
    assert_eq!(half, vec![0.0, 0.25, 0.0, 0.75]);
    for alpha in [1e-9, 0.1, 0.37, 0.625, 0.9, 1.0] {
        let shares = condition_shares(&costs, &weights, ConditionObjective::Cvar(alpha));
        let total: f64 = shares.iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "{alpha}: {total}");
        assert!(shares.iter().all(|s| (0.0..=1.0).contains(s)));
        // A CVaR lies between the mean and the worst case.
        let value: f64 = shares.iter().zip(&costs).map(|(s, c)| s * c).sum();
        // The mean is 3.75 here, the worst case 5.
        assert!(
            (3.75 - 1e-12..=5.0 + 1e-12).contains(&value),
            "{alpha}: {value}"
        );
    }
}

const STATIONS: &str = "scenarios/two-stations.cell";

/// The shipped example: each shift alone puts the camera at one end of its
/// rail, which leaves the other shift's station shadowed; the worst case
/// over both puts it in the middle, where both stations are covered.
#[test]
fn the_two_stations_need_one_placement_for_both() {
    let scenario = load(STATIONS, 0.1);
    assert_eq!(scenario.conditions.len(), 2);
    assert_eq!(scenario.objective.conditions, ConditionObjective::Worst);
    let (morning, afternoon) = (&scenario.conditions[0], &scenario.conditions[1]);
    assert_eq!((morning.weight, afternoon.weight), (3.0, 1.0));
    assert_eq!(morning.occupancy.len(), 1);
    assert_eq!(morning.occupancy[0].name, "left");
    assert_eq!(afternoon.occupancy[0].name, "right");
    let evaluator = Evaluator::new(&scenario, false).unwrap();
    let at = |x: f64| evaluator.evaluate(&[x]).unwrap();
    let (left_end, middle, right_end) = (at(0.2), at(1.5), at(2.8));
    let j = |e: &cellc::prob::Evaluation, c: usize| e.conditions[c].j;
    // At either end one shift is served and the other is not.
    assert!(j(&right_end, 0) < j(&right_end, 1) / 10.0);
    assert!(j(&left_end, 1) < j(&left_end, 0) / 10.0);
    // In the middle both are, far better than at the wrong end.
    assert!(j(&middle, 0) < j(&left_end, 0) / 10.0);
    assert!(j(&middle, 1) < j(&right_end, 1) / 10.0);
    assert!(middle.j < left_end.j.min(right_end.j) / 10.0);
    // The search finds the middle.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(["solve", STATIONS, "--cell-size", "10cm", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let result: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let x = result["s_star"]["x_cam"].as_f64().unwrap();
    assert!((1.2..=1.8).contains(&x), "s* = {x} m");
    let each = result["parts"]["conditions"]["each"].as_array().unwrap();
    assert_eq!(each.len(), 2);
    assert_eq!(result["parts"]["conditions"]["objective"], "worst");
    // `cellc check` summarises them.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(["check", STATIONS])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("2 operating conditions, J is the worst of them"),
        "{text}"
    );
    assert!(
        text.contains("`morning`: 75.0 % of the time, operators left"),
        "{text}"
    );
}

/// The language: what a condition may say, and the diagnostics of what it
/// may not.
#[test]
fn conditions_in_the_language_and_their_diagnostics() {
    let base = std::fs::read_to_string(STATIONS).unwrap();
    let start = base.find("condition morning").unwrap();
    let head = &base[..start];
    let check = |tail: &str| check_source("t.cell", &format!("{head}{tail}"));
    // Without `operators` every source is present; the weight defaults to 1.
    let s = check("condition all {\n}\nobjective {\n    conditions cvar 0.25\n}\n")
        .into_scenario()
        .unwrap();
    assert_eq!(s.conditions[0].weight, 1.0);
    assert_eq!(s.conditions[0].occupancy.len(), 2);
    assert_eq!(s.objective.conditions, ConditionObjective::Cvar(0.25));
    let s = check("condition empty {\n    operators none\n}\n")
        .into_scenario()
        .unwrap();
    assert!(s.conditions[0].occupancy.is_empty());
    assert_eq!(s.objective.conditions, ConditionObjective::Mean);
    // `conditions` without any condition is a warning, not silence.
    let checked = check_source(
        "t.cell",
        &format!("{head}objective {{\n    conditions worst\n}}\n"),
    );
    assert!(
        checked
            .diagnostics
            .iter()
            .any(|d| d.code == "cell::check::not_applicable"
                && d.message.contains("declares none")),
        "{:#?}",
        checked.diagnostics
    );
    assert!(checked.into_scenario().is_ok());
    for (tail, code, says) in [
        (
            "condition a {\n    operators lefty\n}\n",
            "cell::check::unknown_name",
            "did you mean `left`?",
        ),
        (
            "condition a {\n    weight -1\n}\n",
            "cell::check::non_positive",
            "",
        ),
        (
            "condition a {\n    weight 1\n    weight 2\n}\n",
            "cell::check::duplicate_field",
            "",
        ),
        (
            "condition a {\n}\ncondition a {\n}\n",
            "cell::check::duplicate_name",
            "",
        ),
        (
            "objective {\n    conditions cvar\n}\n",
            "cell::check::missing_field",
            "conditions cvar 0.25",
        ),
        (
            "objective {\n    conditions cvar 0\n}\n",
            "cell::check::non_positive",
            "",
        ),
        (
            "objective {\n    conditions mean 0.5\n}\n",
            "cell::check::not_applicable",
            "",
        ),
        (
            "condition a {\n    colour blue\n}\n",
            "cell::syntax::unexpected",
            "",
        ),
        (
            "condition a {\n    robot armm { sample halton 10 }\n}\n",
            "cell::check::unknown_name",
            "did you mean `arm`?",
        ),
        (
            "condition a {\n    robot arm { }\n}\n",
            "cell::check::missing_field",
            "sample halton 300",
        ),
        (
            "condition a {\n    robot arm { sample halton 10 }\n    robot arm { sample halton 20 }\n}\n",
            "cell::check::duplicate_field",
            "one `robot` block",
        ),
        (
            "condition a {\n    robot arm { sample halton 10; sample halton 20 }\n}\n",
            "cell::check::duplicate_field",
            "",
        ),
        (
            "condition a {\n    robot arm { sample grid 3 x 3 }\n}\n",
            "cell::check::sample_mismatch",
            "",
        ),
        (
            "condition a {\n    robot arm { links { 1: capsule radius 3 cm } }\n}\n",
            "cell::syntax::unexpected",
            "`sample`, `task`",
        ),
        // A condition's robot motion is checked as the robot's own is.
        (
            "condition a {\n    robot arm { sample list { (-90 deg, 30 deg, 0 deg) } }\n}\n",
            "cell::check::zero_weight",
            "sample at least 2 configurations",
        ),
    ] {
        let checked = check(tail);
        let found = checked
            .diagnostics
            .iter()
            .find(|d| d.code == code)
            .unwrap_or_else(|| panic!("{tail}: no {code} in {:#?}", checked.diagnostics));
        assert!(
            found.help.as_deref().unwrap_or("").contains(says),
            "{tail}: {:?}",
            found.help
        );
        if code == "cell::check::zero_weight" {
            assert!(
                found.message.ends_with("(in the condition `a`)"),
                "{}",
                found.message
            );
        }
    }
}

#[test]
fn a_condition_changes_what_a_robot_does_and_nothing_else() {
    let base = std::fs::read_to_string(STATIONS).unwrap();
    let start = base.find("condition morning").unwrap();
    let head = &base[..start];
    let scenario = |tail: &str| {
        check_source("t.cell", &format!("{head}{tail}"))
            .into_scenario()
            .unwrap_or_else(|e| panic!("{tail}: {e:#?}"))
            .with_cell_size(0.1)
    };
    let evaluate = |s: &Scenario| {
        Evaluator::new(s, false)
            .unwrap()
            .evaluate(&s.start())
            .unwrap()
    };
    // The robot's own sampling given again: the same J, bit for bit.
    let plain = evaluate(&scenario(
        "condition a {\n    operators left\n}\ncondition b {\n    operators right\n}\n",
    ));
    let same = evaluate(&scenario(
        "condition a {\n    operators left\n}\ncondition b {\n    operators right\n    robot arm { sample halton 600 }\n}\n",
    ));
    assert_eq!(plain.j.to_bits(), same.j.to_bits());
    // Another sampling in one condition: that condition's robot, priors
    // and J change; the other condition's do not.
    let other = scenario(
        "condition a {\n    operators left\n}\ncondition b {\n    operators right\n    robot arm { sample grid 4 x 2 x 2 }\n}\n",
    );
    assert_eq!(
        other.conditions[1].robots[0].sampling,
        cellc::ir::Sampling::Grid {
            counts: vec![4, 2, 2]
        }
    );
    assert_eq!(
        other.conditions[0].robots[0].sampling,
        other.robots[0].sampling
    );
    let moved = evaluate(&other);
    assert_eq!(
        moved.conditions[0].j.to_bits(),
        plain.conditions[0].j.to_bits()
    );
    assert_ne!(
        moved.conditions[1].j.to_bits(),
        plain.conditions[1].j.to_bits()
    );
}

/// `cellc solve` with conditions: the price of robustness, each condition
/// fitted alone, in the JSON result and the table.
#[test]
fn the_solve_shows_the_price_of_robustness() {
    let run = |extra: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
            .args(["solve", STATIONS, "--cell-size", "10cm"])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let dir = std::env::temp_dir().join(format!("cellc-price-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let result = dir.join("result.json");
    let json: serde_json::Value =
        serde_json::from_str(&run(&["--json", "--out", result.to_str().unwrap()])).unwrap();
    let price = &json["price_of_robustness"];
    assert_eq!(price["complete"], true);
    assert_eq!(price["objective"], "worst");
    let rows = price["placements"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    let x = |r: &serde_json::Value| r["at"][0]["value"].as_f64().unwrap();
    let jc = |r: &serde_json::Value, c: usize| r["j_conditions"][c].as_f64().unwrap();
    let robust = &rows[0];
    assert!(robust["fitted_to"].is_null());
    assert_eq!(robust["j"].as_f64(), json["J_star"].as_f64());
    assert_eq!(x(robust), json["s_star"]["x_cam"].as_f64().unwrap());
    // Each condition alone goes to an end of the rail; the robust
    // placement is in the middle.
    assert_eq!(rows[1]["fitted_to"], "morning");
    assert_eq!(rows[2]["fitted_to"], "afternoon");
    assert!((1.2..=1.8).contains(&x(robust)), "{}", x(robust));
    assert!(x(&rows[1]) > 2.5 && x(&rows[2]) < 0.5);
    for (c, own) in [(0, &rows[1]), (1, &rows[2])] {
        // A condition's own optimum is better for it than the robust s*,
        // and worse for the other condition.
        assert!(jc(own, c) < jc(robust, c));
        assert!(jc(own, 1 - c) > jc(robust, 1 - c));
        // The robust s* is the best of the three under the objective.
        assert!(robust["j"].as_f64().unwrap() < own["j"].as_f64().unwrap());
    }
    let table = run(&[]);
    assert!(table.contains("price of robustness"), "{table}");
    assert!(table.contains("fitted to afternoon"), "{table}");
    // The report shows the conditions and the price from the result.
    let page = dir.join("report.html");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(["report", STATIONS, "--cell-size", "10cm", "--result"])
        .arg(&result)
        .arg("--out")
        .arg(&page)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<table id=\"conditions\">"));
    assert!(html.contains("<table id=\"price\">"));
    assert!(html.contains("fitted to afternoon") && html.contains("(binds)"));
    std::fs::remove_dir_all(&dir).ok();
    // `--no-price` skips the extra searches.
    let json: serde_json::Value = serde_json::from_str(&run(&["--json", "--no-price"])).unwrap();
    assert!(json.get("price_of_robustness").is_none());
}
