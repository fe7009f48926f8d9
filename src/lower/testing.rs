//! Stage 3 (lower): small builders of `ir::Scenario`s written in Rust, for
//! the tests and benchmarks of lowering, so they do not depend on the front
//! end. Not used by the compiler itself.

use crate::ir::{
    Affine, Axis, Body, Elementary, Joint, JointKind, Mount, Objective, Orientation, Projection,
    Robot, Sampling, Scenario, Sensor, SensorKind, SolverSettings, Vec3, Workcell,
};

/// An empty scenario over the box `min_m..max_m` with cells of `cell_m`.
pub fn scenario(min_m: Vec3, max_m: Vec3, cell_m: f64) -> Scenario {
    Scenario {
        name: "test".into(),
        files: Vec::new(),
        workcell: Workcell {
            min_m,
            max_m,
            cell_m,
            span: None,
        },
        obstacles: Vec::new(),
        occupancy: Vec::new(),
        robots: Vec::new(),
        sensors: Vec::new(),
        params: Vec::new(),
        constraints: Vec::new(),
        objective: Objective::default(),
        solver: SolverSettings::default(),
        conditions: Vec::new(),
    }
}

/// A sensor at a fixed point looking at `target_m` with +z up.
pub fn sensor(
    name: &str,
    kind: SensorKind,
    width_px: u32,
    height_px: u32,
    position_m: Vec3,
    target_m: Vec3,
) -> Sensor {
    Sensor {
        name: name.into(),
        kind,
        projection: Projection::Pinhole,
        width_px,
        height_px,
        fov_h_rad: 58f64.to_radians(),
        fov_v_rad: 45f64.to_radians(),
        range_m: match kind {
            SensorKind::Depth => Some((0.5, 6.0)),
            SensorKind::Presence => None,
        },
        resolution_m: match kind {
            SensorKind::Depth => Some(0.02),
            SensorKind::Presence => None,
        },
        slice_m: 0.02,
        slice_growth: 0.0,
        response_s: None,
        detection_m: None,
        slice_declared: true,
        subrays: 1,
        mount: Mount::Point {
            coords: position_m.map(Affine::constant),
        },
        orientation: Orientation::LookAt {
            target_m,
            up: [0.0, 0.0, 1.0],
        },
        preset: None,
        span: None,
    }
}

/// A planar-elbow 3R arm (the paper's kind of robot): joint 1 about z at the
/// base, joints 2 and 3 about y; upper arm and forearm are capsules of
/// `radius_m` along the x axes of frames 2 and 3, lengths `l1`, `l2`; a
/// column of height `h0` carries the shoulder.
pub fn arm_3r(base_m: Vec3, h0: f64, l1: f64, l2: f64, radius_m: f64, counts: [usize; 3]) -> Robot {
    let joint = |name: &str, lo: f64, hi: f64| Joint {
        name: name.into(),
        kind: JointKind::Revolute,
        range: (lo.to_radians(), hi.to_radians()),
        span: None,
    };
    Robot {
        name: "arm".into(),
        base_position_m: base_m,
        base_rotation: crate::ir::IDENTITY,
        joints: vec![
            joint("q1", -180.0, 180.0),
            joint("q2", -90.0, 90.0),
            joint("q3", -135.0, 135.0),
        ],
        parents: Vec::new(),
        urdf: None,
        task: None,
        frames: vec![
            vec![
                Elementary::Translate {
                    axis: Axis::Z,
                    m: h0,
                },
                Elementary::Joint {
                    joint: 0,
                    axis: Axis::Z,
                    offset: 0.0,
                },
            ],
            vec![Elementary::Joint {
                joint: 1,
                axis: Axis::Y,
                offset: 0.0,
            }],
            vec![
                Elementary::Translate {
                    axis: Axis::X,
                    m: l1,
                },
                Elementary::Joint {
                    joint: 2,
                    axis: Axis::Y,
                    offset: 0.0,
                },
            ],
            vec![Elementary::Translate {
                axis: Axis::X,
                m: l2,
            }],
        ],
        bodies: vec![
            Body::Segment {
                from_frame: 0,
                to_frame: 1,
                radius_m,
                capsule: false,
            },
            Body::Segment {
                from_frame: 2,
                to_frame: 3,
                radius_m,
                capsule: true,
            },
            Body::Segment {
                from_frame: 3,
                to_frame: 4,
                radius_m,
                capsule: true,
            },
        ],
        padding_m: 0.0,
        stopping_s: None,
        mounted_on: Vec::new(),
        sampling: Sampling::Grid {
            counts: counts.to_vec(),
        },
        thickness_m: 2.0 * radius_m,
        thickness_span: None,
        span: None,
    }
}

/// A parameter in `[lower, upper]` starting at `start`.
pub fn param(name: &str, lower: f64, upper: f64, start: f64) -> crate::ir::Param {
    crate::ir::Param {
        name: name.into(),
        dimension: crate::ir::Dimension::None,
        lower,
        upper,
        start,
        display_unit: String::new(),
        span: None,
    }
}

/// The paper's work cell (270 x 270 x 300 cm, 3 cm cells: 836,381 cells)
/// centred on the origin in x and y, floor at z = 0, with one parameter `s`
/// in [0, 1] and a 640 x 480 depth sensor on a horizontal circle of radius
/// 170 cm at height 150 cm, looking at the centre of the cell at 1 m height.
pub fn paper_example_a() -> Scenario {
    let mut scenario = scenario([-1.35, -1.35, 0.0], [1.35, 1.35, 3.0], 0.03);
    scenario.params.push(param("s", 0.0, 1.0, 0.0));
    let mut depth = sensor(
        "depth",
        SensorKind::Depth,
        640,
        480,
        [0.0; 3],
        [0.0, 0.0, 1.0],
    );
    depth.range_m = Some((0.5, 5.0));
    depth.mount = Mount::Circle {
        centre: [0.0, 0.0, 1.5].map(Affine::constant),
        radius_m: 1.7,
        normal: [0.0, 0.0, 1.0],
        start_dir: [1.0, 0.0, 0.0],
        from_rad: 0.0,
        to_rad: 2.0 * std::f64::consts::PI,
        at: Affine::param(0),
    };
    scenario.sensors.push(depth);
    scenario.robots = vec![arm_3r([0.0, 0.0, 0.0], 0.8, 0.6, 0.5, 0.08, [24, 10, 18])];
    scenario
}

/// Where the tests and benchmarks that use a real robot look for
/// ROS-Industrial's `ur_description` package (github.com/ros-industrial/
/// universal_robot): `$CELLC_UR_DESCRIPTION`, else `ur_description` in
/// `../shared/robots` beside the repository. `None` when it is absent (the
/// callers then say they skipped).
pub fn ur_description() -> Option<std::path::PathBuf> {
    let dir = std::env::var_os("CELLC_UR_DESCRIPTION")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| "../shared/robots/ur_description".into());
    dir.join("urdf/ur10_robot.urdf").exists().then_some(dir)
}
