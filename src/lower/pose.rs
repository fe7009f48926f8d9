//! Stage 3 (lower): a sensor's pose at a value of the placement parameters s
//! (mount, orientation rule, intrinsics K; MODEL.md section 3) and the
//! sensor-separation penalty of the cost (MODEL.md section 7).

use super::SensorPose;
use super::geom::{add, cross, dot, from_columns, norm, normalize, scale, sub};
use crate::ir::{Mount, Objective, Orientation, Scenario, Sensor, Vec3};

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
        "sensor `{sensor}` looks at its own focal centre {position_m:?}: the look-at target must differ from the position"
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
        Orientation::Direction { dir, up } => (
            normalize(*dir).ok_or_else(|| degenerate("the direction"))?,
            *up,
        ),
        Orientation::PanTilt { pan, tilt } => {
            let (pan, tilt) = (pan.eval(s), tilt.eval(s));
            let axis = [tilt.cos() * pan.cos(), tilt.cos() * pan.sin(), tilt.sin()];
            (
                normalize(axis).ok_or_else(|| degenerate("the pan/tilt direction"))?,
                [0.0, 0.0, 1.0],
            )
        }
    };
    let rotation = rotation_from_axis_and_up(axis, up);
    Ok(SensorPose {
        position_m,
        rotation,
        k: intrinsics(sensor)?,
    })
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
        Mount::Circle {
            centre_m,
            radius_m,
            normal,
            start_dir,
            from_rad,
            to_rad,
            at,
        } => {
            let normal = normalize(*normal).ok_or_else(|| degenerate("the circle normal"))?;
            // The start direction is made perpendicular to the normal, so a
            // slightly tilted one still gives a point on the circle.
            let u = normalize(sub(*start_dir, scale(normal, dot(*start_dir, normal))))
                .ok_or_else(|| degenerate("the circle start direction"))?;
            let v = cross(normal, u);
            let t = from_rad + at.eval(s) * (to_rad - from_rad);
            add(
                *centre_m,
                scale(add(scale(u, t.cos()), scale(v, t.sin())), *radius_m),
            )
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
