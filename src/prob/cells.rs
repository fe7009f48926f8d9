//! Stage 4, per sensor: from one sensor's incidence and the cell priors to
//! its per-cell gray-area and variable-dark-area probabilities [19] and its
//! seen-cell indicator E (docs/model.md sections 4 to 6).
//!
//! One pass per pixel does everything for that pixel: the slice priors, the
//! recurrence along the ray, and the scatter of each slice's probabilities
//! to its cells. The scatter is the only cross-pixel step. To keep its
//! result bit-identical for any number of threads, pixels are cut into a
//! fixed number of chunks of whole image rows (`CHUNKS`, fixed by the image
//! size, independent of the thread pool and of the entries); each chunk
//! accumulates into its own buffer, and the buffers are merged per cell in
//! chunk order.
//!
//! The pass reads each pixel's entries from a `Source`: a stored
//! `Incidence` (`sensor_cells`), or the pose itself, each pixel lowered as
//! the pass reaches it (`sensor_cells_lowered`, the fused pass the
//! evaluator uses). Both visit the pixels in the same order, so they give
//! the same bits.

use crate::ir::{Aggregate, Model, Objective, SensorKind};
use crate::lower::Incidence;
use crate::lower::incidence::{PixelBuffers, PixelEntries, PixelLowering};
use crate::lower::packet::LANES;
use crate::prob::slices::{
    DepthRay, SHORT_LIMIT, presence_ray, select, short_transmittance, transmittance_pair,
};
use rayon::prelude::*;

/// Number of pixel chunks of the scatter (`limits::CHUNKS`).
pub use crate::limits::CHUNKS;

/// Cells merged per parallel task in the final per-cell pass.
const MERGE_BLOCK: usize = 1 << 14;

/// How a sensor's slice probabilities return to the cells (docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aggregation {
    /// The paper's [19]: `1 - prod(1 - P(S))` over the slices holding the
    /// cell. Per-cell values are the complements `[1 - P_O, 1 - P_R]`.
    Union,
    /// The paper's model with the mean of `P(S)` over those slices.
    Mean,
    /// The consistent model: the chord-weighted mean over the rays that
    /// cross the cell, then the cell's volume fraction in view. Per-cell
    /// values are the attenuations `[mu_O, mu_R]` (1/m, infinite for a
    /// static obstacle), and each entry's complement is the transmittance
    /// `exp(-chord * mu)`.
    ChordMean,
}

impl Aggregation {
    /// The aggregation an objective asks for.
    pub fn of(objective: &Objective) -> Self {
        match (objective.model, objective.aggregate) {
            (Model::Consistent, _) => Aggregation::ChordMean,
            (Model::Paper, Aggregate::Union) => Aggregation::Union,
            (Model::Paper, Aggregate::Mean) => Aggregation::Mean,
        }
    }
}

/// One sensor's view of every cell, in cell order.
///
/// Cells the sensor does not see hold the neutral values of the fusion [20]
/// (`p_ga = 1`, `p_vda = 0`), so that the fusion can multiply over every
/// sensor without consulting `seen`, and a cell no sensor sees ends up as
/// fixed dark area [21] (`P_GA = 1`, `P_VDA = 0`) by construction. Under
/// the consistent model a partly seen cell mixes its chord-weighted mean
/// with those neutral values by its volume fraction in view.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorCells {
    /// P_GA^s(C) for seen cells, 1 for unseen ones.
    pub p_ga: Vec<f64>,
    /// P_VDA^s(C) for seen cells, 0 for unseen ones.
    pub p_vda: Vec<f64>,
    /// E^s(C): the cell is in at least one slice of this sensor (and, under
    /// the consistent model, has part of its volume in view).
    pub seen: Vec<bool>,
    /// The fraction of the cell's volume this sensor sees, as it entered
    /// `p_ga` and `p_vda`: 0 or 1 under the paper's model (E^s), the
    /// volume fraction in view under the consistent one (0 for a cell no
    /// ray crosses).
    pub view: Vec<f32>,
}

impl SensorCells {
    pub fn n_cells(&self) -> usize {
        self.seen.len()
    }

    /// Bytes held, for the cache's accounting.
    pub fn bytes(&self) -> usize {
        self.seen.len() * crate::limits::SENSOR_CELLS_BYTES
    }
}

/// Per-cell complements `[1 - P_O(C), 1 - P_R(C)]`, the values the paper's
/// model gathers (one 16-byte load per entry).
pub fn complements(p_obstacle: &[f64], p_robot: &[f64]) -> Vec<[f64; 2]> {
    p_obstacle
        .iter()
        .zip(p_robot)
        .map(|(o, r)| [1.0 - o, 1.0 - r])
        .collect()
}

/// Per-cell attenuations `[mu_O(C), mu_R(C)]`, the values the consistent
/// model gathers.
pub fn attenuations(mu_obstacle: &[f64], mu_robot: &[f64]) -> Vec<[f64; 2]> {
    mu_obstacle
        .iter()
        .zip(mu_robot)
        .map(|(o, r)| [*o, *r])
        .collect()
}

/// The widest group of conditions one pass carries side by side: a cell's
/// values of four conditions fill one 64-byte cache line.
pub const MAX_LANES: usize = 4;

/// What the pass gathers per cell, for one set of cell values or for
/// several (the operating conditions of a scenario, each with its own
/// priors), side by side: sets are cut into groups of at most
/// `MAX_LANES`, and within a group the values of a cell are adjacent (set
/// `k` of cell `c` at `c * width + k`). One load of a cell's values and
/// one or two cache lines of its accumulators then serve every set of the
/// group.
#[derive(Debug, Clone)]
pub struct CellValues<'a> {
    n_cells: usize,
    n_sets: usize,
    groups: Vec<Group<'a>>,
}

/// One group of sets (see `CellValues`).
#[derive(Debug, Clone)]
struct Group<'a> {
    width: usize,
    values: std::borrow::Cow<'a, [[f64; 2]]>,
}

impl Group<'_> {
    /// Every set's values of `cell` (`L` is the group's width).
    #[inline(always)]
    fn values<const L: usize>(&self, cell: u32) -> &[[f64; 2]] {
        let i = cell as usize * L;
        &self.values[i..i + L]
    }
}

