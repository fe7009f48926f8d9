//! `cellc report`: the mounting sheet agrees with `cellc eval`, every
//! tolerance keeps J within 5 %, `--result` takes a solve's s*, the HTML
//! file is self-contained and stable; and in a real browser (headless
//! Chromium, Debian's `chromium`, which `.ci/run` installs) it loads from
//! `file://` without errors, the WebGL2 viewer reports a drawn frame with
//! the layers' objects, the top and side views differ on screen, and the
//! mounting sheet shows the numbers `cellc solve --json` gives (skipped,
//! with a message, where no Chromium is installed).

use std::path::{Path, PathBuf};
use std::process::Command;

/// `cellc ARGS`'s standard output; the command must succeed.
fn cellc_out(args: &[&str]) -> Vec<u8> {
    let out = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn cellc(args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&cellc_out(args)).unwrap()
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

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            let out = Command::new("which").arg(name).output().ok()?;
            out.status
                .success()
                .then(|| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
        })
}

fn browser(chromium: &Path, args: &[&str]) -> (String, String) {
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--virtual-time-budget=5000",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .args(args)
        .output()
        .unwrap();
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn attribute(dom: &str, name: &str) -> Option<String> {
    let body = &dom[dom.find("<body")?..];
    let tag = &body[..body.find('>')?];
    let at = tag.find(&format!("{name}=\""))? + name.len() + 2;
    Some(tag[at..at + tag[at..].find('"')?].to_string())
}

#[test]
fn the_report_loads_draws_and_shows_the_solved_mounting() {
    let Some(chromium) = chromium() else {
        eprintln!("skipped: no Chromium here (`apt-get install chromium`)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let result = dir.path().join("result.json");
    let page = dir.path().join("report.html");
    let scenario = "scenarios/table-two-operators.cell";
    let solved = cellc_out(&["solve", scenario, "--cell-size", "10cm", "--json"]);
    std::fs::write(&result, &solved).unwrap();
    cellc_out(&[
        "report",
        scenario,
        "--cell-size",
        "10cm",
        "--result",
        result.to_str().unwrap(),
        "--out",
        page.to_str().unwrap(),
    ]);
    let url = format!("file://{}", page.display());
    let (dom, log) = browser(&chromium, &["--dump-dom", &format!("{url}#home")]);
    assert!(!log.contains("Uncaught"), "console: {log}");
    assert_eq!(attribute(&dom, "data-error"), None, "{log}");
    let frames: usize = attribute(&dom, "data-frames").unwrap().parse().unwrap();
    let objects: usize = attribute(&dom, "data-objects").unwrap().parse().unwrap();
    assert!(
        frames >= 1 && objects > 100,
        "{frames} frames, {objects} objects"
    );
    // The top and side views on screen.
    let shot = |view: &str| {
        let file = dir.path().join(format!("{view}.png"));
        browser(
            &chromium,
            &[
                "--window-size=1000,700",
                &format!("--screenshot={}", file.display()),
                &format!("{url}#{view}"),
            ],
        );
        std::fs::read(&file).unwrap()
    };
    let (top, side) = (shot("top"), shot("side"));
    assert!(
        top.len() > 10_000 && side.len() > 10_000,
        "blank screenshots?"
    );
    assert_ne!(top, side, "the top and side views look the same");
    // The mounting sheet's positions are the solve's.
    let solved: serde_json::Value = serde_json::from_slice(&solved).unwrap();
    for sensor in solved["sensors"].as_array().unwrap() {
        let name = sensor["name"].as_str().unwrap();
        let p = &sensor["position_m"];
        let text = format!("<td>{name}</td>");
        let row = &dom[dom
            .find(&text)
            .unwrap_or_else(|| panic!("no row for {name}"))..];
        let row = &row[..row.find("</tr>").unwrap()];
        let expected = format!(
            "({:.4}, {:.4}, {:.4})",
            p[0].as_f64().unwrap(),
            p[1].as_f64().unwrap(),
            p[2].as_f64().unwrap()
        );
        assert!(row.contains(&expected), "{name}: {expected} not in {row}");
    }
}
