//! Stage 5 (solve): the quadratic model of the search step. A model
//! `q(d) = c + g . d + 0.5 d' H d` of the objective around the incumbent is
//! fitted to cached evaluations nearby, then minimised with clarabel over the
//! polytope intersected with a trust box.
//!
//! With `p` points in `m` dimensions:
//! - `p >= (m + 1)(m + 2) / 2`: least squares over the full quadratic basis;
//! - `m + 1 <= p` below that: the minimum-Frobenius-norm interpolant
//!   (Conn, Scheinberg and Vicente, ch. 5; Powell's NEWUOA form
//!   `H = sum_k lambda_k d_k d_k'` with `sum lambda = 0`, `sum lambda d = 0`),
//!   so that `2m + 1` points of a compass poll already give the gradient and
//!   the diagonal curvature;
//! - fewer: no model.
//!
//! Both linear systems are solved through an SVD with a relative cut-off, so
//! that badly poised point sets give a least-norm answer instead of noise.

use super::space::dot;
use crate::polytope::Polytope;
#[cfg(test)]
use crate::polytope::{Row, RowOrigin};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// A quadratic in displacements `d` from its centre.
#[derive(Debug, Clone)]
pub(crate) struct Quadratic {
    pub constant: f64,
    pub gradient: Vec<f64>,
    /// Symmetric, row-major.
    pub hessian: Vec<Vec<f64>>,
}

impl Quadratic {
    #[cfg(test)]
    pub fn value(&self, d: &[f64]) -> f64 {
        let hd: Vec<f64> = self.hessian.iter().map(|row| dot(row, d)).collect();
        self.constant + dot(&self.gradient, d) + 0.5 * dot(d, &hd)
    }
}

/// Number of coefficients of a full quadratic in `m` variables.
pub(crate) fn full_size(m: usize) -> usize {
    (m + 1) * (m + 2) / 2
}

/// Fits a model to `(displacement, value)` pairs; `None` with too few points.
/// Below a full quadratic's worth of points, the Hessian is the one nearest
/// to `prior` (Frobenius norm) among the interpolants, when a prior is given.
pub(crate) fn fit(
    displacements: &[Vec<f64>],
    values: &[f64],
    prior: Option<&[Vec<f64>]>,
) -> Option<Quadratic> {
    let p = displacements.len();
    let m = displacements.first()?.len();
    if p < m + 1 {
        return None;
    }
    // Scale displacements to the unit ball for conditioning.
    let radius = displacements
        .iter()
        .map(|d| dot(d, d).sqrt())
        .fold(0.0, f64::max);
    if radius == 0.0 || !radius.is_finite() {
        return None;
    }
    let scaled: Vec<Vec<f64>> = displacements
        .iter()
        .map(|d| d.iter().map(|v| v / radius).collect())
        .collect();
    let full = p >= full_size(m);
    let prior = prior.filter(|h| !full && h.len() == m);
    // With a prior, fit the residual f - 0.5 d' H_prior d and add H_prior back.
    let residual: Vec<f64> = match prior {
        Some(h) => displacements
            .iter()
            .zip(values)
            .map(|(d, f)| {
                let hd: Vec<f64> = h.iter().map(|row| dot(row, d)).collect();
                f - 0.5 * dot(d, &hd)
            })
            .collect(),
        None => values.to_vec(),
    };
    let model = if full {
        regression(&scaled, &residual)
    } else {
        minimum_frobenius(&scaled, &residual)
    }?;
    // Back to unscaled displacements.
    let gradient = model.gradient.iter().map(|g| g / radius).collect();
    let hessian = (0..m)
        .map(|i| {
            (0..m)
                .map(|j| model.hessian[i][j] / (radius * radius) + prior.map_or(0.0, |h| h[i][j]))
                .collect()
        })
        .collect();
    let quadratic = Quadratic {
        constant: model.constant,
        gradient,
        hessian,
    };
    let finite = quadratic.constant.is_finite()
        && quadratic.gradient.iter().all(|g: &f64| g.is_finite())
        && quadratic
            .hessian
            .iter()
            .flatten()
            .all(|h: &f64| h.is_finite());
    finite.then_some(quadratic)
}

