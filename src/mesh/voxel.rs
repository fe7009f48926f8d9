//! The voxel solid of a closed triangle mesh: every voxel of a fine grid in
//! the mesh's own frame whose centre lies inside the surface, together with
//! every voxel the surface passes through, grown by the padding. So the
//! solid holds the whole mesh (to rounding): it is the mesh made
//! conservative by at most one voxel diagonal, which is what a safety
//! margin wants. Containment is one bit lookup, a line's interval is a
//! walk of the grid, and the lattice rows of P_R are lookups after one
//! change of frame per row: the speed that P_R over thousands of
//! configurations of a 270,000-triangle arm needs (docs/model.md,
//! "Meshes").
//!
//! Interior by winding number: each row of voxel centres along the local
//! x axis is cut by the triangles whose projection onto the y-z plane
//! holds it; a crossing counts +1 where the surface faces back along the
//! row and -1 where it faces on, and the voxels where the running count is
//! not 0 are inside (for one closed shell, between the first and second
//! crossing, the third and fourth, and so on). The rows are offset from the voxel
//! centres by a small fixed fraction of a voxel (`JITTER`), so that a row
//! never runs exactly through an edge or vertex of a mesh drawn on round
//! numbers (it would be counted by two triangles or none and flip the
//! parity of the rest of the row).

// `!(x > 0.0)` is meant: it is true for NaN, which broken files give.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::TriangleMesh;
use crate::lower::geom::{cross, dot, sub};
use std::sync::Arc;

/// Voxels per block side of the coarse occupancy that walks and overlap
/// tests skip empty space with.
const BLOCK: usize = 8;

/// The rows' offset from the voxel centres along y and z, as fractions
/// of a voxel (small, and unlike any fraction a drawing is made of).
const JITTER: [f64; 2] = [0.000_173_205, 0.000_141_421];

/// The largest grid a solid may have: 2^28 voxels (32 MiB of bits; the
/// flood of a cracked mesh needs as much again).
pub const MAX_VOXELS: usize = 1 << 28;

/// Why a solid could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolidError {
    #[error("the voxel grid would have {voxels} voxels (at most {max}): use a larger voxel")]
    TooLarge { voxels: usize, max: usize },
    #[error("the voxel side must be a positive length")]
    BadVoxel,
}

/// How the inside of a mesh is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fill {
    /// By the parity of the crossings along rows: exact for a closed mesh,
    /// meaningless for one with holes.
    Parity,
    /// Everything the voxels of the surface enclose: the outside is what
    /// the grid's border reaches through voxels the surface does not pass
    /// through. Seals the cracks narrower than a voxel that real collision
    /// meshes have (edges that do not quite meet); a hole wider than a
    /// voxel lets the outside in, leaving little more than the shell.
    Enclosed,
}

/// A mesh's solid on a voxel grid (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Solid {
    /// The file the mesh came from, as the scenario names it.
    pub source: String,
    /// `TriangleMesh::content_hash` of the mesh, after scaling.
    pub mesh_hash: u64,
    pub triangles: usize,
    pub voxel_m: f64,
    pub padding_m: f64,
    /// The low corner of voxel (0, 0, 0), local coordinates.
    origin_m: [f64; 3],
    dims: [usize; 3],
    bits: Vec<u64>,
    /// Occupied voxels.
    pub occupied: usize,
    /// Faces between an occupied voxel and an empty one.
    exposed_faces: usize,
    /// With `Fill::Enclosed`: the voxels the surface passes through, and
    /// those it encloses besides (before any padding).
    pub surface_voxels: usize,
    pub enclosed_voxels: usize,
    /// The bounds of the occupied voxels (local); `lo > hi` when none.
    lo_m: [f64; 3],
    hi_m: [f64; 3],
    block_dims: [usize; 3],
    blocks: Vec<bool>,
}

