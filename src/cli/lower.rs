//! The `cellc lower` command: checks a scenario, lowers it at one value of
//! s (grid, priors, per-sensor incidence) and writes the compiled model for
//! inspection in numpy, scipy, MATLAB or Julia (layout: docs/ir.md).

use crate::check::AtRole;
use crate::cli::common::ScenarioArgs;
use crate::ir::Scenario;
use crate::lower::{Grid, lower_sensor, priors, sensor_pose, separation_penalty};
use crate::report::export::{
    GridFile, ObjectiveFile, SensorFile, SensorsFile, write_incidence_chords_npy,
    write_incidence_mtx, write_incidence_slices_npy, write_json, write_npy_f64,
};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Lower a scenario at one value of s and write the compiled model.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The directory to write into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Reads and checks the scenario with the command-line overrides (the
/// placement `--at` included, as the parameters' start values): what every
/// command that lowers starts with. Diagnostics go to stderr; the error
/// value is the exit code to return.
pub fn load(args: &ScenarioArgs) -> Result<(Scenario, Vec<f64>), ExitCode> {
    let overrides = args.overrides(AtRole::Placement);
    let scenario = crate::cli::common::load_scenario(&args.file, &overrides).map_err(|e| {
        eprintln!("error: {e}");
        e.exit_code()
    })?;
    let s = scenario.start();
    Ok((scenario, s))
}

pub fn run(args: Args) -> ExitCode {
    let (scenario, s) = match load(&args.scenario) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    match lower_and_write(&scenario, &s, &args.out) {
        Ok(summary) => {
            print!("{summary}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(1)
        }
    }
}

/// Lowers `scenario` at `s` and writes every file of docs/ir.md into
/// `out`, one sensor at a time (so only one incidence is in memory).
/// Returns the summary to print.
pub fn lower_and_write(scenario: &Scenario, s: &[f64], out: &Path) -> Result<String, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let io = |path: &Path| {
        let shown = path.display().to_string();
        move |e: std::io::Error| format!("cannot write {shown}: {e}")
    };
    let grid = Grid::from_workcell(&scenario.workcell);
    let mut summary = format!(
        "{}: {} x {} x {} = {} cells of {} m, {} model\n",
        scenario.name,
        grid.dims[0],
        grid.dims[1],
        grid.dims[2],
        grid.n_cells(),
        grid.cell_m,
        scenario.objective.model_label()
    );
    if grid.n_cells() > u32::MAX as usize {
        return Err(format!(
            "{} cells are more than cellc indexes (2^32); use a larger --cell-size",
            grid.n_cells()
        ));
    }
    let path = out.join("grid.json");
    write_json(&path, &GridFile::from(&grid)).map_err(io(&path))?;

    let started = Instant::now();
    let priors = priors(scenario, &grid, std::io::stderr().is_terminal());
    summary += &format!("priors: {:.2} s\n", started.elapsed().as_secs_f64());
    let path = out.join("p_obstacle.npy");
    write_npy_f64(&path, &priors.p_obstacle).map_err(io(&path))?;
    let path = out.join("p_robot.npy");
    write_npy_f64(&path, &priors.p_robot).map_err(io(&path))?;
    let consistent = scenario.objective.model == crate::ir::Model::Consistent;
    if consistent {
        let path = out.join("mu_obstacle.npy");
        write_npy_f64(&path, &priors.mu_obstacle).map_err(io(&path))?;
        let path = out.join("mu_robot.npy");
        write_npy_f64(&path, &priors.mu_robot).map_err(io(&path))?;
    }
    // The weights, where they are not the paper's rule on P_R: the
    // consistent model's, or 1 everywhere without a robot (either model).
    if consistent || priors.weighting == crate::lower::Weighting::Uniform {
        let path = out.join("robot_weight.npy");
        write_npy_f64(&path, &priors.robot_weight).map_err(io(&path))?;
    }

    let mut sensors = Vec::new();
    let mut positions_m = Vec::new();
    for (index, sensor) in scenario.sensors.iter().enumerate() {
        let pose = sensor_pose(scenario, index, s).map_err(|e| e.to_string())?;
        let started = Instant::now();
        let incidence = lower_sensor(&grid, sensor, &pose);
        let elapsed = started.elapsed().as_secs_f64();
        let file = SensorFile::new(sensor, &pose, &grid);
        let path = out.join(&file.incidence_file);
        write_incidence_mtx(&path, &incidence, &sensor.name).map_err(io(&path))?;
        let path = out.join(&file.slices_file);
        write_incidence_slices_npy(&path, &incidence).map_err(io(&path))?;
        if consistent {
            let path = out.join(&file.chords_file);
            write_incidence_chords_npy(&path, &incidence).map_err(io(&path))?;
            let range = crate::lower::incidence::RangeAndSlices::of(sensor, &grid);
            let view = crate::lower::view::view_fractions(
                &grid,
                sensor.width_px,
                sensor.height_px,
                &range,
                &pose,
            );
            let view: Vec<f64> = view.into_iter().map(f64::from).collect();
            let path = out.join(&file.view_file);
            write_npy_f64(&path, &view).map_err(io(&path))?;
        }
        let seen = incidence.seen().iter().filter(|&&v| v).count();
        summary += &format!(
            "sensor {}: {} x {} px, {} slices, {} entries, {} cells seen, lowered in {:.3} s\n",
            sensor.name,
            sensor.width_px,
            sensor.height_px,
            incidence.n_rows(),
            incidence.n_entries(),
            seen,
            elapsed
        );
        positions_m.push(pose.position_m);
        sensors.push(file);
    }
    let path = out.join("sensors.json");
    write_json(&path, &SensorsFile { sensors }).map_err(io(&path))?;
    let penalty = separation_penalty(&positions_m, &scenario.objective);
    let path = out.join("objective.json");
    write_json(&path, &ObjectiveFile::new(scenario, &grid, s, penalty)).map_err(io(&path))?;
    summary += &format!("wrote {}\n", out.display());
    Ok(summary)
}
