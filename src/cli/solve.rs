//! The `cellc solve` command: minimises J(s) over the scenario's constraints
//! with the solver of `crate::solve`, with progress on stderr, checkpoints,
//! Ctrl-C that keeps the best point, and a table or JSON of the result.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde_json::{Map, Value, json};

use crate::check::{AtRole, Overrides};
use crate::cli::common::{ProgressLine, ScenarioArgs};
use crate::cli::external::External;
use crate::ir::{ConstraintKind, Scenario};
use crate::prob::{Evaluation, Evaluator};
use crate::report::price::{Placement, PriceOfRobustness};
use crate::report::robust::resolution;
use crate::solve::{
    Checkpoint, ContextEntry, Global, Objective, Observer, Options, Polling, Problem, Progress,
    Refine, SolveError, SolveResult, StopReason, digest,
};

/// `auto`, `on` or `off`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    Auto,
    On,
    Off,
}

/// Grids at least this large are solved coarse-to-fine by default.
pub const COARSE_TO_FINE_CELLS: usize = 200_000;

/// Find the placement s* that minimises J(s) subject to the constraints.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Print the result as one JSON object (docs/solver.md) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON result to this file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Save the search state to this file after every iteration.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Continue from a checkpoint (and keep checkpointing to it unless
    /// --checkpoint names another file).
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
    /// Project an infeasible start onto the constraints (with a warning)
    /// instead of refusing it.
    #[arg(long)]
    pub project_start: bool,
    /// Number of local searches: with the global phase, from its best N
    /// distinct sample points (default 5); without it, from the scenario's
    /// start and N - 1 points of a seeded space-filling design (default 1).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub starts: Option<u64>,
    /// Seed of the space-filling design (sample and extra starts).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The global phase (a space-filling sample before the local searches):
    /// auto turns it on for more than one free parameter (default: the
    /// scenario's `solver { global ... }`, else auto).
    #[arg(long, value_enum)]
    pub global: Option<Switch>,
    /// Points of the global phase's sample (default 10 (n + 1) for n free
    /// parameters, at most a fifth of the budget).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=65_536))]
    pub samples: Option<u64>,
    /// Coarse-to-fine: the global phase and the early iterations at a
    /// coarser resolution. auto turns it on under the consistent model for
    /// grids of 200,000 cells or more (default: the scenario's `solver {
    /// coarse ... }`, else auto).
    #[arg(long, value_enum)]
    pub coarse: Option<Switch>,
    /// The coarse cell size (default twice the scenario's).
    #[arg(long, value_name = "LENGTH")]
    pub coarse_cell: Option<String>,
    /// The coarse image size of every camera (default each camera's with
    /// every side divided by 4, at least 8 pixels; scanners and light
    /// curtains keep their beams).
    #[arg(long, value_name = "WxH")]
    pub coarse_image: Option<String>,
    /// The mesh size at which the screening local searches stop and the
    /// finalists go on (at the scenario's resolution, with coarse-to-fine);
    /// default 4 times the tolerance, at most 0.25.
    #[arg(long, value_name = "X")]
    pub switch_mesh: Option<f64>,
    /// How many of the best distinct screening results are searched on to
    /// the tolerance (default 1).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=100))]
    pub finalists: Option<u64>,
    /// Evaluation budget, 1 to 100,000,000 (default: the scenario's
    /// `solver { evaluations N }`, else 2000).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub max_evaluations: Option<String>,
    /// Final mesh size, a fraction of each parameter's range in (0, 1)
    /// (default: the scenario's `solver { mesh tolerance X }`, else 0.01).
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub tolerance: Option<String>,
    /// Threads for the poll evaluations (0: all cores). Results do not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Poll opportunistically, in chunks of BATCH points.
    #[arg(long, value_name = "BATCH", value_parser = clap::value_parser!(u64).range(1..))]
    pub opportunistic: Option<u64>,
    /// With operating conditions, do not fit the placement to each
    /// condition alone after the search (the price of robustness table:
    /// one more search per condition).
    #[arg(long)]
    pub no_price: bool,
    /// Evaluate J with an external process (a shell command) that speaks
    /// the protocol of `cellc eval --stdin`, such as a pool of workers
    /// (docs/scale.md); the result is bit-identical to a local solve.
    #[arg(long, value_name = "CMD")]
    pub evaluator: Option<String>,
}

impl Args {
    /// The command-line values that replace the file's.
    pub fn overrides(&self) -> Overrides {
        let role = if self.project_start {
            AtRole::ProjectedStart
        } else {
            AtRole::Start
        };
        Overrides {
            max_evaluations: self.max_evaluations.clone(),
            tolerance: self.tolerance.clone(),
            ..self.scenario.overrides(role)
        }
    }
}