#[allow(clippy::needless_range_loop)] // index arithmetic over the quadratic basis
fn regression(points: &[Vec<f64>], values: &[f64]) -> Option<Quadratic> {
    let m = points[0].len();
    let columns = full_size(m);
    let basis = |d: &[f64]| -> Vec<f64> {
        let mut row = Vec::with_capacity(columns);
        row.push(1.0);
        row.extend_from_slice(d);
        for i in 0..m {
            row.push(0.5 * d[i] * d[i]);
            for j in i + 1..m {
                row.push(d[i] * d[j]);
            }
        }
        row
    };
    let rows: Vec<Vec<f64>> = points.iter().map(|d| basis(d)).collect();
    let a = DMatrix::from_fn(points.len(), columns, |i, j| rows[i][j]);
    let b = DVector::from_column_slice(values);
    let coefficients = solve_least_norm(a, b)?;
    let mut hessian = vec![vec![0.0; m]; m];
    let mut k = 1 + m;
    for i in 0..m {
        hessian[i][i] = coefficients[k];
        k += 1;
        for j in i + 1..m {
            hessian[i][j] = coefficients[k];
            hessian[j][i] = coefficients[k];
            k += 1;
        }
    }
    Some(Quadratic {
        constant: coefficients[0],
        gradient: coefficients.as_slice()[1..=m].to_vec(),
        hessian,
    })
}

#[allow(clippy::needless_range_loop)] // the KKT system reads best with indices
fn minimum_frobenius(points: &[Vec<f64>], values: &[f64]) -> Option<Quadratic> {
    let p = points.len();
    let m = points[0].len();
    let size = p + m + 1;
    let mut kkt = DMatrix::zeros(size, size);
    for i in 0..p {
        for j in 0..p {
            kkt[(i, j)] = 0.5 * dot(&points[i], &points[j]).powi(2);
        }
        kkt[(i, p)] = 1.0;
        kkt[(p, i)] = 1.0;
        for k in 0..m {
            kkt[(i, p + 1 + k)] = points[i][k];
            kkt[(p + 1 + k, i)] = points[i][k];
        }
    }
    let mut rhs = DVector::zeros(size);
    for i in 0..p {
        rhs[i] = values[i];
    }
    let solution = solve_least_norm(kkt, rhs)?;
    let mut hessian = vec![vec![0.0; m]; m];
    for (k, d) in points.iter().enumerate() {
        let lambda = solution[k];
        for i in 0..m {
            for j in 0..m {
                hessian[i][j] += lambda * d[i] * d[j];
            }
        }
    }
    let gradient = (0..m).map(|k| solution[p + 1 + k]).collect();
    Some(Quadratic {
        constant: solution[p],
        gradient,
        hessian,
    })
}

fn solve_least_norm(a: DMatrix<f64>, b: DVector<f64>) -> Option<DVector<f64>> {
    let svd = a.svd(true, true);
    let largest = svd.singular_values.iter().cloned().fold(0.0, f64::max);
    if largest == 0.0 || !largest.is_finite() {
        return None;
    }
    svd.solve(&b, 1e-10 * largest).ok()
}

