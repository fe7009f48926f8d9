//! The price of robustness over operating conditions (docs/language.md,
//! "Operating conditions"): every condition's J at the placement fitted to
//! all of them (the robust s*) and at each condition's own optimum (the
//! same search on the scenario with that condition alone). `cellc solve`
//! computes it; its table goes into the solve's text and JSON, and
//! `cellc report --result` shows it.

use crate::ir::{ConditionObjective, Scenario};
use crate::prob::Evaluation;
use crate::report::sheet::{ParamValue, assignments};
use serde::{Deserialize, Serialize};

/// The table: one placement per row, one condition per column.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriceOfRobustness {
    /// How the conditions' costs combine into J (`mean`, `worst`,
    /// `cvar 0.25`).
    pub objective: String,
    /// The conditions, in the file's order (the columns).
    pub conditions: Vec<String>,
    /// The robust s* first, then each condition's own optimum.
    pub placements: Vec<Placement>,
    /// False when the run stopped before every condition was fitted alone.
    pub complete: bool,
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// The condition this placement was fitted to alone; `None` for the
    /// robust s*.
    pub fitted_to: Option<String>,
    /// The parameters, in their display units.
    pub at: Vec<ParamValue>,
    /// J of the scenario (the conditions combined) at this placement.
    pub j: f64,
    /// Each condition's J_c at this placement, in the columns' order.
    pub j_conditions: Vec<f64>,
}

impl PriceOfRobustness {
    /// The table's first row: the robust s* and its evaluation.
    pub fn new(scenario: &Scenario, s: &[f64], evaluation: &Evaluation) -> Self {
        PriceOfRobustness {
            objective: match scenario.objective.conditions {
                ConditionObjective::Mean => "mean".into(),
                ConditionObjective::Worst => "worst".into(),
                ConditionObjective::Cvar(a) => format!("cvar {}", crate::check::format_number(a)),
            },
            conditions: scenario.conditions.iter().map(|c| c.name.clone()).collect(),
            placements: vec![Placement::new(scenario, None, s, evaluation)],
            complete: false,
        }
    }

    /// Every condition's J at its own optimum over its J at the robust s*
    /// (what robustness costs it: 1 when nothing), for the rows present.
    pub fn ratios(&self) -> Vec<Option<f64>> {
        let robust = self.placements.first().map(|p| p.j_conditions.as_slice());
        self.conditions
            .iter()
            .enumerate()
            .map(|(c, name)| {
                let at_robust = *robust?.get(c)?;
                let own = self
                    .placements
                    .iter()
                    .find(|p| p.fitted_to.as_deref() == Some(name.as_str()))?;
                let best = own.j_conditions.get(c)?.min(at_robust);
                (best > 0.0).then(|| at_robust / best)
            })
            .collect()
    }

    /// The table for a terminal.
    pub fn text(&self) -> String {
        let width = self
            .conditions
            .iter()
            .map(|c| c.len() + 4)
            .max()
            .unwrap_or(0)
            .max(12);
        let first = self
            .placements
            .iter()
            .map(|p| p.label().len())
            .max()
            .unwrap_or(0)
            .max(9);
        let mut out = String::from("price of robustness (each condition's J at each placement):\n");
        out += &format!("  {:<first$}", "placement");
        for c in &self.conditions {
            out += &format!(" {:>width$}", format!("J {c}"));
        }
        out += &format!(" {:>width$}\n", format!("J ({})", self.objective));
        for p in &self.placements {
            out += &format!("  {:<first$}", p.label());
            for j in &p.j_conditions {
                out += &format!(" {:>width$}", format!("{j:.3e}"));
            }
            out += &format!(" {:>width$}\n", format!("{:.3e}", p.j));
        }
        for p in &self.placements {
            out += &format!("  {}: {}\n", p.label(), assignments(&p.at));
        }
        for (name, ratio) in self.conditions.iter().zip(self.ratios()) {
            if let Some(r) = ratio {
                out += &format!(
                    "  `{name}`: its J at the robust s* is {} that at its own optimum\n",
                    times(r)
                );
            }
        }
        if !self.complete {
            out += "  (stopped before every condition was fitted alone)\n";
        }
        out
    }
}

/// A ratio for people: "1.0 x", "2300 x".
fn times(r: f64) -> String {
    if r < 10.0 {
        format!("{r:.1} x")
    } else {
        format!("{} x", crate::check::format_number(r.round()))
    }
}

impl Placement {
    /// The row's name: "robust s*" or "fitted to NAME".
    pub fn label(&self) -> String {
        match &self.fitted_to {
            None => "robust s*".to_string(),
            Some(c) => format!("fitted to {c}"),
        }
    }

    /// A row: the placement `s` (fitted to `fitted_to` alone, or the robust
    /// s*) and its evaluation under every condition.
    pub fn new(
        scenario: &Scenario,
        fitted_to: Option<String>,
        s: &[f64],
        evaluation: &Evaluation,
    ) -> Self {
        Placement {
            fitted_to,
            at: scenario
                .params
                .iter()
                .zip(s)
                .map(|(p, &v)| ParamValue {
                    name: p.name.clone(),
                    value: crate::units::from_si(v, &p.display_unit),
                    unit: p.display_unit.clone(),
                })
                .collect(),
            j: evaluation.j,
            j_conditions: evaluation.conditions.iter().map(|c| c.j).collect(),
        }
    }
}
