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

/// Runs `cellc solve` on `file` with `extra`, from the manifest directory.
fn solve_file(file: &str, extra: &[&str]) -> (i32, String, String) {
    let mut args = vec!["solve", file];
    args.extend_from_slice(extra);
    cellc(&args)
}

#[test]
fn resume_refuses_a_checkpoint_of_another_model_and_says_what_differs() {
    const CUBE: &str = "tests/data/cli/cube.cell";
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = dir.path().join("cube.ckpt");
    let checkpoint = checkpoint.to_str().unwrap();
    let (code, _, stderr) = solve_file(
        CUBE,
        &["--max-evaluations", "5", "--checkpoint", checkpoint],
    );
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(format!("{}/{CUBE}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    // A copy of the scenario with one change, in the temporary directory.
    let edited = |name: &str, from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        let path = dir.path().join(name);
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        path.display().to_string()
    };
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        (
            CUBE.into(),
            vec!["--cell-size", "10cm"],
            "the cell size changed (0.15 m in the checkpoint, 0.1 m now)",
        ),
        (
            CUBE.into(),
            vec!["--image-size", "16x12"],
            "the image size changed (cam 32x24, top 32x24 in the checkpoint, cam 16x12, top 16x12 now)",
        ),
        (
            CUBE.into(),
            vec!["--at", "h=90cm"],
            "the start changed (s = 0.25, h = 1 m in the checkpoint, s = 0.25, h = 0.9 m now)",
        ),
        (
            edited(
                "k.cell",
                "evaluations 40",
                "evaluations 40\n}\nobjective {\n    k 14",
            ),
            vec![],
            "the objective changed",
        ),
        (
            edited("peak.cell", "peak 0.01", "peak 0.02"),
            vec![],
            "the occupancy priors changed",
        ),
        (
            edited(
                "wall.cell",
                "occupancy person",
                "wall w { box from (0 cm, 0 cm, 0 cm) to (20 cm, 20 cm, 20 cm) }\noccupancy person",
            ),
            vec![],
            "the work cell and obstacles changed",
        ),
        (
            edited("arm.cell", "translate x 45 cm", "translate x 50 cm"),
            vec![],
            "the robots changed",
        ),
        (
            edited("fov.cell", "fov 57 deg", "fov 50 deg"),
            vec![],
            "the sensors changed",
        ),
        (
            edited("bounds.cell", "h in 50 cm", "h in 60 cm"),
            vec![],
            "the parameters and constraints changed",
        ),
        (
            CUBE.into(),
            vec!["--seed", "1", "--starts", "2"],
            "the search options",
        ),
    ];
    for (file, extra, expected) in cases {
        let mut args = vec!["--resume", checkpoint];
        args.extend(extra.iter().copied());
        let (code, stdout, stderr) = solve_file(&file, &args);
        assert_eq!(code, 1, "{file} {extra:?}: {stderr}");
        assert!(
            stdout.is_empty(),
            "no result printed from a refused checkpoint"
        );
        assert!(
            !stderr.contains("computing the priors"),
            "refused before anything costly: {stderr}"
        );
        assert!(
            stderr.contains(expected) && stderr.matches("changed").count() <= 1,
            "{file} {extra:?}: {stderr}"
        );
    }
    // The same model written otherwise (lengths in other units, another
    // file name) resumes.
    let same = edited("same.cell", "start 100 cm", "start 1000 mm");
    let (code, _, stderr) = solve_file(&same, &["--resume", checkpoint]);
    assert_eq!(code, 0, "{stderr}");
}

