//! The `cellc report` command: what a placement means for the person who
//! installs it (`report::sheet`): the mounting sheet, how good the
//! placement is and what each sensor adds, how far each parameter may move,
//! and the safety distances; as text, or as JSON (`--json`), and as one
//! self-contained HTML file (`--out`, `report::html`).

use crate::cli::common::ScenarioArgs;
use crate::ir::Scenario;
use crate::report::robust::Levels;
use crate::report::sheet::{ReportData, SearchHistory, report_data};
use std::path::PathBuf;
use std::process::ExitCode;

/// Report what a placement means: mounting sheet, quality, tolerances.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Take the placement from a result of `cellc solve --json` (its
    /// `s_star`); `--at` values still override it.
    #[arg(long, value_name = "RESULT.json")]
    pub result: Option<PathBuf>,
    /// Print the report's data as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also write the report as one self-contained HTML file (tables, the
    /// top, front and side views as SVG, the data as JSON).
    #[arg(long, value_name = "report.html")]
    pub out: Option<PathBuf>,
    /// Search the tolerances and the landscape at the scenario's
    /// resolution, not at the coarse one (slower on large grids).
    #[arg(long)]
    pub fine: bool,
}

pub fn run(args: Args) -> ExitCode {
    crate::cli::common::run_on_scenario(&args.scenario, |scenario| {
        run_inner(&args, scenario).map(|()| ExitCode::SUCCESS)
    })
}

fn run_inner(args: &Args, scenario: &Scenario) -> Result<(), String> {
    let mut s = scenario.start();
    let mut search = None;
    let mut price = None;
    if let Some(path) = &args.result {
        let result = placement_from_result(scenario, path, &args.scenario.at, &mut s)?;
        search = SearchHistory::from_result(&result);
        price = result
            .get("price_of_robustness")
            .and_then(|p| serde_json::from_value(p.clone()).ok());
    }
    let started = std::time::Instant::now();
    let evaluator = crate::cli::common::evaluator(scenario, true)?;
    // The tolerances and the landscape search at the coarse resolution of
    // `cellc solve`'s coarse-to-fine on large grids (report::robust).
    let coarse = match crate::report::robust::coarse_level(scenario) {
        Some(coarse) if !args.fine => match crate::cli::common::evaluator(&coarse, true) {
            Ok(evaluator) => Some(evaluator),
            Err(e) => {
                eprintln!(
                    "note: the coarse level cannot be evaluated ({e}); the tolerances are searched at the scenario's resolution"
                );
                None
            }
        },
        _ => None,
    };
    let levels = Levels {
        fine: &evaluator,
        coarse: coarse.as_ref(),
    };
    // One evaluation serves the data and the page.
    let (evaluation, cells) = evaluator
        .evaluate_with_fields(&s)
        .map_err(|e| e.to_string())?;
    let views = evaluator.sensor_views(&s).map_err(|e| e.to_string())?;
    let weights = evaluator.cell_weights();
    let fields = crate::report::maps::MapInputs {
        grid: evaluator.grid(),
        fields: &cells,
        views: &views,
        weights: &weights,
    };
    let data = report_data(scenario, &levels, &s, evaluation, &fields, search, price)?;
    let count = |e: &crate::prob::Evaluator| e.stats().evaluations;
    eprintln!(
        "{}: report ready in {:.1} s ({} evaluations at the scenario's resolution{})",
        scenario.name,
        started.elapsed().as_secs_f64(),
        count(&evaluator),
        coarse
            .as_ref()
            .map(|c| format!(", {} at the coarse one", count(c)))
            .unwrap_or_default()
    );
    if let Some(path) = &args.out {
        let html =
            crate::report::html::report_html(scenario, evaluator.priors(), &fields, &s, &data);
        crate::collide::cache::write_atomically(path, html.as_bytes())
            .map_err(|e| format!("writing {}: {e}", path.display()))?;
    }
    crate::cli::common::show_diagnostics(
        &args.scenario.file,
        &crate::prob::advice::evaluation_warnings(scenario, &data.evaluation),
    );
    let text = if args.json {
        serde_json::to_string_pretty(&data).map_err(|e| e.to_string())? + "\n"
    } else {
        report_text(&data)
    };
    // A closed pipe (`cellc report ... | head`) is not an error of ours.
    let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
    Ok(())
}

