//! How robust a placement is (`cellc report`): how far each parameter may
//! move before J rises by 5 % (the tolerances an installer must keep), and
//! J around the placement (one profile per parameter, and a map over the
//! two most sensitive ones).
//!
//! On a large grid under the consistent model these searches run at the
//! coarse resolution of `cellc solve`'s coarse-to-fine (whose J agrees with
//! the fine one, docs/model.md section 10) and every tolerance's end is
//! then checked at the scenario's resolution: the reported move is one the
//! fine J is known to stay within. Every search depends on its own
//! evaluations only, so the results do not depend on the thread count.

use crate::ir::Scenario;
use crate::polytope::Polytope;
use crate::prob::Evaluator;
use rayon::prelude::*;
use serde::Serialize;

/// How much J may rise before a parameter is out of tolerance.
pub const TOLERANCE_RISE: f64 = 0.05;
/// Halvings of the bracket when the tolerance is searched (the tolerance
/// is then known to 1/256 of the step that first exceeded it).
const BISECTIONS: usize = 8;
/// Doublings of the first step (1 % of the parameter's range) at most.
const DOUBLINGS: usize = 7;
/// A coarse tolerance the fine J does not keep is shrunk by this factor,
/// at most `VERIFY_TRIES` times, before the search is redone at the
/// scenario's resolution.
const VERIFY_SHRINK: f64 = 0.7;
const VERIFY_TRIES: usize = 4;
/// Grids at least this large are searched with cells twice as large (the
/// coarse grid then has at least an eighth as many cells).
pub const COARSE_SEARCH_CELLS: usize = 50_000;
/// Scenarios with at least this many pixels over all cameras are searched
/// with images a quarter as wide and high (a scanner's or curtain's beams
/// stay as they are).
pub const COARSE_SEARCH_PIXELS: u64 = 100_000;
/// Points of each profile on each side of the placement.
const PROFILE_SIDE: usize = 7;
/// Points of the map on each side of the placement, per axis.
const MAP_SIDE: usize = 5;
/// A profile spans this many tolerances each way (at least 5 % of the
/// parameter's range), within the feasible set.
const PROFILE_TOLERANCES: f64 = 2.5;

/// The two resolutions the report evaluates at: the scenario's, and the
/// coarse one its searches run at (none: every search is at the
/// scenario's resolution).
pub struct Levels<'a> {
    pub fine: &'a Evaluator,
    pub coarse: Option<&'a Evaluator>,
}

/// The coarse level `scenario`'s report searches at, when an evaluation
/// is costly (many cells or many pixels) and the model is the consistent
/// one, whose J does not depend on the resolution: cells twice as large
/// on a large grid, and images a quarter as wide and high (as `cellc
/// solve`'s coarse-to-fine). `None`: the searches run at the scenario's
/// resolution.
pub fn coarse_level(scenario: &Scenario) -> Option<Scenario> {
    let cells = scenario.workcell.n_cells();
    let pixels: u64 = scenario
        .sensors
        .iter()
        .filter(|s| s.projection.is_pinhole())
        .map(|s| u64::from(s.width_px) * u64::from(s.height_px))
        .sum();
    let costly = cells >= COARSE_SEARCH_CELLS || pixels >= COARSE_SEARCH_PIXELS;
    let consistent = scenario.objective.model == crate::ir::Model::Consistent;
    (consistent && costly && !scenario.params.is_empty()).then(|| {
        let cell_m = scenario.workcell.cell_m;
        let coarse_cell = if cells >= COARSE_SEARCH_CELLS {
            2.0 * cell_m
        } else {
            cell_m
        };
        scenario.clone().coarsened(coarse_cell, None)
    })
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
    /// What the installer sees at each end, down and up: how far the
    /// sensors this parameter moves are displaced (metres) and turned
    /// (degrees, the angle of the rotation between the two attitudes),
    /// the largest over those sensors.
    pub moves_m: [f64; 2],
    pub turns_deg: [f64; 2],
}

/// J around the placement, relative to J at the placement on the same
/// level (`J / J(s)`), NaN (null in JSON) where there is no value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Landscape {
    /// The resolution it was evaluated at, for people.
    pub resolution: String,
    /// J at the placement on that level.
    #[serde(rename = "J")]
    pub j: f64,
    pub profiles: Vec<Profile>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<Map>,
}

/// J along one parameter, the others at the placement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    pub parameter: String,
    pub unit: String,
    /// The parameter's values (display units), increasing; the
    /// placement's value among them.
    pub values: Vec<f64>,
    /// `J / J(s)` at each value.
    pub relative_j: Vec<Option<f64>>,
}

