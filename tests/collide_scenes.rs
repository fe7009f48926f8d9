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
    &scenario.robots[0]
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
        let behind = p.check_q(&deg([0.0, 0.0, 0.0]), true);
        assert!(!behind.free, "{kind:?}: {behind:?}");
        assert_eq!(behind.flagged_by, vec![0]);
        // Pointing up at the base, away from the human's shadow: free.
        let up = p.check_q(&deg([0.0, -90.0, 0.0]), true);
        assert!(up.free, "{kind:?}: {up:?}");
        // q_now itself is free (its pixels are omitted).
        assert!(p.check_q(&deg(AWAY), true).free);
        // The human is what the sensor sees in the middle of the image.
        assert_eq!(p.obstacles[0].seen[30 * 80 + 40], Seen::Human);
    }
}

/// A depth sensor behind a wall (it sees nothing but the wall) and a depth
/// sensor at the side that sees the human.
fn occluded_scene() -> Prepared {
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
    prepared(&scenario, human, deg([0.0, -90.0, 0.0]))
}

#[test]
fn fusion_clears_what_only_the_occluded_sensor_flags() {
    let p = occluded_scene();
    // The walled sensor sees only the wall.
    assert!(p.obstacles[0].seen.iter().all(|&s| s == Seen::Static));
    // The arm along +x is in the wall's shadow for the walled sensor only.
    let q = deg([0.0, 0.0, 0.0]);
    let every = p.check_q(&q, false);
    assert_eq!(every.flagged_by, vec![0], "{every:?}");
    assert!(every.free);
    let early = p.check_q(&q, true);
    assert_eq!((early.free, early.cleared_by), (true, Some(1)));
    // Reaching into the human at (1.95, 0.8): both sensors flag it.
    let reach = (-0.7f64).atan2(0.45).to_degrees();
    let into_human = p.check_q(&deg([reach, 0.0, 0.0]), true);
    assert!(!into_human.free, "{into_human:?}");
    assert_eq!(into_human.flagged_by, vec![0, 1]);
}

/// A presence sensor behind a wall that covers its whole image (every ray
/// to the operator and to the arm's reach passes through it) and a depth
/// sensor high on the other side that sees the whole cell; the operator
/// stands where the arm at q = 0 reaches, its tool tip 16 cm inside them.
fn walled_presence_scene(with_depth: bool) -> (Scenario, Prepared) {
    let mut scenario = cell_with_arm();
    scenario
        .obstacles
        .push(wall("wall", [3.0, 0.0, 0.0], [3.06, 3.0, 2.5]));
    scenario.sensors.push(sensor(
        "walled",
        SensorKind::Presence,
        80,
        60,
        [4.0, 1.5, 1.2],
        [1.5, 1.5, 0.8],
    ));
    if with_depth {
        scenario.sensors.push(sensor(
            "high",
            SensorKind::Depth,
            120,
            90,
            [1.8, -1.5, 2.0],
            [1.8, 1.5, 0.6],
        ));
    }
    let human = vec![standing_human(2.45, 1.5, 0.15)];
    let p = prepared(&scenario, human, deg([90.0, 0.0, 0.0]));
    (scenario, p)
}

#[test]
fn a_presence_sensor_cannot_clear_what_a_wall_hides_from_it() {
    let (scenario, alone) = walled_presence_scene(false);
    let into_operator = deg([0.0, 0.0, 0.0]);
    // The tool tip is inside the operator.
    let bodies = cellc::lower::robot::bodies_in_world(robot(&scenario), &into_operator);
    assert!(cellc::lower::shape::contains(
        &standing_human(2.45, 1.5, 0.15),
        [2.4, 1.5, 0.8]
    ));
    assert!(
        bodies
            .iter()
            .any(|b| cellc::lower::shape::contains(b, [2.4, 1.5, 0.8]))
    );
    // Alone, the sensor cannot clear any configuration it sees, least of
    // all the one in the operator ...
    for q in [
        into_operator.clone(),
        deg([180.0, 0.0, 0.0]),
        deg([45.0, -60.0, 30.0]),
    ] {
        let verdict = alone.check_q(&q, false);
        assert!(!verdict.free, "{q:?}: {verdict:?}");
        assert_eq!(verdict.flagged_by, vec![0]);
    }
    // ... because it sees nothing but the wall, so it knows nothing of the
    // operator or of the arm behind it: every pixel is pseudo obstacle from
    // the wall on.
    let walled = &alone.obstacles[0];
    assert!(walled.seen.iter().all(|&s| s == Seen::Static));
    assert!(walled.codes.iter().all(|&c| c != cellc::collide::NEVER));
    // With the depth sensor, which sees the arm in the operator, the
    // fusion flags that configuration ...
    let (_, fused) = walled_presence_scene(true);
    let verdict = fused.check_q(&into_operator, false);
    assert!(!verdict.free, "{verdict:?}");
    assert_eq!(verdict.flagged_by, vec![0, 1]);
    // ... and still frees the arm pointing away, which the depth sensor
    // clears.
    let away = fused.check_q(&deg([180.0, 0.0, 0.0]), false);
    assert!(away.free && away.cleared_by == Some(1), "{away:?}");
    assert_eq!(away.flagged_by, vec![0]);
}

