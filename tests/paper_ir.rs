//! Stage 2 integration: the paper's scenarios check clean and produce the IR
//! the back end expects (N, DH lowering, mounts, parameters).

use cellc::check::check_file;
use cellc::ir::{Axis, Distribution, Elementary, Mount, Orientation, SensorKind};
use std::path::Path;

fn load(name: &str) -> cellc::ir::Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    let checked = check_file(&path);
    // The reconstruction's wall stands within the arm's reach: the sampled
    // configurations that run into it are left out of P_R, with a warning.
    assert!(
        checked
            .diagnostics
            .iter()
            .all(|d| d.code == "cell::check::samples_in_obstacle" && !d.is_error()),
        "{name}: {:#?}",
        checked.diagnostics
    );
    checked.scenario.expect("a clean file yields a scenario")
}

#[test]
fn every_paper_scenario_has_the_papers_cell_count() {
    for name in [
        "paper/a-depth.cell",
        "paper/a-presence.cell",
        "paper/b-two-sensors.cell",
        "paper/c-three-sensors.cell",
    ] {
        let s = load(name);
        assert_eq!(s.workcell.n_cells(), 836_381, "{name}");
        assert_eq!(s.workcell.dims(), [91, 91, 101], "{name}");
    }
}

#[test]
fn example_a_lowers_dh_and_circle() {
    let s = load("paper/a-depth.cell");
    assert!((s.workcell.cell_m - 0.03).abs() < 1e-15);
    let robot = &s.robots[0];
    assert_eq!(robot.joints.len(), 3);
    // Row 1: Rz(q1) Tz(60 cm) Rx(90 deg); zero terms dropped.
    assert_eq!(robot.frames[0].len(), 3);
    assert_eq!(
        robot.frames[0][0],
        Elementary::Joint {
            joint: 0,
            axis: Axis::Z,
            offset: 0.0
        }
    );
    assert!(
        matches!(robot.frames[0][1], Elementary::Translate { axis: Axis::Z, m } if (m - 0.6).abs() < 1e-12)
    );
    assert!(
        matches!(robot.frames[0][2], Elementary::Rotate { axis: Axis::X, rad } if (rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12)
    );
    // Row 2: Rz(q2) Tx(50 cm).
    assert!(
        matches!(robot.frames[1][1], Elementary::Translate { axis: Axis::X, m } if (m - 0.5).abs() < 1e-12)
    );
    assert_eq!(robot.bodies.len(), 3);
    assert!(
        matches!(robot.sampling, cellc::ir::Sampling::Grid { ref counts } if counts == &vec![24, 10, 18])
    );
    assert!(matches!(
        s.occupancy[0].distribution,
        Distribution::Linear {
            axes: [true, true, false],
            ..
        }
    ));
    assert_eq!(s.occupancy[0].peak, 0.0152);
    assert_eq!(s.occupancy[0].thickness_m, 0.3);
    assert_eq!(s.objective.model, cellc::ir::Model::Consistent);
    let literal = load("paper/literal/a-depth.cell");
    assert_eq!(literal.objective.model, cellc::ir::Model::Paper);
    assert_eq!(literal.occupancy[0].peak, 0.002);
    // Without `thickness`, the robot's is the mean of its links' diameters
    // (16, 14 and 12 cm) and the operator's the default 30 cm.
    let arm = &literal.robots[0];
    assert!((arm.thickness_m - 0.14).abs() < 1e-12 && arm.thickness_span.is_none());
    assert!(literal.occupancy[0].thickness_span.is_none());
    assert_eq!(literal.occupancy[0].thickness_m, 0.3);
    let sensor = &s.sensors[0];
    assert_eq!(sensor.kind, SensorKind::Depth);
    assert_eq!((sensor.width_px, sensor.height_px), (640, 480));
    assert_eq!(sensor.range_m, Some((0.4, 4.5)));
    assert!((sensor.slice_m - 0.02).abs() < 1e-15);
    let Mount::Circle {
        radius_m,
        normal,
        start_dir,
        from_rad,
        to_rad,
        at,
        ..
    } = &sensor.mount
    else {
        panic!("circle")
    };
    assert!((radius_m - 1.7).abs() < 1e-12);
    assert_eq!((*normal, *start_dir), ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]));
    assert_eq!((*from_rad, *to_rad), (0.0, 2.0 * std::f64::consts::PI));
    assert_eq!(at.terms, vec![(0, 1.0)]);
    assert!(matches!(
        sensor.orientation,
        Orientation::LookAt {
            up: [0.0, 0.0, 1.0],
            ..
        }
    ));
    assert_eq!(s.objective.k, 14.0);
    assert!(s.objective.scale_by_n);
}

#[test]
fn example_c_has_six_wall_parameters() {
    let s = load("paper/c-three-sensors.cell");
    let names: Vec<&str> = s.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["x1", "y1", "y2", "z2", "x3", "z3"]);
    let start: Vec<f64> = s.start().iter().map(|v| (v * 100.0).round()).collect();
    assert_eq!(start, [15.0, 35.0, 35.0, 30.0, 15.0, 30.0]);
    assert!(s.params.iter().all(|p| p.display_unit == "cm"));
    let Mount::Point { coords } = &s.sensors[1].mount else {
        panic!("point")
    };
    assert!((coords[0].constant + 1.5).abs() < 1e-12 && coords[0].terms.is_empty());
    assert_eq!(coords[1].terms, vec![(2, 1.0)]);
    assert_eq!(s.sensors[0].kind, SensorKind::Presence);
    // A presence sensor without a declared slice takes 2 cm under the
    // consistent model, the cell side under the paper's.
    assert!((s.sensors[0].slice_m - 0.02).abs() < 1e-15);
    assert!(!s.sensors[0].slice_declared);
    let literal = load("paper/literal/c-three-sensors.cell");
    assert!((literal.sensors[0].slice_m - 0.03).abs() < 1e-15);
}
