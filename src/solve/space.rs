//! Stage 5 (solve): the search space. Parameters scaled by their bounds to
//! `x in [0, 1]^n`, equalities (and fixed parameters) eliminated by writing
//! `x = x_ref + Z y` with `Z` an orthonormal basis of their null space, and
//! the inequalities rewritten as unit-normal rows `g . y <= h` in `y`.
//!
//! Because `Z` is orthonormal, lengths in `y` are lengths in scaled units,
//! so one mesh size and one trust radius fit every parameter.

use super::{Problem, SolveError};
use crate::polytope::{Feasibility, Polytope, Row, RowOrigin};

/// Relative tolerance for accepting a start as feasible.
pub(crate) const START_TOLERANCE: f64 = 1e-9;

/// An inequality in reduced coordinates, `normal . y <= rhs`, `|normal| = 1`.
#[derive(Debug, Clone)]
pub(crate) struct ReducedRow {
    pub normal: Vec<f64>,
    pub rhs: f64,
}

/// The map between problem units `s` and reduced scaled coordinates `y`.
#[derive(Debug, Clone)]
pub(crate) struct Space {
    lower: Vec<f64>,
    upper: Vec<f64>,
    width: Vec<f64>,
    x_ref: Vec<f64>,
    /// Columns of `Z` (each of length n), orthonormal.
    basis: Vec<Vec<f64>>,
    pub rows: Vec<ReducedRow>,
}

