//! Tests of the sweep stage: axis parsing, the grid order, agreement with a
//! direct loop over `Evaluator::evaluate`, and identical bits for one and
//! two threads.

use super::*;
use crate::ir::Scenario;

/// Example B at a very coarse resolution: two parameters, two sensors.
fn tiny_b() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper/b-two-sensors.cell"
    );
    let checked = crate::check::check_file(std::path::Path::new(path));
    checked
        .scenario
        .expect("example B checks")
        .with_cell_size(0.18)
        .with_image_size(24, 18)
}

#[test]
fn axis_values_are_even_and_end_on_the_bound() {
    let axis = Axis {
        param_index: 0,
        name: "s".into(),
        lower_si: 0.1,
        upper_si: 0.7,
        steps: 7,
        display_unit: String::new(),
    };
    let values = axis.values();
    assert_eq!(values.len(), 7);
    assert_eq!(values[0], 0.1);
    assert_eq!(values[6], 0.7);
    for (i, v) in values.iter().enumerate() {
        assert!((v - (0.1 + 0.1 * i as f64)).abs() < 1e-12, "{i}: {v}");
    }
    let single = Axis { steps: 1, ..axis };
    assert_eq!(single.values(), vec![0.1]);
}

#[test]
fn axis_specs_parse_with_units_and_defaults() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper/c-three-sensors.cell"
    );
    let c = crate::check::check_file(std::path::Path::new(path))
        .scenario
        .expect("example C checks");
    let x1 = parse_axis(&c, "x1").unwrap();
    assert_eq!((x1.param_index, x1.steps), (0, DEFAULT_STEPS));
    assert!((x1.lower_si + 0.85).abs() < 1e-12 && (x1.upper_si - 1.15).abs() < 1e-12);
    let z3 = parse_axis(&c, "z3=-70cm:10cm:5").unwrap();
    assert_eq!((z3.param_index, z3.steps), (5, 5));
    assert!((z3.lower_si + 0.7).abs() < 1e-12 && (z3.upper_si - 0.1).abs() < 1e-12);
    assert_eq!(z3.label(), "z3 [cm]");
    for bad in [
        "nope",
        "x1=1:2:3:4",
        "x1=0cm:10cm:0",
        "x1=10cm:0cm",
        "x1=a:b",
        "x1=0:1",
    ] {
        assert!(parse_axis(&c, bad).is_err(), "{bad} should be refused");
    }
}

#[test]
fn sweep_matches_a_direct_loop_in_row_major_order() {
    let scenario = tiny_b();
    let evaluator = Evaluator::new(&scenario, false).unwrap();
    let axes = vec![
        parse_axis(&scenario, "s_d=0:1:4").unwrap(),
        parse_axis(&scenario, "s_p=0.2:0.8:3").unwrap(),
    ];
    let base = scenario.start();
    let sweep = run(&evaluator, &base, &axes).unwrap();
    assert_eq!(sweep.points.len(), 12);
    let mut k = 0;
    for i in 0..4 {
        for j in 0..3 {
            let p = &sweep.points[k];
            assert_eq!(p.index, vec![i, j]);
            let s = vec![axes[0].value(i), axes[1].value(j)];
            assert_eq!(p.s, s);
            let direct = Evaluator::new(&scenario, false)
                .unwrap()
                .evaluate(&s)
                .unwrap();
            assert_eq!(p.j().to_bits(), direct.j.to_bits(), "point {i},{j}");
            k += 1;
        }
    }
    let best = sweep.best().unwrap();
    assert!(sweep.j_values().iter().all(|&j| j >= best.j()));
}

#[test]
fn sweep_bits_do_not_depend_on_the_thread_count() {
    let scenario = tiny_b();
    let axes = vec![
        parse_axis(&scenario, "s_d=0:1:3").unwrap(),
        parse_axis(&scenario, "s_p=0:1:3").unwrap(),
    ];
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let evaluator = Evaluator::new(&scenario, false).unwrap();
            run(&evaluator, &scenario.start(), &axes).unwrap()
        })
    };
    let one: Vec<u64> = run_with(1).j_values().iter().map(|j| j.to_bits()).collect();
    let two: Vec<u64> = run_with(2).j_values().iter().map(|j| j.to_bits()).collect();
    assert_eq!(one, two);
}

#[test]
fn bad_sweeps_are_refused_not_panicked() {
    let scenario = tiny_b();
    let evaluator = Evaluator::new(&scenario, false).unwrap();
    let a = parse_axis(&scenario, "s_d=0:1:2").unwrap();
    assert!(run(&evaluator, &scenario.start(), &[]).is_err());
    assert!(run(&evaluator, &scenario.start(), &[a.clone(), a.clone()]).is_err());
    assert!(run(&evaluator, &[0.0], std::slice::from_ref(&a)).is_err());
    // Points outside the bounds are reported per point, not as a failure.
    let outside = Axis {
        lower_si: -0.5,
        upper_si: 0.5,
        steps: 3,
        ..a
    };
    let sweep = run(&evaluator, &scenario.start(), &[outside]).unwrap();
    assert!(sweep.points[0].outcome.is_err());
    assert!(sweep.points[0].j().is_nan());
    assert!(sweep.points[1].outcome.is_ok() && sweep.points[2].outcome.is_ok());
    let csv = to_csv(&[("b".into(), &sweep)]);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "scenario,model,s_d,J,so,uo,penalty,error");
    assert_eq!(lines.len(), 4);
    assert!(
        lines[1].starts_with("b,consistent,-0.5,,,,,"),
        "{}",
        lines[1]
    );
}
