//! Stage 3 (lower): the robot prior P_R per cell (docs/model.md section 2, paper
//! section III-C): forward kinematics, the padded link shapes in the world,
//! configuration sampling, and the fraction of samples whose body holds each
//! cell centre.

use super::Grid;
use super::geom::{add, mat_mul, mat_vec, sub};
use super::shape::{bounding_box, contains, inflate};
use crate::ir::{Axis, Body, Elementary, JointKind, Robot, Sampling, Shape, Vec3};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

/// World poses of the frames 0..=n: frame 0 is the base (its pose in the
/// world), frame i applies `robot.frames[i - 1]` to its parent (frame i-1
/// in a chain, `robot.parents[i - 1]` in a tree). A joint whose value is
/// missing from `q` takes 0, so a short `q` never panics.
pub fn forward_kinematics(robot: &Robot, q: &[f64]) -> Vec<Isometry3<f64>> {
    let base_rotation = Rotation3::from_matrix(&Matrix3::from_fn(|r, c| robot.base_rotation[r][c]));
    let mut pose = Isometry3::from_parts(
        Translation3::from(Vector3::from(robot.base_position_m)),
        UnitQuaternion::from_rotation_matrix(&base_rotation),
    );
    let mut poses = Vec::with_capacity(robot.frames.len() + 1);
    poses.push(pose);
    for (i, transforms) in robot.frames.iter().enumerate() {
        if let Some(&parent) = robot.parents.get(i) {
            // A parent after its child would be a malformed tree: the base.
            pose = poses.get(parent).copied().unwrap_or(poses[0]);
        }
        for elementary in transforms {
            pose *= elementary_transform(robot, elementary, q);
        }
        poses.push(pose);
    }
    poses
}

fn axis_vector(axis: Axis) -> Vector3<f64> {
    match axis {
        Axis::X => Vector3::x(),
        Axis::Y => Vector3::y(),
        Axis::Z => Vector3::z(),
    }
}

fn elementary_transform(robot: &Robot, elementary: &Elementary, q: &[f64]) -> Isometry3<f64> {
    let rotation = |axis: Axis, rad: f64| {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_scaled_axis(axis_vector(axis) * rad),
        )
    };
    let translation = |axis: Axis, m: f64| {
        Isometry3::from_parts(
            Translation3::from(axis_vector(axis) * m),
            UnitQuaternion::identity(),
        )
    };
    match *elementary {
        Elementary::Translate { axis, m } => translation(axis, m),
        Elementary::Rotate { axis, rad } => rotation(axis, rad),
        Elementary::Joint {
            joint,
            axis,
            offset,
        } => {
            let value = q.get(joint).copied().unwrap_or(0.0) + offset;
            match robot.joints.get(joint).map(|j| j.kind) {
                Some(JointKind::Prismatic) => translation(axis, value),
                _ => rotation(axis, value),
            }
        }
        Elementary::Origin {
            translation_m,
            rotation,
        } => {
            let m = Rotation3::from_matrix_unchecked(Matrix3::from_fn(|r, c| rotation[r][c]));
            Isometry3::from_parts(
                Translation3::from(Vector3::from(translation_m)),
                UnitQuaternion::from_rotation_matrix(&m),
            )
        }
        Elementary::JointAxis {
            joint,
            axis,
            multiplier,
            offset,
            kind,
        } => {
            let value = multiplier * q.get(joint).copied().unwrap_or(0.0) + offset;
            let axis = Vector3::from(axis);
            match kind {
                JointKind::Prismatic => Isometry3::from_parts(
                    Translation3::from(axis * value),
                    UnitQuaternion::identity(),
                ),
                _ => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_scaled_axis(axis * value),
                ),
            }
        }
    }
}

fn point(pose: &Isometry3<f64>, local_m: Vec3) -> Vec3 {
    let p = pose * nalgebra::Point3::from(local_m);
    [p.x, p.y, p.z]
}