impl Space {
    /// Builds the space around a feasible reference point `s_ref`.
    pub fn new(problem: &Problem, s_ref: &[f64]) -> Self {
        let n = problem.dim();
        let width: Vec<f64> = (0..n)
            .map(|i| problem.upper[i] - problem.lower[i])
            .collect();
        let x_ref: Vec<f64> = (0..n)
            .map(|i| scaled(s_ref[i], problem.lower[i], width[i]))
            .collect();
        // Rows of the equalities in x (a_i * w_i), and the fixed parameters.
        let mut equality_rows: Vec<Vec<f64>> = problem
            .polytope
            .equalities
            .iter()
            .map(|row| (0..n).map(|i| row.coeffs[i] * width[i]).collect())
            .collect();
        for (i, w) in width.iter().enumerate() {
            if *w <= 0.0 {
                let mut unit = vec![0.0; n];
                unit[i] = 1.0;
                equality_rows.push(unit);
            }
        }
        let range = orthonormalise(&equality_rows, &[]);
        let units: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut unit = vec![0.0; n];
                unit[i] = 1.0;
                unit
            })
            .collect();
        let basis = orthonormalise(&units, &range);
        let mut space = Space {
            lower: problem.lower.clone(),
            upper: problem.upper.clone(),
            width,
            x_ref,
            basis,
            rows: Vec::new(),
        };
        space.rows = space.reduce(&problem.polytope.inequalities);
        space
    }

    /// `g . y <= h` for each row `a . s <= b` that is not constant on the
    /// affine set of the equalities (those are checked at the start).
    fn reduce(&self, inequalities: &[Row]) -> Vec<ReducedRow> {
        let n = self.lower.len();
        let mut out = Vec::new();
        for row in inequalities {
            let in_x: Vec<f64> = (0..n).map(|i| row.coeffs[i] * self.width[i]).collect();
            let offset: f64 = row.rhs - dot(&row.coeffs, &self.lower) - dot(&in_x, &self.x_ref);
            let normal: Vec<f64> = self.basis.iter().map(|z| dot(&in_x, z)).collect();
            let norm = dot(&normal, &normal).sqrt();
            let scale = dot(&in_x, &in_x).sqrt();
            if norm <= 1e-12 * scale.max(1e-300) || norm == 0.0 {
                continue;
            }
            out.push(ReducedRow {
                normal: normal.iter().map(|v| v / norm).collect(),
                rhs: offset / norm,
            });
        }
        out
    }

    /// Dimension of the reduced space.
    pub fn dim(&self) -> usize {
        self.basis.len()
    }

    /// Problem units of the reduced point `y`, clamped into the bounds (the
    /// clamp only removes rounding: `y` is feasible when it is called).
    pub fn to_s(&self, y: &[f64]) -> Vec<f64> {
        let n = self.lower.len();
        let mut x = self.x_ref.clone();
        for (z, yj) in self.basis.iter().zip(y) {
            for i in 0..n {
                x[i] += yj * z[i];
            }
        }
        (0..n)
            .map(|i| (self.lower[i] + self.width[i] * x[i]).clamp(self.lower[i], self.upper[i]))
            .collect()
    }

    /// Reduced coordinates of a point `s` that satisfies the equalities.
    pub fn to_y(&self, s: &[f64]) -> Vec<f64> {
        let n = self.lower.len();
        let dx: Vec<f64> = (0..n)
            .map(|i| scaled(s[i], self.lower[i], self.width[i]) - self.x_ref[i])
            .collect();
        self.basis.iter().map(|z| dot(&dx, z)).collect()
    }

    /// Distance from `y` to each face (negative when outside, by rounding).
    pub fn slack(&self, row: &ReducedRow, y: &[f64]) -> f64 {
        row.rhs - dot(&row.normal, y)
    }

    /// The largest `t >= 0` with `y + t d` feasible (an exact ratio test);
    /// `f64::INFINITY` when no row blocks `d`.
    pub fn max_step(&self, y: &[f64], d: &[f64]) -> f64 {
        let mut t_max = f64::INFINITY;
        for row in &self.rows {
            let rate = dot(&row.normal, d);
            if rate > 1e-14 {
                t_max = t_max.min(self.slack(row, y).max(0.0) / rate);
            }
        }
        t_max
    }

    /// `y + t d` with `t = min(length, max_step)`, or `None` when the
    /// feasible part of the step is shorter than `min_length`.
    pub fn clipped_step(
        &self,
        y: &[f64],
        d: &[f64],
        length: f64,
        min_length: f64,
    ) -> Option<Vec<f64>> {
        let norm = dot(d, d).sqrt();
        if norm == 0.0 || !norm.is_finite() {
            return None;
        }
        let t = (length / norm).min(self.max_step(y, d));
        if t * norm < min_length {
            return None;
        }
        Some(y.iter().zip(d).map(|(a, b)| a + t * b).collect())
    }

    /// `y` moved onto the faces it lies within `tolerance` of (inside),
    /// by the least correction that makes those rows exactly active
    /// (`delta = N (N^T N)^-1 slack`); `y` itself when those faces are
    /// dependent or the moved point would leave another row. Clarabel's
    /// interior point stops about 1e-8 short of the faces it converges to.
    pub fn snap_to_faces(&self, y: &[f64], tolerance: f64) -> Vec<f64> {
        let near: Vec<(usize, f64)> = self
            .rows
            .iter()
            .enumerate()
            .map(|(i, row)| (i, self.slack(row, y)))
            .filter(|(_, slack)| *slack > 0.0 && *slack <= tolerance)
            .collect();
        if near.is_empty() || near.len() > self.dim() {
            return y.to_vec();
        }
        let m = self.dim();
        let k = near.len();
        let normals = nalgebra::DMatrix::from_fn(m, k, |i, j| self.rows[near[j].0].normal[i]);
        let slacks = nalgebra::DVector::from_fn(k, |j, _| near[j].1);
        let Some(inverse) = (normals.transpose() * &normals).try_inverse() else {
            return y.to_vec();
        };
        let delta = &normals * (inverse * slacks);
        let moved: Vec<f64> = (0..m).map(|i| y[i] + delta[i]).collect();
        let inside = self
            .rows
            .iter()
            .all(|row| self.slack(row, &moved) >= -1e-15);
        if inside && delta.iter().all(|v| v.is_finite()) {
            moved
        } else {
            y.to_vec()
        }
    }

    /// The rows within `epsilon` of `y`, ordered by slack then index.
    pub fn nearly_active(&self, y: &[f64], epsilon: f64) -> Vec<usize> {
        let mut active: Vec<(f64, usize)> = self
            .rows
            .iter()
            .enumerate()
            .map(|(i, row)| (self.slack(row, y), i))
            .filter(|(slack, _)| *slack <= epsilon)
            .collect();
        active.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        active.into_iter().map(|(_, i)| i).collect()
    }

    /// The reduced polytope `{ d : g . (y + d) <= h }` in displacements `d`
    /// from `y`, limited to rows that can bind within `radius` (infinity norm).
    pub fn polytope_around(&self, y: &[f64], radius: f64) -> Polytope {
        let m = self.dim();
        let reach = radius * (m as f64).sqrt();
        let inequalities = self
            .rows
            .iter()
            .enumerate()
            .filter(|(_, row)| self.slack(row, y) <= reach)
            .map(|(i, row)| Row {
                coeffs: row.normal.clone(),
                rhs: self.slack(row, y).max(0.0),
                origin: RowOrigin::Constraint(i),
            })
            .collect();
        Polytope {
            dim: m,
            inequalities,
            equalities: Vec::new(),
        }
    }
}

