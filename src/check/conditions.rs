//! Stage 2: the `condition` blocks -> IR (docs/language.md, "Operating
//! conditions"). A condition is a share of the time with its own
//! operators (the occupancy sources present then, by name) and, for any
//! robot, its own motion (a sampling, a task, or both).

use super::robot::JointInfo;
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
        robot_items: &[&ast::Robot],
        robots: &[ir::Robot],
    ) -> Vec<ir::Condition> {
        self.duplicates(blocks.iter().map(|c| &c.name), "condition");
        let mut out = Vec::new();
        for block in blocks {
            let mut weight_seen: Option<((), Span)> = None;
            let mut operators_seen: Option<((), Span)> = None;
            let mut weight = Some(1.0);
            let mut chosen: Option<Vec<ir::Occupancy>> = None;
            let mut moving = robots.to_vec();
            let mut moved: Vec<(String, Span)> = Vec::new();
            // The robots moved otherwise, and where (for the post checks).
            let mut motions: Vec<(usize, Span)> = Vec::new();
            let mut ok = true;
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
                                    let help = super::unknown_name_help(
                                        &name.value,
                                        &known,
                                        "the scenario declares no `occupancy` source; declare one, or write `operators none`",
                                        "the occupancy sources are:",
                                    );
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
                    ast::ConditionStmt::Robot { name, stmts, span } => {
                        if let Some((_, first)) = moved.iter().find(|(n, _)| *n == name.value) {
                            let first = *first;
                            self.push(
                                Diagnostic::error(
                                    codes::DUPLICATE_FIELD,
                                    format!(
                                        "the robot `{}` is given twice in this condition",
                                        name.value
                                    ),
                                    *span,
                                    "given again",
                                )
                                .with_secondary(first, "first given here")
                                .with_help("say everything the robot does in this condition in one `robot` block"),
                            );
                            ok = false;
                            continue;
                        }
                        moved.push((name.value.clone(), *span));
                        let index = moving.iter().position(|r| r.name == name.value);
                        let Some(robot) = index.map(|i| &mut moving[i]) else {
                            // A robot with errors of its own is not
                            // reported twice.
                            if !robot_items.iter().any(|r| r.name.value == name.value) {
                                self.unknown_robot(name, robot_items);
                            }
                            ok = false;
                            continue;
                        };
                        match self.condition_motion(robot, stmts, *span) {
                            Some((sampling, task)) => {
                                robot.sampling = sampling;
                                robot.task = task;
                                if let Some(i) = index {
                                    motions.push((i, *span));
                                }
                            }
                            None => ok = false,
                        }
                    }
                }
            }
            let Some(weight) = weight else {
                continue;
            };
            if !ok {
                continue;
            }
            for (k, span) in motions {
                self.condition_motions.push((out.len(), k, span));
            }
            out.push(ir::Condition {
                name: block.name.value.clone(),
                weight,
                // Without `operators`, every source is present.
                occupancy: chosen.unwrap_or_else(|| occupancy.to_vec()),
                robots: moving,
                span: Some(block.span),
            });
        }
        out
    }

    /// What a robot does in a condition: the `sample` and `task` of its
    /// `robot` block there, checked against the robot's joints as in the
    /// robot's own block. Nothing is inherited: a block with only a task
    /// means the task is all the robot does then.
    fn condition_motion(
        &mut self,
        robot: &ir::Robot,
        stmts: &[ast::RobotStmt],
        span: Span,
    ) -> Option<(ir::Sampling, Option<ir::Task>)> {
        let mut sample = None;
        let mut task = None;
        for stmt in stmts {
            match stmt {
                ast::RobotStmt::Sample(s, span) => self.once(&mut sample, s, *span, "the sampling"),
                ast::RobotStmt::Task { file, share, span } => {
                    self.once(&mut task, (file, share.as_ref()), *span, "the task")
                }
                // The grammar lets nothing else into the block.
                _ => {}
            }
        }
        let joints: Vec<JointInfo> = robot
            .joints
            .iter()
            .map(|joint| JointInfo {
                joint: joint.clone(),
                span: robot.span.unwrap_or(span),
            })
            .collect();
        let task = match task {
            Some(((file, share), task_span)) => {
                Some(self.task(file, share, sample.is_some(), task_span, &joints)?)
            }
            None => None,
        };
        let sampling = match sample {
            Some((s, sample_span)) => self.sampling(s, sample_span, &joints)?,
            None if task.is_some() => ir::Sampling::List {
                configs: Vec::new(),
            },
            None => {
                self.missing(
                    span,
                    "what the robot does in this condition (its sampling, its task, or both)",
                    "sample halton 300",
                );
                return None;
            }
        };
        Some((sampling, task))
    }

    fn unknown_robot(&mut self, name: &ast::Spanned<String>, robot_items: &[&ast::Robot]) {
        let known: Vec<&str> = robot_items.iter().map(|r| r.name.value.as_str()).collect();
        let help = super::unknown_name_help(
            &name.value,
            &known,
            "the scenario declares no robot; a condition can only change what a declared robot does",
            "the robots are:",
        );
        self.push(
            Diagnostic::error(
                codes::UNKNOWN_NAME,
                format!("`{}` is not a robot", name.value),
                name.span,
                "no such robot",
            )
            .with_help(help),
        );
    }
}