fn rotation_of(pose: &Isometry3<f64>) -> crate::ir::Mat3 {
    let m = pose.rotation.to_rotation_matrix();
    let m = m.matrix();
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

/// A shape given in a frame, expressed in the world.
pub fn shape_in_world(pose: &Isometry3<f64>, shape: &Shape) -> Shape {
    let rotation = rotation_of(pose);
    match shape {
        Shape::Box {
            centre_m,
            half_extent_m,
            rotation: local,
        } => Shape::Box {
            centre_m: point(pose, *centre_m),
            half_extent_m: *half_extent_m,
            rotation: mat_mul(&rotation, local),
        },
        Shape::Cylinder {
            base_m,
            axis,
            length_m,
            radius_m,
        } => Shape::Cylinder {
            base_m: point(pose, *base_m),
            axis: mat_vec(&rotation, *axis),
            length_m: *length_m,
            radius_m: *radius_m,
        },
        Shape::Sphere { centre_m, radius_m } => Shape::Sphere {
            centre_m: point(pose, *centre_m),
            radius_m: *radius_m,
        },
        Shape::Capsule { a_m, b_m, radius_m } => Shape::Capsule {
            a_m: point(pose, *a_m),
            b_m: point(pose, *b_m),
            radius_m: *radius_m,
        },
        Shape::Mesh {
            solid,
            rotation: local,
            translation_m,
        } => Shape::Mesh {
            solid: solid.clone(),
            rotation: mat_mul(&rotation, local),
            translation_m: point(pose, *translation_m),
        },
    }
}

/// The robot's bodies at configuration `q`, in world coordinates, inflated by
/// `robot.padding_m` (see `shape::inflate`). A segment body between frames
/// that coincide becomes a ball (capsule) or a disc of the frame's z axis
/// (cylinder); a body naming a frame that does not exist is skipped.
pub fn bodies_in_world(robot: &Robot, q: &[f64]) -> Vec<Shape> {
    let poses = forward_kinematics(robot, q);
    let mut shapes = Vec::with_capacity(robot.bodies.len());
    for body in &robot.bodies {
        let shape = match body {
            Body::Segment {
                from_frame,
                to_frame,
                radius_m,
                capsule,
            } => {
                let (Some(from), Some(to)) = (poses.get(*from_frame), poses.get(*to_frame)) else {
                    continue;
                };
                let a_m = point(from, [0.0; 3]);
                let b_m = point(to, [0.0; 3]);
                if *capsule {
                    Shape::Capsule {
                        a_m,
                        b_m,
                        radius_m: *radius_m,
                    }
                } else {
                    let along = sub(b_m, a_m);
                    let length_m = super::geom::norm(along);
                    let axis = super::geom::normalize(along)
                        .unwrap_or_else(|| mat_vec(&rotation_of(from), [0.0, 0.0, 1.0]));
                    Shape::Cylinder {
                        base_m: a_m,
                        axis,
                        length_m,
                        radius_m: *radius_m,
                    }
                }
            }
            Body::Attached { frame, shape } => {
                let Some(pose) = poses.get(*frame) else {
                    continue;
                };
                shape_in_world(pose, shape)
            }
        };
        shapes.push(inflate(&shape, robot.padding_m));
    }
    shapes
}

/// The configurations P_R is estimated from: those of `ir::Sampling`,
/// then the task's (`ir::Task`), if any. `sample_weights` gives each its
/// weight.
pub fn sample_configurations(robot: &Robot) -> Vec<Vec<f64>> {
    let mut configs = sampled_configurations(robot);
    if let Some(task) = &robot.task {
        configs.extend(task.configs.iter().cloned());
    }
    configs
}

/// The weight of a whole robot's time in `sample_weights`: 2^40 ticks, so
/// that weights are integers and their sums exact in any order (P_R has
/// the same bits for any thread count) while a share of the time is kept
/// to 1e-12.
pub const TIME_TICKS: u64 = 1 << 40;

/// The weight of each configuration of `sample_configurations`, as an
/// integer: 1 each without a task (P_R is then a plain count over the
/// samples); with one, the sampled configurations share `1 - share` of
/// `TIME_TICKS` equally and the task's configurations `share` of it by
/// their time shares.
pub fn sample_weights(robot: &Robot) -> Vec<u64> {
    let n_sampled = n_sampled(robot);
    let Some(task) = &robot.task else {
        return vec![1; n_sampled];
    };
    let ticks = TIME_TICKS as f64;
    let each = if n_sampled > 0 {
        ((1.0 - task.share) * ticks / n_sampled as f64).round() as u64
    } else {
        0
    };
    let mut weights = vec![each; n_sampled];
    weights.extend(
        task.weights
            .iter()
            .map(|w| (task.share * w * ticks).round() as u64),
    );
    weights
}

/// How many configurations `ir::Sampling` gives (without making them).
fn n_sampled(robot: &Robot) -> usize {
    match &robot.sampling {
        Sampling::Grid { counts } => (0..robot.joints.len())
            .map(|j| counts.get(j).copied().unwrap_or(1).max(1))
            .product(),
        Sampling::Halton { n } => *n,
        Sampling::List { configs } => configs.len(),
    }
}

/// How many configurations `sample_configurations` gives.
pub fn n_samples(robot: &Robot) -> usize {
    n_sampled(robot) + robot.task.as_ref().map_or(0, |t| t.configs.len())
}

/// The configurations of `ir::Sampling` alone.
fn sampled_configurations(robot: &Robot) -> Vec<Vec<f64>> {
    let ranges: Vec<(f64, f64)> = robot.joints.iter().map(|j| j.range).collect();
    match &robot.sampling {
        Sampling::Grid { counts } => {
            let counts: Vec<usize> = (0..ranges.len())
                .map(|j| counts.get(j).copied().unwrap_or(1).max(1))
                .collect();
            let total: usize = counts.iter().product();
            (0..total)
                .map(|mut flat| {
                    // The first joint varies fastest.
                    ranges
                        .iter()
                        .zip(&counts)
                        .map(|(&(lo, hi), &count)| {
                            let i = flat % count;
                            flat /= count;
                            lo + (i as f64 + 0.5) * (hi - lo) / count as f64
                        })
                        .collect()
                })
                .collect()
        }
        Sampling::Halton { n } => (1..=*n)
            .map(|index| {
                ranges
                    .iter()
                    .enumerate()
                    .map(|(j, &(lo, hi))| lo + radical_inverse(index, nth_prime(j)) * (hi - lo))
                    .collect()
            })
            .collect(),
        Sampling::List { configs } => configs.clone(),
    }
}

/// The van der Corput radical inverse of `index` in `base`, in [0, 1).
pub fn radical_inverse(mut index: usize, base: usize) -> f64 {
    let mut result = 0.0;
    let mut scale = 1.0 / base as f64;
    while index > 0 {
        result += (index % base) as f64 * scale;
        index /= base;
        scale /= base as f64;
    }
    result
}

/// The `j`-th prime (0 -> 2, 1 -> 3, 2 -> 5, ...).
pub fn nth_prime(j: usize) -> usize {
    let mut found = 0;
    let mut candidate = 1;
    while found <= j {
        candidate += 1;
        if (2..candidate)
            .take_while(|d| d * d <= candidate)
            .all(|d| candidate % d != 0)
        {
            found += 1;
        }
    }
    candidate
}

/// Calls `visit(cell)` once for every cell whose centre lies inside `shape`
/// (only cells in the shape's bounding box are tested).
pub fn for_each_cell_inside(grid: &Grid, shape: &Shape, mut visit: impl FnMut(usize)) {
    let (lo, hi) = bounding_box(shape);
    let mut first = [0usize; 3];
    let mut last = [0usize; 3];
    for a in 0..3 {
        if grid.dims[a] == 0 || lo[a].is_nan() || hi[a].is_nan() || lo[a] > hi[a] {
            return;
        }
        let lo_index = ((lo[a] - grid.origin_m[a]) / grid.cell_m).ceil();
        let hi_index = ((hi[a] - grid.origin_m[a]) / grid.cell_m).floor();
        // One cell of slack on each side keeps rounding at the bounds from
        // dropping a centre that lies exactly on them; `contains` decides.
        let lo_index = (lo_index - 1.0).max(0.0);
        let hi_index = (hi_index + 1.0).min((grid.dims[a] - 1) as f64);
        if lo_index.is_nan() || hi_index.is_nan() || lo_index > hi_index {
            return;
        }
        first[a] = lo_index as usize;
        last[a] = hi_index as usize;
    }
    for iz in first[2]..=last[2] {
        for iy in first[1]..=last[1] {
            for ix in first[0]..=last[0] {
                let centre_m = add(
                    grid.origin_m,
                    [ix as f64, iy as f64, iz as f64].map(|i| i * grid.cell_m),
                );
                if contains(shape, centre_m) {
                    visit(grid.index(ix, iy, iz));
                }
            }
        }
    }
}

/// How the sampled configurations meet the static obstacles.
///
/// A body *fastened* to the obstacles the robot is `mounted on` is one that
/// meets one of them in every sampled configuration (normally link 1, whose
/// capsule end and padding reach into the table top under the base): its
/// contact with them is by construction and is never a collision. Any other
/// contact of a body with a static obstacle is a collision: the sample is
/// left out of P_R, and the on-line check flags such a configuration.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampleContacts {
    /// The sampled configurations, in sampling order.
    pub configs: Vec<Vec<f64>>,
    /// Their weights (`sample_weights`).
    pub weights: Vec<u64>,
    /// Per body: fastened to a mounting obstacle.
    pub fastened: Vec<bool>,
    /// Per sample: its first collision (body, obstacle) in body order, or
    /// `None` when the sample is free and counts in P_R.
    pub collisions: Vec<Option<(usize, usize)>>,
    /// Per body and obstacle (`body * n_obstacles + obstacle`): the samples
    /// in which they meet.
    pub meets: Vec<u32>,
    pub n_obstacles: usize,
}

