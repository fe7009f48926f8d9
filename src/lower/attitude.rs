//! Stage 3 (lower): a sensor's orientation in the forms people mount a
//! sensor by: the world directions of its optical axis and of its image's
//! up, a unit quaternion, and yaw, pitch and roll angles.
//!
//! Two frames, both those of ROS REP 103, are involved:
//!
//! - the **optical frame** of `SensorPose::rotation` (MODEL.md section 3):
//!   x to the image's right, y down the image, z along the optical axis;
//! - the **body frame**: x along the optical axis (forward), y to the
//!   image's left, z to the image's up. Its columns are (axis, -right, -down).
//!
//! The quaternion is that of the optical frame (world from optical), the
//! angles those of the body frame, as Tait-Bryan angles about z, then the
//! new y, then the new x: `R_world_body = Rz(yaw) * Ry(pitch) * Rx(roll)`.
//! So yaw is the heading of the optical axis, counter-clockwise from +x
//! seen from above; pitch is positive when the axis points *below* the
//! horizontal; roll is the turn of the image about the axis, positive when
//! the image's left side rises. A level sensor looking along +x has yaw,
//! pitch and roll 0; `pan P tilt T` gives yaw P, pitch -T, roll 0.

use crate::ir::{Mat3, Vec3};

/// When `|sin(pitch)|` is within this of 1 the axis is taken as vertical:
/// yaw and roll then turn about the same line, and roll is 0.
const VERTICAL: f64 = 1e-12;

/// The optical axis (+z of the optical frame) in the world.
pub fn optical_axis(rotation: &Mat3) -> Vec3 {
    column(rotation, 2)
}

/// The image's up direction (-y of the optical frame) in the world.
pub fn image_up(rotation: &Mat3) -> Vec3 {
    let down = column(rotation, 1);
    [-down[0], -down[1], -down[2]]
}

/// The world-from-optical rotation as a unit quaternion `(w, x, y, z)`,
/// with `w >= 0`.
pub fn quaternion_wxyz(rotation: &Mat3) -> [f64; 4] {
    let r = rotation;
    let trace = r[0][0] + r[1][1] + r[2][2];
    // Shepperd's method: divide by the largest of the four candidates.
    let q = if trace > 0.0 {
        let s = 2.0 * (1.0 + trace).sqrt();
        [
            s / 4.0,
            (r[2][1] - r[1][2]) / s,
            (r[0][2] - r[2][0]) / s,
            (r[1][0] - r[0][1]) / s,
        ]
    } else if r[0][0] >= r[1][1] && r[0][0] >= r[2][2] {
        let s = 2.0 * (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt();
        [
            (r[2][1] - r[1][2]) / s,
            s / 4.0,
            (r[0][1] + r[1][0]) / s,
            (r[0][2] + r[2][0]) / s,
        ]
    } else if r[1][1] >= r[2][2] {
        let s = 2.0 * (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt();
        [
            (r[0][2] - r[2][0]) / s,
            (r[0][1] + r[1][0]) / s,
            s / 4.0,
            (r[1][2] + r[2][1]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt();
        [
            (r[1][0] - r[0][1]) / s,
            (r[0][2] + r[2][0]) / s,
            (r[1][2] + r[2][1]) / s,
            s / 4.0,
        ]
    };
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    // `+ 0.0` turns -0 into 0, for people reading the numbers.
    q.map(|v| sign * v / norm + 0.0)
}

/// Yaw, pitch and roll of the body frame, radians (see the module doc):
/// yaw and roll in (-pi, pi], pitch in [-pi/2, pi/2].
pub fn yaw_pitch_roll(rotation: &Mat3) -> [f64; 3] {
    let b = body(rotation);
    let sin_pitch = (-b[2][0]).clamp(-1.0, 1.0);
    if 1.0 - sin_pitch.abs() < VERTICAL {
        // Looking straight down or up: R = Rz(yaw) * Ry(+-pi/2), roll 0.
        let yaw = (-b[0][1]).atan2(b[1][1]);
        return [yaw + 0.0, sin_pitch.asin() + 0.0, 0.0];
    }
    [
        b[1][0].atan2(b[0][0]),
        sin_pitch.asin(),
        b[2][1].atan2(b[2][2]),
    ]
    .map(|a| a + 0.0)
}

/// The world-from-body rotation: columns (axis, -right, -down).
pub fn body(rotation: &Mat3) -> Mat3 {
    let r = rotation;
    std::array::from_fn(|i| [r[i][2], -r[i][0], -r[i][1]])
}

fn column(m: &Mat3, j: usize) -> Vec3 {
    [m[0][j], m[1][j], m[2][j]]
}
