//! On-line collision check: rendering by exact ray casting. Per sensor, the
//! obstacle map of a snapshot (O_PM / O_DM, with the robot's own pixels
//! omitted) and the manipulator maps M_PM(q) / M_DM(q) of one configuration.
//!
//! Only each pixel's central ray is cast (docs/model.md section 3: pixel centres
//! at `+0.5`), against only the shapes whose projected bounding box covers
//! the pixel. Pixels are independent, so the maps have the same bits for any
//! number of threads.

use super::raycast::Castable;
use super::{NEVER, SensorView};
use crate::ir::{SensorKind, Shape};
use crate::lower::shape::bounding_box;
use rayon::prelude::*;

/// A half-open rectangle of pixels `u0..u1` x `v0..v1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct PixelBox {
    pub u0: u32,
    pub v0: u32,
    pub u1: u32,
    pub v1: u32,
}

impl PixelBox {
    pub fn is_empty(&self) -> bool {
        self.u0 >= self.u1 || self.v0 >= self.v1
    }

    pub fn full(view: &SensorView) -> Self {
        PixelBox {
            u0: 0,
            v0: 0,
            u1: view.width_px,
            v1: view.height_px,
        }
    }

    pub fn contains(&self, u: u32, v: u32) -> bool {
        self.u0 <= u && u < self.u1 && self.v0 <= v && v < self.v1
    }

    pub fn union(self, other: PixelBox) -> PixelBox {
        if self.is_empty() {
            return other;
        }
        if other.is_empty() {
            return self;
        }
        PixelBox {
            u0: self.u0.min(other.u0),
            v0: self.v0.min(other.v0),
            u1: self.u1.max(other.u1),
            v1: self.v1.max(other.v1),
        }
    }

    pub fn intersects(&self, other: &PixelBox) -> bool {
        !self.is_empty()
            && !other.is_empty()
            && self.u0 < other.u1
            && other.u0 < self.u1
            && self.v0 < other.v1
            && other.v0 < self.v1
    }
}

/// The pixels whose central ray may meet `shape`: the projection of the
/// corners of its world bounding box (a convex set in front of the sensor
/// projects into the hull of its corners' images), widened by one pixel.
/// The whole image when the box reaches behind the sensor, and for
/// scanners and curtains; empty when it is wholly behind.
pub fn pixel_box(view: &SensorView, shape: &Shape) -> PixelBox {
    if view.pose.projection.k().is_none() {
        // A scanner's or a curtain's few thousand beams are all tried.
        return PixelBox::full(view);
    }
    let (lo, hi) = bounding_box(shape);
    let mut u_range = (f64::INFINITY, f64::NEG_INFINITY);
    let mut v_range = (f64::INFINITY, f64::NEG_INFINITY);
    let mut behind = 0;
    for corner in 0..8 {
        let point = [
            if corner & 1 == 0 { lo[0] } else { hi[0] },
            if corner & 2 == 0 { lo[1] } else { hi[1] },
            if corner & 4 == 0 { lo[2] } else { hi[2] },
        ];
        match view.project(point) {
            Some((u, v, _)) if u.is_finite() && v.is_finite() => {
                u_range = (u_range.0.min(u), u_range.1.max(u));
                v_range = (v_range.0.min(v), v_range.1.max(v));
            }
            _ => behind += 1,
        }
    }
    if behind == 8 {
        // Is the whole box behind the focal plane, or did it fail to project
        // for another reason (non-finite numbers)? Either way no ray of the
        // image can be sure to miss it unless every corner is strictly behind.
        let all_behind = (0..8).all(|corner| {
            let point = [
                if corner & 1 == 0 { lo[0] } else { hi[0] },
                if corner & 2 == 0 { lo[1] } else { hi[1] },
                if corner & 4 == 0 { lo[2] } else { hi[2] },
            ];
            let p = crate::lower::geom::mat_t_vec(
                &view.pose.rotation,
                crate::lower::geom::sub(point, view.pose.position_m),
            );
            p[2] < 0.0
        });
        return if all_behind {
            PixelBox::default()
        } else {
            PixelBox::full(view)
        };
    }
    if behind > 0 {
        return PixelBox::full(view);
    }
    let clamp = |x: f64, limit: u32| x.clamp(0.0, limit as f64) as u32;
    // Pixel u's centre is u + 0.5: the pixels with centres in [a, b] are
    // ceil(a - 0.5) ..= floor(b - 0.5); one pixel of slack on each side.
    PixelBox {
        u0: clamp((u_range.0 - 0.5).ceil() - 1.0, view.width_px),
        u1: clamp((u_range.1 - 0.5).floor() + 2.0, view.width_px),
        v0: clamp((v_range.0 - 0.5).ceil() - 1.0, view.height_px),
        v1: clamp((v_range.1 - 0.5).floor() + 2.0, view.height_px),
    }
}

