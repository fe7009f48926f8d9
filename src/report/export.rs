//! Output: the compiled model of `cellc lower` as files numpy, scipy, MATLAB
//! and Julia read (layout in docs/ir.md): JSON for the grid, the sensors and
//! the objective, `.npy` for per-cell and per-row arrays (the npyz crate),
//! Matrix Market coordinate pattern for each incidence matrix A (a small
//! writer and reader here: no maintained crate writes the pattern format
//! without pulling in a whole sparse-matrix library). The readers exist for
//! the round-trip tests.

use crate::ir::{Mat3, Objective, Scenario, Sensor, SensorKind, Vec3};
use crate::lower::{Grid, Incidence, SensorPose};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::Path;

/// `grid.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GridFile {
    /// Centre of cell 0.
    pub origin_m: Vec3,
    pub cell_m: f64,
    pub dims: [usize; 3],
}

impl From<&Grid> for GridFile {
    fn from(grid: &Grid) -> Self {
        GridFile {
            origin_m: grid.origin_m,
            cell_m: grid.cell_m,
            dims: grid.dims,
        }
    }
}

/// One sensor of `sensors.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorFile {
    pub name: String,
    /// `"depth"` or `"presence"`.
    pub kind: String,
    pub width: u32,
    pub height: u32,
    /// A pinhole's intrinsics.
    #[serde(rename = "K", default, skip_serializing_if = "Option::is_none")]
    pub k: Option<Mat3>,
    /// How a scanner's or a light curtain's beams are made (docs/model.md
    /// section 3): the fan's first azimuth, step, plane elevations and beam
    /// height, or the beams' spacing and thickness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beams: Option<crate::lower::PixelRays>,
    /// Columns are the sensor's x (right), y (down), z (optical axis) in the world.
    #[serde(rename = "R_world_from_sensor")]
    pub r_world_from_sensor: Mat3,
    pub position_m: Vec3,
    /// `[min, max]`; `max` is `null` for a presence sensor without a range
    /// (no upper limit).
    pub range_m: (f64, Option<f64>),
    pub slice_m: f64,
    /// How the slices widen with depth (`resolution L + P %`: P / 100; the
    /// slice starting at depth b is `slice_m + slice_growth b` wide).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub slice_growth: f64,
    /// k x k sub-rays per pixel.
    pub subrays: u32,
    /// The file names of this sensor's incidence and row labels.
    pub incidence_file: String,
    pub slices_file: String,
    /// The chord length of every entry of A, in the order of the Matrix
    /// Market entries (float64, (nnz,)), and the volume fraction of each
    /// cell in view (float64, (N,)); written under the consistent model.
    pub chords_file: String,
    pub view_file: String,
}

/// `sensors.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorsFile {
    pub sensors: Vec<SensorFile>,
}

/// `objective.json`: the model, the cost's constants and the separation
/// penalty at the lowered s: everything J is recomputed from besides the
/// arrays (docs/ir.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectiveFile {
    /// `"consistent"` or `"paper"`.
    pub model: String,
    /// `"union"` or `"mean"`: the paper's model's aggregation (the
    /// consistent model always takes the chord-weighted mean).
    pub aggregate: String,
    pub k: f64,
    pub eps: f64,
    pub scale_by_n: bool,
    /// What the two sums of J are multiplied by: 1, or with `scale_by_n`
    /// 1/N under the paper's model and `1 / prod(n_a - 1)` (the work
    /// cell's volume in cells) under the consistent one.
    pub scale: f64,
    /// `"cells"` (every cell weighs 1) or `"volume"` (the consistent
    /// model: a cell weighs the share of its cube inside the work cell,
    /// `axis_weights[0][ix] * axis_weights[1][iy] * axis_weights[2][iz]`).
    pub quadrature: String,
    /// Per axis, the share of each slab of cells inside the work cell
    /// (`"volume"` quadrature; empty lists for `"cells"`).
    pub axis_weights: [Vec<f64>; 3],
    /// The thickness of each occupancy source's body (consistent model),
    /// in declaration order.
    pub occupancy_thickness_m: Vec<NamedValue>,
    /// The thickness of each robot's links (consistent model), by robot;
    /// empty without a robot.
    pub robot_thickness_m: Vec<NamedValue>,
    pub separation_m: f64,
    pub separation_weight: f64,
    /// The parameter values the model was lowered at (SI units), in
    /// declaration order.
    pub s: Vec<ParamValue>,
    pub penalty: f64,
}

