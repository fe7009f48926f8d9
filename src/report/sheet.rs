//! Output: what a placement means, for the person who installs it (the data
//! of `cellc report`): a mounting sheet per sensor, how good the placement
//! is (J and its parts, the robot-weighted volume seen by at least one and
//! by at least two sensors, what each sensor adds, coverage maps at a
//! few heights), how robust it is (`report::robust`), the search that
//! found it, and ISO 13855's distances. Every figure comes from the
//! evaluator; nothing here is computed twice.

use super::maps::{CoverageLayer, MapInputs};
use super::robust::{Levels, Robustness};
use crate::ir::{Orientation, Scenario, Vec3};
use crate::prob::{Evaluation, Evaluator};
use serde::{Deserialize, Serialize};

/// The whole report's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportData {
    pub scenario: String,
    /// The placement, each parameter in its display unit.
    pub placement: Vec<ParamValue>,
    pub mounting: Vec<MountingSheet>,
    pub quality: Quality,
    /// Coverage at a few heights (the weight's quartiles of height).
    pub coverage_maps: Vec<CoverageLayer>,
    pub robustness: Robustness,
    /// The search that found the placement, when the report was given
    /// `cellc solve --json`'s result.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchHistory>,
    /// With operating conditions, the price of robustness from that
    /// result (each condition's J at the robust s* and at its own optimum).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub price: Option<crate::report::price::PriceOfRobustness>,
    /// The evaluation at the placement (J's parts, coverage, safety).
    pub evaluation: Evaluation,
}

/// The best J against the evaluations spent, from a solve's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchHistory {
    pub evaluations: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
    /// Where the best J changed (and the last entry): the evaluations
    /// spent, the level (0, or with coarse-to-fine 0 coarse and 1 fine),
    /// and the best J so far on that level.
    pub points: Vec<HistoryPoint>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryPoint {
    pub evaluations: usize,
    pub level: usize,
    #[serde(rename = "best_J")]
    pub best_j: f64,
}

impl SearchHistory {
    /// From `cellc solve --json`'s output (`None` when it holds no
    /// history).
    pub fn from_result(result: &serde_json::Value) -> Option<SearchHistory> {
        let entries = result.get("history")?.as_array()?;
        let mut points: Vec<HistoryPoint> = Vec::new();
        for (k, entry) in entries.iter().enumerate() {
            let (Some(evaluations), Some(best_j)) = (
                entry.get("evaluations").and_then(|v| v.as_u64()),
                entry.get("best_J").and_then(|v| v.as_f64()),
            ) else {
                continue;
            };
            let level = entry.get("level").and_then(|v| v.as_u64()).unwrap_or(0) as usize;
            // Only where the best J changes, and the last entry.
            let changed = points
                .last()
                .is_none_or(|p| p.level != level || p.best_j != best_j);
            if changed || k + 1 == entries.len() {
                points.push(HistoryPoint {
                    evaluations: evaluations as usize,
                    level,
                    best_j,
                });
            }
        }
        let evaluations = result
            .get("evaluations")
            .and_then(|v| v.as_u64())
            .map_or_else(
                || points.last().map_or(0, |p| p.evaluations),
                |n| n as usize,
            );
        (!points.is_empty()).then(|| SearchHistory {
            evaluations,
            stop_reason: result
                .get("stop_reason")
                .and_then(|v| v.as_str())
                .map(str::to_string),
            points,
        })
    }
}

/// A parameter's value in its display unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamValue {
    pub name: String,
    pub value: f64,
    pub unit: String,
}

