//! Stage 2: values given on the command line in place of the file's
//! (`--cell-size`, `--image-size`, `--at`, `--max-evaluations`,
//! `--tolerance`). Each is read with the grammar and checked by the same
//! functions as the value it replaces, then applied to the IR *before* the
//! whole-scenario checks of `post.rs` run, so that an override meets every
//! limit the file meets: a cell size that would not fit in memory is the
//! same `grid_too_large` error whether it was written in the file or typed
//! after `--cell-size`.
//!
//! The overrides are shown to people as one more source, named
//! `<command line>`, whose text is the flags and values as typed; the
//! diagnostics of an override point into it like any other span.

use super::sensor::MAX_IMAGE_SIDE;
use super::{Checker, codes};
use crate::diag::{Diagnostic, Severity};
use crate::ir::{Dimension, Scenario, Span};
use crate::syntax::ast;

/// The name of the virtual source holding the command-line values.
pub const COMMAND_LINE: &str = "<command line>";

/// What `--at` means to the command that takes it, which decides how a
/// value outside the bounds or the constraints is reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AtRole {
    /// The placement to evaluate or lower (`eval`, `lower`): it must
    /// satisfy the bounds and the constraints (an error otherwise).
    #[default]
    Placement,
    /// The start of the search (`solve`): an error, whose help mentions
    /// `--project-start`.
    Start,
    /// The start of a search that projects an infeasible start onto the
    /// constraints (`solve --project-start`): a warning.
    ProjectedStart,
    /// The values of the parameters a sweep does not sweep (`sweep`): a
    /// warning, the points that stay infeasible get no value.
    SweepBase,
    /// Values that replace some parameters of a placement read elsewhere
    /// (`collide`, whose snapshot gives the others): only the bounds are
    /// checked, since the constraints depend on values not known here.
    Partial,
}

impl AtRole {
    /// The words for the point `--at` sets.
    pub(super) fn point(self) -> &'static str {
        match self {
            AtRole::Placement | AtRole::Partial => "the placement",
            AtRole::Start | AtRole::ProjectedStart => "the start point",
            AtRole::SweepBase => "the sweep's base point",
        }
    }

    pub(super) fn severity(self) -> Severity {
        match self {
            AtRole::ProjectedStart | AtRole::SweepBase => Severity::Warning,
            _ => Severity::Error,
        }
    }

    /// The help of a value outside the bounds or the constraints.
    pub(super) fn help(self) -> &'static str {
        match self {
            AtRole::Placement | AtRole::Partial => {
                "change the `--at` values so that every bound and constraint holds"
            }
            AtRole::Start => {
                "change the `--at` values, or pass --project-start to move the start onto the constraints"
            }
            AtRole::ProjectedStart => {
                "the search starts from the nearest point that satisfies them (--project-start)"
            }
            AtRole::SweepBase => "the sweep points where it still does get no value",
        }
    }

    pub(super) fn checks_constraints(self) -> bool {
        self != AtRole::Partial
    }
}

/// Command-line values that replace the file's, as typed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// `--cell-size LENGTH`: the work cell's `cell`.
    pub cell_size: Option<String>,
    /// `--image-size WxH`: every sensor's `image`.
    pub image_size: Option<String>,
    /// `--model consistent|paper|paper-union|paper-mean`: the objective's
    /// `model` (and `aggregate`).
    pub model: Option<String>,
    /// `--at NAME=VALUE`: parameter values (see `AtRole`).
    pub at: Vec<String>,
    pub at_role: AtRole,
    /// `--max-evaluations N`: the `solver { evaluations N }` budget.
    pub max_evaluations: Option<String>,
    /// `--tolerance X`: the `solver { mesh tolerance X }`.
    pub tolerance: Option<String>,
}

/// The byte ranges of each value in the `<command line>` text.
#[derive(Debug, Clone, Default)]
pub(super) struct Placed {
    pub text: String,
    cell_size: Option<Span>,
    image_size: Option<Span>,
    model: Option<Span>,
    at: Vec<Span>,
    max_evaluations: Option<Span>,
    tolerance: Option<Span>,
}

/// Where the applied overrides came from, for the whole-scenario checks'
/// labels (the culprit of a grid too large is the `--cell-size` typed, not
/// the work cell of the file).
#[derive(Debug, Clone, Default)]
pub(super) struct Applied {
    pub cell_size: Option<Span>,
    pub image_size: Option<Span>,
    /// Parameter index and the span of its `--at` value.
    pub at: Vec<(usize, Span)>,
    pub at_role: AtRole,
}

impl Applied {
    pub fn at_span(&self, param: usize) -> Option<Span> {
        self.at.iter().find(|(i, _)| *i == param).map(|(_, s)| *s)
    }
}

