//! Stage 3 (lower): how a sensor's pixels make rays (docs/model.md section
//! 3): a pinhole camera's rays through its focal centre, a laser scanner's
//! fan of beams in one or more planes through it, and a light curtain's
//! parallel beams from points along its emitter. Everything that follows
//! (the traversal, the recurrences, the cost, the collision check) asks
//! this module for a pixel's ray and for the pixel a point lies in, and
//! never sees which kind of sensor it is.
//!
//! Sensor frame: x to the image's right, y down, z the optical axis (the
//! columns of `SensorPose::rotation`). Image points are in pixel units,
//! pixel (u, v) spanning `[u, u + 1) x [v, v + 1)` with its centre at
//! `(u + 0.5, v + 0.5)`.

// `!(x > 0.0)` is deliberate: a NaN must take the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::geom::{add, dot, mat_t_vec, mat_vec, normalize, sub};
use crate::ir::{Mat3, Vec3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A pose's projection: the numbers that turn an image point into a ray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum PixelRays {
    /// Intrinsics K: the ray of `(u, v)` is `R K^-1 (u, v, 1)`.
    Pinhole { k: Mat3 },
    /// Column u at azimuth `first_rad + u step_rad` (from the optical axis
    /// towards image x, about the image's up axis); row v in scan plane
    /// `floor(v)`, at elevation `elevations_rad[floor(v)] + (v - floor(v)
    /// - 1/2) beam_rad` (above the optical axis, towards image up).
    Fan {
        first_rad: f64,
        step_rad: f64,
        elevations_rad: Vec<f64>,
        beam_rad: f64,
    },
    /// Column u from the point `u spacing_m` up the image's up axis from
    /// the mount, row v `(v - 1/2) thickness_m` along image x; every ray
    /// along the optical axis.
    Parallel { spacing_m: f64, thickness_m: f64 },
}

impl PixelRays {
    /// Whether every ray starts at the focal centre (a pinhole, a fan).
    pub fn shares_origin(&self) -> bool {
        !matches!(self, PixelRays::Parallel { .. })
    }

    /// The intrinsics of a pinhole.
    pub fn k(&self) -> Option<&Mat3> {
        match self {
            PixelRays::Pinhole { k } => Some(k),
            _ => None,
        }
    }
}

impl super::SensorPose {
    /// The ray of image point `(u, v)`: origin and unit direction
    /// (`pixel_ray`).
    #[inline]
    pub fn ray(&self, u: f64, v: f64) -> Option<(Vec3, Vec3)> {
        pixel_ray(&self.projection, self.position_m, &self.rotation, u, v)
    }

    /// The image point and depth of a world point (`locate`).
    #[inline]
    pub fn locate(&self, point_m: Vec3) -> Option<(f64, f64, f64)> {
        locate(&self.projection, self.position_m, &self.rotation, point_m)
    }
}

/// The ray of image point `(u, v)` of a sensor at `position_m` with
/// world-from-sensor rotation `rotation`: its origin and unit world
/// direction; `None` when the numbers are degenerate.
#[inline]
pub fn pixel_ray(
    rays: &PixelRays,
    position_m: Vec3,
    rotation: &Mat3,
    u: f64,
    v: f64,
) -> Option<(Vec3, Vec3)> {
    match rays {
        PixelRays::Pinhole { k } => {
            let y = (v - k[1][2]) / k[1][1];
            let x = (u - k[0][2] - k[0][1] * y) / k[0][0];
            Some((position_m, normalize(mat_vec(rotation, [x, y, 1.0]))?))
        }
        PixelRays::Fan {
            first_rad,
            step_rad,
            elevations_rad,
            beam_rad,
        } => {
            let last = elevations_rad.len().checked_sub(1)?;
            let plane = (v.max(0.0) as usize).min(last);
            let elevation = elevations_rad[plane] + (v - plane as f64 - 0.5) * beam_rad;
            let azimuth = first_rad + u * step_rad;
            let (se, ce) = elevation.sin_cos();
            let (sa, ca) = azimuth.sin_cos();
            let local = [ce * sa, -se, ce * ca];
            Some((position_m, normalize(mat_vec(rotation, local))?))
        }
        PixelRays::Parallel {
            spacing_m,
            thickness_m,
        } => {
            let offset = [(v - 0.5) * thickness_m, -u * spacing_m, 0.0];
            let origin = add(position_m, mat_vec(rotation, offset));
            let axis = normalize([rotation[0][2], rotation[1][2], rotation[2][2]])?;
            origin
                .iter()
                .all(|c| c.is_finite())
                .then_some((origin, axis))
        }
    }
}

