//! Benchmark of robots from URDF files with mesh links: the UR10 of
//! ROS-Industrial's description (seven collision meshes, about 270,000
//! triangles) read and voxelised, then its P_R (the consistent model's
//! volume share on the 27-point lattice) over 5,000 Halton configurations
//! on 3 cm cells of a 3 x 3 x 2.5 m cell, then the same P_R read back from
//! the disk cache. Prints the times. Needs ROS-Industrial's `ur_description` (`CELLC_UR_DESCRIPTION`, or `../shared/robots`; the shared
//! robot descriptions); says so and stops where it is absent.
//! Run with `cargo bench --bench urdf`.

use cellc::lower::Grid;
use std::time::Instant;

fn main() {
    let Some(absolute) = cellc::lower::testing::ur_description()
        .and_then(|d| std::fs::canonicalize(d.join("urdf/ur10_robot.urdf")).ok())
    else {
        println!(
            "skipped: ROS-Industrial's ur_description is absent (set CELLC_UR_DESCRIPTION to it)"
        );
        return;
    };
    cellc::keep_freed_memory();
    let text = format!(
        "workcell {{ extent x -1.5 m .. 1.5 m, y -1.5 m .. 1.5 m, z 0 m .. 2.5 m\n cell 3 cm }}\n\
         robot ur10 from urdf \"{}\" {{\n base at (0 m, 0 m, 0 m)\n joints {{ shoulder_lift_joint in -180 deg .. 0 deg }}\n sample halton 5000\n}}\n",
        absolute.display()
    );
    let start = Instant::now();
    let checked = cellc::check::check_source("ur10.cell", &text);
    let read = start.elapsed();
    let Some(scenario) = checked.scenario else {
        for d in &checked.diagnostics {
            println!("{}: {}", d.code, d.message);
        }
        return;
    };
    let robot = &scenario.robots[0];
    let triangles: usize = robot
        .bodies
        .iter()
        .filter_map(|b| match b {
            cellc::ir::Body::Attached {
                shape: cellc::ir::Shape::Mesh { solid, .. },
                ..
            } => Some(solid.triangles),
            _ => None,
        })
        .sum();
    println!(
        "UR10 URDF read and its {} meshes ({triangles} triangles) voxelised at 5 mm: {:.2} s ({} threads)",
        robot.urdf.as_ref().map_or(0, |u| u.meshes.len()),
        read.as_secs_f64(),
        rayon::current_num_threads()
    );
    let grid = Grid::from_workcell(&scenario.workcell);
    let start = Instant::now();
    let volume =
        cellc::lower::robot::robot_prior_volume(robot, &scenario.obstacles, &grid, 0.01, &|| {});
    let computed = start.elapsed();
    let reached = volume.p_robot.iter().filter(|&&p| p > 0.0).count();
    println!(
        "P_R of 5000 configurations on {} cells of 3 cm: {:.2} s ({reached} cells the arm reaches)",
        grid.n_cells(),
        computed.as_secs_f64()
    );
    let dir = tempfile_dir();
    let start = Instant::now();
    let (_, first) = cellc::lower::cache::robot_volume_cached(&scenario, &grid, Some(&dir), &|| {});
    let written = start.elapsed();
    let start = Instant::now();
    let (again, second) =
        cellc::lower::cache::robot_volume_cached(&scenario, &grid, Some(&dir), &|| {});
    let reread = start.elapsed();
    assert_eq!(
        again.p_robot, volume.p_robot,
        "the cache gives the same bits"
    );
    println!(
        "through the disk cache: {:.2} s ({first:?}), then {:.3} s ({second:?})",
        written.as_secs_f64(),
        reread.as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn tempfile_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("cellc-bench-urdf-{}", std::process::id()))
}
