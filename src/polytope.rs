//! The feasible set of placement parameters, `{ s : A s <= b, A_eq s = b_eq }`,
//! and the convex programs cellc solves over it with clarabel: feasibility
//! (an LP), projection of a point (a QP), and the minimisation of a quadratic
//! model over the polytope intersected with a box (the search step of the
//! solver).
//!
//! Infeasibility is a *status*, not an error: an empty polytope is reported
//! with the rows that clarabel's Farkas certificate involves, so that the
//! checker can point at the constraints that cannot hold together.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT,
    SolverStatus, SupportedConeT, ZeroConeT,
};

use crate::ir::{ConstraintKind, Scenario};

/// Where a row of the polytope comes from, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowOrigin {
    /// `Scenario::constraints[i]`.
    Constraint(usize),
    /// The lower bound of parameter i (`-s_i <= -lower`).
    Lower(usize),
    /// The upper bound of parameter i (`s_i <= upper`).
    Upper(usize),
}

/// A row `coeffs . s <= rhs` (or `== rhs` in `Polytope::equalities`).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub coeffs: Vec<f64>,
    pub rhs: f64,
    pub origin: RowOrigin,
}

/// A convex polytope in parameter space.
#[derive(Debug, Clone, PartialEq)]
pub struct Polytope {
    pub dim: usize,
    /// Inequalities, bounds included.
    pub inequalities: Vec<Row>,
    pub equalities: Vec<Row>,
}

/// The outcome of the feasibility LP.
#[derive(Debug, Clone, PartialEq)]
pub enum Feasibility {
    /// Some point satisfies every row (within clarabel's tolerance).
    Feasible(Vec<f64>),
    /// No point does. `involved` lists the rows the infeasibility
    /// certificate puts weight on (indices into `inequalities` then, offset
    /// by their count, into `equalities`), with their origins.
    Infeasible { involved: Vec<RowOrigin> },
    /// Clarabel stopped without a verdict (numerical trouble).
    Unknown(String),
}

/// A violated row at a given point.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    pub origin: RowOrigin,
    /// By how much the row is violated (SI units of the row).
    pub amount: f64,
    pub equality: bool,
}

impl Polytope {
    /// The polytope of a scenario: its constraints and its parameter bounds.
    pub fn from_scenario(scenario: &Scenario) -> Self {
        let dim = scenario.params.len();
        let mut inequalities = Vec::new();
        let mut equalities = Vec::new();
        for (i, c) in scenario.constraints.iter().enumerate() {
            let row = Row {
                coeffs: c.coeffs.clone(),
                rhs: c.rhs,
                origin: RowOrigin::Constraint(i),
            };
            match c.kind {
                ConstraintKind::LessEq => inequalities.push(row),
                ConstraintKind::Equal => equalities.push(row),
            }
        }
        for (i, p) in scenario.params.iter().enumerate() {
            let mut e = vec![0.0; dim];
            e[i] = -1.0;
            inequalities.push(Row {
                coeffs: e.clone(),
                rhs: -p.lower,
                origin: RowOrigin::Lower(i),
            });
            e[i] = 1.0;
            inequalities.push(Row {
                coeffs: e,
                rhs: p.upper,
                origin: RowOrigin::Upper(i),
            });
        }
        Polytope {
            dim,
            inequalities,
            equalities,
        }
    }

    /// Rows violated at `s` by more than `tol` (relative to the row's scale).
    pub fn violations(&self, s: &[f64], tol: f64) -> Vec<Violation> {
        let mut out = Vec::new();
        let mut visit = |row: &Row, equality: bool| {
            let lhs: f64 = row.coeffs.iter().zip(s).map(|(a, x)| a * x).sum();
            let scale = 1.0 + row.rhs.abs() + row.coeffs.iter().map(|a| a.abs()).sum::<f64>();
            let excess = if equality {
                (lhs - row.rhs).abs()
            } else {
                lhs - row.rhs
            };
            if excess > tol * scale {
                out.push(Violation {
                    origin: row.origin,
                    amount: excess,
                    equality,
                });
            }
        };
        self.inequalities.iter().for_each(|r| visit(r, false));
        self.equalities.iter().for_each(|r| visit(r, true));
        out
    }

    /// True when `s` satisfies every row within `tol` (relative).
    pub fn contains(&self, s: &[f64], tol: f64) -> bool {
        self.violations(s, tol).is_empty()
    }

    /// Solves the feasibility LP (minimise 0 subject to the rows).
    pub fn feasibility(&self) -> Feasibility {
        let zero_hessian = CscMatrix::<f64>::zeros((self.dim, self.dim));
        let q = vec![0.0; self.dim];
        match self.solve_over(&zero_hessian, &q, &[], None) {
            Solution::Solved(x) => Feasibility::Feasible(x),
            Solution::Infeasible => Feasibility::Infeasible {
                involved: self.irreducible_infeasible_rows(),
            },
            Solution::Other(status) => Feasibility::Unknown(status),
        }
    }

