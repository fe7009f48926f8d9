//! Stage 3 (lower): exact voxel traversal of one ray through the cell grid
//! (Amanatides and Woo), the inner loop of `lower_sensor`.
//!
//! **Which cells a ray crosses.** Cells are node-centred: cell `i` along
//! axis `a` spans `[b_a(i), b_a(i + 1))` with `b_a(j) = origin_m[a] - h/2 +
//! j h`, so the grid box is `origin - h/2 .. origin + (dims - 1) h + h/2`. The
//! ray `F + t d, t >= 0` crosses a cell when it meets the cell's half-open
//! cube in a segment of positive length. Per axis with `d_a != 0` the ray is
//! inside the slab of cell `i` for `t` between the crossing times
//! `t_a(j) = (b_a(j) - F_a) * (1 / d_a)` of its two faces; with `d_a == 0`
//! it is inside for every t when `b_a(i) <= F_a < b_a(i + 1)`, else never.
//! A cell is crossed iff `max(t_lo, enter_x, enter_y, enter_z) <
//! min(t_hi, exit_x, exit_y, exit_z)`.
//!
//! That definition settles the degenerate rays: a ray through an edge or a
//! corner steps every tied axis at once and does not visit the cells it only
//! touches in a point; a ray lying in a face plane belongs to the cell on the
//! upper side of the face (half-open cubes); a ray that misses the box, or
//! starts outside it looking away, crosses nothing; a focal centre inside the
//! grid starts in its own cell. Because the traversal and
//! `cell_interval` (the brute-force slab test the tests use) compute the
//! same crossing times with the same operations, they agree exactly, ties
//! included.

use super::Grid;
use crate::ir::Vec3;

/// The face coordinates and cell centres of a grid along each axis,
/// computed once so that every ray uses bit-identical values.
#[derive(Debug, Clone)]
pub struct GridAxes {
    /// `faces[a][j] = origin_m[a] - h/2 + j h`, `j = 0..=dims[a]`.
    pub faces: [Vec<f64>; 3],
    /// `centres[a][i] = origin_m[a] + i h` (the same values as `Grid::centre`).
    pub centres: [Vec<f64>; 3],
    pub dims: [usize; 3],
}

impl GridAxes {
    pub fn new(grid: &Grid) -> Self {
        let h = grid.cell_m;
        let faces = std::array::from_fn(|a| {
            let first = grid.origin_m[a] - 0.5 * h;
            (0..=grid.dims[a]).map(|j| first + j as f64 * h).collect()
        });
        let centres = std::array::from_fn(|a| {
            (0..grid.dims[a])
                .map(|i| grid.origin_m[a] + i as f64 * h)
                .collect()
        });
        GridAxes {
            faces,
            centres,
            dims: grid.dims,
        }
    }
}

/// A ray `origin + t dir`. `inv_dir[a]` is `1 / dir[a]` (unused when
/// `dir[a] == 0`).
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    pub origin_m: Vec3,
    pub dir: Vec3,
    pub inv_dir: Vec3,
}

impl Ray {
    pub fn new(origin_m: Vec3, dir: Vec3) -> Self {
        let inv_dir = dir.map(|d| if d != 0.0 { 1.0 / d } else { 0.0 });
        Ray {
            origin_m,
            dir,
            inv_dir,
        }
    }

    /// The parameter at which the ray crosses face `j` of axis `a`.
    #[inline(always)]
    fn face_time(&self, axes: &GridAxes, a: usize, j: usize) -> f64 {
        (axes.faces[a][j] - self.origin_m[a]) * self.inv_dir[a]
    }
}

/// The parameter interval `[enter, exit)` in which the ray is inside the
/// slab of cell `i` along axis `a`, or `None` when it never is. This is the
/// per-axis slab test of the definition above.
pub fn axis_interval(axes: &GridAxes, ray: &Ray, a: usize, i: usize) -> Option<(f64, f64)> {
    let d = ray.dir[a];
    if d > 0.0 {
        Some((ray.face_time(axes, a, i), ray.face_time(axes, a, i + 1)))
    } else if d < 0.0 {
        Some((ray.face_time(axes, a, i + 1), ray.face_time(axes, a, i)))
    } else {
        let o = ray.origin_m[a];
        (axes.faces[a][i] <= o && o < axes.faces[a][i + 1])
            .then_some((f64::NEG_INFINITY, f64::INFINITY))
    }
}