/// Whether a cell's values are the same, bit for bit, in every set.
#[inline(always)]
fn uniform(cell_values: &[[f64; 2]]) -> bool {
    let [o, r] = cell_values[0];
    cell_values[1..]
        .iter()
        .all(|v| v[0].to_bits() == o.to_bits() && v[1].to_bits() == r.to_bits())
}

impl<'a> CellValues<'a> {
    /// One set, borrowed (no copy).
    pub fn single(values: &'a [[f64; 2]]) -> Self {
        CellValues {
            n_cells: values.len(),
            n_sets: 1,
            groups: vec![Group {
                width: 1,
                values: std::borrow::Cow::Borrowed(values),
            }],
        }
    }

    /// Several sets of the same length, side by side per cell (one copy,
    /// made once per evaluator).
    pub fn interleave(sets: &[&[[f64; 2]]]) -> Result<CellValues<'static>, String> {
        let n_cells = sets.first().map_or(0, |s| s.len());
        if sets.iter().any(|s| s.len() != n_cells) {
            return Err("the conditions' cell values differ in length".into());
        }
        let groups = sets
            .chunks(MAX_LANES)
            .map(|group| {
                let mut values = Vec::with_capacity(n_cells * group.len());
                for c in 0..n_cells {
                    values.extend(group.iter().map(|set| set[c]));
                }
                Group {
                    width: group.len(),
                    values: std::borrow::Cow::Owned(values),
                }
            })
            .collect();
        Ok(CellValues {
            n_cells,
            n_sets: sets.len(),
            groups,
        })
    }

    pub fn n_cells(&self) -> usize {
        self.n_cells
    }

    pub fn n_sets(&self) -> usize {
        self.n_sets
    }

    /// Set `k`'s values, in cell order (a copy unless it is alone in its
    /// group).
    pub fn set(&self, k: usize) -> Option<std::borrow::Cow<'_, [[f64; 2]]>> {
        let group = self.groups.get(k / MAX_LANES)?;
        let lane = k % MAX_LANES;
        match (lane, group.width) {
            (lane, width) if lane >= width => None,
            (_, 1) => Some(std::borrow::Cow::Borrowed(group.values.as_ref())),
            (lane, width) => Some(std::borrow::Cow::Owned(
                group
                    .values
                    .iter()
                    .skip(lane)
                    .step_by(width)
                    .copied()
                    .collect(),
            )),
        }
    }
}

/// Bytes per cell of one chunk's accumulators for `n_sets` sets (the
/// front end's memory estimate uses this): per group a weight, and per
/// set two sums or products, f64 each.
pub const fn accumulator_bytes(n_sets: usize) -> usize {
    8 * (n_sets.div_ceil(MAX_LANES) + 2 * n_sets)
}

// The memory estimate of the front end counts accumulators of this size
// for one set.
const _: () = assert!(accumulator_bytes(1) == crate::limits::ACCUMULATOR_BYTES);

/// The per-entry and per-cell arithmetic of one aggregation, as a type, so
/// that each hot loop is compiled for one of them. A cell's accumulator is
/// the weight of the slices that hold it (their number, or the sum of
/// their chords) and, per set, the products of `1 - P` for the union, the
/// sums of `P` for the mean, the sums of `chord * P` for the chord mean.
trait Rule: Copy + Send + Sync {
    /// The accumulators' starting value.
    const NEUTRAL: f64;
    /// The entry's chord, when the rule uses it (else not even loaded).
    #[inline(always)]
    fn chord(_chords: &[f64], _e: usize) -> f64 {
        0.0
    }
    /// The entry's complements `(1 - o, 1 - r)` from its cell's values
    /// (the paper's rules gather the complements themselves).
    #[inline(always)]
    fn complement(values: [f64; 2], _chord_m: f64) -> [f64; 2] {
        values
    }
    /// What the entry adds to its cell's weight.
    #[inline(always)]
    fn weight(_chord_m: f64) -> f64 {
        1.0
    }
    /// The complements of `L` sets' values of one entry (the sets of a
    /// group). The chord-weighted rule evaluates them side by side.
    #[inline(always)]
    fn complements<const L: usize>(values: &[[f64; 2]], chord_m: f64) -> [[f64; 2]; L] {
        std::array::from_fn(|k| Self::complement(values[k], chord_m))
    }
    /// The accumulator after one more entry of probability `p`.
    fn scatter(accumulated: f64, p: f64, chord_m: f64) -> f64;
    /// Chunks' accumulators add up (the union overrides this: they multiply).
    #[inline(always)]
    fn merge(total: f64, a: f64) -> f64 {
        total + a
    }
}

#[derive(Clone, Copy)]
struct UnionRule;
#[derive(Clone, Copy)]
struct MeanRule;
#[derive(Clone, Copy)]
struct ChordRule;

impl Rule for UnionRule {
    const NEUTRAL: f64 = 1.0;
    #[inline(always)]
    fn scatter(accumulated: f64, p: f64, _: f64) -> f64 {
        accumulated * (1.0 - p)
    }
    #[inline(always)]
    fn merge(total: f64, a: f64) -> f64 {
        total * a
    }
}

impl Rule for MeanRule {
    const NEUTRAL: f64 = 0.0;
    #[inline(always)]
    fn scatter(accumulated: f64, p: f64, _: f64) -> f64 {
        accumulated + p
    }
}

impl Rule for ChordRule {
    const NEUTRAL: f64 = 0.0;
    #[inline(always)]
    fn chord(chords: &[f64], e: usize) -> f64 {
        chords[e]
    }
    #[inline(always)]
    fn complement(mu: [f64; 2], chord_m: f64) -> [f64; 2] {
        // Most cells of a scene hold neither operator nor robot; their
        // transmittance is exactly 1 (as the polynomial would give).
        if mu[0] == 0.0 && mu[1] == 0.0 {
            return [1.0, 1.0];
        }
        transmittance_pair([chord_m * mu[0], chord_m * mu[1]])
    }
    #[inline(always)]
    fn complements<const L: usize>(mu: &[[f64; 2]], chord_m: f64) -> [[f64; 2]; L] {
        let x: [[f64; 2]; L] = std::array::from_fn(|k| [chord_m * mu[k][0], chord_m * mu[k][1]]);
        // Nearly always every depth is short: then every lane's polynomial
        // at once, the operations of `transmittance_pair`'s (so its bits);
        // else each set as one set alone would (false for a NaN).
        let short = x.iter().fold(true, |all, p| {
            all & (p[0] < SHORT_LIMIT) & (p[1] < SHORT_LIMIT)
        });
        if short {
            std::array::from_fn(|k| [short_transmittance(x[k][0]), short_transmittance(x[k][1])])
        } else {
            std::array::from_fn(|k| Self::complement(mu[k], chord_m))
        }
    }
    #[inline(always)]
    fn weight(chord_m: f64) -> f64 {
        chord_m
    }
    #[inline(always)]
    fn scatter(accumulated: f64, p: f64, chord_m: f64) -> f64 {
        accumulated + chord_m * p
    }
}

