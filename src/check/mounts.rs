//! Stage 2: sensor mounts inside static obstacles, decided over the
//! feasible placements `A s <= b` (the constraints that couple parameters
//! included), not over each parameter's box.
//!
//! A focal centre affine in s (`mount point`, `mount rectangle`) sweeps a
//! convex set, the image of the polytope, and every obstacle is convex, so
//! whether some placement puts the focal centre inside one is a convex
//! program (`convex::Program`), exact whatever the obstacle's thickness. A
//! circle is not affine in s: its position `at` takes an interval of
//! values over the polytope (two LPs), which is sampled every millimetre of
//! arc. A mount inside an obstacle at every feasible placement (a fixed
//! point inside a wall) is certain, and an error.

use super::convex::{AffineMount, Program, placement_where, range_over};
use super::params::fmt_in;
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{Mount, Scenario, Sensor, Shape, Vec3};
use crate::lower::geom::{add, dot, mat_vec, normalize, scale, sub};
use crate::lower::shape::{contains, inflate};
use crate::polytope::Polytope;

/// How deep inside an obstacle a focal centre must lie to count as inside
/// it: a camera fixed to a wall has its focal centre on the wall's face,
/// where it belongs.
pub const MOUNT_DEPTH_M: f64 = 1e-3;

/// Distances within this of the obstacle's interior count as reaching it
/// (far below `MOUNT_DEPTH_M`, far above clarabel's accuracy).
const REACH_TOLERANCE_M: f64 = 1e-7;

/// Arc length between two samples of a circle mount.
const ARC_STEP_M: f64 = 1e-3;
/// At most this many samples along a circle mount.
const MAX_ARC_SAMPLES: usize = 200_000;

/// Whether the feasible placements put a focal centre inside an obstacle.
#[derive(Debug, Clone, PartialEq)]
enum Reach {
    Never,
    /// Some do; one such s.
    Sometimes(Vec<f64>),
    /// Every one does (one of them given).
    Always(Vec<f64>),
}

impl Checker {
    /// `cell::check::mount_in_obstacle` for every sensor and obstacle.
    /// `placements` is the scenario's polytope, known to be non-empty.
    pub(super) fn check_mounts(&mut self, scenario: &Scenario, placements: &Polytope) {
        if scenario.obstacles.is_empty() {
            return;
        }
        let interiors: Vec<Option<Shape>> = scenario
            .obstacles
            .iter()
            .map(|o| interior(&o.shape, MOUNT_DEPTH_M))
            .collect();
        let start = scenario.start();
        for sensor in &scenario.sensors {
            let reaches: Vec<Reach> = match AffineMount::of(&sensor.mount, scenario.params.len()) {
                Some(mount) => interiors
                    .iter()
                    .zip(&scenario.obstacles)
                    .map(|(inner, obstacle)| match inner {
                        Some(inner) => {
                            affine_reach(placements, &start, &mount, inner, &obstacle.shape)
                        }
                        // A mesh: whether the start placement is inside.
                        None if matches!(obstacle.shape, Shape::Mesh { .. })
                            && contains(&obstacle.shape, mount.at(&start)) =>
                        {
                            Reach::Sometimes(start.clone())
                        }
                        None => Reach::Never,
                    })
                    .collect(),
                None => circle_reach(placements, &start, sensor, &interiors),
            };
            for (o, reach) in reaches.into_iter().enumerate() {
                self.report_mount(scenario, sensor, o, reach);
            }
        }
    }