/// What the nearest surface on a pixel's ray belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[repr(u8)]
pub enum Seen {
    /// No surface within the depth window's far end.
    Nothing = 0,
    /// A static obstacle of the scenario (a wall).
    Static = 1,
    /// The human of the snapshot.
    Human = 2,
    /// The robot at q_now: the pixel is omitted from the check.
    Robot = 3,
}

/// The shapes a snapshot shows, in world coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    pub static_shapes: Vec<Shape>,
    /// Per static shape: an obstacle the robot is `mounted on` (missing
    /// entries: not one).
    pub mounting: Vec<bool>,
    pub human: Vec<Shape>,
    /// The robot's bodies at q_now (padding included).
    pub robot_now: Vec<Shape>,
}

/// One sensor's obstacle map of a snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleMap {
    pub width_px: u32,
    pub height_px: u32,
    pub kind: SensorKind,
    /// Row-major, `v * width + u`: what the nearest surface is.
    pub seen: Vec<Seen>,
    /// The depth of the nearest surface, `f32::INFINITY` when there is none
    /// before the far end of the window.
    pub surface_m: Vec<f32>,
    /// The comparison codes: where the pixel's pseudo obstacle starts along
    /// the ray (0: the whole ray; `NEVER` on omitted and empty pixels).
    pub codes: Vec<u16>,
    /// The box of the pixels whose code is not `NEVER` (empty if none): a
    /// manipulator map outside it cannot be flagged.
    pub active: PixelBox,
    /// Whether the sensor may clear a configuration in fusion [5]: a
    /// camera, which sees the robot whole when the placement keeps it in
    /// view; not a scanner or a light curtain, which sees only the thin
    /// sheet of it that crosses its planes and so could clear an arm that
    /// swings above them.
    pub witness: bool,
}

impl ObstacleMap {
    /// O_PM: the pixel shows the human (presence sensors), or any surface
    /// nearer than the far end of the range (depth sensors), before omission.
    /// (A presence pixel that shows a wall is not set, but the ray behind
    /// the wall is still pseudo obstacle: see `codes`.)
    pub fn presence(&self, pixel: usize) -> bool {
        match self.kind {
            SensorKind::Presence => self.seen[pixel] == Seen::Human,
            SensorKind::Depth => self.seen[pixel] != Seen::Nothing,
        }
    }

    /// Whether the pixel is scanned by the check (the robot at q_now is not
    /// what it shows).
    pub fn kept(&self, pixel: usize) -> bool {
        self.seen[pixel] != Seen::Robot
    }

    /// Pixels omitted because they show the robot (the variable dark area).
    pub fn n_omitted(&self) -> usize {
        self.seen.iter().filter(|&&s| s == Seen::Robot).count()
    }
}

/// The shapes of `shapes` whose pixel boxes hold row `v`, as indices.
fn shapes_on_row(boxes: &[PixelBox], v: u32, out: &mut Vec<usize>) {
    out.clear();
    out.extend(
        boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| !b.is_empty() && b.v0 <= v && v < b.v1)
            .map(|(i, _)| i),
    );
}

/// The obstacle map of `scene` for one sensor. The nearest surface along
/// each central ray decides the pixel; on a tie the human wins over a wall,
/// and both over the robot, so that an exact contact is never hidden. The
/// code of a pixel is where its pseudo obstacle starts along the ray: the
/// part of the ray that the sensor cannot vouch for is free of obstacles.
///
/// - The human, nearest: a depth sensor measures its depth (rounded down to
///   the resolution); a presence sensor only knows that something is on the
///   ray, so the whole ray is pseudo obstacle (code 0).
/// - A static obstacle, nearest: the sensor cannot see behind it, so the
///   pseudo obstacle starts at its depth, for a presence sensor as for a
///   depth sensor (background subtraction removes the wall from O_PM, not
///   the unknown space behind it). For an obstacle the robot is `mounted
///   on` it starts one bin deeper, so that the robot resting on its surface
///   is not flagged (a fastened body is cut at the surface, see
///   `BodyRays::depth`); a link more than one bin inside it still is.
/// - A surface nearer than `rho_min` gives `rho_min` (the sensor is blind
///   behind it, so the whole window counts as occluded); an empty ray
///   (nothing before `rho_max`) never flags.
/// - Pixels whose nearest surface is the robot at q_now are omitted.
pub fn obstacle_map(view: &SensorView, scene: &Scene) -> ObstacleMap {
    obstacle_map_over(view, scene, &static_layer(view, scene))
}

