//! Laser scanners (fans of rays) and light curtains (parallel beams)
//! through the whole pipeline, and ISO 13855's safety distances
//! (docs/language.md, "Laser scanners", "Light curtains", "Safety
//! distances"; docs/model.md section 3).

use cellc::check::check_source;
use cellc::ir::Scenario;
use cellc::lower::Grid;
use cellc::prob::Evaluator;

fn scenario(text: &str) -> Scenario {
    check_source("test.cell", text)
        .into_scenario()
        .unwrap_or_else(|errors| panic!("{errors:#?}"))
}

const ROOM: &str = r#"
workcell { extent x 0 m .. 3 m, y 0 m .. 3 m, z 0 m .. 2 m
 cell 5 cm }
occupancy crowd {
    uniform peak 0.05
    height 0 cm .. 200 cm
}
"#;

/// The share of the work cell in the sensor's view (measured on each
/// cell's lattice, so only the geometry of the view), and the share it
/// sees clear.
fn seen(text: &str) -> (f64, f64) {
    let s = scenario(text);
    let evaluator = Evaluator::new(&s, false).unwrap();
    let c = evaluator.evaluate(&s.start()).unwrap().coverage;
    (1.0 - c.unviewed, c.clear)
}

fn close(a: (f64, f64), b: (f64, f64), tolerance: f64) -> bool {
    (a.0 - b.0).abs() < tolerance * b.0 && (a.1 - b.1).abs() < tolerance * b.1
}

/// A scanner whose fan is narrow agrees with a one-row pinhole camera of
/// the same field of view and beam height: their rays differ by the
/// difference between `atan` and a linear spread of angles (under 1 % at
/// 10 deg from the axis), and the pinhole's image rows are planes, the
/// fan's wedges of constant elevation. Turned towards another part of the
/// room, both see something else (so the agreement is not trivial).
#[test]
fn a_narrow_scan_agrees_with_a_one_row_pinhole() {
    let sensor = |projection: &str, look: &str| {
        format!(
            "{ROOM}sensor s: depth {{\n {projection}\n range 30 cm .. 4 m\n resolution 2 cm\n \
             mount point (20 cm, 150 cm, 100 cm)\n {look}\n}}\n"
        )
    };
    let fan = "scan 20 deg step 0.25 deg beam 4 deg";
    let pinhole = "image 80 x 1\n fov 20 deg x 4 deg";
    let along = "look along +x up +z";
    let a = seen(&sensor(fan, along));
    let b = seen(&sensor(pinhole, along));
    assert!(
        a.0 > 1e-3 && a.1 > 1e-3,
        "the scanner sees something: {a:?}"
    );
    assert!(close(a, b, 0.03), "scan {a:?} vs pinhole {b:?}");
    // Looking down at the floor the view is shorter: both see less.
    let down = "look along (1, 0, -1) up +z";
    let c = seen(&sensor(fan, down));
    assert!(c.0 < 0.5 * a.0, "{c:?} vs {a:?}");
    let d = seen(&sensor(pinhole, down));
    assert!(close(c, d, 0.03), "scan {c:?} vs pinhole {d:?}");
}

/// Several scan planes see more than one, and a full-turn scan more than
/// half a turn.
#[test]
fn more_planes_and_wider_scans_see_more() {
    let sensor = |scan: &str| {
        format!(
            "{ROOM}sensor s: depth {{\n {scan}\n range 10 cm .. 4 m\n resolution 2 cm\n \
             mount point (150 cm, 150 cm, 100 cm)\n pan 0 deg tilt 0 deg\n}}\n"
        )
    };
    let one = seen(&sensor("scan 180 deg step 1 deg beam 1 deg"));
    let three = seen(&sensor(
        "scan 180 deg step 1 deg beam 1 deg planes (-10 deg, 0 deg, 10 deg)",
    ));
    let full = seen(&sensor("scan 360 deg step 1 deg beam 1 deg"));
    assert!(three.0 > 2.5 * one.0, "{three:?} vs {one:?}");
    assert!(
        full.0 > 1.8 * one.0 && full.0 < 2.2 * one.0,
        "{full:?} vs {one:?}"
    );
}

