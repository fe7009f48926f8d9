//! Robots from URDF files, meshes and tasks (docs/language.md, "Robots from
//! URDF files"; docs/model.md, "Meshes").

use cellc::check::check_source;
use cellc::ir::{Scenario, Shape};
use cellc::lower::Grid;
use cellc::lower::robot::{forward_kinematics, robot_prior, robot_prior_volume};
use std::path::Path;

fn scenario(label: &str, text: &str) -> Scenario {
    check_source(label, text)
        .into_scenario()
        .unwrap_or_else(|errors| panic!("{errors:#?}"))
}

/// Asserts that checking `text` gives a diagnostic of `code` whose message
/// contains `fragment` (any message for an empty one).
fn expect_code(label: &str, text: &str, code: &str, fragment: &str) {
    let found: Vec<(String, String)> = check_source(label, text)
        .diagnostics
        .iter()
        .map(|d| (d.code.to_string(), d.message.clone()))
        .collect();
    assert!(
        found.iter().any(|(c, m)| c == code && m.contains(fragment)),
        "expected {code} ({fragment}): {found:?}"
    );
}

const WORKCELL: &str =
    "workcell { extent x 0 cm .. 270 cm, y 0 cm .. 270 cm, z 0 cm .. 300 cm\n cell 6 cm }\n";

const DH_ARM: &str = r#"
robot elbow_arm {
    base at (135 cm, 135 cm, 0 cm)
    dh standard {
        q1:    0 cm     90 deg    60 cm    0 deg
        q2:    50 cm    0 deg     0 cm     0 deg
        q3:    45 cm    0 deg     0 cm     0 deg
    }
    links {
        1: capsule radius 8 cm
        2: capsule radius 7 cm
        3: capsule radius 6 cm
    }
    joints {
        q1 in -180 deg .. 180 deg
        q2 in 0 deg .. 90 deg
        q3 in -135 deg .. 135 deg
    }
    sample grid 12 x 5 x 9
    thickness 14 cm
}
"#;

const URDF_ARM: &str = r#"
robot elbow_arm from urdf "robots/elbow-arm.urdf" {
    base at (135 cm, 135 cm, 0 cm)
    sample grid 12 x 5 x 9
    thickness 14 cm
}
"#;

/// The paper's elbow arm as a URDF gives the same frames and the same P_R,
/// under both models, as its DH table.
#[test]
fn a_urdf_of_the_dh_arm_gives_the_same_robot_prior() {
    let dh = scenario("scenarios/dh.cell", &format!("{WORKCELL}{DH_ARM}"));
    let urdf = scenario("scenarios/urdf.cell", &format!("{WORKCELL}{URDF_ARM}"));
    let (dh_robot, urdf_robot) = (&dh.robots[0], &urdf.robots[0]);
    assert_eq!(urdf_robot.joints.len(), 3);
    assert_eq!(
        urdf_robot.frames.len(),
        4,
        "three joints and the fixed tool"
    );
    for q in [[0.3, 0.4, -1.2], [-2.5, 1.5, 2.0], [0.0, 0.0, 0.0]] {
        let a = forward_kinematics(dh_robot, &q);
        let b = forward_kinematics(urdf_robot, &q);
        // DH frames 1..3 sit where the URDF's next joint origins are; the
        // tool frame (URDF 4) is DH frame 3.
        let tip_dh = a[3].translation.vector;
        let tip_urdf = b[4].translation.vector;
        assert!(
            (tip_dh - tip_urdf).norm() < 1e-12,
            "{q:?}: {tip_dh} vs {tip_urdf}"
        );
    }
    let grid = Grid::from_workcell(&dh.workcell);
    let centre_dh = robot_prior(dh_robot, &[], &grid, &|| {});
    let centre_urdf = robot_prior(urdf_robot, &[], &grid, &|| {});
    let volume_dh = robot_prior_volume(dh_robot, &[], &grid, 0.01, &|| {});
    let volume_urdf = robot_prior_volume(urdf_robot, &[], &grid, 0.01, &|| {});
    let max_diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    assert!(centre_dh.iter().any(|&p| p > 0.0));
    assert!(max_diff(&centre_dh, &centre_urdf) <= 1e-12);
    assert!(max_diff(&volume_dh.p_robot, &volume_urdf.p_robot) <= 1e-12);
    assert!(max_diff(&volume_dh.weight, &volume_urdf.weight) <= 1e-12);
}

