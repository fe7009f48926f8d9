//! Stage 2: spanned AST -> validated scenario IR (`crate::ir`), with every semantic diagnostic.
//!
//! `check_file` reads a file (and the files it `use`s), parses each with
//! `crate::syntax`, and checks the items together. The checker never stops
//! at the first problem: every item is checked, every problem becomes a
//! `Diagnostic`, and the IR is returned only when there is no error.
//! Warnings do not block the IR.

mod codes;
mod params;
mod post;
mod presets;
mod robot;
mod scene;
mod sensor;
mod values;

pub use codes::ALL as CODES;
pub use presets::PRESETS;

use crate::diag::{Diagnostic, SourceFile, Sources};
use crate::ir::{self, Scenario, Span};
use crate::syntax::{self, ast};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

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
}

/// Files larger than this are refused: spans are 32-bit, and no scenario
/// needs more.
pub const MAX_FILE_BYTES: usize = 256 << 20;
/// How deep `use` may nest.
const MAX_USE_DEPTH: usize = 16;

/// Reads, parses and checks a scenario file (and the files it `use`s).
pub fn check_file(path: &Path) -> Checked {
    let label = path.display().to_string();
    let mut loader = Loader::default();
    match std::fs::read(path) {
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
    loader.finish()
}

/// Parses and checks in-memory text, as if read from `path_label` (`use`
/// paths are resolved next to it). For the language server and the tests.
pub fn check_source(path_label: &str, text: &str) -> Checked {
    let mut loader = Loader::default();
    let dir = Path::new(path_label).parent().map(Path::to_path_buf);
    loader.load_bytes(
        path_label.to_string(),
        dir,
        text.as_bytes().to_vec(),
        None,
        0,
    );
    loader.finish()
}

/// Reads files and collects their items, following `use`.
#[derive(Default)]
struct Loader {
    sources: Sources,
    items: Vec<ast::Item>,
    diagnostics: Vec<Diagnostic>,
    /// Canonical paths already loaded, to break cycles and repeats.
    seen: Vec<PathBuf>,
}

impl Loader {
    fn load_bytes(
        &mut self,
        label: String,
        dir: Option<PathBuf>,
        bytes: Vec<u8>,
        used_at: Option<Span>,
        depth: usize,
    ) {
        let file = self.sources.files.len() as u32;
        if bytes.len() > MAX_FILE_BYTES {
            self.sources.files.push(SourceFile {
                path: label.clone(),
                text: String::new(),
            });
            let d = Diagnostic::error(
                codes::TOO_LARGE_FILE,
                format!(
                    "`{label}` has {} bytes; cellc reads files of at most {} MiB",
                    bytes.len(),
                    MAX_FILE_BYTES >> 20
                ),
                Span {
                    file,
                    start: 0,
                    end: 0,
                },
                "",
            );
            self.diagnostics.push(d);
            return;
        }
        let text = match String::from_utf8(bytes) {
            Ok(text) => text,
            Err(e) => {
                let valid = e.utf8_error().valid_up_to();
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                // The lossy text keeps the valid prefix byte for byte, so the
                // span points at the replacement character.
                let end = text[valid..]
                    .chars()
                    .next()
                    .map_or(valid, |c| valid + c.len_utf8());
                self.sources.files.push(SourceFile {
                    path: label.clone(),
                    text,
                });
                self.diagnostics.push(
                    Diagnostic::error(
                        codes::NOT_UTF8,
                        format!("`{label}` is not UTF-8 text (invalid byte at offset {valid})"),
                        Span {
                            file,
                            start: valid as u32,
                            end: end as u32,
                        },
                        "not UTF-8",
                    )
                    .with_help("save the file as UTF-8"),
                );
                return;
            }
        };
        let (parsed, diagnostics) = syntax::parse(file, &text);
        self.sources.files.push(SourceFile { path: label, text });
        self.diagnostics.extend(diagnostics);
        let _ = used_at;
        for item in parsed.items {
            if let ast::Item::Use(path) = &item {
                self.follow_use(path, dir.as_deref(), depth);
            }
            self.items.push(item);
        }
    }

    fn follow_use(&mut self, path: &ast::Spanned<String>, dir: Option<&Path>, depth: usize) {
        let target = match dir {
            Some(d) => d.join(&path.value),
            None => PathBuf::from(&path.value),
        };
        if depth + 1 > MAX_USE_DEPTH {
            self.diagnostics.push(
                Diagnostic::error(
                    codes::USE_FAILED,
                    format!("`use` nests more than {MAX_USE_DEPTH} files deep"),
                    path.span,
                    "too deep",
                )
                .with_help("flatten the chain of `use`d files"),
            );
            return;
        }
        let canonical = std::fs::canonicalize(&target).unwrap_or_else(|_| target.clone());
        if self.seen.contains(&canonical) {
            // Already loaded (a cycle or a diamond): its items are in.
            return;
        }
        match std::fs::read(&target) {
            Ok(bytes) => {
                self.seen.push(canonical);
                let label = target.display().to_string();
                let next_dir = target.parent().map(Path::to_path_buf);
                self.load_bytes(label, next_dir, bytes, Some(path.span), depth + 1);
            }
            Err(e) => self.diagnostics.push(
                Diagnostic::error(
                    codes::USE_FAILED,
                    format!("cannot read `{}`: {e}", target.display()),
                    path.span,
                    "used here",
                )
                .with_help("`use` paths are relative to the file that contains them"),
            ),
        }
    }

    fn finish(mut self) -> Checked {
        let main_name = self
            .sources
            .files
            .first()
            .map(|f| f.path.clone())
            .unwrap_or_default();
        let mut checker = Checker::default();
        let unreadable = self
            .diagnostics
            .iter()
            .any(|d| [codes::IO, codes::NOT_UTF8, codes::TOO_LARGE_FILE].contains(&d.code));
        checker.had_parse_errors = self.diagnostics.iter().any(|d| d.code == codes::PARSE);
        let scenario = if self.sources.files.is_empty() || unreadable {
            None
        } else {
            checker.scenario(&self.items, &main_name, &self.sources)
        };
        self.diagnostics.extend(checker.diagnostics);
        let mut diagnostics = self.diagnostics;
        diagnostics.sort_by_key(|d| {
            (
                d.primary.span.file,
                d.primary.span.start,
                d.primary.span.end,
            )
        });
        let has_errors = diagnostics.iter().any(Diagnostic::is_error);
        Checked {
            scenario: if has_errors { None } else { scenario },
            diagnostics,
            sources: self.sources,
        }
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
    /// Parameters whose declaration was wrong (and reported).
    poisoned_params: std::collections::HashSet<String>,
    /// The span of each sensor's `mount` statement, by sensor name.
    mount_spans: HashMap<String, Span>,
    /// A missing item may only have failed to parse: do not report it again.
    had_parse_errors: bool,
}

#[derive(Debug, Clone, Copy)]
struct ParamSpans {
    name: Span,
    lower: Span,
    upper: Span,
    start: Option<Span>,
}

impl Checker {
    pub fn push(&mut self, diagnostic: Diagnostic) {
        self.diagnostics.push(diagnostic);
    }

    fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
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
        let mut workcells = Vec::new();
        let mut obstacles = Vec::new();
        let mut occupancies = Vec::new();
        let mut robots = Vec::new();
        let mut param_items = Vec::new();
        let mut constraints = Vec::new();
        let mut sensors = Vec::new();
        let mut objectives = Vec::new();
        let mut solvers = Vec::new();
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
        let obstacles: Vec<ir::Obstacle> =
            obstacles.iter().flat_map(|o| self.obstacle(o)).collect();
        let occupancy: Vec<ir::Occupancy> = occupancies
            .iter()
            .filter_map(|o| self.occupancy(o))
            .collect();
        let robot = match robots.as_slice() {
            [] => None,
            [first, rest @ ..] => {
                for extra in rest {
                    self.push(
                        Diagnostic::error(
                            codes::DUPLICATE_NAME,
                            format!("a second robot `{}`", extra.name.value),
                            extra.name.span,
                            "declared here",
                        )
                        .with_secondary(first.name.span, "the first robot")
                        .with_help("a scenario has at most one robot"),
                    );
                }
                self.robot(first)
            }
        };
        let cell_m = workcell.as_ref().map_or(0.03, |w: &ir::Workcell| w.cell_m);
        let sensors: Vec<ir::Sensor> = sensors
            .iter()
            .filter_map(|s| self.sensor(s, cell_m))
            .collect();
        let constraints: Vec<ir::Constraint> = constraints
            .iter()
            .filter_map(|c| self.constraint(c))
            .collect();
        let objective = self.objective(&objectives);
        let solver = self.solver(&solvers);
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
            obstacles,
            occupancy,
            robot,
            sensors,
            params: self.params.clone(),
            constraints,
            objective,
            solver,
        };
        if self.has_errors() {
            // The checks below reason about a whole, valid scenario.
            return None;
        }
        self.post_checks(&scenario);
        Some(scenario)
    }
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

/// A number without trailing zeros (`3`, `2.5`), for summaries.
pub fn format_number(v: f64) -> String {
    let text = format!("{v:.6}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}
