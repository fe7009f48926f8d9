//! Stage 2: the `objective` and `solver` blocks -> IR (defaults filled).

use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span};
use crate::syntax::ast;

impl Checker {
    pub(super) fn objective(&mut self, blocks: &[&ast::Objective]) -> ir::Objective {
        let mut out = ir::Objective::default();
        for extra in blocks.iter().skip(1) {
            self.push(
                Diagnostic::error(
                    codes::DUPLICATE_NAME,
                    "a second objective block",
                    extra.span,
                    "written again here",
                )
                .with_secondary(blocks[0].span, "first written here")
                .with_help("merge them into one `objective { ... }`"),
            );
        }
        let Some(block) = blocks.first() else {
            return out;
        };
        out.span = Some(block.span);
        let mut seen: [Option<((), Span)>; 8] = [None; 8];
        let mut aggregate_span = None;
        for stmt in &block.stmts {
            match stmt {
                ast::ObjectiveStmt::K(q, span) => {
                    self.once(&mut seen[0], (), *span, "`k`");
                    if let Some(v) = self.non_negative(q, Dimension::None, "`k`") {
                        out.k = v;
                    }
                }
                ast::ObjectiveStmt::Eps(q, span) => {
                    self.once(&mut seen[1], (), *span, "`eps`");
                    self.eps_span.get_or_insert(*span);
                    if let Some(v) = self.probability(q, "`eps`") {
                        out.eps = v;
                    }
                }
                ast::ObjectiveStmt::Scale { by_n, span } => {
                    self.once(&mut seen[2], (), *span, "the scale");
                    out.scale_by_n = *by_n;
                }
                ast::ObjectiveStmt::Separation {
                    distance,
                    weight,
                    span,
                } => {
                    self.once(&mut seen[3], (), *span, "the separation");
                    if let Some(v) =
                        self.non_negative(distance, Dimension::Length, "the separation")
                    {
                        out.separation_m = v;
                    }
                    if let Some(w) = weight
                        && let Some(v) =
                            self.non_negative(w, Dimension::None, "the separation weight")
                    {
                        out.separation_weight = v;
                    }
                }
                ast::ObjectiveStmt::Aggregate { mean, span } => {
                    self.once(&mut seen[4], (), *span, "the aggregation");
                    aggregate_span = Some(*span);
                    out.aggregate = if *mean {
                        ir::Aggregate::Mean
                    } else {
                        ir::Aggregate::Union
                    };
                }
                ast::ObjectiveStmt::Safety {
                    constrain,
                    weight,
                    span,
                } => {
                    self.once(&mut seen[6], (), *span, "the safety setting");
                    out.safety_weight = if *constrain {
                        ir::DEFAULT_SAFETY_WEIGHT
                    } else {
                        0.0
                    };
                    if let Some(w) = weight {
                        if !*constrain {
                            self.push(
                                Diagnostic::error(
                                    codes::NOT_APPLICABLE,
                                    "`safety warn` has no weight",
                                    w.span,
                                    "a weight of the search's penalty",
                                )
                                .with_help("write `safety constrain weight 100` to let the search keep the distances"),
                            );
                        } else if let Some(v) =
                            self.positive(w, Dimension::None, "the safety weight")
                        {
                            out.safety_weight = v;
                        }
                    }
                }
                ast::ObjectiveStmt::Conditions { how, level, span } => {
                    self.once(&mut seen[7], (), *span, "how the conditions combine");
                    out.conditions = match (how.value.as_str(), level) {
                        ("cvar", Some(q)) => match self.probability(q, "the CVaR level") {
                            Some(alpha) if alpha > 0.0 => ir::ConditionObjective::Cvar(alpha),
                            Some(_) => {
                                self.push(
                                    Diagnostic::error(
                                        codes::NON_POSITIVE,
                                        "the CVaR level must be above 0",
                                        q.span,
                                        "the share of the weight the worst conditions hold",
                                    )
                                    .with_help("`conditions cvar 0.25` weighs the worst quarter of the time; `conditions worst` is the limit towards 0"),
                                );
                                out.conditions
                            }
                            None => out.conditions,
                        },
                        ("cvar", None) => {
                            self.push(
                                Diagnostic::error(
                                    codes::MISSING_FIELD,
                                    "`conditions cvar` needs its level",
                                    how.span,
                                    "the share of the weight the worst conditions hold",
                                )
                                .with_help("write for example `conditions cvar 0.25`"),
                            );
                            out.conditions
                        }
                        (_, Some(q)) => {
                            self.push(
                                Diagnostic::error(
                                    codes::NOT_APPLICABLE,
                                    format!("`conditions {}` takes no level", how.value),
                                    q.span,
                                    "only `cvar` has a level",
                                )
                                .with_help("write `conditions cvar 0.25` for a level, or leave the number out"),
                            );
                            out.conditions
                        }
                        ("worst", None) => ir::ConditionObjective::Worst,
                        _ => ir::ConditionObjective::Mean,
                    };
                }
                ast::ObjectiveStmt::Model { paper, span } => {
                    self.once(&mut seen[5], (), *span, "the model");
                    out.model_span = Some(*span);
                    out.model = if *paper {
                        ir::Model::Paper
                    } else {
                        ir::Model::Consistent
                    };
                }
            }
        }
        if let Some(span) = aggregate_span
            && out.model == ir::Model::Consistent
        {
            self.push(
                Diagnostic::error(
                    codes::NOT_APPLICABLE,
                    "`aggregate` is a setting of the paper's model",
                    span,
                    "the consistent model has no aggregation to choose",
                )
                .with_help(
                    "write `model paper` in this block to use the paper's model with this \
                     aggregation, or remove the line: the consistent model (the default) \
                     returns to cells by the chord-weighted mean",
                ),
            );
        }
        out
    }