pub fn run(args: Args) -> ExitCode {
    let scenario = match crate::cli::common::load_scenario(&args.scenario.file, &args.overrides()) {
        Ok(scenario) => scenario,
        Err(e) => {
            eprintln!("error: {e}");
            return e.exit_code();
        }
    };
    match run_inner(&args, scenario) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

/// Everything J(s) depends on besides the problem the solver sees, as
/// labelled entries for checkpoints: the model version, the resolution (cell
/// size, image sizes: readable values) and digests of the lowered IR's
/// parts (the work cell and obstacles, the occupancy priors, the robot, the
/// sensors, the objective, the parameters and constraints) and the start.
/// The IR is the scenario after every command-line override, in SI units
/// and serialised without spans, so a file reformatted or a length written
/// in other units gives the same entries, and an override that changes J
/// changes one.
pub fn scenario_context(scenario: &Scenario) -> Vec<ContextEntry> {
    fn json<T: serde::Serialize>(value: &T) -> String {
        digest(&serde_json::to_string(value).unwrap_or_default())
    }
    let cell_m = scenario.workcell.cell_m;
    let images: Vec<String> = scenario
        .sensors
        .iter()
        .map(|s| format!("{} {}x{}", s.name, s.width_px, s.height_px))
        .collect();
    // The extent without the cell size, the sensors without their image
    // sizes (and the slice widths that follow the cell): those have their
    // own entries.
    let mut extent = scenario.workcell.clone();
    extent.cell_m = 0.0;
    let sensors: Vec<crate::ir::Sensor> = scenario
        .sensors
        .iter()
        .map(|s| {
            let mut s = s.clone();
            (s.width_px, s.height_px) = (0, 0);
            if s.kind == crate::ir::SensorKind::Presence && s.slice_m == cell_m {
                s.slice_m = 0.0;
            }
            s
        })
        .collect();
    // The start has its own, readable, entry (exact, in SI units); the
    // units parameters are shown in do not change J.
    let start: Vec<String> = scenario
        .params
        .iter()
        .map(|p| {
            let unit = match crate::units::si_symbol(p.dimension) {
                "" => String::new(),
                symbol => format!(" {symbol}"),
            };
            format!("{} = {}{unit}", p.name, p.start)
        })
        .collect();
    let params: Vec<crate::ir::Param> = scenario
        .params
        .iter()
        .map(|p| crate::ir::Param {
            start: 0.0,
            display_unit: String::new(),
            ..p.clone()
        })
        .collect();
    let constraints: Vec<crate::ir::Constraint> = scenario
        .constraints
        .iter()
        .map(|c| crate::ir::Constraint {
            text: String::new(),
            ..c.clone()
        })
        .collect();
    let mut context = vec![
        ContextEntry::new(
            "model",
            format!(
                "cellc {}, cost model {}",
                env!("CARGO_PKG_VERSION"),
                crate::prob::MODEL_VERSION
            ),
        ),
        ContextEntry::new("cell size", format!("{cell_m} m")),
        ContextEntry::new("image size", images.join(", ")),
        ContextEntry::new(
            "work cell and obstacles",
            json(&(&extent, &scenario.obstacles)),
        ),
        ContextEntry::new("occupancy priors", json(&scenario.occupancy)),
        ContextEntry::new("robots", json(&scenario.robots)),
        ContextEntry::new("sensors", json(&sensors)),
        ContextEntry::new("objective", json(&scenario.objective)),
        ContextEntry::new("start", start.join(", ")),
        ContextEntry::new("parameters and constraints", json(&(&params, &constraints))),
    ];
    // (Only with conditions: a checkpoint of a scenario without any, made
    // before conditions existed, still resumes.)
    if !scenario.conditions.is_empty() {
        context.push(ContextEntry::new(
            "operating conditions",
            json(&scenario.conditions),
        ));
    }
    context
}

/// The content hash of what J depends on (every entry of
/// `scenario_context` but the start), the one `cellc eval --stdin` reports
/// with each reply.
pub fn scenario_hash(scenario: &Scenario) -> String {
    let text: Vec<String> = scenario_context(scenario)
        .into_iter()
        .filter(|e| e.what != "start")
        .map(|e| format!("{}: {}", e.what, e.value))
        .collect();
    digest(&text.join("\n"))
}

/// J(s) from the cost engine; an evaluation error is a failed evaluation.
/// Each evaluation also counts towards the progress shown, so that a long
/// iteration still shows the search is alive.
struct Cost<'a> {
    evaluator: &'a Evaluator,
    /// `--evaluator`: J from that process instead of `evaluator`.
    external: Option<&'a External>,
    status: &'a Mutex<Status>,
}

impl Objective for Cost<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        let j = match self.external {
            Some(external) => external.evaluate(s),
            None => self
                .evaluator
                .evaluate(s)
                .map(|e| e.j)
                .map_err(|e| e.to_string()),
        };
        if let Ok(mut status) = self.status.lock() {
            status.evaluations += 1;
            if let Ok(j) = j
                && status.best.is_none_or(|b| j < b)
            {
                status.best = Some(j);
            }
            status.show();
        }
        j
    }
}

/// What the progress line says: updated by the observer after each
/// iteration and by the objective after each evaluation.
struct Status {
    line: ProgressLine,
    /// The last iteration finished.
    iteration: usize,
    evaluations: usize,
    cache_hits: usize,
    best: Option<f64>,
    mesh: Option<f64>,
    /// Which search this is, when not the main one (`fitted to ... alone: `).
    prefix: String,
}

