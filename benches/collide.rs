//! Benchmark of the on-line collision check (issue 7): with the manipulator
//! maps precomputed, checking 1,000 configurations against three 640 x 480
//! sensors (target: at most 50 ms), and rendering the obstacle maps of one
//! snapshot for three sensors (target: at most 30 ms). Prints the mean, the
//! best and the worst of repeated runs, a worst-case bound (every run of
//! every sensor scanned, which no obstacle map can exceed), and the size of
//! the precomputed maps. Run with `cargo bench --bench collide`.

use cellc::collide::maps::MapSet;
use cellc::collide::render::{obstacle_map, obstacle_map_over};
use cellc::collide::testing::three_sensor_scene;
use cellc::collide::{NEVER, Prepared};
use std::time::Instant;

fn stats(label: &str, samples_s: &[f64], target_ms: Option<f64>) {
    let mean = samples_s.iter().sum::<f64>() / samples_s.len() as f64;
    let best = samples_s.iter().cloned().fold(f64::INFINITY, f64::min);
    let worst = samples_s.iter().cloned().fold(0.0, f64::max);
    let verdict = target_ms.map_or(String::new(), |t| {
        format!(
            " (target {t} ms: {})",
            if worst * 1e3 <= t {
                "met, worst case"
            } else if mean * 1e3 <= t {
                "met on average only"
            } else {
                "MISSED"
            }
        )
    });
    println!(
        "{label}: mean {:.2} ms, best {:.2} ms, worst {:.2} ms over {} runs{verdict}",
        mean * 1e3,
        best * 1e3,
        worst * 1e3,
        samples_s.len()
    );
}

/// CPU seconds used by the whole process so far (user + system, all
/// threads), from /proc/self/stat at 100 ticks per second; 0 elsewhere.
fn cpu_s() -> f64 {
    let Ok(text) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name, which is in parentheses.
    let rest = text.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // utime and stime are fields 14 and 15 of the line, 12 and 13 here.
    (ticks(11) + ticks(12)) / 100.0
}

fn time<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let start = Instant::now();
    let out = f();
    (start.elapsed().as_secs_f64(), out)
}