/// The shapes of the obstacles the robot is `mounted on`.
fn mounting_shapes<'a>(robot: &Robot, obstacles: &'a [crate::ir::Obstacle]) -> Vec<&'a Shape> {
    robot
        .mounted_on
        .iter()
        .filter_map(|&o| obstacles.get(o).map(|o| &o.shape))
        .collect()
}

impl SampleContacts {
    /// The samples that count in P_R.
    pub fn n_free(&self) -> usize {
        self.collisions.iter().filter(|c| c.is_none()).count()
    }

    /// The weights of `free_configs`, in order.
    pub fn free_weights(&self) -> Vec<u64> {
        self.weights
            .iter()
            .zip(&self.collisions)
            .filter(|(_, collision)| collision.is_none())
            .map(|(w, _)| *w)
            .collect()
    }

    /// The configurations that count in P_R (free of collisions), in order.
    pub fn free_configs(&self) -> Vec<&Vec<f64>> {
        self.configs
            .iter()
            .zip(&self.collisions)
            .filter(|(_, collision)| collision.is_none())
            .map(|(q, _)| q)
            .collect()
    }

    /// The (body, obstacle) pairs that meet in every sample, the obstacle
    /// not a mounting one (each makes every sample a collision).
    pub fn always_meeting(&self, robot: &Robot) -> Vec<(usize, usize)> {
        let n = self.configs.len() as u32;
        if n == 0 || self.n_obstacles == 0 {
            return Vec::new();
        }
        self.meets
            .iter()
            .enumerate()
            .filter(|&(i, &count)| {
                count == n && !robot.mounted_on.contains(&(i % self.n_obstacles))
            })
            .map(|(i, _)| (i / self.n_obstacles, i % self.n_obstacles))
            .collect()
    }
}

