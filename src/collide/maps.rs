//! On-line collision check: compact manipulator maps and the check itself,
//! tests [3] and [4] per sensor and the fusion [5] over sensors (docs/model.md
//! section 8).
//!
//! A manipulator map of one configuration for one sensor is stored as the
//! pixel box of the robot's image plus run-length rows: each `Run` is a
//! stretch of consecutive robot pixels of one image row with their depth
//! codes, kept as a 16-bit base and one byte per pixel above it (a run is
//! split where its codes would span more than 255). Runs of equal codes
//! store no bytes at all. The check of a configuration walks
//! its runs against the obstacle map's codes: a pixel is flagged when the
//! manipulator code reaches the obstacle code (see `collide` for the codes).

use super::render::{BodyRays, ObstacleMap, PixelBox};
use super::{NEVER, RobotModel, SensorView};
use crate::ir::Shape;
use rayon::prelude::*;

/// Marks a run whose every pixel has the code `base`.
pub const UNIFORM: u64 = u64::MAX;

/// Consecutive robot pixels `u_start .. u_start + len` of row `v`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    pub v: u16,
    pub u_start: u16,
    pub len: u16,
    /// The smallest code of the run.
    pub base: u16,
    /// Where the run's `len` code offsets start in the deltas array, or
    /// `UNIFORM`.
    pub deltas_at: u64,
}

/// A borrowed manipulator map: what the check reads.
#[derive(Debug, Clone, Copy)]
pub struct MapRef<'a> {
    pub bbox: PixelBox,
    pub runs: &'a [Run],
    pub deltas: &'a [u8],
}

/// One configuration's manipulator map for one sensor, owning its data.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompactMap {
    pub bbox: PixelBox,
    pub runs: Vec<Run>,
    pub deltas: Vec<u8>,
}

impl CompactMap {
    pub fn as_ref(&self) -> MapRef<'_> {
        MapRef {
            bbox: self.bbox,
            runs: &self.runs,
            deltas: &self.deltas,
        }
    }

    /// The number of robot pixels.
    pub fn n_pixels(&self) -> usize {
        self.runs.iter().map(|r| r.len as usize).sum()
    }
}

/// Appends the runs of one row, given per pixel `Some(code)` or `None`.
fn push_row_runs(v: u32, codes: &[(u32, u16)], map: &mut CompactMap) {
    // `codes` holds the robot pixels of the row in increasing u.
    let mut start = 0;
    while start < codes.len() {
        let (mut lo, mut hi) = (codes[start].1, codes[start].1);
        let mut end = start + 1;
        while end < codes.len()
            && codes[end].0 == codes[end - 1].0 + 1
            && end - start < u16::MAX as usize
        {
            let c = codes[end].1;
            let (new_lo, new_hi) = (lo.min(c), hi.max(c));
            if new_hi - new_lo > 255 {
                break;
            }
            (lo, hi) = (new_lo, new_hi);
            end += 1;
        }
        let deltas_at = if lo == hi {
            UNIFORM
        } else {
            let at = map.deltas.len() as u64;
            map.deltas
                .extend(codes[start..end].iter().map(|&(_, c)| (c - lo) as u8));
            at
        };
        map.runs.push(Run {
            v: v as u16,
            u_start: codes[start].0 as u16,
            len: (end - start) as u16,
            base: lo,
            deltas_at,
        });
        start = end;
    }
}

/// The compact manipulator map of the robot bodies `shapes` (world
/// coordinates, one configuration, none fastened) for one sensor.
pub fn compact_map(view: &SensorView, shapes: &[Shape]) -> CompactMap {
    compact_map_of(view, &BodyRays::new(view, shapes, &[], &[]))
}

/// The compact manipulator map of prepared bodies for one sensor. Pixels
/// whose ray meets the body only nearer than `rho_min` (code 0) can never
/// be flagged and are left out.
pub fn compact_map_of(view: &SensorView, bodies: &BodyRays) -> CompactMap {
    let reach = bodies.reach();
    let mut map = CompactMap::default();
    let mut on_row = Vec::new();
    let mut row_codes = Vec::new();
    for v in reach.v0..reach.v1 {
        bodies.on_row(v, &mut on_row);
        row_codes.clear();
        let rays = view.row_rays(v);
        for u in reach.u0..reach.u1 {
            if let Some(depth) = bodies.depth(view, &on_row, &rays, u, v) {
                let code = view.depth_code(depth);
                if code == 0 {
                    continue;
                }
                row_codes.push((u, code));
            }
        }
        if let (Some(first), Some(last)) = (row_codes.first(), row_codes.last()) {
            map.bbox = map.bbox.union(PixelBox {
                u0: first.0,
                v0: v,
                u1: last.0 + 1,
                v1: v + 1,
            });
        }
        push_row_runs(v, &row_codes, &mut map);
    }
    map
}

