//! Stage 3 (lower): the reference forms of an `Incidence`: its rows (depth
//! slices), the faer sparse matrix A, the row labels and the seen vector E
//! (docs/model.md section 4).

use super::Incidence;
use faer::sparse::{SparseRowMat, SymbolicSparseRowMat};

/// One row of A: the entries `start..end` of pixel `pixel`, all in depth bin
/// `bin` (a maximal run).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SliceRow {
    pub pixel: u32,
    pub bin: u32,
    pub start: u64,
    pub end: u64,
}

impl Incidence {
    /// Calls `visit` for every row of A in order (pixel-major, then
    /// increasing depth), without collecting them: at full resolution there
    /// are tens of millions.
    pub fn for_each_row(&self, mut visit: impl FnMut(SliceRow)) {
        for p in 0..self.n_pixels() {
            let range = self.pixel_entries(p);
            let mut start = range.start;
            for e in range.clone() {
                if e + 1 == range.end || self.bins[e + 1] != self.bins[start] {
                    visit(SliceRow {
                        pixel: p as u32,
                        bin: self.bins[start],
                        start: start as u64,
                        end: e as u64 + 1,
                    });
                    start = e + 1;
                }
            }
        }
    }

    /// The rows of A in order: pixel-major, then increasing depth.
    pub fn rows(&self) -> Vec<SliceRow> {
        let mut rows = Vec::new();
        self.for_each_row(|row| rows.push(row));
        rows
    }

    /// The number of rows of A (slices).
    pub fn n_rows(&self) -> usize {
        let mut n = 0;
        self.for_each_row(|_| n += 1);
        n
    }

    /// Per row of A: the pixel index `v * width + u` and the depth bin.
    pub fn row_pixels_and_bins(&self) -> Vec<(u32, u32)> {
        let mut labels = Vec::new();
        self.for_each_row(|r| labels.push((r.pixel, r.bin)));
        labels
    }

    /// E: whether each cell is in some slice (column of A not empty).
    pub fn seen(&self) -> Vec<bool> {
        let mut seen = vec![false; self.n_cells];
        for &c in &self.cells {
            if let Some(s) = seen.get_mut(c as usize) {
                *s = true;
            }
        }
        seen
    }

    /// The reference matrix A: one row per slice (pixel-major, then
    /// increasing depth), one column per cell, value 1.0 where the cell is in
    /// the slice. Column indices are sorted within each row, as faer expects.
    /// Indices are u32: an incidence must have fewer than 2^32 entries.
    pub fn to_faer(&self) -> SparseRowMat<u32, f64> {
        self.matrix(|_| 1.0)
    }

    /// The chord matrix L of the consistent model: A's pattern with the
    /// entry's chord length (metres) as its value, so that `L mu` is each
    /// slice's optical depth and the columns of L weigh each cell's slices.
    pub fn to_faer_chords(&self) -> SparseRowMat<u32, f64> {
        self.matrix(|e| self.chords[e])
    }

    /// A's pattern with `value(entry)` at each entry.
    fn matrix(&self, value: impl Fn(usize) -> f64) -> SparseRowMat<u32, f64> {
        let mut row_ptr = vec![0u32];
        let mut entries: Vec<(u32, f64)> = Vec::with_capacity(self.cells.len());
        self.for_each_row(|row| {
            let start = entries.len();
            entries
                .extend((row.start as usize..row.end as usize).map(|e| (self.cells[e], value(e))));
            entries[start..].sort_unstable_by_key(|&(cell, _)| cell);
            row_ptr.push(
                u32::try_from(entries.len()).expect("an incidence has fewer than 2^32 entries"),
            );
        });
        let n_rows = row_ptr.len() - 1;
        let (col_idx, values): (Vec<u32>, Vec<f64>) = entries.into_iter().unzip();
        let symbolic =
            SymbolicSparseRowMat::new_checked(n_rows, self.n_cells, row_ptr, None, col_idx);
        SparseRowMat::new(symbolic, values)
    }
}