#[test]
fn joints_narrow_and_hold_within_the_files_limits() {
    let text = format!(
        "{WORKCELL}robot arm from urdf \"robots/elbow-arm.urdf\" {{\n joints {{ q1 in -90 deg .. 90 deg\n q3 at 0 deg }}\n sample halton 50\n}}\n"
    );
    let s = scenario("scenarios/narrow.cell", &text);
    let joints = &s.robots[0].joints;
    assert!((joints[0].range.1 - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert_eq!(joints[2].range, (0.0, 0.0));
    let wide = format!(
        "{WORKCELL}robot arm from urdf \"robots/elbow-arm.urdf\" {{\n joints {{ q2 in 0 deg .. 120 deg }}\n sample halton 50\n}}\n"
    );
    expect_code(
        "scenarios/wide.cell",
        &wide,
        "cell::check::range_order",
        "beyond",
    );
    let unknown = format!(
        "{WORKCELL}robot arm from urdf \"robots/elbow-arm.urdf\" {{\n joints {{ q4 in 0 deg .. 10 deg }}\n sample halton 50\n}}\n"
    );
    expect_code(
        "scenarios/unknown.cell",
        &unknown,
        "cell::check::unknown_name",
        "",
    );
}

#[test]
fn xacro_missing_files_and_dh_tables_beside_urdf_are_diagnostics() {
    let dir = tempfile::tempdir().unwrap();
    let xacro = dir.path().join("arm.urdf.xacro");
    std::fs::write(
        &xacro,
        "<robot xmlns:xacro=\"x\"><xacro:macro name=\"m\"/></robot>",
    )
    .unwrap();
    let main = dir.path().join("main.cell");
    let text = format!("{WORKCELL}robot arm from urdf \"arm.urdf.xacro\" {{ sample halton 5 }}\n");
    expect_code(
        main.to_str().unwrap(),
        &text,
        "cell::check::urdf_unsupported",
        "xacro",
    );

    let text = format!("{WORKCELL}robot arm from urdf \"nowhere.urdf\" {{ sample halton 5 }}\n");
    expect_code(
        main.to_str().unwrap(),
        &text,
        "cell::check::urdf_unreadable",
        "",
    );

    let broken = dir.path().join("broken.urdf");
    std::fs::write(&broken, "<robot name=\"x\"><link name=\"a\"></robot>").unwrap();
    let text = format!("{WORKCELL}robot arm from urdf \"broken.urdf\" {{ sample halton 5 }}\n");
    expect_code(
        main.to_str().unwrap(),
        &text,
        "cell::check::urdf_unreadable",
        "",
    );

    let text = format!(
        "{WORKCELL}robot arm from urdf \"robots/elbow-arm.urdf\" {{\n links {{ 1: capsule radius 5 cm }}\n sample halton 5\n}}\n"
    );
    expect_code(
        "scenarios/links.cell",
        &text,
        "cell::check::not_applicable",
        "",
    );
}

/// A mesh obstacle rasterises as the box it describes, to a voxel.
#[test]
fn a_mesh_fixture_gives_the_p_o_of_its_box() {
    let dir = tempfile::tempdir().unwrap();
    // A 40 x 30 x 20 cm box drawn in millimetres, its corner at its origin.
    let mesh = cellc::mesh::box_mesh([0.0; 3], [400.0, 300.0, 200.0]);
    std::fs::write(
        dir.path().join("jig.stl"),
        cellc::mesh::to_ascii_stl(&mesh, "jig"),
    )
    .unwrap();
    let main = dir.path().join("main.cell");
    let cell =
        "workcell { extent x 0 cm .. 120 cm, y 0 cm .. 120 cm, z 0 cm .. 100 cm\n cell 3 cm }\n";
    let meshed = scenario(
        main.to_str().unwrap(),
        &format!(
            "{cell}obstacle jig {{ mesh \"jig.stl\" units mm at (30 cm, 40 cm, 0 cm) voxel 2 mm }}\n"
        ),
    );
    let boxed = scenario(
        main.to_str().unwrap(),
        &format!(
            "{cell}obstacle jig {{ box from (30 cm, 40 cm, 0 cm) to (70 cm, 70 cm, 20 cm) }}\n"
        ),
    );
    assert!(matches!(meshed.obstacles[0].shape, Shape::Mesh { .. }));
    let grid = Grid::from_workcell(&meshed.workcell);
    let a = cellc::lower::priors(&meshed, &grid, false);
    let b = cellc::lower::priors(&boxed, &grid, false);
    let total = |p: &[f64]| p.iter().sum::<f64>();
    let (va, vb) = (total(&a.p_obstacle), total(&b.p_obstacle));
    // The voxel solid is the box grown by at most a voxel diagonal.
    assert!((va - vb).abs() / vb < 0.05, "{va} vs {vb}");
    let differ = a
        .p_obstacle
        .iter()
        .zip(&b.p_obstacle)
        .filter(|(x, y)| (*x - *y).abs() > 0.2)
        .count();
    assert!(
        differ < a.p_obstacle.len() / 1000 + 5,
        "{differ} cells differ"
    );
}

#[test]
fn an_open_mesh_is_a_diagnostic_with_its_edge_count() {
    let dir = tempfile::tempdir().unwrap();
    let mut mesh = cellc::mesh::box_mesh([0.0; 3], [0.2; 3]);
    mesh.triangles.pop();
    std::fs::write(
        dir.path().join("open.stl"),
        cellc::mesh::to_ascii_stl(&mesh, "open"),
    )
    .unwrap();
    let main = dir.path().join("main.cell");
    let text = format!("{WORKCELL}obstacle lid {{ mesh \"open.stl\" at (1 m, 1 m, 0 m) }}\n");
    expect_code(
        main.to_str().unwrap(),
        &text,
        "cell::check::mesh_not_closed",
        "3 edges on one triangle",
    );
    // A box missing one triangle is still a solid to the flood fill only
    // if the hole is narrower than a voxel: this one (20 cm) is not, and
    // the solid is refused; with 30 cm voxels the hole is sealed and the
    // mesh is a warning.
    assert!(check_source(main.to_str().unwrap(), &text).has_errors());
    let text = format!("{WORKCELL}obstacle lid {{ mesh \"missing.stl\" }}\n");
    expect_code(
        main.to_str().unwrap(),
        &text,
        "cell::check::mesh_unreadable",
        "",
    );
}

/// A task's configurations weigh their share of the cycle: P_R is the
/// time-weighted mean of each configuration's own P_R.
#[test]
fn a_task_weighs_each_configuration_by_its_share_of_the_cycle() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        "scenarios/robots/elbow-arm.urdf",
        dir.path().join("arm.urdf"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("cycle.csv"),
        "# t, q1, q2, q3\n0, 0, 0.2, 0\n1, 1.5, 0.8, -1\n3, -2, 1.2, 1.5\n",
    )
    .unwrap();
    let main = dir.path().join("main.cell");
    let robot = |sampling: &str| {
        format!(
            "{WORKCELL}robot arm from urdf \"arm.urdf\" {{\n base at (135 cm, 135 cm, 0 cm)\n {sampling}\n}}\n"
        )
    };
    let task = scenario(main.to_str().unwrap(), &robot("task \"cycle.csv\""));
    let t = task.robots[0].task.as_ref().unwrap();
    let expected = [1.0 / 6.0, 0.5, 1.0 / 3.0];
    for (w, e) in t.weights.iter().zip(expected) {
        assert!((w - e).abs() < 1e-15);
    }
    let grid = Grid::from_workcell(&task.workcell);
    let p_task = robot_prior(&task.robots[0], &[], &grid, &|| {});
    let singles: Vec<Vec<f64>> = t
        .configs
        .iter()
        .map(|q| {
            let mut alone = task.robots[0].clone();
            alone.task = None;
            alone.sampling = cellc::ir::Sampling::List {
                configs: vec![q.clone()],
            };
            robot_prior(&alone, &[], &grid, &|| {})
        })
        .collect();
    for c in 0..p_task.len() {
        let mixed: f64 = (0..3).map(|k| expected[k] * singles[k][c]).sum();
        assert!(
            (p_task[c] - mixed).abs() < 1e-9,
            "cell {c}: {} vs {mixed}",
            p_task[c]
        );
    }
    assert!(
        p_task.iter().any(|&p| p > 0.4 && p < 0.6),
        "the middle configuration alone"
    );

    // A task beside uniform samples needs its share; a bad row is named.
    expect_code(
        main.to_str().unwrap(),
        &robot("sample halton 20\n task \"cycle.csv\""),
        "cell::check::task_file",
        "",
    );
    std::fs::write(
        dir.path().join("back.csv"),
        "0, 0, 0, 0\n2, 0, 0, 0\n1, 0, 0, 0\n",
    )
    .unwrap();
    expect_code(
        main.to_str().unwrap(),
        &robot("task \"back.csv\""),
        "cell::check::task_file",
        "line 3",
    );
    // A share of 1 beside sampled configurations leaves them no time.
    expect_code(
        main.to_str().unwrap(),
        &robot("sample halton 20\n task \"cycle.csv\" share 1"),
        "cell::check::probability_range",
        "no time",
    );
    // A joint named twice in the header.
    std::fs::write(
        dir.path().join("twice.csv"),
        "t, q1, q1, q2, q3\n0, 0, 0, 0, 0\n1, 0, 0, 0, 0\n",
    )
    .unwrap();
    expect_code(
        main.to_str().unwrap(),
        &robot("task \"twice.csv\""),
        "cell::check::task_file",
        "twice",
    );
    // A spreadsheet's byte-order mark before a first row without a header.
    std::fs::write(
        dir.path().join("bom.csv"),
        "\u{feff}0, 0, 0.2, 0\n1, 0, 0.3, 0\n",
    )
    .unwrap();
    let bom = scenario(main.to_str().unwrap(), &robot("task \"bom.csv\""));
    assert_eq!(bom.robots[0].task.as_ref().unwrap().configs.len(), 2);
}

/// The UR10's URDF (`cellc::lower::testing::ur_description`).
fn ur10() -> Option<std::path::PathBuf> {
    cellc::lower::testing::ur_description().map(|d| d.join("urdf/ur10_robot.urdf"))
}

/// The UR10 of ROS-Industrial's description: its meshes read and close,
/// and its kinematics agree with the arm's published DH parameters
/// (Universal Robots: d1 0.1273, a2 -0.612, a3 -0.5723, d4 0.163941,
/// d5 0.1157, d6 0.0922 m) to the centimetre this older description's
/// lengths differ by.
#[test]
fn the_ur10_from_its_urdf() {
    let Some(ur10) = ur10() else {
        eprintln!(
            "skipped: ROS-Industrial's ur_description is absent (set CELLC_UR_DESCRIPTION to it)"
        );
        return;
    };
    let absolute = std::fs::canonicalize(&ur10).unwrap();
    let text = format!(
        "workcell {{ extent x -1.5 m .. 1.5 m, y -1.5 m .. 1.5 m, z 0 m .. 2.5 m\n cell 10 cm }}\nrobot ur10 from urdf \"{}\" {{ sample halton 20 }}\n",
        absolute.display()
    );
    let s = scenario("ur10.cell", &text);
    let robot = &s.robots[0];
    assert_eq!(robot.joints.len(), 6);
    let source = robot.urdf.as_ref().unwrap();
    assert_eq!(source.meshes.len(), 7);
    assert_eq!(
        source.missing_visual, 7,
        "the visual meshes are not shipped"
    );
    let meshes = robot
        .bodies
        .iter()
        .filter(|b| {
            matches!(
                b,
                cellc::ir::Body::Attached {
                    shape: Shape::Mesh { .. },
                    ..
                }
            )
        })
        .count();
    assert_eq!(meshes, 7);
    // Published DH (standard): the tool flange position.
    let dh = [
        (0.0, std::f64::consts::FRAC_PI_2, 0.1273),
        (-0.612, 0.0, 0.0),
        (-0.5723, 0.0, 0.0),
        (0.0, std::f64::consts::FRAC_PI_2, 0.163941),
        (0.0, -std::f64::consts::FRAC_PI_2, 0.1157),
        (0.0, 0.0, 0.0922),
    ];
    let flange = |q: &[f64]| {
        let mut m = nalgebra::Matrix4::<f64>::identity();
        for (i, &(a, alpha, d)) in dh.iter().enumerate() {
            let (st, ct) = q[i].sin_cos();
            let (sa, ca) = f64::sin_cos(alpha);
            m *= nalgebra::Matrix4::new(
                ct,
                -st * ca,
                st * sa,
                a * ct,
                st,
                ct * ca,
                -ct * sa,
                a * st,
                0.0,
                sa,
                ca,
                d,
                0.0,
                0.0,
                0.0,
                1.0,
            );
        }
        nalgebra::Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])
    };
    let mut worst: f64 = 0.0;
    for q in [
        [0.0; 6],
        [0.5, -1.0, 1.2, -0.3, 0.8, 0.1],
        [-2.0, -0.4, -1.9, 1.0, -1.2, 2.0],
    ] {
        let poses = forward_kinematics(robot, &q);
        let ee = source.links.iter().position(|l| l == "ee_link").unwrap();
        let p = poses[ee].translation.vector;
        // ROS's base_link faces the other way from UR's DH base frame
        // (rotated half a turn about z).
        let published = flange(&q);
        let published = nalgebra::Vector3::new(-published.x, -published.y, published.z);
        worst = worst.max((p - published).norm());
    }
    eprintln!("UR10: URDF tool position against the published DH: worst {worst:.4} m");
    assert!(worst < 0.03, "{worst}");
}

