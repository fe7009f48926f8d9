//! On-line collision check: the scene snapshot file (a small JSON file, see
//! docs/collide.md), read with serde and resolved against a scenario into
//! SI values: the human's shapes, q_now per joint, the placement s.
//!
//! Bare numbers follow the files they come from: in `q_now` they are SI
//! (radians for revolute joints, metres for prismatic ones), in `placement`
//! and in a `cellc solve --out` result's `s_star` they are in each
//! parameter's display unit (the unit its bounds were written in). A string
//! always carries its unit (`"30deg"`, `"-40cm"`). Every problem found is
//! reported, not only the first.

use crate::ir::{JointKind, Mat3, Scenario, Shape};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A number, or a string with a unit.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Value {
    Number(f64),
    Text(String),
}

/// The snapshot file as written (see `snapshot_json::read`), the values
/// not yet resolved against a scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    /// The scenario file, relative to the snapshot's directory.
    pub scenario: Option<String>,
    /// The human's body at this instant, world frame.
    pub human: Vec<Shape>,
    /// The robot checked, by name (needed when the scenario has several).
    pub robot: Option<String>,
    /// The checked robot's current configuration, by joint name.
    pub q_now: BTreeMap<String, Value>,
    /// The other robots' current configurations, by robot and joint name:
    /// their bodies are obstacles to the checked robot, seen by the
    /// sensors like the human.
    pub others: BTreeMap<String, BTreeMap<String, Value>>,
    /// Parameter values by name, or `{"from_result": "result.json"}`.
    pub placement: BTreeMap<String, Value>,
    /// JSON paths of entries of `q_now` and `placement` that were present
    /// but unreadable (already reported, not to be reported as missing).
    pub unreadable: Vec<String>,
}

/// A snapshot resolved against a scenario, SI throughout.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// Placement parameters, in declaration order.
    pub s: Vec<f64>,
    /// The checked robot, an index into `Scenario::robots`.
    pub robot: usize,
    /// q_now, in joint order.
    pub q_now: Vec<f64>,
    /// The human's shapes, then the other robots' bodies at their
    /// configurations (padded): everything the sensors see besides the
    /// static obstacles and the checked robot.
    pub human: Vec<Shape>,
    /// Things worth telling the user that are not errors (a parameter that
    /// took its start value).
    pub warnings: Vec<String>,
}

impl Snapshot {
    /// The snapshot in `text`, or every problem found in it.
    pub fn parse(text: &str) -> Result<Snapshot, Vec<String>> {
        match super::snapshot_json::read(text) {
            Ok((snapshot, problems)) if problems.is_empty() => Ok(snapshot),
            Ok((_, problems)) => Err(problems),
            Err(e) => Err(vec![e]),
        }
    }

