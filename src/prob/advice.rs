//! Stage 4, after an evaluation: what its figures say about the scenario,
//! as diagnostics for `cellc eval` and `cellc solve` to show (they are not
//! errors of the file, but of what it asks cellc to compute).

use crate::diag::Diagnostic;
use crate::ir::{Aggregate, Model, Scenario};
use crate::prob::Evaluation;

/// `cell::eval::paper_model_saturates`.
pub const PAPER_MODEL_SATURATES: &str = "cell::eval::paper_model_saturates";
/// `cell::eval::sensor_sees_nothing`.
pub const SENSOR_SEES_NOTHING: &str = "cell::eval::sensor_sees_nothing";

/// Every code of this module, for docs/diagnostics.md (a test keeps the
/// two in step).
pub const CODES: &[&str] = &[
    PAPER_MODEL_SATURATES,
    SENSOR_SEES_NOTHING,
    crate::prob::standards::SAFETY_DISTANCE,
    crate::prob::standards::SAFETY_UNCHECKED,
];

/// The share of the robot-weighted volume with P_GA above
/// `cost::SATURATED_P_GA` beyond which the paper's union aggregation is
/// said to saturate.
pub const SATURATION_SHARE: f64 = 0.5;

/// The warnings an evaluation of `scenario` calls for:
///
/// - a scanner or light curtain nearer to the robot's reach than ISO
///   13855's minimum distance, or whose distance cannot be checked
///   (`standards`);
/// - a sensor that sees no cell at the evaluated placement (it looks away
///   from the work cell, or the cell is out of its range): it adds nothing
///   to J, and a search cannot tell its placements apart;
/// - under the paper's union aggregation, the cells crossed by many rays
///   pile up gray-area probability (`1 - prod(1 - P)` over dozens of
///   slices) until most of the robot-weighted volume reads as hidden
///   whatever the sensors see, and J no longer tells placements apart. The
///   help names the consistent model.
pub fn evaluation_warnings(scenario: &Scenario, evaluation: &Evaluation) -> Vec<Diagnostic> {
    let objective = &scenario.objective;
    let mut out = sensors_seeing_nothing(scenario, evaluation);
    out.extend(crate::prob::standards::diagnostics(
        scenario,
        &evaluation.safety,
        &evaluation.safety_unchecked,
    ));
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

/// One warning per sensor that sees no cell at the evaluated placement, on
/// the sensor's name.
fn sensors_seeing_nothing(scenario: &Scenario, evaluation: &Evaluation) -> Vec<Diagnostic> {
    let at: Vec<String> = scenario
        .params
        .iter()
        .zip(&evaluation.s)
        .map(|(p, &v)| format!("{} = {}", p.name, crate::units::show(v, &p.display_unit)))
        .collect();
    let at = if at.is_empty() {
        String::new()
    } else {
        format!(" at {}", at.join(", "))
    };
    evaluation
        .sensors
        .iter()
        .filter(|placement| placement.n_seen == 0)
        .filter_map(|placement| {
            let sensor = scenario.sensors.iter().find(|s| s.name == placement.name)?;
            let range = match sensor.range_m {
                Some((low, high)) => format!(
                    "its range is {} to {}",
                    crate::units::show(low, "m"),
                    crate::units::show(high, "m")
                ),
                None => "it sees the whole work cell's depth".to_string(),
            };
            Some(
                Diagnostic::warning(
                    SENSOR_SEES_NOTHING,
                    format!(
                        "sensor `{}` sees no cell of the work cell{at}, so it adds nothing to J",
                        sensor.name
                    ),
                    sensor.span.unwrap_or_default(),
                    "sees no cell at this placement",
                )
                .with_help(format!(
                    "its focal centre is at {} m looking along {}, and {range}; point it at the \
                     work cell, bring it within range, or change the placement",
                    vector(placement.position_m),
                    vector(placement.optical_axis)
                )),
            )
        })
        .collect()
}

/// `(1.25, 0, 0.5)`: a vector in messages, to the millimetre.
use crate::units::show_point as vector;