impl PartialEq for Solid {
    fn eq(&self, other: &Self) -> bool {
        self.mesh_hash == other.mesh_hash
            && self.voxel_m == other.voxel_m
            && self.padding_m == other.padding_m
            && self.origin_m == other.origin_m
            && self.dims == other.dims
            && self.occupied == other.occupied
    }
}

impl serde::Serialize for Solid {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct View<'a> {
            source: &'a str,
            mesh_hash: String,
            triangles: usize,
            voxel_m: f64,
            padding_m: f64,
            voxels: [usize; 3],
            occupied: usize,
        }
        View {
            source: &self.source,
            mesh_hash: format!("{:016x}", self.mesh_hash),
            triangles: self.triangles,
            voxel_m: self.voxel_m,
            padding_m: self.padding_m,
            voxels: self.dims,
            occupied: self.occupied,
        }
        .serialize(serializer)
    }
}

impl Solid {
    /// The solid of a closed mesh on voxels of side `voxel_m`, grown by
    /// `padding_m`: the interior by parity (`Fill::Parity`). See
    /// `build_with` for meshes with cracks.
    pub fn build(
        mesh: &TriangleMesh,
        source: &str,
        voxel_m: f64,
        padding_m: f64,
    ) -> Result<Solid, SolidError> {
        Solid::build_with(mesh, source, voxel_m, padding_m, Fill::Parity)
    }

    /// The solid of a mesh, its interior found by `fill`.
    pub fn build_with(
        mesh: &TriangleMesh,
        source: &str,
        voxel_m: f64,
        padding_m: f64,
        fill: Fill,
    ) -> Result<Solid, SolidError> {
        if !(voxel_m > 0.0 && voxel_m.is_finite()) {
            return Err(SolidError::BadVoxel);
        }
        let padding_m = if padding_m.is_finite() {
            padding_m.max(0.0)
        } else {
            0.0
        };
        let (lo, hi) = mesh.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
        let margin = padding_m + 2.0 * voxel_m;
        let origin_m = lo.map(|x| x - margin);
        let sides: [f64; 3] =
            std::array::from_fn(|a| ((hi[a] - lo[a] + 2.0 * margin) / voxel_m).ceil() + 1.0);
        if sides
            .iter()
            .any(|s| !(s.is_finite() && *s <= MAX_VOXELS as f64))
        {
            return Err(SolidError::TooLarge {
                voxels: usize::MAX,
                max: MAX_VOXELS,
            });
        }
        let dims: [usize; 3] = sides.map(|s| s as usize);
        let voxels = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        if voxels > MAX_VOXELS {
            return Err(SolidError::TooLarge {
                voxels,
                max: MAX_VOXELS,
            });
        }
        let block_dims = dims.map(|d| d.div_ceil(BLOCK));
        let mut solid = Solid {
            source: source.to_string(),
            mesh_hash: mesh.content_hash(),
            triangles: mesh.triangles.len(),
            voxel_m,
            padding_m,
            origin_m,
            dims,
            bits: vec![0; voxels.div_ceil(64)],
            occupied: 0,
            exposed_faces: 0,
            surface_voxels: 0,
            enclosed_voxels: 0,
            lo_m: [f64::INFINITY; 3],
            hi_m: [f64::NEG_INFINITY; 3],
            block_dims,
            blocks: vec![false; block_dims[0] * block_dims[1] * block_dims[2]],
        };
        match fill {
            Fill::Parity => {
                solid.fill_interior(mesh);
                solid.mark_surface(mesh);
            }
            Fill::Enclosed => {
                solid.mark_surface(mesh);
                let count = |s: &Solid| {
                    s.bits
                        .iter()
                        .map(|w| w.count_ones() as usize)
                        .sum::<usize>()
                };
                solid.surface_voxels = count(&solid);
                solid.fill_enclosed();
                solid.enclosed_voxels = count(&solid) - solid.surface_voxels;
            }
        }
        if padding_m > 0.0 {
            solid.dilate(padding_m);
        }
        solid.summarise();
        Ok(solid)
    }

    /// The solid shared, as `ir::Shape::Mesh` holds it.
    pub fn shared(self) -> Arc<Solid> {
        Arc::new(self)
    }

