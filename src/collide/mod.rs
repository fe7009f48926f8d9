//! Stage "collide": the on-line multi-sensor collision check of the paper's
//! section III (docs/collide.md), computed in the sensors' image planes
//! without any 3-D reconstruction.
//!
//! The data flow, one file per step:
//! - `snapshot`: the scene at one instant (the human as shapes, q_now, the
//!   placement), read from a small JSON file and resolved against a scenario.
//! - `raycast`: exact ray-shape intervals, the only geometry the maps need.
//! - `render`: per sensor, the obstacle map O_PM / O_DM of the snapshot (with
//!   the pixels where the robot at q_now is seen omitted) and the manipulator
//!   maps M_PM(q) / M_DM(q) of one configuration.
//! - `maps`: the compact form of manipulator maps (pixel box plus run-length
//!   rows of depth codes), sets of them over a configuration grid, the tests
//!   [3] and [4] and the fusion [5] with early exit.
//! - `cache`: manipulator map sets on disk, keyed by a stable hash of the
//!   robot, the sensor poses and the configurations.
//! - `volume` and `images`: what a person looks at (the fused pseudo obstacle
//!   as a VTK volume, PNG images of the maps).
//! - `request` and `report`: the configurations a `cellc collide` run asks
//!   for and the table or JSON it prints.
//!
//! **Depth codes.** Every comparison is done on integer codes, so that the
//! check is exact, fast and independent of the float path that produced the
//! maps: `code(d) = 0` for `d < rho_min`, else `1 + floor((d - rho_min) /
//! resolution)` (capped at `NEVER - 1`; with depth noise that grows with
//! distance, the lowering's widening slices, `incidence::slice_position`). An obstacle pixel's code is the code
//! of its nearest surface (so O_DM is that depth rounded down to the
//! resolution, a conservative quantisation), a manipulator pixel's code is
//! the code of M_DM. Test [4], `M_DM >= O_DM`, is then `code(M) >= code(O)`
//! exactly. Presence sensors use the same codes in bins of `PRESENCE_BIN_M`:
//! an obstacle pixel that shows the human holds 0 (the sensor cannot tell
//! where on the ray it is, so the whole ray is pseudo obstacle: test [3]),
//! one that shows a static obstacle holds the code of its depth (what is
//! behind the wall is unknown to the sensor). Empty rays and omitted pixels
//! hold `NEVER`, which no manipulator code reaches.

// `!(x > 0.0)` is deliberate throughout: a NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cache;
pub mod images;
pub mod maps;
/// The ray-shape intervals live in the lowering, which shares them.
pub use crate::lower::raycast;
pub mod render;
pub mod report;
pub mod request;
pub mod snapshot;
pub mod snapshot_json;
pub mod testing;
pub mod volume;

use crate::ir::{Obstacle, Robot, Scenario, SensorKind, Shape, Vec3};
use crate::lower::SensorPose;
use crate::lower::geom::{mat_t_vec, sub};

/// The code that no manipulator pixel reaches: empty rays, omitted pixels,
/// a presence sensor's empty background.
pub const NEVER: u16 = u16::MAX;

/// The depth bins of a presence sensor's codes. A presence sensor measures
/// no depth, but where a static obstacle hides the rest of a ray is known
/// from the scenario, so its pseudo obstacle starts at that depth, rounded
/// down to this bin.
pub const PRESENCE_BIN_M: f64 = 0.01;

/// The robot as the check renders it: its bodies, which of them are
/// fastened to the obstacles it is `mounted on` (see
/// `lower::robot::SampleContacts`), and those obstacles' shapes. A fastened
/// body is cut where a sensor ray enters a mounting obstacle, so that its
/// contact with the table it stands on (and the capsule end poking through
/// a thin table top) is never a collision.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotModel {
    pub robot: Robot,
    /// Per entry of `robot.bodies`.
    pub fastened: Vec<bool>,
    pub mounts: Vec<Shape>,
}

