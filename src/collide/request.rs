//! On-line collision check: which configurations a `cellc collide` run
//! checks: `--q` lists (joints by name, with units), the neighbourhood of
//! q_now (`--around-current STEP`) and the grid of `--all`.

// `!(x <= y)` is deliberate: a NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::snapshot::{Value, joint_value};
use crate::ir::{Dimension, JointKind, Robot};

fn one(e: impl Into<String>) -> Vec<String> {
    vec![e.into()]
}

/// `q1=30deg,q2=-10deg`: named joints replaced in q_now.
pub fn parse_q(robot: &Robot, q_now: &[f64], text: &str) -> Result<Vec<f64>, Vec<String>> {
    let mut q = q_now.to_vec();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, value) = item.split_once('=').ok_or_else(|| {
            one(format!(
                "--q `{item}`: write it as JOINT=VALUE, for example q1=30deg"
            ))
        })?;
        let index = robot
            .joints
            .iter()
            .position(|j| j.name == name.trim())
            .ok_or_else(|| {
                let known: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
                one(format!(
                    "--q `{item}`: no joint `{}`; the robot has: {}",
                    name.trim(),
                    known.join(", ")
                ))
            })?;
        q[index] = joint_value(
            robot.joints[index].kind,
            &Value::Text(value.trim().to_string()),
        )
        .map_err(|e| one(format!("--q `{item}`: {e}")))?;
        if let Some(e) = super::snapshot::range_problem(&robot.joints[index], q[index]) {
            return Err(one(format!("--q `{item}`: {e}")));
        }
    }
    Ok(q)
}

/// q_now and its neighbours `q_now + k * step`, k in {-1, 0, 1} per joint
/// of the step's kind, inside the joint ranges, first joint fastest.
pub fn around(robot: &Robot, q_now: &[f64], step: &str) -> Result<Vec<Vec<f64>>, Vec<String>> {
    let (kind, step_si) = match crate::units::parse_quantity(step, Dimension::Angle) {
        Ok(x) => (JointKind::Revolute, x),
        Err(_) => (
            JointKind::Prismatic,
            crate::units::parse_quantity(step, Dimension::Length).map_err(|_| {
                one(format!(
                    "--around-current `{step}`: give an angle (5deg) or a length (2cm)"
                ))
            })?,
        ),
    };
    if !(step_si > 0.0) {
        return Err(one("--around-current: the step must be positive"));
    }
    let mut configs = vec![q_now.to_vec()];
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint.kind != kind {
            continue;
        }
        let mut next = Vec::with_capacity(configs.len() * 3);
        for q in &configs {
            for k in [-1.0, 0.0, 1.0] {
                let value = q[j] + k * step_si;
                if k == 0.0 || (joint.range.0 <= value && value <= joint.range.1) {
                    let mut q = q.clone();
                    q[j] = value;
                    next.push(q);
                }
            }
        }
        configs = next;
    }
    Ok(configs)
}

/// The configurations of `--all`: the robot's own sampling, or `--grid`.
pub fn grid_configs(robot: &Robot, grid: Option<&str>) -> Result<Vec<Vec<f64>>, Vec<String>> {
    let Some(text) = grid else {
        return Ok(crate::lower::robot::sample_configurations(robot));
    };
    let counts: Option<Vec<usize>> = text
        .split(['x', 'X'])
        .map(|c| {
            c.trim()
                .parse::<usize>()
                .ok()
                .filter(|&n| (1..=10_000).contains(&n))
        })
        .collect();
    let counts = counts
        .filter(|c| c.len() == robot.joints.len())
        .ok_or_else(|| {
            one(format!(
                "--grid `{text}`: give one count per joint ({}), such as 12x6x9",
                robot.joints.len()
            ))
        })?;
    if counts
        .iter()
        .try_fold(1usize, |acc, &c| acc.checked_mul(c))
        .is_none_or(|n| n > 2_000_000)
    {
        return Err(one("--grid: at most 2,000,000 configurations"));
    }
    let mut sampled = robot.clone();
    sampled.sampling = crate::ir::Sampling::Grid { counts };
    Ok(crate::lower::robot::sample_configurations(&sampled))
}
