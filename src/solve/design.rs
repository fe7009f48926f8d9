//! Stage 5 (solve): space-filling feasible points, for the extra starts and
//! the global phase. The points are an Owen-scrambled Sobol sequence in the
//! box of bounds (`sobol_burley`, seeded), kept in sequence order when they
//! satisfy every row, and, when too few of them do (a polytope that fills
//! little of its box, or one with equalities, which no random point meets),
//! completed by projecting the rejected ones onto the polytope.
//!
//! Every coordinate of every point is its own draw: no two points share
//! coordinates, unlike consecutive draws of one stream shifted by a place.
//! The points depend on the seed and the problem only, never on timing or
//! threads.

use super::Problem;
use super::space::{START_TOLERANCE, pull_inside};

/// Sobol points drawn per point wanted before the rejected ones are
/// projected instead (a polytope filling 1/64 of its box still gets its
/// points by rejection, which keeps them spread through its interior).
const DRAWS_PER_POINT: usize = 64;
/// The sequence's length in `sobol_burley`.
const SEQUENCE_LENGTH: usize = 1 << 16;
/// Dimensions per seed in `sobol_burley`; higher ones take another seed.
const DIMENSIONS_PER_SEED: usize = 256;

/// Coordinate `dimension` of point `index` of the scrambled sequence for
/// `seed`, in [0, 1).
fn coordinate(index: usize, dimension: usize, seed: u64) -> f64 {
    let block = (dimension / DIMENSIONS_PER_SEED) as u64;
    let mixed = splitmix(seed ^ block.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    sobol_burley::sample(
        index as u32,
        (dimension % DIMENSIONS_PER_SEED) as u32,
        (mixed ^ (mixed >> 32)) as u32,
    ) as f64
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Point `index` of the sequence, in the box of bounds.
fn box_point(problem: &Problem, index: usize, seed: u64) -> Vec<f64> {
    (0..problem.dim())
        .map(|i| {
            let (lo, hi) = (problem.lower[i], problem.upper[i]);
            lo + coordinate(index, i, seed) * (hi - lo)
        })
        .collect()
}

/// `count` feasible points (problem units) for `seed`: the feasible points
/// of the sequence in order, then projections of rejected ones. Fewer only
/// when clarabel cannot project (then the caller has fewer starts).
pub(crate) fn feasible_points(problem: &Problem, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut accepted: Vec<Vec<f64>> = Vec::with_capacity(count);
    let mut rejected: Vec<Vec<f64>> = Vec::new();
    let draws = count.saturating_mul(DRAWS_PER_POINT).min(SEQUENCE_LENGTH);
    for index in 0..draws {
        if accepted.len() == count {
            break;
        }
        let s = box_point(problem, index, seed);
        if problem.polytope.contains(&s, START_TOLERANCE) {
            accepted.push(s);
        } else if rejected.len() < count {
            rejected.push(s);
        }
    }
    if accepted.len() < count {
        let scale: Vec<f64> = (0..problem.dim())
            .map(|i| (problem.upper[i] - problem.lower[i]).max(1e-12))
            .collect();
        for s in rejected {
            if accepted.len() == count {
                break;
            }
            if let Some(inside) = pull_inside(problem, &s, &scale) {
                accepted.push(inside);
            }
        }
    }
    accepted
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_with_a_cut() -> Problem {
        // x + y <= 1 cuts the unit square in half.
        Problem::in_box(
            vec![0.0, 0.0],
            vec![1.0, 1.0],
            vec![0.1, 0.1],
            &[(vec![1.0, 1.0], 1.0)],
        )
    }

    #[test]
    fn points_are_feasible_distinct_and_spread() {
        let problem = square_with_a_cut();
        let points = feasible_points(&problem, 32, 7);
        assert_eq!(points.len(), 32);
        for p in &points {
            assert!(problem.polytope.contains(p, START_TOLERANCE), "{p:?}");
        }
        // No coordinate repeats (the defect of shifted streams).
        let mut xs: Vec<f64> = points.iter().flat_map(|p| p.iter().copied()).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        assert_eq!(xs.len(), 64);
        // Spread: every quarter of the triangle's x range has points.
        for q in 0..4 {
            let (lo, hi) = (q as f64 * 0.25, (q + 1) as f64 * 0.25);
            assert!(points.iter().any(|p| p[0] >= lo && p[0] < hi), "{q}");
        }
    }

    #[test]
    fn the_seed_decides_the_points_and_nothing_else() {
        let problem = square_with_a_cut();
        assert_eq!(
            feasible_points(&problem, 8, 3),
            feasible_points(&problem, 8, 3)
        );
        assert_ne!(
            feasible_points(&problem, 8, 3),
            feasible_points(&problem, 8, 4)
        );
        // A longer design begins with the shorter one.
        assert_eq!(
            feasible_points(&problem, 8, 3)[..],
            feasible_points(&problem, 16, 3)[..8]
        );
    }

    #[test]
    fn a_thin_polytope_gets_projected_points() {
        // x + y = 1 (within 1e-6): no box point meets it.
        let problem = Problem::in_box(
            vec![0.0, 0.0],
            vec![1.0, 1.0],
            vec![0.5, 0.5],
            &[(vec![1.0, 1.0], 1.0), (vec![-1.0, -1.0], -1.0 + 1e-6)],
        );
        let points = feasible_points(&problem, 5, 0);
        assert_eq!(points.len(), 5);
        for p in &points {
            assert!(problem.polytope.contains(p, START_TOLERANCE), "{p:?}");
        }
    }

    #[test]
    fn many_dimensions_draw_from_more_seeds() {
        let a = coordinate(3, 5, 11);
        let b = coordinate(3, 5 + DIMENSIONS_PER_SEED, 11);
        assert_ne!(a, b);
        assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
    }
}
