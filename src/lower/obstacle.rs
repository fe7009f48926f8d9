//! Stage 3 (lower): the obstacle prior P_O per cell (docs/model.md), from
//! static obstacles (exactly 1) and occupancy distributions, combined as
//! independent sources: `1 - prod(1 - p_source)`; and, for the consistent
//! model, the obstacle attenuation mu_O per cell.

use super::Grid;
use super::overlap::OverlapShape;
use super::shape::{bounding_box, contains};
use crate::ir::{Distribution, Occupancy, Scenario, Vec3, Workcell};
use rayon::prelude::*;

/// Which cells a static obstacle claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rasterisation {
    /// The cells whose centre lies in it (the paper's model).
    Centre,
    /// The cells whose cube it overlaps by any volume (the consistent
    /// model), so that thin walls block rays at every cell size.
    Conservative,
}

/// P_O for every cell of `grid`, in cell order, and (with `attenuation`)
/// the obstacle attenuation mu_O in 1/m. Each cell is computed on its own
/// (no reduction across cells), so the result does not depend on the
/// number of threads. Every P_O is in `[0, 1]`.
///
/// With `Rasterisation::Centre` (the paper's model) a cell whose centre
/// lies in a static obstacle has P_O = 1 exactly, any other the occupancy
/// sources' combined value. With `Rasterisation::Conservative` (the
/// consistent model) a cell that a static obstacle overlaps by any volume
/// blocks every ray (mu_O infinite), while its P_O, which weighs the cost
/// terms [22] and [23], counts the share of the cell inside static
/// obstacles (of its 27 lattice points, as for the view fractions) and
/// the occupancy in the rest: `1 - (1 - f_static)(1 - p_occupancy)`, so a
/// fat rasterised wall does not swallow the free half of the cells it
/// touches. A cell wholly inside an obstacle is exactly 1. Elsewhere
/// mu_O is the sum over the occupancy sources of `-ln(1 - p) / thickness`.
pub fn obstacle_prior(
    scenario: &Scenario,
    grid: &Grid,
    rasterisation: Rasterisation,
    attenuation: bool,
) -> (Vec<f64>, Vec<f64>) {
    let obstacle_boxes: Vec<(Vec3, Vec3)> = scenario
        .obstacles
        .iter()
        .map(|o| bounding_box(&o.shape))
        .collect();
    let overlap: Vec<OverlapShape> = match rasterisation {
        Rasterisation::Centre => Vec::new(),
        Rasterisation::Conservative => scenario
            .obstacles
            .iter()
            .map(|o| OverlapShape::new(&o.shape))
            .collect(),
    };
    let half_m = 0.5 * grid.cell_m;
    let plane = grid.dims[0] * grid.dims[1];
    let mut p_obstacle = vec![0.0; grid.n_cells()];
    let mut mu_obstacle = vec![0.0; if attenuation { grid.n_cells() } else { 0 }];
    if plane == 0 {
        return (p_obstacle, mu_obstacle);
    }
    let in_static = |point_m: Vec3| {
        scenario
            .obstacles
            .iter()
            .zip(&obstacle_boxes)
            .any(|(obstacle, (lo, hi))| {
                (0..3).all(|a| lo[a] <= point_m[a] && point_m[a] <= hi[a])
                    && contains(&obstacle.shape, point_m)
            })
    };
    // (whether the cell blocks rays, the share of it inside static obstacles)
    let static_part = |centre_m: Vec3| -> (bool, f64) {
        match rasterisation {
            Rasterisation::Centre => {
                let wall = in_static(centre_m);
                (wall, if wall { 1.0 } else { 0.0 })
            }
            Rasterisation::Conservative => {
                if !overlap.iter().any(|o| o.overlaps_cube(centre_m, half_m)) {
                    return (false, 0.0);
                }
                let inside = lattice_points(centre_m, grid.cell_m)
                    .filter(|&p| in_static(p))
                    .count();
                let share = if inside == LATTICE_POINTS {
                    1.0
                } else {
                    inside as f64 / LATTICE_POINTS as f64
                };
                (true, share)
            }
        }
    };
    let fill = |iz: usize, layer: &mut [f64], mut mu_layer: Option<&mut [f64]>| {
        for (offset, p) in layer.iter_mut().enumerate() {
            let index = iz * plane + offset;
            let centre_m = grid.centre(index);
            let (blocks, share) = static_part(centre_m);
            *p = if share == 1.0 {
                1.0
            } else {
                let occupancy = occupancy_at(&scenario.occupancy, &scenario.workcell, centre_m);
                (share + occupancy * (1.0 - share)).clamp(0.0, 1.0)
            };
            if let Some(mu) = mu_layer.as_deref_mut() {
                mu[offset] = if blocks {
                    f64::INFINITY
                } else {
                    occupancy_attenuation(&scenario.occupancy, &scenario.workcell, centre_m)
                };
            }
        }
    };
    if attenuation {
        p_obstacle
            .par_chunks_mut(plane)
            .zip(mu_obstacle.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(iz, (layer, mu_layer))| fill(iz, layer, Some(mu_layer)));
    } else {
        p_obstacle
            .par_chunks_mut(plane)
            .enumerate()
            .for_each(|(iz, layer)| fill(iz, layer, None));
    }
    (p_obstacle, mu_obstacle)
}

/// Points of a cell's lattice: the centres of its 3 x 3 x 3 sub-cubes.
pub const LATTICE_POINTS: usize = 27;

/// The 27 lattice points of the cube of side `side_m` centred at `centre_m`.
pub fn lattice_points(centre_m: Vec3, side_m: f64) -> impl Iterator<Item = Vec3> {
    let step = side_m / 3.0;
    (0..LATTICE_POINTS).map(move |n| {
        let o = |i: usize| (i as f64 - 1.0) * step;
        [
            centre_m[0] + o(n % 3),
            centre_m[1] + o(n / 3 % 3),
            centre_m[2] + o(n / 9),
        ]
    })
}

/// The attenuation of a point probability `p` of a body of thickness
/// `thickness_m` along the line of sight: `-ln(1 - p) / thickness`, in
/// 1/m (0 for `p = 0`, infinite for `p = 1`).
pub fn attenuation(p: f64, thickness_m: f64) -> f64 {
    let p = p.clamp(0.0, 1.0);
    if p == 0.0 {
        0.0
    } else if p == 1.0 {
        f64::INFINITY
    } else {
        -(-p).ln_1p() / thickness_m
    }
}

/// The occupancy sources' attenuation at one point: their attenuations add
/// (independent bodies along the line of sight).
pub fn occupancy_attenuation(sources: &[Occupancy], workcell: &Workcell, point_m: Vec3) -> f64 {
    sources
        .iter()
        .map(|source| attenuation(source_value(source, workcell, point_m), source.thickness_m))
        .sum()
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
