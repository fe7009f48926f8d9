//! The orientation a person mounts a sensor by (`lower::attitude`): the
//! quaternion and the yaw, pitch and roll rebuild the pose's rotation, on
//! hand cases and on many poses, and `cellc solve` prints them for every
//! sensor, in text and JSON.

use cellc::ir::Mat3;
use cellc::lower::attitude::{body, image_up, optical_axis, quaternion_wxyz, yaw_pitch_roll};
use cellc::lower::pose::rotation_from_axis_and_up;
use proptest::prelude::*;

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn rz(t: f64) -> Mat3 {
    let (s, c) = t.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn ry(t: f64) -> Mat3 {
    let (s, c) = t.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rx(t: f64) -> Mat3 {
    let (s, c) = t.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

/// The rotation of a unit quaternion (w, x, y, z).
fn from_quaternion([w, x, y, z]: [f64; 4]) -> Mat3 {
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn assert_close(a: &Mat3, b: &Mat3, what: &str) {
    for i in 0..3 {
        for j in 0..3 {
            assert!((a[i][j] - b[i][j]).abs() < 1e-9, "{what}: {a:?} vs {b:?}");
        }
    }
}

fn check(rotation: &Mat3) {
    let q = quaternion_wxyz(rotation);
    assert!(q[0] >= 0.0);
    assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
    assert_close(&from_quaternion(q), rotation, "quaternion");
    let [yaw, pitch, roll] = yaw_pitch_roll(rotation);
    assert!(pitch.abs() <= std::f64::consts::FRAC_PI_2 + 1e-12);
    assert_close(
        &mul(&mul(&rz(yaw), &ry(pitch)), &rx(roll)),
        &body(rotation),
        "yaw pitch roll",
    );
    let axis = optical_axis(rotation);
    let up = image_up(rotation);
    for i in 0..3 {
        assert_eq!(axis[i], rotation[i][2]);
        assert_eq!(up[i], -rotation[i][1]);
    }
}

fn degrees(r: &Mat3) -> [f64; 3] {
    yaw_pitch_roll(r).map(f64::to_degrees)
}

#[test]
fn hand_cases() {
    let z = [0.0, 0.0, 1.0];
    // Level, looking along +x: every angle 0; the optical frame is the body
    // frame turned so that z is forward.
    let r = rotation_from_axis_and_up([1.0, 0.0, 0.0], z);
    let ypr = degrees(&r);
    assert!(ypr.iter().all(|a| a.abs() < 1e-9), "{ypr:?}");
    assert_eq!(image_up(&r), z);
    let q = quaternion_wxyz(&r);
    let expected = [0.5, -0.5, 0.5, -0.5];
    assert!(
        q.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-12),
        "{q:?}"
    );
    // Looking along -y, 30 degrees down: yaw -90, pitch 30.
    let (s, c) = 30f64.to_radians().sin_cos();
    let r = rotation_from_axis_and_up([0.0, -c, -s], z);
    let [yaw, pitch, roll] = degrees(&r);
    assert!((yaw + 90.0).abs() < 1e-9 && (pitch - 30.0).abs() < 1e-9 && roll.abs() < 1e-9);
    // Straight down with the image's up along +x: pitch 90, roll 0 and the
    // yaw that turns the body's z (image up) to +x.
    let r = rotation_from_axis_and_up([0.0, 0.0, -1.0], [1.0, 0.0, 0.0]);
    let [yaw, pitch, roll] = degrees(&r);
    assert!((pitch - 90.0).abs() < 1e-9 && roll == 0.0, "{pitch} {roll}");
    assert!(yaw.abs() < 1e-9, "{yaw}");
    check(&r);
    // An image turned on its side (up along +y while looking along +x): its
    // left side points down, roll -90.
    let r = rotation_from_axis_and_up([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    let [yaw, pitch, roll] = degrees(&r);
    assert!(
        yaw.abs() < 1e-9 && pitch.abs() < 1e-9 && (roll + 90.0).abs() < 1e-9,
        "{roll}"
    );
}

proptest! {
    #[test]
    fn the_angles_and_the_quaternion_rebuild_the_rotation(
        axis in prop::array::uniform3(-1.0f64..1.0),
        up in prop::array::uniform3(-1.0f64..1.0),
    ) {
        let n = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        prop_assume!(n > 1e-3);
        let axis = axis.map(|v| v / n);
        check(&rotation_from_axis_and_up(axis, up));
    }
}

#[test]
fn solve_prints_every_sensor_s_mount_and_orientation() {
    let run = |extra: &[&str]| {
        let output = std::process::Command::new(env!("CARGO_BIN_EXE_cellc"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["solve", "tests/data/cli/cube.cell"])
            .args(extra)
            .output()
            .unwrap();
        assert!(output.status.success());
        String::from_utf8(output.stdout).unwrap()
    };
    let text = run(&[]);
    for sensor in ["cam", "top"] {
        assert!(text.contains(&format!("sensor {sensor}: sees")), "{text}");
    }
    for field in [
        "focal centre  (",
        "optical axis  (",
        "image up      (",
        " deg, pitch ",
        "quaternion    (w, x, y, z) = (",
        "conventions:",
    ] {
        assert_eq!(
            text.matches(field).count(),
            if field == "conventions:" { 1 } else { 2 },
            "{field}: {text}"
        );
    }
    let json: serde_json::Value = serde_json::from_str(&run(&["--json"])).unwrap();
    let sensors = json["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), 2);
    for s in sensors {
        for field in [
            "position_m",
            "optical_axis",
            "image_up",
            "quaternion_wxyz",
            "yaw_pitch_roll_deg",
        ] {
            assert!(s[field].is_array(), "{field}: {s}");
        }
    }
    // The top sensor sits on its post at the optimum's h and looks at the
    // floor's centre: yaw +90 (along +y).
    let top = &sensors[1];
    let h_cm = json["s_star"]["h"].as_f64().unwrap();
    assert!((top["position_m"][2].as_f64().unwrap() - h_cm / 100.0).abs() < 1e-12);
    assert!((top["yaw_pitch_roll_deg"][0].as_f64().unwrap() - 90.0).abs() < 1e-9);
    // The parts are `cellc eval --json`'s object: s in display units.
    assert_eq!(json["parts"]["s"]["h"], json["s_star"]["h"]);
}