/// What an installer needs to mount one sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MountingSheet {
    pub sensor: String,
    /// `depth` or `presence`.
    pub kind: &'static str,
    /// `pinhole`, `fan` (a scanner) or `parallel` (a light curtain).
    pub projection: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    pub position_m: Vec3,
    pub optical_axis: Vec3,
    pub image_up: Vec3,
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)` of the body frame (x the optical
    /// axis, y image left, z image up), degrees; pitch > 0 below the
    /// horizontal (docs/output.md).
    pub yaw_pitch_roll_deg: [f64; 3],
    pub quaternion_wxyz: [f64; 4],
    /// Where the optical axis points: the `look at` target, or where the
    /// axis first meets a static obstacle; `None` when it meets none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub look_at_m: Option<Vec3>,
    /// The parameters this sensor's pose depends on, at the placement.
    pub parameters: Vec<ParamValue>,
}

/// How good the placement is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quality {
    #[serde(rename = "J")]
    pub j: f64,
    /// Shares of the robot-weighted volume in view of at least one and of
    /// at least two sensors (the view fractions taken as independent
    /// within a cell: exact for cells wholly in or out of each view).
    pub seen_by_one: f64,
    pub seen_by_two: f64,
    /// Per sensor: J with that sensor removed (and its rise over J), the
    /// sensor's worth to the placement.
    pub without: Vec<Without>,
}

/// J without one sensor (NaN, null in JSON, when it is the only one).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Without {
    pub sensor: String,
    #[serde(rename = "J")]
    pub j: f64,
    /// `J without - J`.
    pub adds: f64,
}

/// The report's data at placement `s` (SI, declaration order), whose
/// evaluation at the scenario's resolution is `evaluation`, with its
/// per-cell fields, views and weights `fields`.
pub fn report_data(
    scenario: &Scenario,
    levels: &Levels,
    s: &[f64],
    evaluation: Evaluation,
    fields: &MapInputs,
    search: Option<SearchHistory>,
    price: Option<crate::report::price::PriceOfRobustness>,
) -> Result<ReportData, String> {
    let evaluator = levels.fine;
    let placement = values(scenario, s, 0..scenario.params.len());
    let mounting = scenario
        .sensors
        .iter()
        .zip(&evaluation.sensors)
        .enumerate()
        .map(|(i, (sensor, placed))| MountingSheet {
            sensor: sensor.name.clone(),
            kind: match sensor.kind {
                crate::ir::SensorKind::Depth => "depth",
                crate::ir::SensorKind::Presence => "presence",
            },
            projection: sensor.projection.word(),
            preset: sensor.preset.clone(),
            position_m: placed.position_m,
            optical_axis: placed.optical_axis,
            image_up: placed.image_up,
            yaw_pitch_roll_deg: placed.yaw_pitch_roll_deg,
            quaternion_wxyz: placed.quaternion_wxyz,
            look_at_m: look_at(scenario, i, placed.position_m, placed.optical_axis, s),
            parameters: values(scenario, s, sensor.params_used().into_iter()),
        })
        .collect();
    let quality = quality(
        scenario,
        evaluator,
        s,
        &evaluation,
        fields.views,
        fields.weights,
    )?;
    let coverage_maps = fields.layers();
    let robustness = super::robust::robustness(scenario, levels, s, evaluation.j);
    Ok(ReportData {
        scenario: scenario.name.clone(),
        placement,
        mounting,
        quality,
        coverage_maps,
        robustness,
        search,
        price,
        evaluation,
    })
}

impl Without {
    /// What the sensor does to J, for people.
    pub fn effect(&self) -> String {
        if self.adds.is_nan() {
            "it is the only sensor".to_string()
        } else if self.adds > 0.0 {
            format!("it lowers J by {:.6e}", self.adds)
        } else if self.adds < 0.0 {
            format!(
                "it raises J by {:.6e} (through a penalty): removing it lowers J",
                -self.adds
            )
        } else {
            "it changes nothing in J".to_string()
        }
    }
}

/// `x1 = 15 cm, y1 = 35 cm`: parameter values for people.
pub fn assignments(values: &[ParamValue]) -> String {
    values
        .iter()
        .map(|p| format!("{} = {}", p.name, with_unit(p.value, &p.unit)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A value to four decimals with its unit (none for a pure number).
pub fn with_unit(value: f64, unit: &str) -> String {
    let text = crate::check::format_number((value * 1e4).round() / 1e4);
    if unit.is_empty() {
        text
    } else {
        format!("{text} {unit}")
    }
}

fn values(scenario: &Scenario, s: &[f64], which: impl Iterator<Item = usize>) -> Vec<ParamValue> {
    which
        .map(|i| {
            let p = &scenario.params[i];
            ParamValue {
                name: p.name.clone(),
                value: crate::units::from_si(s[i], &p.display_unit),
                unit: p.display_unit.clone(),
            }
        })
        .collect()
}

/// The `look at` target, else the first static obstacle on the axis.
fn look_at(scenario: &Scenario, index: usize, from: Vec3, axis: Vec3, s: &[f64]) -> Option<Vec3> {
    match &scenario.sensors[index].orientation {
        Orientation::LookAt { target_m, .. } => Some(*target_m),
        Orientation::LookAtMoving { target, .. } => {
            Some(std::array::from_fn(|a| target[a].eval(s)))
        }
        _ => scenario
            .obstacles
            .iter()
            .filter_map(|o| {
                crate::lower::raycast::ray_interval(&o.shape, from, axis)
                    .and_then(|i| i.forward())
                    .map(|i| i.t_in.max(0.0))
            })
            .min_by(f64::total_cmp)
            .map(|t| std::array::from_fn(|a| from[a] + t * axis[a])),
    }
}

fn quality(
    scenario: &Scenario,
    evaluator: &Evaluator,
    s: &[f64],
    evaluation: &Evaluation,
    views: &[Vec<f32>],
    weights: &[f64],
) -> Result<Quality, String> {
    let (mut one, mut two, mut total) = (0.0, 0.0, 0.0);
    for (cell, &w) in weights.iter().enumerate() {
        // P(none) and P(exactly one) with independent view fractions.
        let (mut none, mut exactly_one) = (1.0, 0.0);
        for view in views {
            let f = f64::from(view[cell]);
            exactly_one = exactly_one * (1.0 - f) + none * f;
            none *= 1.0 - f;
        }
        one += w * (1.0 - none);
        two += w * (1.0 - none - exactly_one);
        total += w;
    }
    let share = |x: f64| if total > 0.0 { x / total } else { 0.0 };
    // J with each sensor left out; the others' vectors are cached.
    let without = (0..scenario.sensors.len())
        .map(|i| {
            let j = if scenario.sensors.len() == 1 {
                Ok(f64::NAN)
            } else {
                evaluator
                    .evaluate_without(s, i)
                    .map(|e| e.j)
                    .map_err(|e| e.to_string())
            }?;
            Ok(Without {
                sensor: scenario.sensors[i].name.clone(),
                j,
                adds: j - evaluation.j,
            })
        })
        .collect::<Result<Vec<Without>, String>>()?;
    Ok(Quality {
        j: evaluation.j,
        seen_by_one: share(one),
        seen_by_two: share(two),
        without,
    })
}
