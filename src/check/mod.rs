//! Stage 2: spanned AST -> validated scenario IR (`crate::ir`), with every semantic diagnostic.
//!
//! `check_file` reads a file (and the files it `use`s), parses each with
//! `crate::syntax`, and checks the items together. The checker never stops
//! at the first problem: every item is checked, every problem becomes a
//! `Diagnostic`, and the IR is returned only when there is no error.
//! Warnings do not block the IR.

mod codes;
mod conditions;
mod convex;
mod extent;
mod load;
mod meshes;
mod mounts;
mod objective;
mod overrides;
mod params;
mod post;
mod presets;
mod robot;
mod robot_links;
mod samples;
mod scene;
mod sensor;
mod task;
mod urdf;
mod values;
mod views;
mod weights;

pub use codes::ALL as CODES;
pub use overrides::{AtRole, COMMAND_LINE, Overrides};
pub use post::{MAX_LOWERING_BYTES, lowering_bytes};
pub use presets::{Beams, PRESETS, Preset};
pub use urdf::set_package_path;

use crate::diag::{Diagnostic, SourceFile, Sources};
use crate::ir::{self, Scenario, Span};
use crate::syntax::ast;
use load::Loader;
use std::collections::HashMap;
use std::path::Path;

/// The outcome of checking one scenario file: the IR when there is no
/// error, every diagnostic (errors and warnings), and the source texts the
/// spans refer to.
#[derive(Debug, Clone)]
pub struct Checked {
    pub scenario: Option<Scenario>,
    pub diagnostics: Vec<Diagnostic>,
    pub sources: Sources,
}

impl Checked {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }

    /// The errors, `code: message` each (for tests and tools that only
    /// need to know what went wrong).
    pub fn error_lines(&self) -> Vec<String> {
        self.diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(|d| format!("{}: {}", d.code, d.message))
            .collect()
    }

    /// The scenario, or the errors that kept it from being built.
    pub fn into_scenario(self) -> Result<Scenario, Vec<String>> {
        let errors = self.error_lines();
        match self.scenario {
            Some(scenario) if errors.is_empty() => Ok(scenario),
            _ => Err(errors),
        }
    }
}

/// Files larger than this are refused: spans are 32-bit, and no scenario
/// needs more.
pub const MAX_FILE_BYTES: usize = 256 << 20;
/// How deep `use` may nest.
pub(crate) const MAX_USE_DEPTH: usize = 16;
/// The largest evaluation budget (`solver { evaluations N }`,
/// `--max-evaluations N`).
pub const MAX_EVALUATIONS: u64 = 100_000_000;

/// Reads, parses and checks a scenario file (and the files it `use`s).
pub fn check_file(path: &Path) -> Checked {
    check_file_with(path, &Overrides::default())
}

/// `check_file` with command-line values in place of the file's: each is
/// checked like the value it replaces and applied before the
/// whole-scenario checks (memory, start, feasibility), so that an override
/// meets the file's limits. Their diagnostics point into one more source,
/// `COMMAND_LINE`, the last of `Checked::sources`.
pub fn check_file_with(path: &Path, overrides: &Overrides) -> Checked {
    let label = path.display().to_string();
    let mut loader = Loader::default();
    // The main file counts as loaded, so that a `use` of itself is a no-op.
    loader
        .seen
        .push(std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()));
    match load::read_regular_file(path) {
        Ok(bytes) => loader.load_bytes(label, path.parent().map(Path::to_path_buf), bytes, None, 0),
        Err(e) => {
            loader.sources.files.push(SourceFile {
                path: label.clone(),
                text: String::new(),
            });
            loader.diagnostics.push(
                Diagnostic::error(
                    codes::IO,
                    format!("cannot read `{label}`: {e}"),
                    Span::default(),
                    "",
                )
                .with_help("check the path and the file's permissions"),
            );
        }
    }
    loader.finish(overrides)
}

/// Parses and checks in-memory text, as if read from `path_label` (`use`
/// paths are resolved next to it). For the language server and the tests.
pub fn check_source(path_label: &str, text: &str) -> Checked {
    let mut loader = Loader::default();
    let label_path = Path::new(path_label);
    loader
        .seen
        .push(std::fs::canonicalize(label_path).unwrap_or_else(|_| label_path.to_path_buf()));
    let dir = label_path.parent().map(Path::to_path_buf);
    loader.load_bytes(
        path_label.to_string(),
        dir,
        text.as_bytes().to_vec(),
        None,
        0,
    );
    loader.finish(&Overrides::default())
}

