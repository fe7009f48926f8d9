//! Stage 2: sensors that can see no cell of the work cell, and `look at`
//! targets on the focal centre, decided from the geometry where it is
//! fixed or where a convex program settles it for every feasible
//! placement (`convex::Program`). `cellc eval` and `cellc solve` also warn
//! about a sensor that sees nothing at the placement they evaluate
//! (`prob::advice`), which covers what cannot be decided here.
//!
//! A sensor views the cone of its field of view (four half-spaces through
//! the focal centre) within its range. No cell is viewed when the cone
//! misses the grid's box (the work cell grown by half a cell, where the
//! cells end), when the nearest point of the box in the cone is beyond
//! the range's end, or when the range starts beyond the box's farthest
//! point. The box stands for the cells, so these verdicts are certain: a
//! cell whose centre is in range is within half a cell diagonal of the
//! nearest viewed point, which the margin on the range's end accounts for.

use super::convex::{AffineMount, Program, Solved, range_over};
use super::mounts::show_point;
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{Mount, Orientation, Scenario, Sensor, Span, Vec3};
use crate::lower::Grid;
use crate::lower::geom::{circle_axes, dot, norm, normalize, scale, sub};
use crate::lower::incidence::RangeAndSlices;
use crate::lower::view::ViewRegion;
use crate::polytope::Polytope;

/// A `look at` target this close to the focal centre gives no direction.
const TARGET_TOLERANCE_M: f64 = 1e-6;

/// Where a sensor's focal centre can be.
enum Mounts {
    /// Affine in s: the image of the placement polytope.
    Affine(AffineMount),
    /// On a circle: for the views, the point `centre + e` with e in a
    /// polygon that holds the circle (`circle_hull`).
    Circle {
        hull: AffineMount,
        polygon: Polytope,
    },
}

/// Sides of the polygon circumscribed about a circle mount: the polygon
/// reaches `1 / cos(pi / 32) - 1`, half a percent, beyond the circle.
const HULL_SIDES: usize = 32;

/// Why a sensor sees no cell.
#[derive(Debug, Clone, PartialEq)]
enum Blind {
    /// Its field of view misses the work cell.
    LooksAway,
    /// The nearest point of the work cell it could view is this far.
    BeyondRange { nearest_m: f64 },
    /// The work cell's farthest point is at most this far.
    RangeStartsBeyond { farthest_m: f64 },
}

impl Checker {
    /// `cell::check::look_at_mount` and `cell::check::sensor_sees_nothing`
    /// for every sensor. `placements` is the scenario's polytope, known to
    /// be non-empty.
    pub(super) fn check_views(&mut self, scenario: &Scenario, placements: &Polytope) {
        let grid = Grid::from_workcell(&scenario.workcell);
        for (index, sensor) in scenario.sensors.iter().enumerate() {
            let mounts = match AffineMount::of(&sensor.mount, scenario.params.len()) {
                Some(mount) => Mounts::Affine(mount),
                None => match circle_hull(sensor) {
                    Some((hull, polygon)) => Mounts::Circle { hull, polygon },
                    None => continue, // a degenerate circle: the pose's diagnostic
                },
            };
            if self.check_target(scenario, sensor, &mounts, placements) {
                continue; // no pose at all
            }
            // A light curtain's beams start along its emitter, not at its
            // mount alone: the distance tests below do not apply.
            if matches!(sensor.projection, crate::ir::Projection::Parallel { .. }) {
                continue;
            }
            if let Some(blind) = blind(scenario, index, &grid, &mounts, placements) {
                self.report_blind(sensor, &mounts, &blind);
            }
        }
    }

