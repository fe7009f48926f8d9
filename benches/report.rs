//! Benchmark of `cellc report` (docs/report.md): the whole command, text
//! and HTML, on the shipped scenarios and on the paper's example C at full
//! resolution (836,381 cells of 3 cm, three 640 x 480 sensors) at a solved
//! placement, the case the report's speed target names (at most 15 s
//! beyond the solve). Runs the release binary, prints the median of three
//! runs and the command's own account of its evaluations.
//! Run with `cargo bench --bench report`.

use std::process::Command;
use std::time::Instant;

/// Where `cellc solve` put example C's sensors on this model (s*, as its
/// result gave it), so that the benchmark needs no solve of its own.
const EXAMPLE_C_STAR: [&str; 6] = [
    "x1=-6.742cm",
    "y1=127.505cm",
    "y2=135cm",
    "z2=130cm",
    "x3=98.421cm",
    "z3=130cm",
];

fn run(file: &str, at: &[&str]) -> (f64, String) {
    let page = std::env::temp_dir().join("cellc-bench-report.html");
    let mut args = vec!["report", file, "--out", page.to_str().unwrap()];
    for a in at {
        args.extend(["--at", a]);
    }
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_cellc"))
        .args(&args)
        .output()
        .expect("the cellc binary");
    let seconds = started.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{file}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    let ready = stderr
        .lines()
        .find(|l| l.contains("report ready"))
        .unwrap_or("")
        .to_string();
    let size = std::fs::metadata(&page).map_or(0, |m| m.len());
    (
        seconds,
        format!("{ready}; page {:.1} MB", size as f64 / 1e6),
    )
}

fn main() {
    println!(
        "cellc report, {} cores",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let cases: [(&str, &str, &[&str]); 4] = [
        ("quickstart", "scenarios/quickstart.cell", &[]),
        (
            "table and two operators",
            "scenarios/table-two-operators.cell",
            &[],
        ),
        ("guarded cell", "scenarios/guarded-cell.cell", &[]),
        (
            "example C at s*",
            "scenarios/paper/c-three-sensors.cell",
            &EXAMPLE_C_STAR,
        ),
    ];
    for (name, file, at) in cases {
        // One run warms the robot's P_R cache on disk, as a solve would.
        run(file, at);
        let mut times = Vec::new();
        let mut last = String::new();
        for _ in 0..3 {
            let (t, account) = run(file, at);
            times.push(t);
            last = account;
        }
        times.sort_by(f64::total_cmp);
        println!("{name}: {:.2} s (median of 3); {last}", times[1]);
    }
}
