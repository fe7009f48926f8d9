//! Command-line values that replace the file's (`--cell-size`,
//! `--image-size`, `--at`, `--max-evaluations`, `--tolerance`, sweep steps)
//! meet the file's checks: the same value written in the file and typed on
//! the command line gives the same diagnostic code, and the binary refuses
//! it before allocating anything, pointing at the value typed.

use cellc::check::{AtRole, Overrides, check_file_with, check_source};
use std::path::Path;
use std::process::Command;

const CUBE: &str = "tests/data/cli/cube.cell";

fn cellc(args: &[&str]) -> (i32, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .args(args)
        .output()
        .expect("the cellc binary runs");
    (
        output.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn cube_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(CUBE)).unwrap()
}

/// The error codes of a check, sorted.
fn error_codes(checked: &cellc::check::Checked) -> Vec<&'static str> {
    let mut codes: Vec<&str> = checked
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .map(|d| d.code)
        .collect();
    codes.sort_unstable();
    codes
}

#[test]
fn a_value_typed_on_the_command_line_meets_the_checks_of_the_same_value_in_the_file() {
    let text = cube_text();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(CUBE);
    // (the file's text replaced, the override that means the same, the code)
    let cases: Vec<(&str, &str, Overrides, &str)> = vec![
        (
            "cell 15 cm",
            "cell 1 mm",
            Overrides {
                cell_size: Some("1mm".into()),
                ..Overrides::default()
            },
            "cell::check::grid_too_large",
        ),
        (
            "cell 15 cm",
            "cell -1 cm",
            Overrides {
                cell_size: Some("-1cm".into()),
                ..Overrides::default()
            },
            "cell::check::non_positive",
        ),
        (
            "cell 15 cm",
            "cell 1e-400 m",
            Overrides {
                cell_size: Some("1e-400 m".into()),
                ..Overrides::default()
            },
            "cell::check::bad_number",
        ),
        (
            "cell 15 cm",
            "cell 15 deg",
            Overrides {
                cell_size: Some("15deg".into()),
                ..Overrides::default()
            },
            "cell::check::wrong_unit",
        ),
        (
            "image 32 x 24 px\n    fov 57",
            "image 20000 x 24 px\n    fov 57",
            Overrides {
                image_size: Some("20000x24".into()),
                ..Overrides::default()
            },
            "cell::check::bad_number",
        ),
        (
            "image 32 x 24 px\n    fov 57",
            "image 16000 x 12000 px\n    fov 57",
            Overrides {
                image_size: Some("16000x12000".into()),
                ..Overrides::default()
            },
            "cell::check::grid_too_large",
        ),
        (
            "evaluations 40",
            "evaluations 0",
            Overrides {
                max_evaluations: Some("0".into()),
                ..Overrides::default()
            },
            "cell::check::non_positive",
        ),
        (
            "evaluations 40",
            "evaluations 40\n    mesh tolerance 1",
            Overrides {
                tolerance: Some("1".into()),
                ..Overrides::default()
            },
            "cell::check::bad_number",
        ),
        (
            "param s in 0 .. 1 start 0.25",
            "param s in 0 .. 1 start 2",
            Overrides {
                at: vec!["s=2".into()],
                ..Overrides::default()
            },
            "cell::check::start_out_of_bounds",
        ),
        (
            "start 100 cm",
            "start 135 cm",
            Overrides {
                at: vec!["h=135cm".into()],
                at_role: AtRole::Start,
                ..Overrides::default()
            },
            "cell::check::start_violates_constraint",
        ),
        (
            "start 100 cm",
            "start 100 deg",
            Overrides {
                at: vec!["h=100deg".into()],
                ..Overrides::default()
            },
            "cell::check::wrong_unit",
        ),
    ];
    for (from, to, overrides, code) in cases {
        assert!(text.contains(from), "{from}");
        let in_file = check_source("edited.cell", &text.replacen(from, to, 1));
        let typed = check_file_with(&path, &overrides);
        assert_eq!(error_codes(&in_file), vec![code], "`{to}` in the file");
        assert_eq!(error_codes(&typed), vec![code], "{overrides:?}");
        // The typed value is the culprit: its diagnostic points into the
        // command line, the last source.
        let command_line = typed.sources.files.len() as u32 - 1;
        assert_eq!(
            typed.sources.files[command_line as usize].path,
            cellc::check::COMMAND_LINE
        );
        assert!(
            typed
                .diagnostics
                .iter()
                .any(|d| d.code == code && d.primary.span.file == command_line),
            "{overrides:?}: {:?}",
            typed.diagnostics
        );
    }
    // Good overrides apply to the IR.
    let good = check_file_with(
        &path,
        &Overrides {
            cell_size: Some("10 cm".into()),
            image_size: Some("16x12".into()),
            at: vec!["h=120cm".into()],
            max_evaluations: Some("7".into()),
            tolerance: Some("0.05".into()),
            ..Overrides::default()
        },
    );
    let scenario = good.scenario.expect("good overrides give a scenario");
    assert_eq!(scenario.workcell.cell_m, 0.1);
    assert!(
        scenario
            .sensors
            .iter()
            .all(|s| (s.width_px, s.height_px) == (16, 12))
    );
    assert!((scenario.params[1].start - 1.2).abs() < 1e-12);
    assert_eq!(scenario.solver.max_evaluations, 7);
    assert_eq!(scenario.solver.mesh_tolerance, 0.05);
    // The presence sensor's slices are a length of the world under the
    // consistent model: they do not follow the cell size.
    assert_eq!(scenario.sensors[1].slice_m, 0.02);
}

