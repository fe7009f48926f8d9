//! On-line collision check: the pseudo-obstacle volume of a snapshot on the
//! scenario's cell grid (the paper's Fig. 7, eq. [5]) and its export as a
//! VTK legacy structured-points file.
//!
//! A cell centre X is classified per sensor from the sensor's obstacle map at
//! the pixel X projects to (the paper's PO_P = {X : O_PM(P X)}, widened by
//! what a static obstacle hides from the presence sensor, and PO_D =
//! {X : O_DM(P X) <= depth(X) < rho_max}), with the same depth codes as the
//! image-plane check: free, pseudo obstacle, or not seen (outside the image
//! or the depth window: the fixed dark area; an omitted robot pixel: the
//! variable dark area). The fused volume keeps what no sensor clears:
//! `IN_EVERY_PO` where every sensor has the cell in its pseudo obstacle,
//! `NOT_CLEARED_DARK` where no sensor clears it but some does not see it
//! (the paper counts the fixed dark area as pseudo obstacle for safety).

use super::render::{ObstacleMap, Seen};
use super::{NEVER, SensorView};
use crate::lower::Grid;
use rayon::prelude::*;
use std::io::Write;

/// Per-sensor classes of a cell.
pub const FREE: u8 = 0;
pub const PSEUDO_OBSTACLE: u8 = 1;
pub const DARK: u8 = 2;
pub const VARIABLE_DARK: u8 = 3;

/// Fused classes of a cell.
pub const CLEARED: u8 = 0;
pub const IN_EVERY_PO: u8 = 1;
pub const NOT_CLEARED_DARK: u8 = 2;

/// The class of world point `point_m` for one sensor.
pub fn classify_point(view: &SensorView, obstacle: &ObstacleMap, point_m: crate::ir::Vec3) -> u8 {
    let Some((u, v, depth_m)) = view.locate(point_m) else {
        return DARK;
    };
    if !(u >= 0.0 && v >= 0.0 && u < view.width_px as f64 && v < view.height_px as f64) {
        return DARK;
    }
    let pixel = v as usize * view.width_px as usize + u as usize;
    if !view.in_window(depth_m) {
        return DARK;
    }
    if obstacle.seen[pixel] == Seen::Robot {
        return VARIABLE_DARK;
    }
    // The same codes for both kinds of sensor: the pseudo obstacle is the
    // ray from the pixel's code on (all of it where a presence sensor sees
    // the human, code 0).
    let code = obstacle.codes[pixel];
    if code != NEVER && view.depth_code(depth_m) >= code {
        PSEUDO_OBSTACLE
    } else {
        FREE
    }
}

/// The per-sensor classes of every cell (sensor-major, cells in grid order)
/// and the fused classes.
pub struct Volume {
    pub per_sensor: Vec<Vec<u8>>,
    pub fused: Vec<u8>,
}

pub fn pseudo_obstacle_volume(
    grid: &Grid,
    views: &[SensorView],
    obstacles: &[ObstacleMap],
) -> Volume {
    let per_sensor: Vec<Vec<u8>> = views
        .iter()
        .zip(obstacles)
        .map(|(view, obstacle)| {
            (0..grid.n_cells())
                .into_par_iter()
                .map(|cell| classify_point(view, obstacle, grid.centre(cell)))
                .collect()
        })
        .collect();
    let fused = (0..grid.n_cells())
        .map(|cell| fuse_cell(per_sensor.iter().map(|classes| classes[cell])))
        .collect();
    Volume { per_sensor, fused }
}

/// The fused class of a cell from its per-sensor classes.
pub fn fuse_cell(classes: impl Iterator<Item = u8>) -> u8 {
    let mut all_po = true;
    for class in classes {
        match class {
            FREE => return CLEARED,
            PSEUDO_OBSTACLE => {}
            _ => all_po = false,
        }
    }
    if all_po {
        IN_EVERY_PO
    } else {
        NOT_CLEARED_DARK
    }
}

/// Writes the volume as VTK legacy ASCII structured points: one scalar field
/// `pseudo_obstacle` (the fused classes) and one per sensor
/// (`po_<sensor name>`, the per-sensor classes). Points are the cell
/// centres, x fastest (the grid's own order).
pub fn write_vtk(
    out: &mut impl Write,
    grid: &Grid,
    views: &[SensorView],
    volume: &Volume,
) -> std::io::Result<()> {
    let [nx, ny, nz] = grid.dims;
    writeln!(out, "# vtk DataFile Version 3.0")?;
    writeln!(
        out,
        "cellc collide pseudo obstacle: 0 cleared, 1 in every sensor's pseudo obstacle, 2 not cleared (dark area)"
    )?;
    writeln!(out, "ASCII")?;
    writeln!(out, "DATASET STRUCTURED_POINTS")?;
    writeln!(out, "DIMENSIONS {nx} {ny} {nz}")?;
    writeln!(
        out,
        "ORIGIN {} {} {}",
        grid.origin_m[0], grid.origin_m[1], grid.origin_m[2]
    )?;
    writeln!(
        out,
        "SPACING {} {} {}",
        grid.cell_m, grid.cell_m, grid.cell_m
    )?;
    writeln!(out, "POINT_DATA {}", grid.n_cells())?;
    let field = |out: &mut dyn Write, name: &str, values: &[u8]| -> std::io::Result<()> {
        writeln!(out, "SCALARS {name} unsigned_char 1")?;
        writeln!(out, "LOOKUP_TABLE default")?;
        for line in values.chunks(32) {
            let text: Vec<String> = line.iter().map(|v| v.to_string()).collect();
            writeln!(out, "{}", text.join(" "))?;
        }
        Ok(())
    };
    field(out, "pseudo_obstacle", &volume.fused)?;
    for (view, classes) in views.iter().zip(&volume.per_sensor) {
        let name: String = view
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        field(out, &format!("po_{name}"), classes)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_free_sensor_clears_a_cell() {
        assert_eq!(fuse_cell([PSEUDO_OBSTACLE, FREE].into_iter()), CLEARED);
        assert_eq!(
            fuse_cell([PSEUDO_OBSTACLE, PSEUDO_OBSTACLE].into_iter()),
            IN_EVERY_PO
        );
        assert_eq!(
            fuse_cell([PSEUDO_OBSTACLE, DARK].into_iter()),
            NOT_CLEARED_DARK
        );
        assert_eq!(fuse_cell([VARIABLE_DARK].into_iter()), NOT_CLEARED_DARK);
    }
}
