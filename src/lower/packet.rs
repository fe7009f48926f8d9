//! Stage 3 (lower), the fast path: the rays of eight pixels walked at once
//! in the lanes of 512-bit vectors (AVX-512), or of four in 256-bit vectors
//! (AVX2), whichever the machine has (detected at run time), each lane
//! giving exactly the entries `pixel_entries` gives for its pixel.
//!
//! **Why.** The scalar walk (`traverse::Walk`) is bound by one chain of
//! dependent operations per step: compare the three next face times, step
//! the chosen axis, compute that axis's next face time, compare again
//! (about 17 cycles per cell on the development machine). Rays in lanes
//! run several such chains for the price of one, and the depth,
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
//! checks that each cell's squared centre depth is clearly above the one
//! before (so its depth strictly greater), which holds along every ray
//! measured so far, and reports a ray for which it does not (a near tie);
//! the caller then lowers that pixel by the scalar path, which sorts.
//! The grid-side test of `Walk::step` is left out: it never triggers (see
//! the kernels).
//!
//! Cell indices, bins and lane-buffer offsets are 32-bit signed integers in
//! the lanes, so `Packet::with_kernel` declines grids of 2^31 cells or
//! more, depth ranges of 2^30 bins or more, non-positive slice widths and
//! grids whose eight lane buffers would need offsets of 2^31 or more; the
//! scalar path lowers those.

use super::incidence::{DepthWindow, PixelEntries, RangeAndSlices};
use super::traverse::{GridAxes, Ray, Walk};
use super::{Grid, SensorPose};

/// Rays per packet at most (AVX-512; AVX2 packets have four).
pub const LANES: usize = 8;

/// The entries of the (up to) eight pixels of one packet.
#[derive(Debug, Clone)]
pub struct PacketOut {
    /// Lane `l`'s entries are `cells[l * cap..][..len[l]]`, likewise `bins`
    /// and `chords`.
    cells: Vec<u32>,
    bins: Vec<u32>,
    chords: Vec<f64>,
    cap: usize,
    len: [usize; LANES],
    /// Whether the lane's entries are complete and in order; when false the
    /// caller lowers that pixel by the scalar path.
    pub ok: [bool; LANES],
}

impl PacketOut {
    /// The entries of lane `l`, when the lane succeeded.
    pub fn lane(&self, l: usize) -> Option<PixelEntries<'_>> {
        let range = l * self.cap..l * self.cap + self.len[l];
        self.ok[l].then(|| PixelEntries {
            cells: &self.cells[range.clone()],
            bins: &self.bins[range.clone()],
            chords: &self.chords[range],
        })
    }
}

/// Which vector unit walks the lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Eight lanes of 512-bit vectors (AVX-512 F, VL and DQ).
    Avx512,
    /// Four lanes of 256-bit vectors.
    Avx2,
}

/// The kernels this machine can run, best first.
pub fn available_kernels() -> Vec<Kernel> {
    #[cfg(target_arch = "x86_64")]
    {
        let mut kernels = Vec::new();
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            kernels.push(Kernel::Avx512);
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            kernels.push(Kernel::Avx2);
        }
        kernels
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Vec::new()
    }
}

