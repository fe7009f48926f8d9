//! `cellc report`: the mounting sheet agrees with `cellc eval`, every
//! tolerance keeps J within 5 %, `--result` takes a solve's s*, the HTML
//! file is self-contained and stable; and in a real browser (headless
//! Chromium, Debian's `chromium`, which `.ci/run` installs) it loads from
//! `file://` without errors, the WebGL2 viewer reports a drawn frame with
//! the layers' objects, the top and side views differ on screen, and the
//! mounting sheet shows the numbers `cellc solve --json` gives (skipped,
//! with a message, where no Chromium is installed).

use base64::Engine;
use cellc::check::check_source;
use cellc::prob::Evaluator;
use cellc::report::robust::{Levels, robustness};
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
    for t in report["robustness"]["tolerances"].as_array().unwrap() {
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
    // The search's history: the best J never rises on a level, and the
    // last point is the search's last evaluation.
    let search = &report["search"];
    assert_eq!(search["evaluations"], star["evaluations"]);
    let points = search["points"].as_array().unwrap();
    assert!(points.len() >= 2, "{search}");
    for pair in points.windows(2) {
        assert!(pair[0]["evaluations"].as_u64() <= pair[1]["evaluations"].as_u64());
        if pair[0]["level"] == pair[1]["level"] {
            assert!(pair[1]["best_J"].as_f64() <= pair[0]["best_J"].as_f64());
        }
    }
    let last_entry = star["history"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(
        points.last().unwrap()["evaluations"],
        last_entry["evaluations"]
    );
    assert_eq!(points.last().unwrap()["best_J"], last_entry["best_J"]);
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
    for fetch in ["href=", "@import", "url("] {
        assert!(!html.contains(fetch), "the page fetches something: {fetch}");
    }
    // Images are inline (the coverage maps), and each is a PNG.
    let images: Vec<&str> = html.split("src=\"").skip(1).collect();
    assert!(!images.is_empty(), "no coverage map");
    for image in &images {
        let data = image
            .strip_prefix("data:image/png;base64,")
            .expect("an image that is not inline");
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(&data[..data.find('"').unwrap()])
            .unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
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
    // A coverage map per layer of the data, a chart per profile, the map
    // of the two least tolerant parameters, and (without --result) the
    // line that says how to show the search.
    assert_eq!(
        images.len(),
        printed["coverage_maps"].as_array().unwrap().len()
    );
    let landscape = &printed["robustness"]["landscape"];
    assert_eq!(
        html.matches("<figure class=\"profile\"><svg").count(),
        landscape["profiles"].as_array().unwrap().len()
    );
    assert!(html.contains("<figure class=\"landscape-map\"><svg"));
    assert!(html.contains("Give the report <code>--result</code>"));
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

fn load(path: &str, cell_m: Option<f64>) -> cellc::ir::Scenario {
    let text = std::fs::read_to_string(path).unwrap();
    let s = check_source(path, &text)
        .into_scenario()
        .unwrap_or_else(|e| panic!("{e:#?}"));
    match cell_m {
        Some(c) => s.with_cell_size(c),
        None => s,
    }
}

/// On a large grid the tolerances are searched at the coarse resolution;
/// each end must still keep the scenario's J within 5 %, since that is
/// what the report promises the installer.
#[test]
fn coarse_searched_tolerances_hold_at_the_scenarios_resolution() {
    let scenario = load("scenarios/guarded-cell.cell", None);
    let coarse_scenario = cellc::report::robust::coarse_level(&scenario).unwrap();
    assert_eq!(coarse_scenario.workcell.cell_m, 0.1);
    let fine = Evaluator::new(&scenario, false).unwrap();
    let coarse = Evaluator::new(&coarse_scenario, false).unwrap();
    let s = scenario.start();
    let j0 = fine.evaluate(&s).unwrap().j;
    let levels = Levels {
        fine: &fine,
        coarse: Some(&coarse),
    };
    let r = robustness(&scenario, &levels, &s, j0);
    assert!(
        r.method.contains("coarse resolution (10 cm"),
        "{}",
        r.method
    );
    let mut moved_some = false;
    for (i, t) in r.tolerances.iter().enumerate() {
        let unit = cellc::units::unit(&t.unit).map_or(1.0, |u| u.to_si);
        for (d, sign) in [(t.down, -1.0), (t.up, 1.0)] {
            assert!(d >= 0.0);
            if d == 0.0 {
                continue;
            }
            moved_some = true;
            let mut x = s.clone();
            x[i] += sign * d * unit;
            let j = fine.evaluate(&x).unwrap().j;
            assert!(
                j <= 1.05 * j0 * (1.0 + 1e-9),
                "{}: {j} vs {j0}",
                t.parameter
            );
        }
    }
    assert!(moved_some);
    // What the installer sees at each end: x_cam carries the camera along
    // x (it moves by the tolerance), pan_scan turns the scanner about the
    // vertical (by the tolerance, without moving it).
    let by_name = |n: &str| r.tolerances.iter().find(|t| t.parameter == n).unwrap();
    let x_cam = by_name("x_cam");
    assert!(
        (x_cam.moves_m[0] - x_cam.down / 100.0).abs() < 1e-9,
        "{x_cam:?}"
    );
    assert!(
        (x_cam.moves_m[1] - x_cam.up / 100.0).abs() < 1e-9,
        "{x_cam:?}"
    );
    let pan = by_name("pan_scan");
    assert_eq!(pan.moves_m, [0.0, 0.0]);
    assert!((pan.turns_deg[0] - pan.down).abs() < 1e-6, "{pan:?}");
    assert!((pan.turns_deg[1] - pan.up).abs() < 1e-6, "{pan:?}");
    // The landscape passes through the placement: J / J(s) = 1 there, on
    // every profile and at the map's centre, and the values increase.
    let l = r.landscape.expect("a landscape");
    assert!(!l.profiles.is_empty());
    for p in &l.profiles {
        let i = scenario
            .params
            .iter()
            .position(|q| q.name == p.parameter)
            .unwrap();
        let here = cellc::units::from_si(s[i], &p.unit);
        let k = p
            .values
            .iter()
            .position(|&v| v == here)
            .expect("the placement's value");
        assert_eq!(p.relative_j[k], Some(1.0), "{}", p.parameter);
        assert!(p.values.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(p.values.len(), p.relative_j.len());
    }
    let map = l.map.expect("a map of two parameters");
    assert_eq!(
        map.relative_j.len(),
        map.x.values.len() * map.y.values.len()
    );
    assert!(map.relative_j.contains(&Some(1.0)));
}

/// The coverage maps' layers split each layer's weight as `cellc eval`'s
/// coverage splits the whole: summed over every layer, they give it back.
#[test]
fn coverage_layers_add_up_to_the_coverage() {
    let scenario = load(CELL, Some(0.08));
    let evaluator = Evaluator::new(&scenario, false).unwrap();
    let s = scenario.start();
    let (e, fields) = evaluator.evaluate_with_fields(&s).unwrap();
    let views = evaluator.sensor_views(&s).unwrap();
    let weights = evaluator.cell_weights();
    let inputs = cellc::report::maps::MapInputs {
        grid: evaluator.grid(),
        fields: &fields,
        views: &views,
        weights: &weights,
    };
    let nz = evaluator.grid().dims[2];
    let mut sums = [0.0; 5];
    for z in 0..nz {
        if let Some(l) = inputs.layer(z) {
            let total = l.clear + l.shadowed + l.unobserved + l.unviewed;
            assert!((total - 1.0).abs() < 1e-9, "layer {z}: {total}");
            for (sum, x) in
                sums.iter_mut()
                    .zip([l.clear, l.shadowed, l.unobserved, l.unviewed, 1.0])
            {
                *sum += l.weight_share * x;
            }
        }
    }
    let c = &e.coverage;
    for (sum, whole) in sums
        .iter()
        .zip([c.clear, c.shadowed, c.unobserved, c.unviewed, 1.0])
    {
        assert!((sum - whole).abs() < 1e-9, "{sum} vs {whole}");
    }
    // The shown layers: at most three, rising, each holding weight.
    let shown = inputs.layers();
    assert!((1..=3).contains(&shown.len()));
    assert!(shown.windows(2).all(|w| w[0].z_m < w[1].z_m));
    assert!(shown.iter().all(|l| l.weight_share > 0.0));
    let png = inputs.png(shown[0].layer);
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
}

/// The report's data for a small scenario, as a snapshot: any change to
/// what the report says shows in review.
#[test]
fn the_report_data_snapshot() {
    let out = cellc_out(&["report", "scenarios/quickstart.cell", "--json"]);
    insta::assert_snapshot!(String::from_utf8(out).unwrap());
}

/// The viewer's scene in a report page.
fn scene_of(html: &str) -> serde_json::Value {
    let start = html.find("id=\"report-scene\">").unwrap() + "id=\"report-scene\">".len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

/// The objects the viewer draws at first (docs/report.md): the lines of
/// the cell, of each obstacle's box and of the sensors' fields, and the
/// cubes of the layers shown by default (obstacles, operators, reach,
/// P_SO).
fn expected_objects(scene: &serde_json::Value) -> usize {
    let boxes = scene["boxes"].as_array().unwrap().len();
    let edges: usize = scene["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["edges"].as_array().unwrap().len())
        .sum();
    let cubes: usize = scene["layers"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| {
            ["obstacles", "operators", "reach", "p_so"].contains(&l["name"].as_str().unwrap())
        })
        .map(|l| l["cells"].as_array().unwrap().len() / 4)
        .sum();
    12 + 12 * boxes + edges + cubes
}

/// Every shipped scenario's report (at 10 cm, so that the test stays
/// short) loads in the browser without an error and draws what its scene
/// holds.
#[test]
fn every_shipped_scenario_reports_and_draws() {
    let Some(chromium) = chromium() else {
        eprintln!("skipped: no Chromium here (`apt-get install chromium`)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = ["scenarios", "scenarios/paper", "scenarios/paper/literal"]
        .iter()
        .flat_map(|d| std::fs::read_dir(d).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "cell"))
        .collect();
    files.sort();
    assert!(files.len() >= 12, "{files:?}");
    for (k, file) in files.iter().enumerate() {
        let page = dir.path().join(format!("{k}.html"));
        cellc_out(&[
            "report",
            file.to_str().unwrap(),
            "--cell-size",
            "10cm",
            "--image-size",
            "160x120",
            "--out",
            page.to_str().unwrap(),
        ]);
        let html = std::fs::read_to_string(&page).unwrap();
        let url = format!("file://{}", page.display());
        let (dom, log) = browser(&chromium, &["--dump-dom", &url]);
        let name = file.display();
        assert!(!log.contains("Uncaught"), "{name}: console: {log}");
        assert_eq!(attribute(&dom, "data-error"), None, "{name}: {log}");
        let frames: usize = attribute(&dom, "data-frames")
            .unwrap_or_else(|| panic!("{name}: no frame drawn: {log}"))
            .parse()
            .unwrap();
        let objects: usize = attribute(&dom, "data-objects").unwrap().parse().unwrap();
        assert!(frames >= 1, "{name}");
        let scene = scene_of(&html);
        assert_eq!(objects, expected_objects(&scene), "{name}");
        // Every sensor's name is over the view (the default view shows
        // them all).
        let sensors = scene["sensors"].as_array().unwrap().len();
        let labels: usize = attribute(&dom, "data-labels").unwrap().parse().unwrap();
        assert_eq!(labels, sensors, "{name}");
        assert_eq!(
            dom.matches("class=\"sensor-label\"").count(),
            sensors,
            "{name}"
        );
    }
}