/// The contacts of the robot's sampled configurations with `obstacles`
/// (exact shape against shape, `overlap::shapes_meet`). Parallel over the
/// samples; the result does not depend on the thread count.
pub fn sample_contacts(robot: &Robot, obstacles: &[crate::ir::Obstacle]) -> SampleContacts {
    let configs = sample_configurations(robot);
    let n_obstacles = obstacles.len();
    let n_bodies = robot.bodies.len();
    // Per sample, per body: the obstacles it meets, in order.
    let per_sample: Vec<Vec<Vec<usize>>> = configs
        .par_iter()
        .map(|q| {
            let mut bodies = bodies_of_configuration(robot, q);
            bodies.resize(n_bodies, None);
            bodies
                .iter()
                .map(|body| {
                    let Some(body) = body else { return Vec::new() };
                    obstacles
                        .iter()
                        .enumerate()
                        .filter(|(_, o)| super::overlap::shapes_meet(body, &o.shape))
                        .map(|(i, _)| i)
                        .collect()
                })
                .collect()
        })
        .collect();
    let mounted = |o: &usize| robot.mounted_on.contains(o);
    let fastened: Vec<bool> = (0..n_bodies)
        .map(|b| !configs.is_empty() && per_sample.iter().all(|s| s[b].iter().any(mounted)))
        .collect();
    let mut meets = vec![0u32; n_bodies * n_obstacles];
    let collisions = per_sample
        .iter()
        .map(|sample| {
            let mut first = None;
            for (b, hits) in sample.iter().enumerate() {
                for &o in hits {
                    meets[b * n_obstacles + o] += 1;
                    if first.is_none() && !(fastened[b] && mounted(&o)) {
                        first = Some((b, o));
                    }
                }
            }
            first
        })
        .collect();
    SampleContacts {
        weights: sample_weights(robot),
        configs,
        fastened,
        collisions,
        meets,
        n_obstacles,
    }
}

/// The bodies of `bodies_in_world`, one entry per `robot.bodies` entry
/// (`None` for a body that names a frame the chain does not have).
pub fn bodies_of_configuration(robot: &Robot, q: &[f64]) -> Vec<Option<Shape>> {
    let n_frames = robot.frames.len() + 1;
    let exists = |f: usize| f < n_frames;
    let mut shapes = bodies_in_world(robot, q).into_iter();
    robot
        .bodies
        .iter()
        .map(|body| {
            let present = match body {
                Body::Segment {
                    from_frame,
                    to_frame,
                    ..
                } => exists(*from_frame) && exists(*to_frame),
                Body::Attached { frame, .. } => exists(*frame),
            };
            if present { shapes.next() } else { None }
        })
        .collect()
}