impl Overrides {
    pub fn is_empty(&self) -> bool {
        self.cell_size.is_none()
            && self.image_size.is_none()
            && self.model.is_none()
            && self.at.is_empty()
            && self.max_evaluations.is_none()
            && self.tolerance.is_none()
    }

    /// The text of the `<command line>` source (the flags and values, one
    /// space apart) and the span of each value in source `file`.
    pub(super) fn place(&self, file: u32) -> Placed {
        let mut placed = Placed::default();
        let mut add = |flag: &str, value: &str| {
            if !placed.text.is_empty() {
                placed.text.push(' ');
            }
            placed.text.push_str(flag);
            placed.text.push(' ');
            let start = placed.text.len();
            placed.text.push_str(value);
            Span {
                file,
                start: start as u32,
                end: placed.text.len() as u32,
            }
        };
        placed.model = self.model.as_deref().map(|v| add("--model", v));
        placed.cell_size = self.cell_size.as_deref().map(|v| add("--cell-size", v));
        placed.image_size = self.image_size.as_deref().map(|v| add("--image-size", v));
        placed.at = self.at.iter().map(|v| add("--at", v)).collect();
        placed.max_evaluations = self
            .max_evaluations
            .as_deref()
            .map(|v| add("--max-evaluations", v));
        placed.tolerance = self.tolerance.as_deref().map(|v| add("--tolerance", v));
        placed
    }
}

/// `--model`'s value: the model and, for the paper's, its aggregation
/// (`None`: the file's own).
pub fn parse_model(text: &str) -> Option<(crate::ir::Model, Option<crate::ir::Aggregate>)> {
    use crate::ir::{Aggregate, Model};
    match text.trim() {
        "consistent" => Some((Model::Consistent, None)),
        "paper" => Some((Model::Paper, None)),
        "paper-union" => Some((Model::Paper, Some(Aggregate::Union))),
        "paper-mean" => Some((Model::Paper, Some(Aggregate::Mean))),
        _ => None,
    }
}

/// The part of a placed value's text between two byte offsets, as a
/// spanned string (for the count checks).
fn sub(text: &str, span: Span, from: usize, to: usize) -> ast::Spanned<String> {
    let value = &text[span.start as usize..span.end as usize];
    let piece = &value[from..to];
    let lead = piece.len() - piece.trim_start().len();
    let trimmed = piece.trim();
    let start = span.start as usize + from + lead;
    ast::Spanned {
        value: trimmed.to_string(),
        span: Span {
            file: span.file,
            start: start as u32,
            end: (start + trimmed.len()).max(start + usize::from(trimmed.is_empty())) as u32,
        },
    }
}

impl Checker {
    /// Checks every override like the value it replaces and applies the
    /// good ones to `scenario`. Called after the items are checked and
    /// before the whole-scenario checks.
    pub(super) fn apply_overrides(&mut self, mut scenario: Scenario) -> Scenario {
        let Some((overrides, placed)) = self.overrides.clone() else {
            return scenario;
        };
        let text = placed.text.as_str();
        let value_text = |span: Span| &text[span.start as usize..span.end as usize];
        self.applied.at_role = overrides.at_role;

        // The model first: it decides the presence sensors' default slices,
        // which a paper-model run then lets follow `--cell-size`.
        if let Some(span) = placed.model {
            match parse_model(value_text(span)) {
                Some((model, aggregate)) => {
                    let aggregate = aggregate.unwrap_or(scenario.objective.aggregate);
                    scenario = scenario.with_model(model, aggregate);
                }
                None => self.push(
                    Diagnostic::error(
                        codes::PARSE,
                        format!("`{}` is not a model", value_text(span)),
                        span,
                        "consistent, paper, paper-union or paper-mean expected",
                    )
                    .with_help(
                        "`consistent` is the default; `paper` is the paper's model read \
                         literally with the file's aggregation, `paper-union` and `paper-mean` \
                         choose it (docs/model.md)",
                    ),
                ),
            }
        }
        if let Some(span) = placed.cell_size
            && let Some(q) = self.override_quantity(value_text(span), span)
            && let Some(cell_m) = self.positive(&q, Dimension::Length, "the cell size")
        {
            scenario = scenario.with_cell_size(cell_m);
            self.applied.cell_size = Some(span);
        }
        if let Some(span) = placed.image_size
            && let Some((w, h)) = self.override_image(text, span)
        {
            scenario = scenario.with_image_size(w, h);
            self.applied.image_size = Some(span);
        }
        for &span in &placed.at {
            self.override_at(&mut scenario, text, span, overrides.at_role);
        }
        if let Some(span) = placed.max_evaluations {
            let n = sub(text, span, 0, (span.end - span.start) as usize);
            if let Some(v) = self.count(&n, super::MAX_EVALUATIONS, "the evaluation budget") {
                scenario.solver.max_evaluations = v as usize;
            }
        }
        if let Some(span) = placed.tolerance
            && let Some(q) = self.override_quantity(value_text(span), span)
            && let Some(v) = self.mesh_tolerance(&q)
        {
            scenario.solver.mesh_tolerance = v;
        }
        scenario
    }

