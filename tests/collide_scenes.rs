//! Tests of the collide stage on hand-made snapshots with known answers: a
//! human between the robot and a sensor, a human hidden from one sensor by
//! a wall but seen by another (fusion clears what only the occluded sensor
//! flags), a robot that sees itself (no self collision at q_now), and a
//! depth sensor for which the arm passes in front of the human (free) and
//! behind it (pseudo collision).

use cellc::collide::render::{Seen, manipulator_map};
use cellc::collide::testing::{cell_with_arm, deg, sensor, snapshot, standing_human, wall};
use cellc::collide::{Prepared, SensorView};
use cellc::ir::{Scenario, SensorKind};

fn prepared(scenario: &Scenario, human: Vec<cellc::ir::Shape>, q_now: Vec<f64>) -> Prepared {
    Prepared::new(scenario, &snapshot(human, q_now)).unwrap()
}

fn robot(scenario: &Scenario) -> &cellc::ir::Robot {
    scenario.robot.as_ref().unwrap()
}

/// The arm points along +x at q = 0; at q1 = 180 deg it points away, along -x.
const AWAY: [f64; 3] = [180.0, 0.0, 0.0];

#[test]
fn a_human_between_the_robot_and_a_sensor_shadows_the_arm_behind_it() {
    for kind in [SensorKind::Presence, SensorKind::Depth] {
        let mut scenario = cell_with_arm();
        scenario.sensors.push(sensor(
            "front",
            kind,
            80,
            60,
            [1.95, 0.0, 0.8],
            [1.95, 1.5, 0.8],
        ));
        let human = vec![standing_human(1.95, 0.8, 0.15)];
        let p = prepared(&scenario, human, deg(AWAY));
        // The arm along +x at y = 1.5 passes behind the human: pseudo collision.
        let behind = p.check_q(robot(&scenario), &deg([0.0, 0.0, 0.0]), true);
        assert!(!behind.free, "{kind:?}: {behind:?}");
        assert_eq!(behind.flagged_by, vec![0]);
        // Pointing up at the base, away from the human's shadow: free.
        let up = p.check_q(robot(&scenario), &deg([0.0, -90.0, 0.0]), true);
        assert!(up.free, "{kind:?}: {up:?}");
        // q_now itself is free (its pixels are omitted).
        assert!(p.check_q(robot(&scenario), &deg(AWAY), true).free);
        // The human is what the sensor sees in the middle of the image.
        assert_eq!(p.obstacles[0].seen[30 * 80 + 40], Seen::Human);
    }
}

/// A depth sensor behind a wall (it sees nothing but the wall) and a depth
/// sensor at the side that sees the human.
fn occluded_scene() -> (Scenario, Prepared) {
    let mut scenario = cell_with_arm();
    scenario
        .obstacles
        .push(wall("wall", [1.45, 0.42, 0.0], [2.45, 0.48, 2.0]));
    scenario.sensors.push(sensor(
        "walled",
        SensorKind::Depth,
        80,
        60,
        [1.95, 0.0, 0.8],
        [1.95, 1.5, 0.8],
    ));
    scenario.sensors.push(sensor(
        "side",
        SensorKind::Depth,
        80,
        60,
        [3.4, 1.5, 0.8],
        [1.5, 1.5, 0.8],
    ));
    let human = vec![standing_human(1.95, 0.8, 0.15)];
    let p = prepared(&scenario, human, deg([0.0, -90.0, 0.0]));
    (scenario, p)
}

#[test]
fn fusion_clears_what_only_the_occluded_sensor_flags() {
    let (scenario, p) = occluded_scene();
    // The walled sensor sees only the wall.
    assert!(p.obstacles[0].seen.iter().all(|&s| s == Seen::Static));
    // The arm along +x is in the wall's shadow for the walled sensor only.
    let q = deg([0.0, 0.0, 0.0]);
    let every = p.check_q(robot(&scenario), &q, false);
    assert_eq!(every.flagged_by, vec![0], "{every:?}");
    assert!(every.free);
    let early = p.check_q(robot(&scenario), &q, true);
    assert_eq!((early.free, early.cleared_by), (true, Some(1)));
    // Reaching into the human at (1.95, 0.8): both sensors flag it.
    let reach = (-0.7f64).atan2(0.45).to_degrees();
    let into_human = p.check_q(robot(&scenario), &deg([reach, 0.0, 0.0]), true);
    assert!(!into_human.free, "{into_human:?}");
    assert_eq!(into_human.flagged_by, vec![0, 1]);
}