/// The nearest static surface on every pixel's central ray (infinity where
/// there is none before the window's far end), and whether it belongs to an
/// obstacle the robot is mounted on. Walls do not move and the sensors are
/// fixed, so an on-line loop computes this once per placement and renders
/// each snapshot over it with `obstacle_map_over`.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticLayer {
    pub depth_m: Vec<f64>,
    /// The nearest static surface is a mounting obstacle's (on an exact tie
    /// with another obstacle, the other wins).
    pub mounting: Vec<bool>,
}

/// The static layer of `scene.static_shapes` (the rest of the scene is
/// ignored).
pub fn static_layer(view: &SensorView, scene: &Scene) -> StaticLayer {
    let static_shapes = &scene.static_shapes;
    let is_mounting = |i: usize| scene.mounting.get(i).copied().unwrap_or(false);
    let castables: Vec<Castable> = static_shapes.iter().map(Castable::new).collect();
    let boxes = boxes_of(view, static_shapes);
    let width = view.width_px as usize;
    let n = view.n_pixels();
    let (mut depth_m, mut mounting) = (vec![f64::INFINITY; n], vec![false; n]);
    depth_m
        .par_chunks_mut(width)
        .zip(mounting.par_chunks_mut(width))
        .enumerate()
        .for_each_init(Vec::new, |on_row, (v, (row, mounting_row))| {
            let v = v as u32;
            shapes_on_row(&boxes, v, on_row);
            if on_row.is_empty() {
                return;
            }
            let rays = view.row_rays(v);
            for (u, (depth, mount)) in row.iter_mut().zip(mounting_row.iter_mut()).enumerate() {
                let u = u as u32;
                if !on_row.iter().any(|&i| boxes[i].contains(u, v)) {
                    continue;
                }
                let Some((origin, dir)) = rays.ray(u) else {
                    continue;
                };
                for &i in on_row.iter() {
                    if boxes[i].contains(u, v)
                        && let Some(hit) =
                            castables[i].interval(origin, dir).and_then(|h| h.forward())
                        && hit.t_in < view.range_max_m
                        && (hit.t_in < *depth || (hit.t_in == *depth && !is_mounting(i)))
                    {
                        *depth = hit.t_in;
                        *mount = is_mounting(i);
                    }
                }
            }
        });
    StaticLayer { depth_m, mounting }
}

/// Which of two surfaces at the same depth a pixel shows: the human over a
/// wall over the robot, so that an exact contact is never hidden.
fn priority(class: Seen) -> u8 {
    match class {
        Seen::Human => 3,
        Seen::Static => 2,
        Seen::Robot => 1,
        Seen::Nothing => 0,
    }
}

