//! Benchmark of stages 1 and 2 (parse and check), printing figures: the
//! paper's scenarios, a scenario with many items, and a 10 MB file.
//! Run with `cargo bench --bench frontend`.

use cellc::check::{check_file, check_source};
use std::path::Path;
use std::time::Instant;

/// Median wall time of `runs` calls, in milliseconds.
fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in ["a-depth", "a-presence", "b-two-sensors", "c-three-sensors"] {
        let path = root.join(format!("scenarios/paper/{name}.cell"));
        let ms = median_ms(21, || {
            let checked = check_file(&path);
            assert!(checked.scenario.is_some());
        });
        println!("check scenarios/paper/{name}.cell: {ms:.3} ms (median of 21)");
    }

    // 300 sensors on 600 parameters with 300 constraints between them.
    let mut text = String::from(
        "workcell { extent x 0 m .. 10 m, y 0 m .. 10 m, z 0 m .. 3 m; cell 10 cm }\n",
    );
    text.push_str("wall w { box from (4 m, 4 m, 0 m) to (6 m, 6 m, 1 m) }\n");
    for i in 0..300 {
        text.push_str(&format!(
            "param x{i} in 0 m .. 10 m start {} m\nparam y{i} in 0 m .. 10 m start 5 m\n",
            i as f64 / 30.0
        ));
        text.push_str(&format!("constraint x{i} + y{i} <= 16 m\n"));
        text.push_str(&format!(
            "sensor s{i}: presence {{ image 64 x 48; fov 57 deg x 43 deg; mount point (x{i}, y{i}, 2.9 m); look at (5 m, 5 m, 0 m) }}\n"
        ));
    }
    let ms = median_ms(5, || {
        let checked = check_source("many.cell", &text);
        assert!(
            checked.scenario.is_some(),
            "{:?}",
            checked.diagnostics.first()
        );
    });
    println!(
        "check 300 sensors, 600 parameters, 300 constraints ({} bytes): {ms:.1} ms (median of 5)",
        text.len()
    );

    let big = format!(
        "# {}\n{}",
        "x".repeat(10 << 20),
        std::fs::read_to_string(root.join("scenarios/paper/a-depth.cell")).unwrap()
    );
    let ms = median_ms(5, || {
        let checked = check_source("big.cell", &big);
        assert!(checked.scenario.is_some());
    });
    println!("check a 10 MB comment line + example A: {ms:.1} ms (median of 5)");

    let garbage = "x".repeat(10 << 20);
    let ms = median_ms(5, || {
        let checked = check_source("garbage.cell", &garbage);
        assert!(checked.has_errors());
    });
    println!("check a 10 MB line of garbage: {ms:.1} ms (median of 5)");
}
