//! Stage 4 command tests: the JSON-lines stream of `cellc eval --stdin`
//! (bad lines get an error object and the stream goes on), the parsing of
//! placements, and the `--out` exports read back.

mod prob_common;

use cellc::cli::eval::{evaluation_json, parse_placement, run_stream, write_exports};
use cellc::ir::{Objective, SensorKind};
use cellc::prob::Evaluator;
use prob_common::*;
use serde_json::Value;
use std::sync::Arc;

const DIMS: [usize; 3] = [3, 2, 2];

fn evaluator() -> Evaluator {
    let mut rng = SplitMix(42);
    let n_cells = DIMS.iter().product();
    let kinds = [SensorKind::Depth, SensorKind::Presence];
    let incidences = (0..2)
        .map(|_| {
            (0..2)
                .map(|_| random_incidence(&mut rng, n_cells, 2, 2, 5))
                .collect()
        })
        .collect();
    let lowering = Arc::new(FakeLowering::new(
        random_priors(&mut rng, n_cells),
        incidences,
    ));
    let mut scenario = scenario(DIMS, &kinds, 2, Objective::default());
    // One parameter with a display unit, to check the conversions.
    scenario.params[1].dimension = cellc::ir::Dimension::Length;
    scenario.params[1].display_unit = "cm".into();
    scenario.params[1].upper = 0.01;
    Evaluator::with_lowering(&scenario, lowering, false).unwrap()
}

#[test]
fn stream_answers_every_line_and_survives_bad_ones() {
    let evaluator = evaluator();
    let input = concat!(
        "{\"s\": {\"p0\": 1}}\n",
        "not json\n",
        "\n",
        "{\"s\": [0, 1]}\n",
        "{\"s\": {\"p9\": 1}}\n",
        "{\"s\": {\"p0\": 7}}\n",
        "{\"s\": {\"p1\": \"0.01m\"}}\n",
    );
    let mut output = Vec::new();
    let run = serde_json::json!({ "scenario": "test" });
    run_stream(&evaluator, &[0.0, 0.0], &run, input.as_bytes(), &mut output).unwrap();
    let lines: Vec<Value> = String::from_utf8(output)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6, "one reply per non-blank line");
    assert!(
        lines.iter().all(|l| l["run"] == run),
        "every reply names its run"
    );
    assert!(lines[0]["J"].as_f64().unwrap() >= 0.0);
    assert_eq!(lines[0]["s"]["p0"], 1.0);
    assert_eq!(lines[0]["model"]["name"], "consistent");
    assert!(lines[0]["model"].get("aggregate").is_none());
    for field in ["so", "uo", "penalty", "coverage", "sensors"] {
        assert!(!lines[0][field].is_null(), "{field}");
    }
    assert_eq!(lines[1]["line"], 2);
    assert!(lines[1]["error"].as_str().unwrap().contains("not JSON"));
    // p1 = 1 cm: display-unit numbers and strings with units agree.
    assert_eq!(lines[2]["s"]["p1"], 1.0);
    assert_eq!(lines[2]["J"], lines[5]["J"]);
    assert!(
        lines[3]["error"]
            .as_str()
            .unwrap()
            .contains("no parameter `p9`")
    );
    assert!(
        lines[4]["error"].as_str().unwrap().contains("p0 <= 1"),
        "{}",
        lines[4]
    );
    assert_eq!(lines[4]["detail"]["error"], "infeasible");
}

#[test]
fn placements_start_from_the_base_point() {
    let evaluator = evaluator();
    let scenario = evaluator.scenario();
    assert_eq!(
        parse_placement(scenario, &[1.0, 0.0], "{\"s\": {\"p1\": 0.5}}").unwrap(),
        vec![1.0, 0.005]
    );
    assert!(
        parse_placement(scenario, &[0.0, 0.0], "{\"s\": [1]}")
            .unwrap_err()
            .contains("2 parameters")
    );
    assert!(parse_placement(scenario, &[0.0, 0.0], "{\"t\": 1}").is_err());
    assert!(parse_placement(scenario, &[0.0, 0.0], "{\"s\": {\"p1\": \"3deg\"}}").is_err());
    let evaluation = evaluator.evaluate(&[1.0, 0.01]).unwrap();
    let json = evaluation_json(scenario, &evaluation);
    assert_eq!(json["s"]["p1"], 1.0);
    assert_eq!(json["J"].as_f64().unwrap(), evaluation.j);
}