impl Status {
    fn message(&self) -> String {
        let best = self.best.map_or("-".to_string(), |v| format!("{v:.6e}"));
        let mesh = self
            .mesh
            .map_or(String::new(), |m| format!(", mesh {m:.4}"));
        let iteration = match self.iteration {
            0 => "first iteration".to_string(),
            i => format!("iteration {i}"),
        };
        format!(
            "{iteration}, evaluations {} ({} cache hits), best J {best}{mesh}, {:.1} s",
            self.evaluations,
            self.cache_hits,
            self.line.elapsed_s()
        )
    }

    /// The progress line: which search, then `message`.
    fn line_text(&self) -> String {
        format!("{}{}", self.prefix, self.message())
    }

    fn show(&mut self) {
        let text = self.line_text();
        self.line.update(text);
    }
}

fn run_inner(args: &Args, scenario: Scenario) -> Result<ExitCode, String> {
    let clock = Instant::now();
    // The overrides (`--at`, `--tolerance`, `--max-evaluations`) are in the
    // checked scenario.
    let problem = Problem::from_scenario(&scenario);
    let plan = plan(args, &scenario, &problem)?;
    let stop = Arc::new(AtomicBool::new(false));
    install_ctrlc(stop.clone());
    let Searched {
        result,
        evaluator,
        checkpoint_path,
        write_error,
    } = search(args, &scenario, &problem, &plan, &stop, None)?;
    for warning in &result.warnings {
        eprintln!("warning: {warning}");
    }
    if let Some(message) = &write_error {
        eprintln!("warning: {message}");
    }
    let evaluation = evaluator
        .evaluate(&result.best_point)
        .map_err(|e| format!("evaluating the best point: {e}"))?;
    crate::cli::common::show_diagnostics(
        &args.scenario.file,
        &crate::prob::advice::evaluation_warnings(&scenario, &evaluation),
    );
    let seconds = clock.elapsed().as_secs_f64();
    if result.best_level + 1 < result.level_evaluations.len() {
        eprintln!(
            "warning: the search stopped before it reached the scenario's resolution; s* is the coarse search's best point (J* is evaluated at the scenario's resolution)"
        );
    }
    let mut document = result_json(
        &scenario,
        &problem,
        &result,
        &evaluation,
        plan.coarse.as_ref(),
        plan.refine.map(|r| r.switch_mesh),
        seconds,
    );
    let write_out = |document: &Value| -> Result<(), String> {
        match &args.out {
            Some(path) => {
                let text = serde_json::to_string_pretty(document).unwrap_or_default();
                std::fs::write(path, text + "\n")
                    .map_err(|e| format!("writing {}: {e}", path.display()))
            }
            None => Ok(()),
        }
    };
    // The main result is on disk before the price's searches (a kill
    // during them loses nothing of it).
    write_out(&document)?;
    // The price of robustness: one more search per condition, alone.
    let price = match (
        scenario.conditions.len() >= 2 && !args.no_price,
        result.stop_reason,
    ) {
        (true, StopReason::Interrupted) => {
            eprintln!("the price of robustness is not computed: the search was interrupted");
            None
        }
        (true, _) if args.evaluator.is_some() => {
            eprintln!(
                "note: with --evaluator the conditions are not fitted alone (those searches would run here); solve each condition's scenario with --evaluator for the price of robustness"
            );
            None
        }
        (true, _) => match price_of_robustness(
            args,
            &scenario,
            &evaluator,
            &result.best_point,
            &evaluation,
            &stop,
        ) {
            Ok(price) => Some(price),
            Err(e) => {
                eprintln!("warning: the price of robustness is not computed: {e}");
                None
            }
        },
        (false, _) => None,
    };
    if let (Some(price), Some(map)) = (&price, document.as_object_mut()) {
        map.insert(
            "price_of_robustness".into(),
            serde_json::to_value(price).unwrap_or(Value::Null),
        );
        write_out(&document)?;
    }
    let output = if args.json {
        serde_json::to_string_pretty(&document).unwrap_or_default() + "\n"
    } else {
        let mut table = result_table(
            &scenario,
            &result,
            &evaluation,
            plan.coarse.as_ref(),
            seconds,
        );
        if let Some(price) = &price {
            table.push('\n');
            for line in price.text().lines() {
                table.push_str("  ");
                table.push_str(line);
                table.push('\n');
            }
        }
        table
    };
    // A closed pipe (`cellc solve f | head`) is not an error of ours.
    let _ = std::io::stdout().write_all(output.as_bytes());
    // A Ctrl-C during the price's searches is an interruption too.
    if price.as_ref().is_some_and(|p| !p.complete) {
        return Ok(ExitCode::from(130));
    }
    if result.stop_reason == StopReason::Interrupted {
        if let Some(path) = &checkpoint_path {
            eprintln!(
                "interrupted: the checkpoint {} is kept; --resume it to go on",
                path.display()
            );
        }
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// One search as the flags ask, and the evaluator at the scenario's
/// resolution. `label` names a search other than the main one (a
/// condition fitted alone): its progress says so, and it neither resumes
/// nor writes checkpoints.
struct Searched {
    result: SolveResult,
    evaluator: Evaluator,
    /// Where checkpoints went, and why one could not be written.
    checkpoint_path: Option<PathBuf>,
    write_error: Option<String>,
}

fn search(
    args: &Args,
    scenario: &Scenario,
    problem: &Problem,
    plan: &Plan,
    stop: &Arc<AtomicBool>,
    label: Option<&str>,
) -> Result<Searched, String> {
    let options = Options {
        mesh_tolerance: scenario.solver.mesh_tolerance,
        max_evaluations: scenario.solver.max_evaluations,
        polling: match args.opportunistic {
            Some(batch) => Polling::Opportunistic {
                batch: batch as usize,
            },
            None => Polling::Complete,
        },
        starts: plan.starts,
        seed: args.seed,
        global: plan.global,
        refine: plan.refine,
        threads: args.threads,
        project_start: args.project_start,
        stop: Some(stop.clone()),
        context: {
            let mut context = scenario_context(scenario);
            if let Some(coarse) = &plan.coarse {
                context.push(ContextEntry::new("coarse resolution", resolution(coarse)));
            }
            context
        },
        ..Options::default()
    };
    // A checkpoint of another run is refused before the priors are computed.
    // A condition fitted alone neither resumes nor checkpoints.
    let resume = args.resume.as_ref().filter(|_| label.is_none());
    let checkpoint = match resume {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("reading {}: {e}", path.display()))?;
            let checkpoint =
                Checkpoint::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            checkpoint
                .check_resumable(problem, &options)
                .map_err(|e| describe_error(scenario, &e))?;
            Some((path, checkpoint))
        }
        None => None,
    };
    let evaluator = crate::cli::common::evaluator(scenario, true)?;
    let status = Mutex::new(Status {
        line: ProgressLine::new(),
        iteration: 0,
        evaluations: 0,
        cache_hits: 0,
        best: None,
        mesh: None,
        prefix: label.map_or(String::new(), |l| format!("{l}: ")),
    });
    // The main search's J from `--evaluator`, when given (the coarse
    // level and the conditions fitted alone stay local: they are cheap, or
    // asked for separately).
    let external = match (&args.evaluator, label) {
        (Some(command), None) => Some(External::start(
            command,
            &scenario_hash(scenario),
            Some(stop.clone()),
        )?),
        _ => None,
    };
    let cost = Cost {
        evaluator: &evaluator,
        external: external.as_ref(),
        status: &status,
    };
    let coarse_evaluator = match &plan.coarse {
        Some(coarse) => Some(crate::cli::common::evaluator(coarse, true)?),
        None => None,
    };
    let coarse_cost = coarse_evaluator.as_ref().map(|evaluator| Cost {
        evaluator,
        external: None,
        status: &status,
    });
    let mut observer = Reporter {
        status: &status,
        checkpoint_path: match label {
            None => args.checkpoint.clone().or(args.resume.clone()),
            Some(_) => None,
        },
        write_error: None,
        evaluator_failed: external.as_ref().map(External::failed_flag),
    };
    if let Some((path, checkpoint)) = &checkpoint {
        eprintln!(
            "resuming from {} ({} iterations, {} evaluations done)",
            path.display(),
            checkpoint.iterations(),
            checkpoint.evaluations()
        );
    }
    let checkpoint = checkpoint.as_ref().map(|(_, c)| c);
    let outcome = match (&coarse_cost, checkpoint) {
        (Some(coarse), checkpoint) => crate::solve::solve_coarse_to_fine(
            problem,
            coarse,
            &cost,
            &options,
            &mut observer,
            checkpoint,
        ),
        (None, Some(checkpoint)) => {
            crate::solve::resume(problem, &cost, &options, &mut observer, checkpoint)
        }
        (None, None) => crate::solve::solve(problem, &cost, &options, &mut observer),
    };
    if let Ok(mut status) = status.lock() {
        if status.line.is_plain()
            && let Ok(result) = &outcome
        {
            let message = status.message();
            let verb = match result.stop_reason {
                StopReason::Interrupted => "interrupted",
                StopReason::EvaluationBudget => "stopped (evaluation budget spent)",
                StopReason::MeshBelowTolerance => "finished",
            };
            let line = format!("{}search {verb} at {message}", status.prefix);
            status.line.say(&line);
        }
        status.line.finish();
    }
    if let Some(failure) = external.as_ref().and_then(External::failure) {
        return Err(format!("the external evaluator failed: {failure}"));
    }
    let result = outcome.map_err(|e| describe_error(scenario, &e))?;
    // Its J at s* must be the local one, bit for bit (when s* comes from
    // the level it evaluated: a search stopped at the coarse level did not
    // ask it for s*).
    if external.is_some()
        && result.best_level + 1 == result.level_evaluations.len()
        && let Ok(local) = evaluator.evaluate(&result.best_point)
        && let Some(remote) = result.best_value
        && local.j.to_bits() != remote.to_bits()
    {
        return Err(format!(
            "the external evaluator's J at s* ({:e}) is not this machine's ({:e}): is it the same cellc ({}) on the same scenario?",
            remote,
            local.j,
            env!("CARGO_PKG_VERSION")
        ));
    }
    Ok(Searched {
        result,
        evaluator,
        checkpoint_path: observer.checkpoint_path,
        write_error: observer.write_error,
    })
}

