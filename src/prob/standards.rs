//! Stage 4, beside the cost: the minimum distances of ISO 13855 ("Safety of
//! machinery: positioning of safeguards with respect to the approach
//! speeds of parts of the human body") for the scanners and light curtains
//! of a placement, checked against the robot's reach (docs/model.md,
//! "Safety distances").
//!
//! A protective device must detect a person far enough from the hazard
//! that the machine has stopped before they reach it:
//! `S = K (t1 + t2) + C`, with K the approach speed, t1 the sensor's
//! response time, t2 the robot's stopping time and C an intrusion
//! allowance.
//!
//! - A light curtain or grid (approach perpendicular to its field), of
//!   detection capability d: for `d <= 40 mm`,
//!   `S = 2000 mm/s T + 8 (d - 14 mm)`, at least 100 mm; when that exceeds
//!   500 mm, `S = 1600 mm/s T + 8 (d - 14 mm)`, at least 500 mm. For
//!   `d > 40 mm` (multi-beam grids, body detection),
//!   `S = 1600 mm/s T + 850 mm`. The check: no cell the robot reaches is
//!   nearer than S to the curtain's field.
//! - A horizontal scanner (approach parallel to its field), its scan plane
//!   at height H: `S = 1600 mm/s T + C + Z_T`, `C = 1200 mm - 0.4 H` but at
//!   least 850 mm, `Z_T = 100 mm` (the scanners' measurement tolerance in
//!   their manuals; the further Z_R they add near reflective surfaces is
//!   not modelled), H above the work cell's floor. H must be at least
//!   `15 (d - 50 mm)` and at most 1000 mm.
//!   The check: a person's leg (an object as wide as the detection
//!   capability) at any point of the floor plan, at the scan plane's
//!   height, within S of the robot's reach and from which a person could
//!   walk straight to it, and where a leg fits (not inside an obstacle or
//!   a gap narrower than the leg), is at least partly inside the protective field
//!   of a scanner (within its range and angles, with no static obstacle in
//!   between): a shadow narrower than the leg hides nothing.
//!
//! The robot's reach is every cell where P_R > 0 (a conservative hazard:
//! every cell the sampled configurations touch). Distances are measured
//! between cell centres and the field, less half a cell diagonal, so a
//! placement that passes does so with that margin.

// `!(x > 0.0)` is deliberate: a NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::ir::{Projection, Scenario, Sensor, Vec3};
use crate::lower::PixelRays;
use crate::lower::geom::{dot, norm, sub};
use crate::lower::projection::FanCoords;
use crate::lower::raycast::Castable;
use crate::lower::{Grid, Priors, SensorPose};
use serde::Serialize;

/// `cell::eval::safety_distance`.
pub const SAFETY_DISTANCE: &str = "cell::eval::safety_distance";
/// `cell::eval::safety_unchecked`.
pub const SAFETY_UNCHECKED: &str = "cell::eval::safety_unchecked";

/// The scanners' measurement tolerance Z_T (SICK and Pilz manuals).
pub const SCANNER_TOLERANCE_M: f64 = 0.1;
/// How many of the nearest hazard columns a walk from a point may head for.
const WALK_TARGETS: usize = 8;
/// The detection capability a scanner is taken to have when the scenario
/// does not say (legs).
pub const DEFAULT_SCANNER_DETECTION_M: f64 = 0.07;

/// What a guard must satisfy, and how far it is from it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SafetyFinding {
    pub sensor: String,
    /// `perpendicular` (a light curtain) or `parallel` (a scanner).
    pub approach: &'static str,
    /// S, metres.
    pub required_m: f64,
    /// The formula with the scenario's numbers.
    pub formula: String,
    /// A curtain: the distance from its field to the nearest cell the
    /// robot reaches. A scanner: the distance from the robot's reach within
    /// which every point is in a protective field.
    pub reach_m: f64,
    /// A scanner: the share of the points within S of the robot's reach
    /// that a protective field covers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub covered: Option<f64>,
    /// A scanner: the uncovered point nearest the robot's reach.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncovered_at_m: Option<Vec3>,
    /// `max(0, S - reach)`; for a scanner also how far its plane is below
    /// or above the heights the standard allows, if that is more.
    pub shortfall_m: f64,
    /// What else the standard asks that the placement does not meet.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl SafetyFinding {
    pub fn ok(&self) -> bool {
        self.shortfall_m <= 0.0 && self.notes.is_empty()
    }
}