    /// The snapshot of a file and the problems found in it (each prefixed
    /// with the path); `Err` when it cannot be read or is not JSON. The
    /// caller reports the problems together with those of `resolve`.
    pub fn load(path: &Path) -> Result<(Snapshot, Vec<String>), Vec<String>> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| vec![format!("cannot read the snapshot {}: {e}", path.display())])?;
        let prefix = |p: String| format!("{}: {p}", path.display());
        let (snapshot, problems) =
            super::snapshot_json::read(&text).map_err(|e| vec![prefix(e)])?;
        Ok((snapshot, problems.into_iter().map(prefix).collect()))
    }

    /// The scenario path the snapshot names, relative to its own directory.
    pub fn scenario_path(&self, snapshot_path: &Path) -> Option<PathBuf> {
        let dir = snapshot_path.parent().unwrap_or(Path::new(""));
        self.scenario.as_ref().map(|s| dir.join(s))
    }

    /// Resolves names, units and shapes against `scenario`. `base_dir` is
    /// the snapshot's directory (for `from_result`).
    /// Every joint must be given and within its range, and the placement
    /// within the parameters' bounds and constraints (as `--q` and `cellc
    /// eval` require); every problem is reported, with its JSON path.
    pub fn resolve(&self, scenario: &Scenario, base_dir: &Path) -> Result<Resolved, Vec<String>> {
        let mut problems = Vec::new();
        let mut warnings = Vec::new();
        let (robot, q_now) = self.resolve_q(scenario, &mut problems);
        // Without the robot checked, the others cannot be told apart.
        let others = match robot {
            Some(robot) => self.resolve_others(scenario, robot, &mut problems),
            None => Vec::new(),
        };
        let robot = robot.unwrap_or(0);
        let s = self.resolve_placement(scenario, base_dir, &mut problems, &mut warnings);
        if problems.is_empty() {
            problems.extend(
                placement_violations(scenario, &s)
                    .into_iter()
                    .map(|v| format!("placement: {v}")),
            );
        }
        if problems.is_empty() {
            let mut human = self.human.clone();
            human.extend(others);
            Ok(Resolved {
                s,
                robot,
                q_now,
                human,
                warnings,
            })
        } else {
            Err(problems)
        }
    }

    fn resolve_placement(
        &self,
        scenario: &Scenario,
        base_dir: &Path,
        problems: &mut Vec<String>,
        warnings: &mut Vec<String>,
    ) -> Vec<f64> {
        let mut s = scenario.start();
        let values: BTreeMap<String, Value> = match self.placement.get("from_result") {
            Some(Value::Text(file)) if self.placement.len() == 1 => {
                match read_result(&base_dir.join(file)) {
                    Ok(values) => values,
                    Err(e) => {
                        problems.push(e);
                        return s;
                    }
                }
            }
            Some(_) => {
                problems.push(
                    "placement.from_result: must be the only key of `placement` and name a file"
                        .to_string(),
                );
                return s;
            }
            None => self.placement.clone(),
        };
        let mut given = vec![false; s.len()];
        for (name, value) in &values {
            let Some(index) = scenario.param_index(name) else {
                let known: Vec<&str> = scenario.params.iter().map(|p| p.name.as_str()).collect();
                problems.push(format!(
                    "placement.{name}: no parameter `{name}`; the scenario declares: {}",
                    known.join(", ")
                ));
                continue;
            };
            let param = &scenario.params[index];
            let si = match value {
                Value::Number(x) if x.is_finite() => {
                    Ok(crate::units::unit(&param.display_unit).map_or(*x, |u| x * u.to_si))
                }
                Value::Number(_) => Err("not a finite number".to_string()),
                Value::Text(t) => crate::units::parse_quantity(t, param.dimension),
            };
            match si {
                Ok(x) => {
                    s[index] = x;
                    given[index] = true;
                }
                Err(e) => problems.push(format!("placement.{name}: {e}")),
            }
        }
        for (param, given) in scenario.params.iter().zip(&given) {
            let unreadable = self
                .unreadable
                .contains(&format!("placement.{}", param.name));
            if !given && !unreadable {
                warnings.push(format!(
                    "placement: `{}` is not given; its start value is used",
                    param.name
                ));
            }
        }
        s
    }
}

