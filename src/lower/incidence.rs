//! Stage 3 (lower): one sensor at one pose -> its `Incidence` (docs/model.md
//! section 4): per pixel the cells its ray or k x k sub-rays cross, clipped
//! to the range, ordered by centre depth and binned into depth slices; and
//! the reference forms derived from it (the faer matrix A, the row labels,
//! the seen vector E).

use super::packet::{LANES, Packet, PacketOut};
use super::traverse::{GridAxes, Ray, traverse, visit_bound};
use super::{Grid, Incidence, SensorPose};
use crate::ir::{Sensor, Vec3};
use rayon::prelude::*;

/// What `lower_sensor` needs of a sensor besides its pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeAndSlices {
    /// Cells with `range_min_m <= depth(centre) < range_max_m` belong.
    pub range_min_m: f64,
    pub range_max_m: f64,
    pub slice_m: f64,
    /// k x k sub-rays per pixel.
    pub subrays: u32,
    /// How the slices widen with depth: slice i spans `[b_i, b_i+1)` with
    /// `b_0 = range_min` and `b_i+1 = b_i + slice_m + growth b_i` (0: every
    /// slice `slice_m` wide). A depth sensor's noise as its datasheet
    /// states it, "a + b % of the distance".
    pub growth: f64,
}

impl RangeAndSlices {
    /// The sensor's range (a presence sensor without one: 0 .. infinity) and
    /// slice width (a non-positive width falls back to the cell side).
    pub fn of(sensor: &Sensor, grid: &Grid) -> Self {
        let (range_min_m, range_max_m) = sensor.range_m.unwrap_or((0.0, f64::INFINITY));
        let slice_m = if sensor.slice_m > 0.0 && sensor.slice_m.is_finite() {
            sensor.slice_m
        } else {
            grid.cell_m
        };
        RangeAndSlices {
            range_min_m,
            range_max_m,
            slice_m,
            subrays: sensor.subrays.max(1),
            growth: if sensor.slice_growth > 0.0 && sensor.slice_growth.is_finite() {
                sensor.slice_growth
            } else {
                0.0
            },
        }
    }

    /// The depth bin of a centre depth.
    #[inline(always)]
    pub fn bin(&self, depth_m: f64) -> u32 {
        if self.growth > 0.0 {
            return self.growing_bin(depth_m);
        }
        // The quotient is non-negative for a depth in range, so the
        // saturating cast is the floor (and needs no call to `floor`).
        ((depth_m - self.range_min_m) / self.slice_m) as u32
    }

    /// The bin of a depth when slices widen: with `c = slice_m / growth`,
    /// `b_i + c = (b_0 + c) (1 + growth)^i`, so the bin is the floor of
    /// `ln((depth + c) / (b_0 + c)) / ln(1 + growth)`.
    fn growing_bin(&self, depth_m: f64) -> u32 {
        slice_position(depth_m, self.range_min_m, self.slice_m, self.growth) as u32
    }

    /// The near end of bin `bin`, `b_bin` (the inverse of `bin`).
    pub fn bin_start_m(&self, bin: u32) -> f64 {
        slice_start_m(f64::from(bin), self.range_min_m, self.slice_m, self.growth)
    }
}

/// Where depth `depth_m` falls among slices that start at `range_min_m`
/// and are `slice_m + growth b` wide at their start b: the slice index
/// with its fraction (its floor is the bin). Shared by the lowering and the
/// collision check's depth codes.
#[inline]
pub fn slice_position(depth_m: f64, range_min_m: f64, slice_m: f64, growth: f64) -> f64 {
    if growth > 0.0 {
        let c = slice_m / growth;
        ((depth_m + c) / (range_min_m + c)).ln() / growth.ln_1p()
    } else {
        (depth_m - range_min_m) / slice_m
    }
}

/// The depth where slice position `position` starts (the inverse of
/// `slice_position`).
pub fn slice_start_m(position: f64, range_min_m: f64, slice_m: f64, growth: f64) -> f64 {
    if growth > 0.0 {
        let c = slice_m / growth;
        (range_min_m + c) * (position * growth.ln_1p()).exp() - c
    } else {
        range_min_m + position * slice_m
    }
}

