//! Stage 4, per ray: slice priors [8], [11] and the gray-area and
//! variable-dark-area recurrences along one pixel's slices, depth [15]-[18]
//! and presence [12]-[14] (docs/model.md section 5).
//!
//! Everything here works in the linear domain on the complements
//! `q = 1 - P`: a slice's `1 - P_O(S)` is the plain product of its cells'
//! `1 - P_O(C)`. A wall cell has `1 - P_O = 0` exactly, so the product is
//! exactly 0 and `P_O(S) = 1` exactly: the "exact count of factors equal to
//! one" is the IEEE zero itself, without a logarithm (which would cost one
//! `exp` per slice and quantity, the dominant cost on a 640 x 480 image) and
//! without a division. The presence products over `k != j` are the product
//! of a prefix and a suffix product, so no factor is ever divided out.

/// The slice priors of one slice from its cells' complements: returns
/// `(1 - P_O(S), 1 - P_R(S))`. `complements[c] = [1 - P_O(c), 1 - P_R(c)]`.
#[inline]
pub fn slice_complements(complements: &[[f64; 2]], cells: &[u32]) -> [f64; 2] {
    let mut clear_of_obstacle = 1.0;
    let mut clear_of_robot = 1.0;
    for &cell in cells {
        let q = complements[cell as usize];
        clear_of_obstacle *= q[0];
        clear_of_robot *= q[1];
    }
    [clear_of_obstacle, clear_of_robot]
}

/// Below this optical depth `transmittance` uses the Taylor polynomial of
/// degree 5 (first omitted term below 1e-17), below `TAYLOR_LIMIT` the one
/// of degree 9 (below 1e-18), and beyond it the library's `exp`.
pub(crate) const SHORT_LIMIT: f64 = 1.0 / 256.0;
const TAYLOR_LIMIT: f64 = 1.0 / 16.0;

/// The transmittance `exp(-x)` of a stretch of optical depth `x >= 0` (the
/// consistent model's per-entry complement `1 - P`): exactly 1 for `x = 0`
/// (and for a NaN from a zero chord through a wall, which crosses
/// nothing), exactly 0 for `x = inf` (a static obstacle), and within an
/// ulp or two of `exp(-x)` elsewhere.
///
/// Almost every entry of a real scene has a tiny optical depth (a person's
/// attenuation is a few hundredths per metre, a chord a few centimetres),
/// and there a Taylor polynomial is several times cheaper than the
/// library's `exp`: the evaluation computes two of these per entry, tens
/// of millions per pose. The polynomials are evaluated in Estrin's form,
/// whose short dependency chains keep the hot loop from waiting on them.
#[inline(always)]
pub fn transmittance(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        1.0
    } else if x < SHORT_LIMIT {
        taylor5(-x)
    } else if x < TAYLOR_LIMIT {
        taylor9(-x)
    } else {
        (-x).exp()
    }
}

/// `transmittance(x)` for `0 <= x < SHORT_LIMIT`: the same operations, so
/// the same bits (for code that evaluates several at once).
#[inline(always)]
pub(crate) fn short_transmittance(x: f64) -> f64 {
    taylor5(0.0 - x)
}

/// `exp(y)`, degree 5, Estrin: `(1 + y) + y^2 ((1/2 + y/6) + y^2 (1/24 + y/120))`.
#[inline(always)]
fn taylor5(y: f64) -> f64 {
    let y2 = y * y;
    (1.0 + y) + y2 * ((C[2] + C[3] * y) + y2 * (C[4] + C[5] * y))
}

/// `exp(y)`, degree 9, Estrin.
#[inline(always)]
fn taylor9(y: f64) -> f64 {
    let y2 = y * y;
    let y4 = y2 * y2;
    let low = (1.0 + y) + y2 * (C[2] + C[3] * y);
    let high = (C[4] + C[5] * y) + y2 * (C[6] + C[7] * y);
    let top = C[8] + C[9] * y;
    low + y4 * (high + y4 * top)
}

/// The Taylor coefficients of `exp`, `1 / k!`.
const C: [f64; 10] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
];

