//! On-line collision check: small builders of scenes for the tests and the
//! benchmark of `collide` (a scenario with the paper's kind of 3R arm,
//! fixed sensors, human shapes), so they do not depend on the front end.
//! Not used by the compiler itself.

use super::snapshot::Resolved;
use crate::ir::{Scenario, SensorKind, Shape, Vec3};
use crate::lower::testing;

/// The arm of every collide test: base at (1.5, 1.5, 0), shoulder at 0.8 m,
/// links of 0.5 m and 0.4 m, radius 6 cm (joint 1 about z, 2 and 3 about
/// y; at q = 0 the arm points along +x at z = 0.8 m).
pub fn arm() -> crate::ir::Robot {
    testing::arm_3r([1.5, 1.5, 0.0], 0.8, 0.5, 0.4, 0.06, [6, 3, 4])
}

/// A 3.5 x 3 x 2.5 m work cell with 10 cm cells, the arm, no sensors.
pub fn cell_with_arm() -> Scenario {
    let mut scenario = testing::scenario([0.0, 0.0, 0.0], [3.5, 3.0, 2.5], 0.1);
    scenario.robots = vec![arm()];
    scenario
}

/// A fixed sensor looking at `target_m`: depth sensors see 0.3 .. 6 m at
/// 2 cm resolution, presence sensors have no range.
pub fn sensor(
    name: &str,
    kind: SensorKind,
    width_px: u32,
    height_px: u32,
    position_m: Vec3,
    target_m: Vec3,
) -> crate::ir::Sensor {
    let mut sensor = testing::sensor(name, kind, width_px, height_px, position_m, target_m);
    if kind == SensorKind::Depth {
        sensor.range_m = Some((0.3, 6.0));
        sensor.resolution_m = Some(0.02);
    }
    sensor
}

/// A box wall between `min_m` and `max_m` as a static obstacle.
pub fn wall(name: &str, min_m: Vec3, max_m: Vec3) -> crate::ir::Obstacle {
    crate::ir::Obstacle {
        name: name.into(),
        shape: Shape::Box {
            centre_m: std::array::from_fn(|a| 0.5 * (min_m[a] + max_m[a])),
            half_extent_m: std::array::from_fn(|a| 0.5 * (max_m[a] - min_m[a])),
            rotation: crate::ir::IDENTITY,
        },
        span: None,
    }
}

/// A standing human: a vertical capsule of radius `radius_m` at `(x, y)`
/// from the floor to 1.7 m.
pub fn standing_human(x_m: f64, y_m: f64, radius_m: f64) -> Shape {
    Shape::Capsule {
        a_m: [x_m, y_m, radius_m],
        b_m: [x_m, y_m, 1.7],
        radius_m,
    }
}

/// A resolved snapshot (no placement parameters).
pub fn snapshot(human: Vec<Shape>, q_now: Vec<f64>) -> Resolved {
    Resolved {
        s: Vec::new(),
        robot: 0,
        q_now,
        human,
        warnings: Vec::new(),
    }
}

/// Degrees to radians, for readable configurations.
pub fn deg(values: [f64; 3]) -> Vec<f64> {
    values.iter().map(|d| d.to_radians()).collect()
}

/// Three 640 x 480 sensors around the arm (two depth, one presence) and a
/// human beside it: the benchmark's scene.
pub fn three_sensor_scene() -> (Scenario, Resolved) {
    let mut scenario = cell_with_arm();
    let target = [1.5, 1.5, 0.9];
    scenario.sensors.push(sensor(
        "depth_south",
        SensorKind::Depth,
        640,
        480,
        [1.5, -0.4, 1.6],
        target,
    ));
    scenario.sensors.push(sensor(
        "depth_east",
        SensorKind::Depth,
        640,
        480,
        [3.6, 1.5, 1.8],
        target,
    ));
    scenario.sensors.push(sensor(
        "presence_north",
        SensorKind::Presence,
        640,
        480,
        [1.2, 3.4, 2.0],
        target,
    ));
    scenario
        .obstacles
        .push(wall("wall", [0.2, 0.2, 0.0], [0.26, 2.8, 2.0]));
    let human = vec![
        standing_human(2.1, 1.2, 0.16),
        Shape::Sphere {
            centre_m: [2.1, 1.2, 1.75],
            radius_m: 0.12,
        },
        Shape::Capsule {
            a_m: [2.1, 1.2, 1.35],
            b_m: [1.85, 1.45, 1.1],
            radius_m: 0.05,
        },
    ];
    (scenario, snapshot(human, deg([150.0, -20.0, 30.0])))
}