/// P_R per cell: the fraction of the collision-free sampled configurations
/// (see `SampleContacts`; pass the scenario's static obstacles) in which the
/// cell centre lies inside some padded body (a fastened body's part inside
/// its mounting obstacle does not count: the cell is the obstacle's). The samples are split in fixed
/// chunks whose integer counts are summed, so the result has the same bits
/// for any number of threads. `on_sample` is called once per finished sample
/// (for a progress bar). No free samples give P_R = 0 everywhere.
pub fn robot_prior(
    robot: &Robot,
    obstacles: &[crate::ir::Obstacle],
    grid: &Grid,
    on_sample: &(dyn Fn() + Sync),
) -> Vec<f64> {
    let contacts = sample_contacts(robot, obstacles);
    let mounts = mounting_shapes(robot, obstacles);
    let samples = contacts.free_configs();
    let weights = contacts.free_weights();
    // The dropped samples are done too, as far as a progress bar goes.
    for _ in samples.len()..contacts.collisions.len() {
        on_sample();
    }
    let n_cells = grid.n_cells();
    if samples.is_empty() || n_cells == 0 || weights.iter().sum::<u64>() == 0 {
        return vec![0.0; n_cells];
    }
    let chunk = samples
        .len()
        .div_ceil(rayon::current_num_threads().max(1) * 4)
        .max(1);
    let counts = samples
        .par_chunks(chunk)
        .zip(weights.par_chunks(chunk))
        .map(|(configs, weights)| {
            let mut counts = vec![0u64; n_cells];
            // The last sample that counted each cell, so a cell inside two
            // bodies of one configuration counts once.
            let mut stamp = vec![u32::MAX; n_cells];
            for (k, (q, &weight)) in configs.iter().zip(weights).enumerate() {
                let bodies = bodies_of_configuration(robot, q);
                for (shape, fastened) in bodies.iter().zip(&contacts.fastened) {
                    let Some(shape) = shape else { continue };
                    for_each_cell_inside(grid, shape, |cell| {
                        // A fastened body inside its mounting obstacle is
                        // the obstacle there, not robot.
                        if *fastened && mounts.iter().any(|m| contains(m, grid.centre(cell))) {
                            return;
                        }
                        if stamp[cell] != k as u32 {
                            stamp[cell] = k as u32;
                            counts[cell] += weight;
                        }
                    });
                }
                on_sample();
            }
            counts
        })
        .reduce_with(|mut a, b| {
            a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
            a
        })
        .unwrap_or_else(|| vec![0; n_cells]);
    let n = weights.iter().sum::<u64>() as f64;
    counts.into_iter().map(|c| c as f64 / n).collect()
}

/// `robot_prior` of several robots, whose bodies are independent: P_R is
/// `1 - prod(1 - P_R,k)` per cell. With one robot this is `robot_prior`,
/// bit for bit.
pub fn robots_prior(
    robots: &[Robot],
    obstacles: &[crate::ir::Obstacle],
    grid: &Grid,
    on_sample: &(dyn Fn() + Sync),
) -> Vec<f64> {
    match robots {
        [] => vec![0.0; grid.n_cells()],
        [robot] => robot_prior(robot, obstacles, grid, on_sample),
        _ => {
            let mut free = vec![1.0; grid.n_cells()];
            for robot in robots {
                let p = robot_prior(robot, obstacles, grid, on_sample);
                free.iter_mut().zip(&p).for_each(|(f, p)| *f *= 1.0 - p);
            }
            free.into_iter().map(|f| 1.0 - f).collect()
        }
    }
}

/// Lattice points per cell along each axis for the consistent model's
/// P_R: the centres of the cell's 3 x 3 x 3 sub-cubes.
const LATTICE: usize = 3;

/// The consistent model's robot prior: per cell its volume share inside
/// the robot, and the cost weight [24] taken point by point.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotVolume {
    /// P_R as a volume share: the mean, over the sampled configurations and
    /// the cell's 27 lattice points (the centres of its 3 x 3 x 3
    /// sub-cubes), of "the point is inside some padded body". A cell the
    /// robot fills in every configuration is exactly 1.
    pub p_robot: Vec<f64>,
    /// The weight [24] of the cell: the mean over its lattice points of the
    /// point's P_R where that is at most `1 - eps`, else 0. Taking the rule
    /// point by point keeps the always-occupied core of a link out of the
    /// weight even in the cells it only partly fills.
    pub weight: Vec<f64>,
    /// The robot's attenuation mu_R of the cell, 1/m: the mean over its
    /// lattice points of the point's `-ln(1 - P_R) / thickness`, infinite
    /// when some point is inside the robot in every configuration (a part
    /// that never moves blocks like a wall, whatever share of the cell it
    /// fills).
    pub mu_robot: Vec<f64>,
}