/// Applies command-line overrides to a scenario that is already checked
/// (built in code, or checked before), and runs the whole-scenario checks
/// again on the result. The diagnostics' spans point into the scenario's
/// own files where it has spans (not in the returned sources) and into the
/// `COMMAND_LINE` source, the only one returned.
pub fn check_overrides(scenario: Scenario, overrides: &Overrides) -> Checked {
    let mut checker = Checker::default();
    for (i, p) in scenario.params.iter().enumerate() {
        let span = p.span.unwrap_or_default();
        checker.param_index.insert(p.name.clone(), i);
        checker.param_spans.push(ParamSpans {
            name: span,
            lower: span,
            upper: span,
            start: None,
            start_ok: true,
        });
        checker.param_used.push(true);
    }
    checker.params = scenario.params.clone();
    let mut sources = Sources::default();
    // Spans of the scenario's own files keep their indices; the command
    // line comes after them.
    let file = scenario.files.len().max(1) as u32;
    for index in 0..file {
        sources.files.push(SourceFile {
            path: scenario
                .files
                .get(index as usize)
                .cloned()
                .unwrap_or_default(),
            text: String::new(),
        });
    }
    let placed = overrides.place(file);
    sources.files.push(SourceFile {
        path: COMMAND_LINE.to_string(),
        text: placed.text.clone(),
    });
    checker.overrides = Some((overrides.clone(), placed));
    let scenario = checker.apply_overrides(scenario);
    checker.post_checks(&scenario);
    let diagnostics = checker.diagnostics;
    let has_errors = diagnostics.iter().any(Diagnostic::is_error);
    Checked {
        scenario: (!has_errors).then_some(scenario),
        diagnostics,
        sources,
    }
}

/// The state of one check: diagnostics so far and the declared parameters,
/// which every other item may refer to.
#[derive(Default)]
pub struct Checker {
    diagnostics: Vec<Diagnostic>,
    params: Vec<ir::Param>,
    /// Spans of each parameter's lower bound, upper bound and start value.
    param_spans: Vec<ParamSpans>,
    param_index: HashMap<String, usize>,
    param_used: Vec<bool>,
    /// Parameters whose declaration was wrong or did not parse (reported).
    poisoned_params: std::collections::HashSet<String>,
    /// Blocks with a statement that did not parse (see `ast::File`).
    broken_blocks: Vec<Span>,
    /// Where each sensor's mount, orientation and range are written, by
    /// sensor name.
    sensor_spans: HashMap<String, SensorSpans>,
    /// A missing item may only have failed to parse: do not report it again.
    had_parse_errors: bool,
    /// Reading or parsing the files gave errors (an item may be missing
    /// because of them).
    had_load_errors: bool,
    /// Where the robot's parts are written, for the checks of its samples.
    robot_spans: samples::RobotSpans,
    /// Where each checked robot's parts are written, by robot.
    all_robot_spans: Vec<samples::RobotSpans>,
    /// The robots whose motion a condition changes: (condition, robot,
    /// where the condition's `robot` block is), for the checks of their
    /// samples.
    condition_motions: Vec<(usize, usize, Span)>,
    /// Whether the files declare a robot (which may have had errors).
    robot_written: bool,
    /// Where the objective's `eps` is written.
    eps_span: Option<Span>,
    /// Where each occupancy source's distribution and height band are
    /// written, by name.
    occupancy_spans: HashMap<String, (Span, Option<Span>)>,
    /// The command-line values to apply, and their place in the
    /// `<command line>` source.
    overrides: Option<(Overrides, overrides::Placed)>,
    /// The overrides applied, for the labels of the whole-scenario checks.
    applied: overrides::Applied,
    /// The path of each source file (`Span::file` indexes it), to read the
    /// files a scenario names (meshes, URDF, tasks) relative to it.
    source_paths: Vec<String>,
}

/// Where a sensor's parts are written.
#[derive(Debug, Clone, Copy)]
struct SensorSpans {
    /// The `mount` statement.
    mount: Span,
    /// The `look` (or `pan ... tilt`) statement.
    look: Span,
    /// The `range` statement, or the `preset` that gave the range; `None`
    /// for a presence sensor's default range.
    range: Option<Span>,
}

#[derive(Debug, Clone, Copy)]
struct ParamSpans {
    name: Span,
    lower: Span,
    upper: Span,
    start: Option<Span>,
    start_ok: bool,
}

impl Checker {
    pub fn push(&mut self, diagnostic: Diagnostic) {
        self.diagnostics.push(diagnostic);
    }