/// Minimises the convexified model over `polytope` (in displacements from
/// the incumbent) intersected with the trust ball `|d| <= radius` (a
/// second-order cone for clarabel). A ball rather than a box: a box's
/// corners lie `sqrt(m)` radii away, and on the benchmark the box let linear
/// models overshoot (quadratic, n = 12: 84 evaluations to the target with a
/// box, 69 with the ball, same code otherwise). Negative curvature is set to
/// zero: the step then runs to the boundary along it.
/// Returns the step and the reduction the convexified model predicts.
pub(crate) fn minimise(
    model: &Quadratic,
    polytope: &Polytope,
    radius: f64,
) -> Option<(Vec<f64>, f64)> {
    let m = model.gradient.len();
    let h = DMatrix::from_fn(m, m, |i, j| {
        0.5 * (model.hessian[i][j] + model.hessian[j][i])
    });
    let eigen = SymmetricEigen::new(h);
    let largest = eigen.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let floor = 1e-12 * largest.max(1e-300);
    let clipped = eigen.eigenvalues.map(|l| l.max(floor));
    let convex =
        &eigen.eigenvectors * DMatrix::from_diagonal(&clipped) * eigen.eigenvectors.transpose();
    let hessian: Vec<Vec<f64>> = (0..m)
        .map(|i| (0..m).map(|j| convex[(i, j)]).collect())
        .collect();
    let centre = vec![0.0; m];
    let step = polytope.minimize_quadratic_in_ball(&hessian, &model.gradient, &centre, radius)?;
    if step.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let hd: Vec<f64> = hessian.iter().map(|row| dot(row, &step)).collect();
    let predicted = -(dot(&model.gradient, &step) + 0.5 * dot(&step, &hd));
    Some((step, predicted))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quadratic_values(points: &[Vec<f64>], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
        points.iter().map(|d| f(d)).collect()
    }

    /// A compass stencil of 2m + 1 points recovers the gradient and the
    /// diagonal curvature of any quadratic exactly (compared with a loop
    /// over the definition).
    #[test]
    fn compass_stencil_gives_gradient_and_diagonal() {
        let m = 3;
        let h = 0.1;
        let mut points = vec![vec![0.0; m]];
        for i in 0..m {
            for sign in [1.0, -1.0] {
                let mut d = vec![0.0; m];
                d[i] = sign * h;
                points.push(d);
            }
        }
        let f = |d: &[f64]| {
            2.0 + 1.0 * d[0] - 3.0 * d[1]
                + 0.5 * d[2]
                + 2.0 * d[0] * d[0]
                + 0.5 * d[1] * d[1]
                + d[0] * d[2]
        };
        let model = fit(&points, &quadratic_values(&points, f), None).unwrap();
        for (k, expected) in [1.0, -3.0, 0.5].iter().enumerate() {
            assert!(
                (model.gradient[k] - expected).abs() < 1e-9,
                "{:?}",
                model.gradient
            );
        }
        assert!(
            (model.hessian[0][0] - 4.0).abs() < 1e-8 && (model.hessian[1][1] - 1.0).abs() < 1e-8
        );
        for p in &points {
            assert!((model.value(p) - f(p)).abs() < 1e-10);
        }
    }

    #[test]
    fn enough_points_reproduce_a_full_quadratic() {
        let m = 2;
        let mut points = Vec::new();
        for i in 0..4 {
            for j in 0..3 {
                points.push(vec![
                    0.3 * i as f64 - 0.4,
                    0.25 * j as f64 - 0.2 + 0.01 * i as f64,
                ]);
            }
        }
        assert!(points.len() >= full_size(m));
        let f = |d: &[f64]| {
            1.0 - d[0] + 2.0 * d[1] + 1.5 * d[0] * d[0] + 0.7 * d[0] * d[1] + 0.4 * d[1] * d[1]
        };
        let model = fit(&points, &quadratic_values(&points, f), None).unwrap();
        assert!(
            (model.hessian[0][1] - 0.7).abs() < 1e-8 && (model.hessian[1][1] - 0.8).abs() < 1e-8
        );
        assert!((model.gradient[1] - 2.0).abs() < 1e-9);
    }

    #[test]
    fn too_few_points_give_no_model() {
        assert!(fit(&[vec![0.0, 0.0], vec![1.0, 0.0]], &[0.0, 1.0], None).is_none());
    }

    #[test]
    fn minimiser_respects_ball_and_rows() {
        // q(d) = |d - (2, 2)|^2 over d0 + d1 <= 1, |d| <= 0.8: the row binds.
        let model = Quadratic {
            constant: 8.0,
            gradient: vec![-4.0, -4.0],
            hessian: vec![vec![2.0, 0.0], vec![0.0, 2.0]],
        };
        let polytope = Polytope {
            dim: 2,
            inequalities: vec![Row {
                coeffs: vec![1.0, 1.0],
                rhs: 1.0,
                origin: RowOrigin::Constraint(0),
            }],
            equalities: Vec::new(),
        };
        let (step, predicted) = minimise(&model, &polytope, 0.8).unwrap();
        assert!(
            (step[0] - 0.5).abs() < 1e-6 && (step[1] - 0.5).abs() < 1e-6,
            "{step:?}"
        );
        assert!((predicted - (model.value(&[0.0, 0.0]) - model.value(&step))).abs() < 1e-6);
        // With radius 0.5 the ball binds instead: the step is (0.5, 0.5) / sqrt(2).
        let (step, _) = minimise(&model, &polytope, 0.5).unwrap();
        let expected = 0.5 / 2f64.sqrt();
        assert!(
            (step[0] - expected).abs() < 1e-6 && (step[1] - expected).abs() < 1e-6,
            "{step:?}"
        );
    }
}