/// P_R per cell as a volume share, and its weight [24] (see
/// `RobotVolume`). The centre test of `robot_prior` makes a link thinner
/// than two cells either vanish or fill whole cells, depending on where
/// the grid's nodes fall; the lattice measures the share.
///
/// The count is exact for the lattice and cheap: every body but a mesh is
/// convex, so each lattice row (a line along x) meets it in one interval
/// (`raycast::ray_interval`), and a mesh's solid is looked up point by
/// point along the row (`row_intervals`); the rows of one configuration are merged over
/// its bodies (a point inside two bodies counts once). Layers of cells are
/// counted in parallel, each over every sample, so no reduction crosses
/// threads: the same bits for any thread count. `on_layer` is called once
/// per finished layer of cells (z).
pub fn robot_prior_volume(
    robot: &Robot,
    obstacles: &[crate::ir::Obstacle],
    grid: &Grid,
    eps: f64,
    on_layer: &(dyn Fn() + Sync),
) -> RobotVolume {
    robots_prior_volume(std::slice::from_ref(robot), obstacles, grid, eps, on_layer)
}

/// One robot's samples ready for counting: per free sample its bodies
/// (each with whether it is fastened), their bounding boxes and its
/// weight.
struct Prepared {
    bodies: Vec<Vec<(Shape, bool)>>,
    boxes: Vec<Vec<(Vec3, Vec3)>>,
    weights: Vec<u64>,
    total_weight: u64,
    mounts: Vec<Shape>,
    thickness_m: f64,
}

impl Prepared {
    fn of(robot: &Robot, obstacles: &[crate::ir::Obstacle]) -> Option<Prepared> {
        // As `robot_prior`: only the collision-free samples count, and a
        // fastened body's part inside its mounting obstacle is the
        // obstacle's.
        let contacts = sample_contacts(robot, obstacles);
        let samples = contacts.free_configs();
        let weights = contacts.free_weights();
        // No free sample, or only samples of no weight: nothing counts.
        if samples.is_empty() || weights.iter().sum::<u64>() == 0 {
            return None;
        }
        let bodies: Vec<Vec<(Shape, bool)>> = samples
            .iter()
            .map(|q| {
                bodies_of_configuration(robot, q)
                    .into_iter()
                    .zip(&contacts.fastened)
                    .filter_map(|(shape, &fastened)| shape.map(|s| (s, fastened)))
                    .collect()
            })
            .collect();
        let boxes = bodies
            .iter()
            .map(|shapes| shapes.iter().map(|(s, _)| bounding_box(s)).collect())
            .collect();
        Some(Prepared {
            bodies,
            boxes,
            total_weight: weights.iter().sum(),
            weights,
            mounts: mounting_shapes(robot, obstacles)
                .into_iter()
                .cloned()
                .collect(),
            thickness_m: robot.thickness_m,
        })
    }

    /// The weighted counts of the 27 lattice points of every cell of
    /// layer `iz` inside the robot.
    fn count(
        &self,
        grid: &Grid,
        iz: usize,
        plane: usize,
        intervals: &mut Vec<(f64, f64)>,
    ) -> Vec<u64> {
        let points = LATTICE * LATTICE * LATTICE;
        let mut counts = vec![0u64; plane * points];
        for ((shapes, shape_boxes), &weight) in
            self.bodies.iter().zip(&self.boxes).zip(&self.weights)
        {
            count_layer(
                grid,
                iz,
                shapes,
                shape_boxes,
                &self.mounts,
                weight,
                intervals,
                &mut counts,
            );
        }
        counts
    }
}