/// The compact maps of one configuration for every sensor.
pub fn compact_maps_at(model: &RobotModel, views: &[SensorView], q: &[f64]) -> Vec<CompactMap> {
    let (shapes, fastened) = model.bodies_at(q);
    views
        .iter()
        .map(|view| {
            compact_map_of(
                view,
                &BodyRays::new(view, &shapes, &fastened, &model.mounts),
            )
        })
        .collect()
}

/// Test [3] / [4] for one sensor: the first kept pixel `(u, v)` where the
/// manipulator code reaches the obstacle code, `None` when there is none.
pub fn first_flagged(obstacle: &ObstacleMap, map: MapRef<'_>) -> Option<(u32, u32)> {
    if !map.bbox.intersects(&obstacle.active) {
        return None;
    }
    let width = obstacle.width_px as usize;
    for run in map.runs {
        let row_at = run.v as usize * width + run.u_start as usize;
        let Some(o) = obstacle.codes.get(row_at..row_at + run.len as usize) else {
            continue;
        };
        if run_hits(run, o, map.deltas) {
            let i = (0..run.len as usize)
                .find(|&i| manipulator_code(run, i, map.deltas) >= o[i])
                .unwrap_or(0);
            return Some((run.u_start as u32 + i as u32, run.v as u32));
        }
    }
    None
}

/// Whether test [3] / [4] flags the configuration for this sensor.
pub fn flags(obstacle: &ObstacleMap, map: MapRef<'_>) -> bool {
    if !map.bbox.intersects(&obstacle.active) {
        return false;
    }
    let width = obstacle.width_px as usize;
    map.runs.iter().any(|run| {
        let row_at = run.v as usize * width + run.u_start as usize;
        obstacle
            .codes
            .get(row_at..row_at + run.len as usize)
            .is_some_and(|o| run_hits(run, o, map.deltas))
    })
}

#[inline]
fn manipulator_code(run: &Run, i: usize, deltas: &[u8]) -> u16 {
    if run.deltas_at == UNIFORM {
        run.base
    } else {
        run.base
            .saturating_add(deltas.get(run.deltas_at as usize + i).copied().unwrap_or(0) as u16)
    }
}

/// The inner loop: does any pixel of the run reach its obstacle code?
/// Written as branch-free folds over chunks so that the compiler
/// vectorises it; the chunks bound the work done after a hit.
#[inline]
fn run_hits(run: &Run, obstacle_codes: &[u16], deltas: &[u8]) -> bool {
    const CHUNK: usize = 64;
    let base = run.base;
    if run.deltas_at == UNIFORM {
        return obstacle_codes
            .chunks(CHUNK)
            .any(|chunk| chunk.iter().fold(false, |acc, &o| acc | (base >= o)));
    }
    let at = run.deltas_at as usize;
    let Some(d) = deltas.get(at..at + obstacle_codes.len()) else {
        return false;
    };
    obstacle_codes
        .chunks(CHUNK)
        .zip(d.chunks(CHUNK))
        .any(|(oc, dc)| {
            oc.iter().zip(dc).fold(false, |acc, (&o, &d)| {
                acc | (base.saturating_add(d as u16) >= o)
            })
        })
}

/// The fused verdict of one configuration (rule [5]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Verdict {
    /// Collision free: at least one sensor reports no pseudo collision.
    pub free: bool,
    /// The sensors (indices) that reported a pseudo collision, in scan
    /// order. With early exit these are the ones scanned before the first
    /// clear sensor; in a pseudo collision, every sensor.
    pub flagged_by: Vec<usize>,
    /// The first sensor that saw no pseudo collision, if any.
    pub cleared_by: Option<usize>,
    /// Whether every sensor was scanned (false after an early exit).
    pub exhaustive: bool,
}

/// Rule [5] over the sensors, in order: with `early_exit`, scanning stops at
/// the first sensor that reports no pseudo collision (the paper's worst
/// case is then linear in the number of sensors); without it every sensor
/// is scanned, so `flagged_by` lists all that flag. `sensor_flags` returns
/// `None` for a sensor that may not clear (a scanner or a light curtain:
/// `ObstacleMap::witness`), which then neither flags nor clears; with no
/// sensor that clears, the configuration is not free.
pub fn fuse(
    n_sensors: usize,
    early_exit: bool,
    mut sensor_flags: impl FnMut(usize) -> Option<bool>,
) -> Verdict {
    let mut flagged_by = Vec::new();
    let mut cleared_by = None;
    for s in 0..n_sensors {
        let Some(flagged) = sensor_flags(s) else {
            continue;
        };
        if flagged {
            flagged_by.push(s);
        } else {
            cleared_by.get_or_insert(s);
            if early_exit {
                return Verdict {
                    free: true,
                    flagged_by,
                    cleared_by,
                    exhaustive: s + 1 == n_sensors,
                };
            }
        }
    }
    Verdict {
        // With no sensor at all nothing clears a configuration.
        free: cleared_by.is_some(),
        flagged_by,
        cleared_by,
        exhaustive: true,
    }
}

