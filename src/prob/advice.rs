//! Stage 4, after an evaluation: what its figures say about the scenario,
//! as diagnostics for `cellc eval` and `cellc solve` to show (they are not
//! errors of the file, but of what it asks cellc to compute).

use crate::diag::Diagnostic;
use crate::ir::{Aggregate, Model, Scenario};
use crate::prob::Evaluation;

/// `cell::eval::paper_model_saturates`.
pub const PAPER_MODEL_SATURATES: &str = "cell::eval::paper_model_saturates";

/// The share of the robot-weighted volume with P_GA above
/// `cost::SATURATED_P_GA` beyond which the paper's union aggregation is
/// said to saturate.
pub const SATURATION_SHARE: f64 = 0.5;

/// The warnings an evaluation of `scenario` calls for: under the paper's
/// union aggregation, the cells crossed by many rays pile up gray-area
/// probability (`1 - prod(1 - P)` over dozens of slices) until most of the
/// robot-weighted volume reads as hidden whatever the sensors see, and J no
/// longer tells placements apart. The help names the consistent model.
pub fn evaluation_warnings(scenario: &Scenario, evaluation: &Evaluation) -> Vec<Diagnostic> {
    let objective = &scenario.objective;
    let mut out = Vec::new();
    let saturated = evaluation.coverage.saturated;
    if objective.model == Model::Paper
        && objective.aggregate == Aggregate::Union
        && saturated > SATURATION_SHARE
    {
        let span = objective.model_span.or(objective.span).unwrap_or_default();
        out.push(
            Diagnostic::warning(
                PAPER_MODEL_SATURATES,
                format!(
                    "the paper's union aggregation saturates at this resolution: {:.0} % of the \
                     robot-weighted volume has P_GA above 0.99",
                    100.0 * saturated
                ),
                span,
                "the paper's model, union aggregation",
            )
            .with_help(
                "each cell is crossed by many rays and the union counts them as independent \
                 witnesses, so J stops telling placements apart and moves with the cell and \
                 image sizes; use the consistent model (`model consistent`, the default, or \
                 `--model consistent`)",
            ),
        );
    }
    out
}