/// The price of robustness (`report::price`): each condition fitted alone
/// by the same search as the main one (the same flags, the scenario's
/// start), and every condition's J at each of those placements and at the
/// robust s*. A Ctrl-C keeps the rows found so far.
fn price_of_robustness(
    args: &Args,
    scenario: &Scenario,
    evaluator: &Evaluator,
    s_star: &[f64],
    robust: &Evaluation,
    stop: &Arc<AtomicBool>,
) -> Result<PriceOfRobustness, String> {
    let clock = Instant::now();
    let mut price = PriceOfRobustness::new(scenario, s_star, robust);
    for (c, condition) in scenario.conditions.iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            return Ok(price);
        }
        let Some(alone) = scenario.condition(c) else {
            continue;
        };
        let problem = Problem::from_scenario(&alone);
        let plan = plan(args, &alone, &problem)?;
        let label = format!("fitted to `{}` alone", condition.name);
        let searched = search(args, &alone, &problem, &plan, stop, Some(&label))?;
        if searched.result.stop_reason == StopReason::Interrupted {
            return Ok(price);
        }
        let s = &searched.result.best_point;
        let evaluation = evaluator
            .evaluate(s)
            .map_err(|e| format!("evaluating the optimum of `{}`: {e}", condition.name))?;
        price.placements.push(Placement::new(
            scenario,
            Some(condition.name.clone()),
            s,
            &evaluation,
        ));
    }
    price.complete = true;
    eprintln!(
        "price of robustness: {} conditions fitted alone in {:.1} s",
        scenario.conditions.len(),
        clock.elapsed().as_secs_f64()
    );
    Ok(price)
}