const TWO_ARMS: &str = r#"
robot left from urdf "robots/elbow-arm.urdf" {
    base at (70 cm, 135 cm, 0 cm)
    sample halton 300
}
robot right from urdf "robots/elbow-arm.urdf" {
    base at (200 cm, 135 cm, 0 cm)
    joints { q2 in 0 deg .. 45 deg }
    sample halton 200
}
"#;

/// Two robots: each keeps its own P_R, and they combine as independent
/// bodies, `1 - (1 - P_a)(1 - P_b)` at every point.
#[test]
fn several_robots_combine_as_independent_bodies() {
    let both = scenario("scenarios/two.cell", &format!("{WORKCELL}{TWO_ARMS}"));
    assert_eq!(both.robots.len(), 2);
    let grid = Grid::from_workcell(&both.workcell);
    let alone: Vec<Vec<f64>> = both
        .robots
        .iter()
        .map(|r| robot_prior(r, &[], &grid, &|| {}))
        .collect();
    let combined = cellc::lower::robot::robots_prior(&both.robots, &[], &grid, &|| {});
    for c in 0..combined.len() {
        let direct = 1.0 - (1.0 - alone[0][c]) * (1.0 - alone[1][c]);
        assert!((combined[c] - direct).abs() < 1e-15, "cell {c}");
    }
    // Both reach the middle of the cell (0.65 m from each base at most
    // 0.95 m of reach), so some cells hold either.
    assert!((0..combined.len()).any(|c| alone[0][c] > 0.0 && alone[1][c] > 0.0));

    let volume = cellc::lower::robot::robots_prior_volume(&both.robots, &[], &grid, 0.01, &|| {});
    let singles: Vec<_> = both
        .robots
        .iter()
        .map(|r| robot_prior_volume(r, &[], &grid, 0.01, &|| {}))
        .collect();
    for c in 0..volume.p_robot.len() {
        let (a, b) = (singles[0].p_robot[c], singles[1].p_robot[c]);
        let p = volume.p_robot[c];
        // Pointwise independence bounds the cell's share: at least the
        // larger, at most the sum.
        assert!(
            p >= a.max(b) - 1e-12 && p <= a + b + 1e-12,
            "cell {c}: {p} vs {a}, {b}"
        );
        if b == 0.0 {
            assert!((p - a).abs() < 1e-12);
            assert!((volume.weight[c] - singles[0].weight[c]).abs() < 1e-12);
        }
        // Attenuations add.
        let mu = singles[0].mu_robot[c] + singles[1].mu_robot[c];
        if mu.is_finite() {
            assert!(
                (volume.mu_robot[c] - mu).abs() <= 1e-9 * (1.0 + mu),
                "cell {c}"
            );
        } else {
            assert!(volume.mu_robot[c].is_infinite());
        }
    }
    // The same through `priors`, which eval and solve use.
    let priors = cellc::lower::priors(&both, &grid, false);
    assert_eq!(priors.p_robot, volume.p_robot);

    // Names must differ.
    let twice = TWO_ARMS.replace("robot right", "robot left");
    expect_code(
        "scenarios/two.cell",
        &format!("{WORKCELL}{twice}"),
        "cell::check::duplicate_name",
        "robot",
    );
}

