//! `cellc report`: the mounting sheet agrees with `cellc eval`, every
//! tolerance keeps J within 5 %, `--result` takes a solve's s*.

use std::path::Path;
use std::process::Command;

fn cellc(args: &[&str]) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

const CELL: &str = "scenarios/table-two-operators.cell";

fn j_at(at: &[String]) -> f64 {
    let mut args = vec!["eval", CELL, "--cell-size", "8cm", "--json"];
    for a in at {
        args.push("--at");
        args.push(a);
    }
    cellc(&args)["J"].as_f64().unwrap()
}

#[test]
fn the_report_agrees_with_eval_and_its_tolerances_hold() {
    let report = cellc(&["report", CELL, "--cell-size", "8cm", "--json"]);
    let eval = cellc(&["eval", CELL, "--cell-size", "8cm", "--json"]);
    let j = report["quality"]["J"].as_f64().unwrap();
    assert_eq!(j, eval["J"].as_f64().unwrap());
    for (sheet, placed) in report["mounting"]
        .as_array()
        .unwrap()
        .iter()
        .zip(eval["sensors"].as_array().unwrap())
    {
        assert_eq!(sheet["position_m"], placed["position_m"]);
        assert_eq!(sheet["yaw_pitch_roll_deg"], placed["yaw_pitch_roll_deg"]);
        // Both cameras look at the middle of the table top.
        assert_eq!(sheet["look_at_m"], serde_json::json!([1.5, 1.0, 0.76]));
    }
    // Two cameras over the table: most of the robot-weighted volume is in
    // view of both, and each one lowers J.
    let q = &report["quality"];
    assert!(q["seen_by_two"].as_f64().unwrap() > 0.5, "{q}");
    assert!(q["seen_by_one"].as_f64().unwrap() >= q["seen_by_two"].as_f64().unwrap());
    for w in q["without"].as_array().unwrap() {
        assert!(w["adds"].as_f64().unwrap() > 0.0, "{w}");
    }
    // At each tolerance's end J has risen by at most 5 %.
    for t in report["robustness"].as_array().unwrap() {
        let name = t["parameter"].as_str().unwrap();
        let value = t["value"].as_f64().unwrap();
        for (way, sign) in [("down", -1.0), ("up", 1.0)] {
            let d = t[way].as_f64().unwrap();
            assert!(d >= 0.0, "{t}");
            let at = format!("{name}={}cm", value + sign * d);
            let moved = j_at(&[at]);
            assert!(
                moved <= 1.05 * j * (1.0 + 1e-12),
                "{name} {way}: {moved} vs {j}"
            );
        }
    }
}

#[test]
fn a_solve_result_gives_the_placement() {
    let dir = tempfile::tempdir().unwrap();
    let result = dir.path().join("result.json");
    let solved = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args([
            "solve",
            "scenarios/quickstart.cell",
            "--cell-size",
            "10cm",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(solved.status.success());
    std::fs::write(&result, &solved.stdout).unwrap();
    let star: serde_json::Value = serde_json::from_slice(&solved.stdout).unwrap();
    let report = cellc(&[
        "report",
        "scenarios/quickstart.cell",
        "--cell-size",
        "10cm",
        "--result",
        result.to_str().unwrap(),
        "--json",
    ]);
    for p in report["placement"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        let expected = star["s_star"][name].as_f64().unwrap();
        assert!(
            (p["value"].as_f64().unwrap() - expected).abs() < 1e-9,
            "{p} vs {expected}"
        );
    }
    assert!(
        (report["quality"]["J"].as_f64().unwrap() - star["J_star"].as_f64().unwrap()).abs()
            <= 1e-12 * star["J_star"].as_f64().unwrap().abs().max(1e-300)
    );
    // A file that is not a result is refused with a message.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{}").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(["report", "scenarios/quickstart.cell", "--result"])
        .arg(Path::new(&bad))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("s_star"));
}

/// The HTML report: one self-contained file (nothing fetched), its data the
/// same as `--json`'s, the three views drawn with every sensor, and the
/// same bytes for the same input.
#[test]
fn the_html_report_is_self_contained_and_stable() {
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("report.html");
    let args = |out: &Path| {
        vec![
            "report".to_string(),
            "scenarios/guarded-cell.cell".to_string(),
            "--cell-size".to_string(),
            "10cm".to_string(),
            "--json".to_string(),
            "--out".to_string(),
            out.to_str().unwrap().to_string(),
        ]
    };
    let run = |out: &Path| {
        let output = Command::new(env!("CARGO_BIN_EXE_cellc"))
            .args(args(out))
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        output.stdout
    };
    let json = run(&page);
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for fetch in ["src=", "href=", "@import", "url("] {
        assert!(!html.contains(fetch), "the page fetches something: {fetch}");
    }
    let start = html.find("id=\"report-data\">").unwrap() + "id=\"report-data\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    let embedded: serde_json::Value = serde_json::from_str(&html[start..end]).unwrap();
    let printed: serde_json::Value = serde_json::from_slice(&json).unwrap();
    assert_eq!(embedded, printed);
    for view in ["view-top", "view-front", "view-side"] {
        let at = html.find(view).unwrap_or_else(|| panic!("no {view}"));
        let figure = &html[at..at + html[at..].find("</figure>").unwrap()];
        for sensor in ["ceiling", "floor", "opening"] {
            assert!(
                figure.contains(&format!("data-name=\"{sensor}\"")),
                "{view}: {sensor}"
            );
        }
        assert!(figure.contains("class=\"reach\""));
    }
    for table in ["mounting", "quality", "tolerances", "safety"] {
        assert!(html.contains(&format!("<table id=\"{table}\">")), "{table}");
    }
    let again = dir.path().join("again.html");
    run(&again);
    assert_eq!(
        std::fs::read(&page).unwrap(),
        std::fs::read(&again).unwrap()
    );
}
