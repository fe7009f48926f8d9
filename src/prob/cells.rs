//! Stage 4, per sensor: from one sensor's incidence and the cell priors to
//! its per-cell gray-area and variable-dark-area probabilities [19] and its
//! seen-cell indicator E (MODEL.md sections 4 to 6).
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

use crate::ir::{Aggregate, SensorKind};
use crate::lower::Incidence;
use crate::lower::incidence::{PixelBuffers, PixelLowering};
use crate::lower::packet::LANES;
use crate::prob::slices::{DepthRay, presence_ray, select};
use rayon::prelude::*;

/// Number of pixel chunks of the scatter. A constant, so that results do not
/// depend on the thread count; 4 keeps two cores busy despite uneven chunks
/// (measured in `benches/eval.rs`).
pub const CHUNKS: usize = 4;

/// Cells merged per parallel task in the final per-cell pass.
const MERGE_BLOCK: usize = 1 << 14;

/// One sensor's view of every cell, in cell order.
///
/// Cells the sensor does not see hold the neutral values of the fusion [20]
/// (`p_ga = 1`, `p_vda = 0`), so that the fusion can multiply over every
/// sensor without consulting `seen`, and a cell no sensor sees ends up as
/// fixed dark area [21] (`P_GA = 1`, `P_VDA = 0`) by construction.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorCells {
    /// P_GA^s(C) [19] for seen cells, 1 for unseen ones.
    pub p_ga: Vec<f64>,
    /// P_VDA^s(C) [19] for seen cells, 0 for unseen ones.
    pub p_vda: Vec<f64>,
    /// E^s(C): the cell is in at least one slice of this sensor.
    pub seen: Vec<bool>,
}

impl SensorCells {
    pub fn n_cells(&self) -> usize {
        self.seen.len()
    }

    /// Bytes held, for the cache's accounting.
    pub fn bytes(&self) -> usize {
        self.seen.len() * (2 * std::mem::size_of::<f64>() + 1)
    }
}

/// Per-cell cells-complements `[1 - P_O(C), 1 - P_R(C)]`, the form the hot
/// loop gathers (one 16-byte load per entry).
pub fn complements(p_obstacle: &[f64], p_robot: &[f64]) -> Vec<[f64; 2]> {
    p_obstacle
        .iter()
        .zip(p_robot)
        .map(|(o, r)| [1.0 - o, 1.0 - r])
        .collect()
}

/// One cell's running aggregate within one chunk: products of `1 - P` for
/// `Aggregate::Union`, sums of `P` for `Aggregate::Mean`, and the number
/// of slices that hold the cell.
#[derive(Debug, Clone, Copy)]
struct Accumulator {
    ga: f64,
    vda: f64,
    count: u32,
}

/// The accumulators of one chunk for cells `first_cell..first_cell + len`.
struct ChunkAccumulators {
    first_cell: usize,
    cells: Vec<Accumulator>,
}

/// Computes one sensor's per-cell probabilities from its incidence.
/// `complements` comes from `complements(...)` and must have
/// `incidence.n_cells` entries.
pub fn sensor_cells(
    incidence: &Incidence,
    kind: SensorKind,
    complements: &[[f64; 2]],
    aggregate: Aggregate,
) -> Result<SensorCells, String> {
    sensor_cells_in_chunks(incidence, kind, complements, aggregate, CHUNKS)
}

/// `sensor_cells` with another number of chunks (for the benchmark that
/// chose `CHUNKS`; the bits of the result depend on it).
pub fn sensor_cells_in_chunks(
    incidence: &Incidence,
    kind: SensorKind,
    complements: &[[f64; 2]],
    aggregate: Aggregate,
    n_chunks: usize,
) -> Result<SensorCells, String> {
    check_structure(incidence, complements.len())?;
    let union = aggregate == Aggregate::Union;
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
            if last_cell >= complements.len() {
                return Err(format!(
                    "cell index {last_cell} is outside the grid of {} cells",
                    complements.len()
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
                complements,
                union,
                w[0]..w[1],
                first_cell,
                span,
            ))
        })
        .collect::<Result<_, String>>()?;
    Ok(merge(&chunks, incidence.n_cells, union))
}