/// The shipped table scenario (the robot bolted to a table top thinner
/// than its base link's capsule and padding, two depth cameras above it)
/// with a presence camera added above the table, at a small image size.
fn table_scene(mounted: bool) -> (Scenario, Prepared) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/table-two-operators.cell");
    let mut scenario = cellc::check::check_file(&path)
        .scenario
        .expect("the table scenario checks")
        .with_image_size(160, 120);
    scenario.sensors.push(sensor(
        "top",
        SensorKind::Presence,
        160,
        120,
        [1.2, 0.4, 2.2],
        [1.5, 1.0, 0.76],
    ));
    if !mounted {
        scenario.robots[0].mounted_on.clear();
    }
    let s = scenario.start();
    let mut resolved = snapshot(Vec::new(), deg([-150.0, 60.0, -30.0]));
    resolved.s = s;
    let p = Prepared::new(&scenario, &resolved).unwrap();
    (scenario, p)
}

#[test]
fn a_robot_mounted_on_a_table_is_not_flagged_by_the_table_it_stands_on() {
    let (scenario, mounted) = table_scene(true);
    let robot = robot(&scenario);
    let contacts = cellc::lower::robot::sample_contacts(robot, &scenario.obstacles);
    let configs: Vec<(usize, &Vec<f64>)> =
        contacts.configs.iter().enumerate().step_by(10).collect();
    let (mut free_clear, mut clear) = (0, 0);
    for &(k, q) in &configs {
        if contacts.collisions[k].is_none() {
            clear += 1;
            free_clear += mounted.check_q(q, true).free as usize;
        }
    }
    // Nobody is in the cell: the configurations that stay off the table are
    // free (all but those hidden from every camera).
    eprintln!("{free_clear} of {clear} configurations off the table are free");
    assert!(
        free_clear * 20 >= clear * 19,
        "{free_clear} of {clear} configurations off the table are free"
    );
    // Link 1's capsule reaches through the 4 cm table top: it is fastened.
    assert_eq!(mounted.model.fastened, vec![true, false, false]);
    // The forearm pointing down into the table top is flagged.
    let into_table = deg([10.0, 0.0, -100.0]);
    assert!(contacts_meet_table(&scenario, &into_table));
    let verdict = mounted.check_q(&into_table, false);
    assert!(!verdict.free, "{verdict:?}");
    // Without `mounted on`, link 1 inside the table top is flagged by every
    // sensor in every configuration.
    let (_, unmounted) = table_scene(false);
    for &(_, q) in configs.iter().take(40) {
        let verdict = unmounted.check_q(q, false);
        assert_eq!(verdict.flagged_by, vec![0, 1, 2], "{q:?}");
    }
}

#[test]
fn a_fastened_link_turning_on_its_mounting_plate_is_not_flagged() {
    // The arm stands on a plate, with a flat turret box turning with joint 1
    // that reaches 1 cm into the plate: a body fastened to it. Seen from
    // above, the turret at another q1 covers pixels where the plate is the
    // nearest surface (the robot at q_now does not hide them).
    let mut scenario = cell_with_arm();
    scenario
        .obstacles
        .push(wall("plate", [1.0, 1.0, -0.04], [2.0, 2.0, 0.0]));
    let robot = &mut scenario.robots[0];
    robot.bodies.push(cellc::ir::Body::Attached {
        frame: 1,
        shape: cellc::ir::Shape::Box {
            centre_m: [0.0, 0.0, -0.745],
            half_extent_m: [0.25, 0.08, 0.065],
            rotation: cellc::ir::IDENTITY,
        },
    });
    robot.mounted_on = vec![0];
    for kind in [SensorKind::Depth, SensorKind::Presence] {
        scenario.sensors.push(sensor(
            "above",
            kind,
            120,
            90,
            [1.9, 1.1, 2.4],
            [1.5, 1.5, 0.0],
        ));
    }
    let q_now = deg([0.0, -90.0, 0.0]);
    let p = prepared(&scenario, Vec::new(), q_now.clone());
    assert_eq!(p.model.fastened, vec![true, false, false, true]);
    for q1 in [30.0, 60.0, 90.0, -45.0] {
        let verdict = p.check_q(&deg([q1, -90.0, 0.0]), false);
        assert!(
            verdict.free && verdict.flagged_by.is_empty(),
            "q1 = {q1}: {verdict:?}"
        );
    }
    // A link that is not fastened and reaches into the plate is flagged.
    let down = deg([30.0, 60.0, 0.0]);
    let verdict = p.check_q(&down, false);
    assert_eq!(verdict.flagged_by, vec![0, 1], "{verdict:?}");
}