/// The unit world direction of the ray through image point `(u, v)` (pixel
/// units, pixel centres at `+0.5`): for a pinhole `R K^-1 (u, v, 1)`,
/// normalised; see `projection` for the other kinds, whose rays may also
/// start elsewhere than the focal centre (`SensorPose::ray`).
pub fn ray_direction(pose: &SensorPose, u: f64, v: f64) -> Option<Vec3> {
    pose.ray(u, v).map(|(_, dir)| dir)
}

/// The image points of the sub-rays of pixel `(u, v)`: `k x k` points at
/// `(u + (a + 0.5) / k, v + (b + 0.5) / k)`; k = 1 is the pixel centre.
pub fn subray_points(u: u32, v: u32, subrays: u32) -> impl Iterator<Item = (f64, f64)> {
    let k = subrays.max(1);
    (0..k).flat_map(move |b| {
        (0..k).map(move |a| {
            (
                u as f64 + (a as f64 + 0.5) / k as f64,
                v as f64 + (b as f64 + 0.5) / k as f64,
            )
        })
    })
}

/// The slack that keeps every cell whose centre depth is in range among the
/// traversed ones: a point of a cube is within `h sqrt(3) / 2` of its centre.
fn depth_margin_m(grid: &Grid) -> f64 {
    grid.cell_m * 0.5 * 3f64.sqrt() * (1.0 + 1e-9) + 1e-12
}

/// The ray parameters `[t_lo, t_hi]` to traverse: the range widened by the
/// depth margin, so that every cell whose centre is in range is visited.
pub fn traversal_window(grid: &Grid, range: &RangeAndSlices) -> (f64, f64) {
    let margin = depth_margin_m(grid);
    (
        (range.range_min_m - margin).max(0.0),
        range.range_max_m + margin,
    )
}

/// One entry of a pixel while it is lowered: the cell, its centre depth
/// (squared until the entries are sorted) and the chord length of the
/// pixel's ray in the cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    pub depth_m: f64,
    pub cell: u32,
    pub chord_m: f64,
}

/// The entries of one pixel, appended to `out` sorted by centre depth, ties
/// by cell index, each cell once. With k x k sub-rays a cell crossed by
/// several of them is one entry whose chord is the sum of their chords
/// divided by k^2 (the mean over the pixel's sub-rays, 0 for those that
/// miss it): the pixel's beam is the bundle of its sub-rays.
fn pixel_entries(
    axes: &GridAxes,
    grid: &Grid,
    pose: &SensorPose,
    range: &RangeAndSlices,
    squares: &[Vec<f64>; 3],
    (u, v): (u32, u32),
    out: &mut Vec<Entry>,
) {
    let start = out.len();
    let (t_lo, t_hi) = traversal_window(grid, range);
    let nx = grid.dims[0];
    let nxy = grid.dims[0] * grid.dims[1];
    let window = DepthWindow::new(range);
    // Parallel beams start at their own points: depths are measured from
    // the pixel's own origin (that of its central ray).
    let own;
    let [sq_x, sq_y, sq_z] = match pixel_origin(pose, u, v) {
        Some(origin) => {
            own = squared_offsets(axes, origin);
            &own
        }
        None => squares,
    };
    for (pu, pv) in subray_points(u, v, range.subrays) {
        let Some((origin, dir)) = pose.ray(pu, pv) else {
            continue;
        };
        let ray = Ray::new(origin, dir);
        traverse(axes, &ray, t_lo, t_hi, |ix, iy, iz, chord_m| {
            let depth_sq = sq_x[ix] + sq_y[iy] + sq_z[iz];
            if window.holds(depth_sq) {
                out.push(Entry {
                    depth_m: depth_sq,
                    cell: (ix + nx * iy + nxy * iz) as u32,
                    chord_m,
                });
            }
        });
    }
    // Sort by squared depth (nearly sorted already), then take square roots:
    // two squared depths can round to the same depth, and the tie must then
    // go by cell index.
    let entries = &mut out[start..];
    if range.subrays > 1 {
        // Stable, so that the sub-rays of one cell keep their order and
        // their chords are summed in it.
        entries.sort_by(|a, b| a.depth_m.total_cmp(&b.depth_m).then(a.cell.cmp(&b.cell)));
    } else {
        insertion_sort(entries);
    }
    // Square roots are monotone, so only equal depths can be out of order
    // (by cell index); sort again only when that happens (rarely).
    let mut previous = (f64::NEG_INFINITY, 0u32);
    let mut out_of_order = false;
    for entry in entries.iter_mut() {
        entry.depth_m = entry.depth_m.sqrt();
        out_of_order |= entry.depth_m == previous.0 && entry.cell < previous.1;
        previous = (entry.depth_m, entry.cell);
    }
    if out_of_order {
        insertion_sort(entries);
    }
    if range.subrays > 1 {
        // The union over sub-rays: equal cells are adjacent now.
        let per_ray = 1.0 / f64::from(range.subrays * range.subrays);
        let mut write = start;
        for read in start..out.len() {
            if write == start || out[read].cell != out[write - 1].cell {
                out[write] = out[read];
                write += 1;
            } else {
                out[write - 1].chord_m += out[read].chord_m;
            }
        }
        out.truncate(write);
        for entry in &mut out[start..] {
            entry.chord_m *= per_ray;
        }
    }
}

