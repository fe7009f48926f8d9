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

use crate::ir::{IDENTITY, JointKind, Mat3, Scenario, Shape, Vec3};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A shape as written in a snapshot (SI units in the key names).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A box; `rotation` (row-major, columns are the box axes) defaults to
    /// the identity.
    Box {
        centre_m: Vec3,
        half_extent_m: Vec3,
        #[serde(default)]
        rotation: Option<Mat3>,
    },
    Cylinder {
        base_m: Vec3,
        axis: Vec3,
        length_m: f64,
        radius_m: f64,
    },
    Sphere {
        centre_m: Vec3,
        radius_m: f64,
    },
    Capsule {
        a_m: Vec3,
        b_m: Vec3,
        radius_m: f64,
    },
}

/// A number, or a string with a unit.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Value {
    Number(f64),
    Text(String),
}

/// The snapshot file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Snapshot {
    /// The scenario file, relative to the snapshot's directory.
    #[serde(default)]
    pub scenario: Option<String>,
    /// The human's body at this instant, world frame.
    #[serde(default)]
    pub human: Vec<ShapeSpec>,
    /// The robot's current configuration, by joint name.
    pub q_now: BTreeMap<String, Value>,
    /// Parameter values by name, or `{"from_result": "result.json"}`.
    #[serde(default)]
    pub placement: BTreeMap<String, Value>,
}

/// A snapshot resolved against a scenario, SI throughout.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// Placement parameters, in declaration order.
    pub s: Vec<f64>,
    /// q_now, in joint order.
    pub q_now: Vec<f64>,
    pub human: Vec<Shape>,
    /// Things worth telling the user that are not errors (a parameter that
    /// took its start value).
    pub warnings: Vec<String>,
}

impl Snapshot {
    pub fn parse(text: &str) -> Result<Snapshot, Vec<String>> {
        serde_json::from_str(text).map_err(|e| vec![format!("the snapshot is not valid: {e}")])
    }

    pub fn load(path: &Path) -> Result<Snapshot, Vec<String>> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| vec![format!("cannot read the snapshot {}: {e}", path.display())])?;
        Self::parse(&text).map_err(|problems| {
            problems
                .into_iter()
                .map(|p| format!("{}: {p}", path.display()))
                .collect()
        })
    }

    /// The scenario path the snapshot names, relative to its own directory.
    pub fn scenario_path(&self, snapshot_path: &Path) -> Option<PathBuf> {
        let dir = snapshot_path.parent().unwrap_or(Path::new(""));
        self.scenario.as_ref().map(|s| dir.join(s))
    }

    /// Resolves names, units and shapes against `scenario`. `base_dir` is
    /// the snapshot's directory (for `from_result`).
    pub fn resolve(&self, scenario: &Scenario, base_dir: &Path) -> Result<Resolved, Vec<String>> {
        let mut problems = Vec::new();
        let mut warnings = Vec::new();
        let human: Vec<Shape> = self
            .human
            .iter()
            .enumerate()
            .filter_map(|(i, spec)| match spec.to_shape() {
                Ok(shape) => Some(shape),
                Err(e) => {
                    problems.push(format!("human shape {}: {e}", i + 1));
                    None
                }
            })
            .collect();
        let q_now = resolve_q(scenario, &self.q_now, &mut problems);
        let s = self.resolve_placement(scenario, base_dir, &mut problems, &mut warnings);
        if problems.is_empty() {
            Ok(Resolved {
                s,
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
                    "placement: `from_result` must be the only key and name a file".to_string(),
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
                    "placement: no parameter `{name}`; the scenario declares: {}",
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
                Err(e) => problems.push(format!("placement `{name}`: {e}")),
            }
        }
        for (param, given) in scenario.params.iter().zip(&given) {
            if !given {
                warnings.push(format!(
                    "placement: `{}` is not given; its start value is used",
                    param.name
                ));
            }
        }
        s
    }
}