    fn report_mount(
        &mut self,
        scenario: &Scenario,
        sensor: &Sensor,
        obstacle: usize,
        reach: Reach,
    ) {
        let obstacle = &scenario.obstacles[obstacle];
        let used = sensor.mount.params_used();
        let example = |s: &[f64]| -> String {
            let at: Vec<String> = used
                .iter()
                .map(|&i| {
                    let p = &scenario.params[i];
                    format!("{} = {}", p.name, fmt_in(s[i], &p.display_unit))
                })
                .collect();
            at.join(", ")
        };
        let span = self
            .sensor_spans
            .get(&sensor.name)
            .map(|s| s.mount)
            .or(sensor.span)
            .unwrap_or_default();
        let mut d = match reach {
            Reach::Never => return,
            Reach::Sometimes(s) => Diagnostic::warning(
                codes::MOUNT_IN_OBSTACLE,
                format!(
                    "sensor `{}` can be placed inside obstacle `{}` (for example at {})",
                    sensor.name,
                    obstacle.name,
                    example(&s)
                ),
                span,
                "this mount",
            )
            .with_help(
                "move the mount, narrow its parameters' bounds, or add a constraint that keeps it out",
            ),
            Reach::Always(s) => {
                let position = crate::lower::pose::mount_position(sensor, &s).unwrap_or_default();
                let message = if used.is_empty() {
                    format!(
                        "sensor `{}` is inside obstacle `{}`: its focal centre {} m is in the solid",
                        sensor.name,
                        obstacle.name,
                        show_point(position)
                    )
                } else {
                    format!(
                        "sensor `{}` is inside obstacle `{}` at every placement the bounds and constraints allow",
                        sensor.name, obstacle.name
                    )
                };
                Diagnostic::error(
                    codes::MOUNT_IN_OBSTACLE,
                    message,
                    span,
                    "this mount is inside the obstacle",
                )
                .with_help(
                    "a sensor inside a solid sees nothing: move the mount out of the obstacle (onto its face, where a camera is fixed to a wall, is outside)",
                )
            }
        };
        if let Some(span) = obstacle.span {
            d = d.with_secondary(span, "the obstacle");
        }
        self.push(d);
    }
}

/// `(1.2, 0, 0.35)`, metres to the millimetre, for messages.
pub(super) use crate::units::show_point;

/// The points of `shape` at least `depth_m` inside it (itself a shape of
/// the same kind: every `ir::Shape` erodes to one); `None` when nothing is
/// that deep.
pub(super) fn interior(shape: &Shape, depth_m: f64) -> Option<Shape> {
    let inner = inflate(shape, -depth_m);
    let solid = match &inner {
        Shape::Box { half_extent_m, .. } => half_extent_m.iter().all(|&h| h > 0.0),
        Shape::Cylinder {
            length_m, radius_m, ..
        } => *length_m > 0.0 && *radius_m > 0.0,
        Shape::Sphere { radius_m, .. } | Shape::Capsule { radius_m, .. } => *radius_m > 0.0,
        // A mesh does not erode to a convex shape: its mounts are checked
        // point by point (`check_mounts`).
        Shape::Mesh { .. } => false,
    };
    solid.then_some(inner)
}

/// Whether the affine mount reaches the interior `inner` of the obstacle
/// `shape` over the placements: the least distance between the mount's
/// image and `inner` (one convex program), and when it is 0 whether the
/// whole image lies in `inner` (its bounding box in the obstacle's frame,
/// six LPs: exact for a box, sufficient for the round shapes).
fn affine_reach(
    placements: &Polytope,
    start: &[f64],
    mount: &AffineMount,
    inner: &Shape,
    shape: &Shape,
) -> Reach {
    let n = placements.dim;
    if mount.is_fixed() {
        let s = placements_point(placements);
        return match s {
            Some(s) if contains(inner, mount.constant_m) => Reach::Always(s),
            _ => Reach::Never,
        };
    }
    let Some(s) = nearest_inside(placements, mount, inner) else {
        return Reach::Never;
    };
    // The program's point is within the tolerance of the interior, itself
    // a millimetre inside the obstacle: it must be inside the obstacle.
    if !contains(shape, mount.at(&s)) {
        return Reach::Never;
    }
    let s = entry_from(start, &s, placements, |z| contains(inner, mount.at(z)));
    let (origin, frame) = match inner {
        Shape::Box {
            centre_m, rotation, ..
        } => (*centre_m, *rotation),
        _ => ([0.0; 3], crate::ir::IDENTITY),
    };
    // Local coordinates w = frame' (p(s) - origin), affine in s.
    let program = Program::over(placements, 0);
    let mut extent = [[0.0; 2]; 3];
    for (k, bounds) in extent.iter_mut().enumerate() {
        let row: Vec<f64> = (0..n)
            .map(|i| (0..3).map(|j| frame[j][k] * mount.rows[j][i]).sum())
            .collect();
        let offset: f64 = (0..3)
            .map(|j| frame[j][k] * (mount.constant_m[j] - origin[j]))
            .sum();
        let negated: Vec<f64> = row.iter().map(|a| -a).collect();
        let (Some(low), Some(high)) = (program.least_linear(&row), program.least_linear(&negated))
        else {
            return Reach::Sometimes(s);
        };
        *bounds = [offset + low, offset - high];
    }
    let every_corner_inside = (0..8).all(|corner| {
        let w: Vec3 = std::array::from_fn(|k| extent[k][(corner >> k) & 1]);
        contains(inner, add(origin, mat_vec(&frame, w)))
    });
    if every_corner_inside {
        Reach::Always(s)
    } else {
        Reach::Sometimes(s)
    }
}

