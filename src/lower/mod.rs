//! Stage 3: scenario IR -> cell grid, priors P_O and P_R, sensor poses and the
//! per-sensor incidence of cells in depth slices (MODEL.md sections 1 to 4).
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

/// Per-cell prior probabilities, in cell order (MODEL.md section 2).
#[derive(Debug, Clone, PartialEq)]
pub struct Priors {
    /// P_O: obstacle (static obstacles are exactly 1).
    pub p_obstacle: Vec<f64>,
    /// P_R: robot body, by frequency over sampled configurations.
    pub p_robot: Vec<f64>,
}

/// A sensor's pose and intrinsics at one value of s.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorPose {
    /// Focal centre in the world.
    pub position_m: Vec3,
    /// World-from-sensor rotation; its columns are the sensor's x (right),
    /// y (down) and z (optical axis) in world coordinates.
    pub rotation: Mat3,
    /// Intrinsics: pixel (u, v) has its centre at (u + 0.5, v + 0.5).
    pub k: Mat3,
}

/// The incidence of cells in the depth slices of one sensor at one pose, in
/// the compact form the hot path uses. Row r of the reference matrix A
/// (MODEL.md section 4) is one slice: a maximal run of entries of one pixel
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
    /// Depth bin of each entry, `floor((depth - range_min) / slice_m)`;
    /// non-decreasing within a pixel.
    pub bins: Vec<u32>,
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
pub mod geom;
pub mod incidence;
pub mod matrix;
pub mod obstacle;
pub mod packet;
pub mod pose;
pub mod robot;
pub mod shape;
pub mod testing;
pub mod traverse;

pub use incidence::{lower_sensor, ray_direction};
pub use matrix::SliceRow;
pub use pose::{PoseError, sensor_pose, separation_penalty};

/// The priors of a scenario on its grid: P_O from the obstacles and
/// occupancy, P_R by sampling the robot (0 everywhere without a robot). Both
/// have the same bits for any number of threads. With `progress`, a bar on
/// stderr shows the robot sampling once it has run for more than half a
/// second.
pub fn priors(scenario: &crate::ir::Scenario, grid: &Grid, progress: bool) -> Priors {
    let p_obstacle = obstacle::obstacle_prior(scenario, grid);
    let p_robot = match &scenario.robot {
        None => vec![0.0; grid.n_cells()],
        Some(robot) => {
            let n_samples = robot::sample_configurations(robot).len() as u64;
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(n_samples),
                indicatif::ProgressDrawTarget::hidden(),
            );
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "sampling the robot {bar:40} {pos}/{len} configurations ({eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            let shown = std::sync::atomic::AtomicBool::new(false);
            let on_sample = || {
                bar.inc(1);
                if progress
                    && bar.elapsed() > std::time::Duration::from_millis(500)
                    && !shown.swap(true, std::sync::atomic::Ordering::Relaxed)
                {
                    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                }
            };
            let p_robot = robot::robot_prior(robot, grid, &on_sample);
            bar.finish_and_clear();
            p_robot
        }
    };
    Priors {
        p_obstacle,
        p_robot,
    }
}
