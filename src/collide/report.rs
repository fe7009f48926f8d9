//! On-line collision check: the report of a `cellc collide` run, as a text
//! table (one line per configuration) or as JSON.

use super::Prepared;
use super::maps::Verdict;
use crate::ir::{JointKind, Robot, Scenario};

/// One configuration and its verdict, with where it came from.
pub struct Checked {
    pub label: String,
    pub q: Vec<f64>,
    pub verdict: Verdict,
}

/// The outcome of a run, rendered as text or JSON.
pub struct Report<'a> {
    pub scenario: &'a Scenario,
    pub robot: &'a Robot,
    pub prepared: &'a Prepared,
    pub s: &'a [f64],
    pub checked: &'a [Checked],
    pub maps_note: Option<serde_json::Value>,
    pub elapsed_s: f64,
}

impl Report<'_> {
    fn joint_display(&self, j: usize, value: f64) -> (f64, &'static str) {
        match self.robot.joints[j].kind {
            JointKind::Revolute => (value.to_degrees(), "deg"),
            JointKind::Prismatic => (value * 100.0, "cm"),
        }
    }

    fn q_text(&self, q: &[f64]) -> String {
        let parts: Vec<String> = q
            .iter()
            .enumerate()
            .map(|(j, &v)| {
                let (x, unit) = self.joint_display(j, v);
                format!("{}={x:.2}{unit}", self.robot.joints[j].name)
            })
            .collect();
        parts.join(",")
    }

    fn sensor_names(&self, indices: &[usize]) -> Vec<String> {
        indices
            .iter()
            .map(|&s| self.prepared.views[s].name.clone())
            .collect()
    }

    pub fn text(&self) -> String {
        let mut out = String::new();
        let placement: Vec<String> = self
            .scenario
            .params
            .iter()
            .zip(self.s)
            .map(|(p, &v)| format!("{} = {}", p.name, crate::units::show(v, &p.display_unit)))
            .collect();
        out.push_str(&format!("placement: {}\n", placement.join(", ")));
        out.push_str(&format!("q_now: {}\n", self.q_text(&self.prepared.q_now)));
        for (view, obstacle) in self.prepared.views.iter().zip(&self.prepared.obstacles) {
            let set = obstacle
                .codes
                .iter()
                .filter(|&&c| c != crate::collide::NEVER)
                .count();
            out.push_str(&format!(
                "sensor {} ({:?}, {}x{}): {} obstacle pixels, {} omitted (robot at q_now){}\n",
                view.name,
                view.kind,
                view.width_px,
                view.height_px,
                set,
                obstacle.n_omitted(),
                if obstacle.witness {
                    ""
                } else {
                    "; abstains: a scanner or curtain sees a thin sheet of the robot and clears nothing"
                }
            ));
        }
        for c in self.checked {
            let verdict = if c.verdict.free {
                match c.verdict.cleared_by {
                    Some(s) => format!("free (cleared by {})", self.prepared.views[s].name),
                    None => "free".to_string(),
                }
            } else {
                "PSEUDO COLLISION".to_string()
            };
            let flagged = if c.verdict.flagged_by.is_empty() {
                String::new()
            } else {
                format!(
                    "; flagged by {}",
                    self.sensor_names(&c.verdict.flagged_by).join(", ")
                )
            };
            out.push_str(&format!(
                "{} [{}]: {verdict}{flagged}\n",
                self.q_text(&c.q),
                c.label
            ));
        }
        let collisions = self.checked.iter().filter(|c| !c.verdict.free).count();
        out.push_str(&format!(
            "{} configurations: {} free, {} in pseudo collision ({:.1} ms)\n",
            self.checked.len(),
            self.checked.len() - collisions,
            collisions,
            self.elapsed_s * 1e3
        ));
        if let Some(note) = &self.maps_note {
            out.push_str(&format!("precomputed maps: {note}\n"));
        }
        out
    }

    pub fn json(&self) -> String {
        let q_object = |q: &[f64]| -> serde_json::Value {
            self.robot
                .joints
                .iter()
                .zip(q)
                .map(|(j, &v)| (j.name.clone(), serde_json::json!(v)))
                .collect::<serde_json::Map<_, _>>()
                .into()
        };
        let results: Vec<serde_json::Value> = self
            .checked
            .iter()
            .map(|c| {
                serde_json::json!({
                    "source": c.label,
                    "q": q_object(&c.q),
                    "free": c.verdict.free,
                    "flagged_by": self.sensor_names(&c.verdict.flagged_by),
                    "cleared_by": c.verdict.cleared_by.map(|s| self.prepared.views[s].name.clone()),
                    "every_sensor_scanned": c.verdict.exhaustive,
                })
            })
            .collect();
        let sensors: Vec<serde_json::Value> = self
            .prepared
            .views
            .iter()
            .zip(&self.prepared.obstacles)
            .map(|(v, o)| {
                serde_json::json!({
                    "name": v.name,
                    "kind": v.kind,
                    "position_m": v.pose.position_m,
                    "obstacle_pixels": o.codes.iter().filter(|&&c| c != crate::collide::NEVER).count(),
                    "omitted_pixels": o.n_omitted(),
                    "witness": o.witness,
                })
            })
            .collect();
        let placement: serde_json::Map<String, serde_json::Value> = self
            .scenario
            .params
            .iter()
            .zip(self.s)
            .map(|(p, &v)| {
                (
                    p.name.clone(),
                    serde_json::json!(crate::units::from_si(v, &p.display_unit)),
                )
            })
            .collect();
        let value = serde_json::json!({
            "units": "q in radians (revolute) or metres (prismatic); placement in each parameter's display unit",
            "placement": placement,
            "q_now": q_object(&self.prepared.q_now),
            "sensors": sensors,
            "precomputed_maps": self.maps_note,
            "results": results,
            "free": self.checked.iter().filter(|c| c.verdict.free).count(),
            "pseudo_collision": self.checked.iter().filter(|c| !c.verdict.free).count(),
            "elapsed_s": self.elapsed_s,
        });
        serde_json::to_string_pretty(&value).unwrap_or_default() + "\n"
    }
}