/// The per-pose constants of the packet walk.
#[derive(Debug, Clone)]
pub struct Packet {
    unit: Kernel,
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
        Self::with_kernel(vector_unit()?, grid, axes, pose, range, window)
    }

    /// As `new` with a given kernel, which must be one of
    /// `available_kernels()` (`None` otherwise).
    pub fn with_kernel(
        unit: Kernel,
        grid: &Grid,
        axes: &GridAxes,
        pose: &SensorPose,
        range: &RangeAndSlices,
        window: (f64, f64),
    ) -> Option<Packet> {
        // One focal centre for every lane, and bins of one width.
        if !available_kernels().contains(&unit)
            || range.subrays != 1
            || range.growth != 0.0
            || !pose.projection.shares_origin()
        {
            return None;
        }
        let n_cells = grid.n_cells();
        if n_cells == 0 || n_cells >= 1 << 31 {
            return None;
        }
        let cap = grid.dims.iter().sum::<usize>() + 1;
        let axes_fit =
            axes.dims == grid.dims && (0..3).all(|a| axes.faces[a].len() == grid.dims[a] + 1);
        if !lane_indices_fit(grid.dims) || !axes_fit {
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
        let bins_fit = range.slice_m > 0.0 && max_bin.is_finite() && max_bin < (1u64 << 30) as f64;
        if !bins_fit || !pose.position_m.iter().all(|v| v.is_finite()) {
            return None;
        }
        let h = grid.cell_m;
        Some(Packet {
            unit,
            cap,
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

    /// Rays per packet: 8 with AVX-512, 4 with AVX2.
    pub fn lanes(&self) -> usize {
        match self.unit {
            Kernel::Avx512 => 8,
            Kernel::Avx2 => 4,
        }
    }

    /// Buffers for `walk`.
    pub fn out(&self) -> PacketOut {
        PacketOut {
            cells: vec![0; LANES * self.cap],
            bins: vec![0; LANES * self.cap],
            chords: vec![0.0; LANES * self.cap],
            cap: self.cap,
            len: [0; LANES],
            ok: [false; LANES],
        }
    }

    /// Walks the rays `F + t dir` of up to `lanes()` directions (`None`: a
    /// lane without a ray, which gets no entries) into `out`, which must
    /// come from this packet's `out`.
    pub fn walk(&self, axes: &GridAxes, dirs: &[Option<[f64; 3]>], out: &mut PacketOut) {
        let mut init = LaneInit::default();
        for (l, dir) in dirs.iter().enumerate().take(self.lanes()) {
            if let Some(d) = dir {
                let ray = Ray::new(self.focal_m, *d);
                let walk = Walk::new(axes, &ray, self.t_lo, self.t_hi);
                if !walk.done {
                    init.set(l, &ray, &walk);
                }
            }
        }
        out.ok = [false; LANES];
        out.len = [0; LANES];
        if out.cap != self.cap
            || out.cells.len() < LANES * self.cap
            || out.bins.len() < LANES * self.cap
            || out.chords.len() < LANES * self.cap
        {
            *out = self.out();
        }
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `unit` was chosen by `vector_unit`, which detected the
        // features at run time; every lane's buffer holds `cap` entries
        // (checked just above), and a kernel writes at most one entry per
        // lane per step for at most `cap - 1` steps.
        unsafe {
            match self.unit {
                Kernel::Avx512 => kernels::walk_avx512(self, &init, out),
                Kernel::Avx2 => kernels::walk_avx2(self, &init, out),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = init;
    }
}

/// Whether every lane buffer index `l * cap + len` (`cap = nx + ny + nz +
/// 1`) fits the 32-bit lanes of the AVX-512 kernel's scattered stores.
fn lane_indices_fit(dims: [usize; 3]) -> bool {
    let cap = dims.iter().sum::<usize>() + 1;
    LANES
        .checked_mul(cap)
        .is_some_and(|n| n < i32::MAX as usize)
}

/// The vector unit of this machine for the packet walk, if any.
/// `CELLC_PACKET=avx2` restricts it to AVX2 (to compare the two), and
/// `CELLC_PACKET=scalar` turns the packet walk off.
fn vector_unit() -> Option<Kernel> {
    #[cfg(target_arch = "x86_64")]
    {
        static UNIT: std::sync::OnceLock<Option<Kernel>> = std::sync::OnceLock::new();
        *UNIT.get_or_init(|| {
            let available = available_kernels();
            match std::env::var("CELLC_PACKET").unwrap_or_default().as_str() {
                "scalar" => None,
                "avx2" if available.contains(&Kernel::Avx2) => Some(Kernel::Avx2),
                _ => available.first().copied(),
            }
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        None
    }
}

/// The starting state of the lanes, laid out for vector loads. A lane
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
mod kernels {
    use super::{LANES, LaneInit, Packet, PacketOut};
    use std::arch::x86_64::*;

    /// The lockstep walk of four lanes (see the module doc for why each
    /// operation matches the scalar code).
    ///
    /// # Safety
    /// AVX2 must be available, and every lane's buffer of `out` must hold
    /// at least `packet.cap` entries.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn walk_avx2(packet: &Packet, init: &LaneInit, out: &mut PacketOut) {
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
        let cap = out.cap;
        let (cells, bins) = (out.cells.as_mut_ptr(), out.bins.as_mut_ptr());
        // SAFETY: lane l's buffer is l * cap .. (l + 1) * cap, inside both
        // vectors (LANES * cap long).
        let (c0, c1, c2, c3) = unsafe {
            (
                cells,
                cells.add(cap),
                cells.add(2 * cap),
                cells.add(3 * cap),
            )
        };
        let (b0, b1, b2, b3) =
            unsafe { (bins, bins.add(cap), bins.add(2 * cap), bins.add(3 * cap)) };
        let chords = out.chords.as_mut_ptr();
        let (h0, h1, h2, h3) = unsafe {
            (
                chords,
                chords.add(cap),
                chords.add(2 * cap),
                chords.add(3 * cap),
            )
        };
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
            // The cell left behind: its chord (as `Walk::step` computes
            // it), centre depth, range test, bin, index.
            let mut chord = [0.0f64; 4];
            // SAFETY: four f64s, one unaligned 256-bit store.
            unsafe { _mm256_storeu_pd(chord.as_mut_ptr(), _mm256_sub_pd(t_next, t_current)) };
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
                *h0.add(len[0]) = chord[0];
                *h1.add(len[1]) = chord[1];
                *h2.add(len[2]) = chord[2];
                *h3.add(len[3]) = chord[3];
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

    /// The lockstep walk of eight lanes: the same operations as
    /// `walk_avx2` on 512-bit vectors, with comparisons into mask
    /// registers, and each step's entries scattered to the lanes' buffers.
    ///
    /// # Safety
    /// AVX-512 F, VL and DQ must be available, and every lane's buffer of
    /// `out` must hold at least `packet.cap` entries.
    #[target_feature(enable = "avx512f,avx512vl,avx512dq")]
    pub(super) unsafe fn walk_avx512(packet: &Packet, init: &LaneInit, out: &mut PacketOut) {
        let load = |v: &[f64; LANES]| unsafe { _mm512_loadu_pd(v.as_ptr()) };
        let splat = |v: f64| _mm512_set1_pd(v);
        let [mut tx, mut ty, mut tz] = init.next_time.each_ref().map(load);
        let [mut ix, mut iy, mut iz] = init.index.each_ref().map(load);
        let [dx, dy, dz] = init.delta.each_ref().map(load);
        let [ax, ay, az] = init.ahead.each_ref().map(load);
        let [inv_x, inv_y, inv_z] = init.inv_dir.each_ref().map(load);
        let mut t_current = load(&init.t_current);
        let t_end = load(&init.t_end);
        let mut active: __mmask8 = init
            .active
            .iter()
            .enumerate()
            .fold(0, |m, (l, a)| m | (((a.to_bits() != 0) as u8) << l));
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
        let above = splat(1.0 + 1e-12);
        let mut previous_sq = splat(f64::NEG_INFINITY);
        let mut in_order: __mmask8 = 0xff;
        let cap = out.cap;
        // Lane l writes at l * cap + len[l] (a lane's entry count stays
        // below cap: at most one per step, at most cap - 1 steps).
        let lane_base = _mm256_mullo_epi32(
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            _mm256_set1_epi32(cap as i32),
        );
        let mut len = _mm256_setzero_si256();
        let one = _mm256_set1_epi32(1);
        let (cells, bins) = (out.cells.as_mut_ptr(), out.bins.as_mut_ptr());
        let chords = out.chords.as_mut_ptr();
        let mut finished = false;
        for _ in 0..packet.cap - 1 {
            let x_first =
                _mm512_cmp_pd_mask::<_CMP_LE_OQ>(tx, ty) & _mm512_cmp_pd_mask::<_CMP_LE_OQ>(tx, tz);
            let y_first = !x_first & _mm512_cmp_pd_mask::<_CMP_LE_OQ>(ty, tz);
            let z_first = !(x_first | y_first);
            let t_face = _mm512_min_pd(_mm512_min_pd(tx, ty), tz);
            let t_next = _mm512_min_pd(t_face, t_end);
            let crossed = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(t_next, t_current) & active;
            let offset = |centre: __m512d, i: __m512d, f: __m512d| {
                let d = _mm512_sub_pd(_mm512_add_pd(centre, _mm512_mul_pd(i, h)), f);
                _mm512_mul_pd(d, d)
            };
            let depth_sq = _mm512_add_pd(
                _mm512_add_pd(offset(centre_x, ix, f_x), offset(centre_y, iy, f_y)),
                offset(centre_z, iz, f_z),
            );
            let depth = _mm512_sqrt_pd(depth_sq);
            let holds = (_mm512_cmp_pd_mask::<_CMP_GT_OQ>(depth_sq, safe_min_sq)
                & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(depth_sq, safe_max_sq))
                | (_mm512_cmp_pd_mask::<_CMP_LE_OQ>(range_min, depth)
                    & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(depth, range_max));
            let emit = crossed & holds;
            let cell = _mm512_add_pd(
                _mm512_add_pd(ix, _mm512_mul_pd(nx, iy)),
                _mm512_mul_pd(nxy, iz),
            );
            let bin = _mm512_div_pd(_mm512_sub_pd(depth, bin_min), slice);
            let after =
                _mm512_cmp_pd_mask::<_CMP_GT_OQ>(depth_sq, _mm512_mul_pd(previous_sq, above));
            in_order &= after | !emit;
            previous_sq = _mm512_mask_blend_pd(emit, previous_sq, depth_sq);
            let at = _mm256_add_epi32(lane_base, len);
            // SAFETY: every index l * cap + len[l] is below LANES * cap,
            // which `with_kernel` keeps below 2^31 (no 32-bit overflow).
            unsafe {
                _mm256_mask_i32scatter_epi32::<4>(
                    cells as *mut _,
                    emit,
                    at,
                    _mm512_cvttpd_epi32(cell),
                );
                _mm256_mask_i32scatter_epi32::<4>(
                    bins as *mut _,
                    emit,
                    at,
                    _mm512_cvttpd_epi32(bin),
                );
                _mm512_mask_i32scatter_pd::<8>(
                    chords as *mut _,
                    emit,
                    at,
                    _mm512_sub_pd(t_next, t_current),
                );
            }
            len = _mm256_mask_add_epi32(len, emit, len, one);
            // The end of the range (no test of the grid's sides is needed,
            // see `walk_avx2`), then the step.
            active &= !_mm512_cmp_pd_mask::<_CMP_GE_OQ>(t_next, t_end);
            if active == 0 {
                finished = true;
                break;
            }
            ix = _mm512_mask_add_pd(ix, x_first, ix, dx);
            iy = _mm512_mask_add_pd(iy, y_first, iy, dy);
            iz = _mm512_mask_add_pd(iz, z_first, iz, dz);
            let face_time =
                |first: __m512d, i: __m512d, ahead: __m512d, f: __m512d, inv: __m512d| {
                    let face = _mm512_add_pd(first, _mm512_mul_pd(_mm512_add_pd(i, ahead), h));
                    _mm512_mul_pd(_mm512_sub_pd(face, f), inv)
                };
            tx = _mm512_mask_blend_pd(x_first, tx, face_time(first_x, ix, ax, f_x, inv_x));
            ty = _mm512_mask_blend_pd(y_first, ty, face_time(first_y, iy, ay, f_y, inv_y));
            tz = _mm512_mask_blend_pd(z_first, tz, face_time(first_z, iz, az, f_z, inv_z));
            t_current = _mm512_mask_blend_pd(active, t_current, t_next);
        }
        let mut lens = [0i32; LANES];
        // SAFETY: LANES = 8 i32s, one 256-bit store.
        unsafe { _mm256_storeu_si256(lens.as_mut_ptr() as *mut __m256i, len) };
        for (l, &lane_len) in lens.iter().enumerate() {
            out.len[l] = lane_len as usize;
            out.ok[l] = finished && in_order >> l & 1 == 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lane_indices_fit_32_bits_or_the_packet_is_declined() {
        assert!(lane_indices_fit([91, 91, 101]));
        assert!(lane_indices_fit([(1 << 28) - 8, 1, 1]));
        assert!(!lane_indices_fit([1 << 28, 1, 1]));
        assert!(!lane_indices_fit([usize::MAX / 2, 0, 0]));
    }
}
