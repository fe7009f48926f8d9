//! Stage 3 (lower): the consistent model's robot prior (`robot::RobotVolume`)
//! cached on disk, so that a second run over the same robot, obstacles and
//! grid reads it instead of sampling again (a URDF arm with mesh links over
//! thousands of configurations takes seconds).
//!
//! The key is the JSON text of everything the prior depends on: a format
//! version, the program (a rebuilt binary starts afresh), the robots (its kinematics, bodies, sampling, task; mesh bodies
//! by the content hash of their mesh and their voxel and padding), the
//! static obstacles (the samples that meet them are dropped), the work
//! cell and eps. Its 64-bit FNV-1a hash names the file; the whole key is
//! stored in the file and compared on load, so a collision can only cost a
//! recomputation. A file that cannot be read or does not match is ignored
//! and rewritten. Only priors that took a second or more are written.
//!
//! Where: `CELLC_CACHE_DIR`, else `$XDG_CACHE_HOME/cellc`, else
//! `$HOME/.cache/cellc`; `CELLC_CACHE=off` turns the cache off.

use super::Grid;
use super::robot::{RobotVolume, robots_prior_volume};
use crate::collide::cache::fnv1a_64;
use crate::ir::Scenario;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"CELLCPR\x01";
/// Bump when the prior's computation changes.
const FORMAT_VERSION: u32 = 1;

/// Where a prior came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    Cache,
    Computed,
}

/// The cache folder of this environment, `None` when the cache is off.
pub fn default_dir() -> Option<PathBuf> {
    if std::env::var("CELLC_CACHE").is_ok_and(|v| v == "off" || v == "0") {
        return None;
    }
    if let Some(dir) = std::env::var_os("CELLC_CACHE_DIR") {
        return Some(PathBuf::from(dir));
    }
    if let Some(dir) = std::env::var_os("XDG_CACHE_HOME") {
        return Some(PathBuf::from(dir).join("cellc"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache").join("cellc"))
}

fn key(scenario: &Scenario) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct Key<'a> {
        format: u32,
        /// The program that computed the prior (its version, and the size
        /// and time of its executable): a rebuilt cellc never trusts a
        /// prior an older build wrote, whatever changed in the code.
        program: String,
        robots: &'a [crate::ir::Robot],
        obstacles: &'a [crate::ir::Obstacle],
        workcell: &'a crate::ir::Workcell,
        eps: f64,
    }
    let program = std::env::current_exe()
        .and_then(std::fs::metadata)
        .map(|m| {
            let modified = m
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos());
            format!("{} {} {modified}", env!("CARGO_PKG_VERSION"), m.len())
        })
        .unwrap_or_else(|_| env!("CARGO_PKG_VERSION").to_string());
    serde_json::to_vec(&Key {
        format: FORMAT_VERSION,
        program,
        robots: &scenario.robots,
        obstacles: &scenario.obstacles,
        workcell: &scenario.workcell,
        eps: scenario.objective.eps,
    })
    .unwrap_or_default()
}

/// The robot prior of the scenario's robots (combined, see
/// `robot::robots_prior_volume`) on
/// `grid`: from `dir` when a matching file is there, else computed (and
/// written there when it took a second or more).
pub fn robot_volume_cached(
    scenario: &Scenario,
    grid: &Grid,
    dir: Option<&Path>,
    on_layer: &(dyn Fn() + Sync),
) -> (RobotVolume, Origin) {
    let compute = || {
        robots_prior_volume(
            &scenario.robots,
            &scenario.obstacles,
            grid,
            scenario.objective.eps,
            on_layer,
        )
    };
    let Some(dir) = dir else {
        return (compute(), Origin::Computed);
    };
    let key = key(scenario);
    let path = dir.join(format!("robot-prior-{:016x}.bin", fnv1a_64(&key)));
    if let Some(volume) = read(&path, &key, grid.n_cells()) {
        return (volume, Origin::Cache);
    }
    let start = std::time::Instant::now();
    let volume = compute();
    if start.elapsed() >= std::time::Duration::from_secs(1) {
        // A failed write costs only the next run's time.
        let _ = write(&path, &key, &volume);
    }
    (volume, Origin::Computed)
}

fn write(path: &Path, key: &[u8], volume: &RobotVolume) -> std::io::Result<()> {
    let n = volume.p_robot.len();
    let mut out = Vec::with_capacity(32 + key.len() + 24 * n);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(key.len() as u64).to_le_bytes());
    out.extend_from_slice(key);
    out.extend_from_slice(&(n as u64).to_le_bytes());
    for field in [&volume.p_robot, &volume.weight, &volume.mu_robot] {
        for x in field.iter() {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    crate::collide::cache::write_atomically(path, &out)
}

fn read(path: &Path, key: &[u8], n_cells: usize) -> Option<RobotVolume> {
    let bytes = std::fs::read(path).ok()?;
    let mut at = 0usize;
    let mut take = |len: usize| -> Option<&[u8]> {
        let slice = bytes.get(at..at.checked_add(len)?)?;
        at += len;
        Some(slice)
    };
    if take(8)? != MAGIC {
        return None;
    }
    let key_len = u64::from_le_bytes(take(8)?.try_into().ok()?) as usize;
    if take(key_len)? != key {
        return None;
    }
    let n = u64::from_le_bytes(take(8)?.try_into().ok()?) as usize;
    if n != n_cells {
        return None;
    }
    let mut field = || -> Option<Vec<f64>> {
        let raw = take(n.checked_mul(8)?)?;
        Some(
            raw.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                .collect(),
        )
    };
    let p_robot = field()?;
    let weight = field()?;
    let mu_robot = field()?;
    Some(RobotVolume {
        p_robot,
        weight,
        mu_robot,
    })
}
