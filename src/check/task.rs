//! Stage 2: a robot's task (`task "cycle.csv" share 0.7`) -> `ir::Task`.
//!
//! The file is CSV: the first column is the time in seconds, strictly
//! increasing; the others are the joints' values in radians (revolute) or
//! metres (prismatic). Without a header the columns follow the robot's
//! joint order; a header line (`t, shoulder_pan_joint, ...`) names them, and
//! then a joint held still (`NAME at VALUE`) may be left out. Lines that
//! are empty or start with `#` are skipped. Each configuration stands for
//! the time from halfway since the previous one to halfway to the next,
//! so its weight is that time over the cycle's duration.

use super::Checker;
use super::codes;
use super::robot::JointInfo;
use crate::diag::Diagnostic;
use crate::ir::{self, Dimension, Span};
use crate::syntax::ast;

/// The most rows a task may have.
pub const MAX_TASK_ROWS: usize = 1_000_000;

/// The weights of timed configurations: configuration i stands for the
/// time from halfway since the previous one to halfway to the next (the
/// first and the last for half an interval); they sum to 1.
pub fn time_shares(times: &[f64]) -> Vec<f64> {
    let n = times.len();
    if n < 2 {
        return vec![1.0; n];
    }
    let total = times[n - 1] - times[0];
    (0..n)
        .map(|i| {
            let before = if i > 0 { times[i] - times[i - 1] } else { 0.0 };
            let after = if i + 1 < n {
                times[i + 1] - times[i]
            } else {
                0.0
            };
            0.5 * (before + after) / total
        })
        .collect()
}

impl Checker {
    fn task_error(&mut self, span: Span, message: String, help: &str) {
        self.push(
            Diagnostic::error(codes::TASK_FILE, message, span, "this task")
                .with_help(help.to_string()),
        );
    }