    /// An irreducible infeasible subset of the rows (a deletion filter: drop
    /// each row in turn and keep it dropped when the rest stays infeasible),
    /// so that a message names only constraints that truly conflict. An
    /// interior-point certificate alone weighs every row a little.
    fn irreducible_infeasible_rows(&self) -> Vec<RowOrigin> {
        let mut kept = self.clone();
        let mut i = 0;
        while i < kept.inequalities.len() + kept.equalities.len() {
            let mut trial = kept.clone();
            if i < trial.inequalities.len() {
                trial.inequalities.remove(i);
            } else {
                trial.equalities.remove(i - trial.inequalities.len());
            }
            let zero_hessian = CscMatrix::<f64>::zeros((self.dim, self.dim));
            match trial.solve_over(&zero_hessian, &vec![0.0; self.dim], &[], None) {
                Solution::Infeasible => kept = trial,
                _ => i += 1,
            }
        }
        kept.inequalities
            .iter()
            .chain(&kept.equalities)
            .map(|r| r.origin)
            .collect()
    }

    /// The point of the polytope nearest to `s0` in the metric
    /// `sum(((x - s0) / scale)^2)` (a QP). `None` when the polytope is empty.
    pub fn project(&self, s0: &[f64], scale: &[f64]) -> Option<Vec<f64>> {
        let h: Vec<Vec<f64>> = (0..self.dim)
            .map(|i| {
                let mut row = vec![0.0; self.dim];
                row[i] = 2.0 / (scale[i] * scale[i]);
                row
            })
            .collect();
        let g: Vec<f64> = (0..self.dim)
            .map(|i| -2.0 * s0[i] / (scale[i] * scale[i]))
            .collect();
        self.minimize_quadratic(&h, &g, &[])
    }

    /// Minimises `0.5 x' H x + g' x` over the polytope intersected with the
    /// extra rows `extra` (for example a trust box). `H` must be positive
    /// semidefinite (the caller regularises a model's Hessian). `None` when
    /// the feasible set is empty or clarabel fails.
    pub fn minimize_quadratic(&self, h: &[Vec<f64>], g: &[f64], extra: &[Row]) -> Option<Vec<f64>> {
        self.minimize_quadratic_over(h, g, extra, None)
    }

    /// As `minimize_quadratic`, over the polytope intersected with the
    /// Euclidean ball `|x - centre| <= radius` (a second-order cone): the
    /// trust region of a model step, whose steps should not grow with the
    /// dimension as a box's corners do.
    pub fn minimize_quadratic_in_ball(
        &self,
        h: &[Vec<f64>],
        g: &[f64],
        centre: &[f64],
        radius: f64,
    ) -> Option<Vec<f64>> {
        self.minimize_quadratic_over(h, g, &[], Some((centre, radius)))
    }

    /// As `minimize_quadratic` over the polytope alone, telling an empty
    /// polytope (`Solution::Infeasible`, a certificate) from a failure of
    /// clarabel, for callers that draw conclusions from emptiness.
    pub fn solve_quadratic(&self, h: &[Vec<f64>], g: &[f64]) -> Solution {
        self.solve_over(&upper_triangle(h, self.dim), g, &[], None)
    }

    fn minimize_quadratic_over(
        &self,
        h: &[Vec<f64>],
        g: &[f64],
        extra: &[Row],
        ball: Option<(&[f64], f64)>,
    ) -> Option<Vec<f64>> {
        match self.solve_over(&upper_triangle(h, self.dim), g, extra, ball) {
            Solution::Solved(x) => Some(x),
            _ => None,
        }
    }