/// The first point inside the obstacle on the way from `start` to
/// `inside` (a point inside it), for the example of a message: it does not
/// depend on which point inside the solver found, only on the direction,
/// and it reads as where the mount enters the obstacle. `inside` itself
/// when the start is not a feasible placement (reported on its own) or is
/// inside already.
fn entry_from(
    start: &[f64],
    inside: &[f64],
    placements: &Polytope,
    is_inside: impl Fn(&[f64]) -> bool,
) -> Vec<f64> {
    let at = |lambda: f64| -> Vec<f64> {
        start
            .iter()
            .zip(inside)
            .map(|(a, b)| a + lambda * (b - a))
            .collect()
    };
    if start.len() != inside.len() || !placements.contains(start, 1e-9) || is_inside(start) {
        return inside.to_vec();
    }
    // The points of the segment inside the (convex) obstacle are an
    // interval that ends at 1.
    let (mut outside, mut within) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (outside + within);
        if is_inside(&at(mid)) {
            within = mid;
        } else {
            outside = mid;
        }
    }
    at(within)
}

/// Some feasible placement (none is needed without parameters).
fn placements_point(placements: &Polytope) -> Option<Vec<f64>> {
    if placements.dim == 0 {
        return Some(Vec::new());
    }
    let zero = vec![vec![0.0; placements.dim]; placements.dim];
    placements.minimize_quadratic(&zero, &vec![0.0; placements.dim], &[])
}

/// A feasible s whose focal centre lies in `inner` (to the tolerance), by
/// the least squared distance between the mount's image and the solid:
/// over `(s, y)` with y the solid's nearest point in its own terms (a
/// box's local coordinates, a capsule's position along its segment).
fn nearest_inside(placements: &Polytope, mount: &AffineMount, inner: &Shape) -> Option<Vec<f64>> {
    let n = placements.dim;
    let (program, g, h, radius) = match inner {
        // `interior` never erodes a mesh to a convex shape.
        Shape::Mesh { .. } => return None,
        Shape::Sphere { centre_m, radius_m } => {
            let program = Program::over(placements, 0);
            let g: Vec<Vec<f64>> = (0..3).map(|a| mount.row_in(a, n)).collect();
            (program, g, sub(mount.constant_m, *centre_m), *radius_m)
        }
        Shape::Capsule { a_m, b_m, radius_m } => {
            let mut program = Program::over(placements, 1);
            program.bound(n, 0.0, 1.0);
            let ab = sub(*b_m, *a_m);
            let g: Vec<Vec<f64>> = (0..3)
                .map(|a| {
                    let mut row = mount.row_in(a, n + 1);
                    row[n] = -ab[a];
                    row
                })
                .collect();
            (program, g, sub(mount.constant_m, *a_m), *radius_m)
        }
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation,
        } => {
            let mut program = Program::over(placements, 3);
            for (k, &half) in half_extent_m.iter().enumerate() {
                program.bound(n + k, -half, half);
            }
            let g: Vec<Vec<f64>> = (0..3)
                .map(|a| {
                    let mut row = mount.row_in(a, n + 3);
                    for k in 0..3 {
                        row[n + k] = -rotation[a][k];
                    }
                    row
                })
                .collect();
            (program, g, sub(mount.constant_m, *centre_m), 0.0)
        }
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => {
            let axis = normalize(*axis)?;
            let mut program = Program::over(placements, 0);
            // 0 <= axis . (p(s) - base) <= length.
            let along: Vec<f64> = (0..n)
                .map(|i| (0..3).map(|a| axis[a] * mount.rows[a][i]).sum())
                .collect();
            let offset = dot(axis, sub(mount.constant_m, *base_m));
            program.at_most(along.clone(), length_m - offset);
            program.at_most(along.iter().map(|a| -a).collect(), offset);
            // The distance to the axis: (I - axis axis') (p(s) - base).
            let project = |v: Vec3| sub(v, scale(axis, dot(axis, v)));
            let g: Vec<Vec<f64>> = (0..3)
                .map(|a| {
                    (0..n)
                        .map(|i| project(std::array::from_fn(|b| mount.rows[b][i]))[a])
                        .collect()
                })
                .collect();
            let h = project(sub(mount.constant_m, *base_m));
            (program, g, h, *radius_m)
        }
    };
    let (value, z) = program.least_squares(&g, &h)?;
    (value.max(0.0).sqrt() <= radius + REACH_TOLERANCE_M).then(|| z[..n].to_vec())
}