impl Snapshot {
    /// The robot checked and its q_now.
    fn resolve_q(
        &self,
        scenario: &Scenario,
        problems: &mut Vec<String>,
    ) -> (Option<usize>, Vec<f64>) {
        let names = || {
            scenario
                .robots
                .iter()
                .map(|r| format!("`{}`", r.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let index = match (&self.robot, scenario.robots.len()) {
            (_, 0) => {
                problems.push(
                    "the scenario declares no robot, so there is nothing to check".to_string(),
                );
                return (None, Vec::new());
            }
            (None, 1) => 0,
            (None, _) => {
                problems.push(format!(
                    "robot: missing; the scenario has the robots {}: name the one to check, and give the others' configurations in `others`",
                    names()
                ));
                return (None, Vec::new());
            }
            (Some(name), _) => match scenario.robots.iter().position(|r| &r.name == name) {
                Some(i) => i,
                None => {
                    problems.push(format!(
                        "robot: no robot `{name}`; the scenario has {}",
                        names()
                    ));
                    return (None, Vec::new());
                }
            },
        };
        let robot = &scenario.robots[index];
        let q = self.resolve_joints(robot, &self.q_now, "q_now", problems);
        (Some(index), q)
    }

    /// The values of every joint of `robot` from `values` (at JSON path
    /// `path`), in joint order.
    fn resolve_joints(
        &self,
        robot: &crate::ir::Robot,
        values: &BTreeMap<String, Value>,
        path: &str,
        problems: &mut Vec<String>,
    ) -> Vec<f64> {
        let mut q = vec![f64::NAN; robot.joints.len()];
        for (name, value) in values {
            let Some(index) = robot.joints.iter().position(|j| &j.name == name) else {
                let known: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
                problems.push(format!(
                    "{path}.{name}: no joint `{name}`; the robot has: {}",
                    known.join(", ")
                ));
                continue;
            };
            let joint = &robot.joints[index];
            match joint_value(joint.kind, value) {
                Ok(x) => match range_problem(joint, x) {
                    None => q[index] = x,
                    Some(e) => problems.push(format!("{path}.{name}: {e}")),
                },
                Err(e) => problems.push(format!("{path}.{name}: {e}")),
            }
        }
        for (joint, value) in robot.joints.iter().zip(&q) {
            let present = values.contains_key(&joint.name)
                || self.unreadable.contains(&format!("{path}.{}", joint.name));
            if value.is_nan() && !present {
                problems.push(format!("{path}.{}: missing; give every joint", joint.name));
            }
        }
        q
    }

    /// The other robots' bodies at their configurations in `others`
    /// (every robot but `checked` must be there).
    fn resolve_others(
        &self,
        scenario: &Scenario,
        checked: usize,
        problems: &mut Vec<String>,
    ) -> Vec<Shape> {
        let mut shapes = Vec::new();
        for name in self.others.keys() {
            match scenario.robots.iter().position(|r| &r.name == name) {
                Some(i) if i == checked => problems.push(format!(
                    "others.{name}: `{name}` is the robot checked; its configuration is `q_now`"
                )),
                Some(_) => {}
                None => problems.push(format!("others.{name}: no robot `{name}` in the scenario")),
            }
        }
        for (i, robot) in scenario.robots.iter().enumerate() {
            if i == checked {
                continue;
            }
            let Some(values) = self.others.get(&robot.name) else {
                problems.push(format!(
                    "others.{}: missing; give the configuration of every robot but the one checked (a robot the sensors see is an obstacle to the checked one)",
                    robot.name
                ));
                continue;
            };
            let q = self.resolve_joints(robot, values, &format!("others.{}", robot.name), problems);
            if q.iter().all(|x| !x.is_nan()) {
                shapes.extend(crate::lower::robot::bodies_in_world(robot, &q));
            }
        }
        shapes
    }
}

/// Why a joint value is outside the joint's range, in the joint's units.
pub fn range_problem(joint: &crate::ir::Joint, value: f64) -> Option<String> {
    let (lo, hi) = joint.range;
    if lo - 1e-12 <= value && value <= hi + 1e-12 {
        return None;
    }
    let (scale, unit) = match joint.kind {
        JointKind::Revolute => (180.0 / std::f64::consts::PI, "deg"),
        JointKind::Prismatic => (100.0, "cm"),
    };
    Some(format!(
        "{:.4}{unit} is outside the joint's range {:.4}{unit} .. {:.4}{unit}",
        value * scale,
        lo * scale,
        hi * scale
    ))
}

/// The bounds and constraints a placement violates, as text (`cellc eval`
/// refuses the same placements).
pub fn placement_violations(scenario: &Scenario, s: &[f64]) -> Vec<String> {
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return vec![format!(
            "`{}` is not a finite number",
            scenario.params[i].name
        )];
    }
    let polytope = crate::polytope::Polytope::from_scenario(scenario);
    polytope
        .violations(s, crate::prob::engine::FEASIBILITY_TOLERANCE)
        .iter()
        .map(|v| {
            let bound = |i: usize, op: &str, value: f64| {
                let p = &scenario.params[i];
                let shown = crate::units::from_si(value, &p.display_unit);
                format!(
                    "`{}` = {}{} violates its bound {} {op} {shown}{}",
                    p.name,
                    crate::units::from_si(s[i], &p.display_unit),
                    p.display_unit,
                    p.name,
                    p.display_unit
                )
            };
            match v.origin {
                crate::polytope::RowOrigin::Constraint(i) => format!(
                    "violates the constraint `{}` (by {:.3e} in SI units)",
                    scenario.constraints[i].text, v.amount
                ),
                crate::polytope::RowOrigin::Lower(i) => bound(i, ">=", scenario.params[i].lower),
                crate::polytope::RowOrigin::Upper(i) => bound(i, "<=", scenario.params[i].upper),
            }
        })
        .collect()
}

/// A joint value: SI for a bare number, else a quantity of the joint's
/// dimension.
pub fn joint_value(kind: JointKind, value: &Value) -> Result<f64, String> {
    let dimension = match kind {
        JointKind::Revolute => crate::ir::Dimension::Angle,
        JointKind::Prismatic => crate::ir::Dimension::Length,
    };
    match value {
        Value::Number(x) if x.is_finite() => Ok(*x),
        Value::Number(_) => Err("not a finite number".to_string()),
        Value::Text(t) => crate::units::parse_quantity(t, dimension),
    }
}

/// The `s_star` object of a `cellc solve --out` result file.
fn read_result(path: &Path) -> Result<BTreeMap<String, Value>, String> {
    #[derive(Deserialize)]
    struct ResultFile {
        s_star: BTreeMap<String, Value>,
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read the result file {}: {e}", path.display()))?;
    let result: ResultFile = serde_json::from_str(&text).map_err(|e| {
        format!(
            "the result file {} has no usable `s_star` object of parameter values: {e}",
            path.display()
        )
    })?;
    Ok(result.s_star)
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|x| x.is_finite())
}

/// A rotation must be orthonormal with determinant +1 (to 1e-6).
pub(super) fn check_rotation(r: &Mat3) -> Result<(), String> {
    if !r.iter().all(|row| finite(row)) {
        return Err("rotation must be finite".to_string());
    }
    for a in 0..3 {
        for b in 0..3 {
            let dot: f64 = (0..3).map(|k| r[k][a] * r[k][b]).sum();
            let expected = if a == b { 1.0 } else { 0.0 };
            if (dot - expected).abs() > 1e-6 {
                return Err(
                    "rotation must be orthonormal (its columns unit and perpendicular)".to_string(),
                );
            }
        }
    }
    let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    if det < 0.0 {
        return Err(
            "rotation must be a proper rotation (determinant +1), not a reflection".to_string(),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lower::testing;

    fn scenario() -> Scenario {
        let mut scenario = testing::scenario([0.0; 3], [2.0, 2.0, 2.0], 0.1);
        scenario.robots = vec![testing::arm_3r(
            [1.0, 1.0, 0.0],
            0.5,
            0.4,
            0.3,
            0.05,
            [2, 2, 2],
        )];
        let mut length = testing::param("x", -1.0, 1.0, 0.25);
        length.dimension = crate::ir::Dimension::Length;
        length.display_unit = "cm".into();
        scenario.params.push(length);
        scenario.params.push(testing::param("s", 0.0, 1.0, 0.0));
        scenario
    }

    #[test]
    fn values_take_the_units_of_their_files() {
        let snapshot = Snapshot::parse(
            r#"{"human": [{"type": "sphere", "centre_m": [1, 1, 1], "radius_m": 0.2}],
                "q_now": {"q1": "90deg", "q2": 0.5, "q3": "-10 deg"},
                "placement": {"x": -40, "s": "0.5"}}"#,
        )
        .unwrap();
        let resolved = snapshot.resolve(&scenario(), Path::new(".")).unwrap();
        assert!((resolved.q_now[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(resolved.q_now[1], 0.5);
        assert!((resolved.s[0] + 0.4).abs() < 1e-12, "{:?}", resolved.s);
        assert_eq!(resolved.s[1], 0.5);
        assert!(resolved.warnings.is_empty());
    }

    /// Every problem of the text and of its resolution, as `cellc collide`
    /// reports them.
    fn problems(text: &str, scenario: &Scenario) -> String {
        let (snapshot, mut problems) = crate::collide::snapshot_json::read(text).unwrap();
        if let Err(more) = snapshot.resolve(scenario, Path::new(".")) {
            problems.extend(more);
        }
        problems.join("\n")
    }

    #[test]
    fn every_problem_is_reported_with_its_json_path() {
        let text = problems(
            r#"{"human": [{"type": "sphere", "centre_m": [1, 1, 1], "radius_m": -1},
                          {"type": "box", "centre_m": [0, 0, 0], "half_extent_m": [1, 1, 1],
                           "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]},
                          {"type": "cone"},
                          {"type": "capsule", "a_m": [0, 0], "b_m": [0, 0, 1], "radius_m": 0.1,
                           "colour": "red"}],
                "humans": [],
                "q_now": {"q1": "90cm", "elbow": 1, "q3": "400deg"},
                "placement": {"nope": 1}}"#,
            &scenario(),
        );
        for expected in [
            "human[0].radius_m: must be positive",
            "human[1].rotation: rotation must be a proper rotation",
            "human[2].type: `cone` is not a shape",
            "human[3].a_m: must be [x, y, z]",
            "human[3].colour: unknown key",
            "humans: unknown key; did you mean `human`?",
            "q_now.q1: ",
            "q_now.elbow: no joint `elbow`",
            "q_now.q2: missing",
            "q_now.q3: 400.0000deg is outside the joint's range",
            "placement.nope: no parameter `nope`",
        ] {
            assert!(text.contains(expected), "missing {expected:?} in\n{text}");
        }
        // A joint given badly is not reported as missing too.
        assert!(!text.contains("q_now.q1: missing"), "{text}");
    }

    #[test]
    fn a_missing_human_is_not_an_empty_scene() {
        let text = problems(r#"{"q_now": {"q1": 0, "q2": 0, "q3": 0}}"#, &scenario());
        assert!(text.starts_with("human: missing"), "{text}");
        let empty = Snapshot::parse(r#"{"human": [], "q_now": {"q1": 0, "q2": 0, "q3": 0}}"#)
            .unwrap()
            .resolve(&scenario(), Path::new("."))
            .unwrap();
        assert!(empty.human.is_empty());
    }

    #[test]
    fn a_placement_outside_the_bounds_or_the_constraints_is_refused() {
        let mut scenario = scenario();
        scenario.constraints.push(crate::ir::Constraint {
            coeffs: vec![1.0, 1.0],
            rhs: 0.5,
            kind: crate::ir::ConstraintKind::LessEq,
            text: "x + s <= 0.5".into(),
            span: None,
        });
        let q = r#""human": [], "q_now": {"q1": 0, "q2": 0, "q3": 0}"#;
        let text = problems(
            &format!(r#"{{{q}, "placement": {{"x": 300, "s": 0.5}}}}"#),
            &scenario,
        );
        assert!(
            text.contains("placement: `x` = 300cm violates its bound x <= 100cm"),
            "{text}"
        );
        assert!(
            text.contains("violates the constraint `x + s <= 0.5`"),
            "{text}"
        );
        let fine = format!(r#"{{{q}, "placement": {{"x": 10, "s": 0.2}}}}"#);
        assert_eq!(problems(&fine, &scenario), "");
    }

    #[test]
    fn the_placement_can_come_from_a_result_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("result.json"),
            r#"{"s_star": {"x": 10, "s": 0.9688}, "other": 1}"#,
        )
        .unwrap();
        let snapshot = Snapshot::parse(
            r#"{"human": [], "q_now": {"q1": 0, "q2": 0, "q3": 0}, "placement": {"from_result": "result.json"}}"#,
        )
        .unwrap();
        let resolved = snapshot.resolve(&scenario(), dir.path()).unwrap();
        assert!((resolved.s[0] - 0.1).abs() < 1e-12);
        assert_eq!(resolved.s[1], 0.9688);
        let missing = Snapshot::parse(
            r#"{"human": [], "q_now": {"q1": 0, "q2": 0, "q3": 0}, "placement": {"from_result": "none.json"}}"#,
        )
        .unwrap();
        assert!(missing.resolve(&scenario(), dir.path()).is_err());
    }

    #[test]
    fn bad_json_is_an_error_not_a_panic() {
        assert!(Snapshot::parse(r#"{"human": [], "q_now": {}, "humans": []}"#).is_err());
        assert!(Snapshot::parse(r#"{"human": [{"type": "cone"}], "q_now": {}}"#).is_err());
        assert!(Snapshot::parse("not json").is_err());
        assert!(Snapshot::parse("[1, 2]").is_err());
        assert!(Snapshot::parse(r#"{"human": 3, "q_now": []}"#).is_err());
    }
}
