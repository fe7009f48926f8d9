//! Stage 6 (report): per-cell fields as a VTK image file (legacy format,
//! binary), which ParaView and VisIt open directly, for a look at where the
//! shadows and dark areas are.
//!
//! The grid is node-centred (docs/model.md section 1): cell centres are the
//! points of a `STRUCTURED_POINTS` data set, so the fields are point data,
//! x fastest, then y, then z, which is also cellc's cell order.

use crate::lower::Grid;
use std::io::{self, Write};
use std::path::Path;

/// Writes `fields` (name, one value per cell in cell order) to `path`.
/// Names must be single words (VTK's rule); every field must have
/// `grid.n_cells()` values.
pub fn write_fields(path: &Path, grid: &Grid, fields: &[(&str, &[f64])]) -> io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut out = io::BufWriter::new(file);
    write_fields_to(&mut out, grid, fields)?;
    out.flush()
}

/// As `write_fields`, to any writer.
pub fn write_fields_to(
    out: &mut impl Write,
    grid: &Grid,
    fields: &[(&str, &[f64])],
) -> io::Result<()> {
    let n = grid.n_cells();
    for (name, values) in fields {
        if values.len() != n || name.is_empty() || name.contains(char::is_whitespace) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "field `{name}`: {} values for {n} cells, or not a single-word name",
                    values.len()
                ),
            ));
        }
    }
    let [nx, ny, nz] = grid.dims;
    let [x, y, z] = grid.origin_m;
    let h = grid.cell_m;
    writeln!(out, "# vtk DataFile Version 3.0")?;
    writeln!(out, "cellc per-cell fields (metres)")?;
    writeln!(out, "BINARY")?;
    writeln!(out, "DATASET STRUCTURED_POINTS")?;
    writeln!(out, "DIMENSIONS {nx} {ny} {nz}")?;
    writeln!(out, "ORIGIN {x:?} {y:?} {z:?}")?;
    writeln!(out, "SPACING {h:?} {h:?} {h:?}")?;
    writeln!(out, "POINT_DATA {n}")?;
    let mut bytes = Vec::with_capacity(8 * n);
    for (name, values) in fields {
        writeln!(out, "SCALARS {name} double 1")?;
        writeln!(out, "LOOKUP_TABLE default")?;
        // Legacy VTK binary data is big-endian.
        bytes.clear();
        bytes.extend(values.iter().flat_map(|v| v.to_be_bytes()));
        out.write_all(&bytes)?;
        writeln!(out)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_big_endian_values() {
        let grid = Grid {
            origin_m: [0.0, 0.5, 1.0],
            cell_m: 0.25,
            dims: [2, 1, 2],
        };
        let a = [0.0, 0.25, 0.5, 1.0];
        let mut out = Vec::new();
        write_fields_to(&mut out, &grid, &[("p_ga", &a), ("p_so", &a)]).unwrap();
        let header_end = out
            .windows(20)
            .position(|w| w == b"LOOKUP_TABLE default")
            .unwrap()
            + 21;
        let header = String::from_utf8(out[..header_end].to_vec()).unwrap();
        assert!(header.contains("DIMENSIONS 2 1 2\n"));
        assert!(header.contains("ORIGIN 0.0 0.5 1.0\n"));
        assert!(header.contains("SPACING 0.25 0.25 0.25\n"));
        assert!(header.contains("POINT_DATA 4\nSCALARS p_ga double 1\n"));
        let values: Vec<f64> = out[header_end..header_end + 32]
            .chunks(8)
            .map(|b| f64::from_be_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(values, a);
        assert!(String::from_utf8_lossy(&out).contains("SCALARS p_so double 1"));
    }

    #[test]
    fn rejects_wrong_lengths_and_names() {
        let grid = Grid {
            origin_m: [0.0; 3],
            cell_m: 1.0,
            dims: [2, 1, 1],
        };
        let mut out = Vec::new();
        assert!(write_fields_to(&mut out, &grid, &[("p_ga", &[0.0])]).is_err());
        assert!(write_fields_to(&mut out, &grid, &[("p ga", &[0.0, 1.0])]).is_err());
    }
}