    /// Reports a `look at` target on the focal centre: an error when the
    /// mount is fixed (the sensor has no pose; returns true), a warning when
    /// some placements put the focal centre on it.
    fn check_target(
        &mut self,
        scenario: &Scenario,
        sensor: &Sensor,
        mounts: &Mounts,
        placements: &Polytope,
    ) -> bool {
        let Orientation::LookAt { target_m, .. } = &sensor.orientation else {
            return false;
        };
        let spans = self.sensor_spans.get(&sensor.name).copied();
        let look = spans.map(|s| s.look).or(sensor.span).unwrap_or_default();
        let mount = spans.map(|s| s.mount).or(sensor.span).unwrap_or_default();
        let example = match mounts {
            Mounts::Affine(m) if m.is_fixed() => {
                if norm(sub(m.constant_m, *target_m)) > TARGET_TOLERANCE_M {
                    return false;
                }
                self.push(
                    Diagnostic::error(
                        codes::LOOK_AT_MOUNT,
                        format!(
                            "sensor `{}` looks at its own focal centre {} m, so it has no direction to look in",
                            sensor.name,
                            show_point(*target_m)
                        ),
                        look,
                        "the target is the mount point",
                    )
                    .with_secondary(mount, "the focal centre")
                    .with_help("look at a point away from the mount, such as the middle of the work cell, or use `look along DIR`"),
                );
                return true;
            }
            Mounts::Affine(m) => {
                let program = Program::over(placements, 0);
                let g: Vec<Vec<f64>> = (0..3).map(|a| m.row_in(a, placements.dim)).collect();
                match program.least_squares(&g, &sub(m.constant_m, *target_m)) {
                    Some((value, s)) if value.sqrt() <= TARGET_TOLERANCE_M => s,
                    _ => return false,
                }
            }
            Mounts::Circle { .. } => {
                match circle_through(scenario, sensor, *target_m, placements) {
                    Some(s) => s,
                    None => return false,
                }
            }
        };
        let at: Vec<String> = sensor
            .mount
            .params_used()
            .iter()
            .map(|&i| {
                let p = &scenario.params[i];
                format!(
                    "{} = {}",
                    p.name,
                    super::params::fmt_in(example[i], &p.display_unit)
                )
            })
            .collect();
        self.push(
            Diagnostic::warning(
                codes::LOOK_AT_MOUNT,
                format!(
                    "some placements put sensor `{}`'s focal centre on its `look at` target (for example at {}), where it has no direction to look in",
                    sensor.name,
                    at.join(", ")
                ),
                look,
                "the target is on the mount",
            )
            .with_secondary(mount, "this mount reaches the target")
            .with_help("those placements cannot be evaluated; move the target off the mount, or add a constraint that keeps the mount away from it"),
        );
        false
    }

    fn report_blind(&mut self, sensor: &Sensor, mounts: &Mounts, blind: &Blind) {
        let spans = self.sensor_spans.get(&sensor.name).copied();
        let name = sensor.span.unwrap_or_default();
        let fixed = matches!(mounts, Mounts::Affine(m) if m.is_fixed());
        let placement = if fixed { "" } else { " at any placement" };
        let range_text = |(low, high): (f64, f64)| {
            if high.is_finite() {
                format!("{} .. {}", show_m(low), show_m(high))
            } else {
                format!("{} and beyond", show_m(low))
            }
        };
        let range = sensor.range_m.unwrap_or((0.0, f64::INFINITY));
        let (message, secondary, help): (String, Option<(Span, &str)>, &str) = match blind {
            Blind::LooksAway => (
                format!(
                    "sensor `{}` sees no cell{placement}: its field of view points away from the work cell",
                    sensor.name
                ),
                spans.map(|s| (s.look, "it looks this way")),
                "point it at the work cell, for example `look at` a point in the middle of the cell",
            ),
            Blind::BeyondRange { nearest_m } => (
                format!(
                    "sensor `{}` sees no cell{placement}: the nearest cell it could view is {} away, beyond its range of {}",
                    sensor.name,
                    show_m(*nearest_m),
                    range_text(range)
                ),
                spans.map(|s| (s.mount, "mounted here")),
                "bring the mount closer to the work cell, or use a sensor whose range reaches it",
            ),
            Blind::RangeStartsBeyond { farthest_m } => (
                format!(
                    "sensor `{}` sees no cell{placement}: its range of {} starts beyond the work cell, whose farthest point is {} away",
                    sensor.name,
                    range_text(range),
                    show_m(*farthest_m)
                ),
                spans.and_then(|s| s.range).map(|span| (span, "the range")),
                "lower the range's minimum, or move the mount away from the work cell",
            ),
        };
        let mut d = Diagnostic::warning(
            codes::SENSOR_SEES_NOTHING,
            message,
            name,
            "sees no cell of the work cell",
        )
        .with_help(format!("it adds nothing to J; {help}"));
        if let Some((span, label)) = secondary {
            d = d.with_secondary(span, label);
        }
        self.push(d);
    }
}

/// `2.35 m`, `1.2e3 m`.
fn show_m(value_m: f64) -> String {
    crate::units::show(value_m, "m")
}

