//! Stage 5 (solve): multimodal analytic problems with linear constraints,
//! for the tests and the benchmark of the global phase
//! (`benches/solver.rs`): does the search end in the best basin?
//!
//! - `Wells`: `1 - sum_k a_k exp(-|s - c_k|^2 / (2 r_k^2))`, Gaussian
//!   wells of different depths placed deterministically in the box, the
//!   deepest one far from the start; the coupling row `sum(s) <= b` cuts
//!   one well out of the polytope.
//! - `Rastrigin`: `10 n + sum (z_i^2 - 10 cos(2 pi z_i))`, `z = s - shift`,
//!   shifted so that the best basin is not at the centre, with `sum(s) <= b`
//!   active near it: a regular lattice of local minima.

use super::Problem;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landscape {
    Wells,
    Rastrigin,
}

impl Landscape {
    pub const ALL: [Landscape; 2] = [Landscape::Wells, Landscape::Rastrigin];

    pub fn name(self) -> &'static str {
        match self {
            Landscape::Wells => "wells",
            Landscape::Rastrigin => "rastrigin",
        }
    }
}

#[derive(Debug, Clone)]
pub struct Multimodal {
    pub landscape: Landscape,
    pub n: usize,
    pub problem: Problem,
    /// Wells: centres, depths and radii; the best one first.
    wells: Vec<(Vec<f64>, f64, f64)>,
    shift: Vec<f64>,
}

/// A fixed pseudo-random sequence in [0, 1) (the problems must not change).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

impl Multimodal {
    pub fn new(landscape: Landscape, n: usize) -> Self {
        match landscape {
            Landscape::Wells => {
                // Box [0, 10]^n, start near the origin corner, the deepest
                // well near the far corner, 3n more scattered in between.
                let mut rng = Lcg(0x5eed + n as u64);
                let mut wells = vec![(vec![7.5; n], 1.0, 1.2)];
                for k in 0..3 * n {
                    let centre: Vec<f64> = (0..n).map(|_| 0.5 + 9.0 * rng.next()).collect();
                    let depth = 0.45 + 0.4 * (k as f64 / (3 * n) as f64);
                    let radius = 0.9 + 0.6 * rng.next();
                    wells.push((centre, depth, radius));
                }
                // One more well, deeper than the best, beyond sum(s) <= b.
                wells.push((vec![9.6; n], 1.5, 0.8));
                let rhs = 8.6 * n as f64;
                let problem = Problem::in_box(
                    vec![0.0; n],
                    vec![10.0; n],
                    vec![1.0; n],
                    &[(vec![1.0; n], rhs)],
                );
                Multimodal {
                    landscape,
                    n,
                    problem,
                    wells,
                    shift: Vec::new(),
                }
            }
            Landscape::Rastrigin => {
                let shift: Vec<f64> = (0..n).map(|i| 1.3 + 0.2 * i as f64).collect();
                // The optimum z = 0 lies inside sum(s) <= b only when the
                // row passes beyond it: put it at the shift's sum plus a half.
                let rhs = shift.iter().sum::<f64>() + 0.5;
                let problem = Problem::in_box(
                    vec![-5.12; n],
                    vec![5.12; n],
                    vec![-3.0; n],
                    &[(vec![1.0; n], rhs)],
                );
                Multimodal {
                    landscape,
                    n,
                    problem,
                    wells: Vec::new(),
                    shift,
                }
            }
        }
    }

    pub fn value(&self, s: &[f64]) -> f64 {
        match self.landscape {
            Landscape::Wells => {
                1.0 - self
                    .wells
                    .iter()
                    .map(|(c, a, r)| {
                        let d2: f64 = s.iter().zip(c).map(|(x, y)| (x - y) * (x - y)).sum();
                        a * (-d2 / (2.0 * r * r)).exp()
                    })
                    .sum::<f64>()
            }
            Landscape::Rastrigin => {
                10.0 * self.n as f64
                    + s.iter()
                        .zip(&self.shift)
                        .map(|(x, c)| {
                            let z = x - c;
                            z * z - 10.0 * (2.0 * std::f64::consts::PI * z).cos()
                        })
                        .sum::<f64>()
            }
        }
    }

    /// Whether `s` lies in the best basin: within a well radius of the
    /// deepest feasible well, or within 0.5 of Rastrigin's optimum in every
    /// coordinate.
    pub fn in_best_basin(&self, s: &[f64]) -> bool {
        match self.landscape {
            Landscape::Wells => {
                let (c, _, r) = &self.wells[0];
                let d2: f64 = s.iter().zip(c).map(|(x, y)| (x - y) * (x - y)).sum();
                d2.sqrt() < *r
            }
            Landscape::Rastrigin => s.iter().zip(&self.shift).all(|(x, c)| (x - c).abs() < 0.5),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_basin_is_the_lowest_feasible_one() {
        for landscape in Landscape::ALL {
            for n in [2, 4, 6] {
                let m = Multimodal::new(landscape, n);
                let best = match landscape {
                    Landscape::Wells => m.wells[0].0.clone(),
                    Landscape::Rastrigin => m.shift.clone(),
                };
                assert!(m.problem.polytope.contains(&best, 0.0));
                assert!(m.in_best_basin(&best));
                assert!(!m.in_best_basin(&m.problem.start));
                // Lower than the start, and than 2,000 scattered points
                // outside the basin.
                let mut rng = Lcg(9);
                let v = m.value(&best);
                assert!(v < m.value(&m.problem.start));
                for _ in 0..2000 {
                    let s: Vec<f64> = (0..n)
                        .map(|i| {
                            let (lo, hi) = (m.problem.lower[i], m.problem.upper[i]);
                            lo + rng.next() * (hi - lo)
                        })
                        .collect();
                    if m.problem.polytope.contains(&s, 0.0) && !m.in_best_basin(&s) {
                        assert!(m.value(&s) > v, "{landscape:?} {n} {s:?}");
                    }
                }
            }
        }
    }
}