fn scaled(s: f64, lower: f64, width: f64) -> f64 {
    if width > 0.0 {
        (s - lower) / width
    } else {
        0.0
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Gram-Schmidt (twice, for stability) of `vectors` against `against` and
/// each other; vectors whose residual is below 1e-9 of their norm are
/// dropped. Deterministic, and it returns the coordinate axes unchanged when
/// they are already orthogonal to `against`.
pub(crate) fn orthonormalise(vectors: &[Vec<f64>], against: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for v in vectors {
        let norm0 = dot(v, v).sqrt();
        if norm0 == 0.0 {
            continue;
        }
        let mut r = v.clone();
        for _ in 0..2 {
            for q in against.iter().chain(out.iter()) {
                let c = dot(&r, q);
                r.iter_mut().zip(q).for_each(|(a, b)| *a -= c * b);
            }
        }
        let norm = dot(&r, &r).sqrt();
        if norm > 1e-9 * norm0 {
            out.push(r.iter().map(|a| a / norm).collect());
        }
    }
    out
}

/// Checks the problem's shape and the polytope, and returns a feasible start
/// (the given one, or its projection when `project` is set) and warnings.
pub(crate) fn feasible_start(
    problem: &Problem,
    project: bool,
) -> Result<(Vec<f64>, Vec<String>), SolveError> {
    let n = problem.dim();
    let p = &problem.polytope;
    if problem.upper.len() != n || problem.start.len() != n || p.dim != n {
        return Err(SolveError::Malformed(format!(
            "{} lower bounds, {} upper bounds, {} start values and a polytope of dimension {}",
            n,
            problem.upper.len(),
            problem.start.len(),
            p.dim
        )));
    }
    for i in 0..n {
        let (lo, hi, s0) = (problem.lower[i], problem.upper[i], problem.start[i]);
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && s0.is_finite()) {
            return Err(SolveError::Malformed(format!(
                "parameter {}: bounds [{lo}, {hi}] and start {s0} must be finite with lower <= upper",
                name(problem, i)
            )));
        }
    }
    if p.inequalities.iter().chain(&p.equalities).any(|r| {
        r.coeffs.len() != n || r.coeffs.iter().any(|c| !c.is_finite()) || !r.rhs.is_finite()
    }) {
        return Err(SolveError::Malformed(
            "a constraint row has the wrong length or a non-finite coefficient".into(),
        ));
    }
    match p.feasibility() {
        Feasibility::Feasible(_) => {}
        Feasibility::Infeasible { involved } => return Err(SolveError::EmptyPolytope { involved }),
        Feasibility::Unknown(status) => return Err(SolveError::Numerical(status)),
    }
    let clamp = |s: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| s[i].clamp(problem.lower[i], problem.upper[i]))
            .collect()
    };
    let violations = p.violations(&problem.start, START_TOLERANCE);
    if violations.is_empty() {
        return Ok((clamp(&problem.start), Vec::new()));
    }
    if !project {
        return Err(SolveError::InfeasibleStart { violations });
    }
    let scale: Vec<f64> = (0..n)
        .map(|i| (problem.upper[i] - problem.lower[i]).max(1e-12))
        .collect();
    let projected = pull_inside(problem, &problem.start, &scale).ok_or_else(|| {
        SolveError::Numerical("clarabel could not project the start onto the polytope".into())
    })?;
    let moved: Vec<String> = (0..n)
        .filter(|&i| (projected[i] - problem.start[i]).abs() > 1e-12 * scale[i])
        .map(|i| {
            format!(
                "{} {} -> {}",
                name(problem, i),
                shown(problem, i, problem.start[i]),
                shown(problem, i, projected[i])
            )
        })
        .collect();
    let warning = format!(
        "the start violated {} constraint(s) and was projected onto the feasible set: {}",
        violations.len(),
        moved.join(", ")
    );
    Ok((projected, vec![warning]))
}