impl RobotModel {
    /// The model of `robot` among the scenario's `obstacles`: the fastened
    /// bodies are found over the robot's own sampled configurations.
    pub fn new(robot: &Robot, obstacles: &[Obstacle]) -> RobotModel {
        let mounts: Vec<Shape> = robot
            .mounted_on
            .iter()
            .filter_map(|&o| obstacles.get(o).map(|o| o.shape.clone()))
            .collect();
        if mounts.is_empty() {
            return RobotModel::unmounted(robot);
        }
        let mounting: Vec<Obstacle> = robot
            .mounted_on
            .iter()
            .filter_map(|&o| obstacles.get(o).cloned())
            .collect();
        let mut only_mounts = robot.clone();
        only_mounts.mounted_on = (0..mounting.len()).collect();
        let fastened = crate::lower::robot::sample_contacts(&only_mounts, &mounting).fastened;
        RobotModel {
            robot: robot.clone(),
            fastened,
            mounts,
        }
    }

    /// A robot that stands on nothing.
    pub fn unmounted(robot: &Robot) -> RobotModel {
        RobotModel {
            robot: robot.clone(),
            fastened: vec![false; robot.bodies.len()],
            mounts: Vec::new(),
        }
    }

    /// The bodies at configuration `q` (world coordinates, padded) and
    /// whether each is fastened.
    pub fn bodies_at(&self, q: &[f64]) -> (Vec<Shape>, Vec<bool>) {
        let mut shapes = Vec::with_capacity(self.robot.bodies.len());
        let mut fastened = Vec::with_capacity(self.robot.bodies.len());
        for (i, body) in crate::lower::robot::bodies_of_configuration(&self.robot, q)
            .into_iter()
            .enumerate()
        {
            if let Some(shape) = body {
                shapes.push(shape);
                fastened.push(self.fastened.get(i).copied().unwrap_or(false));
            }
        }
        (shapes, fastened)
    }
}

/// One sensor as the collision check sees it: its pose at the placement, its
/// image and its depth window.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SensorView {
    pub name: String,
    pub kind: SensorKind,
    pub width_px: u32,
    pub height_px: u32,
    pub pose: SensorPose,
    /// The depth window `[range_min_m, range_max_m)`: the declared range, or
    /// `[0, infinity)` for a presence sensor without one.
    pub range_min_m: f64,
    pub range_max_m: f64,
    /// The depth resolution of the codes (depth sensors: the declared
    /// resolution, else the slice width; presence sensors: `PRESENCE_BIN_M`).
    pub resolution_m: f64,
    /// How the code bins widen with depth (a depth sensor's `resolution L
    /// + P %`; 0 otherwise): the lowering's slices (docs/model.md section 3).
    pub growth: f64,
}

impl SensorView {
    /// The view of sensor `index` of `scenario` at placement `s`.
    pub fn new(scenario: &Scenario, index: usize, s: &[f64]) -> Result<Self, String> {
        let sensor = scenario
            .sensors
            .get(index)
            .ok_or_else(|| format!("there is no sensor number {index}"))?;
        let pose = crate::lower::sensor_pose(scenario, index, s).map_err(|e| e.to_string())?;
        if sensor.width_px == 0
            || sensor.width_px > 16384
            || sensor.height_px == 0
            || sensor.height_px > 16384
        {
            return Err(format!(
                "sensor `{}`: image sides must be from 1 to 16384 pixels",
                sensor.name
            ));
        }
        let (range_min_m, range_max_m) = sensor.range_m.unwrap_or((0.0, f64::INFINITY));
        if !(range_min_m >= 0.0 && range_min_m < range_max_m) {
            return Err(format!(
                "sensor `{}`: the range must satisfy 0 <= min < max",
                sensor.name
            ));
        }
        let resolution_m = match sensor.kind {
            SensorKind::Depth => sensor.resolution_m.unwrap_or(sensor.slice_m),
            SensorKind::Presence => PRESENCE_BIN_M,
        };
        if !(resolution_m > 0.0 && resolution_m.is_finite()) {
            return Err(format!(
                "sensor `{}`: the depth resolution must be positive",
                sensor.name
            ));
        }
        Ok(SensorView {
            name: sensor.name.clone(),
            kind: sensor.kind,
            width_px: sensor.width_px,
            height_px: sensor.height_px,
            pose,
            range_min_m,
            range_max_m,
            resolution_m,
            growth: match sensor.kind {
                SensorKind::Depth if sensor.slice_growth > 0.0 => sensor.slice_growth,
                _ => 0.0,
            },
        })
    }