/// The search beyond the scenario's solver settings: the local searches, the
/// global phase and the coarse scenario of coarse-to-fine.
struct Plan {
    starts: usize,
    global: Option<Global>,
    refine: Option<Refine>,
    coarse: Option<Scenario>,
}

/// Free parameters: those with a range, less one per equality.
fn free_parameters(problem: &Problem) -> usize {
    let ranged = (0..problem.dim())
        .filter(|&i| problem.upper[i] > problem.lower[i])
        .count();
    ranged.saturating_sub(problem.polytope.equalities.len())
}

/// A setting of the command line, else of the file, else auto.
fn setting(flag: Option<Switch>, file: Option<bool>) -> Switch {
    flag.unwrap_or(match file {
        Some(true) => Switch::On,
        Some(false) => Switch::Off,
        None => Switch::Auto,
    })
}

fn plan(args: &Args, scenario: &Scenario, problem: &Problem) -> Result<Plan, String> {
    let free = free_parameters(problem);
    let settings = &scenario.solver;
    let global_switch = setting(args.global, settings.global);
    let coarse_switch = setting(args.coarse, settings.coarse);
    let samples = args.samples.or(settings.samples.map(|n| n as u64));
    let budget = scenario.solver.max_evaluations;
    let sized = |samples: Option<u64>| {
        let mut global = Global::sized(free, budget);
        if let Some(n) = samples {
            global.samples = n as usize;
        }
        global
    };
    let large = scenario.workcell.n_cells() >= COARSE_TO_FINE_CELLS;
    let consistent = scenario.objective.model == crate::ir::Model::Consistent;
    let asked = args.coarse_cell.is_some() || args.coarse_image.is_some();
    let wanted = match coarse_switch {
        Switch::Off if asked => {
            return Err(
                "--coarse-cell and --coarse-image set up coarse-to-fine, which --coarse off turns off"
                    .into(),
            );
        }
        Switch::Off => false,
        Switch::On | Switch::Auto if asked || coarse_switch == Switch::On => {
            if !consistent {
                return Err(
                    "coarse-to-fine needs the consistent model: the paper's model answers differently at every resolution (docs/model.md section 10)"
                        .into(),
                );
            }
            true
        }
        _ => consistent && large && free > 0,
    };
    let global = match (global_switch, samples) {
        (Switch::Off, Some(_)) => {
            return Err(
                "--samples (or the file's `samples`) sizes the global phase, which `global off` turns off"
                    .into(),
            );
        }
        (Switch::Off, None) => None,
        (Switch::On, samples) => Some(sized(samples)),
        (Switch::Auto, Some(samples)) => Some(sized(Some(samples))),
        // On a large grid a sample point costs a full evaluation: the
        // global phase comes by default only with coarse-to-fine there.
        (Switch::Auto, None) if wanted || !large => Global::auto(free, budget),
        (Switch::Auto, None) => None,
    };
    let starts = match args.starts.or(settings.starts.map(|n| n as u64)) {
        Some(n) => n as usize,
        None if global.is_some() => Global::DEFAULT_STARTS,
        None => 1,
    };
    // Screening (the local searches stop at the switch mesh, the best go
    // on) comes with the global phase and with coarse-to-fine.
    let refine = if wanted || global.is_some() {
        let tolerance = scenario.solver.mesh_tolerance;
        let initial = Options::default().initial_mesh;
        let defaults = Refine::default_for(tolerance, initial);
        let switch_mesh = args.switch_mesh.unwrap_or(defaults.switch_mesh);
        if args.switch_mesh.is_none() && switch_mesh <= tolerance && !wanted {
            // A tolerance of a quarter of the range or more leaves no room
            // for screening: the local searches run to the tolerance.
            None
        } else {
            if !(switch_mesh > tolerance && switch_mesh <= initial) {
                let which = if args.switch_mesh.is_some() {
                    format!("--switch-mesh {switch_mesh}")
                } else {
                    format!(
                        "the default switch mesh {switch_mesh} (4 times the tolerance, at most {initial})"
                    )
                };
                return Err(format!(
                    "{which}: the switch mesh must lie above the tolerance {tolerance} and at most at {initial}; give another --switch-mesh or a smaller --tolerance, or --coarse off"
                ));
            }
            Some(Refine {
                switch_mesh,
                finalists: args.finalists.map_or(defaults.finalists, |n| n as usize),
            })
        }
    } else if args.switch_mesh.is_some() || args.finalists.is_some() {
        return Err(
            "--switch-mesh and --finalists shape the global phase and coarse-to-fine, which are both off"
                .into(),
        );
    } else {
        None
    };
    let coarse = if wanted {
        Some(coarse_scenario(args, scenario)?)
    } else {
        None
    };
    Ok(Plan {
        starts,
        global,
        refine,
        coarse,
    })
}