/// A light curtain whose lower beams a wall interrupts: behind the wall
/// on those beams every cell is gray area (the curtain's background there
/// is the wall), before it and on the free beams only what the crowd may
/// hide along the beam.
#[test]
fn a_wall_interrupts_a_light_curtain() {
    let text = format!(
        "{ROOM}obstacle wall {{ box from (140 cm, 80 cm, 0 cm) to (150 cm, 120 cm, 100 cm) }}\n\
         sensor gate: presence {{\n beams 100 cm spacing 5 cm\n range 0 m .. 200 cm\n \
         mount point (50 cm, 100 cm, 50 cm)\n look along +x up +z\n}}\n"
    );
    let s = scenario(&text);
    let evaluator = Evaluator::new(&s, false).unwrap();
    let (_, fields) = evaluator.evaluate_with_fields(&s.start()).unwrap();
    let grid = Grid::from_workcell(&s.workcell);
    let at = |x: f64, y: f64, z: f64| {
        let i = |v: f64, a: usize| ((v - grid.origin_m[a]) / grid.cell_m).round() as usize;
        fields.p_ga[i(x, 0) + grid.dims[0] * (i(y, 1) + grid.dims[1] * i(z, 2))]
    };
    // The beams are at z = 52.5, 57.5, ... cm: cells of centre z = 0.75 m
    // are on a beam below the wall's top, those of z = 1.25 m above it.
    let before = at(1.0, 1.0, 0.75);
    let behind = at(2.0, 1.0, 0.75);
    let free = at(2.0, 1.0, 1.25);
    assert_eq!(behind, 1.0, "behind the wall");
    assert!(before < 0.5, "before the wall: {before}");
    assert!(free < 0.5, "on a free beam: {free}");
    // Off the curtain's plane nothing is seen.
    assert_eq!(at(2.0, 1.5, 1.25), 1.0);
}

/// The shipped mixed scenario: a ceiling camera, a floor scanner and a
/// light curtain, with ISO 13855's distances in the results.
#[test]
fn the_guarded_cell_meets_its_distances_and_reports_them() {
    let text = std::fs::read_to_string("scenarios/guarded-cell.cell").unwrap();
    let s = scenario(&text);
    assert_eq!(s.sensors.len(), 3);
    let evaluator = Evaluator::new(&s, false).unwrap();
    let e = evaluator.evaluate(&s.start()).unwrap();
    assert_eq!(e.safety.len(), 2, "{:?}", e.safety);
    assert!(e.safety.iter().all(|f| f.ok()), "{:?}", e.safety);
    let curtain = e.safety.iter().find(|f| f.sensor == "opening").unwrap();
    // 30 mm, T = 15 + 200 ms: 2000 x 0.215 + 128 = 558 > 500, so 1600 x
    // 0.215 + 128 = 472, at least 500 mm.
    assert!((curtain.required_m - 0.5).abs() < 1e-12);
    let scanner = e.safety.iter().find(|f| f.sensor == "floor").unwrap();
    // 1600 x 0.262 + (1200 - 0.4 x 300) + 100 = 1599.2 mm.
    assert!((scanner.required_m - 1.5992).abs() < 1e-9);
    assert_eq!(scanner.covered, Some(1.0));
    assert_eq!(e.penalty, 0.0);
}

/// A slow robot needs a distance the curtain does not have: a warning,
/// and under `safety constrain` a penalty of the weight times the
/// shortfall squared. Without a stopping time nothing can be checked, and
/// the results say so.
#[test]
fn a_short_distance_warns_and_constrains() {
    let base = std::fs::read_to_string("scenarios/guarded-cell.cell").unwrap();
    let slow = base.replace("stopping 200 ms", "stopping 2 s");
    let s = scenario(&slow);
    let e = Evaluator::new(&s, false)
        .unwrap()
        .evaluate(&s.start())
        .unwrap();
    let curtain = e.safety.iter().find(|f| f.sensor == "opening").unwrap();
    // 1600 x 2.015 + 128 = 3352 mm.
    assert!((curtain.required_m - 3.352).abs() < 1e-9);
    assert!(
        curtain.shortfall_m > 1.0
            && (curtain.shortfall_m - (curtain.required_m - curtain.reach_m)).abs() < 1e-12,
        "{curtain:?}"
    );
    let penalty: f64 = e.safety.iter().map(|f| f.shortfall_m.powi(2)).sum::<f64>() * 100.0;
    assert!(
        (e.penalty - penalty).abs() <= 1e-9 * penalty,
        "{} vs {penalty}",
        e.penalty
    );
    let warnings = cellc::prob::advice::evaluation_warnings(&s, &e);
    assert!(
        warnings
            .iter()
            .any(|d| d.code == "cell::eval::safety_distance" && d.message.contains("opening")),
        "{warnings:?}"
    );
    // `safety warn`: reported, not added to J.
    let warn = scenario(&slow.replace("safety constrain", "safety warn"));
    let e = Evaluator::new(&warn, false)
        .unwrap()
        .evaluate(&warn.start())
        .unwrap();
    assert_eq!(e.penalty, 0.0);
    assert!(!e.safety.iter().all(|f| f.ok()));
    // No stopping time: unchecked, with the reason.
    let unknown = scenario(&base.replace("    stopping 200 ms\n", ""));
    let e = Evaluator::new(&unknown, false)
        .unwrap()
        .evaluate(&unknown.start())
        .unwrap();
    assert!(e.safety.is_empty());
    assert_eq!(e.safety_unchecked.len(), 2);
    assert!(e.safety_unchecked[0].reason.contains("stopping"));
}