/// One group's accumulators in one chunk, for cells `first_cell..`: per
/// cell `1 + 2 * width` values, the weight then each set's `(ga, vda)`.
struct ChunkAccumulators {
    first_cell: usize,
    width: usize,
    cells: Vec<f64>,
}

impl ChunkAccumulators {
    fn new<R: Rule>(first_cell: usize, span: usize, width: usize) -> Self {
        let mut record = vec![R::NEUTRAL; 1 + 2 * width];
        record[0] = 0.0;
        ChunkAccumulators {
            first_cell,
            width,
            cells: record.repeat(span),
        }
    }

    /// The accumulators of `cell` (the weight, then each set's `(ga,
    /// vda)`), if this chunk holds it.
    #[inline(always)]
    fn of(&self, cell: usize) -> Option<&[f64]> {
        let stride = 1 + 2 * self.width;
        let i = cell.checked_sub(self.first_cell)?;
        self.cells.get(i * stride..(i + 1) * stride)
    }

    /// The accumulators of `cell`, which the chunk must hold.
    #[inline(always)]
    fn record<const L: usize>(&mut self, cell: u32) -> &mut [f64] {
        let stride = 1 + 2 * L;
        let i = (cell as usize - self.first_cell) * stride;
        &mut self.cells[i..i + stride]
    }
}