/// The scenario at the coarse resolution.
fn coarse_scenario(args: &Args, scenario: &Scenario) -> Result<Scenario, String> {
    let fine = scenario.workcell.cell_m;
    let cell_m = match &args.coarse_cell {
        Some(text) => crate::units::parse_quantity(text, crate::ir::Dimension::Length)
            .map_err(|e| format!("--coarse-cell: {e}"))?,
        None => 2.0 * fine,
    };
    if !(cell_m >= fine && cell_m.is_finite()) {
        return Err(format!(
            "--coarse-cell {}: the coarse cell must be at least the scenario's {}",
            crate::units::show(cell_m, "cm"),
            crate::units::show(fine, "cm")
        ));
    }
    let image = match &args.coarse_image {
        Some(text) => Some(parse_image(text).ok_or_else(|| {
            format!("--coarse-image `{text}`: WIDTHxHEIGHT expected, 1 to 20000 pixels each")
        })?),
        None => None,
    };
    Ok(scenario.clone().coarsened(cell_m, image))
}

fn parse_image(text: &str) -> Option<(u32, u32)> {
    let (w, h) = text.trim().split_once(['x', 'X'])?;
    let (w, h): (u32, u32) = (w.trim().parse().ok()?, h.trim().parse().ok()?);
    ((1..=20_000).contains(&w) && (1..=20_000).contains(&h)).then_some((w, h))
}

fn resolution_json(scenario: &Scenario) -> Value {
    let images: Map<String, Value> = scenario
        .sensors
        .iter()
        .map(|s| (s.name.clone(), json!([s.width_px, s.height_px])))
        .collect();
    json!({"cell_m": scenario.workcell.cell_m, "images": images})
}

/// The first Ctrl-C raises the stop flag (the search ends after the
/// evaluations in flight); a second one exits at once.
fn install_ctrlc(stop: Arc<AtomicBool>) {
    let _ = ctrlc::set_handler(move || {
        if stop.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping after the evaluations in flight (Ctrl-C again to quit at once)");
    });
}

/// A solver error in the scenario's words.
fn describe_error(scenario: &Scenario, error: &SolveError) -> String {
    use crate::polytope::RowOrigin;
    let row = |origin: &RowOrigin| match *origin {
        RowOrigin::Constraint(i) => scenario
            .constraints
            .get(i)
            .map_or_else(|| format!("constraint {i}"), |c| format!("`{}`", c.text)),
        RowOrigin::Lower(i) => format!("the lower bound of `{}`", scenario.params[i].name),
        RowOrigin::Upper(i) => format!("the upper bound of `{}`", scenario.params[i].name),
    };
    match error {
        SolveError::InfeasibleStart { violations } => {
            let rows: Vec<String> = violations
                .iter()
                .map(|v| {
                    let unit = match v.origin {
                        RowOrigin::Constraint(i) => scenario
                            .constraints
                            .get(i)
                            .map_or("", |c| scenario.row_unit(&c.coeffs)),
                        RowOrigin::Lower(i) | RowOrigin::Upper(i) => {
                            &scenario.params[i].display_unit
                        }
                    };
                    format!(
                        "{} (by {})",
                        row(&v.origin),
                        crate::units::show(v.amount, unit)
                    )
                })
                .collect();
            format!(
                "the start violates {}; change the start (or --at), or pass --project-start to move it onto the constraints",
                rows.join(", ")
            )
        }
        SolveError::EmptyPolytope { involved } => {
            let rows: Vec<String> = involved.iter().map(row).collect();
            format!(
                "no placement satisfies these constraints together: {}",
                rows.join(", ")
            )
        }
        SolveError::CheckpointMismatch(_) => format!(
            "{error}; resume with the scenario, --cell-size, --image-size, --at and search options of the run that wrote it, or start afresh without --resume"
        ),
        other => other.to_string(),
    }
}

