//! Tests of the `cellc lower` exports: every file written for a scenario is
//! read back and compared with the in-memory model (grid, priors, sensors,
//! the incidence matrix A as faer builds it, the row labels, the objective).

use cellc::cli::lower::lower_and_write;
use cellc::ir::SensorKind;
use cellc::lower::{Grid, lower_sensor, priors, sensor_pose, separation_penalty, testing};
use cellc::report::export::{
    GridFile, ObjectiveFile, SensorsFile, read_json, read_npy_f64, read_pattern_mtx,
    read_slices_npy,
};

#[test]
fn exported_files_read_back_equal_the_model() {
    let mut scenario = testing::paper_example_a()
        .with_cell_size(0.15)
        .with_image_size(32, 24);
    scenario.robots = vec![testing::arm_3r(
        [0.0, 0.0, 0.0],
        0.8,
        0.6,
        0.5,
        0.08,
        [4, 3, 3],
    )];
    scenario.occupancy.push(cellc::ir::Occupancy {
        name: "human".into(),
        peak: 0.3,
        distribution: cellc::ir::Distribution::Uniform,
        height_m: Some((0.0, 1.9)),
        thickness_m: 0.3,
        thickness_span: None,
        span: None,
    });
    let mut presence = testing::sensor(
        "top view",
        SensorKind::Presence,
        20,
        10,
        [0.2, 0.1, 2.9],
        [0.0, 0.0, 0.0],
    );
    presence.subrays = 2;
    presence.slice_m = 0.15;
    scenario.sensors.push(presence);
    scenario.objective.separation_m = 5.0;
    let s = [0.3];
    let dir = tempfile::tempdir().unwrap();
    lower_and_write(&scenario, &s, dir.path()).unwrap();

    let grid = Grid::from_workcell(&scenario.workcell);
    let grid_file: GridFile = read_json(&dir.path().join("grid.json")).unwrap();
    assert_eq!(grid_file, GridFile::from(&grid));
    let priors = priors(&scenario, &grid, false);
    assert_eq!(
        read_npy_f64(&dir.path().join("p_obstacle.npy")).unwrap(),
        priors.p_obstacle
    );
    assert_eq!(
        read_npy_f64(&dir.path().join("p_robot.npy")).unwrap(),
        priors.p_robot
    );
    assert!(priors.p_robot.iter().any(|&p| p > 0.0) && priors.p_obstacle.iter().any(|&p| p > 0.0));

    let sensors: SensorsFile = read_json(&dir.path().join("sensors.json")).unwrap();
    assert_eq!(sensors.sensors.len(), 2);
    let mut positions = Vec::new();
    for (index, (sensor, file)) in scenario.sensors.iter().zip(&sensors.sensors).enumerate() {
        let pose = sensor_pose(&scenario, index, &s).unwrap();
        positions.push(pose.position_m);
        assert_eq!(file.name, sensor.name);
        assert_eq!(
            (file.width, file.height),
            (sensor.width_px, sensor.height_px)
        );
        assert_eq!(
            (file.k, file.r_world_from_sensor, file.position_m),
            (pose.projection.k().copied(), pose.rotation, pose.position_m)
        );
        assert_eq!(file.slice_m, sensor.slice_m);
        let incidence = lower_sensor(&grid, sensor, &pose);
        assert!(
            incidence.n_entries() > 100,
            "sensor {} sees the grid",
            sensor.name
        );

        // A: the Matrix Market entries equal the faer matrix, row by row.
        let mtx = read_pattern_mtx(&dir.path().join(&file.incidence_file)).unwrap();
        let a = incidence.to_faer();
        assert_eq!((mtx.n_rows, mtx.n_cols), (a.nrows(), a.ncols()));
        let mut expected = Vec::new();
        for r in 0..a.nrows() {
            for &c in a.as_ref().symbolic().col_idx_of_row_raw(r) {
                expected.push((r as u32, c));
            }
        }
        assert_eq!(mtx.entries, expected);

        let rows = read_slices_npy(&dir.path().join(&file.slices_file)).unwrap();
        assert_eq!(rows, incidence.row_pixels_and_bins());
        assert_eq!(rows.len(), a.nrows());
    }
    assert_eq!(sensors.sensors[0].kind, "depth");
    assert_eq!(sensors.sensors[1].kind, "presence");
    assert_eq!(sensors.sensors[1].range_m, (0.0, None));
    assert_eq!(sensors.sensors[1].incidence_file, "top_view.incidence.mtx");

    let objective: ObjectiveFile = read_json(&dir.path().join("objective.json")).unwrap();
    assert_eq!(
        (objective.k, objective.eps, objective.scale_by_n),
        (1.0, 0.01, true)
    );
    assert_eq!(objective.s[0].name, "s");
    assert_eq!(objective.s[0].value, 0.3);
    let penalty = separation_penalty(&positions, &scenario.objective);
    assert!(penalty > 0.0);
    assert_eq!(objective.penalty, penalty);
}

#[test]
fn the_paper_scenario_lowers_from_its_file() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper/a-depth.cell");
    let checked = cellc::check::check_file(&path);
    let scenario = checked.scenario.expect("the paper's scenario checks");
    assert_eq!(Grid::from_workcell(&scenario.workcell).n_cells(), 836_381);
    let scenario = scenario.with_cell_size(0.15).with_image_size(16, 12);
    let dir = tempfile::tempdir().unwrap();
    let summary = lower_and_write(&scenario, &scenario.start(), dir.path()).unwrap();
    assert!(
        summary.contains("sensor depth_cam: 16 x 12 px"),
        "{summary}"
    );
    let sensors: SensorsFile = read_json(&dir.path().join("sensors.json")).unwrap();
    // At s = 0 the sensor is on the +x side of the circle, 170 cm from the axis.
    let p = sensors.sensors[0].position_m;
    assert!(
        (p[0] - 3.05).abs() < 1e-12 && (p[1] - 1.35).abs() < 1e-12 && (p[2] - 1.5).abs() < 1e-12
    );
}