    /// A quantity typed on the command line, read with the grammar.
    fn override_quantity(&mut self, value: &str, span: Span) -> Option<ast::Quantity> {
        match crate::syntax::parse_quantity(span.file, span.start as usize, value) {
            Ok(q) => Some(q),
            Err(d) => {
                self.push(*d);
                None
            }
        }
    }

    /// `WIDTHxHEIGHT`, each side checked as the file's `image W x H`.
    fn override_image(&mut self, text: &str, span: Span) -> Option<(u32, u32)> {
        let value = &text[span.start as usize..span.end as usize];
        let Some(x) = value.find(['x', 'X']) else {
            self.push(
                Diagnostic::error(
                    codes::PARSE,
                    format!("`{value}` is not an image size"),
                    span,
                    "WIDTHxHEIGHT expected",
                )
                .with_help("write the width and the height in pixels, for example `160x120`"),
            );
            return None;
        };
        let width = sub(text, span, 0, x);
        let height = sub(text, span, x + 1, value.len());
        let w = self.count(&width, MAX_IMAGE_SIDE, "the image width");
        let h = self.count(&height, MAX_IMAGE_SIDE, "the image height");
        Some((w? as u32, h? as u32))
    }

    /// `NAME=VALUE`: the value in the parameter's dimension, inside its
    /// bounds, written into the IR as the parameter's start (the point every
    /// command starts from); the whole-scenario checks then test it against
    /// the constraints.
    fn override_at(&mut self, scenario: &mut Scenario, text: &str, span: Span, role: AtRole) {
        let item = &text[span.start as usize..span.end as usize];
        let Some(eq) = item.find('=') else {
            self.push(
                Diagnostic::error(
                    codes::PARSE,
                    format!("`--at {item}` gives no value"),
                    span,
                    "NAME=VALUE expected",
                )
                .with_help("write it as NAME=VALUE, for example `s_d=0.5` or `x1=-40cm`"),
            );
            return;
        };
        let name = sub(text, span, 0, eq);
        let Some(index) = scenario.param_index(&name.value) else {
            let names: Vec<&str> = scenario.params.iter().map(|p| p.name.as_str()).collect();
            let help = super::unknown_name_help(
                &name.value,
                &names,
                "the scenario declares no parameter",
                "the scenario declares",
            );
            self.push(
                Diagnostic::error(
                    codes::UNKNOWN_PARAM,
                    format!("no parameter `{}` is declared", name.value),
                    name.span,
                    "not declared",
                )
                .with_help(help),
            );
            return;
        };
        let value_span = Span {
            start: span.start + eq as u32 + 1,
            ..span
        };
        let Some(q) = self.override_quantity(&item[eq + 1..], value_span) else {
            return;
        };
        let param = scenario.params[index].clone();
        let what = format!("the value of `{}`", param.name);
        let Some(v) = self.value(&q, param.dimension, &what) else {
            return;
        };
        if let Some(spans) = self.param_spans.get_mut(index) {
            spans.start = Some(q.span);
            spans.start_ok = true;
        }
        scenario.params[index].start = v;
        if let Some(p) = self.params.get_mut(index) {
            p.start = v;
        }
        self.applied.at.retain(|(i, _)| *i != index);
        self.applied.at.push((index, q.span));
        if v < param.lower || v > param.upper {
            let unit = param.display_unit.as_str();
            let by = if v < param.lower {
                format!(
                    "{} below the lower bound",
                    super::params::fmt_in(param.lower - v, unit)
                )
            } else {
                format!(
                    "{} above the upper bound",
                    super::params::fmt_in(v - param.upper, unit)
                )
            };
            let mut d = Diagnostic::error(
                codes::START_OUT_OF_BOUNDS,
                format!(
                    "the value of `{}` in {} lies outside its bounds",
                    param.name,
                    role.point()
                ),
                q.span,
                by,
            )
            .with_help(format!(
                "the bounds are {} .. {}; {}",
                super::params::fmt_in(param.lower, unit),
                super::params::fmt_in(param.upper, unit),
                role.help()
            ));
            d.severity = role.severity();
            if let Some(spans) = self.param_spans.get(index) {
                d = d.with_secondary(spans.lower, "the bounds");
            }
            // The constraint check would only repeat it.
            if let Some(spans) = self.param_spans.get_mut(index) {
                spans.start_ok = false;
            }
            self.push(d);
        }
    }
}
