//! Stage 3 (lower): a sensor's pose at a value of the placement parameters s
//! (mount, orientation rule, intrinsics K; docs/model.md section 3) and the
//! sensor-separation penalty of the cost (docs/model.md section 7).

use super::SensorPose;
use super::geom::{add, circle_axes, cross, from_columns, norm, normalize, scale, sub};
use super::projection::PixelRays;
use crate::ir::{Mount, Objective, Orientation, Projection, Scenario, Sensor, Vec3};
use std::f64::consts::PI;

/// Why a sensor has no pose at some s.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("there is no sensor number {0}")]
    NoSuchSensor(usize),
    #[error("sensor `{sensor}` needs {needed} parameter values, {given} were given")]
    MissingParameters {
        sensor: String,
        needed: usize,
        given: usize,
    },
    #[error(
        "sensor `{sensor}` looks at its own focal centre {position_m:?} m: the look-at target must differ from the position"
    )]
    TargetAtPosition { sensor: String, position_m: Vec3 },
    #[error("sensor `{sensor}`: {what} is a zero or non-finite vector")]
    Degenerate { sensor: String, what: &'static str },
    #[error("sensor `{sensor}`: {what} must be finite and positive")]
    BadIntrinsics { sensor: String, what: &'static str },
}

/// The pose of sensor `sensor_index` at parameters `s`.
///
/// The focal centre comes from the mount, the optical axis (+z) from the
/// orientation rule; image x is `axis x up` (to the right when up is up) and
/// image y is `axis x x` (down). When the axis is parallel to `up`, +y is
/// used as up instead, and +x when the axis is parallel to +y as well.
/// K: `fx = (W/2) / tan(fov_h/2)`, `fy = (H/2) / tan(fov_v/2)`, `cx = W/2`,
/// `cy = H/2`.
pub fn sensor_pose(
    scenario: &Scenario,
    sensor_index: usize,
    s: &[f64],
) -> Result<SensorPose, PoseError> {
    let sensor = scenario
        .sensors
        .get(sensor_index)
        .ok_or(PoseError::NoSuchSensor(sensor_index))?;
    let needed = sensor.params_used().last().map_or(0, |&i| i + 1);
    if s.len() < needed {
        return Err(PoseError::MissingParameters {
            sensor: sensor.name.clone(),
            needed,
            given: s.len(),
        });
    }
    let position_m = mount_position(sensor, s)?;
    let degenerate = |what| PoseError::Degenerate {
        sensor: sensor.name.clone(),
        what,
    };
    let (axis, up) = match &sensor.orientation {
        Orientation::LookAt { target_m, up } => {
            let axis =
                normalize(sub(*target_m, position_m)).ok_or(PoseError::TargetAtPosition {
                    sensor: sensor.name.clone(),
                    position_m,
                })?;
            (axis, *up)
        }
        Orientation::LookAtMoving { target, up } => {
            let target_m = [target[0].eval(s), target[1].eval(s), target[2].eval(s)];
            let axis = normalize(sub(target_m, position_m)).ok_or(PoseError::TargetAtPosition {
                sensor: sensor.name.clone(),
                position_m,
            })?;
            (axis, *up)
        }
        Orientation::Direction { dir, up } => (
            normalize(*dir).ok_or_else(|| degenerate("the direction"))?,
            *up,
        ),
        Orientation::PanTilt { pan, tilt, roll } => {
            let (pan, tilt, roll) = (pan.eval(s), tilt.eval(s), roll.eval(s));
            if !(pan.is_finite() && tilt.is_finite() && roll.is_finite()) {
                return Err(degenerate("the pan, tilt and roll angles"));
            }
            return Ok(SensorPose {
                position_m,
                rotation: pan_tilt_roll(pan, tilt, roll),
                projection: pixel_rays(sensor)?,
            });
        }
    };
    let rotation = rotation_from_axis_and_up(axis, up);
    Ok(SensorPose {
        position_m,
        rotation,
        projection: pixel_rays(sensor)?,
    })
}

/// The world-from-sensor rotation of a pan-tilt-roll bracket (see
/// `ir::Orientation::PanTilt`): the body frame (x the optical axis, y the
/// image's left, z its up) is `Rz(pan) Ry(-tilt) Rx(roll)`; the sensor's
/// columns are (right, down, axis) = (-y, -z, x) of it.
pub fn pan_tilt_roll(pan: f64, tilt: f64, roll: f64) -> crate::ir::Mat3 {
    let (sp, cp) = pan.sin_cos();
    // Ry(-tilt): pitch = -tilt.
    let (st, ct) = (-tilt).sin_cos();
    let (sr, cr) = roll.sin_cos();
    // Rz(pan) Ry(pitch) Rx(roll), row-major.
    let b = [
        [cp * ct, cp * st * sr - sp * cr, cp * st * cr + sp * sr],
        [sp * ct, sp * st * sr + cp * cr, sp * st * cr - cp * sr],
        [-st, ct * sr, ct * cr],
    ];
    std::array::from_fn(|i| [-b[i][1], -b[i][2], b[i][0]])
}

/// The world-from-sensor rotation for optical axis `axis` (unit) and up hint.
pub fn rotation_from_axis_and_up(axis: Vec3, up: Vec3) -> crate::ir::Mat3 {
    let right = [up, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
        .into_iter()
        .find_map(|candidate| {
            let candidate = normalize(candidate)?;
            let r = cross(axis, candidate);
            if norm(r) > 1e-9 { normalize(r) } else { None }
        })
        .unwrap_or([1.0, 0.0, 0.0]);
    let down = cross(axis, right);
    from_columns(right, down, axis)
}

/// The widest scan: a full turn, with the slack the checker allows.
pub const FULL_TURN_RAD: f64 = 2.0 * PI + 1e-9;

/// How the sensor's pixels make rays (`projection.rs`): K for a pinhole;
/// a fan's first azimuth and angular step from its range and beam count;
/// parallel beams' spacing from the emitter's length and beam count.
pub fn pixel_rays(sensor: &Sensor) -> Result<PixelRays, PoseError> {
    let bad = |what| PoseError::BadIntrinsics {
        sensor: sensor.name.clone(),
        what,
    };
    let positive = |x: f64| x.is_finite() && x > 0.0;
    match &sensor.projection {
        Projection::Pinhole => Ok(PixelRays::Pinhole {
            k: intrinsics(sensor)?,
        }),
        Projection::Fan { elevations_rad } => {
            let range = sensor.fov_h_rad;
            if sensor.width_px == 0 || !(positive(range) && range <= FULL_TURN_RAD) {
                return Err(bad(
                    "the scan's beams and angular range (up to a full turn)",
                ));
            }
            if elevations_rad.is_empty()
                || elevations_rad.len() != sensor.height_px as usize
                || !elevations_rad
                    .iter()
                    .all(|e| e.is_finite() && e.abs() < PI / 2.0)
                || !positive(sensor.fov_v_rad)
            {
                return Err(bad("the scan planes and the beam height"));
            }
            Ok(PixelRays::Fan {
                first_rad: -0.5 * range,
                step_rad: range / f64::from(sensor.width_px),
                elevations_rad: elevations_rad.clone(),
                beam_rad: sensor.fov_v_rad,
            })
        }
        Projection::Parallel {
            length_m,
            thickness_m,
        } => {
            if sensor.width_px == 0 || sensor.height_px != 1 || !positive(*length_m) {
                return Err(bad("the curtain's beams and length"));
            }
            if !positive(*thickness_m) {
                return Err(bad("the beams' thickness"));
            }
            Ok(PixelRays::Parallel {
                spacing_m: length_m / f64::from(sensor.width_px),
                thickness_m: *thickness_m,
            })
        }
    }
}

/// K from the image size and the fields of view.
pub fn intrinsics(sensor: &Sensor) -> Result<crate::ir::Mat3, PoseError> {
    let bad = |what| PoseError::BadIntrinsics {
        sensor: sensor.name.clone(),
        what,
    };
    if sensor.width_px == 0 || sensor.height_px == 0 {
        return Err(bad("the image size"));
    }
    let ok_fov = |f: f64| f.is_finite() && f > 0.0 && f < std::f64::consts::PI;
    if !ok_fov(sensor.fov_h_rad) || !ok_fov(sensor.fov_v_rad) {
        return Err(bad("the field of view (below 180 degrees)"));
    }
    let (w, h) = (sensor.width_px as f64, sensor.height_px as f64);
    let fx = (w / 2.0) / (sensor.fov_h_rad / 2.0).tan();
    let fy = (h / 2.0) / (sensor.fov_v_rad / 2.0).tan();
    Ok([[fx, 0.0, w / 2.0], [0.0, fy, h / 2.0], [0.0, 0.0, 1.0]])
}

/// The focal centre from the mount.
pub fn mount_position(sensor: &Sensor, s: &[f64]) -> Result<Vec3, PoseError> {
    let degenerate = |what| PoseError::Degenerate {
        sensor: sensor.name.clone(),
        what,
    };
    let position_m = match &sensor.mount {
        Mount::Point { coords } => [coords[0].eval(s), coords[1].eval(s), coords[2].eval(s)],
        Mount::Circle { at, centre, .. } => {
            let centre_m = [centre[0].eval(s), centre[1].eval(s), centre[2].eval(s)];
            return circle_position(sensor, centre_m, at.eval(s));
        }
        Mount::Rectangle {
            origin_m,
            u,
            v,
            a,
            b,
        } => add(*origin_m, add(scale(*u, a.eval(s)), scale(*v, b.eval(s)))),
    };
    if position_m.iter().all(|c| c.is_finite()) {
        Ok(position_m)
    } else {
        Err(degenerate("the mount position"))
    }
}

/// The focal centre of a sensor on a circle or arc with centre `centre_m`
/// at the position `at_value` along it (0 at its start, 1 at its end),
/// whatever parameters give those values; an error for a sensor not on a
/// circle.
pub fn circle_position(sensor: &Sensor, centre_m: Vec3, at_value: f64) -> Result<Vec3, PoseError> {
    let degenerate = |what| PoseError::Degenerate {
        sensor: sensor.name.clone(),
        what,
    };
    let Mount::Circle {
        radius_m,
        normal,
        start_dir,
        from_rad,
        to_rad,
        ..
    } = &sensor.mount
    else {
        return Err(degenerate("the circle of a mount that is not one"));
    };
    let normal = normalize(*normal).ok_or_else(|| degenerate("the circle normal"))?;
    let (u, v) =
        circle_axes(normal, *start_dir).ok_or_else(|| degenerate("the circle start direction"))?;
    let t = from_rad + at_value * (to_rad - from_rad);
    let position_m = add(
        centre_m,
        scale(add(scale(u, t.cos()), scale(v, t.sin())), *radius_m),
    );
    if position_m.iter().all(|c| c.is_finite()) {
        Ok(position_m)
    } else {
        Err(degenerate("the mount position"))
    }
}

/// The sensor-independence penalty: `weight * sum over pairs of
/// max(0, 1 - d / separation)^2`, with d the distance between two focal
/// centres. It is 0 for pairs at least `separation` apart, grows smoothly
/// (continuous, with a continuous derivative) as they approach, and reaches
/// `weight` per pair when two centres coincide. A separation of 0 (or less)
/// disables it.
pub fn separation_penalty(positions_m: &[Vec3], objective: &Objective) -> f64 {
    if objective.separation_m.is_nan() || objective.separation_m <= 0.0 {
        return 0.0;
    }
    let mut total = 0.0;
    for i in 0..positions_m.len() {
        for j in i + 1..positions_m.len() {
            let d = norm(sub(positions_m[i], positions_m[j]));
            let closeness = (1.0 - d / objective.separation_m).max(0.0);
            total += closeness * closeness;
        }
    }
    objective.separation_weight * total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Affine, SensorKind};
    use crate::lower::geom::{column, dot, mat_vec};
    use crate::lower::testing;

    fn one_sensor(sensor: Sensor) -> Scenario {
        let mut scenario = testing::scenario([0.0; 3], [1.0; 3], 0.1);
        scenario.params.push(testing::param("s", 0.0, 1.0, 0.25));
        scenario.sensors.push(sensor);
        scenario
    }

    fn assert_rotation(m: &crate::ir::Mat3) {
        let (x, y, z) = (column(m, 0), column(m, 1), column(m, 2));
        for (a, b) in [(x, y), (y, z), (z, x)] {
            assert!(dot(a, b).abs() < 1e-12);
        }
        for a in [x, y, z] {
            assert!((norm(a) - 1.0).abs() < 1e-12);
        }
        // Right-handed: x cross y = z.
        let c = cross(x, y);
        assert!((0..3).all(|i| (c[i] - z[i]).abs() < 1e-12));
    }

    /// Projects a world point with K [R^T | -R^T F].
    fn project(pose: &SensorPose, point_m: Vec3) -> (f64, f64) {
        let local = crate::lower::geom::mat_t_vec(&pose.rotation, sub(point_m, pose.position_m));
        let image = mat_vec(pose.projection.k().unwrap(), local);
        (image[0] / image[2], image[1] / image[2])
    }

    #[test]
    fn look_at_puts_the_target_at_the_image_centre_and_up_at_the_top() {
        let sensor = testing::sensor(
            "d",
            SensorKind::Depth,
            640,
            480,
            [2.0, 0.5, 1.5],
            [0.0, 0.5, 0.5],
        );
        let pose = sensor_pose(&one_sensor(sensor.clone()), 0, &[0.25]).unwrap();
        assert_rotation(&pose.rotation);
        let (u, v) = project(&pose, [0.0, 0.5, 0.5]);
        assert!((u - 320.0).abs() < 1e-9 && (v - 240.0).abs() < 1e-9);
        // A point above the target appears above the centre (smaller v).
        assert!(project(&pose, [0.0, 0.5, 1.0]).1 < 240.0);
        // K from the fields of view.
        let fx = 320.0 / (sensor.fov_h_rad / 2.0).tan();
        let fy = 240.0 / (sensor.fov_v_rad / 2.0).tan();
        assert_eq!(
            pose.projection.k(),
            Some(&[[fx, 0.0, 320.0], [0.0, fy, 240.0], [0.0, 0.0, 1.0]])
        );
        // The corner ray of the image makes half the horizontal fov with the axis in x.
        let (u_edge, _) = project(
            &pose,
            add(
                pose.position_m,
                add(
                    column(&pose.rotation, 2),
                    scale(column(&pose.rotation, 0), (sensor.fov_h_rad / 2.0).tan()),
                ),
            ),
        );
        assert!((u_edge - 640.0).abs() < 1e-9);
    }

    #[test]
    fn an_axis_parallel_to_up_falls_back_to_plus_y() {
        let sensor = testing::sensor(
            "down",
            SensorKind::Presence,
            64,
            48,
            [0.5, 0.5, 2.0],
            [0.5, 0.5, 0.0],
        );
        let pose = sensor_pose(&one_sensor(sensor), 0, &[0.0]).unwrap();
        assert_rotation(&pose.rotation);
        assert_eq!(column(&pose.rotation, 2), [0.0, 0.0, -1.0]);
        // With +y as up, image x = axis cross y = (0, 0, -1) x (0, 1, 0) = +x.
        let x = column(&pose.rotation, 0);
        assert!((x[0] - 1.0).abs() < 1e-12, "{x:?}");
        // Axis along +y with up +y: the second fallback (+x) is used.
        assert_rotation(&rotation_from_axis_and_up([0.0, 1.0, 0.0], [0.0, 1.0, 0.0]));
    }

    #[test]
    fn a_target_at_the_position_is_an_error() {
        let sensor = testing::sensor(
            "bad",
            SensorKind::Depth,
            64,
            48,
            [0.5, 0.5, 0.5],
            [0.5, 0.5, 0.5],
        );
        let error = sensor_pose(&one_sensor(sensor), 0, &[0.0]).unwrap_err();
        assert!(matches!(error, PoseError::TargetAtPosition { .. }));
        assert!(matches!(
            sensor_pose(
                &one_sensor(testing::sensor(
                    "x",
                    SensorKind::Depth,
                    4,
                    4,
                    [0.0; 3],
                    [1.0; 3]
                )),
                3,
                &[]
            ),
            Err(PoseError::NoSuchSensor(3))
        ));
    }

    #[test]
    fn circle_rectangle_and_pan_tilt_mounts() {
        let mut sensor = testing::sensor("c", SensorKind::Depth, 64, 48, [0.0; 3], [0.0, 0.0, 1.0]);
        sensor.mount = Mount::Circle {
            centre: [0.0, 0.0, 1.5].map(crate::ir::Affine::constant),
            radius_m: 1.7,
            normal: [0.0, 0.0, 1.0],
            start_dir: [1.0, 0.0, 0.0],
            from_rad: 0.0,
            to_rad: 2.0 * std::f64::consts::PI,
            at: Affine::param(0),
        };
        let scenario = one_sensor(sensor.clone());
        let at_quarter = sensor_pose(&scenario, 0, &[0.25]).unwrap().position_m;
        assert!(
            (at_quarter[0]).abs() < 1e-12
                && (at_quarter[1] - 1.7).abs() < 1e-12
                && at_quarter[2] == 1.5
        );
        assert!(matches!(
            sensor_pose(&scenario, 0, &[]),
            Err(PoseError::MissingParameters { .. })
        ));

        sensor.mount = Mount::Rectangle {
            origin_m: [1.0, 0.0, 0.0],
            u: [0.0, 1.0, 0.0],
            v: [0.0, 0.0, 1.0],
            a: Affine {
                constant: 0.1,
                terms: vec![(0, 2.0)],
            },
            b: Affine::constant(0.3),
        };
        let p = sensor_pose(&one_sensor(sensor.clone()), 0, &[0.25])
            .unwrap()
            .position_m;
        assert_eq!(p, [1.0, 0.6, 0.3]);

        sensor.orientation = Orientation::PanTilt {
            pan: Affine::constant(std::f64::consts::FRAC_PI_2),
            tilt: Affine::constant(-0.5),
            roll: Affine::constant(0.0),
        };
        let pose = sensor_pose(&one_sensor(sensor), 0, &[0.25]).unwrap();
        let z = column(&pose.rotation, 2);
        assert!(
            z[0].abs() < 1e-12
                && (z[1] - 0.5f64.cos()).abs() < 1e-12
                && (z[2] + 0.5f64.sin()).abs() < 1e-12
        );
        assert_rotation(&pose.rotation);
    }

    /// The bracket's rotation against its definition, `Rz(pan) Ry(-tilt)
    /// Rx(roll)` of the body frame, built from elementary matrices; the
    /// level path (no roll) gives the same rotation; and every angle keeps
    /// its meaning looking straight down.
    #[test]
    fn pan_tilt_roll_against_its_definition() {
        let rz = |a: f64| {
            [
                [a.cos(), -a.sin(), 0.0],
                [a.sin(), a.cos(), 0.0],
                [0.0, 0.0, 1.0],
            ]
        };
        let ry = |a: f64| {
            [
                [a.cos(), 0.0, a.sin()],
                [0.0, 1.0, 0.0],
                [-a.sin(), 0.0, a.cos()],
            ]
        };
        let rx = |a: f64| {
            [
                [1.0, 0.0, 0.0],
                [0.0, a.cos(), -a.sin()],
                [0.0, a.sin(), a.cos()],
            ]
        };
        let mul = |a: crate::ir::Mat3, b: crate::ir::Mat3| -> crate::ir::Mat3 {
            std::array::from_fn(|i| {
                std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum())
            })
        };
        for (pan, tilt, roll) in [
            (0.3, -0.7, 0.2),
            (-2.0, 0.4, -1.1),
            (1.0, -std::f64::consts::FRAC_PI_2, 0.0),
            (0.5, 0.2, 0.0),
        ] {
            let body = mul(mul(rz(pan), ry(-tilt)), rx(roll));
            let r = pan_tilt_roll(pan, tilt, roll);
            for i in 0..3 {
                // (right, down, axis) = (-y, -z, x) of the body frame.
                assert!((r[i][0] + body[i][1]).abs() < 1e-12);
                assert!((r[i][1] + body[i][2]).abs() < 1e-12);
                assert!((r[i][2] - body[i][0]).abs() < 1e-12);
            }
            assert_rotation(&r);
            if roll == 0.0 && tilt.cos() > 1e-6 {
                let axis = [tilt.cos() * pan.cos(), tilt.cos() * pan.sin(), tilt.sin()];
                let level = rotation_from_axis_and_up(axis, [0.0, 0.0, 1.0]);
                for i in 0..3 {
                    for j in 0..3 {
                        assert!((level[i][j] - r[i][j]).abs() < 1e-12);
                    }
                }
            }
            // The attitude report reads the angles back.
            let [yaw, pitch, roll_back] = crate::lower::attitude::yaw_pitch_roll(&r);
            if tilt.cos() > 1e-6 {
                assert!(
                    (yaw - pan).abs() < 1e-9
                        && (pitch + tilt).abs() < 1e-9
                        && (roll_back - roll).abs() < 1e-9
                );
            }
        }
        // Straight down: pan turns the image about the vertical.
        let down = -std::f64::consts::FRAC_PI_2;
        let a = pan_tilt_roll(0.0, down, 0.0);
        let b = pan_tilt_roll(std::f64::consts::FRAC_PI_2, down, 0.0);
        assert!((column(&a, 2)[2] + 1.0).abs() < 1e-12 && (column(&b, 2)[2] + 1.0).abs() < 1e-12);
        assert!(
            crate::lower::geom::dot(column(&a, 0), column(&b, 0)).abs() < 1e-12,
            "the image turned a quarter"
        );
        // And through `sensor_pose`, with the angles as parameters.
        let mut sensor = testing::sensor(
            "cam",
            SensorKind::Depth,
            64,
            48,
            [0.5, 0.5, 0.9],
            [0.5, 0.5, 0.0],
        );
        sensor.orientation = Orientation::PanTilt {
            pan: Affine::param(0),
            tilt: Affine::constant(down),
            roll: Affine::param(1),
        };
        let mut scenario = one_sensor(sensor);
        scenario.params.push(testing::param("r", -1.0, 1.0, 0.0));
        assert_eq!(scenario.sensors[0].params_used(), vec![0, 1]);
        let p0 = sensor_pose(&scenario, 0, &[0.0, 0.0]).unwrap();
        let p1 = sensor_pose(&scenario, 0, &[0.7, 0.0]).unwrap();
        let p2 = sensor_pose(&scenario, 0, &[0.0, 0.7]).unwrap();
        assert!(p0.rotation != p1.rotation && p0.rotation != p2.rotation);
        // Looking straight down, pan and roll turn the image the same way
        // about the same (vertical) axis, in opposite senses.
        let p3 = sensor_pose(&scenario, 0, &[0.7, 0.7]).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!((p3.rotation[i][j] - p0.rotation[i][j]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn separation_penalty_values() {
        let mut objective = Objective::default();
        let positions = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [3.0, 0.0, 0.0]];
        assert_eq!(
            separation_penalty(&positions, &objective),
            0.0,
            "disabled at separation 0"
        );
        objective.separation_m = 1.0;
        objective.separation_weight = 2.0;
        // Only the first pair is closer than 1 m: 2 * (1 - 0.5)^2.
        assert!((separation_penalty(&positions, &objective) - 0.5).abs() < 1e-15);
        // A direct loop over the pairs.
        let direct: f64 = (0..3)
            .flat_map(|i| (i + 1..3).map(move |j| (i, j)))
            .map(|(i, j)| {
                let d = norm(sub(positions[i], positions[j]));
                2.0 * (1.0 - d).max(0.0).powi(2)
            })
            .sum();
        assert_eq!(separation_penalty(&positions, &objective), direct);
        assert_eq!(separation_penalty(&[[1.0; 3], [1.0; 3]], &objective), 2.0);
    }
}