    pub(super) fn solver(&mut self, blocks: &[&ast::Solver]) -> ir::SolverSettings {
        let mut out = ir::SolverSettings::default();
        for extra in blocks.iter().skip(1) {
            self.push(
                Diagnostic::error(
                    codes::DUPLICATE_NAME,
                    "a second solver block",
                    extra.span,
                    "written again here",
                )
                .with_secondary(blocks[0].span, "first written here")
                .with_help("merge them into one `solver { ... }`"),
            );
        }
        let Some(block) = blocks.first() else {
            return out;
        };
        out.span = Some(block.span);
        let mut seen: [Option<((), Span)>; 7] = [None; 7];
        for stmt in &block.stmts {
            match stmt {
                ast::SolverStmt::MeshTolerance(q, span) => {
                    self.once(&mut seen[0], (), *span, "the mesh tolerance");
                    if let Some(v) = self.mesh_tolerance(q) {
                        out.mesh_tolerance = v;
                    }
                }
                ast::SolverStmt::Evaluations(n, span) => {
                    self.once(&mut seen[1], (), *span, "the evaluation budget");
                    if let Some(v) = self.count(n, super::MAX_EVALUATIONS, "the evaluation budget")
                    {
                        out.max_evaluations = v as usize;
                    }
                }
                ast::SolverStmt::Global(v, span) => {
                    self.once(&mut seen[2], (), *span, "the global phase");
                    out.global = switch(&v.value);
                }
                ast::SolverStmt::Samples(n, span) => {
                    self.once(&mut seen[3], (), *span, "the global phase's sample size");
                    if let Some(v) = self.count(n, MAX_SAMPLES, "the global phase's sample size") {
                        out.samples = Some(v as usize);
                    }
                }
                ast::SolverStmt::Starts(n, span) => {
                    self.once(&mut seen[4], (), *span, "the number of local searches");
                    if let Some(v) = self.count(n, MAX_STARTS, "the number of local searches") {
                        out.starts = Some(v as usize);
                    }
                }
                ast::SolverStmt::Coarse(v, span) => {
                    self.once(&mut seen[5], (), *span, "coarse-to-fine");
                    out.coarse = switch(&v.value);
                }
            }
        }
        out
    }

    /// The mesh tolerance (`mesh tolerance X`, `--tolerance X`): a fraction
    /// of each parameter's range, in (0, 1).
    pub(super) fn mesh_tolerance(&mut self, q: &ast::Quantity) -> Option<f64> {
        let v = self.positive(q, Dimension::None, "the mesh tolerance")?;
        if v < 1.0 {
            return Some(v);
        }
        self.push(
            Diagnostic::error(
                codes::BAD_NUMBER,
                "the mesh tolerance must be below 1",
                q.span,
                format!("{} is a whole parameter range or more", super::values::written(q)),
            )
            .with_help("the tolerance is a fraction of each parameter's range (the search starts at 0.25); the paper uses 0.01"),
        );
        None
    }
}

/// The largest `samples` (as `cellc solve --samples`: the scrambled Sobol
/// sequence's length).
pub const MAX_SAMPLES: u64 = 65_536;
/// The largest `starts` (as `cellc solve --starts`).
pub const MAX_STARTS: u64 = 1000;

/// `auto` is None, `on` and `off` are themselves.
fn switch(value: &str) -> Option<bool> {
    match value {
        "on" => Some(true),
        "off" => Some(false),
        _ => None,
    }
}