/// The origin of pixel `(u, v)`'s central ray when the pixels' rays do
/// not all start at the focal centre (parallel beams); `None` otherwise.
fn pixel_origin(pose: &SensorPose, u: u32, v: u32) -> Option<Vec3> {
    if pose.projection.shares_origin() {
        return None;
    }
    pose.ray(u as f64 + 0.5, v as f64 + 0.5)
        .map(|(origin, _)| origin)
}

/// The range test `range_min <= sqrt(depth_sq) < range_max` on squared
/// depths, exactly: squared depths safely inside are accepted without a
/// square root, the few near either end are decided by the square root
/// itself (the same value `lower_sensor` bins).
#[derive(Debug, Clone, Copy)]
pub struct DepthWindow {
    range_min_m: f64,
    range_max_m: f64,
    safe_min_sq: f64,
    safe_max_sq: f64,
}

impl DepthWindow {
    pub fn new(range: &RangeAndSlices) -> Self {
        // 1e-12 relative is far above the rounding of the squares and of
        // the square root (a few 1e-16).
        DepthWindow {
            range_min_m: range.range_min_m,
            range_max_m: range.range_max_m,
            safe_min_sq: range.range_min_m * range.range_min_m * (1.0 + 1e-12),
            safe_max_sq: range.range_max_m * range.range_max_m * (1.0 - 1e-12),
        }
    }

    pub(crate) fn safe_min_sq(&self) -> f64 {
        self.safe_min_sq
    }

    pub(crate) fn safe_max_sq(&self) -> f64 {
        self.safe_max_sq
    }

    pub(crate) fn range_min_m(&self) -> f64 {
        self.range_min_m
    }

    pub(crate) fn range_max_m(&self) -> f64 {
        self.range_max_m
    }

    #[inline(always)]
    pub fn holds(&self, depth_sq: f64) -> bool {
        if depth_sq > self.safe_min_sq && depth_sq < self.safe_max_sq {
            return true;
        }
        let depth_m = depth_sq.sqrt();
        self.range_min_m <= depth_m && depth_m < self.range_max_m
    }
}

/// Insertion sort by (depth, cell), stable: the traversal order is almost
/// the depth order, so this is close to linear.
fn insertion_sort(entries: &mut [Entry]) {
    let before =
        |a: &Entry, b: &Entry| a.depth_m < b.depth_m || (a.depth_m == b.depth_m && a.cell < b.cell);
    for i in 1..entries.len() {
        let item = entries[i];
        let mut j = i;
        while j > 0 && before(&item, &entries[j - 1]) {
            entries[j] = entries[j - 1];
            j -= 1;
        }
        entries[j] = item;
    }
}

/// `(c_a - F_a)^2` per axis and cell coordinate, so a centre depth is
/// `sqrt(x^2 + y^2 + z^2)` in the same order of operations everywhere.
pub fn squared_offsets(axes: &GridAxes, focal_m: Vec3) -> [Vec<f64>; 3] {
    std::array::from_fn(|a| {
        axes.centres[a]
            .iter()
            .map(|&c| {
                let d = c - focal_m[a];
                d * d
            })
            .collect()
    })
}

