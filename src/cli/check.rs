//! The `cellc check` command: parses and checks scenario files and reports
//! every diagnostic, then a summary of each clean file.

use crate::check::{Checked, check_file};
use crate::report::diagnostics::{Style, render_human, render_json};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// miette's graphical report and a summary.
    Human,
    /// One JSON object per line: each diagnostic, then a summary per file.
    Json,
}

/// Check scenario files: report every problem at once, or a summary.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The `.cell` files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Human)]
    pub format: Format,
    /// Width of the graphical report in columns.
    #[arg(long, default_value_t = 100)]
    pub width: usize,
}

pub fn run(args: Args) -> ExitCode {
    let mut any_error = false;
    let style = Style::for_stdout(Some(args.width));
    let mut out = String::new();
    for path in &args.files {
        let checked = check_file(path);
        any_error |= checked.has_errors();
        for d in &checked.diagnostics {
            match args.format {
                Format::Human => out.push_str(&render_human(d, &checked.sources, style)),
                Format::Json => {
                    out.push_str(&render_json(d, &checked.sources));
                    out.push('\n');
                }
            }
        }
        match args.format {
            Format::Human => out.push_str(&summary_text(&path.display().to_string(), &checked)),
            Format::Json => {
                out.push_str(&summary_json(&path.display().to_string(), &checked));
                out.push('\n');
            }
        }
        // A closed pipe (`cellc check f | head`) is not an error of ours.
        let _ = std::io::Write::write_all(&mut std::io::stdout(), out.as_bytes());
        out.clear();
    }
    if any_error {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// Counts of a checked scenario, for the summary.
fn counts(checked: &Checked) -> (usize, usize) {
    let errors = checked.diagnostics.iter().filter(|d| d.is_error()).count();
    (errors, checked.diagnostics.len() - errors)
}

pub use crate::check::thousands;

fn plural(n: usize, word: &str) -> String {
    format!("{n} {word}{}", if n == 1 { "" } else { "s" })
}

/// The human summary of one file.
pub fn summary_text(path: &str, checked: &Checked) -> String {
    let (errors, warnings) = counts(checked);
    let Some(s) = &checked.scenario else {
        return format!(
            "{path}: {} and {}\n",
            plural(errors, "error"),
            plural(warnings, "warning")
        );
    };
    let d = s.workcell.dims();
    let robot = match s.robots.as_slice() {
        [] => "no robot (every cell weighs 1)".to_string(),
        robots => robots
            .iter()
            .map(|r| format!("robot `{}` ({})", r.name, plural(r.joints.len(), "joint")))
            .collect::<Vec<_>>()
            .join(", "),
    };
    let mut text = format!(
        "{path}: ok{}\n  \"{}\": {} cells ({} x {} x {} of {} cm)\n  {}, {}, {}, {}, {}, {}\n",
        if warnings > 0 {
            format!(" with {}", plural(warnings, "warning"))
        } else {
            String::new()
        },
        s.name,
        thousands(s.workcell.n_cells()),
        d[0],
        d[1],
        d[2],
        crate::check::format_number(s.workcell.cell_m * 100.0),
        plural(s.obstacles.len(), "obstacle"),
        plural(s.occupancy.len(), "occupancy source"),
        robot,
        plural(s.sensors.len(), "sensor"),
        plural(s.params.len(), "parameter"),
        plural(s.constraints.len(), "constraint"),
    );
    text += &robot_text(s);
    text += &guards_text(s);
    text += &conditions_text(s);
    text += &model_text(s);
    text
}

/// What a robot does, in words: its sampling and its task.
fn motion_text(robot: &crate::ir::Robot) -> String {
    let sampled = match &robot.sampling {
        crate::ir::Sampling::Grid { counts } => Some(format!(
            "a grid of {} configurations",
            counts.iter().product::<usize>()
        )),
        crate::ir::Sampling::Halton { n } => Some(format!("{n} Halton configurations")),
        crate::ir::Sampling::List { configs } if configs.is_empty() => None,
        crate::ir::Sampling::List { configs } => {
            Some(plural(configs.len(), "listed configuration"))
        }
    };
    let task = robot.task.as_ref().map(|t| {
        format!(
            "the task `{}` ({}, {:.0} % of the time)",
            t.path,
            plural(t.configs.len(), "configuration"),
            100.0 * t.share
        )
    });
    match (sampled, task) {
        (Some(s), Some(t)) => format!("{s} and {t}"),
        (Some(s), None) => s,
        (None, Some(t)) => t,
        (None, None) => "no configuration".to_string(),
    }
}

/// The operating conditions, a line each: weight and operators, and the
/// robots whose motion they change.
fn conditions_text(s: &crate::ir::Scenario) -> String {
    if s.conditions.is_empty() {
        return String::new();
    }
    let how = match s.objective.conditions {
        crate::ir::ConditionObjective::Mean => "their weighted mean".to_string(),
        crate::ir::ConditionObjective::Worst => "the worst of them".to_string(),
        crate::ir::ConditionObjective::Cvar(a) => format!("their CVaR at {a}"),
    };
    let total: f64 = s.conditions.iter().map(|c| c.weight).sum();
    let mut text = format!(
        "  {}, J is {how}:\n",
        plural(s.conditions.len(), "operating condition")
    );
    for c in &s.conditions {
        let operators: Vec<&str> = c.occupancy.iter().map(|o| o.name.as_str()).collect();
        text += &format!(
            "    `{}`: {:.1} % of the time, operators {}\n",
            c.name,
            100.0 * c.weight / total,
            if operators.is_empty() {
                "none".to_string()
            } else {
                operators.join(", ")
            }
        );
        // The robots whose motion the condition changes.
        for (robot, base) in c.robots.iter().zip(&s.robots) {
            if robot.sampling != base.sampling || robot.task != base.task {
                text += &format!("      robot `{}`: {}\n", robot.name, motion_text(robot));
            }
        }
    }
    text
}

/// The scanners and light curtains, a line each, with what ISO 13855's
/// distances will use.
fn guards_text(s: &crate::ir::Scenario) -> String {
    use crate::ir::Projection;
    let n = crate::check::format_number;
    let mut text = String::new();
    for sensor in &s.sensors {
        let what = match &sensor.projection {
            Projection::Pinhole => continue,
            Projection::Fan { elevations_rad } => format!(
                "scanner `{}`: {} beams over {} deg, {}",
                sensor.name,
                sensor.width_px,
                n(sensor.fov_h_rad.to_degrees()),
                plural(elevations_rad.len(), "scan plane")
            ),
            Projection::Parallel { length_m, .. } => format!(
                "light curtain `{}`: {} beams over {} cm",
                sensor.name,
                sensor.width_px,
                n(length_m * 100.0)
            ),
        };
        let response = match sensor.response_s {
            Some(t) => format!("response {} ms", n(t * 1e3)),
            None => "no response time (its safety distance is not checked)".to_string(),
        };
        text += &format!("  {what}, {response}\n");
    }
    if !text.is_empty() {
        let stopping: Vec<String> = s
            .robots
            .iter()
            .map(|r| match r.stopping_s {
                Some(t) => format!("robot `{}` stops in {} ms", r.name, n(t * 1e3)),
                None => format!("robot `{}` has no stopping time", r.name),
            })
            .collect();
        if !stopping.is_empty() {
            text += &format!("  ISO 13855: {}\n", stopping.join(", "));
        }
    }
    text
}

/// Where a URDF robot and its task came from, a line each.
fn robot_text(s: &crate::ir::Scenario) -> String {
    let mut text = String::new();
    for r in &s.robots {
        text += &one_robot_text(r);
    }
    text
}

fn one_robot_text(r: &crate::ir::Robot) -> String {
    let mut text = String::new();
    if let Some(u) = &r.urdf {
        let meshes = r
            .bodies
            .iter()
            .filter(|b| {
                matches!(
                    b,
                    crate::ir::Body::Attached {
                        shape: crate::ir::Shape::Mesh { .. },
                        ..
                    }
                )
            })
            .count();
        text += &format!(
            "  robot `{}` from {}: {}, {} {} ({} of them {})",
            r.name,
            u.path,
            plural(u.links.len(), "link"),
            r.bodies.len(),
            if r.bodies.len() == 1 {
                "collision body"
            } else {
                "collision bodies"
            },
            meshes,
            if meshes == 1 { "a mesh" } else { "meshes" }
        );
        if u.missing_visual > 0 {
            text += &format!(
                "; {} not found (not needed)",
                plural(u.missing_visual, "visual mesh")
            );
        }
        text += "\n";
    }
    if let Some(t) = &r.task {
        text += &format!(
            "  task {}: {} over {} s, {}% of the robot's time\n",
            t.path,
            plural(t.configs.len(), "configuration"),
            crate::check::format_number(t.duration_s),
            crate::check::format_number(t.share * 100.0)
        );
    }
    text
}

/// The model in force and its constants, with where each comes from
/// (written in the file, or a default).
fn model_text(s: &crate::ir::Scenario) -> String {
    use crate::ir::{Model, SensorKind};
    let cm = |m: f64| format!("{} cm", crate::check::format_number(m * 100.0));
    let origin = |written: bool, default: &str| {
        if written {
            String::new()
        } else {
            format!(" ({default})")
        }
    };
    let objective = &s.objective;
    let mut text = format!("  model: {}", objective.model_label());
    if objective.model == Model::Paper {
        text += "; the paper's model read literally: its J moves with the cell and image sizes";
        text += "\n";
        return text;
    }
    let mut parts = Vec::new();
    for o in &s.occupancy {
        parts.push(format!(
            "`{}` {} thick{}",
            o.name,
            cm(o.thickness_m),
            origin(o.thickness_span.is_some(), "default")
        ));
    }
    for r in &s.robots {
        let name = if s.robots.len() > 1 {
            format!("robot `{}`", r.name)
        } else {
            "robot".to_string()
        };
        parts.push(format!(
            "{name} {} thick{}",
            cm(r.thickness_m),
            origin(r.thickness_span.is_some(), "mean of its links")
        ));
    }
    for sensor in s.sensors.iter().filter(|x| x.kind == SensorKind::Presence) {
        parts.push(format!(
            "`{}` slices {}{}",
            sensor.name,
            cm(sensor.slice_m),
            origin(sensor.slice_declared, "default")
        ));
    }
    if !parts.is_empty() {
        text += ": ";
        text += &parts.join(", ");
    }
    text += "\n";
    text
}

/// The JSON summary of one file (`type` "summary").
pub fn summary_json(path: &str, checked: &Checked) -> String {
    let (errors, warnings) = counts(checked);
    let mut v = serde_json::json!({
        "type": "summary",
        "file": path,
        "ok": checked.scenario.is_some(),
        "errors": errors,
        "warnings": warnings,
    });
    if let Some(s) = &checked.scenario {
        v["name"] = s.name.clone().into();
        v["cells"] = s.workcell.n_cells().into();
        v["dims"] = serde_json::json!(s.workcell.dims());
        v["obstacles"] = s.obstacles.len().into();
        v["occupancy"] = s.occupancy.len().into();
        v["sensors"] = s.sensors.len().into();
        v["parameters"] = s.params.len().into();
        v["constraints"] = s.constraints.len().into();
        v["model"] = serde_json::to_value(s.objective.model_info()).unwrap_or_default();
        v["thickness_m"] = serde_json::json!({
            "occupancy": s
                .occupancy
                .iter()
                .map(|o| serde_json::json!({
                    "name": o.name,
                    "value": o.thickness_m,
                    "default": o.thickness_span.is_none(),
                }))
                .collect::<Vec<_>>(),
            "robots": s.robots.iter().map(|r| serde_json::json!({
                "name": r.name,
                "value": r.thickness_m,
                "default": r.thickness_span.is_none(),
            })).collect::<Vec<_>>(),
        });
    }
    v.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousands_separators() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(836_381), "836,381");
        assert_eq!(thousands(4_008_005_001), "4,008,005,001");
    }

    #[test]
    fn summaries_name_the_counts() {
        let text =
            "workcell \"w\" { extent x 0 m .. 1 m, y 0 m .. 1 m, z 0 m .. 1 m; cell 10 cm }\n";
        let checked = crate::check::check_source("w.cell", text);
        let summary = summary_text("w.cell", &checked);
        // The one warning: without a robot every cell weighs 1.
        assert!(
            summary.starts_with("w.cell: ok with 1 warning\n"),
            "{summary}"
        );
        assert!(
            summary.contains("no robot (every cell weighs 1)"),
            "{summary}"
        );
        assert!(
            summary.contains("1,331 cells (11 x 11 x 11 of 10 cm)"),
            "{summary}"
        );
        assert!(summary.contains("  model: consistent\n"), "{summary}");
        let with_robot = crate::check::check_file(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenarios/paper/literal/b-two-sensors.cell"
        )));
        let text = summary_text("b.cell", &with_robot);
        assert!(
            text.contains("model: paper (union); the paper's model"),
            "{text}"
        );
        let mut consistent = with_robot.clone();
        if let Some(s) = consistent.scenario.take() {
            consistent.scenario =
                Some(s.with_model(crate::ir::Model::Consistent, crate::ir::Aggregate::Union));
        }
        let text = summary_text("b.cell", &consistent);
        assert!(
            text.contains("model: consistent: `operator` 30 cm thick (default), robot 14 cm thick (mean of its links), `presence_cam` slices 2 cm (default)"),
            "{text}"
        );
        let json: serde_json::Value =
            serde_json::from_str(&summary_json("w.cell", &checked)).unwrap();
        assert_eq!(json["cells"], 1331);
        assert_eq!(json["ok"], true);
        let bad = crate::check::check_source("b.cell", "param a in 0 .. 1\n");
        assert_eq!(
            summary_text("b.cell", &bad),
            "b.cell: 1 error and 1 warning\n"
        );
    }
}
