//! Stage 4, all sensors: fusion [20], the fixed dark area [21], the shadow
//! and unobserved obstacles [22], [23], the weights [24] and the two sums
//! of the cost J [6], with the coverage figures beside them (MODEL.md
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quadrature {
    /// Every cell counts once and `scale 1/N` divides by the number of
    /// cells (the paper's [6]).
    Cells,
    /// The consistent model's volume average: the node-centred cells on
    /// the work cell's faces are half outside it, so a cell counts by the
    /// share of its cube inside the work cell (1/2 per axis on which it
    /// lies on a face: the trapezoidal rule), and `scale 1/N` divides by
    /// the work cell's volume in cells, `prod (n_a - 1)`. Without this J
    /// would carry a factor `(L / (L + h))^3` that moves with the cell
    /// side h (7 % between 9 cm and 3 cm cells on the paper's cell).
    Volume { dims: [usize; 3] },
}

impl Quadrature {
    /// The weight of cell `index`, and the sum of all weights.
    fn weight(&self, index: usize) -> f64 {
        match *self {
            Quadrature::Cells => 1.0,
            Quadrature::Volume { dims } => {
                let coords = [
                    index % dims[0],
                    (index / dims[0]) % dims[1],
                    index / (dims[0] * dims[1]),
                ];
                let mut w = 1.0;
                for a in 0..3 {
                    if dims[a] > 1 && (coords[a] == 0 || coords[a] == dims[a] - 1) {
                        w *= 0.5;
                    }
                }
                w
            }
        }
    }

    fn total(&self, n_cells: usize) -> f64 {
        match *self {
            Quadrature::Cells => n_cells as f64,
            Quadrature::Volume { dims } => {
                dims.iter().map(|&n| n.max(2) - 1).product::<usize>() as f64
            }
        }
    }
}

/// Fuses the sensors' cell vectors and evaluates the cost sums. With
/// `fields`, also returns the fused per-cell fields.
///
/// Every `SensorCells` must have `p_obstacle.len()` cells.
pub fn fuse_and_cost(
    sensors: &[&SensorCells],
    p_obstacle: &[f64],
    p_robot: &[f64],
    objective: &Objective,
    quadrature: Quadrature,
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
            let w = if p_r <= weight_limit { p_r } else { 0.0 };
            let w = match quadrature {
                Quadrature::Cells => w,
                Quadrature::Volume { .. } => w * quadrature.weight(cell),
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