/// Mistakes in scanners and curtains are diagnostics with codes.
#[test]
fn bad_scanners_and_curtains_are_diagnostics() {
    let cases = [
        (
            "sensor c: depth {\n beams 1 m spacing 3 cm\n range 0 m .. 2 m\n mount point (1 m, 1 m, 0.1 m)\n look along +x\n}\n",
            "cell::check::not_applicable",
        ),
        (
            "sensor c: presence {\n beams 1 m spacing 3 cm\n mount point (1 m, 1 m, 0.1 m)\n look along +x\n}\n",
            "cell::check::missing_field",
        ),
        (
            "sensor c: depth {\n scan 400 deg step 1 deg\n range 0 m .. 2 m\n resolution 2 cm\n mount point (1 m, 1 m, 0.3 m)\n look along +x\n}\n",
            "cell::check::fov_range",
        ),
        (
            "sensor c: depth {\n scan 270 deg\n range 0 m .. 2 m\n resolution 2 cm\n mount point (1 m, 1 m, 0.3 m)\n look along +x\n}\n",
            "cell::check::missing_field",
        ),
        (
            "sensor c: depth {\n preset light_curtain_30mm\n range 0 m .. 2 m\n resolution 2 cm\n mount point (1 m, 1 m, 0.3 m)\n look along +x\n}\n",
            "cell::check::not_applicable",
        ),
        (
            "sensor c: depth {\n scan 270 deg step 1 deg\n image 640 x 480\n range 0 m .. 2 m\n resolution 2 cm\n mount point (1 m, 1 m, 0.3 m)\n look along +x\n}\n",
            "cell::check::not_applicable",
        ),
        (
            "sensor c: depth {\n preset sick_nanoscan3\n resolution 2 cm + 120 %\n mount point (1 m, 1 m, 0.3 m)\n look along +x\n}\n",
            "cell::check::bad_number",
        ),
        (
            "sensor c: depth {\n preset sick_nanoscan3\n resolution 2 cm\n response 5 cm\n mount point (1 m, 1 m, 0.3 m)\n look along +x\n}\n",
            "cell::check::wrong_unit",
        ),
    ];
    for (sensor, code) in cases {
        let text = format!("{ROOM}{sensor}");
        let checked = check_source("bad.cell", &text);
        assert!(
            checked
                .diagnostics
                .iter()
                .any(|d| d.is_error() && d.code == code),
            "{sensor}: {:?}",
            checked
                .diagnostics
                .iter()
                .map(|d| (d.code, d.message.clone()))
                .collect::<Vec<_>>()
        );
    }
}

/// `evaluate_without` (what `cellc report` says each sensor adds) equals a
/// fresh evaluator of the scenario without that sensor, bit for bit: the
/// cost, the parts, and the safety findings of the guards that are left
/// (a scanner's floor coverage counts the other scanners' fields).
#[test]
fn leaving_a_sensor_out_equals_a_scenario_without_it() {
    let text = std::fs::read_to_string("scenarios/guarded-cell.cell").unwrap();
    let s = scenario(&text).with_cell_size(0.1);
    let evaluator = Evaluator::new(&s, false).unwrap();
    let mut at = s.start();
    at[0] += 0.05;
    let all = evaluator.evaluate(&at).unwrap();
    for i in 0..s.sensors.len() {
        let without = evaluator.evaluate_without(&at, i).unwrap();
        let mut reduced = s.clone();
        let name = reduced.sensors.remove(i).name;
        let fresh = Evaluator::new(&reduced, false)
            .unwrap()
            .evaluate(&at)
            .unwrap();
        assert_eq!(without.j.to_bits(), fresh.j.to_bits(), "without {name}");
        assert_eq!(without.so.to_bits(), fresh.so.to_bits());
        assert_eq!(without.uo.to_bits(), fresh.uo.to_bits());
        assert_eq!(without.penalty.to_bits(), fresh.penalty.to_bits());
        assert_eq!(without.safety, fresh.safety, "without {name}");
        assert_eq!(without.sensors.len(), s.sensors.len() - 1);
        assert!(without.sensors.iter().all(|p| p.name != name));
        if !s.sensors[i].projection.is_pinhole() {
            continue;
        }
        assert!(without.j > all.j, "the camera {name} lowers J");
    }
    // Leaving out a sensor that is not there, or the only one, is an error.
    assert!(evaluator.evaluate_without(&at, 3).is_err());
}
