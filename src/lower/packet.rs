//! Stage 3 (lower), the fast path: four pixels' rays walked at once in the
//! lanes of 256-bit vectors (AVX2, detected at run time), each lane giving
//! exactly the entries `pixel_entries` gives for its pixel.
//!
//! **Why.** The scalar walk (`traverse::Walk`) is bound by one chain of
//! dependent operations per step: compare the three next face times, step
//! the chosen axis, compute that axis's next face time, compare again
//! (about 17 cycles per cell on the development machine). Four rays in
//! four lanes run four such chains for the price of one, and the depth,
//! range test, bin and cell index of each visited cell are computed in the
//! same vectors.
//!
//! **Why the result is the same, bit for bit.** Every value is computed
//! with the same IEEE operations, on the same operands, in the same order
//! as the scalar code: face coordinates `first + j h` and face times
//! `(face - F) (1 / d)` as `GridAxes` and `Walk` compute them, cell centres
//! `origin + i h` and squared offsets `(c - F)^2` as `squared_offsets`,
//! the range test of `DepthWindow::holds`, the bin of `RangeAndSlices::bin`
//! (a truncating conversion of a non-negative quotient is the floor). The
//! vector minimum `min(a, b)` is `a < b ? a : b`, the scalar code's select,
//! and the axis choice uses the same comparisons in the same tie order.
//! Lanes only differ from the scalar walk in that they are walked together.
//! One thing the scalar path does that a lane does not is sorting: a lane
//! checks that its cells come in order of (centre depth, cell index), which
//! is the traversal order for every ray measured so far, and reports a ray
//! for which they do not; the caller then lowers that pixel by the scalar
//! path, which sorts.
//!
//! Cell indices and bins are converted to 32-bit signed integers in the
//! lanes, so `Packet::new` declines grids of 2^31 cells or more and depth
//! ranges of 2^31 bins or more (the scalar path takes those).

use super::incidence::{DepthWindow, RangeAndSlices};
use super::traverse::{GridAxes, Ray, Walk};
use super::{Grid, SensorPose};

/// Rays per packet.
pub const LANES: usize = 4;

/// The entries of the (up to) four pixels of one packet.
#[derive(Debug, Clone)]
pub struct PacketOut {
    /// Per lane, `len[l]` entries in `cells[l][..len[l]]`, `bins[l][..len[l]]`.
    pub cells: [Vec<u32>; LANES],
    pub bins: [Vec<u32>; LANES],
    pub len: [usize; LANES],
    /// Whether the lane's entries are complete and in order; when false the
    /// caller lowers that pixel by the scalar path.
    pub ok: [bool; LANES],
}

impl PacketOut {
    /// The entries of lane `l`, when the lane succeeded.
    pub fn lane(&self, l: usize) -> Option<(&[u32], &[u32])> {
        self.ok[l].then(|| (&self.cells[l][..self.len[l]], &self.bins[l][..self.len[l]]))
    }
}

/// The per-pose constants of the packet walk.
#[derive(Debug, Clone)]
pub struct Packet {
    /// Steps a walk can take at most (`nx + ny + nz`: every step moves one
    /// index one place towards the grid's side), plus one.
    cap: usize,
    first_face: [f64; 3],
    centre_origin: [f64; 3],
    cell_m: f64,
    nx_f: f64,
    nxy_f: f64,
    focal_m: [f64; 3],
    window: DepthWindow,
    range_min_m: f64,
    slice_m: f64,
    t_lo: f64,
    t_hi: f64,
}

