//! The `cellc eval` command: J(s) and its parts for one placement, or for a
//! stream of placements on stdin (JSON lines, so that any external
//! optimiser can drive cellc as a black box), with optional per-cell
//! exports (`--out`).

use crate::cli::common::ScenarioArgs;
use crate::ir::Scenario;
use crate::prob::{CellFields, Evaluation, Evaluator};
use serde_json::{Map, Value, json};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Evaluate the cost J(s) of a placement.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Read placements as JSON lines from stdin (`{"s": {"NAME": VALUE}}`,
    /// `{"s": [VALUE, ...]}` or `{"s_si": [VALUE, ...]}`, each with an
    /// optional `"id"` that the reply echoes) and write one JSON line per
    /// input, in order. Values are numbers in each parameter's display unit
    /// (SI for `s_si`) or strings with a unit (`"40cm"`); names not given
    /// take the `--at` or start values. Every reply carries `run`: the
    /// binary's version, the scenario's content hash and the overrides
    /// (docs/scale.md).
    #[arg(long, conflicts_with = "out")]
    pub stdin: bool,
    /// Also write p_ga.npy, p_vda.npy, p_so.npy, p_uo.npy beside the priors
    /// p_obstacle.npy, p_robot.npy and grid.json (the layout of `cellc
    /// lower --out`, docs/ir.md: float64 (N,), x fastest), and fields.vtk
    /// with all six for ParaView, to this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

pub fn run(args: Args) -> ExitCode {
    crate::cli::common::run_on_scenario(&args.scenario, |scenario| run_inner(&args, scenario))
}

fn run_inner(args: &Args, scenario: &Scenario) -> Result<ExitCode, String> {
    let scenario = scenario.clone();
    let base = scenario.start();
    let evaluator = crate::cli::common::evaluator(&scenario, !args.stdin)?;
    if args.stdin {
        let stdin = std::io::stdin();
        let stdout = std::io::stdout();
        let run = run_identity(&scenario, &args.scenario);
        run_stream(&evaluator, &base, &run, stdin.lock(), stdout.lock())
            .map_err(|e| format!("writing results: {e}"))?;
        return Ok(ExitCode::SUCCESS);
    }
    let (evaluation, fields) = if args.out.is_some() {
        let (e, f) = evaluator
            .evaluate_with_fields(&base)
            .map_err(|e| e.to_string())?;
        (e, Some(f))
    } else {
        (evaluator.evaluate(&base).map_err(|e| e.to_string())?, None)
    };
    if let (Some(dir), Some(fields)) = (&args.out, &fields) {
        write_exports(dir, &evaluator, fields)
            .map_err(|e| format!("writing to {}: {e}", dir.display()))?;
    }
    crate::cli::common::show_diagnostics(
        &args.scenario.file,
        &crate::prob::advice::evaluation_warnings(&scenario, &evaluation),
    );
    if args.json {
        println!("{}", evaluation_json(&scenario, &evaluation));
    } else {
        print!("{}", evaluation_text(&scenario, &evaluation));
    }
    Ok(ExitCode::SUCCESS)
}

/// Evaluates every JSON line of `input` and writes one JSON line per
/// non-blank input line to `output`: the result, or `{"error": ...,
/// "line": N}` for a line that cannot be read or evaluated. Only a failure
/// to write ends the stream early.
/// What a stream's replies are the results of, so that shards evaluated
/// on many machines can be merged and checked: the binary's version, the
/// content hash of the scenario as checked and overridden (what J depends
/// on, as a solve's checkpoint records it: reformatting the file changes
/// nothing), and the command-line overrides as typed.
pub fn run_identity(scenario: &Scenario, args: &ScenarioArgs) -> Value {
    json!({
        "cellc": env!("CARGO_PKG_VERSION"),
        "scenario": crate::cli::solve::scenario_hash(scenario),
        "overrides": {
            "at": args.at,
            "cell_size": args.cell_size,
            "image_size": args.image_size,
            "model": args.model,
        },
    })
}

pub fn run_stream(
    evaluator: &Evaluator,
    base: &[f64],
    run: &Value,
    input: impl BufRead,
    mut output: impl Write,
) -> std::io::Result<()> {
    let scenario = evaluator.scenario();
    for (index, line) in input.lines().enumerate() {
        let line_number = index + 1;
        // The request's id, echoed whatever else the line holds.
        let id = line
            .as_ref()
            .ok()
            .and_then(|text| serde_json::from_str::<Value>(text).ok())
            .and_then(|v| v.get("id").cloned());
        let mut reply = match line {
            Err(e) => json!({ "error": format!("unreadable input: {e}"), "line": line_number }),
            Ok(text) if text.trim().is_empty() => continue,
            Ok(text) => match parse_placement(scenario, base, &text) {
                Err(message) => json!({ "error": message, "line": line_number }),
                Ok(s) => match evaluator.evaluate(&s) {
                    Ok(evaluation) => evaluation_json(scenario, &evaluation),
                    Err(e) => {
                        let mut reply = json!({ "error": e.to_string(), "line": line_number });
                        reply["detail"] = serde_json::to_value(&e).unwrap_or(Value::Null);
                        reply
                    }
                },
            },
        };
        if let Some(map) = reply.as_object_mut() {
            if let Some(id) = id {
                map.insert("id".into(), id);
            }
            map.insert("run".into(), run.clone());
        }
        writeln!(output, "{reply}")?;
        output.flush()?;
    }
    Ok(())
}

/// Parses one input line into s (SI units), starting from `base`.
pub fn parse_placement(scenario: &Scenario, base: &[f64], line: &str) -> Result<Vec<f64>, String> {
    let value: Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    // Exact SI values (what `cellc solve --evaluator` sends): no unit
    // conversion, so every bit of s arrives.
    if let Some(si) = value.get("s_si") {
        if value.get("s").is_some() {
            return Err("give either \"s\" or \"s_si\", not both".into());
        }
        let values = si
            .as_array()
            .ok_or("\"s_si\" must be an array of numbers")?;
        if values.len() != scenario.params.len() {
            return Err(format!(
                "{} values given, the scenario has {} parameters",
                values.len(),
                scenario.params.len()
            ));
        }
        return values
            .iter()
            .zip(&scenario.params)
            .map(|(v, p)| {
                v.as_f64()
                    .ok_or_else(|| format!("`{}`: {v} is not a number", p.name))
            })
            .collect();
    }
    let given = value
        .get("s")
        .ok_or("expected an object with a field \"s\" (or \"s_si\")")?;
    let mut s = base.to_vec();
    match given {
        Value::Object(map) => {
            for (name, v) in map {
                let i = scenario.param_index(name).ok_or_else(|| {
                    let known: Vec<&str> =
                        scenario.params.iter().map(|p| p.name.as_str()).collect();
                    format!(
                        "no parameter `{name}`; the scenario declares: {}",
                        known.join(", ")
                    )
                })?;
                s[i] = value_to_si(scenario, i, v)?;
            }
        }
        Value::Array(values) => {
            if values.len() != scenario.params.len() {
                return Err(format!(
                    "{} values given, the scenario has {} parameters",
                    values.len(),
                    scenario.params.len()
                ));
            }
            for (i, v) in values.iter().enumerate() {
                s[i] = value_to_si(scenario, i, v)?;
            }
        }
        _ => return Err("\"s\" must be an object of NAME: VALUE or an array of values".into()),
    }
    Ok(s)
}

/// A number in the parameter's display unit, or a string with a unit.
fn value_to_si(scenario: &Scenario, index: usize, value: &Value) -> Result<f64, String> {
    let param = &scenario.params[index];
    match value {
        Value::Number(n) => {
            let x = n
                .as_f64()
                .ok_or_else(|| format!("`{}`: {n} is not a finite number", param.name))?;
            let factor = crate::units::unit(&param.display_unit).map_or(1.0, |u| u.to_si);
            Ok(x * factor)
        }
        Value::String(text) => crate::units::parse_quantity(text, param.dimension)
            .map_err(|e| format!("`{}`: {e}", param.name)),
        _ => Err(format!(
            "`{}`: expected a number or a string such as \"40cm\"",
            param.name
        )),
    }
}

/// The parameters by name, in their display units.
fn s_display(scenario: &Scenario, s: &[f64]) -> Map<String, Value> {
    scenario
        .params
        .iter()
        .zip(s)
        .map(|(p, &v)| {
            (
                p.name.clone(),
                json!(crate::units::from_si(v, &p.display_unit)),
            )
        })
        .collect()
}

/// The JSON object of one evaluation: `J`, `so`, `uo`, `penalty`, `s`
/// (display units), `coverage`, `weighting`, `model`, `sensors`.
pub fn evaluation_json(scenario: &Scenario, evaluation: &Evaluation) -> Value {
    let mut out = json!({
        "J": evaluation.j,
        "so": evaluation.so,
        "uo": evaluation.uo,
        "penalty": evaluation.penalty,
        "s": s_display(scenario, &evaluation.s),
        "coverage": evaluation.coverage,
        "weighting": evaluation.weighting,
        "model": evaluation.model,
        "sensors": evaluation.sensors,
    });
    if !evaluation.safety.is_empty() || !evaluation.safety_unchecked.is_empty() {
        out["safety"] = json!({
            "standard": "ISO 13855",
            "guards": evaluation.safety,
            "unchecked": evaluation.safety_unchecked,
        });
    }
    if !evaluation.conditions.is_empty() {
        out["conditions"] = json!({
            "objective": scenario.objective.conditions,
            "each": evaluation.conditions,
        });
    }
    out
}

/// One line per operating condition: its weight, J and share in J (""
/// without conditions).
pub fn conditions_text(scenario: &Scenario, evaluation: &Evaluation) -> String {
    if evaluation.conditions.is_empty() {
        return String::new();
    }
    let how = match scenario.objective.conditions {
        crate::ir::ConditionObjective::Mean => "the weighted mean".to_string(),
        crate::ir::ConditionObjective::Worst => "the worst case".to_string(),
        crate::ir::ConditionObjective::Cvar(a) => format!("the CVaR at {a}"),
    };
    let mut out = format!(
        "operating conditions (J is {how} of theirs):
"
    );
    for c in &evaluation.conditions {
        out += &format!(
            "  {}: weight {}, J = {:.6e}, share in J {:.1} %{}\n",
            c.name,
            crate::check::format_number(c.weight),
            c.j,
            100.0 * c.share,
            if c.binds(evaluation.conditions.len()) {
                " (binds)"
            } else {
                ""
            }
        );
    }
    out
}

/// The ISO 13855 distances of an evaluation's scanners and light curtains,
/// one line each ("" without any).
pub fn safety_text(evaluation: &Evaluation) -> String {
    let mut out = String::new();
    if evaluation.safety.is_empty() && evaluation.safety_unchecked.is_empty() {
        return out;
    }
    out += "safety distances (ISO 13855):\n";
    for f in &evaluation.safety {
        let verdict = if f.ok() { "ok" } else { "NOT MET" };
        let what = match f.covered {
            Some(covered) if f.reach_m < f.required_m => format!(
                "scanner, fields cover {} % of the floor within S of the robot's reach, all of it up to {:.0} mm{}",
                crate::prob::standards::percent_down(covered),
                f.reach_m * 1e3,
                f.uncovered_at_m
                    .map(|p| format!(" (uncovered at ({:.2}, {:.2}) m)", p[0], p[1]))
                    .unwrap_or_default()
            ),
            Some(covered) => format!(
                "scanner, fields cover {} % of the floor within S of the robot's reach",
                crate::prob::standards::percent_down(covered)
            ),
            None => format!(
                "light curtain, {:.0} mm from the robot's reach",
                f.reach_m * 1e3
            ),
        };
        out += &format!(
            "  {}: {what}; S = {:.0} mm: {verdict}\n",
            f.sensor,
            f.required_m * 1e3
        );
        for note in &f.notes {
            out += &format!("    {note}\n");
        }
    }
    for u in &evaluation.safety_unchecked {
        out += &format!("  {}: not checked ({})\n", u.sensor, u.reason);
    }
    out
}

/// The text report of one evaluation.
pub fn evaluation_text(scenario: &Scenario, evaluation: &Evaluation) -> String {
    let mut out = String::new();
    let e = evaluation;
    out += &format!(
        "J = {:.6e}  (so {:.6e} + uo {:.6e} + penalty {:.6e})\n",
        e.j, e.so, e.uo, e.penalty
    );
    let s: Vec<String> = scenario
        .params
        .iter()
        .zip(&e.s)
        .map(|(p, &v)| format!("{} = {}", p.name, crate::units::show(v, &p.display_unit)))
        .collect();
    out += &format!("at {}\n", s.join(", "));
    let c = &e.coverage;
    let volume = match e.weighting {
        crate::lower::Weighting::Robot => {
            format!("robot-weighted volume ({:.1} cells)", c.weight_cells)
        }
        crate::lower::Weighting::Uniform => format!(
            "work cell volume ({:.1} cells; no robot, so every cell weighs 1)",
            c.weight_cells
        ),
    };
    out += &format!(
        "{volume}: clear {:.1} %, shadowed {:.1} %, unobserved {:.1} %, in no view {:.1} %\n",
        100.0 * c.clear,
        100.0 * c.shadowed,
        100.0 * c.unobserved,
        100.0 * c.unviewed
    );
    out += &format!("model: {}\n", e.model.label());
    out += &safety_text(e);
    out += &conditions_text(scenario, e);
    out += &crate::cli::common::sensors_text(&e.sensors);
    out
}

/// What the coverage figures are shares of: the robot-weighted volume, or
/// without a robot the whole work cell, every cell weighing 1.
pub fn weighted_volume(weighting: crate::lower::Weighting) -> &'static str {
    match weighting {
        crate::lower::Weighting::Robot => "robot-weighted volume",
        crate::lower::Weighting::Uniform => "work cell volume (no robot, so every cell weighs 1)",
    }
}