/// J over the two parameters with the smallest tolerances (relative to
/// their ranges), the others at the placement: `relative_j[i * y.len() +
/// j]` at `(x[i], y[j])`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Map {
    pub x: Profile,
    pub y: Profile,
    pub relative_j: Vec<Option<f64>>,
}

/// Everything this module reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robustness {
    /// How the tolerances were found, for people.
    pub method: String,
    pub tolerances: Vec<Tolerance>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub landscape: Option<Landscape>,
}

/// The tolerances and the landscape at `s` (SI), where the scenario's
/// resolution gives `j0`.
pub fn robustness(scenario: &Scenario, levels: &Levels, s: &[f64], j0: f64) -> Robustness {
    let polytope = Polytope::from_scenario(scenario);
    // The coarse level's own J at s, which its searches compare with; a
    // placement the coarse level cannot evaluate searches fine.
    let coarse = levels
        .coarse
        .and_then(|c| c.evaluate(s).ok().map(|e| (c, e.j)))
        .filter(|&(_, j)| j.is_finite() && j > 0.0);
    let searches: Vec<(usize, f64)> = (0..scenario.params.len())
        .flat_map(|i| [(i, -1.0), (i, 1.0)])
        .collect();
    let found: Vec<(f64, bool)> = searches
        .par_iter()
        .map(|&(i, sign)| {
            let fine_limit = j0 * (1.0 + TOLERANCE_RISE);
            let reach = feasible_reach(scenario, &polytope, s, i, sign);
            if reach == 0.0 {
                return (0.0, true);
            }
            let Some((coarse, coarse_j)) = coarse else {
                return one_way(levels.fine, scenario, s, i, sign, reach, fine_limit);
            };
            let limit = coarse_j * (1.0 + TOLERANCE_RISE);
            let (mut t, at_limit) = one_way(coarse, scenario, s, i, sign, reach, limit);
            for k in 0..VERIFY_TRIES {
                if t <= 0.0 || within(levels.fine, s, i, sign, t, fine_limit) {
                    return (t.max(0.0), at_limit && k == 0);
                }
                t *= VERIFY_SHRINK;
            }
            // The coarse level misleads here: search below t at the
            // scenario's resolution (t is no bound of the feasible set).
            (
                one_way(levels.fine, scenario, s, i, sign, t, fine_limit).0,
                false,
            )
        })
        .collect();
    let tolerances: Vec<Tolerance> = scenario
        .params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (down, down_at_limit) = found[2 * i];
            let (up, up_at_limit) = found[2 * i + 1];
            let show = |t: f64| crate::units::from_si(t, &p.display_unit);
            let (move_down, turn_down) = displacement(scenario, s, i, -down);
            let (move_up, turn_up) = displacement(scenario, s, i, up);
            Tolerance {
                parameter: p.name.clone(),
                unit: p.display_unit.clone(),
                value: show(s[i]),
                down: show(down),
                up: show(up),
                down_at_limit,
                up_at_limit,
                moves_m: [move_down, move_up],
                turns_deg: [turn_down, turn_up],
            }
        })
        .collect();
    let method = match (levels.coarse, coarse) {
        (Some(c), Some(_)) => format!(
            "searched at the coarse resolution ({}), each end then checked at the scenario's ({})",
            resolution(c.scenario()),
            resolution(scenario)
        ),
        _ => format!(
            "searched at the scenario's resolution ({})",
            resolution(scenario)
        ),
    };
    // The landscape at the level the tolerances were searched at.
    let search = coarse.map_or(levels.fine, |(c, _)| c);
    let landscape = landscape(scenario, search, &polytope, s, &found);
    Robustness {
        method,
        tolerances,
        landscape,
    }
}

/// How far the sensors that depend on parameter `i` move (metres) and turn
/// (degrees) when it changes by `delta` from s: the largest over them (0
/// where a pose cannot be computed).
fn displacement(scenario: &Scenario, s: &[f64], i: usize, delta: f64) -> (f64, f64) {
    let mut x = s.to_vec();
    x[i] += delta;
    let mut worst = (0.0f64, 0.0f64);
    for (k, sensor) in scenario.sensors.iter().enumerate() {
        if !sensor.params_used().contains(&i) {
            continue;
        }
        let (Ok(a), Ok(b)) = (
            crate::lower::sensor_pose(scenario, k, s),
            crate::lower::sensor_pose(scenario, k, &x),
        ) else {
            continue;
        };
        let d = crate::lower::geom::norm(crate::lower::geom::sub(b.position_m, a.position_m));
        // The angle of R_a^T R_b: acos((trace - 1) / 2).
        let trace: f64 = (0..3)
            .map(|c| {
                (0..3)
                    .map(|r| a.rotation[r][c] * b.rotation[r][c])
                    .sum::<f64>()
            })
            .sum();
        let angle = ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
        worst = (worst.0.max(d), worst.1.max(angle));
    }
    worst
}