    #[inline]
    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    #[inline]
    fn get_index(&self, n: usize) -> bool {
        self.bits[n >> 6] >> (n & 63) & 1 == 1
    }

    #[inline]
    fn set(&mut self, i: usize, j: usize, k: usize) {
        let n = self.index(i, j, k);
        self.bits[n >> 6] |= 1 << (n & 63);
    }

    /// Whether voxel `(i, j, k)` is occupied (false outside the grid).
    #[inline]
    pub fn voxel(&self, i: usize, j: usize, k: usize) -> bool {
        i < self.dims[0]
            && j < self.dims[1]
            && k < self.dims[2]
            && self.get_index(self.index(i, j, k))
    }

    /// The grid's size in voxels.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The centre of voxel `(i, j, k)`, local coordinates.
    pub fn centre(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let n = [i, j, k];
        std::array::from_fn(|a| self.origin_m[a] + (n[a] as f64 + 0.5) * self.voxel_m)
    }

    /// Whether the local point is inside the solid (boundary included:
    /// a point on a voxel face belongs to the voxel above it).
    #[inline]
    pub fn contains_local(&self, p: [f64; 3]) -> bool {
        let mut n = [0usize; 3];
        for a in 0..3 {
            let f = (p[a] - self.origin_m[a]) / self.voxel_m;
            // Not `!(f >= 0)`: NaN is outside too.
            if !(f >= 0.0) || f >= self.dims[a] as f64 {
                return false;
            }
            n[a] = f as usize;
        }
        self.get_index(self.index(n[0], n[1], n[2]))
    }