    /// Keeps the first of a field written several times in a block and
    /// reports the others.
    pub fn once<T>(&mut self, slot: &mut Option<(T, Span)>, value: T, span: Span, what: &str) {
        match slot {
            Some((_, first)) => {
                let first = *first;
                self.push(
                    Diagnostic::error(
                        codes::DUPLICATE_FIELD,
                        format!("{what} is written twice"),
                        span,
                        "written again here",
                    )
                    .with_secondary(first, "first written here")
                    .with_help("keep one of them"),
                );
            }
            None => *slot = Some((value, span)),
        }
    }

    /// Reports a required field that is missing from a block.
    pub fn missing(&mut self, block: Span, what: &str, example: &str) {
        if self.broken_blocks.contains(&block) {
            return; // the field may be the statement that did not parse
        }
        let head = Span {
            end: block.start.saturating_add(1).min(block.end),
            ..block
        };
        self.push(
            Diagnostic::error(
                codes::MISSING_FIELD,
                format!("{what} is missing"),
                head,
                "in this block",
            )
            .with_help(format!("add it, for example `{example}`")),
        );
    }

    /// Reports names declared twice among `names`.
    fn duplicates<'a>(
        &mut self,
        names: impl IntoIterator<Item = &'a ast::Spanned<String>>,
        kind: &str,
    ) {
        let mut first: HashMap<&str, Span> = HashMap::new();
        for name in names {
            if let Some(&earlier) = first.get(name.value.as_str()) {
                self.push(
                    Diagnostic::error(
                        codes::DUPLICATE_NAME,
                        format!("{kind} `{}` is declared twice", name.value),
                        name.span,
                        "declared again here",
                    )
                    .with_secondary(earlier, "first declared here")
                    .with_help(format!(
                        "rename one of them; every {kind} needs its own name"
                    )),
                );
            } else {
                first.insert(&name.value, name.span);
            }
        }
    }

    /// Checks every item and assembles the scenario (when the parts needed
    /// for it exist; errors elsewhere still get reported).
    fn scenario(
        &mut self,
        items: &[ast::Item],
        main_name: &str,
        sources: &Sources,
    ) -> Option<Scenario> {
        self.source_paths = sources.files.iter().map(|f| f.path.clone()).collect();
        let mut workcells = Vec::new();
        let mut obstacles = Vec::new();
        let mut occupancies = Vec::new();
        let mut robots = Vec::new();
        let mut param_items = Vec::new();
        let mut constraints = Vec::new();
        let mut sensors = Vec::new();
        let mut objectives = Vec::new();
        let mut solvers = Vec::new();
        let mut condition_items = Vec::new();
        for item in items {
            match item {
                ast::Item::Use(_) => {}
                ast::Item::Workcell(w) => workcells.push(w),
                ast::Item::Obstacle(o) => obstacles.push(o),
                ast::Item::Occupancy(o) => occupancies.push(o),
                ast::Item::Robot(r) => robots.push(r),
                ast::Item::Param(p) => param_items.push(p),
                ast::Item::Constraint(c) => constraints.push(c),
                ast::Item::Sensor(s) => sensors.push(s),
                ast::Item::Objective(o) => objectives.push(o),
                ast::Item::Solver(s) => solvers.push(s),
                ast::Item::Condition(c) => condition_items.push(c),
            }
        }
        self.duplicates(param_items.iter().map(|p| &p.name), "parameter");
        self.duplicates(sensors.iter().map(|s| &s.name), "sensor");
        self.duplicates(
            obstacles
                .iter()
                .map(|o| &o.name)
                .chain(occupancies.iter().map(|o| &o.name)),
            "obstacle or occupancy",
        );
        self.declare_params(&param_items);

        let workcell = match workcells.as_slice() {
            [] if self.had_parse_errors => None,
            [] => {
                let main_text_len = sources.files.first().map_or(0, |f| f.text.len());
                let end = if main_text_len > 0 { 1 } else { 0 };
                self.push(
                    Diagnostic::error(codes::MISSING_WORKCELL, "the scenario has no work cell", Span { file: 0, start: 0, end }, "")
                        .with_help("add `workcell { extent x 0 cm .. 270 cm, y 0 cm .. 270 cm, z 0 cm .. 300 cm; cell 3 cm }`"),
                );
                None
            }
            [first, rest @ ..] => {
                for extra in rest {
                    self.push(
                        Diagnostic::error(
                            codes::DUPLICATE_NAME,
                            "a second work cell",
                            extra.span,
                            "declared again here",
                        )
                        .with_secondary(first.span, "first declared here")
                        .with_help("a scenario has one work cell"),
                    );
                }
                self.workcell(first)
            }
        };
        let ir_obstacles: Vec<ir::Obstacle> =
            obstacles.iter().flat_map(|o| self.obstacle(o)).collect();
        let occupancy: Vec<ir::Occupancy> = occupancies
            .iter()
            .filter_map(|o| self.occupancy(o))
            .collect();
        self.robot_written = !robots.is_empty();
        self.duplicates(robots.iter().map(|r| &r.name), "robot");
        let scene = robot::SceneNames {
            obstacle_items: &obstacles,
            occupancy_items: &occupancies,
            obstacles: &ir_obstacles,
        };
        let mut ir_robots = Vec::new();
        let mut robots_ok = true;
        for r in &robots {
            self.robot_spans = samples::RobotSpans::default();
            match self.robot(r, &scene) {
                Some(robot) => {
                    ir_robots.push(robot);
                    self.all_robot_spans
                        .push(std::mem::take(&mut self.robot_spans));
                }
                None => robots_ok = false,
            }
        }
        let robot_items = robots;
        // A robot with errors is not silently left out.
        let robots = if robots_ok { ir_robots } else { Vec::new() };
        let cell_m = workcell.as_ref().map_or(0.03, |w: &ir::Workcell| w.cell_m);
        // The objective first: the model decides a presence sensor's default
        // slice width.
        let objective = self.objective(&objectives);
        let sensors: Vec<ir::Sensor> = sensors
            .iter()
            .filter_map(|s| self.sensor(s, cell_m, objective.model))
            .collect();
        let constraints: Vec<ir::Constraint> = constraints
            .iter()
            .filter_map(|c| self.constraint(c))
            .collect();
        let solver = self.solver(&solvers);
        let conditions = self.conditions(
            &condition_items,
            &occupancies,
            &occupancy,
            &robot_items,
            &robots,
        );
        if conditions.is_empty()
            && condition_items.is_empty()
            && !objective.conditions.is_mean()
            && let Some(span) = objective.span
        {
            self.push(
                Diagnostic::warning(
                    codes::NOT_APPLICABLE,
                    "`conditions` combines operating conditions, and the scenario declares none",
                    span,
                    "this objective",
                )
                .with_help("declare them with `condition NAME { weight W; operators ... }` (docs/language.md, \"Operating conditions\"), or leave `conditions` out"),
            );
        }
        self.report_unused_params();

        let workcell = workcell?;
        let name = workcells
            .first()
            .and_then(|w| w.name.as_ref().map(|n| n.value.clone()))
            .unwrap_or_else(|| {
                Path::new(main_name)
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            });
        let scenario = Scenario {
            name,
            files: sources.files.iter().map(|f| f.path.clone()).collect(),
            workcell,
            obstacles: ir_obstacles,
            occupancy,
            robots,
            sensors,
            params: self.params.clone(),
            constraints,
            objective,
            solver,
            conditions,
        };
        // These checks also run when other parts have errors, so that every
        // problem shows at once: parts with errors are left out of the
        // scenario, which can only hide problems, never invent them. The
        // scenario itself is dropped when there is any error. Command-line
        // overrides are applied first, so that they meet the same checks.
        let scenario = self.apply_overrides(scenario);
        self.post_checks(&scenario);
        Some(scenario)
    }
}