fn contacts_meet_table(scenario: &Scenario, q: &[f64]) -> bool {
    let bodies = cellc::lower::robot::bodies_in_world(&scenario.robots[0], q);
    bodies[2..].iter().any(|b| {
        scenario
            .obstacles
            .iter()
            .any(|o| cellc::lower::overlap::shapes_meet(b, &o.shape))
    })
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
        let verdict = p.check_q(&q, false);
        assert!(
            verdict.free && verdict.flagged_by.is_empty(),
            "{delta:?}: {verdict:?}"
        );
    }
    // Without the omission (the robot's bodies shown as if they were a
    // human), the same configurations would be flagged by both sensors.
    let robot_as_obstacle = cellc::lower::robot::bodies_in_world(robot(&scenario), &q_now);
    let unaware = prepared(&scenario, robot_as_obstacle, deg([-160.0, 0.0, 0.0]));
    let verdict = unaware.check_q(&q_now, false);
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
    let front = p.check_q(&in_front, false);
    let back = p.check_q(&behind, false);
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
        assert!(empty.check_q(&q, true).free);
    }
    // A hand 20 cm in front of the lens (rho_min is 30 cm) covers the image:
    // the sensor cannot see past it, so every configuration in view is flagged.
    let hand = vec![cellc::ir::Shape::Sphere {
        centre_m: [3.2, 1.5, 0.8],
        radius_m: 0.15,
    }];
    let blind = prepared(&scenario, hand, deg(AWAY));
    assert!(blind.obstacles[0].codes.iter().filter(|&&c| c == 1).count() > 80 * 60 / 2);
    assert!(!blind.check_q(&deg([0.0, 0.0, 0.0]), true).free);
}

/// A floor scanner sees only the sheet of the robot that crosses its
/// plane: an arm swinging behind the human, above the plane, must not be
/// cleared by the scanner's empty view (it abstains in fusion [5]). The
/// camera that sees the arm behind the human decides; and with the
/// scanner alone nothing is cleared.
#[test]
fn a_scanner_never_clears_an_arm_it_cannot_see() {
    let mut scenario = cell_with_arm();
    scenario.sensors.push(sensor(
        "front",
        SensorKind::Depth,
        80,
        60,
        [1.95, 0.0, 0.8],
        [1.95, 1.5, 0.8],
    ));
    let mut scanner = sensor(
        "floor",
        SensorKind::Depth,
        360,
        1,
        [0.3, 0.3, 0.1],
        [1.0, 0.3, 0.1],
    );
    scanner.projection = cellc::ir::Projection::Fan {
        elevations_rad: vec![0.0],
    };
    scanner.fov_h_rad = std::f64::consts::PI;
    scanner.fov_v_rad = 0.01;
    scenario.sensors.push(scanner);
    let human = vec![standing_human(1.95, 0.8, 0.15)];
    let p = prepared(&scenario, human.clone(), deg(AWAY));
    let behind = p.check_q(&deg([0.0, 0.0, 0.0]), false);
    assert!(!behind.free, "{behind:?}");
    assert_eq!(behind.flagged_by, vec![0]);
    assert_eq!(behind.cleared_by, None);
    assert!(!p.obstacles[1].witness && p.obstacles[0].witness);
    // The scanner alone clears nothing, not even a configuration away
    // from the human.
    scenario.sensors.remove(0);
    let alone = prepared(&scenario, human, deg(AWAY));
    assert!(!alone.check_q(&deg([0.0, -90.0, 0.0]), false).free);
}