    /// Every sensor of the scenario at placement `s`.
    pub fn all(scenario: &Scenario, s: &[f64]) -> Result<Vec<Self>, String> {
        (0..scenario.sensors.len())
            .map(|i| Self::new(scenario, i, s))
            .collect()
    }

    pub fn n_pixels(&self) -> usize {
        self.width_px as usize * self.height_px as usize
    }

    /// The unit world direction of pixel `(u, v)`'s central ray (the same
    /// bits as `row_rays(v).at(u)`, which the renderers use).
    #[inline]
    pub fn ray(&self, u: u32, v: u32) -> Option<Vec3> {
        self.row_rays(v).at(u)
    }

    /// The rays of image row `v`: for a pinhole, the parts of
    /// `R K^-1 (u + 0.5, v + 0.5, 1) = base + (u + 0.5) step` that do not
    /// depend on u; scanners and curtains ask the pose for each ray.
    #[inline]
    pub fn row_rays(&self, v: u32) -> RowRays<'_> {
        let Some(k) = self.pose.projection.k() else {
            return RowRays {
                pose: &self.pose,
                v: v as f64 + 0.5,
                pinhole: None,
            };
        };
        let r = &self.pose.rotation;
        let y = (v as f64 + 0.5 - k[1][2]) / k[1][1];
        let x0 = (-k[0][2] - k[0][1] * y) / k[0][0];
        let inv_fx = 1.0 / k[0][0];
        let column = |c: usize| [r[0][c], r[1][c], r[2][c]];
        let (c0, c1, c2) = (column(0), column(1), column(2));
        RowRays {
            pose: &self.pose,
            v: v as f64 + 0.5,
            pinhole: Some((
                std::array::from_fn(|a| c1[a] * y + c2[a] + c0[a] * x0),
                std::array::from_fn(|a| c0[a] * inv_fx),
            )),
        }
    }

    /// The image point `(u, v)` (pixel units) and the depth of a world
    /// point (its distance to the focal centre, or along the beam for a
    /// light curtain); `None` when it is behind a pinhole or between a
    /// scanner's planes. The point is in pixel `(floor(u), floor(v))` when
    /// that is in the image.
    pub fn locate(&self, point_m: Vec3) -> Option<(f64, f64, f64)> {
        self.pose.locate(point_m)
    }

    /// The image point `(u, v)` (pixel units) and the optical-axis
    /// coordinate z of a world point seen by a pinhole; `None` when it is
    /// not in front of the sensor, and for scanners and curtains.
    pub fn project(&self, point_m: Vec3) -> Option<(f64, f64, f64)> {
        let k = self.pose.projection.k()?;
        let p = mat_t_vec(&self.pose.rotation, sub(point_m, self.pose.position_m));
        if !(p[2] > 1e-9) {
            return None;
        }
        let (x, y) = (p[0] / p[2], p[1] / p[2]);
        Some((
            k[0][0] * x + k[0][1] * y + k[0][2],
            k[1][1] * y + k[1][2],
            p[2],
        ))
    }

    /// Whether a depth lies in the window `[range_min_m, range_max_m)`.
    #[inline]
    pub fn in_window(&self, depth_m: f64) -> bool {
        self.range_min_m <= depth_m && depth_m < self.range_max_m
    }

    /// The comparison code of a depth (see the module documentation).
    #[inline]
    pub fn depth_code(&self, depth_m: f64) -> u16 {
        if !(depth_m >= self.range_min_m) {
            return 0;
        }
        // Non-negative here, so truncation is the floor (and avoids a libm
        // call on baseline x86-64).
        let bin = crate::lower::incidence::slice_position(
            depth_m,
            self.range_min_m,
            self.resolution_m,
            self.growth,
        );
        if bin >= (NEVER - 2) as f64 {
            NEVER - 1
        } else {
            1 + bin as u16
        }
    }

    /// The depth a code stands for: the lower end of its bin (O_DM as a
    /// depth sensor reports it), `range_max_m` for `NEVER`.
    pub fn code_depth_m(&self, code: u16) -> f64 {
        if code == NEVER {
            self.range_max_m
        } else if code == 0 {
            self.range_min_m
        } else {
            crate::lower::incidence::slice_start_m(
                f64::from(code - 1),
                self.range_min_m,
                self.resolution_m,
                self.growth,
            )
        }
    }
}