#[test]
fn exports_read_back() {
    let evaluator = evaluator();
    let (_, fields) = evaluator.evaluate_with_fields(&[0.0, 0.0]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    write_exports(dir.path(), &evaluator, &fields).unwrap();
    let bytes = std::fs::read(dir.path().join("p_so.npy")).unwrap();
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(npy.shape(), &[12]);
    let values: Vec<f64> = npy.into_vec().unwrap();
    assert_eq!(values, fields.p_so);
    let vtk = std::fs::read(dir.path().join("fields.vtk")).unwrap();
    let text = String::from_utf8_lossy(&vtk);
    assert!(dir.path().join("grid.json").exists());
    for name in ["p_ga", "p_vda", "p_so", "p_uo", "p_obstacle", "p_robot"] {
        assert!(text.contains(&format!("SCALARS {name} double 1")));
        assert!(dir.path().join(format!("{name}.npy")).exists());
    }
}

/// Runs the built binary on the paper's example A at a coarse resolution.
fn cellc_eval(extra: &[&str], stdin: &str) -> std::process::Output {
    use std::io::Write;
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper/a-depth.cell");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(["eval", file, "--cell-size", "15cm", "--image-size", "32x24"])
        .args(extra)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

#[test]
fn the_binary_evaluates_the_paper_example() {
    let out = cellc_eval(&["--json", "--at", "s_d=0.25"], "");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["s"]["s_d"], 0.25);
    assert_eq!(json["model"]["name"], "consistent");
    // The paper's model on request, named as such.
    let paper = cellc_eval(&["--json", "--at", "s_d=0.25", "--model", "paper-mean"], "");
    let paper: Value = serde_json::from_slice(&paper.stdout).unwrap();
    assert_eq!(paper["model"]["name"], "paper");
    assert_eq!(paper["model"]["aggregate"], "mean");
    assert_ne!(paper["J"], json["J"]);
    let j = json["J"].as_f64().unwrap();
    let parts = ["so", "uo", "penalty"].map(|k| json[k].as_f64().unwrap());
    assert!(j > 0.0 && (j - parts.iter().sum::<f64>()).abs() <= 1e-15 * j);

    let out = cellc_eval(
        &["--stdin"],
        "{\"s\": {\"s_d\": 0.25}}\n{\"s\": {\"s_d\": 3}}\n{\"s\": [0.5]}\n",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(
        lines[0]["J"].as_f64().unwrap(),
        j,
        "the stream and --at agree"
    );
    assert!(lines[1]["error"].as_str().unwrap().contains("s_d <= 1"));
    assert!(lines[2]["J"].as_f64().unwrap() > 0.0);

    assert!(
        lines[1]["error"].as_str().unwrap().contains("(by 2)"),
        "amounts in the parameter's unit: {}",
        lines[1]
    );

    // A placement outside the bounds is the file's start_out_of_bounds,
    // pointing at the value typed, and a usage error (status 2).
    let out = cellc_eval(&["--at", "s_d=2"], "");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("cell::check::start_out_of_bounds")
            && stderr.contains("<command line>")
            && stderr.contains("1 above the upper bound"),
        "{stderr}"
    );
}

/// The paper's union aggregation saturates when many rays cross every cell
/// (a 640 x 480 image over 15 cm cells): `cellc eval` warns, with the
/// code, the `model paper` line and the consistent model as the fix; at 32
/// x 24 it does not, nor does the consistent model ever.
#[test]
fn the_paper_model_warns_where_it_saturates() {
    let literal = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper/literal/a-depth.cell"
    );
    let run = |file: &str, image: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
            .args(["eval", file, "--cell-size", "15cm", "--image-size", image])
            .args(["--at", "s_d=0.25"])
            .env("NO_COLOR", "1")
            .output()
            .unwrap()
    };
    let dense = run(literal, "640x480");
    assert!(dense.status.success());
    // The report wraps lines; compare with single spaces.
    let stderr: String = String::from_utf8_lossy(&dense.stderr)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        stderr.contains("cell::eval::paper_model_saturates")
            && stderr.contains("91 │ model paper")
            && stderr.contains("use the consistent model"),
        "{stderr}"
    );
    let sparse = run(literal, "32x24");
    assert!(!String::from_utf8_lossy(&sparse.stderr).contains("saturates"));
    let consistent = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper/a-depth.cell");
    let out = run(consistent, "640x480");
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("saturates"));
}