    pub(super) fn task(
        &mut self,
        file: &ast::Spanned<String>,
        share: Option<&ast::Quantity>,
        has_sample: bool,
        span: Span,
        joints: &[JointInfo],
    ) -> Option<ir::Task> {
        let share = match share {
            Some(q) => {
                let v = self.value(q, Dimension::None, "the task's share")?;
                if has_sample && v == 1.0 {
                    self.push(
                        Diagnostic::error(
                            codes::PROBABILITY_RANGE,
                            "the task's share is 1, which leaves the sampled configurations no time",
                            q.span,
                            "all of the robot's time",
                        )
                        .with_help("remove `sample` (the task is all the robot does), or give the task a share below 1"),
                    );
                    return None;
                }
                if !(v > 0.0 && v <= 1.0) {
                    self.push(
                        Diagnostic::error(
                            codes::PROBABILITY_RANGE,
                            format!("the task's share is {v}, not in (0, 1]"),
                            q.span,
                            "a share of the robot's time",
                        )
                        .with_help("write the fraction of the time the robot spends on this task, for example `share 0.8`"),
                    );
                    return None;
                }
                v
            }
            None if has_sample => {
                self.task_error(
                    span,
                    "the robot has both a `sample` and a `task`: say how its time divides between them".into(),
                    "write the task's share of the time, for example `task \"cycle.csv\" share 0.8` (the rest goes to the sampled configurations)",
                );
                return None;
            }
            None => 1.0,
        };
        let path = self.relative_path(&file.value, file.span);
        let text = match super::load::read_regular_file(&path) {
            // A spreadsheet's byte-order mark is not part of the first cell.
            Ok(bytes) => {
                String::from_utf8_lossy(bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes))
                    .into_owned()
            }
            Err(e) => {
                self.task_error(
                    file.span,
                    format!("cannot read the task file {}: {e}", path.display()),
                    "the path is relative to the file that names it",
                );
                return None;
            }
        };
        let rows: Vec<(usize, Vec<&str>)> = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
            .map(|(i, l)| (i, l.split(',').map(str::trim).collect()))
            .collect();
        let header = rows
            .first()
            .filter(|(_, cells)| cells.iter().any(|c| c.parse::<f64>().is_err()));
        // Column of each joint (None: held still, its value).
        let n = joints.len();
        let columns: Vec<Option<usize>> = match header {
            Some((_, names)) => {
                let mut columns = vec![None; n];
                for (c, name) in names.iter().enumerate().skip(1) {
                    match joints.iter().position(|j| j.joint.name == *name) {
                        Some(j) if columns[j].is_some() => {
                            self.task_error(
                                file.span,
                                format!("the task's header names joint `{name}` twice"),
                                "give each joint one column",
                            );
                            return None;
                        }
                        Some(j) => columns[j] = Some(c),
                        None => {
                            let known: Vec<&str> =
                                joints.iter().map(|j| j.joint.name.as_str()).collect();
                            self.task_error(
                                file.span,
                                format!("the task's column `{name}` is not a joint of the robot"),
                                &format!(
                                    "the header names the time, then joints among: {}",
                                    known.join(", ")
                                ),
                            );
                            return None;
                        }
                    }
                }
                for (j, column) in columns.iter().enumerate() {
                    let (lo, hi) = joints[j].joint.range;
                    if column.is_none() && lo != hi {
                        self.task_error(
                            file.span,
                            format!(
                                "the task has no column for joint `{}`, which moves",
                                joints[j].joint.name
                            ),
                            "add its column, or hold the joint still in `joints` (`NAME at VALUE`)",
                        );
                        return None;
                    }
                }
                columns
            }
            None => (1..=n).map(Some).collect(),
        };
        let body = &rows[usize::from(header.is_some())..];
        if body.len() < 2 {
            self.task_error(
                file.span,
                format!(
                    "the task {} has {} configurations; a cycle needs at least two",
                    file.value,
                    body.len()
                ),
                "write one line per timed configuration: `t, q1, q2, ...`",
            );
            return None;
        }
        if body.len() > MAX_TASK_ROWS {
            self.task_error(
                file.span,
                format!(
                    "the task has {} rows, more than {MAX_TASK_ROWS}",
                    body.len()
                ),
                "resample the cycle more coarsely",
            );
            return None;
        }
        let width = 1 + columns.iter().flatten().count();
        let mut times = Vec::with_capacity(body.len());
        let mut configs = Vec::with_capacity(body.len());
        for (line, cells) in body {
            if header.is_none() && cells.len() != width {
                self.task_error(
                    file.span,
                    format!(
                        "line {line} of the task has {} values; the robot's {n} joints need {width} (the time first)",
                        cells.len()
                    ),
                    "write `t, q1, ..., qn` on every line, or name the columns in a header line",
                );
                return None;
            }
            let number = |c: usize| {
                cells
                    .get(c)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
            };
            let Some(t) = number(0) else {
                self.task_error(
                    file.span,
                    format!("line {line} of the task has no time in its first column"),
                    "the first column is the time in seconds",
                );
                return None;
            };
            if times.last().is_some_and(|&last| t <= last) {
                self.task_error(
                    file.span,
                    format!("line {line} of the task goes back in time (t = {t} s)"),
                    "the times must increase strictly from line to line",
                );
                return None;
            }
            let mut q = Vec::with_capacity(n);
            for (j, column) in columns.iter().enumerate() {
                let (lo, hi) = joints[j].joint.range;
                let value = match column {
                    Some(c) => match number(*c) {
                        Some(v) => v,
                        None => {
                            self.task_error(
                                file.span,
                                format!(
                                    "line {line} of the task has no number for joint `{}`",
                                    joints[j].joint.name
                                ),
                                "values are radians (revolute joints) or metres (prismatic)",
                            );
                            return None;
                        }
                    },
                    None => lo,
                };
                let slack = 1e-9 * (1.0 + lo.abs().max(hi.abs()));
                if value < lo - slack || value > hi + slack {
                    self.task_error(
                        file.span,
                        format!(
                            "line {line} of the task puts joint `{}` at {value}, outside its range {lo} .. {hi}",
                            joints[j].joint.name
                        ),
                        "values are radians or metres; widen the joint's range or fix the task",
                    );
                    return None;
                }
                q.push(value);
            }
            times.push(t);
            configs.push(q);
        }
        Some(ir::Task {
            path: file.value.clone(),
            weights: time_shares(&times),
            duration_s: times[times.len() - 1] - times[0],
            configs,
            share,
        })
    }
}