/// A named number of `objective.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedValue {
    pub name: String,
    pub value: f64,
}

/// One parameter value of `objective.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamValue {
    pub name: String,
    pub value: f64,
}

/// A file-name-safe form of a sensor name (letters, digits, `_`, `-`).
pub fn file_stem(name: &str) -> String {
    let stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if stem.is_empty() {
        "sensor".into()
    } else {
        stem
    }
}

impl SensorFile {
    pub fn new(sensor: &Sensor, pose: &SensorPose, grid: &Grid) -> Self {
        let range = crate::lower::incidence::RangeAndSlices::of(sensor, grid);
        let stem = file_stem(&sensor.name);
        SensorFile {
            name: sensor.name.clone(),
            kind: match sensor.kind {
                SensorKind::Depth => "depth".into(),
                SensorKind::Presence => "presence".into(),
            },
            width: sensor.width_px,
            height: sensor.height_px,
            k: pose.projection.k().copied(),
            beams: pose
                .projection
                .k()
                .is_none()
                .then(|| pose.projection.clone()),
            r_world_from_sensor: pose.rotation,
            position_m: pose.position_m,
            range_m: (
                range.range_min_m,
                range.range_max_m.is_finite().then_some(range.range_max_m),
            ),
            slice_m: range.slice_m,
            slice_growth: range.growth,
            subrays: range.subrays,
            incidence_file: format!("{stem}.incidence.mtx"),
            slices_file: format!("{stem}.slices.npy"),
            chords_file: format!("{stem}.chords.npy"),
            view_file: format!("{stem}.view.npy"),
        }
    }
}

impl ObjectiveFile {
    pub fn new(scenario: &Scenario, grid: &Grid, s: &[f64], penalty: f64) -> Self {
        let objective: &Objective = &scenario.objective;
        let consistent = objective.model == crate::ir::Model::Consistent;
        let weights = crate::prob::cost::VolumeWeights::of(&scenario.workcell);
        let scale = match (objective.scale_by_n, consistent) {
            (false, _) => 1.0,
            (true, false) => 1.0 / grid.n_cells() as f64,
            (true, true) => 1.0 / weights.volume_cells,
        };
        ObjectiveFile {
            model: if consistent { "consistent" } else { "paper" }.into(),
            aggregate: match objective.aggregate {
                crate::ir::Aggregate::Union => "union".into(),
                crate::ir::Aggregate::Mean => "mean".into(),
            },
            k: objective.k,
            eps: objective.eps,
            scale_by_n: objective.scale_by_n,
            scale,
            quadrature: if consistent { "volume" } else { "cells" }.into(),
            axis_weights: if consistent {
                weights.axes
            } else {
                Default::default()
            },
            occupancy_thickness_m: scenario
                .occupancy
                .iter()
                .map(|o| NamedValue {
                    name: o.name.clone(),
                    value: o.thickness_m,
                })
                .collect(),
            robot_thickness_m: scenario
                .robots
                .iter()
                .map(|r| NamedValue {
                    name: r.name.clone(),
                    value: r.thickness_m,
                })
                .collect(),
            separation_m: objective.separation_m,
            separation_weight: objective.separation_weight,
            s: scenario
                .params
                .iter()
                .zip(s)
                .map(|(p, &value)| ParamValue {
                    name: p.name.clone(),
                    value,
                })
                .collect(),
            penalty,
        }
    }
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> io::Result<()> {
    let mut writer = BufWriter::new(File::create(path)?);
    serde_json::to_writer_pretty(&mut writer, value).map_err(io::Error::other)?;
    writer.write_all(b"\n")?;
    writer.flush()
}

pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> io::Result<T> {
    serde_json::from_reader(BufReader::new(File::open(path)?)).map_err(io::Error::other)
}

/// `NAME.chords.npy`: float64 of shape (nnz,), the chord of every entry of
/// A in the order `write_incidence_mtx` writes the entries (rows in order,
/// columns increasing within a row).
pub fn write_incidence_chords_npy(path: &Path, incidence: &Incidence) -> io::Result<()> {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[incidence.n_entries() as u64])
        .writer(BufWriter::with_capacity(1 << 20, File::create(path)?))
        .begin_nd()?;
    let mut row_entries: Vec<(u32, f64)> = Vec::new();
    let mut result = Ok(());
    incidence.for_each_row(|row| {
        if result.is_err() {
            return;
        }
        row_entries.clear();
        row_entries.extend(
            (row.start as usize..row.end as usize)
                .map(|e| (incidence.cells[e], incidence.chords[e])),
        );
        row_entries.sort_unstable_by_key(|&(cell, _)| cell);
        for &(_, chord) in &row_entries {
            if let Err(e) = writer.push(&chord) {
                result = Err(e);
                return;
            }
        }
    });
    result?;
    writer.finish()
}

