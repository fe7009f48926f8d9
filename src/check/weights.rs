//! Stage 2: the weights of the cost, w(C) of [24] (docs/model.md section
//! 7). Without a robot every cell weighs 1, which is said
//! (`cell::check::no_robot`); a robot whose weights are 0 in every cell
//! would make J 0 for every placement, so that a search stops at its start
//! and reports J* = 0 as if the placement were perfect: an error
//! (`cell::check::zero_weight`) whenever the geometry and the sampling
//! decide it. The evaluator refuses the remaining cases
//! (`prob::EvalError::ZeroWeight`).
//!
//! A point weighs its P_R where `P_R <= 1 - eps`, and P_R is the share of
//! the n free sampled configurations in which the point is inside the
//! robot, a multiple of 1/n. So every weight is 0 when `n (1 - eps) < 1`
//! (`eps 1`, or one configuration), when the robot is in the same place in
//! every configuration (every P_R is 0 or 1; a robot without joints), or
//! when no configuration puts a link in the grid's box.

use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{Robot, Scenario, Shape, Span};
use crate::lower::Grid;
use crate::lower::overlap::shapes_meet;
use crate::lower::robot::{SampleContacts, bodies_of_configuration};
use rayon::prelude::*;

/// Two bodies whose numbers differ by less than this are in the same place.
const SAME_PLACE_M: f64 = 1e-9;

impl Checker {
    /// `cell::check::no_robot`: without a robot, every cell weighs 1.
    pub(super) fn report_no_robot(&mut self, scenario: &Scenario) {
        self.push(
            Diagnostic::warning(
                codes::NO_ROBOT,
                "the scenario has no robot, so every cell weighs 1 in J: J is the share of the work cell's free volume that the sensors leave hidden",
                workcell_head(scenario),
                "no `robot` in this scenario",
            )
            .with_help(
                "this is what J means without a robot (docs/model.md section 7); add a `robot` block if a robot shares the cell",
            ),
        );
    }

    /// `cell::check::zero_weight` for the robot sampled in `contacts`.
    pub(super) fn check_weights(
        &mut self,
        scenario: &Scenario,
        robot: &Robot,
        contacts: &SampleContacts,
    ) {
        let free = contacts.free_configs();
        let n = free.len();
        if n == 0 {
            return; // `no_free_sample`, when there are configurations at all
        }
        let eps = scenario.objective.eps;
        let consequence = "so every cell's weight is 0 and J is 0 for every placement";
        let sample_span = self.robot_spans.sample.or(robot.span).unwrap_or_default();
        if eps >= 1.0 {
            let span = self
                .eps_span
                .or(scenario.objective.span)
                .unwrap_or_default();
            self.push(
                Diagnostic::error(
                    codes::ZERO_WEIGHT,
                    format!("with `eps 1` no point of robot `{}` weighs anything, {consequence}", robot.name),
                    span,
                    "a point weighs only where the robot is there in at most 1 - eps = 0 of its configurations",
                )
                .with_help("eps is the share of configurations above which the robot counts as always there (weight 0); use a small value, such as the default 0.01"),
            );
            return;
        }
        if (n as f64) * (1.0 - eps) < 1.0 {
            let needed = (1.0 / (1.0 - eps)).ceil();
            let dropped = contacts.configs.len() - n;
            let kept = if dropped > 0 {
                format!(" ({dropped} more run into an obstacle)")
            } else {
                String::new()
            };
            let mut d = Diagnostic::error(
                codes::ZERO_WEIGHT,
                format!(
                    "robot `{}` is sampled in {n} free configuration{}{kept}, too few for `eps {}`, {consequence}",
                    robot.name,
                    if n == 1 { "" } else { "s" },
                    super::format_number(eps)
                ),
                sample_span,
                format!("{n} free configuration{}", if n == 1 { "" } else { "s" }),
            )
            .with_help(format!(
                "a point's P_R is a multiple of 1/{n}, and a point weighs only where P_R is at most 1 - eps = {}; sample at least {needed} configurations the robot can be in",
                super::format_number(1.0 - eps)
            ));
            if let Some(span) = self.eps_span {
                d = d.with_secondary(span, "eps");
            }
            self.push(d);
            return;
        }
        let grid = Grid::from_workcell(&scenario.workcell);
        let grid_box = grid_box(&grid);
        let first = bodies_of_configuration(robot, free[0]);
        // Per free configuration: (a body meets the grid's box, the bodies
        // are elsewhere than in the first). Booleans reduced by "or", so
        // the verdicts do not depend on the thread count.
        let (enters, moves) = free
            .par_iter()
            .map(|q| {
                let bodies = bodies_of_configuration(robot, q);
                let enters = bodies
                    .iter()
                    .flatten()
                    .any(|body| shapes_meet(body, &grid_box));
                let moves = bodies.len() != first.len()
                    || bodies.iter().zip(&first).any(|(a, b)| match (a, b) {
                        (Some(a), Some(b)) => !same_place(a, b),
                        (None, None) => false,
                        _ => true,
                    });
                (enters, moves)
            })
            .reduce(|| (false, false), |a, b| (a.0 || b.0, a.1 || b.1));
        if !enters {
            let base = self.robot_spans.base;
            let span = base
                .or(self.robot_spans.name)
                .or(robot.span)
                .unwrap_or_default();
            let label = match base {
                Some(_) => format!(
                    "the base is at {} m",
                    super::mounts::show_point(robot.base_position_m)
                ),
                None => "the base is at the origin (no `base at`)".to_string(),
            };
            self.push(
                Diagnostic::error(
                    codes::ZERO_WEIGHT,
                    format!(
                        "robot `{}` never enters the work cell: none of its {n} free sampled configurations puts a link in it, {consequence}",
                        robot.name
                    ),
                    span,
                    label,
                )
                .with_secondary(workcell_head(scenario), "the work cell")
                .with_help("move the base into the work cell, or widen the extent to hold the robot (check the units of the base position)"),
            );
            return;
        }
        if !moves && eps > 0.0 {
            let (span, label) = match (robot.joints.is_empty(), self.robot_spans.joints) {
                (true, Some(span)) => (span, "no joints".to_string()),
                (false, Some(span)) => (span, "these joints move no link".to_string()),
                (_, None) => (sample_span, "every configuration".to_string()),
            };
            let joints = robot
                .joints
                .iter()
                .map(|j| format!("`{}`", j.name))
                .collect::<Vec<_>>()
                .join(", ");
            let why = if robot.joints.is_empty() {
                "it declares no joints".to_string()
            } else {
                format!(
                    "its links are in the same place in all {n} free sampled configurations of {joints}"
                )
            };
            self.push(
                Diagnostic::error(
                    codes::ZERO_WEIGHT,
                    format!(
                        "robot `{}` never moves ({why}): every point is inside it always or never, {consequence}",
                        robot.name
                    ),
                    span,
                    label,
                )
                .with_help("declare the joints that move its links (a joint moves the links after it in the chain); a robot that never moves is an obstacle: write it as `obstacle NAME { ... }`"),
            );
        }
    }
}