#[test]
fn a_robot_does_not_collide_with_its_own_image() {
    let mut scenario = cell_with_arm();
    scenario.sensors.push(sensor(
        "side",
        SensorKind::Depth,
        80,
        60,
        [3.4, 1.5, 0.8],
        [1.5, 1.5, 0.8],
    ));
    scenario.sensors.push(sensor(
        "top",
        SensorKind::Presence,
        80,
        60,
        [1.5, 1.0, 2.8],
        [1.5, 1.5, 0.8],
    ));
    let q_now = deg([20.0, -30.0, 45.0]);
    let p = prepared(&scenario, Vec::new(), q_now.clone());
    for (view, obstacle) in p.views.iter().zip(&p.obstacles) {
        assert!(
            obstacle.n_omitted() > 20,
            "{}: the robot must be seen",
            view.name
        );
    }
    for delta in [
        [0.0f64, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, -2.0, 2.0],
        [-3.0, 3.0, -3.0],
    ] {
        let q: Vec<f64> = q_now
            .iter()
            .zip(delta)
            .map(|(q, d)| q + d.to_radians())
            .collect();
        let verdict = p.check_q(robot(&scenario), &q, false);
        assert!(
            verdict.free && verdict.flagged_by.is_empty(),
            "{delta:?}: {verdict:?}"
        );
    }
    // Without the omission (the robot's bodies shown as if they were a
    // human), the same configurations would be flagged by both sensors.
    let robot_as_obstacle = cellc::lower::robot::bodies_in_world(robot(&scenario), &q_now);
    let unaware = prepared(&scenario, robot_as_obstacle, deg([-160.0, 0.0, 0.0]));
    let verdict = unaware.check_q(robot(&scenario), &q_now, false);
    assert_eq!(verdict.flagged_by, vec![0, 1], "{verdict:?}");
}

#[test]
fn a_depth_sensor_passes_the_arm_in_front_of_the_human_but_not_behind() {
    let mut scenario = cell_with_arm();
    scenario.sensors.push(sensor(
        "depth",
        SensorKind::Depth,
        120,
        90,
        [1.5, -0.5, 0.8],
        [1.5, 1.5, 0.8],
    ));
    scenario.sensors.push(sensor(
        "presence",
        SensorKind::Presence,
        120,
        90,
        [1.5, -0.5, 0.8],
        [1.5, 1.5, 0.8],
    ));
    let human = vec![standing_human(2.0, 1.9, 0.12)];
    let p = prepared(&scenario, human, deg(AWAY));
    let in_front = deg([0.0, 0.0, 0.0]);
    let behind = deg([60.0, 0.0, 0.0]);
    // Both configurations overlap the human in the image ...
    let view: &SensorView = &p.views[0];
    for q in [&in_front, &behind] {
        let shapes = cellc::lower::robot::bodies_in_world(robot(&scenario), q);
        let m = manipulator_map(view, &shapes);
        let overlap =
            (0..m.depth_m.len()).any(|i| m.hit(i) && p.obstacles[0].seen[i] == Seen::Human);
        assert!(overlap, "the test scene must put the arm over the human");
    }
    // ... the depth sensor clears the arm in front and flags it behind,
    let front = p.check_q(robot(&scenario), &in_front, false);
    let back = p.check_q(robot(&scenario), &behind, false);
    assert!(!front.flagged_by.contains(&0), "{front:?}");
    assert!(back.flagged_by.contains(&0), "{back:?}");
    // ... the co-located presence sensor cannot tell them apart,
    assert!(front.flagged_by.contains(&1) && back.flagged_by.contains(&1));
    // ... so the fusion frees the first and not the second.
    assert!(front.free && !back.free);
}

#[test]
fn a_surface_nearer_than_rho_min_blinds_a_depth_sensor_and_an_empty_ray_never_flags() {
    let mut scenario = cell_with_arm();
    scenario.sensors.push(sensor(
        "side",
        SensorKind::Depth,
        80,
        60,
        [3.4, 1.5, 0.8],
        [1.5, 1.5, 0.8],
    ));
    // Nothing but the robot in view: no configuration is flagged.
    let empty = prepared(&scenario, Vec::new(), deg(AWAY));
    for q in [deg([0.0, 0.0, 0.0]), deg([30.0, -45.0, 60.0])] {
        assert!(empty.check_q(robot(&scenario), &q, true).free);
    }
    // A hand 20 cm in front of the lens (rho_min is 30 cm) covers the image:
    // the sensor cannot see past it, so every configuration in view is flagged.
    let hand = vec![cellc::ir::Shape::Sphere {
        centre_m: [3.2, 1.5, 0.8],
        radius_m: 0.15,
    }];
    let blind = prepared(&scenario, hand, deg(AWAY));
    assert!(blind.obstacles[0].codes.iter().filter(|&&c| c == 1).count() > 80 * 60 / 2);
    assert!(
        !blind
            .check_q(robot(&scenario), &deg([0.0, 0.0, 0.0]), true)
            .free
    );
}
