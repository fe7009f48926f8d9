//! Stage 2: the robot's sampled configurations against the static
//! obstacles (`lower::robot::sample_contacts`): samples that run into an
//! obstacle are left out of P_R (a warning with the count), every sample
//! running into one is an error (P_R would be undefined), and a `mounted on`
//! obstacle that no link touches in every sample is a warning.

use super::params::fmt_in;
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{JointKind, Robot, Scenario, Span};
use crate::lower::robot::SampleContacts;

/// Where the robot's parts are written (empty when the robot has errors).
#[derive(Debug, Clone, Default)]
pub(super) struct RobotSpans {
    /// One per body, in the order of `ir::Robot::bodies`.
    pub links: Vec<Span>,
    pub sample: Option<Span>,
    /// The names of `mounted on`, in order.
    pub mounted: Vec<Span>,
    /// The robot's name, its `base` statement and its `joints` block.
    pub name: Option<Span>,
    pub base: Option<Span>,
    pub joints: Option<Span>,
}

impl Checker {
    /// The checks of the robot's samples against the static obstacles;
    /// `contacts` are `sample_contacts` of the scenario's robot.
    pub(super) fn check_robot_samples(
        &mut self,
        scenario: &Scenario,
        robot: &Robot,
        contacts: &SampleContacts,
    ) {
        if scenario.obstacles.is_empty() {
            return;
        }
        let n = contacts.configs.len();
        if n == 0 {
            return;
        }
        self.check_mountings(scenario, robot, contacts);
        let n_free = contacts.n_free();
        if n_free == 0 {
            self.report_no_free_sample(scenario, robot, contacts);
        } else if n_free < n {
            self.report_dropped_samples(scenario, robot, contacts);
        }
    }

    fn link_span(&self, robot: &Robot, body: usize) -> Span {
        self.robot_spans
            .links
            .get(body)
            .copied()
            .or(robot.span)
            .unwrap_or_default()
    }

    fn check_mountings(&mut self, scenario: &Scenario, robot: &Robot, contacts: &SampleContacts) {
        // One report per `mounted on` name: its shapes are consecutive
        // obstacles with that name.
        let mut names: Vec<&str> = Vec::new();
        for &o in &robot.mounted_on {
            let name = scenario.obstacles[o].name.as_str();
            if !names.contains(&name) {
                names.push(name);
            }
        }
        for (k, name) in names.iter().enumerate() {
            let touched = contacts.fastened.iter().enumerate().any(|(b, &fastened)| {
                fastened
                    && robot.mounted_on.iter().any(|&o| {
                        scenario.obstacles[o].name == *name
                            && contacts.meets[b * contacts.n_obstacles + o] > 0
                    })
            });
            if touched {
                continue;
            }
            let span = self
                .robot_spans
                .mounted
                .get(k)
                .copied()
                .or(robot.span)
                .unwrap_or_default();
            self.push(
                Diagnostic::warning(
                    codes::MOUNTING_NOT_TOUCHED,
                    format!(
                        "robot `{}` is mounted on `{name}`, but no link touches it in every sampled configuration",
                        robot.name
                    ),
                    span,
                    "nothing is fastened to this obstacle",
                )
                .with_help(format!(
                    "a link fastened to `{name}` must meet it in every configuration (the base link standing on it); move the base onto its surface, or remove `{name}` from `mounted on`"
                )),
            );
        }
    }