/// A guard that cannot be checked, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unchecked {
    pub sensor: String,
    pub reason: String,
}

/// ISO 13855's S for an approach perpendicular to the field (a light
/// curtain or grid) of detection capability `d_m`, after `t_s` seconds.
pub fn perpendicular_distance_m(t_s: f64, d_m: f64) -> (f64, String) {
    let d_mm = d_m * 1e3;
    let t_ms = t_s * 1e3;
    if d_mm > 40.0 {
        let s = 1.6 * t_ms + 850.0;
        return (
            s * 1e-3,
            format!("S = 1600 mm/s x {t_ms:.0} ms + 850 mm = {s:.0} mm (d = {d_mm:.0} mm > 40 mm)"),
        );
    }
    let c = 8.0 * (d_mm - 14.0).max(0.0);
    let c_text = if d_mm > 14.0 {
        format!("8 x ({d_mm:.0} - 14) mm")
    } else {
        "0 mm".to_string()
    };
    let at_least = |value: f64, floor: f64| {
        if value < floor {
            format!(", at least {floor:.0} mm")
        } else {
            String::new()
        }
    };
    let fast = 2.0 * t_ms + c;
    if fast.max(100.0) <= 500.0 {
        return (
            fast.max(100.0) * 1e-3,
            format!(
                "S = 2000 mm/s x {t_ms:.0} ms + {c_text} = {fast:.0} mm{}",
                at_least(fast, 100.0)
            ),
        );
    }
    let slow = 1.6 * t_ms + c;
    (
        slow.max(500.0) * 1e-3,
        format!(
            "S = 1600 mm/s x {t_ms:.0} ms + {c_text} = {slow:.0} mm{} (2000 mm/s gives more than 500 mm)",
            at_least(slow, 500.0)
        ),
    )
}

/// ISO 13855's S for an approach parallel to a scanner's field at height
/// `h_m`, with measurement tolerance `z_m`, after `t_s` seconds.
pub fn parallel_distance_m(t_s: f64, h_m: f64, z_m: f64) -> (f64, String) {
    let (t_ms, h_mm, z_mm) = (t_s * 1e3, h_m * 1e3, z_m * 1e3);
    let c = (1200.0 - 0.4 * h_mm).max(850.0);
    let s = 1.6 * t_ms + c + z_mm;
    let c_text = if c > 1200.0 - 0.4 * h_mm {
        format!("850 mm (1200 - 0.4 x {h_mm:.0} is less)")
    } else {
        format!("(1200 - 0.4 x {h_mm:.0}) mm")
    };
    (
        s * 1e-3,
        format!("S = 1600 mm/s x {t_ms:.0} ms + {c_text} + {z_mm:.0} mm = {s:.0} mm"),
    )
}

/// Whether a sensor is a guard the standard speaks of.
pub fn is_guard(sensor: &Sensor) -> bool {
    !sensor.projection.is_pinhole()
}

/// The robot's reach and the static obstacles, prepared once per scenario.
#[derive(Debug, Clone)]
pub struct Safety {
    /// Centres of the cells the robot reaches.
    hazard_m: Vec<Vec3>,
    /// Per floor-plan column (`ix + nx iy`): whether the robot reaches it.
    footprint: Vec<bool>,
    dims: [usize; 3],
    origin_m: Vec3,
    cell_m: f64,
    obstacles: Vec<Castable>,
    shapes: Vec<crate::ir::Shape>,
    stopping_s: Option<f64>,
    /// The scenario (or operating condition) has no robot.
    robotless: bool,
    /// The floor: the work cell's lowest z.
    floor_m: f64,
}

