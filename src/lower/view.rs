//! Stage 3 (lower): the fraction of each cell's volume that a sensor views
//! at one pose, f_s(C) in [0, 1] (the consistent model, docs/model.md).
//!
//! A sensor views a point when the point projects inside its image
//! (`0 <= u < W`, `0 <= v < H`) and its distance to the focal centre is in
//! the sensor's range. f_s(C) is the share of a 3 x 3 x 3 lattice of points
//! in the cell (the centres of its 27 sub-cubes) that the sensor views: the
//! midpoint rule for the viewed volume. It is not estimated from the rays,
//! whose count per cell is small and varies from cell to cell.
//!
//! The image region is a convex cone bounded by four planes through the
//! focal centre (`u = 0`, `u = W`, `v = 0`, `v = H`), and the range a
//! spherical shell, so a cell whose circumscribed sphere lies inside all of
//! them is viewed whole and one whose sphere lies outside one of them is
//! not viewed at all: only the cells on the view's boundary need their 27
//! points. Each cell is computed on its own, so the result does not depend
//! on the thread count.

use super::geom::{dot, mat_vec, normalize, sub};
use super::incidence::RangeAndSlices;
use super::{Grid, SensorPose};
use crate::ir::Vec3;
use rayon::prelude::*;

/// Points per cell along each axis (27 in all).
const LATTICE: usize = 3;

/// The view of one sensor at one pose: the four bounding planes (unit
/// normals pointing inwards, through the focal centre) and the range.
#[derive(Debug, Clone)]
pub struct ViewRegion {
    focal_m: Vec3,
    normals: [Vec3; 4],
    range_min_m: f64,
    range_max_m: f64,
}

impl ViewRegion {
    /// The region of a `width x height` image with intrinsics and pose
    /// `pose` and range `range`; `None` when the intrinsics are degenerate.
    pub fn new(pose: &SensorPose, width: u32, height: u32, range: &RangeAndSlices) -> Option<Self> {
        let k = &pose.k;
        let (fx, skew, cx, fy, cy) = (k[0][0], k[0][1], k[0][2], k[1][1], k[1][2]);
        let (w, h) = (f64::from(width), f64::from(height));
        // In the sensor frame a point (x, y, z) projects to
        // u = (fx x + skew y) / z + cx, v = fy y / z + cy; for z > 0 each
        // image bound is a plane through the origin.
        let camera = [
            [fx, skew, cx],
            [-fx, -skew, w - cx],
            [0.0, fy, cy],
            [0.0, -fy, h - cy],
        ];
        let mut normals = [[0.0; 3]; 4];
        for (n, c) in normals.iter_mut().zip(camera) {
            *n = normalize(mat_vec(&pose.rotation, c))?;
        }
        let finite = pose.position_m.iter().all(|v| v.is_finite());
        finite.then_some(ViewRegion {
            focal_m: pose.position_m,
            normals,
            range_min_m: range.range_min_m,
            range_max_m: range.range_max_m,
        })
    }

    /// The unit inward normals of the four planes through the focal centre
    /// that bound the image: the sensor views directions d with
    /// `n . d >= 0` for each of them (the cone of its field of view).
    pub fn inward_normals(&self) -> [Vec3; 4] {
        self.normals
    }

    /// Whether the sensor views the point `p`.
    #[inline]
    pub fn holds(&self, p: Vec3) -> bool {
        let d = sub(p, self.focal_m);
        let [a, b, c, e] = self.normals.map(|n| dot(n, d));
        let depth = dot(d, d).sqrt();
        a >= 0.0
            && b > 0.0
            && c >= 0.0
            && e > 0.0
            && self.range_min_m <= depth
            && depth < self.range_max_m
    }

    /// The number of the cell's 27 lattice points the sensor views, for a
    /// cube of side `side_m` centred at `centre_m`.
    pub fn viewed_points(&self, centre_m: Vec3, side_m: f64) -> u32 {
        let d = sub(centre_m, self.focal_m);
        let radius = 0.5 * 3f64.sqrt() * side_m * (1.0 + 1e-9);
        let planes = self.normals.map(|n| dot(n, d));
        let depth = dot(d, d).sqrt();
        let n_points = (LATTICE * LATTICE * LATTICE) as u32;
        if planes.iter().any(|&p| p < -radius)
            || depth + radius < self.range_min_m
            || depth - radius >= self.range_max_m
        {
            return 0;
        }
        if planes.iter().all(|&p| p > radius)
            && depth - radius > self.range_min_m
            && depth + radius < self.range_max_m
        {
            return n_points;
        }
        let step = side_m / LATTICE as f64;
        let offset = |i: usize| (i as f64 - (LATTICE as f64 - 1.0) / 2.0) * step;
        let mut count = 0;
        for i in 0..LATTICE {
            for j in 0..LATTICE {
                for k in 0..LATTICE {
                    let p = [
                        centre_m[0] + offset(i),
                        centre_m[1] + offset(j),
                        centre_m[2] + offset(k),
                    ];
                    count += self.holds(p) as u32;
                }
            }
        }
        count
    }
}

