//! Stage 5 (landscape): J(s) over a 1-D or 2-D grid of parameters, the
//! others held at a base point, evaluated in parallel through one
//! `prob::Evaluator` and returned in a fixed order (`cellc sweep`).
//!
//! The grid is row-major: the first axis is the outer one, the second the
//! inner one. Rows run in parallel, each row in order, so along a row only
//! the sensors that depend on the inner parameter move and the evaluator's
//! per-sensor cache serves the others: a 2-D sweep of two sensors pays for
//! one sensor lowering per point, not two.

use crate::ir::Scenario;
use crate::prob::{EvalError, Evaluator};
use rayon::prelude::*;

/// Points per axis when `--param NAME` gives no range.
pub const DEFAULT_STEPS: usize = 21;
/// Guard against a typo that would run for hours (`=0:1:10000` squared).
pub const MAX_POINTS: usize = 100_000;

/// One swept parameter: `steps` evenly spaced values from `lower_si` to
/// `upper_si` inclusive.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub param_index: usize,
    pub name: String,
    pub lower_si: f64,
    pub upper_si: f64,
    pub steps: usize,
    /// The parameter's display unit ("" for a normalised position).
    pub display_unit: String,
}

impl Axis {
    /// The i-th value, SI units. The last one is exactly `upper_si`, so
    /// that a sweep to a bound never steps past it by rounding.
    pub fn value(&self, i: usize) -> f64 {
        if self.steps <= 1 {
            return self.lower_si;
        }
        if i + 1 == self.steps {
            return self.upper_si;
        }
        let t = i as f64 / (self.steps - 1) as f64;
        self.lower_si + (self.upper_si - self.lower_si) * t
    }

    pub fn values(&self) -> Vec<f64> {
        (0..self.steps).map(|i| self.value(i)).collect()
    }

    /// The label of this axis with its unit, for CSV headers and plots.
    pub fn label(&self) -> String {
        if self.display_unit.is_empty() {
            self.name.clone()
        } else {
            format!("{} [{}]", self.name, self.display_unit)
        }
    }
}

/// Parses `NAME`, `NAME=LO:HI` or `NAME=LO:HI:STEPS` against `scenario`.
/// `LO` and `HI` carry the parameter's unit (`-85cm`) or are plain numbers
/// for dimensionless positions; they default to the parameter's bounds.
pub fn parse_axis(scenario: &Scenario, spec: &str) -> Result<Axis, String> {
    let (name, range) = match spec.split_once('=') {
        Some((n, r)) => (n.trim(), Some(r.trim())),
        None => (spec.trim(), None),
    };
    let index = scenario.param_index(name).ok_or_else(|| {
        let known: Vec<&str> = scenario.params.iter().map(|p| p.name.as_str()).collect();
        format!(
            "`--param {spec}`: no parameter `{name}`; the scenario declares: {}",
            known.join(", ")
        )
    })?;
    let param = &scenario.params[index];
    let mut axis = Axis {
        param_index: index,
        name: param.name.clone(),
        lower_si: param.lower,
        upper_si: param.upper,
        steps: DEFAULT_STEPS,
        display_unit: param.display_unit.clone(),
    };
    if let Some(range) = range {
        let parts: Vec<&str> = range.split(':').map(str::trim).collect();
        if parts.len() != 2 && parts.len() != 3 {
            return Err(format!(
                "`--param {spec}`: write the range as LO:HI or LO:HI:STEPS, for example {name}=0:1:41"
            ));
        }
        let quantity = |t: &str| {
            crate::units::parse_quantity(t, param.dimension)
                .map_err(|e| format!("`--param {spec}`: {e}"))
        };
        axis.lower_si = quantity(parts[0])?;
        axis.upper_si = quantity(parts[1])?;
        if let Some(steps) = parts.get(2) {
            axis.steps = steps
                .parse::<usize>()
                .ok()
                .filter(|&n| (1..=MAX_POINTS).contains(&n))
                .ok_or_else(|| {
                    format!("`--param {spec}`: STEPS must be a whole number from 1 to {MAX_POINTS}")
                })?;
        }
    }
    if !(axis.lower_si.is_finite() && axis.upper_si.is_finite()) || axis.lower_si > axis.upper_si {
        return Err(format!(
            "`--param {spec}`: the range must be finite with LO <= HI"
        ));
    }
    if axis.steps > 1 && axis.lower_si == axis.upper_si {
        axis.steps = 1;
    }
    Ok(axis)
}

/// The value of one grid point, or why it has none (a point outside the
/// constraints, a pose that does not exist): sweeps cross infeasible
/// regions and report them instead of stopping.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// Indices along each axis.
    pub index: Vec<usize>,
    /// The whole parameter vector, SI units, declaration order.
    pub s: Vec<f64>,
    pub outcome: Result<PointValue, String>,
}

/// J and its parts at one point (`prob::Evaluation` without the sensors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointValue {
    pub j: f64,
    pub so: f64,
    pub uo: f64,
    pub penalty: f64,
}

impl SweepPoint {
    /// J, or NaN where there is none (plots leave such points out).
    pub fn j(&self) -> f64 {
        self.outcome.as_ref().map_or(f64::NAN, |v| v.j)
    }
}