#[test]
fn a_grid_too_large_for_memory_is_refused_before_allocating() {
    // The case: 1 mm cells on a 1.5 m cube aborted with
    // "memory allocation of 27054036008 bytes failed" and status 134.
    for command in ["eval", "lower", "solve", "sweep"] {
        let mut args = vec![command, CUBE, "--cell-size", "1mm"];
        if command == "lower" {
            args.extend(["--out", "target/never-written"]);
        }
        if command == "sweep" {
            args.extend(["--param", "s", "--out", "target/never-written"]);
        }
        let (code, _, stderr) = cellc(&args);
        assert_eq!(code, 2, "{command}: {stderr}");
        assert!(!stderr.contains("memory allocation"), "{stderr}");
        assert!(
            stderr.contains("cell::check::grid_too_large")
                && stderr.contains("a cell of 6 mm or more fits"),
            "{command}: {stderr}"
        );
    }
    let (_, _, stderr) = cellc(&["eval", CUBE, "--cell-size", "1mm"]);
    insta::assert_snapshot!("cell_size_1mm", stderr);
    let (_, _, stderr) = cellc(&["eval", CUBE, "--image-size", "16000x12000"]);
    insta::assert_snapshot!("image_size_16000", stderr);
}

#[test]
fn negative_and_malformed_values_reach_the_checks() {
    // Not clap's "to pass '-1cm' as a value, use '-- -1cm'".
    let (code, _, stderr) = cellc(&["eval", CUBE, "--cell-size", "-1cm"]);
    assert_eq!(code, 2);
    assert!(!stderr.contains("-- -1cm"), "{stderr}");
    insta::assert_snapshot!("cell_size_negative", stderr);
    let (code, _, stderr) = cellc(&[
        "eval",
        CUBE,
        "--image-size",
        "160",
        "--at",
        "x=1",
        "--at",
        "s",
        "--at",
        "h=-3cm",
    ]);
    assert_eq!(code, 2);
    insta::assert_snapshot!("malformed_values", stderr);
}

#[test]
fn solve_budget_and_tolerance_agree_with_the_file() {
    let (code, _, stderr) = cellc(&[
        "solve",
        CUBE,
        "--max-evaluations",
        "0",
        "--tolerance",
        "1.5",
    ]);
    assert_eq!(code, 2);
    insta::assert_snapshot!("solve_budget_zero", stderr);
    // A budget of 1 is allowed, and honoured.
    let (code, stdout, stderr) = cellc(&["solve", CUBE, "--max-evaluations", "1", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let result: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(result["evaluations"], 1);
    assert_eq!(result["stop_reason"], "evaluation_budget");
}

#[test]
fn a_sweep_gets_the_evaluation_budget() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let (code, _, stderr) = cellc(&["sweep", CUBE, "--param", "s=0:1:100000", "--out", out]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("100,000 points") && stderr.contains("evaluation budget of 40"),
        "{stderr}"
    );
    // The budget can be raised like a search's.
    let (code, _, stderr) = cellc(&[
        "sweep", CUBE, "--param", "s=0:1:41", "--param", "h", "--out", out,
    ]);
    assert_eq!(code, 1);
    assert!(stderr.contains("861 points (41 x 21 steps)"), "{stderr}");
    let (code, _, stderr) = cellc(&[
        "sweep",
        CUBE,
        "--param",
        "s=0:1:41",
        "--max-evaluations",
        "41",
        "--out",
        out,
    ]);
    assert_eq!(code, 0, "{stderr}");
}