/// f_s(C) for every cell of `grid`, in cell order: the viewed share of the
/// cell's 27 lattice points (0 everywhere for a degenerate pose).
pub fn view_fractions(
    grid: &Grid,
    width: u32,
    height: u32,
    range: &RangeAndSlices,
    pose: &SensorPose,
) -> Vec<f32> {
    let mut view = vec![0.0f32; grid.n_cells()];
    let plane = grid.dims[0] * grid.dims[1];
    let Some(region) = ViewRegion::new(pose, width, height, range) else {
        return view;
    };
    if plane == 0 {
        return view;
    }
    let n_points = (LATTICE * LATTICE * LATTICE) as f32;
    view.par_chunks_mut(plane)
        .enumerate()
        .for_each(|(iz, layer)| {
            for (offset, f) in layer.iter_mut().enumerate() {
                let centre = grid.centre(iz * plane + offset);
                let points = region.viewed_points(centre, grid.cell_m);
                *f = points as f32 / n_points;
            }
        });
    view
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lower::incidence::ray_direction;
    use crate::lower::testing::{scenario, sensor};

    fn pose_and_range() -> (Grid, SensorPose, RangeAndSlices, u32, u32) {
        let mut s = scenario([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0], 0.1);
        let cam = sensor(
            "cam",
            crate::ir::SensorKind::Depth,
            32,
            24,
            [1.6, 0.3, 1.2],
            [0.0, 0.0, 0.8],
        );
        s.sensors.push(cam.clone());
        let grid = Grid::from_workcell(&s.workcell);
        let pose = crate::lower::sensor_pose(&s, 0, &[]).unwrap();
        let range = RangeAndSlices::of(&cam, &grid);
        (grid, pose, range, 32, 24)
    }

    #[test]
    fn points_on_pixel_rays_inside_the_range_are_viewed_and_others_not() {
        let (_, pose, range, w, h) = pose_and_range();
        let region = ViewRegion::new(&pose, w, h, &range).unwrap();
        for (u, v) in [(0.01, 0.01), (16.0, 12.0), (31.99, 23.99), (5.5, 20.25)] {
            let dir = ray_direction(&pose, u, v).unwrap();
            let at = |t: f64| std::array::from_fn(|a| pose.position_m[a] + t * dir[a]);
            assert!(region.holds(at(2.0)), "pixel ({u}, {v})");
            assert!(!region.holds(at(0.3)), "before the range");
            assert!(!region.holds(at(7.0)), "beyond the range");
        }
        for (u, v) in [(-0.01, 12.0), (32.01, 12.0), (16.0, -0.01), (16.0, 24.01)] {
            let dir = ray_direction(&pose, u, v).unwrap();
            let at: Vec3 = std::array::from_fn(|a| pose.position_m[a] + 2.0 * dir[a]);
            assert!(!region.holds(at), "outside the image at ({u}, {v})");
        }
    }

    #[test]
    fn the_shortcuts_give_the_lattice_count() {
        let (grid, pose, range, w, h) = pose_and_range();
        let region = ViewRegion::new(&pose, w, h, &range).unwrap();
        let view = view_fractions(&grid, w, h, &range, &pose);
        let (mut whole, mut none, mut part) = (0, 0, 0);
        for (index, &f) in view.iter().enumerate() {
            let centre = grid.centre(index);
            let step = grid.cell_m / 3.0;
            let mut count = 0;
            for i in 0..3 {
                for j in 0..3 {
                    for k in 0..3 {
                        let o = |m: usize| (m as f64 - 1.0) * step;
                        count +=
                            region.holds([centre[0] + o(i), centre[1] + o(j), centre[2] + o(k)])
                                as u32;
                    }
                }
            }
            assert_eq!(f, count as f32 / 27.0, "cell {index}");
            match count {
                0 => none += 1,
                27 => whole += 1,
                _ => part += 1,
            }
        }
        assert!(
            whole > 100 && none > 100 && part > 100,
            "{whole} {none} {part}"
        );
    }
}