fn resolve_q(
    scenario: &Scenario,
    q_now: &BTreeMap<String, Value>,
    problems: &mut Vec<String>,
) -> Vec<f64> {
    let Some(robot) = &scenario.robot else {
        problems.push("the scenario declares no robot, so there is nothing to check".to_string());
        return Vec::new();
    };
    let mut q = vec![f64::NAN; robot.joints.len()];
    for (name, value) in q_now {
        let Some(index) = robot.joints.iter().position(|j| &j.name == name) else {
            let known: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
            problems.push(format!(
                "q_now: no joint `{name}`; the robot has: {}",
                known.join(", ")
            ));
            continue;
        };
        match joint_value(robot.joints[index].kind, value) {
            Ok(x) => q[index] = x,
            Err(e) => problems.push(format!("q_now `{name}`: {e}")),
        }
    }
    for (joint, value) in robot.joints.iter().zip(&q) {
        if value.is_nan() && q_now.contains_key(&joint.name) {
            continue;
        }
        if value.is_nan() {
            problems.push(format!("q_now: joint `{}` is not given", joint.name));
        }
    }
    q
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

impl ShapeSpec {
    /// The IR shape, or why it is not a valid solid.
    pub fn to_shape(&self) -> Result<Shape, String> {
        let positive = |x: f64, what: &str| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!("{what} must be a positive finite number"))
            }
        };
        let finite_point = |p: &Vec3, what: &str| {
            if finite(p) {
                Ok(())
            } else {
                Err(format!("{what} must be finite"))
            }
        };
        match self {
            ShapeSpec::Box {
                centre_m,
                half_extent_m,
                rotation,
            } => {
                finite_point(centre_m, "centre_m")?;
                for h in half_extent_m {
                    positive(*h, "every half_extent_m")?;
                }
                let rotation = rotation.unwrap_or(IDENTITY);
                check_rotation(&rotation)?;
                Ok(Shape::Box {
                    centre_m: *centre_m,
                    half_extent_m: *half_extent_m,
                    rotation,
                })
            }
            ShapeSpec::Cylinder {
                base_m,
                axis,
                length_m,
                radius_m,
            } => {
                finite_point(base_m, "base_m")?;
                let axis = crate::lower::geom::normalize(*axis)
                    .ok_or("axis must be a non-zero finite vector")?;
                positive(*length_m, "length_m")?;
                positive(*radius_m, "radius_m")?;
                Ok(Shape::Cylinder {
                    base_m: *base_m,
                    axis,
                    length_m: *length_m,
                    radius_m: *radius_m,
                })
            }
            ShapeSpec::Sphere { centre_m, radius_m } => {
                finite_point(centre_m, "centre_m")?;
                positive(*radius_m, "radius_m")?;
                Ok(Shape::Sphere {
                    centre_m: *centre_m,
                    radius_m: *radius_m,
                })
            }
            ShapeSpec::Capsule { a_m, b_m, radius_m } => {
                finite_point(a_m, "a_m")?;
                finite_point(b_m, "b_m")?;
                positive(*radius_m, "radius_m")?;
                Ok(Shape::Capsule {
                    a_m: *a_m,
                    b_m: *b_m,
                    radius_m: *radius_m,
                })
            }
        }
    }
}

/// A rotation must be orthonormal with determinant +1 (to 1e-6).
fn check_rotation(r: &Mat3) -> Result<(), String> {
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
        scenario.robot = Some(testing::arm_3r(
            [1.0, 1.0, 0.0],
            0.5,
            0.4,
            0.3,
            0.05,
            [2, 2, 2],
        ));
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

    #[test]
    fn every_problem_is_reported() {
        let snapshot = Snapshot::parse(
            r#"{"human": [{"type": "sphere", "centre_m": [1, 1, 1], "radius_m": -1},
                          {"type": "box", "centre_m": [0, 0, 0], "half_extent_m": [1, 1, 1],
                           "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}],
                "q_now": {"q1": "90cm", "elbow": 1},
                "placement": {"nope": 1}}"#,
        )
        .unwrap();
        let problems = snapshot.resolve(&scenario(), Path::new(".")).unwrap_err();
        let text = problems.join("\n");
        for expected in [
            "human shape 1",
            "reflection",
            "q_now `q1`",
            "no joint `elbow`",
            "joint `q2` is not given",
            "no parameter `nope`",
        ] {
            assert!(text.contains(expected), "missing {expected:?} in\n{text}");
        }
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
            r#"{"q_now": {"q1": 0, "q2": 0, "q3": 0}, "placement": {"from_result": "result.json"}}"#,
        )
        .unwrap();
        let resolved = snapshot.resolve(&scenario(), dir.path()).unwrap();
        assert!((resolved.s[0] - 0.1).abs() < 1e-12);
        assert_eq!(resolved.s[1], 0.9688);
        let missing = Snapshot::parse(
            r#"{"q_now": {"q1": 0, "q2": 0, "q3": 0}, "placement": {"from_result": "none.json"}}"#,
        )
        .unwrap();
        assert!(missing.resolve(&scenario(), dir.path()).is_err());
    }

    #[test]
    fn unknown_keys_and_bad_json_are_errors_not_panics() {
        assert!(Snapshot::parse(r#"{"q_now": {}, "humans": []}"#).is_err());
        assert!(Snapshot::parse(r#"{"q_now": {}, "human": [{"type": "cone"}]}"#).is_err());
        assert!(Snapshot::parse("not json").is_err());
    }
}