/// `robot_prior_volume` of several robots, whose bodies are independent:
/// at each lattice point P_R is `1 - prod(1 - P_R,k)` and the
/// attenuations add (`sum of -ln(1 - P_R,k) / thickness_k`); the weight
/// [24] is taken of the combined P_R, point by point. With one robot this
/// is `robot_prior_volume`, bit for bit. A robot without a free sample
/// adds nothing.
pub fn robots_prior_volume(
    robots: &[Robot],
    obstacles: &[crate::ir::Obstacle],
    grid: &Grid,
    eps: f64,
    on_layer: &(dyn Fn() + Sync),
) -> RobotVolume {
    let prepared: Vec<Prepared> = robots
        .iter()
        .filter_map(|r| Prepared::of(r, obstacles))
        .collect();
    let n_cells = grid.n_cells();
    let mut volume = RobotVolume {
        p_robot: vec![0.0; n_cells],
        weight: vec![0.0; n_cells],
        mu_robot: vec![0.0; n_cells],
    };
    let plane = grid.dims[0] * grid.dims[1];
    if prepared.is_empty() || n_cells == 0 || plane == 0 {
        return volume;
    }
    let weight_limit = 1.0 - eps;
    let points = LATTICE * LATTICE * LATTICE;
    volume
        .p_robot
        .par_chunks_mut(plane)
        .zip(volume.weight.par_chunks_mut(plane))
        .zip(volume.mu_robot.par_chunks_mut(plane))
        .enumerate()
        .for_each(|(iz, ((p_layer, w_layer), mu_layer))| {
            let mut intervals = Vec::new();
            // counts[k][offset * 27 + point] over robot k's samples.
            let counts: Vec<Vec<u64>> = prepared
                .iter()
                .map(|r| r.count(grid, iz, plane, &mut intervals))
                .collect();
            for (offset, ((p, w), mu)) in p_layer
                .iter_mut()
                .zip(w_layer.iter_mut())
                .zip(mu_layer.iter_mut())
                .enumerate()
            {
                let cell = |k: usize| &counts[k][offset * points..(offset + 1) * points];
                if let [r] = prepared.as_slice() {
                    // One robot: the plain frequencies.
                    let cell = cell(0);
                    let n = r.total_weight as f64;
                    let total: u64 = cell.iter().sum();
                    *p = if total == points as u64 * r.total_weight {
                        1.0
                    } else {
                        total as f64 / (points as f64 * n)
                    };
                    let mut weight = 0.0;
                    let mut attenuation = 0.0;
                    for &c in cell {
                        let p_point = c as f64 / n;
                        if p_point <= weight_limit {
                            weight += p_point;
                        }
                        attenuation += super::obstacle::attenuation(p_point, r.thickness_m);
                    }
                    *w = weight / points as f64;
                    *mu = attenuation / points as f64;
                    continue;
                }
                let (mut share, mut weight, mut attenuation) = (0.0, 0.0, 0.0);
                for point in 0..points {
                    let mut free = 1.0;
                    for (k, r) in prepared.iter().enumerate() {
                        let c = cell(k)[point];
                        let p_point = if c == r.total_weight {
                            1.0
                        } else {
                            c as f64 / r.total_weight as f64
                        };
                        free *= 1.0 - p_point;
                        attenuation += super::obstacle::attenuation(p_point, r.thickness_m);
                    }
                    let p_point = 1.0 - free;
                    share += p_point;
                    if p_point <= weight_limit {
                        weight += p_point;
                    }
                }
                *p = share / points as f64;
                *w = weight / points as f64;
                *mu = attenuation / points as f64;
            }
            on_layer();
        });
    volume
}

/// Adds `weight` to `counts` (27 per cell of layer `iz`, lattice point
/// `n = i + 3 j + 9 k` of its sub-cubes along x, y, z) one for every
/// lattice point of the layer inside the union of `shapes` (one
/// configuration). Each
/// lattice row is handled by the first shape whose bounding box holds it,
/// which gathers the row's intervals with that shape and every later one.
#[allow(clippy::too_many_arguments)]
fn count_layer(
    grid: &Grid,
    iz: usize,
    shapes: &[(Shape, bool)],
    boxes: &[(Vec3, Vec3)],
    mounts: &[Shape],
    weight: u64,
    intervals: &mut Vec<(f64, f64)>,
    counts: &mut [u64],
) {
    let holds_row =
        |b: &(Vec3, Vec3), y: f64, z: f64| b.0[1] <= y && y <= b.1[1] && b.0[2] <= z && z <= b.1[2];
    let nx = grid.dims[0];
    let n_lattice_x = nx * LATTICE;
    let layer = (iz * LATTICE, iz * LATTICE + LATTICE - 1);
    for (first, (lo, hi)) in boxes.iter().enumerate() {
        let (Some((ky0, ky1)), Some((kz0, kz1))) = (
            lattice_range(grid, 1, lo[1], hi[1]),
            lattice_range(grid, 2, lo[2], hi[2]),
        ) else {
            continue;
        };
        let (kz0, kz1) = (kz0.max(layer.0), kz1.min(layer.1));
        for kz in kz0..=kz1 {
            let z = lattice_coordinate(grid, 2, kz);
            for ky in ky0..=ky1 {
                let y = lattice_coordinate(grid, 1, ky);
                if !holds_row(&boxes[first], y, z)
                    || boxes[..first].iter().any(|b| holds_row(b, y, z))
                {
                    continue;
                }
                intervals.clear();
                for ((shape, fastened), bbox) in shapes[first..].iter().zip(&boxes[first..]) {
                    if !*fastened {
                        row_intervals(grid, shape, Some(bbox), y, z, intervals);
                        continue;
                    }
                    // The part outside every mounting obstacle.
                    let mut pieces = Vec::new();
                    row_intervals(grid, shape, Some(bbox), y, z, &mut pieces);
                    let mut cuts = Vec::new();
                    for mount in mounts {
                        row_intervals(grid, mount, None, y, z, &mut cuts);
                    }
                    for &(c, d) in &cuts {
                        // [a, b] less [c, d]: what lies before c and after d.
                        pieces = pieces
                            .into_iter()
                            .flat_map(|(a, b)| {
                                let before = (a < c).then_some((a, b.min(c)));
                                let after = (d < b).then_some((a.max(d), b));
                                before.into_iter().chain(after)
                            })
                            .collect();
                    }
                    intervals.extend(pieces);
                }
                if intervals.is_empty() {
                    continue;
                }
                intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
                let row_cell = nx * (ky / LATTICE);
                let sub = LATTICE * (ky % LATTICE) + LATTICE * LATTICE * (kz % LATTICE);
                let mut next_k = 0usize;
                let mut flush = |(a, b): (f64, f64), next_k: &mut usize| {
                    let Some((k_lo, k_hi)) = lattice_range(grid, 0, a, b) else {
                        return;
                    };
                    for k in k_lo.max(*next_k)..=k_hi.min(n_lattice_x - 1) {
                        let x = lattice_coordinate(grid, 0, k);
                        if a <= x && x <= b {
                            let offset = row_cell + k / LATTICE;
                            counts[offset * LATTICE * LATTICE * LATTICE + sub + k % LATTICE] +=
                                weight;
                            *next_k = k + 1;
                        }
                    }
                };
                // Merge the intervals; each lattice point counts once.
                let mut current: Option<(f64, f64)> = None;
                for &(a, b) in intervals.iter() {
                    current = match current {
                        Some((ca, cb)) if a <= cb => Some((ca, cb.max(b))),
                        Some(done) => {
                            flush(done, &mut next_k);
                            Some((a, b))
                        }
                        None => Some((a, b)),
                    };
                }
                if let Some(done) = current {
                    flush(done, &mut next_k);
                }
            }
        }
    }
}

