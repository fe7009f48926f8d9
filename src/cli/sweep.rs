//! The `cellc sweep` command: J(s) over a 1-D or 2-D grid of parameters,
//! written as CSV and plotted (PNG and SVG), with other scenarios
//! overlaid on a 1-D chart by `--compare` (the paper's Fig. 10 and 12).

use crate::check::{AtRole, Overrides};
use crate::cli::common::ProgressLine;
use crate::cli::common::ScenarioArgs;
use crate::ir::Scenario;
use crate::report::plot::{Grid2, Labels, Series, heat_map, line_chart};
use crate::sweep::{Axis, Sweep, parse_axis};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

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
    /// The most points a sweep may evaluate, per scenario (default: the
    /// scenario's `solver { evaluations N }` budget, else 2000).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub max_evaluations: Option<String>,
    /// Directory for sweep.csv, sweep.png and sweep.svg.
    #[arg(long, value_name = "DIR", default_value = "sweep-out")]
    pub out: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    match run_inner(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Load(e)) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
        Err(Failure::Other(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

/// Why a sweep did not run: a scenario or a command-line value (its exit
/// status), or anything else (1).
enum Failure {
    Load(crate::cli::common::LoadError),
    Other(String),
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Failure::Other(message)
    }
}

impl From<&str> for Failure {
    fn from(message: &str) -> Self {
        Failure::Other(message.to_string())
    }
}

impl From<crate::cli::common::LoadError> for Failure {
    fn from(e: crate::cli::common::LoadError) -> Self {
        Failure::Load(e)
    }
}

fn run_inner(args: &Args) -> Result<(), Failure> {
    if args.params.len() > 2 {
        return Err("--param is given more than twice; a sweep is 1-D or 2-D".into());
    }
    if args.params.len() == 2 && !args.compare.is_empty() {
        return Err("--compare overlays 1-D sweeps; drop it or sweep one parameter".into());
    }
    let overrides = Overrides {
        max_evaluations: args.max_evaluations.clone(),
        ..args.scenario.overrides(AtRole::SweepBase)
    };
    let scenario = load(&args.scenario.file, &overrides)?;
    let axes: Vec<Axis> = args
        .params
        .iter()
        .map(|spec| parse_axis(&scenario, spec))
        .collect::<Result<_, _>>()?;
    within_budget(&scenario, &axes)?;
    let base = scenario.start();
    let mut runs: Vec<(String, Sweep)> = Vec::new();
    runs.push((
        stem(&args.scenario.file),
        sweep_one(&scenario, &base, &axes)?,
    ));
    // A compared scenario takes the same resolution and budget, but its own
    // start values (`--at` names the first scenario's parameters).
    let compare_overrides = Overrides {
        at: Vec::new(),
        ..overrides.clone()
    };
    for file in &args.compare {
        let other = load(file, &compare_overrides)?;
        let other_axes = match_axes(&scenario, &other, &axes, file)?;
        within_budget(&other, &other_axes)?;
        let other_base = other.start();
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
    let evaluator = crate::cli::common::evaluator(scenario, true)?;
    let total: usize = axes.iter().map(|a| a.steps).product();
    let done = AtomicUsize::new(0);
    let progress = Mutex::new(ProgressLine::new());
    let report = |line: &mut ProgressLine, n: usize| {
        let elapsed = line.elapsed_s();
        line.update(format!(
            "{}: {n} of {total} points, {elapsed:.1} s",
            scenario.name
        ));
    };
    let sweep = crate::sweep::run_observed(&evaluator, base, axes, &|| {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Ok(mut line) = progress.lock() {
            report(&mut line, n);
        }
    })?;
    if let Ok(mut line) = progress.lock() {
        if line.is_plain() {
            let elapsed = line.elapsed_s();
            line.say(&format!(
                "{}: {total} of {total} points, {elapsed:.1} s",
                scenario.name
            ));
        }
        line.finish();
    }
    Ok(sweep)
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
            x_unit: axes[0].display_unit.clone(),
            y_unit: String::new(),
            mark_least: true,
            value: String::new(),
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
            x_unit: axes[0].display_unit.clone(),
            y_unit: axes[1].display_unit.clone(),
            mark_least: true,
            value: String::new(),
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
                format!(
                    "{} = {}",
                    a.name,
                    crate::units::show(best.s[a.param_index], &a.display_unit)
                )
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

/// Reads and checks `file` with the overrides, `--model` among them
/// (diagnostics to stderr).
fn load(file: &Path, overrides: &Overrides) -> Result<Scenario, crate::cli::common::LoadError> {
    crate::cli::common::load_scenario(file, overrides)
}

/// A sweep is a batch of evaluations: it gets the evaluation budget a
/// search of the same scenario gets (`solver { evaluations N }`, or
/// `--max-evaluations`), so that a typo in STEPS cannot run for hours.
fn within_budget(scenario: &Scenario, axes: &[Axis]) -> Result<(), String> {
    let points = axes
        .iter()
        .try_fold(1usize, |acc, a| acc.checked_mul(a.steps))
        .unwrap_or(usize::MAX);
    let budget = scenario.solver.max_evaluations;
    if points <= budget {
        return Ok(());
    }
    let steps: Vec<String> = axes.iter().map(|a| a.steps.to_string()).collect();
    Err(format!(
        "the sweep has {} points ({} steps), more than the evaluation budget of {} of `{}`; use fewer steps, or raise the budget with --max-evaluations N or `solver {{ evaluations N }}`",
        crate::check::thousands(points),
        steps.join(" x "),
        crate::check::thousands(budget),
        scenario.name
    ))
}