/// The centre depth of a cell, the way `lower_sensor` computes it.
pub fn centre_depth_m(axes: &GridAxes, focal_m: Vec3, cell: [usize; 3]) -> f64 {
    let sq = |a: usize| {
        let d = axes.centres[a][cell[a]] - focal_m[a];
        d * d
    };
    (sq(0) + sq(1) + sq(2)).sqrt()
}

/// The number of entries of one pixel, without storing them (one ray: the
/// in-range cells it crosses; sub-rays need the union, so they are
/// computed in full).
fn pixel_count(
    axes: &GridAxes,
    grid: &Grid,
    pose: &SensorPose,
    range: &RangeAndSlices,
    squares: &[Vec<f64>; 3],
    (u, v): (u32, u32),
    scratch: &mut Vec<Entry>,
) -> u32 {
    if range.subrays > 1 || !pose.projection.shares_origin() {
        scratch.clear();
        pixel_entries(axes, grid, pose, range, squares, (u, v), scratch);
        return scratch.len() as u32;
    }
    let (t_lo, t_hi) = traversal_window(grid, range);
    let [sq_x, sq_y, sq_z] = squares;
    let Some((origin, dir)) = pose.ray(u as f64 + 0.5, v as f64 + 0.5) else {
        return 0;
    };
    let window = DepthWindow::new(range);
    let mut count = 0u32;
    traverse(axes, &Ray::new(origin, dir), t_lo, t_hi, |ix, iy, iz, _| {
        count += window.holds(sq_x[ix] + sq_y[iy] + sq_z[iz]) as u32;
    });
    count
}

/// Lowers the pixels of one sensor pose on demand, a few at a time: the
/// source of `lower_into` and of the fused pass in `prob` that consumes
/// each pixel's entries as they are made and never stores the incidence.
///
/// Pixels are lowered four at a time by the packet walk (`packet`) when the
/// machine has AVX2, else (and for k x k sub-rays, and for the rare ray
/// whose cells are not met in depth order) one at a time by
/// `pixel_entries`; both give the same entries, bit for bit.
pub struct PixelLowering<'a> {
    grid: &'a Grid,
    pose: &'a SensorPose,
    range: RangeAndSlices,
    axes: GridAxes,
    squares: [Vec<f64>; 3],
    packet: Option<Packet>,
    width: usize,
    n_pixels: usize,
}

/// The entries of the up to `LANES` pixels last lowered by
/// `PixelLowering::lower`.
pub struct PixelBuffers {
    /// The packet's lanes; a lane it did not complete is in `cells`,
    /// `bins` and `chords`.
    packet: Option<PacketOut>,
    cells: [Vec<u32>; LANES],
    bins: [Vec<u32>; LANES],
    chords: [Vec<f64>; LANES],
    scratch: Vec<Entry>,
}

/// The entries of one pixel as the probability pass reads them: cell
/// indices, depth bins and chord lengths (metres), in depth order.
#[derive(Debug, Clone, Copy)]
pub struct PixelEntries<'a> {
    pub cells: &'a [u32],
    pub bins: &'a [u32],
    pub chords: &'a [f64],
}

impl PixelBuffers {
    /// The entries of the `l`-th pixel lowered.
    #[inline]
    pub fn get(&self, l: usize) -> PixelEntries<'_> {
        self.packet
            .as_ref()
            .and_then(|packet| packet.lane(l))
            .unwrap_or(PixelEntries {
                cells: &self.cells[l],
                bins: &self.bins[l],
                chords: &self.chords[l],
            })
    }
}

impl<'a> PixelLowering<'a> {
    pub fn new(
        grid: &'a Grid,
        width: u32,
        height: u32,
        range: &RangeAndSlices,
        pose: &'a SensorPose,
    ) -> Self {
        let axes = GridAxes::new(grid);
        let squares = squared_offsets(&axes, pose.position_m);
        let packet = Packet::new(grid, &axes, pose, range, traversal_window(grid, range));
        PixelLowering {
            grid,
            pose,
            range: *range,
            axes,
            squares,
            packet,
            width: width as usize,
            n_pixels: width as usize * height as usize,
        }
    }