/// The on-line check with two robots: one is checked, the other, at its
/// current configuration, is an obstacle the sensors see.
#[test]
fn the_collision_check_sees_the_other_robot_as_an_obstacle() {
    let sensor = r#"
sensor cam: depth {
    image 160 x 120
    fov 70 deg x 55 deg
    range 50 cm .. 6 m
    resolution 2 cm
    mount point (135 cm, 135 cm, 290 cm)
    look at (135 cm, 135 cm, 0 cm) up y
}
"#;
    let s = scenario(
        "scenarios/two.cell",
        &format!("{WORKCELL}{TWO_ARMS}{sensor}"),
    );
    use cellc::collide::snapshot::Snapshot;
    let without_others = Snapshot::parse(
        r#"{"human": [], "robot": "left", "q_now": {"q1": 0, "q2": 0.5, "q3": 0}}"#,
    )
    .unwrap();
    let problems = without_others.resolve(&s, Path::new(".")).unwrap_err();
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with("others.right: missing")),
        "{problems:?}"
    );
    let unnamed =
        Snapshot::parse(r#"{"human": [], "q_now": {"q1": 0, "q2": 0.5, "q3": 0}}"#).unwrap();
    let problems = unnamed.resolve(&s, Path::new(".")).unwrap_err();
    assert!(
        problems.iter().any(|p| p.starts_with("robot: missing")),
        "{problems:?}"
    );

    // `right` stretched out towards `left` (pointing -x, q1 = 180 deg),
    // horizontal at 60 cm: its forearm ends about 1.05 m from its base.
    let snapshot = Snapshot::parse(
        r#"{"human": [], "robot": "left", "q_now": {"q1": 0, "q2": 1.2, "q3": 0},
            "others": {"right": {"q1": "180deg", "q2": "0deg", "q3": "0deg"}}}"#,
    )
    .unwrap();
    let resolved = snapshot.resolve(&s, Path::new(".")).unwrap();
    assert_eq!(resolved.robot, 0);
    assert_eq!(resolved.human.len(), 3, "the other robot's three bodies");
    let prepared = cellc::collide::Prepared::new(&s, &resolved).unwrap();
    // `left` reaching +x, horizontal at 60 cm, runs into `right`'s arm.
    let into = prepared.check_q(&[0.0, 0.0, 0.0], false);
    assert!(!into.free, "{into:?}");
    // Folded up over its own base it is clear of it.
    let away = prepared.check_q(&[std::f64::consts::PI, 1.5, 0.0], false);
    assert!(away.free, "{away:?}");
}