/// Computes one sensor's per-cell probabilities from its incidence.
/// `values` holds, per cell, what `aggregation` gathers (`complements` for
/// the paper's model, `attenuations` for the consistent one) and must have
/// `incidence.n_cells` entries. `view` is the sensor's volume fraction in
/// view per cell (the consistent model; `None`: 1 wherever a ray crosses).
pub fn sensor_cells(
    incidence: &Incidence,
    kind: SensorKind,
    values: &[[f64; 2]],
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> Result<SensorCells, String> {
    sensor_cells_in_chunks(
        incidence,
        kind,
        &CellValues::single(values),
        aggregation,
        view,
        CHUNKS,
    )?
    .pop()
    .ok_or_else(|| "no set of cell values".to_string())
}

/// `sensor_cells` for every set of `values` (one result per set, in
/// order) and another number of chunks (for the benchmark that chose
/// `CHUNKS`; the bits of the result depend on it).
pub fn sensor_cells_in_chunks(
    incidence: &Incidence,
    kind: SensorKind,
    values: &CellValues,
    aggregation: Aggregation,
    view: Option<&[f32]>,
    n_chunks: usize,
) -> Result<Vec<SensorCells>, String> {
    check_structure(incidence, values.n_cells())?;
    check_view(view, values.n_cells())?;
    let n_chunks = n_chunks.max(1);
    let bounds = chunk_bounds(
        incidence.width as usize,
        incidence.height as usize,
        n_chunks,
    );
    let source = Stored(incidence);
    let chunks: Vec<Vec<ChunkAccumulators>> = bounds
        .par_windows(2)
        .map(|w| {
            let entries = incidence.pixel_ptr[w[0]] as usize..incidence.pixel_ptr[w[1]] as usize;
            let cells = &incidence.cells[entries];
            let (first_cell, last_cell) = match cells.is_empty() {
                true => (0, 0),
                false => index_range(cells),
            };
            if last_cell >= values.n_cells() {
                return Err(format!(
                    "cell index {last_cell} is outside the grid of {} cells",
                    values.n_cells()
                ));
            }
            let span = if cells.is_empty() {
                0
            } else {
                last_cell - first_cell + 1
            };
            Ok(scatter_chunk(
                &source,
                kind,
                values,
                aggregation,
                w[0]..w[1],
                first_cell,
                span,
            ))
        })
        .collect::<Result<_, String>>()?;
    Ok(merge_groups(&chunks, values, aggregation, view))
}

/// The fused pass: one sensor's per-cell probabilities straight from its
/// pose, lowering each pixel as the pass reaches it and never storing the
/// incidence (38 million entries, 600 MB, for a 640 x 480 sensor over the
/// paper's grid). The same chunks, the same pixel order and the same
/// operations as `sensor_cells` over `lower_sensor`'s incidence, so the
/// same bits (tested).
pub fn sensor_cells_lowered(
    lowering: &PixelLowering,
    kind: SensorKind,
    values: &[[f64; 2]],
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> Result<SensorCells, String> {
    sensor_cells_lowered_multi(
        lowering,
        kind,
        &CellValues::single(values),
        aggregation,
        view,
    )?
    .pop()
    .ok_or_else(|| "no set of cell values".to_string())
}

/// The fused pass for every set of `values` at once (the operating
/// conditions of a scenario): each pixel is lowered once, and each of its
/// entries serves every set of a group from one load of the cell's values
/// and one cache line of its accumulators. Per set, the same chunks,
/// pixel order and operations as `sensor_cells_lowered` with that set
/// alone, so the same bits (tested).
pub fn sensor_cells_lowered_multi(
    lowering: &PixelLowering,
    kind: SensorKind,
    values: &CellValues,
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> Result<Vec<SensorCells>, String> {
    if values.n_sets() == 0 {
        return Ok(Vec::new());
    }
    let n_cells = values.n_cells();
    if n_cells > u32::MAX as usize {
        return Err(format!(
            "{n_cells} cells cannot be indexed (at most 2^32 - 1)"
        ));
    }
    if lowering.n_cells() != n_cells {
        return Err(format!(
            "the sensor is lowered over {} cells, the grid has {n_cells}",
            lowering.n_cells()
        ));
    }
    check_view(view, n_cells)?;
    let width = lowering.width();
    let height = lowering.n_pixels().checked_div(width).unwrap_or(0);
    let bounds = chunk_bounds(width, height, CHUNKS);
    let source = Lowered(lowering);
    let chunks: Vec<Vec<ChunkAccumulators>> = bounds
        .par_windows(2)
        .map(|w| scatter_chunk(&source, kind, values, aggregation, w[0]..w[1], 0, n_cells))
        .collect();
    Ok(merge_groups(&chunks, values, aggregation, view))
}

fn check_view(view: Option<&[f32]>, n_cells: usize) -> Result<(), String> {
    match view {
        Some(v) if v.len() != n_cells => Err(format!(
            "the view fractions cover {} cells, the grid has {n_cells}",
            v.len()
        )),
        _ => Ok(()),
    }
}

/// Where a chunk's pixels' entries come from: a stored incidence, or a
/// sensor pose lowered on the fly. Pixels are loaded `group()` at a time
/// into buffers; two buffers are live at once (the depth pass walks two
/// pixels in lock-step).
trait Source: Sync {
    type Buffers;
    fn buffers(&self) -> Self::Buffers;
    fn group(&self) -> usize;
    /// Makes pixels `first..first + n` (`n <= group()`) available.
    fn load(&self, buffers: &mut Self::Buffers, first: usize, n: usize);
    /// The entries of pixel `first + l` of the last load.
    fn get<'b>(&'b self, buffers: &'b Self::Buffers, l: usize) -> PixelEntries<'b>;
}

struct Stored<'a>(&'a Incidence);

impl Source for Stored<'_> {
    type Buffers = usize;

    fn buffers(&self) -> usize {
        0
    }

    fn group(&self) -> usize {
        LANES
    }

    fn load(&self, first_pixel: &mut usize, first: usize, _n: usize) {
        *first_pixel = first;
    }

    fn get<'b>(&'b self, first_pixel: &'b usize, l: usize) -> PixelEntries<'b> {
        let range = self.0.pixel_entries(first_pixel + l);
        PixelEntries {
            cells: &self.0.cells[range.clone()],
            bins: &self.0.bins[range.clone()],
            chords: &self.0.chords[range],
        }
    }
}

struct Lowered<'a, 'g>(&'a PixelLowering<'g>);

impl Source for Lowered<'_, '_> {
    type Buffers = PixelBuffers;

    fn buffers(&self) -> PixelBuffers {
        self.0.buffers()
    }

    fn group(&self) -> usize {
        self.0.group()
    }

    fn load(&self, buffers: &mut PixelBuffers, first: usize, n: usize) {
        self.0.lower(first, n, buffers);
    }

    fn get<'b>(&'b self, buffers: &'b PixelBuffers, l: usize) -> PixelEntries<'b> {
        buffers.get(l)
    }
}

/// The structural promises of `Incidence` that the pass relies on, checked
/// cheaply (per pixel, not per entry; cell indices are checked per chunk),
/// so that a malformed incidence is an error, not a panic.
fn check_structure(incidence: &Incidence, n_cells: usize) -> Result<(), String> {
    let n_pixels = incidence.n_pixels();
    let ptr = &incidence.pixel_ptr;
    if incidence.n_cells != n_cells {
        return Err(format!(
            "the incidence has {} cells, the grid {n_cells}",
            incidence.n_cells
        ));
    }
    if ptr.len() != n_pixels + 1 || ptr[0] != 0 || ptr[n_pixels] != incidence.cells.len() as u64 {
        return Err("the pixel pointers do not span the entries".into());
    }
    if incidence.bins.len() != incidence.cells.len()
        || incidence.chords.len() != incidence.cells.len()
        || ptr.windows(2).any(|w| w[0] > w[1])
    {
        return Err(
            "the pixel pointers decrease or the bins or chords do not match the cells".into(),
        );
    }
    Ok(())
}

/// Pixel boundaries of `n_chunks` chunks of whole image rows, as equal as
/// rows allow. They depend only on the image size, never on the thread
/// pool, nor on the entries: the fused pass (`sensor_cells_lowered`) must
/// cut the image where the pass over a stored incidence does, before any
/// entry exists, for the two to give the same bits.
fn chunk_bounds(width: usize, height: usize, n_chunks: usize) -> Vec<usize> {
    (0..=n_chunks)
        .map(|c| height * c / n_chunks * width)
        .collect()
}

/// The smallest and largest cell index of a non-empty list, with eight
/// independent lanes so that the compiler vectorises the scan (two plain
/// `min`/`max` scans are serial chains, measured at a sixth of the pass).
fn index_range(cells: &[u32]) -> (usize, usize) {
    let mut lo = [u32::MAX; 8];
    let mut hi = [0u32; 8];
    let lanes = cells.chunks_exact(8);
    let rest = lanes.remainder();
    for chunk in lanes {
        for k in 0..8 {
            lo[k] = lo[k].min(chunk[k]);
            hi[k] = hi[k].max(chunk[k]);
        }
    }
    let lo = rest.iter().chain(&lo).copied().min().unwrap_or(u32::MAX);
    let hi = rest.iter().chain(&hi).copied().max().unwrap_or(0);
    (lo as usize, hi as usize)
}

/// Runs the per-pixel pass over `pixels` and accumulates into buffers for
/// the cells `first_cell..first_cell + span` (which must hold every cell
/// these pixels touch), one buffer per group of `values`.
fn scatter_chunk<S: Source>(
    source: &S,
    kind: SensorKind,
    values: &CellValues,
    aggregation: Aggregation,
    pixels: std::ops::Range<usize>,
    first_cell: usize,
    span: usize,
) -> Vec<ChunkAccumulators> {
    match aggregation {
        Aggregation::Union => {
            scatter_chunk_with::<S, UnionRule>(source, kind, values, pixels, first_cell, span)
        }
        Aggregation::Mean => {
            scatter_chunk_with::<S, MeanRule>(source, kind, values, pixels, first_cell, span)
        }
        Aggregation::ChordMean => {
            scatter_chunk_with::<S, ChordRule>(source, kind, values, pixels, first_cell, span)
        }
    }
}

/// Calls `$run::<.., $l>` with the group's width as the const `$l` (groups
/// hold 1 to `MAX_LANES` sets, by construction of `CellValues`).
macro_rules! with_width {
    ($width:expr, $run:ident :: < $($t:ty),* > ( $($arg:expr),* $(,)? )) => {
        match $width {
            1 => $run::<$($t,)* 1>($($arg),*),
            2 => $run::<$($t,)* 2>($($arg),*),
            3 => $run::<$($t,)* 3>($($arg),*),
            _ => $run::<$($t,)* 4>($($arg),*),
        }
    };
}

/// The accumulators of one chunk, one buffer per group of sets.
fn scatter_chunk_with<S: Source, R: Rule>(
    source: &S,
    kind: SensorKind,
    values: &CellValues,
    pixels: std::ops::Range<usize>,
    first_cell: usize,
    span: usize,
) -> Vec<ChunkAccumulators> {
    let mut accs: Vec<ChunkAccumulators> = values
        .groups
        .iter()
        .map(|g| ChunkAccumulators::new::<R>(first_cell, span, g.width))
        .collect();
    if span == 0 {
        return accs;
    }
    match kind {
        SensorKind::Depth => depth_pixels::<S, R>(source, pixels, values, &mut accs),
        SensorKind::Presence => {
            let mut buffers = source.buffers();
            let mut scratch: Vec<PresenceScratch> = values
                .groups
                .iter()
                .map(|g| PresenceScratch::new(g.width))
                .collect();
            let mut p = pixels.start;
            while p < pixels.end {
                let n = source.group().min(pixels.end - p);
                source.load(&mut buffers, p, n);
                for ((group, acc), scratch) in
                    values.groups.iter().zip(accs.iter_mut()).zip(&mut scratch)
                {
                    with_width!(
                        group.width,
                        presence_pixels_any::<S, R>(source, &buffers, n, group, acc, scratch)
                    );
                }
                p += n;
            }
        }
    }
    accs
}

/// Adds one entry that is the same in every set of the group (`p` its
/// slice's `(P_GA, P_VDA)`) to its cell's accumulators.
#[inline(always)]
fn scatter_shared<R: Rule, const L: usize>(
    acc: &mut ChunkAccumulators,
    cell: u32,
    p: [f64; 2],
    chord: f64,
) {
    let record = acc.record::<L>(cell);
    record[0] += R::weight(chord);
    for k in 0..L {
        record[1 + 2 * k] = R::scatter(record[1 + 2 * k], p[0], chord);
        record[2 + 2 * k] = R::scatter(record[2 + 2 * k], p[1], chord);
    }
}

/// Adds one entry with each set's own `(P_GA, P_VDA)` to its cell's
/// accumulators.
#[inline(always)]
fn scatter_each<R: Rule, const L: usize>(
    acc: &mut ChunkAccumulators,
    cell: u32,
    p: &[[f64; 2]; L],
    chord: f64,
) {
    let record = acc.record::<L>(cell);
    record[0] += R::weight(chord);
    for (k, p) in p.iter().enumerate() {
        record[1 + 2 * k] = R::scatter(record[1 + 2 * k], p[0], chord);
        record[2 + 2 * k] = R::scatter(record[2 + 2 * k], p[1], chord);
    }
}

/// Depth sensor: the recurrence is causal along the ray, so one streaming
/// pass per pixel computes and scatters each entry in turn. Each entry
/// decides without a branch whether it starts a new slice (then the state
/// folds in the finished slice's complements) and takes its slice's
/// probabilities from the state.
///
/// That makes each pixel one long chain of dependent multiplications, so
/// two pixels far apart in the chunk (one from each half, whose cells
/// rarely coincide) are stepped in lock-step: the processor overlaps the
/// two chains.
///
/// Each loaded group of pixels serves every group of sets in turn, so the
/// walk is done once.
fn depth_pixels<S: Source, R: Rule>(
    source: &S,
    pixels: std::ops::Range<usize>,
    values: &CellValues,
    accs: &mut [ChunkAccumulators],
) {
    let half = pixels.len() / 2;
    let (mut first, mut second) = (source.buffers(), source.buffers());
    let mut k = 0;
    while k < half {
        let n = source.group().min(half - k);
        source.load(&mut first, pixels.start + k, n);
        source.load(&mut second, pixels.start + half + k, n);
        for (group, acc) in values.groups.iter().zip(accs.iter_mut()) {
            with_width!(
                group.width,
                depth_pairs_any::<S, R>(source, &first, &second, n, group, acc)
            );
        }
        k += n;
    }
    if pixels.len() % 2 == 1 {
        source.load(&mut first, pixels.end - 1, 1);
        for (group, acc) in values.groups.iter().zip(accs.iter_mut()) {
            with_width!(group.width, depth_last::<S, R>(source, &first, group, acc));
        }
    }
}

/// `$any::<S, R, L>(..)` calls `$plain` with the same arguments, through
/// `$avx2`, a copy compiled for AVX2, for several sets when the processor
/// has it (the sets of a group then share the lanes of a 256-bit vector;
/// without fused multiply-adds, so the same bits).
macro_rules! avx2_for_sets {
    ($any:ident, $avx2:ident, $plain:ident, ($($arg:ident: $ty:ty),* $(,)?)) => {
        #[inline(always)]
        fn $any<S: Source, R: Rule, const L: usize>($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if L > 1 && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the processor has AVX2 (checked just above).
                unsafe { $avx2::<S, R, L>($($arg),*) };
                return;
            }
            $plain::<S, R, L>($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2<S: Source, R: Rule, const L: usize>($($arg: $ty),*) {
            $plain::<S, R, L>($($arg),*)
        }
    };
}

avx2_for_sets!(
    depth_pairs_any,
    depth_pairs_avx2,
    depth_pairs,
    (
        source: &S,
        first: &S::Buffers,
        second: &S::Buffers,
        n: usize,
        group: &Group,
        acc: &mut ChunkAccumulators,
    )
);

avx2_for_sets!(
    presence_pixels_any,
    presence_pixels_avx2,
    presence_pixels,
    (
        source: &S,
        buffers: &S::Buffers,
        n: usize,
        group: &Group,
        acc: &mut ChunkAccumulators,
        scratch: &mut PresenceScratch,
    )
);

/// The `n` loaded pixel pairs of `depth_pixels`, for one group of `L` sets.
#[inline(always)]
fn depth_pairs<S: Source, R: Rule, const L: usize>(
    source: &S,
    first: &S::Buffers,
    second: &S::Buffers,
    n: usize,
    group: &Group,
    acc: &mut ChunkAccumulators,
) {
    for l in 0..n {
        let mut a = DepthCursor::<L>::new(source.get(first, l));
        let mut b = DepthCursor::<L>::new(source.get(second, l));
        let common = a.pixel.cells.len().min(b.pixel.cells.len());
        for e in 0..common {
            a.step::<R>(e, group, acc);
            b.step::<R>(e, group, acc);
        }
        for e in common..a.pixel.cells.len() {
            a.step::<R>(e, group, acc);
        }
        for e in common..b.pixel.cells.len() {
            b.step::<R>(e, group, acc);
        }
    }
}

/// The odd last pixel of `depth_pixels`, for one group of `L` sets.
fn depth_last<S: Source, R: Rule, const L: usize>(
    source: &S,
    first: &S::Buffers,
    group: &Group,
    acc: &mut ChunkAccumulators,
) {
    let mut last = DepthCursor::<L>::new(source.get(first, 0));
    for e in 0..last.pixel.cells.len() {
        last.step::<R>(e, group, acc);
    }
}

/// The streaming state of one depth pixel, per set of the group.
///
/// Until the ray meets a cell whose values differ between the sets, every
/// set's state is the same, bit for bit: only the first set's is
/// computed, and its probabilities go to every set.
struct DepthCursor<'a, const L: usize> {
    pixel: PixelEntries<'a>,
    /// The state shared by every set, until the sets part.
    ray: DepthRay,
    current_bin: u32,
    /// Complements of the slice being read, over its entries so far.
    slice_q: [f64; 2],
    /// The ray has met a cell whose values differ between sets: from then
    /// on each set's state is in `lanes`.
    diverged: bool,
    lanes: Lanes<L>,
}

/// The depth recurrences of `L` sets' rays side by side, one array per
/// running product (as `DepthRay` holds them, and the slice's complements),
/// so that the compiler can put the sets in the lanes of one vector.
#[derive(Clone, Copy)]
struct Lanes<const L: usize> {
    no_robot: [f64; L],
    no_obstacle: [f64; L],
    no_onr: [f64; L],
    no_rno: [f64; L],
    q_o: [f64; L],
    q_r: [f64; L],
}

impl<const L: usize> Lanes<L> {
    /// Every set at the shared state.
    #[inline(always)]
    fn from_shared(ray: &DepthRay, slice_q: [f64; 2]) -> Self {
        let [no_robot, no_obstacle, no_onr, no_rno] = ray.parts();
        Lanes {
            no_robot: [no_robot; L],
            no_obstacle: [no_obstacle; L],
            no_onr: [no_onr; L],
            no_rno: [no_rno; L],
            q_o: [slice_q[0]; L],
            q_r: [slice_q[1]; L],
        }
    }

    /// `DepthCursor::shared_step` for every set: the same operations in
    /// the same order per set (`DepthRay::after` and `select`), so each
    /// set's bits are those of the set alone.
    #[inline(always)]
    fn step<R: Rule>(
        &mut self,
        starts_slice: bool,
        values: &[[f64; 2]],
        chord: f64,
    ) -> [[f64; 2]; L] {
        for k in 0..L {
            let p_onr = (1.0 - self.q_o[k]) * self.no_robot[k];
            let p_rno = (1.0 - self.q_r[k]) * self.no_obstacle[k];
            let no_onr = self.no_onr[k] * (1.0 - p_onr);
            let no_rno = self.no_rno[k] * (1.0 - p_rno);
            let no_robot = self.no_robot[k] * self.q_r[k];
            let no_obstacle = self.no_obstacle[k] * self.q_o[k];
            self.no_onr[k] = select(starts_slice, no_onr, self.no_onr[k]);
            self.no_rno[k] = select(starts_slice, no_rno, self.no_rno[k]);
            self.no_robot[k] = select(starts_slice, no_robot, self.no_robot[k]);
            self.no_obstacle[k] = select(starts_slice, no_obstacle, self.no_obstacle[k]);
            self.q_o[k] = select(starts_slice, 1.0, self.q_o[k]);
            self.q_r[k] = select(starts_slice, 1.0, self.q_r[k]);
        }
        let q = R::complements::<L>(values, chord);
        for (k, q) in q.iter().enumerate() {
            self.q_o[k] *= q[0];
            self.q_r[k] *= q[1];
        }
        std::array::from_fn(|k| [1.0 - self.no_onr[k], 1.0 - self.no_rno[k]])
    }
}

impl<'a, const L: usize> DepthCursor<'a, L> {
    fn new(pixel: PixelEntries<'a>) -> Self {
        let current_bin = pixel.bins.first().copied().unwrap_or(0);
        DepthCursor {
            pixel,
            ray: DepthRay::default(),
            current_bin,
            slice_q: [1.0, 1.0],
            diverged: false,
            lanes: Lanes::from_shared(&DepthRay::default(), [1.0, 1.0]),
        }
    }

    /// Processes entry `e` (entries must come in order, each once).
    #[inline(always)]
    fn step<R: Rule>(&mut self, e: usize, group: &Group, acc: &mut ChunkAccumulators) {
        let (cell, bin) = (self.pixel.cells[e], self.pixel.bins[e]);
        let chord = R::chord(self.pixel.chords, e);
        let starts_slice = bin != self.current_bin;
        self.current_bin = bin;
        let values = group.values::<L>(cell);
        // (`L == 1` is known when compiling: one set has no branch here.)
        if L == 1 || !self.diverged {
            if L == 1 || uniform(values) {
                let p = self.shared_step::<R>(starts_slice, values[0], chord);
                scatter_shared::<R, L>(acc, cell, p, chord);
                return;
            }
            // From here on the sets part, each from the shared state.
            self.diverged = true;
            self.lanes = Lanes::from_shared(&self.ray, self.slice_q);
        }
        let p = self.lanes.step::<R>(starts_slice, values, chord);
        scatter_each::<R, L>(acc, cell, &p, chord);
    }

    /// The shared state's step: the state before the entry's slice, then
    /// the entry's complements folded into the slice; returns the slice's
    /// `(P_GA, P_VDA)`.
    #[inline(always)]
    fn shared_step<R: Rule>(
        &mut self,
        starts_slice: bool,
        cell_values: [f64; 2],
        chord: f64,
    ) -> [f64; 2] {
        let (ray, slice_q) = (&mut self.ray, &mut self.slice_q);
        *ray = ray.select(starts_slice, ray.after(slice_q[0], slice_q[1]));
        slice_q[0] = select(starts_slice, 1.0, slice_q[0]);
        slice_q[1] = select(starts_slice, 1.0, slice_q[1]);
        let q = R::complement(cell_values, chord);
        slice_q[0] *= q[0];
        slice_q[1] *= q[1];
        [ray.p_ga(), ray.p_vda()]
    }
}

/// Reused per-chunk buffers of the presence pass (one entry per slice),
/// per set of a group.
struct PresenceScratch {
    clear_of_obstacle: Vec<Vec<f64>>,
    clear_of_robot: Vec<Vec<f64>>,
    suffix: Vec<[f64; 2]>,
    p_ga: Vec<Vec<f64>>,
    p_vda: Vec<Vec<f64>>,
}

impl PresenceScratch {
    fn new(width: usize) -> Self {
        PresenceScratch {
            clear_of_obstacle: vec![Vec::new(); width],
            clear_of_robot: vec![Vec::new(); width],
            suffix: Vec::new(),
            p_ga: vec![Vec::new(); width],
            p_vda: vec![Vec::new(); width],
        }
    }
}

/// The `n` loaded pixels of a presence sensor, for one group of `L` sets.
#[inline(always)]
fn presence_pixels<S: Source, R: Rule, const L: usize>(
    source: &S,
    buffers: &S::Buffers,
    n: usize,
    group: &Group,
    acc: &mut ChunkAccumulators,
    scratch: &mut PresenceScratch,
) {
    for l in 0..n {
        let pixel = source.get(buffers, l);
        // A ray that meets no cell where the sets differ is the same ray
        // in every set: computed once.
        match L > 1 && pixel.cells.iter().any(|&c| !uniform(group.values::<L>(c))) {
            false => presence_pixel::<R, L, 1>(pixel, group, acc, scratch),
            true => presence_pixel::<R, L, L>(pixel, group, acc, scratch),
        }
    }
}

/// Presence sensor: every slice depends on the whole ray (up to the first
/// wall), so the slice priors are computed first, then the equations, then
/// the scatter. As in `depth_pixels`, slice boundaries are found without
/// branches. `M` is the number of sets computed: 1 when the ray is the
/// same in all `L` sets of the group, else `L`.
#[inline(always)]
fn presence_pixel<R: Rule, const L: usize, const M: usize>(
    pixel: PixelEntries<'_>,
    group: &Group,
    acc: &mut ChunkAccumulators,
    scratch: &mut PresenceScratch,
) {
    let PixelEntries {
        cells,
        bins,
        chords,
    } = pixel;
    let Some(&first_bin) = bins.first() else {
        return;
    };
    // At most one slice per entry.
    let capacity = cells.len();
    for k in 0..M {
        scratch.clear_of_obstacle[k].resize(capacity, 1.0);
        scratch.clear_of_robot[k].resize(capacity, 1.0);
        scratch.p_ga[k].resize(capacity, 0.0);
        scratch.p_vda[k].resize(capacity, 0.0);
    }
    scratch.suffix.resize(capacity, [1.0, 1.0]);
    let (q_o, q_r) = (&mut scratch.clear_of_obstacle, &mut scratch.clear_of_robot);
    let mut slice = 0;
    let mut current_bin = first_bin;
    // The running product of the current slice stays in registers and is
    // stored (never reloaded) after every entry: the last store per slice
    // is the slice's product.
    let mut running = [[1.0, 1.0]; M];
    for (e, (&cell, &bin)) in cells.iter().zip(bins).enumerate() {
        let starts_slice = bin != current_bin;
        slice += starts_slice as usize;
        current_bin = bin;
        let values = group.values::<L>(cell);
        let chord = R::chord(chords, e);
        let q = R::complements::<M>(values, chord);
        for (k, q) in q.iter().enumerate() {
            running[k][0] = select(starts_slice, 1.0, running[k][0]) * q[0];
            running[k][1] = select(starts_slice, 1.0, running[k][1]) * q[1];
            q_o[k][slice] = running[k][0];
            q_r[k][slice] = running[k][1];
        }
    }
    let m = slice + 1;
    for k in 0..M {
        presence_ray(
            &q_o[k][..m],
            &q_r[k][..m],
            &mut scratch.suffix[..m],
            &mut scratch.p_ga[k][..m],
            &mut scratch.p_vda[k][..m],
        );
    }
    let mut slice = 0;
    let mut current_bin = first_bin;
    for (e, (&cell, &bin)) in cells.iter().zip(bins).enumerate() {
        slice += (bin != current_bin) as usize;
        current_bin = bin;
        let chord = R::chord(chords, e);
        if M == 1 {
            let p = [scratch.p_ga[0][slice], scratch.p_vda[0][slice]];
            scatter_shared::<R, L>(acc, cell, p, chord);
        } else {
            let p: [[f64; 2]; L] =
                std::array::from_fn(|k| [scratch.p_ga[k % M][slice], scratch.p_vda[k % M][slice]]);
            scatter_each::<R, L>(acc, cell, &p, chord);
        }
    }
}

/// Merges the chunk buffers per cell, in chunk order, into the sensor's
/// per-cell probabilities: one result per set of `values`, in order.
fn merge_groups(
    chunks: &[Vec<ChunkAccumulators>],
    values: &CellValues,
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> Vec<SensorCells> {
    let n_cells = values.n_cells();
    let mut out = Vec::with_capacity(values.n_sets());
    for (g, group) in values.groups.iter().enumerate() {
        let of_group: Vec<&ChunkAccumulators> = chunks.iter().map(|c| &c[g]).collect();
        out.extend(merge(&of_group, group.width, n_cells, aggregation, view));
    }
    out
}

/// One group's merge, by rule.
fn merge(
    chunks: &[&ChunkAccumulators],
    width: usize,
    n_cells: usize,
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> Vec<SensorCells> {
    match aggregation {
        Aggregation::Union => merge_with::<UnionRule>(chunks, width, n_cells, |ga, vda, _, _| {
            (1.0 - ga, 1.0 - vda, 1.0)
        }),
        Aggregation::Mean => {
            merge_with::<MeanRule>(chunks, width, n_cells, |ga, vda, weight, _| {
                (ga / weight, vda / weight, 1.0)
            })
        }
        Aggregation::ChordMean => {
            merge_with::<ChordRule>(chunks, width, n_cells, |ga, vda, weight, cell| {
                let f = view.map_or(1.0, |v| v[cell]);
                let fraction = f64::from(f);
                let mean_ga = ga / weight;
                let mean_vda = vda / weight;
                (
                    fraction * mean_ga + (1.0 - fraction),
                    fraction * mean_vda,
                    f,
                )
            })
        }
    }
}

/// One block of a set's merged output.
struct SetBlock<'a> {
    p_ga: &'a mut [f64],
    p_vda: &'a mut [f64],
}

/// The per-cell merge of one group of `width` sets: sums the chunks'
/// accumulators in chunk order, then `finish(ga, vda, weight, cell)` gives
/// a crossed cell's `(p_ga, p_vda, view)` per set; a cell no ray crosses,
/// or one with no volume in view, keeps the neutral values and is not
/// seen. The weight and the view fraction are the same for every set, so
/// the sets' `seen` and `view` are one computation.
fn merge_with<R: Rule>(
    chunks: &[&ChunkAccumulators],
    width: usize,
    n_cells: usize,
    finish: impl Fn(f64, f64, f64, usize) -> (f64, f64, f32) + Sync,
) -> Vec<SensorCells> {
    let mut p_ga = vec![vec![1.0; n_cells]; width];
    let mut p_vda = vec![vec![0.0; n_cells]; width];
    let mut seen = vec![false; n_cells];
    let mut view = vec![0.0f32; n_cells];
    {
        let mut ga_blocks: Vec<_> = p_ga.iter_mut().map(|v| v.chunks_mut(MERGE_BLOCK)).collect();
        let mut vda_blocks: Vec<_> = p_vda
            .iter_mut()
            .map(|v| v.chunks_mut(MERGE_BLOCK))
            .collect();
        let blocks: Vec<(Vec<SetBlock>, &mut [bool], &mut [f32])> = seen
            .chunks_mut(MERGE_BLOCK)
            .zip(view.chunks_mut(MERGE_BLOCK))
            .map(|(seen, view)| {
                let sets = ga_blocks
                    .iter_mut()
                    .zip(vda_blocks.iter_mut())
                    .filter_map(|(ga, vda)| {
                        Some(SetBlock {
                            p_ga: ga.next()?,
                            p_vda: vda.next()?,
                        })
                    })
                    .collect();
                (sets, seen, view)
            })
            .collect();
        blocks
            .into_par_iter()
            .enumerate()
            .for_each(|(block, (mut sets, seen_out, view_out))| {
                let block_start = block * MERGE_BLOCK;
                let mut totals = vec![[R::NEUTRAL; 2]; width];
                for (offset, (seen, view)) in seen_out.iter_mut().zip(view_out).enumerate() {
                    let cell = block_start + offset;
                    totals.fill([R::NEUTRAL; 2]);
                    let mut weight = 0.0;
                    for chunk in chunks {
                        if let Some(a) = chunk.of(cell) {
                            weight += a[0];
                            for (k, total) in totals.iter_mut().enumerate() {
                                total[0] = R::merge(total[0], a[1 + 2 * k]);
                                total[1] = R::merge(total[1], a[2 + 2 * k]);
                            }
                        }
                    }
                    if weight > 0.0 {
                        for (set, total) in sets.iter_mut().zip(&totals) {
                            let (g, v, f) = finish(total[0], total[1], weight, cell);
                            if f > 0.0 {
                                *seen = true;
                                *view = f;
                                set.p_ga[offset] = g;
                                set.p_vda[offset] = v;
                            }
                        }
                    }
                }
            });
    }
    // The last set takes the shared vectors, the others copies.
    let last = width.saturating_sub(1);
    p_ga.into_iter()
        .zip(p_vda)
        .enumerate()
        .map(|(k, (p_ga, p_vda))| {
            let (seen, view) = match k == last {
                true => (std::mem::take(&mut seen), std::mem::take(&mut view)),
                false => (seen.clone(), view.clone()),
            };
            SensorCells {
                p_ga,
                p_vda,
                seen,
                view,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_by_side_complements_are_each_sets_bit_for_bit() {
        let values = [0.0, 1e-3, 0.02, 0.5, 3.0, 40.0, f64::INFINITY];
        let chords = [0.0, 1e-4, 0.01, 0.03, 0.2];
        let mut k = 0usize;
        for &chord in &chords {
            for _ in 0..40 {
                // Four sets drawn from the values, both channels.
                let mu: [[f64; 2]; 4] = std::array::from_fn(|lane| {
                    let a = values[(k * 7 + lane * 3) % values.len()];
                    let b = values[(k * 5 + lane) % values.len()];
                    [a, b]
                });
                k += 1;
                let together = ChordRule::complements::<4>(&mu, chord);
                for lane in 0..4 {
                    let alone = ChordRule::complement(mu[lane], chord);
                    for c in 0..2 {
                        assert_eq!(
                            together[lane][c].to_bits(),
                            alone[c].to_bits(),
                            "mu {:?} chord {chord}",
                            mu[lane]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn index_range_over_lanes_and_remainder() {
        let cells: Vec<u32> = (0..37).map(|i| (i * 7919 % 101) + 5).collect();
        let expected = (
            *cells.iter().min().unwrap() as usize,
            *cells.iter().max().unwrap() as usize,
        );
        assert_eq!(index_range(&cells), expected);
        assert_eq!(index_range(&[9]), (9, 9));
        assert_eq!(index_range(&[3, 1, 4, 1, 5, 9, 2, 6, 0]), (0, 9));
    }

    #[test]
    fn chunks_are_whole_rows_covering_every_pixel_in_order() {
        for (width, height) in [(5, 7), (640, 480), (3, 1), (4, 2)] {
            for n in 1..9 {
                let bounds = chunk_bounds(width, height, n);
                assert_eq!(bounds.len(), n + 1);
                assert_eq!((bounds[0], bounds[n]), (0, width * height));
                assert!(bounds.windows(2).all(|w| w[0] <= w[1]));
                assert!(bounds.iter().all(|b| b % width == 0));
            }
        }
    }
}