/// Progress on stderr and checkpoints to a file after every iteration.
struct Reporter<'a> {
    status: &'a Mutex<Status>,
    checkpoint_path: Option<PathBuf>,
    write_error: Option<String>,
    /// Set when `--evaluator`'s process failed: its failures are not the
    /// problem's, so no checkpoint records them.
    evaluator_failed: Option<Arc<AtomicBool>>,
}

impl Observer for Reporter<'_> {
    fn progress(&mut self, progress: &Progress<'_>) {
        let e = progress.entry;
        if let Ok(mut status) = self.status.lock() {
            let first = status.iteration == 0;
            status.iteration = e.iteration;
            status.evaluations = e.evaluations;
            status.cache_hits = e.cache_hits;
            status.best = e.best_value;
            status.mesh = Some(e.mesh_size);
            if first {
                // The first line comes at once, whatever the rate.
                let text = status.line_text();
                status.line.say(&text);
            } else {
                status.show();
            }
        }
    }

    fn wants_checkpoints(&self) -> bool {
        self.checkpoint_path.is_some()
    }

    fn checkpoint(&mut self, checkpoint: &Checkpoint) {
        if self
            .evaluator_failed
            .as_ref()
            .is_some_and(|f| f.load(Ordering::SeqCst))
        {
            return;
        }
        if let Some(path) = &self.checkpoint_path
            && let Err(e) = write_atomically(path, &checkpoint.to_json())
        {
            self.write_error = Some(format!(
                "could not write the checkpoint {}: {e}",
                path.display()
            ));
        }
    }
}

/// Writes to a temporary file beside `path`, then renames it over `path`,
/// so that an interruption never leaves half a checkpoint.
fn write_atomically(path: &Path, text: &str) -> std::io::Result<()> {
    let mut temporary = path.as_os_str().to_owned();
    temporary.push(".tmp");
    let temporary = PathBuf::from(temporary);
    std::fs::write(&temporary, text)?;
    std::fs::rename(&temporary, path)
}

/// SI value -> the parameter's display unit.
fn display(scenario: &Scenario, i: usize, value: f64) -> f64 {
    crate::units::from_si(value, &scenario.params[i].display_unit)
}

/// Factor from display unit to SI of parameter i.
fn to_si(scenario: &Scenario, i: usize) -> f64 {
    crate::units::unit(&scenario.params[i].display_unit).map_or(1.0, |u| u.to_si)
}

fn named(scenario: &Scenario, s: &[f64]) -> Value {
    let mut map = Map::new();
    for (i, p) in scenario.params.iter().enumerate() {
        map.insert(p.name.clone(), json!(display(scenario, i, s[i])));
    }
    Value::Object(map)
}

/// The JSON of docs/solver.md.
pub fn result_json(
    scenario: &Scenario,
    problem: &Problem,
    result: &SolveResult,
    evaluation: &Evaluation,
    coarse: Option<&Scenario>,
    switch_mesh: Option<f64>,
    seconds: f64,
) -> Value {
    let parameters: Vec<Value> = scenario
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            json!({
                "name": p.name,
                "unit": p.display_unit,
                "lower": display(scenario, i, p.lower),
                "upper": display(scenario, i, p.upper),
                "start": display(scenario, i, problem.start[i]),
            })
        })
        .collect();
    let units = |kind: ConstraintKind| -> Vec<Value> {
        scenario
            .constraints
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| json!(scenario.row_unit(&c.coeffs)))
            .collect()
    };
    let rows = |kind: ConstraintKind| -> (Vec<Value>, Vec<Value>) {
        scenario
            .constraints
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| {
                // In display units: a_i * to_si_i, then the whole row divided
                // by the factor of its first parameter's unit, so that a row
                // over centimetres reads in centimetres (a positive scaling:
                // the same set of points).
                let factor = c
                    .coeffs
                    .iter()
                    .position(|a| *a != 0.0)
                    .map_or(1.0, |i| to_si(scenario, i));
                let coeffs: Vec<f64> = c
                    .coeffs
                    .iter()
                    .enumerate()
                    .map(|(i, a)| a * to_si(scenario, i) / factor)
                    .collect();
                (json!(coeffs), json!(c.rhs / factor))
            })
            .unzip()
    };
    let (a, b) = rows(ConstraintKind::LessEq);
    let (a_eq, b_eq) = rows(ConstraintKind::Equal);
    let history: Vec<Value> = result
        .history
        .iter()
        .map(|h| {
            json!({
                "iteration": h.iteration,
                "start": h.start,
                "level": h.level,
                "evaluations": h.evaluations,
                "cache_hits": h.cache_hits,
                "best_J": h.best_value,
                "mesh_size": h.mesh_size,
                "step": h.step,
            })
        })
        .collect();
    let starts: Vec<Value> = result
        .starts
        .iter()
        .map(|s| {
            json!({
                "start": named(scenario, &s.start_point),
                "best": named(scenario, &s.best_point),
                "J": s.best_value,
                "iterations": s.iterations,
                "level": s.level,
                "merged_into": s.merged_into,
                "finalist": s.finalist,
            })
        })
        .collect();
    json!({
        "scenario": scenario.name,
        "model": evaluation.model,
        "s_star": named(scenario, &result.best_point),
        "J_star": evaluation.j,
        "parts": crate::cli::eval::evaluation_json(scenario, evaluation),
        "sensors": evaluation.sensors,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "cache_hits": result.cache_hits,
        "failed_evaluations": result.failed_evaluations,
        "infeasible_evaluations": result.infeasible_evaluations,
        "stop_reason": result.stop_reason,
        "seconds": seconds,
        "history": history,
        "starts": starts,
        "search": {
            "samples": result.samples,
            // The first iteration at the scenario's resolution.
            "switched_at_iteration": result
                .history
                .iter()
                .find(|h| h.level == 1)
                .map(|h| h.iteration),
            "switch_mesh": switch_mesh,
            "level_evaluations": result.level_evaluations,
            "best_level": result.best_level,
            "coarse": coarse.map(resolution_json),
            "final": resolution_json(scenario),
        },
        "problem": {
            "parameters": parameters,
            "A": a,
            "b": b,
            "b_units": units(ConstraintKind::LessEq),
            "A_eq": a_eq,
            "b_eq": b_eq,
            "b_eq_units": units(ConstraintKind::Equal),
        },
        "warnings": result.warnings,
    })
}