impl Packet {
    /// The packet walk for one pose, or `None` when this machine has no
    /// AVX2 or the grid or the depth range is too large for 32-bit lanes.
    pub fn new(
        grid: &Grid,
        axes: &GridAxes,
        pose: &SensorPose,
        range: &RangeAndSlices,
        window: (f64, f64),
    ) -> Option<Packet> {
        if !avx2_available() || range.subrays != 1 {
            return None;
        }
        let n_cells = grid.n_cells();
        if n_cells == 0 || n_cells >= 1 << 31 {
            return None;
        }
        // The largest bin any cell can have: its centre is at most the
        // farthest box corner away.
        let farthest_m = (0..8)
            .map(|corner| {
                (0..3)
                    .map(|a| {
                        let face = if corner >> a & 1 == 0 {
                            axes.faces[a][0]
                        } else {
                            axes.faces[a][grid.dims[a]]
                        };
                        (face - pose.position_m[a]).powi(2)
                    })
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let max_bin = (farthest_m - range.range_min_m) / range.slice_m;
        let bins_fit = max_bin.is_finite() && max_bin < (1u64 << 30) as f64;
        if !bins_fit || !pose.position_m.iter().all(|v| v.is_finite()) {
            return None;
        }
        let h = grid.cell_m;
        Some(Packet {
            cap: grid.dims.iter().sum::<usize>() + 1,
            first_face: [axes.faces[0][0], axes.faces[1][0], axes.faces[2][0]],
            centre_origin: grid.origin_m,
            cell_m: h,
            nx_f: grid.dims[0] as f64,
            nxy_f: (grid.dims[0] * grid.dims[1]) as f64,
            focal_m: pose.position_m,
            window: DepthWindow::new(range),
            range_min_m: range.range_min_m,
            slice_m: range.slice_m,
            t_lo: window.0,
            t_hi: window.1,
        })
    }

    /// Buffers for `walk`.
    pub fn out(&self) -> PacketOut {
        PacketOut {
            cells: std::array::from_fn(|_| vec![0; self.cap]),
            bins: std::array::from_fn(|_| vec![0; self.cap]),
            len: [0; LANES],
            ok: [false; LANES],
        }
    }

    /// Walks the rays `F + t dir` of up to four directions (`None`: a lane
    /// without a ray, which gets no entries) into `out`.
    pub fn walk(&self, axes: &GridAxes, dirs: &[Option<[f64; 3]>; LANES], out: &mut PacketOut) {
        let mut init = LaneInit::default();
        for (l, dir) in dirs.iter().enumerate() {
            let walk =
                dir.map(|d| Walk::new(axes, &Ray::new(self.focal_m, d), self.t_lo, self.t_hi));
            match (dir, walk) {
                (Some(d), Some(w)) if !w.done => init.set(l, &Ray::new(self.focal_m, *d), &w),
                _ => {}
            }
        }
        for lane in 0..LANES {
            if out.cells[lane].len() < self.cap {
                out.cells[lane].resize(self.cap, 0);
                out.bins[lane].resize(self.cap, 0);
            }
        }
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: `Packet::new` returned Some, so AVX2 is available; the
            // buffers hold `cap` entries (checked just above), and
            // `walk_avx2` writes at most one entry per step for at most
            // `cap - 1` steps.
            unsafe { avx2::walk(self, &init, out) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = init;
            out.ok = [false; LANES];
        }
    }
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The starting state of the four lanes, laid out for vector loads. A lane
/// without a ray is inactive (`active = 0`).
#[derive(Debug, Clone, Copy)]
struct LaneInit {
    next_time: [[f64; LANES]; 3],
    index: [[f64; LANES]; 3],
    delta: [[f64; LANES]; 3],
    ahead: [[f64; LANES]; 3],
    inv_dir: [[f64; LANES]; 3],
    t_current: [f64; LANES],
    t_end: [f64; LANES],
    active: [f64; LANES],
}

impl Default for LaneInit {
    fn default() -> Self {
        LaneInit {
            next_time: [[f64::INFINITY; LANES]; 3],
            index: [[0.0; LANES]; 3],
            delta: [[0.0; LANES]; 3],
            ahead: [[0.0; LANES]; 3],
            inv_dir: [[0.0; LANES]; 3],
            t_current: [0.0; LANES],
            t_end: [0.0; LANES],
            active: [0.0; LANES],
        }
    }
}

impl LaneInit {
    fn set(&mut self, l: usize, ray: &Ray, walk: &Walk) {
        for a in 0..3 {
            self.next_time[a][l] = walk.next_time[a];
            self.index[a][l] = walk.index[a] as f64;
            self.delta[a][l] = match walk.delta[a] {
                0 => 0.0,
                1 => 1.0,
                _ => -1.0,
            };
            self.ahead[a][l] = walk.ahead[a] as f64;
            self.inv_dir[a][l] = ray.inv_dir[a];
        }
        self.t_current[l] = walk.t_current;
        self.t_end[l] = walk.t_end;
        self.active[l] = f64::from_bits(u64::MAX);
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{LANES, LaneInit, Packet, PacketOut};
    use std::arch::x86_64::*;

    /// The lockstep walk of four lanes (see the module doc for why each
    /// operation matches the scalar code).
    ///
    /// # Safety
    /// AVX2 must be available, and every buffer of `out` must hold at least
    /// `packet.cap` entries.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn walk(packet: &Packet, init: &LaneInit, out: &mut PacketOut) {
        let load = |v: &[f64; LANES]| unsafe { _mm256_loadu_pd(v.as_ptr()) };
        let splat = |v: f64| _mm256_set1_pd(v);
        let [mut tx, mut ty, mut tz] = init.next_time.each_ref().map(load);
        let [mut ix, mut iy, mut iz] = init.index.each_ref().map(load);
        let [dx, dy, dz] = init.delta.each_ref().map(load);
        let [ax, ay, az] = init.ahead.each_ref().map(load);
        let [inv_x, inv_y, inv_z] = init.inv_dir.each_ref().map(load);
        let mut t_current = load(&init.t_current);
        let t_end = load(&init.t_end);
        let mut active = load(&init.active);
        let [first_x, first_y, first_z] = packet.first_face.map(splat);
        let [centre_x, centre_y, centre_z] = packet.centre_origin.map(splat);
        let [f_x, f_y, f_z] = packet.focal_m.map(splat);
        let h = splat(packet.cell_m);
        let nx = splat(packet.nx_f);
        let nxy = splat(packet.nxy_f);
        let window = &packet.window;
        let safe_min_sq = splat(window.safe_min_sq());
        let safe_max_sq = splat(window.safe_max_sq());
        let range_min = splat(window.range_min_m());
        let range_max = splat(window.range_max_m());
        let bin_min = splat(packet.range_min_m);
        let slice = splat(packet.slice_m);
        let ones = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
        let mut previous_sq = splat(f64::NEG_INFINITY);
        let above = splat(1.0 + 1e-12);
        let mut in_order = ones;
        let mut len = [0usize; LANES];
        let [c0, c1, c2, c3] = &mut out.cells;
        let [b0, b1, b2, b3] = &mut out.bins;
        let (c0, c1, c2, c3) = (
            c0.as_mut_ptr(),
            c1.as_mut_ptr(),
            c2.as_mut_ptr(),
            c3.as_mut_ptr(),
        );
        let (b0, b1, b2, b3) = (
            b0.as_mut_ptr(),
            b1.as_mut_ptr(),
            b2.as_mut_ptr(),
            b3.as_mut_ptr(),
        );
        let mut finished = false;
        for _ in 0..packet.cap - 1 {
            // The axis choice of `Walk::step`: x on ties with y or z, then y.
            let x_first = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LE_OQ>(tx, ty),
                _mm256_cmp_pd::<_CMP_LE_OQ>(tx, tz),
            );
            let y_first = _mm256_andnot_pd(x_first, _mm256_cmp_pd::<_CMP_LE_OQ>(ty, tz));
            let z_first = _mm256_andnot_pd(_mm256_or_pd(x_first, y_first), ones);
            let t_face = _mm256_min_pd(_mm256_min_pd(tx, ty), tz);
            let t_next = _mm256_min_pd(t_face, t_end);
            let crossed = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(t_next, t_current), active);
            // The cell left behind: centre depth, range test, bin, index.
            let offset = |centre: __m256d, i: __m256d, f: __m256d| {
                let d = _mm256_sub_pd(_mm256_add_pd(centre, _mm256_mul_pd(i, h)), f);
                _mm256_mul_pd(d, d)
            };
            let depth_sq = _mm256_add_pd(
                _mm256_add_pd(offset(centre_x, ix, f_x), offset(centre_y, iy, f_y)),
                offset(centre_z, iz, f_z),
            );
            let depth = _mm256_sqrt_pd(depth_sq);
            let holds = _mm256_or_pd(
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GT_OQ>(depth_sq, safe_min_sq),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(depth_sq, safe_max_sq),
                ),
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_LE_OQ>(range_min, depth),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(depth, range_max),
                ),
            );
            let emit = _mm256_and_pd(crossed, holds);
            let cell = _mm256_add_pd(
                _mm256_add_pd(ix, _mm256_mul_pd(nx, iy)),
                _mm256_mul_pd(nxy, iz),
            );
            let bin = _mm256_div_pd(_mm256_sub_pd(depth, bin_min), slice);
            // In order so far: each emitted cell's squared depth clearly
            // above the previous one's, so its depth (a correctly rounded
            // square root) strictly greater. A near tie, rare (two cells
            // about equally far from F, met one after the other), sends
            // the pixel to the scalar path, which sorts.
            let after = _mm256_cmp_pd::<_CMP_GT_OQ>(depth_sq, _mm256_mul_pd(previous_sq, above));
            in_order = _mm256_and_pd(in_order, _mm256_or_pd(after, _mm256_andnot_pd(emit, ones)));
            previous_sq = _mm256_blendv_pd(previous_sq, depth_sq, emit);
            let cell_i = _mm256_cvttpd_epi32(cell);
            let bin_i = _mm256_cvttpd_epi32(bin);
            let bits = _mm256_movemask_pd(emit) as usize;
            // SAFETY: at most one entry per step and at most cap - 1 steps,
            // so every len[l] < cap, the length of every buffer.
            unsafe {
                *c0.add(len[0]) = _mm_extract_epi32::<0>(cell_i) as u32;
                *c1.add(len[1]) = _mm_extract_epi32::<1>(cell_i) as u32;
                *c2.add(len[2]) = _mm_extract_epi32::<2>(cell_i) as u32;
                *c3.add(len[3]) = _mm_extract_epi32::<3>(cell_i) as u32;
                *b0.add(len[0]) = _mm_extract_epi32::<0>(bin_i) as u32;
                *b1.add(len[1]) = _mm_extract_epi32::<1>(bin_i) as u32;
                *b2.add(len[2]) = _mm_extract_epi32::<2>(bin_i) as u32;
                *b3.add(len[3]) = _mm_extract_epi32::<3>(bin_i) as u32;
            }
            len[0] += bits & 1;
            len[1] += (bits >> 1) & 1;
            len[2] += (bits >> 2) & 1;
            len[3] += (bits >> 3) & 1;
            // The end of the range, then the step and the grid's sides.
            active = _mm256_andnot_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(t_next, t_end), active);
            // No test of the grid's sides is needed: a lane in the last
            // cell along an axis has that axis's exit face next, whose time
            // (computed as `clip` computes it) bounds t_end, so choosing it
            // ends the lane above before it could step out.
            ix = _mm256_add_pd(ix, _mm256_and_pd(x_first, dx));
            iy = _mm256_add_pd(iy, _mm256_and_pd(y_first, dy));
            iz = _mm256_add_pd(iz, _mm256_and_pd(z_first, dz));
            if _mm256_movemask_pd(active) == 0 {
                finished = true;
                break;
            }
            // The next face time of the stepped axis.
            let face_time =
                |first: __m256d, i: __m256d, ahead: __m256d, f: __m256d, inv: __m256d| {
                    let face = _mm256_add_pd(first, _mm256_mul_pd(_mm256_add_pd(i, ahead), h));
                    _mm256_mul_pd(_mm256_sub_pd(face, f), inv)
                };
            tx = _mm256_blendv_pd(tx, face_time(first_x, ix, ax, f_x, inv_x), x_first);
            ty = _mm256_blendv_pd(ty, face_time(first_y, iy, ay, f_y, inv_y), y_first);
            tz = _mm256_blendv_pd(tz, face_time(first_z, iz, az, f_z, inv_z), z_first);
            t_current = _mm256_blendv_pd(t_current, t_next, active);
        }
        let order_bits = _mm256_movemask_pd(in_order) as usize;
        out.len = len;
        for (l, ok) in out.ok.iter_mut().enumerate() {
            *ok = finished && order_bits >> l & 1 == 1;
        }
    }
}
