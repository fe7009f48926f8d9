//! Stage 2: the `condition` blocks -> IR (docs/language.md, "Operating
//! conditions"). A condition is a share of the time with its own
//! operators: the occupancy sources present then, by name.

use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span};
use crate::syntax::ast;

impl Checker {
    /// Every condition, its operators resolved against the scenario's
    /// occupancy sources (`sources`, as written; `occupancy`, as checked).
    pub(super) fn conditions(
        &mut self,
        blocks: &[&ast::Condition],
        sources: &[&ast::Occupancy],
        occupancy: &[ir::Occupancy],
        robots: &[ir::Robot],
    ) -> Vec<ir::Condition> {
        self.duplicates(blocks.iter().map(|c| &c.name), "condition");
        let mut out = Vec::new();
        for block in blocks {
            let mut weight_seen: Option<((), Span)> = None;
            let mut operators_seen: Option<((), Span)> = None;
            let mut weight = Some(1.0);
            let mut chosen: Option<Vec<ir::Occupancy>> = None;
            for stmt in &block.stmts {
                match stmt {
                    ast::ConditionStmt::Weight(q, span) => {
                        self.once(&mut weight_seen, (), *span, "the weight");
                        weight = self.positive(q, Dimension::None, "a condition's weight");
                    }
                    ast::ConditionStmt::Operators(names, span) => {
                        self.once(&mut operators_seen, (), *span, "the operators");
                        let mut list = Vec::new();
                        for name in names {
                            match occupancy.iter().find(|o| o.name == name.value) {
                                Some(o) => list.push(o.clone()),
                                // A source with errors of its own is not
                                // reported twice.
                                None if sources.iter().any(|s| s.name.value == name.value) => {}
                                None => {
                                    let known: Vec<&str> =
                                        sources.iter().map(|s| s.name.value.as_str()).collect();
                                    let help = super::did_you_mean(&name.value, known.iter().copied())
                                        .unwrap_or_else(|| if known.is_empty() {
                                            "the scenario declares no `occupancy` source; declare one, or write `operators none`".to_string()
                                        } else {
                                            format!("the occupancy sources are: {}", known.join(", "))
                                        });
                                    self.push(
                                        Diagnostic::error(
                                            codes::UNKNOWN_NAME,
                                            format!("`{}` is not an occupancy source", name.value),
                                            name.span,
                                            "no such operator",
                                        )
                                        .with_help(help),
                                    );
                                }
                            }
                        }
                        chosen = Some(list);
                    }
                }
            }
            let Some(weight) = weight else {
                continue;
            };
            out.push(ir::Condition {
                name: block.name.value.clone(),
                weight,
                // Without `operators`, every source is present.
                occupancy: chosen.unwrap_or_else(|| occupancy.to_vec()),
                robots: robots.to_vec(),
                span: Some(block.span),
            });
        }
        out
    }
}