/// Where a world point lies for the sensor: its image point `(u, v)` (which
/// may be outside the image: the caller tests `0 <= u < width`, `0 <= v <
/// height`) and its depth (the distance a depth sensor would measure: to
/// the focal centre, or along the beam for parallel beams); `None` when it
/// is behind a pinhole or between a fan's planes.
pub fn locate(
    rays: &PixelRays,
    position_m: Vec3,
    rotation: &Mat3,
    point_m: Vec3,
) -> Option<(f64, f64, f64)> {
    let d = sub(point_m, position_m);
    let p = mat_t_vec(rotation, d);
    match rays {
        PixelRays::Pinhole { k } => {
            if !(p[2] > 1e-9) {
                return None;
            }
            let (x, y) = (p[0] / p[2], p[1] / p[2]);
            let depth = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            Some((
                k[0][0] * x + k[0][1] * y + k[0][2],
                k[1][1] * y + k[1][2],
                depth,
            ))
        }
        PixelRays::Fan {
            first_rad,
            step_rad,
            elevations_rad,
            beam_rad,
        } => {
            let f = FanCoords::of(rotation, *first_rad, d);
            if !(f.depth > 0.0) {
                return None;
            }
            let (plane, offset) = elevations_rad
                .iter()
                .enumerate()
                .map(|(i, e)| (i, f.elevation - e))
                .find(|(_, off)| -0.5 * beam_rad <= *off && *off < 0.5 * beam_rad)?;
            Some((
                f.azimuth / step_rad,
                plane as f64 + 0.5 + offset / beam_rad,
                f.depth,
            ))
        }
        PixelRays::Parallel {
            spacing_m,
            thickness_m,
        } => Some((-p[1] / spacing_m, p[0] / thickness_m + 0.5, p[2])),
    }
}

/// A point in a fan's own terms.
pub(crate) struct FanCoords {
    /// The distance to the focal centre.
    pub depth: f64,
    /// The distance in the fan's plane (image x and the optical axis).
    pub across: f64,
    /// From the fan's first beam, in `[0, 2 pi)`.
    pub azimuth: f64,
    /// Above the optical axis's plane, towards image up.
    pub elevation: f64,
}

impl FanCoords {
    /// The coordinates of the world offset `d` from the focal centre, for
    /// a fan of rotation `rotation` whose first beam is at `first_rad`.
    pub fn of(rotation: &Mat3, first_rad: f64, d: Vec3) -> Self {
        let l = mat_t_vec(rotation, d);
        let depth = dot(l, l).sqrt();
        FanCoords {
            depth,
            across: (l[0] * l[0] + l[2] * l[2]).sqrt(),
            azimuth: wrap_from(l[0].atan2(l[2]), first_rad) - first_rad,
            elevation: (-l[1] / depth).clamp(-1.0, 1.0).asin(),
        }
    }
}