impl Safety {
    /// `None` when the scenario has no scanner or light curtain.
    pub fn new(scenario: &Scenario, grid: &Grid, priors: &Priors) -> Option<Safety> {
        if !scenario.sensors.iter().any(is_guard) {
            return None;
        }
        let [nx, ny, _] = grid.dims;
        let mut footprint = vec![false; nx * ny];
        let mut hazard_m = Vec::new();
        for (index, &p) in priors.p_robot.iter().enumerate() {
            if p > 0.0 {
                let c = grid.coords(index);
                footprint[c[0] + nx * c[1]] = true;
                hazard_m.push(grid.centre(index));
            }
        }
        let shapes: Vec<_> = scenario.obstacles.iter().map(|o| o.shape.clone()).collect();
        let stopping_s = scenario
            .robots
            .iter()
            .map(|r| r.stopping_s)
            .collect::<Option<Vec<f64>>>()
            .and_then(|t| t.into_iter().reduce(f64::max));
        Some(Safety {
            hazard_m,
            footprint,
            dims: grid.dims,
            origin_m: grid.origin_m,
            cell_m: grid.cell_m,
            obstacles: shapes.iter().map(Castable::new).collect(),
            shapes,
            stopping_s,
            robotless: scenario.robots.is_empty(),
            floor_m: scenario.workcell.min_m[2],
        })
    }

    /// Every guard's finding at the poses `poses` (one per sensor of the
    /// scenario), and the guards that cannot be checked.
    pub fn check(
        &self,
        scenario: &Scenario,
        poses: &[SensorPose],
    ) -> (Vec<SafetyFinding>, Vec<Unchecked>) {
        let mut findings = Vec::new();
        let mut unchecked = Vec::new();
        for (sensor, pose) in scenario.sensors.iter().zip(poses) {
            if !is_guard(sensor) {
                continue;
            }
            let why = match (self.robotless, self.stopping_s, sensor.response_s) {
                (true, _, _) => {
                    Some("the scenario has no robot, so there is no hazard".to_string())
                }
                (false, None, _) => Some(
                    "the robot's stopping time is not given (`stopping 300 ms` in its block)"
                        .into(),
                ),
                (false, _, None) => Some(format!(
                    "its response time is not given (`response 60 ms` in `{}`)",
                    sensor.name
                )),
                _ if self.hazard_m.is_empty() => {
                    Some("the robot reaches no cell of the work cell".to_string())
                }
                _ => None,
            };
            if let Some(reason) = why {
                unchecked.push(Unchecked {
                    sensor: sensor.name.clone(),
                    reason,
                });
                continue;
            }
            let t_s = self.stopping_s.unwrap_or(0.0) + sensor.response_s.unwrap_or(0.0);
            findings.push(match &sensor.projection {
                Projection::Parallel { length_m, .. } => self.curtain(sensor, pose, *length_m, t_s),
                _ => self.scanner(scenario, sensor, pose, poses, t_s),
            });
        }
        (findings, unchecked)
    }

    /// Half a cell's diagonal: the hazard may be anywhere in its cell.
    fn margin_m(&self) -> f64 {
        0.5 * 3f64.sqrt() * self.cell_m
    }

    fn curtain(
        &self,
        sensor: &Sensor,
        pose: &SensorPose,
        length_m: f64,
        t_s: f64,
    ) -> SafetyFinding {
        let d_m = sensor.detection_m.unwrap_or(match &pose.projection {
            crate::lower::PixelRays::Parallel { spacing_m, .. } => *spacing_m,
            _ => 0.0,
        });
        let (required_m, formula) = perpendicular_distance_m(t_s, d_m);
        let column = |c: usize| {
            [
                pose.rotation[0][c],
                pose.rotation[1][c],
                pose.rotation[2][c],
            ]
        };
        let up = column(1).map(|v| -v);
        let axis = column(2);
        let (near, far) = sensor.range_m.unwrap_or((0.0, 0.0));
        // The distance from a point to the field's rectangle.
        let distance = |p: Vec3| {
            let d = sub(p, pose.position_m);
            let a = dot(d, up);
            let b = dot(d, axis);
            let (ca, cb) = (a.clamp(0.0, length_m), b.clamp(near, far));
            let off: Vec3 = std::array::from_fn(|i| d[i] - ca * up[i] - cb * axis[i]);
            norm(off)
        };
        let nearest = self
            .hazard_m
            .iter()
            .map(|&p| distance(p))
            .fold(f64::INFINITY, f64::min);
        let reach_m = (nearest - self.margin_m()).max(0.0);
        SafetyFinding {
            sensor: sensor.name.clone(),
            approach: "perpendicular",
            required_m,
            formula,
            reach_m,
            covered: None,
            uncovered_at_m: None,
            shortfall_m: (required_m - reach_m).max(0.0),
            notes: Vec::new(),
        }
    }

