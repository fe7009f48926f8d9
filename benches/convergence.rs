//! The convergence study of docs/model.md: J(s) of the paper's examples A
//! (depth and presence) and B on fixed parameter points, at cell sides of
//! 9, 6, 4.5, 3 and 2 cm (640 x 480 images) and at 3 cm with 160 x 120,
//! 320 x 240 and 640 x 480 images, under both models; then `cellc solve`'s
//! s* of the consistent model at 6, 4.5, 3 and 2 cm.
//!
//! `cargo bench --bench convergence -- [points] [solve] [plot] [--out DIR]`
//! (`points`, the J tables, and `solve`, the optima; both by default;
//! `plot` draws the charts again from an earlier run's CSV files).
//! Prints Markdown tables and writes CSV files and PNG charts into DIR
//! (default `target/convergence`). The full run takes about half an hour
//! on the 2-core machine.

use cellc::ir::{Aggregate, Model, Scenario};
use cellc::prob::Evaluator;
use cellc::report::plot::{Labels, Series, line_chart};
use cellc::solve::{Objective, Options, Problem, Silent, solve};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const CELLS_CM: [f64; 5] = [9.0, 6.0, 4.5, 3.0, 2.0];
const IMAGES: [(u32, u32); 3] = [(160, 120), (320, 240), (640, 480)];
const MODELS: [(Model, Aggregate, &str); 2] = [
    (Model::Consistent, Aggregate::Union, "consistent"),
    (Model::Paper, Aggregate::Union, "paper (union)"),
];

fn load(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/paper/{name}.cell"));
    cellc::check::check_file(&path)
        .scenario
        .unwrap_or_else(|| panic!("{name} checks"))
}

/// The examples and the points each is evaluated at.
fn cases() -> Vec<(&'static str, Vec<Vec<f64>>)> {
    let a: Vec<Vec<f64>> = [0.0, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5]
        .iter()
        .map(|&s| vec![s])
        .collect();
    let b = vec![
        vec![0.0, 0.0],
        vec![0.1, 0.3],
        vec![0.25, 0.5],
        vec![0.5, 0.0],
        vec![0.5, 0.5],
        vec![0.5, 0.97],
        vec![0.75, 0.25],
    ];
    vec![
        ("a-depth", a.clone()),
        ("a-presence", a),
        ("b-two-sensors", b),
    ]
}

fn label(point: &[f64]) -> String {
    let values: Vec<String> = point.iter().map(|v| format!("{v}")).collect();
    format!("({})", values.join(", "))
}

/// J at every point of one scenario, one evaluator.
fn evaluate(scenario: &Scenario, points: &[Vec<f64>]) -> (Vec<f64>, f64) {
    let started = Instant::now();
    let evaluator = Evaluator::new(scenario, false).expect("the scenario lowers");
    let j = points
        .iter()
        .map(|s| evaluator.evaluate(s).expect("a feasible point").j)
        .collect();
    (j, started.elapsed().as_secs_f64())
}

/// `|a - b| / b` in per cent.
fn change(a: f64, b: f64) -> f64 {
    100.0 * (a - b).abs() / b.abs()
}

fn points_study(out: &Path, report: &mut String) {
    for (name, points) in cases() {
        for &(model, aggregate, model_name) in &MODELS {
            let base = load(name).with_model(model, aggregate);
            // Cell sides at 640 x 480.
            let mut by_cell = Vec::new();
            for &cm in &CELLS_CM {
                let scenario = base.clone().with_cell_size(cm / 100.0);
                let (j, seconds) = evaluate(&scenario, &points);
                eprintln!("{name} {model_name} {cm} cm: {seconds:.1} s");
                by_cell.push(j);
            }
            // Image sizes at 3 cm.
            let mut by_image = Vec::new();
            for &(w, h) in &IMAGES {
                let scenario = base.clone().with_cell_size(0.03).with_image_size(w, h);
                let (j, seconds) = evaluate(&scenario, &points);
                eprintln!("{name} {model_name} {w}x{h}: {seconds:.1} s");
                by_image.push(j);
            }
            write_tables(report, name, model_name, &points, &by_cell, &by_image);
            write_csv(out, name, model_name, &points, &by_cell, &by_image);
            chart(out, name, model_name, &points, &by_cell);
        }
    }
}