/// Sets the parameters a `cellc solve --json` result gives (`s_star`, in
/// each parameter's display unit), except those written with `--at`, and
/// returns the result.
fn placement_from_result(
    scenario: &Scenario,
    path: &std::path::Path,
    at: &[String],
    s: &mut [f64],
) -> Result<serde_json::Value, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
    let Some(star) = value.get("s_star").and_then(|v| v.as_object()) else {
        return Err(format!(
            "{}: no `s_star` object: give the output of `cellc solve --json`",
            path.display()
        ));
    };
    let written: Vec<&str> = at
        .iter()
        .filter_map(|a| a.split_once('=').map(|(name, _)| name.trim()))
        .collect();
    for (name, v) in star {
        let Some(i) = scenario.params.iter().position(|p| &p.name == name) else {
            return Err(format!(
                "{}: `s_star` names `{name}`, which the scenario does not declare",
                path.display()
            ));
        };
        let Some(x) = v.as_f64() else {
            return Err(format!(
                "{}: `s_star.{name}` is not a number",
                path.display()
            ));
        };
        if !written.contains(&name.as_str()) {
            let unit = &scenario.params[i].display_unit;
            s[i] = x * crate::units::unit(unit).map_or(1.0, |u| u.to_si);
        }
    }
    Ok(value)
}

/// The report for people.
pub fn report_text(data: &ReportData) -> String {
    let n = crate::check::format_number;
    let mut out = format!("cellc report: {}\n\n", data.scenario);
    out += &format!(
        "placement: {}\n\n",
        crate::report::sheet::assignments(&data.placement)
    );
    out += "mounting sheet (world frame, metres; yaw, pitch, roll as in docs/output.md)\n";
    for m in &data.mounting {
        // Rounded to the printed digits first, so that no -0.0000 shows.
        let c = |x: f64| if x.abs() < 5e-5 { 0.0 } else { x };
        let v = |x: [f64; 3]| format!("({:.4}, {:.4}, {:.4})", c(x[0]), c(x[1]), c(x[2]));
        out += &format!(
            "  {} ({} {}{})\n",
            m.sensor,
            m.kind,
            m.projection,
            m.preset
                .as_ref()
                .map(|p| format!(", preset {p}"))
                .unwrap_or_default()
        );
        out += &format!("    position      {} m\n", v(m.position_m));
        out += &format!("    optical axis  {}\n", v(m.optical_axis));
        out += &format!("    image up      {}\n", v(m.image_up));
        let [yaw, pitch, roll] = m.yaw_pitch_roll_deg;
        out += &format!("    yaw {yaw:.1} deg, pitch {pitch:.1} deg, roll {roll:.1} deg\n");
        if let Some(p) = m.look_at_m {
            out += &format!("    looks at      {} m\n", v(p));
        }
        if !m.parameters.is_empty() {
            out += &format!(
                "    parameters    {}\n",
                crate::report::sheet::assignments(&m.parameters)
            );
        }
    }
    let q = &data.quality;
    let c = &data.evaluation.coverage;
    out += &format!(
        "\nquality\n  J = {:.6e}  (so {:.6e} + uo {:.6e} + penalty {:.6e})\n",
        q.j, data.evaluation.so, data.evaluation.uo, data.evaluation.penalty
    );
    out += &format!(
        "  robot-weighted volume: clear {:.1} %, shadowed {:.1} %, unobserved {:.1} %, in no view {:.1} %\n",
        100.0 * c.clear,
        100.0 * c.shadowed,
        100.0 * c.unobserved,
        100.0 * c.unviewed
    );
    out += &format!(
        "  in view of at least one sensor {:.1} %, of at least two {:.1} %\n",
        100.0 * q.seen_by_one,
        100.0 * q.seen_by_two
    );
    for w in &q.without {
        out += &format!("  without {}: J = {:.6e} ({})\n", w.sensor, w.j, w.effect());
    }
    if !data.coverage_maps.is_empty() {
        out += "\ncoverage at the weight's quartiles of height (shares of each layer's weight)\n";
        for m in &data.coverage_maps {
            out += &format!(
                "  z = {} m ({:.1} % of the weight): clear {:.1} %, shadowed {:.1} %, unobserved {:.1} %, in no view {:.1} %\n",
                n(round4(m.z_m)),
                100.0 * m.weight_share,
                100.0 * m.clear,
                100.0 * m.shadowed,
                100.0 * m.unobserved,
                100.0 * m.unviewed
            );
        }
    }
    out += &format!(
        "\ntolerances (how far each parameter may move before J rises by 5 %; {})\n",
        data.robustness.method
    );
    for t in &data.robustness.tolerances {
        out += &format!(
            "  {} = {}: down {}, up {}\n",
            t.parameter,
            crate::report::sheet::with_unit(t.value, &t.unit),
            t.way(0),
            t.way(1)
        );
    }
    let safety = crate::cli::eval::safety_text(&data.evaluation);
    if !safety.is_empty() {
        out.push('\n');
        out += &safety;
    }
    out
}

fn round4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}