    fn scanner(
        &self,
        scenario: &Scenario,
        sensor: &Sensor,
        pose: &SensorPose,
        poses: &[SensorPose],
        t_s: f64,
    ) -> SafetyFinding {
        // The scan plane's height above the floor (the work cell's lowest
        // face), and the points checked at the plane.
        let z_m = pose.position_m[2];
        let h_m = z_m - self.floor_m;
        let (required_m, formula) = parallel_distance_m(t_s, h_m, SCANNER_TOLERANCE_M);
        let d_m = sensor.detection_m.unwrap_or(DEFAULT_SCANNER_DETECTION_M);
        let mut notes = Vec::new();
        // How far the plane is from the heights the standard allows: part
        // of the shortfall, so that the search can act on it.
        let mut height_short_m = 0.0f64;
        let lowest_m = (15.0 * (d_m - 0.05)).max(0.0);
        if h_m < lowest_m - 1e-9 {
            height_short_m = height_short_m.max(lowest_m - h_m);
            notes.push(format!(
                "the scan plane is {:.0} mm high, below the {:.0} mm ISO 13855 asks for a detection capability of {:.0} mm (H >= 15 (d - 50 mm))",
                h_m * 1e3,
                lowest_m * 1e3,
                d_m * 1e3
            ));
        }
        if h_m > 1.0 + 1e-9 {
            height_short_m = height_short_m.max(h_m - 1.0);
            notes.push(format!(
                "the scan plane is {:.0} mm high, above the 1000 mm ISO 13855 allows for a horizontal field",
                h_m * 1e3
            ));
        }
        // The points within S of the reach, from which a person can walk
        // straight to it, at the scan plane's height.
        let [nx, ny, _] = self.dims;
        let hazard_columns: Vec<[f64; 2]> = (0..nx * ny)
            .filter(|&c| self.footprint[c])
            .map(|c| self.column_centre(c))
            .collect();
        let margin = self.margin_m();
        let (mut band, mut covered) = (0usize, 0usize);
        let mut worst: Option<(f64, Vec3)> = None;
        for c in 0..nx * ny {
            if self.footprint[c] {
                continue;
            }
            let [x, y] = self.column_centre(c);
            // The nearest hazard columns, nearest first.
            let mut nearest = [(f64::INFINITY, [0.0; 2]); WALK_TARGETS];
            for h in &hazard_columns {
                let d = ((h[0] - x).powi(2) + (h[1] - y).powi(2)).sqrt();
                if d < nearest[WALK_TARGETS - 1].0 {
                    nearest[WALK_TARGETS - 1] = (d, *h);
                    nearest.sort_by(|a, b| a.0.total_cmp(&b.0));
                }
            }
            if !nearest[0].0.is_finite() {
                break;
            }
            // Distances from the reach, less the cells' half diagonals.
            let dist = (nearest[0].0 - margin).max(0.0);
            if dist > required_m {
                continue;
            }
            let point = [x, y, z_m];
            let walks = nearest
                .iter()
                .filter(|(d, _)| d.is_finite())
                .any(|(_, h)| !self.walk_blocked(point, [h[0], h[1], z_m]));
            if !self.leg_fits(point, d_m) || !walks {
                continue;
            }
            band += 1;
            let seen = scenario
                .sensors
                .iter()
                .zip(poses)
                .filter(|(s, _)| matches!(s.projection, Projection::Fan { .. }))
                .any(|(s, p)| {
                    let d = s.detection_m.unwrap_or(DEFAULT_SCANNER_DETECTION_M);
                    self.detects(s, p, point, d)
                });
            if seen {
                covered += 1;
            } else if worst.is_none_or(|(d, _)| dist < d) {
                worst = Some((dist, point));
            }
        }
        let reach_m = worst.map_or(required_m, |(d, _)| d);
        SafetyFinding {
            sensor: sensor.name.clone(),
            approach: "parallel",
            required_m,
            formula,
            reach_m,
            covered: Some(if band == 0 {
                1.0
            } else {
                covered as f64 / band as f64
            }),
            uncovered_at_m: worst.map(|(_, p)| p),
            shortfall_m: (required_m - reach_m).max(height_short_m).max(0.0),
            notes,
        }
    }

    fn column_centre(&self, c: usize) -> [f64; 2] {
        let nx = self.dims[0];
        [
            self.origin_m[0] + (c % nx) as f64 * self.cell_m,
            self.origin_m[1] + (c / nx) as f64 * self.cell_m,
        ]
    }

