//! Stage 3 (lower): one sensor at one pose -> its `Incidence` (MODEL.md
//! section 4): per pixel the cells its ray or k x k sub-rays cross, clipped
//! to the range, ordered by centre depth and binned into depth slices; and
//! the reference forms derived from it (the faer matrix A, the row labels,
//! the seen vector E).

use super::geom::{mat_vec, normalize};
use super::traverse::{GridAxes, Ray, traverse};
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
        }
    }

    /// The depth bin of a centre depth.
    #[inline(always)]
    pub fn bin(&self, depth_m: f64) -> u32 {
        let bin = ((depth_m - self.range_min_m) / self.slice_m).floor();
        if bin >= u32::MAX as f64 {
            u32::MAX
        } else {
            bin.max(0.0) as u32
        }
    }
}

/// The unit world direction of the ray through image point `(u, v)` (pixel
/// units, pixel centres at `+0.5`): `R K^-1 (u, v, 1)`, normalised.
pub fn ray_direction(pose: &SensorPose, u: f64, v: f64) -> Option<Vec3> {
    let k = &pose.k;
    let y = (v - k[1][2]) / k[1][1];
    let x = (u - k[0][2] - k[0][1] * y) / k[0][0];
    normalize(mat_vec(&pose.rotation, [x, y, 1.0]))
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

/// The entries of one pixel, appended to `out` as `(depth, cell)` sorted by
/// depth, ties by cell index, each cell once.
fn pixel_entries(
    axes: &GridAxes,
    grid: &Grid,
    pose: &SensorPose,
    range: &RangeAndSlices,
    squares: &[Vec<f64>; 3],
    (u, v): (u32, u32),
    out: &mut Vec<(f64, u32)>,
) {
    let start = out.len();
    let margin = depth_margin_m(grid);
    let t_lo = (range.range_min_m - margin).max(0.0);
    let t_hi = range.range_max_m + margin;
    let nx = grid.dims[0];
    let nxy = grid.dims[0] * grid.dims[1];
    let [sq_x, sq_y, sq_z] = squares;
    for (pu, pv) in subray_points(u, v, range.subrays) {
        let Some(dir) = ray_direction(pose, pu, pv) else {
            continue;
        };
        let ray = Ray::new(pose.position_m, dir);
        traverse(axes, &ray, t_lo, t_hi, |ix, iy, iz| {
            let depth_m = (sq_x[ix] + sq_y[iy] + sq_z[iz]).sqrt();
            if range.range_min_m <= depth_m && depth_m < range.range_max_m {
                out.push((depth_m, (ix + nx * iy + nxy * iz) as u32));
            }
        });
    }
    let entries = &mut out[start..];
    if range.subrays > 1 {
        entries.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut write = start;
        for read in start..out.len() {
            if write == start || out[read].1 != out[write - 1].1 {
                out[write] = out[read];
                write += 1;
            }
        }
        out.truncate(write);
    } else {
        insertion_sort(entries);
    }
}

/// Insertion sort by (depth, cell): the traversal order is almost the depth
/// order, so this is close to linear.
fn insertion_sort(entries: &mut [(f64, u32)]) {
    let before = |a: &(f64, u32), b: &(f64, u32)| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1);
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

/// Lowers one sensor at one pose (MODEL.md section 4).
///
/// Per pixel `p = v * width + u`: the cells crossed by its central ray (or
/// the union over its k x k sub-rays; see `traverse` for which cells a ray
/// crosses) whose centre depth is in `[range_min, range_max)`, sorted by
/// centre depth, ties by cell index, with their bins. Rows of the image are
/// lowered in parallel and concatenated in pixel order, so the result does
/// not depend on the number of threads. A pose with a non-finite focal
/// centre, or rays that miss the grid, give pixels without entries.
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
    let axes = GridAxes::new(grid);
    let squares = squared_offsets(&axes, pose.position_m);
    let rows: Vec<(Vec<u32>, Vec<u32>, Vec<u32>)> = (0..height)
        .into_par_iter()
        .map(|v| {
            let mut entries: Vec<(f64, u32)> = Vec::new();
            let mut counts = Vec::with_capacity(width as usize);
            let mut cells = Vec::new();
            let mut bins = Vec::new();
            for u in 0..width {
                entries.clear();
                pixel_entries(&axes, grid, pose, range, &squares, (u, v), &mut entries);
                counts.push(entries.len() as u32);
                cells.extend(entries.iter().map(|e| e.1));
                bins.extend(entries.iter().map(|e| range.bin(e.0)));
            }
            (counts, cells, bins)
        })
        .collect();
    concatenate(grid.n_cells(), width, height, rows)
}

/// Joins the per-row results into one `Incidence`, copying rows in parallel
/// into their final places.
fn concatenate(
    n_cells: usize,
    width: u32,
    height: u32,
    rows: Vec<(Vec<u32>, Vec<u32>, Vec<u32>)>,
) -> Incidence {
    let n_pixels = width as usize * height as usize;
    let mut pixel_ptr = Vec::with_capacity(n_pixels + 1);
    pixel_ptr.push(0u64);
    let mut total = 0u64;
    for (counts, _, _) in &rows {
        for &c in counts {
            total += c as u64;
            pixel_ptr.push(total);
        }
    }
    let mut cells = vec![0u32; total as usize];
    let mut bins = vec![0u32; total as usize];
    let mut cell_parts = Vec::with_capacity(rows.len());
    let mut bin_parts = Vec::with_capacity(rows.len());
    let (mut cell_rest, mut bin_rest) = (cells.as_mut_slice(), bins.as_mut_slice());
    for (_, row_cells, _) in &rows {
        let (head, tail) = cell_rest.split_at_mut(row_cells.len());
        cell_parts.push(head);
        cell_rest = tail;
        let (head, tail) = bin_rest.split_at_mut(row_cells.len());
        bin_parts.push(head);
        bin_rest = tail;
    }
    rows.into_par_iter()
        .zip(cell_parts)
        .zip(bin_parts)
        .for_each(|(((_, row_cells, row_bins), cell_out), bin_out)| {
            cell_out.copy_from_slice(&row_cells);
            bin_out.copy_from_slice(&row_bins);
        });
    Incidence {
        n_cells,
        width,
        height,
        pixel_ptr,
        cells,
        bins,
    }
}