/// A finished sweep: the axes and every point, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub axes: Vec<Axis>,
    pub points: Vec<SweepPoint>,
    /// The model J was computed with.
    pub model: crate::ir::ModelInfo,
}

impl Sweep {
    /// The feasible point of least J (the first in grid order on ties).
    pub fn best(&self) -> Option<&SweepPoint> {
        let mut best: Option<&SweepPoint> = None;
        for p in &self.points {
            let j = p.j();
            if j.is_nan() {
                continue;
            }
            if best.is_none_or(|b| j < b.j()) {
                best = Some(p);
            }
        }
        best
    }

    /// J along the axes, NaN where infeasible (row-major).
    pub fn j_values(&self) -> Vec<f64> {
        self.points.iter().map(SweepPoint::j).collect()
    }
}

/// Evaluates J at every grid point of `axes` (one or two, distinct
/// parameters) with the other parameters at `base` (SI units).
pub fn run(evaluator: &Evaluator, base: &[f64], axes: &[Axis]) -> Result<Sweep, String> {
    run_observed(evaluator, base, axes, &|| {})
}

/// `run`, calling `point_done` after each point is evaluated (from the
/// thread that evaluated it, in no fixed order), for progress reports.
pub fn run_observed(
    evaluator: &Evaluator,
    base: &[f64],
    axes: &[Axis],
    point_done: &(dyn Fn() + Sync),
) -> Result<Sweep, String> {
    let n_params = evaluator.scenario().params.len();
    if base.len() != n_params {
        return Err(format!(
            "the base point has {} values, the scenario {n_params} parameters",
            base.len()
        ));
    }
    if axes.is_empty() || axes.len() > 2 {
        return Err(format!(
            "a sweep takes one or two parameters, not {}",
            axes.len()
        ));
    }
    if axes.len() == 2 && axes[0].param_index == axes[1].param_index {
        return Err(format!("`{}` is swept twice", axes[0].name));
    }
    if let Some(a) = axes.iter().find(|a| a.param_index >= n_params) {
        return Err(format!("`{}` is not a parameter of this scenario", a.name));
    }
    let total: usize = axes.iter().map(|a| a.steps).product();
    if total > MAX_POINTS {
        return Err(format!(
            "{total} points is more than {MAX_POINTS}; use fewer steps"
        ));
    }
    let point_at = |index: Vec<usize>| {
        let mut s = base.to_vec();
        for (axis, &i) in axes.iter().zip(&index) {
            s[axis.param_index] = axis.value(i);
        }
        let outcome = evaluator
            .evaluate(&s)
            .map(|e| PointValue {
                j: e.j,
                so: e.so,
                uo: e.uo,
                penalty: e.penalty,
            })
            .map_err(|e: EvalError| e.to_string());
        point_done();
        SweepPoint { index, s, outcome }
    };
    let points: Vec<SweepPoint> = if axes.len() == 1 {
        (0..axes[0].steps)
            .into_par_iter()
            .map(|i| point_at(vec![i]))
            .collect()
    } else {
        let rows: Vec<Vec<SweepPoint>> = (0..axes[0].steps)
            .into_par_iter()
            .map(|i| {
                (0..axes[1].steps)
                    .map(|j| point_at(vec![i, j]))
                    .collect::<Vec<_>>()
            })
            .collect();
        rows.into_iter().flatten().collect()
    };
    Ok(Sweep {
        axes: axes.to_vec(),
        points,
        model: evaluator.scenario().objective.model_info(),
    })
}

/// The sweep as CSV: one column per axis (display units), J, so, uo,
/// penalty, error, after a first column naming the scenario (several
/// share one file with `--compare`) and a second naming the model
/// (`consistent`, `paper (union)`, `paper (mean)`). Floats are printed
/// shortest round-trip, so the file holds exactly the computed values.
pub fn to_csv(sweeps: &[(String, &Sweep)]) -> String {
    let mut out = String::new();
    let Some((_, first)) = sweeps.first() else {
        return out;
    };
    out.push_str("scenario,model");
    for axis in &first.axes {
        out.push(',');
        out.push_str(&axis.name);
        if !axis.display_unit.is_empty() {
            out.push('_');
            out.push_str(&axis.display_unit);
        }
    }
    out.push_str(",J,so,uo,penalty,error\n");
    for (label, sweep) in sweeps {
        for p in &sweep.points {
            out.push_str(&csv_field(label));
            out.push(',');
            out.push_str(&csv_field(sweep.model.label()));
            for axis in &sweep.axes {
                let v = crate::units::from_si(p.s[axis.param_index], &axis.display_unit);
                out.push_str(&format!(",{v}"));
            }
            match &p.outcome {
                Ok(v) => out.push_str(&format!(",{},{},{},{},\n", v.j, v.so, v.uo, v.penalty)),
                Err(e) => out.push_str(&format!(",,,,,{}\n", csv_field(e))),
            }
        }
    }
    out
}

/// Quotes a CSV field when it holds a comma, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

#[cfg(test)]
mod tests;
