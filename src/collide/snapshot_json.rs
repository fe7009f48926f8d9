//! On-line collision check: reading a snapshot's JSON text (docs/collide.md)
//! into a `snapshot::Snapshot`, every problem reported at once with the
//! JSON path of its value (`human[1].radius_m`, `q_now.q2`). The reader
//! walks a `serde_json::Value` instead of deriving `Deserialize`, because a
//! derived reader stops at the first problem.

use super::snapshot::{Snapshot, Value, check_rotation};
use crate::ir::{IDENTITY, Mat3, Shape, Vec3};
use serde_json::Map;
use std::collections::BTreeMap;

type Json = serde_json::Value;

const TOP_KEYS: &[&str] = &["scenario", "human", "robot", "q_now", "others", "placement"];

/// The snapshot in `text` and the problems found in it (the snapshot holds
/// what could be read). `Err` when the text is not JSON at all.
pub fn read(text: &str) -> Result<(Snapshot, Vec<String>), String> {
    let root: Json =
        serde_json::from_str(text).map_err(|e| format!("the snapshot is not valid JSON: {e}"))?;
    let mut reader = Reader::default();
    let mut snapshot = Snapshot::default();
    let Some(object) = root.as_object() else {
        reader.problem(
            "",
            "the snapshot must be a JSON object with the keys `human`, `q_now` and `placement`",
        );
        return Ok((snapshot, reader.problems));
    };
    for key in object.keys() {
        if !TOP_KEYS.contains(&key.as_str()) {
            reader.unknown_key("", key, TOP_KEYS);
        }
    }
    match object.get("scenario") {
        None => {}
        Some(Json::String(s)) => snapshot.scenario = Some(s.clone()),
        Some(_) => reader.problem("scenario", "must be a string, the scenario file's path"),
    }
    match object.get("human") {
        None => reader.problem(
            "human",
            "missing: list the operator's shapes at this instant, or write `\"human\": []` if nobody is in the cell (a missing key is never taken for an empty scene)",
        ),
        Some(Json::Array(shapes)) => {
            for (i, spec) in shapes.iter().enumerate() {
                if let Some(shape) = reader.shape(&format!("human[{i}]"), spec) {
                    snapshot.human.push(shape);
                }
            }
        }
        Some(_) => reader.problem("human", "must be a list of shapes (`[]` for none)"),
    }
    match object.get("q_now") {
        None => reader.problem(
            "q_now",
            "missing: the robot's current configuration, every joint by name",
        ),
        Some(Json::Object(values)) => {
            snapshot.q_now = reader.values("q_now", values, &mut snapshot.unreadable);
        }
        Some(_) => reader.problem("q_now", "must be an object of JOINT: VALUE"),
    }
    match object.get("robot") {
        None => {}
        Some(Json::String(s)) => snapshot.robot = Some(s.clone()),
        Some(_) => reader.problem("robot", "must be a string, the name of the robot to check"),
    }
    match object.get("others") {
        None => {}
        Some(Json::Object(robots)) => {
            for (name, values) in robots {
                let path = join("others", name);
                match values {
                    Json::Object(values) => {
                        let values = reader.values(&path, values, &mut snapshot.unreadable);
                        snapshot.others.insert(name.clone(), values);
                    }
                    _ => reader.problem(&path, "must be an object of JOINT: VALUE"),
                }
            }
        }
        Some(_) => reader.problem(
            "others",
            "must be an object of ROBOT: {JOINT: VALUE}, the other robots' configurations",
        ),
    }
    match object.get("placement") {
        None => {}
        Some(Json::Object(values)) => {
            snapshot.placement = reader.values("placement", values, &mut snapshot.unreadable);
        }
        Some(_) => reader.problem(
            "placement",
            "must be an object of PARAMETER: VALUE, or {\"from_result\": \"result.json\"}",
        ),
    }
    Ok((snapshot, reader.problems))
}

#[derive(Default)]
struct Reader {
    problems: Vec<String>,
}

/// `a.b`, or `b` at the root.
fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

impl Reader {
    fn problem(&mut self, path: &str, message: &str) {
        self.problems.push(if path.is_empty() {
            message.to_string()
        } else {
            format!("{path}: {message}")
        });
    }

    fn unknown_key(&mut self, path: &str, key: &str, known: &[&str]) {
        let hint = match crate::check::closest(key, known.iter().copied()) {
            Some(c) => format!("; did you mean `{c}`?"),
            None => format!("; the keys here are {}", known.join(", ")),
        };
        self.problem(&join(path, key), &format!("unknown key{hint}"));
    }

    /// NAME: number-or-string entries; unreadable ones are reported and
    /// their paths remembered (so that a joint given badly is not also
    /// reported as missing).
    fn values(
        &mut self,
        path: &str,
        values: &Map<String, Json>,
        unreadable: &mut Vec<String>,
    ) -> BTreeMap<String, Value> {
        let mut out = BTreeMap::new();
        for (name, value) in values {
            match value {
                Json::Number(n) => match n.as_f64().filter(|x| x.is_finite()) {
                    Some(x) => {
                        out.insert(name.clone(), Value::Number(x));
                    }
                    None => {
                        self.problem(&join(path, name), "not a finite number");
                        unreadable.push(join(path, name));
                    }
                },
                Json::String(text) => {
                    out.insert(name.clone(), Value::Text(text.clone()));
                }
                _ => {
                    self.problem(
                        &join(path, name),
                        "must be a number or a string with a unit, such as \"30deg\"",
                    );
                    unreadable.push(join(path, name));
                }
            }
        }
        out
    }

    fn number(&mut self, path: &str, value: Option<&Json>) -> Option<f64> {
        match value {
            None => {
                self.problem(path, "missing");
                None
            }
            Some(v) => match v.as_f64().filter(|x| x.is_finite()) {
                Some(x) => Some(x),
                None => {
                    self.problem(path, "must be a finite number (metres)");
                    None
                }
            },
        }
    }