/// J against the cell side, each point relative to its value at the finest
/// cells, as a line chart.
fn chart(out: &Path, name: &str, model_name: &str, points: &[Vec<f64>], by_cell: &[Vec<f64>]) {
    let finest = by_cell.len() - 1;
    let series: Vec<Series> = points
        .iter()
        .enumerate()
        .filter(|&(p, _)| by_cell[finest][p] < 0.5)
        .map(|(p, point)| Series {
            label: format!("s = {}", label(point)),
            x: CELLS_CM.to_vec(),
            y: by_cell
                .iter()
                .map(|j| 100.0 * (j[p] / by_cell[finest][p] - 1.0))
                .collect(),
        })
        .collect();
    let labels = Labels {
        title: format!("{name}, {model_name} model: J against the cell side (640 x 480)"),
        x: "cell side (cm)".into(),
        y: "J / J(2 cm) - 1 (%)".into(),
        x_unit: "cm".into(),
        y_unit: "%".into(),
        mark_least: false,
        value: String::new(),
    };
    let stem = out.join(format!("convergence_{name}_{}", file_model(model_name)));
    line_chart(&stem, &labels, &series).expect("the chart is written");
}

/// The charts again from the CSV files of an earlier run.
fn replot(out: &Path) {
    for (name, points) in cases() {
        for &(_, _, model_name) in &MODELS {
            let path = out.join(format!("convergence_{name}_{}.csv", file_model(model_name)));
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let mut by_cell = vec![vec![f64::NAN; points.len()]; CELLS_CM.len()];
            for line in text.lines().skip(1) {
                let f: Vec<&str> = line.split(',').collect();
                let s: Vec<f64> = f[2].split(' ').map(|v| v.parse().unwrap()).collect();
                let (cm, image, j): (f64, &str, f64) =
                    (f[3].parse().unwrap(), f[4], f[5].parse().unwrap());
                let (Some(p), Some(k)) = (
                    points.iter().position(|q| *q == s),
                    CELLS_CM.iter().position(|&c| c == cm),
                ) else {
                    continue;
                };
                if image == "640x480" {
                    by_cell[k][p] = j;
                }
            }
            chart(out, name, model_name, &points, &by_cell);
        }
    }
}

fn file_model(model_name: &str) -> &'static str {
    if model_name == "consistent" {
        "consistent"
    } else {
        "paper"
    }
}

fn write_tables(
    report: &mut String,
    name: &str,
    model_name: &str,
    points: &[Vec<f64>],
    by_cell: &[Vec<f64>],
    by_image: &[Vec<f64>],
) {
    let _ = writeln!(
        report,
        "\n### {name}, {model_name} model: J by cell side (640 x 480)\n"
    );
    let mut header = "| s |".to_string();
    for cm in CELLS_CM {
        let _ = write!(header, " {cm} cm |");
    }
    header += " 9->6 | 6->4.5 | 4.5->3 | 3->2 |";
    let _ = writeln!(report, "{header}");
    let _ = writeln!(report, "|---|{}", "---:|".repeat(CELLS_CM.len() + 4));
    for (p, point) in points.iter().enumerate() {
        let mut row = format!("| {} |", label(point));
        for j in by_cell {
            let _ = write!(row, " {:.4e} |", j[p]);
        }
        for k in 1..by_cell.len() {
            let _ = write!(row, " {:.1} % |", change(by_cell[k - 1][p], by_cell[k][p]));
        }
        let _ = writeln!(report, "{row}");
    }
    let _ = writeln!(
        report,
        "\n### {name}, {model_name} model: J by image size (3 cm)\n"
    );
    let _ = writeln!(
        report,
        "| s | 160 x 120 | 320 x 240 | 640 x 480 | largest difference |"
    );
    let _ = writeln!(report, "|---|---:|---:|---:|---:|");
    for (p, point) in points.iter().enumerate() {
        let values: Vec<f64> = by_image.iter().map(|j| j[p]).collect();
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            report,
            "| {} | {:.4e} | {:.4e} | {:.4e} | {:.2} % |",
            label(point),
            values[0],
            values[1],
            values[2],
            change(hi, lo)
        );
    }
}

