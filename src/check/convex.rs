//! Stage 2: the small convex programs of the whole-scenario checks that
//! must hold over every feasible placement, not over each parameter's box:
//! the placement polytope `A s <= b` (bounds included) with a few more
//! variables (a point of an obstacle, of the work cell, a position along a
//! segment), solved with clarabel through `crate::polytope`.
//!
//! A mount whose focal centre is affine in s (`mount point`, `mount
//! rectangle`) sweeps the image of the polytope, a convex set, so whether
//! it can reach a convex solid, and how near it comes to one, are convex
//! programs: the least squared distance between the image and the solid.

use crate::ir::{Affine, Mount, Vec3};
use crate::lower::geom::{add, scale};
use crate::polytope::{Polytope, Row, RowOrigin, Solution};

/// The polytope over `z = (s, y)`: the placement parameters s and `extra`
/// auxiliary variables y, with rows added by the checks.
#[derive(Debug, Clone)]
pub(super) struct Program {
    polytope: Polytope,
}

/// Rows of a program that are not the scenario's (an auxiliary variable's
/// bounds, a slab of an obstacle) carry this origin, as the lifted programs
/// of the solver do; they never reach a message.
const AUXILIARY: RowOrigin = RowOrigin::Constraint(usize::MAX);

impl Program {
    /// The placement polytope with `extra` free auxiliary variables after
    /// the parameters.
    pub fn over(placements: &Polytope, extra: usize) -> Self {
        let widen = |row: &Row| Row {
            coeffs: row
                .coeffs
                .iter()
                .copied()
                .chain(std::iter::repeat_n(0.0, extra))
                .collect(),
            rhs: row.rhs,
            origin: row.origin,
        };
        Program {
            polytope: Polytope {
                dim: placements.dim + extra,
                inequalities: placements.inequalities.iter().map(widen).collect(),
                equalities: placements.equalities.iter().map(widen).collect(),
            },
        }
    }

    pub fn dim(&self) -> usize {
        self.polytope.dim
    }

    /// Adds the row `coeffs . z <= rhs` (`coeffs` has `dim` entries).
    pub fn at_most(&mut self, coeffs: Vec<f64>, rhs: f64) {
        debug_assert_eq!(coeffs.len(), self.dim());
        self.polytope.inequalities.push(Row {
            coeffs,
            rhs,
            origin: AUXILIARY,
        });
    }

    /// Adds `low <= z[var] <= high`.
    pub fn bound(&mut self, var: usize, low: f64, high: f64) {
        let mut e = vec![0.0; self.dim()];
        e[var] = 1.0;
        self.at_most(e.clone(), high);
        e[var] = -1.0;
        self.at_most(e, -low);
    }

    /// The least `|G z + h|^2` over the program, with the point that gives
    /// it; `None` when the program is infeasible or clarabel fails. `g`
    /// holds the rows of G, each with `dim` entries.
    pub fn least_squares(&self, g: &[Vec<f64>], h: &[f64]) -> Option<(f64, Vec<f64>)> {
        match self.solve_least_squares(g, h) {
            Solved::Optimal(value, z) => Some((value, z)),
            Solved::Infeasible | Solved::Failed => None,
        }
    }

    /// As `least_squares`, telling an infeasible program from a failure.
    pub fn solve_least_squares(&self, g: &[Vec<f64>], h: &[f64]) -> Solved {
        let n = self.dim();
        // 0.5 z' H z + q' z with H = 2 G'G, q = 2 G'h.
        let mut hessian = vec![vec![0.0; n]; n];
        let mut linear = vec![0.0; n];
        for (row, &offset) in g.iter().zip(h) {
            for i in 0..n {
                if row[i] == 0.0 {
                    continue;
                }
                linear[i] += 2.0 * row[i] * offset;
                for j in 0..n {
                    hessian[i][j] += 2.0 * row[i] * row[j];
                }
            }
        }
        let z = match self.polytope.solve_quadratic(&hessian, &linear) {
            Solution::Solved(z) => z,
            Solution::Infeasible => return Solved::Infeasible,
            Solution::Other(_) => return Solved::Failed,
        };
        let value = g
            .iter()
            .zip(h)
            .map(|(row, &offset)| {
                let r: f64 = row.iter().zip(&z).map(|(a, x)| a * x).sum::<f64>() + offset;
                r * r
            })
            .sum();
        Solved::Optimal(value, z)
    }

