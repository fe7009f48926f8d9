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
use crate::prob::slices::{DepthRay, presence_ray, select, transmittance_pair};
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

/// One cell's running aggregate within one chunk: products of `1 - P` for
/// the union, sums of `P` for the mean, sums of `chord * P` for the chord
/// mean; and the weight of the slices that hold the cell (their number,
/// or the sum of their chords).
#[derive(Debug, Clone, Copy)]
struct Accumulator {
    ga: f64,
    vda: f64,
    weight: f64,
}

// The memory estimate of the front end counts accumulators of this size.
const _: () = assert!(std::mem::size_of::<Accumulator>() == crate::limits::ACCUMULATOR_BYTES);

/// The per-entry and per-cell arithmetic of one aggregation, as a type, so
/// that each hot loop is compiled for one of them.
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
    fn scatter(a: &mut Accumulator, p_ga: f64, p_vda: f64, chord_m: f64);
    /// Chunks' accumulators add up (the union overrides this: they multiply).
    #[inline(always)]
    fn merge(total: &mut Accumulator, a: &Accumulator) {
        total.ga += a.ga;
        total.vda += a.vda;
        total.weight += a.weight;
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
    fn scatter(a: &mut Accumulator, p_ga: f64, p_vda: f64, _: f64) {
        a.ga *= 1.0 - p_ga;
        a.vda *= 1.0 - p_vda;
        a.weight += 1.0;
    }
    #[inline(always)]
    fn merge(total: &mut Accumulator, a: &Accumulator) {
        total.ga *= a.ga;
        total.vda *= a.vda;
        total.weight += a.weight;
    }
}