/// The point of the polytope nearest to `s0` (scaled metric), moved towards
/// the polytope's Chebyshev centre until it satisfies every row within the
/// start tolerance (clarabel's own tolerance is looser).
pub(crate) fn pull_inside(problem: &Problem, s0: &[f64], scale: &[f64]) -> Option<Vec<f64>> {
    let n = problem.dim();
    let p = &problem.polytope;
    let clamp = |s: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| s[i].clamp(problem.lower[i], problem.upper[i]))
            .collect()
    };
    let mut projected = clamp(&p.project(s0, scale)?);
    // Clarabel stops about 1e-8 short of a face: snap coordinates that
    // close to a bound onto it, when the point stays feasible.
    let snapped: Vec<f64> = (0..n)
        .map(|i| {
            let (lo, hi, v) = (problem.lower[i], problem.upper[i], projected[i]);
            let near = 1e-7 * (hi - lo).max(1e-12);
            if (v - lo).abs() <= near {
                lo
            } else if (hi - v).abs() <= near {
                hi
            } else {
                v
            }
        })
        .collect();
    if p.contains(&snapped, START_TOLERANCE) {
        projected = snapped;
    }
    if p.contains(&projected, START_TOLERANCE) {
        return Some(projected);
    }
    let centre = chebyshev_centre(problem, scale)?;
    for k in 1..=12 {
        let theta = 10f64.powi(k - 12);
        let s: Vec<f64> = (0..n)
            .map(|i| projected[i] + theta * (centre[i] - projected[i]))
            .collect();
        let s = clamp(&s);
        if p.contains(&s, START_TOLERANCE) {
            return Some(s);
        }
    }
    None
}

