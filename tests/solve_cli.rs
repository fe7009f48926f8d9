//! Tests of `cellc solve` (the binary, on the paper's example A at a coarse
//! resolution): the JSON result, checkpoint and resume, infeasible starts.

use std::process::Command;

use serde_json::Value;

const SCENARIO: &str = "scenarios/paper/a-depth.cell";
const COARSE: [&str; 4] = ["--cell-size", "15cm", "--image-size", "32x24"];

fn cellc(args: &[&str]) -> (i32, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the cellc binary runs");
    (
        output.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn solve_json(extra: &[&str]) -> Value {
    let mut args = vec!["solve", SCENARIO, "--json"];
    args.extend_from_slice(&COARSE);
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = cellc(&args);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(&stdout).expect("one JSON object")
}

#[test]
fn json_result_has_the_documented_fields() {
    let result = solve_json(&[]);
    let s = result["s_star"]["s_d"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&s));
    let j = result["J_star"].as_f64().unwrap();
    assert_eq!(result["parts"]["J"].as_f64().unwrap(), j);
    assert_eq!(result["stop_reason"], "mesh_below_tolerance");
    assert_eq!(result["infeasible_evaluations"], 0);
    let history = result["history"].as_array().unwrap();
    assert_eq!(history.len() as u64, result["iterations"].as_u64().unwrap());
    let last = history.last().unwrap();
    assert_eq!(last["evaluations"], result["evaluations"]);
    assert!(last["mesh_size"].as_f64().unwrap() < 0.01);
    // best_J never increases and ends at J*.
    let best: Vec<f64> = history
        .iter()
        .map(|h| h["best_J"].as_f64().unwrap())
        .collect();
    assert!(best.windows(2).all(|w| w[1] <= w[0]));
    assert_eq!(*best.last().unwrap(), j);
    let parameter = &result["problem"]["parameters"][0];
    assert_eq!(
        (
            parameter["name"].as_str(),
            parameter["lower"].as_f64(),
            parameter["upper"].as_f64()
        ),
        (Some("s_d"), Some(0.0), Some(1.0))
    );
    assert!(result["problem"]["A"].is_array() && result["problem"]["b"].is_array());
}

#[test]
fn resume_continues_to_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = dir.path().join("a.ckpt");
    let checkpoint = checkpoint.to_str().unwrap();
    // A run cut short by its budget leaves a checkpoint; resuming it with
    // the default budget must end where an uninterrupted run ends.
    let mut args = vec![
        "solve",
        SCENARIO,
        "--json",
        "--max-evaluations",
        "5",
        "--checkpoint",
        checkpoint,
    ];
    args.extend_from_slice(&COARSE);
    let (code, stdout, stderr) = cellc(&args);
    assert_eq!(code, 0, "{stderr}");
    let partial: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(partial["stop_reason"], "evaluation_budget");
    let resumed = solve_json(&["--resume", checkpoint]);
    let whole = solve_json(&[]);
    for key in ["s_star", "J_star", "iterations", "evaluations", "history"] {
        assert_eq!(resumed[key], whole[key], "{key}");
    }
}

#[test]
fn infeasible_start_is_refused_unless_projected() {
    let mut args = vec!["solve", SCENARIO, "--at", "s_d=1.5"];
    args.extend_from_slice(&COARSE);
    let (code, _, stderr) = cellc(&args);
    // A start outside the bounds typed on the command line is a usage error
    // (status 2), reported as the file's would be, in the bounds' unit.
    assert_eq!(code, 2);
    assert!(
        stderr.contains("cell::check::start_out_of_bounds")
            && stderr.contains("0.5 above the upper bound")
            && stderr.contains("--project-start"),
        "{stderr}"
    );
    let (code, stdout, stderr) = cellc(
        &[
            &[
                "solve",
                SCENARIO,
                "--json",
                "--at",
                "s_d=1.5",
                "--project-start",
            ][..],
            &COARSE[..],
        ]
        .concat(),
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("⚠") && stderr.contains("start_out_of_bounds"),
        "{stderr}"
    );
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["warnings"].as_array().unwrap().len(), 1);
    assert_eq!(result["problem"]["parameters"][0]["start"], 1.5);
    assert_eq!(result["starts"][0]["start"]["s_d"], 1.0);
}

#[test]
fn bad_options_are_errors() {
    let mut args = vec!["solve", SCENARIO, "--tolerance", "0"];
    args.extend_from_slice(&COARSE);
    let (code, _, stderr) = cellc(&args);
    assert_eq!(code, 2);
    assert!(stderr.contains("--tolerance 0"), "{stderr}");
    let (code, _, stderr) = cellc(&["solve", "no/such/file.cell"]);
    assert_eq!(code, 1, "{stderr}");
}