impl Rule for MeanRule {
    const NEUTRAL: f64 = 0.0;
    #[inline(always)]
    fn scatter(a: &mut Accumulator, p_ga: f64, p_vda: f64, _: f64) {
        a.ga += p_ga;
        a.vda += p_vda;
        a.weight += 1.0;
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
    fn scatter(a: &mut Accumulator, p_ga: f64, p_vda: f64, chord_m: f64) {
        a.ga += chord_m * p_ga;
        a.vda += chord_m * p_vda;
        a.weight += chord_m;
    }
}

/// The accumulators of one chunk for cells `first_cell..first_cell + len`.
struct ChunkAccumulators {
    first_cell: usize,
    cells: Vec<Accumulator>,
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
    sensor_cells_in_chunks(incidence, kind, values, aggregation, view, CHUNKS)
}

/// `sensor_cells` with another number of chunks (for the benchmark that
/// chose `CHUNKS`; the bits of the result depend on it).
pub fn sensor_cells_in_chunks(
    incidence: &Incidence,
    kind: SensorKind,
    values: &[[f64; 2]],
    aggregation: Aggregation,
    view: Option<&[f32]>,
    n_chunks: usize,
) -> Result<SensorCells, String> {
    check_structure(incidence, values.len())?;
    check_view(view, values.len())?;
    let n_chunks = n_chunks.max(1);
    let bounds = chunk_bounds(
        incidence.width as usize,
        incidence.height as usize,
        n_chunks,
    );
    let source = Stored(incidence);
    let chunks: Vec<ChunkAccumulators> = bounds
        .par_windows(2)
        .map(|w| {
            let entries = incidence.pixel_ptr[w[0]] as usize..incidence.pixel_ptr[w[1]] as usize;
            let cells = &incidence.cells[entries];
            let (first_cell, last_cell) = match cells.is_empty() {
                true => (0, 0),
                false => index_range(cells),
            };
            if last_cell >= values.len() {
                return Err(format!(
                    "cell index {last_cell} is outside the grid of {} cells",
                    values.len()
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
                &[values],
                aggregation,
                w[0]..w[1],
                first_cell,
                span,
            )
            .pop()
            .unwrap_or_else(|| unreachable!("one accumulator per condition")))
        })
        .collect::<Result<_, String>>()?;
    let chunks: Vec<&ChunkAccumulators> = chunks.iter().collect();
    Ok(merge(&chunks, incidence.n_cells, aggregation, view))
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
    sensor_cells_lowered_multi(lowering, kind, &[values], aggregation, view)?
        .pop()
        .ok_or_else(|| "no condition".to_string())
}

/// The fused pass for several sets of cell values at once (the operating
/// conditions of a scenario, each with its own priors): each pixel is
/// lowered once and its entries serve every set in turn while they are in
/// cache, so K conditions cost far less than K passes. Per set, the same
/// chunks, pixel order and operations as `sensor_cells_lowered` with that
/// set alone, so the same bits (tested).
pub fn sensor_cells_lowered_multi(
    lowering: &PixelLowering,
    kind: SensorKind,
    values: &[&[[f64; 2]]],
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> Result<Vec<SensorCells>, String> {
    let Some(first) = values.first() else {
        return Ok(Vec::new());
    };
    let n_cells = first.len();
    if values.iter().any(|v| v.len() != n_cells) {
        return Err("the conditions' cell values differ in length".into());
    }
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
    // Per chunk, one accumulator per condition.
    let chunks: Vec<Vec<ChunkAccumulators>> = bounds
        .par_windows(2)
        .map(|w| scatter_chunk(&source, kind, values, aggregation, w[0]..w[1], 0, n_cells))
        .collect();
    Ok((0..values.len())
        .map(|k| {
            let of_condition: Vec<&ChunkAccumulators> = chunks.iter().map(|c| &c[k]).collect();
            merge(&of_condition, n_cells, aggregation, view)
        })
        .collect())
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

/// Runs the per-pixel pass over `pixels` and accumulates into a buffer for
/// the cells `first_cell..first_cell + span` (which must hold every cell
/// these pixels touch).
fn scatter_chunk<S: Source>(
    source: &S,
    kind: SensorKind,
    values: &[&[[f64; 2]]],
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

/// The accumulators of one chunk, one per set of cell values (condition).
fn scatter_chunk_with<S: Source, R: Rule>(
    source: &S,
    kind: SensorKind,
    values: &[&[[f64; 2]]],
    pixels: std::ops::Range<usize>,
    first_cell: usize,
    span: usize,
) -> Vec<ChunkAccumulators> {
    let mut accs: Vec<ChunkAccumulators> = values
        .iter()
        .map(|_| ChunkAccumulators {
            first_cell,
            cells: vec![
                Accumulator {
                    ga: R::NEUTRAL,
                    vda: R::NEUTRAL,
                    weight: 0.0,
                };
                span
            ],
        })
        .collect();
    if span == 0 {
        return accs;
    }
    match kind {
        SensorKind::Depth => depth_pixels::<S, R>(source, pixels, values, &mut accs),
        SensorKind::Presence => {
            let mut scratch = PresenceScratch::default();
            let mut buffers = source.buffers();
            let mut p = pixels.start;
            while p < pixels.end {
                let n = source.group().min(pixels.end - p);
                source.load(&mut buffers, p, n);
                for (values, acc) in values.iter().zip(accs.iter_mut()) {
                    for l in 0..n {
                        let pixel = source.get(&buffers, l);
                        presence_pixel::<R>(pixel, values, acc, &mut scratch);
                    }
                }
                p += n;
            }
        }
    }
    accs
}

#[inline(always)]
fn scatter_one<R: Rule>(acc: &mut ChunkAccumulators, cell: u32, p_ga: f64, p_vda: f64, chord: f64) {
    R::scatter(
        &mut acc.cells[cell as usize - acc.first_cell],
        p_ga,
        p_vda,
        chord,
    );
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
/// With several sets of cell values (conditions), each loaded group of
/// pixels serves every set in turn, so the walk is done once.
fn depth_pixels<S: Source, R: Rule>(
    source: &S,
    pixels: std::ops::Range<usize>,
    values: &[&[[f64; 2]]],
    accs: &mut [ChunkAccumulators],
) {
    let half = pixels.len() / 2;
    let (mut first, mut second) = (source.buffers(), source.buffers());
    let mut k = 0;
    while k < half {
        let n = source.group().min(half - k);
        source.load(&mut first, pixels.start + k, n);
        source.load(&mut second, pixels.start + half + k, n);
        for (values, acc) in values.iter().zip(accs.iter_mut()) {
            for l in 0..n {
                let mut a = DepthCursor::new(source.get(&first, l));
                let mut b = DepthCursor::new(source.get(&second, l));
                let common = a.pixel.cells.len().min(b.pixel.cells.len());
                for e in 0..common {
                    a.step::<R>(e, values, acc);
                    b.step::<R>(e, values, acc);
                }
                for e in common..a.pixel.cells.len() {
                    a.step::<R>(e, values, acc);
                }
                for e in common..b.pixel.cells.len() {
                    b.step::<R>(e, values, acc);
                }
            }
        }
        k += n;
    }
    if pixels.len() % 2 == 1 {
        source.load(&mut first, pixels.end - 1, 1);
        for (values, acc) in values.iter().zip(accs.iter_mut()) {
            let mut last = DepthCursor::new(source.get(&first, 0));
            for e in 0..last.pixel.cells.len() {
                last.step::<R>(e, values, acc);
            }
        }
    }
}

/// The streaming state of one depth pixel.
struct DepthCursor<'a> {
    pixel: PixelEntries<'a>,
    ray: DepthRay,
    current_bin: u32,
    /// Complements of the slice being read, over its entries so far.
    slice_q: [f64; 2],
}

impl<'a> DepthCursor<'a> {
    fn new(pixel: PixelEntries<'a>) -> Self {
        let current_bin = pixel.bins.first().copied().unwrap_or(0);
        DepthCursor {
            pixel,
            ray: DepthRay::default(),
            current_bin,
            slice_q: [1.0, 1.0],
        }
    }

    /// Processes entry `e` (entries must come in order, each once).
    #[inline(always)]
    fn step<R: Rule>(&mut self, e: usize, values: &[[f64; 2]], acc: &mut ChunkAccumulators) {
        let (cell, bin) = (self.pixel.cells[e], self.pixel.bins[e]);
        let chord = R::chord(self.pixel.chords, e);
        let starts_slice = bin != self.current_bin;
        self.ray = self.ray.select(
            starts_slice,
            self.ray.after(self.slice_q[0], self.slice_q[1]),
        );
        self.slice_q[0] = select(starts_slice, 1.0, self.slice_q[0]);
        self.slice_q[1] = select(starts_slice, 1.0, self.slice_q[1]);
        self.current_bin = bin;
        let q = R::complement(values[cell as usize], chord);
        self.slice_q[0] *= q[0];
        self.slice_q[1] *= q[1];
        scatter_one::<R>(acc, cell, self.ray.p_ga(), self.ray.p_vda(), chord);
    }
}

/// Reused per-chunk buffers of the presence pass (one entry per slice).
#[derive(Default)]
struct PresenceScratch {
    clear_of_obstacle: Vec<f64>,
    clear_of_robot: Vec<f64>,
    suffix: Vec<[f64; 2]>,
    p_ga: Vec<f64>,
    p_vda: Vec<f64>,
}

/// Presence sensor: every slice depends on the whole ray (up to the first
/// wall), so the slice priors are computed first, then the equations, then
/// the scatter. As in `depth_pixels`, slice boundaries are found without
/// branches.
fn presence_pixel<R: Rule>(
    pixel: PixelEntries<'_>,
    values: &[[f64; 2]],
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
    scratch.clear_of_obstacle.resize(capacity, 1.0);
    scratch.clear_of_robot.resize(capacity, 1.0);
    scratch.suffix.resize(capacity, [1.0, 1.0]);
    scratch.p_ga.resize(capacity, 0.0);
    scratch.p_vda.resize(capacity, 0.0);
    let (q_o, q_r) = (&mut scratch.clear_of_obstacle, &mut scratch.clear_of_robot);
    let mut slice = 0;
    let mut current_bin = first_bin;
    // The running product of the current slice stays in registers and is
    // stored (never reloaded) after every entry: the last store per slice
    // is the slice's product.
    let mut running = [1.0, 1.0];
    for (e, (&cell, &bin)) in cells.iter().zip(bins).enumerate() {
        let starts_slice = bin != current_bin;
        slice += starts_slice as usize;
        current_bin = bin;
        let q = R::complement(values[cell as usize], R::chord(chords, e));
        running[0] = select(starts_slice, 1.0, running[0]) * q[0];
        running[1] = select(starts_slice, 1.0, running[1]) * q[1];
        q_o[slice] = running[0];
        q_r[slice] = running[1];
    }
    let m = slice + 1;
    presence_ray(
        &q_o[..m],
        &q_r[..m],
        &mut scratch.suffix[..m],
        &mut scratch.p_ga[..m],
        &mut scratch.p_vda[..m],
    );
    let mut slice = 0;
    let mut current_bin = first_bin;
    for (e, (&cell, &bin)) in cells.iter().zip(bins).enumerate() {
        slice += (bin != current_bin) as usize;
        current_bin = bin;
        scatter_one::<R>(
            acc,
            cell,
            scratch.p_ga[slice],
            scratch.p_vda[slice],
            R::chord(chords, e),
        );
    }
}

/// Merges the chunk buffers per cell, in chunk order, into the sensor's
/// per-cell probabilities.
fn merge(
    chunks: &[&ChunkAccumulators],
    n_cells: usize,
    aggregation: Aggregation,
    view: Option<&[f32]>,
) -> SensorCells {
    match aggregation {
        Aggregation::Union => merge_with::<UnionRule>(chunks, n_cells, |total, _| {
            (1.0 - total.ga, 1.0 - total.vda, 1.0)
        }),
        Aggregation::Mean => merge_with::<MeanRule>(chunks, n_cells, |total, _| {
            (total.ga / total.weight, total.vda / total.weight, 1.0)
        }),
        Aggregation::ChordMean => merge_with::<ChordRule>(chunks, n_cells, |total, cell| {
            let f = view.map_or(1.0, |v| v[cell]);
            let fraction = f64::from(f);
            let mean_ga = total.ga / total.weight;
            let mean_vda = total.vda / total.weight;
            (
                fraction * mean_ga + (1.0 - fraction),
                fraction * mean_vda,
                f,
            )
        }),
    }
}

/// The per-cell merge: sums the chunks' accumulators in chunk order, then
/// `finish(total, cell)` gives a crossed cell's `(p_ga, p_vda, view)`; a
/// cell no ray crosses, or one with no volume in view, keeps the neutral
/// values and is not seen.
fn merge_with<R: Rule>(
    chunks: &[&ChunkAccumulators],
    n_cells: usize,
    finish: impl Fn(&Accumulator, usize) -> (f64, f64, f32) + Sync,
) -> SensorCells {
    let mut p_ga = vec![1.0; n_cells];
    let mut p_vda = vec![0.0; n_cells];
    let mut seen = vec![false; n_cells];
    let mut view = vec![0.0f32; n_cells];
    p_ga.par_chunks_mut(MERGE_BLOCK)
        .zip(p_vda.par_chunks_mut(MERGE_BLOCK))
        .zip(seen.par_chunks_mut(MERGE_BLOCK))
        .zip(view.par_chunks_mut(MERGE_BLOCK))
        .enumerate()
        .for_each(|(block, (((ga_out, vda_out), seen_out), view_out))| {
            let block_start = block * MERGE_BLOCK;
            for (offset, (((ga, vda), seen), view)) in ga_out
                .iter_mut()
                .zip(vda_out)
                .zip(seen_out)
                .zip(view_out)
                .enumerate()
            {
                let cell = block_start + offset;
                let mut total = Accumulator {
                    ga: R::NEUTRAL,
                    vda: R::NEUTRAL,
                    weight: 0.0,
                };
                for chunk in chunks {
                    if let Some(a) = cell
                        .checked_sub(chunk.first_cell)
                        .and_then(|i| chunk.cells.get(i))
                    {
                        R::merge(&mut total, a);
                    }
                }
                if total.weight > 0.0 {
                    let (g, v, f) = finish(&total, cell);
                    if f > 0.0 {
                        *seen = true;
                        *ga = g;
                        *vda = v;
                        *view = f;
                    }
                }
            }
        });
    SensorCells {
        p_ga,
        p_vda,
        seen,
        view,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