/// The centre of the largest ball (scaled metric) inside the inequalities,
/// on the equalities: an LP in `(s, t)`, maximise `t`.
fn chebyshev_centre(problem: &Problem, scale: &[f64]) -> Option<Vec<f64>> {
    let n = problem.dim();
    let p = &problem.polytope;
    let widen = |row: &Row, with_t: bool| -> Row {
        let mut coeffs = row.coeffs.clone();
        let norm = (0..n)
            .map(|i| (row.coeffs[i] * scale[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        coeffs.push(if with_t { norm } else { 0.0 });
        Row {
            coeffs,
            rhs: row.rhs,
            origin: row.origin,
        }
    };
    let mut inequalities: Vec<Row> = p.inequalities.iter().map(|r| widen(r, true)).collect();
    let mut cap = vec![0.0; n + 1];
    cap[n] = 1.0;
    inequalities.push(Row {
        coeffs: cap,
        rhs: 1.0,
        origin: RowOrigin::Constraint(usize::MAX),
    });
    let lifted = Polytope {
        dim: n + 1,
        inequalities,
        equalities: p.equalities.iter().map(|r| widen(r, false)).collect(),
    };
    let zero = vec![vec![0.0; n + 1]; n + 1];
    let mut g = vec![0.0; n + 1];
    g[n] = -1.0;
    let mut x = lifted.minimize_quadratic(&zero, &g, &[])?;
    x.truncate(n);
    Some(x)
}

/// A value of parameter i for a message, in its display unit when the
/// problem gives one (`135 cm`), to 4 decimals.
fn shown(problem: &Problem, i: usize, value: f64) -> String {
    match problem.display_units.get(i) {
        Some((unit, factor)) => {
            let v = value * factor;
            let text = format!("{v:.4}");
            let text = text.trim_end_matches('0').trim_end_matches('.');
            if unit.is_empty() {
                text.to_string()
            } else {
                format!("{text} {unit}")
            }
        }
        None => format!("{value}"),
    }
}

fn name(problem: &Problem, i: usize) -> String {
    problem
        .names
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("s{i}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_unit_rows() {
        let problem = Problem::in_box(
            vec![-2.0, 0.0],
            vec![2.0, 10.0],
            vec![0.0, 5.0],
            &[(vec![1.0, 1.0], 6.0)],
        );
        let space = Space::new(&problem, &problem.start);
        assert_eq!(space.dim(), 2);
        let y = space.to_y(&[1.0, 2.0]);
        let s = space.to_s(&y);
        assert!(
            (s[0] - 1.0).abs() < 1e-14 && (s[1] - 2.0).abs() < 1e-14,
            "{s:?}"
        );
        for row in &space.rows {
            assert!((dot(&row.normal, &row.normal) - 1.0).abs() < 1e-12);
        }
        // A step towards s0 + s1 = 6 from the start stops on it.
        let d = vec![1.0, 1.0];
        let y0 = space.to_y(&problem.start);
        let t = space.max_step(&y0, &d);
        let s = space.to_s(
            &y0.iter()
                .zip(&d)
                .map(|(a, b)| a + t * b)
                .collect::<Vec<_>>(),
        );
        assert!((s[0] + s[1] - 6.0).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn snapping_lands_on_both_faces_of_a_corner() {
        let problem = Problem::in_box(vec![0.0; 2], vec![1.0; 2], vec![0.5, 0.5], &[]);
        let space = Space::new(&problem, &problem.start);
        let y = space.to_y(&[1.0 - 1e-9, 1e-9]);
        let s = space.to_s(&space.snap_to_faces(&y, 1e-7));
        assert_eq!(s, vec![1.0, 0.0]);
        // Farther than the tolerance: unchanged.
        let y = space.to_y(&[1.0 - 1e-3, 0.5]);
        assert_eq!(space.snap_to_faces(&y, 1e-7), y);
    }

    #[test]
    fn equalities_and_fixed_parameters_leave_their_null_space() {
        let mut problem =
            Problem::in_box(vec![0.0; 3], vec![1.0, 1.0, 0.0], vec![0.5, 0.5, 0.0], &[]);
        problem.polytope.equalities.push(Row {
            coeffs: vec![1.0, -1.0, 0.0],
            rhs: 0.0,
            origin: RowOrigin::Constraint(9),
        });
        let space = Space::new(&problem, &problem.start);
        assert_eq!(space.dim(), 1);
        let s = space.to_s(&[0.3]);
        assert!((s[0] - s[1]).abs() < 1e-14 && s[2] == 0.0, "{s:?}");
    }

    #[test]
    fn infeasible_start_is_refused_or_projected() {
        let problem = Problem::in_box(
            vec![0.0; 2],
            vec![1.0; 2],
            vec![0.9, 0.9],
            &[(vec![1.0, 1.0], 1.0)],
        );
        match feasible_start(&problem, false) {
            Err(SolveError::InfeasibleStart { violations }) => {
                assert_eq!(violations.len(), 1);
                assert_eq!(violations[0].origin, RowOrigin::Constraint(0));
            }
            other => panic!("expected an infeasible start, got {other:?}"),
        }
        let (s, warnings) = feasible_start(&problem, true).unwrap();
        assert_eq!(warnings.len(), 1);
        assert!(problem.polytope.contains(&s, START_TOLERANCE));
        assert!(
            (s[0] - 0.5).abs() < 1e-5 && (s[1] - 0.5).abs() < 1e-5,
            "{s:?}"
        );
    }
}
