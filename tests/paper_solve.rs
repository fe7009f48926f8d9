//! Snapshot tests of `cellc solve` (the binary) on the four paper scenarios
//! at a coarse resolution, under the paper's model (`scenarios/paper/literal/`,
//! `paper_*`) and the consistent model (`scenarios/paper/`, `consistent_*`):
//! the model, s*, J* and its parts, iterations and evaluations, rounded to 4
//! significant digits so that the snapshots pin the search's path, not the
//! last bits of a float.

use serde_json::Value;
use std::process::Command;

fn solve_json(name: &str, coarse: &[&str]) -> Value {
    let file = format!("scenarios/paper/{name}.cell");
    let output = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["solve", &file, "--json"])
        .args(coarse)
        .output()
        .expect("the cellc binary runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("one JSON object")
}

/// `x` with 4 significant digits.
fn round4(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    format!("{x:.3e}")
}

/// The lines a snapshot holds.
fn summary(doc: &Value) -> String {
    let mut lines = vec![format!("model = {}", doc["model"])];
    if let Some(s) = doc["s_star"].as_object() {
        for (name, value) in s {
            lines.push(format!(
                "s*.{name} = {}",
                round4(value.as_f64().unwrap_or(f64::NAN))
            ));
        }
    }
    lines.push(format!(
        "J_star = {}",
        round4(doc["J_star"].as_f64().unwrap_or(f64::NAN))
    ));
    for key in ["so", "uo", "penalty"] {
        let v = doc["parts"][key].as_f64().unwrap_or(f64::NAN);
        lines.push(format!("{key} = {}", round4(v)));
    }
    for key in ["iterations", "evaluations", "infeasible_evaluations"] {
        lines.push(format!("{key} = {}", doc[key]));
    }
    lines.push(format!("stop_reason = {}", doc["stop_reason"]));
    lines.join("\n") + "\n"
}

const COARSE: [&str; 4] = ["--cell-size", "6cm", "--image-size", "160x120"];
/// Example C has six parameters and three sensors; 9 cm and 80 x 60 keep
/// its few hundred evaluations to seconds.
const COARSER: [&str; 4] = ["--cell-size", "9cm", "--image-size", "80x60"];

#[test]
fn paper_a_depth() {
    insta::assert_snapshot!(summary(&solve_json("literal/a-depth", &COARSE)));
}

#[test]
fn paper_a_presence() {
    insta::assert_snapshot!(summary(&solve_json("literal/a-presence", &COARSE)));
}

#[test]
fn paper_b_two_sensors() {
    insta::assert_snapshot!(summary(&solve_json("literal/b-two-sensors", &COARSE)));
}

#[test]
fn paper_c_three_sensors() {
    let doc = solve_json("literal/c-three-sensors", &COARSER);
    assert_eq!(doc["infeasible_evaluations"], 0);
    insta::assert_snapshot!(summary(&doc));
}

#[test]
fn consistent_a_depth() {
    insta::assert_snapshot!(summary(&solve_json("a-depth", &COARSE)));
}

#[test]
fn consistent_a_presence() {
    insta::assert_snapshot!(summary(&solve_json("a-presence", &COARSE)));
}

#[test]
fn consistent_b_two_sensors() {
    insta::assert_snapshot!(summary(&solve_json("b-two-sensors", &COARSE)));
}

#[test]
fn consistent_c_three_sensors() {
    let doc = solve_json("c-three-sensors", &COARSER);
    assert_eq!(doc["infeasible_evaluations"], 0);
    insta::assert_snapshot!(summary(&doc));
}