/// The final table.
pub fn result_table(
    scenario: &Scenario,
    result: &SolveResult,
    evaluation: &Evaluation,
    coarse: Option<&Scenario>,
    seconds: f64,
) -> String {
    let mut out = String::new();
    let stop = match result.stop_reason {
        StopReason::MeshBelowTolerance => "mesh below the tolerance",
        StopReason::EvaluationBudget => "evaluation budget spent",
        StopReason::Interrupted => "interrupted (best point so far)",
    };
    out.push_str(&format!(
        "cellc solve: {} ({stop}), {} model\n\n",
        scenario.name,
        evaluation.model.label()
    ));
    out.push_str(&format!(
        "  {:<16} {:>14} {:<5} {:>12} {:>12} {:>12}\n",
        "parameter", "s*", "unit", "lower", "upper", "start"
    ));
    let start = scenario.start();
    for (i, p) in scenario.params.iter().enumerate() {
        out.push_str(&format!(
            "  {:<16} {:>14.6} {:<5} {:>12.4} {:>12.4} {:>12.4}\n",
            p.name,
            display(scenario, i, result.best_point[i]),
            p.display_unit,
            display(scenario, i, p.lower),
            display(scenario, i, p.upper),
            display(scenario, i, start[i]),
        ));
    }
    let c = &evaluation.coverage;
    out.push_str(&format!(
        "\n  J*          {:.6e}  (shadow {:.4e}, unobserved {:.4e}, penalty {:.4e})\n",
        evaluation.j, evaluation.so, evaluation.uo, evaluation.penalty
    ));
    out.push_str(&format!(
        "  coverage    clear {:.1} %, shadowed {:.1} %, unobserved {:.1} %, unviewed {:.1} % of the {}\n",
        100.0 * c.clear,
        100.0 * c.shadowed,
        100.0 * c.unobserved,
        100.0 * c.unviewed,
        crate::cli::eval::weighted_volume(evaluation.weighting)
    ));
    out.push_str(&format!(
        "  search      {} iterations, {} evaluations ({} cache hits, {} failed, {} infeasible), {} start(s), {:.1} s\n",
        result.iterations,
        result.evaluations,
        result.cache_hits,
        result.failed_evaluations,
        result.infeasible_evaluations,
        result.starts.len(),
        seconds
    ));
    if result.samples > 0 {
        let merged = result
            .starts
            .iter()
            .filter(|s| s.merged_into.is_some())
            .count();
        out.push_str(&format!(
            "  global      {} sample points, {} local search(es), {merged} stopped in a basin already explored\n",
            result.samples,
            result.starts.iter().filter(|s| !s.finalist).count(),
        ));
    }
    if let (Some(coarse), [coarse_evaluations, fine_evaluations]) =
        (coarse, result.level_evaluations.as_slice())
    {
        out.push_str(&format!(
            "  coarse      {} ({coarse_evaluations} evaluations), then {} ({fine_evaluations})\n",
            resolution(coarse),
            resolution(scenario),
        ));
    }
    let safety = crate::cli::eval::safety_text(evaluation);
    let conditions = crate::cli::eval::conditions_text(scenario, evaluation);
    for line in safety.lines().chain(conditions.lines()) {
        out.push_str("  ");
        out.push_str(line);
        out.push('\n');
    }
    out.push('\n');
    for line in crate::cli::common::sensors_text(&evaluation.sensors).lines() {
        out.push_str("  ");
        out.push_str(line);
        out.push('\n');
    }
    out
}