/// The head of the `workcell` item (its keyword), for labels about the
/// whole work cell.
pub(super) fn workcell_head(scenario: &Scenario) -> Span {
    let span = scenario.workcell.span.unwrap_or_default();
    Span {
        end: span.start.saturating_add(8).min(span.end),
        ..span
    }
}

/// The box where the grid's cells are: the nodes' box grown by half a
/// cell, as a shape.
pub(super) fn grid_box(grid: &Grid) -> Shape {
    let half = 0.5 * grid.cell_m;
    Shape::Box {
        centre_m: std::array::from_fn(|a| {
            grid.origin_m[a] + 0.5 * (grid.dims[a] - 1) as f64 * grid.cell_m
        }),
        half_extent_m: std::array::from_fn(|a| {
            0.5 * (grid.dims[a] - 1) as f64 * grid.cell_m + half
        }),
        rotation: crate::ir::IDENTITY,
    }
}

/// Whether two bodies of one robot are in the same place (their numbers
/// within `SAME_PLACE_M`).
fn same_place(a: &Shape, b: &Shape) -> bool {
    let close = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= SAME_PLACE_M);
    match (a, b) {
        (
            Shape::Box {
                centre_m: c1,
                half_extent_m: h1,
                rotation: r1,
            },
            Shape::Box {
                centre_m: c2,
                half_extent_m: h2,
                rotation: r2,
            },
        ) => close(c1, c2) && close(h1, h2) && r1.iter().zip(r2).all(|(x, y)| close(x, y)),
        (
            Shape::Cylinder {
                base_m: b1,
                axis: a1,
                length_m: l1,
                radius_m: r1,
            },
            Shape::Cylinder {
                base_m: b2,
                axis: a2,
                length_m: l2,
                radius_m: r2,
            },
        ) => close(b1, b2) && close(a1, a2) && close(&[*l1, *r1], &[*l2, *r2]),
        (
            Shape::Sphere {
                centre_m: c1,
                radius_m: r1,
            },
            Shape::Sphere {
                centre_m: c2,
                radius_m: r2,
            },
        ) => close(c1, c2) && close(&[*r1], &[*r2]),
        (
            Shape::Capsule {
                a_m: a1,
                b_m: b1,
                radius_m: r1,
            },
            Shape::Capsule {
                a_m: a2,
                b_m: b2,
                radius_m: r2,
            },
        ) => close(a1, a2) && close(b1, b2) && close(&[*r1], &[*r2]),
        _ => false,
    }
}