/// Manipulator maps of many configurations for every sensor, stored flat:
/// entry `config * n_sensors + sensor` names a range of `runs`, and the
/// runs' `deltas_at` index the shared `deltas`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapSet {
    pub n_sensors: usize,
    pub configs: Vec<Vec<f64>>,
    pub entries: Vec<MapEntry>,
    pub runs: Vec<Run>,
    pub deltas: Vec<u8>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MapEntry {
    pub bbox: PixelBox,
    pub runs_start: u64,
    pub runs_end: u64,
}

impl MapSet {
    /// Computes the maps of `configs` for every view, in parallel over
    /// configurations; the result does not depend on the thread count.
    pub fn build(model: &RobotModel, views: &[SensorView], configs: Vec<Vec<f64>>) -> MapSet {
        let mut set = MapSet {
            n_sensors: views.len(),
            ..MapSet::default()
        };
        // In blocks, so that at most one block of maps exists twice (as
        // computed and as appended) at any time.
        for block in configs.chunks(256) {
            let per_config: Vec<Vec<CompactMap>> = block
                .par_iter()
                .map(|q| compact_maps_at(model, views, q))
                .collect();
            for maps in per_config {
                for map in maps {
                    set.push(map);
                }
            }
        }
        set.configs = configs;
        set
    }

    /// Appends one map (configurations in order, sensors in order).
    pub fn push(&mut self, map: CompactMap) {
        let shift = self.deltas.len() as u64;
        let runs_start = self.runs.len() as u64;
        self.runs.extend(map.runs.iter().map(|r| Run {
            deltas_at: if r.deltas_at == UNIFORM {
                UNIFORM
            } else {
                r.deltas_at + shift
            },
            ..*r
        }));
        self.deltas.extend_from_slice(&map.deltas);
        self.entries.push(MapEntry {
            bbox: map.bbox,
            runs_start,
            runs_end: self.runs.len() as u64,
        });
    }

    pub fn n_configs(&self) -> usize {
        self.configs.len()
    }

    /// The map of configuration `config` for sensor `sensor`.
    pub fn get(&self, config: usize, sensor: usize) -> MapRef<'_> {
        let entry = self.entries[config * self.n_sensors + sensor];
        MapRef {
            bbox: entry.bbox,
            runs: &self.runs[entry.runs_start as usize..entry.runs_end as usize],
            deltas: &self.deltas,
        }
    }

    /// Bytes held in memory by the maps (runs, deltas, entries).
    pub fn size_bytes(&self) -> usize {
        self.runs.len() * std::mem::size_of::<Run>()
            + self.deltas.len()
            + self.entries.len() * std::mem::size_of::<MapEntry>()
    }

    /// The fused verdict of configuration `config` against the obstacle
    /// maps (one per sensor, in the same order).
    pub fn check(&self, config: usize, obstacles: &[ObstacleMap], early_exit: bool) -> Verdict {
        fuse(self.n_sensors.min(obstacles.len()), early_exit, |s| {
            obstacles[s]
                .witness
                .then(|| flags(&obstacles[s], self.get(config, s)))
        })
    }

    /// Checks every configuration, in parallel; the verdicts are in order.
    pub fn check_all(&self, obstacles: &[ObstacleMap], early_exit: bool) -> Vec<Verdict> {
        (0..self.n_configs())
            .into_par_iter()
            .map(|c| self.check(c, obstacles, early_exit))
            .collect()
    }
}

/// Sanity of a code array against a map (used after loading from disk): a
/// run must lie inside the image and its deltas inside the array.
pub fn runs_are_valid(set: &MapSet, views: &[SensorView]) -> bool {
    if set.n_sensors != views.len() || set.entries.len() != set.configs.len() * set.n_sensors {
        return false;
    }
    set.entries.iter().enumerate().all(|(i, entry)| {
        let view = &views[i % set.n_sensors];
        entry.runs_start <= entry.runs_end
            && entry.runs_end <= set.runs.len() as u64
            && set.runs[entry.runs_start as usize..entry.runs_end as usize]
                .iter()
                .all(|r| {
                    (r.v as u32) < view.height_px
                        && r.u_start as u32 + r.len as u32 <= view.width_px
                        && r.base < NEVER
                        && (r.deltas_at == UNIFORM
                            || r.deltas_at.saturating_add(r.len as u64) <= set.deltas.len() as u64)
                })
    })
}