#[test]
fn progress_is_written_as_plain_lines_when_stderr_is_not_a_terminal() {
    // Here stderr is a pipe: a long solve used to print nothing at all.
    let (code, _, stderr) = solve_file("tests/data/cli/cube.cell", &[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("cube: computing the priors of 1,331 cells of 15 cm"),
        "{stderr}"
    );
    assert!(stderr.contains("cube: priors ready in "), "{stderr}");
    let iteration = stderr
        .lines()
        .find(|l| l.starts_with("iteration 1, evaluations "))
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!(
        iteration.contains("best J ") && iteration.ends_with(" s"),
        "{iteration}"
    );
    assert!(stderr.contains("search finished at iteration "), "{stderr}");
    // A modest rate: the cube's search is far shorter than the interval
    // between plain lines, so only the first lines and the last show.
    assert!(stderr.lines().count() <= 6, "{stderr}");
    let dir = tempfile::tempdir().unwrap();
    let (code, _, stderr) = cellc(&[
        "sweep",
        "tests/data/cli/cube.cell",
        "--param",
        "s",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("cube: 21 of 21 points, "), "{stderr}");
}

#[test]
fn the_global_phase_and_coarse_to_fine_are_in_the_result() {
    const CUBE: &str = "tests/data/cli/cube.cell";
    // Two free parameters on a small grid: the global phase is on by
    // default (its sample a fifth of the file's budget of 40), coarse-to-fine
    // is not.
    let (code, stdout, stderr) = solve_file(CUBE, &["--json"]);
    assert_eq!(code, 0, "{stderr}");
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["search"]["samples"], 8);
    assert!(result["search"]["coarse"].is_null());
    assert_eq!(
        result["search"]["level_evaluations"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    assert!(result["history"][0]["step"] == "sample");
    // Coarse-to-fine asked for: both resolutions, and the value from the fine one.
    let (code, stdout, stderr) = solve_file(
        CUBE,
        &["--json", "--coarse", "on", "--coarse-image", "16x12"],
    );
    assert_eq!(code, 0, "{stderr}");
    let result: Value = serde_json::from_str(&stdout).unwrap();
    let search = &result["search"];
    assert_eq!(search["coarse"]["cell_m"], 0.3);
    assert_eq!(
        search["coarse"]["images"]["cam"],
        serde_json::json!([16, 12])
    );
    assert_eq!(search["final"]["cell_m"], 0.15);
    assert_eq!(search["best_level"], 1);
    let levels = search["level_evaluations"].as_array().unwrap();
    assert_eq!(levels.len(), 2);
    assert!(levels[0].as_u64().unwrap() > 0 && levels[1].as_u64().unwrap() > 0);
    assert_eq!(
        levels[0].as_u64().unwrap() + levels[1].as_u64().unwrap(),
        result["evaluations"].as_u64().unwrap()
    );
    assert_eq!(search["switch_mesh"], 0.04);
    let switched = search["switched_at_iteration"].as_u64().unwrap() as usize;
    let history = result["history"].as_array().unwrap();
    assert!(
        history
            .iter()
            .all(|h| (h["level"] == 1) == (h["iteration"].as_u64().unwrap() as usize >= switched))
    );
    // The table says it too.
    let (code, stdout, _) = solve_file(CUBE, &["--coarse", "on"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("coarse      30 cm, cam 8x8"), "{stdout}");
    assert!(stdout.contains("global      8 sample points"), "{stdout}");
    // Off is the plain local search.
    let (code, stdout, _) = solve_file(CUBE, &["--json", "--global", "off"]);
    assert_eq!(code, 0);
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["search"]["samples"], 0);
    assert_eq!(result["starts"].as_array().unwrap().len(), 1);
}

#[test]
fn the_files_search_settings_apply_and_the_command_line_overrides_them() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(format!(
        "{}/tests/data/cli/cube.cell",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    assert!(text.contains("evaluations 40"));
    let path = dir.path().join("settings.cell");
    std::fs::write(
        &path,
        text.replacen(
            "evaluations 40",
            "evaluations 40\n    samples 6\n    starts 2",
            1,
        ),
    )
    .unwrap();
    let file = path.display().to_string();
    let (code, stdout, stderr) = solve_file(&file, &["--json"]);
    assert_eq!(code, 0, "{stderr}");
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["search"]["samples"], 6);
    let screening = result["starts"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["level"] == 0)
        .count();
    assert!(screening <= 3, "two searches and one finalist: {screening}");
    let (code, stdout, _) = solve_file(&file, &["--json", "--samples", "9"]);
    assert_eq!(code, 0);
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["search"]["samples"], 9);
    // `global off` in the file, and a bad value.
    std::fs::write(
        &path,
        text.replacen("evaluations 40", "evaluations 40\n    global off", 1),
    )
    .unwrap();
    let (code, stdout, _) = solve_file(&file, &["--json"]);
    assert_eq!(code, 0);
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["search"]["samples"], 0);
    let (code, stdout, _) = solve_file(&file, &["--json", "--global", "on"]);
    assert_eq!(code, 0);
    let result: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["search"]["samples"], 8);
    std::fs::write(
        &path,
        text.replacen("evaluations 40", "evaluations 40\n    starts 0", 1),
    )
    .unwrap();
    let (code, stdout, stderr) = cellc(&["check", &file]);
    assert_ne!(code, 0);
    let shown = stdout + &stderr;
    assert!(
        shown.contains("number of local searches must be at least 1"),
        "{shown}"
    );
}

#[test]
fn contradictory_search_settings_are_refused() {
    const CUBE: &str = "tests/data/cli/cube.cell";
    for (args, expected) in [
        (
            vec!["--global", "off", "--samples", "10"],
            "`global off` turns off",
        ),
        (
            vec!["--coarse", "off", "--coarse-cell", "30cm"],
            "--coarse off turns off",
        ),
        (
            vec!["--coarse", "on", "--model", "paper"],
            "needs the consistent model",
        ),
        (
            vec!["--global", "off", "--switch-mesh", "0.05"],
            "which are both off",
        ),
        (
            vec!["--switch-mesh", "0.001"],
            "must lie above the tolerance",
        ),
        (
            vec!["--coarse", "on", "--coarse-cell", "5cm"],
            "at least the scenario's",
        ),
        (
            vec!["--coarse", "on", "--coarse-image", "16by12"],
            "WIDTHxHEIGHT expected",
        ),
    ] {
        let mut all = args.clone();
        all.push("--max-evaluations");
        all.push("5");
        let (code, stdout, stderr) = solve_file(CUBE, &all);
        assert_ne!(code, 0, "{args:?}");
        assert!(stdout.is_empty(), "{args:?}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
