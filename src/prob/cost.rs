//! Stage 4, all sensors: fusion [20], the fixed dark area [21], the shadow
//! and unobserved obstacles [22], [23], the weights [24] and the two sums
//! of the cost J [6], with the coverage figures beside them (docs/model.md
//! sections 6 and 7).
//!
//! Sums over cells are taken in fixed blocks of `BLOCK` cells whose partial
//! sums are added in block order, so J has the same bits for any thread
//! count.

use crate::ir::Objective;
use crate::prob::cells::SensorCells;
use rayon::prelude::*;
use serde::Serialize;

/// Cells per block of the fixed-order reductions.
const BLOCK: usize = 1 << 14;

/// The robot-weighted volume split by what the sensors make of it.
///
/// Each cell carries the weight w(C) of [24] (`P_R(C)` when
/// `P_R(C) <= 1 - eps`, else 0). The part of a cell that no sensor views
/// puts its weight in `unviewed`: all of it for a cell no sensor sees, and
/// under the consistent model `w * prod_s (1 - f_s)` for a cell that
/// sensor s views by the volume fraction f_s (the sensors' views taken as
/// independent within the cell). The rest splits by the fused
/// probabilities, taking the gray-area and variable-dark-area events as
/// independent: `shadowed` gets `w * P_GA` less the unviewed part,
/// `unobserved` gets `w * (1 - P_GA) * P_VDA`, `clear` gets
/// `w * (1 - P_GA) * (1 - P_VDA)`. Each field is that sum divided by the
/// total weight, so the four add up to 1 (all are 0 when the total weight
/// is 0, that is with no robot). `saturated` is the share of the weight in
/// seen cells whose fused P_GA exceeds `SATURATED_P_GA`: where it is most
/// of the weight, the cost can no longer tell placements apart.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Coverage {
    pub clear: f64,
    pub shadowed: f64,
    pub unobserved: f64,
    pub unviewed: f64,
    pub saturated: f64,
    /// The total weight sum_C w(C), in cells (a robot-weighted volume in
    /// units of one cell).
    pub weight_cells: f64,
}

/// The two cost sums and the coverage of one placement.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CostTerms {
    /// `scale * sum_C w_SO(C) P_SO(C)`, scale = 1/N when `scale_by_n`.
    pub so: f64,
    /// `scale * k * sum_C w_UO(C) P_UO(C)`: the unobserved term as it
    /// enters J, the factor k included.
    pub uo: f64,
    pub coverage: Coverage,
}

/// The fused per-cell fields of one placement, in cell order (for exports).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CellFields {
    pub p_ga: Vec<f64>,
    pub p_vda: Vec<f64>,
    pub p_so: Vec<f64>,
    pub p_uo: Vec<f64>,
}

/// Partial sums of one block: weighted SO, weighted UO, then the coverage
/// sums clear, shadowed, unobserved, unviewed, the total weight and the
/// saturated weight.
type Partial = [f64; 8];

/// A fused P_GA above this counts as saturated (`Coverage::saturated`).
pub const SATURATED_P_GA: f64 = 0.99;

/// Where one block writes its fused fields: P_GA, P_VDA, P_SO, P_UO.
type FieldSink<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [f64], &'a mut [f64]);

/// How the sums over cells stand for integrals over the work cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Quadrature {
    /// Every cell counts once and `scale 1/N` divides by the number of
    /// cells (the paper's [6]).
    Cells,
    /// The consistent model's volume average: a cell counts by the share
    /// of its cube inside the work cell (the node-centred cells on the
    /// work cell's faces are half outside it: 1/2 per axis on which a cell
    /// lies on a face, the trapezoidal rule), and `scale 1/N` divides by
    /// the work cell's volume in cells, `V / h^3`. Without this J would
    /// carry a factor of about `(L / (L + h))^3` that moves with the cell
    /// side h (7 % between 9 cm and 3 cm cells on the paper's cell).
    Volume(VolumeWeights),
}

/// Per axis, the share of each slab of cells inside the work cell, and the
/// work cell's volume in cells (the product of the per-axis sums).
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeWeights {
    pub axes: [Vec<f64>; 3],
    pub volume_cells: f64,
}

impl VolumeWeights {
    /// The weights of the cells of `workcell`'s grid: along each axis, the
    /// length of `[centre - h/2, centre + h/2]` inside `[min, max]`,
    /// divided by h.
    pub fn of(workcell: &crate::ir::Workcell) -> Self {
        let dims = workcell.dims();
        let h = workcell.cell_m;
        let axes: [Vec<f64>; 3] = std::array::from_fn(|a| {
            let (lo, hi) = (workcell.min_m[a], workcell.max_m[a]);
            (0..dims[a])
                .map(|i| {
                    if dims[a] == 1 {
                        return 1.0;
                    }
                    let centre = lo + i as f64 * h;
                    let inside = (centre + 0.5 * h).min(hi) - (centre - 0.5 * h).max(lo);
                    (inside / h).clamp(0.0, 1.0)
                })
                .collect()
        });
        let volume_cells = axes.iter().map(|w| w.iter().sum::<f64>()).product();
        VolumeWeights { axes, volume_cells }
    }

    /// The weight of cell `index` (x fastest, then y, then z).
    #[inline]
    pub fn weight(&self, index: usize) -> f64 {
        let (nx, ny) = (self.axes[0].len(), self.axes[1].len());
        self.axes[0][index % nx] * self.axes[1][(index / nx) % ny] * self.axes[2][index / (nx * ny)]
    }
}

impl Quadrature {
    /// What `scale 1/N` divides by.
    fn total(&self, n_cells: usize) -> f64 {
        match self {
            Quadrature::Cells => n_cells as f64,
            Quadrature::Volume(v) => v.volume_cells,
        }
    }
}

