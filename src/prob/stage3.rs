//! Stage 4's view of stage 3: the `Lowering` that `Evaluator::new` uses,
//! which calls `crate::lower` (grid priors, sensor poses, incidences and the
//! separation penalty).

use crate::ir::{Objective, Scenario, Sensor, Vec3};
use crate::lower::incidence::{PixelLowering, RangeAndSlices};
use crate::lower::{Grid, Incidence, Priors, SensorPose};
use crate::prob::cells::{Aggregation, CellValues, SensorCells, sensor_cells_lowered_multi};
use crate::prob::engine::Lowering;

/// The real stage 3.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageThree;

impl Lowering for StageThree {
    fn priors(&self, scenario: &Scenario, grid: &Grid, progress: bool) -> Priors {
        crate::lower::priors(scenario, grid, progress)
    }

    fn sensor_pose(
        &self,
        scenario: &Scenario,
        sensor_index: usize,
        s: &[f64],
    ) -> Result<SensorPose, String> {
        crate::lower::sensor_pose(scenario, sensor_index, s).map_err(|e| e.to_string())
    }

    fn lower_sensor(&self, grid: &Grid, sensor: &Sensor, pose: &SensorPose) -> Incidence {
        crate::lower::lower_sensor(grid, sensor, pose)
    }

    fn sensor_cells_multi(
        &self,
        grid: &Grid,
        sensor: &Sensor,
        pose: &SensorPose,
        values: &CellValues,
        aggregation: Aggregation,
    ) -> Result<Vec<SensorCells>, String> {
        // One walk of the rays for every condition (cells.rs).
        let range = RangeAndSlices::of(sensor, grid);
        let view = (aggregation == Aggregation::ChordMean)
            .then(|| self.view_fractions(grid, sensor, pose));
        let lowering = PixelLowering::new(grid, sensor.width_px, sensor.height_px, &range, pose);
        sensor_cells_lowered_multi(&lowering, sensor.kind, values, aggregation, view.as_deref())
    }

    fn separation_penalty(&self, positions_m: &[Vec3], objective: &Objective) -> f64 {
        crate::lower::separation_penalty(positions_m, objective)
    }
}