/// A mimic joint moves as it is declared (here a prismatic finger that
/// follows a revolute joint, 1 cm per radian), not as the joint it follows.
#[test]
fn a_mimic_joint_moves_its_own_way() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("grip.urdf"),
        r#"<robot name="grip">
  <link name="base"/>
  <link name="wrist"/>
  <link name="finger"><collision><geometry><box size="0.02 0.02 0.05"/></geometry></collision></link>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="wrist"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="wrist"/><child link="finger"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.02" effort="1" velocity="1"/>
    <mimic joint="turn" multiplier="0.01" offset="0.005"/>
  </joint>
</robot>"#,
    )
    .unwrap();
    let main = dir.path().join("main.cell");
    let s = scenario(
        main.to_str().unwrap(),
        &format!(
            "{WORKCELL}robot grip from urdf \"grip.urdf\" {{ base at (1 m, 1 m, 0 m)\n sample halton 50 }}\n"
        ),
    );
    let robot = &s.robots[0];
    assert_eq!(
        robot.joints.len(),
        1,
        "the mimic joint is not a joint of its own"
    );
    let poses = forward_kinematics(robot, &[0.0]);
    let at = |q: f64| forward_kinematics(robot, &[q])[2].translation.vector;
    assert!((poses[2].translation.vector - nalgebra::Vector3::new(1.005, 1.0, 0.1)).norm() < 1e-12);
    // q = 0.5 rad turns the wrist by 0.5 rad and slides the finger 1 cm
    // per radian along the turned x axis: 5 mm + 5 mm.
    let expected =
        nalgebra::Vector3::new(1.0 + 0.01 * 0.5f64.cos(), 1.0 + 0.01 * 0.5f64.sin(), 0.1);
    assert!((at(0.5) - expected).norm() < 1e-12, "{}", at(0.5));
}

