//! Output: what a placement means, for the person who installs it (the data
//! of `cellc report`): a mounting sheet per sensor, how good the placement
//! is (J and its parts, the robot-weighted volume seen by at least one and
//! by at least two sensors, what each sensor adds), how robust it is (how
//! far each parameter may move before J rises by 5 %), and ISO 13855's
//! distances. Every figure comes from the evaluator; nothing here is
//! computed twice.

use crate::ir::{Orientation, Scenario, Vec3};
use crate::prob::{Evaluation, Evaluator};
use rayon::prelude::*;
use serde::Serialize;

/// How much J may rise before a parameter is out of tolerance.
pub const TOLERANCE_RISE: f64 = 0.05;
/// Halvings of the bracket when the tolerance is searched (the tolerance
/// is then known to 1/256 of the step that first exceeded it).
const BISECTIONS: usize = 8;
/// Doublings of the first step (1 % of the parameter's range) at most.
const DOUBLINGS: usize = 7;

/// The whole report's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportData {
    pub scenario: String,
    /// The placement, each parameter in its display unit.
    pub placement: Vec<ParamValue>,
    pub mounting: Vec<MountingSheet>,
    pub quality: Quality,
    pub robustness: Vec<Tolerance>,
    /// The evaluation at the placement (J's parts, coverage, safety).
    pub evaluation: Evaluation,
}

/// A parameter's value in its display unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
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

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Without {
    pub sensor: String,
    #[serde(rename = "J")]
    pub j: f64,
    /// `J without - J`.
    pub adds: f64,
}

/// How far one parameter may move from the placement, each way, before J
/// rises by `TOLERANCE_RISE`: what an installer's drilling or aiming error
/// must stay within.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tolerance {
    pub parameter: String,
    pub unit: String,
    pub value: f64,
    /// How far down and up (display units, both positive).
    pub down: f64,
    pub up: f64,
    /// Whether each way ends at the feasible set (a bound or a constraint)
    /// before J rises that much.
    pub down_at_limit: bool,
    pub up_at_limit: bool,
}

/// The report's data at placement `s` (SI, declaration order), whose
/// evaluation by `evaluator` is `evaluation`.
pub fn report_data(
    scenario: &Scenario,
    evaluator: &Evaluator,
    s: &[f64],
    evaluation: Evaluation,
) -> Result<ReportData, String> {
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
    let quality = quality(scenario, evaluator, s, &evaluation)?;
    let robustness = robustness(scenario, evaluator, s, evaluation.j);
    Ok(ReportData {
        scenario: scenario.name.clone(),
        placement,
        mounting,
        quality,
        robustness,
        evaluation,
    })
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
) -> Result<Quality, String> {
    let views = evaluator.sensor_views(s).map_err(|e| e.to_string())?;
    let weights = evaluator.cell_weights();
    let (mut one, mut two, mut total) = (0.0, 0.0, 0.0);
    for (cell, &w) in weights.iter().enumerate() {
        // P(none) and P(exactly one) with independent view fractions.
        let (mut none, mut exactly_one) = (1.0, 0.0);
        for view in &views {
            let f = f64::from(view[cell]);
            exactly_one = exactly_one * (1.0 - f) + none * f;
            none *= 1.0 - f;
        }
        one += w * (1.0 - none);
        two += w * (1.0 - none - exactly_one);
        total += w;
    }
    let share = |x: f64| if total > 0.0 { x / total } else { 0.0 };
    // J with each sensor removed, one scenario each (in parallel: each
    // builds its own priors; the robot's P_R comes from the disk cache).
    let without = (0..scenario.sensors.len())
        .into_par_iter()
        .map(|i| {
            let mut reduced = scenario.clone();
            let sensor = reduced.sensors.remove(i);
            let j = if reduced.sensors.is_empty() {
                Ok(f64::NAN)
            } else {
                Evaluator::new(&reduced, false)
                    .and_then(|e| e.evaluate(s))
                    .map(|e| e.j)
                    .map_err(|e| e.to_string())
            }?;
            Ok(Without {
                sensor: sensor.name,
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

/// Each parameter's tolerance, the parameters and the two directions in
/// parallel (each search depends on its own evaluations only, so the
/// result does not depend on the thread count).
fn robustness(scenario: &Scenario, evaluator: &Evaluator, s: &[f64], j0: f64) -> Vec<Tolerance> {
    let polytope = crate::polytope::Polytope::from_scenario(scenario);
    let limit = j0 * (1.0 + TOLERANCE_RISE);
    let searches: Vec<(usize, f64)> = (0..scenario.params.len())
        .flat_map(|i| [(i, -1.0), (i, 1.0)])
        .collect();
    let found: Vec<(f64, bool)> = searches
        .par_iter()
        .map(|&(i, sign)| tolerance_one_way(evaluator, &polytope, scenario, s, i, sign, limit))
        .collect();
    scenario
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (down, down_at_limit) = found[2 * i];
            let (up, up_at_limit) = found[2 * i + 1];
            let show = |t: f64| crate::units::from_si(t, &p.display_unit);
            Tolerance {
                parameter: p.name.clone(),
                unit: p.display_unit.clone(),
                value: show(s[i]),
                down: show(down),
                up: show(up),
                down_at_limit,
                up_at_limit,
            }
        })
        .collect()
}

/// How far parameter `i` may move in direction `sign` with J at most
/// `limit`, and whether the feasible set ends the move first: steps from
/// 1 % of the range, doubled until J exceeds the limit, then the bracket
/// halved `BISECTIONS` times (the largest step known to stay within).
fn tolerance_one_way(
    evaluator: &Evaluator,
    polytope: &crate::polytope::Polytope,
    scenario: &Scenario,
    s: &[f64],
    i: usize,
    sign: f64,
    limit: f64,
) -> (f64, bool) {
    let p = &scenario.params[i];
    let reach = feasible_reach(polytope, s, i, sign);
    let at = |t: f64| {
        let mut x = s.to_vec();
        x[i] += sign * t;
        x
    };
    let within = |t: f64| evaluator.evaluate(&at(t)).is_ok_and(|e| e.j <= limit);
    let mut good = 0.0;
    let mut step = 0.01 * (p.upper - p.lower);
    let mut bad = None;
    for _ in 0..=DOUBLINGS {
        let t = step.min(reach);
        if !within(t) {
            bad = Some(t);
            break;
        }
        good = t;
        if t >= reach {
            return (reach, true);
        }
        step *= 2.0;
    }
    let Some(mut bad) = bad else {
        return (good, false);
    };
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (good + bad);
        if within(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    (good, false)
}

/// How far s may move along parameter `i` in direction `sign` and stay in
/// `A s <= b` (equalities pin it: 0).
fn feasible_reach(polytope: &crate::polytope::Polytope, s: &[f64], i: usize, sign: f64) -> f64 {
    if polytope.equalities.iter().any(|row| row.coeffs[i] != 0.0) {
        return 0.0;
    }
    polytope
        .inequalities
        .iter()
        .filter(|row| sign * row.coeffs[i] > 0.0)
        .map(|row| {
            let slack = row.rhs - row.coeffs.iter().zip(s).map(|(a, x)| a * x).sum::<f64>();
            (slack / (sign * row.coeffs[i])).max(0.0)
        })
        .fold(f64::INFINITY, f64::min)
}
