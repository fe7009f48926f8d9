//! Orientation as a design variable: `pan ... tilt ... roll ...` with the
//! angles as parameters (docs/language.md, "Orientation").

use std::process::Command;

const CELL: &str = r#"
workcell { extent x 0 cm .. 300 cm, y 0 cm .. 120 cm, z 0 cm .. 200 cm
 cell 10 cm }
occupancy aisle {
    uniform peak 0.1
    height 0 cm .. 180 cm
}
param heading in -180 deg .. 180 deg start 0 deg
param roll in -90 deg .. 90 deg start 0 deg
sensor cam: depth {
    image 64 x 16
    fov 80 deg x 20 deg
    range 30 cm .. 4 m
    resolution 4 cm
    mount point (150 cm, 60 cm, 200 cm)
    pan heading tilt -90 deg roll roll
}
"#;

/// `cellc eval PATH --json --at A...`'s result.
fn eval_json(path: &std::path::Path, at: &[&str]) -> serde_json::Value {
    let mut command = Command::new(env!("CARGO_BIN_EXE_cellc"));
    command.arg("eval").arg(path).arg("--json");
    for a in at {
        command.arg("--at").arg(a);
    }
    let out = command.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn eval_j(path: &std::path::Path, at: &[&str]) -> f64 {
    let v = eval_json(path, at);
    v["J"].as_f64().unwrap_or_else(|| panic!("{v}"))
}

/// A narrow camera looking straight down over a long aisle (x): at pan 0
/// its wide image axis lies across the aisle (image left is +y); turning
/// it by pan (which keeps its meaning straight down) or by roll to lie
/// along the aisle sees more of it and lowers J. Looking straight down,
/// pan and roll turn the image about the vertical in opposite senses, so
/// equal pan and roll cancel, and the aisle's symmetry makes pan 90 deg
/// and roll 90 deg equal.
#[test]
fn pan_and_roll_turn_a_camera_that_looks_straight_down() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("aisle.cell");
    std::fs::write(&path, CELL).unwrap();
    let across = eval_j(&path, &[]);
    let along = eval_j(&path, &["heading=90deg"]);
    let rolled = eval_j(&path, &["roll=90deg"]);
    let cancelled = eval_j(&path, &["heading=40deg", "roll=40deg"]);
    assert!(along < across * 0.95, "along {along} vs across {across}");
    assert!(
        (rolled - along).abs() <= 1e-6 * along,
        "{rolled} vs {along}"
    );
    assert!(
        (cancelled - across).abs() <= 1e-6 * across,
        "{cancelled} vs {across}"
    );
}

#[test]
fn roll_is_checked_like_the_other_angles() {
    let text = CELL.replace("roll roll", "roll 3 cm");
    let checked = cellc::check::check_source("aisle.cell", &text);
    assert!(
        checked
            .diagnostics
            .iter()
            .any(|d| d.code == "cell::check::wrong_unit" && d.message.contains("roll")),
        "{:?}",
        checked.diagnostics
    );
}

/// `look at` a target that moves with a parameter: the aim point is a
/// design variable, and the pose follows it.
#[test]
fn a_look_at_target_can_move_with_the_parameters() {
    let text = r#"
workcell { extent x 0 cm .. 300 cm, y 0 cm .. 120 cm, z 0 cm .. 200 cm
 cell 10 cm }
occupancy aisle {
    uniform peak 0.1
    height 0 cm .. 180 cm
}
param aim in 0 cm .. 300 cm start 150 cm
sensor cam: depth {
    image 32 x 24
    fov 60 deg x 45 deg
    range 30 cm .. 5 m
    resolution 4 cm
    mount point (20 cm, 60 cm, 200 cm)
    look at (aim, 60 cm, 0 cm)
}
"#;
    let checked = cellc::check::check_source("aim.cell", text);
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    let scenario = checked.scenario.unwrap();
    assert_eq!(scenario.sensors[0].params_used(), vec![0]);
    let axis = |aim: f64| {
        let pose = cellc::lower::sensor_pose(&scenario, 0, &[aim]).unwrap();
        cellc::lower::attitude::optical_axis(&pose.rotation)
    };
    // Aiming at (x, 0.6, 0) from (0.2, 0.6, 2): the axis is along
    // (x - 0.2, 0, -2), normalised.
    for aim in [0.2, 1.5, 3.0] {
        let a = axis(aim);
        let d = [aim - 0.2, 0.0, -2.0];
        let n = (d[0] * d[0] + d[2] * d[2]).sqrt();
        assert!(
            (0..3).all(|k| (a[k] - d[k] / n).abs() < 1e-12),
            "{aim}: {a:?}"
        );
    }
    // Formatting keeps the moving target.
    let formatted = cellc::fmt::format_source(text).unwrap();
    assert!(
        formatted.contains("look at (aim, 60 cm, 0 cm)"),
        "{formatted}"
    );
}

/// A circle whose centre moves with a parameter (a circular rail carried
/// by a linear axis): the focal centre moves with it, and the aim point
/// may move too.
#[test]
fn a_circle_centre_and_a_target_move_with_the_parameters() {
    let text = r#"
workcell { extent x 0 cm .. 300 cm, y 0 cm .. 200 cm, z 0 cm .. 200 cm
 cell 10 cm }
occupancy aisle { uniform peak 0.1 }
param x_rail in 50 cm .. 250 cm start 100 cm
param around in 0 .. 1 start 0
sensor cam: depth {
    image 32 x 24
    fov 60 deg x 45 deg
    range 30 cm .. 4 m
    resolution 4 cm
    mount circle centre (x_rail, 100 cm, 190 cm) radius 30 cm normal z at around
    look at (x_rail, 100 cm, 0 cm)
}
"#;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rail.cell");
    std::fs::write(&path, text).unwrap();
    let position = |at: &[&str]| {
        let v = eval_json(&path, at);
        let p = &v["sensors"][0]["position_m"];
        [0, 1, 2].map(|i| p[i].as_f64().unwrap())
    };
    // At the start of the circle (+x from the centre).
    let a = position(&[]);
    assert!(
        (a[0] - 1.3).abs() < 1e-9 && (a[1] - 1.0).abs() < 1e-9 && (a[2] - 1.9).abs() < 1e-9,
        "{a:?}"
    );
    let b = position(&["x_rail=200cm"]);
    assert!((b[0] - 2.3).abs() < 1e-9, "{b:?}");
    // A quarter turn later: +y from the centre.
    let c = position(&["x_rail=200cm", "around=0.25"]);
    assert!(
        (c[0] - 2.0).abs() < 1e-9 && (c[1] - 1.3).abs() < 1e-9,
        "{c:?}"
    );
}