fn main() {
    let threads = rayon::current_num_threads();
    println!("collide benchmark: 3 sensors of 640 x 480, rayon threads {threads}");
    let (scenario, snapshot) = three_sensor_scene();
    let robot = scenario.robots[0].clone();
    let prepared = Prepared::new(&scenario, &snapshot).unwrap();

    // Rendering the obstacle maps of one snapshot: on line, over the static
    // layers (the walls as each fixed sensor sees them, computed once).
    let mut render_s = Vec::new();
    let cpu_before = cpu_s();
    for _ in 0..30 {
        let (t, maps) = time(|| {
            prepared
                .views
                .iter()
                .zip(&prepared.layers)
                .map(|(v, layer)| obstacle_map_over(v, &prepared.scene, layer))
                .collect::<Vec<_>>()
        });
        assert_eq!(maps, prepared.obstacles);
        render_s.push(t);
    }
    stats(
        "render O maps over the static layers, 3 sensors",
        &render_s,
        Some(30.0),
    );
    println!(
        "  CPU time per render (all threads): {:.1} ms; machine load average now: {}",
        (cpu_s() - cpu_before) / 30.0 * 1e3,
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let single: Vec<f64> = (0..10)
        .map(|_| {
            time(|| {
                one.install(|| {
                    prepared
                        .views
                        .iter()
                        .zip(&prepared.layers)
                        .map(|(v, layer)| obstacle_map_over(v, &prepared.scene, layer))
                        .collect::<Vec<_>>()
                })
            })
            .0
        })
        .collect();
    stats("  the same, one thread", &single, None);
    let full: Vec<f64> = (0..10)
        .map(|_| {
            let (t, maps) = time(|| {
                prepared
                    .views
                    .iter()
                    .map(|v| obstacle_map(v, &prepared.scene))
                    .collect::<Vec<_>>()
            });
            assert_eq!(maps, prepared.obstacles);
            t
        })
        .collect();
    stats(
        "render O maps from scratch (walls included), 3 sensors",
        &full,
        None,
    );
    for (view, o) in prepared.views.iter().zip(&prepared.obstacles) {
        let set = o.codes.iter().filter(|&&c| c != NEVER).count();
        println!(
            "  {}: {set} obstacle pixels, {} omitted",
            view.name,
            o.n_omitted()
        );
    }

    // Precomputing the manipulator maps of a 10 x 10 x 10 grid.
    let mut grid_robot = robot.clone();
    grid_robot.sampling = cellc::ir::Sampling::Grid {
        counts: vec![10, 10, 10],
    };
    let configs = cellc::lower::robot::sample_configurations(&grid_robot);
    let (build_s, set) = time(|| MapSet::build(&prepared.model, &prepared.views, configs.clone()));
    let pixels: usize = set.runs.iter().map(|r| r.len as usize).sum();
    println!(
        "precompute 1,000 configurations: {:.2} s; maps {:.1} MB in memory ({} runs, {} robot pixels, {} delta bytes; {:.1} kB per configuration)",
        build_s,
        set.size_bytes() as f64 / 1e6,
        set.runs.len(),
        pixels,
        set.deltas.len(),
        set.size_bytes() as f64 / 1e3 / set.n_configs() as f64
    );

    // Checking the 1,000 configurations.
    let mut sequential_s = Vec::new();
    let mut parallel_s = Vec::new();
    let mut per_config_s: Vec<f64> = Vec::new();
    let mut verdicts = Vec::new();
    for _ in 0..20 {
        let (t, v) = time(|| {
            (0..set.n_configs())
                .map(|c| {
                    let start = Instant::now();
                    let verdict = set.check(c, &prepared.obstacles, true);
                    per_config_s.push(start.elapsed().as_secs_f64());
                    verdict
                })
                .collect::<Vec<_>>()
        });
        sequential_s.push(t);
        verdicts = v;
        let (t, v) = time(|| set.check_all(&prepared.obstacles, true));
        assert_eq!(v, verdicts);
        parallel_s.push(t);
    }
    let free = verdicts.iter().filter(|v| v.free).count();
    println!(
        "verdicts: {free} free, {} in pseudo collision",
        verdicts.len() - free
    );
    stats(
        "check 1,000 configurations, one thread",
        &sequential_s,
        Some(50.0),
    );
    stats("check 1,000 configurations, rayon", &parallel_s, Some(50.0));
    per_config_s.sort_by(f64::total_cmp);
    let at = |q: f64| per_config_s[((per_config_s.len() - 1) as f64 * q) as usize] * 1e6;
    println!(
        "  one configuration: median {:.1} us, 99th percentile {:.1} us, 99.9th {:.1} us, slowest {:.1} us (the slowest include preemption on the shared cores)",
        at(0.5),
        at(0.99),
        at(0.999),
        at(1.0)
    );

    // The worst-case bound: obstacle maps that hold a code no manipulator
    // pixel reaches on every pixel, scanned without early exit, so every run
    // of every sensor is read.
    let adversarial: Vec<_> = prepared
        .obstacles
        .iter()
        .map(|o| {
            let mut o = o.clone();
            o.codes.iter_mut().for_each(|c| *c = NEVER - 1);
            o.active = cellc::collide::render::PixelBox {
                u0: 0,
                v0: 0,
                u1: o.width_px,
                v1: o.height_px,
            };
            o
        })
        .collect();
    let mut bound_s = Vec::new();
    for _ in 0..20 {
        let (t, v) = time(|| {
            (0..set.n_configs())
                .map(|c| set.check(c, &adversarial, false))
                .collect::<Vec<_>>()
        });
        assert!(v.iter().all(|v| v.free && v.flagged_by.is_empty()));
        bound_s.push(t);
    }
    stats(
        "worst-case bound (every run of every sensor), one thread",
        &bound_s,
        Some(50.0),
    );
}
