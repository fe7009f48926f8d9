//! Past one machine (docs/scale.md): the batch contract of `cellc eval
//! --stdin` (ids echoed, order kept, the run's identity on every reply),
//! `cellc solve --evaluator` bit-identical to a local solve, shards run
//! with GNU parallel merged by id equal to one process byte for byte, and
//! the Ray pool (tools/ray) as the evaluator. The last two skip with a
//! message where `parallel` or Python's `ray` is not installed.

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

const CELL: &str = "scenarios/table-two-operators.cell";
const RES: [&str; 4] = ["--cell-size", "15cm", "--image-size", "80x60"];

fn cellc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cellc"))
}

/// `cellc eval --stdin` at the resolution `res` on `input`, its stdout.
fn stream(res: &[&str], input: &str) -> String {
    let mut child = cellc()
        .args(["eval", CELL, "--stdin"])
        .args(res)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

/// Placements of the scenario's parameters, each with an id.
fn placements(n: usize) -> String {
    let text = std::fs::read_to_string(CELL).unwrap();
    let scenario = cellc::check::check_source(CELL, &text)
        .into_scenario()
        .unwrap();
    // Around the (feasible) start, one parameter moved at a time; every
    // placement is evaluated.
    let start = scenario.start();
    let n_params = scenario.params.len();
    let mut out = String::new();
    for k in 0..n {
        let mut s = start.clone();
        let (i, p) = (k % n_params, &scenario.params[k % n_params]);
        let step = 0.01 * (p.upper - p.lower) * (1 + k / n_params) as f64;
        s[i] = if s[i] + step <= p.upper {
            s[i] + step
        } else {
            s[i] - step
        };
        out += &format!(
            "{{\"id\": \"p{k}\", \"s_si\": {}}}\n",
            serde_json::to_string(&s).unwrap()
        );
    }
    out
}

#[test]
fn the_stream_echoes_ids_keeps_order_and_says_what_it_ran() {
    let input = placements(5) + "not json\n{\"id\": 9, \"s\": {\"nope\": 1}}\n";
    let replies: Vec<Value> = stream(&RES, &input)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(replies.len(), 7, "one reply per line, none dropped");
    for (k, r) in replies.iter().take(5).enumerate() {
        assert_eq!(r["id"], format!("p{k}"));
        assert!(r["J"].as_f64().is_some(), "{r}");
    }
    // A line that is not JSON has no id to echo; a bad placement keeps its.
    assert!(replies[5].get("id").is_none() && replies[5]["error"].is_string());
    assert_eq!(replies[6]["id"], 9);
    // Every reply names the same run: version, scenario hash, overrides.
    let run = &replies[0]["run"];
    assert_eq!(run["cellc"], env!("CARGO_PKG_VERSION"));
    assert_eq!(run["overrides"]["cell_size"], "15cm");
    assert!(replies.iter().all(|r| r["run"] == *run));
    // Another resolution is another scenario hash.
    let other: Value = serde_json::from_str(
        stream(
            &["--cell-size", "20cm", "--image-size", "80x60"],
            &placements(1),
        )
        .lines()
        .next()
        .unwrap(),
    )
    .unwrap();
    assert_ne!(other["run"]["scenario"], run["scenario"]);
    // `s_si` is exact: the reply's J is that of the same s from the library.
    let text = std::fs::read_to_string(CELL).unwrap();
    let scenario = cellc::check::check_source(CELL, &text)
        .into_scenario()
        .unwrap()
        .with_cell_size(0.15)
        .with_image_size(80, 60);
    let line: Value = serde_json::from_str(placements(1).lines().next().unwrap()).unwrap();
    let s: Vec<f64> = serde_json::from_value(line["s_si"].clone()).unwrap();
    let j = cellc::prob::Evaluator::new(&scenario, false)
        .unwrap()
        .evaluate(&s)
        .unwrap()
        .j;
    assert_eq!(replies[0]["J"].as_f64().unwrap().to_bits(), j.to_bits());
}

/// `cellc solve --json` with `extra` flags, its JSON.
fn solve(extra: &[&str]) -> Value {
    let out = cellc()
        .args(["solve", CELL, "--json", "--max-evaluations", "60"])
        .args(RES)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// What must agree between two solves: everything but time and caching.
fn outcome(v: &Value) -> Value {
    serde_json::json!({
        "s_star": v["s_star"], "J_star": v["J_star"], "evaluations": v["evaluations"],
        "iterations": v["iterations"], "history": v["history"].as_array().map(|h| h.iter().map(|e| (e["best_J"].clone(), e["evaluations"].clone())).collect::<Vec<_>>()),
    })
}

#[test]
fn a_solve_with_an_external_evaluator_is_the_local_solve() {
    let local = solve(&[]);
    let evaluator = format!(
        "{} eval {CELL} --stdin {}",
        env!("CARGO_BIN_EXE_cellc"),
        RES.join(" ")
    );
    let farmed = solve(&["--evaluator", &evaluator]);
    assert_eq!(outcome(&farmed), outcome(&local));
    // An evaluator of another resolution is refused, not trusted.
    let wrong = format!(
        "{} eval {CELL} --stdin --cell-size 20cm --image-size 80x60",
        env!("CARGO_BIN_EXE_cellc")
    );
    let out = cellc()
        .args([
            "solve",
            CELL,
            "--max-evaluations",
            "20",
            "--evaluator",
            &wrong,
        ])
        .args(RES)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("another scenario or resolution"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn have(program: &str, check: &[&str]) -> bool {
    Command::new(program)
        .args(check)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn shards_run_with_gnu_parallel_merge_to_one_process_byte_for_byte() {
    if !have("parallel", &["--version"]) {
        eprintln!("skipped: GNU parallel is not installed (apt-get install parallel)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("cellc-shards-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = placements(12);
    let whole = stream(&RES, &input);
    // Three shards of consecutive lines, as docs/scale.md recommends.
    let lines: Vec<&str> = input.lines().collect();
    for (k, shard) in lines.chunks(4).enumerate() {
        std::fs::write(
            dir.join(format!("shard-{k}.jsonl")),
            shard.join("\n") + "\n",
        )
        .unwrap();
    }
    let script = format!(
        "cd {} && parallel -j 3 '{} eval {}/{CELL} --stdin {} < shard-{{}}.jsonl > out-{{}}.jsonl' ::: 0 1 2",
        dir.display(),
        env!("CARGO_BIN_EXE_cellc"),
        env!("CARGO_MANIFEST_DIR"),
        RES.join(" "),
    );
    let out = Command::new("sh").arg("-c").arg(&script).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Merge by id (the shards' files in any order).
    let mut merged: Vec<(usize, String)> = Vec::new();
    for k in [2, 0, 1] {
        let text = std::fs::read_to_string(dir.join(format!("out-{k}.jsonl"))).unwrap();
        for line in text.lines() {
            let v: Value = serde_json::from_str(line).unwrap();
            let id: usize = v["id"].as_str().unwrap()[1..].parse().unwrap();
            merged.push((id, format!("{line}\n")));
        }
    }
    merged.sort();
    let merged: String = merged.into_iter().map(|(_, l)| l).collect();
    assert_eq!(merged, whole);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_ray_pool_serves_a_solve_and_a_batch() {
    if !have("python3", &["-c", "import ray"]) {
        eprintln!("skipped: Python's ray is not installed (pip install ray)");
        return;
    }
    let driver = format!("{}/tools/ray/cellc_ray.py", env!("CARGO_MANIFEST_DIR"));
    let evaluator = format!(
        "CELLC={} python3 {driver} serve --workers 2 -- {CELL} {}",
        env!("CARGO_BIN_EXE_cellc"),
        RES.join(" ")
    );
    let local = solve(&[]);
    let pooled = solve(&["--evaluator", &evaluator]);
    assert_eq!(outcome(&pooled), outcome(&local));
    // Batch mode: the file's order, the same bytes as one process.
    let dir = std::env::temp_dir().join(format!("cellc-ray-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = placements(6);
    std::fs::write(dir.join("p.jsonl"), &input).unwrap();
    let out = Command::new("python3")
        .env("CELLC", env!("CARGO_BIN_EXE_cellc"))
        .args([driver.as_str(), "batch", "--workers", "2", "--input"])
        .arg(dir.join("p.jsonl"))
        .arg("--")
        .arg(CELL)
        .args(RES)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8(out.stdout).unwrap(), stream(&RES, &input));
    std::fs::remove_dir_all(&dir).ok();
}