/// A float64 array of shape (N,).
pub fn write_npy_f64(path: &Path, values: &[f64]) -> io::Result<()> {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[values.len() as u64])
        .writer(BufWriter::new(File::create(path)?))
        .begin_nd()?;
    writer.extend(values.iter().copied())?;
    writer.finish()
}

pub fn read_npy_f64(path: &Path) -> io::Result<Vec<f64>> {
    let npy = npyz::NpyFile::new(BufReader::new(File::open(path)?))?;
    npy.into_vec::<f64>()
}

/// `NAME.slices.npy`: int64 of shape (rows, 2), per row of A the pixel index
/// `v * width + u` and the depth bin.
pub fn write_slices_npy(path: &Path, rows: &[(u32, u32)]) -> io::Result<()> {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[rows.len() as u64, 2])
        .writer(BufWriter::new(File::create(path)?))
        .begin_nd()?;
    writer.extend(
        rows.iter()
            .flat_map(|&(pixel, bin)| [pixel as i64, bin as i64]),
    )?;
    writer.finish()
}

/// `NAME.slices.npy` written straight from an incidence, without collecting
/// the tens of millions of row labels first.
pub fn write_incidence_slices_npy(path: &Path, incidence: &Incidence) -> io::Result<()> {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[incidence.n_rows() as u64, 2])
        .writer(BufWriter::with_capacity(1 << 20, File::create(path)?))
        .begin_nd()?;
    let mut result = Ok(());
    incidence.for_each_row(|row| {
        if result.is_ok() {
            result = writer
                .push(&(row.pixel as i64))
                .and_then(|_| writer.push(&(row.bin as i64)));
        }
    });
    result?;
    writer.finish()
}

/// The rows of a `NAME.slices.npy`.
pub fn read_slices_npy(path: &Path) -> io::Result<Vec<(u32, u32)>> {
    let npy = npyz::NpyFile::new(BufReader::new(File::open(path)?))?;
    if npy.shape().len() != 2 || npy.shape()[1] != 2 {
        return Err(io::Error::other(format!(
            "expected shape (rows, 2), found {:?}",
            npy.shape()
        )));
    }
    let flat = npy.into_vec::<i64>()?;
    let to_u32 =
        |v: i64| u32::try_from(v).map_err(|_| io::Error::other(format!("value {v} out of range")));
    flat.chunks_exact(2)
        .map(|pair| Ok((to_u32(pair[0])?, to_u32(pair[1])?)))
        .collect()
}

