//! Stage 3 (lower): the fraction of each cell's volume that a sensor views
//! at one pose, f_s(C) in [0, 1] (the consistent model, docs/model.md).
//!
//! A sensor views a point when the point projects inside its image
//! (`0 <= u < W`, `0 <= v < H`) and its distance to the focal centre is in
//! the sensor's range. f_s(C) is the share of a 3 x 3 x 3 lattice of points
//! in the cell (the centres of its 27 sub-cubes; 9 x 9 x 9 for the thin
//! views of scanners and curtains) that the sensor views: the midpoint rule
//! for the viewed volume. It is not estimated from the rays, whose count
//! per cell is small and varies from cell to cell.
//!
//! A pinhole's image region is a convex cone bounded by four planes
//! through the focal centre (`u = 0`, `u = W`, `v = 0`, `v = H`) and its
//! range a spherical shell; a scanner views a fan of thin wedges (its
//! angular range, each scan plane's beam height) within its range; a light
//! curtain a slab (its emitter's length, its beams' thickness, the distance
//! to the receiver). A cell whose circumscribed sphere is surely inside the
//! region is viewed whole and one whose sphere is surely outside it is not
//! viewed at all (`ViewRegion::ball`): only the cells on the view's
//! boundary need their 27 points. Each cell is computed on its own, so the
//! result does not depend on the thread count.

use super::geom::{dot, mat_t_vec, mat_vec, normalize, sub};
use super::incidence::RangeAndSlices;
use super::projection::{FanCoords, PixelRays};
use super::{Grid, SensorPose};
use crate::ir::{Mat3, Vec3};
use rayon::prelude::*;

/// Points per cell along each axis (27 in all) for a pinhole's view.
const LATTICE: usize = 3;
/// Points per cell along each axis (729 in all) for a scanner's or a
/// curtain's view, which is often thinner than a cell: 3 points across
/// would see a 1 cm scan plane in a 5 cm cell as 0 or 1/3 of it.
const FINE_LATTICE: usize = 9;

/// The view of one sensor at one pose: the region of space it views (a
/// pinhole's cone, a scanner's fan of planes, a curtain's slab) and its
/// range.
#[derive(Debug, Clone)]
pub struct ViewRegion {
    focal_m: Vec3,
    shape: Region,
    range_min_m: f64,
    range_max_m: f64,
}

#[derive(Debug, Clone)]
enum Region {
    /// A pinhole's image: four planes through the focal centre, unit
    /// normals pointing inwards.
    Cone { normals: [Vec3; 4] },
    /// A fan: azimuths `[first, first + range)` about image up, and
    /// elevations within half the beam height of a scan plane's.
    Fan {
        rotation: Mat3,
        first_rad: f64,
        range_rad: f64,
        elevations_rad: Vec<f64>,
        beam_rad: f64,
    },
    /// Parallel beams: `0 <= up < length`, `|x| <= thickness / 2` in the
    /// sensor frame, the range along the optical axis.
    Slab {
        rotation: Mat3,
        length_m: f64,
        thickness_m: f64,
    },
}

impl ViewRegion {
    /// The region of a `width x height` image of pose `pose` and range
    /// `range`; `None` when the projection is degenerate.
    pub fn new(pose: &SensorPose, width: u32, height: u32, range: &RangeAndSlices) -> Option<Self> {
        let (w, h) = (f64::from(width), f64::from(height));
        let shape = match &pose.projection {
            PixelRays::Pinhole { k } => {
                let (fx, skew, cx, fy, cy) = (k[0][0], k[0][1], k[0][2], k[1][1], k[1][2]);
                // In the sensor frame a point (x, y, z) projects to
                // u = (fx x + skew y) / z + cx, v = fy y / z + cy; for z > 0
                // each image bound is a plane through the origin.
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
                Region::Cone { normals }
            }
            PixelRays::Fan {
                first_rad,
                step_rad,
                elevations_rad,
                beam_rad,
            } => Region::Fan {
                rotation: pose.rotation,
                first_rad: *first_rad,
                range_rad: step_rad * w,
                elevations_rad: elevations_rad[..(height as usize).min(elevations_rad.len())]
                    .to_vec(),
                beam_rad: *beam_rad,
            },
            PixelRays::Parallel {
                spacing_m,
                thickness_m,
            } => Region::Slab {
                rotation: pose.rotation,
                length_m: spacing_m * w,
                thickness_m: *thickness_m,
            },
        };
        let finite = pose.position_m.iter().all(|v| v.is_finite());
        finite.then_some(ViewRegion {
            focal_m: pose.position_m,
            shape,
            range_min_m: range.range_min_m,
            range_max_m: range.range_max_m,
        })
    }

    /// The unit inward normals of the four planes through the focal centre
    /// that bound a pinhole's image: the sensor views directions d with
    /// `n . d >= 0` for each of them (the cone of its field of view).
    /// `None` for scanners and curtains, whose views are not such cones.
    pub fn inward_normals(&self) -> Option<[Vec3; 4]> {
        match &self.shape {
            Region::Cone { normals } => Some(*normals),
            _ => None,
        }
    }