    fn solve_over(
        &self,
        p: &CscMatrix<f64>,
        q: &[f64],
        extra: &[Row],
        ball: Option<(&[f64], f64)>,
    ) -> Solution {
        let n = self.dim;
        // Equalities first (zero cone), then inequalities (nonnegative cone),
        // as clarabel reads the cones in order: A x + slack = b.
        let ineq: Vec<&Row> = self.inequalities.iter().chain(extra).collect();
        let rows: Vec<&Row> = self.equalities.iter().chain(ineq.iter().copied()).collect();
        // A ball adds the rows (radius; x - centre) of a second-order cone:
        // slack = b - A x with A = (0; -I) and b = (radius; -centre).
        let m = rows.len() + ball.map_or(0, |_| n + 1);
        let mut colptr = vec![0usize];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        for j in 0..n {
            for (i, row) in rows.iter().enumerate() {
                if row.coeffs[j] != 0.0 {
                    rowval.push(i);
                    nzval.push(row.coeffs[j]);
                }
            }
            if ball.is_some() {
                rowval.push(rows.len() + 1 + j);
                nzval.push(-1.0);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(m, n, colptr, rowval, nzval);
        let mut b: Vec<f64> = rows.iter().map(|r| r.rhs).collect();
        if let Some((centre, radius)) = ball {
            b.push(radius);
            b.extend(centre.iter().map(|c| -c));
        }
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if !self.equalities.is_empty() {
            cones.push(ZeroConeT(self.equalities.len()));
        }
        if !ineq.is_empty() {
            cones.push(NonnegativeConeT(ineq.len()));
        }
        if ball.is_some() {
            cones.push(SecondOrderConeT(n + 1));
        }
        let settings = match DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(200)
            .build()
        {
            Ok(s) => s,
            Err(e) => return Solution::Other(format!("clarabel settings: {e}")),
        };
        let mut solver = match DefaultSolver::new(p, q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => return Solution::Other(format!("clarabel setup: {e:?}")),
        };
        solver.solve();
        let status = solver.solution.status;
        match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                Solution::Solved(solver.solution.x.clone())
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Solution::Infeasible
            }
            other => Solution::Other(format!("{other:?}")),
        }
    }
}

/// The outcome of a convex program over a polytope.
#[derive(Debug, Clone, PartialEq)]
pub enum Solution {
    /// A minimiser (within clarabel's tolerance).
    Solved(Vec<f64>),
    /// The feasible set is empty (clarabel's certificate).
    Infeasible,
    /// Clarabel stopped without a verdict.
    Other(String),
}

/// The upper triangle of the symmetric part of `h`, column by column, as
/// clarabel takes P.
fn upper_triangle(h: &[Vec<f64>], n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..n {
        for (i, row) in h.iter().enumerate().take(j + 1) {
            let v = 0.5 * (row[j] + h[j][i]);
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_square() -> Polytope {
        let mut rows = Vec::new();
        for i in 0..2 {
            let mut e = vec![0.0; 2];
            e[i] = -1.0;
            rows.push(Row {
                coeffs: e.clone(),
                rhs: 0.0,
                origin: RowOrigin::Lower(i),
            });
            e[i] = 1.0;
            rows.push(Row {
                coeffs: e,
                rhs: 1.0,
                origin: RowOrigin::Upper(i),
            });
        }
        Polytope {
            dim: 2,
            inequalities: rows,
            equalities: Vec::new(),
        }
    }

    #[test]
    fn square_is_feasible() {
        match unit_square().feasibility() {
            Feasibility::Feasible(x) => assert!(unit_square().contains(&x, 1e-7)),
            other => panic!("expected feasible, got {other:?}"),
        }
    }

    #[test]
    fn contradiction_names_its_rows() {
        let mut p = unit_square();
        // s0 + s1 >= 3 cannot hold in the unit square.
        p.inequalities.push(Row {
            coeffs: vec![-1.0, -1.0],
            rhs: -3.0,
            origin: RowOrigin::Constraint(0),
        });
        match p.feasibility() {
            Feasibility::Infeasible { involved } => {
                assert!(involved.contains(&RowOrigin::Constraint(0)));
                assert!(involved.contains(&RowOrigin::Upper(0)));
                assert!(involved.contains(&RowOrigin::Upper(1)));
                assert!(!involved.contains(&RowOrigin::Lower(0)));
            }
            other => panic!("expected infeasible, got {other:?}"),
        }
    }

    #[test]
    fn projection_lands_on_the_nearest_face() {
        let p = unit_square();
        let x = p.project(&[2.0, 0.5], &[1.0, 1.0]).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-6,
            "{x:?}"
        );
    }

    #[test]
    fn ball_limits_the_step() {
        // Minimise |x - (2, 2)|^2 over the unit square within 0.5 of (0.5, 0.5).
        let p = unit_square();
        let h = vec![vec![2.0, 0.0], vec![0.0, 2.0]];
        let x = p
            .minimize_quadratic_in_ball(&h, &[-4.0, -4.0], &[0.5, 0.5], 0.5)
            .unwrap();
        let expected = 0.5 + 0.5 / 2f64.sqrt();
        assert!(
            (x[0] - expected).abs() < 1e-6 && (x[1] - expected).abs() < 1e-6,
            "{x:?}"
        );
    }

    #[test]
    fn equality_is_respected() {
        let mut p = unit_square();
        p.equalities.push(Row {
            coeffs: vec![1.0, -1.0],
            rhs: 0.0,
            origin: RowOrigin::Constraint(0),
        });
        let x = p.project(&[1.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(
            (x[0] - 0.5).abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-6,
            "{x:?}"
        );
    }
}