/// The obstacle map of the snapshot's moving shapes (the human, the robot
/// at q_now; `scene.static_shapes` is ignored) over a precomputed static
/// layer. The same map as `obstacle_map` of the whole scene.
pub fn obstacle_map_over(view: &SensorView, scene: &Scene, layer: &StaticLayer) -> ObstacleMap {
    let classes: Vec<(Seen, Castable)> = scene
        .human
        .iter()
        .map(|s| (Seen::Human, Castable::new(s)))
        .chain(
            scene
                .robot_now
                .iter()
                .map(|s| (Seen::Robot, Castable::new(s))),
        )
        .collect();
    let boxes: Vec<PixelBox> = classes
        .iter()
        .map(|(_, c)| pixel_box(view, &c.shape))
        .collect();
    let width = view.width_px as usize;
    let n = view.n_pixels();
    let (mut seen, mut surface_m, mut codes) = (
        vec![Seen::Nothing; n],
        vec![f32::INFINITY; n],
        vec![NEVER; n],
    );
    // Rows are independent; each returns the u-range of its pixels with a
    // code, and the box is the min/max over rows (order-independent).
    let active = seen
        .par_chunks_mut(width)
        .zip(surface_m.par_chunks_mut(width))
        .zip(codes.par_chunks_mut(width))
        .zip(layer.depth_m.par_chunks(width))
        .zip(layer.mounting.par_chunks(width))
        .enumerate()
        .map_init(
            Vec::new,
            |on_row, (v, ((((seen_row, surface_row), code_row), static_row), mounting_row))| {
                let v = v as u32;
                shapes_on_row(&boxes, v, on_row);
                let rays = view.row_rays(v);
                let mut row_active = PixelBox::default();
                for u in 0..width {
                    let u32_u = u as u32;
                    let static_depth = static_row.get(u).copied().unwrap_or(f64::INFINITY);
                    let mut best = if static_depth < view.range_max_m {
                        (Seen::Static, static_depth)
                    } else {
                        (Seen::Nothing, view.range_max_m)
                    };
                    // The ray is computed only for pixels some box holds.
                    if on_row.iter().any(|&i| boxes[i].contains(u32_u, v))
                        && let Some((origin, dir)) = rays.ray(u32_u)
                    {
                        for &i in on_row.iter() {
                            if !boxes[i].contains(u32_u, v) {
                                continue;
                            }
                            let Some(hit) =
                                classes[i].1.interval(origin, dir).and_then(|h| h.forward())
                            else {
                                continue;
                            };
                            let class = classes[i].0;
                            if hit.t_in < best.1
                                || (hit.t_in == best.1 && priority(class) > priority(best.0))
                            {
                                best = (class, hit.t_in);
                            }
                        }
                    }
                    let (class, depth) = best;
                    if class == Seen::Nothing {
                        continue;
                    }
                    let code = match (view.kind, class) {
                        (_, Seen::Nothing | Seen::Robot) => NEVER,
                        (SensorKind::Presence, Seen::Human) => 0,
                        // Behind a mounting surface, one bin deeper (the
                        // robot resting on it is not a collision).
                        (_, Seen::Static) if mounting_row.get(u).copied().unwrap_or(false) => view
                            .depth_code(depth)
                            .max(1)
                            .saturating_add(1)
                            .min(NEVER - 1),
                        // A surface before rho_min is reported at rho_min: code 1.
                        _ => view.depth_code(depth).max(1),
                    };
                    seen_row[u] = class;
                    surface_row[u] = depth as f32;
                    code_row[u] = code;
                    if code != NEVER {
                        row_active = row_active.union(PixelBox {
                            u0: u32_u,
                            v0: v,
                            u1: u32_u + 1,
                            v1: v + 1,
                        });
                    }
                }
                row_active
            },
        )
        .reduce(PixelBox::default, PixelBox::union);
    ObstacleMap {
        width_px: view.width_px,
        height_px: view.height_px,
        kind: view.kind,
        seen,
        surface_m,
        codes,
        active,
        witness: view.pose.projection.k().is_some(),
    }
}

/// The robot's bodies at one configuration, ready to cast the rays of one
/// sensor: each body with its pixel box and whether it is fastened to a
/// mounting obstacle, and the mounting obstacles (see `RobotModel`).
pub struct BodyRays {
    shapes: Vec<Castable>,
    boxes: Vec<PixelBox>,
    fastened: Vec<bool>,
    mounts: Vec<Castable>,
    mount_boxes: Vec<PixelBox>,
}

impl BodyRays {
    /// `fastened[i]` says whether `shapes[i]` is fastened (missing entries:
    /// not fastened); `mounts` are the mounting obstacles' shapes.
    pub fn new(view: &SensorView, shapes: &[Shape], fastened: &[bool], mounts: &[Shape]) -> Self {
        let fastened: Vec<bool> = (0..shapes.len())
            .map(|i| fastened.get(i).copied().unwrap_or(false))
            .collect();
        let any_fastened = fastened.iter().any(|&f| f);
        let mounts: &[Shape] = if any_fastened { mounts } else { &[] };
        BodyRays {
            boxes: boxes_of(view, shapes),
            shapes: shapes.iter().map(Castable::new).collect(),
            fastened,
            mount_boxes: boxes_of(view, mounts),
            mounts: mounts.iter().map(Castable::new).collect(),
        }
    }

    /// The pixels any body may cover.
    pub fn reach(&self) -> PixelBox {
        self.boxes
            .iter()
            .fold(PixelBox::default(), |acc, b| acc.union(*b))
    }