    /// Whether a leg as wide as `d_m` can stand at `p`: its middle and
    /// its four sides along x and y are outside every static obstacle (no
    /// one stands inside a fence, or in a gap narrower than a leg).
    fn leg_fits(&self, p: Vec3, d_m: f64) -> bool {
        let r = 0.5 * d_m;
        [[0.0, 0.0], [r, 0.0], [-r, 0.0], [0.0, r], [0.0, -r]]
            .iter()
            .all(|o| {
                let q = [p[0] + o[0], p[1] + o[1], p[2]];
                !self
                    .shapes
                    .iter()
                    .any(|s| crate::lower::shape::contains(s, q))
            })
    }

    /// Whether a walk from `from` straight to the hazard at `to` meets a
    /// static obstacle first: one that does not hold the hazard point
    /// itself (a table under the robot's reach ends the walk at the
    /// hazard, it does not block it).
    fn walk_blocked(&self, from: Vec3, to: Vec3) -> bool {
        self.blocked_by(from, to, |shape| !crate::lower::shape::contains(shape, to))
    }

    /// Whether a static obstacle stands between two points.
    fn blocked(&self, from: Vec3, to: Vec3) -> bool {
        self.blocked_by(from, to, |_| true)
    }

    /// Whether an obstacle that `counts` stands between two points.
    fn blocked_by(&self, from: Vec3, to: Vec3, counts: impl Fn(&crate::ir::Shape) -> bool) -> bool {
        let d = sub(to, from);
        let length = norm(d);
        if !(length > 0.0) {
            return false;
        }
        let dir = d.map(|v| v / length);
        self.obstacles.iter().zip(&self.shapes).any(|(o, shape)| {
            o.interval(from, dir)
                .and_then(|i| i.forward())
                .is_some_and(|i| i.t_in < length)
                && counts(shape)
        })
    }

    /// Whether a scanner detects an object of width `d_m` standing at
    /// `p`: some part of it (its middle, or either edge across the line of
    /// sight) is in the protective field. A shadow narrower than the
    /// detection capability (a table leg's) cannot hide a leg.
    fn detects(&self, sensor: &Sensor, pose: &SensorPose, p: Vec3, d_m: f64) -> bool {
        let d = sub(p, pose.position_m);
        let across = norm([d[0], d[1], 0.0]);
        let side = if across > 0.0 {
            [-d[1] / across, d[0] / across, 0.0]
        } else {
            [0.0; 3]
        };
        [0.0, 0.5, -0.5].iter().any(|&f| {
            let q: Vec3 = std::array::from_fn(|i| p[i] + f * d_m * side[i]);
            self.in_field(sensor, pose, q)
        })
    }

    /// Whether a point is in a scanner's protective field: the field as
    /// the floor plan sees it (the fan's angles and range in its plane,
    /// whatever the point's height above or below the planes), in its
    /// line of sight.
    fn in_field(&self, sensor: &Sensor, pose: &SensorPose, p: Vec3) -> bool {
        let PixelRays::Fan {
            first_rad,
            step_rad,
            ..
        } = &pose.projection
        else {
            return false;
        };
        let f = FanCoords::of(&pose.rotation, *first_rad, sub(p, pose.position_m));
        let (near, far) = sensor.range_m.unwrap_or((0.0, f64::INFINITY));
        f.azimuth < step_rad * f64::from(sensor.width_px)
            && near <= f.across
            && f.across < far
            && !self.blocked(pose.position_m, [p[0], p[1], pose.position_m[2]])
    }
}