    pub fn n_pixels(&self) -> usize {
        self.n_pixels
    }

    pub fn n_cells(&self) -> usize {
        self.grid.n_cells()
    }

    pub fn width(&self) -> usize {
        self.width
    }

    /// Pixels lowered per call of `lower` at most (1 without the packet walk).
    pub fn group(&self) -> usize {
        self.packet.as_ref().map_or(1, Packet::lanes)
    }

    pub fn buffers(&self) -> PixelBuffers {
        PixelBuffers {
            packet: self.packet.as_ref().map(Packet::out),
            cells: Default::default(),
            bins: Default::default(),
            chords: Default::default(),
            scratch: Vec::new(),
        }
    }

    /// Lowers pixels `first..first + n` (`n <= LANES`, pixel `p = v * width
    /// + u`) into `out`; `out.get(l)` then holds pixel `first + l`.
    pub fn lower(&self, first: usize, n: usize, out: &mut PixelBuffers) {
        let n = n.min(self.group());
        let at = |p: usize| ((p % self.width) as u32, (p / self.width) as u32);
        if let (Some(packet), Some(lanes)) = (&self.packet, out.packet.as_mut()) {
            let dirs: [Option<Vec3>; LANES] = std::array::from_fn(|l| {
                (l < n && first + l < self.n_pixels)
                    .then(|| {
                        let (u, v) = at(first + l);
                        ray_direction(self.pose, u as f64 + 0.5, v as f64 + 0.5)
                    })
                    .flatten()
            });
            packet.walk(&self.axes, &dirs, lanes);
        }
        for l in 0..n {
            if out.packet.as_ref().is_some_and(|lanes| lanes.ok[l]) {
                continue;
            }
            out.scratch.clear();
            out.cells[l].clear();
            out.bins[l].clear();
            out.chords[l].clear();
            if first + l >= self.n_pixels {
                continue;
            }
            pixel_entries(
                &self.axes,
                self.grid,
                self.pose,
                &self.range,
                &self.squares,
                at(first + l),
                &mut out.scratch,
            );
            for entry in &out.scratch {
                out.cells[l].push(entry.cell);
                out.bins[l].push(self.range.bin(entry.depth_m));
                out.chords[l].push(entry.chord_m);
            }
        }
    }