fn write_csv(
    out: &Path,
    name: &str,
    model_name: &str,
    points: &[Vec<f64>],
    by_cell: &[Vec<f64>],
    by_image: &[Vec<f64>],
) {
    let mut csv = String::from("scenario,model,s,cell_cm,image,J\n");
    for (p, point) in points.iter().enumerate() {
        let s: Vec<String> = point.iter().map(|v| v.to_string()).collect();
        for (k, cm) in CELLS_CM.iter().enumerate() {
            let _ = writeln!(
                csv,
                "{name},{model_name},{},{cm},640x480,{}",
                s.join(" "),
                by_cell[k][p]
            );
        }
        for (k, (w, h)) in IMAGES.iter().enumerate() {
            let _ = writeln!(
                csv,
                "{name},{model_name},{},3,{w}x{h},{}",
                s.join(" "),
                by_image[k][p]
            );
        }
    }
    let path = out.join(format!("convergence_{name}_{}.csv", file_model(model_name)));
    std::fs::write(&path, csv).expect("the CSV is written");
}

struct Eval<'a>(&'a Evaluator);

impl Objective for Eval<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        self.0.evaluate(s).map(|e| e.j).map_err(|e| e.to_string())
    }
}

fn solve_study(report: &mut String) {
    let _ = writeln!(
        report,
        "\n### s* of the consistent model by cell side (640 x 480)\n"
    );
    let _ = writeln!(
        report,
        "| example | 6 cm | 4.5 cm | 3 cm | 2 cm | largest spread |"
    );
    let _ = writeln!(report, "|---|---|---|---|---|---:|");
    for name in ["a-depth", "a-presence", "b-two-sensors"] {
        let mut optima: Vec<Vec<f64>> = Vec::new();
        let mut cells = Vec::new();
        for cm in [6.0, 4.5, 3.0, 2.0] {
            let scenario = load(name).with_cell_size(cm / 100.0);
            let started = Instant::now();
            let evaluator = Evaluator::new(&scenario, false).expect("the scenario lowers");
            let problem = Problem::from_scenario(&scenario);
            let result = solve(
                &problem,
                &Eval(&evaluator),
                &Options {
                    mesh_tolerance: scenario.solver.mesh_tolerance,
                    max_evaluations: scenario.solver.max_evaluations,
                    ..Options::default()
                },
                &mut Silent,
            )
            .expect("the solve runs");
            eprintln!(
                "solve {name} {cm} cm: s* {:?}, J* {:.4e}, {} evaluations, {:.1} s",
                result.best_point,
                result.best_value.unwrap_or(f64::NAN),
                result.evaluations,
                started.elapsed().as_secs_f64()
            );
            cells.push(format!(
                "{} (J* {:.4e})",
                label(
                    &result
                        .best_point
                        .iter()
                        .map(|v| (v * 1e4).round() / 1e4)
                        .collect::<Vec<_>>()
                ),
                result.best_value.unwrap_or(f64::NAN)
            ));
            optima.push(result.best_point);
        }
        let spread = (0..optima[0].len())
            .map(|k| {
                let values: Vec<f64> = optima.iter().map(|o| o[k]).collect();
                values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    - values.iter().copied().fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        let _ = writeln!(report, "| {name} | {} | {spread:.4} |", cells.join(" | "));
    }
}

fn main() {
    if std::env::var_os("CELLC_BENCH_SYSTEM_MALLOC").is_none() {
        cellc::keep_freed_memory();
    }
    let args: Vec<String> = std::env::args().collect();
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .map_or_else(|| PathBuf::from("target/convergence"), PathBuf::from);
    std::fs::create_dir_all(&out).expect("the output directory");
    if args.iter().any(|a| a == "plot") {
        replot(&out);
        return;
    }
    let points = args.iter().any(|a| a == "points");
    let solves = args.iter().any(|a| a == "solve");
    let (points, solves) = if points || solves {
        (points, solves)
    } else {
        (true, true)
    };
    let mut report = String::new();
    if points {
        points_study(&out, &mut report);
    }
    if solves {
        solve_study(&mut report);
    }
    print!("{report}");
    std::fs::write(out.join("convergence.md"), report).expect("the report is written");
}