/// Per obstacle, whether the start placement's focal centre is inside it
/// (a mount the programs above cannot follow, such as a circle whose
/// centre moves).
fn start_reach(start: &[f64], sensor: &Sensor, interiors: &[Option<Shape>]) -> Vec<Reach> {
    let Ok(position) = crate::lower::pose::mount_position(sensor, start) else {
        return vec![Reach::Never; interiors.len()];
    };
    interiors
        .iter()
        .map(|inner| match inner {
            Some(inner) if contains(inner, position) => Reach::Sometimes(start.to_vec()),
            _ => Reach::Never,
        })
        .collect()
}

/// Per obstacle, whether a circle mount reaches its interior: the interval
/// of `at` over the placements, sampled every `ARC_STEP_M` of arc.
fn circle_reach(
    placements: &Polytope,
    start: &[f64],
    sensor: &Sensor,
    interiors: &[Option<Shape>],
) -> Vec<Reach> {
    let never = || vec![Reach::Never; interiors.len()];
    let Mount::Circle {
        radius_m,
        from_rad,
        to_rad,
        at,
        ..
    } = &sensor.mount
    else {
        return never();
    };
    // A centre that moves is checked at the start placement only.
    let Some(centre_m) = sensor.mount.fixed_circle_centre() else {
        return start_reach(start, sensor, interiors);
    };
    let Some((low, high)) = range_over(placements, at) else {
        return never();
    };
    let arc_m = radius_m * (to_rad - from_rad).abs() * (high - low);
    let samples = if high > low {
        ((arc_m / ARC_STEP_M).ceil() as usize + 1).clamp(2, MAX_ARC_SAMPLES)
    } else {
        1
    };
    let mut first_hit: Vec<Option<f64>> = vec![None; interiors.len()];
    let mut hits = vec![0usize; interiors.len()];
    for k in 0..samples {
        let value = if samples == 1 {
            low
        } else {
            low + (high - low) * k as f64 / (samples - 1) as f64
        };
        let Ok(position) = crate::lower::pose::circle_position(sensor, centre_m, value) else {
            // A degenerate circle is the pose's own diagnostic.
            return never();
        };
        for (o, inner) in interiors.iter().enumerate() {
            if inner
                .as_ref()
                .is_some_and(|inner| contains(inner, position))
            {
                hits[o] += 1;
                first_hit[o].get_or_insert(value);
            }
        }
    }
    first_hit
        .iter()
        .zip(&hits)
        .map(|(hit, &count)| {
            let Some(value) = hit else {
                return Reach::Never;
            };
            let Some(s) = placement_where(placements, start, at, *value) else {
                return Reach::Never;
            };
            if count == samples {
                Reach::Always(s)
            } else {
                Reach::Sometimes(s)
            }
        })
        .collect()
}