/// The rays of one image row (see `SensorView::row_rays`).
#[derive(Debug, Clone, Copy)]
pub struct RowRays<'a> {
    pose: &'a crate::lower::SensorPose,
    /// The row's image coordinate, `v + 0.5`.
    v: f64,
    /// A pinhole's `base` and `step`.
    pinhole: Option<(Vec3, Vec3)>,
}

impl RowRays<'_> {
    /// The unit direction of pixel `u` of the row.
    #[inline]
    pub fn at(&self, u: u32) -> Option<Vec3> {
        self.ray(u).map(|(_, dir)| dir)
    }

    /// The origin and unit direction of pixel `u`'s ray: the focal centre
    /// but for a light curtain's beams, which start along its emitter.
    #[inline]
    pub fn ray(&self, u: u32) -> Option<(Vec3, Vec3)> {
        let t = u as f64 + 0.5;
        match self.pinhole {
            Some((base, step)) => Some((
                self.pose.position_m,
                crate::lower::geom::normalize(std::array::from_fn(|a| base[a] + t * step[a]))?,
            )),
            None => self.pose.ray(t, self.v),
        }
    }
}

/// A snapshot made ready for checking: the sensor views at the placement,
/// the scene's shapes and every sensor's obstacle map.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub model: RobotModel,
    pub views: Vec<SensorView>,
    pub scene: render::Scene,
    /// Per sensor, the static walls as it sees them (fixed for a placement).
    pub layers: Vec<render::StaticLayer>,
    pub obstacles: Vec<render::ObstacleMap>,
    pub q_now: Vec<f64>,
}

impl Prepared {
    /// Renders the obstacle maps of a resolved snapshot. The static shapes
    /// are the scenario's obstacles; the robot at q_now is part of the scene
    /// (a real sensor sees it), and its pixels are omitted by the maps.
    pub fn new(scenario: &Scenario, snapshot: &snapshot::Resolved) -> Result<Prepared, String> {
        let robot = scenario
            .robots
            .get(snapshot.robot)
            .ok_or("the scenario declares no robot, so there is nothing to check")?;
        if scenario.sensors.is_empty() {
            return Err(
                "the scenario declares no sensor, so every configuration would be unchecked".into(),
            );
        }
        let views = SensorView::all(scenario, &snapshot.s)?;
        let scene = render::Scene {
            static_shapes: scenario.obstacles.iter().map(|o| o.shape.clone()).collect(),
            mounting: (0..scenario.obstacles.len())
                .map(|o| robot.mounted_on.contains(&o))
                .collect(),
            human: snapshot.human.clone(),
            robot_now: crate::lower::robot::bodies_in_world(robot, &snapshot.q_now),
        };
        let layers: Vec<render::StaticLayer> = views
            .iter()
            .map(|view| render::static_layer(view, &scene))
            .collect();
        let obstacles = views
            .iter()
            .zip(&layers)
            .map(|(view, layer)| render::obstacle_map_over(view, &scene, layer))
            .collect();
        Ok(Prepared {
            model: RobotModel::new(robot, &scenario.obstacles),
            views,
            scene,
            layers,
            obstacles,
            q_now: snapshot.q_now.clone(),
        })
    }