/// The brute-force slab test for one cell: the interval of positive length
/// in which the ray (restricted to `[t_lo, t_hi]`) is inside the cell, if any.
pub fn cell_interval(
    axes: &GridAxes,
    ray: &Ray,
    cell: [usize; 3],
    t_lo: f64,
    t_hi: f64,
) -> Option<(f64, f64)> {
    let mut enter = t_lo;
    let mut exit = t_hi;
    for (a, &i) in cell.iter().enumerate() {
        let (e, x) = axis_interval(axes, ray, a, i)?;
        enter = enter.max(e);
        exit = exit.min(x);
    }
    (enter < exit).then_some((enter, exit))
}

/// The part `[t_start, t_end)` of `[t_lo, t_hi]` in which the ray is inside
/// the grid box, and the cell index of every axis the ray does not move
/// along; `None` when that part is empty.
fn clip(axes: &GridAxes, ray: &Ray, t_lo: f64, t_hi: f64) -> Option<(f64, f64, [usize; 3])> {
    let finite = ray.origin_m.iter().chain(&ray.dir).all(|v| v.is_finite());
    if !finite || axes.dims.contains(&0) || t_lo.is_nan() || t_hi.is_nan() {
        return None;
    }
    let mut index = [0usize; 3];
    let mut t_start = t_lo;
    let mut t_end = t_hi;
    for (a, cell) in index.iter_mut().enumerate() {
        let n = axes.dims[a];
        let d = ray.dir[a];
        if d > 0.0 {
            t_start = t_start.max(ray.face_time(axes, a, 0));
            t_end = t_end.min(ray.face_time(axes, a, n));
        } else if d < 0.0 {
            t_start = t_start.max(ray.face_time(axes, a, n));
            t_end = t_end.min(ray.face_time(axes, a, 0));
        } else {
            let o = ray.origin_m[a];
            let faces = &axes.faces[a];
            if !(faces[0] <= o && o < faces[n]) {
                return None;
            }
            // The first face above o, minus one: b(i) <= o < b(i + 1).
            *cell = faces.partition_point(|&f| f <= o) - 1;
        }
    }
    (t_start < t_end).then_some((t_start, t_end, index))
}

/// An upper bound on the number of cells `traverse` visits, in O(1): one
/// plus the faces crossed per axis between the clipped ends, estimated from
/// the end points with two cells of slack per axis, and never more than
/// `nx + ny + nz`, which bounds the cells any line crosses.
pub fn visit_bound(axes: &GridAxes, ray: &Ray, t_lo: f64, t_hi: f64) -> usize {
    let Some((t_start, t_end, _)) = clip(axes, ray, t_lo, t_hi) else {
        return 0;
    };
    let mut bound = 1usize;
    for a in 0..3 {
        let h = axes.faces[a][1] - axes.faces[a][0];
        let cell_at = |t: f64| ((ray.origin_m[a] + t * ray.dir[a] - axes.faces[a][0]) / h).floor();
        let crossed = (cell_at(t_end) - cell_at(t_start)).abs();
        bound += if crossed.is_finite() {
            crossed.min(1e9) as usize + 2
        } else {
            axes.dims[a]
        };
    }
    bound.min(axes.dims.iter().sum())
}

/// Visits, in order of increasing t, every cell the ray crosses within
/// `[t_lo, t_hi]` (see the module doc), calling `visit(ix, iy, iz, chord)`
/// once per cell, where `chord > 0` is the length of the parameter interval
/// the ray spends in the cell (the exit time minus the entry time, clipped
/// to the window: metres when the direction is a unit vector). Non-finite
/// origins or directions cross nothing.
#[inline]
pub fn traverse(
    axes: &GridAxes,
    ray: &Ray,
    t_lo: f64,
    t_hi: f64,
    mut visit: impl FnMut(usize, usize, usize, f64),
) {
    let mut walk = Walk::new(axes, ray, t_lo, t_hi);
    while !walk.done {
        if let Some(([x, y, z], chord)) = walk.step(axes) {
            visit(x, y, z, chord);
        }
    }
}

/// The state of one ray's traversal, advanced one face crossing at a time
/// by `Walk::step`. Callers that traverse several rays interleave their
/// walks: each step is a chain of dependent operations (compare, select,
/// load the next face, subtract, multiply), and independent rays let the
/// processor overlap those chains.
#[derive(Debug, Clone)]
pub struct Walk {
    /// No more cells.
    pub done: bool,
    pub(super) index: [usize; 3],
    pub(super) next_time: [f64; 3],
    pub(super) t_current: f64,
    pub(super) t_end: f64,
    /// Per axis: the index change of a step (wrapping -1 for a negative
    /// direction) and the face ahead of the cell (0 or 1 above its index).
    pub(super) delta: [usize; 3],
    pub(super) ahead: [usize; 3],
    origin_m: Vec3,
    inv_dir: Vec3,
}