/// Fuses the sensors' cell vectors and evaluates the cost sums. With
/// `fields`, also returns the fused per-cell fields. The weight [24] of a
/// cell is `robot_weight` when given (the consistent model's, taken point
/// by point), else `P_R` where `P_R <= 1 - eps`.
///
/// Every `SensorCells` must have `p_obstacle.len()` cells.
pub fn fuse_and_cost(
    sensors: &[&SensorCells],
    p_obstacle: &[f64],
    p_robot: &[f64],
    robot_weight: Option<&[f64]>,
    objective: &Objective,
    quadrature: &Quadrature,
    fields: bool,
) -> (CostTerms, Option<CellFields>) {
    let n_cells = p_obstacle.len();
    let weight_limit = 1.0 - objective.eps;
    let mut out = fields.then(|| CellFields {
        p_ga: vec![0.0; n_cells],
        p_vda: vec![0.0; n_cells],
        p_so: vec![0.0; n_cells],
        p_uo: vec![0.0; n_cells],
    });
    let block_sum = |block: usize, mut sink: Option<FieldSink>| -> Partial {
        let start = block * BLOCK;
        let end = (start + BLOCK).min(n_cells);
        let mut partial = [0.0; 8];
        for cell in start..end {
            // [20] with the neutral values of unseen cells, which also gives [21].
            let mut p_ga = 1.0;
            let mut keep_vda = 1.0;
            let mut unviewed = 1.0;
            for s in sensors {
                p_ga *= s.p_ga[cell];
                keep_vda *= 1.0 - s.p_vda[cell];
                unviewed *= 1.0 - f64::from(s.view[cell]);
            }
            let p_vda = 1.0 - keep_vda;
            let p_o = p_obstacle[cell];
            let p_r = p_robot[cell];
            let p_so = p_ga * (1.0 - p_o);
            let p_uo = p_vda * p_o;
            let w = match robot_weight {
                Some(weight) => weight[cell],
                None if p_r <= weight_limit => p_r,
                None => 0.0,
            };
            let w = match quadrature {
                Quadrature::Cells => w,
                Quadrature::Volume(v) => w * v.weight(cell),
            };
            partial[0] += w * p_so;
            partial[1] += w * p_uo;
            if unviewed < 1.0 {
                partial[2] += w * (1.0 - p_ga) * (1.0 - p_vda);
                partial[3] += w * p_ga - w * unviewed;
                partial[4] += w * (1.0 - p_ga) * p_vda;
                partial[5] += w * unviewed;
                if p_ga > SATURATED_P_GA {
                    partial[7] += w;
                }
            } else {
                partial[5] += w;
            }
            partial[6] += w;
            if let Some((ga, vda, so, uo)) = sink.as_mut() {
                let i = cell - start;
                ga[i] = p_ga;
                vda[i] = p_vda;
                so[i] = p_so;
                uo[i] = p_uo;
            }
        }
        partial
    };
    let partials: Vec<Partial> = match out.as_mut() {
        None => (0..n_cells.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| block_sum(b, None))
            .collect(),
        Some(f) => f
            .p_ga
            .par_chunks_mut(BLOCK)
            .zip(f.p_vda.par_chunks_mut(BLOCK))
            .zip(f.p_so.par_chunks_mut(BLOCK))
            .zip(f.p_uo.par_chunks_mut(BLOCK))
            .enumerate()
            .map(|(b, (((ga, vda), so), uo))| block_sum(b, Some((ga, vda, so, uo))))
            .collect(),
    };
    let mut total = [0.0; 8];
    for partial in &partials {
        for (t, p) in total.iter_mut().zip(partial) {
            *t += p;
        }
    }
    let scale = if objective.scale_by_n && n_cells > 0 {
        1.0 / quadrature.total(n_cells)
    } else {
        1.0
    };
    let weight = total[6];
    let fraction = |x: f64| if weight > 0.0 { x / weight } else { 0.0 };
    let terms = CostTerms {
        so: scale * total[0],
        uo: scale * objective.k * total[1],
        coverage: Coverage {
            clear: fraction(total[2]),
            shadowed: fraction(total[3]),
            unobserved: fraction(total[4]),
            unviewed: fraction(total[5]),
            saturated: fraction(total[7]),
            weight_cells: weight,
        },
    };
    (terms, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_weights_add_up_to_the_work_cell_whatever_the_fit() {
        // 150 cm at 12 cm cells: the grid (14 nodes) overshoots; at 7 cm
        // (22 nodes, 147 cm) it stops short; at 5 cm it fits.
        for cell_m in [0.12, 0.07, 0.05, 0.3] {
            let workcell = crate::ir::Workcell {
                min_m: [0.0, -0.4, 1.0],
                max_m: [1.5, 0.4, 2.2],
                cell_m,
                span: None,
            };
            let weights = VolumeWeights::of(&workcell);
            let volume = 1.5 * 0.8 * 1.2;
            let expected = volume / cell_m.powi(3);
            assert!(
                (weights.volume_cells - expected).abs() < 1e-9 * expected,
                "{cell_m}: {} cells against {expected}",
                weights.volume_cells
            );
            for axis in &weights.axes {
                assert!(axis.iter().all(|w| (0.0..=1.0).contains(w)));
            }
        }
        let fits = crate::ir::Workcell {
            min_m: [0.0; 3],
            max_m: [1.0; 3],
            cell_m: 0.25,
            span: None,
        };
        let weights = VolumeWeights::of(&fits);
        assert_eq!(weights.axes[0], vec![0.5, 1.0, 1.0, 1.0, 0.5]);
        assert_eq!(weights.weight(0), 0.125);
        assert_eq!(weights.weight(1 + 5 * (1 + 5)), 1.0);
    }
}
