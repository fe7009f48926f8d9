//! Tests of `cellc collide` through its library entry point `run_on` (the
//! scenario built in Rust, the snapshot and result files written to a
//! temporary directory): the configurations asked (`--q`,
//! `--around-current`, `--all --grid` with the cache), the JSON report,
//! `--at`, the PNG images, the VTK volume and the errors.

use cellc::cli::collide::{Args, run_on};
use cellc::collide::testing::three_sensor_scene;
use clap::Parser;
use std::path::Path;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: Args,
}

fn args(list: &[&str]) -> Args {
    let mut argv = vec!["collide", "scenario.cell"];
    argv.extend_from_slice(list);
    Cli::try_parse_from(argv).unwrap().args
}

/// The benchmark scene at a small image size, its snapshot written to `dir`.
fn scene(dir: &Path) -> (cellc::ir::Scenario, String) {
    let (mut scenario, resolved) = three_sensor_scene();
    scenario = scenario.with_image_size(64, 48);
    scenario
        .params
        .push(cellc::lower::testing::param("unused", 0.0, 1.0, 0.0));
    let snapshot = serde_json::json!({
        "human": resolved.human,
        "q_now": {"q1": "150deg", "q2": "-20deg", "q3": "30deg"},
        "placement": {"from_result": "result.json"},
    });
    std::fs::write(dir.join("result.json"), r#"{"s_star": {"unused": 0.25}}"#).unwrap();
    let path = dir.join("snapshot.json");
    std::fs::write(&path, snapshot.to_string()).unwrap();
    (scenario, path.display().to_string())
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap()
}

#[test]
fn explicit_and_neighbouring_configurations_are_reported_in_json() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, snap) = scene(dir.path());
    let out = run_on(
        &args(&[
            "--snapshot",
            &snap,
            "--q",
            "q1=0deg,q2=0deg",
            "--around-current",
            "10deg",
            "--json",
            "--every-sensor",
        ]),
        scenario,
    )
    .unwrap();
    let report = json(&out);
    let results = report["results"].as_array().unwrap();
    // --q, then q_now and its 26 neighbours (every value is inside the ranges).
    assert_eq!(results.len(), 1 + 27);
    assert_eq!(results[0]["q"]["q3"].as_f64().unwrap(), 30f64.to_radians());
    let q_now = results.iter().find(|r| r["q"] == report["q_now"]).unwrap();
    assert_eq!(q_now["free"], true);
    assert!(results.iter().all(|r| r["every_sensor_scanned"] == true));
    let free = results.iter().filter(|r| r["free"] == true).count();
    assert_eq!(report["free"].as_u64().unwrap() as usize, free);
    assert_eq!(report["placement"]["unused"], 0.25);
    assert_eq!(report["sensors"].as_array().unwrap().len(), 3);
    // The text form names the same verdicts.
    let (scenario, _) = scene(dir.path());
    let text = run_on(
        &args(&[
            "--snapshot",
            &snap,
            "--q",
            "q1=0deg,q2=0deg",
            "--at",
            "unused=0.75",
        ]),
        scenario,
    )
    .unwrap();
    assert!(text.contains("placement: unused = 0.75"), "{text}");
    assert!(text.contains("1 configurations"), "{text}");
}

#[test]
fn the_grid_is_cached_and_checks_the_same_the_second_time() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let (scenario, snap) = scene(dir.path());
    let run = |scenario| {
        json(
            &run_on(
                &args(&[
                    "--snapshot",
                    &snap,
                    "--all",
                    "--grid",
                    "4x3x3",
                    "--cache",
                    cache.to_str().unwrap(),
                    "--json",
                ]),
                scenario,
            )
            .unwrap(),
        )
    };
    let first = run(scenario.clone());
    let second = run(scenario);
    assert_eq!(first["precomputed_maps"]["origin"], "computed");
    assert_eq!(second["precomputed_maps"]["origin"], "cache");
    assert_eq!(first["precomputed_maps"]["configurations"], 36);
    assert_eq!(first["results"], second["results"]);
    assert!(first["precomputed_maps"]["size_bytes"].as_u64().unwrap() > 0);
}

#[test]
fn images_and_the_vtk_volume_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, snap) = scene(dir.path());
    let images = dir.path().join("images");
    let vtk = dir.path().join("po.vtk");
    run_on(
        &args(&[
            "--snapshot",
            &snap,
            "--q",
            "q1=0deg",
            "--images",
            images.to_str().unwrap(),
            "--vtk",
            vtk.to_str().unwrap(),
            "--cell-size",
            "20cm",
        ]),
        scenario.clone(),
    )
    .unwrap();
    for name in [
        "depth_south-obstacle.png",
        "presence_north-q0-manipulator.png",
        "depth_east-q0-overlap.png",
    ] {
        let file = std::fs::File::open(images.join(name)).unwrap();
        let reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        assert_eq!(
            (reader.info().width, reader.info().height),
            (64, 48),
            "{name}"
        );
    }
    let text = std::fs::read_to_string(&vtk).unwrap();
    let grid = cellc::lower::Grid::from_workcell(&scenario.with_cell_size(0.2).workcell);
    assert!(text.starts_with("# vtk DataFile Version 3.0\n"));
    assert!(text.contains(&format!(
        "DIMENSIONS {} {} {}",
        grid.dims[0], grid.dims[1], grid.dims[2]
    )));
    assert!(text.contains(&format!("POINT_DATA {}", grid.n_cells())));
    let fields: Vec<&str> = text.split("SCALARS ").skip(1).collect();
    assert_eq!(fields.len(), 4);
    for field in fields {
        let values = field
            .lines()
            .skip(2)
            .flat_map(|l| l.split_whitespace())
            .count();
        assert_eq!(values, grid.n_cells());
    }
    let fused = text.split("SCALARS ").nth(1).unwrap();
    let classes: Vec<u8> = fused
        .lines()
        .skip(2)
        .flat_map(|l| l.split_whitespace())
        .map(|v| v.parse().unwrap())
        .collect();
    // The human is in every sensor's pseudo obstacle or shadowed, and most
    // of the cell is cleared.
    assert!(classes.iter().all(|&c| c <= 2));
    assert!(classes.iter().filter(|&&c| c == 0).count() > classes.len() / 3);
    assert!(classes.contains(&1));
}