/// `package://` paths through the command line's `--package-path`: a URDF
/// copied away from its package finds its meshes only with it.
#[test]
fn package_paths_from_the_command_line() {
    let Some(ur10) = ur10() else {
        eprintln!(
            "skipped: ROS-Industrial's ur_description is absent (set CELLC_UR_DESCRIPTION to it)"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(&ur10, dir.path().join("ur10.urdf")).unwrap();
    let main = dir.path().join("main.cell");
    std::fs::write(
        &main,
        "workcell { extent x -1.5 m .. 1.5 m, y -1.5 m .. 1.5 m, z 0 m .. 2.5 m\n cell 10 cm }\nrobot ur10 from urdf \"ur10.urdf\" { sample halton 50 }\n",
    )
    .unwrap();
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
            .args(extra)
            .arg("check")
            .arg(&main)
            .output()
            .unwrap()
    };
    let without = run(&[]);
    let text = String::from_utf8_lossy(&without.stdout).to_string()
        + &String::from_utf8_lossy(&without.stderr);
    assert!(!without.status.success());
    assert!(
        text.contains("cell::check::urdf_unreadable") && text.contains("ur_description"),
        "{text}"
    );
    let shared =
        std::fs::canonicalize(cellc::lower::testing::ur_description().unwrap().join("..")).unwrap();
    let with = run(&["--package-path", shared.to_str().unwrap()]);
    let text =
        String::from_utf8_lossy(&with.stdout).to_string() + &String::from_utf8_lossy(&with.stderr);
    assert!(with.status.success(), "{text}");
}