    fn positive(&mut self, path: &str, value: Option<&Json>) -> Option<f64> {
        let x = self.number(path, value)?;
        if x > 0.0 {
            Some(x)
        } else {
            self.problem(path, "must be positive");
            None
        }
    }

    fn vec3(&mut self, path: &str, value: Option<&Json>) -> Option<Vec3> {
        let Some(value) = value else {
            self.problem(path, "missing");
            return None;
        };
        let numbers: Option<Vec<f64>> = value.as_array().and_then(|items| {
            (items.len() == 3)
                .then(|| {
                    items
                        .iter()
                        .map(|x| x.as_f64().filter(|x| x.is_finite()))
                        .collect()
                })
                .flatten()
        });
        match numbers {
            Some(n) => Some([n[0], n[1], n[2]]),
            None => {
                self.problem(path, "must be [x, y, z], three finite numbers");
                None
            }
        }
    }

    fn rotation(&mut self, path: &str, value: Option<&Json>) -> Option<Mat3> {
        let Some(value) = value else {
            return Some(IDENTITY);
        };
        let rows: Option<Vec<Vec3>> = value.as_array().and_then(|rows| {
            (rows.len() == 3)
                .then(|| {
                    rows.iter()
                        .map(|row| {
                            let row = row.as_array().filter(|r| r.len() == 3)?;
                            let n: Option<Vec<f64>> = row
                                .iter()
                                .map(|x| x.as_f64().filter(|x| x.is_finite()))
                                .collect();
                            n.map(|n| [n[0], n[1], n[2]])
                        })
                        .collect()
                })
                .flatten()
        });
        let Some(rows) = rows else {
            self.problem(path, "must be a 3 x 3 matrix, row-major, of finite numbers");
            return None;
        };
        let rotation = [rows[0], rows[1], rows[2]];
        match check_rotation(&rotation) {
            Ok(()) => Some(rotation),
            Err(e) => {
                self.problem(path, &e);
                None
            }
        }
    }

    /// One shape of the human, or `None` (reported) when it is not a valid
    /// solid.
    fn shape(&mut self, path: &str, spec: &Json) -> Option<Shape> {
        let Some(object) = spec.as_object() else {
            self.problem(
                path,
                "must be an object with a \"type\" (sphere, capsule, cylinder or box)",
            );
            return None;
        };
        let kinds: &[(&str, &[&str])] = &[
            ("sphere", &["type", "centre_m", "radius_m"]),
            ("capsule", &["type", "a_m", "b_m", "radius_m"]),
            (
                "cylinder",
                &["type", "base_m", "axis", "length_m", "radius_m"],
            ),
            ("box", &["type", "centre_m", "half_extent_m", "rotation"]),
        ];
        let names: Vec<&str> = kinds.iter().map(|(k, _)| *k).collect();
        let kind = match object.get("type") {
            Some(Json::String(t)) => match kinds.iter().find(|(k, _)| k == t) {
                Some(kind) => kind,
                None => {
                    self.problem(
                        &join(path, "type"),
                        &format!("`{t}` is not a shape; use one of {}", names.join(", ")),
                    );
                    return None;
                }
            },
            _ => {
                self.problem(
                    &join(path, "type"),
                    &format!("missing or not a string; use one of {}", names.join(", ")),
                );
                return None;
            }
        };
        for key in object.keys() {
            if !kind.1.contains(&key.as_str()) {
                self.unknown_key(path, key, kind.1);
            }
        }
        let at = |key: &str| join(path, key);
        let get = |key: &str| object.get(key);
        match kind.0 {
            "sphere" => {
                let centre_m = self.vec3(&at("centre_m"), get("centre_m"));
                let radius_m = self.positive(&at("radius_m"), get("radius_m"));
                Some(Shape::Sphere {
                    centre_m: centre_m?,
                    radius_m: radius_m?,
                })
            }
            "capsule" => {
                let a_m = self.vec3(&at("a_m"), get("a_m"));
                let b_m = self.vec3(&at("b_m"), get("b_m"));
                let radius_m = self.positive(&at("radius_m"), get("radius_m"));
                Some(Shape::Capsule {
                    a_m: a_m?,
                    b_m: b_m?,
                    radius_m: radius_m?,
                })
            }
            "cylinder" => {
                let base_m = self.vec3(&at("base_m"), get("base_m"));
                let axis = self.vec3(&at("axis"), get("axis")).and_then(|a| {
                    let unit = crate::lower::geom::normalize(a);
                    if unit.is_none() {
                        self.problem(&at("axis"), "must be a non-zero vector");
                    }
                    unit
                });
                let length_m = self.positive(&at("length_m"), get("length_m"));
                let radius_m = self.positive(&at("radius_m"), get("radius_m"));
                Some(Shape::Cylinder {
                    base_m: base_m?,
                    axis: axis?,
                    length_m: length_m?,
                    radius_m: radius_m?,
                })
            }
            _ => {
                let centre_m = self.vec3(&at("centre_m"), get("centre_m"));
                let half_extent_m = self
                    .vec3(&at("half_extent_m"), get("half_extent_m"))
                    .and_then(|h| {
                        let ok = h.iter().all(|&x| x > 0.0);
                        if !ok {
                            self.problem(
                                &at("half_extent_m"),
                                "every half extent must be positive",
                            );
                        }
                        ok.then_some(h)
                    });
                let rotation = self.rotation(&at("rotation"), get("rotation"));
                Some(Shape::Box {
                    centre_m: centre_m?,
                    half_extent_m: half_extent_m?,
                    rotation: rotation?,
                })
            }
        }
    }
}
