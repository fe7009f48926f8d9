//! Sizes of the evaluation that two stages share: the evaluator (`prob`)
//! allocates by them, and the front end (`check`) estimates the memory a
//! scenario needs from them before anything is allocated. Kept here, below
//! both, so that the estimate cannot drift from what is allocated.

/// Number of pixel chunks of a sensor's pass (`prob::cells`): each has its
/// own per-cell accumulators. A constant, so that results do not depend on
/// the thread count; 4 keeps two cores busy despite uneven chunks
/// (measured in `benches/eval.rs`).
pub const CHUNKS: usize = 4;

/// Bytes per cell of one chunk's accumulator (two sums or products and a
/// weight, f64 each).
pub const ACCUMULATOR_BYTES: usize = 24;

/// Cached placements per sensor (`prob::engine`). Each entry holds 21
/// bytes per cell (17 MB on the paper's grid); three cover a pattern
/// search's poll around one point along one sensor's coordinates.
pub const CACHE_ENTRIES_PER_SENSOR: usize = 3;

/// Bytes per cell of one sensor's result (`prob::SensorCells`: P_GA and
/// P_VDA as f64, the seen flag, the view fraction as f32).
pub const SENSOR_CELLS_BYTES: usize = 8 + 8 + 1 + 4;
