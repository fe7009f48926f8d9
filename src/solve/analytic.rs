//! Stage 5 (solve): analytic test problems with linear constraints, shared
//! by the solver's tests and its benchmark (`benches/solver.rs`).
//!
//! Each problem lives in a box that is not `[0, 1]^n` (so that scaling is
//! exercised) and has the general constraint `sum(s) <= b` active at its
//! optimum. `reference_value` is the optimum f_L: exact for the quadratic
//! (clarabel's QP), the absolute-value sum (a closed form) and the floored
//! quadratic; for Rosenbrock, the best value of a long, tight run.

use super::{Options, Problem, Silent, solve};

/// The four families of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// `(s - c)' Q (s - c)`, `Q` tridiagonal (1 on the diagonal, 0.25 beside it).
    Quadratic,
    /// `sum |s_i - c_i|`: non-smooth.
    AbsoluteSum,
    /// The quadratic floored to a 0.01 grid, as voxel costs are.
    FlooredQuadratic,
    /// `sum 100 (s_{i+1} - s_i^2)^2 + (1 - s_i)^2`, n >= 2.
    Rosenbrock,
}

impl Family {
    pub const ALL: [Family; 4] = [
        Family::Quadratic,
        Family::AbsoluteSum,
        Family::FlooredQuadratic,
        Family::Rosenbrock,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Family::Quadratic => "quadratic",
            Family::AbsoluteSum => "abs-sum",
            Family::FlooredQuadratic => "floored-quadratic",
            Family::Rosenbrock => "rosenbrock",
        }
    }
}

/// One analytic problem.
#[derive(Debug, Clone)]
pub struct Analytic {
    pub family: Family,
    pub n: usize,
    pub problem: Problem,
    centre: Vec<f64>,
}

const CENTRE: f64 = 1.5;

impl Analytic {
    pub fn new(family: Family, n: usize) -> Self {
        let (lower, upper, start, rhs) = match family {
            Family::Rosenbrock => {
                let start = (0..n)
                    .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
                    .collect();
                (vec![-2.0; n], vec![2.0; n], start, 0.75 * n as f64)
            }
            _ => {
                let lower = (0..n).map(|i| -1.0 - 0.1 * i as f64).collect();
                let upper = (0..n).map(|i| 3.0 + 0.5 * i as f64).collect();
                (lower, upper, vec![-0.5; n], 0.5 * n as f64)
            }
        };
        let problem = Problem::in_box(lower, upper, start, &[(vec![1.0; n], rhs)]);
        Analytic {
            family,
            n,
            problem,
            centre: vec![CENTRE; n],
        }
    }

    pub fn value(&self, s: &[f64]) -> f64 {
        match self.family {
            Family::Quadratic => self.quadratic(s),
            Family::AbsoluteSum => s.iter().zip(&self.centre).map(|(a, c)| (a - c).abs()).sum(),
            Family::FlooredQuadratic => (self.quadratic(s) / 0.01).floor() * 0.01,
            Family::Rosenbrock => (0..self.n.saturating_sub(1))
                .map(|i| 100.0 * (s[i + 1] - s[i] * s[i]).powi(2) + (1.0 - s[i]).powi(2))
                .sum(),
        }
    }

    fn quadratic(&self, s: &[f64]) -> f64 {
        let d: Vec<f64> = s.iter().zip(&self.centre).map(|(a, c)| a - c).collect();
        let mut total = 0.0;
        for i in 0..self.n {
            total += d[i] * d[i];
            if i + 1 < self.n {
                total += 0.5 * d[i] * d[i + 1];
            }
        }
        total
    }

    /// The optimum f_L over the polytope.
    pub fn reference_value(&self) -> f64 {
        match self.family {
            Family::Quadratic => self.value(&self.quadratic_minimiser()),
            Family::FlooredQuadratic => {
                let q = Analytic {
                    family: Family::Quadratic,
                    ..self.clone()
                };
                (q.value(&self.quadratic_minimiser()) / 0.01).floor() * 0.01
            }
            // Feasible points have sum(c - s) >= n (c_i = 1.5, sum(s) <= n/2),
            // and s = 0.5 attains it.
            Family::AbsoluteSum => (CENTRE - 0.5) * self.n as f64,
            Family::Rosenbrock => {
                let options = Options {
                    mesh_tolerance: 1e-9,
                    max_evaluations: 200_000,
                    threads: 1,
                    ..Options::default()
                };
                let objective = |s: &[f64]| self.value(s);
                solve(&self.problem, &objective, &options, &mut Silent)
                    .ok()
                    .and_then(|r| r.best_value)
                    .unwrap_or(0.0)
            }
        }
    }

    /// The minimiser of the smooth quadratic over the polytope (clarabel QP
    /// of `0.5 s' (2Q) s - (2Q c)' s`).
    fn quadratic_minimiser(&self) -> Vec<f64> {
        let n = self.n;
        let mut q = vec![vec![0.0; n]; n];
        for i in 0..n {
            q[i][i] = 2.0;
            if i + 1 < n {
                q[i][i + 1] = 0.5;
                q[i + 1][i] = 0.5;
            }
        }
        let g: Vec<f64> = (0..n)
            .map(|i| -(0..n).map(|j| q[i][j] * self.centre[j]).sum::<f64>())
            .collect();
        self.problem
            .polytope
            .minimize_quadratic(&q, &g, &[])
            .unwrap_or_else(|| vec![0.5; n])
    }
}

/// An objective that evaluates an `Analytic` problem and records every
/// value in call order and every call outside the polytope: what the
/// benchmark and the tests measure (evaluations to a target, infeasible
/// evaluations).
pub struct Recorder<'a> {
    pub analytic: &'a Analytic,
    pub values: std::sync::Mutex<Vec<f64>>,
    pub infeasible: std::sync::Mutex<usize>,
}

impl<'a> Recorder<'a> {
    pub fn new(analytic: &'a Analytic) -> Self {
        Recorder {
            analytic,
            values: std::sync::Mutex::new(Vec::new()),
            infeasible: std::sync::Mutex::new(0),
        }
    }

    /// The values in call order.
    pub fn values(&self) -> Vec<f64> {
        self.values.lock().map(|v| v.clone()).unwrap_or_default()
    }

    /// How many calls were outside the polytope.
    pub fn infeasible(&self) -> usize {
        self.infeasible.lock().map(|n| *n).unwrap_or(0)
    }
}

impl super::Objective for Recorder<'_> {
    fn evaluate(&self, s: &[f64]) -> Result<f64, String> {
        if !self.analytic.problem.polytope.contains(s, 1e-12)
            && let Ok(mut n) = self.infeasible.lock()
        {
            *n += 1;
        }
        let v = self.analytic.value(s);
        if let Ok(mut values) = self.values.lock() {
            values.push(v);
        }
        Ok(v)
    }
}

/// An observer that keeps every checkpoint as JSON, for the tests that
/// resume from each of them.
#[derive(Default)]
pub struct Keeper {
    pub checkpoints: Vec<String>,
}

impl super::Observer for Keeper {
    fn wants_checkpoints(&self) -> bool {
        true
    }
    fn checkpoint(&mut self, checkpoint: &super::Checkpoint) {
        self.checkpoints.push(checkpoint.to_json());
    }
}
