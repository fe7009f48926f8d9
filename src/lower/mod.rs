//! Stage 3: scenario IR -> cell grid, priors P_O and P_R, sensor poses and the
//! per-sensor incidence of cells in depth slices (docs/model.md sections 1 to 4).
//!
//! The types in this file are the contract with `prob`: the probability
//! engine reads a `Grid`, a `Priors` and, per sensor, an `Incidence`.

use crate::ir::{Mat3, Vec3};
use serde::Serialize;

/// The cell grid: node-centred cubic cells, x fastest, then y, then z:
/// `index = ix + nx * (iy + ny * iz)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Grid {
    /// Centre of cell 0.
    pub origin_m: Vec3,
    pub cell_m: f64,
    pub dims: [usize; 3],
}

impl Grid {
    pub fn from_workcell(workcell: &crate::ir::Workcell) -> Self {
        Grid {
            origin_m: workcell.min_m,
            cell_m: workcell.cell_m,
            dims: workcell.dims(),
        }
    }

    pub fn n_cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn index(&self, ix: usize, iy: usize, iz: usize) -> usize {
        ix + self.dims[0] * (iy + self.dims[1] * iz)
    }

    /// Integer coordinates of cell `index`.
    pub fn coords(&self, index: usize) -> [usize; 3] {
        let nx = self.dims[0];
        let ny = self.dims[1];
        [index % nx, (index / nx) % ny, index / (nx * ny)]
    }

    /// Centre of cell `index`.
    pub fn centre(&self, index: usize) -> Vec3 {
        let c = self.coords(index);
        [
            self.origin_m[0] + c[0] as f64 * self.cell_m,
            self.origin_m[1] + c[1] as f64 * self.cell_m,
            self.origin_m[2] + c[2] as f64 * self.cell_m,
        ]
    }
}

/// What the weight [24] of a cell stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// The robot's: a cell weighs by how often the robot is there (P_R
    /// where it is at most 1 - eps).
    Robot,
    /// Every cell weighs 1: the scenario has no robot, so the whole work
    /// cell matters and J is the shadowed share of its free volume.
    Uniform,
}

/// Per-cell priors, in cell order (docs/model.md).
#[derive(Debug, Clone, PartialEq)]
pub struct Priors {
    /// P_O: obstacle (static obstacles are exactly 1).
    pub p_obstacle: Vec<f64>,
    /// P_R: robot body, by frequency over sampled configurations.
    pub p_robot: Vec<f64>,
    /// mu_O, 1/m (consistent model; empty under the paper's): the
    /// occupancy sources' attenuations added, infinite in static obstacles.
    pub mu_obstacle: Vec<f64>,
    /// mu_R, 1/m (consistent model; empty under the paper's):
    /// `-ln(1 - P_R) / thickness` of the robot.
    pub mu_robot: Vec<f64>,
    /// The weight [24] of each cell, when it is not the paper's `P_R` where
    /// `P_R <= 1 - eps` (then empty): under the consistent model the rule
    /// taken point by point over the cell's lattice (`robot::RobotVolume`);
    /// under either model, for a scenario without a robot, 1 everywhere
    /// (every cell matters: J is the shadowed share of the whole work cell,
    /// docs/model.md section 7).
    pub robot_weight: Vec<f64>,
    /// `Uniform` for a scenario without a robot: the cost then weighs
    /// every cell by `robot_weight`, 1, under either model.
    pub weighting: Weighting,
}

/// A sensor's pose and intrinsics at one value of s.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorPose {
    /// Focal centre in the world.
    pub position_m: Vec3,
    /// World-from-sensor rotation; its columns are the sensor's x (right),
    /// y (down) and z (optical axis) in world coordinates.
    pub rotation: Mat3,
    /// How the pixels make rays (pixel (u, v) has its centre at
    /// (u + 0.5, v + 0.5)): the intrinsics K of a pinhole, a scanner's fan
    /// or a light curtain's parallel beams (`projection.rs`).
    pub projection: PixelRays,
}

