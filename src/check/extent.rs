//! Stage 2: static obstacles and occupancy sources outside the work cell.
//! The cost sees only the grid's cells, so an obstacle outside them blocks
//! no ray that J counts, and a source that gives no cell centre a value
//! puts nobody in the cell: both are most often a slip in the numbers
//! (centimetres for metres), so they are warnings with the item labelled.

use super::weights::{grid_box, workcell_head};
use super::{Checker, codes};
use crate::diag::Diagnostic;
use crate::ir::{Distribution, Occupancy, Scenario, Shape};
use crate::lower::Grid;
use crate::lower::overlap::shapes_meet;
use crate::lower::robot::for_each_cell_inside;
use crate::lower::shape::bounding_box;

/// A Gaussian centred further than this many sigmas outside the work cell
/// along one axis puts less than 0.14 % of itself in the cell.
const GAUSSIAN_SIGMAS: f64 = 3.0;

/// The cells of an `inside` source's bounding box are counted one by one
/// only up to this many (a larger shape that meets the cells' box holds
/// some centre anyway, unless it is very thin).
const MAX_CELLS_COUNTED: f64 = 4e6;

impl Checker {
    /// `cell::check::outside_workcell` for every obstacle shape and
    /// occupancy source.
    pub(super) fn check_extent(&mut self, scenario: &Scenario) {
        let grid = Grid::from_workcell(&scenario.workcell);
        if grid.n_cells() == 0 {
            return;
        }
        let cells = grid_box(&grid);
        for obstacle in &scenario.obstacles {
            if shapes_meet(&obstacle.shape, &cells) {
                continue;
            }
            self.push(
                Diagnostic::warning(
                    codes::OUTSIDE_WORKCELL,
                    format!(
                        "obstacle `{}` lies entirely outside the work cell, so J does not see it: it holds no cell and hides nothing in the cell",
                        obstacle.name
                    ),
                    obstacle.span.unwrap_or_default(),
                    "outside the work cell",
                )
                .with_secondary(workcell_head(scenario), "the work cell")
                .with_help("check its coordinates and their units, or widen the work cell's extent; it still stops the robot's sampled configurations that run into it"),
            );
        }
        for source in &scenario.occupancy {
            if let Some((message, on_height)) = empty_source(scenario, &grid, source) {
                let (distribution, height) = self
                    .occupancy_spans
                    .get(&source.name)
                    .copied()
                    .unwrap_or((source.span.unwrap_or_default(), None));
                let span = match (on_height, height) {
                    (true, Some(height)) => height,
                    _ => distribution,
                };
                self.push(
                    Diagnostic::warning(
                        codes::OUTSIDE_WORKCELL,
                        format!("occupancy `{}` {message}", source.name),
                        span,
                        "outside the work cell",
                    )
                    .with_secondary(workcell_head(scenario), "the work cell")
                    .with_help("check its coordinates and their units, or widen the work cell's extent; as it is, it puts (almost) nobody in the cell"),
                );
            }
        }
    }
}

/// Why `source` gives (almost) no cell centre a value, and whether its
/// height band is to blame; `None` when it does give some.
fn empty_source(scenario: &Scenario, grid: &Grid, source: &Occupancy) -> Option<(String, bool)> {
    let w = &scenario.workcell;
    let show = |v: f64| crate::units::show(v, "m");
    let (z_first, z_last) = (
        grid.origin_m[2],
        grid.origin_m[2] + (grid.dims[2] - 1) as f64 * grid.cell_m,
    );
    let in_band = |z: f64| source.height_m.is_none_or(|(lo, hi)| lo <= z && z <= hi);
    if let Some((lo, hi)) = source.height_m {
        // The first cell centre at or above `lo`.
        let first = ((lo - z_first) / grid.cell_m).ceil().max(0.0);
        let z = z_first + first * grid.cell_m;
        if first > (grid.dims[2] - 1) as f64 || z > hi {
            return Some((
                format!(
                    "is limited to heights {} .. {}, where no cell centre is (they run from z = {} to {})",
                    show(lo),
                    show(hi),
                    show(z_first),
                    show(z_last)
                ),
                true,
            ));
        }
    }
    match &source.distribution {
        Distribution::Uniform => None,
        Distribution::Inside { shape } => {
            let nodes = Shape::Box {
                centre_m: std::array::from_fn(|a| {
                    grid.origin_m[a] + 0.5 * (grid.dims[a] - 1) as f64 * grid.cell_m
                }),
                half_extent_m: std::array::from_fn(|a| {
                    0.5 * (grid.dims[a] - 1) as f64 * grid.cell_m
                }),
                rotation: crate::ir::IDENTITY,
            };
            let outside = "lies entirely outside the work cell: its shape holds no cell centre";
            if !shapes_meet(shape, &nodes) {
                return Some((outside.to_string(), false));
            }
            let (lo, hi) = bounding_box(shape);
            let cells: f64 = (0..3)
                .map(|a| ((hi[a] - lo[a]) / grid.cell_m + 3.0).max(1.0))
                .product();
            if cells > MAX_CELLS_COUNTED {
                return None;
            }
            let mut held = 0usize;
            for_each_cell_inside(grid, shape, |cell| {
                if in_band(grid.centre(cell)[2]) {
                    held += 1;
                }
            });
            (held == 0).then(|| {
                (
                    "holds no cell centre: its shape (within its height band) falls between them or outside the work cell".to_string(),
                    false,
                )
            })
        }
        Distribution::Linear {
            peak_min_m,
            peak_max_m,
            axes,
        } => {
            let outside = (0..3).any(|a| {
                axes[a]
                    && (peak_min_m[a].max(peak_max_m[a]) < w.min_m[a]
                        || peak_min_m[a].min(peak_max_m[a]) > w.max_m[a])
            });
            outside.then(|| {
                (
                    "has its peak outside the work cell: a linear source falls from its peak to the work cell's edges, so its peak must be inside".to_string(),
                    false,
                )
            })
        }
        Distribution::Gaussian { mean_m, sigma_m } => (0..3).find_map(|a| {
            let sigma = sigma_m[a].filter(|&s| s > 0.0)?;
            let away = (w.min_m[a] - mean_m[a]).max(mean_m[a] - w.max_m[a]);
            (away > GAUSSIAN_SIGMAS * sigma).then(|| {
                (
                    format!(
                        "is centred {} outside the work cell along {}, more than {GAUSSIAN_SIGMAS} sigmas ({}): less than 0.14 % of it falls in the cell",
                        show(away),
                        ["x", "y", "z"][a],
                        show(sigma)
                    ),
                    false,
                )
            })
        }),
    }
}