impl Tolerance {
    /// One way (0 down, 1 up) for people: `7.9 cm (to its limit, the
    /// sensor moves 79 mm)`.
    pub fn way(&self, k: usize) -> String {
        let (value, limit) = if k == 0 {
            (self.down, self.down_at_limit)
        } else {
            (self.up, self.up_at_limit)
        };
        let mut notes = Vec::new();
        if limit {
            notes.push("to its limit".to_string());
        }
        notes.extend(effect(self.moves_m[k], self.turns_deg[k]));
        let shown = super::sheet::with_unit(value, &self.unit);
        if notes.is_empty() {
            shown
        } else {
            format!("{shown} ({})", notes.join(", "))
        }
    }
}

/// A tolerance's end for people: `the sensor moves 15 mm`, `turns 2.1 deg`
/// (what is not zero).
fn effect(moves_m: f64, turns_deg: f64) -> Option<String> {
    let moves = (moves_m >= 5e-4).then(|| format!("moves {:.0} mm", moves_m * 1e3));
    let turns = (turns_deg >= 0.05).then(|| format!("turns {turns_deg:.1} deg"));
    match (moves, turns) {
        (Some(m), Some(t)) => Some(format!("the sensor {m} and {t}")),
        (Some(m), None) => Some(format!("the sensor {m}")),
        (None, Some(t)) => Some(format!("the sensor {t}")),
        (None, None) => None,
    }
}

/// `3 cm, depth_cam 640x480, ...`: a scenario's resolution, for people.
pub fn resolution(scenario: &Scenario) -> String {
    let mut parts = vec![crate::units::show(scenario.workcell.cell_m, "cm")];
    parts.extend(
        scenario
            .sensors
            .iter()
            .map(|s| format!("{} {}x{}", s.name, s.width_px, s.height_px)),
    );
    parts.join(", ")
}

/// Whether J at s moved by `sign * t` along parameter `i` is at most `limit`.
fn within(evaluator: &Evaluator, s: &[f64], i: usize, sign: f64, t: f64, limit: f64) -> bool {
    let mut x = s.to_vec();
    x[i] += sign * t;
    evaluator.evaluate(&x).is_ok_and(|e| e.j <= limit)
}