    /// The bodies whose pixel boxes hold row `v`.
    pub fn on_row(&self, v: u32, out: &mut Vec<usize>) {
        shapes_on_row(&self.boxes, v, out)
    }

    /// M_DM of one pixel: the largest depth of the robot body on the ray
    /// within the depth window, `None` when the ray does not meet the body
    /// there (M_PM false). A body that crosses the window's far end counts
    /// up to it. A fastened body is cut where the ray enters a mounting
    /// obstacle that the body meets on this ray: its part inside and beyond
    /// is the mounting, not robot. `on_row` is from `on_row(v)`.
    #[inline]
    pub fn depth(
        &self,
        view: &SensorView,
        on_row: &[usize],
        rays: &super::RowRays<'_>,
        u: u32,
        v: u32,
    ) -> Option<f64> {
        if !on_row.iter().any(|&i| self.boxes[i].contains(u, v)) {
            return None;
        }
        let (origin, dir) = rays.ray(u)?;
        let mut deepest: Option<f64> = None;
        for &i in on_row {
            if !self.boxes[i].contains(u, v) {
                continue;
            }
            let Some(hit) = self.shapes[i]
                .interval(origin, dir)
                .and_then(|h| h.forward())
            else {
                continue;
            };
            let mut t_out = hit.t_out;
            if self.fastened[i] {
                let mut cut = false;
                for (m, mount) in self.mounts.iter().enumerate() {
                    if !self.mount_boxes[m].contains(u, v) {
                        continue;
                    }
                    if let Some(inside) = mount.interval(origin, dir).and_then(|h| h.forward())
                        && inside.t_in <= hit.t_out
                        && inside.t_out >= hit.t_in
                    {
                        t_out = t_out.min(inside.t_in);
                        cut = true;
                    }
                }
                // Entering the mounting where it enters the body (or
                // before): nothing of the body is in front of it.
                if cut && !(t_out > hit.t_in) {
                    continue;
                }
            }
            if t_out < view.range_min_m || hit.t_in >= view.range_max_m {
                continue;
            }
            let depth = t_out.min(view.range_max_m);
            deepest = Some(deepest.map_or(depth, |d: f64| d.max(depth)));
        }
        deepest
    }
}

/// The full-image manipulator maps of one configuration (M_PM is
/// `depth_m[p] > 0`; M_DM is `depth_m[p]`, 0 where the ray misses), for
/// images and tests. The check itself uses `maps::CompactMap`.
#[derive(Debug, Clone, PartialEq)]
pub struct ManipulatorMap {
    pub width_px: u32,
    pub height_px: u32,
    pub depth_m: Vec<f32>,
}

impl ManipulatorMap {
    pub fn hit(&self, pixel: usize) -> bool {
        self.depth_m[pixel] > 0.0
    }
}

/// M_PM / M_DM of the robot bodies `shapes` (world coordinates, one
/// configuration, none fastened) for one sensor.
pub fn manipulator_map(view: &SensorView, shapes: &[Shape]) -> ManipulatorMap {
    manipulator_map_of(view, &BodyRays::new(view, shapes, &[], &[]))
}

/// M_PM / M_DM of prepared bodies (fastened ones cut at their mounting).
pub fn manipulator_map_of(view: &SensorView, bodies: &BodyRays) -> ManipulatorMap {
    let width = view.width_px as usize;
    let mut depth_m = vec![0.0f32; view.n_pixels()];
    depth_m
        .par_chunks_mut(width)
        .enumerate()
        .for_each_init(Vec::new, |on_row, (v, row)| {
            bodies.on_row(v as u32, on_row);
            let rays = view.row_rays(v as u32);
            for (u, d) in row.iter_mut().enumerate() {
                if let Some(depth) = bodies.depth(view, on_row, &rays, u as u32, v as u32) {
                    // A hit at depth 0 (the focal centre inside the body)
                    // still has to read as a hit.
                    *d = (depth as f32).max(f32::MIN_POSITIVE);
                }
            }
        });
    ManipulatorMap {
        width_px: view.width_px,
        height_px: view.height_px,
        depth_m,
    }
}

/// The pixel boxes of a set of shapes.
pub(crate) fn boxes_of(view: &SensorView, shapes: &[Shape]) -> Vec<PixelBox> {
    shapes.iter().map(|s| pixel_box(view, s)).collect()
}