/// Pushes the intervals of x where the lattice row `(y, z)` (a line
/// along x) is inside `shape`: the one exact interval of a convex shape;
/// for a mesh, the runs of the row's lattice points inside its solid,
/// each from half a lattice step before its first point to half a step
/// after its last (so that `count_layer` counts exactly those points, and
/// a run cut out of a fastened body removes exactly them).
/// `bbox` is the shape's bounding box when the caller has it.
fn row_intervals(
    grid: &Grid,
    shape: &Shape,
    bbox: Option<&(Vec3, Vec3)>,
    y: f64,
    z: f64,
    out: &mut Vec<(f64, f64)>,
) {
    let Shape::Mesh {
        solid,
        rotation,
        translation_m,
    } = shape
    else {
        if let Some(i) = super::raycast::ray_interval(shape, [0.0, y, z], [1.0, 0.0, 0.0]) {
            out.push((i.t_in, i.t_out));
        }
        return;
    };
    let (lo, hi) = bbox.copied().unwrap_or_else(|| bounding_box(shape));
    let Some((k0, k1)) = lattice_range(grid, 0, lo[0], hi[0]) else {
        return;
    };
    // The row in the mesh's frame: the local point of x is base + x * dx.
    let base = super::geom::mat_t_vec(rotation, sub([0.0, y, z], *translation_m));
    let dx = super::geom::mat_t_vec(rotation, [1.0, 0.0, 0.0]);
    let half = 0.5 * grid.cell_m / LATTICE as f64;
    let mut run: Option<(f64, f64)> = None;
    for k in k0..=k1 {
        let x = lattice_coordinate(grid, 0, k);
        let local = [
            base[0] + x * dx[0],
            base[1] + x * dx[1],
            base[2] + x * dx[2],
        ];
        if solid.contains_local(local) {
            run = Some(run.map_or((x, x), |(a, _)| (a, x)));
        } else if let Some((a, b)) = run.take() {
            out.push((a - half, b + half));
        }
    }
    out.extend(run.map(|(a, b)| (a - half, b + half)));
}

/// The lattice coordinate `k` along axis `a`: the point `(k mod 3) - 1`
/// thirds of a cell from the centre of cell `k / 3`.
fn lattice_coordinate(grid: &Grid, a: usize, k: usize) -> f64 {
    let step = grid.cell_m / LATTICE as f64;
    grid.origin_m[a] + (k / LATTICE) as f64 * grid.cell_m + ((k % LATTICE) as f64 - 1.0) * step
}

/// The range of lattice indices along axis `a` whose coordinates may lie in
/// `[lo, hi]` (one index of slack on each side; the exact test decides).
fn lattice_range(grid: &Grid, a: usize, lo: f64, hi: f64) -> Option<(usize, usize)> {
    let n = grid.dims[a] * LATTICE;
    if n == 0 || lo.is_nan() || hi.is_nan() || lo > hi {
        return None;
    }
    let step = grid.cell_m / LATTICE as f64;
    let first = grid.origin_m[a] - step;
    let k_lo = ((lo - first) / step).floor() - 1.0;
    let k_hi = ((hi - first) / step).ceil() + 1.0;
    if k_hi < 0.0 || k_lo > (n - 1) as f64 {
        return None;
    }
    Some((k_lo.max(0.0) as usize, k_hi.min((n - 1) as f64) as usize))
}