    /// Lowers pixels `pixels` in order, a packet at a time, and hands each
    /// pixel's entries to `visit`.
    pub fn for_each_in(
        &self,
        pixels: std::ops::Range<usize>,
        buffers: &mut PixelBuffers,
        mut visit: impl FnMut(PixelEntries<'_>),
    ) {
        let mut p = pixels.start;
        while p < pixels.end {
            let n = self.group().min(pixels.end - p);
            self.lower(p, n, buffers);
            for l in 0..n {
                visit(buffers.get(l));
            }
            p += n;
        }
    }
}

/// Lowers one sensor at one pose (docs/model.md section 4).
///
/// Per pixel `p = v * width + u`: the cells crossed by its central ray (or
/// the union over its k x k sub-rays; see `traverse` for which cells a ray
/// crosses) whose centre depth is in `[range_min, range_max)`, sorted by
/// centre depth, ties by cell index, with their bins. Blocks of image rows
/// are lowered in parallel and placed in row order (see `lower_into`), so
/// the result does not depend on the number of threads.
/// A pose with a non-finite focal centre, or rays that miss the grid, give
/// pixels without entries.
pub fn lower_sensor(grid: &Grid, sensor: &Sensor, pose: &SensorPose) -> Incidence {
    let range = RangeAndSlices::of(sensor, grid);
    lower_with(grid, sensor.width_px, sensor.height_px, &range, pose)
}

/// `lower_sensor` with the range and slices given directly.
pub fn lower_with(
    grid: &Grid,
    width: u32,
    height: u32,
    range: &RangeAndSlices,
    pose: &SensorPose,
) -> Incidence {
    let mut incidence = Incidence {
        n_cells: grid.n_cells(),
        width,
        height,
        pixel_ptr: Vec::new(),
        cells: Vec::new(),
        bins: Vec::new(),
        chords: Vec::new(),
    };
    lower_into(grid, width, height, range, pose, &mut incidence);
    incidence
}

/// `lower_with` into an existing `Incidence`, reusing its allocations: an
/// optimiser that lowers the same sensor at many poses avoids mapping fresh
/// memory (page faults) for the tens of millions of entries each time.
pub fn lower_into(
    grid: &Grid,
    width: u32,
    height: u32,
    range: &RangeAndSlices,
    pose: &SensorPose,
    out: &mut Incidence,
) {
    let n_pixels = width as usize * height as usize;
    out.n_cells = grid.n_cells();
    out.width = width;
    out.height = height;
    // Cell indices are u32 (the contract with `prob`); a grid of 2^32 cells
    // or more cannot be indexed, so it gets no entries (`cellc lower`
    // refuses such grids with a message before lowering).
    if n_pixels == 0 || grid.n_cells() > u32::MAX as usize {
        out.pixel_ptr.clear();
        out.pixel_ptr.push(0);
        out.cells.clear();
        out.bins.clear();
        out.chords.clear();
        return;
    }
    let lowering = PixelLowering::new(grid, width, height, range, pose);
    let axes = &lowering.axes;
    // The capacity: the proven bound on each pixel's entries (O(1) per
    // ray), summed. Only the capacity: nothing is written at bounded places.
    let (t_lo, t_hi) = traversal_window(grid, range);
    let capacity: u64 = (0..height)
        .into_par_iter()
        .map(|v| {
            (0..width)
                .map(|u| {
                    subray_points(u, v, range.subrays)
                        .filter_map(|(pu, pv)| pose.ray(pu, pv))
                        .map(|(origin, dir)| {
                            visit_bound(axes, &Ray::new(origin, dir), t_lo, t_hi) as u64
                        })
                        .sum::<u64>()
                        .min(out.n_cells as u64)
                })
                .sum::<u64>()
        })
        .sum();
    out.pixel_ptr.clear();
    out.pixel_ptr.reserve(n_pixels + 1);
    out.pixel_ptr.push(0);
    out.cells.clear();
    out.bins.clear();
    out.chords.clear();
    out.cells.reserve(capacity as usize);
    out.bins.reserve(capacity as usize);
    out.chords.reserve(capacity as usize);
    // Blocks of image rows in order: the rows of a block are lowered in
    // parallel into per-row staging buffers, then copied, in parallel, to
    // their exact places after the blocks before. Every entry is written to
    // the result once, where it belongs: no zeroing, no gaps to close.
    let mut staging: Vec<RowStage> = (0..BLOCK_ROWS.min(height as usize))
        .map(|_| RowStage::default())
        .collect();
    let width = width as usize;
    for block_start in (0..height as usize).step_by(BLOCK_ROWS) {
        let rows = BLOCK_ROWS.min(height as usize - block_start);
        staging[..rows].par_iter_mut().enumerate().for_each_init(
            || lowering.buffers(),
            |buffers, (i, stage)| {
                stage.cells.clear();
                stage.bins.clear();
                stage.chords.clear();
                stage.counts.clear();
                let row_start = (block_start + i) * width;
                lowering.for_each_in(row_start..row_start + width, buffers, |pixel| {
                    stage.cells.extend_from_slice(pixel.cells);
                    stage.bins.extend_from_slice(pixel.bins);
                    stage.chords.extend_from_slice(pixel.chords);
                    stage.counts.push(pixel.cells.len() as u64);
                });
            },
        );
        let block_len: usize = staging[..rows].iter().map(|s| s.cells.len()).sum();
        let start = out.cells.len();
        // A no-op while the bound holds (it is proven to).
        out.cells.reserve(block_len);
        out.bins.reserve(block_len);
        out.chords.reserve(block_len);
        copy_rows(
            &mut out.cells.spare_capacity_mut()[..block_len],
            staging[..rows].iter().map(|s| s.cells.as_slice()),
        );
        copy_rows(
            &mut out.bins.spare_capacity_mut()[..block_len],
            staging[..rows].iter().map(|s| s.bins.as_slice()),
        );
        copy_rows(
            &mut out.chords.spare_capacity_mut()[..block_len],
            staging[..rows].iter().map(|s| s.chords.as_slice()),
        );
        // SAFETY: `copy_rows` wrote all `block_len` places after `start`
        // in each of the three vectors (the rows' lengths sum to
        // `block_len`).
        unsafe {
            out.cells.set_len(start + block_len);
            out.bins.set_len(start + block_len);
            out.chords.set_len(start + block_len);
        }
        let mut end = *out.pixel_ptr.last().unwrap_or(&0);
        for stage in &staging[..rows] {
            for &count in &stage.counts {
                end += count;
                out.pixel_ptr.push(end);
            }
        }
    }
}

/// Image rows per block of `lower_into`: enough for both cores to have
/// several rows each, few enough that the staging (about 0.6 MB per
/// 640-pixel row of the paper's example) stays in cache.
const BLOCK_ROWS: usize = 16;

/// One image row's entries before they are placed.
#[derive(Default)]
struct RowStage {
    cells: Vec<u32>,
    bins: Vec<u32>,
    chords: Vec<f64>,
    counts: Vec<u64>,
}

/// Copies consecutive rows into `dest` (whose length is the rows' total),
/// in parallel.
fn copy_rows<'r, T: Copy + Send + Sync + 'r>(
    dest: &mut [std::mem::MaybeUninit<T>],
    rows: impl Iterator<Item = &'r [T]>,
) {
    let mut parts = Vec::new();
    let mut rest = dest;
    for row in rows {
        let (part, tail) = rest.split_at_mut(row.len());
        rest = tail;
        parts.push((part, row));
    }
    parts.into_par_iter().for_each(|(part, row)| {
        for (out, &value) in part.iter_mut().zip(row) {
            out.write(value);
        }
    });
}

/// The same result as `lower_with` by another route, scalar throughout
/// (every pixel by `pixel_entries`, never the packet walk; count every
/// pixel, then fill): the reference the tests hold the fast path to.
/// (`pixel_count` and this function exist for the tests alone.)
pub fn lower_two_pass(
    grid: &Grid,
    width: u32,
    height: u32,
    range: &RangeAndSlices,
    pose: &SensorPose,
) -> Incidence {
    let axes = &GridAxes::new(grid);
    let squares = &squared_offsets(axes, pose.position_m);
    let mut out = Incidence {
        n_cells: grid.n_cells(),
        width,
        height,
        pixel_ptr: vec![0],
        cells: Vec::new(),
        bins: Vec::new(),
        chords: Vec::new(),
    };
    let n_pixels = width as usize * height as usize;
    if n_pixels == 0 {
        return out;
    }
    let mut counts = vec![0u32; n_pixels];
    counts
        .par_chunks_mut(width as usize)
        .enumerate()
        .for_each_init(Vec::new, |scratch, (v, row)| {
            for (u, count) in row.iter_mut().enumerate() {
                *count = pixel_count(
                    axes,
                    grid,
                    pose,
                    range,
                    squares,
                    (u as u32, v as u32),
                    scratch,
                );
            }
        });
    out.pixel_ptr.reserve(n_pixels);
    let mut total = 0u64;
    for &c in &counts {
        total += c as u64;
        out.pixel_ptr.push(total);
    }
    out.cells.resize(total as usize, 0);
    out.bins.resize(total as usize, 0);
    out.chords.resize(total as usize, 0.0);
    let mut parts = Vec::with_capacity(height as usize);
    let (mut cells_rest, mut bins_rest, mut chords_rest) = (
        out.cells.as_mut_slice(),
        out.bins.as_mut_slice(),
        out.chords.as_mut_slice(),
    );
    for v in 0..height as usize {
        let len =
            (out.pixel_ptr[(v + 1) * width as usize] - out.pixel_ptr[v * width as usize]) as usize;
        let (cells_row, tail) = cells_rest.split_at_mut(len);
        cells_rest = tail;
        let (bins_row, tail) = bins_rest.split_at_mut(len);
        bins_rest = tail;
        let (chords_row, tail) = chords_rest.split_at_mut(len);
        chords_rest = tail;
        parts.push((v, cells_row, bins_row, chords_row));
    }
    parts.into_par_iter().for_each_init(
        Vec::new,
        |scratch, (v, cells_row, bins_row, chords_row)| {
            let mut offset = 0;
            for u in 0..width {
                scratch.clear();
                pixel_entries(axes, grid, pose, range, squares, (u, v as u32), scratch);
                // Pass 1 counted the same traversal, so the lengths agree.
                let n = scratch.len().min(cells_row.len() - offset);
                for (k, entry) in scratch[..n].iter().enumerate() {
                    cells_row[offset + k] = entry.cell;
                    bins_row[offset + k] = range.bin(entry.depth_m);
                    chords_row[offset + k] = entry.chord_m;
                }
                offset += n;
            }
        },
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The squared-depth window decides exactly as the square root does,
        /// also for squared depths within a few ulps of either end.
        #[test]
        fn depth_window_is_exact_near_its_ends(
            range_min_m in 0.0f64..2.0,
            length_m in 0.01f64..5.0,
            end in any::<bool>(),
            ulps in -64i64..64,
        ) {
            let range = RangeAndSlices { range_min_m, range_max_m: range_min_m + length_m, slice_m: 0.02, subrays: 1, growth: 0.0 };
            let window = DepthWindow::new(&range);
            let edge = if end { range.range_max_m } else { range.range_min_m };
            let edge_sq = edge * edge;
            let depth_sq = f64::from_bits((edge_sq.to_bits() as i64 + ulps).max(0) as u64);
            let depth_m = depth_sq.sqrt();
            prop_assert_eq!(window.holds(depth_sq), range.range_min_m <= depth_m && depth_m < range.range_max_m);
        }
    }

    proptest! {
        /// Widening slices: the closed form of `bin` agrees with walking
        /// the boundaries `b_i+1 = b_i + slice + growth b_i` one by one,
        /// and `bin_start_m` inverts it.
        #[test]
        fn widening_slices_bin_as_the_boundaries_say(
            range_min_m in 0.0f64..1.0,
            slice_m in 0.002f64..0.05,
            growth in 0.0001f64..0.05,
            depth_m in 0.0f64..6.0,
        ) {
            let range = RangeAndSlices { range_min_m, range_max_m: 7.0, slice_m, subrays: 1, growth };
            let depth_m = range_min_m + depth_m;
            let mut b = range_min_m;
            let mut bin = 0u32;
            while b + slice_m + growth * b <= depth_m {
                b += slice_m + growth * b;
                bin += 1;
            }
            // Away from a boundary (by more than rounding), the two agree.
            let next = b + slice_m + growth * b;
            if depth_m - b > 1e-9 && next - depth_m > 1e-9 {
                prop_assert_eq!(range.bin(depth_m), bin);
            }
            prop_assert!((range.bin_start_m(bin) - b).abs() < 1e-9 * (1.0 + b));
        }
    }

    #[test]
    fn widening_slices_widen_and_none_is_uniform() {
        let flat = RangeAndSlices {
            range_min_m: 0.5,
            range_max_m: 5.0,
            slice_m: 0.02,
            subrays: 1,
            growth: 0.0,
        };
        assert_eq!(flat.bin(0.5 + 0.02 * 10.5), 10);
        let wide = RangeAndSlices {
            growth: 0.01,
            ..flat
        };
        // Slice widths grow: 2 cm + 1 % of the depth.
        let width = |i: u32| wide.bin_start_m(i + 1) - wide.bin_start_m(i);
        assert!((width(0) - (0.02 + 0.01 * 0.5)).abs() < 1e-12);
        assert!(width(50) > width(0) * 1.5);
    }

    #[test]
    fn equal_depths_are_ordered_by_cell_index() {
        let entry = |depth_m, cell| Entry {
            depth_m,
            cell,
            chord_m: cell as f64,
        };
        let mut entries = vec![entry(1.0, 7), entry(1.0, 3), entry(2.0, 1), entry(0.5, 9)];
        insertion_sort(&mut entries);
        assert_eq!(
            entries,
            vec![entry(0.5, 9), entry(1.0, 3), entry(1.0, 7), entry(2.0, 1)]
        );
    }
}