    /// The local bounds of the occupied voxels, `None` for an empty solid.
    pub fn local_bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        (self.occupied > 0).then_some((self.lo_m, self.hi_m))
    }

    /// The mean length of the lines of sight through the solid: 4 V / S
    /// (Cauchy's mean chord of a convex body), with the surface S the
    /// voxels' exposed faces divided by 1.5 (a plane cut into voxel
    /// steps shows on average 1.5 times its area). The default thickness
    /// of a mesh link under the consistent model.
    pub fn typical_thickness_m(&self) -> f64 {
        if self.exposed_faces == 0 {
            return 0.0;
        }
        let surface = self.exposed_faces as f64 * self.voxel_m * self.voxel_m / 1.5;
        4.0 * self.volume_m3() / surface
    }

    /// Whether a `Fill::Enclosed` solid leaked: a bulky mesh (its volume,
    /// `mesh_volume_m3`, four times its surface voxels' or more) of which
    /// the surface encloses less than a quarter. Its holes are wider than
    /// a voxel.
    pub fn leaked(&self, mesh_volume_m3: f64) -> bool {
        let voxel = self.voxel_m.powi(3);
        let bulky = mesh_volume_m3.abs() >= 4.0 * self.surface_voxels as f64 * voxel;
        bulky && (self.enclosed_voxels as f64 * voxel) < 0.25 * mesh_volume_m3.abs()
    }

    /// The solid's volume, cubic metres.
    pub fn volume_m3(&self) -> f64 {
        self.occupied as f64 * self.voxel_m.powi(3)
    }

    /// The voxels whose centres are inside the mesh, by the winding number
    /// along rows: each crossing counts +1 where the surface faces back
    /// along the row (the row enters) and -1 where it faces forward, and a
    /// centre is inside where the count is not 0. For one closed shell this
    /// is the parity rule; two shells that overlap (bodies exported
    /// together) stay inside where they overlap. The rows are handled slab
    /// by slab (one z at a time), so memory stays a row's crossings.
    fn fill_interior(&mut self, mesh: &TriangleMesh) {
        let [nx, ny, nz] = self.dims;
        let h = self.voxel_m;
        let origin = self.origin_m;
        let row_y = |j: usize| origin[1] + (j as f64 + 0.5 + JITTER[0]) * h;
        let row_z = |k: usize| origin[2] + (k as f64 + 0.5 + JITTER[1]) * h;
        // The rows of centres (first, last) a triangle's extent holds
        // along an axis, `None` when it holds none.
        let range = |lo: f64, hi: f64, axis: usize, jitter: f64, n: usize| {
            let first = ((lo - origin[axis]) / h - 0.5 - jitter).ceil().max(0.0);
            let last = ((hi - origin[axis]) / h - 0.5 - jitter)
                .floor()
                .min(n as f64 - 1.0);
            (first <= last).then_some((first as usize, last as usize))
        };
        // The triangles by the slabs (z rows) they span.
        let mut slabs: Vec<Vec<u32>> = vec![Vec::new(); nz];
        for (index, t) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            let lo = a[2].min(b[2]).min(c[2]);
            let hi = a[2].max(b[2]).max(c[2]);
            if let Some((k0, k1)) = range(lo, hi, 2, JITTER[1], nz) {
                for slab in &mut slabs[k0..=k1] {
                    slab.push(index as u32);
                }
            }
        }
        let edge = |p: [f64; 3], q: [f64; 3], y: f64, z: f64| {
            (q[1] - p[1]) * (z - p[2]) - (q[2] - p[2]) * (y - p[1])
        };
        let mut rows: Vec<Vec<(f64, i32)>> = vec![Vec::new(); ny];
        for (k, slab) in slabs.iter().enumerate() {
            let z = row_z(k);
            for row in &mut rows {
                row.clear();
            }
            for &index in slab {
                let [a, b, c] = mesh.triangles[index as usize].map(|i| mesh.vertices[i as usize]);
                // Twice the projected area: the x part of the normal.
                let area2 = (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]);
                if area2 == 0.0 || !area2.is_finite() {
                    continue;
                }
                let lo = a[1].min(b[1]).min(c[1]);
                let hi = a[1].max(b[1]).max(c[1]);
                let Some((j0, j1)) = range(lo, hi, 1, JITTER[0], ny) else {
                    continue;
                };
                // Facing back along +x (normal x < 0): the row enters.
                let step = if area2 < 0.0 { 1 } else { -1 };
                for (j, row) in rows.iter_mut().enumerate().take(j1 + 1).skip(j0) {
                    let y = row_y(j);
                    let w0 = edge(b, c, y, z) / area2;
                    let w1 = edge(c, a, y, z) / area2;
                    let w2 = edge(a, b, y, z) / area2;
                    if w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0 {
                        row.push((w0 * a[0] + w1 * b[0] + w2 * c[0], step));
                    }
                }
            }
            for (j, row) in rows.iter_mut().enumerate() {
                if row.len() < 2 {
                    continue;
                }
                row.sort_by(|p, q| p.0.total_cmp(&q.0));
                let mut winding = 0;
                for pair in row.windows(2) {
                    winding += pair[0].1;
                    if winding == 0 {
                        continue;
                    }
                    let first = ((pair[0].0 - origin[0]) / h - 0.5).ceil().max(0.0);
                    let last = ((pair[1].0 - origin[0]) / h - 0.5)
                        .floor()
                        .min(nx as f64 - 1.0);
                    if first > last {
                        continue;
                    }
                    for i in first as usize..=last as usize {
                        self.set(i, j, k);
                    }
                }
            }
        }
    }

    /// Fills every voxel that the grid's border cannot reach without
    /// crossing a voxel already set (6-connected flood of the outside).
    fn fill_enclosed(&mut self) {
        let [nx, ny, nz] = self.dims;
        let n = nx * ny * nz;
        // The outside, a bit per voxel; the flood's front as indices.
        let mut outside = vec![0u64; n.div_ceil(64)];
        let mut queue: Vec<usize> = Vec::new();
        let visit = |this: &Self, outside: &mut Vec<u64>, queue: &mut Vec<usize>, index: usize| {
            if outside[index >> 6] >> (index & 63) & 1 == 0 && !this.get_index(index) {
                outside[index >> 6] |= 1 << (index & 63);
                queue.push(index);
            }
        };
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    if i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1 {
                        visit(self, &mut outside, &mut queue, self.index(i, j, k));
                    }
                }
            }
        }
        while let Some(index) = queue.pop() {
            let i = index % nx;
            let j = (index / nx) % ny;
            let k = index / (nx * ny);
            if i > 0 {
                visit(self, &mut outside, &mut queue, index - 1);
            }
            if i + 1 < nx {
                visit(self, &mut outside, &mut queue, index + 1);
            }
            if j > 0 {
                visit(self, &mut outside, &mut queue, index - nx);
            }
            if j + 1 < ny {
                visit(self, &mut outside, &mut queue, index + nx);
            }
            if k > 0 {
                visit(self, &mut outside, &mut queue, index - nx * ny);
            }
            if k + 1 < nz {
                visit(self, &mut outside, &mut queue, index + nx * ny);
            }
        }
        for (word, out) in self.bits.iter_mut().zip(&outside) {
            *word |= !out;
        }
        // The bits past the last voxel stay clear.
        if n % 64 != 0
            && let Some(last) = self.bits.last_mut()
        {
            *last &= (1u64 << (n % 64)) - 1;
        }
    }

    /// Every voxel a triangle passes through (separating-axis test of the
    /// triangle against the voxel's cube).
    fn mark_surface(&mut self, mesh: &TriangleMesh) {
        let h = self.voxel_m;
        // The cube a hair larger than the voxel: a face exactly on a voxel
        // boundary must not be lost to rounding on either side.
        let touch = 0.5 * h * (1.0 + 1e-9);
        let origin = self.origin_m;
        let dims = self.dims;
        let to_index = |x: f64, a: usize| ((x - origin[a]) / h).floor();
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            let normal = cross(sub(b, a), sub(c, a));
            // March over columns along the normal's largest axis: the
            // plane crosses each column in a short range of voxels.
            let w = (0..3)
                .max_by(|&p, &q| normal[p].abs().total_cmp(&normal[q].abs()))
                .unwrap_or(2);
            let (u, v) = ((w + 1) % 3, (w + 2) % 3);
            let lo: [f64; 3] = std::array::from_fn(|x| a[x].min(b[x]).min(c[x]));
            let hi: [f64; 3] = std::array::from_fn(|x| a[x].max(b[x]).max(c[x]));
            let clamp = |f: f64, a: usize| f.clamp(0.0, (dims[a] - 1) as f64) as usize;
            // One voxel of slack around the triangle's box: a face lying on
            // a voxel boundary touches the voxels on both sides, and both
            // are tested.
            let range = |x: usize| {
                (
                    clamp(to_index(lo[x], x) - 1.0, x),
                    clamp(to_index(hi[x], x) + 1.0, x),
                )
            };
            let (u0, u1) = range(u);
            let (v0, v1) = range(v);
            let (w_lo, w_hi) = range(w);
            let plane_w = |pu: f64, pv: f64| {
                if normal[w] == 0.0 {
                    None
                } else {
                    Some(a[w] - (normal[u] * (pu - a[u]) + normal[v] * (pv - a[v])) / normal[w])
                }
            };
            let mut n = [0usize; 3];
            for iu in u0..=u1 {
                for iv in v0..=v1 {
                    let cu = origin[u] + iu as f64 * h;
                    let cv = origin[v] + iv as f64 * h;
                    let (mut k0, mut k1) = (w_lo, w_hi);
                    if let (Some(p00), Some(p11), Some(p01), Some(p10)) = (
                        plane_w(cu, cv),
                        plane_w(cu + h, cv + h),
                        plane_w(cu, cv + h),
                        plane_w(cu + h, cv),
                    ) {
                        let lo_w = p00.min(p11).min(p01).min(p10);
                        let hi_w = p00.max(p11).max(p01).max(p10);
                        k0 = k0.max(clamp(to_index(lo_w, w) - 1.0, w));
                        k1 = k1.min(clamp(to_index(hi_w, w) + 1.0, w));
                    }
                    for iw in k0..=k1 {
                        n[u] = iu;
                        n[v] = iv;
                        n[w] = iw;
                        let centre = self.centre(n[0], n[1], n[2]);
                        if triangle_meets_cube(a, b, c, centre, touch) {
                            self.set(n[0], n[1], n[2]);
                        }
                    }
                }
            }
        }
    }

    /// Grows the solid: every voxel whose cube comes within `padding_m` of
    /// an occupied voxel's cube (so every point within the padding of the
    /// solid is in; the growth overshoots by at most a voxel).
    fn dilate(&mut self, padding_m: f64) {
        let h = self.voxel_m;
        let reach = padding_m / h;
        let r = reach.ceil() as i64 + 1;
        let mut offsets = Vec::new();
        for dz in -r..=r {
            for dy in -r..=r {
                for dx in -r..=r {
                    // The gap between the two cubes along each axis.
                    let gap = |d: i64| ((d.abs() - 1).max(0) as f64).powi(2);
                    if gap(dx) + gap(dy) + gap(dz) <= reach * reach {
                        offsets.push([dx, dy, dz]);
                    }
                }
            }
        }
        let original = self.clone();
        let [nx, ny, nz] = self.dims;
        let occupied = |i: i64, j: i64, k: i64| {
            i >= 0 && j >= 0 && k >= 0 && original.voxel(i as usize, j as usize, k as usize)
        };
        for k in 0..nz as i64 {
            for j in 0..ny as i64 {
                for i in 0..nx as i64 {
                    if !occupied(i, j, k) {
                        continue;
                    }
                    // Only the boundary voxels grow the solid.
                    let boundary = [
                        [1, 0, 0],
                        [-1, 0, 0],
                        [0, 1, 0],
                        [0, -1, 0],
                        [0, 0, 1],
                        [0, 0, -1],
                    ]
                    .iter()
                    .any(|d| !occupied(i + d[0], j + d[1], k + d[2]));
                    if !boundary {
                        continue;
                    }
                    for d in &offsets {
                        let (x, y, z) = (i + d[0], j + d[1], k + d[2]);
                        if x >= 0
                            && y >= 0
                            && z >= 0
                            && (x as usize) < nx
                            && (y as usize) < ny
                            && (z as usize) < nz
                        {
                            self.set(x as usize, y as usize, z as usize);
                        }
                    }
                }
            }
        }
    }

    /// Counts, bounds and the block summary after the voxels are set.
    fn summarise(&mut self) {
        let [nx, ny, nz] = self.dims;
        let mut occupied = 0;
        let mut lo = [usize::MAX; 3];
        let mut hi = [0usize; 3];
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    if self.get_index(self.index(i, j, k)) {
                        occupied += 1;
                        let n = [i, j, k];
                        for a in 0..3 {
                            lo[a] = lo[a].min(n[a]);
                            hi[a] = hi[a].max(n[a]);
                        }
                        let b = [i / BLOCK, j / BLOCK, k / BLOCK];
                        let bi = b[0] + self.block_dims[0] * (b[1] + self.block_dims[1] * b[2]);
                        self.blocks[bi] = true;
                    }
                }
            }
        }
        self.occupied = occupied;
        let mut exposed = 0;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    if !self.get_index(self.index(i, j, k)) {
                        continue;
                    }
                    let neighbours = [
                        i.checked_sub(1).map(|i| (i, j, k)),
                        Some((i + 1, j, k)),
                        j.checked_sub(1).map(|j| (i, j, k)),
                        Some((i, j + 1, k)),
                        k.checked_sub(1).map(|k| (i, j, k)),
                        Some((i, j, k + 1)),
                    ];
                    exposed += neighbours
                        .iter()
                        .filter(|n| n.is_none_or(|(a, b, c)| !self.voxel(a, b, c)))
                        .count();
                }
            }
        }
        self.exposed_faces = exposed;
        if occupied > 0 {
            self.lo_m = std::array::from_fn(|a| self.origin_m[a] + lo[a] as f64 * self.voxel_m);
            self.hi_m =
                std::array::from_fn(|a| self.origin_m[a] + (hi[a] + 1) as f64 * self.voxel_m);
        }
    }

    /// The interval of the local line `o + t d`, over the part with
    /// `t >= t_min`, from where it first enters an occupied voxel to where
    /// it last leaves one: the exact interval when the solid is convex
    /// along the line, its hull otherwise; `None` when it misses every
    /// occupied voxel. A ray from its origin takes `t_min = 0` (a concave
    /// solid behind the origin does not stretch the hull over it); the
    /// whole line `f64::NEG_INFINITY`.
    pub fn hull_from(&self, o: [f64; 3], d: [f64; 3], t_min: f64) -> Option<(f64, f64)> {
        let (lo, hi) = self.local_bounds()?;
        // The line's parameter range inside the occupied bounds.
        let (mut t0, mut t1) = (t_min, f64::INFINITY);
        for a in 0..3 {
            if d[a] == 0.0 {
                if o[a] < lo[a] || o[a] > hi[a] {
                    return None;
                }
            } else {
                let p = (lo[a] - o[a]) / d[a];
                let q = (hi[a] - o[a]) / d[a];
                t0 = t0.max(p.min(q));
                t1 = t1.min(p.max(q));
            }
        }
        if !(t0 <= t1) {
            return None;
        }
        // Amanatides-Woo over the voxels from t0 to t1.
        let h = self.voxel_m;
        let start: [f64; 3] = std::array::from_fn(|a| o[a] + d[a] * t0);
        let mut cell = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        for a in 0..3 {
            let f = ((start[a] - self.origin_m[a]) / h).floor();
            cell[a] = (f as i64).clamp(0, self.dims[a] as i64 - 1);
            if d[a] > 0.0 {
                step[a] = 1;
                let boundary = self.origin_m[a] + (cell[a] + 1) as f64 * h;
                t_max[a] = (boundary - o[a]) / d[a];
                t_delta[a] = h / d[a];
            } else if d[a] < 0.0 {
                step[a] = -1;
                let boundary = self.origin_m[a] + cell[a] as f64 * h;
                t_max[a] = (boundary - o[a]) / d[a];
                t_delta[a] = -h / d[a];
            }
        }
        let mut t_enter = t0;
        let mut first: Option<f64> = None;
        let mut last: Option<f64> = None;
        loop {
            let a = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            let t_leave = t_max[a].min(t1);
            if self.voxel(cell[0] as usize, cell[1] as usize, cell[2] as usize) {
                first.get_or_insert(t_enter);
                last = Some(t_leave);
            }
            if t_max[a] >= t1 {
                break;
            }
            cell[a] += step[a];
            if cell[a] < 0 || cell[a] >= self.dims[a] as i64 {
                break;
            }
            t_enter = t_max[a];
            t_max[a] += t_delta[a];
        }
        Some((first?, last?))
    }

    /// Calls `visit(lo, hi)` with the local bounds of every occupied block
    /// (BLOCK voxels a side) that meets the local box `[lo, hi]`; `visit`
    /// returns true to stop. Returns whether it stopped.
    pub fn any_block(
        &self,
        lo: [f64; 3],
        hi: [f64; 3],
        mut visit: impl FnMut([f64; 3], [f64; 3], [usize; 3]) -> bool,
    ) -> bool {
        let side = self.voxel_m * BLOCK as f64;
        let mut range = [(0usize, 0usize); 3];
        for a in 0..3 {
            let f0 = ((lo[a] - self.origin_m[a]) / side).floor();
            let f1 = ((hi[a] - self.origin_m[a]) / side).floor();
            if !(f1 >= 0.0) || !(f0 < self.block_dims[a] as f64) {
                return false;
            }
            range[a] = (
                f0.max(0.0) as usize,
                (f1 as usize).min(self.block_dims[a] - 1),
            );
        }
        for k in range[2].0..=range[2].1 {
            for j in range[1].0..=range[1].1 {
                for i in range[0].0..=range[0].1 {
                    let b = i + self.block_dims[0] * (j + self.block_dims[1] * k);
                    if !self.blocks[b] {
                        continue;
                    }
                    let n = [i, j, k];
                    let blo: [f64; 3] = std::array::from_fn(|a| {
                        self.origin_m[a] + (n[a] * BLOCK) as f64 * self.voxel_m
                    });
                    let bhi = blo.map(|x| x + side);
                    if visit(blo, bhi, n) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Calls `visit(centre)` for every occupied voxel of block `block`
    /// (from `any_block`) until it returns true; returns whether it did.
    pub fn any_voxel_in_block(
        &self,
        block: [usize; 3],
        mut visit: impl FnMut([f64; 3]) -> bool,
    ) -> bool {
        let start = block.map(|b| b * BLOCK);
        for k in start[2]..(start[2] + BLOCK).min(self.dims[2]) {
            for j in start[1]..(start[1] + BLOCK).min(self.dims[1]) {
                for i in start[0]..(start[0] + BLOCK).min(self.dims[0]) {
                    if self.get_index(self.index(i, j, k)) && visit(self.centre(i, j, k)) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Whether any occupied voxel lies in the local box `[lo, hi]` (a voxel
    /// counts when its centre does).
    pub fn any_voxel_in_box(&self, lo: [f64; 3], hi: [f64; 3]) -> bool {
        let mut range = [(0usize, 0usize); 3];
        for a in 0..3 {
            let f0 = ((lo[a] - self.origin_m[a]) / self.voxel_m - 0.5).ceil();
            let f1 = ((hi[a] - self.origin_m[a]) / self.voxel_m - 0.5).floor();
            if !(f1 >= 0.0) || !(f0 < self.dims[a] as f64) || f1 < f0 {
                return false;
            }
            range[a] = (f0.max(0.0) as usize, (f1 as usize).min(self.dims[a] - 1));
        }
        for k in range[2].0..=range[2].1 {
            for j in range[1].0..=range[1].1 {
                for i in range[0].0..=range[0].1 {
                    if self.get_index(self.index(i, j, k)) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// Whether the triangle `abc` and the cube of half side `half` centred at
/// `centre` share a point: the separating-axis test (the cube's three
/// axes, the triangle's normal, and the nine products of the edges with
/// the axes; Akenine-Moller, "Fast 3D triangle-box overlap testing", 2001).
pub fn triangle_meets_cube(
    a: [f64; 3],
    b: [f64; 3],
    c: [f64; 3],
    centre: [f64; 3],
    half: f64,
) -> bool {
    let v = [sub(a, centre), sub(b, centre), sub(c, centre)];
    // The cube's axes.
    let apart_on = |axis: usize| {
        let lo = v[0][axis].min(v[1][axis]).min(v[2][axis]);
        let hi = v[0][axis].max(v[1][axis]).max(v[2][axis]);
        lo > half || hi < -half
    };
    if (0..3).any(apart_on) {
        return false;
    }
    let edges = [sub(v[1], v[0]), sub(v[2], v[1]), sub(v[0], v[2])];
    // The triangle's plane.
    let normal = cross(edges[0], edges[2]);
    let radius = half * (normal[0].abs() + normal[1].abs() + normal[2].abs());
    if dot(normal, v[0]).abs() > radius {
        return false;
    }
    // The edges crossed with the cube's axes.
    for e in edges {
        for axis in 0..3 {
            let mut unit = [0.0; 3];
            unit[axis] = 1.0;
            let l = cross(e, unit);
            if l == [0.0; 3] {
                continue;
            }
            let p = v.map(|x| dot(x, l));
            let lo = p[0].min(p[1]).min(p[2]);
            let hi = p[0].max(p[1]).max(p[2]);
            let r = half * (l[0].abs() + l[1].abs() + l[2].abs());
            if lo > r || hi < -r {
                return false;
            }
        }
    }
    true
}