/// Diagnostics for findings that fail and guards left unchecked.
pub fn diagnostics(
    scenario: &Scenario,
    findings: &[SafetyFinding],
    unchecked: &[Unchecked],
) -> Vec<crate::diag::Diagnostic> {
    use crate::diag::Diagnostic;
    let span_of = |name: &str| {
        scenario
            .sensors
            .iter()
            .find(|s| s.name == name)
            .and_then(|s| s.span)
            .unwrap_or_default()
    };
    let mut out = Vec::new();
    for f in findings.iter().filter(|f| !f.ok()) {
        let mut message = if f.approach == "perpendicular" {
            format!(
                "light curtain `{}` is {:.0} mm from the robot's reach, ISO 13855 asks for {:.0} mm",
                f.sensor,
                f.reach_m * 1e3,
                f.required_m * 1e3
            )
        } else if f.reach_m < f.required_m {
            let at = f
                .uncovered_at_m
                .map(|p| format!(" (uncovered at ({:.2}, {:.2}) m)", p[0], p[1]))
                .unwrap_or_default();
            format!(
                "the protective fields cover {} % of the floor within {:.0} mm of the robot's reach, as scanner `{}` needs; they cover all of it only up to {:.0} mm{at}",
                percent_down(f.covered.unwrap_or(1.0)),
                f.required_m * 1e3,
                f.sensor,
                f.reach_m * 1e3
            )
        } else {
            format!(
                "scanner `{}` covers the floor within {:.0} mm of the robot's reach, but",
                f.sensor,
                f.required_m * 1e3
            )
        };
        for (i, note) in f.notes.iter().enumerate() {
            message.push_str(if i == 0 && f.reach_m >= f.required_m {
                " "
            } else {
                "; "
            });
            message.push_str(note);
        }
        out.push(
            Diagnostic::warning(SAFETY_DISTANCE, message, span_of(&f.sensor), "this guard")
                .with_help(format!(
                    "{}; move the guard, shorten the stopping or response time, or let the search keep the distance (`safety constrain` in `objective`)",
                    f.formula
                )),
        );
    }
    for u in unchecked {
        out.push(
            Diagnostic::warning(
                SAFETY_UNCHECKED,
                format!(
                    "the ISO 13855 distance of `{}` is not checked: {}",
                    u.sensor, u.reason
                ),
                span_of(&u.sensor),
                "this guard",
            )
            .with_help("give the robot's `stopping` time and the sensor's `response` time"),
        );
    }
    out
}

/// A share as a percentage with one decimal, rounded down, so that a
/// share short of 1 never reads as 100 %.
pub fn percent_down(share: f64) -> String {
    format!("{:.1}", (1000.0 * share).floor() / 10.0)
}

/// The penalty `safety constrain` adds to J: `weight * sum of shortfall^2`
/// (metres), 0 for a placement that meets every distance.
pub fn penalty(findings: &[SafetyFinding], weight: f64) -> f64 {
    weight
        * findings
            .iter()
            .map(|f| f.shortfall_m * f.shortfall_m)
            .sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The manuals' worked figures, computed by hand.
    #[test]
    fn the_distances_follow_the_standard() {
        // A 30 mm curtain, T = 100 ms: 2000 x 0.1 + 8 x 16 = 328 mm.
        let (s, _) = perpendicular_distance_m(0.1, 0.030);
        assert!((s - 0.328).abs() < 1e-12, "{s}");
        // T = 300 ms: 2000 gives 728 > 500, so 1600 x 0.3 + 128 = 608 mm.
        let (s, text) = perpendicular_distance_m(0.3, 0.030);
        assert!((s - 0.608).abs() < 1e-12, "{s}");
        assert!(text.contains("1600"));
        // 2000 mm/s gives 600 mm, 1600 mm/s 480 mm: at least 500 mm.
        let (s, _) = perpendicular_distance_m(0.3, 0.014);
        assert!((s - 0.5).abs() < 1e-12, "{s}");
        // T = 170 ms: 340 mm, below 500 mm, so 2000 mm/s stands.
        let (s, _) = perpendicular_distance_m(0.17, 0.014);
        assert!((s - 0.34).abs() < 1e-12, "{s}");
        // A 14 mm curtain, T = 20 ms: 40 mm, at least 100 mm.
        let (s, _) = perpendicular_distance_m(0.02, 0.014);
        assert!((s - 0.1).abs() < 1e-12, "{s}");
        // A body grid: 1600 x 0.25 + 850 = 1250 mm.
        let (s, _) = perpendicular_distance_m(0.25, 0.5);
        assert!((s - 1.25).abs() < 1e-12, "{s}");
        // A scanner at 300 mm, T = 62 + 300 ms: 579.2 + 1080 + 100.
        let (s, _) = parallel_distance_m(0.362, 0.3, 0.1);
        assert!((s - 1.7592).abs() < 1e-9, "{s}");
        // C is at least 850 mm: a plane at 900 mm gives 850, not 840.
        let (s, _) = parallel_distance_m(0.1, 0.9, 0.0);
        assert!((s - (0.16 + 0.85)).abs() < 1e-12, "{s}");
    }
}