/// An angle turned by whole turns into `[from, from + 2 pi)`.
pub fn wrap_from(angle: f64, from: f64) -> f64 {
    let turns = ((angle - from) / (2.0 * PI)).floor();
    angle - turns * 2.0 * PI
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lower::pose::pan_tilt_roll;

    fn fan() -> PixelRays {
        PixelRays::Fan {
            first_rad: -2.4,
            step_rad: 4.8 / 960.0,
            elevations_rad: vec![-0.05, 0.0, 0.1],
            beam_rad: 0.01,
        }
    }

    /// Brute force: a fan's beam u in plane v is the optical axis turned
    /// by the elevation about image x (towards up), then by the azimuth
    /// about image up, built from elementary rotations.
    #[test]
    fn fan_rays_are_the_axis_turned_by_azimuth_and_elevation() {
        let rotation = pan_tilt_roll(0.7, -0.3, 0.2);
        let PixelRays::Fan {
            first_rad,
            step_rad,
            elevations_rad,
            ..
        } = fan()
        else {
            unreachable!()
        };
        for (u, v) in [(0u32, 0u32), (480, 1), (959, 2), (17, 1)] {
            let (origin, dir) = pixel_ray(
                &fan(),
                [1.0, 2.0, 3.0],
                &rotation,
                u as f64 + 0.5,
                v as f64 + 0.5,
            )
            .unwrap();
            assert_eq!(origin, [1.0, 2.0, 3.0]);
            let a = first_rad + (u as f64 + 0.5) * step_rad;
            let e = elevations_rad[v as usize];
            // Elevation: about x, taking z towards -y (up).
            let lifted = [0.0, -e.sin(), e.cos()];
            // Azimuth: about -y (up), taking z towards x.
            let turned = [lifted[2] * a.sin(), lifted[1], lifted[2] * a.cos()];
            let expected = mat_vec(&rotation, turned);
            for i in 0..3 {
                assert!((dir[i] - expected[i]).abs() < 1e-12, "{u} {v}");
            }
            // And the point on the ray locates back to the pixel's centre.
            let point = add(origin, dir.map(|c| 2.5 * c));
            let (pu, pv, depth) = locate(&fan(), origin, &rotation, point).unwrap();
            assert!((pu - (u as f64 + 0.5)).abs() < 1e-9, "{pu}");
            assert!((pv - (v as f64 + 0.5)).abs() < 1e-9, "{pv}");
            assert!((depth - 2.5).abs() < 1e-12);
        }
    }

    #[test]
    fn a_point_between_the_scan_planes_is_in_no_pixel() {
        let rotation = pan_tilt_roll(0.0, 0.0, 0.0);
        // Elevation 0.05 lies between the planes at 0 and 0.1 (each 0.01 high).
        let up = [0.0, 0.0, 1.0];
        let forward = [1.0, 0.0, 0.0];
        let point = add(
            forward.map(|c| 0.05f64.cos() * c),
            up.map(|c| 0.05f64.sin() * c),
        );
        assert_eq!(locate(&fan(), [0.0; 3], &rotation, point), None);
    }

    /// Brute force: beam u of a curtain starts `(u + 0.5) spacing` up the
    /// emitter from the mount and runs along the optical axis.
    #[test]
    fn parallel_beams_start_along_the_emitter_and_share_the_axis() {
        // Looking along +y with up +z: pan 90 deg.
        let rotation = pan_tilt_roll(PI / 2.0, 0.0, 0.0);
        let rays = PixelRays::Parallel {
            spacing_m: 0.03,
            thickness_m: 0.01,
        };
        for u in [0u32, 7, 49] {
            let (origin, dir) =
                pixel_ray(&rays, [1.0, 0.0, 0.2], &rotation, u as f64 + 0.5, 0.5).unwrap();
            let expected = [1.0, 0.0, 0.2 + (u as f64 + 0.5) * 0.03];
            for i in 0..3 {
                assert!((origin[i] - expected[i]).abs() < 1e-12);
                assert!((dir[i] - [0.0, 1.0, 0.0][i]).abs() < 1e-12);
            }
            let (pu, pv, depth) = locate(
                &rays,
                [1.0, 0.0, 0.2],
                &rotation,
                add(origin, [0.0, 1.7, 0.0]),
            )
            .unwrap();
            assert!((pu - (u as f64 + 0.5)).abs() < 1e-9);
            assert!((pv - 0.5).abs() < 1e-9);
            assert!((depth - 1.7).abs() < 1e-12);
        }
    }

    #[test]
    fn angles_wrap_into_the_fan() {
        assert!((wrap_from(3.0, -2.4) - 3.0).abs() < 1e-15);
        assert!((wrap_from(-3.0, -2.4) - (2.0 * PI - 3.0)).abs() < 1e-12);
    }
}