/// `did you mean `x1`?` when a candidate is close enough to `name` to be
/// a likely typo (the help of an unknown name; the caller says what else
/// to write when none is).
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    closest(name, candidates).map(|c| format!("did you mean `{c}`?"))
}

/// The help of an unknown name among `known`: "did you mean" a close one,
/// else `none` when there is nothing to choose from, else the list after
/// `listed` ("the robots are").
pub fn unknown_name_help(name: &str, known: &[&str], none: &str, listed: &str) -> String {
    did_you_mean(name, known.iter().copied()).unwrap_or_else(|| {
        if known.is_empty() {
            none.to_string()
        } else {
            format!("{listed} {}", known.join(", "))
        }
    })
}

/// The candidate closest to `name` by edit distance, if close enough to be
/// a likely typo.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().take(64).collect();
    let b: Vec<char> = b.chars().take(64).collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut prev = row[0];
        row[0] = i;
        for j in 1..=b.len() {
            let cur = row[j];
            row[j] = (prev + usize::from(a[i - 1] != b[j - 1]))
                .min(row[j] + 1)
                .min(row[j - 1] + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// `1,234,567`.
pub fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// A number without trailing zeros (`3`, `2.5`), for summaries.
pub fn format_number(v: f64) -> String {
    let text = format!("{v:.6}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests;
