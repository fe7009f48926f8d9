//! On-line collision check: manipulator map sets cached on disk.
//!
//! The key is the JSON text (serde_json) of everything the maps depend on:
//! a format version, the robot model (its section, the fastened bodies and
//! the mounting obstacles' shapes), every sensor's view (pose, intrinsics,
//! image, depth window, resolution) and the configurations. Its
//! 64-bit FNV-1a hash names the file; the whole key is stored in the file
//! and compared on load, so a hash collision can only cost a recomputation,
//! never a wrong map. A file that cannot be read, is truncated, or fails the
//! run checks is ignored (and rewritten), never trusted.

use super::maps::{MapEntry, MapSet, Run, runs_are_valid};
use super::render::PixelBox;
use super::{RobotModel, SensorView};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"CELLCMM\x01";
/// Bump when the map layout or the rendering rules change (2: presence
/// maps hold depth codes, fastened bodies are cut at their mounting).
const FORMAT_VERSION: u32 = 2;

/// The 64-bit FNV-1a hash: tiny, stable across platforms and releases.
pub fn fnv1a_64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        hash ^= b as u64;
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, then a
/// rename), creating the folder: a reader never sees half a file. The
/// caches on disk (these maps, `lower::cache`'s priors) write this way.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let temporary = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&temporary, bytes)?;
    std::fs::rename(&temporary, path)
}

/// The key bytes of a map set.
pub fn cache_key(model: &RobotModel, views: &[SensorView], configs: &[Vec<f64>]) -> Vec<u8> {
    #[derive(serde::Serialize)]
    struct Key<'a> {
        format: u32,
        robot: &'a RobotModel,
        sensors: &'a [SensorView],
        configs: &'a [Vec<f64>],
    }
    serde_json::to_vec(&Key {
        format: FORMAT_VERSION,
        robot: model,
        sensors: views,
        configs,
    })
    .unwrap_or_default()
}

/// The file that holds the maps of `key` under `dir`.
pub fn cache_path(dir: &Path, key: &[u8]) -> PathBuf {
    dir.join(format!("manipulator-maps-{:016x}.bin", fnv1a_64(key)))
}

/// Where a map set came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    Cache,
    Computed,
}

/// The map set of `configs`: from `dir` when a valid file for the same key
/// is there, else computed (and written there when `dir` is given; a write
/// failure is returned as a warning, the maps are still good).
pub fn load_or_build(
    model: &RobotModel,
    views: &[SensorView],
    configs: Vec<Vec<f64>>,
    dir: Option<&Path>,
) -> (MapSet, Origin, Option<String>) {
    let key = cache_key(model, views, &configs);
    if let Some(dir) = dir {
        let path = cache_path(dir, &key);
        if let Some(set) = read(&path, &key, configs.clone(), views) {
            return (set, Origin::Cache, None);
        }
        let set = MapSet::build(model, views, configs);
        let warning = write(&path, &key, &set)
            .err()
            .map(|e| format!("could not write the map cache {}: {e}", path.display()));
        return (set, Origin::Computed, warning);
    }
    (MapSet::build(model, views, configs), Origin::Computed, None)
}

/// Writes a map set (atomically: a temporary file, then a rename).
pub fn write(path: &Path, key: &[u8], set: &MapSet) -> std::io::Result<()> {
    let mut out = Vec::with_capacity(64 + key.len() + set.size_bytes());
    out.extend_from_slice(MAGIC);
    let put = |out: &mut Vec<u8>, x: u64| out.extend_from_slice(&x.to_le_bytes());
    put(&mut out, key.len() as u64);
    out.extend_from_slice(key);
    put(&mut out, set.n_sensors as u64);
    put(&mut out, set.entries.len() as u64);
    for e in &set.entries {
        for x in [e.bbox.u0, e.bbox.v0, e.bbox.u1, e.bbox.v1] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        put(&mut out, e.runs_start);
        put(&mut out, e.runs_end);
    }
    put(&mut out, set.runs.len() as u64);
    for r in &set.runs {
        for x in [r.v, r.u_start, r.len, r.base] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        put(&mut out, r.deltas_at);
    }
    put(&mut out, set.deltas.len() as u64);
    out.extend_from_slice(&set.deltas);
    write_atomically(path, &out)
}

/// A little-endian reader that fails (returns `None`) instead of panicking.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n)?;
        let slice = self.bytes.get(self.at..end)?;
        self.at = end;
        Some(slice)
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }
    /// A count whose items take at least `item_bytes` each: refuses counts
    /// the rest of the file cannot hold (so a corrupt count cannot make us
    /// allocate gigabytes).
    fn count(&mut self, item_bytes: usize) -> Option<usize> {
        let n = usize::try_from(self.u64()?).ok()?;
        (n.checked_mul(item_bytes)? <= self.bytes.len() - self.at).then_some(n)
    }
}

/// Reads a map set written by `write` for the same key, or `None`.
pub fn read(
    path: &Path,
    key: &[u8],
    configs: Vec<Vec<f64>>,
    views: &[SensorView],
) -> Option<MapSet> {
    let bytes = std::fs::read(path).ok()?;
    let mut r = Reader {
        bytes: &bytes,
        at: 0,
    };
    if r.take(8)? != MAGIC {
        return None;
    }
    let key_len = r.count(1)?;
    if r.take(key_len)? != key {
        return None;
    }
    let n_sensors = usize::try_from(r.u64()?).ok()?;
    let n_entries = r.count(32)?;
    let mut entries = Vec::with_capacity(n_entries);
    for _ in 0..n_entries {
        let bbox = PixelBox {
            u0: r.u32()?,
            v0: r.u32()?,
            u1: r.u32()?,
            v1: r.u32()?,
        };
        entries.push(MapEntry {
            bbox,
            runs_start: r.u64()?,
            runs_end: r.u64()?,
        });
    }
    let n_runs = r.count(16)?;
    let mut runs = Vec::with_capacity(n_runs);
    for _ in 0..n_runs {
        runs.push(Run {
            v: r.u16()?,
            u_start: r.u16()?,
            len: r.u16()?,
            base: r.u16()?,
            deltas_at: r.u64()?,
        });
    }
    let n_deltas = r.count(1)?;
    let deltas = r.take(n_deltas)?.to_vec();
    if r.at != bytes.len() {
        return None;
    }
    let set = MapSet {
        n_sensors,
        configs,
        entries,
        runs,
        deltas,
    };
    runs_are_valid(&set, views).then_some(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_its_published_test_vectors() {
        assert_eq!(fnv1a_64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a_64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a_64(b"foobar"), 0x85944171f73967e8);
    }
}
