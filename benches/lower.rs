//! Benchmark of stage 3 (lower): one 640 x 480 depth sensor over the paper's
//! 836,381-cell grid (example A at s = 0) and the robot prior of a 3R arm
//! sampled on a 24 x 10 x 18 grid. Prints times, sizes and peak memory.
//! Run with `cargo bench --bench lower`.
//!
//! Three timings of the same lowering: the walk as the evaluation's fused
//! pass runs it (every entry made, handed over and dropped: the hot path
//! never stores the incidence), `lower_into` into the allocations of a
//! previous result (the stored incidence, as a search over stored poses
//! would make it), and `lower_sensor` into fresh memory, which adds the
//! first touch of 300 MB; that cost is printed on its own too, measured on
//! a plain buffer of the same size.
//!
//! Like the `cellc` binary, the benchmark first calls
//! `cellc::keep_freed_memory` (freed blocks kept for reuse);
//! `CELLC_BENCH_SYSTEM_MALLOC=1` leaves the allocator as it is.

use cellc::lower::incidence::PixelLowering;
use cellc::lower::{Grid, lower_sensor, priors, sensor_pose, testing};
use rayon::prelude::*;
use std::time::Instant;

/// Peak resident memory of this process (VmHWM), in MiB.
fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| {
            rest.trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<f64>()
                .ok()
        })
        .map_or(f64::NAN, |kib| kib / 1024.0)
}

/// CPU time of this process so far (user + system, all threads), in ms:
/// less disturbed than wall time when other work shares the cores.
fn cpu_ms() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name; utime and stime are the
    // 12th and 13th of them, in clock ticks (100 per second on Linux).
    let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (ticks(11) + ticks(12)) * 10.0
}