/// `[transmittance(x[0]), transmittance(x[1])]`, the obstacle and robot
/// channels of one entry at once: when both are below the short limit
/// (nearly always; the test is one vector comparison, false for a NaN)
/// their polynomials are evaluated in the two lanes of one SSE2 vector, with
/// the same operations in the same order as `taylor5`, so the bits are the
/// scalar function's. The optical depths are never negative (chords are
/// positive, attenuations not negative).
#[inline(always)]
pub fn transmittance_pair(x: [f64; 2]) -> [f64; 2] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86_64 baseline; the loads and stores
        // are of two f64s in local arrays.
        unsafe {
            let depth = _mm_loadu_pd(x.as_ptr());
            if _mm_movemask_pd(_mm_cmplt_pd(depth, _mm_set1_pd(SHORT_LIMIT))) == 0b11 {
                let c = |k: usize| _mm_set1_pd(C[k]);
                let y = _mm_sub_pd(_mm_setzero_pd(), depth);
                let y2 = _mm_mul_pd(y, y);
                let inner = _mm_add_pd(
                    _mm_add_pd(c(2), _mm_mul_pd(c(3), y)),
                    _mm_mul_pd(y2, _mm_add_pd(c(4), _mm_mul_pd(c(5), y))),
                );
                let p = _mm_add_pd(_mm_add_pd(c(0), y), _mm_mul_pd(y2, inner));
                let mut out = [0.0; 2];
                _mm_storeu_pd(out.as_mut_ptr(), p);
                return out;
            }
        }
    }
    [transmittance(x[0]), transmittance(x[1])]
}

/// Streaming state of the depth recurrences [15]-[18] along one ray. Feed
/// the slices nearest first with `next`; each call returns the slice's
/// `(P_GA, P_VDA)`, which depend only on the slices before it.
#[derive(Debug, Clone, Copy)]
pub struct DepthRay {
    /// prod_{k<j} (1 - r_k)
    no_robot_before: f64,
    /// prod_{k<j} (1 - o_k)
    no_obstacle_before: f64,
    /// prod_{k<j} (1 - P_ONR(S_k))
    no_onr_before: f64,
    /// prod_{k<j} (1 - P_RNO(S_k))
    no_rno_before: f64,
}

impl Default for DepthRay {
    fn default() -> Self {
        DepthRay {
            no_robot_before: 1.0,
            no_obstacle_before: 1.0,
            no_onr_before: 1.0,
            no_rno_before: 1.0,
        }
    }
}

impl DepthRay {
    /// The four running products, for code that keeps several rays side
    /// by side: `(no_robot_before, no_obstacle_before, no_onr_before,
    /// no_rno_before)`.
    #[inline(always)]
    pub(crate) fn parts(&self) -> [f64; 4] {
        [
            self.no_robot_before,
            self.no_obstacle_before,
            self.no_onr_before,
            self.no_rno_before,
        ]
    }

    /// P_GA(S_j) of the slice the state stands before [16].
    #[inline]
    pub fn p_ga(&self) -> f64 {
        1.0 - self.no_onr_before
    }

    /// P_VDA(S_j) of the slice the state stands before [18].
    #[inline]
    pub fn p_vda(&self) -> f64 {
        1.0 - self.no_rno_before
    }

    /// The state after one more slice with complements
    /// `(1 - o_j, 1 - r_j)`.
    #[inline]
    pub fn after(&self, clear_of_obstacle: f64, clear_of_robot: f64) -> DepthRay {
        // [15]: obstacle here and no robot before; [17]: robot here and no obstacle before.
        let p_onr = (1.0 - clear_of_obstacle) * self.no_robot_before;
        let p_rno = (1.0 - clear_of_robot) * self.no_obstacle_before;
        DepthRay {
            no_onr_before: self.no_onr_before * (1.0 - p_onr),
            no_rno_before: self.no_rno_before * (1.0 - p_rno),
            no_robot_before: self.no_robot_before * clear_of_robot,
            no_obstacle_before: self.no_obstacle_before * clear_of_obstacle,
        }
    }

    /// `if take { other } else { self }` without a branch (the hot loop
    /// decides per entry whether a new slice starts, which no branch
    /// predictor guesses well).
    #[inline]
    pub fn select(self, take: bool, other: DepthRay) -> DepthRay {
        DepthRay {
            no_robot_before: select(take, other.no_robot_before, self.no_robot_before),
            no_obstacle_before: select(take, other.no_obstacle_before, self.no_obstacle_before),
            no_onr_before: select(take, other.no_onr_before, self.no_onr_before),
            no_rno_before: select(take, other.no_rno_before, self.no_rno_before),
        }
    }

    /// Takes slice j's complements `(1 - o_j, 1 - r_j)` and returns
    /// `(P_GA(S_j), P_VDA(S_j))`. For the first slice both are 0.
    #[inline]
    pub fn next(&mut self, clear_of_obstacle: f64, clear_of_robot: f64) -> (f64, f64) {
        let out = (self.p_ga(), self.p_vda());
        *self = self.after(clear_of_obstacle, clear_of_robot);
        out
    }
}