/// Appends the decimal digits of `value` to `out` (faster than `write!` for
/// the tens of millions of entries of a full-resolution A).
fn push_decimal(out: &mut Vec<u8>, mut value: u64) {
    let mut digits = [0u8; 20];
    let mut n = 0;
    loop {
        digits[n] = b'0' + (value % 10) as u8;
        value /= 10;
        n += 1;
        if value == 0 {
            break;
        }
    }
    out.extend(digits[..n].iter().rev());
}

/// `NAME.incidence.mtx`: A as a Matrix Market coordinate pattern matrix,
/// one-based `row column` pairs, rows in order and the columns of each row
/// increasing (the order of `Incidence::to_faer`).
pub fn write_incidence_mtx(
    path: &Path,
    incidence: &Incidence,
    sensor_name: &str,
) -> io::Result<()> {
    let n_rows = incidence.n_rows();
    let mut writer = BufWriter::with_capacity(1 << 20, File::create(path)?);
    writeln!(writer, "%%MatrixMarket matrix coordinate pattern general")?;
    writeln!(
        writer,
        "% cellc incidence of sensor {sensor_name}: rows = depth slices (pixel-major, then increasing depth), columns = cells (x fastest)"
    )?;
    writeln!(
        writer,
        "{} {} {}",
        n_rows,
        incidence.n_cells,
        incidence.n_entries()
    )?;
    let mut line = Vec::with_capacity(1 << 16);
    let mut columns = Vec::new();
    let mut result = Ok(());
    let mut r = 0u64;
    incidence.for_each_row(|row| {
        r += 1;
        if result.is_err() {
            return;
        }
        columns.clear();
        columns.extend_from_slice(&incidence.cells[row.start as usize..row.end as usize]);
        columns.sort_unstable();
        for &cell in &columns {
            push_decimal(&mut line, r);
            line.push(b' ');
            push_decimal(&mut line, cell as u64 + 1);
            line.push(b'\n');
        }
        if line.len() > (1 << 16) - 64 {
            result = writer.write_all(&line);
            line.clear();
        }
    });
    result?;
    writer.write_all(&line)?;
    writer.flush()
}

/// A Matrix Market coordinate pattern matrix: its size and zero-based
/// `(row, column)` entries in file order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PatternMatrix {
    pub n_rows: usize,
    pub n_cols: usize,
    pub entries: Vec<(u32, u32)>,
}

pub fn read_pattern_mtx(path: &Path) -> io::Result<PatternMatrix> {
    let bad = |what: String| io::Error::new(io::ErrorKind::InvalidData, what);
    let mut lines = BufReader::new(File::open(path)?).lines();
    let header = lines.next().ok_or_else(|| bad("empty file".into()))??;
    if !header.starts_with("%%MatrixMarket matrix coordinate pattern") {
        return Err(bad(format!(
            "not a coordinate pattern Matrix Market file: `{header}`"
        )));
    }
    let mut size = None;
    let mut entries = Vec::new();
    for line in lines {
        let line = line?;
        if line.starts_with('%') || line.trim().is_empty() {
            continue;
        }
        let numbers: Vec<u64> = line
            .split_whitespace()
            .map(|t| {
                t.parse::<u64>()
                    .map_err(|_| bad(format!("bad number in `{line}`")))
            })
            .collect::<Result<_, _>>()?;
        match (size, numbers.as_slice()) {
            (None, &[rows, cols, nnz]) => {
                size = Some((rows as usize, cols as usize));
                entries.reserve(nnz as usize);
            }
            (Some((rows, cols)), &[r, c])
                if r >= 1 && c >= 1 && r as usize <= rows && c as usize <= cols =>
            {
                entries.push(((r - 1) as u32, (c - 1) as u32));
            }
            _ => return Err(bad(format!("unexpected line `{line}`"))),
        }
    }
    let (n_rows, n_cols) = size.ok_or_else(|| bad("no size line".into()))?;
    Ok(PatternMatrix {
        n_rows,
        n_cols,
        entries,
    })
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