fn median(mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    if std::env::var_os("CELLC_BENCH_SYSTEM_MALLOC").is_none() {
        cellc::keep_freed_memory();
    }
    let scenario = testing::paper_example_a();
    let grid = Grid::from_workcell(&scenario.workcell);
    // CELLC_BENCH_SCALE=4 lowers a 160 x 120 image (for callgrind);
    // CELLC_BENCH_RUNS sets the number of timed runs (default 7).
    let scale: u32 = std::env::var("CELLC_BENCH_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&s| s > 0)
        .unwrap_or(1);
    let runs: usize = std::env::var("CELLC_BENCH_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&r| r > 0)
        .unwrap_or(7);
    let mut sensor = scenario.sensors[0].clone();
    sensor.width_px /= scale;
    sensor.height_px /= scale;
    let sensor = &sensor;
    let mut pose = sensor_pose(&scenario, 0, &[0.0]).expect("the example pose is valid");
    // The same field of view with fewer pixels.
    if let cellc::lower::PixelRays::Pinhole { k } = &mut pose.projection {
        for row in &mut k[..2] {
            for value in row.iter_mut() {
                *value /= scale as f64;
            }
        }
    }
    println!("machine: {} rayon threads", rayon::current_num_threads());
    println!("grid: {:?} = {} cells", grid.dims, grid.n_cells());

    let mut times = Vec::new();
    let mut incidence = None;
    let cpu_start = cpu_ms();
    for _ in 0..runs {
        // The previous result is freed first, so that the peak memory is
        // that of one lowering.
        drop(incidence.take());
        let start = Instant::now();
        let result = lower_sensor(&grid, sensor, &pose);
        times.push(start.elapsed().as_secs_f64() * 1e3);
        incidence = Some(result);
    }
    let cpu_per_run = (cpu_ms() - cpu_start) / runs as f64;
    let incidence = incidence.expect("at least one run");
    let rays = sensor.width_px as u64 * sensor.height_px as u64 * (sensor.subrays as u64).pow(2);
    println!(
        "lower_sensor 640x480: median {:.1} ms (min {:.1}, max {:.1}) over {} runs",
        median(times.clone()),
        times.iter().cloned().fold(f64::INFINITY, f64::min),
        times.iter().cloned().fold(0.0, f64::max),
        times.len()
    );
    println!("  CPU time per run (all threads): {cpu_per_run:.0} ms");
    println!(
        "  rays {rays}, entries (non-zeros of A) {}, rows (slices) {}, cells seen {}",
        incidence.n_entries(),
        incidence.n_rows(),
        incidence.seen().iter().filter(|&&s| s).count()
    );
    println!("  peak RSS after lowering: {:.0} MiB", peak_rss_mib());

    // The same lowering into the previous result's allocations (what an
    // optimiser does from one pose to the next).
    let range = cellc::lower::incidence::RangeAndSlices::of(sensor, &grid);
    let mut reused = incidence;
    let mut times = Vec::new();
    for _ in 0..runs {
        let start = Instant::now();
        cellc::lower::incidence::lower_into(
            &grid,
            sensor.width_px,
            sensor.height_px,
            &range,
            &pose,
            &mut reused,
        );
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "lower_into (allocations reused): median {:.1} ms over {} runs",
        median(times.clone()),
        times.len()
    );
    let entries = reused.n_entries();
    drop(reused);

    // The hot path's lowering: every pixel walked, its entries made and
    // handed over (counted here), nothing stored.
    let lowering = PixelLowering::new(&grid, sensor.width_px, sensor.height_px, &range, &pose);
    let (width, height) = (sensor.width_px as usize, sensor.height_px as usize);
    let mut times = Vec::new();
    let mut walked = 0;
    for _ in 0..runs {
        let start = Instant::now();
        walked = (0..height)
            .into_par_iter()
            .map_init(
                || lowering.buffers(),
                |buffers, v| {
                    let mut count = 0;
                    lowering.for_each_in(v * width..(v + 1) * width, buffers, |pixel| {
                        count += pixel.cells.len()
                    });
                    count
                },
            )
            .sum::<usize>();
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    assert_eq!(walked, entries, "the walk makes the stored entries");
    println!(
        "walk as the fused pass runs it ({} pixels per packet): median {:.1} ms over {} runs",
        lowering.group(),
        median(times),
        runs
    );

    // What a new allocation costs by itself: a buffer as large as a fresh
    // incidence's two arrays, written in parallel (first touch of fresh
    // pages with the system allocator; reused pages with
    // `keep_freed_memory`).
    let mut times = Vec::new();
    for _ in 0..runs {
        let start = Instant::now();
        let mut buffer = vec![0u32; 0];
        buffer.reserve_exact(2 * entries);
        buffer
            .spare_capacity_mut()
            .par_chunks_mut(1 << 16)
            .for_each(|chunk| {
                for value in chunk {
                    value.write(1);
                }
            });
        times.push(start.elapsed().as_secs_f64() * 1e3);
        drop(std::hint::black_box(buffer));
    }
    println!(
        "writing {:.0} MB into a new allocation: median {:.1} ms over {} runs",
        (8 * entries) as f64 / 1e6,
        median(times),
        runs
    );

    if std::env::var("CELLC_BENCH_SKIP_PRIORS").is_ok() {
        return;
    }
    let robot = scenario.robots.first().expect("the example has a robot");
    let samples = cellc::lower::robot::sample_configurations(robot).len();
    let mut times = Vec::new();
    let mut p_robot_sum = 0.0;
    for _ in 0..3 {
        let start = Instant::now();
        let priors = priors(&scenario, &grid, false);
        times.push(start.elapsed().as_secs_f64() * 1e3);
        p_robot_sum = priors.p_robot.iter().sum::<f64>();
    }
    println!(
        "priors (P_O + P_R, {samples} configurations): median {:.0} ms over {} runs; sum of P_R {:.1} cells",
        median(times),
        3,
        p_robot_sum
    );
    println!("peak RSS: {:.0} MiB", peak_rss_mib());
}