/// `if take { a } else { b }` by bit masks: exact, and branch-free.
#[inline]
pub fn select(take: bool, a: f64, b: f64) -> f64 {
    let mask = (take as u64).wrapping_neg();
    f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

/// The depth recurrences over a whole ray, from the slices' `P_O` and `P_R`
/// (for tests and for callers that hold whole rays). Writes `p_ga`, `p_vda`.
pub fn depth_ray(p_obstacle: &[f64], p_robot: &[f64], p_ga: &mut [f64], p_vda: &mut [f64]) {
    let mut ray = DepthRay::default();
    for j in 0..p_obstacle.len() {
        (p_ga[j], p_vda[j]) = ray.next(1.0 - p_obstacle[j], 1.0 - p_robot[j]);
    }
}

/// The presence equations [12]-[14] over a whole ray, from the slices'
/// complements `clear_of_obstacle[j] = 1 - o_j`, `clear_of_robot[j] = 1 - r_j`.
/// `suffix` is scratch space of the ray's length (reused across pixels to
/// avoid allocation). Writes `p_ga`, `p_vda`.
///
/// h is the first slice with `o_j = 1` exactly (a static obstacle); every
/// product runs over `k < h, k != j`, as prefix (k < j) times suffix
/// (j < k < h).
pub fn presence_ray(
    clear_of_obstacle: &[f64],
    clear_of_robot: &[f64],
    suffix: &mut [[f64; 2]],
    p_ga: &mut [f64],
    p_vda: &mut [f64],
) {
    let m = clear_of_obstacle.len();
    let h = clear_of_obstacle
        .iter()
        .position(|&q| q == 0.0)
        .unwrap_or(m);
    // suffix[j] = (prod_{j<k<h} (1 - o_k), prod_{j<k<h} (1 - r_k)).
    let mut running = [1.0, 1.0];
    for j in (0..h).rev() {
        suffix[j] = running;
        running[0] *= clear_of_obstacle[j];
        running[1] *= clear_of_robot[j];
    }
    let mut prefix = [1.0, 1.0];
    for j in 0..h {
        let no_robot_elsewhere = prefix[1] * suffix[j][1];
        let no_obstacle_elsewhere = prefix[0] * suffix[j][0];
        // [12]/[13]: P_NR(S_j), P_GA(S_j); [14]: P_VDA(S_j) = 1 - P_NR(S_j).
        p_ga[j] = no_robot_elsewhere * (1.0 - no_obstacle_elsewhere);
        p_vda[j] = 1.0 - no_robot_elsewhere;
        prefix[0] *= clear_of_obstacle[j];
        prefix[1] *= clear_of_robot[j];
    }
    for j in h..m {
        p_ga[j] = 1.0;
        p_vda[j] = 0.0;
    }
}

/// `presence_ray` from the slices' `P_O` and `P_R` (for tests).
pub fn presence_ray_from_priors(
    p_obstacle: &[f64],
    p_robot: &[f64],
    p_ga: &mut [f64],
    p_vda: &mut [f64],
) {
    let clear_of_obstacle: Vec<f64> = p_obstacle.iter().map(|p| 1.0 - p).collect();
    let clear_of_robot: Vec<f64> = p_robot.iter().map(|p| 1.0 - p).collect();
    let mut suffix = vec![[1.0, 1.0]; p_obstacle.len()];
    presence_ray(
        &clear_of_obstacle,
        &clear_of_robot,
        &mut suffix,
        p_ga,
        p_vda,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth(o: &[f64], r: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (mut ga, mut vda) = (vec![0.0; o.len()], vec![0.0; o.len()]);
        depth_ray(o, r, &mut ga, &mut vda);
        (ga, vda)
    }

    fn presence(o: &[f64], r: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (mut ga, mut vda) = (vec![0.0; o.len()], vec![0.0; o.len()]);
        presence_ray_from_priors(o, r, &mut ga, &mut vda);
        (ga, vda)
    }

    #[test]
    fn transmittance_is_exp_and_exact_at_its_ends() {
        assert_eq!(transmittance(0.0), 1.0);
        assert_eq!(transmittance(f64::INFINITY), 0.0);
        assert_eq!(transmittance(f64::NAN), 1.0);
        for k in 0..4000 {
            // Optical depths from 1e-9 to 40, on both sides of the Taylor limit.
            let x = 1e-9 * 1.0067f64.powi(k);
            let expected = (-x).exp();
            let got = transmittance(x);
            assert!(
                (got - expected).abs() <= 4.0 * f64::EPSILON * expected,
                "x = {x}: {got} against {expected}"
            );
        }
        for limit in [SHORT_LIMIT, TAYLOR_LIMIT] {
            let near = limit * (1.0 - 1e-15);
            assert!((transmittance(near) - (-near).exp()).abs() < 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn the_pair_gives_the_scalar_bits() {
        let mut values = vec![0.0, -0.0, 1e-300, 1e-9, 1e-3, TAYLOR_LIMIT, 0.5, 40.0];
        values.extend([f64::INFINITY, f64::NAN, TAYLOR_LIMIT * (1.0 - 1e-16)]);
        values.extend([SHORT_LIMIT, SHORT_LIMIT * (1.0 - 1e-16)]);
        values.extend((0..200).map(|k| 1e-7 * 1.07f64.powi(k)));
        for &a in &values {
            for &b in &values {
                let pair = transmittance_pair([a, b]);
                assert_eq!(pair[0].to_bits(), transmittance(a).to_bits(), "{a}");
                assert_eq!(pair[1].to_bits(), transmittance(b).to_bits(), "{b}");
            }
        }
    }

    #[test]
    fn slice_prior_of_a_wall_is_exactly_one() {
        let complements = [[0.5, 1.0], [0.0, 0.9], [0.25, 1.0]];
        let q = slice_complements(&complements, &[0, 1, 2]);
        assert_eq!(q[0], 0.0);
        assert_eq!(1.0 - q[0], 1.0);
        assert!((q[1] - 0.9).abs() < 1e-15);
        let q = slice_complements(&complements, &[0, 2]);
        assert_eq!(q[0], 0.125);
    }

    #[test]
    fn depth_without_robot_is_the_corrected_eq_10() {
        // o = 0.5, 0.5, 0: P_GA = 0, 0.5, 0.75; no robot, no dark area.
        let (ga, vda) = depth(&[0.5, 0.5, 0.0], &[0.0; 3]);
        assert_eq!(ga, vec![0.0, 0.5, 0.75]);
        assert_eq!(vda, vec![0.0; 3]);
    }

    #[test]
    fn depth_wall_makes_everything_behind_gray_exactly() {
        let (ga, vda) = depth(&[0.0, 1.0, 0.3, 0.0], &[0.2, 0.0, 0.0, 0.0]);
        // The wall is seen unless the robot stands before it: P_ONR = 1 * 0.8.
        assert_eq!(ga[1], 0.0);
        assert!((ga[2] - 0.8).abs() < 1e-15);
        assert!((vda[1] - 0.2).abs() < 1e-15);
        // Behind the wall no robot can hide anything more.
        assert!((vda[3] - 0.2).abs() < 1e-15);
        let (ga, _) = depth(&[0.0, 1.0, 0.3], &[0.0; 3]);
        assert_eq!(ga[2], 1.0);
    }

    #[test]
    fn depth_robot_before_obstacle() {
        // r = 0.5 first, then o = 0.4: P_ONR(S_2) = 0.4 * 0.5 = 0.2.
        let (ga, vda) = depth(&[0.0, 0.4, 0.0], &[0.5, 0.0, 0.0]);
        assert_eq!(&ga[..2], &[0.0, 0.0]);
        assert!((ga[2] - 0.2).abs() < 1e-15);
        assert_eq!(vda, vec![0.0, 0.5, 0.5]);
    }

    #[test]
    fn presence_counts_obstacles_before_and_after() {
        // A presence ray cannot tell where along it the obstacle is.
        let (ga, vda) = presence(&[0.0, 0.5, 0.0], &[0.0; 3]);
        assert_eq!(ga, vec![0.5, 0.0, 0.5]);
        assert_eq!(vda, vec![0.0; 3]);
    }

    #[test]
    fn presence_with_robot_and_wall() {
        // o = 0.5, 0, wall, 0.9; r = 0, 0.5, 0, 0.
        let (ga, vda) = presence(&[0.5, 0.0, 1.0, 0.9], &[0.0, 0.5, 0.0, 0.0]);
        // j = 1: P_NR = 0.5, others' obstacles: none -> 0.
        assert_eq!(ga, vec![0.0, 0.5, 1.0, 1.0]);
        assert_eq!(vda, vec![0.5, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn presence_certain_robot_hides_everything_else() {
        let (ga, vda) = presence(&[0.3, 0.3, 0.3], &[1.0, 0.0, 0.0]);
        assert!((ga[0] - 0.51).abs() < 1e-15);
        assert_eq!(&ga[1..], &[0.0, 0.0]);
        assert_eq!(vda, vec![0.0, 1.0, 1.0]);
    }
}
