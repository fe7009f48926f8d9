//! Stage 3 (lower): the obstacle prior P_O per cell (MODEL.md section 2),
//! from static obstacles (exactly 1 inside) and occupancy distributions,
//! combined as independent sources: `1 - prod(1 - p_source)`.

use super::Grid;
use super::shape::{bounding_box, contains};
use crate::ir::{Distribution, Occupancy, Scenario, Vec3, Workcell};
use rayon::prelude::*;

/// P_O for every cell of `grid`, in cell order. Each cell is computed on its
/// own (no reduction across cells), so the result does not depend on the
/// number of threads. Every value is in `[0, 1]`; a cell whose centre lies in
/// a static obstacle is exactly 1.
pub fn obstacle_prior(scenario: &Scenario, grid: &Grid) -> Vec<f64> {
    let obstacle_boxes: Vec<(Vec3, Vec3)> = scenario
        .obstacles
        .iter()
        .map(|o| bounding_box(&o.shape))
        .collect();
    let plane = grid.dims[0] * grid.dims[1];
    let mut p_obstacle = vec![0.0; grid.n_cells()];
    if plane == 0 {
        return p_obstacle;
    }
    p_obstacle
        .par_chunks_mut(plane)
        .enumerate()
        .for_each(|(iz, layer)| {
            for (offset, p) in layer.iter_mut().enumerate() {
                let index = iz * plane + offset;
                let centre_m = grid.centre(index);
                let in_static =
                    scenario
                        .obstacles
                        .iter()
                        .zip(&obstacle_boxes)
                        .any(|(obstacle, (lo, hi))| {
                            (0..3).all(|a| lo[a] <= centre_m[a] && centre_m[a] <= hi[a])
                                && contains(&obstacle.shape, centre_m)
                        });
                *p = if in_static {
                    1.0
                } else {
                    occupancy_at(&scenario.occupancy, &scenario.workcell, centre_m)
                };
            }
        });
    p_obstacle
}

/// The combined probability of the occupancy sources at one point:
/// `1 - prod(1 - p_source)`, clamped to `[0, 1]`.
pub fn occupancy_at(sources: &[Occupancy], workcell: &Workcell, point_m: Vec3) -> f64 {
    // `p + q (1 - p)` is `1 - (1 - p)(1 - q)` written so that a single
    // source keeps its exact value and a certain one stays exactly 1.
    let mut combined: f64 = 0.0;
    for source in sources {
        combined += source_value(source, workcell, point_m) * (1.0 - combined);
    }
    combined.clamp(0.0, 1.0)
}

/// One source's value at a point, in `[0, peak]` (0 outside its height band).
pub fn source_value(source: &Occupancy, workcell: &Workcell, point_m: Vec3) -> f64 {
    if let Some((lo, hi)) = source.height_m
        && !(lo <= point_m[2] && point_m[2] <= hi)
    {
        return 0.0;
    }
    let peak = source.peak.clamp(0.0, 1.0);
    let fraction = match &source.distribution {
        Distribution::Uniform => 1.0,
        Distribution::Inside { shape } => {
            if contains(shape, point_m) {
                1.0
            } else {
                0.0
            }
        }
        Distribution::Linear {
            peak_min_m,
            peak_max_m,
            axes,
        } => linear_fraction(*peak_min_m, *peak_max_m, *axes, workcell, point_m),
        Distribution::Gaussian { mean_m, sigma_m } => {
            let mut exponent = 0.0;
            for a in 0..3 {
                if let Some(sigma) = sigma_m[a]
                    && sigma > 0.0
                {
                    let z = (point_m[a] - mean_m[a]) / sigma;
                    exponent += z * z;
                }
            }
            (-0.5 * exponent).exp()
        }
    };
    (peak * fraction).clamp(0.0, 1.0)
}

/// The linear fall-off: 1 on the peak box, 0 on the work-cell boundary,
/// linear in between along the ray from the nearest peak point `p` through
/// the point `x` (only the axes with `axes[a]`). With `b = p + t_b (x - p)`
/// the point where that ray leaves the work cell (`t_b >= 1` for `x` inside),
/// the fraction is `1 - |x - p| / |b - p| = 1 - 1 / t_b`.
pub fn linear_fraction(
    peak_min_m: Vec3,
    peak_max_m: Vec3,
    axes: [bool; 3],
    workcell: &Workcell,
    point_m: Vec3,
) -> f64 {
    let mut t_boundary = f64::INFINITY;
    let mut outside_peak = false;
    for a in 0..3 {
        if !axes[a] {
            continue;
        }
        let nearest = point_m[a].clamp(
            peak_min_m[a].min(peak_max_m[a]),
            peak_max_m[a].max(peak_min_m[a]),
        );
        let offset = point_m[a] - nearest;
        if offset == 0.0 {
            continue;
        }
        outside_peak = true;
        let wall = if offset > 0.0 {
            workcell.max_m[a]
        } else {
            workcell.min_m[a]
        };
        t_boundary = t_boundary.min((wall - nearest) / offset);
    }
    if !outside_peak {
        return 1.0;
    }
    if t_boundary.is_nan() || t_boundary <= 0.0 {
        return 0.0;
    }
    (1.0 - 1.0 / t_boundary).clamp(0.0, 1.0)
}