/// How far parameter `i` may move in direction `sign`, at most `reach`,
/// with J at most `limit`, and whether `reach` ends the move first: steps
/// from 1 % of the range, doubled until J exceeds the limit, then the
/// bracket halved `BISECTIONS` times (the largest step known to stay
/// within).
fn one_way(
    evaluator: &Evaluator,
    scenario: &Scenario,
    s: &[f64],
    i: usize,
    sign: f64,
    reach: f64,
    limit: f64,
) -> (f64, bool) {
    let p = &scenario.params[i];
    let ok = |t: f64| within(evaluator, s, i, sign, t, limit);
    let mut good = 0.0;
    let mut step = 0.01 * (p.upper - p.lower);
    let mut bad = None;
    for _ in 0..=DOUBLINGS {
        let t = step.min(reach);
        if !ok(t) {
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
        if ok(mid) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    (good, false)
}

/// How far s may move along parameter `i` in direction `sign` and stay in
/// `A s <= b` (equalities pin it: 0). A reach of rounding noise (below
/// 1e-9 of the parameter's range) is none, so that no search evaluates a
/// hair away from s.
fn feasible_reach(scenario: &Scenario, polytope: &Polytope, s: &[f64], i: usize, sign: f64) -> f64 {
    if polytope.equalities.iter().any(|row| row.coeffs[i] != 0.0) {
        return 0.0;
    }
    let range = scenario.params[i].upper - scenario.params[i].lower;
    let reach = polytope
        .inequalities
        .iter()
        .filter(|row| sign * row.coeffs[i] > 0.0)
        .map(|row| {
            let slack = row.rhs - row.coeffs.iter().zip(s).map(|(a, x)| a * x).sum::<f64>();
            (slack / (sign * row.coeffs[i])).max(0.0)
        })
        .fold(f64::INFINITY, f64::min);
    if reach > 1e-9 * range { reach } else { 0.0 }
}

/// The profiles of every parameter that may move, and the map of the two
/// most sensitive, on the search level. `found` holds each parameter's
/// (down, up) tolerances (SI) as `robustness` found them.
fn landscape(
    scenario: &Scenario,
    evaluator: &Evaluator,
    polytope: &Polytope,
    s: &[f64],
    found: &[(f64, bool)],
) -> Option<Landscape> {
    let j = evaluator.evaluate(s).ok()?.j;
    if !(j.is_finite() && j > 0.0) {
        return None;
    }
    // Per parameter, the offsets (SI) from s, increasing, 0 among them.
    let offsets = |i: usize, side: usize| -> Vec<f64> {
        let p = &scenario.params[i];
        let range = p.upper - p.lower;
        let span = |sign: f64, tolerance: f64| {
            let wanted = (PROFILE_TOLERANCES * tolerance).max(0.05 * range);
            wanted.min(feasible_reach(scenario, polytope, s, i, sign))
        };
        let (down, up) = (span(-1.0, found[2 * i].0), span(1.0, found[2 * i + 1].0));
        let mut out: Vec<f64> = (1..=side)
            .rev()
            .map(|k| -down * k as f64 / side as f64)
            .filter(|&t| t < 0.0)
            .collect();
        out.push(0.0);
        out.extend(
            (1..=side)
                .map(|k| up * k as f64 / side as f64)
                .filter(|&t| t > 0.0),
        );
        out
    };
    let movable: Vec<usize> = (0..scenario.params.len())
        .filter(|&i| offsets(i, 1).len() > 1)
        .collect();
    let relative = |x: &[f64]| -> Option<f64> {
        evaluator
            .evaluate(x)
            .ok()
            .map(|e| e.j / j)
            .filter(|r| r.is_finite())
    };
    let profile_of = |i: usize, steps: &[f64]| -> Profile {
        let p = &scenario.params[i];
        Profile {
            parameter: p.name.clone(),
            unit: p.display_unit.clone(),
            values: steps
                .iter()
                .map(|t| crate::units::from_si(s[i] + t, &p.display_unit))
                .collect(),
            relative_j: Vec::new(),
        }
    };
    // Every profile's points in one parallel pass, in a fixed order.
    let steps: Vec<(usize, Vec<f64>)> = movable
        .iter()
        .map(|&i| (i, offsets(i, PROFILE_SIDE)))
        .collect();
    let points: Vec<(usize, f64)> = steps
        .iter()
        .flat_map(|(i, ts)| ts.iter().map(move |&t| (*i, t)))
        .collect();
    let values: Vec<Option<f64>> = points
        .par_iter()
        .map(|&(i, t)| {
            let mut x = s.to_vec();
            x[i] += t;
            relative(&x)
        })
        .collect();
    let mut next = values.into_iter();
    let profiles: Vec<Profile> = steps
        .iter()
        .map(|(i, ts)| {
            let mut profile = profile_of(*i, ts);
            profile.relative_j = next.by_ref().take(ts.len()).collect();
            profile
        })
        .collect();
    // The map: the two movable parameters of least relative tolerance. An
    // end at a bound or constraint says nothing of J: the other end
    // counts (both, when both are at a limit).
    let mut ranked: Vec<(f64, usize)> = movable
        .iter()
        .map(|&i| {
            let p = &scenario.params[i];
            let ((down, down_limit), (up, up_limit)) = (found[2 * i], found[2 * i + 1]);
            let tolerance = match (down_limit, up_limit) {
                (true, false) => up,
                (false, true) => down,
                _ => down.min(up),
            };
            (tolerance / (p.upper - p.lower).max(f64::MIN_POSITIVE), i)
        })
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let map = (ranked.len() >= 2).then(|| {
        let (a, b) = (ranked[0].1.min(ranked[1].1), ranked[0].1.max(ranked[1].1));
        let (ta, tb) = (offsets(a, MAP_SIDE), offsets(b, MAP_SIDE));
        let grid: Vec<(f64, f64)> = ta
            .iter()
            .flat_map(|&x| tb.iter().map(move |&y| (x, y)))
            .collect();
        // Rows in parallel, each in order: along a row only b's sensor moves.
        let relative_j = grid
            .par_chunks(tb.len())
            .flat_map_iter(|row| {
                row.iter()
                    .map(|&(x, y)| {
                        let mut at = s.to_vec();
                        at[a] += x;
                        at[b] += y;
                        relative(&at)
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Map {
            x: profile_of(a, &ta),
            y: profile_of(b, &tb),
            relative_j,
        }
    });
    if profiles.is_empty() {
        return None;
    }
    Some(Landscape {
        resolution: resolution(evaluator.scenario()),
        j,
        profiles,
        map,
    })
}