/// The fused pass: one sensor's per-cell probabilities straight from its
/// pose, lowering each pixel as the pass reaches it and never storing the
/// incidence (38 million entries, 300 MB, for a 640 x 480 sensor over the
/// paper's grid). The same chunks, the same pixel order and the same
/// operations as `sensor_cells` over `lower_sensor`'s incidence, so the
/// same bits (tested).
pub fn sensor_cells_lowered(
    lowering: &PixelLowering,
    kind: SensorKind,
    complements: &[[f64; 2]],
    aggregate: Aggregate,
) -> Result<SensorCells, String> {
    let n_cells = complements.len();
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
    let union = aggregate == Aggregate::Union;
    let width = lowering.width();
    let height = lowering.n_pixels().checked_div(width).unwrap_or(0);
    let bounds = chunk_bounds(width, height, CHUNKS);
    let source = Lowered(lowering);
    let chunks: Vec<ChunkAccumulators> = bounds
        .par_windows(2)
        .map(|w| scatter_chunk(&source, kind, complements, union, w[0]..w[1], 0, n_cells))
        .collect();
    Ok(merge(&chunks, n_cells, union))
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
    /// The `(cells, bins)` of pixel `first + l` of the last load.
    fn get<'b>(&'b self, buffers: &'b Self::Buffers, l: usize) -> (&'b [u32], &'b [u32]);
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

    fn get<'b>(&'b self, first_pixel: &'b usize, l: usize) -> (&'b [u32], &'b [u32]) {
        let range = self.0.pixel_entries(first_pixel + l);
        (&self.0.cells[range.clone()], &self.0.bins[range])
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

    fn get<'b>(&'b self, buffers: &'b PixelBuffers, l: usize) -> (&'b [u32], &'b [u32]) {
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
    if incidence.bins.len() != incidence.cells.len() || ptr.windows(2).any(|w| w[0] > w[1]) {
        return Err("the pixel pointers decrease or the bins do not match the cells".into());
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
    complements: &[[f64; 2]],
    union: bool,
    pixels: std::ops::Range<usize>,
    first_cell: usize,
    span: usize,
) -> ChunkAccumulators {
    let neutral = if union { 1.0 } else { 0.0 };
    let mut acc = ChunkAccumulators {
        first_cell,
        cells: vec![
            Accumulator {
                ga: neutral,
                vda: neutral,
                count: 0
            };
            span
        ],
    };
    if span == 0 {
        return acc;
    }
    match kind {
        SensorKind::Depth => depth_pixels(source, pixels, complements, union, &mut acc),
        SensorKind::Presence => {
            let mut scratch = PresenceScratch::default();
            let mut buffers = source.buffers();
            let mut p = pixels.start;
            while p < pixels.end {
                let n = source.group().min(pixels.end - p);
                source.load(&mut buffers, p, n);
                for l in 0..n {
                    let (cells, bins) = source.get(&buffers, l);
                    presence_pixel(cells, bins, complements, union, &mut acc, &mut scratch);
                }
                p += n;
            }
        }
    }
    acc
}

#[inline]
fn scatter_one(acc: &mut ChunkAccumulators, cell: u32, p_ga: f64, p_vda: f64, union: bool) {
    let a = &mut acc.cells[cell as usize - acc.first_cell];
    if union {
        a.ga *= 1.0 - p_ga;
        a.vda *= 1.0 - p_vda;
    } else {
        a.ga += p_ga;
        a.vda += p_vda;
    }
    a.count += 1;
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
fn depth_pixels<S: Source>(
    source: &S,
    pixels: std::ops::Range<usize>,
    complements: &[[f64; 2]],
    union: bool,
    acc: &mut ChunkAccumulators,
) {
    let half = pixels.len() / 2;
    let (mut first, mut second) = (source.buffers(), source.buffers());
    let mut k = 0;
    while k < half {
        let n = source.group().min(half - k);
        source.load(&mut first, pixels.start + k, n);
        source.load(&mut second, pixels.start + half + k, n);
        for l in 0..n {
            let (cells, bins) = source.get(&first, l);
            let mut a = DepthCursor::new(cells, bins);
            let (cells, bins) = source.get(&second, l);
            let mut b = DepthCursor::new(cells, bins);
            let common = a.cells.len().min(b.cells.len());
            for e in 0..common {
                a.step(e, complements, union, acc);
                b.step(e, complements, union, acc);
            }
            for e in common..a.cells.len() {
                a.step(e, complements, union, acc);
            }
            for e in common..b.cells.len() {
                b.step(e, complements, union, acc);
            }
        }
        k += n;
    }
    if pixels.len() % 2 == 1 {
        source.load(&mut first, pixels.end - 1, 1);
        let (cells, bins) = source.get(&first, 0);
        let mut last = DepthCursor::new(cells, bins);
        for e in 0..last.cells.len() {
            last.step(e, complements, union, acc);
        }
    }
}

/// The streaming state of one depth pixel.
struct DepthCursor<'a> {
    cells: &'a [u32],
    bins: &'a [u32],
    ray: DepthRay,
    current_bin: u32,
    /// Complements of the slice being read, over its entries so far.
    slice_q: [f64; 2],
}

impl<'a> DepthCursor<'a> {
    fn new(cells: &'a [u32], bins: &'a [u32]) -> Self {
        let current_bin = bins.first().copied().unwrap_or(0);
        DepthCursor {
            cells,
            bins,
            ray: DepthRay::default(),
            current_bin,
            slice_q: [1.0, 1.0],
        }
    }

    /// Processes entry `e` (entries must come in order, each once).
    #[inline(always)]
    fn step(
        &mut self,
        e: usize,
        complements: &[[f64; 2]],
        union: bool,
        acc: &mut ChunkAccumulators,
    ) {
        let (cell, bin) = (self.cells[e], self.bins[e]);
        let starts_slice = bin != self.current_bin;
        self.ray = self.ray.select(
            starts_slice,
            self.ray.after(self.slice_q[0], self.slice_q[1]),
        );
        self.slice_q[0] = select(starts_slice, 1.0, self.slice_q[0]);
        self.slice_q[1] = select(starts_slice, 1.0, self.slice_q[1]);
        self.current_bin = bin;
        let q = complements[cell as usize];
        self.slice_q[0] *= q[0];
        self.slice_q[1] *= q[1];
        scatter_one(acc, cell, self.ray.p_ga(), self.ray.p_vda(), union);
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
/// the scatter. As in `depth_pixel`, slice boundaries are found without
/// branches.
fn presence_pixel(
    cells: &[u32],
    bins: &[u32],
    complements: &[[f64; 2]],
    union: bool,
    acc: &mut ChunkAccumulators,
    scratch: &mut PresenceScratch,
) {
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
    for (&cell, &bin) in cells.iter().zip(bins) {
        let starts_slice = bin != current_bin;
        slice += starts_slice as usize;
        current_bin = bin;
        let q = complements[cell as usize];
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
    for (&cell, &bin) in cells.iter().zip(bins) {
        slice += (bin != current_bin) as usize;
        current_bin = bin;
        scatter_one(acc, cell, scratch.p_ga[slice], scratch.p_vda[slice], union);
    }
}

/// Merges the chunk buffers per cell, in chunk order, into the sensor's
/// per-cell probabilities.
fn merge(chunks: &[ChunkAccumulators], n_cells: usize, union: bool) -> SensorCells {
    let mut p_ga = vec![1.0; n_cells];
    let mut p_vda = vec![0.0; n_cells];
    let mut seen = vec![false; n_cells];
    p_ga.par_chunks_mut(MERGE_BLOCK)
        .zip(p_vda.par_chunks_mut(MERGE_BLOCK))
        .zip(seen.par_chunks_mut(MERGE_BLOCK))
        .enumerate()
        .for_each(|(block, ((ga_out, vda_out), seen_out))| {
            let block_start = block * MERGE_BLOCK;
            for (offset, ((ga, vda), seen)) in
                ga_out.iter_mut().zip(vda_out).zip(seen_out).enumerate()
            {
                let cell = block_start + offset;
                let neutral = if union { 1.0 } else { 0.0 };
                let mut total = Accumulator {
                    ga: neutral,
                    vda: neutral,
                    count: 0,
                };
                for chunk in chunks {
                    if let Some(a) = cell
                        .checked_sub(chunk.first_cell)
                        .and_then(|i| chunk.cells.get(i))
                    {
                        if union {
                            total.ga *= a.ga;
                            total.vda *= a.vda;
                        } else {
                            total.ga += a.ga;
                            total.vda += a.vda;
                        }
                        total.count += a.count;
                    }
                }
                if total.count > 0 {
                    *seen = true;
                    if union {
                        *ga = 1.0 - total.ga;
                        *vda = 1.0 - total.vda;
                    } else {
                        let n = f64::from(total.count);
                        *ga = total.ga / n;
                        *vda = total.vda / n;
                    }
                }
            }
        });
    SensorCells { p_ga, p_vda, seen }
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