/// Why sensor `index` sees no cell at any feasible placement, when that is
/// certain from the geometry.
fn blind(
    scenario: &Scenario,
    index: usize,
    grid: &Grid,
    mounts: &Mounts,
    placements: &Polytope,
) -> Option<Blind> {
    let sensor = &scenario.sensors[index];
    let range = RangeAndSlices::of(sensor, grid);
    let half = 0.5 * grid.cell_m;
    let far_node: Vec3 =
        std::array::from_fn(|a| grid.origin_m[a] + (grid.dims[a] - 1) as f64 * grid.cell_m);
    let low: Vec3 = std::array::from_fn(|a| grid.origin_m[a] - half);
    let high: Vec3 = std::array::from_fn(|a| far_node[a] + half);
    // A cell whose centre is in range has a viewed point within half its
    // diagonal.
    let margin_m = 0.5 * 3f64.sqrt() * grid.cell_m;
    let cone = fixed_cone(scenario, index, mounts, &range);
    let (mount, polytope) = match mounts {
        Mounts::Affine(mount) => (mount, placements),
        Mounts::Circle { hull, polygon } => (hull, polygon),
    };
    let n = polytope.dim;
    // The nearest point x of the box in the cone from p, over (s, x):
    // |x - p(s)|^2.
    let mut program = Program::over(polytope, 3);
    for a in 0..3 {
        program.bound(n + a, low[a], high[a]);
    }
    if let Some(normals) = &cone {
        for normal in normals {
            // normal . (x - p(s)) >= 0.
            let mut row = vec![0.0; n + 3];
            for (i, x) in row.iter_mut().enumerate().take(n) {
                *x = (0..3).map(|a| normal[a] * mount.rows[a][i]).sum();
            }
            for a in 0..3 {
                row[n + a] = -normal[a];
            }
            program.at_most(row, -dot(*normal, mount.constant_m));
        }
    }
    let g: Vec<Vec<f64>> = (0..3)
        .map(|a| {
            let mut row: Vec<f64> = mount.rows[a].iter().map(|x| -x).collect();
            row.resize(n + 3, 0.0);
            row[n + a] = 1.0;
            row
        })
        .collect();
    let h = scale(mount.constant_m, -1.0);
    match program.solve_least_squares(&g, &h) {
        Solved::Infeasible if cone.is_some() => return Some(Blind::LooksAway),
        Solved::Optimal(value, _) => {
            let nearest_m = value.max(0.0).sqrt();
            if nearest_m >= range.range_max_m + margin_m {
                return Some(Blind::BeyondRange { nearest_m });
            }
        }
        _ => return None,
    }
    let farthest_m = farthest_over_affine(mount, polytope, low, high)?;
    (range.range_min_m > farthest_m).then_some(Blind::RangeStartsBeyond { farthest_m })
}

/// A circle mount as an affine one, `p = centre + e`, over a polytope of
/// offsets e that holds the circle: e in the circle's plane and inside the
/// regular polygon of `HULL_SIDES` sides circumscribed about it. What
/// holds for every point of the polygon holds for every point of the
/// circle.
fn circle_hull(sensor: &Sensor) -> Option<(AffineMount, Polytope)> {
    let Mount::Circle {
        radius_m,
        normal,
        start_dir,
        ..
    } = &sensor.mount
    else {
        return None;
    };
    let centre_m = &sensor.mount.fixed_circle_centre()?;
    let normal = normalize(*normal)?;
    let (u, v) = circle_axes(normal, *start_dir)?;
    let row = |coeffs: Vec3, rhs: f64| crate::polytope::Row {
        coeffs: coeffs.to_vec(),
        rhs,
        origin: crate::polytope::RowOrigin::Constraint(usize::MAX),
    };
    let inequalities = (0..HULL_SIDES)
        .map(|k| {
            let angle = std::f64::consts::TAU * k as f64 / HULL_SIDES as f64;
            let side = crate::lower::geom::add(scale(u, angle.cos()), scale(v, angle.sin()));
            row(side, *radius_m)
        })
        .collect();
    let polygon = Polytope {
        dim: 3,
        inequalities,
        equalities: vec![row(normal, 0.0)],
    };
    let hull = AffineMount {
        rows: std::array::from_fn(|a| (0..3).map(|b| f64::from(u8::from(a == b))).collect()),
        constant_m: *centre_m,
    };
    Some((hull, polygon))
}