    /// The fused verdict of one configuration, its maps computed on the spot.
    pub fn check_q(&self, q: &[f64], early_exit: bool) -> maps::Verdict {
        let compact = maps::compact_maps_at(&self.model, &self.views, q);
        maps::fuse(self.views.len(), early_exit, |s| {
            self.obstacles[s]
                .witness
                .then(|| maps::flags(&self.obstacles[s], compact[s].as_ref()))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_rays_agree_with_the_lowering_ray_directions() {
        let mut scenario = crate::lower::testing::scenario([0.0; 3], [2.0; 3], 0.1);
        scenario.sensors.push(testing::sensor(
            "s",
            SensorKind::Depth,
            64,
            48,
            [0.3, -1.0, 1.7],
            [1.0, 1.2, 0.4],
        ));
        let view = SensorView::new(&scenario, 0, &[]).unwrap();
        for (u, v) in [(0, 0), (63, 47), (17, 30), (32, 24)] {
            let ours = view.ray(u, v).unwrap();
            let lower =
                crate::lower::ray_direction(&view.pose, u as f64 + 0.5, v as f64 + 0.5).unwrap();
            assert!(
                (0..3).all(|a| (ours[a] - lower[a]).abs() < 1e-12),
                "{ours:?} {lower:?}"
            );
            // And the projection of a point on the ray lands in the pixel.
            let point = [
                0.3 + 2.0 * ours[0],
                -1.0 + 2.0 * ours[1],
                1.7 + 2.0 * ours[2],
            ];
            let (pu, pv, _) = view.project(point).unwrap();
            assert!((pu - (u as f64 + 0.5)).abs() < 1e-9 && (pv - (v as f64 + 0.5)).abs() < 1e-9);
        }
        // Depth codes: bins of the resolution above rho_min, 0 below it.
        assert_eq!(view.depth_code(0.2), 0);
        assert_eq!(view.depth_code(0.3), 1);
        assert_eq!(view.depth_code(0.3399), 2);
        assert_eq!(view.depth_code(0.34), 3);
        assert_eq!(view.code_depth_m(3), 0.3 + 2.0 * 0.02);
    }

    /// Scanners and curtains: the renderers' rays are the lowering's, bit
    /// for bit, origins included, and a point on a ray locates in its
    /// pixel.
    #[test]
    fn fan_and_curtain_rays_agree_with_the_lowering() {
        use crate::ir::Projection;
        let mut scenario = crate::lower::testing::scenario([0.0; 3], [3.0, 3.0, 2.0], 0.1);
        let mut fan = crate::lower::testing::sensor(
            "fan",
            SensorKind::Depth,
            90,
            2,
            [1.5, 1.5, 0.3],
            [3.0, 1.5, 0.3],
        );
        fan.projection = Projection::Fan {
            elevations_rad: vec![0.0, 0.05],
        };
        fan.fov_h_rad = 4.0;
        fan.fov_v_rad = 0.01;
        let mut curtain = crate::lower::testing::sensor(
            "curtain",
            SensorKind::Presence,
            20,
            1,
            [0.5, 1.0, 0.1],
            [2.5, 1.0, 0.1],
        );
        curtain.projection = Projection::Parallel {
            length_m: 1.0,
            thickness_m: 0.05,
        };
        curtain.range_m = Some((0.0, 2.0));
        scenario.sensors = vec![fan, curtain];
        for index in 0..2 {
            let view = SensorView::new(&scenario, index, &[]).unwrap();
            let pose = crate::lower::sensor_pose(&scenario, index, &[]).unwrap();
            for v in 0..view.height_px {
                for u in 0..view.width_px {
                    let ours = view.row_rays(v).ray(u).unwrap();
                    let theirs = pose.ray(u as f64 + 0.5, v as f64 + 0.5).unwrap();
                    assert_eq!(ours, theirs);
                    let point = std::array::from_fn(|a| ours.0[a] + 1.3 * ours.1[a]);
                    let (pu, pv, depth) = view.locate(point).unwrap();
                    assert_eq!((pu as u32, pv as u32), (u, v));
                    assert!((depth - 1.3).abs() < 1e-9);
                }
            }
        }
    }
}
