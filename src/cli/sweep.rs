//! The `cellc sweep` command: J(s) over a 1-D or 2-D grid of parameters,
//! written as CSV and plotted (PNG and SVG), with other scenarios
//! overlaid on a 1-D chart by `--compare` (the paper's Fig. 10 and 12).

use crate::cli::common::{ScenarioArgs, resolve_at};
use crate::ir::Scenario;
use crate::prob::Evaluator;
use crate::report::plot::{Grid2, Labels, Series, heat_map, line_chart};
use crate::sweep::{Axis, Sweep, parse_axis};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Sweep J(s) over one or two parameters and plot it.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// A swept parameter, `NAME` (its bounds, 21 steps) or
    /// `NAME=LO:HI[:STEPS]` in the parameter's unit; once or twice.
    #[arg(long = "param", value_name = "NAME[=LO:HI:STEPS]", required = true)]
    pub params: Vec<String>,
    /// Another scenario swept over the same values and drawn on the same
    /// chart (1-D only). Its parameter is matched by name, or else by
    /// declaration position.
    #[arg(long, value_name = "FILE")]
    pub compare: Vec<PathBuf>,
    /// Directory for sweep.csv, sweep.png and sweep.svg.
    #[arg(long, value_name = "DIR", default_value = "sweep-out")]
    pub out: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    match run_inner(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

fn run_inner(args: &Args) -> Result<(), String> {
    if args.params.len() > 2 {
        return Err("--param is given more than twice; a sweep is 1-D or 2-D".into());
    }
    if args.params.len() == 2 && !args.compare.is_empty() {
        return Err("--compare overlays 1-D sweeps; drop it or sweep one parameter".into());
    }
    let scenario = load(&args.scenario, &args.scenario.file)?;
    let axes: Vec<Axis> = args
        .params
        .iter()
        .map(|spec| parse_axis(&scenario, spec))
        .collect::<Result<_, _>>()?;
    let base = resolve_at(&scenario, &args.scenario.at)?;
    let mut runs: Vec<(String, Sweep)> = Vec::new();
    runs.push((
        stem(&args.scenario.file),
        sweep_one(&scenario, &base, &axes)?,
    ));
    for file in &args.compare {
        let other = load(&args.scenario, file)?;
        let other_axes = match_axes(&scenario, &other, &axes, file)?;
        let other_base = resolve_at(&other, &[]).map_err(|e| format!("{}: {e}", file.display()))?;
        runs.push((stem(file), sweep_one(&other, &other_base, &other_axes)?));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("creating {}: {e}", args.out.display()))?;
    let borrowed: Vec<(String, &Sweep)> = runs.iter().map(|(l, s)| (l.clone(), s)).collect();
    let csv_path = args.out.join("sweep.csv");
    std::fs::write(&csv_path, crate::sweep::to_csv(&borrowed))
        .map_err(|e| format!("writing {}: {e}", csv_path.display()))?;
    plot(&args.out.join("sweep"), &scenario, &runs)?;
    for (label, sweep) in &runs {
        print!("{}", summary(label, sweep));
    }
    println!("wrote {}, sweep.png and sweep.svg", csv_path.display());
    Ok(())
}

fn sweep_one(scenario: &Scenario, base: &[f64], axes: &[Axis]) -> Result<Sweep, String> {
    let evaluator =
        Evaluator::new(scenario, std::io::stderr().is_terminal()).map_err(|e| e.to_string())?;
    crate::sweep::run(&evaluator, base, axes)
}

/// The compared scenario's axes: the same values, on the parameter of the
/// same name or else at the same declaration position, of the same
/// dimension.
fn match_axes(
    main: &Scenario,
    other: &Scenario,
    axes: &[Axis],
    file: &Path,
) -> Result<Vec<Axis>, String> {
    axes.iter()
        .map(|axis| {
            let index = other
                .param_index(&axis.name)
                .or((axis.param_index < other.params.len()).then_some(axis.param_index))
                .ok_or_else(|| {
                    format!("{}: no parameter to match `{}`", file.display(), axis.name)
                })?;
            let p = &other.params[index];
            if p.dimension != main.params[axis.param_index].dimension {
                return Err(format!(
                    "{}: `{}` does not have the dimension of `{}`",
                    file.display(),
                    p.name,
                    axis.name
                ));
            }
            Ok(Axis {
                param_index: index,
                name: p.name.clone(),
                ..axis.clone()
            })
        })
        .collect()
}

fn plot(stem_path: &Path, scenario: &Scenario, runs: &[(String, Sweep)]) -> Result<(), String> {
    let axes = &runs[0].1.axes;
    let to_display = |axis: &Axis, v: f64| crate::units::from_si(v, &axis.display_unit);
    if axes.len() == 1 {
        let series: Vec<Series> = runs
            .iter()
            .map(|(label, sweep)| Series {
                label: label.clone(),
                x: sweep.axes[0]
                    .values()
                    .iter()
                    .map(|&v| to_display(&sweep.axes[0], v))
                    .collect(),
                y: sweep.j_values(),
            })
            .collect();
        let labels = Labels {
            title: format!(
                "J({}): {} ({} model)",
                axes[0].name,
                scenario.name,
                scenario.objective.model_label()
            ),
            x: axes[0].label(),
            y: "J".into(),
        };
        line_chart(stem_path, &labels, &series)
    } else {
        let sweep = &runs[0].1;
        let grid = Grid2 {
            x: axes[0]
                .values()
                .iter()
                .map(|&v| to_display(&axes[0], v))
                .collect(),
            y: axes[1]
                .values()
                .iter()
                .map(|&v| to_display(&axes[1], v))
                .collect(),
            z: sweep.j_values(),
        };
        let labels = Labels {
            title: format!(
                "J({}, {}): {} ({} model)",
                axes[0].name,
                axes[1].name,
                scenario.name,
                scenario.objective.model_label()
            ),
            x: axes[0].label(),
            y: axes[1].label(),
        };
        heat_map(stem_path, &labels, &grid, "J")
    }
}

/// A few lines: points, infeasible points, the least J and where.
fn summary(label: &str, sweep: &Sweep) -> String {
    let infeasible = sweep.points.iter().filter(|p| p.outcome.is_err()).count();
    let mut text = format!(
        "{label}: {} points, {infeasible} without a value",
        sweep.points.len()
    );
    if let Some(best) = sweep.best() {
        let at: Vec<String> = sweep
            .axes
            .iter()
            .map(|a| {
                let v = crate::units::from_si(best.s[a.param_index], &a.display_unit);
                format!("{} = {v:.4}{}", a.name, a.display_unit)
            })
            .collect();
        text.push_str(&format!(
            "; least J = {:.6e} at {}",
            best.j(),
            at.join(", ")
        ));
    }
    text.push('\n');
    text
}

fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// Reads and checks `file` (diagnostics to stderr) and applies the
/// overrides of `args` (`--model` among them).
fn load(args: &ScenarioArgs, file: &Path) -> Result<Scenario, String> {
    Ok(crate::cli::common::load_scenario_file(file, args)?)
}