impl Walk {
    /// The walk of `ray` within `[t_lo, t_hi]`, positioned at its first cell.
    pub fn new(axes: &GridAxes, ray: &Ray, t_lo: f64, t_hi: f64) -> Self {
        let mut walk = Walk {
            done: true,
            index: [0; 3],
            next_time: [f64::INFINITY; 3],
            t_current: 0.0,
            t_end: 0.0,
            delta: [0; 3],
            ahead: [0; 3],
            origin_m: ray.origin_m,
            inv_dir: ray.inv_dir,
        };
        let Some((t_start, t_end, mut index)) = clip(axes, ray, t_lo, t_hi) else {
            return walk;
        };
        // The cell of each moving axis at t_start: enter(i) <= t_start < exit(i).
        for (a, cell) in index.iter_mut().enumerate() {
            let n = axes.dims[a];
            let d = ray.dir[a];
            if d == 0.0 {
                continue;
            }
            let position = ray.origin_m[a] + t_start * d;
            let guess =
                ((position - axes.faces[a][0]) / (axes.faces[a][1] - axes.faces[a][0])).floor();
            let mut i = if guess.is_finite() {
                guess.clamp(0.0, (n - 1) as f64) as usize
            } else {
                0
            };
            if d > 0.0 {
                while i + 1 < n && ray.face_time(axes, a, i + 1) <= t_start {
                    i += 1;
                }
                while i > 0 && ray.face_time(axes, a, i) > t_start {
                    i -= 1;
                }
                walk.next_time[a] = ray.face_time(axes, a, i + 1);
                walk.delta[a] = 1;
                walk.ahead[a] = 1;
            } else {
                while i > 0 && ray.face_time(axes, a, i) <= t_start {
                    i -= 1;
                }
                while i + 1 < n && ray.face_time(axes, a, i + 1) > t_start {
                    i += 1;
                }
                walk.next_time[a] = ray.face_time(axes, a, i);
                walk.delta[a] = usize::MAX;
            }
            *cell = i;
        }
        walk.index = index;
        walk.t_current = t_start;
        walk.t_end = t_end;
        walk.done = false;
        walk
    }

    /// Crosses the next face: returns the cell left behind and the length of
    /// the interval the ray was inside it (`t_next - t_current`), if that is
    /// positive, and sets `done` after the last cell.
    ///
    /// One axis at a time: at a tie the cell entered first has an interval
    /// of zero length and is not returned, which gives the same cells as
    /// stepping every tied axis at once. The axis is chosen with comparisons
    /// and selects rather than branches (which would mispredict about once
    /// in three steps); the three next face times are recomputed (L1 loads)
    /// and the stepped one kept.
    #[inline(always)]
    pub fn step(&mut self, axes: &GridAxes) -> Option<([usize; 3], f64)> {
        let [tx, ty, tz] = self.next_time;
        let [ix, iy, iz] = self.index;
        let x_first = (tx <= ty) & (tx <= tz);
        let y_first = !x_first & (ty <= tz);
        let z_first = !x_first & !y_first;
        let t_face = if x_first {
            tx
        } else if y_first {
            ty
        } else {
            tz
        };
        let t_next = if t_face < self.t_end {
            t_face
        } else {
            self.t_end
        };
        let crossed = (t_next > self.t_current).then_some(([ix, iy, iz], t_next - self.t_current));
        if t_next >= self.t_end {
            self.done = true;
            return crossed;
        }
        let ix = ix.wrapping_add(self.delta[0] & (x_first as usize).wrapping_neg());
        let iy = iy.wrapping_add(self.delta[1] & (y_first as usize).wrapping_neg());
        let iz = iz.wrapping_add(self.delta[2] & (z_first as usize).wrapping_neg());
        let [nx, ny, nz] = axes.dims;
        if ix >= nx || iy >= ny || iz >= nz {
            self.done = true;
            return crossed;
        }
        let [faces_x, faces_y, faces_z] = &axes.faces;
        let new_tx = (faces_x[(ix + self.ahead[0]).min(nx)] - self.origin_m[0]) * self.inv_dir[0];
        let new_ty = (faces_y[(iy + self.ahead[1]).min(ny)] - self.origin_m[1]) * self.inv_dir[1];
        let new_tz = (faces_z[(iz + self.ahead[2]).min(nz)] - self.origin_m[2]) * self.inv_dir[2];
        self.next_time = [
            if x_first { new_tx } else { tx },
            if y_first { new_ty } else { ty },
            if z_first { new_tz } else { tz },
        ];
        self.index = [ix, iy, iz];
        self.t_current = t_next;
        crossed
    }
}
