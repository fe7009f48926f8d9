//! Benchmark of stage 4 at the paper's resolution: 836,381 cells of 3 cm,
//! 640 x 480 pixels. Prints the time of the per-sensor pass (slices,
//! recurrences, return to cells) and of the fusion and cost, for both
//! sensor kinds and both aggregations, and the peak resident memory.
//!
//! The incidence here is synthetic (rays marched in half-cell steps from a
//! sensor outside the work cell), of the real size and access pattern.

use cellc::ir::{Aggregate, Objective, SensorKind};
use cellc::lower::{Grid, Incidence};
use cellc::prob::cells::{complements, sensor_cells, sensor_cells_in_chunks};
use cellc::prob::cost::fuse_and_cost;
use std::time::Instant;

fn paper_grid() -> Grid {
    Grid {
        origin_m: [0.0; 3],
        cell_m: 0.03,
        dims: [91, 91, 101],
    }
}

/// Rays from `eye_m` through a 640 x 480 image looking along +x (60 x 45
/// degrees), marched in steps of h / 2 up to 5 m; consecutive repeats
/// dropped, bins of 2 cm.
fn synthetic_incidence(grid: &Grid, eye_m: [f64; 3]) -> Incidence {
    let (width, height) = (640u32, 480u32);
    let (fov_h, fov_v) = (60f64.to_radians(), 45f64.to_radians());
    let mut pixel_ptr = vec![0u64];
    let mut cells = Vec::new();
    let mut bins = Vec::new();
    let h = grid.cell_m;
    for v in 0..height {
        for u in 0..width {
            let x = ((u as f64 + 0.5) / width as f64 - 0.5) * 2.0 * (fov_h / 2.0).tan();
            let y = ((v as f64 + 0.5) / height as f64 - 0.5) * 2.0 * (fov_v / 2.0).tan();
            let norm = (1.0 + x * x + y * y).sqrt();
            let dir = [1.0 / norm, x / norm, -y / norm];
            let mut last = u32::MAX;
            let mut t = 0.0;
            while t < 5.0 {
                let p = [
                    eye_m[0] + t * dir[0],
                    eye_m[1] + t * dir[1],
                    eye_m[2] + t * dir[2],
                ];
                let i: Vec<i64> = (0..3)
                    .map(|a| ((p[a] - grid.origin_m[a]) / h).round() as i64)
                    .collect();
                if (0..3).all(|a| i[a] >= 0 && (i[a] as usize) < grid.dims[a]) {
                    let c = grid.index(i[0] as usize, i[1] as usize, i[2] as usize) as u32;
                    if c != last {
                        let centre = grid.centre(c as usize);
                        let depth = (0..3)
                            .map(|a| (centre[a] - eye_m[a]).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        cells.push(c);
                        bins.push((depth / 0.02) as u32);
                        last = c;
                    }
                }
                t += h / 2.0;
            }
            // Keep bins non-decreasing (centre depths of successive cells can dip).
            let start = *pixel_ptr.last().unwrap() as usize;
            for e in start + 1..cells.len() {
                bins[e] = bins[e].max(bins[e - 1]);
            }
            pixel_ptr.push(cells.len() as u64);
        }
    }
    Incidence {
        n_cells: grid.n_cells(),
        width,
        height,
        pixel_ptr,
        cells,
        bins,
    }
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// CPU time of the whole process so far (every thread), nanoseconds, from
/// `/proc/self/task/*/schedstat`. On a loaded shared machine it varies much
/// less than wall time, so it is printed beside it.
fn process_cpu_ns() -> u64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    tasks
        .flatten()
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| {
            s.split_whitespace()
                .next()
                .and_then(|x| x.parse::<u64>().ok())
        })
        .sum()
}

/// A timing over several runs: best and median wall time, median CPU time
/// (all threads), milliseconds.
struct Timing {
    best_ms: f64,
    median_ms: f64,
    cpu_ms: f64,
}

impl std::fmt::Display for Timing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wall best {:.1} ms, median {:.1} ms; CPU {:.1} ms",
            self.best_ms, self.median_ms, self.cpu_ms
        )
    }
}

fn time_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> Timing {
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for _ in 0..runs {
        let (t, c) = (Instant::now(), process_cpu_ns());
        std::hint::black_box(f());
        wall.push(t.elapsed().as_secs_f64() * 1e3);
        cpu.push((process_cpu_ns() - c) as f64 * 1e-6);
    }
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    Timing {
        best_ms: wall[0],
        median_ms: wall[runs / 2],
        cpu_ms: cpu[runs / 2],
    }
}

fn main() {
    let threads = rayon::current_num_threads();
    let grid = paper_grid();
    let n = grid.n_cells();
    println!("stage 4 benchmark: {n} cells, 640 x 480 pixels, {threads} rayon threads");
    // Priors: a human-like occupancy in the middle, a robot near the centre, a wall.
    let mut p_obstacle = vec![0.0; n];
    let mut p_robot = vec![0.0; n];
    for (c, (o, r)) in p_obstacle.iter_mut().zip(&mut p_robot).enumerate() {
        let x = grid.centre(c);
        let d = ((x[0] - 1.6).powi(2) + (x[1] - 1.35).powi(2)).sqrt();
        *o = if (0.6..0.66).contains(&x[0]) && x[2] < 1.2 {
            1.0
        } else {
            0.002 * (1.0 - d / 1.35).max(0.0)
        };
        *r = if d < 0.6 && x[2] < 1.5 {
            0.3 * (1.0 - d / 0.6)
        } else {
            0.0
        };
    }
    let complements = complements(&p_obstacle, &p_robot);
    let t = Instant::now();
    let incidence = synthetic_incidence(&grid, [-0.5, 1.35, 1.5]);
    println!(
        "synthetic incidence: {} entries ({:.1} per pixel), built in {:.0} ms",
        incidence.n_entries(),
        incidence.n_entries() as f64 / incidence.n_pixels() as f64,
        t.elapsed().as_secs_f64() * 1e3
    );
    for kind in [SensorKind::Depth, SensorKind::Presence] {
        for aggregate in [Aggregate::Union, Aggregate::Mean] {
            let timing = time_ms(5, || {
                sensor_cells(&incidence, kind, &complements, aggregate)
            });
            println!("per-sensor pass, {kind:?}, {aggregate:?}: {timing}");
        }
    }
    for n_chunks in [1, 2, 4, 8, 16] {
        let timing = time_ms(5, || {
            sensor_cells_in_chunks(
                &incidence,
                SensorKind::Depth,
                &complements,
                Aggregate::Union,
                n_chunks,
            )
        });
        println!("per-sensor pass, Depth, Union, {n_chunks} chunks: {timing}");
    }
    let cells = sensor_cells(
        &incidence,
        SensorKind::Depth,
        &complements,
        Aggregate::Union,
    )
    .expect("a well-formed incidence");
    let objective = Objective::default();
    for n_sensors in [1, 3] {
        let views = vec![&cells; n_sensors];
        let timing = time_ms(5, || {
            fuse_and_cost(&views, &p_obstacle, &p_robot, &objective, false)
        });
        println!("fusion and cost, {n_sensors} sensor(s): {timing}");
    }
    println!("peak RSS (VmHWM): {:.0} MiB", peak_rss_mib());
}