/// The inward normals of the sensor's field of view when its orientation
/// does not depend on s (a fixed axis, a fixed pan and tilt, or a `look
/// at` from a fixed mount), from its pose at the start.
fn fixed_cone(
    scenario: &Scenario,
    index: usize,
    mounts: &Mounts,
    range: &RangeAndSlices,
) -> Option<[Vec3; 4]> {
    let sensor = &scenario.sensors[index];
    let fixed = match &sensor.orientation {
        Orientation::Direction { .. } => true,
        Orientation::PanTilt { pan, tilt, roll } => {
            pan.terms.is_empty() && tilt.terms.is_empty() && roll.terms.is_empty()
        }
        Orientation::LookAt { .. } => matches!(mounts, Mounts::Affine(m) if m.is_fixed()),
        Orientation::LookAtMoving { target, .. } => {
            target.iter().all(|a| a.terms.is_empty())
                && matches!(mounts, Mounts::Affine(m) if m.is_fixed())
        }
    };
    if !fixed {
        return None;
    }
    let pose = crate::lower::sensor_pose(scenario, index, &scenario.start()).ok()?;
    ViewRegion::new(&pose, sensor.width_px, sensor.height_px, range)
        .and_then(|r| r.inward_normals())
}

/// The distance from `p` to the farthest corner of the box `[low, high]`.
fn farthest_corner(p: Vec3, low: Vec3, high: Vec3) -> f64 {
    (0..3)
        .map(|a| (p[a] - low[a]).abs().max((high[a] - p[a]).abs()).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// An upper bound of the distance from the affine mount to the farthest
/// point of the box, over the placements: the distance to the farthest
/// corner is convex in the focal centre, so over the mount's bounding box
/// (six LPs) it is largest at one of that box's corners.
fn farthest_over_affine(
    mount: &AffineMount,
    placements: &Polytope,
    low: Vec3,
    high: Vec3,
) -> Option<f64> {
    if mount.is_fixed() {
        return Some(farthest_corner(mount.constant_m, low, high));
    }
    let program = Program::over(placements, 0);
    let mut extent = [[0.0; 2]; 3];
    for (a, bounds) in extent.iter_mut().enumerate() {
        let row = mount.rows[a].clone();
        let negated: Vec<f64> = row.iter().map(|x| -x).collect();
        let least = program.least_linear(&row)?;
        let most = -program.least_linear(&negated)?;
        *bounds = [mount.constant_m[a] + least, mount.constant_m[a] + most];
    }
    Some(
        (0..8)
            .map(|corner| {
                let p: Vec3 = std::array::from_fn(|a| extent[a][(corner >> a) & 1]);
                farthest_corner(p, low, high)
            })
            .fold(0.0, f64::max),
    )
}

/// A feasible s that puts a circle mount's focal centre on `target`, when
/// the target lies on the circle within the arc the placements reach.
fn circle_through(
    scenario: &Scenario,
    sensor: &Sensor,
    target: Vec3,
    placements: &Polytope,
) -> Option<Vec<f64>> {
    let Mount::Circle {
        radius_m,
        normal,
        start_dir,
        from_rad,
        to_rad,
        at,
        ..
    } = &sensor.mount
    else {
        return None;
    };
    let centre_m = &sensor.mount.fixed_circle_centre()?;
    let normal = normalize(*normal)?;
    let (u, v) = circle_axes(normal, *start_dir)?;
    let d = sub(target, *centre_m);
    let (x, y) = (dot(d, u), dot(d, v));
    if dot(d, normal).abs() > TARGET_TOLERANCE_M
        || ((x * x + y * y).sqrt() - radius_m).abs() > TARGET_TOLERANCE_M
        || to_rad == from_rad
    {
        return None;
    }
    let angle = y.atan2(x);
    let (low, high) = range_over(placements, at)?;
    // t = from + at (to - from) = angle + 2 pi k for some k, at in [low, high].
    let span = to_rad - from_rad;
    let (t_low, t_high) = {
        let (a, b) = (from_rad + low * span, from_rad + high * span);
        (a.min(b), a.max(b))
    };
    let tau = std::f64::consts::TAU;
    let slack = TARGET_TOLERANCE_M / radius_m.max(TARGET_TOLERANCE_M);
    let k = ((t_low - slack - angle) / tau).ceil();
    let t = angle + k * tau;
    if t > t_high + slack {
        return None;
    }
    super::convex::placement_where(placements, &scenario.start(), at, (t - from_rad) / span)
}