/// Writes the fused fields and the priors in the layout of `cellc lower
/// --out` (docs/ir.md: `grid.json`, float64 arrays of shape (N,) in cell
/// order, `p_obstacle.npy`, `p_robot.npy`), plus `p_ga.npy`, `p_vda.npy`,
/// `p_so.npy`, `p_uo.npy`, and all six fields in one VTK image file
/// `fields.vtk`. The incidence matrices are left to `cellc lower` (at the
/// paper's resolution they take gigabytes as text).
pub fn write_exports(
    dir: &Path,
    evaluator: &Evaluator,
    fields: &CellFields,
) -> std::io::Result<()> {
    use crate::report::export::{GridFile, write_json, write_npy_f64};
    std::fs::create_dir_all(dir)?;
    let grid = evaluator.grid();
    write_json(&dir.join("grid.json"), &GridFile::from(grid))?;
    let priors = evaluator.priors();
    let named: [(&str, &[f64]); 6] = [
        ("p_ga", &fields.p_ga),
        ("p_vda", &fields.p_vda),
        ("p_so", &fields.p_so),
        ("p_uo", &fields.p_uo),
        ("p_obstacle", &priors.p_obstacle),
        ("p_robot", &priors.p_robot),
    ];
    for (name, values) in named {
        write_npy_f64(&dir.join(format!("{name}.npy")), values)?;
    }
    crate::report::vtk::write_fields(&dir.join("fields.vtk"), grid, &named)
}