    fn report_no_free_sample(
        &mut self,
        scenario: &Scenario,
        robot: &Robot,
        contacts: &SampleContacts,
    ) {
        let n = contacts.configs.len();
        let always = contacts.always_meeting(robot);
        let (span, label) = match always.first() {
            Some(&(body, _)) => (
                self.link_span(robot, body),
                "meets the obstacle in every configuration",
            ),
            None => (
                self.robot_spans.sample.or(robot.span).unwrap_or_default(),
                "every one of these configurations",
            ),
        };
        let mut d = Diagnostic::error(
            codes::NO_FREE_SAMPLE,
            format!(
                "all {n} sampled configurations of robot `{}` run into a static obstacle, so P_R cannot be estimated",
                robot.name
            ),
            span,
            label,
        );
        let mut named: Vec<&str> = Vec::new();
        for &(_, o) in &always {
            let obstacle = &scenario.obstacles[o];
            if let Some(s) = obstacle.span {
                d = d.with_secondary(s, format!("obstacle `{}`", obstacle.name));
            }
            if !named.contains(&obstacle.name.as_str()) {
                named.push(&obstacle.name);
            }
        }
        let help = match named.as_slice() {
            [] => "narrow the joint ranges, or move the base or the obstacles, so that the robot can move without running into them".to_string(),
            names => {
                let list = names
                    .iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                format!(
                    "if the robot stands on {list}, write `mounted on {}` in the robot block; otherwise move the base or the obstacle",
                    names.join(", ")
                )
            }
        };
        self.push(d.with_help(help));
    }

    fn report_dropped_samples(
        &mut self,
        scenario: &Scenario,
        robot: &Robot,
        contacts: &SampleContacts,
    ) {
        let n = contacts.configs.len();
        let dropped = n - contacts.n_free();
        // The obstacle most often run into, and the first sample that does.
        let mut per_obstacle = vec![0usize; scenario.obstacles.len()];
        for &(_, o) in contacts.collisions.iter().flatten() {
            per_obstacle[o] += 1;
        }
        let Some((worst, _)) = per_obstacle
            .iter()
            .enumerate()
            .max_by_key(|&(o, &count)| (count, std::cmp::Reverse(o)))
        else {
            return;
        };
        let Some((k, (body, _))) = contacts
            .collisions
            .iter()
            .enumerate()
            .find_map(|(k, c)| c.filter(|&(_, o)| o == worst).map(|c| (k, c)))
        else {
            return;
        };
        let obstacle = &scenario.obstacles[worst];
        let q: Vec<String> = robot
            .joints
            .iter()
            .zip(&contacts.configs[k])
            .map(|(j, &v)| {
                let unit = match j.kind {
                    JointKind::Revolute => "deg",
                    JointKind::Prismatic => "cm",
                };
                format!("{} = {}", j.name, fmt_in(v, unit))
            })
            .collect();
        // The task's configurations come after the sampled ones.
        let n_task = robot.task.as_ref().map_or(0, |t| t.configs.len());
        let task_dropped = contacts.collisions[n - n_task..]
            .iter()
            .filter(|c| c.is_some())
            .count();
        let of_task = if task_dropped > 0 {
            format!(
                " ({task_dropped} of them of the task's {n_task}: the task puts the robot where it cannot be)"
            )
        } else {
            String::new()
        };
        let mut d = Diagnostic::warning(
            codes::SAMPLES_IN_OBSTACLE,
            format!(
                "{dropped} of {n} sampled configurations of robot `{}` run into a static obstacle and are left out of P_R{of_task}",
                robot.name
            ),
            self.robot_spans.sample.or(robot.span).unwrap_or_default(),
            format!("{dropped} configurations left out, {} kept", n - dropped),
        );
        if let Some(s) = obstacle.span {
            d = d.with_secondary(
                s,
                format!("run into in {} configurations", per_obstacle[worst]),
            );
        }
        self.push(d.with_help(format!(
            "for example at {}, {} meets `{}`; the robot cannot be there, so such configurations do not count. Narrow the joint ranges (or list the task's configurations with `sample list`) if the arm never goes there",
            q.join(", "),
            body_label(robot, body),
            obstacle.name
        )));
    }
}

/// How a body is named in messages: `link N` by the frame number of its
/// `links` entry, or by its link's name for a robot read from a URDF file.
fn body_label(robot: &Robot, body: usize) -> String {
    let frame = match robot.bodies.get(body) {
        Some(crate::ir::Body::Segment { to_frame, .. }) => *to_frame,
        Some(crate::ir::Body::Attached { frame, .. }) => *frame,
        None => return format!("body {body}"),
    };
    match robot.urdf.as_ref().and_then(|u| u.links.get(frame)) {
        Some(name) => format!("link `{name}`"),
        None => format!("link {frame}"),
    }
}