/// The incidence of cells in the depth slices of one sensor at one pose, in
/// the compact form the hot path uses. Row r of the reference matrix A
/// (docs/model.md section 4) is one slice: a maximal run of entries of one pixel
/// with the same depth bin. `to_faer` builds that reference matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Incidence {
    pub n_cells: usize,
    pub width: u32,
    pub height: u32,
    /// The entries of pixel `p = v * width + u` are
    /// `pixel_ptr[p] as usize .. pixel_ptr[p + 1] as usize`, ordered by
    /// increasing depth of the cell centre (ties by cell index).
    pub pixel_ptr: Vec<u64>,
    /// Cell index of each entry (each cell at most once per pixel).
    pub cells: Vec<u32>,
    /// Depth bin of each entry, `floor((depth - range_min) / slice_m)`
    /// (slices that widen with depth: `RangeAndSlices::bin`);
    /// non-decreasing within a pixel.
    pub bins: Vec<u32>,
    /// Chord length of each entry, metres: the length of the pixel's ray
    /// inside the cell's cube (with sub-rays, their mean), always positive.
    pub chords: Vec<f64>,
}

impl Incidence {
    pub fn n_pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    pub fn n_entries(&self) -> usize {
        self.cells.len()
    }

    /// The entry range of pixel `p`.
    pub fn pixel_entries(&self, p: usize) -> std::ops::Range<usize> {
        self.pixel_ptr[p] as usize..self.pixel_ptr[p + 1] as usize
    }
}

pub mod attitude;
pub mod cache;
pub mod geom;
pub mod incidence;
pub mod matrix;
pub mod obstacle;
pub mod overlap;
pub mod packet;
pub mod pose;
pub mod projection;
pub mod raycast;
pub mod robot;
pub mod shape;
pub mod testing;
pub mod traverse;
pub mod view;

pub use incidence::{lower_sensor, ray_direction};
pub use matrix::SliceRow;
pub use pose::{PoseError, sensor_pose, separation_penalty};
pub use projection::{PixelRays, locate, pixel_ray};

/// The priors of a scenario on its grid: P_O from the obstacles and
/// occupancy, P_R by sampling the robot (0 everywhere without a robot, whose
/// weight [24] is then 1 everywhere), and
/// under the consistent model the attenuations mu_O and mu_R, with static
/// obstacles rasterised conservatively. All have the same bits for any
/// number of threads. With `progress`, a bar on stderr shows the robot
/// sampling once it has run for more than half a second.
pub fn priors(scenario: &crate::ir::Scenario, grid: &Grid, progress: bool) -> Priors {
    let consistent = scenario.objective.model == crate::ir::Model::Consistent;
    let rasterisation = if consistent {
        obstacle::Rasterisation::Conservative
    } else {
        obstacle::Rasterisation::Centre
    };
    let (p_obstacle, mu_obstacle) =
        obstacle::obstacle_prior(scenario, grid, rasterisation, consistent);
    let consistent_cells = if consistent { grid.n_cells() } else { 0 };
    let (p_robot, robot_weight, mu_robot) = match scenario.robots.as_slice() {
        // Without a robot every cell weighs 1, under either model.
        [] => (
            vec![0.0; grid.n_cells()],
            vec![1.0; grid.n_cells()],
            vec![0.0; consistent_cells],
        ),
        robots => {
            let steps = if consistent {
                grid.dims[2]
            } else {
                robots.iter().map(robot::n_samples).sum()
            } as u64;
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(steps),
                indicatif::ProgressDrawTarget::hidden(),
            );
            let template = if consistent {
                "rasterising the robot {bar:40} {pos}/{len} layers ({eta})"
            } else {
                "sampling the robot {bar:40} {pos}/{len} configurations ({eta})"
            };
            bar.set_style(
                indicatif::ProgressStyle::with_template(template)
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let shown = std::sync::atomic::AtomicBool::new(false);
            let on_step = || {
                bar.inc(1);
                if progress
                    && bar.elapsed() > std::time::Duration::from_millis(500)
                    && !shown.swap(true, std::sync::atomic::Ordering::Relaxed)
                {
                    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                }
            };
            let out = if consistent {
                let (volume, _) = cache::robot_volume_cached(
                    scenario,
                    grid,
                    cache::default_dir().as_deref(),
                    &on_step,
                );
                (volume.p_robot, volume.weight, volume.mu_robot)
            } else {
                (
                    robot::robots_prior(robots, &scenario.obstacles, grid, &on_step),
                    Vec::new(),
                    Vec::new(),
                )
            };
            bar.finish_and_clear();
            out
        }
    };
    Priors {
        p_obstacle,
        p_robot,
        mu_obstacle,
        mu_robot,
        robot_weight,
        weighting: if scenario.robots.is_empty() {
            Weighting::Uniform
        } else {
            Weighting::Robot
        },
    }
}