    /// Whether the sensor views the point `p`.
    #[inline]
    pub fn holds(&self, p: Vec3) -> bool {
        let d = sub(p, self.focal_m);
        match &self.shape {
            Region::Cone { normals } => {
                let [a, b, c, e] = normals.map(|n| dot(n, d));
                let depth = dot(d, d).sqrt();
                a >= 0.0 && b > 0.0 && c >= 0.0 && e > 0.0 && self.in_range(depth)
            }
            Region::Fan {
                rotation,
                first_rad,
                range_rad,
                elevations_rad,
                beam_rad,
            } => {
                let f = FanCoords::of(rotation, *first_rad, d);
                if !(f.depth > 0.0 && self.in_range(f.depth)) {
                    return false;
                }
                let (azimuth, elevation) = (f.azimuth, f.elevation);
                azimuth < *range_rad
                    && elevations_rad.iter().any(|e| {
                        let off = elevation - e;
                        -0.5 * beam_rad <= off && off < 0.5 * beam_rad
                    })
            }
            Region::Slab {
                rotation,
                length_m,
                thickness_m,
            } => {
                let l = mat_t_vec(rotation, d);
                let up = -l[1];
                (0.0..*length_m).contains(&up)
                    && (-0.5 * thickness_m..0.5 * thickness_m).contains(&l[0])
                    && self.in_range(l[2])
            }
        }
    }

    #[inline]
    fn in_range(&self, depth_m: f64) -> bool {
        self.range_min_m <= depth_m && depth_m < self.range_max_m
    }

    /// Whether a ball of radius `radius` about `centre_m` is surely wholly
    /// outside the view (`Some(false)`), surely wholly inside
    /// (`Some(true)`), or may be either (`None`).
    fn ball(&self, centre_m: Vec3, radius: f64) -> Option<bool> {
        let d = sub(centre_m, self.focal_m);
        let shell = |depth: f64| {
            if depth + radius < self.range_min_m || depth - radius >= self.range_max_m {
                Some(false)
            } else if depth - radius > self.range_min_m && depth + radius < self.range_max_m {
                Some(true)
            } else {
                None
            }
        };
        match &self.shape {
            Region::Cone { normals } => {
                let planes = normals.map(|n| dot(n, d));
                let depth = dot(d, d).sqrt();
                if planes.iter().any(|&p| p < -radius) || shell(depth) == Some(false) {
                    Some(false)
                } else if planes.iter().all(|&p| p > radius) && shell(depth) == Some(true) {
                    Some(true)
                } else {
                    None
                }
            }
            Region::Fan {
                rotation,
                first_rad,
                range_rad,
                elevations_rad,
                beam_rad,
            } => {
                let FanCoords {
                    depth,
                    across,
                    azimuth,
                    elevation,
                } = FanCoords::of(rotation, *first_rad, d);
                // The angles a ball subtends: in elevation asin(r / depth),
                // in azimuth asin(r / horizontal distance).
                if depth <= radius || across <= radius {
                    return shell(depth).filter(|inside| !inside);
                }
                let half_elevation = (radius / depth).asin();
                let half_azimuth = (radius / across).asin();
                let full_turn = *range_rad >= 2.0 * std::f64::consts::PI;
                // The angular distance outside [0, range) (0 inside).
                let outside_by = if full_turn || azimuth < *range_rad {
                    0.0
                } else {
                    (azimuth - range_rad).min(2.0 * std::f64::consts::PI - azimuth)
                };
                let plane_off = elevations_rad
                    .iter()
                    .map(|e| (elevation - e).abs())
                    .fold(f64::INFINITY, f64::min);
                if shell(depth) == Some(false)
                    || outside_by > half_azimuth
                    || plane_off > 0.5 * beam_rad + half_elevation
                {
                    return Some(false);
                }
                let azimuth_inside =
                    full_turn || (azimuth > half_azimuth && azimuth + half_azimuth < *range_rad);
                if shell(depth) == Some(true)
                    && azimuth_inside
                    && plane_off + half_elevation < 0.5 * beam_rad
                {
                    Some(true)
                } else {
                    None
                }
            }
            Region::Slab {
                rotation,
                length_m,
                thickness_m,
            } => {
                let l = mat_t_vec(rotation, d);
                let (up, x, z) = (-l[1], l[0], l[2]);
                let half = 0.5 * thickness_m;
                if up < -radius
                    || up >= length_m + radius
                    || x.abs() > half + radius
                    || z + radius < self.range_min_m
                    || z - radius >= self.range_max_m
                {
                    Some(false)
                } else if up > radius
                    && up + radius < *length_m
                    && x.abs() + radius < half
                    && z - radius > self.range_min_m
                    && z + radius < self.range_max_m
                {
                    Some(true)
                } else {
                    None
                }
            }
        }
    }

    /// Points per cell along each axis on which the viewed share is
    /// measured: 3 for a pinhole, 9 for the thin views of scanners and
    /// curtains.
    pub fn lattice(&self) -> usize {
        match self.shape {
            Region::Cone { .. } => LATTICE,
            _ => FINE_LATTICE,
        }
    }

    /// The number of the cell's `lattice()^3` points (the centres of its
    /// sub-cubes) the sensor views, for a cube of side `side_m` centred at
    /// `centre_m`.
    pub fn viewed_points(&self, centre_m: Vec3, side_m: f64) -> u32 {
        let radius = 0.5 * 3f64.sqrt() * side_m * (1.0 + 1e-9);
        let n = self.lattice();
        let n_points = (n * n * n) as u32;
        match self.ball(centre_m, radius) {
            Some(false) => return 0,
            Some(true) => return n_points,
            None => {}
        }
        let step = side_m / n as f64;
        let offset = |i: usize| (i as f64 - (n as f64 - 1.0) / 2.0) * step;
        let mut count = 0;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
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
    let n_points = region.lattice().pow(3) as f32;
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