#[test]
fn bad_requests_are_errors_that_say_why() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, snap) = scene(dir.path());
    let problems = run_on(
        &args(&["--snapshot", &snap, "--q", "elbow=3deg"]),
        scenario.clone(),
    )
    .unwrap_err();
    assert!(problems[0].contains("no joint `elbow`"), "{problems:?}");
    let problems = run_on(
        &args(&["--snapshot", &snap, "--q", "q2=100deg"]),
        scenario.clone(),
    )
    .unwrap_err();
    assert!(
        problems[0].contains("outside the joint's range"),
        "{problems:?}"
    );
    let problems = run_on(
        &args(&["--snapshot", &snap, "--around-current", "3"]),
        scenario.clone(),
    )
    .unwrap_err();
    assert!(problems[0].contains("an angle"), "{problems:?}");
    let problems = run_on(
        &args(&["--snapshot", &snap, "--all", "--grid", "3x3"]),
        scenario.clone(),
    )
    .unwrap_err();
    assert!(problems[0].contains("one count per joint"), "{problems:?}");
    // A snapshot taken in another scenario.
    let other = dir.path().join("other.json");
    std::fs::write(
        &other,
        r#"{"scenario": "elsewhere.cell", "q_now": {"q1": 0, "q2": 0, "q3": 0}}"#,
    )
    .unwrap();
    let problems = run_on(&args(&["--snapshot", other.to_str().unwrap()]), scenario).unwrap_err();
    assert!(problems[0].contains("names the scenario"), "{problems:?}");
}

#[test]
fn a_snapshot_is_refused_with_every_problem_and_its_json_path() {
    let dir = tempfile::tempdir().unwrap();
    let (scenario, _) = scene(dir.path());
    let path = dir.path().join("bad.json");
    // No `human` key, a shape without a radius, an unknown key, q_now out of
    // its range, and a placement outside its bounds: all reported at once.
    std::fs::write(
        &path,
        r#"{"q_now": {"q1": "150deg", "q2": "120deg", "q3": "30deg"},
            "placement": {"unused": 2}, "colour": "red"}"#,
    )
    .unwrap();
    let problems = run_on(
        &args(&["--snapshot", path.to_str().unwrap()]),
        scenario.clone(),
    )
    .unwrap_err();
    let text = problems.join("\n");
    for expected in [
        "human: missing",
        "colour: unknown key",
        "q_now.q2: 120.0000deg is outside the joint's range -90.0000deg .. 90.0000deg",
    ] {
        assert!(text.contains(expected), "missing {expected:?} in\n{text}");
    }
    // With the text fixed, the placement outside its bounds is refused, as
    // `cellc eval` refuses it; and so is one that `--at` moves outside.
    std::fs::write(
        &path,
        r#"{"human": [], "q_now": {"q1": "150deg", "q2": "20deg", "q3": "30deg"},
            "placement": {"unused": 2}}"#,
    )
    .unwrap();
    let problems = run_on(
        &args(&["--snapshot", path.to_str().unwrap()]),
        scenario.clone(),
    )
    .unwrap_err();
    assert!(
        problems[0].contains("placement: `unused` = 2 violates its bound unused <= 1"),
        "{problems:?}"
    );
    std::fs::write(
        &path,
        r#"{"human": [], "q_now": {"q1": "150deg", "q2": "20deg", "q3": "30deg"},
            "placement": {"unused": 0.5}}"#,
    )
    .unwrap();
    assert!(
        run_on(
            &args(&["--snapshot", path.to_str().unwrap()]),
            scenario.clone()
        )
        .is_ok()
    );
    // `--at` outside the bounds is refused by the command-line checks, as
    // the same value in the file would be.
    let problems = run_on(
        &args(&["--snapshot", path.to_str().unwrap(), "--at", "unused=-1"]),
        scenario,
    )
    .unwrap_err();
    assert!(problems[0].contains("command-line value"), "{problems:?}");
}

#[test]
fn the_shipped_example_snapshot_checks_against_the_paper_scenario_b() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper/b-two-sensors.cell");
    let snap =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/snapshots/b-operator-reaching.json");
    let checked = cellc::check::check_file(&file);
    let scenario = checked.scenario.expect("the paper scenario B checks");
    let argv = [
        "collide",
        file.to_str().unwrap(),
        "--snapshot",
        snap.to_str().unwrap(),
        "--image-size",
        "160x120",
        "--q",
        "q1=-24deg,q2=0deg,q3=0deg",
        "--q",
        "q1=90deg,q2=0deg,q3=0deg",
        "--every-sensor",
        "--json",
    ];
    let args = Cli::try_parse_from(argv).unwrap().args;
    let report = json(&run_on(&args, scenario).unwrap());
    let results = report["results"].as_array().unwrap();
    // Reaching towards the operator: both sensors flag it; the other way: free.
    assert_eq!(results[0]["free"], false);
    assert_eq!(
        results[0]["flagged_by"],
        serde_json::json!(["depth_cam", "presence_cam"])
    );
    assert_eq!(results[1]["free"], true);
    assert_eq!(report["placement"]["s_p"], 0.9688);
}
