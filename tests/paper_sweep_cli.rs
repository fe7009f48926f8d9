//! Tests of `cellc sweep` (the binary) on the paper scenarios at a very
//! coarse resolution: the CSV layout and order, the plots, `--compare`,
//! `--model`, and refusals of bad arguments with exit code 1 or 2.

use std::path::Path;
use std::process::Command;

const TINY: [&str; 4] = ["--cell-size", "18cm", "--image-size", "32x24"];

fn cellc(args: &[&str]) -> (i32, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .args(TINY)
        .output()
        .expect("the cellc binary runs");
    (
        output.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn assert_plots(dir: &Path) {
    let png = std::fs::read(dir.join("sweep.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") || svg.contains("<svg"));
}

#[test]
fn one_d_sweep_with_compare_writes_both_scenarios_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let (code, stdout, stderr) = cellc(&[
        "sweep",
        "scenarios/paper/a-depth.cell",
        "--param",
        "s_d=0:1:5",
        "--compare",
        "scenarios/paper/a-presence.cell",
        "--out",
        out,
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("a-depth: 5 points") && stdout.contains("a-presence: 5 points"));
    let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "scenario,model,s_d,J,so,uo,penalty,error");
    assert_eq!(lines.len(), 11);
    let s: Vec<&str> = lines[1..6]
        .iter()
        .map(|l| l.split(',').nth(2).unwrap())
        .collect();
    assert_eq!(s, ["0", "0.25", "0.5", "0.75", "1"]);
    assert!(lines[6].starts_with("a-presence,consistent,0,"));
    for line in &lines[1..] {
        let j: f64 = line.split(',').nth(3).unwrap().parse().unwrap();
        assert!(j.is_finite() && j > 0.0, "{line}");
    }
    assert_plots(dir.path());
}

#[test]
fn two_d_sweep_and_model_override() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let args = [
        "sweep",
        "scenarios/paper/b-two-sensors.cell",
        "--param",
        "s_d=0:1:3",
        "--param",
        "s_p=0:1:3",
        "--out",
        out,
    ];
    let (code, _, stderr) = cellc(&args);
    assert_eq!(code, 0, "{stderr}");
    let consistent = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    assert_eq!(consistent.lines().count(), 10);
    // Row-major: s_d outer, s_p inner; (0.5, 0) is the dependence point.
    let row: Vec<&str> = consistent.lines().nth(4).unwrap().split(',').collect();
    assert_eq!((row[1], row[2], row[3]), ("consistent", "0.5", "0"));
    assert!(row[4].parse::<f64>().unwrap() > 1.0, "penalty at (0.5, 0)");
    assert_plots(dir.path());
    let mut runs = vec![consistent];
    for model in ["paper-union", "paper-mean"] {
        let mut model_args = args.to_vec();
        model_args.extend(["--model", model]);
        let (code, _, stderr) = cellc(&model_args);
        assert_eq!(code, 0, "{stderr}");
        let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
        let label = if model == "paper-union" {
            "paper (union)"
        } else {
            "paper (mean)"
        };
        assert!(
            csv.lines()
                .skip(1)
                .all(|l| l.split(',').nth(1) == Some(label)),
            "{csv}"
        );
        runs.push(csv);
    }
    // Each model gives other values of J.
    let j = |csv: &str| {
        csv.lines()
            .nth(1)
            .unwrap()
            .split(',')
            .nth(4)
            .unwrap()
            .to_string()
    };
    assert!(
        j(&runs[0]) != j(&runs[1]) && j(&runs[1]) != j(&runs[2]),
        "{runs:?}"
    );
}

#[test]
fn bad_arguments_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let a = "scenarios/paper/a-depth.cell";
    let b = "scenarios/paper/b-two-sensors.cell";
    let cases: Vec<Vec<&str>> = vec![
        vec!["sweep", a, "--param", "nope", "--out", out],
        vec!["sweep", a, "--param", "s_d=1:0", "--out", out],
        vec!["sweep", b, "--param", "s_d", "--param", "s_d", "--out", out],
        vec![
            "sweep",
            b,
            "--param",
            "s_d",
            "--param",
            "s_p",
            "--compare",
            a,
            "--out",
            out,
        ],
        vec![
            "sweep",
            "scenarios/paper/missing.cell",
            "--param",
            "s_d",
            "--out",
            out,
        ],
    ];
    for case in cases {
        let (code, _, stderr) = cellc(&case);
        assert_eq!(code, 1, "{case:?}: {stderr}");
        assert!(stderr.contains("error"), "{case:?}: {stderr}");
    }
    // A bad command-line value exits with 2 and names the value.
    let (code, _, stderr) = cellc(&["sweep", a, "--param", "s_d", "--model", "max", "--out", out]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("`max` is not a model"), "{stderr}");
    let (code, _, _) = cellc(&["sweep", a, "--out", out]);
    assert_eq!(code, 2, "--param is required");
}