    /// The least `c . z` over the program (an LP); `None` when infeasible.
    pub fn least_linear(&self, c: &[f64]) -> Option<f64> {
        let n = self.dim();
        let zero = vec![vec![0.0; n]; n];
        let z = self.polytope.minimize_quadratic(&zero, c, &[])?;
        Some(c.iter().zip(&z).map(|(a, x)| a * x).sum())
    }
}

/// The outcome of `Program::solve_least_squares`.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Solved {
    /// The least value and a point that gives it.
    Optimal(f64, Vec<f64>),
    /// No point satisfies the rows (clarabel's certificate).
    Infeasible,
    /// Clarabel stopped without a verdict: nothing can be concluded.
    Failed,
}

/// A focal centre affine in s: `p(s) = M s + c`, M with one row per world
/// axis.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct AffineMount {
    pub rows: [Vec<f64>; 3],
    pub constant_m: Vec3,
}

impl AffineMount {
    /// The mount's focal centre as an affine map of the `n_params`
    /// parameters; `None` for a circle, which is not affine in s.
    pub fn of(mount: &Mount, n_params: usize) -> Option<Self> {
        let dense = |a: &Affine| {
            let mut row = vec![0.0; n_params];
            for &(i, c) in &a.terms {
                if let Some(x) = row.get_mut(i) {
                    *x += c;
                }
            }
            row
        };
        match mount {
            Mount::Point { coords } => Some(AffineMount {
                rows: std::array::from_fn(|axis| dense(&coords[axis])),
                constant_m: std::array::from_fn(|axis| coords[axis].constant),
            }),
            Mount::Rectangle {
                origin_m,
                u,
                v,
                a,
                b,
            } => {
                let (a_row, b_row) = (dense(a), dense(b));
                Some(AffineMount {
                    rows: std::array::from_fn(|axis| {
                        (0..n_params)
                            .map(|i| u[axis] * a_row[i] + v[axis] * b_row[i])
                            .collect()
                    }),
                    constant_m: add(*origin_m, add(scale(*u, a.constant), scale(*v, b.constant))),
                })
            }
            Mount::Circle { .. } => None,
        }
    }

    /// Whether the focal centre moves with no parameter.
    pub fn is_fixed(&self) -> bool {
        self.rows.iter().all(|row| row.iter().all(|&a| a == 0.0))
    }

    /// p(s) for the first `rows[0].len()` entries of `z`.
    pub fn at(&self, z: &[f64]) -> Vec3 {
        std::array::from_fn(|axis| {
            self.constant_m[axis]
                + self.rows[axis]
                    .iter()
                    .zip(z)
                    .map(|(a, x)| a * x)
                    .sum::<f64>()
        })
    }

    /// Row `axis` of M followed by `extra` zeros, for a program over
    /// `(s, y)`.
    pub fn row_in(&self, axis: usize, dim: usize) -> Vec<f64> {
        let mut row = self.rows[axis].clone();
        row.resize(dim, 0.0);
        row
    }
}

/// The interval of values the affine `value(s)` takes over the placement
/// polytope (two LPs); `None` when the polytope is empty.
pub(super) fn range_over(placements: &Polytope, value: &Affine) -> Option<(f64, f64)> {
    if value.terms.is_empty() {
        return Some((value.constant, value.constant));
    }
    let program = Program::over(placements, 0);
    let mut c = vec![0.0; placements.dim];
    for &(i, a) in &value.terms {
        c[i] += a;
    }
    let low = program.least_linear(&c)?;
    let negated: Vec<f64> = c.iter().map(|a| -a).collect();
    let high = -program.least_linear(&negated)?;
    Some((value.constant + low, value.constant + high.max(low)))
}

/// A feasible s at which `value(s)` is nearest to `target`, for the
/// example of a message: `start` with the one parameter of `value` set to
/// give `target` exactly when that is feasible, else the solution of a QP.
pub(super) fn placement_where(
    placements: &Polytope,
    start: &[f64],
    value: &Affine,
    target: f64,
) -> Option<Vec<f64>> {
    if let [(i, a)] = value.terms.as_slice()
        && *a != 0.0
        && *i < start.len()
    {
        let mut s = start.to_vec();
        s[*i] = (target - value.constant) / a;
        // The relative tolerance of the evaluator's feasibility check.
        if placements.contains(&s, 1e-9) {
            return Some(s);
        }
    }
    let program = Program::over(placements, 0);
    let mut row = vec![0.0; placements.dim];
    for &(i, a) in &value.terms {
        row[i] += a;
    }
    program
        .least_squares(&[row], &[value.constant - target])
        .map(|(_, s)| s)
}
