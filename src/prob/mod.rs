//! Stage 4: slice and cell probabilities, fusion over sensors, and the cost J(s).
//!
//! The pipeline per evaluation (docs/model.md sections 5 to 7):
//! `slices` (per ray: slice priors and the depth or presence recurrences),
//! `cells` (per sensor: back to cells [19] and the seen cells E),
//! `cost` (all sensors: fusion, dark area, P_SO, P_UO, weights, J's sums),
//! `engine` (the cached `Evaluator` that the solver and `cellc eval` call).

pub mod advice;
pub mod cells;
pub mod cost;
pub mod engine;
pub mod slices;
pub mod stage3;
pub mod standards;

/// The version of the cost model: bump it when J(s) changes for the same
/// scenario (a new recurrence, another fusion), so that `cellc solve
/// --resume` refuses checkpoints whose values came from the old model.
/// 2: a scenario without a robot weighs every cell 1 (it weighed none).
pub const MODEL_VERSION: u32 = 2;

pub use cells::SensorCells;
pub use cost::{CellFields, Coverage};
pub use engine::{
    ConditionValue, EvalError, EvalStats, Evaluation, Evaluator, Lowering, SensorPlacement,
    Timings, condition_shares,
};
